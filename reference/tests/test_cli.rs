//! The `reference` binary: its output formats, agreement with the library,
//! and one-line errors that name the argument.

use sphmood_reference::radial::RadialProblem;
use sphmood_reference::riemann::{PrimState1, RiemannSolution};
use sphmood_reference::ringleb;
use std::io::Write;
use std::process::{Command, Output, Stdio};

fn run(args: &[&str], stdin: Option<&str>) -> Output {
    let mut child = Command::new(env!("CARGO_BIN_EXE_reference"))
        .args(args)
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn reference");
    {
        let mut pipe = child.stdin.take().unwrap();
        if let Some(text) = stdin {
            pipe.write_all(text.as_bytes()).unwrap();
        }
    }
    child.wait_with_output().unwrap()
}

fn stdout(o: &Output) -> String {
    assert!(
        o.status.success(),
        "failed: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    String::from_utf8(o.stdout.clone()).unwrap()
}

fn csv(text: &str) -> (String, Vec<Vec<f64>>) {
    let mut lines = text.lines();
    let header = lines.next().unwrap().to_string();
    let rows = lines
        .map(|l| l.split(',').map(|v| v.parse::<f64>().unwrap()).collect())
        .collect();
    (header, rows)
}

const SOD_L: PrimState1 = PrimState1::new(1.0, 0.0, 1.0);
const SOD_R: PrimState1 = PrimState1::new(0.125, 0.0, 0.1);

#[test]
fn riemann_star_prints_one_json_object() {
    let out = stdout(&run(
        &[
            "riemann",
            "--left",
            "1,0,1",
            "--right",
            "0.125,0,0.1",
            "--star",
        ],
        None,
    ));
    assert_eq!(out.lines().count(), 1);
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    let star = *RiemannSolution::new(SOD_L, SOD_R, 1.4).unwrap().star();
    // Exact round trip: serde_json is built with `float_roundtrip` (its
    // default number parser is not correctly rounded).
    let number = |key: &str| -> f64 { v[key].as_f64().unwrap() };
    assert_eq!(number("p_star"), star.p_star);
    assert_eq!(number("u_star"), star.u_star);
    assert_eq!(number("rho_star_left"), star.rho_star_left);
    assert_eq!(number("rho_star_right"), star.rho_star_right);
    assert_eq!(v["left_wave"], "rarefaction");
    assert_eq!(v["right_wave"], "shock");
    let vac = stdout(&run(
        &[
            "riemann", "--left", "1,0,1", "--right", "0,0,0", "--gamma", "1.4", "--star",
        ],
        None,
    ));
    let v: serde_json::Value = serde_json::from_str(&vac).unwrap();
    assert_eq!(v["right_wave"], "vacuum");
}

#[test]
fn riemann_profile_csv_round_trips_the_library_values() {
    let out = stdout(&run(
        &[
            "riemann",
            "--left",
            "1,0,1",
            "--right=0.125,0,0.1",
            "--x0",
            "0.5",
            "--t",
            "0.2",
            "--x",
            "0.1,0.25,0.9,-0.5",
        ],
        None,
    ));
    let (header, rows) = csv(&out);
    assert_eq!(header, "x,rho,u,p");
    let sol = RiemannSolution::new(SOD_L, SOD_R, 1.4).unwrap();
    assert_eq!(rows.len(), 4);
    for row in &rows {
        let w = sol.sample((row[0] - 0.5) / 0.2);
        assert_eq!(
            &row[1..],
            &[w.rho, w.u, w.p],
            "17 significant digits round-trip exactly"
        );
    }
    let first = out.lines().nth(1).unwrap();
    let mantissa = first.split(',').next().unwrap().split('e').next().unwrap();
    assert_eq!(mantissa.len(), 18, "{first}");
}

#[test]
fn riemann_profile_on_equally_spaced_points() {
    let out = stdout(&run(
        &[
            "riemann",
            "--left",
            "1,0,1",
            "--right",
            "0.125,0,0.1",
            "--x0",
            "0.5",
            "--t",
            "0.2",
            "--n",
            "5",
            "--domain",
            "0,1",
        ],
        None,
    ));
    let (_, rows) = csv(&out);
    let xs: Vec<f64> = rows.iter().map(|r| r[0]).collect();
    assert_eq!(xs, [0.0, 0.25, 0.5, 0.75, 1.0]);
}

#[test]
fn ringleb_reads_points_on_stdin() {
    let out = stdout(&run(&["ringleb"], Some("x,y\n-0.95,0.35\n-0.75,0.15\n")));
    let (header, rows) = csv(&out);
    assert_eq!(header, "x,y,rho,u,v,p");
    assert_eq!(rows.len(), 2);
    for row in rows {
        let s = ringleb::state_at(row[0], row[1]).unwrap();
        assert_eq!(&row[2..], &[s.rho, s.u, s.v, s.p]);
    }
    let bad = run(&["ringleb"], Some("x,y\n1.1,0.0\n"));
    assert!(!bad.status.success());
    assert!(String::from_utf8_lossy(&bad.stderr).contains("outside"));
}

#[test]
fn radial_writes_cell_centred_csv() {
    let out = stdout(&run(
        &[
            "radial",
            "--geometry",
            "cylindrical",
            "--inner",
            "1,0,1",
            "--outer",
            "0.125,0,0.1",
            "--r0",
            "0.5",
            "--rmax",
            "1.5",
            "--t",
            "0.2",
            "--cells",
            "60",
            "--threads",
            "2",
        ],
        None,
    ));
    let (header, rows) = csv(&out);
    assert_eq!(header, "r,rho,u,p");
    let s = RadialProblem::bwp1(60).solve().unwrap();
    assert_eq!(rows.len(), 60);
    for (i, row) in rows.iter().enumerate() {
        assert_eq!(row, &vec![s.r[i], s.rho[i], s.u[i], s.p[i]]);
    }
}

/// A failing call: non-zero exit, nothing on stdout, one line on stderr that
/// names `flag`.
fn assert_one_line_error(args: &[&str], flag: &str) {
    let o = run(args, None);
    assert!(!o.status.success(), "{args:?} succeeded");
    let err = String::from_utf8(o.stderr).unwrap();
    assert_eq!(err.trim_end().lines().count(), 1, "{args:?}: {err}");
    assert!(
        err.starts_with("error: ") && err.contains(flag),
        "{args:?}: {err}"
    );
}

#[test]
fn bad_arguments_give_one_line_naming_the_argument() {
    let r = ["riemann", "--right", "0.125,0,0.1"];
    assert_one_line_error(
        &[&r[..], &["--left", "-1,0,1", "--star"]].concat(),
        "--left",
    );
    assert_one_line_error(&[&r[..], &["--left", "1,0", "--star"]].concat(), "--left");
    assert_one_line_error(&[&r[..], &["--left", "1,x,1", "--star"]].concat(), "--left");
    assert_one_line_error(
        &[&r[..], &["--left", "1,0,1", "--gamma", "1", "--star"]].concat(),
        "--gamma",
    );
    assert_one_line_error(
        &[
            &r[..],
            &["--left", "1,0,1", "--x0", "0.5", "--t", "0", "--x", "0.1"],
        ]
        .concat(),
        "--t",
    );
    assert_one_line_error(
        &[&r[..], &["--left", "1,0,1", "--x0", "0.5", "--t", "0.2"]].concat(),
        "--x",
    );
    assert_one_line_error(
        &[
            &r[..],
            &[
                "--left", "1,0,1", "--x0", "0.5", "--t", "0.2", "--n", "1", "--domain", "0,1",
            ],
        ]
        .concat(),
        "--n",
    );
    assert_one_line_error(
        &[
            &r[..],
            &[
                "--left", "1,0,1", "--x0", "0.5", "--t", "0.2", "--n", "4", "--domain", "1,0",
            ],
        ]
        .concat(),
        "--domain",
    );
    assert_one_line_error(
        &[&r[..], &["--left", "1,0,1", "--star", "--t", "0.2"]].concat(),
        "--t",
    );
    assert_one_line_error(&["riemann", "--left", "1,0,1", "--star"], "--right");
    let radial = [
        "radial",
        "--inner",
        "1,0,1",
        "--outer",
        "0.125,0,0.1",
        "--r0",
        "0.5",
        "--rmax",
        "1.5",
        "--t",
        "0.2",
    ];
    assert_one_line_error(
        &[&radial[..], &["--geometry", "cone", "--cells", "10"]].concat(),
        "--geometry",
    );
    assert_one_line_error(
        &[&radial[..], &["--geometry", "planar", "--cells", "1"]].concat(),
        "--cells",
    );
    assert_one_line_error(
        &[
            &radial[..],
            &["--geometry", "planar", "--cells", "10", "--cfl", "2"],
        ]
        .concat(),
        "--cfl",
    );
    assert_one_line_error(
        &[
            "radial",
            "--inner",
            "1,0,1",
            "--outer",
            "0.125,0,0.1",
            "--r0",
            "0.5",
            "--rmax",
            "0.1",
            "--t",
            "0.2",
        ]
        .iter()
        .chain(&["--geometry", "planar", "--cells", "10"])
        .copied()
        .collect::<Vec<_>>(),
        "--r0",
    );
    assert_one_line_error(&["radial", "--bogus"], "--bogus");
}

#[test]
fn every_subcommand_has_help() {
    for sub in [
        &["--help"][..],
        &["riemann", "--help"],
        &["ringleb", "--help"],
        &["radial", "--help"],
    ] {
        let o = run(sub, None);
        assert!(o.status.success(), "{sub:?}");
        assert!(
            String::from_utf8_lossy(&o.stdout).contains("Usage"),
            "{sub:?}"
        );
    }
}
