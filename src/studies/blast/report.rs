//! The blast study's report text (paper §4.3, Figs. 9–13): `results.csv` and
//! the markdown of `report.md` in named steps, its table built from rows of a
//! [`Table`]. Presentation only: the numbers come from the stored cases and
//! the measures of the study's module.

use super::{Args, Case, Detector, PROBLEMS, SCHEME_NAMES, SCHEMES, SETS, find_case};
use crate::harness::compare::{CaseResult, Comparable, write_results_json};
use crate::harness::provenance::{Provenance, shell_quote};
use crate::harness::sci;
use crate::harness::sweep::Claim;
use crate::harness::table::Table;
use std::fmt::Write as _;
use std::path::Path;

/// Writes `results.csv`: one line per case (problem, set, scheme, N, L1 of ρ,
/// |v|, p, the ρ symmetry, wall time; `n/a` for a failed run).
pub(super) fn write_csv(out: &Path, cases: &[Case]) -> Result<(), String> {
    let mut csv = String::from("problem,particles,scheme,n,l1_rho,l1_v,l1_p,symmetry,wall_s\n");
    for c in cases {
        let ok = c.ok();
        let f = |x: f64| if ok { format!("{x:.6e}") } else { "n/a".into() };
        let _ = writeln!(
            csv,
            "{},{},{},{},{},{},{},{},{:.3}",
            c.problem,
            c.set,
            c.scheme,
            c.data.summary.particles,
            f(c.m.l1_rho),
            f(c.m.l1_v),
            f(c.m.l1_p),
            f(c.m.sym_rho),
            c.data.summary.wall_s
        );
    }
    std::fs::write(out.join("results.csv"), csv).map_err(|e| e.to_string())
}

/// Writes `results.json`: the common section of `study compare` (every case by
/// its id `<problem>-<set>-<scheme>-g<generators>`, its L1 errors of ρ, |v|
/// and p against the radial reference and its ρ and |v| symmetry measures,
/// `null` for a failed run), the solver hash and the provenance.
pub(super) fn write_json(out: &Path, args: &Args, cases: &[Case]) -> Result<(), String> {
    let section = Comparable {
        study: "blast".into(),
        cases: cases
            .iter()
            .map(|c| {
                let ok = c.ok();
                let m = &c.m;
                let errors = [
                    ("l1_rho", m.l1_rho),
                    ("l1_v", m.l1_v),
                    ("l1_p", m.l1_p),
                    ("symmetry_rho", m.sym_rho),
                    ("symmetry_v", m.sym_v),
                ]
                .map(|(k, v)| (k.to_string(), Some(v).filter(|_| ok)));
                let id = format!("{}-{}-{}-g{}", c.problem, c.set, c.scheme, args.particles);
                CaseResult::new(id, errors, c.data.summary.wall_s)
            })
            .collect(),
    };
    let own = serde_json::json!({
        "cells": args.cells,
        "solver_hash": crate::harness::SOLVER_HASH,
        "provenance": Provenance::collect(rayon::current_num_threads()),
    });
    write_results_json(out, &own, &section)
}

/// The report in its steps: (1) title and the command that made it, (2) notes
/// on missing, reused and reduced-resolution cases, (3) the set-up and the
/// detector, (4) the table of errors, symmetry and MOOD statistics, (5) the
/// paper's claims, checked (appended to `claims`), (6) the figures,
/// (7) provenance.
pub(super) fn report(
    args: &Args,
    cases: &[Case],
    missing: &[String],
    reused: &[String],
    claims: &mut Vec<Claim>,
) -> String {
    let mut m = String::new();
    title(&mut m, args);
    notes(&mut m, args, missing, reused);
    setup(&mut m, args, cases);
    results_table(&mut m, cases);
    paper_claims(&mut m, cases, claims);
    figures(&mut m, cases);
    let _ = writeln!(
        m,
        "## Provenance\n\n{}- solver hash: {}\n",
        Provenance::collect(rayon::current_num_threads()).to_markdown(),
        crate::harness::SOLVER_HASH
    );
    m
}

