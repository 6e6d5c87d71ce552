//! The section of `results.json` every study writes for `study compare`, and
//! the comparison itself (docs/studies.md, "Comparing reports and the
//! regression gate").
//!
//! Every study's `results.json` carries, beside whatever else the study
//! writes, one top-level field [`SECTION`] (`"compare"`) of type
//! [`Comparable`]:
//!
//! ```json
//! "compare": {
//!   "study": "ringleb",
//!   "cases": [
//!     { "id": "ringleb-d1-n32", "errors": { "entropy_l2": 1.2e-4, "rho_l1": null }, "wall_s": 0.8 }
//!   ]
//! }
//! ```
//!
//! `id` is the case's name in the study (stable across runs, never a path),
//! `errors` maps each error measure to its value (`null`: not measured, e.g.
//! a failed run), `wall_s` is the case's wall time. `study compare A B`
//! matches the cases of two report directories by id, gates the errors
//! (relative tolerance) and only reports the wall times.
//!
//! A study writes it with [`write_results_json`]; [`CaseResult::from_stored`]
//! builds a case's entry from a stored case (every norm of every measured
//! variable), [`CaseResult::new`] from measures of the study's own.
//! Presentation only: nothing here changes a number of a case.

use crate::harness::StoredCase;
use crate::harness::analysis::fmt_sci;
use crate::plot::{Axes, Figure, Marker, Panel, Series, Style, save};
use serde::{Deserialize, Serialize};
use std::collections::{BTreeMap, BTreeSet};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// The name of the common field of `results.json`.
pub const SECTION: &str = "compare";

/// The default relative tolerance of `study compare`.
pub const DEFAULT_TOLERANCE: f64 = 1e-9;

/// The common section of a study's `results.json` (field [`SECTION`]).
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Comparable {
    /// The study that wrote it (`ringleb`, `vortex`, `sod`, …): reports of
    /// different studies are not compared.
    pub study: String,
    /// Every case of the report, in report order.
    pub cases: Vec<CaseResult>,
}

/// One case of [`Comparable`].
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct CaseResult {
    /// The case's name in the study (its store id without the hash), stable
    /// across runs and machines.
    pub id: String,
    /// Error measures by name; `None` (`null`) when not measured (a failed
    /// run, a non-finite value).
    pub errors: BTreeMap<String, Option<f64>>,
    /// Wall time of the case, seconds (reported by `study compare`, never gated).
    pub wall_s: f64,
}

impl CaseResult {
    /// A case with the study's own measures; non-finite values become `None`.
    pub fn new(
        id: impl Into<String>,
        errors: impl IntoIterator<Item = (String, Option<f64>)>,
        wall_s: f64,
    ) -> CaseResult {
        CaseResult {
            id: id.into(),
            errors: errors
                .into_iter()
                .map(|(k, v)| (k, v.filter(|x| x.is_finite())))
                .collect(),
            wall_s,
        }
    }

    /// A case from a stored case: every norm of every measured variable,
    /// named `<variable>_<l1|l2|linf>` (`rho_l2`, `entropy_l2`, …); all
    /// `None` when the run failed (its errors do not count).
    pub fn from_stored(id: impl Into<String>, case: &StoredCase) -> CaseResult {
        let ok = case.summary.failure.is_none();
        let errors = case.errors.iter().flat_map(|(var, n)| {
            [("l1", n.l1), ("l2", n.l2), ("linf", n.linf)]
                .map(|(norm, v)| (format!("{var}_{norm}"), Some(v).filter(|_| ok)))
        });
        CaseResult::new(id, errors, case.summary.wall_s)
    }
}

/// A study's results with the common section beside its own fields.
#[derive(Serialize)]
struct WithSection<'a, T: Serialize> {
    #[serde(flatten)]
    results: &'a T,
    compare: &'a Comparable,
}

/// Writes `out/results.json`: `results` (a struct or map serialising to a JSON
/// object) with the field `compare` added, pretty-printed.
pub fn write_results_json<T: Serialize>(
    out: &Path,
    results: &T,
    section: &Comparable,
) -> Result<(), String> {
    let js = serde_json::to_string_pretty(&WithSection {
        results,
        compare: section,
    })
    .map_err(|e| format!("results.json: {e}"))?;
    let path = out.join("results.json");
    std::fs::write(&path, js + "\n").map_err(|e| format!("{}: {e}", path.display()))
}

