//! The smooth-extremum release of DMP failures (detector `smooth`, issue 18
//! item 4), in the spirit of the "u2" criterion of Diot, Clain & Loubère
//! (Computers & Fluids 64, 2012, §3.2): a candidate that breaks the discrete
//! maximum principle of eq. 16 is kept when the candidate field is smooth
//! around the particle, i.e. when its curvatures at the particle and at its
//! DMP neighbours have the same sign and comparable magnitude; a discontinuity
//! (or an oscillation it causes) changes the sign of the curvature across it.
//!
//! Curvatures are the pure second derivatives `χ_a = ∂²φ/∂x_a²`, `a < D`, of
//! the candidate's variable `φ` at particle `j`, taken from a weighted
//! quadratic least-squares fit ([`mls::fit`], degree 2, eq. 11–14) through the
//! candidate values at the candidate positions of `j`, its DMP neighbours
//! `𝒱_j` and theirs (the two-ring, enough points for a quadratic in 1D–3D on
//! the quadrant/octant sets). For every axis `a`, with `χ⁻ = min`, `χ⁺ = max`
//! of `χ_a` over `{i} ∪ 𝒱_i`:
//!
//! ```text
//!     smooth along a  ⇔  max(|χ⁻|, |χ⁺|) ≤ FLAT · χ_ref
//!                        or ( χ⁻ χ⁺ > 0  and  min(|χ⁻|, |χ⁺|) ≥ RATIO · max(|χ⁻|, |χ⁺|) ),
//! ```
//!
//! `χ_ref` the largest `|χ_a|` over all axes and the set. An axis whose
//! curvature is negligible against the others is ignored (a ridge, an
//! extremum in one direction only); if every curvature is zero the release
//! does not apply (flat data is the plateau detector's business). The
//! release needs every axis smooth, curvatures at `i` of the sign of the
//! extremum (negative above the DMP maximum, positive below the minimum) and
//! a violation no larger than `½ max_a |χ_a(i)| r²` ([`smooth_extremum`]).

use crate::solver::mls::{self, MlsSettings};
use crate::solver::physics::Vect;

/// Smallest accepted ratio `min(|χ⁻|, |χ⁺|) / max(|χ⁻|, |χ⁺|)` (u2: ½).
pub const RATIO: f64 = 0.5;

/// The DMP neighbour sets 𝒱_i, indexed by particle.
pub trait NeighbourSets {
    /// The set of particle `i`.
    fn set(&self, i: usize) -> &[usize];
}

impl NeighbourSets for [Vec<usize>] {
    fn set(&self, i: usize) -> &[usize] {
        &self[i]
    }
}

/// Neighbour sets in compressed rows: the set of `i` is `flat[start[i]..start[i + 1]]`.
pub struct Csr<'a> {
    /// Row offsets, `n + 1` of them.
    pub start: &'a [usize],
    /// The sets, one after the other.
    pub flat: &'a [usize],
}

impl NeighbourSets for Csr<'_> {
    fn set(&self, i: usize) -> &[usize] {
        &self.flat[self.start[i]..self.start[i + 1]]
    }
}

/// Relative size below which an axis' curvatures count as flat.
pub const FLAT: f64 = 1e-2;

/// The pure second derivatives at particle `j` (module docs) of the scalar
/// `value(l)` given at the positions `pos` (the candidate's), with the DMP
/// neighbour sets `dmp`; `None` if the quadratic fit fails.
pub fn curvatures<const D: usize, S: NeighbourSets + ?Sized>(
    pos: &[Vect<D>],
    dmp: &S,
    value: &dyn Fn(usize) -> f64,
    j: usize,
) -> Option<[f64; D]> {
    let mut pts = vec![j];
    for &l in dmp.set(j) {
        pts.push(l);
        pts.extend(dmp.set(l).iter().copied());
    }
    pts[1..].sort_unstable();
    pts.dedup();
    pts.retain(|&l| l != j);
    pts.insert(0, j);
    let centre = pos[j];
    let offs: Vec<Vect<D>> = pts.iter().map(|&l| pos[l] - centre).collect();
    let h = offs.iter().map(|d| d.norm()).fold(0.0, f64::max);
    if !(h > 0.0 && h.is_finite()) {
        return None;
    }
    let vals: Vec<f64> = pts.iter().map(|&l| value(l)).collect();
    let op = mls::fit(&offs, h, 2, &MlsSettings::default()).ok()?;
    let mut out = [0.0; D];
    for (a, o) in out.iter_mut().enumerate() {
        let mut alpha = [0; D];
        alpha[a] = 2;
        *o = op.derivative(alpha, &vals).ok()?;
    }
    out.iter().all(|v| v.is_finite()).then_some(out)
}

