//! A task's scripted demonstration, recorded like a person's (`studio demo`, and the first
//! step of `studio teach` when no recording is given).

use std::path::Path;

use robot_bridge::Robot;
use serde::Serialize;

use crate::drive::Demonstrator;
use crate::recording::RecorderOptions;
use crate::session::Session;
use crate::tasks::{Sensor, StyleRanges, Task, task_cell};

/// The longest a demonstration may run, s.
pub const MAX_DEMO_SECS: f64 = 120.0;

/// What a recorded demonstration did.
#[derive(Debug, Clone, Serialize)]
pub struct DemoSummary {
    pub task: String,
    pub variant: String,
    pub seed: u64,
    /// The person's style as drawn for this seed.
    pub style: String,
    pub ticks: u64,
    pub duration_secs: f64,
    /// Success stages reached (ground truth), in order.
    pub stages: Vec<(String, bool)>,
    /// What went wrong in the program, if anything (a contact never found…).
    pub problem: Option<String>,
    /// A supervisor stop during the demonstration, if any.
    pub stop: Option<String>,
}

impl DemoSummary {
    /// The first success stage the demonstration did not reach, if any: a demonstration that
    /// did not do the task.
    pub fn unreached_stage(&self) -> Option<&str> {
        self.stages
            .iter()
            .find(|(_, reached)| !*reached)
            .map(|(stage, _)| stage.as_str())
    }
}

/// How a scripted demonstration is given: the seed of the person's draws and the sensor the
/// cell records with.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct DemoOptions {
    /// Seed of the person's draws (tremor, style) and of the sensor's episode.
    pub seed: u64,
    /// The F/T sensor the demonstration is recorded with.
    pub sensor: Sensor,
    /// The ranges the person's style is drawn from (default: the task file's).
    pub style: Option<StyleRanges>,
}

impl DemoOptions {
    /// The default demonstration with seed `seed`.
    pub fn seeded(seed: u64) -> Self {
        DemoOptions {
            seed,
            ..Default::default()
        }
    }
}

/// Runs the task's scripted demonstration on `variant` as `opts` say, recording it to `out`
/// (MCAP).
pub fn record_demo(
    task: &Task,
    variant: &str,
    opts: &DemoOptions,
    out: &Path,
) -> anyhow::Result<DemoSummary> {
    let seed = opts.seed;
    let v = task.variant(variant)?;
    let cell = task_cell(task, v, opts.sensor.model(seed))?;
    let ranges = opts.style.unwrap_or(task.file.demo.style);
    ranges.validate().map_err(|e| anyhow::anyhow!(e))?;
    let style = ranges.draw(seed);
    let style_text = style.describe();
    let mut demo = Demonstrator::with_style(
        task.file.demo.steps.clone(),
        cell.config().hand.stiffness_n_per_m,
        task.file.demo.jitter_m,
        style,
        seed,
    );
    let cell_sensor = *cell.sensor();
    let mut session = Session::headless(cell);
    session.start_recording(
        out,
        RecorderOptions::with_metadata([
            ("kind", "demonstration".to_string()),
            ("task", task.file.name.clone()),
            ("variant", v.name.clone()),
            ("seed", seed.to_string()),
            ("scene", task.scene(v).display().to_string()),
            ("profile", task.file.profile.clone()),
            ("sensor", cell_sensor.describe()),
            ("style", style_text.clone()),
        ]),
    )?;
    let report = session.run(Some(&mut demo), (MAX_DEMO_SECS * 1000.0) as u64)?;
    session.stop_recording()?;
    let cell = session.cell();
    Ok(DemoSummary {
        task: task.file.name.clone(),
        variant: v.name.clone(),
        seed,
        style: style_text,
        ticks: report.ticks,
        duration_secs: report.ticks as f64 * 1e-3,
        stages: v
            .success
            .iter()
            .map(|s| (s.stage.clone(), s.holds(cell)))
            .collect(),
        problem: demo.problem.clone(),
        stop: cell.state().stop.map(|r| r.to_string()),
    })
}
