//! The SPH-ALE scheme of Vila in flux-difference form (paper eq. 3–5, SCHEME.md §2)
//! with MLS Taylor reconstruction at the pair midpoints (paper eq. 10, SCHEME.md §3).
//!
//! [`SphAle`] computes the pieces of a forward-Euler candidate from a
//! stage's start state for a given per-particle polynomial degree (PPD) map and
//! recomputes only what a lowered degree changes; the a posteriori MOOD pass
//! ([`crate::solver::mood`]) drives it. [`crate::solver::time`] combines stages into SSP-RK3.
//!
//! Sign conventions (SCHEME.md §2): `n_ij = (r_j − r_i)/|r_j − r_i|`,
//! `∇W_ij = |∇W_ij| n_ij`, `G_ij` is the flux from i to j through
//! `r_ij = (r_i + r_j)/2` in the frame `w_ij = (w_i + w_j)/2`, and `H_i = H(U_i, w_i)`.
//! With `A_ij = 2 V_i V_j |∇W_ij|` (symmetric):
//!
//! ```text
//! d(V_i U_i)/dt = − Σ_j A_ij (G_ij − H_i·n_ij)            (eq. 3)
//! d V_i/dt      =   Σ_j A_ij (w_ij − w_i)·n_ij            (eq. 4)
//! d r_i/dt      =   w_i                                    (eq. 5)
//! ```

use crate::solver::checkpoint::{self, Record};
use crate::solver::divergence;
use crate::solver::divergence::Divergence;
use crate::solver::exec::Exec;
use crate::solver::flux::{FaceState, FluxKind};
use crate::solver::kernel::{CubicSpline, Kernel};
use crate::solver::mls::{self, MlsOperator, MlsSettings};
use crate::solver::neighbors::{Pair, PairList, Verlet};
use crate::solver::particles::{Lap, Motion, Particles, Phases, Transport, Work};
use crate::solver::physics::{Cons, IdealGas, Vect};
use crate::solver::settings::{DmpNeighbours, ReconVars, SchemeParams};
use rayon::prelude::*;

mod limiter;
pub mod scheme;

/// Pair geometry and stencils of one particle configuration.
#[derive(Clone, Debug, Default)]
pub struct Geometry<const D: usize> {
    /// Interacting pairs within `2 h_ij`.
    pub pairs: PairList,
    /// `A_ij = 2 V_i V_j |∇W_ij|` per pair.
    pub a: Vec<f64>,
    /// Unit normals `n_ij` per pair.
    pub n: Vec<Vect<D>>,
    /// `g_i = Σ_j A_ij n_ij`, the defect of the geometric weights (zero on a
    /// symmetric interior stencil).
    pub g: Vec<Vect<D>>,
    /// Kernel values `W_ij` per pair (for the Shepard velocity, eq. 5, of
    /// moving particles; empty for fixed ones, which need them only while
    /// the geometry is built).
    pub w: Vec<f64>,
    /// Smoothing lengths.
    pub h: Vec<f64>,
    /// MLS stencil per particle (CSR; the particle itself first; empty when
    /// `d_max = 0`, where neither fits nor DMP sets use it).
    pub st_start: Vec<usize>,
    /// Stencil members.
    pub stencil: Vec<usize>,
    /// DMP neighbour sets 𝒱_i (CSR offsets into `dmp`; empty when `d_max = 0`,
    /// where MOOD is idle).
    pub dmp_start: Vec<usize>,
    /// DMP set members: nearest stencil member in each sector (SCHEME.md §4).
    pub dmp: Vec<usize>,
    /// MLS operators per particle and degree (index = degree; `None` = not yet fitted
    /// or not achievable; empty when `d_max = 0`).
    pub ops: Vec<Vec<Option<MlsOperator<D>>>>,
    /// Highest degree each particle's stencil supports (≤ `d_max`).
    pub cap: Vec<usize>,
    /// Number of particles whose degree was capped below `d_max`.
    pub capped: usize,
    /// Number of particles whose stencil was widened to reach enough points.
    pub extended: usize,
    /// The particles whose coefficients of each degree a flux pass over all
    /// pairs at the degrees `cap` needs, and which degrees any needs
    /// (filled by the first such pass, [`SphAle::compute_fluxes`]).
    need_cap: Option<NeedMarks>,
    /// Moving particles with `d_max ≥ 1`: the positions the stencils were
    /// fitted at (for [`FitReuse`]); empty otherwise.
    fit_pos: Vec<Vect<D>>,
}

/// The stencils and MLS operators of the previous stage of the current
/// step (moving particles), for the particles whose fit would be the same.
#[derive(Clone, Debug)]
struct FitReuse<const D: usize> {
    pos: Vec<Vect<D>>,
    h: Vec<f64>,
    st_start: Vec<usize>,
    stencil: Vec<usize>,
    ops: Vec<Vec<Option<MlsOperator<D>>>>,
    cap: Vec<usize>,
}

/// Per degree, the particles a flux pass needs coefficients of, and whether any.
type NeedMarks = (Vec<Vec<bool>>, [bool; mls::MAX_DEGREE + 1]);

/// Geometry step 2: `A_ij = 2 V_i V_j |∇W_ij|`, `n_ij` and `W_ij` per pair
/// (eq. 3–5), written in place into `sp`'s buffers (on the pool when large).
fn pair_geometry<const D: usize>(
    exec: &Exec,
    p: &Particles<D>,
    h: &[f64],
    pairs: &PairList,
    sp: &mut Geometry<D>,
) -> (Vec<f64>, Vec<Vect<D>>, Vec<f64>) {
    let k = CubicSpline;
    let np = pairs.pairs.len();
    let geo_of = |pr: &Pair| {
        let d = p.pos[pr.j] - p.pos[pr.i];
        let r = d.norm();
        let hij = 0.5 * (h[pr.i] + h[pr.j]);
        let (wv, dw) = k.value_and_d_dr(r, hij, D);
        let grad = -dw;
        (2.0 * p.vol[pr.i] * p.vol[pr.j] * grad, d / r, wv)
    };
    let (mut a, mut nn, mut w) = (
        std::mem::take(&mut sp.a),
        std::mem::take(&mut sp.n),
        std::mem::take(&mut sp.w),
    );
    a.resize(np, 0.0);
    nn.resize(np, Vect::<D>::zeros());
    w.resize(np, 0.0);
    let write = |(((ak, nk), wk), pr): (((&mut f64, &mut Vect<D>), &mut f64), &Pair)| {
        (*ak, *nk, *wk) = geo_of(pr)
    };
    if exec.parallel(np) {
        exec.install(|| {
            a.par_iter_mut()
                .zip(nn.par_iter_mut())
                .zip(w.par_iter_mut())
                .zip(pairs.pairs.par_iter())
                .for_each(write)
        });
    } else {
        a.iter_mut()
            .zip(nn.iter_mut())
            .zip(w.iter_mut())
            .zip(pairs.pairs.iter())
            .for_each(write);
    }
    (a, nn, w)
}

/// Geometry step 4 (`d_max ≥ 1`): the MLS stencils (CSR: members, offsets)
/// and the number of fluid particles whose stencil was widened. A stencil is
/// the particle itself and its neighbours within `R·h_i` (boundary points
/// included with a relative tolerance, so lattice points at exactly `R·h_i`
/// count). A stencil with too few points for `d_max` (fewer than
/// `basis_len + 1`) grows by factors of 1.25 up to the kernel support `2 h_i`
/// ("more neighbours", SCHEME.md §3); what still fails is capped by the fit.
/// Candidates of a moving particle with `R ≤ 1` are its pair neighbours
/// (`R·h_i ≤ h_i + h_j`, so none is missed at the nominal radius); fixed
/// particles (ghosts have no ghost–ghost pairs) and `R > 1` query the
/// candidate lists (the set a cell search within `2 h_i` gives).
fn stencils<const D: usize>(
    exec: &Exec,
    p: &Particles<D>,
    h: &[f64],
    pairs: &PairList,
    verlet: &Verlet,
    radius: f64,
    dmax: usize,
) -> (Vec<usize>, Vec<usize>, usize) {
    let want = mls::basis_len(D, dmax) + 1;
    let support = CubicSpline.support();
    let (stencil, st_start, ext) = exec.flat_map(
        p.len(),
        |i, cand: &mut Vec<(f64, usize)>, v: &mut Vec<usize>| {
            let limit = support * h[i];
            cand.clear();
            if p.fixed[i] || radius > 1.0 {
                verlet.for_each_within(&p.pos, i, limit, |j, d2| cand.push((d2, j)));
            } else {
                pairs.for_each_of(i, |_, j, _| {
                    cand.push(((p.pos[j] - p.pos[i]).norm_squared(), j));
                });
            }
            let base = v.len();
            let mut rr = radius * h[i] * (1.0 + mls::STENCIL_EDGE_TOL);
            let mut extended = false;
            loop {
                v.truncate(base);
                v.push(i);
                v.extend(cand.iter().filter(|c| c.0 <= rr * rr).map(|c| c.1));
                v[base + 1..].sort_unstable();
                if v.len() - base >= want || rr >= limit || p.fixed[i] {
                    return extended;
                }
                rr = (rr * 1.25).min(limit);
                extended = true;
            }
        },
    );
    let extended = ext
        .iter()
        .zip(&p.fixed)
        .filter(|(e, f)| **e && !**f)
        .count();
    (stencil, st_start, extended)
}

