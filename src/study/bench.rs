//! `study bench`: throughput of the SPH-ALE / SPH-MOOD-MLS right-hand side and
//! SSP-RK3 step on 2D uniform lattices, written as a study report
//! (`reports/bench/report.md` and `results.json`, with the studies' provenance).
//!
//! ```text
//! cargo run --release --bin study -- bench [--sizes 10000,100000 --steps N --repeats R
//!     --threads-list 1,2 --degree 0,3 --motion eulerian,lagrangian --field wave
//!     --out DIR]
//! ```
//!
//! (`cargo run --release --bin bench -- …` is the same command.) Defaults: the
//! values shown, with `--steps 1 --repeats 3` (about two minutes on a loaded
//! 2-core machine). A bad argument is an error naming it.
//!
//! **Case.** The unit square `[0, 1]²` with `n = ⌈√N⌉` particles per axis
//! (N = 10⁴ → 100², N = 10⁵ → 317²), free edges, γ = 1.4, σ = 2, CFL 0.3, Rusanov
//! flux, MOOD on with the default cascade `[d, …, 0]` and DMP on ρ. The particles are
//! built through a [`Scene`] (`lattice` layout, `uniform` initial state
//! `(ρ, u, v, p) = (1, 0.5, 0.25, 1)`, [`setup::build`]); the density is then
//! overlaid with the smooth wave `ρ = 1 + 0.2 sin(2πx) sin(2πy)` (same `u`, `v`,
//! `p`), so the smooth extrema exercise the MOOD detectors (DMP, plateau) as a
//! smooth flow does, rather than a uniform state that MOOD accepts at once.
//!
//! **Measurement.** Per configuration (size × motion × degree × threads): setup
//! and one warm-up step (SCHEME.md §2: SSP-RK3, [`ssp_rk3_step`]; for Eulerian
//! particles it also builds the geometry and MLS operators that later steps reuse)
//! are not timed. Then `repeats` times, from the same post-warm-up state and a
//! clone of the post-warm-up solver, `steps` steps are timed (each step: the time
//! step `dt = CFL · min h_i/(c_i + |u_i|)` and three forward-Euler stages with their
//! MOOD passes). Reported: the median wall time per step, particle-steps per second
//! `N · steps / t_median`, neighbour evaluations per step (the machine-independent
//! [`Work`] counters of [`SphAle::work`]: flux + MLS stencil + pair geometry
//! evaluations), MOOD passes per stage (mean and largest, [`MoodStats`]), and the
//! speed-up of each thread count against the first one of `--threads-list`. Each
//! configuration runs inside its own `rayon` pool of the given size.
//!
//! Figures are wall-clock times: on a shared machine they depend on the load
//! (the header records the load average). The work counters do not: they are
//! checked to be identical across repeats and thread counts.

use crate::scene::Scene;
use crate::scene::setup;
use crate::solver::mood::SphAleMood;
use crate::solver::mood::detectors::MoodStats;
use crate::solver::particles::{Motion, Particles, Work};
use crate::solver::physics::{IdealGas, Prim, Vect};
use crate::solver::time::{Scheme, ssp_rk3_step};
use crate::study::analysis::median;
use crate::study::provenance::{Provenance, load_average};
use serde::Serialize;
use serde_json::json;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Largest accepted `--sizes` entry (memory, not speed, is the limit).
const MAX_SIZE: usize = 10_000_000;
/// Largest accepted thread count.
const MAX_THREADS: usize = 1024;

