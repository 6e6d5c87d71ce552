//! Time integration: one interface for every scheme ([`Scheme`]), third-order
//! strong-stability-preserving Runge–Kutta (Shu–Osher, SCHEME.md §2) and the one
//! time loop ([`integrate`]) that runs any scheme to its final time or steady
//! state and reports what happened.
//!
//! ```text
//! Y1 = FE(Y0)
//! Y2 = 3/4 Y0 + 1/4 FE(Y1)
//! Y3 = 1/3 Y0 + 2/3 FE(Y2)
//! ```
//! Each `FE` is a forward-Euler stage candidate of the scheme; for SPH-ALE it
//! carries its own a posteriori MOOD pass ([`crate::solver::mood`]), the way a
//! stage limiter sits on a stage. Because every stage is a convex combination
//! of admissible states, positivity of the stages carries over to the step.
//!
//! A run that produces an inadmissible state stops cleanly: the failure names
//! the step, stage, time, particle and state, the last accepted state is kept,
//! and the summary records it (no NaN is ever written as a result).

use crate::solver::mood::detectors::MoodStats;
use crate::solver::particles::{Particles, Phases, Work};
use crate::solver::physics::{Cons, IdealGas};
use serde::{Deserialize, Serialize};
use std::borrow::Cow;
use std::time::Instant;

/// A scheme the time loop can drive: a state, a stable time step, a
/// forward-Euler stage candidate and the convex combination of SSP-RK3.
pub trait Scheme<const D: usize> {
    /// The evolving variables.
    type State: Clone;

    /// Stable time step at the start of a step (the scheme may keep what its
    /// first stage reuses). An error is an inadmissible state found on the way.
    fn time_step(&mut self, y: &Self::State) -> Result<f64, String>;

    /// The forward-Euler candidate `Y + dt L(Y)` of stage `stage` (1–3),
    /// or the reason none is admissible.
    fn stage(&mut self, stage: usize, y: &Self::State, dt: f64) -> Result<Self::State, String>;

    /// `a·X + b·Y` (fixed particles keep `X`'s values).
    fn combine(&self, a: f64, x: &Self::State, b: f64, y: Self::State) -> Self::State;

    /// Work after the last stage of a step (e.g. a summation density) and the
    /// end-of-step admissibility check.
    fn end_step(&mut self, y: Self::State) -> Result<Self::State, String> {
        Ok(y)
    }

    /// The state as particles (positions, volumes, `V_i U_i`).
    fn particles<'a>(&self, y: &'a Self::State) -> Cow<'a, Particles<D>>;

    /// Smallest density and pressure over the moving particles.
    fn min_states(&self, y: &Self::State) -> (f64, f64);

    /// Moving and fixed (ghost) particles of a state.
    fn counts(&self, y: &Self::State) -> (usize, usize);

    /// Machine-independent work so far.
    fn work(&self) -> Work;

    /// Wall time per operator phase so far (zero for a scheme that does not
    /// time its phases).
    fn phases(&self) -> Phases {
        Phases::default()
    }

    /// MOOD statistics so far (empty for schemes without MOOD).
    fn mood_stats(&self) -> MoodStats {
        MoodStats::default()
    }

    /// Whether the scheme supports a steady-state rule.
    fn supports_steady(&self) -> bool {
        true
    }
}

/// One SSP-RK3 step of size `dt`; a failure names its stage (`stage 2`,
/// `end of step`).
pub fn ssp_rk3_step<const D: usize, S: Scheme<D>>(
    scheme: &mut S,
    y0: &S::State,
    dt: f64,
) -> Result<S::State, (String, String)> {
    let at = |k: usize| move |e: String| (format!("stage {k}"), e);
    let y1 = scheme.stage(1, y0, dt).map_err(at(1))?;
    let f1 = scheme.stage(2, &y1, dt).map_err(at(2))?;
    let y2 = scheme.combine(0.75, y0, 0.25, f1);
    let f2 = scheme.stage(3, &y2, dt).map_err(at(3))?;
    let y3 = scheme.combine(1.0 / 3.0, y0, 2.0 / 3.0, f2);
    scheme
        .end_step(y3)
        .map_err(|e| ("end of step".to_string(), e))
}

/// The variable whose relative change measures the steady-state residual.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum ResidualVar {
    /// Density `ρ` (default).
    #[default]
    Density,
    /// Entropy function `s = p/ρ^γ`: insensitive to the isentropic acoustic
    /// transients that dominate the density residual, and the variable of the
    /// Ringleb error measure (eq. 17).
    Entropy,
}

/// Steady-state rule: stop when the residual `r = max_i |φ_i^{n+1} − φ_i^n| / (dt |φ_i|)`
/// of the chosen variable φ falls below `tol` (or below `tol · r_1` with `relative`,
/// `r_1` the first step's residual), checked every step after `min_steps`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Steady {
    /// Residual threshold (> 0).
    pub tol: f64,
    /// Residual variable (default density).
    #[serde(default)]
    pub variable: ResidualVar,
    /// Measure `tol` relative to the first step's residual ("the residual dropped
    /// by a factor 1/tol"), which makes one threshold fit every resolution and
    /// degree; default false (absolute).
    #[serde(default)]
    pub relative: bool,
    /// Steps before the rule is checked.
    #[serde(default)]
    pub min_steps: usize,
    /// Round-off floor in units of ε (f64 machine epsilon) per step: the run also
    /// counts as converged when `r · dt < floor_ulps · ε`, i.e. no particle's
    /// variable changes by more than `floor_ulps` ulps in a step (relative). A
    /// relative rule can ask for a threshold below what round-off in the flux
    /// sums lets the residual reach (fine lattices, cubic Ringleb); this ends
    /// such runs at the floor instead of at the step cap. Default 0 (no floor);
    /// omitted from the stored scene when 0.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub floor_ulps: f64,
}

