//! The segmentation rules and their result: boundaries from the gripper, the denoised force
//! and zero-velocity crossings, labels, and the 2 cm merge (see the module above).

use serde::{Deserialize, Serialize};

use super::tvd::tvd;
use super::zvc::{ZvcParams, twist, zero_velocity_crossings};
use crate::demonstration::Demonstration;

/// Thresholds of the segmentation; defaults are the paper's.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SegmentationParams {
    /// TVD weight per second of signal, N·s (λ = this × sample rate, so that the result does
    /// not depend on the recording rate). Dips shorter than about λ/depth are smoothed away.
    pub tvd_lambda_n_s: f64,
    /// Force threshold of rising and falling edges, N (paper: 10 N).
    pub edge_threshold_n: f64,
    /// A falling edge needs the force this far below the threshold (hysteresis), N: a press
    /// that hovers about 10 N while the hand turns is one contact, not a flicker of edges.
    pub edge_hysteresis_n: f64,
    /// Segments whose mean force is below this are free-space, N (paper: 2 N).
    pub free_space_mean_force_n: f64,
    /// Segments that move less than this are merged away, m (paper: 2 cm).
    pub min_motion_m: f64,
    /// Length that converts rotation into motion for the 2 cm rule, m per rad: a turn of the
    /// hand about its own axis moves the TCP nowhere but is a motion phase all the same.
    pub rotation_length_m: f64,
    /// A change of the gripper opening g larger than this is a gripper action.
    pub gripper_change: f64,
    /// Zero-velocity crossing detection.
    pub zvc: ZvcParams,
}

impl Default for SegmentationParams {
    fn default() -> Self {
        SegmentationParams {
            tvd_lambda_n_s: 1.0,
            edge_threshold_n: 10.0,
            edge_hysteresis_n: 1.5,
            free_space_mean_force_n: 2.0,
            min_motion_m: 0.02,
            rotation_length_m: 0.1,
            gripper_change: 0.1,
            zvc: ZvcParams::default(),
        }
    }
}

/// Where a candidate boundary came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum BoundarySource {
    /// Gripper state change.
    Gripper,
    /// Rising edge of the denoised force through the threshold.
    ForceRising,
    /// Falling edge of the denoised force through the threshold.
    ForceFalling,
    /// Zero-velocity crossing inside an in-contact segment.
    Zvc,
    /// Placed by a technician's edit (`edit.rs`).
    Edited,
}

/// A candidate boundary (waypoint index) with its source and fate.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Boundary {
    pub index: usize,
    pub time_secs: f64,
    pub source: BoundarySource,
    /// Whether it is a boundary of the final segmentation (false: merged away).
    pub survived: bool,
}

/// Free-space or in-contact.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SegmentLabel {
    FreeSpace,
    InContact,
}

/// A motion phase: waypoints `start..end` (end exclusive).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Segment {
    pub start: usize,
    pub end: usize,
    pub start_secs: f64,
    pub end_secs: f64,
    pub label: SegmentLabel,
    /// Mean of the denoised force norm, N.
    pub mean_force_n: f64,
    /// Path length of the TCP, m.
    pub path_length_m: f64,
    /// Distance from the first to the last position, m.
    pub displacement_m: f64,
    /// Total rotation of the hand along the segment, rad.
    pub rotation_rad: f64,
}

/// The result of segmenting a demonstration, with the data for plots and diagnostics.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Segmentation {
    pub segments: Vec<Segment>,
    /// The hand's withdrawal after it let go at the end: the motion after the last release,
    /// ending in free space — the demonstration's end rather than a phase (a person takes their
    /// hand away from the drawer's handle, which springs back against it on the way; labelled
    /// by its mean force like any segment). Not in `segments`.
    #[serde(default)]
    pub withdrawal: Option<Segment>,
    pub boundaries: Vec<Boundary>,
    /// Time of each waypoint, s.
    pub time_secs: Vec<f64>,
    /// Raw force norm, N.
    pub force_n: Vec<f64>,
    /// TVD-denoised force norm, N.
    pub denoised_force_n: Vec<f64>,
    /// Gripper opening g ∈ [0, 1].
    pub gripper_g: Vec<f64>,
    /// TCP positions, base frame, m.
    pub positions_m: Vec<[f64; 3]>,
    /// TCP speed used for zero-velocity crossings, m/s (rotation scaled by `rotation_length_m`).
    pub speed_m_s: Vec<f64>,
    /// What was wrong with the input and what was done about it.
    pub diagnostics: Vec<String>,
}

