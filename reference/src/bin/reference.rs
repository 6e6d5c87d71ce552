//! `reference`: command-line access to the exact and converged reference
//! solutions of `sphmood-reference` (SCHEME.md §5).
//!
//! - `reference riemann --left ρ,u,p --right ρ,u,p [--gamma G] --star`:
//!   star state as one JSON object (Toro ch. 4).
//! - `reference riemann ... --x0 X --t T (--x x1,x2,… | --n N --domain a,b)`:
//!   CSV `x,rho,u,p` of the exact profile.
//! - `reference ringleb`: CSV `x,y` on stdin → CSV `x,y,rho,u,v,p`, for points
//!   with `−1000 ≤ x ≤ 0.45`, `|y| ≤ 1000`, where the hodograph solution is
//!   single-valued (`RINGLEB_X_MAX`); all input is read and checked before
//!   anything is written.
//! - `reference radial --geometry G --inner ρ,u,p --outer ρ,u,p --r0 R0
//!   --rmax R --t T --cells N [--gamma G] [--cfl C] [--limiter L] [--threads K]`:
//!   CSV `r,rho,u,p` at cell centres.
//!
//! Numbers are written with 17 significant digits (`{:.16e}`). Any invalid
//! input ends with a non-zero exit status and one line on stderr naming the
//! argument and what it allows.

use clap::{Args, Parser, Subcommand};
use sphmood_reference::radial::{Geometry, Limiter, RadialProblem};
use sphmood_reference::riemann::{PrimState1, RiemannSolution};
use sphmood_reference::{ReferenceError, ringleb};
use std::io::{self, BufRead, BufWriter, Write};
use std::process::ExitCode;

/// Exact and converged reference solutions for the SPH-MOOD-MLS harness.
#[derive(Parser, Debug)]
#[command(name = "reference", version, about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Exact Riemann solver for an ideal gas (Toro ch. 4): star state or profile.
    Riemann(RiemannArgs),
    /// Exact Ringleb flow (γ = 1.4): reads CSV `x,y` on stdin, writes `x,y,rho,u,v,p`.
    ///
    /// Accepts points with -1000 <= x <= 0.45 and -1000 <= y <= 1000, where the
    /// hodograph solution is single-valued; any other point, or a malformed
    /// line, is an error naming the line, and nothing is written.
    Ringleb,
    /// Radially symmetric finite-volume Euler solver (MUSCL-HLLC-RK2); writes `r,rho,u,p`.
    Radial(RadialArgs),
}

#[derive(Args, Debug)]
struct RiemannArgs {
    /// Left state `rho,u,p` (rho >= 0, p >= 0; rho = 0 with p = 0 is vacuum).
    #[arg(long, allow_hyphen_values = true)]
    left: String,
    /// Right state `rho,u,p`.
    #[arg(long, allow_hyphen_values = true)]
    right: String,
    /// Ratio of specific heats, > 1.
    #[arg(long, default_value = "1.4", allow_hyphen_values = true)]
    gamma: String,
    /// Print the star state as JSON instead of a profile.
    #[arg(long)]
    star: bool,
    /// Position of the initial discontinuity (profile mode).
    #[arg(long, allow_hyphen_values = true)]
    x0: Option<String>,
    /// Time > 0 of the profile.
    #[arg(long, allow_hyphen_values = true)]
    t: Option<String>,
    /// Comma-separated sample positions (profile mode; or use --n and --domain).
    #[arg(long, allow_hyphen_values = true)]
    x: Option<String>,
    /// Number >= 2 of equally spaced sample points, both ends included.
    #[arg(long)]
    n: Option<String>,
    /// Interval `a,b` (a < b) for --n.
    #[arg(long, allow_hyphen_values = true)]
    domain: Option<String>,
}