impl<const D: usize> Geometry<D> {
    /// The stencil of particle `i`.
    pub fn stencil(&self, i: usize) -> &[usize] {
        &self.stencil[self.st_start[i]..self.st_start[i + 1]]
    }

    /// The DMP neighbour set 𝒱_i of particle `i` (empty when `d_max = 0`).
    pub fn dmp(&self, i: usize) -> &[usize] {
        if self.dmp_start.is_empty() {
            return &[];
        }
        &self.dmp[self.dmp_start[i]..self.dmp_start[i + 1]]
    }
}

/// Skin of the moving particles' candidate lists ([`Verlet`]) in units of
/// `support · h_min`: wider lists are rebuilt less often but filtered at more
/// cost every stage.
pub const VERLET_SKIN: f64 = 0.5;

/// The SPH-ALE operator: settings, the gas, and cached geometry for fixed particles.
#[derive(Clone, Debug)]
pub struct SphAle<const D: usize> {
    /// Gas law.
    pub gas: IdealGas,
    /// Scheme settings.
    pub params: SchemeParams,
    /// How the particles move.
    pub motion: Motion,
    /// The MOOD degree cascade resolved from the settings.
    pub cascade: Vec<usize>,
    mls: MlsSettings,
    cached: Option<Geometry<D>>,
    /// Positions and volumes the cached geometry was built from (for a checkpoint).
    cache_source: Option<(Vec<Vect<D>>, Vec<f64>)>,
    verlet: Option<Verlet>,
    /// Fits of the previous stage of this step (moving particles).
    reuse: Option<FitReuse<D>>,
    /// The previous stage's geometry of moving particles, whose buffers the
    /// next [`SphAle::build_geometry`] refills instead of allocating.
    spare: Option<Geometry<D>>,
    /// Buffers of the per-stage arrays ([`StageStart`]), reused across stages.
    bufs: StageBufs<D>,
    /// Work done so far.
    pub work: Work,
    /// Wall time per phase so far.
    pub phases: Phases,
    /// Transport-velocity statistics (moving particles with `scheme.shift > 0`).
    pub transport: Transport,
    /// What the moment-consistent pair vectors reached (`scheme.divergence =
    /// "moments"` or `"richardson-moments"`, the last geometry built; default
    /// otherwise).
    pub moment_fit: divergence::MomentFit,
    /// Where the loops run ([`SphAle::with_exec`]; sequential by default).
    exec: Exec,
}

/// Per-stage data at the stage start: primitive/reconstruction variables and velocities.
pub struct StageStart<const D: usize> {
    /// Geometry of the stage start positions.
    pub geom: Geometry<D>,
    /// States per unit volume `U_i`.
    pub u: Vec<Cons<D>>,
    /// Reconstructed variables (conservative, or `(ρ, u, p)` packed in a [`Cons`]).
    pub x: Vec<Cons<D>>,
    /// Particle velocities `w_i`.
    pub w: Vec<Vect<D>>,
    /// `dV_i/dt` (independent of the degrees).
    pub dvol: Vec<f64>,
    /// `H_i·g_i` (independent of the degrees).
    pub hg: Vec<Cons<D>>,
    /// The face state of each particle's unreconstructed variables (a face
    /// of degree 0, or of a particle without coefficients of the face's degree).
    pub face: Vec<FaceState<D>>,
    /// Per degree k ≥ 1, the MLS coefficients `c_k` of each particle (stride `basis_len`),
    /// computed lazily.
    coef: Vec<Vec<Cons<D>>>,
    have: Vec<Vec<bool>>,
    /// The limited level's primitive slopes `α_i ⊙ g_l` of each particle
    /// ([`limiter`]), computed lazily (empty while no particle needs them).
    lim_slopes: Vec<[Cons<D>; D]>,
    have_lim: Vec<bool>,
}

/// The buffers of a [`StageStart`] (and of the fluid velocities and the
/// active flags) kept between stages, so that a stage refills them instead of
/// allocating its arrays again.
#[derive(Clone, Debug, Default)]
struct StageBufs<const D: usize> {
    u: Vec<Cons<D>>,
    x: Vec<Cons<D>>,
    w: Vec<Vect<D>>,
    vel: Vec<Vect<D>>,
    dvol: Vec<f64>,
    hg: Vec<Cons<D>>,
    face: Vec<FaceState<D>>,
    coef: Vec<Vec<Cons<D>>>,
    have: Vec<Vec<bool>>,
    active: Vec<bool>,
    flux: Vec<Cons<D>>,
}

impl<const D: usize> SphAle<D> {
    /// A scheme with validated settings for particles that move as `motion`.
    pub fn new(gas: IdealGas, params: SchemeParams, motion: Motion) -> Result<Self, String> {
        params.validate()?;
        if params.dmp_neighbours == DmpNeighbours::Radial && D != 2 {
            return Err(format!(
                "scheme.dmp_neighbours: `radial` is defined in 2D only, this is a {D}D scene (allowed here: `quadrants`, `stencil`)"
            ));
        }
        let mls = MlsSettings {
            shape: params.mls_shape,
            rcond_min: params.mls_rcond,
            truncation: params
                .effective_mls_support(motion == Motion::Lagrangian, D)
                .unwrap_or(0.0),
        };
        Ok(Self {
            gas,
            cascade: params.cascade(),
            params,
            motion,
            mls,
            cached: None,
            cache_source: None,
            verlet: None,
            reuse: None,
            spare: None,
            bufs: StageBufs::default(),
            work: Work::default(),
            transport: Transport::default(),
            moment_fit: divergence::MomentFit::default(),
            phases: Phases::default(),
            exec: Exec::sequential(),
        })
    }

    /// The same operator with its loops run in the context `exec` (the
    /// harness's pool and parallel threshold; results do not depend on it).
    pub fn with_exec(mut self, exec: Exec) -> Self {
        self.exec = exec;
        self
    }

    /// The context the operator's loops run in.
    pub fn exec(&self) -> &Exec {
        &self.exec
    }

    /// The next lower degree of the cascade below `d` (0 if none).
    pub fn lower(&self, d: usize) -> usize {
        self.cascade.iter().copied().find(|&c| c < d).unwrap_or(0)
    }

