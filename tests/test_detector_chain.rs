//! The MOOD detector chain is a setting (`scheme.detectors`, paper Fig. 3):
//! the default is the paper's chain, a chain without `dmp` is the same scheme
//! as a DMP on no variable, leaving out `plateau` removes the plateau
//! releases, and a malformed chain is an error naming the field.

use sphmood::harness::run::{RunOptions, RunResult, run};
use sphmood::scene::{Scene, scenes_dir};
use sphmood::solver::mood::detectors::{Detector, DetectorChain};

fn sod(sets: &[&str]) -> Scene {
    let mut all = vec!["particles.n=100", "scheme.degree=3", "time.t_end=0.05"];
    all.extend_from_slice(sets);
    let sets: Vec<String> = all.iter().map(|s| s.to_string()).collect();
    Scene::load(&scenes_dir().join("sod-t1.json"), &sets).unwrap()
}

fn solve(scene: &Scene) -> RunResult<1> {
    let p = sphmood::scene::setup::build::<1>(scene, None).unwrap();
    let r = run(scene, p, &RunOptions::default()).unwrap();
    assert!(r.summary.failure.is_none(), "{:?}", r.summary.failure);
    r
}

#[test]
fn the_default_chain_is_the_papers() {
    let s = sod(&[]);
    assert_eq!(s.scheme.detectors, DetectorChain::paper());
    assert_eq!(
        DetectorChain::paper().0,
        [
            Detector::Pad,
            Detector::Region,
            Detector::Dmp,
            Detector::Plateau
        ]
    );
    // Written out, the paper's chain is the same scene as the default.
    let explicit = sod(&[r#"scheme.detectors=["pad","region","dmp","plateau"]"#]);
    assert_eq!(explicit.scheme, s.scheme);
}

#[test]
fn the_chain_decides_what_mood_examines() {
    let paper = solve(&sod(&[]));
    assert!(paper.summary.mood.dmp > 0, "{:?}", paper.summary.mood);
    // Without the DMP detector: the same run as a DMP on no variable, bit for bit.
    let no_dmp = solve(&sod(&[r#"scheme.detectors=["pad","region"]"#]));
    let no_vars = solve(&sod(&["scheme.dmp_vars=[]"]));
    assert_eq!(no_dmp.particles, no_vars.particles);
    assert_eq!(no_dmp.summary.mood.dmp, 0);
    assert_ne!(no_dmp.particles, paper.particles);
    // Without the plateau release: no releases counted, DMP failures stand.
    let no_plateau = solve(&sod(&[r#"scheme.detectors=["pad","region","dmp"]"#]));
    assert_eq!(no_plateau.summary.mood.plateau, 0);
    assert!(no_plateau.summary.mood.dmp >= paper.summary.mood.dmp);
}

#[test]
fn a_malformed_chain_is_an_error_naming_the_field() {
    let path = scenes_dir().join("sod-t1.json");
    for (set, want) in [
        (r#"scheme.detectors=["pad","pad"]"#, "twice"),
        (
            r#"scheme.detectors=["plateau","dmp"]"#,
            "needs `dmp` before it",
        ),
        (
            r#"scheme.detectors=["pad","curvature"]"#,
            "scheme.detectors",
        ),
    ] {
        let e = Scene::load(&path, &[set.to_string()]).unwrap_err();
        assert!(
            e.contains("scheme.detectors") && e.contains(want),
            "{set}: {e}"
        );
    }
}
