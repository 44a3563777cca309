//! The rotation primitive (paper Sec. V-B): follows a revolute constraint with the revolute
//! tracker. Every sampling period it samples an axis from the EKF belief and commands the pose
//! turned a step further (at most a few steps beyond the estimated angle) about it (`T = Rot(û, p, q) · T_init`, full
//! Table I stiffness), then updates the belief from the observed pose. It ends with
//! **making-contact** after `mce_attempts` samples without an update, and with
//! **breaking-contact** when the hand moves more than `bce_m` along the axis from where it
//! started (the constraint that held it there gave way: a part dropping through a gap). About
//! a known axis (`hold_when_giving_way`), once the hand has moved a quarter of that further the
//! way the grasped part points, the turn stops where the hand is, so a part falling through a
//! gap drops straight instead of jamming against the gap's far side; such a turn may first wait
//! for the part to come to rest (`settle_secs`).
//! With `done_at_rad` it ends with **done** once the estimated angle has turned that far (the
//! last phase of a task, turned as far as demonstrated) and so has the hand itself about the
//! estimated axis, judged only on an update from the observed pose: a prediction alone would
//! turn on with the rate while the hand stands still, and a model still centimetres off reads
//! a small turn as a large one.
//! With `adapt = false` the belief is never updated: a fixed-axis replay of the fitted model,
//! for comparison.

use ec_params::{Gains, Thresholds};
use nalgebra::{Isometry3, Vector3};
use serde::{Deserialize, Serialize};

use crate::policy::TransitionEvent;
use crate::primitives::{Observation, Primitive, Step};
use crate::trackers::{RevoluteConfig, RevoluteTracker};

/// Parameters of the rotation primitive (defaults: the paper's Table I).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RotationConfig {
    /// How far the commanded angle advances per sample, rad.
    pub step_rad: f64,
    /// How many steps the command may run ahead of the estimated angle.
    pub max_lead_steps: f64,
    /// Turning direction: +1 or −1 about the fitted axis.
    pub direction: f64,
    /// How long each sampled motion runs before the belief is updated, s.
    pub sample_period_secs: f64,
    /// Samples without an update that end the primitive with making-contact (`MCE^t`, `MCE^r`).
    pub mce_attempts: usize,
    /// Departure from the revolute model that ends it with breaking-contact, m (0.8 cm).
    pub bce_m: f64,
    /// Update the belief from observations (false: a fixed-axis replay).
    pub adapt: bool,
    /// Skipped updates after which the commanded axis is drawn from the whole belief; before,
    /// the draw's spread is scaled down in proportion (right after an update, the mean). The
    /// paper's exploration: skipping updates widens the search.
    pub explore_after_attempts: f64,
    pub tracker: RevoluteConfig,
    /// The tracker for a turn about the grasped part's own axis (the policy's
    /// `about_tool_axis`): the model is known as well as a grasp is — its point to a
    /// centimetre, its direction to 3° — and the bore does not resist the hand's wandering,
    /// so the belief starts tight and its process noise is small; else the hand, drifting
    /// under the contact's few newtons, would be read as a new axis and followed
    /// ([`RevoluteConfig::about_the_tool_axis`]).
    pub tool_axis_tracker: RevoluteConfig,
    /// Stop turning where the hand is once it has moved a quarter of `bce_m` further the way
    /// the grasped part points (the tool's z: the constraint is giving way, a part falling
    /// through a gap drops straight instead of jamming against the gap's far side; the hand
    /// backing off is not that). Only for an axis that is known from the start —
    /// the executor sets it for turns about the tool's axis — since motion along an axis still
    /// 20° wrong is the model's error, not the constraint giving way.
    pub hold_when_giving_way: bool,
    /// End with `Done` once the estimated angle has turned this far, rad: the last phase of a
    /// task turned as far as it was demonstrated (a key to its stop), instead of pressing on
    /// against the stop until the belief wanders. None: no such end (the executor sets it for
    /// a node that is expected to run to its end).
    pub done_at_rad: Option<f64>,
    /// Before it turns, hold the hand where it is for up to this long while it still moves
    /// faster than `settle_speed_m_s` (the part still settling from the previous phase: a key
    /// dropping on into its keyhole after the breaking-contact that ended the slide), so that
    /// the turn starts from where the part came to rest, s. 0: turn at once (the executor sets
    /// it for turns about the tool's axis).
    pub settle_secs: f64,
    /// The speed below which the settling hand counts as at rest, m/s.
    pub settle_speed_m_s: f64,
    /// The share of the rotational stiffness kept about the directions across the estimated
    /// axis (1: Table I's about every axis). Below 1, the hand turns about the estimated axis
    /// at full stiffness and lets the constraint set its orientation across it: a turn about
    /// a model still 20° off, at full stiffness, would lean on the part with the whole
    /// torque limit (2 N·m on a portafilter held 6.5 cm from its axis is 30 N at its lug),
    /// and the hand's orientation, free to follow the part, tells the tracker the axis. The
    /// executor sets it for turns about a fitted axis; a turn of the grasped part about its
    /// own axis keeps the part square in its bore at full stiffness.
    pub across_rot_stiffness: f64,
    pub compliance: Gains,
}

