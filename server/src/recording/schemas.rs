//! The message types of a recording and their JSON Schemas.
//!
//! The `foxglove.*` types follow Foxglove's published well-known schemas (JSON encoding); the
//! `ecstudio.*` ones are ours.

use serde::{Deserialize, Serialize};

/// Topic names.
pub mod topic {
    pub const EE_POSE: &str = "/ee_pose";
    pub const TF: &str = "/tf";
    pub const JOINT_STATES: &str = "/joint_states";
    pub const WRENCH: &str = "/wrench";
    pub const GRIPPER: &str = "/gripper";
    pub const SETPOINT: &str = "/setpoint";
    pub const EVENTS: &str = "/events";
    pub const LOG: &str = "/log";
}

/// Foxglove's `Time`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Time {
    pub sec: u32,
    pub nsec: u32,
}

impl Time {
    pub fn from_ns(ns: u64) -> Self {
        Time {
            sec: (ns / 1_000_000_000) as u32,
            nsec: (ns % 1_000_000_000) as u32,
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Vector3 {
    pub x: f64,
    pub y: f64,
    pub z: f64,
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Quaternion {
    pub x: f64,
    pub y: f64,
    pub z: f64,
    pub w: f64,
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Pose {
    pub position: Vector3,
    pub orientation: Quaternion,
}

/// `foxglove.PoseInFrame`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PoseInFrame {
    pub timestamp: Time,
    pub frame_id: String,
    pub pose: Pose,
}

/// `foxglove.FrameTransform`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FrameTransform {
    pub timestamp: Time,
    pub parent_frame_id: String,
    pub child_frame_id: String,
    pub translation: Vector3,
    pub rotation: Quaternion,
}

/// `foxglove.Log`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Log {
    pub timestamp: Time,
    /// 1 debug, 2 info, 3 warning, 4 error, 5 fatal.
    pub level: u8,
    pub message: String,
    pub name: String,
    pub file: String,
    pub line: u32,
}

/// `ecstudio.JointState`: arm joints, and the tick's compute time.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct JointState {
    pub time_secs: f64,
    pub tick: u64,
    /// rad
    pub q: [f64; 7],
    /// rad/s
    pub dq: [f64; 7],
    /// N·m, commanded
    pub tau_cmd: [f64; 7],
    pub compute_ns: u64,
    pub overrun: bool,
}

/// `ecstudio.Wrench`: external wrench on the EE `[fx fy fz tx ty tz]`, N and N·m, about the
/// TCP, tared of the hand's weight.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Wrench {
    pub time_secs: f64,
    pub wrench_ee: [f64; 6],
    pub wrench_base: [f64; 6],
}

/// `ecstudio.Gripper`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Gripper {
    pub time_secs: f64,
    pub opening_m: f64,
    pub g: f64,
    pub command_g: f64,
    pub state: robot_bridge::GripperState,
}

/// `ecstudio.ControllerSetpoint`: the goal the controller heads to, its desired pose T*
/// after twist and wrench limiting, and the mode.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ControllerSetpoint {
    pub time_secs: f64,
    pub mode: robot_bridge::ControlMode,
    pub goal: Pose,
    pub desired: Pose,
}

/// `ecstudio.CellEvent`.
pub type CellEvent = robot_bridge::CellEvent;

/// The JSON Schema text for each schema name.
pub fn json_schema(name: &str) -> &'static str {
    match name {
        "foxglove.PoseInFrame" => POSE_IN_FRAME,
        "foxglove.FrameTransform" => FRAME_TRANSFORM,
        "foxglove.Log" => LOG,
        "ecstudio.JointState" => JOINT_STATE,
        "ecstudio.Wrench" => WRENCH,
        "ecstudio.Gripper" => GRIPPER,
        "ecstudio.ControllerSetpoint" => CONTROLLER_SETPOINT,
        _ => CELL_EVENT,
    }
}

const POSE_IN_FRAME: &str = concat!(
    r#"{"title":"foxglove.PoseInFrame","description":"A timestamped pose for an object or reference frame in 3D space","type":"object","properties":{"timestamp":"#,
    r#"{"type":"object","properties":{"sec":{"type":"integer","minimum":0},"nsec":{"type":"integer","minimum":0,"maximum":999999999}}},"#,
    r#""frame_id":{"type":"string"},"pose":{"type":"object","properties":{"position":{"type":"object","properties":{"x":{"type":"number"},"y":{"type":"number"},"z":{"type":"number"}}},"orientation":{"type":"object","properties":{"x":{"type":"number"},"y":{"type":"number"},"z":{"type":"number"},"w":{"type":"number"}}}}}}}"#
);

const FRAME_TRANSFORM: &str = concat!(
    r#"{"title":"foxglove.FrameTransform","description":"A transform between two reference frames in 3D space","type":"object","properties":{"timestamp":"#,
    r#"{"type":"object","properties":{"sec":{"type":"integer","minimum":0},"nsec":{"type":"integer","minimum":0,"maximum":999999999}}},"#,
    r#""parent_frame_id":{"type":"string"},"child_frame_id":{"type":"string"},"translation":{"type":"object","properties":{"x":{"type":"number"},"y":{"type":"number"},"z":{"type":"number"}}},"rotation":{"type":"object","properties":{"x":{"type":"number"},"y":{"type":"number"},"z":{"type":"number"},"w":{"type":"number"}}}}}"#
);

const LOG: &str = concat!(
    r#"{"title":"foxglove.Log","description":"A log message","type":"object","properties":{"timestamp":"#,
    r#"{"type":"object","properties":{"sec":{"type":"integer","minimum":0},"nsec":{"type":"integer","minimum":0,"maximum":999999999}}},"#,
    r#""level":{"type":"integer","enum":[0,1,2,3,4,5]},"message":{"type":"string"},"name":{"type":"string"},"file":{"type":"string"},"line":{"type":"integer","minimum":0}}}"#
);

const JOINT_STATE: &str = r#"{"title":"ecstudio.JointState","type":"object","properties":{"time_secs":{"type":"number"},"tick":{"type":"integer"},"q":{"type":"array","items":{"type":"number"}},"dq":{"type":"array","items":{"type":"number"}},"tau_cmd":{"type":"array","items":{"type":"number"}},"compute_ns":{"type":"integer"},"overrun":{"type":"boolean"}}}"#;
const WRENCH: &str = r#"{"title":"ecstudio.Wrench","description":"External wrench on the end-effector about the TCP, N and N·m, tared","type":"object","properties":{"time_secs":{"type":"number"},"wrench_ee":{"type":"array","items":{"type":"number"}},"wrench_base":{"type":"array","items":{"type":"number"}}}}"#;
const GRIPPER: &str = r#"{"title":"ecstudio.Gripper","type":"object","properties":{"time_secs":{"type":"number"},"opening_m":{"type":"number"},"g":{"type":"number"},"command_g":{"type":"number"},"state":{"type":"string","enum":["moving","open","closed","holding"]}}}"#;
const CONTROLLER_SETPOINT: &str = r#"{"title":"ecstudio.ControllerSetpoint","type":"object","properties":{"time_secs":{"type":"number"},"mode":{"type":"string"},"goal":{"type":"object"},"desired":{"type":"object"}}}"#;
const CELL_EVENT: &str = r#"{"title":"ecstudio.CellEvent","type":"object","properties":{"time_secs":{"type":"number"},"kind":{"type":"object"}}}"#;
