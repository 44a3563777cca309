//! The teaching core of EC Studio: from one demonstration to a policy of environmental-constraint
//! primitives (Li & Brock). No I/O, no MuJoCo, no HTTP: observations in, commands and data out.
//!
//! The modules follow the paper's pipeline: [`segmentation`] (Sec. V-A) → [`fitting`] →
//! [`policy`] (the hybrid automaton, its initial form and its augmentation, Sec. IV-B, V-C) →
//! [`executor`] (Sec. V-D–F), which runs the [`primitives`] (Sec. V-B) and their
//! [`trackers`], and asks for a correction where an expected event does not come →
//! [`correction`] (Sec. V-E), which folds the technician's answer into a new policy version.

pub mod correction;
mod demonstration;
mod error;
pub mod executor;
pub mod fitting;
mod geometry;
pub mod policy;
pub mod primitives;
mod random;
pub mod segmentation;
#[cfg(feature = "synthetic")]
pub mod synthetic;
pub mod trackers;

pub use demonstration::{DemoEvent, Demonstration, Waypoint};
pub use ec_params::{Gains, Profile};
pub use error::{Error, Result};
pub use segmentation::{Segmentation, SegmentationParams, segment};
