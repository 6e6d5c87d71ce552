//! `study bench`: cost of the SPH-ALE / SPH-MOOD-MLS steps per case kind,
//! written as a study report (`reports/bench/report.md` and `results.json`,
//! with the studies' provenance).
//!
//! ```text
//! cargo run --release --bin study -- bench [--cases sod,lattice,blast,large,pysph --quick
//!     --sizes 10000,100000 --steps N --repeats R --threads-list 1,2 --degree 0,1,3
//!     --motion eulerian,lagrangian --field wave --blast-generators G --large-size N
//!     --set scheme.KEY=VALUE … --out DIR]
//! ```
//!
//! (`cargo run --release --bin bench -- …` is the same command.) A bad argument
//! is an error naming it. `--quick` keeps N = 10⁴, one repeat and skips the
//! blast case (about a minute on a loaded 2-core machine; the default takes a
//! few minutes). `--set scheme.KEY=VALUE` (repeatable) overrides a scheme field
//! of every case's scene, as `study run --set` does (e.g. the detector chain,
//! `--set 'scheme.detectors=["pad","region","dmp","plateau","smooth"]'`); only
//! `scheme.*` keys are accepted, and not `scheme.degree` (`--degree` sets it).
//!
//! **Cases.**
//! - `sod`: the 1D Sod tube of issue 14, 640 | 80 equal-mass Lagrangian particles
//!   on `[−0.5, 0] ∪ [0, 0.5]` (`studies/scenes/sod-t1.json` with that layout and
//!   the interface at 0), run from t = 0 to t = 0.2 (every step timed, set-up
//!   excluded), degrees `--degree`.
//! - `lattice`: the unit square `[0, 1]²` with `n = ⌈√N⌉` particles per axis
//!   (N = 10⁴ → 100², N = 10⁵ → 317²), free edges, γ = 1.4, σ = 2, CFL 0.3,
//!   Rusanov flux, MOOD on with the default cascade `[d, …, 0]` and DMP on ρ,
//!   Eulerian and Lagrangian. The particles are built through a [`Scene`]
//!   (`lattice` layout, `uniform` initial state `(ρ, u, v, p) = (1, 0.5, 0.25, 1)`,
//!   [`setup::build`]); the density is then overlaid with the smooth wave
//!   `ρ = 1 + 0.2 sin(2πx) sin(2πy)` (same `u`, `v`, `p`), so the smooth extrema
//!   exercise the MOOD detectors (DMP, plateau) as a smooth flow does. One
//!   untimed warm-up step (for Eulerian particles it also builds the geometry
//!   and MLS operators that later steps reuse), then `--steps` timed steps.
//! - `blast`: BWP1 (`studies/scenes/bwp1.json`, cubic, Lagrangian) on the random
//!   particle set of `--blast-generators` generators (default the paper's 74 651,
//!   about 148 000 particles), one timed step at the first thread count only:
//!   its purpose is the peak memory, which set-up (the Delaunay triangulation)
//!   and the first step (pairs, stencils, MLS operators of every particle)
//!   reach; later steps rebuild the same structures at about the same size.
//! - `large`: the `lattice` case, Eulerian, at `--large-size` particles (default
//!   10⁶, a 1000² lattice), degrees 1 and 3, one warm-up and one timed step, one
//!   repeat, on the first thread count: whether the cost is O(N) (CPU per
//!   particle-step against the 10⁴ Eulerian lattice of the same degree in the same
//!   run, bound 1.3×) and the peak memory (bound 4 GiB), both with their verdict in
//!   the report (issue 29).
//!
//! **Measurement.** Per configuration `repeats` times, from the same state and a
//! clone of the same solver (the last repeat takes the solver itself, so the
//! peak memory of a one-repeat case is that of one solver, as in a run): wall time (monotonic clock) and CPU time (user +
//! system of the whole process, all threads, `getrusage(RUSAGE_SELF)`) of the
//! timed steps. Reported: medians per particle-step (moving particles × steps),
//! CPU nanoseconds per neighbour evaluation (the machine-independent [`Work`]
//! counters: flux + MLS stencil + pair geometry evaluations), the per-phase
//! split of the operator's wall time ([`Phases`]), neighbour searches (cell
//! searches that rebuilt the candidate lists) per step, MOOD passes per stage
//! (mean and largest, [`MoodStats`]), the peak resident memory of the case
//! (`VmHWM` of `/proc/self/status`, reset through `/proc/self/clear_refs`
//! before the case's set-up, after glibc's `malloc_trim` has returned the free
//! memory of earlier cases; the reset sets the peak to the resident set of the
//! moment, which includes what the allocator could not return, so the
//! figure is an upper bound and a small case after a large one can read high;
//! where the reset is refused, the process peak so far, marked), and the wall-time speed-up of each thread count against the
//! first of `--threads-list`. Each configuration runs inside its own `rayon`
//! pool of the given size.
//!
//! **Load.** The 1-minute load average is read before and after each
//! configuration. A speed-up is called meaningful only when neither reading
//! exceeds the number of cores: on a busier machine the second thread competes
//! for a core with other work, and the report says "not meaningful" instead.
//! The work counters do not depend on the load: they are checked to be
//! identical across repeats and thread counts.

pub mod pysph;
mod report;
use report::{markdown, opt, pysph_markdown};

