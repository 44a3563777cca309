//! The funnel after a free-space primitive that expects making-contact (paper Sec. V-F): the
//! hand moves along the anticipated constraint direction of the next EC (into the plane, along
//! the translation) until the contact force along it exceeds `contact_n`, or gives up after
//! `funnel_max_m` (no-contact). Its goal runs ahead of the hand at the approach speed, at most
//! 1 cm ahead, so that the surface is met within the wrench limit.

use nalgebra::{Translation3, Vector3};

use super::config::ExecutorConfig;
use crate::policy::TransitionEvent;
use crate::primitives::{Observation, Step};

/// How far the funnel's goal may run ahead of the hand, m.
const MAX_LEAD_M: f64 = 0.01;

/// A funnel under way.
#[derive(Debug, Clone, Copy)]
pub(super) struct Funnel {
    /// The direction it moves along, base frame (unit).
    dir: Vector3<f64>,
    /// Where the hand was when it began, base frame, m.
    from: Vector3<f64>,
    /// The goal's distance along `dir` from `from`, m.
    goal_m: f64,
    /// Robot time of the last step, s.
    last_secs: f64,
}

impl Funnel {
    /// A funnel along `dir` from the hand's position in `obs`.
    pub(super) fn new(dir: Vector3<f64>, obs: &Observation) -> Self {
        Funnel {
            dir,
            from: obs.base_from_ee.translation.vector,
            goal_m: 0.0,
            last_secs: obs.time_secs,
        }
    }

    /// One step: the goal ahead along the direction, and making-contact or no-contact when
    /// the funnel has ended.
    pub(super) fn step(&mut self, obs: &Observation, c: &ExecutorConfig) -> Step {
        let p = obs.base_from_ee.translation.vector;
        let f = Vector3::new(obs.wrench_base[0], obs.wrench_base[1], obs.wrench_base[2]);
        let along = (p - self.from).dot(&self.dir);
        let event = if -f.dot(&self.dir) > c.contact_n {
            Some(TransitionEvent::MakingContact)
        } else if along > c.funnel_max_m {
            Some(TransitionEvent::NoContact)
        } else {
            None
        };
        let dt = (obs.time_secs - self.last_secs).clamp(0.0, 0.1);
        self.goal_m = (self.goal_m + c.approach_speed_m_s * dt).min(along + MAX_LEAD_M);
        self.last_secs = obs.time_secs;
        let goal = Translation3::from(self.dir * (self.goal_m - along)) * obs.base_from_ee;
        let mut s = Step::toward(obs, Some(goal), c.free_space.compliance, None);
        s.event = event;
        s
    }
}
