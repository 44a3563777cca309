//! The plane primitive (paper Sec. V-B): the plane is instantiated where contact is made (the
//! pose at the primitive's start), the demonstrated motion on it is replayed from there in the
//! plane's frame while pressing with `press_n` along the normal, then — when the node carries a
//! reference image of its last waypoint and an aligner was given — visual servoing on the
//! surface towards where that image was taken, then an Archimedean spiral search of radius
//! `spiral_radius_m` from where the servo left the hand.
//!
//! **Servoing** ([`PlaneServo`]): with the hand still at its goal (pressing), a wrist frame is
//! asked for (off the control tick) and given to the aligner, whose goal — the pose the
//! reference was taken from, in the scene — is projected onto the surface; the hand slides
//! there at the spiral's speed and looks again, until a step is shorter than `servo_stop_m` (the displacement
//! threshold) or after `servo_looks` looks. An aligner that finds no alignment (too few
//! features) or a step longer than `servo_max_m` ends the servo where the hand is, said in
//! [`PlaneServo::report`]: the spiral searches from there, it never slides blindly.
//!
//! **Giving way**: once the hand drops by more than [`GIVING_WAY_OF_BCE`] of `bce_m` below the
//! height it had just before (a peak that sinks by [`SLOPE`] of the distance slid on the
//! surface, so that a fitted normal a few degrees off, the surface rising or falling under a
//! slide, is not taken for a drop, while a hand that sinks where it stands — a part settling
//! slowly into a hole's mouth — is), the motion on the surface (replay, servo or spiral) stops
//! and it only presses, held where the drop began and moved only as the hand sinks deeper (the
//! hole leads it; the press follows a dropping hand at most at `giving_way_speed_m_s`, so the
//! part meets the hole's bottom gently), turning with [`GIVING_WAY_TURN_STIFFNESS`] of its
//! rotational stiffness (the hole straightens a part that tilted in the grasp): a part that
//! has begun to drop into a hole drops straight instead of being dragged on across its mouth.
//! It slides on if the hand comes back up within half of that, or once it has not sunk any
//! further for [`GIVING_WAY_SECS`].
//!
//! Ends on a tangential force over `mce_tangential_n` (making-contact; a force already over it
//! when the node begins — a correction's node, taken on that event — counts once it has been
//! under it), a displacement along the normal over `bce_m` (breaking-contact: the part dropped
//! into a hole), or no event when the spiral is done (no-contact).

use ec_params::{Gains, Thresholds};
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};

use crate::policy::{TrajectoryPoint, TransitionEvent};
use crate::primitives::aligner::LookGate;
use crate::primitives::{AlignStep, Aligner, Frame, Observation, Primitive, Step};

/// Parameters of the plane primitive (defaults: the paper's Table I).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PlaneConfig {
    /// Pressing force along the normal, N.
    pub press_n: f64,
    /// Tangential force that ends it with making-contact, N (`MCE^p`).
    pub mce_tangential_n: f64,
    /// Displacement along the normal that ends it with breaking-contact, m (`BCE`).
    pub bce_m: f64,
    /// Spiral search radius, m (`r`).
    pub spiral_radius_m: f64,
    /// Distance between the spiral's turns, m.
    pub spiral_pitch_m: f64,
    /// Speed along the spiral, m/s.
    pub spiral_speed_m_s: f64,
    /// Advance the demonstration's clock only while the hand is this close to the goal, m.
    pub lead_m: f64,
    /// The servo stops once a step is shorter than this, m (its displacement threshold).
    pub servo_stop_m: f64,
    /// The longest step the servo believes, m (beyond it the estimate is a mismatch).
    pub servo_max_m: f64,
    /// The most frames the servo looks at.
    pub servo_looks: usize,
    /// The fastest the pressing goal follows a part that drops while the surface gives way,
    /// m/s: pressed on at full force, a key falling into its keyhole meets the bottom at a few
    /// centimetres a second, twice the wrench limit.
    pub giving_way_speed_m_s: f64,
    /// Whether the motion on the surface stops where the surface gives way (see the module's
    /// doc); false: the replay, servo and spiral go on regardless, and only breaking-contact
    /// stops them (the trajectory replay alone of the paper's Table III remark).
    pub hold_on_giving_way: bool,
    pub compliance: Gains,
}

