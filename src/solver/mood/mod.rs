//! A posteriori Multidimensional Optimal Order Detection (paper §3, SCHEME.md §4).
//!
//! MOOD is a pass over a stage's forward-Euler candidate: every particle starts at
//! its highest usable degree (the PPD map), the detector chain
//! PAD → (region) → DMP → plateau marks the particles whose candidate is not
//! acceptable, their degree is lowered along the cascade, only the fluxes touching
//! them and the candidates those fluxes change are recomputed, and the chain runs
//! again on the changed candidates. Degree 0 (Vila's first-order scheme, the
//! parachute) is always accepted by the detectors, so the loop ends; a parachute
//! candidate that is still not physically admissible is a run failure, reported,
//! never hidden.

use crate::solver::checkpoint::{self, Record};
use crate::solver::exec;
use crate::solver::mood::detectors::{Candidate, MoodLoop, MoodStats, Outcome, admissible};
use crate::solver::particles::{Lap, Motion, Particles, Phases, Work};
use crate::solver::physics::{IdealGas, Prim, Vect};
use crate::solver::settings::SchemeParams;
use crate::solver::sph_ale::{SphAle, StageStart};
use crate::solver::time::Scheme;
use rayon::prelude::*;
use std::borrow::Cow;
use std::sync::Arc;

pub mod detectors;
pub mod smooth;

/// A parachute candidate that is not physically admissible.
#[derive(Clone, Debug, PartialEq)]
pub struct StageFailure {
    /// Particle index.
    pub particle: usize,
    /// Degree of the particle's update when it failed (0: the parachute itself).
    pub degree: usize,
    /// Its position at the stage start.
    pub position: Vec<f64>,
    /// Candidate density, pressure and volume.
    pub rho: f64,
    /// Candidate pressure.
    pub p: f64,
    /// Candidate volume.
    pub vol: f64,
    /// MOOD was on (a failure at degree > 0 is then a candidate the bounded loop
    /// kept unexamined).
    pub mood: bool,
}

impl std::fmt::Display for StageFailure {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "particle {} at {:?}: inadmissible state {} (rho = {:e}, p = {:e}, V = {:e})",
            self.particle,
            self.position,
            if self.degree == 0 {
                "with the first-order (parachute) scheme".to_string()
            } else {
                format!(
                    "at degree {} ({})",
                    self.degree,
                    if self.mood {
                        "a candidate the bounded MOOD loop kept unexamined"
                    } else {
                        "MOOD off"
                    }
                )
            },
            self.rho,
            self.p,
            self.vol
        )
    }
}

/// One forward-Euler stage `Y* = Y + dt L(Y)` with the MOOD loop (SCHEME.md §4):
/// returns the accepted candidate, or the failure of a parachute candidate.
pub fn forward_euler<const D: usize>(
    scheme: &mut SphAle<D>,
    p: &Particles<D>,
    dt: f64,
    stats: &mut MoodStats,
) -> Result<Particles<D>, StageFailure> {
    let mut s = scheme.start_stage(p);
    let result = mood_loop(scheme, &mut s, p, dt, stats);
    scheme.end_stage(s);
    result
}

