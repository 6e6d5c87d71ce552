//! Moving-Least-Squares (MLS) fits of degree 0 to 3 in 1, 2 and 3 dimensions
//! (paper §2.2, eq. 11–15; SCHEME.md §3).
//!
//! For a particle `i` with stencil offsets `δ_j = r_j − r_i` (the stencil includes
//! `i` itself, offset 0) this module fits, by weighted least squares, a polynomial
//! of total degree `d` centred at `r_i`,
//!
//! ```text
//!     φ(r_i + δ) ≈ Σ_k c_k p_k(δ / h),
//! ```
//!
//! in the shifted, scaled monomial basis `p_k(x) = x^{α_k}` (SCHEME.md §3:
//! unscaled monomials make the cubic moment matrix hopelessly ill-conditioned).
//! The coefficients are linear in the data, `c_k = Σ_j L_kj φ_j`; the matrix `L`
//! ([`MlsOperator`]) depends only on the geometry, so it is computed once per
//! particle (and, for fixed particles, once per run) and applied to every
//! variable.
//!
//! The coefficients are the *diffuse* MLS derivatives at the centre,
//! `∂^α φ(r_i) ≈ c_k α! / h^{|α|}`: the derivatives of the local fit, not the
//! derivatives of the MLS shape functions of eq. 15 (which also differentiate
//! `M⁻¹(r)` and `W(r)`). Both are exact for polynomials of degree `≤ d` and
//! converge at the same rate; the diffuse ones are what the Taylor
//! reconstruction of eq. 10 (extended to the cubic term) needs, and what
//! SCHEME.md §3 prescribes.
//!
//! # Basis order
//!
//! Monomials are ordered by total degree (0, 1, 2, 3) and, within one degree,
//! lexicographically with the power of `x` decreasing, then that of `y`:
//! 2D degree 2 is `x², xy, y²`; 3D degree 2 is `x², xy, xz, y², yz, z²`. So the
//! degree-`d'` basis is a prefix of the degree-`d` basis for `d' ≤ d`.
//!
//! # Solver and conditioning
//!
//! The weighted design matrix `A = √W P` (`n × m`, rows `√w_j p(δ_j/h)ᵀ`) is
//! column-equilibrated (each column scaled to unit 2-norm, which by van der
//! Sluis' theorem is within a factor `√m` of the best diagonal scaling) and
//! factorised by Householder QR, `A S = Q R`. The operator is
//! `L = S R⁻¹ Qᵀ √W`, so no moment matrix `M = P W Pᵀ` (eq. 13, whose condition
//! number is the square of that of `A`) is ever formed. The fit is rejected as
//! degenerate when the reciprocal condition number
//! `rcond = 1 / (‖R‖_F ‖R⁻¹‖_F)` of the equilibrated matrix is below
//! [`MlsSettings::rcond_min`]. This Frobenius-norm value satisfies
//! `rcond₂ / m ≤ rcond ≤ rcond₂` with `rcond₂ = σ_min / σ_max`, so it never
//! overstates the conditioning. It is computed exactly from the explicit `R⁻¹`
//! (an `m × m` triangle, `m ≤ 20`), not estimated.
//!
//! Degree 0 always succeeds on a non-empty stencil: it is the weighted mean,
//! `L_0j = w_j / Σ w`. [`fit_capped`] lowers the degree until a fit succeeds.

use nalgebra::SVector;
use std::fmt;
use std::ops::{Add, Mul};

/// Highest polynomial degree supported (cubic, eq. 10 extended to the cubic term).
pub const MAX_DEGREE: usize = 3;

/// Highest spatial dimension supported.
pub const MAX_DIM: usize = 3;

/// Number of monomials of the largest basis (3D cubic): `C(3 + 3, 3) = 20`.
pub const MAX_BASIS_LEN: usize = 20;

/// Default of [`MlsSettings::rcond_min`].
///
/// Chosen from what the reciprocal condition number means for the
/// reconstruction. On ±0.25Δ-perturbed 2D lattice stencils (20000 draws) the
/// Lebesgue constant `Λ = max_faces Σ_j |∂φ_face/∂φ_j|` of the cubic Taylor
/// reconstruction to the midpoints (the amplification of data errors,
/// including the truncation error of non-polynomial data) grew like
/// `0.1/rcond … 0.4/rcond`: `Λ ≤ 15` for `rcond ≥ 1e−2`, `≤ 133` for
/// `rcond ∈ [1e−3, 1e−2)`, up to 1.1e3 for `[1e−4, 1e−3)` and 8.5e3 for
/// `[1e−5, 1e−4)`. Fits of the last two kinds are of no use to a
/// Riemann-solver reconstruction, so the default rejects them and lets the
/// degree be lowered. Healthy stencils are far above it: lattice stencils of
/// radius `h = 2Δ` to `2h` have `rcond ≥ 2.3e−2` at every degree in 1D–3D;
/// perturbed stencils of radius `≥ 1.1h` (2D), `≥ 1.25h` (1D) or `h` (3D)
/// stayed above 1e−2 in every draw. Exactly degenerate stencils (collinear
/// points for a 2D linear fit, points on the axes only for the `xy` term) give
/// `rcond ≲ 1e−15` or exactly 0.
pub const DEFAULT_RCOND_MIN: f64 = 1e-3;

/// Settings of the MLS fit (paper eq. 14; SCHEME.md §3).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MlsSettings {
    /// Shape parameter `s_x` of the truncated exponential weight (eq. 14),
    /// `c = d_m / s_x`. Default 1 (the paper's value). Allowed range
    /// `0 < s_x ≤ 10`: as `s_x → 0` the weight tends to `1 − (d/d_m)²`; at
    /// `s_x = 10` the outermost stencil points already weigh `e^{−25}` relative
    /// to the centre, beyond that the fit degenerates to the nearest points.
    pub shape: f64,
    /// Smallest accepted reciprocal condition number `1/(‖R‖_F ‖R⁻¹‖_F)` of the
    /// column-equilibrated weighted design matrix `√W P` (module docs). Default
    /// [`DEFAULT_RCOND_MIN`] = 1e−3. Allowed range `0 < rcond_min < 1`; values
    /// below ~1e−13 accept fits whose coefficients are dominated by round-off.
    pub rcond_min: f64,
    /// Where the weight of eq. 14 truncates, in units of `h`: 0 (default) the
    /// paper's `d_m = 2 max_j |δ_j|`, which gives every stencil point a weight
    /// of at least `w(d_m/2)` (≈ 0.65 for `s_x = 1`), so a point that enters
    /// or leaves the stencil changes the fit by a finite amount; `t > 0`:
    /// `d_m = t h`, the stencil radius, so that a point at the stencil's edge
    /// weighs nothing and the fit is continuous in the positions (a stencil
    /// with a point at or beyond `t h`, one widened for want of points, falls
    /// back to `2 max_j |δ_j|`). Allowed: 0 or `0 < t ≤ 2`.
    pub truncation: f64,
}

impl Default for MlsSettings {
    fn default() -> Self {
        Self {
            shape: 1.0,
            rcond_min: DEFAULT_RCOND_MIN,
            truncation: 0.0,
        }
    }
}

impl MlsSettings {
    /// Checks every field against its documented range.
    ///
    /// # Errors
    /// [`MlsError::InvalidArgument`] naming the first offending field.
    pub fn validate(&self) -> Result<(), MlsError> {
        if !(self.shape.is_finite() && self.shape > 0.0 && self.shape <= 10.0) {
            return Err(MlsError::invalid(
                "MlsSettings::shape",
                format!("must satisfy 0 < shape <= 10, got {}", self.shape),
            ));
        }
        if !(self.rcond_min.is_finite() && self.rcond_min > 0.0 && self.rcond_min < 1.0) {
            return Err(MlsError::invalid(
                "MlsSettings::rcond_min",
                format!("must satisfy 0 < rcond_min < 1, got {}", self.rcond_min),
            ));
        }
        if !(self.truncation.is_finite() && (0.0..=2.0).contains(&self.truncation)) {
            return Err(MlsError::invalid(
                "MlsSettings::truncation",
                format!("must be 0 or in (0, 2], got {}", self.truncation),
            ));
        }
        Ok(())
    }
}

/// Errors of the MLS fit.
#[derive(Debug, Clone, PartialEq)]
pub enum MlsError {
    /// An argument or setting is outside its allowed range.
    InvalidArgument {
        /// The argument or field, e.g. `"h"` or `"MlsSettings::shape"`.
        name: &'static str,
        /// What was wrong and what is allowed.
        reason: String,
    },
    /// Fewer stencil points than basis functions (`n < m`): the fit of this
    /// degree is under-determined.
    TooFewPoints {
        /// The requested degree.
        degree: usize,
        /// Number of stencil points `n`.
        points: usize,
        /// Number of basis functions `m` of that degree.
        required: usize,
    },
    /// The stencil is (numerically) degenerate for this degree: the
    /// reciprocal condition number of the equilibrated weighted design matrix
    /// is below `rcond_min` (module docs).
    IllConditioned {
        /// The requested degree.
        degree: usize,
        /// The computed reciprocal condition number, or an upper bound on it
        /// (a small QR pivot `|R_kk|` bounds it from above); 0 when a basis
        /// function vanishes on the whole stencil.
        rcond: f64,
        /// The threshold it failed.
        rcond_min: f64,
    },
}

impl MlsError {
    fn invalid(name: &'static str, reason: String) -> Self {
        Self::InvalidArgument { name, reason }
    }

    /// True for the errors that depend on the stencil geometry only
    /// ([`MlsError::TooFewPoints`], [`MlsError::IllConditioned`]): a lower
    /// degree may succeed. False for invalid input.
    pub fn is_degenerate(&self) -> bool {
        !matches!(self, Self::InvalidArgument { .. })
    }
}

impl fmt::Display for MlsError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::InvalidArgument { name, reason } => write!(f, "invalid `{name}`: {reason}"),
            Self::TooFewPoints {
                degree,
                points,
                required,
            } => write!(
                f,
                "MLS fit of degree {degree} needs at least {required} stencil points, got {points}"
            ),
            Self::IllConditioned {
                degree,
                rcond,
                rcond_min,
            } => write!(
                f,
                "MLS fit of degree {degree} is ill-conditioned: rcond {rcond:.3e} < rcond_min {rcond_min:.3e}"
            ),
        }
    }
}

impl std::error::Error for MlsError {}

/// Values the operator can be applied to: a vector space over `f64`
/// (`c_k = Σ_j L_kj φ_j` needs only `+`, scaling and a zero).
pub trait Linear: Copy + Add<Output = Self> + Mul<f64, Output = Self> {
    /// The additive identity.
    fn zero() -> Self;
}

impl Linear for f64 {
    fn zero() -> Self {
        0.0
    }
}

impl<const N: usize> Linear for SVector<f64, N> {
    fn zero() -> Self {
        Self::zeros()
    }
}

