//! Modified Dynamic Boundary Conditions for ISPH, all in one place (paper sections 3.1-3.2):
//! the dummies' wall data, C_van activation, mirror-point velocities (Eq. 12), dummy velocities
//! (Eq. 10-11), edge-point velocities with C_cut (Eq. 14-15), and the mirror-point pressure
//! weights of the dummy rows of the PPE (Eq. 19-21).

use crate::geometry::{GeneratedParticles, Wall, WallCondition, WallMotion};
use crate::kernel::Kernel;
use crate::math::{Real, Vector};
use crate::neighbours::{CellGrid, Pairs};
use nalgebra::{Matrix3, Vector3};
use rayon::prelude::*;

/// State of one wall during the run.
#[derive(Clone, Debug, PartialEq)]
pub struct WallState {
    /// Host identifier.
    pub id: u32,
    /// Velocity condition.
    pub condition: WallCondition,
    /// Motion kind.
    pub motion: WallMotion,
    /// Current velocity in m/s (zero for fixed walls).
    pub velocity: Vector,
}

/// The fill of a point's fluid side: the fluid's kernel sum `fluid` there over what a full fluid
/// side gives, `1 / volume` less the dummies' kernel sum `dummies` (every dummy counted: half a
/// support on a flat wall, a quarter in a tank's corner, more outside a convex corner). 0 without
/// fluid; 1 where the dummies leave no fluid side. Edge points ([`Boundary::edge_fill`]) and the
/// probes' wet share read it.
pub fn side_fill(fluid: Real, dummies: Real, volume: Real) -> Real {
    let full = 1.0 / volume - dummies;
    if full > 0.0 {
        fluid / full
    } else {
        1.0
    }
}

/// Wall data of every dummy particle (indexed by dummy number `k = i - n_fluid`) and the edge points.
#[derive(Clone, Debug, Default)]
pub struct Boundary {
    /// Walls, in the order of the geometry.
    pub walls: Vec<WallState>,
    /// Unit normal of each dummy, from the dummy towards its mirror point (into the fluid).
    pub normal: Vec<Vector>,
    /// Mirror point of each dummy.
    pub mirror: Vec<Vector>,
    /// Distance dummy -> mirror point (`d_dm`).
    pub mirror_distance: Vec<Real>,
    /// Edge point index of each dummy.
    pub edge_of: Vec<usize>,
    /// Wall index of each dummy.
    pub wall_of: Vec<usize>,
    /// Whether C_van applies to the dummy (its wall is not horizontal).
    pub c_van_subject: Vec<bool>,
    /// Edge points on the walls.
    pub edges: Vec<Vector>,
    /// Wall index of each edge point.
    pub edge_wall: Vec<usize>,
    /// Whether each dummy takes part in the current step.
    pub active: Vec<bool>,
}

/// A dummy whose normal is within this angle of the upward direction belongs to a "horizontal"
/// wall in the sense of C_van and is always active: 45 degrees, so the paper's 1:3 berm slope
/// (18.4 degrees) counts as horizontal and its vertical breakwater face as vertical.
pub const HORIZONTAL_WALL_COS: Real = std::f64::consts::FRAC_1_SQRT_2;

/// Largest sum of absolute mirror weights accepted from the first-order extrapolation.
pub const MAX_LEBESGUE: Real = 2.0;

