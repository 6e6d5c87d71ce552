//! The solver: everything that computes a numerical result, and nothing that
//! reads a scene, writes a report or knows an exact solution.
//!
//! From the bottom up (each module imports only those before it):
//! [`physics`] (the Euler equations of an ideal gas), [`kernel`] (cubic
//! spline), [`exec`] (the operator's loops on the thread pool or, when small,
//! sequentially), [`neighbors`] (cell grid and pair lists), [`particles`] (the
//! shared particle state, work counters, phase timers and MOOD statistics),
//! [`checkpoint`] (records of a run), [`mls`] and [`mls_shape`]
//! (Moving-Least-Squares fits, paper §2.2), [`flux`] (numerical fluxes),
//! [`divergence`] (the pair quadrature of the SPH-ALE sum), [`mood`] (the a
//! posteriori MOOD pass over any operator that implements
//! [`mood::Operator`], and its detector chain, paper §3), [`settings`] (the
//! scheme's settings, written once), [`time`] (the scheme interface, SSP-RK3
//! and the one time loop), [`sph_ale`] (the SPH-ALE operator, paper eq. 3–5
//! and 10: its geometry passes, its flux pass, and in `sph_ale/scheme.rs` the
//! [`time::Scheme`] with ghost states and checkpoints that runs MOOD on every
//! stage) and [`av_sph`] (the classical artificial-viscosity comparison
//! scheme).

pub mod av_sph;
pub mod checkpoint;
pub mod divergence;
pub mod exec;
pub mod flux;
pub mod kernel;
pub mod mls;
pub mod mls_shape;
pub mod mood;
pub mod neighbors;
pub mod particles;
pub mod physics;
pub mod settings;
pub mod sph_ale;
pub mod time;
