//! Speed against accuracy (issues 8, 14): for Sod T1 (L1 density error) and
//! Ringleb (L2 entropy error), every scheme the harness offers at several
//! resolutions, the error against wall time and against a machine-independent
//! cost, and the cheapest configuration that reaches a target error.
//!
//! The series ([`configs`]): SPH-ALE at every degree 0–3 with MOOD and the
//! paper's detector chain (Fig. 3), with two cascades for degrees ≥ 2 (`[d, …, 0]`
//! and `[d, 0]`); the `robust` preset (`scheme.preset`) and the paper's chain
//! with the opt-in `smooth` detector at degrees 1–3 (full cascade); and, on
//! Sod T1 only, AV-SPH (`scheme.name = "av-sph"`, Monaghan 1992) in its default
//! form and without the viscous term of its time-step bound
//! (`scheme.av.viscous_dt = false`). AV-SPH is not run on Ringleb: it needs
//! `motion = "lagrangian"` and refuses `time.steady` (checked in `src/study/run.rs`), and
//! Ringleb is a steady flow on fixed (Eulerian) particles.
//!
//! Timing protocol: one warm-up run (excluded), then `repeats` timed runs of the
//! same case; the wall time is the median of the timed runs (the time loop only,
//! not set-up or error evaluation) and its spread (min, max) is reported. The
//! error comes from the runs (they must agree bit for bit — checked). Cost:
//! neighbour evaluations of the run ([`crate::solver::particles::Work`]): one per
//! pair and pass over the pairs — pair fluxes (SPH-ALE: including every MOOD
//! recomputation; AV-SPH: the force pass of each stage), pair geometry (kernel
//! values and gradients: SPH-ALE once per stage; AV-SPH once per stage and for
//! the summation density at the end of each step) and MLS stencil points — so
//! both schemes count their pair work the same way.

use crate::harness::run::RunOptions;
use crate::harness::store::{Lookup, fingerprint};
use crate::harness::sweep::{
    Planned, Reported, Work, drive, first_table, missing_note, print_summary, report_complete,
};
use crate::harness::{named_scene, reports_dir, run_case};
use crate::plot::{Axes, Figure, Marker, Panel, Series, SlopeGuide, Style, save};
use serde::{Deserialize, Serialize};
use std::fmt::Write as _;
use std::path::PathBuf;

mod report;
pub use report::case_section;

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
    pub sweep: crate::harness::sweep::SweepArgs,
}

/// `scheme.name` of the SPH-ALE scheme.
pub const SPH_ALE: &str = "sph-ale";
/// `scheme.name` of the AV-SPH comparison scheme.
pub const AV_SPH: &str = "av-sph";
/// The cases of the study, with their error measure in [`measure`].
pub const CASES: [&str; 2] = ["sod-t1", "ringleb"];

/// The report's sections and figures: each case with the label of its error
/// measure.
const SECTIONS: [(&str, &str); 2] = [
    ("sod-t1", "Sod T1, L1(ρ)"),
    ("ringleb", "Ringleb, L2 entropy error"),
];

/// Sizes run for `case`: particles for Sod T1, particles per side for Ringleb.
pub fn sizes(case: &str) -> &'static [usize] {
    if case == "ringleb" {
        &[24, 32, 48, 64]
    } else {
        &[50, 100, 200, 400, 800]
    }
}

/// One series of the study: a scheme and its settings, run at every size of a case.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Config {
    /// [`SPH_ALE`] or [`AV_SPH`] (`scheme.name`).
    pub scheme: String,
    /// SPH-ALE: the detector chain, `paper` (Fig. 3, the default preset), `robust`
    /// (`scheme.preset = "robust"`) or `smooth` (the paper's chain followed by the
    /// `smooth` detector); AV-SPH: `default` (docs/scenes.md § `scheme.av`) or
    /// `no-viscous-dt` (`scheme.av.viscous_dt = false`).
    pub variant: String,
    /// Maximal degree (SPH-ALE; 0 for AV-SPH).
    pub degree: usize,
    /// MOOD cascade (SPH-ALE; empty for AV-SPH).
    pub cascade: Vec<usize>,
}

fn dash(c: &[usize]) -> String {
    c.iter()
        .map(|x| x.to_string())
        .collect::<Vec<_>>()
        .join("-")
}

