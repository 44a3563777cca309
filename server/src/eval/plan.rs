//! An evaluation plan — variants × seeds under one method — and running it, trials at once on
//! scoped threads when asked, outcomes put back in plan order.

use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::time::Instant;

use lfd::policy::PolicyGraph;

use super::method::Method;
use super::report::{EvalReport, Provenance};
use super::trial::{TrialOptions, TrialOutcome, check_policy_for_task, run_trial};
use crate::tasks::Task;

/// The most trials per variant one evaluation runs (20 is a table cell).
pub const MAX_TRIALS: usize = 100_000;

/// What to evaluate.
#[derive(Debug, Clone)]
pub struct EvalPlan {
    /// The task's variants, each named once.
    pub variants: Vec<String>,
    /// Trials per variant.
    pub trials: usize,
    /// What every trial runs.
    pub method: Method,
    /// Seeds are `first_seed..first_seed + trials`.
    pub first_seed: u64,
    /// How every trial runs.
    pub options: TrialOptions,
    /// Trials run at once, each in its own cell on its own thread (outcomes do not depend on
    /// it: every trial is seeded and alone in its simulation).
    pub jobs: usize,
}

impl EvalPlan {
    /// Checks the plan against the task before anything runs.
    pub fn check(&self, task: &Task) -> anyhow::Result<()> {
        if self.trials == 0 {
            anyhow::bail!("--trials: must be at least 1");
        }
        if self.trials > MAX_TRIALS {
            anyhow::bail!(
                "--trials: {} is more than {MAX_TRIALS} per variant; split the evaluation",
                self.trials
            );
        }
        if self.first_seed.checked_add(self.trials as u64).is_none() {
            anyhow::bail!(
                "--first-seed: {} + {} trials runs past the largest seed ({})",
                self.first_seed,
                self.trials,
                u64::MAX
            );
        }
        if self.variants.is_empty() {
            anyhow::bail!("--variants: name at least one variant");
        }
        if self.jobs == 0 {
            anyhow::bail!("--jobs: must be at least 1");
        }
        for (i, v) in self.variants.iter().enumerate() {
            if self.variants[..i].contains(v) {
                anyhow::bail!("--variants: '{v}' is named twice");
            }
            task.variant(v)?;
        }
        Ok(())
    }
}

/// An evaluation stopped from outside before its last trial (see [`evaluate_until`]).
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("cancelled after {done} of {total} trials")]
pub struct Cancelled {
    pub done: usize,
    pub total: usize,
}

/// Runs every trial of `plan` with `policy`, calling `progress` after each.
pub fn evaluate(
    task: &Task,
    policy: &PolicyGraph,
    plan: &EvalPlan,
    progress: impl FnMut(&TrialOutcome),
) -> anyhow::Result<EvalReport> {
    evaluate_until(task, policy, plan, &AtomicBool::new(false), progress)
}

/// [`evaluate`], stopped when `cancel` is set: no trial starts after it (those running end),
/// and the error is [`Cancelled`].
pub fn evaluate_until(
    task: &Task,
    policy: &PolicyGraph,
    plan: &EvalPlan,
    cancel: &AtomicBool,
    mut progress: impl FnMut(&TrialOutcome),
) -> anyhow::Result<EvalReport> {
    plan.check(task)?;
    check_policy_for_task(policy, task)?;
    let wall = Instant::now();
    let work: Vec<(&str, u64)> = plan
        .variants
        .iter()
        .flat_map(|v| (0..plan.trials as u64).map(move |k| (v.as_str(), plan.first_seed + k)))
        .collect();
    let trial = |(v, seed): &(&str, u64)| {
        run_trial(task, v, policy, plan.method, *seed, plan.options.clone())
    };
    let outcomes = run_work(&work, plan.jobs, cancel, trial, |_, o| progress(o))?;
    let wall_secs = wall.elapsed().as_secs_f64();
    Ok(EvalReport::of(
        task.file.name.clone(),
        Provenance::of(policy, plan.first_seed, plan.options.sensor),
        plan.trials,
        &outcomes,
        wall_secs,
        plan.jobs.min(work.len()).max(1),
    ))
}

/// Runs `trial` on every item of `work`, `jobs` at once on scoped threads (workers take the
/// next item in order), calling `progress` with the item's index as each ends; the outcomes
/// come back in `work`'s order. The first error stops the workers taking more and is returned;
/// `cancel` stops them too, with [`Cancelled`].
pub fn run_work<W: Sync>(
    work: &[W],
    jobs: usize,
    cancel: &AtomicBool,
    trial: impl Fn(&W) -> anyhow::Result<TrialOutcome> + Sync,
    mut progress: impl FnMut(usize, &TrialOutcome),
) -> anyhow::Result<Vec<TrialOutcome>> {
    let cancelled = |done| Cancelled {
        done,
        total: work.len(),
    };
    if jobs <= 1 || work.len() <= 1 {
        let mut outcomes = Vec::with_capacity(work.len());
        for (i, w) in work.iter().enumerate() {
            if cancel.load(Ordering::Relaxed) {
                return Err(cancelled(outcomes.len()).into());
            }
            let o = trial(w)?;
            progress(i, &o);
            outcomes.push(o);
        }
        return Ok(outcomes);
    }
    let next = AtomicUsize::new(0);
    let failed = AtomicBool::new(false);
    let mut slots: Vec<Option<TrialOutcome>> = (0..work.len()).map(|_| None).collect();
    let mut first_error = None;
    std::thread::scope(|s| {
        let (tx, rx) = std::sync::mpsc::channel();
        for _ in 0..jobs.min(work.len()) {
            let tx = tx.clone();
            let (next, failed, trial) = (&next, &failed, &trial);
            s.spawn(move || {
                while !failed.load(Ordering::Relaxed) && !cancel.load(Ordering::Relaxed) {
                    let i = next.fetch_add(1, Ordering::Relaxed);
                    let Some(w) = work.get(i) else { break };
                    let r = trial(w);
                    if r.is_err() {
                        failed.store(true, Ordering::Relaxed);
                    }
                    if tx.send((i, r)).is_err() {
                        break;
                    }
                }
            });
        }
        drop(tx);
        for (i, r) in rx {
            match r {
                Ok(o) => {
                    progress(i, &o);
                    slots[i] = Some(o);
                }
                Err(e) => {
                    first_error.get_or_insert(e);
                }
            }
        }
    });
    if let Some(e) = first_error {
        return Err(e);
    }
    if slots.iter().any(Option::is_none) {
        return Err(cancelled(slots.iter().flatten().count()).into());
    }
    Ok(slots.into_iter().flatten().collect())
}
