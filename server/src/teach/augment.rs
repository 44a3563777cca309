//! `studio teach`: one demonstration in, an augmented EC policy out. Demonstrates (the task's
//! scripted person) when no recording is given, segments, builds the un-augmented policy and
//! lets the robot augment it in the demonstration's cell (probing, trying transitions).

use std::path::{Path, PathBuf};

use lfd::policy::{
    AugmentConfig, Augmenter, PolicyGraph, PrimitiveKind, TaughtFrom, TransitionEvent,
};
use lfd::{Demonstration, SegmentationParams};
use robot_bridge::Robot;
use serde::Serialize;

use super::demonstrate::{DemoOptions, record_demo};
use crate::drive::StepperSource;
use crate::recording::read_recording;
use crate::session::Session;
use crate::tasks::{Task, task_cell};

/// Mixed into the teaching seed for the augmentation's sensor episode (another power-up of the
/// sensor than the demonstration's).
const AUGMENT_SENSOR_SEED: u64 = 0xa6_3e47;

/// The longest augmentation may run, simulated s.
pub const MAX_AUGMENT_SECS: f64 = 300.0;

/// What teaching produced.
#[derive(Debug, Clone, Serialize)]
pub struct TeachReport {
    pub task: String,
    pub variant: String,
    pub demonstration: PathBuf,
    pub segments: usize,
    /// The policy before augmentation (kinds by the 30° rule, events from segmentation).
    pub initial: PolicyGraph,
    /// The augmented policy.
    pub policy: PolicyGraph,
    /// The augmented policy's primitive kinds and expected events, in order.
    pub kinds: Vec<PrimitiveKind>,
    pub events: Vec<TransitionEvent>,
    /// Simulated time augmentation took, s.
    pub augmentation_secs: f64,
    /// What the wrist camera gave the first free-space node (its reference features), in words.
    pub vision: String,
}

/// Reads a recorded demonstration.
pub fn load_demonstration(path: &Path) -> anyhow::Result<Demonstration> {
    Ok(read_demonstration(path)?.0)
}

/// Reads a recorded demonstration and where it came from, as its metadata says.
pub fn read_demonstration(path: &Path) -> anyhow::Result<(Demonstration, TaughtFrom)> {
    let readout = read_recording(path)?;
    if let Some(t) = &readout.truncated {
        tracing::warn!("{}: read in part: {t}", path.display());
    }
    if readout.demonstration.is_empty() {
        anyhow::bail!("{}: the recording has no poses", path.display());
    }
    let meta = readout.metadata.get("ecstudio");
    let get = |k: &str| meta.and_then(|m| m.get(k)).cloned();
    let from = TaughtFrom {
        recording: path
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default(),
        variant: get("variant"),
        seed: get("seed").and_then(|s| s.parse().ok()),
        style: get("style"),
        sensor: get("sensor"),
    };
    Ok((readout.demonstration, from))
}

/// Teaches `task` from the demonstration at `demo` (recorded on `variant`), or from a new
/// scripted demonstration on `variant` given as `opts` say, written into `work_dir`. The
/// augmentation runs with `opts.sensor`, its episode drawn apart from the demonstration's.
pub fn teach(
    task: &Task,
    variant: &str,
    demo: Option<&Path>,
    opts: &DemoOptions,
    work_dir: &Path,
) -> anyhow::Result<TeachReport> {
    let seed = opts.seed;
    let v = task.variant(variant)?;
    let path = match demo {
        Some(p) => p.to_path_buf(),
        None => {
            std::fs::create_dir_all(work_dir)?;
            // Named by everything that makes it: two teachings with another style or sensor in
            // one folder do not write over each other's demonstration.
            let style = opts
                .style
                .unwrap_or(task.file.demo.style)
                .preset_name()
                .unwrap_or("custom");
            let out = work_dir.join(format!(
                "demo_{}_{}_{style}_{}_{seed}.mcap",
                task.file.name,
                v.name,
                opts.sensor.name()
            ));
            let summary = record_demo(task, &v.name, opts, &out)?;
            if let Some(p) = summary.problem.as_ref().or(summary.stop.as_ref()) {
                anyhow::bail!("the demonstration went wrong: {p}");
            }
            // The person sees whether the part went in: a demonstration that did not do the
            // task is given again, not taught from.
            if let Some(stage) = summary.unreached_stage() {
                anyhow::bail!(
                    "the scripted demonstration (seed {seed}, {}) did not do the task: stage \
                     '{stage}' not reached; give it again with another --seed",
                    summary.style
                );
            }
            out
        }
    };
    let (demonstration, taught_from) = read_demonstration(&path)?;
    let seg = lfd::segment(&demonstration, &SegmentationParams::default());
    let initial = lfd::policy::initial_policy(&demonstration, &seg, Some(&task.file.name))
        .ok_or_else(|| anyhow::anyhow!("the demonstration has no segments"))?;
    let cell = task_cell(task, v, opts.sensor.model(seed ^ AUGMENT_SENSOR_SEED))?;
    let config = AugmentConfig::for_profile(cell.profile());
    let augmenter = Augmenter::new(config, &demonstration, initial.clone());
    let mut source = StepperSource::new(augmenter, MAX_AUGMENT_SECS);
    let t0 = cell.state().time_secs;
    let mut session = Session::headless(cell);
    session.run(Some(&mut source), (MAX_AUGMENT_SECS * 1000.0) as u64 + 1000)?;
    if let Some(p) = &source.problem {
        anyhow::bail!("augmentation stopped: {p}");
    }
    if let Some(p) = source.stepper.problem() {
        anyhow::bail!("augmentation stopped: {p}");
    }
    let mut policy = source.stepper.result()?;
    policy.taught_from = Some(taught_from);
    // The reference features of the first free-space node, from the cell as the demonstration
    // had it (a policy without them replays unaligned: said, not refused).
    let vision = match crate::vision::take_references(
        task_cell(task, v, opts.sensor.model(seed ^ AUGMENT_SENSOR_SEED))?,
        &mut policy,
    ) {
        Ok(said) => said,
        Err(e) => {
            tracing::warn!("no visual reference: {e:#}");
            format!("no visual reference: {e:#}")
        }
    };
    Ok(TeachReport {
        task: task.file.name.clone(),
        variant: v.name.clone(),
        demonstration: path,
        segments: seg.segments.len(),
        kinds: policy.nodes.iter().map(|n| n.kind).collect(),
        events: policy.nodes.iter().map(|n| n.expected_event).collect(),
        initial,
        policy,
        augmentation_secs: session.cell().state().time_secs - t0,
        vision,
    })
}
