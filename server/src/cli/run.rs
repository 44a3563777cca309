//! `studio run`: one trial of a policy (or a baseline) on a task variant, with its outcome in
//! words or as JSON, optionally recorded and plotted.

use std::path::PathBuf;

use anyhow::Context;

use super::args::{PolicyArgs, TasksDir, TrialArgs};
use crate::eval::{TrialOptions, run_trial};
use crate::plot;

/// Run a policy once on a task variant (start pose and fixtures perturbed by the seed).
#[derive(clap::Args, Debug)]
pub struct Args {
    #[command(flatten)]
    policy: PolicyArgs,
    #[arg(long)]
    task: String,
    #[arg(long)]
    variant: String,
    #[arg(long, default_value_t = 0)]
    seed: u64,
    #[arg(long)]
    json: bool,
    #[command(flatten)]
    tasks: TasksDir,
    #[command(flatten)]
    trial: TrialArgs,
    /// Record the run to this MCAP file.
    #[arg(long)]
    record: Option<PathBuf>,
    /// Draw the run's contact force against time, with the nodes and the wrench limit, to
    /// this PNG.
    #[arg(long)]
    plot: Option<PathBuf>,
}

/// Runs the subcommand.
pub fn run(args: Args) -> anyhow::Result<()> {
    let opts = TrialOptions {
        record: args.record.clone(),
        trace: args.plot.is_some(),
        ..args.trial.options()?
    };
    args.policy.check()?;
    let mut t = args.tasks.task(&args.task)?;
    args.trial.apply_to(&mut t)?;
    t.variant(&args.variant)?;
    let work = tempfile::tempdir().context("creating a work folder")?;
    let g = args.policy.policy(&t, work.path())?;
    let o = run_trial(&t, &args.variant, &g, args.policy.method(), args.seed, opts)?;
    if let Some(p) = &args.plot {
        plot::run_png(&o, &t.file.name, p)?;
        eprintln!("wrote {}", p.display());
    }
    if args.json {
        println!("{}", serde_json::to_string_pretty(&o)?);
        return Ok(());
    }
    println!(
        "{} on {} seed {}: {} ({:.1} s simulated, {:.1} s wall; max force {:.1} N, \
         {:.0} % of F_m, in {})",
        args.policy.describe(),
        args.variant,
        args.seed,
        if o.success { "success" } else { "failure" },
        o.sim_secs,
        o.wall_secs,
        o.force.max_force_n,
        100.0 * o.force.max_ratio,
        o.force_node.as_deref().unwrap_or("no node")
    );
    if let Some(f) = &o.failure {
        println!("  {f}");
    }
    if let Some(r) = &o.correction {
        println!("  correction requested: {}", r.message);
    }
    Ok(())
}
