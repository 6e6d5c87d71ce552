//! A cost model for the cases of a sweep: how many neighbour evaluations a case
//! will take, estimated from its scene before it runs. It orders and balances
//! cases (`--list-cases`, `--shard I/N`); it is not a timing.
//!
//! ```text
//! cost = N · steps · n_nb · f_d
//! ```
//!
//! - `N`: moving particles of the layout (a lattice: the product of its counts;
//!   zones: their sum; a disk of `G` Delaunay generators: `2G` triangle
//!   barycentres; a CSV layout: its rows).
//! - `steps = t / dt`, `dt = cfl · h / s` (the solver's step rule, SCHEME.md §4,
//!   with `h = σ Δx`, `Δx = (|Ω| / N)^(1/D)`, and `s` the largest `|u| + c` of the
//!   initial states — for an exact initial state, sampled: Ringleb's corners and
//!   centre, the isentropic vortex's centre and its circle `r = 1`); `t = t_end` for a transient run and, for a steady run,
//!   [`STEADY_CROSSINGS`] times the domain's width over `s` (the time a steady
//!   residual needs to fall by its tolerance); capped at `time.max_steps`.
//! - `n_nb = ω_D (2σ)^D`: lattice neighbours inside the cubic spline's support
//!   `2h` (`ω_1 = 2`, `ω_2 = π`).
//! - `f_d`: neighbour evaluations per particle, step and neighbour, by degree —
//!   the pair fluxes ([`FLUX_FACTOR`]: three RK stages over half the pairs, MOOD
//!   re-evaluations included) plus, for degrees ≥ 1, the MLS stencil points of
//!   every particle, ghosts included ([`MLS_FACTOR`] × `(N + ghosts) / N`), times
//!   [`LAGRANGIAN_FACTOR`] for Lagrangian motion.
//!
//! The constants are calibrated on the committed Ringleb sweep (`reports/ringleb/`:
//! 70–76 evaluations per particle-step for degree 0, 112–133 for degrees 1–3, a
//! steady state after about 1.6–1.9 time units) and checked against measured
//! `work` counts by `tests/test_cost_model.rs`. Wall time per evaluation grows
//! with the degree too (about 1.5× from linear to cubic on Ringleb), which this
//! count does not see.
use crate::scene::{ExactName, Initial, Layout, Scene, SchemeName};
use crate::solver::physics::IdealGas;

/// Pair-flux evaluations per particle, step and neighbour for degree 0, 1, 2, 3
/// (three RK stages over half the pairs, with the MOOD re-evaluations; Ringleb:
/// 70–76 per particle-step over 50 neighbours).
pub const FLUX_FACTOR: [f64; 4] = [1.4, 1.5, 1.5, 1.5];

/// MLS stencil-point evaluations per particle (moving or ghost), step and
/// neighbour, for degrees ≥ 1 (Ringleb 32²–256²: 33–38 per particle-step).
pub const MLS_FACTOR: f64 = 0.72;

/// Lagrangian runs, on top of the factors above, by dimension (1D, 2D) and
/// degree: they rebuild the pairs, the pair geometry and the MLS stencils every
/// stage, and their shocks raise the signal speed above the initial states'.
/// 1D: calibrated on Sod T1 at N = 50 and 100 (measured / estimated without it:
/// 4.8–5.9 for degree 0, 14–16 × 2.6/2.22 for degree 3); 2D: BWP1 with 300
/// generators, degree 0 (2.63 below the 1D value) and degree 3 (3.9 below).
/// Degrees 1 and 2 take the cubic value.
pub const LAGRANGIAN_FACTOR: [[f64; 4]; 2] = [[5.3, 17.6, 17.6, 17.6], [2.0, 4.4, 4.4, 4.4]];

/// AV-SPH: one pair loop per stage of its two-stage update, no MLS.
pub const AV_FACTOR: f64 = 1.0;

/// A steady run ends after about this many crossings of the domain's width at
/// the largest signal speed (Ringleb: 1.6–1.9 time units over a width of 0.4 at
/// `s ≈ 1.6`).
pub const STEADY_CROSSINGS: f64 = 7.0;

/// The estimate and its parts.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Estimate {
    /// Moving particles `N`.
    pub particles: usize,
    /// Estimated steps.
    pub steps: f64,
    /// Neighbours per particle `n_nb`.
    pub neighbours: f64,
    /// Per-degree factor `f_d`.
    pub factor: f64,
    /// `N · steps · n_nb · f_d`, neighbour evaluations.
    pub cost: f64,
}

/// Moving particles of a scene's layout (0 when it cannot be told, e.g. an
/// unreadable CSV file).
pub fn particles(scene: &Scene) -> usize {
    let d = scene.dimension;
    match &scene.particles {
        Layout::Lattice { n, .. } | Layout::Perturbed { n, .. } => n.per_axis(d).iter().product(),
        Layout::Zones { zones } => zones
            .iter()
            .map(|z| z.n.per_axis(d).iter().product::<usize>())
            .sum(),
        Layout::Disk { generators, .. } => 2 * generators,
        Layout::Csv { path } => std::fs::read_to_string(scene.base_dir.join(path))
            .map(|t| {
                t.lines()
                    .filter(|l| !l.trim().is_empty())
                    .count()
                    .saturating_sub(1)
            })
            .unwrap_or(0),
    }
}

