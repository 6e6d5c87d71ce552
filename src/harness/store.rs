//! Resumable studies: a store of finished case results on disk.
//!
//! A long study that is interrupted loses nothing: every finished case is
//! written at once, atomically, as one JSON file, and a rerun asks the store
//! before computing. A stored result is reused only if its *fingerprint* — a
//! stable hash of the case's settings and the code version, built by the
//! caller with [`fingerprint`] — equals the current one, so changed settings
//! or code recompute the case instead of reusing a stale answer.
//!
//! File format (one file per case, `<sanitised id>-<hash of id>.json`):
//! `{"format": "sphmood-case-store/1", "case_id": …, "fingerprint": …, "value": …,
//! "checksum": "xxh3-128:…"}`. The checksum ([`crate::harness::checksum`]) covers
//! everything else in the entry and is checked on read: an entry without one
//! (written before checksums were kept) or whose content no longer matches it
//! is [`Lookup::Corrupt`] — recomputed by a sweep, missing for `--report`.

use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};
use std::fs;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

/// Tag written into every entry; an entry with another tag is not ours.
const FORMAT: &str = "sphmood-case-store/1";
/// Longest sanitised id kept in a file name (the id hash keeps it unique).
const MAX_STEM: usize = 80;
/// Prefix of in-flight temporary files; the leading dot keeps them apart
/// from case files.
const TEMP_PREFIX: &str = ".tmp-";

/// FNV-1a 64-bit hash of `bytes` (Fowler–Noll–Vo, offset basis
/// `0xcbf29ce484222325`, prime `0x100000001b3`). Unlike
/// `std::collections::hash_map::DefaultHasher` its value is fixed by its
/// definition, so it is stable across Rust versions and machines.
pub fn fnv1a64(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325, |h, &b| {
        (h ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01b3)
    })
}

/// Stable fingerprint of a case: FNV-1a 64 ([`fnv1a64`]) of the parts, each
/// preceded by its length (8 bytes, little endian) so that `["ab", "c"]` and
/// `["a", "bc"]` differ; 16 lower-case hex digits.
///
/// Intended parts: the code identity (commit, dirty flag) and a canonical
/// serialisation of the case's settings. 64 bits make an accidental
/// collision between two settings negligible (≈ k²/2⁶⁵ for k variants); it is
/// a change detector, not a cryptographic hash.
pub fn fingerprint(parts: &[&str]) -> String {
    let mut bytes = Vec::new();
    for p in parts {
        bytes.extend_from_slice(&(p.len() as u64).to_le_bytes());
        bytes.extend_from_slice(p.as_bytes());
    }
    format!("{:016x}", fnv1a64(&bytes))
}

/// Outcome of [`CaseStore::lookup`].
#[derive(Debug, Clone, PartialEq)]
pub enum Lookup<T> {
    /// A result stored under the same fingerprint.
    Hit(T),
    /// No result stored for this case.
    Missing,
    /// A result stored under another fingerprint (settings or code changed).
    Stale {
        /// The fingerprint found in the file.
        stored_fingerprint: String,
        /// What that fingerprint was made of, if the entry recorded it
        /// ([`CaseStore::put_described`]).
        stored_about: Option<serde_json::Value>,
    },
    /// The file exists but cannot be used; the message says why.
    Corrupt(String),
}

/// A directory of finished case results, one JSON file per case.
#[derive(Debug, Clone)]
pub struct CaseStore {
    dir: PathBuf,
}

#[derive(Serialize)]
struct EntryOut<'a, T> {
    format: &'a str,
    case_id: &'a str,
    fingerprint: &'a str,
    #[serde(skip_serializing_if = "Option::is_none")]
    about: Option<&'a serde_json::Value>,
    value: &'a T,
    #[serde(skip_serializing_if = "Option::is_none")]
    checksum: Option<String>,
}

#[derive(Deserialize)]
struct EntryIn {
    format: String,
    case_id: String,
    fingerprint: String,
    #[serde(default)]
    about: Option<serde_json::Value>,
    value: serde_json::Value,
}

/// Distinguishes temporary files of concurrent writers in one process.
static TEMP_COUNTER: AtomicU64 = AtomicU64::new(0);

