//! Quick forms of the extremes suite (issue 8): the cases the scheme is meant to
//! survive — Toro 2 (near-vacuum), 3 and 4 (strong shocks), 5 (colliding shocks),
//! Sod on disordered particles, the 2D point blast — pass with the base scheme and
//! with SPH-MOOD-MLS cubic at reduced resolution; a far too large CFL fails
//! cleanly (a message naming step, time, particle and state; no NaN recorded);
//! and the work-precision timing protocol excludes the warm-up and reports the
//! spread of the repeats.

use sphmood::study::extremes::{failure_reason, passed};
use sphmood::study::run::RunOptions;
use sphmood::study::{StoredCase, named_scene, run_case};

fn quick(scene: &str, degree: usize, extra: &[&str]) -> StoredCase {
    let mut sets = vec![
        format!("scheme.degree={degree}"),
        "time.max_steps=20000".to_string(),
    ];
    sets.extend(extra.iter().map(|s| s.to_string()));
    let s = named_scene(scene, &sets).unwrap();
    let out = run_case(&s, &RunOptions::default()).unwrap();
    StoredCase {
        summary: out.summary,
        errors: out.errors,
        profile: None,
    }
}

#[test]
fn survivable_extremes_pass_in_quick_form() {
    let cases: [(&str, &[&str]); 6] = [
        ("toro2", &["particles.n=100"]),
        ("toro3", &["particles.n=100"]),
        ("toro4", &["particles.n=100"]),
        ("toro5", &["particles.n=100"]),
        ("sod-disordered", &["particles.n=100"]),
        ("sedov", &["particles.n=20", "initial.radius=0.05"]),
    ];
    for (scene, extra) in cases {
        for degree in [0, 3] {
            let c = quick(scene, degree, extra);
            assert!(
                passed(&c),
                "{scene} degree {degree}: {}",
                failure_reason(&c)
            );
            assert!(c.summary.min_rho > 0.0 && c.summary.min_p > 0.0);
            assert!(c.summary.drift.mass.is_finite() && c.summary.drift.energy.is_finite());
            if scene != "sedov" {
                let l1 = c.l1("rho").expect("an exact solution exists");
                assert!(l1.is_finite() && l1 > 0.0, "{scene}: L1 {l1}");
            }
        }
    }
}

#[test]
fn far_too_large_cfl_fails_cleanly() {
    for degree in [0, 3] {
        let c = quick("sod-t1", degree, &["particles.n=100", "scheme.cfl=5"]);
        assert!(!passed(&c));
        let msg = c
            .summary
            .failure
            .clone()
            .expect("the run must report a failure");
        assert!(
            msg.contains("step 1") && msg.contains("particle") && msg.contains("rho ="),
            "{msg}"
        );
        // Nothing non-finite is recorded as a result.
        assert!(
            c.errors.is_empty(),
            "no errors are measured for a failed run"
        );
        assert!(c.summary.min_rho.is_finite() && c.summary.min_p.is_finite());
        assert!(c.summary.drift.mass.is_finite() && c.summary.drift.energy.is_finite());
    }
}

#[test]
fn timing_protocol_excludes_warmup_and_reports_spread() {
    let p = sphmood::study::work_precision::measure("sod-t1", 50, 1, &[1, 0], 3).unwrap();
    assert!(p.warmup_s > 0.0, "the warm-up run is timed separately");
    assert!(
        p.wall_min <= p.wall_s && p.wall_s <= p.wall_max,
        "median inside the spread"
    );
    assert!(p.wall_max > 0.0 && p.cost > 0);
    assert!(p.error.is_some_and(|e| e.is_finite() && e > 0.0));
}

/// Issue 15: the robust preset on the colliding shocks (Toro Table 4.1 test 4,
/// on the widened particle domain of the suite) at N = 50 and 100 finishes,
/// stays positive and its L1 errors of ρ, u and p fall with N — the case's
/// verdict in `study extremes`.
#[test]
fn robust_preset_converges_on_the_colliding_shocks_in_quick_form() {
    use sphmood::study::extremes::{Row, SchemeKind, data_minimum, scene_of, suite, verdict};
    let cases = suite(true);
    let (k, case) = cases
        .iter()
        .enumerate()
        .find(|(_, c)| c.key == "toro41-4")
        .expect("the suite has the colliding shocks");
    let mut rows: Vec<Row> = Vec::new();
    for &n in &case.sizes {
        let scene = scene_of(case, SchemeKind::Robust, n, 20_000).unwrap();
        let out = run_case(&scene, &RunOptions::default()).unwrap();
        let data = StoredCase {
            summary: out.summary,
            errors: out.errors,
            profile: None,
        };
        let l1 = [data.l1("rho"), data.l1("u"), data.l1("p")];
        rows.push(Row {
            case: k,
            scheme: SchemeKind::Robust,
            n,
            particles: data.summary.particles,
            l1: l1
                .iter()
                .all(|x| x.is_some())
                .then(|| l1.map(|x| x.unwrap())),
            data_min: data_minimum(&scene),
            data,
        });
    }
    assert!(
        rows[0].data.summary.mood.shock > 0,
        "the shock sensor acted"
    );
    for (i, r) in rows.iter().enumerate() {
        let prev = if i > 0 { Some(&rows[i - 1]) } else { None };
        verdict(r, prev).unwrap_or_else(|e| panic!("N = {}: {e}", r.n));
        assert!(r.data.summary.min_p >= r.data_min.1 * (1.0 - 1e-9));
    }
}
