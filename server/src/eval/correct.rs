//! A scripted correction, headless: the policy runs a trial to its correction request, the
//! task's scripted technician answers from where the robot holds (recorded), and the answer is
//! folded into a new version of the policy — `studio correct`'s loop, and how a suite makes
//! its corrected policies.

use std::path::Path;

use anyhow::Context;
use lfd::executor::CorrectionRequest;
use lfd::policy::PolicyGraph;
use robot_bridge::Robot;

use super::method::Method;
use super::trial::{TrialOptions, TrialOutcome, run_trial_keeping_cell, stage_trial};
use crate::drive::Demonstrator;
use crate::recording::{RecorderOptions, read_recording};
use crate::session::Session;
use crate::studio::MAX_CORRECTION_SECS;
use crate::tasks::Task;
use crate::teach::{CorrectError, Corrected, correct_in_scene};

/// What a scripted correction did: the run before it, its request, the folded correction.
#[derive(Debug)]
pub struct ScriptedCorrection {
    pub before: TrialOutcome,
    pub request: CorrectionRequest,
    pub corrected: Corrected,
}

/// Runs `graph` on `variant` with `seed` until it asks for a correction, plays the task's
/// scripted correction `correction` from there (recorded to `recording`) and folds it in.
/// Refused, naming why, when the run does not ask or the correction does not finish.
pub fn scripted_correction(
    task: &Task,
    variant: &str,
    graph: &PolicyGraph,
    seed: u64,
    correction: &str,
    opts: &TrialOptions,
    recording: &Path,
) -> anyhow::Result<ScriptedCorrection> {
    task.variant(variant)?;
    let script = task.correction(correction)?.steps.clone();
    super::check_policy_for_task(graph, task)?;

    // 1. The run, to its failure.
    let (before, cell) =
        run_trial_keeping_cell(task, variant, graph, Method::Ec, seed, opts.clone())?;
    let Some(request) = before.correction.clone() else {
        anyhow::bail!(
            "{variant} seed {seed}: the run {} without asking for a correction; nothing to \
             correct{}",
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
    // 2. The scripted technician, from where the robot holds, seeing the scene.
    let tcp = cell.state().base_from_ee.translation.vector;
    let steps =
        crate::tasks::resolve_fixture_moves(&script, tcp, |b| cell.ground_truth_body_pose(b))
            .map_err(|e| anyhow::anyhow!("corrections '{correction}': {e}"))?;
    let mut person = Demonstrator::new(steps, cell.config().hand.stiffness_n_per_m, 0.0, seed);
    let mut session = Session::headless(cell);
    session
        .start_recording(
            recording,
            RecorderOptions::with_metadata([
                ("kind", "correction".to_string()),
                ("task", task.file.name.clone()),
                ("variant", variant.to_string()),
                ("seed", seed.to_string()),
                ("node", request.node.clone()),
                ("correction", correction.to_string()),
            ]),
        )
        .with_context(|| format!("the correction's recording {}", recording.display()))?;
    session.run(Some(&mut person), (MAX_CORRECTION_SECS * 1000.0) as u64)?;
    session.stop_recording()?;
    if let Some(p) = &person.problem {
        anyhow::bail!("the scripted correction '{correction}' did not finish: {p}");
    }
    let shown = read_recording(recording)?.demonstration;

    // 3. Folded in, the reference image taken in the trial's scene as it was staged.
    let origin = (
        recording
            .file_name()
            .map(|n| n.to_string_lossy().into_owned()),
        None,
    );
    let scene = || Ok(stage_trial(task, variant, seed, opts)?.0);
    let corrected = correct_in_scene(scene, graph, &request.node, &request, &shown, origin)
        .map_err(|e| match e {
            CorrectError::Refused(r) => anyhow::anyhow!("the correction was refused: {r}"),
            CorrectError::Cell(e) => e.context("folding the correction in"),
        })?;
    Ok(ScriptedCorrection {
        before,
        request,
        corrected,
    })
}
