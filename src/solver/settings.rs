//! The scheme's settings, written once: the `scheme` table of a scene
//! deserialises straight into [`SchemeParams`], which both schemes read
//! (SPH-ALE / SPH-MOOD-MLS and the AV-SPH comparison), with each default and
//! range stated here and checked by [`SchemeParams::validate`]. The MOOD
//! detector chain and its options are defined in their own room,
//! [`crate::solver::mood::detectors`]; `docs/scenes.md` documents every field.
//!
//! Adding a setting: a field here (with its doc comment, default and range
//! check) and its line in `docs/scenes.md`; the scene format, `--set`
//! overrides and the solver all read this one type.

use crate::solver::divergence::Divergence;
use crate::solver::flux::FluxKind;
use crate::solver::mls::MlsSettings;
use crate::solver::mls_shape::MlsDerivatives;
use crate::solver::mood::detectors::{Detector, DetectorChain, DmpVar, MoodLoop, RegionFrame};
use serde::{Deserialize, Serialize};

/// Which scheme a scene runs (`scheme.name`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum SchemeName {
    /// SPH-ALE (degree 0: Vila's base scheme; degree ≥ 1: SPH-MOOD-MLS).
    #[default]
    SphAle,
    /// Classical SPH with Monaghan's artificial viscosity.
    AvSph,
}

/// A named SPH-MOOD-MLS configuration (`scheme.preset`, issue 15): which MOOD
/// detector settings a run uses on top of the fields given.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum Preset {
    /// The paper's chain as configured by the other fields (default: PAD →
    /// region → DMP on `ρ` → plateau, paper Fig. 3 and eq. 16). Reproduces the
    /// paper's studies.
    #[default]
    Paper,
    /// The robust chain: the DMP detector bounds [`ROBUST_DMP_VARS`] as well as
    /// the variables of `dmp_vars`, and the shock sensor (`Detector::Shock`,
    /// relative jump `shock_jump`) runs first in the chain, sending particles at
    /// a compressive pressure jump to degree 0 (docs/studies.md, § the presets,
    /// for why and what it costs); and where `divergence` is left at its
    /// default (`midpoint`), the pair sums use
    /// [`Divergence::RichardsonNormalised`] (the renormalised kernel gradient,
    /// [`crate::solver::divergence::normalise`]), without which a Lagrangian
    /// run on disordered particles can tear apart at a rarefaction
    /// (docs/studies.md, § Sod on disordered particles) — on fixed particles
    /// in 2D and 3D [`Divergence::RichardsonMoments`], which keeps the
    /// lattice's orders on disordered ones
    /// ([`SchemeParams::effective_divergence`]); and the thresholds of
    /// issue 26 left absent take the robust values
    /// ([`SchemeParams::effective_tuning`]): the DMP relaxed where rotation
    /// dominates, the shock sensor gated to compression-dominated particles,
    /// a relative plateau (docs/studies.md, § MOOD on smooth flow). Needs
    /// `dmp` in the detector chain.
    Robust,
}

impl Preset {
    /// True for the default (kept out of serialised scenes).
    pub fn is_default(&self) -> bool {
        *self == Preset::default()
    }
}

/// Variables the `robust` preset adds to the DMP detector.
pub const ROBUST_DMP_VARS: [DmpVar; 2] = [DmpVar::Rho, DmpVar::P];

/// Default relative pressure jump of the shock sensor (`scheme.shock_jump`).
pub const SHOCK_JUMP: f64 = 0.1;

/// The `robust` preset's relative DMP relaxation ε_r (`scheme.dmp_relax`; issue 26).
pub const ROBUST_DMP_RELAX: f64 = 1.0;
/// The `robust` preset's DMP relaxation floor ε_a (`scheme.dmp_floor`; issue 26).
pub const ROBUST_DMP_FLOOR: f64 = 1e-2;
/// The `robust` preset's compression gate θ_c of the shock sensor (`scheme.shock_ducros`; issue 26).
pub const ROBUST_SHOCK_DUCROS: f64 = 0.95;
/// The `robust` preset's rotation gate φ_c of the relaxation (`scheme.relax_rotation`; issue 26).
pub const ROBUST_RELAX_ROTATION: f64 = 0.05;
/// The `robust` preset's relative plateau threshold ε_R (`scheme.plateau_rel`; issue 26).
pub const ROBUST_PLATEAU_REL: f64 = 1e-5;

/// The MOOD thresholds of issue 26 as a run uses them: each setting, or its
/// preset's value when absent ([`SchemeParams::effective_tuning`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MoodTuning {
    /// Relative DMP relaxation ε_r (`scheme.dmp_relax`).
    pub dmp_relax: f64,
    /// DMP relaxation floor ε_a (`scheme.dmp_floor`).
    pub dmp_floor: f64,
    /// Relative plateau threshold ε_R (`scheme.plateau_rel`).
    pub plateau_rel: f64,
    /// Compression gate θ_c of the shock sensor (`scheme.shock_ducros`).
    pub shock_ducros: f64,
    /// Rotation gate φ_c of the relaxation (`scheme.relax_rotation`).
    pub relax_rotation: f64,
}

/// What a particle falls back to when MOOD rejects its lowest polynomial
/// degree above 0 (`scheme.fallback`; not in the paper; issue 26, item 3).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Fallback {
    /// The paper's cascade: straight to degree 0, Vila's first-order scheme
    /// (the parachute, paper §3.2).
    Parachute,
    /// A slope-limited linear level between degree 1 and the parachute: the
    /// degree-1 MLS slopes taken to the primitive variables `(ρ, u, p)` (by
    /// the chain rule when the reconstruction is conservative) and scaled per
    /// variable by the limiter of Barth & Jespersen (AIAA 89-0366, 1989), so
    /// that every face value of the particle lies within the range of its own
    /// and its pair neighbours' values ([`crate::solver::sph_ale`], `limiter`);
    /// such a face keeps the Richardson term of `divergence` at degree 1. A particle the
    /// DMP or PAD rejects when its next degree of the cascade would be 0 goes
    /// to this level
    /// (checked by PAD only; failing, to degree 0); one the shock sensor or the
    /// region detector flags still goes to degree 0. Needs `degree >= 1`.
    Limited,
}

/// The `robust` preset's fallback (`scheme.fallback`; issue 26, item 3).
pub const ROBUST_FALLBACK: Fallback = Fallback::Limited;

