//! The paper's named parameter profiles (Table V) as the controller applies them.

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::gains::{AXES, Gains, check6};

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
}

const fn with_wrench_limit(name: &'static str, f: f64, hard_f: f64) -> Profile {
    let mut gains = Gains::TABLE_I;
    gains.wrench_limit = [f, f, f, 2.0, 2.0, 2.0];
    Profile {
        name,
        gains,
        translation_stiffness: Gains::TABLE_I_TRANSLATION.stiffness,
        hard_wrench_limit: [hard_f, hard_f, hard_f, 10.0, 10.0, 10.0],
    }
}

/// The paper's profiles: Table I (`default`) and the Table V columns, with the force part of
/// the wrench limit `F_m` that Table V changes.
pub const PROFILES: [Profile; 5] = [
    with_wrench_limit("default", 5.0, 40.0),
    with_wrench_limit("door_locks", 5.0, 40.0),
    with_wrench_limit("coffee_machine", 5.0, 40.0),
    with_wrench_limit("latches", 10.0, 50.0),
    with_wrench_limit("drawers", 25.0, 70.0),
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
    /// Checks the gains and that the hard limit lies above `F_m` on every axis.
    pub fn validate(&self) -> Result<()> {
        self.gains.validate()?;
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
