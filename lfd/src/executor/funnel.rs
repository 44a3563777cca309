//! The funnel after a free-space primitive that expects making-contact (paper Sec. V-F): the
//! hand moves along the anticipated constraint direction of the next EC (into the plane, along
//! the translation) until the contact force along it exceeds `contact_n`, or gives up after
//! `funnel_max_m` (no-contact). Its goal runs ahead of the hand at the approach speed, at most
//! 1 cm ahead, so that the surface is met within the wrench limit. Across the direction the goal
//! stays where the free-space primitive ended (its last waypoint, aligned), orientation and all:
//! the hand lagging its goal when the funnel begins, or pushed aside on the way, is brought
//! back (the goal waits for it) instead of being taken for where the contact is to be made.

use nalgebra::{Isometry3, Translation3, Vector3};

use super::config::ExecutorConfig;
use crate::policy::TransitionEvent;
use crate::primitives::{Observation, Step};

/// How far the funnel's goal may run ahead of the hand, m.
const MAX_LEAD_M: f64 = 0.01;
/// The goal advances only while the hand is this close to it across the direction, m: a hand
/// still catching up with the free-space primitive's end (a compliant controller lags its goal
/// by a millimetre or two on the way down) meets the surface where it was sent, not beside it…
const ACROSS_M: f64 = 0.001;
/// …but for no longer than this in all, s (a hand held off by friction would wait for ever).
const ACROSS_WAIT_SECS: f64 = 1.0;

/// A funnel under way.
#[derive(Debug, Clone, Copy)]
pub(super) struct Funnel {
    /// The direction it moves along, base frame (unit).
    dir: Vector3<f64>,
    /// Where it began: the free-space primitive's last goal, base frame.
    anchor: Isometry3<f64>,
    /// The goal's distance along `dir` from `from`, m.
    goal_m: f64,
    /// Robot time of the last step, s.
    last_secs: f64,
    /// How long the goal has waited for the hand in all, s.
    waited_secs: f64,
}

impl Funnel {
    /// A funnel along `dir` from `anchor` (where the free-space primitive ended), the hand as
    /// `obs` sees it.
    pub(super) fn new(dir: Vector3<f64>, anchor: Isometry3<f64>, obs: &Observation) -> Self {
        let along = (obs.base_from_ee.translation.vector - anchor.translation.vector).dot(&dir);
        Funnel {
            dir,
            anchor,
            goal_m: along.max(0.0),
            waited_secs: 0.0,
            last_secs: obs.time_secs,
        }
    }

    /// One step: the goal ahead along the direction, and making-contact or no-contact when
    /// the funnel has ended.
    pub(super) fn step(&mut self, obs: &Observation, c: &ExecutorConfig) -> Step {
        let p = obs.base_from_ee.translation.vector;
        let f = Vector3::new(obs.wrench_base[0], obs.wrench_base[1], obs.wrench_base[2]);
        let along = (p - self.anchor.translation.vector).dot(&self.dir);
        let event = if -f.dot(&self.dir) > c.contact_n {
            Some(TransitionEvent::MakingContact)
        } else if along > c.funnel_max_m {
            Some(TransitionEvent::NoContact)
        } else {
            None
        };
        let dt = (obs.time_secs - self.last_secs).clamp(0.0, 0.1);
        let off = self.anchor.translation.vector - p;
        let across = off - self.dir * off.dot(&self.dir);
        if across.norm() > ACROSS_M && self.waited_secs < ACROSS_WAIT_SECS {
            self.waited_secs += dt;
        } else {
            self.goal_m = (self.goal_m + c.approach_speed_m_s * dt).min(along + MAX_LEAD_M);
        }
        self.last_secs = obs.time_secs;
        let goal = Translation3::from(self.dir * self.goal_m) * self.anchor;
        let mut s = Step::toward(obs, Some(goal), c.free_space.compliance, None);
        s.event = event;
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::UnitQuaternion;

    fn at(t: f64, p: Vector3<f64>) -> Observation {
        Observation {
            time_secs: t,
            base_from_ee: Isometry3::from_parts(Translation3::from(p), UnitQuaternion::identity()),
            wrench_ee: [0.0; 6],
            wrench_base: [0.0; 6],
            gripper_g: 0.2,
        }
    }

    #[test]
    fn the_goal_stays_on_the_line_from_where_free_space_ended_and_waits_for_a_lagging_hand() {
        let c = ExecutorConfig::default();
        let anchor = Isometry3::from_parts(
            Translation3::new(0.5, 0.0, 0.2),
            UnitQuaternion::from_euler_angles(0.1, 0.0, 0.0),
        );
        let down = -Vector3::z();
        // The hand 2 mm beside where free space ended (a compliant controller lagging).
        let lagging = Vector3::new(0.502, 0.0, 0.2);
        let mut f = Funnel::new(down, anchor, &at(0.0, lagging));
        let mut goal = anchor;
        for k in 1..50 {
            goal = f
                .step(&at(k as f64 * 0.01, lagging), &c)
                .setpoint
                .base_from_goal;
            // Across the direction, orientation and all: where free space ended.
            assert!((goal.translation.x - 0.5).abs() < 1e-12 && goal.translation.y.abs() < 1e-12);
            assert!(goal.rotation.angle_to(&anchor.rotation) < 1e-12);
        }
        // It waited for the hand rather than going down beside the line.
        assert!(
            (goal.translation.z - 0.2).abs() < 1e-9,
            "went down {:.2} mm",
            (0.2 - goal.translation.z) * 1e3
        );
        // With the hand on the line it goes down at the approach speed.
        let on_line = Vector3::new(0.5, 0.0, 0.2);
        for k in 50..100 {
            goal = f
                .step(&at(k as f64 * 0.01, on_line), &c)
                .setpoint
                .base_from_goal;
        }
        let down_m = 0.2 - goal.translation.z;
        assert!(
            (down_m - 0.5 * c.approach_speed_m_s).abs() < 0.002,
            "went down {:.1} mm in 0.5 s",
            down_m * 1e3
        );
    }
}
