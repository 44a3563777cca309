//! The wrist camera in teaching and execution: the reference features a free-space node
//! aligns by (taken in teaching, at the node's reference waypoint, from the cell the
//! demonstration was given in), vision-based augmentation's scores of them, and the visual
//! aligners the executor steps with them (`ec_vision::servo`). Frames reach the aligner
//! through the loop's frame requests (`SetpointSource::wants_frame`), off the control tick.
//!
//! **Vision-based augmentation** (paper Sec. V-C-2): from the reference pose the hand visits
//! a sweep of viewpoints around it (`SweepSettings`); each view's features are matched to the
//! reference's and lifted with the view's depth, and a match is valid when it lies within
//! 2 cm of its reference feature's position (both in the base frame, from the hand's own
//! kinematics). A feature's score is its valid matches over the views. Every feature is kept
//! with its score; the aligner drops those below 0.2 unless told not to (the ablation).
//!
//! A plane node's reference is the frame at its phase's last waypoint, reached by replaying
//! the demonstration (pressing as it pressed) from the free-space reference on; the plane
//! primitive servoes towards it on the surface. It is not scored: the sweep would drag the
//! part across the board.

use anyhow::Context;
use ec_vision::servo::{ServoConfig, VisualAligner, cv_from_mujoco_camera, to_visual};
use ec_vision::{AlignConfig, Depth, Image, Intrinsics, extract, lift, match_features};
use lfd::executor::AlignerFactory;
use lfd::policy::{PolicyGraph, PrimitiveParams};
use lfd::primitives::{
    Aligner, FreeSpaceConfig, FreeSpacePrimitive, IdentityAligner, VisualReference,
    reference_waypoint,
};
use nalgebra::{Isometry3, Point3, Translation3, Vector3};
use robot_bridge::render::WRIST_SIZE_PX;
use robot_bridge::sim::WRIST_CAMERA;
use robot_bridge::{Robot, SimCell};

use crate::drive::{GoalTour, PrimitiveSource};
use crate::session::Session;

/// The wrist camera as the aligner needs it: its intrinsics and where it sits on the hand
/// (OpenCV's axes).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WristCamera {
    pub intrinsics: Intrinsics,
    pub ee_from_cam: Isometry3<f64>,
}

impl WristCamera {
    /// The wrist camera of `cell` (its model's `wrist_rgbd` at 640×480).
    pub fn of(cell: &mut SimCell) -> anyhow::Result<Self> {
        let view = cell.named_camera(WRIST_CAMERA, WRIST_SIZE_PX)?;
        let i = view.intrinsics();
        let ee = cell.state().base_from_ee;
        Ok(WristCamera {
            intrinsics: Intrinsics {
                width: WRIST_SIZE_PX.0,
                height: WRIST_SIZE_PX.1,
                fx: i.fx,
                fy: i.fy,
                cx: i.cx,
                cy: i.cy,
            },
            ee_from_cam: ee.inverse() * view.base_from_camera * cv_from_mujoco_camera(),
        })
    }

    /// The executor's aligners: visual servoing on a node's reference features (those that
    /// vision-based augmentation scored at least `min_score`; 0: all), the identity for a node
    /// without them.
    pub fn aligners(self, min_score: f32) -> AlignerFactory {
        Box::new(move |node| -> Box<dyn Aligner> {
            match &node.params {
                PrimitiveParams::FreeSpace {
                    visual_reference: Some(r),
                    ..
                } => Box::new(VisualAligner::new(
                    &pruned(r, min_score),
                    self.intrinsics,
                    self.ee_from_cam,
                    AlignConfig::default(),
                    ServoConfig::default(),
                )),
                PrimitiveParams::Plane {
                    visual_reference: Some(r),
                    ..
                } => Box::new(VisualAligner::new(
                    r,
                    self.intrinsics,
                    self.ee_from_cam,
                    AlignConfig::default(),
                    ServoConfig::default(),
                )),
                _ => Box::new(IdentityAligner),
            }
        })
    }
}

/// The features of a frame from `cell`'s wrist camera where the hand is now, lifted with its
/// depth.
pub fn reference_here(cell: &mut SimCell, cam: &WristCamera) -> anyhow::Result<VisualReference> {
    let frame = cell.camera_frame()?;
    let (w, h) = frame.size_px;
    let config = AlignConfig::default();
    let feats = extract(
        &Image {
            width: w,
            height: h,
            rgb: &frame.rgb,
        },
        &config,
    )?;
    let reference = lift(
        feats,
        &Depth {
            width: w,
            height: h,
            metres: &frame.depth_m,
        },
        &cam.intrinsics,
        &config,
    )?;
    let ee = cell.state().base_from_ee;
    Ok(to_visual(
        &reference,
        lfd::policy::TrajectoryPoint::new(cell.state().time_secs, &ee, cell.state().gripper.g),
        [w, h],
    ))
}

