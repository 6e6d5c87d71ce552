//! Vila's SPH-ALE base scheme (degree 0, SCHEME.md §2) on the Sod shock tube T1
//! (paper §4.2.1, eq. 19; `studies/scenes/sod-t1.json`) against the exact Riemann
//! solution of the independent `sphmood-reference` crate: first-order convergence,
//! conservation, mirror symmetry, and independence of the thread count.

use serde_json::json;
use sphmood::harness::analysis::lsq_order;
use sphmood::harness::run::{RunOptions, RunResult, run};
use sphmood::harness::run_case;
use sphmood::scene::setup::build;
use sphmood::scene::{Scene, scenes_dir};
use sphmood::solver::exec::Exec;
use sphmood::solver::particles::Particles;
use sphmood::solver::physics::IdealGas;

/// The Sod T1 scene file with `--set` overrides.
fn sod_t1(sets: &[&str]) -> Scene {
    let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    Scene::load(&scenes_dir().join("sod-t1.json"), &sets).unwrap()
}

fn solve<const D: usize>(scene: &Scene) -> RunResult<D> {
    solve_on(scene, Exec::sequential())
}

fn solve_on<const D: usize>(scene: &Scene, exec: Exec) -> RunResult<D> {
    let p0 = build::<D>(scene, None).unwrap();
    let opts = RunOptions {
        exec,
        ..Default::default()
    };
    let r = run(scene, p0, &opts).unwrap();
    assert!(r.summary.failure.is_none(), "{:?}", r.summary.failure);
    assert!(!r.summary.hit_step_cap);
    assert_eq!(r.summary.t_final, scene.time.t_end);
    r
}

/// L1(ρ) of the base scheme at `n` particles (volume-weighted, SCHEME.md §7).
fn l1_rho(n: usize) -> f64 {
    let scene = sod_t1(&[&format!("particles.n={n}"), "scheme.degree=0"]);
    let out = run_case(&scene, &RunOptions::default()).unwrap();
    assert!(out.summary.failure.is_none(), "{:?}", out.summary.failure);
    out.errors["rho"].l1
}

/// Measured: L1(ρ) = 4.98e-2, 3.56e-2, 2.43e-2, 1.63e-2, 1.07e-2 at N = 50, 100,
/// 200, 400, 800; LSQ order 0.557 (CI95 0.51–0.60). A first-order scheme on a
/// problem with a contact and a shock converges in L1 at a rate between 1/2 (the
/// contact smears over ~N^(1/2) particles) and 1. (About 7 s in debug.)
#[test]
#[ignore = "long: run in release"]
fn sod_t1_base_scheme_converges_at_first_order_or_below() {
    let ns = [50usize, 100, 200, 400, 800];
    let errs: Vec<f64> = ns.iter().map(|&n| l1_rho(n)).collect();
    eprintln!("L1(rho) at N = {ns:?}: {errs:?}");
    for w in errs.windows(2) {
        assert!(w[1] < w[0], "L1(rho) does not decrease: {errs:?}");
    }
    let nsf: Vec<f64> = ns.iter().map(|&n| n as f64).collect();
    let fit = lsq_order(&nsf, &errs, 1).unwrap();
    eprintln!("LSQ order {:.3} (CI95 {:?})", fit.order, fit.ci95);
    assert!(
        (0.4..=1.1).contains(&fit.order),
        "LSQ order {} outside [0.4, 1.1]",
        fit.order
    );
}

/// The sanity range for the 200-particle base scheme (measured: 2.429e-2).
#[test]
fn sod_t1_base_scheme_l1_rho_at_200_in_sanity_range() {
    let e = l1_rho(200);
    eprintln!("L1(rho) at N = 200: {e:.5e}");
    assert!((0.02..=0.03).contains(&e), "L1(rho) = {e}");
}

