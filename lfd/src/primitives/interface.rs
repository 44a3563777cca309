//! The interface of EC primitives (paper Sec. IV-B, V-B): sans-IO state machines stepped by the
//! executor at the supervisory rate. A primitive reads an [`Observation`] (what the robot
//! senses, never simulator ground truth; time arrives inside it) and returns a [`Step`]: the
//! compliant-controller setpoint to hold until the next step, and, when it ends, the event
//! that ended it.

use nalgebra::Isometry3;
use serde::{Deserialize, Serialize};

use ec_params::Gains;

use crate::policy::TransitionEvent;

/// What a primitive sees at one step.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Observation {
    /// Robot time, s.
    pub time_secs: f64,
    /// End-effector pose, base frame.
    pub base_from_ee: Isometry3<f64>,
    /// External wrench on the end-effector `[f τ]`, EE frame, N and N·m.
    pub wrench_ee: [f64; 6],
    /// The same wrench in the base frame.
    pub wrench_base: [f64; 6],
    /// Gripper opening g ∈ [0, 1].
    pub gripper_g: f64,
}

/// A setpoint for the compliant controller.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Setpoint {
    /// Goal pose `T_BG`, base frame.
    pub base_from_goal: Isometry3<f64>,
    /// Stiffness profile, damping, twist and wrench limits (Table I, or a profile of Table V).
    pub compliance: Gains,
    /// Gripper target g ∈ [0, 1], when the primitive commands the gripper.
    pub gripper_g: Option<f64>,
}

/// The result of one step.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Step {
    pub setpoint: Setpoint,
    /// Set when the primitive has ended, with the event that ended it.
    pub event: Option<TransitionEvent>,
}

impl Step {
    /// The step of a primitive that heads for `goal` with `compliance` while running, and
    /// holds the observed pose once it has ended (or before it has a goal).
    pub fn toward(
        obs: &Observation,
        goal: Option<Isometry3<f64>>,
        compliance: Gains,
        event: Option<TransitionEvent>,
    ) -> Step {
        let base_from_goal = match (event, goal) {
            (None, Some(g)) => g,
            _ => obs.base_from_ee,
        };
        Step {
            setpoint: Setpoint {
                base_from_goal,
                compliance,
                gripper_g: None,
            },
            event,
        }
    }
}

/// An EC primitive.
pub trait Primitive {
    /// One step at the supervisory rate.
    fn step(&mut self, obs: &Observation) -> Step;
    /// Whether it waits for a wrist-camera frame (it holds its pose until one is given).
    fn wants_frame(&self) -> bool {
        false
    }
    /// The frame it asked for, taken off the control tick.
    fn give_frame(&mut self, _frame: super::Frame) {}
}
