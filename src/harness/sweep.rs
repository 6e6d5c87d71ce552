//! Cases as units of work, shared by every study (ringleb, sod, blast, extremes,
//! work-precision; docs/studies.md, docs/cluster.md).
//!
//! A study *plans* its cases ([`Planned`]: a stable id, the scene as it will run,
//! a cost estimate from [`crate::harness::cost`]) and hands them to [`drive`], which
//! does what the command line asks: list them (`--list-cases`), run one
//! (`--case ID`) or a cost-balanced share (`--shard I/N`) into the case store and
//! stop, write a Slurm job array (`--slurm`), or give the study every case's
//! result to report on — computed where missing (the default, `--jobs N` cases at
//! a time), or only what the store holds (`--report`).
//!
//! Case ids are `<slug>-<8 hex digits>`: a readable slug (e.g. `ringleb-d1-n32`)
//! and the first 32 bits of the FNV-1a fingerprint ([`crate::harness::store::fingerprint`])
//! of the scene as run (description left out), whether the final particles are
//! kept, and any extra settings of the study (work-precision: the repeats). They
//! depend on what the case is, not on its position in the sweep or on the code
//! version (a stored case of another solver is found under the same id and
//! recomputed, with the reason).

use crate::harness::StoredCase;
use crate::harness::cost;
use crate::harness::external::External;
use crate::harness::store::CaseStore;
use crate::scene::Scene;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};

/// Cases computed at the same time when `--jobs` is not given ([`SweepArgs::jobs`]).
static DEFAULT_JOBS: AtomicUsize = AtomicUsize::new(1);

/// Sets the number of cases a sweep computes at the same time when `--jobs`
/// is not given (the binary: one per core when it also runs each case on one
/// thread). Results do not depend on it.
pub fn set_default_jobs(n: usize) {
    DEFAULT_JOBS.store(n.max(1), Ordering::Relaxed);
}

/// The environment variable that moves the root of the case stores.
pub const STORE_ENV: &str = "SPHMOOD_STORE";

/// `I/N`: the I-th (0-based) of N shares.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Shard {
    /// Which share, `0 ≤ index < count`.
    pub index: usize,
    /// How many shares, `≥ 1`.
    pub count: usize,
}

/// Parses `I/N` with `N ≥ 1` and `I < N`.
pub fn parse_shard(s: &str) -> Result<Shard, String> {
    let (i, n) = s
        .split_once('/')
        .ok_or_else(|| format!("expected I/N (e.g. 0/4), got `{s}`"))?;
    let index: usize = i
        .trim()
        .parse()
        .map_err(|e| format!("I in I/N: `{i}`: {e}"))?;
    let count: usize = n
        .trim()
        .parse()
        .map_err(|e| format!("N in I/N: `{n}`: {e}"))?;
    if count == 0 {
        return Err(format!("N in I/N must be >= 1, got `{s}`"));
    }
    if index >= count {
        return Err(format!(
            "I in I/N must be < N (shares are numbered 0 to N-1), got `{s}`"
        ));
    }
    Ok(Shard { index, count })
}

