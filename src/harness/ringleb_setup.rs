//! What the Ringleb studies share (paper §4.1): the command line of `study
//! ringleb` (the lattice study of Table 1 and, with `--disorder`, the study on
//! perturbed particles) and the study file `studies/ringleb.json`.

use crate::harness::convergence::{CommonArgs, FieldChecks, read_study_file};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// The lattices of `--disorder` (per axis) unless `--resolutions` or `--quick`
/// says otherwise: the default of `--disorder-resolutions`.
pub const DISORDER_RESOLUTIONS: &str = "32,48,64,96,128";

/// Command-line options of `study ringleb`.
#[derive(clap::Args, Debug, Clone)]
pub struct Args {
    /// Gate, quick, fresh, study file, output, lattices, overrides and the sweep options.
    #[command(flatten)]
    pub common: CommonArgs,
    /// Also reuse finished cases computed by the solver with this source hash (an
    /// earlier version shown to give identical numbers); the report lists them.
    #[arg(long, value_name = "SOLVER_HASH")]
    pub reuse_code: Option<String>,
    /// Disordered particles: every degree on the `perturbed` layout for each of
    /// --amplitudes and --seeds, beside the lattice; report in reports/ringleb-disorder/.
    #[arg(long)]
    pub disorder: bool,
    /// With --disorder: offset amplitudes in spacings, each in (0, 0.5).
    #[arg(long, value_delimiter = ',', default_value = DISORDER_AMPLITUDES)]
    pub amplitudes: Vec<f64>,
    /// With --disorder: seeds of the offsets.
    #[arg(long, value_delimiter = ',', default_value = DISORDER_SEEDS)]
    pub seeds: Vec<u64>,
    /// With --disorder: only these degrees (default: the study file's).
    #[arg(long, value_delimiter = ',')]
    pub degrees: Option<Vec<usize>>,
    /// With --disorder: the lattices (per axis) unless --resolutions or --quick says otherwise.
    #[arg(long, value_delimiter = ',', default_value = DISORDER_RESOLUTIONS)]
    pub disorder_resolutions: Vec<usize>,
    /// With --disorder: the presets run as series (`paper`, `robust`; `scheme.preset`),
    /// each over every degree, amplitude, seed and lattice.
    #[arg(long, value_delimiter = ',', default_value = DISORDER_PRESETS)]
    pub presets: Vec<String>,
}

/// The series of `--disorder` unless `--presets` says otherwise: the default
/// of `--presets`.
pub const DISORDER_PRESETS: &str = "paper,robust";

/// The default of `--amplitudes` (spacings).
pub const DISORDER_AMPLITUDES: &str = "0.1,0.25";

/// The default of `--seeds`.
pub const DISORDER_SEEDS: &str = "1,2,3";

/// Refuses the options that only `--disorder` reads (`--amplitudes`, `--seeds`,
/// `--degrees`, `--disorder-resolutions`, `--presets`) when they differ from
/// their defaults on a lattice study, instead of ignoring them.
pub fn refuse_disorder_options(args: &Args) -> Result<(), String> {
    // A list differs from clap's default when its printed items do.
    fn differs<T: ToString>(v: &[T], default: &str) -> bool {
        !v.iter()
            .map(T::to_string)
            .eq(default.split(',').map(str::to_string))
    }
    let mut given = Vec::new();
    if differs(&args.amplitudes, DISORDER_AMPLITUDES) {
        given.push("--amplitudes");
    }
    if differs(&args.seeds, DISORDER_SEEDS) {
        given.push("--seeds");
    }
    if args.degrees.is_some() {
        given.push("--degrees");
    }
    if differs(&args.disorder_resolutions, DISORDER_RESOLUTIONS) {
        given.push("--disorder-resolutions");
    }
    if differs(&args.presets, DISORDER_PRESETS) {
        given.push("--presets");
    }
    if given.is_empty() {
        Ok(())
    } else {
        Err(format!(
            "{}: only with --disorder (the lattice study runs the study file's degrees with the scene's preset; use --resolutions for its lattices and --set scheme.preset=… for another preset)",
            given.join(", ")
        ))
    }
}

/// Gate thresholds (in the study file).
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Gates {
    /// Least-squares order of the base scheme over the sweep must be ≥ this.
    pub base_order_min: f64,
    /// … and ≤ this (an order far above nominal is a broken error measure).
    pub base_order_max: f64,
    /// Least-squares order of the linear scheme over the finest three levels must be ≥ this.
    pub linear_order_min: f64,
    /// … and ≤ this.
    pub linear_order_max: f64,
    /// The quadratic and cubic errors must not exceed the linear error at any N.
    pub higher_not_above_linear: bool,
}

/// The study file `studies/ringleb.json` (format in `docs/studies.md`).
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct StudyFile {
    /// Scene name or path.
    pub scene: String,
    /// Lattice sizes per axis (N = n²).
    pub resolutions: Vec<usize>,
    /// Lattices of the quick variant.
    pub quick_resolutions: Vec<usize>,
    /// Degrees to run (each with MOOD).
    pub degrees: Vec<usize>,
    /// MOOD on for degrees ≥ 1.
    pub mood: bool,
    /// Error measure: `entropy_l2` (eq. 17).
    pub error: String,
    /// Gate thresholds.
    pub gates: Gates,
    /// The reading of Table 1's series: `scheme.*` overrides (`--set` syntax)
    /// for what the paper leaves open — the MLS stencil radius and how the
    /// derivatives of eq. 15 are taken — applied to every case of the lattice
    /// study before the command line's `--set`s, not to the disorder study's.
    /// Empty: the solver's defaults.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub reading: Vec<String>,
}

