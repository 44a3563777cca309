//! The executor (paper Sec. IV-B, V-D, V-F): runs a policy graph, one EC primitive at a time,
//! following the transitions on the events the primitives report, with the two funnels:
//!
//! - after a free-space primitive that expects making-contact, it moves along the anticipated
//!   constraint direction of the next EC (into the plane, along the translation) until the
//!   contact force exceeds `contact_n`;
//! - while a node expects breaking-contact, it keeps a force of `hold_n` along the admissible
//!   direction of the next EC (the goal's component along it stays `hold_n / K` ahead of the
//!   hand), so that the constraint giving way is felt at once.
//!
//! Failure detection: when a primitive ends with another event than the node expects (and no
//! transition exists for it), when a node times out, or when the grasp is lost (the fingers
//! close on nothing), the executor stops in a safe hold and raises a [`CorrectionRequest`]
//! naming the node, the expected and the observed event and the robot's state. Sans-IO like the
//! primitives: observations in, setpoints and events out.

use nalgebra::{Isometry3, Translation3, Vector3};
use serde::{Deserialize, Serialize};

use crate::free_space_primitive::{Aligner, FreeSpaceConfig, FreeSpacePrimitive, IdentityAligner};
use crate::plane_primitive::{PlaneConfig, PlanePrimitive};
use crate::policy_graph::{Node, PolicyGraph, PrimitiveKind, PrimitiveParams, TransitionEvent};
use crate::primitive::{Compliance, Observation, Primitive, Setpoint, Step};
use crate::rotation_primitive::{RotationConfig, RotationPrimitive};
use crate::translation_primitive::{TranslationConfig, TranslationPrimitive};

/// Parameters of execution.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ExecutorConfig {
    pub free_space: FreeSpaceConfig,
    pub plane: PlaneConfig,
    pub translation: TranslationConfig,
    pub rotation: RotationConfig,
    /// Force along the approach that counts as contact made by the funnel, N.
    pub contact_n: f64,
    /// How far the funnel looks for contact before giving up (no-contact), m.
    pub funnel_max_m: f64,
    /// Force kept along the next EC's direction while breaking-contact is expected: this
    /// fraction of the primitive's wrench limit, but at least `hold_min_n` (Table I: 3 N; the
    /// drawers profile's 25 N: 5 N).
    pub hold_fraction: f64,
    pub hold_min_n: f64,
    /// The longest a node may run, s.
    pub node_timeout_secs: f64,
    /// The grasp is lost when the opening falls below this fraction of the grasped width.
    pub lost_grasp_fraction: f64,
    /// Seed of the trackers' sampling.
    pub seed: u64,
}

impl Default for ExecutorConfig {
    fn default() -> Self {
        ExecutorConfig {
            free_space: FreeSpaceConfig::default(),
            plane: PlaneConfig::default(),
            translation: TranslationConfig::default(),
            rotation: RotationConfig::default(),
            contact_n: 3.0,
            funnel_max_m: 0.1,
            hold_fraction: 0.2,
            hold_min_n: 3.0,
            node_timeout_secs: 60.0,
            lost_grasp_fraction: 0.5,
            seed: 0,
        }
    }
}

impl ExecutorConfig {
    /// Every primitive with `compliance` (a profile's Table I), the translation primitive with
    /// `translation_stiffness` instead of the stiffness.
    pub fn with_compliance(compliance: Compliance, translation_stiffness: [f64; 6]) -> Self {
        let mut c = ExecutorConfig::default();
        c.free_space.compliance = compliance;
        c.plane.compliance = compliance;
        c.rotation.compliance = compliance;
        c.translation.compliance = Compliance {
            stiffness: translation_stiffness,
            ..compliance
        };
        // The translation primitive's goal runs ahead by F_m / K: it pushes along the
        // constraint with up to the wrench limit (Table I: 5 N / 500 N/m = 1 cm).
        let k = translation_stiffness[0].max(1.0);
        c.translation.step_m = compliance.wrench_limit[0] / k;
        c
    }
}

