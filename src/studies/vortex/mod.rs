//! The isentropic-vortex convergence study (issue 18; docs/studies.md): Shu's
//! vortex (strength 5, γ = 1.4, background `ρ = p = T = 1`) on `[−5, 5]²`,
//! measured against its exact solution (`sphmood_reference::vortex`) at `t = 2`.
//!
//! Two kinds of case: **Eulerian** particles with the vortex carried by the
//! background velocity (1, 1) and a ghost frame that holds the exact solution at
//! each Runge–Kutta stage's time (`studies/scenes/vortex.json`), and
//! **Lagrangian** particles with the vortex at rest, which turns and shears the
//! lattice (`studies/scenes/vortex-lagrangian.json`). Every degree of the study
//! file, MOOD on and off (degree 0 once: MOOD is idle there), on lattices of
//! `n × n` particles, with the scene's (paper) preset; and the degrees of
//! `robust_degrees` with `scheme.preset = "robust"`, MOOD on and off (issue 26). Errors: volume-weighted L1 and L2 of ρ and the L2 of the
//! relative entropy deviation (eq. 17); orders: least squares of `ln E` against
//! `ln h`, `h ∝ N^(−1/2)`, with Student's 95 % interval. The gate: the L2(ρ)
//! order of the study file's gated series (Eulerian; preset, degree and MOOD
//! setting of `gates`: robust, degree 1, MOOD on) over its quick lattices is
//! in `[gates.order_min, gates.order_max]`.

mod report;
use report::write_outputs;

use crate::harness::StoredCase;
use crate::harness::analysis::{LsqOrder, fmt_opt};
use crate::harness::convergence::{
    CommonArgs, FieldChecks, Plan, Ran, measured, pairwise_orders, read_study_file, series_order,
};
use crate::harness::provenance::Provenance;
use crate::harness::sweep::{missing_note, report_complete};
use crate::solver::settings::Preset;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// Command-line options of `study vortex`.
#[derive(clap::Args, Debug, Clone)]
pub struct Args {
    /// Gate, quick, fresh, study file, output, lattices, overrides and the sweep options.
    #[command(flatten)]
    pub common: CommonArgs,
    /// Only these case kinds (default: the study file's): `eulerian`,
    /// `lagrangian`, `perturbed-A` (Eulerian on the `perturbed` layout,
    /// amplitude A spacings, seed 1).
    #[arg(long, value_delimiter = ',', value_parser = parse_kind)]
    pub kinds: Option<Vec<String>>,
}

fn parse_kind(s: &str) -> Result<String, String> {
    if valid_kind(s) {
        Ok(s.to_string())
    } else {
        Err(format!("{KINDS_ALLOWED}, got `{s}`"))
    }
}

/// Gate thresholds (in the study file).
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Gates {
    /// Preset of the gated series (default `paper`, the scene's).
    #[serde(default, skip_serializing_if = "Preset::is_default")]
    pub preset: Preset,
    /// Degree gated (Eulerian kind).
    pub degree: usize,
    /// MOOD setting of the gated series.
    pub mood: bool,
    /// Least-squares L2(ρ) order over the quick lattices must be ≥ this.
    pub order_min: f64,
    /// … and ≤ this (an order far above nominal is a broken error measure).
    pub order_max: f64,
}

