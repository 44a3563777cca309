//! The cell's cameras: those its model names (the wrist RGB-D camera) and free ones, drawn by
//! the renderer between ticks; and, for checking the pictures, the true distance along a
//! pixel's ray from MuJoCo's own ray caster.

use mujoco_rs::mujoco_c::{mj_camlight, mj_kinematics, mj_ray};
use mujoco_rs::prelude::MjtObjBase;
use nalgebra::{Isometry3, Translation3};

use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering, fence};

use super::cell::SimCell;
use crate::math::quat_from_mj_mat;
use crate::render::{CameraView, RenderError, Renderer};

/// The wrist RGB-D camera's name in the robot model.
pub const WRIST_CAMERA: &str = "wrist_rgbd";

type Data = mujoco_rs::wrappers::MjData<Box<mujoco_rs::wrappers::MjModel>>;

/// The cameras `data`'s model names.
fn camera_names_of(data: &Data) -> Vec<String> {
    let m = data.model();
    (0..m.ffi().ncam as usize)
        .filter_map(|i| {
            m.id_to_name(MjtObjBase::mjOBJ_CAMERA, i)
                .map(str::to_string)
        })
        .collect()
}

/// Brings the bodies', geoms' and cameras' poses up to `data`'s joint positions (a tick
/// integrates the positions after computing them, and staging moves bodies directly).
fn update_poses_of(data: &mut Data) {
    let m: *const _ = data.model().ffi();
    // SAFETY: `m` and the data pointer come from the same live MjData; both functions read the
    // model and the positions and write only the data's own pose buffers (which the next tick
    // recomputes anyway).
    unsafe {
        let d = data.ffi_mut();
        mj_kinematics(m, d);
        mj_camlight(m, d);
    }
}

/// `data`'s camera `name` as it is now, drawing `size_px` images.
fn named_camera_of(
    data: &Data,
    name: &str,
    size_px: (u32, u32),
) -> Result<CameraView, RenderError> {
    let m = data.model();
    let id = m
        .name_to_id(MjtObjBase::mjOBJ_CAMERA, name)
        .ok_or_else(|| {
            let names = camera_names_of(data);
            RenderError::NoSuchCamera(
                name.to_string(),
                if names.is_empty() {
                    "none".into()
                } else {
                    names.join(", ")
                },
            )
        })?;
    let p = data.cam_xpos()[id];
    let r = quat_from_mj_mat(&data.cam_xmat()[id]);
    Ok(CameraView {
        base_from_camera: Isometry3::from_parts(Translation3::new(p[0], p[1], p[2]), r),
        fovy_deg: m.cam_fovy()[id],
        size_px,
        extra_light: false,
    })
}

impl SimCell {
    /// The cameras the model names.
    pub fn camera_names(&self) -> Vec<String> {
        camera_names_of(&self.data)
    }

    /// The model's camera `name` as it is now, drawing `size_px` images.
    pub fn named_camera(
        &mut self,
        name: &str,
        size_px: (u32, u32),
    ) -> Result<CameraView, RenderError> {
        update_poses_of(&mut self.data);
        named_camera_of(&self.data, name, size_px)
    }

    /// Turns the extra light (the appendix's changed lighting) on or off for the wrist
    /// camera's frames ([`crate::Robot::camera_frame`]).
    pub fn set_extra_light(&mut self, on: bool) {
        self.extra_light = on;
    }

    /// Draws the cell as `view` sees it now (the renderer opens at the first call).
    pub fn render(&mut self, view: &CameraView) -> Result<crate::CameraFrame, RenderError> {
        update_poses_of(&mut self.data);
        if self.renderer.is_none() {
            self.renderer = Some(Box::new(Renderer::new(self.data.model())?));
        }
        let renderer = self.renderer.as_mut().expect("opened above");
        renderer.render(&self.data, view)
    }

    /// A viewer of this cell for another thread: a copy of its model (fixtures where they are
    /// now) whose joint positions follow the cell's through a lock-free tap the tick writes.
    /// Take a new one after moving a fixture.
    pub fn viewer(&mut self) -> Viewer {
        let nq = self.data.qpos().len();
        let tap = Arc::clone(
            self.pose_tap
                .get_or_insert_with(|| Arc::new(PoseTap::new(nq))),
        );
        tap.publish(self.data.qpos(), self.data.time());
        let model = Box::new(self.data.model().clone());
        Viewer {
            data: mujoco_rs::wrappers::MjData::new(model),
            tap,
            qpos: vec![0.0; nq],
            renderer: None,
        }
    }

    /// The adapter the renderer draws with, once it has drawn.
    pub fn render_adapter(&self) -> Option<&str> {
        self.renderer.as_deref().map(Renderer::adapter)
    }

