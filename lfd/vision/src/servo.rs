//! The visual aligner the free-space primitive steps at its reference waypoint (paper Sec.
//! V-B, appendix): visual servoing on the reference features taken there in teaching.
//!
//! Each look: SIFT on the current frame, matched to the reference features, PnP with RANSAC
//! gives `cam_from_ref`, the reference camera seen from the current one. Where the features
//! moved rigidly by `D` (base frame) since the demonstration,
//! `cam_from_ref = B_cur⁻¹ · D · B_ref` with `B` the camera's pose in the base frame, so
//! `D = B_cur · cam_from_ref · B_ref⁻¹`. The hand is then sent to `D · T_ref` (the reference
//! pose carried into the scene), where the camera sees the scene as the reference did, and
//! looks again: the estimate from the reference viewpoint is the accurate one (the appendix's
//! point: alignment error grows with the viewpoint's distance from the reference). The looks
//! from the second on are pooled (averaged: `D` does not change, only each look's noise), and
//! it has converged when the hand is already where the pooled estimate sends it, within
//! `converged_m` and `converged_rad`; out of looks, it takes the pooled estimate when its
//! standard error is within twice those. `D` is the demonstration's frame in the scene.
//!
//! A frame with too few features, a reference whose features all fell on depth holes, too few
//! matches or no consistent pose: "no alignment", with the reason, and the primitive holds.

use lfd::policy::TrajectoryPoint;
use lfd::primitives::{AlignStep, Aligner, Frame, Observation, VisualReference};
use nalgebra::{Isometry3, Rotation3, UnitQuaternion, Vector3};

use crate::{
    AlignConfig, AlignError, Features, Image, Intrinsics, Reference, align, explains_enough,
};

/// The servo loop's limits.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ServoConfig {
    /// Converged when the hand is within this of where the estimate sends it, m and rad.
    pub converged_m: f64,
    pub converged_rad: f64,
    /// The most looks before it gives up.
    pub max_looks: usize,
    /// The largest displacement it believes, m and rad (the fixtures' declared ranges are a
    /// few centimetres and tens of degrees; beyond this an estimate is a mismatch).
    pub max_shift_m: f64,
    pub max_turn_rad: f64,
    /// The smallest share of the reference's features the look that ends the servo (at the
    /// reference's viewpoint) must explain ([`explains_enough`]). A third:
    /// where the scene is the demonstration's, moved, 42–80 % are found there (drawers,
    /// puzzles, Lock 1); on Lock 2, which shares one moved sticker with Lock 1, that sticker
    /// alone gave a pose 96 mm off with at most 25 %.
    pub min_inlier_share: f64,
}

impl Default for ServoConfig {
    fn default() -> Self {
        ServoConfig {
            converged_m: 0.001,
            converged_rad: 0.2_f64.to_radians(),
            max_looks: 6,
            max_shift_m: 0.15,
            max_turn_rad: 45_f64.to_radians(),
            min_inlier_share: 1.0 / 3.0,
        }
    }
}

/// OpenCV's camera axes (x right, y down, z forward) in MuJoCo's (x right, y up, looking
/// along −z): a half turn about x.
pub fn cv_from_mujoco_camera() -> Isometry3<f64> {
    Isometry3::from_parts(
        nalgebra::Translation3::identity(),
        UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(
            nalgebra::Matrix3::new(1.0, 0.0, 0.0, 0.0, -1.0, 0.0, 0.0, 0.0, -1.0),
        )),
    )
}

/// The features of `reference` as the alignment reads them.
pub fn to_reference(v: &VisualReference) -> Result<Reference, String> {
    v.check()?;
    Ok(Reference {
        points: v
            .points_m
            .iter()
            .map(|p| Vector3::new(f64::from(p[0]), f64::from(p[1]), f64::from(p[2])))
            .collect(),
        features: Features {
            pixels: v.pixels.clone(),
            descriptors: v.descriptors.iter().map(|&b| f32::from(b)).collect(),
        },
        holes: 0,
    })
}

/// `reference` stored for a policy, taken with the hand at `at`.
pub fn to_visual(reference: &Reference, at: TrajectoryPoint, size_px: [u32; 2]) -> VisualReference {
    VisualReference {
        base_from_ee: at,
        size_px,
        pixels: reference.features.pixels.clone(),
        points_m: reference
            .points
            .iter()
            .map(|p| [p.x as f32, p.y as f32, p.z as f32])
            .collect(),
        descriptors: reference
            .features
            .descriptors
            .iter()
            .map(|&d| d.round().clamp(0.0, 255.0) as u8)
            .collect(),
        scores: Vec::new(),
    }
}

