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
//! Both move the goal along their direction at up to `approach_speed_m_s`: what they run into
//! (the surface, the floor the part drops onto) is met at a speed at which the compliant
//! controller keeps the wrench limit (Fig. 8's 2 cm/s, not Table I's 3 cm/s twist limit).
//!
//! Failure detection: when a primitive ends with another event than the node expects (and no
//! transition exists for it; a free-space replay that is blocked ends with making-contact),
//! when a node times out, or when the grasp is lost (the fingers close on nothing), the
//! executor stops in a safe hold and raises a [`CorrectionRequest`]
//! naming the node, the expected and the observed event and the robot's state. Sans-IO like the
//! primitives: observations in, setpoints and events out.

use nalgebra::{Isometry3, Translation3, Vector3};
use serde::{Deserialize, Serialize};

use crate::free_space_primitive::{Aligner, FreeSpaceConfig, FreeSpacePrimitive, IdentityAligner};
use crate::plane_primitive::{PlaneConfig, PlanePrimitive};
use crate::policy_graph::{Node, PolicyGraph, PrimitiveKind, PrimitiveParams, TransitionEvent};
use crate::primitive::{Compliance, Observation, Primitive, Setpoint, Step};
use crate::rotation_primitive::{RotationConfig, RotationPrimitive};
use crate::translation_primitive::{SAMPLE_TRAVEL_M, TranslationConfig, TranslationPrimitive};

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
    /// The fastest the funnel's and the held force's goal moves along their direction, m/s.
    pub approach_speed_m_s: f64,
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
            approach_speed_m_s: 0.02,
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

    /// The speed at which expected contacts are approached (funnel, held force, translation),
    /// with the translation's sampling period keeping 6 mm of travel per sample (twice the
    /// tracker's update threshold). Table I's twist limit, 3 cm/s, lands the puzzle's part on
    /// its ledges with up to 1.55 F_m (`studio eval --approach-speed 0.03`); the default 2 cm/s
    /// keeps F_m.
    pub fn with_approach_speed(mut self, speed_m_s: f64) -> Self {
        let speed = speed_m_s.max(1e-3);
        self.approach_speed_m_s = speed;
        self.translation.speed_m_s = speed;
        self.translation.sample_period_secs = SAMPLE_TRAVEL_M / speed;
        self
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
        /// The goal's distance along `dir` from `from`, m.
        goal_m: f64,
        last_secs: f64,
    },
}

