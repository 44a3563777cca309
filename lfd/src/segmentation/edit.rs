//! A technician's edits of a segmentation: move a boundary, merge two neighbours, split one,
//! relabel one. Each edit gives a new segmentation (the studio keeps every one as a revision,
//! so undo is going back one); an edit that would overlap, invert or leave the demonstration,
//! or leave a segment shorter than [`MIN_SEGMENT_WAYPOINTS`], is refused with the reason and
//! changes nothing.
//!
//! Segments keep their labels through a move or a split (the contact state is the
//! technician's to change, by relabelling); a merge of a free-space and an in-contact segment
//! is labelled by its mean denoised force, as segmentation labels. The statistics (mean force,
//! path, displacement, rotation) are recomputed from the demonstration.

use serde::{Deserialize, Serialize};

use super::SegmentationParams;
use super::rules::{Boundary, BoundarySource, Segment, SegmentLabel, Segmentation};
use crate::Demonstration;

/// The fewest waypoints a segment may keep after an edit.
pub const MIN_SEGMENT_WAYPOINTS: usize = 10;

/// One edit (JSON tagged by `edit`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "edit", rename_all = "snake_case", deny_unknown_fields)]
pub enum SegmentEdit {
    /// Moves the boundary between segment `after` and the next one to `to_secs`.
    MoveBoundary { after: usize, to_secs: f64 },
    /// Merges segment `first` with the one after it.
    Merge { first: usize },
    /// Splits segment `segment` in two at `at_secs`.
    Split { segment: usize, at_secs: f64 },
    /// Gives segment `segment` the label `label`.
    Relabel { segment: usize, label: SegmentLabel },
}

/// Why an edit was refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum EditError {
    #[error("no segment {index}: the segmentation has {count} (0 to {last})", last = count.saturating_sub(1))]
    NoSuchSegment { index: usize, count: usize },
    #[error("segment {after} is the last: there is no boundary after it")]
    NoBoundaryAfter { after: usize },
    #[error("{what} at {secs} s is outside the demonstration ({start:.3}–{end:.3} s)")]
    OutsideDemonstration {
        what: &'static str,
        secs: f64,
        start: f64,
        end: f64,
    },
    #[error(
        "{what} at {secs:.3} s would leave a segment shorter than {min} waypoints: it must lie \
         between {lo:.3} s and {hi:.3} s (moving past a neighbour's boundary would overlap or \
         invert segments)"
    )]
    TooClose {
        what: &'static str,
        secs: f64,
        lo: f64,
        hi: f64,
        min: usize,
    },
    #[error("segment {segment} is already {label:?}")]
    SameLabel { segment: usize, label: SegmentLabel },
    #[error("{0} is not a finite time")]
    NotFinite(f64),
}

/// Applies `edit` to `seg` (a segmentation of `demo`); `params` label a merge.
pub fn apply_edit(
    demo: &Demonstration,
    seg: &Segmentation,
    edit: &SegmentEdit,
    params: &SegmentationParams,
) -> Result<Segmentation, EditError> {
    let count = seg.segments.len();
    let check = |index: usize| {
        if index < count {
            Ok(())
        } else {
            Err(EditError::NoSuchSegment { index, count })
        }
    };
    let mut bounds: Vec<(usize, usize, SegmentLabel)> = seg
        .segments
        .iter()
        .map(|s| (s.start, s.end, s.label))
        .collect();
    let mut new_boundary = None;
    match *edit {
        SegmentEdit::MoveBoundary { after, to_secs } => {
            check(after)?;
            if after + 1 >= count {
                return Err(EditError::NoBoundaryAfter { after });
            }
            let at = index_at(seg, "the boundary", to_secs)?;
            let (lo, hi) = (bounds[after].0, bounds[after + 1].1);
            within(seg, "the boundary", to_secs, at, lo, hi)?;
            bounds[after].1 = at;
            bounds[after + 1].0 = at;
            new_boundary = Some(at);
        }
        SegmentEdit::Merge { first } => {
            check(first)?;
            if first + 1 >= count {
                return Err(EditError::NoBoundaryAfter { after: first });
            }
            let (s, _, a) = bounds[first];
            let (_, e, b) = bounds[first + 1];
            let label = if a == b {
                a
            } else if mean(&seg.denoised_force_n[s..e]) < params.free_space_mean_force_n {
                SegmentLabel::FreeSpace
            } else {
                SegmentLabel::InContact
            };
            bounds.splice(first..=first + 1, [(s, e, label)]);
        }
        SegmentEdit::Split { segment, at_secs } => {
            check(segment)?;
            let at = index_at(seg, "the split", at_secs)?;
            let (s, e, label) = bounds[segment];
            within(seg, "the split", at_secs, at, s, e)?;
            bounds.splice(segment..=segment, [(s, at, label), (at, e, label)]);
            new_boundary = Some(at);
        }
        SegmentEdit::Relabel { segment, label } => {
            check(segment)?;
            if bounds[segment].2 == label {
                return Err(EditError::SameLabel { segment, label });
            }
            bounds[segment].2 = label;
        }
    }
    let rotations: Vec<_> = demo
        .waypoints
        .iter()
        .map(|w| w.base_from_ee.rotation)
        .collect();
    let mut out = seg.clone();
    out.segments = bounds
        .iter()
        .map(|&(s, e, label)| Segment {
            label,
            ..stats(seg, &rotations, s, e)
        })
        .collect();
    if let Some(at) = new_boundary
        && !out.boundaries.iter().any(|b| b.index == at)
    {
        out.boundaries.push(Boundary {
            index: at,
            time_secs: seg.time_secs[at],
            source: BoundarySource::Edited,
            survived: true,
        });
        out.boundaries.sort_by_key(|b| b.index);
    }
    let starts: Vec<usize> = out.segments.iter().skip(1).map(|s| s.start).collect();
    for b in &mut out.boundaries {
        b.survived = starts.contains(&b.index);
    }
    Ok(out)
}

