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
//!
//! With [`Parameters::shift_pairing_coefficient`](crate::Parameters::shift_pairing_coefficient)
//! `R > 0` the concentration gradient weights each neighbour by `1 + R (W_ij / W(dx))^4` (the
//! anti-pairing term of Lind et al. 2012 after Monaghan 2000): a neighbour closer than the
//! initial spacing `dx` pushes harder (at `h = 1.3 dx` and `R = 0.2`, Lind et al.'s value, by
//! 1.8 at 0.8 dx, 2.4 at 0.7 dx, 4.7 at 0.5 dx). The weight depends on the distance alone, so a
//! regular lattice's gradient stays zero.

use crate::kernel::Kernel;
use crate::math::{Matrix, Real, Vector};
use crate::neighbours::Pairs;
use rayon::prelude::*;

/// Shift of every fluid particle. `positions` are the updated positions (the pair topology of
/// the step is reused, kernel gradients recomputed); `near_surface[i]` is true for free-surface
/// particles and those with a free-surface neighbour, where the normal part is removed.
/// `pairing_coefficient` is `R` of the anti-pairing weight (0: off) and `spacing` the `dx` it
/// is taken against.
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
    pairing_coefficient: Real,
    spacing: Real,
) -> Vec<Vector> {
    let h = kernel.h();
    let w_ref = kernel.w(spacing);
    let pairing = pairing_coefficient > 0.0 && w_ref > 0.0;
    crate::pool::par_range(pairs.len())
        .map(|i| {
            let mut grad_c = Vector::zeros();
            for k in pairs.range(i) {
                let d = positions[i] - positions[pairs.j[k] as usize];
                let r = d.norm();
                if pairing {
                    let q = kernel.w(r) / w_ref;
                    grad_c += kernel.grad(&d, r) * (1.0 + pairing_coefficient * (q * q) * (q * q));
                } else {
                    grad_c += kernel.grad(&d, r);
                }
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kernel::WendlandC2;
    use crate::neighbours::CellGrid;

    /// Shifts of `pos` with only the velocity-scaled diffusivity, |v| = 1 for every particle, no
    /// free surface and no cap.
    fn shifts_of(pos: &[Vector], dx: Real, pairing: Real) -> Vec<Vector> {
        let k = WendlandC2::new(1.3 * dx);
        let grid = CellGrid::build(pos, k.support());
        let pairs = Pairs::build(pos, pos, &grid, &k, |i, j| i != j);
        let near = vec![false; pos.len()];
        let v = vec![Vector::new(1.0, 0.0); pos.len()];
        shifts(
            &pairs,
            pos,
            &k,
            &near,
            0.0,
            2.0,
            &v,
            1e-3,
            Real::INFINITY,
            dx * dx,
            pairing,
            dx,
        )
    }

    fn lattice(n: usize, dx: Real) -> Vec<Vector> {
        (0..n * n)
            .map(|k| Vector::new((k % n) as Real * dx, (k / n) as Real * dx))
            .collect()
    }

    /// The weight depends on the distance alone, so on a regular lattice every interior
    /// particle's neighbours still cancel pairwise and its shift stays zero, with the term on.
    #[test]
    fn a_lattice_interior_stays_put_with_the_pairing_term() {
        let (n, dx) = (9, 0.01);
        let pos = lattice(n, dx);
        let dr = shifts_of(&pos, dx, 1.0);
        let centre = (n / 2) * n + n / 2;
        // Round-off of a sum of some thirty gradients of size 1/dx^2, times D ~ 1e-5 m^2.
        assert!(dr[centre].norm() < 1e-12 * dx, "{}", dr[centre].norm());
        // The edge particles, which miss neighbours on one side, do move: the test has teeth.
        assert!(dr[0].norm() > 1e-3 * dx);
    }

    /// Two particles alone, 0.5 dx apart: the concentration gradient has one term, so the term's
    /// factor `1 + R (W(r) / W(dx))^4` multiplies the shift exactly, and each is pushed straight
    /// away from the other. At h = 1.3 dx (Wendland C2 in 2-D, `W ~ (1 - q/2)^4 (2q + 1)`):
    /// q = r / h = 0.3846 and 0.7692, the bracket 0.7530 and 0.3640, their ratio 2.0683
    /// (hand-computed), so the factor for R = 0.2 is 1 + 0.2 * 2.0683^4 = 1 + 0.2 * 18.300 = 4.660.
    #[test]
    fn a_close_pair_is_pushed_apart_by_the_hand_computed_factor() {
        let dx = 0.01;
        let pos = vec![Vector::new(0.0, 0.0), Vector::new(0.5 * dx, 0.0)];
        let plain = shifts_of(&pos, dx, 0.0);
        let paired = shifts_of(&pos, dx, 0.2);
        assert!(plain[0].x < 0.0 && plain[1].x > 0.0, "{plain:?}");
        let ratio = paired[0].x / plain[0].x;
        // The hand computation keeps four digits: 0.1 % of the factor.
        assert!((ratio - 4.660).abs() < 1e-3 * 4.660, "{ratio}");
        assert!((paired[1].x / plain[1].x - ratio).abs() < 1e-12 * ratio);
        assert!(paired[0].y.abs() < 1e-15 && paired[1].y.abs() < 1e-15);
    }
}