/// The finished case of a problem, set and scheme.
fn finished<'a>(cases: &'a [Case], p: &str, set: &str, sc: &str) -> Option<&'a Case> {
    find_case(cases, p, set, sc).filter(|c| c.ok())
}

/// Step 1: the title and the command line that reproduces the report (every
/// option that differs from the default).
fn title(m: &mut String, args: &Args) {
    let _ = writeln!(
        m,
        "# Cylindrical blast waves BWP1 and BWP2 (paper §4.3, Figs. 9–13)\n"
    );
    let mut cmd = String::new();
    if !args.paper_resolution() {
        let _ = write!(cmd, " --particles {}", args.particles);
    }
    if args.problems.len() < PROBLEMS.len() {
        let _ = write!(cmd, " --problems {}", args.problems.join(","));
    }
    if args.sets.len() < SETS.len() {
        let _ = write!(cmd, " --sets {}", args.sets.join(","));
    }
    if args.schemes.len() < SCHEMES.len() {
        let _ = write!(cmd, " --schemes {}", args.schemes.join(","));
    }
    for o in &args.overrides {
        let _ = write!(cmd, " --set {}", shell_quote(o));
    }
    if let Some(o) = &args.out {
        let _ = write!(cmd, " --out {}", shell_quote(&o.display().to_string()));
    }
    if args.stored_only {
        cmd.push_str(" --stored-only");
    }
    if let Some(h) = &args.reuse_code {
        let _ = write!(cmd, " --reuse-code {h}");
    }
    cmd.push_str(&args.external.flags());
    let _ = writeln!(
        m,
        "Generated by `cargo run --release --bin study -- blast{cmd}`. Do not edit: rerun the study.\n"
    );
}

/// Step 2: what is missing, what was reused from an earlier solver, and the
/// resolution when it is not the paper's.
fn notes(m: &mut String, args: &Args, missing: &[String], reused: &[String]) {
    if !missing.is_empty() {
        let _ = writeln!(
            m,
            "**Incomplete:** {} of the study's cases are not computed yet and are missing below: {}. Each case is stored when it finishes; `study blast` (same options, without `--stored-only`) computes the rest.\n",
            missing.len(),
            missing.join(", ")
        );
    }
    if !reused.is_empty() {
        let _ = writeln!(
            m,
            "**Reused:** {} cases were computed by the solver with source hash {} and reused here (`--reuse-code`: the person running the study states that this version gives the same particles as the current one; for the committed report the evidence is in `docs/studies.md`, § study blast): {}.\n",
            reused.len(),
            args.reuse_code.as_deref().unwrap_or(""),
            reused.join(", ")
        );
    }
    if !args.paper_resolution() {
        let _ = writeln!(
            m,
            "**Resolution:** {} generators per set, not the paper's 74 651 (about 148 000 particles): see the closing notes for why; `study blast` without `--particles` runs the paper's resolution.\n",
            args.particles
        );
    }
}

