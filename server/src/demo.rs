//! `studio demo`: a task's scripted demonstration, recorded like a person's.

use std::path::Path;

use robot_bridge::{CellConfig, Robot, SimCell};
use serde::Serialize;

use crate::recording::{Recorder, RecorderOptions};
use crate::runner::run_headless;
use crate::tasks::demonstrator::Demonstrator;
use crate::tasks::{Task, Variant};

/// The longest a demonstration may run, s.
pub const MAX_DEMO_SECS: f64 = 120.0;

/// What a recorded demonstration did.
#[derive(Debug, Clone, Serialize)]
pub struct DemoSummary {
    pub task: String,
    pub variant: String,
    pub seed: u64,
    pub ticks: u64,
    pub duration_secs: f64,
    /// Success stages reached (ground truth), in order.
    pub stages: Vec<(String, bool)>,
    /// What went wrong in the program, if anything (a contact never found…).
    pub problem: Option<String>,
    /// A supervisor stop during the demonstration, if any.
    pub stop: Option<String>,
}

/// The start pose of a task perturbed as its file declares: rotated by U(−r, r) about each of
/// the base axes (about the TCP), r = `initial.start_rotation_deg`, drawn from `seed`.
pub fn perturbed_start(task: &Task, seed: u64) -> Option<nalgebra::Isometry3<f64>> {
    use rand::{Rng, SeedableRng};
    let start = task.file.initial.start_pose?.isometry();
    let r = task.file.initial.start_rotation_deg.to_radians();
    if r == 0.0 {
        return Some(start);
    }
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let mut axis = || rng.random_range(-r..=r);
    let (rx, ry, rz) = (axis(), axis(), axis());
    let delta = nalgebra::UnitQuaternion::from_euler_angles(rx, ry, rz);
    Some(nalgebra::Isometry3::from_parts(
        start.translation,
        delta * start.rotation,
    ))
}

/// Moves the task's fixtures by the perturbation drawn from `seed` (see `FixtureOffset`).
/// Returns the shift applied (a rigid transform in the base frame).
pub fn perturb_fixtures(
    task: &Task,
    cell: &mut SimCell,
    seed: u64,
) -> anyhow::Result<nalgebra::Isometry3<f64>> {
    use rand::{Rng, SeedableRng};
    let Some(f) = &task.file.initial.fixture_offset else {
        return Ok(nalgebra::Isometry3::identity());
    };
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed ^ 0x5eed_f1c7);
    let xy = f.xy_m;
    let yaw = f.yaw_deg.to_radians();
    let (dx, dy) = if xy > 0.0 {
        (rng.random_range(-xy..=xy), rng.random_range(-xy..=xy))
    } else {
        (0.0, 0.0)
    };
    let dyaw = if yaw > 0.0 {
        rng.random_range(-yaw..=yaw)
    } else {
        0.0
    };
    shift_fixtures(task, cell, dx, dy, dyaw)
}

/// Moves the task's fixture bodies together by `dx`, `dy` (m, base frame) and `dyaw` (rad,
/// about the first body). Returns the shift applied.
pub fn shift_fixtures(
    task: &Task,
    cell: &mut SimCell,
    dx: f64,
    dy: f64,
    dyaw: f64,
) -> anyhow::Result<nalgebra::Isometry3<f64>> {
    let Some(f) = &task.file.initial.fixture_offset else {
        anyhow::bail!(
            "task '{}' declares no fixture bodies (initial.fixture_offset)",
            task.file.name
        );
    };
    let pivot = cell
        .ground_truth_body_pose(&f.bodies[0])
        .ok_or_else(|| anyhow::anyhow!("no fixture body '{}'", f.bodies[0]))?
        .translation
        .vector;
    let shift = nalgebra::Translation3::new(pivot.x + dx, pivot.y + dy, pivot.z)
        * nalgebra::UnitQuaternion::from_euler_angles(0.0, 0.0, dyaw)
        * nalgebra::Translation3::from(-pivot);
    for b in &f.bodies {
        let pose = cell
            .ground_truth_body_pose(b)
            .ok_or_else(|| anyhow::anyhow!("no fixture body '{b}'"))?;
        cell.set_fixture_pose(b, &(shift * pose))?;
    }
    Ok(shift)
}

