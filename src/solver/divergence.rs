//! The pair quadrature of the SPH-ALE divergence (issue 18 item 5, SCHEME.md §2,
//! "Above order two"): which flux a pair carries in
//! `d(V_i U_i)/dt = − Σ_j A_ij (G_ij − H_i·n_ij)`.
//!
//! **Why the midpoint flux caps the order at two.** With the exact flux at the
//! pair midpoints, a pair `j` and its mirror `j'` (`r_j' − r_i = −δ`) of a
//! symmetric lattice contribute, along the line through them,
//! `A n·(F(r_i + δ/2) − F(r_i − δ/2))`: a centred difference of span `δ`,
//! `δ·∇F + (δ·∇)³F/24 + O(|δ|⁵)`. The cubic term is a kernel-sum constant times
//! `h²` (on a lattice with `σ = 2`, `Σ_j V_j |∇W_ij| (δ_x)³ n_x /24 ≈ 0.159 Δ²`
//! against the first moment `0.9991`), so the scheme is second order whatever
//! the reconstruction degree: the paper's order ceiling.
//!
//! **Richardson pair flux** (`scheme.divergence = "richardson"`). The span-`2·(δ/2)`
//! difference of the particle values, `F(r_i + δ) − F(r_i − δ)`, has the same
//! expansion with `8×` the cubic term, so
//! `(4/3)(F(r_i + δ/2) − F(r_i − δ/2)) − (1/6)(F(r_i + δ) − F(r_i − δ))`
//! `= δ·∇F + O(|δ|⁵)`. Per pair this is the flux
//!
//! ```text
//! G̃_ij = G_ij + (1/6) [H(U_L, w_ij) + H(U_R, w_ij) − H(U_i, w_ij) − H(U_j, w_ij)]·n_ij
//! ```
//!
//! i.e. the central part `½(H_L + H_R)·n` extrapolated by a third of its excess
//! over the particles' mean `½(H_i + H_j)·n`; the Rusanov dissipation is left as
//! it is. The bracket is symmetric in `i ↔ j` and `n_ji = −n_ij`, so the pair
//! term stays antisymmetric (the scheme stays conservative), and it vanishes for
//! a uniform state (the flux-difference form's constant-state property holds).
//! Faces of degree 0 (`U_L = U_i`, `U_R = U_j`) have no correction, so the MOOD
//! parachute is Vila's scheme unchanged. The first moment (`0.9991 I` on a
//! lattice) is not changed, and on a disordered cloud the even moments of the
//! pair sums do not vanish, so the cancellation is a lattice (symmetric-stencil)
//! property, as the ceiling is.
//!
//! **First-moment normalisation** (`"richardson-normalised"`). The pair sums'
//! first moment `K_i = Σ_j V_j ∇W_ij ⊗ (r_j − r_i)` is `0.9991 I` on a lattice, not
//! `I`: every rate of an unsteady flow is 0.09 % slow, an error that does not
//! shrink with `h` (the vortex lags by 2.5e−3 at t = 2). This value also replaces
//! every pair vector `A_ij n_ij` by `½(B_i + B_j) A_ij n_ij` with `B_i = K_i⁻¹`
//! (the renormalised kernel gradient; a fixed particle takes its partner's `B`,
//! a singular `K_i` gives `B_i = I`), before `g_i`, the volume rate and the
//! fluxes use them, so conservation and the constant state are kept. On a
//! lattice `B_i = I/0.9991`: a steady solution does not move.

use crate::solver::neighbors::Pair;
use crate::solver::physics::{Cons, IdealGas, Vect};
use nalgebra::SMatrix;
use serde::{Deserialize, Serialize};

/// Which flux a pair carries in the SPH-ALE sum (`scheme.divergence`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum Divergence {
    /// The numerical flux at the pair midpoint, `G_ij` (paper eq. 3). Default.
    #[default]
    Midpoint,
    /// `G_ij` plus the Richardson correction of the module docs.
    Richardson,
    /// [`Self::Richardson`] with the pair vectors normalised by the first
    /// moment of the pair sums ([`normalise`]).
    RichardsonNormalised,
}

impl Divergence {
    /// True for the default (kept out of serialised scenes).
    pub fn is_default(&self) -> bool {
        *self == Self::default()
    }

