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
//! `n × n` particles. Errors: volume-weighted L1 and L2 of ρ and the L2 of the
//! relative entropy deviation (eq. 17); orders: least squares of `ln E` against
//! `ln h`, `h ∝ N^(−1/2)`, with Student's 95 % interval. The gate: the L2(ρ)
//! order of the study file's gated series (degree 1, Eulerian, MOOD off) over
//! its quick lattices is at least `gates.order_min`.

use crate::harness::analysis::{LsqOrder, fmt_opt};
use crate::harness::convergence::{
    self, CommonArgs, FieldChecks, NAMES, Plan, Ran, error_panel, error_series, footer,
    generated_by, measured, order_guide, out_flag, overrides_line, pairwise_orders,
    read_study_file, resolutions_flag, series_order, set_flags,
};
use crate::harness::provenance::Provenance;
use crate::harness::sweep::{missing_note, report_complete};
use crate::harness::{StoredCase, sci};
use crate::plot::{Figure, save};
use serde::{Deserialize, Serialize};
use std::fmt::Write as _;
use std::path::Path;

/// Command-line options of `study vortex`.
#[derive(clap::Args, Debug, Clone)]
pub struct Args {
    /// Gate, quick, fresh, study file, output, lattices, overrides and the sweep options.
    #[command(flatten)]
    pub common: CommonArgs,
    /// Only these case kinds (default: the study file's).
    #[arg(long, value_delimiter = ',', value_parser = ["eulerian", "lagrangian"])]
    pub kinds: Option<Vec<String>>,
}

/// Gate thresholds (in the study file).
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Gates {
    /// Degree gated (Eulerian kind).
    pub degree: usize,
    /// MOOD setting of the gated series.
    pub mood: bool,
    /// Least-squares L2(ρ) order over the quick lattices must be ≥ this.
    pub order_min: f64,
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
        if f.kinds.is_empty() || f.kinds.iter().any(|k| k != "eulerian" && k != "lagrangian") {
            return Err(check.error(
                "kinds",
                format!("each must be `eulerian` or `lagrangian`, got {:?}", f.kinds),
            ));
        }
        if f.gates.degree > 3 {
            return Err(check.error(
                "gates.degree",
                format!("must be in 0..=3, got {}", f.gates.degree),
            ));
        }
        check.finite("gates.order_min", f.gates.order_min)?;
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
}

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
        "particles",
        "motion",
    ])?;
    let res = c.lattices(&study.quick_resolutions, &study.resolutions)?;
    let kinds = args.kinds.clone().unwrap_or_else(|| study.kinds.clone());
    let out = c.out_dir("vortex");
    // Series by series: kind, degree, MOOD on then off; lattices in order.
    let mut plan = Plan::default();
    for kind in &kinds {
        let scene = if kind == "eulerian" {
            &study.eulerian_scene
        } else {
            &study.lagrangian_scene
        };
        for &d in &study.degrees {
            for mood in mood_settings(d) {
                for &n in &res {
                    plan.push(
                        (kind.clone(), d, mood),
                        n,
                        &format!(
                            "vortex-{kind}-d{d}-{}-n{n}",
                            if mood { "mood" } else { "nomood" }
                        ),
                        scene,
                        vec![format!("scheme.degree={d}"), format!("scheme.mood={mood}")],
                        &c.sets,
                    )?;
                }
            }
        }
    }
    let Some(Ran {
        points, missing, ..
    }) = plan.drive("vortex", &c.sweep, c.fresh, None)?
    else {
        return Ok(true);
    };
    std::fs::create_dir_all(&out).map_err(|e| format!("{}: {e}", out.display()))?;
    let rho: Vec<((String, usize, bool), usize, Option<f64>)> = points
        .iter()
        .map(|p| {
            let nn = p.n_axis * p.n_axis;
            (p.key.clone(), nn, measured(&p.case, |c| c.l2("rho")))
        })
        .collect();
    let orders = pairwise_orders(&rho);
    let rows: Vec<Row> = points
        .into_iter()
        .zip(rho.into_iter().zip(orders))
        .map(|(p, ((_, nn, rho_l2), order))| {
            let (kind, degree, mood) = p.key;
            Row {
                kind,
                degree,
                mood,
                n_axis: p.n_axis,
                n: nn,
                rho_l1: measured(&p.case, |c| c.l1("rho")),
                rho_l2,
                entropy_l2: measured(&p.case, |c| c.l2("entropy")),
                order_rho_l2: order,
                case: p.case,
            }
        })
        .collect();
    let mut fits = Vec::new();
    for kind in &kinds {
        for &d in &study.degrees {
            for mood in mood_settings(d) {
                let r: Vec<&Row> = rows
                    .iter()
                    .filter(|r| &r.kind == kind && r.degree == d && r.mood == mood)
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
                    rho_l1: series_order(&col(|x| x.rho_l1)),
                    rho_l2: series_order(&col(|x| x.rho_l2)),
                    entropy_l2: series_order(&col(|x| x.entropy_l2)),
                    rho_l2_quick,
                });
            }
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
        total_wall_s: rows.iter().map(|r| r.case.summary.wall_s).sum(),
        rows,
        fits,
        gate_failures,
        solver_hash: crate::harness::SOLVER_HASH.to_string(),
        provenance: Provenance::collect(rayon::current_num_threads()),
    };
    let note = missing_note("vortex", &missing);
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
            Some(f) if f.is_empty() => eprintln!("gate: PASS (1 check)"),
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

