//! What the convergence studies share — `ringleb` (paper §4.1, Table 1, Fig. 5),
//! `ringleb --disorder` and `vortex` (docs/studies.md): their common options,
//! the study file (read and checked, errors naming the file and field), the
//! lattices to run, a plan of cases (series × lattice) run on the sweep driver
//! ([`crate::harness::sweep::drive_store`]), the observed orders of a series —
//! pairwise by eq. 18 and least squares with a 95 % interval
//! ([`crate::harness::analysis::lsq_order`], SCHEME.md §7) — and the report's
//! pieces: the command that made it, the order cells, the figure's series and
//! slope guides, and the closing cost and provenance lines.

use super::{StoredCase, named_scene};
use crate::harness::analysis::{LsqOrder, lsq_order, observed_order};
use crate::harness::provenance::{Provenance, shell_quote};
use crate::harness::sweep::{Planned, Stored, SweepArgs, drive_store};
use crate::plot::{Axes, Marker, Panel, Series, SlopeGuide, Style};
use crate::solver::time::SteadyInfo;
use serde::de::DeserializeOwned;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// Names of the degrees 0–3 in tables and legends.
pub const NAMES: [&str; 4] = ["base", "linear", "quadratic", "cubic"];

/// The options every convergence study has.
#[derive(clap::Args, Debug, Clone)]
pub struct CommonArgs {
    /// Check the gate(s) of the study file; exit 1 on a failure.
    #[arg(long)]
    pub gate: bool,
    /// Only the study file's quick lattices (the three coarsest).
    #[arg(long)]
    pub quick: bool,
    /// Recompute the cases this process runs instead of reusing stored ones
    /// (their store entries are replaced; other entries are kept).
    #[arg(long)]
    pub fresh: bool,
    /// Study file (default: the study's own, studies/ringleb.json or studies/vortex.json).
    #[arg(long)]
    pub study: Option<PathBuf>,
    /// Output directory (default reports/NAME, or reports/NAME-quick with --quick;
    /// NAME: ringleb, ringleb-disorder or vortex).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Only these lattices (particles per axis), e.g. --resolutions 32,48,64;
    /// default: the study file's.
    #[arg(long, value_delimiter = ',')]
    pub resolutions: Option<Vec<usize>>,
    /// Extra scene overrides applied to every case, e.g. --set scheme.mls_radius=1.5.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub sets: Vec<String>,
    /// Cases as units of work: list, one case, a share, report only, Slurm, jobs, store.
    #[command(flatten)]
    pub sweep: SweepArgs,
    /// An external solver as a series of its own (docs/external.md): `ringleb`
    /// and `vortex` take it (not with --gate); the report goes to
    /// target/external/NAME-SOLVER/ unless --out is given.
    #[command(flatten)]
    pub external: crate::harness::external::ExternalArgs,
}

impl CommonArgs {
    /// The study file: `--study`, else `studies/<name>.json` of the workspace.
    pub fn study_path(&self, name: &str) -> PathBuf {
        self.study.clone().unwrap_or_else(|| {
            Path::new(env!("CARGO_MANIFEST_DIR"))
                .join("studies")
                .join(format!("{name}.json"))
        })
    }

    /// The external solver of `--external`, checked; refused with `--gate`,
    /// which checks the built-in series of the study file.
    pub fn external_solver(
        &self,
    ) -> Result<Option<std::sync::Arc<crate::harness::external::External>>, String> {
        let ext = self.external.solver()?;
        if ext.is_some() && self.gate {
            return Err(
                "--gate: the gate checks the built-in series of the study file; it is not run with --external"
                    .into(),
            );
        }
        Ok(ext)
    }

    /// The output directory: `--out`, else `target/external/<name>-<solver>/`
    /// with an external solver `ext`, else `reports/<name>` (`<name>-quick`
    /// with `--quick`).
    pub fn out_dir(&self, name: &str, ext: Option<&crate::harness::external::External>) -> PathBuf {
        if let (None, Some(x)) = (&self.out, ext) {
            return crate::harness::external::default_out(name, x);
        }
        self.out.clone().unwrap_or_else(|| {
            super::reports_dir().join(if self.quick {
                format!("{name}-quick")
            } else {
                name.to_string()
            })
        })
    }