/// Number of monomials of total degree `≤ degree` in `dim` variables,
/// `C(dim + degree, degree)` (the size `m` of the basis `p` of eq. 12).
/// Saturates at `usize::MAX` for absurdly large arguments.
#[inline]
pub fn basis_len(dim: usize, degree: usize) -> usize {
    // The solver's range (D ≤ 3, degree ≤ 3) is a table lookup (hot path).
    const TABLE: [[usize; 4]; 4] = [[1, 1, 1, 1], [1, 2, 3, 4], [1, 3, 6, 10], [1, 4, 10, 20]];
    if dim <= MAX_DIM && degree <= MAX_DEGREE {
        return TABLE[dim][degree];
    }
    let mut len: u128 = 1;
    for k in 1..=degree as u128 {
        // len = C(dim + k − 1, k − 1) → C(dim + k, k); the division is exact.
        len = match len.checked_mul(dim as u128 + k) {
            Some(v) => v / k,
            None => return usize::MAX,
        };
    }
    usize::try_from(len).unwrap_or(usize::MAX)
}

/// Exponent table of one dimension: entry `k` holds `α_k` padded with zeros to
/// three axes, in the module's basis order.
const fn exponent_table(dim: usize) -> [[u8; MAX_DIM]; MAX_BASIS_LEN] {
    let mut table = [[0u8; MAX_DIM]; MAX_BASIS_LEN];
    let mut k = 0;
    let mut degree = 0;
    while degree <= MAX_DEGREE {
        let mut ax = degree as i32;
        while ax >= 0 {
            let mut ay = degree as i32 - ax;
            while ay >= 0 {
                let az = degree as i32 - ax - ay;
                let used = match dim {
                    1 => ay == 0 && az == 0,
                    2 => az == 0,
                    3 => true,
                    _ => ax == 0 && ay == 0 && az == 0,
                };
                if used && k < MAX_BASIS_LEN {
                    table[k] = [ax as u8, ay as u8, az as u8];
                    k += 1;
                }
                ay -= 1;
            }
            ax -= 1;
        }
        degree += 1;
    }
    table
}

static EXPONENTS: [[[u8; MAX_DIM]; MAX_BASIS_LEN]; MAX_DIM + 1] = EXPONENT_TABLES;

/// [`EXPONENTS`] as a constant, so that [`basis_values`] of a known length
/// compiles to the products themselves.
const EXPONENT_TABLES: [[[u8; MAX_DIM]; MAX_BASIS_LEN]; MAX_DIM + 1] = [
    exponent_table(0),
    exponent_table(1),
    exponent_table(2),
    exponent_table(3),
];

fn check_dim<const D: usize>() -> Result<(), MlsError> {
    if (1..=MAX_DIM).contains(&D) {
        Ok(())
    } else {
        Err(MlsError::invalid(
            "D",
            format!("spatial dimension must be 1, 2 or 3, got {D}"),
        ))
    }
}

fn check_degree(name: &'static str, degree: usize) -> Result<(), MlsError> {
    if degree <= MAX_DEGREE {
        Ok(())
    } else {
        Err(MlsError::invalid(
            name,
            format!("polynomial degree must be 0..={MAX_DEGREE}, got {degree}"),
        ))
    }
}

fn check_h(h: f64) -> Result<(), MlsError> {
    if h.is_finite() && h > 0.0 {
        Ok(())
    } else {
        Err(MlsError::invalid(
            "h",
            format!("smoothing length must be finite and > 0, got {h}"),
        ))
    }
}

/// The multi-indices `α_k` of the basis of total degree `≤ degree` in `D`
/// dimensions, in the module's basis order (by total degree, then
/// lexicographic with the power of `x` decreasing).
///
/// # Errors
/// [`MlsError::InvalidArgument`] if `D ∉ 1..=3` or `degree > 3`.
pub fn multi_indices<const D: usize>(degree: usize) -> Result<Vec<[usize; D]>, MlsError> {
    check_dim::<D>()?;
    check_degree("degree", degree)?;
    let table = &EXPONENTS[D];
    Ok((0..basis_len(D, degree))
        .map(|k| std::array::from_fn(|a| usize::from(table[k][a])))
        .collect())
}

/// Position `k` of the monomial `x^α` in the basis order, or `None` if
/// `|α| > 3` or `D ∉ 1..=3`.
pub fn basis_index<const D: usize>(alpha: [usize; D]) -> Option<usize> {
    check_dim::<D>().ok()?;
    let order: usize = alpha.iter().sum();
    if order > MAX_DEGREE {
        return None;
    }
    let table = &EXPONENTS[D];
    (0..basis_len(D, order)).find(|&k| (0..D).all(|a| usize::from(table[k][a]) == alpha[a]))
}

/// Factor `α! / h^{|α|}` converting the coefficient of `((r − r_i)/h)^α` into
/// the physical derivative `∂^α φ(r_i)` (Taylor's theorem in the scaled basis).
pub fn derivative_factor<const D: usize>(alpha: [usize; D], h: f64) -> f64 {
    alpha.iter().fold(1.0, |acc, &e| {
        let factorial: f64 = (1..=e).map(|v| v as f64).product();
        acc * factorial / h.powi(e as i32)
    })
}

/// Evaluates the first `m` basis monomials `p_k(x)` (eq. 12, in the module's
/// basis order) into `out[..m]`: the one definition of the basis, used by the
/// fits ([`fit`]) and by the SPH-ALE reconstruction at pair midpoints (eq. 10).
/// Requires `1 ≤ D ≤ 3` and `m ≤ MAX_BASIS_LEN` (debug-asserted; the hot path
/// does not check).
#[inline]
pub fn basis_values<const D: usize>(x: &SVector<f64, D>, m: usize, out: &mut [f64; MAX_BASIS_LEN]) {
    debug_assert!((1..=MAX_DIM).contains(&D) && m <= MAX_BASIS_LEN);
    // The basis lengths of 1–3 dimensions at degrees 0–3, unrolled (the
    // products and their order are the loop's, so the values are the same bits).
    match m {
        1 => basis_fixed::<D, 1>(x, out),
        2 => basis_fixed::<D, 2>(x, out),
        3 => basis_fixed::<D, 3>(x, out),
        4 => basis_fixed::<D, 4>(x, out),
        6 => basis_fixed::<D, 6>(x, out),
        10 => basis_fixed::<D, 10>(x, out),
        20 => basis_fixed::<D, 20>(x, out),
        _ => basis_loop::<D>(x, m, out),
    }
}

/// The powers `x_a^e`, `e = 0..=3`, of each axis (`1` beyond `D`).
#[inline(always)]
fn axis_powers<const D: usize>(x: &SVector<f64, D>) -> [[f64; MAX_DEGREE + 1]; MAX_DIM] {
    let mut powers = [[1.0f64; MAX_DEGREE + 1]; MAX_DIM];
    for (a, pw) in powers.iter_mut().enumerate().take(D) {
        let xa = x[a];
        pw[1] = xa;
        pw[2] = xa * xa;
        pw[3] = xa * xa * xa;
    }
    powers
}

/// [`basis_values`] of the first `M` monomials, `M` known at compile time.
#[inline(always)]
pub fn basis_fixed<const D: usize, const M: usize>(
    x: &SVector<f64, D>,
    out: &mut [f64; MAX_BASIS_LEN],
) {
    let powers = axis_powers(x);
    let table = &EXPONENT_TABLES[D];
    for k in 0..M {
        let e = table[k];
        out[k] = powers[0][e[0] as usize] * powers[1][e[1] as usize] * powers[2][e[2] as usize];
    }
}

/// [`basis_values`] of any length `m ≤ MAX_BASIS_LEN`.
fn basis_loop<const D: usize>(x: &SVector<f64, D>, m: usize, out: &mut [f64; MAX_BASIS_LEN]) {
    let powers = axis_powers(x);
    let table = &EXPONENTS[D];
    for (value, e) in out.iter_mut().zip(table.iter()).take(m) {
        *value = powers[0][usize::from(e[0])]
            * powers[1][usize::from(e[1])]
            * powers[2][usize::from(e[2])];
    }
}

/// Taylor weights `t_k = p_k(δ/h)` of the reconstruction at `r_i + δ`
/// (eq. 10, extended to the cubic term):
///
/// ```text
///     φ(r_i + δ) ≈ φ_i + Σ_k t_k c_k .
/// ```
///
/// The returned array is zero-padded: `t_0 = 0` (the constant term is carried
/// by `φ_i` itself, not by the fitted `c_0`), `t_k = p_k(δ/h)` for
/// `1 ≤ k < basis_len(D, degree)`, and `t_k = 0` beyond. Dotting it with the
/// coefficients of any fit of degree `≥ degree` therefore truncates that fit to
/// `degree` (the face degree `min(PPD_i, PPD_j)` of SCHEME.md §3).
///
/// # Errors
/// [`MlsError::InvalidArgument`] for `D ∉ 1..=3`, `degree > 3`, a non-positive
/// or non-finite `h`, or a non-finite `delta`.
pub fn taylor_weights<const D: usize>(
    delta: &SVector<f64, D>,
    h: f64,
    degree: usize,
) -> Result<[f64; MAX_BASIS_LEN], MlsError> {
    check_dim::<D>()?;
    check_degree("degree", degree)?;
    check_h(h)?;
    if !delta.iter().all(|v| v.is_finite()) {
        return Err(MlsError::invalid(
            "delta",
            "every component must be finite".to_string(),
        ));
    }
    let mut t = [0.0; MAX_BASIS_LEN];
    basis_values(&(delta / h), basis_len(D, degree), &mut t);
    t[0] = 0.0;
    Ok(t)
}

/// The truncated exponential weight of eq. 14,
///
/// ```text
///     w(d) = (e^{−(d/c)²} − e^{−(d_m/c)²}) / (1 − e^{−(d_m/c)²}),   c = d_m / s_x,
/// ```
///
/// for `0 ≤ d ≤ d_m` and 0 beyond (the truncation). In the fit
/// `d_m = 2 max_j |δ_j|` (eq. 14), so every stencil point has `d ≤ d_m/2` and a
/// weight in `[w(d_m/2), 1]`, `w(d_m/2) ≈ 0.65` for `s_x = 1`. Returns 1 when
/// `d_m ≤ 0` (all points at the centre). See [`TruncatedExponential`] for the
/// evaluation.
pub fn mls_weight(d: f64, d_m: f64, shape: f64) -> f64 {
    TruncatedExponential::new(d_m, shape).eval(d)
}

