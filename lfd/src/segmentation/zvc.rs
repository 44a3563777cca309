//! Zero-velocity crossings of the end-effector velocity (paper Sec. V-A): the points where a
//! motion of the end-effector ends — the discontinuities in end-effector velocity that mark a
//! change of constraint inside an in-contact segment (a push that stops on a pin, a slide that
//! turns into a drop when the part falls into a hole, a turn that stops when the part drops).
//!
//! The twist is `[v; ρω]` (base frame, m/s, with rotation scaled by ρ m/rad), from finite
//! differences smoothed over a short window, in two channels: translation and rotation.
//!
//! **The rule.** The paper's crossings are zero crossings of the velocity's components: the
//! velocity along the direction the hand was moving comes to zero. People do not rest between
//! phases — a slide runs straight into the drop, a turn into the next push — so "the speed came
//! to rest" misses most boundaries of a natural demonstration: the speed never comes to rest
//! when one motion hands over to the next. So each channel follows the direction of its current
//! motion (`d`, the velocity averaged over `direction_secs`), and a motion ends — a crossing —
//! when
//!
//! - its velocity along `d` falls below `rest_m_s`, or below `stop_fraction` of the motion's
//!   peak (the component crossed zero: the hand stopped, or reversed; a turn that slows to a
//!   creep while the hand catches up with the person's pull has ended too), or
//! - the hand, still moving, moves more than `turn_deg` away from `d` (the component along the
//!   old direction crossed zero while another took over: the slide became a drop),
//!
//! after covering at least `min_motion_m` along `d` and at least `dragged_ratio` of what the
//! other channel covered meanwhile (wobble does not count, nor the TCP carried on an arc by a
//! turn about a point off it). A stop's crossing sits where the speed bottoms out within `settle_secs` of it: the
//! zero of the velocity, not the moment it was first slow. Averaging the direction over `direction_secs` lets a curved path (a door's arc) bend
//! it without a crossing; an abrupt change leaves the lagging `d` far behind at once.
//!
//! **Hesitations are not boundaries.** A person slowing almost to a stop and going on the same
//! way makes the first kind of crossing without a change of constraint. So a crossing is only
//! kept once the next motion in its channel starts: if that motion goes the same way (within
//! `same_direction_deg`) and the other channel stayed within `other_still_m` meanwhile, it was
//! a hesitation and the motion goes on as one. Motion the same way below `resume_fraction` of the
//! stopped motion's peak is a creep, not a new motion. A push down that stops on a ledge, a turn, and a push down again
//! keeps its crossings: the turn moved in between.
//!
//! Crossings closer than `min_separation_secs` are one.

use nalgebra::{UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};

/// Parameters of zero-velocity crossing detection. Speeds are of the TCP, m/s, rotation
/// counted as ρ|ω|.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ZvcParams {
    /// Half-width of the moving-average window on the velocity, s.
    pub smoothing_secs: f64,
    /// A channel is moving above this speed…
    pub moving_m_s: f64,
    /// …and has come to rest below this one (above hand tremor).
    pub rest_m_s: f64,
    /// A crossing counts only after a motion of at least this much along its direction, m
    /// (rotation as ρ·angle): wobble does not. Shorter than the 2 cm merge rule, so that a short
    /// motion after a long one (a part pushed across the bore after it dropped) becomes a short
    /// segment the merge rule joins to its neighbour, not the start of the next phase.
    pub min_motion_m: f64,
    /// Crossings closer than this are merged into the first, s.
    pub min_separation_secs: f64,
    /// Time constant over which a channel's motion direction follows its velocity, s.
    pub direction_secs: f64,
    /// A motion that turns further than this from its direction has ended, degrees.
    pub turn_deg: f64,
    /// A motion that resumes within this of the direction it stopped in, with the other
    /// channel still, was a hesitation, degrees.
    pub same_direction_deg: f64,
    /// A motion has stopped when its speed falls below this fraction of its peak (or below
    /// `rest_m_s`): a turn that slows to a creep as the hand catches up with the person has
    /// ended.
    pub stop_fraction: f64,
    /// After a stop, motion in the same direction starts a motion again only above this
    /// fraction of the stopped motion's peak (a creep on is not a new motion; going on at speed
    /// is, and is then checked for a hesitation).
    pub resume_fraction: f64,
    /// How long after a stop the crossing may move on to where the speed bottoms out, s (a
    /// motion's last deceleration; not a creep that goes on until the next phase).
    pub settle_secs: f64,
    /// The other channel counts as still (for a hesitation) while it stays within this of
    /// where it was, m (rotation as ρ·angle): a turn about a point off the TCP carries the TCP
    /// a centimetre along, and that is not a motion of its own.
    pub other_still_m: f64,
    /// A motion counts only if it went at least this fraction of what the other channel went
    /// meanwhile: less, and it was dragged along by the other (a turn carrying the TCP).
    pub dragged_ratio: f64,
}

