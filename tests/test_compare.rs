//! `study compare A B` on synthetic report directories (docs/studies.md,
//! "Comparing reports and the regression gate"): equal reports exit 0, an
//! error perturbed by 1e-6 relative or a case on one side only exit 1 naming
//! the case, a missing file, a malformed section or different studies exit 2.

use serde_json::{Value, json};
use std::path::{Path, PathBuf};
use std::process::Output;

fn tmp(name: &str) -> PathBuf {
    let d = PathBuf::from(env!("CARGO_TARGET_TMPDIR"))
        .join(format!("compare-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// A report directory whose results.json holds a field of the study's own and
/// the common section with `cases`.
fn report(dir: &Path, study: &str, cases: Value) {
    std::fs::create_dir_all(dir).unwrap();
    let v = json!({
        "rows": [1, 2, 3],
        "compare": { "study": study, "cases": cases }
    });
    std::fs::write(
        dir.join("results.json"),
        serde_json::to_string_pretty(&v).unwrap(),
    )
    .unwrap();
}

fn cases(rho_b: f64) -> Value {
    json!([
        { "id": "case-a", "errors": { "rho_l2": 1.25e-3, "entropy_l2": 4.0e-4 }, "wall_s": 1.0 },
        { "id": "case-b", "errors": { "rho_l2": rho_b, "entropy_l2": null }, "wall_s": 2.0 },
    ])
}

fn compare(a: &Path, b: &Path, out: &Path, extra: &[&str]) -> Output {
    std::process::Command::new(env!("CARGO_BIN_EXE_study"))
        .arg("compare")
        .arg(a)
        .arg(b)
        .arg("--out")
        .arg(out)
        .args(extra)
        .output()
        .unwrap()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

#[test]
fn equal_reports_agree_and_write_the_table_and_figure() {
    let d = tmp("equal");
    report(&d.join("a"), "vortex", cases(2.5e-3));
    // Wall times differ: reported, never gated.
    let mut c = cases(2.5e-3);
    c[0]["wall_s"] = json!(10.0);
    report(&d.join("b"), "vortex", c);
    let o = compare(&d.join("a"), &d.join("b"), &d.join("out"), &[]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert!(stderr(&o).contains("compare: AGREE"), "{}", stderr(&o));
    let md = std::fs::read_to_string(d.join("out/compare.md")).unwrap();
    assert!(md.contains("**AGREE**"), "{md}");
    assert!(
        md.contains("| case-a |") && md.contains("| 10.000 |"),
        "{md}"
    );
    assert!(d.join("out/compare.png").is_file());
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn a_perturbed_error_fails_naming_the_case() {
    let d = tmp("perturbed");
    report(&d.join("a"), "vortex", cases(2.5e-3));
    report(&d.join("b"), "vortex", cases(2.5e-3 * (1.0 + 1e-6)));
    let o = compare(&d.join("a"), &d.join("b"), &d.join("out"), &[]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    let e = stderr(&o);
    assert!(e.contains("DIFFER case-b: rho_l2"), "{e}");
    assert!(!e.contains("DIFFER case-a"), "{e}");
    // A tolerance above the perturbation accepts it.
    let o = compare(
        &d.join("a"),
        &d.join("b"),
        &d.join("out"),
        &["--tolerance", "1e-5"],
    );
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    // null against a number differs.
    let mut c = cases(2.5e-3);
    c[1]["errors"]["entropy_l2"] = json!(1.0e-4);
    report(&d.join("c"), "vortex", c);
    let o = compare(&d.join("a"), &d.join("c"), &d.join("out"), &[]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("DIFFER case-b: entropy_l2"),
        "{}",
        stderr(&o)
    );
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn a_case_on_one_side_only_fails_naming_it() {
    let d = tmp("missing");
    report(&d.join("a"), "ringleb", cases(2.5e-3));
    let mut c = cases(2.5e-3);
    c.as_array_mut().unwrap().remove(0);
    report(&d.join("b"), "ringleb", c);
    let o = compare(&d.join("a"), &d.join("b"), &d.join("out"), &[]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("MISSING case-a: in A only"),
        "{}",
        stderr(&o)
    );
    let o = compare(&d.join("b"), &d.join("a"), &d.join("out"), &[]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("MISSING case-a: in B only"),
        "{}",
        stderr(&o)
    );
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn bad_input_exits_2_naming_the_file_or_the_studies() {
    let d = tmp("bad");
    report(&d.join("a"), "ringleb", cases(2.5e-3));
    report(&d.join("v"), "vortex", cases(2.5e-3));
    let out = d.join("out");
    // A missing directory, a missing results.json.
    let o = compare(&d.join("a"), &d.join("nowhere"), &out, &[]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("nowhere"), "{}", stderr(&o));
    std::fs::create_dir_all(d.join("empty")).unwrap();
    let o = compare(&d.join("a"), &d.join("empty"), &out, &[]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("results.json"), "{}", stderr(&o));
    // Different studies.
    let o = compare(&d.join("a"), &d.join("v"), &out, &[]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("different studies"), "{}", stderr(&o));
    // No common section; a section with a wrong field.
    std::fs::create_dir_all(d.join("old")).unwrap();
    std::fs::write(d.join("old/results.json"), "{\"rows\": []}").unwrap();
    let o = compare(&d.join("a"), &d.join("old"), &out, &[]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("no field `compare`"), "{}", stderr(&o));
    let mut c = cases(2.5e-3);
    c[0]["wall_s"] = json!("slow");
    report(&d.join("w"), "ringleb", c);
    let o = compare(&d.join("a"), &d.join("w"), &out, &[]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    let e = stderr(&o);
    assert!(
        e.contains("w/results.json") && e.contains("field `compare`"),
        "{e}"
    );
    // A bad tolerance.
    let o = compare(&d.join("a"), &d.join("a"), &out, &["--tolerance", "-1"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    let _ = std::fs::remove_dir_all(&d);
}
