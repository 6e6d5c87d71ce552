//! The smooth-extremum detector (`smooth`, issue 18): it keeps the degree at a
//! smooth extremum of a smooth field and not next to a discontinuity.

use sphmood::solver::mood::detectors::{
    Candidate, Detector, DetectorChain, DmpVar, Outcome, RegionFrame,
};
use sphmood::solver::particles::Particles;
use sphmood::solver::physics::{Cons, IdealGas, Prim, Vect};

/// A 2D lattice (spacing 1/n on the unit square) with density `rho(x)`,
/// at rest, unit pressure; DMP sets of the nearest neighbour per quadrant.
fn lattice(
    n: usize,
    rho: &dyn Fn(&Vect<2>) -> f64,
    gas: &IdealGas,
) -> (Particles<2>, Vec<Cons<2>>, Vec<Vec<usize>>) {
    let dx = 1.0 / n as f64;
    let mut p = Particles::<2> {
        pos: Vec::new(),
        vol: Vec::new(),
        q: Vec::new(),
        fixed: Vec::new(),
    };
    let mut u = Vec::new();
    for a in 0..n {
        for b in 0..n {
            let x = Vect::<2>::new((a as f64 + 0.5) * dx, (b as f64 + 0.5) * dx);
            let s = gas.to_cons(&Prim {
                rho: rho(&x),
                vel: Vect::<2>::zeros(),
                p: 1.0,
            });
            p.pos.push(x);
            p.vol.push(dx * dx);
            p.q.push(s * (dx * dx));
            p.fixed.push(false);
            u.push(s);
        }
    }
    let idx = |a: i64, b: i64| {
        (a >= 0 && b >= 0 && a < n as i64 && b < n as i64).then(|| (a as usize) * n + b as usize)
    };
    let mut dmp = Vec::new();
    for a in 0..n as i64 {
        for b in 0..n as i64 {
            dmp.push(
                [(1, 0), (0, 1), (-1, 0), (0, -1)]
                    .iter()
                    .filter_map(|(da, db)| idx(a + da, b + db))
                    .collect(),
            );
        }
    }
    (p, u, dmp)
}

fn outcome(
    chain: &DetectorChain,
    cand: &Particles<2>,
    start: &[Cons<2>],
    dmp: &[Vec<usize>],
    gas: &IdealGas,
    i: usize,
) -> Outcome {
    // The sets in the compressed rows the candidate carries.
    let mut dmp_start = vec![0];
    for set in dmp {
        dmp_start.push(dmp_start.last().unwrap() + set.len());
    }
    let flat: Vec<usize> = dmp.concat();
    let c = Candidate {
        gas,
        start_u: start,
        start_pos: &cand.pos,
        cand,
        dmp_start: &dmp_start,
        dmp: &flat,
        lagrangian: false,
        region_frame: RegionFrame::Start,
        dmp_vars: &[DmpVar::Rho],
        plateau_eps: 1e-15,
        plateau_rel: 0.0,
        shock_jump: 0.1,
        dmp_relax: 0.0,
        dmp_floor: 0.0,
        shock_smooth: false,
        shock_ducros: 0.0,
        relax_rotation: 0.0,
    };
    chain.examine(&c, i)
}

fn chain(smooth: bool) -> DetectorChain {
    let mut d = vec![Detector::Pad, Detector::Dmp, Detector::Plateau];
    if smooth {
        d.push(Detector::Smooth);
    }
    DetectorChain(d)
}

/// At a smooth maximum the candidate (the field raised a little at the peak,
/// as a high-order scheme does) breaks the DMP; `smooth` keeps it, the
/// paper's chain does not.
#[test]
fn keeps_the_degree_at_a_smooth_extremum() {
    let gas = IdealGas::default();
    let n = 24;
    let peak = Vect::<2>::new(0.5 + 0.5 / n as f64, 0.5 + 0.5 / n as f64);
    let bump = |x: &Vect<2>| 1.0 + 0.5 * (-((x - peak).norm_squared()) / 0.02).exp();
    let (start_p, start, dmp) = lattice(n, &bump, &gas);
    // Candidate: the same smooth family, 1 % higher at the peak.
    let cand_f = |x: &Vect<2>| 1.0 + 0.505 * (-((x - peak).norm_squared()) / 0.02).exp();
    let (cand, _, _) = lattice(n, &cand_f, &gas);
    let i = (start_p.pos.iter())
        .position(|x| (x - peak).norm() < 1e-9)
        .unwrap();
    assert_eq!(
        outcome(&chain(false), &cand, &start, &dmp, &gas, i),
        Outcome::Dmp
    );
    assert_eq!(
        outcome(&chain(true), &cand, &start, &dmp, &gas, i),
        Outcome::Smooth
    );
    // A smooth minimum too.
    let dip = |x: &Vect<2>| 2.0 - bump(x) + 1.0;
    let cand_dip = |x: &Vect<2>| 3.0 - cand_f(x);
    let (_, start, _) = lattice(n, &dip, &gas);
    let (cand, _, _) = lattice(n, &cand_dip, &gas);
    assert_eq!(
        outcome(&chain(true), &cand, &start, &dmp, &gas, i),
        Outcome::Smooth
    );
}

/// Next to a jump the candidate's overshoot is not released: the curvature
/// changes sign across the discontinuity.
#[test]
fn does_not_keep_it_at_a_discontinuity() {
    let gas = IdealGas::default();
    let n = 24;
    let step = |x: &Vect<2>| if x[0] < 0.5 { 1.0 } else { 0.125 };
    let (start_p, start, dmp) = lattice(n, &step, &gas);
    // Candidate: a Gibbs-like overshoot on the high side of the jump.
    let cand_f = |x: &Vect<2>| {
        let s = step(x);
        let d = (x[0] - 0.5) * n as f64;
        if (-1.0..0.0).contains(&d) {
            s + 0.05
        } else {
            s
        }
    };
    let (cand, _, _) = lattice(n, &cand_f, &gas);
    let mut fired = 0;
    for (i, x) in start_p.pos.iter().enumerate() {
        let d = (x[0] - 0.5) * n as f64;
        if (-1.0..0.0).contains(&d) && x[1] > 0.2 && x[1] < 0.8 {
            assert_eq!(
                outcome(&chain(false), &cand, &start, &dmp, &gas, i),
                Outcome::Dmp
            );
            assert_eq!(
                outcome(&chain(true), &cand, &start, &dmp, &gas, i),
                Outcome::Dmp
            );
            fired += 1;
        }
    }
    assert!(fired > 5);
}

/// `smooth` releases DMP failures, so it needs `dmp` before it; its name in a
/// scene is `"smooth"`.
#[test]
fn needs_dmp_before_it() {
    assert!(
        DetectorChain(vec![Detector::Smooth, Detector::Dmp])
            .validate()
            .is_err()
    );
    assert!(chain(true).validate().is_ok());
    let parsed: DetectorChain = serde_json::from_str(r#"["pad", "dmp", "smooth"]"#).unwrap();
    assert_eq!(parsed.0[2], Detector::Smooth);
}
