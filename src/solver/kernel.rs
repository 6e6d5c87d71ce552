//! SPH kernels (paper eq. 6–7, SCHEME.md §2).
//!
//! **Erratum.** The paper's normalisation constants for the cubic spline
//! (`1/h` in 1D, `15/(7π h²)` in 2D) do not integrate to one for the polynomial of
//! eq. 6. The constants used here do: `2/(3h)` in 1D, `10/(7π h²)` in 2D and
//! `1/(π h³)` in 3D (tested by quadrature below).

use std::f64::consts::PI;

/// A radially symmetric SPH kernel `W(r, h)` with compact support `r < support·h`.
pub trait Kernel: Send + Sync {
    /// Support radius in units of `h`.
    fn support(&self) -> f64;
    /// Kernel value `W(r, h)` in `D` dimensions.
    fn value(&self, r: f64, h: f64, dim: usize) -> f64;
    /// Radial derivative `∂W/∂r (r, h)` (non-positive for a decreasing kernel).
    fn d_dr(&self, r: f64, h: f64, dim: usize) -> f64;
}

/// The cubic B-spline kernel of paper eq. 6 with the corrected normalisation.
#[derive(Clone, Copy, Debug, Default)]
pub struct CubicSpline;

impl CubicSpline {
    /// Normalisation `α_D` such that `∫ W dV = 1` (see the module erratum).
    pub fn alpha(h: f64, dim: usize) -> f64 {
        match dim {
            1 => 2.0 / (3.0 * h),
            2 => 10.0 / (7.0 * PI * h * h),
            3 => 1.0 / (PI * h * h * h),
            _ => panic!("cubic spline: dimension {dim} not supported (1, 2 or 3)"),
        }
    }
}

impl CubicSpline {
    /// `(W(r, h), ∂W/∂r)` in one call: the same expressions as
    /// [`Kernel::value`] and [`Kernel::d_dr`] (so the same bits), sharing
    /// `q = r/h` and the normalisation.
    #[inline]
    pub fn value_and_d_dr(&self, r: f64, h: f64, dim: usize) -> (f64, f64) {
        let q = r / h;
        let (f, df) = if q <= 1.0 {
            (
                1.0 - 1.5 * q * q + 0.75 * q * q * q,
                -3.0 * q + 2.25 * q * q,
            )
        } else if q <= 2.0 {
            (0.25 * (2.0 - q).powi(3), -0.75 * (2.0 - q) * (2.0 - q))
        } else {
            (0.0, 0.0)
        };
        let alpha = Self::alpha(h, dim);
        (alpha * f, alpha * df / h)
    }
}

impl Kernel for CubicSpline {
    fn support(&self) -> f64 {
        2.0
    }

    fn value(&self, r: f64, h: f64, dim: usize) -> f64 {
        let q = r / h;
        let f = if q <= 1.0 {
            1.0 - 1.5 * q * q + 0.75 * q * q * q
        } else if q <= 2.0 {
            0.25 * (2.0 - q).powi(3)
        } else {
            0.0
        };
        Self::alpha(h, dim) * f
    }

    fn d_dr(&self, r: f64, h: f64, dim: usize) -> f64 {
        let q = r / h;
        let df = if q <= 1.0 {
            -3.0 * q + 2.25 * q * q
        } else if q <= 2.0 {
            -0.75 * (2.0 - q) * (2.0 - q)
        } else {
            0.0
        };
        Self::alpha(h, dim) * df / h
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Composite Simpson rule on [a, b] with n (even) intervals.
    fn simpson(f: impl Fn(f64) -> f64, a: f64, b: f64, n: usize) -> f64 {
        let dx = (b - a) / n as f64;
        let mut s = f(a) + f(b);
        for k in 1..n {
            let w = if k % 2 == 1 { 4.0 } else { 2.0 };
            s += w * f(a + k as f64 * dx);
        }
        s * dx / 3.0
    }

    #[test]
    fn cubic_spline_normalised_by_quadrature() {
        let k = CubicSpline;
        for &h in &[0.3, 1.0, 2.5] {
            // The kernel is piecewise cubic with breaks at h and 2h: integrate piecewise
            // (the radial integrands are quartic and quintic, so Simpson needs a fine
            // grid to reach round-off).
            let n = 4096;
            let one_d = 2.0
                * (simpson(|r| k.value(r, h, 1), 0.0, h, n)
                    + simpson(|r| k.value(r, h, 1), h, 2.0 * h, n));
            let two_d = simpson(|r| 2.0 * PI * r * k.value(r, h, 2), 0.0, h, n)
                + simpson(|r| 2.0 * PI * r * k.value(r, h, 2), h, 2.0 * h, n);
            let three_d = simpson(|r| 4.0 * PI * r * r * k.value(r, h, 3), 0.0, h, n)
                + simpson(|r| 4.0 * PI * r * r * k.value(r, h, 3), h, 2.0 * h, n);
            assert!((one_d - 1.0).abs() < 1e-12, "1D integral {one_d}");
            assert!((two_d - 1.0).abs() < 1e-12, "2D integral {two_d}");
            assert!((three_d - 1.0).abs() < 1e-12, "3D integral {three_d}");
        }
    }

    #[test]
    fn paper_constants_are_not_normalised() {
        // Documents the erratum: the paper's 1/h (1D) integrates to 3/2.
        let k = CubicSpline;
        let h = 1.0;
        let integral = 2.0
            * (simpson(|r| k.value(r, h, 1), 0.0, h, 64)
                + simpson(|r| k.value(r, h, 1), h, 2.0 * h, 64));
        let paper = integral / CubicSpline::alpha(h, 1) * (1.0 / h);
        assert!((paper - 1.5).abs() < 1e-12);
    }

    /// The fused evaluation gives exactly the bits of the two separate ones.
    #[test]
    fn value_and_derivative_together_are_bitwise_the_separate_ones() {
        let k = CubicSpline;
        for dim in 1..=3 {
            for step in 0..=2300 {
                let r = step as f64 * 1e-3 * 0.93;
                let (w, dw) = k.value_and_d_dr(r, 0.93, dim);
                assert_eq!(w.to_bits(), k.value(r, 0.93, dim).to_bits(), "r {r}");
                assert_eq!(dw.to_bits(), k.d_dr(r, 0.93, dim).to_bits(), "r {r}");
            }
        }
    }

    #[test]
    fn derivative_matches_finite_difference() {
        let k = CubicSpline;
        for dim in 1..=3 {
            for &r in &[0.1, 0.7, 1.0, 1.3, 1.9] {
                let e = 1e-6;
                let fd = (k.value(r + e, 1.1, dim) - k.value(r - e, 1.1, dim)) / (2.0 * e);
                assert!((fd - k.d_dr(r, 1.1, dim)).abs() < 1e-8, "dim {dim} r {r}");
                assert!(k.d_dr(r, 1.1, dim) <= 0.0);
            }
            assert_eq!(k.value(2.2 * 1.1, 1.1, dim), 0.0);
        }
    }
}
