//! Cell-linked neighbour search and per-point neighbour lists with cached kernel values.
//!
//! The grid's cells are one kernel support wide, so the neighbours of a point lie in the 3 x 3
//! block of cells around it. Fluid particles, dummies, mirror points and edge points all query
//! the same grid.

use crate::kernel::Kernel;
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

/// Neighbour lists of a set of query points, in CSR layout, with the kernel data of each pair.
///
/// For pair `k` of point `i`: `rij[k] = x_i - r_j`, `w[k] = W(|rij|)`, `gw[k] = grad_i W`.
#[derive(Clone, Debug, Default)]
pub struct Pairs {
    /// `offsets[i]..offsets[i + 1]` are the pairs of point `i`.
    pub offsets: Vec<usize>,
    /// Neighbour particle index.
    pub j: Vec<u32>,
    /// `x_i - r_j`.
    pub rij: Vec<Vector>,
    /// `|x_i - r_j|`.
    pub r: Vec<Real>,
    /// `W(|x_i - r_j|)`.
    pub w: Vec<Real>,
    /// Gradient of `W` with respect to `x_i`.
    pub gw: Vec<Vector>,
}

impl Pairs {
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

    /// Builds the lists of `points` against the particles at `positions` held in `grid`.
    ///
    /// `accept(i, j)` selects particle `j` as a neighbour of point `i` (use it to drop the point
    /// itself, inactive dummies, or whole kinds). Pairs are ordered by particle index, so the
    /// lists do not depend on the thread count.
    pub fn build<K: Kernel>(
        points: &[Vector],
        positions: &[Vector],
        grid: &CellGrid,
        kernel: &K,
        accept: impl Fn(usize, usize) -> bool + Sync,
    ) -> Self {
        let support = kernel.support();
        let s2 = support * support;
        // Points are processed in chunks, each chunk filling its own arrays (kernel values
        // included) with one scratch list reused from point to point; the chunks are then
        // concatenated in order.
        let chunks: Vec<Pairs> = points
            .par_chunks(CHUNK_POINTS)
            .enumerate()
            .map(|(c, chunk)| {
                let base = c * CHUNK_POINTS;
                let guess = chunk.len() * 32;
                let mut out = Pairs {
                    offsets: Vec::with_capacity(chunk.len()),
                    j: Vec::with_capacity(guess),
                    rij: Vec::with_capacity(guess),
                    r: Vec::with_capacity(guess),
                    w: Vec::with_capacity(guess),
                    gw: Vec::with_capacity(guess),
                };
                let mut list: Vec<(u32, Vector, Real)> = Vec::with_capacity(64);
                for (k, x) in chunk.iter().enumerate() {
                    let i = base + k;
                    list.clear();
                    grid.for_each_candidate(x, |j| {
                        let d = x - positions[j];
                        let r2 = d.norm_squared();
                        if r2 < s2 && accept(i, j) {
                            list.push((j as u32, d, r2.sqrt()));
                        }
                    });
                    list.sort_unstable_by_key(|e| e.0);
                    // Here `offsets` holds the number of pairs of each point of the chunk.
                    out.offsets.push(list.len());
                    for &(j, d, r) in &list {
                        out.j.push(j);
                        out.rij.push(d);
                        out.r.push(r);
                        out.w.push(kernel.w(r));
                        out.gw.push(kernel.grad(&d, r));
                    }
                }
                out
            })
            .collect();
        let total: usize = chunks.iter().map(|c| c.j.len()).sum();
        let mut out = Pairs {
            offsets: Vec::with_capacity(points.len() + 1),
            j: Vec::with_capacity(total),
            rij: Vec::with_capacity(total),
            r: Vec::with_capacity(total),
            w: Vec::with_capacity(total),
            gw: Vec::with_capacity(total),
        };
        out.offsets.push(0);
        for c in chunks {
            for n in c.offsets {
                let last = out.offsets.last().copied().unwrap_or(0);
                out.offsets.push(last + n);
            }
            out.j.extend_from_slice(&c.j);
            out.rij.extend_from_slice(&c.rij);
            out.r.extend_from_slice(&c.r);
            out.w.extend_from_slice(&c.w);
            out.gw.extend_from_slice(&c.gw);
        }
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
