//! The wrist force/torque sensor as a real one reads: white noise, an offset that differs per
//! episode and drifts slowly, a tare measured on a rest window, and the 20 ms low-pass that
//! every decision reads.
//!
//! The defaults are those of a wrist F/T sensor of the Panda's class (and of Franka's own
//! external-wrench estimate): white noise σ ≈ 0.2 N and 0.01 N·m per 1 kHz sample, an offset of
//! up to ±2 N (±0.1 N·m) that is different every time the sensor is powered or re-seated, and a
//! thermal drift of a few hundredths of a newton per second. The model adds them to the true
//! wrench in the sensor (end-effector) frame. What cancels them is what cancels them on a real
//! robot: a tare ([`Command::Tare`](crate::Command::Tare)) that averages the reading over a
//! window at rest and subtracts it from then on, which removes the offset, the drift so far and
//! the weight of whatever is in the hand. The hand's own weight is compensated from its model,
//! as Franka's configured end-effector load is.
//!
//! [`RobotState::wrench_ee`](crate::RobotState) is the estimate: the tared reading through a
//! first-order low-pass of [`FORCE_FILTER_SECS`] updated at every tick. The latest tared sample
//! is beside it in `raw_wrench_ee`, for the compliant controller's wrench limiting (Eq. 3, which
//! reacts within the tick) and the supervisor's hard limit; nothing else reads it.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use serde::{Deserialize, Serialize};

use crate::control::FORCE_FILTER_SECS;
use crate::error::{Error, Result};

/// Longest tare window accepted, s.
pub const MAX_TARE_WINDOW_SECS: f64 = 5.0;

/// How the simulated F/T sensor errs. All zero is a perfect sensor ([`SensorModel::IDEAL`]).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SensorModel {
    /// White noise on each force component of a 1 kHz sample, standard deviation, N.
    pub force_noise_n: f64,
    /// White noise on each torque component, standard deviation, N·m.
    pub torque_noise_nm: f64,
    /// Largest offset on a force component, drawn uniformly per episode, N.
    pub force_offset_n: f64,
    /// Largest offset on a torque component, N·m.
    pub torque_offset_nm: f64,
    /// Largest drift rate of a force component, drawn per episode, N/s.
    pub force_drift_n_per_s: f64,
    /// Largest drift rate of a torque component, N·m/s.
    pub torque_drift_nm_per_s: f64,
    /// Seed of the episode's draws (offsets, drift rates, noise).
    pub seed: u64,
}

impl SensorModel {
    /// A sensor that reads the true wrench exactly.
    pub const IDEAL: SensorModel = SensorModel {
        force_noise_n: 0.0,
        torque_noise_nm: 0.0,
        force_offset_n: 0.0,
        torque_offset_nm: 0.0,
        force_drift_n_per_s: 0.0,
        torque_drift_nm_per_s: 0.0,
        seed: 0,
    };

    /// A wrist F/T sensor of the Panda's class, its episode drawn from `seed`.
    pub fn wrist(seed: u64) -> SensorModel {
        SensorModel {
            force_noise_n: 0.2,
            torque_noise_nm: 0.01,
            force_offset_n: 2.0,
            torque_offset_nm: 0.1,
            force_drift_n_per_s: 0.02,
            torque_drift_nm_per_s: 0.001,
            seed,
        }
    }

    /// Whether every error term is zero.
    pub fn is_ideal(&self) -> bool {
        self.terms().iter().all(|(_, v)| *v == 0.0)
    }

