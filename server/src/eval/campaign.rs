//! A campaign: cells of trials — a policy under one method on some of a task's variants, over
//! the same seeds — run whole or as one deterministic shard of many. A trial is a pure function
//! of (policy, task, variant, method, seed, code version), so trial `i` of the plan belongs to
//! shard `i mod N` and N processes anywhere (a Kubernetes Indexed Job, a Slurm array) cover the
//! plan between them; `studio eval merge` puts their JSON Lines back together into the report
//! one process would have printed (see [`super::shard`]).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;
use std::time::Instant;

use lfd::policy::PolicyGraph;
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};

use super::method::Method;
use super::plan::run_work;
use super::report::Provenance;
use super::trial::{TrialOptions, TrialOutcome, run_trial};
use crate::tasks::Task;

/// A figure of the paper for one variant: its successes out of its trials (`"9/10"`), or per
/// success stage (Table II: `{ inserted = "10/10", completed = "9/10" }`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum PaperFigure {
    Success(Fraction),
    Stages(BTreeMap<String, Fraction>),
}

/// `k/n`, written as the paper writes it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Fraction {
    pub k: usize,
    pub n: usize,
}

impl Fraction {
    /// The least successes out of `trials` that are at least this rate.
    pub fn scaled_to(self, trials: usize) -> usize {
        (self.k * trials).div_ceil(self.n)
    }
}

impl std::fmt::Display for Fraction {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}/{}", self.k, self.n)
    }
}

impl std::str::FromStr for Fraction {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        let bad = || format!("'{s}' is not successes/trials, e.g. \"9/10\"");
        let (k, n) = s.split_once('/').ok_or_else(bad)?;
        let (k, n): (usize, usize) = (
            k.trim().parse().map_err(|_| bad())?,
            n.trim().parse().map_err(|_| bad())?,
        );
        if n == 0 || k > n {
            return Err(bad());
        }
        Ok(Fraction { k, n })
    }
}

impl Serialize for Fraction {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.collect_str(self)
    }
}

impl<'de> Deserialize<'de> for Fraction {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let text = String::deserialize(d)?;
        text.parse().map_err(serde::de::Error::custom)
    }
}

/// What a campaign's cell is, as its shards and its report carry it: everything a trial's
/// outcome depends on but the code (the shard file says which code ran).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CellSpec {
    /// Unique in the campaign; the folder of its trials' recordings under `--record`.
    pub name: String,
    /// The paper's table or section the cell reproduces.
    pub table: Option<String>,
    pub task: String,
    /// SHA-256 of the task file as the trials read it (ranges applied), hex.
    pub task_sha256: String,
    pub variants: Vec<String>,
    pub method: Method,
    /// How the policy was made, in words.
    pub policy: String,
    /// The corrections folded into the policy, in order (`name (variant seed N)`).
    pub corrections: Vec<String>,
    /// The trial flags, as the suite file or the command line gave them.
    pub flags: Vec<String>,
    pub trials: usize,
    pub first_seed: u64,
    pub provenance: Provenance,
    /// The paper's figure per variant, where it gives one.
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub paper: BTreeMap<String, PaperFigure>,
}

/// What kind of run a plan is: one `studio eval` (its report is an
/// [`EvalReport`](super::EvalReport)) or a suite (a [`SuiteReport`](super::SuiteReport)).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PlanKind {
    Eval,
    Suite,
}

/// A whole campaign's plan.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PlanSpec {
    pub kind: PlanKind,
    /// The suite's name, or the task's.
    pub name: String,
    pub cells: Vec<CellSpec>,
    /// Tasks the paper evaluates that this build cannot run yet, and why (a suite's report
    /// lists them, so that a table's gap is never silent).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub not_built: Vec<NotBuilt>,
}

/// A part of the paper's evaluation the build does not run, in words.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct NotBuilt {
    pub table: String,
    pub task: String,
    pub paper: String,
    pub reason: String,
}

