//! Exit codes of `study run` (docs/scenes.md, "Exit codes"): 0 finished,
//! 1 stopped on an inadmissible state, 2 bad input (the same code as clap's
//! usage errors), 3 stopped at a step or time cap, 130/143 interrupted by
//! SIGINT/SIGTERM after writing a checkpoint (a rerun continues it, bitwise).
//! Each case runs the built `study` binary on a small scene.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// A fresh output directory (not created) for one case.
fn out_dir(name: &str) -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR"))
        .join(format!("exit-codes-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

fn study(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_study"))
        .args(args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("spawn study")
}

/// `study run SCENE --out DIR ARGS...`: the exit code and the run's summary
/// (`None` if no summary.json was written).
fn run(scene: &str, name: &str, args: &[&str]) -> (i32, Option<serde_json::Value>, String) {
    let dir = out_dir(name);
    let mut all = vec!["run", scene, "--out", dir.to_str().unwrap()];
    all.extend_from_slice(args);
    let o = study(&all);
    let code = o.status.code().expect("exit code");
    let summary = std::fs::read_to_string(dir.join("summary.json"))
        .ok()
        .map(|t| serde_json::from_str::<serde_json::Value>(&t).unwrap()["summary"].clone());
    let stderr = String::from_utf8_lossy(&o.stderr).into_owned();
    let _ = std::fs::remove_dir_all(&dir);
    (code, summary, stderr)
}

#[test]
fn a_finished_run_exits_0() {
    let (code, s, err) = run("sod-t1", "finished", &["--set", "particles.n=50"]);
    assert_eq!(code, 0, "{err}");
    let s = s.expect("summary written");
    assert_eq!(s["hit_step_cap"], false);
    assert!(s["failure"].is_null());
    assert_eq!(s["t_final"], 0.2);
}

#[test]
fn a_run_at_its_step_cap_exits_3() {
    let (code, s, err) = run(
        "sod-t1",
        "step-cap",
        &["--set", "particles.n=50", "--set", "time.max_steps=3"],
    );
    assert_eq!(code, 3, "{err}");
    let s = s.expect("summary written at the cap too");
    assert_eq!(s["hit_step_cap"], true);
    assert_eq!(s["steps"], 3);
    assert!(err.contains("step cap"), "{err}");
}

#[test]
fn a_steady_run_at_its_step_cap_exits_3() {
    let (code, s, err) = run(
        "ringleb",
        "steady-cap",
        &["--set", "particles.n=8", "--set", "time.max_steps=3"],
    );
    assert_eq!(code, 3, "{err}");
    let s = s.expect("summary written");
    assert_eq!(s["steady"]["converged"], false);
    assert_eq!(s["steady"]["hit_cap"], true);
}

#[test]
fn a_run_stopped_on_an_inadmissible_state_exits_1() {
    // CFL 10: the first step of the first-order scheme jumps to t_end and its
    // (parachute) candidate has a negative density at the interface.
    let (code, s, err) = run(
        "sod-t1",
        "failure-cfl",
        &["--set", "particles.n=50", "--set", "scheme.cfl=10"],
    );
    assert_eq!(code, 1, "{err}");
    let s = s.expect("summary written (last accepted particles)");
    assert!(
        s["failure"].as_str().unwrap().contains("inadmissible"),
        "{s}"
    );
    // AV-SPH with the continuity density and no viscous time-step term
    // (docs/scenes.md, `scheme.av`): a negative density at step 2.
    let (code, s, err) = run(
        "sod-t1",
        "failure-av",
        &[
            "--set",
            "particles.n=100",
            "--set",
            "scheme.name=av-sph",
            "--set",
            "scheme.av.density=continuity",
            "--set",
            "scheme.av.viscous_dt=false",
        ],
    );
    assert_eq!(code, 1, "{err}");
    assert!(s.expect("summary")["failure"].is_string());
}

#[test]
fn bad_input_exits_2_and_writes_nothing() {
    let cases: &[(&[&str], &str)] = &[
        (&["--set", "scheme.degre=3"], "unknown field `degre`"),
        (&["--set", "scheme.degree=4"], "must be 0, 1, 2 or 3, got 4"),
        (&["--set", "particles.n=1"], "particles"),
        (&["--set", "scheme.cfl=-1"], "scheme.cfl"),
        (&["--set", "time"], "expected KEY=VALUE"),
        (
            &["--residual-log", "/nonexistent/r.csv"],
            "no `time.steady` rule",
        ),
        (&["--bogus"], "unexpected argument '--bogus'"),
        (&["--threads", "0"], "--threads: must be >= 1"),
        (&["--threads", "many"], "invalid value 'many'"),
    ];
    for (i, (args, needle)) in cases.iter().enumerate() {
        let dir = out_dir(&format!("bad-{i}"));
        let mut all = vec!["run", "sod-t1", "--out", dir.to_str().unwrap()];
        all.extend_from_slice(args);
        let o = study(&all);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(needle), "{args:?}: {needle:?} not in {err}");
        assert!(
            !Path::new(&dir).exists(),
            "{args:?}: wrote {}",
            dir.display()
        );
    }
    // An unknown scene, and a missing required argument (clap).
    let o = study(&["run", "no-such-scene", "--out", "/nonexistent/x"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("not a named scene"));
    let o = study(&["run", "sod-t1"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("--out"));
    let o = study(&["no-such-command"]);
    assert_eq!(o.status.code(), Some(2));
    // Options that only the disorder study reads are refused on the lattice study.
    let dir = out_dir("bad-presets");
    let o = study(&[
        "ringleb",
        "--presets",
        "robust",
        "--seeds",
        "4",
        "--amplitudes",
        "0.1,0.3",
        "--out",
        dir.to_str().unwrap(),
    ]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains("--amplitudes, --seeds, --presets: only with --disorder"),
        "{err}"
    );
    assert!(!Path::new(&dir).exists());
}

#[test]
fn help_exits_0() {
    for args in [&["--help"][..], &["run", "--help"], &["ringleb", "--help"]] {
        let o = study(args);
        assert_eq!(o.status.code(), Some(0), "{args:?}");
        assert!(String::from_utf8_lossy(&o.stdout).contains("Usage"));
    }
}

/// `study run SCENE --out DIR ARGS...` as a child whose output is captured.
fn spawn_run(dir: &Path, args: &[&str]) -> std::process::Child {
    Command::new(env!("CARGO_BIN_EXE_study"))
        .args(["run", "sod-t1", "--out", dir.to_str().unwrap()])
        .args(args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("spawn study")
}

/// Sends `signal` to a child once its first checkpoint is on disk (so it is in
/// its time loop); returns the exit code and stderr.
fn interrupt(dir: &Path, args: &[&str], signal: &str) -> (i32, String) {
    let child = spawn_run(dir, args);
    let start = std::time::Instant::now();
    while !dir.join("checkpoint.bin").exists() {
        assert!(start.elapsed().as_secs() < 120, "no checkpoint after 120 s");
        std::thread::sleep(std::time::Duration::from_millis(10));
    }
    let sent = Command::new("kill")
        .args([signal, &child.id().to_string()])
        .status()
        .expect("kill");
    assert!(sent.success());
    let o = child.wait_with_output().expect("wait");
    (
        o.status
            .code()
            .expect("an exit code, not death by the signal"),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

/// A long enough run (about 500 steps) with a checkpoint every 20 ms.
const LONG: [&str; 6] = [
    "--set",
    "particles.n=300",
    "--set",
    "scheme.degree=3",
    "--checkpoint-every",
    "0.02",
];

#[test]
fn sigint_writes_a_checkpoint_exits_130_and_a_rerun_continues_bitwise() {
    let dir = out_dir("sigint");
    let (code, err) = interrupt(&dir, &LONG, "-INT");
    assert_eq!(code, 130, "{err}");
    let line = err
        .lines()
        .find(|l| l.starts_with("SIGINT: "))
        .unwrap_or_else(|| panic!("no SIGINT line: {err}"));
    assert!(
        line.contains("stopped at step")
            && line.contains("checkpoint written to")
            && line.contains("checkpoint.bin")
            && line.contains("to continue, run: "),
        "{line}"
    );
    assert!(!dir.join("summary.json").exists());
    // Rerunning the same command continues from the checkpoint...
    let o = spawn_run(&dir, &LONG).wait_with_output().unwrap();
    let err2 = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(0), "{err2}");
    assert!(
        err2.contains("continuing from the checkpoint of step"),
        "{err2}"
    );
    assert!(!dir.join("checkpoint.bin").exists(), "removed at the end");
    // ...to the particles of an uninterrupted run.
    let whole = out_dir("sigint-whole");
    let o = spawn_run(&whole, &LONG).wait_with_output().unwrap();
    assert_eq!(o.status.code(), Some(0));
    let a = std::fs::read(dir.join("particles.csv")).unwrap();
    let b = std::fs::read(whole.join("particles.csv")).unwrap();
    assert!(
        a == b,
        "continued particles differ from the uninterrupted run"
    );
    let steps = |d: &Path| {
        let t = std::fs::read_to_string(d.join("summary.json")).unwrap();
        let v: serde_json::Value = serde_json::from_str(&t).unwrap();
        (
            v["summary"]["steps"].clone(),
            v["summary"]["neighbour_evaluations"].clone(),
            v["summary"]["mood"].clone(),
        )
    };
    assert_eq!(steps(&dir), steps(&whole));
    let _ = std::fs::remove_dir_all(&dir);
    let _ = std::fs::remove_dir_all(&whole);
}

#[test]
fn sigterm_writes_a_checkpoint_and_exits_143() {
    let dir = out_dir("sigterm");
    let (code, err) = interrupt(&dir, &LONG, "-TERM");
    assert_eq!(code, 143, "{err}");
    assert!(err.contains("SIGTERM: sod-t1 stopped at step"), "{err}");
    assert!(dir.join("checkpoint.bin").exists());
    // --resume continues it; without a checkpoint it is an input error.
    let _ = std::fs::remove_dir_all(&dir);
    let (code, _, err) = run("sod-t1", "resume-none", &["--resume"]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("--resume: no checkpoint"), "{err}");
}
