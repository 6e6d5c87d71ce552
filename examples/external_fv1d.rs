//! `external_fv1d`: a small first-order finite-volume Godunov-type code for the
//! 1D Euler equations of an ideal gas, written as a worked example of an
//! *external solver* for the study harness: it honours the file contract of
//! [docs/external.md](../docs/external.md) and uses nothing of sphmood itself.
//!
//! Scheme. Conserved state `U = (ρ, ρu, E)`, `E = p/(γ−1) + ρu²/2`, flux
//! `F(U) = (ρu, ρu² + p, (E + p)u)`. Forward Euler in time:
//! `U_i^{n+1} = U_i^n − dt/V_i (F_{i+1/2} − F_{i−1/2})`, with the Rusanov
//! (local Lax–Friedrichs) flux `F = (F(U_L) + F(U_R))/2 − s_max/2 (U_R − U_L)`,
//! `s_max = max(|u_L| + c_L, |u_R| + c_R)`, `c = √(γp/ρ)`, and the time step
//! `dt = 0.5 min_i V_i/(|u_i| + c_i)`, the last one shortened to land on `t_end`.
//! Edges are transmissive (zero gradient: the edge cell is its own neighbour).
//!
//! Cells. The rows of `initial.csv` (fluid and, for a `ghost` boundary, the
//! boundary rows, which are fixed cells holding their state) are sorted by `x`
//! and the faces built from the volumes laid end to end, so non-uniform layouts
//! (zones) are honoured: the first face is at `x_0 − V_0/2` when the particles
//! sit at their cell centres, and in general at the centre of the offsets that
//! keep every particle inside its own cell (a perturbed lattice, whose volumes
//! are the lattice's, gets the lattice back). When no offset does, the faces
//! are the midpoints between neighbours (the ends at `x_0 − V_0/2`,
//! `x_{n−1} + V_{n−1}/2`), a note goes to stderr and `V` is then the face
//! distance. The written `x` is always the cell centre. `time.steady` is
//! ignored: the code runs to `t_end` (or `time.max_steps`, default 10^7).
//!
//! Contract: [docs/external.md](../docs/external.md). Run:
//! ```sh
//! cargo build --release --example external_fv1d
//! cargo run --release --bin study -- run sod-t1 --out /tmp/fv1d --external 'target/release/examples/external_fv1d {scene} {initial} {out}'
//! cargo run --release --bin study -- sod --external 'target/release/examples/external_fv1d {scene} {initial} {out}' --out /tmp/sod-fv1d
//! cargo run --release --bin study -- extremes --quick --external 'target/release/examples/external_fv1d {scene} {initial} {out}' --out /tmp/extremes-fv1d
//! ```
//! Exit status: 0 done; 1 inadmissible state or step cap (`summary.json` has
//! `failure`, no `particles.csv`); 2 bad input or I/O error; 3 not a 1D scene.

use std::fmt::Write as _;
use std::process::ExitCode;
use std::time::Instant;

/// Conserved state per unit length: `(ρ, ρu, E)`.
type Cons = [f64; 3];

/// An error to report: the exit status and the message.
struct Fail(u8, String);

/// A bad-input error (exit status 2) about the file `path`.
fn bad(path: &str, msg: impl std::fmt::Display) -> Fail {
    Fail(2, format!("{path}: {msg}"))
}

/// What the code needs of the scene.
struct Scene {
    gamma: f64,
    t_end: f64,
    max_steps: u64,
    ghost: bool,
}

/// The cells, sorted by position: centre, width, whether fixed, state.
struct Cells {
    x: Vec<f64>,
    v: Vec<f64>,
    fixed: Vec<bool>,
    q: Vec<Cons>,
}

/// Entry point: runs, and turns an error into its message and exit status.
fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().collect();
    match run(&args) {
        Ok(()) => ExitCode::SUCCESS,
        Err(Fail(code, msg)) => {
            eprintln!("external_fv1d: {msg}");
            ExitCode::from(code)
        }
    }
}

