//! Cylindrical blast waves BWP1 and BWP2 (paper §4.3, Figs. 9–13).
//!
//! Each problem runs on the polar (structured) and the random (unstructured)
//! barycentre particle set, with the base scheme and with SPH-MOOD-MLS cubic, and
//! is compared with a converged 1D radial finite-volume reference of the
//! `sphmood-reference` crate (cylindrical source term, 10⁴ cells by default).

mod figures;
mod report;

use crate::harness::radial::measures;
pub use crate::harness::radial::{Measures, RadialColumns};
use crate::harness::sweep::{
    Planned, Stored, drive_store, first_table, print_summary, report_complete,
};
use crate::harness::{StoredCase, named_scene, reports_dir};
use crate::solver::mood::detectors::DmpVar;
use sphmood_reference::radial::{RadialProblem, RadialSolution};
use std::path::PathBuf;

/// Command-line options of `study blast`.
#[derive(clap::Args, Debug, Clone)]
pub struct Args {
    /// Generators of each particle set (the paper's: 74 651, about 148 000 particles).
    #[arg(long, default_value_t = 74_651)]
    pub particles: usize,
    /// Cells of the radial reference solution.
    #[arg(long, default_value_t = 10_000)]
    pub cells: usize,
    /// Recompute the cases this process runs instead of reusing stored ones
    /// (their store entries are replaced; other entries are kept).
    #[arg(long)]
    pub fresh: bool,
    /// Output directory (default reports/blast at the paper's resolution,
    /// reports/blast-gN for `--particles N`).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Only these problems (bwp1, bwp2); default both.
    #[arg(long, value_delimiter = ',', default_value = "bwp1,bwp2", value_parser = PROBLEMS)]
    pub problems: Vec<String>,
    /// Only these particle sets (polar, random); default both.
    #[arg(long, value_delimiter = ',', default_value = "polar,random", value_parser = SETS)]
    pub sets: Vec<String>,
    /// Only these schemes (base, cubic); default both.
    #[arg(long, value_delimiter = ',', default_value = "base,cubic", value_parser = SCHEME_NAMES)]
    pub schemes: Vec<String>,
    /// Extra scene overrides applied to every case (after the study's own), e.g.
    /// --set 'scheme.dmp_vars=["rho"]' for the paper's density-only DMP (use
    /// with --out: the report does not compare with cases run without them).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub overrides: Vec<String>,
    /// Run nothing: report the finished cases of the store, list the others as
    /// not computed (for a long study still running, or interrupted); the same
    /// as --report.
    #[arg(long, conflicts_with = "fresh")]
    pub stored_only: bool,
    /// Also reuse finished cases computed by the solver with this source hash (an
    /// earlier version shown to give identical numbers); the report lists them.
    #[arg(long, value_name = "SOLVER_HASH")]
    pub reuse_code: Option<String>,
    /// Cases as units of work: list, one case, a share, report only, Slurm, jobs, store.
    #[command(flatten)]
    pub sweep: crate::harness::sweep::SweepArgs,
    /// An external solver as a scheme of its own (docs/external.md): it runs
    /// each selected problem on each selected set; the report goes to
    /// target/external/blast-NAME/ unless --out is given.
    #[command(flatten)]
    pub external: crate::harness::external::ExternalArgs,
}

const PROBLEMS: [&str; 2] = ["bwp1", "bwp2"];

/// The DMP of the study's SPH-MOOD-MLS runs: on density *and* pressure, not on
/// density alone as in the paper (§3.1, eq. 16), because with the paper's
/// detector the BWP1 random cubic run at the paper's resolution fails
/// (docs/studies.md, § study blast). `--set 'scheme.dmp_vars=["rho"]'` restores
/// the paper's detector.
pub const CUBIC_DMP: &str = r#"scheme.dmp_vars=["rho","p"]"#;

const SETS: [&str; 2] = ["polar", "random"];

/// The study's schemes and their MLS degree: the base scheme and SPH-MOOD-MLS cubic.
const SCHEMES: [(&str, usize); 2] = [("base", 0), ("cubic", 3)];
const SCHEME_NAMES: [&str; 2] = [SCHEMES[0].0, SCHEMES[1].0];

