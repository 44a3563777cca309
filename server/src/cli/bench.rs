//! `studio bench`: the controller's compute per tick and the loop's real-time factor; the
//! paced loop's lateness; what stream viewers cost; a camera frame; our TVD against the
//! `tv1d` crate.

use crate::bench;

/// Benchmarks.
#[derive(clap::Subcommand, Debug)]
pub enum Args {
    /// Controller compute per tick, the full loop's real-time factor and raw MuJoCo stepping.
    Control {
        /// Print JSON.
        #[arg(long)]
        json: bool,
        /// Simulated seconds per run.
        #[arg(long, default_value_t = 10.0)]
        secs: f64,
        /// Repetitions (medians are reported).
        #[arg(long, default_value_t = 5)]
        repetitions: usize,
    },
    /// How late the paced 1 kHz loop starts its ticks and how many overrun, with the loop's
    /// real-time measures off and on, idle and with the other cores busy.
    Pacing {
        #[arg(long)]
        json: bool,
        /// Wall-clock seconds per run (four runs).
        #[arg(long, default_value_t = 60.0)]
        secs: f64,
        /// Busy threads beside the loop in the loaded runs (default: one per core).
        #[arg(long)]
        load: Option<usize>,
        /// The studio options' spin window, µs (default: the studio's own).
        #[arg(long)]
        spin_us: Option<u64>,
    },
    /// What WebSocket viewers cost the robot: the paced loop's overruns without and with
    /// `--clients` viewers of `/api/v1/stream`, the event → client latency, memory.
    Stream {
        #[arg(long)]
        json: bool,
        /// Viewers in the second phase.
        #[arg(long, default_value_t = 50)]
        clients: usize,
        /// Wall-clock seconds per phase (two phases).
        #[arg(long, default_value_t = 30.0)]
        secs: f64,
    },
    /// One 640×480 colour + depth frame of the wrist camera with read-back (median over
    /// `--frames`), and the renderer's first frame.
    Render {
        #[arg(long)]
        json: bool,
        #[arg(long, default_value_t = 50)]
        frames: usize,
    },
    /// One visual-alignment iteration (SIFT + FLANN ratio-test matching + PnP RANSAC) on
    /// 640×480 frames of a textured scene around a lifted reference, with its pose error.
    Align {
        #[arg(long)]
        json: bool,
        #[arg(long, default_value_t = 20)]
        iterations: usize,
    },
    /// Condat TVD ns/sample against the tv1d crate, and a 60 s segmentation.
    Tvd {
        #[arg(long)]
        json: bool,
        #[arg(long, default_value_t = 1_000_000)]
        samples: usize,
        #[arg(long, default_value_t = 7)]
        repetitions: usize,
    },
}

