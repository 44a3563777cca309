//! The cell's cameras: those its model names (the wrist RGB-D camera) and free ones, drawn by
//! the renderer between ticks; and, for checking the pictures, the true distance along a
//! pixel's ray from MuJoCo's own ray caster.

use mujoco_rs::mujoco_c::{mj_camlight, mj_kinematics, mj_ray};
use mujoco_rs::prelude::MjtObjBase;
use nalgebra::{Isometry3, Translation3};

use super::cell::SimCell;
use crate::math::quat_from_mj_mat;
use crate::render::{CameraView, RenderError, Renderer};

/// The wrist RGB-D camera's name in the robot model.
pub const WRIST_CAMERA: &str = "wrist_rgbd";

impl SimCell {
    /// The cameras the model names.
    pub fn camera_names(&self) -> Vec<String> {
        let m = self.data.model();
        (0..m.ffi().ncam as usize)
            .filter_map(|i| {
                m.id_to_name(MjtObjBase::mjOBJ_CAMERA, i)
                    .map(str::to_string)
            })
            .collect()
    }

    /// Brings the bodies', geoms' and cameras' poses up to the current joint positions (a tick
    /// integrates the positions after computing them, and staging moves bodies directly).
    fn update_poses(&mut self) {
        let (m, d) = self.raw();
        // SAFETY: `m` and `d` come from this cell's live MjData; both functions read the model
        // and the positions and write only the data's own pose buffers, which the next tick
        // recomputes anyway.
        unsafe {
            mj_kinematics(m, d);
            mj_camlight(m, d);
        }
    }

    /// The model's camera `name` as it is now, drawing `size_px` images.
    pub fn named_camera(
        &mut self,
        name: &str,
        size_px: (u32, u32),
    ) -> Result<CameraView, RenderError> {
        self.update_poses();
        let m = self.data.model();
        let id = m
            .name_to_id(MjtObjBase::mjOBJ_CAMERA, name)
            .ok_or_else(|| {
                let names = self.camera_names();
                RenderError::NoSuchCamera(
                    name.to_string(),
                    if names.is_empty() {
                        "none".into()
                    } else {
                        names.join(", ")
                    },
                )
            })?;
        let p = self.data.cam_xpos()[id];
        let r = quat_from_mj_mat(&self.data.cam_xmat()[id]);
        Ok(CameraView {
            base_from_camera: Isometry3::from_parts(Translation3::new(p[0], p[1], p[2]), r),
            fovy_deg: m.cam_fovy()[id],
            size_px,
            extra_light: false,
        })
    }

    /// Draws the cell as `view` sees it now (the renderer opens at the first call).
    pub fn render(&mut self, view: &CameraView) -> Result<crate::CameraFrame, RenderError> {
        self.update_poses();
        if self.renderer.is_none() {
            self.renderer = Some(Box::new(Renderer::new(self.data.model())?));
        }
        let renderer = self.renderer.as_mut().expect("opened above");
        renderer.render(&self.data, view)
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