/// The study file `studies/vortex.json` (format in `docs/studies.md`).
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct StudyFile {
    /// Scene of the Eulerian (advected) kind.
    pub eulerian_scene: String,
    /// Scene of the Lagrangian (at rest) kind.
    pub lagrangian_scene: String,
    /// Kinds run by default (`eulerian`, `lagrangian`).
    pub kinds: Vec<String>,
    /// Lattice sizes per axis (N = n²).
    pub resolutions: Vec<usize>,
    /// Lattices of the quick variant (and of the gate).
    pub quick_resolutions: Vec<usize>,
    /// Degrees to run.
    pub degrees: Vec<usize>,
    /// Degrees also run with `scheme.preset = "robust"`, MOOD on and off
    /// (each in 1..=3; default none).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub robust_degrees: Vec<usize>,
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
        if f.robust_degrees.iter().any(|&d| d == 0 || d > 3) {
            return Err(check.error(
                "robust_degrees",
                format!(
                    "each must be in 1..=3 (degree 0 has no MOOD to tune), got {:?}",
                    f.robust_degrees
                ),
            ));
        }
        if f.kinds.is_empty() || f.kinds.iter().any(|k| !valid_kind(k)) {
            return Err(check.error("kinds", format!("{KINDS_ALLOWED}, got {:?}", f.kinds)));
        }
        if f.gates.degree > 3 {
            return Err(check.error(
                "gates.degree",
                format!("must be in 0..=3, got {}", f.gates.degree),
            ));
        }
        let (gated, field) = if f.gates.preset == Preset::Robust {
            (&f.robust_degrees, "robust_degrees")
        } else {
            (&f.degrees, "degrees")
        };
        if !gated.contains(&f.gates.degree) {
            return Err(check.error(
                "gates.degree",
                format!(
                    "the gated degree {} must be one of `{field}` ({gated:?}) for the {} preset",
                    f.gates.degree,
                    if f.gates.preset == Preset::Robust {
                        "robust"
                    } else {
                        "paper"
                    }
                ),
            ));
        }
        check.finite("gates.order_min", f.gates.order_min)?;
        check.order_max(
            "gates.order_max",
            f.gates.order_max,
            "gates.order_min",
            f.gates.order_min,
        )?;
        Ok(f)
    }
}

/// One case.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Row {
    /// `eulerian` (advected by (1, 1)) or `lagrangian` (at rest).
    pub kind: String,
    /// Degree.
    pub degree: usize,
    /// MOOD on (always false at degree 0, where it is idle).
    pub mood: bool,
    /// Run with `scheme.preset = "robust"` (else the scene's preset, `paper`).
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub robust: bool,
    /// Particles per axis.
    pub n_axis: usize,
    /// Particles (N = n²).
    pub n: usize,
    /// L1 error of ρ (`None` if the run failed).
    pub rho_l1: Option<f64>,
    /// L2 error of ρ.
    pub rho_l2: Option<f64>,
    /// L2 error of the relative entropy deviation (eq. 17).
    pub entropy_l2: Option<f64>,
    /// Pairwise order of L2(ρ) against the previous lattice (eq. 18).
    pub order_rho_l2: Option<f64>,
    /// The stored case.
    pub case: StoredCase,
}

/// Least-squares orders of one series (kind, degree, MOOD).
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Fit {
    /// Kind.
    pub kind: String,
    /// Degree.
    pub degree: usize,
    /// MOOD on.
    pub mood: bool,
    /// The robust preset's series.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub robust: bool,
    /// Order of L1(ρ) over the sweep.
    pub rho_l1: Option<LsqOrder>,
    /// Order of L2(ρ) over the sweep.
    pub rho_l2: Option<LsqOrder>,
    /// Order of the L2 entropy error over the sweep.
    pub entropy_l2: Option<LsqOrder>,
    /// Order of L2(ρ) over the quick lattices (the gate's).
    pub rho_l2_quick: Option<LsqOrder>,
}

/// A gate failure.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct GateFailure {
    /// What was checked.
    pub check: String,
    /// Measured value (None if not measurable).
    pub measured: Option<f64>,
    /// Threshold.
    pub threshold: f64,
}

