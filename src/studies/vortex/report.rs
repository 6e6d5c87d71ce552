//! The vortex study's report text: results.json, report.md and the convergence
//! figures, written from the measured rows. Presentation only: the numbers come
//! from the study's module.

use super::{Results, Row, label, mood_settings};
use crate::harness::analysis::{LsqOrder, fmt_opt};
use crate::harness::compare::{CaseResult, Comparable, write_results_json};
use crate::harness::convergence::{
    self, NAMES, error_panel, error_series, footer, generated_by, order_guide, out_flag,
    overrides_line, resolutions_flag, set_flags,
};
use crate::harness::sci;
use crate::plot::{Figure, save};
use std::fmt::Write as _;
use std::path::Path;

/// Writes `results.csv`, `results.json`, `report.md` and the convergence
/// figures into `out`.
pub(super) fn write_outputs(out: &Path, r: &Results, gate: bool, note: &str) -> Result<(), String> {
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
    write_results_json(out, r, &comparable(r))?;
    for kind in &r.kinds {
        figure(out, r, kind)?;
    }
    std::fs::write(out.join("report.md"), markdown(r, gate) + note).map_err(|e| e.to_string())?;
    Ok(())
}

/// The common section of results.json (`study compare`): every case by its
/// id `vortex-<kind>-d<degree>-<mood|nomood>-n<n>`, every norm of every
/// measured variable.
fn comparable(r: &Results) -> Comparable {
    let id = |x: &Row| {
        let mood = if x.mood { "mood" } else { "nomood" };
        format!("vortex-{}-d{}-{mood}-n{}", x.kind, x.degree, x.n_axis)
    };
    Comparable {
        study: "vortex".into(),
        cases: r
            .rows
            .iter()
            .map(|x| CaseResult::from_stored(id(x), &x.case))
            .chain(r.external.iter().flat_map(|e| {
                e.rows.iter().map(|x| {
                    let id = format!("vortex-{}-{}-n{}", x.kind, e.name, x.n_axis);
                    CaseResult::from_stored(id, &x.case)
                })
            }))
            .collect(),
    }
}

/// The convergence figure of one kind (Eulerian or Lagrangian): L2 density
/// error against N per scheme.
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
        if let Some(e) = &r.external {
            let pts: Vec<(f64, f64)> = e
                .rows
                .iter()
                .filter(|x| x.kind == kind)
                .filter_map(|x| f(x).map(|v| (x.n as f64, v)))
                .collect();
            if !pts.is_empty() {
                let name = format!("{} (external)", e.name);
                series.push(error_series(name, pts.into_iter().unzip(), 5, true));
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

/// A least-squares order with its 95 % interval, `n/a` when not computed.
fn lsq_text(o: &Option<LsqOrder>) -> String {
    convergence::lsq_text(o, 2, "(2 points)")
}

/// The scheme's name in the tables: the degree, and whether MOOD is on.
fn scheme_name(d: usize, mood: bool) -> String {
    if d == 0 {
        NAMES[0].to_string()
    } else {
        format!("{} {}", NAMES[d], if mood { "MOOD" } else { "no MOOD" })
    }
}

/// The external program's series: its errors and orders, kind by kind.
fn external_table(m: &mut String, e: &super::ExternalSeries) {
    let _ = writeln!(m, "## External series `{}`\n", e.name);
    let _ = writeln!(
        m,
        "| kind | N | L1(ρ) | L2(ρ) | order L2(ρ) | L2 entropy | steps | wall s | failure |"
    );
    let _ = writeln!(m, "|---|---|---|---|---|---|---|---|---|");
    for x in &e.rows {
        let s = &x.case.summary;
        let _ = writeln!(
            m,
            "| {} | {} | {} | {} | {} | {} | {} | {:.2} | {} |",
            x.kind,
            x.n,
            sci(x.rho_l1),
            sci(x.rho_l2),
            fmt_opt(x.order_rho_l2, 2),
            sci(x.entropy_l2),
            s.steps,
            s.wall_s,
            s.failure.as_deref().unwrap_or("")
        );
    }
    m.push('\n');
    for (kind, o) in &e.rho_l2 {
        let _ = writeln!(
            m,
            "- {kind}: least-squares order of L2(ρ) over the sweep {}",
            lsq_text(o)
        );
    }
    let _ = writeln!(m, "\nDrawn in the figures as `{} (external)`.\n", e.name);
}

/// The markdown of `report.md`: errors and orders per scheme, the gate and
/// the provenance.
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
    if let Some(e) = &r.external {
        flags.push_str(&e.flags);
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
        "Thresholds (`studies/vortex.json`): Eulerian, degree {}, MOOD {}: the least-squares L2(ρ) order over n = {:?} in [{}, {}] (an order far above nominal fails too: a broken error measure).\n",
        r.study.gates.degree,
        if r.study.gates.mood { "on" } else { "off" },
        r.study.quick_resolutions,
        r.study.gates.order_min,
        r.study.gates.order_max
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
    if let Some(e) = &r.external {
        external_table(&mut m, e);
    }
    m.push_str(&footer(r.total_wall_s, &r.provenance, &r.solver_hash));
    m
}
