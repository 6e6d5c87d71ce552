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
//!
//! The pass runs over any operator that implements [`Operator`] (what MOOD
//! needs of it: a stage's geometry and velocities, the fluxes of a set of pairs
//! at given degrees, the rates of a set of particles); the SPH-ALE operator
//! implements it in `crate::solver::sph_ale`. This folder imports nothing above
//! it: its settings come as a [`MoodParams`] the operator builds.

use crate::solver::exec::Exec;
use crate::solver::mood::detectors::{
    Candidate, DetectorChain, DmpVar, MoodLoop, MoodStats, Outcome, RegionFrame, admissible,
};
use crate::solver::neighbors::PairList;
use crate::solver::particles::{Lap, Particles, Phases};
use crate::solver::physics::{Cons, IdealGas, Vect};
use rayon::prelude::*;

pub mod detectors;
pub mod smooth;

/// A parachute candidate that is not physically admissible.
#[derive(Clone, Debug, PartialEq)]
pub struct StageFailure {
    /// Particle index.
    pub particle: usize,
    /// Degree of the particle's update when it failed (0: the parachute itself).
    pub degree: usize,
    /// The update was the limited level's (`degree` 1; `scheme.fallback`).
    pub limited: bool,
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
            } else if self.limited {
                "at the slope-limited linear level".to_string()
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

/// What the MOOD pass reads of the scheme's settings (`scheme.mood`,
/// `scheme.degree`, `scheme.cascade`, `scheme.detectors`, `scheme.dmp_vars`,
/// `scheme.plateau_eps`, `scheme.plateau_rel`, `scheme.shock_jump`, `scheme.dmp_relax`,
/// `scheme.dmp_floor`, `scheme.shock_smooth`, `scheme.shock_ducros`, `scheme.relax_rotation`,
/// `scheme.mood_loop`), resolved by
/// the operator (presets applied).
#[derive(Clone, Debug, PartialEq)]
pub struct MoodParams {
    /// The pass runs (`scheme.mood` and `d_max > 0`); off, the first candidate stands.
    pub enabled: bool,
    /// Highest degree `d_max` (bounds the number of passes).
    pub degree: usize,
    /// The degree cascade, strictly decreasing, ending at 0.
    pub cascade: Vec<usize>,
    /// The detector chain.
    pub chain: DetectorChain,
    /// Variables of the DMP.
    pub dmp_vars: Vec<DmpVar>,
    /// Plateau threshold ε_P.
    pub plateau_eps: f64,
    /// Relative plateau threshold ε_R (`scheme.plateau_rel`; 0: the paper's test).
    pub plateau_rel: f64,
    /// Relative pressure jump κ of the shock sensor.
    pub shock_jump: f64,
    /// Relative relaxation ε_r of the DMP range (`scheme.dmp_relax`).
    pub dmp_relax: f64,
    /// Absolute-scale floor ε_a of the DMP relaxation (`scheme.dmp_floor`).
    pub dmp_floor: f64,
    /// The shock sensor spares smooth stage-start pressure (`scheme.shock_smooth`).
    pub shock_smooth: bool,
    /// Compression gate θ_c of the shock sensor (`scheme.shock_ducros`; 0: off).
    pub shock_ducros: f64,
    /// Rotation gate φ_c of the DMP relaxation (`scheme.relax_rotation`; 0: off).
    pub relax_rotation: f64,
    /// Which candidates are examined again after a pass.
    pub mood_loop: MoodLoop,
    /// The slope-limited linear level sits between degree 1 and the parachute
    /// (`scheme.fallback = "limited"`).
    pub limited: bool,
    /// Particles move (the region detector applies).
    pub lagrangian: bool,
    /// The positions the region detector spans its region with.
    pub region_frame: RegionFrame,
}

impl MoodParams {
    /// The next lower degree of the cascade below `d` (0 if none).
    pub fn lower(&self, d: usize) -> usize {
        self.cascade.iter().copied().find(|&c| c < d).unwrap_or(0)
    }
}

/// What an operator's stage shows the MOOD pass: the stage-start data the
/// candidate and the detectors read.
pub struct StageView<'a, const D: usize> {
    /// Stage-start states per unit volume `U_i`.
    pub u: &'a [Cons<D>],
    /// Particle velocities `w_i`.
    pub w: &'a [Vect<D>],
    /// `dV_i/dt`.
    pub dvol: &'a [f64],
    /// The interacting pairs (the flux of pair `k` is `flux[k]`).
    pub pairs: &'a PairList,
    /// DMP neighbour sets 𝒱_i (CSR offsets into `dmp`; empty when none).
    pub dmp_start: &'a [usize],
    /// DMP set members.
    pub dmp: &'a [usize],
    /// Highest degree each particle's stencil supports (the initial degree map).
    pub cap: &'a [usize],
    /// Particles whose fit was capped below `d_max`.
    pub capped: usize,
    /// Particles whose stencil was widened.
    pub extended: usize,
}

