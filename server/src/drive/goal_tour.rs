//! A tour of goal poses, each held for a while: free-space motion for benchmarks, experiments
//! and recordings.

use nalgebra::{Isometry3, Translation3};
use robot_bridge::{Command, Flow, Gains, RobotState, Setpoint, SetpointSource};

/// Visits goal poses in turn, each for `dwell_secs`, with the given gains; then finishes.
#[derive(Debug, Clone)]
pub struct GoalTour {
    goals: Vec<Isometry3<f64>>,
    gains: Gains,
    dwell_secs: f64,
    started_secs: Option<f64>,
}

impl GoalTour {
    pub fn new(goals: Vec<Isometry3<f64>>, gains: Gains, dwell_secs: f64) -> Self {
        GoalTour {
            goals,
            gains,
            dwell_secs,
            started_secs: None,
        }
    }

    /// A tour of the corners of a 10 cm square at and above `start` (free space, never
    /// lower than the start), back to start.
    pub fn square_around(start: Isometry3<f64>, gains: Gains, dwell_secs: f64) -> Self {
        let offsets = [
            (0.05, 0.05, 0.02),
            (0.05, -0.05, 0.05),
            (-0.05, -0.05, 0.02),
            (-0.05, 0.05, 0.05),
            (0.0, 0.0, 0.0),
        ];
        let goals = offsets
            .iter()
            .map(|&(x, y, z)| Translation3::new(x, y, z) * start)
            .collect();
        GoalTour::new(goals, gains, dwell_secs)
    }

    /// Total length, s.
    pub fn duration_secs(&self) -> f64 {
        self.goals.len() as f64 * self.dwell_secs
    }
}

impl SetpointSource for GoalTour {
    fn poll(
        &mut self,
        state: &RobotState,
        send: &mut dyn FnMut(Command) -> robot_bridge::Result<()>,
    ) -> Flow {
        let t0 = *self.started_secs.get_or_insert(state.time_secs);
        let i = ((state.time_secs - t0) / self.dwell_secs) as usize;
        let Some(goal) = self.goals.get(i) else {
            return Flow::Finished;
        };
        match send(Command::Setpoint(Setpoint {
            base_from_goal: *goal,
            gains: self.gains,
        })) {
            Ok(()) => Flow::Continue,
            Err(_) => Flow::Finished,
        }
    }
}