impl CaseStore {
    /// Open (creating it and its parents if needed) the store in `dir`. The
    /// directory should be dedicated to the store: [`CaseStore::clear`]
    /// removes every file in it that has the store's naming pattern.
    ///
    /// # Errors
    /// `dir` cannot be created or is not a directory.
    pub fn open(dir: &Path) -> Result<CaseStore, String> {
        fs::create_dir_all(dir)
            .map_err(|e| format!("CaseStore::open: cannot create dir {}: {e}", dir.display()))?;
        if !dir.is_dir() {
            return Err(format!(
                "CaseStore::open: dir {} is not a directory",
                dir.display()
            ));
        }
        remove_dead_temps(dir);
        Ok(CaseStore {
            dir: dir.to_path_buf(),
        })
    }

    /// The store's directory.
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// Path of the file that holds `case_id`: the id with every character
    /// outside `[A-Za-z0-9._-]` replaced by `_` (and a leading `.` too, so no
    /// id names a hidden file, `.` or `..`), cut to 80 characters, followed by
    /// the FNV-1a hash of the full id, so distinct ids never share a file.
    pub fn path_for(&self, case_id: &str) -> PathBuf {
        self.dir.join(file_name_for(case_id))
    }

    /// Path of the checkpoint of the running case `case_id`: beside its entry,
    /// `<entry stem>.checkpoint` (not a case file: readers and listings skip it).
    pub fn checkpoint_path(&self, case_id: &str) -> PathBuf {
        self.path_for(case_id).with_extension("checkpoint")
    }

    /// The stored result of `case_id`, classified: hit (same fingerprint),
    /// missing, stale (other fingerprint) or corrupt (unreadable, not valid
    /// JSON, not a store entry, another case's entry, or a value that does not
    /// deserialise as `T`). Never panics.
    pub fn lookup<T: DeserializeOwned>(&self, case_id: &str, fingerprint: &str) -> Lookup<T> {
        let path = self.path_for(case_id);
        let text = match fs::read_to_string(&path) {
            Ok(t) => t,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Lookup::Missing,
            Err(e) => return Lookup::Corrupt(format!("cannot read {}: {e}", path.display())),
        };
        let mut raw: serde_json::Value = match serde_json::from_str(&text) {
            Ok(v) => v,
            Err(e) => {
                return Lookup::Corrupt(format!("{} is not a store entry: {e}", path.display()));
            }
        };
        if let Err(e) = crate::harness::checksum::verify_and_strip(&mut raw) {
            return Lookup::Corrupt(format!("{}: {e}", path.display()));
        }
        let entry: EntryIn = match serde_json::from_value(raw) {
            Ok(en) => en,
            Err(e) => {
                return Lookup::Corrupt(format!("{} is not a store entry: {e}", path.display()));
            }
        };
        if entry.format != FORMAT {
            return Lookup::Corrupt(format!(
                "{} has format {:?}, expected {FORMAT:?}",
                path.display(),
                entry.format
            ));
        }
        if entry.case_id != case_id {
            return Lookup::Corrupt(format!(
                "{} holds case {:?}, not {case_id:?}",
                path.display(),
                entry.case_id
            ));
        }
        if entry.fingerprint != fingerprint {
            return Lookup::Stale {
                stored_fingerprint: entry.fingerprint,
                stored_about: entry.about,
            };
        }
        match serde_json::from_value(entry.value) {
            Ok(v) => Lookup::Hit(v),
            Err(e) => Lookup::Corrupt(format!(
                "{}: stored value does not match the expected type: {e}",
                path.display()
            )),
        }
    }

    /// The stored result of `case_id` if it was stored under `fingerprint`;
    /// `None` otherwise. A corrupt entry is treated as absent and reported on
    /// stderr (the case is then recomputed and the file overwritten); use
    /// [`CaseStore::lookup`] to handle the cases separately.
    pub fn get<T: DeserializeOwned>(&self, case_id: &str, fingerprint: &str) -> Option<T> {
        match self.lookup(case_id, fingerprint) {
            Lookup::Hit(v) => Some(v),
            Lookup::Missing | Lookup::Stale { .. } => None,
            Lookup::Corrupt(why) => {
                eprintln!("warning: case store: ignoring entry for {case_id:?}: {why}");
                None
            }
        }
    }