/// First-order consistent (moving least squares on `[1, x, y]`) extrapolation weights at point
/// `x` over the pairs in `range`: `sum_j w_j f_j` reproduces any linear `f` exactly. `None`
/// when the moment matrix is ill-conditioned or the point lies so far outside the hull of its
/// neighbours that the weights' Lebesgue constant `sum |w_j|` exceeds [`MAX_LEBESGUE`] (next to
/// a dry stretch of wall, at the tip of a surge front); callers then use Shepard weights, whose
/// constant is 1.
pub fn first_order_weights(
    pairs: &Pairs,
    range: std::ops::Range<usize>,
    positions: &[Vector],
    x: Vector,
    h: Real,
) -> Option<Vec<Real>> {
    let sum: Real = range.clone().map(|p| pairs.w[p]).sum();
    if !(sum > 0.0) {
        return None;
    }
    let mut mom = Matrix3::zeros();
    for p in range.clone() {
        let d = (positions[pairs.j[p] as usize] - x) / h;
        let b = Vector3::new(1.0, d.x, d.y);
        mom += b * b.transpose() * (pairs.w[p] / sum);
    }
    // The moment matrix's conditioning, from the closed-form eigenvalues; where they fall so
    // near the bound that their error could decide (and for non-finite moments), from the
    // iterative ones, which the closed form stands in for.
    let (lo, hi) = symmetric_eigen_range(&mom);
    let conditioned = if (lo - 1e-3 * hi).abs() > 1e-6 * hi {
        lo > 1e-3 * hi
    } else {
        let eig = mom.symmetric_eigenvalues();
        eig.min() > 1e-3 * eig.max()
    };
    if !conditioned {
        return None;
    }
    let inv = mom.try_inverse()?;
    let beta = inv.column(0).into_owned();
    let w: Vec<Real> = range
        .map(|p| {
            let d = (positions[pairs.j[p] as usize] - x) / h;
            (pairs.w[p] / sum) * (beta[0] + beta[1] * d.x + beta[2] * d.y)
        })
        .collect();
    let lebesgue: Real = w.iter().map(|x| x.abs()).sum();
    (lebesgue <= MAX_LEBESGUE).then_some(w)
}

/// The smallest and the largest eigenvalue of the symmetric 3x3 matrix `m`, in closed form
/// (the trigonometric solution of the characteristic cubic; Smith 1961), which the conditioning
/// test of [`first_order_weights`] needs for every mirror point of every step. The error is a
/// few ulps of the largest eigenvalue where the eigenvalues are apart, and grows to about the
/// square root of the precision (1e-8 of the largest) where two of them meet, at the ends of
/// the arc cosine's range. Non-finite entries give non-finite values.
fn symmetric_eigen_range(m: &Matrix3<Real>) -> (Real, Real) {
    let off = m[(0, 1)] * m[(0, 1)] + m[(0, 2)] * m[(0, 2)] + m[(1, 2)] * m[(1, 2)];
    let q = (m[(0, 0)] + m[(1, 1)] + m[(2, 2)]) / 3.0;
    let d = [m[(0, 0)] - q, m[(1, 1)] - q, m[(2, 2)] - q];
    let p2 = d[0] * d[0] + d[1] * d[1] + d[2] * d[2] + 2.0 * off;
    if !(p2 > 0.0) {
        // A multiple of the identity (or non-finite entries, which `q` carries on).
        return (q + p2, q + p2);
    }
    let p = (p2 / 6.0).sqrt();
    // det((m - q I) / p) / 2, clamped to the cosine's range against round-off.
    let b = |i: usize, j: usize| (if i == j { d[i] } else { m[(i, j)] }) / p;
    let det = b(0, 0) * (b(1, 1) * b(2, 2) - b(1, 2) * b(2, 1))
        - b(0, 1) * (b(1, 0) * b(2, 2) - b(1, 2) * b(2, 0))
        + b(0, 2) * (b(1, 0) * b(2, 1) - b(1, 1) * b(2, 0));
    let phi = (0.5 * det).clamp(-1.0, 1.0).acos() / 3.0;
    let largest = q + 2.0 * p * phi.cos();
    let smallest = q + 2.0 * p * (phi + 2.0 * std::f64::consts::FRAC_PI_3).cos();
    (smallest, largest)
}

