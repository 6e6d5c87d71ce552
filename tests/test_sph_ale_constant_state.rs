//! A uniform state on a randomly perturbed 2D cloud, and on the random
//! barycentre disk of the blast waves, with a free edge stays uniform to
//! round-off (SCHEME.md §2: what the flux-difference form guarantees).

use serde_json::json;
use sphmood::harness::run::{RunOptions, run};
use sphmood::scene::setup::build;
use sphmood::scene::{Scene, scenes_dir};

/// The uniform state every test here starts from: (ρ, u, v, p).
const STATE: [f64; 4] = [1.3, 0.4, -0.25, 2.0];

fn scene(degree: usize, motion: &str, steps: usize) -> Scene {
    Scene::from_value(json!({
        "name": "uniform-perturbed",
        "dimension": 2,
        "particles": {"layout": "perturbed", "min": [0.0, 0.0], "max": [1.0, 1.0], "n": 20, "amplitude": 0.3, "seed": 7},
        "initial": {"type": "uniform", "state": STATE},
        "motion": motion,
        "scheme": {"degree": degree},
        "time": {"t_end": 10.0, "max_steps": steps}
    }))
    .unwrap()
}

/// The uniform state on the random barycentre disk of the blast waves
/// (`studies/scenes/bwp1.json`, `generators` generators, free edge).
fn random_disk(degree: usize, generators: usize, steps: usize) -> Scene {
    let sets: Vec<String> = vec![
        format!("particles.generators={generators}"),
        "particles.set=\"random\"".into(),
        format!("initial={}", json!({"type": "uniform", "state": STATE})),
        format!("scheme.degree={degree}"),
        format!("time.max_steps={steps}"),
        "time.t_end=10.0".into(),
    ];
    Scene::load(&scenes_dir().join("bwp1.json"), &sets).unwrap()
}

/// Largest deviation from [`STATE`] after the scene's `time.max_steps` steps.
fn max_deviation(s: &Scene) -> f64 {
    let steps = s.time.max_steps;
    let p0 = build::<2>(s, None).unwrap();
    let r = run(s, p0, &RunOptions::default()).unwrap();
    assert!(r.summary.failure.is_none(), "{:?}", r.summary.failure);
    assert_eq!(r.summary.steps as usize, steps);
    let gas = sphmood::solver::physics::IdealGas::default();
    let mut dev: f64 = 0.0;
    for i in 0..r.particles.len() {
        let w = gas.to_prim(&r.particles.u(i));
        dev = dev
            .max((w.rho - STATE[0]).abs())
            .max((w.vel[0] - STATE[1]).abs())
            .max((w.vel[1] - STATE[2]).abs())
            .max((w.p - STATE[3]).abs());
    }
    dev
}

#[test]
fn uniform_state_stays_uniform_base_scheme_lagrangian() {
    let dev = max_deviation(&scene(0, "lagrangian", 100));
    assert!(dev < 1e-12, "deviation {dev:e}");
}

#[test]
fn uniform_state_stays_uniform_cubic_mood_lagrangian() {
    let dev = max_deviation(&scene(3, "lagrangian", 100));
    assert!(dev < 1e-12, "deviation {dev:e}");
}

#[test]
fn uniform_state_stays_uniform_eulerian_linear() {
    let dev = max_deviation(&scene(1, "eulerian", 100));
    assert!(dev < 1e-12, "deviation {dev:e}");
}

#[test]
fn uniform_state_on_the_random_disk_stays_uniform_base() {
    let dev = max_deviation(&random_disk(0, 400, 30));
    assert!(dev < 1e-12, "deviation {dev:e}");
}

#[test]
fn uniform_state_on_the_random_disk_stays_uniform_cubic_mood() {
    let dev = max_deviation(&random_disk(3, 400, 10));
    assert!(dev < 1e-12, "deviation {dev:e}");
}
