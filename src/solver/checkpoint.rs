//! Checkpoint records of the time loop: named arrays of raw 64-bit words and a
//! few strings, written and read back bit for bit.
//!
//! A checkpoint holds everything [`crate::solver::time::integrate_with`] and
//! the scheme carry from one step to the next (the state, time, step, the
//! first step's `dt`, the initial volumes, the steady-state residuals, work
//! counts, MOOD statistics), so that a run continued from the checkpoint of
//! step `n` takes bitwise the steps the uninterrupted run takes after step
//! `n`. Floats are stored as their IEEE-754 bits (`f64::to_bits`), never as
//! decimal text, so nothing is rounded.
//!
//! Byte format (little-endian):
//!
//! ```text
//! sphmood-checkpoint 2\n
//! {"text": {NAME: STRING, ...}, "arrays": [[NAME, "f64"|"u64", LEN], ...]}\n
//! the words of every array, in the order of "arrays", 8 bytes each
//! XXH3-128 of all the bytes above, 16 bytes
//! ```
//!
//! The trailing checksum is checked on read: a record whose bytes changed (a
//! flipped bit in the header or the data, a truncation) is refused as damaged,
//! never continued. Records of format 1 (written before the checksum) are
//! refused too, as damaged: the run that finds one starts over.
//!
//! The record does no I/O: the harness writes the bytes (atomically, to a
//! temporary name and renamed) and reads them back.

use crate::solver::particles::{Particles, Work};
use crate::solver::physics::{Cons, Vect};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

const MAGIC: &[u8] = b"sphmood-checkpoint 2\n";
/// The first line of records written before the checksum (format 1).
const MAGIC_1: &[u8] = b"sphmood-checkpoint 1\n";
/// Bytes of the trailing checksum.
const SUM_LEN: usize = 16;

/// One named array of 64-bit words.
#[derive(Clone, Debug, PartialEq)]
enum Words {
    F64(Vec<f64>),
    U64(Vec<u64>),
}

/// A checkpoint: named `f64` and `u64` arrays and named strings.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Record {
    arrays: BTreeMap<String, Words>,
    text: BTreeMap<String, String>,
}

#[derive(Serialize, Deserialize)]
struct Header {
    text: BTreeMap<String, String>,
    arrays: Vec<(String, String, usize)>,
}

impl Record {
    /// Stores the floats `v` under `name` (replacing what was there).
    pub fn put_f64(&mut self, name: &str, v: Vec<f64>) {
        self.arrays.insert(name.to_string(), Words::F64(v));
    }

    /// Stores the integers `v` under `name`.
    pub fn put_u64(&mut self, name: &str, v: Vec<u64>) {
        self.arrays.insert(name.to_string(), Words::U64(v));
    }

    /// Stores the string `v` under `name`.
    pub fn put_text(&mut self, name: &str, v: &str) {
        self.text.insert(name.to_string(), v.to_string());
    }

    /// The floats stored under `name`.
    pub fn f64s(&self, name: &str) -> Result<&[f64], String> {
        match self.arrays.get(name) {
            Some(Words::F64(v)) => Ok(v),
            Some(Words::U64(_)) => Err(format!("checkpoint field `{name}`: integers, not floats")),
            None => Err(format!("checkpoint field `{name}`: missing")),
        }
    }

    /// The integers stored under `name`.
    pub fn u64s(&self, name: &str) -> Result<&[u64], String> {
        match self.arrays.get(name) {
            Some(Words::U64(v)) => Ok(v),
            Some(Words::F64(_)) => Err(format!("checkpoint field `{name}`: floats, not integers")),
            None => Err(format!("checkpoint field `{name}`: missing")),
        }
    }

    /// The floats under `name`, which must number `len`.
    pub fn f64s_len(&self, name: &str, len: usize) -> Result<&[f64], String> {
        let v = self.f64s(name)?;
        if v.len() != len {
            return Err(format!(
                "checkpoint field `{name}`: {} values, expected {len}",
                v.len()
            ));
        }
        Ok(v)
    }

