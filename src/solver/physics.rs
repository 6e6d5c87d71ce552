//! Compressible Euler equations for an ideal gas (SCHEME.md §1; paper eq. 1–2).
//!
//! The conservative state is `U = (ρ, ρu, ρE)` with a momentum vector of the
//! space dimension `D`; the physical flux is `F(U)` and, in a frame moving with
//! velocity `w`, the transported flux is `H(U, w) = F(U) − w ⊗ U` (paper eq. 1).

use nalgebra::SVector;
use std::ops::{Add, AddAssign, Mul, Neg, Sub, SubAssign};

/// A vector of the space dimension.
pub type Vect<const D: usize> = SVector<f64, D>;

/// Conservative state `U = (ρ, ρu, ρE)` per unit volume (paper eq. 2).
///
/// The same type carries volume-integrated totals `V·U` (mass, momentum, total
/// energy) and fluxes, which are vectors of the same space.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Cons<const D: usize> {
    /// Density `ρ` (or mass, or mass flux).
    pub rho: f64,
    /// Momentum density `ρu` (or momentum, or momentum flux).
    pub mom: Vect<D>,
    /// Total energy density `ρE = ρε + ½ρ|u|²` (or energy, or energy flux).
    pub energy: f64,
}

impl<const D: usize> Cons<D> {
    /// The zero vector of the state space.
    pub fn zero() -> Self {
        Self {
            rho: 0.0,
            mom: Vect::<D>::zeros(),
            energy: 0.0,
        }
    }

    /// True when every component is finite.
    pub fn is_finite(&self) -> bool {
        self.rho.is_finite() && self.energy.is_finite() && self.mom.iter().all(|m| m.is_finite())
    }

    /// Largest absolute component, for residual norms.
    pub fn max_abs(&self) -> f64 {
        self.mom
            .iter()
            .fold(self.rho.abs().max(self.energy.abs()), |a, m| a.max(m.abs()))
    }
}

impl<const D: usize> Add for Cons<D> {
    type Output = Self;
    fn add(self, o: Self) -> Self {
        Self {
            rho: self.rho + o.rho,
            mom: self.mom + o.mom,
            energy: self.energy + o.energy,
        }
    }
}
impl<const D: usize> Sub for Cons<D> {
    type Output = Self;
    fn sub(self, o: Self) -> Self {
        Self {
            rho: self.rho - o.rho,
            mom: self.mom - o.mom,
            energy: self.energy - o.energy,
        }
    }
}
impl<const D: usize> Mul<f64> for Cons<D> {
    type Output = Self;
    fn mul(self, s: f64) -> Self {
        Self {
            rho: self.rho * s,
            mom: self.mom * s,
            energy: self.energy * s,
        }
    }
}
impl<const D: usize> Neg for Cons<D> {
    type Output = Self;
    fn neg(self) -> Self {
        self * -1.0
    }
}
impl<const D: usize> AddAssign for Cons<D> {
    fn add_assign(&mut self, o: Self) {
        self.rho += o.rho;
        self.mom += o.mom;
        self.energy += o.energy;
    }
}
impl<const D: usize> SubAssign for Cons<D> {
    fn sub_assign(&mut self, o: Self) {
        self.rho -= o.rho;
        self.mom -= o.mom;
        self.energy -= o.energy;
    }
}

/// Primitive state `(ρ, u, p)`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Prim<const D: usize> {
    /// Density `ρ`.
    pub rho: f64,
    /// Velocity `u`.
    pub vel: Vect<D>,
    /// Pressure `p`.
    pub p: f64,
}

/// Ideal-gas equation of state `p = (γ − 1) ρ ε` (SCHEME.md §1).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct IdealGas {
    /// Ratio of specific heats `γ > 1` (default 1.4).
    pub gamma: f64,
}

impl Default for IdealGas {
    fn default() -> Self {
        Self { gamma: 1.4 }
    }
}

impl IdealGas {
    /// A gas with ratio of specific heats `gamma`; error unless `gamma > 1` and finite.
    pub fn new(gamma: f64) -> Result<Self, String> {
        if !(gamma.is_finite() && gamma > 1.0) {
            return Err(format!("gamma must be finite and > 1, got {gamma}"));
        }
        Ok(Self { gamma })
    }