/// `results.json`.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Results {
    /// The study file as run.
    pub study: StudyFile,
    /// Lattices run (per axis).
    pub resolutions: Vec<usize>,
    /// Kinds run.
    pub kinds: Vec<String>,
    /// Overrides applied to every case.
    pub sets: Vec<String>,
    /// The `--out` directory given on the command line, if any.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub out_arg: Option<String>,
    /// Whether `--quick` was given: the "Generated by" line names `--quick` only
    /// then (lattices equal to the quick ones but given with `--resolutions`
    /// are named as such, since `--quick` also moves the default output).
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub quick: bool,
    /// Every case.
    pub rows: Vec<Row>,
    /// Orders per series.
    pub fits: Vec<Fit>,
    /// Gate failures (empty = pass); `None` when the gate's cases were not run.
    pub gate_failures: Option<Vec<GateFailure>>,
    /// Total wall time of the cases, seconds.
    pub total_wall_s: f64,
    /// Solver source hash.
    pub solver_hash: String,
    /// Provenance.
    pub provenance: Provenance,
    /// An external program's series (`--external`), if one was given.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub external: Option<ExternalSeries>,
}

/// An external program's cases (docs/external.md), measured as the built-in
/// ones are; their rows carry degree 0 and MOOD off, which mean nothing here.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct ExternalSeries {
    /// The series' name.
    pub name: String,
    /// Its options, as the "Generated by" line shows them.
    pub flags: String,
    /// Its cases, kind by kind, lattices in order.
    pub rows: Vec<Row>,
    /// Least-squares order of L2(ρ) over the sweep, per kind run.
    pub rho_l2: Vec<(String, Option<LsqOrder>)>,
}

/// A series: kind, degree, MOOD on, robust preset.
type Key = (String, usize, bool, bool);

/// The series of the study file, in order: every degree with the scene's
/// preset (MOOD on then off; degree 0 once), then every robust degree (MOOD
/// on then off): `(degree, mood, robust)`.
pub(crate) fn series(study: &StudyFile) -> Vec<(usize, bool, bool)> {
    let mut out = Vec::new();
    for &d in &study.degrees {
        for mood in mood_settings(d) {
            out.push((d, mood, false));
        }
    }
    for &d in &study.robust_degrees {
        for mood in [true, false] {
            out.push((d, mood, true));
        }
    }
    out
}

/// The degree that keys an external program's cases in the plan.
const EXTERNAL: usize = usize::MAX;

/// The MOOD settings run at degree `d`: on and off (only off at degree 0).
fn mood_settings(d: usize) -> Vec<bool> {
    if d == 0 {
        vec![false]
    } else {
        vec![true, false]
    }
}