    /// The integers under `name`, which must number `len`.
    pub fn u64s_len(&self, name: &str, len: usize) -> Result<&[u64], String> {
        let v = self.u64s(name)?;
        if v.len() != len {
            return Err(format!(
                "checkpoint field `{name}`: {} values, expected {len}",
                v.len()
            ));
        }
        Ok(v)
    }

    /// The one float under `name`.
    pub fn f64(&self, name: &str) -> Result<f64, String> {
        Ok(self.f64s_len(name, 1)?[0])
    }

    /// The one integer under `name`.
    pub fn u64(&self, name: &str) -> Result<u64, String> {
        Ok(self.u64s_len(name, 1)?[0])
    }

    /// The string under `name`.
    pub fn text(&self, name: &str) -> Result<&str, String> {
        self.text
            .get(name)
            .map(|s| s.as_str())
            .ok_or_else(|| format!("checkpoint field `{name}`: missing"))
    }

    /// Stores a serialisable value (integers, strings; floats only through
    /// `serde_json`'s exact round trip) as JSON text under `name`.
    pub fn put_json<T: Serialize>(&mut self, name: &str, v: &T) -> Result<(), String> {
        let s = serde_json::to_string(v).map_err(|e| format!("checkpoint field `{name}`: {e}"))?;
        self.put_text(name, &s);
        Ok(())
    }

    /// The value stored by [`Record::put_json`] under `name`.
    pub fn json<T: for<'de> Deserialize<'de>>(&self, name: &str) -> Result<T, String> {
        serde_json::from_str(self.text(name)?)
            .map_err(|e| format!("checkpoint field `{name}`: {e}"))
    }

    /// The record as bytes (format in the module documentation).
    pub fn to_bytes(&self) -> Vec<u8> {
        let header = Header {
            text: self.text.clone(),
            arrays: self
                .arrays
                .iter()
                .map(|(k, w)| match w {
                    Words::F64(v) => (k.clone(), "f64".to_string(), v.len()),
                    Words::U64(v) => (k.clone(), "u64".to_string(), v.len()),
                })
                .collect(),
        };
        let words: usize = header.arrays.iter().map(|a| a.2).sum();
        let head = serde_json::to_string(&header).unwrap_or_default();
        let mut out = Vec::with_capacity(MAGIC.len() + head.len() + 1 + 8 * words + SUM_LEN);
        out.extend_from_slice(MAGIC);
        out.extend_from_slice(head.as_bytes());
        out.push(b'\n');
        for w in self.arrays.values() {
            match w {
                Words::F64(v) => v
                    .iter()
                    .for_each(|x| out.extend_from_slice(&x.to_bits().to_le_bytes())),
                Words::U64(v) => v
                    .iter()
                    .for_each(|x| out.extend_from_slice(&x.to_le_bytes())),
            }
        }
        let sum = xxhash_rust::xxh3::xxh3_128(&out);
        out.extend_from_slice(&sum.to_le_bytes());
        out
    }

