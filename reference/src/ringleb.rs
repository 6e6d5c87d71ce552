//! Ringleb's flow: an exact smooth solution of the steady two-dimensional
//! Euler equations obtained by the hodograph method (Ringleb 1940; see also
//! Chiocchia, AGARD-AR-211, 1985), for `γ = 1.4` (SCHEME.md §5, paper §4.1).
//!
//! With the stagnation state scaled to `ρ₀ = c₀ = 1`, the flow is isentropic,
//! `p/ρ^γ = 1/γ`, and on the hodograph plane, with `c` the sound speed and `q`
//! the speed:
//!
//! - `q² = 5 (1 − c²)`, `ρ = c⁵`, `p = c⁷/γ`;
//! - `J(c) = 1/c + 1/(3c³) + 1/(5c⁵) − ½ ln((1 + c)/(1 − c))`;
//! - lines of constant `c` are the circles `(x − J/2)² + y² = 1/(4 ρ² q⁴)`;
//! - the streamline constant `k` follows from `1/k² = 1/(2q²) − ρ (x − J/2)`;
//! - the flow angle from `sin θ = q/k`, `cos θ = y k ρ q`;
//! - `(u, v) = q (cos θ, sin θ)`.
//!
//! **Sign convention.** With `k > 0`, `v = q²/k > 0` everywhere and `u` has the
//! sign of `y`: the fluid crosses the x-axis moving in `+y` at the vertex of
//! each streamline. The opposite orientation `(−u, −v)` is the same flow run
//! backwards and equally a steady solution; this module returns the former.
//! The steady Euler residual of this field is checked in the tests.
//!
//! **Branch.** For a point `(x, y)` the sound speed `c` is the root of
//! `F(c) = sqrt((x − J/2)² + y²) − 1/(2ρq²)` (signed distance from the circle of
//! constant `c`). On the subsonic range `c² > 5/6` the circles are strictly
//! nested (`|dR/dc| > |d(J/2)/dc|` exactly when `c² > 5/6`), so `F` is strictly
//! decreasing there and the subsonic root is unique. Supersonic roots are
//! searched down to Mach [`MAX_MACH`]; a point whose equation has more than one
//! root in `[c(MAX_MACH), 1)` lies beyond the limit line, where the hodograph
//! map folds and Ringleb's solution is multivalued, and is rejected, as is a
//! point with no root there. In the paper's domain `[−1.15, −0.75] × [0.15, 0.55]`
//! the root is unique; the flow is subsonic except a corner near
//! `(−0.75, 0.15)` where the Mach number reaches ≈ 1.02.
//!
//! **Which root, exactly.** Only the window `[c(MAX_MACH), 1)` is searched:
//! roots with Mach > [`MAX_MACH`] are neither looked for nor counted. So at a
//! point whose equation has exactly one root in the window and others at
//! higher Mach, [`state_at`] returns the root in the window: at `(5, 5)` the
//! roots are at Mach 8.08, 4.10 and 0.264, and `state_at(5.0, 5.0)` returns the
//! last (`ρ = 0.966`) although the solution is multivalued there. On the
//! half-plane `x ≤ 0.45` (any `y`) the equation has exactly one root on the
//! whole range `0 < c < 1`, at Mach < 3 (the leftmost point of the limit line
//! is at `x ≈ 0.4557`, and no circle of Mach ≥ 3 reaches left of
//! `x ≈ 0.544`), so there the answer is the only one; the `reference ringleb`
//! command accepts only that region (with `|x|, |y| ≤ 1000`), and
//! `reference/tests/test_ringleb_domain.rs` checks these numbers.

use crate::{ReferenceError, Result};

/// Ratio of specific heats of Ringleb's solution as used in the paper.
pub const GAMMA: f64 = 1.4;

/// The exact entropy `p/ρ^γ` of the flow (= `1/γ`).
pub const ENTROPY: f64 = 1.0 / GAMMA;

/// Largest Mach number searched for a root. Points that need a faster flow
/// are reported as outside the region.
pub const MAX_MACH: f64 = 3.0;

