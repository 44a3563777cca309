//! The paper's named parameter profiles (Table V) as the controller applies them.

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::gains::{AXES, Gains, check6};
use crate::thresholds::Thresholds;

/// A named parameter profile: default gains, the translation primitive's stiffness and the
/// safety supervisor's hard wrench limit.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Profile {
    /// Profile name as used in task files and on the command line.
    pub name: &'static str,
    /// Gains for every primitive but translation.
    pub gains: Gains,
    /// Stiffness of the translation primitive (`K_p,trans`), EE frame.
    pub translation_stiffness: [f64; 6],
    /// Hard wrench limit of the safety supervisor, N and N·m, EE frame: above `F_m`, like
    /// Franka's collision reflexes.
    pub hard_wrench_limit: [f64; 6],
    /// When the primitives' events fire (`MCE^p`, `MCE^t/r`, `BCE`, the spiral's radius).
    pub thresholds: Thresholds,
    /// The speed expected contacts are approached at (the funnel, the held force, the
    /// translation), m/s — ours, not the paper's: Fig. 8's 2 cm/s meets a contact within
    /// `F_m` where the part is heavy or the surface gives a little; a light key on a hard lock
    /// face answers 2 cm/s with 1.5 `F_m`, 1 cm/s with under 1.3.
    pub approach_speed_m_s: f64,
}

/// The supervisor's hard torque limit in every profile, N·m (not the paper's: a collision
/// reflex above Table I's 2 N·m).
const HARD_TORQUE_LIMIT_NM: f64 = 10.0;

/// Table I with a column of Table V: the force part of the wrench limit `F_m`, `MCE^p` and
/// `BCE`; the supervisor's hard limit above that `F_m`; and the approach speed.
const fn column(
    name: &'static str,
    f_m: f64,
    plane_mce_n: f64,
    bce_m: f64,
    hard_f: f64,
    approach_speed_m_s: f64,
) -> Profile {
    let mut gains = Gains::TABLE_I;
    let t = Gains::TABLE_I.wrench_limit[3];
    gains.wrench_limit = [f_m, f_m, f_m, t, t, t];
    let hard_t = HARD_TORQUE_LIMIT_NM;
    Profile {
        name,
        gains,
        translation_stiffness: Gains::TABLE_I_TRANSLATION.stiffness,
        hard_wrench_limit: [hard_f, hard_f, hard_f, hard_t, hard_t, hard_t],
        thresholds: Thresholds::table_v(plane_mce_n, bce_m),
        approach_speed_m_s,
    }
}

/// The paper's profiles: Table I (`default`) and the Table V columns; and `one_leg`, ours:
/// Table I's parameters (the paper lists none changed for FurnitureBench) with the door locks'
/// approach speed — a 13 cm leg held at its top meets the board at 2 cm/s with 1.4 `F_m`;
/// and `fmb`, ours as well, the same for the FMB insertion (a peg held 4.4 cm above its bottom
/// meets the board at 2 cm/s with 1.45 `F_m`). The coffee machine's approach speed is the door
/// locks' too: a light portafilter held 6.5 cm from its lug meets the steel lip at 2 cm/s with
/// up to 1.7 `F_m`.
pub const PROFILES: [Profile; 7] = [
    column("default", 5.0, 5.0, 0.008, 40.0, 0.02),
    column("door_locks", 5.0, 5.0, 0.007, 40.0, 0.01),
    column("coffee_machine", 5.0, 8.0, 0.008, 40.0, 0.01),
    column("latches", 10.0, 5.0, 0.015, 50.0, 0.02),
    column("drawers", 25.0, 5.0, 0.02, 70.0, 0.02),
    column("one_leg", 5.0, 5.0, 0.008, 40.0, 0.01),
    column("fmb", 5.0, 5.0, 0.008, 40.0, 0.01),
];