/// Runs the study; `Ok(false)` when the gate was asked for and failed, or
/// `--report` found cases missing.
pub fn run(args: &Args) -> Result<bool, String> {
    let c = &args.common;
    let study = StudyFile::load(&c.study_path("vortex"))?;
    c.check_sets(&[
        "particles.n",
        "scheme.degree",
        "scheme.mood",
        "scheme.preset",
        "particles",
        "motion",
    ])?;
    let res = c.lattices(&study.quick_resolutions, &study.resolutions)?;
    let kinds = args.kinds.clone().unwrap_or_else(|| study.kinds.clone());
    let ext = c.external_solver()?;
    let out = c.out_dir("vortex", ext.as_deref());
    let (plan, skipped) = plan_cases(&study, &kinds, &res, c, ext.as_ref())?;
    let Some(Ran {
        points, missing, ..
    }) = plan.drive("vortex", &c.sweep, c.fresh, None)?
    else {
        return Ok(true);
    };
    let (ext_points, points): (Vec<_>, Vec<_>) =
        points.into_iter().partition(|p| p.key.1 == EXTERNAL);
    let external = ext.as_ref().map(|x| ExternalSeries {
        name: x.name.to_string(),
        flags: c.external.flags(),
        rows: rows_of(ext_points),
        rho_l2: Vec::new(),
    });
    std::fs::create_dir_all(&out).map_err(|e| format!("{}: {e}", out.display()))?;
    let rows = rows_of(points);
    let external = external.map(|mut e| {
        for r in &mut e.rows {
            r.degree = 0;
        }
        e.rho_l2 = kinds
            .iter()
            .filter(|k| e.rows.iter().any(|r| &r.kind == *k))
            .map(|k| {
                let pts: Vec<(usize, Option<f64>)> = e
                    .rows
                    .iter()
                    .filter(|r| &r.kind == k)
                    .map(|r| (r.n, r.rho_l2))
                    .collect();
                (k.clone(), series_order(&pts))
            })
            .collect();
        e
    });
    let mut fits = Vec::new();
    for kind in &kinds {
        for (d, mood, robust) in series(&study) {
            let r: Vec<&Row> = rows
                .iter()
                .filter(|r| {
                    &r.kind == kind && r.degree == d && r.mood == mood && r.robust == robust
                })
                .collect();
            let col = |f: fn(&Row) -> Option<f64>| -> Vec<(usize, Option<f64>)> {
                r.iter().map(|x| (x.n, f(x))).collect()
            };
            let quick: Vec<(usize, Option<f64>)> = r
                .iter()
                .filter(|x| study.quick_resolutions.contains(&x.n_axis))
                .map(|x| (x.n, x.rho_l2))
                .collect();
            let rho_l2_quick = (quick.len() == study.quick_resolutions.len())
                .then(|| series_order(&quick))
                .flatten();
            fits.push(Fit {
                kind: kind.clone(),
                degree: d,
                mood,
                robust,
                rho_l1: series_order(&col(|x| x.rho_l1)),
                rho_l2: series_order(&col(|x| x.rho_l2)),
                entropy_l2: series_order(&col(|x| x.entropy_l2)),
                rho_l2_quick,
            });
        }
    }
    let gate_failures = gate(&study, &kinds, &res, &fits);
    let results = Results {
        study: study.clone(),
        resolutions: res.clone(),
        kinds: kinds.clone(),
        sets: c.sets.clone(),
        out_arg: c.out.as_ref().map(|p| p.display().to_string()),
        quick: c.quick,
        total_wall_s: rows.iter().map(|r| r.case.summary.wall_s).sum::<f64>()
            + external
                .iter()
                .flat_map(|e| &e.rows)
                .map(|r| r.case.summary.wall_s)
                .sum::<f64>(),
        rows,
        fits,
        gate_failures,
        solver_hash: crate::harness::SOLVER_HASH.to_string(),
        provenance: Provenance::collect(rayon::current_num_threads()),
        external,
    };
    let mut note = String::new();
    if let Some(x) = &ext {
        note += &crate::harness::external::report_section(x, &skipped);
    }
    note += &missing_note("vortex", &missing);
    write_outputs(&out, &results, c.gate, &note)?;
    eprintln!("wrote {}", out.join("report.md").display());
    if !report_complete(&missing) {
        return Ok(false);
    }
    if c.gate {
        match &results.gate_failures {
            None => {
                eprintln!(
                    "gate: cannot be checked: it needs the eulerian kind, degree {} and the lattices {:?}",
                    study.gates.degree, study.quick_resolutions
                );
                return Ok(false);
            }
            Some(f) if f.is_empty() => eprintln!("gate: PASS (2 checks)"),
            Some(f) => {
                for g in f {
                    eprintln!(
                        "gate: FAIL {}: measured {}, threshold {}",
                        g.check,
                        fmt_opt(g.measured, 4),
                        g.threshold
                    );
                }
                return Ok(false);
            }
        }
    }
    Ok(true)
}

/// The id of a case (and, without `-n<n>`, of its series in results.json):
/// `vortex-<kind>[-robust]-d<degree>-<mood|nomood>-n<n>`.
pub(crate) fn case_slug(kind: &str, d: usize, mood: bool, robust: bool, n: usize) -> String {
    format!(
        "vortex-{kind}{}-d{d}-{}-n{n}",
        if robust { "-robust" } else { "" },
        if mood { "mood" } else { "nomood" }
    )
}

/// What a kind may be, for error messages.
pub(crate) const KINDS_ALLOWED: &str = "each must be `eulerian`, `lagrangian` or `perturbed-A` (Eulerian particles moved by the `perturbed` layout, amplitude A in (0, 0.5) spacings written without trailing zeros, seed 1)";

