//! The isentropic vortex (docs/studies.md, `study vortex`): the ghost frame of
//! the advected vortex follows the exact solution at each Runge–Kutta stage's
//! time, and the vortex's parameters are checked when a scene is loaded.

use sphmood::scene::{Scene, scenes_dir};
use sphmood::solver::physics::{IdealGas, Prim, Vect};
use sphmood::solver::sph_ale::scheme::SphAleMood;
use sphmood::solver::time::Scheme;
use std::sync::{Arc, Mutex};

fn vortex(n: usize, degree: usize) -> Scene {
    Scene::load(
        &scenes_dir().join("vortex.json"),
        &[
            format!("particles.n={n}"),
            format!("scheme.degree={degree}"),
        ],
    )
    .unwrap()
}

/// The scheme sets the fixed particles to the ghost state at the stage times
/// of SSP-RK3 (tⁿ, tⁿ + Δt, tⁿ + Δt/2), and the time advances by Δt a step.
#[test]
fn ghosts_follow_the_stage_times() {
    let s = vortex(8, 1);
    let p = sphmood::scene::setup::build::<2>(
        &s,
        Some(&|x: &[f64]| Ok(vec![1.0 + 0.0 * x[0], 0.0, 0.0, 1.0])),
    )
    .unwrap();
    let seen = Arc::new(Mutex::new(Vec::new()));
    let rec = seen.clone();
    let gas = IdealGas::default();
    let mut scheme = SphAleMood::<2>::new(gas, s.scheme.clone(), s.motion)
        .unwrap()
        .with_ghost_state(Arc::new(move |_r: &Vect<2>, t: f64| {
            rec.lock().unwrap().push(t);
            Ok(Prim {
                rho: 1.0 + t,
                vel: Vect::<2>::zeros(),
                p: 1.0,
            })
        }));
    let ghosts = p.fixed.iter().filter(|f| **f).count();
    let dt = 0.01;
    let y1 = scheme.stage(1, &p, dt).unwrap();
    let g = p.fixed.iter().position(|f| *f).unwrap();
    assert!((y1.u(g).rho - 1.0).abs() < 1e-15);
    let y2 = scheme.stage(2, &y1, dt).unwrap();
    assert!((y2.u(g).rho - (1.0 + dt)).abs() < 1e-15);
    scheme.stage(3, &y2, dt).unwrap();
    scheme.end_step(y2.clone()).unwrap();
    scheme.stage(1, &y2, dt).unwrap();
    let t = seen.lock().unwrap().clone();
    assert_eq!(t.len(), 4 * ghosts);
    for (k, want) in [0.0, dt, 0.5 * dt, dt].iter().enumerate() {
        assert!(
            t[k * ghosts..(k + 1) * ghosts].iter().all(|x| x == want),
            "stage {k}: {:?}",
            &t[k * ghosts]
        );
    }
}

/// The vortex's parameters are checked at load time, with the field named.
#[test]
fn bad_vortex_parameters_are_named_errors() {
    let path = scenes_dir().join("vortex.json");
    let err = |sets: &[&str]| {
        let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
        Scene::load(&path, &sets).unwrap_err()
    };
    assert!(err(&["initial.vortex=null"]).contains("initial.vortex"));
    assert!(err(&["initial.vortex.strength=30"]).contains("initial.vortex.strength"));
    assert!(err(&["initial.vortex.strength=-1"]).contains("initial.vortex.strength"));
    assert!(err(&["initial.vortex.velocity=[1]"]).contains("initial.vortex.velocity"));
    assert!(err(&["initial.name=ringleb"]).contains("only isentropic-vortex"));
    assert!(Scene::load(&path, &[]).is_ok());
}
