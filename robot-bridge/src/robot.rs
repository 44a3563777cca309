//! The `Robot` trait: what a policy may read from a robot and what it may command.
//!
//! A backend (the MuJoCo cell today, a real Panda later) implements it. Everything here is
//! `Copy` and fixed-size so that it crosses the 1 kHz tick without allocating.

use nalgebra::Isometry3;
use serde::{Deserialize, Serialize};

use ec_params::Gains;

use crate::error::{Error, Result};
use crate::math::pose_is_finite;
use crate::stop::StopReason;

/// Number of arm joints.
pub const ARM_DOF: usize = 7;

/// Opening of the Franka Hand when fully open, m (g = 1).
pub const GRIPPER_MAX_OPENING_M: f64 = 0.08;

/// What the gripper is doing, as read from its fingers.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum GripperState {
    /// Fingers moving towards the commanded opening.
    Moving,
    /// At the commanded opening, wider than closed.
    Open,
    /// Fully closed on nothing.
    Closed,
    /// Stopped short of a closing command: something is between the fingers.
    Holding,
}

/// Gripper reading.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct GripperReading {
    /// Finger opening, m (0 closed … 0.08 open).
    pub opening_m: f64,
    /// Opening as the paper's g ∈ [0, 1] (opening / 0.08 m).
    pub g: f64,
    /// Last commanded g ∈ [0, 1].
    pub command_g: f64,
    /// What the fingers are doing.
    pub state: GripperState,
}

/// How the arm is being controlled.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ControlMode {
    /// Holding the pose it had when this mode began (start-up, after recovery, no setpoint).
    Hold,
    /// Following compliant-controller setpoints.
    Track,
    /// Gravity-compensated and pulled by the kinesthetic teaching hand.
    Guided,
    /// Stopped by the safety supervisor: holding, ignoring setpoints until `recover`.
    Stopped,
}

/// Everything a policy may read from the robot at one instant.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct RobotState {
    /// Robot time, s since the cell started (simulated time in simulation).
    pub time_secs: f64,
    /// Joint positions, rad.
    pub q: [f64; ARM_DOF],
    /// Joint velocities, rad/s.
    pub dq: [f64; ARM_DOF],
    /// Commanded joint torques of the last tick, N·m.
    pub tau_cmd: [f64; ARM_DOF],
    /// End-effector (TCP) pose in the base frame.
    pub base_from_ee: Isometry3<f64>,
    /// End-effector twist `[v ω]`, base frame, m/s and rad/s.
    pub ee_twist_base: [f64; 6],
    /// External wrench on the end-effector `[f τ]` (environment on robot, about the TCP),
    /// end-effector frame, N and N·m: the F/T sensor's estimate — the tared reading through
    /// the 20 ms low-pass (`FORCE_FILTER_SECS`) — which every decision reads.
    pub wrench_ee: [f64; 6],
    /// The same estimate in the base frame.
    pub wrench_base: [f64; 6],
    /// The latest tared F/T sample, unfiltered, end-effector frame: for the controller's
    /// wrench limiting within the tick, the supervisor's hard limit and raw peaks only.
    pub raw_wrench_ee: [f64; 6],
    /// Gripper reading.
    pub gripper: GripperReading,
    /// Current control mode.
    pub mode: ControlMode,
    /// Why the robot is stopped, when `mode` is `Stopped`.
    pub stop: Option<StopReason>,
    /// Controller's desired pose `T*` (after twist- and wrench-limiting), base frame.
    pub base_from_desired: Isometry3<f64>,
    /// Goal pose `T_BG` the controller is heading to, base frame (the hold pose when holding).
    pub base_from_goal: Isometry3<f64>,
}

/// A compliant-controller setpoint: where to go and how compliantly.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Setpoint {
    /// Goal pose `T_BG` of the end-effector, base frame.
    pub base_from_goal: Isometry3<f64>,
    /// Stiffness profile, damping, twist and wrench limits.
    pub gains: Gains,
}