/// One trial of a plan: its cell, variant and seed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PlannedTrial<'a> {
    pub cell: usize,
    pub variant: &'a str,
    pub seed: u64,
}

impl PlanSpec {
    /// Every trial, in plan order: cell by cell, variant by variant, seed by seed.
    pub fn trials(&self) -> Vec<PlannedTrial<'_>> {
        self.cells
            .iter()
            .enumerate()
            .flat_map(|(c, cell)| {
                cell.variants.iter().flat_map(move |v| {
                    (0..cell.trials as u64).map(move |k| PlannedTrial {
                        cell: c,
                        variant: v.as_str(),
                        seed: cell.first_seed + k,
                    })
                })
            })
            .collect()
    }

    /// SHA-256 of the plan's JSON, hex: two shard files belong to one campaign when theirs
    /// (and their code versions) agree.
    pub fn sha256(&self) -> String {
        let json = serde_json::to_string(self).unwrap_or_default();
        hex(&Sha256::digest(json.as_bytes()))
    }
}

/// SHA-256 of a task file as it is (ranges applied), hex.
pub fn task_sha256(task: &Task) -> String {
    hex(&Sha256::digest(
        serde_json::to_string(&task.file)
            .unwrap_or_default()
            .as_bytes(),
    ))
}

fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

/// A shard `K/N` of a plan: the trials whose plan index is `K` modulo `N` (shards numbered
/// from 0, as `JOB_COMPLETION_INDEX` and a Slurm array from 0 number them).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct Shard {
    pub index: usize,
    pub count: usize,
}

impl Shard {
    /// Whether trial `i` of the plan is this shard's.
    pub fn takes(self, i: usize) -> bool {
        i % self.count == self.index
    }
}

impl std::fmt::Display for Shard {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}/{}", self.index, self.count)
    }
}

impl std::str::FromStr for Shard {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        let (k, n) = s
            .split_once('/')
            .ok_or_else(|| format!("'{s}' is not K/N (shard K of N, K from 0), e.g. 0/4"))?;
        let parse = |x: &str, what: &str| {
            x.trim()
                .parse::<usize>()
                .map_err(|_| format!("'{s}': {what} '{x}' is not a whole number"))
        };
        let (index, count) = (parse(k, "K")?, parse(n, "N")?);
        if count == 0 {
            return Err(format!("'{s}': N must be at least 1"));
        }
        if index >= count {
            return Err(format!(
                "'{s}': K must be below N (the shards of {count} are 0 to {})",
                count - 1
            ));
        }
        Ok(Shard { index, count })
    }
}

/// A cell ready to run: its task (ranges applied), its policy, how its trials run.
#[derive(Debug)]
pub struct CellRun {
    pub task: Task,
    pub policy: PolicyGraph,
    pub options: TrialOptions,
}

/// A plan with what it needs to run.
#[derive(Debug)]
pub struct Campaign {
    pub spec: PlanSpec,
    pub cells: Vec<CellRun>,
}

/// What a campaign (or a shard of it) ran: each outcome with its plan index, in plan order.
#[derive(Debug)]
pub struct CampaignRun {
    pub outcomes: Vec<(usize, TrialOutcome)>,
    pub wall_secs: f64,
    pub jobs: usize,
}

impl Campaign {
    /// Makes `dir/<cell>` for every cell (where `--record` puts each trial's recording): a
    /// caller that writes other files first makes them before, so that a `--record` that cannot
    /// be made refuses the run before anything is written.
    pub fn make_record_dirs(&self, dir: &Path) -> anyhow::Result<()> {
        for c in &self.spec.cells {
            let d = dir.join(&c.name);
            std::fs::create_dir_all(&d)
                .map_err(|e| anyhow::anyhow!("--record: creating {}: {e}", d.display()))?;
        }
        Ok(())
    }

