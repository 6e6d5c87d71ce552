//! The a posteriori MOOD loop (paper §3, SCHEME.md §4) on shock tubes: what it
//! guarantees about the accepted candidates (DMP, positivity), that it ends, that
//! degree 0 is the base scheme bit for bit, and that it does not depend on the
//! thread count.
//!
//! The stage-level checks drive [`sphmood::solver::mood::forward_euler`] directly, stage by
//! stage of the SSP-RK3 scheme (SCHEME.md §2), because a run does not expose its
//! stages.

use serde_json::json;
use sphmood::harness::run::{RunOptions, RunResult, run};
use sphmood::scene::setup::build;
use sphmood::scene::{Scene, scenes_dir};
use sphmood::solver::exec::Exec;
use sphmood::solver::mood::detectors::{MoodLoop, MoodStats, admissible};
use sphmood::solver::mood::forward_euler;
use sphmood::solver::particles::Particles;
use sphmood::solver::physics::IdealGas;
use sphmood::solver::settings::SchemeParams;
use sphmood::solver::sph_ale::SphAle;

/// A scene file of `studies/scenes/` with `--set` overrides.
fn named(name: &str, sets: &[&str]) -> Scene {
    let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    Scene::load(&scenes_dir().join(format!("{name}.json")), &sets).unwrap()
}

fn try_solve<const D: usize>(scene: &Scene) -> RunResult<D> {
    try_solve_on(scene, Exec::sequential())
}

fn try_solve_on<const D: usize>(scene: &Scene, exec: Exec) -> RunResult<D> {
    let p0 = build::<D>(scene, None).unwrap();
    let opts = RunOptions {
        exec,
        ..Default::default()
    };
    run(scene, p0, &opts).unwrap()
}

fn solve<const D: usize>(scene: &Scene) -> RunResult<D> {
    solve_on(scene, Exec::sequential())
}

fn solve_on<const D: usize>(scene: &Scene, exec: Exec) -> RunResult<D> {
    let r = try_solve_on::<D>(scene, exec);
    assert!(r.summary.failure.is_none(), "{:?}", r.summary.failure);
    assert!(!r.summary.hit_step_cap);
    assert_eq!(r.summary.t_final, scene.time.t_end);
    r
}

/// `a·X + b·Y`, the SSP-RK3 combination of `sphmood::solver::time` (no fixed particles here).
fn combine<const D: usize>(a: f64, x: &Particles<D>, b: f64, y: &Particles<D>) -> Particles<D> {
    let mut out = y.clone();
    for i in 0..out.len() {
        assert!(!x.fixed[i]);
        out.pos[i] = x.pos[i] * a + y.pos[i] * b;
        out.vol[i] = a * x.vol[i] + b * y.vol[i];
        out.q[i] = x.q[i] * a + y.q[i] * b;
    }
    out
}

/// What one stage's accepted candidate looks like against the stage start.
#[derive(Clone, Copy, Debug, Default)]
struct StageCheck {
    /// Accepted densities outside `[min, max]` of ρ over the particle and its DMP
    /// set 𝒱_i at the stage start (exact comparison, as the detector makes it),
    /// among particles whose candidate is not the parachute's.
    outside: u64,
    /// The same, beyond a round-off margin of 1e-13 relative.
    outside_beyond_roundoff: u64,
    /// Accepted non-parachute pressures outside the pressure range of the DMP
    /// set beyond 1e-13 relative (bounded only when `dmp_vars` contains `p`).
    outside_p_beyond_roundoff: u64,
    /// Plateau releases MOOD counted in this stage.
    plateau: u64,
    /// Particles whose candidate is bitwise the degree-0 (parachute) candidate.
    parachute: u64,
    /// Those of them outside the DMP range (degree 0 is always accepted,
    /// SCHEME.md §4 step 4: the parachute is not bound by the DMP).
    parachute_outside: u64,
    /// Particles MOOD reports at degree 0 in this stage.
    degree0: u64,
    /// MOOD passes of the stage.
    passes: u64,
}

