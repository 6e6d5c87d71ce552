//! Particle set-up for the circular blast-wave problems (paper §4.3; SCHEME.md §6).
//!
//! The paper builds the blast-wave particles in three steps:
//!
//! 1. a set of *generators* in the open disk of radius `R = 1.5` centred at the
//!    origin — a regular radially symmetric (polar) set, or an unstructured set;
//!    the paper uses 74 651 generators;
//! 2. the (unique up to co-circular ties) Delaunay triangulation of the generators;
//! 3. one particle at each triangle's barycentre, with the triangle's area as the
//!    particle volume `V_i`.
//!
//! Step 1 is [`disk_generators`] (with the ring layout of the polar set exposed by
//! [`polar_rings`]), steps 2–3 are [`barycentre_particles`], and
//! [`blast_disk_particles`] chains them. Because the triangles tile the convex hull
//! of the generators, `Σ V_i` equals the area of that hull; [`convex_hull`] and
//! [`polygon_area`] compute it independently of the triangulation so that tests
//! can check the identity.

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha20Rng;
use spade::{DelaunayTriangulation, Point2, Triangulation};

/// Hard-core distance of the random set's interior points, in mean spacings Δ.
pub const HARD_CORE: f64 = 0.6;

/// Which generator set to build (paper §4.3: "a regular and radially symmetric and
/// a unstructured set of 74651 generators").
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum GeneratorSet {
    /// The regular, radially symmetric set: the centre plus concentric rings of
    /// equally spaced points (see [`polar_rings`]).
    Polar,
    /// The unstructured set: equally spaced points on the boundary circle plus
    /// random interior points drawn with a ChaCha20 generator seeded by `seed`
    /// (see [`disk_generators`] for the draw).
    Random {
        /// Seed of the `ChaCha20Rng` (through `SeedableRng::seed_from_u64`, which
        /// is portable and value-stable), so a seed gives the same set everywhere.
        seed: u64,
    },
}

/// Ring layout of the polar generator set.
///
/// Ring `k = 1..=K` has radius `r_k = k Δr` with `Δr = R / K` (so the outer ring is
/// exactly on the circle `r = R`) and `n_k = max(3, round(2π r_k / (α Δr)))` =
/// `max(3, round(2π k / α))` equally spaced points, i.e. an arc spacing of about
/// `α Δr`. The centre is one more generator, so the total is `1 + Σ n_k`.
#[derive(Debug, Clone, PartialEq)]
pub struct PolarRings {
    /// Disk radius `R`.
    pub radius: f64,
    /// Radial spacing `Δr = R / K`.
    pub dr: f64,
    /// Arc-to-radial spacing ratio `α` (close to 1; chosen to hit the target count).
    pub arc_factor: f64,
    /// `counts[k - 1] = n_k`, the number of points on ring `k`, for `k = 1..=K`.
    pub counts: Vec<usize>,
}

impl PolarRings {
    /// Number of rings `K`.
    pub fn num_rings(&self) -> usize {
        self.counts.len()
    }

    /// Total number of generators `1 + Σ n_k` (the centre included).
    pub fn num_points(&self) -> usize {
        1 + self.counts.iter().sum::<usize>()
    }

    /// Angular phase of ring `k` (1-based) in units of its own angular spacing
    /// `2π / n_k`: 0 on even rings, ½ on odd rings.
    ///
    /// The half-spacing shift on odd rings keeps neighbouring rings from starting
    /// on the same ray `θ = 0`; two aligned pairs of points on neighbouring rings
    /// form an isosceles trapezoid, which is always cyclic, so its Delaunay
    /// diagonal is a tie. Ties are harmless for spade (exact predicates; it keeps a
    /// deterministic choice and both choices give positive-area triangles), the
    /// shift only makes them rarer. It does not remove alignments at other angles,
    /// which the rounding of `n_k` produces anyway.
    pub fn phase(k: usize) -> f64 {
        if k % 2 == 1 { 0.5 } else { 0.0 }
    }

    /// Generator coordinates: the centre first, then ring 1, ring 2, …, each ring
    /// counter-clockwise from its phase, point `j` at angle `2π (j + phase(k)) / n_k`.
    pub fn points(&self) -> Vec<[f64; 2]> {
        let mut pts = Vec::with_capacity(self.num_points());
        pts.push([0.0, 0.0]);
        let k_max = self.counts.len();
        for (idx, &n_k) in self.counts.iter().enumerate() {
            let k = idx + 1;
            // The outer ring is set to R itself, not K · (R / K), so it is exactly on
            // the circle up to the rounding of cos/sin.
            let r_k = if k == k_max {
                self.radius
            } else {
                k as f64 * self.dr
            };
            let phase = Self::phase(k);
            for j in 0..n_k {
                let theta = std::f64::consts::TAU * (j as f64 + phase) / n_k as f64;
                pts.push([r_k * theta.cos(), r_k * theta.sin()]);
            }
        }
        pts
    }
}

