//! Hashes the sources that determine stored numerical results into
//! `SPHMOOD_SOLVER_HASH` and `SPHMOOD_AV_HASH` (rules, covered trees and the
//! presentation-only exclusions: `build_support/source_hash.rs`), so a resumed
//! study reuses a finished case only when the code that computed it is
//! unchanged. The build fails when a hashed root or a listed exclusion does
//! not exist.

#[path = "build_support/source_hash.rs"]
mod source_hash;

fn main() {
    let root = std::path::PathBuf::from(std::env::var("CARGO_MANIFEST_DIR").unwrap_or_default());
    let h = match source_hash::source_hashes(&root) {
        Ok(h) => h,
        Err(e) => {
            eprintln!("error: {e}");
            std::process::exit(1);
        }
    };
    for f in &h.files {
        println!("cargo:rerun-if-changed={f}");
    }
    for r in source_hash::ROOTS {
        println!("cargo:rerun-if-changed={r}");
    }
    println!("cargo:rerun-if-changed=build_support/source_hash.rs");
    println!("cargo:rustc-env=SPHMOOD_SOLVER_HASH={:016x}", h.solver);
    println!("cargo:rustc-env=SPHMOOD_AV_HASH={:016x}", h.av);
}
