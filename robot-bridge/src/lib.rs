//! The robot side of EC Studio: the [`Robot`] trait, the simulated MuJoCo cell, the 1 kHz
//! control loop, the paper's Cartesian compliant controller and the safety supervisor.
//!
//! Only this crate touches MuJoCo. It knows nothing of policies (`lfd`) or HTTP (`server`).

pub mod control_loop;
pub mod controller;
pub mod error;
pub mod events;
pub mod force_monitor;
pub mod math;
pub mod params;
pub mod robot;
pub mod scene;
pub mod sim_cell;
pub mod supervisor;
pub mod teaching_hand;
pub mod telemetry;

pub use control_loop::{
    CellHandle, Flow, LoopConfig, LoopIo, LoopReport, LoopStats, Pacing, SetpointSource,
};
pub use error::{Error, Result};
pub use events::{CellEvent, CellEventKind};
pub use force_monitor::{CONTROLLER_TOLERANCE, FORCE_FILTER_SECS, ForceMonitor, ForceRecord};
pub use params::{Gains, Profile};
pub use robot::{Command, ControlMode, GripperReading, GripperState, Robot, RobotState, Setpoint};
pub use sim_cell::{CellConfig, SimCell, SimFault};
pub use supervisor::{StopReason, SupervisorConfig};
pub use telemetry::{Sample, TelemetryRing};
