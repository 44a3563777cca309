//! `studio demo`: a task's scripted demonstration recorded through the teaching hand; the
//! summary as JSON.

use std::path::PathBuf;

use super::args::{DemoArgs, TasksDir};
use crate::tasks::load_task;
use crate::teach::record_demo;

/// Record a task's scripted demonstration (through the kinesthetic teaching hand).
#[derive(clap::Args, Debug)]
pub struct Args {
    /// The task (its folder under the tasks folder).
    #[arg(long)]
    task: String,
    /// Variant (default: the one the task's demo is written for).
    #[arg(long)]
    variant: Option<String>,
    #[command(flatten)]
    demo_args: DemoArgs,
    #[arg(long)]
    out: PathBuf,
    #[command(flatten)]
    tasks: TasksDir,
}

/// Runs the subcommand.
pub fn run(args: Args) -> anyhow::Result<()> {
    let t = load_task(&args.tasks.path().join(&args.task))?;
    let variant = args.variant.unwrap_or_else(|| t.file.demo.variant.clone());
    let summary = record_demo(&t, &variant, &args.demo_args.options(&t)?, &args.out)?;
    println!("{}", serde_json::to_string_pretty(&summary)?);
    if let Some(p) = &summary.problem {
        anyhow::bail!("the demonstration did not go as scripted: {p}");
    }
    if let Some(stage) = summary.unreached_stage() {
        anyhow::bail!(
            "the demonstration did not do the task (stage '{stage}' not reached); the recording \
             is kept in {}, but teach from another --seed",
            args.out.display()
        );
    }
    Ok(())
}
