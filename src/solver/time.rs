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

use crate::solver::checkpoint::{self, Record};
use crate::solver::particles::{MoodStats, Particles, Phases, Transport, Work};
use crate::solver::physics::{Cons, IdealGas};
use serde::{Deserialize, Serialize};
use std::borrow::Cow;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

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

    /// Transport-velocity statistics so far (`None` unless the particles move
    /// with a shifted velocity, `scheme.shift > 0`).
    fn transport(&self) -> Option<Transport> {
        None
    }

    /// The moment-consistent pair vectors' residuals (`None` unless the scheme
    /// uses them, [`crate::solver::divergence::moment_consistent`]).
    fn moment_fit(&self) -> Option<crate::solver::divergence::MomentFit> {
        None
    }

    /// Whether the scheme's particles must keep their order in 1D, so that the
    /// time loop's `time.order_check` applies (default true). SPH-ALE needs it:
    /// a pair's normal `n_ij` and the volume equation (SCHEME.md §2) assume the
    /// particles do not pass each other. Classical SPH with artificial
    /// viscosity lets particles interpenetrate at a contact (Monaghan 1992, §4;
    /// the AV-SPH Sod tube does at step 184 of 200 particles, with V/V0 ≈ 2)
    /// and answers false.
    fn keeps_order(&self) -> bool {
        true
    }

    /// Whether the scheme supports a steady-state rule.
    fn supports_steady(&self) -> bool {
        true
    }

    /// Writes into `rec` (names under `scheme.`) everything the scheme carries
    /// from one step to the next besides what the time loop keeps: the state
    /// `y`, the work counters, MOOD statistics and whatever cache would count
    /// work again if it were rebuilt, so that [`Scheme::restore`] continues
    /// bitwise (results and counts). Default: no checkpoints.
    fn save(&self, _y: &Self::State, _rec: &mut Record) -> Result<(), String> {
        Err("this scheme does not write checkpoints".into())
    }

    /// The state saved by [`Scheme::save`], with the scheme's carried counters
    /// and caches restored (the scheme was built for the same scene).
    fn restore(&mut self, _rec: &Record) -> Result<Self::State, String> {
        Err("this scheme does not read checkpoints".into())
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
    /// Divergence guard: the run stops with a failure when, after `min_steps`,
    /// the residual exceeds `diverge` times the first step's residual — a
    /// march that moves away from a steady state instead of toward it (cubic
    /// Ringleb on disordered particles) then ends in seconds with a named
    /// reason instead of crawling to the time cap. Default 0 (off); omitted
    /// from the stored scene when 0.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub diverge: f64,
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
    /// Stall guard on the time step: the run fails when a step's stable size
    /// (before it is shortened to land on `t_end`) falls below `dt_floor` times
    /// the first step's. Default 1e−4, range `[0, 1)`; 0 switches it off.
    /// A collapsing step is how a run stalls without failing (issue 15: Toro 3
    /// cubic at N = 400 fell from 4e−5 to 2e−8 and would have crawled for an hour).
    /// Omitted from the stored scene when default.
    #[serde(
        default = "default_dt_floor",
        skip_serializing_if = "is_default_dt_floor"
    )]
    pub dt_floor: f64,
    /// Stall guard on the particle volumes: the run fails when a moving
    /// particle's volume falls below `volume_floor` times its initial volume.
    /// Default 1e−3, range `[0, 1)`; 0 switches it off. A single ideal-gas shock
    /// compresses by at most `(γ + 1)/(γ − 1)` (6 for γ = 1.4, 4 for γ = 5/3), so
    /// a factor 1000 is far beyond any compression of the verification cases
    /// (the colliding shocks of Toro 5 reach about 6) and flags only collapsing
    /// particles (issue 15: 4e−4 at the stall). Omitted from the stored scene
    /// when default.
    #[serde(
        default = "default_volume_floor",
        skip_serializing_if = "is_default_volume_floor"
    )]
    pub volume_floor: f64,
    /// Stall guard for 1D runs: the run fails when two particles change order
    /// (a particle overtakes its neighbour, which Lagrangian SPH-ALE must never
    /// do: the pair's normal `n_ij` flips and the volume equation loses its
    /// meaning). Only moving particles can change order, so the check is idle
    /// on Eulerian runs; schemes that allow interpenetration (AV-SPH, see
    /// [`Scheme::keeps_order`]) are exempt. Default true; omitted from the
    /// stored scene when true.
    #[serde(default = "yes", skip_serializing_if = "is_true")]
    pub order_check: bool,
}