/// Command line of `study bench`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Particle counts N (comma-separated); each is run on a ⌈√N⌉² lattice. Range 16..=10000000.
    #[arg(long, value_name = "N,...", value_delimiter = ',', default_value = "10000,100000", value_parser = parse_size)]
    sizes: Vec<usize>,
    /// Timed SSP-RK3 steps per repeat (after one untimed warm-up step). Range 1..=100000.
    #[arg(long, value_name = "N", default_value_t = 1, value_parser = parse_steps)]
    steps: usize,
    /// Repeats per configuration; the median is reported. Range 1..=1000.
    #[arg(long, value_name = "R", default_value_t = 3, value_parser = parse_repeats)]
    repeats: usize,
    /// Thread counts (comma-separated); speed-ups are against the first. Range 1..=1024 each.
    #[arg(long = "threads-list", value_name = "K,...", value_delimiter = ',', default_value = "1,2", value_parser = parse_threads)]
    threads_list: Vec<usize>,
    /// Reconstruction degrees (comma-separated), each 0..=3; MOOD is on for degree ≥ 1.
    #[arg(long, value_name = "D,...", value_delimiter = ',', default_value = "0,3", value_parser = parse_degree)]
    degree: Vec<usize>,
    /// Particle motions (comma-separated): eulerian, lagrangian.
    #[arg(long, value_name = "M,...", value_delimiter = ',', default_value = "eulerian,lagrangian", value_parser = parse_motion)]
    motion: Vec<Motion>,
    /// Initial field: `wave` (the smooth density wave of the module docs) or
    /// `uniform` (the constant state, which MOOD should accept at once).
    #[arg(long, value_name = "F", default_value = "wave", value_parser = parse_field)]
    field: Field,
    /// Report directory (default reports/bench): report.md and results.json.
    #[arg(long, value_name = "DIR")]
    out: Option<PathBuf>,
}

fn parse_count(s: &str, lo: usize, hi: usize) -> Result<usize, String> {
    let v: usize = s
        .trim()
        .parse()
        .map_err(|_| format!("expected an integer in {lo}..={hi}, got `{s}`"))?;
    if !(lo..=hi).contains(&v) {
        return Err(format!("must be in {lo}..={hi}, got {v}"));
    }
    Ok(v)
}

fn parse_size(s: &str) -> Result<usize, String> {
    parse_count(s, 16, MAX_SIZE)
}

fn parse_steps(s: &str) -> Result<usize, String> {
    parse_count(s, 1, 100_000)
}

fn parse_repeats(s: &str) -> Result<usize, String> {
    parse_count(s, 1, 1000)
}

fn parse_threads(s: &str) -> Result<usize, String> {
    parse_count(s, 1, MAX_THREADS)
}

fn parse_degree(s: &str) -> Result<usize, String> {
    parse_count(s, 0, 3)
}

fn parse_motion(s: &str) -> Result<Motion, String> {
    match s.trim() {
        "eulerian" => Ok(Motion::Eulerian),
        "lagrangian" => Ok(Motion::Lagrangian),
        _ => Err(format!("expected `eulerian` or `lagrangian`, got `{s}`")),
    }
}

/// Initial field of the benchmark (`--field`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
enum Field {
    /// `ρ = 1 + 0.2 sin(2πx) sin(2πy)`, `(u, v, p) = (0.5, 0.25, 1)`.
    Wave,
    /// `(ρ, u, v, p) = (1, 0.5, 0.25, 1)`.
    Uniform,
}

fn parse_field(s: &str) -> Result<Field, String> {
    match s.trim() {
        "wave" => Ok(Field::Wave),
        "uniform" => Ok(Field::Uniform),
        _ => Err(format!("expected `wave` or `uniform`, got `{s}`")),
    }
}

fn motion_name(m: Motion) -> &'static str {
    match m {
        Motion::Eulerian => "eulerian",
        Motion::Lagrangian => "lagrangian",
    }
}

/// Particles per axis for N particles: `⌈√N⌉` (exact squares are kept).
fn per_axis(n: usize) -> usize {
    let r = (n as f64).sqrt();
    let k = r.round() as usize;
    if k * k == n { k } else { r.ceil() as usize }
}