/// The options every study shares for working on its cases.
#[derive(clap::Args, Debug, Clone, Default)]
pub struct SweepArgs {
    /// Print one line per case (id, scene, N, degree, estimated cost) and exit.
    #[arg(long)]
    pub list_cases: bool,
    /// Run exactly the case with this id (see --list-cases) into the store and exit.
    #[arg(long, value_name = "ID")]
    pub case: Option<String>,
    /// Run the I-th (0-based) of N cost-balanced shares of the cases into the store and exit.
    #[arg(long, value_name = "I/N", value_parser = parse_shard)]
    pub shard: Option<Shard>,
    /// Compute nothing: write the report from what the store holds and list what is
    /// missing (exit 1 if anything is).
    #[arg(long)]
    pub report: bool,
    /// Cases computed at the same time in this process (results are identical to
    /// one at a time). Default for `sod`, `ringleb`, `vortex` and `extremes`
    /// when `--threads` is not given either: one per core, each case on one
    /// thread (the fastest split measured, docs/studies.md § Cases as units
    /// of work); else 1.
    #[arg(long, value_name = "N")]
    pub jobs: Option<usize>,
    /// Case store directory (default: $SPHMOOD_STORE/<study> if that is set, else
    /// target/sphmood-store/<study> in the workspace).
    #[arg(long, value_name = "DIR")]
    pub store: Option<PathBuf>,
    /// Write a Slurm job array over the cases and a dependent report job (into
    /// <store>/slurm/) and exit; see docs/cluster.md.
    #[arg(long)]
    pub slurm: bool,
    /// --slurm: the partition (sbatch --partition).
    #[arg(long, value_name = "P", requires = "slurm")]
    pub partition: Option<String>,
    /// --slurm: wall-time limit of each task (sbatch --time), default 01:00:00.
    #[arg(long, value_name = "T", requires = "slurm")]
    pub time: Option<String>,
    /// --slurm: CPUs per task (sbatch --cpus-per-task; the task runs that many threads), default 1.
    #[arg(long, value_name = "C", requires = "slurm")]
    pub cpus: Option<usize>,
    /// --slurm: the account charged (sbatch --account).
    #[arg(long, value_name = "A", requires = "slurm")]
    pub account: Option<String>,
}

impl SweepArgs {
    /// Checks that at most one mode is asked for and `--jobs ≥ 1`.
    pub fn check(&self) -> Result<(), String> {
        let modes: Vec<&str> = [
            (self.list_cases, "--list-cases"),
            (self.case.is_some(), "--case"),
            (self.shard.is_some(), "--shard"),
            (self.report, "--report"),
            (self.slurm, "--slurm"),
        ]
        .into_iter()
        .filter_map(|(on, name)| on.then_some(name))
        .collect();
        if modes.len() > 1 {
            return Err(format!(
                "{}: choose one of them (each is a mode of its own)",
                modes.join(" and ")
            ));
        }
        if self.jobs == Some(0) {
            return Err("--jobs: must be >= 1, got 0".into());
        }
        if self.cpus == Some(0) {
            return Err("--cpus: must be >= 1, got 0".into());
        }
        use crate::harness::slurm_options::{check_name, check_time};
        if let Some(t) = &self.time {
            check_time(t)?;
        }
        if let Some(p) = &self.partition {
            check_name("--partition", p, true)?;
        }
        if let Some(a) = &self.account {
            check_name("--account", a, false)?;
        }
        Ok(())
    }

    /// Cases computed at the same time: `--jobs`, else the process's default
    /// ([`set_default_jobs`]; 1 unless the binary set it).
    pub fn jobs(&self) -> usize {
        self.jobs
            .unwrap_or_else(|| DEFAULT_JOBS.load(Ordering::Relaxed).max(1))
    }

    /// The case store of `study` (see [`store_dir`]), opened.
    pub fn open_store(&self, study: &str) -> Result<CaseStore, String> {
        CaseStore::open(&store_dir(self.store.as_deref(), study))
    }

    /// These options with the store of `name` ([`store_dir`]) made explicit:
    /// for a variant of a study that keeps its cases (and its Slurm scripts)
    /// apart from the study's own, e.g. `ringleb --disorder`.
    pub fn with_store_of(&self, name: &str) -> SweepArgs {
        SweepArgs {
            store: Some(store_dir(self.store.as_deref(), name)),
            ..self.clone()
        }
    }
}

/// Where the case store of `study` lives: `explicit` if given; else
/// `$SPHMOOD_STORE/<study>`; else `target/sphmood-store/<study>` under the
/// workspace root (ignored by git, outside the tracked `reports/`).
pub fn store_dir(explicit: Option<&Path>, study: &str) -> PathBuf {
    if let Some(d) = explicit {
        return d.to_path_buf();
    }
    match std::env::var_os(STORE_ENV) {
        Some(root) if !root.is_empty() => PathBuf::from(root).join(study),
        _ => Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("target")
            .join("sphmood-store")
            .join(study),
    }
}

