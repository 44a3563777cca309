//! Headless rendering of the simulated cell: the scene drawn from the MuJoCo model and its
//! current state with wgpu — colour and metric depth, as an RGB-D camera gives them.
//!
//! Every frame, each visible geom (groups 0–2, the ones MuJoCo's viewer shows; alpha > 0) is
//! put in the world by its current pose and drawn as a triangle mesh of its type and size
//! (`shapes`), lit by a headlight, a key light and, when asked, an extra light from the side
//! (the appendix's changed lighting). Depth is the distance along the optical axis (z-depth,
//! as a RealSense reports it), 0 where nothing was hit. Rendering never runs in the 1 kHz
//! tick: a frame is asked for between ticks (`Robot::camera_frame`, snapshots).
//!
//! Cameras follow MuJoCo's convention: a camera looks along its −z axis with +y up. Pinhole
//! intrinsics come from the vertical field of view: `f = (h / 2) / tan(fovy / 2)` for both axes,
//! the principal point at the image centre.

mod gpu;
mod shapes;

pub use gpu::RenderError;

use nalgebra::{Isometry3, Matrix4, Point3, Translation3, UnitQuaternion, Vector3};

use self::gpu::{Gpu, Uniforms, Vertex};
use self::shapes::Mesh;

/// The nearest and farthest distance drawn, m.
pub const NEAR_M: f64 = 0.01;
pub const FAR_M: f64 = 10.0;
/// The wrist camera's image, px (a RealSense D435's 640×480 stream).
pub const WRIST_SIZE_PX: (u32, u32) = (640, 480);

/// Where a camera is and what it sees.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CameraView {
    /// The camera's pose in the base frame (looking along its −z, +y up).
    pub base_from_camera: Isometry3<f64>,
    /// Vertical field of view, °.
    pub fovy_deg: f64,
    /// Image width and height, px.
    pub size_px: (u32, u32),
    /// Turn on the extra light (from the side, strong).
    pub extra_light: bool,
}

/// Pinhole intrinsics, px.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Intrinsics {
    pub fx: f64,
    pub fy: f64,
    pub cx: f64,
    pub cy: f64,
}

impl CameraView {
    /// A free camera at `eye` looking at `target`, the image's up towards +z.
    pub fn looking_at(
        eye: Point3<f64>,
        target: Point3<f64>,
        fovy_deg: f64,
        size_px: (u32, u32),
    ) -> Result<Self, RenderError> {
        let back = eye - target;
        if !(back.norm() > 1e-6
            && eye
                .coords
                .iter()
                .chain(target.coords.iter())
                .all(|v| v.is_finite()))
        {
            return Err(RenderError::BadCamera(
                "eye and target must be finite and apart".into(),
            ));
        }
        let z = back.normalize();
        let up = if z.cross(&Vector3::z()).norm() < 1e-6 {
            Vector3::y()
        } else {
            Vector3::z()
        };
        let x = up.cross(&z).normalize();
        let y = z.cross(&x);
        let r =
            nalgebra::Rotation3::from_matrix_unchecked(nalgebra::Matrix3::from_columns(&[x, y, z]));
        let view = CameraView {
            base_from_camera: Isometry3::from_parts(
                Translation3::from(eye.coords),
                UnitQuaternion::from_rotation_matrix(&r),
            ),
            fovy_deg,
            size_px,
            extra_light: false,
        };
        view.check()?;
        Ok(view)
    }

    fn check(&self) -> Result<(), RenderError> {
        let (w, h) = self.size_px;
        if !(1..=4096).contains(&w) || !(1..=4096).contains(&h) {
            return Err(RenderError::BadCamera(format!(
                "size {w}×{h} px is outside 1–4096 px"
            )));
        }
        if !(self.fovy_deg > 1.0 && self.fovy_deg < 170.0) {
            return Err(RenderError::BadCamera(format!(
                "fovy {}° is outside (1°, 170°)",
                self.fovy_deg
            )));
        }
        Ok(())
    }

    /// The pinhole intrinsics of this view.
    pub fn intrinsics(&self) -> Intrinsics {
        let (w, h) = (f64::from(self.size_px.0), f64::from(self.size_px.1));
        let f = (h / 2.0) / (self.fovy_deg.to_radians() / 2.0).tan();
        Intrinsics {
            fx: f,
            fy: f,
            cx: w / 2.0,
            cy: h / 2.0,
        }
    }