/// What a node ended with, when it was not a transition event.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", tag = "kind", content = "event")]
pub enum Observed {
    Event(TransitionEvent),
    /// The node ran past `node_timeout_secs`.
    Timeout,
    /// The fingers closed on nothing (or the part slipped out).
    GraspLost,
    /// The aligner could not find the reference view.
    AlignmentFailed,
}

impl std::fmt::Display for Observed {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Observed::Event(e) => write!(f, "{e:?}"),
            Observed::Timeout => f.write_str("a timeout"),
            Observed::GraspLost => f.write_str("a lost grasp"),
            Observed::AlignmentFailed => f.write_str("a failed alignment"),
        }
    }
}

/// A request for a targeted correction: where execution went wrong and in which state.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CorrectionRequest {
    pub node: String,
    pub kind: PrimitiveKind,
    pub expected: TransitionEvent,
    pub observed: Observed,
    pub time_secs: f64,
    /// TCP position, m, and orientation `[x y z w]`, base frame.
    pub position_m: [f64; 3],
    pub quaternion_xyzw: [f64; 4],
    pub wrench_base: [f64; 6],
    pub gripper_g: f64,
    /// The request in words, for the prompt.
    pub message: String,
}

/// What the executor reports as it runs (for recordings and the browser).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", tag = "type")]
pub enum ExecEvent {
    NodeStarted {
        node: String,
        kind: PrimitiveKind,
        time_secs: f64,
    },
    FunnelStarted {
        node: String,
        direction: [f64; 3],
        time_secs: f64,
    },
    NodeEnded {
        node: String,
        event: TransitionEvent,
        time_secs: f64,
        /// TCP position when it ended, base frame, m.
        position_m: [f64; 3],
    },
    CorrectionRequested(CorrectionRequest),
    Finished {
        time_secs: f64,
    },
}

/// Where execution stands.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", tag = "status")]
pub enum Status {
    Running,
    /// The last node ran to its end.
    Finished,
    /// Stopped in a safe hold, waiting for a correction.
    NeedsCorrection(CorrectionRequest),
}

enum Running {
    FreeSpace(Box<FreeSpacePrimitive>),
    Plane(Box<PlanePrimitive>),
    Translation(Box<TranslationPrimitive>),
    Rotation(Box<RotationPrimitive>),
}

impl Running {
    fn step(&mut self, obs: &Observation) -> Step {
        match self {
            Running::FreeSpace(p) => p.step(obs),
            Running::Plane(p) => p.step(obs),
            Running::Translation(p) => p.step(obs),
            Running::Rotation(p) => p.step(obs),
        }
    }
}

#[derive(Debug, Clone, Copy)]
enum After {
    /// Command the gripper to `g`, wait for it to settle, then check the grasp.
    Gripper {
        g: f64,
        since_secs: f64,
        last_g: f64,
    },
    Funnel {
        dir: Vector3<f64>,
        from: Vector3<f64>,
    },
}

struct Active {
    index: usize,
    started_secs: f64,
    primitive: Running,
    after: Option<After>,
    /// Force kept along this direction while breaking-contact is expected.
    hold: Option<Vector3<f64>>,
}

/// Runs a policy graph.
pub struct Executor {
    graph: PolicyGraph,
    config: ExecutorConfig,
    make_aligner: fn() -> Box<dyn Aligner>,
    active: Option<Active>,
    status: Status,
    events: Vec<ExecEvent>,
    /// The gripper opening while holding a part, once known.
    grasp_g: Option<f64>,
    gripper_cmd: Option<f64>,
}

impl std::fmt::Debug for Executor {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Executor")
            .field("node", &self.current_node())
            .field("status", &self.status)
            .finish()
    }
}

