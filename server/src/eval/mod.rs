//! Evaluation (`studio run`, `studio eval`; the paper's Table II): what runs (`method`), one
//! trial of it (`trial`), a plan of trials (`plan`) and the report (`report`).

mod method;
mod plan;
mod report;
mod trial;

pub use method::{Method, baseline_policy, policy_for, read_policy};
pub use plan::{Cancelled, EvalPlan, evaluate, evaluate_until};
pub use report::{EvalReport, ForceAt, Provenance, VariantReport, summarise};
pub use trial::{
    MAX_TRIAL_SECS, StageResult, TrialOptions, TrialOutcome, check_policy_for_task, judge,
    run_trial, run_trial_keeping_cell, stage_trial,
};