/// Visual servoing on a free-space node's reference features.
#[derive(Debug)]
pub struct VisualAligner {
    reference: Result<Reference, String>,
    /// The pose the reference frame was taken at, base frame.
    ref_ee: Isometry3<f64>,
    intrinsics: Intrinsics,
    /// The OpenCV camera frame on the hand.
    ee_from_cam: Isometry3<f64>,
    align: AlignConfig,
    servo: ServoConfig,
    looks: usize,
    /// The estimates so far, with the inliers that gave them.
    pub estimates: Vec<(Isometry3<f64>, usize)>,
}

impl VisualAligner {
    /// An aligner on `reference`, for a camera of `intrinsics` at `ee_from_cam` (OpenCV axes)
    /// on the hand.
    pub fn new(
        reference: &VisualReference,
        intrinsics: Intrinsics,
        ee_from_cam: Isometry3<f64>,
        align: AlignConfig,
        servo: ServoConfig,
    ) -> Self {
        VisualAligner {
            reference: to_reference(reference),
            ref_ee: reference.base_from_ee.pose(),
            intrinsics,
            ee_from_cam,
            align,
            servo,
            looks: 0,
            estimates: Vec::new(),
        }
    }

    /// The scene's displacement from one look from `base_from_ee`.
    fn estimate(&self, frame: &Frame) -> Result<(Isometry3<f64>, usize), String> {
        let reference = self
            .reference
            .as_ref()
            .map_err(|e| format!("the node's visual reference is malformed ({e})"))?;
        if frame.rgb.is_empty() {
            return Err("the wrist camera gave no frame".into());
        }
        let (w, h) = frame.size_px;
        if (w, h) != (self.intrinsics.width, self.intrinsics.height) {
            return Err(format!(
                "the frame is {w}×{h} px, the camera's intrinsics are for {}×{}",
                self.intrinsics.width, self.intrinsics.height
            ));
        }
        let img = Image {
            width: w,
            height: h,
            rgb: &frame.rgb,
        };
        let a = align(reference, &img, &self.intrinsics, &self.align)
            .map_err(|e: AlignError| e.to_string())?;
        let cur_cam = frame.base_from_ee * self.ee_from_cam;
        let ref_cam = self.ref_ee * self.ee_from_cam;
        Ok((cur_cam * a.cam_from_ref * ref_cam.inverse(), a.inliers))
    }
}

impl VisualAligner {
    /// Why a look at the reference's viewpoint with `inliers` is not the scene, if it is not.
    fn unlike(&self, inliers: usize) -> Option<String> {
        let r = self.reference.as_ref().ok()?;
        explains_enough(inliers, r, self.servo.min_inlier_share)
            .err()
            .map(|e| e.to_string())
    }
}

impl Aligner for VisualAligner {
    fn step(
        &mut self,
        obs: &Observation,
        frame: Option<&Frame>,
        _reference: &TrajectoryPoint,
    ) -> AlignStep {
        let Some(frame) = frame else {
            return AlignStep::Frame;
        };
        self.looks += 1;
        let (d, inliers) = match self.estimate(frame) {
            Ok(e) => e,
            Err(why) => return AlignStep::Failed(why),
        };
        let (shift, turn) = (d.translation.vector.norm(), d.rotation.angle());
        if shift > self.servo.max_shift_m || turn > self.servo.max_turn_rad {
            return AlignStep::Failed(format!(
                "the estimate moves the scene {:.0} mm and {:.0}°, beyond {:.0} mm and {:.0}°: \
                 a mismatch, not the scene",
                shift * 1e3,
                turn.to_degrees(),
                self.servo.max_shift_m * 1e3,
                self.servo.max_turn_rad.to_degrees()
            ));
        }
        self.estimates.push((d, inliers));
        let (d, (se_m, se_rad)) = pooled(&self.estimates);
        let goal = d * self.ref_ee;
        let off_m = (goal.translation.vector - obs.base_from_ee.translation.vector).norm();
        let off_rad = goal.rotation.angle_to(&obs.base_from_ee.rotation);
        let unlike = self.unlike(inliers);
        if off_m <= self.servo.converged_m && off_rad <= self.servo.converged_rad {
            return match unlike {
                Some(why) => AlignStep::Failed(why),
                None => AlignStep::Aligned(d),
            };
        }
        if self.looks >= self.servo.max_looks {
            // Out of looks: take the pooled estimate if it is known well enough.
            if self.estimates.len() >= 3
                && se_m <= 2.0 * self.servo.converged_m
                && se_rad <= 2.0 * self.servo.converged_rad
            {
                return match unlike {
                    Some(why) => AlignStep::Failed(why),
                    None => AlignStep::Aligned(d),
                };
            }
            return AlignStep::Failed(format!(
                "did not converge in {} looks (the hand still {:.1} mm and {:.2}° from where \
                 the estimate sends it; the estimates' standard error {:.1} mm and {:.2}°)",
                self.looks,
                off_m * 1e3,
                off_rad.to_degrees(),
                se_m * 1e3,
                se_rad.to_degrees()
            ));
        }
        AlignStep::MoveTo(goal)
    }
}

