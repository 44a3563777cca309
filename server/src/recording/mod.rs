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

mod error;
pub mod reader;
pub mod schemas;
mod tail;
pub mod writer;

pub use error::RecordingError;

pub use reader::{Readout, read_recording};
pub use writer::{Recorder, RecorderOptions};
