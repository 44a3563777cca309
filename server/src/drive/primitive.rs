//! One `lfd` primitive run as the loop's in-loop source (the trackers' tests in the cell).

use lfd::policy::TransitionEvent;
use lfd::primitives::{Primitive, Step};
use robot_bridge::{Command, Flow, RobotState, SetpointSource};

use super::adapter::{observation, send_step};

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
    /// The hand's pose at the last poll (where a frame asked for then is taken from).
    last_pose: nalgebra::Isometry3<f64>,
}

impl<P: Primitive> PrimitiveSource<P> {
    /// Runs `primitive` for at most `max_secs` of robot time.
    pub fn new(primitive: P, max_secs: f64) -> Self {
        PrimitiveSource {
            primitive,
            ended: None,
            problem: None,
            started_secs: None,
            max_secs,
            last_step: None,
            gripper: None,
            last_pose: nalgebra::Isometry3::identity(),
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
        let obs = observation(state);
        self.last_pose = obs.base_from_ee;
        let step = self.primitive.step(&obs);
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

    fn wants_frame(&self) -> bool {
        self.primitive.wants_frame()
    }

    fn give_frame(&mut self, frame: robot_bridge::Result<robot_bridge::CameraFrame>) {
        self.primitive
            .give_frame(super::adapter::frame(frame, self.last_pose));
    }
}
