//! A demonstration's segmentation as the technician reviews it: revision 1 is the automatic
//! one (made when first asked for); every edit (move a boundary, merge, split, relabel), every
//! undo adds a revision; the latest is approved before the robot augments from it.
//!
//! Undo goes back one edit: each revision records its `base` (the revision whose segments it
//! changed; an undo's base is the base of the revision it restored), so undoing twice goes
//! back two edits. A refused edit adds nothing.

use lfd::segmentation::{Boundary, Segment, SegmentEdit, Segmentation, apply_edit};
use lfd::{Demonstration, SegmentationParams};
use serde::Serialize;

use super::{Studio, StudioError};
use crate::store::{DemonstrationRow, SegmentationRevision, StoreError};
use crate::teach::read_demonstration;

/// The most samples a plot series is sent with (a browser draws 2 000 points at once well).
pub const PLOT_POINTS: usize = 2000;

/// The plot data of a demonstration, decimated for a browser: each sample stands for a
/// bucket of the recording (time and gripper at its start, the forces and speed at their
/// largest in it, so that no peak is hidden).
#[derive(Debug, Clone, Serialize, utoipa::ToSchema)]
pub struct PlotData {
    pub time_secs: Vec<f64>,
    pub force_n: Vec<f64>,
    pub denoised_force_n: Vec<f64>,
    pub gripper_g: Vec<f64>,
    pub speed_m_s: Vec<f64>,
    /// The TCP's position, base frame, m (at each bucket's start).
    pub position_x_m: Vec<f64>,
    pub position_y_m: Vec<f64>,
    pub position_z_m: Vec<f64>,
    /// Recording samples per plotted point.
    pub stride: usize,
}

/// A segmentation revision with what a reviewer needs beside it.
#[derive(Debug, Clone, Serialize, utoipa::ToSchema)]
pub struct SegmentationView {
    pub demonstration: DemonstrationRow,
    pub revision: SegmentationRevision,
    /// The newest revision's number (edits build on it).
    pub latest: i64,
    /// Whether this revision is approved.
    pub approved: bool,
    /// What segmentation noticed about the recording (repaired samples, …).
    pub diagnostics: Vec<String>,
    pub plot: PlotData,
    /// The constraint fitted to each segment (what the policy's node would model).
    pub fits: Vec<SegmentFit>,
}

/// The constraint fitted to a segment: the EC primitive its node would be before
/// augmentation (free space, translation or rotation; a plane is found by probing).
#[derive(Debug, Clone, Serialize, utoipa::ToSchema)]
pub struct SegmentFit {
    pub segment: usize,
    /// `free_space`, `translation` or `rotation`.
    pub model: String,
    /// The model in words ("along [0.00 0.02 −1.00]", "turns 93° about …").
    pub text: String,
}

fn fits(demo: &Demonstration, seg: &Segmentation) -> Vec<SegmentFit> {
    use lfd::policy::PrimitiveParams as P;
    let Some(graph) = lfd::policy::initial_policy(demo, seg, None) else {
        return Vec::new();
    };
    let v = |a: &[f64; 3]| format!("[{:.2} {:.2} {:.2}]", a[0], a[1], a[2]);
    graph
        .nodes
        .iter()
        .enumerate()
        .map(|(i, n)| {
            let (model, text) = match &n.params {
                P::FreeSpace { .. } => ("free_space", "replayed as demonstrated".to_string()),
                P::Translation {
                    direction,
                    residual_m,
                } => (
                    "translation",
                    format!(
                        "slides along {} (off the line by {:.1} mm)",
                        v(direction),
                        residual_m * 1e3
                    ),
                ),
                P::Rotation {
                    axis, angle_rad, ..
                } => (
                    "rotation",
                    format!("turns {:.0}° about {}", angle_rad.to_degrees(), v(axis)),
                ),
                P::Plane { normal, .. } => {
                    ("plane", format!("slides on a plane, normal {}", v(normal)))
                }
            };
            SegmentFit {
                segment: n.source_segment.as_ref().map_or(i, |s| s.index),
                model: model.into(),
                text,
            }
        })
        .collect()
}

