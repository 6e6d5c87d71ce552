//! Neighbour search by cell lists (SCHEME.md §2: pairs within the kernel support
//! `2 h_ij`; MLS stencils within `R·h_i`).
//!
//! A [`CellGrid`] bins particles into cubic cells of a given edge on a dense grid
//! over their bounding box (a counting sort, O(N)); a query of radius `ρ`
//! visits the `(2⌈ρ/cell⌉ + 1)^D` cells around a point.
//! Results come in a fixed order (cell by cell, particle index within a cell), so
//! everything built from them is independent of the number of threads.

use crate::solver::exec::Exec;
use crate::solver::physics::Vect;

/// Particles binned into a dense grid of cells.
#[derive(Clone, Debug)]
pub struct CellGrid<const D: usize> {
    origin: Vect<D>,
    cell: f64,
    dims: [usize; D],
    /// `start[c]..start[c + 1]` indexes `order` for cell `c`.
    start: Vec<usize>,
    order: Vec<usize>,
}

impl<const D: usize> CellGrid<D> {
    /// Bin `pos` into cells of edge `cell` (> 0).
    pub fn new(exec: &Exec, pos: &[Vect<D>], cell: f64) -> Self {
        assert!(cell > 0.0 && cell.is_finite(), "cell edge must be positive");
        let mut lo = Vect::<D>::repeat(f64::INFINITY);
        let mut hi = Vect::<D>::repeat(f64::NEG_INFINITY);
        for p in pos {
            lo = lo.inf(p);
            hi = hi.sup(p);
        }
        if pos.is_empty() {
            lo = Vect::<D>::zeros();
            hi = Vect::<D>::zeros();
        }
        let mut dims = [1usize; D];
        for d in 0..D {
            dims[d] = (((hi[d] - lo[d]) / cell).floor() as usize + 1).max(1);
        }
        let ncell: usize = dims.iter().product();
        let mut grid = Self {
            origin: lo,
            cell,
            dims,
            start: vec![0; ncell + 1],
            order: vec![0; pos.len()],
        };
        let ids: Vec<usize> = exec.map_slice(pos, |p| grid.cell_id(&grid.coords(p)));
        for &c in &ids {
            grid.start[c + 1] += 1;
        }
        for c in 0..ncell {
            grid.start[c + 1] += grid.start[c];
        }
        let mut fill = grid.start.clone();
        for (i, &c) in ids.iter().enumerate() {
            grid.order[fill[c]] = i;
            fill[c] += 1;
        }
        grid
    }

    fn coords(&self, p: &Vect<D>) -> [i64; D] {
        let mut c = [0i64; D];
        for d in 0..D {
            c[d] = ((p[d] - self.origin[d]) / self.cell).floor() as i64;
        }
        c
    }

    fn cell_id(&self, c: &[i64; D]) -> usize {
        let mut id = 0usize;
        for d in (0..D).rev() {
            id = id * self.dims[d] + c[d].clamp(0, self.dims[d] as i64 - 1) as usize;
        }
        id
    }

    /// Cell edge.
    pub fn cell(&self) -> f64 {
        self.cell
    }

    /// Calls `f(j, r²)` for every binned particle `j` with `|r_j − p|² ≤ radius²`,
    /// in a deterministic order.
    pub fn for_each_within(
        &self,
        pos: &[Vect<D>],
        p: &Vect<D>,
        radius: f64,
        mut f: impl FnMut(usize, f64),
    ) {
        let c = self.coords(p);
        let r2 = radius * radius;
        // Cells within reach: a point inside cell c is within `radius` only of
        // cells c ± ⌈radius/cell⌉ (one ring when radius ≤ cell).
        let reach = ((radius / self.cell).ceil() as i64).max(1);
        let mut offs = [-reach; D];
        loop {
            let mut inside = true;
            let mut cc = [0i64; D];
            for d in 0..D {
                cc[d] = c[d] + offs[d];
                if cc[d] < 0 || cc[d] >= self.dims[d] as i64 {
                    inside = false;
                }
            }
            if inside {
                let id = self.cell_id(&cc);
                for &j in &self.order[self.start[id]..self.start[id + 1]] {
                    if let Some(d2) = within(pos, j, p, r2) {
                        f(j, d2);
                    }
                }
            }
            // Odometer over {-reach, …, reach}^D.
            let mut d = 0;
            loop {
                if d == D {
                    return;
                }
                offs[d] += 1;
                if offs[d] <= reach {
                    break;
                }
                offs[d] = -reach;
                d += 1;
            }
        }
    }
}

