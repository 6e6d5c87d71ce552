//! Declarative scene files (JSON): what a case needs and nothing else.
//!
//! A scene declares its dimension, particles, initial state, boundary, motion,
//! scheme, final time and outputs; the format and an example per field are in
//! `docs/scenes.md`. Unknown fields, wrong types and out-of-range values are
//! errors that name the file, the field (by its dotted path) and the allowed
//! range. `--set key=value` overrides apply to the JSON before it is read, so they
//! are checked the same way.

pub mod disk;
pub mod setup;

pub use crate::solver::particles::Motion;
pub use crate::solver::settings::{SchemeName, SchemeParams};
pub use crate::solver::time::{ResidualVar, Steady, TimeSpec};
use serde::{Deserialize, Serialize};
use serde_json::Value;
use std::path::{Path, PathBuf};

/// A particle count: one number (the same on every axis) or one per axis.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum Count {
    /// The same count on every axis.
    One(usize),
    /// One count per axis.
    PerAxis(Vec<usize>),
}

impl Count {
    /// The count on each of `dim` axes.
    pub fn per_axis(&self, dim: usize) -> Vec<usize> {
        match self {
            Count::One(n) => vec![*n; dim],
            Count::PerAxis(v) => v.clone(),
        }
    }
}

/// One zone of a piecewise-uniform lattice.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Zone {
    /// Lower corner.
    pub min: Vec<f64>,
    /// Upper corner.
    pub max: Vec<f64>,
    /// Particles per axis.
    pub n: Count,
}

/// Which generator set a disk layout uses (paper §4.3).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum DiskSet {
    /// Radially symmetric rings.
    Polar,
    /// Random interior points.
    Random,
}

/// Particle layout (`particles.layout`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "layout", rename_all = "kebab-case", deny_unknown_fields)]
pub enum Layout {
    /// Uniform cell-centred lattice: `n` particles per axis on `[min, max]`, each at
    /// the centre of its cell, volume = cell volume.
    Lattice {
        /// Lower corner.
        min: Vec<f64>,
        /// Upper corner.
        max: Vec<f64>,
        /// Particles per axis (≥ 2).
        n: Count,
    },
    /// Uniform lattices side by side (Sod T2: 320 | 80 split at 0).
    Zones {
        /// The zones, each a lattice.
        zones: Vec<Zone>,
    },
    /// A lattice with each particle moved by a uniform random offset of at most
    /// `amplitude` spacings per axis (volumes kept); `amplitude` in [0, 0.5).
    Perturbed {
        /// Lower corner.
        min: Vec<f64>,
        /// Upper corner.
        max: Vec<f64>,
        /// Particles per axis.
        n: Count,
        /// Offset amplitude in spacings.
        amplitude: f64,
        /// Random seed.
        #[serde(default)]
        seed: u64,
    },
    /// Particles read from a CSV file with columns `x[,y],V` (path relative to the
    /// scene file).
    Csv {
        /// CSV path.
        path: PathBuf,
    },
    /// Barycentres of a Delaunay triangulation of disk generators (paper §4.3).
    Disk {
        /// Disk radius.
        radius: f64,
        /// Number of generators (paper: 74 651).
        generators: usize,
        /// Generator set.
        set: DiskSet,
        /// Seed of the random set.
        #[serde(default)]
        seed: u64,
    },
}

