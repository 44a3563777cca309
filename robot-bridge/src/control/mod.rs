//! Control of the arm: the paper's Cartesian compliant controller (Sec. V-G), the safety
//! supervisor that stops the robot, and the force record a run is judged by.

mod controller;
mod force_monitor;
mod supervisor;

pub use controller::{
    CONTROL_PERIOD_SECS, ControllerInput, ControllerState, Jacobian, JointVec, NullSpace,
    interpolate_desired, rescale_for_gains, torques,
};
pub use force_monitor::{CONTROLLER_TOLERANCE, FORCE_FILTER_SECS, ForceMonitor, ForceRecord};
pub use supervisor::{SupervisorConfig, SupervisorInput, SupervisorState, check};
