//! Studies: sweeps of scenes with errors against exact references, reports and
//! gates. `run_case` is the one place that turns a scene into a finished,
//! measured case; every study and the `study run` command use it.

pub mod analysis;
pub mod convergence;
pub mod cost;
pub mod exact;
pub mod output;
pub mod provenance;
pub mod run;
pub mod slurm;
pub mod store;
pub mod sweep;

pub mod bench;
pub mod blast;
pub mod extremes;
pub mod ringleb;
pub mod ringleb_disorder;
pub mod sod;
pub mod vortex;
pub mod work_precision;

use crate::scene::setup::build;
use crate::scene::{Boundary, Initial, Scene};
use crate::solver::particles::Particles;
use crate::solver::physics::{IdealGas, Prim, Vect};
use crate::solver::sph_ale::scheme::GhostState;
use crate::solver::time::RunSummary;
use crate::study::analysis::{Norms, weighted_norms};
use crate::study::provenance::Provenance;
use crate::study::run::{RunOptions, run, run_with_ghosts};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// Particles of either dimension.
#[derive(Clone, Debug)]
pub enum DynParticles {
    /// 1D particles.
    One(Particles<1>),
    /// 2D particles.
    Two(Particles<2>),
}

/// Errors of a case against its exact solution: per variable, volume-weighted norms
/// (SCHEME.md §7). Keys: `rho`, `u`, `v`, `p`, `e` and, for Ringleb, `entropy`
/// (relative deviation of `p/ρ^γ`, eq. 17).
pub type Errors = BTreeMap<String, Norms>;

/// A finished case.
#[derive(Clone, Debug)]
pub struct CaseOutput {
    /// What the run did.
    pub summary: RunSummary,
    /// Errors against the exact solution (empty if none exists or the run failed).
    pub errors: Errors,
    /// Final particles.
    pub particles: DynParticles,
}

/// A pointwise exact solution `(x, t) ↦ [ρ, u, v, p]`.
type ExactAt = Arc<dyn Fn(&[f64], f64) -> Result<Vec<f64>, String> + Send + Sync>;

/// Reference data for a scene, if it has an exact solution, and whether it
/// depends on time.
fn exact_fn(scene: &Scene) -> Result<Option<(ExactAt, bool)>, String> {
    match &scene.initial {
        Initial::Exact { name, .. } if name == "ringleb" => Ok(Some((
            Arc::new(|x: &[f64], _t: f64| exact::ringleb(x)),
            false,
        ))),
        Initial::Exact {
            name,
            vortex: Some(v),
        } if name == "isentropic-vortex" => {
            let vx = exact::Vortex::new(scene.gamma, v.strength, &v.center, &v.velocity)?;
            Ok(Some((
                Arc::new(move |x: &[f64], t: f64| vx.state(x, t)),
                v.moves(),
            )))
        }
        _ => Ok(None),
    }
}

