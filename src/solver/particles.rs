//! The particle state shared by every scheme: positions, volumes and
//! volume-integrated conservative states in struct-of-arrays form
//! ([`Particles`], paper §2: `V_i`, `V_i U_i`, `r_i`), how particles move
//! ([`Motion`], eq. 5), the machine-independent work counters ([`Work`]) and
//! the per-phase wall times ([`Phases`]) and the MOOD statistics of a run
//! ([`MoodStats`], counted by `crate::solver::mood`).

use crate::solver::physics::{Cons, Vect};
use serde::{Deserialize, Serialize};

/// How particles move (SCHEME.md §2).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum Motion {
    /// Particles move with the Shepard-smoothed fluid velocity (eq. 5).
    #[default]
    Lagrangian,
    /// Particles are fixed (`w = 0`); geometry and MLS operators are computed once.
    Eulerian,
}

/// Particles in struct-of-arrays form: positions `r_i`, volumes `V_i`, the
/// volume-integrated conservative state `V_i U_i`, and which particles are fixed
/// (ghosts: state and position held, never updated).
#[derive(Clone, Debug, PartialEq)]
pub struct Particles<const D: usize> {
    /// Positions `r_i`.
    pub pos: Vec<Vect<D>>,
    /// Volumes `V_i`.
    pub vol: Vec<f64>,
    /// Totals `V_i U_i` (mass, momentum, total energy).
    pub q: Vec<Cons<D>>,
    /// Fixed (ghost) particles.
    pub fixed: Vec<bool>,
}

impl<const D: usize> Particles<D> {
    /// Number of particles (ghosts included).
    pub fn len(&self) -> usize {
        self.pos.len()
    }

    /// True when there are no particles.
    pub fn is_empty(&self) -> bool {
        self.pos.is_empty()
    }

    /// State per unit volume `U_i = (V_i U_i)/V_i`.
    pub fn u(&self, i: usize) -> Cons<D> {
        self.q[i] * (1.0 / self.vol[i])
    }

    /// Smoothing length `h_i = σ V_i^(1/D)` (paper eq. 7).
    pub fn h(&self, i: usize, sigma: f64) -> f64 {
        sigma * self.vol[i].powf(1.0 / D as f64)
    }

    /// Sum of `V_i U_i` over the non-fixed particles (mass, momentum, energy).
    pub fn totals(&self) -> Cons<D> {
        let mut t = Cons::zero();
        for (q, f) in self.q.iter().zip(&self.fixed) {
            if !f {
                t += *q;
            }
        }
        t
    }
}

/// Work counters (machine-independent cost).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Work {
    /// Pair flux evaluations (a MOOD recomputation counts again).
    pub flux_evaluations: u64,
    /// Stencil-point evaluations in MLS fits and coefficient sums.
    pub stencil_evaluations: u64,
    /// Pair-geometry evaluations (kernel gradients) when building a geometry,
    /// and one per pair and pass of the moment-consistent fit
    /// (`scheme.divergence = "moments"`, `"richardson-moments"`).
    pub geometry_evaluations: u64,
    /// Cell searches that (re)built the neighbour candidate lists (once for
    /// fixed particles; for moving ones whenever a particle drifted past half
    /// the skin). Not a neighbour evaluation.
    #[serde(default)]
    pub neighbour_searches: u64,
}

impl Work {
    /// Total neighbour evaluations: the sum of the three counters.
    pub fn neighbour_evaluations(&self) -> u64 {
        self.flux_evaluations + self.stencil_evaluations + self.geometry_evaluations
    }
}

/// How far the transport velocity of moving particles departs from the fluid's
/// (`scheme.shift`, issue 27): over every fluid particle and stage,
/// `Σ |w_i − u_i|` and `Σ |u_i|`, `u_i = (ρu)_i / ρ_i`, and their ratio, the
/// `|u|`-weighted mean of `|w − u| / |u|` (a mean of the ratios themselves
/// would be set by the particles nearly at rest). Summed in particle order,
/// so the same on any number of threads.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Transport {
    /// Particle-stages summed.
    pub particle_stages: u64,
    /// `Σ |w_i − u_i|`.
    pub sum_deviation: f64,
    /// `Σ |u_i|`.
    pub sum_speed: f64,
    /// `sum_deviation / sum_speed` (0 when nothing moves).
    pub mean_relative: f64,
}

impl Transport {
    /// Adds one particle-stage.
    pub fn add(&mut self, deviation: f64, speed: f64) {
        self.particle_stages += 1;
        self.sum_deviation += deviation;
        self.sum_speed += speed;
    }

    /// Recomputes [`Transport::mean_relative`] from the sums.
    pub fn finish(&mut self) {
        self.mean_relative = if self.sum_speed > 0.0 {
            self.sum_deviation / self.sum_speed
        } else {
            0.0
        };
    }
}