/// The `robust` preset's region frame in 2D and 3D (`scheme.region_frame`;
/// issue 27). In 1D robust keeps `start`: there the start frame's trips at the
/// edges of the 123 problem's near-vacuum lower its L1 u threefold
/// (docs/studies.md), and no 1D case of the extremes suite gains from `moving`.
pub const ROBUST_REGION_FRAME: RegionFrame = RegionFrame::Moving;

/// The `robust` preset's smooth MLS stencil for moving particles in 2D and 3D
/// (`scheme.mls_support`; issue 27): radius and weight truncation 1.5 `h_i`.
/// Not in 1D, where the paper's stencil does not fail on moving particles and
/// the smooth one raised the 123 problem's L1 u 1.8× (docs/studies.md).
pub const ROBUST_MLS_SUPPORT_MOVING: f64 = 1.5;

/// The `robust` preset's smooth MLS stencil for moving particles at degree 3
/// (`scheme.mls_support`; issue 27): 1.75 `h_i`. At 1.5 the cubic Lagrangian
/// vortex fails at 128² with MOOD off (and MOOD on leaves a spike there);
/// quadratic is better at 1.5 than wider (docs/studies.md).
pub const ROBUST_MLS_SUPPORT_MOVING_CUBIC: f64 = 1.75;

/// The `robust` preset's smooth MLS stencil for fixed (Eulerian) particles in
/// 2D and 3D (`scheme.mls_support`; issue 27): 1.25 `h_i`. On disordered
/// particles it keeps cubic stable (the paper's stencil diverges), on the
/// Ringleb lattice it lowers the quadratic and cubic errors 3–9×, and on the
/// vortex lattice it costs up to 1.35× (docs/studies.md).
pub const ROBUST_MLS_SUPPORT_FIXED: f64 = 1.25;

/// Largest accepted `scheme.shift` (the time step does not see the shift:
/// `|w − u| ≤ κ hᵢ |∇Cᵢ| |ū|` stays a fraction of `|u|` for κ ≤ 2 on any cloud
/// that is not torn apart).
pub const SHIFT_MAX: f64 = 2.0;

fn is_zero(x: &f64) -> bool {
    *x == 0.0
}

fn is_default_shock_jump(x: &f64) -> bool {
    *x == SHOCK_JUMP
}

/// True for `false` (`scheme.shock_smooth`: kept out of serialised scenes when off).
fn is_false(x: &bool) -> bool {
    !*x
}

/// Which variables the MLS reconstruction acts on (SCHEME.md §3).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum ReconVars {
    /// Conservative `(ρ, ρu, ρE)`, as in the paper (default).
    #[default]
    Conservative,
    /// Primitive `(ρ, u, p)`.
    Primitive,
}

/// How the AV-SPH density is obtained (`scheme.av.density`; Monaghan 1992, §2).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum DensityForm {
    /// `ρ_i = Σ_j m_j W_ij` including `j = i`; default.
    #[default]
    Summation,
    /// `dρ_i/dt = Σ_j m_j (u_i − u_j)·∇_i W_ij`: `ρ` is integrated with the other
    /// variables from the scene's initial density.
    Continuity,
}

/// What lies beyond the edges of the AV-SPH particle cloud (`scheme.av.edge`);
/// see [`crate::solver::av_sph`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum AvEdge {
    /// Free-slip walls of mirror ghosts on the faces of the layout's box (needs a
    /// `lattice`, `perturbed` or `zones` layout); default. Not added when the
    /// scene has fixed particles of its own.
    #[default]
    Mirror,
    /// Nothing: a free surface expanding into vacuum.
    Vacuum,
}

/// Settings of the artificial-viscosity SPH scheme (Monaghan 1992, §4).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct AvParams {
    /// Linear viscosity coefficient α (default 1), ≥ 0.
    pub alpha: f64,
    /// Quadratic viscosity coefficient β (default 2), ≥ 0.
    pub beta: f64,
    /// Singularity guard η² in units of `h_ij²` in `μ_ij` (default 0.01), ≥ 0.
    pub eta2: f64,
    /// Density form (default summation).
    pub density: DensityForm,
    /// Edge treatment (default mirror walls).
    pub edge: AvEdge,
    /// Include Monaghan's viscous signal term `0.6 (α c_i + β max_j |μ_ij|)` in the
    /// time-step bound (default true). Without it the bound is the core's
    /// `CFL · min h_i/(c_i + |u_i|)`.
    pub viscous_dt: bool,
}

impl Default for AvParams {
    fn default() -> Self {
        Self {
            alpha: 1.0,
            beta: 2.0,
            eta2: 0.01,
            density: DensityForm::Summation,
            edge: AvEdge::Mirror,
            viscous_dt: true,
        }
    }
}

impl AvParams {
    /// Range checks; the error names the field.
    pub fn validate(&self) -> Result<(), String> {
        for (name, v) in [
            ("alpha", self.alpha),
            ("beta", self.beta),
            ("eta2", self.eta2),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(format!("{name}: must be finite and >= 0, got {v}"));
            }
        }
        Ok(())
    }
}

/// How the DMP neighbour set 𝒱_i of a particle is chosen among its MLS stencil
/// (`scheme.dmp_neighbours`; the DMP, region and smooth detectors use it).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum DmpNeighbours {
    /// The nearest stencil member in each quadrant of the coordinate axes (2D;
    /// left/right in 1D, octants in 3D): the paper's §3.2.2 and Fig. 4. Default.
    /// The quadrants do not turn with the particle set, so on a polar set the
    /// sets of two particles on one ring are not rotated copies of each other.
    #[default]
    Quadrants,
    /// The nearest stencil member in each quadrant of the local polar frame
    /// `(e_r, e_θ)` about the origin, `e_r = r_i/|r_i|` (the axes at the origin):
    /// the quadrant sets turned with the particle, so a rotation about the origin
    /// maps the sets onto each other. 2D only. Not in the paper.
    Radial,
    /// Every other member of the MLS stencil (the particles within
    /// `mls_radius · h_i`): invariant under any rotation, larger than the
    /// quadrant sets (so the DMP bounds are wider). Not in the paper.
    Stencil,
}

impl DmpNeighbours {
    /// True for the default (kept out of serialised scenes).
    pub fn is_default(&self) -> bool {
        *self == Self::default()
    }
}

