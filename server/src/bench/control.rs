//! `studio bench control`: controller compute per tick, the full loop's real-time factor
//! headless, and the same model stepped raw in MuJoCo, measured side by side in one run.

use std::time::Instant;

use robot_bridge::{
    CellConfig, Gains, LoopConfig, LoopIo, LoopStats, Robot, SimCell, TelemetryRing, runtime,
};
use serde::Serialize;

use super::stats::{median, percentile};
use crate::drive::GoalTour;
use crate::paths;

/// Results of the control benchmark.
#[derive(Debug, Clone, Serialize)]
pub struct ControlBench {
    /// Simulated seconds per measured run.
    pub sim_secs: f64,
    /// Controller compute per tick (sense + supervisor + controller), µs.
    pub controller_p50_us: f64,
    pub controller_p99_us: f64,
    pub controller_max_us: f64,
    /// Full loop (commands, source, controller, physics, telemetry) headless: sim s / wall s.
    pub full_loop_rtf: f64,
    /// The same model stepped raw by MuJoCo (mj_step replaying the full loop's torques):
    /// sim s / wall s.
    pub raw_mujoco_rtf: f64,
    /// full_loop_rtf / raw_mujoco_rtf.
    pub full_over_raw: f64,
    /// Repetitions; the RTFs are medians over them.
    pub repetitions: usize,
}

/// Runs the benchmark: `repetitions` interleaved pairs of full-loop and raw runs of
/// `sim_secs` each on the contact-surface scene (free-space moves above the surface).
pub fn control(sim_secs: f64, repetitions: usize) -> robot_bridge::Result<ControlBench> {
    let ticks = (sim_secs * 1000.0) as u64;
    let scene = paths::scene("contact_surface.xml");
    let mut full = Vec::new();
    let mut raw = Vec::new();
    let mut control_ns: Vec<u64> = Vec::with_capacity(ticks as usize * repetitions);
    for _ in 0..repetitions.max(1) {
        // Full loop.
        let mut cell = SimCell::new(CellConfig::new(&scene))?;
        let start = cell.state().base_from_ee;
        let mut gains = Gains::TABLE_I;
        gains.twist_limit[..3].fill(0.1);
        let mut tour = GoalTour::square_around(start, gains, sim_secs / 5.0);
        let ring = TelemetryRing::new(ticks as usize);
        let stats = LoopStats::default();
        let cfg = LoopConfig {
            max_ticks: Some(ticks),
            ..LoopConfig::default()
        };
        let io = LoopIo {
            telemetry: Some(&ring),
            stats: Some(&stats),
            ..LoopIo::default()
        };
        let t0 = Instant::now();
        runtime::run(&mut cell, Some(&mut tour), &cfg, io);
        let wall = t0.elapsed().as_secs_f64();
        full.push(sim_secs / wall);

        // Controller compute per tick, on the same motion, tick by tick.
        let mut cell = SimCell::new(CellConfig::new(&scene))?;
        let mut tour = GoalTour::square_around(start, gains, sim_secs / 5.0);
        let cfg = LoopConfig {
            max_ticks: Some(1),
            ..LoopConfig::default()
        };
        for _ in 0..ticks {
            runtime::run(&mut cell, Some(&mut tour), &cfg, LoopIo::default());
            control_ns.push(cell.last_control_ns());
        }

        // Raw MuJoCo stepping of the same model, replaying the full loop's torques: the same
        // motion, with MuJoCo's work alone.
        let mut torques = Vec::with_capacity(ticks as usize);
        while let Some(s) = ring.pop() {
            torques.push(s.state.tau_cmd);
        }
        let mut cell = SimCell::new(CellConfig::new(&scene))?;
        let t0 = Instant::now();
        for tau in &torques {
            cell.step_raw(tau);
        }
        raw.push(sim_secs / t0.elapsed().as_secs_f64());
    }
    control_ns.sort_unstable();
    let full_loop_rtf = median(full);
    let raw_mujoco_rtf = median(raw);
    Ok(ControlBench {
        sim_secs,
        controller_p50_us: percentile(&control_ns, 0.5),
        controller_p99_us: percentile(&control_ns, 0.99),
        controller_max_us: percentile(&control_ns, 1.0),
        full_loop_rtf,
        raw_mujoco_rtf,
        full_over_raw: full_loop_rtf / raw_mujoco_rtf,
        repetitions: repetitions.max(1),
    })
}