/// How many times an episode's start perturbation is drawn before giving up: a draw the arm
/// cannot reach is drawn again (for every method alike, so the start distribution is the
/// task's restricted to what the arm reaches).
pub const START_DRAWS: u64 = 5;

/// The cell of a task variant at the start pose perturbed by `seed` (redrawn, with seeds
/// derived from it, while the arm cannot reach the draw). Returns the cell and the draw used.
pub fn perturbed_task_cell(
    task: &Task,
    variant: &Variant,
    seed: u64,
) -> anyhow::Result<(SimCell, u64)> {
    let mut last = None;
    for draw in 0..START_DRAWS {
        let s = seed.wrapping_add(draw.wrapping_mul(0x9e37_79b9_7f4a_7c15));
        match task_cell_at(task, variant, perturbed_start(task, s)) {
            Ok(cell) => return Ok((cell, draw)),
            Err(e) => last = Some(e),
        }
    }
    Err(last.unwrap_or_else(|| anyhow::anyhow!("no start pose drawn"))).map_err(|e| {
        e.context(format!(
            "seed {seed}: no reachable start in {START_DRAWS} draws"
        ))
    })
}

/// The cell a task variant starts in: its scene, profile and initial conditions (unperturbed).
pub fn task_cell(task: &Task, variant: &Variant) -> anyhow::Result<SimCell> {
    task_cell_at(task, variant, None)
}

/// The cell of a task variant with the hand placed at `start` (the task's start pose when
/// `None`) before the part is put in it.
pub fn task_cell_at(
    task: &Task,
    variant: &Variant,
    start: Option<nalgebra::Isometry3<f64>>,
) -> anyhow::Result<SimCell> {
    let mut cfg = CellConfig::new(task.scene(variant));
    cfg.profile = task.file.profile.clone();
    cfg.initial_gripper_g = task.file.initial.gripper_g;
    if let Some(q) = task.file.initial.q {
        cfg.initial_q = q;
    }
    let mut cell = SimCell::new(cfg)?;
    if let Some(p) = start.or(task.file.initial.start_pose.map(|p| p.isometry())) {
        cell.place_ee(&p)?;
    }
    if let Some(g) = &task.file.initial.grasped {
        cell.grasp_at_start(&g.body, &g.tcp_from_body.isometry(), g.width_m)?;
        // Let the fingers settle on the part before anything is recorded.
        crate::runner::run_headless(&mut cell, None, 300, None)?;
    }
    Ok(cell)
}

/// Runs the task's scripted demonstration on `variant` with tremor from `seed`, recording it
/// to `out` (MCAP).
pub fn record_demo(
    task: &Task,
    variant: &str,
    seed: u64,
    out: &Path,
) -> anyhow::Result<DemoSummary> {
    let v = task.variant(variant)?;
    let mut cell = task_cell(task, v)?;
    let mut demo = Demonstrator::new(
        task.file.demo.steps.clone(),
        cell.config().hand.stiffness_n_per_m,
        task.file.demo.jitter_m,
        seed,
    );
    let mut options = RecorderOptions::default();
    for (k, val) in [
        ("kind", "demonstration".to_string()),
        ("task", task.file.name.clone()),
        ("variant", v.name.clone()),
        ("seed", seed.to_string()),
        ("scene", task.scene(v).display().to_string()),
        ("profile", task.file.profile.clone()),
    ] {
        options.metadata.insert(k.into(), val);
    }
    let mut rec = Recorder::create(out, options)?;
    let report = run_headless(
        &mut cell,
        Some(&mut demo),
        (MAX_DEMO_SECS * 1000.0) as u64,
        Some(&mut rec),
    )?;
    rec.finish()?;
    Ok(DemoSummary {
        task: task.file.name.clone(),
        variant: v.name.clone(),
        seed,
        ticks: report.ticks,
        duration_secs: report.ticks as f64 * 1e-3,
        stages: v
            .success
            .iter()
            .map(|s| (s.stage.clone(), s.holds(&cell)))
            .collect(),
        problem: demo.problem.clone(),
        stop: cell.state().stop.map(|r| r.to_string()),
    })
}