/// The scheme's settings (a scene's `scheme` table). Every field has a default;
/// each field's range is checked by [`SchemeParams::validate`]. Fields that are
/// at their default and were added after the first stored cases
/// (`mood_loop`, `detectors`) are left out of the serialised scene, so stored
/// cases of default scenes keep their fingerprint.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SchemeParams {
    /// Scheme family (default `sph-ale`).
    pub name: SchemeName,
    /// Smoothing-length factor σ in `h_i = σ V_i^(1/D)` (paper eq. 7); default 2, range (0, 10].
    pub sigma: f64,
    /// CFL number in `dt = CFL · min h_i/(c_i + |u_i|)`, measured against `h` (twice
    /// the particle spacing for σ = 2); default 0.3, range (0, 10].
    pub cfl: f64,
    /// Numerical flux; default Rusanov.
    pub flux: FluxKind,
    /// Maximal reconstruction degree `d_max` (0 = Vila's base scheme), 0–3.
    pub degree: usize,
    /// A posteriori MOOD limiting on/off (default on).
    pub mood: bool,
    /// Degree cascade of MOOD, strictly decreasing, ending at 0; absent (default):
    /// `[degree, degree − 1, …, 0]` ([`SchemeParams::cascade`]).
    pub cascade: Option<Vec<usize>>,
    /// Which changed candidates the MOOD loop examines again (default: all).
    #[serde(skip_serializing_if = "MoodLoop::is_default")]
    pub mood_loop: MoodLoop,
    /// Variables bounded by the DMP detector (default `[rho]`, paper eq. 16).
    pub dmp_vars: Vec<DmpVar>,
    /// Named configuration (default `paper`; `robust` adds
    /// [`ROBUST_DMP_VARS`] to the DMP and the shock sensor to the chain, and
    /// normalises or fits the pair sums, [`SchemeParams::effective_divergence`]). Omitted from the stored scene when default.
    #[serde(skip_serializing_if = "Preset::is_default")]
    pub preset: Preset,
    /// Plateau threshold ε_P of the plateau detector, an **absolute** difference
    /// (paper: 1e−15); ≥ 0.
    pub plateau_eps: f64,
    /// Relative plateau threshold ε_R (not in the paper; issue 26): the
    /// plateau detector releases a DMP failure when every
    /// `|φ_i − φ_j| ≤ max(ε_P, ε_R max(|φ_i|, |φ_j|))`, so "flat" is measured
    /// against the variable's magnitude as well as absolutely. Absent: the
    /// preset's value (`paper` 0, the paper's absolute test; `robust`
    /// [`ROBUST_PLATEAU_REL`]); finite and ≥ 0. Omitted from the stored scene
    /// when absent.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub plateau_rel: Option<f64>,
    /// Relative pressure jump κ of the shock sensor (`shock` detector; the
    /// `robust` preset adds it): a compressive jump `|p_j − p_i| > κ min(p_i, p_j)`
    /// between a particle and a DMP neighbour sends it to degree 0. Default
    /// [`SHOCK_JUMP`], range (0, 1e6]. Omitted from the stored scene when default.
    #[serde(skip_serializing_if = "is_default_shock_jump")]
    pub shock_jump: f64,
    /// Relative relaxation ε_r of the DMP (not in the paper; Diot, Clain &
    /// Loubère 2012, §3.1; issue 26): the range `[m, M]` of eq. 16 is widened on
    /// each side by `max(ε_r (M − m), ε_a max(|m|, |M|))`, with ε_a =
    /// `dmp_floor`. Absent: the preset's value (`paper` 0, eq. 16 exactly;
    /// `robust` [`ROBUST_DMP_RELAX`]); finite and ≥ 0. Omitted from the stored
    /// scene when absent.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub dmp_relax: Option<f64>,
    /// Absolute-scale floor ε_a of the DMP relaxation (not in the paper; Diot,
    /// Clain & Loubère 2012, §3.1; issue 26): the widening of `[m, M]` is at
    /// least `ε_a max(|m|, |M|)`, so a near-constant region does not fail on a
    /// stage's truncation error (see `dmp_relax` for the whole rule). Absent:
    /// the preset's value (`paper` 0, `robust` [`ROBUST_DMP_FLOOR`]); finite and
    /// ≥ 0. Omitted from the stored scene when absent.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub dmp_floor: Option<f64>,
    /// Spare smooth pressure in the shock sensor (not in the paper; issue 26):
    /// when true, the `shock` detector flags a particle only if, besides the
    /// compressive jump above `shock_jump`, its stage-start pressure fails the
    /// u2 curvature test of Diot, Clain & Loubère 2012 over the particle and
    /// its DMP neighbours ([`crate::solver::mood::smooth::smooth_curvatures`]:
    /// per axis, curvatures of one sign within a factor 2, or negligible).
    /// Default false for every preset. Omitted from the stored scene when false.
    #[serde(skip_serializing_if = "is_false")]
    pub shock_smooth: bool,
    /// Compression gate θ_c of the shock sensor (not in the paper; issue 26),
    /// after the sensor of Ducros et al. (J. Comput. Phys. 152, 1999): with
    /// θ_c > 0 the `shock` detector flags a particle only if, besides the
    /// compressive jump, its stage-start velocity gradient (least squares over
    /// the particle and its DMP set) has `∇·u < 0` and
    /// `(∇·u)² > θ_c ((∇·u)² + |∇×u|² + f²)`, `f` a floor of 10⁻⁷ c/Δ
    /// ([`crate::solver::mood::detectors::ducros`]): a rotating flow does not
    /// trip it. 0: off. Absent: the preset's value (`paper` 0, `robust`
    /// [`ROBUST_SHOCK_DUCROS`]); in [0, 1). Omitted from the stored scene when
    /// absent.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub shock_ducros: Option<f64>,
    /// Rotation gate φ_c of the DMP relaxation (not in the paper; issue 26):
    /// with φ_c > 0 the relaxed range (`dmp_relax`, `dmp_floor`) applies only
    /// where the stage-start velocity gradient is rotation-dominated,
    /// `|∇×u|² > φ_c ((∇·u)² + |∇×u|² + f²)` (the same split as
    /// `shock_ducros`); elsewhere eq. 16 holds exactly: every 1D flow (no
    /// curl), and in 2D/3D wherever divergence dominates (shocks, 1D-like
    /// rarefactions and contacts). The gate is a ratio: above the floor `f` a
    /// shear layer, a slip line or velocity noise in a near-uniform region is
    /// rotation-dominated too, and relaxed. 0: the relaxation, if
    /// any, everywhere. Absent: the preset's value (`paper` 0, `robust`
    /// [`ROBUST_RELAX_ROTATION`]); in [0, 1). Omitted from the stored scene when
    /// absent.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub relax_rotation: Option<f64>,
    /// What a particle falls back to below degree 1 ([`Fallback`]): absent, the
    /// preset's choice (`paper` `parachute`, `robust` [`ROBUST_FALLBACK`]).
    /// `limited` needs `degree >= 1`. Omitted from the stored scene when absent.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub fallback: Option<Fallback>,
    /// The region detector's frame ([`RegionFrame`]): absent, the preset's
    /// (`paper` `start`; `robust` [`ROBUST_REGION_FRAME`] in 2D and 3D,
    /// `start` in 1D). Acts on moving
    /// particles only. Omitted from the stored scene when absent.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub region_frame: Option<RegionFrame>,
    /// Shifting coefficient κ of the transport velocity of moving particles
    /// (SPH-ALE lets the particle velocity `w` differ from the fluid's; not in
    /// the paper): `w_i = ū_i − κ |ū_i| h_i ∇C_i`, `ū_i` the Shepard velocity of
    /// eq. 5 and `∇C_i = Σ_j V_j ∇W_ij = g_i / (2 V_i)` the gradient of the
    /// particle concentration (with normalised pair sums, `divergence =
    /// "richardson-normalised"` as in `robust`, the normalised form of that
    /// sum), which is zero on a lattice and points to where the particles crowd; the term moves a particle away from crowding at a
    /// speed proportional to its own. Default 0 (off) in every preset: on the
    /// Lagrangian vortex it changed errors by under 2 % (docs/studies.md).
    /// In [0, [`SHIFT_MAX`]]. Acts on Lagrangian motion only. Omitted from
    /// the stored scene when 0.
    #[serde(skip_serializing_if = "is_zero")]
    pub shift: f64,
    /// The MOOD detector chain, in order (default: the paper's
    /// `["pad", "region", "dmp", "plateau"]`).
    #[serde(skip_serializing_if = "DetectorChain::is_default")]
    pub detectors: DetectorChain,
    /// Reconstructed variables (default conservative).
    pub reconstruct: ReconVars,
    /// MLS stencil radius in units of `h_i` (SCHEME.md §3: default 1), range (0, 2].
    pub mls_radius: f64,
    /// Smooth MLS stencil of radius `S h_i` (not in the paper): when given, the
    /// stencil is every neighbour within `S h_i` (in place of `mls_radius`) and
    /// the weight of eq. 14 truncates at `S h_i` instead of at twice the
    /// farthest stencil point ([`MlsSettings::truncation`]), so a neighbour
    /// enters or leaves the stencil with zero weight and the fit is continuous
    /// in the particle positions (the fit's coefficients; with
    /// `mls_derivatives = "shape"` the weight's derivative is still finite at
    /// the edge). In (1, 2], or 0 for the paper's stencil of `mls_radius`; with
    /// a value > 0 `mls_radius` must keep its default (1).
    /// Absent: the preset's (`paper` none; `robust` in 2D and 3D, unless
    /// `mls_radius` differs from 1 (give `mls_support = 0` for the paper's
    /// stencil at 1), [`ROBUST_MLS_SUPPORT_MOVING`] on moving particles
    /// ([`ROBUST_MLS_SUPPORT_MOVING_CUBIC`] at degree 3) and
    /// [`ROBUST_MLS_SUPPORT_FIXED`] on fixed ones; in 1D none). Omitted
    /// from the stored scene when absent.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub mls_support: Option<f64>,
    /// MLS weight shape parameter `s_x` (paper eq. 14: 1), range (0, 10].
    pub mls_shape: f64,
    /// Smallest accepted reciprocal condition number of a weighted MLS design matrix,
    /// in (0, 1); a worse fit caps the particle's degree.
    pub mls_rcond: f64,
    /// Which derivatives of the MLS fit eq. 10 uses: the fit's coefficients
    /// (default) or the shape-function derivatives of eq. 15
    /// ([`crate::solver::mls_shape`]). Omitted from the stored scene when default.
    #[serde(skip_serializing_if = "MlsDerivatives::is_default")]
    pub mls_derivatives: MlsDerivatives,
    /// Which flux a pair carries in the SPH-ALE sum: the midpoint flux of eq. 3
    /// (default) or its Richardson extrapolation, fourth order on a lattice
    /// ([`crate::solver::divergence`]). Omitted from the stored scene when default.
    #[serde(skip_serializing_if = "Divergence::is_default")]
    pub divergence: Divergence,
    /// How the DMP neighbour sets 𝒱_i are chosen from the MLS stencil (default
    /// the paper's quadrants, §3.2.2 Fig. 4; [`DmpNeighbours`]). Omitted from the
    /// stored scene when default.
    #[serde(skip_serializing_if = "DmpNeighbours::is_default")]
    pub dmp_neighbours: DmpNeighbours,
    /// AV-SPH settings (used when `name` is `av-sph`).
    pub av: AvParams,
}

