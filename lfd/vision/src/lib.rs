//! Visual alignment for the EC primitives (paper Sec. V-B, V-C-2 and its appendix), pure
//! computation on images: no camera, no robot, no clock.
//!
//! At a reference pose the wrist camera's colour image gives SIFT features ([`extract`]); the
//! reference depth lifts each to a 3D point in the reference camera's frame ([`lift`]; a
//! feature over a depth hole is dropped and counted). Later, from wherever the camera is, the
//! current image's features are matched to the reference's with FLANN and Lowe's ratio test,
//! and the camera's pose relative to the reference follows from the 3D–2D matches by PnP with
//! RANSAC ([`align`]): `cam_from_ref`, the reference camera's frame seen from the current one.
//! A servo loop moves the end-effector by it until the estimate converges; that loop, and the
//! [`Aligner`](../lfd/primitives/trait.Aligner.html) it implements, live with the robot.
//!
//! Every way an alignment can fail is an [`AlignError`] that names what was missing (too few
//! features, depth holes under them, too few matches, no consistent pose): the primitive
//! reports "no alignment" and the robot holds; it never moves on a guess.
//!
//! [`synthetic`] draws textured scenes from known camera poses, for the tests and
//! `studio bench align`.

use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
use opencv::core::{self, DMatch, KeyPoint, Mat, Point2f, Point3f, Vector};
use opencv::features2d::{FlannBasedMatcher, SIFT};
use opencv::prelude::*;

pub mod servo;
pub mod synthetic;

/// A pinhole camera's intrinsics (no distortion: the simulated RealSense's colour stream is
/// rectified), pixels.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Intrinsics {
    pub width: u32,
    pub height: u32,
    pub fx: f64,
    pub fy: f64,
    pub cx: f64,
    pub cy: f64,
}

impl Intrinsics {
    /// The pixel a point in the camera frame (z forward, x right, y down) projects to.
    pub fn project(&self, p: &Vector3<f64>) -> Option<[f64; 2]> {
        (p.z > 1e-9).then(|| [self.fx * p.x / p.z + self.cx, self.fy * p.y / p.z + self.cy])
    }

    /// The point at metric depth `z` (along the optical axis) under pixel `(u, v)`.
    pub fn unproject(&self, u: f64, v: f64, z: f64) -> Vector3<f64> {
        Vector3::new((u - self.cx) / self.fx * z, (v - self.cy) / self.fy * z, z)
    }
}

/// An 8-bit RGB image, rows top to bottom.
#[derive(Debug, Clone, Copy)]
pub struct Image<'a> {
    pub width: u32,
    pub height: u32,
    pub rgb: &'a [u8],
}

/// Metric depth along the optical axis, m, one per pixel; 0, negative or non-finite is a hole.
#[derive(Debug, Clone, Copy)]
pub struct Depth<'a> {
    pub width: u32,
    pub height: u32,
    pub metres: &'a [f32],
}

/// Why an alignment gave no pose. Each names what was short and by how much.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum AlignError {
    #[error("the image is {got} bytes: {width}×{height} RGB needs {need}")]
    BadImage {
        width: u32,
        height: u32,
        got: usize,
        need: usize,
    },
    #[error("the depth image is {got} values: {width}×{height} needs {need}")]
    BadDepth {
        width: u32,
        height: u32,
        got: usize,
        need: usize,
    },
    #[error(
        "the frame has {found} SIFT features, fewer than the {need} an alignment needs (no texture in view?)"
    )]
    TooFewFeatures { found: usize, need: usize },
    #[error(
        "only {lifted} of {features} reference features have depth under them ({holes} over depth holes); {need} are needed"
    )]
    TooFewLifted {
        features: usize,
        lifted: usize,
        holes: usize,
        need: usize,
    },
    #[error(
        "{matches} of the frame's {features} features match the reference (ratio test), fewer than {need}"
    )]
    TooFewMatches {
        features: usize,
        matches: usize,
        need: usize,
    },
    #[error(
        "no camera pose agrees with enough matches: {inliers} of {matches} inliers, {need} needed"
    )]
    NoPose {
        matches: usize,
        inliers: usize,
        need: usize,
    },
    #[error(
        "one camera pose explains only {inliers} of the reference's {reference} features ({need} \
         needed): the scene does not look like the one the reference was taken in"
    )]
    Unlike {
        inliers: usize,
        reference: usize,
        need: usize,
    },
    #[error("OpenCV: {0}")]
    OpenCv(String),
}

