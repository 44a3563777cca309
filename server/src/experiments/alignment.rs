//! The paper's appendix experiment: visual alignment's error from start poses around a
//! target, with and without vision-based augmentation, in the default and the extra light.
//!
//! The target pose looks down at the puzzle board from `height_m` above its top. The
//! reference frame is taken there in the default light. Vision-based augmentation (paper Sec.
//! V-C-2) looks at the board from a sweep of viewpoints around the target, matches each view
//! to the reference, lifts the matches with the view's depth and counts a match valid when it
//! lies within 2 cm of the reference feature's position (both in the base frame, from the
//! hand's own kinematics); a feature's score is its valid matches over the views, and features
//! scoring below 0.2 are dropped. Then, from each of `starts` poses on a circle of `radius_m`
//! around the target (at its height, each turned about the vertical by up to `start_yaw_deg`),
//! the visual aligner servoes until it converges. The board has not moved, so the transform it
//! finds should be the identity: its translation and rotation are the alignment error.

use ec_vision::AlignConfig;
use ec_vision::servo::{ServoConfig, VisualAligner};
use lfd::primitives::{Aligning, VisualReference};
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use robot_bridge::{Gains, Robot, SensorModel, SimCell};

use crate::drive::PrimitiveSource;
use crate::session::Session;
use crate::tasks::{Task, task_cell_at};
use crate::vision::{SweepSettings, WristCamera, move_to, pruned, reference_here, score_reference};

/// The experiment's numbers.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AppendixSettings {
    /// The camera's height above the board's top at the target, m.
    pub height_m: f64,
    /// The start poses' circle, m, how many, and their largest turn about the vertical, °.
    pub radius_m: f64,
    pub starts: usize,
    pub start_yaw_deg: f64,
    /// The augmentation's viewpoint sweep: how many views, on a circle of this radius, m.
    pub sweep_views: usize,
    pub sweep_radius_m: f64,
    /// A match is valid within this of its reference position, m; features scoring below
    /// `min_score` are dropped (the paper: 2 cm, 0.2).
    pub valid_m: f64,
    pub min_score: f32,
}

impl Default for AppendixSettings {
    fn default() -> Self {
        AppendixSettings {
            height_m: 0.28,
            radius_m: 0.15,
            starts: 10,
            start_yaw_deg: 15.0,
            sweep_views: 8,
            sweep_radius_m: 0.08,
            valid_m: 0.02,
            min_score: 0.2,
        }
    }
}

/// One alignment from one start pose.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct AlignTrial {
    pub start: usize,
    /// The alignment error, mm and °, when it aligned.
    pub error_mm: Option<f64>,
    pub error_deg: Option<f64>,
    pub looks: usize,
    /// Why it did not align, if it did not.
    pub failure: Option<String>,
}

/// One cell of the experiment: with or without augmentation, in one light.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct AppendixCase {
    pub augmented: bool,
    pub extra_light: bool,
    /// The reference features it aligned on.
    pub features: usize,
    pub trials: Vec<AlignTrial>,
    /// Over the trials that aligned.
    pub mean_mm: f64,
    pub mean_deg: f64,
    pub aligned: usize,
}

/// The target pose (TCP, base frame): the camera `height_m` above the board's top, looking
/// down at its centre, the hand turned as the task's start pose is.
fn target_pose(
    task: &Task,
    cell: &mut SimCell,
    s: &AppendixSettings,
) -> anyhow::Result<Isometry3<f64>> {
    let board = cell
        .ground_truth_body_pose("board")
        .ok_or_else(|| anyhow::anyhow!("the puzzle scene has no body 'board'"))?;
    let cam = WristCamera::of(cell)?;
    let turn = task
        .file
        .initial
        .start_pose
        .map(|p| p.isometry().rotation)
        .unwrap_or_else(UnitQuaternion::identity);
    let cam_at = board.translation.vector + Vector3::new(0.0, 0.0, s.height_m);
    let offset = turn * cam.ee_from_cam.translation.vector;
    Ok(Isometry3::from_parts(
        Translation3::from(cam_at - offset),
        turn,
    ))
}

