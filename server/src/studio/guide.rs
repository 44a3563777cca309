//! Guiding: the teaching hand moved by a client's velocity or pose targets — a keyboard's or a
//! gamepad's jog, a pointer's drag — through the in-loop [`Guiding`] source.
//!
//! A client cannot stream a pose every millisecond over HTTP, and the cell's watchdog holds
//! the arm after 100 ms without one. So the client sends *targets* (`POST /api/v1/cell/guide`)
//! into a lock-free inbox, and the source, polled every tick, turns them into the hand's pose:
//!
//! - a **velocity** (`linear_m_s`, `angular_deg_s`, in the base or the tool frame) is
//!   integrated each tick and holds for [`DEADMAN_SECS`] of wall-clock time after it arrives —
//!   a client re-sends it while the key is held, and a lost connection stops the arm;
//! - a **pose** is approached at [`POSE_SPEED_M_S`] / [`POSE_SPEED_DEG_S`];
//! - after [`LET_GO_SECS`] without a target the hand lets go and the arm holds where it is.
//!
//! The hand's pose never leads the measured TCP by more than [`MAX_LEAD_M`] / [`MAX_LEAD_DEG`]
//! — so a hand pushed into a contact pulls with at most the spring's stiffness times that
//! lead — and stays [`WORKSPACE_INSET_M`] inside the supervisor's workspace box.
//!
//! A stop of the robot (an e-stop, a supervisor stop) drops the targets: after the recovery the
//! arm holds until the next one.
//!
//! With no job running, a target starts a *guiding* job (no recording) that ends on
//! `{"stop": true}` or after [`IDLE_END_SECS`] without a target; during a guided
//! demonstration the targets go to its source, and the recording has the motion.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use crossbeam_queue::ArrayQueue;
use nalgebra::{Isometry3, UnitQuaternion, Vector3};
use robot_bridge::{Command, Flow, RobotState, SetpointSource};
use serde::Deserialize;

use super::{Studio, StudioError};
use crate::session::{JobInfo, JobProgress, JobSpec, Tracked};

/// The fastest a velocity target may move the hand, m/s.
pub const MAX_LINEAR_M_S: f64 = 0.25;
/// The fastest a velocity target may turn the hand, °/s.
pub const MAX_ANGULAR_DEG_S: f64 = 90.0;
/// How long a velocity holds after it arrives (wall-clock), s.
pub const DEADMAN_SECS: f64 = 0.3;
/// How fast a pose target is approached, m/s.
pub const POSE_SPEED_M_S: f64 = 0.1;
/// How fast a pose target is turned to, °/s.
pub const POSE_SPEED_DEG_S: f64 = 45.0;
/// The hand's lead over the measured TCP, m.
pub const MAX_LEAD_M: f64 = 0.03;
/// The hand's angular lead over the measured TCP, °.
pub const MAX_LEAD_DEG: f64 = 15.0;
/// With no target for this long (robot time), the hand lets go: the arm holds, s.
pub const LET_GO_SECS: f64 = 1.0;
/// A guiding job with no target for this long (robot time) ends, s.
pub const IDLE_END_SECS: f64 = 60.0;
/// How far inside the supervisor's workspace box the hand stays, m.
pub const WORKSPACE_INSET_M: f64 = 0.02;

/// A target for the teaching hand: a velocity, a pose, or `stop` (exactly one).
#[derive(Debug, Clone, Default, Deserialize, utoipa::ToSchema)]
#[serde(deny_unknown_fields)]
pub struct GuideRequest {
    /// Move at this velocity, m/s (≤ 0.25 m/s); held for 0.3 s — re-send it to keep moving.
    pub linear_m_s: Option<[f64; 3]>,
    /// Turn at this angular velocity, °/s (≤ 90 °/s), about the TCP.
    pub angular_deg_s: Option<[f64; 3]>,
    /// The frame the velocity is given in: `base` (default) or `tool`.
    #[serde(default)]
    pub frame: GuideFrame,
    /// Or go to this pose (base frame; rpy R = Rz·Ry·Rx), at 0.1 m/s and 45 °/s.
    pub pose: Option<GuidePose>,
    /// Or let go: the guiding ends and the arm holds (a guided demonstration is finished with
    /// `POST /api/v1/demonstrations/guided/finish` instead).
    #[serde(default)]
    pub stop: bool,
    /// Or set the gripper: 0 closed … 1 open (80 mm), as the teaching hand's thumb would.
    pub gripper: Option<f64>,
}