impl Boundary {
    /// Builds the wall data from generated particles; `up` is the unit vector against gravity.
    pub fn new(generated: &GeneratedParticles, walls: &[Wall], up: Vector) -> Self {
        let n = generated.dummies.len();
        let mut b = Boundary {
            walls: walls
                .iter()
                .map(|w| WallState {
                    id: w.id,
                    condition: w.condition,
                    motion: w.motion,
                    velocity: Vector::zeros(),
                })
                .collect(),
            normal: Vec::with_capacity(n),
            mirror: Vec::with_capacity(n),
            mirror_distance: Vec::with_capacity(n),
            edge_of: Vec::with_capacity(n),
            wall_of: Vec::with_capacity(n),
            c_van_subject: Vec::with_capacity(n),
            edges: generated.edges.clone(),
            edge_wall: generated.edge_walls.clone(),
            active: vec![true; n],
        };
        for d in &generated.dummies {
            b.normal.push(d.normal);
            b.mirror.push(d.mirror);
            b.mirror_distance.push(d.mirror_distance);
            b.edge_of.push(d.edge);
            b.wall_of.push(d.wall);
            b.c_van_subject
                .push(d.normal.dot(&up) < HORIZONTAL_WALL_COS);
        }
        b
    }

    /// Number of dummies.
    pub fn len(&self) -> usize {
        self.normal.len()
    }

    /// True when there are no dummies.
    pub fn is_empty(&self) -> bool {
        self.normal.is_empty()
    }

    /// Distance from `r` to the wall of dummy `k` along that dummy's normal (positive on the
    /// fluid side): the distance to the wall line through the dummy's edge point.
    #[inline]
    pub fn normal_distance(&self, k: usize, r: Vector) -> Real {
        (r - self.edges[self.edge_of[k]]).dot(&self.normal[k])
    }

    /// The nearest wall of fluid particle `i` at `r`: over its dummy neighbours in `pairs` (a
    /// list whose points are the `n_fluid` fluid particles, dummies numbered from `n_fluid`),
    /// the smallest [`Boundary::normal_distance`] and that dummy (the first in the list among
    /// equal distances); `None` when no dummy is a neighbour. A point's pairs are ordered by
    /// particle index ([`Pairs::build`]), so its dummies are the tail of its list, found by
    /// bisection: most fluid particles have none.
    pub fn nearest_wall(
        &self,
        pairs: &Pairs,
        i: usize,
        n_fluid: usize,
        r: Vector,
    ) -> Option<(Real, usize)> {
        let range = pairs.range(i);
        let first =
            range.start + pairs.j[range.clone()].partition_point(|&j| (j as usize) < n_fluid);
        let mut nearest: Option<(Real, usize)> = None;
        for k in first..range.end {
            let d = pairs.j[k] as usize - n_fluid;
            let y = self.normal_distance(d, r);
            if nearest.map_or(true, |(s, _)| y < s) {
                nearest = Some((y, d));
            }
        }
        nearest
    }

    /// Velocity of the wall of dummy `k`.
    #[inline]
    pub fn wall_velocity(&self, k: usize) -> Vector {
        self.walls[self.wall_of[k]].velocity
    }

    /// Decides which dummies take part in this step.
    ///
    /// A dummy is active when some fluid particle lies within the kernel support of its mirror
    /// point (otherwise its row would have no fluid to extrapolate from, and a dry stretch of
    /// wall would make the PPE singular), and, with C_van on and for a non-horizontal wall,
    /// some fluid neighbour `j` of the dummy has `(r_j - r_d) . up > -dx / 2` (the paper's
    /// `y_d - 0.5 dx < y_j`, written against gravity so it holds for any gravity direction).
    #[allow(clippy::too_many_arguments)]
    pub fn update_activity<K: Kernel>(
        &mut self,
        positions: &[Vector],
        n_fluid: usize,
        grid: &CellGrid,
        kernel: &K,
        dx: Real,
        up: Vector,
        c_van: bool,
    ) {
        let s2 = kernel.support() * kernel.support();
        let active: Vec<bool> = crate::pool::par_range(self.len())
            .map(|k| {
                let m = self.mirror[k];
                let mut wet = false;
                grid.for_each_candidate(&m, |j| {
                    if j < n_fluid && (positions[j] - m).norm_squared() < s2 {
                        wet = true;
                    }
                });
                if !wet {
                    return false;
                }
                if !(c_van && self.c_van_subject[k]) {
                    return true;
                }
                let rd = positions[n_fluid + k];
                let mut below = false;
                grid.for_each_candidate(&rd, |j| {
                    if j < n_fluid {
                        let d = positions[j] - rd;
                        if d.norm_squared() < s2 && d.dot(&up) > -0.5 * dx {
                            below = true;
                        }
                    }
                });
                below
            })
            .collect();
        self.active = active;
    }