impl Default for SchemeParams {
    fn default() -> Self {
        Self {
            name: SchemeName::SphAle,
            sigma: 2.0,
            cfl: 0.3,
            flux: FluxKind::Rusanov,
            degree: 0,
            mood: true,
            cascade: None,
            mood_loop: MoodLoop::Recheck,
            dmp_vars: vec![DmpVar::Rho],
            preset: Preset::Paper,
            plateau_eps: 1e-15,
            plateau_rel: None,
            shock_jump: SHOCK_JUMP,
            dmp_relax: None,
            dmp_floor: None,
            shock_smooth: false,
            shock_ducros: None,
            relax_rotation: None,
            fallback: None,
            region_frame: None,
            shift: 0.0,
            detectors: DetectorChain::default(),
            reconstruct: ReconVars::Conservative,
            mls_radius: 1.0,
            mls_support: None,
            mls_shape: 1.0,
            mls_rcond: MlsSettings::default().rcond_min,
            mls_derivatives: MlsDerivatives::Fit,
            divergence: Divergence::Midpoint,
            dmp_neighbours: DmpNeighbours::Quadrants,
            av: AvParams::default(),
        }
    }
}

impl SchemeParams {
    /// Checks every field against its documented range; the error starts with the
    /// field's dotted path (`scheme.degree: …`).
    pub fn validate(&self) -> Result<(), String> {
        let range = |name: &str, v: f64, lo: f64, hi: f64| {
            if v.is_finite() && v > lo && v <= hi {
                Ok(())
            } else {
                Err(format!("scheme.{name}: must be in ({lo}, {hi}], got {v}"))
            }
        };
        range("sigma", self.sigma, 0.0, 10.0)?;
        range("cfl", self.cfl, 0.0, 10.0)?;
        range("mls_radius", self.mls_radius, 0.0, 2.0)?;
        range("mls_shape", self.mls_shape, 0.0, 10.0)?;
        range("shock_jump", self.shock_jump, 0.0, 1e6)?;
        if self.degree > 3 {
            return Err(format!(
                "scheme.degree: must be 0, 1, 2 or 3, got {}",
                self.degree
            ));
        }
        if !(self.plateau_eps.is_finite() && self.plateau_eps >= 0.0) {
            return Err(format!(
                "scheme.plateau_eps: must be finite and >= 0, got {}",
                self.plateau_eps
            ));
        }
        for (name, v) in [
            ("dmp_relax", self.dmp_relax),
            ("dmp_floor", self.dmp_floor),
            ("plateau_rel", self.plateau_rel),
        ] {
            let Some(v) = v else { continue };
            if !(v.is_finite() && v >= 0.0) {
                return Err(format!(
                    "scheme.{name}: must be finite and >= 0 (in [0, inf)), got {v}"
                ));
            }
        }
        if let Some(s) = self.mls_support {
            if !(s == 0.0 || (s.is_finite() && s > 1.0 && s <= 2.0)) {
                return Err(format!(
                    "scheme.mls_support: must be 0 (the paper's stencil) or in (1, 2], got {s}"
                ));
            }
            if s > 0.0 && self.mls_radius != 1.0 {
                return Err(format!(
                    "scheme.mls_support: sets the stencil radius itself; give it or scheme.mls_radius (here {}), not both",
                    self.mls_radius
                ));
            }
        }
        let k = self.shift;
        if !(k.is_finite() && (0.0..=SHIFT_MAX).contains(&k)) {
            return Err(format!(
                "scheme.shift: must be in [0, {SHIFT_MAX}] (0: off), got {k}"
            ));
        }
        for (name, v) in [
            ("shock_ducros", self.shock_ducros),
            ("relax_rotation", self.relax_rotation),
        ] {
            let Some(v) = v else { continue };
            if !(v.is_finite() && (0.0..1.0).contains(&v)) {
                return Err(format!("scheme.{name}: must be in [0, 1), got {v}"));
            }
        }
        if !(self.mls_rcond.is_finite() && self.mls_rcond > 0.0 && self.mls_rcond < 1.0) {
            return Err(format!(
                "scheme.mls_rcond: must be in (0, 1), got {}",
                self.mls_rcond
            ));
        }
        let c = self.cascade();
        if c.is_empty() || *c.last().unwrap() != 0 || c.windows(2).any(|w| w[0] <= w[1]) || c[0] > 3
        {
            return Err(format!(
                "scheme.cascade: must be strictly decreasing degrees in 0..=3 ending with 0, got {c:?}"
            ));
        }
        if self.fallback == Some(Fallback::Limited) && self.degree == 0 {
            return Err(
                "scheme.fallback: `limited` is a level below degree 1 and needs scheme.degree in 1..=3, got degree 0"
                    .to_string(),
            );
        }
        self.detectors
            .validate()
            .map_err(|e| format!("scheme.detectors: {e}"))?;
        self.av.validate().map_err(|e| format!("scheme.av.{e}"))?;
        if self.preset == Preset::Robust && !self.detectors.0.contains(&Detector::Dmp) {
            return Err(format!(
                "scheme.preset: `robust` acts through the DMP detector, but scheme.detectors has no `dmp`: {:?}",
                self.detectors.0
            ));
        }
        Ok(())
    }