/// One case of a sweep, as planned before anything runs.
#[derive(Clone, Debug)]
pub struct Planned {
    /// Stable id `<slug>-<8 hex>` (module doc).
    pub id: String,
    /// The scene as it will run.
    pub scene: Scene,
    /// Whether the final particles are kept in the store.
    pub keep_profile: bool,
    /// The cost estimate.
    pub cost: cost::Estimate,
    /// The external program that computes the case (`None`: the built-in
    /// scheme; docs/external.md). In a plan with external cases the built-in
    /// ones are shown beside them: looked up in the store, never computed
    /// ([`drive_store`]; absent ones are left out, not missing).
    pub external: Option<Arc<External>>,
}

impl Planned {
    /// Plans a case: its id from `slug`, the scene, `keep_profile` and `extra`
    /// (study settings that change the result but are not in the scene).
    pub fn new(
        slug: &str,
        scene: Scene,
        keep_profile: bool,
        extra: &str,
    ) -> Result<Planned, String> {
        let mut s = scene.clone();
        s.description.clear();
        let json = serde_json::to_string(&s).map_err(|e| e.to_string())?;
        let fp = crate::harness::store::fingerprint(&[
            &json,
            if keep_profile { "profile" } else { "" },
            extra,
        ]);
        Ok(Planned {
            id: format!("{slug}-{}", &fp[..8]),
            cost: cost::estimate(&scene),
            scene,
            keep_profile,
            external: None,
        })
    }

    /// Plans a case computed by the external program `ext`: its id is
    /// `<name>-<slug>-<8 hex>` (the hash also covers the command line as given).
    /// `None` when the program cannot be given the scene
    /// ([`crate::harness::external::refusal`]): the id and the reason are
    /// pushed to `skipped`, for the report.
    pub fn external(
        slug: &str,
        scene: Scene,
        keep_profile: bool,
        ext: &Arc<External>,
        skipped: &mut Vec<(String, String)>,
    ) -> Result<Option<Planned>, String> {
        let slug = format!("{}-{slug}", ext.name);
        if let Some(why) = crate::harness::external::refusal(&scene)? {
            skipped.push((slug, why));
            return Ok(None);
        }
        let extra = format!("external:{}", ext.command);
        let mut p = Planned::new(&slug, scene, keep_profile, &extra)?;
        p.external = Some(ext.clone());
        Ok(Some(p))
    }

    /// `base`, `deg 1` … or `av-sph`, for listings (an external case: its name).
    pub fn degree_label(&self) -> String {
        if let Some(x) = &self.external {
            x.name.to_string()
        } else if self.scene.scheme.name == crate::scene::SchemeName::AvSph {
            "av-sph".into()
        } else {
            self.scene.scheme.degree.to_string()
        }
    }
}

/// The cases of share `shard`, in plan order: greedy longest-processing-time
/// balancing (cases by decreasing cost, ties by id, each to the share with the
/// least total so far, ties to the lowest index), so every process that is
/// given the same plan computes the same split.
pub fn shard_of(cases: &[Planned], shard: Shard) -> Vec<usize> {
    let mut order: Vec<usize> = (0..cases.len()).collect();
    order.sort_by(|&a, &b| {
        cases[b]
            .cost
            .cost
            .total_cmp(&cases[a].cost.cost)
            .then_with(|| cases[a].id.cmp(&cases[b].id))
    });
    let mut load = vec![0.0f64; shard.count];
    let mut mine = Vec::new();
    for k in order {
        let (best, _) = load
            .iter()
            .enumerate()
            .fold(
                (0, f64::INFINITY),
                |(bi, bl), (i, &l)| {
                    if l < bl { (i, l) } else { (bi, bl) }
                },
            );
        load[best] += cases[k].cost.cost;
        if best == shard.index {
            mine.push(k);
        }
    }
    mine.sort_unstable();
    mine
}

/// The `--list-cases` table.
pub fn list_text(cases: &[Planned]) -> String {
    use std::fmt::Write as _;
    let w = cases.iter().map(|c| c.id.len()).max().unwrap_or(2).max(2);
    let mut t = String::new();
    let _ = writeln!(
        t,
        "{:<w$}  {:<14}  {:>8}  {:>6}  {:>10}",
        "id", "scene", "N", "degree", "cost"
    );
    for c in cases {
        let _ = writeln!(
            t,
            "{:<w$}  {:<14}  {:>8}  {:>6}  {:>10.3e}",
            c.id,
            c.scene.name,
            c.cost.particles,
            c.degree_label(),
            c.cost.cost
        );
    }
    let total: f64 = cases.iter().map(|c| c.cost.cost).sum();
    let _ = writeln!(
        t,
        "{} cases, estimated {:.3e} neighbour evaluations in all (cost model: src/study/cost.rs)",
        cases.len(),
        total
    );
    t
}