/// A stage-by-stage SSP-RK3 run of a 1D scene to its final time.
#[derive(Debug, Default)]
struct Audit {
    stages: Vec<StageCheck>,
    stats: MoodStats,
    /// Smallest density and pressure over every accepted stage and every step.
    min_rho: f64,
    min_p: f64,
    /// The stage failure that ended the run early, if any.
    failure: Option<String>,
}

impl Audit {
    fn total(&self, f: impl Fn(&StageCheck) -> u64) -> u64 {
        self.stages.iter().map(f).sum()
    }
}

/// Runs `scene` to `time.t_end` (at most `max_steps` steps) with the scheme of the
/// scene, calling [`forward_euler`] for each SSP-RK3 stage and checking each
/// accepted candidate: admissible (else panic), and where it lies against the DMP
/// range of the stage start. A stage failure (an inadmissible candidate that MOOD
/// could not or did not lower) ends the run and is recorded.
fn audit(scene: &Scene, max_steps: usize) -> Audit {
    let gas = IdealGas::new(scene.gamma).unwrap();
    let params = scene.scheme.clone();
    let mut scheme = SphAle::<1>::new(gas, params.clone(), scene.motion).unwrap();
    // The parachute: the same scheme at degree 0. A particle that MOOD lowered to
    // degree 0 has only degree-0 faces (face degree = min(PPD_i, PPD_j)), so its
    // candidate is the parachute's bit for bit.
    let base_params = SchemeParams {
        degree: 0,
        cascade: Some(vec![0]),
        ..params
    };
    let mut base = SphAle::<1>::new(gas, base_params, scene.motion).unwrap();
    let clock = base.clone();
    let mut out = Audit {
        min_rho: f64::INFINITY,
        min_p: f64::INFINITY,
        ..Default::default()
    };
    let mut stage = |x: &Particles<1>, dt: f64, out: &mut Audit| -> Option<Particles<1>> {
        let s = scheme.start_stage(x);
        let dmp: Vec<Vec<usize>> = (0..x.len()).map(|i| s.geom.dmp(i).to_vec()).collect();
        scheme.end_stage(s);
        let before = out.stats.clone();
        let cand = match forward_euler(&mut scheme, x, dt, &mut out.stats) {
            Ok(c) => c,
            Err(f) => {
                out.failure = Some(format!("stage {}: {f}", out.stages.len() + 1));
                return None;
            }
        };
        let para = forward_euler(&mut base, x, dt, &mut MoodStats::default()).unwrap();
        let mut c = StageCheck {
            plateau: out.stats.plateau - before.plateau,
            degree0: out.stats.degree_counts[0] - before.degree_counts[0],
            passes: out.stats.passes_total - before.passes_total,
            ..Default::default()
        };
        for i in 0..x.len() {
            assert!(
                admissible(&gas, &cand.q[i], cand.vol[i]),
                "stage {}: particle {i} accepted inadmissible",
                out.stages.len() + 1
            );
            let u = cand.u(i);
            out.min_rho = out.min_rho.min(u.rho);
            out.min_p = out.min_p.min(gas.pressure(&u));
            let v = u.rho;
            let (mut lo, mut hi) = (x.u(i).rho, x.u(i).rho);
            for &j in &dmp[i] {
                lo = lo.min(x.u(j).rho);
                hi = hi.max(x.u(j).rho);
            }
            let is_para = cand.q[i] == para.q[i];
            c.parachute += is_para as u64;
            let pv = gas.pressure(&u);
            let (mut plo, mut phi) = (gas.pressure(&x.u(i)), gas.pressure(&x.u(i)));
            for &j in &dmp[i] {
                plo = plo.min(gas.pressure(&x.u(j)));
                phi = phi.max(gas.pressure(&x.u(j)));
            }
            if !is_para && (pv < plo - 1e-13 * phi || pv > phi + 1e-13 * phi) {
                c.outside_p_beyond_roundoff += 1;
            }
            if v < lo || v > hi {
                if is_para {
                    c.parachute_outside += 1;
                } else {
                    c.outside += 1;
                    let tol = 1e-13 * hi;
                    if v < lo - tol || v > hi + tol {
                        c.outside_beyond_roundoff += 1;
                    }
                }
            }
        }
        out.stages.push(c);
        Some(cand)
    };
    let mut p = build::<1>(scene, None).unwrap();
    let t_end = scene.time.t_end;
    let mut t = 0.0;
    for _ in 0..max_steps {
        if t >= t_end {
            break;
        }
        let dt = clock.time_step(&p).min(t_end - t);
        let Some(y1) = stage(&p, dt, &mut out) else {
            break;
        };
        let Some(f1) = stage(&y1, dt, &mut out) else {
            break;
        };
        let y2 = combine(0.75, &p, 0.25, &f1);
        let Some(f2) = stage(&y2, dt, &mut out) else {
            break;
        };
        p = combine(1.0 / 3.0, &p, 2.0 / 3.0, &f2);
        for i in 0..p.len() {
            assert!(
                admissible(&gas, &p.q[i], p.vol[i]),
                "step at t = {t}: particle {i}"
            );
            out.min_rho = out.min_rho.min(p.u(i).rho);
            out.min_p = out.min_p.min(gas.pressure(&p.u(i)));
        }
        t += dt;
    }
    out
}

