//! Classical SPH with Monaghan's artificial viscosity (AV-SPH), the comparison
//! scheme of the paper's Fig. 8 (Monaghan 1992, "Smoothed particle
//! hydrodynamics", ARA&A 30, 543; Liu & Liu 2003, *Smoothed Particle
//! Hydrodynamics*, §4.4 for the shock tube).
//!
//! It shares the particles ([`Particles`]), the neighbour search ([`PairList`])
//! and the kernel ([`CubicSpline`]) of the core but none of its flux code.
//! Each particle carries a fixed mass `m_i = V_i ρ_i` (from the initial
//! particles: `q[i].rho`), a position `r_i`, a velocity `u_i`, a specific
//! internal energy `e_i` and a density `ρ_i`; `p_i = (γ − 1) ρ_i e_i`,
//! `c_i = sqrt(γ p_i/ρ_i)`. With `∇_i W_ij = ∂W/∂r(|r_ij|, h_ij) r_ij/|r_ij|`,
//! `r_ij = r_i − r_j`, `u_ij = u_i − u_j`, `h_ij = (h_i + h_j)/2`:
//!
//! ```text
//! ρ_i      = Σ_j m_j W_ij  (j = i included)                     summation density
//! dρ_i/dt  = Σ_j m_j u_ij·∇_i W_ij                               continuity density
//! du_i/dt  = −Σ_j m_j (p_i/ρ_i² + p_j/ρ_j² + Π_ij) ∇_i W_ij      momentum
//! de_i/dt  = ½ Σ_j m_j (p_i/ρ_i² + p_j/ρ_j² + Π_ij) u_ij·∇_i W_ij  internal energy
//! dr_i/dt  = u_i
//! Π_ij     = (−α c̄_ij μ_ij + β μ_ij²)/ρ̄_ij  if u_ij·r_ij < 0, else 0
//! μ_ij     = h_ij u_ij·r_ij / (|r_ij|² + η² h_ij²)
//! ```
//!
//! with `c̄_ij, ρ̄_ij` arithmetic means (Monaghan 1992, §2–4: the symmetric
//! forms and the viscosity with its defaults α = 1, β = 2, η² = 0.01). Both
//! right-hand sides are pair-symmetric, so momentum `Σ m u` is conserved to
//! round-off and total energy `Σ m (e + ½|u|²)` exactly in the semi-discrete
//! equations (only the time integration error remains), whichever density form
//! is used.
//!
//! **Smoothing length.** `h_i = σ (m_i/ρ_i)^(1/D)` — at t = 0 this is the core's
//! `σ V_i^(1/D)` — re-evaluated at the start of every time step from the density
//! at that time and held through the step's three stages (so every stage is
//! pair-symmetric and conserving). σ and the CFL number are the scene's
//! `scheme.sigma` and `scheme.cfl`. With the summation form the run starts from
//! the summation density at t = 0 (computed with `h = σ V^(1/D)`), so the first
//! smoothing lengths come from the density the scheme uses; this smooths the
//! initial jump of a Riemann problem over the kernel width.
//!
//! **Time integration.** SSP-RK3 in the Shu–Osher form of [`crate::solver::time`] on
//! `(r, u, e[, ρ])`, with
//! `dt = CFL · min_i h_i / (c_i + |u_i| + 0.6 (α c_i + β max_j |μ_ij|))`: the
//! core's advective bound extended by Monaghan's viscous signal term (Monaghan
//! 1989, J. Comput. Phys. 82, 1), so strong compressions, where the
//! `β μ²` term dominates, stay inside the RK3 stability region (`max_j |μ_ij|`
//! over the approaching neighbours at the step start). Sod T1 does not need the
//! extra term (it runs stably to CFL 1 without it) and it costs about a third
//! more steps there; [`AvParams::viscous_dt`] switches it off. The last step
//! lands on `t_end`.
//!
//! **Edges** ([`AvEdge`]). Classical SPH has no flux form: at a free edge a
//! particle has neighbours on one side only, so its summation density falls
//! short of the interior value (for the end particle of a 1D lattice with σ = 2
//! the lattice sum gives `2/3 ρ`), and even with the continuity form the
//! unbalanced sum `Σ_j (p_i/ρ_i² + p_j/ρ_j²) ∇_i W_ij` pushes it outwards: a free
//! edge is a free surface that expands into vacuum ([`AvEdge::Vacuum`]), sending
//! a rarefaction into the domain at the sound speed. In Sod T1 on `[0, 1]` that
//! rarefaction meets the shock at `t ≈ 0.18` and the outermost particles leave
//! the tube. The default [`AvEdge::Mirror`] therefore closes the faces of the
//! layout's box with free-slip walls made of mirror ghosts (Libersky et al. 1993,
//! J. Comput. Phys. 109, 67): at every stage each particle within `2 h_max` of a
//! face (the kernel support) gets a ghost at its mirror image, with its mass,
//! density, internal energy and smoothing length and its velocity with the
//! normal component reversed (a particle near a corner also gets its image
//! across both faces). Every particle near a face then sees a complete kernel,
//! and the ghosts move consistently with their images, so planar flow along a
//! face stays planar. For a gas at rest near the faces (Riemann problems before
//! the waves arrive, as in Sod T1/T2) a wall and the core's free edge (a constant
//! state beyond the edge) are the same boundary. The wall pushes on the gas, so
//! momentum normal to a face is not conserved (it changes by the wall pressure
//! impulse), but energy is, exactly in the semi-discrete equations, by the mirror
//! symmetry. A box narrower than the kernel support also gets images of images
//! (the box unfolded by its reflections). Ghosts are left out of the returned
//! particles. Fixed particles of the scene (a ghost boundary) are held with their
//! own state and never updated; no walls are added then.
//!
//! **Failures.** A non-finite or non-positive density or internal energy stops
//! the run cleanly with `summary.failure` naming the step, stage, time, particle
//! and state; the last accepted particles are returned (as in [`crate::harness::run`]).

