//! Recordings: demonstrations and executions as MCAP files, written while they happen.
//!
//! Channels (JSON messages; Foxglove's well-known schemas where one exists, so a recording
//! opens in Foxglove and in the official MCAP readers):
//!
//! | topic            | schema                     | per     |
//! |------------------|----------------------------|---------|
//! | `/ee_pose`       | `foxglove.PoseInFrame`     | tick    |
//! | `/tf`            | `foxglove.FrameTransform`  | tick    |
//! | `/joint_states`  | `ecstudio.JointState`      | tick    |
//! | `/wrench`        | `ecstudio.Wrench`          | tick    |
//! | `/gripper`       | `ecstudio.Gripper`         | tick    |
//! | `/setpoint`      | `ecstudio.ControllerSetpoint` | tick |
//! | `/events`        | `ecstudio.CellEvent`       | event   |
//! | `/log`           | `foxglove.Log`             | event   |
//!
//! Log time is robot time in ns. Chunks are closed and the file flushed at least once a
//! second of wall time, so a recording cut short by a crash reads back up to its last flush.

pub mod reader;
pub mod schemas;
pub mod writer;

pub use reader::{Readout, read_recording};
pub use writer::{Recorder, RecorderOptions};

/// Errors of recording and reading back.
#[derive(Debug, thiserror::Error)]
pub enum RecordingError {
    /// The file could not be created, written or read.
    #[error("recording {path}: {source}")]
    Io {
        path: String,
        source: std::io::Error,
    },
    /// The MCAP library refused (malformed file, writer misuse).
    #[error("recording {path}: not a readable MCAP file: {reason}")]
    Mcap { path: String, reason: String },
    /// The file is MCAP but lacks a channel the demonstration model needs.
    #[error("recording {path}: has no '{topic}' channel (the end-effector pose is required)")]
    MissingChannel { path: String, topic: &'static str },
    /// A message did not decode.
    #[error("recording {path}: message {index} on '{topic}' does not decode: {reason}")]
    BadMessage {
        path: String,
        topic: String,
        index: usize,
        reason: String,
    },
}
