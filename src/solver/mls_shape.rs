//! Derivatives of the MLS shape functions (paper eq. 15, issue 18 item 3): the
//! *full* derivatives of the MLS approximant, as an alternative to the
//! *diffuse* derivatives (the fit's coefficients) of [`crate::solver::mls`].
//!
//! The MLS approximant of the stencil of particle `i` is
//!
//! ```text
//!     φ̂(r) = Σ_j Ψ_j(r) φ_j,   Ψ_j(r) = w_j(r) p(x)ᵀ M(r)⁻¹ p(x_j),
//!     M(r) = Σ_j w_j(r) p(x_j) p(x_j)ᵀ,   x = (r − r_i)/h,  x_j = (r_j − r_i)/h,
//! ```
//!
//! with the weight of eq. 14 following the evaluation point,
//! `w_j(r) = w(|r_j − r|)` (truncation distance `d_m = 2 max_j |r_j − r_i|` and
//! the stencil held at their values for `r_i`). Eq. 15 writes the gradient as
//! `∇φ̂ = Σ_j φ_j ∇Ψ_j`; the derivatives of `Ψ_j` differentiate `p(x)`, `M⁻¹(r)`
//! and `w_j(r)`. This module computes `∂^α Ψ_j(r_i)` for every `|α| ≤ d` exactly
//! (to round-off) by truncated multivariate Taylor arithmetic ("jets"): each
//! quantity is carried as its Taylor polynomial of degree `d` in `x` around 0.
//! The weight's jet is exact because `|r_j − r|²` is a quadratic polynomial in
//! `x` and the exponential of a polynomial without constant term truncates
//! after `d` terms; `M(x)⁻¹ p(x)` is solved degree by degree,
//! `M_0 γ_β = e_β − Σ_{β'+β''=β, β''≠0} M_{β''} γ_{β'}`.
//!
//! The result is returned as an [`MlsOperator`] whose row `k` holds
//! `∂^{α_k} Ψ_j(r_i) h^{|α_k|}/α_k!`, the coefficient convention of the fit,
//! so the Taylor reconstruction of eq. 10 uses it unchanged. Both definitions
//! are exact for polynomials of degree `≤ d`; they differ for other data.

use crate::solver::mls::{self, MAX_BASIS_LEN, MlsError, MlsOperator, MlsSettings};
use nalgebra::{DMatrix, DVector, SVector};
use serde::{Deserialize, Serialize};

/// Which derivatives of the MLS fit the reconstruction of eq. 10 uses
/// (`scheme.mls_derivatives`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum MlsDerivatives {
    /// The coefficients of the local weighted least-squares polynomial (the
    /// "diffuse" derivatives; SCHEME.md §3). Default.
    #[default]
    Fit,
    /// The derivatives of the MLS shape functions, weight and moment matrix
    /// following the evaluation point (paper eq. 15, module docs).
    Shape,
}

impl MlsDerivatives {
    /// True for the default (kept out of serialised scenes).
    pub fn is_default(&self) -> bool {
        *self == Self::default()
    }

    /// `op` as the reconstruction should use it: unchanged for [`Self::Fit`],
    /// its shape-function derivatives ([`shape_operator`]) for [`Self::Shape`].
    /// `offsets`, `h` and `settings` must be those `op` was fitted with.
    pub fn apply<const D: usize>(
        self,
        offsets: &[SVector<f64, D>],
        h: f64,
        settings: &MlsSettings,
        op: MlsOperator<D>,
    ) -> Result<MlsOperator<D>, MlsError> {
        match self {
            Self::Fit => Ok(op),
            Self::Shape => shape_operator(offsets, h, settings, &op),
        }
    }
}

/// Products of monomials within degree `d`: `(a, b, c)` with
/// `x^{α_a} x^{α_b} = x^{α_c}`, `|α_a| + |α_b| ≤ d`.
fn product_table<const D: usize>(degree: usize) -> Result<Vec<(usize, usize, usize)>, MlsError> {
    let idx = mls::multi_indices::<D>(degree)?;
    let mut t = Vec::new();
    for (a, ea) in idx.iter().enumerate() {
        for (b, eb) in idx.iter().enumerate() {
            let sum: [usize; D] = std::array::from_fn(|l| ea[l] + eb[l]);
            if sum.iter().sum::<usize>() <= degree
                && let Some(c) = mls::basis_index(sum)
            {
                t.push((a, b, c));
            }
        }
    }
    Ok(t)
}

