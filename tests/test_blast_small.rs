//! A small cylindrical blast BWP1 (paper §4.3; SCHEME.md §6) with SPH-MOOD-MLS
//! cubic stays admissible and is closer to the radial reference (the
//! `sphmood-reference` crate) than the base scheme on both particle sets, with
//! the paper's detector and with the study's. (The uniform state on the random
//! disk: `tests/test_sph_ale_constant_state.rs`.)

use sphmood::harness::run::{RunOptions, RunResult, run};
use sphmood::scene::setup::build;
use sphmood::scene::{Scene, scenes_dir};
use sphmood::solver::physics::IdealGas;
use sphmood::studies::blast::{CUBIC_DMP, Measures, RadialColumns};
use sphmood_reference::radial::{RadialProblem, RadialSolution};

/// Runs BWP1 on `set` at `generators` generators with the extra overrides and
/// measures it against the reference; asserts that the run reached t_end and
/// that every particle is admissible and finite.
fn bwp1(
    set: &str,
    generators: usize,
    extra: &[&str],
    reference: &RadialSolution,
) -> (Measures, RunResult<2>) {
    let mut sets = vec![
        format!("particles.generators={generators}"),
        format!("particles.set=\"{set}\""),
    ];
    sets.extend(extra.iter().map(|s| s.to_string()));
    let s = Scene::load(&scenes_dir().join("bwp1.json"), &sets).unwrap();
    let p0 = build::<2>(&s, None).unwrap();
    let r = run(&s, p0, &RunOptions::default()).unwrap();
    assert!(r.summary.failure.is_none(), "{:?}", r.summary.failure);
    assert_eq!(r.summary.t_final, s.time.t_end);
    let c = RadialColumns::from_particles(&r.particles, &IdealGas::default());
    for i in 0..c.r.len() {
        assert!(
            c.rho[i] > 0.0 && c.p[i] > 0.0 && c.vol[i] > 0.0 && c.speed[i].is_finite(),
            "particle {i}: rho {} p {} V {} |v| {}",
            c.rho[i],
            c.p[i],
            c.vol[i],
            c.speed[i]
        );
    }
    (Measures::of(&c, reference).unwrap(), r)
}

/// About 3 800 particles per set; a few seconds per run in release (CI runs the
/// ignored tests in release). Measured (L1(ρ) cubic / base): polar 2.01e-2
/// (paper's DMP), 2.04e-2 (study's) / 2.71e-2; random 1.93e-2, 1.81e-2 / 2.69e-2.
#[test]
#[ignore = "release: small BWP1 runs, cubic and base on both sets"]
fn small_bwp1_cubic_is_admissible_and_beats_the_base_scheme() {
    let reference = RadialProblem::bwp1(2000).solve().unwrap();
    for set in ["polar", "random"] {
        let (base, _) = bwp1(set, 2000, &["scheme.degree=0"], &reference);
        let mut dmp_failures = Vec::new();
        for (label, dmp) in [
            ("paper's DMP (rho)", r#"scheme.dmp_vars=["rho"]"#),
            ("study's DMP (rho, p)", CUBIC_DMP),
        ] {
            let (cubic, r) = bwp1(set, 2000, &["scheme.degree=3", dmp], &reference);
            eprintln!(
                "BWP1 {set}, {} particles, {label}: L1(rho) cubic {:.4e} base {:.4e}; \
                 L1(p) cubic {:.4e} base {:.4e}; MOOD {:?}",
                r.particles.len(),
                cubic.l1_rho,
                base.l1_rho,
                cubic.l1_p,
                base.l1_p,
                r.summary.mood
            );
            assert!(r.summary.mood.dmp > 0, "MOOD must have acted");
            assert!(
                cubic.l1_rho < base.l1_rho && cubic.l1_p < base.l1_p,
                "{set}, {label}: cubic L1(rho) {:e}, L1(p) {:e} not both below base {:e}, {:e}",
                cubic.l1_rho,
                cubic.l1_p,
                base.l1_rho,
                base.l1_p
            );
            dmp_failures.push(r.summary.mood.dmp);
        }
        // The override reached the detector: bounding p as well lowers more.
        assert!(
            dmp_failures[1] > dmp_failures[0],
            "{set}: DMP failures with (rho, p) {} not above rho alone {}",
            dmp_failures[1],
            dmp_failures[0]
        );
    }
}