/// What the MOOD pass needs of a stage operator `L` (paper eq. 3): the stage
/// start, the fluxes of a set of pairs at given particle degrees (the face
/// degree of pair `ij` is `min(PPD_i, PPD_j)`), and the rates
/// `d(V_i U_i)/dt` of a set of particles from those fluxes.
pub trait Operator<const D: usize> {
    /// The operator's per-stage data.
    type Stage;
    /// Gas law.
    fn gas(&self) -> IdealGas;
    /// The pass's settings.
    fn mood_params(&self) -> MoodParams;
    /// Starts a stage at the particles `p`.
    fn start_stage(&mut self, p: &Particles<D>) -> Self::Stage;
    /// Ends a stage (the operator may keep its buffers).
    fn end_stage(&mut self, s: Self::Stage);
    /// The stage-start data MOOD reads.
    fn view<'a>(&self, s: &'a Self::Stage) -> StageView<'a, D>;
    /// A flux buffer of `npairs` entries; given back with [`Operator::keep_flux_buffer`].
    fn flux_buffer(&mut self, npairs: usize) -> Vec<Cons<D>>;
    /// Keeps a stage's flux buffer for the next stage.
    fn keep_flux_buffer(&mut self, flux: Vec<Cons<D>>);
    /// Fluxes of the listed pairs (`None`: all) at the degrees `ppd`; a
    /// particle with `lim[i]` (degree 1) is at the slope-limited linear level,
    /// which ranks between degree 0 and 1, so a pair with either end limited
    /// reconstructs both its faces with limited slopes. `lim` is empty when no
    /// particle is limited.
    fn compute_fluxes(
        &mut self,
        s: &mut Self::Stage,
        p: &Particles<D>,
        ppd: &[usize],
        lim: &[bool],
        pairs: Option<&[usize]>,
        flux: &mut [Cons<D>],
    );
    /// `d(V_i U_i)/dt` of the listed particles from the pair fluxes.
    fn rates(&self, s: &Self::Stage, particles: &[usize], flux: &[Cons<D>]) -> Vec<Cons<D>>;
    /// The operator's phase timers (MOOD adds its own time and the rates').
    fn phases_mut(&mut self) -> &mut Phases;
    /// The execution context the pass runs its detector loop on.
    fn exec(&self) -> &Exec;
}

/// One forward-Euler stage `Y* = Y + dt L(Y)` with the MOOD loop (SCHEME.md §4):
/// returns the accepted candidate, or the failure of a parachute candidate.
pub fn forward_euler<const D: usize, O: Operator<D>>(
    op: &mut O,
    p: &Particles<D>,
    dt: f64,
    stats: &mut MoodStats,
) -> Result<Particles<D>, StageFailure> {
    let mut s = op.start_stage(p);
    let result = mood_loop(op, &mut s, p, dt, stats);
    op.end_stage(s);
    result
}

