//! `scheme.divergence = "richardson-moments"` (src/solver/divergence.rs, issue 27;
//! docs/studies.md, § moment-consistent pair vectors): (1) a uniform state on a
//! disordered cloud with a free edge stays uniform, on fixed and on moving
//! particles; (2) on disordered Ringleb (amplitude 0.1, seed 1) the cubic
//! scheme converges at order above three, where the normalised pair sums of the
//! `robust` preset stay near order two with errors hundreds of times larger.

use serde_json::json;
use sphmood::harness::run::{RunOptions, run};
use sphmood::harness::{named_scene, run_case};
use sphmood::scene::Scene;
use sphmood::scene::setup::build;
use sphmood::solver::physics::IdealGas;

/// A uniform state stays uniform to round-off: the corrected pair vectors keep
/// the flux-difference form's constant-state property, Eulerian (geometry once)
/// and Lagrangian (geometry every stage).
#[test]
fn moment_vectors_keep_a_uniform_state_uniform() {
    for (degree, motion) in [(2, "eulerian"), (1, "lagrangian"), (3, "lagrangian")] {
        let s = Scene::from_value(json!({
            "name": "uniform-perturbed-moments",
            "dimension": 2,
            "particles": {"layout": "perturbed", "min": [0.0, 0.0], "max": [1.0, 1.0], "n": 16, "amplitude": 0.3, "seed": 7},
            "initial": {"type": "uniform", "state": [1.3, 0.4, -0.25, 2.0]},
            "motion": motion,
            "scheme": {"degree": degree, "divergence": "richardson-moments"},
            "time": {"t_end": 10.0, "max_steps": 40}
        }))
        .unwrap();
        let r = run(&s, build::<2>(&s, None).unwrap(), &RunOptions::default()).unwrap();
        assert!(
            r.summary.failure.is_none(),
            "{motion} degree {degree}: {:?}",
            r.summary.failure
        );
        let fit = r.summary.moment_fit.expect("the fit is reported");
        assert!(
            fit.residual < 1e-11 && fit.residual_before > 1e-3,
            "{fit:?}"
        );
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
        assert!(dev < 1e-12, "{motion} degree {degree}: deviation {dev:e}");
    }
}

/// L2 entropy error of cubic robust Ringleb on the perturbed layout
/// (amplitude 0.1, seed 1), as `study ringleb --disorder` runs it.
fn ringleb_disordered(n: usize, divergence: Option<&str>) -> f64 {
    let mut sets = vec![
        format!("particles.n={n}"),
        "scheme.degree=3".to_string(),
        "scheme.preset=\"robust\"".to_string(),
        "particles.layout=perturbed".to_string(),
        "particles.amplitude=0.1".to_string(),
        "particles.seed=1".to_string(),
        "time.steady.diverge=1e2".to_string(),
    ];
    if let Some(d) = divergence {
        sets.push(format!("scheme.divergence=\"{d}\""));
    }
    let s = named_scene("ringleb", &sets).unwrap();
    let out = run_case(&s, &RunOptions::default()).unwrap();
    assert!(out.summary.failure.is_none(), "{:?}", out.summary.failure);
    out.errors["entropy"].l2
}

/// Measured (docs/studies.md): 6.37e−10 at 32², 1.18e−10 at 48² (order 4.15);
/// the preset's normalised pair sums 3.12e−7 at 32². About 10 s in release.
#[test]
#[ignore = "release: three cubic Ringleb runs at 32² and 48², about 10 s"]
fn moment_vectors_give_cubic_disordered_ringleb_its_order() {
    let (e32, e48) = (
        ringleb_disordered(32, Some("richardson-moments")),
        ringleb_disordered(48, Some("richardson-moments")),
    );
    let order = (e32 / e48).ln() / 1.5f64.ln();
    assert!(order > 3.0, "order {order} ({e32:e} -> {e48:e})");
    let base = ringleb_disordered(32, None);
    assert!(base > 100.0 * e32, "robust {base:e} vs moments {e32:e}");
}
