//! Numerical stability at the extremes (issues 8 and 15): Toro's tests of his
//! Tables 4.1 and 6.2 (strong shocks, near-vacuum, colliding shocks, a shock
//! seen from a moving frame), Sod, Lax, a LeBlanc tube, Sod on disordered
//! particles, a strong 2D point blast and the cylindrical blasts BWP1/BWP2, each
//! swept over resolution for three schemes: the base scheme (degree 0), the
//! paper's SPH-MOOD-MLS cubic (`scheme.preset = "paper"`) and the robust preset
//! (`scheme.preset = "robust"`, docs/studies.md). A CFL sweep of Sod T1 at
//! N = 200 follows.
//!
//! A run passes at a resolution when it reaches its final time with every
//! accepted state finite and `ρ, p, V > 0` (the runner stops at the first
//! inadmissible parachute candidate, a collapsing step, a collapsing volume or a
//! change of particle order, and names it) and, for every resolution after the
//! first, its L1 errors of `ρ`, `u` and `p` against the exact (or reference)
//! solution are below those of the previous resolution. A case passes for a
//! scheme when every resolution passes.
//!
//! A 1D size N is the number of particles across the case's own domain: N per
//! unit length for the cases on `[0, 1]` and on the widened `[−0.5, 1.5]`
//! (2N particles there), and N in all for LeBlanc on the scene's `[0, 9]`
//! (t = 6). The Euler equations are invariant under `(x, t) → (λx, λt)` and so
//! is the discrete scheme (`h ∝` spacing, `dt ∝ h`), so LeBlanc at N on `[0, 9]`
//! is the same run as N per unit length on `[0, 1]` to t = 2/3, with the same
//! (length-normalised) L1 errors and the same steps: its N is not 9× coarser
//! than the other cases' (docs/studies.md, § LeBlanc, which also gives why the
//! robust preset's L1 u still rises from N = 100 to 200 there).

use crate::harness::errors::{SPURIOUS_TOLS, spurious_extrema_1d};
use crate::harness::radial::measures;
use crate::harness::sweep::{
    Claim, Planned, Stored, drive_store, first_table, missing_note, print_summary, report_complete,
};
use crate::harness::{StoredCase, named_scene, reports_dir, sci};
use crate::plot::{Axes, Figure, Marker, Panel, Series, SlopeGuide, Style, save};
use crate::scene::{Initial, Scene};
use sphmood_reference::radial::{RadialProblem, RadialSolution};
use std::fmt::Write as _;
use std::path::PathBuf;

mod report;

/// Command-line options of `study extremes`.
#[derive(clap::Args, Debug, Clone)]
pub struct Args {
    /// Recompute every case.
    #[arg(long)]
    pub fresh: bool,
    /// Step cap of each run (a run that needs more fails: its time step collapsed).
    #[arg(long, default_value_t = 40_000)]
    pub max_steps: usize,
    /// Reduced sizes (1D N = 50, 100; 2D two small sizes), for tests.
    #[arg(long)]
    pub quick: bool,
    /// Run only the first L sizes of each 1D case and the first L − 2 (at
    /// least 1) of each 2D case (default: all), for a partial sweep on a busy
    /// machine; the cases are stored, so a later full run reuses them.
    #[arg(long, value_parser = parse_levels)]
    pub levels: Option<usize>,
    /// Output directory (default reports/extremes, or reports/extremes-quick with --quick).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Extra scene overrides applied to every run of the sweep (all three
    /// schemes and the CFL sweep), e.g. --set 'scheme.detectors=["pad","region","dmp","plateau","smooth"]'.
    /// Keys the suite sets itself are refused: `scheme.degree`, `scheme.preset`,
    /// `scheme.cfl`, `time.max_steps` (use --max-steps), `particles.n`,
    /// `particles.generators`.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub sets: Vec<String>,
    /// Cases as units of work: list, one case, a share, report only, Slurm, jobs, store.
    #[command(flatten)]
    pub sweep: crate::harness::sweep::SweepArgs,
    /// An external solver as a scheme of its own (docs/external.md): it runs
    /// every case of the suite (not the CFL sweep, which varies sphmood's own
    /// CFL number); its report goes to target/external/extremes-NAME/ unless
    /// --out is given.
    #[command(flatten)]
    pub external: crate::harness::external::ExternalArgs,
}

