//! The vortex study's report text: results.json, report.md and the convergence
//! figures, written from the measured rows. Presentation only: the numbers come
//! from the study's module.

use super::{Results, Row, case_slug, figure_label, label};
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
        "kind,degree,mood,n_axis,n,rho_l1,rho_l2,entropy_l2,order_rho_l2,wall_s,steps,preset\n",
    );
    let e = |x: Option<f64>| x.map(|v| format!("{v:.6e}")).unwrap_or("n/a".into());
    for row in &r.rows {
        let _ = writeln!(
            csv,
            "{},{},{},{},{},{},{},{},{},{:.3},{},{}",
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
            row.case.summary.steps,
            if row.robust { "robust" } else { "paper" }
        );
    }
    std::fs::write(out.join("results.csv"), csv).map_err(|e| e.to_string())?;
    write_results_json(out, r, &comparable(r))?;
    for kind in &r.kinds {
        figure(out, r, kind, false)?;
        if r.rows.iter().any(|x| &x.kind == kind && x.robust) {
            figure(out, r, kind, true)?;
        }
    }
    std::fs::write(out.join("report.md"), markdown(r, gate) + note).map_err(|e| e.to_string())?;
    Ok(())
}

/// The common section of results.json (`study compare`): every case by its
/// id `vortex-<kind>[-robust]-d<degree>-<mood|nomood>-n<n>`, every norm of
/// every measured variable.
fn comparable(r: &Results) -> Comparable {
    let id = |x: &Row| case_slug(&x.kind, x.degree, x.mood, x.robust, x.n_axis);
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
/// error against N per scheme; the paper preset's series (`fig-<kind>`) or the
/// robust preset's (`fig-<kind>-robust`).
fn figure(out: &Path, r: &Results, kind: &str, robust: bool) -> Result<(), String> {
    let panel = |title: &str, ylabel: &str, f: fn(&Row) -> Option<f64>| {
        let mut series = Vec::new();
        let mut guides = Vec::new();
        // Colour: degree; filled circles: MOOD on; larger empty squares: MOOD off.
        for (d, mood, rb) in super::series(&r.study) {
            if rb != robust {
                continue;
            }
            let pts: Vec<(f64, f64)> = r
                .rows
                .iter()
                .filter(|x| x.kind == kind && x.degree == d && x.mood == mood && x.robust == rb)
                .filter_map(|x| f(x).map(|e| (x.n as f64, e)))
                .collect();
            if pts.is_empty() {
                continue;
            }
            let on = mood || d == 0;
            // Grey guides: order 1 beside the base scheme, order 2 beside the
            // unlimited linear scheme; on the robust figure also order 4
            // beside the unlimited cubic one.
            if d == 0 {
                guides.push(order_guide(1, series.len(), None));
            }
            if d == 1 && !mood {
                guides.push(order_guide(2, series.len(), None));
            }
            if robust && d == 3 && !mood {
                guides.push(order_guide(4, series.len(), None));
            }
            let name = if d == 0 {
                NAMES[0].to_string()
            } else {
                format!("{} MOOD {}", NAMES[d], if mood { "on" } else { "off" })
            };
            series.push(error_series(name, pts.into_iter().unzip(), d, on));
        }
        if let Some(e) = &r.external.as_ref().filter(|_| !robust) {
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
            "Isentropic vortex, t = 2: {}{}; triangles: order p in h, slope -p/2 in N",
            figure_label(kind),
            if robust { ", robust preset" } else { "" }
        )),
    };
    let name = if robust {
        format!("fig-{kind}-robust")
    } else {
        format!("fig-{kind}")
    };
    save(&fig, &out.join(name)).map_err(|e| e.to_string())?;
    Ok(())
}

/// A least-squares order with its 95 % interval, `n/a` when not computed.
fn lsq_text(o: &Option<LsqOrder>) -> String {
    convergence::lsq_text(o, 2, "(2 points)")
}

/// The scheme's name in the tables: the degree, whether MOOD is on, and the
/// preset when it is the robust one.
fn scheme_name(d: usize, mood: bool, robust: bool) -> String {
    let base = if d == 0 {
        NAMES[0].to_string()
    } else {
        format!("{} {}", NAMES[d], if mood { "MOOD" } else { "no MOOD" })
    };
    if robust {
        format!("{base}, robust")
    } else {
        base
    }
}

