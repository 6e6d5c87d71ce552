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
//!
//! **Moment-consistent pair vectors** (`"moments"`, issue 27; an experiment,
//! docs/studies.md § pair quadrature beyond the first moment). On a disordered
//! cloud the normalisation above makes the first moment exact but leaves the
//! second and third moments of the pair sums wrong by `O(h)` and `O(h²)`, which
//! caps the order at two whatever the reconstruction. This value keeps the
//! midpoint flux (no Richardson term) and replaces every pair vector
//! `a_ij = A_ij n_ij` by `a_ij + δ_ij`, the smallest correction (in the norm
//! `Σ |δ_ij|² / A_ij²`) for which, at every moving particle `i` and for every
//! component `c` and monomial `α` with `1 ≤ |α| ≤ m` (`m` the scheme's degree, at
//! least 1),
//!
//! ```text
//! (1/V_i) Σ_j a_ij^c (r_ij − r_i)^α = δ_{α,e_c},   r_ij = (r_i + r_j)/2,
//! ```
//!
//! so `(1/V_i) Σ_j a_ij·(F(r_ij) − F(r_i)) = ∇·F(r_i)` for every flux `F` whose
//! components are polynomials of degree `≤ m`. The correction is antisymmetric
//! (`δ_ji = −δ_ij`: the scheme stays conservative and keeps constant states); it
//! solves `(C W Cᵀ) λ = t − C a⁰`, `δ = W Cᵀ λ`, by conjugate gradients with a
//! block-Jacobi preconditioner (one `M × M` block per particle, `M` monomials;
//! the same matrix for every component), sequentially so the result does not
//! depend on the number of threads. It is computed with the geometry: once for
//! fixed (Eulerian) particles, every stage for moving ones.
//!
//! At degree 3 this fails: zero third moments need pairs of negative weight, so
//! some corrected vectors point from `j` to `i` and the Riemann flux's
//! dissipation acts against the pair (cubic disordered Ringleb diverges).
//! **`"richardson-moments"`** keeps the Richardson flux instead, whose
//! quadrature `(4/3)(F(r_ij) − F_i) − (1/6)(F_j − F_i)` weighs a degree-`k`
//! moment by `4/3 − 2^k/6` against the midpoint's: the third moments vanish on
//! any cloud, so fitting the first and second (rows scaled by that factor)
//! makes the pair sums exact for cubic fluxes, with no vector turned. At a
//! particle whose kernel support is cut by a free edge (Shepard sum
//! `V_i W_ii + Σ_j V_j W_ij < 0.8`, ghosts counted) only the first moments are
//! fitted (docs/studies.md § moment-consistent pair vectors).