    /// Builds the pair geometry, stencils and DMP sets of a configuration, in
    /// steps: (1) the neighbour search, (2) the pair geometry `A_ij`, `n_ij`,
    /// `W_ij`, (3) the normalisation of the pair sums and `g_i`, (4) the MLS
    /// stencils, (5) the DMP sets, (6) the MLS fits (reusing the previous
    /// stage's where nothing changed). The reconstruction's monomials at the
    /// pair midpoints are evaluated in the flux pass, not stored (at 10⁶
    /// particles a cubic cache would take 3 GiB). At `d_max = 0` there are no
    /// fits and MOOD is idle: steps 4–6
    /// leave their arrays empty (no allocation per particle).
    pub fn build_geometry(&mut self, p: &Particles<D>) -> Geometry<D> {
        let mut clock = Lap::start();
        let n = p.len();
        let dmax = self.params.degree;
        // The previous stage's arrays (moving particles), refilled in place.
        let mut sp = self.spare.take().unwrap_or_default();
        let (h, pairs) = self.neighbour_search(p, &mut sp);
        self.phases.neighbours += clock.lap();
        let (mut a, mut nn, w) = pair_geometry(&self.exec, p, &h, &pairs, &mut sp);
        self.work.geometry_evaluations += pairs.pairs.len() as u64;
        let div = self
            .params
            .effective_divergence(self.motion == Motion::Lagrangian, D);
        if div.normalises() {
            let (pos, vol) = (&p.pos, &p.vol);
            divergence::normalise(&pairs.pairs, pos, vol, &p.fixed, &mut a, &mut nn);
        } else if div.fits_moments() {
            let (pos, vol) = (&p.pos, &p.vol);
            let (m, rich) = (dmax.max(1), div == Divergence::RichardsonMoments);
            // A complete kernel support (Shepard sum ≥ 0.8, ghosts counted;
            // docs/studies.md § moment-consistent pair vectors, free edges):
            // the higher moments are fitted there only.
            let mut shepard: Vec<f64> = (0..n)
                .map(|i| vol[i] * CubicSpline.value(0.0, h[i], D))
                .collect();
            for (k, pr) in pairs.pairs.iter().enumerate() {
                shepard[pr.i] += vol[pr.j] * w[k];
                shepard[pr.j] += vol[pr.i] * w[k];
            }
            let full: Vec<bool> = shepard.iter().map(|&s| s >= 0.8).collect();
            self.moment_fit = divergence::moment_consistent(
                &pairs, pos, vol, &h, &p.fixed, &full, m, rich, &mut a, &mut nn,
            );
            self.work.geometry_evaluations +=
                self.moment_fit.pair_sweeps * pairs.pairs.len() as u64;
        }
        let mut g = std::mem::take(&mut sp.g);
        self.exec.map_into(&mut g, n, |i| {
            let mut s = Vect::<D>::zeros();
            pairs.for_each_of(i, |kk, _, sg| s += nn[kk] * (sg * a[kk]));
            s
        });
        let verlet = self.verlet.as_ref().expect("built by the neighbour search");
        let (stencil, st_start, extended) = if dmax == 0 {
            let mut st_start = std::mem::take(&mut sp.st_start);
            st_start.clear();
            st_start.resize(n + 1, 0);
            (Vec::new(), st_start, 0)
        } else {
            stencils(
                &self.exec,
                p,
                &h,
                &pairs,
                verlet,
                self.params
                    .effective_mls_radius(self.motion == Motion::Lagrangian, D),
                dmax,
            )
        };
        let stencil_of = |i: usize| &stencil[st_start[i]..st_start[i + 1]];
        let (dmp, dmp_start) = if dmax == 0 {
            (Vec::new(), Vec::new())
        } else {
            let kind = self.params.dmp_neighbours;
            let (dmp, dmp_start, _) = self.exec.flat_map(n, |i, _: &mut (), v: &mut Vec<usize>| {
                dmp_set(&p.pos, i, stencil_of(i), kind, v)
            });
            (dmp, dmp_start)
        };
        self.phases.geometry += clock.lap();
        let (ops, cap, capped) = self.fits(p, &h, &stencil_of, &mut sp);
        self.phases.mls_fits += clock.lap();
        if self.motion == Motion::Eulerian {
            // Fixed particles build their geometry once: the candidate lists
            // (a quarter of the memory at degree 0) are not needed again.
            self.verlet = None;
        }
        let fit_pos = if self.motion == Motion::Lagrangian && dmax > 0 {
            p.pos.clone()
        } else {
            Vec::new()
        };
        Geometry {
            pairs,
            a,
            n: nn,
            g,
            w: if self.motion == Motion::Eulerian {
                Vec::new()
            } else {
                w
            },
            h,
            st_start,
            stencil,
            dmp_start,
            dmp,
            ops,
            cap,
            capped,
            extended,
            need_cap: None,
            fit_pos,
        }
    }

    /// Geometry step 1: the smoothing lengths and the interacting pairs (in
    /// `sp`'s buffers). The candidate lists are rebuilt by a cell search only
    /// when some particle may have come within reach of a non-candidate
    /// (fixed particles: once).
    fn neighbour_search(&mut self, p: &Particles<D>, sp: &mut Geometry<D>) -> (Vec<f64>, PairList) {
        let n = p.len();
        let sigma = self.params.sigma;
        let mut h = std::mem::take(&mut sp.h);
        h.clear();
        h.extend((0..n).map(|i| p.h(i, sigma)));
        let mut active = std::mem::take(&mut self.bufs.active);
        active.clear();
        active.extend(p.fixed.iter().map(|f| !f));
        let support = CubicSpline.support();
        if !self
            .verlet
            .as_ref()
            .is_some_and(|v| v.valid(&self.exec, &p.pos, &h))
        {
            let skin = match self.motion {
                Motion::Lagrangian => {
                    let hmin = h.iter().copied().fold(f64::INFINITY, f64::min);
                    VERLET_SKIN * support * if hmin.is_finite() { hmin } else { 0.0 }
                }
                Motion::Eulerian => 0.0,
            };
            self.verlet = Some(Verlet::build(&self.exec, &p.pos, &h, support, skin));
            self.work.neighbour_searches += 1;
        }
        let verlet = self.verlet.as_ref().expect("built above");
        let mut pairs = std::mem::take(&mut sp.pairs);
        verlet.pairs_into(&self.exec, &p.pos, &h, &active, &mut pairs);
        self.bufs.active = active;
        (h, pairs)
    }

    /// Geometry step 6: the MLS operators and the highest achievable degree of
    /// each particle, and the number of fluid particles capped below `d_max`.
    /// Moving particles: a particle whose smoothing length and stencil
    /// (members and their positions, bitwise) are those of the previous stage
    /// of this step has the same fit; it takes that stage's operators instead
    /// of fitting again.
    #[allow(clippy::type_complexity)]
    fn fits<'s>(
        &mut self,
        p: &Particles<D>,
        h: &[f64],
        stencil_of: &(impl Fn(usize) -> &'s [usize] + Sync),
        sp: &mut Geometry<D>,
    ) -> (Vec<Vec<Option<MlsOperator<D>>>>, Vec<usize>, usize) {
        let n = p.len();
        let dmax = self.params.degree;
        let settings = self.mls;
        let derivs = self.params.mls_derivatives;
        let prev = self.reuse.take().filter(|r| r.h.len() == n);
        let unchanged = |i: usize| {
            let Some(r) = &prev else {
                return false;
            };
            let st = stencil_of(i);
            let bits = |a: &Vect<D>, b: &Vect<D>| (0..D).all(|c| a[c].to_bits() == b[c].to_bits());
            r.h[i].to_bits() == h[i].to_bits()
                && &r.stencil[r.st_start[i]..r.st_start[i + 1]] == st
                && st.iter().all(|&j| bits(&r.pos[j], &p.pos[j]))
        };
        // (Moving particles at d_max ≥ 1 hand `ops` and `cap` to the next
        // stage's [`FitReuse`], so these may be new: reserved, not grown.)
        let mut ops = std::mem::take(&mut sp.ops);
        let mut cap = std::mem::take(&mut sp.cap);
        ops.clear();
        cap.clear();
        ops.reserve(n);
        cap.reserve(n);
        let mut capped = 0;
        if dmax == 0 {
            // No fits: every particle at degree 0, without operators.
            ops.resize_with(n, Vec::new);
            cap.resize(n, 0);
            return (ops, cap, capped);
        }
        let fits = self
            .exec
            .flat_map(n, |i, offs: &mut Vec<Vect<D>>, _: &mut Vec<()>| {
                if unchanged(i) {
                    return None;
                }
                let mut ops = vec![None; dmax + 1];
                offs.clear();
                offs.extend(stencil_of(i).iter().map(|&j| p.pos[j] - p.pos[i]));
                let offs = &offs[..];
                // Inputs are validated (finite positions, h > 0), so only a
                // degenerate stencil can lower the degree; an invalid-argument
                // error leaves the particle at degree 0.
                let achieved = match mls::fit_capped(offs, h[i], dmax, &settings) {
                    Ok(fit) => {
                        let a = fit.achieved;
                        if a > 0 {
                            ops[a] = derivs.apply(offs, h[i], &settings, fit.operator).ok();
                        }
                        a
                    }
                    Err(_) => 0,
                };
                Some((ops, achieved, offs.len() as u64))
            })
            .2;
        let mut prev = prev;
        for (i, fit) in fits.into_iter().enumerate() {
            let (o, c, cost) = match (fit, prev.as_mut()) {
                (Some(f), _) => f,
                (None, Some(r)) => (std::mem::take(&mut r.ops[i]), r.cap[i], 0),
                (None, None) => unreachable!("a reused fit has a previous stage"),
            };
            ops.push(o);
            cap.push(c);
            self.work.stencil_evaluations += cost;
            if c < dmax && !p.fixed[i] {
                capped += 1;
            }
        }
        (ops, cap, capped)
    }

