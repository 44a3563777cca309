//! A policy version run on the live cell as a job: the task variant staged (the fixtures
//! moved when asked), the run recorded, judged on ground truth between two ticks when it ends
//! and listed with its outcome; a correction the executor asks for is listed as an open
//! request, with what it expected and what it observed.

use std::sync::Arc;

use lfd::executor::{Executor, ExecutorConfig, Status};
use robot_bridge::Robot;
use serde::{Deserialize, Serialize};

use super::{LoadRequest, Studio, StudioError, close_recording};
use crate::drive::StepperSource;
use crate::eval::{MAX_TRIAL_SECS, Method, StageResult, judge};
use crate::recording::RecorderOptions;
use crate::session::{JobEnd, JobInfo, JobProgress, JobSpec, Tracked};
use crate::store::RecordingKind;
use crate::tasks::{Sensor, shift_fixtures};

/// What to run.
#[derive(Debug, Clone, Deserialize, utoipa::ToSchema)]
#[serde(deny_unknown_fields)]
pub struct ExecutionRequest {
    /// The policy version (its catalogue id).
    pub policy_id: i64,
    /// The variant to run on; default: the one loaded, when it is the policy's task, else the
    /// task's demonstration variant.
    pub variant: Option<String>,
    /// The episode's seed (default 0).
    #[serde(default)]
    pub seed: u64,
    /// Move the task's fixtures before the run: `[dx m, dy m, dyaw °]` in the base frame.
    pub fixture_shift: Option<[f64; 3]>,
}

/// What an execution did.
#[derive(Debug, Clone, Serialize)]
struct Outcome {
    success: bool,
    stages: Vec<StageResult>,
    nodes_run: Vec<String>,
    sim_secs: f64,
    /// The largest filtered force, N, and as a share of the wrench limit F_m.
    max_force_n: f64,
    max_force_ratio: f64,
    raw_peak_n: f64,
    /// What the wrist camera's alignment found, when the policy aligned: how far the scene is
    /// from where it was demonstrated, mm and °.
    #[serde(skip_serializing_if = "Option::is_none")]
    aligned: Option<Aligned>,
}

#[derive(Debug, Clone, Serialize)]
struct Aligned {
    shift_mm: f64,
    turn_deg: f64,
}

type Source = Tracked<StepperSource<Executor>>;

/// The executor's events as they come (`{"type": "node_started", "node", …}`, see
/// [`lfd::executor::ExecEvent`]).
fn events(s: &StepperSource<Executor>, from: usize) -> Vec<serde_json::Value> {
    s.executor_events
        .get(from..)
        .unwrap_or_default()
        .iter()
        .map(|(_, e)| serde_json::to_value(e).unwrap_or_default())
        .collect()
}

fn progress(s: &StepperSource<Executor>) -> (usize, usize) {
    let ended = s
        .executor_events
        .iter()
        .filter(|(_, e)| matches!(e, lfd::executor::ExecEvent::NodeEnded { .. }))
        .count();
    (ended, s.stepper.graph().nodes.len())
}

