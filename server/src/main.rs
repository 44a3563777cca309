//! `studio`: EC Studio's command line — the server, benchmarks, experiments, recordings.

use std::net::SocketAddr;
use std::path::PathBuf;

use anyhow::Context;
use clap::{Parser, Subcommand};
use studio_server::{app, bench, experiments, paths, plot, record};

#[derive(Parser, Debug)]
#[command(
    name = "studio",
    version,
    about = "EC Studio: teach contact-rich skills from one demonstration"
)]
struct Cli {
    #[command(subcommand)]
    command: Cmd,
}

#[derive(Subcommand, Debug)]
enum Cmd {
    /// Run the studio server with the simulated cell.
    Serve {
        /// Address to listen on.
        #[arg(long, default_value = "127.0.0.1:8080")]
        addr: SocketAddr,
        /// Scene file (MJCF) of the cell.
        #[arg(long)]
        scene: Option<PathBuf>,
        /// Where recordings go.
        #[arg(long, default_value = "recordings")]
        recordings: PathBuf,
    },
    /// Benchmarks.
    Bench {
        #[command(subcommand)]
        what: BenchCmd,
    },
    /// Experiments of the paper in the simulated cell.
    Experiment {
        #[command(subcommand)]
        what: ExperimentCmd,
    },
    /// Record a short free-space run of the cell to an MCAP file.
    Record {
        /// Output file.
        #[arg(long)]
        out: PathBuf,
        /// Length of the run, s.
        #[arg(long, default_value_t = 5.0)]
        secs: f64,
    },
}

#[derive(Subcommand, Debug)]
enum BenchCmd {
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
}

#[derive(Subcommand, Debug)]
enum ExperimentCmd {
    /// Paper Fig. 8: contact force under wrench limits 5/10 N and stiffness 500–2500 N/m.
    ContactForce {
        /// Print JSON (without the curves).
        #[arg(long)]
        json: bool,
        /// Write the ten force curves to this PNG.
        #[arg(long)]
        plot: Option<PathBuf>,
    },
}

fn main() -> anyhow::Result<()> {
    tracing_subscriber::fmt()
        .with_env_filter(
            tracing_subscriber::EnvFilter::try_from_default_env().unwrap_or_else(|_| "info".into()),
        )
        .with_writer(std::io::stderr)
        .init();
    let cli = Cli::parse();
    match cli.command {
        Cmd::Serve {
            addr,
            scene,
            recordings,
        } => {
            let scene = scene.unwrap_or_else(|| paths::scene("cell.xml"));
            let rt = tokio::runtime::Runtime::new().context("starting the async runtime")?;
            rt.block_on(app::serve(addr, scene, recordings))
        }
        Cmd::Bench {
            what:
                BenchCmd::Control {
                    json,
                    secs,
                    repetitions,
                },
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
            Ok(())
        }
        Cmd::Experiment {
            what: ExperimentCmd::ContactForce { json, plot: png },
        } => {
            let cases = experiments::contact_force::run_all(&Default::default())?;
            if let Some(p) = &png {
                plot::contact_force_png(&cases, p)?;
                eprintln!("wrote {}", p.display());
            }
            if json {
                let summary: Vec<_> = cases
                    .iter()
                    .map(|c| {
                        serde_json::json!({
                            "wrench_limit_n": c.wrench_limit_n,
                            "stiffness_n_per_m": c.stiffness_n_per_m,
                            "contact_time_secs": c.contact_time_secs,
                            "steady_force_n": c.steady_force_n,
                            "peak_force_n": c.peak_force_n,
                        })
                    })
                    .collect();
                println!("{}", serde_json::to_string_pretty(&summary)?);
            } else {
                for c in &cases {
                    println!(
                        "F_m {:>4.1} N  K {:>6.0} N/m  steady {:>6.2} N  peak {:>6.2} N",
                        c.wrench_limit_n, c.stiffness_n_per_m, c.steady_force_n, c.peak_force_n
                    );
                }
            }
            Ok(())
        }
        Cmd::Record { out, secs } => {
            let n = record::free_space_run(&paths::scene("cell.xml"), &out, secs)?;
            eprintln!("wrote {} ({n} ticks)", out.display());
            Ok(())
        }
    }
}
