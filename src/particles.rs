//! Particle storage as a structure of arrays.
//!
//! Fluid particles occupy indices `0..n_fluid`, dummy particles `n_fluid..len()`. Dummies never
//! change index; fluid particles are reordered by cell now and then, and `id` keeps each one's
//! original index so fields are reported in a stable order.

use crate::math::{Real, Vector};

/// Particle kind, as reported in the fields (`0` fluid, `1` dummy).
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[repr(u8)]
pub enum Kind {
    /// A fluid particle.
    Fluid = 0,
    /// A dummy (wall) particle.
    Dummy = 1,
}

/// The fluid and dummy particles of a simulation.
#[derive(Clone, Debug, Default)]
pub struct Particles {
    /// Number of fluid particles; they come first.
    pub n_fluid: usize,
    /// Positions in m.
    pub position: Vec<Vector>,
    /// Velocities in m/s (for dummies, the wall-condition velocity of the last step).
    pub velocity: Vec<Vector>,
    /// Pressures in Pa (zero for inactive dummies).
    pub pressure: Vec<Real>,
    /// Original index of each particle (fluid: generation order; dummies: `n_fluid + k`).
    pub id: Vec<u32>,
    /// Free-surface flag of each fluid particle (length `n_fluid`).
    pub free_surface: Vec<bool>,
    /// Reference kernel sum of each fluid particle for the volume-error source (length `n_fluid`).
    pub kernel_sum_ref: Vec<Real>,
    /// Distance to the free surface when `kernel_sum_ref` was taken, in m (`INFINITY` when the
    /// support was not cut by the surface).
    pub surface_distance_ref: Vec<Real>,
    /// Turbulent kinetic energy `k` of each fluid particle in m^2/s^2 (length `n_fluid` with
    /// the k-epsilon model, empty when laminar; see [`crate::turbulence`]).
    pub k: Vec<Real>,
    /// Dissipation rate `eps` of each fluid particle in m^2/s^3 (as `k`).
    pub eps: Vec<Real>,
    /// Eddy viscosity `nu_T` of each fluid particle used by the last step's predictor, in m^2/s
    /// (as `k`; the initial value before the first step).
    pub nu_t: Vec<Real>,
}

impl Particles {
    /// Total number of particles.
    pub fn len(&self) -> usize {
        self.position.len()
    }

    /// True when there is no particle.
    pub fn is_empty(&self) -> bool {
        self.position.is_empty()
    }

    /// Number of dummy particles.
    pub fn n_dummy(&self) -> usize {
        self.len() - self.n_fluid
    }

    /// Kind of particle `i`.
    pub fn kind(&self, i: usize) -> Kind {
        if i < self.n_fluid {
            Kind::Fluid
        } else {
            Kind::Dummy
        }
    }

    /// Keeps only the fluid particles `keep` (increasing indices), in that order, dropping the
    /// others; the dummies are untouched.
    pub fn retain_fluid(&mut self, keep: &[usize]) {
        let nf = self.n_fluid;
        fn apply<T: Copy>(v: &mut Vec<T>, keep: &[usize], nf: usize) {
            if v.is_empty() {
                // A per-fluid array that is not in use (turbulence fields of a laminar run).
                return;
            }
            let tail = v.len().saturating_sub(nf);
            let mut out: Vec<T> = Vec::with_capacity(keep.len() + tail);
            out.extend(keep.iter().map(|&i| v[i]));
            if v.len() > nf {
                out.extend_from_slice(&v[nf..]);
            }
            *v = out;
        }
        apply(&mut self.position, keep, nf);
        apply(&mut self.velocity, keep, nf);
        apply(&mut self.pressure, keep, nf);
        apply(&mut self.id, keep, nf);
        apply(&mut self.free_surface, keep, nf);
        apply(&mut self.kernel_sum_ref, keep, nf);
        apply(&mut self.surface_distance_ref, keep, nf);
        apply(&mut self.k, keep, nf);
        apply(&mut self.eps, keep, nf);
        apply(&mut self.nu_t, keep, nf);
        self.n_fluid = keep.len();
    }

    /// Applies a permutation to the fluid particles: new fluid `k` is old fluid `perm[k]`.
    pub fn permute_fluid(&mut self, perm: &[usize]) {
        fn apply<T: Copy>(v: &mut [T], perm: &[usize]) {
            if v.is_empty() {
                return;
            }
            let old: Vec<T> = perm.iter().map(|&i| v[i]).collect();
            v[..perm.len()].copy_from_slice(&old);
        }
        apply(&mut self.position, perm);
        apply(&mut self.velocity, perm);
        apply(&mut self.pressure, perm);
        apply(&mut self.id, perm);
        apply(&mut self.free_surface, perm);
        apply(&mut self.kernel_sum_ref, perm);
        apply(&mut self.surface_distance_ref, perm);
        apply(&mut self.k, perm);
        apply(&mut self.eps, perm);
        apply(&mut self.nu_t, perm);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn three(turbulent: bool) -> Particles {
        let f = |a: Real| {
            if turbulent {
                vec![a, 2.0 * a, 3.0 * a]
            } else {
                Vec::new()
            }
        };
        Particles {
            n_fluid: 3,
            position: (0..4).map(|i| Vector::new(i as Real, 0.0)).collect(),
            velocity: vec![Vector::zeros(); 4],
            pressure: vec![0.0; 4],
            id: vec![0, 1, 2, 3],
            free_surface: vec![false; 3],
            kernel_sum_ref: vec![1.0; 3],
            surface_distance_ref: vec![Real::INFINITY; 3],
            k: f(1.0),
            eps: f(10.0),
            nu_t: f(100.0),
        }
    }

    #[test]
    fn turbulence_fields_move_with_their_particles() {
        let mut p = three(true);
        p.permute_fluid(&[2, 0, 1]);
        assert_eq!(p.k, [3.0, 1.0, 2.0]);
        assert_eq!(p.eps, [30.0, 10.0, 20.0]);
        assert_eq!(p.id[..3], [2, 0, 1]);
        p.retain_fluid(&[0, 2]);
        assert_eq!(p.k, [3.0, 2.0]);
        assert_eq!(p.nu_t, [300.0, 200.0]);
        assert_eq!(p.id, [2, 1, 3]);
        // Laminar: the arrays stay empty.
        let mut q = three(false);
        q.permute_fluid(&[1, 2, 0]);
        q.retain_fluid(&[1]);
        assert!(q.k.is_empty() && q.eps.is_empty() && q.nu_t.is_empty());
        assert_eq!(q.n_fluid, 1);
    }
}