/// The three schemes of the sweep.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SchemeKind {
    /// Vila's base scheme (degree 0).
    Base,
    /// SPH-MOOD-MLS cubic with the paper's detector chain (DMP on ρ, eq. 16).
    Paper,
    /// SPH-MOOD-MLS cubic with the robust preset.
    Robust,
    /// An external program (`--external`, docs/external.md), by its name.
    External(&'static str),
}

/// The schemes in report order.
pub const SCHEMES: [SchemeKind; 3] = [SchemeKind::Base, SchemeKind::Paper, SchemeKind::Robust];

impl SchemeKind {
    /// Short name (report, ids).
    pub fn name(self) -> &'static str {
        match self {
            SchemeKind::Base => "base",
            SchemeKind::Paper => "paper",
            SchemeKind::Robust => "robust",
            SchemeKind::External(name) => name,
        }
    }

    /// The overrides that select the scheme.
    pub fn sets(self) -> Vec<String> {
        match self {
            // The preset is named so a scene's own (the `leblanc` scene ships
            // `robust`) does not enter the base case's stored scene; `paper` is
            // the default, left out of the stored form, so the other cases'
            // fingerprints are unchanged.
            SchemeKind::Base => vec!["scheme.degree=0".into(), "scheme.preset=\"paper\"".into()],
            SchemeKind::Paper => vec!["scheme.degree=3".into(), "scheme.preset=\"paper\"".into()],
            SchemeKind::Robust => vec!["scheme.degree=3".into(), "scheme.preset=\"robust\"".into()],
            // The scene as shipped: its scheme table is not the program's.
            SchemeKind::External(_) => Vec::new(),
        }
    }
}

/// What the errors of a case are measured against.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Reference {
    /// The exact solution of the 1D Riemann problem.
    Riemann,
    /// The 1D radial reference of a cylindrical blast (`bwp1` or `bwp2`).
    Radial(&'static str),
    /// None (the point blast): only finishing and positivity are checked.
    None,
}

/// One extreme case: a scene, the overrides that make it, and its resolutions.
#[derive(Clone, Debug)]
pub struct ExtremeCase {
    /// Short key (ids, csv).
    pub key: &'static str,
    /// Row label.
    pub label: &'static str,
    /// Scene name in `studies/scenes/`.
    pub scene: &'static str,
    /// Extra overrides.
    pub sets: Vec<String>,
    /// Spatial dimension.
    pub dim: usize,
    /// The override that sets the size (`particles.n` or `particles.generators`).
    pub size_key: &'static str,
    /// Sizes, increasing (1D: particles across the case's domain before the
    /// widening `scale` counts; per unit length for the cases on `[0, 1]`, in
    /// all for LeBlanc on `[0, 9]`, the same discrete problem as that many per
    /// unit length on `[0, 1]` to t = 2/3: module docs).
    pub sizes: Vec<usize>,
    /// Particles per size unit (1D: how many times the unit domain `[0, 1]`
    /// the particle domain is where it is widened so that no wave leaves the
    /// Lagrangian particles before `t_end`; 1 otherwise).
    pub scale: usize,
    /// The reference solution.
    pub reference: Reference,
}

fn riemann(left: [f64; 3], right: [f64; 3], x0: f64, t: f64) -> Vec<String> {
    let v = |s: [f64; 3]| format!("[{},{},{}]", s[0], s[1], s[2]);
    vec![
        format!("initial.left={}", v(left)),
        format!("initial.right={}", v(right)),
        format!("initial.interface={x0}"),
        format!("time.t_end={t}"),
    ]
}

