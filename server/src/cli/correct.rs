//! `studio correct`: the correction loop headless, as the studio runs it live (paper
//! Sec. V-E). The policy runs one trial; when it stops with a correction request, the task's
//! scripted correction plays the technician from the failed state (recorded to an MCAP file),
//! the correction is folded into a new version of the policy (written to `--out`), and the
//! new version runs the same trial again. Tune on seeds below 100; evaluate the corrected
//! policy with `studio eval` on seeds from 1000.

use std::path::PathBuf;

use anyhow::Context;
use robot_bridge::Robot;

use super::args::{TasksDir, TrialArgs};
use crate::drive::Demonstrator;
use crate::eval::{
    Method, TrialOptions, read_policy, run_trial, run_trial_keeping_cell, stage_trial,
};
use crate::recording::{RecorderOptions, read_recording};
use crate::session::Session;
use crate::studio::MAX_CORRECTION_SECS;
use crate::teach::{CorrectError, correct_in_scene};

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
    let script = task.correction(&args.correction)?.steps.clone();
    let graph = read_policy(&args.policy)?;
    crate::eval::check_policy_for_task(&graph, &task)?;
    let recording = args
        .recording
        .clone()
        .unwrap_or_else(|| args.out.with_extension("correction.mcap"));
    if args.out.exists() {
        anyhow::bail!("--out: {} exists; nothing was run", args.out.display());
    }

    // 1. The run, to its failure.
    let (before, cell) = run_trial_keeping_cell(
        &task,
        &args.variant,
        &graph,
        Method::Ec,
        args.seed,
        opts.clone(),
    )?;
    let Some(request) = before.correction.clone() else {
        anyhow::bail!(
            "{} seed {}: the run {} without asking for a correction; nothing to correct{}",
            args.variant,
            args.seed,
            if before.success {
                "succeeded"
            } else {
                "failed"
            },
            before
                .failure
                .as_ref()
                .map(|f| format!(" ({f})"))
                .unwrap_or_default()
        );
    };
    eprintln!("the run asked for a correction: {}", request.message);

    // 2. The scripted technician, from where the robot holds, seeing the scene.
    let tcp = cell.state().base_from_ee.translation.vector;
    let steps =
        crate::tasks::resolve_fixture_moves(&script, tcp, |b| cell.ground_truth_body_pose(b))
            .map_err(|e| anyhow::anyhow!("corrections '{}': {e}", args.correction))?;
    let mut person = Demonstrator::new(steps, cell.config().hand.stiffness_n_per_m, 0.0, args.seed);
    let mut session = Session::headless(cell);
    session
        .start_recording(
            &recording,
            RecorderOptions::with_metadata([
                ("kind", "correction".to_string()),
                ("task", task.file.name.clone()),
                ("variant", args.variant.clone()),
                ("seed", args.seed.to_string()),
                ("node", request.node.clone()),
                ("correction", args.correction.clone()),
            ]),
        )
        .with_context(|| format!("--recording {}", recording.display()))?;
    session.run(Some(&mut person), (MAX_CORRECTION_SECS * 1000.0) as u64)?;
    session.stop_recording()?;
    if let Some(p) = &person.problem {
        anyhow::bail!(
            "the scripted correction '{}' did not finish: {p}",
            args.correction
        );
    }
    let shown = read_recording(&recording)?.demonstration;

    // 3. Folded in, the reference image taken in the trial's scene as it was staged.
    let origin = (
        recording
            .file_name()
            .map(|n| n.to_string_lossy().into_owned()),
        None,
    );
    let scene = || Ok(stage_trial(&task, &args.variant, args.seed, &opts)?.0);
    let corrected = correct_in_scene(scene, &graph, &request.node, &request, &shown, origin)
        .map_err(|e| match e {
            CorrectError::Refused(r) => anyhow::anyhow!("the correction was refused: {r}"),
            CorrectError::Cell(e) => e.context("folding the correction in"),
        })?;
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