/// The viewpoint sweep of vision-based augmentation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SweepSettings {
    /// How many views, on a circle of this radius around the reference pose, m.
    pub views: usize,
    pub radius_m: f64,
    /// A match is valid within this of its reference position, m (the paper: 2 cm).
    pub valid_m: f64,
}

impl Default for SweepSettings {
    fn default() -> Self {
        SweepSettings {
            views: 8,
            radius_m: 0.08,
            valid_m: 0.02,
        }
    }
}

/// Features that vision-based augmentation dropped score below this (the paper: 0.2).
pub const MIN_SCORE: f32 = 0.2;

/// `reference` without the features scoring below `min_score` (all of them when it was not
/// scored or `min_score` is 0).
pub fn pruned(reference: &VisualReference, min_score: f32) -> VisualReference {
    if reference.scores.len() != reference.len() || min_score <= 0.0 {
        return reference.clone();
    }
    let mut out = VisualReference {
        pixels: Vec::new(),
        points_m: Vec::new(),
        descriptors: Vec::new(),
        scores: Vec::new(),
        ..reference.clone()
    };
    for (i, &score) in reference.scores.iter().enumerate() {
        if score >= min_score {
            out.pixels.push(reference.pixels[i]);
            out.points_m.push(reference.points_m[i]);
            out.descriptors
                .extend_from_slice(&reference.descriptors[128 * i..128 * (i + 1)]);
            out.scores.push(score);
        }
    }
    out
}

/// The hand moved to `goal` and held there until still (free-space gains).
pub fn move_to(cell: SimCell, goal: Isometry3<f64>) -> anyhow::Result<SimCell> {
    let mut tour = GoalTour::new(vec![goal], robot_bridge::Gains::TABLE_I, 2.0);
    let mut session = Session::headless(cell);
    session.run(Some(&mut tour), 2_100)?;
    Ok(session.into_cell())
}

/// Vision-based augmentation: `reference` with every feature scored by the sweep (see the
/// module's doc); the cell's hand is taken around it and back.
pub fn score_reference(
    mut cell: SimCell,
    cam: &WristCamera,
    reference: &mut VisualReference,
    s: &SweepSettings,
) -> anyhow::Result<SimCell> {
    let r = ec_vision::servo::to_reference(reference).map_err(anyhow::Error::msg)?;
    let ref_pose = reference.base_from_ee.pose();
    let ref_cam = ref_pose * cam.ee_from_cam;
    let ref_base: Vec<Point3<f64>> = r
        .points
        .iter()
        .map(|p| ref_cam * Point3::from(*p))
        .collect();
    let mut valid = vec![0usize; r.points.len()];
    let config = AlignConfig::default();
    for k in 0..s.views {
        let a = std::f64::consts::TAU * k as f64 / s.views as f64;
        let view = Translation3::new(s.radius_m * a.cos(), s.radius_m * a.sin(), 0.0) * ref_pose;
        cell = move_to(cell, view)?;
        let frame = cell.camera_frame()?;
        let (w, h) = frame.size_px;
        let Ok(feats) = extract(
            &Image {
                width: w,
                height: h,
                rgb: &frame.rgb,
            },
            &config,
        ) else {
            continue;
        };
        let cur_cam = cell.state().base_from_ee * cam.ee_from_cam;
        for (ri, ci) in match_features(&r, &feats, &config)? {
            let [u, v] = feats.pixels[ci];
            let (x, y) = (u.round() as i64, v.round() as i64);
            if x < 0 || y < 0 || x >= i64::from(w) || y >= i64::from(h) {
                continue;
            }
            let z = f64::from(frame.depth_m[y as usize * w as usize + x as usize]);
            if z <= 0.0 {
                continue;
            }
            let p = cur_cam * Point3::from(cam.intrinsics.unproject(f64::from(u), f64::from(v), z));
            if (p - ref_base[ri]).norm() <= s.valid_m {
                valid[ri] += 1;
            }
        }
    }
    let views = s.views.max(1) as f32;
    reference.scores = valid.iter().map(|&n| n as f32 / views).collect();
    move_to(cell, ref_pose)
}