/// A pose for the hand: position, m, and roll-pitch-yaw, ° (R = Rz(yaw)·Ry(pitch)·Rx(roll)),
/// base frame — as task files give poses.
#[derive(Debug, Clone, Copy, Deserialize, utoipa::ToSchema)]
#[serde(deny_unknown_fields)]
pub struct GuidePose {
    pub position_m: [f64; 3],
    pub rpy_deg: [f64; 3],
}

/// The frame a velocity target is given in.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Deserialize, utoipa::ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum GuideFrame {
    /// The robot's base frame.
    #[default]
    Base,
    /// The tool (TCP) frame, as it is at each tick.
    Tool,
}

/// A checked target, as it goes through the inbox.
#[derive(Debug, Clone, Copy)]
pub enum Target {
    /// Base- or tool-frame velocity, m/s and rad/s, and when it arrived.
    Velocity {
        linear: Vector3<f64>,
        angular: Vector3<f64>,
        tool: bool,
        at: Instant,
    },
    Pose(Isometry3<f64>),
    /// The gripper's target, 0 closed … 1 open.
    Gripper(f64),
    Stop,
}

impl GuideRequest {
    /// The target it asks for, or what is wrong with it (the field named).
    pub fn target(&self) -> Result<Target, String> {
        let velocity = self.linear_m_s.is_some() || self.angular_deg_s.is_some();
        let given = [
            velocity,
            self.pose.is_some(),
            self.stop,
            self.gripper.is_some(),
        ]
        .iter()
        .filter(|g| **g)
        .count();
        if given != 1 {
            return Err(
                "guide: give exactly one of a velocity (linear_m_s, angular_deg_s), pose, \
                 gripper and stop"
                    .into(),
            );
        }
        if let Some(g) = self.gripper {
            if !(0.0..=1.0).contains(&g) {
                return Err(format!(
                    "guide: gripper: {g} is outside 0 (closed) … 1 (open)"
                ));
            }
            return Ok(Target::Gripper(g));
        }
        if self.frame == GuideFrame::Tool && !velocity {
            return Err("guide: frame applies to a velocity only".into());
        }
        if velocity {
            let linear = checked_vector("linear_m_s", self.linear_m_s, MAX_LINEAR_M_S, "m/s")?;
            let angular = checked_vector(
                "angular_deg_s",
                self.angular_deg_s,
                MAX_ANGULAR_DEG_S,
                "°/s",
            )?;
            return Ok(Target::Velocity {
                linear,
                angular: angular.map(f64::to_radians),
                tool: self.frame == GuideFrame::Tool,
                at: Instant::now(),
            });
        }
        if let Some(pose) = &self.pose {
            if !pose
                .position_m
                .iter()
                .chain(&pose.rpy_deg)
                .all(|v| v.is_finite())
            {
                return Err("guide: pose: every value must be a finite number".into());
            }
            let iso = crate::tasks::StartPose {
                position_m: pose.position_m,
                rpy_deg: pose.rpy_deg,
            }
            .isometry();
            Command::Guide {
                base_from_hand: iso,
            }
            .validate()
            .map_err(|e| format!("guide: pose: {e}"))?;
            return Ok(Target::Pose(iso));
        }
        Ok(Target::Stop)
    }
}

