//! AV-SPH on the Sod shock tubes T1 and T2 (paper §4.2.1, Fig. 8) against the
//! exact Riemann solution of the independent `sphmood-reference` crate, which is
//! itself checked here against the published T1 star state.

use serde_json::{Value, json};
use sphmood::harness::run::{RunOptions, RunResult, run};
use sphmood::scene::Scene;
use sphmood::scene::setup::build;
use sphmood::solver::physics::IdealGas;
use sphmood_reference::riemann::{PrimState1, RiemannSolution};

/// Sod T1: `[0, 1]`, `n` particles, `(1,0,1) | (0.125,0,0.1)` at 0.5, t = 0.2.
fn sod_t1(n: usize, av: Value) -> Scene {
    Scene::from_value(json!({
        "name": "sod-t1-av",
        "dimension": 1,
        "particles": {"layout": "lattice", "min": [0.0], "max": [1.0], "n": n},
        "initial": {"type": "riemann", "interface": 0.5, "left": [1.0, 0.0, 1.0], "right": [0.125, 0.0, 0.1]},
        "scheme": {"name": "av-sph", "av": av},
        "time": {"t_end": 0.2}
    }))
    .unwrap()
}

/// Sod T2 (Monaghan; Liu & Liu §4.4): 320 | 80 equal-mass particles on `[−0.6, 0.6]`.
fn sod_t2(av: Value) -> Scene {
    Scene::from_value(json!({
        "name": "sod-t2-av",
        "dimension": 1,
        "particles": {"layout": "zones", "zones": [
            {"min": [-0.6], "max": [0.0], "n": 320},
            {"min": [0.0], "max": [0.6], "n": 80}
        ]},
        "initial": {"type": "riemann", "interface": 0.0, "left": [1.0, 0.0, 1.0], "right": [0.25, 0.0, 0.1795]},
        "scheme": {"name": "av-sph", "av": av},
        "time": {"t_end": 0.2}
    }))
    .unwrap()
}

fn t1_exact() -> RiemannSolution {
    RiemannSolution::new(
        PrimState1::new(1.0, 0.0, 1.0),
        PrimState1::new(0.125, 0.0, 0.1),
        1.4,
    )
    .unwrap()
}

fn t2_exact() -> RiemannSolution {
    RiemannSolution::new(
        PrimState1::new(1.0, 0.0, 1.0),
        PrimState1::new(0.25, 0.0, 0.1795),
        1.4,
    )
    .unwrap()
}

fn solve<const D: usize>(scene: &Scene) -> RunResult<D> {
    let p0 = build::<D>(scene, None).unwrap();
    let r = run(scene, p0, &RunOptions::default()).unwrap();
    assert!(r.summary.failure.is_none(), "{:?}", r.summary.failure);
    assert_eq!(r.summary.t_final, scene.time.t_end);
    r
}

/// Volume-weighted L1 errors `Σ V_i |e_i| / Σ V_i` of (ρ, u, p) against the
/// planar exact solution along the first axis (SCHEME.md §7).
fn l1<const D: usize>(r: &RunResult<D>, exact: &RiemannSolution, x0: f64, t: f64) -> [f64; 3] {
    let gas = IdealGas::default();
    let p = &r.particles;
    let (mut e, mut vsum) = ([0.0; 3], 0.0);
    for i in 0..p.len() {
        let w = gas.to_prim(&p.u(i));
        let x = exact.sample((p.pos[i][0] - x0) / t);
        let v = p.vol[i];
        e[0] += v * (w.rho - x.rho).abs();
        e[1] += v * (w.vel[0] - x.u).abs();
        e[2] += v * (w.p - x.p).abs();
        vsum += v;
    }
    e.map(|x| x / vsum)
}

/// Observed order between resolutions `n1 < n2` in 1D (SCHEME.md eq. 18).
fn order(e1: f64, e2: f64, n1: usize, n2: usize) -> f64 {
    (e1 / e2).ln() / (n2 as f64 / n1 as f64).ln()
}

#[test]
fn reference_matches_published_t1_star_state() {
    let s = *t1_exact().star();
    assert!(
        (s.p_star - 0.303_130_178_050_646_97).abs() < 1e-14,
        "{}",
        s.p_star
    );
    assert!(
        (s.u_star - 0.927_452_620_048_949_9).abs() < 1e-14,
        "{}",
        s.u_star
    );
    assert!(
        (s.rho_star_left - 0.426_319_428_178_495_4).abs() < 1e-14,
        "{}",
        s.rho_star_left
    );
    assert!(
        (s.rho_star_right - 0.265_573_711_705_307_1).abs() < 1e-14,
        "{}",
        s.rho_star_right
    );
}