/// `out = a · b`, truncated (jets of length `m`).
fn jet_mul(table: &[(usize, usize, usize)], a: &[f64], b: &[f64], out: &mut [f64]) {
    out.iter_mut().for_each(|v| *v = 0.0);
    for &(i, j, k) in table {
        out[k] += a[i] * b[j];
    }
}

/// The shape-function derivative operator of the fit `op` (module docs): row
/// `k`, entry `j` is `∂^{α_k} Ψ_j(r_i) h^{|α_k|}/α_k!`. `offsets`, `h` and the
/// weight shape `shape` (`s_x` of eq. 14) must be those `op` was fitted with.
/// Degree 0 returns `op` itself (the reconstruction uses no derivative).
///
/// # Errors
/// [`MlsError::InvalidArgument`] if `offsets.len() ≠ op.n()`;
/// [`MlsError::IllConditioned`] if the moment matrix is not positive definite
/// in floating point (not seen on stencils the fit accepted).
pub fn shape_operator<const D: usize>(
    offsets: &[SVector<f64, D>],
    h: f64,
    settings: &MlsSettings,
    op: &MlsOperator<D>,
) -> Result<MlsOperator<D>, MlsError> {
    let n = op.n();
    let m = op.m();
    let degree = op.degree();
    if offsets.len() != n {
        return Err(MlsError::InvalidArgument {
            name: "offsets",
            reason: format!("the fit has {n} stencil points, got {}", offsets.len()),
        });
    }
    if degree == 0 {
        return Ok(op.clone());
    }
    let table = product_table::<D>(degree)?;
    let ill = MlsError::IllConditioned {
        degree,
        rcond: 0.0,
        rcond_min: 0.0,
    };

    // Scaled offsets and basis rows P_j = p(x_j).
    let xs: Vec<SVector<f64, D>> = offsets.iter().map(|d| d / h).collect();
    let mut basis = vec![0.0; n * m];
    let mut pv = [0.0; MAX_BASIS_LEN];
    for (j, x) in xs.iter().enumerate() {
        mls::basis_values(x, m, &mut pv);
        basis[j * m..(j + 1) * m].copy_from_slice(&pv[..m]);
    }

    let wjet = weight_jets(offsets, &xs, h, settings, degree, m, &table);

    // Moment-matrix jets M[k][l] (length m each), and M_0 equilibrated.
    let mut mjet = vec![0.0; m * m * m];
    for j in 0..n {
        let p = &basis[j * m..(j + 1) * m];
        let w = &wjet[j * m..(j + 1) * m];
        for k in 0..m {
            for l in 0..m {
                let pp = p[k] * p[l];
                let e = &mut mjet[(k * m + l) * m..(k * m + l + 1) * m];
                e.iter_mut().zip(w).for_each(|(v, wv)| *v += pp * wv);
            }
        }
    }
    let scale: Vec<f64> = (0..m)
        .map(|k| {
            let d = mjet[(k * m + k) * m];
            if d > 0.0 { 1.0 / d.sqrt() } else { 0.0 }
        })
        .collect();
    if scale.iter().any(|s| *s == 0.0 || !s.is_finite()) {
        return Err(ill);
    }
    let m0 = DMatrix::from_fn(m, m, |k, l| scale[k] * mjet[(k * m + l) * m] * scale[l]);
    let chol = m0.cholesky().ok_or_else(|| ill.clone())?;

    let gamma = gamma_jets(&mjet, &scale, &chol, &table, m);

    // Ψ_j = w_j(x) · P_jᵀ γ(x); row k of the operator = coefficient k of Ψ_j.
    let mut weights = vec![0.0; m * n];
    let mut g = vec![0.0; m];
    let mut psi = vec![0.0; m];
    for j in 0..n {
        let p = &basis[j * m..(j + 1) * m];
        for (beta, gb) in g.iter_mut().enumerate() {
            *gb = (0..m).map(|k| p[k] * gamma[beta][k]).sum();
        }
        jet_mul(&table, &wjet[j * m..(j + 1) * m], &g, &mut psi);
        for k in 0..m {
            weights[k * n + j] = psi[k];
        }
    }
    if weights.iter().any(|v| !v.is_finite()) {
        return Err(ill);
    }
    Ok(op.with_weights(weights))
}