    /// Prepares a stage: geometry (rebuilt unless particles are fixed), velocities,
    /// the degree-independent parts of the right-hand side.
    pub fn start_stage(&mut self, p: &Particles<D>) -> StageStart<D> {
        let geom = match (self.motion, self.cached.take()) {
            (Motion::Eulerian, Some(g)) => g,
            (Motion::Eulerian, None) => {
                self.cache_source = Some((p.pos.clone(), p.vol.clone()));
                self.build_geometry(p)
            }
            _ => self.build_geometry(p),
        };
        let mut clock = Lap::start();
        let n = p.len();
        let gas = self.gas;
        let mut b = std::mem::take(&mut self.bufs);
        let mut u = b.u;
        u.clear();
        u.extend((0..n).map(|i| p.u(i)));
        let mut x = b.x;
        x.clear();
        match self.params.reconstruct {
            ReconVars::Conservative => x.extend_from_slice(&u),
            ReconVars::Primitive => x.extend(u.iter().map(|s| limiter::pack(&gas.to_prim(s)))),
        }
        let mut w = b.w;
        match self.motion {
            Motion::Eulerian => {
                w.clear();
                w.resize(n, Vect::<D>::zeros());
            }
            Motion::Lagrangian => {
                // Fluid velocities u_j = (ρu)_j/ρ_j once per particle.
                let vel = &mut b.vel;
                vel.clear();
                vel.extend(u.iter().map(|s| s.mom / s.rho));
                let vel = &*vel;
                let kappa = self.params.shift;
                self.exec.map_into(&mut w, n, |i| {
                    if p.fixed[i] {
                        return Vect::<D>::zeros();
                    }
                    // Shepard average including the particle itself (eq. 5).
                    let w0 = CubicSpline.value(0.0, geom.h[i], D);
                    let mut num = vel[i] * (p.vol[i] * w0);
                    let mut den = p.vol[i] * w0;
                    geom.pairs.for_each_of(i, |k, j, _| {
                        num += vel[j] * (p.vol[j] * geom.w[k]);
                        den += p.vol[j] * geom.w[k];
                    });
                    let ubar = num / den;
                    if kappa > 0.0 {
                        // Shifting (`scheme.shift`): away from crowding,
                        // ∇C_i = g_i / (2 V_i).
                        let grad_c = geom.g[i] * (0.5 / p.vol[i]);
                        ubar - grad_c * (kappa * ubar.norm() * geom.h[i])
                    } else {
                        ubar
                    }
                });
                if kappa > 0.0 {
                    for i in (0..n).filter(|&i| !p.fixed[i]) {
                        self.transport.add((w[i] - vel[i]).norm(), vel[i].norm());
                    }
                    self.transport.finish();
                }
            }
        }
        let mut dvol = b.dvol;
        match self.motion {
            Motion::Eulerian => {
                dvol.clear();
                dvol.resize(n, 0.0);
            }
            Motion::Lagrangian => self.exec.map_into(&mut dvol, n, |i| {
                if p.fixed[i] {
                    return 0.0;
                }
                let mut s = 0.0;
                geom.pairs.for_each_of(i, |k, j, sg| {
                    let wij = (w[i] + w[j]) * 0.5;
                    s += geom.a[k] * sg * (wij - w[i]).dot(&geom.n[k]);
                });
                s
            }),
        }
        let mut hg = b.hg;
        self.exec
            .map_into(&mut hg, n, |i| gas.flux_moving(&u[i], &w[i], &geom.g[i]));
        let recon = self.params.reconstruct;
        let mut face = b.face;
        self.exec.map_into(&mut face, n, |i| {
            FaceState::new(&gas, to_cons(&gas, recon, &x[i]))
        });
        let dmax = self.params.degree;
        // Coefficients are filled lazily ([`SphAle::ensure_coefficients`]).
        let mut coef = b.coef;
        coef.resize_with(dmax + 1, Vec::new);
        coef.iter_mut().for_each(Vec::clear);
        let mut have = b.have;
        have.resize_with(dmax + 1, Vec::new);
        for hk in &mut have {
            hk.clear();
            hk.resize(n, false);
        }
        self.bufs.vel = b.vel;
        self.bufs.active = b.active;
        self.bufs.flux = b.flux;
        self.phases.rates += clock.lap();
        StageStart {
            geom,
            u,
            x,
            w,
            dvol,
            hg,
            face,
            coef,
            have,
            lim_slopes: Vec::new(),
            have_lim: Vec::new(),
        }
    }

    /// Returns the geometry to the cache when particles are fixed; keeps the
    /// fits of moving particles for the next stage of the step ([`FitReuse`])
    /// and the stage's arrays for the next stage to refill.
    pub fn end_stage(&mut self, s: StageStart<D>) {
        let StageStart {
            geom,
            u,
            x,
            w,
            dvol,
            hg,
            face,
            coef,
            have,
            ..
        } = s;
        let (vel, active, flux) = (
            std::mem::take(&mut self.bufs.vel),
            std::mem::take(&mut self.bufs.active),
            std::mem::take(&mut self.bufs.flux),
        );
        self.bufs = StageBufs {
            u,
            x,
            w,
            vel,
            dvol,
            hg,
            face,
            coef,
            have,
            active,
            flux,
        };
        if self.motion == Motion::Eulerian {
            self.cached = Some(geom);
            return;
        }
        let mut g = geom;
        if !g.fit_pos.is_empty() {
            use std::mem::take;
            self.reuse = Some(FitReuse {
                pos: take(&mut g.fit_pos),
                h: take(&mut g.h),
                st_start: take(&mut g.st_start),
                stencil: take(&mut g.stencil),
                ops: take(&mut g.ops),
                cap: take(&mut g.cap),
            });
        }
        g.need_cap = None;
        self.spare = Some(g);
    }

    /// A buffer of `npairs` pair fluxes for a stage's MOOD loop: the previous
    /// stage's, resized, its entries stale (not zeroed: the stage's first
    /// [`SphAle::compute_fluxes`] over all pairs writes every one before any
    /// is read). Give it back with [`SphAle::keep_flux_buffer`].
    pub fn flux_buffer(&mut self, npairs: usize) -> Vec<Cons<D>> {
        let mut f = std::mem::take(&mut self.bufs.flux);
        f.resize(npairs, Cons::zero());
        f
    }

    /// Keeps a stage's flux buffer for the next [`SphAle::flux_buffer`].
    pub fn keep_flux_buffer(&mut self, flux: Vec<Cons<D>>) {
        self.bufs.flux = flux;
    }

    /// Starts a time step: the fits of the previous step are not reused (so
    /// that a run continued from a checkpoint, which starts a step without
    /// them, does the same work as the uninterrupted run).
    pub fn start_step(&mut self) {
        self.reuse = None;
    }

    /// Writes the Verlet candidate lists of moving particles and the geometry
    /// cache of fixed (Eulerian) particles into `rec`, if there are any. The cache: the positions and volumes it was built from (the stage
    /// states drift from them by round-off in the SSP-RK3 combinations, so
    /// the current particles would not give the same geometry) and the MLS
    /// operators fitted lazily since (from the positions of their stage), so
    /// that a continued run neither fits nor counts them again.
    pub fn save_cache(&self, rec: &mut Record) {
        // Moving particles: the Verlet candidate lists, so that a continued run
        // rebuilds them at the same steps (the pairs do not depend on it, the
        // neighbour-search counter does).
        if let Some(v) = &self.verlet {
            let (ints, reals) = v.to_words();
            rec.put_u64("scheme.verlet.ints", ints);
            rec.put_f64("scheme.verlet.reals", reals);
        }
        let (Some(g), Some((pos, vol))) = (&self.cached, &self.cache_source) else {
            return;
        };
        rec.put_f64("scheme.cache.pos", checkpoint::flat_vects(pos));
        rec.put_f64("scheme.cache.vol", vol.clone());
        let mut index = Vec::new();
        let mut words = Vec::new();
        for (i, ops) in g.ops.iter().enumerate() {
            for (k, op) in ops.iter().enumerate() {
                if let Some(op) = op.as_ref().filter(|_| k != g.cap[i]) {
                    let w = op.to_f64s();
                    index.extend([i as u64, k as u64, w.len() as u64]);
                    words.extend(w);
                }
            }
        }
        rec.put_u64("scheme.cache.lazy_index", index);
        rec.put_f64("scheme.cache.lazy_ops", words);
    }

