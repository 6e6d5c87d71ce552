//! Runs a scene: builds the scheme its `scheme.name` asks for from the scene's
//! settings, and drives it with the solver's one time loop
//! ([`crate::solver::time::integrate`]), with a progress bar and a residual log
//! when asked. The loop, the summary it returns and the failure rules are the
//! solver's; this module only connects a scene to them.

use crate::scene::setup::layout_box;
use crate::scene::{Scene, SchemeName};
use crate::solver::av_sph::AvSph;
use crate::solver::checkpoint::Record;
use crate::solver::exec::Exec;
use crate::solver::particles::{Motion, Particles};
use crate::solver::physics::IdealGas;
use crate::solver::sph_ale::scheme::{GhostState, SphAleMood};
use crate::solver::time::{Checkpointing, Outcome, Scheme, StepReport, integrate_with};
/// What a run returns, defined by the solver's time loop.
pub use crate::solver::time::{Drift, RunResult, RunSummary, SteadyInfo};
use std::io::{IsTerminal as _, Write as _};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicU64, AtomicUsize, Ordering};
use std::time::Duration;

/// Default wall time between checkpoints of a run, in seconds.
pub const DEFAULT_CHECKPOINT_S: f64 = 120.0;

/// Exit code of a run ended by SIGINT after writing its checkpoint (128 + 2).
pub const EXIT_SIGINT: i32 = 130;
/// Exit code of a run ended by SIGTERM after writing its checkpoint (128 + 15).
pub const EXIT_SIGTERM: i32 = 143;

/// Options of a run that are not part of the scene.
#[derive(Clone, Debug, Default)]
pub struct RunOptions {
    /// Draw a progress line on stderr (only when stderr is a terminal).
    pub progress: bool,
    /// Steady runs: write `step,t,dt,residual` of every step to this CSV file.
    pub residual_log: Option<std::path::PathBuf>,
    /// Text shown before the progress line (a study's loop puts `case k/N` here).
    pub prefix: String,
    /// Checkpoints of the run (none when absent; SIGINT/SIGTERM then end the
    /// process as they would without this program's handler).
    pub checkpoint: Option<CheckpointFile>,
    /// Where the scheme's loops run (the pool and parallel threshold; default
    /// sequential). Results do not depend on it.
    pub exec: Exec,
    /// Run the case with an external program instead of the built-in scheme
    /// (docs/external.md; the checkpoint and progress options do not apply).
    pub external: Option<ExternalRun>,
}

/// An external solver and the directory of the case's files.
#[derive(Clone, Debug)]
pub struct ExternalRun {
    /// The program.
    pub solver: std::sync::Arc<crate::harness::external::External>,
    /// Where `scene.json`, `initial.csv` and `out/` are written.
    pub dir: PathBuf,
}

/// The execution context of the studies' cases ([`study_exec`]): the pool the
/// binary owns, set once at its start; the studies' cases run on it.
static STUDY_EXEC: std::sync::OnceLock<Exec> = std::sync::OnceLock::new();

/// Sets the execution context of the studies' cases, once per process (the
/// binary's pool; later calls are ignored). Results do not depend on it.
pub fn set_study_exec(exec: Exec) {
    let _ = STUDY_EXEC.set(exec);
}

/// The execution context the studies' cases run in ([`set_study_exec`];
/// sequential when none was set).
pub fn study_exec() -> Exec {
    STUDY_EXEC.get().cloned().unwrap_or_default()
}

/// Where and how often a run writes its checkpoint, and under which key.
#[derive(Clone, Debug)]
pub struct CheckpointFile {
    /// The file (written to a temporary name beside it, then renamed).
    pub path: PathBuf,
    /// Fingerprint of the scene and code: a checkpoint written under another
    /// key is not continued (the run starts from the beginning and says why).
    pub key: String,
    /// Wall time between checkpoints (`None`: only on SIGINT/SIGTERM).
    pub every: Option<Duration>,
    /// Fail when there is no checkpoint to continue from (`study run --resume`).
    pub require: bool,
    /// Testing hook: stop as on an interrupt after this many steps, without
    /// ending the process (the run returns an error naming the checkpoint).
    pub stop_after: Option<u64>,
}