/// Legend and table name of a series.
fn label_of(scheme: &str, variant: &str, degree: usize, cascade: &str) -> String {
    if scheme == AV_SPH {
        return match variant {
            "default" => "AV-SPH".to_string(),
            "no-viscous-dt" => "AV-SPH, no viscous dt term".to_string(),
            v => format!("AV-SPH, {v}"),
        };
    }
    if degree == 0 {
        return "base, degree 0".to_string();
    }
    format!("{variant}, degree {degree} ({cascade})")
}

impl Config {
    /// SPH-ALE with MOOD, detector chain `variant`, maximal degree and cascade.
    pub fn sph_ale(variant: &str, degree: usize, cascade: Vec<usize>) -> Config {
        Config {
            scheme: SPH_ALE.into(),
            variant: variant.into(),
            degree,
            cascade,
        }
    }

    /// AV-SPH in form `variant` (`default` or `no-viscous-dt`).
    pub fn av_sph(variant: &str) -> Config {
        Config {
            scheme: AV_SPH.into(),
            variant: variant.into(),
            degree: 0,
            cascade: Vec::new(),
        }
    }

    /// Whether this is the AV-SPH comparison scheme.
    pub fn is_av_sph(&self) -> bool {
        self.scheme == AV_SPH
    }

    /// The `--set` assignments of the configuration at `n` particles (per side).
    pub fn sets(&self, n: usize) -> Vec<String> {
        let mut sets = vec![format!("particles.n={n}")];
        if self.is_av_sph() {
            sets.push(format!("scheme.name=\"{AV_SPH}\""));
            if self.variant == "no-viscous-dt" {
                sets.push("scheme.av.viscous_dt=false".into());
            }
            return sets;
        }
        let cas = self
            .cascade
            .iter()
            .map(|c| c.to_string())
            .collect::<Vec<_>>()
            .join(",");
        sets.push(format!("scheme.degree={}", self.degree));
        sets.push("scheme.mood=true".into());
        sets.push(format!("scheme.cascade=[{cas}]"));
        match self.variant.as_str() {
            "robust" => sets.push("scheme.preset=\"robust\"".into()),
            "smooth" => sets.push(
                "scheme.detectors=[\"pad\",\"region\",\"dmp\",\"plateau\",\"smooth\"]".into(),
            ),
            _ => {}
        }
        sets
    }

    /// The configuration's part of a case id. The paper's chain keeps the ids of
    /// the study's first version (`d3-c3210`), so its stored cases stay reusable.
    pub fn slug(&self) -> String {
        if self.is_av_sph() {
            return match self.variant.as_str() {
                "default" => "avsph".into(),
                v => format!("avsph-{v}"),
            };
        }
        let c: String = self.cascade.iter().map(|x| x.to_string()).collect();
        let base = format!("d{}-c{c}", self.degree);
        if self.variant == "paper" {
            base
        } else {
            format!("{}-{base}", self.variant)
        }
    }

    /// Legend and table name, e.g. `robust, degree 3 (3-2-1-0)`, `AV-SPH`.
    pub fn label(&self) -> String {
        label_of(
            &self.scheme,
            &self.variant,
            self.degree,
            &dash(&self.cascade),
        )
    }

    /// Whether `p` is a point of this series.
    pub fn matches(&self, p: &Point) -> bool {
        p.scheme == self.scheme
            && p.variant == self.variant
            && p.degree == self.degree
            && p.cascade == dash(&self.cascade)
    }

    /// Figure style: colour by degree (AV-SPH black or orange), marker by detector
    /// chain (paper: filled circle, robust: open square, smooth: open triangle,
    /// larger, so coinciding series stay visible), dashed for the direct cascade
    /// `[d, 0]`, crosses for AV-SPH.
    fn style(&self) -> (Style, usize, bool, f64) {
        if self.is_av_sph() {
            let color = if self.variant == "default" { 2 } else { 4 };
            return (Style::LineMarkers(Marker::Cross), color, true, 1.3);
        }
        let color = [0, 1, 3, 5][self.degree.min(3)];
        if self.degree >= 2 && self.cascade.len() == 2 {
            return (Style::Dashed, color, true, 1.0);
        }
        match self.variant.as_str() {
            "robust" => (Style::LineMarkers(Marker::Square), color, false, 1.5),
            "smooth" => (Style::LineMarkers(Marker::Triangle), color, false, 2.0),
            _ => (Style::LineMarkers(Marker::Circle), color, true, 1.0),
        }
    }
}