    /// Mirror-point velocities (Eq. 12): Shepard average over the fluid neighbours only.
    /// `pairs` are the mirror points' lists; `v` the particle velocities.
    pub fn mirror_velocities(&self, pairs: &Pairs, n_fluid: usize, v: &[Vector]) -> Vec<Vector> {
        crate::pool::par_range(self.len())
            .map(|k| {
                let (mut num, mut den) = (Vector::zeros(), 0.0);
                for p in pairs.range(k) {
                    let j = pairs.j[p] as usize;
                    if j < n_fluid {
                        num += v[j] * pairs.w[p];
                        den += pairs.w[p];
                    }
                }
                if den > 0.0 {
                    num / den
                } else {
                    Vector::zeros()
                }
            })
            .collect()
    }

    /// Dummy velocities from the mirror velocities (Eq. 10-11), relative to the wall velocity:
    /// no-slip `v_d = 2 v_w - v_m`; free-slip keeps the tangential part of `v_m` and reflects
    /// the normal part about the wall's normal velocity.
    pub fn dummy_velocities(&self, v_mirror: &[Vector]) -> Vec<Vector> {
        (0..self.len())
            .map(|k| {
                let vw = self.wall_velocity(k);
                let rel = v_mirror[k] - vw;
                match self.walls[self.wall_of[k]].condition {
                    WallCondition::NoSlip => vw - rel,
                    WallCondition::FreeSlip => {
                        let n = self.normal[k];
                        vw + rel - n * (2.0 * rel.dot(&n))
                    }
                }
            })
            .collect()
    }

    /// Edge-point velocities (Eq. 14-15): `v_e = v_w + sum_j V (v_j - v_w) W_ej C_cut,j / sum_j
    /// V W_ej` over the fluid neighbours of each edge point, `v_w` the velocity of the edge
    /// point's wall, `C_cut = exp((dx/2 - d_w)/(beta dx))` for free-surface particles (1 for the
    /// others), `d_w` the particle's distance to the nearest wall. The normalisation leaves C_cut
    /// out on purpose: otherwise it would cancel for a lone particle, which is the case it
    /// exists for.
    ///
    /// C_cut weighs the fluid's velocity relative to the wall, so that a free-surface particle
    /// that is not at the wall counts as moving with it. The paper's Eq. 14 writes it on the
    /// velocity itself, the same for a fixed wall (`v_w = 0`, bit for bit), but a moving wall
    /// would then see such a particle as at rest: at a paddle's free-surface corner the dummy
    /// rows (Eq. 19) push with `rho d_dm v_w . n / dt`, 1-2 kPa at the paper's wave-train
    /// paddle, where the water moves with the paddle and hydrostatics gives a few hundred Pa
    /// (`docs/VALIDATION.md`, "The paddle's corner").
    #[allow(clippy::too_many_arguments)]
    pub fn edge_velocities(
        &self,
        pairs: &Pairs,
        v: &[Vector],
        free_surface: &[bool],
        wall_distance: &[Real],
        dx: Real,
        beta: Real,
        c_cut: bool,
    ) -> Vec<Vector> {
        crate::pool::par_range(self.edges.len())
            .map(|e| {
                let c_of = |j: usize| {
                    if c_cut && free_surface[j] {
                        ((0.5 * dx - wall_distance[j]) / (beta * dx)).min(0.0).exp()
                    } else {
                        1.0
                    }
                };
                let vw = self.walls[self.edge_wall[e]].velocity;
                let (mut num, mut den) = (Vector::zeros(), 0.0);
                for p in pairs.range(e) {
                    let j = pairs.j[p] as usize;
                    let w = pairs.w[p];
                    num += (v[j] - vw) * (w * c_of(j));
                    den += w;
                }
                if den > 0.0 {
                    vw + num / den
                } else {
                    vw
                }
            })
            .collect()
    }

