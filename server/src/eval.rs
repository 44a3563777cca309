//! `studio run` and `studio eval`: trials of a policy (or a baseline) on task variants, with
//! the start pose and the fixtures perturbed per seed as the task file declares, judged by the
//! task's success stages on simulator ground truth — read only here, after the run.

use std::collections::BTreeMap;
use std::time::Instant;

use lfd::Demonstration;
use lfd::executor::{CorrectionRequest, ExecEvent, Executor, Status};
use lfd::initial_policy::sample_trajectory;
use lfd::policy_graph::{
    Node, PolicyGraph, PrimitiveKind, PrimitiveParams, SCHEMA_VERSION, TransitionEvent,
};
use serde::Serialize;

use crate::demo::perturb_fixtures;
use crate::execution::{
    CONTROLLER_TOLERANCE, ForceRecord, ForceSample, StepperSource, executor_config,
};
use crate::runner::run_headless;
use crate::tasks::Task;
use robot_bridge::Robot;

/// The longest a trial may run, simulated s.
pub const MAX_TRIAL_SECS: f64 = 150.0;

/// How a trial acts.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Serialize, clap::ValueEnum)]
#[serde(rename_all = "kebab-case")]
pub enum Method {
    /// The EC policy.
    Ec,
    /// Trajectory transfer (Vitiello et al. 2023): align, then replay the demonstrated
    /// Cartesian trajectory transformed; no EC logic.
    TrajectoryTransfer,
    /// The raw demonstration replayed at its own timing.
    Replay,
}

impl Method {
    pub fn name(self) -> &'static str {
        match self {
            Method::Ec => "ec",
            Method::TrajectoryTransfer => "trajectory-transfer",
            Method::Replay => "replay",
        }
    }
}

/// A baseline as a one-node policy: the whole demonstration as one free-space primitive.
pub fn baseline_policy(demo: &Demonstration, task: &str) -> PolicyGraph {
    let node = Node {
        id: "trajectory".into(),
        kind: PrimitiveKind::FreeSpace,
        params: PrimitiveParams::FreeSpace {
            waypoints: [0, demo.len()],
            trajectory: sample_trajectory(demo, 0, demo.len()),
        },
        source_segment: None,
        expected_event: TransitionEvent::Done,
        evidence: Vec::new(),
    };
    PolicyGraph {
        schema_version: SCHEMA_VERSION,
        version: 1,
        parent_version: None,
        task: Some(task.into()),
        start: node.id.clone(),
        nodes: vec![node],
        edges: Vec::new(),
    }
}

/// Whether a policy can run on `task`: taught on it (when it says) and every node's kind one
/// the executor runs with the parameters it needs.
pub fn check_policy_for_task(policy: &PolicyGraph, task: &Task) -> anyhow::Result<()> {
    policy.validate()?;
    if let Some(t) = &policy.task
        && *t != task.file.name
    {
        anyhow::bail!(
            "policy: task: the policy was taught on '{t}', not on '{}'",
            task.file.name
        );
    }
    for (i, n) in policy.nodes.iter().enumerate() {
        if let PrimitiveParams::FreeSpace { trajectory, .. } = &n.params
            && trajectory.is_empty()
        {
            anyhow::bail!(
                "policy: nodes[{i}].params.trajectory: a free-space primitive needs its demonstrated trajectory"
            );
        }
    }
    Ok(())
}

/// One stage of the success predicate.
#[derive(Debug, Clone, Serialize)]
pub struct StageResult {
    pub stage: String,
    pub reached: bool,
    /// The ground-truth value it was judged on (m or rad), for the report.
    pub value: Option<f64>,
}

/// What one trial did.
#[derive(Debug, Clone, Serialize)]
pub struct TrialOutcome {
    pub variant: String,
    pub seed: u64,
    pub method: Method,
    pub stages: Vec<StageResult>,
    /// Every stage reached.
    pub success: bool,
    /// Why it failed, in words (None on success).
    pub failure: Option<String>,
    pub correction: Option<CorrectionRequest>,
    /// What the executor reported, in order.
    pub events: Vec<ExecEvent>,
    /// The nodes run, in order, with the event each ended with.
    pub nodes: Vec<(String, Option<TransitionEvent>)>,
    pub sim_secs: f64,
    pub wall_secs: f64,
    pub force: ForceRecord,
    /// The node that was running when the largest force ratio was measured (and whether in
    /// its funnel).
    pub force_node: Option<String>,
    /// The filtered force at every poll, when `TrialOptions::trace` asked for it (not in the
    /// JSON: 100 samples a second).
    #[serde(skip)]
    pub trace: Vec<ForceSample>,
    /// The robot's control mode when the trial ended (a safe hold, or stopped).
    pub final_mode: robot_bridge::ControlMode,
    /// Which draw of the start perturbation was used (0 unless earlier ones were out of reach).
    pub start_draw: u64,
}