/// Reads the inputs, runs the time loop and writes the outputs.
fn run(args: &[String]) -> Result<(), Fail> {
    let [_, scene_path, initial_path, out] = args else {
        return Err(bad("usage", "external_fv1d SCENE_JSON INITIAL_CSV OUT_DIR"));
    };
    let sc = read_scene(scene_path)?;
    let mut cells = read_initial(initial_path, sc.gamma, sc.ghost)?;
    let io = |e| bad(out, e);
    std::fs::create_dir_all(out).map_err(io)?;
    let summary =
        |s: serde_json::Value| std::fs::write(format!("{out}/summary.json"), s.to_string());
    let (mut t, mut steps, start) = (0.0_f64, 0_u64, Instant::now());
    while t < sc.t_end {
        let failure = if steps >= sc.max_steps {
            Some(format!("step cap {} reached at t = {t:e}", sc.max_steps))
        } else {
            let dt = 0.5 * max_dt(sc.gamma, &cells);
            let last = t + dt >= sc.t_end;
            step(sc.gamma, &mut cells, if last { sc.t_end - t } else { dt });
            steps += 1;
            t = if last { sc.t_end } else { t + dt };
            inadmissible(sc.gamma, &cells)
                .map(|(i, what)| format!("{what} in cell {i} (x = {:e}) at t = {t:e}", cells.x[i]))
        };
        if let Some(msg) = failure {
            summary(serde_json::json!({"steps": steps, "failure": msg})).map_err(io)?;
            return Err(Fail(1, msg));
        }
    }
    let wall_s = start.elapsed().as_secs_f64();
    let mut csv = String::from("x,V,rho,u,p,e\n");
    for i in (0..cells.q.len()).filter(|&i| !cells.fixed[i]) {
        let (rho, u, p) = prim(sc.gamma, &cells.q[i]);
        let e = p / ((sc.gamma - 1.0) * rho);
        let _ = writeln!(
            csv,
            "{:.16e},{:.16e},{rho:.16e},{u:.16e},{p:.16e},{e:.16e}",
            cells.x[i], cells.v[i]
        );
    }
    std::fs::write(format!("{out}/particles.csv"), csv).map_err(io)?;
    summary(serde_json::json!({"steps": steps, "t_final": t, "wall_s": wall_s})).map_err(io)
}

/// Reads `dimension`, `gamma`, `time.t_end`, `time.max_steps` and `boundary.type`.
fn read_scene(path: &str) -> Result<Scene, Fail> {
    let text = std::fs::read_to_string(path).map_err(|e| bad(path, e))?;
    let s: serde_json::Value = serde_json::from_str(&text).map_err(|e| bad(path, e))?;
    let num = |v: &serde_json::Value, name: &str| {
        let what = format!("`{name}` must be a finite number");
        v.as_f64()
            .filter(|x| x.is_finite())
            .ok_or_else(|| bad(path, what))
    };
    let dim = num(&s["dimension"], "dimension")?;
    if dim != 1.0 {
        return Err(Fail(
            3,
            format!("only 1D scenes (dimension 1); this scene has dimension {dim}"),
        ));
    }
    let gamma = num(&s["gamma"], "gamma")?;
    let t_end = num(&s["time"]["t_end"], "time.t_end")?;
    if gamma <= 1.0 || t_end < 0.0 {
        let what = format!("need gamma > 1 and time.t_end >= 0, got {gamma} and {t_end}");
        return Err(bad(path, what));
    }
    let max_steps = match &s["time"]["max_steps"] {
        serde_json::Value::Null => 10_000_000,
        v => (v.as_u64()).ok_or_else(|| bad(path, "`time.max_steps` must be an integer >= 0"))?,
    };
    let ghost = match s["boundary"]["type"].as_str().unwrap_or("free") {
        "free" => false,
        "ghost" => true,
        other => return Err(bad(path, format!("unknown boundary.type `{other}`"))),
    };
    Ok(Scene {
        gamma,
        t_end,
        max_steps,
        ghost,
    })
}