    /// Reads bytes written by [`Record::to_bytes`]; an error says what is wrong
    /// (not a checkpoint, written before checksums, a checksum that does not
    /// match the bytes, a damaged header, a truncated file).
    pub fn from_bytes(b: &[u8]) -> Result<Record, String> {
        if b.starts_with(MAGIC_1) {
            return Err(
                "damaged checkpoint: format 1, written before checkpoints carried a checksum"
                    .into(),
            );
        }
        let body = b
            .strip_prefix(MAGIC)
            .ok_or("not a checkpoint of this format (no `sphmood-checkpoint 2` line)")?;
        if body.len() < SUM_LEN {
            return Err("damaged checkpoint: shorter than its checksum".into());
        }
        let (rest, sum) = body.split_at(body.len() - SUM_LEN);
        let stored = u128::from_le_bytes(sum.try_into().unwrap_or([0; SUM_LEN]));
        let actual = xxhash_rust::xxh3::xxh3_128(&b[..b.len() - SUM_LEN]);
        if stored != actual {
            return Err(format!(
                "damaged checkpoint: checksum {actual:032x} of the bytes, {stored:032x} recorded"
            ));
        }
        let nl = rest
            .iter()
            .position(|&c| c == b'\n')
            .ok_or("damaged checkpoint: no end of header")?;
        let header: Header = serde_json::from_slice(&rest[..nl])
            .map_err(|e| format!("damaged checkpoint header: {e}"))?;
        let mut data = &rest[nl + 1..];
        let words: usize = header.arrays.iter().map(|a| a.2).sum();
        if data.len() != 8 * words {
            return Err(format!(
                "damaged checkpoint: {} bytes of data, the header lists {} words",
                data.len(),
                words
            ));
        }
        let mut rec = Record {
            arrays: BTreeMap::new(),
            text: header.text,
        };
        for (name, kind, len) in header.arrays {
            let (now, next) = data.split_at(8 * len);
            data = next;
            let raw = now
                .chunks_exact(8)
                .map(|c| u64::from_le_bytes(c.try_into().unwrap_or([0; 8])));
            let w = match kind.as_str() {
                "f64" => Words::F64(raw.map(f64::from_bits).collect()),
                "u64" => Words::U64(raw.collect()),
                k => return Err(format!("damaged checkpoint: array `{name}` of kind `{k}`")),
            };
            rec.arrays.insert(name, w);
        }
        Ok(rec)
    }
}

/// Vectors as one flat array (`D` words each).
pub fn flat_vects<const D: usize>(v: &[Vect<D>]) -> Vec<f64> {
    v.iter().flat_map(|x| x.iter().copied()).collect()
}

/// The `n` vectors stored by [`flat_vects`] under `name`.
pub fn vects<const D: usize>(rec: &Record, name: &str, n: usize) -> Result<Vec<Vect<D>>, String> {
    let f = rec.f64s_len(name, n * D)?;
    Ok(f.chunks_exact(D.max(1))
        .take(n)
        .map(Vect::<D>::from_column_slice)
        .collect())
}

/// Conservative states as one flat array (`ρ, ρu…, ρE`: `D + 2` words each).
pub fn flat_cons<const D: usize>(v: &[Cons<D>]) -> Vec<f64> {
    v.iter()
        .flat_map(|c| {
            std::iter::once(c.rho)
                .chain(c.mom.iter().copied())
                .chain(std::iter::once(c.energy))
        })
        .collect()
}

/// The `n` states stored by [`flat_cons`] under `name`.
pub fn cons<const D: usize>(rec: &Record, name: &str, n: usize) -> Result<Vec<Cons<D>>, String> {
    let f = rec.f64s_len(name, n * (D + 2))?;
    Ok(f.chunks_exact(D + 2)
        .map(|c| Cons {
            rho: c[0],
            mom: Vect::<D>::from_column_slice(&c[1..=D]),
            energy: c[D + 1],
        })
        .collect())
}

/// Stores particles under `prefix.pos`, `.vol`, `.q`, `.fixed`.
pub fn put_particles<const D: usize>(rec: &mut Record, prefix: &str, p: &Particles<D>) {
    rec.put_f64(&format!("{prefix}.pos"), flat_vects(&p.pos));
    rec.put_f64(&format!("{prefix}.vol"), p.vol.clone());
    rec.put_f64(&format!("{prefix}.q"), flat_cons(&p.q));
    rec.put_u64(
        &format!("{prefix}.fixed"),
        p.fixed.iter().map(|&f| f as u64).collect(),
    );
}

/// The particles stored by [`put_particles`] under `prefix`.
pub fn particles<const D: usize>(rec: &Record, prefix: &str) -> Result<Particles<D>, String> {
    let vol = rec.f64s(&format!("{prefix}.vol"))?.to_vec();
    let n = vol.len();
    Ok(Particles {
        pos: vects(rec, &format!("{prefix}.pos"), n)?,
        vol,
        q: cons(rec, &format!("{prefix}.q"), n)?,
        fixed: rec
            .u64s_len(&format!("{prefix}.fixed"), n)?
            .iter()
            .map(|&f| f != 0)
            .collect(),
    })
}