    /// Store `value` as the result of `case_id` under `fingerprint`,
    /// replacing any earlier entry. Atomic: the entry is written to a
    /// temporary file in the same directory, flushed and `fsync`ed, then
    /// renamed over the target, so a reader (or a crash) sees either the old
    /// entry or the new one, never a partial file. The directory is then
    /// `fsync`ed (best effort) to make the rename durable.
    ///
    /// # Errors
    /// Serialisation or I/O failure; the temporary file is removed.
    pub fn put<T: Serialize>(
        &self,
        case_id: &str,
        fingerprint: &str,
        value: &T,
    ) -> Result<(), String> {
        self.write_entry(case_id, fingerprint, None, value)
    }

    /// As [`CaseStore::put`], also recording `about`, what the fingerprint was
    /// made of (e.g. the scene and the code hash), so that a later lookup under
    /// another fingerprint can say what changed ([`Lookup::Stale`]).
    ///
    /// # Errors
    /// As [`CaseStore::put`].
    pub fn put_described<T: Serialize>(
        &self,
        case_id: &str,
        fingerprint: &str,
        about: &serde_json::Value,
        value: &T,
    ) -> Result<(), String> {
        self.write_entry(case_id, fingerprint, Some(about), value)
    }

    fn write_entry<T: Serialize>(
        &self,
        case_id: &str,
        fingerprint: &str,
        about: Option<&serde_json::Value>,
        value: &T,
    ) -> Result<(), String> {
        let name = file_name_for(case_id);
        let target = self.dir.join(&name);
        let temp = self.dir.join(format!(
            "{TEMP_PREFIX}{}-{}-{name}",
            std::process::id(),
            TEMP_COUNTER.fetch_add(1, Ordering::Relaxed)
        ));
        let mut entry = EntryOut {
            format: FORMAT,
            case_id,
            fingerprint,
            about,
            value,
            checksum: None,
        };
        let canonical = serde_json::to_value(&entry)
            .map_err(|e| format!("CaseStore::put: cannot serialise case {case_id:?}: {e}"))?;
        entry.checksum = Some(crate::harness::checksum::of_value(&canonical));
        let write = || -> Result<(), String> {
            let file = fs::OpenOptions::new()
                .write(true)
                .create_new(true)
                .open(&temp)
                .map_err(|e| format!("cannot create {}: {e}", temp.display()))?;
            let mut bytes = serde_json::to_vec_pretty(&entry)
                .map_err(|e| format!("cannot serialise case {case_id:?}: {e}"))?;
            bytes.push(b'\n');
            let mut w = BufWriter::new(file);
            let (head, tail) = bytes.split_at(bytes.len() / 2);
            w.write_all(head)
                .and_then(|_| w.flush())
                .map_err(|e| format!("cannot write {}: {e}", temp.display()))?;
            crate::harness::fault::hit(crate::harness::fault::Point::StoreWrite);
            w.write_all(tail)
                .map_err(|e| format!("cannot write {}: {e}", temp.display()))?;
            let file = w
                .into_inner()
                .map_err(|e| format!("cannot write {}: {e}", temp.display()))?;
            file.sync_all()
                .map_err(|e| format!("cannot fsync {}: {e}", temp.display()))?;
            drop(file);
            fs::rename(&temp, &target).map_err(|e| {
                format!(
                    "cannot rename {} to {}: {e}",
                    temp.display(),
                    target.display()
                )
            })
        };
        if let Err(e) = write() {
            let _ = fs::remove_file(&temp);
            return Err(format!("CaseStore::put: {e}"));
        }
        // Durability of the rename; not all platforms can open a directory.
        if let Ok(d) = fs::File::open(&self.dir) {
            let _ = d.sync_all();
        }
        Ok(())
    }

    /// Other stored cases whose id starts with `slug-` (not `except`), with what
    /// their fingerprints were made of: a case that is missing under its id can
    /// then say how it differs from a neighbour with the same readable name.
    /// Only files whose names start with the sanitised `slug-` are read;
    /// unreadable ones are skipped.
    pub fn others_like(
        &self,
        slug: &str,
        except: &str,
    ) -> Vec<(String, Option<serde_json::Value>)> {
        let prefix = format!("{slug}-");
        let stem = file_name_for(&prefix);
        let Some((stem, _)) = stem.rsplit_once('-') else {
            return Vec::new();
        };
        let stem = &stem[..stem.len().min(MAX_STEM)];
        let Ok(entries) = fs::read_dir(&self.dir) else {
            return Vec::new();
        };
        let mut found = Vec::new();
        for e in entries.flatten() {
            let name = e.file_name();
            let Some(name) = name.to_str() else { continue };
            if !is_case_file(name) || !name.starts_with(stem) {
                continue;
            }
            let Ok(text) = fs::read_to_string(e.path()) else {
                continue;
            };
            let Ok(entry) = serde_json::from_str::<EntryIn>(&text) else {
                continue;
            };
            if entry.format == FORMAT
                && entry.case_id.starts_with(&prefix)
                && entry.case_id != except
            {
                found.push((entry.case_id, entry.about));
            }
        }
        found.sort_by(|a, b| a.0.cmp(&b.0));
        found
    }

