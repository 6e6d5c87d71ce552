//! Cylindrical blast waves BWP1 and BWP2 (paper §4.3, Figs. 9–13).
//!
//! Each problem runs on the polar (structured) and the random (unstructured)
//! barycentre particle set, with the base scheme and with SPH-MOOD-MLS cubic, and
//! is compared with a converged 1D radial finite-volume reference of the
//! `sphmood-reference` crate (cylindrical source term, 10⁴ cells by default).

use crate::harness::provenance::{Provenance, shell_quote};
pub use crate::harness::radial::{Measures, RadialColumns};
use crate::harness::radial::{measures, particle_columns};
use crate::harness::sweep::{
    Claim, Planned, Stored, drive_store, first_table, print_summary, report_complete,
};
use crate::harness::{StoredCase, named_scene, reports_dir, sci};
use crate::plot::{Axes, Figure, Marker, Panel, Series, Style, save, save_png};
use crate::solver::mood::detectors::DmpVar;
use sphmood_reference::radial::{RadialProblem, RadialSolution};
use std::fmt::Write as _;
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

fn reference_line(reference: &RadialSolution, rmax: f64, which: usize) -> (Vec<f64>, Vec<f64>) {
    let n = 1500;
    let xs: Vec<f64> = (0..=n).map(|k| rmax * k as f64 / n as f64).collect();
    let ys = xs
        .iter()
        .map(|&r| {
            reference
                .state_at(r)
                .map(|s| match which {
                    0 => s.rho,
                    1 => s.u.abs(),
                    _ => s.p,
                })
                .unwrap_or(0.0)
        })
        .collect();
    (xs, ys)
}

