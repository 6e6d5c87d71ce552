//! The blast-wave layout and scenes at small size (paper §4.3; SCHEME.md §6):
//! a uniform state on the random barycentre disk with its free edge stays
//! uniform, and a small BWP1 run with SPH-MOOD-MLS cubic stays admissible and is
//! closer to the radial reference (the `sphmood-reference` crate) than the base
//! scheme on both particle sets.

use sphmood::physics::IdealGas;
use sphmood::run::{RunOptions, RunResult, run};
use sphmood::scene::{Scene, scenes_dir};
use sphmood::setup::build;
use sphmood::study::blast::{CUBIC_DMP, Measures, RadialColumns};
use sphmood_reference::radial::RadialProblem;

fn scene(name: &str, sets: &[&str]) -> Scene {
    let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    Scene::load(&scenes_dir().join(format!("{name}.json")), &sets).unwrap()
}

fn solve(scene: &Scene) -> RunResult<2> {
    let p0 = build::<2>(scene, None).unwrap();
    let r = run(scene, p0, &RunOptions::default()).unwrap();
    assert!(r.summary.failure.is_none(), "{:?}", r.summary.failure);
    r
}

/// Largest deviation from the initial uniform state after `steps` steps on the
/// random disk of `generators` generators.
fn uniform_deviation(degree: usize, generators: usize, steps: usize) -> f64 {
    let state = [1.3, 0.4, -0.25, 2.0];
    let s = scene(
        "bwp1",
        &[
            &format!("particles.generators={generators}"),
            "particles.set=\"random\"",
            &format!("initial={{\"type\":\"uniform\",\"state\":{state:?}}}"),
            &format!("scheme.degree={degree}"),
            &format!("time.max_steps={steps}"),
            "time.t_end=10.0",
        ],
    );
    let r = solve(&s);
    assert_eq!(r.summary.steps as usize, steps);
    let gas = IdealGas::default();
    let mut dev: f64 = 0.0;
    for i in 0..r.particles.len() {
        let w = gas.to_prim(&r.particles.u(i));
        dev = dev
            .max((w.rho - state[0]).abs())
            .max((w.vel[0] - state[1]).abs())
            .max((w.vel[1] - state[2]).abs())
            .max((w.p - state[3]).abs());
    }
    dev
}

#[test]
fn uniform_state_on_the_random_disk_stays_uniform_base() {
    let dev = uniform_deviation(0, 400, 30);
    assert!(dev < 1e-12, "deviation {dev:e}");
}

#[test]
fn uniform_state_on_the_random_disk_stays_uniform_cubic_mood() {
    let dev = uniform_deviation(3, 400, 10);
    assert!(dev < 1e-12, "deviation {dev:e}");
}

/// Runs BWP1 on `set` at `generators` and measures it against the reference;
/// asserts every particle admissible and finite.
fn bwp1(set: &str, generators: usize, extra: &[&str]) -> (Measures, RunResult<2>) {
    let mut sets = vec![
        format!("particles.generators={generators}"),
        format!("particles.set=\"{set}\""),
    ];
    sets.extend(extra.iter().map(|s| s.to_string()));
    let sets: Vec<&str> = sets.iter().map(|s| s.as_str()).collect();
    let s = scene("bwp1", &sets);
    let r = solve(&s);
    assert_eq!(r.summary.t_final, s.time.t_end);
    let gas = IdealGas::default();
    let n = r.particles.len();
    let (mut rad, mut rho, mut speed, mut p) =
        (vec![0.0; n], vec![0.0; n], vec![0.0; n], vec![0.0; n]);
    for i in 0..n {
        let w = gas.to_prim(&r.particles.u(i));
        assert!(
            w.rho > 0.0 && w.p > 0.0 && r.particles.vol[i] > 0.0,
            "particle {i}: rho {} p {} V {}",
            w.rho,
            w.p,
            r.particles.vol[i]
        );
        assert!(w.vel.iter().all(|v| v.is_finite()));
        let x = r.particles.pos[i];
        rad[i] = x[0].hypot(x[1]);
        rho[i] = w.rho;
        speed[i] = w.vel[0].hypot(w.vel[1]);
        p[i] = w.p;
    }
    let reference = RadialProblem::bwp1(2000).solve().unwrap();
    let m = Measures::of(
        &RadialColumns {
            r: &rad,
            vol: &r.particles.vol,
            rho: &rho,
            speed: &speed,
            p: &p,
        },
        &reference,
    )
    .unwrap();
    (m, r)
}

/// About 4 000 particles per set; a few seconds each in release (CI runs the
/// ignored tests in release).
#[test]
#[ignore = "release: small BWP1 runs, cubic and base on both sets"]
fn small_bwp1_cubic_is_admissible_and_beats_the_base_scheme() {
    for set in ["polar", "random"] {
        let (base, _) = bwp1(set, 2000, &["scheme.degree=0"]);
        for (label, dmp) in [
            ("paper's DMP (rho)", r#"scheme.dmp_vars=["rho"]"#),
            ("study's DMP", CUBIC_DMP),
        ] {
            let (cubic, r) = bwp1(set, 2000, &["scheme.degree=3", dmp]);
            eprintln!(
                "BWP1 {set}, {} particles, {label}: L1(rho) cubic {:.4e} base {:.4e}; L1(p) cubic {:.4e} base {:.4e}; MOOD passes max {}",
                r.particles.len(),
                cubic.l1_rho,
                base.l1_rho,
                cubic.l1_p,
                base.l1_p,
                r.summary.mood.passes_max
            );
            assert!(r.summary.mood.dmp > 0, "MOOD must have acted");
            assert!(
                cubic.l1_rho < base.l1_rho,
                "{set}, {label}: cubic L1(rho) {:e} not below base {:e}",
                cubic.l1_rho,
                base.l1_rho
            );
        }
    }
}
