//! Bad scene files are rejected with an error that names the field (and the file),
//! never a panic (`src/scene/mod.rs`); the `study run` command turns such an error
//! into one clear line on stderr and a non-zero exit status, and a good run writes
//! `particles.csv` and `summary.json` in the documented formats.

use serde_json::{Value, json};
use sphmood::scene::{Scene, scenes_dir};
use std::path::{Path, PathBuf};
use std::process::Command;

/// A valid 1D scene (Sod T1 at 40 particles).
fn good() -> Value {
    json!({
        "name": "sod-small",
        "dimension": 1,
        "gamma": 1.4,
        "particles": {"layout": "lattice", "min": [0.0], "max": [1.0], "n": 40},
        "initial": {"type": "riemann", "interface": 0.5, "left": [1.0, 0.0, 1.0], "right": [0.125, 0.0, 0.1]},
        "scheme": {"degree": 0, "cfl": 0.3},
        "time": {"t_end": 0.2}
    })
}

/// A valid 2D perturbed-lattice scene.
fn good_perturbed() -> Value {
    json!({
        "name": "perturbed",
        "dimension": 2,
        "particles": {"layout": "perturbed", "min": [0.0, 0.0], "max": [1.0, 1.0], "n": 8, "amplitude": 0.3, "seed": 1},
        "initial": {"type": "uniform", "state": [1.0, 0.0, 0.0, 1.0]},
        "time": {"t_end": 0.1}
    })
}

/// `doc` with the value at the dotted path `key` replaced (or removed for `None`).
fn edit(mut doc: Value, key: &str, value: Option<Value>) -> Value {
    let parts: Vec<&str> = key.split('.').collect();
    let mut cur = &mut doc;
    for part in &parts[..parts.len() - 1] {
        cur = cur.get_mut(*part).unwrap();
    }
    let obj = cur.as_object_mut().unwrap();
    match value {
        Some(v) => {
            obj.insert(parts[parts.len() - 1].to_string(), v);
        }
        None => {
            assert!(obj.remove(parts[parts.len() - 1]).is_some(), "{key}");
        }
    }
    doc
}

/// The bad scenes: (what is wrong, document, words the message must contain).
fn bad_scenes() -> Vec<(&'static str, Value, Vec<&'static str>)> {
    vec![
        (
            "missing top-level field",
            edit(good(), "time", None),
            vec!["time"],
        ),
        (
            "missing nested field",
            edit(good(), "time.t_end", None),
            vec!["t_end"],
        ),
        (
            "missing particle count",
            edit(good(), "particles.n", None),
            vec!["n"],
        ),
        (
            "wrong type (string for a number)",
            edit(good(), "gamma", Some(json!("heavy"))),
            vec!["gamma"],
        ),
        (
            "wrong type in a nested table",
            edit(good(), "time.t_end", Some(json!("soon"))),
            vec!["time.t_end"],
        ),
        (
            "wrong type of a scheme setting",
            edit(good(), "scheme.mood", Some(json!(3))),
            vec!["scheme.mood"],
        ),
        (
            // The path stops at `particles` (see the ignored test below).
            "negative N",
            edit(good(), "particles.n", Some(json!(-5))),
            vec!["particles"],
        ),
        (
            "N too small",
            edit(good(), "particles.n", Some(json!(1))),
            vec!["particles.n", "2"],
        ),
        (
            "gamma = 1",
            edit(good(), "gamma", Some(json!(1.0))),
            vec!["gamma", "> 1"],
        ),
        (
            "gamma < 1",
            edit(good(), "gamma", Some(json!(0.5))),
            vec!["gamma", "> 1"],
        ),
        (
            "CFL = 0",
            edit(good(), "scheme.cfl", Some(json!(0.0))),
            vec!["scheme.cfl"],
        ),
        (
            "CFL < 0",
            edit(good(), "scheme.cfl", Some(json!(-1.0))),
            vec!["scheme.cfl"],
        ),
        (
            "unknown top-level field",
            edit(good(), "colour", Some(json!("blue"))),
            vec!["colour"],
        ),
        (
            "unknown scheme field",
            edit(good(), "scheme.limiter", Some(json!("minmod"))),
            vec!["limiter"],
        ),
        (
            "degree 4",
            edit(good(), "scheme.degree", Some(json!(4))),
            vec!["scheme.degree", "0, 1, 2 or 3"],
        ),
        (
            "negative DMP relaxation",
            edit(good(), "scheme.dmp_relax", Some(json!(-0.5))),
            vec!["scheme.dmp_relax", ">= 0"],
        ),
        (
            "negative DMP floor",
            edit(good(), "scheme.dmp_floor", Some(json!(-1e-3))),
            vec!["scheme.dmp_floor", ">= 0"],
        ),
        (
            "shock_smooth not a boolean",
            edit(good(), "scheme.shock_smooth", Some(json!(1))),
            vec!["scheme.shock_smooth"],
        ),
        (
            "amplitude = 0.5",
            edit(good_perturbed(), "particles.amplitude", Some(json!(0.5))),
            vec!["particles.amplitude", "0.5"],
        ),
        (
            "amplitude > 0.5",
            edit(good_perturbed(), "particles.amplitude", Some(json!(0.7))),
            vec!["particles.amplitude"],
        ),
        (
            "wrong type inside a tagged table",
            edit(good(), "initial.interface", Some(json!("middle"))),
            vec!["initial"],
        ),
        (
            "negative density",
            edit(good(), "initial.left", Some(json!([-1.0, 0.0, 1.0]))),
            vec!["initial.left", "density"],
        ),
    ]
}

