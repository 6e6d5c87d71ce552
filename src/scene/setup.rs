//! Builds the particles of a [`Scene`]: layout, volumes, initial state, ghosts.
//!
//! Lattices are cell-centred: `n` particles on `[min, max]` sit at
//! `min + (k + ½) Δ`, each with the cell volume `Π Δ_d` (the volumes tile the box).
//! A ghost boundary extends the lattice by `layers` spacings on every side; ghost
//! particles are fixed and filled from the exact solution.

use crate::scene::{Boundary, DiskSet, Initial, Layout, Scene};
use crate::solver::particles::Particles;
use crate::solver::physics::{Cons, IdealGas, Prim, Vect};
use rand::{RngExt, SeedableRng};

/// A pointwise exact solution `x ↦ [ρ, u, (v,) p]` used for initial and ghost states.
pub type ExactFn<'a> = &'a (dyn Fn(&[f64]) -> Result<Vec<f64>, String> + Sync);

fn lattice_points<const D: usize>(
    min: &[f64],
    max: &[f64],
    n: &[usize],
    pad: usize,
) -> (Vec<Vect<D>>, Vec<bool>, f64) {
    let mut dx = [0.0; D];
    for d in 0..D {
        dx[d] = (max[d] - min[d]) / n[d] as f64;
    }
    let vol: f64 = dx.iter().product();
    let mut pts = Vec::new();
    let mut ghost = Vec::new();
    let mut idx = [0i64; D];
    for d in 0..D {
        idx[d] = -(pad as i64);
    }
    loop {
        let mut p = Vect::<D>::zeros();
        let mut inside = true;
        for d in 0..D {
            p[d] = min[d] + (idx[d] as f64 + 0.5) * dx[d];
            if idx[d] < 0 || idx[d] >= n[d] as i64 {
                inside = false;
            }
        }
        pts.push(p);
        ghost.push(!inside);
        let mut d = 0;
        loop {
            if d == D {
                return (pts, ghost, vol);
            }
            idx[d] += 1;
            if idx[d] < (n[d] + pad) as i64 {
                break;
            }
            idx[d] = -(pad as i64);
            d += 1;
        }
    }
}

fn prim_of<const D: usize>(v: &[f64]) -> Prim<D> {
    let mut vel = Vect::<D>::zeros();
    for d in 0..D {
        vel[d] = v[1 + d];
    }
    Prim {
        rho: v[0],
        vel,
        p: v[D + 1],
    }
}

/// Positions, volumes and fixed flags of a scene's layout (ghosts included).
pub fn layout<const D: usize>(
    scene: &Scene,
) -> Result<(Vec<Vect<D>>, Vec<f64>, Vec<bool>), String> {
    let pad = match scene.boundary {
        Boundary::Ghost { layers } => layers,
        Boundary::Free => 0,
    };
    match &scene.particles {
        Layout::Lattice { min, max, n } => {
            let (p, g, v) = lattice_points::<D>(min, max, &n.per_axis(D), pad);
            let vols = vec![v; p.len()];
            Ok((p, vols, g))
        }
        Layout::Perturbed {
            min,
            max,
            n,
            amplitude,
            seed,
        } => {
            let counts = n.per_axis(D);
            let (mut p, g, v) = lattice_points::<D>(min, max, &counts, pad);
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(*seed);
            for (pt, gh) in p.iter_mut().zip(&g) {
                for d in 0..D {
                    let dx = (max[d] - min[d]) / counts[d] as f64;
                    let r: f64 = rng.random_range(-1.0..1.0);
                    if !gh {
                        pt[d] += amplitude * dx * r;
                    }
                }
            }
            let vols = vec![v; p.len()];
            Ok((p, vols, g))
        }
        Layout::Zones { zones } => {
            let mut pos = Vec::new();
            let mut vols = Vec::new();
            for z in zones {
                let (p, _, v) = lattice_points::<D>(&z.min, &z.max, &z.n.per_axis(D), 0);
                vols.extend(std::iter::repeat_n(v, p.len()));
                pos.extend(p);
            }
            let fixed = vec![false; pos.len()];
            Ok((pos, vols, fixed))
        }
        Layout::Csv { path } => {
            let full = scene.base_dir.join(path);
            let mut rd =
                csv::Reader::from_path(&full).map_err(|e| format!("{}: {e}", full.display()))?;
            let headers = rd
                .headers()
                .map_err(|e| format!("{}: {e}", full.display()))?
                .clone();
            let want: Vec<&str> = match D {
                1 => vec!["x", "V"],
                _ => vec!["x", "y", "V"],
            };
            let cols: Vec<usize> = want
                .iter()
                .map(|w| {
                    headers.iter().position(|h| h == *w).ok_or_else(|| {
                        format!(
                            "{}: missing column `{w}` (need {})",
                            full.display(),
                            want.join(",")
                        )
                    })
                })
                .collect::<Result<_, _>>()?;
            let mut pos = Vec::new();
            let mut vols = Vec::new();
            for (line, rec) in rd.records().enumerate() {
                let rec = rec.map_err(|e| format!("{}: {e}", full.display()))?;
                let num = |c: usize| -> Result<f64, String> {
                    rec.get(c)
                        .and_then(|s| s.trim().parse::<f64>().ok())
                        .filter(|x| x.is_finite())
                        .ok_or_else(|| {
                            format!(
                                "{}: row {}: column {} is not a finite number",
                                full.display(),
                                line + 2,
                                headers.get(c).unwrap_or("?")
                            )
                        })
                };
                let mut p = Vect::<D>::zeros();
                for d in 0..D {
                    p[d] = num(cols[d])?;
                }
                let v = num(cols[D])?;
                if v <= 0.0 {
                    return Err(format!(
                        "{}: row {}: V must be > 0, got {v}",
                        full.display(),
                        line + 2
                    ));
                }
                pos.push(p);
                vols.push(v);
            }
            if pos.len() < 2 {
                return Err(format!("{}: needs at least 2 particles", full.display()));
            }
            let fixed = vec![false; pos.len()];
            Ok((pos, vols, fixed))
        }
        Layout::Disk {
            radius,
            generators,
            set,
            seed,
        } => {
            if D != 2 {
                return Err("particles.layout `disk` needs dimension 2".into());
            }
            let gs = match set {
                DiskSet::Polar => crate::scene::disk::GeneratorSet::Polar,
                DiskSet::Random => crate::scene::disk::GeneratorSet::Random { seed: *seed },
            };
            let tp = crate::scene::disk::blast_disk_particles(&gs, *generators, *radius)?;
            let pos = tp
                .positions
                .iter()
                .map(|p| {
                    let mut v = Vect::<D>::zeros();
                    v[0] = p[0];
                    v[1] = p[1];
                    v
                })
                .collect::<Vec<_>>();
            let fixed = vec![false; pos.len()];
            Ok((pos, tp.volumes, fixed))
        }
    }
}

