//! Corrector (Eq. 7) and position update (Eq. 8).

use crate::math::{Matrix, Real, Vector};
use crate::neighbours::Pairs;
use crate::operators::gradient_scalar;
use rayon::prelude::*;

/// `v^{n+1} = v* - (dt / rho) grad p^{n+1}`, gradient by the corrected Eq. 3 form.
/// `p` holds fluid then dummy pressures.
#[allow(clippy::too_many_arguments)]
pub fn correct(
    pairs: &Pairs,
    correction: &[Matrix],
    v_star: &[Vector],
    p: &[Real],
    rho: Real,
    volume: Real,
    dt: Real,
) -> Vec<Vector> {
    crate::pool::par_range(pairs.len())
        .map(|i| {
            v_star[i] - gradient_scalar(pairs, i, &correction[i], volume, p, p[i]) * (dt / rho)
        })
        .collect()
}

/// `r^{n+1} = r^n + dt (v^{n+1} + v^n) / 2`.
pub fn advance_positions(r: &mut [Vector], v_new: &[Vector], v_old: &[Vector], dt: Real) {
    r.par_iter_mut()
        .zip(v_new.par_iter().zip(v_old.par_iter()))
        .for_each(|(r, (a, b))| *r += (a + b) * (0.5 * dt));
}
