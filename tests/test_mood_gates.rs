//! The MOOD gates of issue 26: the velocity-gradient split of
//! `detectors::ducros`, the compression gate of the shock sensor
//! (`scheme.shock_ducros`), the rotation gate of the DMP relaxation
//! (`scheme.relax_rotation`) and the relative plateau (`scheme.plateau_rel`).

use sphmood::solver::mood::detectors::{
    Candidate, Detector, DetectorChain, DmpVar, Outcome, RegionFrame, compression_dominated,
    ducros, rotation_dominated,
};
use sphmood::solver::particles::Particles;
use sphmood::solver::physics::{Cons, IdealGas, Prim, Vect};

/// The thresholds a test varies; everything else is the paper's.
#[derive(Clone, Copy, Default)]
struct Tuning {
    dmp_relax: f64,
    relax_rotation: f64,
    shock_ducros: f64,
    plateau_rel: f64,
}

/// A 3 × 3 lattice of spacing 1 centred on particle 4, whose DMP set is its
/// four axis neighbours (the other sets are empty); stage-start velocity
/// `vel(x, y)`, pressure `p(x, y)`, density 1; the candidate of particle 4 has
/// density `cand_rho` (the others keep their stage-start states).
struct Lattice {
    gas: IdealGas,
    pos: Vec<Vect<2>>,
    start: Vec<Cons<2>>,
    cand: Particles<2>,
    dmp_start: Vec<usize>,
    dmp: Vec<usize>,
}

impl Lattice {
    fn new(vel: &dyn Fn(f64, f64) -> [f64; 2], p: &dyn Fn(f64, f64) -> f64, cand_rho: f64) -> Self {
        let gas = IdealGas::new(1.4).unwrap();
        let mut pos = Vec::new();
        let mut start = Vec::new();
        for k in 0..9 {
            let (x, y) = ((k % 3) as f64 - 1.0, (k / 3) as f64 - 1.0);
            pos.push(Vect::<2>::new(x, y));
            let v = vel(x, y);
            start.push(gas.to_cons(&Prim {
                rho: 1.0,
                vel: Vect::<2>::new(v[0], v[1]),
                p: p(x, y),
            }));
        }
        let mut q = start.clone();
        let w = gas.to_prim(&start[4]);
        q[4] = gas.to_cons(&Prim { rho: cand_rho, ..w });
        let cand = Particles::<2> {
            pos: pos.clone(),
            vol: vec![1.0; 9],
            q,
            fixed: vec![false; 9],
        };
        let dmp_start = vec![0, 0, 0, 0, 0, 4, 4, 4, 4, 4];
        let dmp = vec![1, 3, 5, 7];
        Lattice {
            gas,
            pos,
            start,
            cand,
            dmp_start,
            dmp,
        }
    }

    fn view(&self, t: Tuning) -> Candidate<'_, 2> {
        Candidate {
            gas: &self.gas,
            start_u: &self.start,
            start_pos: &self.pos,
            cand: &self.cand,
            dmp_start: &self.dmp_start,
            dmp: &self.dmp,
            lagrangian: false,
            region_frame: RegionFrame::Start,
            dmp_vars: &[DmpVar::Rho],
            plateau_eps: 1e-15,
            plateau_rel: t.plateau_rel,
            shock_jump: 0.1,
            dmp_relax: t.dmp_relax,
            dmp_floor: 0.0,
            shock_smooth: false,
            shock_ducros: t.shock_ducros,
            relax_rotation: t.relax_rotation,
        }
    }
}

fn rotation(x: f64, y: f64) -> [f64; 2] {
    [-y, x]
}

fn compression(x: f64, y: f64) -> [f64; 2] {
    [-x, -y]
}

fn uniform(_: f64, _: f64) -> [f64; 2] {
    [1.0, 1.0]
}

/// A rotation with a slight compression: `∇·u = −0.2`, `|∇×u| = 2`.
fn swirl(x: f64, y: f64) -> [f64; 2] {
    [-y - 0.1 * x, x - 0.1 * y]
}

#[test]
fn the_gradient_split_tells_rotation_compression_and_rest_apart() {
    let p = |_: f64, _: f64| 1.0;
    let t = Tuning::default();
    // Solid-body rotation: d = 0, |ω|² = 4, so θ = 0 and φ ≈ 1.
    let l = Lattice::new(&rotation, &p, 1.0);
    let (d, theta, phi) = ducros(&l.view(t), 4).unwrap();
    assert!(d.abs() < 1e-14 && theta < 1e-14 && (phi - 1.0).abs() < 1e-12);
    // Uniform compression: d = −2, no curl: θ ≈ 1, φ = 0.
    let l = Lattice::new(&compression, &p, 1.0);
    let (d, theta, phi) = ducros(&l.view(t), 4).unwrap();
    assert!((d + 2.0).abs() < 1e-12 && (theta - 1.0).abs() < 1e-12 && phi == 0.0);
    // Uniform velocity: the gradient is 0, below the floor: neither.
    let l = Lattice::new(&uniform, &p, 1.0);
    let (_, theta, phi) = ducros(&l.view(t), 4).unwrap();
    assert!(theta == 0.0 && phi == 0.0);
    // The swirl: θ = 0.04 / 4.04, φ = 4 / 4.04.
    let l = Lattice::new(&swirl, &p, 1.0);
    let (d, theta, phi) = ducros(&l.view(t), 4).unwrap();
    assert!((d + 0.2).abs() < 1e-12);
    assert!((theta - 0.04 / 4.04).abs() < 1e-9 && (phi - 4.0 / 4.04).abs() < 1e-9);
    // The gates at θ_c = 0.95, φ_c = 0.05.
    let g = Tuning {
        shock_ducros: 0.95,
        relax_rotation: 0.05,
        ..t
    };
    for (vel, comp, rot) in [
        (&rotation as &dyn Fn(f64, f64) -> [f64; 2], false, true),
        (&compression, true, false),
        (&uniform, false, false),
        (&swirl, false, true),
    ] {
        let l = Lattice::new(vel, &p, 1.0);
        assert_eq!(compression_dominated(&l.view(g), 4), comp);
        assert_eq!(rotation_dominated(&l.view(g), 4), rot);
    }
    // A particle without a DMP set has no gradient.
    assert!(ducros(&Lattice::new(&rotation, &p, 1.0).view(t), 0).is_none());
}

