//! Runs a policy graph (paper Sec. IV-B): one EC primitive at a time, following the
//! transitions on the events the primitives report, with the funnels, the held force and the
//! gripper phase between them, and a correction request where an expected event does not
//! come.

use nalgebra::{Isometry3, Point3, Vector3};

use super::config::ExecutorConfig;
use super::correction::{CorrectionRequest, Observed};
use super::events::{ExecEvent, Status};
use super::funnel::Funnel;
use super::gripper_phase::{GripperOutcome, GripperPhase};
use super::held_force::HeldForce;
use crate::policy::{Node, PolicyGraph, PrimitiveParams, TransitionEvent};
use crate::primitives::{
    Aligner, FreeSpacePrimitive, IdentityAligner, Observation, PlanePrimitive, Primitive,
    RotationPrimitive, Setpoint, Step, TranslationPrimitive, short_of_contact,
};

enum Running {
    FreeSpace(Box<FreeSpacePrimitive>),
    Plane(Box<PlanePrimitive>),
    Translation(Box<TranslationPrimitive>),
    Rotation(Box<RotationPrimitive>),
}

impl Running {
    fn primitive(&self) -> &dyn Primitive {
        match self {
            Running::FreeSpace(p) => p.as_ref(),
            Running::Plane(p) => p.as_ref(),
            Running::Translation(p) => p.as_ref(),
            Running::Rotation(p) => p.as_ref(),
        }
    }

    fn primitive_mut(&mut self) -> &mut dyn Primitive {
        match self {
            Running::FreeSpace(p) => p.as_mut(),
            Running::Plane(p) => p.as_mut(),
            Running::Translation(p) => p.as_mut(),
            Running::Rotation(p) => p.as_mut(),
        }
    }

    fn step(&mut self, obs: &Observation) -> Step {
        match self {
            Running::FreeSpace(p) => p.step(obs),
            Running::Plane(p) => p.step(obs),
            Running::Translation(p) => p.step(obs),
            Running::Rotation(p) => p.step(obs),
        }
    }
}

/// What a free-space node does after its primitive has ended, before the node ends.
#[derive(Debug, Clone, Copy)]
enum After {
    /// Command the gripper, wait for it to settle, then check the grasp.
    Gripper(GripperPhase),
    /// Move along the next EC's direction until contact.
    Funnel(Funnel),
}

/// What the executor does after the last node of a policy that lets go at the end.
#[derive(Debug, Clone, Copy)]
enum Ending {
    /// Opening the gripper, waiting for the fingers to settle.
    Opening(GripperPhase),
    /// Backing off along the tool axis from `from` by `by_m`, since robot time `since_secs`.
    Retreating {
        from: nalgebra::Isometry3<f64>,
        by_m: f64,
        since_secs: f64,
    },
}

/// A last rotation node is done once it has turned this share of the demonstrated angle (the
/// fit's): a turn to a stop ends there instead of pressing on against the stop until the
/// belief wanders. All of it: the demonstrated turn ended at the stop, and the key's play in
/// its keyhole (±3°) lets the hand reach that angle with the plug at its stop.
const DONE_TURN_FRACTION: f64 = 1.0;

/// A turn about the tool's axis waits up to this long for the part to come to rest first (a
/// key still dropping on into its keyhole from the slide that found it), s.
const TOOL_TURN_SETTLE_SECS: f64 = 0.5;

/// A recovery whose replay has not advanced for this long is over: the EC motion takes over
/// from where the hand is, s.
const RECOVERY_STALL_SECS: f64 = 3.0;

/// The farthest the hand backs off after letting go while it still feels contact (a handle
/// springing back against the palm follows it), in steps of `release_retreat_m`, m.
const RETREAT_MAX_M: f64 = 0.12;
/// The longest one step of the back-off may take, s (free space at the twist limit: 3 cm take
/// about a second).
const RETREAT_TIMEOUT_SECS: f64 = 3.0;
/// The back-off has arrived within this distance of its goal, m.
const RETREAT_ARRIVED_M: f64 = 0.002;