/// The robust preset with MOOD on against MOOD off, degree by degree and
/// lattice by lattice (issue 26's targets: ratio ≤ 1.3, share ≤ 1 %).
fn robust_table(m: &mut String, r: &Results, kind: &str) {
    let on: Vec<&Row> = r
        .rows
        .iter()
        .filter(|x| x.kind == kind && x.robust && x.mood)
        .collect();
    if on.is_empty() {
        return;
    }
    let _ = writeln!(m, "### Robust preset: MOOD on against MOOD off\n");
    let _ = writeln!(
        m,
        "![robust preset: errors against N](fig-{kind}-robust.png)\n\n(`fig-{kind}-robust.svg`, `.pdf`: vector versions; the same markers, grey triangles: orders 2 and 4 in h.)\n"
    );
    let _ = writeln!(
        m,
        "| degree | n | L2(ρ) MOOD on | L2(ρ) MOOD off | on / off | share of particle-stages below the degree | at degree 0 |"
    );
    let _ = writeln!(m, "|---|---|---|---|---|---|---|");
    for x in on {
        let off = r.rows.iter().find(|y| {
            y.kind == kind && y.robust && !y.mood && y.degree == x.degree && y.n_axis == x.n_axis
        });
        let off_l2 = off.and_then(|y| y.rho_l2);
        let ratio = x.rho_l2.zip(off_l2).map(|(a, b)| a / b);
        let sh = x.case.summary.mood.degree_share();
        let below = x.case.summary.mood.share_below(x.degree);
        let _ = writeln!(
            m,
            "| {} | {} | {} | {} | {} | {:.2} % | {:.2} % |",
            NAMES[x.degree],
            x.n_axis,
            sci(x.rho_l2),
            sci(off_l2),
            fmt_opt(ratio, 3),
            100.0 * below,
            100.0 * sh[0]
        );
    }
    let _ = writeln!(m);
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
        "Shu's isentropic vortex (strength β = 5, γ = 1.4, background ρ = p = T = 1) on `[−5, 5]²`, lattices of n × n particles (n = {}), run to t = 2 and compared with the exact solution at t = 2. **Eulerian**: fixed particles, the vortex carried by the background velocity (1, 1) from the origin to (2, 2), a ghost frame 5 spacings thick holding the exact solution at each Runge–Kutta stage's time (`studies/scenes/vortex.json`). **Lagrangian**: particles moving with the flow, the vortex at rest, so the particles turn (2.6 rad at the centre, 1.6 rad at r = 1 by t = 2) and the lattice shears (`studies/scenes/vortex-lagrangian.json`). **Perturbed** (`perturbed-A`): the Eulerian case on disordered particles, each interior particle of the lattice moved by a uniform random offset of at most A spacings per axis (`particles.layout = \"perturbed\"`, seed 1; the ghost frame stays on the lattice). Robust rows: `scheme.preset = \"robust\"`, whose MLS stencil in 2D is the smooth one (`scheme.mls_support`: 1.25 hᵢ on fixed particles, 1.5 hᵢ on moving ones, 1.75 hᵢ for cubic on moving ones) and whose pair sums are the Richardson ones, normalised on moving particles and on fixed ones with pair vectors fitted to their first and second moments (`scheme.divergence`: `richardson-normalised`, `richardson-moments`; docs/scenes.md). Errors: volume-weighted L1 and L2 of ρ − ρ_exact, and the L2 of the relative entropy deviation (eq. 17), over the moving particles. Orders: least squares of ln E against ln h, h ∝ N^(−1/2), with Student's 95 % interval; pairwise orders by eq. 18.\n",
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
                scheme_name(f.degree, f.mood, f.robust),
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
            let _ = writeln!(
                m,
                "| {} | {} | {} | {} | {} | {} | {} | {} | {:.2} | {:.2} / {} | {} | {} |",
                scheme_name(row.degree, row.mood, row.robust),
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
                s.mood.shares_text(),
                s.failure
                    .as_ref()
                    .map(|f| format!("FAILED: {f}"))
                    .unwrap_or_default()
            );
        }
        let _ = writeln!(m);
        robust_table(&mut m, r, kind);
    }
    let _ = writeln!(m, "## Gate\n");
    let _ = writeln!(
        m,
        "Thresholds (`studies/vortex.json`): Eulerian, {} preset, degree {}, MOOD {}: the least-squares L2(ρ) order over n = {:?} in [{}, {}] (an order far above nominal fails too: a broken error measure).\n",
        if r.study.gates.preset == crate::solver::settings::Preset::Robust {
            "robust"
        } else {
            "paper"
        },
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
