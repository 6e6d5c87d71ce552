//! AV-SPH: a uniform gas at rest on a lattice stays at rest.
//!
//! With mirror walls (the default) every particle sees a complete kernel, so the
//! pressure forces cancel by symmetry and only round-off remains. With free
//! (vacuum) edges the end particles have neighbours on one side only: their
//! summation density is short (2/3 of the interior value for a 1D lattice with
//! σ = 2) and the unbalanced pressure sum pushes them outwards, so only the
//! interior, outside the numerical domain of dependence of the edges, stays at rest.

use serde_json::{Value, json};
use sphmood::harness::run::{RunOptions, RunResult, run};
use sphmood::scene::Scene;
use sphmood::scene::setup::build;
use sphmood::solver::physics::{IdealGas, Prim};

const RHO: f64 = 1.3;
const P: f64 = 2.0;

fn uniform(dim: usize, n: usize, av: Value, steps: usize) -> Scene {
    let (min, max, state) = match dim {
        1 => (json!([0.0]), json!([1.0]), json!([RHO, 0.0, P])),
        _ => (
            json!([0.0, 0.0]),
            json!([1.0, 1.0]),
            json!([RHO, 0.0, 0.0, P]),
        ),
    };
    Scene::from_value(json!({
        "name": "uniform-rest",
        "dimension": dim,
        "particles": {"layout": "lattice", "min": min, "max": max, "n": n},
        "initial": {"type": "uniform", "state": state},
        "scheme": {"name": "av-sph", "av": av},
        "time": {"t_end": 10.0, "max_steps": steps}
    }))
    .unwrap()
}

fn go<const D: usize>(s: &Scene) -> (RunResult<D>, Vec<Prim<D>>) {
    let p0 = build::<D>(s, None).unwrap();
    let r = run(s, p0, &RunOptions::default()).unwrap();
    assert!(r.summary.failure.is_none(), "{:?}", r.summary.failure);
    assert_eq!(r.summary.steps as usize, s.time.max_steps);
    let gas = IdealGas::default();
    let w = (0..r.particles.len())
        .map(|i| gas.to_prim(&r.particles.u(i)))
        .collect();
    (r, w)
}

/// Largest speed, and the spreads of density and pressure, relative to the
/// sound speed, mean density and mean pressure.
fn deviations<const D: usize>(w: &[Prim<D>]) -> (f64, f64, f64) {
    let c = (1.4 * P / RHO).sqrt();
    let spread = |f: &dyn Fn(&Prim<D>) -> f64| {
        let (lo, hi) = w
            .iter()
            .map(f)
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| {
                (a.min(x), b.max(x))
            });
        (hi - lo) / (0.5 * (hi + lo))
    };
    let vmax = w.iter().map(|x| x.vel.norm()).fold(0.0, f64::max);
    (vmax / c, spread(&|x| x.rho), spread(&|x| x.p))
}

/// Mirror walls, 40 steps, both density forms, 1D (64 particles) and 2D (16²).
/// The spacings are powers of two, so positions and mirror images are exact and
/// the only round-off is in the pair sums. Observed: 1D exactly 0 (both forms);
/// 2D |u|/c ≤ 1.2e-15, spreads of ρ and p ≤ 5.8e-15. Bounds 1e-14 (relative to
/// c, ρ, p), round-off of sums over about 50 neighbours with margin.
#[test]
fn gas_at_rest_stays_at_rest_with_mirror_walls() {
    for density in ["summation", "continuity"] {
        let av = json!({"density": density});
        let (_, w1) = go::<1>(&uniform(1, 64, av.clone(), 40));
        let (_, w2) = go::<2>(&uniform(2, 16, av, 40));
        for (dim, (v, r, p)) in [(1, deviations(&w1)), (2, deviations(&w2))] {
            println!("{density} {dim}D: |u|/c {v:.2e}, rho spread {r:.2e}, p spread {p:.2e}");
            assert!(v < 1e-14, "{density} {dim}D: |u|/c = {v:e}");
            assert!(
                r < 1e-14 && p < 1e-14,
                "{density} {dim}D: spreads rho {r:e}, p {p:e}"
            );
        }
    }
}

/// Free (vacuum) edges, 1D lattice of 1024 particles (exact positions), 2
/// steps. Information travels at most two kernel supports per stage (density,
/// then force) and one more in the end-of-step density: 7 supports per step plus
/// one for the initial density, 15 supports of `2h ≤ 2·(2 Δx)` (allowing h to
/// double), about 0.12. So the interior [0.2, 0.8] must be at rest up to
/// round-off (observed exactly 0; bound 1e-14 c), while the end particles, which
/// start at 2/3 of the interior density, move outwards (observed after 2 steps:
/// |u| = 0.499 = 0.34 c, ρ = 0.54 ρ0).
#[test]
fn free_edges_expand_while_the_interior_stays_at_rest() {
    let s = uniform(1, 1024, json!({"edge": "vacuum"}), 2);
    let (r, w) = go::<1>(&s);
    let c = (1.4 * P / RHO).sqrt();
    let interior = (0..w.len()).filter(|&i| (0.2..=0.8).contains(&r.particles.pos[i][0]));
    let vmax = interior.map(|i| w[i].vel[0].abs()).fold(0.0, f64::max);
    assert!(vmax < 1e-14 * c, "interior |u| = {vmax:e}");
    let n = w.len();
    println!(
        "edge: u = {:.4}, {:.4}; rho/rho0 = {:.4}, {:.4}",
        w[0].vel[0],
        w[n - 1].vel[0],
        w[0].rho / RHO,
        w[n - 1].rho / RHO
    );
    assert!(
        w[0].vel[0] < -1e-2 * c && w[n - 1].vel[0] > 1e-2 * c,
        "edge velocities {} {}",
        w[0].vel[0],
        w[n - 1].vel[0]
    );
    for i in [0, n - 1] {
        let ratio = w[i].rho / RHO;
        assert!((0.5..0.7).contains(&ratio), "edge density ratio {ratio}");
    }
}