fn default_max_steps() -> usize {
    10_000_000
}

/// Default of [`TimeSpec::dt_floor`].
pub const DEFAULT_DT_FLOOR: f64 = 1e-4;
/// Default of [`TimeSpec::volume_floor`].
pub const DEFAULT_VOLUME_FLOOR: f64 = 1e-3;

fn default_dt_floor() -> f64 {
    DEFAULT_DT_FLOOR
}

fn default_volume_floor() -> f64 {
    DEFAULT_VOLUME_FLOOR
}

fn is_default_dt_floor(x: &f64) -> bool {
    *x == DEFAULT_DT_FLOOR
}

fn is_default_volume_floor(x: &f64) -> bool {
    *x == DEFAULT_VOLUME_FLOOR
}

fn yes() -> bool {
    true
}

fn is_true(b: &bool) -> bool {
    *b
}

impl TimeSpec {
    /// A transient rule to `t_end` with every other field at its default.
    pub fn until(t_end: f64) -> Self {
        Self {
            t_end,
            steady: None,
            max_steps: default_max_steps(),
            dt_floor: DEFAULT_DT_FLOOR,
            volume_floor: DEFAULT_VOLUME_FLOOR,
            order_check: true,
        }
    }

    /// Range checks of the stall guards; the error starts with the field's
    /// dotted path (`time.dt_floor: …`).
    pub fn validate(&self) -> Result<(), String> {
        for (name, v) in [
            ("dt_floor", self.dt_floor),
            ("volume_floor", self.volume_floor),
        ] {
            if !(v.is_finite() && (0.0..1.0).contains(&v)) {
                return Err(format!("time.{name}: must be in [0, 1), got {v}"));
            }
        }
        Ok(())
    }
}

/// Position, volume and primitive state of particle `i` of `p`, for failure
/// messages (`V/V0` against the initial volume `vol0` when given).
fn describe<const D: usize>(
    gas: &IdealGas,
    p: &Particles<D>,
    i: usize,
    vol0: Option<f64>,
) -> String {
    let u = p.u(i);
    let vel: Vec<f64> = (u.mom / u.rho).iter().copied().collect();
    let pos: Vec<f64> = p.pos[i].iter().copied().collect();
    let ratio = vol0
        .map(|v0| format!(", V/V0 = {:.3e}", p.vol[i] / v0))
        .unwrap_or_default();
    format!(
        "particle {i} at {pos:?}: rho = {:e}, u = {vel:?}, p = {:e}, V = {:e}{ratio}",
        u.rho,
        gas.pressure(&u),
        p.vol[i]
    )
}

/// The moving particle with the smallest acoustic time scale `V^(1/D)/(c + |u|)`:
/// the one that limits the CFL step of SPH-ALE (SCHEME.md §2, any `σ`).
fn step_limiter<const D: usize>(gas: &IdealGas, p: &Particles<D>) -> Option<usize> {
    (0..p.len())
        .filter(|&i| !p.fixed[i])
        .map(|i| {
            let u = p.u(i);
            let c = gas.sound_speed(u.rho, gas.pressure(&u));
            let s = p.vol[i].powf(1.0 / D as f64) / (c + (u.mom / u.rho).norm());
            (i, s)
        })
        .filter(|(_, s)| s.is_finite())
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .map(|(i, _)| i)
}

