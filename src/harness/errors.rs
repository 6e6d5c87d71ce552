//! Error measures of a finished case against its exact solution: per
//! variable, volume-weighted norms (SCHEME.md §7; the entropy error of eq. 17).

use crate::harness::analysis::{Norms, weighted_norms};
use crate::harness::exact;
use crate::scene::{Initial, Scene};
use crate::solver::particles::Particles;
use crate::solver::physics::IdealGas;
use std::collections::BTreeMap;

/// Errors of a case against its exact solution: per variable, volume-weighted norms
/// (SCHEME.md §7). Keys: `rho`, `u`, `v`, `p`, `e` and, for Ringleb, `entropy`
/// (relative deviation of `p/ρ^γ`, eq. 17).
pub type Errors = BTreeMap<String, Norms>;

fn norms_of(errs: &BTreeMap<String, Vec<f64>>, w: &[f64]) -> Result<Errors, String> {
    errs.iter()
        .map(|(k, e)| Ok((k.clone(), weighted_norms(e, w)?)))
        .collect()
}

/// The exact solution of a 1D Riemann-problem scene (`None` for another scene).
fn riemann_of(scene: &Scene) -> Result<Option<exact::Riemann>, String> {
    let Initial::Riemann {
        interface,
        left,
        right,
    } = &scene.initial
    else {
        return Ok(None);
    };
    exact::Riemann::new(left, right, scene.gamma, *interface).map(Some)
}

/// Errors of a 1D Riemann-problem scene against the exact solution at time `t`.
pub fn errors_1d(scene: &Scene, p: &Particles<1>, t: f64) -> Result<Errors, String> {
    let Some(ex) = riemann_of(scene)? else {
        return Ok(Errors::new());
    };
    let gas = IdealGas::new(scene.gamma)?;
    let mut e: BTreeMap<String, Vec<f64>> = BTreeMap::new();
    let mut w = Vec::new();
    for i in (0..p.len()).filter(|&i| !p.fixed[i]) {
        let s = gas.to_prim(&p.u(i));
        let x = ex.at(p.pos[i][0], t);
        w.push(p.vol[i]);
        e.entry("rho".into()).or_default().push(s.rho - x.rho);
        e.entry("u".into()).or_default().push(s.vel[0] - x.u);
        e.entry("p".into()).or_default().push(s.p - x.p);
        e.entry("e".into())
            .or_default()
            .push(gas.internal_energy(s.rho, s.p) - gas.internal_energy(x.rho, x.p));
    }
    norms_of(&e, &w)
}

/// Relative amplitudes at which [`spurious_extrema_1d`] counts an extremum:
/// any oscillation above round-off, and one visible at a figure's scale.
pub const SPURIOUS_TOLS: [f64; 2] = [1e-6, 1e-3];

/// Spurious extrema of a finished 1D Riemann-problem run (issue 26): the
/// particles, in the order of `x`, whose ρ or p is a strict local extremum
/// among their two neighbours by more than `tol` of its value,
/// `φ_i − max(φ_{i−1}, φ_{i+1}) > tol |φ_i|` (or the mirror below the
/// minimum), away from the exact solution's extrema: a particle is not counted
/// for a variable within two particles of an extremal run of the exact
/// solution at time `t` sampled at the same particles ([`exact_extremal`]: a
/// strict extremum, or a plateau whose neighbours on both sides are higher, or
/// on both sides lower — the state between a contact and a shock), whatever
/// `tol`. One count per entry of `tols`; `None` for a scene that is not a
/// Riemann problem.
pub fn spurious_extrema_1d(
    scene: &Scene,
    x: &[f64],
    rho: &[f64],
    p: &[f64],
    t: f64,
    tols: &[f64],
) -> Result<Option<Vec<usize>>, String> {
    let Some(ex) = riemann_of(scene)? else {
        return Ok(None);
    };
    if x.len() != rho.len() || x.len() != p.len() {
        return Err(format!(
            "spurious extrema: {} positions, {} densities, {} pressures",
            x.len(),
            rho.len(),
            p.len()
        ));
    }
    let mut order: Vec<usize> = (0..x.len()).collect();
    order.sort_by(|&a, &b| x[a].total_cmp(&x[b]));
    // An extremum of `v` at `i` (1 ≤ i < len − 1) by more than `tol`.
    let extremum = |v: &[f64], i: usize, tol: f64| {
        let (a, b, c) = (v[i - 1], v[i], v[i + 1]);
        b - a.max(c) > tol * b.abs() || a.min(c) - b > tol * b.abs()
    };
    let n = order.len();
    let num_rho: Vec<f64> = order.iter().map(|&k| rho[k]).collect();
    let num_p: Vec<f64> = order.iter().map(|&k| p[k]).collect();
    let exact: Vec<_> = order.iter().map(|&k| ex.at(x[k], t)).collect();
    let ex_rho: Vec<f64> = exact.iter().map(|e| e.rho).collect();
    let ex_p: Vec<f64> = exact.iter().map(|e| e.p).collect();
    let (near_rho, near_p) = (exact_extremal(&ex_rho, 2), exact_extremal(&ex_p, 2));
    let mut counts = Vec::with_capacity(tols.len());
    for &tol in tols {
        let count = (1..n.saturating_sub(1))
            .filter(|&i| {
                (extremum(&num_rho, i, tol) && !near_rho[i])
                    || (extremum(&num_p, i, tol) && !near_p[i])
            })
            .count();
        counts.push(count);
    }
    Ok(Some(counts))
}