impl From<opencv::Error> for AlignError {
    fn from(e: opencv::Error) -> Self {
        AlignError::OpenCv(e.to_string())
    }
}

/// Thresholds of the alignment.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AlignConfig {
    /// Lowe's ratio: a match counts when its distance is below this fraction of the second
    /// best's.
    pub ratio: f32,
    /// The most SIFT features kept per frame, strongest first (0: all). 500 keeps an
    /// iteration within 80 ms on two cores (`studio bench align`: 68 ms against 87 ms for all
    /// ~1200 of a textured frame) at 0.1 mm of error.
    pub max_features: usize,
    /// The fewest features a frame (and the lifted reference) must have.
    pub min_features: usize,
    /// The fewest ratio-test matches and RANSAC inliers that give a pose.
    pub min_matches: usize,
    pub min_inliers: usize,
    /// RANSAC's reprojection threshold, px, its iterations and confidence.
    pub ransac_px: f32,
    pub ransac_iterations: i32,
    pub ransac_confidence: f64,
}

impl Default for AlignConfig {
    fn default() -> Self {
        AlignConfig {
            ratio: 0.75,
            max_features: 500,
            min_features: 20,
            min_matches: 15,
            min_inliers: 12,
            ransac_px: 3.0,
            ransac_iterations: 300,
            ransac_confidence: 0.999,
        }
    }
}

/// SIFT features of one image: pixel positions and 128-float descriptors (row-major).
#[derive(Debug, Clone, Default)]
pub struct Features {
    pub pixels: Vec<[f32; 2]>,
    pub descriptors: Vec<f32>,
}

impl Features {
    pub fn len(&self) -> usize {
        self.pixels.len()
    }

    pub fn is_empty(&self) -> bool {
        self.pixels.is_empty()
    }

    fn descriptor_mat(&self) -> Result<Mat, AlignError> {
        Ok(Mat::new_rows_cols_with_data(self.len() as i32, 128, &self.descriptors)?.try_clone()?)
    }
}

/// The reference: its features lifted to 3D in the reference camera's frame, m.
#[derive(Debug, Clone, Default)]
pub struct Reference {
    pub points: Vec<Vector3<f64>>,
    pub features: Features,
    /// Features dropped because the depth under them was a hole.
    pub holes: usize,
}

/// The current camera's pose relative to the reference camera, and how well it is supported.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Alignment {
    /// The reference camera's frame seen from the current camera: a reference point `p` is at
    /// `cam_from_ref * p` in the current camera's frame.
    pub cam_from_ref: Isometry3<f64>,
    pub features: usize,
    pub matches: usize,
    pub inliers: usize,
    /// RMS reprojection error of the inliers, px.
    pub rms_px: f64,
}

fn gray(img: &Image) -> Result<Vec<u8>, AlignError> {
    let need = img.width as usize * img.height as usize * 3;
    if img.rgb.len() != need {
        return Err(AlignError::BadImage {
            width: img.width,
            height: img.height,
            got: img.rgb.len(),
            need,
        });
    }
    // Rec. 601 luma, as OpenCV's RGB2GRAY.
    Ok(img
        .rgb
        .chunks_exact(3)
        .map(|p| (0.299 * p[0] as f32 + 0.587 * p[1] as f32 + 0.114 * p[2] as f32).round() as u8)
        .collect())
}

