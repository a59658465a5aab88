//! Smoothing kernels behind a small trait, one file per kernel, each with its normalisation.

mod wendland;

pub use wendland::WendlandC2;

use crate::math::{Real, Vector};

/// A radially symmetric smoothing kernel `W(r, h)` with compact support.
pub trait Kernel: Send + Sync {
    /// Smoothing length `h` in metres.
    fn h(&self) -> Real;
    /// Radius of the support in metres (`2h` for the Wendland kernels).
    fn support(&self) -> Real;
    /// Kernel value at distance `r` (1/m^DIM). Zero outside the support.
    fn w(&self, r: Real) -> Real;
    /// Radial derivative `dW/dr` at distance `r` (1/m^(DIM+1)); non-positive, zero outside the support.
    fn dw_dr(&self, r: Real) -> Real;

    /// `(dW/dr) / r`, the factor of `rij` in [`Kernel::grad`]; zero for coincident points
    /// (`r` at most `h` times the machine epsilon), whose gradient is set to zero.
    #[inline]
    fn grad_factor(&self, r: Real) -> Real {
        if r <= Real::EPSILON * self.h() {
            0.0
        } else {
            self.dw_dr(r) / r
        }
    }

    /// Gradient of `W(|r_ij|)` with respect to `r_i`, where `rij = r_i - r_j` and `r = |rij|`:
    /// `rij` times [`Kernel::grad_factor`].
    #[inline]
    fn grad(&self, rij: &Vector, r: Real) -> Vector {
        rij * self.grad_factor(r)
    }
}