/// The amplitude of a `perturbed-A` kind.
fn perturbation(kind: &str) -> Option<f64> {
    let a: f64 = kind.strip_prefix("perturbed-")?.parse().ok()?;
    // One spelling per amplitude (`perturbed-0.1`, not `perturbed-0.10`), so
    // that one amplitude is one set of case ids.
    (a > 0.0 && a < 0.5 && format!("perturbed-{a}") == kind).then_some(a)
}

/// A kind the study can run.
pub(crate) fn valid_kind(kind: &str) -> bool {
    kind == "eulerian" || kind == "lagrangian" || perturbation(kind).is_some()
}

/// The scene of a kind (a `perturbed-A` kind is the Eulerian scene).
fn scene_of<'a>(study: &'a StudyFile, kind: &str) -> &'a String {
    if kind == "lagrangian" {
        &study.lagrangian_scene
    } else {
        &study.eulerian_scene
    }
}

/// The overrides a kind adds to its scene: the layout of a `perturbed-A` kind.
fn kind_sets(kind: &str) -> Vec<String> {
    match perturbation(kind) {
        Some(a) => vec![
            "particles.layout=\"perturbed\"".into(),
            format!("particles.amplitude={a}"),
            "particles.seed=1".into(),
        ],
        None => Vec::new(),
    }
}

/// The cases: series by series (kind, degree, MOOD on then off), lattices in
/// order; with an external program, its cases after them (the built-in ones
/// then shown beside it), and the cases it cannot be given (id and why).
fn plan_cases(
    study: &StudyFile,
    kinds: &[String],
    res: &[usize],
    c: &CommonArgs,
    ext: Option<&std::sync::Arc<crate::harness::external::External>>,
) -> Result<(Plan<Key>, Vec<(String, String)>), String> {
    let mut plan = Plan::default();
    for kind in kinds {
        let scene = scene_of(study, kind);
        for (d, mood, robust) in series(study) {
            for &n in res {
                let mut sets = vec![format!("scheme.degree={d}"), format!("scheme.mood={mood}")];
                sets.extend(kind_sets(kind));
                if robust {
                    sets.push("scheme.preset=\"robust\"".into());
                }
                plan.push(
                    (kind.clone(), d, mood, robust),
                    n,
                    &case_slug(kind, d, mood, robust, n),
                    scene,
                    sets,
                    &c.sets,
                )?;
            }
        }
    }
    let mut skipped = Vec::new();
    if let Some(x) = ext {
        for kind in kinds {
            for &n in res {
                let key = (kind.clone(), EXTERNAL, false, false);
                let slug = format!("vortex-{kind}-n{n}");
                plan.push_external(
                    key,
                    n,
                    &slug,
                    scene_of(study, kind),
                    &c.sets,
                    x,
                    &mut skipped,
                )?;
            }
        }
        if plan.cases.iter().all(|p| p.external.is_none()) {
            return Err(format!(
                "--external: every case of the vortex study was refused ({}); the Eulerian vortex's boundary follows the exact solution in time — run `--kinds lagrangian`",
                skipped
                    .first()
                    .map(|(_, why)| why.as_str())
                    .unwrap_or("no case")
            ));
        }
    }
    Ok((plan, skipped))
}

/// The rows of the cases at hand: errors and pairwise orders of L2(ρ).
fn rows_of(points: Vec<crate::harness::convergence::Point<Key>>) -> Vec<Row> {
    let rho: Vec<(Key, usize, Option<f64>)> = points
        .iter()
        .map(|p| {
            let nn = p.n_axis * p.n_axis;
            (p.key.clone(), nn, measured(&p.case, |c| c.l2("rho")))
        })
        .collect();
    let orders = pairwise_orders(&rho);
    points
        .into_iter()
        .zip(rho.into_iter().zip(orders))
        .map(|(p, ((_, nn, rho_l2), order))| {
            let (kind, degree, mood, robust) = p.key;
            Row {
                kind,
                degree,
                mood,
                robust,
                n_axis: p.n_axis,
                n: nn,
                rho_l1: measured(&p.case, |c| c.l1("rho")),
                rho_l2,
                entropy_l2: measured(&p.case, |c| c.l2("entropy")),
                order_rho_l2: order,
                case: p.case,
            }
        })
        .collect()
}

