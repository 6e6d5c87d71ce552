//! Hashes the sources that determine numerical results (the solver and the
//! exact references, not the report and plotting code) into
//! `SPHMOOD_SOLVER_HASH` (and, with the AV-SPH module, `SPHMOOD_AV_HASH`), so a resumed study reuses a finished case only when the
//! code that computed it is unchanged.

use std::path::Path;

/// Files whose code decides the numbers of a run: the solver (AV-SPH apart, it
/// has a hash of its own), the scene set-up, and the harness's runner, exact
/// adapter and particle writer. Reports, plots, analysis, the case store and
/// provenance are left out.
const ROOTS: [&str; 6] = [
    "src/solver",
    "src/scene",
    "src/harness/run.rs",
    "src/harness/exact.rs",
    "src/harness/output.rs",
    "reference/src",
];

const EXCLUDED: [&str; 2] = ["av_sph.rs", "bin"];
const AV: &str = "src/solver/av_sph.rs";

fn visit(dir: &Path, files: &mut Vec<std::path::PathBuf>) {
    if dir.is_file() {
        files.push(dir.to_path_buf());
        return;
    }
    let Ok(rd) = std::fs::read_dir(dir) else {
        return;
    };
    for e in rd.flatten() {
        let p = e.path();
        let name = e.file_name().to_string_lossy().into_owned();
        if EXCLUDED.contains(&name.as_str()) {
            continue;
        }
        if p.is_dir() {
            visit(&p, files);
        } else if name.ends_with(".rs") {
            files.push(p);
        }
    }
}

fn main() {
    let mut files = Vec::new();
    for root in ROOTS {
        visit(Path::new(root), &mut files);
    }
    files.sort();
    let mut h: u64 = 0xcbf29ce484222325;
    for f in &files {
        // Comment and blank lines do not change results: editing documentation
        // must not invalidate finished cases.
        let text = std::fs::read_to_string(f).unwrap_or_default();
        // Unit tests (from `#[cfg(test)]` on) do not change results either.
        let body = text.split("#[cfg(test)]").next().unwrap_or("");
        let code: String = body
            .lines()
            .map(str::trim)
            .filter(|l| !l.is_empty() && !l.starts_with("//"))
            .collect::<Vec<_>>()
            .join("\n");
        for b in f.to_string_lossy().bytes().chain(code.bytes()) {
            h ^= u64::from(b);
            h = h.wrapping_mul(0x100000001b3);
        }
        println!("cargo:rerun-if-changed={}", f.display());
    }
    println!("cargo:rerun-if-changed=src");
    println!("cargo:rerun-if-changed=reference/src");
    println!("cargo:rustc-env=SPHMOOD_SOLVER_HASH={h:016x}");
    // AV-SPH results also depend on their own module.
    let av = std::fs::read_to_string(AV).unwrap_or_default();
    let av: String = av
        .split("#[cfg(test)]")
        .next()
        .unwrap_or("")
        .lines()
        .map(str::trim)
        .filter(|l| !l.is_empty() && !l.starts_with("//"))
        .collect::<Vec<_>>()
        .join("\n");
    for b in av.bytes() {
        h ^= u64::from(b);
        h = h.wrapping_mul(0x100000001b3);
    }
    println!("cargo:rerun-if-changed={AV}");
    println!("cargo:rustc-env=SPHMOOD_AV_HASH={h:016x}");
}