/// The particles within `reach` of an extremal run of `v` (sampled exact
/// values in the order of `x`): a maximal run of equal values (within 10⁻¹²
/// of their size) whose neighbours on both sides are both higher or both
/// lower — a strict extremum is a run of one, the state between a contact and
/// a shock a longer one. Runs at either end of `v` are not extremal.
pub fn exact_extremal(v: &[f64], reach: usize) -> Vec<bool> {
    let n = v.len();
    let mut near = vec![false; n];
    let same = |a: f64, b: f64| (a - b).abs() <= 1e-12 * a.abs().max(b.abs());
    let mut start = 0;
    while start < n {
        let mut end = start;
        while end + 1 < n && same(v[end + 1], v[start]) {
            end += 1;
        }
        if start > 0 && end + 1 < n {
            let (l, r, x) = (v[start - 1], v[end + 1], v[start]);
            if (l < x && r < x) || (l > x && r > x) {
                let lo = start.saturating_sub(reach);
                let hi = (end + reach).min(n - 1);
                near[lo..=hi].iter_mut().for_each(|b| *b = true);
            }
        }
        start = end + 1;
    }
    near
}

/// Errors of a 2D scene with a pointwise exact solution (Ringleb; the isentropic
/// vortex at time `t`), including the entropy error of eq. 17.
pub fn errors_2d(scene: &Scene, p: &Particles<2>, t: f64) -> Result<Errors, String> {
    let Some((f, _)) = exact::for_scene(scene)? else {
        return Ok(Errors::new());
    };
    let gas = IdealGas::new(scene.gamma)?;
    let mut e: BTreeMap<String, Vec<f64>> = BTreeMap::new();
    let mut w = Vec::new();
    for i in (0..p.len()).filter(|&i| !p.fixed[i]) {
        let s = gas.to_prim(&p.u(i));
        let x = f(&[p.pos[i][0], p.pos[i][1]], t)?;
        w.push(p.vol[i]);
        let s_ex = gas.entropy(x.rho, x.p);
        e.entry("entropy".into())
            .or_default()
            .push((gas.entropy(s.rho, s.p) - s_ex) / s_ex);
        e.entry("rho".into()).or_default().push(s.rho - x.rho);
        e.entry("u".into()).or_default().push(s.vel[0] - x.u);
        e.entry("v".into()).or_default().push(s.vel[1] - x.v);
        e.entry("p".into()).or_default().push(s.p - x.p);
    }
    norms_of(&e, &w)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_smeared_plateau_maximum_is_not_spurious() {
        // Toro's test 3: the density rises at the contact and falls at the
        // shock, a plateau maximum between them. A smeared copy of the exact
        // solution (a moving average) has a maximum on that plateau, which is
        // not counted; a bump on the left state (x = 0.02) is.
        let scene = crate::harness::named_scene("toro3", &[]).unwrap();
        let t = 0.012;
        let ex = riemann_of(&scene)
            .unwrap()
            .expect("toro3 is a Riemann problem");
        let x: Vec<f64> = (0..=800).map(|k| k as f64 / 800.0).collect();
        let smear = |f: &dyn Fn(f64) -> f64| -> Vec<f64> {
            (0..x.len())
                .map(|k| {
                    let (a, b) = (k.saturating_sub(4), (k + 4).min(x.len() - 1));
                    (a..=b).map(|j| f(x[j])).sum::<f64>() / (b - a + 1) as f64
                })
                .collect()
        };
        let rho = smear(&|y| ex.at(y, t).rho);
        let p = smear(&|y| ex.at(y, t).p);
        let count = |rho: &[f64]| {
            spurious_extrema_1d(&scene, &x, rho, &p, t, &SPURIOUS_TOLS)
                .unwrap()
                .unwrap()
        };
        // The smeared profile's maximum: on the plateau (flat there), made
        // strict by a small bump at the plateau's middle.
        let top = rho.iter().cloned().fold(f64::MIN, f64::max);
        let on: Vec<usize> = (0..x.len()).filter(|&k| rho[k] == top).collect();
        assert!(
            on.len() > 10 && top > 5.0,
            "a plateau maximum: {} at {top}",
            on.len()
        );
        let mut rho = rho;
        rho[on[on.len() / 2]] *= 1.0 + 1e-3;
        assert_eq!(count(&rho), vec![0, 0]);
        let mut bumped = rho.clone();
        bumped[16] *= 1.01;
        assert_eq!(count(&bumped), vec![1, 1]);
    }

    #[test]
    fn spurious_extrema_count_oscillations_the_exact_solution_lacks() {
        let scene = crate::harness::named_scene("sod-t1", &[]).unwrap();
        let t = 0.2;
        let ex = riemann_of(&scene)
            .unwrap()
            .expect("sod-t1 is a Riemann problem");
        // 401 positions on [0, 1], given out of order: the count sorts them.
        let mut x: Vec<f64> = (0..=400).map(|k| k as f64 / 400.0).collect();
        x.reverse();
        let rho0: Vec<f64> = x.iter().map(|&y| ex.at(y, t).rho).collect();
        let p0: Vec<f64> = x.iter().map(|&y| ex.at(y, t).p).collect();
        let count = |rho: &[f64], p: &[f64]| {
            spurious_extrema_1d(&scene, &x, rho, p, t, &SPURIOUS_TOLS)
                .unwrap()
                .unwrap()
        };
        // The exact solution itself: none.
        assert_eq!(count(&rho0, &p0), vec![0, 0]);
        // A bump of 1 % in ρ on the left plateau (x = 0.05): counted at both
        // amplitudes; one of 1e−5 in p: only at the first.
        let k = x.iter().position(|&y| (y - 0.05).abs() < 1e-9).unwrap();
        let mut rho = rho0.clone();
        rho[k] *= 1.01;
        assert_eq!(count(&rho, &p0), vec![1, 1]);
        let mut p = p0.clone();
        p[k] *= 1.0 + 1e-5;
        assert_eq!(count(&rho0, &p), vec![1, 0]);
        // Both at the same particle count once; a dip counts as an extremum too.
        assert_eq!(count(&rho, &p), vec![1, 1]);
        let mut dip = rho0.clone();
        dip[k] *= 0.99;
        assert_eq!(count(&dip, &p0), vec![1, 1]);
        // A monotone staircase (a smeared jump) has none.
        let stair: Vec<f64> = x.iter().map(|&y| 1.0 + (y * 40.0).floor() * 0.01).collect();
        assert_eq!(count(&stair, &p0), vec![0, 0]);
        // Extremal runs of sampled values: a plateau maximum and a strict minimum,
        // each with two particles of reach; monotone steps and end runs are not.
        let v = [1.0, 2.0, 3.0, 3.0, 3.0, 2.0, 1.0, 0.5, 1.0, 1.0, 2.0, 2.0];
        let near = exact_extremal(&v, 2);
        let want = [
            true, true, true, true, true, true, true, true, true, true, false, false,
        ];
        assert_eq!(near, want);
        assert_eq!(exact_extremal(&[1.0, 1.0, 1.0], 2), vec![false; 3]);
        // Mismatched lengths are an error; a scene without a Riemann problem is None.
        assert!(spurious_extrema_1d(&scene, &x, &rho0[1..], &p0, t, &SPURIOUS_TOLS).is_err());
        let vortex = crate::harness::named_scene("vortex", &[]).unwrap();
        assert!(
            spurious_extrema_1d(&vortex, &x, &rho0, &p0, t, &SPURIOUS_TOLS)
                .unwrap()
                .is_none()
        );
    }
}
