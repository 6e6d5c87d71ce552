//! Integrity of interrupted and concurrent work (issue 28 items 1 and 3),
//! through the `study` binary:
//!
//! - a damaged checkpoint (one bit of its JSON header, one bit of its float
//!   data) is said to be damaged and the run starts over, ending bitwise as an
//!   uninterrupted run; an undamaged one is continued, bitwise too;
//! - a damaged store entry (one digit of a stored error; an entry without a
//!   checksum, as written before checksums) is reported missing by `--report`
//!   (exit 1) and recomputed by a sweep, to the uninterrupted run's numbers;
//! - the soak: a `--jobs 2` sweep killed with SIGKILL five times (in the middle
//!   of checkpoint writes and of store writes through the test-only
//!   `SPHMOOD_FAULT` points, and once from outside), then finished: every stored
//!   case equals the uninterrupted run's (wall times aside), no temporary file
//!   or checkpoint is left;
//! - two processes running the same sweep into one store at once: both exit 0,
//!   each case stored once and whole, the report equal to a one-process run's.
//!
//! The sweep is Ringleb at lattices 8², 12² and the study file's degrees 0–3
//! (8 cases).

use serde_json::Value;
use std::collections::BTreeMap;
use std::os::unix::process::ExitStatusExt as _;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

fn tmp(name: &str) -> PathBuf {
    let d = PathBuf::from(env!("CARGO_TARGET_TMPDIR"))
        .join(format!("integrity-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn study(args: &[&str]) -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_study"));
    c.args(["--threads", "1"])
        .args(args)
        .current_dir(root())
        .env_remove("SPHMOOD_FAULT")
        .env_remove("SPHMOOD_STORE");
    c
}