/// Reads the common section of `dir/results.json`; the error names the file
/// and the field.
pub fn read_section(dir: &Path) -> Result<Comparable, String> {
    if !dir.is_dir() {
        return Err(format!("{}: not a report directory", dir.display()));
    }
    let path = dir.join("results.json");
    let text = std::fs::read_to_string(&path).map_err(|e| format!("{}: {e}", path.display()))?;
    let v: serde_json::Value =
        serde_json::from_str(&text).map_err(|e| format!("{}: not JSON: {e}", path.display()))?;
    let Some(section) = v.get(SECTION) else {
        return Err(format!(
            "{}: no field `{SECTION}` (a report written before `study compare`: rerun the study)",
            path.display()
        ));
    };
    let c: Comparable = serde_json::from_value(section.clone())
        .map_err(|e| format!("{}: field `{SECTION}`: {e}", path.display()))?;
    let mut seen = BTreeSet::new();
    for case in &c.cases {
        if !seen.insert(&case.id) {
            return Err(format!(
                "{}: field `{SECTION}.cases`: case id `{}` appears twice",
                path.display(),
                case.id
            ));
        }
    }
    Ok(c)
}

/// Whether two values of one error measure agree within the relative
/// tolerance `tol`: `|a − b| ≤ tol · max(|a|, |b|)`; `None` agrees with
/// `None` only.
pub fn agrees(a: Option<f64>, b: Option<f64>, tol: f64) -> bool {
    match (a, b) {
        (None, None) => true,
        (Some(a), Some(b)) => (a - b).abs() <= tol * a.abs().max(b.abs()),
        _ => false,
    }
}

/// The relative difference `|a − b| / max(|a|, |b|)` (0 when both are 0).
fn relative(a: f64, b: f64) -> f64 {
    let m = a.abs().max(b.abs());
    if m == 0.0 { 0.0 } else { (a - b).abs() / m }
}

/// One measure of a matched case.
#[derive(Clone, Debug, PartialEq)]
pub struct MeasureRow {
    /// The measure's name.
    pub name: String,
    /// Its value in A (`None`: null or absent).
    pub a: Option<f64>,
    /// Its value in B.
    pub b: Option<f64>,
    /// Whether they agree within the tolerance.
    pub agrees: bool,
}

/// A case present in both reports.
#[derive(Clone, Debug, PartialEq)]
pub struct Matched {
    /// Case id.
    pub id: String,
    /// Every measure of either report, by name.
    pub measures: Vec<MeasureRow>,
    /// Wall time in A and in B, seconds.
    pub wall_s: (f64, f64),
}

impl Matched {
    /// Whether every measure agrees.
    pub fn agrees(&self) -> bool {
        self.measures.iter().all(|m| m.agrees)
    }
}

/// The comparison of two reports.
#[derive(Clone, Debug, PartialEq)]
pub struct Outcome {
    /// The study.
    pub study: String,
    /// The relative tolerance.
    pub tolerance: f64,
    /// The cases of both, in A's order.
    pub matched: Vec<Matched>,
    /// Ids in A only.
    pub only_a: Vec<String>,
    /// Ids in B only.
    pub only_b: Vec<String>,
}

impl Outcome {
    /// The matched cases with a measure that differs.
    pub fn differing(&self) -> Vec<&Matched> {
        self.matched.iter().filter(|m| !m.agrees()).collect()
    }

    /// No differing case and no case missing from either side.
    pub fn passes(&self) -> bool {
        self.differing().is_empty() && self.only_a.is_empty() && self.only_b.is_empty()
    }
}