impl Default for ZvcParams {
    fn default() -> Self {
        ZvcParams {
            smoothing_secs: 0.03,
            moving_m_s: 0.008,
            rest_m_s: 0.0025,
            min_motion_m: 0.01,
            min_separation_secs: 0.2,
            direction_secs: 0.15,
            turn_deg: 60.0,
            same_direction_deg: 30.0,
            stop_fraction: 0.25,
            resume_fraction: 0.5,
            settle_secs: 0.1,
            other_still_m: 0.02,
            dragged_ratio: 0.5,
        }
    }
}

/// Smoothed twist `[vx vy vz ρωx ρωy ρωz]` at each waypoint, base frame, m/s.
pub fn twist(
    t: &[f64],
    p: &[[f64; 3]],
    r: &[UnitQuaternion<f64>],
    rotation_length_m: f64,
    params: &ZvcParams,
) -> Vec<[f64; 6]> {
    let n = t.len().min(p.len()).min(r.len());
    if n < 2 {
        return vec![[0.0; 6]; n];
    }
    // The raw finite-difference twist, then a centred moving average over it.
    let raw = |i: usize| -> [f64; 6] {
        let i = i.max(1);
        let dt = (t[i] - t[i - 1]).max(1e-6);
        // Rotation vector of the step: 2·vec(q) for the small angles between waypoints (exact
        // to O(θ³), and no transcendental call per waypoint).
        let q = (r[i] * r[i - 1].inverse()).into_inner();
        let k = if q.w < 0.0 { -2.0 } else { 2.0 } * rotation_length_m / dt;
        [
            (p[i][0] - p[i - 1][0]) / dt,
            (p[i][1] - p[i - 1][1]) / dt,
            (p[i][2] - p[i - 1][2]) / dt,
            q.i * k,
            q.j * k,
            q.k * k,
        ]
    };
    let dt_mean = (t[n - 1] - t[0]) / (n - 1) as f64;
    let half = if dt_mean > 0.0 {
        (params.smoothing_secs / dt_mean).round() as usize
    } else {
        0
    };
    // Running window sum over [a, b): each raw sample is computed when it enters and again
    // when it leaves, so no intermediate array is needed.
    let mut sum = [0.0; 6];
    let (mut a, mut b) = (0usize, 0usize);
    (0..n)
        .map(|i| {
            let (na, nb) = (i.saturating_sub(half), (i + half + 1).min(n));
            while b < nb {
                let x = raw(b);
                for c in 0..6 {
                    sum[c] += x[c];
                }
                b += 1;
            }
            while a < na {
                let x = raw(a);
                for c in 0..6 {
                    sum[c] -= x[c];
                }
                a += 1;
            }
            let len = (b - a) as f64;
            sum.map(|v| v / len)
        })
        .collect()
}

/// Speed `|v| + |ρω|` of a twist, m/s (for plots).
pub fn speed(twist: &[[f64; 6]]) -> Vec<f64> {
    twist
        .iter()
        .map(|x| {
            (x[0] * x[0] + x[1] * x[1] + x[2] * x[2]).sqrt()
                + (x[3] * x[3] + x[4] * x[4] + x[5] * x[5]).sqrt()
        })
        .collect()
}

