//! Cell-linked neighbour search and per-point neighbour lists.
//!
//! The grid's cells are one kernel support wide, so the neighbours of a point lie in the 3 x 3
//! block of cells around it. Fluid particles, dummies, mirror points and edge points all query
//! the same grid.

use crate::kernel::{Kernel, WendlandC2};
use crate::math::{Real, Vector};
use rayon::prelude::*;

/// A uniform grid of cells with the particles sorted by cell (counting sort).
#[derive(Clone, Debug, Default)]
pub struct CellGrid {
    origin: Vector,
    cell: Real,
    nx: usize,
    ny: usize,
    /// `start[c]..start[c + 1]` indexes `sorted` for the particles of cell `c`.
    start: Vec<u32>,
    sorted: Vec<u32>,
}

impl CellGrid {
    /// Bins `positions` into square cells of side `cell` covering their bounding box.
    pub fn build(positions: &[Vector], cell: Real) -> Self {
        let mut lo = Vector::repeat(Real::INFINITY);
        let mut hi = Vector::repeat(Real::NEG_INFINITY);
        for p in positions {
            lo = lo.inf(p);
            hi = hi.sup(p);
        }
        if positions.is_empty() {
            lo = Vector::zeros();
            hi = Vector::zeros();
        }
        let origin = lo - Vector::repeat(cell);
        let nx = (((hi.x - origin.x) / cell).floor() as usize + 2).max(1);
        let ny = (((hi.y - origin.y) / cell).floor() as usize + 2).max(1);
        let cell_of: Vec<u32> = positions
            .par_iter()
            .map(|p| {
                let cx = ((p.x - origin.x) / cell) as usize;
                let cy = ((p.y - origin.y) / cell) as usize;
                (cy.min(ny - 1) * nx + cx.min(nx - 1)) as u32
            })
            .collect();
        let mut start = vec![0u32; nx * ny + 1];
        for &c in &cell_of {
            start[c as usize + 1] += 1;
        }
        for c in 0..nx * ny {
            start[c + 1] += start[c];
        }
        let mut fill = start.clone();
        let mut sorted = vec![0u32; positions.len()];
        for (i, &c) in cell_of.iter().enumerate() {
            sorted[fill[c as usize] as usize] = i as u32;
            fill[c as usize] += 1;
        }
        Self {
            origin,
            cell,
            nx,
            ny,
            start,
            sorted,
        }
    }

    /// Particle indices in cell order (row-major): the order used to reorder for locality.
    pub fn cell_order(&self) -> &[u32] {
        &self.sorted
    }

    /// Calls `f(j)` for every particle in the 3 x 3 cells around `x` (a superset of those within
    /// one cell width of `x`).
    #[inline]
    pub fn for_each_candidate(&self, x: &Vector, mut f: impl FnMut(usize)) {
        let fx = (x.x - self.origin.x) / self.cell;
        let fy = (x.y - self.origin.y) / self.cell;
        if !(fx.is_finite() && fy.is_finite()) {
            return;
        }
        // Far outside the grid the casts saturate at the ends of i64; the neighbouring cells
        // are then taken with saturating arithmetic and the ranges come out empty.
        let cx = fx.floor() as i64;
        let cy = fy.floor() as i64;
        for yy in cy.saturating_sub(1).max(0)..=cy.saturating_add(1).min(self.ny as i64 - 1) {
            let x0 = cx.saturating_sub(1).max(0);
            let x1 = cx.saturating_add(1).min(self.nx as i64 - 1);
            if x0 > x1 {
                continue;
            }
            let row = yy as usize * self.nx;
            let a = self.start[row + x0 as usize] as usize;
            let b = self.start[row + x1 as usize + 1] as usize;
            for &j in &self.sorted[a..b] {
                f(j as usize);
            }
        }
    }
}

/// Query points per parallel task of [`Pairs::build`].
const CHUNK_POINTS: usize = 256;

