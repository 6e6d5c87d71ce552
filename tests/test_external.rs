//! External solvers through the file contract (docs/external.md, issue 30):
//! the worked example `examples/external_fv1d.rs` run by `study sod
//! --external` and `study extremes --quick --external`, `study run
//! --external` with programs that break the contract in every documented way
//! (each a per-case failure naming file, row and column, never a panic or a
//! NaN), the refusal of a scene whose boundary follows the exact solution in
//! time (exit 2), and the fingerprint that covers the program's files.

use std::path::{Path, PathBuf};
use std::process::Command;

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

/// The example binary, built by `cargo test` beside this test's profile
/// (`target/<profile>/examples/`).
fn example() -> PathBuf {
    let exe = std::env::current_exe().expect("test binary path");
    let profile = exe
        .parent()
        .and_then(Path::parent)
        .expect("target/<profile>/deps");
    let p = profile.join("examples").join("external_fv1d");
    assert!(
        p.is_file(),
        "{} missing: `cargo test` builds the examples; build it with `cargo build --release --example external_fv1d`",
        p.display()
    );
    p
}

fn tmp(name: &str) -> PathBuf {
    let d = PathBuf::from(env!("CARGO_TARGET_TMPDIR"))
        .join(format!("external-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn study(args: &[&str]) -> (i32, String) {
    let o = Command::new(env!("CARGO_BIN_EXE_study"))
        .args(args)
        .current_dir(root())
        .output()
        .expect("spawn study");
    (
        o.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&o.stderr).to_string(),
    )
}

fn fv1d() -> String {
    format!("{} {{scene}} {{initial}} {{out}}", example().display())
}

fn results(dir: &Path) -> serde_json::Value {
    let text = std::fs::read_to_string(dir.join("results.json")).expect("results.json");
    serde_json::from_str(&text).expect("results.json is JSON")
}

/// The `compare` section's cases whose id starts with `prefix`: (id, errors).
fn cases_of(v: &serde_json::Value, prefix: &str) -> Vec<(String, serde_json::Value)> {
    v["compare"]["cases"]
        .as_array()
        .expect("compare.cases")
        .iter()
        .filter(|c| c["id"].as_str().unwrap_or("").starts_with(prefix))
        .map(|c| (c["id"].as_str().unwrap().to_string(), c["errors"].clone()))
        .collect()
}

#[test]
fn sod_through_the_example_is_a_series_of_its_own_and_converges() {
    let d = tmp("sod");
    let (store, out) = (d.join("store"), d.join("out"));
    let (code, err) = study(&[
        "sod",
        "--external",
        &fv1d(),
        "--store",
        store.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    let md = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert!(md.contains("## External solver `external_fv1d`"), "{md}");
    assert!(md.contains("| external_fv1d (external) | 800 |"), "{md}");
    // The built-in series were not run: the store holds the external cases only.
    let ran_builtin = err
        .lines()
        .any(|l| (l.contains("sph-ale") || l.contains("av-sph")) && l.ends_with(": running"));
    assert!(!ran_builtin, "{err}");
    let v = results(&out);
    let t1: Vec<f64> = [50, 100, 200, 400, 800]
        .iter()
        .map(|n| {
            let id = format!("T1-external_fv1d-d0-n{n}");
            let c = cases_of(&v, &id);
            assert_eq!(c.len(), 1, "{id} in results.json");
            c[0].1["rho_l1"].as_f64().expect("a measured L1(rho)")
        })
        .collect();
    // A first-order finite-volume code on Sod: L1(ρ) falls at every doubling,
    // by a rate between 0.4 and 1 (a shock and a contact limit it below 1).
    for w in t1.windows(2) {
        let order = (w[0] / w[1]).log2();
        assert!((0.4..1.05).contains(&order), "L1(rho) {t1:?}");
    }
    assert!(
        t1[2] > 5e-3 && t1[2] < 5e-2,
        "L1(rho) at 200 cells: {}",
        t1[2]
    );
    assert_eq!(cases_of(&v, "T2-external_fv1d-d0-n400").len(), 1);
    assert!(out.join("t1_l1_convergence.png").is_file());
    // A second run reuses every external case; a changed program does not.
    let (code, err) = study(&[
        "sod",
        "--external",
        &fv1d(),
        "--store",
        store.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    assert_eq!(err.matches(": reused").count(), 6, "{err}");
}

#[test]
fn extremes_quick_through_the_example_runs_1d_and_reports_the_rest() {
    let d = tmp("extremes");
    let (store, out) = (d.join("store"), d.join("out"));
    let (code, err) = study(&[
        "extremes",
        "--quick",
        "--external",
        &fv1d(),
        "--store",
        store.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    let md = std::fs::read_to_string(out.join("report.md")).unwrap();
    // The pass/fail table gains the external column.
    assert!(
        md.contains("| case | base | paper | robust | external_fv1d |"),
        "{md}"
    );
    let pass_rows = md
        .lines()
        .filter(|l| l.starts_with("| ") && l.ends_with("| PASS |"))
        .count();
    assert_eq!(pass_rows, 12, "the 12 1D cases pass:\n{md}");
    // The 2D cases went to the program, which refused them: failures with its message.
    assert!(
        md.contains("bwp1 / external_fv1d / N = 400: external_fv1d: exit status 3"),
        "{md}"
    );
    assert!(md.contains("only 1D scenes"), "{md}");
    // The CFL sweep is not given to it, and the report says so.
    assert!(md.contains("`the CFL sweep`"), "{md}");
    let v = results(&out);
    let toro3 = cases_of(&v, "toro3-external_fv1d-n");
    assert_eq!(toro3.len(), 2, "{toro3:?}");
    assert!(toro3.iter().all(|(_, e)| e["l1_rho"].as_f64().is_some()));
    let bwp1 = cases_of(&v, "bwp1-external_fv1d-n");
    assert!(!bwp1.is_empty() && bwp1.iter().all(|(_, e)| e["l1_rho"].is_null()));
}

/// `study run sod-t1 --external 'sh SCRIPT …'` with a script body; (exit, stderr).
fn run_script(name: &str, body: &str, extra: &[&str]) -> (i32, String) {
    let d = tmp(name);
    let script = d.join("solver.sh");
    std::fs::write(&script, body).unwrap();
    let cmd = format!("sh {} {{scene}} {{initial}} {{out}}", script.display());
    let out = d.join("run");
    let mut args = vec![
        "run",
        "sod-t1",
        "--set",
        "particles.n=50",
        "--out",
        out.to_str().unwrap(),
        "--external",
        &cmd,
    ];
    args.extend_from_slice(extra);
    study(&args)
}

#[test]
fn a_program_that_breaks_the_contract_fails_its_case_and_says_where() {
    let cases: [(&str, &str, &[&str], &str); 8] = [
        (
            "status",
            "echo boom >&2\nexit 5\n",
            &[],
            "exit status 5; stderr: boom",
        ),
        ("nooutput", "exit 0\n", &[], "out/particles.csv: missing"),
        (
            "nan",
            "printf 'x,V,rho,u,p\\n0.5,0.02,nan,0,1\\n' > \"$3/particles.csv\"\n",
            &[],
            "out/particles.csv: row 2, column rho: NaN is not finite",
        ),
        (
            "column",
            "printf 'x,V,rho,u\\n0.5,0.02,1,0\\n' > \"$3/particles.csv\"\n",
            &[],
            "out/particles.csv: no column `p`",
        ),
        (
            "rows",
            "printf 'x,V,rho,u,p\\n0.5,0.02,1,0,1\\n' > \"$3/particles.csv\"\n",
            &[],
            "1 rows, but initial.csv has 50 fluid particles",
        ),
        (
            "failure",
            "printf '{\"failure\": \"negative pressure in cell 7\"}' > \"$3/summary.json\"\n",
            &[],
            "the program reports a failure: negative pressure in cell 7",
        ),
        (
            "early",
            "printf '{\"t_final\": 0.1}' > \"$3/summary.json\"\n",
            &[],
            "the program stopped at t = 0.1 before the scene's t_end = 0.2",
        ),
        (
            "timeout",
            "sleep 20\n",
            &["--external-timeout", "0.5"],
            "killed after the time-out of 0.5 s",
        ),
    ];
    for (name, body, extra, want) in cases {
        let (code, err) = run_script(name, body, extra);
        assert_eq!(code, 1, "{name}: a failed run exits 1: {err}");
        assert!(err.contains(want), "{name}: wanted `{want}` in:\n{err}");
        assert!(!err.contains("panicked"), "{name}: {err}");
    }
}

#[test]
fn a_program_that_honours_the_contract_is_measured() {
    // The identity program: it writes the initial fluid particles back, so the
    // errors are those of the initial data against the exact solution at t_end.
    let body = "awk -F, 'NR == 1 { print \"x,V,rho,u,p\"; next } $1 == \"fluid\" { print $2 \",\" $3 \",\" $5 \",\" $6 \",\" $7 }' \"$2\" > \"$3/particles.csv\"\n";
    let (code, err) = run_script("identity", body, &[]);
    assert_eq!(code, 0, "{err}");
    assert!(err.contains("rho      L1 "), "{err}");
}

#[test]
fn a_scene_whose_boundary_follows_the_exact_solution_is_refused() {
    let d = tmp("vortex");
    let (code, err) = study(&[
        "run",
        "vortex",
        "--out",
        d.join("run").to_str().unwrap(),
        "--external",
        &fv1d(),
    ]);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("boundary layer follows the exact solution in time"),
        "{err}"
    );
    // Ringleb's fixed exact layer is written into initial.csv, marked boundary.
    let body = "exit 3\n";
    let script = d.join("s.sh");
    std::fs::write(&script, body).unwrap();
    let out = d.join("ringleb");
    let (code, err) = study(&[
        "run",
        "ringleb",
        "--set",
        "particles.n=8",
        "--out",
        out.to_str().unwrap(),
        "--external",
        &format!("sh {} {{scene}} {{initial}} {{out}}", script.display()),
    ]);
    assert_eq!(code, 1, "{err}");
    let initial = std::fs::read_to_string(out.join("external").join("initial.csv")).unwrap();
    let head = initial.lines().next().unwrap();
    assert_eq!(head, "kind,x,y,V,m,rho,u,v,p");
    let fluid = initial.lines().filter(|l| l.starts_with("fluid,")).count();
    let boundary = initial
        .lines()
        .filter(|l| l.starts_with("boundary,"))
        .count();
    assert_eq!(fluid, 64, "8 x 8 fluid particles");
    assert!(boundary > 0, "the ghost layer is written");
}

#[test]
fn bad_external_options_are_errors_naming_the_option() {
    let d = tmp("options");
    let out = d.join("run");
    let out = out.to_str().unwrap();
    for (args, want) in [
        (
            vec!["--external", "true {scene} {initial}"],
            "--external: the command line must contain {out}",
        ),
        (
            vec!["--external", "true {out}", "--external-timeout", "0"],
            "--external-timeout: must be a number of seconds > 0",
        ),
        (
            vec!["--external", "true {out}", "--external-name", "a b"],
            "--external-name: letters, digits",
        ),
        (
            vec!["--external", "true {out}", "--external-name", "robust"],
            "names a built-in series",
        ),
        (
            vec!["--external", "true {out}", "--resume"],
            "not with --external",
        ),
    ] {
        let mut a = vec!["run", "sod-t1", "--out", out];
        a.extend(args);
        let (code, err) = study(&a);
        assert_eq!(code, 2, "{err}");
        assert!(err.contains(want), "wanted `{want}` in {err}");
    }
}

#[test]
fn the_fingerprint_covers_the_files_the_command_names() {
    let d = tmp("fingerprint");
    let script = d.join("solver.sh");
    let body = format!("exec {} \"$@\"\n", example().display());
    std::fs::write(&script, &body).unwrap();
    let cmd = format!("sh {} {{scene}} {{initial}} {{out}}", script.display());
    let store = d.join("store");
    let out = d.join("out");
    let args = [
        "sod",
        "--external",
        &cmd,
        "--store",
        store.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ];
    let (code, err) = study(&args);
    assert_eq!(code, 0, "{err}");
    assert_eq!(err.matches(": running").count(), 6, "{err}");
    let (code, err) = study(&args);
    assert_eq!(code, 0, "{err}");
    assert_eq!(err.matches(": running").count(), 0, "reused: {err}");
    // Editing the script (a comment) makes every case stale, with the reason.
    std::fs::write(&script, format!("# edited\n{body}")).unwrap();
    let (code, err) = study(&args);
    assert_eq!(code, 0, "{err}");
    assert_eq!(err.matches(": running").count(), 6, "{err}");
    assert!(err.contains("different solver hash (ext-"), "{err}");
    assert!(
        err.contains(&format!("changed external file(s) `{}`", script.display())),
        "{err}"
    );
}

#[test]
fn a_directory_the_harness_did_not_write_is_not_cleared() {
    let d = tmp("marker");
    let out = d.join("run");
    let mine = out.join("external");
    std::fs::create_dir_all(&mine).unwrap();
    std::fs::write(mine.join("notes.txt"), "mine").unwrap();
    let (code, err) = study(&[
        "run",
        "sod-t1",
        "--out",
        out.to_str().unwrap(),
        "--external",
        &fv1d(),
    ]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("was not written by the harness"), "{err}");
    assert!(mine.join("notes.txt").is_file(), "the user's file is kept");
    // Once the harness wrote a case directory, a rerun replaces it.
    let out2 = d.join("run2");
    for _ in 0..2 {
        let (code, err) = study(&[
            "run",
            "sod-t1",
            "--out",
            out2.to_str().unwrap(),
            "--external",
            &fv1d(),
        ]);
        assert_eq!(code, 0, "{err}");
    }
}

/// A 2D program that returns the initial fluid particles with ρ scaled by
/// (1 + V): the error it makes is proportional to V ∝ h², order 2 exactly.
fn perturb_script(d: &Path) -> String {
    let script = d.join("perturb.sh");
    std::fs::write(
        &script,
        "awk -F, 'NR == 1 { print \"x,y,V,rho,u,v,p\"; next } $1 == \"fluid\" { printf \"%s,%s,%s,%.17g,%s,%s,%s\\n\", $2, $3, $4, $6 * (1 + $4), $7, $8, $9 }' \"$2\" > \"$3/particles.csv\"\n",
    )
    .unwrap();
    format!("sh {} {{scene}} {{initial}} {{out}}", script.display())
}

#[test]
fn ringleb_and_the_lagrangian_vortex_measure_an_external_series() {
    let d = tmp("convergence");
    let cmd = perturb_script(&d);
    let store = d.join("store");
    let out = d.join("ringleb");
    let (code, err) = study(&[
        "ringleb",
        "--quick",
        "--external",
        &cmd,
        "--store",
        store.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    let md = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert!(md.contains("## External series `perturb`"), "{md}");
    assert!(
        md.contains("over the sweep: 2.000 ["),
        "an error ∝ h² has order 2:\n{md}"
    );
    let v = results(&out);
    let cases = cases_of(&v, "ringleb-perturb-n");
    assert_eq!(cases.len(), 3, "{cases:?}");
    assert!(out.join("fig5.png").is_file());
    // The gate checks the built-in series: not with --external.
    let (code, err) = study(&["ringleb", "--quick", "--gate", "--external", &cmd]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("not run with --external"), "{err}");
    let (code, err) = study(&["ringleb", "--disorder", "--external", &cmd]);
    assert_eq!(code, 2, "{err}");
    // The vortex: the Eulerian cases are refused and listed, the Lagrangian ones run.
    let out = d.join("vortex");
    let (code, err) = study(&[
        "vortex",
        "--quick",
        "--external",
        &cmd,
        "--store",
        store.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    let md = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert!(
        md.contains("- lagrangian: least-squares order of L2(ρ) over the sweep 2.00 ["),
        "{md}"
    );
    assert!(
        md.contains("`perturb-vortex-eulerian-n32`: scene `vortex`: its boundary layer follows the exact solution in time"),
        "{md}"
    );
    assert_eq!(
        cases_of(&results(&out), "vortex-lagrangian-perturb-n").len(),
        3
    );
    let (code, err) = study(&[
        "vortex",
        "--quick",
        "--kinds",
        "eulerian",
        "--external",
        &cmd,
        "--store",
        store.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("every case of the vortex study was refused"),
        "{err}"
    );
}

#[test]
fn blast_measures_an_external_series_against_the_radial_reference() {
    let d = tmp("blast");
    let cmd = perturb_script(&d);
    let out = d.join("out");
    let (code, err) = study(&[
        "blast",
        "--particles",
        "200",
        "--cells",
        "500",
        "--external",
        &cmd,
        "--store",
        d.join("store").to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    let v = results(&out);
    let cases = cases_of(&v, "bwp");
    let ids: Vec<&str> = cases.iter().map(|c| c.0.as_str()).collect();
    assert_eq!(
        ids,
        [
            "bwp1-polar-perturb-g200",
            "bwp1-random-perturb-g200",
            "bwp2-polar-perturb-g200",
            "bwp2-random-perturb-g200"
        ],
        "only the external cases ran"
    );
    // The initial state against the reference at t = 0.2: a finite, sizeable L1.
    for (id, e) in &cases {
        let l1 = e["l1_rho"].as_f64().unwrap_or(f64::NAN);
        assert!(l1 > 1e-3 && l1 < 1.0, "{id}: {l1}");
    }
}