    /// The ray through pixel `(u, v)` (its centre; u right, v down), base frame: origin and
    /// unit direction, and the direction's component along the optical axis (to turn a
    /// distance along the ray into z-depth).
    pub fn pixel_ray(&self, u: u32, v: u32) -> (Point3<f64>, Vector3<f64>, f64) {
        let k = self.intrinsics();
        let x = (f64::from(u) + 0.5 - k.cx) / k.fx;
        let y = -(f64::from(v) + 0.5 - k.cy) / k.fy;
        let d_cam = Vector3::new(x, y, -1.0).normalize();
        let d = self.base_from_camera.rotation * d_cam;
        (
            Point3::from(self.base_from_camera.translation.vector),
            d,
            -d_cam.z,
        )
    }

    fn frustum(&self) -> Frustum {
        let tan_y = (self.fovy_deg.to_radians() / 2.0).tan();
        let tan_x = tan_y * f64::from(self.size_px.0) / f64::from(self.size_px.1);
        Frustum { tan_x, tan_y }
    }

    fn uniforms(&self) -> Uniforms {
        let (w, h) = (f64::from(self.size_px.0), f64::from(self.size_px.1));
        let f = 1.0 / (self.fovy_deg.to_radians() / 2.0).tan();
        let (n, fa) = (NEAR_M, FAR_M);
        #[rustfmt::skip]
        let proj = Matrix4::new(
            f * h / w, 0.0, 0.0, 0.0,
            0.0, f, 0.0, 0.0,
            0.0, 0.0, fa / (n - fa), n * fa / (n - fa),
            0.0, 0.0, -1.0, 0.0,
        );
        let view = self.base_from_camera.inverse().to_homogeneous();
        let m = |m: Matrix4<f64>| -> [[f32; 4]; 4] { m.cast::<f32>().into() };
        let eye = self.base_from_camera.translation.vector.cast::<f32>();
        let key = Vector3::new(0.3f32, -0.4, 1.0).normalize();
        let extra = Vector3::new(-1.0f32, 0.6, 0.35).normalize();
        Uniforms {
            clip_from_world: m(proj * view),
            view_from_world: m(view),
            eye: [eye.x, eye.y, eye.z, 1.0],
            key_light: [key.x, key.y, key.z, 0.5],
            extra_light: [
                extra.x,
                extra.y,
                extra.z,
                if self.extra_light { 1.2 } else { 0.0 },
            ],
        }
    }
}

/// The volume a camera sees, in its own frame (looking along −z).
#[derive(Debug, Clone, Copy)]
struct Frustum {
    tan_x: f64,
    tan_y: f64,
}

impl Frustum {
    /// Whether a sphere (centre in the camera's frame, radius) may be in view: false only
    /// when it lies wholly beyond one of the six planes.
    fn may_see(&self, c: &Point3<f64>, r: f64) -> bool {
        let depth = -c.z;
        let beyond_side =
            |lateral: f64, tan: f64| (lateral.abs() - tan * depth) / tan.hypot(1.0) > r;
        depth + r >= NEAR_M
            && depth - r <= FAR_M
            && !beyond_side(c.x, self.tan_x)
            && !beyond_side(c.y, self.tan_y)
    }
}

/// One geom to draw: its mesh in its own frame, its colour (linear RGB).
#[derive(Debug, Clone)]
struct Shape {
    geom: usize,
    mesh: Mesh,
    color: [f32; 4],
    /// Its layer of the texture array (−1: untextured) and the material's repeat (u, v).
    layer: f32,
    repeat: [f32; 2],
    /// The radius of its bounding sphere about the geom's origin, m.
    radius: f32,
}

/// A renderer for one model: its geoms' meshes, made once, and the GPU.
#[derive(Debug)]
pub struct Renderer {
    gpu: Gpu,
    shapes: Vec<Shape>,
    vertices: Vec<Vertex>,
    /// The draw order of the last frame: (distance, shape).
    order: Vec<(f64, usize)>,
}

/// The 2D textures the model's materials use as their colour, each resampled to
/// `TEXTURE_PX`² RGBA: per material, its layer (or none), and the layers.
type Layers = (Vec<Option<usize>>, Vec<Vec<u8>>);