struct Active {
    index: usize,
    started_secs: f64,
    primitive: Running,
    after: Option<After>,
    /// Force kept along this direction while breaking-contact is expected.
    hold: Option<Vector3<f64>>,
    /// The held goal's coordinate along `hold` and when it was set.
    hold_goal: Option<(f64, f64)>,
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
            hold_goal: None,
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
                if let (Running::FreeSpace(fs), Some(TransitionEvent::MakingContact)) =
                    (&a.primitive, s.event)
                    && fs.blocked_at_secs.is_some()
                    && expected != TransitionEvent::MakingContact
                {
                    // Blocked where the demonstration moved freely, and no contact was
                    // expected here (a contact that was expected is the funnel's, found early).
                    self.request(index, Observed::Event(TransitionEvent::MakingContact), obs);
                    return self.hold_step(obs);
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
                        a.after = Some(After::Funnel {
                            dir,
                            from: p,
                            goal_m: 0.0,
                            last_secs: obs.time_secs,
                        });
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
            Some(After::Funnel {
                dir,
                from,
                goal_m,
                last_secs,
            }) => {
                let f = Vector3::new(obs.wrench_base[0], obs.wrench_base[1], obs.wrench_base[2]);
                let along = (p - from).dot(&dir);
                let event = if -f.dot(&dir) > c.contact_n {
                    Some(TransitionEvent::MakingContact)
                } else if along > c.funnel_max_m {
                    Some(TransitionEvent::NoContact)
                } else {
                    None
                };
                // The goal runs ahead at the approach speed, at most 1 cm ahead of the hand.
                let dt = (obs.time_secs - last_secs).clamp(0.0, 0.1);
                let goal_m = (goal_m + c.approach_speed_m_s * dt).min(along + 0.01);
                a.after = Some(After::Funnel {
                    dir,
                    from,
                    goal_m,
                    last_secs: obs.time_secs,
                });
                let goal = Translation3::from(dir * (goal_m - along)) * obs.base_from_ee;
                let mut s = Step::toward(obs, Some(goal), c.free_space.compliance, None);
                s.event = event;
                s
            }
        };
        if let (Some(d), None) = (a.hold, step.event) {
            let k = step.setpoint.compliance.stiffness[0].max(1.0);
            let limit = step.setpoint.compliance.wrench_limit[0];
            let hold_n = (c.hold_fraction * limit).max(c.hold_min_n).min(limit);
            // The goal's coordinate along d: hold_n / K ahead of the hand, advancing at most at
            // the approach speed (when the constraint gives way, the hand follows at that speed).
            let want = p.dot(&d) + hold_n / k;
            let along = match a.hold_goal {
                Some((prev, at)) => {
                    let dt = (obs.time_secs - at).clamp(0.0, 0.1);
                    want.min(prev + c.approach_speed_m_s * dt)
                }
                // It starts at the hand and builds the force up at the approach speed.
                None => p.dot(&d),
            };
            a.hold_goal = Some((along, obs.time_secs));
            let g = step.setpoint.base_from_goal.translation.vector;
            let g = g + d * (along - g.dot(&d));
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::policy_graph::{Edge, SCHEMA_VERSION, TrajectoryPoint};
    use nalgebra::UnitQuaternion;

    fn node(id: &str, kind: PrimitiveKind, params: PrimitiveParams, e: TransitionEvent) -> Node {
        Node {
            id: id.into(),
            kind,
            params,
            source_segment: None,
            expected_event: e,
            evidence: Vec::new(),
        }
    }

    fn graph(nodes: Vec<Node>) -> PolicyGraph {
        let edges = nodes
            .windows(2)
            .map(|w| Edge {
                from: w[0].id.clone(),
                to: w[1].id.clone(),
                on: w[0].expected_event,
            })
            .collect();
        PolicyGraph {
            schema_version: SCHEMA_VERSION,
            version: 1,
            parent_version: None,
            task: None,
            start: nodes[0].id.clone(),
            nodes,
            edges,
        }
    }

    /// A point hand under the compliant controller, reduced to its twist limit: each 10 ms step
    /// it moves towards the goal by at most `V_m Δt` per axis, and a floor at `floor_z` stops
    /// it, pushing back with the spring force of the goal below it (up to F_m).
    struct Hand {
        p: Vector3<f64>,
        t: f64,
        floor_z: f64,
        force_z: f64,
        path: Vec<(f64, Vector3<f64>)>,
    }

    impl Hand {
        fn obs(&self) -> Observation {
            Observation {
                time_secs: self.t,
                base_from_ee: Isometry3::from_parts(
                    Translation3::from(self.p),
                    UnitQuaternion::identity(),
                ),
                wrench_ee: [0.0, 0.0, -self.force_z, 0.0, 0.0, 0.0],
                wrench_base: [0.0, 0.0, self.force_z, 0.0, 0.0, 0.0],
                gripper_g: 1.0,
            }
        }

        fn follow(&mut self, s: &Setpoint) {
            let c = s.compliance;
            let goal = s.base_from_goal.translation.vector;
            for i in 0..3 {
                let vmax = c.twist_limit[i] * 0.01;
                self.p[i] += (goal[i] - self.p[i]).clamp(-vmax, vmax);
            }
            self.force_z = 0.0;
            if self.p.z < self.floor_z {
                self.force_z = (c.stiffness[2] * (self.floor_z - goal.z)).min(c.wrench_limit[2]);
                self.p.z = self.floor_z;
            }
            self.t += 0.01;
            self.path.push((self.t, self.p));
        }

        /// Fastest motion along `-z` over any 0.1 s of the path between `from` and `to`, m/s.
        fn max_descent(&self, from: f64, to: f64) -> f64 {
            let pts: Vec<_> = self
                .path
                .iter()
                .filter(|(t, _)| *t >= from && *t <= to)
                .collect();
            pts.windows(11)
                .map(|w| (w[0].1.z - w[10].1.z) / (w[10].0 - w[0].0))
                .fold(0.0, f64::max)
        }
    }

    fn run(exec: &mut Executor, hand: &mut Hand, secs: f64) -> Vec<ExecEvent> {
        let mut events = Vec::new();
        while hand.t < secs && *exec.status() == Status::Running {
            let step = exec.step(&hand.obs());
            events.extend(exec.drain_events());
            hand.follow(&step.setpoint);
        }
        events
    }

    fn started(events: &[ExecEvent], id: &str) -> Option<f64> {
        events.iter().find_map(|e| match e {
            ExecEvent::NodeStarted {
                node, time_secs, ..
            } if node == id => Some(*time_secs),
            _ => None,
        })
    }

    #[test]
    fn the_funnel_approaches_the_next_plane_at_the_approach_speed_and_makes_contact() {
        let start = Vector3::new(0.5, 0.0, 0.3);
        let point = |t: f64, z: f64| TrajectoryPoint {
            time_secs: t,
            position_m: [start.x, start.y, z],
            quaternion_xyzw: [0.0, 0.0, 0.0, 1.0],
            gripper_g: 1.0,
            force_n: [0.0; 3],
        };
        let g = graph(vec![
            node(
                "p1",
                PrimitiveKind::FreeSpace,
                PrimitiveParams::FreeSpace {
                    waypoints: [0, 2],
                    trajectory: vec![point(0.0, 0.3), point(1.0, 0.29)],
                },
                TransitionEvent::MakingContact,
            ),
            node(
                "p2",
                PrimitiveKind::Plane,
                PrimitiveParams::Plane {
                    normal: [0.0, 0.0, 1.0],
                    residual_m: 0.0,
                    trajectory: Vec::new(),
                },
                TransitionEvent::BreakingContact,
            ),
        ]);
        let mut exec = Executor::new(g, ExecutorConfig::default());
        let mut hand = Hand {
            p: start,
            t: 0.0,
            floor_z: 0.22,
            force_z: 0.0,
            path: Vec::new(),
        };
        let events = run(&mut exec, &mut hand, 20.0);
        let funnel = events
            .iter()
            .find_map(|e| match e {
                ExecEvent::FunnelStarted { time_secs, .. } => Some(*time_secs),
                _ => None,
            })
            .expect("the funnel started");
        let contact = started(&events, "p2").expect("contact was made: the plane started");
        let v = hand.max_descent(funnel, contact);
        assert!(v > 0.015, "the funnel moved down at {v:.4} m/s");
        assert!(
            v <= ExecutorConfig::default().approach_speed_m_s + 1e-9,
            "the funnel moved at {v:.4} m/s, faster than the approach speed"
        );
    }

    #[test]
    fn the_held_force_follows_a_constraint_that_gives_way_at_the_approach_speed() {
        // A translation along x, breaking contact into a translation down: while the break is
        // pending, a force is held along -z; the floor gives way at once (the hand is free), so
        // the hand descends, but no faster than the approach speed (Table I's twist limit,
        // which the point hand obeys, would let it go at 3 cm/s).
        let g = graph(vec![
            node(
                "p1",
                PrimitiveKind::Translation,
                PrimitiveParams::Translation {
                    direction: [1.0, 0.0, 0.0],
                    residual_m: 0.0,
                },
                TransitionEvent::BreakingContact,
            ),
            node(
                "p2",
                PrimitiveKind::Translation,
                PrimitiveParams::Translation {
                    direction: [0.0, 0.0, -1.0],
                    residual_m: 0.0,
                },
                TransitionEvent::Done,
            ),
        ]);
        let config = ExecutorConfig::default();
        let mut exec = Executor::new(g, config);
        let mut hand = Hand {
            p: Vector3::new(0.5, 0.0, 0.3),
            t: 0.0,
            floor_z: f64::NEG_INFINITY,
            force_z: 0.0,
            path: Vec::new(),
        };
        let events = run(&mut exec, &mut hand, 6.0);
        let broke = started(&events, "p2").unwrap_or(hand.t);
        let v = hand.max_descent(0.0, broke);
        assert!(v > 0.01, "the held force moved the hand down at {v:.4} m/s");
        assert!(
            v <= config.approach_speed_m_s + 1e-9,
            "the hand fell at {v:.4} m/s under the held force"
        );
        let v_next = hand.max_descent(broke, hand.t);
        assert!(
            v_next <= config.translation.speed_m_s + 1e-9,
            "the next translation moved at {v_next:.4} m/s"
        );
    }
}
