//! The teaching core of EC Studio: from one demonstration to a policy of environmental-constraint
//! primitives (Li & Brock). No I/O, no MuJoCo, no HTTP: observations in, commands and data out.

pub mod augmentation;
pub mod demonstration;
pub mod error;
pub mod executor;
pub mod fitting;
pub mod free_space_primitive;
pub mod initial_policy;
pub mod plane_primitive;
pub mod policy_graph;
pub mod primitive;
pub mod prismatic_tracker;
mod random;
pub mod revolute_tracker;
pub mod rotation_primitive;
pub mod segmentation;
pub mod synthetic;
pub mod translation_primitive;
pub mod tvd;
pub mod zvc;

pub use demonstration::{DemoEvent, Demonstration, Waypoint};
pub use error::{Error, Result};
pub use segmentation::{Segmentation, SegmentationParams, segment};