/// Initial state (`initial.type`). States are `[ρ, u, p]` in 1D, `[ρ, u, v, p]` in 2D.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "type", rename_all = "kebab-case", deny_unknown_fields)]
pub enum Initial {
    /// A planar Riemann problem: `left` for `x ≤ interface`, `right` beyond.
    Riemann {
        /// Interface position on the first axis.
        interface: f64,
        /// Left state.
        left: Vec<f64>,
        /// Right state.
        right: Vec<f64>,
    },
    /// `inside` for `|r − center| ≤ radius`, `outside` beyond.
    Radial {
        /// Centre.
        center: Vec<f64>,
        /// Radius of the inner region.
        radius: f64,
        /// Inner state.
        inside: Vec<f64>,
        /// Outer state.
        outside: Vec<f64>,
    },
    /// One state everywhere.
    Uniform {
        /// The state.
        state: Vec<f64>,
    },
    /// A uniform `ambient` state plus a total internal energy `energy` deposited in
    /// the particles within `radius` of `center`, in proportion to their volume
    /// (a Sedov-like point blast).
    PointBlast {
        /// Centre.
        center: Vec<f64>,
        /// Deposition radius.
        radius: f64,
        /// Deposited energy.
        energy: f64,
        /// Ambient state.
        ambient: Vec<f64>,
    },
    /// A named exact solution: `ringleb` (steady), or `isentropic-vortex`
    /// (Shu's vortex on the background `ρ = p = 1`, exact at every time; needs
    /// `vortex`). A ghost layer holds the exact solution; for a vortex that moves
    /// (non-zero `vortex.velocity`) it is set to the solution at each stage's time.
    Exact {
        /// Name of the solution.
        name: ExactName,
        /// Parameters of `isentropic-vortex` (omitted for other solutions).
        #[serde(default, skip_serializing_if = "Option::is_none")]
        vortex: Option<VortexSpec>,
    },
}

/// The exact solutions a scene can name (`initial.name`; paper §4.1–4.2):
/// written in scene files as `ringleb` and `isentropic-vortex`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ExactName {
    /// Ringleb's steady transonic flow (paper §4.1, Table 1).
    Ringleb,
    /// Shu's isentropic vortex (exact at every time; needs `initial.vortex`).
    IsentropicVortex,
}

impl ExactName {
    /// The name as written in a scene file.
    pub fn as_str(self) -> &'static str {
        match self {
            ExactName::Ringleb => "ringleb",
            ExactName::IsentropicVortex => "isentropic-vortex",
        }
    }
}

impl std::fmt::Display for ExactName {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

/// Parameters of Shu's isentropic vortex (`initial.vortex`): with
/// `r² = |x − center − velocity·t|²`, `(δu, δv) = β/(2π) e^((1−r²)/2) (−ȳ, x̄)`,
/// `T = 1 − (γ−1)β²/(8γπ²) e^(1−r²)`, `ρ = T^(1/(γ−1))`, `p = ρT`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct VortexSpec {
    /// Strength `β` (≥ 0; Shu's is 5).
    pub strength: f64,
    /// Centre at `t = 0`.
    pub center: Vec<f64>,
    /// Background velocity `(u∞, v∞)` that carries the vortex.
    pub velocity: Vec<f64>,
}

impl VortexSpec {
    /// The vortex moves (the exact solution depends on time).
    pub fn moves(&self) -> bool {
        self.velocity.iter().any(|v| *v != 0.0)
    }
}

/// Boundary treatment (`boundary.type`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, Default)]
#[serde(tag = "type", rename_all = "kebab-case", deny_unknown_fields)]
pub enum Boundary {
    /// A free edge: no boundary particles (the flux-difference form keeps a
    /// constant state there, SCHEME.md §2).
    #[default]
    Free,
    /// A fixed layer of ghost particles around a lattice, `layers` spacings thick,
    /// filled from the exact solution and never updated.
    Ghost {
        /// Thickness in lattice spacings (≥ 1).
        layers: usize,
    },
}

/// Output options.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct Output {
    /// Also write `particles.vtk` (legacy VTK, for ParaView).
    pub vtk: bool,
}

/// A scene.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scene {
    /// Short name.
    pub name: String,
    /// What the case is and where it comes from.
    #[serde(default)]
    pub description: String,
    /// Space dimension, 1 or 2.
    pub dimension: usize,
    /// Ratio of specific heats γ > 1 (default 1.4).
    #[serde(default = "default_gamma")]
    pub gamma: f64,
    /// Particle layout.
    pub particles: Layout,
    /// Initial state.
    pub initial: Initial,
    /// Boundary (default free).
    #[serde(default)]
    pub boundary: Boundary,
    /// Motion (default Lagrangian).
    #[serde(default)]
    pub motion: Motion,
    /// Scheme settings: the solver's own settings type, read straight from the
    /// scene's `scheme` table.
    #[serde(default)]
    pub scheme: SchemeParams,
    /// Stopping rule.
    pub time: TimeSpec,
    /// Outputs.
    #[serde(default)]
    pub output: Output,
    /// Directory of the scene file (for relative paths); not part of the format.
    #[serde(skip)]
    pub base_dir: PathBuf,
}

