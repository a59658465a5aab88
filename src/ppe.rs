//! Assembly of the pressure Poisson equation (paper Eq. 16-23) in CSR form.
//!
//! Unknowns are the pressures of the fluid particles that are not on the free surface and of the
//! active dummies. Free-surface particles hold `p = 0` (Eq. 22-23); rather than carrying identity
//! rows their columns are dropped, which is the same system with fewer unknowns. Every fluid row
//! is divided by its diagonal, so fluid and dummy rows both have unit scale (they are four to five
//! orders apart otherwise) and the residual of every row is in pascals.

use crate::linsolve::CsrMatrix;
use crate::math::{Matrix, Real, Vector};
use crate::mdbc::Boundary;
use crate::neighbours::Pairs;
use rayon::prelude::*;

/// Marks a particle that is not an unknown.
pub const NO_ROW: u32 = u32::MAX;

/// The assembled system.
#[derive(Clone, Debug)]
pub struct PpeSystem {
    /// Matrix, one row per unknown.
    pub matrix: CsrMatrix,
    /// Right-hand side.
    pub rhs: Vec<Real>,
    /// Unknown index of each particle, or [`NO_ROW`].
    pub row_of: Vec<u32>,
    /// Particle index of each unknown.
    pub particle_of: Vec<u32>,
}

/// Inputs of the fluid rows.
pub struct FluidRowInputs<'a> {
    /// Pairs of the fluid particles (fluid and active dummy neighbours).
    pub pairs: &'a Pairs,
    /// Kernel correction of each fluid particle.
    pub correction: &'a [Matrix],
    /// Free-surface flags.
    pub free_surface: &'a [bool],
    /// Corrected divergence of the predicted velocity.
    pub div_v: &'a [Real],
    /// Volume-error measure `1 - C_i / C_ref,i` of each fluid particle (0 disables it).
    pub volume_error: &'a [Real],
    /// `gamma` of the volume-error source.
    pub gamma: Real,
    /// Particle volume `dx^2`.
    pub volume: Real,
    /// `eta^2` of the Laplacian, `(0.1 h)^2`.
    pub eta2: Real,
}

/// Inputs of the dummy rows.
pub struct DummyRowInputs<'a> {
    /// Wall data.
    pub boundary: &'a Boundary,
    /// Pairs of the mirror points (fluid and active dummies, the dummy itself included).
    pub pairs: &'a Pairs,
    /// Extrapolation weight of each mirror pair.
    pub weights: &'a [Real],
    /// Predicted edge-point velocities.
    pub edge_velocity: &'a [Vector],
}

/// Builds the PPE for one step of length `dt` with density `rho`.
pub fn assemble(
    n_fluid: usize,
    fluid: &FluidRowInputs,
    dummy: &DummyRowInputs,
    rho: Real,
    dt: Real,
) -> Result<PpeSystem, String> {
    let n_dummy = dummy.boundary.len();
    let n = n_fluid + n_dummy;
    let mut row_of = vec![NO_ROW; n];
    let mut particle_of = Vec::with_capacity(n);
    for (i, row) in row_of.iter_mut().enumerate().take(n_fluid) {
        if !fluid.free_surface[i] {
            *row = particle_of.len() as u32;
            particle_of.push(i as u32);
        }
    }
    for k in 0..n_dummy {
        if dummy.boundary.active[k] {
            row_of[n_fluid + k] = particle_of.len() as u32;
            particle_of.push((n_fluid + k) as u32);
        }
    }
    let rows: Vec<(Vec<(u32, Real)>, Real)> = particle_of
        .par_iter()
        .map(|&pi| {
            let pi = pi as usize;
            if pi < n_fluid {
                fluid_row(pi, fluid, &row_of, rho, dt)
            } else {
                dummy_row(pi - n_fluid, n_fluid, dummy, &row_of, rho, dt)
            }
        })
        .collect();
    let nu = particle_of.len();
    let mut indptr = Vec::with_capacity(nu + 1);
    indptr.push(0usize);
    let nnz: usize = rows.iter().map(|r| r.0.len()).sum();
    let mut indices = Vec::with_capacity(nnz);
    let mut data = Vec::with_capacity(nnz);
    let mut rhs = Vec::with_capacity(nu);
    for (r, (entries, b)) in rows.into_iter().enumerate() {
        if !b.is_finite() || entries.iter().any(|e| !e.1.is_finite()) {
            return Err(format!(
                "non-finite coefficient in the row of particle {}",
                particle_of[r]
            ));
        }
        for (c, v) in entries {
            indices.push(c as usize);
            data.push(v);
        }
        indptr.push(indices.len());
        rhs.push(b);
    }
    let matrix = CsrMatrix::try_new((nu, nu), indptr, indices, data)
        .map_err(|e| format!("invalid PPE pattern: {}", e.3))?;
    Ok(PpeSystem {
        matrix,
        rhs,
        row_of,
        particle_of,
    })
}