    /// Rebuilds the geometry cache saved by [`SphAle::save_cache`] (nothing
    /// if none was saved) for the particles `p` of a continued run. The work
    /// counters are left as they were: the uninterrupted run did this work once.
    pub fn restore_cache(&mut self, rec: &Record, p: &Particles<D>) -> Result<(), String> {
        if let (Ok(ints), Ok(reals)) = (
            rec.u64s("scheme.verlet.ints"),
            rec.f64s("scheme.verlet.reals"),
        ) {
            self.verlet = Some(
                Verlet::from_words(ints, reals, p.len(), D)
                    .ok_or("scheme.verlet: damaged candidate lists")?,
            );
        }
        let Ok(vol) = rec.f64s("scheme.cache.vol") else {
            return Ok(());
        };
        if self.motion != Motion::Eulerian || vol.len() != p.len() {
            return Err(
                "scheme.cache: a geometry cache exists only for fixed (eulerian) particles, one entry per particle"
                    .into(),
            );
        }
        let src = Particles {
            pos: checkpoint::vects(rec, "scheme.cache.pos", vol.len())?,
            vol: vol.to_vec(),
            q: p.q.clone(),
            fixed: p.fixed.clone(),
        };
        let work = self.work;
        let mut g = self.build_geometry(&src);
        let index = rec.u64s("scheme.cache.lazy_index")?;
        let mut words = rec.f64s("scheme.cache.lazy_ops")?;
        for e in index.chunks_exact(3) {
            let (i, k, len) = (e[0] as usize, e[1] as usize, e[2] as usize);
            let op = words
                .get(..len)
                .and_then(MlsOperator::<D>::from_f64s)
                .filter(|_| i < g.ops.len() && k < g.ops[i].len())
                .ok_or_else(|| {
                    format!("scheme.cache: damaged operator of particle {i}, degree {k}")
                })?;
            g.ops[i][k] = Some(op);
            words = &words[len..];
        }
        self.cached = Some(g);
        self.cache_source = Some((src.pos, src.vol));
        self.work = work;
        Ok(())
    }

    /// The initial degree map: `min(d_max, cap_i)`.
    pub fn initial_ppd(&self, s: &StageStart<D>) -> Vec<usize> {
        s.geom.cap.clone()
    }

    /// Makes sure the degree-`k` MLS coefficients exist for the particles with
    /// `need[i]`. A particle without a degree-`k` operator (stencil too small or
    /// degenerate) is left without coefficients and reconstructs at degree 0.
    fn ensure_coefficients(
        &mut self,
        s: &mut StageStart<D>,
        k: usize,
        need: &[bool],
        pos: &[Vect<D>],
    ) {
        if k == 0 {
            return;
        }
        let m = mls::basis_len(D, k);
        let n = s.u.len();
        if s.coef[k].is_empty() {
            s.coef[k].resize(n * m, Cons::zero());
        }
        // Fit missing lower-degree operators (a degree-k face of a particle whose
        // neighbour has degree k uses this particle's own degree-k fit).
        let mut clock = Lap::start();
        let settings = self.mls;
        let derivs = self.params.mls_derivatives;
        let geom = &s.geom;
        let have = &s.have[k];
        let todo: Vec<usize> = (0..n)
            .filter(|&i| need[i] && !have[i] && geom.ops[i][k].is_none() && geom.cap[i] >= k)
            .collect();
        let missing: Vec<(usize, Option<MlsOperator<D>>)> = self.exec.map_slice(&todo, |&i| {
            let offs: Vec<Vect<D>> = geom.stencil(i).iter().map(|&j| pos[j] - pos[i]).collect();
            let op = mls::fit(&offs, geom.h[i], k, &settings)
                .and_then(|op| derivs.apply(&offs, geom.h[i], &settings, op));
            (i, op.ok())
        });
        for (i, op) in missing {
            self.work.stencil_evaluations += s.geom.stencil(i).len() as u64;
            s.geom.ops[i][k] = op;
        }
        self.phases.mls_fits += clock.lap();
        let geom = &s.geom;
        let x = &s.x;
        let have = &s.have[k];
        // `c_kk = Σ_j w_kk,j X_j` over the stencil in its order. With more
        // than three coefficients the stencil's variables are gathered once
        // into `xs` (a buffer per block) instead of looked up for each.
        let sum = |xs: &mut Vec<Cons<D>>, (i, c): (usize, &mut [Cons<D>])| {
            if !need[i] || have[i] {
                return (have[i], 0);
            }
            let Some(op) = &geom.ops[i][k] else {
                return (false, 0);
            };
            let st = geom.stencil(i);
            let gather = m > 4;
            if gather {
                xs.clear();
                xs.extend(st.iter().map(|&j| x[j]));
            }
            for (kk, ck) in c.iter_mut().enumerate().skip(1) {
                let row = op.row(kk).unwrap_or(&[]);
                let mut acc = Cons::zero();
                if gather {
                    for (wt, xj) in row.iter().zip(xs.iter()) {
                        acc += *xj * *wt;
                    }
                } else {
                    for (wt, &j) in row.iter().zip(st) {
                        acc += x[j] * *wt;
                    }
                }
                *ck = acc;
            }
            (true, st.len() as u64)
        };
        let done: Vec<(bool, u64)> = if self.exec.parallel(n) {
            let coef = &mut s.coef[k];
            self.exec.install(|| {
                coef.par_chunks_mut(m)
                    .enumerate()
                    .map_init(Vec::new, sum)
                    .collect()
            })
        } else {
            let mut xs = Vec::new();
            s.coef[k]
                .chunks_mut(m)
                .enumerate()
                .map(|item| sum(&mut xs, item))
                .collect()
        };
        for (i, (h, cost)) in done.into_iter().enumerate() {
            s.have[k][i] = h;
            self.work.stencil_evaluations += cost;
        }
        self.phases.flux += clock.lap();
    }

    /// Makes sure the limiter factors exist for both ends of every listed pair
    /// (`None`: all) at the limited level: degree 1 (`min(PPD_i, PPD_j)`) with
    /// an end in `lim`. Their degree-1 coefficients exist already.
    fn ensure_limiters(
        &mut self,
        s: &mut StageStart<D>,
        ppd: &[usize],
        lim: &[bool],
        pairs: Option<&[usize]>,
        pos: &[Vect<D>],
    ) {
        let mut clock = Lap::start();
        let n = s.u.len();
        if s.lim_slopes.is_empty() {
            s.lim_slopes.resize(n, [Cons::zero(); D]);
            s.have_lim.resize(n, false);
        }
        let all = &s.geom.pairs.pairs;
        let mut todo: Vec<usize> = Vec::new();
        let mut mark = |pk: usize| {
            let pr = all[pk];
            if ppd[pr.i].min(ppd[pr.j]) == 1 && (lim[pr.i] || lim[pr.j]) {
                for e in [pr.i, pr.j] {
                    if !s.have_lim[e] && s.have[1][e] {
                        s.have_lim[e] = true;
                        todo.push(e);
                    }
                }
            }
        };
        match pairs {
            Some(list) => list.iter().for_each(|&pk| mark(pk)),
            None => (0..all.len()).for_each(&mut mark),
        }
        let m = mls::basis_len(D, 1);
        let (gas, recon) = (&self.gas, self.params.reconstruct);
        let (face, coef, geom) = (&s.face, &s.coef[1], &s.geom);
        let found: Vec<[Cons<D>; D]> = self.exec.map_slice(&todo, |&i| {
            let c = &coef[i * m + 1..(i + 1) * m];
            let wi = limiter::pack(&face[i].prim);
            let g = limiter::primitive_slopes(gas, recon, &face[i].prim, c);
            let at = |j: usize| limiter::pack(&face[j].prim);
            let a = limiter::barth_jespersen(i, &wi, at, &g, &geom.pairs, pos, geom.h[i]);
            g.map(|gl| limiter::hadamard(&a, &gl))
        });
        for (&i, sl) in todo.iter().zip(found) {
            self.work.stencil_evaluations += s.geom.pairs.of(i).len() as u64;
            s.lim_slopes[i] = sl;
        }
        self.phases.flux += clock.lap();
    }