pub(super) fn start(studio: &Studio, req: &ExecutionRequest) -> Result<JobInfo, StudioError> {
    let c = studio.data.catalogue();
    let (version, policy) = studio.policy_graph(req.policy_id)?;
    let task_name = policy
        .task
        .clone()
        .ok_or_else(|| StudioError::Invalid(format!("policy {} names no task", req.policy_id)))?;
    let loaded = studio.loaded();
    let variant = match (&req.variant, &loaded) {
        (Some(v), _) => v.clone(),
        (None, Some(l)) if l.task.file.name == task_name => l.variant.clone(),
        (None, _) => {
            crate::tasks::find_task(studio.tasks_dir(), &task_name)?
                .file
                .demo
                .variant
        }
    };
    if let Some(s) = req.fixture_shift
        && !s.iter().all(|x| x.is_finite())
    {
        return Err(StudioError::Invalid(
            "fixture_shift: every value must be a finite number".into(),
        ));
    }
    let next_id = c.executions()?.last().map_or(1, |e| e.id + 1);
    let name = format!("execution-{next_id}");
    if c.recording(&name).is_ok() {
        return Err(StudioError::Conflict(format!(
            "recording '{name}' exists; the catalogue is not as this studio left it"
        )));
    }
    // The variant staged afresh, its fixtures moved when asked.
    studio.load(&LoadRequest {
        task: task_name.clone(),
        variant: Some(variant.clone()),
        seed: req.seed,
        sensor: Sensor::Wrist,
    })?;
    let loaded = studio.loaded().ok_or(StudioError::NoTask)?;
    if let Some([dx, dy, dyaw_deg]) = req.fixture_shift {
        let task = loaded.task.clone();
        studio
            .with_cell_and_viewer(|cell| {
                shift_fixtures(&task, cell, dx, dy, dyaw_deg.to_radians())
            })?
            .map_err(|e| StudioError::Invalid(format!("fixture_shift: {e:#}")))?;
    }
    let mut config = ExecutorConfig::for_profile(&loaded.profile, req.seed);
    config.node_timeout_secs = config.node_timeout_secs.min(MAX_TRIAL_SECS);
    // Free-space nodes that carry reference features align by the wrist camera, as in
    // `studio eval`: the fixtures may be anywhere the technician put them.
    let aligns = !crate::vision::reference_sizes(&policy).is_empty();
    let executor = if !aligns {
        Executor::new(policy, config)
    } else {
        let cam = studio
            .with_cell_and_viewer(crate::vision::WristCamera::of)?
            .map_err(|e| StudioError::Invalid(format!("the wrist camera: {e:#}")))?;
        Executor::with_aligners(policy, config, cam.aligners(crate::vision::MIN_SCORE))
    };
    let jp = Arc::new(JobProgress::default());
    let source = Tracked::new(
        StepperSource::new(executor, MAX_TRIAL_SECS),
        Arc::clone(&jp),
        progress,
        MAX_TRIAL_SECS + 10.0,
    )
    .with_log(events);
    let v = loaded.task.variant(&variant)?.clone();
    let setup = serde_json::json!({ "fixture_shift": req.fixture_shift });
    let data = Arc::clone(&studio.data);
    let options = RecorderOptions::with_metadata([
        ("kind", "execution".to_string()),
        ("task", task_name.clone()),
        ("variant", variant.clone()),
        ("seed", req.seed.to_string()),
        ("policy_id", req.policy_id.to_string()),
        ("policy_sha256", version.sha256.clone()),
    ]);
    let (policy_id, seed) = (req.policy_id, req.seed);
    let scene = loaded.task.scene(&v).display().to_string();
    // Listed first (a refused start deletes it again: nothing refers to it yet).
    let exec_id = c
        .add_execution(policy_id, &task_name, &variant, seed, &setup, None)?
        .id;
    let on_end = Box::new(move |end: JobEnd, ctx: &crate::session::JobContext| {
        let src = end
            .source
            .downcast::<Source>()
            .map_err(|_| "the job's source is not an execution")?;
        let exec = &src.inner;
        for (t, e) in &exec.executor_events {
            let _ = ctx.write_log(*t, "executor", serde_json::to_string(e).unwrap_or_default());
        }
        // The run is judged and listed even when its recording could not be closed.
        if let Err(e) = close_recording(ctx, &data) {
            tracing::error!(execution = exec_id, "{e}");
        }
        let (stages, stop, sim_secs) = ctx
            .with_cell(|cell| {
                (
                    StageResult::judge_all(&v, cell),
                    cell.state().stop,
                    cell.state().time_secs,
                )
            })
            .map_err(|e| format!("judging the execution: {e}"))?;
        let correction = match exec.stepper.status() {
            Status::NeedsCorrection(r) => Some((**r).clone()),
            _ => None,
        };
        let problem = if src.timed_out {
            Some(format!("the policy did not end within {MAX_TRIAL_SECS} s"))
        } else {
            exec.problem.clone()
        };
        let failure = judge(
            Method::Ec,
            &stages,
            correction.as_ref(),
            stop,
            problem.as_deref(),
        );
        let outcome = Outcome {
            success: failure.is_none(),
            stages,
            nodes_run: exec
                .executor_events
                .iter()
                .filter_map(|(_, e)| match e {
                    lfd::executor::ExecEvent::NodeStarted { node, .. } => Some(node.clone()),
                    _ => None,
                })
                .collect(),
            sim_secs,
            max_force_n: exec.force.record().max_force_n,
            max_force_ratio: exec.force.record().max_ratio,
            raw_peak_n: exec.force.record().raw_peak_n,
            aligned: aligns.then(|| {
                let d = exec.stepper.scene_from_demo();
                Aligned {
                    shift_mm: 1e3 * d.translation.vector.norm(),
                    turn_deg: d.rotation.angle().to_degrees(),
                }
            }),
        };
        let outcome = serde_json::to_value(&outcome).unwrap_or_default();
        let cancelled = end.why == robot_bridge::Retirement::Stopped;
        let status = match (&failure, cancelled) {
            (_, true) => "cancelled",
            (None, false) => "succeeded",
            (Some(_), false) => "failed",
        };
        let row = data
            .catalogue()
            .finish_execution(exec_id, status, failure.as_deref(), &outcome)
            .map_err(|e| format!("listing the execution: {e}"))?;
        let request = match &correction {
            Some(r) => Some(
                data.catalogue()
                    .add_correction_request(
                        exec_id,
                        &r.node,
                        &format!("{:?}", r.expected),
                        &r.observed.to_string(),
                        &r.message,
                        &serde_json::to_value(r).unwrap_or_default(),
                    )
                    .map_err(|e| format!("listing the correction request: {e}"))?,
            ),
            None => None,
        };
        let value = serde_json::json!({ "execution": row, "correction_request": request });
        match failure {
            Some(f) if !cancelled => Err(crate::session::JobFailure::with_result(
                format!("{f} (execution {exec_id})"),
                value,
            )),
            _ => Ok(value),
        }
    });
    let begun = studio.start_recorded_job(
        &name,
        RecordingKind::Execution,
        &scene,
        options,
        JobSpec {
            kind: "execution",
            source: Box::new(source),
            progress: jp,
            on_end,
        },
    );
    if begun.is_err() {
        studio.data.catalogue().delete_execution(exec_id)?;
        return begun;
    }
    studio
        .data
        .catalogue()
        .link_execution_recording(exec_id, &name)?;
    begun
}