impl Default for PlaneConfig {
    fn default() -> Self {
        PlaneConfig {
            press_n: 3.0,
            mce_tangential_n: Thresholds::TABLE_I.plane_mce_n,
            bce_m: Thresholds::TABLE_I.bce_m,
            spiral_radius_m: Thresholds::TABLE_I.spiral_radius_m,
            spiral_pitch_m: 0.004,
            spiral_speed_m_s: 0.01,
            lead_m: 0.01,
            servo_stop_m: 0.001,
            servo_max_m: 0.04,
            servo_looks: 5,
            giving_way_speed_m_s: 0.01,
            hold_on_giving_way: true,
            compliance: Gains::TABLE_I,
        }
    }
}

#[derive(Debug, Clone, Copy)]
struct Instance {
    base_from_start: Isometry3<f64>,
    /// Height of the plane along the normal where contact was made, m.
    height_m: f64,
    clock: f64,
    last_secs: f64,
    /// Arc length covered on the spiral, m (None while replaying).
    spiral_s: Option<f64>,
    spiral_centre: Vector3<f64>,
    spiral_rotation: UnitQuaternion<f64>,
    /// The last goal sent (its orientation is held while the surface gives way).
    last_goal: Isometry3<f64>,
    /// While the surface gives way: where the hand is held, the lowest height it has reached
    /// and when it last got lower.
    giving_way: Option<(Isometry3<f64>, f64, f64)>,
    /// The hand's recent height along the normal: its peak, sinking by `SLOPE` of the distance
    /// slid, m; and where the hand was at the last step.
    recent_m: f64,
    last_p: Vector3<f64>,
    /// While the surface gives way: the pressing goal's height along the normal, m (it
    /// follows a dropping hand at most at `giving_way_speed_m_s`).
    press_h: Option<f64>,
    /// Whether a tangential force over `mce_tangential_n` ends it: not until the force has
    /// been under it once, since a node that begins with the force over it (a correction's,
    /// taken from a node that ended on that force) begins in the event it was taken on.
    armed: bool,
}

/// The fraction of `bce_m` the hand may drop below its recent height before the motion on the
/// surface stops (the surface is giving way: a hole); it slides on if the hand comes back
/// within half of it.
pub const GIVING_WAY_OF_BCE: f64 = 0.1;
/// The longest the hand is held without sinking further (by `SINKING_M`), s: then the motion on
/// the surface resumes (a dent, or a mouth the part is tilted too much to enter) from the
/// height the hand has then. A part sliding down a tight hole slowly is held on.
pub const GIVING_WAY_SECS: f64 = 1.0;
const SINKING_M: f64 = 0.0002;
/// The share of the rotational stiffness kept while the surface gives way.
pub const GIVING_WAY_TURN_STIFFNESS: f64 = 0.03;
/// How much the recent height follows the hand down per metre slid on the surface: a surface
/// 5° off the fitted plane rises or falls about this much (tan 5°).
pub const SLOPE: f64 = 0.09;

/// The visual servo on the surface after the replay (see the module's doc).
pub struct PlaneServo {
    aligner: Box<dyn Aligner>,
    /// The waypoint its reference image was taken at (the phase's last).
    reference: TrajectoryPoint,
    /// Where the hand is sent on the surface, once the servo has begun, and the command on
    /// its way there (and when it last moved on).
    goal: Option<Vector3<f64>>,
    commanded: Vector3<f64>,
    last_secs: f64,
    gate: LookGate,
    /// How many frames it looked at, and how far it slid the hand in all, m.
    pub looks: usize,
    pub moved_m: f64,
    /// Why it stopped, once it has.
    pub report: Option<String>,
}

impl std::fmt::Debug for PlaneServo {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("PlaneServo")
            .field("looks", &self.looks)
            .field("moved_m", &self.moved_m)
            .field("report", &self.report)
            .finish_non_exhaustive()
    }
}

/// The longest wait for the hand to reach a servo goal (friction on the surface may hold it a
/// little short), s; and how close counts as there, m.
const SERVO_ARRIVE_SECS: f64 = 2.0;
const SERVO_ARRIVE_M: f64 = 0.0015;

/// The plane primitive's state.
#[derive(Debug)]
pub struct PlanePrimitive {
    config: PlaneConfig,
    normal: Vector3<f64>,
    trajectory: Vec<TrajectoryPoint>,
    instance: Option<Instance>,
    servo: Option<PlaneServo>,
    ended: Option<TransitionEvent>,
}

impl PlanePrimitive {
    /// A plane primitive with the fitted normal (pointing from the surface towards the hand) and
    /// the demonstrated motion on the plane.
    pub fn new(
        config: PlaneConfig,
        normal: Vector3<f64>,
        trajectory: Vec<TrajectoryPoint>,
    ) -> Self {
        PlanePrimitive {
            config,
            normal: normal.normalize(),
            trajectory,
            instance: None,
            servo: None,
            ended: None,
        }
    }