    /// Computes the fluxes of the listed pairs (`None`: all pairs) with face degree
    /// `min(PPD_i, PPD_j)`; a pair with an end at the limited level (`lim`,
    /// empty when none; [`limiter`]) reconstructs both faces with limited
    /// degree-1 slopes.
    pub fn compute_fluxes(
        &mut self,
        s: &mut StageStart<D>,
        p: &Particles<D>,
        ppd: &[usize],
        lim: &[bool],
        pairs: Option<&[usize]>,
        flux: &mut [Cons<D>],
    ) {
        let n = p.len();
        let npairs = s.geom.pairs.pairs.len();
        let mut clock = Lap::start();
        // Coefficients needed, per degree, marked in one pass over the pairs
        // (the fits of one degree do not depend on those of another).
        let dmax = self.params.degree;
        if dmax > 0 {
            // A pass over all pairs at the initial degrees (the first pass of
            // every stage) marks the same particles as long as the geometry
            // stays: fixed particles mark once.
            let at_cap = pairs.is_none() && lim.is_empty() && ppd == &s.geom.cap[..];
            let cached = if at_cap { s.geom.need_cap.take() } else { None };
            let (need, any) = cached.unwrap_or_else(|| {
                let mut need = vec![vec![false; n]; dmax + 1];
                let mut any = [false; mls::MAX_DEGREE + 1];
                let all = &s.geom.pairs.pairs;
                let mut mark = |pk: usize| {
                    let pr = all[pk];
                    let k = ppd[pr.i].min(ppd[pr.j]);
                    if k > 0 {
                        need[k][pr.i] = true;
                        need[k][pr.j] = true;
                        any[k] = true;
                    }
                };
                match pairs {
                    Some(list) => list.iter().for_each(|&pk| mark(pk)),
                    None => (0..npairs).for_each(&mut mark),
                }
                (need, any)
            });
            for k in 1..=dmax {
                if any[k] {
                    self.phases.flux += clock.lap();
                    self.ensure_coefficients(s, k, &need[k], &p.pos);
                    clock = Lap::start();
                }
            }
            if !lim.is_empty() {
                self.ensure_limiters(s, ppd, lim, pairs, &p.pos);
            }
            if at_cap {
                s.geom.need_cap = Some((need, any));
            }
        }
        let s_ref = &*s;
        let pass = PairPass {
            faces: Faces::new(s_ref, self.gas, self.params.reconstruct),
            fk: self.params.flux,
            div: self
                .params
                .effective_divergence(self.motion == Motion::Lagrangian, D),
            ppd,
            lim,
            w: &s_ref.w,
            u: &s_ref.u,
            pos: &p.pos,
            h: &s_ref.geom.h,
        };
        let (all, normals) = (&s_ref.geom.pairs.pairs, &s_ref.geom.n);
        let one = |pk: usize| pass.flux(all[pk], &normals[pk]);
        match pairs {
            None if !self.exec.parallel(npairs) => {
                // One thread: stream through the pairs and their normals in step.
                for (f, (pr, nk)) in flux.iter_mut().zip(all.iter().zip(normals)) {
                    *f = pass.flux(*pr, nk);
                }
                self.work.flux_evaluations += npairs as u64;
            }
            None => {
                self.exec.fill(flux, one);
                self.work.flux_evaluations += npairs as u64;
            }
            Some(list) => {
                let out: Vec<Cons<D>> = self.exec.map_slice(list, |&pk| one(pk));
                for (&pk, f) in list.iter().zip(out) {
                    flux[pk] = f;
                }
                self.work.flux_evaluations += list.len() as u64;
            }
        }
        self.phases.flux += clock.lap();
    }

    /// `d(V_i U_i)/dt` of the listed particles from the current pair fluxes (eq. 3).
    pub fn rates(&self, s: &StageStart<D>, particles: &[usize], flux: &[Cons<D>]) -> Vec<Cons<D>> {
        self.exec.map_slice(particles, |&i| {
            let mut acc = s.hg[i];
            let a = &s.geom.a;
            s.geom
                .pairs
                .for_each_of(i, |k, _, sg| acc -= flux[k] * (sg * a[k]));
            acc
        })
    }

    /// Time step `dt = CFL · min_i h_i/(c_i + |u_i|)` over the moving (non-fixed)
    /// particles (SCHEME.md §2).
    pub fn time_step(&self, p: &Particles<D>) -> f64 {
        let gas = self.gas;
        let sigma = self.params.sigma;
        let cfl = self.params.cfl;
        let dt = |i: usize| {
            let w = gas.to_prim(&p.u(i));
            let c = gas.sound_speed(w.rho, w.p.max(0.0));
            cfl * p.h(i, sigma) / (c + w.vel.norm())
        };
        // The minimum is exact, so its order does not matter.
        let fluid = |i: &usize| !p.fixed[*i];
        if self.exec.parallel(p.len()) {
            self.exec.install(|| {
                (0..p.len())
                    .into_par_iter()
                    .filter(fluid)
                    .map(dt)
                    .reduce(|| f64::INFINITY, f64::min)
            })
        } else {
            (0..p.len())
                .filter(fluid)
                .map(dt)
                .fold(f64::INFINITY, f64::min)
        }
    }
}

/// The stage's per-degree MLS coefficients and unreconstructed face states,
/// looked up once per flux pass instead of once per pair end.
struct Faces<'a, const D: usize> {
    gas: IdealGas,
    recon: ReconVars,
    /// Reconstructed variables at the particles.
    x: &'a [Cons<D>],
    /// [`StageStart::face`].
    face: &'a [FaceState<D>],
    /// Basis length per degree.
    m: [usize; mls::MAX_DEGREE + 1],
    /// [`StageStart::coef`] per degree (empty where not computed).
    coef: [&'a [Cons<D>]; mls::MAX_DEGREE + 1],
    /// [`StageStart::have`] per degree.
    have: [&'a [bool]; mls::MAX_DEGREE + 1],
    /// [`StageStart::lim_slopes`] (empty while no particle is limited).
    lim_slopes: &'a [[Cons<D>; D]],
}

impl<'a, const D: usize> Faces<'a, D> {
    fn new(s: &'a StageStart<D>, gas: IdealGas, recon: ReconVars) -> Self {
        let mut m = [0; mls::MAX_DEGREE + 1];
        let mut coef: [&[Cons<D>]; mls::MAX_DEGREE + 1] = [&[]; mls::MAX_DEGREE + 1];
        let mut have: [&[bool]; mls::MAX_DEGREE + 1] = [&[]; mls::MAX_DEGREE + 1];
        for k in 1..s.coef.len().min(mls::MAX_DEGREE + 1) {
            m[k] = mls::basis_len(D, k);
            coef[k] = &s.coef[k];
            have[k] = &s.have[k];
        }
        Self {
            gas,
            recon,
            x: &s.x,
            face: &s.face,
            m,
            coef,
            have,
            lim_slopes: &s.lim_slopes,
        }
    }

    /// The face state of particle `i` at the limited level with the degree-1
    /// monomials `t[l − 1] = p_l(δ/h_i)`, `l = 1..=D` (the first `D` entries of
    /// any degree's): `W_i + Σ_l (α_i ⊙ g_l) t_l` in primitive variables
    /// ([`limiter`]), or `None` (the unreconstructed face) without degree-1
    /// coefficients.
    #[inline(always)]
    fn limited(&self, i: usize, t: &[f64]) -> Option<FaceState<D>> {
        if !self.have[1][i] {
            return None;
        }
        let w =
            limiter::pack(&self.face[i].prim) + limiter::linear_increment(&self.lim_slopes[i], t);
        Some(FaceState::new(
            &self.gas,
            to_cons(&self.gas, ReconVars::Primitive, &w),
        ))
    }

    /// The face state of particle `i` with degree `k` at offset `δ`: the
    /// reconstructed variables `X_i + Σ_{l≥1} c_l p_l(δ/h_i)` (eq. 10 extended
    /// to the cubic term), or `None` for `X_i` ([`Faces::face`]) at degree 0 and
    /// without coefficients of degree `k`.
    #[inline(always)]
    fn at(&self, i: usize, k: usize, delta: &Vect<D>, h: f64) -> Option<FaceState<D>> {
        if k == 0 || !self.have[k][i] {
            return None;
        }
        let m = self.m[k];
        let x = taylor_at(
            self.x[i],
            &self.coef[k][i * m + 1..(i + 1) * m],
            &(delta / h),
        );
        Some(FaceState::new(
            &self.gas,
            to_cons(&self.gas, self.recon, &x),
        ))
    }
}

/// What one pass of pair fluxes reads; [`PairPass::flux`] is the work per pair.
struct PairPass<'a, const D: usize> {
    faces: Faces<'a, D>,
    fk: FluxKind,
    div: Divergence,
    /// Per-particle polynomial degrees.
    ppd: &'a [usize],
    /// Particles at the limited level (empty: none).
    lim: &'a [bool],
    /// Particle velocities `w_i`.
    w: &'a [Vect<D>],
    /// States per unit volume `U_i`.
    u: &'a [Cons<D>],
    /// Positions and smoothing lengths (the monomials of moving particles).
    pos: &'a [Vect<D>],
    h: &'a [f64],
}