/// Reads `initial.csv` (columns by name) and builds the cells (module doc).
fn read_initial(path: &str, gamma: f64, ghost: bool) -> Result<Cells, Fail> {
    let text = std::fs::read_to_string(path).map_err(|e| bad(path, e))?;
    let mut lines = text
        .lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty());
    let (_, head) = lines.next().ok_or_else(|| bad(path, "empty file"))?;
    let header: Vec<&str> = head.split(',').map(str::trim).collect();
    let col = |name: &str| {
        let missing = || bad(path, format!("missing column `{name}`"));
        header.iter().position(|h| *h == name).ok_or_else(missing)
    };
    let kind = col("kind")?;
    let cols = [col("x")?, col("V")?, col("rho")?, col("u")?, col("p")?];
    let mut rows = Vec::new();
    for (row, (line, text)) in lines.enumerate() {
        let at = |msg: String| bad(path, format!("row {} (line {}){msg}", row + 1, line + 1));
        let f: Vec<&str> = text.split(',').map(str::trim).collect();
        if f.len() != header.len() {
            return Err(at(format!(
                ": {} fields, the header has {}",
                f.len(),
                header.len()
            )));
        }
        let mut val = [0.0; 5];
        for (k, &c) in cols.iter().enumerate() {
            let (name, s) = (header[c], f[c]);
            let number = (s.parse::<f64>().ok()).filter(|x| x.is_finite());
            val[k] = number
                .ok_or_else(|| at(format!(", column {name}: `{s}` is not a finite number")))?;
            if [1, 2, 4].contains(&k) && val[k] <= 0.0 {
                return Err(at(format!(", column {name}: {s} is not positive")));
            }
        }
        let fixed = match f[kind] {
            "fluid" => false,
            "boundary" if ghost => true,
            other => {
                return Err(at(format!(
                    ", column kind: `{other}` (want fluid, or boundary with a ghost boundary)"
                )));
            }
        };
        rows.push((val, fixed));
    }
    rows.sort_by(|a, b| a.0[0].total_cmp(&b.0[0]));
    if !rows.iter().any(|r| !r.1) {
        return Err(bad(path, "no fluid rows"));
    }
    if let Some(w) = rows.windows(2).find(|w| w[0].0[0] >= w[1].0[0]) {
        return Err(bad(path, format!("two particles at x = {}", w[0].0[0])));
    }
    let x: Vec<f64> = rows.iter().map(|r| r.0[0]).collect();
    let face = faces(&x, &rows.iter().map(|r| r.0[1]).collect::<Vec<_>>());
    Ok(Cells {
        x: face.windows(2).map(|f| 0.5 * (f[0] + f[1])).collect(),
        v: face.windows(2).map(|f| f[1] - f[0]).collect(),
        fixed: rows.iter().map(|r| r.1).collect(),
        q: rows
            .iter()
            .map(|r| cons(gamma, r.0[2], r.0[3], r.0[4]))
            .collect(),
    })
}

/// The `n + 1` faces of the cells of the sorted positions `x` with volumes `v`:
/// the volumes laid end to end (`s_i = Σ_{j<i} V_j`), shifted by the centre of
/// the offsets `o` that put every particle in its own cell
/// (`s_i + o ≤ x_i ≤ s_{i+1} + o`, to 1e-9 of the length; `o = x_0 − V_0/2` for
/// particles at their cell centres); when no offset does, the midpoints between
/// neighbours, the ends at `x_0 − V_0/2` and `x_{n−1} + V_{n−1}/2`.
fn faces(x: &[f64], v: &[f64]) -> Vec<f64> {
    let n = x.len();
    let mut s = vec![0.0];
    for vi in v {
        s.push(s[s.len() - 1] + vi);
    }
    let lo = (0..n)
        .map(|i| x[i] - s[i + 1])
        .fold(f64::NEG_INFINITY, f64::max);
    let hi = (0..n).map(|i| x[i] - s[i]).fold(f64::INFINITY, f64::min);
    if lo <= hi + 1e-9 * s[n] {
        return s.iter().map(|s| s + 0.5 * (lo + hi)).collect();
    }
    eprintln!(
        "external_fv1d: note: the volumes do not tile the positions; cells end halfway between neighbours"
    );
    let mut f = vec![x[0] - 0.5 * v[0]];
    f.extend((1..n).map(|i| 0.5 * (x[i - 1] + x[i])));
    f.push(x[n - 1] + 0.5 * v[n - 1]);
    f
}

/// Conserved state of the primitive state `(ρ, u, p)`.
fn cons(gamma: f64, rho: f64, u: f64, p: f64) -> Cons {
    [rho, rho * u, p / (gamma - 1.0) + 0.5 * rho * u * u]
}