use crate::solver::mls;
use crate::solver::neighbors::{Pair, PairList};
use crate::solver::physics::{Cons, IdealGas, Vect};
use nalgebra::{DMatrix, DVector, SMatrix};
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
    /// The midpoint flux with moment-consistent pair vectors
    /// ([`moment_consistent`], module docs).
    Moments,
    /// [`Self::Richardson`] with pair vectors that make the Richardson
    /// quadrature's first and second moments exact ([`moment_consistent`],
    /// module docs).
    RichardsonMoments,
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

    /// Whether the pair vectors are made moment-consistent
    /// ([`moment_consistent`]).
    pub fn fits_moments(&self) -> bool {
        matches!(self, Self::Moments | Self::RichardsonMoments)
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
        if matches!(self, Self::Midpoint | Self::Moments) || k == 0 {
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

/// What [`moment_consistent`] reached: the largest constraint residual
/// `|(1/V_i) Σ_j a_ij^c ((r_ij − r_i)/h_i)^α h_i − δ_{α,e_c}|` over moving
/// particles, components and monomials, and the conjugate-gradient iterations
/// (summed over components).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct MomentFit {
    /// Largest residual after the correction.
    pub residual: f64,
    /// The same before it (the moment error of the kernel pair sums).
    pub residual_before: f64,
    /// Conjugate-gradient iterations.
    pub iterations: usize,
    /// Passes over the pair list the fit made (its machine-independent cost:
    /// the caller counts `pair_sweeps × pairs` geometry evaluations).
    #[serde(default)]
    pub pair_sweeps: u64,
}

/// Replaces every pair vector `A_ij n_ij` by the moment-consistent one of the
/// module docs (`"moments"`): exact pair-sum divergences of polynomial fluxes of
/// degree `≤ m` at every particle that is not `fixed`. `h` scales the monomials
/// (`((r_ij − r_i)/h_i)^α`), which leaves the minimiser unchanged. With
/// `richardson` the moments are those of the Richardson quadrature
/// (`"richardson-moments"`: degrees 1 and 2 fitted, the third vanish). Where
/// `full[i]` is false (a kernel support cut by a free edge) only the first
/// moments are fitted: higher ones there need vectors turned against their
/// pairs, and a uniform state on a cloud with a free edge then blows up within
/// ten steps (measured). A pair whose corrected vector is zero or not finite
/// keeps its vector.
#[allow(clippy::too_many_arguments)]
pub fn moment_consistent<const D: usize>(
    pairs: &PairList,
    pos: &[Vect<D>],
    vol: &[f64],
    h: &[f64],
    fixed: &[bool],
    full: &[bool],
    m: usize,
    richardson: bool,
    a: &mut [f64],
    n: &mut [Vect<D>],
) -> MomentFit {
    let sys = MomentSystem::new(&pairs.pairs, pos, vol, h, fixed, full, m, richardson, a);
    // Coefficients, preconditioner blocks, and per component two residuals and
    // the update; one more per iteration.
    let mut fit = MomentFit {
        pair_sweeps: 2 + 3 * D as u64,
        ..MomentFit::default()
    };
    let mut newv: Vec<Vect<D>> = (0..a.len()).map(|k| n[k] * a[k]).collect();
    let mut r = vec![0.0; sys.rows()];
    for c in 0..D {
        let acomp: Vec<f64> = newv.iter().map(|v| v[c]).collect();
        sys.residual::<D>(&acomp, c, &mut r);
        fit.residual_before = fit.residual_before.max(max_abs(&r));
        let lam = sys.solve(&mut r, &mut fit);
        for (k, v) in newv.iter_mut().enumerate() {
            v[c] += sys.correction(&lam, k);
        }
        let acomp: Vec<f64> = newv.iter().map(|v| v[c]).collect();
        sys.residual::<D>(&acomp, c, &mut r);
        fit.residual = fit.residual.max(max_abs(&r));
    }
    for (k, v) in newv.iter().enumerate() {
        let len = v.norm();
        if len > 0.0 && len.is_finite() {
            a[k] = len;
            n[k] = v / len;
        }
    }
    fit
}

fn dot(x: &[f64], y: &[f64]) -> f64 {
    x.iter().zip(y).map(|(a, b)| a * b).sum::<f64>()
}

fn max_abs(x: &[f64]) -> f64 {
    x.iter().fold(0.0f64, |acc, v| acc.max(v.abs()))
}

/// The constraints of [`moment_consistent`] for one component: `nb` rows per
/// particle (the monomials of degree 1 to `m`), the pair coefficients `C`, the
/// weights `W = A²` and the block-Jacobi preconditioner of `C W Cᵀ`.
struct MomentSystem<'a> {
    pairs: &'a [Pair],
    fixed: &'a [bool],
    nb: usize,
    /// Per pair, the coefficients of its `i` end's rows, then its `j` end's.
    coef: Vec<f64>,
    w: Vec<f64>,
    /// Inverse diagonal blocks, row-major, `nb × nb` per particle (zero for
    /// fixed particles).
    pre: Vec<f64>,
}

impl<'a> MomentSystem<'a> {
    #[allow(clippy::too_many_arguments)]
    fn new<const D: usize>(
        pairs: &'a [Pair],
        pos: &[Vect<D>],
        vol: &[f64],
        h: &[f64],
        fixed: &'a [bool],
        full: &[bool],
        m: usize,
        richardson: bool,
        a: &[f64],
    ) -> Self {
        // The Richardson quadrature weighs a degree-k moment by 4/3 − 2^k/6
        // against the midpoint's: its third moments vanish on any cloud.
        let m = if richardson {
            m.clamp(1, 2)
        } else {
            m.clamp(1, mls::MAX_DEGREE)
        };
        let factor = |k: usize| {
            if richardson {
                4.0 / 3.0 - f64::from(1u32 << k) / 6.0
            } else {
                1.0
            }
        };
        let nb = mls::basis_len(D, m) - 1;
        let degree_of = |k: usize| (1..=m).find(|&d| k < mls::basis_len(D, d)).unwrap_or(m);
        let mut coef = vec![0.0; pairs.len() * 2 * nb];
        let mut t = [0.0; mls::MAX_BASIS_LEN];
        for (k, pr) in pairs.iter().enumerate() {
            let d = pos[pr.j] - pos[pr.i];
            for (end, p, s) in [(0usize, pr.i, 1.0f64), (1, pr.j, -1.0)] {
                if fixed[p] {
                    continue;
                }
                mls::basis_values::<D>(&(d * (0.5 / h[p])), nb + 1, &mut t);
                let scale = h[p] / vol[p];
                let out = &mut coef[(2 * k + end) * nb..(2 * k + end + 1) * nb];
                for (b, o) in out.iter_mut().enumerate() {
                    let deg = degree_of(b + 1);
                    let sign = if (deg + 1) % 2 == 0 { 1.0 } else { s };
                    *o = if deg > 1 && !full[p] {
                        0.0
                    } else {
                        scale * sign * factor(deg) * t[b + 1]
                    };
                }
            }
        }
        let mut sys = MomentSystem {
            pairs,
            fixed,
            nb,
            coef,
            w: a.iter().map(|x| x * x).collect(),
            pre: Vec::new(),
        };
        sys.pre = sys.preconditioner(pos.len());
        sys
    }