impl Default for RotationConfig {
    fn default() -> Self {
        RotationConfig {
            step_rad: 0.06,
            max_lead_steps: 3.0,
            direction: 1.0,
            sample_period_secs: 0.2,
            mce_attempts: Thresholds::TABLE_I.mce_attempts,
            bce_m: Thresholds::TABLE_I.bce_m,
            adapt: true,
            explore_after_attempts: 3.0,
            tracker: RevoluteConfig::default(),
            tool_axis_tracker: RevoluteConfig::about_the_tool_axis(),
            hold_when_giving_way: false,
            done_at_rad: None,
            settle_secs: 0.0,
            settle_speed_m_s: 0.005,
            across_rot_stiffness: 1.0,
            compliance: Gains::TABLE_I,
        }
    }
}

/// The fraction of `bce_m` the hand may move along the axis before the turn stops where the
/// hand is (the constraint is giving way; breaking-contact follows at the whole of it). It
/// turns again if the hand comes back within half of that.
const GIVING_WAY_OF_BCE: f64 = 0.25;

#[derive(Debug, Clone)]
struct Running {
    tracker: RevoluteTracker,
    base_from_init: Isometry3<f64>,
    sample_started_secs: f64,
    q_cmd: f64,
    goal: Isometry3<f64>,
    /// The constraint has begun to give way (the hand moved along the axis): the turn stops
    /// where the hand is, so the part drops straight instead of jamming its lug on the gap's
    /// far side.
    giving_way: bool,
    /// How far the hand itself has turned about the estimated axis, summed sample by sample
    /// (so a turn past half a revolution counts on), rad; and its orientation at the last sample.
    hand_turned: f64,
    last_rotation: nalgebra::UnitQuaternion<f64>,
}

/// The rotation primitive's state.
#[derive(Debug, Clone)]
pub struct RotationPrimitive {
    config: RotationConfig,
    axis: Vector3<f64>,
    point: Vector3<f64>,
    seed: u64,
    running: Option<Running>,
    /// While settling: when it began, and the hand's last position and time looked at.
    settling: Option<(f64, Vector3<f64>, f64)>,
    ended: Option<TransitionEvent>,
}

/// How often the settling hand's speed is measured, s.
const SETTLE_LOOK_SECS: f64 = 0.02;

impl RotationPrimitive {
    /// A rotation primitive initialised from the fitted revolute model (axis, point on it).
    pub fn new(config: RotationConfig, axis: Vector3<f64>, point: Vector3<f64>, seed: u64) -> Self {
        RotationPrimitive {
            config,
            axis,
            point,
            seed,
            running: None,
            settling: None,
            ended: None,
        }
    }

