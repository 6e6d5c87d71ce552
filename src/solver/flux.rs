//! Numerical normal fluxes through a pair midpoint (paper eq. 8–9, SCHEME.md §2).
//!
//! A flux sees a left state (reconstructed from particle i), a right state
//! (reconstructed from particle j), the frame velocity `w_ij` of the midpoint and
//! the unit normal `n_ij` pointing from i to j. It knows nothing of particles,
//! neighbours or time stepping, so other approximate or exact Riemann fluxes can
//! be added as further implementations.

use crate::solver::physics::{Cons, IdealGas, Prim, Vect};
use serde::{Deserialize, Serialize};

/// One side of a face: the conservative state `U`, its primitive state and
/// its sound speed `c = sqrt(γ max(p, 0)/ρ)`, the values every flux here
/// derives from `U` (so a particle's unreconstructed state is converted once
/// per stage instead of once per pair).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FaceState<const D: usize> {
    /// Conservative state `U`.
    pub u: Cons<D>,
    /// `(ρ, u, p)` of `U` ([`IdealGas::to_prim`]).
    pub prim: Prim<D>,
    /// Sound speed of `prim`, the pressure clipped at zero.
    pub c: f64,
}

impl<const D: usize> FaceState<D> {
    /// The face state of `u`.
    #[inline(always)]
    pub fn new(gas: &IdealGas, u: Cons<D>) -> Self {
        let prim = gas.to_prim(&u);
        let c = gas.sound_speed(prim.rho, prim.p.max(0.0));
        Self { u, prim, c }
    }
}

/// A numerical flux `G(U_L, U_R; w, n)` consistent with `H(U, w)·n`.
pub trait NumericalFlux {
    /// The normal flux through a face moving with velocity `w`, normal `n` (unit).
    fn flux<const D: usize>(
        &self,
        gas: &IdealGas,
        left: &Cons<D>,
        right: &Cons<D>,
        w: &Vect<D>,
        n: &Vect<D>,
    ) -> Cons<D>;
}

/// Rusanov (local Lax–Friedrichs) flux, paper eq. 8:
/// `G = ½ (H(U_L) + H(U_R))·n − ½ S (U_R − U_L)`.
///
/// The wave-speed bound is `S = max_{L,R} (|(u − w)·n| + c)` (SCHEME.md §2): it
/// equals the paper's `max(c_L, c_R)` (eq. 9) when the frame moves with the fluid
/// and stays stable when it does not (Eulerian particles, Shepard-smoothed `w`).
#[derive(Clone, Copy, Debug, Default)]
pub struct Rusanov;

impl NumericalFlux for Rusanov {
    #[inline]
    fn flux<const D: usize>(
        &self,
        gas: &IdealGas,
        left: &Cons<D>,
        right: &Cons<D>,
        w: &Vect<D>,
        n: &Vect<D>,
    ) -> Cons<D> {
        let (l, r) = (FaceState::new(gas, *left), FaceState::new(gas, *right));
        Rusanov::of_states(gas, &l, &r, w, n)
    }
}

impl Rusanov {
    /// [`Rusanov`]'s flux from the face states of `U_L` and `U_R` (the same
    /// operations on the same values as [`NumericalFlux::flux`]).
    #[inline(always)]
    pub fn of_states<const D: usize>(
        gas: &IdealGas,
        left: &FaceState<D>,
        right: &FaceState<D>,
        w: &Vect<D>,
        n: &Vect<D>,
    ) -> Cons<D> {
        let (pl, pr) = (&left.prim, &right.prim);
        let fl = gas.flux_moving_prim(&left.u, pl, w, n);
        let fr = gas.flux_moving_prim(&right.u, pr, w, n);
        let wn = w.dot(n);
        let sl = (pl.vel.dot(n) - wn).abs() + left.c;
        let sr = (pr.vel.dot(n) - wn).abs() + right.c;
        let s = sl.max(sr);
        (fl + fr) * 0.5 - (right.u - left.u) * (0.5 * s)
    }
}

