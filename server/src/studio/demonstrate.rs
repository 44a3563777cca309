//! The task's scripted demonstration as a job on the live cell, recorded and catalogued.
//!
//! The recording's catalogue row and its file are made together with the job's start: if
//! the job cannot start (another runs), the file is removed and nothing is listed. When the
//! program ends the recording is closed and listed complete, the success stages the part
//! reached are judged on ground truth between two ticks, and the demonstration is listed
//! with its seed and style.

use std::sync::Arc;

use serde::Deserialize;

use super::guide::{GuideHandle, Guiding, Recorded, guiding_source};
use super::{Studio, StudioError, close_recording};
use crate::drive::Demonstrator;
use crate::recording::RecorderOptions;
use crate::session::{JobEnd, JobInfo, JobProgress, JobSpec, Tracked};
use crate::store::{NewDemonstration, RecordingKind, StoreError};
use crate::tasks::StyleRanges;
use crate::teach::MAX_DEMO_SECS;

/// A scripted demonstration to run.
#[derive(Debug, Clone, Deserialize, utoipa::ToSchema)]
#[serde(deny_unknown_fields)]
pub struct DemonstrationRequest {
    /// The recording's name (letters, digits, '-', '_').
    pub name: String,
    /// The person's seed: style draws and tremor (default 0).
    #[serde(default)]
    pub seed: u64,
    /// A style as `--style` takes it (`natural`, `hurried,speed_scale=1.5..2`); default: the
    /// task file's.
    pub style: Option<String>,
}

pub(super) fn start(studio: &Studio, req: &DemonstrationRequest) -> Result<JobInfo, StudioError> {
    let loaded = studio.loaded().ok_or(StudioError::NoTask)?;
    let task = loaded.task.clone();
    let ranges = match &req.style {
        Some(text) => StyleRanges::parse(text, &task.file.demo.style)
            .map_err(|e| StudioError::Invalid(e.replace("--style", "style")))?,
        None => task.file.demo.style,
    };
    ranges
        .validate()
        .map_err(|e| StudioError::Invalid(format!("style: {e}")))?;
    let style = ranges.draw(req.seed);
    let style_text = style.describe();
    // Refused before anything moves: a taken name (the catalogue checks again as it lists).
    if studio.data.catalogue().recording(&req.name).is_ok() {
        return Err(StoreError::Exists {
            what: "recording",
            name: req.name.clone(),
        }
        .into());
    }
    // The person starts where the task starts.
    studio.reset()?;
    let demo = Demonstrator::with_style(
        task.file.demo.steps.clone(),
        loaded.hand_stiffness_n_per_m,
        task.file.demo.jitter_m,
        style,
        req.seed,
    );
    let progress = Arc::new(JobProgress::default());
    let source = Tracked::new(
        demo,
        Arc::clone(&progress),
        Demonstrator::progress,
        MAX_DEMO_SECS,
    );
    launch(
        studio,
        DemoJob {
            name: req.name.clone(),
            seed: req.seed,
            style: style_text,
            kind: "demonstration",
            source: Box::new(source),
            progress,
            problem_of: |source| {
                let tracked = source.downcast::<Tracked<Demonstrator>>().ok()?;
                if tracked.timed_out {
                    Some(format!("the program did not end within {MAX_DEMO_SECS} s"))
                } else {
                    tracked.inner.problem.clone()
                }
            },
        },
    )
}

/// A demonstration job: what it records and drives the robot with.
struct DemoJob {
    name: String,
    seed: u64,
    /// How it was given, for the catalogue.
    style: String,
    kind: &'static str,
    source: Box<dyn robot_bridge::LiveSource>,
    progress: Arc<JobProgress>,
    /// What went wrong, read off the source when it is back.
    problem_of: fn(Box<dyn std::any::Any + Send>) -> Option<String>,
}