/// The suite. 1D cases at N = 100, 200, 400, 800 (quick: 50, 100); the point
/// blast on 40² and 100² lattices (quick: 20², 30²; deposit radius 0.05); BWP1 and BWP2 on the polar
/// disk of 2 000 and 10 000 generators (quick: 400, 800). Toro's two tables
/// (E. F. Toro, *Riemann Solvers and Numerical Methods for Fluid Dynamics*,
/// Table 4.1, and Table 6.2 for the tests where it differs) and the scene each
/// uses are named in the label.
pub fn suite(quick: bool) -> Vec<ExtremeCase> {
    let n1: Vec<usize> = if quick {
        vec![50, 100]
    } else {
        vec![100, 200, 400, 800]
    };
    let one = |key, label, scene, sets: Vec<String>| ExtremeCase {
        key,
        label,
        scene,
        sets,
        dim: 1,
        size_key: "particles.n",
        sizes: n1.clone(),
        scale: 1,
        reference: Reference::Riemann,
    };
    // On [0, 1] both colliding shocks and the moving-frame shock leave the
    // Lagrangian particles through a free edge before t_end (docs/studies.md,
    // § the colliding shocks); on [−0.5, 1.5] no wave reaches an edge.
    let wide = |mut c: ExtremeCase| {
        c.sets
            .extend(["particles.min=[-0.5]".into(), "particles.max=[1.5]".into()]);
        c.scale = 2;
        c
    };
    let collide_l = [5.99924, 19.5975, 460.894];
    let collide_r = [5.99242, -6.19633, 46.095];
    let mut v = vec![
        one(
            "toro41-1",
            "Toro 4.1 test 1 (modified Sod, x0 0.3, t 0.2)",
            "sod-t1",
            riemann([1.0, 0.75, 1.0], [0.125, 0.0, 0.1], 0.3, 0.2),
        ),
        one(
            "sod",
            "Sod T1 (paper; Toro 6.2 test 1 at t 0.2)",
            "sod-t1",
            vec![],
        ),
        one(
            "toro62-1",
            "Toro 6.2 test 1 (Sod, t 0.25)",
            "sod-t1",
            vec!["time.t_end=0.25".into()],
        ),
        one(
            "toro2",
            "Toro 4.1/6.2 test 2 (123, near-vacuum; scene toro2)",
            "toro2",
            vec![],
        ),
        one(
            "toro3",
            "Toro 4.1/6.2 test 3 (strong shock, p ratio 1e5; scene toro3)",
            "toro3",
            vec![],
        ),
        one(
            "toro62-4",
            "Toro 6.2 test 4 (strong shock, p ratio 1e4; scene toro4)",
            "toro4",
            vec![],
        ),
        wide(one(
            "toro41-4",
            "Toro 4.1 test 4 (colliding shocks, x0 0.4; scene toro5 on [-0.5, 1.5])",
            "toro5",
            riemann(collide_l, collide_r, 0.4, 0.035),
        )),
        wide(one(
            "toro62-5",
            "Toro 6.2 test 5 (colliding shocks, x0 0.5; scene toro5 on [-0.5, 1.5])",
            "toro5",
            vec![],
        )),
        wide(one(
            "toro41-5",
            "Toro 4.1 test 5 (test 3 from a moving frame, x0 0.8; on [-0.5, 1.5])",
            "sod-t1",
            riemann([1.0, -19.59745, 1000.0], [1.0, -19.59745, 0.01], 0.8, 0.012),
        )),
        one(
            "lax",
            "Lax (x0 0.5, t 0.14)",
            "sod-t1",
            riemann([0.445, 0.698, 3.528], [0.5, 0.0, 0.571], 0.5, 0.14),
        ),
        one(
            "leblanc",
            "LeBlanc (rho ratio 1e3, p ratio 1e9, gamma 5/3, t 6)",
            "leblanc",
            vec![],
        ),
        one(
            "sod-disordered",
            "Sod on disordered particles (0.45 spacing)",
            "sod-disordered",
            vec![],
        ),
    ];
    v.push(ExtremeCase {
        key: "sedov",
        label: "2D point blast (Sedov-like; lattice n x n)",
        scene: "sedov",
        // The same deposit radius at every size (0.025 holds no particle on
        // coarse lattices).
        sets: vec!["initial.radius=0.05".into()],
        dim: 2,
        size_key: "particles.n",
        sizes: if quick { vec![20, 30] } else { vec![40, 100] },
        scale: 1,
        reference: Reference::None,
    });
    for (key, label) in [
        ("bwp1", "BWP1 (polar disk; generators)"),
        ("bwp2", "BWP2 (polar disk; generators)"),
    ] {
        v.push(ExtremeCase {
            key,
            label,
            scene: key,
            sets: vec!["particles.set=\"polar\"".into()],
            dim: 2,
            size_key: "particles.generators",
            sizes: if quick {
                vec![400, 800]
            } else {
                vec![2000, 10000]
            },
            scale: 1,
            reference: Reference::Radial(key),
        });
    }
    v
}

/// CFL numbers of the sweep (measured against h = 2 × spacing).
pub const CFL_SWEEP: [f64; 9] = [0.2, 0.4, 0.6, 0.8, 1.0, 1.2, 1.6, 2.4, 3.2];

/// Cells of the radial reference of BWP1/BWP2 in this suite.
pub const RADIAL_CELLS: usize = 4000;

