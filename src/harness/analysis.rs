//! Error measures and observed convergence orders (SCHEME.md §7).
//!
//! * [`weighted_norms`]: volume-weighted L1, L2 and L∞ norms of a per-particle
//!   error, `‖e‖₂ = sqrt(Σ V_i e_i² / Σ V_i)` — the discrete form of the
//!   `sqrt(1/Ω ∫ e² dΩ)` in eq. 17 of Nogueira et al. 2016.
//! * [`observed_order`]: the pairwise order of eq. 18 of the paper, generalised
//!   from `D = 2` to any dimension.
//! * [`lsq_order`]: the least-squares slope of `log E` against
//!   `log N^(−1/D)` over a whole sweep, with a Student-t 95 % confidence
//!   interval, so that a convergence table carries an uncertainty and not only
//!   a sequence of noisy pairwise rates.
//! * [`fmt_opt`], [`fmt_sci`]: table formatting that prints "n/a" instead of
//!   `NaN` for an undefined rate.
//!
//! Nothing here silently drops a point: an undefined quantity is `None` (or an
//! `Err` naming the offending argument), never a `NaN`.

use serde::{Deserialize, Serialize};
use statrs::distribution::{ContinuousCDF, StudentsT};

/// The three volume-weighted norms of a per-particle error (SCHEME.md §7).
///
/// With particle volumes `V_i` and errors `e_i`:
/// `l1 = Σ V_i |e_i| / Σ V_i`, `l2 = sqrt(Σ V_i e_i² / Σ V_i)`,
/// `linf = max_i |e_i|`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Norms {
    /// Volume-weighted mean absolute error, `Σ V|e| / ΣV`.
    pub l1: f64,
    /// Volume-weighted root-mean-square error, `sqrt(Σ V e² / ΣV)`.
    pub l2: f64,
    /// Largest absolute error over all entries (weights play no part).
    pub linf: f64,
}

/// Volume-weighted L1, L2 and L∞ norms of `errors` (SCHEME.md §7; the discrete
/// form of the integral norm of eq. 17 of Nogueira et al. 2016).
///
/// `weights` are the particle volumes `V_i`; only their ratios matter, so any
/// common scale factor gives the same norms. `linf` is the maximum of `|e_i|`
/// over every entry, including entries of zero weight.
///
/// # Errors
/// * `errors` and `weights` of different lengths, or empty;
/// * any `errors[i]` not finite;
/// * any `weights[i]` not finite or negative;
/// * a total weight `Σ V_i` that is not strictly positive (all zero).
pub fn weighted_norms(errors: &[f64], weights: &[f64]) -> Result<Norms, String> {
    if errors.len() != weights.len() {
        return Err(format!(
            "weighted_norms: errors (len {}) and weights (len {}) must have the same length",
            errors.len(),
            weights.len()
        ));
    }
    if errors.is_empty() {
        return Err("weighted_norms: errors and weights must not be empty".to_string());
    }
    let mut total_weight = 0.0;
    let mut sum_abs = 0.0;
    let mut sum_sq = 0.0;
    let mut max_abs: f64 = 0.0;
    for (i, (&e, &v)) in errors.iter().zip(weights).enumerate() {
        if !e.is_finite() {
            return Err(format!("weighted_norms: errors[{i}] = {e} must be finite"));
        }
        if !v.is_finite() || v < 0.0 {
            return Err(format!(
                "weighted_norms: weights[{i}] = {v} must be finite and >= 0"
            ));
        }
        total_weight += v;
        sum_abs += v * e.abs();
        sum_sq += v * e * e;
        max_abs = max_abs.max(e.abs());
    }
    if !(total_weight > 0.0 && total_weight.is_finite()) {
        return Err(format!(
            "weighted_norms: total weight sum(weights) = {total_weight} must be finite and > 0"
        ));
    }
    Ok(Norms {
        l1: sum_abs / total_weight,
        l2: (sum_sq / total_weight).sqrt(),
        linf: max_abs,
    })
}