/// `|r_j − p|²` if it is at most `r2` (a query of radius `√r2` around `p`):
/// the one distance test of the cell search and of the Verlet candidates, so
/// both give the same sets by construction.
#[inline]
fn within<const D: usize>(pos: &[Vect<D>], j: usize, p: &Vect<D>, r2: f64) -> Option<f64> {
    let d2 = (pos[j] - p).norm_squared();
    (d2 <= r2).then_some(d2)
}

/// Whether particles `i` and `j` at squared distance `d2` form a kernel pair:
/// `d2 < (support (h_i + h_j)/2)²` and not both inactive (ghost–ghost). The
/// one pair test of [`PairList::build`] and [`Verlet::pairs`], so both give
/// the same pairs by construction.
#[inline]
fn interacts(i: usize, j: usize, d2: f64, h: &[f64], active: &[bool], support: f64) -> bool {
    if !(active[i] || active[j]) {
        return false;
    }
    let r = support * 0.5 * (h[i] + h[j]);
    d2 < r * r
}

/// One interacting pair `i < j` (indices into the particle arrays).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pair {
    /// First particle (smaller index).
    pub i: usize,
    /// Second particle.
    pub j: usize,
}

/// Pairs within the kernel support and, per particle, the pairs it belongs to.
#[derive(Clone, Debug, Default)]
pub struct PairList {
    /// All pairs, sorted by `(i, j)`.
    pub pairs: Vec<Pair>,
    /// CSR offsets: the pairs of particle `p` are `of[start[p]..start[p+1]]`.
    pub start: Vec<usize>,
    /// Pair indices per particle, increasing.
    pub of: Vec<usize>,
    /// Per particle `p`, how many of its pairs have `p` as their `j`: with
    /// the pairs sorted by `(i, j)` they come first in `of(p)` (their `i` is
    /// below `p`), the pairs with `p` as their `i` after them.
    pub lower: Vec<usize>,
}

impl PairList {
    /// All pairs `i < j` with `|r_i − r_j| < support · (h_i + h_j)/2`, skipping
    /// pairs where `active(i)` and `active(j)` are both false (ghost–ghost pairs).
    ///
    /// Each pair is found from its end with the larger `h` (the lower index on a
    /// tie), which lies within `support · h` of the other end, so a query
    /// reaches `support · h_i` instead of `support · max h`. The grid's cells
    /// are `support · h_max` wide (one ring of cells per query) unless the
    /// smoothing lengths differ by more than a factor 2; then they are
    /// `support · max(h_min, h_max/4)` wide, so the many small-`h` particles'
    /// queries visit few particles. The list is sorted by `(i, j)`, whatever
    /// the search.
    pub fn build<const D: usize>(
        exec: &Exec,
        pos: &[Vect<D>],
        h: &[f64],
        support: f64,
        active: &[bool],
    ) -> (Self, CellGrid<D>) {
        let n = pos.len();
        let hmax = h.iter().cloned().fold(0.0, f64::max);
        let hmin = h.iter().cloned().fold(f64::INFINITY, f64::min).min(hmax);
        let hcell = if hmax <= 2.0 * hmin {
            hmax
        } else {
            hmin.max(0.25 * hmax)
        };
        let grid = CellGrid::new(exec, pos, (support * hcell).max(1e-300));
        let (found, _, _) = exec.flat_map(n, |i, _: &mut (), v: &mut Vec<Pair>| {
            let hi = h[i];
            grid.for_each_within(pos, &pos[i], support * hi, |j, d2| {
                let owner = h[j] < hi || (h[j] == hi && j > i);
                if owner && j != i && interacts(i, j, d2, h, active, support) {
                    v.push(Pair {
                        i: i.min(j),
                        j: i.max(j),
                    });
                }
            });
        });
        // Counting sort by i, then each particle's partners by j.
        let mut start = vec![0usize; n + 1];
        for p in &found {
            start[p.i + 1] += 1;
        }
        for k in 0..n {
            start[k + 1] += start[k];
        }
        let mut fill = start.clone();
        let mut pairs = vec![Pair { i: 0, j: 0 }; found.len()];
        for p in &found {
            pairs[fill[p.i]] = *p;
            fill[p.i] += 1;
        }
        for i in 0..n {
            pairs[start[i]..start[i + 1]].sort_unstable_by_key(|p| p.j);
        }
        let list = Self::from_pairs(pairs, n);
        (list, grid)
    }

