//! `study work-precision` (issue 14): every scheme the harness offers has a
//! series (figure, tables, case plan), the "cheapest configuration that reaches
//! ε" picks are right, AV-SPH's cost counter counts its pair work the way
//! SPH-ALE's does, and AV-SPH is absent from Ringleb because it cannot run there.
//! (The timing protocol itself is tested in `test_extremes_quick.rs`.)

use sphmood::harness::run::RunOptions;
use sphmood::harness::{named_scene, run_case};
use sphmood::plot::Panel;
use sphmood::studies::work_precision::{
    Config, Point, case_section, cheapest, configs, figure, measure, plan_cases, slug, targets,
};
use std::collections::BTreeSet;

fn point(cfg: &Config, n: usize, error: Option<f64>, wall_s: f64, cost: u64) -> Point {
    Point {
        case: "sod-t1".into(),
        scheme: cfg.scheme.clone(),
        variant: cfg.variant.clone(),
        degree: cfg.degree,
        cascade: cfg
            .cascade
            .iter()
            .map(|c| c.to_string())
            .collect::<Vec<_>>()
            .join("-"),
        n,
        error,
        wall_s,
        wall_min: wall_s,
        wall_max: wall_s,
        warmup_s: wall_s,
        cost,
        steps: 10,
        passes: 1.0,
        load: None,
    }
}

fn has(cs: &[Config], scheme: &str, variant: &str, degree: usize, cascade: &[usize]) -> bool {
    cs.iter().any(|c| {
        c.scheme == scheme && c.variant == variant && c.degree == degree && c.cascade == cascade
    })
}

/// The series of both cases: every degree with the paper's chain (both cascades
/// from degree 2), the robust and smooth chains at degrees 1–3, AV-SPH (two
/// forms) on Sod T1 only; labels, slugs and planned case ids are unique, and the
/// paper chain keeps the case ids of the study's first version.
#[test]
fn every_scheme_has_a_series() {
    for case in ["sod-t1", "ringleb"] {
        let cs = configs(case);
        assert!(has(&cs, "sph-ale", "paper", 0, &[0]), "{case}: base");
        assert!(has(&cs, "sph-ale", "paper", 1, &[1, 0]), "{case}");
        for d in 2..=3usize {
            let full: Vec<usize> = (0..=d).rev().collect();
            assert!(has(&cs, "sph-ale", "paper", d, &full), "{case} d{d}");
            assert!(has(&cs, "sph-ale", "paper", d, &[d, 0]), "{case} d{d}");
        }
        for chain in ["robust", "smooth"] {
            for d in 1..=3usize {
                let full: Vec<usize> = (0..=d).rev().collect();
                assert!(has(&cs, "sph-ale", chain, d, &full), "{case} {chain} d{d}");
            }
        }
        let av = cs.iter().filter(|c| c.is_av_sph()).count();
        assert_eq!(av, if case == "ringleb" { 0 } else { 2 }, "{case}: AV-SPH");
        if case == "sod-t1" {
            assert!(has(&cs, "av-sph", "default", 0, &[]));
            assert!(has(&cs, "av-sph", "no-viscous-dt", 0, &[]));
        }
        let labels: BTreeSet<String> = cs.iter().map(|c| c.label()).collect();
        assert_eq!(labels.len(), cs.len(), "{case}: labels unique");
        let slugs: BTreeSet<String> = cs.iter().map(|c| c.slug()).collect();
        assert_eq!(slugs.len(), cs.len(), "{case}: slugs unique");
    }
    let plan = plan_cases();
    assert_eq!(plan.len(), 14 * 5 + 12 * 4, "configurations × sizes");
    let ids: BTreeSet<String> = plan.iter().map(|(c, n, cfg)| slug(c, cfg, *n)).collect();
    assert_eq!(ids.len(), plan.len(), "case ids unique");
    assert!(ids.contains("sod-t1-d3-c3210-n50") && ids.contains("ringleb-d2-c20-n64"));
    assert!(ids.contains("sod-t1-avsph-n800") && ids.contains("sod-t1-robust-d3-c3210-n400"));
    // Every configuration's settings make a valid scene.
    for cfg in configs("sod-t1") {
        let s = named_scene("sod-t1", &cfg.sets(50)).unwrap();
        let v = serde_json::to_value(&s).unwrap();
        let sch = &v["scheme"];
        let name = sch["name"].as_str().unwrap_or("sph-ale");
        assert_eq!(name, cfg.scheme, "{}", cfg.label());
        if !cfg.is_av_sph() {
            assert_eq!(sch["degree"].as_u64(), Some(cfg.degree as u64));
            let chain = sch["detectors"].to_string();
            assert_eq!(
                sch["preset"].as_str() == Some("robust"),
                cfg.variant == "robust"
            );
            assert_eq!(chain.contains("smooth"), cfg.variant == "smooth", "{chain}");
        }
    }
}

/// AV-SPH refuses Ringleb (fixed particles, steady): the reason the study has no
/// AV-SPH series there.
#[test]
fn av_sph_cannot_run_ringleb() {
    let sets = vec![
        "particles.n=8".to_string(),
        "scheme.name=\"av-sph\"".to_string(),
    ];
    let scene = named_scene("ringleb", &sets).unwrap();
    let err = run_case(&scene, &RunOptions::default()).unwrap_err();
    assert!(err.contains("motion") || err.contains("steady"), "{err}");
}

