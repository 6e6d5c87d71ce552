//! The MOOD detector chain (paper §3.2 and Fig. 3, SCHEME.md §4): the criteria
//! that decide whether a particle's high-order candidate is accepted, each a
//! named [`Detector`] with its own settings, applied in the order of the
//! scheme's `detectors` setting, and their named [`Outcome`]s.
//!
//! The chain looks only at plain data ([`Candidate`]): the stage-start states
//! and positions, the candidate particles and each particle's DMP neighbour set
//! 𝒱_i, so it does not depend on the operator that produced the candidate.
//!
//! Adding a detector: a variant of [`Detector`] (its doc comment states the
//! criterion, the paper's equation and the settings it reads), its arm in
//! [`DetectorChain::examine`], an [`Outcome`] and its count in
//! [`MoodStats::count`] — all in this file —, the counter's field in
//! [`MoodStats`] (in `crate::solver::particles`, so that the time loop reads
//! the statistics without importing MOOD) and its entry in `docs/scenes.md`.

pub use crate::solver::particles::MoodStats;
use crate::solver::particles::Particles;
use crate::solver::physics::{Cons, IdealGas, Vect};
use serde::{Deserialize, Serialize};

/// Variables the DMP detector bounds (paper eq. 16 uses the density).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum DmpVar {
    /// Density `ρ`.
    Rho,
    /// Pressure `p`.
    P,
    /// Velocity `u`, each of its `D` components bounded separately (a
    /// robustness addition, not in the paper; issue 15).
    U,
    /// Specific internal energy `ε = p/((γ − 1) ρ)` (a robustness addition,
    /// not in the paper; issue 15).
    E,
}

impl DmpVar {
    /// Number of scalar values the variable bounds in `D` dimensions (`D` for
    /// the velocity, 1 otherwise).
    #[inline]
    pub fn components<const D: usize>(self) -> usize {
        match self {
            DmpVar::U => D,
            _ => 1,
        }
    }

    /// Scalar `k` (`0..components()`) of the variable in a state per unit volume.
    #[inline]
    pub fn of<const D: usize>(self, gas: &IdealGas, u: &Cons<D>, k: usize) -> f64 {
        match self {
            DmpVar::Rho => u.rho,
            DmpVar::P => gas.pressure(u),
            DmpVar::U => u.mom[k] / u.rho,
            DmpVar::E => gas.pressure(u) / ((gas.gamma - 1.0) * u.rho),
        }
    }
}

/// Which candidates the MOOD loop examines again after a neighbour's degree was
/// lowered (SCHEME.md §4, step 2; see `docs/scenes.md`, `scheme.mood_loop`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum MoodLoop {
    /// The paper's loop (§3.1): every candidate that changed is examined again,
    /// so every accepted state passed the whole detector chain. It terminates
    /// (each particle is lowered at most `d_max` times: at most `1 + d_max·N`
    /// passes) but has no bound of `d_max + 1` passes: a neighbour whose
    /// candidate changed can fail at a later pass.
    #[default]
    Recheck,
    /// Bounded loop: pass `p` examines only the particles lowered at pass `p − 1`;
    /// a candidate that changed only because a neighbour was lowered is kept
    /// without a new examination (counted as `unchecked`; the end-of-stage
    /// admissibility check still applies). With the schedule rule the loop ends
    /// after at most `len(cascade)` passes (`d_max + 1` for the default cascade,
    /// fewer for a shorter one).
    Bounded,
}

impl MoodLoop {
    /// True for the default (used to keep default scenes' serialisation unchanged).
    pub fn is_default(&self) -> bool {
        *self == MoodLoop::default()
    }
}

