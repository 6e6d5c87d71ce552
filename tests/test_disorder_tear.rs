//! Sod on disordered particles (issue 15; docs/studies.md, § Sod on disordered
//! particles): with the midpoint pair sums of eq. 3 a Lagrangian run on some
//! `perturbed` layouts tears apart behind the rarefaction — two neighbouring
//! particles drift farther apart than the kernel support, after which the two
//! sides are separate free-edge problems and the star state is wrong (L1 ρ about
//! three times that of an intact run). The `robust` preset normalises the pair
//! sums (`scheme.divergence = "richardson-normalised"`), which keeps the medium
//! together on the same layouts.

use sphmood::harness::run::RunOptions;
use sphmood::harness::{CaseOutput, DynParticles, named_scene, run_case};

/// The largest gap between neighbouring particles (sorted by x) over the
/// kernel support of the pair, `2 (h_i + h_j)/2` with `h = σ V` (cubic
/// B-spline, support 2h): above 1 the two no longer interact.
fn worst_gap(out: &CaseOutput, sigma: f64) -> f64 {
    let DynParticles::One(p) = &out.particles else {
        panic!("a 1D case")
    };
    let mut idx: Vec<usize> = (0..p.len()).collect();
    idx.sort_by(|&a, &b| p.pos[a][0].total_cmp(&p.pos[b][0]));
    idx.windows(2)
        .map(|w| {
            let (i, j) = (w[0], w[1]);
            (p.pos[j][0] - p.pos[i][0]) / (sigma * (p.vol[i] + p.vol[j]))
        })
        .fold(0.0, f64::max)
}

fn run(n: usize, seed: u64, scheme: &[&str]) -> CaseOutput {
    let mut sets = vec![
        format!("particles.n={n}"),
        format!("particles.seed={seed}"),
        "scheme.degree=3".to_string(),
    ];
    sets.extend(scheme.iter().map(|s| s.to_string()));
    let s = named_scene("sod-disordered", &sets).unwrap();
    let out = run_case(&s, &RunOptions::default()).unwrap();
    assert!(out.summary.failure.is_none(), "{:?}", out.summary.failure);
    out
}

/// N = 400, seed 4: the robust chain with the midpoint pair sums (its detector
/// settings spelt out, preset `paper`) tears (measured: worst gap 6.1 supports,
/// L1 ρ 4.3e−2); the `robust` preset, which normalises the pair sums, does not
/// (0.5 supports, L1 ρ 6.7e−3, as on the other layouts). About 10 s in release.
#[test]
#[ignore = "release: two cubic runs at N = 400, about 10 s"]
fn the_robust_preset_keeps_a_disordered_sod_tube_together() {
    let sigma = 2.0;
    let midpoint = run(
        400,
        4,
        &[
            "scheme.preset=\"paper\"",
            "scheme.dmp_vars=[\"rho\",\"p\"]",
            "scheme.detectors=[\"shock\",\"pad\",\"region\",\"dmp\",\"plateau\"]",
        ],
    );
    let robust = run(400, 4, &["scheme.preset=\"robust\""]);
    let (gm, gr) = (worst_gap(&midpoint, sigma), worst_gap(&robust, sigma));
    let (em, er) = (midpoint.errors["rho"].l1, robust.errors["rho"].l1);
    assert!(
        gm > 1.0,
        "the midpoint run did not tear: gap {gm}, L1 rho {em}"
    );
    assert!(gr < 1.0, "the robust preset tore: gap {gr}, L1 rho {er}");
    assert!(er < 0.5 * em, "L1 rho robust {er} vs midpoint {em}");
}
