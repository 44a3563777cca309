//! Constraint fitting recovers known plane normals, line directions and revolute axes within 1°
//! and 2 mm under 1 mm position noise.

use lfd::fitting::{angular_displacement_rad, fit_line, fit_plane, fit_revolute};
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};

struct Noise(lfd::synthetic::Noise);
impl Noise {
    fn vec(&mut self, sigma: f64) -> Vector3<f64> {
        Vector3::new(self.0.gauss(), self.0.gauss(), self.0.gauss()) * sigma
    }
}

fn angle_deg(a: [f64; 3], b: Vector3<f64>) -> f64 {
    Vector3::new(a[0], a[1], a[2])
        .normalize()
        .dot(&b.normalize())
        .clamp(-1.0, 1.0)
        .acos()
        .to_degrees()
}

const NOISE_M: f64 = 0.001;

#[test]
fn plane_normals_within_one_degree() {
    let mut rng = Noise(lfd::synthetic::Noise::new(11));
    for (i, n) in [
        Vector3::new(0.0, 0.0, 1.0),
        Vector3::new(0.3, -0.2, 0.9),
        Vector3::new(1.0, 0.2, 0.1),
    ]
    .iter()
    .enumerate()
    {
        let n = n.normalize();
        let u = n.cross(&Vector3::new(0.3, 0.7, 0.1)).normalize();
        let v = n.cross(&u);
        let c = Vector3::new(0.5, 0.1, 0.2);
        // A spiral-ish sweep over a 10 cm patch, as a sliding motion would cover.
        let pts: Vec<[f64; 3]> = (0..2000)
            .map(|k| {
                let t = k as f64 / 2000.0;
                let p = c + u * (0.1 * t - 0.05) + v * 0.05 * (12.0 * t).sin() + rng.vec(NOISE_M);
                [p.x, p.y, p.z]
            })
            .collect();
        let f = fit_plane(&pts).expect("fits");
        let err = angle_deg(f.normal, n).min(angle_deg(f.normal, -n));
        assert!(err < 1.0, "plane {i}: normal off by {err:.3}°");
        let off = (Vector3::from(f.point_m) - c).dot(&n).abs();
        assert!(off < 0.002, "plane {i}: {off:.4} m off the true plane");
        assert!(
            (f.residual_m - NOISE_M).abs() < 0.0005,
            "residual {:.5}",
            f.residual_m
        );
    }
}

#[test]
fn line_directions_within_one_degree_pointing_along_the_motion() {
    let mut rng = Noise(lfd::synthetic::Noise::new(12));
    for d in [
        Vector3::new(0.0, 0.0, -1.0),
        Vector3::new(-1.0, 0.1, 0.05),
        Vector3::new(0.4, 0.4, -0.8),
    ] {
        let d = d.normalize();
        let c = Vector3::new(0.4, -0.1, 0.3);
        let pts: Vec<[f64; 3]> = (0..1500)
            .map(|k| {
                let p = c + d * (0.06 * k as f64 / 1500.0) + rng.vec(NOISE_M);
                [p.x, p.y, p.z]
            })
            .collect();
        let f = fit_line(&pts).expect("fits");
        let err = angle_deg(f.direction, d);
        assert!(err < 1.0, "direction off by {err:.3}°");
        let p = Vector3::from(f.point_m) - c;
        let off = (p - d * p.dot(&d)).norm();
        assert!(off < 0.002, "{off:.4} m off the line");
    }
}

#[test]
fn revolute_axes_within_one_degree_and_two_millimetres() {
    let mut rng = Noise(lfd::synthetic::Noise::new(13));
    // A handle turning about a horizontal axis 10 cm from the grasp; a key turning about the
    // hand's own axis; a door-like axis off to the side.
    let cases = [
        (
            Vector3::new(0.0, 1.0, 0.0),
            Vector3::new(0.5, 0.0, 0.3),
            Vector3::new(0.1, 0.0, 0.0),
            0.6,
        ),
        (
            Vector3::new(0.0, 0.0, 1.0),
            Vector3::new(0.45, 0.05, 0.2),
            Vector3::new(0.0, 0.0, 0.0),
            1.6,
        ),
        (
            Vector3::new(0.2, 0.1, 1.0),
            Vector3::new(0.6, -0.2, 0.4),
            Vector3::new(-0.2, 0.15, 0.0),
            0.8,
        ),
    ];
    for (i, (axis, center, lever, angle)) in cases.iter().enumerate() {
        let axis = axis.normalize();
        let start = Isometry3::from_parts(
            Translation3::from(center + lever),
            UnitQuaternion::from_euler_angles(3.1, 0.1, 0.3),
        );
        let poses: Vec<Isometry3<f64>> = (0..1000)
            .map(|k| {
                let q = angle * k as f64 / 1000.0;
                let r = UnitQuaternion::from_scaled_axis(axis * q);
                let p = center + r * (start.translation.vector - center) + rng.vec(NOISE_M);
                let jitter = UnitQuaternion::from_scaled_axis(rng.vec(0.002));
                Isometry3::from_parts(Translation3::from(p), jitter * r * start.rotation)
            })
            .collect();
        let f = fit_revolute(&poses).expect("fits");
        let err = angle_deg(f.axis, axis);
        assert!(err < 1.0, "case {i}: axis off by {err:.3}°");
        let d = Vector3::from(f.point_m) - center;
        let off = (d - axis * d.dot(&axis)).norm();
        assert!(off < 0.002, "case {i}: point {off:.4} m off the axis");
        assert!(
            (f.angle_rad - angle).abs() < 0.02,
            "case {i}: angle {:.3}",
            f.angle_rad
        );
        let rots: Vec<_> = poses.iter().map(|p| p.rotation).collect();
        assert!((angular_displacement_rad(&rots) - angle).abs() < 0.02);
    }
}

#[test]
fn too_little_data_gives_no_model() {
    assert!(fit_plane(&[[0.0; 3], [1.0, 0.0, 0.0]]).is_none());
    assert!(fit_line(&[[0.0; 3]]).is_none());
    assert!(fit_line(&[[0.0; 3], [0.0; 3], [0.0; 3]]).is_none());
    let still = vec![Isometry3::identity(); 10];
    assert!(fit_revolute(&still).is_none());
}
