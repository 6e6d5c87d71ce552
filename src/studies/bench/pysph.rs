//! The bench case `pysph`: our Sod runs beside PySPH's on the same layout
//! (issue 29). PySPH 1.0b2's own example `gas_dynamics.sod_shocktube` (640 | 80
//! equal-mass particles, the layout of the `sod` case) is run through the
//! external-solver contract (docs/external.md) by `studies/pysph/sod_bench.py`
//! with its Godunov SPH (`gsph`) and MAGMA2 (`magma2`) schemes, and our base
//! scheme, cubic MOOD with the paper's chain and with the robust preset on the
//! same scene, all on one thread to t = 0.2. Cost: CPU seconds of the run loop
//! per particle-step (PySPH's own timing of `solver.solve()`, compilation and
//! set-up excluded; ours: the time loop as the `sod` case times it, set-up
//! excluded), median of the repeats. Accuracy: L1 error of ρ against the exact
//! Riemann solution (the harness's measure, the same for both codes; ours from
//! one more run).
//!
//! The Python is `$SPHMOOD_PYSPH_PYTHON`, else `python3`; without PySPH the
//! case is skipped and the report says why.

use super::{CaseSetup, Kind, Steps, measure, sod_scene};
use crate::harness::analysis::median;
use crate::harness::case::run_case;
use crate::harness::external::External;
use crate::harness::run::{ExternalRun, RunOptions};
use crate::scene::{Scene, setup};
use crate::solver::exec::Exec;
use serde::Serialize;
use std::path::{Path, PathBuf};

/// The environment variable naming the Python with PySPH.
pub const PYTHON_VAR: &str = "SPHMOOD_PYSPH_PYTHON";

/// The PySPH schemes run, with the name of the series.
const SCHEMES: [&str; 2] = ["gsph", "magma2"];

/// One series of the comparison.
#[derive(Clone, Debug, Serialize)]
pub struct Row {
    /// `sphmood` or `PySPH <version>`.
    pub code: String,
    /// The scheme.
    pub scheme: String,
    /// Moving particles.
    pub particles: usize,
    /// Steps to t = 0.2.
    pub steps: u64,
    /// CPU seconds of each repeat's run loop.
    pub run_cpu_s: Vec<f64>,
    /// Median CPU µs per particle-step.
    pub cpu_us_per_particle_step: f64,
    /// L1 error of the density at t = 0.2.
    pub l1_rho: Option<f64>,
}

/// The case's result: the rows, or why it was skipped.
#[derive(Clone, Debug, Serialize)]
pub struct Section {
    /// The Python used (or tried).
    pub python: String,
    /// PySPH's version, if found.
    pub version: Option<String>,
    /// Why the case did not run (`rows` empty).
    pub skipped: Option<String>,
    /// Ours, then PySPH's.
    pub rows: Vec<Row>,
    /// 1-minute load average before and after.
    pub load_1min: [Option<f64>; 2],
    /// The `--set` overrides of our runs.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub sets: Vec<String>,
}

/// The Python to use and PySPH's version, or why there is none.
fn find_pysph(python: &str) -> Result<String, String> {
    let o = std::process::Command::new(python)
        .args(["-c", "import pysph; print(pysph.__version__)"])
        .output()
        .map_err(|e| format!("cannot start `{python}`: {e}"))?;
    if !o.status.success() {
        let err = String::from_utf8_lossy(&o.stderr);
        let last = err.lines().last().unwrap_or("").trim().to_string();
        return Err(format!("`{python} -c 'import pysph'` failed: {last}"));
    }
    Ok(String::from_utf8_lossy(&o.stdout).trim().to_string())
}

/// The script that runs PySPH's example under the contract.
fn script() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("studies/pysph/sod_bench.py")
}

/// The scheme settings the comparison's rows name themselves, so `--set` may
/// not change them (a row labelled "paper chain" must run it).
pub const FIXED_SETTINGS: [&str; 3] = ["scheme.preset", "scheme.mood", "scheme.name"];

/// Refuses a `--set` of a setting in [`FIXED_SETTINGS`].
pub fn check_sets(sets: &[String]) -> Result<(), String> {
    for s in sets {
        let key = s.split('=').next().unwrap_or("").trim();
        if FIXED_SETTINGS.contains(&key) {
            return Err(format!(
                "--set {s}: the case pysph runs fixed schemes (base, cubic paper chain, cubic robust); leave {} to it, or leave pysph out of --cases",
                FIXED_SETTINGS.join(", ")
            ));
        }
    }
    Ok(())
}