/// Matches the cases of `a` and `b` by id and compares their errors; an
/// error when the reports are of different studies.
pub fn compare(a: &Comparable, b: &Comparable, tolerance: f64) -> Result<Outcome, String> {
    if a.study != b.study {
        return Err(format!(
            "different studies: A is `{}`, B is `{}`",
            a.study, b.study
        ));
    }
    let in_b: BTreeMap<&str, &CaseResult> = b.cases.iter().map(|c| (c.id.as_str(), c)).collect();
    let in_a: BTreeSet<&str> = a.cases.iter().map(|c| c.id.as_str()).collect();
    let mut matched = Vec::new();
    let mut only_a = Vec::new();
    for ca in &a.cases {
        let Some(cb) = in_b.get(ca.id.as_str()) else {
            only_a.push(ca.id.clone());
            continue;
        };
        let names: BTreeSet<&String> = ca.errors.keys().chain(cb.errors.keys()).collect();
        let measures = names
            .into_iter()
            .map(|n| {
                let va = ca.errors.get(n).copied().flatten();
                let vb = cb.errors.get(n).copied().flatten();
                MeasureRow {
                    name: n.clone(),
                    a: va,
                    b: vb,
                    agrees: agrees(va, vb, tolerance),
                }
            })
            .collect();
        matched.push(Matched {
            id: ca.id.clone(),
            measures,
            wall_s: (ca.wall_s, cb.wall_s),
        });
    }
    let only_b = b
        .cases
        .iter()
        .filter(|c| !in_a.contains(c.id.as_str()))
        .map(|c| c.id.clone())
        .collect();
    Ok(Outcome {
        study: a.study.clone(),
        tolerance,
        matched,
        only_a,
        only_b,
    })
}

/// Command-line options of `study compare`.
#[derive(clap::Args, Debug, Clone)]
pub struct Args {
    /// Report directory A (the reference, e.g. a committed report), with results.json.
    pub a: PathBuf,
    /// Report directory B (e.g. a fresh run), with results.json.
    pub b: PathBuf,
    /// Relative tolerance on every error: |A − B| <= R · max(|A|, |B|).
    #[arg(long, value_name = "R", default_value_t = DEFAULT_TOLERANCE)]
    pub tolerance: f64,
    /// Output directory of compare.md and the figure (default target/compare/<study>;
    /// never under reports/).
    #[arg(long)]
    pub out: Option<PathBuf>,
}

/// The default output directory: `target/compare/<study>` in the workspace.
pub fn default_out(study: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("target")
        .join("compare")
        .join(study)
}

/// `study compare A B`: `Ok(true)` when every error agrees and no case is
/// missing on either side, `Ok(false)` otherwise (each printed), `Err` on bad
/// input (exit 2).
pub fn run(args: &Args) -> Result<bool, String> {
    if !(args.tolerance.is_finite() && args.tolerance >= 0.0) {
        return Err(format!(
            "--tolerance: must be a finite number >= 0, got {}",
            args.tolerance
        ));
    }
    let a = read_section(&args.a)?;
    let b = read_section(&args.b)?;
    let o = compare(&a, &b, args.tolerance)?;
    let out = args.out.clone().unwrap_or_else(|| default_out(&o.study));
    let abs = std::path::absolute(&out).map_err(|e| format!("--out {}: {e}", out.display()))?;
    if abs.starts_with(crate::harness::reports_dir()) {
        return Err(format!(
            "--out {}: the comparison is not written under reports/ (committed reports)",
            out.display()
        ));
    }
    std::fs::create_dir_all(&out).map_err(|e| format!("{}: {e}", out.display()))?;
    let fig = figure(&o, &out)?;
    let md = markdown(&o, &args.a, &args.b, fig);
    let path = out.join("compare.md");
    std::fs::write(&path, md).map_err(|e| format!("{}: {e}", path.display()))?;
    eprintln!("wrote {}", path.display());
    for m in o.differing() {
        for x in m.measures.iter().filter(|x| !x.agrees) {
            eprintln!(
                "compare: DIFFER {}: {}: A {}, B {}{}",
                m.id,
                x.name,
                value(x.a),
                value(x.b),
                match (x.a, x.b) {
                    (Some(a), Some(b)) => format!(", relative difference {:.3e}", relative(a, b)),
                    _ => String::new(),
                }
            );
        }
    }
    for id in &o.only_a {
        eprintln!("compare: MISSING {id}: in A only ({})", args.a.display());
    }
    for id in &o.only_b {
        eprintln!("compare: MISSING {id}: in B only ({})", args.b.display());
    }
    let n: usize = o.matched.iter().map(|m| m.measures.len()).sum();
    if o.passes() {
        eprintln!(
            "compare: AGREE ({} cases, {n} errors within {:e} relative)",
            o.matched.len(),
            o.tolerance
        );
    } else {
        eprintln!(
            "compare: FAIL ({} of {} cases differ, {} in A only, {} in B only; tolerance {:e})",
            o.differing().len(),
            o.matched.len(),
            o.only_a.len(),
            o.only_b.len(),
            o.tolerance
        );
    }
    Ok(o.passes())
}