fn checked_vector(
    field: &str,
    v: Option<[f64; 3]>,
    max: f64,
    unit: &str,
) -> Result<Vector3<f64>, String> {
    let Some(v) = v else {
        return Ok(Vector3::zeros());
    };
    if !v.iter().all(|x| x.is_finite()) {
        return Err(format!(
            "guide: {field}: every value must be a finite number"
        ));
    }
    let v = Vector3::from(v);
    if v.norm() > max {
        return Err(format!(
            "guide: {field}: {:.3} {unit} is faster than the guiding limit {max} {unit}",
            v.norm()
        ));
    }
    Ok(v)
}

/// Where targets wait for the source: bounded, lock-free, the oldest dropped when full.
pub type Inbox = ArrayQueue<Target>;

/// A guiding job's handles, kept by the studio while it runs.
#[derive(Debug, Clone)]
pub(super) struct GuideHandle {
    pub job: u64,
    pub inbox: Arc<Inbox>,
    pub finish: Arc<AtomicBool>,
    /// What it records, if anything (finished by that recording's finish, not by `stop`).
    pub recording: Option<Recorded>,
}

/// What a guiding job records.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Recorded {
    Demonstration,
    /// A correction for this correction request.
    Correction(i64),
}

impl GuideHandle {
    /// Finishes the recording if this handle's job records `what` and runs; the job.
    pub fn finish_recording(
        guiding: &mut Option<GuideHandle>,
        studio: &Studio,
        what: Recorded,
    ) -> Option<JobInfo> {
        let h = guiding.as_ref()?;
        let job = studio
            .session
            .job(h.job)
            .filter(|j| j.state == crate::session::JobState::Running)?;
        if h.recording != Some(what) {
            return None;
        }
        h.finish.store(true, Ordering::Relaxed);
        *guiding = None;
        Some(job)
    }
}

/// The studio's ends of a guiding source not started yet: its inbox and its finish flag.
pub(super) struct GuideParts {
    pub inbox: Arc<Inbox>,
    finish: Arc<AtomicBool>,
}

impl GuideParts {
    /// The handle the studio keeps for job `job`, started with the source these belong to.
    pub fn into_handle(self, job: u64, recording: Option<Recorded>) -> GuideHandle {
        GuideHandle {
            job,
            inbox: self.inbox,
            finish: self.finish,
            recording,
        }
    }
}

/// A guiding source for a job — ended after `idle_end_secs` without a target when given, and
/// after `max_secs` of robot time — its progress (seconds guided), and the studio's ends.
pub(super) fn guiding_source(
    studio: &Studio,
    idle_end_secs: Option<f64>,
    max_secs: f64,
) -> (Tracked<Guiding>, Arc<JobProgress>, GuideParts) {
    let inbox = Arc::new(Inbox::new(16));
    let finish = Arc::new(AtomicBool::new(false));
    let progress = Arc::new(JobProgress::default());
    let source = Tracked::new(
        Guiding::new(
            Arc::clone(&inbox),
            Arc::clone(&finish),
            idle_end_secs,
            studio.workspace(),
        ),
        Arc::clone(&progress),
        |g: &Guiding| (g.secs as usize, 0),
        max_secs,
    );
    (source, progress, GuideParts { inbox, finish })
}

/// The in-loop source of guiding: the teaching hand's pose from the client's targets (see the
/// module documentation).
#[derive(Debug)]
pub struct Guiding {
    inbox: Arc<Inbox>,
    finish: Arc<AtomicBool>,
    idle_end_secs: Option<f64>,
    /// Inside the workspace box, m.
    box_min: Vector3<f64>,
    box_max: Vector3<f64>,
    started_secs: Option<f64>,
    last_secs: f64,
    last_target_secs: f64,
    velocity: Option<(Vector3<f64>, Vector3<f64>, bool, Instant)>,
    goal: Option<Isometry3<f64>>,
    hand: Option<Isometry3<f64>>,
    /// A gripper target not yet sent.
    gripper: Option<f64>,
    /// How long it has run, s.
    pub secs: f64,
    /// How many targets it took.
    pub targets: u64,
    /// Whether a `stop` target ended it.
    pub stopped: bool,
}