/// Did a stored case finish with positive states?
pub fn passed(c: &StoredCase) -> bool {
    let s = &c.summary;
    s.failure.is_none()
        && !s.hit_step_cap
        && s.min_rho > 0.0
        && s.min_p > 0.0
        && s.min_rho.is_finite()
        && s.min_p.is_finite()
}

/// Why a stored case failed to finish ("" if it finished with positive states).
pub fn failure_reason(c: &StoredCase) -> String {
    let s = &c.summary;
    if let Some(f) = &s.failure {
        return f.clone();
    }
    if s.hit_step_cap {
        return format!(
            "did not reach t_end within {} steps (t = {:.4e}, smallest dt {:.2e}): the time step collapsed",
            s.steps, s.t_final, s.dt_min
        );
    }
    if !passed(c) {
        return format!(
            "non-positive state recorded (min rho {:e}, min p {:e})",
            s.min_rho, s.min_p
        );
    }
    String::new()
}

/// The smallest density and pressure of a scene's initial data.
pub fn data_minimum(scene: &Scene) -> (f64, f64) {
    let pick = |s: &[f64]| (s[0], s[s.len() - 1]);
    let states: Vec<(f64, f64)> = match &scene.initial {
        Initial::Riemann { left, right, .. } => vec![pick(left), pick(right)],
        Initial::Radial {
            inside, outside, ..
        } => vec![pick(inside), pick(outside)],
        Initial::Uniform { state } => vec![pick(state)],
        Initial::PointBlast { ambient, .. } => vec![pick(ambient)],
        Initial::Exact { .. } => vec![],
    };
    states.iter().fold((f64::INFINITY, f64::INFINITY), |a, s| {
        (a.0.min(s.0), a.1.min(s.1))
    })
}

/// One run of the sweep with its measures.
#[derive(Clone, Debug)]
pub struct Row {
    /// Case index in the suite.
    pub case: usize,
    /// Scheme.
    pub scheme: SchemeKind,
    /// Size (particles per side in 1D and on the lattice; generators on the disk).
    pub n: usize,
    /// Moving particles.
    pub particles: usize,
    /// The stored run.
    pub data: StoredCase,
    /// L1 errors of ρ, u (|v| in 2D) and p, when measured.
    pub l1: Option<[f64; 3]>,
    /// Smallest ρ and p of the initial data.
    pub data_min: (f64, f64),
    /// Spurious extrema of the final ρ and p at the amplitudes of
    /// [`SPURIOUS_TOLS`] (1D Riemann problems that finished; issue 26).
    pub spurious: Option<Vec<usize>>,
}

impl Row {
    /// Finished with positive states.
    pub fn finished(&self) -> bool {
        passed(&self.data)
    }
}

/// The observed order between two resolutions, `log(e0/e1) / log(h0/h1)` with
/// `h ∝ particles^(−1/D)`.
pub fn observed_order(e0: f64, e1: f64, n0: usize, n1: usize, dim: usize) -> f64 {
    (e0 / e1).ln() / ((n1 as f64 / n0 as f64).ln() / dim as f64)
}

/// The verdict of one row given the previous resolution's row of the same case
/// and scheme: `Ok(())`, or the reason it fails.
pub fn verdict(row: &Row, prev: Option<&Row>) -> Result<(), String> {
    if !row.finished() {
        return Err(failure_reason(&row.data));
    }
    if let (Some(e), Some(p)) = (row.l1, prev) {
        let Some(e0) = p.l1.filter(|_| p.finished()) else {
            return Err(format!(
                "no L1 at the previous size N = {} to compare with",
                p.n
            ));
        };
        let names = ["rho", "u", "p"];
        let up: Vec<String> = (0..3)
            .filter(|&k| e[k] >= e0[k])
            .map(|k| {
                format!(
                    "L1 {} {} -> {}",
                    names[k],
                    sci(Some(e0[k])),
                    sci(Some(e[k]))
                )
            })
            .collect();
        if !up.is_empty() {
            return Err(format!(
                "L1 does not fall from N = {}: {}",
                p.n,
                up.join(", ")
            ));
        }
    }
    Ok(())
}

/// The scene of a case for a scheme at size `n` with a step cap.
pub fn scene_of(
    case: &ExtremeCase,
    scheme: SchemeKind,
    n: usize,
    max_steps: usize,
) -> Result<Scene, String> {
    scene_with(case, scheme, n, max_steps, &[])
}