    /// The lattices to run: `--resolutions` (checked), else `quick` with
    /// `--quick`, else `default`.
    pub fn lattices(&self, quick: &[usize], default: &[usize]) -> Result<Vec<usize>, String> {
        match &self.resolutions {
            Some(r) if r.len() >= 2 && r.iter().all(|&n| n >= 4) => Ok(r.clone()),
            Some(r) => Err(format!(
                "--resolutions: needs >= 2 lattices of >= 4 per axis, got {r:?}"
            )),
            None if self.quick => Ok(quick.to_vec()),
            None => Ok(default.to_vec()),
        }
    }

    /// Refuses a `--set` of a field the study sweeps (`swept`: dotted keys).
    pub fn check_sets(&self, swept: &[&str]) -> Result<(), String> {
        for s in &self.sets {
            let key = s.split('=').next().unwrap_or("");
            if swept.contains(&key) {
                return Err(format!(
                    "--set {s}: `{key}` is what the study sweeps; change it in the study file instead"
                ));
            }
        }
        Ok(())
    }
}

/// Reads a study file (JSON, unknown fields refused); errors name the file and
/// the field.
pub fn read_study_file<T: DeserializeOwned>(path: &Path) -> Result<T, String> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let mut de = serde_json::Deserializer::from_str(&text);
    serde_path_to_error::deserialize(&mut de)
        .map_err(|e| format!("{}: field `{}`: {}", path.display(), e.path(), e.inner()))
}

/// The checks of a study file's fields, each error naming the file and field.
pub struct FieldChecks<'a>(pub &'a Path);

impl FieldChecks<'_> {
    /// `<file>: field `<field>`: <why>`.
    pub fn error(&self, field: &str, why: String) -> String {
        format!("{}: field `{field}`: {why}", self.0.display())
    }

    /// At least two lattices, each of at least 4 particles per axis.
    pub fn lattices(&self, field: &str, r: &[usize]) -> Result<(), String> {
        if r.len() < 2 || r.iter().any(|&n| n < 4) {
            return Err(self.error(
                field,
                format!("needs >= 2 lattices of >= 4 per axis, got {r:?}"),
            ));
        }
        Ok(())
    }

    /// At least one degree, each in 0..=3.
    pub fn degrees(&self, field: &str, d: &[usize]) -> Result<(), String> {
        if d.is_empty() || d.iter().any(|&x| x > 3) {
            return Err(self.error(field, format!("degrees must be in 0..=3, got {d:?}")));
        }
        Ok(())
    }

    /// An upper bound on an order: finite and above its lower bound `min`
    /// (the field `min_field`).
    pub fn order_max(
        &self,
        field: &str,
        max: f64,
        min_field: &str,
        min: f64,
    ) -> Result<(), String> {
        if !(max.is_finite() && max > min) {
            return Err(self.error(
                field,
                format!("must be a finite number > `{min_field}` ({min}), got {max}"),
            ));
        }
        Ok(())
    }

    /// A finite number.
    pub fn finite(&self, field: &str, v: f64) -> Result<(), String> {
        if !v.is_finite() {
            return Err(self.error(field, format!("must be finite, got {v}")));
        }
        Ok(())
    }
}

/// The cases of a convergence study in plan order, each with its series key
/// and lattice (particles per axis).
pub struct Plan<K> {
    /// The cases, as the sweep driver takes them.
    pub cases: Vec<Planned>,
    /// Series key and lattice of each case.
    pub at: Vec<(K, usize)>,
}

/// A case of a [`Plan`] at hand after [`Plan::drive`].
pub struct Point<K> {
    /// Series key.
    pub key: K,
    /// Particles per axis.
    pub n_axis: usize,
    /// The stored case.
    pub case: StoredCase,
}

/// What [`Plan::drive`] leaves to the study to report on.
pub struct Ran<K> {
    /// The cases at hand, in plan order (with `--report`, the stored ones only).
    pub points: Vec<Point<K>>,
    /// Ids of the cases reused from another solver hash (`--reuse-code`).
    pub reused: Vec<String>,
    /// Ids of the cases the store does not hold (`--report`).
    pub missing: Vec<String>,
}

