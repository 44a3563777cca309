//! The contact force record of a run, read at the control rate.
//!
//! Table I's wrench limit `F_m` is element-wise (per axis of the end-effector frame), so the
//! force is judged per axis: the largest `|f_i|` and the largest `|f_i| / F_m,i` under the limit
//! in effect at the time. The force is the F/T reading through a first-order low-pass of
//! [`FORCE_FILTER_SECS`] applied every control tick (1 kHz) — what a robot's external-wrench
//! estimate reports; a contact's impact lasts a few milliseconds and is kept beside it as the
//! raw peak. It is filtered at the control rate because sampling it slower (at the supervisory
//! rate) aliases: a 1 ms spike would count for half a filter step when a sample falls on it and
//! not at all when none does.

use serde::{Deserialize, Serialize};

use crate::robot::RobotState;

/// Time constant of the low-pass the force record reads the F/T sensor through, s.
pub const FORCE_FILTER_SECS: f64 = 0.02;

/// The controller's tolerance, as a fraction of `F_m`: a run keeps the wrench limit when its
/// largest filtered force component stays within `(1 + CONTROLLER_TOLERANCE) F_m`. It is the
/// controller's specification on the paper's Fig. 8 experiment (the contact force peaks at most
/// 30 % over the limit; `tests/tests/contact_force_settles_at_the_wrench_limit.rs`), applied to
/// the force record. What comes near it: a part pushed against friction that slips free and
/// hits a floor, until Eq. 3's retreat at `V_m tanh(ΔF)` brings the force back. The measured
/// figures are in ARCHITECTURE.md's table and `studio eval`'s report.
pub const CONTROLLER_TOLERANCE: f64 = 0.3;

/// The largest forces of a run.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct ForceRecord {
    /// Largest unfiltered force component, N (impacts included).
    pub raw_peak_n: f64,
    /// Largest filtered contact force along one end-effector axis, N.
    pub max_force_n: f64,
    /// The wrench limit `F_m` on that axis when the largest ratio was measured, N.
    pub limit_n: f64,
    /// Largest ratio of a filtered force component to its limit.
    pub max_ratio: f64,
    /// When the largest ratio was measured, s (robot time).
    pub at_secs: f64,
}

/// Filters the end-effector force every tick and keeps the [`ForceRecord`].
#[derive(Debug, Clone, Default)]
pub struct ForceMonitor {
    record: ForceRecord,
    filtered: [f64; 3],
    limit_n: [f64; 3],
    from_secs: f64,
    /// The largest |filtered| per axis since the last [`ForceMonitor::take_window_peak`].
    window_peak: [f64; 3],
}

impl ForceMonitor {
    /// A monitor that counts forces from robot time `from_secs` on (the filter runs before).
    pub fn counting_from(from_secs: f64) -> Self {
        ForceMonitor {
            from_secs,
            ..ForceMonitor::default()
        }
    }

    /// The force part of the wrench limit in effect, N per end-effector axis. Until it is set
    /// (or while an axis has none), ratios are not counted.
    pub fn set_limit(&mut self, limit_n: [f64; 3]) {
        self.limit_n = limit_n;
    }

    /// One control tick's state: its force estimate (`wrench_ee`, the sensor's 20 ms
    /// low-pass) and its raw sample (`raw_wrench_ee`).
    pub fn observe(&mut self, state: &RobotState) {
        for i in 0..3 {
            self.filtered[i] = state.wrench_ee[i];
            self.window_peak[i] = self.window_peak[i].max(self.filtered[i].abs());
        }
        if state.time_secs < self.from_secs || self.limit_n.iter().any(|l| *l <= 0.0) {
            return;
        }
        let r = &mut self.record;
        for i in 0..3 {
            r.raw_peak_n = r.raw_peak_n.max(state.raw_wrench_ee[i].abs());
            let f = self.filtered[i].abs();
            r.max_force_n = r.max_force_n.max(f);
            let ratio = f / self.limit_n[i];
            if ratio > r.max_ratio {
                r.max_ratio = ratio;
                r.limit_n = self.limit_n[i];
                r.at_secs = state.time_secs;
            }
        }
    }

    /// The wrench limit in effect, N per end-effector axis.
    pub fn limit(&self) -> [f64; 3] {
        self.limit_n
    }

    /// The largest filtered force magnitude per axis since the last call, N (a trace sampled
    /// slower than the ticks keeps the peaks between its samples).
    pub fn take_window_peak(&mut self) -> [f64; 3] {
        std::mem::take(&mut self.window_peak)
    }

    /// The filtered force now, N per end-effector axis.
    pub fn filtered(&self) -> [f64; 3] {
        self.filtered
    }

    /// The record so far.
    pub fn record(&self) -> ForceRecord {
        self.record
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::robot::{ControlMode, GripperReading, GripperState};
    use nalgebra::Isometry3;

    /// A state whose force estimate reads `fz` and whose raw sample reads `raw_fz`.
    fn state_raw(t: f64, fz: f64, raw_fz: f64) -> RobotState {
        RobotState {
            time_secs: t,
            q: [0.0; 7],
            dq: [0.0; 7],
            tau_cmd: [0.0; 7],
            base_from_ee: Isometry3::identity(),
            ee_twist_base: [0.0; 6],
            wrench_ee: [0.0, 0.0, fz, 0.0, 0.0, 0.0],
            wrench_base: [0.0; 6],
            raw_wrench_ee: [0.0, 0.0, raw_fz, 0.0, 0.0, 0.0],
            gripper: GripperReading {
                opening_m: 0.08,
                g: 1.0,
                command_g: 1.0,
                state: GripperState::Open,
            },
            mode: ControlMode::Track,
            stop: None,
            base_from_desired: Isometry3::identity(),
            base_from_goal: Isometry3::identity(),
        }
    }

    fn state(t: f64, fz: f64) -> RobotState {
        state_raw(t, fz, fz)
    }

    #[test]
    fn a_spike_counts_as_the_raw_peak_and_the_estimate_as_the_force() {
        let mut m = ForceMonitor::counting_from(0.0);
        m.set_limit([5.0; 3]);
        for k in 0..200 {
            let t = k as f64 * 0.001;
            let spike = k == 100;
            m.observe(&state_raw(
                t,
                if spike { 4.25 } else { 4.0 },
                if spike { 9.0 } else { 4.0 },
            ));
        }
        let r = m.record();
        assert_eq!(r.raw_peak_n, 9.0);
        assert_eq!(r.max_force_n, 4.25);
        assert!((r.max_ratio - r.max_force_n / 5.0).abs() < 1e-12);
    }

    #[test]
    fn a_sustained_force_reaches_its_value_and_its_ratio_under_the_limit_in_effect() {
        let mut m = ForceMonitor::counting_from(0.0);
        for k in 0..100 {
            m.observe(&state(k as f64 * 0.001, 6.0));
        }
        assert_eq!(
            m.record().max_ratio,
            0.0,
            "no limit set yet: nothing counted"
        );
        m.set_limit([10.0, 10.0, 4.0]);
        for k in 100..300 {
            m.observe(&state(k as f64 * 0.001, 6.0));
        }
        let r = m.record();
        assert!((r.max_force_n - 6.0).abs() < 1e-9);
        assert!((r.max_ratio - 1.5).abs() < 1e-9);
        assert_eq!(r.limit_n, 4.0);
    }
}