/// Builds, runs and measures a scene. A ghost layer holds the exact solution;
/// when that depends on time, at each stage's time.
pub fn run_case(scene: &Scene, opts: &RunOptions) -> Result<CaseOutput, String> {
    let ex = exact_fn(scene)?;
    let at0 = ex.clone().map(|(f, _)| move |x: &[f64]| f(x, 0.0));
    let exd: Option<&(dyn Fn(&[f64]) -> Result<Vec<f64>, String> + Sync)> = at0
        .as_ref()
        .map(|f| f as &(dyn Fn(&[f64]) -> Result<Vec<f64>, String> + Sync));
    match scene.dimension {
        1 => {
            let p = build::<1>(scene, exd)?;
            let r = run(scene, p, opts)?;
            let errors = if r.summary.failure.is_none() {
                errors_1d(scene, &r.particles, r.summary.t_final)?
            } else {
                Errors::new()
            };
            Ok(CaseOutput {
                summary: r.summary,
                errors,
                particles: DynParticles::One(r.particles),
            })
        }
        2 => {
            let p = build::<2>(scene, exd)?;
            let ghost: Option<GhostState<2>> = match &ex {
                Some((f, true)) if matches!(scene.boundary, Boundary::Ghost { .. }) => {
                    let f = f.clone();
                    Some(Arc::new(move |r: &Vect<2>, t: f64| {
                        let s = f(&[r[0], r[1]], t)?;
                        Ok(Prim {
                            rho: s[0],
                            vel: Vect::<2>::new(s[1], s[2]),
                            p: s[3],
                        })
                    }))
                }
                _ => None,
            };
            let r = run_with_ghosts(scene, p, opts, ghost)?;
            let errors = if r.summary.failure.is_none() {
                errors_2d(scene, &r.particles, r.summary.t_final)?
            } else {
                Errors::new()
            };
            Ok(CaseOutput {
                summary: r.summary,
                errors,
                particles: DynParticles::Two(r.particles),
            })
        }
        d => Err(format!("field `dimension`: must be 1 or 2, got {d}")),
    }
}

fn norms_of(errs: &BTreeMap<String, Vec<f64>>, w: &[f64]) -> Result<Errors, String> {
    errs.iter()
        .map(|(k, e)| Ok((k.clone(), weighted_norms(e, w)?)))
        .collect()
}

/// Errors of a 1D Riemann-problem scene against the exact solution at time `t`.
pub fn errors_1d(scene: &Scene, p: &Particles<1>, t: f64) -> Result<Errors, String> {
    let Initial::Riemann {
        interface,
        left,
        right,
    } = &scene.initial
    else {
        return Ok(Errors::new());
    };
    let gas = IdealGas::new(scene.gamma)?;
    let ex = exact::Riemann::new(left, right, scene.gamma, *interface)?;
    let mut e: BTreeMap<String, Vec<f64>> = BTreeMap::new();
    let mut w = Vec::new();
    for i in (0..p.len()).filter(|&i| !p.fixed[i]) {
        let s = gas.to_prim(&p.u(i));
        let x = ex.at(p.pos[i][0], t);
        w.push(p.vol[i]);
        e.entry("rho".into()).or_default().push(s.rho - x[0]);
        e.entry("u".into()).or_default().push(s.vel[0] - x[1]);
        e.entry("p".into()).or_default().push(s.p - x[2]);
        e.entry("e".into())
            .or_default()
            .push(gas.internal_energy(s.rho, s.p) - gas.internal_energy(x[0], x[2]));
    }
    norms_of(&e, &w)
}

/// Errors of a 2D scene with a pointwise exact solution (Ringleb; the isentropic
/// vortex at time `t`), including the entropy error of eq. 17.
pub fn errors_2d(scene: &Scene, p: &Particles<2>, t: f64) -> Result<Errors, String> {
    let Some((f, _)) = exact_fn(scene)? else {
        return Ok(Errors::new());
    };
    let gas = IdealGas::new(scene.gamma)?;
    let mut e: BTreeMap<String, Vec<f64>> = BTreeMap::new();
    let mut w = Vec::new();
    for i in (0..p.len()).filter(|&i| !p.fixed[i]) {
        let s = gas.to_prim(&p.u(i));
        let x = f(&[p.pos[i][0], p.pos[i][1]], t)?;
        w.push(p.vol[i]);
        let s_ex = gas.entropy(x[0], x[3]);
        e.entry("entropy".into())
            .or_default()
            .push((gas.entropy(s.rho, s.p) - s_ex) / s_ex);
        e.entry("rho".into()).or_default().push(s.rho - x[0]);
        e.entry("u".into()).or_default().push(s.vel[0] - x[1]);
        e.entry("v".into()).or_default().push(s.vel[1] - x[2]);
        e.entry("p".into()).or_default().push(s.p - x[3]);
    }
    norms_of(&e, &w)
}