/// SIFT features of an image: the `max_features` strongest (OpenCV's defaults otherwise: 3
/// layers per octave, contrast 0.04, edge 10, σ 1.6).
pub fn extract(img: &Image, config: &AlignConfig) -> Result<Features, AlignError> {
    let g = gray(img)?;
    let mat = Mat::new_rows_cols_with_data(img.height as i32, img.width as i32, &g)?;
    let n = i32::try_from(config.max_features).unwrap_or(i32::MAX);
    let mut sift = SIFT::create(n, 3, 0.04, 10.0, 1.6)?;
    let mut keypoints = Vector::<KeyPoint>::new();
    let mut descriptors = Mat::default();
    sift.detect_and_compute(
        &mat,
        &core::no_array(),
        &mut keypoints,
        &mut descriptors,
        false,
    )?;
    let pixels = keypoints
        .iter()
        .map(|k| [k.pt().x, k.pt().y])
        .collect::<Vec<_>>();
    let descriptors = if pixels.is_empty() {
        Vec::new()
    } else {
        descriptors.data_typed::<f32>()?.to_vec()
    };
    Ok(Features {
        pixels,
        descriptors,
    })
}

/// Lifts a reference image's features to 3D with its depth image (the depth at the feature's
/// pixel, nearest; holes drop the feature).
pub fn lift(
    features: Features,
    depth: &Depth,
    intrinsics: &Intrinsics,
    config: &AlignConfig,
) -> Result<Reference, AlignError> {
    let need = depth.width as usize * depth.height as usize;
    if depth.metres.len() != need {
        return Err(AlignError::BadDepth {
            width: depth.width,
            height: depth.height,
            got: depth.metres.len(),
            need,
        });
    }
    let total = features.len();
    let mut kept = Features::default();
    let mut points = Vec::new();
    for (i, &[u, v]) in features.pixels.iter().enumerate() {
        let (x, y) = (u.round() as i64, v.round() as i64);
        let z = if x >= 0 && y >= 0 && (x as u32) < depth.width && (y as u32) < depth.height {
            depth.metres[y as usize * depth.width as usize + x as usize]
        } else {
            f32::NAN
        };
        if !(z.is_finite() && z > 0.0) {
            continue;
        }
        points.push(intrinsics.unproject(u as f64, v as f64, z as f64));
        kept.pixels.push([u, v]);
        kept.descriptors
            .extend_from_slice(&features.descriptors[i * 128..(i + 1) * 128]);
    }
    if points.len() < config.min_features {
        return Err(AlignError::TooFewLifted {
            features: total,
            lifted: points.len(),
            holes: total - points.len(),
            need: config.min_features,
        });
    }
    Ok(Reference {
        holes: total - points.len(),
        points,
        features: kept,
    })
}

/// Matches `current` to the reference (FLANN, two nearest, Lowe's ratio): `(reference index,
/// current index)` pairs.
pub fn match_features(
    reference: &Reference,
    current: &Features,
    config: &AlignConfig,
) -> Result<Vec<(usize, usize)>, AlignError> {
    if current.len() < 2 || reference.features.len() < 2 {
        return Ok(Vec::new());
    }
    // FLANN with its linear (exact) index: the randomised k-d trees draw from the C library's
    // process-wide `rand()`, so their matches would depend on what other threads matched
    // before; exact search over a frame's 500 features costs a few milliseconds more.
    let index: core::Ptr<opencv::flann::IndexParams> =
        core::Ptr::new(opencv::flann::LinearIndexParams::default()?).into();
    let search = core::Ptr::new(opencv::flann::SearchParams::new(32, 0.0, true, false)?);
    let matcher = FlannBasedMatcher::new(&index, &search)?;
    let mut knn = Vector::<Vector<DMatch>>::new();
    matcher.knn_train_match(
        &current.descriptor_mat()?,
        &reference.features.descriptor_mat()?,
        &mut knn,
        2,
        &core::no_array(),
        false,
    )?;
    let mut pairs = Vec::new();
    for m in knn.iter() {
        if m.len() < 2 {
            continue;
        }
        let (best, second) = (m.get(0)?, m.get(1)?);
        if best.distance < config.ratio * second.distance {
            pairs.push((best.train_idx as usize, best.query_idx as usize));
        }
    }
    Ok(pairs)
}