/// Eq. 14 with its distance-independent parts precomputed (one
/// transcendental function per stencil point).
///
/// With `a = (s_x d/d_m)²` and `b = s_x²` the weight is
/// `(e^{−a} − e^{−b}) / (1 − e^{−b})`. For `b ≥ 1/100` this is evaluated as
/// written: on the stencil `a ≤ b/4` (eq. 14's `d_m`), so the numerator loses
/// at most a factor `1/(1 − e^{−3b/4}) ≤ 134` of relative precision to
/// cancellation. (With [`MlsSettings::truncation`] `a` reaches `b` at the
/// stencil's edge: there the weight itself tends to 0 and its absolute error
/// stays at round-off.) For
/// `b < 1/100`, where both exponentials are close to 1, it is evaluated as
/// `(expm1(−a) − expm1(−b)) / (−expm1(−b))`, which is exact algebra and free
/// of cancellation. (The exactness of the fit for polynomials does not
/// depend on the weights; their accuracy only matters for comparing with
/// other implementations.)
#[derive(Debug, Clone, Copy)]
pub struct TruncatedExponential {
    s_over_dm: f64,
    b: f64,
    exp_mb: f64,
    expm1_mb: f64,
}

impl TruncatedExponential {
    /// Weight of eq. 14 for truncation distance `d_m` and shape `s_x = shape`
    /// (`shape > 0`; `d_m ≤ 0` gives the constant weight 1).
    pub fn new(d_m: f64, shape: f64) -> Self {
        let b = shape * shape;
        Self {
            s_over_dm: if d_m > 0.0 { shape / d_m } else { 0.0 },
            b,
            exp_mb: (-b).exp(),
            expm1_mb: (-b).exp_m1(),
        }
    }

    /// `w(d)`, eq. 14; 0 for `d ≥ d_m`.
    #[inline]
    pub fn eval(&self, d: f64) -> f64 {
        self.eval_squared(d * d)
    }

    /// `w(d)` from `d²` (saves the square root of `|δ|`).
    #[inline]
    fn eval_squared(&self, d2: f64) -> f64 {
        let a = d2 * self.s_over_dm * self.s_over_dm;
        if a >= self.b && self.s_over_dm > 0.0 {
            0.0
        } else if self.b >= 0.01 {
            ((-a).exp() - self.exp_mb) / (1.0 - self.exp_mb)
        } else {
            ((-a).exp_m1() - self.expm1_mb) / (-self.expm1_mb)
        }
    }
}

/// The truncation distance of eq. 14, `d_m = 2 max_j |δ_j|` (or the stencil
/// radius, [`MlsSettings::truncation`]), from the squared
/// offset lengths `|δ_j|²` (one square root; the same bits as the maximum of
/// the lengths, since the square root is monotone and correctly rounded). Used
/// by the fit and by the shape-function derivatives
/// ([`crate::solver::mls_shape`]), so both truncate the weight at the same place.
pub(crate) fn truncation_distance(
    settings: &MlsSettings,
    h: f64,
    norms_squared: impl Iterator<Item = f64>,
) -> f64 {
    let far = norms_squared.fold(0.0, f64::max).sqrt();
    let edge = settings.truncation * h * (1.0 + STENCIL_EDGE_TOL);
    if settings.truncation > 0.0 && far <= edge {
        edge
    } else {
        2.0 * far
    }
}

/// Relative tolerance of a stencil's edge: a point within `R h (1 + 1e−9)` is
/// in a stencil of radius `R h` (so lattice points exactly on the circle
/// count), and a weight truncated at the stencil radius
/// ([`MlsSettings::truncation`]) truncates at that same distance, so such a
/// point weighs ~1e−9 of the centre, not the paper's 0.65.
pub const STENCIL_EDGE_TOL: f64 = 1e-9;

/// A data-independent MLS fit operator: `c_k = Σ_j L_kj φ_j` gives the
/// coefficients of the degree-`d` weighted least-squares polynomial
/// (eq. 11–14) in the scaled basis `p_k((r − r_i)/h)` for any values `φ_j` at
/// the stencil points, in the order of the offsets passed to [`fit`].
#[derive(Debug, Clone, PartialEq)]
pub struct MlsOperator<const D: usize> {
    degree: usize,
    n: usize,
    m: usize,
    h: f64,
    rcond: f64,
    weights: Vec<f64>,
}

impl<const D: usize> MlsOperator<D> {
    /// The operator as words for a checkpoint: `[d, n, m, h, rcond, weights…]`
    /// (the integers are exact in an `f64`).
    pub fn to_f64s(&self) -> Vec<f64> {
        let mut v = vec![
            self.degree as f64,
            self.n as f64,
            self.m as f64,
            self.h,
            self.rcond,
        ];
        v.extend_from_slice(&self.weights);
        v
    }

    /// The operator written by [`MlsOperator::to_f64s`] (`None` if the words
    /// do not describe one of dimension `D`).
    pub fn from_f64s(v: &[f64]) -> Option<Self> {
        let int = |x: f64| (x >= 0.0 && x.fract() == 0.0 && x < 1e9).then_some(x as usize);
        let (degree, n, m) = (int(*v.first()?)?, int(*v.get(1)?)?, int(*v.get(2)?)?);
        let weights = v.get(5..)?.to_vec();
        (m == basis_len(D, degree) && weights.len() == m * n).then(|| Self {
            degree,
            n,
            m,
            h: v[3],
            rcond: v[4],
            weights,
        })
    }

    /// Polynomial degree `d` of the fit.
    pub fn degree(&self) -> usize {
        self.degree
    }

    /// Number of stencil points `n`.
    pub fn n(&self) -> usize {
        self.n
    }

    /// Number of basis functions `m = basis_len(D, d)`.
    pub fn m(&self) -> usize {
        self.m
    }

    /// Scaling length `h` of the basis.
    pub fn h(&self) -> f64 {
        self.h
    }

    /// Reciprocal condition number `1/(‖R‖_F ‖R⁻¹‖_F)` of the equilibrated
    /// weighted design matrix (module docs); 1 for degree 0.
    pub fn rcond(&self) -> f64 {
        self.rcond
    }

    /// The operator `L` as an `m × n` row-major slice: `weights()[k * n + j]`
    /// is the weight of value `φ_j` in coefficient `c_k`.
    pub fn weights(&self) -> &[f64] {
        &self.weights
    }

    /// Row `k` of the operator (the weights of coefficient `c_k`), or `None`
    /// for `k ≥ m`.
    pub fn row(&self, k: usize) -> Option<&[f64]> {
        (k < self.m).then(|| &self.weights[k * self.n..(k + 1) * self.n])
    }

    /// The same fit with the rows of `L` replaced (`m × n`, row-major), for
    /// the shape-function derivatives of [`crate::solver::mls_shape`].
    pub(crate) fn with_weights(&self, weights: Vec<f64>) -> Self {
        debug_assert_eq!(weights.len(), self.m * self.n);
        Self {
            weights,
            ..self.clone()
        }
    }

    fn check_values<T>(&self, values: &[T]) -> Result<(), MlsError> {
        if values.len() == self.n {
            Ok(())
        } else {
            Err(MlsError::invalid(
                "values",
                format!(
                    "need one value per stencil point ({}), got {}",
                    self.n,
                    values.len()
                ),
            ))
        }
    }

    fn dot<T: Linear>(&self, k: usize, values: &[T]) -> T {
        self.weights[k * self.n..(k + 1) * self.n]
            .iter()
            .zip(values)
            .fold(T::zero(), |acc, (&w, &v)| acc + v * w)
    }

    /// Coefficient `c_k = Σ_j L_kj φ_j` (eq. 11–12 in coefficient form).
    ///
    /// # Errors
    /// [`MlsError::InvalidArgument`] if `values.len() ≠ n` or `k ≥ m`.
    pub fn coefficient<T: Linear>(&self, k: usize, values: &[T]) -> Result<T, MlsError> {
        self.check_values(values)?;
        if k >= self.m {
            return Err(MlsError::invalid(
                "k",
                format!("basis index must be < m = {}, got {k}", self.m),
            ));
        }
        Ok(self.dot(k, values))
    }

    /// All coefficients `c_0 … c_{m−1}` into `out[..m]` (entries beyond `m`
    /// are left untouched, so a `[T; MAX_BASIS_LEN]` on the stack works for
    /// every degree).
    ///
    /// # Errors
    /// [`MlsError::InvalidArgument`] if `values.len() ≠ n` or `out.len() < m`.
    pub fn coefficients_into<T: Linear>(
        &self,
        values: &[T],
        out: &mut [T],
    ) -> Result<(), MlsError> {
        self.check_values(values)?;
        if out.len() < self.m {
            return Err(MlsError::invalid(
                "out",
                format!(
                    "needs room for m = {} coefficients, got {}",
                    self.m,
                    out.len()
                ),
            ));
        }
        for (k, c) in out.iter_mut().enumerate().take(self.m) {
            *c = self.dot(k, values);
        }
        Ok(())
    }

    /// All coefficients `c_0 … c_{m−1}` as a new vector.
    ///
    /// # Errors
    /// [`MlsError::InvalidArgument`] if `values.len() ≠ n`.
    pub fn coefficients<T: Linear>(&self, values: &[T]) -> Result<Vec<T>, MlsError> {
        self.check_values(values)?;
        Ok((0..self.m).map(|k| self.dot(k, values)).collect())
    }

    /// Physical derivative `∂^α φ(r_i) ≈ c_k α! / h^{|α|}` (the diffuse MLS
    /// derivative, module docs) for `|α| ≤ d`.
    ///
    /// # Errors
    /// [`MlsError::InvalidArgument`] if `values.len() ≠ n` or `|α| > d`.
    pub fn derivative<T: Linear>(&self, alpha: [usize; D], values: &[T]) -> Result<T, MlsError> {
        self.check_values(values)?;
        let order: usize = alpha.iter().sum();
        let k = basis_index(alpha)
            .filter(|_| order <= self.degree)
            .ok_or_else(|| {
                MlsError::invalid(
                    "alpha",
                    format!(
                        "derivative order |alpha| = {order} exceeds the fit degree {}",
                        self.degree
                    ),
                )
            })?;
        Ok(self.dot(k, values) * derivative_factor(alpha, self.h))
    }

    /// Gradient `∇φ(r_i) ≈ (c_{e_a} / h)_a` of scalar data (eq. 15, diffuse form).
    ///
    /// # Errors
    /// [`MlsError::InvalidArgument`] if `values.len() ≠ n` or the degree is 0.
    pub fn gradient(&self, values: &[f64]) -> Result<SVector<f64, D>, MlsError> {
        self.check_values(values)?;
        if self.degree == 0 {
            return Err(MlsError::invalid(
                "values",
                "a degree-0 fit has no gradient".to_string(),
            ));
        }
        // The degree-1 monomials are x, y, z in that order: k = 1 + a.
        Ok(SVector::from_fn(|a, _| self.dot(1 + a, values) / self.h))
    }