use crate::solver::checkpoint::{self, Record};
use crate::solver::exec::Exec;
use crate::solver::kernel::{CubicSpline, Kernel};
use crate::solver::neighbors::PairList;
use crate::solver::particles::{Particles, Work};
use crate::solver::physics::{Cons, IdealGas, Vect};
use crate::solver::settings::{AvEdge, AvParams, DensityForm, SchemeParams};
use crate::solver::time::Scheme;
use std::borrow::Cow;

/// The evolving variables of the particles (fixed ones never change).
#[derive(Clone, Debug)]
pub struct State<const D: usize> {
    pos: Vec<Vect<D>>,
    vel: Vec<Vect<D>>,
    /// Specific internal energy `e`.
    e: Vec<f64>,
    /// Density: integrated (continuity) or the last summation.
    rho: Vec<f64>,
}

/// The scene's particles followed by the mirror ghosts of one stage.
struct Extended<const D: usize> {
    pos: Vec<Vect<D>>,
    vel: Vec<Vect<D>>,
    e: Vec<f64>,
    mass: Vec<f64>,
    h: Vec<f64>,
    /// Fixed: the scene's fixed particles and all ghosts (no rates computed).
    fixed: Vec<bool>,
    /// Image (scene particle) of each ghost, in order.
    image: Vec<usize>,
}

/// Time derivatives of one stage (scene particles) plus what the time step needs.
struct Rates<const D: usize> {
    acc: Vec<Vect<D>>,
    de: Vec<f64>,
    drho: Vec<f64>,
    /// `c_i + |u_i| + 0.6 (α c_i + β max_j |μ_ij|)` (last term only with
    /// `viscous_dt`).
    signal: Vec<f64>,
}

/// Pair list with kernel values, gradients `∇_i W_ij` and separations `r_i − r_j`.
struct PairGeometry<const D: usize> {
    list: PairList,
    w: Vec<f64>,
    grad: Vec<Vect<D>>,
    sep: Vec<Vect<D>>,
}

/// A state that is not admissible: particle index and description.
struct Bad {
    particle: usize,
    what: String,
}

/// The AV-SPH scheme: settings, masses, fixed flags, walls, work done, and what
/// a step's first stage reuses from its time-step computation.
pub struct AvSph<const D: usize> {
    gas: IdealGas,
    params: AvParams,
    sigma: f64,
    cfl: f64,
    mass: Vec<f64>,
    fixed: Vec<bool>,
    /// The box whose faces are mirror walls (`None`: no walls).
    walls: Option<(Vect<D>, Vect<D>)>,
    work: Work,
    /// The initial particles (fixed ones are returned as they are).
    template: Particles<D>,
    /// Smoothing lengths of the current step, held through its stages.
    h: Vec<f64>,
    /// Rates of the current step's first stage (from [`Scheme::time_step`]).
    first: Option<Rates<D>>,
    /// Where the loops run ([`AvSph::with_exec`]; sequential by default).
    exec: Exec,
}

impl<const D: usize> AvSph<D> {
    /// `h_i = σ (m_i/ρ_i)^(1/D)`.
    fn smoothing(&self, rho: &[f64]) -> Vec<f64> {
        let (sigma, mass) = (self.sigma, &self.mass);
        self.exec.map(mass.len().min(rho.len()), |i| {
            sigma * (mass[i] / rho[i]).powf(1.0 / D as f64)
        })
    }

    /// The scene's particles plus, with walls, the mirror ghosts of the moving
    /// particles within the kernel support `2 h_max` of a face.
    fn extend(&self, y: &State<D>, h: &[f64]) -> Extended<D> {
        let mut x = Extended {
            pos: y.pos.clone(),
            vel: y.vel.clone(),
            e: y.e.clone(),
            mass: self.mass.clone(),
            h: h.to_vec(),
            fixed: self.fixed.clone(),
            image: Vec::new(),
        };
        if let Some((lo, hi)) = &self.walls {
            let hmax = (0..h.len())
                .filter(|&i| !self.fixed[i])
                .map(|i| h[i])
                .fold(0.0, f64::max);
            let depth = CubicSpline.support() * hmax;
            for (i, img, flip) in mirror_images(&y.pos, &self.fixed, lo, hi, depth) {
                x.pos.push(img);
                x.vel.push(y.vel[i].component_mul(&flip));
                x.e.push(y.e[i]);
                x.mass.push(self.mass[i]);
                x.h.push(h[i]);
                x.fixed.push(true);
                x.image.push(i);
            }
        }
        x
    }