impl Guiding {
    /// A source reading `inbox`, ended by `finish` (and, when `idle_end_secs` is given, after
    /// that long without a target), keeping the hand inside `workspace` (min, max corners).
    pub fn new(
        inbox: Arc<Inbox>,
        finish: Arc<AtomicBool>,
        idle_end_secs: Option<f64>,
        workspace: ([f64; 3], [f64; 3]),
    ) -> Self {
        let inset = Vector3::repeat(WORKSPACE_INSET_M);
        Guiding {
            inbox,
            finish,
            idle_end_secs,
            box_min: Vector3::from(workspace.0) + inset,
            box_max: Vector3::from(workspace.1) - inset,
            started_secs: None,
            last_secs: 0.0,
            last_target_secs: 0.0,
            velocity: None,
            goal: None,
            hand: None,
            gripper: None,
            secs: 0.0,
            targets: 0,
            stopped: false,
        }
    }

    fn take_targets(&mut self, now: f64) {
        while let Some(t) = self.inbox.pop() {
            self.targets += 1;
            self.last_target_secs = now;
            match t {
                Target::Velocity {
                    linear,
                    angular,
                    tool,
                    at,
                } => {
                    self.velocity = Some((linear, angular, tool, at));
                    self.goal = None;
                }
                Target::Pose(p) => {
                    self.goal = Some(p);
                    self.velocity = None;
                }
                Target::Gripper(g) => self.gripper = Some(g),
                Target::Stop => self.stopped = true,
            }
        }
    }

    /// The hand moved by the targets over `dt`, then bounded by the lead and the box.
    fn step(&mut self, mut h: Isometry3<f64>, ee: &Isometry3<f64>, dt: f64) -> Isometry3<f64> {
        if let Some((v, w, tool, _)) = self.velocity {
            let (v, w) = if tool {
                (h.rotation * v, h.rotation * w)
            } else {
                (v, w)
            };
            h.translation.vector += v * dt;
            h.rotation = UnitQuaternion::from_scaled_axis(w * dt) * h.rotation;
        }
        if let Some(goal) = self.goal {
            let dp = goal.translation.vector - h.translation.vector;
            let step = POSE_SPEED_M_S * dt;
            h.translation.vector += if dp.norm() > step {
                dp * (step / dp.norm())
            } else {
                dp
            };
            let angle = h.rotation.angle_to(&goal.rotation);
            let turn = POSE_SPEED_DEG_S.to_radians() * dt;
            h.rotation = if angle > turn {
                h.rotation
                    .try_slerp(&goal.rotation, turn / angle, 1e-9)
                    .unwrap_or(goal.rotation)
            } else {
                goal.rotation
            };
            if dp.norm() <= step && angle <= turn {
                self.goal = None;
            }
        }
        // The lead over the arm, then the box.
        let lead = h.translation.vector - ee.translation.vector;
        if lead.norm() > MAX_LEAD_M {
            h.translation.vector = ee.translation.vector + lead * (MAX_LEAD_M / lead.norm());
        }
        let angle = ee.rotation.angle_to(&h.rotation);
        let max = MAX_LEAD_DEG.to_radians();
        if angle > max {
            h.rotation = ee
                .rotation
                .try_slerp(&h.rotation, max / angle, 1e-9)
                .unwrap_or(ee.rotation);
        }
        h.translation.vector = h.translation.vector.sup(&self.box_min).inf(&self.box_max);
        h
    }
}

