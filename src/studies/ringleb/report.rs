//! The Ringleb study's report text (paper §4.1, Table 1, Fig. 5): results.json,
//! report.md, table1.tex and the convergence figure, written from the measured
//! rows. Presentation only: the numbers come from the study's module.

use super::Results;
use crate::harness::analysis::{LsqOrder, fmt_opt};
use crate::harness::compare::{CaseResult, Comparable, write_results_json};
use crate::harness::convergence::{
    self, NAMES, error_panel, error_series, footer, generated_by, order_guide, out_flag,
    overrides_line, residual_text, resolutions_flag, set_flags,
};
use crate::harness::sci;
use crate::plot::{Figure, Marker, Series, Style, save};
use std::fmt::Write as _;
use std::path::Path;

/// Writes `results.csv`, `results.json`, `report.md`, `table1.tex` and the
/// convergence figure into `out`.
pub(super) fn write_outputs(out: &Path, r: &Results, note: &str) -> Result<(), String> {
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
    write_results_json(out, r, &comparable(r))?;
    figure(out, r)?;
    std::fs::write(out.join("table1.tex"), latex(r)).map_err(|e| e.to_string())?;
    std::fs::write(out.join("report.md"), markdown(r) + note).map_err(|e| e.to_string())?;
    Ok(())
}

/// The common section of results.json (`study compare`): every case by its
/// id `ringleb-d<degree>-n<n>`, every norm of every measured variable.
fn comparable(r: &Results) -> Comparable {
    Comparable {
        study: "ringleb".into(),
        cases: r
            .rows
            .iter()
            .map(|x| {
                CaseResult::from_stored(format!("ringleb-d{}-n{}", x.degree, x.n_axis), &x.case)
            })
            .chain(r.external.iter().flat_map(|e| {
                e.rows.iter().map(|x| {
                    CaseResult::from_stored(format!("ringleb-{}-n{}", e.name, x.n_axis), &x.case)
                })
            }))
            .collect(),
    }
}

