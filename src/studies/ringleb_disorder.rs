//! Ringleb on disordered particles (issue 18; `study ringleb --disorder`,
//! docs/studies.md): the Ringleb study of [`crate::studies::ringleb`] with the interior
//! particles of each lattice moved by the `perturbed` layout (a uniform random
//! offset of at most `amplitude` spacings per axis, volumes kept, ghosts left
//! on the lattice), for several amplitudes and seeds. Per degree, amplitude and
//! N the report gives the mean, spread (sample standard deviation) and range of
//! the L2 entropy error (eq. 17) over the seeds, beside the lattice's, and the
//! least-squares order over every (seed, N) point with its 95 % interval, beside
//! the lattice's.

use crate::harness::analysis::LsqOrder;
use crate::harness::convergence::{
    self, NAMES, Plan, Ran, error_panel, error_series, footer, generated_by, measured, order_guide,
    out_flag, residual_text, resolutions_flag, series_order, set_flags,
};
use crate::harness::provenance::Provenance;
use crate::harness::ringleb_setup::{self, Args, StudyFile};
use crate::harness::sweep::{missing_note, report_complete};
use crate::harness::{StoredCase, sci};
use crate::plot::{Figure, Marker, Series, Style, save};
use serde::{Deserialize, Serialize};
use std::fmt::Write as _;
use std::path::Path;

/// The divergence guard of the disordered runs (`time.steady.diverge`): a run
/// whose entropy residual exceeds this factor times its first step's stops with
/// a failure. Cubic MOOD on disordered particles moves away from the steady
/// state (32², amplitude 0.25: the residual passes 100× its first value at
/// step 18 and, unguarded, was still rising at the time cap t = 100 after
/// 9 182 steps); the lattice runs of degrees 1–3 and the disordered ones of
/// degrees 1–2 (32², amplitude 0.25, seed 1) finish unchanged with it. Not
/// applied to the lattice cases, which keep the lattice study's ids.
pub const DIVERGE: f64 = 100.0;

/// One case: `amplitude = 0` is the lattice.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Row {
    /// Degree.
    pub degree: usize,
    /// Offset amplitude in spacings (0: the lattice).
    pub amplitude: f64,
    /// Seed of the offsets (0 for the lattice).
    pub seed: u64,
    /// Particles per axis.
    pub n_axis: usize,
    /// Particles.
    pub n: usize,
    /// L2 entropy error, `None` if the run failed.
    pub entropy_l2: Option<f64>,
    /// The stored case.
    pub case: StoredCase,
}

/// Statistics over the seeds of one (degree, amplitude, N).
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Spread {
    /// Degree.
    pub degree: usize,
    /// Amplitude.
    pub amplitude: f64,
    /// Particles.
    pub n: usize,
    /// Seeds with a finite error.
    pub count: usize,
    /// Mean error.
    pub mean: Option<f64>,
    /// Sample standard deviation (`None` with fewer than two seeds).
    pub std: Option<f64>,
    /// Smallest error.
    pub min: Option<f64>,
    /// Largest error.
    pub max: Option<f64>,
    /// The lattice's error at this N.
    pub lattice: Option<f64>,
}

/// Least-squares order of one (degree, amplitude) over seeds and N.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct OrderFit {
    /// Degree.
    pub degree: usize,
    /// Amplitude (0: the lattice).
    pub amplitude: f64,
    /// The fit over every finite (seed, N) point; `None` if any run failed.
    pub order: Option<LsqOrder>,
}

/// `results.json` of the disorder study.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Results {
    /// The Ringleb study file as run.
    pub study: StudyFile,
    /// Lattices (per axis).
    pub resolutions: Vec<usize>,
    /// Amplitudes (spacings).
    pub amplitudes: Vec<f64>,
    /// Seeds.
    pub seeds: Vec<u64>,
    /// Overrides applied to every case.
    pub sets: Vec<String>,
    /// Every case.
    pub rows: Vec<Row>,
    /// Per (degree, amplitude, N).
    pub spreads: Vec<Spread>,
    /// Per (degree, amplitude).
    pub fits: Vec<OrderFit>,
    /// Total wall time of the cases, seconds.
    pub total_wall_s: f64,
    /// Solver source hash.
    pub solver_hash: String,
    /// Provenance.
    pub provenance: Provenance,
}

pub use crate::harness::ringleb_setup::DISORDER_RESOLUTIONS;

