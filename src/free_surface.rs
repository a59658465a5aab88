//! Free-surface detection by the divergence of position.

use crate::math::Real;

/// Flags fluid particle `i` as free surface when `div r_i < threshold` (2 inside a full 2D
/// support; the default threshold 1.5 flags the top row of a still tank and nothing below it).
pub fn detect(div_r: &[Real], threshold: Real) -> Vec<bool> {
    div_r.iter().map(|&d| d < threshold).collect()
}