/// Records and starts `job` on the loaded task (whose cell is staged).
fn launch(studio: &Studio, job: DemoJob) -> Result<JobInfo, StudioError> {
    let loaded = studio.loaded().ok_or(StudioError::NoTask)?;
    let task = loaded.task.clone();
    let DemoJob {
        name,
        seed,
        style: style_text,
        kind,
        source,
        progress,
        problem_of,
    } = job;
    let variant = task.variant(&loaded.variant)?.clone();
    let scene = task.scene(&variant).display().to_string();
    let options = RecorderOptions::with_metadata([
        ("kind", "demonstration".to_string()),
        ("task", task.file.name.clone()),
        ("variant", variant.name.clone()),
        ("seed", seed.to_string()),
        ("scene", scene.clone()),
        ("profile", task.file.profile.clone()),
        ("style", style_text.clone()),
    ]);
    let data = Arc::clone(&studio.data);
    let recording = name.clone();
    let on_end = Box::new(move |end: JobEnd, ctx: &crate::session::JobContext| {
        let row = close_recording(ctx, &data)?;
        let problem = problem_of(end.source);
        let stages = ctx
            .with_cell(|cell| crate::eval::StageResult::judge_all(&variant, cell))
            .map_err(|e| format!("judging the demonstration: {e}"))?;
        let stages = serde_json::Value::Object(
            stages
                .into_iter()
                .map(|s| (s.stage, serde_json::Value::Bool(s.reached)))
                .collect(),
        );
        let demo = data
            .catalogue()
            .add_demonstration(NewDemonstration {
                recording: &name,
                task: &task.file.name,
                variant: &variant.name,
                seed,
                style: &style_text,
                stages: &stages,
                problem: problem.as_deref(),
            })
            .map_err(|e| format!("listing the demonstration: {e}"))?;
        let value = serde_json::json!({ "demonstration": demo, "recording": row });
        match problem {
            // Kept and listed (nothing is lost), but the job says it went wrong.
            Some(p) => Err(crate::session::JobFailure::with_result(
                format!("{p} (recorded as '{name}')"),
                value,
            )),
            None => Ok(value),
        }
    });
    studio.start_recorded_job(
        &recording,
        RecordingKind::Demonstration,
        &scene,
        options,
        JobSpec {
            kind,
            source,
            progress,
            on_end,
        },
    )
}

/// A demonstration given by guiding the arm: the client moves the teaching hand — by velocity
/// or pose targets (`POST /api/v1/cell/guide`, see [`super::guide`]) or by streaming
/// `{"type":"guide","base_from_hand":…}` commands — while it records, and finishes it.
#[derive(Debug, Clone, Deserialize, utoipa::ToSchema)]
#[serde(deny_unknown_fields)]
pub struct GuidedRequest {
    /// The recording's name (letters, digits, '-', '_').
    pub name: String,
}

/// The longest a guided demonstration records, s.
pub const MAX_GUIDED_SECS: f64 = 600.0;

pub(super) fn start_guided(studio: &Studio, req: &GuidedRequest) -> Result<JobInfo, StudioError> {
    if studio.loaded().is_none() {
        return Err(StudioError::NoTask);
    }
    if studio.data.catalogue().recording(&req.name).is_ok() {
        return Err(StoreError::Exists {
            what: "recording",
            name: req.name.clone(),
        }
        .into());
    }
    studio.reset()?;
    let (source, progress, parts) = guiding_source(studio, None, MAX_GUIDED_SECS);
    let info = launch(
        studio,
        DemoJob {
            name: req.name.clone(),
            seed: 0,
            style: "guided by hand".into(),
            kind: "guided_demonstration",
            source: Box::new(source),
            progress,
            problem_of: |source| {
                let tracked = source.downcast::<Tracked<Guiding>>().ok()?;
                tracked.timed_out.then(|| {
                    format!("the guided demonstration ran past {MAX_GUIDED_SECS} s unfinished")
                })
            },
        },
    )?;
    *studio.lock_guiding() = Some(parts.into_handle(info.id, Some(Recorded::Demonstration)));
    Ok(info)
}

pub(super) fn finish_guided(studio: &Studio) -> Result<JobInfo, StudioError> {
    GuideHandle::finish_recording(&mut studio.lock_guiding(), studio, Recorded::Demonstration)
        .ok_or_else(|| StudioError::Conflict("no guided demonstration is recording".into()))
}
