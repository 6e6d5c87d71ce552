//! The particle state shared by every scheme: positions, volumes and
//! volume-integrated conservative states in struct-of-arrays form
//! ([`Particles`], paper §2: `V_i`, `V_i U_i`, `r_i`), how particles move
//! ([`Motion`], eq. 5) and the machine-independent work counters ([`Work`]).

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
}

impl Work {
    /// Total neighbour evaluations: the sum of the three counters.
    pub fn neighbour_evaluations(&self) -> u64 {
        self.flux_evaluations + self.stencil_evaluations + self.geometry_evaluations
    }
}
