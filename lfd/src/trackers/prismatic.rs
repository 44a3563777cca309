//! The prismatic joint tracker of the translation primitive (paper Sec. V-B): a particle filter
//! over the admissible motion direction `û` in spherical coordinates `(θ, φ)`.
//!
//! Each step: **predict** — perturb every particle with zero-mean Gaussian noise; **sample** — draw
//! a direction from the particles to move along compliantly; **update** — when the observed
//! linear motion exceeds `update_min_motion_m` (3 mm), reweight the particles towards the
//! observed motion direction and resample; otherwise skip the update, so the spread grows and
//! the next samples explore wider. Model (config) apart from state; seeded, no clock, no I/O.

use nalgebra::Vector3;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::geometry::{direction, spherical};
use crate::random::gauss;

/// Parameters of the prismatic tracker.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PrismaticConfig {
    /// Number of particles.
    pub particles: usize,
    /// Standard deviation of the prediction noise on θ and φ, rad.
    pub process_noise_rad: f64,
    /// Standard deviation of the initial spread around the fitted direction, rad.
    pub initial_spread_rad: f64,
    /// Angular width of the measurement likelihood, rad.
    pub likelihood_sigma_rad: f64,
    /// Motions shorter than this skip the update, m (paper: 3 mm).
    pub update_min_motion_m: f64,
}

impl Default for PrismaticConfig {
    fn default() -> Self {
        PrismaticConfig {
            particles: 300,
            process_noise_rad: 0.02,
            initial_spread_rad: 0.05,
            likelihood_sigma_rad: 0.15,
            update_min_motion_m: 0.003,
        }
    }
}

/// The filter's state: particles `(θ, φ)` and their weights.
#[derive(Debug, Clone)]
pub struct PrismaticTracker {
    config: PrismaticConfig,
    particles: Vec<(f64, f64)>,
    weights: Vec<f64>,
    rng: ChaCha8Rng,
    /// Sampling attempts since the last update (the primitive ends with making-contact after
    /// 30 of them, Table I's MCE).
    pub attempts_without_update: usize,
}

impl PrismaticTracker {
    /// A tracker around `initial_direction` (the fitted line), drawing from `seed`.
    pub fn new(config: PrismaticConfig, initial_direction: &Vector3<f64>, seed: u64) -> Self {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let (t0, p0) = spherical(initial_direction);
        let n = config.particles.max(1);
        let particles = (0..n)
            .map(|_| {
                (
                    t0 + config.initial_spread_rad * gauss(&mut rng),
                    p0 + config.initial_spread_rad * gauss(&mut rng),
                )
            })
            .collect();
        PrismaticTracker {
            config,
            particles,
            weights: vec![1.0 / n as f64; n],
            rng,
            attempts_without_update: 0,
        }
    }

    /// Prediction: every particle diffuses by the process noise.
    pub fn predict(&mut self) {
        let s = self.config.process_noise_rad;
        for p in &mut self.particles {
            p.0 += s * gauss(&mut self.rng);
            p.1 += s * gauss(&mut self.rng);
        }
    }

    /// A direction drawn from the particles by weight, to move along.
    pub fn sample(&mut self) -> Vector3<f64> {
        let r: f64 = self.rng.random();
        let mut acc = 0.0;
        for (p, w) in self.particles.iter().zip(&self.weights) {
            acc += w;
            if acc >= r {
                return direction(p.0, p.1);
            }
        }
        let (t, p) = self.particles[self.particles.len() - 1];
        direction(t, p)
    }

    /// Update with the linear motion observed since the last sample (m, base frame). Returns
    /// whether the update was made (motion over the threshold) or skipped.
    pub fn update(&mut self, motion_m: &Vector3<f64>) -> bool {
        let len = motion_m.norm();
        if len <= self.config.update_min_motion_m {
            self.attempts_without_update += 1;
            return false;
        }
        self.attempts_without_update = 0;
        let m = motion_m / len;
        let s2 = 2.0 * self.config.likelihood_sigma_rad.powi(2);
        let mut total = 0.0;
        for (p, w) in self.particles.iter().zip(self.weights.iter_mut()) {
            let a = direction(p.0, p.1).dot(&m).clamp(-1.0, 1.0).acos();
            *w *= (-a * a / s2).exp();
            total += *w;
        }
        if total <= 0.0 || !total.is_finite() {
            let n = self.weights.len() as f64;
            self.weights.fill(1.0 / n);
        } else {
            self.weights.iter_mut().for_each(|w| *w /= total);
        }
        self.resample_if_degenerate();
        true
    }