impl StudyFile {
    /// Reads and checks a study file.
    pub fn load(path: &Path) -> Result<StudyFile, String> {
        let f: StudyFile = read_study_file(path)?;
        let check = FieldChecks(path);
        check.lattices("resolutions", &f.resolutions)?;
        check.lattices("quick_resolutions", &f.quick_resolutions)?;
        check.degrees("degrees", &f.degrees)?;
        if f.error != "entropy_l2" {
            return Err(check.error(
                "error",
                format!("only `entropy_l2` is supported, got `{}`", f.error),
            ));
        }
        check.finite("gates.base_order_min", f.gates.base_order_min)?;
        check.finite("gates.linear_order_min", f.gates.linear_order_min)?;
        check.order_max(
            "gates.base_order_max",
            f.gates.base_order_max,
            "gates.base_order_min",
            f.gates.base_order_min,
        )?;
        check.order_max(
            "gates.linear_order_max",
            f.gates.linear_order_max,
            "gates.linear_order_min",
            f.gates.linear_order_min,
        )?;
        for (k, set) in f.reading.iter().enumerate() {
            let field = format!("reading[{k}]");
            let key = set.split('=').next().unwrap_or("");
            if !set.contains('=') || !key.starts_with("scheme.") {
                return Err(check.error(
                    &field,
                    format!("needs `scheme.<setting>=<value>`, got `{set}`"),
                ));
            }
            if ["scheme.degree", "scheme.mood"].contains(&key) {
                return Err(check.error(
                    &field,
                    format!("`{key}` is what the study sweeps (fields `degrees`, `mood`)"),
                ));
            }
            crate::harness::named_scene(&f.scene, std::slice::from_ref(set))
                .map_err(|e| check.error(&field, e))?;
        }
        if f.reading.len() > 1 {
            crate::harness::named_scene(&f.scene, &f.reading)
                .map_err(|e| check.error("reading", format!("the entries together: {e}")))?;
        }
        Ok(f)
    }
}

/// Loads the study file of `args` and checks the overrides against what the
/// study sweeps (the perturbed layout too with `--disorder`).
pub fn prepare(args: &Args) -> Result<StudyFile, String> {
    let c = &args.common;
    let study = StudyFile::load(&c.study_path("ringleb"))?;
    let mut swept = vec!["particles.n", "scheme.degree", "scheme.mood", "particles"];
    if args.disorder {
        swept.extend(["particles.layout", "particles.amplitude", "particles.seed"]);
        if let Some(s) = c
            .sets
            .iter()
            .find(|s| s.split('=').next() == Some("scheme.preset"))
        {
            return Err(format!(
                "--set {s}: with --disorder the presets are series of the study; give --presets (allowed: paper, robust; default {DISORDER_PRESETS})"
            ));
        }
    }
    c.check_sets(&swept)?;
    Ok(study)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The shipped study file with `reading` replaced by `reading`.
    fn with_reading(name: &str, reading: serde_json::Value) -> Result<StudyFile, String> {
        let root = Path::new(env!("CARGO_MANIFEST_DIR"));
        let text = std::fs::read_to_string(root.join("studies/ringleb.json")).unwrap();
        let mut v: serde_json::Value = serde_json::from_str(&text).unwrap();
        v["reading"] = reading;
        v["scene"] = root
            .join("studies/scenes/ringleb.json")
            .display()
            .to_string()
            .into();
        let dir = std::env::temp_dir().join(format!("reading-{name}-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("ringleb.json");
        std::fs::write(&path, v.to_string()).unwrap();
        let r = StudyFile::load(&path);
        let _ = std::fs::remove_dir_all(&dir);
        r
    }

    #[test]
    fn reading_entries_are_checked_naming_the_file_and_entry() {
        let ok = with_reading("ok", serde_json::json!(["scheme.mls_radius=1.25"])).unwrap();
        assert_eq!(ok.reading, ["scheme.mls_radius=1.25"]);
        assert!(
            with_reading("empty", serde_json::json!([]))
                .unwrap()
                .reading
                .is_empty()
        );
        for (name, reading, says) in [
            (
                "bare",
                serde_json::json!(["mls_radius=1.25"]),
                "needs `scheme.<setting>=<value>`",
            ),
            (
                "noeq",
                serde_json::json!(["scheme.mls_radius"]),
                "needs `scheme.<setting>=<value>`",
            ),
            (
                "swept",
                serde_json::json!(["scheme.cfl=0.5", "scheme.degree=2"]),
                "what the study sweeps",
            ),
            (
                "range",
                serde_json::json!(["scheme.mls_radius=7"]),
                "mls_radius",
            ),
            (
                "unknown",
                serde_json::json!(["scheme.no_such=1"]),
                "no_such",
            ),
        ] {
            let e = with_reading(name, reading).unwrap_err();
            assert!(e.contains("ringleb.json: field `reading["), "{name}: {e}");
            assert!(e.contains(says), "{name}: {e}");
        }
        // Entries valid one by one but not together.
        let e = with_reading(
            "pair",
            serde_json::json!(["scheme.mls_support=1.5", "scheme.mls_radius=1.25"]),
        )
        .unwrap_err();
        assert!(e.contains("field `reading`: the entries together"), "{e}");
        // The entry index is the failing one's.
        let e = with_reading(
            "second",
            serde_json::json!(["scheme.cfl=0.5", "scheme.degree=2"]),
        )
        .unwrap_err();
        assert!(e.contains("`reading[1]`"), "{e}");
    }
}
