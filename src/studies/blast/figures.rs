//! The blast study's figures (paper Figs. 9–13): per problem and particle set,
//! the cubic run's density map, the cut at y = 0 against the radial reference
//! and every particle against its radius. Presentation only: the values come
//! from the stored cases and the reference solution.

use super::{Case, SETS, find_case};
use crate::harness::radial::particle_columns;
use crate::plot::{Axes, Figure, Marker, Panel, Series, Style, save, save_png};
use sphmood_reference::radial::RadialSolution;
use std::path::{Path, PathBuf};

/// The particle columns of [`particle_columns`]: r, x, y, V, ρ, |v|, p.
type Columns = [Vec<f64>; 7];

/// Writes the three figures of every problem and set whose base and cubic runs
/// both finished; for the others, removes the figures an earlier run left in
/// `out` (a failed run's particles are those of its last accepted step, not
/// t_end: no figure of them against the reference at t_end).
pub(super) fn write(
    out: &Path,
    refs: &[(&'static str, RadialSolution)],
    cases: &[Case],
) -> Result<(), String> {
    for (problem, reference) in refs {
        for set in SETS {
            let stem = |k: &str| out.join(format!("{problem}_{set}_{k}"));
            let (Some(cu), Some(ba)) = (
                find_case(cases, problem, set, "cubic").filter(|c| c.ok()),
                find_case(cases, problem, set, "base").filter(|c| c.ok()),
            ) else {
                remove_stale(&stem)?;
                continue;
            };
            let (Some(cc), Some(bc)) = (particle_columns(&cu.data), particle_columns(&ba.data))
            else {
                continue;
            };
            density_map(problem, set, &cc, &stem("density_map"))?;
            cut(problem, set, reference, &cc, &bc, &stem("cut"))?;
            scatter(problem, set, reference, &cc, &stem("scatter"))?;
        }
    }
    Ok(())
}

/// Removes the figure files of one problem and set, if they exist.
fn remove_stale(stem: &dyn Fn(&str) -> PathBuf) -> Result<(), String> {
    for f in [
        "density_map.png",
        "cut.png",
        "cut.svg",
        "cut.pdf",
        "scatter.png",
    ] {
        let path = stem(f);
        if path.exists() {
            std::fs::remove_file(&path).map_err(|e| format!("{}: {e}", path.display()))?;
        }
    }
    Ok(())
}

/// The reference's ρ (`which` 0), |u| (1) or p (2) on 1 501 radii in [0, rmax]
/// (0 where the reference has no state).
fn reference_line(reference: &RadialSolution, rmax: f64, which: usize) -> (Vec<f64>, Vec<f64>) {
    let n = 1500;
    let xs: Vec<f64> = (0..=n).map(|k| rmax * k as f64 / n as f64).collect();
    let ys = xs
        .iter()
        .map(|&r| {
            reference
                .state_at(r)
                .map(|s| match which {
                    0 => s.rho,
                    1 => s.u.abs(),
                    _ => s.p,
                })
                .unwrap_or(0.0)
        })
        .collect();
    (xs, ys)
}

/// The density map: the cubic run's density coloured at every particle
/// (the paper's density maps, §4.3).
fn density_map(problem: &str, set: &str, cc: &Columns, stem: &Path) -> Result<(), String> {
    let map = Figure {
        panels: vec![Panel::ColorMap {
            axes: Axes::new(
                format!(
                    "{} density, SPH-MOOD-MLS cubic, {} particles ({set})",
                    problem.to_uppercase(),
                    cc[0].len()
                ),
                "x",
                "y",
            ),
            x: cc[1].clone(),
            y: cc[2].clone(),
            value: cc[4].clone(),
            cell: cc[3].iter().map(|v| v.sqrt()).collect(),
            value_label: "ρ".into(),
            point_size: 1,
        }],
        columns: 1,
        panel_width: 900,
        panel_height: 800,
        title: None,
    };
    save_png(&map, stem).map_err(|e| e.to_string())?;
    Ok(())
}

/// Paper Figs. 10 and 12: density and pressure of the particles within
/// 0.75 mean spacings of y = 0, base and cubic, against the reference mirrored
/// to negative x.
fn cut(
    problem: &str,
    set: &str,
    reference: &RadialSolution,
    cc: &Columns,
    bc: &Columns,
    stem: &Path,
) -> Result<(), String> {
    let width = (cc[3].iter().sum::<f64>() / cc[3].len() as f64).sqrt();
    let band = |c: &Columns, v: usize| -> (Vec<f64>, Vec<f64>) {
        let mut pts: Vec<(f64, f64)> = (0..c[0].len())
            .filter(|&k| c[2][k].abs() < 0.75 * width)
            .map(|k| (c[1][k], c[v][k]))
            .collect();
        pts.sort_by(|a, b| a.0.total_cmp(&b.0));
        pts.into_iter().unzip()
    };
    let mut panels = Vec::new();
    for (v, name, w) in [(4, "density ρ", 0), (6, "pressure p", 2)] {
        let (rx, ry) = reference_line(reference, 1.5, w);
        let mut xs: Vec<f64> = rx.iter().rev().map(|r| -r).collect();
        xs.extend(rx.iter().skip(1));
        let mut ys: Vec<f64> = ry.iter().rev().cloned().collect();
        ys.extend(ry.iter().skip(1));
        let (cx, cy) = band(cc, v);
        let (bx, by) = band(bc, v);
        panels.push(Panel::Xy {
            axes: Axes::new(format!("{name} on the cut y = 0"), "x", name),
            series: vec![
                Series::new("reference (radial FV)", xs, ys, Style::Line).with_color(2),
                // Empty squares first and larger, filled circles on top.
                Series::new("base", bx, by, Style::Markers(Marker::Square))
                    .with_color(1)
                    .with_filled(false)
                    .with_size(1.35),
                Series::new("SPH-MOOD-MLS cubic", cx, cy, Style::Markers(Marker::Circle))
                    .with_color(0)
                    .with_size(0.75),
            ],
            legend: true,
            guides: vec![],
        });
    }
    let mut fig = Figure::new(panels, 2);
    fig.title = Some(format!(
        "{} ({set} particles): cut at y = 0 (paper Fig. {})",
        problem.to_uppercase(),
        if problem == "bwp1" { 10 } else { 12 }
    ));
    save(&fig, stem).map_err(|e| e.to_string())?;
    Ok(())
}

/// Paper Figs. 11 and 13: ρ, |v| and p of every particle of the cubic run
/// against its radius, with the reference.
fn scatter(
    problem: &str,
    set: &str,
    reference: &RadialSolution,
    cc: &Columns,
    stem: &Path,
) -> Result<(), String> {
    let mut panels = Vec::new();
    for (v, name, w) in [(4, "density ρ", 0), (5, "|v|", 1), (6, "pressure p", 2)] {
        let (rx, ry) = reference_line(reference, 1.5, w);
        let marker = if set == "polar" {
            Marker::Cross
        } else {
            Marker::Dot
        };
        panels.push(Panel::Xy {
            axes: Axes::new(format!("{name} against radius"), "r", name),
            series: vec![
                Series::new(
                    "SPH-MOOD-MLS cubic, every particle",
                    cc[0].clone(),
                    cc[v].clone(),
                    Style::Markers(marker),
                )
                .with_color(0),
                Series::new("reference", rx, ry, Style::Line).with_color(2),
            ],
            legend: true,
            guides: vec![],
        });
    }
    let mut fig = Figure::new(panels, 3);
    fig.title = Some(format!(
        "{} ({set} particles): every particle against its radius (paper Fig. {})",
        problem.to_uppercase(),
        if problem == "bwp1" { 11 } else { 13 }
    ));
    save_png(&fig, stem).map_err(|e| e.to_string())?;
    Ok(())
}
