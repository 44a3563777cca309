//! A task variant's cell staged for an episode: its scene, profile and initial conditions, the
//! start pose rotated and the fixtures moved as the task file declares, drawn from the seed.

use robot_bridge::{
    CellConfig, Command, LoopConfig, LoopIo, Robot, SensorModel, SetpointSource, SimCell, runtime,
};
use serde::Serialize;

use super::file::{Task, Variant};

/// Ticks the fingers get to settle on a part put in the hand before the episode starts.
const GRASP_SETTLE_TICKS: u64 = 300;

/// The rest window the F/T sensor is tared over before an episode starts, s (the arm holding
/// still, the part in the hand).
pub const TARE_WINDOW_SECS: f64 = 0.2;

/// Which F/T sensor an episode reads with (`--sensor`).
#[derive(
    Debug, Clone, Copy, Default, PartialEq, Eq, clap::ValueEnum, Serialize, serde::Deserialize,
)]
#[serde(rename_all = "snake_case")]
pub enum Sensor {
    /// A wrist F/T sensor of the Panda's class: noise, an offset and drift drawn per episode
    /// from its seed.
    #[default]
    Wrist,
    /// A perfect sensor (for comparisons and the paper's idealised figures).
    Ideal,
}

impl Sensor {
    /// Its name on the command line (`wrist`, `ideal`).
    pub fn name(self) -> &'static str {
        match self {
            Sensor::Wrist => "wrist",
            Sensor::Ideal => "ideal",
        }
    }

    /// The model of an episode seeded by `seed`.
    pub fn model(self, seed: u64) -> SensorModel {
        match self {
            Sensor::Wrist => SensorModel::wrist(seed),
            Sensor::Ideal => SensorModel::IDEAL,
        }
    }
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
    // Drawn after the others: a task without tilt draws what it drew before there was one.
    let t = f.tilt_deg.to_radians();
    let tilt = if t > 0.0 {
        [rng.random_range(-t..=t), rng.random_range(-t..=t)]
    } else {
        [0.0, 0.0]
    };
    shift_fixtures_tilted(task, cell, dx, dy, dyaw, tilt)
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
    shift_fixtures_tilted(task, cell, dx, dy, dyaw, [0.0, 0.0])
}

/// [`shift_fixtures`], the bodies also tilted by `tilt` (rad, about the base's x then y,
/// through the first body) before they turn.
fn shift_fixtures_tilted(
    task: &Task,
    cell: &mut SimCell,
    dx: f64,
    dy: f64,
    dyaw: f64,
    tilt: [f64; 2],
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
        * nalgebra::UnitQuaternion::from_euler_angles(tilt[0], tilt[1], dyaw)
        * nalgebra::Translation3::from(-pivot);
    for b in &f.bodies {
        let pose = cell
            .ground_truth_body_pose(b)
            .ok_or_else(|| anyhow::anyhow!("no fixture body '{b}'"))?;
        // A mocap body is moved; a free body (a part standing in a fixture) is put where the
        // shift takes it, at rest.
        if let Err(e) = cell.set_fixture_pose(b, &(shift * pose)) {
            cell.place_free_body(b, &(shift * pose)).map_err(|_| {
                anyhow::anyhow!("fixture body '{b}' is neither a mocap body nor a free body: {e}")
            })?;
        }
    }
    Ok(shift)
}

/// Puts the variant's resting joints (`joint_rest`) where `seed` draws them.
pub fn rest_joints(variant: &Variant, cell: &mut SimCell, seed: u64) -> anyhow::Result<()> {
    use rand::{Rng, SeedableRng};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed ^ 0x0a11_e57e);
    for r in &variant.joint_rest {
        let [lo, hi] = r.deg.map(f64::to_radians);
        let q = if hi > lo {
            rng.random_range(lo..=hi)
        } else {
            lo
        };
        cell.set_joint_position(&r.joint, q)?;
    }
    Ok(())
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
    sensor: Sensor,
) -> anyhow::Result<(SimCell, u64)> {
    let mut last = None;
    for draw in 0..START_DRAWS {
        let s = seed.wrapping_add(draw.wrapping_mul(0x9e37_79b9_7f4a_7c15));
        match task_cell_at(task, variant, perturbed_start(task, s), sensor.model(seed)) {
            Ok(mut cell) => {
                rest_joints(variant, &mut cell, seed)?;
                return Ok((cell, draw));
            }
            Err(e) => last = Some(e),
        }
    }
    Err(last.unwrap_or_else(|| anyhow::anyhow!("no start pose drawn"))).map_err(|e| {
        e.context(format!(
            "seed {seed}: no reachable start in {START_DRAWS} draws"
        ))
    })
}

/// The cell a task variant starts in: its scene, profile and initial conditions (unperturbed),
/// reading with `sensor`.
pub fn task_cell(task: &Task, variant: &Variant, sensor: SensorModel) -> anyhow::Result<SimCell> {
    task_cell_at(task, variant, None, sensor)
}

/// The cell of a task variant with the hand placed at `start` (the task's start pose when
/// `None`) before the part is put in it, its F/T sensor (`sensor`) tared over
/// [`TARE_WINDOW_SECS`] at rest with the part in the hand, as an operator does before a run.
pub fn task_cell_at(
    task: &Task,
    variant: &Variant,
    start: Option<nalgebra::Isometry3<f64>>,
    sensor: SensorModel,
) -> anyhow::Result<SimCell> {
    let mut cfg = CellConfig::new(task.scene(variant));
    cfg.sensor = sensor;
    cfg.profile = task.file.profile.clone();
    cfg.initial_gripper_g = task.file.initial.gripper_g;
    if let Some(q) = task.file.initial.q {
        cfg.initial_q = q;
    }
    let mut cell = SimCell::new(cfg)?;
    if let Some(p) = start.or(task.file.initial.start_pose.map(|p| p.isometry())) {
        cell.place_ee(&p)?;
    }
    let settle = if let Some(g) = &task.file.initial.grasped {
        cell.grasp_at_start(&g.body, &g.tcp_from_body.isometry(), g.width_m)?;
        // Let the fingers settle on the part before anything is measured.
        GRASP_SETTLE_TICKS
    } else {
        0
    };
    // Staging runs the cell's own loop, free-running and without a source: no session, no
    // taps. What the cell reported while it was staged (the tare) is not the episode's.
    let run_for = |cell: &mut SimCell, ticks: u64| {
        let cfg = LoopConfig {
            max_ticks: Some(ticks),
            ..LoopConfig::default()
        };
        runtime::run::<_, dyn SetpointSource>(cell, None, &cfg, LoopIo::default());
    };
    run_for(&mut cell, settle);
    cell.command(&Command::Tare {
        window_secs: TARE_WINDOW_SECS,
    })?;
    run_for(&mut cell, (TARE_WINDOW_SECS * 1000.0).round() as u64 + 1);
    anyhow::ensure!(!cell.taring(), "the F/T tare did not finish");
    let events = cell.events();
    while events.pop().is_some() {}
    Ok(cell)
}
