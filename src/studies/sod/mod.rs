//! The Sod shock-tube studies (paper §4.2.1, Figs. 6–8).
//!
//! T1 (`sod-t1`): the base scheme and SPH-MOOD-MLS (degrees 1–3, MOOD) and AV-SPH
//! over N = 50 … 800, with L1 errors against the exact solution and observed
//! orders; T2 (`sod-t2`): SPH-MOOD-MLS cubic, the base scheme and AV-SPH at 400
//! particles with an over/undershoot count. Every number is also written to
//! `reports/sod/results.csv` (and `results.json`, read by `study compare`).

use crate::harness::exact::Riemann;
use crate::harness::sweep::{
    Planned, Stored, drive_store, first_table, missing_note, print_summary, report_complete,
};
use crate::harness::{Profile, StoredCase, named_scene, reports_dir};
use crate::plot::{Axes, Figure, Marker, Panel, Series, SlopeGuide, Style, save};
use std::fmt::Write as _;
use std::path::Path;

mod report;
use report::report;

/// One scheme of the study.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Scheme {
    label: &'static str,
    name: &'static str,
    degree: usize,
    mood: bool,
    /// An external program's series (`--external`; docs/external.md).
    external: bool,
}

/// The series of the external program `name`. Its label lives as long as the
/// process (one per run of the study).
fn external_scheme(name: &'static str) -> Scheme {
    Scheme {
        label: Box::leak(format!("{name} (external)").into_boxed_str()),
        name,
        degree: 0,
        mood: false,
        external: true,
    }
}

/// The schemes of the T1 tables: the built-in ones, then any external series.
fn t1_schemes(cases: &[Case]) -> Vec<Scheme> {
    let mut v = vec![BASE, LIN, QUAD, CUBIC, AV];
    for c in cases {
        if c.scheme.external && !v.contains(&c.scheme) {
            v.push(c.scheme);
        }
    }
    v
}

const BASE: Scheme = Scheme {
    label: "base (Vila)",
    name: "sph-ale",
    degree: 0,
    mood: false,
    external: false,
};
const LIN: Scheme = Scheme {
    label: "SPH-MOOD-MLS linear",
    name: "sph-ale",
    degree: 1,
    mood: true,
    external: false,
};
const QUAD: Scheme = Scheme {
    label: "SPH-MOOD-MLS quadratic",
    name: "sph-ale",
    degree: 2,
    mood: true,
    external: false,
};
const CUBIC: Scheme = Scheme {
    label: "SPH-MOOD-MLS cubic",
    name: "sph-ale",
    degree: 3,
    mood: true,
    external: false,
};
const AV: Scheme = Scheme {
    label: "AV-SPH",
    name: "av-sph",
    degree: 0,
    mood: false,
    external: false,
};

const T1_NS: [usize; 5] = [50, 100, 200, 400, 800];
/// Colours (palette indices) of the resolutions in the all-N figures, coarse to fine;
/// black (2) is the exact solution's.
const N_COLORS: [usize; 5] = [6, 0, 3, 4, 1];
const T1_NS_SHORT: [usize; 3] = [100, 200, 400];

/// A finished case of the study.
struct Case {
    case: &'static str,
    scheme: Scheme,
    n: usize,
    data: StoredCase,
}

impl Case {
    fn l1(&self, v: &str) -> Option<f64> {
        if self.data.summary.failure.is_some() {
            None
        } else {
            self.data.l1(v)
        }
    }
}

/// Command-line options of `study sod`.
#[derive(clap::Args, Debug, Clone)]
pub struct Args {
    /// Recompute the cases this process runs instead of reusing stored ones
    /// (their store entries are replaced; other entries are kept).
    #[arg(long)]
    pub fresh: bool,
    /// Output directory (default reports/sod).
    #[arg(long)]
    pub out: Option<std::path::PathBuf>,
    /// Cases as units of work: list, one case, a share, report only, Slurm, jobs, store.
    #[command(flatten)]
    pub sweep: crate::harness::sweep::SweepArgs,
    /// An external solver as a series of its own (docs/external.md); its
    /// report goes to target/external/sod-NAME/ unless --out is given.
    #[command(flatten)]
    pub external: crate::harness::external::ExternalArgs,
}

