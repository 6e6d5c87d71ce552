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

/// Errors of a 1D Riemann-problem scene against the exact solution at time `t`.
pub fn errors_1d(scene: &Scene, p: &Particles<1>, t: f64) -> Result<Errors, String> {
    let Initial::Riemann {
        interface,
        left,
        right,
    } = &scene.initial
    else {
        return Ok(Errors::new());
    };
    let gas = IdealGas::new(scene.gamma)?;
    let ex = exact::Riemann::new(left, right, scene.gamma, *interface)?;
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
