//! Zero-velocity crossings of the end-effector velocity (paper Sec. V-A): the points where the
//! translational or the rotational velocity of the end-effector comes to zero after a motion —
//! the discontinuities in end-effector velocity that mark a change of constraint inside an
//! in-contact segment (a push that stops on a pin, a turn that stops when the part drops).
//!
//! The twist is `[v; ρω]` (base frame, m/s, with rotation scaled by ρ m/rad), from finite
//! differences smoothed over a short window. Each channel (|v| and |ρω|) that falls from
//! moving (above `moving_m_s`) to rest (below `rest_m_s`) after covering `min_motion_m` makes
//! a crossing; crossings closer than `min_separation_secs` are one.

use nalgebra::UnitQuaternion;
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
    /// A rest counts only after a motion of at least this much in that channel, m (rotation
    /// as ρ·angle): wobble and side motions dragged along by the main one do not.
    pub min_motion_m: f64,
    /// Crossings closer than this are merged into the first, s.
    pub min_separation_secs: f64,
}

impl Default for ZvcParams {
    fn default() -> Self {
        ZvcParams {
            smoothing_secs: 0.03,
            moving_m_s: 0.008,
            rest_m_s: 0.0025,
            min_motion_m: 0.02,
            min_separation_secs: 0.2,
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
/// at least `min_separation_secs` from either end.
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
    // Two channels: the translational speed |v| and the rotational speed |ρω|. Signed
    // components would also cross zero in the middle of a turn whose axis misses the TCP.
    let channel = |x: &[f64; 6], c: usize| {
        let k = 3 * c;
        (x[k] * x[k] + x[k + 1] * x[k + 1] + x[k + 2] * x[k + 2]).sqrt()
    };
    let mut out = Vec::new();
    let dt = 1.0 / rate_hz.max(1e-9);
    for c in 0..2 {
        let mut active = false;
        let mut moved = 0.0;
        for (i, x) in twist[start..end].iter().enumerate() {
            let v = channel(x, c);
            if active {
                moved += v * dt;
            }
            if !active && v > params.moving_m_s {
                active = true;
                moved = 0.0;
            } else if active && v < params.rest_m_s {
                active = false;
                if moved >= params.min_motion_m {
                    out.push(start + i);
                }
            }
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