/// One detector of the chain (`scheme.detectors`, by its kebab-case name).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Detector {
    /// Physical admissibility (PAD, paper §3.2.1): the candidate is finite with
    /// `ρ > 0`, `p > 0` and `V > 0`; otherwise the particle's degree is lowered
    /// ([`Outcome::Pad`]). No settings.
    Pad,
    /// Region (Lagrangian motion only; SCHEME.md §4): the candidate position must
    /// lie in the convex hull of the stage-start positions of the particle and
    /// its DMP neighbours 𝒱_i (`scheme.region_frame = "start"`, the paper
    /// preset's reading; `"moving"`: of 𝒱_i's candidate positions, see
    /// [`RegionFrame`]); otherwise the particle drops straight to the
    /// parachute ([`Outcome::Region`]). Inactive for fixed particles.
    Region,
    /// Discrete maximum principle (paper §3.2.2, eq. 16): each variable of
    /// `scheme.dmp_vars` of the candidate lies in `[m, M]`, `m = min` and
    /// `M = max` of the stage-start values over the particle and 𝒱_i;
    /// otherwise the degree is lowered ([`Outcome::Dmp`]), unless a
    /// [`Detector::Plateau`] or [`Detector::Smooth`] in the chain releases it.
    /// Relaxed (Diot, Clain & Loubère 2012, §3.1; not in the paper), the range
    /// is `[m − δ, M + δ]` with `δ = max(ε_r (M − m), ε_a max(|m|, |M|))`,
    /// `ε_r = scheme.dmp_relax`, `ε_a = scheme.dmp_floor` (both 0 by default:
    /// eq. 16 exactly; [`dmp_range`]); with `scheme.relax_rotation` φ_c > 0
    /// only at [`rotation_dominated`] particles.
    Dmp,
    /// Plateau (paper §3.2.3): releases a DMP failure when the candidate is flat
    /// around the particle, `|φ_i − φ_j| ≤ ε_P` for every `j ∈ 𝒱_i` with the
    /// absolute threshold `scheme.plateau_eps`, or, with the relative threshold
    /// ε_R = `scheme.plateau_rel` > 0, `|φ_i − φ_j| ≤ max(ε_P, ε_R max(|φ_i|, |φ_j|))`
    /// ([`Outcome::Plateau`]). It acts
    /// on the DMP's failures, so it needs a `dmp` before it in the chain.
    Plateau,
    /// Smooth extremum (opt-in, not in the paper; issue 18): releases a DMP
    /// failure where the candidate's curvatures at the particle and its DMP
    /// neighbours have the same sign and comparable magnitude, in the spirit of
    /// the "u2" criterion of Diot, Clain & Loubère 2012
    /// ([`crate::solver::mood::smooth`]; [`Outcome::Smooth`]). It acts on the
    /// DMP's failures, so it needs a `dmp` before it in the chain.
    Smooth,
    /// Shock sensor (a robustness addition, not in the paper; issue 15): the
    /// particle drops straight to the parachute ([`Outcome::Shock`]) when the
    /// stage-start data show a compressive pressure jump between it and a
    /// member `j` of 𝒱_i: `(u_j − u_i)·(r_j − r_i) < 0` and
    /// `|p_j − p_i| > κ min(p_i, p_j)` with `κ = scheme.shock_jump`. It reads
    /// only stage-start data, so it acts as an a priori limiter at shocks:
    /// Vila's first-order flux there, the high-order one elsewhere. With
    /// `scheme.shock_smooth` the particle is flagged only if, besides the
    /// jump, its stage-start pressure is not smooth by the u2 curvature test
    /// of Diot, Clain & Loubère 2012 over `{i} ∪ 𝒱_i`
    /// ([`crate::solver::mood::smooth::smooth_curvatures`] on the curvatures of
    /// the stage-start pressure at the stage-start positions). With
    /// `scheme.shock_ducros` θ_c > 0 it flags only [`compression_dominated`]
    /// particles (Ducros et al. 1999: divergence against curl of the
    /// stage-start velocity gradient).
    Shock,
}

/// The ordered detector chain (`scheme.detectors`). Default: the paper's chain
/// PAD → region → DMP → plateau (Fig. 3).
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(transparent)]
pub struct DetectorChain(pub Vec<Detector>);

impl Default for DetectorChain {
    fn default() -> Self {
        Self::paper()
    }
}

/// The outcome of the chain for one candidate.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Outcome {
    /// Every detector accepted it.
    Accepted,
    /// The DMP failed and the plateau detector released it (accepted).
    Plateau,
    /// The DMP failed and the smooth-extremum detector released it (accepted).
    Smooth,
    /// PAD rejected it: lower the degree along the cascade.
    Pad,
    /// The region detector rejected it: drop to the parachute (degree 0).
    Region,
    /// The DMP rejected it: lower the degree along the cascade.
    Dmp,
    /// The shock sensor flagged it: drop to the parachute (degree 0).
    Shock,
}

impl Outcome {
    /// True when the candidate stands.
    pub fn accepted(self) -> bool {
        matches!(self, Outcome::Accepted | Outcome::Plateau | Outcome::Smooth)
    }
}

/// Which positions the region detector (moving particles, SCHEME.md §4) spans
/// its region with (`scheme.region_frame`; not in the paper's text, which says
/// "the region spanned by 𝒱_i" without naming a time).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum RegionFrame {
    /// The stage-start positions of the particle and 𝒱_i: a particle that moves
    /// farther than its neighbours' spacing in one step leaves the region even
    /// when its neighbours moved with it (a uniform translation trips it).
    Start,
    /// The candidate positions of 𝒱_i and the particle's stage-start position
    /// carried by the mean displacement of the moving members of 𝒱_i (the
    /// neighbourhood's own frame):
    /// the test trips when the particle overtakes its neighbours, not when the
    /// neighbourhood moves as a whole. Reduces to `start` when 𝒱_i does not move.
    Moving,
}

/// What a detector sees: the gas, the stage-start states and positions, the
/// candidate particles and the DMP neighbour sets 𝒱_i.
pub struct Candidate<'a, const D: usize> {
    /// Gas law.
    pub gas: &'a IdealGas,
    /// Stage-start states per unit volume `U_i`.
    pub start_u: &'a [Cons<D>],
    /// Stage-start positions.
    pub start_pos: &'a [Vect<D>],
    /// The candidate particles.
    pub cand: &'a Particles<D>,
    /// DMP neighbour sets 𝒱_i (CSR offsets into `dmp`, `n + 1` of them; empty
    /// when no particle has a set).
    pub dmp_start: &'a [usize],
    /// DMP set members.
    pub dmp: &'a [usize],
    /// Particles move (the region detector applies).
    pub lagrangian: bool,
    /// The positions the region detector spans its region with.
    pub region_frame: RegionFrame,
    /// Variables of the DMP.
    pub dmp_vars: &'a [DmpVar],
    /// Plateau threshold ε_P.
    pub plateau_eps: f64,
    /// Relative plateau threshold ε_R (0: the paper's absolute test).
    pub plateau_rel: f64,
    /// Relative pressure jump κ of the shock sensor.
    pub shock_jump: f64,
    /// Relative relaxation ε_r of the DMP range ([`dmp_range`]; 0: eq. 16).
    pub dmp_relax: f64,
    /// Absolute-scale floor ε_a of the DMP relaxation ([`dmp_range`]; 0: eq. 16).
    pub dmp_floor: f64,
    /// The shock sensor spares particles whose stage-start pressure passes the
    /// u2 curvature test ([`Detector::Shock`]).
    pub shock_smooth: bool,
    /// Compression gate θ_c of the shock sensor ([`compression_dominated`]; 0: off).
    pub shock_ducros: f64,
    /// Rotation gate φ_c of the DMP relaxation ([`rotation_dominated`]; 0: off).
    pub relax_rotation: f64,
}

