//! Gains and limits of the Cartesian compliant controller (paper Sec. V-G, Table I).

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};

/// Names of the six axes of a gain vector, for messages.
pub const AXES: [&str; 6] = ["x", "y", "z", "rx", "ry", "rz"];

/// Gains and limits of the Cartesian compliant controller: what a primitive asks for and what
/// the controller applies.
///
/// Six-vectors are `[x y z rx ry rz]` in the end-effector frame: N/m and N·m/rad for
/// stiffness, N·s/m and N·m·s/rad for damping, m/s and rad/s for the twist limit, N and N·m for
/// the wrench limit.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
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

    /// Table I with `K_p,trans`, the translation primitive's stiffness: translational only.
    pub const TABLE_I_TRANSLATION: Gains = Gains {
        stiffness: [500.0, 500.0, 500.0, 0.0, 0.0, 0.0],
        ..Gains::TABLE_I
    };

    /// The largest gains and limits a setpoint may ask for: five times Table I's stiffness,
    /// twenty times its damping, the Panda's Cartesian speed limits (1.7 m/s, 2.5 rad/s) and
    /// twenty times its wrench limit. Beyond them a setpoint is a mistake, not a choice.
    pub const MAX: Gains = Gains {
        stiffness: [5000.0, 5000.0, 5000.0, 1000.0, 1000.0, 1000.0],
        damping: [200.0, 200.0, 200.0, 100.0, 100.0, 100.0],
        twist_limit: [1.7, 1.7, 1.7, 2.5, 2.5, 2.5],
        wrench_limit: [100.0, 100.0, 100.0, 40.0, 40.0, 40.0],
    };

    /// Checks every entry: finite, stiffness/damping ≥ 0, limits > 0, none above
    /// [`Gains::MAX`]. Names the first bad one.
    pub fn validate(&self) -> Result<()> {
        let m = &Gains::MAX;
        check6("stiffness", &self.stiffness, false)?;
        check_max("stiffness", &self.stiffness, &m.stiffness)?;
        check6("damping", &self.damping, false)?;
        check_max("damping", &self.damping, &m.damping)?;
        check6("twist_limit", &self.twist_limit, true)?;
        check_max("twist_limit", &self.twist_limit, &m.twist_limit)?;
        check6("wrench_limit", &self.wrench_limit, true)?;
        check_max("wrench_limit", &self.wrench_limit, &m.wrench_limit)?;
        Ok(())
    }
}

impl Default for Gains {
    fn default() -> Self {
        Gains::TABLE_I
    }
}

/// Checks a six-vector: finite, and non-negative (or, with `strictly_positive`, positive).
pub(crate) fn check6(name: &str, v: &[f64; 6], strictly_positive: bool) -> Result<()> {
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

/// Checks a six-vector against its largest sane values.
fn check_max(name: &str, v: &[f64; 6], max: &[f64; 6]) -> Result<()> {
    for i in 0..6 {
        if v[i] > max[i] {
            return Err(Error::InvalidParameter {
                name: format!("{name}.{}", AXES[i]),
                value: v[i].to_string(),
                reason: "is above the largest sane value (Gains::MAX)",
            });
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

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

    #[test]
    fn a_damping_of_1e12_is_refused_naming_the_axis() {
        let mut g = Gains::TABLE_I;
        g.damping[1] = 1e12;
        let e = g.validate().unwrap_err().to_string();
        assert!(e.contains("damping.y") && e.contains("largest sane"), "{e}");
        assert!(Gains::MAX.validate().is_ok());
    }

    #[test]
    fn the_translation_gains_differ_from_table_i_only_in_stiffness() {
        let t = Gains::TABLE_I_TRANSLATION;
        assert_eq!(t.stiffness, [500.0, 500.0, 500.0, 0.0, 0.0, 0.0]);
        assert_eq!(
            (t.damping, t.twist_limit, t.wrench_limit),
            (
                Gains::TABLE_I.damping,
                Gains::TABLE_I.twist_limit,
                Gains::TABLE_I.wrench_limit
            )
        );
    }
}
