//! The revolute joint tracker of the rotation primitive (paper Sec. V-B): an Extended Kalman
//! Filter over the screw parameters — axis direction `û` (as spherical `(θ, φ)`), a point `p`
//! on the axis, the rotation `q` and its rate `q̇` — after Martín-Martín & Brock's coupled
//! estimator.
//!
//! Each step: **predict** `q ← q + q̇·Δt` and inject process noise; **sample** an axis from the
//! belief to command the next pose `T = Rot(û, p, q) · T_init`; **update** from the observed
//! pose only once the hand has moved more than 1 cm or turned more than 2° since the last
//! update (otherwise skip, so uncertainty grows and the samples explore). The measurement is
//! the observed rotation vector of `R_obs R_initᵀ` and the observed position; its model is
//! `h(x) = [q·û ; p + R(q·û)(p_init − p)]`, linearised numerically. For a turn of the grasped
//! part about its own axis (`hand_on_axis`) the TCP is on the axis: its position is `p`, and
//! the command holds it there.

use nalgebra::{Isometry3, SMatrix, SVector, Translation3, UnitQuaternion, Vector3};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::geometry::{direction, spherical, turned};
use crate::random::gauss;

type State = SVector<f64, 7>;
type Cov = SMatrix<f64, 7, 7>;
type Meas = SVector<f64, 6>;

/// Parameters of the revolute tracker.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RevoluteConfig {
    /// Initial standard deviation of θ and φ, rad.
    pub axis_sigma_rad: f64,
    /// Initial standard deviation of the axis point, m.
    pub point_sigma_m: f64,
    /// Process noise per step: axis (rad), point (m), angle (rad), rate (rad/s).
    pub process_axis_rad: f64,
    pub process_point_m: f64,
    pub process_angle_rad: f64,
    pub process_rate_rad_s: f64,
    /// Measurement noise: rotation (rad) and position (m).
    pub measurement_rotation_rad: f64,
    pub measurement_position_m: f64,
    /// Update only past this much motion since the last update (paper: 1 cm or 2°).
    pub update_min_motion_m: f64,
    pub update_min_angle_rad: f64,
    /// The hand is on the axis (a turn of the grasped part about its own axis): the point is
    /// where the TCP is, measured as the observed TCP, and the commanded pose keeps the TCP at
    /// the point while it turns. The general model — the TCP swung about a point — is
    /// ill-conditioned there: with the TCP a millimetre from the axis, a 0.5 mm deflection a
    /// few degrees into the turn reads as the point having moved by centimetres, and turning
    /// about the moved point walks the hand off the bore's centre by twice that at 180°.
    pub hand_on_axis: bool,
}

impl Default for RevoluteConfig {
    fn default() -> Self {
        RevoluteConfig {
            axis_sigma_rad: 0.4,
            point_sigma_m: 0.15,
            process_axis_rad: 0.005,
            process_point_m: 0.002,
            process_angle_rad: 0.002,
            process_rate_rad_s: 0.05,
            measurement_rotation_rad: 0.03,
            measurement_position_m: 0.002,
            update_min_motion_m: 0.01,
            update_min_angle_rad: 2f64.to_radians(),
            hand_on_axis: false,
        }
    }
}

impl RevoluteConfig {
    /// The belief for a turn of the grasped part about its own axis: the point within a
    /// centimetre of the TCP (the fingers centre the part), the direction within 3° of the
    /// tool's z (the part's tilt in the grasp); the point and the direction drift by 0.5 mm and
    /// 0.1° per step rather than 2 mm and 0.3°. The default's wide belief (23°, 15 cm) is for a
    /// fitted axis that may be far off, a hinge decimetres from the hand.
    pub fn about_the_tool_axis() -> Self {
        RevoluteConfig {
            axis_sigma_rad: 0.05,
            point_sigma_m: 0.01,
            process_axis_rad: 0.002,
            process_point_m: 0.0005,
            hand_on_axis: true,
            ..RevoluteConfig::default()
        }
    }
}

/// The belief over the revolute joint.
#[derive(Debug, Clone)]
pub struct RevoluteTracker {
    config: RevoluteConfig,
    x: State,
    p: Cov,
    base_from_init: Isometry3<f64>,
    last_update: Isometry3<f64>,
    rng: ChaCha8Rng,
    /// Sampling attempts since the last update.
    pub attempts_without_update: usize,
}