    /// CSR incidence from a pair list sorted by `(i, j)` with `i < j < n`
    /// (as [`PairList::build`] and [`Verlet::pairs`] make it).
    pub fn from_pairs(pairs: Vec<Pair>, n: usize) -> Self {
        let mut list = Self {
            pairs,
            ..Self::default()
        };
        list.index(n);
        list
    }

    /// Rebuilds the CSR incidence (`start`, `of`, `lower`) of [`PairList::pairs`]
    /// (sorted by `(i, j)`, `i < j < n`) in the list's own buffers, so that a
    /// list refilled every stage allocates nothing once they are large enough.
    fn index(&mut self, n: usize) {
        let pairs = &self.pairs;
        debug_assert!(pairs.iter().all(|p| p.i < p.j && p.j < n));
        debug_assert!(
            pairs
                .windows(2)
                .all(|w| (w[0].i, w[0].j) < (w[1].i, w[1].j))
        );
        let (start, lower, of) = (&mut self.start, &mut self.lower, &mut self.of);
        start.clear();
        start.resize(n + 1, 0);
        lower.clear();
        lower.resize(n, 0);
        for p in pairs {
            start[p.i + 1] += 1;
            start[p.j + 1] += 1;
            lower[p.j] += 1;
        }
        for k in 0..n {
            start[k + 1] += start[k];
        }
        // The offsets double as fill cursors (each `start[p]` advances to the
        // end of `p`'s run, which is where `p + 1`'s begins), shifted back after.
        // Every entry of `of` is written below: resized, not zeroed.
        of.resize(start[n], 0);
        for (k, p) in pairs.iter().enumerate() {
            of[start[p.i]] = k;
            start[p.i] += 1;
            of[start[p.j]] = k;
            start[p.j] += 1;
        }
        // Each `start[p]` now is the end of `p`'s run, the start of `p + 1`'s.
        for k in (1..=n).rev() {
            start[k] = start[k - 1];
        }
        start[0] = 0;
    }

    /// The pair indices of particle `p`.
    pub fn of(&self, p: usize) -> &[usize] {
        &self.of[self.start[p]..self.start[p + 1]]
    }

    /// Calls `f(k, j, sign)` for every pair `k` of particle `p` in the order of
    /// [`PairList::of`], with `(j, sign)` = [`PairList::other`]`(k, p)`: first
    /// the pairs with `p` as their `j` (sign −1), then those with `p` as their
    /// `i` (sign +1), each run without a branch on the side.
    #[inline(always)]
    pub fn for_each_of(&self, p: usize, mut f: impl FnMut(usize, usize, f64)) {
        let of = &self.of[self.start[p]..self.start[p + 1]];
        let (lo, hi) = of.split_at(self.lower[p].min(of.len()));
        for &k in lo {
            f(k, self.pairs[k].i, -1.0);
        }
        for &k in hi {
            f(k, self.pairs[k].j, 1.0);
        }
    }

