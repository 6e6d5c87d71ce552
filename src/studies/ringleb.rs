//! The Ringleb convergence study (paper §4.1, Table 1, Fig. 5; SCHEME.md §5–7).
//!
//! For every degree and lattice of `studies/ringleb.json` the Ringleb scene is run
//! to its steady state, the L2 entropy error (eq. 17) measured, and the observed
//! orders (eq. 18, pairwise, and a least-squares slope with its 95 % interval)
//! computed. The report puts our Table 1 beside the paper's; the gate fails the
//! process when an order or an error ordering falls outside the thresholds of the
//! study file.

use crate::harness::analysis::{LsqOrder, fmt_opt};
use crate::harness::convergence::{
    self, CommonArgs, FieldChecks, NAMES, Plan, Ran, error_panel, error_series, footer,
    generated_by, measured, order_guide, out_flag, overrides_line, pairwise_orders,
    read_study_file, residual_text, resolutions_flag, series_order, set_flags,
};
use crate::harness::provenance::Provenance;
use crate::harness::sweep::{Claim, first_table, missing_note, print_summary, report_complete};
use crate::harness::{StoredCase, sci};
use crate::plot::{Figure, Marker, Series, Style, save};
use serde::{Deserialize, Serialize};
use std::fmt::Write as _;
use std::path::Path;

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
    #[arg(long, value_delimiter = ',', default_value = super::ringleb_disorder::DISORDER_RESOLUTIONS)]
    pub disorder_resolutions: Vec<usize>,
}

/// Gate thresholds (in the study file).
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Gates {
    /// Least-squares order of the base scheme over the sweep must be ≥ this.
    pub base_order_min: f64,
    /// Least-squares order of the linear scheme over the finest three levels must be ≥ this.
    pub linear_order_min: f64,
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
        Ok(f)
    }
}

/// One row of the results.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Row {
    /// Degree.
    pub degree: usize,
    /// Particles per axis.
    pub n_axis: usize,
    /// Particles (N = n²).
    pub n: usize,
    /// L2 entropy error (eq. 17), `None` if the run failed.
    pub entropy_l2: Option<f64>,
    /// Pairwise observed order against the previous N (eq. 18).
    pub order: Option<f64>,
    /// Paper's value (Table 1), if it has one for this N.
    pub paper: Option<f64>,
    /// The stored case.
    pub case: StoredCase,
}

/// Per-degree convergence summary.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct DegreeFit {
    /// Degree.
    pub degree: usize,
    /// Least-squares order over the whole sweep.
    pub all: Option<LsqOrder>,
    /// Least-squares order over the finest three levels.
    pub finest3: Option<LsqOrder>,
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
    /// measured − threshold (negative = failing by that much), if both known.
    pub margin: Option<f64>,
}

/// `results.json`.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Results {
    /// The study file as run.
    pub study: StudyFile,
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
    /// Per-degree orders.
    pub fits: Vec<DegreeFit>,
    /// Gate failures (empty = pass).
    pub gate_failures: Vec<GateFailure>,
    /// Total wall time of the cases, seconds.
    pub total_wall_s: f64,
    /// Solver source hash of this run, and cases reused from another (`--reuse-code`).
    pub solver_hash: String,
    /// Cases reused from the solver hash given with `--reuse-code`.
    pub reused_from_code: Option<(String, Vec<String>)>,
    /// Provenance.
    pub provenance: Provenance,
}

fn paper_value(n: usize, degree: usize) -> Option<f64> {
    let t = sphmood_reference::published::table1().ok()?;
    let r = t.into_iter().find(|r| r.n == n)?;
    Some(match degree {
        0 => r.base,
        1 => r.linear,
        2 => r.quadratic,
        _ => r.cubic,
    })
}