/// The stall guards of [`TimeSpec`] on an accepted step's state (issue 15):
/// the first moving particle whose volume fell below `volume_floor · V0`, then
/// (1D, `order_check`) the first pair of particles that changed order. `order`
/// lists the particles by initial position (empty when the order is not
/// checked: 2D, `order_check` off, or a scheme that does not keep order).
fn stall_check<const D: usize>(
    time: &TimeSpec,
    gas: &IdealGas,
    p: &Particles<D>,
    vol0: &[f64],
    order: &[usize],
) -> Result<(), String> {
    if time.volume_floor > 0.0 {
        if let Some(i) = (0..p.len())
            .filter(|&i| !p.fixed[i])
            .find(|&i| p.vol[i].is_nan() || p.vol[i] < time.volume_floor * vol0[i])
        {
            return Err(format!(
                "{}: its volume fell below time.volume_floor = {:e} of its initial volume {:e}",
                describe(gas, p, i, Some(vol0[i])),
                time.volume_floor,
                vol0[i]
            ));
        }
    }
    if let Some(w) = order
        .windows(2)
        .find(|w| p.pos[w[1]][0].partial_cmp(&p.pos[w[0]][0]) != Some(std::cmp::Ordering::Greater))
    {
        return Err(format!(
            "particles {} and {} changed order (1D; time.order_check): {}; {}",
            w[0],
            w[1],
            describe(gas, p, w[0], Some(vol0[w[0]])),
            describe(gas, p, w[1], Some(vol0[w[1]]))
        ));
    }
    Ok(())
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
    /// How far the transport velocity departed from the fluid's (moving
    /// particles with `scheme.shift > 0` only; absent otherwise).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub transport: Option<Transport>,
    /// What the moment-consistent pair vectors reached (`scheme.divergence =
    /// "moments"` or `"richardson-moments"` only; absent otherwise).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub moment_fit: Option<crate::solver::divergence::MomentFit>,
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

/// What the time loop carries from one step to the next (the scheme's own
/// state apart): the part of a checkpoint under `loop.`.
struct LoopState<const D: usize> {
    /// Totals of the initial state (for the drift).
    totals0: Cons<D>,
    /// Initial volumes (for `time.volume_floor`).
    vol0: Vec<f64>,
    /// Particles by initial position (for `time.order_check`).
    order: Vec<usize>,
    /// The first step's size (for `time.dt_floor`).
    dt_first: Option<f64>,
    /// The summary so far (steps, `dt` range, smallest states, counts).
    summary: RunSummary,
    /// Time reached.
    t: f64,
    /// Steady runs: the residuals so far.
    steady: Option<SteadyInfo>,
    /// Wall time of the earlier pieces of a continued run.
    wall_before: f64,
}

impl<const D: usize> LoopState<D> {
    fn initial<S: Scheme<D>>(scheme: &S, y: &S::State, time: &TimeSpec) -> Self {
        let totals0 = scheme.particles(y).totals();
        let (vol0, order) = {
            let p = scheme.particles(y);
            let mut order: Vec<usize> = if D == 1 && time.order_check && scheme.keeps_order() {
                (0..p.len()).collect()
            } else {
                Vec::new()
            };
            order.sort_by(|&a, &b| p.pos[a][0].total_cmp(&p.pos[b][0]));
            (p.vol.clone(), order)
        };
        let (particles, ghosts) = scheme.counts(y);
        let mut summary = RunSummary {
            particles,
            ghosts,
            dt_min: f64::INFINITY,
            ..Default::default()
        };
        (summary.min_rho, summary.min_p) = scheme.min_states(y);
        Self {
            totals0,
            vol0,
            order,
            dt_first: None,
            summary,
            t: 0.0,
            steady: time.steady.as_ref().map(|_| SteadyInfo {
                residual: f64::INFINITY,
                ..Default::default()
            }),
            wall_before: 0.0,
        }
    }

    fn save(&self, rec: &mut Record, wall: f64) {
        let s = &self.summary;
        rec.put_u64("loop.dimension", vec![D as u64]);
        rec.put_u64("loop.step", vec![s.steps]);
        rec.put_u64("loop.counts", vec![s.particles as u64, s.ghosts as u64]);
        rec.put_f64("loop.t", vec![self.t]);
        rec.put_f64("loop.dt_first", self.dt_first.into_iter().collect());
        rec.put_f64("loop.range", vec![s.dt_min, s.dt_max, s.min_rho, s.min_p]);
        rec.put_f64("loop.wall_s", vec![wall]);
        rec.put_f64("loop.totals0", checkpoint::flat_cons(&[self.totals0]));
        rec.put_f64("loop.vol0", self.vol0.clone());
        rec.put_u64("loop.order", self.order.iter().map(|&i| i as u64).collect());
        if let Some(st) = &self.steady {
            rec.put_f64("loop.residuals", vec![st.residual, st.initial_residual]);
        }
    }

    fn load(rec: &Record, time: &TimeSpec) -> Result<Self, String> {
        let dim = rec.u64("loop.dimension")?;
        if dim != D as u64 {
            return Err(format!("written for {dim}D particles, this run is {D}D"));
        }
        let counts = rec.u64s_len("loop.counts", 2)?;
        let range = rec.f64s_len("loop.range", 4)?;
        let dt_first = rec.f64s("loop.dt_first")?;
        let vol0 = rec.f64s("loop.vol0")?.to_vec();
        let order: Vec<usize> = rec
            .u64s("loop.order")?
            .iter()
            .map(|&i| i as usize)
            .collect();
        if order.iter().any(|&i| i >= vol0.len()) {
            return Err("loop.order names a particle that does not exist".into());
        }
        let steady = match (&time.steady, rec.f64s_len("loop.residuals", 2)) {
            (None, _) => None,
            (Some(_), Ok(r)) => Some(SteadyInfo {
                residual: r[0],
                initial_residual: r[1],
                ..Default::default()
            }),
            (Some(_), Err(e)) => return Err(format!("{e} (the scene is steady)")),
        };
        Ok(Self {
            totals0: checkpoint::cons::<D>(rec, "loop.totals0", 1)?[0],
            vol0,
            order,
            dt_first: dt_first.first().copied(),
            summary: RunSummary {
                particles: counts[0] as usize,
                ghosts: counts[1] as usize,
                steps: rec.u64("loop.step")?,
                dt_min: range[0],
                dt_max: range[1],
                min_rho: range[2],
                min_p: range[3],
                ..Default::default()
            },
            t: rec.f64("loop.t")?,
            steady,
            wall_before: rec.f64("loop.wall_s")?,
        })
    }
}

/// Runs `scheme` from `y` under the stopping rule `time` with the gas `gas`
/// (for the steady residual's entropy): SSP-RK3 steps of the scheme's stable
/// size, the last one landing on `t_end`. `observe` sees every accepted step;
/// its error ends the run with that error (e.g. a log that cannot be written).
pub fn integrate<const D: usize, S: Scheme<D>>(
    scheme: &mut S,
    y: S::State,
    gas: &IdealGas,
    time: &TimeSpec,
    observe: &mut dyn FnMut(&StepReport) -> Result<(), String>,
) -> Result<RunResult<D>, String> {
    let mut none = |_: Record| Ok(());
    match integrate_with(scheme, y, gas, time, observe, Checkpointing::off(&mut none))? {
        Outcome::Finished(r) => Ok(*r),
        Outcome::Stopped { step, .. } => Err(format!(
            "step {step}: stopped without a stop request (internal error)"
        )),
    }
}

/// Checkpoints of a run ([`integrate_with`]): where they go, how often, and
/// when to stop.
pub struct Checkpointing<'a> {
    /// Continue from this checkpoint instead of from the initial state (the
    /// caller makes sure it was written for the same scene and code).
    pub resume: Option<&'a Record>,
    /// Write a checkpoint when this much wall time has passed since the start
    /// or the last checkpoint (checked once per step; `None`: only on a stop).
    pub every: Option<Duration>,
    /// A stop request (set by a signal handler): at the end of the current
    /// step, write a checkpoint and return [`Outcome::Stopped`].
    pub stop: Option<&'a AtomicBool>,
    /// Stop as on a request after this many steps (for tests of the continuation).
    pub stop_after: Option<u64>,
    /// Receives every checkpoint (e.g. writes it to a file); its error ends
    /// the run with that error.
    pub write: &'a mut dyn FnMut(Record) -> Result<(), String>,
}

