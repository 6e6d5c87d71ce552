//! The steady-state stopping rule (`time.steady`, docs/scenes.md): the relative
//! threshold, the round-off floor `floor_ulps`, and the step cap.

use sphmood::harness::run::{RunOptions, run};
use sphmood::scene::setup::build;
use sphmood::scene::{Scene, scenes_dir};

/// Ringleb's exact state as a scene's `[ρ, u, v, p]`.
fn ringleb_state(x: &[f64]) -> Result<Vec<f64>, String> {
    sphmood::harness::exact::ringleb(x).map(|s| s.to_vec())
}

fn ringleb(sets: &[&str]) -> Scene {
    let mut all = vec!["particles.n=16", "scheme.degree=1"];
    all.extend_from_slice(sets);
    let sets: Vec<String> = all.iter().map(|s| s.to_string()).collect();
    Scene::load(&scenes_dir().join("ringleb.json"), &sets).unwrap()
}

fn steady(scene: &Scene) -> (sphmood::harness::run::SteadyInfo, u64, f64) {
    let p0 = build::<2>(scene, Some(&ringleb_state)).unwrap();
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
    let p0 = build::<2>(&scene, Some(&ringleb_state)).unwrap();
    let opts = RunOptions {
        progress: false,
        residual_log: Some(log.clone()),
        ..Default::default()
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

/// A floor below the level at which the threshold is met changes nothing; a
/// floor above it ends the run earlier, at the floor. Linear 16², whose stop
/// residual is measured first (in ulps per step, `r · dt / ε`).
#[test]
fn floor_acts_only_above_the_residual_level_of_the_threshold() {
    let (a, na, dt) = steady(&ringleb(&["time.steady.floor_ulps=0"]));
    assert!(a.converged && !a.at_floor);
    let level = a.residual * dt / f64::EPSILON;
    let below = format!("time.steady.floor_ulps={}", 0.5 * level);
    let (b, nb, _) = steady(&ringleb(&[&below]));
    assert!(b.converged && !b.at_floor, "{b:?}");
    assert_eq!((na, a.residual), (nb, b.residual));
    let above = format!("time.steady.floor_ulps={}", 2.0 * level);
    let (c, nc, _) = steady(&ringleb(&[&above]));
    assert!(c.converged && c.at_floor, "{c:?}");
    assert!(nc < na, "{nc} vs {na}");
    eprintln!("stop level {level:.0} ulps at step {na}; floor 2x: step {nc}");
}

/// Default scenes serialise without the new fields, so the fingerprints of the
/// cases stored before `mood_loop` and `floor_ulps` existed stay valid.
#[test]
fn default_fields_are_not_serialised() {
    let s = Scene::load(&scenes_dir().join("sod-t1.json"), &[]).unwrap();
    let j = serde_json::to_string(&s).unwrap();
    assert!(!j.contains("mood_loop"), "{j}");
    let r = Scene::load(
        &scenes_dir().join("ringleb.json"),
        &["time.steady.floor_ulps=0".to_string()],
    )
    .unwrap();
    let j = serde_json::to_string(&r).unwrap();
    assert!(
        !j.contains("\"floor_ulps\"") && j.contains("\"steady\""),
        "{j}"
    );
    let b = Scene::load(
        &scenes_dir().join("sod-t1.json"),
        &["scheme.mood_loop=\"bounded\"".to_string()],
    )
    .unwrap();
    assert!(
        serde_json::to_string(&b)
            .unwrap()
            .contains("\"mood_loop\":\"bounded\"")
    );
}

/// `--residual-log` on a transient scene is an error that says why.
#[test]
fn residual_log_needs_a_steady_scene() {
    let s = Scene::load(&scenes_dir().join("sod-t1.json"), &[]).unwrap();
    let p0 = build::<1>(&s, None).unwrap();
    let opts = RunOptions {
        progress: false,
        residual_log: Some(std::env::temp_dir().join("sphmood-never-written.csv")),
        ..Default::default()
    };
    let e = run(&s, p0, &opts).unwrap_err();
    assert!(
        e.contains("time.steady") && e.contains("residual log"),
        "{e}"
    );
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