/// The current camera's pose relative to the reference from one colour frame.
pub fn align(
    reference: &Reference,
    current: &Image,
    intrinsics: &Intrinsics,
    config: &AlignConfig,
) -> Result<Alignment, AlignError> {
    let feats = extract(current, config)?;
    if feats.len() < config.min_features {
        return Err(AlignError::TooFewFeatures {
            found: feats.len(),
            need: config.min_features,
        });
    }
    let pairs = match_features(reference, &feats, config)?;
    if pairs.len() < config.min_matches {
        return Err(AlignError::TooFewMatches {
            features: feats.len(),
            matches: pairs.len(),
            need: config.min_matches,
        });
    }
    let object: Vector<Point3f> = pairs
        .iter()
        .map(|&(r, _)| {
            let p = reference.points[r];
            Point3f::new(p.x as f32, p.y as f32, p.z as f32)
        })
        .collect();
    let image: Vector<Point2f> = pairs
        .iter()
        .map(|&(_, c)| Point2f::new(feats.pixels[c][0], feats.pixels[c][1]))
        .collect();
    let k = Mat::from_slice_2d(&[
        [intrinsics.fx, 0.0, intrinsics.cx],
        [0.0, intrinsics.fy, intrinsics.cy],
        [0.0, 0.0, 1.0],
    ])?;
    let (mut rvec, mut tvec) = (Mat::default(), Mat::default());
    let mut inliers = Vector::<i32>::new();
    let found = opencv::calib3d::solve_pnp_ransac(
        &object,
        &image,
        &k,
        &Mat::default(),
        &mut rvec,
        &mut tvec,
        false,
        config.ransac_iterations,
        config.ransac_px,
        config.ransac_confidence,
        &mut inliers,
        opencv::calib3d::SOLVEPNP_SQPNP,
    )?;
    let no_pose = AlignError::NoPose {
        matches: pairs.len(),
        inliers: inliers.len(),
        need: config.min_inliers,
    };
    if !found || inliers.len() < config.min_inliers {
        return Err(no_pose);
    }
    let r = Vector3::new(
        *rvec.at::<f64>(0)?,
        *rvec.at::<f64>(1)?,
        *rvec.at::<f64>(2)?,
    );
    let t = Vector3::new(
        *tvec.at::<f64>(0)?,
        *tvec.at::<f64>(1)?,
        *tvec.at::<f64>(2)?,
    );
    if !(r.iter().chain(t.iter()).all(|x| x.is_finite())) {
        return Err(no_pose);
    }
    let cam_from_ref =
        Isometry3::from_parts(Translation3::from(t), UnitQuaternion::from_scaled_axis(r));
    let mut sq = 0.0;
    for i in inliers.iter() {
        let (ri, ci) = pairs[i as usize];
        let p = cam_from_ref * Point3::from(reference.points[ri]);
        let px = intrinsics.project(&p.coords).unwrap_or([f64::INFINITY; 2]);
        let c = feats.pixels[ci];
        sq += (px[0] - c[0] as f64).powi(2) + (px[1] - c[1] as f64).powi(2);
    }
    Ok(Alignment {
        cam_from_ref,
        features: feats.len(),
        matches: pairs.len(),
        inliers: inliers.len(),
        rms_px: (sq / inliers.len() as f64).sqrt(),
    })
}

/// Whether an alignment explains at least `share` of the `reference`'s features (its RANSAC
/// inliers over them); `AlignError::Unlike` if not. Fewer, and the pose rests on a part of the
/// scene that looks the same while the rest does not — a sticker that another fixture carries
/// elsewhere. Asked only of a look from the reference's viewpoint (the servo's last): from far
/// off it, few of its features are found even in the same scene.
pub fn explains_enough(
    inliers: usize,
    reference: &Reference,
    share: f64,
) -> Result<(), AlignError> {
    let n = reference.points.len();
    let need = (share * n as f64).ceil() as usize;
    if inliers < need {
        return Err(AlignError::Unlike {
            inliers,
            reference: n,
            need,
        });
    }
    Ok(())
}

#[cfg(test)]
mod tests;