    /// The correction added to the pair flux `G_ij` of a face of degree `k`:
    /// zero for [`Self::Midpoint`] and for `k = 0`, else
    /// `(1/6) [H(U_L) + H(U_R) − H(U_i) − H(U_j)]·n` in the frame `w`
    /// (module docs). `left`/`right` are the reconstructed states at the
    /// midpoint, `ui`/`uj` the particles' states.
    /// True when the pair vectors are normalised by the first moment ([`normalise`]).
    pub fn normalises(&self) -> bool {
        *self == Self::RichardsonNormalised
    }

    #[allow(clippy::too_many_arguments)]
    #[inline]
    pub fn correction<const D: usize>(
        self,
        gas: &IdealGas,
        k: usize,
        left: &Cons<D>,
        right: &Cons<D>,
        ui: &Cons<D>,
        uj: &Cons<D>,
        w: &Vect<D>,
        n: &Vect<D>,
    ) -> Option<Cons<D>> {
        if self == Self::Midpoint || k == 0 {
            return None;
        }
        let mid = gas.flux_moving(left, w, n) + gas.flux_moving(right, w, n);
        let ends = gas.flux_moving(ui, w, n) + gas.flux_moving(uj, w, n);
        Some((mid - ends) * (1.0 / 6.0))
    }
}

/// `B_i = K_i⁻¹` with `K_i = Σ_j V_j ∇W_ij ⊗ (r_j − r_i) = Σ_j (A_ij / 2V_i) n_ij ⊗ (r_j − r_i)`
/// (the first moment of the pair sums, module docs), from the pairs, their
/// `A_ij` and `n_ij`; the identity where `K_i` is singular or not finite. With
/// it `Σ_j V_j (f_j − f_i) B_i ∇W_ij = ∇f` for every linear `f`.
pub fn moment_inverses<const D: usize>(
    pairs: &[Pair],
    pos: &[Vect<D>],
    vol: &[f64],
    a: &[f64],
    n: &[Vect<D>],
) -> Vec<SMatrix<f64, D, D>> {
    let mut k = vec![SMatrix::<f64, D, D>::zeros(); pos.len()];
    for (pk, pr) in pairs.iter().enumerate() {
        // n_ji ⊗ (r_i − r_j) = n_ij ⊗ (r_j − r_i): the same matrix at both ends.
        let m = n[pk] * (pos[pr.j] - pos[pr.i]).transpose() * (0.5 * a[pk]);
        k[pr.i] += m / vol[pr.i];
        k[pr.j] += m / vol[pr.j];
    }
    k.into_iter()
        .map(|m| {
            m.try_inverse()
                .filter(|b| b.iter().all(|x| x.is_finite()))
                .unwrap_or_else(SMatrix::identity)
        })
        .collect()
}