impl Setpoint {
    /// Rejects non-finite poses and invalid gains, naming the field.
    pub fn validate(&self) -> Result<()> {
        if !pose_is_finite(&self.base_from_goal) {
            return Err(Error::InvalidCommand {
                field: "base_from_goal",
                reason: "pose must be finite with a unit quaternion".into(),
            });
        }
        check_reach("base_from_goal", &self.base_from_goal)?;
        self.gains.validate().map_err(|e| Error::InvalidCommand {
            field: "gains",
            reason: e.to_string(),
        })
    }
}

/// Refuses a pose outside the reach box (`ec_params::REACH_MIN_M`..`REACH_MAX_M`), naming the
/// field and the axis.
fn check_reach(field: &'static str, pose: &Isometry3<f64>) -> Result<()> {
    let t = pose.translation.vector;
    let p = [t.x, t.y, t.z];
    match ec_params::outside_reach(&p) {
        None => Ok(()),
        Some(i) => Err(Error::InvalidCommand {
            field,
            reason: format!(
                "{} = {} m is outside the arm's reach [{}, {}] m",
                ["x", "y", "z"][i],
                p[i],
                ec_params::REACH_MIN_M[i],
                ec_params::REACH_MAX_M[i]
            ),
        }),
    }
}

/// Anything that may be sent to a robot.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", tag = "type", deny_unknown_fields)]
pub enum Command {
    /// Follow this setpoint (enters `Track`).
    Setpoint(Setpoint),
    /// Kinesthetic teaching: the person's hand is at this pose (enters `Guided`).
    Guide { base_from_hand: Isometry3<f64> },
    /// Let go of the arm: hold the current pose (from `Track` or `Guided`).
    Hold,
    /// Gripper target g ∈ [0, 1] (0 closed, 1 open at 80 mm).
    Gripper { g: f64 },
    /// Emergency stop: hold now, and stay held until `Recover`.
    EStop,
    /// Explicit recovery from a stop: hold the current pose and accept commands again.
    Recover,
    /// Tare the F/T sensor: average its reading over the next `window_secs` (the arm at rest)
    /// and subtract that from then on. Ends with a `Tared` event.
    Tare { window_secs: f64 },
}

impl Command {
    /// Checks the command's numbers before it is queued, naming the bad field.
    pub fn validate(&self) -> Result<()> {
        match self {
            Command::Setpoint(s) => s.validate(),
            Command::Guide { base_from_hand } if !pose_is_finite(base_from_hand) => {
                Err(Error::InvalidCommand {
                    field: "base_from_hand",
                    reason: "pose must be finite with a unit quaternion".into(),
                })
            }
            Command::Guide { base_from_hand } => check_reach("base_from_hand", base_from_hand),
            Command::Gripper { g } if !(0.0..=1.0).contains(g) => Err(Error::InvalidCommand {
                field: "g",
                reason: format!("{g} is outside [0, 1]"),
            }),
            Command::Tare { window_secs } => crate::sim::check_tare_window(*window_secs),
            _ => Ok(()),
        }
    }
}

/// A camera frame from the wrist RGB-D camera.
#[derive(Debug, Clone, PartialEq)]
pub struct CameraFrame {
    /// Width and height, px.
    pub size_px: (u32, u32),
    /// RGB bytes, row-major, 3 per pixel.
    pub rgb: Vec<u8>,
    /// Metric depth, m, row-major.
    pub depth_m: Vec<f32>,
}

/// A robot that a policy drives: a real arm or the simulated cell.
///
/// `tick` advances one control period (1 ms): it reads the sensors, runs the safety supervisor
/// and the compliant controller, and applies torques. On a real arm it returns when the next
/// 1 kHz cycle has been served; in simulation it steps physics once.
pub trait Robot {
    /// The state as of the last tick.
    fn state(&self) -> &RobotState;
    /// Applies a command at the next tick. Invalid commands are rejected and change nothing.
    fn command(&mut self, command: &Command) -> Result<()>;
    /// Runs one control period.
    fn tick(&mut self);
    /// A frame from the wrist camera, when the backend has one.
    fn camera_frame(&mut self) -> Result<CameraFrame>;
}