impl<K> Default for Plan<K> {
    fn default() -> Self {
        Plan {
            cases: Vec::new(),
            at: Vec::new(),
        }
    }
}

impl<K> Plan<K> {
    /// Adds the case of series `key` on the `n × n` lattice: the scene `scene`
    /// (a name or path) with `particles.n=n`, then `sets`, then `user` (the
    /// `--set` overrides), under the id of `slug` ([`Planned::new`]; the final
    /// particles are not kept).
    pub fn push(
        &mut self,
        key: K,
        n: usize,
        slug: &str,
        scene: &str,
        sets: Vec<String>,
        user: &[String],
    ) -> Result<(), String> {
        let mut all = vec![format!("particles.n={n}")];
        all.extend(sets);
        all.extend(user.iter().cloned());
        let scene = named_scene(scene, &all)?;
        self.cases.push(Planned::new(slug, scene, false, "")?);
        self.at.push((key, n));
        Ok(())
    }

    /// Adds the case of an external program's series `key` on the `n × n`
    /// lattice, as [`Plan::push`] does for a built-in one (the scene with
    /// `particles.n=n` and `user`, no scheme settings: the scheme table is not
    /// the program's); `Ok(false)` when the program cannot be given the scene
    /// ([`Planned::external`]; the reason is pushed to `skipped`). The
    /// built-in cases of the plan are then shown beside it ([`drive_store`]).
    #[allow(clippy::too_many_arguments)]
    pub fn push_external(
        &mut self,
        key: K,
        n: usize,
        slug: &str,
        scene: &str,
        user: &[String],
        ext: &std::sync::Arc<crate::harness::external::External>,
        skipped: &mut Vec<(String, String)>,
    ) -> Result<bool, String> {
        let mut all = vec![format!("particles.n={n}")];
        all.extend(user.iter().cloned());
        let scene = named_scene(scene, &all)?;
        let Some(p) = Planned::external(slug, scene, false, ext, skipped)? else {
            return Ok(false);
        };
        self.cases.push(p);
        self.at.push((key, n));
        Ok(true)
    }

    /// Has the sweep driver do what `args` ask ([`drive_store`] with the store
    /// of `study`); `None` when that was all (listed, ran a case or a share,
    /// wrote Slurm scripts).
    pub fn drive(
        self,
        study: &str,
        args: &SweepArgs,
        fresh: bool,
        reuse: Option<&str>,
    ) -> Result<Option<Ran<K>>, String> {
        let Some(Stored {
            cases,
            reused,
            missing,
        }) = drive_store(study, &self.cases, args, fresh, reuse)?
        else {
            return Ok(None);
        };
        let points = cases
            .into_iter()
            .zip(self.at)
            .filter_map(|(c, (key, n_axis))| c.map(|case| Point { key, n_axis, case }))
            .collect();
        Ok(Some(Ran {
            points,
            reused,
            missing,
        }))
    }
}

/// `f` of a case that finished (`None` for a failed run: its errors do not count).
pub fn measured(case: &StoredCase, f: impl Fn(&StoredCase) -> Option<f64>) -> Option<f64> {
    if case.summary.failure.is_none() {
        f(case)
    } else {
        None
    }
}

/// Eq. 18 along each series in 2D: for each point `(series, N, E)`, in plan
/// order, the observed order against the previous point of the same series
/// that has an error (`None` for the first, or where `E` is unknown).
pub fn pairwise_orders<S: PartialEq>(points: &[(S, usize, Option<f64>)]) -> Vec<Option<f64>> {
    (0..points.len())
        .map(|i| {
            let (s, n2, e2) = &points[i];
            let e2 = (*e2)?;
            let (_, n1, e1) = points[..i]
                .iter()
                .rev()
                .find(|(t, _, e)| t == s && e.is_some())?;
            observed_order((*e1)?, e2, *n1 as f64, *n2 as f64, 2)
        })
        .collect()
}