    fn terms(&self) -> [(&'static str, f64); 6] {
        [
            ("force_noise_n", self.force_noise_n),
            ("torque_noise_nm", self.torque_noise_nm),
            ("force_offset_n", self.force_offset_n),
            ("torque_offset_nm", self.torque_offset_nm),
            ("force_drift_n_per_s", self.force_drift_n_per_s),
            ("torque_drift_nm_per_s", self.torque_drift_nm_per_s),
        ]
    }

    /// Refuses a negative or non-finite term, or one past what a working sensor shows (100 N of
    /// noise or offset, 10 N/s of drift), naming it.
    pub fn validate(&self) -> Result<()> {
        for (name, v) in self.terms() {
            let max = if name.contains("drift") { 10.0 } else { 100.0 };
            if !v.is_finite() || !(0.0..=max).contains(&v) {
                return Err(Error::InvalidParameter {
                    name: format!("sensor.{name}"),
                    value: v.to_string(),
                    reason: "must be finite, at least 0 and at most what a working sensor shows",
                });
            }
        }
        Ok(())
    }

    /// One line for reports: what the sensor adds and how it is tared.
    pub fn describe(&self) -> String {
        if self.is_ideal() {
            return "ideal F/T sensor (no noise, offset or drift); tared over a rest window; \
                    decisions read its 20 ms low-pass"
                .into();
        }
        format!(
            "wrist F/T model: white noise σ {} N / {} N·m, offset ≤ ±{} N / ±{} N·m and drift \
             ≤ ±{} N/s / ±{} N·m/s drawn per episode; tared over a rest window; decisions read \
             its 20 ms low-pass",
            self.force_noise_n,
            self.torque_noise_nm,
            self.force_offset_n,
            self.torque_offset_nm,
            self.force_drift_n_per_s,
            self.torque_drift_nm_per_s
        )
    }
}

/// Refuses a tare window outside (0, [`MAX_TARE_WINDOW_SECS`]] s, naming the field.
pub(crate) fn check_tare_window(window_secs: f64) -> Result<()> {
    if window_secs.is_finite() && window_secs > 0.0 && window_secs <= MAX_TARE_WINDOW_SECS {
        return Ok(());
    }
    Err(Error::InvalidCommand {
        field: "window_secs",
        reason: format!("{window_secs} s is outside (0, {MAX_TARE_WINDOW_SECS}] s"),
    })
}

/// A tare in progress: the untared readings summed over the window so far.
#[derive(Debug, Clone, Copy)]
struct TareWindow {
    ticks_left: u32,
    sum: [f64; 6],
    n: u32,
}

/// The sensor's state over an episode.
#[derive(Debug, Clone)]
pub(super) struct FtSensor {
    model: SensorModel,
    rng: ChaCha8Rng,
    force_noise: Normal<f64>,
    torque_noise: Normal<f64>,
    offset: [f64; 6],
    drift: [f64; 6],
    tare: [f64; 6],
    window: Option<TareWindow>,
    /// Time of the last reading, s; `None` before the first.
    last_secs: Option<f64>,
    estimate: [f64; 6],
}

impl FtSensor {
    /// A sensor drawing its episode's offset and drift from the model's seed.
    pub(super) fn new(model: SensorModel) -> Result<FtSensor> {
        model.validate()?;
        let mut rng = ChaCha8Rng::seed_from_u64(model.seed ^ 0xf7_5e45_0a11);
        let mut draw = |max: f64| {
            if max > 0.0 {
                rng.random_range(-max..=max)
            } else {
                0.0
            }
        };
        let mut offset = [0.0; 6];
        let mut drift = [0.0; 6];
        for i in 0..6 {
            let (o, d) = if i < 3 {
                (model.force_offset_n, model.force_drift_n_per_s)
            } else {
                (model.torque_offset_nm, model.torque_drift_nm_per_s)
            };
            offset[i] = draw(o);
            drift[i] = draw(d);
        }
        let normal = |sd: f64| {
            Normal::new(0.0, sd).map_err(|e| Error::InvalidParameter {
                name: "sensor noise".into(),
                value: sd.to_string(),
                reason: if e == rand_distr::NormalError::BadVariance {
                    "the standard deviation must be finite and at least 0"
                } else {
                    "not a normal distribution"
                },
            })
        };
        Ok(FtSensor {
            force_noise: normal(model.force_noise_n)?,
            torque_noise: normal(model.torque_noise_nm)?,
            model,
            rng,
            offset,
            drift,
            tare: [0.0; 6],
            window: None,
            last_secs: None,
            estimate: [0.0; 6],
        })
    }

    /// The model it reads with.
    pub(super) fn model(&self) -> &SensorModel {
        &self.model
    }

    /// Starts a tare over the next `window_secs` of readings (at 1 kHz).
    pub(super) fn start_tare(&mut self, window_secs: f64) -> Result<()> {
        check_tare_window(window_secs)?;
        self.window = Some(TareWindow {
            ticks_left: (window_secs * 1000.0).round().max(1.0) as u32,
            sum: [0.0; 6],
            n: 0,
        });
        Ok(())
    }

    /// Whether a tare is being measured.
    pub(super) fn taring(&self) -> bool {
        self.window.is_some()
    }

    /// The tare in force (subtracted from every reading), sensor frame.
    pub(super) fn tare(&self) -> [f64; 6] {
        self.tare
    }

    /// One reading of the true wrench `truth` (end-effector frame, hand weight compensated) at
    /// robot time `t`: returns the tared sample and updates the estimate. A reading at the
    /// same or an earlier time than the last (a staged pose, a restored snapshot) restarts the
    /// estimate at the sample instead of filtering across the jump. Returns whether a tare
    /// finished with this reading.
    pub(super) fn read(&mut self, truth: &[f64; 6], t: f64, sample: &mut [f64; 6]) -> bool {
        let mut measured = [0.0; 6];
        for i in 0..6 {
            let noise = if i < 3 {
                self.force_noise.sample(&mut self.rng)
            } else {
                self.torque_noise.sample(&mut self.rng)
            };
            measured[i] = truth[i] + self.offset[i] + self.drift[i] * t + noise;
        }
        let dt = self.last_secs.map_or(0.0, |last| t - last);
        let ticked = dt > 0.0 && dt < 0.1;
        self.last_secs = Some(t);
        let mut finished = false;
        if ticked && let Some(w) = &mut self.window {
            for i in 0..6 {
                w.sum[i] += measured[i];
            }
            w.n += 1;
            w.ticks_left -= 1;
            if w.ticks_left == 0 {
                let n = f64::from(w.n);
                for i in 0..6 {
                    let tare = w.sum[i] / n;
                    // The estimate is of the tared reading from now on, at once.
                    self.estimate[i] -= tare - self.tare[i];
                    self.tare[i] = tare;
                }
                self.window = None;
                finished = true;
            }
        }
        for i in 0..6 {
            sample[i] = measured[i] - self.tare[i];
        }
        if ticked {
            let a = (dt / FORCE_FILTER_SECS).clamp(0.0, 1.0);
            for i in 0..6 {
                self.estimate[i] += a * (sample[i] - self.estimate[i]);
            }
        } else {
            self.estimate = *sample;
        }
        finished
    }