impl<'a> Checkpointing<'a> {
    /// No checkpoints, no stop requests.
    pub fn off(write: &'a mut dyn FnMut(Record) -> Result<(), String>) -> Self {
        Self {
            resume: None,
            every: None,
            stop: None,
            stop_after: None,
            write,
        }
    }
}

/// How [`integrate_with`] ended.
#[derive(Clone, Debug)]
pub enum Outcome<const D: usize> {
    /// The run ended by its own rule (final time, steady state, cap or failure).
    Finished(Box<RunResult<D>>),
    /// A stop was requested; the checkpoint of the end of step `step` (time
    /// `t`) was written.
    Stopped {
        /// Steps taken.
        step: u64,
        /// Time reached.
        t: f64,
    },
}

/// As [`integrate`], with checkpoints: continues from `ck.resume` if given,
/// writes a checkpoint through `ck.write` every `ck.every` of wall time, and
/// on a stop request writes one at the end of the current step and returns
/// [`Outcome::Stopped`]. A run continued from the checkpoint of step `n`
/// takes bitwise the steps the uninterrupted run takes after step `n`: its
/// particles and its summary's counts (steps, work, MOOD statistics, `dt`
/// range, residuals) are those of the uninterrupted run; only wall times
/// (`wall_s` adds up the pieces, `phases` do not count the interrupted
/// stages and include rebuilding caches) differ.
pub fn integrate_with<const D: usize, S: Scheme<D>>(
    scheme: &mut S,
    y: S::State,
    gas: &IdealGas,
    time: &TimeSpec,
    observe: &mut dyn FnMut(&StepReport) -> Result<(), String>,
    ck: Checkpointing<'_>,
) -> Result<Outcome<D>, String> {
    if time.steady.is_some() && !scheme.supports_steady() {
        return Err(
            "time.steady: this scheme runs transient problems only (no steady-state rule)".into(),
        );
    }
    let t_end = time.t_end;
    let start = Instant::now();
    let (mut loop_state, mut y) = start_or_resume(scheme, y, time, &ck)?;
    let mut last_checkpoint = start;
    let st = &mut loop_state;
    while st.t < t_end {
        let t = st.t;
        if st.summary.steps as usize >= time.max_steps {
            if let Some(s) = st.steady.as_mut() {
                s.hit_cap = true;
            } else {
                st.summary.hit_step_cap = true;
            }
            break;
        }
        let step = st.summary.steps + 1;
        // Step 1: the step size, landing exactly on t_end.
        let (dt, dt_cfl) = match step_size(scheme, &y, gas, time, st, step) {
            Ok(dts) => dts,
            Err(e) => {
                st.summary.failure = Some(e);
                break;
            }
        };
        // Step 2: the SSP-RK3 step and the end-of-step checks.
        let next = match ssp_rk3_step(scheme, &y, dt) {
            Ok(next) => next,
            Err((at, e)) => {
                st.summary.failure = Some(format!(
                    "step {step}, {at}, t = {t:.6e}, dt = {dt:.3e}: {e}"
                ));
                break;
            }
        };
        if let Err(e) = stall_check(time, gas, &scheme.particles(&next), &st.vol0, &st.order) {
            // The last accepted state stays `y`; the message describes the
            // rejected step's particles.
            st.summary.failure = Some(format!(
                "step {step}, end of step, t = {t:.6e}, dt = {dt:.3e}: {e}"
            ));
            break;
        }
        // Step 3: the steady-state residual and rule.
        let residual = match steady_check(scheme, &y, &next, gas, time, st, dt, dt_cfl) {
            Ok(r) => r,
            Err(e) => {
                st.summary.failure = Some(format!(
                    "step {step}, end of step, t = {t:.6e}, dt = {dt:.3e}: {e}"
                ));
                break;
            }
        };
        // Step 4: accept the step and record it.
        let t_step = st.t + dt;
        y = next;
        st.t = if dt == t_end - st.t { t_end } else { t_step };
        st.summary.steps += 1;
        st.summary.dt_min = st.summary.dt_min.min(dt);
        st.summary.dt_max = st.summary.dt_max.max(dt);
        let (r, pr) = scheme.min_states(&y);
        st.summary.min_rho = st.summary.min_rho.min(r);
        st.summary.min_p = st.summary.min_p.min(pr);
        observe(&StepReport {
            step,
            t: t_step,
            dt,
            t_end,
            residual,
        })?;
        if st.steady.is_some_and(|s| s.converged) {
            break;
        }
        // Step 5: a checkpoint when due or asked to stop. One clock read per
        // step, and only when checkpoints are timed.
        let stop = ck.stop.is_some_and(|f| f.load(Ordering::Relaxed))
            || ck.stop_after.is_some_and(|n| st.summary.steps >= n);
        let due = stop
            || ck
                .every
                .is_some_and(|every| last_checkpoint.elapsed() >= every);
        if due && st.t < t_end {
            let mut rec = Record::default();
            st.save(&mut rec, st.wall_before + start.elapsed().as_secs_f64());
            scheme
                .save(&y, &mut rec)
                .map_err(|e| format!("checkpoint: {e}"))?;
            (ck.write)(rec)?;
            if stop {
                return Ok(Outcome::Stopped {
                    step: st.summary.steps,
                    t: st.t,
                });
            }
            last_checkpoint = Instant::now();
        }
    }
    Ok(finish(scheme, &y, st, start))
}

