//! Ringleb on disordered particles (issue 18; `study ringleb --disorder`,
//! docs/studies.md): the Ringleb study of [`crate::studies::ringleb`] with the interior
//! particles of each lattice moved by the `perturbed` layout (a uniform random
//! offset of at most `amplitude` spacings per axis, volumes kept, ghosts left
//! on the lattice), for several amplitudes and seeds. Per degree, amplitude and
//! N the report gives the mean, spread (sample standard deviation) and range of
//! the L2 entropy error (eq. 17) over the seeds, beside the lattice's, and the
//! least-squares order over every (seed, N) point with its 95 % interval, beside
//! the lattice's.

mod report;
use report::write_outputs;

use crate::harness::StoredCase;
use crate::harness::analysis::LsqOrder;
use crate::harness::convergence::{Plan, Ran, measured, series_order};
use crate::harness::provenance::Provenance;
use crate::harness::ringleb_setup::{self, Args, StudyFile};
use crate::harness::sweep::{missing_note, report_complete};
use serde::{Deserialize, Serialize};

/// The divergence guard of the disordered runs (`time.steady.diverge`): a run
/// whose entropy residual exceeds this factor times its first step's stops with
/// a failure. Cubic MOOD on disordered particles moves away from the steady
/// state (32², amplitude 0.25: the residual passes 100× its first value at
/// step 18 and, unguarded, was still rising at the time cap t = 100 after
/// 9 182 steps); the lattice runs of degrees 1–3 and the disordered ones of
/// degrees 1–2 (32², amplitude 0.25, seed 1) finish unchanged with it. Not
/// applied to the lattice cases (amplitude 0), which run the scene as the
/// lattice study's `study run ringleb` does.
pub const DIVERGE: f64 = 100.0;

/// The series name of rows written before the study had series.
fn paper() -> String {
    "paper".into()
}

/// The series of results written before the study had series.
fn paper_only() -> Vec<String> {
    vec![paper()]
}

/// One case: `amplitude = 0` is the lattice.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Row {
    /// Series: the preset (`scheme.preset`) the case ran with.
    #[serde(default = "paper")]
    pub preset: String,
    /// Degree.
    pub degree: usize,
    /// Offset amplitude in spacings (0: the lattice).
    pub amplitude: f64,
    /// Seed of the offsets (0 for the lattice).
    pub seed: u64,
    /// Particles per axis.
    pub n_axis: usize,
    /// Particles.
    pub n: usize,
    /// L2 entropy error, `None` if the run failed.
    pub entropy_l2: Option<f64>,
    /// The stored case.
    pub case: StoredCase,
}

/// Statistics over the seeds of one (preset, degree, amplitude, N).
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Spread {
    /// Series (preset).
    #[serde(default = "paper")]
    pub preset: String,
    /// Degree.
    pub degree: usize,
    /// Amplitude.
    pub amplitude: f64,
    /// Particles.
    pub n: usize,
    /// Seeds with a finite error.
    pub count: usize,
    /// Mean error.
    pub mean: Option<f64>,
    /// Sample standard deviation (`None` with fewer than two seeds).
    pub std: Option<f64>,
    /// Smallest error.
    pub min: Option<f64>,
    /// Largest error.
    pub max: Option<f64>,
    /// The lattice's error at this N (same preset).
    pub lattice: Option<f64>,
}

/// Least-squares order of one (preset, degree, amplitude) over seeds and N.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct OrderFit {
    /// Series (preset).
    #[serde(default = "paper")]
    pub preset: String,
    /// Degree.
    pub degree: usize,
    /// Amplitude (0: the lattice).
    pub amplitude: f64,
    /// The fit over every finite (seed, N) point; `None` if any run failed.
    pub order: Option<LsqOrder>,
}

/// `results.json` of the disorder study.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Results {
    /// The Ringleb study file as run.
    pub study: StudyFile,
    /// Lattices (per axis).
    pub resolutions: Vec<usize>,
    /// Amplitudes (spacings).
    pub amplitudes: Vec<f64>,
    /// Seeds.
    pub seeds: Vec<u64>,
    /// The series (presets), in the order run (results written before the
    /// study had series: the paper's alone).
    #[serde(default = "paper_only")]
    pub presets: Vec<String>,
    /// Overrides applied to every case.
    pub sets: Vec<String>,
    /// Every case.
    pub rows: Vec<Row>,
    /// Per (degree, amplitude, N).
    pub spreads: Vec<Spread>,
    /// Per (degree, amplitude).
    pub fits: Vec<OrderFit>,
    /// Total wall time of the cases, seconds.
    pub total_wall_s: f64,
    /// Solver source hash.
    pub solver_hash: String,
    /// Cases reused from the solver hash given with `--reuse-code` (the hash
    /// and their ids), when any were.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reused_from_code: Option<(String, Vec<String>)>,
    /// Provenance.
    pub provenance: Provenance,
}

