//! `scheme.divergence = "richardson-moments"` (src/solver/divergence.rs, issue 27;
//! docs/studies.md, § moment-consistent pair vectors): on disordered Ringleb
//! (amplitude 0.1, seed 1) the cubic scheme converges at order above three,
//! where the normalised pair sums (`richardson-normalised`, the `robust`
//! preset's choice before it took the fitted vectors for fixed particles, and
//! still its choice for moving ones) stay near order two with errors hundreds
//! of times larger. That a uniform state on a disordered
//! cloud with a free edge stays uniform with it is checked beside the other
//! pair fluxes, in tests/test_richardson_divergence.rs.

use sphmood::harness::run::RunOptions;
use sphmood::harness::{named_scene, run_case};

/// L2 entropy error of cubic robust Ringleb on the perturbed layout
/// (amplitude 0.1, seed 1), as `study ringleb --disorder` runs it.
fn ringleb_disordered(n: usize, divergence: Option<&str>) -> f64 {
    let mut sets = vec![
        format!("particles.n={n}"),
        "scheme.degree=3".to_string(),
        "scheme.preset=\"robust\"".to_string(),
        "particles.layout=perturbed".to_string(),
        "particles.amplitude=0.1".to_string(),
        "particles.seed=1".to_string(),
        "time.steady.diverge=1e2".to_string(),
    ];
    if let Some(d) = divergence {
        sets.push(format!("scheme.divergence=\"{d}\""));
    }
    let s = named_scene("ringleb", &sets).unwrap();
    let out = run_case(&s, &RunOptions::default()).unwrap();
    assert!(out.summary.failure.is_none(), "{:?}", out.summary.failure);
    out.errors["entropy"].l2
}

/// Measured (docs/studies.md): 6.37e−10 at 32², 1.18e−10 at 48² (order 4.15);
/// the normalised pair sums 3.12e−7 at 32². The `robust` preset on these fixed
/// particles is the fitted vectors, bit for bit. About 12 s in release.
#[test]
#[ignore = "release: four cubic Ringleb runs at 32² and 48², about 12 s"]
fn moment_vectors_give_cubic_disordered_ringleb_its_order() {
    let (e32, e48) = (ringleb_disordered(32, None), ringleb_disordered(48, None));
    let order = (e32 / e48).ln() / 1.5f64.ln();
    assert!(order > 3.0, "order {order} ({e32:e} -> {e48:e})");
    let explicit = ringleb_disordered(32, Some("richardson-moments"));
    assert_eq!(e32.to_bits(), explicit.to_bits(), "{e32:e} vs {explicit:e}");
    let normalised = ringleb_disordered(32, Some("richardson-normalised"));
    assert!(
        normalised > 100.0 * e32,
        "normalised {normalised:e} vs moments {e32:e}"
    );
}
