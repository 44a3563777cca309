//! Zero-velocity crossings of the end-effector velocity (paper Sec. V-A): where the hand comes
//! to rest between two motions — the discontinuities in end-effector velocity that mark a
//! change of constraint inside an in-contact segment.
//!
//! The speed combines translation and rotation (`|v| + ρ|ω|`, ρ in m/rad), smoothed over a
//! short window; a crossing is the slowest point of each interval where the speed stays below
//! `threshold_fraction` of the segment's peak speed (and below `max_threshold_m_s`), between
//! two stretches of motion.

use nalgebra::UnitQuaternion;
use serde::{Deserialize, Serialize};

/// Parameters of zero-velocity crossing detection.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ZvcParams {
    /// Half-width of the moving-average window on the speed, s.
    pub smoothing_secs: f64,
    /// "At rest" below this fraction of the segment's peak speed.
    pub threshold_fraction: f64,
    /// …and below this absolute speed, m/s.
    pub max_threshold_m_s: f64,
    /// Rest intervals shorter than this are ignored, s.
    pub min_rest_secs: f64,
}

impl Default for ZvcParams {
    fn default() -> Self {
        ZvcParams {
            smoothing_secs: 0.02,
            threshold_fraction: 0.1,
            max_threshold_m_s: 0.004,
            min_rest_secs: 0.05,
        }
    }
}

/// Smoothed speed `|v| + ρ|ω|` of the TCP at each waypoint, m/s.
pub fn speed(
    t: &[f64],
    p: &[[f64; 3]],
    r: &[UnitQuaternion<f64>],
    rotation_length_m: f64,
    params: &ZvcParams,
) -> Vec<f64> {
    let n = t.len().min(p.len()).min(r.len());
    if n < 2 {
        return vec![0.0; n];
    }
    let mut raw = vec![0.0; n];
    for i in 1..n {
        let dt = (t[i] - t[i - 1]).max(1e-6);
        let dp = ((p[i][0] - p[i - 1][0]).powi(2)
            + (p[i][1] - p[i - 1][1]).powi(2)
            + (p[i][2] - p[i - 1][2]).powi(2))
        .sqrt();
        raw[i] = (dp + rotation_length_m * angle_between(&r[i - 1], &r[i])) / dt;
    }
    raw[0] = raw[1];
    let dt_mean = (t[n - 1] - t[0]) / (n - 1) as f64;
    let half = if dt_mean > 0.0 {
        (params.smoothing_secs / dt_mean).round() as usize
    } else {
        0
    };
    moving_average(&raw, half)
}

/// Angle between two orientations, rad; the small-angle form `2·sqrt(1 − d²)` (error below
/// 1e-6 relative under 0.03 rad) avoids a transcendental call per waypoint.
pub fn angle_between(a: &UnitQuaternion<f64>, b: &UnitQuaternion<f64>) -> f64 {
    let d = a.coords.dot(&b.coords).abs().min(1.0);
    if d > 0.9999 {
        2.0 * (1.0 - d * d).sqrt()
    } else {
        2.0 * d.acos()
    }
}

fn moving_average(x: &[f64], half: usize) -> Vec<f64> {
    if half == 0 {
        return x.to_vec();
    }
    let n = x.len();
    let mut prefix = vec![0.0; n + 1];
    for i in 0..n {
        prefix[i + 1] = prefix[i] + x[i];
    }
    (0..n)
        .map(|i| {
            let a = i.saturating_sub(half);
            let b = (i + half + 1).min(n);
            (prefix[b] - prefix[a]) / (b - a) as f64
        })
        .collect()
}

/// Zero-velocity crossings inside `start..end`: the slowest index of every rest interval that
/// has motion on both sides and lasts at least `min_rest_secs` (`rate_hz`: samples per s).
pub fn zero_velocity_crossings(
    speed: &[f64],
    start: usize,
    end: usize,
    rate_hz: f64,
    params: &ZvcParams,
) -> Vec<usize> {
    let end = end.min(speed.len());
    if end <= start + 2 {
        return Vec::new();
    }
    let seg = &speed[start..end];
    let peak = seg.iter().copied().fold(0.0, f64::max);
    if peak <= 0.0 {
        return Vec::new();
    }
    let threshold = (params.threshold_fraction * peak).min(params.max_threshold_m_s);
    let mut out = Vec::new();
    let mut moved_before = false;
    let mut rest: Option<usize> = None;
    for (i, &v) in seg.iter().enumerate() {
        if v < threshold {
            if rest.is_none() {
                rest = Some(i);
            }
        } else {
            if let Some(r0) = rest.take()
                && moved_before
            {
                let slowest = (r0..i)
                    .min_by(|a, b| seg[*a].total_cmp(&seg[*b]))
                    .unwrap_or(r0);
                out.push((start + slowest, i - r0));
            }
            moved_before = true;
        }
    }
    let min_rest = (params.min_rest_secs * rate_hz).round() as usize;
    out.into_iter()
        .filter(|(_, len)| *len >= min_rest)
        .map(|(i, _)| i)
        .collect()
}