    /// The other end of pair `k` seen from particle `p`, and the sign `+1` if `p`
    /// is the pair's `i` (the pair normal points away from `p`), `−1` otherwise.
    pub fn other(&self, k: usize, p: usize) -> (usize, f64) {
        let pr = self.pairs[k];
        if pr.i == p { (pr.j, 1.0) } else { (pr.i, -1.0) }
    }
}

/// Verlet-style candidate lists with a skin for moving particles: built once
/// by a cell search, then reused for as long as no particle can have come
/// within reach of a particle that is not among its candidates.
///
/// Particle `j` is a candidate of `i` (and `i` of `j`) when, at build time,
/// `|r_i − r_j| ≤ support · max(h_i, h_j) + skin`. That covers the kernel pairs
/// (`|r_ij| < support · (h_i + h_j)/2`) and the stencil queries of radius
/// `support · h_i` as long as every particle's drift since the build,
/// `m_i = |r_i − r_i⁰| + support · max(0, h_i − h_i⁰)`, stays within `skin/2`
/// (two particles close the gap by at most `m_i + m_j ≤ skin`); [`Verlet::valid`]
/// checks that. The pairs and stencils taken from the candidates are filtered
/// by the same distance tests (same arithmetic: `(r_j − r_i)²` against the same
/// radius) as the cell search, so they are exactly the sets
/// [`PairList::build`] and [`CellGrid::for_each_within`] give, in the same order.
#[derive(Clone, Debug, Default)]
pub struct Verlet {
    /// CSR offsets of `cand`.
    start: Vec<usize>,
    /// Candidates per particle, increasing, the particle itself excluded.
    cand: Vec<usize>,
    /// Positions at the build (flattened, `D` per particle).
    pos0: Vec<f64>,
    /// Smoothing lengths at the build.
    h0: Vec<f64>,
    /// Skin width.
    skin: f64,
    /// Kernel support factor.
    support: f64,
}

impl Verlet {
    /// The lists as numbers, for a checkpoint: `(start ++ cand, pos0 ++ h0 ++ [skin, support])`
    /// with the lengths `[n + 1, cand.len()]` first in the integers.
    pub fn to_words(&self) -> (Vec<u64>, Vec<f64>) {
        let mut ints = vec![self.start.len() as u64, self.cand.len() as u64];
        ints.extend(self.start.iter().map(|&x| x as u64));
        ints.extend(self.cand.iter().map(|&x| x as u64));
        let mut reals = self.pos0.clone();
        reals.extend(&self.h0);
        reals.extend([self.skin, self.support]);
        (ints, reals)
    }

    /// The lists written by [`Verlet::to_words`] for `n` particles in `d`
    /// dimensions; `None` if the numbers do not fit together.
    pub fn from_words(ints: &[u64], reals: &[f64], n: usize, d: usize) -> Option<Self> {
        let (&ns, &nc) = (ints.first()?, ints.get(1)?);
        let (ns, nc) = (ns as usize, nc as usize);
        if ns != n + 1 || ints.len() != 2 + ns + nc || reals.len() != n * d + n + 2 {
            return None;
        }
        let start: Vec<usize> = ints[2..2 + ns].iter().map(|&x| x as usize).collect();
        let cand: Vec<usize> = ints[2 + ns..].iter().map(|&x| x as usize).collect();
        let ok = start[0] == 0
            && start.windows(2).all(|w| w[0] <= w[1])
            && start[n] == nc
            && cand.iter().all(|&j| j < n);
        ok.then(|| Verlet {
            start,
            cand,
            pos0: reals[..n * d].to_vec(),
            h0: reals[n * d..n * d + n].to_vec(),
            skin: reals[n * d + n],
            support: reals[n * d + n + 1],
        })
    }