/// The paper's computational domain `[x_min, x_max] × [y_min, y_max]` (§4.1).
pub const PAPER_DOMAIN: [[f64; 2]; 2] = [[-1.15, -0.75], [0.15, 0.55]];

/// Number of sample points on the supersonic part of the `c` range used to
/// detect more than one root (beyond the limit line).
const SUPERSONIC_SCAN_POINTS: usize = 64;

/// Largest `c` of the search bracket (`q → 0` as `c → 1`).
const C_CEIL: f64 = 1.0 - 1.0e-12;

/// Exact state of Ringleb's flow at one point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RinglebState {
    /// Density ρ = c⁵.
    pub rho: f64,
    /// x-velocity u = q cos θ.
    pub u: f64,
    /// y-velocity v = q sin θ.
    pub v: f64,
    /// Pressure p = c⁷/γ.
    pub p: f64,
    /// Sound speed c.
    pub c: f64,
    /// Speed q = sqrt(5 (1 − c²)).
    pub q: f64,
    /// Streamline constant k.
    pub k: f64,
}

impl RinglebState {
    /// Mach number q/c.
    pub fn mach(&self) -> f64 {
        self.q / self.c
    }

    /// Entropy p/ρ^γ (exactly 1/γ up to round-off).
    pub fn entropy(&self) -> f64 {
        self.p / self.rho.powf(GAMMA)
    }
}

/// `J(c) = 1/c + 1/(3c³) + 1/(5c⁵) − ½ ln((1 + c)/(1 − c))` for `0 < c < 1`.
pub fn j_function(c: f64) -> f64 {
    let c2 = c * c;
    let c3 = c2 * c;
    let c5 = c3 * c2;
    1.0 / c + 1.0 / (3.0 * c3) + 1.0 / (5.0 * c5) - 0.5 * ((1.0 + c) / (1.0 - c)).ln()
}

/// Sound speed at Mach number `mach` on the isentrope: `q² = 5(1 − c²) = M² c²`.
pub fn sound_speed_at_mach(mach: f64) -> f64 {
    (5.0 / (5.0 + mach * mach)).sqrt()
}

/// Signed distance of `(x, y)` from the circle of constant sound speed `c`:
/// `sqrt((x − J/2)² + y²) − 1/(2ρq²)` with `ρ q² = 5 c⁵ (1 − c²)`.
fn circle_residual(c: f64, x: f64, y: f64) -> f64 {
    let c2 = c * c;
    let rho_q2 = 5.0 * c2 * c2 * c * (1.0 - c2);
    (x - 0.5 * j_function(c)).hypot(y) - 0.5 / rho_q2
}

/// Bisection on `[a, b]` with `F(a) > 0 ≥ F(b)` down to adjacent doubles.
fn bisect(mut a: f64, mut b: f64, x: f64, y: f64) -> f64 {
    for _ in 0..200 {
        let m = 0.5 * (a + b);
        if m <= a || m >= b {
            break;
        }
        if circle_residual(m, x, y) > 0.0 {
            a = m;
        } else {
            b = m;
        }
    }
    0.5 * (a + b)
}