/// The study's cases in report order: (case, scene, scheme, N).
fn plan_list() -> Vec<(&'static str, &'static str, Scheme, usize)> {
    let mut v = Vec::new();
    for s in [BASE, CUBIC, AV] {
        for n in T1_NS {
            v.push(("T1", "sod-t1", s, n));
        }
    }
    for s in [LIN, QUAD] {
        for n in T1_NS_SHORT {
            v.push(("T1", "sod-t1", s, n));
        }
    }
    for s in [BASE, CUBIC, AV] {
        v.push(("T2", "sod-t2", s, 400));
    }
    v
}

/// Runs the Sod study and writes `reports/sod/`; `Ok(false)` when `--report`
/// found cases missing.
pub fn run(args: &Args) -> Result<bool, String> {
    let mut list = plan_list();
    let mut plan = Vec::new();
    for &(case, scene, s, n) in &list {
        let mut sets = vec![
            format!("scheme.name=\"{}\"", s.name),
            format!("scheme.degree={}", s.degree),
            format!("scheme.mood={}", s.mood),
        ];
        if case == "T1" {
            sets.push(format!("particles.n={n}"));
        }
        let sc = named_scene(scene, &sets)?;
        plan.push(Planned::new(
            &format!("{case}-{}-d{}-n{n}", s.name, s.degree),
            sc,
            true,
            "",
        )?);
    }
    let ext = args.external.solver()?;
    let mut skipped = Vec::new();
    if let Some(x) = &ext {
        let es = external_scheme(x.name);
        let mut own: Vec<(&'static str, &'static str, usize)> =
            T1_NS.iter().map(|&n| ("T1", "sod-t1", n)).collect();
        own.push(("T2", "sod-t2", 400));
        for (case, scene, n) in own {
            let sets = if case == "T1" {
                vec![format!("particles.n={n}")]
            } else {
                Vec::new()
            };
            let sc = named_scene(scene, &sets)?;
            let slug = format!("{case}-n{n}");
            if let Some(p) = Planned::external(&slug, sc, true, x, &mut skipped)? {
                plan.push(p);
                list.push((case, scene, es, n));
            }
        }
    }
    let Some(Stored {
        cases: results,
        missing,
        ..
    }) = drive_store("sod", &plan, &args.sweep, args.fresh, None)?
    else {
        return Ok(true);
    };
    let cases: Vec<Case> = results
        .into_iter()
        .zip(&list)
        .filter_map(|(r, &(case, _, scheme, n))| {
            r.map(|data| Case {
                case,
                scheme,
                n,
                data,
            })
        })
        .collect();
    let out = match (&args.out, &ext) {
        (Some(o), _) => o.clone(),
        (None, Some(x)) => crate::harness::external::default_out("sod", x),
        (None, None) => reports_dir().join("sod"),
    };
    std::fs::create_dir_all(&out).map_err(|e| format!("{}: {e}", out.display()))?;
    let t1 = named_scene("sod-t1", &[])?;
    let t2 = named_scene("sod-t2", &[])?;
    let ex1 = exact_of(&t1)?;
    let ex2 = exact_of(&t2)?;
    write_csv(&out, &cases)?;
    report::write_json(&out, &cases)?;
    figures(&out, &cases, &ex1, &ex2)?;
    let mut claims = Vec::new();
    let mut md = report(&cases, &ex2, &args.external.flags(), &mut claims)?;
    if let Some(x) = &ext {
        md += &crate::harness::external::report_section(x, &skipped);
    }
    md += &missing_note("sod", &missing);
    std::fs::write(out.join("report.md"), &md).map_err(|e| e.to_string())?;
    eprintln!("wrote {}", out.join("report.md").display());
    print_summary(&first_table(&md), &claims);
    if !report_complete(&missing) {
        return Ok(false);
    }
    Ok(true)
}

