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
    #[arg(long, value_delimiter = ',', default_value = "0.1,0.25")]
    pub amplitudes: Vec<f64>,
    /// With --disorder: seeds of the offsets.
    #[arg(long, value_delimiter = ',', default_value = "1,2,3")]
    pub seeds: Vec<u64>,
    /// With --disorder: only these degrees (default: the study file's).
    #[arg(long, value_delimiter = ',')]
    pub degrees: Option<Vec<usize>>,
    /// With --disorder: the lattices (per axis) unless --resolutions or --quick says otherwise.
    #[arg(long, value_delimiter = ',', default_value = DISORDER_RESOLUTIONS)]
    pub disorder_resolutions: Vec<usize>,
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
    }
    c.check_sets(&swept)?;
    Ok(study)
}
