//! Controller parameters, their validation, and the paper's named profiles.
//!
//! Defaults are the paper's Table I; the named profiles change what its Table V changes for the
//! controller (the wrench limit `F_m`). The event thresholds of Table V (MCE, BCE) belong to the
//! EC primitives in `lfd` and live there under the same profile names.

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};

/// Control period of the 1 kHz loop, seconds (the paper's Δt).
pub const CONTROL_PERIOD_SECS: f64 = 0.001;

/// Gains and limits of the Cartesian compliant controller (paper Sec. V-G, Table I).
///
/// Six-vectors are `[x y z rx ry rz]` in the end-effector frame: N/m and N·m/rad for
/// stiffness, N·s/m and N·m·s/rad for damping, m/s and rad/s for the twist limit, N and N·m for
/// the wrench limit.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Gains {
    /// Stiffness `K_p` (diagonal), EE frame.
    pub stiffness: [f64; 6],
    /// Damping `K_d` (diagonal), EE frame.
    pub damping: [f64; 6],
    /// Element-wise twist limit `V_m` of the goal interpolation (Eq. 1).
    pub twist_limit: [f64; 6],
    /// Element-wise wrench limit `F_m` of the wrench-limited scaling (Eqs. 2–3).
    pub wrench_limit: [f64; 6],
}

impl Gains {
    /// Table I: `K_p` for all primitives but translation, `K_d`, `V_m`, `F_m`.
    pub const TABLE_I: Gains = Gains {
        stiffness: [1000.0, 1000.0, 1000.0, 200.0, 200.0, 200.0],
        damping: [10.0, 10.0, 10.0, 5.0, 5.0, 5.0],
        twist_limit: [0.03, 0.03, 0.03, 0.3, 0.3, 0.3],
        wrench_limit: [5.0, 5.0, 5.0, 2.0, 2.0, 2.0],
    };

    /// Table I stiffness of the translation primitive, `K_p,trans`: translational only.
    pub const TABLE_I_TRANSLATION_STIFFNESS: [f64; 6] = [500.0, 500.0, 500.0, 0.0, 0.0, 0.0];

    /// Checks every entry: finite, stiffness/damping ≥ 0, limits > 0. Names the first bad one.
    pub fn validate(&self) -> Result<()> {
        check6("stiffness", &self.stiffness, false)?;
        check6("damping", &self.damping, false)?;
        check6("twist_limit", &self.twist_limit, true)?;
        check6("wrench_limit", &self.wrench_limit, true)?;
        Ok(())
    }
}

impl Default for Gains {
    fn default() -> Self {
        Gains::TABLE_I
    }
}

const AXES: [&str; 6] = ["x", "y", "z", "rx", "ry", "rz"];

fn check6(name: &str, v: &[f64; 6], strictly_positive: bool) -> Result<()> {
    for (i, x) in v.iter().enumerate() {
        let bad = if !x.is_finite() {
            Some("must be a finite number")
        } else if strictly_positive && *x <= 0.0 {
            Some("must be greater than zero")
        } else if *x < 0.0 {
            Some("must not be negative")
        } else {
            None
        };
        if let Some(reason) = bad {
            return Err(Error::InvalidParameter {
                name: format!("{name}.{}", AXES[i]),
                value: x.to_string(),
                reason,
            });
        }
    }
    Ok(())
}

/// A named controller parameter profile: default gains and the supervisor's hard wrench limit.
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
        translation_stiffness: Gains::TABLE_I_TRANSLATION_STIFFNESS,
        hard_wrench_limit: [hard_f, hard_f, hard_f, 10.0, 10.0, 10.0],
    }
}

/// The paper's profiles: Table I (`default`) and the Table V columns.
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
    fn bad_gains_name_the_parameter() {
        let mut g = Gains::TABLE_I;
        g.stiffness[4] = -1.0;
        assert!(
            g.validate()
                .unwrap_err()
                .to_string()
                .contains("stiffness.ry")
        );
        let mut g = Gains::TABLE_I;
        g.damping[0] = f64::NAN;
        assert!(g.validate().unwrap_err().to_string().contains("damping.x"));
        let mut g = Gains::TABLE_I;
        g.wrench_limit[2] = 0.0;
        assert!(
            g.validate()
                .unwrap_err()
                .to_string()
                .contains("wrench_limit.z")
        );
    }
}