/// `summary.json` of a run directory.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct RunRecord {
    /// The scene as run (after overrides).
    pub scene: Scene,
    /// What happened.
    pub summary: RunSummary,
    /// Errors against the exact solution.
    pub errors: Errors,
    /// Commit, machine, date, threads.
    pub provenance: Provenance,
}

/// Writes `particles.csv`, `summary.json` (and `particles.vtk` if asked) to `dir`.
pub fn write_run_dir(dir: &Path, scene: &Scene, case: &CaseOutput) -> Result<Vec<PathBuf>, String> {
    std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    let gas = IdealGas::new(scene.gamma)?;
    let csv = dir.join("particles.csv");
    let mut written = vec![csv.clone()];
    match &case.particles {
        DynParticles::One(p) => crate::study::output::write_particles_csv(&csv, p, &gas)?,
        DynParticles::Two(p) => crate::study::output::write_particles_csv(&csv, p, &gas)?,
    }
    if scene.output.vtk {
        let vtk = dir.join("particles.vtk");
        match &case.particles {
            DynParticles::One(p) => crate::study::output::write_vtk(&vtk, p, &gas)?,
            DynParticles::Two(p) => crate::study::output::write_vtk(&vtk, p, &gas)?,
        }
        written.push(vtk);
    }
    let rec = RunRecord {
        scene: scene.clone(),
        summary: case.summary.clone(),
        errors: case.errors.clone(),
        provenance: Provenance::collect(rayon::current_num_threads()),
    };
    let js = dir.join("summary.json");
    let text = serde_json::to_string_pretty(&rec).map_err(|e| e.to_string())?;
    std::fs::write(&js, text + "\n").map_err(|e| format!("{}: {e}", js.display()))?;
    written.push(js);
    Ok(written)
}

/// The repository's `reports/` directory.
pub fn reports_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("reports")
}

/// Loads a named scene with overrides.
pub fn named_scene(name: &str, sets: &[String]) -> Result<Scene, String> {
    Scene::load(&crate::scene::resolve(name)?, sets)
}

/// The final particle table of a case (non-fixed particles), kept for figures.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct Profile {
    /// Column names (`x`, `y`, `V`, `rho`, `u`, `v`, `p`, `e`).
    pub columns: Vec<String>,
    /// One row per particle.
    pub rows: Vec<Vec<f64>>,
}

impl Profile {
    /// The column called `name` (empty if absent).
    pub fn col(&self, name: &str) -> Vec<f64> {
        match self.columns.iter().position(|c| c == name) {
            Some(k) => self.rows.iter().map(|r| r[k]).collect(),
            None => Vec::new(),
        }
    }

    fn of<const D: usize>(p: &Particles<D>, gas: &IdealGas) -> Profile {
        let axes = ["x", "y", "z"];
        let vel = ["u", "v", "w"];
        let mut columns: Vec<String> = axes[..D].iter().map(|s| s.to_string()).collect();
        columns.push("V".into());
        columns.push("rho".into());
        columns.extend(vel[..D].iter().map(|s| s.to_string()));
        columns.push("p".into());
        columns.push("e".into());
        let rows = (0..p.len())
            .filter(|&i| !p.fixed[i])
            .map(|i| {
                let w = gas.to_prim(&p.u(i));
                let mut r: Vec<f64> = p.pos[i].iter().copied().collect();
                r.push(p.vol[i]);
                r.push(w.rho);
                r.extend(w.vel.iter().copied());
                r.push(w.p);
                r.push(gas.internal_energy(w.rho, w.p));
                r
            })
            .collect();
        Profile { columns, rows }
    }
}

/// What a study keeps of a case: enough to tabulate and plot it without rerunning.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct StoredCase {
    /// What the run did.
    pub summary: RunSummary,
    /// Errors against the exact solution.
    pub errors: Errors,
    /// Final particles, if the study asked to keep them.
    pub profile: Option<Profile>,
}