#[derive(Args, Debug)]
struct RadialArgs {
    /// planar, cylindrical or spherical.
    #[arg(long)]
    geometry: String,
    /// State `rho,u,p` for r <= r0 (rho > 0, p > 0).
    #[arg(long, allow_hyphen_values = true)]
    inner: String,
    /// State `rho,u,p` for r > r0 (rho > 0, p > 0).
    #[arg(long, allow_hyphen_values = true)]
    outer: String,
    /// Radius of the initial discontinuity, 0 <= r0 <= rmax.
    #[arg(long, allow_hyphen_values = true)]
    r0: String,
    /// Outer radius of the domain (transmissive), > 0.
    #[arg(long, allow_hyphen_values = true)]
    rmax: String,
    /// Final time, >= 0.
    #[arg(long, allow_hyphen_values = true)]
    t: String,
    /// Number of cells, >= 2.
    #[arg(long)]
    cells: String,
    /// Ratio of specific heats, > 1.
    #[arg(long, default_value = "1.4", allow_hyphen_values = true)]
    gamma: String,
    /// Courant number in (0, 1].
    #[arg(long, default_value = "0.5", allow_hyphen_values = true)]
    cfl: String,
    /// Slope limiter: minmod, vanleer or mc.
    #[arg(long, default_value = "mc")]
    limiter: String,
    /// Worker threads, >= 1, or 0 for all available cores (the result does not
    /// depend on it).
    #[arg(long, default_value = "0")]
    threads: String,
}

/// A one-line error naming the command-line flag.
struct CliError(String);

impl CliError {
    fn flag(flag: &str, message: impl std::fmt::Display) -> Self {
        Self(format!("--{flag}: {message}"))
    }
}

/// Maps an error of the library to the flag that carries the offending value.
fn from_library(e: ReferenceError) -> CliError {
    match e {
        ReferenceError::InvalidInput { argument, message } => {
            let flag = match argument.as_str() {
                "r_max" => "rmax",
                "t_end" => "t",
                a if a.starts_with("x[") => "x",
                a => a,
            };
            CliError::flag(flag, message)
        }
        other => CliError(other.to_string()),
    }
}

fn parse_number(flag: &str, s: &str) -> Result<f64, CliError> {
    s.trim()
        .parse::<f64>()
        .ok()
        .filter(|v| v.is_finite())
        .ok_or_else(|| CliError::flag(flag, format!("expected a finite number, got '{s}'")))
}

fn parse_list(flag: &str, s: &str) -> Result<Vec<f64>, CliError> {
    s.split(',').map(|v| parse_number(flag, v)).collect()
}

fn parse_triple(flag: &str, s: &str) -> Result<PrimState1, CliError> {
    match parse_list(flag, s)?.as_slice() {
        &[rho, u, p] => Ok(PrimState1::new(rho, u, p)),
        v => Err(CliError::flag(
            flag,
            format!("expected three numbers rho,u,p, got {} in '{s}'", v.len()),
        )),
    }
}

fn parse_count(flag: &str, s: &str, min: usize) -> Result<usize, CliError> {
    s.trim()
        .parse::<usize>()
        .ok()
        .filter(|&n| n >= min)
        .ok_or_else(|| CliError::flag(flag, format!("expected an integer >= {min}, got '{s}'")))
}

fn require<'a>(flag: &str, v: &'a Option<String>) -> Result<&'a str, CliError> {
    v.as_deref()
        .ok_or_else(|| CliError::flag(flag, "required for a profile (or pass --star)"))
}

fn write_row(out: &mut impl Write, values: &[f64]) -> io::Result<()> {
    let row: Vec<String> = values.iter().map(|v| format!("{v:.16e}")).collect();
    writeln!(out, "{}", row.join(","))
}

fn io_error(e: io::Error) -> CliError {
    CliError(format!("cannot write output: {e}"))
}

