//! Numerical stability at the extremes (issue 8): strong shocks, near-vacuum,
//! colliding shocks, a LeBlanc tube, a strong 2D point blast, disordered particles
//! and a CFL sweep past the point of failure, each with the base scheme and with
//! SPH-MOOD-MLS cubic.
//!
//! A case passes when the run reaches its final time with every accepted state
//! finite and `ρ, p, V > 0` (the runner stops at the first inadmissible parachute
//! candidate and names it). A run that has not reached `t_end` within the step
//! cap (a collapsing time step) fails too, with the step count and the last `dt`.

use super::{StoredCase, compute_case, named_scene, reports_dir, sci, stored_case};
use crate::study::provenance::Provenance;
use crate::study::sweep::{
    Claim, Outcome, Planned, Work, drive, first_table, missing_note, print_summary,
};
use std::fmt::Write as _;
use std::path::PathBuf;

/// Command-line options of `study extremes`.
#[derive(clap::Args, Debug, Clone)]
pub struct Args {
    /// Recompute the cases this process runs instead of reusing stored ones
    /// (their store entries are replaced; other entries are kept).
    #[arg(long)]
    pub fresh: bool,
    /// Step cap of each run (a run that needs more fails: its time step collapsed).
    #[arg(long, default_value_t = 20_000)]
    pub max_steps: usize,
    /// Output directory (default reports/extremes).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Cases as units of work: list, one case, a share, report only, Slurm, jobs, store.
    #[command(flatten)]
    pub sweep: crate::study::sweep::SweepArgs,
}

/// One extreme case: a scene and the overrides that make it.
#[derive(Clone, Debug)]
pub struct ExtremeCase {
    /// Row label.
    pub label: String,
    /// Scene name in `studies/scenes/`.
    pub scene: &'static str,
    /// Extra overrides.
    pub sets: Vec<String>,
}

/// The suite: Toro 2–5, LeBlanc, a Sedov-like point blast, Sod on disordered
/// particles, and a CFL sweep of Sod T1.
pub fn suite() -> Vec<ExtremeCase> {
    let mut v: Vec<ExtremeCase> = [
        ("Toro 2 (123, near-vacuum)", "toro2"),
        ("Toro 3 (strong shock, p ratio 1e5)", "toro3"),
        ("Toro 4 (strong shock, p ratio 1e4)", "toro4"),
        ("Toro 5 (colliding shocks)", "toro5"),
        ("LeBlanc (rho ratio 1e3, p ratio 1e9, gamma 5/3)", "leblanc"),
        ("2D point blast (Sedov-like)", "sedov"),
        (
            "Sod on disordered particles (0.45 spacing)",
            "sod-disordered",
        ),
    ]
    .into_iter()
    .map(|(l, s)| ExtremeCase {
        label: l.into(),
        scene: s,
        sets: vec![],
    })
    .collect();
    for cfl in CFL_SWEEP {
        v.push(ExtremeCase {
            label: format!("Sod T1, CFL {cfl}"),
            scene: "sod-t1",
            sets: vec![format!("scheme.cfl={cfl}")],
        });
    }
    v
}

/// CFL numbers of the sweep (measured against h = 2 × spacing).
pub const CFL_SWEEP: [f64; 9] = [0.2, 0.4, 0.6, 0.8, 1.0, 1.2, 1.6, 2.4, 3.2];

/// Did a stored case pass?
pub fn passed(c: &StoredCase) -> bool {
    let s = &c.summary;
    s.failure.is_none()
        && !s.hit_step_cap
        && s.min_rho > 0.0
        && s.min_p > 0.0
        && s.min_rho.is_finite()
        && s.min_p.is_finite()
}

/// Why a stored case failed ("" if it passed).
pub fn failure_reason(c: &StoredCase) -> String {
    let s = &c.summary;
    if let Some(f) = &s.failure {
        return f.clone();
    }
    if s.hit_step_cap {
        return format!(
            "did not reach t_end within {} steps (t = {:.4e}, smallest dt {:.2e}): the time step collapsed",
            s.steps, s.t_final, s.dt_min
        );
    }
    if !passed(c) {
        return format!(
            "non-positive state recorded (min rho {:e}, min p {:e})",
            s.min_rho, s.min_p
        );
    }
    String::new()
}

