//! The benchmark's report text: report.md, its tables written from the
//! measurements. Presentation only: the numbers come from the study's module.

use super::pysph::Section;
use super::{Args, Field, Measurement};
use crate::harness::provenance::Provenance;
use std::fmt::Write as _;

/// A count in three significant figures: `1.23e6`, `4.5e3`, `12`, `0.25`.
fn fmt_count(x: f64) -> String {
    if x >= 1e6 {
        format!("{:.2}e6", x / 1e6)
    } else if x >= 1e3 {
        format!("{:.1}e3", x / 1e3)
    } else if x >= 10.0 || x == 0.0 {
        format!("{x:.0}")
    } else {
        format!("{x:.2}")
    }
}

/// An optional number with `digits` decimals, `—` when unknown.
pub(super) fn opt(x: Option<f64>, digits: usize) -> String {
    x.map(|v| format!("{v:.digits$}"))
        .unwrap_or_else(|| "—".into())
}

/// The markdown of `report.md`: the set-up, the table of measurements and
/// the load and provenance.
pub(super) fn markdown(
    cli: &Args,
    ms: &[Measurement],
    prov: &Provenance,
    load: Option<[f64; 3]>,
    load_end: Option<[f64; 3]>,
) -> String {
    let mut m = String::new();
    let lt = |l: Option<[f64; 3]>| {
        l.map(|l| format!("{:.2} / {:.2} / {:.2}", l[0], l[1], l[2]))
            .unwrap_or_else(|| "unknown".into())
    };
    let cores = prov
        .cores
        .map(|c| c.to_string())
        .unwrap_or_else(|| "?".into());
    let _ = writeln!(m, "# sphmood step cost (`bench`)\n");
    let _ = writeln!(
        m,
        "Command: `{}` · machine: {} cores (`nproc`), {} · date: {} · commit {} · load average (1/5/15 min) at start {}, at end {} · **times depend on the load of a shared machine**; the work counters are machine-independent.\n",
        prov.command_line.join(" "),
        cores,
        prov.cpu_model,
        prov.date_utc,
        prov.code_id(),
        lt(load),
        lt(load_end)
    );
    let _ = writeln!(
        m,
        "Cases (module docs of `src/study/bench.rs`): **sod** — 1D Sod, 640 | 80 equal-mass Lagrangian particles, the whole run to t = 0.2; **lattice** — {}, σ = 2, CFL 0.3, Rusanov, MOOD on (ρ-DMP, default cascade), one untimed warm-up step then {} timed step(s); **blast** — BWP1 cubic on the random set of {} generators, one step, for the peak memory. Median of the repeats. CPU = user + system of the process (all threads). Neighbour evaluations = flux + MLS stencil + pair-geometry evaluations (`Work`). Phases: share of the operator's wall time in neighbour search / geometry / MLS fits / flux / MOOD / rates / time step (%). Peak: resident memory of the case, set-up included. Speed-up: median wall time at {} thread(s) over that at k threads, called meaningful only when the 1-minute load stayed at or below the core count ({cores}).\n",
        case_text(cli.field),
        cli.steps,
        cli.blast_generators,
        cli.threads_list[0]
    );
    if !cli.sets.is_empty() {
        let _ = writeln!(
            m,
            "Scheme overrides of every case (`--set`): {}.\n",
            crate::harness::convergence::code_list(&cli.sets)
        );
    }
    let _ = writeln!(
        m,
        "| case | N | motion | degree | threads | steps | CPU µs / particle-step | wall µs / particle-step | CPU ns / neighbour eval | neighbour evals/step (flux + stencil + geometry) | searches/step | phases % | MOOD passes/stage (mean, max) | peak MiB | speed-up |"
    );
    let _ = writeln!(
        m,
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"
    );
    for x in ms {
        let w = &x.work_per_step;
        let speed = match (x.speedup, x.speedup_meaningful) {
            (Some(s), Some(true)) => format!("{s:.2}×"),
            (Some(s), _) => format!("{s:.2}× (not meaningful: load {} > {cores} cores)", {
                let l = x.load_1min.iter().flatten().fold(0.0f64, |a, &b| a.max(b));
                format!("{l:.1}")
            }),
            (None, _) => "—".into(),
        };
        let _ = writeln!(
            m,
            "| {} | {} | {} | {} | {} | {} | {} | {:.3} | {} | {} ({} + {} + {}) | {} | {} | {:.2}, {} | {}{} | {} |",
            x.case,
            x.particles,
            x.motion,
            x.degree,
            x.threads,
            x.steps,
            opt(x.cpu_us_per_particle_step, 3),
            x.wall_us_per_particle_step,
            opt(x.cpu_ns_per_neighbour_evaluation, 1),
            fmt_count(w.total),
            fmt_count(w.flux),
            fmt_count(w.stencil),
            fmt_count(w.geometry),
            fmt_count(w.neighbour_searches),
            x.phases.text(),
            x.mood_passes_mean,
            x.mood_passes_max,
            opt(x.peak_mib, 0),
            if x.peak_is_process { " (process)" } else { "" },
            speed,
        );
    }
    let _ = writeln!(
        m,
        "\nMOOD detector firings per step (machine-independent; the same at every thread count):\n"
    );
    let _ = writeln!(
        m,
        "| case | motion | degree | PAD | region (→ degree 0) | DMP | plateau release | smooth release | at degree d_max | at degree 0 | MLS fits capped below d_max |"
    );
    let _ = writeln!(m, "|---|---|---|---|---|---|---|---|---|---|---|");
    for x in ms.iter().filter(|x| x.threads == cli.threads_list[0]) {
        let d = &x.detectors_per_step;
        let _ = writeln!(
            m,
            "| {} | {} | {} | {} | {} | {} | {} | {} | {:.1} % | {:.1} % | {} |",
            x.case,
            x.motion,
            x.degree,
            fmt_count(d[0]),
            fmt_count(d[1]),
            fmt_count(d[2]),
            fmt_count(d[3]),
            fmt_count(d[4]),
            100.0 * x.degree_share[x.degree.min(3)],
            100.0 * x.degree_share[0],
            x.capped_max
        );
    }
    m
}