impl<const D: usize> Candidate<'_, D> {
    /// The DMP neighbour set 𝒱_i of particle `i`.
    pub fn dmp_set(&self, i: usize) -> &[usize] {
        if self.dmp_start.is_empty() {
            return &[];
        }
        &self.dmp[self.dmp_start[i]..self.dmp_start[i + 1]]
    }
}

impl DetectorChain {
    /// The paper's chain: `[pad, region, dmp, plateau]`.
    pub fn paper() -> Self {
        Self(vec![
            Detector::Pad,
            Detector::Region,
            Detector::Dmp,
            Detector::Plateau,
        ])
    }

    /// True for the default chain (kept out of serialised scenes).
    pub fn is_default(&self) -> bool {
        *self == Self::default()
    }

    /// Each detector at most once, and `plateau` only after `dmp`.
    pub fn validate(&self) -> Result<(), String> {
        for (k, d) in self.0.iter().enumerate() {
            if self.0[..k].contains(d) {
                return Err(format!("{d:?} appears twice in {:?}", self.0));
            }
            if *d == Detector::Plateau && !self.0[..k].contains(&Detector::Dmp) {
                return Err(format!(
                    "`plateau` releases DMP failures and needs `dmp` before it, got {:?}",
                    self.0
                ));
            }
            if *d == Detector::Smooth && !self.0[..k].contains(&Detector::Dmp) {
                return Err(format!(
                    "`smooth` releases DMP failures and needs `dmp` before it, got {:?}",
                    self.0
                ));
            }
        }
        Ok(())
    }

    /// Runs the chain on particle `i`'s candidate (paper Fig. 3): the first
    /// detector that rejects it decides.
    pub fn examine<const D: usize>(&self, c: &Candidate<'_, D>, i: usize) -> Outcome {
        let release = self.0.contains(&Detector::Plateau);
        let smooth = self.0.contains(&Detector::Smooth);
        let mut released = false;
        let mut smooth_released = false;
        // The velocity-gradient split, computed at most once per candidate and
        // only if a gate asks for it (stage-start data: the same for every pass).
        let split = std::cell::OnceCell::new();
        let split = || *split.get_or_init(|| ducros(c, i));
        // Relaxed bounds, if any, and with φ_c > 0 only where rotation
        // dominates the velocity gradient.
        let relaxes = || {
            (c.dmp_relax > 0.0 || c.dmp_floor > 0.0)
                && (c.relax_rotation <= 0.0 || rotating(split(), c.relax_rotation))
        };
        for det in &self.0 {
            match det {
                Detector::Pad => {
                    if !admissible(c.gas, &c.cand.q[i], c.cand.vol[i]) {
                        return Outcome::Pad;
                    }
                }
                Detector::Region => {
                    if c.lagrangian {
                        // At most 2^D sector neighbours and the particle itself
                        // (on the stack); a whole-stencil set (`dmp_neighbours =
                        // "stencil"`) can be larger (on the heap).
                        let set = c.dmp_set(i);
                        let mut stack = [Vect::<D>::zeros(); 9];
                        let mut heap = Vec::new();
                        let pts: &mut [Vect<D>] = if set.len() < stack.len() {
                            &mut stack[..=set.len()]
                        } else {
                            heap.resize(set.len() + 1, Vect::<D>::zeros());
                            &mut heap
                        };
                        match c.region_frame {
                            RegionFrame::Start => {
                                for (q, &j) in pts.iter_mut().zip(set) {
                                    *q = c.start_pos[j];
                                }
                                pts[set.len()] = c.start_pos[i];
                            }
                            RegionFrame::Moving => {
                                // The neighbours where they go, and the
                                // particle's start carried with the moving
                                // ones (fixed ghosts do not move).
                                let mut shift = Vect::<D>::zeros();
                                let mut moving = 0usize;
                                for (q, &j) in pts.iter_mut().zip(set) {
                                    *q = c.cand.pos[j];
                                    if !c.cand.fixed[j] {
                                        shift += c.cand.pos[j] - c.start_pos[j];
                                        moving += 1;
                                    }
                                }
                                if moving > 0 {
                                    shift /= moving as f64;
                                }
                                pts[set.len()] = c.start_pos[i] + shift;
                            }
                        }
                        if !inside_hull(&c.cand.pos[i], pts) {
                            return Outcome::Region;
                        }
                    }
                }
                Detector::Dmp => {
                    let set = c.dmp_set(i);
                    let ui = c.cand.q[i] * (1.0 / c.cand.vol[i]);
                    for (var, k) in c
                        .dmp_vars
                        .iter()
                        .flat_map(|&v| (0..v.components::<D>()).map(move |k| (v, k)))
                    {
                        let vi = var.of(c.gas, &ui, k);
                        let v0 = var.of(c.gas, &c.start_u[i], k);
                        let (mut lo, mut hi) = (v0, v0);
                        for &j in set {
                            let vj = var.of(c.gas, &c.start_u[j], k);
                            lo = lo.min(vj);
                            hi = hi.max(vj);
                        }
                        // Outside eq. 16's range, the relaxed one (which
                        // contains it) decides, where the gate lets it; the
                        // smooth release measures the excess beyond it.
                        if vi < lo || vi > hi {
                            let (lo, hi) = if relaxes() {
                                dmp_range(lo, hi, c.dmp_relax, c.dmp_floor)
                            } else {
                                (lo, hi)
                            };
                            if !(vi < lo || vi > hi) {
                                continue;
                            }
                            let flat = release
                                && set.iter().all(|&j| {
                                    let uj = c.cand.q[j] * (1.0 / c.cand.vol[j]);
                                    let vj = var.of(c.gas, &uj, k);
                                    (vi - vj).abs()
                                        <= c.plateau_eps.max(c.plateau_rel * vi.abs().max(vj.abs()))
                                });
                            if flat {
                                released = true;
                            } else if smooth
                                && crate::solver::mood::smooth::smooth_extremum(
                                    &c.cand.pos,
                                    &crate::solver::mood::smooth::Csr {
                                        start: c.dmp_start,
                                        flat: c.dmp,
                                    },
                                    &|l| var.of(c.gas, &(c.cand.q[l] * (1.0 / c.cand.vol[l])), k),
                                    i,
                                    if vi > hi { vi - hi } else { vi - lo },
                                )
                            {
                                smooth_released = true;
                            } else {
                                return Outcome::Dmp;
                            }
                        }
                    }
                }
                // Act through the DMP arm above.
                Detector::Plateau | Detector::Smooth => {}
                Detector::Shock => {
                    if shocked(c, i, &split) {
                        return Outcome::Shock;
                    }
                }
            }
        }
        if released {
            Outcome::Plateau
        } else if smooth_released {
            Outcome::Smooth
        } else {
            Outcome::Accepted
        }
    }
}

