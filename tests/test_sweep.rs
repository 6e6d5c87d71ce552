//! Cases as units of work, through the `study` binary: `--list-cases`, two
//! `--shard`s run as concurrent processes into one store, `--report` from that
//! store, a `--jobs 2` run into another, the results identical; `--report` on an
//! empty store lists what is missing and exits 1; an unknown `--case` exits 2;
//! and none of it changes the work tree (`git status`).

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

fn tmp(name: &str) -> PathBuf {
    let d = PathBuf::from(env!("CARGO_TARGET_TMPDIR"))
        .join(format!("sweep-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

/// A cheap Ringleb sweep: 4 degrees × lattices 8², 12².
const CHEAP: [&str; 3] = ["ringleb", "--resolutions", "8,12"];

fn study(args: &[&str]) -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_study"));
    c.args(CHEAP).args(args).current_dir(root());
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

fn git_status() -> Option<String> {
    let o = Command::new("git")
        .args(["status", "--porcelain", "--untracked-files=all"])
        .current_dir(root())
        .output()
        .ok()?;
    o.status
        .success()
        .then(|| String::from_utf8_lossy(&o.stdout).into_owned())
}

/// (degree, N, errors as JSON text) of every row of a results.json.
fn rows(dir: &Path) -> Vec<(u64, u64, String)> {
    let text = std::fs::read_to_string(dir.join("results.json")).unwrap();
    let v: serde_json::Value = serde_json::from_str(&text).unwrap();
    v["rows"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| {
            (
                r["degree"].as_u64().unwrap(),
                r["n"].as_u64().unwrap(),
                r["case"]["errors"].to_string(),
            )
        })
        .collect()
}

#[test]
fn shards_jobs_and_report_agree_and_leave_the_tree_clean() {
    let before = git_status();
    let t = tmp("all");
    let (s1, s2, s3) = (t.join("store1"), t.join("store2"), t.join("empty"));
    let (s1, s2, s3) = (
        s1.to_str().unwrap(),
        s2.to_str().unwrap(),
        s3.to_str().unwrap(),
    );
    let (a, b, c) = (t.join("a"), t.join("b"), t.join("c"));
    let (a, b, c) = (
        a.to_str().unwrap(),
        b.to_str().unwrap(),
        c.to_str().unwrap(),
    );

    let o = done(
        "--list-cases",
        study(&["--list-cases"]).output().unwrap(),
        0,
    );
    let list = String::from_utf8_lossy(&o.stdout).into_owned();
    let ids: Vec<&str> = list
        .lines()
        .skip(1)
        .filter(|l| l.starts_with("ringleb-"))
        .map(|l| l.split_whitespace().next().unwrap())
        .collect();
    assert_eq!(ids.len(), 8, "{list}");
    assert!(
        ids.iter().all(
            |i| i.len() == "ringleb-d0-n8-".len() + 8 || i.len() == "ringleb-d0-n12-".len() + 8
        ),
        "{ids:?}"
    );

    // Two shares at once, into one store.
    let p0 = study(&["--shard", "0/2", "--store", s1]).spawn().unwrap();
    let p1 = study(&["--shard", "1/2", "--store", s1]).spawn().unwrap();
    let (o0, o1) = (
        p0.wait_with_output().unwrap(),
        p1.wait_with_output().unwrap(),
    );
    done("--shard 0/2", o0, 0);
    done("--shard 1/2", o1, 0);
    let o = done(
        "--report",
        study(&["--report", "--store", s1, "--out", a])
            .output()
            .unwrap(),
        0,
    );
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(
        stdout.contains("| scheme | N |") && stdout.contains("Claims:"),
        "{stdout}"
    );
    assert!(stdout.contains("holds"), "{stdout}");

    done(
        "--jobs 2",
        study(&["--jobs", "2", "--store", s2, "--out", b])
            .output()
            .unwrap(),
        0,
    );
    let (ra, rb) = (rows(Path::new(a)), rows(Path::new(b)));
    assert_eq!(ra.len(), 8);
    assert_eq!(ra, rb, "sharded and --jobs 2 results differ");

    // One case by id: in the store afterwards, reused without running.
    let o = done(
        "--case",
        study(&["--case", ids[3], "--store", s2]).output().unwrap(),
        0,
    );
    assert!(String::from_utf8_lossy(&o.stderr).contains("reused"));

    // Nothing stored: the report lists every case and exits 1.
    let o = done(
        "--report (empty)",
        study(&["--report", "--store", s3, "--out", c])
            .output()
            .unwrap(),
        1,
    );
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(ids.iter().all(|i| err.contains(i)), "{err}");
    let md = std::fs::read_to_string(Path::new(c).join("report.md")).unwrap();
    assert!(md.contains("## Missing cases"), "{md}");

    let o = done(
        "--case unknown",
        study(&["--case", "nope"]).output().unwrap(),
        2,
    );
    assert!(String::from_utf8_lossy(&o.stderr).contains("--list-cases"));
    done(
        "--shard 2/2",
        study(&["--shard", "2/2"]).output().unwrap(),
        2,
    );

    // --slurm writes the scripts into the store, nothing else.
    done(
        "--slurm",
        study(&["--slurm", "--store", s3, "--cpus", "2"])
            .output()
            .unwrap(),
        0,
    );
    let array = std::fs::read_to_string(Path::new(s3).join("slurm/array.sbatch")).unwrap();
    assert!(
        array.contains("#SBATCH --array=0-7") && array.contains("--case \"$ID\""),
        "{array}"
    );
    let exec = array.lines().find(|l| l.starts_with("exec ")).unwrap();
    assert!(
        exec.contains("--resolutions 8,12")
            && !exec.contains("--slurm")
            && !exec.contains("--cpus"),
        "{exec}"
    );
    let submit = std::fs::read_to_string(Path::new(s3).join("slurm/submit.sh")).unwrap();
    assert!(submit.contains("--dependency=afterok:"), "{submit}");

    match (before, git_status()) {
        (Some(b), Some(a)) => assert_eq!(a, b, "the study changed the work tree"),
        _ => eprintln!("git unavailable: work-tree check skipped"),
    }
    let _ = std::fs::remove_dir_all(&t);
}

#[test]
fn the_default_store_is_ignored_by_git() {
    // The default store is under target/, which .gitignore excludes; no case
    // store is committed under reports/.
    let o = Command::new("git")
        .args(["check-ignore", "-q", "target/sphmood-store/ringleb/x.json"])
        .current_dir(root())
        .output();
    if let Ok(o) = o {
        if o.status.code() == Some(128) {
            eprintln!("not a git work tree: check skipped");
            return;
        }
        assert!(o.status.success(), "target/sphmood-store is not ignored");
    }
    let o = Command::new("git")
        .args(["ls-files", "reports"])
        .current_dir(root())
        .output()
        .unwrap();
    let tracked = String::from_utf8_lossy(&o.stdout);
    assert!(
        !tracked.lines().any(|l| l.contains("/cases/")),
        "a case store is committed under reports/"
    );
}