/// Is particle `i` at the limited level (`lim` empty: no particle is)?
#[inline]
fn at_limited(lim: &[bool], i: usize) -> bool {
    lim.get(i).copied().unwrap_or(false)
}

/// The state of one stage's MOOD loop.
struct Pass<const D: usize> {
    params: MoodParams,
    gas: IdealGas,
    /// Degree of each particle (PPD map).
    ppd: Vec<usize>,
    /// Particles at the limited level (degree 1 in `ppd`); empty until one is.
    lim: Vec<bool>,
    flux: Vec<Cons<D>>,
    /// The non-fixed particles.
    fluid: Vec<usize>,
    cand: Particles<D>,
    /// Candidate evaluations so far (1: the first).
    passes: u64,
    /// Where the detector loop runs (the operator's context).
    exec: Exec,
}

/// The loop over a stage, in steps: (1) the candidate at the initial degrees;
/// then while MOOD is on, (2) the detector chain on the particles to check,
/// lowering the degrees of those it rejects, (3) the fluxes of their pairs and
/// the candidates those change, (4) the particles to check next; finally (5)
/// the statistics and the admissibility of the accepted candidate.
fn mood_loop<const D: usize, O: Operator<D>>(
    op: &mut O,
    s: &mut O::Stage,
    p: &Particles<D>,
    dt: f64,
    stats: &mut MoodStats,
) -> Result<Particles<D>, StageFailure> {
    let mut pass = first_candidate(op, s, p, dt);
    let mut check: Vec<usize> = pass.fluid.clone();
    while pass.params.enabled {
        let mut clock = Lap::start();
        let mut failed = detect(&mut pass, &op.view(s), p, &check, stats);
        if failed.is_empty() {
            op.phases_mut().mood += clock.lap();
            break;
        }
        pass.passes += 1;
        debug_assert!(
            pass.passes as usize
                <= 1 + p.len() * (pass.params.degree + usize::from(pass.params.limited)),
            "MOOD loop exceeded its bound: {} passes",
            pass.passes
        );
        let changed = recompute(op, s, &mut pass, p, dt, &failed, clock);
        check = next_check(&pass, changed, &mut failed, stats);
    }
    op.keep_flux_buffer(std::mem::take(&mut pass.flux));
    finish(pass, &op.view(s), p, stats)
}

/// Step 1: the fluxes of all pairs at the initial degrees and the candidate
/// `Y + dt L(Y)` of every fluid particle.
fn first_candidate<const D: usize, O: Operator<D>>(
    op: &mut O,
    s: &mut O::Stage,
    p: &Particles<D>,
    dt: f64,
) -> Pass<D> {
    let n = p.len();
    let (npairs, ppd) = {
        let v = op.view(s);
        (v.pairs.pairs.len(), v.cap.to_vec())
    };
    let mut flux = op.flux_buffer(npairs);
    op.compute_fluxes(s, p, &ppd, &[], None, &mut flux);
    let mut clock = Lap::start();
    let mut fluid: Vec<usize> = Vec::with_capacity(n);
    fluid.extend((0..n).filter(|&i| !p.fixed[i]));
    let mut cand = p.clone();
    let v = op.view(s);
    for &i in &fluid {
        cand.pos[i] = p.pos[i] + v.w[i] * dt;
        cand.vol[i] = p.vol[i] + v.dvol[i] * dt;
    }
    let rates = op.rates(s, &fluid, &flux);
    for (&i, r) in fluid.iter().zip(&rates) {
        cand.q[i] = p.q[i] + *r * dt;
    }
    op.phases_mut().rates += clock.lap();
    Pass {
        params: op.mood_params(),
        gas: op.gas(),
        ppd,
        lim: Vec::new(),
        flux,
        fluid,
        cand,
        passes: 1,
        exec: op.exec().clone(),
    }
}