fn decimate(demo: &Demonstration, seg: &Segmentation) -> PlotData {
    let n = seg.time_secs.len();
    let stride = n.div_ceil(PLOT_POINTS).max(1);
    let max_of = |x: &[f64], s: usize| {
        x.get(s..(s + stride).min(x.len()))
            .map(|b| b.iter().copied().fold(f64::NEG_INFINITY, f64::max))
            .unwrap_or(0.0)
    };
    let starts: Vec<usize> = (0..n).step_by(stride).collect();
    let position = |axis: usize| -> Vec<f64> {
        starts
            .iter()
            .map(|&s| {
                demo.waypoints
                    .get(s)
                    .map_or(f64::NAN, |w| w.base_from_ee.translation.vector[axis])
            })
            .collect()
    };
    PlotData {
        time_secs: starts.iter().map(|&s| seg.time_secs[s]).collect(),
        force_n: starts.iter().map(|&s| max_of(&seg.force_n, s)).collect(),
        denoised_force_n: starts
            .iter()
            .map(|&s| max_of(&seg.denoised_force_n, s))
            .collect(),
        gripper_g: starts
            .iter()
            .map(|&s| seg.gripper_g.get(s).copied().unwrap_or(0.0))
            .collect(),
        speed_m_s: starts.iter().map(|&s| max_of(&seg.speed_m_s, s)).collect(),
        position_x_m: position(0),
        position_y_m: position(1),
        position_z_m: position(2),
        stride,
    }
}

fn json<T: Serialize>(v: &T) -> serde_json::Value {
    serde_json::to_value(v).unwrap_or(serde_json::Value::Null)
}

impl Studio {
    /// The demonstration `id`, its recorded data and its automatic segmentation.
    fn demonstration_data(
        &self,
        id: i64,
    ) -> Result<(DemonstrationRow, Demonstration, Segmentation), StudioError> {
        let row = self.data.catalogue().demonstration(id)?;
        let rec = self.data.catalogue().recording(&row.recording)?;
        let path = self.data.root().join(&rec.file);
        let (demo, _) = read_demonstration(&path)
            .map_err(|e| StudioError::Internal(format!("reading {}: {e:#}", path.display())))?;
        let seg = lfd::segment(&demo, &SegmentationParams::default());
        Ok((row, demo, seg))
    }

    /// Revision `rev`'s segments and boundaries over the automatic segmentation's data.
    fn rebuilt(
        auto: &Segmentation,
        rev: &SegmentationRevision,
    ) -> Result<Segmentation, StudioError> {
        let mut seg = auto.clone();
        seg.segments =
            serde_json::from_value::<Vec<Segment>>(rev.segments.clone()).map_err(|e| {
                StudioError::Internal(format!("revision {}: segments: {e}", rev.revision))
            })?;
        seg.boundaries =
            serde_json::from_value::<Vec<Boundary>>(rev.boundaries.clone()).map_err(|e| {
                StudioError::Internal(format!("revision {}: boundaries: {e}", rev.revision))
            })?;
        Ok(seg)
    }

    /// The revisions so far, revision 1 (automatic) made if there is none.
    fn revisions(
        &self,
        id: i64,
        auto: &Segmentation,
    ) -> Result<Vec<SegmentationRevision>, StudioError> {
        let c = self.data.catalogue();
        let revs = c.segmentation_revisions(id)?;
        if !revs.is_empty() {
            return Ok(revs);
        }
        match c.add_segmentation_revision(
            id,
            None,
            &serde_json::json!({ "edit": "automatic", "base": null }),
            &json(&auto.segments),
            &json(&auto.boundaries),
            "studio",
        ) {
            // Another request made it first: the same automatic segmentation.
            Ok(_) | Err(StoreError::Exists { .. }) => Ok(c.segmentation_revisions(id)?),
            Err(e) => Err(e.into()),
        }
    }

    fn view(
        row: DemonstrationRow,
        demo: &Demonstration,
        auto: &Segmentation,
        revs: &[SegmentationRevision],
        pick: Option<i64>,
    ) -> Result<SegmentationView, StudioError> {
        let latest = revs.last().map_or(0, |r| r.revision);
        let want = pick.unwrap_or(latest);
        let rev = revs
            .iter()
            .find(|r| r.revision == want)
            .cloned()
            .ok_or_else(|| StoreError::NotFound {
                what: "segmentation revision",
                name: want.to_string(),
            })?;
        let seg = Self::rebuilt(auto, &rev)?;
        Ok(SegmentationView {
            demonstration: row,
            approved: rev.approved_at.is_some(),
            revision: rev,
            latest,
            diagnostics: seg.diagnostics.clone(),
            plot: decimate(demo, &seg),
            fits: fits(demo, &seg),
        })
    }