fn textures(model: &mujoco_rs::wrappers::MjModel) -> Result<Layers, RenderError> {
    use mujoco_rs::prelude::MjtObjBase;
    use mujoco_rs::wrappers::mj_model::{MjtTexture, MjtTextureRole};
    let texids = model.mat_texid();
    let (types, widths, heights, channels) = (
        model.tex_type(),
        model.tex_width(),
        model.tex_height(),
        model.tex_nchannel(),
    );
    let mut layer_of_tex: Vec<Option<usize>> = vec![None; types.len()];
    let mut layers = Vec::new();
    let mut of_material = Vec::with_capacity(texids.len());
    for ids in texids {
        let t = ids[MjtTextureRole::mjTEXROLE_RGB as usize];
        let Ok(t) = usize::try_from(t) else {
            of_material.push(None);
            continue;
        };
        if t >= types.len() || types[t] != MjtTexture::mjTEXTURE_2D {
            // Cube maps and skyboxes are not drawn; the material's colour stands.
            of_material.push(None);
            continue;
        }
        if layer_of_tex[t].is_none() {
            let name = model
                .id_to_name(MjtObjBase::mjOBJ_TEXTURE, t)
                .unwrap_or("(unnamed)")
                .to_string();
            let bytes = model
                .load_texture(t)
                .map_err(|e| RenderError::Texture(name.clone(), e.to_string()))?;
            let (w, h, c) = (
                widths[t] as usize,
                heights[t] as usize,
                channels[t] as usize,
            );
            if w == 0 || h == 0 || !(1..=4).contains(&c) || bytes.len() < w * h * c {
                return Err(RenderError::Texture(
                    name,
                    format!("{w}×{h} px with {c} channels, {} bytes", bytes.len()),
                ));
            }
            layer_of_tex[t] = Some(layers.len());
            layers.push(resampled(&bytes, w, h, c));
        }
        of_material.push(layer_of_tex[t]);
    }
    Ok((of_material, layers))
}

/// An image of `w`×`h` px with `c` channels resampled (bilinearly) to `TEXTURE_PX`² RGBA.
fn resampled(bytes: &[u8], w: usize, h: usize, c: usize) -> Vec<u8> {
    let n = gpu::TEXTURE_PX as usize;
    let mut out = Vec::with_capacity(n * n * 4);
    let at = |x: usize, y: usize, ch: usize| -> f32 {
        let p = (y * w + x) * c;
        f32::from(match (c, ch) {
            (1 | 2, 0..=2) => bytes[p],
            (2, 3) | (4, 3) => bytes[p + c - 1],
            (_, 3) => 255,
            _ => bytes[p + ch],
        })
    };
    for y in 0..n {
        let fy = ((y as f32 + 0.5) * h as f32 / n as f32 - 0.5).clamp(0.0, (h - 1) as f32);
        let (y0, ty) = (fy.floor() as usize, fy.fract());
        let y1 = (y0 + 1).min(h - 1);
        for x in 0..n {
            let fx = ((x as f32 + 0.5) * w as f32 / n as f32 - 0.5).clamp(0.0, (w - 1) as f32);
            let (x0, tx) = (fx.floor() as usize, fx.fract());
            let x1 = (x0 + 1).min(w - 1);
            for ch in 0..4 {
                let top = at(x0, y0, ch) * (1.0 - tx) + at(x1, y0, ch) * tx;
                let bottom = at(x0, y1, ch) * (1.0 - tx) + at(x1, y1, ch) * tx;
                out.push((top * (1.0 - ty) + bottom * ty).round() as u8);
            }
        }
    }
    out
}

/// sRGB → linear, per channel.
fn linear(c: f32) -> f32 {
    if c <= 0.04045 {
        c / 12.92
    } else {
        ((c + 0.055) / 1.055).powf(2.4)
    }
}

impl Renderer {
    /// A renderer of `model`'s visible geoms (the GPU opened now: ~0.1–0.5 s on lavapipe).
    pub fn new(model: &mujoco_rs::wrappers::MjModel) -> Result<Self, RenderError> {
        let (layer_of, layers) = textures(model)?;
        let gpu = Gpu::new(&layers)?;
        let mat_repeat = model.mat_texrepeat();
        let types = model.geom_type();
        let sizes = model.geom_size();
        let rgba = model.geom_rgba();
        let groups = model.geom_group();
        let matids = model.geom_matid();
        let dataids = model.geom_dataid();
        let mat_rgba = model.mat_rgba();
        let verts = model.mesh_vert();
        let faces = model.mesh_face();
        let vertadr = model.mesh_vertadr();
        let vertnum = model.mesh_vertnum();
        let faceadr = model.mesh_faceadr();
        let facenum = model.mesh_facenum();
        let mut shapes = Vec::new();
        for g in 0..types.len() {
            let c = match usize::try_from(matids[g]) {
                Ok(m) if m < mat_rgba.len() => mat_rgba[m],
                _ => rgba[g],
            };
            if c[3] <= 0.0 || groups[g] > 2 {
                continue;
            }
            let s = sizes[g];
            use mujoco_rs::wrappers::mj_model::MjtGeomBase as G;
            let mesh = match types[g] {
                G::mjGEOM_PLANE => shapes::plane(s[0], s[1]),
                G::mjGEOM_SPHERE => shapes::ellipsoid([s[0]; 3]),
                G::mjGEOM_ELLIPSOID => shapes::ellipsoid(s),
                G::mjGEOM_CAPSULE => shapes::capsule(s[0], s[1]),
                G::mjGEOM_CYLINDER => shapes::cylinder(s[0], s[1]),
                G::mjGEOM_BOX => shapes::cuboid(s),
                G::mjGEOM_MESH => match usize::try_from(dataids[g]) {
                    Ok(id) if id < vertadr.len() => {
                        let v0 = vertadr[id] as usize;
                        let f0 = faceadr[id] as usize;
                        shapes::triangles(
                            &verts[v0..v0 + vertnum[id] as usize],
                            &faces[f0..f0 + facenum[id] as usize],
                        )
                    }
                    _ => continue,
                },
                // Height fields and SDFs are not in the cell's assets.
                _ => continue,
            };
            let radius = mesh
                .positions
                .iter()
                .map(|p| p.coords.norm())
                .fold(0.0f32, f32::max);
            let m = usize::try_from(matids[g])
                .ok()
                .filter(|&m| m < mat_rgba.len());
            let layer = m.and_then(|m| layer_of[m]).map_or(-1.0, |l| l as f32);
            let repeat = m.map_or([1.0, 1.0], |m| mat_repeat[m]);
            shapes.push(Shape {
                geom: g,
                radius,
                mesh,
                color: [linear(c[0]), linear(c[1]), linear(c[2]), c[3]],
                layer,
                repeat,
            });
        }
        Ok(Renderer {
            gpu,
            shapes,
            vertices: Vec::new(),
            order: Vec::new(),
        })
    }

