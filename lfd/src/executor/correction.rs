//! Correction requests (paper Sec. V-E): when a node ends with an event it does not expect
//! (and no transition takes it), times out, loses its grasp or cannot align, execution stops
//! in a safe hold and asks for a targeted correction, saying where and in which state.

use nalgebra::Isometry3;
use serde::{Deserialize, Serialize};

use crate::policy::{Node, PrimitiveKind, TransitionEvent};
use crate::primitives::Observation;

/// What a node ended with, when it was not a transition event.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", tag = "kind", content = "event")]
pub enum Observed {
    Event(TransitionEvent),
    /// The node ran past `node_timeout_secs`.
    Timeout,
    /// The fingers closed on nothing (or the part slipped out).
    GraspLost,
    /// The aligner could not find the reference view.
    AlignmentFailed,
}

impl std::fmt::Display for Observed {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Observed::Event(e) => write!(f, "{e:?}"),
            Observed::Timeout => f.write_str("a timeout"),
            Observed::GraspLost => f.write_str("a lost grasp"),
            Observed::AlignmentFailed => f.write_str("a failed alignment"),
        }
    }
}

/// A request for a targeted correction: where execution went wrong and in which state.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CorrectionRequest {
    pub node: String,
    pub kind: PrimitiveKind,
    pub expected: TransitionEvent,
    pub observed: Observed,
    pub time_secs: f64,
    /// TCP position, m, and orientation `[x y z w]`, base frame.
    pub position_m: [f64; 3],
    pub quaternion_xyzw: [f64; 4],
    pub wrench_base: [f64; 6],
    pub gripper_g: f64,
    /// The request in words, for the prompt.
    pub message: String,
    /// Where the run had found the scene when it asked: the transform that carries the
    /// demonstration's frame into this run's (what the last visual alignment found; the
    /// identity before any). A correction is recorded in the run's frame; folded, it is
    /// carried back by this into the policy's, so that every later run carries it by its own.
    /// Requests stored before it existed read the identity.
    #[serde(default = "Isometry3::identity")]
    pub scene_from_demo: Isometry3<f64>,
}

impl CorrectionRequest {
    /// The request of `node`, which observed `observed` in the state `obs`.
    pub(super) fn new(
        node: &Node,
        observed: Observed,
        obs: &Observation,
        scene_from_demo: Isometry3<f64>,
    ) -> Self {
        let t = obs.base_from_ee.translation.vector;
        let q = obs.base_from_ee.rotation.coords;
        let message = format!(
            "{} primitive '{}' expected {:?} but observed {}; demonstrate a correction from here",
            format!("{:?}", node.kind)
                .replace("Space", "-space")
                .to_lowercase(),
            node.id,
            node.expected_event,
            observed
        );
        CorrectionRequest {
            node: node.id.clone(),
            kind: node.kind,
            expected: node.expected_event,
            observed,
            time_secs: obs.time_secs,
            position_m: [t.x, t.y, t.z],
            quaternion_xyzw: [q.x, q.y, q.z, q.w],
            wrench_base: obs.wrench_base,
            gripper_g: obs.gripper_g,
            message,
            scene_from_demo,
        }
    }
}
