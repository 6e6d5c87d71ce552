//! The execution context of the operator's loops (STYLE.md: parallelism is an
//! explicit argument, not an ambient global).
//!
//! An [`Exec`] names the thread pool a scheme's loops run on and the smallest
//! loop that goes to it; the harness builds it (it owns the pool) and hands it
//! to the scheme, and tests set it per run. Every loop of the operator is an
//! independent map over particles or pairs whose results are collected in
//! index order, so running it with plain iterators gives the same bits as
//! running it on the pool. Small work (fewer than [`Exec::min_parallel`]
//! items, by default [`MIN_PARALLEL`]), a pool of one thread and
//! [`Exec::sequential`] run on the calling thread: the scheduling and
//! cross-thread wake-ups of rayon cost more than such loops. Tests lower the
//! threshold with [`Exec::with_min_parallel`] to drive the parallel path on
//! small cases. [`Exec::flat_map`] collects variable-length outputs into one
//! flat buffer (CSR) instead of one `Vec` per item; [`Exec::map_into`] refills
//! a caller's buffer.

use rayon::prelude::*;
use std::sync::Arc;

/// Default of the smallest number of items a loop needs to run on the thread pool.
pub const MIN_PARALLEL: usize = 4096;

/// Items per block of [`Exec::flat_map`] on the thread pool.
const BLOCK: usize = 512;

/// Where the operator's loops run: on a thread pool (when it has more than one
/// thread and the loop has at least [`Exec::min_parallel`] items) or on the
/// calling thread. Cloning shares the pool. Results do not depend on it.
#[derive(Clone)]
pub struct Exec {
    pool: Option<Arc<rayon::ThreadPool>>,
    min_parallel: usize,
}

impl std::fmt::Debug for Exec {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Exec")
            .field("threads", &self.threads())
            .field("min_parallel", &self.min_parallel)
            .finish()
    }
}

impl Default for Exec {
    /// [`Exec::sequential`].
    fn default() -> Self {
        Self::sequential()
    }
}

impl Exec {
    /// Every loop on the calling thread.
    pub fn sequential() -> Self {
        Self {
            pool: None,
            min_parallel: MIN_PARALLEL,
        }
    }

    /// Loops of at least [`MIN_PARALLEL`] items on `pool` (when it has more
    /// than one thread).
    pub fn on(pool: Arc<rayon::ThreadPool>) -> Self {
        Self {
            pool: Some(pool),
            min_parallel: MIN_PARALLEL,
        }
    }

    /// Loops on a new pool of `threads` threads (`threads >= 1`; one thread
    /// takes the sequential path).
    pub fn with_threads(threads: usize) -> Result<Self, String> {
        if threads == 0 {
            return Err("threads: must be >= 1, got 0".into());
        }
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .map_err(|e| format!("threads: cannot build a pool of {threads}: {e}"))?;
        Ok(Self::on(Arc::new(pool)))
    }

    /// The same context with loops of at least `items` items on the pool
    /// (`items = 1`: every loop of a small case on the pool, as tests do).
    pub fn with_min_parallel(mut self, items: usize) -> Self {
        self.min_parallel = items;
        self
    }

    /// The smallest number of items a loop needs to run on the thread pool.
    pub fn min_parallel(&self) -> usize {
        self.min_parallel
    }

    /// Threads of the pool (1 without one).
    pub fn threads(&self) -> usize {
        self.pool.as_ref().map_or(1, |p| p.current_num_threads())
    }

    /// Whether a loop over `items` items runs on the thread pool: there is a
    /// pool of more than one thread and at least [`Exec::min_parallel`] items.
    pub fn parallel(&self, items: usize) -> bool {
        items >= self.min_parallel && self.threads() > 1
    }

    /// Runs `f` inside the pool (rayon's parallel iterators in `f` use it), or
    /// on the calling thread without one; from inside the pool, directly.
    pub fn install<R: Send>(&self, f: impl FnOnce() -> R + Send) -> R {
        match &self.pool {
            Some(p) => p.install(f),
            None => f(),
        }
    }

    /// `(0..n).map(f).collect()`, on the pool when [`Exec::parallel`]`(n)`.
    pub fn map<T: Send>(&self, n: usize, f: impl Fn(usize) -> T + Sync + Send) -> Vec<T> {
        if self.parallel(n) {
            self.install(|| (0..n).into_par_iter().map(f).collect())
        } else {
            (0..n).map(f).collect()
        }
    }

    /// `xs.iter().map(f).collect()`, on the pool when [`Exec::parallel`]`(xs.len())`.
    pub fn map_slice<S: Sync, T: Send>(
        &self,
        xs: &[S],
        f: impl Fn(&S) -> T + Sync + Send,
    ) -> Vec<T> {
        if self.parallel(xs.len()) {
            self.install(|| xs.par_iter().map(f).collect())
        } else {
            xs.iter().map(f).collect()
        }
    }

    /// `*out = (0..n).map(f).collect()`, on the pool when [`Exec::parallel`]`(n)`,
    /// reusing `out`'s allocation (a buffer refilled every stage).
    pub fn map_into<T: Send>(
        &self,
        out: &mut Vec<T>,
        n: usize,
        f: impl Fn(usize) -> T + Sync + Send,
    ) {
        out.clear();
        if self.parallel(n) {
            self.install(|| (0..n).into_par_iter().map(f).collect_into_vec(out));
        } else {
            out.extend((0..n).map(f));
        }
    }

