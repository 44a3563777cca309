//! Evaluations of a policy version on headless cells beside the live one: `studio eval`'s
//! trials (variants × seeds, each alone in its own simulation), run on a thread of their own
//! while the live cell goes on teaching or running, with progress, cancellation and the
//! report stored in the catalogue.
//!
//! One evaluation runs at a time (the machine's cores are shared with the live loop). It is
//! listed `running` when it starts and ends `succeeded` (every trial ran; the report says how
//! many succeeded), `failed` (a trial could not run) or `cancelled`; one running when the
//! studio stops is found `interrupted` at the next start.

use std::sync::atomic::{AtomicBool, AtomicU32, Ordering};
use std::sync::{Arc, Mutex};

use serde::{Deserialize, Serialize};

use super::{Studio, StudioError};
use crate::eval::{Cancelled, EvalPlan, Method, TrialOptions, evaluate_until};
use crate::store::{DataDir, EvaluationRow};
use crate::tasks::{Sensor, find_task};

/// Trials per variant when a request names none (a table cell).
pub const DEFAULT_TRIALS: usize = 20;
/// The first seed when a request names none: seeds no test and no tuning uses.
pub const DEFAULT_FIRST_SEED: u64 = 1000;

fn default_trials() -> usize {
    DEFAULT_TRIALS
}

fn default_first_seed() -> u64 {
    DEFAULT_FIRST_SEED
}

/// What to evaluate.
#[derive(Debug, Clone, Deserialize, utoipa::ToSchema)]
#[serde(deny_unknown_fields)]
pub struct EvaluationRequest {
    /// The policy version (its catalogue id); it runs with the EC method.
    pub policy_id: i64,
    /// The variants of the policy's task, each once (default: all of them).
    pub variants: Option<Vec<String>>,
    /// Trials per variant (default 20).
    #[serde(default = "default_trials")]
    pub trials: usize,
    /// Seeds `first_seed..first_seed + trials` (default 1000).
    #[serde(default = "default_first_seed")]
    pub first_seed: u64,
    /// `wrist` (default) or `ideal`.
    #[serde(default)]
    #[schema(value_type = Option<String>)]
    pub sensor: Sensor,
    /// Trials at once, each on its own thread (default 1: the live loop keeps a core).
    pub jobs: Option<usize>,
}

/// An evaluation as the API shows it: its catalogue row and, while it runs, how far it is.
#[derive(Debug, Clone, PartialEq, Serialize, utoipa::ToSchema)]
pub struct EvaluationInfo {
    #[serde(flatten)]
    pub row: EvaluationRow,
    /// Trials done and in all.
    pub done: u32,
    pub total: u32,
    /// Trials that succeeded so far.
    pub succeeded: u32,
}

#[derive(Debug)]
struct Running {
    id: i64,
    done: AtomicU32,
    total: u32,
    succeeded: AtomicU32,
    cancel: AtomicBool,
}

/// The evaluations running now (at most one).
#[derive(Debug, Default)]
pub struct Evaluations {
    running: Mutex<Option<Arc<Running>>>,
}

impl Evaluations {
    fn lock(&self) -> std::sync::MutexGuard<'_, Option<Arc<Running>>> {
        self.running.lock().unwrap_or_else(|p| p.into_inner())
    }

    /// Progress of evaluation `id` when it runs: (done, total, succeeded).
    fn progress(&self, id: i64) -> Option<(u32, u32, u32)> {
        self.lock().as_ref().filter(|r| r.id == id).map(|r| {
            (
                r.done.load(Ordering::Relaxed),
                r.total,
                r.succeeded.load(Ordering::Relaxed),
            )
        })
    }
}

/// `row` with its progress: live while it runs, from its report once it has ended.
fn info(evaluations: &Evaluations, row: EvaluationRow) -> EvaluationInfo {
    let (done, total, succeeded) = evaluations.progress(row.id).unwrap_or_else(|| {
        let results = row
            .report
            .as_ref()
            .and_then(|r| r["results"].as_array().cloned())
            .unwrap_or_default();
        let sum = |k: &str| {
            results
                .iter()
                .map(|v| v[k].as_u64().unwrap_or(0))
                .sum::<u64>() as u32
        };
        (sum("trials"), sum("trials"), sum("successes"))
    });
    EvaluationInfo {
        row,
        done,
        total,
        succeeded,
    }
}

impl Studio {
    /// The evaluation running now and how many of its trials are done.
    pub fn running_evaluation(&self) -> Option<(i64, u32)> {
        self.evaluations
            .lock()
            .as_ref()
            .map(|r| (r.id, r.done.load(Ordering::Relaxed)))
    }

    /// Every evaluation, oldest first.
    pub fn evaluations(&self) -> Result<Vec<EvaluationInfo>, StudioError> {
        Ok(self
            .data
            .catalogue()
            .evaluations()?
            .into_iter()
            .map(|r| info(&self.evaluations, r))
            .collect())
    }

    /// Evaluation `id`.
    pub fn evaluation(&self, id: i64) -> Result<EvaluationInfo, StudioError> {
        Ok(info(
            &self.evaluations,
            self.data.catalogue().evaluation(id)?,
        ))
    }