/// The loop state and particles a run starts from: the initial state, or the
/// checkpoint `ck.resume`.
fn start_or_resume<const D: usize, S: Scheme<D>>(
    scheme: &mut S,
    y: S::State,
    time: &TimeSpec,
    ck: &Checkpointing<'_>,
) -> Result<(LoopState<D>, S::State), String> {
    let Some(rec) = ck.resume else {
        return Ok((LoopState::initial(scheme, &y, time), y));
    };
    let l = LoopState::<D>::load(rec, time).map_err(|e| format!("checkpoint: {e}"))?;
    let y = scheme
        .restore(rec)
        .map_err(|e| format!("checkpoint: {e}"))?;
    let n = scheme.particles(&y).len();
    if l.vol0.len() != n {
        return Err(format!(
            "checkpoint: {} initial volumes for {n} particles",
            l.vol0.len()
        ));
    }
    Ok((l, y))
}

/// The step's size `dt` (shortened to land on `t_end`, with no sliver step
/// just before it) and the scheme's stable step `dt_cfl`; `Err`: the run's
/// failure (a scheme error, a non-finite step, or a collapse below
/// `time.dt_floor` of the first step's).
fn step_size<const D: usize, S: Scheme<D>>(
    scheme: &mut S,
    y: &S::State,
    gas: &IdealGas,
    time: &TimeSpec,
    st: &mut LoopState<D>,
    step: u64,
) -> Result<(f64, f64), String> {
    let t = st.t;
    let t_end = time.t_end;
    let dt = scheme
        .time_step(y)
        .map_err(|e| format!("step {step}, stage 1, t = {t:.6e}: {e}"))?;
    if !(dt.is_finite() && dt > 0.0) {
        return Err(format!(
            "step {step}: t = {t:.6e}: time step is {dt:e} (non-finite or non-positive)"
        ));
    }
    let dt0 = *st.dt_first.get_or_insert(dt);
    if dt < time.dt_floor * dt0 {
        let p = scheme.particles(y);
        let who = step_limiter(gas, &p)
            .map(|i| {
                format!(
                    "; the step is limited by {}",
                    describe(gas, &p, i, Some(st.vol0[i]))
                )
            })
            .unwrap_or_default();
        return Err(format!(
            "step {step}, t = {t:.6e}: time step collapsed: dt = {dt:.3e} fell below time.dt_floor = {:e} of the first step's {dt0:.3e}{who}",
            time.dt_floor
        ));
    }
    if st.t + dt >= t_end || st.t + 1.000001 * dt >= t_end {
        return Ok((t_end - st.t, dt));
    }
    Ok((dt, dt))
}

