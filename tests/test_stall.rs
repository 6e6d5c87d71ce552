//! No silent stall (issue 15, item 1): the two cubic runs of the issue that
//! crawled toward the step cap with `summary.failure` null now stop with a
//! named failure (step, time, the two particles and their states, the reason),
//! `study run` exits with 1, and the run ends within 20 × the steps the base
//! scheme needs for the same case.

use std::path::PathBuf;
use std::process::Command;

/// `study run SCENE --out DIR SETS...`: exit code and the `summary` member.
fn run(scene: &str, name: &str, sets: &[String]) -> (i32, serde_json::Value, String) {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR"))
        .join(format!("stall-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let mut args = vec![
        "run".to_string(),
        scene.to_string(),
        "--out".into(),
        dir.display().to_string(),
    ];
    for s in sets {
        args.push("--set".into());
        args.push(s.clone());
    }
    let o = Command::new(env!("CARGO_BIN_EXE_study"))
        .args(&args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("spawn study");
    let text = std::fs::read_to_string(dir.join("summary.json")).expect("summary written");
    let v: serde_json::Value = serde_json::from_str(&text).unwrap();
    let _ = std::fs::remove_dir_all(&dir);
    (
        o.status.code().expect("exit code"),
        v["summary"].clone(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

/// Runs `scene` with `sets` at degree 3 (must fail on a crossing) and at
/// degree 0 (must finish), and checks the failure and the step budget.
fn fails_fast(scene: &str, name: &str, sets: &[&str]) {
    let with = |d: usize| {
        let mut v: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
        v.push(format!("scheme.degree={d}"));
        v
    };
    let (code0, base, err0) = run(scene, &format!("{name}-base"), &with(0));
    assert_eq!(code0, 0, "base scheme: {err0}");
    let (code, s, err) = run(scene, &format!("{name}-cubic"), &with(3));
    assert_eq!(code, 1, "{err}");
    let f = s["failure"].as_str().expect("a named failure");
    assert!(f.starts_with("step "), "{f}");
    assert!(f.contains(", t = "), "{f}");
    assert!(f.contains("changed order"), "{f}");
    assert!(
        f.contains("rho = ") && f.contains("p = ") && f.contains("V/V0 = "),
        "{f}"
    );
    assert!(err.contains("run failed: step"), "{err}");
    let (steps, base_steps) = (
        s["steps"].as_u64().unwrap(),
        base["steps"].as_u64().unwrap(),
    );
    assert!(
        steps < 20 * base_steps,
        "{steps} steps against {base_steps} of the base scheme"
    );
    assert!(s["t_final"].as_f64().unwrap() < base["t_final"].as_f64().unwrap());
}

/// Toro's Table 6.2 test 5, the Toro 3 shock seen from a frame moving with
/// −19.59745 (built from `sod-t1`), at N = 200: the case (about 3 s in
/// release; it used to run toward the 10⁷-step cap).
#[test]
fn moving_frame_strong_shock_cubic_fails_fast() {
    fails_fast(
        "sod-t1",
        "moving",
        &[
            "particles.n=200",
            "initial.left=[1,-19.59745,1000]",
            "initial.right=[1,-19.59745,0.01]",
            "initial.interface=0.8",
            "time.t_end=0.012",
        ],
    );
}

/// The Toro 3 case at N = 400 (about 7 s in release).
#[test]
#[ignore = "release: Toro 3 cubic at N = 400, about 7 s"]
fn toro3_cubic_at_400_fails_fast() {
    fails_fast("toro3", "toro3", &["particles.n=400"]);
}

/// The `robust` preset (the DMP on ρ and p) runs the moving-frame case that the
/// paper's chain cannot (above) to its end, closer to the exact solution than
/// the base scheme (measured: L1 ρ 0.086 against 0.147, L1 p 8.16 against 21.4;
/// before the preset normalised the pair sums, 0.119 and 11.0).
#[test]
fn robust_preset_finishes_the_moving_frame_shock() {
    let sets: Vec<String> = [
        "particles.n=200",
        "initial.left=[1,-19.59745,1000]",
        "initial.right=[1,-19.59745,0.01]",
        "initial.interface=0.8",
        "time.t_end=0.012",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    let scene = |extra: &[&str]| {
        let mut v = sets.clone();
        v.extend(extra.iter().map(|s| s.to_string()));
        sphmood::harness::named_scene("sod-t1", &v).unwrap()
    };
    let opts = sphmood::harness::run::RunOptions::default();
    let base = sphmood::harness::run_case(&scene(&["scheme.degree=0"]), &opts).unwrap();
    let rob =
        sphmood::harness::run_case(&scene(&["scheme.degree=3", "scheme.preset=robust"]), &opts)
            .unwrap();
    assert!(rob.summary.failure.is_none(), "{:?}", rob.summary.failure);
    assert_eq!(rob.summary.t_final, 0.012);
    let l1 = |c: &sphmood::harness::CaseOutput, v: &str| c.errors[v].l1;
    for v in ["rho", "p"] {
        assert!(
            l1(&rob, v) < l1(&base, v),
            "{v}: {} vs {}",
            l1(&rob, v),
            l1(&base, v)
        );
    }
}

/// A steady march that moves away from its steady state stops on the
/// divergence guard (`time.steady.diverge`), with the reason, instead of
/// running to the time cap: cubic MOOD on disordered Ringleb particles (32²,
/// amplitude 0.25 of the spacing, seed 1), whose residual passes 100× its
/// first value within a few dozen steps. The same run on the lattice, and
/// the disordered linear run, converge with the guard on.
#[test]
fn diverging_steady_run_stops_on_the_guard() {
    let disordered = |d: usize| {
        vec![
            "particles.layout=perturbed".to_string(),
            "particles.amplitude=0.25".into(),
            "particles.seed=1".into(),
            "time.steady.diverge=100".into(),
            format!("scheme.degree={d}"),
        ]
    };
    let (code, s, err) = run("ringleb", "diverge-d3", &disordered(3));
    assert_eq!(code, 1, "{err}");
    let f = s["failure"].as_str().expect("a named failure");
    assert!(f.contains("steady state diverging"), "{f}");
    assert!(f.contains("time.steady.diverge"), "{f}");
    assert!(s["steps"].as_u64().unwrap() < 200, "{s}");

    let (code, s, err) = run("ringleb", "diverge-d1", &disordered(1));
    assert_eq!(code, 0, "{err}");
    assert!(s["failure"].is_null(), "{s}");
    assert_eq!(s["steady"]["converged"], true, "{s}");

    let lattice = [
        "time.steady.diverge=100".to_string(),
        "scheme.degree=3".into(),
    ];
    let (code, s, err) = run("ringleb", "diverge-lattice", &lattice);
    assert_eq!(code, 0, "{err}");
    assert_eq!(s["steady"]["converged"], true, "{s}");
}

/// `time.steady.diverge` must be 0 (off) or a factor above 1; anything else
/// is refused with the field's name and range.
#[test]
fn diverge_factor_out_of_range_is_refused() {
    for bad in ["0.5", "-1", "1"] {
        let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("stall-diverge-bad");
        let o = Command::new(env!("CARGO_BIN_EXE_study"))
            .args(["run", "ringleb", "--out"])
            .arg(&dir)
            .args(["--set", &format!("time.steady.diverge={bad}")])
            .current_dir(env!("CARGO_MANIFEST_DIR"))
            .output()
            .expect("spawn study");
        assert_eq!(o.status.code(), Some(2), "{bad}");
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(
            err.contains("time.steady.diverge") && err.contains("> 1"),
            "{bad}: {err}"
        );
    }
}