/// Polar ring point count `1 + Σ_{k=1}^{K} max(3, round(2π k / α))`.
fn polar_count(k_rings: usize, alpha: f64) -> usize {
    1 + (1..=k_rings).map(|k| ring_count(k, alpha)).sum::<usize>()
}

/// Points on ring `k` for arc factor `α`: `max(3, round(2π k / α))`.
fn ring_count(k: usize, alpha: f64) -> usize {
    let n = (std::f64::consts::TAU * k as f64 / alpha).round();
    (n as usize).max(3)
}

fn check_inputs(n_target: usize, radius: f64) -> Result<(), String> {
    if n_target < 7 {
        return Err(format!(
            "n_target = {n_target} is too small: need at least 7 generators"
        ));
    }
    if !(radius.is_finite() && radius > 0.0) {
        return Err(format!(
            "radius = {radius} must be finite and positive (0 < radius < inf)"
        ));
    }
    Ok(())
}

/// Ring layout of the polar generator set with a total count as close as possible
/// to `n_target` (paper §4.3, "regular and radially symmetric" set).
///
/// With `K` rings and `α = 1` the count is `1 + Σ round(2πk) ≈ 1 + πK(K+1)`, which
/// moves in steps of about `2πK` as `K` changes, so `K` alone cannot hit a given
/// target. The arc factor `α` (arc spacing `α Δr`) is the fine control: for each
/// `K` within ±1 of `K₀ = round((√(1 + 4(n−1)/π) − 1)/2)` the count, a
/// non-increasing step function of `α`, is bisected over `α ∈ [0.75, 1.35]` for
/// its crossing of `n_target`; the layout with the smallest `|count − n_target|`
/// wins, ties going to the `α` closest to 1 (the most isotropic spacing). For
/// 74 651 this gives `K = 154`, `α ≈ 1.005` and an exact hit (see the tests).
///
/// Errors: `n_target < 7`, `radius` not finite and positive.
pub fn polar_rings(n_target: usize, radius: f64) -> Result<PolarRings, String> {
    check_inputs(n_target, radius)?;
    const ALPHA_LO: f64 = 0.75;
    const ALPHA_HI: f64 = 1.35;
    let n = n_target as f64;
    let k0 = (((1.0 + 4.0 * (n - 1.0) / std::f64::consts::PI).sqrt() - 1.0) / 2.0).round();
    let k0 = (k0 as usize).max(1);
    // (|count − n|, |ln α|, K, α)
    let mut best: Option<(usize, f64, usize, f64)> = None;
    for k_rings in k0.saturating_sub(1).max(1)..=k0 + 1 {
        let mut candidates = Vec::with_capacity(2);
        if polar_count(k_rings, ALPHA_LO) < n_target {
            // Even the densest rings are too few: the closest is the densest.
            candidates.push(ALPHA_LO);
        } else if polar_count(k_rings, ALPHA_HI) >= n_target {
            candidates.push(ALPHA_HI);
        } else {
            // Invariant: count(lo) >= n_target > count(hi).
            let (mut lo, mut hi) = (ALPHA_LO, ALPHA_HI);
            for _ in 0..200 {
                let mid = 0.5 * (lo + hi);
                if mid <= lo || mid >= hi {
                    break;
                }
                if polar_count(k_rings, mid) >= n_target {
                    lo = mid;
                } else {
                    hi = mid;
                }
            }
            candidates.push(lo);
            candidates.push(hi);
        }
        for alpha in candidates {
            let count = polar_count(k_rings, alpha);
            let key = (count.abs_diff(n_target), alpha.ln().abs(), k_rings, alpha);
            let better = match best {
                None => true,
                Some((d, l, _, _)) => key.0 < d || (key.0 == d && key.1 < l),
            };
            if better {
                best = Some(key);
            }
        }
    }
    let (_, _, k_rings, alpha) = best.ok_or_else(|| "polar_rings: no ring layout".to_string())?;
    Ok(PolarRings {
        radius,
        dr: radius / k_rings as f64,
        arc_factor: alpha,
        counts: (1..=k_rings).map(|k| ring_count(k, alpha)).collect(),
    })
}

