//! Runs a scene to its final time or steady state and reports what happened:
//! steps, time, cost, conservation drift, MOOD statistics, failures.
//!
//! A run that produces an inadmissible state even with the parachute scheme stops
//! cleanly: the message names the step, time, particle and state, the last
//! accepted particles are kept, and the summary records the failure (no NaN is
//! ever written as a result).

use crate::mood::MoodStats;
use crate::physics::{Cons, IdealGas};
use crate::scene::{ResidualVar, Scene, SchemeName};
use crate::sph_ale::{Particles, SphAle, Work};
use crate::time::ssp_rk3_step;
use serde::{Deserialize, Serialize};
use std::io::Write as _;
use std::path::Path;
use std::time::Instant;

/// Options of a run that are not part of the scene.
#[derive(Clone, Debug, Default)]
pub struct RunOptions {
    /// Draw a progress bar on the terminal (stderr).
    pub progress: bool,
    /// Steady runs: write `step,t,dt,residual` of every step to this CSV file.
    pub residual_log: Option<std::path::PathBuf>,
}

/// A progress bar on stderr for a run named `name`, if the options ask for one
/// (shared by the SPH-ALE and AV-SPH time loops; position in 1/1000 of `t_end`).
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

/// Relative drift of the conserved totals between start and end (non-fixed particles).
///
/// Mass and energy: `(X₁ − X₀)/|X₀|`; momentum: `|P₁ − P₀| / sqrt(2 M₀ E₀)` (a
/// momentum scale that is non-zero when the initial momentum vanishes).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Drift {
    /// Relative mass drift.
    pub mass: f64,
    /// Scaled momentum drift.
    pub momentum: f64,
    /// Relative energy drift.
    pub energy: f64,
}

impl Drift {
    /// Drift from initial to final totals.
    pub fn between<const D: usize>(a: &Cons<D>, b: &Cons<D>) -> Drift {
        Drift {
            mass: (b.rho - a.rho) / a.rho.abs(),
            momentum: (b.mom - a.mom).norm() / (2.0 * a.rho.abs() * a.energy.abs()).sqrt(),
            energy: (b.energy - a.energy) / a.energy.abs(),
        }
    }
}

/// Steady-state outcome.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct SteadyInfo {
    /// Final residual `max_i |Δφ_i| / (dt |φ_i|)` of the rule's variable.
    pub residual: f64,
    /// Residual of the first step (the reference of a relative rule).
    pub initial_residual: f64,
    /// The residual fell below the threshold.
    pub converged: bool,
    /// The step cap or the time cap stopped the run first.
    pub hit_cap: bool,
    /// Converged at the round-off floor (`r · dt < floor_ulps · ε`) before the
    /// threshold was reached.
    #[serde(default)]
    pub at_floor: bool,
}

/// What a run did.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct RunSummary {
    /// Moving (non-fixed) particles.
    pub particles: usize,
    /// Fixed (ghost) particles.
    pub ghosts: usize,
    /// Time steps taken.
    pub steps: u64,
    /// Final time reached.
    pub t_final: f64,
    /// Smallest time step.
    pub dt_min: f64,
    /// Largest time step.
    pub dt_max: f64,
    /// Wall time of the time loop in seconds.
    pub wall_s: f64,
    /// Machine-independent work counters.
    pub work: Work,
    /// Sum of the work counters.
    pub neighbour_evaluations: u64,
    /// Conservation drift.
    pub drift: Drift,
    /// MOOD statistics.
    pub mood: MoodStats,
    /// Steady-state outcome (steady runs only).
    pub steady: Option<SteadyInfo>,
    /// The step cap was hit before `t_end` (transient runs).
    pub hit_step_cap: bool,
    /// Failure message, if the run stopped on an inadmissible state.
    pub failure: Option<String>,
    /// Smallest density and pressure over particles and steps (positivity record).
    pub min_rho: f64,
    /// Smallest pressure seen.
    pub min_p: f64,
}

/// A finished run: the last accepted particles and the summary.
#[derive(Clone, Debug)]
pub struct RunResult<const D: usize> {
    /// The particles at the end (or at the last accepted step of a failed run).
    pub particles: Particles<D>,
    /// What happened.
    pub summary: RunSummary,
}

fn min_states<const D: usize>(gas: &IdealGas, p: &Particles<D>) -> (f64, f64) {
    let mut r = f64::INFINITY;
    let mut pr = f64::INFINITY;
    for i in 0..p.len() {
        if !p.fixed[i] {
            let u = p.u(i);
            r = r.min(u.rho);
            pr = pr.min(gas.pressure(&u));
        }
    }
    (r, pr)
}