    /// Remove every stored case, checkpoint and leftover temporary file (for a
    /// `--fresh` rerun); other files in the directory are left alone.
    /// Returns the number of files removed.
    ///
    /// # Errors
    /// The directory cannot be listed or a file cannot be removed.
    pub fn clear(&self) -> Result<usize, String> {
        let entries = fs::read_dir(&self.dir)
            .map_err(|e| format!("CaseStore::clear: cannot list {}: {e}", self.dir.display()))?;
        let mut removed = 0;
        for entry in entries {
            let entry = entry.map_err(|e| {
                format!("CaseStore::clear: cannot list {}: {e}", self.dir.display())
            })?;
            let name = entry.file_name();
            let Some(name) = name.to_str() else { continue };
            if (is_case_file(name)
                || name.starts_with(TEMP_PREFIX)
                || name.ends_with(".checkpoint"))
                && entry.file_type().is_ok_and(|t| t.is_file())
            {
                fs::remove_file(entry.path()).map_err(|e| {
                    format!(
                        "CaseStore::clear: cannot remove {}: {e}",
                        entry.path().display()
                    )
                })?;
                removed += 1;
            }
        }
        Ok(removed)
    }
}

/// Removes the temporary files (entries and checkpoints, `.tmp-<pid>-…`) left
/// in `dir` by processes that no longer run — killed in the middle of a write.
/// Those of running processes (another sweep into the same store) are left
/// alone; failures are ignored (the files are never read).
pub(crate) fn remove_dead_temps(dir: &Path) {
    let Ok(entries) = fs::read_dir(dir) else {
        return;
    };
    for e in entries.flatten() {
        let name = e.file_name();
        let Some(pid) = name
            .to_str()
            .and_then(|n| n.strip_prefix(TEMP_PREFIX))
            .and_then(|rest| rest.split('-').next())
            .and_then(|pid| pid.parse::<i32>().ok())
        else {
            continue;
        };
        if pid > 0 && pid != std::process::id() as i32 && !process_alive(pid) {
            let _ = fs::remove_file(e.path());
        }
    }
}

/// Whether a process with id `pid` exists (signal 0: no signal is sent).
fn process_alive(pid: i32) -> bool {
    // SAFETY: kill with signal 0 only checks for the process.
    let r = unsafe { libc::kill(pid, 0) };
    r == 0 || std::io::Error::last_os_error().raw_os_error() != Some(libc::ESRCH)
}

/// `<sanitised id>-<16 hex digits>.json`; see [`CaseStore::path_for`].
fn file_name_for(case_id: &str) -> String {
    let mut stem: String = case_id
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || matches!(c, '.' | '_' | '-') {
                c
            } else {
                '_'
            }
        })
        .take(MAX_STEM)
        .collect();
    if stem.starts_with('.') {
        stem.replace_range(0..1, "_");
    }
    format!("{stem}-{:016x}.json", fnv1a64(case_id.as_bytes()))
}