/// Generators in the closed disk of radius `radius` centred at the origin (paper
/// §4.3), about `n_target` of them.
///
/// - [`GeneratorSet::Polar`]: the layout of [`polar_rings`] (centre + `K` rings,
///   outer ring on the circle); the count is the closest reachable to `n_target`
///   (exact for 74 651; the tests allow ±1 for `n_target ≥ 100`, ±3 below).
/// - [`GeneratorSet::Random`]: exactly `n_target` points. With the mean spacing
///   `Δ = √(πR²/n)`, `n_b = round(2πR/Δ)` (clamped to `3..=n−1`) points are
///   equally spaced on the circle `r = R`, so the convex hull follows the circle
///   and the edge particles are not slivers; the other `n − n_b` points are drawn
///   uniformly in the disk of radius `R − Δ/2` (rejection from the square
///   `[−(R−Δ/2), R−Δ/2]²`, which needs only `+`, `×` and comparisons, so the
///   draw is bit-reproducible across platforms) and a candidate closer than
///   [`HARD_CORE`]` Δ` to an accepted interior point is rejected (random sequential
///   adsorption on a cell grid). A pure Poisson draw puts point pairs arbitrarily
///   close and so makes near-zero-area triangles, whose tiny particles set the
///   time step (with a hard core of 0.2 Δ the smallest volume was 0.018 of the
///   mean); 0.6 Δ, about half the random-sequential-adsorption jamming distance
///   at this density, keeps the set unstructured (no lattice order) while the
///   volumes stay within a factor of a few of the mean. The interior points keep ≥ `Δ/2` from the circle, i.e. well
///   clear of the boundary points.
///
/// The ring and boundary coordinates use `f64::cos`/`sin`, whose last bit may
/// differ between platforms' math libraries.
///
/// Errors: `n_target < 7`, `radius` not finite and positive.
pub fn disk_generators(
    set: &GeneratorSet,
    n_target: usize,
    radius: f64,
) -> Result<Vec<[f64; 2]>, String> {
    check_inputs(n_target, radius)?;
    match set {
        GeneratorSet::Polar => Ok(polar_rings(n_target, radius)?.points()),
        GeneratorSet::Random { seed } => random_generators(*seed, n_target, radius),
    }
}

/// Mean spacing `Δ = √(πR²/n)` and boundary count `n_b` of the random set.
fn random_layout(n_target: usize, radius: f64) -> (f64, usize) {
    let spacing = radius * (std::f64::consts::PI / n_target as f64).sqrt();
    let n_b = (std::f64::consts::TAU * radius / spacing).round() as usize;
    (spacing, n_b.clamp(3, n_target - 1))
}

fn random_generators(seed: u64, n_target: usize, radius: f64) -> Result<Vec<[f64; 2]>, String> {
    let (spacing, n_b) = random_layout(n_target, radius);
    let mut pts = Vec::with_capacity(n_target);
    for j in 0..n_b {
        let theta = std::f64::consts::TAU * j as f64 / n_b as f64;
        pts.push([radius * theta.cos(), radius * theta.sin()]);
    }

    let n_interior = n_target - n_b;
    let rho = radius - 0.5 * spacing;
    let d_min = HARD_CORE * spacing;
    let d_min2 = d_min * d_min;
    // Cell grid over [−ρ, ρ]² with cell size ≥ d_min, so a conflict can only be in
    // the 3 × 3 block around the candidate's cell. Linked lists: head per cell,
    // next per interior point.
    let cell = (0.5 * spacing).max(d_min);
    let n_cells_1d = ((2.0 * rho / cell).ceil() as usize).max(1);
    let mut head = vec![usize::MAX; n_cells_1d * n_cells_1d];
    let mut next: Vec<usize> = Vec::with_capacity(n_interior);
    let mut interior: Vec<[f64; 2]> = Vec::with_capacity(n_interior);
    let cell_of =
        |c: f64| -> usize { (((c + rho) / cell).floor().max(0.0) as usize).min(n_cells_1d - 1) };

    let mut rng = ChaCha20Rng::seed_from_u64(seed);
    let max_attempts = 1000 * n_interior as u64 + 10_000;
    let mut attempts = 0_u64;
    while interior.len() < n_interior {
        attempts += 1;
        if attempts > max_attempts {
            return Err(format!(
                "random generators: gave up after {max_attempts} draws with {} of {n_interior} \
                 interior points placed (n_target = {n_target})",
                interior.len()
            ));
        }
        let u: f64 = rng.random();
        let v: f64 = rng.random();
        let x = rho * (2.0 * u - 1.0);
        let y = rho * (2.0 * v - 1.0);
        if x * x + y * y >= rho * rho {
            continue;
        }
        let (cx, cy) = (cell_of(x), cell_of(y));
        let mut clash = false;
        'search: for gy in cy.saturating_sub(1)..=(cy + 1).min(n_cells_1d - 1) {
            for gx in cx.saturating_sub(1)..=(cx + 1).min(n_cells_1d - 1) {
                let mut i = head[gy * n_cells_1d + gx];
                while i != usize::MAX {
                    let [px, py] = interior[i];
                    let (dx, dy) = (px - x, py - y);
                    if dx * dx + dy * dy < d_min2 {
                        clash = true;
                        break 'search;
                    }
                    i = next[i];
                }
            }
        }
        if clash {
            continue;
        }
        let c = cy * n_cells_1d + cx;
        next.push(head[c]);
        head[c] = interior.len();
        interior.push([x, y]);
    }
    pts.extend(interior);
    Ok(pts)
}

