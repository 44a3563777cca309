//! The free-space primitive (paper Sec. V-B): trajectory transfer. It replays the demonstrated
//! trajectory up to its reference waypoint ([`reference_waypoint`]: its highest, or its
//! lowest for a part brought up from below), asks an [`Aligner`]
//! for the transform that puts the demonstration's frame onto the scene as seen there,
//! replays the rest of the trajectory transformed by it, and commands the gripper as the
//! demonstration's gripper states change. It ends with `Done` once the last waypoint is
//! reached and the gripper has settled; what that means for the policy (contact to make, a
//! grasp to check) is the executor's business.
//!
//! The replay is gated: the demonstration's clock only advances while the hand is within
//! `lead_m`/`lead_rad` of the current goal, so the compliant controller's twist limit does not
//! make the goal run ahead and cut corners. A plain replay at the demonstration's timing (the
//! `replay` baseline) turns the gate and the alignment off.

use ec_params::Gains;
use nalgebra::Isometry3;
use serde::{Deserialize, Serialize};

use super::aligner::{Aligner, Aligning, Frame, IdentityAligner};
use crate::policy::{TrajectoryPoint, TransitionEvent};
use crate::primitives::{Observation, Primitive, Setpoint, Step};

/// Parameters of the free-space primitive.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct FreeSpaceConfig {
    /// Advance the demonstration's clock only while the hand is this close to the goal, m.
    pub lead_m: f64,
    /// The same for orientation, rad.
    pub lead_rad: f64,
    /// false: replay at the demonstration's own timing, whatever the hand does.
    pub gated: bool,
    /// false: never ask the aligner (replay in the demonstration's frame).
    pub align: bool,
    /// Arrived when this close to the last waypoint, m and rad.
    pub arrive_m: f64,
    pub arrive_rad: f64,
    /// The longest wait for arriving at the last waypoint, s.
    pub arrive_secs: f64,
    /// The gripper has settled when g changes by less than 0.005 over this long, s.
    pub gripper_settle_secs: f64,
    /// Change of the demonstrated g that counts as a gripper action.
    pub gripper_action_g: f64,
    /// Push as the demonstration pushed: offset each goal against the demonstrated contact
    /// force by force / stiffness (augmentation's replay of in-contact phases; the controller's
    /// wrench limit still bounds it).
    pub replay_force: bool,
    /// A gated replay whose demonstration clock has not advanced for this long is blocked:
    /// it ends with making-contact (something stops the hand where the demonstration moved
    /// freely), s. The arrival at the end has its own limit (`arrive_secs`).
    pub stall_secs: f64,
    pub compliance: Gains,
}

impl Default for FreeSpaceConfig {
    fn default() -> Self {
        FreeSpaceConfig {
            lead_m: 0.01,
            lead_rad: 0.1,
            gated: true,
            align: true,
            arrive_m: 0.003,
            arrive_rad: 0.03,
            arrive_secs: 3.0,
            gripper_settle_secs: 0.3,
            gripper_action_g: 0.08,
            replay_force: false,
            stall_secs: 10.0,
            compliance: Gains::TABLE_I,
        }
    }
}

/// The gripper actions in a demonstrated trajectory: `(index, target g)` where the measured
/// opening starts to fall (close: 0) or rise (open: 1) by more than `action_g`.
pub fn gripper_actions(trajectory: &[TrajectoryPoint], action_g: f64) -> Vec<(usize, f64)> {
    let mut out = Vec::new();
    let Some(first) = trajectory.first() else {
        return out;
    };
    let (mut lo, mut hi) = (first.gripper_g, first.gripper_g);
    let (mut lo_at, mut hi_at) = (0usize, 0usize);
    let mut state: Option<f64> = None;
    for (k, p) in trajectory.iter().enumerate() {
        let g = p.gripper_g;
        // The last index at (within noise of) the extreme: where the change starts.
        if g >= hi - 0.005 {
            hi = hi.max(g);
            hi_at = k;
        }
        if g <= lo + 0.005 {
            lo = lo.min(g);
            lo_at = k;
        }
        if g < hi - action_g && state != Some(0.0) {
            out.push((hi_at.max(run_start(trajectory, k, -1.0)), 0.0));
            state = Some(0.0);
            (lo, hi, lo_at) = (g, g, k);
        } else if g > lo + action_g && state != Some(1.0) {
            out.push((lo_at.max(run_start(trajectory, k, 1.0)), 1.0));
            state = Some(1.0);
            (lo, hi, hi_at) = (g, g, k);
        }
    }
    out
}