/// [`scene_of`] with the user's overrides (`--set`) applied after the case's
/// own and the scheme's.
pub fn scene_with(
    case: &ExtremeCase,
    scheme: SchemeKind,
    n: usize,
    max_steps: usize,
    extra: &[String],
) -> Result<Scene, String> {
    let mut sets = case.sets.clone();
    sets.extend(scheme.sets());
    sets.push(format!("{}={}", case.size_key, n * case.scale));
    sets.push(format!("time.max_steps={max_steps}"));
    sets.extend(extra.iter().cloned());
    named_scene(case.scene, &sets)
}

/// The keys the suite sets itself, which `--set` may not change.
pub const SUITE_KEYS: [&str; 6] = [
    "scheme.degree",
    "scheme.preset",
    "scheme.cfl",
    "time.max_steps",
    "particles.n",
    "particles.generators",
];

/// Refuses a `--set` without `=` or of a key in [`SUITE_KEYS`].
pub fn check_sets(sets: &[String]) -> Result<(), String> {
    for s in sets {
        let Some((key, _)) = s.split_once('=') else {
            return Err(format!("--set {s}: expected KEY=VALUE"));
        };
        let key = key.trim();
        if SUITE_KEYS.contains(&key) {
            return Err(format!(
                "--set {s}: `{key}` is set by the extremes suite itself (it may not be overridden: {})",
                SUITE_KEYS.join(", ")
            ));
        }
    }
    Ok(())
}

fn radial_l1(data: &StoredCase, reference: &RadialSolution) -> Result<[f64; 3], String> {
    let m = measures(data, reference)?;
    Ok([m.l1_rho, m.l1_v, m.l1_p])
}

/// What a planned case is in the report.
enum Slot {
    /// Case `k` of the suite, a scheme, a size.
    Suite(usize, SchemeKind, usize),
    /// The CFL sweep: a CFL number and a scheme.
    Cfl(f64, SchemeKind),
}

/// The rows of the suite (suite, scheme, size order), the CFL sweep's rows,
/// the ids of the cases the store does not hold (`--report` only), and the
/// cases not given to an external solver (id and why).
pub type Swept = (
    Vec<Row>,
    Vec<(f64, SchemeKind, StoredCase)>,
    Vec<String>,
    Vec<(String, String)>,
);

/// The schemes of the rows in report order: the built-in three, then an
/// external one if present.
pub fn schemes_of(rows: &[Row]) -> Vec<SchemeKind> {
    let mut v = SCHEMES.to_vec();
    for r in rows {
        if !v.contains(&r.scheme) {
            v.push(r.scheme);
        }
    }
    v
}

