//! `studio serve`: the server with the simulated cell, paced to the wall clock.

use std::net::SocketAddr;
use std::path::PathBuf;

use anyhow::Context;

use super::args::TasksDir;
use crate::http::{self, StartWith};
use crate::store::DataDir;
use crate::studio::LoadRequest;
use crate::tasks::Sensor;

/// Run the studio server with the simulated cell.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Address to listen on.
    #[arg(long, default_value = "127.0.0.1:8080")]
    addr: SocketAddr,
    /// The task loaded at start.
    #[arg(long, default_value = "insertion_puzzle", conflicts_with = "scene")]
    task: String,
    /// Its variant (default: the one its demonstration is given on).
    #[arg(long, conflicts_with = "scene")]
    variant: Option<String>,
    /// A bare scene file (MJCF) instead of a task: nothing loaded.
    #[arg(long)]
    scene: Option<PathBuf>,
    #[command(flatten)]
    tasks: TasksDir,
    /// The data folder: the catalogue, recordings and policies (default: `ec-studio` in the
    /// user's data directory, `~/.local/share/ec-studio` on Linux).
    #[arg(long)]
    data_dir: Option<PathBuf>,
    /// Run the simulated cell this many times faster than real time (1: real time).
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u32).range(1..=20))]
    speed: u32,
}

/// Runs the subcommand.
pub fn run(args: Args) -> anyhow::Result<()> {
    let start = match args.scene {
        Some(scene) => StartWith::Scene(scene),
        None => {
            // Checked before anything starts: a bad name is named, with the tasks there are.
            let task = args.tasks.task(&args.task)?;
            if let Some(v) = &args.variant {
                task.variant(v)
                    .map_err(|e| anyhow::anyhow!("--variant: {e}"))?;
            }
            StartWith::Task(LoadRequest {
                task: args.task,
                variant: args.variant,
                seed: 0,
                sensor: Sensor::Wrist,
            })
        }
    };
    let rt = tokio::runtime::Runtime::new().context("starting the async runtime")?;
    let data_dir = args.data_dir.unwrap_or_else(DataDir::default_root);
    let pacing = match args.speed {
        1 => robot_bridge::Pacing::RealTime,
        factor => robot_bridge::Pacing::Accelerated { factor },
    };
    rt.block_on(http::serve(
        args.addr,
        start,
        args.tasks.path(),
        data_dir,
        pacing,
    ))
}