/// What [`drive`] leaves to the study to report on (it returns `None` when the
/// mode is done — listed, ran a case or a share, wrote Slurm scripts — and the
/// process ends with success).
#[derive(Debug)]
pub struct Reported<T> {
    /// One per planned case, in plan order (`None` = not in the store, only
    /// with `--report`).
    pub results: Vec<Option<T>>,
    /// Ids of the cases the store does not hold.
    pub missing: Vec<String>,
}

/// Runs `f(k)` for every `k` in `todo` on `jobs` threads (one at a time for
/// `jobs = 1`); results by position. The first error wins; no new case starts
/// after it.
pub fn run_all<T: Send>(
    todo: &[usize],
    jobs: usize,
    f: &(dyn Fn(usize) -> Result<T, String> + Sync),
) -> Result<Vec<T>, String> {
    if jobs <= 1 || todo.len() <= 1 {
        return todo.iter().map(|&k| f(k)).collect();
    }
    let next = AtomicUsize::new(0);
    let failed = std::sync::atomic::AtomicBool::new(false);
    let out: Mutex<Vec<Option<Result<T, String>>>> =
        Mutex::new((0..todo.len()).map(|_| None).collect());
    std::thread::scope(|s| {
        for _ in 0..jobs.min(todo.len()) {
            s.spawn(|| {
                loop {
                    if failed.load(Ordering::Relaxed) {
                        break;
                    }
                    let i = next.fetch_add(1, Ordering::Relaxed);
                    if i >= todo.len() {
                        break;
                    }
                    let r = f(todo[i]);
                    if r.is_err() {
                        failed.store(true, Ordering::Relaxed);
                    }
                    if let Ok(mut o) = out.lock() {
                        o[i] = Some(r);
                    }
                }
            });
        }
    });
    let out = out
        .into_inner()
        .map_err(|_| "a case thread panicked".to_string())?;
    let mut v = Vec::with_capacity(todo.len());
    for r in out {
        match r {
            Some(r) => v.push(r?),
            None => {
                return Err("a case was not run (an earlier case failed)".into());
            }
        }
    }
    Ok(v)
}

/// How a study's cases are looked up and computed.
pub struct Work<'a, T> {
    /// The study's command name (`ringleb`, `work-precision`, …).
    pub study: &'a str,
    /// The planned cases.
    pub cases: &'a [Planned],
    /// The shared options.
    pub args: &'a SweepArgs,
    /// `--fresh`: recompute the cases this process runs (the store is not cleared).
    pub fresh: bool,
    /// The stored result of case `k`, if the store holds it (never computes).
    pub load: &'a (dyn Fn(usize) -> Result<Option<T>, String> + Sync),
    /// Computes case `k` and stores it; `Some(label)` asks for a progress line
    /// that starts with `label` (`case k/N, study ETA …`).
    pub compute: &'a (dyn Fn(usize, Option<&str>) -> Result<T, String> + Sync),
}