/// Sorts entries by column and adds duplicates.
fn compress(mut e: Vec<(u32, Real)>) -> Vec<(u32, Real)> {
    e.sort_unstable_by_key(|x| x.0);
    let mut out: Vec<(u32, Real)> = Vec::with_capacity(e.len());
    for (c, v) in e {
        match out.last_mut() {
            Some(last) if last.0 == c => last.1 += v,
            _ => out.push((c, v)),
        }
    }
    out
}

/// Fluid row (Eq. 16-18), written with a positive diagonal and divided by it:
/// `sum_j a_ij (p_i - p_j) = -(rho/dt) div v*_i - gamma rho (1 - C_i/C_ref) / dt^2`,
/// `a_ij = -2 V (r_ij . L_i grad W_ij) / (r_ij^2 + eta^2) > 0`.
fn fluid_row(
    i: usize,
    f: &FluidRowInputs,
    row_of: &[u32],
    rho: Real,
    dt: Real,
) -> (Vec<(u32, Real)>, Real) {
    let l = &f.correction[i];
    let mut entries = Vec::with_capacity(f.pairs.range(i).len() + 1);
    let mut diag = 0.0;
    for k in f.pairs.range(i) {
        let j = f.pairs.j[k] as usize;
        let g = l * f.pairs.gw[k];
        let a = -2.0 * f.volume * f.pairs.rij[k].dot(&g) / (f.pairs.r[k] * f.pairs.r[k] + f.eta2);
        diag += a;
        if row_of[j] != NO_ROW {
            entries.push((row_of[j], -a));
        }
    }
    let b = -(rho / dt) * f.div_v[i] - f.gamma * rho * f.volume_error[i] / (dt * dt);
    if !(diag > 0.0) {
        // No neighbour at all (cannot happen for a non-surface particle): hold p = 0.
        return (vec![(row_of[i], 1.0)], 0.0);
    }
    entries.push((row_of[i], diag));
    let inv = 1.0 / diag;
    let entries = compress(entries)
        .into_iter()
        .map(|(c, v)| (c, v * inv))
        .collect();
    (entries, b * inv)
}

/// Dummy row (Eq. 19-21): `p_d - sum_j w_mj p_j = -rho d_dm (v*_e - v_w) . n / dt`.
fn dummy_row(
    k: usize,
    n_fluid: usize,
    d: &DummyRowInputs,
    row_of: &[u32],
    rho: Real,
    dt: Real,
) -> (Vec<(u32, Real)>, Real) {
    let b = d.boundary;
    let me = n_fluid + k;
    let mut entries = Vec::with_capacity(d.pairs.range(k).len() + 1);
    entries.push((row_of[me], 1.0));
    for p in d.pairs.range(k) {
        let j = d.pairs.j[p] as usize;
        if row_of[j] != NO_ROW {
            entries.push((row_of[j], -d.weights[p]));
        }
    }
    let ve = d.edge_velocity[b.edge_of[k]];
    let rhs = -rho * b.mirror_distance[k] * (ve - b.wall_velocity(k)).dot(&b.normal[k]) / dt;
    (compress(entries), rhs)
}