#[test]
fn good_scenes_are_accepted() {
    Scene::from_value(good()).unwrap();
    Scene::from_value(good_perturbed()).unwrap();
}

#[test]
fn bad_scenes_give_errors_that_name_the_field() {
    for (what, doc, words) in bad_scenes() {
        let r = std::panic::catch_unwind(|| Scene::from_value(doc.clone()));
        let r = r.unwrap_or_else(|_| panic!("{what}: Scene::from_value panicked"));
        let e = match r {
            Ok(_) => panic!("{what}: accepted"),
            Err(e) => e,
        };
        eprintln!("{what}: {e}");
        for w in &words {
            assert!(
                e.contains(w),
                "{what}: message `{e}` does not mention `{w}`"
            );
        }
    }
}

/// A fresh scratch directory for one test.
fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!(
        "sphmood-scene-errors-{}-{name}",
        std::process::id()
    ));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn write_json(path: &Path, doc: &Value) {
    std::fs::write(path, serde_json::to_string_pretty(doc).unwrap()).unwrap();
}

#[test]
fn scene_load_errors_name_the_file_and_the_field() {
    let dir = scratch("load");
    for (k, (what, doc, words)) in bad_scenes().into_iter().enumerate() {
        let path = dir.join(format!("bad-{k}.json"));
        write_json(&path, &doc);
        let e = match Scene::load(&path, &[]) {
            Ok(_) => panic!("{what}: accepted"),
            Err(e) => e,
        };
        assert!(
            e.contains(&path.display().to_string()),
            "{what}: message `{e}` does not name the file"
        );
        for w in &words {
            assert!(
                e.contains(w),
                "{what}: message `{e}` does not mention `{w}`"
            );
        }
    }
    // Not JSON at all, and a file that does not exist.
    let path = dir.join("broken.json");
    std::fs::write(&path, "{\"name\": \"x\", ").unwrap();
    let e = Scene::load(&path, &[]).unwrap_err();
    assert!(e.contains("broken.json") && e.contains("JSON"), "{e}");
    let e = Scene::load(&dir.join("absent.json"), &[]).unwrap_err();
    assert!(e.contains("absent.json"), "{e}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn set_overrides_are_validated_like_the_file() {
    let path = scenes_dir().join("sod-t1.json");
    let ok = Scene::load(&path, &["scheme.cfl=0.25".into(), "particles.n=64".into()]).unwrap();
    assert_eq!(ok.scheme.cfl, 0.25);
    for (set, field) in [
        ("scheme.cfl=-1", "scheme.cfl"),
        ("scheme.degree=7", "scheme.degree"),
        ("scheme.dmp_floor=-1", "scheme.dmp_floor"),
        ("particles.n=-3", "particles"),
        ("gamma=1", "gamma"),
        ("scheme.colour=1", "colour"),
    ] {
        let e = Scene::load(&path, &[set.to_string()]).unwrap_err();
        assert!(
            e.contains("sod-t1.json") && e.contains(field),
            "--set {set}: message `{e}`"
        );
    }
    let e = Scene::load(&path, &["scheme.cfl".to_string()]).unwrap_err();
    assert!(e.contains("KEY=VALUE"), "{e}");
}

/// Errors inside the internally tagged tables (`particles`, `initial`, `boundary`)
/// should name the inner field, as errors elsewhere do (`time.t_end`,
/// `scheme.mood`). They stop at the table: serde buffers a tagged enum's content
/// before choosing the variant, and `serde_path_to_error` cannot see inside the
/// buffer; a negative count also reports the internal type name (`untagged enum
/// Count`) instead of the allowed values.
#[test]
fn type_errors_inside_tagged_tables_name_the_inner_field() {
    for (doc, field) in [
        (edit(good(), "particles.n", Some(json!(-5))), "particles.n"),
        (
            edit(good(), "particles.n", Some(json!("many"))),
            "particles.n",
        ),
        (
            edit(good(), "particles.min", Some(json!(0.0))),
            "particles.min",
        ),
        (
            edit(good(), "initial.interface", Some(json!("middle"))),
            "initial.interface",
        ),
    ] {
        let e = Scene::from_value(doc).unwrap_err();
        assert!(
            e.contains(&format!("`{field}`")),
            "message `{e}` does not name `{field}`"
        );
    }
}

fn study() -> Command {
    Command::new(env!("CARGO_BIN_EXE_study"))
}

/// The binary failed with exactly one line on stderr, an `error:` line that
/// contains every word in `words`, and no panic.
fn assert_one_clear_error(out: &std::process::Output, words: &[&str]) {
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        !out.status.success(),
        "exit status {:?}; stderr: {stderr}",
        out.status
    );
    assert!(!stderr.contains("panicked"), "panic: {stderr}");
    assert!(!stderr.contains("RUST_BACKTRACE"), "panic: {stderr}");
    let lines: Vec<&str> = stderr.lines().filter(|l| !l.trim().is_empty()).collect();
    assert_eq!(lines.len(), 1, "expected one error line, got: {stderr}");
    assert!(lines[0].starts_with("error: "), "{stderr}");
    for w in words {
        assert!(
            lines[0].contains(w),
            "`{}` does not mention `{w}`",
            lines[0]
        );
    }
}