/// Runs the comparison (one thread, `repeats` repeats per series) with the
/// scheme overrides `sets` on our runs; `work` holds the external runs' files.
pub fn section(repeats: usize, sets: &[String], work: &Path) -> Result<Section, String> {
    let python = std::env::var(PYTHON_VAR).unwrap_or_else(|_| "python3".into());
    let load0 = crate::harness::provenance::load_average().map(|l| l[0]);
    let mut s = Section {
        python: python.clone(),
        version: None,
        skipped: None,
        rows: Vec::new(),
        load_1min: [load0, None],
        sets: sets.to_vec(),
    };
    match find_pysph(&python) {
        Ok(v) => s.version = Some(v),
        Err(why) => {
            s.skipped = Some(format!(
                "{why} (set {PYTHON_VAR} to a Python with PySPH 1.0b2: docs/studies.md § Benchmark)"
            ));
            return Ok(s);
        }
    }
    let exec = Exec::with_threads(1)?;
    let ours: [(&str, usize, Option<&str>); 3] = [
        ("base (degree 0)", 0, None),
        ("cubic MOOD, paper chain", 3, None),
        ("cubic MOOD, robust preset", 3, Some("scheme.preset=robust")),
    ];
    for (name, degree, preset) in ours {
        let mut extra = sets.to_vec();
        extra.extend(preset.map(String::from));
        let scene = sod_scene(degree, &extra)?;
        s.rows.push(ours_row(name, &scene, repeats, &exec)?);
    }
    let version = s.version.clone().unwrap_or_default();
    for scheme in SCHEMES {
        let scene = sod_scene(0, &[])?;
        let cmd = format!(
            "OMP_NUM_THREADS=1 '{python}' '{}' {scheme} {{scene}} {{initial}} {{out}}",
            script().display()
        );
        let ext = std::sync::Arc::new(External::new(
            &cmd,
            Some(&format!("pysph-{scheme}")),
            3600.0,
        )?);
        let dir = work.join(format!("pysph-{scheme}"));
        let opts = RunOptions {
            external: Some(ExternalRun {
                solver: ext,
                dir: dir.clone(),
            }),
            ..Default::default()
        };
        let row = series(repeats, &format!("PySPH {version}"), scheme, || {
            let out = run_case(&scene, &opts)?;
            if let Some(f) = &out.summary.failure {
                return Err(f.clone());
            }
            let cpu = run_cpu(&dir.join("out/summary.json"))?;
            Ok((out, cpu))
        })?;
        s.rows.push(row);
    }
    s.load_1min[1] = crate::harness::provenance::load_average().map(|l| l[0]);
    Ok(s)
}

/// Our series on `scene`: the cost timed as the `sod` case times it (the time
/// loop only, [`measure`]), the L1 ρ of one more run through [`run_case`].
fn ours_row(name: &str, scene: &Scene, repeats: usize, exec: &Exec) -> Result<Row, String> {
    eprintln!("bench: pysph comparison, sphmood {name} …");
    exec.install(|| {
        let particles = setup::build::<1>(scene, None)?;
        let (m, _) = measure(
            CaseSetup {
                kind: Kind::Pysph,
                case: name.into(),
                scene: scene.clone(),
                particles,
                warmup: 0,
                steps: Steps::ToEnd,
                repeats: repeats.max(1),
                n_axis: None,
                exec: exec.clone(),
            },
            false,
        )?;
        let opts = RunOptions {
            exec: exec.clone(),
            ..Default::default()
        };
        let out = run_case(scene, &opts)?;
        if let Some(f) = &out.summary.failure {
            return Err(format!("sphmood {name}: {f}"));
        }
        if out.summary.steps != m.steps {
            return Err(format!(
                "sphmood {name}: the measured runs took {} steps, the measured-error run {}",
                m.steps, out.summary.steps
            ));
        }
        Ok(Row {
            code: "sphmood".into(),
            scheme: name.into(),
            particles: m.particles,
            steps: m.steps,
            cpu_us_per_particle_step: m
                .cpu_us_per_particle_step
                .ok_or("getrusage failed: no CPU time")?,
            run_cpu_s: m.repeat_cpu_s,
            l1_rho: out
                .errors
                .get("rho")
                .map(|n| n.l1)
                .filter(|x| x.is_finite()),
        })
    })
}

/// `repeats` runs of one series: the median CPU per particle-step, the first
/// run's L1 ρ; every repeat must take the same steps.
fn series(
    repeats: usize,
    code: &str,
    scheme: &str,
    mut run: impl FnMut() -> Result<(crate::harness::case::CaseOutput, f64), String>,
) -> Result<Row, String> {
    let mut cpus = Vec::new();
    let mut first: Option<(u64, usize, Option<f64>)> = None;
    for r in 0..repeats.max(1) {
        eprintln!(
            "bench: pysph comparison, {code} {scheme}, repeat {} …",
            r + 1
        );
        let (out, cpu) = run()?;
        if let Some(f) = &out.summary.failure {
            return Err(format!("{code} {scheme}: {f}"));
        }
        let steps = out.summary.steps;
        match first {
            None => {
                let l1 = out
                    .errors
                    .get("rho")
                    .map(|n| n.l1)
                    .filter(|x| x.is_finite());
                first = Some((steps, out.summary.particles, l1));
            }
            Some((k, _, _)) if k != steps => {
                return Err(format!(
                    "{code} {scheme}: repeat {} took {steps} steps, repeat 1 {k}",
                    r + 1
                ));
            }
            Some(_) => {}
        }
        cpus.push(cpu);
    }
    let (steps, particles, l1_rho) = first.ok_or("no repeats")?;
    let ps = (particles as u64 * steps).max(1) as f64;
    Ok(Row {
        code: code.into(),
        scheme: scheme.into(),
        particles,
        steps,
        cpu_us_per_particle_step: 1e6 * median(&cpus) / ps,
        run_cpu_s: cpus,
        l1_rho,
    })
}

/// The run loop's CPU seconds that `sod_bench.py` wrote beside the contract's
/// fields of `summary.json`.
fn run_cpu(path: &Path) -> Result<f64, String> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let v: serde_json::Value =
        serde_json::from_str(&text).map_err(|e| format!("{}: {e}", path.display()))?;
    v["run_cpu_s"]
        .as_f64()
        .filter(|x| x.is_finite() && *x >= 0.0)
        .ok_or_else(|| {
            format!(
                "{}: field `run_cpu_s`: a number >= 0 is required",
                path.display()
            )
        })
}
