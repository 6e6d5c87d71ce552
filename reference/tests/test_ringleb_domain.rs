//! The region `reference ringleb` accepts, `−1000 ≤ x ≤ 0.45`, `|y| ≤ 1000`:
//! there the hodograph equation has exactly one root on the whole range
//! `0 < c < 1`, at Mach < 3; beyond it the command rejects every point (with
//! the line and the allowed range) and writes nothing to stdout.
//!
//! The geometry: the lines of constant sound speed `c` are the circles of
//! centre `(J(c)/2, 0)` and radius `R(c) = 1/(2ρq²)`, so the roots at a point
//! are the circles through it. Their envelope (the limit line, where two roots
//! merge) is the only place where the number of roots can change.

use sphmood_reference::ringleb::{MAX_MACH, j_function, sound_speed_at_mach, state_at};
use std::io::Write;
use std::process::{Command, Output, Stdio};

/// The largest `x` the command accepts (the text of its error message says the same).
const X_MAX: f64 = 0.45;

/// The sonic sound speed, `c² = 5/6`.
fn c_sonic() -> f64 {
    (5.0_f64 / 6.0).sqrt()
}

/// `dJ/dc = −(1/c² + 1/c⁴ + 1/c⁶ + 1/(1 − c²))`.
fn j_prime(c: f64) -> f64 {
    -(c.powi(-2) + c.powi(-4) + c.powi(-6) + 1.0 / (1.0 - c * c))
}

/// Radius of the circle of constant `c`: `1/(2ρq²) = 1/(10 c⁵ (1 − c²))`.
fn radius(c: f64) -> f64 {
    1.0 / (10.0 * c.powi(5) * (1.0 - c * c))
}

/// `dR/dc = −R (5 − 7c²)/(c (1 − c²))`.
fn radius_prime(c: f64) -> f64 {
    -radius(c) * (5.0 - 7.0 * c * c) / (c * (1.0 - c * c))
}

/// Signed distance of `(x, y)` from the circle of constant `c`.
fn residual(c: f64, x: f64, y: f64) -> f64 {
    (x - 0.5 * j_function(c)).hypot(y) - radius(c)
}

/// Spacing of the grid of [`roots_c`].
const GRID: f64 = (1.0 - 1e-9 - 0.002) / 200_000.0;

/// The sound speeds of the roots of the hodograph equation at `(x, y)`, by
/// sign changes on a dense grid over `c ∈ [0.002, 1 − 1e-9]` (fastest first),
/// each within [`GRID`].
fn roots_c(x: f64, y: f64) -> Vec<f64> {
    let (lo, hi) = (0.002, 1.0 - 1e-9);
    let n = 200_000;
    let mut roots = Vec::new();
    let mut prev = (lo, residual(lo, x, y));
    for i in 1..=n {
        let c = lo + (hi - lo) * i as f64 / n as f64;
        let f = residual(c, x, y);
        if (prev.1 > 0.0) != (f > 0.0) {
            roots.push(0.5 * (prev.0 + c));
        }
        prev = (c, f);
    }
    roots
}

/// Mach number of sound speed `c`.
fn mach(c: f64) -> f64 {
    (5.0 * (1.0 - c * c)).sqrt() / c
}

/// The point of the limit line on the circle of `c` (upper half), for
/// supersonic `c`: where `∂(x, y)/∂(c, φ)` vanishes, `cos φ = −2R'/J'`.
fn limit_line_point(c: f64) -> (f64, f64) {
    let cos_phi = -2.0 * radius_prime(c) / j_prime(c);
    assert!(cos_phi.abs() <= 1.0, "c = {c}: cos φ = {cos_phi}");
    (
        0.5 * j_function(c) + radius(c) * cos_phi,
        radius(c) * (1.0 - cos_phi * cos_phi).sqrt(),
    )
}

fn ringleb_cli(stdin: &str) -> Output {
    let mut child = Command::new(env!("CARGO_BIN_EXE_reference"))
        .arg("ringleb")
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn reference");
    child
        .stdin
        .take()
        .unwrap()
        .write_all(stdin.as_bytes())
        .unwrap();
    child.wait_with_output().unwrap()
}

#[test]
fn derivative_formulas_match_finite_differences() {
    for c in [0.3, 0.6, 0.8165, 0.9] {
        let h = 1e-6;
        let fd_r = (radius(c + h) - radius(c - h)) / (2.0 * h);
        let fd_j = (j_function(c + h) - j_function(c - h)) / (2.0 * h);
        assert!((fd_r - radius_prime(c)).abs() < 1e-6 * radius_prime(c).abs().max(1.0));
        assert!((fd_j - j_prime(c)).abs() < 1e-6 * j_prime(c).abs());
    }
}

#[test]
fn the_limit_line_lies_right_of_the_allowed_range() {
    // Sample the limit line over the whole supersonic range.
    let n = 100_000;
    let (mut x_min, mut at) = (f64::INFINITY, 0.0);
    for i in 1..n {
        let c = c_sonic() * i as f64 / n as f64;
        let (x, _) = limit_line_point(c);
        if x < x_min {
            (x_min, at) = (x, c);
        }
    }
    assert!(
        (0.4556..0.4558).contains(&x_min),
        "leftmost point of the limit line at x = {x_min} (c = {at})"
    );
    assert!((at * at - 2.0 / 3.0).abs() < 1e-4, "at c² = {}", at * at);
    assert!(x_min > X_MAX);
    // It is the limit line: its leftmost point is a cusp, with y also at its
    // smallest (0.81), from which a thin wedge of three roots opens to the
    // right; left of the cusp there is one root.
    let (x, y) = limit_line_point(at);
    assert!((y - 0.81).abs() < 1e-6, "y = {y}");
    assert_eq!(roots_c(x + 0.05, y + 0.01).len(), 3);
    assert_eq!(roots_c(x - 0.005, y + 0.01).len(), 1);
    assert_eq!(roots_c(x + 0.05, y + 0.05).len(), 1);
}

