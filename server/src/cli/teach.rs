//! `studio teach`: one demonstration (recorded, or the task's scripted one) segmented and
//! augmented by the robot in the cell; the policy graph written.

use std::path::PathBuf;

use anyhow::Context;

use super::args::{DemoArgs, TasksDir};
use crate::teach::teach;

/// Teach a task from one demonstration: segment it, let the robot augment the policy in
/// the cell, write the policy graph.
#[derive(clap::Args, Debug)]
pub struct Args {
    #[arg(long)]
    task: String,
    /// Variant the demonstration is (or was) made on (default: the task's demo variant).
    #[arg(long)]
    variant: Option<String>,
    /// A recorded demonstration (MCAP); without it, the task's scripted person demonstrates.
    #[arg(long)]
    demo: Option<PathBuf>,
    #[command(flatten)]
    demo_args: DemoArgs,
    /// Where the policy graph goes (JSON).
    #[arg(long)]
    out: PathBuf,
    #[command(flatten)]
    tasks: TasksDir,
    /// Print the teaching report as JSON.
    #[arg(long)]
    json: bool,
}

/// Runs the subcommand.
pub fn run(args: Args) -> anyhow::Result<()> {
    let t = args.tasks.task(&args.task)?;
    let variant = args.variant.unwrap_or_else(|| t.file.demo.variant.clone());
    t.variant(&variant)?;
    let work = args
        .out
        .parent()
        .map(|p| p.to_path_buf())
        .unwrap_or_else(|| PathBuf::from("."));
    let report = teach(
        &t,
        &variant,
        args.demo.as_deref(),
        &args.demo_args.options(&t)?,
        &work,
    )?;
    std::fs::write(&args.out, report.policy.to_json())
        .with_context(|| format!("writing {}", args.out.display()))?;
    if args.json {
        println!("{}", serde_json::to_string_pretty(&report)?);
    } else {
        println!(
            "{} segments → {} primitives: {}",
            report.segments,
            report.policy.nodes.len(),
            report
                .policy
                .nodes
                .iter()
                .map(|n| format!("{} {:?} (expects {:?})", n.id, n.kind, n.expected_event))
                .collect::<Vec<_>>()
                .join(", ")
        );
        println!("augmentation: {:.1} s of probing", report.augmentation_secs);
        println!("vision: {}", report.vision);
    }
    eprintln!("wrote {}", args.out.display());
    Ok(())
}
