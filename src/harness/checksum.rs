//! Checksums of stored results (case-store entries; checkpoints carry their
//! own, [`crate::solver::checkpoint`]), so that a result damaged on disk — a
//! flipped bit, a hand edit, a partial copy — is recomputed instead of
//! reported.
//!
//! The hash is XXH3-128 (crate `xxhash-rust`): fast (GB/s, far below the cost
//! of writing the entry), with a fixed, documented definition (stable across
//! versions and machines), pure Rust without dependencies. It detects accidental
//! damage; it is not a signature against deliberate forgery (a cryptographic
//! hash would not help there either without a key).
//!
//! An entry's checksum covers its JSON *value* in a canonical form (compact
//! text of the parsed value, object keys in `serde_json::Value`'s order), not
//! its bytes, so reformatting the file does not count as damage while any
//! changed number, string or key does. Floats are written with their shortest
//! round-trip text and read back exactly (`float_roundtrip`), so the canonical
//! text of the value read equals that of the value written.

/// Field of a case-store entry that holds its checksum.
pub const FIELD: &str = "checksum";

/// Prefix naming the algorithm in a stored checksum.
const ALGORITHM: &str = "xxh3-128:";

/// The checksum of `v`: `xxh3-128:` and 32 lower-case hex digits of XXH3-128
/// of the compact JSON text of `v`.
pub fn of_value(v: &serde_json::Value) -> String {
    let text = serde_json::to_string(v).unwrap_or_default();
    format!(
        "{ALGORITHM}{:032x}",
        xxhash_rust::xxh3::xxh3_128(text.as_bytes())
    )
}

/// Checks the checksum of an entry read from disk and removes it from the
/// entry: `Err` says what is wrong (no checksum — written before checksums
/// were kept — or one that does not match the content).
pub fn verify_and_strip(entry: &mut serde_json::Value) -> Result<(), String> {
    let Some(obj) = entry.as_object_mut() else {
        return Err("not a JSON object".into());
    };
    let stored = match obj.remove(FIELD) {
        Some(serde_json::Value::String(s)) => s,
        Some(_) => return Err(format!("field `{FIELD}` is not a string")),
        None => {
            return Err(format!(
                "no `{FIELD}` (written before entries carried one): counted as damaged"
            ));
        }
    };
    let actual = of_value(entry);
    if stored != actual {
        return Err(format!(
            "damaged: checksum {actual} of the content, {stored} recorded"
        ));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    #[test]
    fn checksum_is_fixed_by_its_definition() {
        // XXH3-128 of the empty input and of "{}", from the reference algorithm.
        assert_eq!(
            xxhash_rust::xxh3::xxh3_128(b""),
            0x99aa_06d3_0147_98d8_6001_c324_468d_497f
        );
        assert_eq!(of_value(&json!({})).len(), ALGORITHM.len() + 32);
        assert_eq!(of_value(&json!({"a": 1})), of_value(&json!({"a": 1})));
        assert_ne!(of_value(&json!({"a": 1})), of_value(&json!({"a": 2})));
    }

    #[test]
    fn a_changed_digit_or_a_missing_sum_is_refused() {
        let mut e = json!({"value": {"l2": 1.118884e-3, "n": [1, 2]}});
        let sum = of_value(&e);
        e[FIELD] = json!(sum);
        // Reformatted text of the same value passes.
        let pretty = serde_json::to_string_pretty(&e).unwrap();
        let mut back: serde_json::Value = serde_json::from_str(&pretty).unwrap();
        verify_and_strip(&mut back).unwrap();
        assert!(back.get(FIELD).is_none());
        // One digit changed.
        let edited = pretty.replace("0.001118884", "0.001218884");
        assert_ne!(edited, pretty);
        let mut back: serde_json::Value = serde_json::from_str(&edited).unwrap();
        assert!(verify_and_strip(&mut back).unwrap_err().contains("damaged"));
        // No checksum at all.
        let mut old = json!({"value": 1});
        assert!(verify_and_strip(&mut old).unwrap_err().contains("damaged"));
        let mut odd = json!([1]);
        assert!(verify_and_strip(&mut odd).is_err());
    }
}
