//! Speed against accuracy (issue 8): for Sod T1 (L1 density error) and Ringleb
//! (L2 entropy error), every degree 0–3 with MOOD, several resolutions and two
//! MOOD cascades, the error against wall time and against a machine-independent
//! cost.
//!
//! Timing protocol: one warm-up run (excluded), then `repeats` timed runs of the
//! same case; the wall time is the median of the timed runs (the time loop only,
//! not set-up or error evaluation) and its spread (min, max) is reported. The
//! error comes from the runs (they must agree bit for bit — checked). Cost:
//! neighbour evaluations of the run (pair fluxes, including every MOOD
//! recomputation, plus MLS stencil points and pair geometry), so "neighbour
//! evaluations × passes" is what it counts.

use super::{named_scene, reports_dir, run_case, sci};
use crate::plot::{Axes, Figure, Marker, Panel, Series, SlopeGuide, Style, save};
use crate::study::provenance::Provenance;
use crate::study::run::RunOptions;
use crate::study::store::{Lookup, fingerprint};
use crate::study::sweep::{
    Planned, Reported, Work, drive, first_table, missing_note, print_summary, report_complete,
};
use serde::{Deserialize, Serialize};
use std::fmt::Write as _;
use std::path::PathBuf;

/// Command-line options of `study work-precision`.
#[derive(clap::Args, Debug, Clone)]
pub struct Args {
    /// Timed repeats per configuration (after one warm-up run).
    #[arg(long, default_value_t = 3)]
    pub repeats: usize,
    /// Recompute the configurations this process runs instead of reusing stored
    /// ones (their store entries are replaced; other entries are kept).
    #[arg(long)]
    pub fresh: bool,
    /// Output directory (default reports/work-precision).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Cases as units of work: list, one case, a share, report only, Slurm, store
    /// (--jobs must stay 1: the study times its runs).
    #[command(flatten)]
    pub sweep: crate::study::sweep::SweepArgs,
}

/// One measured configuration.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Point {
    /// `sod-t1` or `ringleb`.
    pub case: String,
    /// Maximal degree.
    pub degree: usize,
    /// MOOD cascade, e.g. `3-2-1-0`.
    pub cascade: String,
    /// Particles (Ringleb: N = n²).
    pub n: usize,
    /// Error (Sod: L1 ρ; Ringleb: L2 entropy).
    pub error: Option<f64>,
    /// Median wall time of the timed runs, seconds.
    pub wall_s: f64,
    /// Fastest and slowest timed run.
    pub wall_min: f64,
    /// Slowest timed run.
    pub wall_max: f64,
    /// Wall time of the warm-up run (excluded from the median).
    pub warmup_s: f64,
    /// Neighbour evaluations.
    pub cost: u64,
    /// Mean MOOD passes per stage.
    pub passes: f64,
}

/// Order-slope triangles for the error-against-cost panel. An error of order `p` in
/// h ∝ N^(-1/dim) falls as cost^(-p / (dim · c)) when the cost grows as N^c; `c` is the
/// least-squares slope of log cost against log N over the case's points (no triangle
/// if it cannot be fitted). Sod T1 (1D, a shock: order 1) gets order 1; Ringleb (2D,
/// smooth) orders 2 and 4.
fn cost_guides(case: &str, pts: &[&Point]) -> Vec<SlopeGuide> {
    let (dim, orders): (f64, &[usize]) = if case == "ringleb" {
        (2.0, &[2, 4])
    } else {
        (1.0, &[1])
    };
    let xy: Vec<(f64, f64)> = pts
        .iter()
        .filter(|p| p.n > 0 && p.cost > 0)
        .map(|p| ((p.n as f64).ln(), (p.cost as f64).ln()))
        .collect();
    let k = xy.len() as f64;
    let (mx, my) = (
        xy.iter().map(|p| p.0).sum::<f64>() / k,
        xy.iter().map(|p| p.1).sum::<f64>() / k,
    );
    let sxx: f64 = xy.iter().map(|p| (p.0 - mx).powi(2)).sum();
    let sxy: f64 = xy.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
    let c = sxy / sxx;
    if !(c.is_finite() && c > 0.0) {
        return Vec::new();
    }
    orders
        .iter()
        .map(|&p| SlopeGuide::new(-(p as f64) / (dim * c), format!("order {p}")))
        .collect()
}

fn cascades(d: usize) -> Vec<Vec<usize>> {
    match d {
        0 => vec![vec![0]],
        1 => vec![vec![1, 0]],
        _ => vec![(0..=d).rev().collect(), vec![d, 0]],
    }
}

