//! The particle state shared by every scheme: positions, volumes and
//! volume-integrated conservative states in struct-of-arrays form
//! ([`Particles`], paper §2: `V_i`, `V_i U_i`, `r_i`), how particles move
//! ([`Motion`], eq. 5), the machine-independent work counters ([`Work`]) and
//! the per-phase wall times ([`Phases`]).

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
    /// Pair-geometry evaluations (kernel gradients) when building a geometry.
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