/// Steady runs: the residual of the step from `y` to `next` (the largest
/// relative rate of change of the rule's variable over the fluid particles),
/// and whether it meets `time.steady` (`st.steady` updated); `Err`: the
/// residual diverges. `None` for transient runs.
#[allow(clippy::too_many_arguments)]
fn steady_check<const D: usize, S: Scheme<D>>(
    scheme: &S,
    y: &S::State,
    next: &S::State,
    gas: &IdealGas,
    time: &TimeSpec,
    st: &mut LoopState<D>,
    dt: f64,
    dt_cfl: f64,
) -> Result<Option<f64>, String> {
    let (Some(s), Some(rule)) = (st.steady.as_mut(), time.steady.as_ref()) else {
        return Ok(None);
    };
    let (p0, p1) = (scheme.particles(y), scheme.particles(next));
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
    if st.summary.steps == 0 {
        s.initial_residual = res;
    }
    let threshold = if rule.relative {
        rule.tol * s.initial_residual
    } else {
        rule.tol
    };
    if st.summary.steps as usize >= rule.min_steps {
        if rule.diverge > 0.0 && res > rule.diverge * s.initial_residual {
            return Err(format!(
                "steady state diverging: the residual {res:.3e} exceeds time.steady.diverge = {:e} times the first step's {:.3e}",
                rule.diverge, s.initial_residual
            ));
        }
        if res < threshold {
            s.converged = true;
        } else if dt == dt_cfl && res * dt < rule.floor_ulps * f64::EPSILON {
            // (Not on a step shortened to land on the time cap,
            // whose small dt says nothing about round-off.)
            s.converged = true;
            s.at_floor = true;
        }
    }
    Ok(Some(res))
}