/// Runs the subcommand.
pub fn run(args: Args) -> anyhow::Result<()> {
    match args {
        Args::Control {
            json,
            secs,
            repetitions,
        } => {
            let b = bench::control(secs, repetitions)?;
            if json {
                println!("{}", serde_json::to_string_pretty(&b)?);
            } else {
                println!(
                    "controller compute per tick: p50 {:.2} µs, p99 {:.2} µs (max {:.1} µs)",
                    b.controller_p50_us, b.controller_p99_us, b.controller_max_us
                );
                println!(
                    "full loop headless: {:.1}× real time; raw MuJoCo: {:.1}× real time; ratio {:.0} %",
                    b.full_loop_rtf,
                    b.raw_mujoco_rtf,
                    100.0 * b.full_over_raw
                );
            }
        }
        Args::Pacing {
            json,
            secs,
            load,
            spin_us,
        } => {
            if !(secs.is_finite() && secs > 0.0 && secs <= 3600.0) {
                anyhow::bail!("--secs: {secs} is not a duration in (0, 3600] s");
            }
            let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
            let load = load.unwrap_or(cores);
            if load > 64 {
                anyhow::bail!("--load: {load} busy threads is more than 64");
            }
            eprintln!(
                "pacing: 4 runs of {secs} s (plain and studio options, idle and with {load} busy threads)"
            );
            let mut studio = robot_bridge::RealTimeOptions::STUDIO;
            if let Some(s) = spin_us {
                if s > 1000 {
                    anyhow::bail!("--spin-us: {s} µs is longer than the 1000 µs period");
                }
                studio.spin_us = s;
            }
            let b = bench::pacing(secs, load, studio)?;
            if json {
                println!("{}", serde_json::to_string_pretty(&b)?);
            } else {
                println!(
                    "{:<7} {:>4} {:>8} {:>9} {:>8} {:>8} {:>8} {:>8}  refused",
                    "options",
                    "load",
                    "ticks",
                    "overruns",
                    "p50 µs",
                    "p99 µs",
                    "p99.9 µs",
                    "max µs"
                );
                for r in &b.runs {
                    println!(
                        "{:<7} {:>4} {:>8} {:>9} {:>8.0} {:>8.0} {:>8.0} {:>8.0}  {}",
                        r.options,
                        r.load_threads,
                        r.ticks,
                        r.overruns,
                        r.lateness.p50_us,
                        r.lateness.p99_us,
                        r.lateness.p999_us,
                        r.lateness.max_us,
                        if r.grant.refused.is_empty() {
                            "-".to_string()
                        } else {
                            r.grant.refused.join("; ")
                        }
                    );
                }
            }
        }
        Args::Stream {
            json,
            clients,
            secs,
        } => {
            if !(secs.is_finite() && (1.0..=3600.0).contains(&secs)) {
                anyhow::bail!("--secs: {secs} is not a duration in [1, 3600] s");
            }
            if clients == 0 || clients > 500 {
                anyhow::bail!("--clients: {clients} is not in 1..=500");
            }
            eprintln!(
                "stream: {secs} s with no viewer and {secs} s with {clients} viewers, in \
                 alternating windows of {} s",
                bench::STREAM_WINDOW_SECS
            );
            let b = bench::stream(clients, secs)?;
            if json {
                println!("{}", serde_json::to_string_pretty(&b)?);
            } else {
                println!(
                    "overruns: {} with no viewer {:?}, {} with {} {:?} ({} ticks each; \
                     permutation p = {:.3}); event → client p50 {:.1} ms, p99 {:.1} ms, max \
                     {:.1} ms; delivered {:.1} %; telemetry {:.1} Hz per client; RSS {:?} KiB",
                    b.idle.overruns,
                    b.idle.overruns_per_window,
                    b.viewed.overruns,
                    b.viewed.clients,
                    b.viewed.overruns_per_window,
                    b.viewed.ticks,
                    b.overruns_p_value,
                    b.latency_p50_ms,
                    b.latency_p99_ms,
                    b.latency_max_ms,
                    100.0 * b.delivered_share,
                    b.telemetry_hz,
                    b.rss_kib
                );
            }
        }
        Args::Render { json, frames } => {
            let b = bench::render(frames)?;
            if json {
                println!("{}", serde_json::to_string_pretty(&b)?);
            } else {
                println!(
                    "render {}×{} colour + depth with read-back on {}: median {:.2} ms (min \
                     {:.2}, max {:.2}) over {} frames; first frame {:.0} ms",
                    b.size_px.0,
                    b.size_px.1,
                    b.adapter,
                    b.median_ms,
                    b.min_ms,
                    b.max_ms,
                    b.frames,
                    b.first_frame_ms
                );
            }
        }
        Args::Align { json, iterations } => {
            let b = bench::align_bench(iterations)?;
            if json {
                println!("{}", serde_json::to_string_pretty(&b)?);
            } else {
                println!(
                    "align {}×{} (SIFT + match + PnP RANSAC): median {:.1} ms (min {:.1}, max \
                     {:.1}) over {} iterations, {:.0} inliers; error mean {:.3} mm {:.3}°, \
                     largest {:.3} mm {:.3}°; reference ({} features) {:.0} ms",
                    b.size_px.0,
                    b.size_px.1,
                    b.median_ms,
                    b.min_ms,
                    b.max_ms,
                    b.iterations,
                    b.median_inliers,
                    b.mean_error_mm,
                    b.mean_error_deg,
                    b.max_error_mm,
                    b.max_error_deg,
                    b.reference_features,
                    b.reference_ms
                );
            }
        }
        Args::Tvd {
            json,
            samples,
            repetitions,
        } => {
            let b = bench::tvd(samples, repetitions);
            if json {
                println!("{}", serde_json::to_string_pretty(&b)?);
            } else {
                println!(
                    "TVD on {} samples: ours {:.2} ns/sample, tv1d {:.2} ns/sample (ours/tv1d {:.2}); 60 s segmentation {:.2} ms",
                    b.samples,
                    b.ours_ns_per_sample,
                    b.tv1d_ns_per_sample,
                    b.ours_over_tv1d,
                    b.segmentation_60s_ms
                );
            }
        }
    }
    Ok(())
}
