//! `studio`: EC Studio's command line — the server, teaching, evaluation, benchmarks,
//! experiments, recordings. Each subcommand lives in `cli/`.

use clap::Parser;
use studio_server::cli::{Cli, run};

fn main() -> anyhow::Result<()> {
    if std::env::var_os("XDG_RUNTIME_DIR").is_none() {
        // Mesa's Vulkan driver probes for a Wayland display when the renderer opens, and
        // libwayland prints "error: XDG_RUNTIME_DIR is invalid or not set" to stderr on a
        // headless machine — once per camera frame source, so once per trial. With the
        // variable pointing at a folder without a display socket the probe fails quietly.
        // SAFETY: the first statement of `main`: no other thread exists yet to read the
        // environment while it is written.
        unsafe { std::env::set_var("XDG_RUNTIME_DIR", std::env::temp_dir()) };
    }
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
