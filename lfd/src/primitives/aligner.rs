//! Alignment of a demonstration to the scene (paper Sec. V-B, appendix): the free-space
//! primitive, at its reference waypoint (the demonstration's highest), steps an [`Aligner`]
//! until it gives the transform from the demonstration's frame to the scene's.
//!
//! An aligner is a sans-IO state machine like the primitives: it asks for a wrist-camera
//! frame ([`AlignStep::Frame`]; the primitive holds its pose until the frame is given, off the
//! control tick), asks for the hand to be moved ([`AlignStep::MoveTo`]; visual servoing: the
//! primitive moves there, waits until the hand is there and still, and steps it again), and
//! ends with [`AlignStep::Aligned`] or [`AlignStep::Failed`] ("no alignment": the primitive
//! reports it and the robot holds; it never moves blindly).

use nalgebra::Isometry3;
use serde::{Deserialize, Serialize};

use crate::policy::TrajectoryPoint;
use crate::primitives::Observation;

/// A wrist RGB-D frame, with where the camera was when it was taken.
#[derive(Debug, Clone, PartialEq)]
pub struct Frame {
    /// Width and height, px.
    pub size_px: (u32, u32),
    /// RGB bytes, row-major.
    pub rgb: Vec<u8>,
    /// Metric depth along the optical axis, m, row-major (0: no depth).
    pub depth_m: Vec<f32>,
    /// The end-effector's pose when the frame was taken (base frame); the aligner knows where
    /// the camera sits on the hand.
    pub base_from_ee: Isometry3<f64>,
}

/// What an aligner wants next.
#[derive(Debug, Clone, PartialEq)]
pub enum AlignStep {
    /// A frame from the wrist camera (given with the next step).
    Frame,
    /// The end-effector moved to this pose (base frame), then a new step.
    MoveTo(Isometry3<f64>),
    /// Done: the transform that maps the demonstration's poses into the scene (base frame).
    Aligned(Isometry3<f64>),
    /// No alignment, and why.
    Failed(String),
}

/// Finds the transform from the demonstration's frame to the current scene at the reference
/// waypoint (paper Sec. V-B; visual servoing on SIFT features is one). `frame` is the frame
/// the last [`AlignStep::Frame`] asked for, given once, with the step after it arrived.
pub trait Aligner: Send {
    fn step(
        &mut self,
        obs: &Observation,
        frame: Option<&Frame>,
        reference: &TrajectoryPoint,
    ) -> AlignStep;
}

/// The aligner of a scene that is where it was demonstrated: the identity.
#[derive(Debug, Clone, Copy, Default)]
pub struct IdentityAligner;

impl Aligner for IdentityAligner {
    fn step(&mut self, _: &Observation, _: Option<&Frame>, _: &TrajectoryPoint) -> AlignStep {
        AlignStep::Aligned(Isometry3::identity())
    }
}

/// The reference features of a visual aligner, stored with the free-space node they belong
/// to: taken at the node's reference waypoint during teaching, each SIFT feature's pixel, its
/// 128-byte descriptor and its point in the reference camera's frame (OpenCV's: z forward, x
/// right, y down), m. Vision-based augmentation prunes it to the features that are seen again
/// from other viewpoints.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct VisualReference {
    /// The end-effector pose the reference frame was taken at, base frame.
    pub base_from_ee: TrajectoryPoint,
    /// The image's width and height, px.
    pub size_px: [u32; 2],
    pub pixels: Vec<[f32; 2]>,
    pub points_m: Vec<[f32; 3]>,
    /// `128 × len` bytes, feature after feature.
    pub descriptors: Vec<u8>,
    /// Per feature, the share of the viewpoint sweep's views it was matched in (within 2 cm),
    /// when vision-based augmentation ran.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub scores: Vec<f32>,
}

impl VisualReference {
    /// How many features it holds.
    pub fn len(&self) -> usize {
        self.pixels.len()
    }

    pub fn is_empty(&self) -> bool {
        self.pixels.is_empty()
    }

    /// Whether its arrays agree in length.
    pub fn check(&self) -> Result<(), String> {
        let n = self.pixels.len();
        if self.points_m.len() != n || self.descriptors.len() != 128 * n {
            return Err(format!(
                "{n} pixels, {} points and {} descriptor bytes (128 per feature)",
                self.points_m.len(),
                self.descriptors.len()
            ));
        }
        if !self.scores.is_empty() && self.scores.len() != n {
            return Err(format!("{} scores for {n} features", self.scores.len()));
        }
        Ok(())
    }
}

/// Stepping an aligner as a primitive: the hand held at (or servoed to) a goal, a frame asked
/// for only with the hand there and still, until the aligner is done. The free-space primitive
/// runs one at its reference waypoint; alone, it aligns from wherever the hand is.
pub struct Aligning {
    aligner: Box<dyn Aligner>,
    reference: TrajectoryPoint,
    compliance: ec_params::Gains,
    gripper: Option<f64>,
    /// Where the hand is held.
    goal: Isometry3<f64>,
    /// Arrived within this of the goal, m and rad; the longest wait for it, s.
    arrive_m: f64,
    arrive_rad: f64,
    arrive_secs: f64,
    gate: LookGate,
    /// The aligner's result, once it has one.
    pub result: Option<Result<Isometry3<f64>, String>>,
    /// How many frames it looked at.
    pub looks: usize,
}

