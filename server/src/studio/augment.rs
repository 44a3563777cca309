//! Augmentation as a job on the live cell: from a demonstration's approved segmentation, the
//! robot probes its surroundings (paper Sec. V-C) in the demonstration's variant, staged
//! afresh; the augmented policy is stored as a new policy version.

use std::sync::Arc;

use lfd::policy::{AugmentConfig, Augmenter, TaughtFrom};
use serde::Deserialize;

use super::{LoadRequest, Studio, StudioError};
use crate::drive::StepperSource;
use crate::session::{JobEnd, JobInfo, JobProgress, JobSpec, Tracked};
use crate::store::NewPolicyVersion;
use crate::tasks::Sensor;
use crate::teach::MAX_AUGMENT_SECS;

/// What to augment into.
#[derive(Debug, Clone, Default, Deserialize, utoipa::ToSchema)]
#[serde(deny_unknown_fields)]
pub struct AugmentRequest {
    /// The policy's name (versions are numbered per name); default: the task's.
    pub policy: Option<String>,
    /// Who asked (the policy version's author); default `technician`.
    pub author: Option<String>,
    /// The episode's seed for the sensor (default 0).
    #[serde(default)]
    pub seed: u64,
}

type Source = Tracked<StepperSource<Augmenter>>;

fn progress(s: &StepperSource<Augmenter>) -> (usize, usize) {
    s.stepper.progress()
}

/// Each probe and transition test as it is made: `{"node", "action", "direction",
/// "commanded", "moved", "resisting_n", "blocked", "decision"}`.
fn journal(s: &StepperSource<Augmenter>, from: usize) -> Vec<serde_json::Value> {
    s.stepper
        .journal()
        .get(from..)
        .unwrap_or_default()
        .iter()
        .map(|(node, ev)| {
            let mut v = serde_json::to_value(ev).unwrap_or_default();
            v["node"] = serde_json::json!(node);
            v
        })
        .collect()
}

pub(super) fn start(
    studio: &Studio,
    demo_id: i64,
    req: &AugmentRequest,
) -> Result<JobInfo, StudioError> {
    let (row, demo, seg, revision) = studio.approved_segmentation(demo_id)?;
    let name = req.policy.clone().unwrap_or_else(|| row.task.clone());
    crate::store::check_name("policy", &name)?;
    let author = req.author.clone().unwrap_or_else(|| "technician".into());
    let initial = lfd::policy::initial_policy(&demo, &seg, Some(&row.task))
        .ok_or_else(|| StudioError::Conflict("the segmentation has no segments".into()))?;
    // The demonstration's variant, staged afresh: the robot starts where the person did.
    studio.load(&LoadRequest {
        task: row.task.clone(),
        variant: Some(row.variant.clone()),
        seed: req.seed,
        sensor: Sensor::Wrist,
    })?;
    let loaded = studio.loaded().ok_or(StudioError::NoTask)?;
    let augmenter = Augmenter::new(AugmentConfig::for_profile(&loaded.profile), &demo, initial);
    // The cell as the demonstration had it, for the reference pictures taken at the end.
    let (task, variant, seed) = (loaded.task.clone(), loaded.variant.clone(), req.seed);
    let jp = Arc::new(JobProgress::default());
    let source = Tracked::new(
        StepperSource::new(augmenter, MAX_AUGMENT_SECS),
        Arc::clone(&jp),
        progress,
        MAX_AUGMENT_SECS + 10.0,
    )
    .with_log(journal);
    let data = Arc::clone(&studio.data);
    let taught_from = TaughtFrom {
        recording: format!("{}.mcap", row.recording),
        variant: Some(row.variant.clone()),
        seed: Some(row.seed),
        style: Some(row.style.clone()),
        sensor: None,
    };
    let on_end = Box::new(
        move |end: JobEnd,
              _: &crate::session::JobContext|
              -> Result<serde_json::Value, crate::session::JobFailure> {
            let src = end
                .source
                .downcast::<Source>()
                .map_err(|_| "the job's source is not an augmentation")?;
            if src.timed_out {
                return Err(format!("augmentation did not end within {MAX_AUGMENT_SECS} s").into());
            }
            if let Some(p) = src.inner.problem.as_ref() {
                return Err(format!("augmentation stopped: {p}").into());
            }
            if let Some(p) = src.inner.stepper.problem() {
                return Err(format!("augmentation stopped: {p}").into());
            }
            let mut policy = src
                .inner
                .stepper
                .result()
                .map_err(|e| format!("the augmented policy is not valid: {e}"))?;
            policy.taught_from = Some(taught_from);
            // The reference features the camera aligns by (the first free-space node's, and
            // each plane node's), taken in a headless cell staged as the demonstration was —
            // as `studio teach` does; a policy without them replays unaligned: said, not refused.
            let vision = task
                .variant(&variant)
                .map_err(anyhow::Error::from)
                .and_then(|v| crate::tasks::task_cell(&task, v, Sensor::Wrist.model(seed)))
                .and_then(|cell| crate::vision::take_references(cell, &mut policy))
                .unwrap_or_else(|e| {
                    tracing::warn!("no visual reference: {e:#}");
                    format!("no visual reference: {e:#}")
                });
            let version = data
                .add_policy_version(NewPolicyVersion {
                    name: &name,
                    parent_id: None,
                    reason: &format!(
                        "augmented from demonstration {demo_id} (segmentation revision {revision})"
                    ),
                    author: &author,
                    policy: &policy,
                })
                .map_err(|e| format!("storing the policy: {e}"))?;
            let nodes: Vec<_> = policy
            .nodes
            .iter()
            .map(|n| serde_json::json!({ "id": n.id, "kind": n.kind, "expects": n.expected_event }))
            .collect();
            Ok(serde_json::json!({ "policy": version, "nodes": nodes, "vision": vision }))
        },
    );
    Ok(studio.session.start_job(JobSpec {
        kind: "augmentation",
        source: Box::new(source),
        progress: jp,
        on_end,
    })?)
}
