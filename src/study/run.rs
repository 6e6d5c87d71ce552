//! Runs a scene: builds the scheme its `scheme.name` asks for from the scene's
//! settings, and drives it with the solver's one time loop
//! ([`crate::solver::time::integrate`]), with a progress bar and a residual log
//! when asked. The loop, the summary it returns and the failure rules are the
//! solver's; this module only connects a scene to them.

use crate::scene::setup::layout_box;
use crate::scene::{Scene, SchemeName};
use crate::solver::av_sph::AvSph;
use crate::solver::mood::{GhostState, SphAleMood};
use crate::solver::particles::{Motion, Particles};
use crate::solver::physics::IdealGas;
/// What a run returns, defined by the solver's time loop.
pub use crate::solver::time::{Drift, RunResult, RunSummary, SteadyInfo};
use crate::solver::time::{Scheme, StepReport, integrate};
use std::io::Write as _;

/// Options of a run that are not part of the scene.
#[derive(Clone, Debug, Default)]
pub struct RunOptions {
    /// Draw a progress bar on the terminal (stderr).
    pub progress: bool,
    /// Steady runs: write `step,t,dt,residual` of every step to this CSV file.
    pub residual_log: Option<std::path::PathBuf>,
}

/// A progress bar on stderr for a run named `name`, if the options ask for one
/// (position in 1/1000 of `t_end`).
pub fn progress_bar(opts: &RunOptions, name: &str) -> Option<indicatif::ProgressBar> {
    opts.progress.then(|| {
        let b = indicatif::ProgressBar::new(1000);
        b.set_style(
            indicatif::ProgressStyle::with_template(
                "{spinner} {msg} [{bar:40}] {percent}% {elapsed}",
            )
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
        );
        b.set_message(name.to_string());
        b
    })
}

/// Runs the scene's scheme (SPH-ALE / SPH-MOOD-MLS, or AV-SPH) from `initial`.
pub fn run<const D: usize>(
    scene: &Scene,
    initial: Particles<D>,
    opts: &RunOptions,
) -> Result<RunResult<D>, String> {
    run_with_ghosts(scene, initial, opts, None)
}

/// As [`run`], with the fixed (ghost) particles of an SPH-ALE run set to
/// `ghost(r_i, t)` at each stage's time (an unsteady exact boundary state).
pub fn run_with_ghosts<const D: usize>(
    scene: &Scene,
    initial: Particles<D>,
    opts: &RunOptions,
    ghost: Option<GhostState<D>>,
) -> Result<RunResult<D>, String> {
    if scene.dimension != D {
        return Err(format!(
            "dimension: scene has {} but the particles are {D}D",
            scene.dimension
        ));
    }
    match scene.scheme.name {
        SchemeName::SphAle => {
            let gas = IdealGas::new(scene.gamma)?;
            let mut scheme = SphAleMood::<D>::new(gas, scene.scheme.clone(), scene.motion)?;
            if let Some(g) = ghost {
                scheme = scheme.with_ghost_state(g);
            }
            drive(&mut scheme, initial, &gas, scene, opts)
        }
        SchemeName::AvSph => {
            if ghost.is_some() {
                return Err(
                    "boundary: av-sph has no ghost layer that follows an unsteady exact solution"
                        .into(),
                );
            }
            if scene.motion != Motion::Lagrangian {
                return Err(
                    "motion: av-sph moves particles with the fluid; only `lagrangian` is supported"
                        .into(),
                );
            }
            if scene.time.steady.is_some() {
                return Err(
                    "time.steady: av-sph runs are transient only (no steady-state rule)".into(),
                );
            }
            let gas = IdealGas::new(scene.gamma).map_err(|e| format!("gamma: {e}"))?;
            let mirror = scene.scheme.av.edge == crate::solver::settings::AvEdge::Mirror
                && !initial.fixed.iter().any(|f| *f);
            let walls = if mirror {
                Some(layout_box::<D>(scene)?)
            } else {
                None
            };
            let (mut scheme, y) = AvSph::<D>::new(gas, &scene.scheme, walls, &initial)?;
            drive(&mut scheme, y, &gas, scene, opts)
        }
    }
}