/// Replaces every pair vector `A_ij n_ij` by `½(B_i + B_j) A_ij n_ij`
/// ([`moment_inverses`]; a fixed particle takes its partner's `B`), keeping `A_ij`
/// its length and `n_ij` its direction. Symmetric in `i ↔ j`, so the pair terms
/// stay antisymmetric.
pub fn normalise<const D: usize>(
    pairs: &[Pair],
    pos: &[Vect<D>],
    vol: &[f64],
    fixed: &[bool],
    a: &mut [f64],
    n: &mut [Vect<D>],
) {
    let b = moment_inverses(pairs, pos, vol, a, n);
    for (pk, pr) in pairs.iter().enumerate() {
        let bi = if fixed[pr.i] { b[pr.j] } else { b[pr.i] };
        let bj = if fixed[pr.j] { bi } else { b[pr.j] };
        let v = (bi + bj) * n[pk] * (0.5 * a[pk]);
        let len = v.norm();
        if len > 0.0 && len.is_finite() {
            a[pk] = len;
            n[pk] = v / len;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::solver::physics::Prim;

    fn state(rho: f64, u: f64, v: f64, p: f64) -> Cons<2> {
        IdealGas::default().to_cons(&Prim {
            rho,
            vel: Vect::<2>::new(u, v),
            p,
        })
    }

    /// The 1D quadrature identity behind the option: with exact values,
    /// `(4/3)(f(x+δ/2) − f(x−δ/2)) − (1/6)(f(x+δ) − f(x−δ)) = δ f'(x)` for a
    /// quartic, and the midpoint difference alone misses by `δ³ f'''/24`.
    #[test]
    fn richardson_combination_is_exact_for_quartics() {
        let f = |x: f64| 0.3 - 1.1 * x + 0.7 * x * x + 2.0 * x.powi(3) - 0.9 * x.powi(4);
        let df = |x: f64| -1.1 + 1.4 * x + 6.0 * x * x - 3.6 * x.powi(3);
        let (x, d) = (0.37, 0.05);
        let mid = f(x + d / 2.0) - f(x - d / 2.0);
        let rich = 4.0 / 3.0 * mid - (f(x + d) - f(x - d)) / 6.0;
        assert!((rich - d * df(x)).abs() < 1e-14, "{}", rich - d * df(x));
        let miss = mid - d * df(x);
        let f3 = 12.0 - 21.6 * x;
        assert!((miss - d.powi(3) * f3 / 24.0).abs() < 1e-9 * d.powi(3));
    }

    /// `B_i` reproduces the gradient of a linear field on a disordered cloud
    /// (any transposition or a missing inverse fails), and on a lattice it is
    /// the scalar `1/0.9991`.
    #[test]
    fn moment_inverse_gives_exact_linear_gradients() {
        use crate::solver::kernel::{CubicSpline, Kernel};
        let k = CubicSpline;
        let (m, dx) = (12, 0.1);
        let mut seed = 5u64;
        let mut rnd = move || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        for amp in [0.0, 0.35] {
            let mut pos = Vec::new();
            for i in 0..m {
                for j in 0..m {
                    pos.push(Vect::<2>::new(
                        (i as f64 + amp * rnd()) * dx,
                        (j as f64 + amp * 0.7 * rnd()) * dx,
                    ));
                }
            }
            let vol = vec![dx * dx; pos.len()];
            let h = 2.0 * dx;
            let (mut pairs, mut a, mut n) = (Vec::new(), Vec::new(), Vec::new());
            for i in 0..pos.len() {
                for j in i + 1..pos.len() {
                    let d = pos[j] - pos[i];
                    let r = d.norm();
                    if r < 2.0 * h {
                        pairs.push(Pair { i, j });
                        a.push(2.0 * vol[i] * vol[j] * -k.d_dr(r, h, 2));
                        n.push(d / r);
                    }
                }
            }
            let b = moment_inverses(&pairs, &pos, &vol, &a, &n);
            let f = |x: &Vect<2>| 0.3 + 1.7 * x[0] - 0.6 * x[1];
            let mut grad = vec![Vect::<2>::zeros(); pos.len()];
            for (pk, pr) in pairs.iter().enumerate() {
                let df = f(&pos[pr.j]) - f(&pos[pr.i]);
                grad[pr.i] += b[pr.i] * n[pk] * (0.5 * a[pk] / vol[pr.i] * df);
                grad[pr.j] += b[pr.j] * n[pk] * (0.5 * a[pk] / vol[pr.j] * df);
            }
            let c = 5 * m + 5;
            let g = grad[c];
            assert!((g - Vect::<2>::new(1.7, -0.6)).norm() < 1e-12, "{amp}: {g}");
            if amp == 0.0 {
                let s = b[c][(0, 0)];
                assert!((s - 1.0 / 0.999100206588479).abs() < 1e-9, "{s}");
                assert!(b[c][(0, 1)].abs() < 1e-12);
            } else {
                // Disorder: B is not a scalar, so the check above is not trivial.
                assert!((b[c][(0, 0)] - b[c][(1, 1)]).abs() > 1e-3);
            }
        }
    }

    /// Antisymmetric (`i ↔ j`, `n → −n`), zero for a uniform state and for
    /// degree-0 faces, and the midpoint default adds nothing.
    #[test]
    fn correction_is_antisymmetric_and_vanishes_when_it_should() {
        let g = IdealGas::default();
        let (a, b) = (state(1.0, 0.3, -0.2, 1.0), state(0.8, -0.1, 0.1, 0.7));
        let (l, r) = (state(0.93, 0.2, -0.1, 0.9), state(0.88, 0.05, 0.0, 0.85));
        let n = Vect::<2>::new(0.6, 0.8);
        let w = Vect::<2>::new(0.1, -0.05);
        let rich = Divergence::Richardson;
        let c1 = rich.correction(&g, 2, &l, &r, &a, &b, &w, &n).unwrap();
        let c2 = rich.correction(&g, 2, &r, &l, &b, &a, &w, &(-n)).unwrap();
        assert!(c1.max_abs() > 1e-3);
        assert!((c1 + c2).max_abs() < 1e-15);
        let c0 = rich.correction(&g, 2, &a, &a, &a, &a, &w, &n).unwrap();
        assert_eq!(c0.max_abs(), 0.0);
        assert!(rich.correction(&g, 0, &l, &r, &a, &b, &w, &n).is_none());
        let mid = Divergence::Midpoint;
        assert!(mid.correction(&g, 3, &l, &r, &a, &b, &w, &n).is_none());
    }
}