fn default_gamma() -> f64 {
    1.4
}

/// Where the named scenes live.
pub fn scenes_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("studies")
        .join("scenes")
}

/// Resolves a scene argument: a path, or the name of a file in `studies/scenes/`.
pub fn resolve(arg: &str) -> Result<PathBuf, String> {
    let p = PathBuf::from(arg);
    if p.is_file() {
        return Ok(p);
    }
    let named = scenes_dir().join(format!("{arg}.json"));
    if named.is_file() {
        return Ok(named);
    }
    let names: Vec<String> = std::fs::read_dir(scenes_dir())
        .map(|d| {
            let mut v: Vec<String> = d
                .filter_map(|e| e.ok())
                .filter_map(|e| {
                    e.path()
                        .file_stem()
                        .map(|s| s.to_string_lossy().into_owned())
                })
                .collect();
            v.sort();
            v
        })
        .unwrap_or_default();
    Err(format!(
        "scene `{arg}`: no such file, and not a named scene (known: {})",
        names.join(", ")
    ))
}

/// Applies `key=value` overrides to a JSON document; `key` is a dotted path
/// (`scheme.degree`, `particles.n`, `time.t_end`), `value` is JSON (`3`, `[64,64]`,
/// `true`, `"polar"`) or else taken as a string.
pub fn apply_overrides(doc: &mut Value, sets: &[String]) -> Result<(), String> {
    for s in sets {
        let (key, val) = s
            .split_once('=')
            .ok_or_else(|| format!("--set {s}: expected KEY=VALUE"))?;
        let value: Value =
            serde_json::from_str(val).unwrap_or_else(|_| Value::String(val.to_string()));
        let mut cur = &mut *doc;
        let parts: Vec<&str> = key.split('.').collect();
        for (k, part) in parts.iter().enumerate() {
            let obj = cur.as_object_mut().ok_or_else(|| {
                format!("--set {key}: `{}` is not an object", parts[..k].join("."))
            })?;
            if k + 1 == parts.len() {
                obj.insert(part.to_string(), value.clone());
                break;
            }
            cur = obj
                .entry(part.to_string())
                .or_insert_with(|| Value::Object(Default::default()));
        }
    }
    Ok(())
}

/// Names the offending inner field of a tagged table (`particles`, `initial`,
/// `boundary`) whose value has the wrong type, with what is allowed.
fn diagnose_table(table: &str, v: &Value) -> Option<String> {
    let obj = v.as_object()?;
    for (k, x) in obj {
        let bad = |what: &str| Some(format!("field `{table}.{k}`: expected {what}, got {x}"));
        let is_num = |y: &Value| y.as_f64().is_some_and(f64::is_finite);
        let is_count = |y: &Value| y.as_u64().is_some();
        match k.as_str() {
            "n" => {
                let ok = is_count(x)
                    || x.as_array()
                        .is_some_and(|a| !a.is_empty() && a.iter().all(is_count));
                if !ok {
                    return bad("a non-negative integer or an array of them (particles per axis)");
                }
            }
            "min" | "max" | "center" | "left" | "right" | "inside" | "outside" | "state"
            | "ambient" => {
                if !x.as_array().is_some_and(|a| a.iter().all(is_num)) {
                    return bad("an array of finite numbers");
                }
            }
            "interface" | "radius" | "energy" | "amplitude" => {
                if !is_num(x) {
                    return bad("a finite number");
                }
            }
            "generators" | "seed" | "layers" => {
                if !is_count(x) {
                    return bad("a non-negative integer");
                }
            }
            "name" if table == "initial" && obj.get("type") == Some(&Value::from("exact")) => {
                let known =
                    [ExactName::Ringleb, ExactName::IsentropicVortex].map(ExactName::as_str);
                if !known.iter().any(|n| x.as_str() == Some(*n)) {
                    return Some(format!(
                        "field `initial.name`: known exact solutions: {}; got {x}",
                        known.join(", ")
                    ));
                }
            }
            "layout" | "type" | "set" | "name" | "path" => {
                if !x.is_string() {
                    return bad("a string");
                }
            }
            "zones" => {
                let a = x.as_array()?;
                for (i, z) in a.iter().enumerate() {
                    if let Some(m) = diagnose_table(&format!("{table}.{k}[{i}]"), z) {
                        return Some(m);
                    }
                }
            }
            _ => {}
        }
    }
    None
}