    /// The axis it was initialised with.
    pub fn initial_axis(&self) -> Vector3<f64> {
        self.axis.normalize()
    }

    /// The belief's (axis, point, angle), once running.
    pub fn estimate(&self) -> Option<(Vector3<f64>, Vector3<f64>, f64)> {
        self.running.as_ref().map(|r| {
            let (u, p, q, _) = r.tracker.estimate();
            (u, p, q)
        })
    }
}

impl Primitive for RotationPrimitive {
    fn step(&mut self, obs: &Observation) -> Step {
        let c = self.config;
        if self.running.is_none() && c.settle_secs > 0.0 {
            let p = obs.base_from_ee.translation.vector;
            let (since, last_p, last_t) =
                *self
                    .settling
                    .get_or_insert((obs.time_secs, p, obs.time_secs));
            let dt = obs.time_secs - last_t;
            if obs.time_secs - since < c.settle_secs {
                if dt < SETTLE_LOOK_SECS {
                    return Step::toward(obs, None, c.compliance, None);
                }
                if (p - last_p).norm() > c.settle_speed_m_s * dt {
                    self.settling = Some((since, p, obs.time_secs));
                    return Step::toward(obs, None, c.compliance, None);
                }
            }
        }
        if self.running.is_none() {
            let tracker = RevoluteTracker::new(
                c.tracker,
                &self.axis,
                &self.point,
                obs.base_from_ee,
                self.seed,
            );
            let q_cmd = c.direction * c.step_rad;
            let goal = tracker.command(&self.axis, &self.point, q_cmd);
            self.running = Some(Running {
                tracker,
                base_from_init: obs.base_from_ee,
                sample_started_secs: obs.time_secs,
                q_cmd,
                goal,
                giving_way: false,
                hand_turned: 0.0,
                last_rotation: obs.base_from_ee.rotation,
            });
        }
        if let Some(r) = self.running.as_mut()
            && self.ended.is_none()
            && c.hold_when_giving_way
        {
            // Checked every poll, not every sample: a part falls through a gap in a tenth of a
            // second, and the command would turn on by up to `max_lead_steps` meanwhile.
            // Into the part's way: along the tool's z (the grasped part points along it, and
            // drops further along it); the hand backing off is not the constraint giving way.
            let into = r.base_from_init.rotation * Vector3::z();
            let along = (obs.base_from_ee.translation.vector - r.base_from_init.translation.vector)
                .dot(&into);
            if !r.giving_way && along > GIVING_WAY_OF_BCE * c.bce_m {
                r.giving_way = true;
                r.goal = Isometry3::from_parts(r.goal.translation, obs.base_from_ee.rotation);
            } else if r.giving_way && along < 0.5 * GIVING_WAY_OF_BCE * c.bce_m {
                r.giving_way = false;
            }
        }
        if let Some(r) = self.running.as_mut()
            && self.ended.is_none()
            && obs.time_secs - r.sample_started_secs >= c.sample_period_secs
        {
            r.sample_started_secs = obs.time_secs;
            r.tracker.predict(c.sample_period_secs);
            let attempts = r.tracker.attempts_without_update;
            let updated = c.adapt && r.tracker.update(&obs.base_from_ee);
            if r.giving_way && !updated {
                // Not turning on purpose: no attempt, no widening of the search.
                r.tracker.attempts_without_update = attempts;
            }
            if !updated && !c.adapt {
                // Fixed-axis replay: advance along the fitted model regardless.
                r.tracker.attempts_without_update = 0;
            }
            let (u, p, q, _) = r.tracker.estimate();
            let q_now = if c.adapt { q } else { r.q_cmd };
            r.hand_turned += (obs.base_from_ee.rotation * r.last_rotation.inverse())
                .scaled_axis()
                .dot(&u);
            r.last_rotation = obs.base_from_ee.rotation;
            // Breaking-contact: the hand moved along the axis, a direction the revolute
            // constraint held (the radial direction is where an imprecise model shows first,
            // and the tracker's to learn).
            let along =
                (obs.base_from_ee.translation.vector - r.base_from_init.translation.vector).dot(&u);
            if along.abs() > c.bce_m {
                self.ended = Some(TransitionEvent::BreakingContact);
            } else if (updated || !c.adapt)
                && c.done_at_rad.is_some_and(|d| {
                    // Adapting about an axis away from the hand, the hand's own turn about the
                    // estimated axis must be there too: while the model is still wrong (its
                    // point centimetres off), the estimated angle runs ahead of the turn the
                    // hand has made. (With the hand on the axis, the angle is the hand's turn.)
                    let q_along = q_now * c.direction;
                    let done = if c.adapt && !c.tracker.hand_on_axis {
                        q_along.min(r.hand_turned * c.direction)
                    } else {
                        q_along
                    };
                    done >= d
                })
            {
                self.ended = Some(TransitionEvent::Done);
            } else if r.tracker.attempts_without_update >= c.mce_attempts {
                self.ended = Some(TransitionEvent::MakingContact);
            } else {
                let (su, sp) = if c.adapt {
                    let scale = r.tracker.attempts_without_update as f64
                        / c.explore_after_attempts.max(1e-9);
                    r.tracker.sample_scaled(scale)
                } else {
                    (u, p)
                };
                // Keep pushing: the command advances every sample, up to `max_lead_steps` ahead
                // of the belief, so a blocked start still moves the hand enough to be learnt.
                if !r.giving_way {
                    let lead = c.max_lead_steps * c.step_rad;
                    let ahead = (r.q_cmd + c.direction * c.step_rad - q_now) * c.direction;
                    r.q_cmd = q_now + c.direction * ahead.min(lead);
                    r.goal = r.tracker.command(&su, &sp, r.q_cmd);
                }
            }
        }
        let mut compliance = c.compliance;
        if c.across_rot_stiffness < 1.0
            && let Some(r) = self.running.as_ref()
        {
            // Per axis of the hand's frame (the controller's stiffness is diagonal there): full
            // about the estimated axis, the share across it, in between by the axis's share.
            let (u, _, _, _) = r.tracker.estimate();
            let u_ee = obs.base_from_ee.rotation.inverse() * u;
            let f = c.across_rot_stiffness.max(0.0);
            for i in 0..3 {
                let along = u_ee[i] * u_ee[i];
                compliance.stiffness[3 + i] *= f + (1.0 - f) * along;
                compliance.damping[3 + i] *= (f + (1.0 - f) * along).sqrt();
            }
        }
        Step::toward(
            obs,
            self.running.as_ref().map(|r| r.goal),
            compliance,
            self.ended,
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::turned;
    use nalgebra::{Translation3, UnitQuaternion};

    /// The hand seen at `pose` at `t`, nothing felt.
    fn seen(t: f64, pose: Isometry3<f64>) -> Observation {
        Observation {
            time_secs: t,
            base_from_ee: pose,
            wrench_ee: [0.0; 6],
            wrench_base: [0.0; 6],
            gripper_g: 0.2,
        }
    }

    struct Hinge {
        axis: Vector3<f64>,
        point: Vector3<f64>,
        start: Isometry3<f64>,
    }

    /// A handle on a hinge: each 10 ms the handle turns towards the goal's angle about the true
    /// axis at up to 0.3 rad/s, and the hand follows it. Returns the angle reached and, after
    /// the first second, the largest distance between the goal and the pose the hinge allows —
    /// what the controller's spring would be stretched by.
    fn hinge(prim: &mut RotationPrimitive, truth: &Hinge, turn_rad: f64) -> (f64, f64) {
        let mut q = 0.0f64;
        let mut worst = 0.0f64;
        for k in 0..10_000 {
            let pose = turned(&truth.start, &truth.axis, &truth.point, q);
            let t = k as f64 * 0.01;
            let step = prim.step(&seen(t, pose));
            let goal = step.setpoint.base_from_goal;
            let want = (goal.rotation * truth.start.rotation.inverse())
                .scaled_axis()
                .dot(&truth.axis);
            let allowed = turned(&truth.start, &truth.axis, &truth.point, want);
            if t > 1.0 {
                worst = worst.max((goal.translation.vector - allowed.translation.vector).norm());
            }
            if step.event.is_some() || q >= turn_rad {
                break;
            }
            q += (want - q).clamp(-0.003, 0.003);
        }
        (q, worst)
    }

    /// A hand with its tool axis down at (0.45, 0, 0.1), turning about the vertical through
    /// the TCP: (axis, start pose, point).
    fn tool_down_about_the_vertical() -> (Vector3<f64>, Isometry3<f64>, Vector3<f64>) {
        let start = Isometry3::from_parts(
            Translation3::new(0.45, 0.0, 0.1),
            UnitQuaternion::from_euler_angles(std::f64::consts::PI, 0.0, 0.0),
        );
        (Vector3::z(), start, start.translation.vector)
    }

    /// One step with the hand of [`tool_down_about_the_vertical`] turned by `q` and dropped by
    /// `drop` along the axis: the event, and the angle the goal commands about the axis.
    fn step_turned_and_dropped(
        prim: &mut RotationPrimitive,
        t: f64,
        start: &Isometry3<f64>,
        q: f64,
        drop: f64,
    ) -> (Option<TransitionEvent>, f64) {
        let (axis, _, point) = tool_down_about_the_vertical();
        let pose = Translation3::from(axis * -drop) * turned(start, &axis, &point, q);
        let step = prim.step(&seen(t, pose));
        let goal = step.setpoint.base_from_goal;
        let want = (goal.rotation * start.rotation.inverse())
            .scaled_axis()
            .dot(&axis);
        (step.event, want)
    }

    #[test]
    fn a_turn_waits_for_the_part_to_settle_and_a_stalled_one_is_not_done() {
        // A key turned about the tool's axis (down): at the start it still drops on into its
        // keyhole at 2 cm/s for 0.15 s; then it turns freely to 0.5 rad and sticks there.
        let (axis, start, point) = tool_down_about_the_vertical();
        let config = RotationConfig {
            hold_when_giving_way: true,
            settle_secs: 0.5,
            done_at_rad: Some(1.5),
            tracker: RevoluteConfig::about_the_tool_axis(),
            ..RotationConfig::default()
        };
        let mut prim = RotationPrimitive::new(config, axis, point, 3);
        let (mut q, mut drop) = (0.0f64, 0.0f64);
        let mut event = None;
        let mut first_turn_at = None;
        for k in 0..6000 {
            let t = k as f64 * 0.01;
            if t < 0.15 {
                drop += 0.0002;
            }
            let (e, want) = step_turned_and_dropped(&mut prim, t, &start, q, drop);
            if e.is_some() {
                event = e;
                break;
            }
            if t < 0.15 {
                // Settling: held where it is, not turned.
                assert!(
                    want.abs() < 1e-9,
                    "turned {want} rad at {t} s while settling"
                );
            } else if want.abs() > 1e-6 && first_turn_at.is_none() {
                first_turn_at = Some(t);
            }
            if q < 0.5 {
                q += (want - q).clamp(-0.003, 0.003);
            }
        }
        let began = first_turn_at.expect("it never turned");
        assert!(began < 0.3, "began to turn only at {began} s");
        // Settled where the key came to rest, the 3 mm it dropped is no breaking-contact; and
        // stalled at 0.5 rad, it is not done (a prediction at the last rate would turn on to
        // 1.5 rad): it ends with making-contact, or not at all.
        assert_ne!(event, Some(TransitionEvent::Done));
        assert_ne!(event, Some(TransitionEvent::BreakingContact));
        assert!(q >= 0.5 - 1e-9, "turned only {q} rad");
    }

    #[test]
    fn stops_turning_once_the_part_drops_along_the_axis() {
        // A part turned about the vertical until, at 0.6 rad, its lug meets a gap: it cannot
        // turn further and drops along the axis at 2 cm/s.
        let (axis, start, point) = tool_down_about_the_vertical();
        let config = RotationConfig {
            hold_when_giving_way: true,
            ..RotationConfig::default()
        };
        let mut prim = RotationPrimitive::new(config, axis, point, 5);
        let (mut q, mut drop, mut dropped_at) = (0.0f64, 0.0f64, None);
        let mut worst_lead = 0.0f64;
        let mut event = None;
        for k in 0..3000 {
            let t = k as f64 * 0.01;
            let (e, want) = step_turned_and_dropped(&mut prim, t, &start, q, drop);
            if e.is_some() {
                event = e;
                break;
            }
            match dropped_at {
                None if q >= 0.6 => dropped_at = Some(t),
                None => q += (want - q).clamp(-0.003, 0.003),
                Some(t0) => {
                    drop += 0.0002;
                    if t > t0 + 0.3 {
                        worst_lead = worst_lead.max(want - q);
                    }
                }
            }
        }
        assert_eq!(event, Some(TransitionEvent::BreakingContact));
        // Once the hand is 2 mm down the turn is held where the hand is: no torque left to jam
        // the lug against the gap's far side (before, the command ran up to 3 steps ahead).
        assert!(
            worst_lead < 0.01,
            "the command stayed {:.1}° ahead of the blocked part",
            worst_lead.to_degrees()
        );
    }

    #[test]
    fn completes_a_turn_with_its_axis_twenty_degrees_and_ten_centimetres_off() {
        let truth = Hinge {
            axis: Vector3::new(0.0, 0.0, 1.0),
            point: Vector3::new(0.55, 0.05, 0.3),
            start: Isometry3::from_parts(
                Translation3::new(0.47, 0.05, 0.3),
                UnitQuaternion::from_euler_angles(std::f64::consts::PI, 0.0, 0.0),
            ),
        };
        // The fitted model is 20° and 10 cm off.
        let tilt = UnitQuaternion::from_scaled_axis(Vector3::new(20f64.to_radians(), 0.0, 0.0));
        let off_axis = tilt * truth.axis;
        let off_point = truth.point + Vector3::new(0.0, 0.1, 0.0);
        let mut prim = RotationPrimitive::new(RotationConfig::default(), off_axis, off_point, 3);
        let (q, stretch) = hinge(&mut prim, &truth, 1.2);
        assert!(q >= 1.2, "turned only {q:.2} rad");
        let (u, _, _) = prim.estimate().expect("ran");
        let err = u
            .dot(&truth.axis)
            .abs()
            .clamp(-1.0, 1.0)
            .acos()
            .to_degrees();
        assert!(err < 5.0, "axis still {err:.1}° off");
        let fixed_cfg = RotationConfig {
            adapt: false,
            ..RotationConfig::default()
        };
        let mut fixed = RotationPrimitive::new(fixed_cfg, off_axis, off_point, 3);
        let (_, stretch_fixed) = hinge(&mut fixed, &truth, 1.2);
        eprintln!(
            "adaptive: axis error {err:.2}°, goal off the hinge by ≤ {:.1} mm; fixed axis: {:.1} mm",
            stretch * 1e3,
            stretch_fixed * 1e3
        );
        // Adapting, the goal stays within millimetres of what the hinge allows (a few N at
        // K = 1000 N/m); the fixed axis drives it centimetres off, far past F_m = 5 N.
        assert!(
            stretch < 0.005,
            "adaptive goal {:.1} mm off the hinge",
            stretch * 1e3
        );
        assert!(
            stretch_fixed > 0.02,
            "fixed-axis goal only {:.1} mm off",
            stretch_fixed * 1e3
        );
    }

    /// A part turned 3 rad about its own axis in a recess whose centre is `bore` from the
    /// hand's start, which lets it move `play` either way; a small lateral force in the hand's
    /// frame (the sensor's offset, the part's weight off its axis) deflects the hand by 0.5 mm.
    /// Returns how far the commanded TCP strayed from the start, and how far the goal was from
    /// the hand at the end (what the controller's spring is stretched by), m.
    fn turn_in_a_bore(tracker: RevoluteConfig, bore: Vector3<f64>, play: f64) -> (f64, f64) {
        let start = Isometry3::from_parts(
            Translation3::new(0.45, 0.0, 0.1),
            UnitQuaternion::from_euler_angles(std::f64::consts::PI, 0.0, 0.0),
        );
        let origin = start.translation.vector;
        let axis = -Vector3::z();
        let config = RotationConfig {
            tool_axis_tracker: tracker,
            tracker,
            hold_when_giving_way: true,
            ..RotationConfig::default()
        };
        let mut prim = RotationPrimitive::new(config, axis, origin, 7);
        let (mut q, mut worst, mut stretch) = (0.0f64, 0.0f64, 0.0);
        let bias = Vector3::new(0.0005, 0.0, 0.0);
        let mut lateral = Vector3::zeros();
        for k in 0..20_000 {
            let t = k as f64 * 0.01;
            let pose = Translation3::from(lateral) * turned(&start, &axis, &origin, q);
            let step = prim.step(&seen(t, pose));
            let goal = step.setpoint.base_from_goal;
            let off = goal.translation.vector - origin;
            worst = worst.max(off.xy().norm());
            stretch = (goal.translation.vector - pose.translation.vector).norm();
            if q >= 3.0 || step.event.is_some() {
                break;
            }
            // The hand sits the deflection from the goal, as far as the recess lets it; it
            // turns towards the goal's angle at up to 0.3 rad/s.
            let want = off + pose.rotation * bias - bore;
            lateral = bore + Vector3::new(want.x, want.y, 0.0).cap_magnitude(play);
            let to = (goal.rotation * start.rotation.inverse())
                .scaled_axis()
                .dot(&axis);
            q += (to - q).clamp(-0.003, 0.003);
        }
        assert!(q >= 3.0, "turned only {q:.2} rad ({:?})", prim.ended);
        (worst, stretch)
    }

    #[test]
    fn a_turn_about_the_tool_axis_keeps_the_hand_over_the_bore() {
        let centred = Vector3::zeros();
        let (on_axis, _) = turn_in_a_bore(RevoluteConfig::about_the_tool_axis(), centred, 0.01);
        let swung = RevoluteConfig {
            hand_on_axis: false,
            ..RevoluteConfig::about_the_tool_axis()
        };
        let (swung, _) = turn_in_a_bore(swung, centred, 0.01);
        // A bore 3 mm aside with 0.5 mm of play: the hand is pushed over, and the axis follows.
        let aside = Vector3::new(0.0, 0.003, 0.0);
        let (_, stretch) = turn_in_a_bore(RevoluteConfig::about_the_tool_axis(), aside, 0.0005);
        eprintln!(
            "3 rad: commanded TCP ≤ {:.1} mm from the start with the hand on the axis, ≤ {:.1} \
             mm swung about the estimated point; bore 3 mm aside: spring stretched {:.1} mm at \
             the end",
            on_axis * 1e3,
            swung * 1e3,
            stretch * 1e3
        );
        // The point follows the deflection round the turn, within millimetres; the general
        // model reads it as the point having moved and walks off twice as far.
        assert!(on_axis < 0.005, "{:.1} mm off the centre", on_axis * 1e3);
        assert!(swung > 0.008, "swung model only {:.1} mm off", swung * 1e3);
        assert!(
            stretch < 0.0015,
            "still {:.1} mm from the bore",
            stretch * 1e3
        );
    }
}