/// The process-wide checkpoint interval in seconds (`--checkpoint-every`; 0
/// switches timed checkpoints off), as `f64` bits; [`DEFAULT_CHECKPOINT_S`]
/// until set.
static CHECKPOINT_EVERY: AtomicU64 = AtomicU64::new(0);
static CHECKPOINT_EVERY_SET: AtomicBool = AtomicBool::new(false);

/// Sets the wall time between checkpoints for every later run of this
/// process (seconds, ≥ 0; 0: checkpoints only on SIGINT/SIGTERM).
pub fn set_checkpoint_interval(seconds: f64) -> Result<(), String> {
    if !(seconds.is_finite() && seconds >= 0.0) {
        return Err(format!(
            "--checkpoint-every: must be a number of seconds >= 0, got {seconds}"
        ));
    }
    CHECKPOINT_EVERY.store(seconds.to_bits(), Ordering::Relaxed);
    CHECKPOINT_EVERY_SET.store(true, Ordering::Relaxed);
    Ok(())
}

/// The wall time between checkpoints set by [`set_checkpoint_interval`]
/// (default [`DEFAULT_CHECKPOINT_S`]); `None` when switched off.
pub fn checkpoint_interval() -> Option<Duration> {
    let s = if CHECKPOINT_EVERY_SET.load(Ordering::Relaxed) {
        f64::from_bits(CHECKPOINT_EVERY.load(Ordering::Relaxed))
    } else {
        DEFAULT_CHECKPOINT_S
    };
    (s > 0.0).then(|| Duration::from_secs_f64(s))
}

impl CheckpointFile {
    /// A checkpoint at `path` under `key`, at the process's interval.
    pub fn new(path: PathBuf, key: String) -> Self {
        Self {
            path,
            key,
            every: checkpoint_interval(),
            require: false,
            stop_after: None,
        }
    }

    /// The checkpoint to continue from: `None` when there is none, or it was
    /// written under another key or is damaged (both said on stderr; the run
    /// then starts from the beginning and later overwrites it).
    pub fn load(&self) -> Result<Option<Record>, String> {
        // Temporary files of processes killed while writing a checkpoint here.
        if let Some(dir) = self.path.parent().filter(|d| !d.as_os_str().is_empty()) {
            crate::harness::store::remove_dead_temps(dir);
        }
        let shown = self.path.display();
        let bytes = match std::fs::read(&self.path) {
            Ok(b) => b,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
                if self.require {
                    return Err(format!("--resume: no checkpoint at {shown}"));
                }
                return Ok(None);
            }
            Err(e) => return Err(format!("checkpoint {shown}: {e}")),
        };
        let why = match Record::from_bytes(&bytes) {
            Ok(rec) => match rec.text("key") {
                Ok(k) if k == self.key => return Ok(Some(rec)),
                Ok(_) => "written for another scene or code".to_string(),
                Err(e) => e,
            },
            Err(e) => e,
        };
        if self.require {
            return Err(format!("--resume: checkpoint {shown} is not usable: {why}"));
        }
        eprintln!("  checkpoint {shown} not continued ({why}): starting from the beginning");
        Ok(None)
    }

    /// Writes `rec` under the key, atomically (a temporary file beside the
    /// checkpoint, synced, then renamed over it; the directory is created if
    /// needed).
    pub fn write(&self, mut rec: Record) -> Result<(), String> {
        rec.put_text("key", &self.key);
        write_atomic(&self.path, &rec.to_bytes())
    }

    /// Removes the checkpoint (when its run has finished); a missing file is fine.
    pub fn remove(&self) -> Result<(), String> {
        match std::fs::remove_file(&self.path) {
            Err(e) if e.kind() != std::io::ErrorKind::NotFound => {
                Err(format!("checkpoint {}: {e}", self.path.display()))
            }
            _ => Ok(()),
        }
    }
}

