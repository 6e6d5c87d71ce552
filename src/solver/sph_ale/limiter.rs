//! The slope-limited linear level of `scheme.fallback = "limited"` (not in the
//! paper; issue 26, item 3): the second-order, monotone fallback between the
//! MLS candidate and Vila's first-order parachute.
//!
//! A particle at this level reconstructs its face states in the primitive
//! variables `W = (ρ, u, p)` from its degree-1 MLS fit (the fit's slopes of
//! the reconstructed variables, taken to `W` by the chain rule at the particle
//! when they are conservative), with each variable's slope scaled by the
//! limiter of Barth & Jespersen (AIAA 89-0366, 1989), the pair neighbours as
//! the cell's neighbours and the pair midpoints as its faces:
//!
//! ```text
//! W_i(r_ij) = W_i + α_i ⊙ Σ_{l=1..D} g_l p_l(δ_ij/h_i),   δ_ij = (r_j − r_i)/2,
//! α_i,v     = min over pairs j of φ(Δ_ij,v),  Δ_ij,v = (Σ_l g_l p_l(δ_ij/h_i))_v,
//! φ(Δ)      = min(1, (M_v − X_i,v)/Δ)  for Δ > 0,
//!             min(1, (m_v − X_i,v)/Δ)  for Δ < 0,   1 for Δ = 0,
//! ```
//!
//! with `[m_v, M_v]` the range of variable `v` over the particle and its pair
//! neighbours. Every face value then lies within that range, so face density
//! and pressure stay positive, and the level is exact for linear data whose
//! extremes are attained among the neighbours.

use crate::solver::neighbors::PairList;
use crate::solver::physics::{Cons, IdealGas, Prim, Vect};
use crate::solver::settings::ReconVars;

/// `(ρ, u, p)` packed in a [`Cons`] (the layout of primitive reconstruction).
#[inline(always)]
pub(super) fn pack<const D: usize>(w: &Prim<D>) -> Cons<D> {
    Cons {
        rho: w.rho,
        mom: w.vel,
        energy: w.p,
    }
}

/// The slopes `g_l` of the primitive variables `(ρ, u, p)` (packed) at a
/// particle with primitive state `w`, from the degree-1 coefficients `c` of
/// the reconstructed variables `recon`: the coefficients themselves for
/// primitive reconstruction; for conservative `(ρ, ρu, ρE)` the chain rule,
/// `∂ρ = ∂ρ`, `∂u = (∂(ρu) − u ∂ρ)/ρ`, `∂p = (γ − 1)(∂(ρE) − u·∂(ρu) + ½|u|² ∂ρ)`.
pub(super) fn primitive_slopes<const D: usize>(
    gas: &IdealGas,
    recon: ReconVars,
    w: &Prim<D>,
    c: &[Cons<D>],
) -> [Cons<D>; D] {
    std::array::from_fn(|l| match recon {
        ReconVars::Primitive => c[l],
        ReconVars::Conservative => {
            let g = &c[l];
            let u = &w.vel;
            Cons {
                rho: g.rho,
                mom: (g.mom - u * g.rho) / w.rho,
                energy: (gas.gamma - 1.0)
                    * (g.energy - u.dot(&g.mom) + 0.5 * u.norm_squared() * g.rho),
            }
        }
    })
}

/// Component `k` of a state: 0 `ρ`, `1..=D` the momentum (or velocity) axes,
/// `D + 1` the energy (or pressure).
#[inline(always)]
fn comp<const D: usize>(c: &Cons<D>, k: usize) -> f64 {
    if k == 0 {
        c.rho
    } else if k <= D {
        c.mom[k - 1]
    } else {
        c.energy
    }
}

#[inline(always)]
fn comp_mut<const D: usize>(c: &mut Cons<D>, k: usize) -> &mut f64 {
    if k == 0 {
        &mut c.rho
    } else if k <= D {
        &mut c.mom[k - 1]
    } else {
        &mut c.energy
    }
}

/// The component-wise product `a ⊙ b`.
#[inline(always)]
pub(super) fn hadamard<const D: usize>(a: &Cons<D>, b: &Cons<D>) -> Cons<D> {
    Cons {
        rho: a.rho * b.rho,
        mom: a.mom.component_mul(&b.mom),
        energy: a.energy * b.energy,
    }
}

/// The linear increment `Σ_{l=1..D} c_l t_l` of the degree-1 coefficients
/// `c` (`c[l − 1]` multiplies the monomial `x_l`, the basis order of
/// [`crate::solver::mls::basis_values`]) at the monomial values `t`.
#[inline(always)]
pub(super) fn linear_increment<const D: usize>(c: &[Cons<D>], t: &[f64]) -> Cons<D> {
    let mut d = Cons::zero();
    for (cl, tl) in c.iter().zip(t).take(D) {
        d += *cl * *tl;
    }
    d
}

