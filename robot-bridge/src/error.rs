//! Errors of the robot side. Each names what is wrong and where, so a technician can act on it.

use std::path::PathBuf;

/// Everything that can go wrong in `robot-bridge`.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// The MJCF scene file does not exist or cannot be read.
    #[error("scene file {path}: {reason}")]
    SceneUnreadable { path: PathBuf, reason: String },
    /// MuJoCo rejected the MJCF (syntax, missing include, bad attribute).
    #[error("scene file {path} does not compile: {reason}")]
    SceneInvalid { path: PathBuf, reason: String },
    /// The scene compiles but lacks an element the cell needs (a joint, site, sensor…).
    #[error("scene file {path}: missing {kind} named '{name}' (the robot model must provide it)")]
    SceneMissing {
        path: PathBuf,
        kind: &'static str,
        name: String,
    },
    /// A gain, threshold or profile of the paper's tables that is out of range or unknown.
    #[error(transparent)]
    Params(#[from] ec_params::Error),
    /// A supervisor or cell parameter is out of its valid range.
    #[error("parameter {name} = {value}: {reason}")]
    InvalidParameter {
        name: String,
        value: String,
        reason: &'static str,
    },
    /// A command that cannot be executed (non-finite pose, gripper outside [0, 1], …).
    #[error("command rejected: {field}: {reason}")]
    InvalidCommand { field: &'static str, reason: String },
    /// The setpoint queue into the control loop is full (the loop is not draining it).
    #[error("the control loop's command queue is full; is the loop running?")]
    QueueFull,
    /// The control loop thread has ended.
    #[error("the control loop is not running")]
    LoopStopped,
    /// No camera frame could be rendered (no graphics adapter, an unknown camera…).
    #[error("no camera frame: {0}")]
    Render(#[from] crate::render::RenderError),
}

/// Result with this crate's [`Error`].
pub type Result<T, E = Error> = std::result::Result<T, E>;