impl SetpointSource for Guiding {
    fn poll(
        &mut self,
        state: &RobotState,
        send: &mut dyn FnMut(Command) -> robot_bridge::Result<()>,
    ) -> Flow {
        let now = state.time_secs;
        let t0 = *self.started_secs.get_or_insert_with(|| {
            self.last_secs = now;
            self.last_target_secs = now;
            now
        });
        self.secs = now - t0;
        let dt = (now - self.last_secs).clamp(0.0, 0.01);
        self.last_secs = now;
        self.take_targets(now);
        if self.stopped || self.finish.load(Ordering::Relaxed) {
            if self.hand.take().is_some() {
                let _ = send(Command::Hold);
            }
            return Flow::Finished;
        }
        if let Some(g) = self.gripper.take()
            && state.mode != robot_bridge::ControlMode::Stopped
        {
            let _ = send(Command::Gripper { g });
        }
        if state.mode == robot_bridge::ControlMode::Stopped {
            // A stopped robot takes no guiding: what was asked before the stop is dropped, so
            // that a recovery does not resume it.
            self.hand = None;
            self.velocity = None;
            self.goal = None;
        }
        if self
            .velocity
            .is_some_and(|(.., at)| at.elapsed() > Duration::from_secs_f64(DEADMAN_SECS))
        {
            self.velocity = None;
        }
        let moving = self.velocity.is_some() || self.goal.is_some();
        if moving && self.hand.is_none() {
            self.hand = Some(state.base_from_ee);
        }
        if let Some(h) = self.hand {
            let h = self.step(h, &state.base_from_ee, dt);
            let let_go = !moving && now - self.last_target_secs > LET_GO_SECS;
            if let_go || send(Command::Guide { base_from_hand: h }).is_err() {
                let _ = send(Command::Hold);
                self.hand = None;
            } else {
                self.hand = Some(h);
            }
        }
        match self.idle_end_secs {
            Some(idle) if self.hand.is_none() && now - self.last_target_secs > idle => {
                Flow::Finished
            }
            _ => Flow::Continue,
        }
    }
}

/// Takes a guide request: to the running guiding source, or a guiding job started for it.
/// Returns the guiding job and whether it was started by this request.
pub(super) fn guide(studio: &Studio, req: &GuideRequest) -> Result<(JobInfo, bool), StudioError> {
    let target = req.target().map_err(StudioError::Invalid)?;
    let mut guiding = studio.lock_guiding();
    if let Some(h) = guiding.as_ref() {
        let running = studio
            .session
            .job(h.job)
            .filter(|j| j.state == crate::session::JobState::Running);
        if let Some(job) = running {
            match (target, h.recording) {
                (Target::Stop, Some(Recorded::Demonstration)) => {
                    return Err(StudioError::Conflict(
                        "a guided demonstration is recording: finish it (POST \
                         /api/v1/demonstrations/guided/finish)"
                            .into(),
                    ));
                }
                (Target::Stop, Some(Recorded::Correction(id))) => {
                    return Err(StudioError::Conflict(format!(
                        "a correction is recording: finish it (POST \
                         /api/v1/corrections/{id}/recording/finish)"
                    )));
                }
                _ => {}
            }
            h.inbox.force_push(target);
            return Ok((job, false));
        }
        *guiding = None;
    }
    if matches!(target, Target::Stop) {
        return Err(StudioError::Conflict("nothing is being guided".into()));
    }
    let (source, progress, parts) = guiding_source(studio, Some(IDLE_END_SECS), f64::INFINITY);
    parts.inbox.force_push(target);
    let job = studio.session.start_job(JobSpec {
        kind: "guiding",
        source: Box::new(source),
        progress,
        on_end: Box::new(|end, _ctx| {
            let g = end
                .source
                .downcast::<Tracked<Guiding>>()
                .map_err(|_| "the guiding source did not come back")?;
            Ok(serde_json::json!({
                "secs": g.inner.secs,
                "targets": g.inner.targets,
                "stopped": g.inner.stopped,
            }))
        }),
    })?;
    *guiding = Some(parts.into_handle(job.id, None));
    Ok((job, true))
}
