//! `scheme.divergence = "richardson"` (src/solver/divergence.rs, docs/scheme.md §2):
//! through the operator's own flux and rate code, (1) on a lattice its SPH-ALE
//! sum of an exactly reconstructed cubic field is the first-moment matrix times
//! the exact divergence, to round-off, where the midpoint flux misses by the
//! `h²` term, and `"richardson-normalised"` also brings the first moment of
//! the pair sums to `I`; (2) it adds nothing to the total of the rates on a disordered
//! moving cloud (conservation); (3) a uniform state stays uniform.

use serde_json::json;
use sphmood::harness::run::{RunOptions, run};
use sphmood::scene::Scene;
use sphmood::scene::setup::build;
use sphmood::solver::divergence::Divergence;
use sphmood::solver::particles::{Motion, Particles};
use sphmood::solver::physics::{Cons, IdealGas, Prim, Vect};
use sphmood::solver::settings::SchemeParams;
use sphmood::solver::sph_ale::SphAle;

/// A cubic density with `∂³ρ = O(1)` on the unit square.
fn rho(x: &Vect<2>) -> f64 {
    1.0 + 0.1 * x[0] + 0.05 * x[1] + 0.3 * x[0].powi(3) - 0.2 * x[0] * x[1] * x[1]
        + 0.25 * x[1].powi(3)
}

fn grad_rho(x: &Vect<2>) -> Vect<2> {
    Vect::<2>::new(
        0.1 + 0.9 * x[0] * x[0] - 0.2 * x[1] * x[1],
        0.05 - 0.4 * x[0] * x[1] + 0.75 * x[1] * x[1],
    )
}

/// The rates of every particle (all pairs at their initial degree) and the
/// stage's pair geometry `(i, j, A_ij, n_ij)`.
#[allow(clippy::type_complexity)]
fn rates(
    p: &Particles<2>,
    degree: usize,
    motion: Motion,
    divergence: Divergence,
) -> (Vec<Cons<2>>, Vec<(usize, usize, f64, Vect<2>)>) {
    let params = SchemeParams {
        degree,
        divergence,
        ..Default::default()
    };
    let mut op = SphAle::<2>::new(IdealGas::default(), params, motion).unwrap();
    let mut s = op.start_stage(p);
    let ppd = op.initial_ppd(&s);
    let mut flux = vec![Cons::zero(); s.geom.pairs.pairs.len()];
    op.compute_fluxes(&mut s, p, &ppd, &[], None, &mut flux);
    let all: Vec<usize> = (0..p.len()).collect();
    let r = op.rates(&s, &all, &flux);
    let geo = s
        .geom
        .pairs
        .pairs
        .iter()
        .enumerate()
        .map(|(k, pr)| (pr.i, pr.j, s.geom.a[k], s.geom.n[k]))
        .collect();
    (r, geo)
}

/// `n × n` particles on the unit square, state `(ρ(x), u0, p0)`, each position
/// offset by up to `amp` spacings (a seeded generator).
fn cloud(n: usize, amp: f64, u0: Vect<2>, p0: f64, rho: fn(&Vect<2>) -> f64) -> Particles<2> {
    let gas = IdealGas::default();
    let dx = 1.0 / n as f64;
    let mut seed = 99u64;
    let mut rnd = move || {
        seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
    };
    let mut p = Particles::<2> {
        pos: Vec::new(),
        vol: Vec::new(),
        q: Vec::new(),
        fixed: Vec::new(),
    };
    for i in 0..n {
        for j in 0..n {
            let x = Vect::<2>::new(
                (i as f64 + 0.5 + amp * rnd()) * dx,
                (j as f64 + 0.5 + amp * rnd()) * dx,
            );
            let v = dx * dx;
            let u = gas.to_cons(&Prim {
                rho: rho(&x),
                vel: u0,
                p: p0,
            });
            p.pos.push(x);
            p.vol.push(v);
            p.q.push(u * v);
            p.fixed.push(false);
        }
    }
    p
}

/// With a cubic density, constant velocity `u0` and pressure, the cubic
/// reconstruction is exact, so interior rates are
/// `−(u0ᵀ K_i ∇ρ)(1, u0, |u0|²/2)` with `K_i = Σ_j (A_ij/2) n_ij ⊗ (r_j − r_i)`
/// up to the pair sums' odd-moment error: zero (round-off) with the
/// Richardson pair flux, the `h²` term with the midpoint flux.
#[test]
fn richardson_sum_is_exact_for_a_cubic_field_on_a_lattice() {
    let n = 20;
    let u0 = Vect::<2>::new(0.3, -0.2);
    let p = cloud(n, 0.0, u0, 1.0, rho);
    let worst = |div: Divergence| -> (f64, f64) {
        let (r, geo) = rates(&p, 3, Motion::Eulerian, div);
        let mut k = vec![[[0.0; 2]; 2]; p.len()];
        for &(i, j, a, nn) in &geo {
            let d = p.pos[j] - p.pos[i];
            for (r, c) in [(0, 0), (0, 1), (1, 0), (1, 1)] {
                // Both ends: n_ji ⊗ (r_i − r_j) = n_ij ⊗ (r_j − r_i).
                k[i][r][c] += 0.5 * a * nn[r] * d[c];
                k[j][r][c] += 0.5 * a * nn[r] * d[c];
            }
        }
        let mut worst: f64 = 0.0;
        let mut moment: f64 = 0.0;
        let mut checked = 0;
        for ii in 6..n - 6 {
            for jj in 6..n - 6 {
                let i = ii * n + jj;
                let g = grad_rho(&p.pos[i]);
                let kg = Vect::<2>::new(
                    k[i][0][0] * g[0] + k[i][0][1] * g[1],
                    k[i][1][0] * g[0] + k[i][1][1] * g[1],
                );
                let s = u0.dot(&kg);
                let want = Cons {
                    rho: -s,
                    mom: u0 * -s,
                    energy: -s * 0.5 * u0.norm_squared(),
                };
                let scale = p.vol[i] * u0.norm() * g.norm();
                worst = worst.max((r[i] - want).max_abs() / scale);
                let v = p.vol[i];
                let dev = (k[i][0][0] / v - 1.0).abs() + (k[i][1][1] / v - 1.0).abs();
                moment = moment.max(dev + (k[i][0][1] / v).abs() + (k[i][1][0] / v).abs());
                checked += 1;
            }
        }
        assert_eq!(checked, 64);
        (worst, moment)
    };
    let (rich, k_rich) = worst(Divergence::Richardson);
    let (mid, _) = worst(Divergence::Midpoint);
    let (norm, k_norm) = worst(Divergence::RichardsonNormalised);
    assert!(norm < 1e-9, "normalised: largest relative error {norm:e}");
    // The first moment: 0.9991 I from the kernel sums, I once normalised.
    assert!((k_rich - 2.0 * 9.0e-4).abs() < 1e-4, "{k_rich:e}");
    assert!(
        k_norm < 1e-12,
        "normalised first moment off I by {k_norm:e}"
    );
    assert!(rich < 1e-9, "Richardson: largest relative error {rich:e}");
    // The midpoint flux's h² term (0.159 Δ² ∂³ρ per unit first moment): the
    // check above can fail.
    assert!(mid > 1e-4, "midpoint: largest relative error {mid:e}");
}

