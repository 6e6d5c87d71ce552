//! Shu's isentropic vortex: the field satisfies the unsteady Euler equations
//! (centred finite differences in x, y and t), its radial momentum balance
//! `dp/dr = ρ u_θ²/r` holds, it is isentropic, and a field with a wrong
//! temperature law fails the same checks.

use sphmood_reference::vortex::IsentropicVortex;

const GAMMA: f64 = 1.4;

type Field = Box<dyn Fn(f64, f64, f64) -> [f64; 4]>;

fn exact(velocity: [f64; 2]) -> Field {
    let v = IsentropicVortex::shu(velocity).unwrap();
    Box::new(move |x, y, t| v.state_at(x, y, t).unwrap())
}

/// The vortex with the pressure of the background (p = 1): not a solution
/// (nothing balances the centripetal acceleration).
fn wrong_pressure(velocity: [f64; 2]) -> Field {
    let v = IsentropicVortex::shu(velocity).unwrap();
    Box::new(move |x, y, t| {
        let s = v.state_at(x, y, t).unwrap();
        [s[0], s[1], s[2], 1.0]
    })
}

fn conserved(s: &[f64; 4]) -> [f64; 4] {
    let e = s[3] / (GAMMA - 1.0) + 0.5 * s[0] * (s[1] * s[1] + s[2] * s[2]);
    [s[0], s[0] * s[1], s[0] * s[2], e]
}

fn fluxes(s: &[f64; 4]) -> ([f64; 4], [f64; 4]) {
    let [rho, u, v, p] = *s;
    let e = conserved(s)[3];
    (
        [rho * u, rho * u * u + p, rho * u * v, u * (e + p)],
        [rho * v, rho * u * v, rho * v * v + p, v * (e + p)],
    )
}

/// Largest |∂U/∂t + ∂F/∂x + ∂G/∂y| over the four equations (centred
/// differences of step h in space and time).
fn residual(f: &Field, x: f64, y: f64, t: f64, h: f64) -> f64 {
    let (fe, _) = fluxes(&f(x + h, y, t));
    let (fw, _) = fluxes(&f(x - h, y, t));
    let (_, gn) = fluxes(&f(x, y + h, t));
    let (_, gs) = fluxes(&f(x, y - h, t));
    let un = conserved(&f(x, y, t + h));
    let uo = conserved(&f(x, y, t - h));
    (0..4)
        .map(|k| ((un[k] - uo[k]) + (fe[k] - fw[k]) + (gn[k] - gs[k])).abs() / (2.0 * h))
        .fold(0.0, f64::max)
}

fn worst(f: &Field, t: f64, h: f64) -> f64 {
    let mut w: f64 = 0.0;
    for i in 0..=20 {
        for j in 0..=20 {
            let x = -5.0 + 0.5 * i as f64;
            let y = -5.0 + 0.5 * j as f64;
            w = w.max(residual(f, x, y, t, h));
        }
    }
    w
}

#[test]
fn the_advected_vortex_solves_the_unsteady_euler_equations() {
    let f = exact([1.0, 1.0]);
    for t in [0.0, 0.7, 2.0] {
        let r1 = worst(&f, t, 1e-3);
        let r2 = worst(&f, t, 2e-3);
        // Truncation error of the centred differences: O(h²), so ≈ 4× for 2h.
        assert!(r1 < 1e-5, "t = {t}: residual {r1:e}");
        assert!(
            (3.5..4.5).contains(&(r2 / r1)),
            "t = {t}: ratio {}",
            r2 / r1
        );
    }
    let bad = worst(&wrong_pressure([1.0, 1.0]), 0.7, 1e-3);
    assert!(bad > 1e-2, "the wrong field's residual is {bad:e}");
}

#[test]
fn the_vortex_at_rest_is_steady_and_in_radial_balance() {
    let f = exact([0.0, 0.0]);
    assert_eq!(f(0.3, -1.1, 0.0), f(0.3, -1.1, 2.0));
    assert!(worst(&f, 1.0, 1e-3) < 1e-5);
    // dp/dr = ρ u_θ²/r along the ray y = 0 (u_θ = v there), centred differences.
    let h = 1e-4;
    let mut checked = 0;
    for k in 1..50 {
        let r = 0.1 * k as f64;
        let dpdr = (f(r + h, 0.0, 0.0)[3] - f(r - h, 0.0, 0.0)[3]) / (2.0 * h);
        let s = f(r, 0.0, 0.0);
        let rhs = s[0] * s[2] * s[2] / r;
        assert!(
            (dpdr - rhs).abs() < 1e-7 * (1.0 + rhs.abs()),
            "r = {r}: {dpdr:e} vs {rhs:e}"
        );
        assert!(s[1].abs() < 1e-15, "radial velocity at r = {r}: {}", s[1]);
        checked += 1;
    }
    assert_eq!(checked, 49);
    let g = wrong_pressure([0.0, 0.0]);
    assert!(worst(&g, 0.0, 1e-3) > 1e-2);
}

#[test]
fn entropy_is_constant() {
    let f = exact([1.0, 1.0]);
    let mut w: f64 = 0.0;
    for i in 0..=40 {
        for j in 0..=40 {
            let s = f(-5.0 + 0.25 * i as f64, -5.0 + 0.25 * j as f64, 1.3);
            w = w.max((s[3] / s[0].powf(GAMMA) - 1.0).abs());
        }
    }
    assert!(w < 1e-14, "largest entropy deviation {w:e}");
}
