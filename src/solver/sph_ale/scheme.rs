//! The SPH-ALE scheme as the time loop sees it ([`Scheme`], SCHEME.md §2):
//! the operator with its a posteriori MOOD pass on every stage
//! ([`crate::solver::mood::forward_euler`], over the operator's
//! [`Operator`] implementation here), the time-dependent ghost states of the
//! fixed particles and the checkpoint record of a run.

use super::{SphAle, StageStart};
use crate::solver::checkpoint::{self, Record};
use crate::solver::exec::Exec;
use crate::solver::mood::{MoodParams, Operator, StageView, forward_euler};
use crate::solver::particles::{Lap, MoodStats, Motion, Particles, Phases, Transport, Work};
use crate::solver::physics::{Cons, IdealGas, Prim, Vect};
use crate::solver::settings::{Fallback, SchemeParams};
use crate::solver::time::Scheme;
use std::borrow::Cow;
use std::sync::Arc;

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

    /// The same scheme with its loops run in the execution context `exec`
    /// (the harness's pool and parallel threshold; results do not depend on it).
    pub fn with_exec(mut self, exec: Exec) -> Self {
        self.op = self.op.with_exec(exec);
        self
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

    fn transport(&self) -> Option<Transport> {
        (self.op.motion == Motion::Lagrangian && self.op.params.shift > 0.0)
            .then_some(self.op.transport)
    }

    fn moment_fit(&self) -> Option<crate::solver::divergence::MomentFit> {
        self.op
            .params
            .effective_divergence(self.op.motion == Motion::Lagrangian, D)
            .fits_moments()
            .then_some(self.op.moment_fit)
    }

    /// The particles, work counters, MOOD statistics, phase timers and (fixed
    /// particles) the geometry cache ([`SphAle::save_cache`]).
    fn save(&self, y: &Particles<D>, rec: &mut Record) -> Result<(), String> {
        rec.put_text("scheme.name", "sph-ale");
        checkpoint::put_particles(rec, "scheme.particles", y);
        checkpoint::put_work(rec, "scheme.work", &self.op.work);
        rec.put_json("scheme.mood", &self.stats)?;
        rec.put_json("scheme.phases", &self.op.phases)?;
        if let Some(t) = self.transport() {
            rec.put_json("scheme.transport", &t)?;
        }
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
        if self.transport().is_some() {
            self.op.transport = rec.json("scheme.transport")?;
        }
        Ok(p)
    }
}

/// The MOOD pass's view of the SPH-ALE operator (paper §3 over eq. 3).
impl<const D: usize> Operator<D> for SphAle<D> {
    type Stage = StageStart<D>;

    fn gas(&self) -> IdealGas {
        self.gas
    }

    fn mood_params(&self) -> MoodParams {
        let prm = &self.params;
        let tuning = prm.effective_tuning();
        MoodParams {
            enabled: prm.mood && prm.degree > 0,
            degree: prm.degree,
            cascade: self.cascade.clone(),
            chain: prm.effective_chain(),
            dmp_vars: prm.effective_dmp_vars(),
            plateau_eps: prm.plateau_eps,
            plateau_rel: tuning.plateau_rel,
            shock_jump: prm.shock_jump,
            dmp_relax: tuning.dmp_relax,
            dmp_floor: tuning.dmp_floor,
            shock_smooth: prm.shock_smooth,
            shock_ducros: tuning.shock_ducros,
            relax_rotation: tuning.relax_rotation,
            mood_loop: prm.mood_loop,
            limited: prm.effective_fallback() == Fallback::Limited,
            lagrangian: self.motion == Motion::Lagrangian,
            region_frame: prm.effective_region_frame(D),
        }
    }

    fn start_stage(&mut self, p: &Particles<D>) -> StageStart<D> {
        SphAle::start_stage(self, p)
    }

    fn end_stage(&mut self, s: StageStart<D>) {
        SphAle::end_stage(self, s)
    }

    fn view<'a>(&self, s: &'a StageStart<D>) -> StageView<'a, D> {
        StageView {
            u: &s.u,
            w: &s.w,
            dvol: &s.dvol,
            pairs: &s.geom.pairs,
            dmp_start: &s.geom.dmp_start,
            dmp: &s.geom.dmp,
            cap: &s.geom.cap,
            capped: s.geom.capped,
            extended: s.geom.extended,
        }
    }

    fn flux_buffer(&mut self, npairs: usize) -> Vec<Cons<D>> {
        SphAle::flux_buffer(self, npairs)
    }

    fn keep_flux_buffer(&mut self, flux: Vec<Cons<D>>) {
        SphAle::keep_flux_buffer(self, flux)
    }

    fn compute_fluxes(
        &mut self,
        s: &mut StageStart<D>,
        p: &Particles<D>,
        ppd: &[usize],
        lim: &[bool],
        pairs: Option<&[usize]>,
        flux: &mut [Cons<D>],
    ) {
        SphAle::compute_fluxes(self, s, p, ppd, lim, pairs, flux)
    }

    fn rates(&self, s: &StageStart<D>, particles: &[usize], flux: &[Cons<D>]) -> Vec<Cons<D>> {
        SphAle::rates(self, s, particles, flux)
    }

    fn phases_mut(&mut self) -> &mut Phases {
        &mut self.phases
    }

    fn exec(&self) -> &Exec {
        SphAle::exec(self)
    }
}