    /// The variables the DMP detector bounds: `dmp_vars`, followed for the
    /// `robust` preset by those of [`ROBUST_DMP_VARS`] not already in it.
    pub fn effective_dmp_vars(&self) -> Vec<DmpVar> {
        let mut v = self.dmp_vars.clone();
        if self.preset == Preset::Robust {
            for x in ROBUST_DMP_VARS {
                if !v.contains(&x) {
                    v.push(x);
                }
            }
        }
        v
    }

    /// The pair quadrature the SPH-ALE sum uses for particles that move
    /// (`moving`) in `dim` dimensions: `divergence`, except that the `robust`
    /// preset replaces the default `midpoint` — for fixed particles in 2D and
    /// 3D by [`Divergence::RichardsonMoments`] (pair vectors fitted once to the
    /// Richardson quadrature's first and second moments, exact divergences of
    /// cubic fluxes on any cloud; docs/studies.md § moment-consistent pair
    /// vectors), otherwise by [`Divergence::RichardsonNormalised`] (the fit is
    /// redone every stage when particles move, 12–26× the cost for no gain
    /// measured on the Lagrangian vortex; 1D was not measured). Other values
    /// are kept as given.
    pub fn effective_divergence(&self, moving: bool, dim: usize) -> Divergence {
        match (self.preset, self.divergence) {
            (Preset::Robust, Divergence::Midpoint) if !moving && dim >= 2 => {
                Divergence::RichardsonMoments
            }
            (Preset::Robust, Divergence::Midpoint) => Divergence::RichardsonNormalised,
            (_, d) => d,
        }
    }

    /// The detector chain MOOD runs: `detectors`, with the shock sensor put in
    /// front for the `robust` preset when it is not already in the chain.
    pub fn effective_chain(&self) -> DetectorChain {
        let mut c = self.detectors.clone();
        if self.preset == Preset::Robust && !c.0.contains(&Detector::Shock) {
            c.0.insert(0, Detector::Shock);
        }
        c
    }

