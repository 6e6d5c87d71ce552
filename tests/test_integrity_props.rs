//! Property-based tests of the scene loader and `--set` (issue 28 item 4):
//! thousands of scenes mutated from the shipped ones (a value replaced by an
//! arbitrary one, a field removed, an unknown or misplaced field added; one to
//! three at a time) and thousands of random `--set` overrides, read by
//! `Scene::from_value` and `Scene::load`. Properties: no panic, ever; every
//! refusal names the field (`field \`…\`` or the `--set` key). The counts tried
//! are printed (`--nocapture`). About a second in release.

use proptest::prelude::*;
use proptest::test_runner::{Config, TestCaseError, TestRunner};
use serde_json::{Value, json};
use sphmood::scene::{Scene, scenes_dir};
use std::path::PathBuf;
use std::sync::atomic::{AtomicUsize, Ordering};

/// Scenes tried in each property.
const CASES: u32 = 3000;

fn scene_files() -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(scenes_dir())
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "json"))
        .collect();
    v.sort();
    assert!(v.len() >= 5, "{v:?}");
    v
}

fn docs() -> Vec<Value> {
    scene_files()
        .iter()
        .map(|p| serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap())
        .collect()
}

#[derive(Clone, Debug)]
enum Seg {
    Key(String),
    Index(usize),
}

/// Every path in `v` (the root included).
fn paths(v: &Value, here: &mut Vec<Seg>, out: &mut Vec<Vec<Seg>>) {
    out.push(here.clone());
    match v {
        Value::Object(m) => {
            for (k, x) in m {
                here.push(Seg::Key(k.clone()));
                paths(x, here, out);
                here.pop();
            }
        }
        Value::Array(a) => {
            for (i, x) in a.iter().enumerate() {
                here.push(Seg::Index(i));
                paths(x, here, out);
                here.pop();
            }
        }
        _ => {}
    }
}

fn at<'a>(v: &'a mut Value, p: &[Seg]) -> &'a mut Value {
    p.iter().fold(v, |v, s| match s {
        Seg::Key(k) => &mut v[k.as_str()],
        Seg::Index(i) => &mut v[*i],
    })
}

/// Keys and strings of the shipped scenes: mutations then reach deep fields.
fn pools() -> (Vec<String>, Vec<String>) {
    fn walk(v: &Value, keys: &mut Vec<String>, strs: &mut Vec<String>) {
        match v {
            Value::Object(m) => {
                for (k, x) in m {
                    keys.push(k.clone());
                    walk(x, keys, strs);
                }
            }
            Value::Array(a) => a.iter().for_each(|x| walk(x, keys, strs)),
            Value::String(s) => strs.push(s.clone()),
            _ => {}
        }
    }
    let (mut k, mut s) = (Vec::new(), Vec::new());
    for d in docs() {
        walk(&d, &mut k, &mut s);
    }
    for x in [
        "", "x", "polar", "random", "bounded", "robust", "paper", "av-sph", "∞",
    ] {
        s.push(x.into());
    }
    k.sort();
    k.dedup();
    s.sort();
    s.dedup();
    (k, s)
}

fn leaf(strs: Vec<String>) -> impl Strategy<Value = Value> + Clone {
    prop_oneof![
        Just(Value::Null),
        any::<bool>().prop_map(Value::from),
        (-3i64..12).prop_map(Value::from),
        any::<i64>().prop_map(Value::from),
        any::<u64>().prop_map(Value::from),
        any::<f64>().prop_map(|x| json!(x)),
        prop::sample::select(vec![
            0.0,
            -0.0,
            1.0,
            -1.0,
            0.5,
            1.4,
            2.0,
            1e-300,
            1e300,
            f64::MAX,
            f64::MIN_POSITIVE,
            4294967296.0,
        ])
        .prop_map(|x| json!(x)),
        prop::sample::select(strs).prop_map(Value::from),
    ]
}

fn value(strs: Vec<String>, keys: Vec<String>) -> impl Strategy<Value = Value> {
    let l = leaf(strs);
    prop_oneof![
        4 => l.clone(),
        2 => prop::collection::vec(l.clone(), 0..5).prop_map(Value::from),
        2 => prop::collection::vec(-2.0f64..2.0, 0..5).prop_map(|v| json!(v)),
        1 => prop::collection::vec((prop::sample::select(keys), l), 0..4)
            .prop_map(|kv| Value::Object(kv.into_iter().collect())),
    ]
}

/// One mutation: (path selector, kind, value, key).
type Mutation = (usize, u8, Value, String);

fn mutate(doc: &mut Value, (sel, kind, v, key): &Mutation) {
    let mut all = Vec::new();
    paths(doc, &mut Vec::new(), &mut all);
    let p = &all[sel % all.len()];
    match kind % 3 {
        0 => *at(doc, p) = v.clone(),
        1 => {
            if let Some((last, parent)) = p.split_last() {
                match (at(doc, parent), last) {
                    (Value::Object(m), Seg::Key(k)) => {
                        m.remove(k);
                    }
                    (Value::Array(a), Seg::Index(i)) => {
                        a.remove(*i);
                    }
                    _ => {}
                }
            }
        }
        _ => {
            if let Value::Object(m) = at(doc, p) {
                m.insert(key.clone(), v.clone());
            }
        }
    }
}

