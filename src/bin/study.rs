//! The study runner: `study run SCENE --out DIR [--set KEY=VALUE ...]` runs one
//! scene; `study sod`, `study ringleb`, … run a study and write its report under
//! `reports/`; `study compare A B` compares two reports case by case.
//!
//! Exit codes (docs/scenes.md, docs/studies.md):
//!
//! | code | meaning |
//! |---|---|
//! | 0 | finished: `run` reached `t_end` (or its steady state); a study completed (and `ringleb --gate` / `vortex --gate` passed; `compare` found every error within its tolerance); `--list-cases`, `--case`, `--shard`, `--slurm` did their part |
//! | 1 | failed: `run` stopped on an inadmissible state or a stall guard (`time.dt_floor`, `volume_floor`, `order_check`); `ringleb --gate` / `vortex --gate` found a failed gate; `compare` found an error that differs or a case on one side only; `--report` found cases missing from the store |
//! | 2 | error: a bad command line (clap's usage errors use 2 too; an unknown `--case` id, a bad `--shard`), scene, override or study file, or an I/O error; nothing was computed, or the outputs could not be written |
//! | 3 | `run` stopped at a cap before finishing: `time.max_steps` before `t_end`, or a steady run's step or time cap before its steady state |
//! | 130 | interrupted by SIGINT (Ctrl-C) during a run: the checkpoint of the current step was written and the line printed says how to continue (a second SIGINT exits at once without it) |
//! | 143 | the same for SIGTERM |
//!
//! A run writes a checkpoint every `--checkpoint-every` seconds of wall time
//! (default 120; 0: only on SIGINT/SIGTERM): `study run` into `--out`
//! (`checkpoint.bin`), a study beside the case in its case store. Rerunning
//! the same command continues from it, bitwise; it is removed when the run ends.

use clap::{CommandFactory, FromArgMatches, Parser, Subcommand};
use sphmood::harness::run::{CheckpointFile, RunOptions};
use sphmood::solver::exec::Exec;
use sphmood::{harness, studies};
use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::Arc;

#[derive(Parser)]
#[command(
    name = "study",
    about = "sphmood studies: SPH-MOOD-MLS verification and convergence"
)]
struct Cli {
    /// Worker threads (default: all cores; `sod`, `ringleb`, `vortex` and
    /// `extremes` without --jobs: 1, with one case per core). Results do not
    /// depend on it.
    #[arg(long, global = true)]
    threads: Option<usize>,
    /// Seconds of wall time between checkpoints of a run (default 120; 0: only
    /// on SIGINT/SIGTERM). A rerun continues from the checkpoint, bitwise.
    #[arg(long, global = true, value_name = "SECONDS")]
    checkpoint_every: Option<f64>,
    #[command(subcommand)]
    cmd: Cmd,
}

#[derive(Subcommand)]
enum Cmd {
    /// Run one scene and write particles.csv and summary.json to --out.
    Run {
        /// A scene file, or the name of one in studies/scenes/ (the names are
        /// listed by --help, from that directory).
        scene: String,
        /// Output directory.
        #[arg(long)]
        out: PathBuf,
        /// Override a scene field by its dotted path, e.g. --set particles.n=400 --set scheme.degree=3.
        #[arg(long = "set", value_name = "KEY=VALUE")]
        sets: Vec<String>,
        /// Steady scenes: write the residual of every step (step,t,dt,residual) to this CSV file.
        #[arg(long, value_name = "FILE")]
        residual_log: Option<PathBuf>,
        /// Continue from the checkpoint in --out, and fail if there is none for
        /// this scene and code (without it, a usable checkpoint is continued too).
        #[arg(long)]
        resume: bool,
        /// Testing: stop as on an interrupt after this many steps (checkpoint
        /// written, exit 2).
        #[arg(long, hide = true, value_name = "N")]
        stop_after_steps: Option<u64>,
        /// An external solver instead of the built-in scheme (docs/external.md).
        #[command(flatten)]
        external: harness::external::ExternalArgs,
    },
    /// Sod shock tubes T1 and T2 (paper Figs. 6-8): reports/sod/.
    Sod(studies::sod::Args),
    /// Ringleb convergence study (paper Table 1, Fig. 5): reports/ringleb/.
    Ringleb(studies::ringleb::Args),
    /// Isentropic vortex, Eulerian (advected) and Lagrangian (at rest): reports/vortex/.
    Vortex(studies::vortex::Args),
    /// Cylindrical blast waves BWP1, BWP2 (paper Figs. 9-13): reports/blast/ (reports/blast-gN/ with --particles N).
    Blast(studies::blast::Args),
    /// Strong shocks, near-vacuum, disorder and a CFL sweep: reports/extremes/.
    Extremes(studies::extremes::Args),
    /// Error against wall time and cost, per degree and cascade: reports/work-precision/.
    #[command(name = "work-precision")]
    WorkPrecision(studies::work_precision::Args),
    /// CPU per particle-step on the Sod tube, 2D lattices and BWP1 (peak memory), 1 vs 2 threads, with machine-independent work: reports/bench/.
    /// Not a sweep of cases: it has no --list-cases, --case, --shard, --report, --jobs, --store
    /// or --slurm (its timings need the machine to itself).
    Bench(studies::bench::Args),
    /// Compare two report directories case by case (their results.json): error and
    /// wall-time ratios and a figure in --out (default target/compare/<study>); exit 1
    /// when an error differs by more than --tolerance or a case is missing on one side.
    Compare(harness::compare::Args),
}

