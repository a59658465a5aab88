//! The square particle lattice `origin + ((i + 1/2) dx, (j + 1/2) dx)` and point-in-region tests.

use super::{FluidRegion, GeometryError};
use crate::math::{Real, Vector};

/// Largest number of lattice points one bounding box may span before generation refuses it.
pub const MAX_LATTICE_POINTS: u64 = 200_000_000;

/// The lattice of particle centres.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Lattice {
    /// Lattice origin: particles sit at `origin + ((i + 1/2) dx, (j + 1/2) dx)`.
    pub origin: Vector,
    /// Spacing.
    pub dx: Real,
}

/// An inclusive range of lattice indices in both directions.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct IndexBox {
    /// Lowest `i`.
    pub i0: i64,
    /// Highest `i`.
    pub i1: i64,
    /// Lowest `j`.
    pub j0: i64,
    /// Highest `j`.
    pub j1: i64,
}

impl IndexBox {
    /// Number of lattice points in the box.
    pub fn count(&self) -> u64 {
        if self.i1 < self.i0 || self.j1 < self.j0 {
            return 0;
        }
        let ni = (self.i1 - self.i0 + 1) as u64;
        let nj = (self.j1 - self.j0 + 1) as u64;
        ni.saturating_mul(nj)
    }

    /// Lattice indices, row by row (`j` outer, `i` inner).
    pub fn iter(&self) -> impl Iterator<Item = (i64, i64)> + '_ {
        (self.j0..=self.j1).flat_map(move |j| (self.i0..=self.i1).map(move |i| (i, j)))
    }
}

impl Lattice {
    /// Position of lattice point `(i, j)`.
    pub fn point(&self, i: i64, j: i64) -> Vector {
        self.origin + Vector::new((i as Real + 0.5) * self.dx, (j as Real + 0.5) * self.dx)
    }

    /// Indices of the lattice points within one coordinate interval `[lo, hi]` (inclusive up to a
    /// round-off of `1e-9 dx`).
    fn range(&self, lo: Real, hi: Real, origin: Real) -> (i64, i64) {
        let eps = 1e-9;
        let a = ((lo - origin) / self.dx - 0.5 - eps).ceil();
        let b = ((hi - origin) / self.dx - 0.5 + eps).floor();
        let clamp = |v: Real| v.clamp(-(1i64 << 52) as Real, (1i64 << 52) as Real) as i64;
        (clamp(a), clamp(b))
    }

    /// The lattice points of the box `[min, max]`, refusing boxes beyond [`MAX_LATTICE_POINTS`].
    pub fn index_box(
        &self,
        min: Vector,
        max: Vector,
        what: &str,
    ) -> Result<IndexBox, GeometryError> {
        let (i0, i1) = self.range(min.x, max.x, self.origin.x);
        let (j0, j1) = self.range(min.y, max.y, self.origin.y);
        let b = IndexBox { i0, i1, j0, j1 };
        let count = b.count();
        if count > MAX_LATTICE_POINTS {
            return Err(GeometryError::TooManyLatticePoints {
                what: what.to_string(),
                count,
            });
        }
        Ok(b)
    }
}

/// Whether `p` lies in the region (rectangle inclusive; polygon by the crossing rule).
pub(crate) fn region_contains(region: &FluidRegion, p: &Vector) -> bool {
    match region {
        FluidRegion::Rectangle { min, max } => {
            p.x >= min.x && p.x <= max.x && p.y >= min.y && p.y <= max.y
        }
        FluidRegion::Polygon(points) => polygon_contains(points, p),
    }
}

/// Crossing-number point-in-polygon test (either orientation).
pub(crate) fn polygon_contains(points: &[Vector], p: &Vector) -> bool {
    let n = points.len();
    if n < 3 {
        return false;
    }
    let mut inside = false;
    let mut j = n - 1;
    for i in 0..n {
        let (a, b) = (points[i], points[j]);
        if (a.y > p.y) != (b.y > p.y) {
            let x = a.x + (p.y - a.y) * (b.x - a.x) / (b.y - a.y);
            if p.x < x {
                inside = !inside;
            }
        }
        j = i;
    }
    inside
}

/// Signed area of a polygon (positive counter-clockwise).
pub(crate) fn polygon_area(points: &[Vector]) -> Real {
    let n = points.len();
    let mut area = 0.0;
    for i in 0..n {
        let a = points[i];
        let b = points[(i + 1) % n];
        area += a.x * b.y - b.x * a.y;
    }
    0.5 * area
}

/// Bounding box of a region.
pub(crate) fn region_bounds(region: &FluidRegion) -> (Vector, Vector) {
    match region {
        FluidRegion::Rectangle { min, max } => (*min, *max),
        FluidRegion::Polygon(points) => bounds(points.iter()),
    }
}

/// Bounding box of a set of points (inverted infinite box when empty).
pub(crate) fn bounds<'a>(points: impl Iterator<Item = &'a Vector>) -> (Vector, Vector) {
    let mut lo = Vector::repeat(Real::INFINITY);
    let mut hi = Vector::repeat(Real::NEG_INFINITY);
    for p in points {
        lo = lo.inf(p);
        hi = hi.sup(p);
    }
    (lo, hi)
}