fn exact_of(scene: &crate::scene::Scene) -> Result<(Riemann, f64, (f64, f64)), String> {
    let crate::scene::Initial::Riemann {
        interface,
        left,
        right,
    } = &scene.initial
    else {
        return Err(format!("{}: not a Riemann problem", scene.name));
    };
    let (lo, hi) = match &scene.particles {
        crate::scene::Layout::Lattice { min, max, .. } => (min[0], max[0]),
        crate::scene::Layout::Zones { zones } => (zones[0].min[0], zones[zones.len() - 1].max[0]),
        _ => (0.0, 1.0),
    };
    Ok((
        Riemann::new(left, right, scene.gamma, *interface)?,
        scene.time.t_end,
        (lo, hi),
    ))
}

fn write_csv(out: &Path, cases: &[Case]) -> Result<(), String> {
    let mut s = String::from("case,scheme,degree,mood,n,l1_rho,l1_u,l1_p,l1_e,wall_s\n");
    let f = |x: Option<f64>| {
        x.map(|v| format!("{v:.6e}"))
            .unwrap_or_else(|| "n/a".into())
    };
    for c in cases {
        let _ = writeln!(
            s,
            "{},{},{},{},{},{},{},{},{},{:.4}",
            c.case,
            c.scheme.name,
            c.scheme.degree,
            c.scheme.mood,
            c.n,
            f(c.l1("rho")),
            f(c.l1("u")),
            f(c.l1("p")),
            f(c.l1("e")),
            c.data.summary.wall_s
        );
    }
    std::fs::write(out.join("results.csv"), s).map_err(|e| e.to_string())
}

/// `(x, [ρ, u, p, e, E])` of a profile sorted by x.
fn columns(p: &Profile) -> (Vec<f64>, [Vec<f64>; 5]) {
    let x = p.col("x");
    let rho = p.col("rho");
    let u = p.col("u");
    let pr = p.col("p");
    let e = p.col("e");
    let big_e: Vec<f64> = e.iter().zip(&u).map(|(e, u)| e + 0.5 * u * u).collect();
    let mut idx: Vec<usize> = (0..x.len()).collect();
    idx.sort_by(|&a, &b| x[a].total_cmp(&x[b]));
    let pick = |v: &Vec<f64>| idx.iter().map(|&i| v[i]).collect::<Vec<f64>>();
    (
        pick(&x),
        [pick(&rho), pick(&u), pick(&pr), pick(&e), pick(&big_e)],
    )
}

fn exact_columns(ex: &(Riemann, f64, (f64, f64)), gamma: f64) -> (Vec<f64>, [Vec<f64>; 5]) {
    let (r, t, (lo, hi)) = ex;
    let n = 2000;
    let xs: Vec<f64> = (0..=n)
        .map(|k| lo + (hi - lo) * k as f64 / n as f64)
        .collect();
    let mut cols: [Vec<f64>; 5] = Default::default();
    for &x in &xs {
        let s = r.at(x, *t);
        let e = s.p / ((gamma - 1.0) * s.rho);
        cols[0].push(s.rho);
        cols[1].push(s.u);
        cols[2].push(s.p);
        cols[3].push(e);
        cols[4].push(e + 0.5 * s.u * s.u);
    }
    (xs, cols)
}

const VARS: [(&str, &str); 5] = [
    ("density ρ", "rho"),
    ("velocity u", "u"),
    ("pressure p", "p"),
    ("specific internal energy e", "e"),
    ("specific total energy E", "E"),
];

