//! Particle shifting (Eq. 9, Lind et al. 2012): `dr_i = -D_i grad C_i`, with only the tangential
//! part kept at and just below the free surface, and, with
//! [`Parameters::shift_velocity_correction`](crate::Parameters::shift_velocity_correction), the
//! velocity carried along by a first-order Taylor step `v += (grad v) dr`.
//!
//! `D_i = C_shift h^2 + A h |v_i| dt`: the paper's constant form plus the velocity-scaled form of
//! Skillen et al. (2013). The constant part acts on water at rest too, so it must stay small for
//! still water to stay still (0.02); the velocity-scaled part vanishes at rest and keeps moving
//! particles from pairing, which the pressure gradient of Eq. 3 does not prevent (two particles
//! of equal pressure exert no force on each other in the difference form).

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
    velocity_coefficient: Real,
    velocities: &[Vector],
    dt: Real,
    max_shift: Real,
    volume: Real,
) -> Vec<Vector> {
    let h = kernel.h();
    crate::pool::par_range(pairs.len())
        .map(|i| {
            let mut grad_c = Vector::zeros();
            for k in pairs.range(i) {
                let d = positions[i] - positions[pairs.j[k] as usize];
                let r = d.norm();
                grad_c += kernel.grad(&d, r);
            }
            grad_c *= volume;
            let d = coefficient * h * h + velocity_coefficient * h * velocities[i].norm() * dt;
            let mut dr = -grad_c * d;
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

/// Applies the shifts to positions and, given `grad v`, carries the velocity along with it
/// (`v += (grad v) dr`); without it the velocities are left as they are.
pub fn apply(
    positions: &mut [Vector],
    velocities: &mut [Vector],
    grad_v: Option<&[Matrix]>,
    dr: &[Vector],
) {
    match grad_v {
        Some(grad_v) => positions
            .par_iter_mut()
            .zip(velocities.par_iter_mut())
            .zip(grad_v.par_iter().zip(dr.par_iter()))
            .for_each(|((r, v), (g, d))| {
                *r += d;
                *v += g * d;
            }),
        None => positions
            .par_iter_mut()
            .zip(dr.par_iter())
            .for_each(|(r, d)| *r += d),
    }
}