/// The gate: the least-squares L2(ρ) order of the gated series (degree and
/// MOOD setting of `gates`, Eulerian particles) over the quick lattices is at
/// least `gates.order_min`; `None` when those cases were not run.
pub fn gate(
    study: &StudyFile,
    kinds: &[String],
    res: &[usize],
    fits: &[Fit],
) -> Option<Vec<GateFailure>> {
    let d = study.gates.degree;
    if !kinds.iter().any(|k| k == "eulerian")
        || !study.degrees.contains(&d)
        || !study.quick_resolutions.iter().all(|n| res.contains(n))
    {
        return None;
    }
    let mut out = Vec::new();
    let mood = study.gates.mood && d > 0;
    {
        let m = fits
            .iter()
            .find(|f| f.kind == "eulerian" && f.degree == d && f.mood == mood)
            .and_then(|f| f.rho_l2_quick)
            .map(|o| o.order);
        if m.is_none_or(|m| m < study.gates.order_min) {
            out.push(GateFailure {
                check: format!(
                    "eulerian degree {d} MOOD {}: L2(rho) LSQ order over the lattices {:?}",
                    if mood { "on" } else { "off" },
                    study.quick_resolutions
                ),
                measured: m,
                threshold: study.gates.order_min,
            });
        }
    }
    Some(out)
}

fn label(kind: &str) -> &'static str {
    if kind == "eulerian" {
        "Eulerian particles, vortex advected by (1, 1)"
    } else {
        "Lagrangian particles, vortex at rest"
    }
}

fn write_outputs(out: &Path, r: &Results, gate: bool, note: &str) -> Result<(), String> {
    let mut csv = String::from(
        "kind,degree,mood,n_axis,n,rho_l1,rho_l2,entropy_l2,order_rho_l2,wall_s,steps\n",
    );
    let e = |x: Option<f64>| x.map(|v| format!("{v:.6e}")).unwrap_or("n/a".into());
    for row in &r.rows {
        let _ = writeln!(
            csv,
            "{},{},{},{},{},{},{},{},{},{:.3},{}",
            row.kind,
            row.degree,
            row.mood,
            row.n_axis,
            row.n,
            e(row.rho_l1),
            e(row.rho_l2),
            e(row.entropy_l2),
            fmt_opt(row.order_rho_l2, 4),
            row.case.summary.wall_s,
            row.case.summary.steps
        );
    }
    std::fs::write(out.join("results.csv"), csv).map_err(|e| e.to_string())?;
    let js = serde_json::to_string_pretty(r).map_err(|e| e.to_string())?;
    std::fs::write(out.join("results.json"), js + "\n").map_err(|e| e.to_string())?;
    for kind in &r.kinds {
        figure(out, r, kind)?;
    }
    std::fs::write(out.join("report.md"), markdown(r, gate) + note).map_err(|e| e.to_string())?;
    Ok(())
}