/// The gate: the least-squares L2(ρ) order of the gated series (preset, degree
/// and MOOD setting of `gates`, Eulerian particles) over the quick lattices is at
/// least `gates.order_min` and at most `gates.order_max` (an order far above
/// nominal is a broken error measure); `None` when those cases were not run.
pub fn gate(
    study: &StudyFile,
    kinds: &[String],
    res: &[usize],
    fits: &[Fit],
) -> Option<Vec<GateFailure>> {
    let d = study.gates.degree;
    let robust = study.gates.preset == Preset::Robust;
    let degrees = if robust {
        &study.robust_degrees
    } else {
        &study.degrees
    };
    if !kinds.iter().any(|k| k == "eulerian")
        || !degrees.contains(&d)
        || !study.quick_resolutions.iter().all(|n| res.contains(n))
    {
        return None;
    }
    let mut out = Vec::new();
    let mood = study.gates.mood && d > 0;
    {
        let m = fits
            .iter()
            .find(|f| f.kind == "eulerian" && f.degree == d && f.mood == mood && f.robust == robust)
            .and_then(|f| f.rho_l2_quick)
            .map(|o| o.order);
        let check = format!(
            "eulerian{} degree {d} MOOD {}: L2(rho) LSQ order over the lattices {:?}",
            if robust { " robust" } else { "" },
            if mood { "on" } else { "off" },
            study.quick_resolutions
        );
        if m.is_none_or(|m| m < study.gates.order_min) {
            out.push(GateFailure {
                check: check.clone(),
                measured: m,
                threshold: study.gates.order_min,
            });
        }
        if let Some(m) = m.filter(|&m| m > study.gates.order_max) {
            out.push(GateFailure {
                check: format!("{check} <= max (above it the error measure is suspect)"),
                measured: Some(m),
                threshold: study.gates.order_max,
            });
        }
    }
    Some(out)
}

/// A kind's label in a figure title (shorter than [`label`]).
fn figure_label(kind: &str) -> String {
    match perturbation(kind) {
        Some(a) => format!("Eulerian, perturbed up to {a} spacings"),
        None => label(kind),
    }
}