    /// `(0..n).all(f)`, on the pool when [`Exec::parallel`]`(n)` (a
    /// conjunction: the same answer in any order).
    pub fn all(&self, n: usize, f: impl Fn(usize) -> bool + Sync + Send) -> bool {
        if self.parallel(n) {
            self.install(|| (0..n).into_par_iter().all(f))
        } else {
            (0..n).all(f)
        }
    }

    /// `(0..n).find(f)`, on the pool when [`Exec::parallel`]`(n)` (the
    /// smallest such index in either case).
    pub fn find_first(&self, n: usize, f: impl Fn(usize) -> bool + Sync + Send) -> Option<usize> {
        if self.parallel(n) {
            self.install(|| (0..n).into_par_iter().find_first(|&i| f(i)))
        } else {
            (0..n).find(|&i| f(i))
        }
    }

    /// `out[i] = f(i)` for every `i`, on the pool when [`Exec::parallel`]`(out.len())`.
    pub fn fill<T: Send>(&self, out: &mut [T], f: impl Fn(usize) -> T + Sync + Send) {
        if self.parallel(out.len()) {
            self.install(|| out.par_iter_mut().enumerate().for_each(|(i, o)| *o = f(i)));
        } else {
            out.iter_mut().enumerate().for_each(|(i, o)| *o = f(i));
        }
    }

    /// For each `i < n`, `f(i, scratch, out)` appends item `i`'s outputs to
    /// `out` and returns a per-item value. Returns the outputs of all items in
    /// item order as one flat buffer, the CSR offsets (`n + 1`: item `i`'s
    /// outputs are `flat[start[i]..start[i + 1]]`) and the per-item values.
    /// `scratch` is a buffer `f` may reuse between items (one per block); `f`
    /// must not let its result depend on what a previous item left in it.
    pub fn flat_map<T: Send, R: Send, S: Default>(
        &self,
        n: usize,
        f: impl Fn(usize, &mut S, &mut Vec<T>) -> R + Sync + Send,
    ) -> (Vec<T>, Vec<usize>, Vec<R>) {
        let run =
            |lo: usize, hi: usize, out: &mut Vec<T>, start: &mut Vec<usize>, r: &mut Vec<R>| {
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
        if self.parallel(n) {
            let blocks: Vec<(Vec<T>, Vec<usize>, Vec<R>)> = self.install(|| {
                (0..n.div_ceil(BLOCK))
                    .into_par_iter()
                    .map(|b| {
                        let (lo, hi) = (b * BLOCK, ((b + 1) * BLOCK).min(n));
                        let (mut o, mut s, mut r) =
                            (Vec::new(), Vec::with_capacity(hi - lo), Vec::new());
                        run(lo, hi, &mut o, &mut s, &mut r);
                        (o, s, r)
                    })
                    .collect()
            });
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

    /// The outputs of [`Exec::flat_map`] written into `flat` (cleared first,
    /// its allocation reused: a buffer refilled every stage); returns the CSR
    /// offsets.
    pub fn flat_map_into<T: Send, S: Default>(
        &self,
        flat: &mut Vec<T>,
        n: usize,
        f: impl Fn(usize, &mut S, &mut Vec<T>) + Sync + Send,
    ) -> Vec<usize> {
        flat.clear();
        let mut start = Vec::with_capacity(n + 1);
        start.push(0);
        if self.parallel(n) {
            let blocks: Vec<(Vec<T>, Vec<usize>)> = self.install(|| {
                (0..n.div_ceil(BLOCK))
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
                    .collect()
            });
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
        let on = |k: usize| Exec::with_threads(k).unwrap().flat_map(n, f);
        let (a, b) = (on(1), on(2));
        assert_eq!(a, b);
        let mut buf = vec![99; 5];
        let into = |k: usize, buf: &mut Vec<usize>| {
            Exec::with_threads(k)
                .unwrap()
                .flat_map_into(buf, n, |i, s, out| _ = f(i, s, out))
        };
        assert_eq!(into(2, &mut buf), a.1);
        assert_eq!(buf, a.0);
        assert_eq!(into(1, &mut buf), a.1);
        assert_eq!(buf, a.0);
        assert_eq!(a.1.len(), n + 1);
        assert_eq!(a.1[n], a.0.len());
        assert_eq!(&a.0[a.1[9]..a.1[10]], &[0, 9]);
        assert_eq!(Exec::sequential().flat_map(n, f), a);
    }

    #[test]
    fn parallel_needs_a_pool_of_two_threads_and_enough_items() {
        let two = Exec::with_threads(2).unwrap();
        assert!(!Exec::sequential().with_min_parallel(1).parallel(10));
        assert!(
            !Exec::with_threads(1)
                .unwrap()
                .with_min_parallel(1)
                .parallel(10)
        );
        assert!(!two.parallel(MIN_PARALLEL - 1));
        assert!(two.parallel(MIN_PARALLEL));
        assert!(two.clone().with_min_parallel(1).parallel(1));
        assert_eq!(two.threads(), 2);
        assert!(Exec::with_threads(0).unwrap_err().contains("threads"));
        // Loops inside the context run on its pool.
        let one = two.clone().with_min_parallel(1);
        assert_eq!(one.install(rayon::current_num_threads), 2);
        let f = |i: usize| i % 5 == 3;
        assert_eq!(one.find_first(100, f), Some(3));
        assert_eq!(Exec::sequential().find_first(100, f), Some(3));
        assert!(one.all(100, |i| i < 100));
        let mut v = vec![0; 50];
        one.fill(&mut v, |i| 2 * i);
        assert_eq!(one.map(50, |i| 2 * i), v);
    }
}