/// Shape-operator step 1: the weight jets of the stencil points, `m` Taylor
/// coefficients of `w_j(x)` per point `j` (eq. 14 in scaled units):
/// `w = (e^{−κ|x_j − x|²} − e^{−b}) / (1 − e^{−b})`, `κ = (s_x h / d_m)²`,
/// `b = s_x²`.
fn weight_jets<const D: usize>(
    offsets: &[SVector<f64, D>],
    xs: &[SVector<f64, D>],
    h: f64,
    settings: &MlsSettings,
    degree: usize,
    m: usize,
    table: &[(usize, usize, usize)],
) -> Vec<f64> {
    let shape = settings.shape;
    // Weight jets (eq. 14 in scaled units): w = (e^{−κ|x_j − x|²} − e^{−b}) / (1 − e^{−b}),
    // κ = (s_x h / d_m)², b = s_x².
    let d_m = mls::truncation_distance(settings, h, offsets.iter().map(|d| d.norm_squared()));
    let b = shape * shape;
    let kappa = if d_m > 0.0 {
        (shape * h / d_m).powi(2)
    } else {
        0.0
    };
    let den = -(-b).exp_m1();
    let lin: [usize; D] = std::array::from_fn(|a| {
        let mut e = [0; D];
        e[a] = 1;
        mls::basis_index(e).unwrap_or(0)
    });
    let sq: [Option<usize>; D] = std::array::from_fn(|a| {
        let mut e = [0; D];
        e[a] = 2;
        (degree >= 2).then(|| mls::basis_index(e)).flatten()
    });
    let n = xs.len();
    let mut wjet = vec![0.0; n * m];
    let mut q = vec![0.0; m];
    let mut term = vec![0.0; m];
    let mut next = vec![0.0; m];
    for (j, x) in xs.iter().enumerate() {
        let w = &mut wjet[j * m..(j + 1) * m];
        if kappa == 0.0 {
            w[0] = 1.0;
            continue;
        }
        // −q(x) = −κ(−2 x_j·x + |x|²), no constant term.
        q.iter_mut().for_each(|v| *v = 0.0);
        for a in 0..D {
            q[lin[a]] = 2.0 * kappa * x[a];
            if let Some(s) = sq[a] {
                q[s] = -kappa;
            }
        }
        // exp(−q) = Σ_{k ≤ d} (−q)^k / k!.
        let a0 = kappa * x.norm_squared();
        let e0 = (-a0).exp();
        term.iter_mut().for_each(|v| *v = 0.0);
        term[0] = 1.0;
        for k in 1..=degree {
            jet_mul(table, &term, &q, &mut next);
            for (t, nv) in term.iter_mut().zip(&next) {
                *t = nv / k as f64;
            }
            for (wv, t) in w.iter_mut().zip(&term) {
                *wv += e0 * t / den;
            }
        }
        w[0] = ((-a0).exp_m1() - (-b).exp_m1()) / den;
    }
    wjet
}