fn mood_loop<const D: usize>(
    scheme: &mut SphAle<D>,
    s: &mut StageStart<D>,
    p: &Particles<D>,
    dt: f64,
    stats: &mut MoodStats,
) -> Result<Particles<D>, StageFailure> {
    let n = p.len();
    let npairs = s.geom.pairs.pairs.len();
    let gas = scheme.gas;
    let dmax = scheme.params.degree;
    let use_mood = scheme.params.mood && dmax > 0;
    let mut ppd = scheme.initial_ppd(s);
    let mut flux = scheme.flux_buffer(npairs);
    scheme.compute_fluxes(s, p, &ppd, None, &mut flux);
    let mut clock = Lap::start();
    let mut fluid: Vec<usize> = Vec::with_capacity(n);
    fluid.extend((0..n).filter(|&i| !p.fixed[i]));
    let mut cand = p.clone();
    for &i in &fluid {
        cand.pos[i] = p.pos[i] + s.w[i] * dt;
        cand.vol[i] = p.vol[i] + s.dvol[i] * dt;
    }
    let rates = scheme.rates(s, &fluid, &flux);
    for (&i, r) in fluid.iter().zip(&rates) {
        cand.q[i] = p.q[i] + *r * dt;
    }
    scheme.phases.rates += clock.lap();
    let mut passes: u64 = 1;
    let mut check: Vec<usize> = fluid.clone();
    let lagrangian = scheme.motion == Motion::Lagrangian;
    let dmp_vars = scheme.params.effective_dmp_vars();
    let chain = scheme.params.effective_chain();
    while use_mood {
        let mut clock = Lap::start();
        let chain = &chain;
        let view = Candidate {
            gas: &gas,
            start_u: &s.u,
            start_pos: &p.pos,
            cand: &cand,
            dmp_start: &s.geom.dmp_start,
            dmp: &s.geom.dmp,
            lagrangian,
            dmp_vars: &dmp_vars,
            plateau_eps: scheme.params.plateau_eps,
            shock_jump: scheme.params.shock_jump,
        };
        let examine = |&i: &usize| (ppd[i] > 0).then(|| (i, chain.examine(&view, i)));
        let rejected = |x: &(usize, Outcome)| x.1 != Outcome::Accepted;
        let outcomes: Vec<(usize, Outcome)> = if exec::parallel(check.len()) {
            check
                .par_iter()
                .filter_map(examine)
                .filter(rejected)
                .collect()
        } else {
            check.iter().filter_map(examine).filter(rejected).collect()
        };
        let mut failed = Vec::new();
        for (i, o) in outcomes {
            stats.count(o);
            match o {
                Outcome::Accepted | Outcome::Plateau | Outcome::Smooth => {}
                Outcome::Pad | Outcome::Dmp => {
                    // Schedule rule: a particle failing at detection round p
                    // (1-based) drops at least to the cascade's p-th lower
                    // degree, so after `cascade.len() − 1` rounds every failing
                    // particle is at the parachute.
                    let cascade = &scheme.cascade;
                    let floor = cascade[(passes as usize).min(cascade.len() - 1)];
                    ppd[i] = scheme.lower(ppd[i]).min(floor);
                    failed.push(i);
                }
                Outcome::Region | Outcome::Shock => {
                    ppd[i] = 0;
                    failed.push(i);
                }
            }
        }
        if failed.is_empty() {
            scheme.phases.mood += clock.lap();
            break;
        }
        passes += 1;
        debug_assert!(
            passes as usize <= 1 + n * dmax,
            "MOOD loop exceeded its bound: {passes} passes"
        );
        let mut dirty: Vec<usize> = failed
            .iter()
            .flat_map(|&i| s.geom.pairs.of(i).iter().copied())
            .collect();
        dirty.sort_unstable();
        dirty.dedup();
        scheme.phases.mood += clock.lap();
        scheme.compute_fluxes(s, p, &ppd, Some(&dirty), &mut flux);
        clock = Lap::start();
        let mut changed: Vec<usize> = dirty
            .iter()
            .flat_map(|&k| {
                let pr = s.geom.pairs.pairs[k];
                [pr.i, pr.j]
            })
            .filter(|&i| !p.fixed[i])
            .collect();
        changed.sort_unstable();
        changed.dedup();
        scheme.phases.mood += clock.lap();
        let rates = scheme.rates(s, &changed, &flux);
        for (&i, r) in changed.iter().zip(&rates) {
            cand.q[i] = p.q[i] + *r * dt;
        }
        scheme.phases.rates += clock.lap();
        check = match scheme.params.mood_loop {
            MoodLoop::Recheck => changed,
            MoodLoop::Bounded => {
                // Only the particles lowered at this pass are examined again;
                // with the schedule rule they are at cascade[passes − 1] or
                // lower, so pass len(cascade) examines only degree-0 particles.
                failed.sort_unstable();
                stats.unchecked += changed
                    .iter()
                    .filter(|&&i| ppd[i] > 0 && failed.binary_search(&i).is_err())
                    .count() as u64;
                debug_assert!(
                    passes as usize <= scheme.cascade.len(),
                    "bounded MOOD loop exceeded len(cascade) = {} passes: {passes}",
                    scheme.cascade.len()
                );
                failed
            }
        };
    }
    scheme.keep_flux_buffer(flux);
    stats.stages += 1;
    stats.passes_total += passes;
    stats.passes_max = stats.passes_max.max(passes);
    stats.capped_max = stats.capped_max.max(s.geom.capped as u64);
    stats.extended_max = stats.extended_max.max(s.geom.extended as u64);
    for &i in &fluid {
        stats.degree_counts[ppd[i].min(3)] += 1;
    }
    for &i in &fluid {
        if !admissible(&gas, &cand.q[i], cand.vol[i]) {
            let u = cand.q[i] * (1.0 / cand.vol[i]);
            return Err(StageFailure {
                particle: i,
                degree: ppd[i],
                position: p.pos[i].iter().copied().collect(),
                rho: u.rho,
                p: gas.pressure(&u),
                vol: cand.vol[i],
                mood: use_mood,
            });
        }
    }
    Ok(cand)
}

