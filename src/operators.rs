//! SPH operators on neighbour lists: kernel sums, the kernel-gradient correction (Eq. 3),
//! corrected gradients and divergences, the Morris Laplacian (Eq. 4) and the divergence of
//! position used for free-surface detection.
//!
//! Every function takes the [`Pairs`] of the fluid particles and the constant particle volume
//! `V = dx^2` (`m / rho` of the paper, incompressible).

use crate::kernel::Kernel;
use crate::math::{Matrix, Real, Vector};
use crate::neighbours::Pairs;
use rayon::prelude::*;

/// Kernel sum `C_i = V (W(0) + sum_j W_ij)` (1 inside a full support on a lattice), with
/// `W_ij` evaluated from the pair distances (the lists of [`Pairs::build_gradients`] hold no
/// kernel values; for those of [`Pairs::build`] this is their stored `w`, bit for bit).
pub fn kernel_sums<K: Kernel>(pairs: &Pairs, kernel: &K, volume: Real) -> Vec<Real> {
    let w0 = kernel.w(0.0);
    crate::pool::par_range(pairs.len())
        .map(|i| {
            volume
                * (w0
                    + pairs
                        .range(i)
                        .map(|k| kernel.w(pairs.r(i, k)))
                        .sum::<Real>())
        })
        .collect()
}

/// Divergence of position `div r_i = -sum_j V r_ij . grad W_ij` (2 inside a full 2D support).
pub fn position_divergence(pairs: &Pairs, volume: Real) -> Vec<Real> {
    crate::pool::par_range(pairs.len())
        .map(|i| {
            -volume
                * pairs
                    .range(i)
                    .map(|k| pairs.rij(i, k).dot(&pairs.gw(i, k)))
                    .sum::<Real>()
        })
        .collect()
}

/// The kernel-gradient correction matrices `L_i = [sum_j V (r_j - r_i) (x) grad W_ij]^-1`.
///
/// The moment matrix is the identity for a full support. Where its smallest eigenvalue falls
/// below `min_eigenvalue` (near the free surface, in spray, for isolated particles) the inverse
/// amplifies noise, so the correction falls back to the identity (the plain kernel gradient);
/// between that and `eigenvalue_floor` (`Parameters::correction_eigenvalue_floor`, default
/// [`CORRECTION_EIGENVALUE_FLOOR`]) the moment matrix is regularised; a floor of 0 inverts it
/// exactly, as Eq. 3 is printed.
pub fn correction_matrices(
    pairs: &Pairs,
    volume: Real,
    min_eigenvalue: Real,
    eigenvalue_floor: Real,
) -> Corrections {
    let out: Vec<(Matrix, Real, bool)> = crate::pool::par_range(pairs.len())
        .map(|i| {
            let mut a = Matrix::zeros();
            for k in pairs.range(i) {
                a -= pairs.rij(i, k) * pairs.gw(i, k).transpose() * volume;
            }
            correction_from_moment(&a, min_eigenvalue, eigenvalue_floor)
        })
        .collect();
    Corrections {
        fallbacks: out.iter().filter(|o| o.2).count(),
        smallest_eigenvalue: out.iter().map(|o| o.1).collect(),
        matrices: out.into_iter().map(|o| o.0).collect(),
    }
}

/// What [`correction_matrices`] returns for each particle.
#[derive(Clone, Debug)]
pub struct Corrections {
    /// The correction matrices `L_i`.
    pub matrices: Vec<Matrix>,
    /// Smallest eigenvalue of the symmetric part of each moment matrix, before regularisation
    /// (about 1 in a full support, 0.487 in the top row of water at rest at h = 1.3 dx; the
    /// free-surface detection's interior gate reads it).
    pub smallest_eigenvalue: Vec<Real>,
    /// How many fell back to the identity.
    pub fallbacks: usize,
}

/// Default of `Parameters::correction_eigenvalue_floor` (dimensionless): the smallest eigenvalue
/// the symmetric part of a moment matrix keeps before it is inverted. A smaller one is raised to
/// this value by adding a multiple of the identity (Tikhonov regularisation), so a correction
/// matrix never amplifies a gradient by more than `1 / CORRECTION_EIGENVALUE_FLOOR`.
///
/// Full and wall-bounded supports (eigenvalues near 1) and the top row of water at rest, whose
/// half support gives 0.487 at h = 1.3 dx on a square lattice, are corrected exactly. Sparse
/// neighbourhoods in spray and at a thin surge front, whose exact inverse would amplify the
/// pressure force on a free-surface particle up to five times while the reaction on its
/// neighbours stays unamplified, are limited to a factor of 2.2. The unregularised inverse
/// threw single particles out of the dam break of Lobovsky et al. at the impact on the far wall
/// (about 0.5 s at dx = 10 mm). A floor of 0 is the paper's Eq. 3, the exact inverse, unbounded.
pub const CORRECTION_EIGENVALUE_FLOOR: Real = 0.45;

/// Inverse of a 2x2 moment matrix, regularised so that its symmetric part's smallest eigenvalue
/// is at least `floor`; or the identity (and `true`) when that eigenvalue is below
/// `min_eigenvalue` or not positive (too few neighbours for any correction). The eigenvalue
/// comes back too.
fn correction_from_moment(a: &Matrix, min_eigenvalue: Real, floor: Real) -> (Matrix, Real, bool) {
    let s = Matrix::new(
        a[(0, 0)],
        0.5 * (a[(0, 1)] + a[(1, 0)]),
        0.5 * (a[(0, 1)] + a[(1, 0)]),
        a[(1, 1)],
    );
    let tr = s[(0, 0)] + s[(1, 1)];
    let det = s.determinant();
    let disc = (0.25 * tr * tr - det).max(0.0).sqrt();
    let lmin = 0.5 * tr - disc;
    if !(lmin.is_finite() && lmin >= min_eigenvalue && lmin > 0.0) {
        return (Matrix::identity(), lmin, true);
    }
    let a = if lmin < floor {
        a + Matrix::identity() * (floor - lmin)
    } else {
        *a
    };
    match a.try_inverse() {
        Some(l) if l.iter().all(|x| x.is_finite()) => (l, lmin, false),
        _ => (Matrix::identity(), lmin, true),
    }
}

