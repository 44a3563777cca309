//! The executor (paper Sec. IV-B, V-D, V-F): runs a policy graph, one EC primitive at a time,
//! following the transitions on the events the primitives report, with the two funnels:
//!
//! - after a free-space primitive that expects making-contact, it moves along the anticipated
//!   constraint direction of the next EC (into the plane, along the translation) until the
//!   contact force exceeds `contact_n`;
//! - while a node expects breaking-contact, it keeps a force of `hold_n` along the admissible
//!   direction of the next EC, so that the constraint giving way is felt at once (the held
//!   force).
//!
//! Both move the goal along their direction at up to `approach_speed_m_s`: what they run into
//! (the surface, the floor the part drops onto) is met at a speed at which the compliant
//! controller keeps the wrench limit (Fig. 8's 2 cm/s, not Table I's 3 cm/s twist limit).
//!
//! Failure detection: when a primitive ends with another event than the node expects (and no
//! transition exists for it; a free-space replay that is blocked ends with making-contact),
//! when a node times out, or when the grasp is lost (the fingers close on nothing), the
//! executor stops in a safe hold and raises a [`CorrectionRequest`] naming the node, the
//! expected and the observed event and the robot's state. Sans-IO like the primitives:
//! observations in, setpoints and events out.

mod automaton;
mod config;
mod correction;
mod events;
mod funnel;
mod gripper_phase;
mod held_force;
#[cfg(test)]
mod tests;

pub use automaton::{AlignerFactory, Executor};
pub use config::ExecutorConfig;
pub use correction::{CorrectionRequest, Observed};
pub use events::{ExecEvent, Status};