/// Step 2: the detector chain on the candidates of `check` at degree > 0;
/// lowers the degree of each rejected particle (along the cascade, or to the
/// parachute) and returns them.
fn detect<const D: usize>(
    pass: &mut Pass<D>,
    v: &StageView<'_, D>,
    p: &Particles<D>,
    check: &[usize],
    stats: &mut MoodStats,
) -> Vec<usize> {
    let prm = &pass.params;
    let view = Candidate {
        gas: &pass.gas,
        start_u: v.u,
        start_pos: &p.pos,
        cand: &pass.cand,
        dmp_start: v.dmp_start,
        dmp: v.dmp,
        lagrangian: prm.lagrangian,
        region_frame: prm.region_frame,
        dmp_vars: &prm.dmp_vars,
        plateau_eps: prm.plateau_eps,
        plateau_rel: prm.plateau_rel,
        shock_jump: prm.shock_jump,
        dmp_relax: prm.dmp_relax,
        dmp_floor: prm.dmp_floor,
        shock_smooth: prm.shock_smooth,
        shock_ducros: prm.shock_ducros,
        relax_rotation: prm.relax_rotation,
    };
    let chain = &prm.chain;
    let (ppd, lim) = (&pass.ppd, &pass.lim);
    let (gas, cand) = (&pass.gas, &pass.cand);
    // The limited level is checked by PAD only: it is the cascade's monotone
    // second-order level, as the parachute is its first-order one.
    let examine = |&i: &usize| {
        (ppd[i] > 0).then(|| {
            if at_limited(lim, i) {
                let ok = admissible(gas, &cand.q[i], cand.vol[i]);
                (i, if ok { Outcome::Accepted } else { Outcome::Pad })
            } else {
                (i, chain.examine(&view, i))
            }
        })
    };
    let rejected = |x: &(usize, Outcome)| x.1 != Outcome::Accepted;
    let exec = &pass.exec;
    let outcomes: Vec<(usize, Outcome)> = if exec.parallel(check.len()) {
        exec.install(|| {
            check
                .par_iter()
                .filter_map(examine)
                .filter(rejected)
                .collect()
        })
    } else {
        check.iter().filter_map(examine).filter(rejected).collect()
    };
    let mut failed = Vec::new();
    for (i, o) in outcomes {
        stats.count(o);
        let limited = at_limited(&pass.lim, i);
        // The new degree, and whether it may be the limited level instead of 0.
        let (new, may_limit) = match o {
            Outcome::Accepted | Outcome::Plateau | Outcome::Smooth => continue,
            // A limited candidate that fails goes to the parachute.
            _ if limited => (0, false),
            Outcome::Pad | Outcome::Dmp => {
                // Schedule rule: a particle failing at detection round p
                // (1-based) drops at least to the cascade's p-th lower
                // degree, so after `cascade.len() − 1` rounds every failing
                // particle is at the parachute (or the limited level).
                let cascade = &prm.cascade;
                let floor = cascade[(pass.passes as usize).min(cascade.len() - 1)];
                (prm.lower(pass.ppd[i]).min(floor), true)
            }
            Outcome::Shock => (0, false),
            Outcome::Region => (0, false),
        };
        if new == 0 && may_limit && prm.limited {
            // Degree 0 of the cascade becomes the limited level first.
            if pass.lim.is_empty() {
                pass.lim = vec![false; pass.ppd.len()];
            }
            pass.lim[i] = true;
            pass.ppd[i] = 1;
        } else {
            if let Some(l) = pass.lim.get_mut(i) {
                *l = false;
            }
            pass.ppd[i] = new;
        }
        failed.push(i);
    }
    failed
}

