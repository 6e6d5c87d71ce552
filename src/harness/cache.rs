//! Cases in a study's case store: what a stored case holds ([`StoredCase`]),
//! its fingerprint (the scene as run and the solver's source hash), lookup with
//! the reason a stale entry is not reused, and computing a case into the store.

use crate::harness::case::{DynParticles, run_case};
use crate::harness::errors::Errors;
use crate::harness::external::External;
use crate::harness::run::{CheckpointFile, ExternalRun, RunOptions};
use crate::harness::store::{self, CaseStore};
use crate::scene::Scene;
use crate::solver::particles::Particles;
use crate::solver::physics::IdealGas;
use crate::solver::time::RunSummary;
use serde::{Deserialize, Serialize};
use std::sync::Arc;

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
    store: &CaseStore,
    id: &str,
    scene: &Scene,
    keep_profile: bool,
    fresh: bool,
) -> Result<StoredCase, String> {
    cached_case_from(store, id, scene, keep_profile, fresh, None).map(|c| c.0)
}

/// The code that keys a case: the built-in solver's source hash
/// ([`code_hash`]), or an external program's fingerprint ([`External::code`])
/// with it.
fn code_of(scene: &Scene, ext: Option<&External>) -> String {
    match ext {
        None => code_hash(scene).to_string(),
        // The harness's own part of an external case (the initial particles
        // it writes, the exact solution and the error measures) is keyed by
        // the solver hash, which covers them.
        Some(x) => format!("{}+{}", x.code, code_hash(scene)),
    }
}

/// Fingerprint of a stored case: the scene as run, the solver source hash, and
/// whether the final particles are kept.
fn case_fingerprint(scene: &Scene, code: &str, keep_profile: bool) -> Result<String, String> {
    let scene_json = serde_json::to_string(scene).map_err(|e| e.to_string())?;
    let tag = if keep_profile { "profile" } else { "" };
    Ok(store::fingerprint(&[&scene_json, code, tag]))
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
/// code, or by one of the comma-separated solver hashes `alt_code`: the second
/// value is then true); never runs anything.
pub fn stored_case(
    store: &CaseStore,
    id: &str,
    scene: &Scene,
    keep_profile: bool,
    alt_code: Option<&str>,
    ext: Option<&External>,
) -> Result<Option<(StoredCase, bool)>, String> {
    use store::Lookup;
    let code = code_of(scene, ext);
    let fp = case_fingerprint(scene, &code, keep_profile)?;
    let why = match store.lookup::<StoredCase>(id, &fp) {
        Lookup::Hit(c) => {
            eprintln!("  {id}: reused (finished earlier with the same scene and code)");
            return Ok(Some((c, false)));
        }
        Lookup::Missing => {
            let now = case_about(scene, &code, keep_profile, ext)?;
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
            let now = case_about(scene, &code, keep_profile, ext)?;
            explain_stale(stored_about.as_ref(), &now)
        }
    };
    // `--reuse-code` may name several earlier hashes, comma-separated.
    for alt in alt_code
        .into_iter()
        .flat_map(|a| a.split(','))
        .map(str::trim)
        .filter(|a| !a.is_empty())
    {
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
fn case_about(
    scene: &Scene,
    code: &str,
    keep_profile: bool,
    ext: Option<&External>,
) -> Result<serde_json::Value, String> {
    let mut about = serde_json::json!({
        "scene": serde_json::to_value(scene).map_err(|e| e.to_string())?,
        "code": code,
        "profile": keep_profile,
    });
    if let Some(x) = ext {
        about["external"] = x.about();
    }
    Ok(about)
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
    if let (Some(a), Some(b)) = (old.get("external"), now.get("external")) {
        if a.get("command") != b.get("command") {
            why.push("a different external command line".into());
        }
        let files = |v: &serde_json::Value| v.get("files").and_then(|f| f.as_object()).cloned();
        if let (Some(fa), Some(fb)) = (files(a), files(b)) {
            let changed: Vec<&String> = fb.keys().filter(|k| fa.get(*k) != fb.get(*k)).collect();
            if !changed.is_empty() {
                let names: Vec<String> = changed.iter().map(|k| format!("`{k}`")).collect();
                why.push(format!("changed external file(s) {}", names.join(", ")));
            }
        }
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
    store: &CaseStore,
    id: &str,
    scene: &Scene,
    keep_profile: bool,
    fresh: bool,
    alt_code: Option<&str>,
) -> Result<(StoredCase, bool), String> {
    if !fresh {
        if let Some(found) = stored_case(store, id, scene, keep_profile, alt_code, None)? {
            // A process killed after storing the case but before removing its
            // checkpoint left the checkpoint behind: it is of no further use.
            let _ = std::fs::remove_file(store.checkpoint_path(id));
            return Ok(found);
        }
    }
    compute_case(store, id, scene, keep_profile, Some(""), None).map(|c| (c, false))
}

/// Runs a case and stores it under `id` (replacing any entry), with a progress
/// line if `progress` is given (the text before it: a sweep's `case k/N, study
/// ETA …`, empty outside a sweep); never looks in the store first.
pub fn compute_case(
    store: &CaseStore,
    id: &str,
    scene: &Scene,
    keep_profile: bool,
    progress: Option<&str>,
    ext: Option<&Arc<External>>,
) -> Result<StoredCase, String> {
    let code = code_of(scene, ext.map(|x| &**x));
    let fp = case_fingerprint(scene, &code, keep_profile)?;
    eprintln!("  {id}: running");
    // A checkpoint beside the case, keyed by its fingerprint, continued by a
    // rerun and removed once the case is stored.
    let checkpoint = CheckpointFile::new(store.checkpoint_path(id), fp.clone());
    let out = run_case(
        scene,
        &RunOptions {
            progress: progress.is_some(),
            checkpoint: Some(checkpoint.clone()),
            prefix: progress.unwrap_or_default().to_string(),
            exec: crate::harness::run::study_exec(),
            external: ext.map(|x| ExternalRun {
                solver: x.clone(),
                dir: store.dir().join("external").join(id),
            }),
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
        &case_about(scene, &code, keep_profile, ext.map(|x| &**x))?,
        &c,
    )?;
    checkpoint.remove()?;
    Ok(c)
}

/// Hash of the sources that determine numerical results (computed by `build.rs`).
pub const SOLVER_HASH: &str = env!("SPHMOOD_SOLVER_HASH");

/// As [`SOLVER_HASH`], also covering the AV-SPH module (for AV-SPH cases).
pub const AV_HASH: &str = env!("SPHMOOD_AV_HASH");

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