use crate::harness::analysis::median;
use crate::harness::provenance::{Provenance, load_average};
use crate::scene::setup;
use crate::scene::{Scene, apply_overrides, scenes_dir};
use crate::solver::exec::Exec;
use crate::solver::mood::detectors::MoodStats;
use crate::solver::particles::{Motion, Particles, Phases, Work};
use crate::solver::physics::{IdealGas, Prim, Vect};
use crate::solver::sph_ale::scheme::SphAleMood;
use crate::solver::time::{Scheme, integrate, ssp_rk3_step};
use serde::Serialize;
use serde_json::json;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Largest accepted `--sizes` entry (memory, not speed, is the limit).
const MAX_SIZE: usize = 10_000_000;
/// Largest accepted thread count.
const MAX_THREADS: usize = 1024;
/// Default particle count of the `large` case.
pub const LARGE_SIZE: usize = 1_000_000;
/// Degrees of the `large` case.
pub const LARGE_DEGREES: [usize; 2] = [1, 3];
/// Particle count of the `lattice` case the `large` case is compared with.
pub const LARGE_REFERENCE_SIZE: usize = 10_000;
/// The paper's generator count of the blast particle sets (§4.3).
pub const PAPER_GENERATORS: usize = 74_651;

/// Command line of `study bench`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Case kinds (comma-separated): sod (1D, 640 | 80 Lagrangian), lattice
    /// (2D Eulerian and Lagrangian lattices), blast (BWP1, peak memory), large
    /// (the Eulerian lattice at --large-size, degrees 1 and 3, one repeat on
    /// the first thread count: cost against the 10⁴ lattice, peak memory), pysph
    /// (Sod beside PySPH's gsph and magma2 on one thread; skipped, saying why,
    /// without a Python that has PySPH: $SPHMOOD_PYSPH_PYTHON, else python3).
    #[arg(long, value_name = "K,...", value_delimiter = ',', default_value = "sod,lattice,blast,large,pysph", value_parser = parse_kind)]
    cases: Vec<Kind>,
    /// Quick run: lattice sizes 10⁴ only, one repeat, no blast, large or pysph case.
    #[arg(long)]
    quick: bool,
    /// Lattice particle counts N (comma-separated); each is run on a ⌈√N⌉² lattice. Range 16..=10000000.
    #[arg(long, value_name = "N,...", value_delimiter = ',', default_value = "10000,100000", value_parser = parse_size)]
    sizes: Vec<usize>,
    /// Timed SSP-RK3 steps per repeat on the lattices (after one untimed warm-up step). Range 1..=100000.
    #[arg(long, value_name = "N", default_value_t = 1, value_parser = parse_steps)]
    steps: usize,
    /// Repeats per configuration; the median is reported. Range 1..=1000.
    #[arg(long, value_name = "R", default_value_t = 3, value_parser = parse_repeats)]
    repeats: usize,
    /// Thread counts (comma-separated); speed-ups are against the first. Range 1..=1024 each.
    #[arg(long = "threads-list", value_name = "K,...", value_delimiter = ',', default_value = "1,2", value_parser = parse_threads)]
    threads_list: Vec<usize>,
    /// Reconstruction degrees (comma-separated), each 0..=3; MOOD is on for degree ≥ 1.
    #[arg(long, value_name = "D,...", value_delimiter = ',', default_value = "0,1,3", value_parser = parse_degree)]
    degree: Vec<usize>,
    /// Lattice particle motions (comma-separated): eulerian, lagrangian.
    #[arg(long, value_name = "M,...", value_delimiter = ',', default_value = "eulerian,lagrangian", value_parser = parse_motion)]
    motion: Vec<Motion>,
    /// Lattice initial field: `wave` (the smooth density wave of the module docs) or
    /// `uniform` (the constant state, which MOOD should accept at once).
    #[arg(long, value_name = "F", default_value = "wave", value_parser = parse_field)]
    field: Field,
    /// Particle count of the `large` case (a ⌈√N⌉² Eulerian lattice). Range 16..=10000000.
    #[arg(long, value_name = "N", default_value_t = LARGE_SIZE, value_parser = parse_size)]
    large_size: usize,
    /// Generators of the blast case's random particle set (default the paper's 74651). Range 3..=10000000.
    #[arg(long, value_name = "G", default_value_t = PAPER_GENERATORS, value_parser = parse_generators)]
    blast_generators: usize,
    /// Override a scheme field of every case's scene (repeatable), as `study run --set`:
    /// `scheme.KEY=VALUE` with a JSON value, e.g.
    /// `--set 'scheme.detectors=["pad","region","dmp","plateau","smooth"]'`. Only
    /// `scheme.*` keys, and not `scheme.degree` (use `--degree`).
    #[arg(long = "set", value_name = "scheme.KEY=VALUE", value_parser = parse_scheme_set)]
    sets: Vec<String>,
    /// Report directory (default reports/bench): report.md and results.json.
    #[arg(long, value_name = "DIR")]
    out: Option<PathBuf>,
}

