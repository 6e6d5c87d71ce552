//! The run directory of `study run`: `particles.csv`, `summary.json` and, if
//! asked, `particles.vtk`.

use crate::harness::case::{CaseOutput, DynParticles};
use crate::harness::errors::Errors;
use crate::harness::output;
use crate::harness::provenance::Provenance;
use crate::scene::Scene;
use crate::solver::physics::IdealGas;
use crate::solver::time::RunSummary;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// `summary.json` of a run directory.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct RunRecord {
    /// The scene as run (after overrides).
    pub scene: Scene,
    /// What happened.
    pub summary: RunSummary,
    /// Errors against the exact solution.
    pub errors: Errors,
    /// Commit, machine, date, threads.
    pub provenance: Provenance,
}

/// Writes `particles.csv`, `summary.json` (and `particles.vtk` if asked) to `dir`.
pub fn write_run_dir(dir: &Path, scene: &Scene, case: &CaseOutput) -> Result<Vec<PathBuf>, String> {
    std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    let gas = IdealGas::new(scene.gamma)?;
    let csv = dir.join("particles.csv");
    let mut written = vec![csv.clone()];
    match &case.particles {
        DynParticles::One(p) => output::write_particles_csv(&csv, p, &gas)?,
        DynParticles::Two(p) => output::write_particles_csv(&csv, p, &gas)?,
    }
    if scene.output.vtk {
        let vtk = dir.join("particles.vtk");
        match &case.particles {
            DynParticles::One(p) => output::write_vtk(&vtk, p, &gas)?,
            DynParticles::Two(p) => output::write_vtk(&vtk, p, &gas)?,
        }
        written.push(vtk);
    }
    let rec = RunRecord {
        scene: scene.clone(),
        summary: case.summary.clone(),
        errors: case.errors.clone(),
        provenance: Provenance::collect(rayon::current_num_threads()),
    };
    let js = dir.join("summary.json");
    let text = serde_json::to_string_pretty(&rec).map_err(|e| e.to_string())?;
    std::fs::write(&js, text + "\n").map_err(|e| format!("{}: {e}", js.display()))?;
    written.push(js);
    Ok(written)
}
