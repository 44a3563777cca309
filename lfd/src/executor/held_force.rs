//! The force held while a node expects breaking-contact (paper Sec. V-F): a force of `hold_n`
//! along the admissible direction of the next EC, so that the constraint giving way is felt
//! at once. The goal's component along the direction stays `hold_n / K` ahead of the hand; it
//! starts at the hand and advances at most at the approach speed, so that when the
//! constraint gives way the hand follows at that speed and meets what is next (the floor the
//! part drops onto) within the wrench limit.

use nalgebra::{Isometry3, Translation3, Vector3};

use super::config::ExecutorConfig;
use crate::primitives::{Observation, Step};

/// A held force along a direction.
#[derive(Debug, Clone, Copy)]
pub(super) struct HeldForce {
    /// The direction the force is kept along, base frame (unit).
    dir: Vector3<f64>,
    /// The held goal's coordinate along `dir`, m, and the robot time it was set, s.
    goal: Option<(f64, f64)>,
}

impl HeldForce {
    /// A force to be held along `dir`.
    pub(super) fn along(dir: Vector3<f64>) -> Self {
        HeldForce { dir, goal: None }
    }

    /// Moves `step`'s goal along the direction to keep the force (its other components stay).
    pub(super) fn apply(&mut self, step: &mut Step, obs: &Observation, c: &ExecutorConfig) {
        let d = self.dir;
        let p = obs.base_from_ee.translation.vector;
        let k = step.setpoint.compliance.stiffness[0].max(1.0);
        let limit = step.setpoint.compliance.wrench_limit[0];
        let hold_n = c.hold_n(limit);
        let want = p.dot(&d) + hold_n / k;
        let along = match self.goal {
            Some((prev, at)) => {
                let dt = (obs.time_secs - at).clamp(0.0, 0.1);
                want.min(prev + c.approach_speed_m_s * dt)
            }
            None => p.dot(&d),
        };
        self.goal = Some((along, obs.time_secs));
        let g = step.setpoint.base_from_goal.translation.vector;
        let g = g + d * (along - g.dot(&d));
        step.setpoint.base_from_goal =
            Isometry3::from_parts(Translation3::from(g), step.setpoint.base_from_goal.rotation);
    }
}
