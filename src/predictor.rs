//! Predictor (Eq. 5): `v* = v^n + dt [ div(nu_E grad v) + g ]`, viscous term by the Morris
//! Laplacian (Eq. 4) with the dummies' wall-condition velocities; optionally the log law's wall
//! shear stress on the first layer at no-slip walls ([`apply_log_law_wall_shear`]).

use crate::geometry::WallCondition;
use crate::math::{Real, Vector};
use crate::mdbc::Boundary;
use crate::neighbours::Pairs;
use crate::operators::laplacian_vector;
use crate::turbulence::friction_velocity;
use rayon::prelude::*;

/// Eddy viscosity of each fluid particle in m^2/s: laminar flow has none. A host's own model
/// plugs in here (`Solver::set_eddy_viscosity`); the built-in k-epsilon model of Eq. 5
/// (`Parameters::turbulence`, [`crate::turbulence`]) replaces it when switched on.
pub trait EddyViscosity: Send + Sync {
    /// `nu_T` of fluid particle `i`.
    fn nu_t(&self, i: usize) -> Real;
}

/// Laminar flow: `nu_T = 0`.
#[derive(Clone, Copy, Debug, Default)]
pub struct Laminar;

impl EddyViscosity for Laminar {
    fn nu_t(&self, _i: usize) -> Real {
        0.0
    }
}

/// Predicted velocities of the fluid particles. `v` holds fluid velocities followed by the dummy
/// velocities; the effective viscosity of particle `i`, `nu + eddy.nu_t(i)`, multiplies its
/// whole Laplacian (exact for a uniform `nu_T`; see [`predict_variable`] for the pair-mean
/// form of a varying one).
#[allow(clippy::too_many_arguments)]
pub fn predict(
    pairs: &Pairs,
    v: &[Vector],
    nu: Real,
    eddy: &dyn EddyViscosity,
    gravity: Vector,
    volume: Real,
    eta2: Real,
    dt: Real,
) -> Vec<Vector> {
    crate::pool::par_range(pairs.len())
        .map(|i| {
            let nu_e = nu + eddy.nu_t(i);
            let lap = laplacian_vector(pairs, i, volume, eta2, v, &v[i]);
            v[i] + (lap * nu_e + gravity) * dt
        })
        .collect()
}

/// Predicted velocities with a per-particle eddy viscosity `nu_t` (one per fluid particle): the
/// viscous term `div(nu_E grad v)` by the Morris Laplacian with the effective viscosity of a
/// pair the mean of the two particles', `nu + (nu_T,i + nu_T,j) / 2`, a dummy neighbour taking
/// the fluid particle's own `nu_T` (the form of Shao 2006). Used by the k-epsilon model
/// ([`crate::turbulence`]); [`predict`] keeps the laminar path unchanged.
#[allow(clippy::too_many_arguments)]
pub fn predict_variable(
    pairs: &Pairs,
    v: &[Vector],
    nu: Real,
    nu_t: &[Real],
    gravity: Vector,
    volume: Real,
    eta2: Real,
    dt: Real,
) -> Vec<Vector> {
    let nf = nu_t.len();
    crate::pool::par_range(pairs.len())
        .map(|i| {
            let mut s = Vector::zeros();
            for k in pairs.range(i) {
                let j = pairs.j[k] as usize;
                let nu_tj = if j < nf { nu_t[j] } else { nu_t[i] };
                let r = pairs.r(i, k);
                let f = pairs.rij(i, k).dot(&pairs.gw(i, k)) / (r * r + eta2);
                s += (v[i] - v[j]) * (f * (nu + 0.5 * (nu_t[i] + nu_tj)));
            }
            v[i] + (s * (2.0 * volume) + gravity) * dt
        })
        .collect()
}

/// The log-law wall shear stress on the first layer of fluid at no-slip walls
/// ([`Parameters::log_law_wall_shear`](crate::Parameters::log_law_wall_shear)), applied to the
/// predicted velocities `v_star` (fluid only).
///
/// A fluid particle whose nearest dummy neighbour (by normal distance `y` to that dummy's
/// wall) lies on a no-slip wall less than `dx` away stands for a slab of fluid `dx` thick on
/// that wall. The wall takes from it, over the step, the tangential momentum of the shear
/// stress `rho u_tau^2`, `u_tau` the friction velocity of its tangential velocity relative to
/// the wall, `|u_t|`, at `max(y, dx / 4)` ([`crate::turbulence::friction_velocity`]): its
/// predicted velocity loses `min(u_tau^2 dt / dx, |u_t|)` along `u_t`, so the stress slows the
/// slab and never turns it back. `v_n` holds the velocities at the start of the step, fluid
/// first (the stress is that of the step's known flow); `positions` and the pairs are the
/// step's. Free-slip walls have no shear stress and leave their first layer alone.
#[allow(clippy::too_many_arguments)]
pub fn apply_log_law_wall_shear(
    pairs: &Pairs,
    positions: &[Vector],
    v_n: &[Vector],
    boundary: &Boundary,
    nu: Real,
    dx: Real,
    dt: Real,
    v_star: &mut [Vector],
) {
    let nf = v_star.len();
    v_star
        .par_iter_mut()
        .with_max_len(crate::pool::GRAIN)
        .enumerate()
        .for_each(|(i, vs)| {
            let Some((y, d)) = boundary.nearest_wall(pairs, i, nf, positions[i]) else {
                return;
            };
            if y >= dx || boundary.walls[boundary.wall_of[d]].condition != WallCondition::NoSlip {
                return;
            }
            let n = boundary.normal[d];
            let rel = v_n[i] - boundary.wall_velocity(d);
            let ut = rel - n * rel.dot(&n);
            let u = ut.norm();
            if !(u > 0.0) {
                return;
            }
            let tau = friction_velocity(u, y.max(0.25 * dx), nu);
            let dv = (tau * tau * dt / dx).min(u);
            *vs -= ut * (dv / u);
        });
}
