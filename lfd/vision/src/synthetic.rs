//! Textured scenes drawn from known camera poses, ray by ray: the ground truth for the
//! alignment's tests and `studio bench align`. The scene (world frame, m): a plane at z = 0.32
//! with a square plate raised to z = 0.28 over |x|, |y| < 4 cm, each covered by its own
//! "sticker" of random soft discs (the features SIFT finds); a camera at the origin looking
//! along +z sees both.

use nalgebra::{Isometry3, Vector3};

use crate::Intrinsics;

const TEXELS: usize = 2048;
/// The textures span ±0.3 m (0.3 mm a texel), wider than the camera sees at the plane.
const HALF_M: f64 = 0.3;
const PLANE_Z: f64 = 0.32;
const PLATE_Z: f64 = 0.28;
const PLATE_HALF_M: f64 = 0.04;

/// A scene with its two textures.
#[derive(Debug, Clone)]
pub struct Scene {
    plane: Vec<f32>,
    plate: Vec<f32>,
}

/// A frame drawn from a camera pose: RGB bytes and metric depth along the optical axis.
#[derive(Debug, Clone)]
pub struct Frame {
    pub rgb: Vec<u8>,
    pub depth_m: Vec<f32>,
}

/// A small deterministic generator (SplitMix64), so the scene is the same everywhere.
struct Mix(u64);

impl Mix {
    fn next(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    }
}

fn texture(seed: u64) -> Vec<f32> {
    let mut rng = Mix(seed);
    let mut t = vec![0.5f32; TEXELS * TEXELS];
    for _ in 0..3600 {
        let (cx, cy) = (rng.next() * TEXELS as f64, rng.next() * TEXELS as f64);
        let r = 3.0 + rng.next() * 22.0;
        let a = (rng.next() - 0.5) * 0.8;
        let (x0, x1) = (
            (cx - r - 2.0).max(0.0) as usize,
            ((cx + r + 2.0) as usize).min(TEXELS - 1),
        );
        let (y0, y1) = (
            (cy - r - 2.0).max(0.0) as usize,
            ((cy + r + 2.0) as usize).min(TEXELS - 1),
        );
        for y in y0..=y1 {
            for x in x0..=x1 {
                let d = ((x as f64 - cx).powi(2) + (y as f64 - cy).powi(2)).sqrt();
                let w = (r + 1.0 - d).clamp(0.0, 1.0);
                t[y * TEXELS + x] += (a * w) as f32;
            }
        }
    }
    for v in &mut t {
        *v = v.clamp(0.0, 1.0);
    }
    t
}

fn sample(t: &[f32], x: f64, y: f64) -> f32 {
    // Tiled beyond its ±0.3 m, so a camera turned far sees texture, not smeared edges.
    let n = TEXELS as f64;
    let (u, v) = (
        ((x + HALF_M) / (2.0 * HALF_M) * n).rem_euclid(n),
        ((y + HALF_M) / (2.0 * HALF_M) * n).rem_euclid(n),
    );
    let (i, j) = (
        (u.floor() as usize).min(TEXELS - 1),
        (v.floor() as usize).min(TEXELS - 1),
    );
    let (i1, j1) = ((i + 1) % TEXELS, (j + 1) % TEXELS);
    let (fu, fv) = ((u - i as f64) as f32, (v - j as f64) as f32);
    let a = t[j * TEXELS + i] * (1.0 - fu) + t[j * TEXELS + i1] * fu;
    let b = t[j1 * TEXELS + i] * (1.0 - fu) + t[j1 * TEXELS + i1] * fu;
    a * (1.0 - fv) + b * fv
}

impl Scene {
    /// The scene with textures drawn from `seed`.
    pub fn new(seed: u64) -> Self {
        Scene::of(seed, seed ^ 0x5eed)
    }

    /// The scene with the plane's texture drawn from `plane_seed` and the plate's from
    /// `plate_seed`: two scenes that share one look alike only on that one.
    pub fn of(plane_seed: u64, plate_seed: u64) -> Self {
        Scene {
            plane: texture(plane_seed),
            plate: texture(plate_seed),
        }
    }

    /// The frame a camera at `world_from_cam` (z forward, x right, y down) sees.
    pub fn draw(&self, world_from_cam: &Isometry3<f64>, k: &Intrinsics) -> Frame {
        let (w, h) = (k.width as usize, k.height as usize);
        let mut rgb = vec![0u8; w * h * 3];
        let mut depth_m = vec![0f32; w * h];
        let o = world_from_cam.translation.vector;
        for v in 0..h {
            for u in 0..w {
                let ray = Vector3::new(
                    (u as f64 + 0.5 - k.cx) / k.fx,
                    (v as f64 + 0.5 - k.cy) / k.fy,
                    1.0,
                );
                let d = world_from_cam.rotation * ray;
                if d.z <= 1e-9 {
                    continue;
                }
                let hit = |z: f64| {
                    let s = (z - o.z) / d.z;
                    (s, o + d * s)
                };
                let (s, p, tex) = match hit(PLATE_Z) {
                    (s, p) if s > 0.0 && p.x.abs() < PLATE_HALF_M && p.y.abs() < PLATE_HALF_M => {
                        (s, p, &self.plate)
                    }
                    _ => {
                        let (s, p) = hit(PLANE_Z);
                        (s, p, &self.plane)
                    }
                };
                if s <= 0.0 {
                    continue;
                }
                let g = sample(tex, p.x, p.y);
                let i = v * w + u;
                // Colour for the eye (the plate bluish, the plane warm); the luma carries the
                // texture SIFT sees.
                let tint: [f32; 3] = if std::ptr::eq(tex, &self.plate) {
                    [0.75, 0.9, 1.1]
                } else {
                    [1.1, 0.95, 0.75]
                };
                for c in 0..3 {
                    rgb[3 * i + c] = (g * 220.0 * tint[c] + 15.0).clamp(0.0, 255.0) as u8;
                }
                // The ray's parameter is the depth along the optical axis (its z is 1).
                depth_m[i] = s as f32;
            }
        }
        Frame { rgb, depth_m }
    }
}