/// The range of the (relaxed) DMP from the stage-start extremes `m = lo`,
/// `M = hi` (Diot, Clain & Loubère 2012, §3.1):
///
/// ```text
///     [m − δ, M + δ],   δ = max(ε_r (M − m), ε_a max(|m|, |M|)),
/// ```
///
/// `ε_r = relax` (`scheme.dmp_relax`), `ε_a = floor` (`scheme.dmp_floor`).
/// With both 0 the range is `[m, M]` as given, bit for bit (paper eq. 16).
#[inline]
pub fn dmp_range(lo: f64, hi: f64, relax: f64, floor: f64) -> (f64, f64) {
    if relax == 0.0 && floor == 0.0 {
        return (lo, hi);
    }
    let delta = (relax * (hi - lo)).max(floor * lo.abs().max(hi.abs()));
    (lo - delta, hi + delta)
}

/// The shock sensor's criterion ([`Detector::Shock`]) on the stage-start data
/// of particle `i` and its DMP neighbours: a compressive pressure jump above κ
/// and, with `shock_smooth`, a stage-start pressure that fails the u2
/// curvature test, and with `shock_ducros` a compression-dominated velocity
/// gradient (`split`: [`ducros`] of `i`).
fn shocked<const D: usize>(
    c: &Candidate<'_, D>,
    i: usize,
    split: &dyn Fn() -> Option<(f64, f64, f64)>,
) -> bool {
    let ui = &c.start_u[i];
    let pi = c.gas.pressure(ui);
    let vi = ui.mom * (1.0 / ui.rho);
    let jump = c.dmp_set(i).iter().any(|&j| {
        let uj = &c.start_u[j];
        let pj = c.gas.pressure(uj);
        let dv = uj.mom * (1.0 / uj.rho) - vi;
        let dx = c.start_pos[j] - c.start_pos[i];
        dv.dot(&dx) < 0.0 && (pj - pi).abs() > c.shock_jump * pi.min(pj)
    });
    jump && !(c.shock_smooth && smooth_pressure(c, i))
        && (c.shock_ducros <= 0.0 || compressing(split(), c.shock_ducros))
}

/// Scale of the velocity-gradient floor in [`ducros`]: a gradient below
/// `DUCROS_FLOOR · c_i / Δ_i` counts as neither compression nor rotation.
pub const DUCROS_FLOOR: f64 = 1e-7;

