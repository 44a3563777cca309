//! `studio bench`: the controller's compute per tick and the loop's real-time factor; our TVD
//! against the `tv1d` crate.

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