    /// Servo with `aligner` on the reference taken at `reference` (the phase's last
    /// waypoint) once the replay is done.
    pub fn with_servo(mut self, aligner: Box<dyn Aligner>, reference: TrajectoryPoint) -> Self {
        self.servo = Some(PlaneServo {
            aligner,
            reference,
            goal: None,
            commanded: Vector3::zeros(),
            last_secs: 0.0,
            gate: LookGate::default(),
            looks: 0,
            moved_m: 0.0,
            report: None,
        });
        self
    }

    /// The servo, when it has one.
    pub fn servo(&self) -> Option<&PlaneServo> {
        self.servo.as_ref()
    }

    /// Whether the replay is over and the spiral search has begun.
    pub fn searching(&self) -> bool {
        self.instance.is_some_and(|i| i.spiral_s.is_some())
    }

    fn tangential(&self, v: &Vector3<f64>) -> Vector3<f64> {
        v - self.normal * v.dot(&self.normal)
    }

    /// The demonstrated pose at clock `c` moved to the plane instance (tangential motion and
    /// rotation relative to the demonstration's first sample).
    fn replayed(&self, inst: &Instance, c: f64) -> (Isometry3<f64>, bool) {
        let first = self.trajectory[0];
        let t0 = first.time_secs;
        let k = self
            .trajectory
            .partition_point(|p| p.time_secs - t0 <= c)
            .saturating_sub(1);
        let p0 = first.pose();
        let pk = self.trajectory[k].pose();
        let d = self.tangential(&(pk.translation.vector - p0.translation.vector));
        let rot = pk.rotation * p0.rotation.inverse() * inst.base_from_start.rotation;
        let pos = inst.base_from_start.translation.vector + d;
        (
            Isometry3::from_parts(Translation3::from(pos), rot),
            k + 1 >= self.trajectory.len(),
        )
    }
}