/// A four-panel profile figure (`which` picks the variables) of the given cases.
fn profile_figure(
    title: &str,
    stem: &Path,
    cases: &[(&Case, Style, bool, usize, String)],
    ex: &(Riemann, f64, (f64, f64)),
    which: [usize; 4],
) -> Result<(), String> {
    let (xe, ce) = exact_columns(ex, 1.4);
    // Empty markers are drawn first and larger, filled ones last and smaller, so where
    // they coincide both stay visible (a filled circle inside an empty square).
    let mut cases: Vec<&(&Case, Style, bool, usize, String)> = cases.iter().collect();
    cases.sort_by_key(|c| c.2);
    let mut panels = Vec::new();
    for &v in &which {
        let mut series =
            vec![Series::new("exact", xe.clone(), ce[v].clone(), Style::Line).with_color(2)];
        for (c, style, filled, color, label) in cases.iter().copied() {
            let Some(p) = &c.data.profile else { continue };
            let (x, cols) = columns(p);
            let size = match style {
                Style::Markers(Marker::Dot) => 1.0,
                _ if *filled => 0.75,
                _ => 1.35,
            };
            series.push(
                Series::new(label.clone(), x, cols[v].clone(), *style)
                    .with_color(*color)
                    .with_filled(*filled)
                    .with_size(size),
            );
        }
        panels.push(Panel::Xy {
            axes: Axes::new(VARS[v].0, "x", VARS[v].0),
            series,
            legend: true,
            guides: vec![],
        });
    }
    let mut fig = Figure::new(panels, 2);
    fig.title = Some(title.to_string());
    save(&fig, stem).map_err(|e| e.to_string())?;
    Ok(())
}

fn find<'a>(cases: &'a [Case], case: &str, s: Scheme, n: usize) -> Option<&'a Case> {
    cases
        .iter()
        .find(|c| c.case == case && c.scheme == s && c.n == n)
}