/// The benchmark scene (module docs) as a [`Scene`].
fn scene(n_axis: usize, motion: Motion, degree: usize) -> Result<Scene, String> {
    let doc = json!({
        "name": "bench-lattice",
        "description": "Throughput benchmark: [0,1]^2 lattice, uniform (1, 0.5, 0.25, 1) overlaid by bench with rho = 1 + 0.2 sin(2 pi x) sin(2 pi y); free edges.",
        "dimension": 2,
        "gamma": 1.4,
        "particles": {"layout": "lattice", "min": [0.0, 0.0], "max": [1.0, 1.0], "n": n_axis},
        "initial": {"type": "uniform", "state": [1.0, 0.5, 0.25, 1.0]},
        "boundary": {"type": "free"},
        "motion": motion_name(motion),
        "scheme": {"name": "sph-ale", "sigma": 2.0, "cfl": 0.3, "flux": "rusanov", "degree": degree, "mood": true},
        "time": {"t_end": 1.0}
    });
    Scene::from_value(doc).map_err(|e| format!("benchmark scene: {e}"))
}

/// Replaces the density by `1 + 0.2 sin(2πx) sin(2πy)`, keeping `u`, `v`, `p`.
fn overlay_density(p: &mut Particles<2>, gas: &IdealGas) {
    use std::f64::consts::PI;
    for i in 0..p.len() {
        let w = gas.to_prim(&p.u(i));
        let (x, y) = (p.pos[i][0], p.pos[i][1]);
        let rho = 1.0 + 0.2 * (2.0 * PI * x).sin() * (2.0 * PI * y).sin();
        let prim = Prim {
            rho,
            vel: Vect::<2>::new(w.vel[0], w.vel[1]),
            p: w.p,
        };
        p.q[i] = gas.to_cons(&prim) * p.vol[i];
    }
}

/// One measured configuration.
#[derive(Clone, Debug, Serialize)]
struct Measurement {
    particles: usize,
    n_axis: usize,
    motion: &'static str,
    degree: usize,
    mood: bool,
    threads: usize,
    steps: usize,
    repeats: usize,
    /// Wall time of each repeat (all `steps` steps), seconds.
    repeat_s: Vec<f64>,
    /// Median wall time per step, seconds.
    step_s_median: f64,
    /// `particles · steps / median repeat time`.
    particle_steps_per_s: f64,
    /// Work per step (the repeats' counters, identical across repeats).
    work_per_step: WorkPerStep,
    /// Mean MOOD passes per forward-Euler stage (1 = every candidate accepted at once).
    mood_passes_mean: f64,
    /// Largest MOOD passes in one stage.
    mood_passes_max: u64,
    /// Share of particle-stages finished at degree 0..3.
    degree_share: [f64; 4],
    /// Particles whose MLS degree was capped below d_max (largest over stages).
    capped_max: u64,
    /// Detector firings per step: PAD, region (→ parachute), DMP, plateau release.
    detectors_per_step: [f64; 4],
    /// Speed-up against the first thread count of the same size, motion, degree.
    speedup: Option<f64>,
}

/// [`Work`] divided by the number of steps.
#[derive(Clone, Copy, Debug, Serialize)]
struct WorkPerStep {
    flux: f64,
    stencil: f64,
    geometry: f64,
    total: f64,
}

impl WorkPerStep {
    fn of(w: &Work, steps: usize) -> Self {
        let s = steps as f64;
        WorkPerStep {
            flux: w.flux_evaluations as f64 / s,
            stencil: w.stencil_evaluations as f64 / s,
            geometry: w.geometry_evaluations as f64 / s,
            total: w.neighbour_evaluations() as f64 / s,
        }
    }
}

/// Steps `p` by `steps` SSP-RK3 steps of the CFL time step.
fn advance(
    scheme: &mut SphAleMood<2>,
    p: &Particles<2>,
    steps: usize,
) -> Result<Particles<2>, String> {
    let mut q = p.clone();
    for k in 0..steps {
        let dt = scheme.time_step(&q)?;
        if !(dt.is_finite() && dt > 0.0) {
            return Err(format!("step {}: time step is {dt:e}", k + 1));
        }
        q = ssp_rk3_step(scheme, &q, dt)
            .map_err(|(stage, f)| format!("step {}, {stage}: {f}", k + 1))?;
    }
    Ok(q)
}