impl<const D: usize> PairPass<'_, D> {
    /// The flux `G_ij` of pair `pr` with normal `n_ij` at face degree
    /// `k = min(PPD_i, PPD_j)` (eq. 8 with the states of eq. 10), the
    /// reconstruction's monomials evaluated at the pair's midpoint.
    #[inline(always)]
    fn flux(&self, pr: Pair, nk: &Vect<D>) -> Cons<D> {
        let f = &self.faces;
        let k = self.ppd[pr.i].min(self.ppd[pr.j]);
        let limited = k == 1 && !self.lim.is_empty() && (self.lim[pr.i] || self.lim[pr.j]);
        // A limited pair has k = 1, so k = 0 is never limited.
        let (l, r) = if k == 0 {
            (None, None)
        } else {
            let half = (self.pos[pr.j] - self.pos[pr.i]) * 0.5;
            if limited {
                let (tl, tr) = (half / self.h[pr.i], -half / self.h[pr.j]);
                (
                    f.limited(pr.i, tl.as_slice()),
                    f.limited(pr.j, tr.as_slice()),
                )
            } else {
                (
                    f.at(pr.i, k, &half, self.h[pr.i]),
                    f.at(pr.j, k, &(-half), self.h[pr.j]),
                )
            }
        };
        let l = l.as_ref().unwrap_or(&f.face[pr.i]);
        let r = r.as_ref().unwrap_or(&f.face[pr.j]);
        let wij = (self.w[pr.i] + self.w[pr.j]) * 0.5;
        let gas = &f.gas;
        let g = self.fk.of_states(gas, l, r, &wij, nk);
        // Pair quadrature (`scheme.divergence`; none by default).
        let (ui, uj) = (&self.u[pr.i], &self.u[pr.j]);
        // A limited face keeps the Richardson term of degree 1 (without it
        // the 123 problem stops converging at N = 400: docs/studies.md).
        match self.div.correction(gas, k, &l.u, &r.u, ui, uj, &wij, nk) {
            Some(c) => g + c,
            None => g,
        }
    }
}

/// Conservative state of reconstructed variables.
#[inline]
fn to_cons<const D: usize>(gas: &IdealGas, recon: ReconVars, x: &Cons<D>) -> Cons<D> {
    match recon {
        ReconVars::Conservative => *x,
        ReconVars::Primitive => gas.to_cons(&crate::solver::physics::Prim {
            rho: x.rho,
            vel: x.mom,
            p: x.energy,
        }),
    }
}

/// `X_i + Σ_{l≥1} c_l p_l(u)` (eq. 10 extended to the cubic term) with the
/// monomials `p_l` of the scaled offset `u = δ/h` evaluated here: the values of
/// [`mls::basis_values`] and their sum in basis order, bit for bit, with the
/// basis length known at compile time for every length of 1–3 dimensions.
#[inline(always)]
fn taylor_at<const D: usize>(x: Cons<D>, c: &[Cons<D>], u: &Vect<D>) -> Cons<D> {
    match c.len() {
        1 => taylor_at_fixed::<D, 1, 2>(x, c, u),
        2 => taylor_at_fixed::<D, 2, 3>(x, c, u),
        3 => taylor_at_fixed::<D, 3, 4>(x, c, u),
        5 => taylor_at_fixed::<D, 5, 6>(x, c, u),
        9 => taylor_at_fixed::<D, 9, 10>(x, c, u),
        19 => taylor_at_fixed::<D, 19, 20>(x, c, u),
        _ => {
            let mut t = [0.0; mls::MAX_BASIS_LEN];
            mls::basis_values::<D>(u, c.len() + 1, &mut t);
            taylor_loop(x, c, &t[1..])
        }
    }
}

/// [`taylor_at`] for `L = M − 1` coefficients.
#[inline(always)]
fn taylor_at_fixed<const D: usize, const L: usize, const M: usize>(
    x: Cons<D>,
    c: &[Cons<D>],
    u: &Vect<D>,
) -> Cons<D> {
    let mut t = [0.0; mls::MAX_BASIS_LEN];
    mls::basis_fixed::<D, M>(u, &mut t);
    let Some(c) = c.first_chunk::<L>() else {
        return taylor_loop(x, c, &t[1..]);
    };
    let mut v = x;
    for l in 0..L {
        v += c[l] * t[l + 1];
    }
    v
}

/// The sum `x + Σ_l c_l t_l` for any length (`t` at least as long as `c`).
fn taylor_loop<const D: usize>(x: Cons<D>, c: &[Cons<D>], t: &[f64]) -> Cons<D> {
    let mut v = x;
    for (ck, tk) in c.iter().zip(t) {
        v += *ck * *tk;
    }
    v
}