/// MOOD's DMP guarantee (paper eq. 16): an accepted candidate of degree > 0 lies in
/// the density range of its DMP set at the stage start unless the plateau
/// detector released it. Sod T1, N = 200, d_max = 3, to t = 0.2 (343 steps).
///
/// Measured over the 1 029 stages: 672 accepted non-parachute densities outside
/// their range, none beyond 1e-13 relative (plateau releases of round-off in the
/// constant states), against 977 plateau releases; per stage the count never
/// exceeds the releases. 7 200 parachute candidates lie outside their range (a
/// first-order Lagrangian update is not DMP-bounded, and degree 0 is accepted
/// unconditionally); 16 021 particle-stages reproduce the parachute candidate bit
/// for bit, of which 14 377 are reported at degree 0 (the rest sit in exactly
/// uniform data, where every MLS coefficient is zero). PAD fired 5 times, DMP
/// 44 117 times.
#[test]
fn sod_t1_cubic_mood_accepts_no_density_outside_its_dmp_range_unless_released() {
    let a = audit(
        &named("sod-t1", &["scheme.degree=3", "scheme.mood=true"]),
        1000,
    );
    assert!(a.failure.is_none(), "{:?}", a.failure);
    let outside = a.total(|c| c.outside);
    let plateau = a.total(|c| c.plateau);
    eprintln!(
        "{} stages: outside {outside} (beyond round-off {}), plateau {plateau}, \
         parachute {} (outside {}), degree 0 {}; {:?}",
        a.stages.len(),
        a.total(|c| c.outside_beyond_roundoff),
        a.total(|c| c.parachute),
        a.total(|c| c.parachute_outside),
        a.total(|c| c.degree0),
        a.stats
    );
    for (k, c) in a.stages.iter().enumerate() {
        assert!(
            c.outside <= c.plateau,
            "stage {}: {} accepted densities outside their DMP range, {} plateau releases",
            k + 1,
            c.outside,
            c.plateau
        );
        // Every particle MOOD put at degree 0 reproduces the parachute candidate.
        assert!(c.parachute >= c.degree0, "stage {}: {c:?}", k + 1);
    }
    // MOOD did work here: the DMP and PAD fired, and degree 0 was used.
    assert!(
        a.stats.dmp > 0 && a.stats.pad > 0 && a.total(|c| c.degree0) > 0,
        "{:?}",
        a.stats
    );
    // Positivity held at every stage and step (the audit checks every particle).
    assert!(a.min_rho > 0.0 && a.min_p > 0.0);
    assert_eq!(a.stats.stages as usize, a.stages.len());
}