/// The named scenes: the `.json` files of `studies/scenes/`, sorted.
fn scene_names() -> Vec<String> {
    let mut names: Vec<String> = std::fs::read_dir(sphmood::scene::scenes_dir())
        .map(|d| {
            d.filter_map(|e| e.ok())
                .map(|e| e.path())
                .filter(|p| p.extension().is_some_and(|x| x == "json"))
                .filter_map(|p| p.file_stem().map(|s| s.to_string_lossy().into_owned()))
                .collect()
        })
        .unwrap_or_default();
    names.sort();
    names
}

fn main() -> ExitCode {
    // `study run --help` lists the scenes found in studies/scenes/ now, not a
    // list written into the source.
    let help = format!(
        "A scene file, or the name of one in studies/scenes/: {}",
        scene_names().join(", ")
    );
    let command = Cli::command().mut_subcommand("run", |c| c.mut_arg("scene", |a| a.help(help)));
    let cli = Cli::from_arg_matches(&command.get_matches()).unwrap_or_else(|e| e.exit());
    // A study sweeping its cases with neither --jobs nor --threads: one case per
    // core, each on one thread (the fastest split measured; docs/studies.md).
    let threads = match sweep_of(&cli.cmd) {
        Some(s) if cli.threads.is_none() && s.jobs.is_none() && s.case.is_none() => {
            let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
            harness::sweep::set_default_jobs(cores);
            Some(1)
        }
        _ => cli.threads,
    };
    let exec = match pool(threads) {
        Ok(exec) => exec,
        Err(e) => {
            eprintln!("error: --threads: {e}");
            return ExitCode::from(EXIT_ERROR);
        }
    };
    if let Some(s) = cli.checkpoint_every {
        if let Err(e) = harness::run::set_checkpoint_interval(s) {
            eprintln!("error: {e}");
            return ExitCode::from(EXIT_ERROR);
        }
    }
    harness::run::set_study_exec(exec.clone());
    // The whole command inside the pool: its loops and the provenance's
    // thread count are the pool's.
    let result = exec.install(|| run_command(cli.cmd, &exec));
    match result {
        Ok(true) => ExitCode::from(EXIT_FINISHED),
        Ok(false) => ExitCode::from(EXIT_FAILED),
        Err(Stop::Capped) => ExitCode::from(EXIT_CAPPED),
        Err(Stop::Error(e)) => {
            eprintln!("error: {e}");
            ExitCode::from(EXIT_ERROR)
        }
    }
}

/// The sweep options of a study that computes its cases one per core by
/// default: the sweeps of many small and middle-sized cases (`sod`,
/// `ringleb`, `vortex`, `extremes`). Not `blast` (a few large cases, the
/// longest more than half the total: threads within a case), `work-precision`
/// (it times its runs one at a time), `run`, `compare`, `bench`.
fn sweep_of(cmd: &Cmd) -> Option<&harness::sweep::SweepArgs> {
    match cmd {
        Cmd::Sod(a) => Some(&a.sweep),
        Cmd::Ringleb(a) => Some(&a.common.sweep),
        Cmd::Vortex(a) => Some(&a.common.sweep),
        Cmd::Extremes(a) => Some(&a.sweep),
        _ => None,
    }
}

/// The pool of the process: `threads` threads (default: rayon's, all cores
/// or `RAYON_NUM_THREADS`), with the main thread's stack size.
fn pool(threads: Option<usize>) -> Result<Exec, String> {
    if threads == Some(0) {
        return Err("must be >= 1, got 0".into());
    }
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads.unwrap_or(0))
        .stack_size(8 << 20)
        .build()
        .map_err(|e| e.to_string())?;
    Ok(Exec::on(Arc::new(pool)))
}

/// Runs one command of the binary with the loops in `exec`.
fn run_command(cmd: Cmd, exec: &Exec) -> Result<bool, Stop> {
    match cmd {
        Cmd::Run {
            scene,
            out,
            sets,
            residual_log,
            resume,
            stop_after_steps,
            external,
        } => {
            if external.external.is_some()
                && (resume || stop_after_steps.is_some() || residual_log.is_some())
            {
                return Err(Stop::Error(
                    "--external: --resume, --stop-after-steps and --residual-log are options of the built-in scheme's run; not with --external".into(),
                ));
            }
            let opts = RunOptions {
                progress: true,
                residual_log,
                exec: exec.clone(),
                ..Default::default()
            };
            match external.solver()? {
                Some(x) => run_external(&scene, &out, &sets, x, opts),
                None => run_one(&scene, &out, &sets, resume, stop_after_steps, opts),
            }
        }
        Cmd::Sod(args) => studies::sod::run(&args).map_err(Stop::from),
        Cmd::Ringleb(args) if args.disorder => {
            studies::ringleb_disorder::run(&args).map_err(Stop::from)
        }
        Cmd::Ringleb(args) => studies::ringleb::run(&args).map_err(Stop::from),
        Cmd::Vortex(args) => studies::vortex::run(&args).map_err(Stop::from),
        Cmd::Blast(args) => studies::blast::run(&args).map_err(Stop::from),
        Cmd::Extremes(args) => studies::extremes::run(&args).map_err(Stop::from),
        Cmd::WorkPrecision(args) => studies::work_precision::run(&args).map_err(Stop::from),
        Cmd::Compare(args) => harness::compare::run(&args).map_err(Stop::from),
        Cmd::Bench(args) => studies::bench::run(&args)
            .map(|()| true)
            .map_err(Stop::from),
    }
}

