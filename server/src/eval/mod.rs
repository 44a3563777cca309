//! Evaluation (`studio run`, `studio eval`; the paper's tables): what runs (`method`), how
//! (`flags`), one trial of it (`trial`), a plan of trials (`plan`) and the report (`report`);
//! campaigns of cells, whole or in shards (`campaign`, `shard`), the paper's suite of them
//! (`suite`, `suite_report`); scripted corrections (`correct`).

mod campaign;
mod correct;
mod flags;
mod method;
mod plan;
mod report;
mod shard;
mod suite;
mod suite_report;
mod trial;

pub use campaign::{
    Campaign, CampaignRun, CellRun, CellSpec, Fraction, NotBuilt, PaperFigure, PlanKind, PlanSpec,
    PlannedTrial, Shard, task_sha256,
};
pub use correct::{ScriptedCorrection, scripted_correction};
pub use flags::TrialFlags;
pub use method::{Method, baseline_policy, policy_for, read_policy};
pub use plan::{Cancelled, EvalPlan, MAX_TRIALS, evaluate, evaluate_until, run_work};
pub use report::{CODE_VERSION, EvalReport, ForceAt, Provenance, VariantReport, summarise};
pub use shard::{
    Merged, SHARD_FORMAT, ShardEnd, ShardFile, ShardHeader, ShardWriter, merge, read_shard,
};
pub use suite::{SuiteFile, prepare_suite, suites_dir};
pub use suite_report::{CellReport, SuiteReport};
pub use trial::{
    MAX_TRIAL_SECS, StageResult, TrialOptions, TrialOutcome, check_policy_for_task, judge,
    run_trial, run_trial_keeping_cell, stage_trial,
};