/// Runs the study; `Ok(false)` when the gate was asked for and failed.
pub fn run(args: &Args) -> Result<bool, String> {
    let c = &args.common;
    let study = StudyFile::load(&c.study_path("ringleb"))?;
    let mut swept = vec!["particles.n", "scheme.degree", "scheme.mood", "particles"];
    if args.disorder {
        swept.extend(["particles.layout", "particles.amplitude", "particles.seed"]);
    }
    c.check_sets(&swept)?;
    if args.disorder {
        return super::ringleb_disorder::run(args, &study);
    }
    let out = c.out_dir("ringleb");
    let res = c.lattices(&study.quick_resolutions, &study.resolutions)?;
    let mut plan = Plan::default();
    for &d in &study.degrees {
        for &n in &res {
            plan.push(
                d,
                n,
                &format!("ringleb-d{d}-n{n}"),
                &study.scene,
                vec![
                    format!("scheme.degree={d}"),
                    format!("scheme.mood={}", study.mood),
                ],
                &c.sets,
            )?;
        }
    }
    let Some(Ran {
        points,
        reused,
        missing,
    }) = plan.drive("ringleb", &c.sweep, c.fresh, args.reuse_code.as_deref())?
    else {
        return Ok(true);
    };
    std::fs::create_dir_all(&out).map_err(|e| format!("{}: {e}", out.display()))?;
    let errs: Vec<(usize, usize, Option<f64>)> = points
        .iter()
        .map(|p| {
            (
                p.key,
                p.n_axis * p.n_axis,
                measured(&p.case, |c| c.l2("entropy")),
            )
        })
        .collect();
    let orders = pairwise_orders(&errs);
    let rows: Vec<Row> = points
        .into_iter()
        .zip(errs.iter().zip(orders))
        .map(|(p, (&(d, nn, err), order))| Row {
            degree: d,
            n_axis: p.n_axis,
            n: nn,
            entropy_l2: err,
            order,
            paper: paper_value(nn, d),
            case: p.case,
        })
        .collect();
    let fits: Vec<DegreeFit> = study
        .degrees
        .iter()
        .map(|&d| {
            let pts: Vec<(usize, Option<f64>)> = rows
                .iter()
                .filter(|r| r.degree == d)
                .map(|r| (r.n, r.entropy_l2))
                .collect();
            DegreeFit {
                degree: d,
                all: series_order(&pts),
                finest3: series_order(&pts[pts.len().saturating_sub(3)..]),
            }
        })
        .collect();
    let gate_failures = gate(&study, &rows, &fits);
    let results = Results {
        study: study.clone(),
        sets: c.sets.clone(),
        out_arg: c.out.as_ref().map(|p| p.display().to_string()),
        quick: c.quick,
        total_wall_s: rows.iter().map(|r| r.case.summary.wall_s).sum(),
        rows,
        fits,
        gate_failures,
        solver_hash: crate::harness::SOLVER_HASH.to_string(),
        reused_from_code: args
            .reuse_code
            .clone()
            .filter(|_| !reused.is_empty())
            .map(|h| (h, reused.clone())),
        provenance: Provenance::collect(rayon::current_num_threads()),
    };
    let note = missing_note("ringleb", &missing);
    write_outputs(&out, &results, &note)?;
    eprintln!("wrote {}", out.join("report.md").display());
    print_summary(&first_table(&markdown(&results)), &claims(&study, &results));
    if !report_complete(&missing) {
        return Ok(false);
    }
    if c.gate {
        if results.gate_failures.is_empty() {
            eprintln!("gate: PASS ({} checks)", gate_check_count(&study));
        } else {
            for f in &results.gate_failures {
                eprintln!(
                    "gate: FAIL {}: measured {}, threshold {}, margin {}",
                    f.check,
                    fmt_opt(f.measured, 4),
                    f.threshold,
                    fmt_opt(f.margin, 4)
                );
            }
            return Ok(false);
        }
    }
    Ok(true)
}

/// The study's claims for the closing summary: the gate's checks, each with its
/// measured value.
fn claims(study: &StudyFile, r: &Results) -> Vec<Claim> {
    let mut c = Vec::new();
    let fit = |d: usize| r.fits.iter().find(|f| f.degree == d);
    if study.degrees.contains(&0) {
        let m = fit(0).and_then(|f| f.all).map(|o| o.order);
        c.push(Claim {
            text: format!(
                "base scheme: LSQ order over the sweep >= {} (gate; measured {})",
                study.gates.base_order_min,
                fmt_opt(m, 3)
            ),
            holds: m.map(|m| m >= study.gates.base_order_min),
        });
    }
    if study.degrees.contains(&1) {
        let m = fit(1).and_then(|f| f.finest3).map(|o| o.order);
        c.push(Claim {
            text: format!(
                "linear: LSQ order over the finest three levels >= {} (gate; measured {})",
                study.gates.linear_order_min,
                fmt_opt(m, 3)
            ),
            holds: m.map(|m| m >= study.gates.linear_order_min),
        });
    }
    if study.gates.higher_not_above_linear {
        let bad = r
            .gate_failures
            .iter()
            .filter(|g| g.check.contains("<= linear error"))
            .count();
        let checked = r.rows.iter().any(|x| x.degree >= 2) && r.rows.iter().any(|x| x.degree == 1);
        c.push(Claim {
            text: "quadratic and cubic errors <= linear error at every N (gate)".into(),
            holds: checked.then_some(bad == 0),
        });
    }
    let finite = r.rows.iter().filter(|x| x.entropy_l2.is_some()).count();
    c.insert(
        0,
        Claim {
            text: format!(
                "every case reaches a finite error (gate; {finite} of {})",
                r.rows.len()
            ),
            holds: Some(finite == r.rows.len()),
        },
    );
    c
}