impl StoredCase {
    /// The L1 norm of a variable's error, if measured.
    pub fn l1(&self, var: &str) -> Option<f64> {
        self.errors.get(var).map(|n| n.l1).filter(|x| x.is_finite())
    }

    /// The L2 norm of a variable's error, if measured.
    pub fn l2(&self, var: &str) -> Option<f64> {
        self.errors.get(var).map(|n| n.l2).filter(|x| x.is_finite())
    }
}

/// Runs a case unless the store holds it for the same scene and code; stores it
/// as soon as it finishes (an interrupted study loses only the running case).
/// The fingerprint covers the scene as run and [`SOLVER_HASH`], a hash of every
/// source file that computes results (solver and exact references; not the report,
/// plotting or study code), so editing a report does not force a rerun but any
/// change to the numerics does.
pub fn cached_case(
    store: &crate::study::store::CaseStore,
    id: &str,
    scene: &Scene,
    keep_profile: bool,
    fresh: bool,
) -> Result<StoredCase, String> {
    cached_case_from(store, id, scene, keep_profile, fresh, None).map(|c| c.0)
}

/// Fingerprint of a stored case: the scene as run, the solver source hash, and
/// whether the final particles are kept.
fn case_fingerprint(scene: &Scene, code: &str, keep_profile: bool) -> Result<String, String> {
    let scene_json = serde_json::to_string(scene).map_err(|e| e.to_string())?;
    let tag = if keep_profile { "profile" } else { "" };
    Ok(crate::study::store::fingerprint(&[&scene_json, code, tag]))
}

/// Fingerprint of a scene as run by this code (the scene and the solver
/// hash): the key of a `study run` checkpoint.
pub fn run_fingerprint(scene: &Scene) -> Result<String, String> {
    case_fingerprint(scene, code_hash(scene), false)
}

/// The source hash that keys stored results of `scene`: [`AV_HASH`] for AV-SPH
/// scenes (their module is outside [`SOLVER_HASH`]), else [`SOLVER_HASH`].
pub fn code_hash(scene: &Scene) -> &'static str {
    if scene.scheme.name == crate::scene::SchemeName::AvSph {
        AV_HASH
    } else {
        SOLVER_HASH
    }
}

/// The finished case `id` of `scene` in `store`, if there is one (computed by this
/// code, or by the solver hash `alt_code`: the second value is then true);
/// never runs anything.
pub fn stored_case(
    store: &crate::study::store::CaseStore,
    id: &str,
    scene: &Scene,
    keep_profile: bool,
    alt_code: Option<&str>,
) -> Result<Option<(StoredCase, bool)>, String> {
    use crate::study::store::Lookup;
    let fp = case_fingerprint(scene, code_hash(scene), keep_profile)?;
    let why = match store.lookup::<StoredCase>(id, &fp) {
        Lookup::Hit(c) => {
            eprintln!("  {id}: reused (finished earlier with the same scene and code)");
            return Ok(Some((c, false)));
        }
        Lookup::Missing => {
            let now = case_about(scene, code_hash(scene), keep_profile)?;
            match id
                .rsplit_once('-')
                .map(|(slug, _)| store.others_like(slug, id))
            {
                Some(others) if !others.is_empty() => format!(
                    "not in the store; {} other case(s) named {}-…: {}",
                    others.len(),
                    id.rsplit_once('-').map_or(id, |x| x.0),
                    explain_stale(others[0].1.as_ref(), &now)
                ),
                _ => "not in the store".to_string(),
            }
        }
        Lookup::Corrupt(e) => format!("the stored entry is unusable ({e})"),
        Lookup::Stale { stored_about, .. } => {
            let now = case_about(scene, code_hash(scene), keep_profile)?;
            explain_stale(stored_about.as_ref(), &now)
        }
    };
    if let Some(alt) = alt_code {
        let fp_alt = case_fingerprint(scene, alt, keep_profile)?;
        if let Some(c) = store.get::<StoredCase>(id, &fp_alt) {
            eprintln!("  {id}: reused from solver {alt} (--reuse-code)");
            return Ok(Some((c, true)));
        }
    }
    eprintln!("  {id}: not reused: {why}");
    Ok(None)
}