/// Zero-velocity crossings inside `start..end` (waypoint indices; `rate_hz` samples per s),
/// at least `min_separation_secs` from either end (the rule: the module doc).
pub fn zero_velocity_crossings(
    twist: &[[f64; 6]],
    start: usize,
    end: usize,
    rate_hz: f64,
    params: &ZvcParams,
) -> Vec<usize> {
    let end = end.min(twist.len());
    if end <= start + 2 {
        return Vec::new();
    }
    let dt = 1.0 / rate_hz.max(1e-9);
    let channel = |x: &[f64; 6], c: usize| Vector3::new(x[3 * c], x[3 * c + 1], x[3 * c + 2]);
    let cos_turn = params.turn_deg.to_radians().cos();
    let cos_same = params.same_direction_deg.to_radians().cos();
    let a = (dt / params.direction_secs.max(dt)).min(1.0);
    let mut out = Vec::new();
    for c in 0..2 {
        let other = 1 - c;
        // The motion in progress: its averaged velocity, how far it went along it, its peak
        // speed along it.
        let mut motion: Option<Motion> = None;
        // A motion that ended at waypoint k (relative), not yet confirmed by the next one.
        let mut pending: Option<(usize, Motion)> = None;
        // While the speed keeps falling after a stop (for at most `settle_secs`), the crossing
        // moves with it to where the motion came closest to rest: the zero of the velocity,
        // not where it was first slow.
        let mut settling: Option<(f64, usize)> = None;
        for (k, x) in twist[start..end].iter().enumerate() {
            let v = channel(x, c);
            let speed = v.norm();
            if let (Some((last, from)), Some((at, _))) = (settling, pending.as_mut()) {
                if speed < last && (k - from) as f64 * dt <= params.settle_secs {
                    *at = k;
                    settling = Some((speed, from));
                } else {
                    settling = None;
                }
            }
            match motion {
                None => {
                    if speed <= params.moving_m_s {
                        continue;
                    }
                    let Some((at, m)) = pending else {
                        motion = Some(Motion::from(v));
                        continue;
                    };
                    let d = m.direction();
                    let same = v.dot(&d) > cos_same * speed;
                    if same && speed <= params.resume_fraction * m.peak {
                        // Creeping on the way it went: still stopped.
                        continue;
                    }
                    pending = None;
                    settling = None;
                    let other_still =
                        excursion(twist, start, other, at, k, dt) < params.other_still_m;
                    if same && other_still {
                        // A hesitation: the motion goes on.
                        motion = Some(m);
                    } else {
                        out.push(start + at);
                        motion = Some(Motion::from(v));
                    }
                }
                Some(mut m) => {
                    let d = m.direction();
                    let along = v.dot(&d);
                    m.moved += along.max(0.0) * dt;
                    m.other_path += channel(x, other).norm() * dt;
                    m.peak = m.peak.max(along);
                    let stopped = along < params.rest_m_s.max(params.stop_fraction * m.peak);
                    let turned = speed > params.moving_m_s && along < cos_turn * speed;
                    if stopped || turned {
                        // A motion dragged along by the other channel's (the TCP carried on an
                        // arc by a turn about a point off it) is not a phase of its own.
                        let counts = m.moved >= params.min_motion_m
                            && m.moved >= params.dragged_ratio * m.other_path;
                        if turned && !stopped {
                            // A turn hands over to the next motion at once.
                            if counts {
                                out.push(start + k);
                            }
                            motion = Some(Motion::from(v));
                        } else {
                            if counts {
                                pending = Some((k, m));
                                settling = Some((speed, k));
                            }
                            motion = None;
                        }
                    } else {
                        // The direction, not the velocity, is averaged: a fast motion taking
                        // over from a slow one must not swing it round at once.
                        m.avg += (v / speed.max(1e-12) - m.avg) * a;
                        motion = Some(m);
                    }
                }
            }
        }
        if let Some((at, _)) = pending {
            out.push(start + at);
        }
    }
    out.sort_unstable();
    let min_sep = (params.min_separation_secs * rate_hz).round() as usize;
    let mut merged: Vec<usize> = Vec::new();
    // A crossing next to the segment's own ends is that boundary again: skip it.
    for i in out
        .into_iter()
        .filter(|&i| i >= start + min_sep && i + min_sep <= end)
    {
        if merged.last().is_none_or(|&l| i >= l + min_sep) {
            merged.push(i);
        }
    }
    merged
}

/// A motion in one channel: its averaged direction, how far it went along it, its peak speed
/// along it.
#[derive(Debug, Clone, Copy)]
struct Motion {
    avg: Vector3<f64>,
    moved: f64,
    peak: f64,
    /// The other channel's path meanwhile, m.
    other_path: f64,
}

impl Motion {
    fn from(v: Vector3<f64>) -> Self {
        Motion {
            avg: v.try_normalize(1e-12).unwrap_or_else(Vector3::zeros),
            moved: 0.0,
            peak: v.norm(),
            other_path: 0.0,
        }
    }

    fn direction(&self) -> Vector3<f64> {
        self.avg.try_normalize(1e-12).unwrap_or_else(Vector3::zeros)
    }
}

/// How far channel `c` got from where it was at waypoint `start + from`, at most, up to
/// `start + to` (relative indices), m.
fn excursion(twist: &[[f64; 6]], start: usize, c: usize, from: usize, to: usize, dt: f64) -> f64 {
    let mut p = Vector3::zeros();
    let mut far: f64 = 0.0;
    for x in &twist[start + from..start + to] {
        p += Vector3::new(x[3 * c], x[3 * c + 1], x[3 * c + 2]) * dt;
        far = far.max(p.norm());
    }
    far
}
