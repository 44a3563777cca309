//! The paper's Fig. 8: the end-effector approaches a rigid surface at 2 cm/s (or another speed) under wrench limits
//! F_m,z ∈ {5, 10} N with translational stiffness 500–2500 N/m; the contact force settles at the
//! limit whatever the stiffness.

use nalgebra::Translation3;
use robot_bridge::{
    CellConfig, Command, Flow, ForceMonitor, Gains, LoopConfig, LoopIo, Robot, RobotState,
    Setpoint, SetpointSource, SimCell, runtime,
};
use serde::Serialize;

use crate::paths;

/// The wrench limits of Fig. 8, N.
pub const WRENCH_LIMITS_N: [f64; 2] = [5.0, 10.0];
/// The translational stiffnesses of Fig. 8, N/m.
pub const STIFFNESSES_N_PER_M: [f64; 5] = [500.0, 1000.0, 1500.0, 2000.0, 2500.0];
/// Approach speed, m/s.
pub const APPROACH_SPEED_M_S: f64 = 0.02;

/// One run of the experiment.
#[derive(Debug, Clone, Serialize)]
pub struct ContactForceCase {
    pub wrench_limit_n: f64,
    pub stiffness_n_per_m: f64,
    /// Time of first contact (force over 0.5 N), s.
    pub contact_time_secs: Option<f64>,
    /// Mean contact force over the last second, N.
    pub steady_force_n: f64,
    /// Largest contact force, N (unfiltered, at 1 kHz).
    pub peak_force_n: f64,
    /// Largest contact force through the force record's 20 ms low-pass, N: the same measure
    /// as `studio eval`'s maximum force, so this is the controller's tolerance at this speed.
    pub filtered_peak_force_n: f64,
    /// Contact force (surface normal, N) sampled every `sample_period_secs`.
    pub force_n: Vec<f64>,
    pub sample_period_secs: f64,
}

/// Settings of the run.
#[derive(Debug, Clone, Copy)]
pub struct ContactForceSettings {
    /// How long each case runs, s.
    pub duration_secs: f64,
    /// How far below the start the goal lies, m (far enough to be blocked by the surface).
    pub goal_depth_m: f64,
    /// Approach speed (the twist limit along the approach), m/s: Fig. 8's 2 cm/s by default;
    /// Table I's V_m (3 cm/s) gives the controller's tolerance at the primitives' speed.
    pub approach_speed_m_s: f64,
}

impl Default for ContactForceSettings {
    fn default() -> Self {
        ContactForceSettings {
            duration_secs: 4.0,
            goal_depth_m: 0.05,
            approach_speed_m_s: APPROACH_SPEED_M_S,
        }
    }
}

/// Sends the one setpoint and reads the contact force every tick (the `observe` hook): the
/// Fig. 8 trace at 100 Hz, its first contact, raw peak and the force record.
struct Approach {
    setpoint: Setpoint,
    ticks: u64,
    sample_every: u64,
    force: Vec<f64>,
    peak: f64,
    contact_time: Option<f64>,
    monitor: ForceMonitor,
}

impl SetpointSource for Approach {
    fn poll(
        &mut self,
        _: &RobotState,
        send: &mut dyn FnMut(Command) -> robot_bridge::Result<()>,
    ) -> Flow {
        match send(Command::Setpoint(self.setpoint)) {
            Ok(()) => Flow::Continue,
            Err(_) => Flow::Finished,
        }
    }

    fn observe(&mut self, state: &RobotState) {
        self.monitor.observe(state);
        // Contact force on the surface normal: the environment pushes the EE up (+z base).
        let f = state.wrench_base[2];
        self.peak = self.peak.max(f);
        if self.contact_time.is_none() && f > 0.5 {
            self.contact_time = Some(state.time_secs);
        }
        if self.ticks.is_multiple_of(self.sample_every) {
            self.force.push(f);
        }
        self.ticks += 1;
    }
}

/// Runs one case in a fresh cell on the `contact_surface` scene.
pub fn run_case(
    wrench_limit_n: f64,
    stiffness_n_per_m: f64,
    settings: &ContactForceSettings,
) -> robot_bridge::Result<ContactForceCase> {
    let mut cell = SimCell::new(CellConfig::new(paths::scene("contact_surface.xml")))?;
    let start = cell.state().base_from_ee;
    let mut gains = Gains::TABLE_I;
    gains.stiffness[..3].fill(stiffness_n_per_m);
    gains.twist_limit[2] = settings.approach_speed_m_s;
    gains.wrench_limit[2] = wrench_limit_n;
    gains.validate()?;
    // The EE z axis points down: the goal lies `goal_depth_m` below the start.
    let goal = start * Translation3::new(0.0, 0.0, settings.goal_depth_m);
    let ticks = (settings.duration_secs * 1000.0).round() as u64;
    let sample_every = 10;
    let mut monitor = ForceMonitor::counting_from(0.0);
    monitor.set_limit([
        gains.wrench_limit[0],
        gains.wrench_limit[1],
        gains.wrench_limit[2],
    ]);
    let mut source = Approach {
        setpoint: Setpoint {
            base_from_goal: goal,
            gains,
        },
        ticks: 0,
        sample_every,
        force: Vec::with_capacity((ticks / sample_every) as usize + 1),
        peak: 0.0,
        contact_time: None,
        monitor,
    };
    let cfg = LoopConfig {
        max_ticks: Some(ticks),
        ..LoopConfig::default()
    };
    runtime::run(&mut cell, Some(&mut source), &cfg, LoopIo::default());
    let Approach {
        force,
        peak,
        contact_time,
        monitor,
        ..
    } = source;
    let last = (1000 / sample_every) as usize;
    let tail = &force[force.len().saturating_sub(last)..];
    let steady = tail.iter().sum::<f64>() / tail.len().max(1) as f64;
    Ok(ContactForceCase {
        wrench_limit_n,
        stiffness_n_per_m,
        contact_time_secs: contact_time,
        steady_force_n: steady,
        peak_force_n: peak,
        filtered_peak_force_n: monitor.record().max_force_n,
        force_n: force,
        sample_period_secs: sample_every as f64 * 1e-3,
    })
}

/// Runs all ten cases of Fig. 8.
pub fn run_all(settings: &ContactForceSettings) -> robot_bridge::Result<Vec<ContactForceCase>> {
    let mut out = Vec::new();
    for f in WRENCH_LIMITS_N {
        for k in STIFFNESSES_N_PER_M {
            out.push(run_case(f, k, settings)?);
        }
    }
    Ok(out)
}
