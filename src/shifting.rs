//! Particle shifting (Eq. 9, Lind et al. 2012): `dr_i = -C_shift h^2 grad C_i`, with only the
//! tangential part kept at and just below the free surface, and the velocity carried along by a
//! first-order Taylor step `v += (grad v) dr`.

use crate::kernel::Kernel;
use crate::math::{Matrix, Real, Vector};
use crate::neighbours::Pairs;
use rayon::prelude::*;

/// Shift of every fluid particle. `positions` are the updated positions (the pair topology of
/// the step is reused, kernel gradients recomputed); `near_surface[i]` is true for free-surface
/// particles and those with a free-surface neighbour, where the normal part is removed.
#[allow(clippy::too_many_arguments)]
pub fn shifts<K: Kernel>(
    pairs: &Pairs,
    positions: &[Vector],
    kernel: &K,
    near_surface: &[bool],
    coefficient: Real,
    max_shift: Real,
    volume: Real,
) -> Vec<Vector> {
    let h = kernel.h();
    (0..pairs.len())
        .into_par_iter()
        .map(|i| {
            let mut grad_c = Vector::zeros();
            for k in pairs.range(i) {
                let d = positions[i] - positions[pairs.j[k] as usize];
                let r = d.norm();
                grad_c += kernel.grad(&d, r);
            }
            grad_c *= volume;
            let mut dr = -grad_c * (coefficient * h * h);
            if near_surface[i] {
                let g = grad_c.norm();
                if g > 0.0 {
                    let n = grad_c / g;
                    dr -= n * dr.dot(&n);
                }
            }
            let len = dr.norm();
            if len > max_shift {
                dr *= max_shift / len;
            }
            dr
        })
        .collect()
}

/// Applies the shifts to positions and carries the velocity along with `grad v`.
pub fn apply(
    positions: &mut [Vector],
    velocities: &mut [Vector],
    grad_v: &[Matrix],
    dr: &[Vector],
) {
    positions
        .par_iter_mut()
        .zip(velocities.par_iter_mut())
        .zip(grad_v.par_iter().zip(dr.par_iter()))
        .for_each(|((r, v), (g, d))| {
            *r += d;
            *v += g * d;
        });
}