/// The least-squares order of the points `(N, E)` of a series in 2D
/// ([`lsq_order`] of `ln E` against `ln h`, `h ∝ N^(−1/2)`); `None` with
/// fewer than two points or if any error is unknown (a failed run is not
/// dropped silently).
pub fn series_order(points: &[(usize, Option<f64>)]) -> Option<LsqOrder> {
    let ns: Vec<f64> = points.iter().map(|p| p.0 as f64).collect();
    let es: Vec<f64> = points.iter().map(|p| p.1.unwrap_or(f64::NAN)).collect();
    lsq_order(&ns, &es, 2)
}

/// An order cell: `p [lo, hi]` to `digits` decimals, or with two points (no
/// interval) `p` and `two_points`; `n/a` without a fit.
pub fn lsq_text(o: &Option<LsqOrder>, digits: usize, two_points: &str) -> String {
    match o {
        Some(o) => match o.ci95 {
            Some((lo, hi)) => format!("{:.digits$} [{lo:.digits$}, {hi:.digits$}]", o.order),
            None => format!("{:.digits$} {two_points}", o.order),
        },
        None => "n/a".into(),
    }
}

/// The `--resolutions` / `--quick` part of the command that made a report:
/// nothing when `ran` is `default`, ` --quick` when it is `quick`, else
/// ` --resolutions a,b,…`.
pub fn resolutions_flag(ran: &[usize], default: &[usize], quick: Option<&[usize]>) -> String {
    if ran == default {
        String::new()
    } else if quick.is_some_and(|q| q == ran) {
        " --quick".into()
    } else {
        format!(
            " --resolutions {}",
            ran.iter()
                .map(|n| n.to_string())
                .collect::<Vec<_>>()
                .join(",")
        )
    }
}

/// ` --set KEY=VALUE` for each override, quoted for the shell where needed.
pub fn set_flags(sets: &[String]) -> String {
    sets.iter()
        .map(|s| format!(" --set {}", shell_quote(s)))
        .collect()
}

/// Settings for report text: each in backquotes, comma-separated
/// (`` `a=1`, `b=2` ``).
pub fn code_list(items: &[String]) -> String {
    items
        .iter()
        .map(|s| format!("`{s}`"))
        .collect::<Vec<_>>()
        .join(", ")
}

/// ` --out DIR` when `--out` was given, quoted for the shell where needed.
pub fn out_flag(out: Option<&str>) -> String {
    out.map(|d| format!(" --out {}", shell_quote(d)))
        .unwrap_or_default()
}

/// The line of a report that says which command made it.
pub fn generated_by(study: &str, flags: &str) -> String {
    format!(
        "Generated by `cargo run --release --bin study -- {study}{flags}`. Do not edit: rerun the study.\n\n"
    )
}

/// The line that lists the overrides applied to every case (empty without any).
pub fn overrides_line(sets: &[String]) -> String {
    if sets.is_empty() {
        String::new()
    } else {
        format!("Overrides applied to every case: `{}`\n\n", sets.join(" "))
    }
}

/// The closing lines of a report: the cases' total wall time and the provenance.
pub fn footer(total_wall_s: f64, provenance: &Provenance, solver_hash: &str) -> String {
    let mut m = String::new();
    let _ = writeln!(
        m,
        "Total wall time of the cases: {total_wall_s:.1} s (cases reused from an earlier run keep their original timing).\n"
    );
    let _ = writeln!(
        m,
        "## Provenance\n\n{}- solver hash: {solver_hash}",
        provenance.to_markdown()
    );
    m
}

/// A steady run's final residual, marked `(cap hit)` or `(floor)`; `n/a` for
/// an unsteady run.
pub fn residual_text(steady: Option<SteadyInfo>) -> String {
    steady
        .map(|x| {
            format!(
                "{:.2e}{}",
                x.residual,
                if x.hit_cap {
                    " (cap hit)"
                } else if x.at_floor {
                    " (floor)"
                } else {
                    ""
                }
            )
        })
        .unwrap_or_else(|| "n/a".into())
}