/// Particles at the barycentres of a Delaunay triangulation (paper §4.3).
#[derive(Debug, Clone, PartialEq)]
pub struct TriParticles {
    /// Barycentre `(x₀ + x₁ + x₂)/3` of each kept triangle.
    pub positions: Vec<[f64; 2]>,
    /// Area of each kept triangle, the particle volume `V_i`.
    pub volumes: Vec<f64>,
    /// Number of triangles not made particles because their area was below
    /// `1e−14 ×` the mean triangle area.
    pub dropped_degenerate: usize,
}

/// Relative area below which a triangle is degenerate and not made a particle.
pub const DEGENERATE_AREA_FRACTION: f64 = 1e-14;

/// One particle per Delaunay triangle of `generators`, at the triangle's barycentre
/// with the triangle's area as its volume (paper §4.3: "the particles are matched
/// to the barycenters of the triangulation", giving the initial volumes `V_i`).
///
/// The triangulation is spade's `DelaunayTriangulation<Point2<f64>>` (bulk load,
/// exact predicates). A triangle with area `A = ½ |(p₁ − p₀) × (p₂ − p₀)|` below
/// [`DEGENERATE_AREA_FRACTION`] × (mean triangle area) is dropped and counted in
/// `dropped_degenerate`; the kept volumes then sum to the convex-hull area of
/// the generators minus the dropped areas.
///
/// Output order: sorted by the squared radius `x² + y²` of the barycentre, ties
/// broken by a trigonometry-free pseudo-angle, so the order depends only on the
/// particle set (not on spade's internal face order) and is the same on every
/// platform. Distinct triangles have distinct barycentres (each lies inside its
/// own triangle), so the order is total.
///
/// Errors: fewer than 3 generators, a non-finite or out-of-range coordinate
/// (spade accepts `|c| = 0` or `2^−142 ≤ |c| ≤ 2^201`), duplicate generators, or
/// all generators collinear (no triangle).
pub fn barycentre_particles(generators: &[[f64; 2]]) -> Result<TriParticles, String> {
    if generators.len() < 3 {
        return Err(format!(
            "generators: {} points given, need at least 3",
            generators.len()
        ));
    }
    for (i, p) in generators.iter().enumerate() {
        if !(p[0].is_finite() && p[1].is_finite()) {
            return Err(format!("generators[{i}] = {p:?} is not finite"));
        }
    }
    let vertices: Vec<Point2<f64>> = generators.iter().map(|p| Point2::new(p[0], p[1])).collect();
    let tri = DelaunayTriangulation::<Point2<f64>>::bulk_load(vertices).map_err(|e| {
        format!("generators: Delaunay triangulation rejected a coordinate ({e}); allowed |c| = 0 or 2^-142 <= |c| <= 2^201")
    })?;
    if tri.num_vertices() != generators.len() {
        return Err(format!(
            "generators: {} duplicate point(s) among {}",
            generators.len() - tri.num_vertices(),
            generators.len()
        ));
    }
    let mut tris: Vec<([f64; 2], f64)> = Vec::with_capacity(tri.num_inner_faces());
    for face in tri.inner_faces() {
        let [a, b, c] = face.vertices().map(|v| v.position());
        let cross = (b.x - a.x) * (c.y - a.y) - (c.x - a.x) * (b.y - a.y);
        let area = 0.5 * cross.abs();
        let centre = [(a.x + b.x + c.x) / 3.0, (a.y + b.y + c.y) / 3.0];
        tris.push((centre, area));
    }
    if tris.is_empty() {
        return Err("generators: all points are collinear, no triangle".to_string());
    }
    let mean_area = tris.iter().map(|t| t.1).sum::<f64>() / tris.len() as f64;
    let threshold = DEGENERATE_AREA_FRACTION * mean_area;
    let n_all = tris.len();
    tris.retain(|t| t.1 >= threshold);
    let dropped_degenerate = n_all - tris.len();
    tris.sort_by(|p, q| {
        let (kp, kq) = (sort_key(p.0), sort_key(q.0));
        kp.0.total_cmp(&kq.0).then(kp.1.total_cmp(&kq.1))
    });
    Ok(TriParticles {
        positions: tris.iter().map(|t| t.0).collect(),
        volumes: tris.iter().map(|t| t.1).collect(),
        dropped_degenerate,
    })
}