/// Runs the SPH-ALE family (or AV-SPH, by the scene's `scheme.name`) from `initial`.
pub fn run<const D: usize>(
    scene: &Scene,
    initial: Particles<D>,
    opts: &RunOptions,
) -> Result<RunResult<D>, String> {
    if scene.scheme.name == SchemeName::AvSph {
        return crate::av_sph::run(scene, initial, opts);
    }
    let gas = IdealGas::new(scene.gamma)?;
    let mut scheme = SphAle::<D>::new(gas, scene.scheme.params(scene.motion))?;
    let mut p = initial;
    let totals0 = p.totals();
    let mut stats = MoodStats::default();
    let mut summary = RunSummary {
        particles: p.fixed.iter().filter(|f| !**f).count(),
        ghosts: p.fixed.iter().filter(|f| **f).count(),
        dt_min: f64::INFINITY,
        ..Default::default()
    };
    (summary.min_rho, summary.min_p) = min_states(&gas, &p);
    let t_end = scene.time.t_end;
    let bar = progress_bar(opts, &scene.name);
    let start = Instant::now();
    let mut t = 0.0;
    let log_err = |e: std::io::Error| {
        format!(
            "residual log {}: {e}",
            opts.residual_log
                .as_deref()
                .unwrap_or(Path::new(""))
                .display()
        )
    };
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
                .map_err(log_err)?;
            writeln!(f, "step,t,dt,residual").map_err(log_err)?;
            Some(f)
        }
        None => None,
    };
    let mut steady = scene.time.steady.as_ref().map(|_| SteadyInfo {
        residual: f64::INFINITY,
        ..Default::default()
    });
    while t < t_end {
        if summary.steps as usize >= scene.time.max_steps {
            if let Some(s) = steady.as_mut() {
                s.hit_cap = true;
            } else {
                summary.hit_step_cap = true;
            }
            break;
        }
        let mut dt = scheme.time_step(&p);
        if !(dt.is_finite() && dt > 0.0) {
            summary.failure = Some(format!(
                "step {}: t = {t:.6e}: time step is {dt:e} (non-finite or non-positive)",
                summary.steps + 1
            ));
            break;
        }
        // Land exactly on t_end; avoid a sliver step just before it.
        let dt_cfl = dt;
        if t + dt >= t_end || t + 1.000001 * dt >= t_end {
            dt = t_end - t;
        }
        match ssp_rk3_step(&mut scheme, &p, dt, &mut stats) {
            Ok(next) => {
                if let (Some(s), Some(rule)) = (steady.as_mut(), scene.time.steady.as_ref()) {
                    let phi = |u: &Cons<D>| match rule.variable {
                        ResidualVar::Density => u.rho,
                        ResidualVar::Entropy => gas.entropy(u.rho, gas.pressure(u)),
                    };
                    let res = (0..p.len())
                        .filter(|&i| !p.fixed[i])
                        .map(|i| {
                            let a = phi(&p.u(i));
                            ((phi(&next.u(i)) - a) / (dt * a.abs())).abs()
                        })
                        .fold(0.0, f64::max);
                    s.residual = res;
                    if let Some(f) = log.as_mut() {
                        writeln!(
                            f,
                            "{},{:.17e},{:.17e},{:.17e}",
                            summary.steps + 1,
                            t + dt,
                            dt,
                            res
                        )
                        .map_err(log_err)?;
                    }
                    if summary.steps == 0 {
                        s.initial_residual = res;
                    }
                    let threshold = if rule.relative {
                        rule.tol * s.initial_residual
                    } else {
                        rule.tol
                    };
                    if summary.steps as usize >= rule.min_steps {
                        if res < threshold {
                            s.converged = true;
                        } else if dt == dt_cfl && res * dt < rule.floor_ulps * f64::EPSILON {
                            // (Not on a step shortened to land on the time cap,
                            // whose small dt says nothing about round-off.)
                            s.converged = true;
                            s.at_floor = true;
                        }
                    }
                }
                p = next;
                t = if dt == t_end - t { t_end } else { t + dt };
                summary.steps += 1;
                summary.dt_min = summary.dt_min.min(dt);
                summary.dt_max = summary.dt_max.max(dt);
                let (r, pr) = min_states(&gas, &p);
                summary.min_rho = summary.min_rho.min(r);
                summary.min_p = summary.min_p.min(pr);
                if steady.is_some_and(|s| s.converged) {
                    break;
                }
            }
            Err((stage, f)) => {
                summary.failure = Some(format!(
                    "step {}, stage {stage}, t = {t:.6e}, dt = {dt:.3e}: {f}",
                    summary.steps + 1
                ));
                break;
            }
        }
        if let Some(b) = &bar {
            b.set_position((1000.0 * t / t_end) as u64);
        }
    }
    if let Some(s) = steady.as_mut() {
        if !s.converged && summary.failure.is_none() {
            s.hit_cap = true;
        }
    }
    if let Some(b) = bar {
        b.finish_and_clear();
    }
    if let Some(mut f) = log {
        f.flush().map_err(log_err)?;
    }
    summary.wall_s = start.elapsed().as_secs_f64();
    summary.t_final = t;
    if summary.steps == 0 {
        summary.dt_min = 0.0;
    }
    summary.work = scheme.work;
    summary.neighbour_evaluations = scheme.work.neighbour_evaluations();
    summary.drift = Drift::between(&totals0, &p.totals());
    summary.mood = stats;
    summary.steady = steady;
    Ok(RunResult {
        particles: p,
        summary,
    })
}
