//! Adapters to the independent exact solutions of the `sphmood-reference` crate
//! (SCHEME.md §5). This is the only module of the harness that imports it; the
//! solver modules never do (a test checks that), so a bug cannot hide in code
//! shared by the thing checked and the check.

use crate::scene::{ExactName, Initial, Scene};
use sphmood_reference::riemann::{PrimState1, RiemannSolution};
use std::sync::Arc;

/// An exact 2D state (primitive variables).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct State2 {
    /// Density ρ.
    pub rho: f64,
    /// Velocity, x component.
    pub u: f64,
    /// Velocity, y component.
    pub v: f64,
    /// Pressure p.
    pub p: f64,
}

impl State2 {
    /// `[ρ, u, v, p]`, the order of a scene's states.
    pub fn to_vec(self) -> Vec<f64> {
        vec![self.rho, self.u, self.v, self.p]
    }
}

/// An exact 1D state (primitive variables).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct State1 {
    /// Density ρ.
    pub rho: f64,
    /// Velocity u.
    pub u: f64,
    /// Pressure p.
    pub p: f64,
}

/// Exact state of Ringleb's flow at `x = [x, y]` (γ = 1.4).
pub fn ringleb(x: &[f64]) -> Result<State2, String> {
    if x.len() != 2 {
        return Err(format!(
            "ringleb: needs a 2D point, got {} coordinates",
            x.len()
        ));
    }
    let s = sphmood_reference::ringleb::state_at(x[0], x[1]).map_err(|e| e.to_string())?;
    Ok(State2 {
        rho: s.rho,
        u: s.u,
        v: s.v,
        p: s.p,
    })
}

/// An exact planar Riemann problem placed at `x0`.
pub struct Riemann {
    sol: RiemannSolution,
    x0: f64,
}

impl Riemann {
    /// The exact solution for `left`/`right` states `[ρ, u, p]` with ratio γ.
    pub fn new(left: &[f64], right: &[f64], gamma: f64, x0: f64) -> Result<Self, String> {
        if left.len() != 3 || right.len() != 3 {
            return Err("riemann: states must be [rho, u, p]".into());
        }
        let l = PrimState1::new(left[0], left[1], left[2]);
        let r = PrimState1::new(right[0], right[1], right[2]);
        let sol = RiemannSolution::new(l, r, gamma).map_err(|e| e.to_string())?;
        Ok(Self { sol, x0 })
    }

    /// The state at position `x` and time `t > 0`.
    pub fn at(&self, x: f64, t: f64) -> State1 {
        let s = self.sol.sample((x - self.x0) / t);
        State1 {
            rho: s.rho,
            u: s.u,
            p: s.p,
        }
    }

    /// Star-region pressure and velocity.
    pub fn star(&self) -> (f64, f64) {
        let s = self.sol.star();
        (s.p_star, s.u_star)
    }
}

/// Shu's isentropic vortex of a scene's `initial.vortex` with ratio `gamma`:
/// `state(x, t)` is the state at `x = [x, y]` and time `t`.
pub struct Vortex {
    v: sphmood_reference::vortex::IsentropicVortex,
}

impl Vortex {
    /// The vortex of strength `strength` centred at `center` at `t = 0`,
    /// carried by `velocity`.
    pub fn new(
        gamma: f64,
        strength: f64,
        center: &[f64],
        velocity: &[f64],
    ) -> Result<Self, String> {
        if center.len() != 2 || velocity.len() != 2 {
            return Err("isentropic-vortex: center and velocity need 2 numbers each".into());
        }
        let v = sphmood_reference::vortex::IsentropicVortex::new(
            gamma,
            strength,
            [center[0], center[1]],
            [velocity[0], velocity[1]],
        )
        .map_err(|e| format!("isentropic-vortex: {e}"))?;
        Ok(Self { v })
    }

    /// The state at `x = [x, y]` and time `t`.
    pub fn state(&self, x: &[f64], t: f64) -> Result<State2, String> {
        if x.len() != 2 {
            return Err(format!(
                "isentropic-vortex: needs a 2D point, got {} coordinates",
                x.len()
            ));
        }
        let s = self
            .v
            .state_at(x[0], x[1], t)
            .map_err(|e| format!("isentropic-vortex: {e}"))?;
        let [rho, u, v, p] = s;
        Ok(State2 { rho, u, v, p })
    }
}

/// A pointwise exact solution `(x, t) ↦` state.
pub type ExactAt = Arc<dyn Fn(&[f64], f64) -> Result<State2, String> + Send + Sync>;

/// The exact solution a scene names (`initial.name`), if any, and whether it
/// depends on time.
pub fn for_scene(scene: &Scene) -> Result<Option<(ExactAt, bool)>, String> {
    match &scene.initial {
        Initial::Exact {
            name: ExactName::Ringleb,
            ..
        } => Ok(Some((Arc::new(|x: &[f64], _t: f64| ringleb(x)), false))),
        Initial::Exact {
            name: ExactName::IsentropicVortex,
            vortex: Some(v),
        } => {
            let vx = Vortex::new(scene.gamma, v.strength, &v.center, &v.velocity)?;
            Ok(Some((
                Arc::new(move |x: &[f64], t: f64| vx.state(x, t)),
                v.moves(),
            )))
        }
        _ => Ok(None),
    }
}