/// The anticipated constraint direction of a node: into a plane, along a translation.
fn constraint_direction(node: &Node) -> Option<Vector3<f64>> {
    match &node.params {
        PrimitiveParams::Plane { normal, .. } => Some(-Vector3::from(*normal)),
        PrimitiveParams::Translation { direction, .. } => Some(Vector3::from(*direction)),
        _ => None,
    }
}

impl Executor {
    /// An executor of `graph` (validated) with the identity aligner.
    pub fn new(graph: PolicyGraph, config: ExecutorConfig) -> Self {
        Executor {
            graph,
            config,
            make_aligner: || Box::new(IdentityAligner),
            active: None,
            status: Status::Running,
            events: Vec::new(),
            grasp_g: None,
            gripper_cmd: None,
        }
    }

    pub fn status(&self) -> &Status {
        &self.status
    }

    pub fn graph(&self) -> &PolicyGraph {
        &self.graph
    }

    /// The id of the node running now.
    pub fn current_node(&self) -> Option<&str> {
        self.active
            .as_ref()
            .map(|a| self.graph.nodes[a.index].id.as_str())
    }

    /// Events since the last call.
    pub fn drain_events(&mut self) -> Vec<ExecEvent> {
        std::mem::take(&mut self.events)
    }

    fn start(&mut self, index: usize, obs: &Observation) {
        let node = &self.graph.nodes[index];
        let seed = self.config.seed ^ ((index as u64 + 1) * 0x9e37_79b9);
        let c = &self.config;
        let primitive = match &node.params {
            PrimitiveParams::FreeSpace { trajectory, .. } => Running::FreeSpace(Box::new(
                FreeSpacePrimitive::new(c.free_space, trajectory.clone(), (self.make_aligner)()),
            )),
            PrimitiveParams::Plane {
                normal, trajectory, ..
            } => Running::Plane(Box::new(PlanePrimitive::new(
                c.plane,
                Vector3::from(*normal),
                trajectory.clone(),
            ))),
            PrimitiveParams::Translation { direction, .. } => Running::Translation(Box::new(
                TranslationPrimitive::new(c.translation, Vector3::from(*direction), seed),
            )),
            PrimitiveParams::Rotation {
                axis,
                point_m,
                angle_rad,
                hand_start,
                ..
            } => {
                let mut rc = c.rotation;
                rc.direction = if *angle_rad < 0.0 { -1.0 } else { 1.0 };
                let (mut u, mut p) = (Vector3::from(*axis), Vector3::from(*point_m));
                if let Some(h) = hand_start {
                    // The axis where it was relative to the hand in the demonstration.
                    let now_from_demo = obs.base_from_ee * h.pose().inverse();
                    u = now_from_demo.rotation * u;
                    p = (now_from_demo * nalgebra::Point3::from(p)).coords;
                }
                Running::Rotation(Box::new(RotationPrimitive::new(rc, u, p, seed)))
            }
        };
        let mut hold = if node.expected_event == TransitionEvent::BreakingContact {
            self.graph
                .expected_next(&node.id)
                .and_then(constraint_direction)
        } else {
            None
        };
        // A turn can only break contact along its axis (the rotation primitive's
        // breaking-contact is a displacement along it): keep the force there, so that a
        // demonstrated sideways lean in the next phase's fit does not push the part off-centre.
        if let (Some(d), Running::Rotation(r)) = (hold, &primitive) {
            let u = r.initial_axis();
            hold = (u.dot(&d).abs() > 0.5).then(|| u * u.dot(&d).signum());
        }
        self.events.push(ExecEvent::NodeStarted {
            node: node.id.clone(),
            kind: node.kind,
            time_secs: obs.time_secs,
        });
        self.active = Some(Active {
            index,
            started_secs: obs.time_secs,
            primitive,
            after: None,
            hold,
        });
    }