/// The HLLC flux of Toro, Spruce & Speares (Shock Waves 4, 1994; Toro,
/// *Riemann Solvers and Numerical Methods for Fluid Dynamics*, 3rd ed.,
/// §10.4) in a frame moving with `w`: the three-wave HLLC fan of `U_L`, `U_R`
/// along `n`, sampled at `ξ = w·n`,
///
/// ```text
/// G = H(U_K, w)·n + (S_K − w·n)(U*_K − U_K)   (K = L if ξ ≤ S*, else R; the
///                                               second term only when ξ is
///                                               inside the fan, S_L < ξ ≤ S_R)
/// ```
///
/// with Davis's wave speeds `S_L = min(u_L − c_L, u_R − c_R)` and
/// `S_R = max(u_L + c_L, u_R + c_R)` (normal velocities), the contact speed
/// `S* = (p_R − p_L + ρ_L u_L (S_L − u_L) − ρ_R u_R (S_R − u_R))
/// / (ρ_L (S_L − u_L) − ρ_R (S_R − u_R))` and the star states of Toro
/// eq. 10.39. Unlike
/// [`Rusanov`] it resolves a contact exactly: when the frame moves with a
/// contact (`w·n = S* = u_L = u_R`, `p_L = p_R`) no mass crosses the face.
#[derive(Clone, Copy, Debug, Default)]
pub struct Hllc;

impl Hllc {
    /// [`Hllc`]'s flux from the face states of `U_L` and `U_R`.
    #[inline(always)]
    pub fn of_states<const D: usize>(
        gas: &IdealGas,
        left: &FaceState<D>,
        right: &FaceState<D>,
        w: &Vect<D>,
        n: &Vect<D>,
    ) -> Cons<D> {
        let (pl, pr) = (&left.prim, &right.prim);
        if !(pl.rho > 0.0 && pr.rho > 0.0 && pl.p > 0.0 && pr.p > 0.0) {
            // No wave fan without positive states (an unlimited high-order
            // face can have them): Rusanov's flux stays finite, and MOOD's PAD
            // judges the candidate.
            return Rusanov::of_states(gas, left, right, w, n);
        }
        let (ul, ur) = (pl.vel.dot(n), pr.vel.dot(n));
        let sl = (ul - left.c).min(ur - right.c);
        let sr = (ul + left.c).max(ur + right.c);
        let wn = w.dot(n);
        if wn <= sl {
            return gas.flux_moving_prim(&left.u, pl, w, n);
        }
        if wn > sr {
            return gas.flux_moving_prim(&right.u, pr, w, n);
        }
        let (ml, mr) = (pl.rho * (sl - ul), pr.rho * (sr - ur));
        let den = ml - mr;
        let ss = if den != 0.0 {
            (pr.p - pl.p + ml * ul - mr * ur) / den
        } else {
            0.5 * (ul + ur)
        };
        // The star state of side K (Toro eq. 10.39) and the flux through the
        // moving face.
        let star = |k: &FaceState<D>, sk: f64, uk: f64| {
            let w_k = &k.prim;
            let f = w_k.rho * (sk - uk) / (sk - ss);
            let us = Cons {
                rho: f,
                mom: (w_k.vel + n * (ss - uk)) * f,
                energy: f
                    * (k.u.energy / w_k.rho + (ss - uk) * (ss + w_k.p / (w_k.rho * (sk - uk)))),
            };
            gas.flux_moving_prim(&k.u, w_k, w, n) + (us - k.u) * (sk - wn)
        };
        if wn <= ss {
            star(left, sl, ul)
        } else {
            star(right, sr, ur)
        }
    }
}

/// The fluxes a scene can select (`scheme.flux`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum FluxKind {
    /// [`Rusanov`].
    #[default]
    Rusanov,
    /// [`Hllc`] (not in the paper; issue 26).
    Hllc,
}

impl FluxKind {
    /// The flux from face states (see [`FaceState`]), the same value as
    /// [`NumericalFlux::flux`] of their conservative states.
    #[inline(always)]
    pub fn of_states<const D: usize>(
        &self,
        gas: &IdealGas,
        left: &FaceState<D>,
        right: &FaceState<D>,
        w: &Vect<D>,
        n: &Vect<D>,
    ) -> Cons<D> {
        match self {
            FluxKind::Rusanov => Rusanov::of_states(gas, left, right, w, n),
            FluxKind::Hllc => Hllc::of_states(gas, left, right, w, n),
        }
    }
}