/// Trial options.
#[derive(Debug, Clone)]
pub struct TrialOptions {
    /// Perturb the fixtures as the task file declares.
    pub perturb_fixtures: bool,
    pub max_secs: f64,
    /// Record the trial (every tick and cell event) to this MCAP file.
    pub record: Option<std::path::PathBuf>,
    /// Move the fixtures by this `[dx, dy, dyaw]` (m, m, rad) instead of the seeded
    /// perturbation (an out-of-distribution trial).
    pub fixture_shift: Option<[f64; 3]>,
    /// Approach expected contacts at this speed instead of the default 2 cm/s, m/s.
    pub approach_speed_m_s: Option<f64>,
    /// Keep the filtered force of every poll in the outcome (for a plot).
    pub trace: bool,
}

impl Default for TrialOptions {
    fn default() -> Self {
        TrialOptions {
            perturb_fixtures: true,
            max_secs: MAX_TRIAL_SECS,
            record: None,
            fixture_shift: None,
            approach_speed_m_s: None,
            trace: false,
        }
    }
}

/// Runs one trial of `policy` with `method` on `variant`, perturbed by `seed`.
pub fn run_trial(
    task: &Task,
    variant: &str,
    policy: &PolicyGraph,
    method: Method,
    seed: u64,
    opts: TrialOptions,
) -> anyhow::Result<TrialOutcome> {
    let wall = Instant::now();
    let v = task.variant(variant)?;
    let (mut cell, start_draw) = crate::demo::perturbed_task_cell(task, v, seed)?;
    if let Some([dx, dy, dyaw]) = opts.fixture_shift {
        crate::demo::shift_fixtures(task, &mut cell, dx, dy, dyaw)?;
    } else if opts.perturb_fixtures {
        perturb_fixtures(task, &mut cell, seed)?;
    }
    let mut config = executor_config(cell.profile(), seed);
    if let Some(v) = opts.approach_speed_m_s {
        config = config.with_approach_speed(v);
    }
    if method == Method::Replay {
        // The raw demonstration: its own timing, its own frame.
        config.free_space.gated = false;
        config.free_space.align = false;
    }
    config.node_timeout_secs = config.node_timeout_secs.min(opts.max_secs);
    let executor = Executor::new(policy.clone(), config);
    let mut source = StepperSource::new(executor, opts.max_secs);
    if opts.trace {
        source = source.with_trace();
    }
    let t0 = cell.state().time_secs;
    let mut recorder = match &opts.record {
        Some(path) => {
            let mut o = crate::recording::RecorderOptions::default();
            for (k, val) in [
                ("kind", "execution".to_string()),
                ("task", task.file.name.clone()),
                ("variant", v.name.clone()),
                ("seed", seed.to_string()),
                ("method", method.name().to_string()),
            ] {
                o.metadata.insert(k.into(), val);
            }
            Some(crate::recording::Recorder::create(path, o)?)
        }
        None => None,
    };
    run_headless(
        &mut cell,
        Some(&mut source),
        (opts.max_secs * 1000.0) as u64 + 1000,
        recorder.as_mut(),
    )?;
    if let Some(mut r) = recorder {
        // The executor's events (nodes started and ended, funnels, correction requests), in
        // the recording's log beside the cell's own.
        for (t, e) in &source.executor_events {
            let text = serde_json::to_string(e).unwrap_or_default();
            r.write_log(*t, "executor", text)?;
        }
        r.finish()?;
    }
    let stages: Vec<StageResult> = v
        .success
        .iter()
        .map(|s| StageResult {
            stage: s.stage.clone(),
            reached: s.holds(&cell),
            value: s.value(&cell),
        })
        .collect();
    let success = stages.iter().all(|s| s.reached);
    let correction = match source.stepper.status() {
        Status::NeedsCorrection(r) => Some(r.clone()),
        _ => None,
    };
    let force = source.force.record();
    let mut force_node = None;
    let mut nodes: Vec<(String, Option<TransitionEvent>)> = Vec::new();
    for (t, e) in &source.executor_events {
        if *t <= force.at_secs {
            match e {
                ExecEvent::NodeStarted { node, .. } => force_node = Some(node.clone()),
                ExecEvent::FunnelStarted { node, .. } => {
                    force_node = Some(format!("{node} funnel"))
                }
                _ => {}
            }
        }
        match e {
            ExecEvent::NodeStarted { node, .. } => nodes.push((node.clone(), None)),
            ExecEvent::NodeEnded { node, event, .. } => {
                if let Some(last) = nodes.iter_mut().rev().find(|(n, _)| n == node) {
                    last.1 = Some(*event);
                }
            }
            _ => {}
        }
    }
    let failure = if success {
        None
    } else if let (Some(r), Method::Ec) = (&correction, method) {
        Some(format!(
            "{} expected {:?}, observed {}",
            r.node, r.expected, r.observed
        ))
    } else if let Some(r) = &correction {
        // A baseline has no EC logic to correct: say what its replay did.
        Some(format!(
            "the {} replay ended with {}",
            method.name(),
            r.observed
        ))
    } else if let Some(p) = &source.problem {
        Some(p.clone())
    } else {
        let missing = stages
            .iter()
            .find(|s| !s.reached)
            .map(|s| s.stage.clone())
            .unwrap_or_default();
        Some(format!("the policy ended without reaching '{missing}'"))
    };
    Ok(TrialOutcome {
        variant: v.name.clone(),
        seed,
        method,
        stages,
        success,
        failure,
        correction,
        nodes,
        events: source
            .executor_events
            .iter()
            .map(|(_, e)| e.clone())
            .collect(),
        sim_secs: cell.state().time_secs - t0,
        wall_secs: wall.elapsed().as_secs_f64(),
        force,
        force_node,
        trace: source.trace.take().unwrap_or_default(),
        final_mode: cell.state().mode,
        start_draw,
    })
}