fn run_riemann(a: &RiemannArgs) -> Result<(), CliError> {
    let left = parse_triple("left", &a.left)?;
    let right = parse_triple("right", &a.right)?;
    let gamma = parse_number("gamma", &a.gamma)?;
    let solution = RiemannSolution::new(left, right, gamma).map_err(from_library)?;
    let stdout = io::stdout();
    let mut out = BufWriter::new(stdout.lock());
    if a.star {
        for (flag, v) in [
            ("x0", &a.x0),
            ("t", &a.t),
            ("x", &a.x),
            ("n", &a.n),
            ("domain", &a.domain),
        ] {
            if v.is_some() {
                return Err(CliError::flag(flag, "not allowed together with --star"));
            }
        }
        let json = serde_json::to_string(solution.star())
            .map_err(|e| CliError(format!("cannot encode the star state: {e}")))?;
        writeln!(out, "{json}").map_err(io_error)?;
        return out.flush().map_err(io_error);
    }
    let x0 = parse_number("x0", require("x0", &a.x0)?)?;
    let t = parse_number("t", require("t", &a.t)?)?;
    let xs = match (&a.x, &a.n, &a.domain) {
        (Some(x), None, None) => parse_list("x", x)?,
        (None, Some(n), Some(domain)) => {
            let n = parse_count("n", n, 2)?;
            let (lo, hi) = match parse_list("domain", domain)?.as_slice() {
                &[lo, hi] if lo < hi => (lo, hi),
                _ => {
                    return Err(CliError::flag(
                        "domain",
                        format!("expected two numbers a,b with a < b, got '{domain}'"),
                    ));
                }
            };
            let span = hi - lo;
            (0..n)
                .map(|i| {
                    if i + 1 == n {
                        hi
                    } else {
                        lo + span * (i as f64) / ((n - 1) as f64)
                    }
                })
                .collect()
        }
        (Some(_), _, _) => {
            return Err(CliError::flag(
                "x",
                "give either --x or --n with --domain, not both",
            ));
        }
        (None, Some(_), None) => return Err(CliError::flag("domain", "required with --n")),
        (None, None, Some(_)) => return Err(CliError::flag("n", "required with --domain")),
        (None, None, None) => {
            return Err(CliError::flag(
                "x",
                "required for a profile (or --n with --domain, or --star)",
            ));
        }
    };
    let profile = sphmood_reference::riemann::solve_profile(left, right, gamma, x0, t, &xs)
        .map_err(from_library)?;
    writeln!(out, "x,rho,u,p").map_err(io_error)?;
    for (x, w) in xs.iter().zip(&profile) {
        write_row(&mut out, &[*x, w.rho, w.u, w.p]).map_err(io_error)?;
    }
    out.flush().map_err(io_error)
}

/// Largest `x` accepted by `reference ringleb`. Left of the limit line's
/// leftmost points, `(0.45568, ±0.81)` (cusps of the limit line, at `c² = 2/3`,
/// Mach `√(5/2)`), every
/// point lies on exactly one circle of constant sound speed, so the hodograph
/// solution is single-valued there; and no circle of Mach ≥ 3 reaches left of
/// `x = 0.544`. So for `x ≤ 0.45` the equation has exactly one root on the
/// whole range `0 < c < 1` and that root has Mach < 3. Further right the
/// solution is multivalued in places (three roots at `(1.1, 0)`, `(0.6, 0.8)`,
/// `(5, 5)`), and the command rejects every such point rather than pick a root.
/// Both numbers are checked in `reference/tests/test_ringleb_domain.rs`.
const RINGLEB_X_MAX: f64 = 0.45;

/// Largest `|x|` and `|y|` accepted by `reference ringleb`: far from the
/// origin the flow approaches stagnation (`1 − c ≈ 1/(20 r)`) and `c` loses
/// digits.
const RINGLEB_COORD_MAX: f64 = 1000.0;

/// The allowed range of `reference ringleb`, as printed in its errors.
fn ringleb_range() -> String {
    format!(
        "x in [-{RINGLEB_COORD_MAX}, {RINGLEB_X_MAX}], y in [-{RINGLEB_COORD_MAX}, {RINGLEB_COORD_MAX}] (where Ringleb's hodograph solution is single-valued)"
    )
}

/// One data line of `reference ringleb`'s input: `x,y` in the allowed range.
fn ringleb_point(line_no: usize, line: &str) -> Result<(f64, f64), CliError> {
    let fields: Vec<f64> = line
        .split(',')
        .map(|s| s.trim().parse::<f64>().ok().filter(|v| v.is_finite()))
        .collect::<Option<_>>()
        .filter(|v: &Vec<f64>| v.len() == 2)
        .ok_or_else(|| {
            CliError(format!(
                "stdin line {line_no}: expected two finite numbers x,y, got '{line}'"
            ))
        })?;
    let (x, y) = (fields[0], fields[1]);
    let inside = (-RINGLEB_COORD_MAX..=RINGLEB_X_MAX).contains(&x)
        && (-RINGLEB_COORD_MAX..=RINGLEB_COORD_MAX).contains(&y);
    if !inside {
        return Err(CliError(format!(
            "stdin line {line_no}: point ({x}, {y}) is outside the allowed range: {}",
            ringleb_range()
        )));
    }
    Ok((x, y))
}