pub use crate::harness::ringleb_setup::DISORDER_RESOLUTIONS;

/// Mean, sample standard deviation, min and max of `v` (empty: all `None`).
pub fn spread(v: &[f64]) -> (Option<f64>, Option<f64>, Option<f64>, Option<f64>) {
    if v.is_empty() {
        return (None, None, None, None);
    }
    let n = v.len() as f64;
    let mean = v.iter().sum::<f64>() / n;
    let std = (v.len() >= 2)
        .then(|| (v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt());
    let min = v.iter().copied().fold(f64::INFINITY, f64::min);
    let max = v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    (Some(mean), std, Some(min), Some(max))
}

/// The case slug: `ringleb-d<degree>-n<n>` on the lattice,
/// `…-a<amplitude>-s<seed>` on disordered particles, `ringleb-<preset>-…` for
/// a series other than `paper`.
pub fn case_slug(preset: &str, d: usize, n: usize, a: f64, seed: u64) -> String {
    let series = if preset == "paper" {
        String::new()
    } else {
        format!("{preset}-")
    };
    if a > 0.0 {
        format!("ringleb-{series}d{d}-n{n}-a{a}-s{seed}")
    } else {
        format!("ringleb-{series}d{d}-n{n}")
    }
}

/// The spreads over the seeds per (preset, degree, amplitude, N) and the
/// least-squares orders per (preset, degree, amplitude; 0 is the lattice)
/// over every (seed, N) point of `rows`.
fn statistics(
    rows: &[Row],
    presets: &[String],
    degrees: &[usize],
    amps: &[f64],
    res: &[usize],
) -> (Vec<Spread>, Vec<OrderFit>) {
    let mut spreads = Vec::new();
    let mut fits = Vec::new();
    for preset in presets {
        for &d in degrees {
            let ours = |r: &&Row| r.preset == *preset && r.degree == d;
            let lattice_at = |n: usize| {
                rows.iter()
                    .filter(ours)
                    .find(|r| r.amplitude == 0.0 && r.n == n)
                    .and_then(|r| r.entropy_l2)
            };
            for a in std::iter::once(0.0).chain(amps.iter().copied()) {
                let mine: Vec<&Row> = rows
                    .iter()
                    .filter(ours)
                    .filter(|r| r.amplitude == a)
                    .collect();
                let pts: Vec<(usize, Option<f64>)> =
                    mine.iter().map(|r| (r.n, r.entropy_l2)).collect();
                fits.push(OrderFit {
                    preset: preset.clone(),
                    degree: d,
                    amplitude: a,
                    order: series_order(&pts),
                });
                if a == 0.0 {
                    continue;
                }
                for &n in res {
                    let v: Vec<f64> = mine
                        .iter()
                        .filter(|r| r.n_axis == n)
                        .filter_map(|r| r.entropy_l2)
                        .collect();
                    let (mean, std, min, max) = spread(&v);
                    spreads.push(Spread {
                        preset: preset.clone(),
                        degree: d,
                        amplitude: a,
                        n: n * n,
                        count: v.len(),
                        mean,
                        std,
                        min,
                        max,
                        lattice: lattice_at(n * n),
                    });
                }
            }
        }
    }
    (spreads, fits)
}

/// Runs the disorder study (`study ringleb --disorder`).
pub fn run(args: &Args) -> Result<bool, String> {
    if args.common.external.external.is_some() {
        return Err("--external: `ringleb --disorder` does not take an external solver (its cases are perturbed layouts of the built-in degrees); run its scenes one at a time with `study run SCENE --set … --external …` (docs/external.md)".into());
    }
    let mut study = ringleb_setup::prepare(args)?;
    if let Some(d) = &args.degrees {
        if d.is_empty() || d.iter().any(|x| !study.degrees.contains(x)) {
            return Err(format!(
                "--degrees: each must be one of the study file's degrees {:?}, got {d:?}",
                study.degrees
            ));
        }
        study.degrees = d.clone();
    }
    let study = &study;
    let amps = &args.amplitudes;
    if amps.is_empty()
        || amps
            .iter()
            .any(|a| !(a.is_finite() && *a > 0.0 && *a < 0.5))
    {
        return Err(format!(
            "--amplitudes: each must be in (0, 0.5) spacings, got {amps:?}"
        ));
    }
    if args.seeds.is_empty() {
        return Err("--seeds: needs at least one seed".into());
    }
    let presets = &args.presets;
    let allowed = ["paper", "robust"];
    if presets.is_empty()
        || presets.iter().any(|p| !allowed.contains(&p.as_str()))
        || (1..presets.len()).any(|k| presets[..k].contains(&presets[k]))
    {
        return Err(format!(
            "--presets: each of {allowed:?}, at most once, got {presets:?}"
        ));
    }
    let c = &args.common;
    let res = c.lattices(&study.quick_resolutions, &args.disorder_resolutions)?;
    let out = c.out_dir("ringleb-disorder", None);
    let mut configs: Vec<(f64, u64)> = vec![(0.0, 0)];
    for &a in amps {
        for &s in &args.seeds {
            configs.push((a, s));
        }
    }
    let mut plan = Plan::default();
    for (k, preset) in presets.iter().enumerate() {
        for &d in &study.degrees {
            for &(a, seed) in &configs {
                for &n in &res {
                    // The paper series is the scene as it is (its cases keep
                    // the ids they had before the study had series).
                    let mut sets = vec![
                        format!("scheme.degree={d}"),
                        format!("scheme.mood={}", study.mood),
                    ];
                    if preset != "paper" {
                        sets.push(format!("scheme.preset={preset}"));
                    }
                    let slug = case_slug(preset, d, n, a, seed);
                    if a > 0.0 {
                        sets.push("particles.layout=perturbed".into());
                        sets.push(format!("particles.amplitude={a}"));
                        sets.push(format!("particles.seed={seed}"));
                        sets.push(format!("time.steady.diverge={DIVERGE:e}"));
                    }
                    plan.push((k, d, a, seed), n, &slug, &study.scene, sets, &c.sets)?;
                }
            }
        }
    }
    // Its own store (and Slurm scripts), apart from the lattice study's.
    let sweep = c.sweep.with_store_of("ringleb-disorder");
    let Some(Ran {
        points,
        reused,
        missing,
    }) = plan.drive("ringleb", &sweep, c.fresh, args.reuse_code.as_deref())?
    else {
        return Ok(true);
    };
    std::fs::create_dir_all(&out).map_err(|e| format!("{}: {e}", out.display()))?;
    let rows: Vec<Row> = points
        .into_iter()
        .map(|p| {
            let (k, degree, amplitude, seed) = p.key;
            Row {
                preset: presets[k].clone(),
                degree,
                amplitude,
                seed,
                n_axis: p.n_axis,
                n: p.n_axis * p.n_axis,
                entropy_l2: measured(&p.case, |c| c.l2("entropy")),
                case: p.case,
            }
        })
        .collect();
    let (spreads, fits) = statistics(&rows, presets, &study.degrees, amps, &res);
    let results = Results {
        study: study.clone(),
        resolutions: res,
        amplitudes: amps.clone(),
        seeds: args.seeds.clone(),
        presets: presets.clone(),
        sets: c.sets.clone(),
        total_wall_s: rows.iter().map(|r| r.case.summary.wall_s).sum(),
        rows,
        spreads,
        fits,
        solver_hash: crate::harness::SOLVER_HASH.to_string(),
        reused_from_code: args
            .reuse_code
            .clone()
            .filter(|_| !reused.is_empty())
            .map(|h| (h, reused.clone())),
        provenance: Provenance::collect(rayon::current_num_threads()),
    };
    let note = missing_note("ringleb", &missing);
    write_outputs(&out, &results, args, &note)?;
    eprintln!("wrote {}", out.join("report.md").display());
    if !report_complete(&missing) {
        return Ok(false);
    }
    if c.gate {
        eprintln!("gate: --disorder has no gate (the report is a measurement)");
    }
    Ok(true)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spread_is_the_sample_statistics() {
        let (mean, std, min, max) = spread(&[1.0, 2.0, 4.0]);
        assert!((mean.unwrap() - 7.0 / 3.0).abs() < 1e-15);
        // Sample variance: ((4/3)² + (1/3)² + (5/3)²)/2 = 7/3.
        assert!((std.unwrap() - (7.0f64 / 3.0).sqrt()).abs() < 1e-15);
        assert_eq!((min, max), (Some(1.0), Some(4.0)));
        assert_eq!(spread(&[3.0]).1, None);
        assert_eq!(spread(&[]).0, None);
    }
}