    fn resample_if_degenerate(&mut self) {
        let n = self.particles.len();
        let ess = 1.0 / self.weights.iter().map(|w| w * w).sum::<f64>();
        if ess >= 0.5 * n as f64 {
            return;
        }
        // Systematic resampling.
        let step = 1.0 / n as f64;
        let mut u = self.rng.random::<f64>() * step;
        let mut acc = self.weights[0];
        let mut i = 0;
        let mut out = Vec::with_capacity(n);
        for _ in 0..n {
            while u > acc && i + 1 < n {
                i += 1;
                acc += self.weights[i];
            }
            out.push(self.particles[i]);
            u += step;
        }
        self.particles = out;
        self.weights.fill(step);
    }

    /// The weighted mean direction.
    pub fn estimate(&self) -> Vector3<f64> {
        let sum: Vector3<f64> = self
            .particles
            .iter()
            .zip(&self.weights)
            .map(|(p, w)| direction(p.0, p.1) * *w)
            .sum();
        if sum.norm() > 1e-12 {
            sum.normalize()
        } else {
            Vector3::z()
        }
    }

    /// Spread of the particles around the estimate: RMS angle, rad.
    pub fn spread_rad(&self) -> f64 {
        let e = self.estimate();
        let ms: f64 = self
            .particles
            .iter()
            .zip(&self.weights)
            .map(|(p, w)| w * direction(p.0, p.1).dot(&e).clamp(-1.0, 1.0).acos().powi(2))
            .sum();
        ms.sqrt()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn angle_deg(a: &Vector3<f64>, b: &Vector3<f64>) -> f64 {
        crate::geometry::direction_angle_rad(a, b).to_degrees()
    }

    /// A drawer rail along `truth`: a compliant move along `u` slides the hand along the rail by
    /// the component of the move along it (blocked when it points backwards), plus noise.
    fn rail_motion(
        truth: &Vector3<f64>,
        u: &Vector3<f64>,
        step_m: f64,
        rng: &mut ChaCha8Rng,
    ) -> Vector3<f64> {
        let along = u.dot(truth).max(0.0) * step_m;
        truth * along + Vector3::new(gauss(rng), gauss(rng), gauss(rng)) * 0.0003
    }

    #[test]
    fn converges_from_a_twenty_degree_error() {
        for (k, truth) in [
            Vector3::new(-1.0, 0.0, 0.0),
            Vector3::new(0.2, -0.7, -0.6),
            Vector3::new(0.0, 0.0, -1.0),
        ]
        .iter()
        .enumerate()
        {
            let truth = truth.normalize();
            // Initial guess 20° off, about an axis perpendicular to the truth.
            let perp = truth.cross(&Vector3::new(0.3, 0.5, 0.8)).normalize();
            let guess =
                nalgebra::UnitQuaternion::from_scaled_axis(perp * 20f64.to_radians()) * truth;
            let mut pf = PrismaticTracker::new(PrismaticConfig::default(), &guess, 7 + k as u64);
            let mut world = ChaCha8Rng::seed_from_u64(99);
            assert!((angle_deg(&pf.estimate(), &truth) - 20.0).abs() < 3.0);
            for _ in 0..60 {
                pf.predict();
                let u = pf.sample();
                let m = rail_motion(&truth, &u, 0.01, &mut world);
                pf.update(&m);
            }
            let err = angle_deg(&pf.estimate(), &truth);
            assert!(err < 3.0, "case {k}: still {err:.2}° off");
        }
    }

    #[test]
    fn skipped_updates_widen_the_search_and_are_counted() {
        let mut pf = PrismaticTracker::new(PrismaticConfig::default(), &Vector3::x(), 3);
        let before = pf.spread_rad();
        for _ in 0..30 {
            pf.predict();
            let _ = pf.sample();
            assert!(
                !pf.update(&Vector3::new(0.001, 0.0, 0.0)),
                "under 3 mm: skipped"
            );
        }
        assert_eq!(pf.attempts_without_update, 30);
        assert!(
            pf.spread_rad() > 2.0 * before,
            "{} vs {before}",
            pf.spread_rad()
        );
        assert!(pf.update(&Vector3::new(0.01, 0.0, 0.0)));
        assert_eq!(pf.attempts_without_update, 0);
    }
}