/// The first waypoint at or after `secs`.
fn index_at(seg: &Segmentation, what: &'static str, secs: f64) -> Result<usize, EditError> {
    if !secs.is_finite() {
        return Err(EditError::NotFinite(secs));
    }
    let (start, end) = (
        seg.time_secs.first().copied().unwrap_or(0.0),
        seg.time_secs.last().copied().unwrap_or(0.0),
    );
    if secs < start || secs > end {
        return Err(EditError::OutsideDemonstration {
            what,
            secs,
            start,
            end,
        });
    }
    Ok(seg.time_secs.partition_point(|&t| t < secs))
}

/// Refuses a cut at `at` that leaves `[lo, at)` or `[at, hi)` too short.
fn within(
    seg: &Segmentation,
    what: &'static str,
    secs: f64,
    at: usize,
    lo: usize,
    hi: usize,
) -> Result<(), EditError> {
    let min = MIN_SEGMENT_WAYPOINTS;
    if at < lo + min || at + min > hi {
        let t = |i: usize| seg.time_secs[i.min(seg.time_secs.len().saturating_sub(1))];
        return Err(EditError::TooClose {
            what,
            secs,
            lo: t(lo + min),
            hi: t(hi.saturating_sub(min)),
            min,
        });
    }
    Ok(())
}

fn mean(x: &[f64]) -> f64 {
    if x.is_empty() {
        0.0
    } else {
        x.iter().sum::<f64>() / x.len() as f64
    }
}