    /// Runs the campaign's trials — `shard`'s only, when given — `jobs` at once, each recorded
    /// to `record/<cell>/<variant>-seed<seed>.mcap` when `record` is given; `progress` is
    /// called with each outcome's plan index as it ends.
    pub fn run(
        &self,
        shard: Option<Shard>,
        jobs: usize,
        record: Option<&Path>,
        cancel: &AtomicBool,
        mut progress: impl FnMut(usize, &TrialOutcome),
    ) -> anyhow::Result<CampaignRun> {
        if jobs == 0 {
            anyhow::bail!("--jobs: must be at least 1");
        }
        let planned = self.spec.trials();
        let mine: Vec<(usize, PlannedTrial<'_>)> = planned
            .into_iter()
            .enumerate()
            .filter(|(i, _)| shard.is_none_or(|s| s.takes(*i)))
            .collect();
        if let Some(dir) = record {
            self.make_record_dirs(dir)?;
        }
        let recording = |t: &PlannedTrial<'_>| -> Option<PathBuf> {
            record.map(|dir| {
                dir.join(&self.spec.cells[t.cell].name)
                    .join(format!("{}-seed{}.mcap", t.variant, t.seed))
            })
        };
        let wall = Instant::now();
        let trial = |(_, t): &(usize, PlannedTrial<'_>)| {
            let cell = &self.cells[t.cell];
            let spec = &self.spec.cells[t.cell];
            let options = TrialOptions {
                record: recording(t),
                ..cell.options.clone()
            };
            run_trial(
                &cell.task,
                t.variant,
                &cell.policy,
                spec.method,
                t.seed,
                options,
            )
        };
        let outcomes = run_work(&mine, jobs, cancel, trial, |k, o| progress(mine[k].0, o))?;
        Ok(CampaignRun {
            outcomes: mine.iter().map(|(i, _)| *i).zip(outcomes).collect(),
            wall_secs: wall.elapsed().as_secs_f64(),
            jobs: jobs.min(mine.len()).max(1),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shards_parse_from_k_of_n_and_refuse_what_is_not_one() {
        assert_eq!("1/4".parse(), Ok(Shard { index: 1, count: 4 }));
        assert_eq!("0/1".parse(), Ok(Shard { index: 0, count: 1 }));
        for (bad, says) in [
            ("0/0", "N must be at least 1"),
            ("3/2", "K must be below N (the shards of 2 are 0 to 1)"),
            ("2/2", "K must be below N"),
            ("1", "is not K/N"),
            ("a/2", "K 'a' is not a whole number"),
            ("-1/2", "K '-1' is not a whole number"),
        ] {
            let e = bad.parse::<Shard>().expect_err(bad);
            assert!(e.contains(says), "{bad}: {e}");
        }
    }

    #[test]
    fn the_shards_of_a_plan_are_disjoint_and_cover_it() {
        for n in 1..7 {
            let shards: Vec<Shard> = (0..n).map(|index| Shard { index, count: n }).collect();
            for i in 0..50 {
                assert_eq!(
                    shards.iter().filter(|s| s.takes(i)).count(),
                    1,
                    "{i} of {n}"
                );
            }
        }
    }

    #[test]
    fn paper_figures_scale_up_to_the_least_rate_at_least_the_papers() {
        let f: Fraction = "9/10".parse().expect("parses");
        assert_eq!(f.scaled_to(20), 18);
        assert_eq!("7/10".parse::<Fraction>().map(|f| f.scaled_to(20)), Ok(14));
        assert_eq!("39/40".parse::<Fraction>().map(|f| f.scaled_to(80)), Ok(78));
        assert_eq!("3/10".parse::<Fraction>().map(|f| f.scaled_to(20)), Ok(6));
        for bad in ["11/10", "1/0", "ten/10", "10"] {
            assert!(bad.parse::<Fraction>().is_err(), "{bad}");
        }
    }
}