    fn request(&mut self, index: usize, observed: Observed, obs: &Observation) {
        let node = &self.graph.nodes[index];
        let t = obs.base_from_ee.translation.vector;
        let q = obs.base_from_ee.rotation.coords;
        let message = format!(
            "{} primitive '{}' expected {:?} but observed {}; demonstrate a correction from here",
            format!("{:?}", node.kind)
                .replace("Space", "-space")
                .to_lowercase(),
            node.id,
            node.expected_event,
            observed
        );
        let req = CorrectionRequest {
            node: node.id.clone(),
            kind: node.kind,
            expected: node.expected_event,
            observed,
            time_secs: obs.time_secs,
            position_m: [t.x, t.y, t.z],
            quaternion_xyzw: [q.x, q.y, q.z, q.w],
            wrench_base: obs.wrench_base,
            gripper_g: obs.gripper_g,
            message,
        };
        self.events
            .push(ExecEvent::CorrectionRequested(req.clone()));
        self.status = Status::NeedsCorrection(req);
        self.active = None;
    }

    /// A node ended with `event`: follow the transition, finish, or ask for a correction.
    fn ended(&mut self, index: usize, event: TransitionEvent, obs: &Observation) {
        let node = &self.graph.nodes[index];
        let id = node.id.clone();
        let last = !self.graph.edges.iter().any(|e| e.from == id);
        let next = self.graph.next(&id, event).map(|n| n.id.clone());
        // The last node ran to its end when its primitive completed or was blocked at the end.
        let finished = last
            && next.is_none()
            && matches!(
                event,
                TransitionEvent::Done | TransitionEvent::MakingContact
            )
            && node.expected_event == TransitionEvent::Done;
        if finished || next.is_some() {
            let p = obs.base_from_ee.translation.vector;
            self.events.push(ExecEvent::NodeEnded {
                node: id,
                event,
                time_secs: obs.time_secs,
                position_m: [p.x, p.y, p.z],
            });
        }
        if finished {
            self.events.push(ExecEvent::Finished {
                time_secs: obs.time_secs,
            });
            self.status = Status::Finished;
            self.active = None;
        } else if let Some(next) = next {
            let k = self
                .graph
                .nodes
                .iter()
                .position(|n| n.id == next)
                .unwrap_or(index);
            self.start(k, obs);
        } else {
            self.request(index, Observed::Event(event), obs);
        }
    }

    fn hold_step(&self, obs: &Observation) -> Step {
        let mut s = Step::toward(obs, None, self.config.free_space.compliance, None);
        s.setpoint.gripper_g = self.gripper_cmd;
        s
    }

