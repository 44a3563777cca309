//! Alignment of a demonstration to the scene (paper Sec. V-B, appendix): the free-space
//! primitive asks an [`Aligner`] for the transform at its reference waypoint.

use nalgebra::Isometry3;

use crate::policy::TrajectoryPoint;
use crate::primitives::Observation;

/// Finds the transform from the demonstration's frame to the current scene at the reference
/// waypoint (paper Sec. V-B; visual servoing on SIFT features is one). `None`: alignment
/// failed, and the primitive reports it instead of moving blindly.
pub trait Aligner: Send {
    fn align(&mut self, obs: &Observation, reference: &TrajectoryPoint) -> Option<Isometry3<f64>>;
}

/// The aligner of a scene that is where it was demonstrated: the identity.
#[derive(Debug, Clone, Copy, Default)]
pub struct IdentityAligner;

impl Aligner for IdentityAligner {
    fn align(&mut self, _: &Observation, _: &TrajectoryPoint) -> Option<Isometry3<f64>> {
        Some(Isometry3::identity())
    }
}
