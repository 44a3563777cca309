//! `studio bench tvd`: our Condat TVD against the `tv1d` crate's on the same signal, and a whole
//! segmentation of a 60 s demonstration.

use std::time::Instant;

use serde::Serialize;

use super::stats::median;

/// Results of the TVD and segmentation benchmark.
#[derive(Debug, Clone, Serialize)]
pub struct TvdBench {
    pub samples: usize,
    /// Our Condat TVD, ns per sample (median of the repetitions).
    pub ours_ns_per_sample: f64,
    /// The `tv1d` crate's `condat` on the same input, ns per sample.
    pub tv1d_ns_per_sample: f64,
    /// ours / tv1d (below 1: ours is faster).
    pub ours_over_tv1d: f64,
    /// Largest difference between the two outputs (both solve the same problem).
    pub max_abs_difference: f64,
    /// Whole segmentation of a 60 s, 1 kHz demonstration, ms (median).
    pub segmentation_60s_ms: f64,
    pub repetitions: usize,
}

/// A noisy piecewise-constant force signal like a demonstration's (seeded).
fn force_signal(samples: usize) -> Vec<f64> {
    let mut noise = lfd::synthetic::Noise::new(17);
    let mut level = 0.0;
    (0..samples)
        .map(|k| {
            if k % 1500 == 0 {
                level = if level > 1.0 {
                    0.0
                } else {
                    5.0 + 15.0 * (noise.gauss().abs() / 3.0).min(1.0)
                };
            }
            level + 0.5 * noise.gauss()
        })
        .collect()
}

/// A 60 s demonstration of free-space and in-contact phases with rests, 1 kHz.
pub fn demonstration_60s() -> lfd::Demonstration {
    use lfd::synthetic::phase;
    let mut phases = Vec::new();
    for k in 0..10 {
        let s = if k % 2 == 0 { 1.0 } else { -1.0 };
        phases.push(phase(1.5, [0.05 * s, 0.03, -0.02 * s], 0.0, 0.0, 1.0));
        phases.push(phase(1.0, [0.0, 0.0, -0.02], 0.0, 12.0, 1.0));
        phases.push(phase(0.3, [0.0; 3], 0.0, 12.0, 1.0));
        phases.push(phase(1.5, [0.0; 3], 0.8 * s, 14.0, 1.0));
        phases.push(phase(
            1.0,
            [0.0, 0.0, 0.04],
            0.0,
            0.0,
            if k % 3 == 0 { 0.0 } else { 1.0 },
        ));
        phases.push(phase(0.7, [0.0; 3], 0.0, 0.0, 1.0));
    }
    lfd::synthetic::demonstration(&phases, 1000.0, 0.6, 5)
}

/// Runs the TVD benchmark on `samples` samples, `repetitions` interleaved times each.
pub fn tvd(samples: usize, repetitions: usize) -> TvdBench {
    let y = force_signal(samples);
    let lambda = lfd::SegmentationParams::default().tvd_lambda_n_s * 1000.0;
    let (mut ours, mut theirs, mut seg) = (Vec::new(), Vec::new(), Vec::new());
    let mut x = vec![0.0; samples];
    let mut max_diff = 0.0f64;
    let demo = demonstration_60s();
    let params = lfd::SegmentationParams::default();
    for _ in 0..repetitions.max(1) {
        let t0 = Instant::now();
        lfd::segmentation::tvd_into(&y, lambda, &mut x);
        ours.push(t0.elapsed().as_nanos() as f64 / samples as f64);
        let t0 = Instant::now();
        let other = tv1d::condat(&y, lambda);
        theirs.push(t0.elapsed().as_nanos() as f64 / samples as f64);
        max_diff = x
            .iter()
            .zip(&other)
            .map(|(a, b)| (a - b).abs())
            .fold(max_diff, f64::max);
        let t0 = Instant::now();
        let s = lfd::segment(&demo, &params);
        seg.push(t0.elapsed().as_secs_f64() * 1e3);
        std::hint::black_box(s);
    }
    let ours_ns = median(ours);
    let tv1d_ns = median(theirs);
    TvdBench {
        samples,
        ours_ns_per_sample: ours_ns,
        tv1d_ns_per_sample: tv1d_ns,
        ours_over_tv1d: ours_ns / tv1d_ns,
        max_abs_difference: max_diff,
        segmentation_60s_ms: median(seg),
        repetitions: repetitions.max(1),
    }
}