    fn geometry(&mut self, pos: &[Vect<D>], h: &[f64], fixed: &[bool]) -> PairGeometry<D> {
        let k = CubicSpline;
        let active: Vec<bool> = fixed.iter().map(|f| !f).collect();
        let (list, _) = PairList::build(&self.exec, pos, h, k.support(), &active);
        // One cell search per pair list (counted as SPH-ALE counts its searches).
        self.work.neighbour_searches += 1;
        let geo: Vec<(f64, Vect<D>, Vect<D>)> = self.exec.map_slice(&list.pairs, |pr| {
            let sep = pos[pr.i] - pos[pr.j];
            let r = sep.norm();
            let hij = 0.5 * (h[pr.i] + h[pr.j]);
            // Coincident particles: the gradient vanishes (∂W/∂r(0) = 0).
            let grad = if r > 0.0 {
                sep * (k.d_dr(r, hij, D) / r)
            } else {
                Vect::<D>::zeros()
            };
            (k.value(r, hij, D), grad, sep)
        });
        self.work.geometry_evaluations += list.pairs.len() as u64;
        PairGeometry {
            w: geo.iter().map(|g| g.0).collect(),
            grad: geo.iter().map(|g| g.1).collect(),
            sep: geo.iter().map(|g| g.2).collect(),
            list,
        }
    }

    /// Densities of the extended set: summation for the moving particles, `held`
    /// for the scene's fixed ones, the image's value for ghosts (continuity: the
    /// held values throughout).
    fn densities(&self, x: &Extended<D>, g: &PairGeometry<D>, held: &[f64]) -> Vec<f64> {
        let n = held.len();
        let mut rho: Vec<f64> = match self.params.density {
            DensityForm::Continuity => held.to_vec(),
            DensityForm::Summation => self.exec.map(n, |i| {
                if self.fixed[i] {
                    return held[i];
                }
                let mut s = x.mass[i] * CubicSpline.value(0.0, x.h[i], D);
                for &k in g.list.of(i) {
                    let (j, _) = g.list.other(k, i);
                    s += x.mass[j] * g.w[k];
                }
                s
            }),
        };
        let ghosts: Vec<f64> = x.image.iter().map(|&i| rho[i]).collect();
        rho.extend(ghosts);
        rho
    }

    /// Summation densities of the scene's particles at `y` with lengths `h`.
    fn summation(&mut self, y: &State<D>, h: &[f64]) -> Vec<f64> {
        let x = self.extend(y, h);
        let g = self.geometry(&x.pos, &x.h, &x.fixed);
        let mut rho = self.densities(&x, &g, &y.rho);
        rho.truncate(y.rho.len());
        rho
    }

    /// First inadmissible moving particle, if any.
    fn check(&self, pos: &[Vect<D>], vel: &[Vect<D>], e: &[f64], rho: &[f64]) -> Result<(), Bad> {
        let admissible = |i: usize| {
            rho[i].is_finite()
                && rho[i] > 0.0
                && e[i].is_finite()
                && e[i] > 0.0
                && vel[i].iter().all(|v| v.is_finite())
                && pos[i].iter().all(|v| v.is_finite())
        };
        let bad = self
            .exec
            .find_first(self.fixed.len(), |i| !self.fixed[i] && !admissible(i));
        match bad {
            None => Ok(()),
            Some(i) => Err(Bad {
                particle: i,
                what: format!(
                    "at r = {:?}: non-finite or non-positive state (rho = {:e}, u = {:?}, e = {:e}, p = {:e})",
                    pos[i].as_slice(),
                    rho[i],
                    vel[i].as_slice(),
                    e[i],
                    (self.gas.gamma - 1.0) * rho[i] * e[i]
                ),
            }),
        }
    }