/// Observed order of convergence between two resolutions, eq. 18 of
/// Nogueira et al. 2016 generalised to dimension `dim`:
/// `O = log(E₁/E₂) / log((N₂/N₁)^(1/D))`.
///
/// `n1`, `n2` are particle counts (so `h ∝ N^(−1/D)`), `e1`, `e2` the
/// corresponding errors. Returns `None` — printed "n/a" in tables — when the
/// order is undefined: any input non-finite or `≤ 0` (a zero error has no
/// logarithm), `dim == 0`, or `n1 == n2`.
pub fn observed_order(e1: f64, e2: f64, n1: f64, n2: f64, dim: usize) -> Option<f64> {
    let positive = |x: f64| x.is_finite() && x > 0.0;
    if !(positive(e1) && positive(e2) && positive(n1) && positive(n2)) || dim == 0 || n1 == n2 {
        return None;
    }
    let order = (e1 / e2).ln() / ((n2 / n1).ln() / dim as f64);
    order.is_finite().then_some(order)
}

/// Pairwise orders (eq. 18) along a resolution sweep: entry `k` is
/// [`observed_order`] between points `k − 1` and `k`; entry 0 is `None`, so
/// the result lines up with the rows of a convergence table.
///
/// # Errors
/// `ns` and `errors` of different lengths.
pub fn pairwise_orders(ns: &[f64], errors: &[f64], dim: usize) -> Result<Vec<Option<f64>>, String> {
    if ns.len() != errors.len() {
        return Err(format!(
            "pairwise_orders: ns (len {}) and errors (len {}) must have the same length",
            ns.len(),
            errors.len()
        ));
    }
    Ok((0..ns.len())
        .map(|k| {
            (k > 0)
                .then(|| observed_order(errors[k - 1], errors[k], ns[k - 1], ns[k], dim))
                .flatten()
        })
        .collect())
}

/// Least-squares convergence order over a sweep, with its uncertainty
/// (SCHEME.md §7). See [`lsq_order`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct LsqOrder {
    /// Fitted order `p`: slope of `ln E` against `ln h`, `h = N^(−1/D)`.
    pub order: f64,
    /// Fitted `ln C` in `E ≈ C h^p` (the value of `ln E` at `h = 1`).
    pub intercept: f64,
    /// Standard error of `order`; `None` with only two points (no residual
    /// degree of freedom).
    pub std_error: Option<f64>,
    /// 95 % confidence interval `order ± t₀.₉₇₅(points − 2) · std_error`
    /// (Student's t); `None` with only two points.
    pub ci95: Option<(f64, f64)>,
    /// Number of points fitted (all of them: none are skipped).
    pub points: usize,
    /// Coefficient of determination `1 − SS_res/SS_tot`; `None` when all
    /// errors are equal (`SS_tot = 0`), where it is undefined.
    pub r_squared: Option<f64>,
}

/// Least-squares order of convergence over a sweep (SCHEME.md §7): ordinary
/// least squares of `y = ln E` on `x = ln N^(−1/D) = −ln(N)/D`, i.e. the fit
/// `E ≈ C h^p`; the slope is the order `p`.
///
/// The 95 % confidence interval of the slope is the textbook one (e.g.
/// Montgomery & Runger, *Applied Statistics and Probability for Engineers*,
/// §11-5.1): `p ± t₀.₉₇₅(n−2) · sqrt(s² / S_xx)` with
/// `s² = SS_res / (n − 2)`, Student's t from `statrs`. With exactly two points
/// there is no residual degree of freedom and the interval is `None`.
///
/// Returns `None` — the whole fit is refused, no point is skipped silently —
/// when `ns` and `errors` differ in length, there are fewer than 2 points,
/// `dim == 0`, any `N` or error is non-finite or `≤ 0` (a zero error means the
/// order is undefined, not infinite), or all `N` are equal.
pub fn lsq_order(ns: &[f64], errors: &[f64], dim: usize) -> Option<LsqOrder> {
    let n = ns.len();
    let positive = |x: &f64| x.is_finite() && *x > 0.0;
    if n != errors.len() || n < 2 || dim == 0 {
        return None;
    }
    if !ns.iter().all(positive) || !errors.iter().all(positive) {
        return None;
    }
    let xs: Vec<f64> = ns.iter().map(|&nn| -nn.ln() / dim as f64).collect();
    let ys: Vec<f64> = errors.iter().map(|e| e.ln()).collect();
    let nf = n as f64;
    let x_mean = xs.iter().sum::<f64>() / nf;
    let y_mean = ys.iter().sum::<f64>() / nf;
    // Centred sums (two-pass) rather than raw moments: ln N is far from zero and
    // the raw form would cancel catastrophically.
    let (mut sxx, mut sxy, mut syy) = (0.0, 0.0, 0.0);
    for (&x, &y) in xs.iter().zip(&ys) {
        let (dx, dy) = (x - x_mean, y - y_mean);
        sxx += dx * dx;
        sxy += dx * dy;
        syy += dy * dy;
    }
    if sxx <= 0.0 || !sxx.is_finite() {
        return None;
    }
    let order = sxy / sxx;
    let intercept = y_mean - order * x_mean;
    // Residuals computed directly, so that exact power-law data gives
    // SS_res at round-off level instead of a cancellation of S_yy − b·S_xy.
    let ss_res: f64 = xs
        .iter()
        .zip(&ys)
        .map(|(&x, &y)| {
            let r = y - (intercept + order * x);
            r * r
        })
        .sum();
    let dof = n - 2;
    let (std_error, ci95) = if dof >= 1 {
        let se = (ss_res / dof as f64 / sxx).sqrt();
        let ci = StudentsT::new(0.0, 1.0, dof as f64)
            .ok()
            .map(|t| t.inverse_cdf(0.975))
            .filter(|t| t.is_finite())
            .map(|t| (order - t * se, order + t * se));
        (Some(se), ci)
    } else {
        (None, None)
    };
    let r_squared = (syy > 0.0).then(|| 1.0 - ss_res / syy);
    Some(LsqOrder {
        order,
        intercept,
        std_error,
        ci95,
        points: n,
        r_squared,
    })
}

