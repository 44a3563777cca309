//! The robot side of EC Studio: the [`Robot`] trait, the simulated MuJoCo cell, the 1 kHz
//! control loop, the paper's Cartesian compliant controller and the safety supervisor.
//!
//! Only this crate touches MuJoCo. It knows nothing of policies (`lfd`) or HTTP (`server`).
//!
//! - [`robot`](Robot): the trait and its fixed-size vocabulary (state, setpoint, command), and
//!   why a robot stopped ([`StopReason`]);
//! - [`control`]: the compliant controller, the safety supervisor, the force record;
//! - [`sim`]: the MuJoCo cell;
//! - [`runtime`]: the 1 kHz loop, its queues, telemetry and events;
//! - [`render`]: the scene and its cameras drawn headless with wgpu (colour and depth).

pub mod control;
mod error;
pub mod math;
pub mod render;
mod robot;
pub mod runtime;
pub mod sim;
mod stop;

pub use control::{
    CONTROLLER_TOLERANCE, FORCE_FILTER_SECS, ForceMonitor, ForceRecord, SupervisorConfig,
};
pub use ec_params::{Gains, PROFILES, Profile, profile};
pub use error::{Error, Result};
pub use robot::{
    ARM_DOF, CameraFrame, Command, ControlMode, GRIPPER_MAX_OPENING_M, GripperReading,
    GripperState, Robot, RobotState, Setpoint,
};
pub use runtime::{
    CellEvent, CellEventKind, CellHandle, Flow, LatenessHistogram, LatenessSummary, LiveSource,
    LoopConfig, LoopIo, LoopReport, LoopStats, Pacing, RealTimeGrant, RealTimeOptions, Retired,
    Retirement, Sample, SetpointSource, SourceControl, SourceSwitch, TelemetryRing, prepare_thread,
    source_switch, unlock_memory,
};
pub use sim::{CellConfig, SensorModel, SimCell, SimFault};
pub use stop::{NonFiniteSource, StopReason};