impl NumericalFlux for FluxKind {
    #[inline]
    fn flux<const D: usize>(
        &self,
        gas: &IdealGas,
        left: &Cons<D>,
        right: &Cons<D>,
        w: &Vect<D>,
        n: &Vect<D>,
    ) -> Cons<D> {
        match self {
            FluxKind::Rusanov => Rusanov.flux(gas, left, right, w, n),
            FluxKind::Hllc => {
                let (l, r) = (FaceState::new(gas, *left), FaceState::new(gas, *right));
                Hllc::of_states(gas, &l, &r, w, n)
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn state(rho: f64, u: f64, v: f64, p: f64) -> Cons<2> {
        IdealGas::default().to_cons(&Prim {
            rho,
            vel: Vect::<2>::new(u, v),
            p,
        })
    }

    #[test]
    fn consistent_and_antisymmetric() {
        let g = IdealGas::default();
        let a = state(1.0, 0.3, -0.2, 1.0);
        let b = state(0.2, -0.5, 0.1, 0.3);
        let n = Vect::<2>::new(0.6, 0.8);
        let w = Vect::<2>::new(0.1, 0.05);
        // Consistency: G(U, U) = H(U, w)·n.
        let f = Rusanov.flux(&g, &a, &a, &w, &n);
        let h = g.flux_moving(&a, &w, &n);
        assert!((f - h).max_abs() < 1e-15);
        // Conservation: G(L, R; n) = −G(R, L; −n).
        let f1 = Rusanov.flux(&g, &a, &b, &w, &n);
        let f2 = Rusanov.flux(&g, &b, &a, &w, &(-n));
        assert!((f1 + f2).max_abs() < 1e-15);
        // From face states: the same bits.
        let (fa, fb) = (FaceState::new(&g, a), FaceState::new(&g, b));
        let f3 = FluxKind::Rusanov.of_states(&g, &fa, &fb, &w, &n);
        assert_eq!(f3, f1);
        assert_eq!(fa.c, g.sound_speed(fa.prim.rho, fa.prim.p));
    }

    #[test]
    fn hllc_is_consistent_antisymmetric_and_keeps_a_contact_that_moves_with_the_frame() {
        let g = IdealGas::default();
        let a = state(1.0, 0.3, -0.2, 1.0);
        let b = state(0.2, -0.5, 0.1, 0.3);
        let n = Vect::<2>::new(0.6, 0.8);
        for w in [
            Vect::<2>::new(0.1, 0.05),
            Vect::<2>::new(-3.0, -2.0),
            Vect::<2>::new(3.0, 2.0),
        ] {
            let f = FluxKind::Hllc.flux(&g, &a, &a, &w, &n);
            assert!((f - g.flux_moving(&a, &w, &n)).max_abs() < 1e-14, "{f:?}");
            let f1 = FluxKind::Hllc.flux(&g, &a, &b, &w, &n);
            let f2 = FluxKind::Hllc.flux(&g, &b, &a, &w, &(-n));
            assert!((f1 + f2).max_abs() < 1e-14, "{f1:?} {f2:?}");
        }
        // A contact: equal normal velocity and pressure, density jump 8, a
        // tangential slip. In the frame of the contact no mass crosses, the
        // momentum flux is p n, the energy flux p u·n: the face is exact
        // (Rusanov puts ½ S Δρ of mass across it).
        let (l, r) = (state(1.0, 0.6, 0.8, 0.4), state(0.125, 0.6, -0.3, 0.4));
        let n = Vect::<2>::new(1.0, 0.0);
        let w = Vect::<2>::new(0.6, 0.0);
        let f = FluxKind::Hllc.flux(&g, &l, &r, &w, &n);
        assert!(f.rho.abs() < 1e-15, "{f:?}");
        assert!(
            (f.mom[0] - 0.4).abs() < 1e-15 && f.mom[1].abs() < 1e-15,
            "{f:?}"
        );
        assert!((f.energy - 0.4 * 0.6).abs() < 1e-15, "{f:?}");
        let fr = Rusanov.flux(&g, &l, &r, &w, &n);
        assert!(fr.rho.abs() > 0.1, "{fr:?}");
        // A non-positive face state (possible at an unlimited face) gets
        // Rusanov's finite flux, not a NaN.
        let bad = Cons {
            rho: 1.0,
            mom: Vect::<2>::new(0.0, 0.0),
            energy: -0.1,
        };
        let f = FluxKind::Hllc.flux(&g, &bad, &a, &w, &n);
        assert!(f.is_finite(), "{f:?}");
        assert_eq!(f, Rusanov.flux(&g, &bad, &a, &w, &n));
    }
}
