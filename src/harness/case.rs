//! Running one case: a scene built, run and measured against its exact
//! solution ([`run_case`], the one place every study and `study run` use).

use crate::harness::errors::{Errors, errors_1d, errors_2d};
use crate::harness::exact;
use crate::harness::run::{ExternalRun, RunOptions, RunResult, run, run_with_ghosts};
use crate::scene::setup::build;
use crate::scene::{Boundary, Scene};
use crate::solver::particles::Particles;
use crate::solver::physics::{Prim, Vect};
use crate::solver::sph_ale::scheme::GhostState;
use crate::solver::time::RunSummary;
use std::sync::Arc;

/// Particles of either dimension.
#[derive(Clone, Debug)]
pub enum DynParticles {
    /// 1D particles.
    One(Particles<1>),
    /// 2D particles.
    Two(Particles<2>),
}

/// A finished case.
#[derive(Clone, Debug)]
pub struct CaseOutput {
    /// What the run did.
    pub summary: RunSummary,
    /// Errors against the exact solution (empty if none exists or the run failed).
    pub errors: Errors,
    /// Final particles.
    pub particles: DynParticles,
}

/// Runs an external program on the built particles (docs/external.md).
fn external_run<const D: usize>(
    x: &ExternalRun,
    scene: &Scene,
    p: &Particles<D>,
) -> Result<RunResult<D>, String> {
    let (particles, summary) = x.solver.run(scene, p, &x.dir)?;
    Ok(RunResult { particles, summary })
}

/// Builds, runs and measures a scene (with the built-in scheme, or the
/// external program of `opts.external`). A ghost layer holds the exact solution;
/// when that depends on time, at each stage's time.
pub fn run_case(scene: &Scene, opts: &RunOptions) -> Result<CaseOutput, String> {
    let ex = exact::for_scene(scene)?;
    let at0 = ex
        .clone()
        .map(|(f, _)| move |x: &[f64]| f(x, 0.0).map(|s| s.to_vec()));
    let exd: Option<&(dyn Fn(&[f64]) -> Result<Vec<f64>, String> + Sync)> = at0
        .as_ref()
        .map(|f| f as &(dyn Fn(&[f64]) -> Result<Vec<f64>, String> + Sync));
    match scene.dimension {
        1 => {
            let p = build::<1>(scene, exd)?;
            let r = match &opts.external {
                Some(x) => external_run(x, scene, &p)?,
                None => run(scene, p, opts)?,
            };
            let errors = if r.summary.failure.is_none() {
                errors_1d(scene, &r.particles, r.summary.t_final)?
            } else {
                Errors::new()
            };
            Ok(CaseOutput {
                summary: r.summary,
                errors,
                particles: DynParticles::One(r.particles),
            })
        }
        2 => {
            let p = build::<2>(scene, exd)?;
            let ghost: Option<GhostState<2>> = match &ex {
                Some((f, true)) if matches!(scene.boundary, Boundary::Ghost { .. }) => {
                    let f = f.clone();
                    Some(Arc::new(move |r: &Vect<2>, t: f64| {
                        let s = f(&[r[0], r[1]], t)?;
                        Ok(Prim {
                            rho: s.rho,
                            vel: Vect::<2>::new(s.u, s.v),
                            p: s.p,
                        })
                    }))
                }
                _ => None,
            };
            let r = match &opts.external {
                Some(x) => external_run(x, scene, &p)?,
                None => run_with_ghosts(scene, p, opts, ghost)?,
            };
            let errors = if r.summary.failure.is_none() {
                errors_2d(scene, &r.particles, r.summary.t_final)?
            } else {
                Errors::new()
            };
            Ok(CaseOutput {
                summary: r.summary,
                errors,
                particles: DynParticles::Two(r.particles),
            })
        }
        d => Err(format!("field `dimension`: must be 1 or 2, got {d}")),
    }
}
