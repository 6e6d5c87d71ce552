//! sphmood: a verification and convergence harness for the SPH-MOOD-MLS scheme of
//! Nogueira et al. (CMAME 310, 2016).
//!
//! Rooms, each importing only from the rooms listed before it:
//! - [`solver`]: the numerical method (physics, kernel, neighbours, particles,
//!   MLS, fluxes, settings, the time loop, SPH-ALE, MOOD, AV-SPH);
//! - [`scene`]: the declarative scene format, particle set-up and disk generation;
//! - [`plot`]: the figure engine;
//! - [`study`]: the harness — the scene runner, exact references (the only
//!   module that talks to the independent `sphmood-reference` crate), error
//!   measures, the case store, provenance and the studies.

pub mod harness;
pub mod plot;
pub mod scene;
pub mod solver;
pub mod studies;
