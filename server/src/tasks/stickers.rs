//! The "stickers" the paper puts on objects to give SIFT features (paper Sec. VI, appendix):
//! square images of overlapping discs and bars in strong colours on a light ground, drawn
//! from a seed by this generator and committed under `assets/textures` (a test checks that the
//! committed files are its output). The scenes put them on the puzzle board and the cabinet
//! as textured, contact-free plates.
//!
//! Why discs and bars: SIFT finds blobs and corners at several scales; random sizes from 2 to
//! 12 % of the image give keypoints at every scale the wrist camera sees a sticker at (about
//! 60–250 px across from 15–40 cm), and distinct colours and layouts keep one sticker's
//! descriptors from matching another's.

use std::path::{Path, PathBuf};

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// How many stickers the generator makes (`sticker_0.png` …).
pub const STICKERS: usize = 6;
/// Their size, px (square).
pub const STICKER_PX: u32 = 256;

/// The file name of sticker `k`.
pub fn sticker_name(k: usize) -> String {
    format!("sticker_{k}.png")
}

/// Sticker `k`'s RGB pixels, row-major.
pub fn sticker_rgb(k: usize) -> Vec<u8> {
    let n = STICKER_PX as usize;
    let mut rng = ChaCha8Rng::seed_from_u64(0x5717_c3e5 + k as u64);
    let ground = [
        rng.random_range(200..=245) as f32,
        rng.random_range(200..=245) as f32,
        rng.random_range(200..=245) as f32,
    ];
    let mut img = vec![ground; n * n];
    for _ in 0..70 {
        let color = [
            rng.random_range(0..=255) as f32,
            rng.random_range(0..=255) as f32,
            rng.random_range(0..=255) as f32,
        ];
        let (cx, cy) = (
            rng.random_range(0.0..n as f64),
            rng.random_range(0.0..n as f64),
        );
        let size = rng.random_range(0.02..0.12) * n as f64;
        let bar = rng.random_bool(0.35);
        let (angle, aspect) = (
            rng.random_range(0.0..std::f64::consts::PI),
            rng.random_range(0.15..0.5),
        );
        let (c, s) = (angle.cos(), angle.sin());
        let reach = size + 2.0;
        let (x0, x1) = (
            (cx - reach).max(0.0) as usize,
            ((cx + reach) as usize).min(n - 1),
        );
        let (y0, y1) = (
            (cy - reach).max(0.0) as usize,
            ((cy + reach) as usize).min(n - 1),
        );
        for y in y0..=y1 {
            for x in x0..=x1 {
                let (dx, dy) = (x as f64 + 0.5 - cx, y as f64 + 0.5 - cy);
                // Signed distance to the shape's edge, px (negative inside).
                let d = if bar {
                    let (u, v) = (dx * c + dy * s, -dx * s + dy * c);
                    (u.abs() - size).max(v.abs() - size * aspect)
                } else {
                    (dx * dx + dy * dy).sqrt() - size
                };
                let w = (0.5 - d).clamp(0.0, 1.0) as f32;
                if w > 0.0 {
                    let p = &mut img[y * n + x];
                    for ch in 0..3 {
                        p[ch] = p[ch] * (1.0 - w) + color[ch] * w;
                    }
                }
            }
        }
    }
    img.iter()
        .flat_map(|p| p.map(|v| v.round().clamp(0.0, 255.0) as u8))
        .collect()
}

/// Sticker `k` as PNG bytes (8-bit RGB).
pub fn sticker_png(k: usize) -> anyhow::Result<Vec<u8>> {
    let mut out = Vec::new();
    {
        let mut enc = png::Encoder::new(&mut out, STICKER_PX, STICKER_PX);
        enc.set_color(png::ColorType::Rgb);
        enc.set_depth(png::BitDepth::Eight);
        let mut w = enc.write_header()?;
        w.write_image_data(&sticker_rgb(k))?;
    }
    Ok(out)
}

/// Writes every sticker into `dir` (created); returns the files.
pub fn write_stickers(dir: &Path) -> anyhow::Result<Vec<PathBuf>> {
    let pngs = (0..STICKERS)
        .map(sticker_png)
        .collect::<anyhow::Result<Vec<_>>>()?;
    std::fs::create_dir_all(dir)?;
    let mut out = Vec::new();
    for (k, bytes) in pngs.iter().enumerate() {
        let p = dir.join(sticker_name(k));
        std::fs::write(&p, bytes)?;
        out.push(p);
    }
    Ok(out)
}

/// The MJCF `<asset>` entries of the stickers: texture and material `sticker_k` for each,
/// the files under `dir` (as the scene refers to it).
pub fn sticker_assets(dir: &str) -> String {
    (0..STICKERS)
        .map(|k| {
            format!(
                "    <texture name=\"sticker_{k}\" type=\"2d\" file=\"{dir}/{}\"/>\n    \
                 <material name=\"sticker_{k}\" texture=\"sticker_{k}\"/>",
                sticker_name(k)
            )
        })
        .collect::<Vec<_>>()
        .join("\n")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_committed_stickers_are_the_generators_output() {
        let dir = crate::paths::assets_dir().join("textures");
        for k in 0..STICKERS {
            let path = dir.join(sticker_name(k));
            let committed = std::fs::read(&path).unwrap_or_else(|e| {
                panic!("{}: {e} (run `studio generate stickers`)", path.display())
            });
            assert!(
                committed == sticker_png(k).unwrap(),
                "{} differs: run `studio generate stickers`",
                path.display()
            );
        }
    }

    #[test]
    fn stickers_differ_and_have_contrast() {
        let a = sticker_rgb(0);
        let b = sticker_rgb(1);
        assert_eq!(a.len(), (STICKER_PX * STICKER_PX * 3) as usize);
        let differing = a.iter().zip(&b).filter(|(x, y)| x != y).count();
        assert!(
            differing > a.len() / 2,
            "{differing} of {} bytes differ",
            a.len()
        );
        let (lo, hi) = a
            .iter()
            .fold((255u8, 0u8), |(l, h), &v| (l.min(v), h.max(v)));
        assert!(hi - lo > 150, "contrast {lo}..{hi}");
    }
}