/// The time loop with the options' progress bar and residual log.
fn drive<const D: usize, S: Scheme<D>>(
    scheme: &mut S,
    y: S::State,
    gas: &IdealGas,
    scene: &Scene,
    opts: &RunOptions,
) -> Result<RunResult<D>, String> {
    let log_err =
        |path: &std::path::Path, e: std::io::Error| format!("residual log {}: {e}", path.display());
    let mut log = match &opts.residual_log {
        Some(path) => {
            if scene.time.steady.is_none() {
                return Err(format!(
                    "residual log {}: scene `{}` has no `time.steady` rule (the log records the steady-state residual)",
                    path.display(),
                    scene.name
                ));
            }
            let mut f = std::fs::File::create(path)
                .map(std::io::BufWriter::new)
                .map_err(|e| log_err(path, e))?;
            writeln!(f, "step,t,dt,residual").map_err(|e| log_err(path, e))?;
            Some((f, path.clone()))
        }
        None => None,
    };
    let bar = progress_bar(opts, &scene.name);
    let mut observe = |r: &StepReport| -> Result<(), String> {
        if let (Some((f, path)), Some(res)) = (log.as_mut(), r.residual) {
            writeln!(f, "{},{:.17e},{:.17e},{:.17e}", r.step, r.t, r.dt, res)
                .map_err(|e| log_err(path, e))?;
        }
        if let Some(b) = &bar {
            b.set_position((1000.0 * r.t.min(r.t_end) / r.t_end) as u64);
        }
        Ok(())
    };
    let result = integrate(scheme, y, gas, &scene.time, &mut observe);
    if let Some(b) = bar {
        b.finish_and_clear();
    }
    if let Some((mut f, path)) = log {
        f.flush().map_err(|e| log_err(&path, e))?;
    }
    result
}

#[cfg(test)]
mod tests {
    //! AV-SPH as the runner builds it from a scene.
    use super::*;
    use serde_json::json;

    fn scene(edit: impl FnOnce(&mut serde_json::Value)) -> Scene {
        let mut v = json!({
            "name": "t", "dimension": 1,
            "particles": {"layout": "lattice", "min": [0.0], "max": [1.0], "n": 20},
            "initial": {"type": "uniform", "state": [1.0, 0.0, 1.0]},
            "scheme": {"name": "av-sph"},
            "time": {"t_end": 0.1}
        });
        edit(&mut v);
        Scene::from_value(v).unwrap()
    }

    #[test]
    fn unsupported_settings_are_errors_naming_the_field() {
        let cases: Vec<(Scene, &str)> = vec![
            (scene(|v| v["motion"] = json!("eulerian")), "motion:"),
            (
                scene(|v| v["time"]["steady"] = json!({"tol": 1e-6})),
                "time.steady:",
            ),
        ];
        for (s, field) in cases {
            let p = crate::scene::setup::build::<1>(&s, None).unwrap();
            let err = run(&s, p, &RunOptions::default()).unwrap_err();
            assert!(err.starts_with(field), "{err}");
        }
        let s = scene(|_| {});
        let mut p = crate::scene::setup::build::<1>(&s, None).unwrap();
        p.q[3].energy = 0.0;
        let err = run(&s, p, &RunOptions::default()).unwrap_err();
        assert!(err.starts_with("initial particle 3:"), "{err}");
        let p = crate::scene::setup::build::<1>(&s, None).unwrap();
        let mut s2 = s.clone();
        s2.scheme.cfl = 0.0;
        assert!(
            run(&s2, p.clone(), &RunOptions::default())
                .unwrap_err()
                .starts_with("scheme.cfl:")
        );
        s2 = s.clone();
        s2.scheme.av.alpha = -1.0;
        assert!(
            run(&s2, p, &RunOptions::default())
                .unwrap_err()
                .starts_with("scheme.av.alpha:")
        );
    }

    #[test]
    fn scene_fixed_particles_are_held_and_replace_the_walls() {
        // A 1D lattice at rest whose five end particles on each side are fixed: no
        // walls are added, the fixed particles come back unchanged and act as the
        // boundary (σ = 2 lattice sums are exact, so the gas stays at rest).
        let mut s = scene(|v| v["particles"]["n"] = json!(64));
        s.time.max_steps = 10;
        let mut p = crate::scene::setup::build::<1>(&s, None).unwrap();
        for i in (0..5).chain(59..64) {
            p.fixed[i] = true;
        }
        let r = run(&s, p.clone(), &RunOptions::default()).unwrap();
        assert!(r.summary.failure.is_none(), "{:?}", r.summary.failure);
        assert_eq!((r.summary.particles, r.summary.ghosts), (54, 10));
        for i in 0..64 {
            if p.fixed[i] {
                assert_eq!(
                    (r.particles.pos[i], r.particles.vol[i], r.particles.q[i]),
                    (p.pos[i], p.vol[i], p.q[i])
                );
            } else {
                assert!(
                    r.particles.q[i].mom.norm() < 1e-14 * r.particles.q[i].rho,
                    "particle {i}"
                );
            }
        }
    }

    #[test]
    fn mirror_needs_a_box_layout() {
        let s = Scene::from_value(json!({
            "name": "d", "dimension": 2,
            "particles": {"layout": "disk", "radius": 1.0, "generators": 200, "set": "polar"},
            "initial": {"type": "uniform", "state": [1.0, 0.0, 0.0, 1.0]},
            "scheme": {"name": "av-sph"},
            "time": {"t_end": 0.1}
        }))
        .unwrap();
        let err = layout_box::<2>(&s).unwrap_err();
        assert!(
            err.starts_with("scheme.av.edge:") && err.contains("disk"),
            "{err}"
        );
    }
}
