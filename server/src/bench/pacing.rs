//! `studio bench pacing`: how late the paced 1 kHz loop starts its ticks and how many miss
//! their deadline, with the loop as it was ([`RealTimeOptions::PLAIN`]) and as the studio runs
//! it ([`RealTimeOptions::STUDIO`]), idle and with the other cores busy — measured side by side
//! in one run, each on a fresh thread.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

use robot_bridge::{
    CellConfig, LatenessHistogram, LatenessSummary, LoopConfig, LoopIo, LoopStats, Pacing,
    RealTimeGrant, RealTimeOptions, SimCell, prepare_thread, runtime, unlock_memory,
};
use serde::Serialize;

use crate::paths;

/// One paced run.
#[derive(Debug, Clone, Serialize)]
pub struct PacingRun {
    /// `plain` or `studio`.
    pub options: &'static str,
    /// Busy threads beside the loop (0: idle).
    pub load_threads: usize,
    pub secs: f64,
    pub ticks: u64,
    /// Ticks whose work ended after their deadline.
    pub overruns: u64,
    pub overruns_per_min: f64,
    /// How late ticks started, µs.
    pub lateness: LatenessSummary,
    /// The longest tick's own work, µs.
    pub max_compute_us: f64,
    pub mean_compute_us: f64,
    /// What the system granted of the options.
    pub grant: RealTimeGrant,
}

/// The benchmark's result: every run, in the order run.
#[derive(Debug, Clone, Serialize)]
pub struct PacingBench {
    pub scene: String,
    pub cores: usize,
    pub runs: Vec<PacingRun>,
}

/// Runs the paced loop holding the cell on `cell.xml` for `secs` per run: plain then `studio`
/// options (normally [`RealTimeOptions::STUDIO`]), idle and then with `load_threads` threads each running a headless cell as fast as
/// it can (an evaluation beside the live cell).
pub fn pacing(
    secs: f64,
    load_threads: usize,
    studio: RealTimeOptions,
) -> robot_bridge::Result<PacingBench> {
    let scene = paths::scene("cell.xml");
    let mut runs = Vec::new();
    for load in [0, load_threads] {
        let stop = Arc::new(AtomicBool::new(false));
        let mut busy = Vec::new();
        for _ in 0..load {
            let cell = SimCell::new(CellConfig::new(&scene))?;
            let stop = Arc::clone(&stop);
            busy.push(std::thread::spawn(move || busy_cell(cell, &stop)));
        }
        for (name, opts) in [("plain", RealTimeOptions::PLAIN), ("studio", studio)] {
            runs.push(paced_run(&scene, name, opts, load, secs)?);
        }
        stop.store(true, Ordering::Relaxed);
        for b in busy {
            let _ = b.join();
        }
    }
    Ok(PacingBench {
        scene: scene.display().to_string(),
        cores: std::thread::available_parallelism().map_or(1, |n| n.get()),
        runs,
    })
}

/// A headless cell ticking free-running until `stop`.
fn busy_cell(mut cell: SimCell, stop: &AtomicBool) {
    let cfg = LoopConfig {
        max_ticks: Some(1000),
        ..LoopConfig::default()
    };
    while !stop.load(Ordering::Relaxed) {
        runtime::run::<_, dyn runtime::SetpointSource>(&mut cell, None, &cfg, LoopIo::default());
    }
}

fn paced_run(
    scene: &std::path::Path,
    name: &'static str,
    opts: RealTimeOptions,
    load_threads: usize,
    secs: f64,
) -> robot_bridge::Result<PacingRun> {
    let mut cell = SimCell::new(CellConfig::new(scene))?;
    let ticks = (secs * 1000.0).round() as u64;
    let handle = std::thread::Builder::new()
        .name("bench-1khz".into())
        .spawn(move || {
            let grant = prepare_thread(&opts);
            let stats = LoopStats::default();
            let lateness = LatenessHistogram::default();
            let cfg = LoopConfig {
                pacing: Pacing::RealTime,
                max_ticks: Some(ticks),
                realtime: opts,
                ..LoopConfig::default()
            };
            let io = LoopIo {
                stats: Some(&stats),
                lateness: Some(&lateness),
                ..LoopIo::default()
            };
            let t0 = Instant::now();
            let report = runtime::run::<_, dyn runtime::SetpointSource>(&mut cell, None, &cfg, io);
            let wall = t0.elapsed().as_secs_f64();
            if grant.memory_locked {
                unlock_memory();
            }
            (report, lateness.summary(), grant, wall)
        })
        .map_err(|_| robot_bridge::Error::LoopStopped)?;
    let (report, lateness, grant, wall) = handle
        .join()
        .map_err(|_| robot_bridge::Error::LoopStopped)?;
    Ok(PacingRun {
        options: name,
        load_threads,
        secs: wall,
        ticks: report.ticks,
        overruns: report.overruns,
        overruns_per_min: report.overruns as f64 * 60.0 / wall.max(1e-9),
        lateness,
        max_compute_us: report.max_compute_ns as f64 / 1000.0,
        mean_compute_us: report.mean_compute_ns as f64 / 1000.0,
        grant,
    })
}
