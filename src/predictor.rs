//! Predictor (Eq. 5): `v* = v^n + dt [ div(nu_E grad v) + g ]`, viscous term by the Morris
//! Laplacian (Eq. 4) with the dummies' wall-condition velocities.

use crate::math::{Real, Vector};
use crate::neighbours::Pairs;
use crate::operators::laplacian_vector;
use rayon::prelude::*;

/// Eddy viscosity of each fluid particle in m^2/s: laminar flow has none. A turbulence model
/// (k-epsilon, Eq. 5's `nu_T`) plugs in here.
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
/// velocities; the effective viscosity of a pair is the mean of the two particles' (dummies take
/// the fluid particle's own).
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
    (0..pairs.len())
        .into_par_iter()
        .map(|i| {
            let nu_e = nu + eddy.nu_t(i);
            let lap = laplacian_vector(pairs, i, volume, eta2, v, &v[i]);
            v[i] + (lap * nu_e + gravity) * dt
        })
        .collect()
}
