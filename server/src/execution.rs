//! Running the teaching core's steppers (the executor, augmentation) on a robot: the adapter
//! converts the robot's state into observations and steps into commands, keeps the force
//! record, and ends in a hold. Nothing here reads simulator ground truth.

use lfd::augmentation::Augmenter;
use lfd::executor::{ExecEvent, Executor, ExecutorConfig, Status};
use lfd::primitive::{Compliance, Step};
use robot_bridge::{Command, Flow, Profile, RobotState, SetpointSource};

use crate::primitive_source::{observation, send_step};

/// Something stepped like a primitive until it is done.
pub trait Stepper {
    fn step_obs(&mut self, obs: &lfd::primitive::Observation) -> Step;
    fn done(&self) -> bool;
    /// The executor's events since the last call (none for other steppers).
    fn drain(&mut self) -> Vec<ExecEvent> {
        Vec::new()
    }
}

impl Stepper for Executor {
    fn step_obs(&mut self, obs: &lfd::primitive::Observation) -> Step {
        self.step(obs)
    }
    fn done(&self) -> bool {
        *self.status() != Status::Running
    }
    fn drain(&mut self) -> Vec<ExecEvent> {
        self.drain_events()
    }
}

impl Stepper for Augmenter {
    fn step_obs(&mut self, obs: &lfd::primitive::Observation) -> Step {
        self.step(obs)
    }
    fn done(&self) -> bool {
        self.is_done()
    }
}

/// The contact force record of a run. Table I's wrench limit `F_m` is element-wise (per axis
/// of the end-effector frame), so the force is judged per axis: the largest `|f_i|` and the
/// largest `|f_i| / F_m,i` under the limit in effect at the time. The force is the F/T reading
/// through a first-order low-pass of `FORCE_FILTER_SECS` (what a robot's external-wrench
/// estimate reports; impacts last a few milliseconds), and the raw peak is kept beside it.
#[derive(Debug, Clone, Copy, Default, PartialEq, serde::Serialize)]
pub struct ForceRecord {
    /// Largest unfiltered force component, N (impacts included).
    pub raw_peak_n: f64,
    /// Largest contact force along one end-effector axis, N.
    pub max_force_n: f64,
    /// The wrench limit `F_m` on that axis when the largest ratio was measured, N.
    pub limit_n: f64,
    /// Largest ratio of a measured force component to its limit.
    pub max_ratio: f64,
    /// When the largest ratio was measured, s (robot time).
    pub at_secs: f64,
}

/// Time constant of the low-pass the force record reads the F/T sensor through, s.
pub const FORCE_FILTER_SECS: f64 = 0.02;

#[derive(Debug)]

/// Runs a [`Stepper`] as the loop's in-loop source until it is done, the robot stops or
/// `max_secs` pass; then holds.
pub struct StepperSource<S> {
    pub stepper: S,
    pub force: ForceRecord,
    /// Why it stopped early, if it did (a robot stop, a refused command, out of time).
    pub problem: Option<String>,
    pub executor_events: Vec<(f64, ExecEvent)>,
    started_secs: Option<f64>,
    max_secs: f64,
    gripper: Option<f64>,
    /// The force part of the wrench limit of the last setpoint, N (EE frame axes).
    limit_n: [f64; 3],
    /// Ignore forces for this long after start (the settling of the grasp), s.
    settle_secs: f64,
    filtered: [f64; 3],
    last_secs: Option<f64>,
}

impl<S: Stepper> StepperSource<S> {
    pub fn new(stepper: S, max_secs: f64) -> Self {
        StepperSource {
            stepper,
            force: ForceRecord::default(),
            problem: None,
            executor_events: Vec::new(),
            started_secs: None,
            max_secs,
            gripper: None,
            limit_n: [0.0; 3],
            settle_secs: 0.05,
            filtered: [0.0; 3],
            last_secs: None,
        }
    }
}

impl<S: Stepper + std::fmt::Debug> SetpointSource for StepperSource<S> {
    fn poll(
        &mut self,
        state: &RobotState,
        send: &mut dyn FnMut(Command) -> robot_bridge::Result<()>,
    ) -> Flow {
        let t0 = *self.started_secs.get_or_insert(state.time_secs);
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
        let dt = self.last_secs.map_or(0.0, |t| state.time_secs - t);
        self.last_secs = Some(state.time_secs);
        let a = (dt / FORCE_FILTER_SECS).min(1.0);
        for i in 0..3 {
            self.filtered[i] += a * (state.wrench_ee[i] - self.filtered[i]);
        }
        if state.time_secs - t0 > self.settle_secs && self.limit_n.iter().all(|l| *l > 0.0) {
            for i in 0..3 {
                self.force.raw_peak_n = self.force.raw_peak_n.max(state.wrench_ee[i].abs());
                let f = self.filtered[i].abs();
                let ratio = f / self.limit_n[i];
                if ratio > self.force.max_ratio {
                    self.force.max_ratio = ratio;
                    self.force.limit_n = self.limit_n[i];
                    self.force.at_secs = state.time_secs;
                }
                self.force.max_force_n = self.force.max_force_n.max(f);
            }
        }
        let step = self.stepper.step_obs(&observation(state));
        for e in self.stepper.drain() {
            self.executor_events.push((state.time_secs, e));
        }
        let w = step.setpoint.compliance.wrench_limit;
        self.limit_n = [w[0], w[1], w[2]];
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
}

/// A profile's gains as the teaching core's compliance.
pub fn compliance(profile: &Profile) -> Compliance {
    let g = profile.gains;
    Compliance {
        stiffness: g.stiffness,
        damping: g.damping,
        twist_limit: g.twist_limit,
        wrench_limit: g.wrench_limit,
    }
}

/// The executor's parameters under a profile.
pub fn executor_config(profile: &Profile, seed: u64) -> ExecutorConfig {
    let mut c = ExecutorConfig::with_compliance(compliance(profile), profile.translation_stiffness);
    c.seed = seed;
    c
}