fn gate_check_count(s: &StudyFile) -> usize {
    2 + usize::from(s.gates.higher_not_above_linear)
}

/// The gate checks of issue 5: finite errors, base and linear orders, and the
/// ordering of the higher-degree errors against the linear one.
pub fn gate(study: &StudyFile, rows: &[Row], fits: &[DegreeFit]) -> Vec<GateFailure> {
    let mut f = Vec::new();
    for r in rows {
        if r.entropy_l2.is_none() {
            f.push(GateFailure {
                check: format!(
                    "degree {} N {}: error is finite (run: {})",
                    r.degree,
                    r.n,
                    r.case
                        .summary
                        .failure
                        .clone()
                        .unwrap_or_else(|| "no error measured".into())
                ),
                measured: None,
                threshold: 0.0,
                margin: None,
            });
        }
    }
    let order = |d: usize, finest: bool| {
        fits.iter()
            .find(|x| x.degree == d)
            .and_then(|x| if finest { x.finest3 } else { x.all })
            .map(|o| o.order)
    };
    if study.degrees.contains(&0) {
        let m = order(0, false);
        let t = study.gates.base_order_min;
        if m.is_none_or(|m| m < t) {
            f.push(GateFailure {
                check: "base-scheme LSQ order over the sweep".into(),
                measured: m,
                threshold: t,
                margin: m.map(|m| m - t),
            });
        }
    }
    if study.degrees.contains(&1) {
        let m = order(1, true);
        let t = study.gates.linear_order_min;
        if m.is_none_or(|m| m < t) {
            f.push(GateFailure {
                check: "linear LSQ order over the finest three levels".into(),
                measured: m,
                threshold: t,
                margin: m.map(|m| m - t),
            });
        }
    }
    if study.gates.higher_not_above_linear {
        for r in rows.iter().filter(|r| r.degree >= 2) {
            let lin = rows
                .iter()
                .find(|l| l.degree == 1 && l.n == r.n)
                .and_then(|l| l.entropy_l2);
            if let (Some(e), Some(l)) = (r.entropy_l2, lin) {
                if e > l {
                    f.push(GateFailure {
                        check: format!("degree {} error <= linear error at N = {}", r.degree, r.n),
                        measured: Some(e),
                        threshold: l,
                        margin: Some(l - e),
                    });
                }
            }
        }
    }
    f
}

fn write_outputs(out: &Path, r: &Results, note: &str) -> Result<(), String> {
    // results.csv (the columns scripts read) and results.json (everything).
    let mut csv = String::from("degree,n,entropy_l2,order,wall_s,steps,residual\n");
    for row in &r.rows {
        let s = &row.case.summary;
        let _ = writeln!(
            csv,
            "{},{},{},{},{:.3},{},{}",
            row.degree,
            row.n,
            row.entropy_l2
                .map(|e| format!("{e:.6e}"))
                .unwrap_or_else(|| "n/a".into()),
            row.order
                .map(|e| format!("{e:.4}"))
                .unwrap_or_else(|| "n/a".into()),
            s.wall_s,
            s.steps,
            s.steady
                .map(|x| format!("{:.3e}", x.residual))
                .unwrap_or_else(|| "n/a".into()),
        );
    }
    std::fs::write(out.join("results.csv"), csv).map_err(|e| e.to_string())?;
    let js = serde_json::to_string_pretty(r).map_err(|e| e.to_string())?;
    std::fs::write(out.join("results.json"), js + "\n").map_err(|e| e.to_string())?;
    figure(out, r)?;
    std::fs::write(out.join("table1.tex"), latex(r)).map_err(|e| e.to_string())?;
    std::fs::write(out.join("report.md"), markdown(r) + note).map_err(|e| e.to_string())?;
    Ok(())
}