/// Mean, sample standard deviation, min and max of `v` (empty: all `None`).
pub fn spread(v: &[f64]) -> (Option<f64>, Option<f64>, Option<f64>, Option<f64>) {
    if v.is_empty() {
        return (None, None, None, None);
    }
    let n = v.len() as f64;
    let mean = v.iter().sum::<f64>() / n;
    let std = (v.len() >= 2)
        .then(|| (v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt());
    let min = v.iter().copied().fold(f64::INFINITY, f64::min);
    let max = v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    (Some(mean), std, Some(min), Some(max))
}

/// Runs the disorder study (`study ringleb --disorder`).
pub fn run(args: &Args) -> Result<bool, String> {
    let mut study = ringleb_setup::prepare(args)?;
    if let Some(d) = &args.degrees {
        if d.is_empty() || d.iter().any(|x| !study.degrees.contains(x)) {
            return Err(format!(
                "--degrees: each must be one of the study file's degrees {:?}, got {d:?}",
                study.degrees
            ));
        }
        study.degrees = d.clone();
    }
    let study = &study;
    let amps = &args.amplitudes;
    if amps.is_empty()
        || amps
            .iter()
            .any(|a| !(a.is_finite() && *a > 0.0 && *a < 0.5))
    {
        return Err(format!(
            "--amplitudes: each must be in (0, 0.5) spacings, got {amps:?}"
        ));
    }
    if args.seeds.is_empty() {
        return Err("--seeds: needs at least one seed".into());
    }
    let c = &args.common;
    let res = c.lattices(&study.quick_resolutions, &args.disorder_resolutions)?;
    let out = c.out_dir("ringleb-disorder");
    let mut configs: Vec<(f64, u64)> = vec![(0.0, 0)];
    for &a in amps {
        for &s in &args.seeds {
            configs.push((a, s));
        }
    }
    let mut plan = Plan::default();
    for &d in &study.degrees {
        for &(a, seed) in &configs {
            for &n in &res {
                let mut sets = vec![
                    format!("scheme.degree={d}"),
                    format!("scheme.mood={}", study.mood),
                ];
                let slug = if a > 0.0 {
                    sets.push("particles.layout=perturbed".into());
                    sets.push(format!("particles.amplitude={a}"));
                    sets.push(format!("particles.seed={seed}"));
                    sets.push(format!("time.steady.diverge={DIVERGE:e}"));
                    format!("ringleb-d{d}-n{n}-a{a}-s{seed}")
                } else {
                    format!("ringleb-d{d}-n{n}")
                };
                plan.push((d, a, seed), n, &slug, &study.scene, sets, &c.sets)?;
            }
        }
    }
    // Its own store (and Slurm scripts), apart from the lattice study's.
    let sweep = c.sweep.with_store_of("ringleb-disorder");
    let Some(Ran {
        points, missing, ..
    }) = plan.drive("ringleb", &sweep, c.fresh, None)?
    else {
        return Ok(true);
    };
    std::fs::create_dir_all(&out).map_err(|e| format!("{}: {e}", out.display()))?;
    let rows: Vec<Row> = points
        .into_iter()
        .map(|p| {
            let (degree, amplitude, seed) = p.key;
            Row {
                degree,
                amplitude,
                seed,
                n_axis: p.n_axis,
                n: p.n_axis * p.n_axis,
                entropy_l2: measured(&p.case, |c| c.l2("entropy")),
                case: p.case,
            }
        })
        .collect();
    let mut spreads = Vec::new();
    let mut fits = Vec::new();
    for &d in &study.degrees {
        let lattice_at = |n: usize| {
            rows.iter()
                .find(|r| r.degree == d && r.amplitude == 0.0 && r.n == n)
                .and_then(|r| r.entropy_l2)
        };
        for a in std::iter::once(0.0).chain(amps.iter().copied()) {
            let mine: Vec<&Row> = rows
                .iter()
                .filter(|r| r.degree == d && r.amplitude == a)
                .collect();
            let pts: Vec<(usize, Option<f64>)> = mine.iter().map(|r| (r.n, r.entropy_l2)).collect();
            fits.push(OrderFit {
                degree: d,
                amplitude: a,
                order: series_order(&pts),
            });
            if a == 0.0 {
                continue;
            }
            for &n in &res {
                let v: Vec<f64> = mine
                    .iter()
                    .filter(|r| r.n_axis == n)
                    .filter_map(|r| r.entropy_l2)
                    .collect();
                let (mean, std, min, max) = spread(&v);
                spreads.push(Spread {
                    degree: d,
                    amplitude: a,
                    n: n * n,
                    count: v.len(),
                    mean,
                    std,
                    min,
                    max,
                    lattice: lattice_at(n * n),
                });
            }
        }
    }
    let results = Results {
        study: study.clone(),
        resolutions: res,
        amplitudes: amps.clone(),
        seeds: args.seeds.clone(),
        sets: c.sets.clone(),
        total_wall_s: rows.iter().map(|r| r.case.summary.wall_s).sum(),
        rows,
        spreads,
        fits,
        solver_hash: crate::harness::SOLVER_HASH.to_string(),
        provenance: Provenance::collect(rayon::current_num_threads()),
    };
    let note = missing_note("ringleb", &missing);
    write_outputs(&out, &results, args, &note)?;
    eprintln!("wrote {}", out.join("report.md").display());
    if !report_complete(&missing) {
        return Ok(false);
    }
    if c.gate {
        eprintln!("gate: --disorder has no gate (the report is a measurement)");
    }
    Ok(true)
}

fn write_outputs(out: &Path, r: &Results, args: &Args, note: &str) -> Result<(), String> {
    let mut csv = String::from("degree,amplitude,seed,n,entropy_l2,wall_s,steps\n");
    for row in &r.rows {
        let _ = writeln!(
            csv,
            "{},{},{},{},{},{:.3},{}",
            row.degree,
            row.amplitude,
            row.seed,
            row.n,
            row.entropy_l2
                .map(|e| format!("{e:.6e}"))
                .unwrap_or_else(|| "n/a".into()),
            row.case.summary.wall_s,
            row.case.summary.steps
        );
    }
    std::fs::write(out.join("results.csv"), csv).map_err(|e| e.to_string())?;
    let js = serde_json::to_string_pretty(r).map_err(|e| e.to_string())?;
    std::fs::write(out.join("results.json"), js + "\n").map_err(|e| e.to_string())?;
    figure(out, r)?;
    std::fs::write(out.join("report.md"), markdown(r, args) + note).map_err(|e| e.to_string())?;
    Ok(())
}

fn figure(out: &Path, r: &Results) -> Result<(), String> {
    let mut panels = Vec::new();
    for &d in &r.study.degrees {
        let mut series = Vec::new();
        let pts = |a: f64| -> (Vec<f64>, Vec<f64>) {
            r.rows
                .iter()
                .filter(|x| x.degree == d && x.amplitude == a)
                .filter_map(|x| x.entropy_l2.map(|e| (x.n as f64, e)))
                .unzip()
        };
        let (lx, ly) = pts(0.0);
        let mut guides = Vec::new();
        if !lx.is_empty() {
            guides.push(order_guide(d + 1, 0, Some(0)));
            series.push(error_series("lattice", (lx, ly), 0, true));
        }
        for (k, &a) in r.amplitudes.iter().enumerate() {
            let (x, y) = pts(a);
            if x.is_empty() {
                continue;
            }
            series.push(
                Series::new(
                    format!("amplitude {a}: each seed"),
                    x,
                    y,
                    Style::Markers(Marker::Cross),
                )
                .with_color(k + 1),
            );
            let (mx, my): (Vec<f64>, Vec<f64>) = r
                .spreads
                .iter()
                .filter(|s| s.degree == d && s.amplitude == a)
                .filter_map(|s| s.mean.map(|m| (s.n as f64, m)))
                .unzip();
            series.push(
                Series::new(format!("amplitude {a}: mean"), mx, my, Style::Dashed)
                    .with_color(k + 1),
            );
        }
        panels.push(error_panel(
            format!("{} (degree {d})", NAMES[d]),
            "L2 entropy error",
            series,
            guides,
        ));
    }
    let columns = panels.len().min(2);
    let fig = Figure {
        panels,
        columns,
        panel_width: 640,
        panel_height: 480,
        title: Some(
            "Ringleb on disordered particles: L2 entropy error; offsets of at most amplitude × spacing per axis"
                .into(),
        ),
    };
    save(&fig, &out.join("fig-disorder")).map_err(|e| e.to_string())?;
    Ok(())
}

fn lsq_text(o: &Option<LsqOrder>) -> String {
    convergence::lsq_text(o, 3, "(2 points)")
}

fn markdown(r: &Results, args: &Args) -> String {
    let mut m = String::new();
    let _ = writeln!(m, "# Ringleb on disordered particles\n");
    let mut cmd = String::from(" --disorder");
    let default: Vec<usize> = DISORDER_RESOLUTIONS
        .split(',')
        .filter_map(|n| n.parse().ok())
        .collect();
    cmd.push_str(&resolutions_flag(
        &r.resolutions,
        &default,
        args.common.quick.then_some(&r.study.quick_resolutions[..]),
    ));
    if let Some(d) = &args.degrees {
        let _ = write!(
            cmd,
            " --degrees {}",
            d.iter()
                .map(|x| x.to_string())
                .collect::<Vec<_>>()
                .join(",")
        );
    }
    let join = |v: Vec<String>| v.join(",");
    let _ = write!(
        cmd,
        " --amplitudes {} --seeds {}",
        join(r.amplitudes.iter().map(|a| a.to_string()).collect()),
        join(r.seeds.iter().map(|s| s.to_string()).collect())
    );
    cmd.push_str(&set_flags(&r.sets));
    let out = args.common.out.as_ref().map(|d| d.display().to_string());
    cmd.push_str(&out_flag(out.as_deref()));
    m.push_str(&generated_by("ringleb", &cmd));
    let _ = writeln!(
        m,
        "The Ringleb study (`studies/ringleb.json`: domain `[−1.15, −0.75] × [0.15, 0.55]`, Eulerian particles, a ghost layer from the exact solution, marched to a steady state, MOOD on) with the interior particles of each n × n lattice (n = {}) moved by the `perturbed` layout: a uniform random offset of at most `amplitude` spacings on each axis, volumes kept at the lattice's, the ghost layer left on the lattice. Amplitudes {:?} spacings, seeds {:?}. Error: L2 entropy error (eq. 17). Spread: sample standard deviation over the seeds. Orders: least squares of ln E against ln h, h ∝ N^(−1/2), over every (seed, N) point, with Student's 95 % interval.\n",
        r.resolutions
            .iter()
            .map(|n| n.to_string())
            .collect::<Vec<_>>()
            .join(", "),
        r.amplitudes,
        r.seeds
    );
    let _ = writeln!(
        m,
        "![L2 entropy error against N](fig-disorder.png)\n\n(`fig-disorder.svg`, `fig-disorder.pdf`: vector versions. Circles on a line: the lattice; crosses: each seed; dashed: the mean over seeds; triangle: the nominal order d + 1 in h.)\n"
    );
    let _ = writeln!(
        m,
        "## Orders (least squares over seeds and N, 95 % interval)\n"
    );
    let mut head = String::from("| scheme | lattice |");
    let mut rule = String::from("|---|---|");
    for a in &r.amplitudes {
        let _ = write!(head, " amplitude {a} |");
        rule.push_str("---|");
    }
    let _ = writeln!(m, "{head}\n{rule}");
    for &d in &r.study.degrees {
        let mut line = format!("| {} |", NAMES[d]);
        for a in std::iter::once(0.0).chain(r.amplitudes.iter().copied()) {
            let f = r
                .fits
                .iter()
                .find(|f| f.degree == d && f.amplitude == a)
                .and_then(|f| f.order);
            let _ = write!(line, " {} |", lsq_text(&f));
        }
        let _ = writeln!(m, "{line}");
    }
    let _ = writeln!(m, "\n## Errors over the seeds\n");
    let _ = writeln!(
        m,
        "| scheme | amplitude | N | lattice | mean | spread (std) | min | max | mean / lattice | seeds |"
    );
    let _ = writeln!(m, "|---|---|---|---|---|---|---|---|---|---|");
    for s in &r.spreads {
        let ratio = match (s.mean, s.lattice) {
            (Some(a), Some(b)) => format!("{:.2}", a / b),
            _ => "n/a".into(),
        };
        let _ = writeln!(
            m,
            "| {} | {} | {} | {} | {} | {} | {} | {} | {} | {} |",
            NAMES[s.degree],
            s.amplitude,
            s.n,
            sci(s.lattice),
            sci(s.mean),
            sci(s.std),
            sci(s.min),
            sci(s.max),
            ratio,
            s.count
        );
    }
    let _ = writeln!(m, "\n## Cost of each run\n");
    let _ = writeln!(
        m,
        "| scheme | amplitude | seed | N | L2 entropy | steps | wall s | final residual | stencils widened (max) | capped (max) | share at degree 0 | failure |"
    );
    let _ = writeln!(m, "|---|---|---|---|---|---|---|---|---|---|---|---|");
    for row in &r.rows {
        let s = &row.case.summary;
        let _ = writeln!(
            m,
            "| {} | {} | {} | {} | {} | {} | {:.2} | {} | {} | {} | {:.4} | {} |",
            NAMES[row.degree],
            row.amplitude,
            row.seed,
            row.n,
            sci(row.entropy_l2),
            s.steps,
            s.wall_s,
            residual_text(s.steady),
            s.mood.extended_max,
            s.mood.capped_max,
            s.mood.degree_share()[0],
            s.failure
                .as_ref()
                .map(|f| format!("FAILED: {f}"))
                .unwrap_or_default()
        );
    }
    m.push('\n');
    m.push_str(&footer(r.total_wall_s, &r.provenance, &r.solver_hash));
    m
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spread_is_the_sample_statistics() {
        let (mean, std, min, max) = spread(&[1.0, 2.0, 4.0]);
        assert!((mean.unwrap() - 7.0 / 3.0).abs() < 1e-15);
        // Sample variance: ((4/3)² + (1/3)² + (5/3)²)/2 = 7/3.
        assert!((std.unwrap() - (7.0f64 / 3.0).sqrt()).abs() < 1e-15);
        assert_eq!((min, max), (Some(1.0), Some(4.0)));
        assert_eq!(spread(&[3.0]).1, None);
        assert_eq!(spread(&[]).0, None);
    }
}