/// Segments `demo`. Never panics; problems go into `diagnostics`.
pub fn segment(demo: &Demonstration, params: &SegmentationParams) -> Segmentation {
    let mut out = Segmentation::default();
    let n = demo.waypoints.len();
    if n == 0 {
        out.diagnostics
            .push("the demonstration is empty: no segments".into());
        return out;
    }
    // Inputs, with non-finite values repaired (held from the last finite sample).
    let mut repaired = 0usize;
    let mut last_t = 0.0;
    let mut last_p = [0.0; 3];
    let mut last_f = 0.0;
    let mut last_g = 0.0;
    let mut rotations = Vec::with_capacity(n);
    out.time_secs.reserve_exact(n);
    out.positions_m.reserve_exact(n);
    out.force_n.reserve_exact(n);
    out.gripper_g.reserve_exact(n);
    for (i, w) in demo.waypoints.iter().enumerate() {
        let t = if w.time_secs.is_finite() && (i == 0 || w.time_secs >= last_t) {
            w.time_secs
        } else {
            repaired += 1;
            last_t + 1e-3
        };
        let p = w.base_from_ee.translation.vector;
        let p = if p.iter().all(|x| x.is_finite()) {
            [p.x, p.y, p.z]
        } else {
            repaired += 1;
            last_p
        };
        let f =
            (w.wrench_base[0].powi(2) + w.wrench_base[1].powi(2) + w.wrench_base[2].powi(2)).sqrt();
        let f = if f.is_finite() {
            f
        } else {
            repaired += 1;
            last_f
        };
        let g = if w.gripper_g.is_finite() {
            w.gripper_g
        } else {
            repaired += 1;
            last_g
        };
        let r = w.base_from_ee.rotation;
        let r = if r.coords.iter().all(|x| x.is_finite()) {
            r
        } else {
            *rotations.last().unwrap_or(&r)
        };
        (last_t, last_p, last_f, last_g) = (t, p, f, g);
        out.time_secs.push(t);
        out.positions_m.push(p);
        out.force_n.push(f);
        out.gripper_g.push(g);
        rotations.push(r);
    }
    if repaired > 0 {
        out.diagnostics.push(format!(
            "{repaired} non-finite or out-of-order values were held from the sample before"
        ));
    }
    let duration = out.time_secs[n - 1] - out.time_secs[0];
    let rate_hz = if duration > 0.0 {
        (n - 1) as f64 / duration
    } else {
        1000.0
    };
    out.denoised_force_n = tvd(&out.force_n, params.tvd_lambda_n_s * rate_hz);
    let twist = twist(
        &out.time_secs,
        &out.positions_m,
        &rotations,
        params.rotation_length_m,
        &params.zvc,
    );
    out.speed_m_s = super::zvc::speed(&twist);
    if n < 2 {
        out.diagnostics
            .push("a single waypoint: one segment, nothing to split".into());
    }

    // 1–2. Gripper and force boundaries.
    let mut cands: Vec<(usize, BoundarySource)> = Vec::new();
    let releases = gripper_changes(&out.gripper_g, params.gripper_change);
    for &i in &releases {
        cands.push((i, BoundarySource::Gripper));
    }
    // 6 (first, so that the phases end where it starts). What follows the last release, when
    // the hand ends in free space, is the withdrawal — what it touches on the way is what it
    // let go of, springing back after it.
    let withdrawal_from = withdrawal_start(&out, &releases, params);
    let n_all = n;
    let n = withdrawal_from.unwrap_or(n);
    let (high, low) = (
        params.edge_threshold_n,
        params.edge_threshold_n - params.edge_hysteresis_n.max(0.0),
    );
    let mut in_contact = out.denoised_force_n[0] >= high;
    for i in 1..n {
        let b = out.denoised_force_n[i];
        if !in_contact && b >= high {
            in_contact = true;
            cands.push((i, BoundarySource::ForceRising));
        } else if in_contact && b < low {
            in_contact = false;
            cands.push((i, BoundarySource::ForceFalling));
        }
    }
    cands.retain(|c| c.0 < n);
    cands.sort_by_key(|c| c.0);
    cands.dedup_by_key(|c| c.0);

    // 3–4. Label, and refine in-contact segments at zero-velocity crossings.
    let mut cuts: Vec<(usize, BoundarySource)> = cands.clone();
    let coarse = bounds(n, &cands.iter().map(|c| c.0).collect::<Vec<_>>());
    for (s, e) in coarse {
        let mean = mean(&out.denoised_force_n[s..e]);
        if mean >= params.free_space_mean_force_n {
            for i in zero_velocity_crossings(&twist, s, e, rate_hz, &params.zvc) {
                cuts.push((i, BoundarySource::Zvc));
            }
        }
    }
    cuts.sort_by_key(|c| c.0);
    cuts.dedup_by_key(|c| c.0);

    // 5. Merge segments that move less than min_motion_m into a neighbour.
    let mut kept: Vec<usize> = cuts
        .iter()
        .map(|c| c.0)
        .filter(|i| *i > 0 && *i < n)
        .collect();
    let mut segs = bounds(n, &kept);
    let mut motion: Vec<f64> = segs
        .iter()
        .map(|&(s, e)| motion_m(&out.positions_m, &rotations, s, e, params.rotation_length_m))
        .collect();
    while segs.len() > 1 {
        let Some((worst, m)) = motion
            .iter()
            .copied()
            .enumerate()
            .min_by(|a, b| a.1.total_cmp(&b.1))
        else {
            break;
        };
        if m >= params.min_motion_m {
            break;
        }
        // Merge into the neighbour that moves less (boundary k separates segments k, k + 1).
        let merge_left =
            worst == segs.len() - 1 || (worst > 0 && motion[worst - 1] <= motion[worst + 1]);
        let k = if merge_left { worst - 1 } else { worst };
        kept.remove(k);
        let merged = (segs[k].0, segs[k + 1].1);
        segs.splice(k..=k + 1, [merged]);
        let m = motion_m(
            &out.positions_m,
            &rotations,
            merged.0,
            merged.1,
            params.rotation_length_m,
        );
        motion.splice(k..=k + 1, [m]);
    }
    // 5b. Two free-space segments that only a zero-velocity crossing separates are one
    // free-space phase: a crossing refines contact, and no contact changed between them (a
    // part lifted out of its stand, then carried over, in one grasp).
    loop {
        let segs = bounds(n, &kept);
        let free = |&(s, e): &(usize, usize)| {
            mean(&out.denoised_force_n[s..e]) < params.free_space_mean_force_n
        };
        let joined = (1..segs.len()).find(|&k| {
            let at = segs[k].0;
            free(&segs[k - 1])
                && free(&segs[k])
                && cuts.iter().any(|c| c.0 == at && c.1 == BoundarySource::Zvc)
                && !cuts.iter().any(|c| c.0 == at && c.1 != BoundarySource::Zvc)
        });
        let Some(k) = joined else { break };
        kept.retain(|&i| i != segs[k].0);
    }
    out.boundaries = cuts
        .iter()
        .filter(|c| c.0 > 0 && c.0 < n)
        .map(|&(index, source)| Boundary {
            index,
            time_secs: out.time_secs[index],
            source,
            survived: kept.contains(&index),
        })
        .collect();
    for (s, e) in bounds(n, &kept) {
        let seg = segment_of(&out, &rotations, s, e, params);
        out.segments.push(seg);
    }
    if let Some(s) = withdrawal_from {
        out.boundaries.push(Boundary {
            index: s,
            time_secs: out.time_secs[s],
            source: BoundarySource::Gripper,
            survived: true,
        });
        out.withdrawal = Some(segment_of(&out, &rotations, s, n_all, params));
    }
    out
}