    /// Taylor reconstruction at `r_i + δ` of degree `degree ≤ d`
    /// (eq. 10 extended to the cubic term):
    /// `φ_i + Σ_{1 ≤ k < basis_len(D, degree)} c_k p_k(δ/h)`, with
    /// `coefficients` from [`Self::coefficients`] and `centre_value = φ_i`.
    ///
    /// # Errors
    /// [`MlsError::InvalidArgument`] if `degree > d`, fewer than
    /// `basis_len(D, degree)` coefficients are given, or `delta` is not finite.
    pub fn reconstruct<T: Linear>(
        &self,
        centre_value: T,
        coefficients: &[T],
        delta: &SVector<f64, D>,
        degree: usize,
    ) -> Result<T, MlsError> {
        if degree > self.degree {
            return Err(MlsError::invalid(
                "degree",
                format!(
                    "reconstruction degree must be <= the fit degree {}, got {degree}",
                    self.degree
                ),
            ));
        }
        let len = basis_len(D, degree);
        if coefficients.len() < len {
            return Err(MlsError::invalid(
                "coefficients",
                format!("need {len} coefficients, got {}", coefficients.len()),
            ));
        }
        let t = taylor_weights(delta, self.h, degree)?;
        Ok(coefficients[1..len]
            .iter()
            .zip(&t[1..len])
            .fold(centre_value, |acc, (&c, &tk)| acc + c * tk))
    }
}

fn check_offsets<const D: usize>(offsets: &[SVector<f64, D>]) -> Result<(), MlsError> {
    if offsets.is_empty() {
        return Err(MlsError::invalid(
            "offsets",
            "the stencil must contain at least the particle itself".to_string(),
        ));
    }
    if let Some(j) = offsets
        .iter()
        .position(|d| !d.iter().all(|v| v.is_finite()))
    {
        return Err(MlsError::invalid(
            "offsets",
            format!("offset {j} has a non-finite component"),
        ));
    }
    Ok(())
}

/// Weighted least-squares fit of degree `degree` (eq. 11–14) on the stencil
/// `offsets` (`δ_j = r_j − r_i`, including the particle itself at offset 0),
/// in the basis `p_k(δ/h)`, with the weights of eq. 14
/// (`d_m = 2 max_j |δ_j|`, shape `settings.shape`). See the module docs for the
/// solver and the conditioning test.
///
/// # Errors
/// - [`MlsError::InvalidArgument`] for `D ∉ 1..=3`, `degree > 3`, a non-finite
///   or non-positive `h`, an empty stencil, a non-finite offset, invalid
///   `settings`, or offsets so large relative to `h` that `(|δ|/h)³`
///   overflows;
/// - [`MlsError::TooFewPoints`] if `n < m`;
/// - [`MlsError::IllConditioned`] if the stencil is degenerate for this degree.
pub fn fit<const D: usize>(
    offsets: &[SVector<f64, D>],
    h: f64,
    degree: usize,
    settings: &MlsSettings,
) -> Result<MlsOperator<D>, MlsError> {
    check_dim::<D>()?;
    check_degree("degree", degree)?;
    check_h(h)?;
    settings.validate()?;
    check_offsets(offsets)?;
    fit_validated(offsets, h, degree, settings)
}

/// Result of [`fit_capped`]: the operator of the highest degree `≤ requested`
/// whose fit succeeded.
#[derive(Debug, Clone, PartialEq)]
pub struct MlsFit<const D: usize> {
    /// The operator of degree `achieved`.
    pub operator: MlsOperator<D>,
    /// The degree asked for.
    pub requested: usize,
    /// The degree obtained (`≤ requested`; `< requested` means the stencil was
    /// too small or degenerate, SCHEME.md §3, and should be counted).
    pub achieved: usize,
    /// Why the requested degree failed, if it did.
    pub failure: Option<MlsError>,
}

/// Fit of the highest degree `≤ max_degree` that succeeds, lowering the degree
/// one step at a time when a fit has too few points or is ill-conditioned
/// (SCHEME.md §3: "lower that particle's usable degree and say so"). Degree 0
/// (the weighted mean) always succeeds on valid input.
///
/// # Errors
/// Only [`MlsError::InvalidArgument`], for the invalid inputs listed at [`fit`].
pub fn fit_capped<const D: usize>(
    offsets: &[SVector<f64, D>],
    h: f64,
    max_degree: usize,
    settings: &MlsSettings,
) -> Result<MlsFit<D>, MlsError> {
    check_dim::<D>()?;
    check_degree("max_degree", max_degree)?;
    check_h(h)?;
    settings.validate()?;
    check_offsets(offsets)?;
    let mut failure = None;
    let mut degree = max_degree;
    loop {
        match fit_validated(offsets, h, degree, settings) {
            Ok(operator) => {
                return Ok(MlsFit {
                    operator,
                    requested: max_degree,
                    achieved: degree,
                    failure,
                });
            }
            Err(e) if e.is_degenerate() && degree > 0 => {
                failure.get_or_insert(e);
                degree -= 1;
            }
            Err(e) => return Err(e),
        }
    }
}

/// Dot product with four independent partial sums, so that the loop is not
/// bound by the latency of one chain of additions (the hot spot of the QR).
fn dot(x: &[f64], y: &[f64]) -> f64 {
    let mut acc = [0.0; 4];
    let (xc, xr) = x.as_chunks::<4>();
    let (yc, yr) = y.as_chunks::<4>();
    for (a, b) in xc.iter().zip(yc) {
        for l in 0..4 {
            acc[l] += a[l] * b[l];
        }
    }
    let tail: f64 = xr.iter().zip(yr).map(|(a, b)| a * b).sum();
    (acc[0] + acc[2]) + (acc[1] + acc[3]) + tail
}

thread_local! {
    /// Work arrays of [`fit_validated`], one per thread.
    static FIT_WORK: std::cell::RefCell<Vec<f64>> = const { std::cell::RefCell::new(Vec::new()) };
}

/// The fit proper; all arguments already validated.
fn fit_validated<const D: usize>(
    offsets: &[SVector<f64, D>],
    h: f64,
    degree: usize,
    settings: &MlsSettings,
) -> Result<MlsOperator<D>, MlsError> {
    let n = offsets.len();
    let m = basis_len(D, degree);
    if n < m {
        return Err(MlsError::TooFewPoints {
            degree,
            points: n,
            required: m,
        });
    }
    // The work arrays live in a per-thread buffer reused from fit to fit (no
    // allocation, no zeroing): every entry read below is written first.
    FIT_WORK.with_borrow_mut(|buffer| {
        let need = n * m + n + m * m;
        if buffer.len() < need {
            buffer.resize(need, 0.0);
        }
        let buffer = &mut buffer[..need];
        // One copy of the fit per basis size, so that the loops over the basis
        // run with a known length (the arithmetic is the same in every copy).
        match m {
            1 => fit_in::<D, 1>(offsets, h, degree, settings, m, buffer),
            2 => fit_in::<D, 2>(offsets, h, degree, settings, m, buffer),
            3 => fit_in::<D, 3>(offsets, h, degree, settings, m, buffer),
            4 => fit_in::<D, 4>(offsets, h, degree, settings, m, buffer),
            6 => fit_in::<D, 6>(offsets, h, degree, settings, m, buffer),
            10 => fit_in::<D, 10>(offsets, h, degree, settings, m, buffer),
            20 => fit_in::<D, 20>(offsets, h, degree, settings, m, buffer),
            _ => fit_in::<D, 0>(offsets, h, degree, settings, m, buffer),
        }
    })
}

/// [`fit_validated`] on the work buffer `buffer` (`n m + n + m²` values) for
/// `m` basis functions; `M` is `m` when known at compile time, else 0.
fn fit_in<const D: usize, const M: usize>(
    offsets: &[SVector<f64, D>],
    h: f64,
    degree: usize,
    settings: &MlsSettings,
    m: usize,
    buffer: &mut [f64],
) -> Result<MlsOperator<D>, MlsError> {
    debug_assert!(M == 0 || M == m);
    let m = if M == 0 { m } else { M };
    let n = offsets.len();
    let ill = |rcond: f64| MlsError::IllConditioned {
        degree,
        rcond,
        rcond_min: settings.rcond_min,
    };
    let (a, rest) = buffer.split_at_mut(n * m);
    let (sw, r_inv) = rest.split_at_mut(n);

    // Step 1. Square roots of the eq. 14 weights, d_m = 2 max_j |δ_j| (or the
    // stencil radius, `settings.truncation`).
    // `a` is the n × m design matrix √W P, column-major; `sw` holds √w_j.
    for (s, d) in sw.iter_mut().zip(offsets) {
        *s = d.norm_squared();
    }
    let d_m = truncation_distance(settings, h, sw.iter().copied());
    let weight = TruncatedExponential::new(d_m, settings.shape);
    for s in sw.iter_mut() {
        *s = weight.eval_squared(*s).sqrt();
    }

    // Step 2. Rows √w_j p(δ_j / h)ᵀ.
    let mut p = [0.0; MAX_BASIS_LEN];
    for (j, (d, &s)) in offsets.iter().zip(sw.iter()).enumerate() {
        basis_values(&(d / h), m, &mut p);
        for k in 0..m {
            a[k * n + j] = s * p[k];
        }
    }

    // Step 3. Column equilibration A S, S = diag(1/‖a_k‖).
    let mut scale = [0.0; MAX_BASIS_LEN];
    for k in 0..m {
        let col = &mut a[k * n..(k + 1) * n];
        let norm = dot(col, col).sqrt();
        if !norm.is_finite() {
            return Err(MlsError::invalid(
                "h",
                format!("offsets too large relative to h = {h}: (|delta|/h)^{degree} overflows"),
            ));
        }
        if norm == 0.0 {
            // A basis function vanishes on the whole stencil (e.g. every point
            // at the centre, or all on the x axis for a y monomial).
            return Err(ill(0.0));
        }
        scale[k] = 1.0 / norm;
        col.iter_mut().for_each(|v| *v *= scale[k]);
    }

    // Step 4. Householder QR (Golub & Van Loan, Alg. 5.2.1): the reflector
    // H_k = I − τ_k v vᵀ with v_k = 1 is stored below the diagonal of column k,
    // R_kk on the diagonal, the rest of R above it.
    let mut tau = [0.0; MAX_BASIS_LEN];
    for k in 0..m {
        let (left, right) = a.split_at_mut((k + 1) * n);
        let v = &mut left[k * n..];
        let norm = dot(&v[k..], &v[k..]).sqrt();
        let x0 = v[k];
        let beta = -norm.copysign(x0);
        // σ_min(R) ≤ |R_kk| and σ_max ≥ 1 (unit columns), so rcond ≤ |R_kk|.
        if beta.abs() < settings.rcond_min {
            return Err(ill(beta.abs()));
        }
        let v0 = x0 - beta;
        tau[k] = (beta - x0) / beta;
        v[k + 1..].iter_mut().for_each(|x| *x /= v0);
        v[k] = beta;
        for col in right.chunks_exact_mut(n).take(m - k - 1) {
            let s = tau[k] * (col[k] + dot(&v[k + 1..], &col[k + 1..]));
            col[k] -= s;
            col[k + 1..]
                .iter_mut()
                .zip(&v[k + 1..])
                .for_each(|(y, x)| *y -= s * x);
        }
    }

    // Step 5. R⁻¹ and the exact Frobenius-norm reciprocal condition number.
    let rcond = r_inverse(a, n, m, r_inv);
    // An overflowing R⁻¹ gives rcond = 0; NaN cannot occur but is rejected too.
    let rcond = if rcond.is_nan() { 0.0 } else { rcond };
    if rcond < settings.rcond_min {
        return Err(ill(rcond));
    }

    // Step 6. Thin Q (n × m) in place, accumulating the reflectors backwards
    // (LAPACK dorg2r).
    for k in (0..m).rev() {
        let (left, right) = a.split_at_mut((k + 1) * n);
        let v = &mut left[k * n..];
        for col in right.chunks_exact_mut(n).take(m - k - 1) {
            let s = tau[k] * (col[k] + dot(&v[k + 1..], &col[k + 1..]));
            col[k] -= s;
            col[k + 1..]
                .iter_mut()
                .zip(&v[k + 1..])
                .for_each(|(y, x)| *y -= s * x);
        }
        v[k + 1..].iter_mut().for_each(|x| *x *= -tau[k]);
        v[k] = 1.0 - tau[k];
        v[..k].iter_mut().for_each(|x| *x = 0.0);
    }

    // Step 7. L = S R⁻¹ Qᵀ √W, row-major m × n.
    let mut weights = vec![0.0; m * n];
    for (k, row) in weights.chunks_exact_mut(n).enumerate() {
        for l in k..m {
            let coef = scale[k] * r_inv[l * m + k];
            row.iter_mut()
                .zip(&a[l * n..(l + 1) * n])
                .for_each(|(w, q)| *w += coef * q);
        }
        row.iter_mut().zip(sw.iter()).for_each(|(w, s)| *w *= s);
    }

    Ok(MlsOperator {
        degree,
        n,
        m,
        h,
        rcond,
        weights,
    })
}

