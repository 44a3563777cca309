//! The evaluation report: trials summarised per variant and method (the rows of the paper's
//! tables), with the failures, the largest force and where it was measured.

use std::collections::BTreeMap;

use lfd::policy::{PolicyGraph, TaughtFrom};
use robot_bridge::CONTROLLER_TOLERANCE;
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};

use super::method::Method;
use super::trial::TrialOutcome;
use crate::tasks::Sensor;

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
    /// Every trial's outcome, in plan order (not in the JSON report: `--outcomes` writes them
    /// as JSON Lines, and `studio run` prints one).
    #[serde(skip_serializing)]
    pub outcomes: Vec<TrialOutcome>,
}

/// Where a force was measured: the trial's seed, the node running, the robot time.
#[derive(Debug, Clone, Serialize)]
pub struct ForceAt {
    pub seed: u64,
    pub node: Option<String>,
    pub at_secs: f64,
}

/// The code this binary was built from (`git describe --always --dirty`): a trial is a pure
/// function of it and of its policy, task, variant, method and seed.
pub const CODE_VERSION: &str = env!("STUDIO_CODE_VERSION");

/// What an evaluation's figures come from, so that a table can be traced and rerun.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Provenance {
    /// The code the binary was built from (`git describe --always --dirty`).
    pub code_version: String,
    /// SHA-256 of the policy graph's JSON, hex.
    pub policy_sha256: String,
    /// The demonstration the policy was taught from, as its recording says.
    pub taught_from: Option<TaughtFrom>,
    /// The seeds: `first_seed..first_seed + trials` per variant.
    pub first_seed: u64,
    /// The F/T sensor the trials ran with (each trial's episode drawn from its seed).
    pub sensor: String,
}

impl Provenance {
    /// The provenance of an evaluation of `policy` from `first_seed`, its trials reading
    /// with `sensor`.
    pub fn of(policy: &PolicyGraph, first_seed: u64, sensor: Sensor) -> Self {
        let digest = Sha256::digest(policy.to_json().as_bytes());
        Provenance {
            code_version: CODE_VERSION.to_string(),
            policy_sha256: digest.iter().map(|b| format!("{b:02x}")).collect(),
            taught_from: policy.taught_from.clone(),
            first_seed,
            sensor: sensor.model(first_seed).describe(),
        }
    }
}

/// A whole evaluation.
#[derive(Debug, Clone, Serialize)]
pub struct EvalReport {
    pub task: String,
    pub provenance: Provenance,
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

impl EvalReport {
    /// The report of `outcomes` (in plan order) from an evaluation of `task` that took
    /// `wall_secs` with `jobs` trials at once — the same whether the trials ran in one process
    /// or in shards merged (`studio eval merge`), but for the timing.
    pub fn of(
        task: String,
        provenance: Provenance,
        trials_per_variant: usize,
        outcomes: &[TrialOutcome],
        wall_secs: f64,
        jobs: usize,
    ) -> Self {
        let sim_secs: f64 = outcomes.iter().map(|o| o.sim_secs).sum();
        EvalReport {
            task,
            provenance,
            trials_per_variant,
            results: summarise(outcomes),
            wall_secs,
            sim_secs,
            trials_per_minute: outcomes.len() as f64 / (wall_secs / 60.0).max(1e-9),
            real_time_factor: sim_secs / wall_secs.max(1e-9),
            jobs,
        }
    }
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