/// Where the monotone run of the opening that reaches index `k` rising (`sign` 1) or falling
/// (−1) began: a grasp that closes past the part and settles back a little leaves its
/// extreme behind, and the opening's later rise starts where it rises, not at that extreme.
fn run_start(trajectory: &[TrajectoryPoint], k: usize, sign: f64) -> usize {
    let mut j = k;
    while j > 0 && sign * (trajectory[j].gripper_g - trajectory[j - 1].gripper_g) > 1e-4 {
        j -= 1;
    }
    j
}

/// The trajectory up to its last waypoint still `standoff_m` short, along `dir`, of where it
/// ends — never shorter than up to its [`reference_waypoint`], where the alignment looks from. A
/// free-space node that ends in a contact stops short of it, and the funnel makes the contact
/// at the approach speed instead of the replay at the demonstration's.
pub fn short_of_contact(
    trajectory: &[TrajectoryPoint],
    dir: &nalgebra::Vector3<f64>,
    standoff_m: f64,
) -> Vec<TrajectoryPoint> {
    let Some(last) = trajectory.last() else {
        return Vec::new();
    };
    let end = nalgebra::Vector3::from(last.position_m);
    let short = trajectory
        .iter()
        .rposition(|p| (end - nalgebra::Vector3::from(p.position_m)).dot(dir) >= standoff_m)
        .unwrap_or(0)
        .max(reference_waypoint(trajectory));
    trajectory[..=short].to_vec()
}

/// The index of the highest waypoint (peak z relative to the first).
fn highest_waypoint(trajectory: &[TrajectoryPoint]) -> usize {
    let mut best = (0usize, f64::NEG_INFINITY);
    for (k, p) in trajectory.iter().enumerate() {
        if p.position_m[2] > best.1 + 1e-9 {
            best = (k, p.position_m[2]);
        }
    }
    best.0
}

/// How far back from its end a trajectory's final approach is measured, m.
const APPROACH_M: f64 = 0.02;
/// A final approach whose direction's upward component is above this comes from below.
const FROM_BELOW: f64 = 0.7;

/// The index of the waypoint a free-space node's wrist camera looks from: the one farthest
/// back from where the node's final approach goes — the highest for a part brought down onto
/// its fixture (the camera sees the most of the scene from there, before the part is near
/// anything), the lowest for one brought up into it from below (a portafilter pushed up into
/// its group head: the highest waypoint is its contact with the head, the worst place to look
/// from and then move sideways to where the camera says).
pub fn reference_waypoint(trajectory: &[TrajectoryPoint]) -> usize {
    let Some(last) = trajectory.last() else {
        return 0;
    };
    let end = nalgebra::Vector3::from(last.position_m);
    let approach = trajectory
        .iter()
        .rposition(|p| (end - nalgebra::Vector3::from(p.position_m)).norm() >= APPROACH_M)
        .and_then(|k| {
            (end - nalgebra::Vector3::from(trajectory[k].position_m)).try_normalize(1e-9)
        });
    match approach {
        Some(a) if a.z > FROM_BELOW => {
            let mut best = (0usize, f64::INFINITY);
            for (k, p) in trajectory.iter().enumerate() {
                if p.position_m[2] < best.1 - 1e-9 {
                    best = (k, p.position_m[2]);
                }
            }
            best.0
        }
        _ => highest_waypoint(trajectory),
    }
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum Phase {
    ToReference,
    /// At the reference waypoint, stepping the aligner.
    Aligning,
    Transferred,
    Arriving {
        since_secs: f64,
    },
    Settling {
        g: f64,
        since_secs: f64,
    },
}

/// The free-space primitive's state.
pub struct FreeSpacePrimitive {
    config: FreeSpaceConfig,
    trajectory: Vec<TrajectoryPoint>,
    actions: Vec<(usize, f64)>,
    next_action: usize,
    aligner: Option<Box<dyn Aligner>>,
    reference: usize,
    /// Demonstration time reached, s (from the first sample).
    clock: f64,
    last_secs: Option<f64>,
    transform: Isometry3<f64>,
    phase: Phase,
    gripper: Option<f64>,
    ended: Option<TransitionEvent>,
    /// Why the primitive could not run (alignment failed), if so.
    pub problem: Option<String>,
    /// The demonstration time (s from its start) where the replay was blocked, if it was.
    pub blocked_at_secs: Option<f64>,
    /// When the demonstration clock last advanced, robot time.
    progressed_secs: Option<f64>,
    /// The aligner's run at the reference waypoint (the aligner is moved into it there).
    aligning: Option<Aligning>,
}

impl std::fmt::Debug for FreeSpacePrimitive {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("FreeSpacePrimitive")
            .field("samples", &self.trajectory.len())
            .field("clock", &self.clock)
            .field("phase", &self.phase)
            .finish()
    }
}