/// Plans every case of the suite and the CFL sweep, has [`drive_store`] do what the
/// options ask (`None`: that was all, e.g. `--list-cases` or `--case`), and
/// returns the rows of the cases at hand.
pub fn sweep(
    args: &Args,
    ext: Option<&std::sync::Arc<crate::harness::external::External>>,
) -> Result<Option<Swept>, String> {
    check_sets(&args.sets)?;
    let cases = suite_for(args);
    let mut plan = Vec::new();
    let mut slots = Vec::new();
    for (k, case) in cases.iter().enumerate() {
        for scheme in SCHEMES {
            for &n in &case.sizes {
                let scene = scene_with(case, scheme, n, args.max_steps, &args.sets)?;
                // The final particles: the radial L1 of the blasts and the
                // spurious-extrema count of the Riemann problems need them.
                let keep = !matches!(case.reference, Reference::None);
                let slug = format!("{}-{}-n{n}", case.key, scheme.name());
                plan.push(Planned::new(&slug, scene, keep, "")?);
                slots.push(Slot::Suite(k, scheme, n));
            }
        }
    }
    for c in CFL_SWEEP {
        for scheme in SCHEMES {
            let mut sets = scheme.sets();
            sets.push(format!("scheme.cfl={c}"));
            sets.push(format!("time.max_steps={}", args.max_steps));
            sets.extend(args.sets.iter().cloned());
            let scene = named_scene("sod-t1", &sets)?;
            plan.push(Planned::new(
                &format!("cfl{c}-{}", scheme.name()),
                scene,
                false,
                "",
            )?);
            slots.push(Slot::Cfl(c, scheme));
        }
    }
    let mut skipped = Vec::new();
    if let Some(x) = ext {
        let scheme = SchemeKind::External(x.name);
        for (k, case) in cases.iter().enumerate() {
            for &n in &case.sizes {
                let scene = scene_with(case, scheme, n, args.max_steps, &args.sets)?;
                let slug = format!("{}-n{n}", case.key);
                let keep = !matches!(case.reference, Reference::None);
                if let Some(p) = Planned::external(&slug, scene, keep, x, &mut skipped)? {
                    plan.push(p);
                    slots.push(Slot::Suite(k, scheme, n));
                }
            }
        }
        skipped.push((
            "the CFL sweep".into(),
            "it varies sphmood's own CFL number (`scheme.cfl`), which an external program does not read".into(),
        ));
    }
    let Some(Stored {
        cases: results,
        missing,
        ..
    }) = drive_store("extremes", &plan, &args.sweep, args.fresh, None)?
    else {
        return Ok(None);
    };
    let mut refs: Vec<(&str, RadialSolution)> = Vec::new();
    for c in &cases {
        if let Reference::Radial(name) = c.reference {
            if refs.iter().any(|(n, _)| *n == name) {
                continue;
            }
            let prob = if name == "bwp1" {
                RadialProblem::bwp1(RADIAL_CELLS)
            } else {
                RadialProblem::bwp2(RADIAL_CELLS)
            };
            eprintln!("  reference {name}: {RADIAL_CELLS} cells");
            refs.push((
                name,
                prob.solve()
                    .map_err(|e| format!("radial reference {name}: {e}"))?,
            ));
        }
    }
    let mut rows = Vec::new();
    let mut cfl = Vec::new();
    for ((slot, data), p) in slots.into_iter().zip(results).zip(&plan) {
        let Some(data) = data else { continue };
        match slot {
            Slot::Cfl(c, scheme) => cfl.push((c, scheme, data)),
            Slot::Suite(k, scheme, n) => {
                let case = &cases[k];
                let l1 = if !passed(&data) {
                    None
                } else {
                    match case.reference {
                        Reference::Riemann => match (data.l1("rho"), data.l1("u"), data.l1("p")) {
                            (Some(a), Some(b), Some(c)) => Some([a, b, c]),
                            _ => None,
                        },
                        Reference::Radial(name) => {
                            let r = &refs.iter().find(|(n, _)| *n == name).unwrap().1;
                            Some(radial_l1(&data, r)?)
                        }
                        Reference::None => None,
                    }
                };
                let spurious = match (&case.reference, &data.profile) {
                    (Reference::Riemann, Some(prof)) if passed(&data) => spurious_extrema_1d(
                        &p.scene,
                        &prof.col("x"),
                        &prof.col("rho"),
                        &prof.col("p"),
                        data.summary.t_final,
                        &SPURIOUS_TOLS,
                    )?,
                    _ => None,
                };
                rows.push(Row {
                    case: k,
                    scheme,
                    n,
                    particles: data.summary.particles,
                    data_min: data_minimum(&p.scene),
                    l1,
                    spurious,
                    data,
                });
            }
        }
    }
    Ok(Some((rows, cfl, missing, skipped)))
}

/// `--levels L`: a whole number of sizes, at least 1 (clap names the option
/// and exits 2 otherwise).
fn parse_levels(s: &str) -> Result<usize, String> {
    match s.parse::<usize>() {
        Ok(l) if l >= 1 => Ok(l),
        _ => Err(format!("must be a whole number of sizes >= 1, got {s:?}")),
    }
}

/// The suite with the sizes `--levels` keeps.
pub fn suite_for(args: &Args) -> Vec<ExtremeCase> {
    let mut v = suite(args.quick);
    if let Some(l) = args.levels {
        for c in &mut v {
            let keep = if c.dim == 1 { l } else { l.saturating_sub(2) };
            c.sizes.truncate(keep.max(1));
        }
    }
    v
}

fn out_dir(
    args: &Args,
    ext: Option<&std::sync::Arc<crate::harness::external::External>>,
) -> Result<PathBuf, String> {
    if let (None, Some(x)) = (&args.out, ext) {
        return Ok(crate::harness::external::default_out("extremes", x));
    }
    Ok(args.out.clone().unwrap_or_else(|| {
        reports_dir().join(if args.quick {
            "extremes-quick"
        } else {
            "extremes"
        })
    }))
}

/// The previous-size row of the same case and scheme.
pub fn previous<'a>(rows: &'a [Row], r: &Row) -> Option<&'a Row> {
    rows.iter()
        .filter(|q| q.case == r.case && q.scheme == r.scheme && q.n < r.n)
        .max_by_key(|q| q.n)
}

/// Does a case pass for a scheme (every size passes)?
pub fn case_passes(rows: &[Row], case: usize, scheme: SchemeKind) -> Result<(), String> {
    for r in rows.iter().filter(|r| r.case == case && r.scheme == scheme) {
        verdict(r, previous(rows, r)).map_err(|e| format!("N = {}: {e}", r.n))?;
    }
    Ok(())
}