/// `reference ringleb`: reads and checks every line of stdin, computes every
/// state, and only then writes the CSV, so an input error writes nothing to
/// stdout.
fn run_ringleb() -> Result<(), CliError> {
    let mut rows = Vec::new();
    let mut header_seen = false;
    for (i, line) in io::stdin().lock().lines().enumerate() {
        let line = line.map_err(|e| CliError(format!("stdin: cannot read line {}: {e}", i + 1)))?;
        let line = line.trim();
        if line.is_empty() {
            continue;
        }
        if !header_seen {
            if line.replace(' ', "") != "x,y" {
                return Err(CliError(format!(
                    "stdin line {}: expected the CSV header 'x,y', got '{line}'",
                    i + 1
                )));
            }
            header_seen = true;
            continue;
        }
        let (x, y) = ringleb_point(i + 1, line)?;
        let s = ringleb::state_at(x, y).map_err(|e| {
            CliError(format!(
                "stdin line {}: {e}; allowed: {}",
                i + 1,
                ringleb_range()
            ))
        })?;
        rows.push([x, y, s.rho, s.u, s.v, s.p]);
    }
    if !header_seen {
        return Err(CliError(
            "stdin: expected CSV with header 'x,y', got no input".into(),
        ));
    }
    let stdout = io::stdout();
    let mut out = BufWriter::new(stdout.lock());
    writeln!(out, "x,y,rho,u,v,p").map_err(io_error)?;
    for row in &rows {
        write_row(&mut out, row).map_err(io_error)?;
    }
    out.flush().map_err(io_error)
}

fn run_radial(a: &RadialArgs) -> Result<(), CliError> {
    let problem = RadialProblem {
        geometry: a.geometry.parse::<Geometry>().map_err(from_library)?,
        gamma: parse_number("gamma", &a.gamma)?,
        inner: parse_triple("inner", &a.inner)?,
        outer: parse_triple("outer", &a.outer)?,
        r0: parse_number("r0", &a.r0)?,
        r_max: parse_number("rmax", &a.rmax)?,
        t_end: parse_number("t", &a.t)?,
        cells: parse_count("cells", &a.cells, 2)?,
        cfl: parse_number("cfl", &a.cfl)?,
        limiter: a.limiter.parse::<Limiter>().map_err(from_library)?,
        threads: match parse_count("threads", &a.threads, 0)? {
            0 => std::thread::available_parallelism().map_or(1, |n| n.get()),
            n => n,
        },
    };
    let solution = problem.solve().map_err(from_library)?;
    let stdout = io::stdout();
    let mut out = BufWriter::new(stdout.lock());
    writeln!(out, "r,rho,u,p").map_err(io_error)?;
    for i in 0..solution.cells() {
        write_row(
            &mut out,
            &[solution.r[i], solution.rho[i], solution.u[i], solution.p[i]],
        )
        .map_err(io_error)?;
    }
    out.flush().map_err(io_error)
}

/// Collapses clap's multi-line error into one line.
fn one_line(e: &clap::Error) -> String {
    let text = e.to_string();
    let parts: Vec<&str> = text
        .lines()
        .map(str::trim)
        .filter(|l| {
            !l.is_empty() && !l.starts_with("Usage:") && !l.starts_with("For more information")
        })
        .collect();
    let joined = parts.join(" ");
    joined
        .strip_prefix("error: ")
        .unwrap_or(&joined)
        .to_string()
}

fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) => {
            if e.use_stderr() {
                eprintln!("error: {}", one_line(&e));
                return ExitCode::from(2);
            }
            // --help and --version.
            let _ = e.print();
            return ExitCode::SUCCESS;
        }
    };
    let result = match &cli.command {
        Command::Riemann(a) => run_riemann(a),
        Command::Ringleb => run_ringleb(),
        Command::Radial(a) => run_radial(a),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(CliError(message)) => {
            eprintln!("error: {message}");
            ExitCode::FAILURE
        }
    }
}
