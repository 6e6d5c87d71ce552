//! Error and symmetry measures of a 2D run against a 1D radial reference
//! (the blast-wave studies, paper §4.3; SCHEME.md §6), shared by the studies
//! that compare with one.

use crate::harness::cache::StoredCase;
use sphmood_reference::radial::RadialSolution;

/// Errors against the reference and the symmetry measures of one run
/// (the blast-wave issue; SCHEME.md §6): volume-weighted L1 errors against the
/// radial reference at each particle's radius, and the volume-weighted standard
/// deviation within radial bins one mean spacing wide, averaged over the bins.
#[derive(Clone, Copy, Debug, Default)]
pub struct Measures {
    /// Σ V_i |ρ_i − ρ_ref(r_i)| / Σ V_i.
    pub l1_rho: f64,
    /// Σ V_i ||v_i| − |u_ref(r_i)|| / Σ V_i.
    pub l1_v: f64,
    /// Σ V_i |p_i − p_ref(r_i)| / Σ V_i.
    pub l1_p: f64,
    /// Volume-weighted standard deviation of ρ within radial bins, averaged over bins.
    pub sym_rho: f64,
    /// The same for |v|.
    pub sym_v: f64,
}

/// Particle columns of a run: radius, volume, density, speed, pressure, each
/// indexed by particle.
#[derive(Clone, Debug, Default)]
pub struct RadialColumns {
    /// Distance from the disk's centre (the origin).
    pub r: Vec<f64>,
    /// Volume V_i (the weight).
    pub vol: Vec<f64>,
    /// Density.
    pub rho: Vec<f64>,
    /// |v|.
    pub speed: Vec<f64>,
    /// Pressure.
    pub p: Vec<f64>,
}

impl RadialColumns {
    /// The columns of 2D particles (fixed ones included) for an ideal gas.
    pub fn from_particles(
        p: &crate::solver::particles::Particles<2>,
        gas: &crate::solver::physics::IdealGas,
    ) -> Self {
        let mut c = Self::default();
        for i in 0..p.len() {
            let w = gas.to_prim(&p.u(i));
            c.r.push(p.pos[i][0].hypot(p.pos[i][1]));
            c.vol.push(p.vol[i]);
            c.rho.push(w.rho);
            c.speed.push(w.vel[0].hypot(w.vel[1]));
            c.p.push(w.p);
        }
        c
    }
}

impl Measures {
    /// The measures of particles against a radial reference; radii beyond the
    /// reference's domain are clamped to its edge. Errors on columns of unequal
    /// length, a radius that is negative or not finite, or no positive volume.
    pub fn of(c: &RadialColumns, reference: &RadialSolution) -> Result<Self, String> {
        let n = c.r.len();
        if [c.vol.len(), c.rho.len(), c.speed.len(), c.p.len()]
            .iter()
            .any(|&l| l != n)
        {
            return Err("particle columns of unequal length".into());
        }
        if let Some(k) = c.r.iter().position(|r| !(r.is_finite() && *r >= 0.0)) {
            return Err(format!(
                "particle {k}: radius {} (allowed: finite, >= 0)",
                c.r[k]
            ));
        }
        let (mut e_r, mut e_v, mut e_p, mut sw) = (0.0, 0.0, 0.0, 0.0);
        for k in 0..n {
            let s = reference
                .state_at(c.r[k].min(reference.r_max))
                .map_err(|e| e.to_string())?;
            let w = c.vol[k];
            e_r += w * (c.rho[k] - s.rho).abs();
            e_v += w * (c.speed[k] - s.u.abs()).abs();
            e_p += w * (c.p[k] - s.p).abs();
            sw += w;
        }
        if sw.is_nan() || sw <= 0.0 {
            return Err("no particle volume to weight the errors".into());
        }
        let width = (sw / n as f64).sqrt();
        Ok(Self {
            l1_rho: e_r / sw,
            l1_v: e_v / sw,
            l1_p: e_p / sw,
            sym_rho: binned_spread(&c.r, &c.vol, &c.rho, width),
            sym_v: binned_spread(&c.r, &c.vol, &c.speed, width),
        })
    }
}

/// Particle columns `(r, x, y, V, ρ, |v|, p)`.
pub fn particle_columns(c: &StoredCase) -> Option<[Vec<f64>; 7]> {
    let p = c.profile.as_ref()?;
    let x = p.col("x");
    let y = p.col("y");
    let u = p.col("u");
    let v = p.col("v");
    let r: Vec<f64> = x.iter().zip(&y).map(|(a, b)| a.hypot(*b)).collect();
    let speed: Vec<f64> = u.iter().zip(&v).map(|(a, b)| a.hypot(*b)).collect();
    Some([r, x, y, p.col("V"), p.col("rho"), speed, p.col("p")])
}

/// Volume-weighted standard deviation of `val` within radial bins of `width`,
/// averaged over the bins with at least two particles.
fn binned_spread(r: &[f64], w: &[f64], val: &[f64], width: f64) -> f64 {
    let nb = (r.iter().cloned().fold(0.0, f64::max) / width).ceil() as usize + 1;
    let mut sw = vec![0.0; nb];
    let mut s1 = vec![0.0; nb];
    let mut s2 = vec![0.0; nb];
    let mut cnt = vec![0usize; nb];
    for k in 0..r.len() {
        let b = (r[k] / width) as usize;
        sw[b] += w[k];
        s1[b] += w[k] * val[k];
        s2[b] += w[k] * val[k] * val[k];
        cnt[b] += 1;
    }
    let mut tot = 0.0;
    let mut bins = 0;
    for b in 0..nb {
        if cnt[b] >= 2 && sw[b] > 0.0 {
            let mean = s1[b] / sw[b];
            tot += (s2[b] / sw[b] - mean * mean).max(0.0).sqrt();
            bins += 1;
        }
    }
    if bins == 0 { 0.0 } else { tot / bins as f64 }
}

/// The measures of a stored 2D run (its particles kept) against a radial reference.
pub fn measures(c: &StoredCase, reference: &RadialSolution) -> Result<Measures, String> {
    let Some([r, _, _, vol, rho, speed, p]) = particle_columns(c) else {
        return Err("no particles stored".into());
    };
    Measures::of(
        &RadialColumns {
            r,
            vol,
            rho,
            speed,
            p,
        },
        reference,
    )
}
