//! High order on moving particles (issue 27): the `robust` preset's smooth MLS
//! stencil on moving particles (`scheme.mls_support`, radius and weight
//! truncation 1.5 h_i, 1.75 h_i for cubic) and its region detector in the neighbourhood's frame
//! (`scheme.region_frame = "moving"`), on the Lagrangian isentropic vortex.
//!
//! With the paper's stencil (1 h_i, weight truncated at twice the farthest
//! point) the cubic Lagrangian vortex stops on an inadmissible state within
//! three steps, and with the paper's region frame MOOD sends the particles of
//! the vortex core to degree 0 whenever they move more than a spacing in a
//! step (a rotation as a whole trips it), so the error stops converging.

use sphmood::harness::case::{CaseOutput, DynParticles, run_case};
use sphmood::harness::run::RunOptions;
use sphmood::scene::{Scene, scenes_dir};
use sphmood::solver::exec::Exec;
use sphmood::solver::particles::Particles;

fn lagrangian_vortex(n: usize, sets: &[&str]) -> Scene {
    let mut all = vec![format!("particles.n={n}")];
    all.extend(sets.iter().map(|s| s.to_string()));
    Scene::load(&scenes_dir().join("vortex-lagrangian.json"), &all).unwrap()
}

fn solve(scene: &Scene, exec: Exec) -> CaseOutput {
    let opts = RunOptions {
        exec,
        ..Default::default()
    };
    run_case(scene, &opts).unwrap()
}

fn particles(r: &CaseOutput) -> &Particles<2> {
    match &r.particles {
        DynParticles::Two(p) => p,
        DynParticles::One(_) => unreachable!("a 2D scene"),
    }
}

/// Cubic robust (smooth stencil of 1.75 hᵢ), MOOD on, 48² and 64²: every
/// run finishes, the region detector never fires, at most 2 % of the
/// particle-stages fall below degree 3 (measured 0.60 % and 0.01 %), and L2(ρ)
/// falls at order ≥ 1.8 between the two (measured 1.825e-3 and 7.918e-4,
/// order 2.90; over 32²–128² the order is about 2, docs/studies.md). With
/// MOOD off the smooth stencil finishes and the paper's (`mls_support = 0`)
/// fails (measured: step 3 at every n); with the paper's region frame the
/// region detector fires.
#[test]
#[ignore = "release: ten Lagrangian vortex runs up to 64² (about 11 s in release); CI runs it"]
fn robust_cubic_runs_the_lagrangian_vortex_at_degree_3_and_converges() {
    let robust = ["scheme.degree=3", "scheme.preset=\"robust\""];
    let mut errs = Vec::new();
    for n in [48, 64] {
        let scene = lagrangian_vortex(n, &robust);
        let r = solve(&scene, Exec::sequential());
        let s = &r.summary;
        assert!(s.failure.is_none(), "n={n}: {:?}", s.failure);
        assert_eq!(s.t_final, scene.time.t_end);
        assert_eq!(s.mood.region, 0, "n={n}: {:?}", s.mood);
        eprintln!("n={n}: share below degree 3 {:.4}", s.mood.share_below(3));
        assert!(
            s.mood.share_below(3) <= 0.02,
            "n={n}: particle-stages below degree 3: {:?}",
            s.mood
        );
        errs.push(r.errors["rho"].l2);

        // MOOD off: the smooth stencil finishes, the paper's fails.
        let off = [&robust[..], &["scheme.mood=false"]].concat();
        let r = solve(&lagrangian_vortex(n, &off), Exec::sequential());
        assert!(
            r.summary.failure.is_none(),
            "n={n}: {:?}",
            r.summary.failure
        );
        let paper_stencil = lagrangian_vortex(n, &[&off[..], &["scheme.mls_support=0"]].concat());
        let r = solve(&paper_stencil, Exec::sequential());
        assert!(
            r.summary.failure.is_some(),
            "n={n}: the paper's stencil was expected to fail with MOOD off (it did in every measurement)"
        );

        let start_frame = lagrangian_vortex(
            n,
            &[&robust[..], &["scheme.region_frame=\"start\""]].concat(),
        );
        let r = solve(&start_frame, Exec::sequential());
        assert!(r.summary.mood.region > 0, "n={n}: {:?}", r.summary.mood);
    }
    let order = (errs[0] / errs[1]).ln() / (64.0f64 / 48.0).ln();
    eprintln!("L2 rho {errs:?}, order {order:.3}");
    assert!(order >= 1.8, "order {order:.3} ({errs:?})");
}

/// The smooth stencil and the moving region frame give the same bits on 1 and
/// 2 threads (robust quadratic, 32²).
#[test]
fn the_smooth_stencil_is_thread_count_independent() {
    let scene = lagrangian_vortex(32, &["scheme.degree=2", "scheme.preset=\"robust\""]);
    let a = solve(&scene, Exec::sequential());
    let b = solve(&scene, Exec::with_threads(2).unwrap().with_min_parallel(1));
    assert!(a.summary.failure.is_none());
    let (pa, pb) = (particles(&a), particles(&b));
    for i in 0..pa.len() {
        assert_eq!(pa.q[i], pb.q[i], "particle {i}");
        assert_eq!(pa.pos[i], pb.pos[i], "particle {i}");
    }
}

/// `scheme.shift` (opt-in): the transport statistic is reported, and stays
/// within the bound of 0.1 on the Lagrangian vortex at 48², quadratic,
/// κ = 1 (mostly the Shepard average of eq. 5: 0.033 at 64²); without it the
/// summary has no transport record.
#[test]
fn the_shift_reports_how_far_particles_leave_the_flow() {
    let scene = lagrangian_vortex(
        48,
        &[
            "scheme.degree=2",
            "scheme.preset=\"robust\"",
            "scheme.shift=1",
        ],
    );
    let r = solve(&scene, Exec::sequential());
    assert!(r.summary.failure.is_none());
    let t = r.summary.transport.expect("a transport record");
    assert!(t.particle_stages > 0);
    assert!(t.mean_relative > 0.0 && t.mean_relative <= 0.1, "{t:?}");
    let plain = lagrangian_vortex(48, &["scheme.degree=2", "scheme.preset=\"robust\""]);
    assert!(
        solve(&plain, Exec::sequential())
            .summary
            .transport
            .is_none()
    );
}