impl Scene {
    /// Reads, overrides, parses and validates a scene file.
    pub fn load(path: &Path, sets: &[String]) -> Result<Scene, String> {
        let text = std::fs::read_to_string(path)
            .map_err(|e| format!("{}: cannot read: {e}", path.display()))?;
        let mut doc: Value = serde_json::from_str(&text)
            .map_err(|e| format!("{}: not valid JSON: {e}", path.display()))?;
        apply_overrides(&mut doc, sets).map_err(|e| format!("{}: {e}", path.display()))?;
        let mut scene = Self::from_value(doc).map_err(|e| format!("{}: {e}", path.display()))?;
        scene.base_dir = path.parent().map(Path::to_path_buf).unwrap_or_default();
        Ok(scene)
    }

    /// Parses and validates a JSON document; errors name the field's dotted path.
    pub fn from_value(doc: Value) -> Result<Scene, String> {
        let scene: Scene = serde_path_to_error::deserialize(doc.clone()).map_err(|e| {
            let path = e.path().to_string();
            // Tagged tables are buffered by serde before their variant is known,
            // so the path stops at the table: name the inner field ourselves.
            if let Some(inner) = doc.get(&path).and_then(|v| diagnose_table(&path, v)) {
                return inner;
            }
            format!("field `{path}`: {}", e.inner())
        })?;
        scene.validate()?;
        Ok(scene)
    }

    /// Range checks; the error names the field and the allowed range.
    ///
    /// The steps run in a fixed order and the first error wins: the gas
    /// (dimension, γ), the particle layout, the initial state, the boundary, the
    /// time settings, then the scheme settings. Later steps may rely on what the
    /// earlier ones checked (the dimension, the initial state's kind).
    pub fn validate(&self) -> Result<(), String> {
        self.validate_gas()?;
        self.validate_particles()?;
        self.validate_initial()?;
        self.validate_boundary()?;
        self.validate_time()?;
        self.validate_scheme()
    }

    /// Step 1, the gas: the dimension is 1 or 2 and γ is finite and > 1.
    fn validate_gas(&self) -> Result<(), String> {
        let d = self.dimension;
        if !(1..=2).contains(&d) {
            return Err(format!("field `dimension`: must be 1 or 2, got {d}"));
        }
        if !(self.gamma.is_finite() && self.gamma > 1.0) {
            return Err(format!(
                "field `gamma`: must be finite and > 1, got {}",
                self.gamma
            ));
        }
        Ok(())
    }

    /// Step 2, the particle layout: each box (or zone) has corners of the
    /// scene's dimension and valid counts; a perturbed layout's amplitude is in
    /// [0, 0.5); a disk needs dimension 2, a positive radius and a generator
    /// count in range.
    fn validate_particles(&self) -> Result<(), String> {
        let d = self.dimension;
        match &self.particles {
            Layout::Lattice { min, max, n } => check_box("particles", min, max, n, d)?,
            Layout::Perturbed {
                min,
                max,
                n,
                amplitude,
                ..
            } => {
                check_box("particles", min, max, n, d)?;
                if !(amplitude.is_finite() && (0.0..0.5).contains(amplitude)) {
                    return Err(format!(
                        "field `particles.amplitude`: must be in [0, 0.5), got {amplitude}"
                    ));
                }
            }
            Layout::Zones { zones } => {
                if zones.is_empty() {
                    return Err("field `particles.zones`: needs at least one zone".into());
                }
                for (k, z) in zones.iter().enumerate() {
                    check_box(&format!("particles.zones[{k}]"), &z.min, &z.max, &z.n, d)?;
                }
            }
            Layout::Csv { .. } => {}
            Layout::Disk {
                radius, generators, ..
            } => {
                if d != 2 {
                    return Err("field `particles.layout`: `disk` needs dimension 2".into());
                }
                if !(radius.is_finite() && *radius > 0.0) {
                    return Err(format!(
                        "field `particles.radius`: must be > 0, got {radius}"
                    ));
                }
                if !(7..=50_000_000).contains(generators) {
                    return Err(format!(
                        "field `particles.generators`: must be in 7..=50000000, got {generators}"
                    ));
                }
            }
        }
        Ok(())
    }