struct Active {
    index: usize,
    started_secs: f64,
    primitive: Running,
    /// A correction's recovery, replayed before the primitive's EC motion.
    recovery: Option<Box<FreeSpacePrimitive>>,
    after: Option<After>,
    /// The force kept while breaking-contact is expected, or while a turn about a fitted
    /// axis keeps a part pressed into the seat the node before pushed it into.
    hold: Option<HeldForce>,
    /// Whether a plane's servo result has been reported.
    servo_said: bool,
}

/// Makes the aligner of a free-space node, or the servo of a plane node, from the visual
/// reference it carries.
pub type AlignerFactory = Box<dyn Fn(&Node) -> Box<dyn Aligner> + Send + Sync>;

/// Runs a policy graph.
pub struct Executor {
    graph: PolicyGraph,
    config: ExecutorConfig,
    make_aligner: AlignerFactory,
    /// Whether the aligners see (`with_aligners`): only then do plane nodes servo.
    sees: bool,
    /// What the last free-space alignment found: the demonstration's frame in the scene. The
    /// nodes after it run with their parameters carried by it.
    scene_from_demo: Isometry3<f64>,
    active: Option<Active>,
    status: Status,
    events: Vec<ExecEvent>,
    /// The gripper opening while holding a part, once known.
    grasp_g: Option<f64>,
    gripper_cmd: Option<f64>,
    ending: Option<Ending>,
}

impl std::fmt::Debug for Executor {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Executor")
            .field("node", &self.current_node())
            .field("status", &self.status)
            .finish()
    }
}

/// `node` with its parameters carried from the demonstration's frame into the scene by
/// `t` (what the last alignment found): directions rotated, points and trajectories moved.
/// Parameters relative to the hand (a rotation axis kept where it was relative to the hand,
/// or about the tool's own axis) are left as they are.
fn carried(node: &Node, t: &Isometry3<f64>) -> Node {
    let mut n = node.clone();
    if *t == Isometry3::identity() {
        return n;
    }
    let dir = |v: &mut [f64; 3]| *v = (t.rotation * Vector3::from(*v)).into();
    let traj = |tr: &mut Vec<crate::policy::TrajectoryPoint>| {
        for p in tr.iter_mut() {
            p.set_pose(&(t * p.pose()));
            let f = t.rotation * Vector3::from(p.force_n);
            p.force_n = f.into();
        }
    };
    match &mut n.params {
        // A node that aligns itself replays in the demonstration's frame: its aligner finds
        // the whole transform.
        PrimitiveParams::FreeSpace {
            trajectory,
            visual_reference: None,
            ..
        } => traj(trajectory),
        PrimitiveParams::FreeSpace { .. } => {}
        PrimitiveParams::Plane {
            normal, trajectory, ..
        } => {
            dir(normal);
            traj(trajectory);
        }
        PrimitiveParams::Translation { direction, .. } => dir(direction),
        PrimitiveParams::Rotation {
            axis,
            point_m,
            hand_start,
            about_tool_axis,
            ..
        } => {
            if hand_start.is_none() && !*about_tool_axis {
                dir(axis);
                *point_m = (t * Point3::from(*point_m)).coords.into();
            }
        }
    }
    n
}

/// The share of the rotational stiffness a turn about a fitted axis keeps across the axis
/// ([`crate::primitives::RotationConfig::across_rot_stiffness`]): 5 %, 10 N·m/rad of Table
/// I's 200, so that a model 20° off leans on the part with a few tenths of a newton-metre.
const FITTED_AXIS_ACROSS_STIFFNESS: f64 = 0.05;

/// A node's constraint direction within this angle's cosine (45°) of a turn's axis presses
/// the part along it.
const PRESSED_ALONG_AXIS_COS: f64 = std::f64::consts::FRAC_1_SQRT_2;