/// Step 3: the scenes, the reference and the measures; the cubic runs'
/// detector against the paper's and the study's default.
fn setup(m: &mut String, args: &Args, cases: &[Case]) {
    let _ = writeln!(
        m,
        "Scenes `studies/scenes/bwp1.json`, `bwp2.json`: open disk of radius 1.5, interface at r = 0.5, t = 0.2, free outer edge, Lagrangian particles at the barycentres of a Delaunay triangulation of the generators (polar: concentric rings; random: hard-core random points), volume = triangle area. Reference: 1D radial finite-volume solution with the cylindrical source term (MUSCL–HLLC, SSP-RK2, {} cells; its convergence is tested in `reference/tests/test_radial_blast.rs`). L1 errors are volume-weighted against the reference interpolated at each particle's radius; |v| is compared with |u_ref|. Symmetry: volume-weighted standard deviation within radial bins one mean spacing wide, averaged over the bins (0 for a perfectly radial field).\n",
        args.cells
    );
    let cubic: Vec<&Case> = cases.iter().filter(|c| c.scheme == "cubic").collect();
    if cubic.is_empty() {
        return;
    }
    let mut texts: Vec<&str> = cubic.iter().map(|c| c.dmp.as_str()).collect();
    texts.sort_unstable();
    texts.dedup();
    let all = |k: Detector| cubic.iter().all(|c| c.kind == k);
    let why = if all(Detector::Study) {
        "This study bounds the pressure in the DMP too, unlike the paper (eq. 16 bounds ρ alone): with the paper's detector the BWP1 random cubic run at the paper's resolution fails (docs/studies.md, § study blast; the paper's detector at the paper's resolution: `reports/blast-dmp-rho/`, at 8 000 generators: `reports/blast-g8000-dmp-rho/`)."
    } else if all(Detector::Paper) {
        "This is the paper's detector (eq. 16 bounds ρ alone); the study's default bounds the pressure too (docs/studies.md, § study blast, for why; at the paper's resolution: `reports/blast/`, at 8 000 generators: `reports/blast-g8000/`)."
    } else {
        "This is neither the paper's detector (DMP on ρ, eq. 16) nor the study's default (DMP on ρ, p)."
    };
    let _ = writeln!(m, "SPH-MOOD-MLS cubic: {}. {why}\n", texts.join("; "));
}

/// Step 4: one row per case — L1 errors, symmetry, steps, wall time, MOOD
/// passes and the share of particle-steps at each degree.
fn results_table(m: &mut String, cases: &[Case]) {
    let mut t = Table::new(&[
        "problem",
        "particles",
        "scheme",
        "N",
        "L1(ρ)",
        "L1(\\|v\\|)",
        "L1(p)",
        "symmetry ρ",
        "spread of \\|v\\|",
        "steps",
        "wall s",
        "MOOD passes mean / max",
        "share at degree 0/1/2/3",
    ]);
    for c in cases {
        let s = &c.data.summary;
        let ok = s.failure.is_none();
        let f = |x: f64| if ok { sci(Some(x)) } else { "n/a".into() };
        t.row([
            c.problem.to_uppercase(),
            c.set.to_string(),
            format!(
                "{}{}",
                c.scheme,
                s.failure
                    .as_ref()
                    .map(|f| format!(" (FAILED: {f})"))
                    .unwrap_or_default()
            ),
            s.particles.to_string(),
            f(c.m.l1_rho),
            f(c.m.l1_v),
            f(c.m.l1_p),
            f(c.m.sym_rho),
            f(c.m.sym_v),
            s.steps.to_string(),
            format!("{:.1}", s.wall_s),
            format!("{:.2} / {}", s.mood.passes_mean(), s.mood.passes_max),
            s.mood.shares_text(),
        ]);
    }
    m.push_str(&t.render());
}

/// Step 5: the paper's qualitative claims, per problem and set (SPH-MOOD-MLS
/// closer to the reference than the base scheme) and per problem (symmetry
/// on the structured set, spread of |v| on the random set); failed runs said.
fn paper_claims(m: &mut String, cases: &[Case], claims: &mut Vec<Claim>) {
    let _ = writeln!(m, "\n## The paper's qualitative claims, checked\n");
    for p in PROBLEMS {
        for set in SETS {
            set_claims(m, cases, p, set, claims);
        }
        symmetry_claims(m, cases, p, claims);
    }
    if m.ends_with("## The paper's qualitative claims, checked\n\n") {
        let _ = writeln!(
            m,
            "No claim can be checked here: each needs the base and the cubic run of one problem on one set (or the cubic runs on both sets)."
        );
    }
}

