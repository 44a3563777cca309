//! Contact-based augmentation (paper Sec. V-C-1), done by the robot: it replays the
//! demonstration and, at the midpoint of every in-contact phase, probes a direction `d̂`
//!
//! - translation candidate: `d̂ = û_t × n̂` (n̂: the contact normal felt there);
//! - rotation candidate: `d̂ = (I − û_r û_rᵀ)(p − p_r)` (radial), or, with the hand on the axis,
//!   the felt contact normal across the axis;
//!
//! both ways. Blocked both ways: the phase is the candidate (a translation or rotation EC);
//! free: a plane EC (the direction lies in the surface). Then, still at the midpoint, it
//! executes the next phase's motion compliantly: blocked means the current contact has to give
//! way first (breaking-contact), free means a new contact ends the phase (making-contact). A
//! next phase that advances along its axis by more than `turn_advance_m` before it has turned
//! much (a key pushed on into its keyhole, then turned) is tried as that advance.
//! Gripper transitions are the demonstration's. The result is the augmented policy graph,
//! with every probe kept as evidence in its node.
//!
//! A translation found breaking-contact and followed by another translation (the drawer: push
//! the handle down until the latch lets go, then pull) is then pressed through before the
//! replay goes on: the replay arrives at the phase's last sample, and the press along the
//! phase grows from the demonstrated one (`break_rate_n_s`, up to the wrench limit) while the
//! hand holds what the executor will hold along the next phase, until the hand moves along
//! it — the contact gave way. The replay of the next phase keeps the extra press for the
//! profile's breaking-contact distance. Why: a person pushes a latch only just far enough,
//! and the replay, slower, with the probes between, does not put the part back exactly where
//! the person had it (the handle springs up during the probes and turns in the fingers), so
//! replaying the demonstrated force and pose alone stops just short of the latch in most
//! natural demonstrations. The evidence says how hard it pressed.
//!
//! Sans-IO: [`Augmenter::step`] is stepped like a primitive; [`Augmenter::result`] builds the
//! graph once it is done. It never sees simulator ground truth — only the hand's pose and the
//! wrench.

use ec_params::{Gains, Profile};
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};

use crate::demonstration::Demonstration;
use crate::geometry::{across, turned, unit};
use crate::policy::sample_trajectory;
use crate::policy::{
    Evidence, GraphError, PolicyGraph, PrimitiveKind, PrimitiveParams, TrajectoryPoint,
    TransitionEvent,
};
use crate::primitives::{FreeSpaceConfig, FreeSpacePrimitive, IdentityAligner};
use crate::primitives::{Observation, Primitive, Setpoint, Step};

/// The share of a turn's angle within which its advance along the axis counts as the turn's
/// start (see `turn_advance_m`).
const TURN_START_SHARE: f64 = 0.3;

/// Parameters of augmentation.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct AugmentConfig {
    /// How far a probe asks the hand to move, m.
    pub probe_m: f64,
    /// How far trying the next phase's turn asks the hand to turn, rad.
    pub turn_rad: f64,
    /// A next phase that advances along its axis by more than this before it has turned a
    /// third of its angle is tried as the advance (a key pushed on into its keyhole before it
    /// turns; a portafilter pushed home into its group head, 5 mm after its lug rose into the
    /// lip's opening, where the phases' boundary falls), m.
    pub turn_advance_m: f64,
    /// How long each probe pushes, s.
    pub probe_secs: f64,
    /// A probe is blocked when the hand moved less than this fraction of what was asked…
    pub blocked_fraction: f64,
    /// …or when the environment pushes back against it with more than this fraction of the
    /// wrench limit (the compliant controller's spring is stretched to the limit: the hand
    /// did not get where it was sent).
    pub resisting_fraction: f64,
    /// Contact force across the motion below which the contact normal is taken as unknown, N.
    pub normal_min_n: f64,
    /// The longest wait for returning to the probe's start, s.
    pub return_secs: f64,
    /// Breaking through a contact the demonstration broke (a latch): the press along the
    /// phase's direction grows from the demonstrated one at this rate, N/s, up to the wrench
    /// limit, while the hand holds along the next motion what the executor will hold there
    /// ([`crate::executor::ExecutorConfig::hold_n`])…
    pub break_rate_n_s: f64,
    /// …and the extra press is kept while the next phase's replay moves this far (the
    /// profile's breaking-contact threshold, Table V), m.
    pub carry_m: f64,
    /// The longest the press stays at the wrench limit without the contact giving way, s.
    pub break_secs: f64,
    /// The replay of the demonstration (pushing with the demonstrated force, not aligned).
    pub replay: FreeSpaceConfig,
    /// The gains of the probes and of the replay.
    pub compliance: Gains,
}

