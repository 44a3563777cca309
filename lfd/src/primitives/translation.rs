//! The translation primitive (paper Sec. V-B): follows a prismatic constraint with the
//! prismatic tracker. Every sampling period it moves compliantly along a direction sampled
//! from the tracker (goal `step_m` ahead, translational stiffness only), then updates the
//! tracker with the motion observed. It ends with **making-contact** after `mce_attempts`
//! samples without an update (the motion is blocked; a blocked sample ends once the hand is at
//! rest against the block, not after its whole period), and with **breaking-contact** when the
//! hand moves more than `bce_m` across the tracked direction within a few samples (the
//! constraint gave way; slow drift while the tracker converges stays under it).
//!
//! The goal moves towards its target at most `speed_m_s`: a translation usually ends by running
//! into a stop (a ledge, the drawer's end), and at 2 cm/s, the speed of the paper's Fig. 8, the
//! compliant controller meets it within the wrench limit. Table I's twist limit (3 cm/s) lands
//! the part past the controller's tolerance; `studio eval --approach-speed 0.03` measures it.

use ec_params::{Gains, Thresholds};
use nalgebra::{Isometry3, Translation3, Vector3};
use serde::{Deserialize, Serialize};

use crate::policy::TransitionEvent;
use crate::primitives::{Observation, Primitive, Step};
use crate::trackers::{PrismaticConfig, PrismaticTracker};

/// How far the goal travels per sample at `speed_m_s`, m: twice the tracker's 3 mm update
/// threshold, so a free motion always updates it.
pub const SAMPLE_TRAVEL_M: f64 = 0.006;

/// Parameters of the translation primitive (defaults: the paper's Table I).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TranslationConfig {
    /// How far ahead of the hand the goal is placed along the sampled direction, m.
    pub step_m: f64,
    /// How fast the goal moves towards the sampled step, m/s.
    pub speed_m_s: f64,
    /// How long each sampled motion runs before the tracker is updated, s (at `speed_m_s`,
    /// 6 mm: twice the tracker's 3 mm update threshold).
    pub sample_period_secs: f64,
    /// Samples without an update that end the primitive with making-contact (`MCE^t`, `MCE^r`).
    pub mce_attempts: usize,
    /// Motion across the tracked direction (over recent samples) that ends it with
    /// breaking-contact, m (`BCE`).
    pub bce_m: f64,
    /// For this long after the start motion across sideways to a contact force does not count
    /// (nor, ever, motion with it): the hand settles from the previous primitive's forces (a
    /// sprung handle let go of springs back), s.
    pub settle_secs: f64,
    pub tracker: PrismaticConfig,
    pub compliance: Gains,
}

impl Default for TranslationConfig {
    fn default() -> Self {
        TranslationConfig {
            step_m: 0.01,
            speed_m_s: 0.02,
            sample_period_secs: SAMPLE_TRAVEL_M / 0.02,
            mce_attempts: Thresholds::TABLE_I.mce_attempts,
            bce_m: Thresholds::TABLE_I.bce_m,
            settle_secs: 1.5,
            tracker: PrismaticConfig::default(),
            compliance: Gains::TABLE_I_TRANSLATION,
        }
    }
}

#[derive(Debug, Clone)]
struct Running {
    tracker: PrismaticTracker,
    sample_started_secs: f64,
    sample_from: Vector3<f64>,
    /// Where the sampled motion aims: `step_m` ahead of the hand at the sample's start.
    target: Isometry3<f64>,
    /// The goal commanded, moving towards `target` at up to `speed_m_s`.
    goal: Isometry3<f64>,
    last_secs: f64,
    started_secs: f64,
    /// Motion across the tracked direction, accumulated over recent samples with the decay of
    /// [`across_decay`] per sample, m.
    across_m: f64,
    /// The direction motion across is measured from: the tracker's estimate, frozen while
    /// motion across accumulates (a quarter of `bce_m` or more) — else the tracker, following
    /// the hand into the new motion, would absorb the very motion that breaks the contact (a
    /// drawer unlatching: 11 mm across in the first sample, 1 mm in the third).
    reference: Vector3<f64>,
    /// Where the hand last moved more than `REST_M` from, and when.
    still_from: Vector3<f64>,
    still_since: f64,
}