/// Builds the particles of a scene with their initial state. `exact` must be given
/// for `initial.type = exact` (and fills the ghosts).
pub fn build<const D: usize>(
    scene: &Scene,
    exact: Option<ExactFn>,
) -> Result<Particles<D>, String> {
    if scene.dimension != D {
        return Err(format!(
            "internal: scene dimension {} built as {D}D",
            scene.dimension
        ));
    }
    let gas = IdealGas::new(scene.gamma)?;
    let (pos, vol, fixed) = layout::<D>(scene)?;
    let mut q = Vec::with_capacity(pos.len());
    for (i, p) in pos.iter().enumerate() {
        let state: Vec<f64> = match &scene.initial {
            Initial::Riemann {
                interface,
                left,
                right,
            } => {
                if p[0] <= *interface {
                    left.clone()
                } else {
                    right.clone()
                }
            }
            Initial::Radial {
                center,
                radius,
                inside,
                outside,
            } => {
                let r2: f64 = (0..D).map(|d| (p[d] - center[d]).powi(2)).sum();
                if r2 <= radius * radius {
                    inside.clone()
                } else {
                    outside.clone()
                }
            }
            Initial::Uniform { state } => state.clone(),
            Initial::PointBlast { ambient, .. } => ambient.clone(),
            Initial::Exact { name, .. } => {
                let f = exact
                    .ok_or_else(|| format!("initial.name `{name}`: no exact solution supplied"))?;
                let xs: Vec<f64> = p.iter().copied().collect();
                f(&xs).map_err(|e| format!("initial `{name}` at particle {i} ({xs:?}): {e}"))?
            }
        };
        q.push(gas.to_cons(&prim_of::<D>(&state)) * vol[i]);
    }
    if let Initial::PointBlast {
        center,
        radius,
        energy,
        ..
    } = &scene.initial
    {
        let inside: Vec<usize> = (0..pos.len())
            .filter(|&i| {
                (0..D).map(|d| (pos[i][d] - center[d]).powi(2)).sum::<f64>() <= radius * radius
            })
            .collect();
        if inside.is_empty() {
            return Err(format!(
                "initial.radius = {radius}: no particle within the blast radius"
            ));
        }
        let vsum: f64 = inside.iter().map(|&i| vol[i]).sum();
        for &i in &inside {
            q[i].energy += energy * vol[i] / vsum;
        }
    }
    let p = Particles { pos, vol, q, fixed };
    let _ = Cons::<D>::zero();
    Ok(p)
}
/// The box of a lattice-like layout (`lattice`, `perturbed`, `zones`): the faces
/// that AV-SPH's mirror walls close ([`crate::solver::av_sph`]). Other layouts
/// have no box, and the error says to use `scheme.av.edge = vacuum`.
pub fn layout_box<const D: usize>(scene: &Scene) -> Result<(Vect<D>, Vect<D>), String> {
    let (min, max): (Vec<f64>, Vec<f64>) = match &scene.particles {
        Layout::Lattice { min, max, .. } | Layout::Perturbed { min, max, .. } => {
            (min.clone(), max.clone())
        }
        Layout::Zones { zones } => {
            let mut lo = vec![f64::INFINITY; D];
            let mut hi = vec![f64::NEG_INFINITY; D];
            for z in zones {
                for k in 0..D.min(z.min.len()).min(z.max.len()) {
                    lo[k] = lo[k].min(z.min[k]);
                    hi[k] = hi[k].max(z.max[k]);
                }
            }
            (lo, hi)
        }
        Layout::Csv { .. } | Layout::Disk { .. } => {
            let name = if matches!(scene.particles, Layout::Csv { .. }) {
                "csv"
            } else {
                "disk"
            };
            return Err(format!(
                "scheme.av.edge: `mirror` needs a box for its walls (a `lattice`, `perturbed` or `zones` layout), got a `{name}` layout; use `vacuum`"
            ));
        }
    };
    if min.len() != D
        || max.len() != D
        || (0..D).any(|d| !(min[d].is_finite() && max[d].is_finite() && max[d] > min[d]))
    {
        return Err(format!(
            "particles: the layout box needs {D} finite bounds with min < max on every axis, got {min:?} .. {max:?}"
        ));
    }
    Ok((
        Vect::<D>::from_column_slice(&min),
        Vect::<D>::from_column_slice(&max),
    ))
}