/// Does what the shared options ask with a study's cases (module doc); `None`
/// when that was all (the mode is done), else the results to report on.
pub fn drive<T: Send>(w: &Work<'_, T>) -> Result<Option<Reported<T>>, String> {
    let a = w.args;
    a.check()?;
    let n = w.cases.len();
    if a.list_cases {
        print!("{}", list_text(w.cases));
        return Ok(None);
    }
    if a.slurm {
        let ids: Vec<&str> = w.cases.iter().map(|c| c.id.as_str()).collect();
        let opts = crate::harness::slurm::Options {
            partition: a.partition.clone(),
            time: a.time.clone(),
            cpus: a.cpus,
            account: a.account.clone(),
        };
        crate::harness::slurm::write(
            w.study,
            &ids,
            &store_dir(a.store.as_deref(), w.study),
            &opts,
        )?;
        return Ok(None);
    }
    let jobs = a.jobs();
    let progress = jobs <= 1;
    let clock = StudyClock::new(w.cases);
    let get = |k: usize| -> Result<T, String> {
        if !w.fresh {
            if let Some(v) = (w.load)(k)? {
                clock.finished(k, None);
                return Ok(v);
            }
        }
        let label = clock.label(k);
        eprintln!("{label}: {}", w.cases[k].id);
        let t0 = std::time::Instant::now();
        let r = (w.compute)(k, progress.then_some(label.as_str()));
        clock.finished(k, Some(t0.elapsed().as_secs_f64()));
        r
    };
    if let Some(id) = &a.case {
        let Some(k) = w.cases.iter().position(|c| &c.id == id) else {
            return Err(format!(
                "--case {id}: no such case in this sweep ({n} cases; `study {} --list-cases` with the same options lists their ids)",
                w.study
            ));
        };
        clock.plan(&[k]);
        get(k)?;
        eprintln!("case {id}: in the store");
        return Ok(None);
    }
    if let Some(sh) = a.shard {
        let mine = shard_of(w.cases, sh);
        let est: f64 = mine.iter().map(|&k| w.cases[k].cost.cost).sum();
        eprintln!(
            "shard {}/{}: {} of {n} cases, estimated {est:.3e} neighbour evaluations",
            sh.index,
            sh.count,
            mine.len()
        );
        let mine = by_cost(w.cases, &mine);
        clock.plan(&mine);
        run_all(&mine, jobs, &get)?;
        return Ok(None);
    }
    let all: Vec<usize> = (0..n).collect();
    if a.report {
        let mut results = Vec::with_capacity(n);
        let mut missing = Vec::new();
        for k in all {
            let r = (w.load)(k)?;
            if r.is_none() {
                missing.push(w.cases[k].id.clone());
            }
            results.push(r);
        }
        return Ok(Some(Reported { results, missing }));
    }
    // Costliest first (longest processing time first), so the last case to
    // finish is a small one; results go back to plan order.
    let order = by_cost(w.cases, &all);
    clock.plan(&order);
    let ran = run_all(&order, jobs, &get)?;
    let mut results: Vec<Option<T>> = (0..n).map(|_| None).collect();
    for (k, r) in order.into_iter().zip(ran) {
        results[k] = Some(r);
    }
    Ok(Some(Reported {
        results,
        missing: Vec::new(),
    }))
}

/// `todo` by decreasing estimated cost, ties in plan order.
fn by_cost(cases: &[Planned], todo: &[usize]) -> Vec<usize> {
    let mut v = todo.to_vec();
    v.sort_by(|&a, &b| {
        cases[b]
            .cost
            .cost
            .total_cmp(&cases[a].cost.cost)
            .then(a.cmp(&b))
    });
    v
}

/// The stored cases a study reports on, from [`drive_store`].
#[derive(Debug)]
pub struct Stored {
    /// One per planned case, in plan order (`None` = not in the store, only
    /// with `--report`).
    pub cases: Vec<Option<StoredCase>>,
    /// Ids of the cases reused from the solver hash given as `reuse`
    /// (`--reuse-code`), in plan order.
    pub reused: Vec<String>,
    /// Ids of the cases the store does not hold.
    pub missing: Vec<String>,
}