    /// The kernel sum of the dummies at each edge point, over `dummies` (the edge points'
    /// dummy neighbours, every dummy counted whether active or not: the solid is there either
    /// way), for [`Boundary::edge_fill`].
    pub fn edge_dummy_sums(&self, dummies: &Pairs) -> Vec<Real> {
        crate::pool::par_range(self.edges.len())
            .map(|e| dummies.range(e).map(|p| dummies.w[p]).sum())
            .collect()
    }

    /// The fill of each edge point's fluid side: the fluid's kernel sum there over what a full
    /// fluid side gives, `1 / volume` less the dummies' kernel sum `dummy_sum` there (half a
    /// support on a flat wall, a quarter in a tank's corner, more outside a convex corner).
    /// `fluid` holds the edge points' fluid neighbours. An edge point without fluid has fill 0;
    /// one where the dummies leave no fluid side has fill 1.
    pub fn edge_fill(&self, fluid: &Pairs, dummy_sum: &[Real], volume: Real) -> Vec<Real> {
        crate::pool::par_range(self.edges.len())
            .map(|e| {
                side_fill(
                    fluid.range(e).map(|p| fluid.w[p]).sum(),
                    dummy_sum[e],
                    volume,
                )
            })
            .collect()
    }

    /// Scales the edge-point velocities `v_edge` (Eq. 14) of edge points filled to less than
    /// `share` (`Parameters::edge_velocity_fill`), relative to their wall's velocity, by
    /// `fill / share`, `fill` as [`Boundary::edge_fill`] gives it: the wall's dummy rows then
    /// remove a partly filled side's normal velocity by its fill instead of as if the side were
    /// full. (A fixed wall's edge velocities are scaled as they are, bit for bit.)
    pub fn scale_edge_velocities_by_fill(&self, v_edge: &mut [Vector], fill: &[Real], share: Real) {
        v_edge
            .par_iter_mut()
            .zip(fill)
            .zip(&self.edge_wall)
            .for_each(|((v, &f), &w)| {
                if f < share {
                    let vw = self.walls[w].velocity;
                    *v = vw + (*v - vw) * (f / share);
                }
            });
    }

    /// Extrapolation weights of each mirror point for the dummy rows (Eq. 19-20), one per pair
    /// of `pairs` (fluid and active dummy neighbours of the mirror point).
    ///
    /// `first_order` uses moving-least-squares weights on `[1, x, y]` that reproduce linear
    /// fields exactly (so the hydrostatic pressure is extrapolated without the bias a Shepard
    /// average has next to the free surface), falling back to Shepard weights when the moment
    /// matrix is ill-conditioned; otherwise the paper's Shepard weights `W_mj / sum W_mk`.
    /// Returns the weights and the number of fallbacks.
    pub fn mirror_weights(
        &self,
        pairs: &Pairs,
        positions: &[Vector],
        h: Real,
        first_order: bool,
    ) -> (Vec<Real>, usize) {
        let per: Vec<(Vec<Real>, bool)> = crate::pool::par_range(self.len())
            .map(|k| {
                let range = pairs.range(k);
                let sum: Real = range.clone().map(|p| pairs.w[p]).sum();
                let shepard = || range.clone().map(|p| pairs.w[p] / sum).collect::<Vec<_>>();
                if sum <= 0.0 {
                    return (vec![0.0; range.len()], false);
                }
                if !first_order {
                    return (shepard(), false);
                }
                match first_order_weights(pairs, range.clone(), positions, self.mirror[k], h) {
                    Some(w) => (w, false),
                    None => (shepard(), true),
                }
            })
            .collect();
        let fallbacks = per.iter().filter(|x| x.1).count();
        (per.into_iter().flat_map(|x| x.0).collect(), fallbacks)
    }

