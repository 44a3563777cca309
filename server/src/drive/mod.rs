//! The in-loop sources that drive the cell (`robot_bridge::SetpointSource`s): the teaching
//! core's steppers (executor, augmentation) and single primitives through the adapter where
//! the two vocabularies meet, the scripted demonstrator, and a tour of goal poses.

mod adapter;
mod demonstrator;
mod goal_tour;
mod primitive;
mod stepper;

pub use adapter::{observation, send_step};
pub use demonstrator::Demonstrator;
pub use goal_tour::GoalTour;
pub use primitive::PrimitiveSource;
pub use stepper::{ForceSample, Stepper, StepperSource};