impl Primitive for PlanePrimitive {
    fn step(&mut self, obs: &Observation) -> Step {
        let c = self.config;
        let p = obs.base_from_ee.translation.vector;
        let n = self.normal;
        let f = Vector3::new(obs.wrench_base[0], obs.wrench_base[1], obs.wrench_base[2]);
        let tangential_n = self.tangential(&f).norm();
        let inst = *self.instance.get_or_insert(Instance {
            base_from_start: obs.base_from_ee,
            height_m: p.dot(&n),
            clock: 0.0,
            last_secs: obs.time_secs,
            spiral_s: None,
            spiral_centre: p,
            spiral_rotation: obs.base_from_ee.rotation,
            last_goal: obs.base_from_ee,
            giving_way: None,
            press_h: None,
            recent_m: p.dot(&n),
            last_p: p,
            armed: tangential_n <= c.mce_tangential_n,
        });
        if self.ended.is_none() {
            if inst.height_m - p.dot(&n) > c.bce_m {
                self.ended = Some(TransitionEvent::BreakingContact);
            } else if inst.armed && tangential_n > c.mce_tangential_n {
                self.ended = Some(TransitionEvent::MakingContact);
            }
        }
        if let Some(e) = self.ended {
            if let Some(s) = self.servo.as_mut()
                && s.goal.is_some()
                && s.report.is_none()
            {
                s.report = Some(format!(
                    "ended with {e:?} while servoing, after {} looks",
                    s.looks
                ));
            }
            return Step::toward(obs, None, c.compliance, self.ended);
        }
        let dt = (obs.time_secs - inst.last_secs).max(0.0);
        let mut next = inst;
        next.armed |= tangential_n <= c.mce_tangential_n;
        next.last_secs = obs.time_secs;
        next.last_p = p;
        let h = p.dot(&n);
        if inst.giving_way.is_none() {
            let slid = self.tangential(&(p - inst.last_p)).norm();
            next.recent_m = h.max(inst.recent_m - SLOPE * slid);
        }
        let sunk = next.recent_m - h;
        match inst.giving_way {
            None if c.hold_on_giving_way && sunk > GIVING_WAY_OF_BCE * c.bce_m => {
                let rotation = inst.last_goal.rotation;
                let hold = Isometry3::from_parts(Translation3::from(p), rotation);
                next.giving_way = Some((hold, h, obs.time_secs));
            }
            Some((_, _, since))
                if sunk < 0.5 * GIVING_WAY_OF_BCE * c.bce_m
                    || obs.time_secs - since > GIVING_WAY_SECS =>
            {
                next.giving_way = None;
                next.recent_m = h;
            }
            Some((hold, lowest, _)) if h < lowest - SINKING_M => {
                // Deeper: the hole has led the hand to where it is, so it is held there (a
                // spring back towards where the drop began would press the part against the
                // hole's side); not sinking, it stays put, so it does not wander off the mouth.
                let here = Isometry3::from_parts(Translation3::from(p), hold.rotation);
                next.giving_way = Some((here, h, obs.time_secs));
            }
            _ => {}
        }
        if let Some((hold, _, _)) = next.giving_way {
            let want = h - self.press_offset();
            let goal_h = inst
                .press_h
                .map_or(want, |prev| want.max(prev - c.giving_way_speed_m_s * dt));
            next.press_h = Some(goal_h);
            self.instance = Some(next);
            // Turning compliantly, so that the hole can straighten a part that tilted in the
            // grasp on the way (a remote-centre compliance's job).
            let g = hold.translation.vector;
            let g = g - n * (g.dot(&n) - goal_h);
            let at = Isometry3::from_parts(Translation3::from(g), hold.rotation);
            let mut step = Step::toward(obs, Some(at), c.compliance, self.ended);
            for k in 3..6 {
                step.setpoint.compliance.stiffness[k] *= GIVING_WAY_TURN_STIFFNESS;
            }
            return step;
        }
        next.press_h = None;
        let goal = match inst.spiral_s {
            None if !self.trajectory.is_empty() => {
                let (goal, _) = self.replayed(&inst, inst.clock);
                if self.tangential(&(goal.translation.vector - p)).norm() <= c.lead_m {
                    next.clock += dt;
                }
                let (goal, at_end) = self.replayed(&inst, next.clock);
                // Once the servo has begun it goes on wherever it takes the hand.
                let servoing = self.servo.as_ref().is_some_and(|s| s.goal.is_some());
                if servoing
                    || (at_end && self.tangential(&(goal.translation.vector - p)).norm() < 0.002)
                {
                    match self.servo_step(obs, goal.translation.vector) {
                        Some(g) => {
                            let at = Isometry3::from_parts(Translation3::from(g), goal.rotation);
                            next.last_goal = at;
                            self.instance = Some(next);
                            return self.pressing(obs, at);
                        }
                        None => {
                            next.spiral_s = Some(0.0);
                            next.spiral_centre = self
                                .servo
                                .as_ref()
                                .filter(|s| s.goal.is_some())
                                .map_or(goal.translation.vector, |s| s.commanded);
                            next.spiral_rotation = goal.rotation;
                        }
                    }
                }
                goal
            }
            _ => {
                // Archimedean spiral r = b θ, b = pitch / 2π, walked at constant speed.
                let s = inst.spiral_s.unwrap_or(0.0) + c.spiral_speed_m_s * dt;
                next.spiral_s = Some(s);
                let b = c.spiral_pitch_m / std::f64::consts::TAU;
                let theta = (2.0 * s / b).sqrt();
                let r = b * theta;
                if r > c.spiral_radius_m {
                    self.ended = Some(TransitionEvent::NoContact);
                }
                let e1 = self
                    .tangential(&Vector3::x())
                    .try_normalize(1e-6)
                    .unwrap_or_else(|| self.tangential(&Vector3::y()).normalize());
                let e2 = n.cross(&e1);
                let pos = inst.spiral_centre
                    + (e1 * theta.cos() + e2 * theta.sin()) * r.min(c.spiral_radius_m);
                Isometry3::from_parts(Translation3::from(pos), inst.spiral_rotation)
            }
        };
        next.last_goal = goal;
        self.instance = Some(next);
        self.pressing(obs, goal)
    }

    fn wants_frame(&self) -> bool {
        self.servo.as_ref().is_some_and(|s| s.gate.wants_frame)
    }

    fn give_frame(&mut self, frame: Frame) {
        if let Some(s) = self.servo.as_mut() {
            s.gate.give(frame);
        }
    }
}

impl PlanePrimitive {
    /// How far below the hand the pressing goal lies, m (`press_n` over the stiffness).
    fn press_offset(&self) -> f64 {
        self.config.press_n / self.config.compliance.stiffness[2].max(1.0)
    }

