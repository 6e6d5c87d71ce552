//! The steady-state stopping rule (`time.steady`, docs/scenes.md): the relative
//! threshold, the round-off floor `floor_ulps`, and the step cap.

use sphmood::run::{RunOptions, run};
use sphmood::scene::{Scene, scenes_dir};
use sphmood::setup::build;

fn ringleb(sets: &[&str]) -> Scene {
    let mut all = vec!["particles.n=16", "scheme.degree=1"];
    all.extend_from_slice(sets);
    let sets: Vec<String> = all.iter().map(|s| s.to_string()).collect();
    Scene::load(&scenes_dir().join("ringleb.json"), &sets).unwrap()
}

fn steady(scene: &Scene) -> (sphmood::run::SteadyInfo, u64, f64) {
    let p0 = build::<2>(scene, Some(&sphmood::exact::ringleb)).unwrap();
    let r = run(scene, p0, &RunOptions::default()).unwrap();
    assert!(r.summary.failure.is_none(), "{:?}", r.summary.failure);
    (r.summary.steady.unwrap(), r.summary.steps, r.summary.dt_max)
}

/// An unreachable relative threshold (10^-14 of the first residual) runs to the
/// step cap without a floor, and stops at the floor with one: the last residual
/// is below `floor_ulps · ε / dt`, the one before was not (the run stopped at the
/// first step that met it), and the log of `--residual-log` shows the same.
#[test]
fn round_off_floor_ends_a_run_whose_threshold_is_unreachable() {
    let (s, steps, _) = steady(&ringleb(&[
        "time.steady.tol=1e-14",
        "time.steady.floor_ulps=0",
        "time.max_steps=60",
    ]));
    assert!(s.hit_cap && !s.converged && !s.at_floor, "{s:?}");
    assert_eq!(steps, 60);

    let floor = 2000.0;
    let scene = ringleb(&[
        "time.steady.tol=1e-14",
        &format!("time.steady.floor_ulps={floor}"),
        "time.max_steps=5000",
    ]);
    let log = std::env::temp_dir().join(format!("sphmood-floor-{}.csv", std::process::id()));
    let p0 = build::<2>(&scene, Some(&sphmood::exact::ringleb)).unwrap();
    let opts = RunOptions {
        progress: false,
        residual_log: Some(log.clone()),
    };
    let r = run(&scene, p0, &opts).unwrap();
    let s = r.summary.steady.unwrap();
    assert!(s.converged && s.at_floor && !s.hit_cap, "{s:?}");
    let text = std::fs::read_to_string(&log).unwrap();
    let _ = std::fs::remove_file(&log);
    let rows: Vec<(f64, f64)> = text
        .lines()
        .skip(1)
        .map(|l| {
            let v: Vec<f64> = l.split(',').map(|x| x.parse().unwrap()).collect();
            (v[2], v[3])
        })
        .collect();
    assert_eq!(rows.len() as u64, r.summary.steps);
    let ulps = |(dt, res): (f64, f64)| res * dt / f64::EPSILON;
    let last = *rows.last().unwrap();
    assert_eq!(last.1, s.residual);
    assert!(ulps(last) < floor, "{}", ulps(last));
    assert!(rows[..rows.len() - 1].iter().all(|&x| ulps(x) >= floor));
    eprintln!(
        "floor {floor} ulps: stopped at step {} with {:.1} ulps",
        rows.len(),
        ulps(last)
    );
}

/// A reachable threshold is not affected by a floor below it, and the Ringleb
/// scene's own floor (16 ulps) does not end the linear 16² run early: it stops
/// where a run without floor stops.
#[test]
fn floor_below_the_threshold_changes_nothing() {
    let (a, na, _) = steady(&ringleb(&["time.steady.floor_ulps=0"]));
    let (b, nb, _) = steady(&ringleb(&[]));
    assert!(a.converged && b.converged && !b.at_floor);
    assert_eq!((na, a.residual), (nb, b.residual));
}

/// Bad floors are rejected with the field's name and range.
#[test]
fn bad_floor_is_rejected() {
    for bad in ["-1", "1e7"] {
        let e = Scene::load(
            &scenes_dir().join("ringleb.json"),
            &[format!("time.steady.floor_ulps={bad}")],
        )
        .unwrap_err();
        assert!(
            e.contains("time.steady.floor_ulps") && e.contains("[0, 1e6]"),
            "{e}"
        );
    }
}
