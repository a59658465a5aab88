//! Free-surface detection: the divergence of position, refined by the scan of Marrone et al.
//! (2010) where the support is only partly cut.

use crate::math::{perp, Real, Vector};
use crate::neighbours::Pairs;
use rayon::prelude::*;

/// Above this divergence of position (2 inside a full 2D support) a particle away from walls is
/// interior without further test.
pub const SCAN_UPPER: Real = 1.9;

/// Flags the free-surface particles.
///
/// A particle is on the free surface when `div r_i < threshold` (the default 1.5 flags the top
/// row of a still tank and nothing below it). Between `threshold` and [`SCAN_UPPER`] its support is
/// partly empty, and a particle there is on the surface when the umbrella-shaped region outside
/// it, along the outward normal `n = -grad C / |grad C|`, holds no neighbour (fluid or dummy): no
/// `j` within `sqrt(2) h` with `|n_perp . r_ji| + |n . r_ji| < h` and `n . r_ji > 0`, and none
/// farther out within `h` of the point `r_i + h n` (Marrone et al. 2010). Particles with a dummy
/// neighbour are scanned whatever their divergence of position: the tip of a surge front on a
/// floor has a quarter of its support empty, but the dummies below keep its divergence of
/// position near 2. (Scanning every interior particle instead flags some of a disordered bulk.)
/// `n_fluid` separates fluid (`j < n_fluid`) from dummy neighbours in `pairs`.
///
/// With `interior_eigenvalue > 0`, a particle at or above `threshold` whose moment matrix
/// `B_i = -sum_j V r_ij (x) grad_i W_ij` (the matrix Eq. 3 inverts; `tr B_i = div r_i`) has a
/// smallest eigenvalue (`moment_eigenvalue[i]`, from [`crate::operators::correction_matrices`])
/// above it is interior without the scan: its support is full in every
/// direction (Marrone et al. 2010 use 0.75). The scan alone flags particles of a disordered bulk
/// that happen to have a gap of about `h` on one side, and their `p = 0` is a hole in the
/// pressure field; near a wall the dummies fill the support, so the gate is what keeps such
/// particles of the bottom layer interior. 0 disables the gate.
pub fn detect(
    pairs: &Pairs,
    div_r: &[Real],
    threshold: Real,
    interior_eigenvalue: Real,
    moment_eigenvalue: &[Real],
    h: Real,
    n_fluid: usize,
) -> Vec<bool> {
    (0..div_r.len())
        .into_par_iter()
        .map(|i| {
            let d = div_r[i];
            if d < threshold {
                return true;
            }
            if d >= SCAN_UPPER && pairs.range(i).all(|k| (pairs.j[k] as usize) < n_fluid) {
                return false;
            }
            if interior_eigenvalue > 0.0 && moment_eigenvalue[i] > interior_eigenvalue {
                return false;
            }
            // grad C_i = sum_j V grad_i W_ij points into the fluid.
            let mut grad_c = Vector::zeros();
            for k in pairs.range(i) {
                grad_c += pairs.gw(i, k);
            }
            let norm = grad_c.norm();
            if !(norm > 0.0) {
                return true;
            }
            let n = -grad_c / norm;
            let t = perp(&n);
            let s2h = std::f64::consts::SQRT_2 * h;
            let occupied = pairs.range(i).any(|k| {
                let r_ji = -pairs.rij(i, k);
                let r = pairs.r(i, k);
                if r < s2h {
                    let a = n.dot(&r_ji);
                    a > 0.0 && t.dot(&r_ji).abs() + a < h
                } else {
                    (r_ji - n * h).norm() < h
                }
            });
            !occupied
        })
        .collect()
}