fn is_zero(x: &f64) -> bool {
    *x == 0.0
}

/// When a run stops (a scene's `time` table): at `t_end`, or at a steady state.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TimeSpec {
    /// Final time (> 0); for a steady run, the time cap.
    pub t_end: f64,
    /// Steady-state stopping rule; absent for a transient run.
    #[serde(default)]
    pub steady: Option<Steady>,
    /// Cap on the number of steps (reported if hit).
    #[serde(default = "default_max_steps")]
    pub max_steps: usize,
}

fn default_max_steps() -> usize {
    10_000_000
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
    /// Wall time per operator phase (absent in summaries written before it existed).
    #[serde(default)]
    pub phases: Phases,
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

/// One accepted step, as the time loop reports it to its observer.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepReport {
    /// Step number (1-based).
    pub step: u64,
    /// Time after the step, `t_n + dt` (before landing exactly on `t_end`).
    pub t: f64,
    /// The step's size.
    pub dt: f64,
    /// Final time of the run.
    pub t_end: f64,
    /// Steady runs: the step's residual.
    pub residual: Option<f64>,
}

/// Runs `scheme` from `y` under the stopping rule `time` with the gas `gas`
/// (for the steady residual's entropy): SSP-RK3 steps of the scheme's stable
/// size, the last one landing on `t_end`. `observe` sees every accepted step;
/// its error ends the run with that error (e.g. a log that cannot be written).
pub fn integrate<const D: usize, S: Scheme<D>>(
    scheme: &mut S,
    mut y: S::State,
    gas: &IdealGas,
    time: &TimeSpec,
    observe: &mut dyn FnMut(&StepReport) -> Result<(), String>,
) -> Result<RunResult<D>, String> {
    if time.steady.is_some() && !scheme.supports_steady() {
        return Err(
            "time.steady: this scheme runs transient problems only (no steady-state rule)".into(),
        );
    }
    let totals0 = scheme.particles(&y).totals();
    let (particles, ghosts) = scheme.counts(&y);
    let mut summary = RunSummary {
        particles,
        ghosts,
        dt_min: f64::INFINITY,
        ..Default::default()
    };
    (summary.min_rho, summary.min_p) = scheme.min_states(&y);
    let t_end = time.t_end;
    let start = Instant::now();
    let mut t = 0.0;
    let mut steady = time.steady.as_ref().map(|_| SteadyInfo {
        residual: f64::INFINITY,
        ..Default::default()
    });
    while t < t_end {
        if summary.steps as usize >= time.max_steps {
            if let Some(s) = steady.as_mut() {
                s.hit_cap = true;
            } else {
                summary.hit_step_cap = true;
            }
            break;
        }
        let step = summary.steps + 1;
        let mut dt = match scheme.time_step(&y) {
            Ok(dt) => dt,
            Err(e) => {
                summary.failure = Some(format!("step {step}, stage 1, t = {t:.6e}: {e}"));
                break;
            }
        };
        if !(dt.is_finite() && dt > 0.0) {
            summary.failure = Some(format!(
                "step {step}: t = {t:.6e}: time step is {dt:e} (non-finite or non-positive)"
            ));
            break;
        }
        // Land exactly on t_end; avoid a sliver step just before it.
        let dt_cfl = dt;
        if t + dt >= t_end || t + 1.000001 * dt >= t_end {
            dt = t_end - t;
        }
        let next = match ssp_rk3_step(scheme, &y, dt) {
            Ok(next) => next,
            Err((at, e)) => {
                summary.failure = Some(format!(
                    "step {step}, {at}, t = {t:.6e}, dt = {dt:.3e}: {e}"
                ));
                break;
            }
        };
        let mut residual = None;
        if let (Some(s), Some(rule)) = (steady.as_mut(), time.steady.as_ref()) {
            let (p0, p1) = (scheme.particles(&y), scheme.particles(&next));
            let phi = |u: &Cons<D>| match rule.variable {
                ResidualVar::Density => u.rho,
                ResidualVar::Entropy => gas.entropy(u.rho, gas.pressure(u)),
            };
            let res = (0..p0.len())
                .filter(|&i| !p0.fixed[i])
                .map(|i| {
                    let a = phi(&p0.u(i));
                    ((phi(&p1.u(i)) - a) / (dt * a.abs())).abs()
                })
                .fold(0.0, f64::max);
            s.residual = res;
            residual = Some(res);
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
        let t_step = t + dt;
        y = next;
        t = if dt == t_end - t { t_end } else { t_step };
        summary.steps += 1;
        summary.dt_min = summary.dt_min.min(dt);
        summary.dt_max = summary.dt_max.max(dt);
        let (r, pr) = scheme.min_states(&y);
        summary.min_rho = summary.min_rho.min(r);
        summary.min_p = summary.min_p.min(pr);
        observe(&StepReport {
            step,
            t: t_step,
            dt,
            t_end,
            residual,
        })?;
        if steady.is_some_and(|s| s.converged) {
            break;
        }
    }
    if let Some(s) = steady.as_mut() {
        if !s.converged && summary.failure.is_none() {
            s.hit_cap = true;
        }
    }
    summary.wall_s = start.elapsed().as_secs_f64();
    summary.t_final = t;
    if summary.steps == 0 {
        summary.dt_min = 0.0;
    }
    let particles = scheme.particles(&y).into_owned();
    summary.work = scheme.work();
    summary.neighbour_evaluations = summary.work.neighbour_evaluations();
    summary.phases = scheme.phases();
    summary.drift = Drift::between(&totals0, &particles.totals());
    summary.mood = scheme.mood_stats();
    summary.steady = steady;
    Ok(RunResult { particles, summary })
}