/// The run's result at the end of the loop: the final particles and the
/// summary with the scheme's counters.
fn finish<const D: usize, S: Scheme<D>>(
    scheme: &S,
    y: &S::State,
    st: &mut LoopState<D>,
    start: Instant,
) -> Outcome<D> {
    if let Some(s) = st.steady.as_mut() {
        if !s.converged && st.summary.failure.is_none() {
            s.hit_cap = true;
        }
    }
    st.summary.wall_s = st.wall_before + start.elapsed().as_secs_f64();
    st.summary.t_final = st.t;
    if st.summary.steps == 0 {
        st.summary.dt_min = 0.0;
    }
    let particles = scheme.particles(y).into_owned();
    st.summary.work = scheme.work();
    st.summary.neighbour_evaluations = st.summary.work.neighbour_evaluations();
    st.summary.phases = scheme.phases();
    st.summary.drift = Drift::between(&st.totals0, &particles.totals());
    st.summary.mood = scheme.mood_stats();
    st.summary.transport = scheme.transport();
    st.summary.moment_fit = scheme.moment_fit();
    st.summary.steady = st.steady;
    Outcome::Finished(Box::new(RunResult {
        particles,
        summary: std::mem::take(&mut st.summary),
    }))
}

#[cfg(test)]
mod tests {
    //! The stall guards of [`TimeSpec`] on a toy scheme whose rates are
    //! constant, so SSP-RK3 integrates them exactly and the time at which each
    //! guard must fire is known in closed form.
    use super::*;
    use crate::solver::physics::Vect;

    /// Three particles of unit volume at rest states; `vel` moves them at
    /// constant speeds, `dvol` changes the volumes at constant rates, and the
    /// step is `dt0 · shrink^(n − 1)` at step `n`.
    struct Toy {
        vel: [f64; 3],
        dvol: [f64; 3],
        dt0: f64,
        shrink: f64,
        steps: i32,
    }

    fn initial() -> Particles<1> {
        Particles {
            pos: [0.0, 1.0, 2.0].iter().map(|&x| Vect::<1>::new(x)).collect(),
            vol: vec![1.0; 3],
            q: vec![
                Cons {
                    rho: 1.0,
                    mom: Vect::<1>::zeros(),
                    energy: 2.5,
                };
                3
            ],
            fixed: vec![false; 3],
        }
    }