#[test]
fn the_compression_gate_spares_a_swirl_and_not_a_shock() {
    // A pressure jump of 50 % across the particle, every pair compressive.
    let p = |x: f64, _: f64| if x > 0.5 { 1.5 } else { 1.0 };
    let sensor = DetectorChain(vec![Detector::Shock]);
    let off = Tuning::default();
    let on = Tuning {
        shock_ducros: 0.95,
        ..off
    };
    let swirl = Lattice::new(&swirl, &p, 1.0);
    assert_eq!(sensor.examine(&swirl.view(off), 4), Outcome::Shock);
    assert_eq!(sensor.examine(&swirl.view(on), 4), Outcome::Accepted);
    let shock = Lattice::new(&compression, &p, 1.0);
    assert_eq!(sensor.examine(&shock.view(off), 4), Outcome::Shock);
    assert_eq!(sensor.examine(&shock.view(on), 4), Outcome::Shock);
}

#[test]
fn the_rotation_gate_relaxes_the_dmp_only_where_rotation_dominates() {
    // A candidate outside eq. 16's range and inside the relaxed one, in three
    // velocity fields: relaxed everywhere with φ_c = 0, only in the rotation
    // with φ_c = 0.05.
    let p = |_: f64, _: f64| 1.0;
    let dmp = DetectorChain(vec![Detector::Dmp]);
    let relax = Tuning {
        dmp_relax: 1.0,
        ..Tuning::default()
    };
    let gated = Tuning {
        relax_rotation: 0.05,
        ..relax
    };
    for (vel, rotating) in [
        (&rotation as &dyn Fn(f64, f64) -> [f64; 2], true),
        (&compression, false),
        (&uniform, false),
    ] {
        let mut l = Lattice::new(vel, &p, 1.0);
        // Stage-start densities 1 (x < 0), 1.1 (x = 0), 1.2 (x > 0), the
        // velocity kept: eq. 16 at particle 4 is [1, 1.2], relaxed [0.8, 1.4].
        for k in 0..9 {
            let w = l.gas.to_prim(&l.start[k]);
            let rho = 1.1 + 0.1 * l.pos[k][0];
            l.start[k] = l.gas.to_cons(&Prim { rho, ..w });
            if k != 4 {
                l.cand.q[k] = l.start[k];
            }
        }
        let w = l.gas.to_prim(&l.start[4]);
        l.cand.q[4] = l.gas.to_cons(&Prim { rho: 1.3, ..w });
        assert_eq!(dmp.examine(&l.view(Tuning::default()), 4), Outcome::Dmp);
        assert_eq!(dmp.examine(&l.view(relax), 4), Outcome::Accepted);
        let want = if rotating {
            Outcome::Accepted
        } else {
            Outcome::Dmp
        };
        assert_eq!(dmp.examine(&l.view(gated), 4), want);
    }
}

#[test]
fn the_relative_plateau_measures_flatness_against_the_magnitude() {
    // ρ = 1000 at the stage start and in the neighbours' candidates; the
    // candidate of particle 4 is 1000 (1 + 2e-6): above eq. 16's range by
    // 2e-3, far above the absolute ε_P = 1e-15.
    let p = |_: f64, _: f64| 1.0;
    let mut l = Lattice::new(&uniform, &p, 1.0);
    for k in 0..9 {
        let w = l.gas.to_prim(&l.start[k]);
        l.start[k] = l.gas.to_cons(&Prim { rho: 1000.0, ..w });
        l.cand.q[k] = l.start[k];
    }
    let w = l.gas.to_prim(&l.start[4]);
    l.cand.q[4] = l.gas.to_cons(&Prim {
        rho: 1000.0 * (1.0 + 2e-6),
        ..w
    });
    let chain = DetectorChain(vec![Detector::Dmp, Detector::Plateau]);
    let with = |plateau_rel: f64| {
        chain.examine(
            &l.view(Tuning {
                plateau_rel,
                ..Tuning::default()
            }),
            4,
        )
    };
    assert_eq!(with(0.0), Outcome::Dmp);
    assert_eq!(with(1e-6), Outcome::Dmp);
    assert_eq!(with(1e-5), Outcome::Plateau);
}
