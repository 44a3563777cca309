//! Geometry shared across the teaching core, written once: spherical coordinates of a
//! direction, the pose reached by turning about an axis, angles between orientations and
//! between directions, a direction across another.
//!
//! Poses are `Isometry3<f64>` named `a_from_b`, so that `p_a = a_from_b * p_b`.

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};

/// Unit vector of spherical coordinates (θ from +z, φ about +z from +x).
pub fn direction(theta: f64, phi: f64) -> Vector3<f64> {
    Vector3::new(
        theta.sin() * phi.cos(),
        theta.sin() * phi.sin(),
        theta.cos(),
    )
}

/// Spherical coordinates `(θ, φ)` of a vector (θ from +z, φ about +z from +x).
pub fn spherical(u: &Vector3<f64>) -> (f64, f64) {
    let u = u.normalize();
    (u.z.clamp(-1.0, 1.0).acos(), u.y.atan2(u.x))
}

/// The pose reached by turning `base_from_init` by `q` rad about the axis through `point`
/// (base frame, m) along `axis` (base frame; normalised here).
pub fn turned(
    base_from_init: &Isometry3<f64>,
    axis: &Vector3<f64>,
    point: &Vector3<f64>,
    q: f64,
) -> Isometry3<f64> {
    let r = UnitQuaternion::from_scaled_axis(axis.normalize() * q);
    Translation3::from(*point) * r * Translation3::from(-*point) * base_from_init
}

/// Angle between two orientations, rad. Below 0.028 rad (`|⟨a, b⟩| > 0.9999`) it is
/// `2·sqrt(1 − d²) = 2 sin(θ/2)`, whose relative error θ²/24 stays under 4e-5 there, and saves a
/// transcendental call per waypoint.
pub fn angle_between(a: &UnitQuaternion<f64>, b: &UnitQuaternion<f64>) -> f64 {
    let d = a.coords.dot(&b.coords).abs().min(1.0);
    if d > 0.9999 {
        2.0 * (1.0 - d * d).sqrt()
    } else {
        2.0 * d.acos()
    }
}

/// Angle between two directions, rad (neither needs to be of unit length).
#[cfg(test)]
pub fn direction_angle_rad(a: &Vector3<f64>, b: &Vector3<f64>) -> f64 {
    a.normalize().dot(&b.normalize()).clamp(-1.0, 1.0).acos()
}

/// A unit vector across `u`: `u × a` for the base axis `a` least aligned with it.
pub fn across(u: &Vector3<f64>) -> Vector3<f64> {
    let a = [Vector3::x(), Vector3::y(), Vector3::z()]
        .into_iter()
        .min_by(|a, b| u.dot(a).abs().total_cmp(&u.dot(b).abs()))
        .unwrap_or_else(Vector3::x);
    u.cross(&a).normalize()
}

/// `v` as a unit vector.
pub fn unit(v: [f64; 3]) -> Vector3<f64> {
    Vector3::from(v).normalize()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spherical_coordinates_round_trip() {
        for v in [
            Vector3::new(0.3, -0.2, 0.9),
            Vector3::new(-1.0, 0.0, 0.0),
            Vector3::new(0.0, 0.5, -0.5),
        ] {
            let (t, p) = spherical(&v);
            assert!((direction(t, p) - v.normalize()).norm() < 1e-12, "{v:?}");
        }
    }

    #[test]
    fn a_quarter_turn_about_a_vertical_axis_moves_the_point_around_it() {
        let start = Isometry3::translation(1.0, 0.0, 0.0);
        let p = turned(
            &start,
            &Vector3::z(),
            &Vector3::zeros(),
            std::f64::consts::FRAC_PI_2,
        );
        assert!((p.translation.vector - Vector3::new(0.0, 1.0, 0.0)).norm() < 1e-12);
        assert!((p.rotation.angle() - std::f64::consts::FRAC_PI_2).abs() < 1e-12);
    }

    #[test]
    fn angles_between_orientations_and_directions() {
        let a = UnitQuaternion::from_euler_angles(0.1, 0.2, 0.3);
        for rad in [1e-4, 0.02, 0.5, 2.0] {
            let b = UnitQuaternion::from_scaled_axis(Vector3::new(0.0, rad, 0.0)) * a;
            let err = (angle_between(&a, &b) - rad).abs() / rad;
            assert!(err < 4e-5, "{rad}: relative error {err:e}");
        }
        let d = direction_angle_rad(&Vector3::x(), &Vector3::new(1.0, 1.0, 0.0));
        assert!((d - std::f64::consts::FRAC_PI_4).abs() < 1e-12);
        let u = Vector3::new(0.2, 0.1, 0.97);
        assert!(across(&u).dot(&u).abs() < 1e-12);
    }
}