/// A time-dependent state of the fixed (ghost) particles, `(r_i, t) ↦ (ρ, u, p)`:
/// a boundary that holds an unsteady exact solution (the advected isentropic
/// vortex, docs/studies.md).
pub type GhostState<const D: usize> =
    Arc<dyn Fn(&Vect<D>, f64) -> Result<Prim<D>, String> + Send + Sync>;

/// SPH-ALE with its a posteriori MOOD pass on every stage: the scheme the time
/// loop ([`crate::solver::time::integrate`]) drives for `scheme.name = sph-ale`
/// (degree 0: Vila's base scheme, on which the pass is idle).
#[derive(Clone)]
pub struct SphAleMood<const D: usize> {
    /// The SPH-ALE operator.
    pub op: SphAle<D>,
    /// MOOD statistics of the stages so far.
    pub stats: MoodStats,
    /// State of the fixed particles at each stage's time, if they follow one.
    ghost: Option<GhostState<D>>,
    /// Time at the start of the current step, and the current step's size.
    t: f64,
    dt: f64,
}

impl<const D: usize> std::fmt::Debug for SphAleMood<D> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("SphAleMood")
            .field("op", &self.op)
            .field("stats", &self.stats)
            .field("ghost", &self.ghost.as_ref().map(|_| "time-dependent"))
            .field("t", &self.t)
            .finish()
    }
}

impl<const D: usize> SphAleMood<D> {
    /// The scheme with validated settings for particles that move as `motion`.
    pub fn new(gas: IdealGas, params: SchemeParams, motion: Motion) -> Result<Self, String> {
        Ok(Self {
            op: SphAle::new(gas, params, motion)?,
            stats: MoodStats::default(),
            ghost: None,
            t: 0.0,
            dt: 0.0,
        })
    }

    /// The same scheme with the fixed particles set to `ghost(r_i, t_s)` before
    /// each stage, `t_s` the stage's time in SSP-RK3 (`tⁿ`, `tⁿ + Δt`,
    /// `tⁿ + Δt/2` for stages 1–3, SCHEME.md §2); the run starts at `t = 0`.
    pub fn with_ghost_state(mut self, ghost: GhostState<D>) -> Self {
        self.ghost = Some(ghost);
        self
    }

    /// `y` with its fixed particles at the ghost state of time `t` (volumes kept).
    fn ghosts_at(
        &self,
        y: &Particles<D>,
        t: f64,
        g: &GhostState<D>,
    ) -> Result<Particles<D>, String> {
        let mut out = y.clone();
        for i in (0..out.len()).filter(|&i| out.fixed[i]) {
            let w =
                g(&out.pos[i], t).map_err(|e| format!("ghost particle {i} at t = {t:e}: {e}"))?;
            out.q[i] = self.op.gas.to_cons(&w) * out.vol[i];
        }
        Ok(out)
    }
}

impl<const D: usize> Scheme<D> for SphAleMood<D> {
    type State = Particles<D>;