/// The convergence figure (paper Fig. 5): L2 entropy error against N per
/// degree, with order guides.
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
    if let Some(e) = &r.external {
        let pts: Vec<(f64, f64)> = e
            .rows
            .iter()
            .filter_map(|x| x.entropy_l2.map(|v| (x.n as f64, v)))
            .collect();
        if !pts.is_empty() {
            series.push(error_series(
                format!("{} (external)", e.name),
                pts.into_iter().unzip(),
                5,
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

/// A least-squares order with its 95 % interval, `n/a` when not computed.
fn lsq_text(o: &Option<LsqOrder>) -> String {
    convergence::lsq_text(o, 3, "(2 points: no interval)")
}

/// The paragraph naming the study file's `reading` (the settings the paper
/// leaves open, applied to every case), or the solver's defaults.
fn reading_line(reading: &[String]) -> String {
    if reading.is_empty() {
        return "Stencil reading: the solver's defaults (MLS stencil of radius 1 hᵢ, eq. 15's derivatives from the fit's coefficients); the study file's `reading` is empty.\n\n".into();
    }
    format!(
        "Stencil reading (`studies/ringleb.json`, field `reading`, applied to every case before any `--set`): {}. The paper gives neither the MLS stencil radius nor how the derivatives of eq. 15 are taken; this is the reading of those two that reproduces its Table 1 best over every degree with one radius (docs/studies.md § Table 1 at the best reading of the paper). The solver's defaults, which every other study and `study run ringleb` use, are a radius of 1 hᵢ and the fit's coefficients.\n\n",
        convergence::code_list(reading)
    )
}

/// The markdown of `report.md`: Table 1 beside the paper's, the orders, the
/// claims and the provenance.
pub(super) fn markdown(r: &Results) -> String {
    let mut m = String::new();
    let _ = writeln!(
        m,
        "# Ringleb convergence study (paper §4.1, Table 1, Fig. 5)\n"
    );
    let mut ran: Vec<usize> = r
        .rows
        .iter()
        .filter(|x| x.degree == r.study.degrees[0])
        .map(|x| x.n_axis)
        .collect();
    if let Some(e) = &r.external {
        ran = e.rows.iter().map(|x| x.n_axis).collect();
    }
    let mut flags = resolutions_flag(
        &ran,
        &r.study.resolutions,
        r.quick.then_some(&r.study.quick_resolutions[..]),
    );
    flags.push_str(&set_flags(&r.sets));
    if let Some((h, _)) = &r.reused_from_code {
        let _ = write!(flags, " --reuse-code {h}");
    }
    if let Some(e) = &r.external {
        flags.push_str(&e.flags);
    }
    flags.push_str(&out_flag(r.out_arg.as_deref()));
    m.push_str(&generated_by("ringleb", &flags));
    let _ = writeln!(
        m,
        "Eulerian particles on uniform lattices of `[−1.15, −0.75] × [0.15, 0.55]`, a fixed ghost layer filled from the exact hodograph solution, initial state exact, marched to a steady state (rule: `studies/scenes/ringleb.json`). Error: L2 norm of the relative entropy deviation (eq. 17); order: eq. 18. SPH-MOOD-MLS rows use MOOD with the cascade down to the parachute.\n"
    );
    m.push_str(&reading_line(&r.study.reading));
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
    if let Some(e) = &r.external {
        external_table(&mut m, e);
    }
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
        "Thresholds (`studies/ringleb.json`): base order over the sweep in [{}, {}], linear order over the finest three in [{}, {}] (an order far above nominal fails too: a broken error measure), quadratic and cubic errors ≤ linear at every N: {}.\n",
        r.study.gates.base_order_min,
        r.study.gates.base_order_max,
        r.study.gates.linear_order_min,
        r.study.gates.linear_order_max,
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
    cost_table(&mut m, r);
    m.push('\n');
    m.push_str(&footer(r.total_wall_s, &r.provenance, &r.solver_hash));
    if let Some((h, ids)) = &r.reused_from_code {
        let _ = writeln!(
            m,
            "- {} cases were computed by an earlier solver (source hash, or one of the comma-separated hashes: {h}) and reused here (`--reuse-code`): {}",
            ids.len(),
            ids.join(", ")
        );
    }
    m
}

/// The external program's series: its errors and orders beside nothing of
/// the paper's (Table 1 holds the paper's schemes only).
fn external_table(m: &mut String, e: &super::ExternalSeries) {
    let _ = writeln!(m, "## External series `{}`\n", e.name);
    let _ = writeln!(
        m,
        "| N | L2 entropy error | order | steps | t | wall s | failure |"
    );
    let _ = writeln!(m, "|---|---|---|---|---|---|---|");
    for x in &e.rows {
        let s = &x.case.summary;
        let _ = writeln!(
            m,
            "| {} | {} | {} | {} | {:.3} | {:.2} | {} |",
            x.n,
            sci(x.entropy_l2),
            fmt_opt(x.order, 3),
            s.steps,
            s.t_final,
            s.wall_s,
            s.failure.as_deref().unwrap_or("")
        );
    }
    let _ = writeln!(
        m,
        "\nLeast-squares order over the sweep: {}; over the finest three levels: {}. Drawn in the figure as `{} (external)`.\n",
        lsq_text(&e.all),
        lsq_text(&e.finest3),
        e.name
    );
}

/// The cost and MOOD statistics of each run (a table of `report.md`).
fn cost_table(m: &mut String, r: &Results) {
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
        let _ = writeln!(
            m,
            "| {} | {} | {} | {:.3} | {} | {:.2} | {:.3e} | {:.3} / {} | {} | {} | {} / {} / {} |",
            NAMES[row.degree],
            row.n,
            s.steps,
            s.t_final,
            residual_text(s.steady),
            s.wall_s,
            s.neighbour_evaluations as f64,
            s.mood.passes_mean(),
            s.mood.passes_max,
            s.mood.shares_text(),
            s.mood.capped_max,
            s.mood.dmp,
            s.mood.pad,
            s.mood.plateau
        );
    }
}

/// Table 1 as a LaTeX table (`table1.tex`).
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