/// The series of `case`: SPH-ALE with the paper's chain at degrees 0–3 (both
/// cascades for degrees ≥ 2), the `robust` and `smooth` chains at degrees 1–3
/// (full cascade), and on Sod T1 the two AV-SPH forms (module doc: AV-SPH does
/// not run on Ringleb's fixed particles).
pub fn configs(case: &str) -> Vec<Config> {
    let mut v = vec![
        Config::sph_ale("paper", 0, vec![0]),
        Config::sph_ale("paper", 1, vec![1, 0]),
    ];
    for d in 2..=3 {
        v.push(Config::sph_ale("paper", d, (0..=d).rev().collect()));
        v.push(Config::sph_ale("paper", d, vec![d, 0]));
    }
    for chain in ["robust", "smooth"] {
        for d in 1..=3 {
            v.push(Config::sph_ale(chain, d, (0..=d).rev().collect()));
        }
    }
    if case != "ringleb" {
        v.push(Config::av_sph("default"));
        v.push(Config::av_sph("no-viscous-dt"));
    }
    v
}

/// The case id slug of `cfg` on `case` at size `n`.
pub fn slug(case: &str, cfg: &Config, n: usize) -> String {
    format!("{case}-{}-n{n}", cfg.slug())
}

fn default_scheme() -> String {
    SPH_ALE.into()
}

fn default_variant() -> String {
    "paper".into()
}

/// One measured configuration.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Point {
    /// `sod-t1` or `ringleb`.
    pub case: String,
    /// [`SPH_ALE`] or [`AV_SPH`] (entries stored before issue 14 are SPH-ALE).
    #[serde(default = "default_scheme")]
    pub scheme: String,
    /// [`Config::variant`] (entries stored before issue 14 are `paper`).
    #[serde(default = "default_variant")]
    pub variant: String,
    /// Maximal degree (0 for AV-SPH).
    pub degree: usize,
    /// MOOD cascade, e.g. `3-2-1-0` (empty for AV-SPH).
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
    /// Time steps of the run (0 in entries stored before issue 14).
    #[serde(default)]
    pub steps: u64,
    /// Mean MOOD passes per stage (0 without MOOD stages, e.g. AV-SPH).
    pub passes: f64,
    /// 1-minute load average when the timed runs ended (`None` if unreadable or
    /// stored before issue 14): the wall times depend on it.
    #[serde(default)]
    pub load: Option<f64>,
}

impl Point {
    /// Legend and table name of the point's series ([`Config::label`]).
    pub fn label(&self) -> String {
        label_of(&self.scheme, &self.variant, self.degree, &self.cascade)
    }

    /// Whether the point is an AV-SPH run.
    pub fn is_av_sph(&self) -> bool {
        self.scheme == AV_SPH
    }

