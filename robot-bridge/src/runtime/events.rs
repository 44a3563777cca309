//! Events the cell emits: stops, recoveries, mode changes. Fixed-size, so they leave the tick
//! through a bounded lock-free queue without allocating.

use serde::{Deserialize, Serialize};

use crate::robot::ControlMode;
use crate::stop::StopReason;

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
    /// The F/T sensor was tared: `force_n` is the force part of the tare, sensor frame, N.
    Tared { force_n: [f64; 3] },
}

impl std::fmt::Display for CellEventKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            CellEventKind::Stopped { stop } => write!(f, "robot stopped: {stop}"),
            CellEventKind::Recovered => write!(f, "recovered from the stop"),
            CellEventKind::ModeChanged { from, to } => write!(f, "mode {from:?} → {to:?}"),
            CellEventKind::CommandIgnoredWhileStopped => {
                write!(f, "commands are ignored while stopped (recover first)")
            }
            CellEventKind::GripperCommanded { g } => write!(f, "gripper to g = {g:.2}"),
            CellEventKind::Tared { force_n: t } => {
                write!(f, "F/T tared at [{:.2}, {:.2}, {:.2}] N", t[0], t[1], t[2])
            }
        }
    }
}

impl CellEventKind {
    /// Severity for logs: 1 debug, 2 info, 3 warning, 4 error (Foxglove's levels).
    pub fn level(&self) -> u8 {
        match self {
            CellEventKind::Stopped { .. } => 4,
            CellEventKind::CommandIgnoredWhileStopped => 3,
            CellEventKind::Recovered
            | CellEventKind::GripperCommanded { .. }
            | CellEventKind::Tared { .. } => 2,
            CellEventKind::ModeChanged { .. } => 1,
        }
    }
}