/// The segment of waypoints `[s, e)`, labelled by its mean denoised force.
fn segment_of(
    out: &Segmentation,
    rotations: &[nalgebra::UnitQuaternion<f64>],
    s: usize,
    e: usize,
    params: &SegmentationParams,
) -> Segment {
    let mean_force_n = mean(&out.denoised_force_n[s..e]);
    let label = if mean_force_n < params.free_space_mean_force_n {
        SegmentLabel::FreeSpace
    } else {
        SegmentLabel::InContact
    };
    Segment {
        start: s,
        end: e,
        start_secs: out.time_secs[s],
        end_secs: out.time_secs[e - 1],
        label,
        mean_force_n,
        path_length_m: path_length(&out.positions_m[s..e]),
        displacement_m: dist(&out.positions_m[s], &out.positions_m[e - 1]),
        rotation_rad: rotation_path(&rotations[s..e]),
    }
}

/// Where the withdrawal after the last release starts: the last gripper change (`releases`;
/// none follows, so the gripper stays as it settled), when the gripper opened there by more
/// than `gripper_change`, something came before it, and the hand ends in free space (the
/// denoised force over the last 0.3 s below `free_space_mean_force_n`).
fn withdrawal_start(
    out: &Segmentation,
    releases: &[usize],
    params: &SegmentationParams,
) -> Option<usize> {
    const END_WINDOW_SECS: f64 = 0.3;
    let n = out.time_secs.len();
    let s = *releases.last()?;
    if s == 0 || s >= n {
        return None;
    }
    let g = &out.gripper_g;
    let before = g[..s]
        .iter()
        .rev()
        .take(20)
        .copied()
        .fold(f64::INFINITY, f64::min);
    let opened = g[n - 1] - before > params.gripper_change;
    let t_end = out.time_secs[n - 1];
    let tail: Vec<f64> = (s..n)
        .filter(|&i| out.time_secs[i] >= t_end - END_WINDOW_SECS)
        .map(|i| out.denoised_force_n[i])
        .collect();
    let ends_free = !tail.is_empty() && mean(&tail) < params.free_space_mean_force_n;
    (opened && ends_free).then_some(s)
}