/// Runs the suite and writes `report.md`, `results.csv`, `results.json` and the convergence
/// figures to `reports/extremes/` (or `--out`).
pub fn run(args: &Args) -> Result<bool, String> {
    let start = std::time::Instant::now();
    let ext = args.external.solver()?;
    let out = out_dir(args, ext.as_ref())?;
    let Some((rows, cfl, missing, skipped)) = sweep(args, ext.as_ref())? else {
        return Ok(true);
    };
    std::fs::create_dir_all(&out).map_err(|e| format!("{}: {e}", out.display()))?;
    let cases = suite_for(args);
    let f = |x: f64| {
        if x.is_finite() {
            format!("{x:.6e}")
        } else {
            "n/a".into()
        }
    };
    let mut csv = String::from(
        "case,scheme,n,particles,finished,pass,l1_rho,l1_u,l1_p,order_rho,order_u,order_p,min_rho,min_p,data_min_rho,data_min_p,mass_drift,energy_drift,steps,wall_s,reason\n",
    );
    for r in &rows {
        let s = &r.data.summary;
        let prev = previous(&rows, r);
        let v = verdict(r, prev);
        let ord = order_of(&cases, r, prev);
        let e = r.l1.unwrap_or([f64::NAN; 3]);
        let _ = writeln!(
            csv,
            "{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{:.3},\"{}\"",
            cases[r.case].key,
            r.scheme.name(),
            r.n,
            r.particles,
            r.finished(),
            v.is_ok(),
            f(e[0]),
            f(e[1]),
            f(e[2]),
            f(ord[0]),
            f(ord[1]),
            f(ord[2]),
            f(s.min_rho),
            f(s.min_p),
            f(r.data_min.0),
            f(r.data_min.1),
            f(s.drift.mass),
            f(s.drift.energy),
            s.steps,
            s.wall_s,
            v.err().unwrap_or_default().replace('"', "'")
        );
    }
    std::fs::write(out.join("results.csv"), csv).map_err(|e| e.to_string())?;
    report::write_results(&out, &cases, &rows, &cfl)?;
    figures(&out, &cases, &rows)?;
    let mut m = report::report(args, &cases, &rows, &cfl, start.elapsed().as_secs_f64());
    if let Some(x) = &ext {
        m.push_str(&crate::harness::external::report_section(x, &skipped));
    }
    m.push_str(&missing_note("extremes", &missing));
    std::fs::write(out.join("report.md"), &m).map_err(|e| e.to_string())?;
    eprintln!("wrote {}", out.join("report.md").display());
    let claims: Vec<Claim> = schemes_of(&rows)
        .iter()
        .filter(|&&s| rows.iter().any(|r| r.scheme == s))
        .map(|&scheme| {
            let verdicts: Vec<(usize, Result<(), String>)> = (0..cases.len())
                .filter(|&k| rows.iter().any(|r| r.case == k && r.scheme == scheme))
                .map(|k| (k, case_passes(&rows, k, scheme)))
                .collect();
            let failed: Vec<&str> = verdicts
                .iter()
                .filter(|(_, v)| v.is_err())
                .map(|(k, _)| cases[*k].label)
                .collect();
            Claim {
                text: format!(
                    "{} passes every case ({} of {}){}",
                    scheme.name(),
                    verdicts.len() - failed.len(),
                    verdicts.len(),
                    if failed.is_empty() {
                        String::new()
                    } else {
                        format!("; not: {}", failed.join("; "))
                    }
                ),
                holds: Some(failed.is_empty()),
            }
        })
        .collect();
    print_summary(&first_table(&m), &claims);
    if !report_complete(&missing) {
        return Ok(false);
    }
    Ok(true)
}

fn order_of(cases: &[ExtremeCase], r: &Row, prev: Option<&Row>) -> [f64; 3] {
    let (Some(e1), Some(p)) = (r.l1, prev) else {
        return [f64::NAN; 3];
    };
    let Some(e0) = p.l1 else {
        return [f64::NAN; 3];
    };
    let dim = cases[r.case].dim;
    let (n0, n1) = if dim == 1 {
        (p.n, r.n)
    } else {
        (p.particles, r.particles)
    };
    std::array::from_fn(|k| observed_order(e0[k], e1[k], n0, n1, dim))
}