    fn rows(&self) -> usize {
        self.fixed.len() * self.nb
    }

    fn end(&self, k: usize, end: usize) -> &[f64] {
        &self.coef[(2 * k + end) * self.nb..(2 * k + end + 1) * self.nb]
    }

    /// The inverse of each particle's diagonal block of `C W Cᵀ`.
    fn preconditioner(&self, npart: usize) -> Vec<f64> {
        let nb = self.nb;
        let mut blocks = vec![DMatrix::<f64>::zeros(nb, nb); npart];
        for (k, pr) in self.pairs.iter().enumerate() {
            for (end, p) in [(0usize, pr.i), (1, pr.j)] {
                let c = DVector::from_column_slice(self.end(k, end));
                blocks[p] += &c * c.transpose() * self.w[k];
            }
        }
        // Rows left out (first moments only, `full[p]` false) have no
        // coefficients: a unit diagonal keeps the block invertible; their
        // residual stays zero.
        for b in &mut blocks {
            for r in 0..nb {
                if b[(r, r)] == 0.0 {
                    b[(r, r)] = 1.0;
                }
            }
        }
        let mut pre = vec![0.0; npart * nb * nb];
        for (p, b) in blocks.into_iter().enumerate() {
            if self.fixed[p] {
                continue;
            }
            if let Some(inv) = b
                .cholesky()
                .map(|c| c.inverse())
                .filter(|inv| inv.iter().all(|x| x.is_finite()))
            {
                for r in 0..nb {
                    for c in 0..nb {
                        pre[(p * nb + r) * nb + c] = inv[(r, c)];
                    }
                }
            }
        }
        pre
    }

    /// The pair's `W Cᵀ λ`: the correction of its vector's component.
    fn correction(&self, lam: &[f64], k: usize) -> f64 {
        let (nb, pr) = (self.nb, self.pairs[k]);
        let (li, lj) = (&lam[pr.i * nb..][..nb], &lam[pr.j * nb..][..nb]);
        self.w[k] * (dot(self.end(k, 0), li) + dot(self.end(k, 1), lj))
    }

    /// `out = C W Cᵀ λ` (fixed particles' rows stay zero).
    fn apply(&self, lam: &[f64], out: &mut [f64]) {
        let nb = self.nb;
        out.iter_mut().for_each(|x| *x = 0.0);
        for (k, pr) in self.pairs.iter().enumerate() {
            let y = self.correction(lam, k);
            for (o, c) in out[pr.i * nb..][..nb].iter_mut().zip(self.end(k, 0)) {
                *o += c * y;
            }
            for (o, c) in out[pr.j * nb..][..nb].iter_mut().zip(self.end(k, 1)) {
                *o += c * y;
            }
        }
    }

    fn precondition(&self, r: &[f64], z: &mut [f64]) {
        let nb = self.nb;
        for (row, zv) in z.iter_mut().enumerate() {
            let p = row / nb;
            *zv = dot(
                &self.pre[row * nb..(row + 1) * nb],
                &r[p * nb..(p + 1) * nb],
            );
        }
    }