/// Writes `bytes` to `path` through a temporary file in the same directory
/// and a rename, so a reader sees the old file or the new one, never a part.
fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), String> {
    static COUNTER: AtomicU64 = AtomicU64::new(0);
    let err = |e: std::io::Error| format!("checkpoint {}: {e}", path.display());
    let name = path.file_name().map(|n| n.to_string_lossy().into_owned());
    let temp = path.with_file_name(format!(
        ".tmp-{}-{}-{}",
        std::process::id(),
        COUNTER.fetch_add(1, Ordering::Relaxed),
        name.unwrap_or_default()
    ));
    let result = (|| {
        if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir)?;
        }
        let mut f = std::fs::File::create(&temp)?;
        let (head, tail) = bytes.split_at(bytes.len() / 2);
        f.write_all(head)?;
        crate::harness::fault::hit(crate::harness::fault::Point::CheckpointWrite);
        f.write_all(tail)?;
        f.sync_all()?;
        std::fs::rename(&temp, path)
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&temp);
    }
    result.map_err(err)
}

/// Signal number of the first SIGINT/SIGTERM received during a run (0: none).
static SIGNAL: AtomicUsize = AtomicUsize::new(0);
/// Set with [`SIGNAL`]: the time loop's stop request.
static STOP: AtomicBool = AtomicBool::new(false);
/// True while no run with checkpoints is in progress: a signal then takes its
/// default action (the process ends as it would without a handler).
static IDLE: AtomicBool = AtomicBool::new(true);
/// Runs with checkpoints in progress.
static ACTIVE: AtomicUsize = AtomicUsize::new(0);

/// Installs (once per process) the SIGINT/SIGTERM handlers: outside a run
/// the default action; during a run the first signal asks the time loop to
/// stop at the end of the current step and a second one exits at once
/// (130/143) without a checkpoint.
fn install_signal_handlers() -> Result<(), String> {
    static DONE: std::sync::OnceLock<Result<(), String>> = std::sync::OnceLock::new();
    DONE.get_or_init(|| {
        use signal_hook::consts::{SIGINT, SIGTERM};
        use signal_hook::flag;
        for (sig, code) in [(SIGINT, EXIT_SIGINT), (SIGTERM, EXIT_SIGTERM)] {
            // The order matters: the shutdown sees STOP before this signal sets it.
            flag::register_conditional_shutdown(sig, code, &STOP)
                .and_then(|_| flag::register_conditional_default(sig, &IDLE))
                .and_then(|_| flag::register_usize(sig, &SIGNAL, sig as usize))
                .and_then(|_| flag::register(sig, &STOP))
                .map_err(|e| format!("cannot install the signal handlers: {e}"))?;
        }
        Ok(())
    })
    .clone()
}

/// Marks a run with checkpoints as in progress while it lives.
struct ActiveRun;

impl ActiveRun {
    fn start() -> Self {
        ACTIVE.fetch_add(1, Ordering::SeqCst);
        IDLE.store(false, Ordering::SeqCst);
        ActiveRun
    }
}

impl Drop for ActiveRun {
    fn drop(&mut self) {
        if ACTIVE.fetch_sub(1, Ordering::SeqCst) == 1 {
            IDLE.store(true, Ordering::SeqCst);
        }
    }
}

/// The command line of this process, for "to continue, run …".
fn command_line() -> String {
    std::env::args()
        .map(|a| {
            if a.is_empty() || a.contains(|c: char| c.is_whitespace() || "'\"$\\`".contains(c)) {
                format!("'{}'", a.replace('\'', "'\\''"))
            } else {
                a
            }
        })
        .collect::<Vec<_>>()
        .join(" ")
}