#[test]
fn no_circle_of_mach_3_or_more_reaches_the_allowed_range() {
    // The leftmost point of the circle of c is at x = g(c) = J/2 − R; g grows
    // as c decreases towards 0 (Mach → ∞), so every circle of Mach ≥ 3 lies
    // right of g(c(3)).
    let c_floor = sound_speed_at_mach(MAX_MACH);
    let g = |c: f64| 0.5 * j_function(c) - radius(c);
    let n = 100_000;
    let mut prev = g(c_floor);
    for i in 1..=n {
        let c = c_floor * (1.0 - i as f64 / (n as f64 + 1.0));
        let v = g(c);
        assert!(v > prev, "g not monotone at c = {c}");
        prev = v;
    }
    assert!(
        (0.543..0.545).contains(&g(c_floor)),
        "g(c(3)) = {}",
        g(c_floor)
    );
    assert!(g(c_floor) > X_MAX);
}

#[test]
fn one_root_everywhere_in_the_allowed_range() {
    // Deterministic scatter over the range (a Weyl sequence), plus its corners
    // and edges, plus the paper's domain.
    let mut points = vec![
        (X_MAX, 0.0),
        (X_MAX, 0.81),
        (X_MAX, -5.0),
        (-1000.0, 1000.0),
        (-1000.0, -1000.0),
        (X_MAX, 1000.0),
        (-1.15, 0.15),
        (-0.75, 0.15),
        (0.0, 0.0),
    ];
    let (a1, a2) = (0.754_877_666_246_692_7, 0.569_840_290_998_053_3);
    for i in 0..300 {
        let (u, v) = ((0.5 + a1 * i as f64).fract(), (0.5 + a2 * i as f64).fract());
        // Half the points near the limit line, half anywhere.
        if i % 2 == 0 {
            points.push((X_MAX - 3.0 * u, 3.0 * (2.0 * v - 1.0)));
        } else {
            points.push((X_MAX - 1000.45 * u, 1000.0 * (2.0 * v - 1.0)));
        }
    }
    for (x, y) in points {
        let roots = roots_c(x, y);
        assert_eq!(roots.len(), 1, "({x}, {y}): roots at c = {roots:?}");
        assert!(mach(roots[0]) < MAX_MACH);
        let s = state_at(x, y).unwrap_or_else(|e| panic!("({x}, {y}): {e}"));
        // The library's answer is that root, and lies on its circle.
        assert!(
            (s.c - roots[0]).abs() <= GRID,
            "({x}, {y}): c = {} vs {}",
            s.c,
            roots[0]
        );
        let r = radius(s.c);
        assert!(residual(s.c, x, y).abs() < 1e-9 * r, "({x}, {y})");
    }
}

#[test]
fn the_library_returns_the_root_of_its_mach_window_at_5_5() {
    // The documented branch: (5, 5) is beyond the limit line (three roots), but
    // two of them are faster than Mach 3, and state_at returns the third.
    let roots: Vec<f64> = roots_c(5.0, 5.0).into_iter().map(mach).collect();
    assert_eq!(roots.len(), 3, "Mach {roots:?}");
    assert!(roots[0] > MAX_MACH && roots[1] > MAX_MACH && roots[2] < 1.0);
    let s = state_at(5.0, 5.0).unwrap();
    assert!((s.rho - 0.966).abs() < 1e-3, "rho = {}", s.rho);
}

#[test]
fn command_rejects_points_outside_the_range_and_writes_nothing() {
    for (point, also) in [
        ("5,5", "(5, 5)"),
        ("1.1,0", "(1.1, 0)"),
        ("0.6,0.8", "(0.6, 0.8)"),
        ("0.46,0", "(0.46, 0)"),
        ("-1000.5,0", "(-1000.5, 0)"),
        ("-0.9,1001", "(-0.9, 1001)"),
    ] {
        // A good line first: the error comes after it in the input but nothing
        // at all is written.
        let o = ringleb_cli(&format!("x,y\n-0.95,0.35\n{point}\n"));
        assert!(!o.status.success(), "{point}");
        assert!(o.stdout.is_empty(), "{point}: wrote {:?}", o.stdout);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(err.lines().count(), 1, "{err}");
        for needle in [
            "stdin line 3",
            also,
            "outside",
            "x in [-1000, 0.45], y in [-1000, 1000]",
        ] {
            assert!(err.contains(needle), "{point}: {needle:?} not in {err}");
        }
    }
}

#[test]
fn command_writes_nothing_on_malformed_input() {
    for input in [
        "x,y\n-0.95,0.35\n-0.9\n",
        "x,y\n-0.95,0.35\nfoo,1\n",
        "x,y\n-0.95,0.35\nnan,0.3\n",
        "x,z\n-0.95,0.35\n",
        "",
    ] {
        let o = ringleb_cli(input);
        assert!(!o.status.success(), "{input:?}");
        assert!(o.stdout.is_empty(), "{input:?}: wrote {:?}", o.stdout);
        assert!(!o.stderr.is_empty());
    }
    // And the same command does write for good input (the checks above can fail).
    let o = ringleb_cli("x,y\n-0.95,0.35\n0.45,0\n");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(String::from_utf8_lossy(&o.stdout).lines().count(), 3);
}