    /// The thresholds of issue 26 as the run uses them: each setting, or, when
    /// absent, the preset's value (`paper`: all 0, the paper's chain;
    /// `robust`: [`ROBUST_DMP_RELAX`], [`ROBUST_DMP_FLOOR`],
    /// [`ROBUST_PLATEAU_REL`], [`ROBUST_SHOCK_DUCROS`],
    /// [`ROBUST_RELAX_ROTATION`]).
    pub fn effective_tuning(&self) -> MoodTuning {
        let robust = self.preset == Preset::Robust;
        let pick = |v: Option<f64>, r: f64| v.unwrap_or(if robust { r } else { 0.0 });
        MoodTuning {
            dmp_relax: pick(self.dmp_relax, ROBUST_DMP_RELAX),
            dmp_floor: pick(self.dmp_floor, ROBUST_DMP_FLOOR),
            plateau_rel: pick(self.plateau_rel, ROBUST_PLATEAU_REL),
            shock_ducros: pick(self.shock_ducros, ROBUST_SHOCK_DUCROS),
            relax_rotation: pick(self.relax_rotation, ROBUST_RELAX_ROTATION),
        }
    }

    /// The fallback below degree 1 as the run uses it: `fallback`, or when
    /// absent the preset's (`paper` [`Fallback::Parachute`], `robust`
    /// [`ROBUST_FALLBACK`]). Degree 0 has no level to fall from: parachute.
    pub fn effective_fallback(&self) -> Fallback {
        if self.degree == 0 {
            return Fallback::Parachute;
        }
        self.fallback.unwrap_or(match self.preset {
            Preset::Paper => Fallback::Parachute,
            Preset::Robust => ROBUST_FALLBACK,
        })
    }

    /// The region detector's frame as the run uses it in `dim` dimensions:
    /// `region_frame`, or when absent the preset's (`paper`
    /// [`RegionFrame::Start`], `robust` [`ROBUST_REGION_FRAME`] for `dim ≥ 2`
    /// and `start` in 1D).
    pub fn effective_region_frame(&self, dim: usize) -> RegionFrame {
        self.region_frame.unwrap_or(match self.preset {
            Preset::Robust if dim >= 2 => ROBUST_REGION_FRAME,
            _ => RegionFrame::Start,
        })
    }

    /// The smooth stencil's radius as the run uses it ([`Self::mls_support`]),
    /// `None` for the paper's stencil, of particles that move (`moving`) in
    /// `dim` dimensions: the setting when given (0: none), else the preset's —
    /// `robust` in 2D and 3D with `mls_radius` at its default: moving particles
    /// [`ROBUST_MLS_SUPPORT_MOVING`] (degree 3: [`ROBUST_MLS_SUPPORT_MOVING_CUBIC`]),
    /// fixed ones [`ROBUST_MLS_SUPPORT_FIXED`].
    pub fn effective_mls_support(&self, moving: bool, dim: usize) -> Option<f64> {
        match self.mls_support {
            Some(s) => (s > 0.0).then_some(s),
            None => (self.preset == Preset::Robust && dim >= 2 && self.mls_radius == 1.0)
                .then_some(match (moving, self.degree) {
                    (true, 3..) => ROBUST_MLS_SUPPORT_MOVING_CUBIC,
                    (true, _) => ROBUST_MLS_SUPPORT_MOVING,
                    (false, _) => ROBUST_MLS_SUPPORT_FIXED,
                }),
        }
    }

    /// The MLS stencil radius as the run uses it, in units of `h_i`: the
    /// smooth stencil's ([`Self::effective_mls_support`]) or `mls_radius`.
    pub fn effective_mls_radius(&self, moving: bool, dim: usize) -> f64 {
        self.effective_mls_support(moving, dim)
            .unwrap_or(self.mls_radius)
    }

