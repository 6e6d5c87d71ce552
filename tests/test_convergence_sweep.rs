//! `study vortex` and `study ringleb --disorder` as sweeps of cases, through the
//! `study` binary: `--list-cases` (ids and cost estimates), one `--case` into a
//! store and reused from it, `--report` on an empty store (exit 1, the missing
//! cases listed), a small disorder sweep with `--jobs 2` reported again from its
//! store, and `--slurm` into the disorder study's own default store.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

fn tmp(name: &str) -> PathBuf {
    let d = PathBuf::from(env!("CARGO_TARGET_TMPDIR"))
        .join(format!("convergence-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

fn study(args: &[&str]) -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_study"));
    c.args(args).current_dir(root());
    c
}

fn done(what: &str, o: Output, code: i32) -> Output {
    assert_eq!(
        o.status.code(),
        Some(code),
        "{what}: stderr:\n{}",
        String::from_utf8_lossy(&o.stderr)
    );
    o
}

/// (id, estimated cost) of each case of a `--list-cases` table.
fn listed(o: &Output) -> Vec<(String, f64)> {
    String::from_utf8_lossy(&o.stdout)
        .lines()
        .skip(1)
        .filter(|l| !l.contains(" cases, estimated "))
        .map(|l| {
            let w: Vec<&str> = l.split_whitespace().collect();
            (w[0].to_string(), w[w.len() - 1].parse().unwrap())
        })
        .collect()
}

#[test]
fn vortex_lists_runs_one_case_and_reports_what_is_missing() {
    let t = tmp("vortex");
    let (store, empty, out) = (t.join("store"), t.join("empty"), t.join("out"));
    let o = done(
        "vortex --quick --list-cases",
        study(&["vortex", "--quick", "--list-cases"])
            .output()
            .unwrap(),
        0,
    );
    let cases = listed(&o);
    // Two kinds × (degree 0 + degrees 1–3 with MOOD on and off) × 3 lattices.
    assert_eq!(cases.len(), 2 * 7 * 3, "{cases:?}");
    let cost = |prefix: &str| {
        cases
            .iter()
            .find(|c| c.0.starts_with(prefix))
            .unwrap_or_else(|| panic!("no {prefix}… in {cases:?}"))
            .1
    };
    for (id, c) in &cases {
        let (slug, hex) = id.rsplit_once('-').unwrap();
        assert!(slug.starts_with("vortex-"), "{id}");
        assert!(
            hex.len() == 8 && hex.chars().all(|x| x.is_ascii_hexdigit()),
            "{id}"
        );
        assert!(*c > 0.0, "{id}: cost {c}");
    }
    // Finer lattices cost more: more particles and more steps.
    assert!(cost("vortex-eulerian-d1-mood-n64-") > 2.0 * cost("vortex-eulerian-d1-mood-n32-"));
    assert!(cost("vortex-lagrangian-d0-nomood-n48-") > cost("vortex-lagrangian-d0-nomood-n32-"));

    let small = ["vortex", "--resolutions", "8,12", "--kinds", "eulerian"];
    let o = done(
        "vortex --list-cases (small)",
        study(&small).arg("--list-cases").output().unwrap(),
        0,
    );
    let ids: Vec<String> = listed(&o).into_iter().map(|c| c.0).collect();
    assert_eq!(ids.len(), 7 * 2, "{ids:?}");
    let first = ids
        .iter()
        .find(|i| i.starts_with("vortex-eulerian-d0-nomood-n8-"))
        .unwrap();
    let s = store.to_str().unwrap();
    done(
        "vortex --case",
        study(&small)
            .args(["--case", first, "--store", s])
            .output()
            .unwrap(),
        0,
    );
    let o = done(
        "vortex --case again",
        study(&small)
            .args(["--case", first, "--store", s])
            .output()
            .unwrap(),
        0,
    );
    assert!(String::from_utf8_lossy(&o.stderr).contains("reused"));

    // Nothing stored: every case listed as missing, exit 1.
    let o = done(
        "vortex --report (empty)",
        study(&small)
            .args([
                "--report",
                "--store",
                empty.to_str().unwrap(),
                "--out",
                out.to_str().unwrap(),
            ])
            .output()
            .unwrap(),
        1,
    );
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(ids.iter().all(|i| err.contains(i.as_str())), "{err}");
    let md = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert!(md.contains("## Missing cases"), "{md}");
    let _ = std::fs::remove_dir_all(&t);
}

#[test]
fn ringleb_disorder_is_a_sweep_with_its_own_store() {
    let t = tmp("disorder");
    let (store, a, b) = (t.join("store"), t.join("a"), t.join("b"));
    let args = [
        "ringleb",
        "--disorder",
        "--resolutions",
        "8,12",
        "--degrees",
        "0",
        "--amplitudes",
        "0.25",
        "--seeds",
        "1",
    ];
    let o = done(
        "--disorder --list-cases",
        study(&args).arg("--list-cases").output().unwrap(),
        0,
    );
    let ids: Vec<String> = listed(&o).into_iter().map(|c| c.0).collect();
    assert_eq!(ids.len(), 4, "{ids:?}");
    assert_eq!(
        ids.iter().filter(|i| i.contains("-a0.25-s1-")).count(),
        2,
        "{ids:?}"
    );

    let s = store.to_str().unwrap();
    done(
        "--disorder --jobs 2",
        study(&args)
            .args(["--jobs", "2", "--store", s, "--out", a.to_str().unwrap()])
            .output()
            .unwrap(),
        0,
    );
    let o = done(
        "--disorder --report",
        study(&args)
            .args(["--report", "--store", s, "--out", b.to_str().unwrap()])
            .output()
            .unwrap(),
        0,
    );
    assert!(!String::from_utf8_lossy(&o.stderr).contains("running"));
    // The same stored cases: the same rows, timings included.
    let csv = |d: &Path| std::fs::read_to_string(d.join("results.csv")).unwrap();
    assert_eq!(csv(&a), csv(&b), "computed and reported results differ");
    assert_eq!(csv(&a).lines().count(), 1 + 4);

    // The default store of --disorder is its own: $SPHMOOD_STORE/ringleb-disorder.
    let root_store = t.join("stores");
    done(
        "--disorder --slurm",
        study(&args)
            .arg("--slurm")
            .env("SPHMOOD_STORE", &root_store)
            .output()
            .unwrap(),
        0,
    );
    let array =
        std::fs::read_to_string(root_store.join("ringleb-disorder/slurm/array.sbatch")).unwrap();
    let exec = array.lines().find(|l| l.starts_with("exec ")).unwrap();
    assert!(
        array.contains("#SBATCH --array=0-3")
            && exec.contains("--disorder")
            && exec.contains("ringleb-disorder"),
        "{array}"
    );
    assert!(!root_store.join("ringleb").exists());
    let _ = std::fs::remove_dir_all(&t);
}