/// The DMP neighbour set 𝒱_i: among the stencil of i, the nearest particle in each
/// sector around it, paper §3.2.2 and Fig. 4: left and right in 1D; in 2D the four
/// quadrants as half-open sets that a quarter turn maps onto each other,
/// NE = {δx > 0, δy ≥ 0}, NW = {δx ≤ 0, δy > 0}, SW = {δx < 0, δy ≤ 0},
/// SE = {δx ≥ 0, δy < 0}, so the four axis neighbours of a lattice particle fall
/// one in each quadrant and the set is symmetric; in 3D the octants by sign
/// (ties to the lower octant). A coordinate of the offset smaller than `1e−9 |δ|`
/// counts as zero, so round-off in lattice positions does not move a neighbour
/// across a quadrant boundary. Ties in distance go to the lower index. The set
/// is appended to `out`. With [`DmpNeighbours::Radial`] (2D) the offsets are
/// taken in the local polar frame `(δ·e_r, δ·e_θ)` of `i` before the same
/// quadrants; with [`DmpNeighbours::Stencil`] the set is the whole stencil but `i`.
fn dmp_set<const D: usize>(
    pos: &[Vect<D>],
    i: usize,
    stencil: &[usize],
    kind: DmpNeighbours,
    out: &mut Vec<usize>,
) {
    assert!(D <= 3, "DMP sectors are defined for D ≤ 3");
    if kind == DmpNeighbours::Stencil {
        out.extend(stencil.iter().copied().filter(|&j| j != i));
        return;
    }
    // The local frame of the radial sectors: e_r along r_i, e_θ a quarter turn on.
    let frame = (kind == DmpNeighbours::Radial && D == 2).then(|| {
        let r = pos[i].norm();
        if r > 0.0 {
            (pos[i][0] / r, pos[i][1] / r)
        } else {
            (1.0, 0.0)
        }
    });
    let mut best = [(f64::INFINITY, usize::MAX); 8];
    for &j in stencil {
        if j == i {
            continue;
        }
        let mut d = pos[j] - pos[i];
        if let Some((c, s)) = frame {
            let (x, y) = (d[0], d[1]);
            d[0] = c * x + s * y;
            d[1] = -s * x + c * y;
        }
        let r2 = d.norm_squared();
        let tol = 1e-9 * r2.sqrt();
        let sgn = |x: f64| {
            if x > tol {
                1
            } else if x < -tol {
                -1
            } else {
                0
            }
        };
        let o = match D {
            1 => usize::from(d[0] > 0.0),
            2 => match (sgn(d[0]), sgn(d[1])) {
                (1, y) if y >= 0 => 0,
                (x, 1) if x <= 0 => 1,
                (-1, y) if y <= 0 => 2,
                _ => 3,
            },
            _ => (0..D).filter(|&c| sgn(d[c]) > 0).map(|c| 1 << c).sum(),
        };
        if r2 < best[o].0 || (r2 == best[o].0 && j < best[o].1) {
            best[o] = (r2, j);
        }
    }
    out.extend(
        best[..1 << D]
            .iter()
            .filter(|b| b.1 != usize::MAX)
            .map(|b| b.1),
    );
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The three DMP neighbour sets on a lattice around particles on the axes:
    /// the radial frame there is a multiple of a quarter turn of the axes,
    /// which maps the half-open quadrants onto each other, so the radial sets
    /// are the quadrant sets; the stencil set is the stencil without `i`.
    #[test]
    fn dmp_sets_of_each_kind_on_a_lattice() {
        let mut pos = Vec::new();
        for a in -3..=3 {
            for b in -3..=3 {
                pos.push(Vect::<2>::new(a as f64 * 0.1, b as f64 * 0.1));
            }
        }
        let all: Vec<usize> = (0..pos.len()).collect();
        let set = |i: usize, kind: DmpNeighbours| {
            let mut v = Vec::new();
            dmp_set(&pos, i, &all, kind, &mut v);
            v.sort_unstable();
            v
        };
        let at = |a: i32, b: i32| ((a + 3) * 7 + (b + 3)) as usize;
        for (a, b) in [(1, 0), (0, 1), (-2, 0), (0, -1), (0, 0)] {
            let i = at(a, b);
            let q = set(i, DmpNeighbours::Quadrants);
            let mut axis = vec![at(a + 1, b), at(a - 1, b), at(a, b + 1), at(a, b - 1)];
            axis.sort_unstable();
            assert_eq!(q, axis, "quadrants at ({a}, {b})");
            assert_eq!(set(i, DmpNeighbours::Radial), q, "radial at ({a}, {b})");
            assert_eq!(set(i, DmpNeighbours::Stencil).len(), pos.len() - 1);
            assert!(!set(i, DmpNeighbours::Stencil).contains(&i));
        }
        // Anywhere on the lattice the four axis neighbours are a quarter turn
        // apart, so any turned quadrants hold one each: radial = quadrants.
        for a in -2..=2 {
            for b in -2..=2 {
                let i = at(a, b);
                let q = set(i, DmpNeighbours::Quadrants);
                assert_eq!(q.len(), 4);
                assert_eq!(set(i, DmpNeighbours::Radial), q, "radial at ({a}, {b})");
            }
        }
        // Off a lattice they differ: i at (1, 1) (e_r at 45°), with neighbours
        // along the axes' diagonals of its local frame.
        let c = Vect::<2>::new(1.0, 1.0);
        let e = Vect::<2>::new(1.0, 1.0) * (0.1 / 2f64.sqrt());
        let f = Vect::<2>::new(-1.0, 1.0) * (0.1 / 2f64.sqrt());
        let pts = [
            c,
            c + e * 1.0 + f * 0.2,
            c + e * 0.3 + f * 1.0,
            c + e * 1.0 - f * 0.1,
        ];
        let idx: Vec<usize> = (0..pts.len()).collect();
        let (mut q, mut r) = (Vec::new(), Vec::new());
        dmp_set(&pts, 0, &idx, DmpNeighbours::Quadrants, &mut q);
        dmp_set(&pts, 0, &idx, DmpNeighbours::Radial, &mut r);
        q.sort_unstable();
        r.sort_unstable();
        // Radial: 1 and 2 share the first local quadrant (1 nearer), 3 is alone
        // in the fourth. Quadrants of the axes: 2 is in NW, 1 and 3 in NE (3 nearer).
        assert_eq!(r, vec![1, 3]);
        assert_eq!(q, vec![2, 3]);
    }

    /// Moving particles: a stage reuses the previous stage's fit of every
    /// particle whose stencil and smoothing length did not change (bitwise),
    /// refits the others, and ends up with the operators a fresh fit gives;
    /// a new step fits everything again.
    #[test]
    fn unchanged_stencils_reuse_the_previous_stages_fits() {
        let mut seed = 777u64;
        let mut rnd = move || {
            seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1);
            (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        let n = 10;
        let mut p = Particles::<2> {
            pos: Vec::new(),
            vol: Vec::new(),
            q: Vec::new(),
            fixed: Vec::new(),
        };
        for i in 0..n {
            for j in 0..n {
                let x = Vect::<2>::new(
                    (i as f64 + 0.5 + 0.3 * rnd()) / 10.0,
                    (j as f64 + 0.5 + 0.3 * rnd()) / 10.0,
                );
                p.pos.push(x);
                p.vol.push(0.01);
                p.q.push(Cons {
                    rho: 0.01,
                    mom: Vect::<2>::zeros(),
                    energy: 0.025,
                });
                p.fixed.push(false);
            }
        }
        let params = SchemeParams {
            degree: 2,
            ..Default::default()
        };
        let new_op = || SphAle::<2>::new(IdealGas::default(), params.clone(), Motion::Lagrangian);
        let words = |g: &Geometry<2>| -> Vec<Vec<Vec<f64>>> {
            g.ops
                .iter()
                .map(|o| o.iter().flatten().map(|op| op.to_f64s()).collect())
                .collect()
        };
        let mut op = new_op().unwrap();
        let s = op.start_stage(&p);
        let first = op.work.stencil_evaluations;
        assert!(first > 0);
        op.end_stage(s);
        // Same positions: every fit reused.
        let s = op.start_stage(&p);
        assert_eq!(op.work.stencil_evaluations, first);
        let reused = words(&s.geom);
        op.end_stage(s);
        // One particle moved by an ulp: the stencils holding it refit.
        let k = 44;
        p.pos[k][1] = f64::from_bits(p.pos[k][1].to_bits() + 1);
        let s = op.start_stage(&p);
        let refit = op.work.stencil_evaluations - first;
        let holders: u64 = (0..p.len())
            .filter(|&i| s.geom.stencil(i).contains(&k))
            .map(|i| s.geom.stencil(i).len() as u64)
            .sum();
        assert_eq!(refit, holders);
        let mut fresh = new_op().unwrap();
        let f = fresh.start_stage(&p);
        assert_eq!(words(&s.geom), words(&f.geom));
        assert_eq!(s.geom.cap, f.geom.cap);
        assert_ne!(words(&s.geom), reused);
        op.end_stage(s);
        // A new step fits everything.
        op.start_step();
        let before = op.work.stencil_evaluations;
        let _ = op.start_stage(&p);
        assert_eq!(op.work.stencil_evaluations - before, first);
    }

    /// The fit's coefficients and the reconstruction's monomials share one basis
    /// order ([`mls::basis_values`]): a cubic density on a disordered 2D cloud is
    /// reconstructed exactly (to round-off) at every pair midpoint by degree 3,
    /// and a wrong order would miss it by O(1).
    #[test]
    fn reconstruction_reproduces_a_cubic_through_the_fits_coefficients() {
        let n = 14;
        let dx = 1.0 / n as f64;
        let cubic = |x: &Vect<2>| {
            1.0 + 0.3 * x[0] - 0.2 * x[1] + 0.5 * x[0] * x[0] - 0.4 * x[0] * x[1]
                + 0.1 * x[1] * x[1]
                + 0.7 * x[0] * x[0] * x[0]
                - 0.3 * x[0] * x[0] * x[1]
                + 0.2 * x[0] * x[1] * x[1]
                - 0.6 * x[1] * x[1] * x[1]
        };
        let mut seed = 12345u64;
        let mut rnd = move || {
            seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1);
            (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        let mut p = Particles::<2> {
            pos: Vec::new(),
            vol: Vec::new(),
            q: Vec::new(),
            fixed: Vec::new(),
        };
        for i in 0..n {
            for j in 0..n {
                let x = Vect::<2>::new(
                    (i as f64 + 0.5 + 0.3 * rnd()) * dx,
                    (j as f64 + 0.5 + 0.3 * rnd()) * dx,
                );
                let v = dx * dx;
                let rho = cubic(&x);
                p.pos.push(x);
                p.vol.push(v);
                p.q.push(Cons {
                    rho: rho * v,
                    mom: Vect::<2>::zeros(),
                    energy: 2.5 * v,
                });
                p.fixed.push(false);
            }
        }
        let params = SchemeParams {
            degree: 3,
            ..Default::default()
        };
        let mut op = SphAle::<2>::new(IdealGas::default(), params, Motion::Lagrangian).unwrap();
        let mut s = op.start_stage(&p);
        let need = vec![true; p.len()];
        op.ensure_coefficients(&mut s, 3, &need, &p.pos);
        let mut checked = 0;
        let mut worst: f64 = 0.0;
        for pr in &s.geom.pairs.pairs {
            for (a, b) in [(pr.i, pr.j), (pr.j, pr.i)] {
                if s.geom.cap[a] < 3 || !s.have[3][a] {
                    continue;
                }
                let half = (p.pos[b] - p.pos[a]) * 0.5;
                let faces = Faces::new(&s, op.gas, ReconVars::Conservative);
                let got = faces.at(a, 3, &half, s.geom.h[a]).unwrap().u.rho;
                worst = worst.max((got - cubic(&(p.pos[a] + half))).abs());
                checked += 1;
            }
        }
        assert!(checked > 1000, "{checked} faces checked");
        assert!(worst < 1e-10, "largest error {worst:e}");
        // Degree 1 misses the cubic: the check can fail.
        op.ensure_coefficients(&mut s, 1, &need, &p.pos);
        let pr = s.geom.pairs.pairs[s.geom.pairs.pairs.len() / 2];
        let half = (p.pos[pr.j] - p.pos[pr.i]) * 0.5;
        let faces = Faces::new(&s, op.gas, ReconVars::Conservative);
        let lin = faces
            .at(pr.i, 1, &half, s.geom.h[pr.i])
            .map_or(s.x[pr.i].rho, |f| f.u.rho);
        assert!((lin - cubic(&(p.pos[pr.i] + half))).abs() > 1e-6);
    }
}
