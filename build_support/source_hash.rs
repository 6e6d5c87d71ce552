//! The source hashes that key stored results (`SPHMOOD_SOLVER_HASH`,
//! `SPHMOOD_AV_HASH`), computed by `build.rs` and, on a copied tree, by
//! `tests/test_integrity_fingerprint.rs` (both include this file with
//! `#[path]`).
//!
//! Covered: every `.rs` file under [`ROOTS`], except the presentation-only
//! paths of [`PRESENTATION`] (plots, report text, CLI help: code that never
//! decides a stored number) and the AV-SPH module [`AV_SPH`], which only AV-SPH
//! results depend on and which has a hash of its own (the solver hash continued
//! over that module), so editing it does not invalidate the MOOD cases. A new
//! file is covered without anyone adding it. A root, an exclusion or the AV-SPH
//! module that does not exist is an error (the build fails naming it), so a
//! move cannot silently narrow the coverage.
//!
//! Per file, the hash sees its path relative to the root and its code: lines
//! trimmed, blank and `//` comment lines dropped, and everything from the
//! first `#[cfg(test)]` on dropped (documentation and unit tests do not change
//! results). FNV-1a 64 over those bytes, files in path order.

use std::path::{Path, PathBuf};

/// Trees whose code is hashed (relative to the package root).
pub const ROOTS: [&str; 2] = ["src", "reference/src"];

/// Presentation-only files and folders (relative paths; a folder excludes all
/// below it). After moving a file, update its path here: the build fails until
/// every listed path exists.
pub const PRESENTATION: [&str; 18] = [
    // Figures.
    "src/plot.rs",
    // Command lines and their help (the scene they build is fingerprinted
    // itself, field by field).
    "src/bin",
    "reference/src/bin",
    // Report text: provenance lines, report tables and footers, the markdown
    // table type, and each study's report (markdown, CSV/JSON, figures).
    "src/harness/provenance.rs",
    "src/harness/convergence.rs",
    "src/harness/table.rs",
    "src/studies/bench/report.rs",
    "src/studies/blast/figures.rs",
    "src/studies/blast/report.rs",
    "src/studies/extremes/report.rs",
    "src/studies/ringleb/report.rs",
    "src/studies/ringleb_disorder/report.rs",
    "src/studies/sod/report.rs",
    "src/studies/vortex/report.rs",
    "src/studies/work_precision/report.rs",
    // The common section of results.json and `study compare`.
    "src/harness/compare.rs",
    // Job scripts and the cost model that orders and shards cases.
    "src/harness/slurm.rs",
    "src/harness/cost.rs",
];

/// The AV-SPH module: outside the solver hash, inside the AV-SPH hash.
pub const AV_SPH: &str = "src/solver/av_sph.rs";

/// The two hashes and the files they cover.
#[derive(Debug, Clone, PartialEq)]
pub struct SourceHashes {
    /// Every covered file but [`AV_SPH`].
    pub solver: u64,
    /// [`SourceHashes::solver`] continued over [`AV_SPH`].
    pub av: u64,
    /// The covered files (relative paths, `/`-separated, sorted), AV-SPH last.
    pub files: Vec<String>,
}

fn rel(root: &Path, p: &Path) -> String {
    p.strip_prefix(root)
        .unwrap_or(p)
        .components()
        .map(|c| c.as_os_str().to_string_lossy().into_owned())
        .collect::<Vec<_>>()
        .join("/")
}

fn visit(root: &Path, dir: &Path, files: &mut Vec<PathBuf>) -> Result<(), String> {
    let rd = std::fs::read_dir(dir).map_err(|e| format!("cannot list {}: {e}", dir.display()))?;
    for e in rd {
        let e = e.map_err(|e| format!("cannot list {}: {e}", dir.display()))?;
        let p = e.path();
        let r = rel(root, &p);
        if PRESENTATION.contains(&r.as_str()) || r == AV_SPH {
            continue;
        }
        if p.is_dir() {
            visit(root, &p, files)?;
        } else if r.ends_with(".rs") {
            files.push(p);
        }
    }
    Ok(())
}

/// The code of a source text that the hash sees (module documentation).
pub fn code_of(text: &str) -> String {
    let body = text.split("#[cfg(test)]").next().unwrap_or("");
    body.lines()
        .map(str::trim)
        .filter(|l| !l.is_empty() && !l.starts_with("//"))
        .collect::<Vec<_>>()
        .join("\n")
}

fn fnv(mut h: u64, bytes: &[u8]) -> u64 {
    for &b in bytes {
        h ^= u64::from(b);
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}

/// The hashes of the package whose root is `root`.
///
/// # Errors
/// A root, a presentation path or the AV-SPH module does not exist (named), or
/// a file cannot be read.
pub fn source_hashes(root: &Path) -> Result<SourceHashes, String> {
    for p in ROOTS.iter().chain(PRESENTATION.iter()).chain([&AV_SPH]) {
        if !root.join(p).exists() {
            return Err(format!(
                "source hash: `{p}` does not exist (a hashed root, a presentation-only exclusion or the AV-SPH module; update build_support/source_hash.rs after a move)"
            ));
        }
    }
    let mut files = Vec::new();
    for r in ROOTS {
        visit(root, &root.join(r), &mut files)?;
    }
    files.sort();
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    let mut names = Vec::new();
    let read = |f: &Path| {
        std::fs::read_to_string(f).map_err(|e| format!("cannot read {}: {e}", f.display()))
    };
    for f in &files {
        let name = rel(root, f);
        h = fnv(h, name.as_bytes());
        h = fnv(h, code_of(&read(f)?).as_bytes());
        names.push(name);
    }
    let solver = h;
    let av = fnv(h, code_of(&read(&root.join(AV_SPH))?).as_bytes());
    names.push(AV_SPH.to_string());
    Ok(SourceHashes {
        solver,
        av,
        files: names,
    })
}
