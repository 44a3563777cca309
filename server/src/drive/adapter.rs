//! The adapter between the teaching core and the robot: the robot's state as a primitive's
//! observation, a primitive's step as controller commands. The one place where the two
//! vocabularies meet; the gains are one type on both sides (`ec_params::Gains`).

use lfd::primitives::{Observation, Step};
use robot_bridge::{Command, RobotState, Setpoint};

/// What the robot senses, as a primitive's observation.
pub fn observation(state: &RobotState) -> Observation {
    Observation {
        time_secs: state.time_secs,
        base_from_ee: state.base_from_ee,
        wrench_ee: state.wrench_ee,
        wrench_base: state.wrench_base,
        gripper_g: state.gripper.g,
    }
}

/// Sends a step to the robot: its setpoint, and the gripper target when it names one that
/// differs from `last_gripper` (updated). The error says which command was refused.
pub fn send_step(
    step: &Step,
    last_gripper: &mut Option<f64>,
    send: &mut dyn FnMut(Command) -> robot_bridge::Result<()>,
) -> Result<(), String> {
    let sp = Setpoint {
        base_from_goal: step.setpoint.base_from_goal,
        gains: step.setpoint.compliance,
    };
    send(Command::Setpoint(sp)).map_err(|e| format!("the robot refused a setpoint: {e}"))?;
    if let Some(g) = step.setpoint.gripper_g
        && *last_gripper != Some(g)
    {
        *last_gripper = Some(g);
        send(Command::Gripper { g }).map_err(|e| format!("the gripper refused g = {g}: {e}"))?;
    }
    Ok(())
}

/// A wrist-camera frame as `lfd` takes it, with the hand's pose it was taken at. No frame (a
/// backend without a camera, a failed render) is given as an empty one: the aligner reports
/// it and the primitive holds.
pub fn frame(
    frame: robot_bridge::Result<robot_bridge::CameraFrame>,
    base_from_ee: nalgebra::Isometry3<f64>,
) -> lfd::primitives::Frame {
    let (size_px, rgb, depth_m) = match frame {
        Ok(f) => (f.size_px, f.rgb, f.depth_m),
        Err(e) => {
            tracing::warn!("no wrist camera frame: {e}");
            ((0, 0), Vec::new(), Vec::new())
        }
    };
    lfd::primitives::Frame {
        size_px,
        rgb,
        depth_m,
        base_from_ee,
    }
}
