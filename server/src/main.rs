//! `studio`: EC Studio's command line — the server, teaching, evaluation, benchmarks,
//! experiments, recordings. Each subcommand lives in `cli/`.

use clap::Parser;
use studio_server::cli::{Cli, run};

fn main() -> anyhow::Result<()> {
    tracing_subscriber::fmt()
        .with_env_filter(
            tracing_subscriber::EnvFilter::try_from_default_env()
                .unwrap_or_else(|_| "info,mujoco=warn".into()),
        )
        .with_writer(std::io::stderr)
        .with_ansi(std::io::IsTerminal::is_terminal(&std::io::stderr()))
        .init();
    run(Cli::parse())
}