/// What a run's progress line measures: the fraction done, in `[0, 1]`.
///
/// Unsteady runs: `t / t_end`. Steady runs: how far the residual has come
/// down on a log scale, `log(r₁ / r) / log(r₁ / r*)`, with `r₁` the first
/// step's residual, `r` the smallest so far and `r*` the target (`tol · r₁`
/// for a relative rule, `tol` for an absolute one).
#[derive(Clone, Debug, PartialEq)]
pub struct Progress {
    t_end: f64,
    /// Steady runs: `(tol, relative)`.
    steady: Option<(f64, bool)>,
    first: Option<f64>,
    best: f64,
}

impl Progress {
    /// The measure for a run to `t_end` (with the steady rule `tol`,
    /// `relative` if any).
    pub fn new(t_end: f64, steady: Option<(f64, bool)>) -> Self {
        Self {
            t_end,
            steady,
            first: None,
            best: f64::INFINITY,
        }
    }

    /// Takes a step's report; returns the fraction done.
    pub fn update(&mut self, r: &StepReport) -> f64 {
        let Some((tol, relative)) = self.steady else {
            return (r.t.min(r.t_end) / self.t_end).clamp(0.0, 1.0);
        };
        let Some(res) = r.residual.filter(|x| x.is_finite() && *x > 0.0) else {
            return 0.0;
        };
        let first = *self.first.get_or_insert(res);
        self.best = self.best.min(res);
        let target = if relative { tol * first } else { tol };
        if first <= target {
            return 1.0;
        }
        ((first / self.best).log10() / (first / target).log10()).clamp(0.0, 1.0)
    }

    /// Steady runs: the smallest residual so far and the target.
    pub fn residuals(&self) -> Option<(f64, f64)> {
        let (tol, relative) = self.steady?;
        let first = self.first?;
        Some((self.best, if relative { tol * first } else { tol }))
    }
}

/// A progress line on stderr for a run named `name`, if the options ask for
/// one and stderr is a terminal (otherwise nothing is drawn: no bar, no
/// carriage returns in a log). Position in 1/1000 of the measure of
/// [`Progress`]; elapsed time and an ETA for the run.
pub fn progress_bar(opts: &RunOptions, name: &str) -> Option<indicatif::ProgressBar> {
    (opts.progress && std::io::stderr().is_terminal()).then(|| {
        let b = indicatif::ProgressBar::new(1000);
        b.set_style(
            indicatif::ProgressStyle::with_template(
                "{prefix}{msg} {percent:>3}% [{wide_bar}] {elapsed_precise} ETA {eta_precise}",
            )
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar())
            .progress_chars("=> "),
        );
        if !opts.prefix.is_empty() {
            b.set_prefix(format!("{} ", opts.prefix));
        }
        b.set_message(name.to_string());
        b
    })
}

/// Runs the scene's scheme (SPH-ALE / SPH-MOOD-MLS, or AV-SPH) from `initial`.
pub fn run<const D: usize>(
    scene: &Scene,
    initial: Particles<D>,
    opts: &RunOptions,
) -> Result<RunResult<D>, String> {
    run_with_ghosts(scene, initial, opts, None)
}

/// As [`run`], with the fixed (ghost) particles of an SPH-ALE run set to
/// `ghost(r_i, t)` at each stage's time (an unsteady exact boundary state).
pub fn run_with_ghosts<const D: usize>(
    scene: &Scene,
    initial: Particles<D>,
    opts: &RunOptions,
    ghost: Option<GhostState<D>>,
) -> Result<RunResult<D>, String> {
    if scene.dimension != D {
        return Err(format!(
            "dimension: scene has {} but the particles are {D}D",
            scene.dimension
        ));
    }
    match scene.scheme.name {
        SchemeName::SphAle => {
            let gas = IdealGas::new(scene.gamma)?;
            let mut scheme = SphAleMood::<D>::new(gas, scene.scheme.clone(), scene.motion)?
                .with_exec(opts.exec.clone());
            if let Some(g) = ghost {
                scheme = scheme.with_ghost_state(g);
            }
            drive(&mut scheme, initial, &gas, scene, opts)
        }
        SchemeName::AvSph => {
            if ghost.is_some() {
                return Err(
                    "boundary: av-sph has no ghost layer that follows an unsteady exact solution"
                        .into(),
                );
            }
            if scene.motion != Motion::Lagrangian {
                return Err(
                    "motion: av-sph moves particles with the fluid; only `lagrangian` is supported"
                        .into(),
                );
            }
            if scene.time.steady.is_some() {
                return Err(
                    "time.steady: av-sph runs are transient only (no steady-state rule)".into(),
                );
            }
            let gas = IdealGas::new(scene.gamma).map_err(|e| format!("gamma: {e}"))?;
            let mirror = scene.scheme.av.edge == crate::solver::settings::AvEdge::Mirror
                && !initial.fixed.iter().any(|f| *f);
            let walls = if mirror {
                Some(layout_box::<D>(scene)?)
            } else {
                None
            };
            let (mut scheme, y) =
                AvSph::<D>::new(gas, &scene.scheme, walls, &initial, opts.exec.clone())?;
            drive(&mut scheme, y, &gas, scene, opts)
        }
    }
}