    impl Scheme<1> for Toy {
        type State = Particles<1>;
        fn time_step(&mut self, _y: &Particles<1>) -> Result<f64, String> {
            self.steps += 1;
            Ok(self.dt0 * self.shrink.powi(self.steps - 1))
        }
        fn stage(&mut self, _k: usize, y: &Particles<1>, dt: f64) -> Result<Particles<1>, String> {
            let mut out = y.clone();
            for i in 0..3 {
                out.pos[i][0] += self.vel[i] * dt;
                out.vol[i] += self.dvol[i] * dt;
            }
            Ok(out)
        }
        fn combine(&self, a: f64, x: &Particles<1>, b: f64, y: Particles<1>) -> Particles<1> {
            let mut out = y;
            for i in 0..3 {
                out.pos[i] = x.pos[i] * a + out.pos[i] * b;
                out.vol[i] = a * x.vol[i] + b * out.vol[i];
                out.q[i] = x.q[i] * a + out.q[i] * b;
            }
            out
        }
        fn particles<'a>(&self, y: &'a Particles<1>) -> Cow<'a, Particles<1>> {
            Cow::Borrowed(y)
        }
        fn min_states(&self, _y: &Particles<1>) -> (f64, f64) {
            (1.0, 1.0)
        }
        fn counts(&self, _y: &Particles<1>) -> (usize, usize) {
            (3, 0)
        }
        fn work(&self) -> Work {
            Work::default()
        }
    }

    fn toy() -> Toy {
        Toy {
            vel: [0.0; 3],
            dvol: [0.0; 3],
            dt0: 0.01,
            shrink: 1.0,
            steps: 0,
        }
    }

    fn go(mut s: Toy, time: &TimeSpec) -> RunResult<1> {
        integrate(&mut s, initial(), &IdealGas::default(), time, &mut |_| {
            Ok(())
        })
        .unwrap()
    }

    #[test]
    fn defaults_are_kept_out_of_the_stored_time_table() {
        let t: TimeSpec = serde_json::from_str(r#"{"t_end": 1.0}"#).unwrap();
        assert_eq!(t, TimeSpec::until(1.0));
        assert_eq!(
            serde_json::to_string(&t).unwrap(),
            r#"{"t_end":1.0,"steady":null,"max_steps":10000000}"#
        );
        let t: TimeSpec =
            serde_json::from_str(r#"{"t_end": 1.0, "dt_floor": 0, "order_check": false}"#).unwrap();
        assert_eq!((t.dt_floor, t.order_check), (0.0, false));
        for (field, bad) in [("dt_floor", 1.0), ("volume_floor", -1e-3)] {
            let mut t = TimeSpec::until(1.0);
            if field == "dt_floor" {
                t.dt_floor = bad;
            } else {
                t.volume_floor = bad;
            }
            let e = t.validate().unwrap_err();
            assert!(
                e.starts_with(&format!("time.{field}: must be in [0, 1)")),
                "{e}"
            );
        }
    }

    #[test]
    fn a_collapsing_time_step_is_a_named_failure() {
        // dt_n = 0.01 · 0.5^(n−1): the steps sum to 0.02, so t_end = 1 is never
        // reached (a true stall). 0.5^(n−1) < 1e−4 first at n = 15.
        let s = Toy {
            shrink: 0.5,
            ..toy()
        };
        let r = go(s, &TimeSpec::until(1.0));
        let f = r.summary.failure.expect("the stall must fail");
        assert!(
            f.starts_with("step 15, t = ") && f.contains("time step collapsed"),
            "{f}"
        );
        assert!(f.contains("limited by particle"), "{f}");
        assert_eq!(r.summary.steps, 14);
        // Switched off, the same run crawls to its step cap.
        let s = Toy {
            shrink: 0.5,
            ..toy()
        };
        let r = go(
            s,
            &TimeSpec {
                dt_floor: 0.0,
                max_steps: 40,
                ..TimeSpec::until(1.0)
            },
        );
        assert!(r.summary.failure.is_none() && r.summary.hit_step_cap);
        // A step that shrinks by less than the floor runs to the end.
        let s = Toy {
            shrink: 0.999,
            ..toy()
        };
        let r = go(s, &TimeSpec::until(0.5));
        assert!(r.summary.failure.is_none(), "{:?}", r.summary.failure);
        assert_eq!(r.summary.t_final, 0.5);
    }

    #[test]
    fn a_collapsing_volume_is_a_named_failure() {
        // V_1 = 1 − t (exact under SSP-RK3): below 1e−3 after t = 0.999, i.e. at
        // step 100 of dt = 0.01 (t = 1.0 − round-off: V ≈ 0).
        let mk = || Toy {
            dvol: [0.0, -1.0, 0.0],
            ..toy()
        };
        let r = go(mk(), &TimeSpec::until(0.995));
        assert!(r.summary.failure.is_none(), "{:?}", r.summary.failure);
        let r = go(mk(), &TimeSpec::until(2.0));
        let f = r.summary.failure.expect("the collapse must fail");
        assert!(
            f.starts_with("step 100, end of step") && f.contains("particle 1 at [1.0]"),
            "{f}"
        );
        assert!(f.contains("time.volume_floor"), "{f}");
        // The particles kept are the last accepted ones (step 99).
        assert_eq!(r.summary.steps, 99);
        assert!((r.particles.vol[1] - 0.01).abs() < 1e-12);
        // A higher floor fires earlier: V = 0.51 after step 49, 0.50 after 50.
        let r = go(
            mk(),
            &TimeSpec {
                volume_floor: 0.505,
                ..TimeSpec::until(2.0)
            },
        );
        assert!(r.summary.failure.unwrap().starts_with("step 50,"));
    }

    #[test]
    fn particles_that_change_order_are_a_named_failure() {
        // Particles 1 and 2 (at 1 and 2) approach at relative speed 2 and meet
        // at t = 0.5: step 50 of dt = 0.01 ends with them at the same point
        // (up to round-off), which already counts as a change of order, or
        // step 51 past it.
        let mk = || Toy {
            vel: [0.0, 1.0, -1.0],
            ..toy()
        };
        let r = go(mk(), &TimeSpec::until(0.45));
        assert!(r.summary.failure.is_none(), "{:?}", r.summary.failure);
        let r = go(mk(), &TimeSpec::until(1.0));
        let f = r.summary.failure.expect("the crossing must fail");
        assert!(f.contains("particles 1 and 2 changed order"), "{f}");
        let step = r.summary.steps + 1;
        assert!(step == 50 || step == 51, "{f}");
        assert!(r.particles.pos[1][0] < r.particles.pos[2][0]);
        // Switched off, the run ends with the particles crossed.
        let r = go(
            mk(),
            &TimeSpec {
                order_check: false,
                ..TimeSpec::until(1.0)
            },
        );
        assert!(r.summary.failure.is_none());
        assert!(r.particles.pos[1][0] > r.particles.pos[2][0]);
    }
}