/// Runs the suite and writes `reports/extremes/`; `Ok(false)` when `--report`
/// found cases missing.
pub fn run(args: &Args) -> Result<bool, String> {
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| reports_dir().join("extremes"));
    let mut at = Vec::new();
    let mut plan = Vec::new();
    for (k, case) in suite().into_iter().enumerate() {
        for (scheme, degree) in [("base", 0), ("sph-mood-mls-cubic", 3)] {
            let mut sets = case.sets.clone();
            sets.push(format!("scheme.degree={degree}"));
            sets.push(format!("time.max_steps={}", args.max_steps));
            let scene = named_scene(case.scene, &sets)?;
            plan.push(Planned::new(
                &format!("x{k:02}-{}-{scheme}", case.scene),
                scene,
                false,
                "",
            )?);
            at.push((case.clone(), scheme));
        }
    }
    let store = args.sweep.open_store("extremes")?;
    let load = |k: usize| {
        stored_case(&store, &plan[k].id, &plan[k].scene, false, None).map(|c| c.map(|c| c.0))
    };
    let compute = |k: usize, progress: bool| {
        compute_case(&store, &plan[k].id, &plan[k].scene, false, progress)
    };
    let (results, missing) = match drive(&Work {
        study: "extremes",
        cases: &plan,
        args: &args.sweep,
        fresh: args.fresh,
        load: &load,
        compute: &compute,
    })? {
        Outcome::Done => return Ok(true),
        Outcome::Report { results, missing } => (results, missing),
    };
    std::fs::create_dir_all(&out).map_err(|e| format!("{}: {e}", out.display()))?;
    let rows: Vec<(ExtremeCase, &str, StoredCase)> = results
        .into_iter()
        .zip(at)
        .filter_map(|(r, (case, scheme))| r.map(|c| (case, scheme, c)))
        .collect();
    let mut csv =
        String::from("case,scheme,passed,min_rho,min_p,mass_drift,energy_drift,l1_rho,wall_s\n");
    for (case, scheme, c) in &rows {
        let s = &c.summary;
        let f = |x: f64| {
            if x.is_finite() {
                format!("{x:.6e}")
            } else {
                "n/a".into()
            }
        };
        let _ = writeln!(
            csv,
            "\"{}\",{},{},{},{},{},{},{},{:.3}",
            case.label,
            scheme,
            passed(c),
            f(s.min_rho),
            f(s.min_p),
            f(s.drift.mass),
            f(s.drift.energy),
            c.l1("rho")
                .filter(|_| passed(c))
                .map(|x| format!("{x:.6e}"))
                .unwrap_or_else(|| "n/a".into()),
            s.wall_s
        );
    }
    std::fs::write(out.join("results.csv"), csv).map_err(|e| e.to_string())?;
    let mut m = String::new();
    let _ = writeln!(m, "# Numerical stability at the extremes\n");
    let _ = writeln!(
        m,
        "Generated by `cargo run --release --bin study -- extremes`. Do not edit: rerun the study.\n"
    );
    let _ = writeln!(
        m,
        "Each case runs with the base scheme (Vila, degree 0) and with SPH-MOOD-MLS cubic (MOOD cascade 3→2→1→0). **Pass** = the run reached t_end with every accepted state finite and ρ, p, V > 0 (the runner stops at the first inadmissible parachute candidate and names step, time, particle and state); a run still short of t_end after {} steps fails (its time step collapsed). Drift: relative change of total mass and energy over the run (free edges: the flux-difference form is not exactly conservative there). L1(ρ): volume-weighted, against the exact Riemann solution where one exists. Scenes: `studies/scenes/<name>.json`.\n",
        args.max_steps
    );
    let _ = writeln!(
        m,
        "| case | scheme | pass | min ρ | min p | mass drift | energy drift | L1(ρ) | steps | MOOD passes mean / max | share at degree 0/1/2/3 | PAD fired | wall s |"
    );
    let _ = writeln!(m, "|---|---|---|---|---|---|---|---|---|---|---|---|---|");
    for (case, scheme, c) in &rows {
        let s = &c.summary;
        let sh = s.mood.degree_share();
        let _ = writeln!(
            m,
            "| {} | {} | {} | {} | {} | {} | {} | {} | {} | {:.2} / {} | {:.3} / {:.3} / {:.3} / {:.3} | {} | {:.2} |",
            case.label,
            scheme,
            if passed(c) { "PASS" } else { "FAIL" },
            sci(Some(s.min_rho)),
            sci(Some(s.min_p)),
            sci(Some(s.drift.mass)),
            sci(Some(s.drift.energy)),
            sci(c.l1("rho").filter(|_| passed(c))),
            s.steps,
            s.mood.passes_mean(),
            s.mood.passes_max,
            sh[0],
            sh[1],
            sh[2],
            sh[3],
            s.mood.pad,
            s.wall_s
        );
    }
    let _ = writeln!(m, "\n## Failures\n");
    let mut any = false;
    for (case, scheme, c) in &rows {
        if !passed(c) {
            any = true;
            let _ = writeln!(m, "- {} / {scheme}: {}", case.label, failure_reason(c));
        }
    }
    if !any {
        let _ = writeln!(m, "None.");
    }
    let _ = writeln!(m, "\n## CFL sweep (Sod T1, N = 200)\n");
    let _ = writeln!(
        m,
        "The CFL number is measured against h = σ V = 2 × the particle spacing. The largest CFL of the sweep at which each scheme still passes:\n"
    );
    for scheme in ["base", "sph-mood-mls-cubic"] {
        let best = rows
            .iter()
            .filter(|(c, s, _)| *s == scheme && c.scene == "sod-t1")
            .take_while(|(_, _, c)| passed(c))
            .filter_map(|(c, _, _)| {
                c.sets
                    .first()
                    .and_then(|s| s.strip_prefix("scheme.cfl="))
                    .map(str::to_string)
            })
            .last();
        let _ = writeln!(m, "- {scheme}: {}", best.unwrap_or_else(|| "none".into()));
    }
    let _ = writeln!(
        m,
        "\n## Provenance\n\n{}- solver hash: {}\n",
        Provenance::collect(rayon::current_num_threads()).to_markdown(),
        super::SOLVER_HASH
    );
    m.push_str(&missing_note("extremes", &missing));
    std::fs::write(out.join("report.md"), &m).map_err(|e| e.to_string())?;
    eprintln!("wrote {}", out.join("report.md").display());
    let pass = |scheme: &str| {
        let sel: Vec<_> = rows.iter().filter(|r| r.1 == scheme).collect();
        (sel.iter().filter(|r| passed(&r.2)).count(), sel.len())
    };
    let (bp, bn) = pass("base");
    let (cp, cn) = pass("sph-mood-mls-cubic");
    let lost: Vec<&str> = rows
        .iter()
        .filter(|(c, s, k)| {
            *s == "base"
                && passed(k)
                && !rows
                    .iter()
                    .any(|(c2, s2, k2)| c2.label == c.label && *s2 != "base" && passed(k2))
        })
        .map(|(c, _, _)| c.label.as_str())
        .collect();
    let claims = vec![
        Claim {
            text: format!("the base scheme passes every case ({bp} of {bn})"),
            holds: Some(bp == bn),
        },
        Claim {
            text: format!("SPH-MOOD-MLS cubic passes every case ({cp} of {cn})"),
            holds: Some(cp == cn),
        },
        Claim {
            text: format!(
                "SPH-MOOD-MLS cubic (with its parachute) passes every case the base scheme passes{}",
                if lost.is_empty() {
                    String::new()
                } else {
                    format!(" (not: {})", lost.join("; "))
                }
            ),
            holds: Some(lost.is_empty()),
        },
    ];
    print_summary(&first_table(&m), &claims);
    if !missing.is_empty() {
        eprintln!(
            "report incomplete: {} case(s) missing (exit 1)",
            missing.len()
        );
        return Ok(false);
    }
    Ok(true)
}