/// On a disordered cloud of moving particles with a non-uniform state, the
/// correction changes the rates but not their total: its pair terms are
/// antisymmetric, so mass, momentum and energy are conserved to round-off.
#[test]
fn richardson_correction_conserves_mass_momentum_and_energy() {
    let wavy = |x: &Vect<2>| 1.0 + 0.3 * (3.0 * x[0]).sin() * (2.0 * x[1]).cos();
    let p = cloud(16, 0.3, Vect::<2>::new(0.4, 0.1), 1.5, wavy);
    // A non-uniform velocity too (moving frames differ per pair).
    let mut p = p;
    for i in 0..p.len() {
        let x = p.pos[i];
        let m = p.q[i].rho;
        p.q[i].mom += Vect::<2>::new(0.2 * x[1], -0.1 * x[0]) * m;
    }
    let (a, _) = rates(&p, 2, Motion::Lagrangian, Divergence::Midpoint);
    let (b, _) = rates(&p, 2, Motion::Lagrangian, Divergence::Richardson);
    let mut total = Cons::<2>::zero();
    let mut size: f64 = 0.0;
    for (x, y) in a.iter().zip(&b) {
        let d = *y - *x;
        total += d;
        size = size.max(d.max_abs());
    }
    assert!(size > 1e-6, "the correction does nothing: {size:e}");
    assert!(
        total.max_abs() < 1e-12 * size * p.len() as f64,
        "total of the corrections {:e} (largest {size:e})",
        total.max_abs()
    );
}

fn uniform_scene(degree: usize, motion: &str) -> Scene {
    Scene::from_value(json!({
        "name": "uniform-perturbed-richardson",
        "dimension": 2,
        "particles": {"layout": "perturbed", "min": [0.0, 0.0], "max": [1.0, 1.0], "n": 20, "amplitude": 0.3, "seed": 7},
        "initial": {"type": "uniform", "state": [1.3, 0.4, -0.25, 2.0]},
        "motion": motion,
        "scheme": {"degree": degree, "divergence": "richardson"},
        "time": {"t_end": 10.0, "max_steps": 50}
    }))
    .unwrap()
}

/// A uniform state on a disordered cloud with a free edge stays uniform to
/// round-off with the option on (fixed and moving particles). With
/// `"richardson-moments"` (tests/test_moment_divergence.rs) this also checks
/// the cut of the higher moments at the free edge (fitted everywhere, the
/// state leaves uniformity within ten steps), and that the fit is reported.
#[test]
fn richardson_keeps_a_uniform_state_uniform() {
    for (degree, motion, div) in [
        (3, "lagrangian", "richardson"),
        (2, "eulerian", "richardson"),
        (3, "lagrangian", "richardson-normalised"),
        (3, "lagrangian", "richardson-moments"),
        (2, "eulerian", "richardson-moments"),
        (1, "lagrangian", "richardson-moments"),
    ] {
        let mut s = uniform_scene(degree, motion);
        s.scheme.divergence = serde_json::from_value(json!(div)).unwrap();
        let r = run(&s, build::<2>(&s, None).unwrap(), &RunOptions::default()).unwrap();
        assert!(
            r.summary.failure.is_none(),
            "{motion} degree {degree} {div}: {:?}",
            r.summary.failure
        );
        if div == "richardson-moments" {
            let fit = r.summary.moment_fit.expect("the fit is reported");
            assert!(
                fit.residual < 1e-11 && fit.residual_before > 1e-3,
                "{fit:?}"
            );
        } else {
            assert!(r.summary.moment_fit.is_none());
        }
        let gas = IdealGas::default();
        let mut dev: f64 = 0.0;
        for i in 0..r.particles.len() {
            let w = gas.to_prim(&r.particles.u(i));
            dev = dev
                .max((w.rho - 1.3).abs())
                .max((w.vel[0] - 0.4).abs())
                .max((w.vel[1] + 0.25).abs())
                .max((w.p - 2.0).abs());
        }
        assert!(
            dev < 1e-12,
            "{motion} degree {degree} {div}: deviation {dev:e}"
        );
    }
}
