//! Rigid-body math in one place: se(3) logarithm and exponential, frame helpers.
//!
//! Twists and exponential coordinates are ordered `[v; ω]` (linear first, then angular), the
//! order of the paper's `V_m` and `F_m` (Table I). Poses are `Isometry3<f64>` named
//! `a_from_b`, so that `p_a = a_from_b * p_b`.

use nalgebra::{Isometry3, Matrix3, Translation3, UnitQuaternion, Vector3, Vector6};

/// Six-vector `[v; ω]` (twist, exponential coordinates) or `[f; τ]` (wrench).
pub type Vec6 = Vector6<f64>;

/// Below this rotation angle (rad) the series forms of V and V⁻¹ are used.
const SMALL_ANGLE_RAD: f64 = 1e-6;

fn skew(w: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -w.z, w.y, w.z, 0.0, -w.x, -w.y, w.x, 0.0)
}

/// Logarithm of a rigid transform: exponential coordinates `[ρ; ω]` with `exp(log(T)) = T`.
///
/// `ω` is the rotation vector (rad); `ρ = V(ω)⁻¹ t` (m), the linear part of the screw.
pub fn se3_log(t: &Isometry3<f64>) -> Vec6 {
    let w = t.rotation.scaled_axis();
    let theta = w.norm();
    let p = t.translation.vector;
    let wx = skew(&w);
    let v_inv = if theta < SMALL_ANGLE_RAD {
        Matrix3::identity() - 0.5 * wx + (1.0 / 12.0) * wx * wx
    } else {
        let half = 0.5 * theta;
        let coef = (1.0 - half * half.cos() / half.sin()) / (theta * theta);
        Matrix3::identity() - 0.5 * wx + coef * wx * wx
    };
    let rho = v_inv * p;
    Vec6::new(rho.x, rho.y, rho.z, w.x, w.y, w.z)
}

/// Exponential map of exponential coordinates `[ρ; ω]` to a rigid transform.
pub fn se3_exp(xi: &Vec6) -> Isometry3<f64> {
    let rho = Vector3::new(xi[0], xi[1], xi[2]);
    let w = Vector3::new(xi[3], xi[4], xi[5]);
    let theta = w.norm();
    let wx = skew(&w);
    let v = if theta < SMALL_ANGLE_RAD {
        Matrix3::identity() + 0.5 * wx + (1.0 / 6.0) * wx * wx
    } else {
        let t2 = theta * theta;
        Matrix3::identity()
            + ((1.0 - theta.cos()) / t2) * wx
            + ((theta - theta.sin()) / (t2 * theta)) * wx * wx
    };
    Isometry3::from_parts(
        Translation3::from(v * rho),
        UnitQuaternion::from_scaled_axis(w),
    )
}

/// Rotation vector (rad, base frame) that turns `from` into `to`: `exp(r) * from = to`.
pub fn rotation_error(to: &UnitQuaternion<f64>, from: &UnitQuaternion<f64>) -> Vector3<f64> {
    (to * from.inverse()).scaled_axis()
}

/// Builds a unit quaternion from MuJoCo's row-major 3×3 rotation matrix.
pub fn quat_from_mj_mat(m: &[f64; 9]) -> UnitQuaternion<f64> {
    let r = Matrix3::new(m[0], m[1], m[2], m[3], m[4], m[5], m[6], m[7], m[8]);
    // MuJoCo's matrices are orthonormal to machine precision: the closed-form conversion is
    // exact here and an order of magnitude cheaper than the iterative `from_matrix`.
    UnitQuaternion::from_rotation_matrix(&nalgebra::Rotation3::from_matrix_unchecked(r))
}

/// Whether every component of a pose is finite and the rotation is a unit quaternion.
pub fn pose_is_finite(p: &Isometry3<f64>) -> bool {
    p.translation.vector.iter().all(|x| x.is_finite())
        && p.rotation.coords.iter().all(|x| x.is_finite())
        && (p.rotation.coords.norm() - 1.0).abs() < 1e-6
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn log_inverts_exp_for_small_and_large_rotations() {
        for xi in [
            Vec6::new(0.1, -0.2, 0.3, 0.0, 0.0, 0.0),
            Vec6::new(0.1, -0.2, 0.3, 1e-8, 0.0, -1e-8),
            Vec6::new(0.01, 0.02, -0.03, 0.4, -0.5, 0.6),
            Vec6::new(-0.3, 0.2, 0.1, 2.0, 1.0, -0.5),
        ] {
            let back = se3_log(&se3_exp(&xi));
            assert!((back - xi).norm() < 1e-9, "{xi:?} -> {back:?}");
        }
    }

    #[test]
    fn exp_of_pure_translation_is_that_translation() {
        let t = se3_exp(&Vec6::new(0.1, 0.2, 0.3, 0.0, 0.0, 0.0));
        assert!((t.translation.vector - Vector3::new(0.1, 0.2, 0.3)).norm() < 1e-12);
        assert!(t.rotation.angle() < 1e-12);
    }

    #[test]
    fn rotation_error_recovers_known_rotation() {
        let a = UnitQuaternion::from_euler_angles(0.1, 0.2, 0.3);
        let r = Vector3::new(0.05, -0.02, 0.1);
        let b = UnitQuaternion::from_scaled_axis(r) * a;
        assert!((rotation_error(&b, &a) - r).norm() < 1e-12);
    }
}
