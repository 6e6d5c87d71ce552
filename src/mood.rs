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

use crate::physics::{Cons, Vect};
use crate::sph_ale::{DmpVar, MoodLoop, Motion, Particles, SphAle, StageStart};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// MOOD and reconstruction statistics accumulated over a run.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct MoodStats {
    /// Number of forward-Euler stages.
    pub stages: u64,
    /// Sum over stages of MOOD passes (candidate evaluations; 1 = accepted at once).
    pub passes_total: u64,
    /// Largest number of passes in one stage.
    pub passes_max: u64,
    /// Particle-stages that finished at degree 0, 1, 2, 3.
    pub degree_counts: [u64; 4],
    /// Particles whose MLS fit was capped below `d_max` (largest over stages).
    pub capped_max: u64,
    /// Particles whose MLS stencil was widened (largest over stages).
    pub extended_max: u64,
    /// Times the physical-admissibility detector fired (PAD).
    pub pad: u64,
    /// Times the discrete-maximum-principle detector fired and was not released.
    pub dmp: u64,
    /// Times the plateau detector released a DMP failure.
    pub plateau: u64,
    /// Times a candidate position left the region of its DMP neighbours (→ degree 0).
    pub region: u64,
    /// Bounded loop only: candidates of particles at degree > 0 that changed
    /// after their examination because a neighbour was lowered, and were kept
    /// without a new one (counted once per pass in which that happened).
    #[serde(default)]
    pub unchecked: u64,
}

impl MoodStats {
    /// Mean passes per stage.
    pub fn passes_mean(&self) -> f64 {
        if self.stages == 0 {
            0.0
        } else {
            self.passes_total as f64 / self.stages as f64
        }
    }

    /// Share of particle-stages finished at each degree.
    pub fn degree_share(&self) -> [f64; 4] {
        let t: u64 = self.degree_counts.iter().sum();
        let mut s = [0.0; 4];
        if t > 0 {
            for (k, c) in self.degree_counts.iter().enumerate() {
                s[k] = *c as f64 / t as f64;
            }
        }
        s
    }
}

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

/// Why a candidate was rejected.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Verdict {
    Accept,
    Lower,
    Parachute,
}

/// Physical admissibility (PAD, paper §3.2.1): finite, `ρ > 0`, `p > 0`, `V > 0`.
pub fn admissible<const D: usize>(gas: &crate::physics::IdealGas, q: &Cons<D>, vol: f64) -> bool {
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
    // Gift wrapping on at most 2^D + 1 points.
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

fn dmp_value<const D: usize>(gas: &crate::physics::IdealGas, var: DmpVar, u: &Cons<D>) -> f64 {
    match var {
        DmpVar::Rho => u.rho,
        DmpVar::P => gas.pressure(u),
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
    let mut flux = vec![Cons::<D>::zero(); npairs];
    scheme.compute_fluxes(s, p, &ppd, None, &mut flux);
    let fluid: Vec<usize> = (0..n).filter(|&i| !p.fixed[i]).collect();
    let mut cand = p.clone();
    for &i in &fluid {
        cand.pos[i] = p.pos[i] + s.w[i] * dt;
        cand.vol[i] = p.vol[i] + s.dvol[i] * dt;
    }
    let rates = scheme.rates(s, &fluid, &flux);
    for (&i, r) in fluid.iter().zip(&rates) {
        cand.q[i] = p.q[i] + *r * dt;
    }
    let mut passes: u64 = 1;
    let mut check: Vec<usize> = fluid.clone();
    let lagrangian = scheme.params.motion == Motion::Lagrangian;
    while use_mood {
        let verdicts: Vec<(usize, Verdict, u8)> = check
            .par_iter()
            .filter(|&&i| ppd[i] > 0)
            .map(|&i| {
                let (v, why) = detect(scheme, s, p, &cand, i, lagrangian);
                (i, v, why)
            })
            .filter(|x| x.1 != Verdict::Accept || x.2 == 3)
            .collect();
        let mut failed = Vec::new();
        for (i, v, why) in verdicts {
            match why {
                0 => stats.pad += 1,
                1 => stats.region += 1,
                2 => stats.dmp += 1,
                _ => stats.plateau += 1,
            }
            match v {
                Verdict::Accept => {}
                Verdict::Lower => {
                    // Schedule rule: a particle failing at detection round p
                    // (1-based) drops at least to the cascade's p-th lower
                    // degree, so after `cascade.len() − 1` rounds every failing
                    // particle is at the parachute.
                    let cascade = &scheme.params.cascade;
                    let floor = cascade[(passes as usize).min(cascade.len() - 1)];
                    ppd[i] = scheme.params.lower(ppd[i]).min(floor);
                    failed.push(i);
                }
                Verdict::Parachute => {
                    ppd[i] = 0;
                    failed.push(i);
                }
            }
        }
        if failed.is_empty() {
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
        scheme.compute_fluxes(s, p, &ppd, Some(&dirty), &mut flux);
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
        let rates = scheme.rates(s, &changed, &flux);
        for (&i, r) in changed.iter().zip(&rates) {
            cand.q[i] = p.q[i] + *r * dt;
        }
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
                    passes as usize <= scheme.params.cascade.len(),
                    "bounded MOOD loop exceeded len(cascade) = {} passes: {passes}",
                    scheme.params.cascade.len()
                );
                failed
            }
        };
    }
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

/// The detector chain for one particle (paper Fig. 3): returns the verdict and
/// which detector decided (0 PAD, 1 region, 2 DMP, 3 plateau release, 4 none).
fn detect<const D: usize>(
    scheme: &SphAle<D>,
    s: &StageStart<D>,
    p: &Particles<D>,
    cand: &Particles<D>,
    i: usize,
    lagrangian: bool,
) -> (Verdict, u8) {
    let gas = scheme.gas;
    if !admissible(&gas, &cand.q[i], cand.vol[i]) {
        return (Verdict::Lower, 0);
    }
    let set = &s.geom.dmp[i];
    if lagrangian {
        let mut pts: Vec<Vect<D>> = set.iter().map(|&j| p.pos[j]).collect();
        pts.push(p.pos[i]);
        if !inside_hull(&cand.pos[i], &pts) {
            return (Verdict::Parachute, 1);
        }
    }
    let ui = cand.q[i] * (1.0 / cand.vol[i]);
    let mut released = false;
    for &var in &scheme.params.dmp_vars {
        let vi = dmp_value(&gas, var, &ui);
        let v0 = dmp_value(&gas, var, &s.u[i]);
        let (mut lo, mut hi) = (v0, v0);
        for &j in set {
            let vj = dmp_value(&gas, var, &s.u[j]);
            lo = lo.min(vj);
            hi = hi.max(vj);
        }
        if vi < lo || vi > hi {
            // Plateau detector (paper §3.2.3): release when the candidate is flat
            // around i to the absolute threshold ε_P.
            let flat = set.iter().all(|&j| {
                let uj = cand.q[j] * (1.0 / cand.vol[j]);
                (vi - dmp_value(&gas, var, &uj)).abs() <= scheme.params.plateau_eps
            });
            if !flat {
                return (Verdict::Lower, 2);
            }
            released = true;
        }
    }
    if released {
        (Verdict::Accept, 3)
    } else {
        (Verdict::Accept, 4)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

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