    /// The step towards `goal` on the surface, pressing: the goal's height is the hand's own,
    /// less the press depth (the goal follows the hand down, so a hole is followed into).
    fn pressing(&self, obs: &Observation, goal: Isometry3<f64>) -> Step {
        let c = self.config;
        let (n, p) = (self.normal, obs.base_from_ee.translation.vector);
        let press = self.press_offset();
        let g = goal.translation.vector;
        let g = g - n * (g.dot(&n) - p.dot(&n)) - n * press;
        let goal = Isometry3::from_parts(Translation3::from(g), goal.rotation);
        Step::toward(obs, Some(goal), c.compliance, self.ended)
    }

    /// One step of the servo, the replay ended at `end`: where to hold the hand on the
    /// surface while it goes on, or `None` once it is done (or there is none).
    fn servo_step(&mut self, obs: &Observation, end: Vector3<f64>) -> Option<Vector3<f64>> {
        let c = self.config;
        let n = self.normal;
        let tangential = |v: Vector3<f64>| v - n * v.dot(&n);
        let s = self.servo.as_mut()?;
        if s.report.is_some() {
            return None;
        }
        let goal = *s.goal.get_or_insert_with(|| {
            s.gate.sent(obs.time_secs);
            s.last_secs = obs.time_secs;
            s.commanded = end;
            end
        });
        // The command slides towards the goal at the spiral's speed, and only while the hand
        // keeps up: a jump would press the part sideways at the wrench limit into whatever
        // edge lies on the way.
        let dt = (obs.time_secs - s.last_secs).max(0.0);
        s.last_secs = obs.time_secs;
        let hand = obs.base_from_ee.translation.vector;
        let left = goal - s.commanded;
        if left.norm() > 1e-9 && tangential(s.commanded - hand).norm() <= c.lead_m {
            // Still on its way: the wait for arriving counts from where the command stops.
            s.commanded += left.cap_magnitude(c.spiral_speed_m_s * dt);
            s.gate.sent(obs.time_secs);
        }
        let at = s.commanded;
        if s.gate.wants_frame {
            return Some(at);
        }
        let Some(frame) = s.gate.take() else {
            // Look only with the hand at the goal (or as near as the surface lets it) and still.
            let there = tangential(goal - hand).norm() <= SERVO_ARRIVE_M;
            if s.gate.settled(there, obs.time_secs, SERVO_ARRIVE_SECS) {
                match s.aligner.step(obs, None, &s.reference) {
                    AlignStep::Frame => s.gate.wants_frame = true,
                    other => s.report = Some(format!("the aligner would not look ({other:?})")),
                }
            }
            return Some(at);
        };
        s.looks += 1;
        let from = frame.base_from_ee.translation.vector;
        let target = match s.aligner.step(obs, Some(&frame), &s.reference) {
            AlignStep::MoveTo(g) => g.translation.vector,
            // Converged in all six degrees of freedom: the hand is where the reference was.
            AlignStep::Aligned(_) => from,
            AlignStep::Failed(why) => {
                s.report = Some(format!("no alignment: {why}"));
                return None;
            }
            AlignStep::Frame => {
                s.gate.wants_frame = true;
                return Some(at);
            }
        };
        let step = tangential(target - from);
        if step.norm() > c.servo_max_m {
            s.report = Some(format!(
                "the estimate slides the hand {:.0} mm, beyond {:.0} mm: a mismatch",
                step.norm() * 1e3,
                c.servo_max_m * 1e3
            ));
            return None;
        }
        if step.norm() < c.servo_stop_m {
            s.report = Some(format!(
                "converged after {} looks ({:.1} mm from the reference)",
                s.looks,
                step.norm() * 1e3
            ));
            return None;
        }
        let next = from + step;
        if s.looks >= c.servo_looks {
            // Out of looks: the spiral searches from where the hand is, not from an estimate
            // it would jump to.
            s.report = Some(format!(
                "stopped after {} looks ({:.1} mm from the reference)",
                s.looks,
                step.norm() * 1e3
            ));
            return None;
        }
        s.moved_m += (next - goal).norm();
        s.goal = Some(next);
        s.gate.sent(obs.time_secs);
        Some(at)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn obs(t: f64, p: Vector3<f64>, f: [f64; 3]) -> Observation {
        Observation {
            time_secs: t,
            base_from_ee: Isometry3::from_parts(Translation3::from(p), UnitQuaternion::identity()),
            wrench_ee: [0.0; 6],
            wrench_base: [f[0], f[1], f[2], 0.0, 0.0, 0.0],
            gripper_g: 0.25,
        }
    }

    /// A board at z = 0.1 with a hole of radius `hole_r` at `hole`: the hand follows the goal
    /// at 3 cm/s on the surface and drops when over the hole. Returns the event and where.
    fn board(
        prim: &mut PlanePrimitive,
        start: Vector3<f64>,
        hole: Vector3<f64>,
        hole_r: f64,
    ) -> (Option<TransitionEvent>, Vector3<f64>) {
        let mut p = start;
        for k in 0..20_000 {
            let t = k as f64 * 0.01;
            if prim.wants_frame() {
                prim.give_frame(Frame {
                    size_px: (1, 1),
                    rgb: vec![0; 3],
                    depth_m: vec![0.0],
                    base_from_ee: obs(t, p, [0.0; 3]).base_from_ee,
                });
            }
            let step = prim.step(&obs(t, p, [0.0, 0.0, 3.0]));
            if step.event.is_some() {
                return (step.event, p);
            }
            let g = step.setpoint.base_from_goal.translation.vector;
            let d = Vector3::new(g.x - p.x, g.y - p.y, 0.0);
            p += d * (0.0003 / d.norm().max(0.0003));
            // Over the hole the hand moves towards the goal's height by up to 0.5 mm a step
            // (no higher than the surface); elsewhere the surface holds it.
            let over = ((p.x - hole.x).powi(2) + (p.y - hole.y).powi(2)).sqrt() < hole_r;
            p.z = if over {
                (p.z + (g.z - p.z).clamp(-0.0005, 0.0005)).min(0.1)
            } else {
                0.1
            };
        }
        (None, p)
    }

    fn slide(to: Vector3<f64>) -> Vec<TrajectoryPoint> {
        (0..=100)
            .map(|k| {
                let s = k as f64 / 100.0;
                TrajectoryPoint::new(
                    k as f64 * 0.05,
                    &Isometry3::from_parts(
                        Translation3::from(Vector3::new(0.5, 0.0, 0.1) + to * s),
                        UnitQuaternion::identity(),
                    ),
                    0.25,
                )
            })
            .collect()
    }

    #[test]
    fn the_replay_finds_the_hole_where_it_was_demonstrated() {
        let mut prim = PlanePrimitive::new(
            PlaneConfig::default(),
            Vector3::z(),
            slide(Vector3::new(0.05, 0.0, 0.0)),
        );
        let start = Vector3::new(0.45, 0.1, 0.1);
        let (e, p) = board(&mut prim, start, Vector3::new(0.5, 0.1, 0.0), 0.004);
        assert_eq!(e, Some(TransitionEvent::BreakingContact));
        assert!((p.x - 0.5).abs() < 0.005, "dropped at {p:?}");
    }

    #[test]
    fn the_spiral_finds_a_hole_two_centimetres_off_and_ends_without_one() {
        let demo = slide(Vector3::new(0.05, 0.0, 0.0));
        let mut prim = PlanePrimitive::new(PlaneConfig::default(), Vector3::z(), demo.clone());
        let start = Vector3::new(0.45, 0.0, 0.1);
        let (e, p) = board(&mut prim, start, Vector3::new(0.5, 0.02, 0.0), 0.004);
        assert!(prim.searching());
        assert_eq!(e, Some(TransitionEvent::BreakingContact), "at {p:?}");
        let mut prim = PlanePrimitive::new(PlaneConfig::default(), Vector3::z(), demo);
        let (e, _) = board(&mut prim, start, Vector3::new(0.6, 0.1, 0.0), 0.004);
        assert_eq!(e, Some(TransitionEvent::NoContact));
    }

    #[test]
    fn a_tangential_force_ends_it_with_making_contact() {
        let mut prim = PlanePrimitive::new(
            PlaneConfig::default(),
            Vector3::z(),
            slide(Vector3::new(0.05, 0.0, 0.0)),
        );
        let p = Vector3::new(0.5, 0.0, 0.1);
        assert_eq!(prim.step(&obs(0.0, p, [0.0, 0.0, 3.0])).event, None);
        let e = prim.step(&obs(0.01, p, [-6.0, 0.0, 3.0])).event;
        assert_eq!(e, Some(TransitionEvent::MakingContact));
    }

    #[test]
    fn a_node_that_begins_in_a_tangential_force_ends_on_it_only_once_it_has_let_go() {
        // A correction's node taken on making-contact begins where its parent ended: the part
        // caught, the force still over the threshold. That is not a new event; the same force
        // after it has let go is.
        let mut prim = PlanePrimitive::new(
            PlaneConfig::default(),
            Vector3::z(),
            slide(Vector3::new(0.05, 0.0, 0.0)),
        );
        let p = Vector3::new(0.5, 0.0, 0.1);
        let caught = [-6.0, 0.0, 3.0];
        for k in 0..50 {
            let e = prim.step(&obs(k as f64 * 0.01, p, caught)).event;
            assert_eq!(e, None, "ended at step {k} on the force it began in");
        }
        assert_eq!(prim.step(&obs(0.5, p, [-1.0, 0.0, 3.0])).event, None);
        let e = prim.step(&obs(0.51, p, caught)).event;
        assert_eq!(e, Some(TransitionEvent::MakingContact));
    }

    #[test]
    fn a_part_dropping_into_a_hole_is_followed_no_faster_than_the_giving_way_speed() {
        // On the surface, then the hand drops 1 mm every 10 ms (10 cm/s, a key falling into its
        // keyhole under the press): the pressing goal follows at the giving-way speed, so the
        // press eases off instead of driving the part into the bottom.
        let c = PlaneConfig::default();
        let mut prim = PlanePrimitive::new(c, Vector3::z(), slide(Vector3::new(0.05, 0.0, 0.0)));
        let heights: Vec<f64> = (0..26)
            .map(|k| {
                if k < 20 {
                    0.0
                } else {
                    -0.001 * (k - 19) as f64
                }
            })
            .collect();
        let goals = goals_with_heights(&mut prim, &heights);
        let step = c.giving_way_speed_m_s * 0.01;
        let dropping = &goals[21..];
        for w in dropping.windows(2) {
            assert!(
                w[0].z - w[1].z <= step + 1e-9,
                "the goal went down {:.2} mm in a step",
                (w[0].z - w[1].z) * 1e3
            );
        }
        let (hand, goal) = (0.1 + heights[25], goals[25].z);
        assert!(
            goal > hand,
            "the goal ({goal}) lags above the dropping hand ({hand}): the press eases off"
        );
    }

    /// The goal's position after feeding the plane primitive the hand at `heights[k]` above its
    /// start (the hand where the goal was, across the normal) at 10 ms steps.
    fn goals_with_heights(prim: &mut PlanePrimitive, heights: &[f64]) -> Vec<Vector3<f64>> {
        let mut p = Vector3::new(0.5, 0.0, 0.1);
        let mut goals = Vec::new();
        for (k, h) in heights.iter().enumerate() {
            p.z = 0.1 + h;
            let step = prim.step(&obs(k as f64 * 0.01, p, [0.0, 0.0, 3.0]));
            assert_eq!(step.event, None, "ended at step {k}");
            let g = step.setpoint.base_from_goal.translation.vector;
            goals.push(g);
            p.x = g.x;
            p.y = g.y;
        }
        goals
    }

    #[test]
    fn the_slide_stops_where_the_surface_gives_way_and_goes_on_when_it_does_not_go_on() {
        let demo = slide(Vector3::new(0.05, 0.0, 0.0));
        let drop = GIVING_WAY_OF_BCE * PlaneConfig::default().bce_m + 0.0003;
        // 1 s on the surface, then a 1 mm-deep dent (a mouth the part does not go into).
        let mut heights = vec![0.0; 100];
        heights.extend(std::iter::repeat_n(-drop, 300));
        let mut prim = PlanePrimitive::new(PlaneConfig::default(), Vector3::z(), demo.clone());
        let goals = goals_with_heights(&mut prim, &heights);
        let x = |k: usize| goals[k].x;
        assert!(
            x(99) - x(0) > 0.005,
            "the replay slid {:.1} mm",
            (x(99) - x(0)) * 1e3
        );
        // Held where the surface gave way, for GIVING_WAY_SECS…
        let held = (GIVING_WAY_SECS * 100.0) as usize - 10;
        assert!(
            (x(100 + held) - x(101)).abs() < 1e-6,
            "slid {:.2} mm while held",
            (x(100 + held) - x(101)) * 1e3
        );
        // …pressing…
        assert!(goals[150].z < 0.1 - drop - 0.002);
        // …and sliding on once nothing more gives way.
        assert!(x(399) - x(101) > 0.005, "never slid on");
        // The trajectory replay alone (no hold) slides on over the dent at once.
        let replay_alone = PlaneConfig {
            hold_on_giving_way: false,
            ..PlaneConfig::default()
        };
        let mut prim = PlanePrimitive::new(replay_alone, Vector3::z(), demo.clone());
        let goals = goals_with_heights(&mut prim, &heights);
        assert!(
            goals[100 + held].x - goals[101].x > 0.002,
            "the replay alone stopped where the surface gave way"
        );
        // A slope (the surface 3° off the fitted plane) is no drop: the slide never stops.
        let slope: Vec<f64> = (0..400).map(|k| -(k as f64) * 0.01 * 0.01 * 0.05).collect();
        let mut prim = PlanePrimitive::new(PlaneConfig::default(), Vector3::z(), demo);
        let goals = goals_with_heights(&mut prim, &slope);
        for k in (10..390).step_by(10) {
            assert!(goals[k + 10].x > goals[k].x, "stopped at step {k}");
        }
        // A part settling slowly into a mouth while the hand stands still (0.4 mm/s, as slow
        // as a slide over such a slope would sink) gives way too: held, turning compliantly.
        let mut prim = PlanePrimitive::new(
            PlaneConfig::default(),
            Vector3::z(),
            slide(Vector3::zeros()),
        );
        let full = PlaneConfig::default().compliance.stiffness[3];
        let mut p = Vector3::new(0.5, 0.0, 0.1);
        let mut held_at = None;
        for k in 0..400usize {
            p.z = 0.1 - k.saturating_sub(100) as f64 * 0.01 * 0.0004;
            let step = prim.step(&obs(k as f64 * 0.01, p, [0.0, 0.0, 3.0]));
            if step.setpoint.compliance.stiffness[3] < 0.5 * full {
                held_at.get_or_insert(0.1 - p.z);
            }
        }
        let sunk = held_at.expect("a slow sink where the hand stands is never held");
        assert!(
            sunk >= drop - 0.0003 && sunk < drop,
            "held after sinking {:.2} mm",
            sunk * 1e3
        );
    }

    /// An aligner that, given a frame, sends the hand to `target` (or fails, with `None`).
    struct Towards(Option<Vector3<f64>>);

    impl Aligner for Towards {
        fn step(
            &mut self,
            _: &Observation,
            frame: Option<&Frame>,
            _: &TrajectoryPoint,
        ) -> AlignStep {
            match (frame, self.0) {
                (None, _) => AlignStep::Frame,
                (Some(f), Some(t)) => AlignStep::MoveTo(Isometry3::from_parts(
                    Translation3::from(t),
                    f.base_from_ee.rotation,
                )),
                (Some(_), None) => AlignStep::Failed("too few features".into()),
            }
        }
    }

    #[test]
    fn the_servo_slides_to_the_reference_and_the_spiral_searches_from_there() {
        let demo = slide(Vector3::new(0.05, 0.0, 0.0));
        let start = Vector3::new(0.45, 0.0, 0.1);
        let hole = Vector3::new(0.5, 0.015, 0.0);
        let servoed = |target: Option<Vector3<f64>>, hole: Vector3<f64>| {
            let reference = *demo.last().expect("samples");
            let mut prim = PlanePrimitive::new(PlaneConfig::default(), Vector3::z(), demo.clone())
                .with_servo(Box::new(Towards(target)), reference);
            let (e, p) = board(&mut prim, start, hole, 0.004);
            let s = prim.servo().expect("a servo");
            (
                e,
                p,
                s.looks,
                s.moved_m,
                s.report.clone().unwrap_or_default(),
                prim.searching(),
            )
        };
        // The reference was taken over the hole, 15 mm from where the replay ends: one look
        // slides the part there and it drops in, before any spiral.
        let (e, p, looks, moved, report, spiralled) =
            servoed(Some(hole + Vector3::z() * 0.1), hole);
        assert_eq!(
            e,
            Some(TransitionEvent::BreakingContact),
            "at {p:?}: {report}"
        );
        assert!(
            !spiralled && looks == 1,
            "{looks} looks, spiral {spiralled}: {report}"
        );
        assert!((moved - 0.015).abs() < 0.002, "slid {:.1} mm", moved * 1e3);
        // The hand already where the reference was: the servo stops at its threshold and the
        // spiral finds a hole 15 mm off.
        let end = Vector3::new(0.5, 0.0, 0.1);
        let (e, _, looks, moved, report, spiralled) =
            servoed(Some(end + Vector3::new(0.0005, 0.0, 0.0)), hole);
        assert!(
            report.starts_with("converged") && looks == 1 && moved == 0.0,
            "{report}"
        );
        assert!(
            spiralled && e == Some(TransitionEvent::BreakingContact),
            "{e:?}"
        );
        // No alignment: reported, nothing slid, and the spiral searches from the replay's end.
        let (e, _, looks, moved, report, spiralled) = servoed(None, hole);
        assert!(
            report.starts_with("no alignment") && looks == 1 && moved == 0.0,
            "{report}"
        );
        assert!(
            spiralled && e == Some(TransitionEvent::BreakingContact),
            "{e:?}"
        );
    }
}