    /// Right-hand side of one stage with smoothing lengths `h` (module equations).
    fn rates(&mut self, y: &State<D>, h: &[f64]) -> Result<Rates<D>, Bad> {
        let x = self.extend(y, h);
        let g = self.geometry(&x.pos, &x.h, &x.fixed);
        let rho = self.densities(&x, &g, &y.rho);
        self.check(&y.pos, &y.vel, &y.e, &rho)?;
        let gm1 = self.gas.gamma - 1.0;
        let gamma = self.gas.gamma;
        let p: Vec<f64> = rho.iter().zip(&x.e).map(|(r, e)| gm1 * r * e).collect();
        let c: Vec<f64> = rho
            .iter()
            .zip(&p)
            .map(|(r, p)| (gamma * p / r).sqrt())
            .collect();
        let pr2: Vec<f64> = p.iter().zip(&rho).map(|(p, r)| p / (r * r)).collect();
        let AvParams {
            alpha, beta, eta2, ..
        } = self.params;
        let visc_signal = if self.params.viscous_dt { 0.6 } else { 0.0 };
        // Per pair: P_ij ∇_i W_ij, ½ P_ij u_ij·∇_i W_ij, u_ij·∇_i W_ij, |μ_ij|.
        let terms: Vec<(Vect<D>, f64, f64, f64)> = self.exec.map(g.list.pairs.len(), |k| {
            let pr = &g.list.pairs[k];
            let (i, j) = (pr.i, pr.j);
            let uij = x.vel[i] - x.vel[j];
            let sep = g.sep[k];
            let vr = uij.dot(&sep);
            let (visc, mu_abs) = if vr < 0.0 {
                let hij = 0.5 * (x.h[i] + x.h[j]);
                let mu = hij * vr / (sep.norm_squared() + eta2 * hij * hij);
                let cbar = 0.5 * (c[i] + c[j]);
                let rbar = 0.5 * (rho[i] + rho[j]);
                ((-alpha * cbar * mu + beta * mu * mu) / rbar, mu.abs())
            } else {
                (0.0, 0.0)
            };
            let pij = pr2[i] + pr2[j] + visc;
            let ug = uij.dot(&g.grad[k]);
            (g.grad[k] * pij, 0.5 * pij * ug, ug, mu_abs)
        });
        self.work.flux_evaluations += terms.len() as u64;
        let continuity = self.params.density == DensityForm::Continuity;
        let per: Vec<(Vect<D>, f64, f64, f64)> = self.exec.map(y.pos.len(), |a| {
            if self.fixed[a] {
                return (Vect::<D>::zeros(), 0.0, 0.0, 0.0);
            }
            let mut acc = Vect::<D>::zeros();
            let mut de = 0.0;
            let mut drho = 0.0;
            let mut mu_max: f64 = 0.0;
            for &k in g.list.of(a) {
                let (b, sg) = g.list.other(k, a);
                let mb = x.mass[b];
                let (gp, s, ug, mu) = terms[k];
                // ∇_b W_ba = −∇_a W_ab; u_ba·∇_b W_ba = u_ab·∇_a W_ab.
                acc -= gp * (sg * mb);
                de += mb * s;
                drho += mb * ug;
                mu_max = mu_max.max(mu);
            }
            let signal = c[a] + y.vel[a].norm() + visc_signal * (alpha * c[a] + beta * mu_max);
            (acc, de, if continuity { drho } else { 0.0 }, signal)
        });
        Ok(Rates {
            acc: per.iter().map(|v| v.0).collect(),
            de: per.iter().map(|v| v.1).collect(),
            drho: per.iter().map(|v| v.2).collect(),
            signal: per.iter().map(|v| v.3).collect(),
        })
    }

    /// Forward-Euler candidate `y + dt L(y)` of the moving particles.
    fn euler(&self, y: &State<D>, r: &Rates<D>, dt: f64) -> State<D> {
        let mut out = y.clone();
        for i in 0..out.pos.len() {
            if !self.fixed[i] {
                out.pos[i] += y.vel[i] * dt;
                out.vel[i] += r.acc[i] * dt;
                out.e[i] += r.de[i] * dt;
                out.rho[i] += r.drho[i] * dt;
            }
        }
        out
    }

    /// `(1 − b) x + b y` on the moving particles (fixed ones keep `x`), written
    /// as `x + b (y − x)`: the same convex combination, but exact where `y = x`
    /// (a gas at rest keeps its positions bit for bit).
    fn blend(&self, x: &State<D>, b: f64, y: State<D>) -> State<D> {
        let mut out = y;
        for i in 0..out.pos.len() {
            if self.fixed[i] {
                out.pos[i] = x.pos[i];
                out.vel[i] = x.vel[i];
                out.e[i] = x.e[i];
                out.rho[i] = x.rho[i];
            } else {
                out.pos[i] = x.pos[i] + (out.pos[i] - x.pos[i]) * b;
                out.vel[i] = x.vel[i] + (out.vel[i] - x.vel[i]) * b;
                out.e[i] = x.e[i] + b * (out.e[i] - x.e[i]);
                out.rho[i] = x.rho[i] + b * (out.rho[i] - x.rho[i]);
            }
        }
        out
    }
}

/// Mirror images `(image index, position, velocity factors)` of the moving
/// particles in the box `[lo, hi]` grown by `depth` on every side: the box
/// unfolded by its reflections, so that faces, edges, corners and — when `depth`
/// exceeds the box width — images of images are all included. Per axis the
/// candidates are `x + 2kW` (velocity factor +1) and `2 lo − x + 2kW` (−1) for
/// integers `k`; every combination except the particle itself is an image. A
/// reflection group of isometries, so the pair-symmetry argument for energy
/// conservation holds for every image.
fn mirror_images<const D: usize>(
    pos: &[Vect<D>],
    fixed: &[bool],
    lo: &Vect<D>,
    hi: &Vect<D>,
    depth: f64,
) -> Vec<(usize, Vect<D>, Vect<D>)> {
    let mut out = Vec::new();
    for (i, x) in pos.iter().enumerate() {
        if fixed[i] {
            continue;
        }
        // Per axis: (coordinate, velocity factor, is the particle itself).
        let axes: Vec<Vec<(f64, f64, bool)>> = (0..D)
            .map(|d| {
                let w = hi[d] - lo[d];
                let kmax = (depth / (2.0 * w)).ceil() as i64 + 1;
                let mut c = Vec::new();
                for k in -kmax..=kmax {
                    let shift = 2.0 * k as f64 * w;
                    for (coord, f) in [(x[d] + shift, 1.0), (2.0 * lo[d] - x[d] + shift, -1.0)] {
                        if coord > lo[d] - depth && coord < hi[d] + depth {
                            c.push((coord, f, k == 0 && f > 0.0));
                        }
                    }
                }
                c
            })
            .collect();
        if axes.iter().any(|a| a.is_empty()) {
            continue;
        }
        // Odometer over the per-axis candidates.
        let mut idx = [0usize; D];
        loop {
            if !(0..D).all(|d| axes[d][idx[d]].2) {
                let mut img = *x;
                let mut flip = Vect::<D>::repeat(1.0);
                for d in 0..D {
                    img[d] = axes[d][idx[d]].0;
                    flip[d] = axes[d][idx[d]].1;
                }
                out.push((i, img, flip));
            }
            let mut d = 0;
            while d < D {
                idx[d] += 1;
                if idx[d] < axes[d].len() {
                    break;
                }
                idx[d] = 0;
                d += 1;
            }
            if d == D {
                break;
            }
        }
    }
    out
}

