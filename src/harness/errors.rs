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
/// minimum), where the exact solution at time `t` sampled at the same particles
/// has no extremum of that size at `i − 1`, `i` or `i + 1` (the count stays
/// away from the exact extrema). One count per entry of `tols`; `None` for a
/// scene that is not a Riemann problem.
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
    let exact: Vec<(f64, f64)> = order
        .iter()
        .map(|&k| {
            let s = ex.at(x[k], t);
            (s.rho, s.p)
        })
        .collect();
    // An extremum of `v` at `i` (1 ≤ i < len − 1) by more than `tol`.
    let extremum = |v: &dyn Fn(usize) -> f64, i: usize, tol: f64| {
        let (a, b, c) = (v(i - 1), v(i), v(i + 1));
        b - a.max(c) > tol * b.abs() || a.min(c) - b > tol * b.abs()
    };
    let n = order.len();
    let mut counts = Vec::with_capacity(tols.len());
    for &tol in tols {
        let mut count = 0;
        for i in 1..n.saturating_sub(1) {
            let spurious = |num: &dyn Fn(usize) -> f64, exa: &dyn Fn(usize) -> f64| {
                extremum(num, i, tol)
                    && !(i.saturating_sub(1).max(1)..=(i + 1).min(n - 2))
                        .any(|j| extremum(exa, j, tol))
            };
            let num_rho = |j: usize| rho[order[j]];
            let num_p = |j: usize| p[order[j]];
            let ex_rho = |j: usize| exact[j].0;
            let ex_p = |j: usize| exact[j].1;
            if spurious(&num_rho, &ex_rho) || spurious(&num_p, &ex_p) {
                count += 1;
            }
        }
        counts.push(count);
    }
    Ok(Some(counts))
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
    fn spurious_extrema_count_oscillations_the_exact_solution_lacks() {
        let scene = crate::harness::named_scene("sod-t1", &[]).unwrap();
        let t = 0.2;
        let Initial::Riemann {
            interface,
            left,
            right,
        } = &scene.initial
        else {
            panic!("sod-t1 is a Riemann problem");
        };
        let ex = exact::Riemann::new(left, right, scene.gamma, *interface).unwrap();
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