impl AugmentConfig {
    /// Augmentation under a parameter profile: probes and replay with the profile's gains.
    pub fn for_profile(profile: &Profile) -> Self {
        let mut c = AugmentConfig {
            compliance: profile.gains,
            ..AugmentConfig::default()
        };
        c.replay.compliance = profile.gains;
        c.carry_m = profile.thresholds.bce_m;
        c
    }
}

impl Default for AugmentConfig {
    fn default() -> Self {
        AugmentConfig {
            probe_m: 0.02,
            turn_rad: 0.26,
            turn_advance_m: 0.004,
            probe_secs: 1.5,
            blocked_fraction: 0.4,
            resisting_fraction: 0.5,
            normal_min_n: 1.0,
            return_secs: 2.0,
            break_rate_n_s: 5.0,
            carry_m: 0.02,
            break_secs: 1.0,
            replay: FreeSpaceConfig {
                align: false,
                replay_force: true,
                ..FreeSpaceConfig::default()
            },
            compliance: Gains::TABLE_I,
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum Motion {
    Along(Vector3<f64>),
    Turn {
        axis: Vector3<f64>,
        point: Vector3<f64>,
        rad: f64,
    },
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum Purpose {
    Probe,
    Transition,
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum Action {
    /// Replay the demonstration up to this sample.
    ReplayTo(usize),
    /// Try `motion` for the node at `node`.
    Try {
        node: usize,
        motion: Motion,
        purpose: Purpose,
    },
    /// When trying the next motion found it blocked at translation `node` (breaking-contact)
    /// and the next node is a translation too: replay to the node's last sample, then press
    /// further along it while holding a force along the next one, until the contact gives way
    /// (a latch or a detent the demonstration pushed just far enough through).
    BreakThrough { node: usize },
}

enum Doing {
    Replay(Box<FreeSpacePrimitive>),
    Try {
        from: Isometry3<f64>,
        goal: Isometry3<f64>,
        since_secs: f64,
        returning: Option<f64>,
    },
    /// Pressing through the contact node `node` broke in the demonstration, along its
    /// direction `along`, holding a force along the next node's direction `next`: the
    /// setpoint it presses from, the time it began, the press the demonstration had there
    /// (N), and when the press reached the wrench limit.
    Break {
        node: usize,
        along: Vector3<f64>,
        next: Vector3<f64>,
        base: Isometry3<f64>,
        start: Vector3<f64>,
        since_secs: f64,
        demo_press_n: f64,
        at_limit_secs: Option<f64>,
    },
}

/// One node's findings.
#[derive(Debug, Clone, Default)]
struct Findings {
    probes: Vec<Evidence>,
    transition: Option<Evidence>,
    normal: Option<Vector3<f64>>,
}

/// The augmentation procedure's state.
pub struct Augmenter {
    config: AugmentConfig,
    graph: PolicyGraph,
    trajectory: Vec<TrajectoryPoint>,
    plan: Vec<Action>,
    next: usize,
    at_sample: usize,
    doing: Option<Doing>,
    findings: Vec<Findings>,
    gripper: Option<f64>,
    done: bool,
    demo_trajectory_of_node: Vec<Vec<TrajectoryPoint>>,
    /// Each node's samples of the demonstration, `[start, end)`.
    ranges: Vec<(usize, usize)>,
    problem: Option<String>,
    /// The replay's last setpoint (the demonstrated pose pushed against the demonstrated force).
    pressing: Option<Isometry3<f64>>,
    /// After a break-through: the node whose replay keeps the extra press, its direction and
    /// the press, N.
    carry: Option<(usize, Vector3<f64>, f64)>,
    /// Every probe and transition test so far, in order: what a browser shows as it goes.
    journal: Vec<(String, Evidence)>,
}

impl std::fmt::Debug for Augmenter {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Augmenter")
            .field("action", &self.plan.get(self.next))
            .field("done", &self.done)
            .finish()
    }
}

/// The mean contact force (base frame) of the demonstration's samples near `k`.
fn felt_force(demo: &Demonstration, time_secs: f64) -> Vector3<f64> {
    let mut sum = Vector3::zeros();
    let mut n = 0.0;
    for w in &demo.waypoints {
        if (w.time_secs - time_secs).abs() <= 0.1 {
            sum += Vector3::new(w.wrench_base[0], w.wrench_base[1], w.wrench_base[2]);
            n += 1.0;
        }
    }
    if n > 0.0 { sum / n } else { sum }
}

/// Progress along a trajectory: path length with rotation counted at 0.1 m/rad.
fn progress(t: &[TrajectoryPoint]) -> Vec<f64> {
    let mut out = Vec::with_capacity(t.len());
    let mut s = 0.0;
    for (k, p) in t.iter().enumerate() {
        if k > 0 {
            let (a, b) = (t[k - 1].pose(), p.pose());
            s += (b.translation.vector - a.translation.vector).norm()
                + 0.1 * a.rotation.angle_to(&b.rotation);
        }
        out.push(s);
    }
    out
}

impl Augmenter {
    /// An augmentation of the un-augmented `graph` of `demo` (nodes in demonstration order,
    /// each with its source segment).
    pub fn new(config: AugmentConfig, demo: &Demonstration, graph: PolicyGraph) -> Self {
        let trajectory = sample_trajectory(demo, 0, demo.len());
        let at_time = |t: f64| trajectory.partition_point(|p| p.time_secs < t - 1e-9);
        let ranges: Vec<(usize, usize)> = graph
            .nodes
            .iter()
            .map(|n| match n.source_segment {
                Some(s) => (
                    at_time(s.start_secs),
                    at_time(s.end_secs).max(at_time(s.start_secs) + 1),
                ),
                None => (0, 0),
            })
            .collect();
        let mut plan = Vec::new();
        let mut findings = vec![Findings::default(); graph.nodes.len()];
        let demo_trajectory_of_node = ranges
            .iter()
            .map(|&(a, b)| trajectory[a.min(trajectory.len())..b.min(trajectory.len())].to_vec())
            .collect();
        for (i, node) in graph.nodes.iter().enumerate() {
            let (a, b) = ranges[i];
            if node.kind == PrimitiveKind::FreeSpace || b <= a + 2 || b > trajectory.len() {
                continue;
            }
            let prog = progress(&trajectory[a..b]);
            let half = prog.last().copied().unwrap_or(0.0) / 2.0;
            let mid = a + prog.partition_point(|&s| s < half).min(b - a - 1);
            let m = trajectory[mid];
            let p = Vector3::from(m.position_m);
            let f = felt_force(demo, m.time_secs);
            let probe = match node.params {
                PrimitiveParams::Translation { direction, .. } => {
                    let u = unit(direction);
                    let f_across = f - u * f.dot(&u);
                    let n = (f_across.norm() > config.normal_min_n).then(|| f_across.normalize());
                    findings[i].normal =
                        n.or_else(|| (f.norm() > config.normal_min_n).then(|| f.normalize()));
                    match n {
                        Some(n) => u.cross(&n).normalize(),
                        None => across(&u),
                    }
                }
                PrimitiveParams::Rotation { axis, point_m, .. } => {
                    let u = unit(axis);
                    let r = p - Vector3::from(point_m);
                    let radial = r - u * r.dot(&u);
                    let f_across = f - u * f.dot(&u);
                    findings[i].normal = (f.norm() > config.normal_min_n).then(|| f.normalize());
                    if radial.norm() > 0.01 {
                        radial.normalize()
                    } else if f_across.norm() > config.normal_min_n {
                        f_across.normalize()
                    } else {
                        across(&u)
                    }
                }
                PrimitiveParams::Plane { normal, .. } => unit(normal),
                PrimitiveParams::FreeSpace { .. } => continue,
            };
            plan.push(Action::ReplayTo(mid));
            for d in [probe, -probe] {
                plan.push(Action::Try {
                    node: i,
                    motion: Motion::Along(d),
                    purpose: Purpose::Probe,
                });
            }
            let next_motion = graph.nodes.get(i + 1).map(|next| match next.params {
                PrimitiveParams::Translation { direction, .. } => Motion::Along(unit(direction)),
                PrimitiveParams::Plane { normal, .. } => Motion::Along(-unit(normal)),
                PrimitiveParams::Rotation {
                    axis,
                    point_m,
                    angle_rad,
                    ..
                } => {
                    // A turn that first advances along its axis (a key pushed on into its
                    // keyhole before it turns) is tried as that advance: it is what the
                    // current contact has to give way to. Only the start counts: a part that
                    // drops through a gap at the end of its turn advanced too, as the turn's
                    // own breaking-contact.
                    let u = unit(axis);
                    let (na, nb) = ranges[i + 1];
                    let last = trajectory.len() - 1;
                    let (na, nb) = (na.min(last), nb.saturating_sub(1).min(last));
                    let q0 = trajectory[na].pose().rotation;
                    let early = (na..=nb)
                        .find(|&k| {
                            trajectory[k].pose().rotation.angle_to(&q0)
                                > TURN_START_SHARE * angle_rad.abs()
                        })
                        .unwrap_or(nb);
                    let advance = (Vector3::from(trajectory[early].position_m)
                        - Vector3::from(trajectory[na].position_m))
                    .dot(&u);
                    if advance.abs() > config.turn_advance_m {
                        Motion::Along(u * advance.signum())
                    } else {
                        Motion::Turn {
                            axis: u,
                            point: Vector3::from(point_m),
                            rad: config.turn_rad * angle_rad.signum(),
                        }
                    }
                }
                PrimitiveParams::FreeSpace { .. } => {
                    let (na, nb) = ranges[i + 1];
                    let from = Vector3::from(trajectory[na.min(trajectory.len() - 1)].position_m);
                    let to_k = (na..nb.min(trajectory.len()))
                        .find(|&k| (Vector3::from(trajectory[k].position_m) - from).norm() > 0.02)
                        .unwrap_or(nb.saturating_sub(1).min(trajectory.len() - 1));
                    let d = Vector3::from(trajectory[to_k].position_m) - from;
                    Motion::Along(d.try_normalize(1e-6).unwrap_or_else(Vector3::z))
                }
            });
            let gripper_boundary = matches!(
                node.expected_event,
                TransitionEvent::GripperClose | TransitionEvent::GripperOpen
            );
            if let (Some(motion), false) = (next_motion, gripper_boundary) {
                plan.push(Action::Try {
                    node: i,
                    motion,
                    purpose: Purpose::Transition,
                });
                if node.kind == PrimitiveKind::Translation
                    && graph.nodes[i + 1].kind == PrimitiveKind::Translation
                {
                    plan.push(Action::BreakThrough { node: i });
                }
            }
        }
        plan.push(Action::ReplayTo(trajectory.len().saturating_sub(1)));
        Augmenter {
            config,
            graph,
            trajectory,
            plan,
            next: 0,
            at_sample: 0,
            doing: None,
            findings,
            gripper: None,
            done: false,
            demo_trajectory_of_node,
            ranges,
            problem: None,
            pressing: None,
            carry: None,
            journal: Vec::new(),
        }
    }

    /// The node whose demonstrated samples hold the replay's blocked point, `at_secs` into the
    /// replay that began at `self.at_sample`.
    fn blocked_node(&self, at_secs: f64) -> Option<usize> {
        let t0 = self.trajectory.get(self.at_sample)?.time_secs;
        let k = self
            .trajectory
            .partition_point(|p| p.time_secs - t0 <= at_secs)
            .saturating_sub(1);
        self.ranges.iter().position(|&(a, b)| a <= k && k < b)
    }

    /// ", in p3 (translation)" for a blocked point inside a node's samples.
    fn blocked_where(&self, at_secs: f64) -> String {
        self.blocked_node(at_secs)
            .map(|i| {
                let n = &self.graph.nodes[i];
                format!(", in {} ({:?})", n.id, n.kind).to_lowercase()
            })
            .unwrap_or_default()
    }

    /// A hint when the blocked node follows one whose next motion augmentation found blocked
    /// (a contact the demonstration broke — a latch, a detent — that the replay did not).
    fn blocked_after_break(&self, at_secs: f64) -> &'static str {
        match self.blocked_node(at_secs) {
            Some(i)
                if i > 0
                    && self.findings[i - 1]
                        .transition
                        .as_ref()
                        .is_some_and(|t| t.blocked) =>
            {
                " Or the contact the demonstration broke before it (a latch, a detent) did not \
                 break in the replay: demonstrate pushing further through it."
            }
            _ => "",
        }
    }

    /// Whether every exploratory action has run.
    pub fn is_done(&self) -> bool {
        self.done
    }

    /// Why augmentation stopped before its plan was done, if it did.
    pub fn problem(&self) -> Option<&str> {
        self.problem.as_deref()
    }

    /// Every probe and transition test so far, in order, with the node it was made in (the
    /// decisions are the provisional ones; [`Augmenter::result`] sets the final ones).
    pub fn journal(&self) -> &[(String, Evidence)] {
        &self.journal
    }

    /// How many of the planned actions have run, of how many.
    pub fn progress(&self) -> (usize, usize) {
        (self.next, self.plan.len())
    }

    fn hold(&self, obs: &Observation) -> Step {
        let mut s = Step::toward(obs, None, self.config.compliance, None);
        s.setpoint.gripper_g = self.gripper;
        s
    }

    /// The press through the contact translation `node` broke in the demonstration, from
    /// here (the replay has just arrived at the node's last sample).
    fn break_through(&self, node: usize, obs: &Observation) -> Option<Doing> {
        let (
            PrimitiveParams::Translation { direction, .. },
            Some(PrimitiveParams::Translation {
                direction: next, ..
            }),
        ) = (
            &self.graph.nodes[node].params,
            self.graph.nodes.get(node + 1).map(|n| &n.params),
        )
        else {
            return None;
        };
        let along = unit(*direction);
        let f = Vector3::from(self.trajectory[self.at_sample].force_n);
        Some(Doing::Break {
            node,
            along,
            next: unit(*next),
            base: self.pressing.unwrap_or(obs.base_from_ee),
            start: obs.base_from_ee.translation.vector,
            since_secs: obs.time_secs,
            demo_press_n: (-f.dot(&along)).max(0.0),
            at_limit_secs: None,
        })
    }

    /// A replay from the last replayed sample to sample `k`, pressing as the demonstration
    /// pressed, and harder where a break-through's extra press is carried.
    fn replay_to(&self, k: usize) -> Doing {
        let k = k.min(self.trajectory.len().saturating_sub(1));
        let from = self.at_sample.min(k);
        let mut slice = self.trajectory[from..=k].to_vec();
        if let Some((node, along, extra)) = self.carry
            && let Some(&(a, b)) = self.ranges.get(node)
        {
            let p0 = Vector3::from(self.trajectory[a.min(k)].position_m);
            for (j, p) in slice.iter_mut().enumerate() {
                let at = from + j;
                let pos = Vector3::from(p.position_m);
                if at >= a && at < b && (pos - p0).norm() < self.config.carry_m {
                    let f = Vector3::from(p.force_n) - along * extra;
                    p.force_n = [f.x, f.y, f.z];
                }
            }
        }
        Doing::Replay(Box::new(FreeSpacePrimitive::new(
            self.config.replay,
            slice,
            Box::new(IdentityAligner),
        )))
    }

    fn motion_goal(from: &Isometry3<f64>, motion: &Motion, scale: f64) -> Isometry3<f64> {
        match *motion {
            Motion::Along(d) => Translation3::from(d * scale) * from,
            Motion::Turn { axis, point, rad } => turned(from, &axis, &point, rad),
        }
    }

    fn record(
        &mut self,
        node: usize,
        motion: Motion,
        purpose: Purpose,
        from: &Isometry3<f64>,
        obs: &Observation,
    ) {
        let c = self.config;
        let at = &obs.base_from_ee;
        let f = Vector3::new(obs.wrench_base[0], obs.wrench_base[1], obs.wrench_base[2]);
        let (direction, commanded, moved) = match motion {
            Motion::Along(d) => (
                d,
                c.probe_m,
                (at.translation.vector - from.translation.vector).dot(&d),
            ),
            Motion::Turn { axis, rad, .. } => {
                let rel: UnitQuaternion<f64> = at.rotation * from.rotation.inverse();
                let sa = rel.scaled_axis();
                (axis, rad.abs(), sa.dot(&axis) * rad.signum())
            }
        };
        let resisting_n = match motion {
            Motion::Along(d) => -f.dot(&d),
            Motion::Turn { .. } => 0.0,
        };
        let blocked = moved < c.blocked_fraction * commanded
            || resisting_n > c.resisting_fraction * c.compliance.wrench_limit[0];
        let decision = match purpose {
            Purpose::Probe => if blocked { "blocked" } else { "free" }.to_string(),
            Purpose::Transition => if blocked {
                "the next motion is blocked here: the contact must break first (breaking-contact)"
            } else {
                "the next motion is free here: a new contact ends the phase (making-contact)"
            }
            .to_string(),
        };
        let ev = Evidence {
            action: match purpose {
                Purpose::Probe => "probe",
                Purpose::Transition => "transition",
            }
            .into(),
            direction: [direction.x, direction.y, direction.z],
            commanded,
            moved,
            resisting_n,
            blocked,
            decision,
        };
        let id = self
            .graph
            .nodes
            .get(node)
            .map_or_else(|| format!("#{node}"), |n| n.id.clone());
        self.journal.push((id, ev.clone()));
        match purpose {
            Purpose::Probe => self.findings[node].probes.push(ev),
            Purpose::Transition => self.findings[node].transition = Some(ev),
        }
    }

    /// One step at the supervisory rate.
    pub fn step(&mut self, obs: &Observation) -> Step {
        loop {
            if self.done {
                return self.hold(obs);
            }
            let Some(action) = self.plan.get(self.next).copied() else {
                self.done = true;
                continue;
            };
            if self.doing.is_none() {
                self.doing = Some(match action {
                    Action::ReplayTo(k) => self.replay_to(k),
                    Action::BreakThrough { node } => {
                        let (_, end) = self.ranges[node];
                        let broke = self.findings[node]
                            .transition
                            .as_ref()
                            .is_some_and(|t| t.blocked);
                        if !broke || end <= self.at_sample + 1 {
                            self.next += 1;
                            continue;
                        }
                        self.replay_to(end - 1)
                    }
                    Action::Try { motion, .. } => Doing::Try {
                        from: obs.base_from_ee,
                        goal: Self::motion_goal(&obs.base_from_ee, &motion, self.config.probe_m),
                        since_secs: obs.time_secs,
                        returning: None,
                    },
                });
            }
            let c = self.config;
            let step = match self.doing.as_mut() {
                Some(Doing::Replay(fs)) => {
                    let mut s = fs.step(obs);
                    self.pressing = Some(s.setpoint.base_from_goal);
                    if let Some(g) = s.setpoint.gripper_g {
                        self.gripper = Some(g);
                    }
                    s.setpoint.gripper_g = self.gripper;
                    if let Some(at) = fs.blocked_at_secs {
                        // The demonstration cannot be replayed from here: stop (in a hold)
                        // and say where, instead of probing from the wrong place.
                        let upto = match action {
                            Action::ReplayTo(k) => format!(" up to sample {k}"),
                            _ => String::new(),
                        };
                        self.problem = Some(format!(
                            "the replay of the demonstration{upto} was blocked {at:.1} s into it \
                             (from sample {}){}: the hand cannot follow it here — was it \
                             demonstrated on another variant or fixture pose?{}",
                            self.at_sample,
                            self.blocked_where(at),
                            self.blocked_after_break(at)
                        ));
                        self.done = true;
                        continue;
                    }
                    if s.event.is_some() {
                        match action {
                            Action::ReplayTo(k) => {
                                self.at_sample = k;
                                self.doing = None;
                                self.next += 1;
                            }
                            Action::BreakThrough { node } => {
                                self.at_sample = self.ranges[node].1 - 1;
                                self.doing = self.break_through(node, obs);
                                if self.doing.is_none() {
                                    self.next += 1;
                                }
                            }
                            Action::Try { .. } => {}
                        }
                        continue;
                    }
                    s
                }
                Some(Doing::Break {
                    node,
                    along,
                    next,
                    base,
                    start,
                    since_secs,
                    demo_press_n,
                    at_limit_secs,
                }) => {
                    let (node, along, next) = (*node, *along, *next);
                    let kp = c.compliance.stiffness[0].max(1.0);
                    let limit = c.compliance.wrench_limit[0];
                    let press = (*demo_press_n + c.break_rate_n_s * (obs.time_secs - *since_secs))
                        .min(limit);
                    let extra = (press - *demo_press_n).max(0.0);
                    let hand = obs.base_from_ee.translation.vector;
                    let (a, b) = self.ranges[node + 1];
                    let p0 = Vector3::from(self.trajectory[a].position_m);
                    let gave_way = (hand - *start).dot(&next) >= c.blocked_fraction * c.probe_m;
                    let moved = (hand - p0).dot(&next);
                    let demo_moved = (a..b.min(self.trajectory.len())).find(|&k| {
                        (Vector3::from(self.trajectory[k].position_m) - p0).dot(&next) >= moved
                    });
                    if let (Some(k), true) = (demo_moved, gave_way) {
                        // It gave way: the next phase's replay keeps the extra press for a
                        // while and goes on from where the hand is along it (the action that
                        // was blocked runs again from there).
                        self.carry = Some((node + 1, along, extra));
                        self.at_sample = k.max(self.at_sample);
                        if let Some(t) = self.findings[node].transition.as_mut() {
                            t.decision.push_str(&format!(
                                "; the replay broke through it pressing {press:.1} N along the phase \
                                 ({extra:.1} N more than demonstrated)"
                            ));
                        }
                        self.doing = None;
                        self.next += 1;
                        continue;
                    }
                    if press >= limit {
                        let since = *at_limit_secs.get_or_insert(obs.time_secs);
                        if obs.time_secs - since > c.break_secs {
                            self.problem = Some(format!(
                                "the contact the demonstration broke at the end of {} did not \
                                 give way in the replay, pressing at the wrench limit ({limit:.0} N): \
                                 demonstrate pushing further through it, or on this variant",
                                self.graph.nodes[node].id
                            ));
                            self.done = true;
                            continue;
                        }
                    }
                    let hold_n = crate::executor::ExecutorConfig::default().hold_n(limit);
                    let g = base.translation.vector + along * (extra / kp);
                    let g = g + next * (hand.dot(&next) + hold_n / kp - g.dot(&next));
                    Step {
                        setpoint: Setpoint {
                            base_from_goal: Isometry3::from_parts(
                                Translation3::from(g),
                                base.rotation,
                            ),
                            compliance: c.compliance,
                            gripper_g: self.gripper,
                        },
                        event: None,
                    }
                }
                Some(Doing::Try {
                    from,
                    goal,
                    since_secs,
                    returning,
                }) => {
                    let (from, goal, since) = (*from, *goal, *since_secs);
                    match *returning {
                        None if obs.time_secs - since >= c.probe_secs => {
                            if let Action::Try {
                                node,
                                motion,
                                purpose,
                            } = action
                            {
                                self.record(node, motion, purpose, &from, obs);
                            }
                            if let Some(Doing::Try { returning, .. }) = self.doing.as_mut() {
                                *returning = Some(obs.time_secs);
                            }
                            continue;
                        }
                        None => Step {
                            setpoint: Setpoint {
                                base_from_goal: goal,
                                compliance: c.compliance,
                                gripper_g: self.gripper,
                            },
                            event: None,
                        },
                        Some(t) => {
                            let back = (obs.base_from_ee.translation.vector
                                - from.translation.vector)
                                .norm()
                                < 0.002
                                && obs.base_from_ee.rotation.angle_to(&from.rotation) < 0.02;
                            if back || obs.time_secs - t > c.return_secs {
                                self.doing = None;
                                self.next += 1;
                                continue;
                            }
                            Step {
                                setpoint: Setpoint {
                                    base_from_goal: from,
                                    compliance: c.compliance,
                                    gripper_g: self.gripper,
                                },
                                event: None,
                            }
                        }
                    }
                }
                None => self.hold(obs),
            };
            return step;
        }
    }

    /// The augmented policy (a new version of the graph), once done.
    pub fn result(&self) -> Result<PolicyGraph, GraphError> {
        let findings = self.findings.clone();
        let trajectories = self.demo_trajectory_of_node.clone();
        self.graph.revise(|g| {
            for (i, node) in g.nodes.iter_mut().enumerate() {
                let f = &findings[i];
                let probed = !f.probes.is_empty();
                let blocked = f.probes.iter().all(|e| e.blocked);
                if probed && !blocked {
                    // Free across the motion: a plane.
                    let normal = f.normal.unwrap_or_else(Vector3::z);
                    let residual_m = match node.params {
                        PrimitiveParams::Translation { residual_m, .. }
                        | PrimitiveParams::Rotation { residual_m, .. } => residual_m,
                        _ => 0.0,
                    };
                    node.kind = PrimitiveKind::Plane;
                    node.params = PrimitiveParams::Plane {
                        normal: [normal.x, normal.y, normal.z],
                        residual_m,
                        trajectory: trajectories[i].clone(),
                        visual_reference: None,
                    };
                }
                if let Some(t) = &f.transition {
                    node.expected_event = if t.blocked {
                        TransitionEvent::BreakingContact
                    } else {
                        TransitionEvent::MakingContact
                    };
                }
                node.evidence = f
                    .probes
                    .iter()
                    .cloned()
                    .chain(f.transition.clone())
                    .collect();
                for e in &mut node.evidence {
                    if e.action == "probe" {
                        e.decision = format!(
                            "{} → {}",
                            e.decision,
                            if blocked {
                                format!("{:?}", node.kind).to_lowercase()
                            } else {
                                "plane".into()
                            }
                        );
                    }
                }
            }
            g.edges = PolicyGraph::chain_edges(&g.nodes);
        })
    }
}
