//! `studio`, EC Studio's command line: one file per subcommand, each parsing its own arguments
//! and owning its output. `main.rs` parses and calls [`run`].

use clap::{Parser, Subcommand};

mod args;
mod bench;
mod correct;
mod demo;
mod eval;
mod experiment;
mod generate;
mod policy;
mod record;
mod run;
mod segment;
mod serve;
mod snapshot;
mod tasks;
mod teach;

/// The command line.
#[derive(Parser, Debug)]
#[command(
    name = "studio",
    version,
    about = "EC Studio: teach contact-rich skills from one demonstration"
)]
pub struct Cli {
    #[command(subcommand)]
    command: Cmd,
}

#[derive(Subcommand, Debug)]
enum Cmd {
    Serve(serve::Args),
    /// Benchmarks.
    Bench {
        #[command(subcommand)]
        what: bench::Args,
    },
    /// Experiments of the paper in the simulated cell.
    Experiment {
        #[command(subcommand)]
        what: experiment::Args,
    },
    Tasks(tasks::Args),
    /// Generate task variants from a family's numbers (puzzle gaps and ledges, drawer latch).
    Generate {
        #[command(subcommand)]
        what: generate::Args,
    },
    Demo(demo::Args),
    Segment(segment::Args),
    /// The policy graph format.
    Policy {
        #[command(subcommand)]
        what: policy::Args,
    },
    Teach(teach::Args),
    Run(run::Args),
    /// Run a policy until it asks for a correction, answer it with a task's scripted
    /// correction, and write the corrected policy (then run the same trial again).
    Correct(correct::Args),
    Eval(eval::Args),
    Record(record::Args),
    Snapshot(snapshot::Args),
}

/// Runs the subcommand `cli` asks for.
pub fn run(cli: Cli) -> anyhow::Result<()> {
    match cli.command {
        Cmd::Serve(a) => serve::run(a),
        Cmd::Bench { what } => bench::run(what),
        Cmd::Experiment { what } => experiment::run(what),
        Cmd::Tasks(a) => tasks::run(a),
        Cmd::Generate { what } => generate::run(what),
        Cmd::Demo(a) => demo::run(a),
        Cmd::Segment(a) => segment::run(a),
        Cmd::Policy { what } => policy::run(what),
        Cmd::Teach(a) => teach::run(a),
        Cmd::Run(a) => run::run(a),
        Cmd::Correct(a) => correct::run(a),
        Cmd::Eval(a) => eval::run(a),
        Cmd::Record(a) => record::run(a),
        Cmd::Snapshot(a) => snapshot::run(a),
    }
}