/// Whether `name` has the shape produced by [`file_name_for`].
fn is_case_file(name: &str) -> bool {
    let Some(rest) = name.strip_suffix(".json") else {
        return false;
    };
    let Some((stem, hash)) = rest.rsplit_once('-') else {
        return false;
    };
    !name.starts_with('.')
        && stem.len() <= MAX_STEM
        && hash.len() == 16
        && hash.bytes().all(|b| b.is_ascii_hexdigit())
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde::{Deserialize, Serialize};

    /// A fresh, empty directory under the system temp dir, removed on drop.
    struct TempDir(PathBuf);
    impl TempDir {
        fn new(tag: &str) -> TempDir {
            static N: AtomicU64 = AtomicU64::new(0);
            let p = std::env::temp_dir().join(format!(
                "sphmood-store-{tag}-{}-{}",
                std::process::id(),
                N.fetch_add(1, Ordering::Relaxed)
            ));
            let _ = fs::remove_dir_all(&p);
            TempDir(p)
        }
    }
    impl Drop for TempDir {
        fn drop(&mut self) {
            let _ = fs::remove_dir_all(&self.0);
        }
    }

    #[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
    struct Result1 {
        n: usize,
        l2: f64,
        orders: Vec<Option<f64>>,
    }

    fn sample() -> Result1 {
        // 0.1 + 0.2 has no short decimal form: the JSON round trip must be exact.
        Result1 {
            n: 4096,
            l2: 2.15e-7,
            orders: vec![None, Some(1.971), Some(0.1 + 0.2)],
        }
    }

    fn files_in(dir: &Path) -> Vec<String> {
        let mut v: Vec<String> = fs::read_dir(dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        v.sort();
        v
    }

    #[test]
    fn fnv1a64_published_test_vectors() {
        // From the FNV reference test suite (Landon Curt Noll).
        assert_eq!(fnv1a64(b""), 0xcbf2_9ce4_8422_2325);
        assert_eq!(fnv1a64(b"a"), 0xaf63_dc4c_8601_ec8c);
        assert_eq!(fnv1a64(b"foobar"), 0x8594_4171_f739_67e8);
    }

    #[test]
    fn fingerprint_is_stable_and_separates_parts() {
        let f = fingerprint(&["abc123", "{\"n\":1024}"]);
        assert_eq!(f.len(), 16);
        assert_eq!(f, fingerprint(&["abc123", "{\"n\":1024}"]));
        assert_ne!(fingerprint(&["ab", "c"]), fingerprint(&["a", "bc"]));
        assert_ne!(fingerprint(&["abc"]), fingerprint(&["abc", ""]));
        assert_ne!(f, fingerprint(&["abc124", "{\"n\":1024}"]));
        // The documented encoding: 8-byte little-endian length, then the bytes.
        let mut bytes = 1u64.to_le_bytes().to_vec();
        bytes.push(b'x');
        assert_eq!(fingerprint(&["x"]), format!("{:016x}", fnv1a64(&bytes)));
    }

    #[test]
    fn put_get_round_trip() {
        let tmp = TempDir::new("roundtrip");
        let store = CaseStore::open(&tmp.0.join("nested/cases")).unwrap();
        assert_eq!(store.get::<Result1>("ringleb-n4096", "fp1"), None);
        assert_eq!(
            store.lookup::<Result1>("ringleb-n4096", "fp1"),
            Lookup::Missing
        );
        store.put("ringleb-n4096", "fp1", &sample()).unwrap();
        assert_eq!(store.get::<Result1>("ringleb-n4096", "fp1"), Some(sample()));
        // Overwrite.
        let mut changed = sample();
        changed.l2 = 1.0;
        store.put("ringleb-n4096", "fp2", &changed).unwrap();
        assert_eq!(store.get::<Result1>("ringleb-n4096", "fp2"), Some(changed));
        // A reopened store sees the same entries (resume after restart).
        let again = CaseStore::open(store.dir()).unwrap();
        assert_eq!(
            again.get::<Result1>("ringleb-n4096", "fp2").map(|r| r.n),
            Some(4096)
        );
    }

    #[test]
    fn fingerprint_mismatch_is_stale() {
        let tmp = TempDir::new("stale");
        let store = CaseStore::open(&tmp.0).unwrap();
        store.put("sod", "old", &sample()).unwrap();
        assert_eq!(store.get::<Result1>("sod", "new"), None);
        assert_eq!(
            store.lookup::<Result1>("sod", "new"),
            Lookup::Stale {
                stored_fingerprint: "old".into(),
                stored_about: None,
            }
        );
        // A described entry says what its fingerprint was made of.
        let about = serde_json::json!({"code": "abc"});
        store
            .put_described("sod", "old", &about, &sample())
            .unwrap();
        assert_eq!(
            store.lookup::<Result1>("sod", "new"),
            Lookup::Stale {
                stored_fingerprint: "old".into(),
                stored_about: Some(about),
            }
        );
        assert_eq!(store.get::<Result1>("sod", "old"), Some(sample()));
    }

    #[test]
    fn corrupt_files_are_absent_not_panics() {
        let tmp = TempDir::new("corrupt");
        let store = CaseStore::open(&tmp.0).unwrap();
        let path = store.path_for("sod");
        for bad in [
            "",
            "{\"format\": \"sphmood-case-store/1\", \"case_id\": \"sod\", \"finger",
            "[1, 2, 3]",
            "{\"format\": \"other/9\", \"case_id\": \"sod\", \"fingerprint\": \"fp\", \"value\": 1}",
            "{\"format\": \"sphmood-case-store/1\", \"case_id\": \"sedov\", \"fingerprint\": \"fp\", \"value\": 1}",
            "{\"format\": \"sphmood-case-store/1\", \"case_id\": \"sod\", \"fingerprint\": \"fp\", \"value\": {\"n\": \"x\"}}",
        ] {
            fs::write(&path, bad).unwrap();
            assert!(
                matches!(store.lookup::<Result1>("sod", "fp"), Lookup::Corrupt(_)),
                "{bad:?}"
            );
            assert_eq!(store.get::<Result1>("sod", "fp"), None, "{bad:?}");
        }
        // Invalid UTF-8.
        fs::write(&path, [0xff, 0xfe, 0x00]).unwrap();
        assert!(matches!(
            store.lookup::<Result1>("sod", "fp"),
            Lookup::Corrupt(_)
        ));
        // A directory where the file should be: unreadable.
        fs::remove_file(&path).unwrap();
        fs::create_dir(&path).unwrap();
        assert!(matches!(
            store.lookup::<Result1>("sod", "fp"),
            Lookup::Corrupt(_)
        ));
        assert!(store.put("sod", "fp", &sample()).is_err());
        assert_eq!(
            files_in(store.dir()).len(),
            1,
            "failed put must not leave a temp file"
        );
        // Recomputing over a corrupt file works.
        fs::remove_dir(&path).unwrap();
        fs::write(&path, "garbage").unwrap();
        store.put("sod", "fp", &sample()).unwrap();
        assert_eq!(store.get::<Result1>("sod", "fp"), Some(sample()));
    }

    #[test]
    fn atomic_write_leaves_no_temp_files() {
        let tmp = TempDir::new("atomic");
        let store = CaseStore::open(&tmp.0).unwrap();
        for i in 0..20 {
            store.put(&format!("case {i}"), "fp", &sample()).unwrap();
            store.put(&format!("case {i}"), "fp", &sample()).unwrap();
        }
        let files = files_in(store.dir());
        assert_eq!(files.len(), 20, "{files:?}");
        assert!(files.iter().all(|f| is_case_file(f)), "{files:?}");
    }

    #[test]
    fn concurrent_puts_of_distinct_cases() {
        let tmp = TempDir::new("threads");
        let store = CaseStore::open(&tmp.0).unwrap();
        std::thread::scope(|s| {
            for t in 0..4 {
                let store = &store;
                s.spawn(move || {
                    for i in 0..10 {
                        store
                            .put(&format!("t{t}/c{i}"), "fp", &(t * 100 + i))
                            .unwrap();
                    }
                });
            }
        });
        for t in 0..4 {
            for i in 0..10 {
                assert_eq!(
                    store.get::<usize>(&format!("t{t}/c{i}"), "fp"),
                    Some(t * 100 + i)
                );
            }
        }
        assert_eq!(files_in(store.dir()).len(), 40);
    }

    #[test]
    fn concurrent_writers_of_one_case_never_corrupt_it() {
        // Eight writers store the same case over and over while a reader looks
        // it up: every lookup sees a whole entry (one of the written values) or
        // none yet, never a partial one; a stray partial temporary file is
        // never read; no temporary file is left behind.
        let tmp = TempDir::new("same");
        let store = CaseStore::open(&tmp.0).unwrap();
        fs::write(
            tmp.0.join(format!("{TEMP_PREFIX}999-0-x.json")),
            "{\"format\": \"sphm",
        )
        .unwrap();
        let big: Vec<f64> = (0..2000).map(|k| k as f64 * 0.1).collect();
        let done = std::sync::atomic::AtomicBool::new(false);
        std::thread::scope(|s| {
            let reader = s.spawn(|| {
                let mut hits = 0;
                while !done.load(Ordering::Relaxed) {
                    match store.lookup::<(usize, Vec<f64>)>("ringleb-d1-n32", "fp") {
                        Lookup::Hit((w, v)) => {
                            assert!(w < 8 && v == big, "torn entry from writer {w}");
                            hits += 1;
                        }
                        Lookup::Missing => {}
                        other => panic!("reader saw {other:?}"),
                    }
                }
                hits
            });
            let writers: Vec<_> = (0..8)
                .map(|w| {
                    let (store, big) = (&store, &big);
                    s.spawn(move || {
                        for _ in 0..25 {
                            store
                                .put("ringleb-d1-n32", "fp", &(w, big.clone()))
                                .unwrap();
                        }
                    })
                })
                .collect();
            for h in writers {
                h.join().unwrap();
            }
            done.store(true, Ordering::Relaxed);
            assert!(reader.join().unwrap() > 0);
        });
        let (w, v) = store
            .get::<(usize, Vec<f64>)>("ringleb-d1-n32", "fp")
            .unwrap();
        assert!(w < 8 && v == big);
        let files = files_in(store.dir());
        assert_eq!(
            files.len(),
            2,
            "one case file and the stray temp: {files:?}"
        );
        assert_eq!(files.iter().filter(|f| is_case_file(f)).count(), 1);
    }

    #[test]
    fn others_like_finds_the_same_slug_only() {
        let tmp = TempDir::new("like");
        let store = CaseStore::open(&tmp.0).unwrap();
        let about = serde_json::json!({"code": "a"});
        store
            .put_described("ringleb-d1-n32-0000aaaa", "fp", &about, &1)
            .unwrap();
        store
            .put_described("ringleb-d1-n320-0000bbbb", "fp", &about, &1)
            .unwrap();
        store.put("ringleb-d1-n32-0000cccc", "fp", &1).unwrap();
        let o = store.others_like("ringleb-d1-n32", "ringleb-d1-n32-0000cccc");
        assert_eq!(
            o,
            vec![("ringleb-d1-n32-0000aaaa".to_string(), Some(about))]
        );
    }

    #[test]
    fn awkward_ids_are_safe_and_distinct() {
        let tmp = TempDir::new("ids");
        let root = tmp.0.clone();
        let store = CaseStore::open(&root.join("cases")).unwrap();
        let long = "x".repeat(500);
        let ids = [
            "ringleb/n=4096 deg 3",
            "ringleb_n_4096_deg_3",
            "ringleb n=4096 deg 3",
            "../escape",
            "..",
            ".",
            "",
            ".hidden",
            "a\\b:c*?<>|\"",
            "ünïcödé λ",
            long.as_str(),
        ];
        for (k, id) in ids.iter().enumerate() {
            store.put(id, "fp", &k).unwrap();
        }
        for (k, id) in ids.iter().enumerate() {
            assert_eq!(store.get::<usize>(id, "fp"), Some(k), "{id:?}");
            let p = store.path_for(id);
            assert_eq!(p.parent(), Some(store.dir()), "{id:?} -> {}", p.display());
            let name = p.file_name().unwrap().to_str().unwrap();
            assert!(is_case_file(name), "{name}");
            assert!(name.len() <= MAX_STEM + 22, "{name}");
        }
        let files = files_in(store.dir());
        assert_eq!(files.len(), ids.len(), "{files:?}");
        // Nothing escaped into the parent directory.
        assert_eq!(files_in(&root), vec!["cases".to_string()]);
    }

    #[test]
    fn clear_removes_cases_and_temps_only() {
        let tmp = TempDir::new("clear");
        let store = CaseStore::open(&tmp.0).unwrap();
        store.put("a", "fp", &1).unwrap();
        store.put("b/c", "fp", &2).unwrap();
        fs::write(tmp.0.join(format!("{TEMP_PREFIX}123-0-a.json")), "partial").unwrap();
        fs::write(tmp.0.join("README.md"), "keep").unwrap();
        assert_eq!(store.clear().unwrap(), 3);
        assert_eq!(files_in(store.dir()), vec!["README.md".to_string()]);
        assert_eq!(store.get::<i32>("a", "fp"), None);
        assert_eq!(store.clear().unwrap(), 0);
    }

    #[test]
    fn open_rejects_a_file_path() {
        let tmp = TempDir::new("openfile");
        fs::create_dir_all(&tmp.0).unwrap();
        let f = tmp.0.join("plain");
        fs::write(&f, "x").unwrap();
        let err = CaseStore::open(&f).unwrap_err();
        assert!(err.contains("dir"), "{err}");
    }
}
