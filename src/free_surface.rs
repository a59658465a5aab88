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
    crate::pool::par_range(div_r.len())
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
            umbrella_empty(pairs, i, h, 0.0)
        })
        .collect()
}

/// The scan of [`detect`] at fluid particle `i`: true when the umbrella-shaped region outside
/// it, along the outward normal `n = -grad C / |grad C|`, holds no neighbour (fluid or dummy),
/// or when its neighbours leave no normal (`grad C = 0`, a particle alone). A neighbour counts
/// as outside only when it lies more than `level` out along `n` (0 in [`detect`]).
///
/// Marrone et al. (2010) centre the region's lower part, within `sqrt(2) h`, on `T = r_i + h n`:
/// the square `|n . r_jT| + |n_perp . r_jT| < h`, whose lower corner is `r_i`. The region here
/// is the triangle `|n_perp . r_ji| + n . r_ji < h` based at `r_i` itself, which also holds the
/// neighbours just beside `i` along the surface; the shipped cases were validated with it.
fn umbrella_empty(pairs: &Pairs, i: usize, h: Real, level: Real) -> bool {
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
            a > level && t.dot(&r_ji).abs() + a < h
        } else {
            (r_ji - n * h).norm() < h
        }
    });
    !occupied
}

/// Keeps on the free surface only the flagged particles that a chain of flagged fluid
/// neighbours links to a particle open to the air: one that both of [`detect`]'s tests flag, a
/// divergence of position below `threshold` and a scan that finds no neighbour in the region
/// outside it along its outward normal (a neighbour level with it to round-off, `1e-9 h`, as in
/// a lattice's top row, is beside it, not outside), or one with no fluid neighbour at all (a
/// drop, a particle alone on a wall).
///
/// Wherever the free surface is open to the air its particles' supports are about half empty
/// and the region outside them is. A flagged cluster that no such particle reaches lies inside
/// the water: particles the scan alone flagged in a full support (a gap of a disordered bulk),
/// or particles of a thinned patch whose divergence of position fell below the threshold while
/// water still surrounds them. Their `p = 0` is a hole in the pressure field: on the dam
/// break's far wall one such particle 5 mm from the corner, 0.2 m under the water, in a patch
/// at 0.87 of the full kernel sum, pulled the sensors from 0.8 to 0.2 rho g d for several
/// steps, and the water that fell meanwhile came back as a spike of 1.5-5 rho g d. A void that
/// small under a head of water is no free surface either: the air in it would be at the
/// pressure of the water around it.
///
/// `pairs` must list, for each fluid particle, its neighbours (fluid `j < n_fluid` and dummy),
/// as [`detect`] reads them.
pub fn connected_to_open_surface(
    pairs: &Pairs,
    div_r: &[Real],
    threshold: Real,
    flags: &[bool],
    h: Real,
    n_fluid: usize,
) -> Vec<bool> {
    let fluid_neighbours = |i: usize| {
        pairs
            .range(i)
            .map(move |k| pairs.j[k] as usize)
            .filter(|&j| j < n_fluid)
    };
    let mut kept: Vec<bool> = crate::pool::par_range(flags.len())
        .map(|i| {
            flags[i]
                && (fluid_neighbours(i).next().is_none()
                    || (div_r[i] < threshold && umbrella_empty(pairs, i, h, 1e-9 * h)))
        })
        .collect();
    let mut stack: Vec<usize> = (0..flags.len()).filter(|&i| kept[i]).collect();
    while let Some(i) = stack.pop() {
        for j in fluid_neighbours(i) {
            if flags[j] && !kept[j] {
                kept[j] = true;
                stack.push(j);
            }
        }
    }
    kept
}
