//! Test-only fault injection: the process kills itself (SIGKILL, as `kill -9`
//! would) in the middle of its N-th case-store write or checkpoint write, so
//! a test can show that an interruption at exactly that point loses nothing
//! and leaves nothing behind (`tests/test_integrity_soak.rs`).
//!
//! Set by the environment variable [`VAR`], `SPHMOOD_FAULT=KIND:N[,KIND:N…]`
//! with `KIND` one of `store-write`, `checkpoint-write` and `N ≥ 1` counted
//! from the start of the process. The point is half-way through writing the
//! temporary file, before its rename: the temporary file is left behind, the
//! old entry or checkpoint (if any) is untouched. Unset (always, outside
//! tests), every call is one relaxed atomic load.

use std::sync::OnceLock;
use std::sync::atomic::{AtomicU64, Ordering};

/// The environment variable that arms the fault points.
pub const VAR: &str = "SPHMOOD_FAULT";

/// A place where the process can be made to die.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Point {
    /// Half-way through writing a case-store entry's temporary file.
    StoreWrite,
    /// Half-way through writing a checkpoint's temporary file.
    CheckpointWrite,
}

impl Point {
    fn name(self) -> &'static str {
        match self {
            Point::StoreWrite => "store-write",
            Point::CheckpointWrite => "checkpoint-write",
        }
    }
    fn index(self) -> usize {
        self as usize
    }
}

/// Writes seen so far, per point.
static SEEN: [AtomicU64; 2] = [AtomicU64::new(0), AtomicU64::new(0)];

/// Parses `KIND:N[,KIND:N…]` into the write number at which each point
/// fires (`None`: never).
pub fn parse(spec: &str) -> Result<[Option<u64>; 2], String> {
    let mut at = [None, None];
    for part in spec.split(',').map(str::trim).filter(|p| !p.is_empty()) {
        let (kind, n) = part
            .split_once(':')
            .ok_or_else(|| format!("{VAR}: `{part}` is not KIND:N"))?;
        let point = [Point::StoreWrite, Point::CheckpointWrite]
            .into_iter()
            .find(|p| p.name() == kind)
            .ok_or_else(|| {
                format!("{VAR}: unknown point `{kind}` (store-write or checkpoint-write)")
            })?;
        let n: u64 = n
            .parse()
            .ok()
            .filter(|&n| n >= 1)
            .ok_or_else(|| format!("{VAR}: `{n}` is not a write number >= 1"))?;
        at[point.index()] = Some(n);
    }
    Ok(at)
}

fn armed() -> &'static [Option<u64>; 2] {
    static ARMED: OnceLock<[Option<u64>; 2]> = OnceLock::new();
    ARMED.get_or_init(|| match std::env::var(VAR) {
        Ok(spec) => parse(&spec).unwrap_or_else(|e| {
            eprintln!("warning: {e}; no fault armed");
            [None, None]
        }),
        Err(_) => [None, None],
    })
}

/// Counts one write at `point` and, if [`VAR`] asks for this one, ends the
/// process with SIGKILL at once (no destructor, no flush, no signal handler).
pub fn hit(point: Point) {
    let Some(n) = armed()[point.index()] else {
        return;
    };
    if SEEN[point.index()].fetch_add(1, Ordering::SeqCst) + 1 == n {
        eprintln!("{VAR}: killing the process at {} {n}", point.name());
        // SAFETY: sending a signal to our own process has no memory effects.
        unsafe {
            libc::kill(libc::getpid(), libc::SIGKILL);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn specs_parse_or_name_the_variable() {
        assert_eq!(parse("").unwrap(), [None, None]);
        assert_eq!(parse("store-write:3").unwrap(), [Some(3), None]);
        assert_eq!(
            parse("checkpoint-write:1, store-write:2").unwrap(),
            [Some(2), Some(1)]
        );
        for bad in ["store-write", "disk:1", "store-write:0", "store-write:x"] {
            assert!(parse(bad).unwrap_err().starts_with(VAR), "{bad}");
        }
    }
}
