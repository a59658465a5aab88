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
    // A row has at most one entry per pair of its particle plus the diagonal: the rows are
    // written in place at those bounds, in parallel chunks of rows (each with one scratch list
    // reused from row to row), and then moved together. The matrix is never held twice.
    let nu = particle_of.len();
    let mut bound = Vec::with_capacity(nu + 1);
    bound.push(0usize);
    for &pi in &particle_of {
        let p = pi as usize;
        let pairs = if p < n_fluid {
            fluid.pairs.range(p).len()
        } else {
            dummy.pairs.range(p - n_fluid).len()
        };
        bound.push(bound.last().copied().unwrap_or(0) + pairs + 1);
    }
    let capacity = bound[nu];
    let mut indices = vec![0usize; capacity];
    let mut data = vec![0.0; capacity];
    let mut rhs = vec![0.0; nu];
    let mut lengths = vec![0usize; nu];
    let mut parts = Vec::with_capacity(nu.div_ceil(ROW_CHUNK));
    {
        let (mut ind, mut dat) = (&mut indices[..], &mut data[..]);
        let (mut rh, mut len) = (&mut rhs[..], &mut lengths[..]);
        for first in (0..nu).step_by(ROW_CHUNK) {
            let last = (first + ROW_CHUNK).min(nu);
            let n = bound[last] - bound[first];
            let (a, rest) = ind.split_at_mut(n);
            ind = rest;
            let (b, rest) = dat.split_at_mut(n);
            dat = rest;
            let (c, rest) = rh.split_at_mut(last - first);
            rh = rest;
            let (d, rest) = len.split_at_mut(last - first);
            len = rest;
            parts.push((first, a, b, c, d));
        }
    }
    // Each chunk's outcome, in row order, so that an error names the first bad row.
    let outcomes: Vec<Result<(), String>> = parts
        .into_par_iter()
        .map(|(first, ind, dat, rh, len)| {
            let base = bound[first];
            let mut entries = Vec::with_capacity(64);
            for (r, (b_out, len_out)) in rh.iter_mut().zip(len.iter_mut()).enumerate() {
                entries.clear();
                let pi = particle_of[first + r];
                let p = pi as usize;
                let b = if p < n_fluid {
                    fluid_row(p, fluid, &row_of, rho, dt, &mut entries)
                } else {
                    dummy_row(p - n_fluid, n_fluid, dummy, &row_of, rho, dt, &mut entries)
                };
                if !b.is_finite() || entries.iter().any(|e| !e.1.is_finite()) {
                    return Err(format!(
                        "non-finite coefficient in the row of particle {pi}"
                    ));
                }
                let at = bound[first + r] - base;
                if entries.len() > bound[first + r + 1] - bound[first + r] {
                    return Err(format!(
                        "the row of particle {pi} has {} entries, more than its bound",
                        entries.len()
                    ));
                }
                for (k, e) in entries.iter().enumerate() {
                    ind[at + k] = e.0 as usize;
                    dat[at + k] = e.1;
                }
                *b_out = b;
                *len_out = entries.len();
            }
            Ok(())
        })
        .collect();
    outcomes.into_iter().collect::<Result<(), String>>()?;
    let mut indptr = Vec::with_capacity(nu + 1);
    indptr.push(0usize);
    let mut nnz = 0;
    for (r, &n) in lengths.iter().enumerate() {
        indices.copy_within(bound[r]..bound[r] + n, nnz);
        data.copy_within(bound[r]..bound[r] + n, nnz);
        nnz += n;
        indptr.push(nnz);
    }
    indices.truncate(nnz);
    data.truncate(nnz);
    let matrix = CsrMatrix::try_new((nu, nu), indptr, indices, data)
        .map_err(|e| format!("invalid PPE pattern: {}", e.3))?;
    Ok(PpeSystem {
        matrix,
        rhs,
        row_of,
        particle_of,
    })
}

/// Rows per parallel task of [`assemble`].
const ROW_CHUNK: usize = 256;

/// Sorts entries by column and adds duplicates, in place.
fn compress(e: &mut Vec<(u32, Real)>) {
    e.sort_unstable_by_key(|x| x.0);
    let mut n = 0;
    for k in 0..e.len() {
        if n > 0 && e[n - 1].0 == e[k].0 {
            e[n - 1].1 += e[k].1;
        } else {
            e[n] = e[k];
            n += 1;
        }
    }
    e.truncate(n);
}

/// Fluid row (Eq. 16-18), written with a positive diagonal and divided by it:
/// `sum_j a_ij (p_i - p_j) = -(rho/dt) div v*_i - gamma rho (1 - C_i/C_ref) / dt^2`,
/// `a_ij = -2 V (r_ij . L_i grad W_ij) / (r_ij^2 + eta^2) > 0`.
/// The row's entries are written to `entries` (empty on entry); returns the right-hand side.
fn fluid_row(
    i: usize,
    f: &FluidRowInputs,
    row_of: &[u32],
    rho: Real,
    dt: Real,
    entries: &mut Vec<(u32, Real)>,
) -> Real {
    let l = &f.correction[i];
    let mut diag = 0.0;
    for k in f.pairs.range(i) {
        let j = f.pairs.j[k] as usize;
        let g = l * f.pairs.gw(k);
        let a = -2.0 * f.volume * f.pairs.rij[k].dot(&g) / (f.pairs.r(k) * f.pairs.r(k) + f.eta2);
        diag += a;
        if row_of[j] != NO_ROW {
            entries.push((row_of[j], -a));
        }
    }
    let b = -(rho / dt) * f.div_v[i] - f.gamma * rho * f.volume_error[i] / (dt * dt);
    if !(diag > 0.0) {
        // No neighbour at all (cannot happen for a non-surface particle): hold p = 0.
        entries.clear();
        entries.push((row_of[i], 1.0));
        return 0.0;
    }
    entries.push((row_of[i], diag));
    let inv = 1.0 / diag;
    compress(entries);
    for e in entries.iter_mut() {
        e.1 *= inv;
    }
    b * inv
}

/// Dummy row (Eq. 19-21): `p_d - sum_j w_mj p_j = -rho d_dm (v*_e - v_w) . n / dt`, written to
/// `entries` (empty on entry); returns the right-hand side.
fn dummy_row(
    k: usize,
    n_fluid: usize,
    d: &DummyRowInputs,
    row_of: &[u32],
    rho: Real,
    dt: Real,
    entries: &mut Vec<(u32, Real)>,
) -> Real {
    let b = d.boundary;
    let me = n_fluid + k;
    entries.push((row_of[me], 1.0));
    for p in d.pairs.range(k) {
        let j = d.pairs.j[p] as usize;
        if row_of[j] != NO_ROW {
            entries.push((row_of[j], -d.weights[p]));
        }
    }
    let ve = d.edge_velocity[b.edge_of[k]];
    compress(entries);
    -rho * b.mirror_distance[k] * (ve - b.wall_velocity(k)).dot(&b.normal[k]) / dt
}
