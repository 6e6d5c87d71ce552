//! The disordered-Ringleb study's report text: results.json, report.md and the
//! convergence figure, written from the measured rows. Presentation only: the
//! numbers come from the study's module.

use super::Results;
use crate::harness::analysis::LsqOrder;
use crate::harness::compare::{CaseResult, Comparable, write_results_json};
use crate::harness::convergence::{
    self, NAMES, error_panel, error_series, footer, generated_by, order_guide, out_flag,
    residual_text, resolutions_flag, set_flags,
};
use crate::harness::ringleb_setup::Args;
use crate::harness::ringleb_setup::{DISORDER_PRESETS, DISORDER_RESOLUTIONS};
use crate::harness::sci;
use crate::plot::{Figure, Marker, Series, Style, save};
use std::fmt::Write as _;
use std::path::Path;

/// Writes `results.csv`, `results.json`, `report.md` and the convergence
/// figure into `out`.
pub(super) fn write_outputs(
    out: &Path,
    r: &Results,
    args: &Args,
    note: &str,
) -> Result<(), String> {
    let mut csv = String::from("preset,degree,amplitude,seed,n,entropy_l2,wall_s,steps\n");
    for row in &r.rows {
        let _ = writeln!(
            csv,
            "{},{},{},{},{},{},{:.3},{}",
            row.preset,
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
    write_results_json(out, r, &comparable(r))?;
    figure(out, r)?;
    std::fs::write(out.join("report.md"), markdown(r, args) + note).map_err(|e| e.to_string())?;
    Ok(())
}

/// The common section of results.json (`study compare`): every case by its
/// slug ([`super::case_slug`]: `ringleb-d<degree>-n<n>` on the lattice,
/// `…-a<amplitude>-s<seed>` on disordered particles, `ringleb-robust-…` for
/// the robust series), every norm of every measured variable.
fn comparable(r: &Results) -> Comparable {
    let id = |x: &super::Row| super::case_slug(&x.preset, x.degree, x.n_axis, x.amplitude, x.seed);
    Comparable {
        study: "ringleb-disorder".into(),
        cases: r
            .rows
            .iter()
            .map(|x| CaseResult::from_stored(id(x), &x.case))
            .collect(),
    }
}

/// The convergence figure: L2 entropy error against N, a row of panels per
/// series (preset), a column per degree, per disorder amplitude.
fn figure(out: &Path, r: &Results) -> Result<(), String> {
    let mut panels = Vec::new();
    for preset in &r.presets {
        for &d in &r.study.degrees {
            let mut series = Vec::new();
            let pts = |a: f64| -> (Vec<f64>, Vec<f64>) {
                r.rows
                    .iter()
                    .filter(|x| x.preset == *preset && x.degree == d && x.amplitude == a)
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
                    .filter(|s| s.preset == *preset && s.degree == d && s.amplitude == a)
                    .filter_map(|s| s.mean.map(|m| (s.n as f64, m)))
                    .unzip();
                series.push(
                    Series::new(format!("amplitude {a}: mean"), mx, my, Style::Dashed)
                        .with_color(k + 1),
                );
            }
            panels.push(error_panel(
                format!("{preset}: {} (degree {d})", NAMES[d]),
                "L2 entropy error",
                series,
                guides,
            ));
        }
    }
    // One vertical range per degree over the series, so that the rows compare.
    let nd = r.study.degrees.len().max(1);
    for (k, &d) in r.study.degrees.iter().enumerate() {
        let ys: Vec<f64> = r
            .rows
            .iter()
            .filter(|x| x.degree == d)
            .filter_map(|x| x.entropy_l2)
            .filter(|e| *e > 0.0)
            .collect();
        let lo = ys.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = ys.iter().copied().fold(0.0, f64::max);
        if !(lo.is_finite() && hi > lo) {
            continue;
        }
        for p in panels.iter_mut().skip(k).step_by(nd) {
            if let crate::plot::Panel::Xy { axes, .. } = p {
                axes.y_range = Some((lo / 1.25, hi * 1.25));
            }
        }
    }
    let columns = r.study.degrees.len().clamp(1, 4);
    let fig = Figure {
        panels,
        columns,
        panel_width: 560,
        panel_height: 440,
        title: Some(
            "Ringleb on disordered particles: L2 entropy error; a row per preset; offsets of at most amplitude × spacing per axis"
                .into(),
        ),
    };
    save(&fig, &out.join("fig-disorder")).map_err(|e| e.to_string())?;
    Ok(())
}

/// What each series is (a paragraph of the report).
fn series_text(presets: &[String], sets: &[String]) -> String {
    let mut t = String::from("Series:");
    for p in presets {
        t.push_str(match p.as_str() {
            "paper" => " `paper`, the scene as it is: the paper's detector chain and pair sums (eq. 3) with the solver's default MLS stencil (radius 1 hᵢ, eq. 14's weights, eq. 15's derivatives from the fit's coefficients; not the Table 1 reading of `studies/ringleb.json`, field `reading`, so that this series measures the stencil on which issue 27 found cubic to diverge off the lattice);",
            "robust" => " `robust` (`scheme.preset = \"robust\"`, docs/studies.md § the presets): on fixed 2D particles the smooth MLS stencil of 1.25 hᵢ (`mls_support`, weights truncated at the stencil radius), the Richardson pair sums with pair vectors fitted to their first and second moments (`divergence = \"richardson-moments\"`, exact for quadratic fluxes on any cloud; docs/studies.md § moment-consistent pair vectors), its gated detector chain with the limited fallback;",
            // `run` accepts only the two presets above.
            _ => " (a preset this report does not describe);",
        });
    }
    t.pop();
    t.push_str(". The lattice is run by each series with its own settings.");
    if !sets.is_empty() {
        let _ = write!(
            t,
            " Every case also takes the overrides {} (`--set`), which replace what the series' description above says of the same settings.",
            convergence::code_list(sets)
        );
    }
    t.push('\n');
    t
}

/// A least-squares order with its 95 % interval, `n/a` when not computed.
fn lsq_text(o: &Option<LsqOrder>) -> String {
    convergence::lsq_text(o, 3, "(2 points)")
}

/// The markdown of `report.md`: errors and orders per degree and amplitude,
/// the claims and the provenance.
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
    if r.presets.join(",") != DISORDER_PRESETS {
        let _ = write!(cmd, " --presets {}", r.presets.join(","));
    }
    cmd.push_str(&set_flags(&r.sets));
    if let Some(h) = &args.reuse_code {
        let _ = write!(cmd, " --reuse-code {h}");
    }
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
    let _ = writeln!(m, "{}", series_text(&r.presets, &r.sets));
    let _ = writeln!(
        m,
        "![L2 entropy error against N](fig-disorder.png)\n\n(`fig-disorder.svg`, `fig-disorder.pdf`: vector versions. A row of panels per series. Circles on a line: the lattice; crosses: each seed; dashed: the mean over seeds; triangle: the nominal order d + 1 in h.)\n"
    );
    let _ = writeln!(
        m,
        "## Orders (least squares over seeds and N, 95 % interval)\n"
    );
    let mut head = String::from("| series | scheme | lattice |");
    let mut rule = String::from("|---|---|---|");
    for a in &r.amplitudes {
        let _ = write!(head, " amplitude {a} |");
        rule.push_str("---|");
    }
    let _ = writeln!(m, "{head}\n{rule}");
    for preset in &r.presets {
        for &d in &r.study.degrees {
            let mut line = format!("| {preset} | {} |", NAMES[d]);
            for a in std::iter::once(0.0).chain(r.amplitudes.iter().copied()) {
                let f = r
                    .fits
                    .iter()
                    .find(|f| f.preset == *preset && f.degree == d && f.amplitude == a)
                    .and_then(|f| f.order);
                let _ = write!(line, " {} |", lsq_text(&f));
            }
            let _ = writeln!(m, "{line}");
        }
    }
    let _ = writeln!(m, "\n## Errors over the seeds\n");
    let _ = writeln!(
        m,
        "| series | scheme | amplitude | N | lattice | mean | spread (std) | min | max | mean / lattice | seeds |"
    );
    let _ = writeln!(m, "|---|---|---|---|---|---|---|---|---|---|---|");
    for s in &r.spreads {
        let ratio = match (s.mean, s.lattice) {
            (Some(a), Some(b)) => format!("{:.2}", a / b),
            _ => "n/a".into(),
        };
        let _ = writeln!(
            m,
            "| {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} |",
            s.preset,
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
        "| series | scheme | amplitude | seed | N | L2 entropy | steps | wall s | final residual | stencils widened (max) | capped (max) | share at degree 0 | failure |"
    );
    let _ = writeln!(m, "|---|---|---|---|---|---|---|---|---|---|---|---|---|");
    for row in &r.rows {
        let s = &row.case.summary;
        let _ = writeln!(
            m,
            "| {} | {} | {} | {} | {} | {} | {} | {:.2} | {} | {} | {} | {:.4} | {} |",
            row.preset,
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
    if let Some((h, ids)) = &r.reused_from_code {
        let _ = writeln!(
            m,
            "- {} of the {} cases were computed by an earlier solver (source hash, or one of the comma-separated hashes: {h}) and reused here (`--reuse-code`: the numbers of those solvers are this one's, checked by the golden cases; their ids are in results.json, `reused_from_code`)",
            ids.len(),
            r.rows.len()
        );
    }
    m
}
