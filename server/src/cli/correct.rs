//! `studio correct`: the correction loop headless, as the studio runs it live (paper
//! Sec. V-E). The policy runs one trial; when it stops with a correction request, the task's
//! scripted correction plays the technician from the failed state (recorded to an MCAP file),
//! the correction is folded into a new version of the policy (written to `--out`), and the
//! new version runs the same trial again. Tune on seeds below 100; evaluate the corrected
//! policy with `studio eval` on seeds from 1000.

use std::path::PathBuf;

use super::args::{TasksDir, TrialArgs};
use crate::eval::{
    Method, ScriptedCorrection, TrialOptions, read_policy, run_trial, scripted_correction,
};

/// Run a policy until it asks for a correction, answer it with the task's scripted
/// correction, and write the corrected policy.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// The policy to correct (a policy JSON file).
    #[arg(long)]
    policy: PathBuf,
    #[arg(long)]
    task: String,
    #[arg(long)]
    variant: String,
    /// The trial's seed (tune on seeds below 100).
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// The task's scripted correction to play (its `[[corrections]]` name).
    #[arg(long)]
    correction: String,
    /// Where the corrected policy goes.
    #[arg(long)]
    out: PathBuf,
    /// Where the correction's recording goes (default: beside `--out`, `.correction.mcap`).
    #[arg(long)]
    recording: Option<PathBuf>,
    /// Move the fixtures by `DX_M,DY_M,DYAW_DEG` for the trial (instead of the seeded draw).
    #[arg(long, value_delimiter = ',', value_name = "DX_M,DY_M,DYAW_DEG")]
    fixture_shift: Vec<f64>,
    /// Print what happened as JSON.
    #[arg(long)]
    json: bool,
    #[command(flatten)]
    tasks: TasksDir,
    #[command(flatten)]
    trial: TrialArgs,
}

/// Runs the subcommand.
pub fn run(args: Args) -> anyhow::Result<()> {
    let mut opts = args.trial.options()?;
    opts.fixture_shift = match args.fixture_shift.as_slice() {
        [] => None,
        [dx, dy, dyaw] if [dx, dy, dyaw].iter().all(|x| x.is_finite()) => {
            Some([*dx, *dy, dyaw.to_radians()])
        }
        other => anyhow::bail!("--fixture-shift: give DX_M,DY_M,DYAW_DEG, not {other:?}"),
    };
    let mut task = args.tasks.task(&args.task)?;
    args.trial.apply_to(&mut task)?;
    task.variant(&args.variant)?;
    task.correction(&args.correction)?;
    let graph = read_policy(&args.policy)?;
    crate::eval::check_policy_for_task(&graph, &task)?;
    let recording = args
        .recording
        .clone()
        .unwrap_or_else(|| args.out.with_extension("correction.mcap"));
    if args.out.exists() {
        anyhow::bail!("--out: {} exists; nothing was run", args.out.display());
    }
    let ScriptedCorrection {
        before,
        request,
        corrected,
    } = scripted_correction(
        &task,
        &args.variant,
        &graph,
        args.seed,
        &args.correction,
        &opts,
        &recording,
    )?;
    eprintln!("the run asked for a correction: {}", request.message);
    let f = &corrected.folded;
    crate::store::write_atomically(&args.out, f.graph.to_json().as_bytes())?;

    // 4. The same trial again, with the corrected policy.
    let after = run_trial(
        &task,
        &args.variant,
        &f.graph,
        Method::Ec,
        args.seed,
        TrialOptions {
            record: None,
            ..opts
        },
    )?;
    if args.json {
        println!(
            "{}",
            serde_json::to_string_pretty(&serde_json::json!({
                "request": request,
                "kind": f.kind,
                "node": f.node,
                "edges_added": f.edges_added,
                "summary": f.summary,
                "vision": corrected.vision,
                "policy": args.out,
                "recording": recording,
                "before": { "success": before.success, "failure": before.failure },
                "after": { "success": after.success, "failure": after.failure, "correction": after.correction },
            }))?
        );
        return Ok(());
    }
    println!(
        "{} seed {}: {} asked for a correction ({} instead of {:?})",
        args.variant, args.seed, request.node, request.observed, request.expected
    );
    println!("  correction '{}': {}", args.correction, f.summary);
    println!("  {}", corrected.vision);
    println!(
        "  wrote {} (version {}, from {}) and the correction's recording {}",
        args.out.display(),
        f.graph.version,
        f.graph.parent_version.unwrap_or(0),
        recording.display()
    );
    println!(
        "  the same trial again: {}{}",
        if after.success { "success" } else { "failure" },
        after
            .failure
            .as_ref()
            .map(|f| format!(" ({f})"))
            .unwrap_or_default()
    );
    Ok(())
}
