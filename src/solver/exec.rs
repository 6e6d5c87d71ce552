//! Parallel or sequential execution of the operator's loops.
//!
//! Every loop of the operator is an independent map over particles or pairs
//! whose results are collected in index order, so running it with plain
//! iterators gives the same bits as running it with rayon. Small work (fewer
//! than [`min_parallel`] items, by default [`MIN_PARALLEL`]) and a one-thread
//! pool run sequentially: the scheduling and cross-thread wake-ups of rayon
//! cost more than such loops. Tests lower the threshold with
//! [`set_min_parallel`] to drive the parallel path on small cases.
//! [`flat_map`] collects variable-length outputs into one flat buffer (CSR)
//! instead of one `Vec` per item; [`map_into`] refills a caller's buffer.

use rayon::prelude::*;
use std::sync::atomic::{AtomicUsize, Ordering};

/// Default of the smallest number of items a loop needs to run on the thread pool.
pub const MIN_PARALLEL: usize = 4096;

static THRESHOLD: AtomicUsize = AtomicUsize::new(MIN_PARALLEL);

/// The smallest number of items a loop needs to run on the thread pool.
pub fn min_parallel() -> usize {
    THRESHOLD.load(Ordering::Relaxed)
}

/// Sets [`min_parallel`] for the whole process (results do not depend on it;
/// tests set 1 to run every loop of a small case on the pool).
pub fn set_min_parallel(items: usize) {
    THRESHOLD.store(items, Ordering::Relaxed);
}

/// Items per block of [`flat_map`] on the thread pool.
const BLOCK: usize = 512;

/// Whether a loop over `items` items runs on the thread pool: the pool has more
/// than one thread and there are at least [`min_parallel`] items.
pub fn parallel(items: usize) -> bool {
    items >= min_parallel() && rayon::current_num_threads() > 1
}

/// `(0..n).map(f).collect()`, on the pool when [`parallel`]`(n)`.
pub fn map<T: Send>(n: usize, f: impl Fn(usize) -> T + Sync + Send) -> Vec<T> {
    if parallel(n) {
        (0..n).into_par_iter().map(f).collect()
    } else {
        (0..n).map(f).collect()
    }
}

/// `xs.iter().map(f).collect()`, on the pool when [`parallel`]`(xs.len())`.
pub fn map_slice<S: Sync, T: Send>(xs: &[S], f: impl Fn(&S) -> T + Sync + Send) -> Vec<T> {
    if parallel(xs.len()) {
        xs.par_iter().map(f).collect()
    } else {
        xs.iter().map(f).collect()
    }
}

/// `*out = (0..n).map(f).collect()`, on the pool when [`parallel`]`(n)`,
/// reusing `out`'s allocation (a buffer refilled every stage).
pub fn map_into<T: Send>(out: &mut Vec<T>, n: usize, f: impl Fn(usize) -> T + Sync + Send) {
    out.clear();
    if parallel(n) {
        (0..n).into_par_iter().map(f).collect_into_vec(out);
    } else {
        out.extend((0..n).map(f));
    }
}

/// `(0..n).all(f)`, on the pool when [`parallel`]`(n)` (a conjunction: the
/// same answer in any order).
pub fn all(n: usize, f: impl Fn(usize) -> bool + Sync + Send) -> bool {
    if parallel(n) {
        (0..n).into_par_iter().all(f)
    } else {
        (0..n).all(f)
    }
}

/// `out[i] = f(i)` for every `i`, on the pool when [`parallel`]`(out.len())`.
pub fn fill<T: Send>(out: &mut [T], f: impl Fn(usize) -> T + Sync + Send) {
    if parallel(out.len()) {
        out.par_iter_mut().enumerate().for_each(|(i, o)| *o = f(i));
    } else {
        out.iter_mut().enumerate().for_each(|(i, o)| *o = f(i));
    }
}