    /// The true z-depth at pixel `(u, v)` of `view`, from MuJoCo's ray caster over the geoms
    /// the renderer draws (groups 0–2): what the depth image should read there; `None` where
    /// the ray hits nothing; the geoms where the last frame (or tick) put them. Simulator ground
    /// truth — for tests of the pictures only.
    pub fn true_depth(&self, view: &CameraView, u: u32, v: u32) -> Option<f64> {
        let (origin, dir, along_axis) = view.pixel_ray(u, v);
        let pnt = [origin.x, origin.y, origin.z];
        let vec = [dir.x, dir.y, dir.z];
        let groups: [u8; 6] = [1, 1, 1, 0, 0, 0];
        let mut geom = -1;
        let mut normal = [0.0; 3];
        // SAFETY: the model and data are this cell's, valid and not being stepped (`&self`);
        // pnt/vec/normal are 3-arrays and groups has mjNGROUP (6) entries, as mj_ray reads.
        let d = unsafe {
            mj_ray(
                self.data.model().ffi(),
                self.data.ffi(),
                &pnt,
                &vec,
                groups.as_ptr(),
                true,
                -1,
                &mut geom,
                &mut normal,
            )
        };
        (d >= 0.0).then_some(d * along_axis)
    }
}

/// The joint positions of a running cell, for viewers on other threads: a sequence lock over
/// atomics, written by the tick (one writer, no allocation, no lock) and copied by readers that
/// retry when a write overlapped their copy.
#[derive(Debug)]
pub struct PoseTap {
    seq: AtomicU64,
    time_bits: AtomicU64,
    qpos: Box<[AtomicU64]>,
}

impl PoseTap {
    fn new(nq: usize) -> Self {
        PoseTap {
            seq: AtomicU64::new(0),
            time_bits: AtomicU64::new(0),
            qpos: (0..nq).map(|_| AtomicU64::new(0)).collect(),
        }
    }

    /// Publishes `qpos` at robot time `time` (the tick's side).
    pub fn publish(&self, qpos: &[f64], time: f64) {
        let s = self.seq.load(Ordering::Relaxed);
        self.seq.store(s.wrapping_add(1), Ordering::Relaxed);
        fence(Ordering::Release);
        for (a, v) in self.qpos.iter().zip(qpos) {
            a.store(v.to_bits(), Ordering::Relaxed);
        }
        self.time_bits.store(time.to_bits(), Ordering::Relaxed);
        self.seq.store(s.wrapping_add(2), Ordering::Release);
    }

    /// Copies the last published positions into `out`; their robot time. `None` when writes
    /// kept overlapping the copy (a thousand tries).
    pub fn read(&self, out: &mut [f64]) -> Option<f64> {
        for _ in 0..1000 {
            let s1 = self.seq.load(Ordering::Acquire);
            if s1 % 2 == 1 {
                std::hint::spin_loop();
                continue;
            }
            for (o, a) in out.iter_mut().zip(self.qpos.iter()) {
                *o = f64::from_bits(a.load(Ordering::Relaxed));
            }
            let t = f64::from_bits(self.time_bits.load(Ordering::Relaxed));
            fence(Ordering::Acquire);
            if self.seq.load(Ordering::Relaxed) == s1 {
                return Some(t);
            }
        }
        None
    }
}

/// Draws a running cell from another thread (see [`SimCell::viewer`]): the tick is never
/// paused for a picture.
pub struct Viewer {
    data: Data,
    tap: Arc<PoseTap>,
    qpos: Vec<f64>,
    renderer: Option<Renderer>,
}

impl std::fmt::Debug for Viewer {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Viewer").finish_non_exhaustive()
    }
}

impl Viewer {
    /// Takes the cell's latest joint positions; their robot time.
    fn sync(&mut self) -> Result<f64, RenderError> {
        let t = self
            .tap
            .read(&mut self.qpos)
            .ok_or_else(|| RenderError::ReadBack("the cell's poses kept changing".into()))?;
        self.data.qpos_mut().copy_from_slice(&self.qpos);
        update_poses_of(&mut self.data);
        Ok(t)
    }

    /// The cameras the model names.
    pub fn camera_names(&self) -> Vec<String> {
        camera_names_of(&self.data)
    }

    /// The model's camera `name` where the cell has it now.
    pub fn named_camera(
        &mut self,
        name: &str,
        size_px: (u32, u32),
    ) -> Result<CameraView, RenderError> {
        self.sync()?;
        named_camera_of(&self.data, name, size_px)
    }

    /// Draws the cell as it is now, as `view` sees it; the frame and its robot time.
    pub fn render(&mut self, view: &CameraView) -> Result<(crate::CameraFrame, f64), RenderError> {
        let t = self.sync()?;
        if self.renderer.is_none() {
            self.renderer = Some(Renderer::new(self.data.model())?);
        }
        let r = self.renderer.as_mut().expect("opened above");
        Ok((r.render(&self.data, view)?, t))
    }
}