/// With `dmp_vars = ["rho", "p"]` (what `study blast` uses for its cubic runs)
/// no accepted candidate of degree > 0 has a pressure outside the pressure range
/// of its DMP set beyond round-off; with the paper's density-only DMP some do,
/// so the check can fail. Sod T1, N = 200, d_max = 3, to t = 0.2. Measured: 0
/// with (ρ, p) (906 stages, MOOD passes max 9, PAD never fired), 4 321 with ρ
/// alone (1 029 stages, passes max 8, PAD fired 5 times).
#[test]
fn sod_t1_cubic_mood_with_the_pressure_dmp_accepts_no_pressure_outside_its_range() {
    let count = |vars: &str| {
        let a = audit(
            &named(
                "sod-t1",
                &[
                    "scheme.degree=3",
                    "scheme.mood=true",
                    &format!("scheme.dmp_vars={vars}"),
                ],
            ),
            1000,
        );
        assert!(a.failure.is_none(), "{:?}", a.failure);
        assert!(a.min_rho > 0.0 && a.min_p > 0.0);
        eprintln!(
            "dmp_vars {vars}: pressures outside beyond round-off {}, density {}; {:?}",
            a.total(|c| c.outside_p_beyond_roundoff),
            a.total(|c| c.outside_beyond_roundoff),
            a.stats
        );
        (
            a.total(|c| c.outside_p_beyond_roundoff),
            a.total(|c| c.outside_beyond_roundoff),
        )
    };
    let (p_both, rho_both) = count(r#"["rho","p"]"#);
    assert_eq!(p_both, 0, "pressure DMP let pressures through");
    assert_eq!(rho_both, 0, "density DMP let densities through");
    let (p_rho, _) = count(r#"["rho"]"#);
    assert!(p_rho > 0, "the check cannot tell the detectors apart");
}

/// The audit above can fail: without MOOD the cubic scheme leaves densities
/// outside their DMP range that no plateau releases. Measured: 8 in the first
/// stage, 123 (all beyond round-off) in the 6 stages before the unlimited scheme
/// produced a negative pressure (stage 7, p = −7.2e-3), which ends the audit.
#[test]
fn without_mood_the_cubic_scheme_violates_the_dmp() {
    let a = audit(
        &named("sod-t1", &["scheme.degree=3", "scheme.mood=false"]),
        1000,
    );
    let beyond = a.total(|c| c.outside_beyond_roundoff);
    eprintln!(
        "without MOOD: {} stages, {beyond} beyond round-off; first stage {:?}; {:?}",
        a.stages.len(),
        a.stages[0],
        a.failure
    );
    assert!(
        a.stages[0].outside > a.stages[0].plateau,
        "{:?}",
        a.stages[0]
    );
    assert!(beyond > 0);
    assert_eq!(a.total(|c| c.plateau), 0);
}

/// A dense particle in a uniform gas: `ρ = 1000` within 0.006 of x = 0.5 (one
/// particle at N = 100), `ρ = 1` elsewhere, `p = 1`, u = 0, on [0, 1].
fn dense_spike(mood: bool) -> Scene {
    Scene::from_value(json!({
        "name": "dense-spike",
        "dimension": 1,
        "particles": {"layout": "lattice", "min": [0.0], "max": [1.0], "n": 100},
        "initial": {"type": "radial", "center": [0.5], "radius": 0.006,
                    "inside": [1000.0, 0.0, 1.0], "outside": [1.0, 0.0, 1.0]},
        "scheme": {"degree": 3, "mood": mood},
        "time": {"t_end": 0.05}
    }))
    .unwrap()
}

/// PAD (paper §3.2.1): the cubic candidate next to a density spike is
/// inadmissible (without MOOD the first stage gives ρ = −23.0 at the particle next
/// to the spike); MOOD detects it and no accepted state is ever non-positive.
/// Measured (10 steps to t = 0.05, every particle checked at every stage and step):
/// 54 PAD detections; smallest accepted ρ = 1, p = 1 − 2e-16. (Toro's test 2, the
/// 123 problem, gives no PAD detection with Lagrangian particles: they separate and
/// no particle reaches the near-vacuum.)
#[test]
fn pad_catches_inadmissible_cubic_candidates_and_nothing_non_positive_is_accepted() {
    // Without MOOD the same cubic scheme produces an inadmissible state.
    let r = try_solve::<1>(&dense_spike(false));
    let f = r
        .summary
        .failure
        .expect("the unlimited cubic scheme survived the spike");
    eprintln!("without MOOD: {f}");
    assert!(f.contains("inadmissible"), "{f}");

    let a = audit(&dense_spike(true), 1000);
    assert!(a.failure.is_none(), "{:?}", a.failure);
    eprintln!(
        "spike: {:?}; min rho {:e}, min p {:e}",
        a.stats, a.min_rho, a.min_p
    );
    assert!(a.stats.pad > 0, "{:?}", a.stats);
    assert!(a.min_rho > 0.0 && a.min_p > 0.0);
}

/// A stage failure of the unlimited scheme (MOOD off, d_max = 3) is not a failure
/// of the first-order scheme, but the message says it is.
#[test]
fn failure_without_mood_does_not_blame_the_first_order_scheme() {
    let r = try_solve::<1>(&dense_spike(false));
    let f = r
        .summary
        .failure
        .expect("the unlimited cubic scheme survived");
    assert!(!f.contains("first-order"), "{f}");
}

/// The MOOD loop ends: every pass lowers at least one particle's degree, and a
/// particle can be lowered at most `d_max` times, so a stage has at most
/// `1 + d_max · N` passes. The issue hoped for `d_max + 1`; the schedule rule
/// of `src/solver/mood/mod.rs` (a particle failing at round k drops at least to the cascade's
/// k-th degree) puts every particle that failed in round 1 at degree 0 after
/// `d_max` rounds, but a neighbour whose candidate changed can fail for the first
/// time in a later round, so more passes happen.
///
/// Measured on Sod T1 (N = 200, d_max = 3, t = 0.2): passes_max = 8, mean 4.99
/// passes per stage — more than `d_max + 1 = 4`; the dense spike: 6; a pressure
/// dip (p = 1e-4 in one particle of p = 1, N = 100): 15.
#[test]
fn mood_loop_terminates_within_its_bound() {
    let scene = named("sod-t1", &["scheme.degree=3", "scheme.mood=true"]);
    let r = solve::<1>(&scene);
    let m = &r.summary.mood;
    let n = r.summary.particles as u64;
    eprintln!(
        "sod-t1: passes_max {}, passes_mean {:.3}, stages {}",
        m.passes_max,
        m.passes_mean(),
        m.stages
    );
    assert_eq!(m.stages, 3 * r.summary.steps);
    assert!(m.passes_max >= 2, "MOOD never lowered a degree: {m:?}");
    assert!(m.passes_max <= 1 + 3 * n, "{m:?}");

    let dip = Scene::from_value(json!({
        "name": "pressure-dip",
        "dimension": 1,
        "particles": {"layout": "lattice", "min": [0.0], "max": [1.0], "n": 100},
        "initial": {"type": "radial", "center": [0.5], "radius": 0.006,
                    "inside": [1.0, 0.0, 1e-4], "outside": [1.0, 0.0, 1.0]},
        "scheme": {"degree": 3, "mood": true},
        "time": {"t_end": 0.02}
    }))
    .unwrap();
    let a = audit(&dip, 1000);
    eprintln!("pressure dip: passes_max {}", a.stats.passes_max);
    assert!(a.stats.passes_max <= 1 + 3 * 100, "{:?}", a.stats);
    assert_eq!(
        a.stats.passes_max,
        a.stages.iter().map(|c| c.passes).max().unwrap()
    );
}

/// The bounded loop (`scheme.mood_loop = "bounded"`, SCHEME.md §4 step 4): every
/// stage ends within `len(cascade) ≤ d_max + 1` passes — checked here at every
/// stage of Sod T1, the dense spike and the pressure dip, for the cascades
/// `[3,2,1,0]`, `[3,1,0]` and `[3,0]` (and asserted inside the loop in debug
/// builds) — and no accepted state is inadmissible. The price: candidates that
/// changed after their examination are kept unexamined, so the DMP guarantee of
/// the test above no longer holds everywhere; the count is printed and reported.
///
/// Measured (Sod T1, N = 200, `[3,2,1,0]`): passes_max 4, mean 4.00 (recheck: 8,
/// 4.99); 125 405 changed candidates kept unexamined, 3 159 accepted densities
/// outside their DMP range beyond round-off (recheck: none); on the dense spike
/// an unexamined neighbour goes negative (ρ = −0.45, stage 4) and the run fails.
/// `[3,1,0]`: 3 passes, 3 360 DMP violations, the spike fails at stage 12;
/// `[3,0]`: 2 passes, 1 612 violations, the spike survives. This is why the bound
/// of SCHEME.md §4 and the DMP/PAD guarantees cannot hold together.
#[test]
fn bounded_mood_loop_ends_within_d_max_plus_one_passes() {
    let dip = json!({
        "name": "pressure-dip",
        "dimension": 1,
        "particles": {"layout": "lattice", "min": [0.0], "max": [1.0], "n": 100},
        "initial": {"type": "radial", "center": [0.5], "radius": 0.006,
                    "inside": [1.0, 0.0, 1e-4], "outside": [1.0, 0.0, 1.0]},
        "scheme": {"degree": 3, "mood": true, "mood_loop": "bounded"},
        "time": {"t_end": 0.02}
    });
    for cascade in ["[3,2,1,0]", "[3,1,0]", "[3,0]"] {
        let len = cascade.split(',').count() as u64;
        let set = format!("scheme.cascade={cascade}");
        let mut scenes = vec![
            named(
                "sod-t1",
                &["scheme.degree=3", "scheme.mood_loop=bounded", &set],
            ),
            Scene::from_value(dip.clone()).unwrap(),
        ];
        let mut spike = dense_spike(true);
        spike.scheme.mood_loop = MoodLoop::Bounded;
        scenes.push(spike);
        scenes[1].scheme.cascade = scenes[0].scheme.cascade.clone();
        scenes[2].scheme.cascade = scenes[0].scheme.cascade.clone();
        for scene in &scenes {
            let a = audit(scene, 1000);
            if scene.name == "dense-spike" {
                // The price of the bound: a neighbour's unexamined candidate
                // next to the spike is inadmissible, and the stage fails
                // (reported, never accepted).
                // Measured: [3,2,1,0] fails at stage 4 (ρ = −0.45), [3,1,0] at
                // stage 12 (ρ = −1.94); [3,0] survives.
                let f = a.failure.as_deref().unwrap_or("");
                eprintln!("bounded {cascade} dense-spike: {f} {:?}", a.stats);
                if cascade == "[3,2,1,0]" {
                    assert!(f.contains("inadmissible"), "{cascade}: {:?}", a.stats);
                }
                assert!(a.stages.iter().all(|c| c.passes <= len));
                continue;
            }
            assert!(a.failure.is_none(), "{}: {:?}", scene.name, a.failure);
            let worst = a.stages.iter().map(|c| c.passes).max().unwrap();
            eprintln!(
                "bounded {cascade} {}: passes max {worst}, mean {:.3}; unchecked {}; \
                 DMP outside {} (beyond round-off {}), plateau {}; {:?}",
                scene.name,
                a.stats.passes_mean(),
                a.stats.unchecked,
                a.total(|c| c.outside),
                a.total(|c| c.outside_beyond_roundoff),
                a.total(|c| c.plateau),
                a.stats
            );
            for (k, c) in a.stages.iter().enumerate() {
                assert!(
                    c.passes <= len && c.passes <= 4,
                    "{} {cascade}: stage {} took {} passes",
                    scene.name,
                    k + 1,
                    c.passes
                );
            }
            assert!(a.min_rho > 0.0 && a.min_p > 0.0);
            assert!(a.stats.passes_max >= 2, "MOOD never lowered: {:?}", a.stats);
            if scene.name == "sod-t1" {
                // The price is real: unexamined candidates, and accepted
                // densities outside their DMP range that no plateau released.
                assert!(a.stats.unchecked > 0, "{:?}", a.stats);
                assert!(a.total(|c| c.outside_beyond_roundoff) > 0);
            }
        }
    }
}

fn assert_bitwise<const D: usize>(a: &Particles<D>, b: &Particles<D>) {
    assert_eq!(a.len(), b.len());
    for i in 0..a.len() {
        for d in 0..D {
            assert_eq!(a.pos[i][d].to_bits(), b.pos[i][d].to_bits(), "pos {i}");
            assert_eq!(a.q[i].mom[d].to_bits(), b.q[i].mom[d].to_bits(), "mom {i}");
        }
        assert_eq!(a.vol[i].to_bits(), b.vol[i].to_bits(), "vol {i}");
        assert_eq!(a.q[i].rho.to_bits(), b.q[i].rho.to_bits(), "mass {i}");
        assert_eq!(
            a.q[i].energy.to_bits(),
            b.q[i].energy.to_bits(),
            "energy {i}"
        );
    }
}

fn bitwise_equal<const D: usize>(a: &Particles<D>, b: &Particles<D>) -> bool {
    a.len() == b.len()
        && (0..a.len()).all(|i| {
            (0..D).all(|d| {
                a.pos[i][d].to_bits() == b.pos[i][d].to_bits()
                    && a.q[i].mom[d].to_bits() == b.q[i].mom[d].to_bits()
            }) && a.vol[i].to_bits() == b.vol[i].to_bits()
                && a.q[i].rho.to_bits() == b.q[i].rho.to_bits()
                && a.q[i].energy.to_bits() == b.q[i].energy.to_bits()
        })
}

/// Degree 0 is Vila's base scheme whatever the MOOD settings: `mood` on or off
/// and any cascade give the same particles bit for bit.
fn degree0_variants_agree<const D: usize>(name: &str, extra: &[&str]) {
    let with = |more: &[&str]| {
        let mut sets = extra.to_vec();
        sets.extend_from_slice(more);
        solve::<D>(&named(name, &sets))
    };
    let reference = with(&["scheme.degree=0", "scheme.mood=true"]);
    assert!(reference.summary.steps >= 3, "{:?}", reference.summary);
    for more in [
        ["scheme.degree=0", "scheme.mood=false"],
        ["scheme.degree=0", "scheme.cascade=[3,1,0]"],
        ["scheme.degree=0", "scheme.cascade=[1,0]"],
    ] {
        let r = with(&more);
        assert_eq!(r.summary.steps, reference.summary.steps, "{more:?}");
        assert_bitwise(&reference.particles, &r.particles);
    }
    // The comparison can tell schemes apart: degree 1 differs.
    let linear = with(&["scheme.degree=1", "scheme.mood=true"]);
    assert!(!bitwise_equal(&reference.particles, &linear.particles));
}

#[test]
fn degree0_is_the_base_scheme_bit_for_bit_sod_t1() {
    degree0_variants_agree::<1>("sod-t1", &[]);
}

#[test]
fn degree0_is_the_base_scheme_bit_for_bit_small_bwp1() {
    degree0_variants_agree::<2>("bwp1", &["particles.generators=800"]);
}

/// A pool of `k` threads; with `k > 1` every loop of the operator runs on the
/// pool, however small (the default sends small loops down the sequential
/// path, which 1 thread takes), so the comparison covers both paths.
fn on_threads(k: usize) -> Exec {
    let exec = Exec::with_threads(k).unwrap();
    if k > 1 {
        exec.with_min_parallel(1)
    } else {
        exec
    }
}

fn threads_agree<const D: usize>(scene: &Scene) {
    let r1 = solve_on::<D>(scene, on_threads(1));
    let r2 = solve_on::<D>(scene, on_threads(2));
    // MOOD acted, so the comparison covers the loop.
    assert!(r1.summary.mood.dmp > 0, "{:?}", r1.summary.mood);
    assert_eq!(r1.summary.mood, r2.summary.mood);
    assert_eq!(r1.summary.work, r2.summary.work);
    assert_bitwise(&r1.particles, &r2.particles);
}

#[test]
fn one_and_two_threads_agree_bitwise_sod_t2_cubic_mood() {
    threads_agree::<1>(&named(
        "sod-t2",
        &["scheme.degree=3", "scheme.mood=true", "time.t_end=0.1"],
    ));
}

#[test]
fn one_and_two_threads_agree_bitwise_random_disk_bwp2_cubic_mood() {
    threads_agree::<2>(&named(
        "bwp2",
        &[
            "particles.generators=800",
            "particles.set=random",
            "scheme.degree=3",
            "scheme.mood=true",
            "time.t_end=0.06",
        ],
    ));
}