/// For each `i < n`, `f(i, scratch, out)` appends item `i`'s outputs to `out`
/// and returns a per-item value. Returns the outputs of all items in item
/// order as one flat buffer, the CSR offsets (`n + 1`: item `i`'s outputs are
/// `flat[start[i]..start[i + 1]]`) and the per-item values. `scratch` is a
/// buffer `f` may reuse between items (one per block); `f` must not let its
/// result depend on what a previous item left in it.
pub fn flat_map<T: Send, R: Send, S: Default>(
    n: usize,
    f: impl Fn(usize, &mut S, &mut Vec<T>) -> R + Sync + Send,
) -> (Vec<T>, Vec<usize>, Vec<R>) {
    let run = |lo: usize, hi: usize, out: &mut Vec<T>, start: &mut Vec<usize>, r: &mut Vec<R>| {
        let mut scratch = S::default();
        for i in lo..hi {
            r.push(f(i, &mut scratch, out));
            start.push(out.len());
        }
    };
    let mut flat = Vec::new();
    let mut start = Vec::with_capacity(n + 1);
    let mut vals = Vec::with_capacity(n);
    start.push(0);
    if parallel(n) {
        let blocks: Vec<(Vec<T>, Vec<usize>, Vec<R>)> = (0..n.div_ceil(BLOCK))
            .into_par_iter()
            .map(|b| {
                let (lo, hi) = (b * BLOCK, ((b + 1) * BLOCK).min(n));
                let (mut o, mut s, mut r) = (Vec::new(), Vec::with_capacity(hi - lo), Vec::new());
                run(lo, hi, &mut o, &mut s, &mut r);
                (o, s, r)
            })
            .collect();
        flat.reserve(blocks.iter().map(|b| b.0.len()).sum());
        for (o, s, r) in blocks {
            let base = flat.len();
            start.extend(s.iter().map(|&e| base + e));
            flat.extend(o);
            vals.extend(r);
        }
    } else {
        run(0, n, &mut flat, &mut start, &mut vals);
    }
    (flat, start, vals)
}

/// The outputs of [`flat_map`] written into `flat` (cleared first, its
/// allocation reused: a buffer refilled every stage); returns the CSR offsets.
pub fn flat_map_into<T: Send, S: Default>(
    flat: &mut Vec<T>,
    n: usize,
    f: impl Fn(usize, &mut S, &mut Vec<T>) + Sync + Send,
) -> Vec<usize> {
    flat.clear();
    let mut start = Vec::with_capacity(n + 1);
    start.push(0);
    if parallel(n) {
        let blocks: Vec<(Vec<T>, Vec<usize>)> = (0..n.div_ceil(BLOCK))
            .into_par_iter()
            .map(|b| {
                let (lo, hi) = (b * BLOCK, ((b + 1) * BLOCK).min(n));
                let (mut o, mut s) = (Vec::new(), Vec::with_capacity(hi - lo));
                let mut scratch = S::default();
                for i in lo..hi {
                    f(i, &mut scratch, &mut o);
                    s.push(o.len());
                }
                (o, s)
            })
            .collect();
        flat.reserve(blocks.iter().map(|b| b.0.len()).sum());
        for (o, s) in blocks {
            let base = flat.len();
            start.extend(s.iter().map(|&e| base + e));
            flat.extend(o);
        }
    } else {
        let mut scratch = S::default();
        for i in 0..n {
            f(i, &mut scratch, flat);
            start.push(flat.len());
        }
    }
    start
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn flat_map_is_the_same_on_one_and_two_threads() {
        let f = |i: usize, s: &mut Vec<usize>, out: &mut Vec<usize>| {
            s.clear();
            s.extend(0..i % 7);
            out.extend(s.iter().map(|&k| k * i));
            i % 3
        };
        let n = 3 * MIN_PARALLEL + 17;
        let on = |k: usize| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(k)
                .build()
                .unwrap()
                .install(|| flat_map(n, f))
        };
        let (a, b) = (on(1), on(2));
        assert_eq!(a, b);
        let mut buf = vec![99; 5];
        let into = |k: usize, buf: &mut Vec<usize>| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(k)
                .build()
                .unwrap()
                .install(|| flat_map_into(buf, n, |i, s, out| _ = f(i, s, out)))
        };
        assert_eq!(into(2, &mut buf), a.1);
        assert_eq!(buf, a.0);
        assert_eq!(into(1, &mut buf), a.1);
        assert_eq!(buf, a.0);
        assert_eq!(a.1.len(), n + 1);
        assert_eq!(a.1[n], a.0.len());
        assert_eq!(&a.0[a.1[9]..a.1[10]], &[0, 9]);
    }
}
