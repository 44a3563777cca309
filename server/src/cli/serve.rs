//! `studio serve`: the server with the simulated cell, paced to the wall clock.

use std::net::SocketAddr;
use std::path::PathBuf;

use anyhow::Context;

use crate::store::DataDir;
use crate::{http, paths};

/// Run the studio server with the simulated cell.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Address to listen on.
    #[arg(long, default_value = "127.0.0.1:8080")]
    addr: SocketAddr,
    /// Scene file (MJCF) of the cell.
    #[arg(long)]
    scene: Option<PathBuf>,
    /// The data folder: the catalogue, recordings and policies (default: `ec-studio` in the
    /// user's data directory, `~/.local/share/ec-studio` on Linux).
    #[arg(long)]
    data_dir: Option<PathBuf>,
}

/// Runs the subcommand.
pub fn run(args: Args) -> anyhow::Result<()> {
    let scene = args.scene.unwrap_or_else(|| paths::scene("cell.xml"));
    let rt = tokio::runtime::Runtime::new().context("starting the async runtime")?;
    let data_dir = args.data_dir.unwrap_or_else(DataDir::default_root);
    rt.block_on(http::serve(args.addr, scene, data_dir))
}