/// Looks a profile up by name; the error lists the known names.
pub fn profile(name: &str) -> Result<&'static Profile> {
    PROFILES
        .iter()
        .find(|p| p.name == name)
        .ok_or_else(|| Error::UnknownProfile {
            name: name.to_string(),
            known: PROFILES
                .iter()
                .map(|p| p.name)
                .collect::<Vec<_>>()
                .join(", "),
        })
}

impl Profile {
    /// Checks the gains, the thresholds, and that the hard limit lies above `F_m` on every
    /// axis.
    pub fn validate(&self) -> Result<()> {
        self.gains.validate()?;
        self.thresholds.validate()?;
        check6("translation_stiffness", &self.translation_stiffness, false)?;
        check6("hard_wrench_limit", &self.hard_wrench_limit, true)?;
        for i in 0..6 {
            if self.hard_wrench_limit[i] <= self.gains.wrench_limit[i] {
                return Err(Error::InvalidParameter {
                    name: format!("hard_wrench_limit.{}", AXES[i]),
                    value: self.hard_wrench_limit[i].to_string(),
                    reason: "must be above the controller's wrench limit F_m",
                });
            }
        }
        Ok(())
    }

    /// The translation primitive's gains under this profile: the profile's, with
    /// `translation_stiffness`.
    pub fn translation_gains(&self) -> Gains {
        Gains {
            stiffness: self.translation_stiffness,
            ..self.gains
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_profile_is_valid_and_found_by_name() {
        for p in &PROFILES {
            p.validate().expect("built-in profiles are valid");
            assert_eq!(profile(p.name).map(|q| q.name).ok(), Some(p.name));
        }
        assert_eq!(
            profile("drawers").map(|p| p.gains.wrench_limit[0]).ok(),
            Some(25.0)
        );
    }

    #[test]
    fn the_profiles_carry_table_v() {
        let t = |name: &str| profile(name).expect("a built-in profile").thresholds;
        assert_eq!(t("default"), Thresholds::TABLE_I);
        assert_eq!(
            (t("door_locks").plane_mce_n, t("door_locks").bce_m),
            (5.0, 0.007)
        );
        assert_eq!(
            (t("coffee_machine").plane_mce_n, t("coffee_machine").bce_m),
            (8.0, 0.008)
        );
        assert_eq!((t("latches").plane_mce_n, t("latches").bce_m), (5.0, 0.015));
        assert_eq!((t("drawers").plane_mce_n, t("drawers").bce_m), (5.0, 0.02));
        // Ours: the door locks' light key on a hard face is approached at half Fig. 8's speed.
        assert_eq!(profile("door_locks").unwrap().approach_speed_m_s, 0.01);
        assert_eq!(profile("default").unwrap().approach_speed_m_s, 0.02);
        // Ours too: the one-leg is Table I but for that approach speed.
        let (one_leg, default) = (profile("one_leg").unwrap(), profile("default").unwrap());
        assert_eq!(one_leg.approach_speed_m_s, 0.01);
        assert_eq!(
            (one_leg.gains, one_leg.thresholds),
            (default.gains, default.thresholds)
        );
        for p in &PROFILES {
            assert_eq!(p.thresholds.mce_attempts, 30, "{}", p.name);
            assert_eq!(p.thresholds.spiral_radius_m, 0.03, "{}", p.name);
        }
    }

    #[test]
    fn unknown_profile_lists_the_known_ones() {
        let e = profile("doors").unwrap_err().to_string();
        assert!(
            e.contains("'doors'") && e.contains("drawers") && e.contains("default"),
            "{e}"
        );
    }

    #[test]
    fn a_hard_limit_below_the_wrench_limit_is_refused() {
        let mut p = *profile("default").expect("a built-in profile");
        p.hard_wrench_limit[1] = 4.0;
        let e = p.validate().unwrap_err().to_string();
        assert!(e.contains("hard_wrench_limit.y"), "{e}");
    }
}