/// One variant's results under one method.
#[derive(Debug, Clone, Serialize)]
pub struct VariantReport {
    pub variant: String,
    pub method: Method,
    pub trials: usize,
    pub successes: usize,
    /// Trials that reached each stage.
    pub stages: BTreeMap<String, usize>,
    /// Failure reasons and how often.
    pub failures: BTreeMap<String, usize>,
    /// The seeds that failed, with their reasons (to rerun one with `studio run`).
    pub failed_seeds: Vec<(u64, String)>,
    /// The largest measured contact force (20 ms low-pass, per EE axis) and its ratio to the
    /// limit in effect; the largest unfiltered component (impacts).
    pub max_force_n: f64,
    pub max_force_ratio: f64,
    pub max_raw_force_n: f64,
    /// Where the largest force ratio was measured.
    pub max_force_at: Option<ForceAt>,
    /// The seeds whose filtered force went past the wrench limit plus the controller's
    /// tolerance ([`CONTROLLER_TOLERANCE`]), with the ratio.
    pub over_force_limit: Vec<(u64, f64)>,
    pub outcomes: Vec<TrialOutcome>,
}

/// Where a force was measured: the trial's seed, the node running, the robot time.
#[derive(Debug, Clone, Serialize)]
pub struct ForceAt {
    pub seed: u64,
    pub node: Option<String>,
    pub at_secs: f64,
}

/// A whole evaluation.
#[derive(Debug, Clone, Serialize)]
pub struct EvalReport {
    pub task: String,
    pub trials_per_variant: usize,
    pub results: Vec<VariantReport>,
    pub wall_secs: f64,
    pub sim_secs: f64,
    pub trials_per_minute: f64,
    /// Simulated over wall time during the trials (summed over the trials run at once).
    pub real_time_factor: f64,
    /// Trials run at once.
    pub jobs: usize,
}

