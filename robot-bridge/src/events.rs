//! Events the cell emits: stops, recoveries, mode changes. Fixed-size, so they leave the tick
//! through a bounded lock-free queue without allocating.

use serde::{Deserialize, Serialize};

use crate::robot::ControlMode;
use crate::supervisor::StopReason;

/// Something that happened in the cell, at robot time `time_secs`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CellEvent {
    /// Robot time, s.
    pub time_secs: f64,
    /// What happened.
    pub kind: CellEventKind,
}

/// The kinds of cell event.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", tag = "event")]
pub enum CellEventKind {
    /// The supervisor stopped the robot; it now holds its pose.
    Stopped { stop: StopReason },
    /// An explicit recovery: the robot holds its current pose and accepts commands again.
    Recovered,
    /// The control mode changed.
    ModeChanged { from: ControlMode, to: ControlMode },
    /// A command arrived while stopped and was ignored.
    CommandIgnoredWhileStopped,
    /// The gripper was commanded to g ∈ [0, 1].
    GripperCommanded { g: f64 },
}