/// Opens the residual log: a new file, or (a continued run) the old one cut
/// back to the rows of steps up to `steps`, to be appended to.
fn open_residual_log(path: &Path, steps: Option<u64>) -> std::io::Result<std::fs::File> {
    let kept = match steps {
        Some(n) => std::fs::read_to_string(path).ok().map(|text| {
            let mut keep = String::new();
            for (k, line) in text.lines().enumerate() {
                let step = line.split(',').next().and_then(|s| s.parse::<u64>().ok());
                if k == 0 || step.is_some_and(|s| s <= n) {
                    keep.push_str(line);
                    keep.push('\n');
                }
            }
            keep
        }),
        None => None,
    };
    let mut f = std::fs::File::create(path)?;
    match kept {
        Some(text) => f.write_all(text.as_bytes())?,
        None => writeln!(f, "step,t,dt,residual")?,
    }
    Ok(f)
}

/// The time loop with the options' progress line, residual log and checkpoints.
fn drive<const D: usize, S: Scheme<D>>(
    scheme: &mut S,
    y: S::State,
    gas: &IdealGas,
    scene: &Scene,
    opts: &RunOptions,
) -> Result<RunResult<D>, String> {
    let resume = match &opts.checkpoint {
        Some(c) => c.load()?,
        None => None,
    };
    let resumed_at = match &resume {
        Some(rec) => Some(
            rec.u64("loop.step")
                .and_then(|n| Ok((n, rec.f64("loop.t")?)))?,
        ),
        None => None,
    };
    if let (Some(c), Some((n, t))) = (&opts.checkpoint, resumed_at) {
        eprintln!(
            "  {}: continuing from the checkpoint of step {n} (t = {t:.6e}) in {}",
            scene.name,
            c.path.display()
        );
    }
    let log_err =
        |path: &std::path::Path, e: std::io::Error| format!("residual log {}: {e}", path.display());
    let mut log = match &opts.residual_log {
        Some(path) => {
            if scene.time.steady.is_none() {
                return Err(format!(
                    "residual log {}: scene `{}` has no `time.steady` rule (the log records the steady-state residual)",
                    path.display(),
                    scene.name
                ));
            }
            let f = open_residual_log(path, resumed_at.map(|r| r.0))
                .map(std::io::BufWriter::new)
                .map_err(|e| log_err(path, e))?;
            Some((f, path.clone()))
        }
        None => None,
    };
    let bar = progress_bar(opts, &scene.name);
    let mut measure = Progress::new(
        scene.time.t_end,
        scene.time.steady.as_ref().map(|s| (s.tol, s.relative)),
    );
    let mut observe = |r: &StepReport| -> Result<(), String> {
        if let (Some((f, path)), Some(res)) = (log.as_mut(), r.residual) {
            writeln!(f, "{},{:.17e},{:.17e},{:.17e}", r.step, r.t, r.dt, res)
                .map_err(|e| log_err(path, e))?;
        }
        let done = measure.update(r);
        if let Some(b) = &bar {
            b.set_position((1000.0 * done) as u64);
            let detail = match measure.residuals() {
                Some((best, target)) => format!("residual {best:.2e} -> {target:.1e}"),
                None => format!("t {:.4} / {}", r.t.min(r.t_end), r.t_end),
            };
            b.set_message(format!("{}  step {}  {detail}", scene.name, r.step));
        }
        Ok(())
    };
    let result = match &opts.checkpoint {
        None => {
            let mut none = |_: Record| Ok(());
            integrate_with(
                scheme,
                y,
                gas,
                &scene.time,
                &mut observe,
                Checkpointing::off(&mut none),
            )
        }
        Some(c) => {
            install_signal_handlers()?;
            let _active = ActiveRun::start();
            let mut write = |rec: Record| c.write(rec);
            integrate_with(
                scheme,
                y,
                gas,
                &scene.time,
                &mut observe,
                Checkpointing {
                    resume: resume.as_ref(),
                    every: c.every,
                    stop: Some(&STOP),
                    stop_after: c.stop_after,
                    write: &mut write,
                },
            )
        }
    };
    if let Some(b) = bar {
        b.finish_and_clear();
    }
    if let Some((mut f, path)) = log {
        f.flush().map_err(|e| log_err(&path, e))?;
    }
    match result? {
        Outcome::Finished(r) => Ok(*r),
        Outcome::Stopped { step, t } => {
            let path = opts
                .checkpoint
                .as_ref()
                .map(|c| c.path.display().to_string())
                .unwrap_or_default();
            let signal = SIGNAL.load(Ordering::SeqCst) as i32;
            if signal == 0 {
                return Err(format!(
                    "{}: stopped after step {step} (t = {t:.6e}) as asked; checkpoint {path}",
                    scene.name
                ));
            }
            let (name, code) = if signal == signal_hook::consts::SIGTERM {
                ("SIGTERM", EXIT_SIGTERM)
            } else {
                ("SIGINT", EXIT_SIGINT)
            };
            eprintln!(
                "{name}: {} stopped at step {step}, t = {t:.6e}; checkpoint written to {path}; to continue, run: {}",
                scene.name,
                command_line()
            );
            std::process::exit(code);
        }
    }
}