/// The scene of one configuration.
fn scene_for(
    case: &str,
    n: usize,
    degree: usize,
    cascade: &[usize],
) -> Result<crate::scene::Scene, String> {
    let cas = cascade
        .iter()
        .map(|c| c.to_string())
        .collect::<Vec<_>>()
        .join(",");
    let sets = vec![
        format!("particles.n={n}"),
        format!("scheme.degree={degree}"),
        "scheme.mood=true".to_string(),
        format!("scheme.cascade=[{cas}]"),
    ];
    named_scene(case, &sets)
}

/// Measures one configuration with the timing protocol of the module doc.
pub fn measure(
    case: &str,
    n: usize,
    degree: usize,
    cascade: &[usize],
    repeats: usize,
) -> Result<Point, String> {
    let scene = scene_for(case, n, degree, cascade)?;
    let opts = RunOptions::default();
    let warm = run_case(&scene, &opts)?;
    let mut walls = Vec::new();
    for _ in 0..repeats {
        let r = run_case(&scene, &opts)?;
        if r.errors != warm.errors {
            return Err(format!(
                "{case} n={n} degree {degree}: repeated runs differ — results must be deterministic"
            ));
        }
        walls.push(r.summary.wall_s);
    }
    walls.sort_by(f64::total_cmp);
    let var = if case == "ringleb" { "entropy" } else { "rho" };
    let error = if warm.summary.failure.is_none() {
        warm.errors
            .get(var)
            .map(|e| if case == "ringleb" { e.l2 } else { e.l1 })
            .filter(|x| x.is_finite())
    } else {
        None
    };
    Ok(Point {
        case: case.into(),
        degree,
        cascade: cascade
            .iter()
            .map(|c| c.to_string())
            .collect::<Vec<_>>()
            .join("-"),
        n: if case == "ringleb" { n * n } else { n },
        error,
        wall_s: crate::study::analysis::median(&walls),
        wall_min: walls[0],
        wall_max: walls[walls.len() - 1],
        warmup_s: warm.summary.wall_s,
        cost: warm.summary.neighbour_evaluations,
        passes: warm.summary.mood.passes_mean(),
    })
}

/// Configurations on the Pareto front of (cost, error): no other configuration of
/// the same case is at most as costly and at most as wrong, and strictly better in one.
fn pareto<'a>(pts: &[&'a Point], cost: impl Fn(&Point) -> f64) -> Vec<&'a Point> {
    pts.iter()
        .filter(|p| p.error.is_some())
        .filter(|p| {
            !pts.iter().any(|q| {
                let (Some(eq), Some(ep)) = (q.error, p.error) else {
                    return false;
                };
                cost(q) <= cost(p) && eq <= ep && (cost(q) < cost(p) || eq < ep)
            })
        })
        .copied()
        .collect()
}