/// The cell with the hand at `at`, the ideal sensor.
fn cell_at(task: &Task, at: Option<Isometry3<f64>>) -> anyhow::Result<SimCell> {
    let v = task.variant(&task.file.demo.variant)?;
    task_cell_at(task, v, at, SensorModel::IDEAL)
}

/// One alignment from `start` on `reference`, in the light asked for.
fn align_from(
    task: &Task,
    start: Isometry3<f64>,
    reference: &VisualReference,
    extra_light: bool,
) -> anyhow::Result<(Option<Isometry3<f64>>, usize, Option<String>)> {
    let mut cell = cell_at(task, Some(start))?;
    cell.set_extra_light(extra_light);
    let cam = WristCamera::of(&mut cell)?;
    let aligner = VisualAligner::new(
        reference,
        cam.intrinsics,
        cam.ee_from_cam,
        AlignConfig::default(),
        ServoConfig::default(),
    );
    let now = cell.state().time_secs;
    let aligning = Aligning::new(
        Box::new(aligner),
        reference.base_from_ee,
        start,
        Gains::TABLE_I,
        None,
        (0.003, 0.03, 3.0),
        now,
    );
    let mut source = PrimitiveSource::new(aligning, 40.0);
    let mut session = Session::headless(cell);
    session.run(Some(&mut source), 41_000)?;
    let a = &source.primitive;
    Ok(match &a.result {
        Some(Ok(t)) => (Some(*t), a.looks, None),
        Some(Err(e)) => (None, a.looks, Some(e.clone())),
        None => (None, a.looks, Some("did not finish in 40 s".into())),
    })
}

/// Runs the four cells of the experiment.
pub fn run(task: &Task, s: &AppendixSettings) -> anyhow::Result<Vec<AppendixCase>> {
    let mut cell = cell_at(task, None)?;
    let target = target_pose(task, &mut cell, s)?;
    let mut cell = move_to(cell_at(task, Some(target))?, target)?;
    let cam = WristCamera::of(&mut cell)?;
    let plain = reference_here(&mut cell, &cam)?;
    let mut scored = plain.clone();
    score_reference(
        cell,
        &cam,
        &mut scored,
        &SweepSettings {
            views: s.sweep_views,
            radius_m: s.sweep_radius_m,
            valid_m: s.valid_m,
        },
    )?;
    let pruned = pruned(&scored, s.min_score);
    let starts: Vec<Isometry3<f64>> = (0..s.starts)
        .map(|k| {
            let a = std::f64::consts::TAU * k as f64 / s.starts.max(1) as f64;
            let yaw = s.start_yaw_deg.to_radians() * a.sin();
            let p = target.translation.vector
                + Vector3::new(s.radius_m * a.cos(), s.radius_m * a.sin(), 0.0);
            Isometry3::from_parts(
                Translation3::from(p),
                UnitQuaternion::from_euler_angles(0.0, 0.0, yaw) * target.rotation,
            )
        })
        .collect();
    let mut cases = Vec::new();
    for extra_light in [false, true] {
        for (augmented, reference) in [(false, &plain), (true, &pruned)] {
            let mut trials = Vec::new();
            for (k, start) in starts.iter().enumerate() {
                let (t, looks, failure) = align_from(task, *start, reference, extra_light)?;
                trials.push(AlignTrial {
                    start: k,
                    error_mm: t.map(|t| t.translation.vector.norm() * 1e3),
                    error_deg: t.map(|t| t.rotation.angle().to_degrees()),
                    looks,
                    failure,
                });
            }
            let ok: Vec<_> = trials.iter().filter(|t| t.error_mm.is_some()).collect();
            let n = ok.len().max(1) as f64;
            cases.push(AppendixCase {
                augmented,
                extra_light,
                features: reference.len(),
                mean_mm: ok.iter().filter_map(|t| t.error_mm).sum::<f64>() / n,
                mean_deg: ok.iter().filter_map(|t| t.error_deg).sum::<f64>() / n,
                aligned: ok.len(),
                trials,
            });
        }
    }
    Ok(cases)
}
