//! Scalar and vector types of the crate, with the spatial dimension as a type alias.
//!
//! Every module writes its arithmetic in terms of [`Real`], [`Vector`] and [`DIM`], so a
//! three-dimensional build is a second manifest over the same sources that swaps this module,
//! not a rewrite.

/// Floating-point type of every physical quantity.
pub type Real = f64;

/// Number of spatial dimensions of this build.
pub const DIM: usize = 2;

/// A point or a vector in space.
pub type Vector = nalgebra::SVector<Real, DIM>;

/// A `DIM x DIM` matrix (kernel-gradient correction, moment matrices).
pub type Matrix = nalgebra::SMatrix<Real, DIM, DIM>;

/// Builds a vector from its components.
#[inline]
pub fn vector(x: Real, y: Real) -> Vector {
    Vector::new(x, y)
}

/// The vector turned a quarter turn counter-clockwise: `(x, y) -> (-y, x)`.
#[inline]
pub fn perp(v: &Vector) -> Vector {
    Vector::new(-v.y, v.x)
}

/// The z-component of the 2D cross product `a x b`.
#[inline]
pub fn cross(a: &Vector, b: &Vector) -> Real {
    a.x * b.y - a.y * b.x
}