/// A sampled motion has been executed before its period is out when its goal has reached its
/// target and the hand has moved less than `REST_M` for `REST_SECS` (blocked: pressing at
/// `F_m`), but not before `MIN_SAMPLE_SECS`. Waiting out the period adds nothing but time
/// pressing: Table I's 30 attempts × 0.3 s kept the puzzle's part on a ledge at 5 N for 9 s,
/// long enough for the hand, free in rotation, to tip it 3° about its off-centre lug. A motion
/// slower than `REST_M / REST_SECS` (3.75 mm/s) could not have made the tracker's 3 mm in a
/// period anyway.
const REST_M: f64 = 0.0003;
const REST_SECS: f64 = 0.08;
const MIN_SAMPLE_SECS: f64 = 0.1;

impl Running {
    fn executed(&self, now_secs: f64) -> bool {
        now_secs - self.sample_started_secs >= MIN_SAMPLE_SECS
            && (self.target.translation.vector - self.goal.translation.vector).norm() < 1e-4
            && now_secs - self.still_since >= REST_SECS
    }
}

/// The least decay per sample of the motion across the tracked direction: the last ~3 samples
/// count (slow drift while the tracker converges stays under a BCE of 0.8 cm).
const ACROSS_DECAY_MIN: f64 = 0.7;

/// The decay per sample of the accumulated motion across: at least [`ACROSS_DECAY_MIN`], more
/// where `bce_m` needs it — a constraint giving way moves the hand across by about one sample's
/// travel ([`SAMPLE_TRAVEL_M`]) per sample, which adds up to `travel / (1 − decay)`; that must
/// reach 1.5 × `bce_m` (Table V's 2 cm of the drawers: 0.8; Table I's 0.8 cm: 0.7).
pub fn across_decay(bce_m: f64) -> f64 {
    (1.0 - SAMPLE_TRAVEL_M / (1.5 * bce_m.max(1e-6))).clamp(ACROSS_DECAY_MIN, 0.95)
}

/// The translation primitive's state.
#[derive(Debug, Clone)]
pub struct TranslationPrimitive {
    config: TranslationConfig,
    initial_direction: Vector3<f64>,
    seed: u64,
    running: Option<Running>,
    ended: Option<TransitionEvent>,
}

impl TranslationPrimitive {
    /// A translation primitive initialised from the fitted line direction.
    pub fn new(config: TranslationConfig, initial_direction: Vector3<f64>, seed: u64) -> Self {
        TranslationPrimitive {
            config,
            initial_direction,
            seed,
            running: None,
            ended: None,
        }
    }

    /// The tracker's current direction estimate, once running.
    pub fn direction_estimate(&self) -> Option<Vector3<f64>> {
        self.running.as_ref().map(|r| r.tracker.estimate())
    }

    fn goal_along(&self, obs: &Observation, u: &Vector3<f64>) -> Isometry3<f64> {
        Translation3::from(u * self.config.step_m) * obs.base_from_ee
    }
}