/// Primitive state `(ρ, u, p)` of a conserved state.
fn prim(gamma: f64, q: &Cons) -> (f64, f64, f64) {
    let u = q[1] / q[0];
    (q[0], u, (gamma - 1.0) * (q[2] - 0.5 * q[1] * u))
}

/// Physical flux `F(U)` and the fastest signal speed `|u| + c`.
fn flux(gamma: f64, q: &Cons) -> (Cons, f64) {
    let (rho, u, p) = prim(gamma, q);
    (
        [q[1], q[1] * u + p, (q[2] + p) * u],
        u.abs() + (gamma * p / rho).sqrt(),
    )
}

/// Rusanov (local Lax–Friedrichs) flux between the states `l` and `r`.
fn rusanov(gamma: f64, l: &Cons, r: &Cons) -> Cons {
    let ((fl, sl), (fr, sr)) = (flux(gamma, l), flux(gamma, r));
    let s = sl.max(sr);
    std::array::from_fn(|k| 0.5 * (fl[k] + fr[k]) - 0.5 * s * (r[k] - l[k]))
}

/// The stable step at CFL 1: `min_i V_i / (|u_i| + c_i)`.
fn max_dt(gamma: f64, c: &Cells) -> f64 {
    c.q.iter()
        .zip(&c.v)
        .map(|(q, v)| v / flux(gamma, q).1)
        .fold(f64::INFINITY, f64::min)
}

/// One forward-Euler step of size `dt`; fixed cells keep their state and the
/// edges are transmissive (the edge cell is its own outer neighbour).
fn step(gamma: f64, c: &mut Cells, dt: f64) {
    let n = c.q.len();
    let f: Vec<Cons> = (0..=n)
        .map(|k| rusanov(gamma, &c.q[k.saturating_sub(1)], &c.q[k.min(n - 1)]))
        .collect();
    for i in (0..n).filter(|&i| !c.fixed[i]) {
        for k in 0..3 {
            c.q[i][k] -= dt / c.v[i] * (f[i + 1][k] - f[i][k]);
        }
    }
}

/// The first cell whose density or pressure is not a positive finite number.
fn inadmissible(gamma: f64, c: &Cells) -> Option<(usize, &'static str)> {
    c.q.iter().enumerate().find_map(|(i, q)| {
        let (rho, u, p) = prim(gamma, q);
        if !(rho.is_finite() && u.is_finite() && p.is_finite()) {
            Some((i, "non-finite state"))
        } else if rho <= 0.0 {
            Some((i, "negative density"))
        } else if p <= 0.0 {
            Some((i, "negative pressure"))
        } else {
            None
        }
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// 200 uniform cells on [0, 1] holding `state(x)` as `(ρ, u, p)`.
    fn cells(state: impl Fn(f64) -> (f64, f64, f64)) -> Cells {
        let n = 200;
        let x: Vec<f64> = (0..n).map(|i| (i as f64 + 0.5) / n as f64).collect();
        let q = x
            .iter()
            .map(|&x| state(x))
            .map(|(r, u, p)| cons(1.4, r, u, p));
        let (v, fixed) = (vec![1.0 / n as f64; n], vec![false; n]);
        Cells {
            q: q.collect(),
            x,
            v,
            fixed,
        }
    }

    #[test]
    fn constant_state_kept_exactly_and_sod_mass_conserved() {
        let mut c = cells(|_| (0.7, 0.3, 2.5));
        let before = c.q.clone();
        let dt = 0.5 * max_dt(1.4, &c);
        step(1.4, &mut c, dt);
        assert_eq!(c.q, before);

        let sod = |x: f64| {
            if x < 0.5 {
                (1.0, 0.0, 1.0)
            } else {
                (0.125, 0.0, 0.1)
            }
        };
        let mut c = cells(sod);
        let mass = |c: &Cells| c.q.iter().zip(&c.v).map(|(q, v)| q[0] * v).sum::<f64>();
        let m0 = mass(&c);
        let dt = 0.5 * max_dt(1.4, &c);
        step(1.4, &mut c, dt);
        assert!((mass(&c) - m0).abs() <= 1e-15 * m0, "{} vs {m0}", mass(&c));
        assert!((m0 - 0.5625).abs() < 1e-14);
        assert!(
            c.q[99][0] < 1.0 && c.q[100][0] > 0.125,
            "the step moved nothing"
        );
    }
}
