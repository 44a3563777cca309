//! Total Variation Denoising of a 1-D signal (paper Sec. V-A), by Condat's direct algorithm
//! (L. Condat, "A Direct Algorithm for 1-D Total Variation Denoising", IEEE SPL 2013).
//!
//! Solves `min_x ½ Σ (y_k − x_k)² + λ Σ |x_{k+1} − x_k|` exactly in one pass, O(N) in
//! practice: the output is piecewise constant, with edges where the signal really steps.
//!
//! The algorithm runs along the signal keeping the lowest and highest values (`vmin`, `vmax`)
//! the current segment may still take, and the running sums (`umin`, `umax`) of the dual
//! variable for each; when a bound is violated, the segment up to the last point that fixed
//! that bound (`k−` or `k+`) is emitted at that bound, and the run starts again after it.

/// Denoises `y` with regularisation weight `lambda` (same units as `y`); returns the result.
pub fn tvd(y: &[f64], lambda: f64) -> Vec<f64> {
    let mut x = vec![0.0; y.len()];
    tvd_into(y, lambda, &mut x);
    x
}

/// Denoises `y` into `x` (same length; panics otherwise). Non-finite samples in `y` must be
/// removed or replaced by the caller; `lambda ≤ 0` copies `y`.
pub fn tvd_into(y: &[f64], lambda: f64, x: &mut [f64]) {
    assert_eq!(
        y.len(),
        x.len(),
        "tvd_into: output length must match the input"
    );
    let n = y.len();
    if n == 0 {
        return;
    }
    if n == 1 || lambda <= 0.0 || !lambda.is_finite() {
        x.copy_from_slice(y);
        return;
    }
    let last = n - 1;
    let (mut k, mut k0, mut kminus, mut kplus) = (0usize, 0usize, 0usize, 0usize);
    let mut vmin = y[0] - lambda;
    let mut vmax = y[0] + lambda;
    let mut umin = lambda;
    let mut umax = -lambda;
    loop {
        if k == last {
            if umin < 0.0 {
                // The lower bound cannot reach the end: emit the segment at vmin.
                x[k0..=kminus].fill(vmin);
                kminus += 1;
                k = kminus;
                k0 = kminus;
                kplus = kplus.max(k0);
                vmin = y[k];
                umin = lambda;
                umax = y[k] + lambda - vmax;
                continue;
            } else if umax > 0.0 {
                x[k0..=kplus].fill(vmax);
                kplus += 1;
                k = kplus;
                k0 = kplus;
                kminus = kminus.max(k0);
                vmax = y[k];
                umax = -lambda;
                umin = y[k] - lambda - vmin;
                continue;
            } else {
                let v = vmin + umin / (k - k0 + 1) as f64;
                x[k0..=k].fill(v);
                return;
            }
        }
        let next = y[k + 1];
        if next + umin < vmin - lambda {
            // Negative jump: the segment k0..=k− ends at vmin.
            x[k0..=kminus].fill(vmin);
            kminus += 1;
            k = kminus;
            k0 = kminus;
            kplus = kminus;
            vmin = y[k];
            vmax = y[k] + 2.0 * lambda;
            umin = lambda;
            umax = -lambda;
        } else if next + umax > vmax + lambda {
            // Positive jump: the segment k0..=k+ ends at vmax.
            x[k0..=kplus].fill(vmax);
            kplus += 1;
            k = kplus;
            k0 = kplus;
            kminus = kplus;
            vmin = y[k] - 2.0 * lambda;
            vmax = y[k];
            umin = lambda;
            umax = -lambda;
        } else {
            k += 1;
            umin += y[k] - vmin;
            umax += y[k] - vmax;
            let len = (k - k0 + 1) as f64;
            if umin >= lambda {
                vmin += (umin - lambda) / len;
                umin = lambda;
                kminus = k;
            }
            if umax <= -lambda {
                vmax += (umax + lambda) / len;
                umax = -lambda;
                kplus = k;
            }
        }
    }
}