fn names_a_field(e: &str) -> bool {
    e.contains("field `") || e.contains("--set ")
}

fn runner() -> TestRunner {
    TestRunner::new(Config {
        cases: CASES,
        failure_persistence: None,
        ..Config::default()
    })
}

#[test]
fn mutated_scenes_never_panic_and_refusals_name_the_field() {
    let base = docs();
    let (keys, strs) = pools();
    let mutation = (
        any::<usize>(),
        any::<u8>(),
        value(strs.clone(), keys.clone()),
        prop::sample::select(keys.clone()),
    );
    let strategy = (0..base.len(), prop::collection::vec(mutation, 1..4));
    let (tried, refused) = (AtomicUsize::new(0), AtomicUsize::new(0));
    runner()
        .run(&strategy, |(k, muts)| {
            let mut doc = base[k].clone();
            for m in &muts {
                mutate(&mut doc, m);
            }
            tried.fetch_add(1, Ordering::Relaxed);
            let shown = doc.to_string();
            let r = std::panic::catch_unwind(|| Scene::from_value(doc));
            match r {
                Err(_) => Err(TestCaseError::fail(format!("panic on {shown}"))),
                Ok(Err(e)) => {
                    refused.fetch_add(1, Ordering::Relaxed);
                    if names_a_field(&e) {
                        Ok(())
                    } else {
                        Err(TestCaseError::fail(format!(
                            "refusal names no field: {e}\n  scene: {shown}"
                        )))
                    }
                }
                Ok(Ok(_)) => Ok(()),
            }
        })
        .unwrap();
    let (n, r) = (tried.into_inner(), refused.into_inner());
    eprintln!("mutated scenes: {n} tried, {r} refused (each naming the field), 0 panics");
    assert!(n >= CASES as usize && r > n / 10, "{n} tried, {r} refused");
}

#[test]
fn random_overrides_never_panic_and_refusals_name_the_field() {
    let files = scene_files();
    let (keys, strs) = pools();
    // Real dotted paths of the shipped scenes, random dotted words, odd keys.
    let mut dotted = Vec::new();
    for d in docs() {
        let mut all = Vec::new();
        paths(&d, &mut Vec::new(), &mut all);
        for p in all {
            let s: Vec<String> = p
                .iter()
                .map(|s| match s {
                    Seg::Key(k) => k.clone(),
                    Seg::Index(i) => i.to_string(),
                })
                .collect();
            dotted.push(s.join("."));
        }
    }
    dotted.extend(
        [
            "",
            ".",
            "a..b",
            "scheme.",
            ".scheme",
            "=",
            "scheme.degree.x",
        ]
        .map(String::from),
    );
    dotted.sort();
    dotted.dedup();
    let key = prop_oneof![
        3 => prop::sample::select(dotted),
        1 => prop::collection::vec(prop::sample::select(keys.clone()), 1..4).prop_map(|v| v.join(".")),
    ];
    let text = prop_oneof![
        3 => value(strs, keys).prop_map(|v| v.to_string()),
        1 => prop::sample::select(
            ["", "[1,", "{", "nan", "inf", "1e999", "-", "\"", "a=b", "[[]]", "{\"name\":1}", "null"]
                .map(String::from)
                .to_vec()
        ),
    ];
    let set = prop_oneof![
        9 => (key, text).prop_map(|(k, v)| format!("{k}={v}")),
        1 => Just("no-equals-sign".to_string()),
    ];
    let strategy = (0..files.len(), prop::collection::vec(set, 1..4));
    let (tried, refused) = (AtomicUsize::new(0), AtomicUsize::new(0));
    runner()
        .run(&strategy, |(k, sets)| {
            tried.fetch_add(1, Ordering::Relaxed);
            let path = files[k].clone();
            let shown = format!("{} {sets:?}", path.display());
            match std::panic::catch_unwind(|| Scene::load(&path, &sets)) {
                Err(_) => Err(TestCaseError::fail(format!("panic on {shown}"))),
                Ok(Err(e)) => {
                    refused.fetch_add(1, Ordering::Relaxed);
                    if names_a_field(&e) {
                        Ok(())
                    } else {
                        Err(TestCaseError::fail(format!(
                            "refusal names no field: {e}\n  overrides: {shown}"
                        )))
                    }
                }
                Ok(Ok(_)) => Ok(()),
            }
        })
        .unwrap();
    let (n, r) = (tried.into_inner(), refused.into_inner());
    eprintln!("--set overrides: {n} tried, {r} refused (each naming the field), 0 panics");
    assert!(n >= CASES as usize && r > n / 10, "{n} tried, {r} refused");
}
