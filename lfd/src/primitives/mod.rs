//! EC primitives (paper Sec. IV-B, V-B): sans-IO state machines stepped at the supervisory
//! rate — observations in, a compliant-controller setpoint and (when one ends) its event out.
//!
//! - [`FreeSpacePrimitive`]: trajectory transfer with an [`Aligner`];
//! - [`PlanePrimitive`]: replay on the plane where contact is made, then a spiral search;
//! - [`TranslationPrimitive`]: compliant motion along a line tracked by a particle filter;
//! - [`RotationPrimitive`]: compliant turning about an axis tracked by an EKF.

mod aligner;
mod free_space;
mod interface;
mod plane;
mod rotation;
mod translation;

pub use aligner::{AlignStep, Aligner, Aligning, Frame, IdentityAligner, VisualReference};
pub use free_space::{
    FreeSpaceConfig, FreeSpacePrimitive, gripper_actions, reference_waypoint, short_of_contact,
};
pub use interface::{Observation, Primitive, Setpoint, Step};
pub use plane::{PlaneConfig, PlanePrimitive};
pub use rotation::{RotationConfig, RotationPrimitive};
pub use translation::{SAMPLE_TRAVEL_M, TranslationConfig, TranslationPrimitive};
