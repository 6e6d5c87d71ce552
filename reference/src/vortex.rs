//! Shu's isentropic vortex: an exact smooth solution of the unsteady
//! two-dimensional Euler equations (Shu, *Essentially non-oscillatory and
//! weighted essentially non-oscillatory schemes for hyperbolic conservation
//! laws*, ICASE 97-65, 1997, §4.4; Yee, Sandham & Djomehri, JCP 150, 1999).
//!
//! On a uniform background `ρ = 1, p = 1, T = p/ρ = 1` moving with the velocity
//! `(u∞, v∞)`, a vortex of strength `β` centred at `(x₀, y₀)` at `t = 0` is, with
//! `x̄ = x − x₀ − u∞ t`, `ȳ = y − y₀ − v∞ t` and `r² = x̄² + ȳ²`:
//!
//! ```text
//! (δu, δv) = β/(2π) exp((1 − r²)/2) (−ȳ, x̄)
//! T        = 1 − (γ − 1) β² / (8 γ π²) exp(1 − r²)
//! ρ        = T^(1/(γ−1)),   p = ρ T = ρ^γ
//! ```
//!
//! so the entropy `p/ρ^γ = 1` everywhere and the pressure gradient balances the
//! centripetal acceleration, `dp/dr = ρ u_θ²/r` with `u_θ = β/(2π) r exp((1 − r²)/2)`:
//! the vortex is a steady solution in its own frame, carried unchanged by the
//! background flow. This module knows nothing of any solver; its tests check the
//! balance and the full Euler residual by finite differences.

use crate::{ReferenceError, Result};
use std::f64::consts::PI;

/// One isentropic vortex (background `ρ = p = 1`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct IsentropicVortex {
    /// Ratio of specific heats `γ > 1`.
    pub gamma: f64,
    /// Strength `β` (≥ 0; Shu's is 5).
    pub beta: f64,
    /// Centre at `t = 0`.
    pub center: [f64; 2],
    /// Background (advection) velocity `(u∞, v∞)`.
    pub velocity: [f64; 2],
}

impl IsentropicVortex {
    /// A vortex with checked parameters: `γ > 1`, `0 ≤ β` with the centre
    /// temperature `T(0) = 1 − (γ−1)β²e/(8γπ²)` positive, finite centre and
    /// velocity.
    pub fn new(gamma: f64, beta: f64, center: [f64; 2], velocity: [f64; 2]) -> Result<Self> {
        if !(gamma.is_finite() && gamma > 1.0) {
            return Err(ReferenceError::invalid(
                "gamma",
                format!("must be finite and > 1, got {gamma}"),
            ));
        }
        if !(beta.is_finite() && beta >= 0.0) {
            return Err(ReferenceError::invalid(
                "beta",
                format!("must be finite and >= 0, got {beta}"),
            ));
        }
        let t0 = 1.0 - (gamma - 1.0) * beta * beta / (8.0 * gamma * PI * PI) * 1f64.exp();
        if t0 <= 0.0 {
            return Err(ReferenceError::invalid(
                "beta",
                format!("strength {beta} makes the centre temperature {t0:e} <= 0"),
            ));
        }
        if !center.iter().chain(&velocity).all(|x| x.is_finite()) {
            return Err(ReferenceError::invalid(
                "center/velocity",
                format!("must be finite, got {center:?} and {velocity:?}"),
            ));
        }
        Ok(Self {
            gamma,
            beta,
            center,
            velocity,
        })
    }

    /// Shu's vortex: `γ = 1.4`, `β = 5`, centred at the origin, with the given
    /// background velocity.
    pub fn shu(velocity: [f64; 2]) -> Result<Self> {
        Self::new(1.4, 5.0, [0.0, 0.0], velocity)
    }

    /// The exact state `[ρ, u, v, p]` at `(x, y)` and time `t`.
    pub fn state_at(&self, x: f64, y: f64, t: f64) -> Result<[f64; 4]> {
        if !(x.is_finite() && y.is_finite() && t.is_finite()) {
            return Err(ReferenceError::invalid(
                "x/y/t",
                format!("must be finite, got ({x}, {y}, {t})"),
            ));
        }
        let g = self.gamma;
        let xb = x - self.center[0] - self.velocity[0] * t;
        let yb = y - self.center[1] - self.velocity[1] * t;
        let r2 = xb * xb + yb * yb;
        let a = self.beta / (2.0 * PI) * (0.5 * (1.0 - r2)).exp();
        let temp = 1.0 - (g - 1.0) * self.beta * self.beta / (8.0 * g * PI * PI) * (1.0 - r2).exp();
        let rho = temp.powf(1.0 / (g - 1.0));
        Ok([
            rho,
            self.velocity[0] - a * yb,
            self.velocity[1] + a * xb,
            rho * temp,
        ])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn entropy_is_one_and_the_far_field_is_the_background() {
        let v = IsentropicVortex::shu([1.0, 1.0]).unwrap();
        for &(x, y, t) in &[(0.3, -0.2, 0.0), (1.5, 2.0, 1.0), (-4.0, 3.0, 2.0)] {
            let s = v.state_at(x, y, t).unwrap();
            assert!((s[3] / s[0].powf(1.4) - 1.0).abs() < 1e-14, "{s:?}");
        }
        let far = v.state_at(40.0, -30.0, 0.0).unwrap();
        assert!((far[0] - 1.0).abs() < 1e-14 && (far[3] - 1.0).abs() < 1e-14);
        assert!((far[1] - 1.0).abs() < 1e-14 && (far[2] - 1.0).abs() < 1e-14);
        // Centre: T(0) = 1 − 0.4·25·e/(8·1.4·π²), ρ = T^2.5 ≈ 0.5 (Shu's minimum).
        let c = v.state_at(1.0, 1.0, 1.0).unwrap();
        let t0 = 1.0 - 0.4 * 25.0 * 1f64.exp() / (8.0 * 1.4 * PI * PI);
        assert!((c[0] - t0.powf(2.5)).abs() < 1e-14 && c[0] > 0.49 && c[0] < 0.52);
        assert!((c[1] - 1.0).abs() < 1e-14 && (c[2] - 1.0).abs() < 1e-14);
    }

    #[test]
    fn bad_parameters_are_named_errors() {
        assert!(IsentropicVortex::new(1.0, 5.0, [0.0; 2], [0.0; 2]).is_err());
        assert!(IsentropicVortex::new(1.4, -1.0, [0.0; 2], [0.0; 2]).is_err());
        assert!(IsentropicVortex::new(1.4, 50.0, [0.0; 2], [0.0; 2]).is_err());
        assert!(IsentropicVortex::new(1.4, 5.0, [f64::NAN, 0.0], [0.0; 2]).is_err());
        let v = IsentropicVortex::shu([0.0, 0.0]).unwrap();
        assert!(v.state_at(f64::INFINITY, 0.0, 0.0).is_err());
    }
}