/// Indices where the gripper changed state (grasp or release) by more than `min_change`:
/// where g crossed halfway between the level before and the level it settled at.
fn gripper_changes(g: &[f64], min_change: f64) -> Vec<usize> {
    const SETTLE_WINDOW: usize = 20;
    let n = g.len();
    let mut out = Vec::new();
    let Some(&first) = g.first() else { return out };
    let mut level = first;
    let mut i = 0;
    while i < n {
        if (g[i] - level).abs() <= min_change {
            i += 1;
            continue;
        }
        // Changing: find where it settles.
        let mut j = i;
        while j + SETTLE_WINDOW < n && (g[j + SETTLE_WINDOW] - g[j]).abs() > 0.1 * min_change {
            j += 1;
        }
        let settled = g[(j + SETTLE_WINDOW).min(n - 1)];
        let half = 0.5 * (level + settled);
        let start = i.saturating_sub(1);
        let cross = (start..n)
            .find(|&k| (g[k] - half).signum() == (settled - half).signum())
            .unwrap_or(i);
        out.push(cross.max(1));
        level = settled;
        i = (j + SETTLE_WINDOW).max(i + 1);
    }
    out
}

fn bounds(n: usize, cuts: &[usize]) -> Vec<(usize, usize)> {
    let mut out = Vec::new();
    let mut s = 0;
    for &c in cuts {
        if c > s && c < n {
            out.push((s, c));
            s = c;
        }
    }
    if s < n {
        out.push((s, n));
    }
    out
}

fn mean(x: &[f64]) -> f64 {
    if x.is_empty() {
        0.0
    } else {
        x.iter().sum::<f64>() / x.len() as f64
    }
}

fn dist(a: &[f64; 3], b: &[f64; 3]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
}

fn path_length(p: &[[f64; 3]]) -> f64 {
    p.windows(2).map(|w| dist(&w[0], &w[1])).sum()
}

fn rotation_path(r: &[nalgebra::UnitQuaternion<f64>]) -> f64 {
    r.windows(2)
        .map(|w| crate::geometry::angle_between(&w[0], &w[1]))
        .sum()
}

/// How much a segment moves, for the merge rule: the larger of the TCP's farthest excursion
/// from where the segment starts and the hand's largest rotation from its start times
/// `rotation_length_m` (excursions, not path lengths, so that hand jitter does not count).
fn motion_m(
    p: &[[f64; 3]],
    r: &[nalgebra::UnitQuaternion<f64>],
    s: usize,
    e: usize,
    rot_len: f64,
) -> f64 {
    let reach = p[s..e].iter().map(|x| dist(x, &p[s])).fold(0.0, f64::max);
    // The largest angle is where |⟨q, q_s⟩| is smallest: one acos per segment.
    let min_dot = r[s..e]
        .iter()
        .map(|x| x.coords.dot(&r[s].coords).abs())
        .fold(1.0, f64::min);
    let turn = 2.0 * min_dot.min(1.0).acos();
    reach.max(turn * rot_len)
}