fn figures(
    out: &Path,
    cases: &[Case],
    ex1: &(Riemann, f64, (f64, f64)),
    ex2: &(Riemann, f64, (f64, f64)),
) -> Result<(), String> {
    let paper4 = [0, 1, 2, 4];
    // Fig. 6: N = 200, cubic (filled circles) vs base (empty squares).
    if let (Some(c), Some(b)) = (find(cases, "T1", CUBIC, 200), find(cases, "T1", BASE, 200)) {
        profile_figure(
            "Sod T1, N = 200 (paper Fig. 6)",
            &out.join("fig6_t1_n200"),
            &[
                (
                    c,
                    Style::Markers(Marker::Circle),
                    true,
                    0,
                    CUBIC.label.into(),
                ),
                (
                    b,
                    Style::Markers(Marker::Square),
                    false,
                    1,
                    BASE.label.into(),
                ),
            ],
            ex1,
            paper4,
        )?;
    }
    // Fig. 7: cubic at every N.
    let mut list = Vec::new();
    for (k, &n) in T1_NS.iter().enumerate() {
        if let Some(c) = find(cases, "T1", CUBIC, n) {
            list.push((
                c,
                Style::Markers(Marker::Dot),
                true,
                N_COLORS[k % N_COLORS.len()],
                format!("cubic N = {n}"),
            ));
        }
    }
    profile_figure(
        "Sod T1, SPH-MOOD-MLS cubic at N = 50 ... 800 (paper Fig. 7)",
        &out.join("fig7_t1_cubic_all_n"),
        &list,
        ex1,
        paper4,
    )?;
    // The base scheme at every N (issue 3).
    let mut list = Vec::new();
    for (k, &n) in T1_NS.iter().enumerate() {
        if let Some(c) = find(cases, "T1", BASE, n) {
            list.push((
                c,
                Style::Markers(Marker::Dot),
                true,
                N_COLORS[k % N_COLORS.len()],
                format!("base N = {n}"),
            ));
        }
    }
    profile_figure(
        "Sod T1, base scheme at N = 50 ... 800",
        &out.join("t1_base_all_n"),
        &list,
        ex1,
        paper4,
    )?;
    // Fig. 8: T2.
    let mut list = Vec::new();
    let mut t2 = vec![
        (CUBIC, Style::Markers(Marker::Circle), true, 0),
        (BASE, Style::Markers(Marker::Square), false, 1),
        (AV, Style::Markers(Marker::Triangle), false, 3),
    ];
    for s in t1_schemes(cases).into_iter().filter(|s| s.external) {
        t2.push((s, Style::Markers(Marker::Dot), true, 5));
    }
    for (s, style, filled, color) in t2 {
        if let Some(c) = find(cases, "T2", s, 400) {
            list.push((c, style, filled, color, s.label.to_string()));
        }
    }
    profile_figure(
        "Shock tube T2, 400 particles (320 | 80 at x = 0) (paper Fig. 8)",
        &out.join("fig8_t2"),
        &list,
        ex2,
        [0, 1, 2, 3],
    )?;
    // L1(ρ) against N, with first-order triangles (a shock limits L1 to order 1).
    let mut series = Vec::new();
    let mut guides = Vec::new();
    let mut styles = vec![
        (BASE, Marker::Square, false),
        (LIN, Marker::Triangle, false),
        (QUAD, Marker::Circle, false),
        (CUBIC, Marker::Circle, true),
        (AV, Marker::Cross, false),
    ];
    for s in t1_schemes(cases).into_iter().filter(|s| s.external) {
        styles.push((s, Marker::Square, true));
    }
    for (k, (s, marker, filled)) in styles.into_iter().enumerate() {
        let pts: Vec<(f64, f64)> = cases
            .iter()
            .filter(|c| c.case == "T1" && c.scheme == s)
            .filter_map(|c| c.l1("rho").map(|e| (c.n as f64, e)))
            .collect();
        if !pts.is_empty() {
            if s == CUBIC {
                guides.push(SlopeGuide::new(-1.0, "order 1").near(series.len(), None));
            }
            series.push(
                Series::new(
                    s.label,
                    pts.iter().map(|p| p.0).collect(),
                    pts.iter().map(|p| p.1).collect(),
                    Style::LineMarkers(marker),
                )
                .with_color(k)
                .with_filled(filled),
            );
        }
    }
    let fig = Figure::new(
        vec![Panel::Xy {
            axes: Axes::new("Sod T1: L1 density error", "N", "L1(ρ)").log_log(),
            series,
            legend: true,
            guides,
        }],
        1,
    );
    save(&fig, &out.join("t1_l1_convergence")).map_err(|e| e.to_string())?;
    Ok(())
}

/// Over/undershoots ("wiggles") of a 1D profile: strict local extrema of the
/// particle values, `v_i` above both neighbours or below both by more than
/// `tol · (range of the exact variable)`. The exact T2 profiles have no strict
/// extremum (ρ and p are monotone; u and e change monotonically between constant
/// states), so every such extremum is one the exact solution does not have — the
/// paper's "wiggles and kinks", in numbers. Returns counts for ρ, u, p, e.
fn overshoots(p: &Profile, ex: &(Riemann, f64, (f64, f64)), gamma: f64, tol: f64) -> [usize; 4] {
    let (_, cols) = columns(p);
    let (_, ce) = exact_columns(ex, gamma);
    let mut counts = [0usize; 4];
    for v in 0..4 {
        let range = ce[v].iter().cloned().fold(f64::NEG_INFINITY, f64::max)
            - ce[v].iter().cloned().fold(f64::INFINITY, f64::min);
        let thr = tol * range;
        let c = &cols[v];
        for i in 1..c.len().saturating_sub(1) {
            if (c[i] > c[i - 1] + thr && c[i] > c[i + 1] + thr)
                || (c[i] < c[i - 1] - thr && c[i] < c[i + 1] - thr)
            {
                counts[v] += 1;
            }
        }
    }
    counts
}