/// Corrected gradient of a scalar field at point `i`: `sum_j V (f_j - f_i) L_i grad W_ij`.
#[inline]
pub fn gradient_scalar(
    pairs: &Pairs,
    i: usize,
    l: &Matrix,
    volume: Real,
    f: &[Real],
    fi: Real,
) -> Vector {
    let mut g = Vector::zeros();
    for k in pairs.range(i) {
        g += pairs.gw(i, k) * (f[pairs.j[k] as usize] - fi);
    }
    l * g * volume
}

/// Corrected divergence of a vector field at point `i`: `sum_j V (v_j - v_i) . L_i grad W_ij`.
#[inline]
pub fn divergence(
    pairs: &Pairs,
    i: usize,
    l: &Matrix,
    volume: Real,
    v: &[Vector],
    vi: &Vector,
) -> Real {
    let mut d = 0.0;
    for k in pairs.range(i) {
        d += (v[pairs.j[k] as usize] - vi).dot(&(l * pairs.gw(i, k)));
    }
    d * volume
}

/// Corrected velocity gradient tensor at point `i`: `sum_j V (v_j - v_i) (x) L_i grad W_ij`,
/// with `(grad v)_ab = d v_a / d x_b`.
#[inline]
pub fn gradient_vector(
    pairs: &Pairs,
    i: usize,
    l: &Matrix,
    volume: Real,
    v: &[Vector],
    vi: &Vector,
) -> Matrix {
    let mut g = Matrix::zeros();
    for k in pairs.range(i) {
        g += (v[pairs.j[k] as usize] - vi) * (l * pairs.gw(i, k)).transpose();
    }
    g * volume
}

/// Morris Laplacian of a vector field at point `i`:
/// `2 sum_j V (v_i - v_j) (r_ij . grad W_ij) / (r_ij^2 + eta^2)`.
#[inline]
pub fn laplacian_vector(
    pairs: &Pairs,
    i: usize,
    volume: Real,
    eta2: Real,
    v: &[Vector],
    vi: &Vector,
) -> Vector {
    let mut s = Vector::zeros();
    for k in pairs.range(i) {
        let r = pairs.r(i, k);
        let f = pairs.rij(i, k).dot(&pairs.gw(i, k)) / (r * r + eta2);
        s += (vi - v[pairs.j[k] as usize]) * f;
    }
    s * (2.0 * volume)
}

/// Morris Laplacian of a scalar field at point `i`.
#[inline]
pub fn laplacian_scalar(
    pairs: &Pairs,
    i: usize,
    volume: Real,
    eta2: Real,
    f: &[Real],
    fi: Real,
) -> Real {
    let mut s = 0.0;
    for k in pairs.range(i) {
        let r = pairs.r(i, k);
        let c = pairs.rij(i, k).dot(&pairs.gw(i, k)) / (r * r + eta2);
        s += (fi - f[pairs.j[k] as usize]) * c;
    }
    s * 2.0 * volume
}

/// Fraction of the kernel's mass below a straight cut at height `s` (in units of `h`) above
/// its centre: 0 for `s <= -2`, 1/2 for `s = 0`, 1 for `s >= 2`. Tabulated once by quadrature.
#[derive(Clone, Debug)]
pub struct CutFraction {
    table: Vec<Real>,
}

impl CutFraction {
    const N: usize = 400;

    /// Tabulates the cut fraction of the 2D Wendland C2 kernel.
    pub fn wendland_c2() -> Self {
        // Density of the kernel mass in y (h = 1): f(y) = int W(sqrt(x^2 + y^2)) dx.
        let w = |q: Real| {
            if q >= 2.0 {
                0.0
            } else {
                let t = 1.0 - 0.5 * q;
                7.0 / (4.0 * std::f64::consts::PI) * t.powi(4) * (2.0 * q + 1.0)
            }
        };
        let nq = 400;
        let mut table = vec![0.0; Self::N + 1];
        let dy = 4.0 / Self::N as Real;
        let mut acc = 0.0;
        for (k, slot) in table.iter_mut().enumerate().skip(1) {
            let y = -2.0 + (k as Real - 0.5) * dy;
            let xmax = (4.0 - y * y).max(0.0).sqrt();
            let dxq = 2.0 * xmax / nq as Real;
            let fy: Real = (0..nq)
                .map(|m| {
                    let x = -xmax + (m as Real + 0.5) * dxq;
                    w((x * x + y * y).sqrt())
                })
                .sum::<Real>()
                * dxq;
            acc += fy * dy;
            *slot = acc;
        }
        let total = acc;
        for v in &mut table {
            *v /= total;
        }
        Self { table }
    }

    /// Fraction below the cut at `s = z / h`.
    pub fn at(&self, s: Real) -> Real {
        if !(s > -2.0) {
            return 0.0;
        }
        if s >= 2.0 {
            return 1.0;
        }
        let u = (s + 2.0) / 4.0 * Self::N as Real;
        let k = (u.floor() as usize).min(Self::N - 1);
        let f = u - k as Real;
        self.table[k] * (1.0 - f) + self.table[k + 1] * f
    }
}