/// [`drive`] for a study whose cases are scenes run to a [`StoredCase`]: the
/// store is `args`' store of `study` ([`SweepArgs::open_store`]); a case is
/// looked up with [`crate::harness::stored_case`] (this solver, or the solver
/// hash `reuse` too) and computed with [`crate::harness::compute_case`], keeping
/// its final particles if the plan says so. `None` when the mode is done.
pub fn drive_store(
    study: &str,
    cases: &[Planned],
    args: &SweepArgs,
    fresh: bool,
    reuse: Option<&str>,
) -> Result<Option<Stored>, String> {
    let store = args.open_store(study)?;
    let lookup = |p: &Planned| {
        crate::harness::stored_case(
            &store,
            &p.id,
            &p.scene,
            p.keep_profile,
            reuse,
            p.external.as_deref(),
        )
    };
    // With an external series, the built-in cases are shown beside it: looked
    // up only; the others are the sweep.
    let with_external = cases.iter().any(|p| p.external.is_some());
    let beside = |p: &Planned| with_external && p.external.is_none();
    let run: Vec<usize> = (0..cases.len()).filter(|&k| !beside(&cases[k])).collect();
    let planned: Vec<Planned> = run.iter().map(|&k| cases[k].clone()).collect();
    let load = |k: usize| lookup(&planned[k]);
    let compute = |k: usize, progress: Option<&str>| {
        let p = &planned[k];
        crate::harness::compute_case(
            &store,
            &p.id,
            &p.scene,
            p.keep_profile,
            progress,
            p.external.as_ref(),
        )
        .map(|c| (c, false))
    };
    let Some(r) = drive(&Work {
        study,
        cases: &planned,
        args,
        fresh,
        load: &load,
        compute: &compute,
    })?
    else {
        return Ok(None);
    };
    let mut found: Vec<Option<(StoredCase, bool)>> = (0..cases.len()).map(|_| None).collect();
    for (k, res) in run.iter().zip(r.results) {
        found[*k] = res;
    }
    if run.len() < cases.len() {
        eprintln!("built-in cases shown beside the external series (looked up, never run):");
    }
    for (k, p) in cases.iter().enumerate() {
        if beside(p) {
            found[k] = lookup(p)?;
        }
    }
    let mut reused = Vec::new();
    let cases = found
        .into_iter()
        .zip(cases)
        .map(|(found, p)| {
            found.map(|(case, from_alt)| {
                if from_alt {
                    reused.push(p.id.clone());
                }
                case
            })
        })
        .collect();
    Ok(Some(Stored {
        cases,
        reused,
        missing: r.missing,
    }))
}

/// "case k/N" and the study's ETA for the progress output: the cases this
/// process runs, in order; once one case has been computed, the remaining
/// cases' estimated cost ([`crate::harness::cost`]) at the rate measured so far
/// (seconds per estimated neighbour evaluation of the computed cases; reused
/// cases take no time and do not count).
struct StudyClock<'a> {
    cases: &'a [Planned],
    state: Mutex<ClockState>,
}

#[derive(Default)]
struct ClockState {
    /// The cases of this process, in order.
    todo: Vec<usize>,
    /// Finished (computed or reused) cases.
    done: Vec<bool>,
    /// Seconds and estimated cost of the computed cases.
    spent: (f64, f64),
}

impl<'a> StudyClock<'a> {
    fn new(cases: &'a [Planned]) -> Self {
        StudyClock {
            cases,
            state: Mutex::new(ClockState {
                done: vec![false; cases.len()],
                ..Default::default()
            }),
        }
    }

    fn plan(&self, todo: &[usize]) {
        if let Ok(mut s) = self.state.lock() {
            s.todo = todo.to_vec();
        }
    }

    /// Case `k` finished: computed in `secs`, or reused (`None`).
    fn finished(&self, k: usize, secs: Option<f64>) {
        if let Ok(mut s) = self.state.lock() {
            s.done[k] = true;
            if let Some(t) = secs {
                s.spent.0 += t;
                s.spent.1 += self.cases[k].cost.cost;
            }
        }
    }

    /// `case k/N` of case `k`, with the study's ETA once a case was computed.
    fn label(&self, k: usize) -> String {
        let Ok(s) = self.state.lock() else {
            return String::new();
        };
        let n = s.todo.len().max(1);
        let pos = s.todo.iter().position(|&j| j == k).map_or(1, |p| p + 1);
        let mut label = format!("case {pos}/{n}");
        let (secs, cost) = s.spent;
        if cost > 0.0 && secs > 0.0 {
            let left: f64 = s
                .todo
                .iter()
                .filter(|&&j| !s.done[j])
                .map(|&j| self.cases[j].cost.cost)
                .sum();
            label.push_str(&format!(", study ETA {}", hms(secs / cost * left)));
        }
        label
    }
}

/// Seconds as `h:mm:ss`.
fn hms(t: f64) -> String {
    let t = t.max(0.0).round() as u64;
    format!("{}:{:02}:{:02}", t / 3600, t / 60 % 60, t % 60)
}