/// Step 5 of [`fit_in`]: `R⁻¹` of the QR factor stored on and above the
/// diagonal of `a` (column-major `n × m`) into `r_inv` (upper triangular,
/// column by column), and the exact Frobenius-norm reciprocal condition
/// number `1/(‖R‖_F ‖R⁻¹‖_F)`.
#[inline]
fn r_inverse(a: &[f64], n: usize, m: usize, r_inv: &mut [f64]) -> f64 {
    let r = |i: usize, k: usize| a[k * n + i];
    // r_inv[j m + i] = (R⁻¹)_ij: column j of R⁻¹ solves R x = e_j (entries
    // below the diagonal are never read).
    for (j, x) in r_inv.chunks_exact_mut(m).enumerate() {
        x[j] = 1.0 / r(j, j);
        for i in (0..j).rev() {
            let s: f64 = (i + 1..=j).map(|l| r(i, l) * x[l]).sum();
            x[i] = -s / r(i, i);
        }
    }
    let r_norm2: f64 = (0..m)
        .flat_map(|k| (0..=k).map(move |i| (i, k)))
        .map(|(i, k)| r(i, k).powi(2))
        .sum();
    let r_inv_norm2: f64 = (0..m)
        .flat_map(|k| (0..=k).map(move |i| (i, k)))
        .map(|(i, k)| r_inv[k * m + i].powi(2))
        .sum();
    1.0 / (r_norm2 * r_inv_norm2).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// Relative tolerance of the polynomial-exactness tests (issue 4).
    const EXACT_TOL: f64 = 1e-9;

    /// The unrolled basis of every length (1–3 dimensions, degrees 0–3) is
    /// the loop's, bit for bit, and the loop's values are the monomials.
    fn unrolled_basis_is_the_loops<const D: usize>(rng: &mut ChaCha8Rng) {
        for degree in 0..=MAX_DEGREE {
            let m = basis_len(D, degree);
            for _ in 0..50 {
                let x = SVector::<f64, D>::from_fn(|_, _| rng.random_range(-1.5..1.5));
                let (mut a, mut b) = ([f64::NAN; MAX_BASIS_LEN], [f64::NAN; MAX_BASIS_LEN]);
                basis_values::<D>(&x, m, &mut a);
                basis_loop::<D>(&x, m, &mut b);
                for (k, alpha) in multi_indices::<D>(degree).unwrap().iter().enumerate() {
                    assert_eq!(a[k].to_bits(), b[k].to_bits(), "D {D}, m {m}, k {k}");
                    let exact: f64 = (0..D).map(|c| x[c].powi(alpha[c] as i32)).product();
                    assert!(
                        (a[k] - exact).abs() <= 1e-14 * (1.0 + exact.abs()),
                        "D {D}, k {k}"
                    );
                }
                assert!(
                    a[m..].iter().all(|v| v.is_nan()),
                    "D {D}: wrote past m = {m}"
                );
            }
        }
    }

    #[test]
    fn unrolled_basis_values_equal_the_loop_bitwise() {
        let mut rng = ChaCha8Rng::seed_from_u64(29);
        unrolled_basis_is_the_loops::<1>(&mut rng);
        unrolled_basis_is_the_loops::<2>(&mut rng);
        unrolled_basis_is_the_loops::<3>(&mut rng);
    }

    /// Offsets, in units of the spacing Δ, of the lattice points within
    /// `radius` (in units of Δ, relative tolerance 1e−9 so that points exactly
    /// on the circle are kept) of the centre. With `perturb = Some((rng, a))`
    /// every lattice point, the centre included, is first moved by
    /// `U(−a, a)` per coordinate, and offsets are taken from the moved centre.
    fn unit_lattice<const D: usize>(
        radius: f64,
        perturb: Option<(&mut ChaCha8Rng, f64)>,
    ) -> Vec<SVector<f64, D>> {
        let reach = radius.ceil() as i64 + 1;
        let side = (2 * reach + 1) as usize;
        let mut perturb = perturb;
        let mut points = Vec::new();
        let mut centre = SVector::<f64, D>::zeros();
        for index in 0..side.pow(D as u32) {
            let mut rest = index;
            let mut p = SVector::<f64, D>::zeros();
            for a in 0..D {
                p[a] = ((rest % side) as i64 - reach) as f64;
                rest /= side;
            }
            let is_centre = p.iter().all(|&v| v == 0.0);
            if let Some((rng, amp)) = perturb.as_mut() {
                for a in 0..D {
                    p[a] += rng.random_range(-*amp..*amp);
                }
            }
            if is_centre {
                centre = p;
            }
            points.push(p);
        }
        points
            .iter()
            .map(|p| p - centre)
            .filter(|d| d.norm() <= radius * (1.0 + 1e-9))
            .collect()
    }

    /// All multi-indices with `|α| ≤ degree`, enumerated independently of the
    /// module's table.
    fn all_alphas<const D: usize>(degree: usize) -> Vec<[usize; D]> {
        (0..(degree + 1).pow(D as u32))
            .map(|mut i| {
                std::array::from_fn(|_| {
                    let e = i % (degree + 1);
                    i /= degree + 1;
                    e
                })
            })
            .filter(|a: &[usize; D]| a.iter().sum::<usize>() <= degree)
            .collect()
    }

    /// A polynomial in absolute coordinates, `q(r) = Σ a_β r^β`.
    struct Poly<const D: usize> {
        terms: Vec<([usize; D], f64)>,
    }

    impl<const D: usize> Poly<D> {
        fn random(degree: usize, rng: &mut ChaCha8Rng) -> Self {
            let terms = all_alphas::<D>(degree)
                .into_iter()
                .map(|b| (b, rng.random_range(-1.0..1.0)))
                .collect();
            Self { terms }
        }

        /// `∂^α q(r)`.
        fn derivative(&self, alpha: [usize; D], r: &SVector<f64, D>) -> f64 {
            self.terms
                .iter()
                .filter(|(b, _)| (0..D).all(|a| b[a] >= alpha[a]))
                .map(|(b, c)| {
                    (0..D).fold(*c, |acc, a| {
                        let falling: f64 =
                            ((b[a] - alpha[a] + 1)..=b[a]).map(|v| v as f64).product();
                        acc * falling * r[a].powi((b[a] - alpha[a]) as i32)
                    })
                })
                .sum()
        }

        fn eval(&self, r: &SVector<f64, D>) -> f64 {
            self.derivative([0; D], r)
        }
    }

    /// Fits `degree` on `offsets` around `centre` and checks that the data of
    /// a random polynomial of every degree `≤ degree` is reproduced: all
    /// derivatives up to `degree` (tolerance `EXACT_TOL` relative to
    /// `max(|exact|, max|φ| α!/h^{|α|})`, the size round-off in the data gives
    /// a derivative of that order over the length `h`) and the Taylor
    /// reconstruction at the half-offsets.
    fn check_exact<const D: usize>(
        op: &MlsOperator<D>,
        offsets: &[SVector<f64, D>],
        centre: &SVector<f64, D>,
        rng: &mut ChaCha8Rng,
    ) {
        let h = op.h();
        for poly_degree in 0..=op.degree() {
            let poly = Poly::<D>::random(poly_degree, rng);
            let values: Vec<f64> = offsets.iter().map(|d| poly.eval(&(centre + d))).collect();
            let vmax = values.iter().fold(0.0f64, |m, v| m.max(v.abs()));
            for alpha in all_alphas::<D>(op.degree()) {
                let exact = poly.derivative(alpha, centre);
                let got = op.derivative(alpha, &values).unwrap();
                let scale = exact.abs().max(vmax * derivative_factor(alpha, h));
                assert!(
                    (got - exact).abs() <= EXACT_TOL * scale,
                    "D={D} fit degree {} data degree {poly_degree} alpha {alpha:?}: got {got}, \
                     exact {exact} (n = {})",
                    op.degree(),
                    offsets.len()
                );
            }
            let coefficients = op.coefficients(&values).unwrap();
            let centre_value = poly.eval(centre);
            for d in offsets {
                let delta = d * 0.5;
                let got = op
                    .reconstruct(centre_value, &coefficients, &delta, op.degree())
                    .unwrap();
                let exact = poly.eval(&(centre + delta));
                assert!(
                    (got - exact).abs() <= EXACT_TOL * vmax.max(exact.abs()),
                    "D={D} reconstruction of degree {}: got {got}, exact {exact}",
                    op.degree()
                );
            }
        }
    }

    fn centre<const D: usize>() -> SVector<f64, D> {
        SVector::from_fn(|a, _| [0.37, -0.21, 0.13][a])
    }

    #[test]
    fn basis_len_and_order() {
        assert_eq!(basis_len(1, 3), 4);
        assert_eq!(basis_len(2, 1), 3);
        assert_eq!(basis_len(2, 2), 6);
        assert_eq!(basis_len(2, 3), 10);
        assert_eq!(basis_len(3, 2), 10);
        assert_eq!(basis_len(3, 3), 20);
        assert_eq!(basis_len(3, 0), 1);
        assert_eq!(basis_len(usize::MAX, 3), usize::MAX);
        // The hot-path table agrees with C(dim + degree, degree) beyond it.
        for dim in 0..=3usize {
            for degree in 0..=3usize {
                let binom = (1..=degree).fold(1usize, |acc, k| acc * (dim + k) / k);
                assert_eq!(basis_len(dim, degree), binom, "dim {dim}, degree {degree}");
            }
        }
        assert_eq!(basis_len(4, 2), 15);
        assert_eq!(basis_len(2, 4), 15);
        assert_eq!(
            multi_indices::<2>(2).unwrap(),
            vec![[0, 0], [1, 0], [0, 1], [2, 0], [1, 1], [0, 2]]
        );
        assert_eq!(
            multi_indices::<2>(3).unwrap()[6..],
            [[3, 0], [2, 1], [1, 2], [0, 3]]
        );
        assert_eq!(
            multi_indices::<3>(2).unwrap()[4..],
            [
                [2, 0, 0],
                [1, 1, 0],
                [1, 0, 1],
                [0, 2, 0],
                [0, 1, 1],
                [0, 0, 2]
            ]
        );
        assert_eq!(
            multi_indices::<3>(3).unwrap()[10..],
            [
                [3, 0, 0],
                [2, 1, 0],
                [2, 0, 1],
                [1, 2, 0],
                [1, 1, 1],
                [1, 0, 2],
                [0, 3, 0],
                [0, 2, 1],
                [0, 1, 2],
                [0, 0, 3]
            ]
        );
        assert_eq!(multi_indices::<1>(3).unwrap(), vec![[0], [1], [2], [3]]);
        fn round_trip<const D: usize>() {
            for degree in 0..=MAX_DEGREE {
                let list = multi_indices::<D>(degree).unwrap();
                assert_eq!(list.len(), basis_len(D, degree));
                let mut sorted = all_alphas::<D>(degree);
                sorted.sort();
                let mut got = list.clone();
                got.sort();
                assert_eq!(got, sorted, "D={D} degree {degree}: not all monomials");
                for (k, alpha) in list.iter().enumerate() {
                    assert_eq!(basis_index(*alpha), Some(k));
                }
                let orders: Vec<usize> = list.iter().map(|a| a.iter().sum()).collect();
                assert!(orders.windows(2).all(|w| w[0] <= w[1]));
            }
        }
        round_trip::<1>();
        round_trip::<2>();
        round_trip::<3>();
        assert_eq!(basis_index([4, 0]), None);
        assert_eq!(basis_index([0, 0, 0, 1]), None);
        assert!((derivative_factor([2, 1], 0.5) - 16.0).abs() < 1e-14);
    }

    /// `MlsSettings::truncation`: with the weight truncated at the stencil
    /// radius `t h`, a point entering the stencil at its edge changes the fit
    /// continuously (by O(ε) at a distance ε inside the edge); with the
    /// paper's `d_m = 2 max_j |δ_j|` it changes the fit by a finite amount.
    /// Polynomials of the fit's degree stay exact either way.
    #[test]
    fn a_point_at_the_truncated_stencils_edge_weighs_nothing() {
        let h = 2.0;
        let t = 1.5;
        // 2D lattice points (spacing 1) strictly inside t h = 3, plus one at
        // distance t h (1 − ε) along a direction that is no lattice line.
        let inner: Vec<SVector<f64, 2>> = unit_lattice::<2>(2.9, None);
        let dir = SVector::<f64, 2>::new(0.6, 0.8);
        let data = |d: &SVector<f64, 2>| (0.7 * d[0]).sin() + (0.4 * d[1]).exp() + d[0] * d[1];
        let coefs = |offs: &[SVector<f64, 2>], truncation: f64| {
            let settings = MlsSettings {
                truncation,
                ..MlsSettings::default()
            };
            let op = fit(offs, h, 3, &settings).unwrap();
            let vals: Vec<f64> = offs.iter().map(data).collect();
            op.coefficients(&vals).unwrap()
        };
        let gap = |truncation: f64, eps: f64| {
            let mut with = inner.clone();
            with.push(dir * (t * h * (1.0 - eps)));
            let (a, b) = (coefs(&inner, truncation), coefs(&with, truncation));
            a.iter()
                .zip(&b)
                .map(|(x, y)| (x - y).abs())
                .fold(0.0, f64::max)
        };
        let (g3, g6) = (gap(t, 1e-3), gap(t, 1e-6));
        assert!(g6 < 1e-5, "truncated at the edge: the fit moved by {g6}");
        assert!(
            g3 > 10.0 * g6,
            "the change should shrink with ε: {g3} vs {g6}"
        );
        let paper = gap(0.0, 1e-6);
        assert!(
            paper > 1e-3,
            "eq. 14's truncation should weigh the new point: {paper}"
        );
        // Exactness on a cubic with the truncated weight.
        let cubic = |d: &SVector<f64, 2>| 1.0 + d[0] - 2.0 * d[1] + d[0] * d[0] * d[1];
        let settings = MlsSettings {
            truncation: t,
            ..MlsSettings::default()
        };
        let op = fit(&inner, h, 3, &settings).unwrap();
        let vals: Vec<f64> = inner.iter().map(cubic).collect();
        let c = op.coefficients(&vals).unwrap();
        assert!((c[0] - 1.0).abs() < 1e-12, "value {}", c[0]);
        // A widened stencil (a point beyond t h) falls back to 2 max |δ|.
        let far = [SVector::<f64, 2>::zeros(), SVector::<f64, 2>::new(4.0, 0.0)];
        assert_eq!(
            truncation_distance(&settings, h, far.iter().map(|d| d.norm_squared())),
            8.0
        );
        assert_eq!(
            truncation_distance(&settings, h, inner.iter().map(|d| d.norm_squared())),
            3.0 * (1.0 + STENCIL_EDGE_TOL)
        );
        // Lattice points exactly on the edge (3Δ = t h) keep the truncation
        // at the edge, and weigh next to nothing.
        let on_edge: Vec<SVector<f64, 2>> = unit_lattice::<2>(3.0, None);
        assert!(on_edge.iter().any(|d| d.norm() == 3.0));
        let dm = truncation_distance(&settings, h, on_edge.iter().map(|d| d.norm_squared()));
        assert_eq!(dm, 3.0 * (1.0 + STENCIL_EDGE_TOL));
        let w = mls_weight(3.0, dm, 1.0);
        assert!(w > 0.0 && w < 1e-8, "weight at the edge {w}");
        let bad = MlsSettings {
            truncation: 2.5,
            ..MlsSettings::default()
        };
        assert!(bad.validate().is_err());
    }

    #[test]
    fn lattice_stencil_includes_points_at_distance_h() {
        // h = 2Δ: radius 2 in units of Δ.
        assert_eq!(unit_lattice::<1>(2.0, None).len(), 5);
        let s2 = unit_lattice::<2>(2.0, None);
        assert_eq!(s2.len(), 13);
        assert_eq!(
            s2.iter().filter(|d| (d.norm() - 2.0).abs() < 1e-12).count(),
            4
        );
        assert_eq!(unit_lattice::<3>(2.0, None).len(), 33);
    }

    #[test]
    fn weight_eq14() {
        let direct = |d: f64, d_m: f64, s: f64| {
            let c = d_m / s;
            ((-(d / c).powi(2)).exp() - (-(d_m / c).powi(2)).exp())
                / (1.0 - (-(d_m / c).powi(2)).exp())
        };
        for s in [0.5, 1.0, 3.0] {
            for d in [0.0, 0.3, 1.0, 1.7] {
                let (got, want) = (mls_weight(d, 2.0, s), direct(d, 2.0, s));
                assert!((got - want).abs() <= 1e-14, "s={s} d={d}: {got} vs {want}");
            }
        }
        assert_eq!(mls_weight(0.0, 2.0, 1.0), 1.0);
        assert_eq!(mls_weight(2.0, 2.0, 1.0), 0.0);
        assert_eq!(mls_weight(3.0, 2.0, 1.0), 0.0);
        assert_eq!(mls_weight(0.0, 0.0, 1.0), 1.0);
        // s_x → 0 limit 1 − (d/d_m)², where the formula as written cancels.
        for d in [0.2, 0.5, 1.0] {
            let got = mls_weight(d, 2.0, 1e-4);
            assert!(
                (got - (1.0 - (d / 2.0).powi(2))).abs() < 1e-7,
                "d={d}: {got}"
            );
        }
        let w: Vec<f64> = (0..=10)
            .map(|i| mls_weight(0.1 * i as f64, 2.0, 1.0))
            .collect();
        assert!(w.windows(2).all(|p| p[1] < p[0]));
    }

    #[test]
    fn polynomial_exactness_on_lattice() {
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let (dx, s) = (0.1, MlsSettings::default());
        let h = 2.0 * dx;
        fn run<const D: usize>(dx: f64, h: f64, s: &MlsSettings, rng: &mut ChaCha8Rng) {
            let offsets: Vec<_> = unit_lattice::<D>(h / dx, None)
                .iter()
                .map(|d| d * dx)
                .collect();
            for degree in 0..=MAX_DEGREE {
                let op = fit(&offsets, h, degree, s).unwrap();
                assert!(
                    op.rcond() >= 2e-2,
                    "D={D} degree {degree}: rcond {}",
                    op.rcond()
                );
                check_exact(&op, &offsets, &centre::<D>(), rng);
            }
        }
        run::<1>(dx, h, &s, &mut rng);
        run::<2>(dx, h, &s, &mut rng);
        run::<3>(dx, h, &s, &mut rng);
    }

    #[test]
    fn polynomial_exactness_on_perturbed_lattice() {
        // Radius h for degrees ≤ 2; the cubic needs 1.25h in 1D and 2D (at
        // radius h a perturbed stencil can have n < m, or a nearly
        // interpolating, badly conditioned one — see the capped test below).
        let mut rng = ChaCha8Rng::seed_from_u64(2);
        let (dx, s) = (0.05, MlsSettings::default());
        let h = 2.0 * dx;
        fn run<const D: usize>(
            dx: f64,
            h: f64,
            s: &MlsSettings,
            rng: &mut ChaCha8Rng,
            draws: usize,
        ) {
            for _ in 0..draws {
                for degree in 0..=MAX_DEGREE {
                    let radius = if degree == 3 && D < 3 { 1.25 * h } else { h };
                    let offsets: Vec<_> = unit_lattice::<D>(radius / dx, Some((&mut *rng, 0.25)))
                        .iter()
                        .map(|d| d * dx)
                        .collect();
                    let op = fit(&offsets, h, degree, s).unwrap_or_else(|e| {
                        panic!("D={D} degree {degree} n={}: {e}", offsets.len())
                    });
                    check_exact(&op, &offsets, &centre::<D>(), rng);
                }
            }
        }
        run::<1>(dx, h, &s, &mut rng, 40);
        run::<2>(dx, h, &s, &mut rng, 40);
        run::<3>(dx, h, &s, &mut rng, 3);
    }

    #[test]
    fn capped_fits_on_perturbed_radius_h_stencils_are_exact() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let (dx, s) = (0.05, MlsSettings::default());
        let h = 2.0 * dx;
        let mut achieved = [0usize; 4];
        for _ in 0..500 {
            let offsets: Vec<_> = unit_lattice::<2>(2.0, Some((&mut rng, 0.25)))
                .iter()
                .map(|d| d * dx)
                .collect();
            let result = fit_capped(&offsets, h, 3, &s).unwrap();
            assert_eq!(result.requested, 3);
            assert_eq!(result.achieved, result.operator.degree());
            assert_eq!(result.failure.is_some(), result.achieved < 3);
            if let Some(e) = &result.failure {
                assert!(e.is_degenerate());
            }
            achieved[result.achieved] += 1;
            check_exact(&result.operator, &offsets, &centre::<2>(), &mut rng);
        }
        // The degree-2 fit never fails on these stencils; the cubic does,
        // sometimes (about 2 % in a 20000-draw study).
        assert_eq!(achieved[0] + achieved[1], 0);
        assert!(achieved[2] > 0 && achieved[2] < 50, "{achieved:?}");
    }

    /// Smooth test function `f(r) = Im exp((g + i k)·r + 0.4 i)`
    /// `= e^{g·r} sin(k·r + 0.4)`, whose derivatives are
    /// `∂^α f = Im (Π_a (g_a + i k_a)^{α_a}) exp(…)`.
    fn smooth<const D: usize>(alpha: [usize; D], r: &SVector<f64, D>) -> f64 {
        let (g, k) = ([0.6, -0.3, 0.2], [1.1, 0.9, -0.7]);
        let mul = |(a, b): (f64, f64), (c, d): (f64, f64)| (a * c - b * d, a * d + b * c);
        let phase = (0..D).fold(0.4, |acc, a| acc + k[a] * r[a]);
        let modulus = (0..D).fold(0.0, |acc, a| acc + g[a] * r[a]).exp();
        let mut z = (modulus * phase.cos(), modulus * phase.sin());
        for a in 0..D {
            for _ in 0..alpha[a] {
                z = mul(z, (g[a], k[a]));
            }
        }
        z.1
    }

    /// Observed convergence rates, per derivative order `q = 1..=degree`
    /// (error = max over `|α| = q`), between successive spacings `levels`, on
    /// self-similar stencils (the unit stencil is drawn once and scaled by Δ,
    /// so the error constant is the same at every level and the rate is the
    /// asymptotic one). `h = 2Δ`.
    fn derivative_rates<const D: usize>(
        degree: usize,
        unit: &[SVector<f64, D>],
        levels: &[f64],
    ) -> Vec<Vec<f64>> {
        let c = centre::<D>();
        let errors: Vec<Vec<f64>> = levels
            .iter()
            .map(|&dx| {
                let offsets: Vec<_> = unit.iter().map(|d| d * dx).collect();
                let op = fit(&offsets, 2.0 * dx, degree, &MlsSettings::default()).unwrap();
                let values: Vec<f64> = offsets.iter().map(|d| smooth([0; D], &(c + d))).collect();
                (1..=degree)
                    .map(|q| {
                        all_alphas::<D>(degree)
                            .into_iter()
                            .filter(|a| a.iter().sum::<usize>() == q)
                            .map(|a| (op.derivative(a, &values).unwrap() - smooth(a, &c)).abs())
                            .fold(0.0, f64::max)
                    })
                    .collect()
            })
            .collect();
        (0..degree)
            .map(|q| {
                errors
                    .windows(2)
                    .map(|e| (e[0][q] / e[1][q]).log2())
                    .collect()
            })
            .collect()
    }

    /// Expected asymptotic rate of the order-`q` derivative of a degree-`d`
    /// fit: `d + 1 − q` in general; on a centrally symmetric stencil the
    /// degree-`d+1` Taylor term only pollutes coefficients of its own parity,
    /// so derivatives of the other parity gain one order.
    fn expected_rate(degree: usize, q: usize, symmetric: bool) -> f64 {
        let gain = usize::from(symmetric && (degree + 1 - q) % 2 == 1);
        (degree + 1 - q + gain) as f64
    }

    #[test]
    fn derivative_error_converges_at_the_expected_rate() {
        let levels = [0.08, 0.04, 0.02, 0.01, 0.005];
        let mut rng = ChaCha8Rng::seed_from_u64(4);
        let check = |label: &str, rates: Vec<Vec<f64>>, degree: usize, symmetric: bool| {
            for (q, r) in rates.iter().enumerate() {
                let want = expected_rate(degree, q + 1, symmetric);
                let last = r[r.len() - 1];
                assert!(
                    (last - want).abs() <= 0.1,
                    "{label} degree {degree} derivative order {}: rates {r:?}, expected {want}",
                    q + 1
                );
            }
        };
        for degree in 1..=MAX_DEGREE {
            // Cubic fits on perturbed stencils use radius 1.25h (see the
            // exactness test).
            let radius = if degree == 3 { 2.5 } else { 2.0 };
            let l2 = unit_lattice::<2>(2.0, None);
            check(
                "2D lattice",
                derivative_rates(degree, &l2, &levels),
                degree,
                true,
            );
            let p2 = unit_lattice::<2>(radius, Some((&mut rng, 0.25)));
            check(
                "2D perturbed",
                derivative_rates(degree, &p2, &levels),
                degree,
                false,
            );
            let l1 = unit_lattice::<1>(2.0, None);
            check(
                "1D lattice",
                derivative_rates(degree, &l1, &levels),
                degree,
                true,
            );
            let p1 = unit_lattice::<1>(radius, Some((&mut rng, 0.25)));
            check(
                "1D perturbed",
                derivative_rates(degree, &p1, &levels),
                degree,
                false,
            );
        }
    }

    /// Values of a random polynomial of degree `degree` at the stencil points.
    fn poly_values<const D: usize>(
        degree: usize,
        offsets: &[SVector<f64, D>],
        rng: &mut ChaCha8Rng,
    ) -> Vec<f64> {
        let poly = Poly::<D>::random(degree, rng);
        offsets
            .iter()
            .map(|d| poly.eval(&(centre::<D>() + d)))
            .collect()
    }

    #[test]
    fn collinear_points_are_capped_not_garbage() {
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let s = MlsSettings::default();
        let dir = SVector::<f64, 2>::new(0.6, 0.8);
        let line: Vec<_> = (-6..=6).map(|t| dir * (0.05 * t as f64)).collect();
        assert!(matches!(
            fit(&line, 0.1, 1, &s),
            Err(MlsError::IllConditioned { degree: 1, .. })
        ));
        let capped = fit_capped(&line, 0.1, 3, &s).unwrap();
        assert_eq!(capped.achieved, 0);
        assert!(matches!(
            capped.failure,
            Some(MlsError::IllConditioned { degree: 3, .. })
        ));
        check_exact(&capped.operator, &line, &centre::<2>(), &mut rng);
        // Nearly collinear: a transverse scatter of 1e−9 of the spacing.
        let nearly: Vec<_> = line
            .iter()
            .map(|p| p + SVector::<f64, 2>::new(-0.8, 0.6) * rng.random_range(-5e-11..5e-11))
            .collect();
        let capped = fit_capped(&nearly, 0.1, 3, &s).unwrap();
        assert_eq!(capped.achieved, 0, "{:?}", capped.failure);
        // Coplanar points in 3D: no linear fit.
        let plane: Vec<SVector<f64, 3>> = unit_lattice::<2>(2.0, None)
            .iter()
            .map(|d| SVector::<f64, 3>::new(d[0], d[1], d[0] - d[1]) * 0.05)
            .collect();
        assert_eq!(fit_capped(&plane, 0.1, 3, &s).unwrap().achieved, 0);
    }

    #[test]
    fn points_on_the_axes_cap_the_quadratic() {
        // A cross of points on the x and y axes: x y vanishes on all of them.
        let mut rng = ChaCha8Rng::seed_from_u64(6);
        let mut cross = vec![SVector::<f64, 2>::zeros()];
        for t in [-3.0, -2.0, -1.0, 1.0, 2.0, 3.0] {
            cross.push(SVector::<f64, 2>::new(0.05 * t, 0.0));
            cross.push(SVector::<f64, 2>::new(0.0, 0.05 * t));
        }
        match fit(&cross, 0.1, 2, &MlsSettings::default()) {
            Err(MlsError::IllConditioned { rcond, .. }) => assert_eq!(rcond, 0.0),
            other => panic!("expected an ill-conditioned quadratic fit, got {other:?}"),
        }
        let capped = fit_capped(&cross, 0.1, 3, &MlsSettings::default()).unwrap();
        assert_eq!(capped.achieved, 1);
        check_exact(&capped.operator, &cross, &centre::<2>(), &mut rng);
    }

    #[test]
    fn too_few_points_are_capped() {
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let s = MlsSettings::default();
        let four = [
            SVector::<f64, 2>::zeros(),
            SVector::<f64, 2>::new(0.1, 0.0),
            SVector::<f64, 2>::new(-0.04, 0.09),
            SVector::<f64, 2>::new(-0.05, -0.08),
        ];
        assert_eq!(
            fit(&four, 0.1, 2, &s),
            Err(MlsError::TooFewPoints {
                degree: 2,
                points: 4,
                required: 6
            })
        );
        let capped = fit_capped(&four, 0.1, 3, &s).unwrap();
        assert_eq!(capped.achieved, 1);
        assert!(matches!(
            capped.failure,
            Some(MlsError::TooFewPoints { degree: 3, .. })
        ));
        check_exact(&capped.operator, &four, &centre::<2>(), &mut rng);

        // The particle alone, or with neighbours all at its own position.
        for alone in [vec![SVector::<f64, 2>::zeros()], vec![SVector::zeros(); 12]] {
            let capped = fit_capped(&alone, 0.1, 3, &s).unwrap();
            assert_eq!(capped.achieved, 0);
            let values = vec![2.5; alone.len()];
            assert!((capped.operator.derivative([0, 0], &values).unwrap() - 2.5).abs() < 1e-14);
        }
        assert!(matches!(
            fit(&[SVector::<f64, 2>::zeros(); 12], 0.1, 1, &s),
            Err(MlsError::IllConditioned { rcond: 0.0, .. })
        ));
        // 1D: three points do not determine a cubic.
        let three = [
            SVector::<f64, 1>::new(-0.1),
            SVector::<f64, 1>::new(0.0),
            SVector::<f64, 1>::new(0.12),
        ];
        let capped = fit_capped(&three, 0.1, 3, &s).unwrap();
        assert_eq!(capped.achieved, 2);
        let values = poly_values(2, &three, &mut rng);
        assert_eq!(capped.operator.coefficients(&values).unwrap().len(), 3);
    }

    #[test]
    fn invalid_settings_and_arguments_are_errors() {
        let name = |e: MlsError| match e {
            MlsError::InvalidArgument { name, .. } => name,
            other => panic!("expected InvalidArgument, got {other:?}"),
        };
        assert!(MlsSettings::default().validate().is_ok());
        for shape in [0.0, -1.0, 10.5, f64::NAN, f64::INFINITY] {
            let s = MlsSettings {
                shape,
                ..MlsSettings::default()
            };
            assert_eq!(name(s.validate().unwrap_err()), "MlsSettings::shape");
        }
        for rcond_min in [0.0, -1e-3, 1.0, 2.0, f64::NAN] {
            let s = MlsSettings {
                rcond_min,
                ..MlsSettings::default()
            };
            assert_eq!(name(s.validate().unwrap_err()), "MlsSettings::rcond_min");
            let offsets = unit_lattice::<2>(2.0, None);
            assert_eq!(
                name(fit(&offsets, 2.0, 1, &s).unwrap_err()),
                "MlsSettings::rcond_min"
            );
            assert_eq!(
                name(fit_capped(&offsets, 2.0, 1, &s).unwrap_err()),
                "MlsSettings::rcond_min"
            );
        }
        let s = MlsSettings::default();
        let offsets = unit_lattice::<2>(2.0, None);
        for h in [0.0, -1.0, f64::NAN, f64::INFINITY] {
            assert_eq!(name(fit(&offsets, h, 1, &s).unwrap_err()), "h");
            assert_eq!(name(fit_capped(&offsets, h, 1, &s).unwrap_err()), "h");
        }
        assert_eq!(name(fit(&offsets, 1e-300, 3, &s).unwrap_err()), "h");
        assert_eq!(name(fit(&offsets, 2.0, 4, &s).unwrap_err()), "degree");
        assert_eq!(
            name(fit_capped(&offsets, 2.0, 4, &s).unwrap_err()),
            "max_degree"
        );
        assert_eq!(name(fit::<2>(&[], 2.0, 0, &s).unwrap_err()), "offsets");
        let mut bad = offsets.clone();
        bad[3][1] = f64::NAN;
        assert_eq!(name(fit(&bad, 2.0, 1, &s).unwrap_err()), "offsets");
        assert_eq!(
            name(fit(&[SVector::<f64, 4>::zeros()], 2.0, 0, &s).unwrap_err()),
            "D"
        );
        assert_eq!(name(multi_indices::<0>(1).unwrap_err()), "D");
        assert_eq!(name(multi_indices::<2>(5).unwrap_err()), "degree");
        assert_eq!(
            name(taylor_weights(&SVector::<f64, 2>::new(f64::NAN, 0.0), 1.0, 1).unwrap_err()),
            "delta"
        );

        let op = fit(&offsets, 2.0, 2, &s).unwrap();
        let values = vec![1.0; op.n()];
        assert_eq!(name(op.coefficients(&values[1..]).unwrap_err()), "values");
        assert_eq!(name(op.coefficient(6, &values).unwrap_err()), "k");
        assert_eq!(name(op.derivative([3, 0], &values).unwrap_err()), "alpha");
        assert_eq!(
            name(op.coefficients_into(&values, &mut [0.0; 5]).unwrap_err()),
            "out"
        );
        let c = op.coefficients(&values).unwrap();
        let delta = SVector::<f64, 2>::new(0.5, 0.0);
        assert_eq!(
            name(op.reconstruct(1.0, &c, &delta, 3).unwrap_err()),
            "degree"
        );
        assert_eq!(
            name(op.reconstruct(1.0, &c[..3], &delta, 2).unwrap_err()),
            "coefficients"
        );
        let op0 = fit(&offsets, 2.0, 0, &s).unwrap();
        assert_eq!(name(op0.gradient(&values).unwrap_err()), "values");
        let msg = fit(&offsets, f64::NAN, 1, &s).unwrap_err().to_string();
        assert!(msg.contains("`h`") && msg.contains("> 0"), "{msg}");
    }

    #[test]
    fn operator_depends_only_on_scaled_geometry() {
        let mut rng = ChaCha8Rng::seed_from_u64(8);
        let s = MlsSettings::default();
        let unit = unit_lattice::<2>(2.5, Some((&mut rng, 0.25)));
        let reference = fit(&unit, 2.0, 3, &s).unwrap();
        for scale in [1e-4, 3.0, 1e4] {
            let scaled: Vec<_> = unit.iter().map(|d| d * scale).collect();
            let op = fit(&scaled, 2.0 * scale, 3, &s).unwrap();
            for (a, b) in op.weights().iter().zip(reference.weights()) {
                assert!(
                    (a - b).abs() <= 1e-12 * (1.0 + b.abs()),
                    "scale {scale}: {a} vs {b}"
                );
            }
        }
        // Permuting the stencil permutes the operator's columns.
        let n = unit.len();
        let perm: Vec<usize> = (0..n).rev().collect();
        let permuted: Vec<_> = perm.iter().map(|&j| unit[j]).collect();
        let op = fit(&permuted, 2.0, 3, &s).unwrap();
        for k in 0..op.m() {
            for (jp, &j) in perm.iter().enumerate() {
                let (a, b) = (op.row(k).unwrap()[jp], reference.row(k).unwrap()[j]);
                assert!((a - b).abs() <= 1e-12 * (1.0 + b.abs()));
            }
        }
        assert_eq!(op.row(op.m()), None);
        // Constants are reproduced: Σ_j L_0j = 1, Σ_j L_kj = 0 for k ≥ 1.
        for k in 0..op.m() {
            let sum: f64 = op.row(k).unwrap().iter().sum();
            assert!(
                (sum - f64::from(u8::from(k == 0))).abs() < 1e-12,
                "row {k}: {sum}"
            );
        }
    }

    #[test]
    fn generic_values_match_scalar_values() {
        let mut rng = ChaCha8Rng::seed_from_u64(9);
        let offsets: Vec<_> = unit_lattice::<2>(2.5, Some((&mut rng, 0.25)))
            .iter()
            .map(|d| d * 0.1)
            .collect();
        let op = fit(&offsets, 0.2, 3, &MlsSettings::default()).unwrap();
        let states: Vec<SVector<f64, 4>> = (0..op.n())
            .map(|_| SVector::from_fn(|_, _| rng.random_range(-1.0..1.0)))
            .collect();
        let vector_coefficients = op.coefficients(&states).unwrap();
        let mut stack = [SVector::<f64, 4>::zeros(); MAX_BASIS_LEN];
        op.coefficients_into(&states, &mut stack).unwrap();
        let delta = offsets[1] * 0.5;
        let vector_face = op
            .reconstruct(states[0], &vector_coefficients, &delta, 2)
            .unwrap();
        for component in 0..4 {
            let scalars: Vec<f64> = states.iter().map(|u| u[component]).collect();
            let c = op.coefficients(&scalars).unwrap();
            for k in 0..op.m() {
                assert_eq!(vector_coefficients[k][component], c[k]);
                assert_eq!(stack[k][component], c[k]);
                assert_eq!(op.coefficient(k, &scalars).unwrap(), c[k]);
            }
            let face = op.reconstruct(scalars[0], &c, &delta, 2).unwrap();
            assert_eq!(vector_face[component], face);
            let g = op.gradient(&scalars).unwrap();
            let dy = op.derivative([0, 1], &scalars).unwrap();
            assert!((g[1] - dy).abs() <= 1e-14 * dy.abs());
        }
    }

    #[test]
    fn rcond_matches_the_singular_values_and_sets_the_threshold() {
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        for draw in 0..20 {
            let offsets = unit_lattice::<2>(2.0, Some((&mut rng, 0.25)));
            let Ok(op) = fit(&offsets, 2.0, 3, &MlsSettings::default()) else {
                continue;
            };
            // Independent: SVD of the column-equilibrated √W P.
            let d_m = 2.0 * offsets.iter().map(|d| d.norm()).fold(0.0, f64::max);
            let alphas = multi_indices::<2>(3).unwrap();
            let mut a = nalgebra::DMatrix::from_fn(offsets.len(), alphas.len(), |j, k| {
                let x = offsets[j] / 2.0;
                mls_weight(offsets[j].norm(), d_m, 1.0).sqrt()
                    * x[0].powi(alphas[k][0] as i32)
                    * x[1].powi(alphas[k][1] as i32)
            });
            for mut col in a.column_iter_mut() {
                let norm = col.norm();
                col /= norm;
            }
            let sv = a.singular_values();
            let rcond2 = sv.min() / sv.max();
            let m = alphas.len() as f64;
            assert!(
                op.rcond() <= rcond2 * (1.0 + 1e-10) && op.rcond() >= rcond2 / m,
                "draw {draw}: rcond {} vs 2-norm {rcond2}",
                op.rcond()
            );
            // The fit is rejected exactly when rcond < rcond_min.
            for (factor, accepted) in [(0.99, true), (1.01, false)] {
                let s = MlsSettings {
                    rcond_min: op.rcond() * factor,
                    ..MlsSettings::default()
                };
                match fit(&offsets, 2.0, 3, &s) {
                    Ok(_) => assert!(accepted),
                    Err(MlsError::IllConditioned { rcond, .. }) => {
                        assert!(!accepted);
                        assert!(rcond <= op.rcond() * 1.01);
                    }
                    Err(e) => panic!("{e}"),
                }
            }
        }
    }

    #[test]
    fn taylor_weights_are_the_scaled_monomials_without_the_constant() {
        let delta = SVector::<f64, 3>::new(0.03, -0.05, 0.02);
        let h = 0.1;
        for degree in 0..=MAX_DEGREE {
            let t = taylor_weights(&delta, h, degree).unwrap();
            let list = multi_indices::<3>(degree).unwrap();
            assert_eq!(t[0], 0.0);
            for (k, alpha) in list.iter().enumerate().skip(1) {
                let want: f64 = (0..3)
                    .map(|a| (delta[a] / h).powi(alpha[a] as i32))
                    .product();
                assert!((t[k] - want).abs() < 1e-15, "degree {degree} k {k}");
            }
            assert!(t[list.len()..].iter().all(|&v| v == 0.0));
        }
        // A lower face degree truncates a higher-degree fit.
        let mut rng = ChaCha8Rng::seed_from_u64(10);
        let offsets: Vec<_> = unit_lattice::<2>(2.0, None)
            .iter()
            .map(|d| d * 0.1)
            .collect();
        let op = fit(&offsets, 0.2, 3, &MlsSettings::default()).unwrap();
        let values = poly_values(3, &offsets, &mut rng);
        let c = op.coefficients(&values).unwrap();
        let d2 = SVector::<f64, 2>::new(0.05, 0.0);
        let t = taylor_weights(&d2, 0.2, 1).unwrap();
        let want = values[0] + c[1] * t[1] + c[2] * t[2];
        assert!((op.reconstruct(values[0], &c, &d2, 1).unwrap() - want).abs() < 1e-15);
    }
}