/// Fixed ghost particles of a lattice with a ghost layer: `Π (n_i + 2L) − Π n_i`.
pub fn ghosts(scene: &Scene) -> usize {
    match (&scene.boundary, &scene.particles) {
        (crate::scene::Boundary::Ghost { layers }, Layout::Lattice { n, .. }) => {
            let per = n.per_axis(scene.dimension);
            per.iter().map(|k| k + 2 * layers).product::<usize>() - per.iter().product::<usize>()
        }
        _ => 0,
    }
}

/// Volume of the domain and its width (the largest extent).
fn domain(scene: &Scene) -> (f64, f64) {
    let ext = |min: &[f64], max: &[f64]| -> (f64, f64) {
        let e: Vec<f64> = min.iter().zip(max).map(|(a, b)| (b - a).abs()).collect();
        (e.iter().product(), e.iter().copied().fold(0.0, f64::max))
    };
    match &scene.particles {
        Layout::Lattice { min, max, .. } | Layout::Perturbed { min, max, .. } => ext(min, max),
        Layout::Zones { zones } => zones.iter().fold((0.0, 0.0), |(v, w), z| {
            let (zv, zw) = ext(&z.min, &z.max);
            (v + zv, w + zw)
        }),
        Layout::Disk { radius, .. } => (std::f64::consts::PI * radius * radius, 2.0 * radius),
        Layout::Csv { .. } => (1.0, 1.0),
    }
}

/// `|u| + c` of a primitive state `[ρ, u(, v), p]`.
fn signal(gamma: f64, s: &[f64]) -> f64 {
    if s.len() < 3 || s[0] <= 0.0 || s[s.len() - 1] <= 0.0 {
        return 0.0;
    }
    let rho = s[0];
    let p = s[s.len() - 1];
    let u = s[1..s.len() - 1].iter().map(|x| x * x).sum::<f64>().sqrt();
    u + (gamma * p / rho).sqrt()
}

/// The largest signal speed `|u| + c` of the initial state (1 if unknown).
fn signal_speed(scene: &Scene) -> f64 {
    let g = scene.gamma;
    if IdealGas::new(g).is_err() {
        return 1.0;
    }
    let s = match &scene.initial {
        Initial::Riemann { left, right, .. } => signal(g, left).max(signal(g, right)),
        Initial::Radial {
            inside, outside, ..
        } => signal(g, inside).max(signal(g, outside)),
        Initial::Uniform { state } => signal(g, state),
        Initial::PointBlast {
            radius,
            energy,
            ambient,
            ..
        } => {
            // The deposited energy per unit mass e gives c = sqrt(γ(γ−1)e).
            let vol = if scene.dimension == 1 {
                2.0 * radius
            } else {
                std::f64::consts::PI * radius * radius
            };
            let rho = ambient.first().copied().unwrap_or(1.0).max(1e-300);
            let e = energy / (rho * vol.max(1e-300));
            signal(g, ambient).max((g * (g - 1.0) * e).sqrt())
        }
        Initial::Exact {
            name: ExactName::Ringleb,
            ..
        } => {
            let pts: Vec<[f64; 2]> = match &scene.particles {
                Layout::Lattice { min, max, .. } if min.len() == 2 && max.len() == 2 => vec![
                    [min[0], min[1]],
                    [min[0], max[1]],
                    [max[0], min[1]],
                    [max[0], max[1]],
                    [0.5 * (min[0] + max[0]), 0.5 * (min[1] + max[1])],
                ],
                _ => vec![],
            };
            pts.iter()
                .filter_map(|x| crate::harness::exact::ringleb(&x[..]).ok())
                .map(|s| signal(g, &s.to_vec()))
                .fold(0.0, f64::max)
        }
        Initial::Exact {
            name: ExactName::IsentropicVortex,
            vortex: Some(v),
        } => vortex_signal(g, v),
        Initial::Exact { .. } => 0.0,
    };
    if s.is_finite() && s > 0.0 { s } else { 1.0 }
}

/// The largest `|u| + c` of Shu's isentropic vortex at `t = 0`: at its centre
/// and on the circle `r = 1` around it, where the swirl `β/(2π) e^((1−r²)/2)`
/// peaks, in 16 directions (the carrying velocity adds most where the swirl is
/// parallel to it); 0 if the vortex is not a valid one.
fn vortex_signal(gamma: f64, v: &crate::scene::VortexSpec) -> f64 {
    let Ok(e) = crate::harness::exact::Vortex::new(gamma, v.strength, &v.center, &v.velocity)
    else {
        return 0.0;
    };
    let (cx, cy) = (
        v.center.first().copied().unwrap_or(0.0),
        v.center.get(1).copied().unwrap_or(0.0),
    );
    std::iter::once([cx, cy])
        .chain((0..16).map(|k| {
            let a = k as f64 * std::f64::consts::PI / 8.0;
            [cx + a.cos(), cy + a.sin()]
        }))
        .filter_map(|x| e.state(&x, 0.0).ok().map(|s| s.to_vec()))
        .map(|s| signal(gamma, &s))
        .fold(0.0, f64::max)
}

