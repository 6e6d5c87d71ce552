//! The DMP neighbour sets and the symmetry of a polar particle set (issue 18,
//! item 4): a particle set turned about the origin must give the same MOOD
//! decisions as the original, particle by particle, when the problem is
//! radially symmetric. The paper's quadrant sets (`scheme.dmp_neighbours =
//! "quadrants"`, the default) do not turn with the particles, so they break
//! that; the radial sectors and the whole stencil do not.

use sphmood::scene::Scene;
use sphmood::scene::setup;
use sphmood::solver::mood::detectors::MoodStats;
use sphmood::solver::particles::Particles;
use sphmood::solver::physics::{IdealGas, Vect};
use sphmood::solver::sph_ale::scheme::SphAleMood;
use sphmood::solver::time::{Scheme, ssp_rk3_step};
use std::path::Path;

/// BWP2 (radial jump of pressure at r = 0.5, at rest) on a small polar set,
/// with the blast study's DMP on density and pressure (the pressure jump fails
/// it in the first stage).
fn bwp2(kind: &str) -> Scene {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("studies/scenes/bwp2.json");
    Scene::load(
        &path,
        &[
            "particles.generators=300".into(),
            r#"scheme.dmp_vars=["rho","p"]"#.into(),
            format!("scheme.dmp_neighbours=\"{kind}\""),
        ],
    )
    .unwrap()
}

/// The particles turned by `theta` about the origin (the state is at rest, so
/// the conserved variables do not change).
fn rotated(p: &Particles<2>, theta: f64) -> Particles<2> {
    let (s, c) = theta.sin_cos();
    let mut q = p.clone();
    for x in &mut q.pos {
        *x = Vect::<2>::new(c * x[0] - s * x[1], s * x[0] + c * x[1]);
    }
    q
}

/// The DMP set of every particle (sorted).
fn dmp_sets(scene: &Scene, p: &Particles<2>) -> Vec<Vec<usize>> {
    let gas = IdealGas::new(scene.gamma).unwrap();
    let mut s = SphAleMood::<2>::new(gas, scene.scheme.clone(), scene.motion).unwrap();
    let g = s.op.build_geometry(p);
    (0..p.len())
        .map(|i| {
            let mut v = g.dmp(i).to_vec();
            v.sort_unstable();
            v
        })
        .collect()
}

/// `steps` SSP-RK3 steps of the set and of its copy turned by 0.3 rad, with
/// the same time steps (the original's): the largest relative difference of
/// the densities, the number of particles whose DMP set differs at the start,
/// and the original's MOOD statistics.
fn asymmetry(kind: &str, steps: usize) -> (f64, usize, MoodStats) {
    let scene = bwp2(kind);
    let p = setup::build::<2>(&scene, None).unwrap();
    let q = rotated(&p, 0.3);
    let gas = IdealGas::new(scene.gamma).unwrap();
    let (sa, sb) = (dmp_sets(&scene, &p), dmp_sets(&scene, &q));
    let sets = sa.iter().zip(&sb).filter(|(x, y)| x != y).count();
    let mut a = SphAleMood::<2>::new(gas, scene.scheme.clone(), scene.motion).unwrap();
    let mut b = a.clone();
    let (mut p, mut q) = (p, q);
    for _ in 0..steps {
        let dt = a.time_step(&p).unwrap();
        p = ssp_rk3_step(&mut a, &p, dt).unwrap();
        q = ssp_rk3_step(&mut b, &q, dt).unwrap();
    }
    let diff = (0..p.len())
        .map(|i| {
            let (x, y) = (p.q[i].rho / p.vol[i], q.q[i].rho / q.vol[i]);
            (x - y).abs() / x.abs()
        })
        .fold(0.0, f64::max);
    (diff, sets, a.stats)
}

/// Steps of the comparison.
const STEPS: usize = 4;

#[test]
fn turning_sets_keep_a_rotated_polar_set_symmetric() {
    for kind in ["radial", "stencil"] {
        let (diff, sets, stats) = asymmetry(kind, STEPS);
        eprintln!("{kind}: {sets} sets differ, densities by {diff:e}");
        // The stage has DMP failures to decide (the jump at r = 0.5).
        assert!(stats.dmp > 0, "{kind}: no DMP failure");
        assert_eq!(sets, 0, "{kind}: {sets} DMP sets differ after a rotation");
        assert!(diff < 1e-10, "{kind}: densities differ by {diff:e}");
    }
}

#[test]
fn the_quadrant_sets_do_not_turn_with_the_particles() {
    // The default: the same test sees the quadrants break the symmetry, in the
    // sets and in the decisions (the densities differ by more than round-off).
    let (diff, sets, _) = asymmetry("quadrants", STEPS);
    eprintln!("quadrants: {sets} sets differ, densities by {diff:e}");
    assert!(sets > 0, "no DMP set changed");
    assert!(diff > 1e-8, "densities differ by only {diff:e}");
}

#[test]
fn radial_sectors_are_two_dimensional_only() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("studies/scenes/sod-t1.json");
    let scene = Scene::load(&path, &["scheme.dmp_neighbours=\"radial\"".into()]).unwrap();
    let gas = IdealGas::new(scene.gamma).unwrap();
    let e = SphAleMood::<1>::new(gas, scene.scheme.clone(), scene.motion)
        .err()
        .unwrap();
    assert!(
        e.contains("scheme.dmp_neighbours") && e.contains("2D"),
        "{e}"
    );
    let bad = Scene::load(&path, &["scheme.dmp_neighbours=\"hexants\"".into()]);
    assert!(bad.unwrap_err().contains("dmp_neighbours"));
}
