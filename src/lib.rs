//! sphmood: a verification and convergence harness for the SPH-MOOD-MLS scheme of
//! Nogueira et al. (CMAME 310, 2016).
//!
//! Rooms, each importing only from the rooms listed before it:
//! - [`solver`]: the numerical method (physics, kernel, neighbours, particles,
//!   MLS, fluxes, settings, the time loop, SPH-ALE, MOOD, AV-SPH);
//! - [`scene`]: the declarative scene format, particle set-up and disk generation;
//! - [`plot`]: the figure engine;
//! - [`harness`]: what every study uses — running a case (the scene runner,
//!   the exact references, the one module that talks to the independent
//!   `sphmood-reference` crate), error measures and convergence fits, the case
//!   store, the sweep driver, the cost model, Slurm, provenance and output;
//! - [`studies`]: one module per study, each on the harness only (no study
//!   imports another).

pub mod harness;
pub mod plot;
pub mod scene;
pub mod solver;
pub mod studies;