/// The anticipated constraint direction of a node: into a plane, along a translation,
/// carried into the scene by `t` (what the last alignment found), as the node itself will be.
fn constraint_direction(node: &Node, t: &Isometry3<f64>) -> Option<Vector3<f64>> {
    let d = match &node.params {
        PrimitiveParams::Plane { normal, .. } => -Vector3::from(*normal),
        PrimitiveParams::Translation { direction, .. } => Vector3::from(*direction),
        _ => return None,
    };
    Some(t.rotation * d)
}

impl Executor {
    /// The index of the node that ended last, if any.
    fn last_ended(&self) -> Option<usize> {
        let id = self.events.iter().rev().find_map(|e| match e {
            ExecEvent::NodeEnded { node, .. } => Some(node.as_str()),
            _ => None,
        })?;
        self.graph.nodes.iter().position(|n| n.id == id)
    }

    /// An executor of `graph` (validated) with the identity aligner.
    pub fn new(graph: PolicyGraph, config: ExecutorConfig) -> Self {
        let mut e = Self::with_aligners(graph, config, Box::new(|_| Box::new(IdentityAligner)));
        e.sees = false;
        e
    }

    /// An executor of `graph` whose free-space nodes align with the aligners `make` gives.
    pub fn with_aligners(graph: PolicyGraph, config: ExecutorConfig, make: AlignerFactory) -> Self {
        Executor {
            graph,
            config,
            make_aligner: make,
            sees: true,
            scene_from_demo: Isometry3::identity(),
            active: None,
            status: Status::Running,
            events: Vec::new(),
            grasp_g: None,
            gripper_cmd: None,
            ending: None,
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

    /// Whether the running primitive waits for a wrist-camera frame (it holds until given).
    pub fn wants_frame(&self) -> bool {
        self.active
            .as_ref()
            .is_some_and(|a| a.after.is_none() && a.primitive.primitive().wants_frame())
    }

    /// The frame the running primitive asked for.
    pub fn give_frame(&mut self, frame: crate::primitives::Frame) {
        if let Some(a) = self.active.as_mut() {
            a.primitive.primitive_mut().give_frame(frame);
        }
    }

    /// The transform the last free-space alignment found (identity before any).
    pub fn scene_from_demo(&self) -> Isometry3<f64> {
        self.scene_from_demo
    }

    /// The primitive of node `index` (carried into the scene), instantiated where the hand is.
    fn build(&self, index: usize, obs: &Observation) -> Running {
        let node = &carried(&self.graph.nodes[index], &self.scene_from_demo);
        let seed = self.config.seed ^ ((index as u64 + 1) * 0x9e37_79b9);
        let c = &self.config;
        match &node.params {
            PrimitiveParams::FreeSpace {
                trajectory,
                visual_reference,
                ..
            } => {
                // Short of a contact to make, in the frame the trajectory is replayed in.
                let frame = if visual_reference.is_some() {
                    Isometry3::identity()
                } else {
                    self.scene_from_demo
                };
                let into = (node.expected_event == TransitionEvent::MakingContact
                    && c.contact_standoff_m > 0.0)
                    .then(|| self.graph.expected_next(&node.id))
                    .flatten()
                    .and_then(|n| constraint_direction(n, &frame));
                let trajectory = match into {
                    Some(d) => short_of_contact(trajectory, &d, c.contact_standoff_m),
                    None => trajectory.clone(),
                };
                Running::FreeSpace(Box::new(FreeSpacePrimitive::new(
                    c.free_space,
                    trajectory,
                    (self.make_aligner)(node),
                )))
            }
            PrimitiveParams::Plane {
                normal,
                trajectory,
                visual_reference,
                ..
            } => {
                let plane =
                    PlanePrimitive::new(c.plane, Vector3::from(*normal), trajectory.clone());
                Running::Plane(Box::new(match visual_reference {
                    Some(r) if self.sees && c.plane.servo_looks > 0 => {
                        plane.with_servo((self.make_aligner)(node), r.base_from_ee)
                    }
                    _ => plane,
                }))
            }
            PrimitiveParams::Translation { direction, .. } => Running::Translation(Box::new(
                TranslationPrimitive::new(c.translation, Vector3::from(*direction), seed),
            )),
            PrimitiveParams::Rotation {
                axis,
                point_m,
                angle_rad,
                hand_start,
                about_tool_axis,
                ..
            } => {
                let mut rc = c.rotation;
                rc.direction = if *angle_rad < 0.0 { -1.0 } else { 1.0 };
                if node.expected_event == TransitionEvent::Done {
                    // The last phase turns as far as it was demonstrated.
                    rc.done_at_rad = Some(DONE_TURN_FRACTION * angle_rad.abs());
                }
                let (mut u, mut p) = (Vector3::from(*axis), Vector3::from(*point_m));
                if let Some(h) = hand_start {
                    // The axis where it was relative to the hand in the demonstration.
                    let now_from_demo = obs.base_from_ee * h.pose().inverse();
                    u = now_from_demo.rotation * u;
                    p = (now_from_demo * nalgebra::Point3::from(p)).coords;
                }
                if !*about_tool_axis {
                    rc.across_rot_stiffness = FITTED_AXIS_ACROSS_STIFFNESS;
                }
                if *about_tool_axis {
                    // The grasped part's own axis, where the hand is now: the tool's z
                    // (pointing the way the fitted axis does) through the TCP.
                    let z = obs.base_from_ee.rotation * Vector3::z();
                    u = if z.dot(&u) < 0.0 { -z } else { z };
                    p = obs.base_from_ee.translation.vector;
                    rc.tracker = rc.tool_axis_tracker;
                    rc.hold_when_giving_way = true;
                    rc.settle_secs = TOOL_TURN_SETTLE_SECS;
                }
                Running::Rotation(Box::new(RotationPrimitive::new(rc, u, p, seed)))
            }
        }
    }

    fn start(&mut self, index: usize, obs: &Observation) {
        let node = &carried(&self.graph.nodes[index], &self.scene_from_demo);
        let primitive = self.build(index, obs);
        let recovery = (!node.recovery.is_empty()).then(|| {
            // The correction's recovery, replayed relative to where the node starts.
            let here = obs.base_from_ee * node.recovery[0].pose().inverse();
            let path: Vec<_> = node
                .recovery
                .iter()
                .map(|p| {
                    let mut q = *p;
                    q.set_pose(&(here * p.pose()));
                    q.force_n = (here.rotation * Vector3::from(p.force_n)).into();
                    q
                })
                .collect();
            let config = crate::primitives::FreeSpaceConfig {
                align: false,
                replay_force: true,
                stall_secs: RECOVERY_STALL_SECS,
                ..self.config.free_space
            };
            Box::new(FreeSpacePrimitive::new(
                config,
                path,
                Box::new(IdentityAligner),
            ))
        });
        let mut hold = if node.expected_event == TransitionEvent::BreakingContact {
            self.graph
                .expected_next(&node.id)
                .and_then(|n| constraint_direction(n, &self.scene_from_demo))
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
        // A turn about a fitted axis (not the grasped part's own) that follows a node which
        // pressed the part along that axis (within 45°) keeps pressing it as that node did: a
        // portafilter pushed up into its group head is turned held up against it, so that a
        // turn about a model still wrong, which moves the hand along the true axis too, does
        // not draw the part back out of its seat before the tracker has found the axis.
        if let (None, Running::Rotation(r)) = (hold, &primitive)
            && matches!(
                node.params,
                PrimitiveParams::Rotation {
                    about_tool_axis: false,
                    ..
                }
            )
            && let Some(d) = self.last_ended().and_then(|prev| {
                constraint_direction(&self.graph.nodes[prev], &self.scene_from_demo)
            })
        {
            // Along the way that node pressed (what the scene showed, not the turn's model,
            // which may be tilted).
            hold = (r.initial_axis().dot(&d).abs() > PRESSED_ALONG_AXIS_COS).then_some(d);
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
            recovery,
            after: None,
            hold: hold.map(HeldForce::along),
            servo_said: false,
        });
    }

    fn request(&mut self, index: usize, observed: Observed, obs: &Observation) {
        self.request_saying(index, observed, obs, None);
    }

    /// A correction request, with why (when the primitive said) added to its message.
    fn request_saying(
        &mut self,
        index: usize,
        observed: Observed,
        obs: &Observation,
        why: Option<&str>,
    ) {
        let mut req = CorrectionRequest::new(
            &self.graph.nodes[index],
            observed,
            obs,
            self.scene_from_demo,
        );
        if let Some(why) = why {
            req.message = format!("{} ({why})", req.message);
        }
        self.events
            .push(ExecEvent::CorrectionRequested(req.clone()));
        self.status = Status::NeedsCorrection(Box::new(req));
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
        if finished && self.graph.release_at_end {
            self.active = None;
            self.gripper_cmd = Some(1.0);
            self.ending = Some(Ending::Opening(GripperPhase::new(1.0, obs)));
        } else if finished {
            self.finish(obs);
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

    fn finish(&mut self, obs: &Observation) {
        self.events.push(ExecEvent::Finished {
            time_secs: obs.time_secs,
        });
        self.status = Status::Finished;
        self.active = None;
        self.ending = None;
    }

    /// After the last node: open the gripper, then back off along the tool axis (the hand's
    /// −z: the way it approached), then finish.
    fn ending_step(&mut self, ending: Ending, obs: &Observation) -> Step {
        let c = self.config;
        match ending {
            Ending::Opening(mut phase) => {
                // Holding where it is, the gripper commanded open (`gripper_cmd`).
                let s = self.hold_step(obs);
                if phase.step(obs, c.free_space.gripper_settle_secs) == GripperOutcome::Opened {
                    let p = obs.base_from_ee.translation.vector;
                    self.events.push(ExecEvent::Released {
                        time_secs: obs.time_secs,
                        position_m: [p.x, p.y, p.z],
                    });
                    self.grasp_g = None;
                    self.ending = Some(Ending::Retreating {
                        from: obs.base_from_ee,
                        by_m: c.release_retreat_m,
                        since_secs: obs.time_secs,
                    });
                } else {
                    self.ending = Some(Ending::Opening(phase));
                }
                s
            }
            Ending::Retreating {
                from,
                by_m,
                since_secs,
            } => {
                let goal = from * nalgebra::Translation3::new(0.0, 0.0, -by_m);
                let left = (goal.translation.vector - obs.base_from_ee.translation.vector).norm();
                if left < RETREAT_ARRIVED_M || obs.time_secs - since_secs > RETREAT_TIMEOUT_SECS {
                    let force = Vector3::from_column_slice(&obs.wrench_base[..3]).norm();
                    let further = by_m + c.release_retreat_m;
                    if force > c.contact_n && further <= RETREAT_MAX_M + 1e-9 {
                        // Still touching what it let go of: back off another step.
                        self.ending = Some(Ending::Retreating {
                            from,
                            by_m: further,
                            since_secs: obs.time_secs,
                        });
                    } else {
                        self.finish(obs);
                        return self.hold_step(obs);
                    }
                }
                let mut s = Step::toward(obs, Some(goal), c.free_space.compliance, None);
                s.setpoint.gripper_g = Some(1.0);
                s
            }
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
        if let Some(ending) = self.ending {
            return self.ending_step(ending, obs);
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
        let c = self.config;
        if let Some(r) = a.recovery.as_mut() {
            let mut s = r.step(obs);
            if s.event.is_some() {
                a.recovery = None;
                a.primitive = self.build(index, obs);
                self.events.push(ExecEvent::Recovered {
                    node: node_id.clone(),
                    time_secs: obs.time_secs,
                });
                s.event = None;
            }
            s.setpoint.gripper_g = s.setpoint.gripper_g.or(self.gripper_cmd);
            self.active = Some(a);
            return s;
        }
        let mut step = match a.after {
            None => {
                let mut s = a.primitive.step(obs);
                if let Some(g) = s.setpoint.gripper_g {
                    self.gripper_cmd = Some(g);
                }
                if let Running::Plane(pl) = &a.primitive
                    && let Some(servo) = pl.servo()
                    && let Some(report) = &servo.report
                    && !a.servo_said
                {
                    a.servo_said = true;
                    self.events.push(ExecEvent::Servoed {
                        node: node_id.clone(),
                        looks: servo.looks,
                        moved_m: servo.moved_m,
                        report: report.clone(),
                        time_secs: obs.time_secs,
                    });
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
                    if let Some(why) = fs.problem.clone() {
                        self.request_saying(index, Observed::AlignmentFailed, obs, Some(&why));
                        return self.hold_step(obs);
                    }
                    if matches!(
                        self.graph.nodes[index].params,
                        PrimitiveParams::FreeSpace {
                            visual_reference: Some(_),
                            ..
                        }
                    ) {
                        self.scene_from_demo = fs.transform();
                    }
                    // What ends a free-space node: a grasp, a contact to make, or its end.
                    let want_g = match expected {
                        TransitionEvent::GripperClose => Some(0.0),
                        TransitionEvent::GripperOpen => Some(1.0),
                        _ => None,
                    };
                    if let Some(g) = want_g {
                        a.after = Some(After::Gripper(GripperPhase::new(g, obs)));
                        s.event = None;
                    } else if expected == TransitionEvent::MakingContact {
                        // Into the next node's constraint as the scene has it: carried by the
                        // transform this node's alignment has just found.
                        let dir = self
                            .graph
                            .expected_next(&node_id)
                            .and_then(|n| constraint_direction(n, &self.scene_from_demo))
                            .unwrap_or(-Vector3::z());
                        let anchor = fs.end_goal().unwrap_or(obs.base_from_ee);
                        a.after = Some(After::Funnel(Funnel::new(dir, anchor, obs)));
                        self.events.push(ExecEvent::FunnelStarted {
                            node: node_id.clone(),
                            direction: [dir.x, dir.y, dir.z],
                            time_secs: obs.time_secs,
                        });
                        s.event = None;
                    }
                }
                // A contact phase the demonstration ended by letting go or grasping (a part put
                // into its place, then let go): it ends when the contact gives way as the part
                // goes in, or at its end — then the gripper acts, as after a free-space node.
                // Blocked instead, it asks for a correction as any unexpected event does.
                if !matches!(a.primitive, Running::FreeSpace(_))
                    && matches!(
                        s.event,
                        Some(TransitionEvent::BreakingContact | TransitionEvent::Done)
                    )
                    && let Some(g) = match expected {
                        TransitionEvent::GripperClose => Some(0.0),
                        TransitionEvent::GripperOpen => Some(1.0),
                        _ => None,
                    }
                {
                    a.after = Some(After::Gripper(GripperPhase::new(g, obs)));
                    s.event = None;
                }
                s
            }
            Some(After::Gripper(mut phase)) => {
                let g = phase.target();
                self.gripper_cmd = Some(g);
                let mut s = Step::toward(obs, None, c.free_space.compliance, None);
                s.setpoint.gripper_g = Some(g);
                match phase.step(obs, c.free_space.gripper_settle_secs) {
                    GripperOutcome::Settling => {}
                    GripperOutcome::Closed => {
                        self.grasp_g = Some(obs.gripper_g);
                        s.event = Some(TransitionEvent::GripperClose);
                    }
                    GripperOutcome::Opened => {
                        self.grasp_g = None;
                        s.event = Some(TransitionEvent::GripperOpen);
                    }
                    GripperOutcome::Empty => {
                        self.request(index, Observed::GraspLost, obs);
                        return self.hold_step(obs);
                    }
                }
                a.after = Some(After::Gripper(phase));
                s
            }
            Some(After::Funnel(mut funnel)) => {
                let s = funnel.step(obs, &c);
                a.after = Some(After::Funnel(funnel));
                s
            }
        };
        if let (Some(held), None) = (a.hold.as_mut(), step.event) {
            held.apply(&mut step, obs, &c);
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