/// L1(ρ) at N = 100, 200, 400, 800 (debug build: about 5 s in all).
///
/// Observed (mirror walls, summation density, σ = 2, CFL 0.3): 1.606e-2,
/// 8.205e-3, 4.076e-3, 2.019e-3, pairwise orders 0.97, 1.01, 1.01. A solution
/// with a shock and a contact converges at most at first order in L1, so the
/// test asks for order ≥ 0.9 on every pair; the ceiling on the N = 800 error is
/// 10 % above the observed value, a regression guard.
#[test]
fn t1_density_l1_converges_at_first_order() {
    let ex = t1_exact();
    let ns = [100, 200, 400, 800];
    let errs: Vec<f64> = ns
        .iter()
        .map(|&n| l1(&solve::<1>(&sod_t1(n, json!({}))), &ex, 0.5, 0.2)[0])
        .collect();
    for k in 1..ns.len() {
        let q = order(errs[k - 1], errs[k], ns[k - 1], ns[k]);
        assert!(
            q >= 0.9,
            "order {q:.3} between N = {} and {}: {errs:?}",
            ns[k - 1],
            ns[k]
        );
    }
    assert!(errs[3] < 2.2e-3, "L1(rho) at N = 800: {:.4e}", errs[3]);
}

/// Planar Sod T1 on a 2D strip of 100 × 4 particles with mirror walls on all
/// sides. The strip is only as high as the kernel support (and lower once `h`
/// grows in the rarefied gas), so the walls need images of images. They keep the
/// flow planar to round-off (observed max |v| = 8.7e-15 after 165 steps; bound
/// 1e-12), and the density error is that of a 1D run of the same spacing or
/// better (observed L1(ρ) = 1.3134e-2, identical to 100 × 6, against 1.606e-2 in
/// 1D; ceiling 1.45e-2, 10 % above). Energy: observed drift −4.4e-7 (time-step
/// error; bound 1e-6).
#[test]
fn t1_on_a_2d_strip_stays_planar() {
    let s = Scene::from_value(json!({
        "name": "sod-t1-strip", "dimension": 2,
        "particles": {"layout": "lattice", "min": [0.0, 0.0], "max": [1.0, 0.04], "n": [100, 4]},
        "initial": {"type": "riemann", "interface": 0.5, "left": [1.0, 0.0, 0.0, 1.0], "right": [0.125, 0.0, 0.0, 0.1]},
        "scheme": {"name": "av-sph"},
        "time": {"t_end": 0.2}
    }))
    .unwrap();
    let r = solve::<2>(&s);
    let gas = IdealGas::default();
    let vmax = (0..r.particles.len())
        .map(|i| gas.to_prim(&r.particles.u(i)).vel[1].abs())
        .fold(0.0, f64::max);
    assert!(vmax < 1e-12, "max |v| = {vmax:e}");
    let e = l1(&r, &t1_exact(), 0.5, 0.2);
    assert!(e[0] < 1.45e-2, "L1(rho) = {:.4e}", e[0]);
    assert!(
        r.summary.drift.energy.abs() < 1e-6,
        "energy drift {:e}",
        r.summary.drift.energy
    );
}

/// Sod T2 with its 320 | 80 equal-mass layout. Observed L1(ρ, u, p):
/// summation 3.536e-3, 8.896e-3, 3.920e-3; continuity 6.94e-3, 1.01e-2,
/// 7.66e-3 (the continuity form starts from the unsmoothed density jump at the
/// contact). Ceilings 10 % above the observed L1(ρ), as a regression guard; the
/// summation form must also beat the continuity form on the density.
#[test]
fn t2_errors_against_exact_solution() {
    let ex = t2_exact();
    let sum = l1(&solve::<1>(&sod_t2(json!({}))), &ex, 0.0, 0.2);
    let cont = l1(
        &solve::<1>(&sod_t2(json!({"density": "continuity"}))),
        &ex,
        0.0,
        0.2,
    );
    assert!(sum[0] < 3.9e-3, "summation L1 = {sum:?}");
    assert!(cont[0] < 7.7e-3, "continuity L1 = {cont:?}");
    assert!(sum[0] < cont[0], "summation {sum:?} vs continuity {cont:?}");
}

/// The convergence table of the report, in release: N = 100 … 3200, L1(ρ, u, p),
/// steps and wall time, first-order convergence of the density throughout.
#[test]
#[ignore = "long: run in release"]
fn t1_convergence_table() {
    let ex = t1_exact();
    let ns = [100, 200, 400, 800, 1600, 3200];
    let mut errs = Vec::new();
    println!("N, L1(rho), L1(u), L1(p), steps, wall_s");
    for &n in &ns {
        let r = solve::<1>(&sod_t1(n, json!({})));
        let e = l1(&r, &ex, 0.5, 0.2);
        println!(
            "{n}, {:.4e}, {:.4e}, {:.4e}, {}, {:.3}",
            e[0], e[1], e[2], r.summary.steps, r.summary.wall_s
        );
        errs.push(e[0]);
    }
    let r = solve::<1>(&sod_t2(json!({})));
    let e = l1(&r, &t2_exact(), 0.0, 0.2);
    println!(
        "T2, {:.4e}, {:.4e}, {:.4e}, {}, {:.3}",
        e[0], e[1], e[2], r.summary.steps, r.summary.wall_s
    );
    for k in 1..ns.len() {
        let q = order(errs[k - 1], errs[k], ns[k - 1], ns[k]);
        assert!(
            q >= 0.9,
            "order {q:.3} between N = {} and {}: {errs:?}",
            ns[k - 1],
            ns[k]
        );
    }
}