/// `(x² + y², pseudo-angle)`; the pseudo-angle is the "diamond angle" in `[0, 4)`,
/// monotone in the polar angle, computed without trigonometry.
fn sort_key(p: [f64; 2]) -> (f64, f64) {
    let [x, y] = p;
    let r2 = x * x + y * y;
    let angle = if x == 0.0 && y == 0.0 {
        0.0
    } else if y >= 0.0 {
        if x >= 0.0 {
            y / (x + y)
        } else {
            1.0 - x / (y - x)
        }
    } else if x < 0.0 {
        2.0 - y / (-x - y)
    } else {
        3.0 + x / (x - y)
    };
    (r2, angle)
}

/// Generators and barycentre particles for the blast-wave disk in one call:
/// [`disk_generators`] followed by [`barycentre_particles`] (paper §4.3).
pub fn blast_disk_particles(
    set: &GeneratorSet,
    n_target: usize,
    radius: f64,
) -> Result<TriParticles, String> {
    barycentre_particles(&disk_generators(set, n_target, radius)?)
}

/// Signed area of a simple polygon by the shoelace formula
/// `A = ½ Σ (x_i y_{i+1} − x_{i+1} y_i)`: positive for counter-clockwise vertices.
/// Fewer than 3 vertices give 0.
pub fn polygon_area(vertices: &[[f64; 2]]) -> f64 {
    let n = vertices.len();
    if n < 3 {
        return 0.0;
    }
    // Relative to the first vertex, to reduce cancellation for offset polygons.
    let [ox, oy] = vertices[0];
    let mut twice = 0.0;
    for i in 1..n - 1 {
        let [x1, y1] = vertices[i];
        let [x2, y2] = vertices[i + 1];
        twice += (x1 - ox) * (y2 - oy) - (x2 - ox) * (y1 - oy);
    }
    0.5 * twice
}

/// Convex hull of `points` by Andrew's monotone chain (de Berg et al.,
/// *Computational Geometry*, §1.1): counter-clockwise, starting at the
/// lexicographically smallest point, collinear boundary points removed.
/// Independent of the triangulation, for checking `Σ V_i = |hull|`.
/// Fewer than 3 distinct points are returned as they are (sorted, deduplicated).
pub fn convex_hull(points: &[[f64; 2]]) -> Vec<[f64; 2]> {
    let mut pts: Vec<[f64; 2]> = points.to_vec();
    pts.sort_by(|a, b| a[0].total_cmp(&b[0]).then(a[1].total_cmp(&b[1])));
    pts.dedup();
    if pts.len() < 3 {
        return pts;
    }
    let cross = |o: [f64; 2], a: [f64; 2], b: [f64; 2]| {
        (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])
    };
    let mut hull: Vec<[f64; 2]> = Vec::with_capacity(2 * pts.len());
    for &p in &pts {
        while hull.len() >= 2 && cross(hull[hull.len() - 2], hull[hull.len() - 1], p) <= 0.0 {
            hull.pop();
        }
        hull.push(p);
    }
    let lower_len = hull.len() + 1;
    for &p in pts.iter().rev().skip(1) {
        while hull.len() >= lower_len && cross(hull[hull.len() - 2], hull[hull.len() - 1], p) <= 0.0
        {
            hull.pop();
        }
        hull.push(p);
    }
    hull.pop();
    hull
}