    /// The 20 ms estimate after the last reading, sensor (end-effector) frame.
    pub(super) fn estimate(&self) -> &[f64; 6] {
        &self.estimate
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn run(sensor: &mut FtSensor, truth: [f64; 6], from: f64, ticks: u32) -> [f64; 6] {
        let mut s = [0.0; 6];
        for k in 0..ticks {
            sensor.read(&truth, from + f64::from(k) * 0.001, &mut s);
        }
        s
    }

    #[test]
    fn an_ideal_sensor_reads_the_truth() {
        let mut s = FtSensor::new(SensorModel::IDEAL).unwrap();
        let truth = [1.0, -2.0, 3.0, 0.1, 0.2, -0.3];
        let sample = run(&mut s, truth, 0.0, 200);
        assert_eq!(sample, truth);
        for i in 0..6 {
            assert!((s.estimate()[i] - truth[i]).abs() < 1e-9);
        }
    }

    #[test]
    fn the_tare_removes_offset_and_load_and_the_estimate_quiets_the_noise() {
        let mut s = FtSensor::new(SensorModel::wrist(7)).unwrap();
        // A 2 N load hangs in the hand while the tare is measured.
        let load = [0.0, 0.0, -2.0, 0.0, 0.0, 0.0];
        run(&mut s, load, 0.0, 50);
        s.start_tare(0.2).unwrap();
        run(&mut s, load, 0.05, 200);
        assert!(!s.taring());
        // Untared, the offset alone is up to 2 N; right after the tare the load reads about
        // zero, and goes on doing so.
        for i in 0..3 {
            assert!(s.estimate()[i].abs() < 0.1, "axis {i}: {:?}", s.estimate());
        }
        run(&mut s, load, 0.25, 100);
        for i in 0..3 {
            assert!(s.estimate()[i].abs() < 0.1, "axis {i}: {:?}", s.estimate());
        }
        // Noise: raw samples spread by σ = 0.2 N, the 20 ms estimate by far less.
        let (mut raw2, mut est2, n) = (0.0, 0.0, 2000);
        let mut sample = [0.0; 6];
        for k in 0..n {
            s.read(&load, 0.35 + f64::from(k) * 0.001, &mut sample);
            raw2 += sample[0] * sample[0];
            est2 += s.estimate()[0] * s.estimate()[0];
        }
        let (raw_sd, est_sd) = ((raw2 / f64::from(n)).sqrt(), (est2 / f64::from(n)).sqrt());
        assert!((0.15..0.3).contains(&raw_sd), "raw σ {raw_sd}");
        assert!(est_sd < 0.08, "estimate σ {est_sd} (with drift)");
    }

    #[test]
    fn a_one_tick_spike_barely_moves_the_estimate() {
        let mut s = FtSensor::new(SensorModel::IDEAL).unwrap();
        run(&mut s, [0.0, 0.0, 4.0, 0.0, 0.0, 0.0], 0.0, 100);
        let mut sample = [0.0; 6];
        s.read(&[0.0, 0.0, 9.0, 0.0, 0.0, 0.0], 0.1, &mut sample);
        assert_eq!(sample[2], 9.0);
        assert!((s.estimate()[2] - 4.25).abs() < 1e-9, "{:?}", s.estimate());
    }

    #[test]
    fn episodes_differ_by_seed_and_repeat_by_seed() {
        let a = FtSensor::new(SensorModel::wrist(1)).unwrap();
        let b = FtSensor::new(SensorModel::wrist(2)).unwrap();
        let c = FtSensor::new(SensorModel::wrist(1)).unwrap();
        assert_ne!(a.offset, b.offset);
        assert_eq!(a.offset, c.offset);
        assert!(a.offset[..3].iter().all(|o| o.abs() <= 2.0));
    }

    #[test]
    fn bad_models_and_windows_are_refused_by_name() {
        let mut m = SensorModel::wrist(0);
        m.force_noise_n = -0.1;
        let e = FtSensor::new(m).unwrap_err().to_string();
        assert!(e.contains("sensor.force_noise_n"), "{e}");
        m = SensorModel::wrist(0);
        m.torque_drift_nm_per_s = f64::NAN;
        assert!(
            m.validate()
                .unwrap_err()
                .to_string()
                .contains("torque_drift")
        );
        let mut s = FtSensor::new(SensorModel::IDEAL).unwrap();
        for w in [0.0, -1.0, f64::INFINITY, 60.0] {
            let e = s.start_tare(w).unwrap_err().to_string();
            assert!(e.contains("window_secs"), "{e}");
        }
        assert!(!s.taring());
    }
}
