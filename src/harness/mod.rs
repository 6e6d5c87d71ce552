//! The harness: what every study uses to run scenes, measure them against
//! exact references, store cases and write reports (the studies themselves are
//! in [`crate::studies`]).
//!
//! - running a case: [`case`] ([`run_case`], the one place that turns a scene
//!   into a finished, measured case; every study and `study run` use it) on the
//!   scene runner [`run`] (checkpoints, signal handling, the progress line);
//! - exact solutions and errors: [`exact`] (the adapter of the reference crate
//!   and the solution a scene names), [`errors`] (error norms of a case),
//!   [`analysis`] (norms, observed orders, fits), [`radial`] (blast-wave
//!   measures against a radial reference);
//! - external solvers: [`external`] (the file contract of docs/external.md:
//!   a program run on a case's files, its particles read back);
//! - cases as units of work: [`store`] (the case store), [`cache`] (stored
//!   cases and their fingerprints), [`sweep`] (the sweep driver), [`cost`] (the
//!   cost model), [`slurm`] (job arrays);
//! - shared study pieces: [`convergence`] (convergence studies),
//!   [`ringleb_setup`] (the Ringleb studies' command line and study file);
//! - comparing reports: [`compare`] (the common section of every
//!   `results.json` and `study compare`);
//! - output: [`table`] (markdown tables of the reports, built from rows),
//!   [`run_dir`] (`study run`'s directory), [`output`] (particle files),
//!   [`provenance`].

pub mod analysis;
pub mod cache;
pub mod case;
pub mod checksum;
pub mod compare;
pub mod convergence;
pub mod cost;
pub mod errors;
pub mod exact;
pub mod external;
pub mod fault;
pub mod output;
pub mod provenance;
pub mod radial;
pub mod ringleb_setup;
pub mod run;
pub mod run_dir;
pub mod slurm;
pub mod slurm_options;
pub mod store;
pub mod sweep;
pub mod table;

pub use cache::{
    AV_HASH, Profile, SOLVER_HASH, StoredCase, cached_case, cached_case_from, code_hash,
    compute_case, explain_stale, run_fingerprint, stored_case,
};
pub use case::{CaseOutput, DynParticles, run_case};
pub use errors::{Errors, errors_1d, errors_2d};
pub use run_dir::{RunRecord, write_run_dir};

use crate::scene::Scene;
use std::path::{Path, PathBuf};

/// The repository's `reports/` directory.
pub fn reports_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("reports")
}

/// Loads a named scene with overrides.
pub fn named_scene(name: &str, sets: &[String]) -> Result<Scene, String> {
    Scene::load(&crate::scene::resolve(name)?, sets)
}

/// Formats an optional number in scientific notation, "n/a" when absent.
pub fn sci(x: Option<f64>) -> String {
    match x {
        Some(v) if v.is_finite() => crate::harness::analysis::fmt_sci(v, 3),
        _ => "n/a".into(),
    }
}