/// Summarises trial outcomes per variant and method.
pub fn summarise(outcomes: &[TrialOutcome]) -> Vec<VariantReport> {
    let mut keys: Vec<(Method, String)> = Vec::new();
    for o in outcomes {
        let k = (o.method, o.variant.clone());
        if !keys.contains(&k) {
            keys.push(k);
        }
    }
    keys.into_iter()
        .map(|(method, variant)| {
            let mine: Vec<&TrialOutcome> = outcomes
                .iter()
                .filter(|o| o.method == method && o.variant == variant)
                .collect();
            let mut stages = BTreeMap::new();
            let mut failures = BTreeMap::new();
            for o in &mine {
                for s in &o.stages {
                    *stages.entry(s.stage.clone()).or_insert(0) += usize::from(s.reached);
                }
                if let Some(f) = &o.failure {
                    *failures.entry(f.clone()).or_insert(0) += 1;
                }
            }
            VariantReport {
                variant,
                method,
                trials: mine.len(),
                successes: mine.iter().filter(|o| o.success).count(),
                stages,
                failures,
                failed_seeds: mine
                    .iter()
                    .filter_map(|o| o.failure.clone().map(|f| (o.seed, f)))
                    .collect(),
                max_force_n: mine.iter().map(|o| o.force.max_force_n).fold(0.0, f64::max),
                max_force_ratio: mine.iter().map(|o| o.force.max_ratio).fold(0.0, f64::max),
                max_raw_force_n: mine.iter().map(|o| o.force.raw_peak_n).fold(0.0, f64::max),
                over_force_limit: mine
                    .iter()
                    .filter(|o| o.force.max_ratio > 1.0 + CONTROLLER_TOLERANCE)
                    .map(|o| (o.seed, o.force.max_ratio))
                    .collect(),
                max_force_at: mine
                    .iter()
                    .max_by(|a, b| a.force.max_ratio.total_cmp(&b.force.max_ratio))
                    .map(|o| ForceAt {
                        seed: o.seed,
                        node: o.force_node.clone(),
                        at_secs: o.force.at_secs,
                    }),
                outcomes: mine.into_iter().cloned().collect(),
            }
        })
        .collect()
}

/// What to evaluate.
#[derive(Debug, Clone)]
pub struct EvalPlan {
    pub variants: Vec<String>,
    pub trials: usize,
    pub method: Method,
    /// Seeds are `first_seed..first_seed + trials`.
    pub first_seed: u64,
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
        if self.variants.is_empty() {
            anyhow::bail!("--variants: name at least one variant");
        }
        if self.jobs == 0 {
            anyhow::bail!("--jobs: must be at least 1");
        }
        for v in &self.variants {
            task.variant(v)?;
        }
        Ok(())
    }
}

/// Runs every trial of `plan` with `policy`, calling `progress` after each.
pub fn evaluate(
    task: &Task,
    policy: &PolicyGraph,
    plan: &EvalPlan,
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
    let trial = |(v, seed): (&str, u64)| {
        run_trial(task, v, policy, plan.method, seed, plan.options.clone())
    };
    let mut outcomes: Vec<TrialOutcome> = Vec::with_capacity(work.len());
    if plan.jobs <= 1 || work.len() <= 1 {
        for w in &work {
            let o = trial(*w)?;
            progress(&o);
            outcomes.push(o);
        }
    } else {
        // Workers take the next trial in order; outcomes come back as they finish and are put
        // back in plan order. The first error stops the workers taking more.
        use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
        let next = AtomicUsize::new(0);
        let failed = AtomicBool::new(false);
        let mut slots: Vec<Option<TrialOutcome>> = (0..work.len()).map(|_| None).collect();
        let mut first_error = None;
        std::thread::scope(|s| {
            let (tx, rx) = std::sync::mpsc::channel();
            for _ in 0..plan.jobs.min(work.len()) {
                let tx = tx.clone();
                let (next, failed, work, trial) = (&next, &failed, &work, &trial);
                s.spawn(move || {
                    while !failed.load(Ordering::Relaxed) {
                        let i = next.fetch_add(1, Ordering::Relaxed);
                        let Some(w) = work.get(i) else { break };
                        let r = trial(*w);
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
                        progress(&o);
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
        outcomes.extend(slots.into_iter().flatten());
    }
    let wall_secs = wall.elapsed().as_secs_f64();
    let sim_secs: f64 = outcomes.iter().map(|o| o.sim_secs).sum();
    Ok(EvalReport {
        task: task.file.name.clone(),
        trials_per_variant: plan.trials,
        results: summarise(&outcomes),
        wall_secs,
        sim_secs,
        trials_per_minute: outcomes.len() as f64 / (wall_secs / 60.0).max(1e-9),
        real_time_factor: sim_secs / wall_secs.max(1e-9),
        jobs: plan.jobs.min(work.len()).max(1),
    })
}
