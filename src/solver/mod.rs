//! The solver: everything that computes a numerical result, and nothing that
//! reads a scene, writes a report or knows an exact solution.
//!
//! From the bottom up: [`physics`] (the Euler equations of an ideal gas),
//! [`kernel`] (cubic spline), [`neighbors`] (cell grid and pair lists),
//! [`particles`] (the shared particle state and work counters), [`mls`]
//! (Moving-Least-Squares fits, paper §2.2), [`flux`] (numerical fluxes),
//! [`divergence`] (the pair quadrature of the SPH-ALE sum),
//! [`settings`] (the scheme's settings, written once), [`time`] (the scheme
//! interface, SSP-RK3 and the one time loop; its checkpoints are
//! [`checkpoint`] records), [`sph_ale`] (the SPH-ALE
//! operator, paper eq. 3–5 and 10), [`mood`] (the a posteriori MOOD pass over
//! an SPH-ALE stage and its detector chain, paper §3) and [`av_sph`] (the
//! classical artificial-viscosity comparison scheme); [`exec`] runs the
//! operator's loops on the thread pool or, when small, sequentially.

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
