//! Diagnosis of the particle crossings of issue 15: runs a 1D scene step by
//! step with SPH-ALE / SPH-MOOD-MLS for three detector configurations (the
//! base scheme, the paper's chain with the DMP on density only, the DMP on
//! density and pressure) and reports, per configuration,
//!
//! - the new extrema the accepted states create: after each step, the number
//!   of particles whose pressure (velocity) lies outside the range of the
//!   previous step's values over the particle and its two neighbours on each
//!   side (relative excursion > 1e−9), and the largest such excursion;
//! - the smallest volume ratio `V/V0` and the first step where it falls below
//!   1/6, the largest compression one shock of a γ = 1.4 gas can produce;
//! - at the first change of order (or the end), the closing pair: positions,
//!   gap, the particle velocities `w` of eq. 5, `ρ, u, p, V/V0`, and the time
//!   the pair needs to meet, against the step.
//!
//! Usage: `cargo run --release --example crossing_replay -- SCENE [KEY=VALUE ...]`,
//! e.g. the moving-frame Toro test 5 of the issue:
//! `cargo run --release --example crossing_replay -- sod-t1 particles.n=200
//!  'initial.left=[1,-19.59745,1000]' 'initial.right=[1,-19.59745,0.01]'
//!  initial.interface=0.8 time.t_end=0.012`.

use sphmood::harness::named_scene;
use sphmood::scene::setup::build;
use sphmood::solver::particles::Particles;
use sphmood::solver::physics::IdealGas;
use sphmood::solver::sph_ale::scheme::SphAleMood;
use sphmood::solver::time::{Scheme, ssp_rk3_step};

/// Count and largest relative size of the new extrema of `f` (values by
/// particle) in `next` against the window of ±2 neighbours (in position order
/// `ord`) in `prev`.
fn new_extrema(ord: &[usize], prev: &[f64], next: &[f64]) -> (usize, f64) {
    let n = ord.len();
    let mut count = 0;
    let mut worst: f64 = 0.0;
    for k in 0..n {
        let (a, b) = (k.saturating_sub(2), (k + 2).min(n - 1));
        let w = ord[a..=b].iter().map(|&j| prev[j]);
        let lo = w.clone().fold(f64::INFINITY, f64::min);
        let hi = w.fold(f64::NEG_INFINITY, f64::max);
        let scale = lo.abs().max(hi.abs()).max(1e-300);
        let v = next[ord[k]];
        let ex = ((lo - v).max(v - hi)) / scale;
        if ex > 1e-9 {
            count += 1;
            worst = worst.max(ex);
        }
    }
    (count, worst)
}

fn prim(gas: &IdealGas, p: &Particles<1>) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    let (mut r, mut u, mut pr) = (vec![], vec![], vec![]);
    for i in 0..p.len() {
        let s = p.u(i);
        r.push(s.rho);
        u.push(s.mom[0] / s.rho);
        pr.push(gas.pressure(&s));
    }
    (r, u, pr)
}