/// A value in the table: scientific notation with 6 digits, `null` when absent.
fn value(v: Option<f64>) -> String {
    v.map(|x| fmt_sci(x, 6)).unwrap_or_else(|| "null".into())
}

/// B/A of two values, `n/a` unless both are known and A is not zero.
fn ratio(a: Option<f64>, b: Option<f64>) -> String {
    match (a, b) {
        (Some(a), Some(b)) if a != 0.0 => format!("{:.12}", b / a),
        _ => "n/a".into(),
    }
}

/// The figure: every error of B against the same error of A, log–log, one
/// series per measure, with the diagonal. `None` when no pair of positive
/// errors exists (nothing to draw).
fn figure(o: &Outcome, out: &Path) -> Result<Option<String>, String> {
    let mut by: BTreeMap<&str, (Vec<f64>, Vec<f64>)> = BTreeMap::new();
    for m in &o.matched {
        for x in &m.measures {
            if let (Some(a), Some(b)) = (x.a, x.b) {
                if a > 0.0 && b > 0.0 {
                    let e = by.entry(x.name.as_str()).or_default();
                    e.0.push(a);
                    e.1.push(b);
                }
            }
        }
    }
    let all = by.values().flat_map(|(a, b)| a.iter().chain(b));
    let (lo, hi) = all.fold((f64::INFINITY, 0.0f64), |(l, h), &v| (l.min(v), h.max(v)));
    if by.is_empty() {
        return Ok(None);
    }
    const MARKERS: [Marker; 4] = [
        Marker::Circle,
        Marker::Square,
        Marker::Triangle,
        Marker::Cross,
    ];
    let mut series =
        vec![Series::new("B = A", vec![lo, hi], vec![lo, hi], Style::Dashed).with_color(2)];
    for (i, (name, (a, b))) in by.into_iter().enumerate() {
        series.push(
            Series::new(name, a, b, Style::Markers(MARKERS[(i / 8) % 4]))
                .with_color(i % 8)
                .with_filled(i % 2 == 0),
        );
    }
    let fig = Figure {
        panels: vec![Panel::Xy {
            axes: Axes::new(
                format!("{}: every error of B against A", o.study),
                "error in A",
                "error in B",
            )
            .log_log(),
            series,
            legend: true,
            guides: vec![],
        }],
        columns: 1,
        panel_width: 900,
        panel_height: 720,
        title: None,
    };
    save(&fig, &out.join("compare")).map_err(|e| e.to_string())?;
    Ok(Some("compare.png".into()))
}

