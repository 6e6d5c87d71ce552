//! Diagnosis of a failed blast case: restarts the first-order (parachute) scheme
//! from the last accepted particles stored in a case file and reports, for a few
//! CFL numbers, the smallest pressure after one forward-Euler stage and one
//! SSP-RK3 step. Usage:
//! `cargo run --release --example blast_failure -- target/sphmood-store/blast/<case>.json`
//! (the known failure: BWP1 random cubic with the paper's density-only DMP).

use sphmood::harness::StoredCase;
use sphmood::solver::mood::detectors::{DmpVar, MoodStats};
use sphmood::solver::mood::forward_euler;
use sphmood::solver::particles::{Motion, Particles};
use sphmood::solver::physics::{IdealGas, Prim, Vect};
use sphmood::solver::settings::SchemeParams;
use sphmood::solver::sph_ale::SphAle;
use sphmood::solver::sph_ale::scheme::SphAleMood;
use sphmood::solver::time::ssp_rk3_step;

fn main() -> Result<(), String> {
    let path = std::env::args()
        .nth(1)
        .ok_or("usage: blast_failure CASE.json")?;
    let text = std::fs::read_to_string(&path).map_err(|e| format!("{path}: {e}"))?;
    // A case-store entry: {"format", "case_id", "fingerprint", "value": StoredCase}.
    let mut entry: serde_json::Value =
        serde_json::from_str(&text).map_err(|e| format!("{path}: {e}"))?;
    let case: StoredCase =
        serde_json::from_value(entry["value"].take()).map_err(|e| format!("{path}: {e}"))?;
    let prof = case
        .profile
        .ok_or(format!("{path}: the case kept no particles"))?;
    let [x, y, vol, rho, u, v, pr] = ["x", "y", "V", "rho", "u", "v", "p"].map(|c| prof.col(c));
    if x.is_empty()
        || [&y, &vol, &rho, &u, &v, &pr]
            .iter()
            .any(|c| c.len() != x.len())
    {
        return Err(format!(
            "{path}: the particle table lacks a column of x, y, V, rho, u, v, p"
        ));
    }
    let gas = IdealGas::new(1.4)?;
    let mut p = Particles::<2> {
        pos: Vec::new(),
        vol: Vec::new(),
        q: Vec::new(),
        fixed: Vec::new(),
    };
    for k in 0..x.len() {
        let cons = gas.to_cons(&Prim {
            rho: rho[k],
            vel: Vect::<2>::new(u[k], v[k]),
            p: pr[k],
        });
        p.pos.push(Vect::<2>::new(x[k], y[k]));
        p.vol.push(vol[k]);
        p.q.push(cons * vol[k]);
        p.fixed.push(false);
    }
    let minp = |x: &Particles<2>| {
        (0..x.len())
            .map(|i| gas.pressure(&x.u(i)))
            .fold(f64::INFINITY, f64::min)
    };
    println!("{} particles from {path}", p.len());
    for cfl in [0.3, 0.2, 0.15, 0.1] {
        let params = SchemeParams {
            cfl,
            degree: 0,
            cascade: Some(vec![0]),
            ..SchemeParams::default()
        };
        let mut s = SphAle::<2>::new(gas, params.clone(), Motion::Lagrangian)?;
        let dt = s.time_step(&p);
        let mut stats = MoodStats::default();
        let stage = forward_euler(&mut s, &p, dt, &mut stats);
        let mut whole = SphAleMood::<2>::new(gas, params, Motion::Lagrangian)?;
        let step = ssp_rk3_step(&mut whole, &p, dt);
        println!(
            "CFL {cfl}: dt = {dt:.4e}; one stage: {}; one SSP-RK3 step: {}",
            match &stage {
                Ok(x) => format!("min p = {:.4e}", minp(x)),
                Err(f) => format!("FAILS: {f}"),
            },
            match &step {
                Ok(x) => format!("min p = {:.4e}", minp(x)),
                Err((k, f)) => format!("FAILS at {k}: {f}"),
            }
        );
    }
    // The failed step itself: SPH-MOOD-MLS cubic stage 1, then stage 2, with the
    // DMP on density (the scene's setting) and on density and pressure.
    for dmp in [vec![DmpVar::Rho], vec![DmpVar::Rho, DmpVar::P]] {
        let params = SchemeParams {
            cfl: 0.3,
            degree: 3,
            dmp_vars: dmp.clone(),
            ..SchemeParams::default()
        };
        let mut s = SphAle::<2>::new(gas, params, Motion::Lagrangian)?;
        let dt = s.time_step(&p);
        let mut stats = MoodStats::default();
        let y1 = match forward_euler(&mut s, &p, dt, &mut stats) {
            Ok(y) => y,
            Err(f) => {
                println!("cubic, DMP {dmp:?}: stage 1 FAILS: {f}");
                continue;
            }
        };
        let y2 = forward_euler(&mut s, &y1, dt, &mut stats);
        println!(
            "cubic, DMP {dmp:?}, dt = {dt:.4e}: stage 1 accepted (min p {:.4e}); stage 2 {}; {stats:?}",
            minp(&y1),
            match &y2 {
                Ok(_) => "accepted".to_string(),
                Err(f) => format!("FAILS: {f}"),
            }
        );
        if let Err(f) = &y2 {
            // The failing particle and its neighbours in the stage-1 state.
            let k = f.particle;
            let mut near: Vec<usize> = (0..y1.len()).collect();
            let d2 = |j: usize| (y1.pos[j] - y1.pos[k]).norm_squared();
            near.sort_by(|a, b| d2(*a).total_cmp(&d2(*b)));
            for &j in near.iter().take(8) {
                let w = gas.to_prim(&y1.u(j));
                let w0 = gas.to_prim(&p.u(j));
                println!(
                    "  particle {j} at {:.2e}: V {:.3e} -> {:.3e}, rho {:.4} -> {:.4}, |v| {:.4} -> {:.4}, p {:.4} -> {:.4}",
                    d2(j).sqrt(),
                    p.vol[j],
                    y1.vol[j],
                    w0.rho,
                    w.rho,
                    w0.vel.norm(),
                    w.vel.norm(),
                    w0.p,
                    w.p
                );
            }
        }
    }
    Ok(())
}