fn stats(
    seg: &Segmentation,
    rotations: &[nalgebra::UnitQuaternion<f64>],
    s: usize,
    e: usize,
) -> Segment {
    let p = &seg.positions_m[s..e];
    let d = |a: &[f64; 3], b: &[f64; 3]| {
        ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
    };
    let rot = rotations
        .get(s..e)
        .map(|r| {
            r.windows(2)
                .map(|w| crate::geometry::angle_between(&w[0], &w[1]))
                .sum()
        })
        .unwrap_or(0.0);
    Segment {
        start: s,
        end: e,
        start_secs: seg.time_secs[s],
        end_secs: seg.time_secs[e - 1],
        label: SegmentLabel::InContact,
        mean_force_n: mean(&seg.denoised_force_n[s..e]),
        path_length_m: p.windows(2).map(|w| d(&w[0], &w[1])).sum(),
        displacement_m: d(&p[0], &p[p.len() - 1]),
        rotation_rad: rot,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::synthetic::{demonstration, phase};

    fn demo_and_seg() -> (Demonstration, Segmentation) {
        // Free approach, a push in contact, a slide in contact, a lift in free space.
        let demo = demonstration(
            &[
                phase(1.0, [0.0, 0.0, -0.05], 0.0, 0.0, 1.0),
                phase(0.5, [0.0, 0.0, 0.0], 0.0, 0.0, 1.0),
                phase(1.0, [0.05, 0.0, 0.0], 0.0, 10.0, 1.0),
                phase(0.5, [0.0, 0.0, 0.0], 0.0, 10.0, 1.0),
                phase(1.0, [0.0, 0.05, 0.0], 0.0, 10.0, 1.0),
                phase(0.5, [0.0, 0.0, 0.0], 0.0, 10.0, 1.0),
                phase(1.0, [0.0, 0.0, 0.05], 0.0, 0.0, 1.0),
            ],
            100.0,
            0.05,
            7,
        );
        let seg = crate::segment(&demo, &SegmentationParams::default());
        (demo, seg)
    }

    #[test]
    fn merge_split_move_and_relabel_keep_the_segments_contiguous() {
        let (demo, seg) = demo_and_seg();
        let p = SegmentationParams::default();
        let n = seg.segments.len();
        assert!(n >= 3, "{:?}", seg.segments);
        let contiguous = |s: &Segmentation| {
            s.segments.windows(2).all(|w| w[0].end == w[1].start)
                && s.segments.first().map(|x| x.start) == seg.segments.first().map(|x| x.start)
                && s.segments.last().map(|x| x.end) == seg.segments.last().map(|x| x.end)
        };
        let merged = apply_edit(&demo, &seg, &SegmentEdit::Merge { first: 0 }, &p).expect("merges");
        assert_eq!(merged.segments.len(), n - 1);
        assert!(contiguous(&merged));
        assert_eq!(merged.segments[0].end, seg.segments[1].end);
        let mid = 0.5 * (merged.segments[0].start_secs + merged.segments[0].end_secs);
        let split = apply_edit(
            &demo,
            &merged,
            &SegmentEdit::Split {
                segment: 0,
                at_secs: mid,
            },
            &p,
        )
        .expect("splits");
        assert_eq!(split.segments.len(), n);
        assert!(contiguous(&split));
        assert!(
            split
                .boundaries
                .iter()
                .any(|b| b.source == BoundarySource::Edited && b.survived)
        );
        let to = split.segments[1].start_secs + 0.2;
        let moved = apply_edit(
            &demo,
            &split,
            &SegmentEdit::MoveBoundary {
                after: 0,
                to_secs: to,
            },
            &p,
        )
        .expect("moves");
        assert!(contiguous(&moved));
        assert!((moved.segments[0].end_secs - to).abs() < 0.02);
        // The statistics follow the new bounds.
        assert!(moved.segments[0].end > split.segments[0].end);
        assert!(moved.segments[0].path_length_m >= split.segments[0].path_length_m);
        assert!(moved.segments[1].path_length_m <= split.segments[1].path_length_m);
        let label = match moved.segments[1].label {
            SegmentLabel::FreeSpace => SegmentLabel::InContact,
            SegmentLabel::InContact => SegmentLabel::FreeSpace,
        };
        let relabelled = apply_edit(
            &demo,
            &moved,
            &SegmentEdit::Relabel { segment: 1, label },
            &p,
        )
        .expect("relabels");
        assert_eq!(relabelled.segments[1].label, label);
        assert_eq!(relabelled.segments[1].start, moved.segments[1].start);
    }

    #[test]
    fn edits_that_overlap_invert_or_leave_the_demonstration_are_refused() {
        let (demo, seg) = demo_and_seg();
        let p = SegmentationParams::default();
        let n = seg.segments.len();
        let end = *seg.time_secs.last().expect("samples");
        let refused = |e: SegmentEdit| apply_edit(&demo, &seg, &e, &p).expect_err("refused");
        let e = refused(SegmentEdit::Merge { first: n - 1 });
        assert!(matches!(e, EditError::NoBoundaryAfter { .. }), "{e}");
        let e = refused(SegmentEdit::Relabel {
            segment: n,
            label: SegmentLabel::FreeSpace,
        });
        assert!(e.to_string().contains(&format!("no segment {n}")), "{e}");
        let e = refused(SegmentEdit::Split {
            segment: 0,
            at_secs: end + 5.0,
        });
        assert!(matches!(e, EditError::OutsideDemonstration { .. }), "{e}");
        // Moving a boundary past the next one would invert a segment.
        let e = refused(SegmentEdit::MoveBoundary {
            after: 0,
            to_secs: seg.segments[1].end_secs + 0.1,
        });
        assert!(matches!(e, EditError::TooClose { .. }), "{e}");
        let e = refused(SegmentEdit::MoveBoundary {
            after: 0,
            to_secs: f64::NAN,
        });
        assert!(matches!(e, EditError::NotFinite(_)), "{e}");
        let e = refused(SegmentEdit::Relabel {
            segment: 0,
            label: seg.segments[0].label,
        });
        assert!(matches!(e, EditError::SameLabel { .. }), "{e}");
    }
}