/// Sets up, warms up and times one configuration in the current rayon pool.
fn measure(
    n_axis: usize,
    motion: Motion,
    degree: usize,
    field: Field,
    steps: usize,
    repeats: usize,
) -> Result<(Measurement, Work), String> {
    let sc = scene(n_axis, motion, degree)?;
    let gas = IdealGas::new(sc.gamma)?;
    let mut p = setup::build::<2>(&sc, None)?;
    if field == Field::Wave {
        overlay_density(&mut p, &gas);
    }
    let mut scheme = SphAleMood::<2>::new(gas, sc.scheme.clone(), sc.motion)?;
    let p0 = advance(&mut scheme, &p, 1).map_err(|e| format!("warm-up: {e}"))?;
    scheme.op.work = Work::default();
    scheme.stats = MoodStats::default();
    let mut times = Vec::with_capacity(repeats);
    let mut first: Option<(Work, MoodStats)> = None;
    for r in 0..repeats {
        let mut s = scheme.clone();
        let start = Instant::now();
        let end = advance(&mut s, &p0, steps)?;
        let stats = s.stats.clone();
        times.push(start.elapsed().as_secs_f64());
        drop(end);
        match &first {
            None => first = Some((s.op.work, stats)),
            Some((w, st)) => {
                if *w != s.op.work || *st != stats {
                    return Err(format!(
                        "repeat {}: work counters or MOOD statistics differ from repeat 1 ({:?} vs {:?}); the step is not deterministic",
                        r + 1,
                        s.op.work,
                        w
                    ));
                }
            }
        }
    }
    let (work, stats) = first.ok_or("no repeats")?;
    let t = median(&times);
    let particles = p.fixed.iter().filter(|f| !**f).count();
    Ok((
        Measurement {
            particles,
            n_axis,
            motion: motion_name(motion),
            degree,
            mood: sc.scheme.mood,
            threads: rayon::current_num_threads(),
            steps,
            repeats,
            repeat_s: times,
            step_s_median: t / steps as f64,
            particle_steps_per_s: (particles * steps) as f64 / t,
            work_per_step: WorkPerStep::of(&work, steps),
            mood_passes_mean: stats.passes_mean(),
            mood_passes_max: stats.passes_max,
            degree_share: stats.degree_share(),
            capped_max: stats.capped_max,
            detectors_per_step: [stats.pad, stats.region, stats.dmp, stats.plateau]
                .map(|c| c as f64 / steps as f64),
            speedup: None,
        },
        work,
    ))
}

/// `results.json` of `--out`.
#[derive(Serialize)]
struct Report {
    /// What was measured (module docs of `src/bin/bench.rs`).
    case: String,
    /// Initial field.
    field: Field,
    /// 1-, 5- and 15-minute load averages at start (`/proc/loadavg`).
    load_average: Option<[f64; 3]>,
    /// Total wall time of the benchmark, seconds.
    total_wall_s: f64,
    measurements: Vec<Measurement>,
    provenance: Provenance,
}

fn fmt_count(x: f64) -> String {
    if x >= 1e6 {
        format!("{:.2}e6", x / 1e6)
    } else if x >= 1e3 {
        format!("{:.1}e3", x / 1e3)
    } else {
        format!("{x:.0}")
    }
}

/// One-line description of the measured case.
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

