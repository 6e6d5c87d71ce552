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
//!   initial states); `t = t_end` for a transient run and, for a steady run,
//!   [`STEADY_CROSSINGS`] times the domain's width over `s` (the time a steady
//!   residual needs to fall by its tolerance); capped at `time.max_steps`.
//! - `n_nb = ω_D (2σ)^D`: lattice neighbours inside the cubic spline's support
//!   `2h` (`ω_1 = 2`, `ω_2 = π`).
//! - `f_d` ([`DEGREE_FACTOR`]): neighbour evaluations per particle, step and
//!   neighbour, by degree — three RK stages over half the pairs for degree 0,
//!   plus the MLS stencil points (and MOOD re-evaluations) for degrees ≥ 1.
//!
//! The constants are calibrated on the committed Ringleb sweep (`reports/ringleb/`:
//! 70–76 evaluations per particle-step for degree 0, 112–133 for degrees 1–3, a
//! steady state after about 1.6–1.9 time units) and checked against measured
//! `work` counts by `tests/test_cost_model.rs`. Wall time per evaluation grows
//! with the degree too (about 1.5× from linear to cubic on Ringleb), which this
//! count does not see.
use crate::scene::{Initial, Layout, Scene, SchemeName};
use crate::solver::physics::IdealGas;

/// Neighbour evaluations per particle, step and neighbour for degree 0, 1, 2, 3
/// (see the module doc).
pub const DEGREE_FACTOR: [f64; 4] = [1.4, 2.4, 2.5, 2.6];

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
        Initial::Exact { name } if name == "ringleb" => {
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
                .filter_map(|x| crate::study::exact::ringleb(&x[..]).ok())
                .map(|s| signal(g, &s))
                .fold(0.0, f64::max)
        }
        Initial::Exact { .. } => 0.0,
    };
    if s.is_finite() && s > 0.0 { s } else { 1.0 }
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
    let factor = if scene.scheme.name == SchemeName::AvSph {
        AV_FACTOR
    } else {
        DEGREE_FACTOR[scene.scheme.degree.min(3)]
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
        let s = crate::study::named_scene("sod-t1", &["particles.n=100".into()]).unwrap();
        let e = estimate(&s);
        assert_eq!(e.particles, 100);
        // 1D, σ = 2: 2 · 4 = 8 neighbours in the support.
        assert_eq!(e.neighbours, 8.0);
        // s = c_left = sqrt(1.4); h = 2/100; steps = 0.2 s / (0.3 h).
        let want = (0.2 * 1.4f64.sqrt() / (0.3 * 0.02)).ceil();
        assert_eq!(e.steps, want);
        assert_eq!(e.cost, 100.0 * want * 8.0 * DEGREE_FACTOR[0]);
        let r = crate::study::named_scene("ringleb", &["particles.n=64".into()]).unwrap();
        let e = estimate(&r);
        assert_eq!(e.particles, 64 * 64);
        assert!(e.steps > 50.0 && e.steps < 2000.0, "{e:?}");
        let b = crate::study::named_scene("bwp1", &["particles.generators=1000".into()]).unwrap();
        assert_eq!(estimate(&b).particles, 2000);
    }
}