/// Neighbour lists of a set of query points, in CSR layout.
///
/// For pair `k` of point `i`: `j[k]` the neighbour, `w[k] = W(|x_i - r_j|)`; [`Pairs::rij`],
/// [`Pairs::r`] and [`Pairs::gw`] give `x_i - r_j`, its length and `grad_i W`, computed from the
/// points and positions the list was built from (which it borrows, so they cannot change
/// while it lives) and, for `grad_i W`, the kernel (kept). A pair takes 12 bytes (4 + 8), or 4
/// without the kernel values ([`Pairs::build_gradients`], for the fluid particles' list, the
/// largest of a step, whose kernel values only the kernel sums need: `W(r)` gives them bit for
/// bit), and a point 8 bytes of offset.
#[derive(Clone, Debug, Default)]
pub struct Pairs<'a, K: Kernel + Clone = WendlandC2> {
    /// `offsets[i]..offsets[i + 1]` are the pairs of point `i`.
    pub offsets: Vec<usize>,
    /// Neighbour particle index.
    pub j: Vec<u32>,
    /// `W(|x_i - r_j|)`; empty for lists built by [`Pairs::build_gradients`].
    pub w: Vec<Real>,
    /// The kernel the list was built with.
    kernel: K,
    /// The query points `x_i`.
    points: &'a [Vector],
    /// The particle positions `r_j`.
    positions: &'a [Vector],
}

impl<'a, K: Kernel + Clone> Pairs<'a, K> {
    /// Number of query points.
    pub fn len(&self) -> usize {
        self.offsets.len().saturating_sub(1)
    }

    /// True when there are no query points.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Pair index range of point `i`.
    #[inline]
    pub fn range(&self, i: usize) -> std::ops::Range<usize> {
        self.offsets[i]..self.offsets[i + 1]
    }

    /// `x_i - r_j` of pair `k` of point `i` (`k` in [`Pairs::range`]`(i)`).
    #[inline]
    pub fn rij(&self, i: usize, k: usize) -> Vector {
        debug_assert!(self.range(i).contains(&k));
        self.points[i] - self.positions[self.j[k] as usize]
    }

    /// `|x_i - r_j|` of pair `k` of point `i`.
    #[inline]
    pub fn r(&self, i: usize, k: usize) -> Real {
        self.rij(i, k).norm_squared().sqrt()
    }

    /// Gradient of `W` with respect to `x_i` of pair `k` of point `i`: [`Kernel::grad`] of
    /// [`Pairs::rij`] and [`Pairs::r`], bit for bit, evaluated at each call (reading a stored
    /// factor instead took 8 more bytes a pair and was not faster).
    #[inline]
    pub fn gw(&self, i: usize, k: usize) -> Vector {
        let d = self.rij(i, k);
        d * self.kernel.grad_factor(d.norm_squared().sqrt())
    }

    /// Builds the lists of `points` against the particles at `positions` held in `grid`.
    ///
    /// `accept(i, j)` selects particle `j` as a neighbour of point `i` (use it to drop the point
    /// itself, inactive dummies, or whole kinds). Pairs are ordered by particle index, so the
    /// lists do not depend on the thread count.
    pub fn build(
        points: &'a [Vector],
        positions: &'a [Vector],
        grid: &CellGrid,
        kernel: &K,
        accept: impl Fn(usize, usize) -> bool + Sync,
    ) -> Self {
        Self::build_with(points, positions, grid, kernel, accept, true)
    }

    /// As [`Pairs::build`] without the kernel values: [`Pairs::w`] is left empty, which saves
    /// 8 of a pair's 12 bytes.
    pub fn build_gradients(
        points: &'a [Vector],
        positions: &'a [Vector],
        grid: &CellGrid,
        kernel: &K,
        accept: impl Fn(usize, usize) -> bool + Sync,
    ) -> Self {
        Self::build_with(points, positions, grid, kernel, accept, false)
    }