/// What a case's fingerprint is made of, recorded with the stored case so a
/// later run can say why it does not reuse it.
fn case_about(scene: &Scene, code: &str, keep_profile: bool) -> Result<serde_json::Value, String> {
    Ok(serde_json::json!({
        "scene": serde_json::to_value(scene).map_err(|e| e.to_string())?,
        "code": code,
        "profile": keep_profile,
    }))
}

/// Why a stored case with another fingerprint is not reused: a different solver
/// hash, the scene fields that differ (dotted paths), or whether particles are
/// kept; entries written before the parts were recorded can only say that the
/// fingerprint differs.
pub fn explain_stale(stored: Option<&serde_json::Value>, now: &serde_json::Value) -> String {
    let Some(old) = stored else {
        return "stored under another fingerprint (the entry predates recorded fingerprint parts: scene or solver changed)".into();
    };
    let mut why = Vec::new();
    if old.get("code") != now.get("code") {
        why.push(format!(
            "different solver hash ({} stored, {} now)",
            old.get("code").and_then(|v| v.as_str()).unwrap_or("?"),
            now.get("code").and_then(|v| v.as_str()).unwrap_or("?")
        ));
    }
    let mut fields = Vec::new();
    json_differences(
        old.get("scene").unwrap_or(&serde_json::Value::Null),
        now.get("scene").unwrap_or(&serde_json::Value::Null),
        "",
        &mut fields,
    );
    if !fields.is_empty() {
        let more = fields.len().saturating_sub(5);
        fields.truncate(5);
        let mut t = format!("different scene ({})", fields.join(", "));
        if more > 0 {
            t = format!("{t} and {more} more");
        }
        why.push(t);
    }
    if old.get("profile") != now.get("profile") {
        why.push("the stored case keeps particles differently".into());
    }
    if why.is_empty() {
        why.push(
            "stored under another fingerprint (same recorded parts: fingerprint rule changed)"
                .into(),
        );
    }
    why.join("; ")
}

/// Dotted paths at which two JSON values differ (missing fields included).
fn json_differences(
    a: &serde_json::Value,
    b: &serde_json::Value,
    path: &str,
    out: &mut Vec<String>,
) {
    use serde_json::Value;
    match (a, b) {
        (Value::Object(x), Value::Object(y)) => {
            let keys: std::collections::BTreeSet<&String> = x.keys().chain(y.keys()).collect();
            for k in keys {
                let p = if path.is_empty() {
                    k.clone()
                } else {
                    format!("{path}.{k}")
                };
                match (x.get(k), y.get(k)) {
                    (Some(u), Some(v)) => json_differences(u, v, &p, out),
                    _ => out.push(p),
                }
            }
        }
        _ if a != b => out.push(if path.is_empty() {
            "(whole)".into()
        } else {
            path.to_string()
        }),
        _ => {}
    }
}

/// As [`cached_case`]; with `alt_code`, a case stored by the solver whose hash is
/// `alt_code` (same scene) is reused too, and the second value says so — for
/// reusing results of an earlier code version that the caller has shown to give
/// the same numbers; reports must say which cases were reused that way.
pub fn cached_case_from(
    store: &crate::study::store::CaseStore,
    id: &str,
    scene: &Scene,
    keep_profile: bool,
    fresh: bool,
    alt_code: Option<&str>,
) -> Result<(StoredCase, bool), String> {
    if !fresh {
        if let Some(found) = stored_case(store, id, scene, keep_profile, alt_code)? {
            return Ok(found);
        }
    }
    compute_case(store, id, scene, keep_profile, true).map(|c| (c, false))
}