/// The cost estimate of a scene (module doc).
pub fn estimate(scene: &Scene) -> Estimate {
    let d = scene.dimension.clamp(1, 3);
    let n = particles(scene);
    let (vol, width) = domain(scene);
    let dx = (vol / n.max(1) as f64).powf(1.0 / d as f64);
    let sigma = scene.scheme.sigma;
    let h = sigma * dx;
    let s = signal_speed(scene);
    let cfl = scene.scheme.cfl.max(1e-6);
    let t = match scene.time.steady {
        Some(_) => (STEADY_CROSSINGS * width / s).min(scene.time.t_end),
        None => scene.time.t_end,
    };
    let steps = (t * s / (cfl * h))
        .ceil()
        .clamp(1.0, scene.time.max_steps.max(1) as f64);
    let omega = [2.0, std::f64::consts::PI, 4.0 / 3.0 * std::f64::consts::PI][d - 1];
    let neighbours = omega * (2.0 * sigma).powi(d as i32);
    let deg = scene.scheme.degree.min(3);
    let lag = if scene.motion == crate::solver::particles::Motion::Lagrangian {
        LAGRANGIAN_FACTOR[(d - 1).min(1)]
    } else {
        [1.0; 4]
    };
    let factor = if scene.scheme.name == SchemeName::AvSph {
        AV_FACTOR * lag[0]
    } else if deg == 0 {
        FLUX_FACTOR[0] * lag[0]
    } else {
        let all = (n + ghosts(scene)) as f64 / n.max(1) as f64;
        (FLUX_FACTOR[deg] + MLS_FACTOR * all) * lag[deg]
    };
    Estimate {
        particles: n,
        steps,
        neighbours,
        factor,
        cost: n as f64 * steps * neighbours * factor,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parts_of_the_estimate() {
        let s = crate::harness::named_scene("sod-t1", &["particles.n=100".into()]).unwrap();
        let e = estimate(&s);
        assert_eq!(e.particles, 100);
        // 1D, σ = 2: 2 · 4 = 8 neighbours in the support.
        assert_eq!(e.neighbours, 8.0);
        // s = c_left = sqrt(1.4); h = 2/100; steps = 0.2 s / (0.3 h).
        let want = (0.2 * 1.4f64.sqrt() / (0.3 * 0.02)).ceil();
        assert_eq!(e.steps, want);
        // The same product, in another order: equal to round-off.
        let cost = 100.0 * want * 8.0 * FLUX_FACTOR[0] * LAGRANGIAN_FACTOR[0][0];
        assert!(
            (e.cost - cost).abs() <= 1e-12 * cost,
            "{} vs {cost}",
            e.cost
        );
        let r = crate::harness::named_scene("ringleb", &["particles.n=64".into()]).unwrap();
        let e = estimate(&r);
        assert_eq!(e.particles, 64 * 64);
        // 5 ghost layers: 74² − 64².
        assert_eq!(ghosts(&r), 74 * 74 - 64 * 64);
        assert!(e.steps > 50.0 && e.steps < 2000.0, "{e:?}");
        let b = crate::harness::named_scene("bwp1", &["particles.generators=1000".into()]).unwrap();
        assert_eq!(estimate(&b).particles, 2000);
    }

    #[test]
    fn the_vortex_signal_speed_is_its_swirl_and_sound_at_r_1() {
        // β = 5, γ = 1.4: at r = 1 the swirl is β/(2π) and T = 1 − (γ−1)β²/(8γπ²).
        let g: f64 = 1.4;
        let beta: f64 = 5.0;
        let pi = std::f64::consts::PI;
        let swirl = beta / (2.0 * pi);
        let c = (g * (1.0 - (g - 1.0) * beta * beta / (8.0 * g * pi * pi))).sqrt();
        let at_rest = crate::harness::named_scene("vortex-lagrangian", &[]).unwrap();
        assert!((signal_speed(&at_rest) - (swirl + c)).abs() < 1e-12);
        // Carried by (1, 1): the swirl is parallel to it at one of the 16 directions.
        let carried = crate::harness::named_scene("vortex", &[]).unwrap();
        let want = 2f64.sqrt() + swirl + c;
        assert!((signal_speed(&carried) - want).abs() < 1e-12);
        // 32² on [−5, 5]², σ = 2, CFL 0.8: steps = ⌈2 s / (0.8 · 0.625)⌉.
        assert_eq!(estimate(&carried).steps, (2.0 * want / 0.5).ceil());
    }
}