/// Takes the reference features of `policy`'s first node, when it is a free-space one, in
/// `cell` (staged as the demonstration was: the same variant and fixture pose): the hand is
/// taken along the node's trajectory to its reference waypoint (the highest) and the frame
/// there is lifted. Then on along the demonstration: each plane node's reference at its last
/// waypoint, and each later free-space node's at its highest when that lies [`ELSEWHERE_M`]
/// or more from the last reference taken. Returns what it did, in words.
pub fn take_references(cell: SimCell, policy: &mut PolicyGraph) -> anyhow::Result<String> {
    let Some(node) = policy.nodes.first_mut() else {
        return Ok("no nodes".into());
    };
    let PrimitiveParams::FreeSpace {
        trajectory,
        visual_reference,
        ..
    } = &mut node.params
    else {
        return Ok(format!(
            "{} is not free-space: no visual reference",
            node.id
        ));
    };
    if trajectory.is_empty() {
        return Ok(format!(
            "{} has no trajectory: no visual reference",
            node.id
        ));
    }
    let k = reference_waypoint(trajectory);
    let config = FreeSpaceConfig {
        align: false,
        ..FreeSpaceConfig::default()
    };
    let to_reference =
        FreeSpacePrimitive::new(config, trajectory[..=k].to_vec(), Box::new(IdentityAligner));
    let mut source = PrimitiveSource::new(to_reference, 30.0);
    let mut session = Session::headless(cell);
    session.run(Some(&mut source), 31_000)?;
    if let Some(p) = &source.problem {
        anyhow::bail!("going to {}'s reference waypoint: {p}", node.id);
    }
    let mut cell = session.into_cell();
    let cam = WristCamera::of(&mut cell)?;
    let r = reference_here(&mut cell, &cam)
        .with_context(|| format!("the wrist camera at {}'s reference waypoint", node.id))?;
    let mut r = r;
    let cell = score_reference(cell, &cam, &mut r, &SweepSettings::default())?;
    let said = format!(
        "{}: {} reference features at its reference waypoint ({:.3} m up), {} of them seen \
         again from the viewpoint sweep (score ≥ {MIN_SCORE})",
        node.id,
        r.len(),
        trajectory[k].position_m[2],
        pruned(&r, MIN_SCORE).len()
    );
    let mut last_reference = Vector3::from(trajectory[k].position_m);
    let mut replay = trajectory[k..].to_vec();
    *visual_reference = Some(Box::new(r));
    let mut said = said;
    // On along the demonstration (the nodes up to the first that is neither free-space nor
    // plane): to each plane phase's end, and to the reference waypoint of each later
    // free-space node that goes elsewhere — 10 cm or more from the last reference — where
    // other fixtures may be than the first node saw (a part carried from its tray to a fixture
    // that moves on its own, paper Sec. VI-H's realignment to the fixture).
    let mut cell = cell;
    for i in 1..policy.nodes.len() {
        let node = &mut policy.nodes[i];
        let (traj, slot, free_space) = match &mut node.params {
            PrimitiveParams::FreeSpace {
                trajectory,
                visual_reference,
                ..
            } => (trajectory, visual_reference, true),
            PrimitiveParams::Plane {
                trajectory,
                visual_reference,
                ..
            } => (trajectory, visual_reference, false),
            _ => break,
        };
        if traj.is_empty() {
            continue;
        }
        let at = if free_space {
            let k = reference_waypoint(traj);
            let p = Vector3::from(traj[k].position_m);
            if (p - last_reference).norm() < ELSEWHERE_M {
                replay.extend_from_slice(traj);
                continue;
            }
            k
        } else {
            traj.len() - 1
        };
        replay.extend_from_slice(&traj[..=at]);
        let config = FreeSpaceConfig {
            align: false,
            replay_force: true,
            ..FreeSpaceConfig::default()
        };
        let prim = FreeSpacePrimitive::new(config, replay.clone(), Box::new(IdentityAligner));
        let secs = replay.last().map_or(0.0, |p| p.time_secs) - replay[0].time_secs + 10.0;
        let mut source = PrimitiveSource::new(prim, secs);
        let mut session = Session::headless(cell);
        session.run(Some(&mut source), (secs * 1000.0) as u64 + 1000)?;
        cell = session.into_cell();
        replay = traj[at..].to_vec();
        let which = if free_space { "highest" } else { "last" };
        if let Some(p) = &source.problem {
            said += &format!(
                "; {}: no visual reference (going to its {which} waypoint: {p})",
                node.id
            );
            break;
        }
        match reference_here(&mut cell, &cam) {
            Ok(mut r) => {
                last_reference = Vector3::from(traj[at].position_m);
                if free_space {
                    // Scored as the first node's is; a plane's is not (the sweep would drag
                    // the part across the board).
                    cell = score_reference(cell, &cam, &mut r, &SweepSettings::default())?;
                    said += &format!(
                        "; {}: {} reference features at its reference waypoint, {} seen again",
                        node.id,
                        r.len(),
                        pruned(&r, MIN_SCORE).len()
                    );
                } else {
                    said += &format!(
                        "; {}: {} reference features at its last waypoint",
                        node.id,
                        r.len()
                    );
                }
                *slot = Some(Box::new(r));
            }
            Err(e) => said += &format!("; {}: no visual reference ({e:#})", node.id),
        }
    }
    Ok(said)
}

/// A later free-space node whose reference waypoint is this far from the last reference's
/// aligns itself, m.
pub const ELSEWHERE_M: f64 = 0.10;

/// The reference features shared by the nodes of a policy, for a report: (node, features).
pub fn reference_sizes(policy: &PolicyGraph) -> Vec<(String, usize)> {
    policy
        .nodes
        .iter()
        .filter_map(|n| match &n.params {
            PrimitiveParams::FreeSpace {
                visual_reference: Some(r),
                ..
            }
            | PrimitiveParams::Plane {
                visual_reference: Some(r),
                ..
            } => Some((n.id.clone(), r.len())),
            _ => None,
        })
        .collect()
}