    /// Step 3, the initial state: interfaces, centres and radii are finite and
    /// of the scene's dimension, every state has `dimension + 2` finite numbers
    /// with positive density and pressure; exact solutions go to
    /// [`Self::validate_exact`].
    fn validate_initial(&self) -> Result<(), String> {
        let d = self.dimension;
        match &self.initial {
            Initial::Riemann {
                interface,
                left,
                right,
            } => {
                if !interface.is_finite() {
                    return Err("field `initial.interface`: must be finite".into());
                }
                check_state("initial.left", left, d)?;
                check_state("initial.right", right, d)?;
            }
            Initial::Radial {
                center,
                radius,
                inside,
                outside,
            } => {
                check_vec("initial.center", center, d)?;
                if !(radius.is_finite() && *radius > 0.0) {
                    return Err(format!("field `initial.radius`: must be > 0, got {radius}"));
                }
                check_state("initial.inside", inside, d)?;
                check_state("initial.outside", outside, d)?;
            }
            Initial::Uniform { state } => check_state("initial.state", state, d)?,
            Initial::PointBlast {
                center,
                radius,
                energy,
                ambient,
            } => {
                check_vec("initial.center", center, d)?;
                if !(radius.is_finite() && *radius > 0.0) {
                    return Err(format!("field `initial.radius`: must be > 0, got {radius}"));
                }
                if !(energy.is_finite() && *energy > 0.0) {
                    return Err(format!("field `initial.energy`: must be > 0, got {energy}"));
                }
                check_state("initial.ambient", ambient, d)?;
            }
            Initial::Exact { name, vortex } => self.validate_exact(*name, vortex.as_ref())?,
        }
        Ok(())
    }

    /// Step 3a, an exact initial state: it needs dimension 2; the isentropic
    /// vortex needs its parameters (2-vectors, a strength giving a positive
    /// centre temperature), Ringleb's flow takes none.
    fn validate_exact(&self, name: ExactName, vortex: Option<&VortexSpec>) -> Result<(), String> {
        if self.dimension != 2 {
            return Err(format!("field `initial.name`: {name} needs dimension 2"));
        }
        match (name, vortex) {
            (ExactName::IsentropicVortex, None) => {
                return Err("field `initial.vortex`: isentropic-vortex needs its parameters {strength, center, velocity}".into());
            }
            (ExactName::IsentropicVortex, Some(v)) => {
                check_vec("initial.vortex.center", &v.center, 2)?;
                check_vec("initial.vortex.velocity", &v.velocity, 2)?;
                let t0 = 1.0
                    - (self.gamma - 1.0) * v.strength * v.strength
                        / (8.0 * self.gamma * std::f64::consts::PI.powi(2))
                        * 1f64.exp();
                if !(v.strength.is_finite() && v.strength >= 0.0 && t0 > 0.0) {
                    return Err(format!(
                        "field `initial.vortex.strength`: must be >= 0 with a positive centre temperature 1 - (gamma-1) strength^2 e/(8 gamma pi^2), got {}",
                        v.strength
                    ));
                }
            }
            (ExactName::Ringleb, Some(_)) => {
                return Err(format!(
                    "field `initial.vortex`: only isentropic-vortex takes parameters, not {name}"
                ));
            }
            (ExactName::Ringleb, None) => {}
        }
        Ok(())
    }

    /// Step 4, the boundary: a ghost layer is 1..=20 spacings thick, is filled
    /// from an exact initial state and surrounds a lattice or perturbed layout.
    fn validate_boundary(&self) -> Result<(), String> {
        if let Boundary::Ghost { layers } = &self.boundary {
            if !(1..=20).contains(layers) {
                return Err(format!(
                    "field `boundary.layers`: must be in 1..=20, got {layers}"
                ));
            }
            if !matches!(self.initial, Initial::Exact { .. }) {
                return Err("field `boundary`: a ghost layer is filled from an exact solution; `initial` must be `exact`".into());
            }
            if !matches!(
                self.particles,
                Layout::Lattice { .. } | Layout::Perturbed { .. }
            ) {
                return Err(
                    "field `boundary`: a ghost layer needs a `lattice` or `perturbed` layout"
                        .into(),
                );
            }
        }
        Ok(())
    }