/// Runs the study and writes `reports/work-precision/`; `Ok(false)` when
/// `--report` found cases missing.
pub fn run(args: &Args) -> Result<bool, String> {
    if args.repeats == 0 {
        return Err("--repeats: must be >= 1".into());
    }
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| reports_dir().join("work-precision"));
    if args.sweep.jobs > 1 {
        return Err(
            "--jobs: work-precision times its runs, and cases computed at the same time would distort each other's wall times; run it with --jobs 1 (or --shard on separate machines)"
                .into(),
        );
    }
    let plan_spec: [(&str, &[usize]); 2] = [
        ("sod-t1", &[50, 100, 200, 400, 800]),
        ("ringleb", &[24, 32, 48, 64]),
    ];
    let mut at = Vec::new();
    let mut plan = Vec::new();
    for (case, ns) in plan_spec {
        for d in 0..=3 {
            for c in cascades(d) {
                for &n in ns {
                    let slug = format!(
                        "{case}-d{d}-c{}-n{n}",
                        c.iter().map(|x| x.to_string()).collect::<String>()
                    );
                    let scene = scene_for(case, n, d, &c)?;
                    plan.push(Planned::new(
                        &slug,
                        scene,
                        false,
                        &format!("repeats={}", args.repeats),
                    )?);
                    at.push((case, n, d, c.clone()));
                }
            }
        }
    }
    let fps: Vec<String> = plan
        .iter()
        .map(|p| {
            let json = serde_json::to_string(&p.scene).map_err(|e| e.to_string())?;
            Ok(fingerprint(&[
                super::SOLVER_HASH,
                &args.repeats.to_string(),
                &p.id,
                &json,
            ]))
        })
        .collect::<Result<_, String>>()?;
    let store = args.sweep.open_store("work-precision")?;
    let load = |k: usize| -> Result<Option<Point>, String> {
        let id = &plan[k].id;
        Ok(match store.lookup::<Point>(id, &fps[k]) {
            Lookup::Hit(p) => {
                eprintln!(
                    "  {id}: reused (measured earlier with the same scene, code and repeats)"
                );
                Some(p)
            }
            Lookup::Missing => None,
            Lookup::Stale { .. } => {
                eprintln!("  {id}: not reused: measured by another solver version or repeat count");
                None
            }
            Lookup::Corrupt(e) => {
                eprintln!("  {id}: not reused: the stored entry is unusable ({e})");
                None
            }
        })
    };
    let compute = |k: usize, _progress: bool| -> Result<Point, String> {
        let (case, n, d, c) = &at[k];
        eprintln!("  {}: measuring", plan[k].id);
        let p = measure(case, *n, *d, c, args.repeats)?;
        store.put(&plan[k].id, &fps[k], &p)?;
        Ok(p)
    };
    let Some(Reported { results, missing }) = drive(&Work {
        study: "work-precision",
        cases: &plan,
        args: &args.sweep,
        fresh: args.fresh,
        load: &load,
        compute: &compute,
    })?
    else {
        return Ok(true);
    };
    std::fs::create_dir_all(&out).map_err(|e| format!("{}: {e}", out.display()))?;
    let points: Vec<Point> = results.into_iter().flatten().collect();
    let mut csv = String::from("case,degree,cascade,n,error,wall_s,cost\n");
    for p in &points {
        let _ = writeln!(
            csv,
            "{},{},{},{},{},{:.4},{}",
            p.case,
            p.degree,
            p.cascade,
            p.n,
            p.error
                .map(|e| format!("{e:.6e}"))
                .unwrap_or_else(|| "n/a".into()),
            p.wall_s,
            p.cost
        );
    }
    std::fs::write(out.join("results.csv"), csv).map_err(|e| e.to_string())?;
    let mut m = String::new();
    let _ = writeln!(m, "# Work against precision\n");
    let _ = writeln!(
        m,
        "Generated by `cargo run --release --bin study -- work-precision`. Do not edit: rerun the study.\n"
    );
    let _ = writeln!(
        m,
        "Sod T1 (`studies/scenes/sod-t1.json`; error: L1 density) and Ringleb (`studies/scenes/ringleb.json`; error: L2 entropy, eq. 17), every degree 0–3 with MOOD, two cascades for degrees ≥ 2 (the full cascade d→…→0 and the direct d→0). Wall time: median of {} timed runs after a warm-up run, time loop only; spread = (min, max) of the timed runs. Cost: neighbour evaluations (pair fluxes including every MOOD recomputation, MLS stencil points, pair geometry) — machine-independent.\n",
        args.repeats
    );
    for (case, label) in [
        ("sod-t1", "Sod T1, L1(ρ)"),
        ("ringleb", "Ringleb, L2 entropy error"),
    ] {
        let pts: Vec<&Point> = points.iter().filter(|p| p.case == case).collect();
        let mut s_wall = Vec::new();
        let mut s_cost = Vec::new();
        for (k, (d, c)) in pts
            .iter()
            .map(|p| (p.degree, p.cascade.clone()))
            .collect::<std::collections::BTreeSet<_>>()
            .into_iter()
            .enumerate()
        {
            let sel: Vec<&&Point> = pts
                .iter()
                .filter(|p| p.degree == d && p.cascade == c && p.error.is_some())
                .collect();
            let name = format!("degree {d} ({c})");
            let style = if c.len() <= 3 && d >= 2 {
                Style::Dashed
            } else {
                Style::LineMarkers(Marker::Circle)
            };
            s_wall.push(
                Series::new(
                    name.clone(),
                    sel.iter().map(|p| p.wall_s.max(1e-6)).collect(),
                    sel.iter().map(|p| p.error.unwrap_or(1.0)).collect(),
                    style,
                )
                .with_color(k % 8),
            );
            s_cost.push(
                Series::new(
                    name,
                    sel.iter().map(|p| p.cost as f64).collect(),
                    sel.iter().map(|p| p.error.unwrap_or(1.0)).collect(),
                    style,
                )
                .with_color(k % 8),
            );
        }
        let front = pareto(&pts, |p| p.cost as f64);
        let mut fsort = front.clone();
        fsort.sort_by_key(|p| p.cost);
        s_cost.push(
            Series::new(
                "Pareto front",
                fsort.iter().map(|p| p.cost as f64).collect(),
                fsort.iter().map(|p| p.error.unwrap_or(1.0)).collect(),
                Style::Markers(Marker::Square),
            )
            .with_color(2)
            .with_filled(false),
        );
        let guides = cost_guides(case, &pts);
        let fig = Figure::new(
            vec![
                Panel::Xy {
                    axes: Axes::new(
                        format!("{label} against wall time"),
                        "wall time (s)",
                        "error",
                    )
                    .log_log(),
                    series: s_wall,
                    legend: true,
                    guides: vec![],
                },
                Panel::Xy {
                    axes: Axes::new(
                        format!("{label} against cost"),
                        "neighbour evaluations",
                        "error",
                    )
                    .log_log(),
                    series: s_cost,
                    legend: true,
                    guides,
                },
            ],
            2,
        );
        save(&fig, &out.join(format!("{case}_work_precision"))).map_err(|e| e.to_string())?;
        let _ = writeln!(
            m,
            "## {label}\n\n![work-precision]({case}_work_precision.png)\n"
        );
        let _ = writeln!(
            m,
            "| degree | cascade | N | error | wall s (median) | spread (min–max) | warm-up s | cost | MOOD passes / stage |"
        );
        let _ = writeln!(m, "|---|---|---|---|---|---|---|---|---|");
        for p in &pts {
            let _ = writeln!(
                m,
                "| {} | {} | {} | {} | {:.4} | {:.4}–{:.4} | {:.4} | {:.3e} | {:.2} |",
                p.degree,
                p.cascade,
                p.n,
                sci(p.error),
                p.wall_s,
                p.wall_min,
                p.wall_max,
                p.warmup_s,
                p.cost as f64,
                p.passes
            );
        }
        let _ = writeln!(
            m,
            "\nPareto front (cost, error): {}\n",
            fsort
                .iter()
                .map(|p| format!("degree {} ({}) N {}", p.degree, p.cascade, p.n))
                .collect::<Vec<_>>()
                .join("; ")
        );
        let errs: Vec<f64> = pts.iter().filter_map(|p| p.error).collect();
        let lo = errs.iter().cloned().fold(f64::INFINITY, f64::min);
        let hi = errs.iter().cloned().fold(0.0, f64::max);
        let mut targets = Vec::new();
        let mut e = 10f64.powf(hi.log10().floor());
        while e >= lo && targets.len() < 8 {
            targets.push(e);
            e /= 10.0;
        }
        let _ = writeln!(m, "### Cheapest configuration that reaches error ε\n");
        let _ = writeln!(
            m,
            "| ε | cheapest by cost | cost | cheapest by wall time | wall s |"
        );
        let _ = writeln!(m, "|---|---|---|---|---|");
        for t in targets {
            let ok: Vec<&&Point> = pts
                .iter()
                .filter(|p| p.error.is_some_and(|e| e <= t))
                .collect();
            let by_cost = ok.iter().min_by_key(|p| p.cost);
            let by_wall = ok.iter().min_by(|a, b| a.wall_s.total_cmp(&b.wall_s));
            let d = |p: Option<&&&Point>| {
                p.map(|p| format!("degree {} ({}), N = {}", p.degree, p.cascade, p.n))
                    .unwrap_or_else(|| "none".into())
            };
            let _ = writeln!(
                m,
                "| {:.0e} | {} | {} | {} | {} |",
                t,
                d(by_cost),
                by_cost
                    .map(|p| format!("{:.3e}", p.cost as f64))
                    .unwrap_or_else(|| "n/a".into()),
                d(by_wall),
                by_wall
                    .map(|p| format!("{:.4}", p.wall_s))
                    .unwrap_or_else(|| "n/a".into())
            );
        }
        let _ = writeln!(m);
    }
    let _ = writeln!(
        m,
        "## Provenance\n\n{}- solver hash: {}\n",
        Provenance::collect(rayon::current_num_threads()).to_markdown(),
        super::SOLVER_HASH
    );
    m.push_str(&missing_note("work-precision", &missing));
    std::fs::write(out.join("report.md"), &m).map_err(|e| e.to_string())?;
    eprintln!("wrote {}", out.join("report.md").display());
    print_summary(&first_table(&m), &[]);
    if !report_complete(&missing) {
        return Ok(false);
    }
    Ok(true)
}