/// One-line description of the lattice case.
fn case_text(field: Field) -> &'static str {
    match field {
        Field::Wave => {
            "`[0,1]²` lattice of ⌈√N⌉² particles, free edges, `(ρ,u,v,p) = (1 + 0.2 sin 2πx sin 2πy, 0.5, 0.25, 1)`"
        }
        Field::Uniform => {
            "`[0,1]²` lattice of ⌈√N⌉² particles, free edges, uniform `(ρ,u,v,p) = (1, 0.5, 0.25, 1)`"
        }
    }
}

/// The section of the `pysph` case: our Sod runs beside PySPH's, or why the
/// case was skipped.
pub(super) fn pysph_markdown(s: &Section) -> String {
    let mut m = String::from("\n## Beside PySPH (case `pysph`)\n\n");
    if let Some(why) = &s.skipped {
        let _ = writeln!(m, "Skipped: {why}.");
        return m;
    }
    let load = |l: Option<f64>| l.map(|x| format!("{x:.2}")).unwrap_or_else(|| "?".into());
    let _ = writeln!(
        m,
        "Sod on PySPH's own layout (640 | 80 equal-mass particles on [−0.5, 0] | [0, 0.5], to t = 0.2), one thread, `{}` (PySPH {}): PySPH's example `gas_dynamics.sod_shocktube` with its default settings per scheme, run by `studies/pysph/sod_bench.py` through the external-solver contract; ours the `sod` case's scene. CPU per particle-step of the run loop (PySPH: its own `solver.solve()`, set-up and compilation excluded), median of {} repeat(s); L1 ρ against the exact solution, the harness's measure for both. 1-minute load {} before, {} after.\n",
        s.python,
        s.version.as_deref().unwrap_or("?"),
        s.rows.first().map(|r| r.run_cpu_s.len()).unwrap_or(0),
        load(s.load_1min[0]),
        load(s.load_1min[1])
    );
    if !s.sets.is_empty() {
        let _ = writeln!(
            m,
            "Overrides of our runs (`--set`): {}.\n",
            crate::harness::convergence::code_list(&s.sets)
        );
    }
    let _ = writeln!(
        m,
        "| code | scheme | particles | steps | CPU µs / particle-step | CPU s to t = 0.2 | L1 ρ |"
    );
    let _ = writeln!(m, "|---|---|---|---|---|---|---|");
    for r in &s.rows {
        let _ = writeln!(
            m,
            "| {} | {} | {} | {} | {:.3} | {:.3} | {} |",
            r.code,
            r.scheme,
            r.particles,
            r.steps,
            r.cpu_us_per_particle_step,
            1e-6 * r.cpu_us_per_particle_step * (r.particles as u64 * r.steps) as f64,
            r.l1_rho
                .map(|x| format!("{x:.3e}"))
                .unwrap_or_else(|| "n/a".into())
        );
    }
    let find = |code: bool, name: &str| {
        s.rows
            .iter()
            .find(|r| (r.code == "sphmood") == code && r.scheme == name)
            .map(|r| r.cpu_us_per_particle_step)
    };
    let mut pairs = Vec::new();
    for (ours, theirs) in [
        ("base (degree 0)", "gsph"),
        ("cubic MOOD, paper chain", "magma2"),
        ("cubic MOOD, robust preset", "magma2"),
    ] {
        if let (Some(a), Some(b)) = (find(true, ours), find(false, theirs)) {
            let how = if a <= b {
                format!("{:.1}× cheaper", b / a)
            } else {
                format!("{:.1}× dearer", a / b)
            };
            pairs.push(format!("{ours} / PySPH {theirs}: {:.3} ({how})", a / b));
        }
    }
    if !pairs.is_empty() {
        let _ = writeln!(m, "\nCost ratios per particle-step: {}.", pairs.join("; "));
    }
    m
}