/// Says what `--report` could not find (stderr) and returns the markdown
/// section the report appends (empty when nothing is missing).
pub fn missing_note(study: &str, missing: &[String]) -> String {
    if missing.is_empty() {
        return String::new();
    }
    eprintln!(
        "report: {} case(s) missing from the store (the report leaves them out):",
        missing.len()
    );
    let mut m = format!(
        "\n## Missing cases\n\nThe store did not hold these {} case(s) when the report was written (`--report`); the tables and figures leave them out. Compute one with `study {study} --case ID` (same options), or all with `study {study}`.\n\n",
        missing.len()
    );
    for id in missing {
        eprintln!("  {id}");
        m.push_str(&format!("- `{id}`\n"));
    }
    m
}

/// Whether a report holds every planned case. If not, names the count on
/// standard error (and the ids, when there are at most ten) and returns
/// `false`: the study then exits 1 (docs/studies.md, exit codes).
pub fn report_complete(missing: &[String]) -> bool {
    if missing.is_empty() {
        return true;
    }
    if missing.len() <= 10 {
        eprintln!(
            "report incomplete: {} case(s) missing: {} (exit 1)",
            missing.len(),
            missing.join(", ")
        );
    } else {
        eprintln!(
            "report incomplete: {} case(s) missing (exit 1)",
            missing.len()
        );
    }
    false
}

/// A claim of a study, checked on its results.
#[derive(Clone, Debug)]
pub struct Claim {
    /// What is claimed.
    pub text: String,
    /// Whether it holds (`None`: could not be checked).
    pub holds: Option<bool>,
}

/// The first markdown table of `md` (header, separator and rows), with the
/// heading above it, for the closing summary.
pub fn first_table(md: &str) -> String {
    let lines: Vec<&str> = md.lines().collect();
    let Some(start) = lines.iter().position(|l| l.starts_with('|')) else {
        return String::new();
    };
    let end = lines[start..]
        .iter()
        .position(|l| !l.starts_with('|'))
        .map_or(lines.len(), |e| start + e);
    let heading = lines[..start]
        .iter()
        .rev()
        .find(|l| l.starts_with('#'))
        .map(|h| format!("{h}\n\n"))
        .unwrap_or_default();
    format!("{heading}{}\n", lines[start..end].join("\n"))
}