/// The exact Ringleb state at `(x, y)`.
///
/// Errors: non-finite coordinates (`InvalidInput` naming `x` or `y`); no root
/// of the hodograph equation for Mach ≤ [`MAX_MACH`], or more than one root
/// (beyond the limit line) (`OutsideDomain`).
pub fn state_at(x: f64, y: f64) -> Result<RinglebState> {
    if !x.is_finite() {
        return Err(ReferenceError::invalid(
            "x",
            format!("must be finite, got {x}"),
        ));
    }
    if !y.is_finite() {
        return Err(ReferenceError::invalid(
            "y",
            format!("must be finite, got {y}"),
        ));
    }
    let outside = |why: &str| {
        Err(ReferenceError::OutsideDomain {
            message: format!("point ({x}, {y}) is outside Ringleb's flow region: {why}"),
        })
    };
    // Step 1. Sign changes of F on the supersonic grid, then on the subsonic
    // interval where F is strictly decreasing (at most one root there).
    let c_floor = sound_speed_at_mach(MAX_MACH);
    let c_sonic = (5.0_f64 / 6.0).sqrt();
    let mut bracket = None;
    let mut sign_changes = 0;
    let mut prev_c = c_floor;
    let mut prev_f = circle_residual(c_floor, x, y);
    for i in 1..=SUPERSONIC_SCAN_POINTS + 1 {
        let c = if i <= SUPERSONIC_SCAN_POINTS {
            c_floor + (c_sonic - c_floor) * (i as f64) / (SUPERSONIC_SCAN_POINTS as f64)
        } else {
            C_CEIL
        };
        let f = circle_residual(c, x, y);
        if !f.is_finite() || !prev_f.is_finite() {
            return outside("the hodograph equation is not finite on the search range");
        }
        if (prev_f > 0.0) != (f > 0.0) {
            sign_changes += 1;
            bracket = Some((prev_c, c));
        }
        prev_c = c;
        prev_f = f;
    }
    let (a, b) = match (sign_changes, bracket) {
        (1, Some(ab)) => ab,
        (0, _) => {
            return outside(&format!(
                "no sound speed c in [{c_floor:.4}, 1) (Mach <= {MAX_MACH}) solves the hodograph equation"
            ));
        }
        _ => {
            return outside(&format!(
                "{sign_changes} roots of the hodograph equation with Mach <= {MAX_MACH}: beyond the limit line, where the solution is multivalued"
            ));
        }
    };
    // Step 2. The root, to adjacent doubles. F(a) > 0 ≥ F(b) by construction
    // unless F(a) ≤ 0 < F(b), which cannot occur for the last crossing into
    // F → −∞ as c → 1; guard anyway.
    if circle_residual(a, x, y) <= 0.0 {
        return outside("the hodograph equation crosses zero from below (non-physical sheet)");
    }
    let c = bisect(a, b, x, y);
    // Step 3. State from c.
    let c2 = c * c;
    let q2 = 5.0 * (1.0 - c2);
    let q = q2.sqrt();
    let rho = c2 * c2 * c;
    let p = rho * c2 / GAMMA;
    let inv_k2 = 0.5 / q2 - rho * (x - 0.5 * j_function(c));
    if inv_k2.is_nan() || inv_k2 <= 0.0 {
        return outside("no positive streamline constant k");
    }
    let k = 1.0 / inv_k2.sqrt();
    let sin_theta = q / k;
    if sin_theta > 1.0 + 1e-10 {
        return outside(&format!("sin(theta) = q/k = {sin_theta} exceeds 1"));
    }
    let sin_theta = sin_theta.min(1.0);
    let cos_theta = y * k * rho * q;
    Ok(RinglebState {
        rho,
        u: q * cos_theta,
        v: q * sin_theta,
        p,
        c,
        q,
        k,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn angle_is_consistent() {
        // sin² θ + cos² θ = 1 follows from the circle equation; check it holds
        // on the paper's domain (it tests the root, not the formulas).
        for &(x, y) in &[(-1.15, 0.15), (-0.75, 0.55), (-0.95, 0.35), (-0.75, 0.15)] {
            let s = state_at(x, y).unwrap();
            let speed2 = s.u * s.u + s.v * s.v;
            assert!(
                (speed2 - s.q * s.q).abs() < 1e-13,
                "({x},{y}): {speed2} vs {}",
                s.q * s.q
            );
        }
    }

    #[test]
    fn j_matches_its_series_derivative() {
        // dJ/dc = −(1/c² + 1/c⁴ + 1/c⁶ + 1/(1 − c²)).
        let c: f64 = 0.93;
        let h = 1e-6;
        let fd = (j_function(c + h) - j_function(c - h)) / (2.0 * h);
        let exact = -(1.0 / c.powi(2) + 1.0 / c.powi(4) + 1.0 / c.powi(6) + 1.0 / (1.0 - c * c));
        assert!((fd - exact).abs() < 1e-7 * exact.abs());
    }
}