impl Args {
    /// Checks what clap cannot (the names are checked by its value parsers) and
    /// puts the lists in a canonical order.
    fn check(&mut self) -> Result<(), String> {
        for list in [&mut self.problems, &mut self.sets, &mut self.schemes] {
            list.sort();
            list.dedup();
        }
        if self.particles < 3 {
            return Err(format!(
                "--particles: must be >= 3 generators, got {}",
                self.particles
            ));
        }
        Ok(())
    }

    fn paper_resolution(&self) -> bool {
        self.particles == 74_651
    }
}

struct Case {
    problem: &'static str,
    set: &'static str,
    scheme: &'static str,
    data: StoredCase,
    m: Measures,
    /// The MOOD detector settings of this run, in words.
    dmp: String,
    /// Which detector that is.
    kind: Detector,
}

impl Case {
    /// The run reached its final time.
    fn ok(&self) -> bool {
        self.data.summary.failure.is_none()
    }
}

/// The case of a problem, particle set and scheme, if it was run.
fn find_case<'a>(cases: &'a [Case], problem: &str, set: &str, scheme: &str) -> Option<&'a Case> {
    cases
        .iter()
        .find(|c| c.problem == problem && c.set == set && c.scheme == scheme)
}

/// Which detector a cubic run used, against the paper's and the study's.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Detector {
    /// MOOD with the DMP on ρ alone (paper eq. 16).
    Paper,
    /// MOOD with the DMP on ρ and p ([`CUBIC_DMP`]).
    Study,
    /// Anything else (MOOD off, DMP off, other variables).
    Other,
}

/// The MOOD settings of a scene in words (detectors, plateau threshold,
/// cascade), and which detector that is.
fn detector(scene: &crate::scene::Scene) -> (String, Detector) {
    let s = &scene.scheme;
    if !s.mood {
        return ("MOOD off (the unlimited scheme)".into(), Detector::Other);
    }
    let has = |v| s.dmp_vars.contains(&v);
    let kind = match (has(DmpVar::Rho), has(DmpVar::P)) {
        (true, false) => Detector::Paper,
        (true, true) => Detector::Study,
        _ => Detector::Other,
    };
    let vars: Vec<&str> = s
        .dmp_vars
        .iter()
        .map(|v| match v {
            DmpVar::Rho => "ρ",
            DmpVar::P => "p",
            DmpVar::U => "u",
            DmpVar::E => "ε",
        })
        .collect();
    let dmp = if vars.is_empty() {
        "DMP off".to_string()
    } else {
        format!("DMP on {}", vars.join(", "))
    };
    let cascade = s.cascade();
    let text = format!(
        "MOOD with PAD, {dmp}, plateau ε_P = {:e} (absolute), cascade {}",
        s.plateau_eps,
        cascade
            .iter()
            .map(|d| d.to_string())
            .collect::<Vec<_>>()
            .join(" → ")
    );
    (text, kind)
}

/// Runs the blast study and writes `reports/blast/`; `Ok(false)` when cases
/// are missing from the report (`--report`, `--stored-only`). Steps: (1) the
/// plan of cases, (2) the store computes or hands back each case, (3) the
/// radial references, (4) each finished case measured against its reference,
/// (5) `results.csv`, `results.json`, the figures and `report.md`.
pub fn run(args: &Args) -> Result<bool, String> {
    let mut args = args.clone();
    args.check()?;
    let args = &args;
    let ext = args.external.solver()?;
    let out = args.out.clone().unwrap_or_else(|| {
        if let Some(x) = &ext {
            crate::harness::external::default_out("blast", x)
        } else if args.paper_resolution() {
            reports_dir().join("blast")
        } else {
            reports_dir().join(format!("blast-g{}", args.particles))
        }
    });
    let (plan, at, skipped) = plan(args, ext.as_ref())?;
    let mut sweep = args.sweep.clone();
    sweep.report |= args.stored_only;
    let reuse = args.reuse_code.as_deref();
    let Some(Stored {
        cases: results,
        reused,
        missing,
    }) = drive_store("blast", &plan, &sweep, args.fresh, reuse)?
    else {
        return Ok(true);
    };
    std::fs::create_dir_all(&out).map_err(|e| format!("{}: {e}", out.display()))?;
    let refs = references(args.cells)?;
    let cases = measure(results, &at, &plan, &refs)?;
    report::write_csv(&out, &cases)?;
    report::write_json(&out, args, &cases)?;
    figures::write(&out, &refs, &cases)?;
    let mut claims = Vec::new();
    let mut md = report::report(args, &cases, &missing, &reused, &mut claims);
    if let Some(x) = &ext {
        md += &crate::harness::external::report_section(x, &skipped);
    }
    std::fs::write(out.join("report.md"), &md).map_err(|e| e.to_string())?;
    eprintln!("wrote {}", out.join("report.md").display());
    print_summary(&first_table(&md), &claims);
    if !report_complete(&missing) {
        return Ok(false);
    }
    Ok(true)
}

