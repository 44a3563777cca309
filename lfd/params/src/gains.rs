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