fn markdown(cli: &Args, ms: &[Measurement], prov: &Provenance, load: Option<[f64; 3]>) -> String {
    let mut m = String::new();
    let load_txt = load
        .map(|l| format!("{:.2} / {:.2} / {:.2}", l[0], l[1], l[2]))
        .unwrap_or_else(|| "unknown".into());
    let _ = writeln!(m, "# sphmood step throughput (`bench`)\n");
    let _ = writeln!(
        m,
        "Command: `{}` · machine: {} cores (`nproc`), {} · date: {} · commit {} · load average at start (1/5/15 min): {} · **figures are wall-clock times on a shared machine**; the work counters are machine-independent.\n",
        prov.command_line.join(" "),
        prov.cores
            .map(|c| c.to_string())
            .unwrap_or_else(|| "?".into()),
        prov.cpu_model,
        prov.date_utc,
        prov.code_id(),
        load_txt
    );
    let _ = writeln!(
        m,
        "Case: {}, σ = 2, CFL 0.3, Rusanov, MOOD on (ρ-DMP, default cascade). One untimed warm-up SSP-RK3 step, then {} timed steps, median of {} repeats. Neighbour evaluations = flux + MLS stencil + pair-geometry evaluations per step (`Work`). Speed-up: median time at {} thread(s) over median time at k threads.\n",
        case_text(cli.field),
        cli.steps,
        cli.repeats,
        cli.threads_list[0]
    );
    let _ = writeln!(
        m,
        "| N | motion | degree | threads | ms/step | particle-steps/s | neighbour evals/step (flux + stencil + geometry) | MOOD passes/stage (mean, max) | at degree d_max | speed-up |"
    );
    let _ = writeln!(m, "|---|---|---|---|---|---|---|---|---|---|");
    for x in ms {
        let w = &x.work_per_step;
        let _ = writeln!(
            m,
            "| {} ({}²) | {} | {} | {} | {:.1} | {} | {} ({} + {} + {}) | {:.3}, {} | {:.1} % | {} |",
            x.particles,
            x.n_axis,
            x.motion,
            x.degree,
            x.threads,
            1e3 * x.step_s_median,
            fmt_count(x.particle_steps_per_s),
            fmt_count(w.total),
            fmt_count(w.flux),
            fmt_count(w.stencil),
            fmt_count(w.geometry),
            x.mood_passes_mean,
            x.mood_passes_max,
            100.0 * x.degree_share[x.degree.min(3)],
            x.speedup
                .map(|s| format!("{s:.2}×"))
                .unwrap_or_else(|| "—".into()),
        );
    }
    let _ = writeln!(
        m,
        "\nMOOD detector firings per step (machine-independent; the same at every thread count):\n"
    );
    let _ = writeln!(
        m,
        "| N | motion | degree | PAD | region (→ degree 0) | DMP | plateau release | MLS fits capped below d_max |"
    );
    let _ = writeln!(m, "|---|---|---|---|---|---|---|---|");
    for x in ms.iter().filter(|x| x.threads == cli.threads_list[0]) {
        let d = &x.detectors_per_step;
        let _ = writeln!(
            m,
            "| {} | {} | {} | {} | {} | {} | {} | {} |",
            x.particles,
            x.motion,
            x.degree,
            fmt_count(d[0]),
            fmt_count(d[1]),
            fmt_count(d[2]),
            fmt_count(d[3]),
            x.capped_max
        );
    }
    m
}

/// Default report directory.
pub fn default_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("reports")
        .join("bench")
}