/// The Barth–Jespersen factors `α_i` (one per variable, in [0, 1]) of
/// particle `i` with values `xi`, slopes `g` (its `D` slopes, scaled by
/// `h_i`) and neighbour values `x(j)`, over its pairs in `pairs` at positions
/// `pos`.
pub(super) fn barth_jespersen<const D: usize>(
    i: usize,
    xi: &Cons<D>,
    x: impl Fn(usize) -> Cons<D>,
    g: &[Cons<D>],
    pairs: &PairList,
    pos: &[Vect<D>],
    h: f64,
) -> Cons<D> {
    let (mut lo, mut hi) = (*xi, *xi);
    pairs.for_each_of(i, |_, j, _| {
        let xj = x(j);
        for k in 0..D + 2 {
            let v = comp(&xj, k);
            let l = comp_mut(&mut lo, k);
            *l = l.min(v);
            let m = comp_mut(&mut hi, k);
            *m = m.max(v);
        }
    });
    let mut alpha = Cons {
        rho: 1.0,
        mom: Vect::<D>::repeat(1.0),
        energy: 1.0,
    };
    pairs.for_each_of(i, |_, j, _| {
        let t = (pos[j] - pos[i]) * (0.5 / h);
        let d = linear_increment(g, t.as_slice());
        for k in 0..D + 2 {
            let dk = comp(&d, k);
            let room = if dk > 0.0 {
                comp(&hi, k) - comp(xi, k)
            } else if dk < 0.0 {
                comp(&lo, k) - comp(xi, k)
            } else {
                continue;
            };
            let a = comp_mut(&mut alpha, k);
            *a = a.min((room / dk).clamp(0.0, 1.0));
        }
    });
    alpha
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::solver::neighbors::Pair;

    /// A chain of particles at `x_k = k` with pairs between neighbours.
    fn chain(n: usize) -> (Vec<Vect<1>>, PairList) {
        let pos: Vec<Vect<1>> = (0..n).map(|k| Vect::<1>::new(k as f64)).collect();
        let pairs: Vec<Pair> = (0..n - 1).map(|k| Pair { i: k, j: k + 1 }).collect();
        (pos, PairList::from_pairs(pairs, n))
    }

    fn state(v: f64) -> Cons<1> {
        Cons {
            rho: v,
            mom: Vect::<1>::new(-v),
            energy: 2.0 * v,
        }
    }

    #[test]
    fn linear_data_is_not_limited_and_extrema_are_flattened() {
        let (pos, pairs) = chain(5);
        let h = 2.0;
        // Linear data: the slope × h is the coefficient of p_1 = x/h.
        let x: Vec<Cons<1>> = (0..5).map(|k| state(1.0 + 0.5 * k as f64)).collect();
        let c = [state(0.5 * h)];
        let a = barth_jespersen(2, &x[2], |j| x[j], &c, &pairs, &pos, h);
        assert_eq!((a.rho, a.mom[0], a.energy), (1.0, 1.0, 1.0));
        // A local maximum at particle 2: no room above, the slope is cut to 0.
        let mut y = x.clone();
        y[2] = state(10.0);
        let a = barth_jespersen(2, &y[2], |j| y[j], &c, &pairs, &pos, h);
        assert_eq!(a.rho, 0.0);
        assert_eq!(a.energy, 0.0);
    }

    #[test]
    fn a_steep_slope_is_cut_so_the_face_values_stay_in_the_neighbours_range() {
        let (pos, pairs) = chain(3);
        let h = 1.0;
        let x = [state(0.0), state(1.0), state(2.0)];
        // Slope 8 per unit: the midpoint value 1 + 8 · 0.5 = 5 would overshoot 2.
        let c = [state(8.0)];
        let a = barth_jespersen(1, &x[1], |j| x[j], &c, &pairs, &pos, h);
        assert!((a.rho - 0.25).abs() < 1e-15, "{}", a.rho);
        for j in [0, 2] {
            let t = (pos[j] - pos[1]) * (0.5 / h);
            let face = x[1] + hadamard(&a, &linear_increment(&c, t.as_slice()));
            assert!((0.0..=2.0).contains(&face.rho), "{face:?}");
            assert!((0.0..=4.0).contains(&face.energy), "{face:?}");
            assert!((-2.0..=0.0).contains(&face.mom[0]), "{face:?}");
        }
    }

    #[test]
    fn conservative_slopes_are_taken_to_primitive_ones_by_the_chain_rule() {
        let gas = IdealGas::new(1.4).unwrap();
        // W(x) = (2 + 0.1x, 0.5 − 0.2x, 1 + 0.3x): the slopes of U(W(x)) at 0
        // by central differences, against the chain rule.
        let w_at = |x: f64| Prim::<1> {
            rho: 2.0 + 0.1 * x,
            vel: Vect::<1>::new(0.5 - 0.2 * x),
            p: 1.0 + 0.3 * x,
        };
        let e = 1e-6;
        let du = (gas.to_cons(&w_at(e)) - gas.to_cons(&w_at(-e))) * (0.5 / e);
        let g = primitive_slopes(&gas, ReconVars::Conservative, &w_at(0.0), &[du]);
        assert!((g[0].rho - 0.1).abs() < 1e-8, "{:?}", g[0]);
        assert!((g[0].mom[0] + 0.2).abs() < 1e-8, "{:?}", g[0]);
        assert!((g[0].energy - 0.3).abs() < 1e-8, "{:?}", g[0]);
        let same = primitive_slopes(&gas, ReconVars::Primitive, &w_at(0.0), &[du]);
        assert_eq!(same[0], du);
    }
}