/// A measured error series of a convergence figure: a line with filled
/// circles, or (`filled = false`) with larger empty squares.
pub fn error_series(
    name: impl Into<String>,
    points: (Vec<f64>, Vec<f64>),
    color: usize,
    filled: bool,
) -> Series {
    let marker = if filled {
        Marker::Circle
    } else {
        Marker::Square
    };
    Series::new(name, points.0, points.1, Style::LineMarkers(marker))
        .with_color(color)
        .with_filled(filled)
        .with_size(if filled { 0.8 } else { 1.5 })
}

/// The slope guide of order `p` in `h` (slope `−p/2` in N, N = n² particles)
/// beside series `near`, in `color` (grey: `None`).
pub fn order_guide(p: usize, near: usize, color: Option<usize>) -> SlopeGuide {
    SlopeGuide::new(-(p as f64) / 2.0, format!("order {p}")).near(near, color)
}

/// A log–log panel of errors against N.
pub fn error_panel(
    title: impl Into<String>,
    ylabel: &str,
    series: Vec<Series>,
    guides: Vec<SlopeGuide>,
) -> Panel {
    Panel::Xy {
        axes: Axes::new(title, "N (particles)", ylabel).log_log(),
        series,
        legend: true,
        guides,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pairwise_orders_follow_each_series_and_skip_unknown_errors() {
        // Series a: E ∝ N^-1 (order 2 in h); b restarts; a failed point is skipped.
        let p = [
            ("a", 100, Some(1e-2)),
            ("a", 400, Some(2.5e-3)),
            ("a", 1600, None),
            ("a", 6400, Some(1.5625e-4)),
            ("b", 100, Some(1.0)),
            ("b", 400, Some(0.5)),
        ];
        let o = pairwise_orders(&p);
        assert_eq!(o[0], None);
        assert!((o[1].unwrap() - 2.0).abs() < 1e-12);
        assert_eq!(o[2], None);
        // Against N = 400, two lattices back: still order 2.
        assert!((o[3].unwrap() - 2.0).abs() < 1e-12);
        assert_eq!(o[4], None);
        assert!((o[5].unwrap() - 1.0).abs() < 1e-12);
    }

    #[test]
    fn series_order_refuses_a_failed_point() {
        let good = [
            (100, Some(1e-2)),
            (400, Some(2.5e-3)),
            (1600, Some(6.25e-4)),
        ];
        assert!((series_order(&good).unwrap().order - 2.0).abs() < 1e-12);
        let bad = [(100, Some(1e-2)), (400, None), (1600, Some(6.25e-4))];
        assert!(series_order(&bad).is_none());
        assert!(series_order(&good[..1]).is_none());
    }

    #[test]
    fn report_pieces() {
        assert_eq!(resolutions_flag(&[8, 12], &[8, 12], Some(&[8, 12])), "");
        assert_eq!(
            resolutions_flag(&[8, 12], &[8, 12, 16], Some(&[8, 12])),
            " --quick"
        );
        assert_eq!(
            resolutions_flag(&[8, 12], &[8, 12, 16], None),
            " --resolutions 8,12"
        );
        let o = Some(LsqOrder {
            order: 1.98765,
            intercept: 0.0,
            std_error: None,
            ci95: None,
            points: 2,
            r_squared: None,
        });
        assert_eq!(lsq_text(&o, 2, "(2 points)"), "1.99 (2 points)");
        assert_eq!(lsq_text(&None, 3, ""), "n/a");
        assert_eq!(residual_text(None), "n/a");
    }

    #[test]
    fn study_file_errors_name_the_file_and_field() {
        let c = FieldChecks(Path::new("s.json"));
        assert_eq!(
            c.lattices("resolutions", &[8]).unwrap_err(),
            "s.json: field `resolutions`: needs >= 2 lattices of >= 4 per axis, got [8]"
        );
        assert!(c.lattices("resolutions", &[8, 3]).is_err());
        assert!(c.lattices("resolutions", &[8, 12]).is_ok());
        assert!(c.degrees("degrees", &[]).is_err());
        assert!(c.degrees("degrees", &[0, 4]).is_err());
        assert!(c.finite("gates.x", f64::NAN).is_err());
    }
}