fn main() -> Result<(), String> {
    let mut args = std::env::args().skip(1);
    let name = args
        .next()
        .ok_or("usage: crossing_replay SCENE [KEY=VALUE ...]")?;
    let sets: Vec<String> = args.collect();
    for (label, extra) in [
        ("base (degree 0)", vec!["scheme.degree=0"]),
        (
            "cubic, paper chain, DMP on rho",
            vec!["scheme.degree=3", r#"scheme.dmp_vars=["rho"]"#],
        ),
        (
            "cubic, DMP on rho and p",
            vec!["scheme.degree=3", r#"scheme.dmp_vars=["rho","p"]"#],
        ),
    ] {
        let mut s = sets.clone();
        s.extend(extra.iter().map(|x| x.to_string()));
        let scene = named_scene(&name, &s)?;
        let gas = IdealGas::new(scene.gamma)?;
        let mut y = build::<1>(&scene, None)?;
        let vol0 = y.vol.clone();
        let mut ord: Vec<usize> = (0..y.len()).collect();
        ord.sort_by(|&a, &b| y.pos[a][0].total_cmp(&y.pos[b][0]));
        let mut scheme = SphAleMood::<1>::new(gas, scene.scheme.clone(), scene.motion)?;
        let (mut t, mut step) = (0.0, 0u64);
        let (mut np, mut wp, mut nu, mut wu) = (0usize, 0.0f64, 0usize, 0.0f64);
        let mut first_sixth: Option<(u64, f64)> = None;
        let mut vmin = (f64::INFINITY, 0usize);
        let mut dt0 = None;
        let mut end = String::from("reached t_end");
        while t < scene.time.t_end {
            let mut dt = scheme.time_step(&y)?;
            let dt_first = *dt0.get_or_insert(dt);
            if t + dt > scene.time.t_end {
                dt = scene.time.t_end - t;
            }
            let next = match ssp_rk3_step(&mut scheme, &y, dt) {
                Ok(x) => x,
                Err((at, e)) => {
                    end = format!("failed at step {}, {at}: {e}", step + 1);
                    break;
                }
            };
            let (_, u0, p0) = prim(&gas, &y);
            let (_, u1, p1) = prim(&gas, &next);
            let (c, w) = new_extrema(&ord, &p0, &p1);
            np += c;
            wp = wp.max(w);
            let (c, w) = new_extrema(&ord, &u0, &u1);
            nu += c;
            wu = wu.max(w);
            for i in 0..next.len() {
                let r = next.vol[i] / vol0[i];
                if r < vmin.0 {
                    vmin = (r, i);
                }
                if r < 1.0 / 6.0 && first_sixth.is_none() {
                    first_sixth = Some((step + 1, t + dt));
                }
            }
            let crossed = ord
                .windows(2)
                .position(|w| next.pos[w[1]][0] <= next.pos[w[0]][0]);
            if let Some(k) = crossed {
                let (i, j) = (ord[k], ord[k + 1]);
                let st = scheme.op.start_stage(&y);
                let (r, u, p) = prim(&gas, &y);
                let gap = y.pos[j][0] - y.pos[i][0];
                let closing = st.w[i][0] - st.w[j][0];
                end = format!(
                    "particles {i} and {j} cross in step {} (t = {:.4e}, dt = {dt:.3e} = {:.2e} dt_1); at its start: gap {gap:.3e} ({:.2e} of the initial spacing), w_i − w_j = {closing:.3e} (meet in {:.3e} = {:.2} dt); i: rho {:.3}, u {:.3}, p {:.4e}, V/V0 {:.3e}; j: rho {:.3}, u {:.3}, p {:.4e}, V/V0 {:.3e}",
                    step + 1,
                    t,
                    dt / dt_first,
                    gap / (vol0[i]),
                    gap / closing,
                    gap / closing / dt,
                    r[i],
                    u[i],
                    p[i],
                    y.vol[i] / vol0[i],
                    r[j],
                    u[j],
                    p[j],
                    y.vol[j] / vol0[j]
                );
                scheme.op.end_stage(st);
                break;
            }
            y = next;
            t += dt;
            step += 1;
        }
        let m = scheme.mood_stats();
        println!("== {label}: {step} steps, t = {t:.4e}: {end}");
        println!(
            "   new pressure extrema: {np} particle-steps (largest {wp:.3e} relative); new velocity extrema: {nu} (largest {wu:.3e})"
        );
        println!(
            "   smallest V/V0 = {:.3e} (particle {}); V/V0 < 1/6 first at {}; MOOD: dmp {} pad {} region {}",
            vmin.0,
            vmin.1,
            first_sixth
                .map(|(s, t)| format!("step {s}, t = {t:.4e}"))
                .unwrap_or_else(|| "never".into()),
            m.dmp,
            m.pad,
            m.region
        );
    }
    Ok(())
}