    /// Candidate lists of `pos` with smoothing lengths `h`, kernel support
    /// factor `support` and skin width `skin ≥ 0`.
    pub fn build<const D: usize>(
        exec: &Exec,
        pos: &[Vect<D>],
        h: &[f64],
        support: f64,
        skin: f64,
    ) -> Self {
        let n = pos.len();
        let hmax = h.iter().cloned().fold(0.0, f64::max);
        let hmin = h.iter().cloned().fold(f64::INFINITY, f64::min).min(hmax);
        let hcell = if hmax <= 2.0 * hmin {
            hmax
        } else {
            hmin.max(0.25 * hmax)
        };
        let grid = CellGrid::new(exec, pos, (support * hcell + skin).max(1e-300));
        // On the pool with smoothing lengths within a factor 2 (one ring of
        // cells for every query, whatever its radius up to support·h_max +
        // skin): each row on its own, the same set as the closure below.
        if exec.parallel(n) && hmax <= 2.0 * hmin {
            let (cand, start, _) = exec.flat_map(n, |i, _: &mut (), v: &mut Vec<usize>| {
                let base = v.len();
                let hi = h[i];
                let ri = support * hi + skin;
                // `j` is in row `i` when the closure would put it there: found
                // from `i` (h_j ≤ h_i, within support·h_i + skin) or from `j`
                // (h_i ≤ h_j, within support·h_j + skin; the same squared
                // distance, bit for bit, as `(r_i − r_j)²`).
                grid.for_each_within(pos, &pos[i], support * hmax + skin, |j, d2| {
                    let rj = support * h[j] + skin;
                    if j != i && ((h[j] <= hi && d2 <= ri * ri) || (hi <= h[j] && d2 <= rj * rj)) {
                        v.push(j);
                    }
                });
                v[base..].sort_unstable();
            });
            return Self {
                start,
                cand,
                pos0: pos.iter().flat_map(|p| p.iter().copied()).collect(),
                h0: h.to_vec(),
                skin,
                support,
            };
        }
        // From each i, the j within support·h_i + skin with h_j ≤ h_i (ties:
        // both directions); the symmetric closure then covers support·max h.
        let (found, _, _) = exec.flat_map(n, |i, _: &mut (), v: &mut Vec<(usize, usize)>| {
            let hi = h[i];
            grid.for_each_within(pos, &pos[i], support * hi + skin, |j, _| {
                if j != i && h[j] <= hi {
                    v.push((i, j));
                }
            });
        });
        let mut start = vec![0usize; n + 1];
        for &(i, j) in &found {
            start[i + 1] += 1;
            start[j + 1] += 1;
        }
        for k in 0..n {
            start[k + 1] += start[k];
        }
        let mut fill = start.clone();
        let mut cand = vec![0usize; start[n]];
        for &(i, j) in &found {
            cand[fill[i]] = j;
            fill[i] += 1;
            cand[fill[j]] = i;
            fill[j] += 1;
        }
        // Sort and deduplicate each row (a tie in h is found from both ends).
        let mut out = Vec::with_capacity(cand.len());
        let mut ostart = Vec::with_capacity(n + 1);
        ostart.push(0);
        for i in 0..n {
            let row = &mut cand[start[i]..start[i + 1]];
            row.sort_unstable();
            let mut last = usize::MAX;
            for &j in row.iter() {
                if j != last {
                    out.push(j);
                    last = j;
                }
            }
            ostart.push(out.len());
        }
        Self {
            start: ostart,
            cand: out,
            pos0: pos.iter().flat_map(|p| p.iter().copied()).collect(),
            h0: h.to_vec(),
            skin,
            support,
        }
    }