/// The velocity-gradient split of particle `i` (after Ducros et al., J.
/// Comput. Phys. 152, 1999) from its stage-start data: the gradient `G`, least
/// squares over `{i} ∪ 𝒱_i` (`G = Σ Δu ⊗ Δx · (Σ Δx ⊗ Δx)⁻¹`), gives `d = tr G`
/// (the divergence), `|ω|²` (the squared curl, 0 in 1D) and
///
/// ```text
///     θ = d² / (d² + |ω|² + f²),   φ = |ω|² / (d² + |ω|² + f²),
///     f = DUCROS_FLOOR · c_i / Δ_i,
/// ```
///
/// `c_i` the sound speed, `Δ_i` the mean distance to the set: `(d, θ, φ)`.
/// `None` for an empty set or an exactly singular fit (`Σ Δx ⊗ Δx` not
/// invertible; a nearly collinear set is not caught and gives a large `G`).
/// With `None` the particle is neither compression- nor rotation-dominated:
/// the gated sensor does not fire and the gated relaxation is withheld.
pub fn ducros<const D: usize>(c: &Candidate<'_, D>, i: usize) -> Option<(f64, f64, f64)> {
    use nalgebra::SMatrix;
    let set = c.dmp_set(i);
    if set.is_empty() {
        return None;
    }
    let ui = &c.start_u[i];
    let vi = ui.mom * (1.0 / ui.rho);
    let mut a = SMatrix::<f64, D, D>::zeros();
    let mut b = SMatrix::<f64, D, D>::zeros();
    let mut dist = 0.0;
    for &j in set {
        let dx = c.start_pos[j] - c.start_pos[i];
        let uj = &c.start_u[j];
        let dv = uj.mom * (1.0 / uj.rho) - vi;
        a += dx * dx.transpose();
        b += dv * dx.transpose();
        dist += dx.norm();
    }
    let g = b * a.try_inverse()?;
    let d = g.trace();
    let mut w2 = 0.0;
    for k in 0..D {
        for l in k + 1..D {
            w2 += (g[(k, l)] - g[(l, k)]).powi(2);
        }
    }
    let delta = dist / set.len() as f64;
    let cs = c.gas.sound_speed(ui.rho, c.gas.pressure(ui));
    let total = d * d + w2 + (DUCROS_FLOOR * cs / delta).powi(2);
    Some((d, d * d / total, w2 / total))
}

/// Compression-dominated (`scheme.shock_ducros` θ_c > 0): [`ducros`] gives
/// `d < 0` and `θ > θ_c`. With θ_c > 0 the shock sensor flags only such
/// particles.
pub fn compression_dominated<const D: usize>(c: &Candidate<'_, D>, i: usize) -> bool {
    compressing(ducros(c, i), c.shock_ducros)
}

/// `d < 0` and `θ > θ_c` for a split of [`ducros`].
fn compressing(split: Option<(f64, f64, f64)>, theta_c: f64) -> bool {
    matches!(split, Some((d, t, _)) if d < 0.0 && t > theta_c)
}

/// `φ > φ_c` for a split of [`ducros`].
fn rotating(split: Option<(f64, f64, f64)>, phi_c: f64) -> bool {
    matches!(split, Some((_, _, f)) if f > phi_c)
}

/// Rotation-dominated (`scheme.relax_rotation` φ_c > 0): [`ducros`] gives
/// `φ > φ_c`. With φ_c > 0 the DMP relaxation applies only to such particles
/// (never in 1D, where `ω = 0`).
pub fn rotation_dominated<const D: usize>(c: &Candidate<'_, D>, i: usize) -> bool {
    rotating(ducros(c, i), c.relax_rotation)
}

/// The u2 curvature test of Diot, Clain & Loubère 2012 on the stage-start
/// pressure: the curvatures at the stage-start positions of `i` and of each
/// member of 𝒱_i ([`smooth::curvatures`]) pass [`smooth::smooth_curvatures`]
/// (per axis of one sign within a factor 2, or negligible). A failed fit
/// counts as not smooth.
fn smooth_pressure<const D: usize>(c: &Candidate<'_, D>, i: usize) -> bool {
    use crate::solver::mood::smooth;
    if c.dmp_start.is_empty() {
        return false;
    }
    let sets = smooth::Csr {
        start: c.dmp_start,
        flat: c.dmp,
    };
    let p = |l: usize| c.gas.pressure(&c.start_u[l]);
    let mut chi: Vec<[f64; D]> = Vec::with_capacity(c.dmp_set(i).len() + 1);
    for j in std::iter::once(i).chain(c.dmp_set(i).iter().copied()) {
        match smooth::curvatures(c.start_pos, &sets, &p, j) {
            Some(x) => chi.push(x),
            None => return false,
        }
    }
    smooth::smooth_curvatures(&chi)
}

impl MoodStats {
    /// Counts one detector outcome (accepted candidates count nothing).
    pub fn count(&mut self, o: Outcome) {
        match o {
            Outcome::Accepted => {}
            Outcome::Plateau => self.plateau += 1,
            Outcome::Smooth => self.smooth += 1,
            Outcome::Pad => self.pad += 1,
            Outcome::Region => self.region += 1,
            Outcome::Dmp => self.dmp += 1,
            Outcome::Shock => self.shock += 1,
        }
    }
}

/// Physical admissibility (PAD, paper §3.2.1): finite, `ρ > 0`, `p > 0`, `V > 0`.
pub fn admissible<const D: usize>(gas: &IdealGas, q: &Cons<D>, vol: f64) -> bool {
    if !(vol.is_finite() && vol > 0.0 && q.is_finite()) {
        return false;
    }
    let u = *q * (1.0 / vol);
    u.rho > 0.0 && gas.pressure(&u) > 0.0 && gas.pressure(&u).is_finite()
}

