//! The gripper phase that ends a free-space node expecting a gripper event: command the
//! gripper, wait until the fingers have stopped moving for `gripper_settle_secs`, then check
//! the grasp — fingers closed on nothing are a lost grasp, not a gripper-close.

use crate::primitives::Observation;

/// Finger motion (in g) between steps below which the fingers count as still.
const STILL_G: f64 = 0.002;
/// An opening below this after closing means the fingers closed on nothing.
const EMPTY_G: f64 = 0.02;

/// How the gripper phase stands after a step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) enum GripperOutcome {
    /// The fingers are still moving, or have not been still for long enough.
    Settling,
    /// Closed on a part.
    Closed,
    /// Opened.
    Opened,
    /// Closed on nothing.
    Empty,
}

/// A gripper command waiting for the fingers to settle.
#[derive(Debug, Clone, Copy)]
pub(super) struct GripperPhase {
    /// The commanded opening g ∈ [0, 1].
    g: f64,
    /// Robot time since which the fingers have been still, s.
    since_secs: f64,
    /// The opening at that time.
    last_g: f64,
}

impl GripperPhase {
    /// A phase commanding `g`, starting in the state `obs`.
    pub(super) fn new(g: f64, obs: &Observation) -> Self {
        GripperPhase {
            g,
            since_secs: obs.time_secs,
            last_g: obs.gripper_g,
        }
    }

    /// The commanded opening.
    pub(super) fn target(&self) -> f64 {
        self.g
    }

    /// One step.
    pub(super) fn step(&mut self, obs: &Observation, settle_secs: f64) -> GripperOutcome {
        if (obs.gripper_g - self.last_g).abs() > STILL_G {
            self.since_secs = obs.time_secs;
            self.last_g = obs.gripper_g;
            GripperOutcome::Settling
        } else if obs.time_secs - self.since_secs > settle_secs {
            if self.g >= 0.5 {
                GripperOutcome::Opened
            } else if obs.gripper_g < EMPTY_G {
                GripperOutcome::Empty
            } else {
                GripperOutcome::Closed
            }
        } else {
            GripperOutcome::Settling
        }
    }
}