/// Checks a `--set` of the bench: `scheme.KEY=VALUE`, `KEY` not `degree`.
fn parse_scheme_set(s: &str) -> Result<String, String> {
    let (key, _) = s
        .split_once('=')
        .ok_or_else(|| format!("expected scheme.KEY=VALUE, got `{s}`"))?;
    let key = key.trim();
    match key.strip_prefix("scheme.") {
        None | Some("") => Err(format!(
            "only scheme fields can be set (scheme.KEY=VALUE), got `{key}`"
        )),
        Some("degree") => Err("`scheme.degree` is set by --degree".into()),
        Some(_) => Ok(s.to_string()),
    }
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

fn parse_generators(s: &str) -> Result<usize, String> {
    parse_count(s, 3, MAX_SIZE)
}

fn parse_motion(s: &str) -> Result<Motion, String> {
    match s.trim() {
        "eulerian" => Ok(Motion::Eulerian),
        "lagrangian" => Ok(Motion::Lagrangian),
        _ => Err(format!("expected `eulerian` or `lagrangian`, got `{s}`")),
    }
}

/// A case kind of `--cases`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Kind {
    /// The 1D Sod tube, 640 | 80 Lagrangian particles, to t = 0.2.
    Sod,
    /// 2D lattices, Eulerian and Lagrangian.
    Lattice,
    /// BWP1 at `--blast-generators`, one step: peak memory.
    Blast,
    /// The Eulerian lattice at `--large-size` (10⁶), degrees 1 and 3, one
    /// step: the cost per particle-step against the 10⁴ lattice, and the peak memory.
    Large,
    /// Sod beside PySPH ([`pysph`]).
    Pysph,
}

fn parse_kind(s: &str) -> Result<Kind, String> {
    match s.trim() {
        "sod" => Ok(Kind::Sod),
        "lattice" => Ok(Kind::Lattice),
        "blast" => Ok(Kind::Blast),
        "large" => Ok(Kind::Large),
        "pysph" => Ok(Kind::Pysph),
        _ => Err(format!(
            "expected `sod`, `lattice`, `blast`, `large` or `pysph`, got `{s}`"
        )),
    }
}

/// Initial field of the lattice cases (`--field`).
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

