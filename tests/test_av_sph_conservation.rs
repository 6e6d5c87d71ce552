//! AV-SPH conservation on Sod T1: mass exactly, total energy to the time-step
//! error (SSP-RK3, third order), momentum to round-off with free edges and by the
//! wall pressure impulse with mirror walls.

use serde_json::{Value, json};
use sphmood::harness::run::{RunOptions, RunResult, run};
use sphmood::scene::Scene;
use sphmood::scene::setup::build;

fn sod_t1(n: usize, cfl: f64, av: Value) -> Scene {
    Scene::from_value(json!({
        "name": "sod-t1-av",
        "dimension": 1,
        "particles": {"layout": "lattice", "min": [0.0], "max": [1.0], "n": n},
        "initial": {"type": "riemann", "interface": 0.5, "left": [1.0, 0.0, 1.0], "right": [0.125, 0.0, 0.1]},
        "scheme": {"name": "av-sph", "cfl": cfl, "av": av},
        "time": {"t_end": 0.2}
    }))
    .unwrap()
}

fn solve(scene: &Scene) -> RunResult<1> {
    let p0 = build::<1>(scene, None).unwrap();
    let r = run(scene, p0, &RunOptions::default()).unwrap();
    assert!(r.summary.failure.is_none(), "{:?}", r.summary.failure);
    assert_eq!(r.summary.t_final, 0.2);
    r
}

/// N = 200, mirror walls. Masses never change, so the mass drift is exactly 0.
/// The semi-discrete scheme conserves Σ m (e + ½u²) exactly (pair symmetry and
/// the mirror symmetry of the walls, unit-tested in `av_sph`), so the drift is
/// the RK3 error: observed −6.09e-8 at CFL 0.3 and −7.53e-9 at CFL 0.15, a ratio
/// of 8.1 = 2³. Bounds: |drift| < 1e-7 at CFL 0.3 (the observed value with
/// margin), and halving the CFL must shrink it at least 6-fold (better than
/// second order, so it is the third-order time-step error, not a spatial leak).
#[test]
fn mass_exact_and_energy_to_the_time_step_error() {
    let coarse = solve(&sod_t1(200, 0.3, json!({})));
    let fine = solve(&sod_t1(200, 0.15, json!({})));
    let (d1, d2) = (coarse.summary.drift, fine.summary.drift);
    assert_eq!(d1.mass, 0.0);
    assert_eq!(d2.mass, 0.0);
    assert!(
        d1.energy.abs() < 1e-7,
        "energy drift at CFL 0.3: {:e}",
        d1.energy
    );
    let ratio = d1.energy.abs() / d2.energy.abs();
    assert!(
        ratio > 6.0,
        "drift {:e} -> {:e}: ratio {ratio:.2}",
        d1.energy,
        d2.energy
    );
    assert!(fine.summary.steps > coarse.summary.steps * 19 / 10);
}

/// With mirror walls the gas gains the momentum the wall pressures push in,
/// `(p_L − p_R) t = 0.9 · 0.2 = 0.18`, while the gas next to the walls is at rest
/// (on a lattice with σ = 2 the wall's lattice sum of the kernel is exact, so the
/// wall pressure is exactly `p`). Observed relative error 3.3e-12; bound 1e-9,
/// round-off accumulated over ~500 steps with margin.
#[test]
fn walls_push_in_the_pressure_impulse() {
    let r = solve(&sod_t1(200, 0.3, json!({})));
    let p: f64 = r.particles.q.iter().map(|q| q.mom[0]).sum();
    assert!(((p - 0.18) / 0.18).abs() < 1e-9, "momentum {p:.15e}");
}

/// With free (vacuum) edges there are no external forces: momentum is conserved
/// to round-off (observed scaled drift 1.0e-16; bound 1e-14) and energy to the
/// time-step error (observed −8.9e-8; bound 2e-7) even though the end particles
/// fly out of the tube (the free surfaces expand into vacuum).
#[test]
fn free_edges_conserve_momentum_to_round_off() {
    let r = solve(&sod_t1(200, 0.3, json!({"edge": "vacuum"})));
    let d = r.summary.drift;
    assert_eq!(d.mass, 0.0);
    assert!(d.momentum < 1e-14, "momentum drift {:e}", d.momentum);
    assert!(d.energy.abs() < 2e-7, "energy drift {:e}", d.energy);
    let x = &r.particles.pos;
    assert!(
        x[0][0] < 0.0 && x[x.len() - 1][0] > 1.0,
        "ends at {} and {}",
        x[0][0],
        x[x.len() - 1][0]
    );
}

/// The summary: particle and ghost counts, work counters, positivity record.
#[test]
fn summary_is_filled() {
    let r = solve(&sod_t1(100, 0.3, json!({})));
    let s = &r.summary;
    assert_eq!(s.particles, 100);
    // Mirror walls at t = 0: the particles within 2 h_max of each end. The
    // summation density of the last left particle is lowered by the jump to
    // (2 + 0.125)/3 ≈ 0.71, so h_max = 2 Δx/0.71 ≈ 2.8 Δx, 2 h_max ≈ 5.65 Δx:
    // the 6 particles at (k + ½) Δx, k < 6, of each end.
    assert_eq!(s.ghosts, 12);
    assert!(s.steps > 0 && s.dt_min > 0.0 && s.dt_min <= s.dt_max);
    // One pair list and density pass at t = 0; per step three stages (pair list,
    // density, forces) and the end-of-step density.
    assert!(s.work.flux_evaluations > 0 && s.work.stencil_evaluations == 0);
    assert!(s.work.geometry_evaluations > s.work.flux_evaluations);
    assert_eq!(
        s.neighbour_evaluations,
        s.work.geometry_evaluations + s.work.flux_evaluations
    );
    // One cell search per pair list: t = 0, then four per step.
    assert_eq!(s.work.neighbour_searches, 4 * s.steps + 1);
    assert!(
        s.min_rho > 0.0 && s.min_rho <= 0.125 * 1.0001,
        "min rho {}",
        s.min_rho
    );
    assert!(
        s.min_p > 0.0 && s.min_p <= 0.1 * 1.0001,
        "min p {}",
        s.min_p
    );
    assert!(s.wall_s > 0.0 && !s.hit_step_cap);
    assert_eq!(s.mood, Default::default());
}

/// A step too large for the scheme stops the run cleanly: the failure names the
/// step, stage, time, particle and state, and the last accepted particles come
/// back finite.
#[test]
fn instability_is_reported_not_hidden() {
    let s = sod_t1(100, 10.0, json!({"viscous_dt": false}));
    let p0 = build::<1>(&s, None).unwrap();
    let r = run(&s, p0, &RunOptions::default()).unwrap();
    let msg = r.summary.failure.expect("CFL 10 should fail");
    assert!(
        msg.starts_with("step ") && msg.contains("particle ") && msg.contains("rho = "),
        "{msg}"
    );
    assert!(r.particles.q.iter().all(|q| q.is_finite()));
    assert!(r.summary.t_final < 0.2);
}

/// The step cap is honoured and reported.
#[test]
fn step_cap_is_reported() {
    let mut s = sod_t1(100, 0.3, json!({}));
    s.time.max_steps = 5;
    let p0 = build::<1>(&s, None).unwrap();
    let r = run(&s, p0, &RunOptions::default()).unwrap();
    assert!(r.summary.hit_step_cap && r.summary.failure.is_none());
    assert_eq!(r.summary.steps, 5);
    assert!(r.summary.t_final > 0.0 && r.summary.t_final < 0.2);
}