/// The figure has one series per configuration on both panels (plus the Pareto
/// front on the cost panel), and the report names every series in its table.
#[test]
fn figure_and_report_name_every_series() {
    let cs = configs("sod-t1");
    let pts: Vec<Point> = cs
        .iter()
        .enumerate()
        .flat_map(|(k, c)| {
            [50, 100].map(|n| {
                point(
                    c,
                    n,
                    Some(0.05 / (n as f64) * (1.0 + k as f64 * 0.01)),
                    0.001 * n as f64,
                    (1000 * n + k) as u64,
                )
            })
        })
        .collect();
    let refs: Vec<&Point> = pts.iter().collect();
    let fig = figure("sod-t1", "Sod", &refs);
    let want: Vec<String> = cs.iter().map(|c| c.label()).collect();
    for (k, panel) in fig.panels.iter().enumerate() {
        let Panel::Xy { series, .. } = panel else {
            panic!("x-y panels")
        };
        let got: Vec<String> = series.iter().map(|s| s.label.clone()).collect();
        assert_eq!(&got[..want.len()], &want[..], "panel {k}");
        assert_eq!(
            got.len(),
            want.len() + k,
            "panel {k}: + Pareto front on cost"
        );
        for s in &series[..want.len()] {
            assert_eq!(s.x.len(), 2, "{}: both sizes", s.label);
        }
    }
    let md = case_section("sod-t1", "Sod", &refs);
    for c in &cs {
        assert!(
            md.contains(&format!("| {} | 50 |", c.label())),
            "{}",
            c.label()
        );
    }
    assert!(md.contains("AV-SPH against SPH-ALE at the same N"));
}

/// The cheapest pick: least cost and least wall time chosen separately, among
/// the points that reach ε only (a cheap point that misses ε and a failed run
/// never count), overall and per scheme; the report's table and sentences say
/// the same.
#[test]
fn cheapest_configuration_picks_are_right() {
    let d1 = Config::sph_ale("paper", 1, vec![1, 0]);
    let d3 = Config::sph_ale("robust", 3, vec![3, 2, 1, 0]);
    let av = Config::av_sph("default");
    let a = point(&d1, 100, Some(0.02), 1.0, 100);
    let b = point(&d3, 200, Some(0.009), 2.0, 50);
    let c = point(&d1, 50, Some(0.5), 0.1, 10);
    let d = point(&av, 200, Some(0.008), 0.5, 80);
    let e = point(&d3, 50, None, 0.01, 1);
    let pts = [&a, &b, &c, &d, &e];
    let name = |p: Option<&Point>| p.map(|p| (p.label(), p.n));
    let k = cheapest(&pts, 1e-2);
    assert_eq!(name(k.by_cost), name(Some(&b)));
    assert_eq!(name(k.by_wall), name(Some(&d)));
    assert_eq!(name(k.sph_ale_by_cost), name(Some(&b)));
    assert_eq!(name(k.sph_ale_by_wall), name(Some(&b)));
    assert_eq!(name(k.av_sph_by_cost), name(Some(&d)));
    let k = cheapest(&pts, 2e-2);
    assert_eq!(name(k.by_cost), name(Some(&b)));
    assert_eq!(name(k.sph_ale_by_wall), name(Some(&a)));
    let k = cheapest(&pts, 1.0);
    assert_eq!(
        name(k.by_cost),
        name(Some(&c)),
        "the failed run never counts"
    );
    let k = cheapest(&pts, 1e-3);
    assert!(k.by_cost.is_none() && k.by_wall.is_none() && k.av_sph_by_cost.is_none());
    let md = case_section("sod-t1", "Sod", &pts);
    let row = md
        .lines()
        .find(|l| l.starts_with("| 1e-2 |"))
        .expect("a row for 1e-2");
    assert!(
        row.starts_with(&format!(
            "| 1e-2 | {}, N = 200 | 5.000e1 | AV-SPH, N = 200 | 0.5000 |",
            b.label()
        )),
        "{row}"
    );
    assert!(row.contains("1.60×") && row.contains("0.25×"), "{row}");
    assert!(md.contains(&format!(
        "ε = 1e-2: cheapest by cost is {}, N = 200",
        b.label()
    )));
}

/// Targets: 1-2-5 steps over a short error range, decades over a long one.
#[test]
fn error_targets() {
    assert_eq!(
        targets(&[0.5, 0.1, 0.008]),
        vec![0.5, 0.2, 0.1, 0.05, 0.02, 0.01]
    );
    assert_eq!(
        targets(&[1.4e-3, 2.0e-6, 1.46e-9]),
        vec![1e-3, 1e-4, 1e-5, 1e-6, 1e-7, 1e-8]
    );
    assert!(targets(&[]).is_empty());
}

/// AV-SPH counts its pair work like SPH-ALE: per step and particle, the base
/// scheme makes 6 passes over its pairs (3 stages × geometry + flux) and AV-SPH
/// 7 (3 × geometry + forces, and the summation density), over about as many
/// pairs (its mirror ghosts add a few), so the ratio of their costs per step
/// lies near 7/6 — not near 1/2 (geometry not counted) or 2 (counted twice).
#[test]
fn av_sph_cost_counts_pair_work_like_sph_ale() {
    let av = measure("sod-t1", 50, &Config::av_sph("default"), 1).unwrap();
    let base = measure("sod-t1", 50, &Config::sph_ale("paper", 0, vec![0]), 1).unwrap();
    assert!(av.steps > 0 && base.steps > 0 && av.cost > 0);
    assert!(
        av.error.is_some_and(|e| e > 0.0 && e < 0.05),
        "{:?}",
        av.error
    );
    let per = |p: &Point| p.cost as f64 / p.steps as f64;
    let r = per(&av) / per(&base);
    assert!((1.05..1.5).contains(&r), "cost per step AV-SPH / base: {r}");
}
