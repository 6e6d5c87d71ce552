//! The slope-limited linear fallback of `scheme.fallback = "limited"` (issue
//! 26, item 3): a particle the DMP or PAD rejects when its next degree would
//! be 0 keeps a Barth–Jespersen-limited linear face state instead of Vila's
//! first-order one (the shock sensor's particles still take the parachute).
//! The `robust` preset takes it; the `paper` preset keeps the parachute.

use sphmood::harness::errors::errors_1d;
use sphmood::harness::run::{RunOptions, RunResult, run};
use sphmood::scene::setup::build;
use sphmood::scene::{Scene, scenes_dir};
use sphmood::solver::exec::Exec;
use sphmood::solver::physics::Cons;

/// A scene file of `studies/scenes/` with `--set` overrides.
fn named(name: &str, sets: &[&str]) -> Scene {
    let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    Scene::load(&scenes_dir().join(format!("{name}.json")), &sets).unwrap()
}

fn solve_on<const D: usize>(scene: &Scene, exec: Exec) -> (RunResult<D>, Cons<D>) {
    let p0 = build::<D>(scene, None).unwrap();
    let total0 = (0..p0.len()).fold(Cons::zero(), |a, i| a + p0.q[i]);
    let opts = RunOptions {
        exec,
        ..Default::default()
    };
    let r = run(scene, p0, &opts).unwrap();
    assert!(r.summary.failure.is_none(), "{:?}", r.summary.failure);
    assert_eq!(r.summary.t_final, scene.time.t_end);
    (r, total0)
}

fn l1_rho(scene: &Scene, r: &RunResult<1>) -> f64 {
    let e = errors_1d(scene, &r.particles, r.summary.t_final).unwrap();
    e["rho"].l1
}

/// On Sod T1 (N = 200, cubic, robust) the limited level takes the particles
/// the DMP rejected at degree 1: only the shock sensor's (and the region
/// detector's) particles end at degree 0, the limited count is reported and
/// L1(ρ) falls. Measured:
/// L1(ρ) 6.77e-3 (parachute 8.31e-3); degree-0 particle-stages 6 199, all the
/// sensor's and the region's (parachute 12 004), limited 11 142.
#[test]
fn the_limited_level_replaces_the_parachute_on_sod_and_lowers_the_error() {
    let base = ["scheme.degree=3", "scheme.preset=\"robust\""];
    let lim = named("sod-t1", &base);
    let para = named(
        "sod-t1",
        &[&base[..], &["scheme.fallback=\"parachute\""]].concat(),
    );
    let (rl, _) = solve_on::<1>(&lim, Exec::sequential());
    let (rp, _) = solve_on::<1>(&para, Exec::sequential());
    let (ml, mp) = (&rl.summary.mood, &rp.summary.mood);
    let (el, ep) = (l1_rho(&lim, &rl), l1_rho(&para, &rp));
    eprintln!("limited: L1 rho {el:.3e}, {ml:?}\nparachute: L1 rho {ep:.3e}, {mp:?}");
    assert_eq!(mp.limited, 0);
    assert!(ml.limited > 0, "{ml:?}");
    // Only the shock sensor, the region detector and a failed limited
    // candidate (PAD) send a particle to degree 0 now; with the parachute the
    // DMP's failures end there too.
    assert!(
        ml.degree_counts[0] <= ml.shock + ml.region + ml.pad,
        "{ml:?}"
    );
    assert!(
        mp.degree_counts[0] > mp.shock + mp.region + mp.pad,
        "{mp:?}"
    );
    assert!(el < 0.95 * ep, "limited {el:e}, parachute {ep:e}");
    // The shares count the limited level as a level of its own.
    let sh = ml.degree_share();
    let sum: f64 = sh.iter().sum::<f64>() + ml.limited_share();
    assert!((sum - 1.0).abs() < 1e-12);
    assert!(ml.share_below(3) >= ml.limited_share());
}

/// The paper preset does not take the limited level, and its summaries carry
/// no `limited` count (so their serialised form is what it was).
#[test]
fn the_paper_preset_keeps_the_parachute() {
    let scene = named("sod-t1", &["scheme.degree=3", "time.t_end=0.05"]);
    let (r, _) = solve_on::<1>(&scene, Exec::sequential());
    assert_eq!(r.summary.mood.limited, 0);
    assert!(r.summary.mood.degree_counts[0] > 0, "{:?}", r.summary.mood);
    let json = serde_json::to_string(&r.summary.mood).unwrap();
    assert!(!json.contains("limited"), "{json}");
}

/// With the limited level, 1 and 2 threads give the same bits in 2D (BWP2 on
/// random generators, where the level is taken at the blast's front).
#[test]
fn one_and_two_threads_agree_bitwise_with_the_limited_level() {
    let scene = named(
        "bwp2",
        &[
            "particles.generators=800",
            "particles.set=random",
            "scheme.degree=3",
            "scheme.preset=\"robust\"",
            "time.t_end=0.06",
        ],
    );
    let two = Exec::with_threads(2).unwrap().with_min_parallel(1);
    let (r1, _) = solve_on::<2>(&scene, Exec::with_threads(1).unwrap());
    let (r2, _) = solve_on::<2>(&scene, two);
    assert!(r1.summary.mood.limited > 0, "{:?}", r1.summary.mood);
    assert_eq!(r1.summary.mood, r2.summary.mood);
    assert_eq!(r1.summary.work, r2.summary.work);
    let (a, b) = (&r1.particles, &r2.particles);
    for i in 0..a.len() {
        assert_eq!(a.q[i].rho.to_bits(), b.q[i].rho.to_bits(), "rho {i}");
        assert_eq!(a.q[i].energy.to_bits(), b.q[i].energy.to_bits(), "E {i}");
        for d in 0..2 {
            assert_eq!(a.pos[i][d].to_bits(), b.pos[i][d].to_bits(), "pos {i}");
            assert_eq!(a.q[i].mom[d].to_bits(), b.q[i].mom[d].to_bits(), "mom {i}");
        }
    }
}