/// Drift of the conserved totals over N (free-edged tube).
///
/// The flux-difference form (eq. 3) is not conservative: `Σ_i d(V_i U_i)/dt =
/// Σ_i H_i·g_i` with `g_i = Σ_j A_ij n_ij`, which vanishes only on a regular
/// stencil. Measured (mass, energy): N = 100: (8.10e-4, 1.24e-3), N = 200:
/// (3.38e-4, 6.36e-4), N = 400: (1.61e-4, 5.13e-4), N = 800: (7.81e-5, 4.75e-4).
/// The mass drift halves with each doubling (first order); the energy drift
/// levels off (N = 1600: 4.60e-4, N = 3200: 4.54e-4, from `study run`): the
/// irregular spacing across the shock gives an O(1) `g_i` on a fixed number of
/// particles whatever N, so `Σ H_i·g_i` there does not shrink.
///
/// Momentum is not conserved on a free-edged tube either: the edge particles keep
/// their undisturbed states as if held by walls, so `P(t) − P(0) = (p_L − p_R) t =
/// 0.9 · 0.2`, a drift of `0.18 / sqrt(2 M₀ E₀) = 0.144725` with `M₀ = 0.5625`,
/// `E₀ = 1.375`. Measured: 0.140692, 0.142823, 0.144055, 0.144568 (−2.8 %,
/// −1.3 %, −0.46 %, −0.11 %). (About 8 s in debug.)
#[test]
#[ignore = "long: run in release"]
fn sod_t1_base_scheme_conservation_drift_falls_with_n() {
    let ns = [100usize, 200, 400, 800];
    let (m0, e0): (f64, f64) = (0.5 * 1.0 + 0.5 * 0.125, 0.5 * 1.0 / 0.4 + 0.5 * 0.1 / 0.4);
    let expected_mom = 0.9 * 0.2 / (2.0 * m0 * e0).sqrt();
    let mut mass = Vec::new();
    let mut energy = Vec::new();
    for &n in &ns {
        let scene = sod_t1(&[&format!("particles.n={n}"), "scheme.degree=0"]);
        let r = solve::<1>(&scene);
        let d = r.summary.drift;
        eprintln!(
            "N = {n}: mass {:.3e}, energy {:.3e}, momentum {:.6} (edge force {:.6})",
            d.mass, d.energy, d.momentum, expected_mom
        );
        mass.push(d.mass.abs());
        energy.push(d.energy.abs());
        assert!(
            (d.momentum / expected_mom - 1.0).abs() < 0.05,
            "N = {n}: momentum drift {} vs edge force {expected_mom}",
            d.momentum
        );
    }
    for k in 1..ns.len() {
        // First order: at least a factor 1.5 per doubling (measured 2.1–2.4).
        assert!(
            mass[k] * 1.5 < mass[k - 1],
            "|mass drift| does not fall at first order: {mass:?}"
        );
        assert!(
            energy[k] < energy[k - 1],
            "|energy drift| does not fall: {energy:?}"
        );
    }
}

/// Particles sorted by position: (x, u, ρ, p, V).
fn sorted_states(p: &Particles<1>) -> Vec<[f64; 5]> {
    let gas = IdealGas::default();
    let mut v: Vec<[f64; 5]> = (0..p.len())
        .map(|i| {
            let w = gas.to_prim(&p.u(i));
            [p.pos[i][0], w.vel[0], w.rho, w.p, p.vol[i]]
        })
        .collect();
    v.sort_by(|a, b| a[0].total_cmp(&b[0]));
    v
}