/// The label the progress line of the running case starts with (`case k/N,
/// study ETA …`), set by the sweep driver; empty outside a sweep.
static CASE_LABEL: std::sync::Mutex<String> = std::sync::Mutex::new(String::new());

/// Sets the label of the progress line of the case about to run.
pub fn set_case_label(label: String) {
    if let Ok(mut l) = CASE_LABEL.lock() {
        *l = label;
    }
}

/// Runs a case and stores it under `id` (replacing any entry), with a progress
/// bar if `progress`; never looks in the store first.
pub fn compute_case(
    store: &crate::study::store::CaseStore,
    id: &str,
    scene: &Scene,
    keep_profile: bool,
    progress: bool,
) -> Result<StoredCase, String> {
    let fp = case_fingerprint(scene, code_hash(scene), keep_profile)?;
    eprintln!("  {id}: running");
    // A checkpoint beside the case, keyed by its fingerprint, continued by a
    // rerun and removed once the case is stored.
    let checkpoint = crate::study::run::CheckpointFile::new(store.checkpoint_path(id), fp.clone());
    let out = run_case(
        scene,
        &RunOptions {
            progress,
            checkpoint: Some(checkpoint.clone()),
            prefix: CASE_LABEL.lock().map(|l| l.clone()).unwrap_or_default(),
            exec: crate::study::run::study_exec(),
            ..Default::default()
        },
    )?;
    let gas = IdealGas::new(scene.gamma)?;
    let profile = keep_profile.then(|| match &out.particles {
        DynParticles::One(p) => Profile::of(p, &gas),
        DynParticles::Two(p) => Profile::of(p, &gas),
    });
    let c = StoredCase {
        summary: out.summary,
        errors: out.errors,
        profile,
    };
    if let Some(f) = &c.summary.failure {
        eprintln!("  {id}: FAILED: {f}");
    } else {
        eprintln!(
            "  {id}: done in {:.2} s, {} steps",
            c.summary.wall_s, c.summary.steps
        );
    }
    store.put_described(
        id,
        &fp,
        &case_about(scene, code_hash(scene), keep_profile)?,
        &c,
    )?;
    checkpoint.remove()?;
    Ok(c)
}

/// Hash of the sources that determine numerical results (computed by `build.rs`).
pub const SOLVER_HASH: &str = env!("SPHMOOD_SOLVER_HASH");

/// As [`SOLVER_HASH`], also covering the AV-SPH module (for AV-SPH cases).
pub const AV_HASH: &str = env!("SPHMOOD_AV_HASH");

/// Formats an optional number in scientific notation, "n/a" when absent.
pub fn sci(x: Option<f64>) -> String {
    match x {
        Some(v) if v.is_finite() => crate::study::analysis::fmt_sci(v, 3),
        _ => "n/a".into(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    #[test]
    fn a_case_that_is_not_reused_says_why() {
        let now = json!({"scene": {"particles": {"n": 64}, "scheme": {"degree": 3}}, "code": "b", "profile": true});
        let same_code = json!({"scene": {"particles": {"n": 32}, "scheme": {"degree": 3}}, "code": "b", "profile": true});
        assert_eq!(
            explain_stale(Some(&same_code), &now),
            "different scene (particles.n)"
        );
        let other_code = json!({"scene": {"particles": {"n": 64}, "scheme": {"degree": 3}}, "code": "a", "profile": true});
        assert_eq!(
            explain_stale(Some(&other_code), &now),
            "different solver hash (a stored, b now)"
        );
        let missing =
            json!({"scene": {"particles": {"n": 64}, "scheme": {}}, "code": "b", "profile": false});
        let why = explain_stale(Some(&missing), &now);
        assert!(
            why.contains("scheme.degree") && why.contains("particles"),
            "{why}"
        );
        assert!(explain_stale(None, &now).contains("predates"));
    }
}