impl FreeSpacePrimitive {
    pub fn new(
        config: FreeSpaceConfig,
        trajectory: Vec<TrajectoryPoint>,
        aligner: Box<dyn Aligner>,
    ) -> Self {
        let aligner = Some(aligner);
        let actions = gripper_actions(&trajectory, config.gripper_action_g);
        let reference = if config.align {
            reference_waypoint(&trajectory)
        } else {
            usize::MAX
        };
        FreeSpacePrimitive {
            config,
            trajectory,
            actions,
            next_action: 0,
            aligner,
            reference,
            clock: 0.0,
            last_secs: None,
            transform: Isometry3::identity(),
            phase: Phase::ToReference,
            gripper: None,
            ended: None,
            problem: None,
            blocked_at_secs: None,
            progressed_secs: None,
            aligning: None,
        }
    }

    /// The gripper target the demonstration's last action asked for, if any.
    pub fn gripper_target(&self) -> Option<f64> {
        self.gripper
    }

    /// The transform the aligner found (identity before it ran).
    pub fn transform(&self) -> Isometry3<f64> {
        self.transform
    }

    /// Its last waypoint, aligned: where it sends the hand at its end.
    pub fn end_goal(&self) -> Option<Isometry3<f64>> {
        (!self.trajectory.is_empty()).then(|| self.goal(self.trajectory.len() - 1))
    }

    fn index_at(&self, clock: f64) -> usize {
        let t0 = self.trajectory.first().map_or(0.0, |p| p.time_secs);
        self.trajectory
            .partition_point(|p| p.time_secs - t0 <= clock)
            .saturating_sub(1)
    }

    fn goal(&self, k: usize) -> Isometry3<f64> {
        self.transform * self.trajectory[k].pose()
    }

    /// The goal sent to the controller: the demonstrated pose, pushed against the demonstrated
    /// contact force when `replay_force`.
    fn pushed(&self, k: usize) -> Isometry3<f64> {
        let g = self.goal(k);
        if !self.config.replay_force {
            return g;
        }
        let f = nalgebra::Vector3::from(self.trajectory[k].force_n);
        let kp = self.config.compliance.stiffness[0].max(1.0);
        let push = self.transform.rotation * (-f / kp);
        nalgebra::Translation3::from(push) * g
    }
}

impl FreeSpacePrimitive {
    /// One step of the alignment at the reference waypoint.
    fn align(&mut self, obs: &Observation) -> Step {
        let c = self.config;
        let Some(a) = self.aligning.as_mut() else {
            unreachable!("aligning");
        };
        let step = a.step(obs);
        match a.result.clone() {
            None => step,
            Some(Ok(t)) => {
                self.transform = t;
                self.phase = Phase::Transferred;
                self.progressed_secs = Some(obs.time_secs);
                self.aligning = None;
                Step::toward(obs, Some(self.goal(self.reference)), c.compliance, None)
            }
            Some(Err(why)) => {
                // Ends without moving on: the executor reports the failed alignment.
                self.problem = Some(format!("no visual alignment: {why}"));
                self.ended = Some(TransitionEvent::Done);
                self.aligning = None;
                Step::toward(obs, None, c.compliance, self.ended)
            }
        }
    }
}

fn close_to(a: &Isometry3<f64>, b: &Isometry3<f64>, m: f64, rad: f64) -> bool {
    (a.translation.vector - b.translation.vector).norm() <= m
        && a.rotation.angle_to(&b.rotation) <= rad
}

impl Primitive for FreeSpacePrimitive {
    fn wants_frame(&self) -> bool {
        self.aligning.as_ref().is_some_and(|a| a.wants_frame())
    }