/// Fixed-point formatting with `digits` decimals for a table cell; "n/a" for
/// `None` or a non-finite value (STYLE.md: "n/a" instead of NaN).
pub fn fmt_opt(x: Option<f64>, digits: usize) -> String {
    match x {
        Some(v) if v.is_finite() => format!("{v:.digits$}"),
        _ => "n/a".to_string(),
    }
}

/// Scientific formatting with `digits` decimals in the mantissa, e.g.
/// `fmt_sci(8.54e-7, 2) == "8.54e-7"`; "n/a" for a non-finite value.
pub fn fmt_sci(x: f64, digits: usize) -> String {
    if x.is_finite() {
        format!("{x:.digits$e}")
    } else {
        "n/a".to_string()
    }
}

/// Median of a sample (mean of the two middle values for an even count; NaN
/// for an empty one). Used for repeated wall-time measurements.
pub fn median(v: &[f64]) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    let m = s.len() / 2;
    if s.len() % 2 == 1 {
        s[m]
    } else {
        0.5 * (s[m - 1] + s[m])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn median_of_odd_and_even() {
        assert_eq!(median(&[3.0, 1.0, 2.0]), 2.0);
        assert_eq!(median(&[4.0, 1.0, 2.0, 3.0]), 2.5);
        assert!(median(&[]).is_nan());
    }

    fn close(a: f64, b: f64, tol: f64) -> bool {
        (a - b).abs() <= tol
    }

    #[test]
    fn norms_of_a_known_vector() {
        // e = (1, −2, 3), V = (1, 1, 2): ΣV = 4.
        let n = weighted_norms(&[1.0, -2.0, 3.0], &[1.0, 1.0, 2.0]).unwrap();
        assert!(close(n.l1, 9.0 / 4.0, 1e-15), "{n:?}");
        assert!(close(n.l2, (23.0f64 / 4.0).sqrt(), 1e-15), "{n:?}");
        assert_eq!(n.linf, 3.0);
    }

    #[test]
    fn norms_are_invariant_under_weight_scaling() {
        let e = [0.3, -1.7, 2.2, 0.05, -0.4];
        let v = [0.9, 1.1, 0.5, 2.0, 1.3];
        let a = weighted_norms(&e, &v).unwrap();
        let v_small: Vec<f64> = v.iter().map(|x| x * 1e-9).collect();
        let b = weighted_norms(&e, &v_small).unwrap();
        assert!(close(a.l1, b.l1, 1e-14 * a.l1));
        assert!(close(a.l2, b.l2, 1e-14 * a.l2));
        assert_eq!(a.linf, b.linf);
    }

    #[test]
    fn uniform_weights_give_plain_means() {
        let e = [3.0, -4.0];
        let n = weighted_norms(&e, &[0.25, 0.25]).unwrap();
        assert!(close(n.l1, 3.5, 1e-15));
        assert!(close(n.l2, (12.5f64).sqrt(), 1e-15));
        assert_eq!(n.linf, 4.0);
    }

    #[test]
    fn norms_reject_bad_input_with_named_argument() {
        let err = weighted_norms(&[1.0], &[1.0, 2.0]).unwrap_err();
        assert!(err.contains("same length"), "{err}");
        let err = weighted_norms(&[], &[]).unwrap_err();
        assert!(err.contains("empty"), "{err}");
        let err = weighted_norms(&[1.0, f64::NAN], &[1.0, 1.0]).unwrap_err();
        assert!(err.contains("errors[1]"), "{err}");
        let err = weighted_norms(&[1.0, 1.0], &[1.0, f64::INFINITY]).unwrap_err();
        assert!(err.contains("weights[1]"), "{err}");
        let err = weighted_norms(&[1.0, 1.0], &[1.0, -0.5]).unwrap_err();
        assert!(err.contains("weights[1]"), "{err}");
        let err = weighted_norms(&[1.0, 1.0], &[0.0, 0.0]).unwrap_err();
        assert!(err.contains("total weight"), "{err}");
    }

    /// Synthetic errors `E = C N^(−p/D)`, exact up to round-off.
    fn power_law(ns: &[f64], c: f64, p: f64, dim: usize) -> Vec<f64> {
        ns.iter().map(|n| c * n.powf(-p / dim as f64)).collect()
    }

    #[test]
    fn exact_power_law_gives_exact_orders() {
        let ns = [1024.0, 2304.0, 4096.0, 9216.0, 16384.0, 36864.0, 65536.0];
        for dim in 1..=3 {
            for &p in &[0.5, 1.0, 2.0, 3.7] {
                let e = power_law(&ns, 3.2e-2, p, dim);
                for k in 1..ns.len() {
                    let o = observed_order(e[k - 1], e[k], ns[k - 1], ns[k], dim).unwrap();
                    assert!(close(o, p, 1e-12), "pairwise dim {dim} p {p}: {o}");
                }
                let fit = lsq_order(&ns, &e, dim).unwrap();
                assert!(close(fit.order, p, 1e-12), "lsq dim {dim} p {p}: {fit:?}");
                assert!(close(fit.intercept, 3.2e-2f64.ln(), 1e-11), "{fit:?}");
                assert_eq!(fit.points, ns.len());
                let (lo, hi) = fit.ci95.unwrap();
                assert!(
                    hi - lo < 1e-12,
                    "exact data must give a zero-width interval: {fit:?}"
                );
                assert!(lo <= p + 1e-12 && p - 1e-12 <= hi);
                assert!(close(fit.r_squared.unwrap(), 1.0, 1e-12));
            }
        }
    }

    #[test]
    fn two_points_give_order_but_no_interval() {
        let ns = [100.0, 400.0];
        let e = power_law(&ns, 1.0, 2.0, 2);
        let fit = lsq_order(&ns, &e, 2).unwrap();
        assert!(close(fit.order, 2.0, 1e-12));
        assert_eq!(fit.std_error, None);
        assert_eq!(fit.ci95, None);
        assert_eq!(fit.points, 2);
    }

    #[test]
    fn lsq_matches_a_hand_computed_regression() {
        // x = (0, 1, 2), y = (0, 1, 3) with D = 1: N = e^(−x), E = e^y.
        // Slope 3/2, intercept −1/6, residuals (1/6, −1/3, 1/6), SS_res = 1/6,
        // S_xx = 2, S_yy = 42/9, dof 1, se = sqrt(1/12);
        // t₀.₉₇₅(1) = tan(0.475 π) (Cauchy quantile).
        let ns: Vec<f64> = [0.0f64, 1.0, 2.0].iter().map(|x| (-x).exp()).collect();
        let es: Vec<f64> = [0.0f64, 1.0, 3.0].iter().map(|y| y.exp()).collect();
        let fit = lsq_order(&ns, &es, 1).unwrap();
        assert!(close(fit.order, 1.5, 1e-13), "{fit:?}");
        assert!(close(fit.intercept, -1.0 / 6.0, 1e-13), "{fit:?}");
        let se = (1.0f64 / 12.0).sqrt();
        assert!(close(fit.std_error.unwrap(), se, 1e-13), "{fit:?}");
        let t = (0.475 * std::f64::consts::PI).tan();
        let (lo, hi) = fit.ci95.unwrap();
        assert!(close(lo, 1.5 - t * se, 1e-8), "{lo} vs {}", 1.5 - t * se);
        assert!(close(hi, 1.5 + t * se, 1e-8), "{hi} vs {}", 1.5 + t * se);
        assert!(close(fit.r_squared.unwrap(), 1.0 - 9.0 / 252.0, 1e-13));
    }

    /// SplitMix64 → uniform (0, 1) → Box–Muller normal: a deterministic noise
    /// source for the tests without a dependency on `rand`.
    struct Noise(u64);
    impl Noise {
        fn uniform(&mut self) -> f64 {
            self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
            let mut z = self.0;
            z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
            z ^= z >> 31;
            ((z >> 11) as f64 + 0.5) / (1u64 << 53) as f64
        }
        fn normal(&mut self) -> f64 {
            let (u1, u2) = (self.uniform(), self.uniform());
            (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
        }
    }

    #[test]
    fn noisy_data_interval_contains_true_order() {
        let ns = [400.0, 900.0, 1600.0, 3600.0, 6400.0, 14400.0];
        let p = 2.0;
        let mut noise = Noise(7);
        let e: Vec<f64> = power_law(&ns, 0.1, p, 2)
            .iter()
            .map(|x| x * (0.05 * noise.normal()).exp())
            .collect();
        let fit = lsq_order(&ns, &e, 2).unwrap();
        let (lo, hi) = fit.ci95.unwrap();
        assert!(lo < p && p < hi, "{fit:?}");
        assert!(
            hi - lo > 0.0 && fit.order != p,
            "noise must give a non-trivial fit: {fit:?}"
        );
    }

    #[test]
    fn interval_has_95_percent_coverage() {
        // With 5 points (3 dof) the t quantile is 3.18, far from the normal 1.96:
        // a wrong quantile or a wrong standard error shows as wrong coverage.
        let ns = [256.0, 1024.0, 4096.0, 16384.0, 65536.0];
        let p = 1.5;
        let trials = 4000;
        let mut noise = Noise(20_160_501);
        let (mut covered, mut covered_normal) = (0usize, 0usize);
        for _ in 0..trials {
            let e: Vec<f64> = power_law(&ns, 1.0, p, 2)
                .iter()
                .map(|x| x * (0.2 * noise.normal()).exp())
                .collect();
            let fit = lsq_order(&ns, &e, 2).unwrap();
            let (lo, hi) = fit.ci95.unwrap();
            covered += usize::from(lo <= p && p <= hi);
            let half_normal = 1.96 * fit.std_error.unwrap();
            covered_normal += usize::from((fit.order - p).abs() <= half_normal);
        }
        // Binomial standard deviation sqrt(0.95·0.05/4000) = 0.0034; allow 4σ.
        let rate = covered as f64 / trials as f64;
        assert!((rate - 0.95).abs() < 0.014, "coverage {rate}");
        // The same check would reject the normal-quantile interval (≈ 0.86).
        let rate_normal = covered_normal as f64 / trials as f64;
        assert!(
            rate_normal < 0.95 - 0.014,
            "normal-quantile coverage {rate_normal}"
        );
    }

    #[test]
    fn undefined_orders_are_none() {
        assert_eq!(observed_order(0.0, 1e-3, 100.0, 400.0, 2), None);
        assert_eq!(observed_order(1e-3, 0.0, 100.0, 400.0, 2), None);
        assert_eq!(observed_order(f64::NAN, 1e-3, 100.0, 400.0, 2), None);
        assert_eq!(observed_order(1e-3, 1e-4, 100.0, f64::INFINITY, 2), None);
        assert_eq!(observed_order(1e-3, 1e-4, 100.0, 100.0, 2), None);
        assert_eq!(observed_order(1e-3, 1e-4, -100.0, 400.0, 2), None);
        assert_eq!(observed_order(1e-3, 1e-4, 100.0, 400.0, 0), None);

        let ns = [100.0, 400.0, 1600.0];
        assert!(lsq_order(&ns, &[1e-2, 0.0, 1e-4], 2).is_none());
        assert!(lsq_order(&ns, &[1e-2, f64::NAN, 1e-4], 2).is_none());
        assert!(lsq_order(&ns, &[1e-2, 1e-3], 2).is_none());
        assert!(lsq_order(&[100.0], &[1e-2], 2).is_none());
        assert!(lsq_order(&[100.0, 100.0, 100.0], &[1e-2, 1e-3, 1e-4], 2).is_none());
        assert!(lsq_order(&ns, &[1e-2, 1e-3, 1e-4], 0).is_none());

        // Equal errors: order 0, r² undefined.
        let flat = lsq_order(&ns, &[1e-3; 3], 2).unwrap();
        assert_eq!(flat.order, 0.0);
        assert_eq!(flat.r_squared, None);
    }

    #[test]
    fn pairwise_orders_line_up_with_rows() {
        let ns = [100.0, 400.0, 400.0, 1600.0];
        let e = [1e-2, 2.5e-3, 2.5e-3, 0.0];
        let o = pairwise_orders(&ns, &e, 2).unwrap();
        assert_eq!(o.len(), 4);
        assert_eq!(o[0], None);
        assert!(close(o[1].unwrap(), 2.0, 1e-12));
        assert_eq!(o[2], None, "equal N");
        assert_eq!(o[3], None, "zero error");
        assert!(pairwise_orders(&ns, &e[..3], 2).is_err());
    }

    /// Table 1 of Nogueira et al. 2016 (Ringleb flow, D = 2): every printed
    /// order must lie within the range of eq. 18 over the rounding intervals
    /// of the printed errors (3 significant digits, one entry with 2).
    #[test]
    fn eq18_reproduces_paper_table_1() {
        let ns = [1024.0, 2304.0, 4096.0, 9216.0, 16384.0, 36864.0, 65536.0];
        // (mantissa, exponent, printed decimals) per error, then printed orders.
        type Row = [(f64, i32, i32); 7];
        let tables: [(&str, Row, [f64; 6]); 4] = [
            (
                "base",
                [
                    (8.28, -4, 2),
                    (5.76, -4, 2),
                    (4.42, -4, 2),
                    (3.03, -4, 2),
                    (2.31, -4, 2),
                    (1.56, -4, 2),
                    (1.18, -4, 2),
                ],
                [0.898, 0.918, 0.933, 0.946, 0.957, 0.966],
            ),
            (
                "linear",
                [
                    (8.54, -7, 2),
                    (3.84, -7, 2),
                    (2.15, -7, 2),
                    (9.60, -8, 2),
                    (5.40, -8, 2),
                    (2.40, -8, 2),
                    (1.35, -8, 2),
                ],
                [1.971, 2.012, 1.992, 1.998, 1.998, 2.007],
            ),
            (
                "quadratic",
                [
                    (3.69, -8, 2),
                    (1.01, -8, 2),
                    (3.30, -9, 2),
                    (1.53, -9, 2),
                    (4.90, -10, 2),
                    (1.86, -10, 2),
                    (9.67, -11, 2),
                ],
                [3.202, 3.876, 1.892, 3.968, 2.384, 2.281],
            ),
            (
                "cubic",
                [
                    (1.69, -8, 2),
                    (4.13, -9, 2),
                    (1.13, -9, 2),
                    (9.54, -10, 2),
                    (2.9, -10, 1),
                    (1.38, -10, 2),
                    (7.91, -11, 2),
                ],
                [3.466, 4.499, 0.425, 4.138, 1.836, 1.930],
            ),
        ];
        for (name, row, printed) in tables {
            let bounds: Vec<(f64, f64)> = row
                .iter()
                .map(|&(m, ex, dec)| {
                    let half = 0.5 * 10f64.powi(-dec);
                    ((m - half) * 10f64.powi(ex), (m + half) * 10f64.powi(ex))
                })
                .collect();
            for k in 1..7 {
                let (lo1, hi1) = bounds[k - 1];
                let (lo2, hi2) = bounds[k];
                let o_min = observed_order(lo1, hi2, ns[k - 1], ns[k], 2).unwrap();
                let o_max = observed_order(hi1, lo2, ns[k - 1], ns[k], 2).unwrap();
                // Half a unit in the printed third decimal of the order.
                let p = printed[k - 1];
                assert!(
                    o_min - 5e-4 <= p && p <= o_max + 5e-4,
                    "{name} row {k}: printed {p}, eq. 18 range [{o_min}, {o_max}]"
                );
            }
        }
    }

    #[test]
    fn formatting_prints_na_instead_of_nan() {
        assert_eq!(fmt_opt(None, 3), "n/a");
        assert_eq!(fmt_opt(Some(f64::NAN), 3), "n/a");
        assert_eq!(fmt_opt(Some(f64::INFINITY), 3), "n/a");
        assert_eq!(fmt_opt(Some(1.97134), 3), "1.971");
        assert_eq!(fmt_sci(8.54e-7, 2), "8.54e-7");
        assert_eq!(fmt_sci(1.0e-10, 1), "1.0e-10");
        assert_eq!(fmt_sci(-3.0, 0), "-3e0");
        assert_eq!(fmt_sci(f64::NAN, 2), "n/a");
    }
}