fn figure(out: &Path, r: &Results) -> Result<(), String> {
    let mut series = Vec::new();
    let mut guides = Vec::new();
    // Colour tells the degree; a filled circle on a line is ours, a larger empty square
    // (drawn first, so both stay visible where they agree) the paper's.
    for &d in &r.study.degrees {
        let paper: Vec<(f64, f64)> = sphmood_reference::published::table1()
            .map_err(|e| e.to_string())?
            .iter()
            .map(|t| (t.n as f64, [t.base, t.linear, t.quadratic, t.cubic][d]))
            .collect();
        series.push(
            Series::new(
                format!("{} (paper)", NAMES[d]),
                paper.iter().map(|p| p.0).collect(),
                paper.iter().map(|p| p.1).collect(),
                Style::Markers(Marker::Square),
            )
            .with_color(d)
            .with_filled(false)
            .with_size(1.5),
        );
        let pts: Vec<(f64, f64)> = r
            .rows
            .iter()
            .filter(|x| x.degree == d)
            .filter_map(|x| x.entropy_l2.map(|e| (x.n as f64, e)))
            .collect();
        if !pts.is_empty() {
            // Nominal order d + 1 in h; N = n² particles, so the error falls as N^-(d+1)/2.
            guides.push(order_guide(d + 1, series.len(), Some(d)));
            series.push(error_series(
                format!("{} (ours)", NAMES[d]),
                pts.into_iter().unzip(),
                d,
                true,
            ));
        }
    }
    let fig = Figure {
        panels: vec![error_panel(
            "Ringleb flow: L2 entropy error (paper Fig. 5); triangles: order p in h, slope −p/2 in N",
            "L2 entropy error",
            series,
            guides,
        )],
        columns: 1,
        panel_width: 960,
        panel_height: 640,
        title: None,
    };
    save(&fig, &out.join("fig5")).map_err(|e| e.to_string())?;
    Ok(())
}

fn lsq_text(o: &Option<LsqOrder>) -> String {
    convergence::lsq_text(o, 3, "(2 points: no interval)")
}

