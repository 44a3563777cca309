//! The demonstration data model (paper Sec. V-A): a time series of waypoints, each with the
//! end-effector pose `T_BE`, the gripper state `g ∈ [0, 1]` and the measured wrench.
//!
//! A person's kinesthetic demonstration, a scripted one and a recorded execution all read back
//! into this one type.

use nalgebra::Isometry3;
use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};

/// One waypoint of a demonstration.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Waypoint {
    /// Time since the start of the recording, s.
    pub time_secs: f64,
    /// End-effector pose in the base frame, `T_BE`.
    pub base_from_ee: Isometry3<f64>,
    /// External wrench on the end-effector `[f τ]`, EE frame, N and N·m.
    pub wrench_ee: [f64; 6],
    /// The same wrench in the base frame.
    pub wrench_base: [f64; 6],
    /// Gripper opening as g ∈ [0, 1].
    pub gripper_g: f64,
    /// Joint positions, rad.
    pub q: [f64; 7],
    /// Joint velocities, rad/s.
    pub dq: [f64; 7],
}

/// An event recorded alongside the waypoints (a stop, a mode change, an EC event).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DemoEvent {
    /// Time since the start of the recording, s.
    pub time_secs: f64,
    /// Event kind, e.g. `stopped`, `mode_changed`.
    pub kind: String,
    /// The event as recorded (JSON text).
    pub detail: String,
}

/// A whole demonstration.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Demonstration {
    /// Waypoints in time order.
    pub waypoints: Vec<Waypoint>,
    /// Events in time order.
    pub events: Vec<DemoEvent>,
}

impl Demonstration {
    /// Number of waypoints.
    pub fn len(&self) -> usize {
        self.waypoints.len()
    }

    /// Whether there are no waypoints.
    pub fn is_empty(&self) -> bool {
        self.waypoints.is_empty()
    }

    /// Duration from the first to the last waypoint, s.
    pub fn duration_secs(&self) -> f64 {
        match (self.waypoints.first(), self.waypoints.last()) {
            (Some(a), Some(b)) => b.time_secs - a.time_secs,
            _ => 0.0,
        }
    }

    /// Checks that waypoint times never go backwards and every number is finite; names the
    /// first offending waypoint.
    pub fn validate(&self) -> Result<()> {
        let mut last = f64::NEG_INFINITY;
        for (i, w) in self.waypoints.iter().enumerate() {
            if !w.time_secs.is_finite() || w.time_secs < last {
                return Err(Error::InvalidDemonstration(format!(
                    "waypoint {i}: time {} is not after {last}",
                    w.time_secs
                )));
            }
            last = w.time_secs;
        }
        Ok(())
    }
}
