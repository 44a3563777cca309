//! `studio snapshot`: a picture of a task variant's cell as its episode starts, from the scene
//! camera, the wrist RGB-D camera or another camera the model names; colour as PNG and, when
//! asked, depth as 16-bit PNG in millimetres.

use std::path::PathBuf;

use anyhow::Context;

use super::args::TasksDir;
use crate::snapshot::{color_png, depth_png, scene_camera};
use crate::tasks::{Sensor, task_cell_at};

/// Take a picture of a task variant's cell (the episode staged as a trial starts it).
#[derive(clap::Args, Debug)]
pub struct Args {
    /// The task (its folder under the tasks folder).
    #[arg(long)]
    task: String,
    /// Variant (default: the one the task's demo is written for).
    #[arg(long)]
    variant: Option<String>,
    /// `scene` (a free camera in front of the table), `wrist` (the wrist RGB-D camera), or a
    /// camera the model names.
    #[arg(long, default_value = "scene")]
    camera: String,
    /// `default`, or `extra` for the appendix's extra light from the side.
    #[arg(long, default_value = "default")]
    light: String,
    /// Image size, px (`640x480`).
    #[arg(long, default_value = "640x480")]
    size: String,
    /// Where the colour PNG goes.
    #[arg(long)]
    out: PathBuf,
    /// Where the depth PNG goes (16-bit, millimetres; 0 = no depth).
    #[arg(long)]
    depth: Option<PathBuf>,
    #[command(flatten)]
    tasks: TasksDir,
}

fn parse_size(text: &str) -> anyhow::Result<(u32, u32)> {
    let (w, h) = text
        .split_once('x')
        .with_context(|| format!("--size: '{text}' is not WIDTHxHEIGHT"))?;
    let w: u32 = w.parse().with_context(|| format!("--size: width '{w}'"))?;
    let h: u32 = h.parse().with_context(|| format!("--size: height '{h}'"))?;
    Ok((w, h))
}

/// Runs the subcommand.
pub fn run(args: Args) -> anyhow::Result<()> {
    let size = parse_size(&args.size)?;
    let extra_light = match args.light.as_str() {
        "default" => false,
        "extra" => true,
        other => anyhow::bail!("--light: '{other}' is not one of default, extra"),
    };
    let t = args.tasks.task(&args.task)?;
    let variant = args
        .variant
        .clone()
        .unwrap_or_else(|| t.file.demo.variant.clone());
    let v = t.variant(&variant)?.clone();
    let mut cell = task_cell_at(&t, &v, None, Sensor::Ideal.model(0))?;
    let mut view = match args.camera.as_str() {
        "scene" => scene_camera(size)?,
        "wrist" => cell.named_camera(robot_bridge::sim::WRIST_CAMERA, size)?,
        name => cell
            .named_camera(name, size)
            .map_err(|e| anyhow::anyhow!("--camera: {e} (or scene, wrist)"))?,
    };
    view.extra_light = extra_light;
    let frame = cell.render(&view)?;
    std::fs::write(&args.out, color_png(&frame)?)
        .with_context(|| format!("--out {}", args.out.display()))?;
    if let Some(d) = &args.depth {
        std::fs::write(d, depth_png(&frame)?)
            .with_context(|| format!("--depth {}", d.display()))?;
    }
    eprintln!(
        "{} {variant}, camera {} {}×{} px, drawn with {}: {}",
        t.file.name,
        args.camera,
        size.0,
        size.1,
        cell.render_adapter().unwrap_or("?"),
        args.out.display()
    );
    Ok(())
}