/// Is `x` inside the convex hull of `pts` (1D: the interval; 2D: the polygon;
/// 3D: the bounding box, a documented simplification)?
fn inside_hull<const D: usize>(x: &Vect<D>, pts: &[Vect<D>]) -> bool {
    let tol = 1e-12;
    if D != 2 {
        return (0..D).all(|d| {
            let lo = pts.iter().map(|p| p[d]).fold(f64::INFINITY, f64::min);
            let hi = pts.iter().map(|p| p[d]).fold(f64::NEG_INFINITY, f64::max);
            x[d] >= lo - tol * (hi - lo).abs().max(1e-300)
                && x[d] <= hi + tol * (hi - lo).abs().max(1e-300)
        });
    }
    // Monotone chain on the points (2^D + 1 of them with the quadrant sets).
    let p: Vec<(f64, f64)> = pts.iter().map(|v| (v[0], v[1])).collect();
    let cross = |o: (f64, f64), a: (f64, f64), b: (f64, f64)| {
        (a.0 - o.0) * (b.1 - o.1) - (a.1 - o.1) * (b.0 - o.0)
    };
    let mut sorted = p.clone();
    sorted.sort_by(|a, b| a.partial_cmp(b).unwrap());
    sorted.dedup();
    if sorted.len() < 3 {
        return sorted.len() == 1
            && (sorted[0].0 - x[0]).abs() < 1e-300
            && (sorted[0].1 - x[1]).abs() < 1e-300;
    }
    // Monotone chain hull.
    let mut hull: Vec<(f64, f64)> = Vec::new();
    for pass in 0..2 {
        let start = hull.len();
        let iter: Vec<(f64, f64)> = if pass == 0 {
            sorted.clone()
        } else {
            sorted.iter().rev().cloned().collect()
        };
        for q in iter {
            while hull.len() >= start + 2
                && cross(hull[hull.len() - 2], hull[hull.len() - 1], q) <= 0.0
            {
                hull.pop();
            }
            hull.push(q);
        }
        hull.pop();
    }
    if hull.len() < 3 {
        return false;
    }
    let scale = hull
        .iter()
        .map(|h| (h.0 - hull[0].0).abs() + (h.1 - hull[0].1).abs())
        .fold(0.0, f64::max);
    let xp = (x[0], x[1]);
    (0..hull.len()).all(|k| cross(hull[k], hull[(k + 1) % hull.len()], xp) >= -tol * scale * scale)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A candidate of the given particles with the thresholds the tests
    /// share (Eulerian, the start frame, the DMP on ρ, the absolute plateau
    /// 1e-15, κ = 0.1, nothing relaxed); tests change fields with `..`.
    fn candidate<'a, const D: usize>(
        gas: &'a IdealGas,
        start_u: &'a [Cons<D>],
        start_pos: &'a [Vect<D>],
        cand: &'a Particles<D>,
        dmp_start: &'a [usize],
        dmp: &'a [usize],
    ) -> Candidate<'a, D> {
        Candidate {
            gas,
            start_u,
            start_pos,
            cand,
            dmp_start,
            dmp,
            lagrangian: false,
            region_frame: RegionFrame::Start,
            dmp_vars: &[DmpVar::Rho],
            plateau_rel: 0.0,
            plateau_eps: 1e-15,
            shock_jump: 0.1,
            dmp_relax: 0.0,
            dmp_floor: 0.0,
            shock_smooth: false,
            shock_ducros: 0.0,
            relax_rotation: 0.0,
        }
    }

    /// The region detector in its two frames on a 3 × 3 patch of unit spacing
    /// (the centre's 𝒱 its four quadrant neighbours): a translation of the
    /// whole patch by 1.5 spacings trips the `start` frame (the centre leaves
    /// the hull of the neighbours' start positions) and not the `moving` one;
    /// the centre overtaking its east neighbour trips both.
    #[test]
    fn the_moving_region_frame_ignores_a_translation_and_sees_an_overtaking() {
        let gas = IdealGas::new(1.4).unwrap();
        let pos: Vec<Vect<2>> = (0..9)
            .map(|k| Vect::<2>::new((k % 3) as f64, (k / 3) as f64))
            .collect();
        // Particle 4 is the centre; 𝒱_4 = {0, 2, 6, 8} (NE, NW, SW, SE corners).
        let dmp_start = [0, 0, 0, 0, 0, 4, 4, 4, 4, 4];
        let dmp = [0, 2, 6, 8];
        let start: Vec<Cons<2>> = vec![
            Cons {
                rho: 1.0,
                mom: Vect::<2>::zeros(),
                energy: 2.5,
            };
            9
        ];
        let examine = |frame: RegionFrame, moved: &[Vect<2>]| {
            let cand = Particles::<2> {
                pos: moved.to_vec(),
                vol: vec![1.0; 9],
                q: start.clone(),
                fixed: vec![false; 9],
            };
            let c = Candidate {
                lagrangian: true,
                region_frame: frame,
                ..candidate(&gas, &start, &pos, &cand, &dmp_start, &dmp)
            };
            DetectorChain(vec![Detector::Region]).examine(&c, 4)
        };
        let shift = Vect::<2>::new(1.5, 0.25);
        let translated: Vec<Vect<2>> = pos.iter().map(|x| x + shift).collect();
        assert_eq!(examine(RegionFrame::Start, &translated), Outcome::Region);
        assert_eq!(examine(RegionFrame::Moving, &translated), Outcome::Accepted);
        // Only the centre moves, past its east neighbours' column.
        let mut overtaking = pos.clone();
        overtaking[4] = Vect::<2>::new(2.5, 1.0);
        assert_eq!(examine(RegionFrame::Start, &overtaking), Outcome::Region);
        assert_eq!(examine(RegionFrame::Moving, &overtaking), Outcome::Region);
        // Nothing moves: both frames accept.
        assert_eq!(examine(RegionFrame::Start, &pos), Outcome::Accepted);
        assert_eq!(examine(RegionFrame::Moving, &pos), Outcome::Accepted);
    }

    #[test]
    fn the_shock_sensor_flags_compressive_pressure_jumps_only() {
        use crate::solver::physics::Prim;
        let gas = IdealGas::new(1.4).unwrap();
        // Three particles at x = 0, 1, 2; states (ρ, u, p) per unit volume.
        let cons = |rho: f64, u: f64, p: f64| {
            gas.to_cons(&Prim {
                rho,
                vel: Vect::<1>::new(u),
                p,
            })
        };
        let pos = vec![
            Vect::<1>::new(0.0),
            Vect::<1>::new(1.0),
            Vect::<1>::new(2.0),
        ];
        // 𝒱 = {1}, {0, 2}, {1} in compressed rows.
        let dmp_start = [0, 1, 3, 4];
        let dmp = [1, 0, 2, 1];
        let run = |u: [f64; 3], p: [f64; 3]| {
            let start: Vec<Cons<1>> = (0..3).map(|k| cons(1.0, u[k], p[k])).collect();
            let cand = Particles::<1> {
                pos: pos.clone(),
                vol: vec![1.0; 3],
                q: start.clone(),
                fixed: vec![false; 3],
            };
            let c = Candidate {
                lagrangian: true,
                ..candidate(&gas, &start, &pos, &cand, &dmp_start, &dmp)
            };
            let chain = DetectorChain(vec![Detector::Shock]);
            (0..3).map(|i| chain.examine(&c, i)).collect::<Vec<_>>()
        };
        // Converging flow across a jump of 2 in p: particles 1 and 2 flagged, 0 not.
        assert_eq!(
            run([0.0, 1.0, -1.0], [1.0, 1.0, 2.0]),
            vec![Outcome::Accepted, Outcome::Shock, Outcome::Shock]
        );
        // The same jump in an expanding flow (a rarefaction): nothing flagged.
        assert_eq!(
            run([0.0, -1.0, 1.0], [1.0, 1.0, 2.0]),
            vec![Outcome::Accepted; 3]
        );
        // Compression with a jump below κ = 0.1: nothing flagged.
        assert_eq!(
            run([0.0, 1.0, -1.0], [1.0, 1.0, 1.05]),
            vec![Outcome::Accepted; 3]
        );
    }

    /// A 1D row of `n` particles at x = 0, 1, …, with the left/right DMP sets.
    fn row(n: usize) -> (Vec<Vect<1>>, Vec<usize>, Vec<usize>) {
        let pos = (0..n).map(|k| Vect::<1>::new(k as f64)).collect();
        let (mut start, mut flat) = (vec![0], Vec::new());
        for k in 0..n {
            if k > 0 {
                flat.push(k - 1);
            }
            if k + 1 < n {
                flat.push(k + 1);
            }
            start.push(flat.len());
        }
        (pos, start, flat)
    }

    /// The DMP on ρ of particle 1 (set {0, 2}) with stage-start densities
    /// `start` and candidate density `cand` at particle 1, relaxed by (ε_r, ε_a).
    fn dmp_outcome(start: [f64; 3], cand: f64, relax: f64, floor: f64) -> Outcome {
        use crate::solver::physics::Prim;
        let gas = IdealGas::new(1.4).unwrap();
        let (pos, dmp_start, dmp) = row(3);
        let cons = |rho: f64| {
            gas.to_cons(&Prim {
                rho,
                vel: Vect::<1>::new(0.0),
                p: 1.0,
            })
        };
        let start_u: Vec<Cons<1>> = start.iter().map(|&r| cons(r)).collect();
        let mut q = start_u.clone();
        q[1] = cons(cand);
        let cand = Particles::<1> {
            pos: pos.clone(),
            vol: vec![1.0; 3],
            q,
            fixed: vec![false; 3],
        };
        let c = Candidate {
            dmp_relax: relax,
            dmp_floor: floor,
            ..candidate(&gas, &start_u, &pos, &cand, &dmp_start, &dmp)
        };
        DetectorChain(vec![Detector::Dmp]).examine(&c, 1)
    }

    #[test]
    fn the_relaxed_dmp_widens_the_range_by_its_share_and_its_floor() {
        use Outcome::{Accepted, Dmp};
        // m = 1, M = 3: M − m = 2, max(|m|, |M|) = 3.
        let s = [1.0, 2.0, 3.0];
        // ε = 0: eq. 16 exactly, [1, 3].
        assert_eq!(dmp_outcome(s, 3.0, 0.0, 0.0), Accepted);
        assert_eq!(dmp_outcome(s, 1.0, 0.0, 0.0), Accepted);
        assert_eq!(dmp_outcome(s, 3.0f64.next_up(), 0.0, 0.0), Dmp);
        assert_eq!(dmp_outcome(s, 1.0f64.next_down(), 0.0, 0.0), Dmp);
        // ε_r: δ = ε_r (M − m); ε_r = 0.5 gives [0, 4], ε_r = 0.2 gives [0.6, 3.4].
        assert_eq!(dmp_outcome(s, 3.9, 0.5, 0.0), Accepted);
        assert_eq!(dmp_outcome(s, 0.1, 0.5, 0.0), Accepted);
        assert_eq!(dmp_outcome(s, 4.1, 0.5, 0.0), Dmp);
        assert_eq!(dmp_outcome(s, 3.5, 0.2, 0.0), Dmp);
        assert_eq!(dmp_outcome(s, 0.5, 0.2, 0.0), Dmp);
        // ε_a: δ = ε_a max(|m|, |M|); ε_a = 0.2 gives [0.4, 3.6], 0.1 gives [0.7, 3.3].
        assert_eq!(dmp_outcome(s, 3.5, 0.0, 0.2), Accepted);
        assert_eq!(dmp_outcome(s, 0.5, 0.0, 0.2), Accepted);
        assert_eq!(dmp_outcome(s, 3.5, 0.0, 0.1), Dmp);
        assert_eq!(dmp_outcome(s, 0.6, 0.0, 0.1), Dmp);
        // The larger of the two widenings applies: ε_r = 0.2 (0.4) with ε_a = 0.2 (0.6).
        assert_eq!(dmp_outcome(s, 3.5, 0.2, 0.2), Accepted);
        assert_eq!(dmp_outcome(s, 3.7, 0.2, 0.2), Dmp);
        // A flat region: M − m = 0, so only the floor widens it.
        let flat = [1.0; 3];
        assert_eq!(dmp_outcome(flat, 1.0 + 1e-4, 0.0, 0.0), Dmp);
        assert_eq!(dmp_outcome(flat, 1.0 + 1e-4, 1e6, 0.0), Dmp);
        assert_eq!(dmp_outcome(flat, 1.0 + 1e-4, 0.0, 1e-3), Accepted);
        assert_eq!(dmp_outcome(flat, 1.0 - 2e-3, 0.0, 1e-3), Dmp);
        // ε = 0 returns the range as given, bit for bit, whatever it holds.
        for (lo, hi) in [
            (1.0, 3.0),
            (-0.0, 0.0),
            (-2.5, f64::INFINITY),
            (1e-300, 1e300),
        ] {
            let (a, b) = dmp_range(lo, hi, 0.0, 0.0);
            assert_eq!((a.to_bits(), b.to_bits()), (lo.to_bits(), hi.to_bits()));
        }
        assert_eq!(dmp_range(-1.0, 3.0, 0.25, 0.0), (-2.0, 4.0));
        assert_eq!(dmp_range(-4.0, 2.0, 0.0, 0.5), (-6.0, 4.0));
    }

    #[test]
    fn shock_smooth_spares_a_smooth_compression_and_not_a_jump() {
        use crate::solver::physics::Prim;
        let gas = IdealGas::new(1.4).unwrap();
        let n = 11;
        let (pos, dmp_start, dmp) = row(n);
        let run = |p: &dyn Fn(f64) -> f64, shock_smooth: bool| {
            // Converging flow u = −(x − 5): every pair is compressive.
            let start: Vec<Cons<1>> = (0..n)
                .map(|k| {
                    let x = k as f64;
                    gas.to_cons(&Prim {
                        rho: 1.0,
                        vel: Vect::<1>::new(5.0 - x),
                        p: p(x),
                    })
                })
                .collect();
            let cand = Particles::<1> {
                pos: pos.clone(),
                vol: vec![1.0; n],
                q: start.clone(),
                fixed: vec![false; n],
            };
            let c = Candidate {
                shock_smooth,
                ..candidate(&gas, &start, &pos, &cand, &dmp_start, &dmp)
            };
            DetectorChain(vec![Detector::Shock]).examine(&c, 6)
        };
        // A smooth pressure, p = 1 + x²: jumps of 20–40 % between neighbours.
        let smooth = |x: f64| 1.0 + x * x;
        assert_eq!(run(&smooth, false), Outcome::Shock);
        assert_eq!(run(&smooth, true), Outcome::Accepted);
        // A pressure jump between x = 5 and 6: flagged either way.
        let step = |x: f64| if x < 5.5 { 1.0 } else { 2.0 };
        assert_eq!(run(&step, false), Outcome::Shock);
        assert_eq!(run(&step, true), Outcome::Shock);
    }

    #[test]
    fn hull_membership() {
        let pts = [
            Vect::<2>::new(1.0, 0.0),
            Vect::<2>::new(0.0, 1.0),
            Vect::<2>::new(-1.0, 0.0),
            Vect::<2>::new(0.0, -1.0),
            Vect::<2>::new(0.0, 0.0),
        ];
        assert!(inside_hull(&Vect::<2>::new(0.2, 0.2), &pts));
        assert!(!inside_hull(&Vect::<2>::new(0.6, 0.6), &pts));
        let line = [
            Vect::<1>::new(-1.0),
            Vect::<1>::new(2.0),
            Vect::<1>::new(0.0),
        ];
        assert!(inside_hull(&Vect::<1>::new(1.5), &line));
        assert!(!inside_hull(&Vect::<1>::new(2.5), &line));
    }
}