/// The lattice scene (module docs) as a [`Scene`].
fn lattice_scene(
    n_axis: usize,
    motion: Motion,
    degree: usize,
    sets: &[String],
) -> Result<Scene, String> {
    let mut doc = json!({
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
    apply_overrides(&mut doc, sets).map_err(|e| format!("benchmark scene: {e}"))?;
    Scene::from_value(doc).map_err(|e| format!("benchmark scene: {e}"))
}

/// The overrides that turn `sod-t1` into the 640 | 80 layout of issue 14.
pub const SOD_LAYOUT: [&str; 2] = [
    r#"particles={"layout":"zones","zones":[{"min":[-0.5],"max":[0.0],"n":640},{"min":[0.0],"max":[0.5],"n":80}]}"#,
    "initial.interface=0.0",
];

fn sod_scene(degree: usize, extra: &[String]) -> Result<Scene, String> {
    let mut sets: Vec<String> = SOD_LAYOUT.iter().map(|s| s.to_string()).collect();
    sets.push(format!("scheme.degree={degree}"));
    sets.extend_from_slice(extra);
    Scene::load(&scenes_dir().join("sod-t1.json"), &sets)
}

fn blast_scene(generators: usize, extra: &[String]) -> Result<Scene, String> {
    let mut sets = vec![
        format!("particles.generators={generators}"),
        "particles.set=random".to_string(),
    ];
    sets.extend_from_slice(extra);
    Scene::load(&scenes_dir().join("bwp1.json"), &sets)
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

/// User + system CPU seconds of the whole process (all threads), from
/// `getrusage(RUSAGE_SELF)`; `None` if the call fails.
pub fn cpu_seconds() -> Option<f64> {
    let mut ru = std::mem::MaybeUninit::<libc::rusage>::zeroed();
    // SAFETY: `ru` is a properly aligned, writable `rusage` owned by this frame;
    // getrusage only writes that struct and RUSAGE_SELF is a valid `who`.
    let rc = unsafe { libc::getrusage(libc::RUSAGE_SELF, ru.as_mut_ptr()) };
    if rc != 0 {
        return None;
    }
    // SAFETY: the value was zero-initialised (a valid `rusage`: plain integers)
    // and getrusage succeeded, filling it in.
    let ru = unsafe { ru.assume_init() };
    let t = |tv: libc::timeval| tv.tv_sec as f64 + 1e-6 * tv.tv_usec as f64;
    Some(t(ru.ru_utime) + t(ru.ru_stime))
}

/// Resets the process's peak resident set (`VmHWM`) to the current one by
/// writing 5 to `/proc/self/clear_refs` (Linux); false if refused. First hands
/// the memory the allocator keeps from earlier cases back to the system
/// (glibc's `malloc_trim`), so that the current resident set, where the new
/// peak starts, holds little of theirs.
fn reset_peak_memory() -> bool {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    // SAFETY: malloc_trim takes no pointers and is thread-safe (glibc locks
    // every arena it trims); it only returns free pages to the system.
    unsafe {
        libc::malloc_trim(0);
    }
    std::fs::write("/proc/self/clear_refs", "5").is_ok()
}

/// Peak resident set of the process in MiB (`VmHWM` of `/proc/self/status`).
pub fn peak_memory_mib() -> Option<f64> {
    let s = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = s.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kb: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb / 1024.0)
}

/// How many steps a repeat times.
#[derive(Clone, Copy, Debug)]
enum Steps {
    /// This many SSP-RK3 steps.
    Count(usize),
    /// The scene's whole run, to `time.t_end` (the time loop of the studies).
    ToEnd,
}

/// Shares of the operator's wall time per phase (sum 1).
#[derive(Clone, Copy, Debug, Default, Serialize)]
struct PhaseShare {
    neighbours: f64,
    geometry: f64,
    mls_fits: f64,
    flux: f64,
    mood: f64,
    rates: f64,
    time_step: f64,
}

impl PhaseShare {
    fn of(p: &Phases) -> Self {
        let t = p.total();
        if t <= 0.0 {
            return Self::default();
        }
        PhaseShare {
            neighbours: p.neighbours / t,
            geometry: p.geometry / t,
            mls_fits: p.mls_fits / t,
            flux: p.flux / t,
            mood: p.mood / t,
            rates: p.rates / t,
            time_step: p.time_step / t,
        }
    }

    fn text(&self) -> String {
        let pc = |x: f64| format!("{:.0}", 100.0 * x);
        format!(
            "{} / {} / {} / {} / {} / {} / {}",
            pc(self.neighbours),
            pc(self.geometry),
            pc(self.mls_fits),
            pc(self.flux),
            pc(self.mood),
            pc(self.rates),
            pc(self.time_step)
        )
    }
}

/// One measured configuration.
#[derive(Clone, Debug, Serialize)]
struct Measurement {
    kind: Kind,
    /// Human-readable case.
    case: String,
    /// Moving particles.
    particles: usize,
    /// Lattice particles per axis (lattice cases).
    n_axis: Option<usize>,
    motion: &'static str,
    degree: usize,
    mood: bool,
    threads: usize,
    /// Timed steps per repeat.
    steps: u64,
    repeats: usize,
    /// Wall time of each repeat (all its steps), seconds.
    repeat_s: Vec<f64>,
    /// CPU time (user + system, all threads) of each repeat, seconds.
    repeat_cpu_s: Vec<f64>,
    /// Median wall time per step, seconds.
    step_s_median: f64,
    /// Median wall time per particle-step, µs.
    wall_us_per_particle_step: f64,
    /// Median CPU time per particle-step, µs.
    cpu_us_per_particle_step: Option<f64>,
    /// Median CPU time per neighbour evaluation, ns.
    cpu_ns_per_neighbour_evaluation: Option<f64>,
    /// `particles · steps / median repeat time`.
    particle_steps_per_s: f64,
    /// Work per step (the repeats' counters, identical across repeats).
    work_per_step: WorkPerStep,
    /// Split of the operator's wall time (first repeat).
    phases: PhaseShare,
    /// Mean MOOD passes per forward-Euler stage (1 = every candidate accepted at once).
    mood_passes_mean: f64,
    /// Largest MOOD passes in one stage.
    mood_passes_max: u64,
    /// Share of particle-stages finished at degree 0..3.
    degree_share: [f64; 4],
    /// Particles whose MLS degree was capped below d_max (largest over stages).
    capped_max: u64,
    /// Detector firings per step: PAD, region (→ parachute), DMP, plateau release,
    /// smooth-extremum release (0 unless the chain has `smooth`).
    detectors_per_step: [f64; 5],
    /// Peak resident memory of the case (set-up included), MiB.
    peak_mib: Option<f64>,
    /// The peak could not be reset: `peak_mib` is the process's peak so far.
    peak_is_process: bool,
    /// 1-minute load average before and after the configuration.
    load_1min: [Option<f64>; 2],
    /// Speed-up against the first thread count of the same case.
    speedup: Option<f64>,
    /// Whether the speed-up is meaningful: no load reading of either
    /// configuration above the core count.
    speedup_meaningful: Option<bool>,
}

/// [`Work`] divided by the number of steps.
#[derive(Clone, Copy, Debug, Serialize)]
struct WorkPerStep {
    flux: f64,
    stencil: f64,
    geometry: f64,
    total: f64,
    neighbour_searches: f64,
}

impl WorkPerStep {
    fn of(w: &Work, steps: u64) -> Self {
        let s = steps.max(1) as f64;
        WorkPerStep {
            flux: w.flux_evaluations as f64 / s,
            stencil: w.stencil_evaluations as f64 / s,
            geometry: w.geometry_evaluations as f64 / s,
            total: w.neighbour_evaluations() as f64 / s,
            neighbour_searches: w.neighbour_searches as f64 / s,
        }
    }
}

/// Steps `p` by `steps` SSP-RK3 steps of the CFL time step.
fn advance<const D: usize>(
    scheme: &mut SphAleMood<D>,
    p: &Particles<D>,
    steps: usize,
) -> Result<Particles<D>, String> {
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

/// What [`measure`] needs of a case.
struct CaseSetup<const D: usize> {
    kind: Kind,
    case: String,
    scene: Scene,
    particles: Particles<D>,
    warmup: usize,
    steps: Steps,
    repeats: usize,
    n_axis: Option<usize>,
    /// The pool the case runs on (the harness's, one per thread count).
    exec: Exec,
}

/// Warms up and times one configuration in its execution context; the
/// peak memory counts from `peak_reset` (before the case's set-up).
fn measure<const D: usize>(
    c: CaseSetup<D>,
    peak_reset: bool,
) -> Result<(Measurement, Work), String> {
    let load0 = load_average().map(|l| l[0]);
    let sc = &c.scene;
    let gas = IdealGas::new(sc.gamma)?;
    let mut scheme =
        SphAleMood::<D>::new(gas, sc.scheme.clone(), sc.motion)?.with_exec(c.exec.clone());
    let particles = c.particles.fixed.iter().filter(|f| !**f).count();
    // The set-up's particles are dropped once warmed up (one state less at the peak).
    let p0 = {
        let input = c.particles;
        if c.warmup > 0 {
            advance(&mut scheme, &input, c.warmup).map_err(|e| format!("warm-up: {e}"))?
        } else {
            input
        }
    };
    scheme.op.work = Work::default();
    scheme.op.phases = Phases::default();
    scheme.stats = MoodStats::default();
    let mut times = Vec::with_capacity(c.repeats);
    let mut cpus = Vec::with_capacity(c.repeats);
    let mut first: Option<(Work, MoodStats, Phases, u64)> = None;
    let mut scheme = Some(scheme);
    for r in 0..c.repeats {
        // Every repeat starts from the warmed-up scheme; the last one takes
        // it instead of a copy, so the peak memory is that of one scheme
        // (a run holds one), not of the original and its copy.
        let mut s = if r + 1 < c.repeats {
            scheme.clone().ok_or("no scheme")?
        } else {
            scheme.take().ok_or("no scheme")?
        };
        let cpu0 = cpu_seconds();
        let start = Instant::now();
        let steps = match c.steps {
            Steps::Count(k) => {
                drop(advance(&mut s, &p0, k)?);
                k as u64
            }
            Steps::ToEnd => {
                let res = integrate(&mut s, p0.clone(), &gas, &sc.time, &mut |_| Ok(()))?;
                if let Some(f) = res.summary.failure {
                    return Err(format!("run failed: {f}"));
                }
                res.summary.steps
            }
        };
        times.push(start.elapsed().as_secs_f64());
        if let (Some(a), Some(b)) = (cpu0, cpu_seconds()) {
            cpus.push(b - a);
        }
        let stats = s.stats.clone();
        match &first {
            None => first = Some((s.op.work, stats, s.op.phases, steps)),
            Some((w, st, _, k)) => {
                if *w != s.op.work || *st != stats || *k != steps {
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
    let (work, stats, phases, steps) = first.ok_or("no repeats")?;
    let t = median(&times);
    let ps = (particles as u64 * steps).max(1) as f64;
    let cpu = (cpus.len() == times.len()).then(|| median(&cpus));
    let evals = work.neighbour_evaluations().max(1) as f64;
    let load1 = load_average().map(|l| l[0]);
    Ok((
        Measurement {
            kind: c.kind,
            case: c.case,
            particles,
            n_axis: c.n_axis,
            motion: motion_name(sc.motion),
            degree: sc.scheme.degree,
            mood: sc.scheme.mood,
            threads: rayon::current_num_threads(),
            steps,
            repeats: c.repeats,
            repeat_s: times,
            repeat_cpu_s: cpus,
            step_s_median: t / steps.max(1) as f64,
            wall_us_per_particle_step: 1e6 * t / ps,
            cpu_us_per_particle_step: cpu.map(|x| 1e6 * x / ps),
            cpu_ns_per_neighbour_evaluation: cpu.map(|x| 1e9 * x / evals),
            particle_steps_per_s: ps / t,
            work_per_step: WorkPerStep::of(&work, steps),
            phases: PhaseShare::of(&phases),
            mood_passes_mean: stats.passes_mean(),
            mood_passes_max: stats.passes_max,
            degree_share: stats.degree_share(),
            capped_max: stats.capped_max,
            detectors_per_step: [
                stats.pad,
                stats.region,
                stats.dmp,
                stats.plateau,
                stats.smooth,
            ]
            .map(|x| x as f64 / steps.max(1) as f64),
            peak_mib: peak_memory_mib(),
            peak_is_process: !peak_reset,
            load_1min: [load0, load1],
            speedup: None,
            speedup_meaningful: None,
        },
        work,
    ))
}

/// Whether a speed-up measured under these load readings means anything: every
/// reading known and none above the core count.
fn speedup_meaningful(loads: &[Option<f64>], cores: Option<usize>) -> bool {
    match cores {
        Some(c) => loads.iter().all(|l| l.is_some_and(|x| x <= c as f64)),
        None => false,
    }
}

/// `results.json` of `--out`.
#[derive(Serialize)]
struct Report {
    /// What was measured (module docs of `src/study/bench.rs`).
    cases: Vec<Kind>,
    /// Lattice initial field.
    field: Field,
    /// Scheme overrides of every case (`--set`), left out when none.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    sets: Vec<String>,
    /// 1-, 5- and 15-minute load averages at start (`/proc/loadavg`).
    load_average: Option<[f64; 3]>,
    /// 1-, 5- and 15-minute load averages at the end.
    load_average_end: Option<[f64; 3]>,
    /// Total wall time of the benchmark, seconds.
    total_wall_s: f64,
    measurements: Vec<Measurement>,
    /// The `pysph` case, when asked for (and not `--quick`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pysph: Option<pysph::Section>,
    provenance: Provenance,
}

/// Default report directory.
pub fn default_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("reports")
        .join("bench")
}

/// One configuration of the plan: builds its particles inside the pool.
#[derive(Clone, Copy, Debug)]
enum Config {
    Sod(usize),
    Lattice(usize, Motion, usize),
    Blast,
    /// The `large` case: the Eulerian lattice of this many particles per
    /// axis at this degree, one repeat.
    Large(usize, usize),
}

impl Config {
    fn label(&self, cli: &Args) -> String {
        match *self {
            Config::Sod(d) => format!("sod 640 + 80, degree {d}"),
            Config::Lattice(n, m, d) => format!("lattice {n}², {}, degree {d}", motion_name(m)),
            Config::Blast => format!("blast BWP1, {} generators", cli.blast_generators),
            Config::Large(n, d) => format!("large: lattice {n}², eulerian, degree {d}"),
        }
    }

    /// A lattice case of `n` particles per axis, `steps` timed steps per
    /// repeat: `lattice` (`--steps`, `--repeats`) or `large` (one and one).
    fn lattice(
        cli: &Args,
        kind: Kind,
        (n, motion, d): (usize, Motion, usize),
        steps: usize,
        repeats: usize,
        exec: &Exec,
        reset: bool,
    ) -> Result<(Measurement, Work), String> {
        let scene = lattice_scene(n, motion, d, &cli.sets)?;
        let gas = IdealGas::new(scene.gamma)?;
        let mut particles = setup::build::<2>(&scene, None)?;
        if cli.field == Field::Wave {
            overlay_density(&mut particles, &gas);
        }
        measure(
            CaseSetup {
                kind,
                case: format!("lattice {n}²"),
                scene,
                particles,
                warmup: 1,
                steps: Steps::Count(steps),
                repeats,
                n_axis: Some(n),
                exec: exec.clone(),
            },
            reset,
        )
    }

    fn run(&self, cli: &Args, repeats: usize, exec: &Exec) -> Result<(Measurement, Work), String> {
        let reset = reset_peak_memory();
        match *self {
            Config::Sod(d) => {
                let scene = sod_scene(d, &cli.sets)?;
                let particles = setup::build::<1>(&scene, None)?;
                measure(
                    CaseSetup {
                        kind: Kind::Sod,
                        case: "sod 640 + 80".into(),
                        scene,
                        particles,
                        warmup: 0,
                        steps: Steps::ToEnd,
                        repeats,
                        n_axis: None,
                        exec: exec.clone(),
                    },
                    reset,
                )
            }
            Config::Lattice(n, motion, d) => {
                let case = (n, motion, d);
                Self::lattice(cli, Kind::Lattice, case, cli.steps, repeats, exec, reset)
            }
            Config::Large(n, d) => {
                let case = (n, Motion::Eulerian, d);
                Self::lattice(cli, Kind::Large, case, 1, 1, exec, reset)
            }
            Config::Blast => {
                let scene = blast_scene(cli.blast_generators, &cli.sets)?;
                let particles = setup::build::<2>(&scene, None)?;
                measure(
                    CaseSetup {
                        kind: Kind::Blast,
                        case: format!("blast BWP1 random, {} gen.", cli.blast_generators),
                        scene,
                        particles,
                        warmup: 0,
                        steps: Steps::Count(1),
                        repeats: 1,
                        n_axis: None,
                        exec: exec.clone(),
                    },
                    reset,
                )
            }
        }
    }
}

/// The configurations `cli` asks for, each with its thread counts.
fn plan(cli: &Args) -> Vec<(Config, Vec<usize>)> {
    let mut out = Vec::new();
    for kind in &cli.cases {
        match kind {
            Kind::Sod => {
                for &d in &cli.degree {
                    out.push((Config::Sod(d), cli.threads_list.clone()));
                }
            }
            Kind::Lattice => {
                let sizes: Vec<usize> = if cli.quick {
                    cli.sizes.iter().copied().filter(|&n| n <= 10_000).collect()
                } else {
                    cli.sizes.clone()
                };
                for &n in &sizes {
                    for &motion in &cli.motion {
                        for &d in &cli.degree {
                            out.push((
                                Config::Lattice(per_axis(n), motion, d),
                                cli.threads_list.clone(),
                            ));
                        }
                    }
                }
            }
            Kind::Blast => {
                if !cli.quick {
                    out.push((Config::Blast, vec![cli.threads_list[0]]));
                }
            }
            Kind::Large => {
                if !cli.quick {
                    for d in LARGE_DEGREES {
                        out.push((
                            Config::Large(per_axis(cli.large_size), d),
                            vec![cli.threads_list[0]],
                        ));
                    }
                }
            }
            // Run after the others, by `pysph::section`.
            Kind::Pysph => {}
        }
    }
    out
}

/// Runs the benchmark and writes `report.md` and `results.json` to the report
/// directory; the report also goes to stdout.
pub fn run(cli: &Args) -> Result<(), String> {
    let dir = cli.out.clone().unwrap_or_else(default_dir);
    if cli.cases.contains(&Kind::Pysph) && !cli.quick {
        pysph::check_sets(&cli.sets)?;
    }
    // Refuse an unwritable report directory before spending minutes measuring.
    std::fs::create_dir_all(&dir).map_err(|e| format!("--out {}: {e}", dir.display()))?;
    let load = load_average();
    let cores = std::thread::available_parallelism().ok().map(|n| n.get());
    let repeats = if cli.quick { 1 } else { cli.repeats };
    let start = Instant::now();
    let mut ms: Vec<Measurement> = Vec::new();
    for (config, threads) in plan(cli) {
        let label = config.label(cli);
        let mut base: Option<(f64, Work, [Option<f64>; 2])> = None;
        for &k in &threads {
            let exec = Exec::with_threads(k).map_err(|e| format!("--threads-list: {e}"))?;
            eprintln!("bench: {label}, {k} thread(s) …");
            // Inside the pool, so that the case's provenance reports its threads.
            let (mut x, work) = exec
                .install(|| config.run(cli, repeats, &exec))
                .map_err(|e| format!("{label}, {k} threads: {e}"))?;
            match base {
                None => base = Some((x.step_s_median, work, x.load_1min)),
                Some((t1, w1, l1)) => {
                    if w1 != work {
                        return Err(format!(
                            "{label}: work counters at {k} threads ({work:?}) differ from {} thread(s) ({w1:?}); results must not depend on the thread count",
                            threads[0]
                        ));
                    }
                    x.speedup = Some(t1 / x.step_s_median);
                    let loads = [l1[0], l1[1], x.load_1min[0], x.load_1min[1]];
                    x.speedup_meaningful = Some(speedup_meaningful(&loads, cores));
                }
            }
            eprintln!(
                "  {} µs CPU, {:.3} µs wall per particle-step; peak {} MiB",
                opt(x.cpu_us_per_particle_step, 3),
                x.wall_us_per_particle_step,
                opt(x.peak_mib, 0)
            );
            ms.push(x);
        }
    }
    let py = if cli.cases.contains(&Kind::Pysph) && !cli.quick {
        let work = std::env::temp_dir().join(format!("sphmood-bench-pysph-{}", std::process::id()));
        std::fs::create_dir_all(&work).map_err(|e| format!("{}: {e}", work.display()))?;
        let s = pysph::section(repeats, &cli.sets, &work);
        let _ = std::fs::remove_dir_all(&work);
        let s = s.map_err(|e| format!("pysph: {e}"))?;
        if let Some(why) = &s.skipped {
            eprintln!("bench: pysph skipped: {why}");
        }
        Some(s)
    } else {
        None
    };
    let prov = Provenance::collect(*cli.threads_list.iter().max().unwrap_or(&1));
    let total = start.elapsed().as_secs_f64();
    let load_end = load_average();
    let mut md = markdown(cli, &ms, &prov, load, load_end);
    if let Some(s) = &py {
        md.push_str(&pysph_markdown(s));
    }
    if cli.quick {
        let _ = writeln!(
            md,
            "\n`--quick`: lattice sizes ≤ 10⁴, one repeat, no blast case (peak memory at the paper's resolution not measured), no pysph case."
        );
    }
    let _ = writeln!(md, "\nTotal wall time: {total:.1} s.\n");
    md.push_str(&prov.to_markdown());
    print!("{md}");
    let rep = Report {
        cases: cli.cases.clone(),
        field: cli.field,
        sets: cli.sets.clone(),
        load_average: load,
        load_average_end: load_end,
        total_wall_s: total,
        measurements: ms,
        pysph: py,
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
            let exec = Exec::with_threads(k).unwrap();
            exec.install(|| {
                let scene = lattice_scene(12, Motion::Lagrangian, 3, &[]).unwrap();
                let gas = IdealGas::new(scene.gamma).unwrap();
                let mut particles = setup::build::<2>(&scene, None).unwrap();
                overlay_density(&mut particles, &gas);
                let c = CaseSetup {
                    kind: Kind::Lattice,
                    case: "lattice 12²".into(),
                    scene,
                    particles,
                    warmup: 1,
                    steps: Steps::Count(1),
                    repeats: 2,
                    n_axis: Some(12),
                    exec: exec.clone(),
                };
                measure(c, false)
            })
            .unwrap()
        };
        let (a, wa) = run(1);
        let (b, wb) = run(2);
        assert_eq!(wa, wb);
        assert_eq!(a.mood_passes_max, b.mood_passes_max);
        // 144 particles, every step three stages each with at least one flux per pair.
        assert!(a.work_per_step.flux > 0.0 && a.work_per_step.geometry > 0.0);
        assert!(a.mood_passes_mean >= 1.0);
        // CPU time and peak memory are read (Linux) and positive.
        assert!(a.cpu_us_per_particle_step.is_some_and(|x| x > 0.0));
        assert!(a.peak_mib.is_some_and(|x| x > 0.0));
        let share = a.phases;
        let sum = share.neighbours
            + share.geometry
            + share.mls_fits
            + share.flux
            + share.mood
            + share.rates
            + share.time_step;
        assert!((sum - 1.0).abs() < 1e-9, "phase shares sum to {sum}");
    }

    #[test]
    fn scheme_overrides_reach_every_case() {
        use crate::solver::mood::detectors::Detector;
        let smooth = r#"scheme.detectors=["pad","region","dmp","plateau","smooth"]"#;
        let c = Cli::try_parse_from(["bench", "--set", smooth, "--set", "scheme.cfl=0.2"]).unwrap();
        assert_eq!(c.args.sets.len(), 2);
        let sets = &c.args.sets;
        let lat = lattice_scene(8, Motion::Eulerian, 3, sets).unwrap();
        let sod = sod_scene(3, sets).unwrap();
        let blast = blast_scene(50, sets).unwrap();
        for sc in [&lat, &sod, &blast] {
            assert_eq!(sc.scheme.detectors.0.last(), Some(&Detector::Smooth));
            assert_eq!(sc.scheme.cfl, 0.2);
        }
        assert_eq!(sod.scheme.degree, 3);
        // Without --set the scenes keep their own chains.
        let lat0 = lattice_scene(8, Motion::Eulerian, 3, &[]).unwrap();
        assert!(!lat0.scheme.detectors.0.contains(&Detector::Smooth));
        // Only scheme keys, not the degree; a bad value is an error naming the field.
        for bad in [
            "particles.n=4",
            "scheme.degree=2",
            "scheme.=1",
            "cfl=0.2",
            "scheme.cfl",
        ] {
            assert!(
                Cli::try_parse_from(["bench", "--set", bad]).is_err(),
                "{bad}"
            );
        }
        let e = lattice_scene(8, Motion::Eulerian, 3, &["scheme.cfl=-1".into()]).unwrap_err();
        assert!(e.contains("cfl"), "{e}");
    }

    #[test]
    fn the_smooth_detector_releases_on_the_wave() {
        // The wave's smooth extrema: the chain with `smooth` releases DMP
        // failures the default chain keeps, and the counters say so.
        let smooth = vec![r#"scheme.detectors=["pad","region","dmp","plateau","smooth"]"#.into()];
        let run = |sets: &[String]| {
            let scene = lattice_scene(16, Motion::Eulerian, 3, sets).unwrap();
            let gas = IdealGas::new(scene.gamma).unwrap();
            let mut particles = setup::build::<2>(&scene, None).unwrap();
            overlay_density(&mut particles, &gas);
            let c = CaseSetup {
                kind: Kind::Lattice,
                case: "lattice 16²".into(),
                scene,
                particles,
                warmup: 1,
                steps: Steps::Count(1),
                repeats: 1,
                n_axis: Some(16),
                exec: Exec::sequential(),
            };
            measure(c, false).unwrap().0
        };
        let a = run(&[]);
        let b = run(&smooth);
        assert_eq!(a.detectors_per_step[4], 0.0);
        assert!(a.detectors_per_step[2] > 0.0, "the wave fails the DMP");
        assert!(b.detectors_per_step[4] > 0.0, "no smooth release");
        assert!(b.detectors_per_step[2] < a.detectors_per_step[2]);
    }

    #[test]
    fn a_speedup_under_load_is_not_meaningful() {
        assert!(speedup_meaningful(&[Some(1.2), Some(1.9)], Some(2)));
        assert!(!speedup_meaningful(&[Some(1.2), Some(2.5)], Some(2)));
        assert!(!speedup_meaningful(&[None, Some(0.5)], Some(2)));
        assert!(!speedup_meaningful(&[Some(0.5)], None));
    }

    #[test]
    fn cpu_time_advances_with_work() {
        let a = cpu_seconds().unwrap();
        let mut x = 0.0f64;
        for k in 0..20_000_000u64 {
            x += (k as f64).sqrt();
        }
        std::hint::black_box(x);
        let b = cpu_seconds().unwrap();
        assert!(b > a, "{a} -> {b}");
    }

    #[test]
    fn the_plan_follows_the_arguments() {
        let c = Cli::try_parse_from(["bench", "--quick"]).unwrap();
        let p = plan(&c.args);
        // quick: Sod at degrees 0, 1 and 3, the 10⁴ lattices (2 motions × 3
        // degrees), no blast and no large case.
        assert_eq!(p.len(), 3 + 6);
        assert!(
            p.iter().all(|(c, t)| {
                !matches!(c, Config::Blast | Config::Large(..)) && t == &vec![1, 2]
            })
        );
        // The large case: degrees 1 and 3 on the first thread count only.
        let c = Cli::try_parse_from([
            "bench",
            "--cases",
            "large",
            "--large-size",
            "40000",
            "--threads-list",
            "2,1",
        ])
        .unwrap();
        let p = plan(&c.args);
        assert_eq!(p.len(), 2);
        assert!(matches!(p[0], (Config::Large(200, 1), ref t) if t == &vec![2]));
        assert!(matches!(p[1], (Config::Large(200, 3), ref t) if t == &vec![2]));
        assert!(Cli::try_parse_from(["bench", "--large-size", "15"]).is_err());
        let c =
            Cli::try_parse_from(["bench", "--cases", "blast", "--threads-list", "2,1"]).unwrap();
        let p = plan(&c.args);
        assert_eq!(p.len(), 1);
        assert_eq!(p[0].1, vec![2]);
        assert!(Cli::try_parse_from(["bench", "--cases", "tube"]).is_err());
        assert!(Cli::try_parse_from(["bench", "--blast-generators", "2"]).is_err());
    }
}