    /// The constraint residual `t − C a` of component `c` (zero rows for fixed
    /// particles).
    fn residual<const D: usize>(&self, acomp: &[f64], c: usize, out: &mut [f64]) {
        let nb = self.nb;
        out.iter_mut().for_each(|x| *x = 0.0);
        let target = mls::basis_index::<D>(std::array::from_fn(|q| usize::from(q == c)))
            .expect("degree-1 monomial")
            - 1;
        for p in (0..self.fixed.len()).filter(|&p| !self.fixed[p]) {
            out[p * nb + target] = 1.0;
        }
        for (k, pr) in self.pairs.iter().enumerate() {
            for (end, p) in [(0usize, pr.i), (1, pr.j)] {
                for (o, cv) in out[p * nb..(p + 1) * nb].iter_mut().zip(self.end(k, end)) {
                    *o -= cv * acomp[k];
                }
            }
        }
    }

    /// Preconditioned conjugate gradients on `C W Cᵀ λ = r` (`r` the initial
    /// residual, overwritten), to a largest residual of 1e−13 or 5 000
    /// iterations; returns `λ`.
    fn solve(&self, r: &mut [f64], fit: &mut MomentFit) -> Vec<f64> {
        let rows = r.len();
        let (mut z, mut q, mut sd) = (vec![0.0; rows], vec![0.0; rows], vec![0.0; rows]);
        let mut lam = vec![0.0; rows];
        self.precondition(r, &mut z);
        sd.copy_from_slice(&z);
        let mut rz = dot(r, &z);
        for _ in 0..5000 {
            if max_abs(r) <= 1e-13 || rz <= 0.0 {
                break;
            }
            fit.iterations += 1;
            fit.pair_sweeps += 1;
            self.apply(&sd, &mut q);
            let alpha = rz / dot(&sd, &q);
            if !alpha.is_finite() {
                break;
            }
            lam.iter_mut().zip(&sd).for_each(|(l, s)| *l += alpha * s);
            r.iter_mut().zip(&q).for_each(|(x, qv)| *x -= alpha * qv);
            self.precondition(r, &mut z);
            let rz_new = dot(r, &z);
            let beta = rz_new / rz;
            rz = rz_new;
            sd.iter_mut()
                .zip(&z)
                .for_each(|(s, zv)| *s = zv + beta * *s);
        }
        lam
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::solver::physics::Prim;

    /// A seeded generator of uniform numbers in `[−0.5, 0.5)` (an LCG).
    fn uniform_offsets(mut seed: u64) -> impl FnMut() -> f64 {
        move || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        }
    }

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
        let mut rnd = uniform_offsets(5);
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