/// `compare.md`: the verdict, the cases with their largest difference and
/// wall-time ratio, the missing cases and every error.
fn markdown(o: &Outcome, a: &Path, b: &Path, fig: Option<String>) -> String {
    let mut m = String::new();
    let _ = writeln!(m, "# Comparison of two `{}` reports\n", o.study);
    let _ = writeln!(
        m,
        "Generated by `cargo run --release --bin study -- compare {} {} --tolerance {:e}`.\n",
        a.display(),
        b.display(),
        o.tolerance
    );
    let _ = writeln!(
        m,
        "A: `{}`; B: `{}`. Errors agree when |A − B| ≤ {:e} · max(|A|, |B|) (null agrees with null only); wall times are reported, never gated.\n",
        a.display(),
        b.display(),
        o.tolerance
    );
    let verdict = if o.passes() { "AGREE" } else { "DIFFER" };
    let _ = writeln!(
        m,
        "**{verdict}**: {} cases matched, {} differ; {} in A only, {} in B only.\n",
        o.matched.len(),
        o.differing().len(),
        o.only_a.len(),
        o.only_b.len()
    );
    if let Some(f) = fig {
        let _ = writeln!(
            m,
            "![errors of B against A]({f})\n\n(`compare.svg`, `compare.pdf`: vector versions; positive errors only; dashed: B = A.)\n"
        );
    }
    let _ = writeln!(m, "## Cases\n");
    let _ = writeln!(
        m,
        "| case | errors | differ | largest relative difference | wall A s | wall B s | wall B/A |"
    );
    let _ = writeln!(m, "|---|---|---|---|---|---|---|");
    for c in &o.matched {
        let largest = c
            .measures
            .iter()
            .filter_map(|x| Some((relative(x.a?, x.b?), &x.name)))
            .max_by(|p, q| p.0.total_cmp(&q.0));
        let _ = writeln!(
            m,
            "| {} | {} | {} | {} | {:.3} | {:.3} | {} |",
            c.id,
            c.measures.len(),
            c.measures.iter().filter(|x| !x.agrees).count(),
            match largest {
                Some((0.0, _)) => "0 (identical)".to_string(),
                Some((d, n)) => format!("{d:.3e} ({n})"),
                None => "n/a".into(),
            },
            c.wall_s.0,
            c.wall_s.1,
            if c.wall_s.0 > 0.0 {
                format!("{:.3}", c.wall_s.1 / c.wall_s.0)
            } else {
                "n/a".into()
            }
        );
    }
    for (side, ids) in [("A", &o.only_a), ("B", &o.only_b)] {
        if !ids.is_empty() {
            let _ = writeln!(m, "\n## In {side} only\n");
            for id in ids {
                let _ = writeln!(m, "- {id}");
            }
        }
    }
    let _ = writeln!(m, "\n## Errors\n");
    let _ = writeln!(m, "| case | measure | A | B | B/A | agrees |");
    let _ = writeln!(m, "|---|---|---|---|---|---|");
    for c in &o.matched {
        for x in &c.measures {
            let _ = writeln!(
                m,
                "| {} | {} | {} | {} | {} | {} |",
                c.id,
                x.name,
                value(x.a),
                value(x.b),
                ratio(x.a, x.b),
                if x.agrees { "yes" } else { "**no**" }
            );
        }
    }
    m
}

#[cfg(test)]
mod tests {
    use super::*;

    fn case(id: &str, e: f64) -> CaseResult {
        CaseResult::new(
            id,
            [("rho_l2".to_string(), Some(e)), ("p_l2".into(), None)],
            1.0,
        )
    }

    #[test]
    fn agreement_is_relative_and_null_agrees_only_with_null() {
        assert!(agrees(Some(1.0), Some(1.0 + 1e-10), 1e-9));
        assert!(!agrees(Some(1.0), Some(1.0 + 1e-6), 1e-9));
        assert!(agrees(Some(1e-20), Some(1.0000000001e-20), 1e-9));
        assert!(agrees(Some(0.0), Some(0.0), 0.0));
        assert!(agrees(None, None, 1e-9));
        assert!(!agrees(None, Some(1.0), 1e-9));
        assert!(!agrees(Some(1.0), None, 1e9));
    }

    #[test]
    fn cases_match_by_id_and_missing_ones_are_named() {
        let a = Comparable {
            study: "s".into(),
            cases: vec![case("x", 1.0), case("y", 2.0)],
        };
        let b = Comparable {
            study: "s".into(),
            cases: vec![case("z", 1.0), case("x", 1.0 + 1e-6)],
        };
        let o = compare(&a, &b, 1e-9).unwrap();
        assert_eq!(o.only_a, vec!["y".to_string()]);
        assert_eq!(o.only_b, vec!["z".to_string()]);
        assert_eq!(o.differing().len(), 1);
        assert_eq!(o.differing()[0].id, "x");
        assert!(!o.passes());
        assert!(compare(&a, &a, 0.0).unwrap().passes());
        let c = Comparable {
            study: "t".into(),
            cases: vec![],
        };
        assert!(
            compare(&a, &c, 1e-9)
                .unwrap_err()
                .contains("different studies")
        );
    }

    #[test]
    fn the_section_is_added_beside_the_study_fields() {
        #[derive(Serialize)]
        struct R {
            alpha: u32,
        }
        let dir = std::env::temp_dir().join(format!("sphmood-compare-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let s = Comparable {
            study: "s".into(),
            cases: vec![case("x", 0.1)],
        };
        write_results_json(&dir, &R { alpha: 3 }, &s).unwrap();
        let v: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(dir.join("results.json")).unwrap())
                .unwrap();
        assert_eq!(v["alpha"], 3);
        assert_eq!(read_section(&dir).unwrap(), s);
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
