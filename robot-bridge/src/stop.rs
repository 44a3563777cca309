//! Why the robot stopped: every stop of the robot (e-stop, wrench over the hard limit, NaN,
//! instability, workspace, joint limit, joint speed, watchdog) carries the numbers that explain
//! it, in words for people through `Display`.

use ec_params::AXES;
use serde::{Deserialize, Serialize};

/// Why the robot stopped. Every variant carries the numbers that explain it.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", tag = "reason")]
pub enum StopReason {
    /// A person or program asked for an emergency stop.
    EStop,
    /// The external wrench exceeded the hard limit on one axis (0–5 = x y z rx ry rz, EE frame).
    WrenchOverLimit { axis: usize, value: f64, limit: f64 },
    /// A state value (joint position/velocity, wrench, pose) was NaN or infinite.
    NonFinite { what: NonFiniteSource },
    /// The physics became unstable (MuJoCo warned of bad positions, velocities or
    /// accelerations, or a joint moved faster than any Panda can).
    SimulationUnstable { joint_speed_rad_s: f64 },
    /// The end-effector left the configured workspace box (base frame, m).
    Workspace { position_m: [f64; 3] },
    /// A joint came within the margin of its limit.
    JointLimit {
        joint: usize,
        q_rad: f64,
        lower_rad: f64,
        upper_rad: f64,
    },
    /// A joint moved faster than its velocity limit.
    JointVelocity {
        joint: usize,
        dq_rad_s: f64,
        limit_rad_s: f64,
    },
    /// No setpoint arrived for longer than the watchdog timeout while the robot was driven.
    Watchdog {
        silence_secs: f64,
        timeout_secs: f64,
    },
}

/// Which value was not finite.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum NonFiniteSource {
    JointState,
    Wrench,
    Pose,
    Torque,
}

impl std::fmt::Display for StopReason {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            StopReason::EStop => write!(f, "emergency stop requested"),
            StopReason::WrenchOverLimit { axis, value, limit } => write!(
                f,
                "wrench {} = {value:.1} over the hard limit {limit:.1}",
                AXES.get(*axis).unwrap_or(&"?")
            ),
            StopReason::NonFinite { what } => write!(f, "non-finite value in {what:?}"),
            StopReason::SimulationUnstable { joint_speed_rad_s } => {
                write!(
                    f,
                    "simulation unstable (joint speed {joint_speed_rad_s:.1} rad/s)"
                )
            }
            StopReason::Workspace { position_m: p } => write!(
                f,
                "end-effector left the workspace at ({:.3}, {:.3}, {:.3}) m",
                p[0], p[1], p[2]
            ),
            StopReason::JointLimit {
                joint,
                q_rad,
                lower_rad,
                upper_rad,
            } => write!(
                f,
                "joint {} at {q_rad:.3} rad is near its limit [{lower_rad:.3}, {upper_rad:.3}]",
                joint + 1
            ),
            StopReason::JointVelocity {
                joint,
                dq_rad_s,
                limit_rad_s,
            } => write!(
                f,
                "joint {} moved at {dq_rad_s:.2} rad/s, over its limit {limit_rad_s:.2} rad/s",
                joint + 1
            ),
            StopReason::Watchdog {
                silence_secs,
                timeout_secs,
            } => write!(
                f,
                "setpoint producer stalled: no setpoint for {silence_secs:.3} s (timeout {timeout_secs:.3} s)"
            ),
        }
    }
}