    /// Whether the lists still cover `pos`, `h` (same particle count, every
    /// drift `m_i ≤ 0.49 skin`, see the type's docs).
    pub fn valid<const D: usize>(&self, exec: &Exec, pos: &[Vect<D>], h: &[f64]) -> bool {
        if pos.len() != self.h0.len() || self.start.is_empty() {
            return false;
        }
        // A hair below skin/2, so that round-off in the distances cannot matter.
        let half = 0.49 * self.skin;
        let within_half = |i: usize, p: &Vect<D>, hi: f64| {
            let mut d2 = 0.0;
            for c in 0..D {
                let e = p[c] - self.pos0[i * D + c];
                d2 += e * e;
            }
            let grow = self.support * (hi - self.h0[i]).max(0.0);
            d2.sqrt() + grow <= half
        };
        if exec.parallel(pos.len()) {
            return exec.all(pos.len(), |i| within_half(i, &pos[i], h[i]));
        }
        pos.iter()
            .zip(h)
            .enumerate()
            .all(|(i, (p, &hi))| within_half(i, p, hi))
    }

    /// The candidates of particle `i`, increasing.
    pub fn of(&self, i: usize) -> &[usize] {
        &self.cand[self.start[i]..self.start[i + 1]]
    }

    /// The pair list of [`PairList::build`] (same pairs, same order): the
    /// candidates `j > i` with `|r_j − r_i|² < (support (h_i + h_j)/2)²`, skipping
    /// pairs of two inactive particles.
    pub fn pairs<const D: usize>(
        &self,
        exec: &Exec,
        pos: &[Vect<D>],
        h: &[f64],
        active: &[bool],
    ) -> PairList {
        let mut out = PairList::default();
        self.pairs_into(exec, pos, h, active, &mut out);
        out
    }

    /// [`Verlet::pairs`] into `out`, reusing its buffers (a list refilled
    /// every stage allocates nothing once they are large enough).
    pub fn pairs_into<const D: usize>(
        &self,
        exec: &Exec,
        pos: &[Vect<D>],
        h: &[f64],
        active: &[bool],
        out: &mut PairList,
    ) {
        let n = pos.len();
        if exec.parallel(n) {
            return self.pairs_into_pool(exec, pos, h, active, out);
        }
        let support = self.support;
        let row = |i: usize, v: &mut Vec<Pair>| {
            // The candidates are increasing: those above i form a tail.
            let cand = self.of(i);
            let above = cand.partition_point(|&j| j <= i);
            for &j in &cand[above..] {
                if interacts(i, j, (pos[j] - pos[i]).norm_squared(), h, active, support) {
                    v.push(Pair { i, j });
                }
            }
        };
        // Each pair is listed twice among the candidates: no regrowth.
        out.pairs.clear();
        out.pairs.reserve(self.cand.len() / 2);
        (0..n).for_each(|i| row(i, &mut out.pairs));
        out.index(n);
    }

    /// [`Verlet::pairs_into`] on the thread pool: each particle's row of
    /// pairs on its own, concatenated in particle order (the same list, bit
    /// for bit), then the incidence. (Building the incidence per particle as
    /// well, its pairs as `j` found by a binary search in the rows of its
    /// lower candidates, was slower on two threads than this sequential pass.)
    #[inline(never)]
    fn pairs_into_pool<const D: usize>(
        &self,
        exec: &Exec,
        pos: &[Vect<D>],
        h: &[f64],
        active: &[bool],
        out: &mut PairList,
    ) {
        let n = pos.len();
        let support = self.support;
        exec.flat_map_into(&mut out.pairs, n, |i, _: &mut (), v: &mut Vec<Pair>| {
            let cand = self.of(i);
            let above = cand.partition_point(|&j| j <= i);
            for &j in &cand[above..] {
                if interacts(i, j, (pos[j] - pos[i]).norm_squared(), h, active, support) {
                    v.push(Pair { i, j });
                }
            }
        });
        out.index(n);
    }