fn figure(out: &Path, r: &Results, kind: &str) -> Result<(), String> {
    let panel = |title: &str, ylabel: &str, f: fn(&Row) -> Option<f64>| {
        let mut series = Vec::new();
        let mut guides = Vec::new();
        // Colour: degree; filled circles: MOOD on; larger empty squares: MOOD off.
        for &d in &r.study.degrees {
            for mood in mood_settings(d) {
                let pts: Vec<(f64, f64)> = r
                    .rows
                    .iter()
                    .filter(|x| x.kind == kind && x.degree == d && x.mood == mood)
                    .filter_map(|x| f(x).map(|e| (x.n as f64, e)))
                    .collect();
                if pts.is_empty() {
                    continue;
                }
                let on = mood || d == 0;
                // Two grey guides: order 1 beside the base scheme, order 2
                // beside the unlimited linear scheme.
                if d == 0 {
                    guides.push(order_guide(1, series.len(), None));
                }
                if d == 1 && !mood {
                    guides.push(order_guide(2, series.len(), None));
                }
                let name = if d == 0 {
                    NAMES[0].to_string()
                } else {
                    format!("{} MOOD {}", NAMES[d], if mood { "on" } else { "off" })
                };
                series.push(error_series(name, pts.into_iter().unzip(), d, on));
            }
        }
        error_panel(title, ylabel, series, guides)
    };
    let fig = Figure {
        panels: vec![
            panel("L2 error of density", "L2(rho)", |x| x.rho_l2),
            panel("L2 entropy error (eq. 17)", "L2 entropy", |x| x.entropy_l2),
        ],
        columns: 2,
        panel_width: 720,
        panel_height: 560,
        title: Some(format!(
            "Isentropic vortex, t = 2: {}; triangles: order p in h, slope -p/2 in N",
            label(kind)
        )),
    };
    save(&fig, &out.join(format!("fig-{kind}"))).map_err(|e| e.to_string())?;
    Ok(())
}

fn lsq_text(o: &Option<LsqOrder>) -> String {
    convergence::lsq_text(o, 2, "(2 points)")
}

fn scheme_name(d: usize, mood: bool) -> String {
    if d == 0 {
        NAMES[0].to_string()
    } else {
        format!("{} {}", NAMES[d], if mood { "MOOD" } else { "no MOOD" })
    }
}

