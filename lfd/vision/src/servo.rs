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
//! point: alignment error grows with the viewpoint's distance from the reference). It has
//! converged when the hand is already where the estimate sends it, within `converged_m` and
//! `converged_rad`; `D` is the demonstration's frame in the scene.
//!
//! A frame with too few features, a reference whose features all fell on depth holes, too few
//! matches or no consistent pose: "no alignment", with the reason, and the primitive holds.

use lfd::policy::TrajectoryPoint;
use lfd::primitives::{AlignStep, Aligner, Frame, Observation, VisualReference};
use nalgebra::{Isometry3, Rotation3, UnitQuaternion, Vector3};

use crate::{AlignConfig, AlignError, Features, Image, Intrinsics, Reference, align};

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
}

impl Default for ServoConfig {
    fn default() -> Self {
        ServoConfig {
            converged_m: 0.001,
            converged_rad: 0.2_f64.to_radians(),
            max_looks: 6,
            max_shift_m: 0.15,
            max_turn_rad: 45_f64.to_radians(),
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
        let goal = d * self.ref_ee;
        let off_m = (goal.translation.vector - obs.base_from_ee.translation.vector).norm();
        let off_rad = goal.rotation.angle_to(&obs.base_from_ee.rotation);
        if off_m <= self.servo.converged_m && off_rad <= self.servo.converged_rad {
            return AlignStep::Aligned(d);
        }
        if self.looks >= self.servo.max_looks {
            // Out of looks: take the last estimate if it agrees with the one before it.
            let n = self.estimates.len();
            if n >= 2 {
                let (a, b) = (self.estimates[n - 2].0, self.estimates[n - 1].0);
                let dm = (a.translation.vector - b.translation.vector).norm();
                let dr = a.rotation.angle_to(&b.rotation);
                if dm < 4.0 * self.servo.converged_m && dr < 4.0 * self.servo.converged_rad {
                    return AlignStep::Aligned(d);
                }
            }
            return AlignStep::Failed(format!(
                "did not converge in {} looks (the hand still {:.1} mm and {:.2}° from where \
                 the last estimate sends it)",
                self.looks,
                off_m * 1e3,
                off_rad.to_degrees()
            ));
        }
        AlignStep::MoveTo(goal)
    }
}