fn markdown(r: &Results) -> String {
    let mut m = String::new();
    let _ = writeln!(
        m,
        "# Ringleb convergence study (paper §4.1, Table 1, Fig. 5)\n"
    );
    let ran: Vec<usize> = r
        .rows
        .iter()
        .filter(|x| x.degree == r.study.degrees[0])
        .map(|x| x.n_axis)
        .collect();
    let mut flags = resolutions_flag(
        &ran,
        &r.study.resolutions,
        r.quick.then_some(&r.study.quick_resolutions[..]),
    );
    flags.push_str(&set_flags(&r.sets));
    if let Some((h, _)) = &r.reused_from_code {
        let _ = write!(flags, " --reuse-code {h}");
    }
    flags.push_str(&out_flag(r.out_arg.as_deref()));
    m.push_str(&generated_by("ringleb", &flags));
    let _ = writeln!(
        m,
        "Eulerian particles on uniform lattices of `[−1.15, −0.75] × [0.15, 0.55]`, a fixed ghost layer filled from the exact hodograph solution, initial state exact, marched to a steady state (rule: `studies/scenes/ringleb.json`). Error: L2 norm of the relative entropy deviation (eq. 17); order: eq. 18. SPH-MOOD-MLS rows use MOOD with the cascade down to the parachute.\n"
    );
    m.push_str(&overrides_line(&r.sets));
    let _ = writeln!(m, "## Table 1: ours beside the paper's\n");
    let _ = writeln!(
        m,
        "| scheme | N | L2 entropy error (ours) | order (ours) | paper | paper order | ours / paper |"
    );
    let _ = writeln!(m, "|---|---|---|---|---|---|---|");
    let porders = sphmood_reference::published::table1_orders().ok();
    for row in &r.rows {
        let porder = porders
            .as_ref()
            .and_then(|t| t.iter().find(|x| x.n == row.n))
            .map(|x| [x.base, x.linear, x.quadratic, x.cubic][row.degree])
            .filter(|x| x.is_finite());
        let ratio = match (row.entropy_l2, row.paper) {
            (Some(a), Some(b)) => format!("{:.2}", a / b),
            _ => "n/a".into(),
        };
        let _ = writeln!(
            m,
            "| {} | {} | {} | {} | {} | {} | {} |",
            NAMES[row.degree],
            row.n,
            sci(row.entropy_l2),
            fmt_opt(row.order, 3),
            sci(row.paper),
            fmt_opt(porder, 3),
            ratio
        );
    }
    let _ = writeln!(
        m,
        "\n![L2 entropy error against N](fig5.png)\n\n(`fig5.svg` and `fig5.pdf` are the vector versions. Colour: degree; filled circles on lines: ours; larger empty squares: the paper's Table 1; triangles: the nominal order d + 1 in h, slope −(d + 1)/2 in N.)\n"
    );
    let _ = writeln!(
        m,
        "## Observed orders (least squares of log E against log N^(−1/2), 95 % interval)\n"
    );
    let _ = writeln!(m, "| scheme | over the sweep | finest three levels |");
    let _ = writeln!(m, "|---|---|---|");
    for f in &r.fits {
        let _ = writeln!(
            m,
            "| {} | {} | {} |",
            NAMES[f.degree],
            lsq_text(&f.all),
            lsq_text(&f.finest3)
        );
    }
    let _ = writeln!(m, "\n## Gate\n");
    let _ = writeln!(
        m,
        "Thresholds (`studies/ringleb.json`): base order over the sweep ≥ {}, linear order over the finest three ≥ {}, quadratic and cubic errors ≤ linear at every N: {}.\n",
        r.study.gates.base_order_min,
        r.study.gates.linear_order_min,
        r.study.gates.higher_not_above_linear
    );
    if r.gate_failures.is_empty() {
        let _ = writeln!(m, "**PASS**: every check holds on these results.\n");
    } else {
        let _ = writeln!(m, "**FAIL**:\n");
        for g in &r.gate_failures {
            let _ = writeln!(
                m,
                "- {}: measured {}, threshold {}, margin {}",
                g.check,
                fmt_opt(g.measured, 4),
                g.threshold,
                fmt_opt(g.margin, 4)
            );
        }
        let _ = writeln!(m);
    }
    let _ = writeln!(m, "## Cost and MOOD statistics of each run\n");
    let _ = writeln!(
        m,
        "Neighbour evaluations = pair flux evaluations + MLS stencil-point evaluations + pair-geometry evaluations (machine-independent).\n"
    );
    let _ = writeln!(
        m,
        "| scheme | N | steps | t | final residual | wall s | neighbour evals | MOOD passes mean / max | share at degree 0/1/2/3 | capped | DMP / PAD / plateau |"
    );
    let _ = writeln!(m, "|---|---|---|---|---|---|---|---|---|---|---|");
    for row in &r.rows {
        let s = &row.case.summary;
        let sh = s.mood.degree_share();
        let _ = writeln!(
            m,
            "| {} | {} | {} | {:.3} | {} | {:.2} | {:.3e} | {:.3} / {} | {:.3} / {:.3} / {:.3} / {:.3} | {} | {} / {} / {} |",
            NAMES[row.degree],
            row.n,
            s.steps,
            s.t_final,
            residual_text(s.steady),
            s.wall_s,
            s.neighbour_evaluations as f64,
            s.mood.passes_mean(),
            s.mood.passes_max,
            sh[0],
            sh[1],
            sh[2],
            sh[3],
            s.mood.capped_max,
            s.mood.dmp,
            s.mood.pad,
            s.mood.plateau
        );
    }
    m.push('\n');
    m.push_str(&footer(r.total_wall_s, &r.provenance, &r.solver_hash));
    if let Some((h, ids)) = &r.reused_from_code {
        let _ = writeln!(
            m,
            "- {} cases were computed by the solver with source hash {h} and reused here (`--reuse-code`): {}",
            ids.len(),
            ids.join(", ")
        );
    }
    m
}

fn latex(r: &Results) -> String {
    let mut t = String::new();
    let _ = writeln!(
        t,
        "% Generated by `study ringleb`: L2 entropy error (eq. 17) and observed order (eq. 18)."
    );
    let _ = writeln!(
        t,
        "\\begin{{tabular}}{{lrrrrr}}\n\\hline\nScheme & $N$ & $L_2^{{ent,N}}$ & $O_2^{{ent,N}}$ & paper & ratio \\\\\n\\hline"
    );
    for row in &r.rows {
        let tex = |x: Option<f64>| match x {
            Some(v) => {
                let e = v.abs().log10().floor() as i32;
                format!("${:.2} \\times 10^{{{}}}$", v / 10f64.powi(e), e)
            }
            None => "n/a".into(),
        };
        let ratio = match (row.entropy_l2, row.paper) {
            (Some(a), Some(b)) => format!("{:.2}", a / b),
            _ => "n/a".into(),
        };
        let _ = writeln!(
            t,
            "{} & {} & {} & {} & {} & {} \\\\",
            NAMES[row.degree],
            row.n,
            tex(row.entropy_l2),
            fmt_opt(row.order, 3),
            tex(row.paper),
            ratio
        );
    }
    let _ = writeln!(t, "\\hline\n\\end{{tabular}}");
    t
}