/// Stores work counters under `name`.
pub fn put_work(rec: &mut Record, name: &str, w: &Work) {
    rec.put_u64(
        name,
        vec![
            w.flux_evaluations,
            w.stencil_evaluations,
            w.geometry_evaluations,
            w.neighbour_searches,
        ],
    );
}

/// The work counters stored by [`put_work`] under `name`.
pub fn work(rec: &Record, name: &str) -> Result<Work, String> {
    let w = rec.u64s_len(name, 4)?;
    Ok(Work {
        flux_evaluations: w[0],
        stencil_evaluations: w[1],
        geometry_evaluations: w[2],
        neighbour_searches: w[3],
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn records_round_trip_bit_for_bit() {
        let mut r = Record::default();
        let odd = vec![
            0.1 + 0.2,
            -0.0,
            f64::MIN_POSITIVE / 3.0,
            f64::INFINITY,
            1e308,
            std::f64::consts::PI,
        ];
        r.put_f64("a.x", odd.clone());
        r.put_u64("b", vec![0, u64::MAX, 42]);
        r.put_text("key", "abc\n\"d\"");
        let back = Record::from_bytes(&r.to_bytes()).unwrap();
        assert_eq!(back.text("key").unwrap(), "abc\n\"d\"");
        assert_eq!(back.u64s("b").unwrap(), &[0, u64::MAX, 42]);
        let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(back.f64s("a.x").unwrap()), bits(&odd));
        // A NaN keeps its payload too.
        r.put_f64("nan", vec![f64::from_bits(0x7ff8_0000_dead_beef)]);
        let back = Record::from_bytes(&r.to_bytes()).unwrap();
        assert_eq!(back.f64("nan").unwrap().to_bits(), 0x7ff8_0000_dead_beef);
    }

    #[test]
    fn damaged_records_are_errors() {
        let mut r = Record::default();
        r.put_f64("x", vec![1.0, 2.0]);
        let b = r.to_bytes();
        assert!(
            Record::from_bytes(&b[..b.len() - 3])
                .unwrap_err()
                .contains("damaged")
        );
        assert!(
            Record::from_bytes(b"hello")
                .unwrap_err()
                .contains("not a checkpoint")
        );
        let back = Record::from_bytes(&b).unwrap();
        assert!(back.u64s("x").unwrap_err().contains("floats"));
        assert!(back.f64("x").unwrap_err().contains("expected 1"));
        assert!(back.f64s("y").unwrap_err().contains("missing"));
    }

    #[test]
    fn every_flipped_bit_is_caught_by_the_checksum() {
        let mut r = Record::default();
        r.put_f64("x", vec![1.0, 0.1 + 0.2]);
        r.put_u64("n", vec![7]);
        r.put_text("key", "0123456789abcdef");
        let b = r.to_bytes();
        let mut caught = 0;
        for i in 0..b.len() {
            for bit in 0..8 {
                let mut d = b.clone();
                d[i] ^= 1 << bit;
                let e = Record::from_bytes(&d).unwrap_err();
                assert!(
                    e.contains("damaged") || e.contains("not a checkpoint"),
                    "{e}"
                );
                caught += 1;
            }
        }
        assert_eq!(caught, 8 * b.len());
        // A record of format 1 (no checksum) is refused as damaged.
        let mut old = MAGIC_1.to_vec();
        old.extend_from_slice(&b[MAGIC.len()..b.len() - SUM_LEN]);
        let e = Record::from_bytes(&old).unwrap_err();
        assert!(e.contains("damaged") && e.contains("format 1"), "{e}");
        assert!(Record::from_bytes(&b[..10]).is_err());
        assert!(Record::from_bytes(MAGIC).unwrap_err().contains("damaged"));
    }
}