#[cfg(test)]
mod tests {
    //! AV-SPH as the runner builds it from a scene.
    use super::*;
    use serde_json::json;

    fn scene(edit: impl FnOnce(&mut serde_json::Value)) -> Scene {
        let mut v = json!({
            "name": "t", "dimension": 1,
            "particles": {"layout": "lattice", "min": [0.0], "max": [1.0], "n": 20},
            "initial": {"type": "uniform", "state": [1.0, 0.0, 1.0]},
            "scheme": {"name": "av-sph"},
            "time": {"t_end": 0.1}
        });
        edit(&mut v);
        Scene::from_value(v).unwrap()
    }

    fn report(step: u64, t: f64, residual: Option<f64>) -> StepReport {
        StepReport {
            step,
            t,
            dt: 0.1,
            t_end: 2.0,
            residual,
        }
    }

    #[test]
    fn progress_follows_time_or_the_log_of_the_residual() {
        let mut p = Progress::new(2.0, None);
        assert_eq!(p.update(&report(1, 0.5, None)), 0.25);
        assert_eq!(p.update(&report(9, 2.0000001, None)), 1.0);
        assert_eq!(p.residuals(), None);
        // Relative rule 1e-4: from r1 = 1e-2 to 1e-6; 1e-4 is halfway on a
        // log scale; a residual that rises again does not move the bar back.
        let mut p = Progress::new(100.0, Some((1e-4, true)));
        assert_eq!(p.update(&report(1, 0.1, Some(1e-2))), 0.0);
        assert!((p.update(&report(2, 0.2, Some(1e-4))) - 0.5).abs() < 1e-12);
        assert!((p.update(&report(3, 0.3, Some(1e-3))) - 0.5).abs() < 1e-12);
        let (best, target) = p.residuals().unwrap();
        assert_eq!(best, 1e-4);
        assert!((target - 1e-6).abs() < 1e-20);
        assert_eq!(p.update(&report(4, 0.4, Some(1e-7))), 1.0);
        // Absolute rule 1e-3 from 1e-1: 1e-2 is halfway.
        let mut p = Progress::new(100.0, Some((1e-3, false)));
        p.update(&report(1, 0.1, Some(1e-1)));
        assert!((p.update(&report(2, 0.2, Some(1e-2))) - 0.5).abs() < 1e-12);
        // Already below the target at the first step: done.
        let mut p = Progress::new(100.0, Some((1e-3, false)));
        assert_eq!(p.update(&report(1, 0.1, Some(1e-4))), 1.0);
    }