    /// Stops evaluation `id` before its next trial (409 when it is not running).
    pub fn cancel_evaluation(&self, id: i64) -> Result<EvaluationInfo, StudioError> {
        let row = self.data.catalogue().evaluation(id)?;
        // Its thread lists how it ended before it gives up its slot: a row that says it ended
        // is the answer even while the slot is still held.
        match self
            .evaluations
            .lock()
            .as_ref()
            .filter(|r| r.id == id && row.status == "running")
        {
            Some(r) => r.cancel.store(true, Ordering::Relaxed),
            None => {
                return Err(StudioError::Conflict(format!(
                    "evaluation {id} is not running ({})",
                    row.status
                )));
            }
        }
        self.evaluation(id)
    }

    /// Starts evaluating a policy version on headless cells (see the module documentation).
    /// A bad request stores nothing.
    pub fn evaluate(&self, req: &EvaluationRequest) -> Result<EvaluationInfo, StudioError> {
        let (version, policy) = self.policy_graph(req.policy_id)?;
        let task_name = policy.task.clone().ok_or_else(|| {
            StudioError::Invalid(format!("policy {} names no task", req.policy_id))
        })?;
        let task = find_task(self.tasks_dir(), &task_name)?;
        let variants = req
            .variants
            .clone()
            .unwrap_or_else(|| task.file.variants.iter().map(|v| v.name.clone()).collect());
        let cores = std::thread::available_parallelism().map_or(1, std::num::NonZeroUsize::get);
        let jobs = req.jobs.unwrap_or(1);
        if jobs > cores {
            return Err(StudioError::Invalid(format!(
                "evaluation: jobs: {jobs} is more than this machine's {cores} cores"
            )));
        }
        let plan = EvalPlan {
            variants,
            trials: req.trials,
            method: Method::Ec,
            first_seed: req.first_seed,
            options: TrialOptions {
                sensor: req.sensor,
                ..TrialOptions::default()
            },
            jobs,
        };
        plan.check(&task)
            .map_err(|e| StudioError::Invalid(format!("evaluation: {}", e).replace("--", "")))?;
        crate::eval::check_policy_for_task(&policy, &task)
            .map_err(|e| StudioError::Invalid(format!("evaluation: {e:#}")))?;
        let mut slot = self.evaluations.lock();
        if let Some(r) = slot.as_ref() {
            return Err(StudioError::Conflict(format!(
                "evaluation {} is running: wait for it or cancel it first",
                r.id
            )));
        }
        let plan_json = serde_json::json!({
            "variants": plan.variants,
            "trials": plan.trials,
            "first_seed": plan.first_seed,
            "method": plan.method.name(),
            "sensor": req.sensor.name(),
            "jobs": plan.jobs,
            "policy_sha256": version.sha256,
        });
        let row = self
            .data
            .catalogue()
            .add_evaluation(req.policy_id, &task_name, &plan_json)?;
        let running = Arc::new(Running {
            id: row.id,
            done: AtomicU32::new(0),
            total: (plan.trials * plan.variants.len()).min(u32::MAX as usize) as u32,
            succeeded: AtomicU32::new(0),
            cancel: AtomicBool::new(false),
        });
        *slot = Some(Arc::clone(&running));
        drop(slot);
        let data = Arc::clone(&self.data);
        let evaluations = Arc::clone(&self.evaluations);
        let spawned = std::thread::Builder::new()
            .name(format!("evaluation-{}", row.id))
            .spawn(move || {
                let r = Arc::clone(&running);
                let result = evaluate_until(&task, &policy, &plan, &running.cancel, |o| {
                    r.done.fetch_add(1, Ordering::Relaxed);
                    if o.success {
                        r.succeeded.fetch_add(1, Ordering::Relaxed);
                    }
                });
                finish(&data, running.id, result);
                *evaluations.lock() = None;
            });
        if let Err(e) = spawned {
            *self.evaluations.lock() = None;
            let _ = self.data.catalogue().finish_evaluation(
                row.id,
                "failed",
                Some(&format!("could not start its thread: {e}")),
                None,
            );
            return Err(StudioError::Internal(format!(
                "starting the evaluation: {e}"
            )));
        }
        tracing::info!(id = row.id, policy = req.policy_id, "evaluation started");
        self.evaluation(row.id)
    }
}

/// Lists how the evaluation ended.
fn finish(data: &DataDir, id: i64, result: anyhow::Result<crate::eval::EvalReport>) {
    let stored = match result {
        Ok(report) => {
            let value = serde_json::to_value(&report).unwrap_or(serde_json::Value::Null);
            tracing::info!(id, wall_secs = report.wall_secs, "evaluation finished");
            data.catalogue()
                .finish_evaluation(id, "succeeded", None, Some(&value))
        }
        Err(e) if e.is::<Cancelled>() => {
            tracing::info!(id, "{e}");
            data.catalogue()
                .finish_evaluation(id, "cancelled", Some(&e.to_string()), None)
        }
        Err(e) => {
            tracing::warn!(id, "evaluation failed: {e:#}");
            data.catalogue()
                .finish_evaluation(id, "failed", Some(&format!("{e:#}")), None)
        }
    };
    if let Err(e) = stored {
        tracing::error!(id, "listing the evaluation's end: {e}");
    }
}