    fn time_step(&mut self, y: &Particles<D>) -> Result<f64, String> {
        let mut clock = Lap::start();
        let dt = self.op.time_step(y);
        self.op.phases.time_step += clock.lap();
        Ok(dt)
    }

    fn stage(&mut self, stage: usize, y: &Particles<D>, dt: f64) -> Result<Particles<D>, String> {
        if stage == 1 {
            self.dt = dt;
            self.op.start_step();
        }
        let Some(g) = self.ghost.clone() else {
            return forward_euler(&mut self.op, y, dt, &mut self.stats).map_err(|e| e.to_string());
        };
        // Shu–Osher SSP-RK3 evaluates L at Y0 (tⁿ), Y1 (tⁿ + Δt) and Y2 (tⁿ + Δt/2).
        let ts = self.t
            + match stage {
                1 => 0.0,
                2 => dt,
                _ => 0.5 * dt,
            };
        let y = self.ghosts_at(y, ts, &g)?;
        forward_euler(&mut self.op, &y, dt, &mut self.stats).map_err(|e| e.to_string())
    }

    fn end_step(&mut self, y: Particles<D>) -> Result<Particles<D>, String> {
        self.t += self.dt;
        Ok(y)
    }

    /// `a·X + b·Y` on `(V_i U_i, V_i, r_i)` of the non-fixed particles.
    fn combine(&self, a: f64, x: &Particles<D>, b: f64, y: Particles<D>) -> Particles<D> {
        let mut out = y;
        for i in 0..out.len() {
            if out.fixed[i] {
                out.pos[i] = x.pos[i];
                out.vol[i] = x.vol[i];
                out.q[i] = x.q[i];
            } else {
                out.pos[i] = x.pos[i] * a + out.pos[i] * b;
                out.vol[i] = a * x.vol[i] + b * out.vol[i];
                out.q[i] = x.q[i] * a + out.q[i] * b;
            }
        }
        out
    }

    fn particles<'a>(&self, y: &'a Particles<D>) -> Cow<'a, Particles<D>> {
        Cow::Borrowed(y)
    }

    fn min_states(&self, y: &Particles<D>) -> (f64, f64) {
        let gas = self.op.gas;
        let mut r = f64::INFINITY;
        let mut pr = f64::INFINITY;
        for i in 0..y.len() {
            if !y.fixed[i] {
                let u = y.u(i);
                r = r.min(u.rho);
                pr = pr.min(gas.pressure(&u));
            }
        }
        (r, pr)
    }

    fn counts(&self, y: &Particles<D>) -> (usize, usize) {
        let fixed = y.fixed.iter().filter(|f| **f).count();
        (y.len() - fixed, fixed)
    }

    fn work(&self) -> Work {
        self.op.work
    }

    fn phases(&self) -> Phases {
        self.op.phases
    }

    fn mood_stats(&self) -> MoodStats {
        self.stats.clone()
    }

    /// The particles, work counters, MOOD statistics, phase timers and (fixed
    /// particles) the geometry cache ([`SphAle::save_cache`]).
    fn save(&self, y: &Particles<D>, rec: &mut Record) -> Result<(), String> {
        rec.put_text("scheme.name", "sph-ale");
        checkpoint::put_particles(rec, "scheme.particles", y);
        checkpoint::put_work(rec, "scheme.work", &self.op.work);
        rec.put_json("scheme.mood", &self.stats)?;
        rec.put_json("scheme.phases", &self.op.phases)?;
        self.op.save_cache(rec);
        Ok(())
    }

    fn restore(&mut self, rec: &Record) -> Result<Particles<D>, String> {
        let name = rec.text("scheme.name")?;
        if name != "sph-ale" {
            return Err(format!("written by scheme `{name}`, this run is sph-ale"));
        }
        let p = checkpoint::particles::<D>(rec, "scheme.particles")?;
        self.op.phases = rec.json("scheme.phases")?;
        self.op.restore_cache(rec, &p)?;
        self.op.work = checkpoint::work(rec, "scheme.work")?;
        self.stats = rec.json("scheme.mood")?;
        Ok(p)
    }
}