/// The cheap sweep into `store`, its report into `out`.
fn sweep(store: &Path, out: &Path, extra: &[&str]) -> Command {
    let mut c = study(&[
        "--checkpoint-every",
        "0.002",
        "ringleb",
        "--resolutions",
        "8,12",
    ]);
    c.arg("--store")
        .arg(store)
        .arg("--out")
        .arg(out)
        .args(extra);
    c
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn done(what: &str, o: Output, code: i32) -> Output {
    assert_eq!(
        o.status.code(),
        Some(code),
        "{what}: stderr:\n{}",
        stderr(&o)
    );
    o
}

/// Drops wall-clock fields (they differ between any two runs).
fn strip_walls(v: &mut Value) {
    match v {
        Value::Object(m) => {
            m.remove("wall_s");
            m.remove("phases");
            m.remove("total_wall_s");
            m.remove("provenance");
            m.values_mut().for_each(strip_walls);
        }
        Value::Array(a) => a.iter_mut().for_each(strip_walls),
        _ => {}
    }
}

/// Every file in `dir` (names).
fn names(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

/// The store's case entries by case id, wall times and checksums stripped;
/// panics on a file that is not a whole entry.
fn entries(store: &Path) -> BTreeMap<String, Value> {
    let mut m = BTreeMap::new();
    for n in names(store) {
        if !n.ends_with(".json") || n.starts_with('.') {
            continue;
        }
        let text = std::fs::read_to_string(store.join(&n)).unwrap();
        let mut v: Value = serde_json::from_str(&text).unwrap_or_else(|e| panic!("{n}: {e}"));
        assert!(v["checksum"].is_string(), "{n}: no checksum");
        v.as_object_mut().unwrap().remove("checksum");
        strip_walls(&mut v);
        let id = v["case_id"].as_str().unwrap().to_string();
        assert!(m.insert(id, v).is_none(), "{n}: case stored twice");
    }
    m
}

/// The report's rows (results.json), wall times stripped.
fn report_rows(out: &Path) -> Value {
    let text = std::fs::read_to_string(out.join("results.json")).unwrap();
    let mut v: Value = serde_json::from_str(&text).unwrap();
    let mut rows = v["rows"].take();
    strip_walls(&mut rows);
    rows
}

/// Nothing but case entries (and the report's `slurm`-free store) is left.
fn assert_clean(store: &Path, what: &str) {
    let left: Vec<String> = names(store)
        .into_iter()
        .filter(|n| n.starts_with(".tmp-") || n.ends_with(".checkpoint"))
        .collect();
    assert!(left.is_empty(), "{what}: left behind: {left:?}");
}

#[test]
fn damaged_checkpoints_start_over_and_end_bitwise() {
    let t = tmp("ckpt");
    let run = |out: &Path, every: &str| {
        let mut c = study(&[
            "--checkpoint-every",
            every,
            "run",
            "sod-t1",
            "--set",
            "particles.n=200",
            "--set",
            "scheme.degree=3",
        ]);
        c.arg("--out").arg(out);
        c
    };
    let reference = t.join("ref");
    done("uninterrupted", run(&reference, "0").output().unwrap(), 0);
    let expected = std::fs::read(reference.join("particles.csv")).unwrap();
    // A run killed in the middle of its 4th checkpoint write leaves the 3rd.
    let killed = t.join("killed");
    let o = run(&killed, "0.001")
        .env("SPHMOOD_FAULT", "checkpoint-write:4")
        .output()
        .unwrap();
    assert_eq!(o.status.signal(), Some(9), "not killed: {}", stderr(&o));
    let good = std::fs::read(killed.join("checkpoint.bin")).unwrap();
    let header_end = good.iter().position(|&b| b == b'\n').unwrap() + 1;
    let header_end = header_end + good[header_end..].iter().position(|&b| b == b'\n').unwrap();
    // One digit of the header ("arrays" lengths, the step, the key), one bit
    // of the float data.
    let digit = header_end
        - good[..header_end]
            .iter()
            .rev()
            .position(|b| b.is_ascii_digit())
            .unwrap()
        - 1;
    let data = header_end + 1 + (good.len() - header_end) / 2;
    for (what, at, bit) in [("header digit", digit, 0), ("float data", data, 5)] {
        let out = t.join(what.replace(' ', "-"));
        std::fs::create_dir_all(&out).unwrap();
        let mut bad = good.clone();
        bad[at] ^= 1 << bit;
        std::fs::write(out.join("checkpoint.bin"), &bad).unwrap();
        let o = done(what, run(&out, "0").output().unwrap(), 0);
        let err = stderr(&o);
        assert!(
            err.contains("not continued") && err.contains("damaged") && !err.contains("continuing"),
            "{what}: {err}"
        );
        let got = std::fs::read(out.join("particles.csv")).unwrap();
        assert!(
            got == expected,
            "{what}: particles differ from the uninterrupted run"
        );
        assert!(!out.join("checkpoint.bin").exists());
    }
    // The undamaged checkpoint is continued, bitwise; the killed writer's
    // temporary file is gone.
    let o = done("undamaged", run(&killed, "0").output().unwrap(), 0);
    assert!(
        stderr(&o).contains("continuing from the checkpoint"),
        "{}",
        stderr(&o)
    );
    assert!(std::fs::read(killed.join("particles.csv")).unwrap() == expected);
    let left: Vec<_> = names(&killed)
        .into_iter()
        .filter(|n| n.starts_with(".tmp-") || n == "checkpoint.bin")
        .collect();
    assert!(left.is_empty(), "{left:?}");
    let _ = std::fs::remove_dir_all(&t);
}

#[test]
fn damaged_entries_soak_and_concurrent_sweeps() {
    let t = tmp("store");
    // The uninterrupted run.
    let (ref_store, ref_out) = (t.join("ref-store"), t.join("ref-out"));
    done(
        "uninterrupted",
        sweep(&ref_store, &ref_out, &["--jobs", "2"])
            .output()
            .unwrap(),
        0,
    );
    let expected = entries(&ref_store);
    assert_eq!(expected.len(), 8, "{:?}", expected.keys());
    let expected_rows = report_rows(&ref_out);
    assert_clean(&ref_store, "uninterrupted");

    // Item 1: one digit of a stored error; an entry without a checksum.
    let s = t.join("damaged");
    std::fs::create_dir_all(&s).unwrap();
    let files: Vec<String> = names(&ref_store)
        .into_iter()
        .filter(|n| n.ends_with(".json"))
        .collect();
    for n in &files {
        std::fs::copy(ref_store.join(n), s.join(n)).unwrap();
    }
    let text = std::fs::read_to_string(s.join(&files[0])).unwrap();
    let at = text.find("\"l2\": ").unwrap() + 6;
    let at = at
        + text[at..]
            .find(|c: char| c.is_ascii_digit() && c != '0')
            .unwrap();
    let mut edited = text.clone().into_bytes();
    edited[at] = if edited[at] == b'9' {
        b'1'
    } else {
        edited[at] + 1
    };
    std::fs::write(s.join(&files[0]), &edited).unwrap();
    let mut old: Value =
        serde_json::from_str(&std::fs::read_to_string(s.join(&files[1])).unwrap()).unwrap();
    old.as_object_mut().unwrap().remove("checksum");
    std::fs::write(
        s.join(&files[1]),
        serde_json::to_string_pretty(&old).unwrap(),
    )
    .unwrap();
    let o = done(
        "--report on damaged entries",
        sweep(&s, &t.join("damaged-out"), &["--report"])
            .output()
            .unwrap(),
        1,
    );
    let err = stderr(&o);
    assert!(
        err.contains("damaged: checksum")
            && err.contains("written before")
            && err.contains("2 case(s) missing"),
        "{err}"
    );
    let o = done(
        "recompute damaged entries",
        sweep(&s, &t.join("damaged-out"), &[]).output().unwrap(),
        0,
    );
    assert_eq!(stderr(&o).matches(": running").count(), 2, "{}", stderr(&o));
    assert_eq!(entries(&s), expected, "recomputed entries differ");
    let o = done(
        "reuse",
        sweep(&s, &t.join("damaged-out"), &[]).output().unwrap(),
        0,
    );
    assert!(!stderr(&o).contains("running"), "{}", stderr(&o));

    // Item 3: the soak. Five kills, then a run that finishes.
    let (s, out) = (t.join("soak"), t.join("soak-out"));
    let mut kills = 0;
    for fault in [
        "checkpoint-write:2",
        "checkpoint-write:5",
        "store-write:1",
        "store-write:2",
    ] {
        let o = sweep(&s, &out, &["--jobs", "2"])
            .env("SPHMOOD_FAULT", fault)
            .output()
            .unwrap();
        assert_eq!(
            o.status.signal(),
            Some(9),
            "{fault}: not killed: {}",
            stderr(&o)
        );
        assert!(stderr(&o).contains(&format!(
            "killing the process at {}",
            fault.replace(':', " ")
        )));
        kills += 1;
    }
    // From outside, once the sweep is under way.
    let mut child = sweep(&s, &out, &["--jobs", "2"])
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    std::thread::sleep(std::time::Duration::from_millis(150));
    // SAFETY: signalling the child we spawned.
    unsafe {
        libc::kill(child.id() as i32, libc::SIGKILL);
    }
    let st = child.wait().unwrap();
    if st.signal() == Some(9) {
        kills += 1;
    }
    eprintln!("soak: {kills} kills survived");
    assert!(kills >= 4);
    done(
        "finish",
        sweep(&s, &out, &["--jobs", "2"]).output().unwrap(),
        0,
    );
    assert_eq!(entries(&s), expected, "soaked results differ");
    assert_eq!(report_rows(&out), expected_rows);
    assert_clean(&s, "soak");

    // Item 3: two processes, one store, at once.
    let (s, out) = (t.join("two"), t.join("two-out"));
    let spawn = |o: &str| {
        sweep(&s, &t.join(o), &["--jobs", "2"])
            .stdout(std::process::Stdio::null())
            .stderr(std::process::Stdio::piped())
            .spawn()
            .unwrap()
    };
    let (a, b) = (spawn("two-a"), spawn("two-b"));
    done("process a", a.wait_with_output().unwrap(), 0);
    done("process b", b.wait_with_output().unwrap(), 0);
    assert_eq!(entries(&s), expected, "concurrent results differ");
    assert_clean(&s, "two processes");
    done(
        "report",
        sweep(&s, &out, &["--report"]).output().unwrap(),
        0,
    );
    assert_eq!(report_rows(&out), expected_rows);
    assert_eq!(report_rows(&t.join("two-a")), expected_rows);
    assert_eq!(report_rows(&t.join("two-b")), expected_rows);
    let _ = std::fs::remove_dir_all(&t);
}