    /// `label, N = n`.
    fn name(&self) -> String {
        format!("{}, N = {}", self.label(), self.n)
    }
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

/// The scene of one configuration.
fn scene_for(case: &str, n: usize, cfg: &Config) -> Result<crate::scene::Scene, String> {
    named_scene(case, &cfg.sets(n))
}

/// Measures one configuration with the timing protocol of the module doc.
pub fn measure(case: &str, n: usize, cfg: &Config, repeats: usize) -> Result<Point, String> {
    let scene = scene_for(case, n, cfg)?;
    let opts = RunOptions {
        exec: crate::harness::run::study_exec(),
        ..Default::default()
    };
    let warm = run_case(&scene, &opts)?;
    let mut walls = Vec::new();
    for _ in 0..repeats.max(1) {
        let r = run_case(&scene, &opts)?;
        if r.errors != warm.errors {
            return Err(format!(
                "{case} n={n} {}: repeated runs differ — results must be deterministic",
                cfg.label()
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
        scheme: cfg.scheme.clone(),
        variant: cfg.variant.clone(),
        degree: cfg.degree,
        cascade: dash(&cfg.cascade),
        n: if case == "ringleb" { n * n } else { n },
        error,
        wall_s: crate::harness::analysis::median(&walls),
        wall_min: walls[0],
        wall_max: walls[walls.len() - 1],
        warmup_s: warm.summary.wall_s,
        cost: warm.summary.neighbour_evaluations,
        steps: warm.summary.steps,
        passes: warm.summary.mood.passes_mean(),
        load: crate::harness::provenance::load_average().map(|l| l[0]),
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

/// Target errors for the "cheapest configuration" table: the values
/// `{1, 2, 5} × 10ᵏ` between the smallest and the largest error when these span
/// less than two decades, else the powers of ten between them (at most 10).
pub fn targets(errors: &[f64]) -> Vec<f64> {
    let errs: Vec<f64> = errors
        .iter()
        .copied()
        .filter(|e| e.is_finite() && *e > 0.0)
        .collect();
    if errs.is_empty() {
        return Vec::new();
    }
    let lo = errs.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = errs.iter().copied().fold(0.0, f64::max);
    let steps: &[f64] = if hi / lo < 100.0 {
        &[5.0, 2.0, 1.0]
    } else {
        &[1.0]
    };
    let mut out = Vec::new();
    let mut k = hi.log10().floor() as i32;
    while out.len() < 10 {
        let mut below = false;
        for &m in steps {
            // 10^k as a literal-accurate power (1e-2, not 0.010000000000000002).
            let t: f64 = format!("{m}e{k}").parse().unwrap_or(f64::NAN);
            if t < lo {
                below = true;
                break;
            }
            if t <= hi {
                out.push(t);
            }
        }
        if below {
            break;
        }
        k -= 1;
    }
    out
}

/// The cheapest points that reach an error target (see [`cheapest`]).
#[derive(Clone, Copy, Debug, Default)]
pub struct Cheapest<'a> {
    /// Least cost over every series (ties: the faster).
    pub by_cost: Option<&'a Point>,
    /// Least median wall time over every series (ties: the less costly).
    pub by_wall: Option<&'a Point>,
    /// Least cost over the SPH-ALE series.
    pub sph_ale_by_cost: Option<&'a Point>,
    /// Least wall time over the SPH-ALE series.
    pub sph_ale_by_wall: Option<&'a Point>,
    /// Least cost over the AV-SPH series.
    pub av_sph_by_cost: Option<&'a Point>,
    /// Least wall time over the AV-SPH series.
    pub av_sph_by_wall: Option<&'a Point>,
}

/// The cheapest points whose error is at most `eps` (points without an error —
/// failed runs — never count), by cost and by wall time, overall and per scheme.
pub fn cheapest<'a>(pts: &[&'a Point], eps: f64) -> Cheapest<'a> {
    let ok: Vec<&'a Point> = pts
        .iter()
        .copied()
        .filter(|p| p.error.is_some_and(|e| e <= eps))
        .collect();
    let by_cost = |f: &dyn Fn(&Point) -> bool| {
        ok.iter()
            .copied()
            .filter(|p| f(p))
            .min_by(|a, b| a.cost.cmp(&b.cost).then(a.wall_s.total_cmp(&b.wall_s)))
    };
    let by_wall = |f: &dyn Fn(&Point) -> bool| {
        ok.iter()
            .copied()
            .filter(|p| f(p))
            .min_by(|a, b| a.wall_s.total_cmp(&b.wall_s).then(a.cost.cmp(&b.cost)))
    };
    Cheapest {
        by_cost: by_cost(&|_| true),
        by_wall: by_wall(&|_| true),
        sph_ale_by_cost: by_cost(&|p| !p.is_av_sph()),
        sph_ale_by_wall: by_wall(&|p| !p.is_av_sph()),
        av_sph_by_cost: by_cost(&|p| p.is_av_sph()),
        av_sph_by_wall: by_wall(&|p| p.is_av_sph()),
    }
}

/// The work-precision figure of `case` (`label`: its error measure): error
/// against median wall time and against cost, one series per configuration of
/// [`configs`] that has points, styled by [`Config`]'s rules; the cost panel also
/// marks the Pareto front and carries the legend (the same series in the same
/// styles on both panels).
pub fn figure(case: &str, label: &str, pts: &[&Point]) -> Figure {
    let mut s_wall = Vec::new();
    let mut s_cost = Vec::new();
    for cfg in configs(case) {
        let sel: Vec<&&Point> = pts
            .iter()
            .filter(|p| cfg.matches(p) && p.error.is_some())
            .collect();
        if sel.is_empty() {
            continue;
        }
        let (style, color, filled, size) = cfg.style();
        let ys: Vec<f64> = sel.iter().map(|p| p.error.unwrap_or(1.0)).collect();
        let mk = |x: Vec<f64>| {
            Series::new(cfg.label(), x, ys.clone(), style)
                .with_color(color)
                .with_filled(filled)
                .with_size(size)
        };
        s_wall.push(mk(sel.iter().map(|p| p.wall_s.max(1e-6)).collect()));
        s_cost.push(mk(sel.iter().map(|p| p.cost as f64).collect()));
    }
    let mut front = pareto(pts, |p| p.cost as f64);
    front.sort_by_key(|p| p.cost);
    s_cost.push(
        Series::new(
            "Pareto front (cost)",
            front.iter().map(|p| p.cost as f64).collect(),
            front.iter().map(|p| p.error.unwrap_or(1.0)).collect(),
            Style::Markers(Marker::Circle),
        )
        .with_color(2)
        .with_filled(false)
        .with_size(2.6),
    );
    let guides = cost_guides(case, pts);
    let mut fig = Figure::new(
        vec![
            Panel::Xy {
                axes: Axes::new(
                    format!("{label} against wall time"),
                    "wall time (s)",
                    "error",
                )
                .log_log(),
                series: s_wall,
                legend: false,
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
    fig.title = Some(format!(
        "{label}: work against precision (legend on the right panel applies to both)"
    ));
    fig
}

/// The planned cases of the study: `(case, size, configuration)` for every case
/// of [`CASES`], every configuration of [`configs`] and every size of [`sizes`],
/// in that order (Ringleb's size is particles per side).
pub fn plan_cases() -> Vec<(&'static str, usize, Config)> {
    let mut v = Vec::new();
    for case in CASES {
        for cfg in configs(case) {
            for &n in sizes(case) {
                v.push((case, n, cfg.clone()));
            }
        }
    }
    v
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
    if args.sweep.jobs.is_some_and(|j| j > 1) {
        return Err(
            "--jobs: work-precision times its runs, and cases computed at the same time would distort each other's wall times; run it with --jobs 1 (or --shard on separate machines)"
                .into(),
        );
    }
    let at = plan_cases();
    let mut plan = Vec::new();
    for (case, n, cfg) in &at {
        let scene = scene_for(case, *n, cfg)?;
        plan.push(Planned::new(
            &slug(case, cfg, *n),
            scene,
            false,
            &format!("repeats={}", args.repeats),
        )?);
    }
    let fps: Vec<String> = plan
        .iter()
        .map(|p| {
            let json = serde_json::to_string(&p.scene).map_err(|e| e.to_string())?;
            Ok(fingerprint(&[
                crate::harness::code_hash(&p.scene),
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
    let compute = |k: usize, _progress: Option<&str>| -> Result<Point, String> {
        let (case, n, cfg) = &at[k];
        eprintln!("  {}: measuring", plan[k].id);
        let p = measure(case, *n, cfg, args.repeats)?;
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
    let mut csv = String::from("case,scheme,variant,degree,cascade,n,error,wall_s,cost,steps\n");
    for p in &points {
        let degree = if p.is_av_sph() {
            String::new()
        } else {
            p.degree.to_string()
        };
        let _ = writeln!(
            csv,
            "{},{},{},{},{},{},{},{:.4},{},{}",
            p.case,
            p.scheme,
            p.variant,
            degree,
            p.cascade,
            p.n,
            p.error
                .map(|e| format!("{e:.6e}"))
                .unwrap_or_else(|| "n/a".into()),
            p.wall_s,
            p.cost,
            p.steps
        );
    }
    std::fs::write(out.join("results.csv"), csv).map_err(|e| e.to_string())?;
    report::write_results(&out, &points)?;
    for (case, label) in SECTIONS {
        let pts: Vec<&Point> = points.iter().filter(|p| p.case == case).collect();
        let fig = figure(case, label, &pts);
        save(&fig, &out.join(format!("{case}_work_precision"))).map_err(|e| e.to_string())?;
    }
    let mut m = report::report(args.repeats, &points);
    m.push_str(&missing_note("work-precision", &missing));
    std::fs::write(out.join("report.md"), &m).map_err(|e| e.to_string())?;
    eprintln!("wrote {}", out.join("report.md").display());
    print_summary(&first_table(&m), &[]);
    if !report_complete(&missing) {
        return Ok(false);
    }
    Ok(true)
}

/// The range of the points' recorded 1-minute load averages, e.g. `1.9–8.7`.
fn load_range(points: &[Point]) -> String {
    let l: Vec<f64> = points.iter().filter_map(|p| p.load).collect();
    if l.is_empty() {
        return "not recorded".into();
    }
    let lo = l.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = l.iter().copied().fold(0.0, f64::max);
    let med = crate::harness::analysis::median(&l);
    format!("{lo:.1}–{hi:.1} (median {med:.1}) on {} cores", num_cpus())
}

/// Cores of the machine (for the load average's scale).
fn num_cpus() -> usize {
    std::thread::available_parallelism()
        .map(|n| n.get())
        .unwrap_or(1)
}