/// Runs the blast study and writes `reports/blast/`; `Ok(false)` when cases
/// are missing from the report (`--report`, `--stored-only`).
pub fn run(args: &Args) -> Result<bool, String> {
    let mut args = args.clone();
    args.check()?;
    let args = &args;
    let out = args.out.clone().unwrap_or_else(|| {
        if args.paper_resolution() {
            reports_dir().join("blast")
        } else {
            reports_dir().join(format!("blast-g{}", args.particles))
        }
    });
    // The plan: (problem, set, scheme) and the scene of each case.
    let mut at = Vec::new();
    let mut plan = Vec::new();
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
        }
    }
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
    let mut refs = Vec::new();
    for (name, prob) in [
        ("bwp1", RadialProblem::bwp1(args.cells)),
        ("bwp2", RadialProblem::bwp2(args.cells)),
    ] {
        eprintln!("  reference {name}: {} cells", args.cells);
        refs.push((
            name,
            prob.solve()
                .map_err(|e| format!("radial reference {name}: {e}"))?,
        ));
    }
    let mut cases = Vec::new();
    for ((found, &(problem, set, scheme)), p) in results.into_iter().zip(&at).zip(&plan) {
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
    // results.csv
    let mut csv = String::from("problem,particles,scheme,n,l1_rho,l1_v,l1_p,symmetry,wall_s\n");
    for c in &cases {
        let ok = c.ok();
        let f = |x: f64| if ok { format!("{x:.6e}") } else { "n/a".into() };
        let _ = writeln!(
            csv,
            "{},{},{},{},{},{},{},{},{:.3}",
            c.problem,
            c.set,
            c.scheme,
            c.data.summary.particles,
            f(c.m.l1_rho),
            f(c.m.l1_v),
            f(c.m.l1_p),
            f(c.m.sym_rho),
            c.data.summary.wall_s
        );
    }
    std::fs::write(out.join("results.csv"), csv).map_err(|e| e.to_string())?;
    // Figures.
    for (problem, reference) in &refs {
        for set in SETS {
            let stem = |k: &str| out.join(format!("{problem}_{set}_{k}"));
            // A failed run's particles are those of its last accepted step, not
            // t_end: no figure of them against the reference at t_end, and none
            // left over from an earlier run into this directory.
            let (Some(cu), Some(ba)) = (
                find_case(&cases, problem, set, "cubic").filter(|c| c.ok()),
                find_case(&cases, problem, set, "base").filter(|c| c.ok()),
            ) else {
                for f in [
                    "density_map.png",
                    "cut.png",
                    "cut.svg",
                    "cut.pdf",
                    "scatter.png",
                ] {
                    let path = stem(f);
                    if path.exists() {
                        std::fs::remove_file(&path)
                            .map_err(|e| format!("{}: {e}", path.display()))?;
                    }
                }
                continue;
            };
            let (Some(cc), Some(bc)) = (particle_columns(&cu.data), particle_columns(&ba.data))
            else {
                continue;
            };
            // Density map.
            let map = Figure {
                panels: vec![Panel::ColorMap {
                    axes: Axes::new(
                        format!(
                            "{} density, SPH-MOOD-MLS cubic, {} particles ({set})",
                            problem.to_uppercase(),
                            cc[0].len()
                        ),
                        "x",
                        "y",
                    ),
                    x: cc[1].clone(),
                    y: cc[2].clone(),
                    value: cc[4].clone(),
                    cell: cc[3].iter().map(|v| v.sqrt()).collect(),
                    value_label: "ρ".into(),
                    point_size: 1,
                }],
                columns: 1,
                panel_width: 900,
                panel_height: 800,
                title: None,
            };
            save_png(&map, &stem("density_map")).map_err(|e| e.to_string())?;
            // Cut at y = 0.
            let width = (cc[3].iter().sum::<f64>() / cc[3].len() as f64).sqrt();
            let band = |c: &[Vec<f64>; 7], v: usize| -> (Vec<f64>, Vec<f64>) {
                let mut pts: Vec<(f64, f64)> = (0..c[0].len())
                    .filter(|&k| c[2][k].abs() < 0.75 * width)
                    .map(|k| (c[1][k], c[v][k]))
                    .collect();
                pts.sort_by(|a, b| a.0.total_cmp(&b.0));
                pts.into_iter().unzip()
            };
            let mut panels = Vec::new();
            for (v, name, w) in [(4, "density ρ", 0), (6, "pressure p", 2)] {
                let (rx, ry) = reference_line(reference, 1.5, w);
                let mut xs: Vec<f64> = rx.iter().rev().map(|r| -r).collect();
                xs.extend(rx.iter().skip(1));
                let mut ys: Vec<f64> = ry.iter().rev().cloned().collect();
                ys.extend(ry.iter().skip(1));
                let (cx, cy) = band(&cc, v);
                let (bx, by) = band(&bc, v);
                panels.push(Panel::Xy {
                    axes: Axes::new(format!("{name} on the cut y = 0"), "x", name),
                    series: vec![
                        Series::new("reference (radial FV)", xs, ys, Style::Line).with_color(2),
                        // Empty squares first and larger, filled circles on top.
                        Series::new("base", bx, by, Style::Markers(Marker::Square))
                            .with_color(1)
                            .with_filled(false)
                            .with_size(1.35),
                        Series::new("SPH-MOOD-MLS cubic", cx, cy, Style::Markers(Marker::Circle))
                            .with_color(0)
                            .with_size(0.75),
                    ],
                    legend: true,
                    guides: vec![],
                });
            }
            let mut fig = Figure::new(panels, 2);
            fig.title = Some(format!(
                "{} ({set} particles): cut at y = 0 (paper Fig. {})",
                problem.to_uppercase(),
                if *problem == "bwp1" { 10 } else { 12 }
            ));
            save(&fig, &stem("cut")).map_err(|e| e.to_string())?;
            // Scatter against radius.
            let mut panels = Vec::new();
            for (v, name, w) in [(4, "density ρ", 0), (5, "|v|", 1), (6, "pressure p", 2)] {
                let (rx, ry) = reference_line(reference, 1.5, w);
                let marker = if set == "polar" {
                    Marker::Cross
                } else {
                    Marker::Dot
                };
                panels.push(Panel::Xy {
                    axes: Axes::new(format!("{name} against radius"), "r", name),
                    series: vec![
                        Series::new(
                            "SPH-MOOD-MLS cubic, every particle",
                            cc[0].clone(),
                            cc[v].clone(),
                            Style::Markers(marker),
                        )
                        .with_color(0),
                        Series::new("reference", rx, ry, Style::Line).with_color(2),
                    ],
                    legend: true,
                    guides: vec![],
                });
            }
            let mut fig = Figure::new(panels, 3);
            fig.title = Some(format!(
                "{} ({set} particles): every particle against its radius (paper Fig. {})",
                problem.to_uppercase(),
                if *problem == "bwp1" { 11 } else { 13 }
            ));
            save_png(&fig, &stem("scatter")).map_err(|e| e.to_string())?;
        }
    }
    let mut claims = Vec::new();
    let md = report(args, &cases, &missing, &reused, &mut claims);
    std::fs::write(out.join("report.md"), &md).map_err(|e| e.to_string())?;
    eprintln!("wrote {}", out.join("report.md").display());
    print_summary(&first_table(&md), &claims);
    if !report_complete(&missing) {
        return Ok(false);
    }
    Ok(true)
}