    /// One step at the supervisory rate.
    pub fn step(&mut self, obs: &Observation) -> Step {
        if self.status != Status::Running {
            return self.hold_step(obs);
        }
        if self.active.is_none() {
            if obs.gripper_g > 0.03 && obs.gripper_g < 0.9 {
                self.grasp_g = Some(obs.gripper_g);
            }
            let start = self
                .graph
                .nodes
                .iter()
                .position(|n| n.id == self.graph.start)
                .unwrap_or(0);
            self.start(start, obs);
        }
        let Some(mut a) = self.active.take() else {
            return self.hold_step(obs);
        };
        let index = a.index;
        if obs.time_secs - a.started_secs > self.config.node_timeout_secs {
            self.request(index, Observed::Timeout, obs);
            return self.hold_step(obs);
        }
        if let Some(g) = self.grasp_g
            && self.gripper_cmd != Some(1.0)
            && obs.gripper_g < g * self.config.lost_grasp_fraction
        {
            self.request(index, Observed::GraspLost, obs);
            return self.hold_step(obs);
        }
        let node_id = self.graph.nodes[index].id.clone();
        let expected = self.graph.nodes[index].expected_event;
        let next_dir = self
            .graph
            .expected_next(&node_id)
            .and_then(constraint_direction);
        let c = self.config;
        let p = obs.base_from_ee.translation.vector;
        let mut step = match a.after {
            None => {
                let mut s = a.primitive.step(obs);
                if let Some(g) = s.setpoint.gripper_g {
                    self.gripper_cmd = Some(g);
                }
                if let (Running::FreeSpace(fs), Some(TransitionEvent::Done)) =
                    (&a.primitive, s.event)
                {
                    if fs.problem.is_some() {
                        self.request(index, Observed::AlignmentFailed, obs);
                        return self.hold_step(obs);
                    }
                    // What ends a free-space node: a grasp, a contact to make, or its end.
                    let want_g = match expected {
                        TransitionEvent::GripperClose => Some(0.0),
                        TransitionEvent::GripperOpen => Some(1.0),
                        _ => None,
                    };
                    if let Some(g) = want_g {
                        a.after = Some(After::Gripper {
                            g,
                            since_secs: obs.time_secs,
                            last_g: obs.gripper_g,
                        });
                        s.event = None;
                    } else if expected == TransitionEvent::MakingContact {
                        let dir = next_dir.unwrap_or(-Vector3::z());
                        a.after = Some(After::Funnel { dir, from: p });
                        self.events.push(ExecEvent::FunnelStarted {
                            node: node_id.clone(),
                            direction: [dir.x, dir.y, dir.z],
                            time_secs: obs.time_secs,
                        });
                        s.event = None;
                    }
                }
                s
            }
            Some(After::Gripper {
                g,
                since_secs,
                last_g,
            }) => {
                self.gripper_cmd = Some(g);
                let mut s = Step::toward(obs, None, c.free_space.compliance, None);
                s.setpoint.gripper_g = Some(g);
                if (obs.gripper_g - last_g).abs() > 0.002 {
                    a.after = Some(After::Gripper {
                        g,
                        since_secs: obs.time_secs,
                        last_g: obs.gripper_g,
                    });
                } else if obs.time_secs - since_secs > c.free_space.gripper_settle_secs {
                    if g < 0.5 {
                        if obs.gripper_g < 0.02 {
                            self.request(index, Observed::GraspLost, obs);
                            return self.hold_step(obs);
                        }
                        self.grasp_g = Some(obs.gripper_g);
                        s.event = Some(TransitionEvent::GripperClose);
                    } else {
                        self.grasp_g = None;
                        s.event = Some(TransitionEvent::GripperOpen);
                    }
                }
                s
            }
            Some(After::Funnel { dir, from }) => {
                let f = Vector3::new(obs.wrench_base[0], obs.wrench_base[1], obs.wrench_base[2]);
                let event = if -f.dot(&dir) > c.contact_n {
                    Some(TransitionEvent::MakingContact)
                } else if (p - from).dot(&dir) > c.funnel_max_m {
                    Some(TransitionEvent::NoContact)
                } else {
                    None
                };
                let goal = Translation3::from(dir * 0.01) * obs.base_from_ee;
                let mut s = Step::toward(obs, Some(goal), c.free_space.compliance, None);
                s.event = event;
                s
            }
        };
        if let (Some(d), None) = (a.hold, step.event) {
            let k = step.setpoint.compliance.stiffness[0].max(1.0);
            let limit = step.setpoint.compliance.wrench_limit[0];
            let hold_n = (c.hold_fraction * limit).max(c.hold_min_n).min(limit);
            let g = step.setpoint.base_from_goal.translation.vector;
            let g = g + d * ((p - g).dot(&d) + hold_n / k);
            step.setpoint.base_from_goal =
                Isometry3::from_parts(Translation3::from(g), step.setpoint.base_from_goal.rotation);
        }
        if step.setpoint.gripper_g.is_none() {
            step.setpoint.gripper_g = self.gripper_cmd;
        }
        if let Some(e) = step.event {
            self.active = Some(a);
            self.ended(index, e, obs);
            let mut s = self.hold_step(obs);
            if self.status == Status::Running {
                s.event = None;
            } else {
                s.event = Some(e);
            }
            return s;
        }
        self.active = Some(a);
        step
    }

    /// The setpoint that holds the hand where it is (for stops).
    pub fn hold(&self, obs: &Observation) -> Setpoint {
        self.hold_step(obs).setpoint
    }
}
