//! The event thresholds of the EC primitives (paper Table I), per profile changed by Table V.

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};

/// When the primitives' events fire.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Thresholds {
    /// `MCE^p`: the tangential force that ends a plane primitive with making-contact, N.
    pub plane_mce_n: f64,
    /// `MCE^t`, `MCE^r`: sampling attempts without a tracker update that end a translation or
    /// rotation primitive with making-contact.
    pub mce_attempts: usize,
    /// `BCE`: the displacement that ends a primitive with breaking-contact, m.
    pub bce_m: f64,
    /// `r`: the radius of the plane primitive's spiral search, m.
    pub spiral_radius_m: f64,
}

impl Thresholds {
    /// Table I.
    pub const TABLE_I: Thresholds = Thresholds {
        plane_mce_n: 5.0,
        mce_attempts: 30,
        bce_m: 0.008,
        spiral_radius_m: 0.03,
    };

    /// Table I with Table V's `MCE^p` and `BCE` of a column.
    pub const fn table_v(plane_mce_n: f64, bce_m: f64) -> Thresholds {
        Thresholds {
            plane_mce_n,
            bce_m,
            ..Thresholds::TABLE_I
        }
    }
}

impl Thresholds {
    /// Checks every threshold is a positive, finite number, naming the first that is not.
    pub fn validate(&self) -> Result<()> {
        let positive = [
            ("plane_mce_n", self.plane_mce_n),
            ("bce_m", self.bce_m),
            ("spiral_radius_m", self.spiral_radius_m),
        ];
        for (name, v) in positive {
            if !(v.is_finite() && v > 0.0) {
                return Err(Error::InvalidParameter {
                    name: name.into(),
                    value: v.to_string(),
                    reason: "must be a positive number",
                });
            }
        }
        if self.mce_attempts == 0 {
            return Err(Error::InvalidParameter {
                name: "mce_attempts".into(),
                value: "0".into(),
                reason: "must be at least 1",
            });
        }
        Ok(())
    }
}

impl Default for Thresholds {
    fn default() -> Self {
        Thresholds::TABLE_I
    }
}