/// Sod T1 and its mirror image (domain [−1, 0], interface −0.5, states swapped,
/// velocities negated) give mirrored particles: `x → −x`, `u → −u`, same ρ, p, V.
/// Measured largest difference: 1.4e-14.
#[test]
fn sod_t1_base_scheme_is_mirror_symmetric() {
    let n = 100;
    let a = sod_t1(&[&format!("particles.n={n}"), "scheme.degree=0"]);
    let b = Scene::from_value(json!({
        "name": "sod-t1-mirrored",
        "dimension": 1,
        "particles": {"layout": "lattice", "min": [-1.0], "max": [0.0], "n": n},
        "initial": {"type": "riemann", "interface": -0.5, "left": [0.125, -0.0, 0.1], "right": [1.0, -0.0, 1.0]},
        "scheme": {"sigma": 2.0, "cfl": 0.3, "flux": "rusanov", "degree": 0},
        "time": {"t_end": 0.2}
    }))
    .unwrap();
    let ra = solve::<1>(&a);
    let rb = solve::<1>(&b);
    assert_eq!(ra.summary.steps, rb.summary.steps);
    let sa = sorted_states(&ra.particles);
    let mut sb = sorted_states(&rb.particles);
    sb.reverse();
    assert_eq!(sa.len(), sb.len());
    let mut worst: f64 = 0.0;
    for (x, y) in sa.iter().zip(&sb) {
        let d = [
            x[0] + y[0],
            x[1] + y[1],
            x[2] - y[2],
            x[3] - y[3],
            (x[4] - y[4]) / x[4],
        ];
        for v in d {
            worst = worst.max(v.abs());
        }
    }
    eprintln!("largest mirror difference {worst:e}");
    assert!(worst < 1e-12, "mirror difference {worst:e}");
    // The solution is not trivially symmetric about its own centre: the mirror
    // check compares two different problems.
    assert!((sa[0][2] - sa[n - 1][2]).abs() > 0.5);
}

/// A pool of `k` threads; with `k > 1` every loop of the operator runs on the
/// pool, however small (the default sends small loops down the sequential
/// path, which 1 thread takes), so the comparison covers both paths.
fn on_threads(k: usize) -> Exec {
    let exec = Exec::with_threads(k).unwrap();
    if k > 1 {
        exec.with_min_parallel(1)
    } else {
        exec
    }
}

fn assert_bitwise<const D: usize>(a: &Particles<D>, b: &Particles<D>) {
    assert_eq!(a.len(), b.len());
    for i in 0..a.len() {
        for d in 0..D {
            assert_eq!(a.pos[i][d].to_bits(), b.pos[i][d].to_bits(), "pos {i}");
            assert_eq!(a.q[i].mom[d].to_bits(), b.q[i].mom[d].to_bits(), "mom {i}");
        }
        assert_eq!(a.vol[i].to_bits(), b.vol[i].to_bits(), "vol {i}");
        assert_eq!(a.q[i].rho.to_bits(), b.q[i].rho.to_bits(), "mass {i}");
        assert_eq!(
            a.q[i].energy.to_bits(),
            b.q[i].energy.to_bits(),
            "energy {i}"
        );
    }
}

/// A small cylindrical blast BWP1 (800 generators), cubic with MOOD.
fn small_bwp1() -> Scene {
    let sets: Vec<String> = [
        "particles.generators=800",
        "scheme.degree=3",
        "scheme.mood=true",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    Scene::load(&scenes_dir().join("bwp1.json"), &sets).unwrap()
}

#[test]
fn one_and_two_threads_give_bitwise_identical_particles_2d_bwp1_cubic_mood() {
    let scene = small_bwp1();
    let r1 = solve_on::<2>(&scene, on_threads(1));
    let r2 = solve_on::<2>(&scene, on_threads(2));
    // MOOD must actually have acted, or the comparison would not cover it.
    assert!(r1.summary.mood.dmp > 0, "{:?}", r1.summary.mood);
    assert_eq!(r1.summary.mood, r2.summary.mood);
    assert_eq!(r1.summary.steps, r2.summary.steps);
    assert_bitwise(&r1.particles, &r2.particles);
}

#[test]
fn one_and_two_threads_give_bitwise_identical_particles_sod_t1_cubic_mood() {
    let scene = sod_t1(&["scheme.degree=3", "scheme.mood=true"]);
    let r1 = solve_on::<1>(&scene, on_threads(1));
    let r2 = solve_on::<1>(&scene, on_threads(2));
    assert!(r1.summary.mood.dmp > 0, "{:?}", r1.summary.mood);
    assert_eq!(r1.summary.mood, r2.summary.mood);
    assert_bitwise(&r1.particles, &r2.particles);
}
