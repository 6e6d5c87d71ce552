//! Floats read back from the case store (and from the JSON the reports write)
//! are bitwise the floats written, so a reused case's numbers in
//! `results.json` equal a fresh run's. This needs serde_json's
//! `float_roundtrip` feature: its default parser can be 1 ulp off.

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use sphmood::harness::store::{CaseStore, Lookup};
use std::path::PathBuf;

/// A fresh, empty directory under the target directory for one test.
fn temp_dir(name: &str) -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR"))
        .join(format!("float-readback-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

/// Hard cases for a decimal round trip, then many seeded random ones.
fn values() -> Vec<f64> {
    let mut v = vec![
        0.1 + 0.2,
        0.1,
        1.0 / 3.0,
        2.0 / 3.0,
        1e-308,                     // subnormal
        2.225_073_858_507_201e-308, // largest subnormal
        f64::MIN_POSITIVE,          // smallest normal
        5e-324,                     // smallest subnormal
        1.5e-323,
        f64::MAX,
        f64::MIN,
        f64::EPSILON,
        1.0 + f64::EPSILON,
        1.0 - f64::EPSILON / 2.0,
        0.300_000_000_000_000_04, // 17 significant digits
        1.234_567_890_123_456_7e-100,
        9.876_543_210_987_654e200,
        f64::from_bits(8.547e-7f64.to_bits() + 1), // 8.547000000000001e-7
        123_456_789_012_345_680.0,
        9_007_199_254_740_993.0, // 2^53 + 1, rounds to 2^53
        4_503_599_627_370_497.5,
        1e23,
        8.98846567431158e307,
        -0.0,
        0.0,
        -1.0,
        std::f64::consts::PI,
        std::f64::consts::E,
    ];
    let mut rng = ChaCha8Rng::seed_from_u64(17);
    for _ in 0..20_000 {
        // Any finite bit pattern (every exponent, both signs, subnormals).
        let x = f64::from_bits(rng.random::<u64>());
        if x.is_finite() {
            v.push(x);
        }
    }
    for _ in 0..20_000 {
        // Values like the solver's: O(1) and small errors.
        let x: f64 = rng.random();
        v.push(x);
        v.push(x * 1e-9);
        v.push(1.0 + x * 1e-12);
    }
    for i in 1..200 {
        // Next-to-boundary values around powers of ten.
        let p = 10f64.powi(i - 100);
        v.push(f64::from_bits(p.to_bits() + 1));
        v.push(f64::from_bits(p.to_bits() - 1));
    }
    v
}

fn assert_bitwise(written: &[f64], read: &[f64], how: &str) {
    assert_eq!(written.len(), read.len(), "{how}: length");
    let bad: Vec<(f64, f64)> = written
        .iter()
        .zip(read)
        .filter(|(a, b)| a.to_bits() != b.to_bits())
        .map(|(a, b)| (*a, *b))
        .collect();
    assert!(
        bad.is_empty(),
        "{how}: {} of {} values not read back bitwise, e.g. {:?}",
        bad.len(),
        written.len(),
        &bad[..bad.len().min(5)]
    );
}

#[test]
fn case_store_reads_floats_back_bitwise() {
    let dir = temp_dir("store");
    let store = CaseStore::open(&dir).unwrap();
    let written = values();
    store.put("floats", "fp", &written).unwrap();
    match store.lookup::<Vec<f64>>("floats", "fp") {
        Lookup::Hit(read) => assert_bitwise(&written, &read, "CaseStore"),
        other => panic!("expected a hit, got {other:?}"),
    }
    // Inside a structure too (the store goes through a JSON value).
    #[derive(serde::Serialize, serde::Deserialize)]
    struct Row {
        n: usize,
        error: f64,
        fit: Vec<f64>,
    }
    let rows: Vec<Row> = written
        .chunks(3)
        .enumerate()
        .map(|(n, c)| Row {
            n,
            error: c[0],
            fit: c.to_vec(),
        })
        .collect();
    store.put("rows", "fp", &rows).unwrap();
    let read: Vec<Row> = store.get("rows", "fp").expect("stored rows");
    let flat = |rs: &[Row]| -> Vec<f64> {
        rs.iter()
            .flat_map(|r| std::iter::once(r.error).chain(r.fit.iter().copied()))
            .collect()
    };
    assert_bitwise(&flat(&rows), &flat(&read), "CaseStore, structured");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn json_text_reads_floats_back_bitwise() {
    // The reports' results.json is serde_json's pretty text; reading it back as
    // text or as a JSON value gives the same bits.
    let written = values();
    let text = serde_json::to_string_pretty(&written).unwrap();
    let read: Vec<f64> = serde_json::from_str(&text).unwrap();
    assert_bitwise(&written, &read, "from_str");
    let value: serde_json::Value = serde_json::from_str(&text).unwrap();
    let read: Vec<f64> = serde_json::from_value(value).unwrap();
    assert_bitwise(&written, &read, "from_str to Value");
}

#[test]
fn the_check_sees_a_one_ulp_difference() {
    // The comparison is bitwise, not approximate.
    let a = [0.1 + 0.2];
    let b = [f64::from_bits((0.1f64 + 0.2).to_bits() + 1)];
    let r = std::panic::catch_unwind(|| assert_bitwise(&a, &b, "ulp"));
    assert!(r.is_err());
}
