//! Quick forms of the extremes suite (issue 8): the cases the scheme is meant to
//! survive — Toro 2 (near-vacuum), 3 and 4 (strong shocks), 5 (colliding shocks),
//! Sod on disordered particles, the 2D point blast — pass with the base scheme and
//! with SPH-MOOD-MLS cubic at reduced resolution; a far too large CFL fails
//! cleanly (a message naming step, time, particle and state; no NaN recorded);
//! and the work-precision timing protocol excludes the warm-up and reports the
//! spread of the repeats.

use sphmood::harness::run::RunOptions;
use sphmood::harness::{StoredCase, named_scene, run_case};
use sphmood::studies::extremes::{failure_reason, passed};

/// `study extremes --quick ARGS` from the crate root: exit code, stdout, stderr.
fn quick_study(args: &[&str]) -> (i32, String, String) {
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_study"))
        .arg("extremes")
        .arg("--quick")
        .args(args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("spawn study");
    (
        o.status.code().expect("exit code"),
        String::from_utf8_lossy(&o.stdout).into_owned(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

fn quick(scene: &str, degree: usize, extra: &[&str]) -> StoredCase {
    let mut sets = vec![
        format!("scheme.degree={degree}"),
        "time.max_steps=20000".to_string(),
    ];
    sets.extend(extra.iter().map(|s| s.to_string()));
    let s = named_scene(scene, &sets).unwrap();
    let out = run_case(&s, &RunOptions::default()).unwrap();
    StoredCase {
        summary: out.summary,
        errors: out.errors,
        profile: None,
    }
}

#[test]
fn survivable_extremes_pass_in_quick_form() {
    let cases: [(&str, &[&str]); 6] = [
        ("toro2", &["particles.n=100"]),
        ("toro3", &["particles.n=100"]),
        ("toro4", &["particles.n=100"]),
        ("toro5", &["particles.n=100"]),
        ("sod-disordered", &["particles.n=100"]),
        ("sedov", &["particles.n=20", "initial.radius=0.05"]),
    ];
    for (scene, extra) in cases {
        for degree in [0, 3] {
            let c = quick(scene, degree, extra);
            assert!(
                passed(&c),
                "{scene} degree {degree}: {}",
                failure_reason(&c)
            );
            assert!(c.summary.min_rho > 0.0 && c.summary.min_p > 0.0);
            assert!(c.summary.drift.mass.is_finite() && c.summary.drift.energy.is_finite());
            if scene != "sedov" {
                let l1 = c.l1("rho").expect("an exact solution exists");
                assert!(l1.is_finite() && l1 > 0.0, "{scene}: L1 {l1}");
            }
        }
    }
}

#[test]
fn far_too_large_cfl_fails_cleanly() {
    for degree in [0, 3] {
        let c = quick("sod-t1", degree, &["particles.n=100", "scheme.cfl=5"]);
        assert!(!passed(&c));
        let msg = c
            .summary
            .failure
            .clone()
            .expect("the run must report a failure");
        assert!(
            msg.contains("step 1") && msg.contains("particle") && msg.contains("rho ="),
            "{msg}"
        );
        // Nothing non-finite is recorded as a result.
        assert!(
            c.errors.is_empty(),
            "no errors are measured for a failed run"
        );
        assert!(c.summary.min_rho.is_finite() && c.summary.min_p.is_finite());
        assert!(c.summary.drift.mass.is_finite() && c.summary.drift.energy.is_finite());
    }
}

#[test]
fn timing_protocol_excludes_warmup_and_reports_spread() {
    let p = sphmood::studies::work_precision::measure(
        "sod-t1",
        50,
        &sphmood::studies::work_precision::Config::sph_ale("paper", 1, vec![1, 0]),
        3,
    )
    .unwrap();
    assert!(p.warmup_s > 0.0, "the warm-up run is timed separately");
    assert!(
        p.wall_min <= p.wall_s && p.wall_s <= p.wall_max,
        "median inside the spread"
    );
    assert!(p.wall_max > 0.0 && p.cost > 0);
    assert!(p.error.is_some_and(|e| e.is_finite() && e > 0.0));
}

/// Issue 15: the robust preset on the colliding shocks (Toro Table 4.1 test 4,
/// on the widened particle domain of the suite) at N = 50 and 100 finishes,
/// stays positive and its L1 errors of ρ, u and p fall with N — the case's
/// verdict in `study extremes`. Its smallest pressure stays at the data's
/// within 10⁻⁵ relative: with the limited fallback of issue 26 (item 3) a
/// limited candidate is checked by PAD only, and one undershoots the right
/// state by 1.5·10⁻⁶ of it (46.09493 against 46.09500 at N = 50 and 100;
/// the parachute stayed within 10⁻⁹) — the small-amplitude extrema that
/// `reports/extremes/` counts at 10⁻⁶ (docs/studies.md, § the limited
/// fallback).
#[test]
fn robust_preset_converges_on_the_colliding_shocks_in_quick_form() {
    use sphmood::studies::extremes::{Row, SchemeKind, data_minimum, scene_of, suite, verdict};
    let cases = suite(true);
    let (k, case) = cases
        .iter()
        .enumerate()
        .find(|(_, c)| c.key == "toro41-4")
        .expect("the suite has the colliding shocks");
    let mut rows: Vec<Row> = Vec::new();
    for &n in &case.sizes {
        let scene = scene_of(case, SchemeKind::Robust, n, 20_000).unwrap();
        let out = run_case(&scene, &RunOptions::default()).unwrap();
        let data = StoredCase {
            summary: out.summary,
            errors: out.errors,
            profile: None,
        };
        let l1 = [data.l1("rho"), data.l1("u"), data.l1("p")];
        rows.push(Row {
            case: k,
            scheme: SchemeKind::Robust,
            n,
            particles: data.summary.particles,
            l1: l1
                .iter()
                .all(|x| x.is_some())
                .then(|| l1.map(|x| x.unwrap())),
            data_min: data_minimum(&scene),
            spurious: None,
            data,
        });
    }
    assert!(
        rows[0].data.summary.mood.shock > 0,
        "the shock sensor acted"
    );
    for (i, r) in rows.iter().enumerate() {
        let prev = if i > 0 { Some(&rows[i - 1]) } else { None };
        verdict(r, prev).unwrap_or_else(|e| panic!("N = {}: {e}", r.n));
        let (min_p, data_p) = (r.data.summary.min_p, r.data_min.1);
        assert!(min_p > 0.0, "N = {}: min p {min_p:e}", r.n);
        assert!(
            min_p >= data_p * (1.0 - 1e-5),
            "N = {}: min p {min_p:e} below the data's {data_p:e}",
            r.n
        );
    }
}

/// Issue 15: the suite's LeBlanc size N counts the particles on the scene's
/// `[0, 9]` (t = 6), and that is the same discrete problem as N per unit length
/// on `[0, 1]` to t = 2/3 (the Euler equations and the scheme are invariant
/// under `(x, t) → (λx, λt)`): the base scheme at N = 50 takes the same steps
/// and has the same length-normalised L1 errors up to rounding on both
/// (src/studies/extremes/mod.rs, module docs; docs/studies.md, § LeBlanc).
#[test]
fn leblanc_size_is_the_same_problem_as_n_per_unit_length() {
    use sphmood::studies::extremes::{SchemeKind, scene_with, suite};
    let cases = suite(true);
    let case = cases
        .iter()
        .find(|c| c.key == "leblanc")
        .expect("the suite has LeBlanc");
    let run = |extra: &[&str]| {
        let sets: Vec<String> = extra.iter().map(|s| s.to_string()).collect();
        let scene = scene_with(case, SchemeKind::Base, 50, 20_000, &sets).unwrap();
        let out = run_case(&scene, &RunOptions::default()).unwrap();
        StoredCase {
            summary: out.summary,
            errors: out.errors,
            profile: None,
        }
    };
    let wide = run(&[]);
    let unit = run(&[
        "particles.max=[1.0]",
        "initial.interface=0.3333333333333333",
        "time.t_end=0.6666666666666666",
    ]);
    assert!(passed(&wide) && passed(&unit));
    assert_eq!(wide.summary.particles, 50);
    assert_eq!(wide.summary.steps, unit.summary.steps);
    for v in ["rho", "u", "p"] {
        let (a, b) = (wide.l1(v).unwrap(), unit.l1(v).unwrap());
        assert!(
            (a - b).abs() <= 1e-12 * a,
            "L1 {v}: {a} on [0, 9], {b} on [0, 1]"
        );
    }
}

/// Issue 15: the paper preset's failure on a case reaches the user with its
/// reason. LeBlanc at N = 50 (the quick suite's first size) with the paper's
/// chain stops when two particles change order at the contact; run as the
/// sweep runs it (`study extremes --quick --case ID --store DIR`, then
/// `--report`), the stored case, the row of `results.csv` and `report.md` (the
/// pass/fail table and the list of failures) name the step and the reason.
/// About 4 s of solver time in release (ignored in debug; CI runs it).
#[test]
#[ignore = "release: one LeBlanc run to its failure (~4 s)"]
fn paper_preset_failure_is_reported_with_its_reason() {
    use std::path::PathBuf;
    let tmp = PathBuf::from(env!("CARGO_TARGET_TMPDIR"))
        .join(format!("extremes-paper-failure-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&tmp);
    let (store, out) = (tmp.join("store"), tmp.join("out"));

    let (code, list, err) = quick_study(&["--list-cases"]);
    assert_eq!(code, 0, "{err}");
    let id = list
        .split_whitespace()
        .find(|w| w.starts_with("leblanc-paper-n50-"))
        .unwrap_or_else(|| panic!("no LeBlanc paper N = 50 case in:\n{list}"))
        .to_string();
    let store_arg = store.display().to_string();
    let (code, _, err) = quick_study(&["--case", &id, "--store", &store_arg]);
    assert_eq!(code, 0, "the case is computed and stored: {err}");
    // The stored case holds the failure.
    let entries: Vec<String> = std::fs::read_dir(&store)
        .unwrap()
        .filter_map(|e| std::fs::read_to_string(e.ok()?.path()).ok())
        .collect();
    assert!(
        entries.iter().any(|t| t.contains("changed order")),
        "no stored entry names the crossing"
    );
    let out_arg = out.display().to_string();
    let (code, _, err) = quick_study(&["--report", "--store", &store_arg, "--out", &out_arg]);
    assert_eq!(code, 1, "every other case is missing: {err}");
    let csv = std::fs::read_to_string(out.join("results.csv")).unwrap();
    let row = csv
        .lines()
        .find(|l| l.starts_with("leblanc,paper,50,"))
        .unwrap_or_else(|| panic!("no row for LeBlanc / paper / 50:\n{csv}"));
    assert!(row.contains(",false,false,"), "{row}");
    let reason = row.rsplit_once(",\"").map(|r| r.1).unwrap_or_default();
    assert!(
        reason.starts_with("step ") && reason.contains("changed order"),
        "{row}"
    );
    assert!(
        reason.contains("rho = ") && reason.contains("V/V0 = "),
        "{reason}"
    );
    let md = std::fs::read_to_string(out.join("report.md")).unwrap();
    let table_row = md
        .lines()
        .find(|l| l.starts_with("| LeBlanc"))
        .expect("LeBlanc in the pass/fail table");
    assert_eq!(
        table_row.split('|').map(str::trim).collect::<Vec<_>>()[2..5],
        ["–", "FAIL (N = 50)", "–"],
        "the paper column names the failing size, the schemes not run have no verdict: {table_row}"
    );
    assert!(
        md.lines()
            .any(|l| l.starts_with("- leblanc / paper / N = 50: step ")
                && l.contains("changed order")),
        "the failure list gives the reason"
    );
    let _ = std::fs::remove_dir_all(&tmp);
}

/// `study extremes --set` applies an override to every run (new case ids), and
/// refuses the keys the suite sets itself with exit code 2 and the key's name.
#[test]
fn extremes_set_overrides_every_run_and_refuses_suite_keys() {
    let list = |extra: &[&str]| {
        std::process::Command::new(env!("CARGO_BIN_EXE_study"))
            .args(["extremes", "--quick", "--list-cases"])
            .args(extra)
            .current_dir(env!("CARGO_MANIFEST_DIR"))
            .output()
            .expect("spawn study")
    };
    let ids = |o: &std::process::Output| -> Vec<String> {
        String::from_utf8_lossy(&o.stdout)
            .lines()
            .skip(1)
            .filter_map(|l| l.split_whitespace().next().map(str::to_string))
            .filter(|id| id.contains("-n") || id.starts_with("cfl"))
            .collect()
    };
    let plain = list(&[]);
    assert!(plain.status.success());
    let smooth = list(&[
        "--set",
        r#"scheme.detectors=["pad","region","dmp","plateau","smooth"]"#,
    ]);
    assert!(
        smooth.status.success(),
        "{}",
        String::from_utf8_lossy(&smooth.stderr)
    );
    let (a, b) = (ids(&plain), ids(&smooth));
    assert_eq!(a.len(), b.len());
    assert!(!a.is_empty());
    // Same cases, every one with a different fingerprint.
    for (x, y) in a.iter().zip(&b) {
        assert_ne!(x, y);
        assert_eq!(x.rsplit_once('-').unwrap().0, y.rsplit_once('-').unwrap().0);
    }
    for key in [
        "scheme.degree=2",
        "scheme.preset=\"robust\"",
        "time.max_steps=10",
    ] {
        let o = list(&["--set", key]);
        assert_eq!(o.status.code(), Some(2), "{key}");
        let err = String::from_utf8_lossy(&o.stderr);
        let name = key.split('=').next().unwrap();
        assert!(
            err.contains(name) && err.contains("set by the extremes suite"),
            "{err}"
        );
    }
}

/// Issue 26: the spurious-extrema count reaches the report. Sod at the quick
/// suite's finest size (N = 100), paper and robust chains, run as the sweep
/// runs them (`--case`, then `--report`): the stored cases keep their final
/// particles, `report.md` has the table with a count per scheme and the
/// verdict, and `results.json` the counts per run id. About 2 s in release.
#[test]
#[ignore = "release: two Sod runs (~2 s)"]
fn spurious_extrema_of_the_1d_cases_are_counted_and_reported() {
    use std::path::PathBuf;
    let tmp = PathBuf::from(env!("CARGO_TARGET_TMPDIR"))
        .join(format!("extremes-spurious-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&tmp);
    let (store, out) = (tmp.join("store"), tmp.join("out"));

    let (code, list, err) = quick_study(&["--list-cases"]);
    assert_eq!(code, 0, "{err}");
    let store_arg = store.display().to_string();
    for scheme in ["paper", "robust"] {
        let prefix = format!("sod-{scheme}-n100-");
        let id = list
            .split_whitespace()
            .find(|w| w.starts_with(&prefix))
            .unwrap_or_else(|| panic!("no {prefix} case in:\n{list}"))
            .to_string();
        let (code, _, err) = quick_study(&["--case", &id, "--store", &store_arg]);
        assert_eq!(code, 0, "{err}");
    }
    let out_arg = out.display().to_string();
    let (code, _, err) = quick_study(&["--report", "--store", &store_arg, "--out", &out_arg]);
    assert_eq!(code, 1, "the other cases are missing: {err}");
    let md = std::fs::read_to_string(out.join("report.md")).unwrap();
    let section = md
        .split("## Spurious extrema at the finest size (1D)")
        .nth(1)
        .expect("the spurious-extrema section");
    let row = section
        .lines()
        .find(|l| l.starts_with("| Sod "))
        .unwrap_or_else(|| panic!("no Sod row in:\n{section}"));
    // base n/a (not run), then "a / b" for paper and robust.
    let cells: Vec<&str> = row.split('|').map(str::trim).collect();
    let counts: Vec<Vec<usize>> = cells
        .iter()
        .filter(|c| c.contains(" / "))
        .map(|c| c.split(" / ").map(|x| x.parse().unwrap()).collect())
        .collect();
    assert_eq!(counts.len(), 2, "{row}");
    for c in &counts {
        assert!(
            c[1] <= c[0],
            "fewer extrema above 1e-3 than above 1e-6: {row}"
        );
    }
    assert!(
        section.contains("(1D cases where both finished: 1)"),
        "{section}"
    );
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("results.json")).unwrap()).unwrap();
    let sp = json["spurious_extrema"]["sod-robust-n100"]
        .as_array()
        .expect("the robust Sod counts in results.json");
    assert_eq!(sp.len(), 2);
    assert_eq!(
        sp[0].as_u64().unwrap() as usize,
        counts[counts.len() - 1][0],
        "results.json and report.md agree"
    );
    let _ = std::fs::remove_dir_all(&tmp);
}
