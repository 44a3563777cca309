//! `studio bench align`: one visual-alignment iteration — SIFT on a 640×480 frame, FLANN
//! matching with the ratio test against a lifted reference, PnP with RANSAC — from camera poses
//! around the reference, with the error against the known motion. The frames are
//! `ec_vision::synthetic`'s textured scene seen through the wrist camera's intrinsics (drawn
//! outside the timing).

use std::time::Instant;

use ec_vision::synthetic::Scene;
use ec_vision::{AlignConfig, Depth, Image, Intrinsics, align, extract, lift};
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use serde::Serialize;

use super::stats::median;
use crate::paths;
use crate::tasks::{Sensor, find_task, task_cell_at};

/// The benchmark's result.
#[derive(Debug, Clone, Serialize)]
pub struct AlignBench {
    pub size_px: (u32, u32),
    pub iterations: usize,
    /// SIFT and lifting of the reference frame, ms.
    pub reference_ms: f64,
    pub reference_features: usize,
    /// One alignment iteration (SIFT + match + pose), ms.
    pub median_ms: f64,
    pub min_ms: f64,
    pub max_ms: f64,
    pub median_inliers: f64,
    /// Pose error against the known camera motion: mean and largest, mm and °.
    pub mean_error_mm: f64,
    pub max_error_mm: f64,
    pub mean_error_deg: f64,
    pub max_error_deg: f64,
}

/// Aligns `iterations` frames from poses on a circle around the reference.
pub fn align_bench(iterations: usize) -> anyhow::Result<AlignBench> {
    anyhow::ensure!(iterations > 0, "--iterations: must be at least 1");
    let task = find_task(&paths::tasks_dir(), "insertion_puzzle")?;
    let v = task.variant(&task.file.demo.variant)?.clone();
    let mut cell = task_cell_at(&task, &v, None, Sensor::Ideal.model(0))?;
    let size = robot_bridge::render::WRIST_SIZE_PX;
    let view = cell.named_camera(robot_bridge::sim::WRIST_CAMERA, size)?;
    let i = view.intrinsics();
    let k = Intrinsics {
        width: size.0,
        height: size.1,
        fx: i.fx,
        fy: i.fy,
        cx: i.cx,
        cy: i.cy,
    };
    let scene = Scene::new(7);
    let config = AlignConfig::default();
    let f = scene.draw(&Isometry3::identity(), &k);
    let t = Instant::now();
    let feats = extract(
        &Image {
            width: k.width,
            height: k.height,
            rgb: &f.rgb,
        },
        &config,
    )?;
    let depth = Depth {
        width: k.width,
        height: k.height,
        metres: &f.depth_m,
    };
    let reference = lift(feats, &depth, &k, &config)?;
    let reference_ms = t.elapsed().as_secs_f64() * 1e3;
    let (mut ms, mut inliers, mut mm, mut deg) = (vec![], vec![], vec![], vec![]);
    for n in 0..iterations {
        let a = n as f64 / iterations as f64 * std::f64::consts::TAU;
        let world_from_cur = Isometry3::from_parts(
            Translation3::new(0.015 * a.cos(), 0.015 * a.sin(), -0.01),
            UnitQuaternion::from_scaled_axis(
                Vector3::new(a.cos(), a.sin(), 0.3).normalize() * 5f64.to_radians(),
            ),
        );
        let frame = scene.draw(&world_from_cur, &k);
        let t = Instant::now();
        let al = align(
            &reference,
            &Image {
                width: k.width,
                height: k.height,
                rgb: &frame.rgb,
            },
            &k,
            &config,
        )?;
        ms.push(t.elapsed().as_secs_f64() * 1e3);
        let err = world_from_cur * al.cam_from_ref;
        inliers.push(al.inliers as f64);
        mm.push(err.translation.vector.norm() * 1e3);
        deg.push(err.rotation.angle().to_degrees());
    }
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
    let max = |v: &[f64]| v.iter().copied().fold(0.0, f64::max);
    Ok(AlignBench {
        size_px: size,
        iterations,
        reference_ms,
        reference_features: reference.points.len(),
        min_ms: ms.iter().copied().fold(f64::INFINITY, f64::min),
        max_ms: max(&ms),
        median_ms: median(ms),
        median_inliers: median(inliers),
        mean_error_mm: mean(&mm),
        max_error_mm: max(&mm),
        mean_error_deg: mean(&deg),
        max_error_deg: max(&deg),
    })
}

#[cfg(test)]
mod tests {
    #[test]
    fn the_bench_aligns_through_the_wrist_cameras_intrinsics_to_a_fraction_of_a_millimetre() {
        let b = super::align_bench(3).expect("the bench runs");
        assert_eq!((b.iterations, b.size_px), (3, (640, 480)));
        assert!(b.reference_features >= 300, "{b:?}");
        assert!(b.max_error_mm < 1.0 && b.max_error_deg < 0.1, "{b:?}");
        assert!(b.median_inliers >= 100.0, "{b:?}");
    }
}