    #[test]
    fn unsupported_settings_are_errors_naming_the_field() {
        let cases: Vec<(Scene, &str)> = vec![
            (scene(|v| v["motion"] = json!("eulerian")), "motion:"),
            (
                scene(|v| v["time"]["steady"] = json!({"tol": 1e-6})),
                "time.steady:",
            ),
        ];
        for (s, field) in cases {
            let p = crate::scene::setup::build::<1>(&s, None).unwrap();
            let err = run(&s, p, &RunOptions::default()).unwrap_err();
            assert!(err.starts_with(field), "{err}");
        }
        let s = scene(|_| {});
        let mut p = crate::scene::setup::build::<1>(&s, None).unwrap();
        p.q[3].energy = 0.0;
        let err = run(&s, p, &RunOptions::default()).unwrap_err();
        assert!(err.starts_with("initial particle 3:"), "{err}");
        let p = crate::scene::setup::build::<1>(&s, None).unwrap();
        let mut s2 = s.clone();
        s2.scheme.cfl = 0.0;
        assert!(
            run(&s2, p.clone(), &RunOptions::default())
                .unwrap_err()
                .starts_with("scheme.cfl:")
        );
        s2 = s.clone();
        s2.scheme.av.alpha = -1.0;
        assert!(
            run(&s2, p, &RunOptions::default())
                .unwrap_err()
                .starts_with("scheme.av.alpha:")
        );
    }

    #[test]
    fn scene_fixed_particles_are_held_and_replace_the_walls() {
        // A 1D lattice at rest whose five end particles on each side are fixed: no
        // walls are added, the fixed particles come back unchanged and act as the
        // boundary (σ = 2 lattice sums are exact, so the gas stays at rest).
        let mut s = scene(|v| v["particles"]["n"] = json!(64));
        s.time.max_steps = 10;
        let mut p = crate::scene::setup::build::<1>(&s, None).unwrap();
        for i in (0..5).chain(59..64) {
            p.fixed[i] = true;
        }
        let r = run(&s, p.clone(), &RunOptions::default()).unwrap();
        assert!(r.summary.failure.is_none(), "{:?}", r.summary.failure);
        assert_eq!((r.summary.particles, r.summary.ghosts), (54, 10));
        for i in 0..64 {
            if p.fixed[i] {
                assert_eq!(
                    (r.particles.pos[i], r.particles.vol[i], r.particles.q[i]),
                    (p.pos[i], p.vol[i], p.q[i])
                );
            } else {
                assert!(
                    r.particles.q[i].mom.norm() < 1e-14 * r.particles.q[i].rho,
                    "particle {i}"
                );
            }
        }
    }

    #[test]
    fn mirror_needs_a_box_layout() {
        let s = Scene::from_value(json!({
            "name": "d", "dimension": 2,
            "particles": {"layout": "disk", "radius": 1.0, "generators": 200, "set": "polar"},
            "initial": {"type": "uniform", "state": [1.0, 0.0, 0.0, 1.0]},
            "scheme": {"name": "av-sph"},
            "time": {"t_end": 0.1}
        }))
        .unwrap();
        let err = layout_box::<2>(&s).unwrap_err();
        assert!(
            err.starts_with("scheme.av.edge:") && err.contains("disk"),
            "{err}"
        );
    }
}
