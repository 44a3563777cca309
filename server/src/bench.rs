//! `studio bench control`: controller compute per tick, the full loop's real-time factor
//! headless, and the same model stepped raw in MuJoCo, measured side by side in one run.

use std::time::Instant;

use robot_bridge::{
    CellConfig, Gains, LoopConfig, LoopIo, LoopStats, Robot, SimCell, TelemetryRing, control_loop,
};
use serde::Serialize;

use crate::paths;
use crate::sources::GoalTour;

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

fn percentile(sorted: &[u64], p: f64) -> f64 {
    if sorted.is_empty() {
        return 0.0;
    }
    let i = ((sorted.len() - 1) as f64 * p).round() as usize;
    sorted[i] as f64 / 1000.0
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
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
        control_loop::run(&mut cell, Some(&mut tour), &cfg, io);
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
            control_loop::run(&mut cell, Some(&mut tour), &cfg, LoopIo::default());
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

/// Results of the TVD and segmentation benchmark.
#[derive(Debug, Clone, Serialize)]
pub struct TvdBench {
    pub samples: usize,
    /// Our Condat TVD, ns per sample (median of the repetitions).
    pub ours_ns_per_sample: f64,
    /// The `tv1d` crate's `condat` on the same input, ns per sample.
    pub tv1d_ns_per_sample: f64,
    /// ours / tv1d (below 1: ours is faster).
    pub ours_over_tv1d: f64,
    /// Largest difference between the two outputs (both solve the same problem).
    pub max_abs_difference: f64,
    /// Whole segmentation of a 60 s, 1 kHz demonstration, ms (median).
    pub segmentation_60s_ms: f64,
    pub repetitions: usize,
}

/// A noisy piecewise-constant force signal like a demonstration's (seeded).
fn force_signal(samples: usize) -> Vec<f64> {
    let mut noise = lfd::synthetic::Noise::new(17);
    let mut level = 0.0;
    (0..samples)
        .map(|k| {
            if k % 1500 == 0 {
                level = if level > 1.0 {
                    0.0
                } else {
                    5.0 + 15.0 * (noise.gauss().abs() / 3.0).min(1.0)
                };
            }
            level + 0.5 * noise.gauss()
        })
        .collect()
}

/// A 60 s demonstration of free-space and in-contact phases with rests, 1 kHz.
pub fn demonstration_60s() -> lfd::Demonstration {
    use lfd::synthetic::phase;
    let mut phases = Vec::new();
    for k in 0..10 {
        let s = if k % 2 == 0 { 1.0 } else { -1.0 };
        phases.push(phase(1.5, [0.05 * s, 0.03, -0.02 * s], 0.0, 0.0, 1.0));
        phases.push(phase(1.0, [0.0, 0.0, -0.02], 0.0, 12.0, 1.0));
        phases.push(phase(0.3, [0.0; 3], 0.0, 12.0, 1.0));
        phases.push(phase(1.5, [0.0; 3], 0.8 * s, 14.0, 1.0));
        phases.push(phase(
            1.0,
            [0.0, 0.0, 0.04],
            0.0,
            0.0,
            if k % 3 == 0 { 0.0 } else { 1.0 },
        ));
        phases.push(phase(0.7, [0.0; 3], 0.0, 0.0, 1.0));
    }
    lfd::synthetic::demonstration(&phases, 1000.0, 0.6, 5)
}

/// Runs the TVD benchmark on `samples` samples, `repetitions` interleaved times each.
pub fn tvd(samples: usize, repetitions: usize) -> TvdBench {
    let y = force_signal(samples);
    let lambda = lfd::SegmentationParams::default().tvd_lambda_n_s * 1000.0;
    let (mut ours, mut theirs, mut seg) = (Vec::new(), Vec::new(), Vec::new());
    let mut x = vec![0.0; samples];
    let mut max_diff = 0.0f64;
    let demo = demonstration_60s();
    let params = lfd::SegmentationParams::default();
    for _ in 0..repetitions.max(1) {
        let t0 = Instant::now();
        lfd::tvd::tvd_into(&y, lambda, &mut x);
        ours.push(t0.elapsed().as_nanos() as f64 / samples as f64);
        let t0 = Instant::now();
        let other = tv1d::condat(&y, lambda);
        theirs.push(t0.elapsed().as_nanos() as f64 / samples as f64);
        max_diff = x
            .iter()
            .zip(&other)
            .map(|(a, b)| (a - b).abs())
            .fold(max_diff, f64::max);
        let t0 = Instant::now();
        let s = lfd::segment(&demo, &params);
        seg.push(t0.elapsed().as_secs_f64() * 1e3);
        std::hint::black_box(s);
    }
    let ours_ns = median(ours);
    let tv1d_ns = median(theirs);
    TvdBench {
        samples,
        ours_ns_per_sample: ours_ns,
        tv1d_ns_per_sample: tv1d_ns,
        ours_over_tv1d: ours_ns / tv1d_ns,
        max_abs_difference: max_diff,
        segmentation_60s_ms: median(seg),
        repetitions: repetitions.max(1),
    }
}
