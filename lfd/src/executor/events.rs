//! What the executor reports as it runs, and where it stands.

use serde::{Deserialize, Serialize};

use super::correction::CorrectionRequest;
use crate::policy::{PrimitiveKind, TransitionEvent};

/// What the executor reports as it runs (for recordings and the browser).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", tag = "type")]
pub enum ExecEvent {
    NodeStarted {
        node: String,
        kind: PrimitiveKind,
        time_secs: f64,
    },
    FunnelStarted {
        node: String,
        direction: [f64; 3],
        time_secs: f64,
    },
    NodeEnded {
        node: String,
        event: TransitionEvent,
        time_secs: f64,
        /// TCP position when it ended, base frame, m.
        position_m: [f64; 3],
    },
    /// A plane node's visual servo on the surface is done: how many frames it looked at, how
    /// far it slid the hand, and why it stopped.
    Servoed {
        node: String,
        looks: usize,
        moved_m: f64,
        report: String,
        time_secs: f64,
    },
    /// A corrected node's recovery has been replayed; its EC motion starts.
    Recovered {
        node: String,
        time_secs: f64,
    },
    CorrectionRequested(CorrectionRequest),
    /// The gripper opened after the last node (the policy lets go at the end).
    Released {
        time_secs: f64,
        /// TCP position when it had opened, base frame, m.
        position_m: [f64; 3],
    },
    Finished {
        time_secs: f64,
    },
}

/// Where execution stands.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", tag = "status")]
pub enum Status {
    Running,
    /// The last node ran to its end.
    Finished,
    /// Stopped in a safe hold, waiting for a correction.
    NeedsCorrection(Box<CorrectionRequest>),
}