impl RevoluteTracker {
    /// A belief centred on the fitted axis, starting at the hand's pose `base_from_init`.
    pub fn new(
        config: RevoluteConfig,
        axis: &Vector3<f64>,
        point: &Vector3<f64>,
        base_from_init: Isometry3<f64>,
        seed: u64,
    ) -> Self {
        let (t, f) = spherical(axis);
        let x = State::from_column_slice(&[t, f, point.x, point.y, point.z, 0.0, 0.0]);
        let a = config.axis_sigma_rad.powi(2);
        let b = config.point_sigma_m.powi(2);
        let p = Cov::from_diagonal(&State::from_column_slice(&[a, a, b, b, b, 1e-4, 0.01]));
        RevoluteTracker {
            config,
            x,
            p,
            base_from_init,
            last_update: base_from_init,
            rng: ChaCha8Rng::seed_from_u64(seed),
            attempts_without_update: 0,
        }
    }

    fn axis_of(x: &State) -> Vector3<f64> {
        direction(x[0], x[1])
    }

    fn point_of(x: &State) -> Vector3<f64> {
        Vector3::new(x[2], x[3], x[4])
    }

    /// The estimate: (axis, point, q, q̇).
    pub fn estimate(&self) -> (Vector3<f64>, Vector3<f64>, f64, f64) {
        (
            Self::axis_of(&self.x),
            Self::point_of(&self.x),
            self.x[5],
            self.x[6],
        )
    }

    /// Prediction over `dt_secs`: `q += q̇ dt`, plus process noise.
    pub fn predict(&mut self, dt_secs: f64) {
        let mut f = Cov::identity();
        f[(5, 6)] = dt_secs;
        self.x[5] += self.x[6] * dt_secs;
        let c = &self.config;
        let q = State::from_column_slice(&[
            c.process_axis_rad.powi(2),
            c.process_axis_rad.powi(2),
            c.process_point_m.powi(2),
            c.process_point_m.powi(2),
            c.process_point_m.powi(2),
            c.process_angle_rad.powi(2),
            c.process_rate_rad_s.powi(2),
        ]);
        self.p = f * self.p * f.transpose() + Cov::from_diagonal(&q);
    }

    /// An axis `(direction, point)` drawn from the belief.
    pub fn sample(&mut self) -> (Vector3<f64>, Vector3<f64>) {
        self.sample_scaled(1.0)
    }

    /// An axis drawn from the belief with its spread scaled by `scale` (0: the mean).
    pub fn sample_scaled(&mut self, scale: f64) -> (Vector3<f64>, Vector3<f64>) {
        let Some(l) = self.p.cholesky().map(|c| c.l()) else {
            return (Self::axis_of(&self.x), Self::point_of(&self.x));
        };
        let z = State::from_fn(|_, _| gauss(&mut self.rng));
        let s = self.x + l * z * scale.clamp(0.0, 1.0);
        (Self::axis_of(&s), Self::point_of(&s))
    }

    /// The pose to command to turn to `q` about a (sampled) axis.
    /// With `hand_on_axis`, the TCP is held at the point, turned about the axis through it.
    pub fn command(&self, axis: &Vector3<f64>, point: &Vector3<f64>, q: f64) -> Isometry3<f64> {
        if self.config.hand_on_axis {
            let r = UnitQuaternion::from_scaled_axis(axis.normalize() * q);
            Isometry3::from_parts(Translation3::from(*point), r * self.base_from_init.rotation)
        } else {
            turned(&self.base_from_init, axis, point, q)
        }
    }

    fn h(&self, x: &State) -> Meas {
        let u = Self::axis_of(x);
        let w = u * x[5];
        let t = self
            .command(&u, &Self::point_of(x), x[5])
            .translation
            .vector;
        Meas::from_column_slice(&[w.x, w.y, w.z, t.x, t.y, t.z])
    }

    /// Update from the observed hand pose. Returns whether the update was made or skipped
    /// (too little motion since the last update).
    pub fn update(&mut self, base_from_observed: &Isometry3<f64>) -> bool {
        let moved =
            (base_from_observed.translation.vector - self.last_update.translation.vector).norm();
        let turned_rad = base_from_observed
            .rotation
            .angle_to(&self.last_update.rotation);
        if moved <= self.config.update_min_motion_m
            && turned_rad <= self.config.update_min_angle_rad
        {
            self.attempts_without_update += 1;
            return false;
        }
        self.attempts_without_update = 0;
        self.last_update = *base_from_observed;
        let w =
            (base_from_observed.rotation * self.base_from_init.rotation.inverse()).scaled_axis();
        let t = base_from_observed.translation.vector;
        let y = Meas::from_column_slice(&[w.x, w.y, w.z, t.x, t.y, t.z]);
        let hx = self.h(&self.x);
        let mut jac = SMatrix::<f64, 6, 7>::zeros();
        for k in 0..7 {
            let mut dx = self.x;
            let eps = 1e-6;
            dx[k] += eps;
            let col = (self.h(&dx) - hx) / eps;
            jac.set_column(k, &col);
        }
        let (sr, sp) = (
            self.config.measurement_rotation_rad.powi(2),
            self.config.measurement_position_m.powi(2),
        );
        let r = SMatrix::<f64, 6, 6>::from_diagonal(&Meas::from_column_slice(&[
            sr, sr, sr, sp, sp, sp,
        ]));
        let s = jac * self.p * jac.transpose() + r;
        let Some(s_inv) = s.try_inverse() else {
            return false;
        };
        let k = self.p * jac.transpose() * s_inv;
        self.x += k * (y - hx);
        self.p = (Cov::identity() - k * jac) * self.p;
        self.p = 0.5 * (self.p + self.p.transpose());
        true
    }

