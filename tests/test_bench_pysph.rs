//! The bench case `pysph` without PySPH: skipped, saying why, when the Python
//! named by `SPHMOOD_PYSPH_PYTHON` cannot be started or cannot import it; its
//! whole path in the harness (the contract, the parsing of the CPU time, the
//! per-particle-step arithmetic, the L1 measure) through a stand-in "Python"
//! that answers the version query and writes the initial particles back; and
//! `studies/pysph/sod_bench.py` itself, run by the machine's `python3` on a
//! stand-in `pysph` package (PySPH's Sod layout, a solver that only reverses
//! the particle order): it must give the same L1 error as the stand-in
//! program, and refuse a scene that is not PySPH's problem.

use std::path::{Path, PathBuf};
use std::process::Command;

fn tmp(name: &str) -> PathBuf {
    let d = PathBuf::from(env!("CARGO_TARGET_TMPDIR"))
        .join(format!("bench-pysph-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn bench(python: &Path, out: &Path) -> (bool, String, String) {
    bench_with(python, out, None, &[])
}

fn bench_with(
    python: &Path,
    out: &Path,
    pythonpath: Option<&Path>,
    extra: &[&str],
) -> (bool, String, String) {
    let mut c = Command::new(env!("CARGO_BIN_EXE_study"));
    c.args(["bench", "--cases", "pysph", "--repeats", "1", "--out"])
        .arg(out)
        .args(extra)
        .env("SPHMOOD_PYSPH_PYTHON", python)
        .current_dir(env!("CARGO_MANIFEST_DIR"));
    if let Some(p) = pythonpath {
        c.env("PYTHONPATH", p);
    }
    let o = c.output().unwrap();
    let md = std::fs::read_to_string(out.join("report.md")).unwrap_or_default();
    (
        o.status.success(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
        md,
    )
}

#[test]
fn without_pysph_the_case_is_skipped_saying_why() {
    let t = tmp("missing");
    let (ok, err, md) = bench(&t.join("no-such-python"), &t.join("out"));
    assert!(ok, "{err}");
    assert!(md.contains("## Beside PySPH (case `pysph`)"), "{md}");
    assert!(
        md.contains("Skipped: cannot start") && md.contains("SPHMOOD_PYSPH_PYTHON"),
        "{md}"
    );
    let json = std::fs::read_to_string(t.join("out/results.json")).unwrap();
    assert!(json.contains("\"skipped\""), "{json}");
    let _ = std::fs::remove_dir_all(&t);
}

#[test]
fn a_stand_in_python_goes_through_the_whole_case() {
    let t = tmp("fake");
    let py = t.join("python");
    // `-c …`: the version; `SCRIPT SCHEME SCENE INITIAL OUT`: the fluid rows of
    // INITIAL back as x,V,rho,u,p, 5 steps to t = 0.2, 0.036 s of CPU.
    std::fs::write(
        &py,
        r#"#!/bin/sh
if [ "$1" = "-c" ]; then echo 9.9-standin; exit 0; fi
out="$5"
awk -F, 'NR == 1 { for (i = 1; i <= NF; i++) c[$i] = i; print "x,V,rho,u,p"; next }
  $c["kind"] == "fluid" { print $c["x"] "," $c["V"] "," $c["rho"] "," $c["u"] "," $c["p"] }' "$4" > "$out/particles.csv"
echo '{"steps": 5, "t_final": 0.2, "wall_s": 0.1, "run_cpu_s": 0.036}' > "$out/summary.json"
"#,
    )
    .unwrap();
    use std::os::unix::fs::PermissionsExt as _;
    std::fs::set_permissions(&py, std::fs::Permissions::from_mode(0o755)).unwrap();
    let (ok, err, md) = bench(&py, &t.join("out"));
    assert!(ok, "{err}");
    assert!(md.contains("(PySPH 9.9-standin)"), "{md}");
    // 0.036 s / (720 particles × 5 steps) = 10 µs per particle-step.
    for scheme in ["gsph", "magma2"] {
        let row = md
            .lines()
            .find(|l| l.starts_with(&format!("| PySPH 9.9-standin | {scheme} |")))
            .unwrap_or_else(|| panic!("no {scheme} row: {md}"));
        assert!(row.contains("| 720 | 5 | 10.000 | 0.036 |"), "{row}");
        // The initial state against the exact solution at t = 0.2: a finite,
        // non-zero L1 error.
        let l1: f64 = row
            .trim_end_matches('|')
            .rsplit('|')
            .next()
            .unwrap()
            .trim()
            .parse()
            .unwrap();
        assert!(l1 > 1e-3 && l1 < 1.0, "{row}");
    }
    for ours in [
        "| sphmood | base (degree 0) | 720 |",
        "| sphmood | cubic MOOD, paper chain | 720 |",
        "| sphmood | cubic MOOD, robust preset | 720 |",
    ] {
        assert!(md.contains(ours), "{ours}: {md}");
    }
    assert!(md.contains("base (degree 0) / PySPH gsph:"), "{md}");
    let _ = std::fs::remove_dir_all(&t);
}

fn executable(path: &Path, text: &str) {
    std::fs::write(path, text).unwrap();
    use std::os::unix::fs::PermissionsExt as _;
    std::fs::set_permissions(path, std::fs::Permissions::from_mode(0o755)).unwrap();
}

/// The L1 ρ cell of the report's row of `scheme`.
fn l1_of(md: &str, code: &str, scheme: &str) -> String {
    let row = md
        .lines()
        .find(|l| l.starts_with(&format!("| {code} | {scheme} |")))
        .unwrap_or_else(|| panic!("no {code} {scheme} row: {md}"));
    row.trim_end_matches('|')
        .rsplit('|')
        .next()
        .unwrap()
        .trim()
        .to_string()
}

#[test]
fn a_python_that_cannot_import_pysph_is_named_with_its_error() {
    let t = tmp("noimport");
    let py = t.join("python");
    executable(
        &py,
        "#!/bin/sh\necho \"ModuleNotFoundError: No module named 'pysph'\" >&2\nexit 1\n",
    );
    let (ok, err, md) = bench(&py, &t.join("out"));
    assert!(ok, "{err}");
    assert!(
        md.contains("failed: ModuleNotFoundError: No module named 'pysph'"),
        "{md}"
    );
    let _ = std::fs::remove_dir_all(&t);
}

/// A stand-in `pysph` package: the example's class with PySPH's 640 | 80 Sod
/// layout (positions, ρ, u, p, m) and a solver that reverses the particle
/// order and stops at t_end after 7 steps (`shift` moves the interface).
fn fake_pysph(dir: &Path, shift: f64) {
    let g = dir.join("pysph/examples/gas_dynamics");
    std::fs::create_dir_all(&g).unwrap();
    std::fs::write(
        dir.join("pysph/__init__.py"),
        "__version__ = '0.0-standin'\n",
    )
    .unwrap();
    std::fs::write(dir.join("pysph/examples/__init__.py"), "").unwrap();
    std::fs::write(g.join("__init__.py"), "").unwrap();
    std::fs::write(
        g.join("sod_shocktube.py"),
        format!(
            r#"
class _Arrays:
    name = "fluid"
    def __init__(self, cols):
        self.cols = cols
    def get(self, *names, only_real_particles=True):
        return [list(self.cols[n]) for n in names]

class _Solver:
    def __init__(self, app):
        self.app, self.count, self.t = app, 0, 0.0
    def solve(self, show_progress=True):
        for v in self.app.fluid.cols.values():
            v.reverse()
        self.count, self.t = 7, self.app.tf

class SodShockTube:
    def __init__(self, fname=None, output_dir=None):
        pass
    def setup(self, argv):
        self.tf = float(argv[argv.index("--tf") + 1])
        nl, nr = 640, 80
        dxl, dxr = 0.5 / nl, 0.5 / nr
        x = [-0.5 + dxl * (k + 0.5) for k in range(nl)] + [dxr * (k + 0.5) for k in range(nr)]
        left = [xi < {shift} for xi in x]
        self.fluid = _Arrays(dict(
            x=x,
            rho=[1.0 if l else 0.125 for l in left],
            u=[0.0] * len(x),
            p=[1.0 if l else 0.1 for l in left],
            m=[dxl] * len(x)))
        self.particles = [self.fluid]
        self.solver = _Solver(self)
"#
        ),
    )
    .unwrap();
}

#[test]
fn the_script_writes_pysphs_particles_in_the_scenes_order() {
    if Command::new("python3").arg("--version").output().is_err() {
        panic!("python3 is needed by this test (every machine of this kind has it)");
    }
    let t = tmp("script");
    let pkg = t.join("pkg");
    fake_pysph(&pkg, 0.0);
    let (ok, err, md) = bench_with(Path::new("python3"), &t.join("out"), Some(&pkg), &[]);
    assert!(ok, "{err}");
    assert!(md.contains("(PySPH 0.0-standin)"), "{md}");
    // The same final state as the stand-in program that writes the initial
    // particles back: the script put PySPH's reversed arrays back in order.
    let py = t.join("python");
    executable(
        &py,
        r#"#!/bin/sh
if [ "$1" = "-c" ]; then echo 9.9-standin; exit 0; fi
awk -F, 'NR == 1 { for (i = 1; i <= NF; i++) c[$i] = i; print "x,V,rho,u,p"; next }
  $c["kind"] == "fluid" { print $c["x"] "," $c["V"] "," $c["rho"] "," $c["u"] "," $c["p"] }' "$4" > "$5/particles.csv"
echo '{"steps": 7, "t_final": 0.2, "wall_s": 0.1, "run_cpu_s": 0.01}' > "$5/summary.json"
"#,
    );
    let (ok, err, md2) = bench(&py, &t.join("out2"));
    assert!(ok, "{err}");
    for scheme in ["gsph", "magma2"] {
        let a = l1_of(&md, "PySPH 0.0-standin", scheme);
        assert_eq!(a, l1_of(&md2, "PySPH 9.9-standin", scheme), "{scheme}");
        assert!(
            md.contains(&format!("| PySPH 0.0-standin | {scheme} | 720 | 7 |")),
            "{md}"
        );
    }
    // PySPH's problem with the interface moved is not the scene's: refused.
    let bad = t.join("bad");
    fake_pysph(&bad, 0.1);
    let (ok, err, _) = bench_with(Path::new("python3"), &t.join("out3"), Some(&bad), &[]);
    assert!(!ok, "a different problem was accepted: {err}");
    assert!(
        err.contains("not PySPH's 720-particle Sod problem"),
        "{err}"
    );
    let _ = std::fs::remove_dir_all(&t);
}

#[test]
fn the_schemes_the_rows_name_cannot_be_overridden() {
    let t = tmp("sets");
    for set in [
        "scheme.preset=robust",
        "scheme.mood=false",
        "scheme.name=av-sph",
    ] {
        let (ok, err, _) = bench_with(
            &t.join("no-such-python"),
            &t.join("out"),
            None,
            &["--set", set],
        );
        assert!(!ok, "{set} accepted");
        assert!(
            err.contains(&format!("--set {set}: the case pysph runs fixed schemes")),
            "{err}"
        );
    }
    // Without the case, the same override is a bench setting like any other.
    let o = Command::new(env!("CARGO_BIN_EXE_study"))
        .args([
            "bench",
            "--cases",
            "sod",
            "--quick",
            "--degree",
            "0",
            "--set",
            "scheme.preset=robust",
            "--out",
        ])
        .arg(t.join("out2"))
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let _ = std::fs::remove_dir_all(&t);
}