    fn give_frame(&mut self, frame: Frame) {
        if let Some(a) = self.aligning.as_mut() {
            a.give_frame(frame);
        }
    }

    fn step(&mut self, obs: &Observation) -> Step {
        let c = self.config;
        if self.trajectory.is_empty() {
            self.ended.get_or_insert(TransitionEvent::Done);
        }
        if self.ended.is_some() {
            return Step::toward(obs, None, c.compliance, self.ended);
        }
        let dt = self.last_secs.map_or(0.0, |t| (obs.time_secs - t).max(0.0));
        self.last_secs = Some(obs.time_secs);
        if self.phase == Phase::Aligning {
            return self.align(obs);
        }
        let last = self.trajectory.len() - 1;
        let k = self.index_at(self.clock);
        let goal = self.goal(k);
        let advance =
            !c.gated || close_to(&goal, &obs.base_from_ee, c.lead_m, c.lead_rad) || k == last;
        if advance && !matches!(self.phase, Phase::Arriving { .. } | Phase::Settling { .. }) {
            let mut next_clock = self.clock + dt;
            if self.phase == Phase::ToReference && self.index_at(next_clock) >= self.reference {
                // Hold at the reference waypoint until the hand is there, then align once.
                let t0 = self.trajectory[0].time_secs;
                next_clock = self.trajectory[self.reference].time_secs - t0;
                if close_to(
                    &self.goal(self.reference),
                    &obs.base_from_ee,
                    c.arrive_m * 2.0,
                    c.arrive_rad * 2.0,
                ) {
                    let aligner = self
                        .aligner
                        .take()
                        .unwrap_or_else(|| Box::new(IdentityAligner));
                    self.aligning = Some(Aligning::new(
                        aligner,
                        self.trajectory[self.reference],
                        self.goal(self.reference),
                        c.compliance,
                        self.gripper,
                        (c.arrive_m, c.arrive_rad, c.arrive_secs),
                        obs.time_secs,
                    ));
                    self.phase = Phase::Aligning;
                    return self.align(obs);
                }
            }
            if next_clock > self.clock {
                self.progressed_secs = Some(obs.time_secs);
            }
            self.clock = next_clock;
        }
        let since = *self.progressed_secs.get_or_insert(obs.time_secs);
        if c.gated
            && c.stall_secs > 0.0
            && matches!(self.phase, Phase::ToReference | Phase::Transferred)
            && obs.time_secs - since > c.stall_secs
        {
            self.blocked_at_secs = Some(self.clock);
            self.ended = Some(TransitionEvent::MakingContact);
            return Step::toward(obs, None, c.compliance, self.ended);
        }
        let k = self.index_at(self.clock);
        while let Some(&(at, g)) = self.actions.get(self.next_action) {
            if at > k {
                break;
            }
            self.gripper = Some(g);
            self.next_action += 1;
        }
        if k == last && !matches!(self.phase, Phase::Arriving { .. } | Phase::Settling { .. }) {
            self.phase = Phase::Arriving {
                since_secs: obs.time_secs,
            };
        }
        let goal = self.goal(k);
        match self.phase {
            Phase::Arriving { since_secs }
                if close_to(&goal, &obs.base_from_ee, c.arrive_m, c.arrive_rad)
                    || obs.time_secs - since_secs > c.arrive_secs =>
            {
                self.phase = Phase::Settling {
                    g: obs.gripper_g,
                    since_secs: obs.time_secs,
                };
            }
            Phase::Settling { g, since_secs } => {
                if (obs.gripper_g - g).abs() > 0.005 {
                    self.phase = Phase::Settling {
                        g: obs.gripper_g,
                        since_secs: obs.time_secs,
                    };
                } else if obs.time_secs - since_secs >= c.gripper_settle_secs {
                    self.ended = Some(TransitionEvent::Done);
                }
            }
            _ => {}
        }
        Step {
            setpoint: Setpoint {
                base_from_goal: if c.replay_force { self.pushed(k) } else { goal },
                compliance: c.compliance,
                gripper_g: self.gripper,
            },
            event: self.ended,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::primitives::IdentityAligner;
    use nalgebra::{Translation3, UnitQuaternion};

    fn point(t: f64, x: f64, z: f64, g: f64) -> TrajectoryPoint {
        TrajectoryPoint::new(
            t,
            &Isometry3::from_parts(Translation3::new(x, 0.0, z), UnitQuaternion::identity()),
            g,
        )
    }

    /// The hand at `p`, level, free of contact, with opening `g`, at time `t`.
    fn at(t: f64, p: nalgebra::Vector3<f64>, g: f64) -> Observation {
        Observation {
            time_secs: t,
            base_from_ee: Isometry3::from_parts(p.into(), UnitQuaternion::identity()),
            wrench_ee: [0.0; 6],
            wrench_base: [0.0; 6],
            gripper_g: g,
        }
    }

    #[test]
    fn the_camera_looks_from_the_top_coming_down_and_from_the_bottom_coming_up() {
        let path = |zs: &[f64]| -> Vec<TrajectoryPoint> {
            zs.iter()
                .enumerate()
                .map(|(k, z)| {
                    let pose = nalgebra::Isometry3::translation(0.4 + 0.01 * k as f64, 0.0, *z);
                    TrajectoryPoint::new(k as f64 * 0.1, &pose, 1.0)
                })
                .collect()
        };
        // Up over the fixture and down onto it: from the top of the arc.
        assert_eq!(
            reference_waypoint(&path(&[0.2, 0.25, 0.3, 0.25, 0.15, 0.1])),
            2
        );
        // Sideways into a contact (a drawer's handle): still the highest.
        assert_eq!(reference_waypoint(&path(&[0.2, 0.3, 0.3, 0.3])), 1);
        // Down, then up into a group head from below: from the lowest, before the climb.
        assert_eq!(reference_waypoint(&path(&[0.35, 0.3, 0.34, 0.38, 0.42])), 1);
    }

    #[test]
    fn short_of_contact_ends_the_standoff_short_along_the_direction_but_keeps_the_highest_waypoint()
    {
        // Up 2 cm, then down 10 cm to the contact in 1 cm steps.
        let traj: Vec<TrajectoryPoint> = (0..=12)
            .map(|k| {
                let z = if k <= 2 {
                    0.01 * k as f64
                } else {
                    0.02 - 0.01 * (k - 2) as f64
                };
                point(k as f64, 0.5, z, 1.0)
            })
            .collect();
        let down = nalgebra::Vector3::new(0.0, 0.0, -1.0);
        let short = short_of_contact(&traj, &down, 0.025);
        let end = short.last().expect("points");
        assert!(
            (end.position_m[2] - (-0.08 + 0.03)).abs() < 1e-9,
            "ends at z {} (the last waypoint at least 2.5 cm above the contact at -0.08)",
            end.position_m[2]
        );
        // Along another direction nothing is short of the end: it keeps up to the highest.
        let across = nalgebra::Vector3::new(1.0, 0.0, 0.0);
        assert_eq!(short_of_contact(&traj, &across, 0.025).len(), 3);
        assert!(short_of_contact(&[], &down, 0.025).is_empty());
    }

    #[test]
    fn gripper_actions_are_where_the_opening_starts_to_change() {
        let mut t = Vec::new();
        for k in 0..100 {
            let g = match k {
                0..30 => 1.0,
                30..40 => 1.0 - 0.08 * (k - 29) as f64,
                40..70 => 0.2,
                _ => (0.2 + 0.1 * (k - 69) as f64).min(1.0),
            };
            t.push(point(k as f64 * 0.01, 0.0, 0.3, g));
        }
        assert_eq!(gripper_actions(&t, 0.08), vec![(29, 0.0), (69, 1.0)]);
        // A part held all along: no action.
        let held: Vec<_> = (0..50)
            .map(|k| point(k as f64 * 0.01, 0.0, 0.3, 0.25))
            .collect();
        assert!(gripper_actions(&held, 0.08).is_empty());
    }

    #[test]
    fn a_grasp_that_settles_back_opens_where_the_opening_rises_not_at_its_undershoot() {
        // Closing on a part: past it to 0.26, settling at 0.30 (the fingers' spring), held,
        // then opened at the end: the segment of a carry that ends by letting go.
        let mut t = Vec::new();
        for k in 0..100 {
            let g = match k {
                0 => 0.59,
                1 => 0.26,
                2..90 => 0.30,
                _ => 0.30 + 0.05 * (k - 89) as f64,
            };
            t.push(point(k as f64 * 0.01, 0.0, 0.3, g));
        }
        assert_eq!(gripper_actions(&t, 0.08), vec![(0, 0.0), (89, 1.0)]);
    }

    #[test]
    fn the_gated_replay_waits_for_a_slow_hand_and_arrives_with_the_gripper_closed() {
        // Up 5 cm, then along x 20 cm, closing the gripper at the end; demonstrated in 2 s.
        let mut traj = Vec::new();
        for k in 0..=200 {
            let s = k as f64 / 200.0;
            let (x, z) = if s < 0.25 {
                (0.0, 0.3 + 0.2 * s)
            } else {
                (0.2 * (s - 0.25) / 0.75, 0.35)
            };
            let g = if k > 190 { 0.3 } else { 1.0 };
            traj.push(point(k as f64 * 0.01, 0.4 + x, z, g));
        }
        let mut prim =
            FreeSpacePrimitive::new(FreeSpaceConfig::default(), traj, Box::new(IdentityAligner));
        // A hand that moves at most 3 cm/s towards the goal.
        let mut p = nalgebra::Vector3::new(0.4, 0.0, 0.3);
        let mut g = 1.0;
        let mut worst_off_path = 0.0f64;
        let mut end = None;
        for k in 0..3000 {
            let t = k as f64 * 0.01;
            let obs = at(t, p, g);
            let step = prim.step(&obs);
            if let Some(e) = step.event {
                end = Some((e, t));
                break;
            }
            let d = step.setpoint.base_from_goal.translation.vector - p;
            p += d * (0.0003 / d.norm().max(0.0003));
            if step.setpoint.gripper_g == Some(0.0) {
                g = f64::max(g - 0.02, 0.3);
            }
            // Distance from the demonstrated L-shaped path.
            let off = (p.x - 0.4).abs().min((p.z - 0.35).abs());
            worst_off_path = worst_off_path.max(off);
        }
        let (e, t) = end.expect("ended");
        assert_eq!(e, TransitionEvent::Done);
        // 25 cm at 3 cm/s is over 8 s: the clock waited for the hand.
        assert!(t > 8.0, "ended at {t}");
        assert!((p - nalgebra::Vector3::new(0.6, 0.0, 0.35)).norm() < 0.004);
        assert!(worst_off_path < 0.011, "cut the corner by {worst_off_path}");
        assert!((g - 0.3).abs() < 1e-9, "the gripper closed to {g}");
    }

    #[test]
    fn a_replay_blocked_by_a_wall_ends_with_making_contact_where_it_stopped() {
        // Along x 20 cm in 2 s; a wall at x = 0.5 stops the hand half way.
        let traj: Vec<_> = (0..=200)
            .map(|k| point(k as f64 * 0.01, 0.4 + 0.001 * k as f64, 0.3, 1.0))
            .collect();
        let config = FreeSpaceConfig {
            align: false,
            ..FreeSpaceConfig::default()
        };
        let mut prim = FreeSpacePrimitive::new(config, traj, Box::new(IdentityAligner));
        let mut p = nalgebra::Vector3::new(0.4, 0.0, 0.3);
        let mut end = None;
        for k in 0..6000 {
            let t = k as f64 * 0.01;
            let obs = at(t, p, 1.0);
            let step = prim.step(&obs);
            if let Some(e) = step.event {
                end = Some((e, t));
                break;
            }
            let d = step.setpoint.base_from_goal.translation.vector - p;
            p += d * (0.0003 / d.norm().max(0.0003));
            p.x = p.x.min(0.5);
        }
        let (e, t) = end.expect("ended");
        assert_eq!(e, TransitionEvent::MakingContact);
        // Reached the wall after ~3.3 s, then 10 s without progress.
        assert!(t > 13.0 && t < 15.0, "ended at {t}");
        let at = prim.blocked_at_secs.expect("says where");
        assert!(
            (at - 1.1).abs() < 0.05,
            "blocked at {at} s of the demonstration"
        );
    }

    /// An aligner that looks once, sends the hand 2 cm along y, looks again and finds the
    /// scene moved by `found` (or fails, when `found` is None).
    struct Scripted {
        looks: usize,
        found: Option<Isometry3<f64>>,
    }

    impl Aligner for Scripted {
        fn step(
            &mut self,
            obs: &Observation,
            frame: Option<&Frame>,
            _: &TrajectoryPoint,
        ) -> crate::primitives::AlignStep {
            use crate::primitives::AlignStep;
            let Some(f) = frame else {
                return AlignStep::Frame;
            };
            assert_eq!(f.size_px, (2, 1), "the frame given is the one asked for");
            self.looks += 1;
            match (self.looks, self.found) {
                (1, _) => AlignStep::MoveTo(Translation3::new(0.0, 0.02, 0.0) * obs.base_from_ee),
                (_, Some(t)) => AlignStep::Aligned(t),
                (_, None) => AlignStep::Failed("nothing matched".into()),
            }
        }
    }

    fn frame() -> Frame {
        Frame {
            size_px: (2, 1),
            rgb: vec![0; 6],
            depth_m: vec![0.3; 2],
            base_from_ee: Isometry3::identity(),
        }
    }

    /// Steps `prim` with the hand following its goal exactly, giving a frame whenever it asks;
    /// returns the steps and how many frames it was given.
    fn follow(prim: &mut FreeSpacePrimitive, secs: f64) -> (Vec<Step>, usize) {
        let mut p = nalgebra::Vector3::new(0.0, 0.0, 0.3);
        let (mut steps, mut frames) = (Vec::new(), 0);
        for k in 0..(secs * 100.0) as usize {
            if prim.wants_frame() {
                // Holding while it waits: the goal does not move until the frame comes.
                let before = prim.step(&at(k as f64 * 0.01, p, 1.0));
                assert!(prim.wants_frame());
                assert_eq!(before.event, None);
                prim.give_frame(frame());
                frames += 1;
            }
            let s = prim.step(&at(k as f64 * 0.01, p, 1.0));
            p = s.setpoint.base_from_goal.translation.vector;
            let done = s.event.is_some();
            steps.push(s);
            if done {
                break;
            }
        }
        (steps, frames)
    }

    #[test]
    fn the_reference_waypoint_servoes_then_replays_the_rest_carried_by_the_alignment() {
        let traj: Vec<_> = (0..=20)
            .map(|k| point(k as f64 * 0.1, 0.01 * k as f64, 0.3 - 0.005 * k as f64, 1.0))
            .collect();
        let moved = Isometry3::translation(0.03, -0.01, 0.0);
        let mut prim = FreeSpacePrimitive::new(
            FreeSpaceConfig::default(),
            traj.clone(),
            Box::new(Scripted {
                looks: 0,
                found: Some(moved),
            }),
        );
        let (steps, frames) = follow(&mut prim, 30.0);
        assert_eq!(frames, 2, "a look, a servo move, a look");
        assert_eq!(
            steps.last().and_then(|s| s.event),
            Some(TransitionEvent::Done)
        );
        assert_eq!(prim.transform(), moved);
        // The servo move was commanded: 2 cm along y from the reference.
        assert!(
            steps
                .iter()
                .any(|s| (s.setpoint.base_from_goal.translation.y - 0.02).abs() < 1e-9)
        );
        // It ends at the demonstrated end carried by the transform.
        let end = steps.last().expect("steps").setpoint.base_from_goal;
        let want = moved * traj[20].pose();
        assert!((end.translation.vector - want.translation.vector).norm() < 1e-9);
    }

    #[test]
    fn no_alignment_ends_there_with_the_reason_and_moves_no_further() {
        let traj: Vec<_> = (0..=20)
            .map(|k| point(k as f64 * 0.1, 0.01 * k as f64, 0.3 - 0.005 * k as f64, 1.0))
            .collect();
        let mut prim = FreeSpacePrimitive::new(
            FreeSpaceConfig::default(),
            traj,
            Box::new(Scripted {
                looks: 0,
                found: None,
            }),
        );
        let (steps, _) = follow(&mut prim, 30.0);
        assert_eq!(
            steps.last().and_then(|s| s.event),
            Some(TransitionEvent::Done)
        );
        let why = prim.problem.clone().expect("says why");
        assert!(
            why.contains("no visual alignment") && why.contains("nothing matched"),
            "{why}"
        );
        // It never went below the reference waypoint (the start, the highest).
        assert!(
            steps
                .iter()
                .all(|s| s.setpoint.base_from_goal.translation.z > 0.3 - 1e-9)
        );
    }
}
