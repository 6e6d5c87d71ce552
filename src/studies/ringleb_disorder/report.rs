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
use crate::harness::ringleb_setup::DISORDER_RESOLUTIONS;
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
    write_results_json(out, r, &comparable(r))?;
    figure(out, r)?;
    std::fs::write(out.join("report.md"), markdown(r, args) + note).map_err(|e| e.to_string())?;
    Ok(())
}

/// The common section of results.json (`study compare`): every case by its
/// id (`ringleb-d<degree>-n<n>` on the lattice, `…-a<amplitude>-s<seed>` on
/// disordered particles), every norm of every measured variable.
fn comparable(r: &Results) -> Comparable {
    let id = |x: &super::Row| {
        if x.amplitude > 0.0 {
            format!(
                "ringleb-d{}-n{}-a{}-s{}",
                x.degree, x.n_axis, x.amplitude, x.seed
            )
        } else {
            format!("ringleb-d{}-n{}", x.degree, x.n_axis)
        }
    };
    Comparable {
        study: "ringleb-disorder".into(),
        cases: r
            .rows
            .iter()
            .map(|x| CaseResult::from_stored(id(x), &x.case))
            .collect(),
    }
}

/// The convergence figure: L2 entropy error against N per degree and
/// disorder amplitude.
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
