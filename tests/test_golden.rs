//! Golden outputs: the bits of eight runs that stand for the `paper` preset,
//! for explicitly set chains and for the `robust` preset (issue 26's chain: a
//! rotating flow and a shock tube), on 1 thread and on 2 threads with every loop on
//! the pool (parallel threshold 1).
//!
//! Each case is run in process, its final particles written as the
//! `particles.csv` of `study run`, and its `summary.json` content (the run
//! summary and the errors against the exact solution, wall times and phase
//! timers left out) serialised; both are hashed (FNV-1a, 64 bits) and compared
//! with `tests/golden/hashes.json`. A change that moves any of these bits is a
//! change of the numerics: it must update that file
//! (`SPHMOOD_GOLDEN_UPDATE=1 cargo test --release --test test_golden --
//! --include-ignored` rewrites it) and say why in its commit message.

use serde_json::Value;
use sphmood::harness::output::write_particles_csv;
use sphmood::harness::run::RunOptions;
use sphmood::harness::{DynParticles, named_scene, run_case};
use sphmood::solver::exec::Exec;
use sphmood::solver::physics::IdealGas;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// The golden cases: name, scene, overrides.
const CASES: [(&str, &str, &[&str]); 8] = [
    (
        "sod-t1-cubic-n200",
        "sod-t1",
        &["particles.n=200", "scheme.degree=3"],
    ),
    ("ringleb-32-cubic", "ringleb", &["scheme.degree=3"]),
    (
        "bwp2-random-2000-cubic",
        "bwp2",
        &[
            "particles.generators=2000",
            "particles.set=\"random\"",
            "scheme.degree=3",
        ],
    ),
    ("sod-t2-av-sph", "sod-t2", &["scheme={\"name\":\"av-sph\"}"]),
    (
        "vortex-32-cubic-richardson-normalised",
        "vortex",
        &[
            "scheme.degree=3",
            "scheme.divergence=\"richardson-normalised\"",
        ],
    ),
    (
        "sod-t1-perturbed-cubic-dmp-rho-p-shock",
        "sod-t1",
        &[
            "particles={\"layout\":\"perturbed\",\"min\":[0.0],\"max\":[1.0],\"n\":200,\"amplitude\":0.2,\"seed\":11}",
            "scheme.degree=3",
            "scheme.dmp_vars=[\"rho\",\"p\"]",
            "scheme.detectors=[\"shock\",\"pad\",\"region\",\"dmp\",\"plateau\"]",
        ],
    ),
    (
        "vortex-32-cubic-robust",
        "vortex",
        &["scheme.degree=3", "scheme.preset=\"robust\""],
    ),
    (
        "sod-t1-cubic-n200-robust",
        "sod-t1",
        &[
            "particles.n=200",
            "scheme.degree=3",
            "scheme.preset=\"robust\"",
        ],
    ),
];

/// FNV-1a, 64 bits, as hex.
fn fnv(bytes: &[u8]) -> String {
    let mut h: u64 = 0xcbf29ce484222325;
    for &b in bytes {
        h ^= u64::from(b);
        h = h.wrapping_mul(0x100000001b3);
    }
    format!("{h:016x}")
}

/// Removes every key that measures time rather than computes a number.
fn strip_times(v: &mut Value) {
    if let Value::Object(m) = v {
        m.remove("wall_s");
        m.remove("phases");
        for x in m.values_mut() {
            strip_times(x);
        }
    }
}

/// The two hashes of one case: `particles.csv` and the filtered summary.
fn run_and_hash(scene_name: &str, sets: &[&str], dir: &Path, exec: Exec) -> (String, String) {
    let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    let scene = named_scene(scene_name, &sets).unwrap();
    let opts = RunOptions {
        exec,
        ..Default::default()
    };
    let case = run_case(&scene, &opts).unwrap();
    assert!(case.summary.failure.is_none(), "{:?}", case.summary.failure);
    let gas = IdealGas::new(scene.gamma).unwrap();
    let csv = dir.join("particles.csv");
    match &case.particles {
        DynParticles::One(p) => write_particles_csv(&csv, p, &gas).unwrap(),
        DynParticles::Two(p) => write_particles_csv(&csv, p, &gas).unwrap(),
    }
    let particles = fnv(&std::fs::read(&csv).unwrap());
    let mut summary = serde_json::json!({
        "summary": serde_json::to_value(&case.summary).unwrap(),
        "errors": serde_json::to_value(&case.errors).unwrap(),
    });
    strip_times(&mut summary);
    let summary = fnv(serde_json::to_string(&summary).unwrap().as_bytes());
    (particles, summary)
}

/// The context of a run on `threads` threads; on more than one, every loop
/// of the operator runs on the pool however small.
fn on_threads(threads: usize) -> Exec {
    let exec = Exec::with_threads(threads).unwrap();
    if threads > 1 {
        exec.with_min_parallel(1)
    } else {
        exec
    }
}

fn golden_file() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/golden/hashes.json")
}

#[test]
#[ignore = "about a minute in release; CI runs it (--include-ignored)"]
fn golden_cases_are_bitwise_unchanged_on_one_and_two_threads() {
    let tmp = std::env::temp_dir().join(format!("sphmood-golden-{}", std::process::id()));
    std::fs::create_dir_all(&tmp).unwrap();
    let mut got: BTreeMap<String, BTreeMap<String, String>> = BTreeMap::new();
    for (name, scene, sets) in CASES {
        for threads in [1, 2] {
            let (particles, summary) = run_and_hash(scene, sets, &tmp, on_threads(threads));
            let row = got.entry(name.to_string()).or_default();
            for (key, h) in [("particles.csv", particles), ("summary", summary)] {
                // The two thread counts must agree before either is compared.
                match row.get(key) {
                    Some(one) => assert_eq!(one, &h, "{name}: {key} differs on {threads} threads"),
                    None => {
                        row.insert(key.to_string(), h);
                    }
                }
            }
        }
    }
    std::fs::remove_dir_all(&tmp).ok();
    let path = golden_file();
    if std::env::var_os("SPHMOOD_GOLDEN_UPDATE").is_some() {
        std::fs::create_dir_all(path.parent().unwrap()).unwrap();
        std::fs::write(&path, serde_json::to_string_pretty(&got).unwrap() + "\n").unwrap();
        return;
    }
    let want: BTreeMap<String, BTreeMap<String, String>> =
        serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
    let mut moved = Vec::new();
    for (name, row) in &want {
        for (key, h) in row {
            let now = got.get(name).and_then(|r| r.get(key));
            if now != Some(h) {
                moved.push(format!("{name} {key}: golden {h}, now {now:?}"));
            }
        }
    }
    assert_eq!(
        want.keys().collect::<Vec<_>>(),
        got.keys().collect::<Vec<_>>(),
        "the golden file and the test name different cases"
    );
    assert!(
        moved.is_empty(),
        "numbers moved (update {} with SPHMOOD_GOLDEN_UPDATE=1 only for a deliberate change, and say why):\n{}",
        path.display(),
        moved.join("\n")
    );
}