impl<const D: usize> AvSph<D> {
    /// The scheme for `initial` with the settings `params` (`sigma`, `cfl`,
    /// `av`), and its starting state. `walls` is the box whose faces are
    /// mirror walls ([`AvEdge::Mirror`]; ignored for [`AvEdge::Vacuum`] and
    /// when `initial` has fixed particles of its own); the caller finds it
    /// from the layout. The loops (the starting densities' too) run in the
    /// execution context `exec` (results do not depend on it).
    pub fn new(
        gas: IdealGas,
        params: &SchemeParams,
        walls: Option<(Vect<D>, Vect<D>)>,
        initial: &Particles<D>,
        exec: Exec,
    ) -> Result<(Self, State<D>), String> {
        if !(1..=3).contains(&D) {
            return Err(format!(
                "dimension: av-sph supports 1, 2 or 3 dimensions, got {D}"
            ));
        }
        params.av.validate().map_err(|e| format!("scheme.av.{e}"))?;
        for (name, v) in [("sigma", params.sigma), ("cfl", params.cfl)] {
            if !(v.is_finite() && v > 0.0 && v <= 10.0) {
                return Err(format!("scheme.{name}: must be in (0, 10], got {v}"));
            }
        }
        let n0 = initial.len();
        if initial.vol.len() != n0 || initial.q.len() != n0 || initial.fixed.len() != n0 {
            return Err(
                "initial particles: pos, vol, q and fixed must have the same length".into(),
            );
        }
        if initial.fixed.iter().all(|f| *f) {
            return Err("initial particles: need at least one moving (non-fixed) particle".into());
        }
        let av = params.av.clone();
        let mut y = State {
            pos: initial.pos.clone(),
            vel: Vec::with_capacity(n0),
            e: Vec::with_capacity(n0),
            rho: Vec::with_capacity(n0),
        };
        let mut mass = Vec::with_capacity(n0);
        for i in 0..n0 {
            let (v, q) = (initial.vol[i], initial.q[i]);
            if !(v.is_finite()
                && v > 0.0
                && q.is_finite()
                && q.rho > 0.0
                && y.pos[i].iter().all(|x| x.is_finite()))
            {
                return Err(format!(
                    "initial particle {i}: needs finite position, volume > 0 and mass > 0, got V = {v:e}, q = {q:?}"
                ));
            }
            let u = q.mom / q.rho;
            let e = q.energy / q.rho - 0.5 * u.norm_squared();
            if !(e.is_finite() && e > 0.0) {
                return Err(format!(
                    "initial particle {i}: specific internal energy must be > 0, got {e:e}"
                ));
            }
            mass.push(q.rho);
            y.vel.push(u);
            y.e.push(e);
            y.rho.push(q.rho / v);
        }
        let walls = if av.edge == AvEdge::Mirror && !initial.fixed.iter().any(|f| *f) {
            match walls {
                Some(w) => Some(w),
                None => {
                    return Err(
                        "scheme.av.edge: `mirror` needs the box of its walls; use `vacuum`".into(),
                    );
                }
            }
        } else {
            None
        };
        let mut scheme = AvSph::<D> {
            gas,
            params: av,
            sigma: params.sigma,
            cfl: params.cfl,
            mass,
            fixed: initial.fixed.clone(),
            walls,
            work: Work::default(),
            template: initial.clone(),
            h: Vec::new(),
            first: None,
            exec,
        };
        let h0 = scheme.smoothing(&y.rho);
        if scheme.params.density == DensityForm::Summation {
            y.rho = scheme.summation(&y, &h0);
        }
        Ok((scheme, y))
    }
}

fn describe(b: Bad) -> String {
    format!("particle {} {}", b.particle, b.what)
}

impl<const D: usize> Scheme<D> for AvSph<D> {
    type State = State<D>;

    /// `dt = CFL · min_i h_i / signal_i` from the step's first-stage rates,
    /// with `h_i` from the density at the step start (held through the step).
    fn time_step(&mut self, y: &State<D>) -> Result<f64, String> {
        let h = self.smoothing(&y.rho);
        let r1 = self.rates(y, &h).map_err(describe)?;
        let cfl = self.cfl;
        let dt = (0..y.pos.len())
            .filter(|&i| !self.fixed[i])
            .map(|i| cfl * h[i] / r1.signal[i])
            .fold(f64::INFINITY, f64::min);
        self.h = h;
        self.first = Some(r1);
        Ok(dt)
    }