    /// Step 5, the time settings: a finite positive end time, at least one step,
    /// the solver's own checks of [`TimeSpec`], then the steady-state stop
    /// (positive tolerance, floor in [0, 1e6], divergence factor 0 or > 1).
    fn validate_time(&self) -> Result<(), String> {
        let t = &self.time;
        if !(t.t_end.is_finite() && t.t_end > 0.0) {
            return Err(format!(
                "field `time.t_end`: must be finite and > 0, got {}",
                t.t_end
            ));
        }
        if t.max_steps == 0 {
            return Err("field `time.max_steps`: must be >= 1".into());
        }
        t.validate()
            .map_err(|e| format!("field `{}", e.replacen(": ", "`: ", 1)))?;
        if let Some(s) = &t.steady {
            if !(s.tol.is_finite() && s.tol > 0.0) {
                return Err(format!(
                    "field `time.steady.tol`: must be > 0, got {}",
                    s.tol
                ));
            }
            if !(s.floor_ulps.is_finite() && s.floor_ulps >= 0.0 && s.floor_ulps <= 1e6) {
                return Err(format!(
                    "field `time.steady.floor_ulps`: must be in [0, 1e6], got {}",
                    s.floor_ulps
                ));
            }
            if !(s.diverge == 0.0 || (s.diverge.is_finite() && s.diverge > 1.0)) {
                return Err(format!(
                    "field `time.steady.diverge`: must be 0 (off) or a finite factor > 1, got {}",
                    s.diverge
                ));
            }
        }
        Ok(())
    }

    /// Step 6, the scheme settings: the solver's own checks of
    /// [`SchemeParams`], with the field named as a dotted path.
    fn validate_scheme(&self) -> Result<(), String> {
        self.scheme
            .validate()
            .map_err(|e| format!("field `{}", e.replacen(": ", "`: ", 1)))
    }
}

/// Checks that the numbers at field `name` are `len` finite numbers.
fn check_vec(name: &str, v: &[f64], len: usize) -> Result<(), String> {
    if v.len() != len {
        return Err(format!(
            "field `{name}`: needs {len} numbers, got {}",
            v.len()
        ));
    }
    if v.iter().any(|x| !x.is_finite()) {
        return Err(format!("field `{name}`: every number must be finite"));
    }
    Ok(())
}

/// Checks that field `name` is a conserved-variable state of dimension `d`
/// (`d + 2` finite numbers) with positive density (first) and pressure (last).
fn check_state(name: &str, v: &[f64], d: usize) -> Result<(), String> {
    let nstate = d + 2;
    check_vec(name, v, nstate)?;
    if v[0] <= 0.0 || v[nstate - 1] <= 0.0 {
        return Err(format!(
            "field `{name}`: density and pressure must be > 0, got rho = {}, p = {}",
            v[0],
            v[nstate - 1]
        ));
    }
    Ok(())
}

/// Checks a box of particles at `prefix` in dimension `d`: corners of `d`
/// finite numbers with `max` above `min` on every axis, and `d` counts in
/// 2..=100000000.
fn check_box(prefix: &str, min: &[f64], max: &[f64], n: &Count, d: usize) -> Result<(), String> {
    check_vec(&format!("{prefix}.min"), min, d)?;
    check_vec(&format!("{prefix}.max"), max, d)?;
    for k in 0..d {
        if max[k] <= min[k] {
            return Err(format!(
                "field `{prefix}.max`: must exceed `{prefix}.min` on every axis"
            ));
        }
    }
    let c = n.per_axis(d);
    if c.len() != d {
        return Err(format!(
            "field `{prefix}.n`: needs {d} counts, got {}",
            c.len()
        ));
    }
    if c.iter().any(|&x| !(2..=100_000_000).contains(&x)) {
        return Err(format!(
            "field `{prefix}.n`: counts must be in 2..=100000000, got {c:?}"
        ));
    }
    Ok(())
}