    /// Distance of a point from the estimated axis line, m.
    pub fn distance_from_axis(&self, point: &Vector3<f64>) -> f64 {
        let (u, p, _, _) = self.estimate();
        let d = point - p;
        (d - u * d.dot(&u)).norm()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn angle_deg(a: &Vector3<f64>, b: &Vector3<f64>) -> f64 {
        crate::geometry::direction_angle_rad(a, b).to_degrees()
    }

    #[test]
    fn recovers_an_axis_twenty_degrees_and_ten_centimetres_off() {
        // A handle turning about a horizontal axis; the hand grasps it 8 cm from the axis.
        let true_axis = Vector3::new(0.0, 1.0, 0.0);
        let true_point = Vector3::new(0.6, 0.0, 0.3);
        let start = Isometry3::from_parts(
            Translation3::new(0.52, 0.0, 0.3),
            UnitQuaternion::from_euler_angles(std::f64::consts::PI, 0.0, 0.0),
        );
        let off_axis = UnitQuaternion::from_scaled_axis(Vector3::new(0.0, 0.0, 20f64.to_radians()))
            * true_axis;
        let off_point = true_point + Vector3::new(0.0, 0.0, 0.1);
        let mut ekf =
            RevoluteTracker::new(RevoluteConfig::default(), &off_axis, &off_point, start, 5);
        assert!(angle_deg(&ekf.estimate().0, &true_axis) > 19.0);
        let mut q_true = 0.0;
        let mut noise = ChaCha8Rng::seed_from_u64(11);
        for _ in 0..45 {
            ekf.predict(0.1);
            let _ = ekf.sample();
            // The compliant controller turns the handle by the commanded increment along its
            // true axis; the hand is observed with 1 mm and 0.3° of noise.
            q_true -= 2f64.to_radians() * 1.5;
            let truth = turned(&start, &true_axis, &true_point, q_true);
            let jitter = UnitQuaternion::from_scaled_axis(
                Vector3::new(gauss(&mut noise), gauss(&mut noise), gauss(&mut noise)) * 0.005,
            );
            let observed = Isometry3::from_parts(
                Translation3::from(
                    truth.translation.vector
                        + Vector3::new(gauss(&mut noise), gauss(&mut noise), gauss(&mut noise))
                            * 0.001,
                ),
                jitter * truth.rotation,
            );
            ekf.update(&observed);
        }
        let (u, _, q, _) = ekf.estimate();
        let err = angle_deg(&u, &true_axis).min(angle_deg(&-u, &true_axis));
        assert!(err < 3.0, "axis still {err:.2}° off");
        assert!(
            ekf.distance_from_axis(&true_point) < 0.01,
            "point {:.4} m off",
            ekf.distance_from_axis(&true_point)
        );
        assert!(
            (q.abs() - q_true.abs()).abs() < 0.05,
            "angle {q} vs {q_true}"
        );
    }

    #[test]
    fn small_motions_skip_the_update_and_uncertainty_grows() {
        let start = Isometry3::identity();
        let mut ekf = RevoluteTracker::new(
            RevoluteConfig::default(),
            &Vector3::z(),
            &Vector3::new(0.1, 0.0, 0.0),
            start,
            1,
        );
        let before = ekf.p.trace();
        for _ in 0..20 {
            ekf.predict(0.1);
            assert!(
                !ekf.update(&Isometry3::translation(0.001, 0.0, 0.0)),
                "1 mm: skipped"
            );
        }
        assert_eq!(ekf.attempts_without_update, 20);
        assert!(ekf.p.trace() > before);
    }

    #[test]
    fn commands_turn_about_the_given_axis() {
        let start = Isometry3::translation(1.0, 0.0, 0.0);
        let pose = RevoluteTracker::new(
            RevoluteConfig::default(),
            &Vector3::z(),
            &Vector3::zeros(),
            start,
            0,
        )
        .command(
            &Vector3::z(),
            &Vector3::zeros(),
            std::f64::consts::FRAC_PI_2,
        );
        assert!((pose.translation.vector - Vector3::new(0.0, 1.0, 0.0)).norm() < 1e-12);
    }
}
