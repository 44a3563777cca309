//! The executor's parameters: the primitives' configurations, the funnels, the held force,
//! node timeouts and the grasp check.

use ec_params::Profile;
use serde::{Deserialize, Serialize};

use crate::primitives::{
    FreeSpaceConfig, PlaneConfig, RotationConfig, SAMPLE_TRAVEL_M, TranslationConfig,
};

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
    /// A free-space node that expects making-contact replays its trajectory only up to this
    /// far short of its end along the next EC's direction, m: the demonstration's segment ends
    /// at the contact, and met at the replay's speed a stiff surface answers with a force spike
    /// (twice the wrench limit on the door locks); the funnel makes it at the approach speed.
    /// 0 replays it to the end.
    pub contact_standoff_m: f64,
    /// Force kept along the next EC's direction while breaking-contact is expected: this
    /// fraction of the primitive's wrench limit, but at least `hold_min_n` (Table I: 3 N; the
    /// drawers profile's 25 N: 5 N).
    pub hold_fraction: f64,
    pub hold_min_n: f64,
    /// The longest a node may run, s: longer than a plane's whole search (its replay, its
    /// servo, and the spiral — Table I's spans π r² / (pitch · v) = 71 s), so that a plane
    /// that finds nothing ends with no-contact, an event a correction can be taken on.
    pub node_timeout_secs: f64,
    /// The grasp is lost when the opening falls below this fraction of the grasped width.
    pub lost_grasp_fraction: f64,
    /// How far the hand backs off along the tool axis after letting go at the end, m.
    pub release_retreat_m: f64,
    /// Seed of the trackers' sampling.
    pub seed: u64,
}

impl ExecutorConfig {
    /// The force held along the next EC's direction while breaking-contact is expected, under
    /// a wrench limit of `limit_n`, N: `hold_fraction` of it, at least `hold_min_n`, at most it.
    pub fn hold_n(&self, limit_n: f64) -> f64 {
        (self.hold_fraction * limit_n)
            .max(self.hold_min_n)
            .min(limit_n)
    }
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
            contact_standoff_m: 0.005,
            hold_fraction: 0.2,
            hold_min_n: 3.0,
            node_timeout_secs: 120.0,
            lost_grasp_fraction: 0.5,
            release_retreat_m: 0.03,
            seed: 0,
        }
    }
}

impl ExecutorConfig {
    /// The executor under a parameter profile: every primitive with the profile's gains (the
    /// translation primitive with its `K_p,trans`) and its event thresholds (Table I, or the
    /// profile's Table V column: the plane's `MCE^p`, every primitive's `BCE`, the attempts
    /// `MCE^t`/`MCE^r`, the spiral's radius) and its approach speed, the trackers seeded
    /// with `seed`.
    pub fn for_profile(profile: &Profile, seed: u64) -> Self {
        let mut c = ExecutorConfig::default();
        c.free_space.compliance = profile.gains;
        c.plane.compliance = profile.gains;
        c.rotation.compliance = profile.gains;
        c.translation.compliance = profile.translation_gains();
        let t = profile.thresholds;
        c.plane.mce_tangential_n = t.plane_mce_n;
        c.plane.bce_m = t.bce_m;
        c.plane.spiral_radius_m = t.spiral_radius_m;
        c.translation.bce_m = t.bce_m;
        c.translation.mce_attempts = t.mce_attempts;
        c.rotation.bce_m = t.bce_m;
        c.rotation.mce_attempts = t.mce_attempts;
        // The translation primitive's goal runs ahead by F_m / K: it pushes along the
        // constraint with up to the wrench limit (Table I: 5 N / 500 N/m = 1 cm).
        let k = profile.translation_stiffness[0].max(1.0);
        c.translation.step_m = profile.gains.wrench_limit[0] / k;
        c.seed = seed;
        c.with_approach_speed(profile.approach_speed_m_s)
    }

    /// The speed at which expected contacts are approached (funnel, held force, translation),
    /// with the translation's sampling period keeping [`SAMPLE_TRAVEL_M`] of travel per
    /// sample. The default, Fig. 8's 2 cm/s, is slow enough for the controller to meet most
    /// contacts within the wrench limit (a profile says its own: the door locks' 1 cm/s);
    /// `studio eval --approach-speed 0.03` measures Table I's twist limit instead.
    pub fn with_approach_speed(mut self, speed_m_s: f64) -> Self {
        let speed = speed_m_s.max(1e-3);
        self.approach_speed_m_s = speed;
        self.translation.speed_m_s = speed;
        self.translation.sample_period_secs = SAMPLE_TRAVEL_M / speed;
        self
    }
}