/// True when the scalar `value` (at the candidate positions `pos`) is smooth
/// around particle `i` by the curvature test of the module docs, and the DMP
/// violation is the one a smooth extremum makes: `excess > 0` above the
/// maximum of the DMP range needs negative curvatures at `i`, `excess < 0`
/// below the minimum positive ones (a Gibbs overshoot next to a jump has the
/// wrong sign), and `|excess| ≤ ½ max_a |χ_a(i)| r²`, `r` the distance to the
/// nearest DMP neighbour (the drop of a parabola of that curvature over `r`).
pub fn smooth_extremum<const D: usize, S: NeighbourSets + ?Sized>(
    pos: &[Vect<D>],
    dmp: &S,
    value: &dyn Fn(usize) -> f64,
    i: usize,
    excess: f64,
) -> bool {
    let mut chi: Vec<[f64; D]> = Vec::with_capacity(dmp.set(i).len() + 1);
    for j in std::iter::once(i).chain(dmp.set(i).iter().copied()) {
        match curvatures(pos, dmp, value, j) {
            Some(x) => chi.push(x),
            None => return false,
        }
    }
    if !smooth_curvatures(&chi) {
        return false;
    }
    let reference = chi[0].iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let sign_ok = chi[0]
        .iter()
        .all(|&x| x.abs() <= FLAT * reference || x * excess < 0.0);
    let r2 = dmp
        .set(i)
        .iter()
        .map(|&j| (pos[j] - pos[i]).norm_squared())
        .fold(f64::INFINITY, f64::min);
    sign_ok && excess.abs() <= 0.5 * reference * r2
}

/// The test of the module docs on the curvatures `chi[j][a]` of the set.
pub fn smooth_curvatures<const D: usize>(chi: &[[f64; D]]) -> bool {
    let reference = chi
        .iter()
        .flat_map(|x| x.iter())
        .fold(0.0f64, |m, v| m.max(v.abs()));
    if reference == 0.0 || chi.is_empty() {
        return false;
    }
    (0..D).all(|a| {
        let lo = chi.iter().map(|x| x[a]).fold(f64::INFINITY, f64::min);
        let hi = chi.iter().map(|x| x[a]).fold(f64::NEG_INFINITY, f64::max);
        let big = lo.abs().max(hi.abs());
        let small = lo.abs().min(hi.abs());
        big <= FLAT * reference || (lo * hi > 0.0 && small >= RATIO * big)
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn curvature_test_cases() {
        assert!(smooth_curvatures(&[
            [-1.0, -2.0],
            [-0.8, -1.5],
            [-0.6, -1.2]
        ]));
        assert!(!smooth_curvatures(&[[-1.0, -2.0], [0.8, -1.5]]));
        assert!(!smooth_curvatures(&[[-1.0], [-0.4]]));
        // A flat axis beside a curved one is ignored.
        assert!(smooth_curvatures(&[[-1.0, 1e-5], [-0.9, -1e-5]]));
        assert!(!smooth_curvatures(&[[0.0, 0.0], [0.0, 0.0]]));
        assert!(!smooth_curvatures::<2>(&[]));
    }

    /// The curvatures of a quadratic are exact on a lattice two-ring.
    #[test]
    fn curvatures_of_a_quadratic() {
        let n = 7usize;
        let pos: Vec<Vect<2>> = (0..n * n)
            .map(|k| Vect::<2>::new((k / n) as f64 * 0.1, (k % n) as f64 * 0.1))
            .collect();
        let idx = |a: i64, b: i64| {
            (a >= 0 && b >= 0 && a < n as i64 && b < n as i64)
                .then(|| (a as usize) * n + b as usize)
        };
        let dmp: Vec<Vec<usize>> = (0..n * n)
            .map(|k| {
                let (a, b) = ((k / n) as i64, (k % n) as i64);
                [(1, 0), (0, 1), (-1, 0), (0, -1)]
                    .iter()
                    .filter_map(|(da, db)| idx(a + da, b + db))
                    .collect()
            })
            .collect();
        let f = |l: usize| {
            let x = pos[l];
            3.0 * x[0] * x[0] - 0.5 * x[1] * x[1] + x[0] * x[1] + x[0]
        };
        let chi = curvatures(&pos, dmp.as_slice(), &f, 3 * n + 3).unwrap();
        assert!(
            (chi[0] - 6.0).abs() < 1e-9 && (chi[1] + 1.0).abs() < 1e-9,
            "{chi:?}"
        );
    }
}