fn label(kind: &str) -> String {
    match (kind, perturbation(kind)) {
        ("eulerian", _) => "Eulerian particles, vortex advected by (1, 1)".into(),
        (_, Some(a)) => format!(
            "Eulerian particles perturbed by up to {a} spacings (seed 1), vortex advected by (1, 1)"
        ),
        _ => "Lagrangian particles, vortex at rest".into(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn study() -> StudyFile {
        StudyFile::load(
            &Path::new(env!("CARGO_MANIFEST_DIR"))
                .join("studies")
                .join("vortex.json"),
        )
        .unwrap()
    }

    fn fit(kind: &str, d: usize, mood: bool, robust: bool, order: f64) -> Fit {
        let o = LsqOrder {
            order,
            intercept: 0.0,
            std_error: None,
            ci95: None,
            points: 3,
            r_squared: None,
        };
        Fit {
            kind: kind.into(),
            degree: d,
            mood,
            robust,
            rho_l1: None,
            rho_l2: None,
            entropy_l2: None,
            rho_l2_quick: Some(o),
        }
    }

    #[test]
    fn the_gate_checks_the_eulerian_series_of_the_study_file() {
        let mut s = study();
        assert_eq!(
            (s.gates.preset, s.gates.degree, s.gates.mood),
            (Preset::Robust, 1, true)
        );
        let k = vec!["eulerian".to_string()];
        let res = s.quick_resolutions.clone();
        // The robust MOOD-on series decides; the paper preset's does not stand in.
        let good = vec![
            fit("eulerian", 1, true, false, 0.3),
            fit("eulerian", 1, true, true, 1.9),
            fit("eulerian", 1, false, true, 1.5),
        ];
        assert_eq!(gate(&s, &k, &res, &good).unwrap().len(), 0);
        let bad = vec![
            fit("eulerian", 1, true, false, 2.0),
            fit("eulerian", 1, true, true, 1.5),
            fit("eulerian", 1, false, true, 2.0),
        ];
        let f = gate(&s, &k, &res, &bad).unwrap();
        assert_eq!(f.len(), 1);
        assert!(
            f[0].check.contains("robust degree 1 MOOD on"),
            "{}",
            f[0].check
        );
        assert_eq!(f[0].measured, Some(1.5));
        // Gating the paper preset with MOOD off: that series decides.
        s.gates.preset = Preset::Paper;
        s.gates.mood = false;
        let paper = vec![
            fit("eulerian", 1, false, false, 1.9),
            fit("eulerian", 1, true, true, 0.5),
        ];
        assert_eq!(gate(&s, &k, &res, &paper).unwrap().len(), 0);
        assert_eq!(gate(&s, &k, &res, &bad).unwrap().len(), 1);
        // A Lagrangian fit does not stand in for the Eulerian one.
        let other = vec![fit("lagrangian", 1, false, false, 2.0)];
        assert_eq!(gate(&s, &k, &res, &other).unwrap().len(), 1);
        // Above the upper bound: a failure of its own.
        let high = vec![fit("eulerian", 1, false, false, s.gates.order_max + 0.5)];
        let f = gate(&s, &k, &res, &high).unwrap();
        assert_eq!(f.len(), 1);
        assert!(f[0].check.contains("<= max"), "{}", f[0].check);
        assert_eq!(f[0].threshold, s.gates.order_max);
        // Without the Eulerian kind, a lattice of the gate, or (robust) the
        // degree among the robust degrees, it cannot be checked.
        assert!(gate(&s, &["lagrangian".to_string()], &res, &paper).is_none());
        assert!(gate(&s, &k, &[32, 48], &paper).is_none());
        s.gates.preset = Preset::Robust;
        s.robust_degrees = vec![2, 3];
        assert!(gate(&s, &k, &res, &good).is_none());
    }

    #[test]
    fn robust_degrees_are_checked_and_add_their_series() {
        let dir = std::env::temp_dir().join(format!("sphmood-vortex-sf-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let base = std::fs::read_to_string(
            Path::new(env!("CARGO_MANIFEST_DIR"))
                .join("studies")
                .join("vortex.json"),
        )
        .unwrap();
        let bad = base.replace(
            "\"robust_degrees\": [1, 2, 3]",
            "\"robust_degrees\": [0, 1]",
        );
        assert_ne!(bad, base);
        let path = dir.join("vortex.json");
        std::fs::write(&path, &bad).unwrap();
        let e = StudyFile::load(&path).unwrap_err();
        assert!(e.contains("robust_degrees") && e.contains("1..=3"), "{e}");
        let four = base.replace("\"robust_degrees\": [1, 2, 3]", "\"robust_degrees\": [4]");
        std::fs::write(&path, &four).unwrap();
        let e = StudyFile::load(&path).unwrap_err();
        assert!(e.contains("robust_degrees") && e.contains("1..=3"), "{e}");
        let ungated = base.replace(
            "\"robust_degrees\": [1, 2, 3]",
            "\"robust_degrees\": [2, 3]",
        );
        std::fs::write(&path, &ungated).unwrap();
        let e = StudyFile::load(&path).unwrap_err();
        assert!(
            e.contains("gates.degree") && e.contains("robust_degrees"),
            "{e}"
        );
        let s = study();
        let series = series(&s);
        assert_eq!(series.iter().filter(|x| x.2).count(), 6);
        assert_eq!(series.iter().filter(|x| !x.2).count(), 7);
        assert_eq!(
            case_slug("eulerian", 3, false, true, 64),
            "vortex-eulerian-robust-d3-nomood-n64"
        );
        assert_eq!(
            case_slug("lagrangian", 1, true, false, 32),
            "vortex-lagrangian-d1-mood-n32"
        );
        std::fs::remove_dir_all(&dir).ok();
    }
}