    /// The MOOD degree cascade: the setting, or `[degree, …, 1, 0]` when absent.
    pub fn cascade(&self) -> Vec<usize> {
        self.cascade
            .clone()
            .unwrap_or_else(|| (0..=self.degree).rev().collect())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    #[test]
    fn a_scheme_table_reads_straight_into_the_settings() {
        let p: SchemeParams = serde_json::from_value(json!({})).unwrap();
        assert_eq!(p, SchemeParams::default());
        let p: SchemeParams =
            serde_json::from_value(json!({"degree": 2, "av": {"alpha": 0.5}})).unwrap();
        assert_eq!(p.degree, 2);
        assert_eq!(p.cascade(), vec![2, 1, 0]);
        assert_eq!(p.av.alpha, 0.5);
        assert!(serde_json::from_value::<SchemeParams>(json!({"degre": 2})).is_err());
        // Defaults added later stay out of the serialised table.
        let text = serde_json::to_string(&SchemeParams::default()).unwrap();
        assert!(!text.contains("mood_loop") && !text.contains("detectors"));
        for preset in ["paper", "robust"] {
            let p: SchemeParams = serde_json::from_value(json!({ "preset": preset })).unwrap();
            assert_eq!(
                (p.dmp_relax, p.dmp_floor, p.shock_smooth),
                (None, None, false)
            );
            let text = serde_json::to_string(&p).unwrap();
            assert!(
                !text.contains("dmp_relax")
                    && !text.contains("dmp_floor")
                    && !text.contains("shock_smooth"),
                "{text}"
            );
        }
        let p: SchemeParams = serde_json::from_value(
            json!({"dmp_relax": 1.0, "dmp_floor": 1e-3, "shock_smooth": true}),
        )
        .unwrap();
        assert_eq!(
            (p.dmp_relax, p.dmp_floor, p.shock_smooth),
            (Some(1.0), Some(1e-3), true)
        );
        p.validate().unwrap();
        let text = serde_json::to_string(&p).unwrap();
        assert!(
            text.contains("\"dmp_relax\":1.0") && text.contains("\"shock_smooth\":true"),
            "{text}"
        );
    }

    #[test]
    fn the_moving_particle_settings_of_issue_27_follow_the_preset_unless_given() {
        let of = |v: serde_json::Value| -> SchemeParams { serde_json::from_value(v).unwrap() };
        let paper = of(json!({}));
        let robust = of(json!({"preset": "robust"}));
        // Region frame: paper `start`, robust `moving`; a value given wins.
        assert_eq!(paper.effective_region_frame(2), RegionFrame::Start);
        assert_eq!(robust.effective_region_frame(2), ROBUST_REGION_FRAME);
        assert_eq!(robust.effective_region_frame(1), RegionFrame::Start);
        assert_eq!(ROBUST_REGION_FRAME, RegionFrame::Moving);
        let p = of(json!({"preset": "robust", "region_frame": "start"}));
        assert_eq!(p.effective_region_frame(2), RegionFrame::Start);
        let p = of(json!({"region_frame": "moving"}));
        assert_eq!(p.effective_region_frame(1), RegionFrame::Moving);
        // Smooth stencil: robust in 2D and 3D, unless a stencil is given.
        assert_eq!(paper.effective_mls_support(true, 2), None);
        assert_eq!(paper.effective_mls_radius(true, 2), 1.0);
        assert_eq!(
            robust.effective_mls_support(false, 2),
            Some(ROBUST_MLS_SUPPORT_FIXED)
        );
        assert_eq!(robust.effective_mls_support(true, 1), None);
        assert_eq!(robust.effective_mls_support(false, 1), None);
        assert_eq!(
            robust.effective_mls_support(true, 2),
            Some(ROBUST_MLS_SUPPORT_MOVING)
        );
        let cubic = of(json!({"preset": "robust", "degree": 3}));
        assert_eq!(
            cubic.effective_mls_support(true, 2),
            Some(ROBUST_MLS_SUPPORT_MOVING_CUBIC)
        );
        assert_eq!(
            cubic.effective_mls_support(false, 2),
            Some(ROBUST_MLS_SUPPORT_FIXED)
        );
        assert_eq!(
            robust.effective_mls_radius(true, 2),
            ROBUST_MLS_SUPPORT_MOVING
        );
        let p = of(json!({"preset": "robust", "mls_radius": 1.25}));
        assert_eq!(p.effective_mls_support(true, 2), None);
        assert_eq!(p.effective_mls_radius(true, 2), 1.25);
        let p = of(json!({"preset": "robust", "mls_support": 0.0}));
        p.validate().unwrap();
        assert_eq!(p.effective_mls_support(true, 2), None);
        let p = of(json!({"mls_support": 1.25}));
        p.validate().unwrap();
        assert_eq!(p.effective_mls_support(false, 1), Some(1.25));
        assert_eq!(p.effective_mls_radius(false, 1), 1.25);
        // Absent stays out of the stored scene (paper and robust hashes keep).
        for p in [&paper, &robust] {
            let text = serde_json::to_string(p).unwrap();
            for key in ["region_frame", "mls_support", "shift"] {
                assert!(!text.contains(key), "{key} in {text}");
            }
        }
        // Ranges and the conflict, with the field's name.
        for (bad, field) in [
            (json!({"mls_support": 0.5}), "mls_support"),
            (json!({"mls_support": 2.5}), "mls_support"),
            (
                json!({"mls_support": 1.5, "mls_radius": 1.25}),
                "mls_support",
            ),
            (json!({"shift": -1.0}), "shift"),
            (json!({"shift": 2.5}), "shift"),
        ] {
            let e = of(bad).validate().unwrap_err();
            assert!(e.starts_with(&format!("scheme.{field}:")), "{e}");
        }
        let e = serde_json::from_value::<SchemeParams>(json!({"region_frame": "lagrangian"}))
            .unwrap_err()
            .to_string();
        assert!(e.contains("start") && e.contains("moving"), "{e}");
    }

    #[test]
    fn the_fallback_follows_the_preset_unless_given() {
        let deg = |d: usize, v: serde_json::Value| -> SchemeParams {
            let mut p: SchemeParams = serde_json::from_value(v).unwrap();
            p.degree = d;
            p
        };
        assert_eq!(deg(3, json!({})).effective_fallback(), Fallback::Parachute);
        let robust = deg(3, json!({"preset": "robust"}));
        assert_eq!(robust.effective_fallback(), ROBUST_FALLBACK);
        assert_eq!(ROBUST_FALLBACK, Fallback::Limited);
        // Absent stays out of the stored scene; a value given wins and is stored.
        assert!(!serde_json::to_string(&robust).unwrap().contains("fallback"));
        let p = deg(3, json!({"preset": "robust", "fallback": "parachute"}));
        assert_eq!(p.effective_fallback(), Fallback::Parachute);
        assert!(
            serde_json::to_string(&p)
                .unwrap()
                .contains("\"fallback\":\"parachute\"")
        );
        let p = deg(1, json!({"fallback": "limited"}));
        p.validate().unwrap();
        assert_eq!(p.effective_fallback(), Fallback::Limited);
        // Degree 0 has nothing to fall from: the robust preset's default is
        // the parachute, and `limited` given is refused with the field's name.
        assert_eq!(
            deg(0, json!({"preset": "robust"})).effective_fallback(),
            Fallback::Parachute
        );
        let e = deg(0, json!({"fallback": "limited"}))
            .validate()
            .unwrap_err();
        assert!(
            e.starts_with("scheme.fallback:") && e.contains("1..=3"),
            "{e}"
        );
        let e = serde_json::from_value::<SchemeParams>(json!({"fallback": "linear"}))
            .unwrap_err()
            .to_string();
        assert!(e.contains("parachute") && e.contains("limited"), "{e}");
    }

    #[test]
    fn the_thresholds_of_issue_26_follow_the_preset_unless_given() {
        let paper = SchemeParams::default().effective_tuning();
        assert_eq!(
            paper,
            MoodTuning {
                dmp_relax: 0.0,
                dmp_floor: 0.0,
                plateau_rel: 0.0,
                shock_ducros: 0.0,
                relax_rotation: 0.0,
            }
        );
        let p: SchemeParams = serde_json::from_value(json!({"preset": "robust"})).unwrap();
        assert_eq!(
            p.effective_tuning(),
            MoodTuning {
                dmp_relax: ROBUST_DMP_RELAX,
                dmp_floor: ROBUST_DMP_FLOOR,
                plateau_rel: ROBUST_PLATEAU_REL,
                shock_ducros: ROBUST_SHOCK_DUCROS,
                relax_rotation: ROBUST_RELAX_ROTATION,
            }
        );
        // The robust values stay out of the stored scene (its fingerprint).
        let text = serde_json::to_string(&p).unwrap();
        for f in [
            "dmp_relax",
            "dmp_floor",
            "plateau_rel",
            "shock_ducros",
            "relax_rotation",
        ] {
            assert!(!text.contains(f), "{text}");
        }
        // A value given wins over the preset's, 0 included, and is stored.
        let p: SchemeParams = serde_json::from_value(
            json!({"preset": "robust", "dmp_relax": 0.0, "shock_ducros": 0.5}),
        )
        .unwrap();
        let t = p.effective_tuning();
        assert_eq!(
            (t.dmp_relax, t.shock_ducros, t.dmp_floor),
            (0.0, 0.5, ROBUST_DMP_FLOOR)
        );
        assert!(
            serde_json::to_string(&p)
                .unwrap()
                .contains("\"dmp_relax\":0.0")
        );
        let p: SchemeParams = serde_json::from_value(json!({"plateau_rel": 1e-3})).unwrap();
        assert_eq!(p.effective_tuning().plateau_rel, 1e-3);
        // Out of range: named errors.
        for (v, field) in [
            (json!({"shock_ducros": 1.0}), "scheme.shock_ducros"),
            (json!({"shock_ducros": -0.1}), "scheme.shock_ducros"),
            (json!({"relax_rotation": 1.5}), "scheme.relax_rotation"),
            (json!({"plateau_rel": -1e-6}), "scheme.plateau_rel"),
        ] {
            let p: SchemeParams = serde_json::from_value(v).unwrap();
            let e = p.validate().unwrap_err();
            assert!(e.starts_with(field), "{e}");
        }
    }

    #[test]
    fn the_robust_preset_puts_the_shock_sensor_first() {
        let p: SchemeParams = serde_json::from_value(json!({"preset": "robust"})).unwrap();
        assert_eq!(p.effective_chain().0[0], Detector::Shock);
        assert_eq!(&p.effective_chain().0[1..], &DetectorChain::paper().0[..]);
        assert_eq!(
            SchemeParams::default().effective_chain(),
            DetectorChain::paper()
        );
        let s = serde_json::to_string(&SchemeParams::default()).unwrap();
        assert!(!s.contains("shock_jump"), "{s}");
        let e = serde_json::from_value::<SchemeParams>(json!({"shock_jump": 0.0}))
            .unwrap()
            .validate()
            .unwrap_err();
        assert!(e.starts_with("scheme.shock_jump:"), "{e}");
    }

    #[test]
    fn the_robust_preset_normalises_the_pair_sums_unless_told_otherwise() {
        let p: SchemeParams = serde_json::from_value(json!({"preset": "robust"})).unwrap();
        // Moving particles, and 1D: normalised; fixed particles in 2D/3D: fitted.
        for (moving, dim, want) in [
            (true, 2, Divergence::RichardsonNormalised),
            (true, 1, Divergence::RichardsonNormalised),
            (false, 1, Divergence::RichardsonNormalised),
            (false, 2, Divergence::RichardsonMoments),
            (false, 3, Divergence::RichardsonMoments),
        ] {
            assert_eq!(p.effective_divergence(moving, dim), want, "{moving} {dim}D");
        }
        let p: SchemeParams =
            serde_json::from_value(json!({"preset": "robust", "divergence": "richardson"}))
                .unwrap();
        for (moving, dim) in [(true, 2), (false, 2), (false, 1)] {
            assert_eq!(p.effective_divergence(moving, dim), Divergence::Richardson);
            assert_eq!(
                SchemeParams::default().effective_divergence(moving, dim),
                Divergence::Midpoint
            );
        }
        let p: SchemeParams =
            serde_json::from_value(json!({"divergence": "richardson-normalised"})).unwrap();
        assert_eq!(
            p.effective_divergence(false, 2),
            Divergence::RichardsonNormalised
        );
        // The preset's stored form is unchanged: no `divergence` field.
        let s = serde_json::to_string(
            &serde_json::from_value::<SchemeParams>(json!({"preset": "robust"})).unwrap(),
        )
        .unwrap();
        assert!(!s.contains("divergence"), "{s}");
    }

    #[test]
    fn the_robust_preset_adds_the_pressure_to_the_dmp() {
        let p: SchemeParams = serde_json::from_value(json!({"preset": "robust"})).unwrap();
        assert_eq!(p.effective_dmp_vars(), vec![DmpVar::Rho, DmpVar::P]);
        let p: SchemeParams =
            serde_json::from_value(json!({"preset": "robust", "dmp_vars": ["e"]})).unwrap();
        assert_eq!(
            p.effective_dmp_vars(),
            vec![DmpVar::E, DmpVar::Rho, DmpVar::P]
        );
        assert_eq!(
            SchemeParams::default().effective_dmp_vars(),
            vec![DmpVar::Rho]
        );
        assert!(
            !serde_json::to_string(&SchemeParams::default())
                .unwrap()
                .contains("preset")
        );
        let e = SchemeParams {
            preset: Preset::Robust,
            detectors: DetectorChain(vec![Detector::Pad]),
            ..Default::default()
        }
        .validate()
        .unwrap_err();
        assert!(e.starts_with("scheme.preset:"), "{e}");
    }

    #[test]
    fn every_range_is_checked_and_named() {
        let bad = |p: SchemeParams, field: &str| {
            let e = p.validate().unwrap_err();
            assert!(e.starts_with(field), "{e}");
        };
        bad(
            SchemeParams {
                sigma: 0.0,
                ..Default::default()
            },
            "scheme.sigma",
        );
        bad(
            SchemeParams {
                degree: 4,
                ..Default::default()
            },
            "scheme.degree",
        );
        bad(
            SchemeParams {
                cascade: Some(vec![2, 2, 0]),
                ..Default::default()
            },
            "scheme.cascade",
        );
        bad(
            SchemeParams {
                av: AvParams {
                    beta: -1.0,
                    ..Default::default()
                },
                ..Default::default()
            },
            "scheme.av.beta",
        );
        for (relax, floor, field) in [
            (-1e-3, 0.0, "scheme.dmp_relax"),
            (f64::NAN, 0.0, "scheme.dmp_relax"),
            (0.0, -1.0, "scheme.dmp_floor"),
            (0.0, f64::INFINITY, "scheme.dmp_floor"),
        ] {
            bad(
                SchemeParams {
                    dmp_relax: Some(relax),
                    dmp_floor: Some(floor),
                    ..Default::default()
                },
                field,
            );
        }
        bad(
            SchemeParams {
                mls_rcond: 1.0,
                ..Default::default()
            },
            "scheme.mls_rcond",
        );
    }
}