/// The estimates pooled: those from the second look on (taken near the reference viewpoint,
/// where an estimate is accurate; the first alone while there is one), averaged — the
/// translation's mean and the normalised sum of the rotations' quaternions on one hemisphere —
/// with the standard error of that mean in translation and rotation. From far away, a look's
/// depth along the optical axis and its tilt scatter by millimetres and tenths of a degree
/// (the drawer's reference is 0.45 m up): one estimate alone seldom settles within 1 mm.
fn pooled(estimates: &[(Isometry3<f64>, usize)]) -> (Isometry3<f64>, (f64, f64)) {
    let near = if estimates.len() >= 2 {
        &estimates[1..]
    } else {
        estimates
    };
    let n = near.len().max(1) as f64;
    let t = near
        .iter()
        .map(|(d, _)| d.translation.vector)
        .sum::<Vector3<f64>>()
        / n;
    let q0 = near[0].0.rotation;
    let sum = near
        .iter()
        .map(|(d, _)| {
            let q = d.rotation.into_inner();
            if q.coords.dot(&q0.coords) < 0.0 {
                -q
            } else {
                q
            }
        })
        .fold(nalgebra::Quaternion::new(0.0, 0.0, 0.0, 0.0), |a, b| a + b);
    let r = UnitQuaternion::new_normalize(sum);
    let mean = Isometry3::from_parts(t.into(), r);
    if near.len() < 2 {
        return (mean, (f64::INFINITY, f64::INFINITY));
    }
    let var = |f: &dyn Fn(&Isometry3<f64>) -> f64| {
        near.iter().map(|(d, _)| f(d).powi(2)).sum::<f64>() / (n - 1.0)
    };
    let sd_m = var(&|d| (d.translation.vector - t).norm()).sqrt();
    let sd_rad = var(&|d| d.rotation.angle_to(&r)).sqrt();
    (mean, (sd_m / n.sqrt(), sd_rad / n.sqrt()))
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Translation3;

    #[test]
    fn pooling_averages_the_looks_near_the_reference() {
        let truth = Isometry3::from_parts(
            Translation3::new(0.022, 0.073, 0.0),
            UnitQuaternion::from_euler_angles(0.0, 0.0, -0.084),
        );
        // The first look from far off, then five whose depth and tilt scatter by 3 mm, 0.3°.
        let mut looks = vec![(Translation3::new(0.01, 0.0, 0.01) * truth, 100)];
        for k in 0..5 {
            let s = if k % 2 == 0 { 1.0 } else { -1.0 };
            let tilt = UnitQuaternion::from_euler_angles(s * 0.3f64.to_radians(), 0.0, 0.0);
            let d = Translation3::new(0.0, 0.0, s * 0.003) * truth;
            looks.push((Isometry3::from_parts(d.translation, tilt * d.rotation), 170));
        }
        let (mean, (se_m, se_rad)) = pooled(&looks);
        let off = (mean.translation.vector - truth.translation.vector).norm();
        assert!(off < 0.0008, "pooled {:.2} mm off", off * 1e3);
        assert!(mean.rotation.angle_to(&truth.rotation) < 0.1f64.to_radians());
        assert!(se_m > 0.0005 && se_m < 0.002, "{se_m}");
        assert!(se_rad < 0.2f64.to_radians(), "{se_rad}");
        // One look alone: no spread to know it by.
        let (_, (se1, _)) = pooled(&looks[..1]);
        assert!(se1.is_infinite());
    }
}
