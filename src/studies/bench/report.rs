//! The benchmark's report text: report.md, its tables written from the
//! measurements. Presentation only: the numbers come from the study's module.

use super::pysph::Section;
use super::{Args, Field, Kind, LARGE_REFERENCE_SIZE, Measurement, per_axis};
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
        "Cases (module docs of `src/studies/bench/mod.rs`): **sod** — 1D Sod, 640 | 80 equal-mass Lagrangian particles, the whole run to t = 0.2; **lattice** — {}, σ = 2, CFL 0.3, Rusanov, MOOD on (ρ-DMP, default cascade), one untimed warm-up step then {} timed step(s); **blast** — BWP1 cubic on the random set of {} generators, one step, for the peak memory; **large** — the lattice case, Eulerian, at {} particles, degrees 1 and 3, one timed step, one repeat (section *Cost at scale*). Median of the repeats. CPU = user + system of the process (all threads). Neighbour evaluations = flux + MLS stencil + pair-geometry evaluations (`Work`). Phases: share of the operator's wall time in neighbour search / geometry / MLS fits / flux / MOOD / rates / time step (%). Peak: resident memory of the case, set-up included. Speed-up: median wall time at {} thread(s) over that at k threads, called meaningful only when the 1-minute load stayed at or below the core count ({cores}).\n",
        case_text(cli.field),
        cli.steps,
        cli.blast_generators,
        per_axis(cli.large_size).pow(2),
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
    large_markdown(&mut m, ms);
    m
}

/// Largest CPU per particle-step of the `large` case over the 10⁴ lattice's
/// (same degree, Eulerian, same threads) that counts as O(N) (issue 29).
const LARGE_COST_RATIO: f64 = 1.3;
/// Largest peak memory of the `large` case, MiB (issue 29: 4 GiB).
const LARGE_PEAK_MIB: f64 = 4096.0;