fn markdown(r: &Results, gate: bool) -> String {
    let mut m = String::new();
    let _ = writeln!(m, "# Isentropic vortex convergence study\n");
    let mut flags = resolutions_flag(
        &r.resolutions,
        &r.study.resolutions,
        r.quick.then_some(&r.study.quick_resolutions[..]),
    );
    if r.kinds != r.study.kinds {
        let _ = write!(flags, " --kinds {}", r.kinds.join(","));
    }
    flags.push_str(&set_flags(&r.sets));
    if gate {
        flags.push_str(" --gate");
    }
    flags.push_str(&out_flag(r.out_arg.as_deref()));
    m.push_str(&generated_by("vortex", &flags));
    let _ = writeln!(
        m,
        "Shu's isentropic vortex (strength β = 5, γ = 1.4, background ρ = p = T = 1) on `[−5, 5]²`, lattices of n × n particles (n = {}), run to t = 2 and compared with the exact solution at t = 2. **Eulerian**: fixed particles, the vortex carried by the background velocity (1, 1) from the origin to (2, 2), a ghost frame 5 spacings thick holding the exact solution at each Runge–Kutta stage's time (`studies/scenes/vortex.json`). **Lagrangian**: particles moving with the flow, the vortex at rest, so the particles turn (2.6 rad at the centre, 1.6 rad at r = 1 by t = 2) and the lattice shears (`studies/scenes/vortex-lagrangian.json`). Errors: volume-weighted L1 and L2 of ρ − ρ_exact, and the L2 of the relative entropy deviation (eq. 17), over the moving particles. Orders: least squares of ln E against ln h, h ∝ N^(−1/2), with Student's 95 % interval; pairwise orders by eq. 18.\n",
        r.resolutions
            .iter()
            .map(|n| n.to_string())
            .collect::<Vec<_>>()
            .join(", ")
    );
    m.push_str(&overrides_line(&r.sets));
    for kind in &r.kinds {
        let _ = writeln!(m, "## {}\n", label(kind));
        let _ = writeln!(
            m,
            "![errors against N]({})\n\n(`fig-{kind}.svg`, `fig-{kind}.pdf`: vector versions. Colour: degree; filled circles: MOOD on (degree 0: the base scheme); larger empty squares: MOOD off; grey triangles: orders 1 and 2 in h.)\n",
            format_args!("fig-{kind}.png")
        );
        let _ = writeln!(
            m,
            "### Orders over the sweep (least squares, 95 % interval)\n"
        );
        let _ = writeln!(
            m,
            "| scheme | L1(ρ) | L2(ρ) | L2 entropy | L2(ρ) over n = {:?} |",
            r.study.quick_resolutions
        );
        let _ = writeln!(m, "|---|---|---|---|---|");
        for f in r.fits.iter().filter(|f| &f.kind == kind) {
            let _ = writeln!(
                m,
                "| {} | {} | {} | {} | {} |",
                scheme_name(f.degree, f.mood),
                lsq_text(&f.rho_l1),
                lsq_text(&f.rho_l2),
                lsq_text(&f.entropy_l2),
                lsq_text(&f.rho_l2_quick)
            );
        }
        let _ = writeln!(m, "\n### Errors\n");
        let _ = writeln!(
            m,
            "| scheme | n | N | L1(ρ) | L2(ρ) | order L2(ρ) | L2 entropy | steps | wall s | MOOD passes mean / max | share at degree 0/1/2/3 | failure |"
        );
        let _ = writeln!(m, "|---|---|---|---|---|---|---|---|---|---|---|---|");
        for row in r.rows.iter().filter(|x| &x.kind == kind) {
            let s = &row.case.summary;
            let sh = s.mood.degree_share();
            let _ = writeln!(
                m,
                "| {} | {} | {} | {} | {} | {} | {} | {} | {:.2} | {:.2} / {} | {:.3} / {:.3} / {:.3} / {:.3} | {} |",
                scheme_name(row.degree, row.mood),
                row.n_axis,
                row.n,
                sci(row.rho_l1),
                sci(row.rho_l2),
                fmt_opt(row.order_rho_l2, 2),
                sci(row.entropy_l2),
                s.steps,
                s.wall_s,
                s.mood.passes_mean(),
                s.mood.passes_max,
                sh[0],
                sh[1],
                sh[2],
                sh[3],
                s.failure
                    .as_ref()
                    .map(|f| format!("FAILED: {f}"))
                    .unwrap_or_default()
            );
        }
        let _ = writeln!(m);
    }
    let _ = writeln!(m, "## Gate\n");
    let _ = writeln!(
        m,
        "Threshold (`studies/vortex.json`): Eulerian, degree {}, MOOD {}: the least-squares L2(ρ) order over n = {:?} ≥ {}.\n",
        r.study.gates.degree,
        if r.study.gates.mood { "on" } else { "off" },
        r.study.quick_resolutions,
        r.study.gates.order_min
    );
    match &r.gate_failures {
        None => {
            let _ = writeln!(m, "Not checked: its cases were not run.\n");
        }
        Some(f) if f.is_empty() => {
            let _ = writeln!(m, "**PASS** on these results.\n");
        }
        Some(f) => {
            let _ = writeln!(m, "**FAIL**:\n");
            for g in f {
                let _ = writeln!(
                    m,
                    "- {}: measured {}, threshold {}",
                    g.check,
                    fmt_opt(g.measured, 3),
                    g.threshold
                );
            }
            let _ = writeln!(m);
        }
    }
    m.push_str(&footer(r.total_wall_s, &r.provenance, &r.solver_hash));
    m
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

    fn fit(kind: &str, d: usize, mood: bool, order: f64) -> Fit {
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
            rho_l1: None,
            rho_l2: None,
            entropy_l2: None,
            rho_l2_quick: Some(o),
        }
    }

    #[test]
    fn the_gate_checks_the_eulerian_series_of_the_study_file() {
        let mut s = study();
        assert_eq!((s.gates.degree, s.gates.mood), (1, false));
        let k = vec!["eulerian".to_string()];
        let res = s.quick_resolutions.clone();
        let good = vec![
            fit("eulerian", 1, true, 0.3),
            fit("eulerian", 1, false, 1.9),
        ];
        assert_eq!(gate(&s, &k, &res, &good).unwrap().len(), 0);
        let bad = vec![
            fit("eulerian", 1, true, 2.0),
            fit("eulerian", 1, false, 1.5),
        ];
        let f = gate(&s, &k, &res, &bad).unwrap();
        assert_eq!(f.len(), 1);
        assert!(f[0].check.contains("MOOD off"), "{}", f[0].check);
        assert_eq!(f[0].measured, Some(1.5));
        // With MOOD on gated, the MOOD-on series decides.
        s.gates.mood = true;
        assert_eq!(gate(&s, &k, &res, &bad).unwrap().len(), 0);
        assert_eq!(gate(&s, &k, &res, &good).unwrap().len(), 1);
        // A Lagrangian fit does not stand in for the Eulerian one.
        let other = vec![
            fit("lagrangian", 1, true, 2.0),
            fit("lagrangian", 1, false, 2.0),
        ];
        assert_eq!(gate(&s, &k, &res, &other).unwrap().len(), 1);
        // Without the Eulerian kind, or a lattice of the gate, it cannot be checked.
        assert!(gate(&s, &["lagrangian".to_string()], &res, &good).is_none());
        assert!(gate(&s, &k, &[32, 48], &good).is_none());
    }
}