    fn stage(&mut self, stage: usize, y: &State<D>, dt: f64) -> Result<State<D>, String> {
        let r = match (stage, self.first.take()) {
            (1, Some(r1)) => r1,
            _ => {
                let h = std::mem::take(&mut self.h);
                let r = self.rates(y, &h);
                self.h = h;
                r.map_err(describe)?
            }
        };
        Ok(self.euler(y, &r, dt))
    }

    /// `X + b (Y − X)` (the Shu–Osher weights with `a = 1 − b`).
    fn combine(&self, _a: f64, x: &State<D>, b: f64, y: State<D>) -> State<D> {
        self.blend(x, b, y)
    }

    fn end_step(&mut self, mut next: State<D>) -> Result<State<D>, String> {
        if self.params.density == DensityForm::Summation {
            let h = std::mem::take(&mut self.h);
            next.rho = self.summation(&next, &h);
            self.h = h;
        }
        self.check(&next.pos, &next.vel, &next.e, &next.rho)
            .map_err(describe)?;
        Ok(next)
    }

    fn particles<'a>(&self, y: &'a State<D>) -> Cow<'a, Particles<D>> {
        let mut out = self.template.clone();
        for i in 0..out.len() {
            if out.fixed[i] {
                continue;
            }
            let m = self.mass[i];
            let u = y.vel[i];
            out.pos[i] = y.pos[i];
            out.vol[i] = m / y.rho[i];
            out.q[i] = Cons {
                rho: m,
                mom: u * m,
                energy: m * (y.e[i] + 0.5 * u.norm_squared()),
            };
        }
        Cow::Owned(out)
    }

    fn min_states(&self, y: &State<D>) -> (f64, f64) {
        let gm1 = self.gas.gamma - 1.0;
        (0..y.pos.len())
            .filter(|&i| !self.fixed[i])
            .fold((f64::INFINITY, f64::INFINITY), |(r, p), i| {
                (r.min(y.rho[i]), p.min(gm1 * y.rho[i] * y.e[i]))
            })
    }

    /// Moving particles, and fixed ones: the scene's own plus the mirror
    /// ghosts of the state.
    fn counts(&self, y: &State<D>) -> (usize, usize) {
        let moving = self.fixed.iter().filter(|f| !**f).count();
        let ghosts = self
            .extend(y, &self.smoothing(&y.rho))
            .fixed
            .iter()
            .filter(|f| **f)
            .count();
        (moving, ghosts)
    }

    /// Classical SPH lets particles interpenetrate at a contact (the 1D Sod
    /// tube does), so the time loop's order check does not apply.
    fn keeps_order(&self) -> bool {
        false
    }

    fn work(&self) -> Work {
        self.work
    }

    fn supports_steady(&self) -> bool {
        false
    }

    /// Positions, velocities, internal energies, densities and the work
    /// counters (the smoothing lengths and first-stage rates are recomputed by
    /// every step's [`Scheme::time_step`]).
    fn save(&self, y: &State<D>, rec: &mut Record) -> Result<(), String> {
        rec.put_text("scheme.name", "av-sph");
        rec.put_f64("scheme.pos", checkpoint::flat_vects(&y.pos));
        rec.put_f64("scheme.vel", checkpoint::flat_vects(&y.vel));
        rec.put_f64("scheme.e", y.e.clone());
        rec.put_f64("scheme.rho", y.rho.clone());
        checkpoint::put_work(rec, "scheme.work", &self.work);
        Ok(())
    }

    fn restore(&mut self, rec: &Record) -> Result<State<D>, String> {
        let name = rec.text("scheme.name")?;
        if name != "av-sph" {
            return Err(format!("written by scheme `{name}`, this run is av-sph"));
        }
        let n = self.mass.len();
        let y = State {
            pos: checkpoint::vects(rec, "scheme.pos", n)?,
            vel: checkpoint::vects(rec, "scheme.vel", n)?,
            e: rec.f64s_len("scheme.e", n)?.to_vec(),
            rho: rec.f64s_len("scheme.rho", n)?.to_vec(),
        };
        self.work = checkpoint::work(rec, "scheme.work")?;
        Ok(y)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    fn operator<const D: usize>(
        mass: Vec<f64>,
        density: DensityForm,
        walls: Option<(Vect<D>, Vect<D>)>,
    ) -> AvSph<D> {
        let n = mass.len();
        AvSph {
            gas: IdealGas::default(),
            params: AvParams {
                density,
                ..Default::default()
            },
            sigma: 2.0,
            cfl: 0.3,
            mass,
            fixed: vec![false; n],
            walls,
            work: Work::default(),
            template: Particles {
                pos: vec![Vect::<D>::zeros(); n],
                vol: vec![1.0; n],
                q: vec![Cons::zero(); n],
                fixed: vec![false; n],
            },
            h: Vec::new(),
            first: None,
            exec: Exec::sequential(),
        }
    }

    /// Deterministic pseudo-random numbers in [0, 1).
    fn uniform_numbers(mut s: u64) -> impl FnMut() -> f64 {
        move || {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (s >> 11) as f64 / (1u64 << 53) as f64
        }
    }

    /// A random 2D cloud in the unit square with random masses, velocities,
    /// energies and (continuity) densities, and lengths `h` in [0.15, 0.25].
    fn cloud(n: usize, seed: u64) -> (Vec<f64>, State<2>, Vec<f64>) {
        let mut r = uniform_numbers(seed);
        let mut y = State {
            pos: Vec::new(),
            vel: Vec::new(),
            e: Vec::new(),
            rho: Vec::new(),
        };
        let (mut m, mut h) = (Vec::new(), Vec::new());
        for _ in 0..n {
            y.pos.push(Vect::<2>::new(r(), r()));
            y.vel.push(Vect::<2>::new(r() - 0.5, r() - 0.5));
            y.e.push(1.0 + r());
            y.rho.push(0.5 + r());
            m.push(0.01 * (1.0 + r()));
            h.push(0.15 + 0.1 * r());
        }
        (m, y, h)
    }

    /// `(|Σ m a|, Σ |m a|, |Σ m (u·a + de/dt)|, Σ |m u·a|)` over the particles.
    fn balances<const D: usize>(m: &[f64], y: &State<D>, r: &Rates<D>) -> (f64, f64, f64, f64) {
        let mut p = Vect::<D>::zeros();
        let (mut p_abs, mut e, mut e_abs) = (0.0, 0.0, 0.0);
        for i in 0..m.len() {
            p += r.acc[i] * m[i];
            p_abs += (r.acc[i] * m[i]).norm();
            let w = m[i] * y.vel[i].dot(&r.acc[i]);
            e += w + m[i] * r.de[i];
            e_abs += w.abs();
        }
        (p.norm(), p_abs, e.abs(), e_abs)
    }

    #[test]
    fn params_parse_with_defaults_and_reject_bad_values() {
        let p: AvParams = serde_json::from_value(json!({})).unwrap();
        assert_eq!(p, AvParams::default());
        assert_eq!((p.alpha, p.beta, p.eta2), (1.0, 2.0, 0.01));
        assert_eq!(p.density, DensityForm::Summation);
        assert_eq!(p.edge, AvEdge::Mirror);
        let p: AvParams = serde_json::from_value(
            json!({"density": "continuity", "edge": "vacuum", "viscous_dt": false}),
        )
        .unwrap();
        assert_eq!(p.density, DensityForm::Continuity);
        assert_eq!(p.edge, AvEdge::Vacuum);
        assert!(!p.viscous_dt);
        assert!(serde_json::from_value::<AvParams>(json!({"gamma": 1.4})).is_err());
        assert!(serde_json::from_value::<AvParams>(json!({"density": "sum"})).is_err());
        let bad = AvParams {
            beta: -1.0,
            ..Default::default()
        };
        assert!(bad.validate().unwrap_err().starts_with("beta:"));
        let bad = AvParams {
            eta2: f64::NAN,
            ..Default::default()
        };
        assert!(bad.validate().unwrap_err().starts_with("eta2:"));
    }

    #[test]
    fn pair_terms_match_monaghan_formulas() {
        // Two particles in 1D, continuity form (densities given), h_ij = r: the
        // kernel gradient at q = 1 is α_1 f'(1)/h with α_1 = 2/(3h), f'(1) = −3/4.
        let (m0, m1) = (1.0, 0.5);
        let (rho0, rho1, e0, e1): (f64, f64, f64, f64) = (1.0, 0.8, 2.0, 1.5);
        let r = 0.3;
        let h = [0.25, 0.35];
        let hij = 0.3;
        let grad0 = -(2.0 / (3.0 * hij)) * (-0.75) / hij; // ∇_0 W_01, r_0 − r_1 = −r
        let (p0, p1) = (0.4 * rho0 * e0, 0.4 * rho1 * e1);
        let (c0, c1) = ((1.4 * p0 / rho0).sqrt(), (1.4 * p1 / rho1).sqrt());
        for (u0, u1) in [(0.4, -0.3), (-0.4, 0.3)] {
            let y = State {
                pos: vec![Vect::<1>::new(0.0), Vect::<1>::new(r)],
                vel: vec![Vect::<1>::new(u0), Vect::<1>::new(u1)],
                e: vec![e0, e1],
                rho: vec![rho0, rho1],
            };
            let mut op = operator::<1>(vec![m0, m1], DensityForm::Continuity, None);
            let rates = op.rates(&y, &h).ok().unwrap();
            let u01: f64 = u0 - u1;
            let vr = u01 * (-r);
            let (pi, mu) = if vr < 0.0 {
                let mu = hij * vr / (r * r + 0.01 * hij * hij);
                (
                    (-0.5 * (c0 + c1) * mu + 2.0 * mu * mu) / (0.5 * (rho0 + rho1)),
                    mu,
                )
            } else {
                (0.0, 0.0)
            };
            let pp = p0 / (rho0 * rho0) + p1 / (rho1 * rho1) + pi;
            let want = [
                (rates.acc[0][0], -m1 * pp * grad0),
                (rates.acc[1][0], m0 * pp * grad0),
                (rates.de[0], 0.5 * m1 * pp * u01 * grad0),
                (rates.de[1], 0.5 * m0 * pp * u01 * grad0),
                (rates.drho[0], m1 * u01 * grad0),
                (rates.drho[1], m0 * u01 * grad0),
                (rates.signal[0], c0 + u0.abs() + 0.6 * (c0 + 2.0 * mu.abs())),
            ];
            for (k, (got, w)) in want.iter().enumerate() {
                assert!(
                    (got - w).abs() <= 1e-13 * w.abs().max(1.0),
                    "term {k}: {got} vs {w}"
                );
            }
            assert_eq!(op.work.flux_evaluations, 1);
        }
    }

    #[test]
    fn rates_conserve_momentum_and_energy_on_a_random_cloud() {
        // Pair symmetry: Σ m_i du_i/dt = 0 and Σ m_i (u_i·du_i/dt + de_i/dt) = 0
        // to round-off, for both density forms (variable h, viscosity active).
        for density in [DensityForm::Summation, DensityForm::Continuity] {
            let (m, y, h) = cloud(80, 42);
            let mut op = operator::<2>(m.clone(), density, None);
            let r = op.rates(&y, &h).ok().unwrap();
            let (p, p_abs, e, e_abs) = balances(&m, &y, &r);
            assert!(p_abs > 0.0 && e_abs > 0.0);
            assert!(
                p < 1e-14 * p_abs,
                "{density:?}: momentum {p:e} of {p_abs:e}"
            );
            assert!(e < 1e-14 * e_abs, "{density:?}: energy {e:e} of {e_abs:e}");
        }
    }

    #[test]
    fn walls_conserve_energy_exactly() {
        // Mirror ghosts are reflections of the particles near the faces, so the
        // work the walls do cancels pair by pair (module documentation).
        let (m, y, h) = cloud(80, 7);
        let walls = Some((Vect::<2>::zeros(), Vect::<2>::repeat(1.0)));
        let mut op = operator::<2>(m.clone(), DensityForm::Summation, walls);
        let x = op.extend(&y, &h);
        assert!(x.image.len() > 80, "ghosts: {}", x.image.len());
        let r = op.rates(&y, &h).ok().unwrap();
        let (p, p_abs, e, e_abs) = balances(&m, &y, &r);
        assert!(e < 1e-14 * e_abs, "energy {e:e} of {e_abs:e}");
        // The walls push: momentum is not conserved.
        assert!(p > 1e-3 * p_abs, "momentum {p:e} of {p_abs:e}");
    }

    #[test]
    fn mirror_images_cover_faces_and_corners() {
        // 3 × 3 lattice on the unit square, depth 0.2: the 4 corner particles
        // (distance 1/6 to two faces) get 3 images, the 4 edge particles 1, the
        // centre none.
        let mut pos = Vec::new();
        for j in 0..3 {
            for i in 0..3 {
                pos.push(Vect::<2>::new(
                    (i as f64 + 0.5) / 3.0,
                    (j as f64 + 0.5) / 3.0,
                ));
            }
        }
        let fixed = vec![false; 9];
        let imgs = mirror_images(
            &pos,
            &fixed,
            &Vect::<2>::zeros(),
            &Vect::<2>::repeat(1.0),
            0.2,
        );
        assert_eq!(imgs.len(), 16);
        let corner: Vec<_> = imgs.iter().filter(|g| g.0 == 0).collect();
        assert_eq!(corner.len(), 3);
        let s = 1.0 / 6.0;
        for (want, flip) in [
            ([-s, s], [-1.0, 1.0]),
            ([s, -s], [1.0, -1.0]),
            ([-s, -s], [-1.0, -1.0]),
        ] {
            assert!(
                corner
                    .iter()
                    .any(|g| (g.1 - Vect::<2>::from(want)).norm() < 1e-15
                        && g.2 == Vect::<2>::from(flip)),
                "missing image {want:?}"
            );
        }
        assert!(imgs.iter().all(|g| g.0 != 4));
        // A box narrower than the depth: images of images (1D, [0, 1], depth 1.5):
        // 0.25 → −0.25, 1.75, 2.25 and 0.75 → −1.25, −0.75, 1.25.
        let pos1 = vec![Vect::<1>::new(0.25), Vect::<1>::new(0.75)];
        let mut got: Vec<(usize, f64, f64)> = mirror_images(
            &pos1,
            &[false; 2],
            &Vect::<1>::zeros(),
            &Vect::<1>::repeat(1.0),
            1.5,
        )
        .iter()
        .map(|g| (g.0, g.1[0], g.2[0]))
        .collect();
        got.sort_by(|a, b| a.partial_cmp(b).unwrap());
        let want = [
            (0, -0.25, -1.0),
            (0, 1.75, -1.0),
            (0, 2.25, 1.0),
            (1, -1.25, 1.0),
            (1, -0.75, -1.0),
            (1, 1.25, -1.0),
        ];
        assert_eq!(got.len(), want.len(), "{got:?}");
        for (g, w) in got.iter().zip(&want) {
            assert!(
                g.0 == w.0 && (g.1 - w.1).abs() < 1e-15 && g.2 == w.2,
                "{got:?}"
            );
        }
        // Fixed particles get no images.
        let imgs = mirror_images(
            &pos,
            &[true; 9],
            &Vect::<2>::zeros(),
            &Vect::<2>::repeat(1.0),
            0.2,
        );
        assert!(imgs.is_empty());
    }
}