    /// Calls `f(j, r²)` for every particle `j ≠ i` with `|r_j − r_i|² ≤ radius²`,
    /// `radius ≤ support · h_i` (the set [`CellGrid::for_each_within`] gives
    /// around `r_i`, without `i` itself; the order is by index).
    pub fn for_each_within<const D: usize>(
        &self,
        pos: &[Vect<D>],
        i: usize,
        radius: f64,
        mut f: impl FnMut(usize, f64),
    ) {
        let r2 = radius * radius;
        for &j in self.of(i) {
            if let Some(d2) = within(pos, j, &pos[i], r2) {
                f(j, d2);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A deterministic pseudo-random sequence in [0, 1) (64-bit LCG) for the
    /// test clouds.
    fn lcg(seed: u64) -> impl FnMut() -> f64 {
        let mut s = seed;
        move || {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (s >> 11) as f64 / (1u64 << 53) as f64
        }
    }

    #[test]
    fn pairs_match_brute_force() {
        brute_force_check(0.02);
    }

    #[test]
    fn pairs_match_brute_force_widely_varying_h() {
        // h from 0.005 to 0.045: the fine-cell search with queries of several rings.
        brute_force_check(0.005);
        // A 1D Sod-like layout: spacing 1/1280 and 1/160, h = 2 × spacing.
        let mut pos = Vec::new();
        let mut h = Vec::new();
        for k in 0..640 {
            pos.push(Vect::<1>::new(-0.5 + (k as f64 + 0.5) / 1280.0));
            h.push(2.0 / 1280.0);
        }
        for k in 0..80 {
            pos.push(Vect::<1>::new((k as f64 + 0.5) / 160.0));
            h.push(2.0 / 160.0);
        }
        let n = pos.len();
        let (list, _) = PairList::build(&Exec::sequential(), &pos, &h, 2.0, &vec![true; n]);
        assert_eq!(list.pairs, brute_pairs(&pos, &h));
    }

    /// The candidate lists give exactly the cell search's pairs and stencil
    /// neighbours, in the same order, after the particles drifted by up to
    /// about skin/2, and say they are stale once one drifted further.
    #[test]
    fn verlet_lists_match_the_cell_search_until_they_are_stale() {
        let mut rnd = lcg(99);
        let n = 500;
        let pos0: Vec<Vect<2>> = (0..n).map(|_| Vect::<2>::new(rnd(), rnd())).collect();
        let h0: Vec<f64> = (0..n).map(|_| 0.01 + 0.03 * rnd()).collect();
        let active: Vec<bool> = (0..n).map(|i| i % 7 != 0).collect();
        let skin = 0.5 * 2.0 * 0.01;
        let v = Verlet::build(&Exec::sequential(), &pos0, &h0, 2.0, skin);
        let mut checked = 0;
        for step in 0..6 {
            // Drift of up to 0.42 skin per particle (position and h together).
            let a = 0.07 * step as f64 * skin;
            let pos: Vec<Vect<2>> = pos0
                .iter()
                .map(|p| p + Vect::<2>::new(a * (rnd() - 0.5), a * (rnd() - 0.5)))
                .collect();
            let h: Vec<f64> = h0.iter().map(|h| h + 0.25 * a * rnd()).collect();
            assert!(v.valid(&Exec::sequential(), &pos, &h), "step {step}");
            let (cell, grid) = PairList::build(&Exec::sequential(), &pos, &h, 2.0, &active);
            let verlet = v.pairs(&Exec::sequential(), &pos, &h, &active);
            assert_eq!(cell.pairs, verlet.pairs);
            assert_eq!((cell.start, cell.of), (verlet.start, verlet.of));
            for i in 0..n {
                let mut a = Vec::new();
                grid.for_each_within(&pos, &pos[i], 2.0 * h[i], |j, d2| {
                    if j != i {
                        a.push((j, d2));
                    }
                });
                a.sort_by_key(|x| x.0);
                let mut b = Vec::new();
                v.for_each_within(&pos, i, 2.0 * h[i], |j, d2| b.push((j, d2)));
                assert_eq!(a, b);
                checked += a.len();
            }
        }
        assert!(checked > 10_000, "{checked}");
        // One particle past half the skin: stale.
        let mut pos = pos0.clone();
        pos[3][0] += 0.51 * skin;
        assert!(!v.valid(&Exec::sequential(), &pos, &h0));
        let mut h = h0.clone();
        h[5] += 0.26 * skin;
        assert!(!v.valid(&Exec::sequential(), &pos0, &h));
        assert!(!v.valid(&Exec::sequential(), &pos0[1..], &h0[1..]));
    }

    /// Above the parallel threshold the candidate rows and the pair list are
    /// built per particle on the pool (the pair incidence by one pass over
    /// them): the same lists and incidence, bit for bit, as on one thread and
    /// as the cell search, for nearly uniform and for widely varying smoothing
    /// lengths.
    #[test]
    fn verlet_lists_and_pairs_are_the_same_on_one_and_two_threads() {
        let mut rnd = lcg(7);
        let n = crate::solver::exec::MIN_PARALLEL + 904;
        let pos: Vec<Vect<2>> = (0..n).map(|_| Vect::<2>::new(rnd(), rnd())).collect();
        let active: Vec<bool> = (0..n).map(|i| i % 11 != 0).collect();
        for spread in [0.5, 3.0] {
            let h: Vec<f64> = (0..n).map(|_| 0.006 * (1.0 + spread * rnd())).collect();
            let on = |k: usize| {
                let exec = Exec::with_threads(k).unwrap();
                let v = Verlet::build(&exec, &pos, &h, 2.0, 0.004);
                let p = v.pairs(&exec, &pos, &h, &active);
                (v.to_words(), p.pairs, p.start, p.of, p.lower)
            };
            let (a, b) = (on(1), on(2));
            assert_eq!(a, b, "spread {spread}");
            let (cell, _) = PairList::build(&Exec::sequential(), &pos, &h, 2.0, &active);
            assert_eq!((cell.pairs, cell.start, cell.of), (b.1, b.2, b.3));
            assert_eq!(cell.lower, b.4);
        }
    }

    /// Every pair within the support `2 h_ij`, by testing all pairs.
    fn brute_pairs<const D: usize>(pos: &[Vect<D>], h: &[f64]) -> Vec<Pair> {
        let n = pos.len();
        let mut brute = Vec::new();
        for i in 0..n {
            for j in i + 1..n {
                let r = 2.0 * 0.5 * (h[i] + h[j]);
                if (pos[i] - pos[j]).norm_squared() < r * r {
                    brute.push(Pair { i, j });
                }
            }
        }
        brute
    }

    fn brute_force_check(h0: f64) {
        // A deterministic pseudo-random 2D cloud with variable h.
        let mut rnd = lcg(12345);
        let n = 400;
        let pos: Vec<Vect<2>> = (0..n).map(|_| Vect::<2>::new(rnd(), rnd() * 0.5)).collect();
        let h: Vec<f64> = (0..n).map(|_| h0 + 0.04 * rnd()).collect();
        let active = vec![true; n];
        let (list, _) = PairList::build(&Exec::sequential(), &pos, &h, 2.0, &active);
        assert_eq!(list.pairs, brute_pairs(&pos, &h));
        for p in 0..n {
            for &k in list.of(p) {
                let pr = list.pairs[k];
                assert!(pr.i == p || pr.j == p);
            }
            // `for_each_of` visits `of(p)` in order with `other`'s values.
            let mut seen = Vec::new();
            list.for_each_of(p, |k, j, sg| seen.push((k, j, sg)));
            let want: Vec<(usize, usize, f64)> = list
                .of(p)
                .iter()
                .map(|&k| {
                    let (j, sg) = list.other(k, p);
                    (k, j, sg)
                })
                .collect();
            assert_eq!(seen, want, "particle {p}");
        }
    }
}