/// Shape-operator step 3: `γ(x) = M(x)⁻¹ p(x)` degree by degree from the
/// moment-matrix jets `mjet` and the Cholesky factor of the equilibrated
/// `M_0` (`scale` its equilibration): `gamma[β][k]`.
fn gamma_jets(
    mjet: &[f64],
    scale: &[f64],
    chol: &nalgebra::Cholesky<f64, nalgebra::Dyn>,
    table: &[(usize, usize, usize)],
    m: usize,
) -> Vec<Vec<f64>> {
    let mut gamma = vec![vec![0.0; m]; m];
    for beta in 0..m {
        let mut rhs = DVector::zeros(m);
        rhs[beta] = 1.0;
        for &(a, bb, c) in table {
            if c != beta || bb == 0 {
                continue;
            }
            for k in 0..m {
                let s: f64 = (0..m)
                    .map(|l| mjet[(k * m + l) * m + bb] * gamma[a][l])
                    .sum();
                rhs[k] -= s;
            }
        }
        for k in 0..m {
            rhs[k] *= scale[k];
        }
        let y = chol.solve(&rhs);
        for k in 0..m {
            gamma[beta][k] = scale[k] * y[k];
        }
    }
    gamma
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::solver::mls::{MlsSettings, basis_len, fit};
    use rand::{RngExt, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// Scattered stencil: a perturbed lattice of spacing `dx` within
    /// `radius` of the (perturbed) centre, centre first.
    fn scattered<const D: usize>(seed: u64, amp: f64, radius: f64) -> Vec<SVector<f64, D>> {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let reach = radius.ceil() as i64 + 1;
        let side = (2 * reach + 1) as usize;
        let mut pts = Vec::new();
        let mut centre = SVector::<f64, D>::zeros();
        for index in 0..side.pow(D as u32) {
            let mut rest = index;
            let mut p = SVector::<f64, D>::zeros();
            for a in 0..D {
                p[a] = ((rest % side) as i64 - reach) as f64;
                rest /= side;
            }
            let is_centre = p.iter().all(|&v| v == 0.0);
            for a in 0..D {
                p[a] += rng.random_range(-amp..amp);
            }
            if is_centre {
                centre = p;
            }
            pts.push(p);
        }
        let mut offs: Vec<SVector<f64, D>> = pts
            .iter()
            .map(|p| p - centre)
            .filter(|d| d.norm() <= radius)
            .collect();
        offs.sort_by(|a, b| a.norm().total_cmp(&b.norm()));
        offs
    }

    /// Independent evaluation of the MLS approximant at `x` (scaled by `h`):
    /// the weighted least-squares fit with weights `w(|r_j − r|)`, in the
    /// basis centred at the evaluation point (value = constant coefficient).
    fn approximant<const D: usize>(
        offsets: &[SVector<f64, D>],
        h: f64,
        shape: f64,
        degree: usize,
        values: &[f64],
        x: &SVector<f64, D>,
    ) -> f64 {
        let m = basis_len(D, degree);
        let d_m = 2.0 * offsets.iter().map(|d| d.norm()).fold(0.0, f64::max);
        let c = d_m / shape;
        let em = (-(d_m / c).powi(2)).exp();
        let r = x * h;
        let mut mm = DMatrix::<f64>::zeros(m, m);
        let mut rhs = DVector::<f64>::zeros(m);
        let mut p = [0.0; MAX_BASIS_LEN];
        for (d, &v) in offsets.iter().zip(values) {
            let dist = (d - r).norm();
            let w = ((-(dist / c).powi(2)).exp() - em) / (1.0 - em);
            mls::basis_values(&((d - r) / h), m, &mut p);
            for k in 0..m {
                rhs[k] += w * p[k] * v;
                for l in 0..m {
                    mm[(k, l)] += w * p[k] * p[l];
                }
            }
        }
        mm.lu().solve(&rhs).expect("regular moment matrix")[0]
    }

    /// `∂^α φ̂(r_i) h^{|α|}/α!` by 4th-order (orders 1, 2) and 2nd-order
    /// (order 3) central differences of the approximant, tensor product
    /// over the axes.
    fn fd_coefficient<const D: usize>(
        alpha: [usize; D],
        eta: f64,
        f: &dyn Fn(&SVector<f64, D>) -> f64,
    ) -> f64 {
        let stencil = |order: usize| -> [f64; 5] {
            match order {
                0 => [0.0, 0.0, 1.0, 0.0, 0.0],
                1 => [1.0, -8.0, 0.0, 8.0, -1.0].map(|c| c / (12.0 * eta)),
                2 => [-1.0, 16.0, -30.0, 16.0, -1.0].map(|c| c / (12.0 * eta * eta)),
                _ => [-1.0, 2.0, 0.0, -2.0, 1.0].map(|c| c / (2.0 * eta.powi(3))),
            }
        };
        let mut total = 0.0;
        for index in 0..5usize.pow(D as u32) {
            let mut rest = index;
            let mut coef = 1.0;
            let mut x = SVector::<f64, D>::zeros();
            for a in 0..D {
                let s = rest % 5;
                rest /= 5;
                coef *= stencil(alpha[a])[s];
                x[a] = (s as f64 - 2.0) * eta;
            }
            if coef != 0.0 {
                total += coef * f(&x);
            }
        }
        let fact: f64 = alpha
            .iter()
            .map(|&e| (1..=e).product::<usize>() as f64)
            .product();
        total / fact
    }

    fn check_polynomial<const D: usize>(seed: u64) {
        let h = 0.37;
        for degree in 1..=3 {
            for shape in [0.5, 1.0, 3.0] {
                let offs: Vec<SVector<f64, D>> = scattered::<D>(seed + degree as u64, 0.3, 2.6)
                    .iter()
                    .map(|d| d * (h / 2.0))
                    .collect();
                let settings = MlsSettings {
                    shape,
                    ..MlsSettings::default()
                };
                let op = fit(&offs, h, degree, &settings).unwrap();
                let sop = shape_operator(&offs, h, &settings, &op).unwrap();
                let idx = mls::multi_indices::<D>(degree).unwrap();
                // Every monomial of degree ≤ d about a shifted origin.
                let shift = SVector::<f64, D>::from_fn(|a, _| 0.05 * (a as f64 + 1.0));
                for e in &idx {
                    let vals: Vec<f64> = offs
                        .iter()
                        .map(|d| {
                            (0..D)
                                .map(|a| (d[a] + shift[a]).powi(e[a] as i32))
                                .product()
                        })
                        .collect();
                    let coefs = sop.coefficients(&vals).unwrap();
                    for (k, ek) in idx.iter().enumerate() {
                        // Exact coefficient of x^{ek} (x = δ/h) of Π (h x_a + s_a)^{e_a}.
                        let exact: f64 = (0..D)
                            .map(|a| {
                                if ek[a] > e[a] {
                                    return 0.0;
                                }
                                let binom = (0..ek[a])
                                    .fold(1.0, |acc, t| acc * (e[a] - t) as f64 / (t + 1) as f64);
                                binom * h.powi(ek[a] as i32) * shift[a].powi((e[a] - ek[a]) as i32)
                            })
                            .product();
                        assert!(
                            (coefs[k] - exact).abs() <= 1e-10,
                            "D={D} d={degree} s={shape} monomial {e:?}, coef {ek:?}: {} vs {exact}",
                            coefs[k]
                        );
                    }
                }
            }
        }
    }

    /// Shape-function derivatives reproduce every polynomial of degree ≤ d
    /// exactly on scattered stencils (1D–3D, degrees 1–3, three weight shapes).
    #[test]
    fn reproduces_polynomials_exactly() {
        check_polynomial::<1>(1);
        check_polynomial::<2>(2);
        check_polynomial::<3>(3);
    }

    fn check_fd<const D: usize>(seed: u64) {
        let h = 0.5;
        let data = |d: &SVector<f64, D>| -> f64 {
            let mut s = 0.3;
            for a in 0..D {
                s += (1.3 + 0.4 * a as f64) * d[a];
            }
            s.sin() + (0.8 * d.norm_squared()).exp()
        };
        for degree in 1..=3 {
            let offs: Vec<SVector<f64, D>> = scattered::<D>(seed + 10 * degree as u64, 0.3, 2.6)
                .iter()
                .map(|d| d * (h / 2.0))
                .collect();
            let shape = 1.0;
            let op = fit(&offs, h, degree, &MlsSettings::default()).unwrap();
            let sop = shape_operator(&offs, h, &MlsSettings::default(), &op).unwrap();
            let vals: Vec<f64> = offs.iter().map(data).collect();
            let coefs = sop.coefficients(&vals).unwrap();
            let diffuse = op.coefficients(&vals).unwrap();
            let f = |x: &SVector<f64, D>| approximant(&offs, h, shape, degree, &vals, x);
            let idx = mls::multi_indices::<D>(degree).unwrap();
            let mut diffuse_gap = 0.0f64;
            for (k, e) in idx.iter().enumerate() {
                let fd = fd_coefficient(*e, 2e-3, &f);
                let tol = 1e-6 * (1.0 + fd.abs());
                assert!(
                    (coefs[k] - fd).abs() <= tol,
                    "D={D} d={degree} {e:?}: shape {} vs finite differences {fd}",
                    coefs[k]
                );
                diffuse_gap = diffuse_gap.max((diffuse[k] - fd).abs());
            }
            // The test can tell the two definitions apart on this data.
            assert!(
                diffuse_gap > 1e-4,
                "D={D} d={degree}: diffuse derivatives agree with the approximant's ({diffuse_gap})"
            );
        }
    }

    /// On non-polynomial data the shape-function derivatives are the
    /// derivatives of the MLS approximant (finite differences of an independent
    /// evaluation of it), and differ from the fit's coefficients.
    #[test]
    fn matches_finite_differences_of_the_approximant() {
        check_fd::<1>(4);
        check_fd::<2>(5);
        check_fd::<3>(6);
    }

    /// `Fit` leaves the operator alone; degree 0 is unchanged by `Shape`.
    #[test]
    fn fit_setting_is_the_identity() {
        let offs = scattered::<2>(7, 0.2, 2.2);
        let op = fit(&offs, 1.0, 2, &MlsSettings::default()).unwrap();
        let same = MlsDerivatives::Fit
            .apply(&offs, 1.0, &MlsSettings::default(), op.clone())
            .unwrap();
        assert_eq!(same, op);
        let op0 = fit(&offs, 1.0, 0, &MlsSettings::default()).unwrap();
        assert_eq!(
            shape_operator(&offs, 1.0, &MlsSettings::default(), &op0).unwrap(),
            op0
        );
        assert!(shape_operator(&offs[1..], 1.0, &MlsSettings::default(), &op).is_err());
    }
}
