//! `studio bench render`: one 640×480 colour + depth frame of the wrist camera with read-back,
//! the puzzle's episode staged; the renderer's start-up apart.

use std::time::Instant;

use serde::Serialize;

use super::stats::median;
use crate::paths;
use crate::tasks::{Sensor, find_task, task_cell_at};

/// The benchmark's result.
#[derive(Debug, Clone, Serialize)]
pub struct RenderBench {
    /// What drew (`llvmpipe (Vulkan)` on Mesa's lavapipe).
    pub adapter: String,
    pub size_px: (u32, u32),
    pub frames: usize,
    /// The first frame, with the device and the meshes made, ms.
    pub first_frame_ms: f64,
    /// Each later frame (geoms posed, drawn, colour and depth read back), ms.
    pub median_ms: f64,
    pub min_ms: f64,
    pub max_ms: f64,
}

/// Draws `frames` wrist-camera frames of the staged puzzle.
pub fn render(frames: usize) -> anyhow::Result<RenderBench> {
    let task = find_task(&paths::tasks_dir(), "insertion_puzzle")?;
    let v = task.variant(&task.file.demo.variant)?.clone();
    let mut cell = task_cell_at(&task, &v, None, Sensor::Ideal.model(0))?;
    let size = robot_bridge::render::WRIST_SIZE_PX;
    let view = cell.named_camera(robot_bridge::sim::WRIST_CAMERA, size)?;
    let t0 = Instant::now();
    cell.render(&view)?;
    let first_frame_ms = t0.elapsed().as_secs_f64() * 1e3;
    anyhow::ensure!(frames > 0, "--frames: must be at least 1");
    let mut ms = Vec::with_capacity(frames);
    for _ in 0..frames {
        let t = Instant::now();
        std::hint::black_box(cell.render(&view)?);
        ms.push(t.elapsed().as_secs_f64() * 1e3);
    }
    Ok(RenderBench {
        adapter: cell.render_adapter().unwrap_or("?").to_string(),
        size_px: size,
        frames,
        first_frame_ms,
        min_ms: ms.iter().copied().fold(f64::INFINITY, f64::min),
        max_ms: ms.iter().copied().fold(0.0, f64::max),
        median_ms: median(ms),
    })
}
