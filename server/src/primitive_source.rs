//! The adapter between the teaching core and the robot: runs an `lfd` primitive as a
//! `robot_bridge::SetpointSource`, converting the robot's state into an observation and the
//! primitive's step into a compliant-controller setpoint. The one place where the two
//! vocabularies meet (DESIGN.md).

use lfd::policy_graph::TransitionEvent;
use lfd::primitive::{Compliance, Observation, Primitive, Step};
use robot_bridge::{Command, Flow, Gains, RobotState, Setpoint, SetpointSource};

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

/// A primitive's compliance as controller gains.
pub fn gains(c: &Compliance) -> Gains {
    Gains {
        stiffness: c.stiffness,
        damping: c.damping,
        twist_limit: c.twist_limit,
        wrench_limit: c.wrench_limit,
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
        gains: gains(&step.setpoint.compliance),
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

/// Runs one primitive until it reports its ending event (then holds) or `max_secs` pass.
#[derive(Debug)]
pub struct PrimitiveSource<P> {
    pub primitive: P,
    /// The event that ended the primitive, once it has.
    pub ended: Option<TransitionEvent>,
    /// Why the run stopped early (the robot refused a command), if it did.
    pub problem: Option<String>,
    started_secs: Option<f64>,
    max_secs: f64,
    last_step: Option<Step>,
    gripper: Option<f64>,
}

impl<P: Primitive> PrimitiveSource<P> {
    pub fn new(primitive: P, max_secs: f64) -> Self {
        PrimitiveSource {
            primitive,
            ended: None,
            problem: None,
            started_secs: None,
            max_secs,
            last_step: None,
            gripper: None,
        }
    }

    /// The last step the primitive returned.
    pub fn last_step(&self) -> Option<&Step> {
        self.last_step.as_ref()
    }
}

impl<P: Primitive> SetpointSource for PrimitiveSource<P> {
    fn poll(
        &mut self,
        state: &RobotState,
        send: &mut dyn FnMut(Command) -> robot_bridge::Result<()>,
    ) -> Flow {
        let t0 = *self.started_secs.get_or_insert(state.time_secs);
        if self.ended.is_some() || state.time_secs - t0 > self.max_secs {
            let _ = send(Command::Hold);
            return Flow::Finished;
        }
        let step = self.primitive.step(&observation(state));
        self.last_step = Some(step);
        if let Err(e) = send_step(&step, &mut self.gripper, send) {
            self.problem = Some(e);
            return Flow::Finished;
        }
        if let Some(e) = step.event {
            self.ended = Some(e);
        }
        Flow::Continue
    }
}