/// Runs the benchmark and writes `report.md` and `results.json` to the report
/// directory; the report also goes to stdout.
pub fn run(cli: &Args) -> Result<(), String> {
    let dir = cli.out.clone().unwrap_or_else(default_dir);
    // Refuse an unwritable report directory before spending minutes measuring.
    std::fs::create_dir_all(&dir).map_err(|e| format!("--out {}: {e}", dir.display()))?;
    let load = load_average();
    let start = Instant::now();
    let mut ms: Vec<Measurement> = Vec::new();
    for &n in &cli.sizes {
        let n_axis = per_axis(n);
        for &motion in &cli.motion {
            for &degree in &cli.degree {
                let mut base: Option<(f64, Work)> = None;
                for &k in &cli.threads_list {
                    let pool = rayon::ThreadPoolBuilder::new()
                        .num_threads(k)
                        .build()
                        .map_err(|e| format!("--threads-list: cannot build a pool of {k}: {e}"))?;
                    eprintln!(
                        "bench: N = {}² {} degree {degree}, {k} thread(s) …",
                        n_axis,
                        motion_name(motion)
                    );
                    let (mut x, work) = pool
                        .install(|| {
                            measure(n_axis, motion, degree, cli.field, cli.steps, cli.repeats)
                        })
                        .map_err(|e| {
                            format!(
                                "N = {}² {} degree {degree}, {k} threads: {e}",
                                n_axis,
                                motion_name(motion)
                            )
                        })?;
                    match base {
                        None => base = Some((x.step_s_median, work)),
                        Some((t1, w1)) => {
                            if w1 != work {
                                return Err(format!(
                                    "N = {}² {} degree {degree}: work counters at {k} threads ({work:?}) differ from {} thread(s) ({w1:?}); results must not depend on the thread count",
                                    n_axis,
                                    motion_name(motion),
                                    cli.threads_list[0]
                                ));
                            }
                            x.speedup = Some(t1 / x.step_s_median);
                        }
                    }
                    eprintln!(
                        "  {:.1} ms/step, {} particle-steps/s",
                        1e3 * x.step_s_median,
                        fmt_count(x.particle_steps_per_s)
                    );
                    ms.push(x);
                }
            }
        }
    }
    let prov = Provenance::collect(*cli.threads_list.iter().max().unwrap_or(&1));
    let total = start.elapsed().as_secs_f64();
    let mut md = markdown(cli, &ms, &prov, load);
    let _ = writeln!(md, "\nTotal wall time: {total:.1} s.\n");
    md.push_str(&prov.to_markdown());
    print!("{md}");
    let rep = Report {
        case: format!(
            "{}; SSP-RK3, sigma 2, CFL 0.3, Rusanov, MOOD on (rho-DMP, default cascade)",
            case_text(cli.field)
        ),
        field: cli.field,
        load_average: load,
        total_wall_s: total,
        measurements: ms,
        provenance: prov,
    };
    let text = serde_json::to_string_pretty(&rep)
        .map_err(|e| format!("cannot serialise the results: {e}"))?;
    for (name, body) in [("report.md", md), ("results.json", text + "\n")] {
        let path = dir.join(name);
        std::fs::write(&path, body).map_err(|e| format!("{}: {e}", path.display()))?;
        eprintln!("wrote {}", path.display());
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Parser;

    /// The arguments as a command of their own.
    #[derive(Parser)]
    struct Cli {
        #[command(flatten)]
        args: Args,
    }

    #[test]
    fn lattice_sizes_per_axis() {
        assert_eq!(per_axis(10_000), 100);
        assert_eq!(per_axis(100_000), 317);
        assert_eq!(per_axis(16), 4);
        assert_eq!(per_axis(17), 5);
    }

    #[test]
    fn argument_ranges_are_checked() {
        assert!(parse_steps("0").unwrap_err().contains("1..=100000"));
        assert!(parse_degree("4").is_err());
        assert!(parse_size("15").is_err());
        assert!(parse_threads("x").unwrap_err().contains("`x`"));
        assert_eq!(parse_motion("eulerian"), Ok(Motion::Eulerian));
        assert!(parse_motion("ale").is_err());
        assert!(Cli::try_parse_from(["bench", "--steps", "0"]).is_err());
        assert!(Cli::try_parse_from(["bench", "--sizes", "10000,abc"]).is_err());
        let c = Cli::try_parse_from(["bench", "--degree", "3", "--threads-list", "2"]).unwrap();
        let c = c.args;
        assert_eq!((c.degree, c.threads_list), (vec![3], vec![2]));
    }

    #[test]
    fn counters_are_deterministic_on_a_small_lattice() {
        // Two thread counts give the same work (the bench's own consistency check).
        let run = |k: usize| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(k)
                .build()
                .unwrap()
                .install(|| measure(12, Motion::Lagrangian, 3, Field::Wave, 1, 2))
                .unwrap()
        };
        let (a, wa) = run(1);
        let (b, wb) = run(2);
        assert_eq!(wa, wb);
        assert_eq!(a.mood_passes_max, b.mood_passes_max);
        // 144 particles, every step three stages each with at least one flux per pair.
        assert!(a.work_per_step.flux > 0.0 && a.work_per_step.geometry > 0.0);
        assert!(a.mood_passes_mean >= 1.0);
    }
}