    /// Whether the list holds the kernel values [`Pairs::w`] (not one of
    /// [`Pairs::build_gradients`]).
    pub fn has_kernel_values(&self) -> bool {
        self.w.len() == self.j.len()
    }

    fn build_with(
        points: &'a [Vector],
        positions: &'a [Vector],
        grid: &CellGrid,
        kernel: &K,
        accept: impl Fn(usize, usize) -> bool + Sync,
        with_w: bool,
    ) -> Self {
        let support = kernel.support();
        let s2 = support * support;
        // First pass, per chunk of points in parallel: the sorted neighbour indices of each
        // point (4 bytes a pair, the only data copied afterwards) and their counts.
        let lists: Vec<(Vec<usize>, Vec<u32>)> = points
            .par_chunks(CHUNK_POINTS)
            .enumerate()
            .map(|(c, chunk)| {
                let base = c * CHUNK_POINTS;
                let mut counts = Vec::with_capacity(chunk.len());
                let mut js: Vec<u32> = Vec::with_capacity(chunk.len() * 32);
                for (k, x) in chunk.iter().enumerate() {
                    let i = base + k;
                    let from = js.len();
                    grid.for_each_candidate(x, |j| {
                        if (x - positions[j]).norm_squared() < s2 && accept(i, j) {
                            js.push(j as u32);
                        }
                    });
                    js[from..].sort_unstable();
                    counts.push(js.len() - from);
                }
                (counts, js)
            })
            .collect();
        let mut offsets = Vec::with_capacity(points.len() + 1);
        offsets.push(0usize);
        for (counts, _) in &lists {
            for &n in counts {
                offsets.push(offsets.last().copied().unwrap_or(0) + n);
            }
        }
        let total = *offsets.last().unwrap_or(&0);
        let mut out = Pairs {
            offsets,
            j: Vec::with_capacity(total),
            w: Vec::new(),
            kernel: kernel.clone(),
            points,
            positions,
        };
        for (_, js) in &lists {
            out.j.extend_from_slice(js);
        }
        if !with_w {
            return out;
        }
        // Second pass: each chunk fills its own range of the kernel values.
        out.w = vec![0.0; total];
        let mut parts = Vec::with_capacity(lists.len());
        let mut w = &mut out.w[..];
        for (c, (_, js)) in lists.iter().enumerate() {
            let (part, rest) = w.split_at_mut(js.len());
            w = rest;
            parts.push((c, js, part));
        }
        let offsets = &out.offsets;
        parts.into_par_iter().for_each(|(c, js, w)| {
            let base = c * CHUNK_POINTS;
            let first = offsets[base];
            let end = (base + CHUNK_POINTS).min(points.len());
            for i in base..end {
                let x = points[i];
                for k in offsets[i] - first..offsets[i + 1] - first {
                    // The same difference as `Pairs::rij` forms.
                    let d = x - positions[js[k] as usize];
                    w[k] = kernel.w(d.norm_squared().sqrt());
                }
            }
        });
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A query point far outside the grid (a wall moved a long way by a huge prescribed speed,
    /// found by the C-API fuzzer) finds nothing instead of overflowing the cell index.
    #[test]
    fn far_query_points_find_nothing() {
        let points = [Vector::new(0.0, 0.0), Vector::new(0.1, 0.05)];
        let grid = CellGrid::build(&points, 0.05);
        for x in [
            Vector::new(1e300, 1e300),
            Vector::new(-1e300, 3.0),
            Vector::new(0.0, 1e19),
            Vector::new(-1e19, -1e19),
        ] {
            let mut found = 0;
            grid.for_each_candidate(&x, |_| found += 1);
            assert_eq!(found, 0, "{x:?}");
        }
        let mut found = 0;
        grid.for_each_candidate(&Vector::new(0.05, 0.0), |_| found += 1);
        assert_eq!(found, 2);
    }
}