/// The section of the `large` case: its CPU per particle-step against the
/// 10⁴ Eulerian lattice of the same degree and threads in the same run, and
/// its peak memory, each against its bound.
fn large_markdown(m: &mut String, ms: &[Measurement]) {
    let large: Vec<&Measurement> = ms.iter().filter(|x| x.kind == Kind::Large).collect();
    if large.is_empty() {
        return;
    }
    let _ = writeln!(
        m,
        "\n**Cost at scale** (`large`): the Eulerian lattice of {} particles, one warm-up and one timed step, one repeat, against the 10⁴ Eulerian lattice of the same degree and threads in this run (`lattice`, N = {LARGE_REFERENCE_SIZE}). Bounds: CPU per particle-step within {LARGE_COST_RATIO}× the 10⁴ case's, peak memory ≤ {} GiB.\n",
        large[0].particles,
        LARGE_PEAK_MIB / 1024.0
    );
    let _ = writeln!(
        m,
        "| degree | threads | CPU µs / particle-step | 10⁴: CPU µs / particle-step | ratio | CPU ns / neighbour eval | peak MiB | verdict |"
    );
    let _ = writeln!(m, "|---|---|---|---|---|---|---|---|");
    for x in large {
        let reference = ms.iter().find(|r| {
            r.kind == Kind::Lattice
                && r.n_axis == Some(per_axis(LARGE_REFERENCE_SIZE))
                && r.motion == "eulerian"
                && r.degree == x.degree
                && r.threads == x.threads
        });
        let rcpu = reference.and_then(|r| r.cpu_us_per_particle_step);
        let ratio = match (x.cpu_us_per_particle_step, rcpu) {
            (Some(a), Some(b)) if b > 0.0 => Some(a / b),
            _ => None,
        };
        let cost_ok = ratio.map(|r| r <= LARGE_COST_RATIO);
        let peak_ok = x
            .peak_mib
            .filter(|_| !x.peak_is_process)
            .map(|p| p <= LARGE_PEAK_MIB);
        let verdict = match (cost_ok, peak_ok) {
            (Some(true), Some(true)) => "both bounds met".to_string(),
            (c, p) => {
                let say = |ok: Option<bool>, what: &str| match ok {
                    Some(true) => format!("{what} met"),
                    Some(false) => format!("{what} **not met**"),
                    None => format!("{what} not measured"),
                };
                format!("{}; {}", say(c, "cost"), say(p, "memory"))
            }
        };
        let _ = writeln!(
            m,
            "| {} | {} | {} | {} | {} | {} | {} | {} |",
            x.degree,
            x.threads,
            opt(x.cpu_us_per_particle_step, 3),
            rcpu.map(|v| format!("{v:.3}"))
                .unwrap_or_else(|| "— (no 10⁴ Eulerian case of this degree in the run)".into()),
            ratio
                .map(|r| format!("{r:.2}×"))
                .unwrap_or_else(|| "—".into()),
            opt(x.cpu_ns_per_neighbour_evaluation, 1),
            opt(x.peak_mib, 0),
            verdict
        );
    }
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

#[cfg(test)]
mod tests {
    use super::super::{CaseSetup, Steps, lattice_scene, measure, overlay_density};
    use super::*;
    use crate::scene::setup;
    use crate::solver::exec::Exec;
    use crate::solver::particles::Motion;
    use crate::solver::physics::IdealGas;

    /// One measured small Eulerian lattice case, relabelled as `kind` of
    /// `n_axis` particles per axis with the given CPU time and peak.
    fn case(kind: Kind, n_axis: usize, degree: usize, cpu: f64, peak: f64) -> Measurement {
        let exec = Exec::with_threads(1).unwrap();
        let mut x = exec
            .install(|| {
                let scene = lattice_scene(8, Motion::Eulerian, degree, &[]).unwrap();
                let gas = IdealGas::new(scene.gamma).unwrap();
                let mut particles = setup::build::<2>(&scene, None).unwrap();
                overlay_density(&mut particles, &gas);
                let c = CaseSetup {
                    kind,
                    case: format!("lattice {n_axis}²"),
                    scene,
                    particles,
                    warmup: 1,
                    steps: Steps::Count(1),
                    repeats: 1,
                    n_axis: Some(n_axis),
                    exec: exec.clone(),
                };
                measure(c, true)
            })
            .unwrap()
            .0;
        x.particles = n_axis * n_axis;
        x.cpu_us_per_particle_step = Some(cpu);
        x.peak_mib = Some(peak);
        x
    }

    /// The section compares each `large` row with the 10⁴ Eulerian lattice of
    /// its degree, and says which bound is met, missed or not measured.
    #[test]
    fn the_large_section_checks_both_bounds_against_the_small_lattice() {
        let mut m = String::new();
        large_markdown(&mut m, &[case(Kind::Lattice, 100, 1, 4.0, 50.0)]);
        assert!(m.is_empty(), "no large row, no section: {m}");
        let ms = [
            case(Kind::Lattice, 100, 1, 4.0, 50.0),
            case(Kind::Lattice, 100, 3, 8.0, 60.0),
            case(Kind::Large, 1000, 1, 4.8, 3000.0),
            case(Kind::Large, 1000, 3, 11.0, 4500.0),
            case(Kind::Large, 1000, 2, 5.0, 100.0),
        ];
        large_markdown(&mut m, &ms);
        let row = |d: usize| {
            m.lines()
                .find(|l| l.starts_with(&format!("| {d} | 1 |")))
                .unwrap_or_else(|| panic!("no row of degree {d} in\n{m}"))
                .to_string()
        };
        assert!(m.contains("1000000 particles"), "{m}");
        let r1 = row(1);
        assert!(
            r1.contains("| 4.000 | 1.20× |") && r1.ends_with("| 3000 | both bounds met |"),
            "{r1}"
        );
        let r3 = row(3);
        assert!(r3.contains("| 8.000 | 1.38× |"), "{r3}");
        assert!(
            r3.ends_with("cost **not met**; memory **not met** |"),
            "{r3}"
        );
        let r2 = row(2);
        assert!(r2.contains("no 10⁴ Eulerian case of this degree"), "{r2}");
        assert!(r2.ends_with("cost not measured; memory met |"), "{r2}");
    }
}