/// A planned case's problem, particle set and scheme.
type At = (&'static str, &'static str, &'static str);

/// Step 1: the plan — every selected (problem, set, scheme) and its scene
/// (the generators, the set, the degree, [`CUBIC_DMP`] for cubic, then the
/// user's overrides).
fn plan(
    args: &Args,
    ext: Option<&std::sync::Arc<crate::harness::external::External>>,
) -> Result<(Vec<Planned>, Vec<At>, Vec<(String, String)>), String> {
    let mut at = Vec::new();
    let mut plan = Vec::new();
    let mut skipped = Vec::new();
    for problem in PROBLEMS {
        if !args.problems.iter().any(|p| p == problem) {
            continue;
        }
        for set in SETS {
            if !args.sets.iter().any(|s| s == set) {
                continue;
            }
            for (scheme, degree) in SCHEMES {
                if !args.schemes.iter().any(|s| s == scheme) {
                    continue;
                }
                let mut sets = vec![
                    format!("particles.generators={}", args.particles),
                    format!("particles.set=\"{set}\""),
                    format!("scheme.degree={degree}"),
                ];
                if degree > 0 {
                    sets.push(CUBIC_DMP.to_string());
                }
                sets.extend(args.overrides.iter().cloned());
                let scene = named_scene(problem, &sets)?;
                plan.push(Planned::new(
                    &format!("{problem}-{set}-{scheme}-g{}", args.particles),
                    scene,
                    true,
                    "",
                )?);
                at.push((problem, set, scheme));
            }
            if let Some(x) = ext {
                // The external program's case of this problem and set: the
                // scene with the generators, the set and the user's overrides.
                let mut sets = vec![
                    format!("particles.generators={}", args.particles),
                    format!("particles.set=\"{set}\""),
                ];
                sets.extend(args.overrides.iter().cloned());
                let scene = named_scene(problem, &sets)?;
                let slug = format!("{problem}-{set}-g{}", args.particles);
                if let Some(p) = Planned::external(&slug, scene, true, x, &mut skipped)? {
                    plan.push(p);
                    at.push((problem, set, x.name));
                }
            }
        }
    }
    Ok((plan, at, skipped))
}

/// Step 3: the radial finite-volume references of BWP1 and BWP2 on `cells`
/// cells (`sphmood-reference`).
fn references(cells: usize) -> Result<Vec<(&'static str, RadialSolution)>, String> {
    let mut refs = Vec::new();
    for (name, prob) in [
        ("bwp1", RadialProblem::bwp1(cells)),
        ("bwp2", RadialProblem::bwp2(cells)),
    ] {
        eprintln!("  reference {name}: {cells} cells");
        refs.push((
            name,
            prob.solve()
                .map_err(|e| format!("radial reference {name}: {e}"))?,
        ));
    }
    Ok(refs)
}

/// Step 4: each stored case with its measures against the reference of its
/// problem (default measures for a failed run) and its detector in words.
fn measure(
    results: Vec<Option<StoredCase>>,
    at: &[At],
    plan: &[Planned],
    refs: &[(&'static str, RadialSolution)],
) -> Result<Vec<Case>, String> {
    let mut cases = Vec::new();
    for ((found, &(problem, set, scheme)), p) in results.into_iter().zip(at).zip(plan) {
        let Some(data) = found else {
            continue;
        };
        let reference = &refs
            .iter()
            .find(|r| r.0 == problem)
            .ok_or_else(|| format!("no reference for {problem}"))?
            .1;
        let m = if data.summary.failure.is_none() {
            measures(&data, reference)?
        } else {
            Measures::default()
        };
        let (dmp, kind) = detector(&p.scene);
        cases.push(Case {
            problem,
            set,
            scheme,
            data,
            m,
            dmp,
            kind,
        });
    }
    Ok(cases)
}