/// Step 5a: one problem on one set — its failed runs, and whether the cubic
/// run is closer to the reference than the base run (L1 of ρ and p).
fn set_claims(m: &mut String, cases: &[Case], p: &str, set: &str, claims: &mut Vec<Claim>) {
    for sc in SCHEME_NAMES {
        if let Some(f) = find_case(cases, p, set, sc).and_then(|c| c.data.summary.failure.as_ref())
        {
            let _ = writeln!(
                m,
                "- {} {set}: **not checked** — the {sc} run failed ({f}); the claims that need it are left out. A failed case can be replayed from its stored particles (`examples/blast_failure.rs`; docs/studies.md, § study blast, has the diagnosis of the known one).",
                p.to_uppercase()
            );
        }
    }
    let (Some(cu), Some(ba)) = (
        finished(cases, p, set, "cubic"),
        finished(cases, p, set, "base"),
    ) else {
        return;
    };
    let holds = cu.m.l1_rho < ba.m.l1_rho && cu.m.l1_p < ba.m.l1_p;
    claims.push(Claim {
        text: format!(
            "{} {set}: SPH-MOOD-MLS closer to the reference than the base scheme (L1 ρ and p)",
            p.to_uppercase()
        ),
        holds: Some(holds),
    });
    let _ = writeln!(
        m,
        "- {} {set}: SPH-MOOD-MLS closer to the reference than the base scheme — L1(ρ) {} vs {}, L1(p) {} vs {}: **{}**.",
        p.to_uppercase(),
        sci(Some(cu.m.l1_rho)),
        sci(Some(ba.m.l1_rho)),
        sci(Some(cu.m.l1_p)),
        sci(Some(ba.m.l1_p)),
        if holds { "holds" } else { "does not hold" }
    );
}

/// Step 5b: one problem, the cubic runs on both sets — symmetry kept better
/// on the polar set, a larger spread of |v| on the random set.
fn symmetry_claims(m: &mut String, cases: &[Case], p: &str, claims: &mut Vec<Claim>) {
    let (Some(a), Some(b)) = (
        finished(cases, p, "polar", "cubic"),
        finished(cases, p, "random", "cubic"),
    ) else {
        return;
    };
    claims.push(Claim {
        text: format!(
            "{}: symmetry kept better on the structured (polar) set",
            p.to_uppercase()
        ),
        holds: Some(a.m.sym_rho < b.m.sym_rho),
    });
    claims.push(Claim {
        text: format!(
            "{}: a larger spread of |v| on the random set",
            p.to_uppercase()
        ),
        holds: Some(b.m.sym_v > a.m.sym_v),
    });
    let _ = writeln!(
        m,
        "- {}: symmetry kept better on the structured set — symmetry ρ polar {} vs random {}: **{}**.",
        p.to_uppercase(),
        sci(Some(a.m.sym_rho)),
        sci(Some(b.m.sym_rho)),
        if a.m.sym_rho < b.m.sym_rho {
            "holds"
        } else {
            "does not hold"
        }
    );
    let rel = |c: &Case| c.m.sym_v / c.m.sym_rho.max(1e-300);
    let _ = writeln!(
        m,
        "- {}: a larger spread of |v| on the random set — spread of |v| polar {} vs random {} (relative to the ρ spread: {:.2} vs {:.2}): **{}**.",
        p.to_uppercase(),
        sci(Some(a.m.sym_v)),
        sci(Some(b.m.sym_v)),
        rel(a),
        rel(b),
        if b.m.sym_v > a.m.sym_v {
            "holds"
        } else {
            "does not hold"
        }
    );
}

/// Step 6: the figures of every problem and set with both runs finished.
fn figures(m: &mut String, cases: &[Case]) {
    let _ = writeln!(m, "\n## Figures\n");
    for p in PROBLEMS {
        for set in SETS {
            let have = |sc: &str| finished(cases, p, set, sc).is_some();
            if !(have("base") && have("cubic")) {
                continue;
            }
            let _ = writeln!(
                m,
                "### {} on the {set} set\n\n![density map]({p}_{set}_density_map.png)\n\n![cut at y = 0]({p}_{set}_cut.png)\n\n![every particle against its radius]({p}_{set}_scatter.png)\n",
                p.to_uppercase()
            );
        }
    }
}