    /// The adapter it draws with, in words (`llvmpipe (Vulkan)` on lavapipe).
    pub fn adapter(&self) -> &str {
        &self.gpu.adapter
    }

    /// Draws `data`'s current state as `view` sees it: RGB bytes and metric z-depth.
    pub fn render(
        &mut self,
        data: &mujoco_rs::wrappers::MjData<Box<mujoco_rs::wrappers::MjModel>>,
        view: &CameraView,
    ) -> Result<crate::CameraFrame, RenderError> {
        view.check()?;
        let xpos = data.geom_xpos();
        let xmat = data.geom_xmat();
        self.vertices.clear();
        // Front to back (by the nearest point of each geom's bounding sphere), so that the
        // depth test rejects hidden fragments before they are shaded.
        // Geoms wholly outside the view are not sent at all: from the wrist most of the arm
        // is behind the camera, and on a CPU rasteriser every vertex costs.
        let eye = view.base_from_camera.translation.vector;
        let camera_from_base = view.base_from_camera.inverse();
        let frustum = view.frustum();
        self.order.clear();
        self.order.extend((0..self.shapes.len()).filter_map(|i| {
            let s = &self.shapes[i];
            let p = Point3::new(xpos[s.geom][0], xpos[s.geom][1], xpos[s.geom][2]);
            let r = f64::from(s.radius);
            frustum
                .may_see(&(camera_from_base * p), r)
                .then(|| ((p.coords - eye).norm() - r, i))
        }));
        self.order.sort_by(|a, b| a.0.total_cmp(&b.0));
        for &(_, i) in &self.order {
            let s = &self.shapes[i];
            let p = xpos[s.geom];
            let m = xmat[s.geom];
            let r = nalgebra::Matrix3::new(
                m[0] as f32,
                m[1] as f32,
                m[2] as f32,
                m[3] as f32,
                m[4] as f32,
                m[5] as f32,
                m[6] as f32,
                m[7] as f32,
                m[8] as f32,
            );
            let t = Vector3::new(p[0] as f32, p[1] as f32, p[2] as f32);
            for ((q, n), uv) in s
                .mesh
                .positions
                .iter()
                .zip(&s.mesh.normals)
                .zip(&s.mesh.uvs)
            {
                let w = r * q.coords + t;
                let wn = r * n;
                self.vertices.push(Vertex {
                    position: [w.x, w.y, w.z],
                    normal: [wn.x, wn.y, wn.z],
                    color: s.color,
                    uv_layer: [uv[0] * s.repeat[0], uv[1] * s.repeat[1], s.layer],
                });
            }
        }
        let (rgba, depth) = self.gpu.draw(
            &self.vertices,
            &view.uniforms(),
            view.size_px,
            [0.62, 0.7, 0.78],
        )?;
        let mut rgb = Vec::with_capacity(rgba.len() / 4 * 3);
        for p in rgba.chunks_exact(4) {
            rgb.extend_from_slice(&p[..3]);
        }
        Ok(crate::CameraFrame {
            size_px: view.size_px,
            rgb,
            depth_m: depth,
        })
    }
}