    /// Conservative from primitive: `ρE = p/(γ−1) + ½ρ|u|²`.
    pub fn to_cons<const D: usize>(&self, w: &Prim<D>) -> Cons<D> {
        Cons {
            rho: w.rho,
            mom: w.vel * w.rho,
            energy: w.p / (self.gamma - 1.0) + 0.5 * w.rho * w.vel.norm_squared(),
        }
    }

    /// Primitive from conservative: `u = ρu/ρ`, `p = (γ−1)(ρE − ½ρ|u|²)`.
    pub fn to_prim<const D: usize>(&self, u: &Cons<D>) -> Prim<D> {
        let vel = u.mom / u.rho;
        Prim {
            rho: u.rho,
            vel,
            p: (self.gamma - 1.0) * (u.energy - 0.5 * u.mom.dot(&vel)),
        }
    }

    /// Pressure of a conservative state.
    pub fn pressure<const D: usize>(&self, u: &Cons<D>) -> f64 {
        (self.gamma - 1.0) * (u.energy - 0.5 * u.mom.norm_squared() / u.rho)
    }

    /// Specific internal energy `ε = p / ((γ−1) ρ)`.
    pub fn internal_energy(&self, rho: f64, p: f64) -> f64 {
        p / ((self.gamma - 1.0) * rho)
    }

    /// Sound speed `c = sqrt(γ p / ρ)`.
    pub fn sound_speed(&self, rho: f64, p: f64) -> f64 {
        (self.gamma * p / rho).sqrt()
    }

    /// Entropy function `p / ρ^γ` (paper eq. 17).
    pub fn entropy(&self, rho: f64, p: f64) -> f64 {
        p / rho.powf(self.gamma)
    }

    /// Normal component of the flux in a moving frame, `H(U, w)·n = F(U)·n − (w·n) U`
    /// (paper eq. 1, SCHEME.md §1). Returns the flux and the primitive state used.
    pub fn flux_moving<const D: usize>(&self, u: &Cons<D>, w: &Vect<D>, n: &Vect<D>) -> Cons<D> {
        let prim = self.to_prim(u);
        self.flux_moving_prim(u, &prim, w, n)
    }

    /// As [`IdealGas::flux_moving`], with the primitive state supplied by the caller.
    pub fn flux_moving_prim<const D: usize>(
        &self,
        u: &Cons<D>,
        prim: &Prim<D>,
        w: &Vect<D>,
        n: &Vect<D>,
    ) -> Cons<D> {
        let un = prim.vel.dot(n);
        let wn = w.dot(n);
        let rel = un - wn;
        Cons {
            rho: u.rho * rel,
            mom: u.mom * rel + n * prim.p,
            energy: u.energy * rel + prim.p * un,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn prim_cons_round_trip() {
        let g = IdealGas::new(1.4).unwrap();
        let w = Prim::<2> {
            rho: 0.7,
            vel: Vect::<2>::new(0.3, -1.2),
            p: 2.5,
        };
        let back = g.to_prim(&g.to_cons(&w));
        assert!((back.rho - w.rho).abs() < 1e-15);
        assert!((back.vel - w.vel).norm() < 1e-15);
        assert!((back.p - w.p).abs() < 1e-14);
    }

    #[test]
    fn moving_flux_reduces_to_physical_flux() {
        // With w = 0 the flux is the Euler flux F(U)·n (paper eq. 2).
        let g = IdealGas::default();
        let w = Prim::<2> {
            rho: 1.3,
            vel: Vect::<2>::new(0.4, 0.1),
            p: 0.9,
        };
        let u = g.to_cons(&w);
        let n = Vect::<2>::new(1.0, 0.0);
        let f = g.flux_moving(&u, &Vect::<2>::zeros(), &n);
        let h = (u.energy + w.p) / w.rho;
        assert!((f.rho - 1.3 * 0.4).abs() < 1e-15);
        assert!((f.mom[0] - (1.3 * 0.16 + 0.9)).abs() < 1e-15);
        assert!((f.mom[1] - 1.3 * 0.4 * 0.1).abs() < 1e-15);
        assert!((f.energy - 1.3 * 0.4 * h).abs() < 1e-14);
        // A frame moving with the fluid sees only the pressure work.
        let f2 = g.flux_moving(&u, &w.vel, &n);
        assert!(f2.rho.abs() < 1e-15);
        assert!((f2.energy - 0.9 * 0.4).abs() < 1e-15);
    }

    #[test]
    fn bad_gamma_is_an_error() {
        assert!(IdealGas::new(1.0).is_err());
        assert!(IdealGas::new(f64::NAN).is_err());
    }
}