impl std::fmt::Debug for Aligning {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Aligning")
            .field("looks", &self.looks)
            .field("result", &self.result)
            .finish_non_exhaustive()
    }
}

/// How long the hand stays still at a servo goal before the aligner looks again, s.
pub const ALIGN_STILL_SECS: f64 = 0.3;

/// When a servo looks: a frame is asked for only once the hand is at its goal (or has been
/// given up on after a wait) and has been still there for [`ALIGN_STILL_SECS`]; the frame is
/// handed over off the control tick. Shared by [`Aligning`] and the plane's servo.
#[derive(Debug, Default)]
pub(crate) struct LookGate {
    /// Since when the hand has been there and still, and since when it was sent there.
    still_since: Option<f64>,
    sent_secs: f64,
    pub(crate) wants_frame: bool,
    frame: Option<Frame>,
}

impl LookGate {
    /// The hand was sent to a new goal at `now_secs`.
    pub(crate) fn sent(&mut self, now_secs: f64) {
        self.still_since = None;
        self.sent_secs = now_secs;
    }

    /// Whether to look now: the hand `there` (or `arrive_secs` gone by since it was sent) and
    /// still since.
    pub(crate) fn settled(&mut self, there: bool, now_secs: f64, arrive_secs: f64) -> bool {
        if !(there || now_secs - self.sent_secs > arrive_secs) {
            self.still_since = None;
            return false;
        }
        let since = *self.still_since.get_or_insert(now_secs);
        now_secs - since >= ALIGN_STILL_SECS
    }

    /// The frame asked for, when one was.
    pub(crate) fn give(&mut self, frame: Frame) {
        if self.wants_frame {
            self.wants_frame = false;
            self.frame = Some(frame);
        }
    }

    /// The frame given, once.
    pub(crate) fn take(&mut self) -> Option<Frame> {
        self.frame.take()
    }
}

impl Aligning {
    /// Aligning with `aligner` on `reference`, the hand held at `goal` first.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        aligner: Box<dyn Aligner>,
        reference: TrajectoryPoint,
        goal: Isometry3<f64>,
        compliance: ec_params::Gains,
        gripper: Option<f64>,
        (arrive_m, arrive_rad, arrive_secs): (f64, f64, f64),
        now_secs: f64,
    ) -> Self {
        Aligning {
            aligner,
            reference,
            compliance,
            gripper,
            goal,
            arrive_m,
            arrive_rad,
            arrive_secs,
            gate: LookGate {
                sent_secs: now_secs,
                ..LookGate::default()
            },
            result: None,
            looks: 0,
        }
    }

    /// Where the hand is held now.
    pub fn goal(&self) -> Isometry3<f64> {
        self.goal
    }

    fn hold(&self) -> super::Step {
        super::Step {
            setpoint: super::Setpoint {
                base_from_goal: self.goal,
                compliance: self.compliance,
                gripper_g: self.gripper,
            },
            event: None,
        }
    }
}

impl super::Primitive for Aligning {
    fn wants_frame(&self) -> bool {
        self.gate.wants_frame
    }

    fn give_frame(&mut self, frame: Frame) {
        self.gate.give(frame);
    }

    /// Holds or servoes; ends (with `Done`) once [`Aligning::result`] is set.
    fn step(&mut self, obs: &Observation) -> super::Step {
        if self.result.is_some() {
            let mut s = self.hold();
            s.event = Some(crate::policy::TransitionEvent::Done);
            return s;
        }
        if self.gate.wants_frame {
            return self.hold();
        }
        let frame = self.gate.take();
        if frame.is_none() {
            // Look (or look again) only with the hand there and still.
            let at = &obs.base_from_ee;
            let there = (at.translation.vector - self.goal.translation.vector).norm()
                <= self.arrive_m
                && at.rotation.angle_to(&self.goal.rotation) <= self.arrive_rad;
            if !self.gate.settled(there, obs.time_secs, self.arrive_secs) {
                return self.hold();
            }
        }
        if frame.is_some() {
            self.looks += 1;
        }
        match self.aligner.step(obs, frame.as_ref(), &self.reference) {
            AlignStep::Frame => {
                self.gate.wants_frame = true;
                self.hold()
            }
            AlignStep::MoveTo(g) => {
                self.goal = g;
                self.gate.sent(obs.time_secs);
                self.hold()
            }
            AlignStep::Aligned(t) => {
                self.result = Some(Ok(t));
                self.step(obs)
            }
            AlignStep::Failed(why) => {
                self.result = Some(Err(why));
                self.step(obs)
            }
        }
    }
}