/// Step 3: the fluxes of the pairs of the `failed` particles at their new
/// degrees, and the candidates of the fluid particles those pairs touch
/// (returned, sorted). `clock` times MOOD's own work since step 2.
fn recompute<const D: usize, O: Operator<D>>(
    op: &mut O,
    s: &mut O::Stage,
    pass: &mut Pass<D>,
    p: &Particles<D>,
    dt: f64,
    failed: &[usize],
    mut clock: Lap,
) -> Vec<usize> {
    let mut dirty: Vec<usize> = {
        let pairs = op.view(s).pairs;
        failed
            .iter()
            .flat_map(|&i| pairs.of(i).iter().copied())
            .collect()
    };
    dirty.sort_unstable();
    dirty.dedup();
    op.phases_mut().mood += clock.lap();
    op.compute_fluxes(s, p, &pass.ppd, &pass.lim, Some(&dirty), &mut pass.flux);
    clock = Lap::start();
    let mut changed: Vec<usize> = {
        let pairs = op.view(s).pairs;
        dirty
            .iter()
            .flat_map(|&k| {
                let pr = pairs.pairs[k];
                [pr.i, pr.j]
            })
            .filter(|&i| !p.fixed[i])
            .collect()
    };
    changed.sort_unstable();
    changed.dedup();
    op.phases_mut().mood += clock.lap();
    let rates = op.rates(s, &changed, &pass.flux);
    for (&i, r) in changed.iter().zip(&rates) {
        pass.cand.q[i] = p.q[i] + *r * dt;
    }
    op.phases_mut().rates += clock.lap();
    changed
}

/// Step 4: the particles the chain examines at the next pass: every changed
/// candidate (the paper's loop), or only those lowered at this pass (bounded).
fn next_check<const D: usize>(
    pass: &Pass<D>,
    changed: Vec<usize>,
    failed: &mut Vec<usize>,
    stats: &mut MoodStats,
) -> Vec<usize> {
    match pass.params.mood_loop {
        MoodLoop::Recheck => changed,
        MoodLoop::Bounded => {
            // Only the particles lowered at this pass are examined again;
            // with the schedule rule they are at cascade[passes − 1] or
            // lower, so pass len(cascade) examines only degree-0 particles.
            failed.sort_unstable();
            stats.unchecked += changed
                .iter()
                .filter(|&&i| pass.ppd[i] > 0 && failed.binary_search(&i).is_err())
                .count() as u64;
            debug_assert!(
                pass.passes as usize
                    <= pass.params.cascade.len() + usize::from(pass.params.limited),
                "bounded MOOD loop exceeded len(cascade) = {} passes: {}",
                pass.params.cascade.len(),
                pass.passes
            );
            std::mem::take(failed)
        }
    }
}

/// Step 5: the stage's statistics, and the accepted candidate, or the failure
/// of the first fluid particle whose candidate is not physically admissible.
fn finish<const D: usize>(
    pass: Pass<D>,
    v: &StageView<'_, D>,
    p: &Particles<D>,
    stats: &mut MoodStats,
) -> Result<Particles<D>, StageFailure> {
    let Pass {
        params,
        gas,
        ppd,
        lim,
        fluid,
        cand,
        passes,
        ..
    } = pass;
    stats.stages += 1;
    stats.passes_total += passes;
    stats.passes_max = stats.passes_max.max(passes);
    stats.capped_max = stats.capped_max.max(v.capped as u64);
    stats.extended_max = stats.extended_max.max(v.extended as u64);
    for &i in &fluid {
        if at_limited(&lim, i) {
            stats.limited += 1;
        } else {
            stats.degree_counts[ppd[i].min(3)] += 1;
        }
    }
    for &i in &fluid {
        if !admissible(&gas, &cand.q[i], cand.vol[i]) {
            let u = cand.q[i] * (1.0 / cand.vol[i]);
            return Err(StageFailure {
                particle: i,
                degree: ppd[i],
                limited: at_limited(&lim, i),
                position: p.pos[i].iter().copied().collect(),
                rho: u.rho,
                p: gas.pressure(&u),
                vol: cand.vol[i],
                mood: params.enabled,
            });
        }
    }
    Ok(cand)
}