    /// Demonstration `id`'s segmentation: revision `revision`, or the latest.
    pub fn segmentation(
        &self,
        id: i64,
        revision: Option<i64>,
    ) -> Result<SegmentationView, StudioError> {
        let (row, demo, auto) = self.demonstration_data(id)?;
        let revs = self.revisions(id, &auto)?;
        Self::view(row, &demo, &auto, &revs, revision)
    }

    /// Applies `edit` to the latest revision, as a new one ([`StudioError::Edit`] when the
    /// edit is refused: nothing is added).
    pub fn edit_segmentation(
        &self,
        id: i64,
        edit: &SegmentEdit,
        author: &str,
    ) -> Result<SegmentationView, StudioError> {
        let (row, demo, auto) = self.demonstration_data(id)?;
        let revs = self.revisions(id, &auto)?;
        let latest = revs.last().expect("revision 1 exists");
        let current = Self::rebuilt(&auto, latest)?;
        let edited = apply_edit(&demo, &current, edit, &SegmentationParams::default())?;
        let mut what = json(edit);
        what["base"] = serde_json::json!(latest.revision);
        self.data.catalogue().add_segmentation_revision(
            id,
            Some(latest.revision),
            &what,
            &json(&edited.segments),
            &json(&edited.boundaries),
            author,
        )?;
        let revs = self.data.catalogue().segmentation_revisions(id)?;
        Self::view(row, &demo, &auto, &revs, None)
    }

    /// Undoes the latest edit: a new revision with the segments it was made from (409 when
    /// there is nothing to undo).
    pub fn undo_segmentation(
        &self,
        id: i64,
        author: &str,
    ) -> Result<SegmentationView, StudioError> {
        let (row, demo, auto) = self.demonstration_data(id)?;
        let revs = self.revisions(id, &auto)?;
        let latest = revs.last().expect("revision 1 exists");
        let Some(restores) = latest.edit["base"].as_i64() else {
            return Err(StudioError::Conflict(
                "nothing to undo: the segmentation is as it was recorded".into(),
            ));
        };
        let old = revs
            .iter()
            .find(|r| r.revision == restores)
            .ok_or_else(|| StudioError::Internal(format!("revision {restores} is missing")))?;
        let what = serde_json::json!({
            "edit": "undo",
            "undid": latest.revision,
            "restores": restores,
            "base": old.edit["base"],
        });
        self.data.catalogue().add_segmentation_revision(
            id,
            Some(latest.revision),
            &what,
            &old.segments,
            &old.boundaries,
            author,
        )?;
        let revs = self.data.catalogue().segmentation_revisions(id)?;
        Self::view(row, &demo, &auto, &revs, None)
    }

    /// Approves the latest revision (what augmentation will build on).
    pub fn approve_segmentation(&self, id: i64) -> Result<SegmentationView, StudioError> {
        let (row, demo, auto) = self.demonstration_data(id)?;
        let revs = self.revisions(id, &auto)?;
        let latest = revs.last().expect("revision 1 exists").revision;
        self.data.catalogue().approve_segmentation(id, latest)?;
        let revs = self.data.catalogue().segmentation_revisions(id)?;
        Self::view(row, &demo, &auto, &revs, None)
    }

    /// The demonstration and its approved segmentation — the latest revision, which must be
    /// approved (409 otherwise: the technician has not signed it off).
    pub(super) fn approved_segmentation(
        &self,
        id: i64,
    ) -> Result<(DemonstrationRow, Demonstration, Segmentation, i64), StudioError> {
        let (row, demo, auto) = self.demonstration_data(id)?;
        let revs = self.revisions(id, &auto)?;
        let latest = revs.last().expect("revision 1 exists");
        if latest.approved_at.is_none() {
            return Err(StudioError::Conflict(format!(
                "the segmentation of demonstration {id} (revision {}) is not approved: review and \
                 approve it first",
                latest.revision
            )));
        }
        let seg = Self::rebuilt(&auto, latest)?;
        Ok((row, demo, seg, latest.revision))
    }
}