fn report(
    args: &Args,
    cases: &[Case],
    missing: &[String],
    reused: &[String],
    claims: &mut Vec<Claim>,
) -> String {
    let mut m = String::new();
    let _ = writeln!(
        m,
        "# Cylindrical blast waves BWP1 and BWP2 (paper §4.3, Figs. 9–13)\n"
    );
    let default = args.paper_resolution();
    let mut cmd = String::new();
    if !default {
        let _ = write!(cmd, " --particles {}", args.particles);
    }
    if args.problems.len() < PROBLEMS.len() {
        let _ = write!(cmd, " --problems {}", args.problems.join(","));
    }
    if args.sets.len() < SETS.len() {
        let _ = write!(cmd, " --sets {}", args.sets.join(","));
    }
    if args.schemes.len() < SCHEMES.len() {
        let _ = write!(cmd, " --schemes {}", args.schemes.join(","));
    }
    for o in &args.overrides {
        let _ = write!(cmd, " --set {}", shell_quote(o));
    }
    if let Some(o) = &args.out {
        let _ = write!(cmd, " --out {}", shell_quote(&o.display().to_string()));
    }
    if args.stored_only {
        cmd.push_str(" --stored-only");
    }
    if let Some(h) = &args.reuse_code {
        let _ = write!(cmd, " --reuse-code {h}");
    }
    let _ = writeln!(
        m,
        "Generated by `cargo run --release --bin study -- blast{cmd}`. Do not edit: rerun the study.\n"
    );
    if !missing.is_empty() {
        let _ = writeln!(
            m,
            "**Incomplete:** {} of the study's cases are not computed yet and are missing below: {}. Each case is stored when it finishes; `study blast` (same options, without `--stored-only`) computes the rest.\n",
            missing.len(),
            missing.join(", ")
        );
    }
    if !reused.is_empty() {
        let _ = writeln!(
            m,
            "**Reused:** {} cases were computed by the solver with source hash {} and reused here (`--reuse-code`: the person running the study states that this version gives the same particles as the current one; for the committed report the evidence is in `docs/studies.md`, § study blast): {}.\n",
            reused.len(),
            args.reuse_code.as_deref().unwrap_or(""),
            reused.join(", ")
        );
    }
    if !default {
        let _ = writeln!(
            m,
            "**Resolution:** {} generators per set, not the paper's 74 651 (about 148 000 particles): see the closing notes for why; `study blast` without `--particles` runs the paper's resolution.\n",
            args.particles
        );
    }
    let _ = writeln!(
        m,
        "Scenes `studies/scenes/bwp1.json`, `bwp2.json`: open disk of radius 1.5, interface at r = 0.5, t = 0.2, free outer edge, Lagrangian particles at the barycentres of a Delaunay triangulation of the generators (polar: concentric rings; random: hard-core random points), volume = triangle area. Reference: 1D radial finite-volume solution with the cylindrical source term (MUSCL–HLLC, SSP-RK2, {} cells; its convergence is tested in `reference/tests/test_radial_blast.rs`). L1 errors are volume-weighted against the reference interpolated at each particle's radius; |v| is compared with |u_ref|. Symmetry: volume-weighted standard deviation within radial bins one mean spacing wide, averaged over the bins (0 for a perfectly radial field).\n",
        args.cells
    );
    let cubic: Vec<&Case> = cases.iter().filter(|c| c.scheme == "cubic").collect();
    if !cubic.is_empty() {
        let mut texts: Vec<&str> = cubic.iter().map(|c| c.dmp.as_str()).collect();
        texts.sort_unstable();
        texts.dedup();
        let all = |k: Detector| cubic.iter().all(|c| c.kind == k);
        let why = if all(Detector::Study) {
            "This study bounds the pressure in the DMP too, unlike the paper (eq. 16 bounds ρ alone): with the paper's detector the BWP1 random cubic run at the paper's resolution fails (docs/studies.md, § study blast; the paper's detector at the paper's resolution: `reports/blast-dmp-rho/`, at 8 000 generators: `reports/blast-g8000-dmp-rho/`)."
        } else if all(Detector::Paper) {
            "This is the paper's detector (eq. 16 bounds ρ alone); the study's default bounds the pressure too (docs/studies.md, § study blast, for why; at the paper's resolution: `reports/blast/`, at 8 000 generators: `reports/blast-g8000/`)."
        } else {
            "This is neither the paper's detector (DMP on ρ, eq. 16) nor the study's default (DMP on ρ, p)."
        };
        let _ = writeln!(m, "SPH-MOOD-MLS cubic: {}. {why}\n", texts.join("; "));
    }
    let _ = writeln!(
        m,
        "| problem | particles | scheme | N | L1(ρ) | L1(\\|v\\|) | L1(p) | symmetry ρ | spread of \\|v\\| | steps | wall s | MOOD passes mean / max | share at degree 0/1/2/3 |"
    );
    let _ = writeln!(m, "|---|---|---|---|---|---|---|---|---|---|---|---|---|");
    for c in cases {
        let s = &c.data.summary;
        let sh = s.mood.degree_share();
        let ok = s.failure.is_none();
        let f = |x: f64| if ok { sci(Some(x)) } else { "n/a".into() };
        let _ = writeln!(
            m,
            "| {} | {} | {}{} | {} | {} | {} | {} | {} | {} | {} | {:.1} | {:.2} / {} | {:.3} / {:.3} / {:.3} / {:.3} |",
            c.problem.to_uppercase(),
            c.set,
            c.scheme,
            s.failure
                .as_ref()
                .map(|f| format!(" (FAILED: {f})"))
                .unwrap_or_default(),
            s.particles,
            f(c.m.l1_rho),
            f(c.m.l1_v),
            f(c.m.l1_p),
            f(c.m.sym_rho),
            f(c.m.sym_v),
            s.steps,
            s.wall_s,
            s.mood.passes_mean(),
            s.mood.passes_max,
            sh[0],
            sh[1],
            sh[2],
            sh[3]
        );
    }
    let _ = writeln!(m, "\n## The paper's qualitative claims, checked\n");
    let get = |p: &str, set: &str, sc: &str| find_case(cases, p, set, sc).filter(|c| c.ok());
    let failed = |p: &str, set: &str, sc: &str| {
        find_case(cases, p, set, sc).and_then(|c| c.data.summary.failure.as_ref())
    };
    for p in PROBLEMS {
        for set in SETS {
            for sc in SCHEME_NAMES {
                if let Some(f) = failed(p, set, sc) {
                    let _ = writeln!(
                        m,
                        "- {} {set}: **not checked** — the {sc} run failed ({f}); the claims that need it are left out. A failed case can be replayed from its stored particles (`examples/blast_failure.rs`; docs/studies.md, § study blast, has the diagnosis of the known one).",
                        p.to_uppercase()
                    );
                }
            }
            if let (Some(cu), Some(ba)) = (get(p, set, "cubic"), get(p, set, "base")) {
                let holds = cu.m.l1_rho < ba.m.l1_rho && cu.m.l1_p < ba.m.l1_p;
                claims.push(Claim {
                    text: format!(
                        "{} {set}: SPH-MOOD-MLS closer to the reference than the base scheme (L1 ρ and p)",
                        p.to_uppercase()
                    ),
                    holds: Some(holds),
                });
                let _ = writeln!(
                    m,
                    "- {} {set}: SPH-MOOD-MLS closer to the reference than the base scheme — L1(ρ) {} vs {}, L1(p) {} vs {}: **{}**.",
                    p.to_uppercase(),
                    sci(Some(cu.m.l1_rho)),
                    sci(Some(ba.m.l1_rho)),
                    sci(Some(cu.m.l1_p)),
                    sci(Some(ba.m.l1_p)),
                    if holds { "holds" } else { "does not hold" }
                );
            }
        }
        if let (Some(a), Some(b)) = (get(p, "polar", "cubic"), get(p, "random", "cubic")) {
            claims.push(Claim {
                text: format!(
                    "{}: symmetry kept better on the structured (polar) set",
                    p.to_uppercase()
                ),
                holds: Some(a.m.sym_rho < b.m.sym_rho),
            });
            claims.push(Claim {
                text: format!(
                    "{}: a larger spread of |v| on the random set",
                    p.to_uppercase()
                ),
                holds: Some(b.m.sym_v > a.m.sym_v),
            });
            let _ = writeln!(
                m,
                "- {}: symmetry kept better on the structured set — symmetry ρ polar {} vs random {}: **{}**.",
                p.to_uppercase(),
                sci(Some(a.m.sym_rho)),
                sci(Some(b.m.sym_rho)),
                if a.m.sym_rho < b.m.sym_rho {
                    "holds"
                } else {
                    "does not hold"
                }
            );
            let rel = |c: &Case| c.m.sym_v / c.m.sym_rho.max(1e-300);
            let _ = writeln!(
                m,
                "- {}: a larger spread of |v| on the random set — spread of |v| polar {} vs random {} (relative to the ρ spread: {:.2} vs {:.2}): **{}**.",
                p.to_uppercase(),
                sci(Some(a.m.sym_v)),
                sci(Some(b.m.sym_v)),
                rel(a),
                rel(b),
                if b.m.sym_v > a.m.sym_v {
                    "holds"
                } else {
                    "does not hold"
                }
            );
        }
    }
    if m.ends_with("## The paper's qualitative claims, checked\n\n") {
        let _ = writeln!(
            m,
            "No claim can be checked here: each needs the base and the cubic run of one problem on one set (or the cubic runs on both sets)."
        );
    }
    let _ = writeln!(m, "\n## Figures\n");
    for p in PROBLEMS {
        for set in SETS {
            let have = |sc: &str| get(p, set, sc).is_some();
            if !(have("base") && have("cubic")) {
                continue;
            }
            let _ = writeln!(
                m,
                "### {} on the {set} set\n\n![density map]({p}_{set}_density_map.png)\n\n![cut at y = 0]({p}_{set}_cut.png)\n\n![every particle against its radius]({p}_{set}_scatter.png)\n",
                p.to_uppercase()
            );
        }
    }
    let _ = writeln!(
        m,
        "## Provenance\n\n{}- solver hash: {}\n",
        Provenance::collect(rayon::current_num_threads()).to_markdown(),
        crate::harness::SOLVER_HASH
    );
    m
}