#[test]
fn study_run_rejects_a_bad_scene_file_with_one_error_line() {
    let dir = scratch("binary-bad");
    let bad = dir.join("bad.json");
    write_json(&bad, &edit(good(), "scheme.cfl", Some(json!(-0.5))));
    let out = study()
        .args(["run", bad.to_str().unwrap(), "--out"])
        .arg(dir.join("out"))
        .output()
        .unwrap();
    assert_one_clear_error(&out, &["bad.json", "scheme.cfl"]);
    assert!(!dir.join("out").exists(), "a rejected scene wrote output");

    let unknown = dir.join("unknown.json");
    write_json(&unknown, &edit(good(), "colour", Some(json!("blue"))));
    let out = study()
        .args(["run", unknown.to_str().unwrap(), "--out"])
        .arg(dir.join("out"))
        .output()
        .unwrap();
    assert_one_clear_error(&out, &["unknown.json", "colour"]);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn study_run_rejects_a_bad_override_with_one_error_line() {
    let dir = scratch("binary-set");
    let out = study()
        .args(["run", "sod-t1", "--out"])
        .arg(dir.join("out"))
        .args(["--set", "scheme.cfl=-1"])
        .output()
        .unwrap();
    assert_one_clear_error(&out, &["sod-t1.json", "scheme.cfl"]);
    assert!(!dir.join("out").exists(), "a rejected scene wrote output");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn study_run_writes_particles_csv_and_summary_json() {
    let dir = scratch("binary-good");
    let out_dir = dir.join("out");
    let out = study()
        .args(["run", "sod-t1", "--out"])
        .arg(&out_dir)
        .args(["--set", "particles.n=50"])
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");

    let csv = std::fs::read_to_string(out_dir.join("particles.csv")).unwrap();
    let mut lines = csv.lines();
    assert_eq!(lines.next(), Some("x,V,rho,u,p,e"));
    let rows: Vec<Vec<f64>> = lines
        .map(|l| l.split(',').map(|v| v.parse::<f64>().unwrap()).collect())
        .collect();
    assert_eq!(rows.len(), 50);
    assert!(
        rows.iter()
            .all(|r| r.len() == 6 && r.iter().all(|v| v.is_finite()))
    );
    // e = p / ((γ − 1) ρ) in every row.
    for r in &rows {
        assert!((r[5] - r[4] / (0.4 * r[2])).abs() <= 1e-12 * r[5], "{r:?}");
    }

    let summary: Value =
        serde_json::from_str(&std::fs::read_to_string(out_dir.join("summary.json")).unwrap())
            .unwrap();
    let s = &summary["summary"];
    assert!(s["steps"].as_u64().unwrap() > 0, "{s}");
    assert_eq!(s["t_final"].as_f64(), Some(0.2));
    assert!(s["wall_s"].as_f64().unwrap() >= 0.0);
    assert!(s["neighbour_evaluations"].as_u64().unwrap() > 0);
    for k in ["mass", "momentum", "energy"] {
        assert!(
            s["drift"][k].as_f64().unwrap().is_finite(),
            "drift.{k}: {s}"
        );
    }
    let l1 = summary["errors"]["rho"]["l1"].as_f64().unwrap();
    assert!(l1 > 0.0 && l1 < 0.1, "errors.rho.l1 = {l1}");
    assert!(
        !summary["provenance"]["commit"].as_str().unwrap().is_empty(),
        "{summary}"
    );
    assert_eq!(summary["scene"]["particles"]["n"], json!(50));
    let _ = std::fs::remove_dir_all(&dir);
}