    /// Moves the dummies, mirrors and edges of prescribed walls by `velocity * dt`.
    pub fn move_walls(&mut self, dummy_positions: &mut [Vector], dt: Real) {
        for (k, position) in dummy_positions.iter_mut().enumerate().take(self.len()) {
            let w = &self.walls[self.wall_of[k]];
            if w.motion == WallMotion::Prescribed {
                let d = w.velocity * dt;
                *position += d;
                self.mirror[k] += d;
            }
        }
        for e in 0..self.edges.len() {
            let w = &self.walls[self.edge_wall[e]];
            if w.motion == WallMotion::Prescribed {
                self.edges[e] += w.velocity * dt;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The closed form against nalgebra's iterative eigenvalues.
    fn check(m: Matrix3<Real>) {
        let eig = m.symmetric_eigenvalues();
        let (lo, hi) = symmetric_eigen_range(&m);
        let scale = eig.amax().max(Real::MIN_POSITIVE);
        // Where two eigenvalues meet (a rank-one moment matrix has a double zero) the closed
        // form's error is about sqrt(eps) = 1.5e-8 of the largest, times the matrix's few
        // entries' worth of round-off: 1e-7 bounds it (measured here: up to 7.0e-9 for the
        // smallest, 1.7e-15 for the largest). The mirror weights' test falls back to the
        // iterative eigenvalues within 1e-6 of its bound.
        assert!(
            (lo - eig.min()).abs() <= 1e-7 * scale,
            "{m}: {lo} vs {}",
            eig.min()
        );
        assert!(
            (hi - eig.max()).abs() <= 1e-7 * scale,
            "{m}: {hi} vs {}",
            eig.max()
        );
    }

    #[test]
    fn closed_form_eigenvalues_match_the_iterative_ones() {
        // Moment matrices of the kind the mirror weights build: sums of b b^T, b = (1, x, y).
        let mut seed = 12345u64;
        let mut rand = || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((seed >> 11) as Real / (1u64 << 53) as Real) * 2.0 - 1.0
        };
        for n in [1, 2, 3, 5, 12, 30] {
            for _ in 0..200 {
                let mut m = Matrix3::zeros();
                for _ in 0..n {
                    let b = Vector3::new(1.0, 2.0 * rand(), 2.0 * rand());
                    m += b * b.transpose() * (0.5 + 0.5 * rand().abs());
                }
                check(m);
            }
        }
        // Points on a line: singular (the smallest eigenvalue 0), the case the test refuses.
        let mut line = Matrix3::zeros();
        for k in 0..5 {
            let b = Vector3::new(1.0, 0.3 * k as Real, 0.6 * k as Real);
            line += b * b.transpose();
        }
        check(line);
        let (lo, hi) = symmetric_eigen_range(&line);
        assert!(lo.abs() < 1e-7 * hi && !(lo > 1e-3 * hi));
        // Diagonal, repeated and identity matrices.
        check(Matrix3::from_diagonal(&Vector3::new(3.0, 1.0, 2.0)));
        check(Matrix3::from_diagonal(&Vector3::new(2.0, 2.0, 5.0)));
        check(Matrix3::identity() * 4.0);
        assert_eq!(
            symmetric_eigen_range(&(Matrix3::identity() * 4.0)),
            (4.0, 4.0)
        );
        // Non-finite entries stay non-finite, so the test of the weights refuses them.
        let mut bad = Matrix3::identity();
        bad[(1, 2)] = Real::NAN;
        bad[(2, 1)] = Real::NAN;
        let (lo, hi) = symmetric_eigen_range(&bad);
        assert!(!(lo > 1e-3 * hi));
    }
}