/// Wall time per phase of the operator, in seconds, accumulated over a run
/// (measured with [`std::time::Instant`] around each phase, a handful of clock
/// reads per stage, so it stays on). Time the thread pool spends on a phase is
/// counted once, as wall time of the calling thread.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct Phases {
    /// Neighbour search: the cell grid and the pair list.
    pub neighbours: f64,
    /// Pair geometry (kernel values and gradients, normals, `g_i`), MLS stencils
    /// and DMP sets.
    pub geometry: f64,
    /// MLS operator fits.
    pub mls_fits: f64,
    /// MLS coefficients, reconstruction at the pair midpoints and the pair fluxes.
    pub flux: f64,
    /// The MOOD detector chain and the bookkeeping of lowered particles.
    pub mood: f64,
    /// The degree-independent stage parts (states, velocities, `dV_i/dt`,
    /// `H_i·g_i`), the flux-difference sums and the candidate states.
    pub rates: f64,
    /// The stable time step.
    pub time_step: f64,
}

impl Phases {
    /// Sum of the phases.
    pub fn total(&self) -> f64 {
        self.neighbours
            + self.geometry
            + self.mls_fits
            + self.flux
            + self.mood
            + self.rates
            + self.time_step
    }
}

/// A lap clock for [`Phases`]: each [`Lap::lap`] returns the seconds since the
/// previous one (or since [`Lap::start`]).
#[derive(Clone, Copy, Debug)]
pub struct Lap(std::time::Instant);

impl Lap {
    /// Starts the clock.
    pub fn start() -> Self {
        Self(std::time::Instant::now())
    }

    /// Seconds since the previous lap; restarts the clock.
    pub fn lap(&mut self) -> f64 {
        let now = std::time::Instant::now();
        let dt = now.duration_since(self.0).as_secs_f64();
        self.0 = now;
        dt
    }
}

/// MOOD and reconstruction statistics accumulated over a run.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct MoodStats {
    /// Number of forward-Euler stages.
    pub stages: u64,
    /// Sum over stages of MOOD passes (candidate evaluations; 1 = accepted at once).
    pub passes_total: u64,
    /// Largest number of passes in one stage.
    pub passes_max: u64,
    /// Particle-stages that finished at degree 0, 1, 2, 3 (the limited
    /// level, `limited`, is not among them).
    pub degree_counts: [u64; 4],
    /// Particle-stages that finished at the slope-limited linear level of
    /// `scheme.fallback = "limited"` (issue 26; left out of the serialised
    /// form when 0, so summaries of runs without it are unchanged).
    #[serde(default, skip_serializing_if = "is_zero")]
    pub limited: u64,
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
    /// Times the smooth-extremum detector released a DMP failure (left out
    /// of the serialised form when 0, so default runs' summaries are unchanged).
    #[serde(default, skip_serializing_if = "is_zero")]
    pub smooth: u64,
    /// Times a candidate position left the region of its DMP neighbours (→ degree 0).
    pub region: u64,
    /// Bounded loop only: candidates of particles at degree > 0 that changed
    /// after their examination because a neighbour was lowered, and were kept
    /// without a new one (counted once per pass in which that happened).
    #[serde(default)]
    pub unchecked: u64,
    /// Times the shock sensor sent a particle to the parachute.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub shock: u64,
}

fn is_zero(v: &u64) -> bool {
    *v == 0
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

    /// Particle-stages, every level counted.
    fn level_total(&self) -> u64 {
        self.degree_counts.iter().sum::<u64>() + self.limited
    }

    /// Share of particle-stages finished at each degree (of all
    /// particle-stages, the limited level's included).
    pub fn degree_share(&self) -> [f64; 4] {
        let t = self.level_total();
        let mut s = [0.0; 4];
        if t > 0 {
            for (k, c) in self.degree_counts.iter().enumerate() {
                s[k] = *c as f64 / t as f64;
            }
        }
        s
    }

    /// The shares at degree 0, 1, 2, 3 as report tables print them,
    /// `a / b / c / d` to three decimals, followed by ` + limited e` when
    /// the limited level was taken.
    pub fn shares_text(&self) -> String {
        let sh = self.degree_share();
        let mut t = format!("{:.3} / {:.3} / {:.3} / {:.3}", sh[0], sh[1], sh[2], sh[3]);
        if self.limited > 0 {
            t.push_str(&format!(" + limited {:.3}", self.limited_share()));
        }
        t
    }

    /// Share of particle-stages finished at the limited level.
    pub fn limited_share(&self) -> f64 {
        match self.level_total() {
            0 => 0.0,
            t => self.limited as f64 / t as f64,
        }
    }

    /// Share of particle-stages finished below degree `d`: at a degree
    /// `< d`, or (for `d >= 1`) at the limited level.
    pub fn share_below(&self, d: usize) -> f64 {
        let sh = self.degree_share();
        let lim = if d >= 1 { self.limited_share() } else { 0.0 };
        sh[..d.min(4)].iter().sum::<f64>() + lim
    }
}
