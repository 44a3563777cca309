//! Running the teaching core's steppers (the executor, augmentation) on a robot: the adapter
//! converts the robot's state into observations and steps into commands, keeps the force
//! record, and ends in a hold. Nothing here reads simulator ground truth.

use lfd::executor::{ExecEvent, Executor, Status};
use lfd::policy::Augmenter;
use lfd::primitives::{Observation, Step};
use robot_bridge::{Command, Flow, ForceMonitor, RobotState, SetpointSource};

use super::adapter::{observation, send_step};

/// Something stepped like a primitive until it is done.
pub trait Stepper {
    fn step_obs(&mut self, obs: &Observation) -> Step;
    fn done(&self) -> bool;
    /// The executor's events since the last call (none for other steppers).
    fn drain(&mut self) -> Vec<ExecEvent> {
        Vec::new()
    }
    /// Whether it waits for a wrist-camera frame.
    fn wants_frame(&self) -> bool {
        false
    }
    fn give_frame(&mut self, _frame: lfd::primitives::Frame) {}
}

impl Stepper for Executor {
    fn step_obs(&mut self, obs: &Observation) -> Step {
        self.step(obs)
    }
    fn done(&self) -> bool {
        *self.status() != Status::Running
    }
    fn drain(&mut self) -> Vec<ExecEvent> {
        self.drain_events()
    }
    fn wants_frame(&self) -> bool {
        Executor::wants_frame(self)
    }
    fn give_frame(&mut self, frame: lfd::primitives::Frame) {
        Executor::give_frame(self, frame);
    }
}

impl Stepper for Augmenter {
    fn step_obs(&mut self, obs: &Observation) -> Step {
        self.step(obs)
    }
    fn done(&self) -> bool {
        self.is_done()
    }
}

/// Runs a [`Stepper`] as the loop's in-loop source until it is done, the robot stops or
/// `max_secs` pass; then holds.
#[derive(Debug)]
pub struct StepperSource<S> {
    pub stepper: S,
    /// The contact force, read every control tick.
    pub force: ForceMonitor,
    /// Why it stopped early, if it did (a robot stop, a refused command, out of time).
    pub problem: Option<String>,
    pub executor_events: Vec<(f64, ExecEvent)>,
    started_secs: Option<f64>,
    max_secs: f64,
    gripper: Option<f64>,
    /// Ignore forces for this long after start (the settling of the grasp), s.
    settle_secs: f64,
    /// The filtered force at every poll, when asked for ([`StepperSource::with_trace`]).
    pub trace: Option<Vec<ForceSample>>,
    /// The hand's pose at the last poll (where a frame asked for then is taken from).
    last_pose: nalgebra::Isometry3<f64>,
}

/// The filtered contact force at one poll, and the wrench limit it was under.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct ForceSample {
    pub time_secs: f64,
    /// Per end-effector axis, the largest magnitude since the previous sample, N (20 ms
    /// low-pass).
    pub force_n: [f64; 3],
    pub limit_n: [f64; 3],
}

impl<S: Stepper> StepperSource<S> {
    /// Runs `stepper` for at most `max_secs` of robot time.
    pub fn new(stepper: S, max_secs: f64) -> Self {
        StepperSource {
            stepper,
            force: ForceMonitor::counting_from(f64::INFINITY),
            problem: None,
            executor_events: Vec::new(),
            started_secs: None,
            max_secs,
            gripper: None,
            settle_secs: 0.05,
            trace: None,
            last_pose: nalgebra::Isometry3::identity(),
        }
    }

    /// Keeps the filtered force of every poll (100 Hz), room made for `max_secs` up front so
    /// that the loop does not reallocate.
    pub fn with_trace(mut self) -> Self {
        self.trace = Some(Vec::with_capacity((self.max_secs * 100.0) as usize + 16));
        self
    }
}

impl<S: Stepper + std::fmt::Debug> SetpointSource for StepperSource<S> {
    fn poll(
        &mut self,
        state: &RobotState,
        send: &mut dyn FnMut(Command) -> robot_bridge::Result<()>,
    ) -> Flow {
        let t0 = match self.started_secs {
            Some(t) => t,
            None => {
                self.started_secs = Some(state.time_secs);
                self.force = ForceMonitor::counting_from(state.time_secs + self.settle_secs);
                state.time_secs
            }
        };
        if let Some(stop) = state.stop {
            self.problem = Some(format!("the robot stopped: {stop}"));
            return Flow::Finished;
        }
        if self.stepper.done() {
            let _ = send(Command::Hold);
            return Flow::Finished;
        }
        if state.time_secs - t0 > self.max_secs {
            self.problem = Some(format!(
                "ran out of time ({:.0} s) in {:?}",
                self.max_secs, self.stepper
            ));
            let _ = send(Command::Hold);
            return Flow::Finished;
        }
        let obs = observation(state);
        self.last_pose = obs.base_from_ee;
        let step = self.stepper.step_obs(&obs);
        for e in self.stepper.drain() {
            self.executor_events.push((state.time_secs, e));
        }
        if let Some(trace) = self.trace.as_mut() {
            trace.push(ForceSample {
                time_secs: state.time_secs,
                force_n: self.force.take_window_peak(),
                limit_n: self.force.limit(),
            });
        }
        let w = step.setpoint.compliance.wrench_limit;
        self.force.set_limit([w[0], w[1], w[2]]);
        if let Err(e) = send_step(&step, &mut self.gripper, send) {
            self.problem = Some(e);
            let _ = send(Command::Hold);
            return Flow::Finished;
        }
        if self.stepper.done() {
            let _ = send(Command::Hold);
            return Flow::Finished;
        }
        Flow::Continue
    }

    fn observe(&mut self, state: &RobotState) {
        self.force.observe(state);
    }

    fn wants_frame(&self) -> bool {
        self.stepper.wants_frame()
    }

    fn give_frame(&mut self, frame: robot_bridge::Result<robot_bridge::CameraFrame>) {
        self.stepper
            .give_frame(super::adapter::frame(frame, self.last_pose));
    }
}