/// Prints a study's closing summary to stdout: its main table and its claims,
/// each with holds / does not hold.
pub fn print_summary(table: &str, claims: &[Claim]) {
    println!("{table}");
    if claims.is_empty() {
        println!("Claims: none checked by this study.");
        return;
    }
    println!("Claims:");
    for c in claims {
        let v = match c.holds {
            Some(true) => "holds",
            Some(false) => "does not hold",
            None => "not checked",
        };
        println!("- {}: {v}", c.text);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn study_clock_counts_cases_and_extrapolates_the_cost_model() {
        let mut plan = Vec::new();
        for n in [50, 100, 200] {
            let s = crate::harness::named_scene("sod-t1", &[format!("particles.n={n}")]).unwrap();
            plan.push(Planned::new(&format!("sod-n{n}"), s, false, "").unwrap());
        }
        let c = StudyClock::new(&plan);
        c.plan(&[0, 1, 2]);
        assert_eq!(c.label(0), "case 1/3");
        // Case 0 computed in 10 s: the ETA is the other two at the same rate.
        c.finished(0, Some(10.0));
        let rate = 10.0 / plan[0].cost.cost;
        let want = hms(rate * (plan[1].cost.cost + plan[2].cost.cost));
        assert_eq!(c.label(1), format!("case 2/3, study ETA {want}"));
        // A reused case takes no time: the rate is unchanged, its cost leaves the ETA.
        c.finished(1, None);
        assert_eq!(
            c.label(2),
            format!("case 3/3, study ETA {}", hms(rate * plan[2].cost.cost))
        );
        assert_eq!(hms(3725.4), "1:02:05");
    }

    fn planned(costs: &[f64]) -> Vec<Planned> {
        let s = crate::harness::named_scene("sod-t1", &[]).unwrap();
        costs
            .iter()
            .enumerate()
            .map(|(k, &c)| {
                let mut p = Planned::new(&format!("c{k}"), s.clone(), false, "").unwrap();
                p.cost.cost = c;
                p
            })
            .collect()
    }

    #[test]
    fn shards_cover_every_case_once_and_balance() {
        let cases = planned(&[9.0, 1.0, 1.0, 4.0, 3.0, 3.0, 2.0, 5.0]);
        for count in 1..=5 {
            let mut seen = vec![0; cases.len()];
            let mut loads = Vec::new();
            for index in 0..count {
                let mine = shard_of(&cases, Shard { index, count });
                assert!(mine.windows(2).all(|w| w[0] < w[1]));
                loads.push(mine.iter().map(|&k| cases[k].cost.cost).sum::<f64>());
                for k in mine {
                    seen[k] += 1;
                }
            }
            assert!(seen.iter().all(|&s| s == 1), "{count}: {seen:?}");
            if count == 2 {
                // 28 in all: LPT splits it 14 / 14.
                assert_eq!(loads, vec![14.0, 14.0]);
            }
        }
        assert_eq!(
            shard_of(&cases, Shard { index: 1, count: 3 }),
            shard_of(&cases, Shard { index: 1, count: 3 })
        );
    }

    #[test]
    fn shard_syntax_is_checked() {
        assert_eq!(parse_shard("1/4"), Ok(Shard { index: 1, count: 4 }));
        for bad in ["4/4", "0/0", "1", "a/2", "1/b", "-1/2"] {
            assert!(parse_shard(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn ids_follow_the_content_not_the_position() {
        let a = crate::harness::named_scene("sod-t1", &["particles.n=50".into()]).unwrap();
        let b = crate::harness::named_scene("sod-t1", &["particles.n=100".into()]).unwrap();
        let pa = Planned::new("sod", a.clone(), false, "").unwrap();
        let pb = Planned::new("sod", b, false, "").unwrap();
        assert_ne!(pa.id, pb.id);
        assert_eq!(pa.id, Planned::new("sod", a.clone(), false, "").unwrap().id);
        assert_ne!(pa.id, Planned::new("sod", a.clone(), true, "").unwrap().id);
        assert_ne!(
            pa.id,
            Planned::new("sod", a.clone(), false, "3").unwrap().id
        );
        let mut d = a.clone();
        d.description = "edited".into();
        assert_eq!(pa.id, Planned::new("sod", d, false, "").unwrap().id);
        assert!(pa.id.starts_with("sod-") && pa.id.len() == 12, "{}", pa.id);
    }

    #[test]
    fn jobs_give_the_same_results_in_plan_order() {
        let todo: Vec<usize> = (0..17).collect();
        let f = |k: usize| -> Result<usize, String> { Ok(k * k) };
        let one = run_all(&todo, 1, &f).unwrap();
        assert_eq!(run_all(&todo, 3, &f).unwrap(), one);
        let g =
            |k: usize| -> Result<usize, String> { if k == 5 { Err("five".into()) } else { Ok(k) } };
        assert_eq!(run_all(&todo, 3, &g).unwrap_err(), "five");
    }

    #[test]
    fn modes_exclude_each_other() {
        let mut a = SweepArgs {
            jobs: Some(1),
            ..Default::default()
        };
        assert!(a.check().is_ok());
        a.report = true;
        a.list_cases = true;
        assert!(a.check().unwrap_err().contains("--list-cases and --report"));
        let b = SweepArgs {
            jobs: Some(0),
            ..Default::default()
        };
        assert!(b.check().unwrap_err().starts_with("--jobs"));
        // Without --jobs: the process default (1 unless the binary set it).
        assert!(SweepArgs::default().check().is_ok());
    }

    #[test]
    fn first_table_takes_the_heading_and_rows() {
        let md = "# T\n\ntext\n\n## Main\n\n| a | b |\n|---|---|\n| 1 | 2 |\n\nafter\n| x |\n";
        assert_eq!(
            first_table(md),
            "## Main\n\n| a | b |\n|---|---|\n| 1 | 2 |\n"
        );
        assert_eq!(first_table("no table"), "");
    }
}