/// Area of the convex hull of `points`: [`polygon_area`] of [`convex_hull`].
/// For the disk generator sets this is the polygonal disk area that the
/// barycentre volumes must sum to.
pub fn convex_hull_area(points: &[[f64; 2]]) -> f64 {
    polygon_area(&convex_hull(points))
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::{PI, TAU};

    const R: f64 = 1.5;
    /// Generator count for the debug-mode tests.
    const N_SMALL: usize = 3000;
    /// The paper's generator count (§4.3).
    const N_PAPER: usize = 74_651;

    fn regular_polygon_area(n: usize, r: f64) -> f64 {
        0.5 * n as f64 * r * r * (TAU / n as f64).sin()
    }

    fn rel(a: f64, b: f64) -> f64 {
        (a - b).abs() / b.abs()
    }

    fn sets() -> [GeneratorSet; 2] {
        [GeneratorSet::Polar, GeneratorSet::Random { seed: 2016 }]
    }

    /// Checks shared by all sizes: volumes tile the hull, all positive, all
    /// positions inside the disk, Euler's count of triangles.
    fn check_particles(set: &GeneratorSet, n: usize) {
        let gens = disk_generators(set, n, R).unwrap();
        let parts = barycentre_particles(&gens).unwrap();
        let hull = convex_hull(&gens);
        let hull_area = polygon_area(&hull);
        // The hull is the regular polygon of the points on the circle r = R.
        let n_boundary = gens
            .iter()
            .filter(|p| rel(p[0].hypot(p[1]), R) < 1e-12)
            .count();
        assert_eq!(hull.len(), n_boundary, "{set:?}: hull = boundary points");
        assert!(rel(hull_area, regular_polygon_area(n_boundary, R)) < 1e-12);

        let sum: f64 = parts.volumes.iter().sum();
        assert!(
            rel(sum, hull_area) < 1e-12,
            "{set:?}: sum V = {sum}, hull area = {hull_area}"
        );
        assert_eq!(parts.dropped_degenerate, 0, "{set:?}");
        // Euler: a triangulation of N points with h on the hull has 2N − 2 − h triangles.
        assert_eq!(parts.volumes.len(), 2 * gens.len() - 2 - n_boundary);
        assert_eq!(parts.positions.len(), parts.volumes.len());
        let mean = sum / parts.volumes.len() as f64;
        for (&v, p) in parts.volumes.iter().zip(&parts.positions) {
            assert!(v > DEGENERATE_AREA_FRACTION * mean, "{set:?}: volume {v}");
            assert!(p[0].hypot(p[1]) < R, "{set:?}: particle {p:?} outside disk");
        }
    }

    #[test]
    fn volumes_tile_hull_polar() {
        check_particles(&GeneratorSet::Polar, N_SMALL);
    }

    #[test]
    fn volumes_tile_hull_random() {
        check_particles(&GeneratorSet::Random { seed: 2016 }, N_SMALL);
    }

    #[test]
    #[ignore = "long: run in release"]
    fn volumes_tile_hull_paper_size() {
        for set in sets() {
            check_particles(&set, N_PAPER);
        }
    }

    #[test]
    fn paper_size_counts() {
        let rings = polar_rings(N_PAPER, R).unwrap();
        assert_eq!(rings.num_points(), N_PAPER);
        assert_eq!(rings.num_rings(), 154);
        assert!(
            (rings.arc_factor - 1.0).abs() < 0.01,
            "{}",
            rings.arc_factor
        );
        let gens = disk_generators(&GeneratorSet::Random { seed: 1 }, N_PAPER, R).unwrap();
        assert_eq!(gens.len(), N_PAPER);
    }

    /// Polar count within 3 of the target for `n < 100` (the few rings there
    /// make the count coarse: e.g. 10, 11, 12 → 9 and 13, 14 → 15) and within 1
    /// for `n ≥ 100` (two rings can change count at the same `α`); random count
    /// exact.
    #[test]
    fn counts_close_to_target() {
        for n in (7..=2000).chain([5000, 20_000, 50_000, 100_000]) {
            let rings = polar_rings(n, R).unwrap();
            let tol = if n < 100 { 3 } else { 1 };
            assert!(
                rings.num_points().abs_diff(n) <= tol,
                "polar: n_target = {n}, got {}",
                rings.num_points()
            );
            assert_eq!(rings.points().len(), rings.num_points());
        }
        for n in [7, 8, 10, 13, 20, 50, 99, 100, 500, 1234] {
            let random = disk_generators(&GeneratorSet::Random { seed: 7 }, n, R).unwrap();
            assert_eq!(random.len(), n);
            // The smallest sets still triangulate.
            let parts = barycentre_particles(&random).unwrap();
            assert!(!parts.volumes.is_empty());
        }
    }

    #[test]
    fn polar_rings_equal_radius_and_spacing() {
        let rings = polar_rings(N_SMALL, R).unwrap();
        let pts = rings.points();
        assert_eq!(pts[0], [0.0, 0.0]);
        assert!(rel(rings.dr * rings.num_rings() as f64, R) < 1e-15);
        let mut start = 1;
        for (idx, &n_k) in rings.counts.iter().enumerate() {
            let k = idx + 1;
            let r_k = k as f64 * rings.dr;
            let ring = &pts[start..start + n_k];
            start += n_k;
            // The ring has ≈ 2π r_k / (α Δr) points.
            assert_eq!(
                n_k,
                ((TAU * k as f64 / rings.arc_factor).round() as usize).max(3)
            );
            let chord = 2.0 * r_k * (PI / n_k as f64).sin();
            for (j, p) in ring.iter().enumerate() {
                assert!(rel(p[0].hypot(p[1]), r_k) < 1e-14, "ring {k} point {j}");
                let q = ring[(j + 1) % n_k];
                let d = (q[0] - p[0]).hypot(q[1] - p[1]);
                assert!(rel(d, chord) < 1e-10, "ring {k} spacing");
            }
            // Phase: half a spacing on odd rings.
            let theta0 = ring[0][1].atan2(ring[0][0]);
            let expected = TAU * PolarRings::phase(k) / n_k as f64;
            assert!((theta0 - expected).abs() < 1e-12, "ring {k} phase");
        }
        assert_eq!(start, pts.len());
        assert_eq!(pts[pts.len() - 1][0].hypot(pts[pts.len() - 1][1]), R);
    }

    /// The polar particles are layered by ring: every particle lies in an annulus
    /// `kΔr < r < (k+1)Δr` and annulus `k` holds exactly `n_k + n_{k+1}`
    /// particles (a strip of triangles between two rings; `n_1` around the
    /// centre). So the radial histogram with bins `Δr` is the discrete one fixed
    /// by the rings, and no triangle skips a ring.
    #[test]
    fn polar_particles_layered_by_ring() {
        let rings = polar_rings(N_SMALL, R).unwrap();
        let parts = barycentre_particles(&rings.points()).unwrap();
        let k_max = rings.num_rings();
        let mut hist = vec![0_usize; k_max];
        for p in &parts.positions {
            let s = p[0].hypot(p[1]) / rings.dr;
            let k = s.floor();
            assert!(
                s - k > 1e-6 && k < k_max as f64,
                "particle on a ring: s = {s}"
            );
            hist[k as usize] += 1;
        }
        assert_eq!(hist[0], rings.counts[0]);
        for (k, (&h, pair)) in hist[1..].iter().zip(rings.counts.windows(2)).enumerate() {
            assert_eq!(h, pair[0] + pair[1], "annulus {}", k + 1);
        }
        // Volume-weighted first moment vanishes (the hull is a regular polygon
        // centred at the origin and Σ V_i x_i = ∫ x dA).
        let mx: f64 = parts
            .volumes
            .iter()
            .zip(&parts.positions)
            .map(|(v, p)| v * p[0])
            .sum();
        let my: f64 = parts
            .volumes
            .iter()
            .zip(&parts.positions)
            .map(|(v, p)| v * p[1])
            .sum();
        assert!(mx.abs() < 1e-13 && my.abs() < 1e-13, "({mx}, {my})");
    }

    #[test]
    fn random_deterministic_and_seed_dependent() {
        let a = disk_generators(&GeneratorSet::Random { seed: 42 }, N_SMALL, R).unwrap();
        let b = disk_generators(&GeneratorSet::Random { seed: 42 }, N_SMALL, R).unwrap();
        let c = disk_generators(&GeneratorSet::Random { seed: 43 }, N_SMALL, R).unwrap();
        assert_eq!(a, b);
        let (_, n_b) = random_layout(N_SMALL, R);
        // Boundary points are seed-independent, interior points all differ.
        assert_eq!(a[..n_b], c[..n_b]);
        assert!(a[n_b..].iter().zip(&c[n_b..]).all(|(p, q)| p != q));
        // Particle output is deterministic too.
        assert_eq!(
            barycentre_particles(&a).unwrap(),
            barycentre_particles(&b).unwrap()
        );
    }

    /// Interior points of the random set respect the hard-core distance and
    /// the margin Δ/2 from the circle; boundary points are on the circle.
    #[test]
    fn random_spacing_rules() {
        let gens = disk_generators(&GeneratorSet::Random { seed: 3 }, N_SMALL, R).unwrap();
        let (spacing, n_b) = random_layout(N_SMALL, R);
        assert_eq!(n_b, (TAU * R / spacing).round() as usize);
        for p in &gens[..n_b] {
            assert!(rel(p[0].hypot(p[1]), R) < 1e-15);
        }
        let interior = &gens[n_b..];
        for p in interior {
            assert!(p[0].hypot(p[1]) < R - 0.5 * spacing);
        }
        let mut d_min = f64::INFINITY;
        for (i, p) in interior.iter().enumerate() {
            for q in &interior[i + 1..] {
                d_min = d_min.min((p[0] - q[0]).hypot(p[1] - q[1]));
            }
        }
        assert!(
            d_min >= HARD_CORE * spacing,
            "d_min = {d_min}, Δ = {spacing}"
        );
        // ... and the hard core is not much larger (the set is unstructured).
        assert!(
            d_min < (HARD_CORE + 0.1) * spacing,
            "d_min = {d_min}, Δ = {spacing}"
        );
    }

    /// A near-collinear triangle (area 5e−18 against a mean of ~0.25) is
    /// triangulated by spade but not made a particle.
    #[test]
    fn degenerate_triangle_dropped() {
        let gens = [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0], [0.5, 1e-17]];
        let parts = barycentre_particles(&gens).unwrap();
        assert_eq!(parts.dropped_degenerate, 1);
        assert_eq!(parts.volumes.len(), 3);
        assert!(parts.volumes.iter().all(|&v| v > 0.1));
        let sum: f64 = parts.volumes.iter().sum();
        assert!(rel(sum, 1.0) < 1e-12);
        assert_eq!(convex_hull_area(&gens), 1.0);
    }

    #[test]
    fn output_order_sorted_by_radius() {
        let gens = disk_generators(&GeneratorSet::Random { seed: 9 }, 500, R).unwrap();
        let parts = barycentre_particles(&gens).unwrap();
        let r2: Vec<f64> = parts
            .positions
            .iter()
            .map(|p| p[0] * p[0] + p[1] * p[1])
            .collect();
        assert!(r2.windows(2).all(|w| w[0] <= w[1]));
        // Input order does not matter.
        let mut rev = gens.clone();
        rev.reverse();
        assert_eq!(barycentre_particles(&rev).unwrap(), parts);
    }

    #[test]
    fn hull_and_polygon_area() {
        // Unit square with an interior point and a collinear edge point.
        let pts = [
            [0.0, 0.0],
            [2.0, 0.0],
            [1.0, 0.0],
            [2.0, 1.0],
            [0.0, 1.0],
            [0.5, 0.5],
        ];
        let hull = convex_hull(&pts);
        assert_eq!(hull, vec![[0.0, 0.0], [2.0, 0.0], [2.0, 1.0], [0.0, 1.0]]);
        assert_eq!(polygon_area(&hull), 2.0);
        let mut cw = hull.clone();
        cw.reverse();
        assert_eq!(polygon_area(&cw), -2.0);
        assert_eq!(polygon_area(&hull[..2]), 0.0);
    }

    #[test]
    fn bad_input_is_error() {
        for set in sets() {
            assert!(disk_generators(&set, 6, R).is_err());
            assert!(disk_generators(&set, 0, R).is_err());
            for r in [0.0, -1.0, f64::NAN, f64::INFINITY] {
                let e = disk_generators(&set, 100, r).unwrap_err();
                assert!(e.contains("radius"), "{e}");
            }
        }
        assert!(polar_rings(3, R).unwrap_err().contains("n_target"));
        assert!(barycentre_particles(&[[0.0, 0.0], [1.0, 0.0]]).is_err());
        assert!(barycentre_particles(&[[0.0, 0.0], [1.0, 0.0], [2.0, 0.0]]).is_err());
        assert!(barycentre_particles(&[[0.0, 0.0], [1.0, 0.0], [f64::NAN, 1.0]]).is_err());
        assert!(barycentre_particles(&[[0.0, 0.0], [1.0, 0.0], [1e300, 1.0]]).is_err());
        let dup = barycentre_particles(&[[0.0, 0.0], [1.0, 0.0], [0.0, 1.0], [1.0, 0.0]]);
        assert!(dup.unwrap_err().contains("duplicate"));
    }
}