/// The objective `½ Σ (y − x)² + λ Σ |Δx|` (for tests and diagnostics).
pub fn tv_objective(y: &[f64], x: &[f64], lambda: f64) -> f64 {
    let fit: f64 = y.iter().zip(x).map(|(a, b)| 0.5 * (a - b) * (a - b)).sum();
    let tv: f64 = x.windows(2).map(|w| (w[1] - w[0]).abs()).sum();
    fit + lambda * tv
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A slow reference solver of the same objective: accelerated projected gradient (FISTA)
    /// on the dual `min_{|z| ≤ λ} ½ ‖y − Dᵀz‖²`, with `x = y − Dᵀz`.
    fn reference(y: &[f64], lambda: f64) -> Vec<f64> {
        let n = y.len();
        if n < 2 {
            return y.to_vec();
        }
        let dt = |z: &[f64]| {
            // Dᵀz: (Dᵀz)_k = z_{k−1} − z_k with z_{−1} = z_{n−1} = 0.
            let mut out = vec![0.0; n];
            for k in 0..n {
                let prev = if k > 0 { z[k - 1] } else { 0.0 };
                let cur = if k < n - 1 { z[k] } else { 0.0 };
                out[k] = prev - cur;
            }
            out
        };
        let mut z = vec![0.0; n - 1];
        let mut w = z.clone();
        let mut t = 1.0f64;
        for _ in 0..400_000 {
            let x: Vec<f64> = y.iter().zip(dt(&w)).map(|(a, b)| a - b).collect();
            // Gradient of the dual objective: −D x; step 1/4 (‖D Dᵀ‖ ≤ 4).
            let znew: Vec<f64> = (0..n - 1)
                .map(|k| (w[k] + 0.25 * (x[k + 1] - x[k])).clamp(-lambda, lambda))
                .collect();
            let tnew = 0.5 * (1.0 + (1.0 + 4.0 * t * t).sqrt());
            w = (0..n - 1)
                .map(|k| znew[k] + (t - 1.0) / tnew * (znew[k] - z[k]))
                .collect();
            z = znew;
            t = tnew;
        }
        y.iter().zip(dt(&z)).map(|(a, b)| a - b).collect()
    }

    struct Lcg(u64);
    impl Lcg {
        fn next(&mut self) -> f64 {
            self.0 = self
                .0
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((self.0 >> 11) as f64) / ((1u64 << 53) as f64)
        }
    }

    #[test]
    fn agrees_with_a_slow_reference_solver_on_small_inputs() {
        let mut rng = Lcg(7);
        for case in 0..12 {
            let n = 5 + case * 3;
            let y: Vec<f64> = (0..n)
                .map(|k| if k > n / 2 { 3.0 } else { 0.0 } + 2.0 * rng.next() - 1.0)
                .collect();
            for lambda in [0.05, 0.4, 1.5] {
                let fast = tvd(&y, lambda);
                let slow = reference(&y, lambda);
                let err = fast
                    .iter()
                    .zip(&slow)
                    .map(|(a, b)| (a - b).abs())
                    .fold(0.0, f64::max);
                assert!(
                    err < 1e-6,
                    "n {n} λ {lambda}: max diff {err:e}\n{fast:?}\n{slow:?}"
                );
                assert!(tv_objective(&y, &fast, lambda) <= tv_objective(&y, &slow, lambda) + 1e-9);
            }
        }
    }

    #[test]
    fn never_panics_and_stays_optimal_on_random_signals() {
        let mut rng = Lcg(42);
        for case in 0..3000 {
            let n = 1 + case % 40;
            let y: Vec<f64> = (0..n).map(|_| 10.0 * rng.next() - 5.0).collect();
            let lambda = 3.0 * rng.next();
            let x = tvd(&y, lambda);
            // Optimality (KKT): z = cumulative sum of (y − x) = −u lies in [−λ, λ], equals
            // −λ·sign(Δx) at every edge, and ends at 0.
            let mut z = 0.0;
            for k in 0..n {
                z += y[k] - x[k];
                if k + 1 < n {
                    assert!(
                        z.abs() <= lambda + 1e-9,
                        "case {case}: |z_{k}| = {} > λ = {lambda}",
                        z.abs()
                    );
                    let d = x[k + 1] - x[k];
                    if d.abs() > 1e-9 {
                        assert!(
                            (z + lambda * d.signum()).abs() < 1e-7,
                            "case {case}: edge without a tight dual"
                        );
                    }
                }
            }
            assert!(z.abs() < 1e-7, "case {case}: sum(y − x) = {z}");
        }
    }

    #[test]
    fn keeps_a_clean_step_and_removes_noise() {
        let y: Vec<f64> = (0..200).map(|k| if k < 100 { 0.0 } else { 20.0 }).collect();
        let x = tvd(&y, 1.0);
        // A step of 20 shrinks by 2λ/len per side but stays a single sharp edge.
        assert!(
            (x[99] - 0.01).abs() < 1e-9 && (x[100] - 19.99).abs() < 1e-9,
            "{} {}",
            x[99],
            x[100]
        );
        assert!(tvd(&[], 1.0).is_empty());
        assert_eq!(tvd(&[3.0], 1.0), vec![3.0]);
        assert_eq!(tvd(&[1.0, 2.0], 0.0), vec![1.0, 2.0]);
    }
}