/// File name of a `study run` checkpoint in its output directory.
const CHECKPOINT: &str = "checkpoint.bin";

/// Exit code of a finished run or study.
const EXIT_FINISHED: u8 = 0;
/// Exit code of a run stopped on an inadmissible state, or a failed gate.
const EXIT_FAILED: u8 = 1;
/// Exit code of a bad command line, scene, override or study file, or an I/O
/// error; the same as clap's for a usage error.
const EXIT_ERROR: u8 = 2;
/// Exit code of a run stopped at its step (or steady time) cap before finishing.
const EXIT_CAPPED: u8 = 3;

/// Why a command did not end with a verdict (finished or failed).
enum Stop {
    /// The run stopped at a cap before finishing (its outputs are written).
    Capped,
    /// An error: nothing computed, or the outputs not written.
    Error(String),
}

impl From<String> for Stop {
    fn from(e: String) -> Self {
        Stop::Error(e)
    }
}

/// `study run`: `Ok(true)` finished, `Ok(false)` stopped on an inadmissible
/// state, `Err(Stop::Capped)` stopped at a cap (outputs written in all three).
fn run_one(
    scene: &str,
    out: &std::path::Path,
    sets: &[String],
    resume: bool,
    stop_after_steps: Option<u64>,
    opts: RunOptions,
) -> Result<bool, Stop> {
    let scene = harness::named_scene(scene, sets)?;
    let checkpoint = CheckpointFile {
        require: resume,
        stop_after: stop_after_steps,
        ..CheckpointFile::new(out.join(CHECKPOINT), harness::run_fingerprint(&scene)?)
    };
    let opts = RunOptions {
        checkpoint: Some(checkpoint.clone()),
        ..opts
    };
    let case = harness::run_case(&scene, &opts)?;
    let files = harness::write_run_dir(out, &scene, &case)?;
    checkpoint.remove()?;
    verdict(&scene, &case, &files)
}

/// `study run --external`: the scene's files in `<out>/external/`, the
/// program run on them, its particles measured and written as a run of the
/// built-in scheme would be (docs/external.md); a scene an external solver
/// cannot be given is refused (exit 2).
fn run_external(
    scene: &str,
    out: &std::path::Path,
    sets: &[String],
    x: Arc<harness::external::External>,
    opts: RunOptions,
) -> Result<bool, Stop> {
    let scene = harness::named_scene(scene, sets)?;
    if let Some(why) = harness::external::refusal(&scene)? {
        return Err(Stop::Error(why));
    }
    let opts = RunOptions {
        external: Some(harness::run::ExternalRun {
            solver: x,
            dir: out.join("external"),
        }),
        ..opts
    };
    let case = harness::run_case(&scene, &opts)?;
    let files = harness::write_run_dir(out, &scene, &case)?;
    verdict(&scene, &case, &files)
}

/// What `study run` prints of a finished run, and its verdict (`Ok(true)`
/// finished, `Ok(false)` failed, `Err(Stop::Capped)` at a cap).
fn verdict(
    scene: &sphmood::scene::Scene,
    case: &harness::CaseOutput,
    files: &[PathBuf],
) -> Result<bool, Stop> {
    let s = &case.summary;
    eprintln!(
        "{}: {} particles, {} steps to t = {:.6}, {:.2} s wall, {} neighbour evaluations",
        scene.name, s.particles, s.steps, s.t_final, s.wall_s, s.neighbour_evaluations
    );
    for (k, n) in &case.errors {
        eprintln!(
            "  {k:8} L1 {:.4e}  L2 {:.4e}  Linf {:.4e}",
            n.l1, n.l2, n.linf
        );
    }
    for f in files {
        eprintln!("  wrote {}", f.display());
    }
    if let Some(f) = &s.failure {
        eprintln!("run failed: {f}");
        return Ok(false);
    }
    if s.hit_step_cap {
        eprintln!(
            "run stopped at the step cap (time.max_steps = {}) before t_end = {}",
            scene.time.max_steps, scene.time.t_end
        );
        return Err(Stop::Capped);
    }
    if s.steady.is_some_and(|st| !st.converged) {
        eprintln!("steady state not reached: the step or time cap stopped the run first");
        return Err(Stop::Capped);
    }
    Ok(true)
}