fn figures(out: &std::path::Path, cases: &[ExtremeCase], rows: &[Row]) -> Result<(), String> {
    for (var, k, stem) in [("ρ", 0, "convergence_rho"), ("p", 2, "convergence_p")] {
        let mut panels = Vec::new();
        for (ci, c) in cases.iter().enumerate() {
            if c.reference == Reference::None {
                continue;
            }
            let mut series = Vec::new();
            for (si, s) in schemes_of(rows).into_iter().enumerate() {
                let pts: Vec<(f64, f64)> = rows
                    .iter()
                    .filter(|r| r.case == ci && r.scheme == s)
                    .filter_map(|r| r.l1.map(|e| (r.n as f64, e[k])))
                    .filter(|p| p.1 > 0.0)
                    .collect();
                if pts.is_empty() {
                    continue;
                }
                let marker = [
                    Marker::Square,
                    Marker::Triangle,
                    Marker::Circle,
                    Marker::Dot,
                ][si.min(3)];
                series.push(
                    Series::new(
                        s.name(),
                        pts.iter().map(|p| p.0).collect(),
                        pts.iter().map(|p| p.1).collect(),
                        Style::LineMarkers(marker),
                    )
                    .with_color(si),
                );
            }
            if series.is_empty() {
                continue;
            }
            let mut axes = Axes::new(
                c.key,
                if c.dim == 1 { "N" } else { "size" },
                format!("L1 {var}"),
            )
            .log_log();
            // Every size of the sweep labelled (100 … 800 is less than a decade).
            axes.x_ticks = Some(c.sizes.iter().map(|&n| n as f64).collect());
            // First order in h, the rate a scheme can reach with a discontinuity:
            // slope −1 against N (1D) or a lattice's n, −1/2 against a count of
            // generators (h ∝ count^(−1/2)); beside the last series with two sizes.
            let slope = if c.size_key == "particles.generators" {
                -0.5
            } else {
                -1.0
            };
            let guides = series
                .iter()
                .rposition(|s| s.x.len() >= 2)
                .map(|i| vec![SlopeGuide::new(slope, "order 1").near(i, None)])
                .unwrap_or_default();
            panels.push(Panel::Xy {
                axes,
                series,
                legend: true,
                guides,
            });
        }
        if panels.is_empty() {
            continue;
        }
        let cols = 4.min(panels.len());
        let mut fig = Figure::new(panels, cols);
        fig.panel_width = 420;
        fig.panel_height = 320;
        fig.title = Some(format!("L1 {var} against resolution"));
        save(&fig, &out.join(stem)).map_err(|e| e.to_string())?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::solver::time::RunSummary;

    fn row(n: usize, l1: [f64; 3], failure: Option<&str>) -> Row {
        let summary = RunSummary {
            min_rho: 1.0,
            min_p: 1.0,
            failure: failure.map(str::to_string),
            ..RunSummary::default()
        };
        Row {
            case: 0,
            scheme: SchemeKind::Robust,
            n,
            particles: n,
            data: StoredCase {
                summary,
                errors: Default::default(),
                profile: None,
            },
            l1: failure.is_none().then_some(l1),
            data_min: (1.0, 1.0),
            spurious: None,
        }
    }

    #[test]
    fn observed_order_of_a_second_order_error() {
        assert!((observed_order(4.0, 1.0, 100, 200, 1) - 2.0).abs() < 1e-12);
        // 2D: four times the particles halve h.
        assert!((observed_order(4.0, 1.0, 100, 400, 2) - 2.0).abs() < 1e-12);
    }

    #[test]
    fn a_row_passes_only_when_it_finishes_and_every_l1_falls() {
        let a = row(100, [1.0, 1.0, 1.0], None);
        assert!(verdict(&a, None).is_ok());
        assert!(verdict(&row(200, [0.5, 0.5, 0.5], None), Some(&a)).is_ok());
        let e = verdict(&row(200, [0.5, 1.2, 0.5], None), Some(&a)).unwrap_err();
        assert!(e.contains("L1 u") && !e.contains("L1 rho"), "{e}");
        let e = verdict(
            &row(200, [0.5; 3], Some("particles 3 and 4 changed order")),
            Some(&a),
        )
        .unwrap_err();
        assert!(e.contains("changed order"), "{e}");
        let e = verdict(
            &row(400, [0.1; 3], None),
            Some(&row(200, [0.5; 3], Some("x"))),
        )
        .unwrap_err();
        assert!(e.contains("no L1 at the previous size"), "{e}");
    }
}
