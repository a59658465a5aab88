//! Corrector (Eq. 7) and position update (Eq. 8).

use crate::math::{Matrix, Real, Vector};
use crate::neighbours::Pairs;
use crate::operators::gradient_scalar;
use crate::params::PressureGradient;
use rayon::prelude::*;

/// `v^{n+1} = v* - (dt / rho) grad p^{n+1}`, the gradient in the given `form` (the corrected
/// Eq. 3 form, or the symmetric one). `p` holds fluid then dummy pressures.
#[allow(clippy::too_many_arguments)]
pub fn correct(
    pairs: &Pairs,
    correction: &[Matrix],
    v_star: &[Vector],
    p: &[Real],
    rho: Real,
    volume: Real,
    dt: Real,
    form: PressureGradient,
) -> Vec<Vector> {
    crate::pool::par_range(pairs.len())
        .map(|i| {
            let grad = match form {
                PressureGradient::Corrected => {
                    gradient_scalar(pairs, i, &correction[i], volume, p, p[i])
                }
                PressureGradient::Symmetric => symmetric_gradient(pairs, i, volume, p),
            };
            v_star[i] - grad * (dt / rho)
        })
        .collect()
}

/// `sum_j V (p_i + p_j) grad W_ij` at point `i`.
fn symmetric_gradient(pairs: &Pairs, i: usize, volume: Real, p: &[Real]) -> Vector {
    let mut g = Vector::zeros();
    for k in pairs.range(i) {
        g += pairs.gw(i, k) * (p[pairs.j[k] as usize] + p[i]);
    }
    g * volume
}

/// `r^{n+1} = r^n + dt (v^{n+1} + v^n) / 2`.
pub fn advance_positions(r: &mut [Vector], v_new: &[Vector], v_old: &[Vector], dt: Real) {
    r.par_iter_mut()
        .zip(v_new.par_iter().zip(v_old.par_iter()))
        .for_each(|(r, (a, b))| *r += (a + b) * (0.5 * dt));
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kernel::{Kernel, WendlandC2};
    use crate::neighbours::CellGrid;

    /// `-grad p` of every point of `pos` in the given form (`v* = 0`, `dt / rho = 1`, `L = I`).
    fn forces(pos: &[Vector], p: &[Real], dx: Real, form: PressureGradient) -> Vec<Vector> {
        let k = WendlandC2::new(1.3 * dx);
        let grid = CellGrid::build(pos, k.support());
        let pairs = Pairs::build(pos, pos, &grid, &k, |i, j| i != j);
        let l = vec![Matrix::identity(); pos.len()];
        let zero = vec![Vector::zeros(); pos.len()];
        correct(&pairs, &l, &zero, p, 1.0, dx * dx, 1.0, form)
    }

    /// A disordered cloud with uneven pressures: the symmetric form's pair terms cancel, so the
    /// forces sum to zero (momentum is conserved); the difference form's do not.
    #[test]
    fn the_symmetric_gradient_conserves_momentum_and_the_difference_form_does_not() {
        let dx = 0.01;
        let n = 12;
        // A lattice jittered by up to 0.3 dx, by a fixed integer hash (no random crate).
        let jitter = |k: usize, s: usize| ((k * 7919 + s * 104_729) % 1000) as Real / 1000.0 - 0.5;
        let pos: Vec<Vector> = (0..n * n)
            .map(|k| {
                Vector::new(
                    ((k % n) as Real + 0.6 * jitter(k, 1)) * dx,
                    ((k / n) as Real + 0.6 * jitter(k, 2)) * dx,
                )
            })
            .collect();
        let p: Vec<Real> = (0..n * n).map(|k| 1000.0 * (1.0 + jitter(k, 3))).collect();
        let total = |f: &[Vector]| f.iter().fold(Vector::zeros(), |a, b| a + b);
        let scale = |f: &[Vector]| f.iter().map(|v| v.norm()).sum::<Real>();
        let sym = forces(&pos, &p, dx, PressureGradient::Symmetric);
        let diff = forces(&pos, &p, dx, PressureGradient::Corrected);
        // Round-off of some 4,000 pair terms against the sum of the forces' sizes.
        assert!(
            total(&sym).norm() < 1e-12 * scale(&sym),
            "{}",
            total(&sym).norm()
        );
        assert!(
            total(&diff).norm() > 1e-3 * scale(&diff),
            "{}",
            total(&diff).norm()
        );
    }

    /// Inside a regular lattice the symmetric form of a linear pressure `p = p0 + g . r` is `M g`,
    /// with `M = -sum_j V r_ij (x) grad W_ij` the lattice's second moment of the kernel gradient
    /// (summed here from the kernel directly, not through the pair lists): `p_i` times the
    /// gradient's sum drops out by symmetry. The corrected form divides `M` out; the symmetric
    /// one keeps it, and at h = 1.3 dx `M` is 2.6 % under the identity, so the symmetric
    /// gradient is that much too weak (measured, and asserted, to tell the reading apart from a
    /// wrong kernel sum).
    #[test]
    fn the_symmetric_gradient_of_a_linear_pressure_inside_a_lattice() {
        let (n, dx) = (11, 0.01);
        let pos: Vec<Vector> = (0..n * n)
            .map(|k| Vector::new((k % n) as Real * dx, (k / n) as Real * dx))
            .collect();
        let g = Vector::new(300.0, -9810.0);
        let p: Vec<Real> = pos.iter().map(|r| 5000.0 + g.dot(r)).collect();
        let centre = (n / 2) * n + n / 2;
        let f = forces(&pos, &p, dx, PressureGradient::Symmetric)[centre];
        let kernel = WendlandC2::new(1.3 * dx);
        let mut m = Matrix::zeros();
        for a in -3i32..=3 {
            for b in -3i32..=3 {
                let r = Vector::new(Real::from(a) * dx, Real::from(b) * dx);
                if r.norm() > 0.0 {
                    m -= r * kernel.grad(&r, r.norm()).transpose() * (dx * dx);
                }
            }
        }
        let want = m * g;
        assert!((-f - want).norm() < 1e-9 * g.norm(), "{f} against {want}");
        // The moment itself: isotropic, 2.6 % under the identity.
        assert!((m[(0, 0)] - m[(1, 1)]).abs() < 1e-12 && m[(0, 1)].abs() < 1e-12);
        assert!((m[(0, 0)] - 0.974).abs() < 0.002, "{}", m[(0, 0)]);
    }
}