impl Primitive for TranslationPrimitive {
    fn step(&mut self, obs: &Observation) -> Step {
        let p = obs.base_from_ee.translation.vector;
        if self.running.is_none() {
            let mut tracker =
                PrismaticTracker::new(self.config.tracker, &self.initial_direction, self.seed);
            tracker.predict();
            let u = tracker.sample();
            let target = self.goal_along(obs, &u);
            self.running = Some(Running {
                tracker,
                sample_started_secs: obs.time_secs,
                sample_from: p,
                target,
                goal: Isometry3::from_parts(obs.base_from_ee.translation, target.rotation),
                last_secs: obs.time_secs,
                started_secs: obs.time_secs,
                across_m: 0.0,
                reference: self.initial_direction.normalize(),
                still_from: p,
                still_since: obs.time_secs,
            });
        }
        let period = self.config.sample_period_secs;
        let (mce, bce) = (self.config.mce_attempts, self.config.bce_m);
        let mut next_goal = None;
        if let Some(r) = self.running.as_mut()
            && (p - r.still_from).norm() > REST_M
        {
            r.still_from = p;
            r.still_since = obs.time_secs;
        }
        if let Some(r) = self.running.as_mut()
            && self.ended.is_none()
            && (obs.time_secs - r.sample_started_secs >= period || r.executed(obs.time_secs))
        {
            let m = p - r.sample_from;
            let u = r.reference;
            // A constraint giving way lets the hand move where it was pushing (against the
            // contact force); being pushed along by the environment (a sprung handle
            // returning) is not a contact breaking. While the hand settles from the previous
            // primitive's forces, motion sideways to a contact force does not count: a release
            // moves the hand with the force or sideways to it, and a latch whose next
            // channel opens at once (its pin lifted to the top of the step, the held force
            // already sliding it along the top) must not have that slide go uncounted.
            let settled = obs.time_secs - r.started_secs > self.config.settle_secs;
            let across = m - u * m.dot(&u);
            let f = Vector3::new(obs.wrench_base[0], obs.wrench_base[1], obs.wrench_base[2]);
            let f_across = f - u * f.dot(&u);
            let counted = match f_across.try_normalize(1.0) {
                Some(fa) if f_across.norm() > 1.0 => {
                    let along_push = -across.dot(&fa);
                    let sideways = (across + fa * along_push).norm();
                    along_push.max(0.0) + if settled { sideways } else { 0.0 }
                }
                _ => across.norm(),
            };
            r.across_m = across_decay(bce) * r.across_m + counted;
            r.tracker.update(&m);
            if r.across_m < 0.25 * bce {
                r.reference = r.tracker.estimate();
            }
            if r.across_m > bce {
                self.ended = Some(TransitionEvent::BreakingContact);
            } else if r.tracker.attempts_without_update >= mce {
                self.ended = Some(TransitionEvent::MakingContact);
            } else {
                r.tracker.predict();
                next_goal = Some(r.tracker.sample());
                r.sample_started_secs = obs.time_secs;
                r.sample_from = p;
            }
        }
        if let Some(u) = next_goal {
            let target = self.goal_along(obs, &u);
            if let Some(r) = self.running.as_mut() {
                r.target = target;
            }
        }
        let speed = self.config.speed_m_s;
        if let Some(r) = self.running.as_mut() {
            let dt = (obs.time_secs - r.last_secs).clamp(0.0, 0.1);
            r.last_secs = obs.time_secs;
            let to = r.target.translation.vector - r.goal.translation.vector;
            let max = speed * dt;
            let moved = if to.norm() > max {
                to * (max / to.norm())
            } else {
                to
            };
            r.goal = Isometry3::from_parts(
                Translation3::from(r.goal.translation.vector + moved),
                r.target.rotation,
            );
        }
        Step::toward(
            obs,
            self.running.as_ref().map(|r| r.goal),
            self.config.compliance,
            self.ended,
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::UnitQuaternion;

    /// A hand on a rail along `axis`, `length_m` long: each 10 ms it moves towards the goal's
    /// projection on the rail at up to 3 cm/s (the compliant controller following the
    /// constraint), and stops at the rail's ends.
    fn rail(
        axis: Vector3<f64>,
        length_m: f64,
        mut prim: TranslationPrimitive,
    ) -> (Vec<Option<TransitionEvent>>, f64, TranslationPrimitive) {
        let start =
            Isometry3::from_parts(Translation3::new(0.5, 0.0, 0.3), UnitQuaternion::identity());
        let mut s = 0.0f64;
        let mut events = Vec::new();
        for k in 0..20_000 {
            let pose = Translation3::from(axis * s) * start;
            let obs = Observation {
                time_secs: k as f64 * 0.01,
                base_from_ee: pose,
                wrench_ee: [0.0; 6],
                wrench_base: [0.0; 6],
                gripper_g: 0.0,
            };
            let step = prim.step(&obs);
            events.push(step.event);
            if step.event.is_some() {
                break;
            }
            let want = (step.setpoint.base_from_goal.translation.vector - pose.translation.vector)
                .dot(&axis);
            s = (s + want.clamp(-0.0003, 0.0003)).clamp(0.0, length_m);
        }
        (events, s, prim)
    }

    #[test]
    fn follows_a_rail_twenty_degrees_off_its_fit_and_ends_with_making_contact_at_the_stop() {
        let axis = Vector3::new(-1.0, 0.2, -0.1).normalize();
        let perp = axis.cross(&Vector3::z()).normalize();
        let guess = UnitQuaternion::from_scaled_axis(perp * 20f64.to_radians()) * axis;
        let prim = TranslationPrimitive::new(TranslationConfig::default(), guess, 4);
        let (events, s, prim) = rail(axis, 0.15, prim);
        assert_eq!(
            events.last().copied().flatten(),
            Some(TransitionEvent::MakingContact)
        );
        assert!(s > 0.149, "travelled {s:.3} m of the 0.15 m rail");
        let est = prim.direction_estimate().expect("ran");
        let err = est.dot(&axis).clamp(-1.0, 1.0).acos().to_degrees();
        assert!(err < 5.0, "direction still {err:.1}° off");
    }

    /// When a hand that gives way across the line at `speed` (m/s) after 1 s ends the
    /// primitive with breaking-contact under `bce_m`, s; `None` if not within 10 s.
    fn gives_way(bce_m: f64, speed: f64) -> Option<f64> {
        let config = TranslationConfig {
            settle_secs: 0.0,
            bce_m,
            ..TranslationConfig::default()
        };
        let mut prim = TranslationPrimitive::new(config, Vector3::x(), 1);
        for k in 0..1000 {
            let t = k as f64 * 0.01;
            let p = if t < 1.0 {
                Vector3::new(0.01 * t, 0.0, 0.0)
            } else {
                Vector3::new(0.01, 0.0, -speed * (t - 1.0))
            };
            let obs = Observation {
                time_secs: t,
                base_from_ee: Isometry3::from_parts(
                    Translation3::from(p),
                    UnitQuaternion::identity(),
                ),
                wrench_ee: [0.0; 6],
                wrench_base: [0.0; 6],
                gripper_g: 0.0,
            };
            if let Some(e) = prim.step(&obs).event {
                return (e == TransitionEvent::BreakingContact).then_some(t);
            }
        }
        None
    }

    #[test]
    fn a_motion_across_the_line_ends_with_breaking_contact() {
        // The hand first slides along x, then the constraint gives way and it drops in z.
        let t = gives_way(Thresholds::TABLE_I.bce_m, 0.02).expect("breaking-contact");
        assert!(t > 1.3 && t < 2.0, "at {t}");
    }

    #[test]
    fn table_vs_largest_bce_is_reached_when_the_hand_gives_way_and_drift_is_not() {
        // The drawers' 2 cm: the hand giving way at the 2 cm/s approach speed ends it, though
        // the tracker turns to follow the new motion within two samples (the direction motion
        // across is measured from stays where it was).
        let t = gives_way(0.02, 0.02).expect("breaking-contact under a 2 cm BCE");
        assert!(t < 4.0, "only at {t:.2} s");
        assert!((across_decay(0.008) - 0.7).abs() < 1e-12);
        assert!(gives_way(0.008, 0.02).expect("under Table I's 0.8 cm") < t);
        // Slow drift across (2 mm/s, what a converging tracker shows) ends neither.
        assert_eq!(gives_way(0.02, 0.002), None);
        assert_eq!(gives_way(0.008, 0.002), None);
    }

    /// A primitive started with its settling time, the hand moving along the line and, from
    /// 0.2 s, also across it along `across` at 2 cm/s, the environment's force on the hand `f`:
    /// when it ends with breaking-contact, s.
    fn gives_way_at_once(f: Vector3<f64>, across: Vector3<f64>) -> Option<f64> {
        let config = TranslationConfig {
            bce_m: 0.015,
            ..TranslationConfig::default()
        };
        let mut prim = TranslationPrimitive::new(config, Vector3::x(), 1);
        for k in 0..600 {
            let t = k as f64 * 0.01;
            let p = Vector3::new(0.01 * t, 0.0, 0.0) + across * 0.02 * (t - 0.2).max(0.0);
            let obs = Observation {
                time_secs: t,
                base_from_ee: Isometry3::from_parts(
                    Translation3::from(p),
                    UnitQuaternion::identity(),
                ),
                wrench_ee: [0.0; 6],
                wrench_base: [0.0, f.y, f.z, 0.0, 0.0, 0.0],
                gripper_g: 0.0,
            };
            if let Some(e) = prim.step(&obs).event {
                return (e == TransitionEvent::BreakingContact).then_some(t);
            }
        }
        None
    }

    #[test]
    fn a_constraint_giving_way_at_the_start_counts_while_the_hand_settles_but_a_release_does_not() {
        let settle = TranslationConfig::default().settle_secs;
        let (up, down, side) = (Vector3::z() * 2.0, -Vector3::z(), -Vector3::y());
        // Sideways to a force across (a pressed hand let go): counted only once it has settled,
        // then after some 1.5 BCE of motion.
        let late = gives_way_at_once(up, side).expect("breaking-contact");
        assert!(late > settle + 0.9, "sideways: at {late:.2} s");
        // A latch's next channel open at once: the hand moves down against the friction that
        // pushes it up, or with no force across — counted from the start, so it ends as soon
        // as it would have after settling.
        for f in [up, Vector3::zeros()] {
            let t = gives_way_at_once(f, down).expect("breaking-contact");
            assert!(t < late - 1.0, "{f:?}: only at {t:.2} s");
        }
        // Pushed down by the environment (a sprung handle returning): never.
        assert_eq!(gives_way_at_once(-up, down), None);
    }
}