    /// On a disordered cloud the corrected pair vectors give the exact
    /// divergence of a cubic flux at every particle that is not fixed (a wrong
    /// sign at the `j` end, a wrong scaling or a missing monomial fails), the
    /// kernel's vectors do not, and degree 1 is exact for linear fluxes only.
    #[test]
    fn moment_consistent_vectors_give_exact_polynomial_divergences() {
        use crate::solver::kernel::{CubicSpline, Kernel};
        let k = CubicSpline;
        let (m, dx) = (12, 0.1);
        let mut rnd = uniform_offsets(11);
        let mut pos = Vec::new();
        let mut fixed = Vec::new();
        for i in 0..m {
            for j in 0..m {
                pos.push(Vect::<2>::new(
                    (i as f64 + 0.35 * rnd()) * dx,
                    (j as f64 + 0.35 * rnd()) * dx,
                ));
                fixed.push(i < 2 || j < 2 || i >= m - 2 || j >= m - 2);
            }
        }
        let vol: Vec<f64> = (0..pos.len())
            .map(|_| dx * dx * (1.0 + 0.1 * rnd()))
            .collect();
        let h = vec![2.0 * dx; pos.len()];
        let full = vec![true; pos.len()];
        let (mut pairs, mut a0, mut n0) = (Vec::new(), Vec::new(), Vec::new());
        for i in 0..pos.len() {
            for j in i + 1..pos.len() {
                let d = pos[j] - pos[i];
                let r = d.norm();
                if r < 2.0 * h[i] {
                    pairs.push(Pair { i, j });
                    a0.push(2.0 * vol[i] * vol[j] * -k.d_dr(r, h[i], 2));
                    n0.push(d / r);
                }
            }
        }
        let list = PairList {
            pairs,
            start: Vec::new(),
            of: Vec::new(),
            lower: Vec::new(),
        };
        let cubic = |x: &Vect<2>| {
            Vect::<2>::new(
                0.2 + x[0] - 0.5 * x[1] * x[1] + 0.7 * x[0] * x[0] * x[1] - 0.3 * x[0].powi(3),
                -0.1 + 0.4 * x[0] * x[1] + 0.9 * x[1].powi(3) - 0.6 * x[0] * x[1] * x[1],
            )
        };
        let div_cubic = |x: &Vect<2>| {
            1.0 + 1.4 * x[0] * x[1] - 0.9 * x[0] * x[0] + 0.4 * x[0] + 2.7 * x[1] * x[1]
                - 1.2 * x[0] * x[1]
        };
        let linear =
            |x: &Vect<2>| Vect::<2>::new(0.3 + 1.7 * x[0] - 0.2 * x[1], 0.5 * x[0] - 0.8 * x[1]);
        let div_linear = |_: &Vect<2>| 1.7 - 0.8;
        // Largest error of the pair-sum divergence over the particles not fixed.
        // `rich`: the Richardson quadrature (4/3)(F(r_ij) − F_i) − (1/6)(F_j − F_i).
        let worst_q = |rich: bool,
                       a: &[f64],
                       n: &[Vect<2>],
                       f: &dyn Fn(&Vect<2>) -> Vect<2>,
                       df: &dyn Fn(&Vect<2>) -> f64| {
            let (wm, wp) = if rich {
                (4.0 / 3.0, -1.0 / 6.0)
            } else {
                (1.0, 0.0)
            };
            let mut div = vec![0.0; pos.len()];
            for (pk, pr) in list.pairs.iter().enumerate() {
                let mid = f(&((pos[pr.i] + pos[pr.j]) * 0.5));
                let (fi, fj) = (f(&pos[pr.i]), f(&pos[pr.j]));
                let v = n[pk] * a[pk];
                div[pr.i] += v.dot(&((mid - fi) * wm + (fj - fi) * wp)) / vol[pr.i];
                div[pr.j] -= v.dot(&((mid - fj) * wm + (fi - fj) * wp)) / vol[pr.j];
            }
            (0..pos.len())
                .filter(|&p| !fixed[p])
                .map(|p| (div[p] - df(&pos[p])).abs())
                .fold(0.0f64, f64::max)
        };
        let worst = |a: &[f64],
                     n: &[Vect<2>],
                     f: &dyn Fn(&Vect<2>) -> Vect<2>,
                     df: &dyn Fn(&Vect<2>) -> f64| worst_q(false, a, n, f, df);
        assert!(worst(&a0, &n0, &cubic, &div_cubic) > 1e-2);
        let (mut a, mut n) = (a0.clone(), n0.clone());
        let fit = moment_consistent(
            &list, &pos, &vol, &h, &fixed, &full, 3, false, &mut a, &mut n,
        );
        assert!(fit.residual < 1e-11, "{fit:?}");
        assert!(fit.residual_before > 1e-2, "{fit:?}");
        assert!(fit.iterations > 0);
        let e = worst(&a, &n, &cubic, &div_cubic);
        assert!(e < 1e-9, "{e}");
        // Degree 1: linear fluxes exact, cubic ones not.
        let (mut a1, mut n1) = (a0.clone(), n0.clone());
        let fit1 = moment_consistent(
            &list, &pos, &vol, &h, &fixed, &full, 1, false, &mut a1, &mut n1,
        );
        assert!(fit1.residual < 1e-11, "{fit1:?}");
        assert!(worst(&a1, &n1, &linear, &div_linear) < 1e-10);
        assert!(worst(&a1, &n1, &cubic, &div_cubic) > 1e-3);
        // The correction is small against the vectors it corrects.
        // Zero third moments need pairs of negative weight: some corrected
        // vectors point from j to i (why the midpoint form fails at degree 3).
        let against = |a: &[f64], n: &[Vect<2>]| {
            (0..a.len())
                .filter(|&k| a[k] * n[k].dot(&(pos[list.pairs[k].j] - pos[list.pairs[k].i])) < 0.0)
                .count()
        };
        assert!(against(&a, &n) > 0);
        // The Richardson form: degree 2 fitted, cubic fluxes exact, no pair
        // turned against its direction here, and the kernel's vectors miss.
        assert!(worst_q(true, &a0, &n0, &cubic, &div_cubic) > 1e-2);
        let (mut ar, mut nr) = (a0.clone(), n0.clone());
        let fitr = moment_consistent(
            &list, &pos, &vol, &h, &fixed, &full, 3, true, &mut ar, &mut nr,
        );
        assert!(fitr.residual < 1e-11, "{fitr:?}");
        let e = worst_q(true, &ar, &nr, &cubic, &div_cubic);
        assert!(e < 1e-9, "{e}");
        assert!(worst_q(false, &ar, &nr, &cubic, &div_cubic) > 1e-3);
        assert_eq!(against(&ar, &nr), 0);
    }
}
