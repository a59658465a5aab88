//! Assembly of the pressure Poisson equation (paper Eq. 16-23) in CSR form.
//!
//! Unknowns are the pressures of the fluid particles that are not on the free surface and of the
//! active dummies. Free-surface particles hold a given pressure (Eq. 22-23 write `p = 0`; the
//! solver can give them the hydrostatic pressure of their depth under the surface,
//! `Parameters::free_surface_depth`); rather than carrying identity rows their columns are
//! dropped and their known pressure moved to the right-hand side, which is the same system with
//! fewer unknowns. Every fluid row is divided by its diagonal, so fluid and dummy rows both have
//! unit scale (they are four to five orders apart otherwise) and the residual of every row is in
//! pascals.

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
    pub pairs: &'a Pairs<'a>,
    /// Kernel correction of each fluid particle.
    pub correction: &'a [Matrix],
    /// Free-surface flags.
    pub free_surface: &'a [bool],
    /// The pressure the free-surface particles hold (Pa), for the fluid and dummy rows that
    /// reach them.
    pub surface_pressure: Real,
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
    pub pairs: &'a Pairs<'a>,
    /// Extrapolation weight of each mirror pair.
    pub weights: &'a [Real],
    /// Predicted edge-point velocities.
    pub edge_velocity: &'a [Vector],
}

/// The column and value arrays of an earlier system ([`PpeSystem::into_storage`]), for
/// [`assemble_into`] to write the next one into: a step's matrix is about as large as the last
/// one's, and writing into arrays the process already holds spares it the page faults of fresh
/// ones (a large array is a mapping of its own, `crate::memory`; at dx = 5 mm on the dam break
/// they were a quarter of the assembly).
#[derive(Clone, Debug, Default)]
pub struct PpeStorage {
    indices: Vec<u32>,
    data: Vec<Real>,
}

/// Builds the PPE for one step of length `dt` with density `rho`.
pub fn assemble(
    n_fluid: usize,
    fluid: &FluidRowInputs,
    dummy: &DummyRowInputs,
    rho: Real,
    dt: Real,
) -> Result<PpeSystem, String> {
    assemble_into(n_fluid, fluid, dummy, rho, dt, PpeStorage::default())
}

/// [`assemble`] into the arrays of `storage`, grown where they are too short; the result is
/// the same whatever they held.
pub fn assemble_into(
    n_fluid: usize,
    fluid: &FluidRowInputs,
    dummy: &DummyRowInputs,
    rho: Real,
    dt: Real,
    storage: PpeStorage,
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
    // A row has at most one entry per pair of its particle plus the diagonal: each chunk of
    // rows owns the span of its rows' bounds and writes its rows one after the other from the
    // span's start, in parallel (each chunk with one scratch list reused from row to row); the
    // chunks are then moved together, a block each. The matrix is never held twice.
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
    let PpeStorage {
        mut indices,
        mut data,
    } = storage;
    // Exactly what is needed when the arrays grow (not the doubling of an amortised growth).
    // What the last step left in them is overwritten where a row is written, and the rest is
    // never read, so they are not cleared.
    fit(&mut indices, capacity, 0);
    fit(&mut data, capacity, 0.0);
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
    // Each chunk's outcome (the entries it wrote), in row order, so that an error names the
    // first bad row.
    let outcomes: Vec<Result<usize, String>> = parts
        .into_par_iter()
        .map(|(first, ind, dat, rh, len)| {
            let mut at = 0;
            let mut entries = Vec::with_capacity(64);
            for (r, (b_out, len_out)) in rh.iter_mut().zip(len.iter_mut()).enumerate() {
                entries.clear();
                let pi = particle_of[first + r];
                let p = pi as usize;
                let b = if p < n_fluid {
                    fluid_row(p, n_fluid, fluid, &row_of, rho, dt, &mut entries)
                } else {
                    dummy_row(
                        p - n_fluid,
                        n_fluid,
                        fluid,
                        dummy,
                        &row_of,
                        rho,
                        dt,
                        &mut entries,
                    )
                };
                if !b.is_finite() || entries.iter().any(|e| !e.1.is_finite()) {
                    return Err(format!(
                        "non-finite coefficient in the row of particle {pi}"
                    ));
                }
                if entries.len() > bound[first + r + 1] - bound[first + r] {
                    return Err(format!(
                        "the row of particle {pi} has {} entries, more than its bound",
                        entries.len()
                    ));
                }
                // The rows before this one in the chunk are within their bounds, so this one
                // starts at or before its own bound and ends within the chunk's span.
                for (k, e) in entries.iter().enumerate() {
                    ind[at + k] = e.0;
                    dat[at + k] = e.1;
                }
                at += entries.len();
                *b_out = b;
                *len_out = entries.len();
            }
            Ok(at)
        })
        .collect();
    let used = outcomes
        .into_iter()
        .collect::<Result<Vec<usize>, String>>()?;
    let mut nnz = 0;
    for (c, &n) in used.iter().enumerate() {
        let from = bound[c * ROW_CHUNK];
        indices.copy_within(from..from + n, nnz);
        data.copy_within(from..from + n, nnz);
        nnz += n;
    }
    let mut indptr = Vec::with_capacity(nu + 1);
    indptr.push(0usize);
    let mut end = 0;
    for &n in &lengths {
        end += n;
        indptr.push(end);
    }
    indices.truncate(nnz);
    data.truncate(nnz);
    let matrix = csr_checked(nu, indptr, indices, data)?;
    Ok(PpeSystem {
        matrix,
        rhs,
        row_of,
        particle_of,
    })
}

/// Sets `v`'s length to `len`, its first entries kept and any new ones `value`, growing its
/// capacity to exactly `len` when it is short.
fn fit<T: Copy>(v: &mut Vec<T>, len: usize, value: T) {
    if v.len() < len {
        v.reserve_exact(len - v.len());
        v.resize(len, value);
    } else {
        v.truncate(len);
    }
}

impl PpeSystem {
    /// The system's column and value arrays, for the next [`assemble_into`].
    pub fn into_storage(self) -> PpeStorage {
        let (_, indices, data) = self.matrix.into_raw_storage();
        PpeStorage { indices, data }
    }

    /// The same system with the particles flagged in `pinned` (indexed by particle) held at
    /// `p = 0`: their rows and columns removed, every other row's entries and right-hand side as
    /// they were, the rows left in their order. With a free-surface pressure of zero this is the
    /// system [`assemble`] builds with those particles on the free surface, bit for bit (a
    /// pinned particle's pressure is zero, so its column adds nothing to the right-hand side,
    /// and no other coefficient depends on it).
    /// The system's arrays are compacted in place (a kept row's entries move only towards the
    /// front), so no second matrix is allocated or held: one parallel pass moves the kept
    /// entries of each chunk of rows to the front of the chunk's old span and counts them, and
    /// the chunks are then moved together. Flags of particles without a row are ignored.
    pub fn pin_to_zero(self, pinned: &[bool]) -> PpeSystem {
        let PpeSystem {
            matrix,
            rhs,
            mut row_of,
            particle_of: old_particle_of,
        } = self;
        let n_old = old_particle_of.len();
        let mut new_row = vec![NO_ROW; n_old];
        let mut particle_of = Vec::with_capacity(n_old);
        // Old row of every kept row, in order.
        let mut kept = Vec::with_capacity(n_old);
        for (r, &pi) in old_particle_of.iter().enumerate() {
            let p = pi as usize;
            if pinned.get(p).copied().unwrap_or(false) {
                row_of[p] = NO_ROW;
            } else {
                new_row[r] = particle_of.len() as u32;
                row_of[p] = new_row[r];
                particle_of.push(pi);
                kept.push(r);
            }
        }
        drop(old_particle_of);
        let nu = particle_of.len();
        let (ip, mut indices, mut data) = matrix.into_raw_storage();
        // The chunks of kept rows and their old spans: from the first kept row's start to the
        // start of the next chunk's first kept row (the entries of the dropped rows between are
        // overwritten or left behind), disjoint and in order.
        let chunks: Vec<(usize, usize)> = (0..nu)
            .step_by(ROW_CHUNK)
            .map(|first| (first, (first + ROW_CHUNK).min(nu)))
            .collect();
        let span_end = |last: usize| {
            if last < nu {
                ip[kept[last]]
            } else {
                ip[ip.len() - 1]
            }
        };
        // One parallel pass: each chunk moves its rows' kept entries to the front of its span
        // and counts them.
        let mut counts = vec![0usize; nu];
        {
            let mut parts = Vec::with_capacity(chunks.len());
            let (mut ind_rest, mut dat_rest) = (&mut indices[..], &mut data[..]);
            let mut count_rest = &mut counts[..];
            let mut at = 0;
            for &(first, last) in &chunks {
                let (start, end) = (ip[kept[first]], span_end(last));
                let (_, i_tail) = std::mem::take(&mut ind_rest).split_at_mut(start - at);
                let (_, d_tail) = std::mem::take(&mut dat_rest).split_at_mut(start - at);
                let (ind, i_tail) = i_tail.split_at_mut(end - start);
                let (dat, d_tail) = d_tail.split_at_mut(end - start);
                let (cnt, c_tail) = std::mem::take(&mut count_rest).split_at_mut(last - first);
                (ind_rest, dat_rest, count_rest, at) = (i_tail, d_tail, c_tail, end);
                parts.push((first..last, start, ind, dat, cnt));
            }
            let new_row = &new_row;
            parts
                .into_par_iter()
                .for_each(|(rows, start, ind, dat, cnt)| {
                    let mut w = 0;
                    for (&r, n) in kept[rows].iter().zip(cnt) {
                        let row_start = w;
                        for p in ip[r] - start..ip[r + 1] - start {
                            let c = new_row[ind[p] as usize];
                            if c != NO_ROW {
                                // w <= p: the rows before this one kept at most their entries.
                                ind[w] = c;
                                dat[w] = dat[p];
                                w += 1;
                            }
                        }
                        *n = w - row_start;
                    }
                });
        }
        let mut indptr = Vec::with_capacity(nu + 1);
        indptr.push(0usize);
        for c in &counts {
            indptr.push(indptr[indptr.len() - 1] + c);
        }
        drop(counts);
        for &(first, last) in &chunks {
            let (from, len) = (ip[kept[first]], indptr[last] - indptr[first]);
            indices.copy_within(from..from + len, indptr[first]);
            data.copy_within(from..from + len, indptr[first]);
        }
        let nnz = indptr[nu];
        indices.truncate(nnz);
        data.truncate(nnz);
        let rhs = kept.iter().map(|&r| rhs[r]).collect();
        // The kept columns are renumbered in their order, so every row stays sorted and within
        // the new size; `csr_checked` checks it.
        let matrix = csr_checked(nu, indptr, indices, data)
            .expect("pinning keeps the rows sorted and within the new size");
        PpeSystem {
            matrix,
            rhs,
            row_of,
            particle_of,
        }
    }
}

/// Rows per parallel task of [`assemble`] and [`PpeSystem::pin_to_zero`].
const ROW_CHUNK: usize = 256;

/// The square CSR matrix of `n` rows with these arrays, after the checks of `sprs`'s
/// `CsMat::try_new` run in parallel chunks of rows (`sprs` runs them on one thread: 7 % of the
/// time one thread of two ran alone in a profile of the dam break): `indptr` of `n + 1`
/// non-decreasing offsets from 0 to the entries' count, the columns of every row strictly
/// increasing and below `n`.
fn csr_checked(
    n: usize,
    indptr: Vec<usize>,
    indices: Vec<u32>,
    data: Vec<Real>,
) -> Result<CsrMatrix, String> {
    if indptr.len() != n + 1
        || indptr[0] != 0
        || indptr[n] != indices.len()
        || indices.len() != data.len()
        || u32::try_from(n).is_err()
    {
        return Err(format!(
            "invalid PPE pattern: {n} rows, {} offsets ending at {:?}, {} columns, {} values",
            indptr.len(),
            indptr.last(),
            indices.len(),
            data.len()
        ));
    }
    let bad_row = (0..n)
        .into_par_iter()
        .with_min_len(ROW_CHUNK)
        .find_first(|&r| {
            indptr[r] > indptr[r + 1]
                || indptr[r + 1] > indices.len()
                || indices[indptr[r]..indptr[r + 1]]
                    .windows(2)
                    .any(|w| w[1] <= w[0])
                || indices[indptr[r]..indptr[r + 1]]
                    .last()
                    .is_some_and(|&c| c as usize >= n)
        });
    if let Some(r) = bad_row {
        return Err(format!(
            "invalid PPE pattern: row {r} has decreasing offsets or unsorted or out-of-range columns"
        ));
    }
    // SAFETY: the checks above are those of `CsMat::try_new` for this storage (offsets
    // non-decreasing from 0 to the number of entries, one more than the rows; as many columns as
    // values; each row's columns strictly increasing and below the column count; u32 columns
    // and usize offsets wide enough), which is what `new_unchecked` asks.
    Ok(unsafe {
        CsrMatrix::new_unchecked(sprs::CompressedStorage::CSR, (n, n), indptr, indices, data)
    })
}

/// Sorts entries by column and adds duplicates, in place.
///
/// A dummy row comes sorted but for its own entry, put first (the pair lists are ordered by
/// particle index, and the unknowns are numbered in that order): a row sorted after its first
/// entry has that entry moved into place instead of being sorted; anything else is sorted. A
/// column is in a row at most twice (a pair list holds a particle once), and two values add to
/// the same sum in either order, so the result is that of the sort, bit for bit.
fn compress(e: &mut Vec<(u32, Real)>) {
    let sorted = |s: &[(u32, Real)]| s.windows(2).all(|w| w[0].0 <= w[1].0);
    if e.len() > 1 && !sorted(e) {
        if sorted(&e[1..]) {
            let key = e[0].0;
            let at = e[1..].partition_point(|x| x.0 < key);
            e[..=at].rotate_left(1);
        } else {
            e.sort_unstable_by_key(|x| x.0);
        }
    }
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
/// `a_ij = -2 V (r_ij . L_i grad W_ij) / (r_ij^2 + eta^2) > 0`; a free-surface neighbour's
/// known pressure moves to the right-hand side, `+ a_ij p_s`.
/// The row's entries are written to `entries` (empty on entry); returns the right-hand side.
#[allow(clippy::too_many_arguments)]
fn fluid_row(
    i: usize,
    n_fluid: usize,
    f: &FluidRowInputs,
    row_of: &[u32],
    rho: Real,
    dt: Real,
    entries: &mut Vec<(u32, Real)>,
) -> Real {
    let l = &f.correction[i];
    let mut diag = 0.0;
    let mut to_surface = 0.0;
    for k in f.pairs.range(i) {
        let j = f.pairs.j[k] as usize;
        let g = l * f.pairs.gw(i, k);
        let r = f.pairs.r(i, k);
        let a = -2.0 * f.volume * f.pairs.rij(i, k).dot(&g) / (r * r + f.eta2);
        diag += a;
        // The particle itself (if its list held it) adds a zero to its diagonal: left out.
        if j != i {
            if row_of[j] != NO_ROW {
                entries.push((row_of[j], -a));
            } else if j < n_fluid && f.free_surface[j] {
                to_surface += a;
            }
        }
    }
    let mut b = -(rho / dt) * f.div_v[i] - f.gamma * rho * f.volume_error[i] / (dt * dt);
    if f.surface_pressure != 0.0 {
        b += to_surface * f.surface_pressure;
    }
    if !(diag > 0.0) {
        // No neighbour at all (cannot happen for a non-surface particle): hold p = 0.
        entries.clear();
        entries.push((row_of[i], 1.0));
        return 0.0;
    }
    // The pair list is ordered by particle index and holds a particle once, and the unknowns
    // are numbered in that order: the columns are already strictly increasing, and the diagonal
    // goes in between (what sorting the row gave, bit for bit; a row out of order would fail
    // the matrix's check).
    let me = row_of[i];
    let at = entries.partition_point(|e| e.0 < me);
    entries.insert(at, (me, diag));
    let inv = 1.0 / diag;
    for e in entries.iter_mut() {
        e.1 *= inv;
    }
    b * inv
}

/// Dummy row (Eq. 19-21): `p_d - sum_j w_mj p_j = -rho d_dm (v*_e - v_w) . n / dt`, a
/// free-surface neighbour's known pressure moved to the right-hand side (`+ w_mj p_s`), written
/// to `entries` (empty on entry); returns the right-hand side.
#[allow(clippy::too_many_arguments)]
fn dummy_row(
    k: usize,
    n_fluid: usize,
    f: &FluidRowInputs,
    d: &DummyRowInputs,
    row_of: &[u32],
    rho: Real,
    dt: Real,
    entries: &mut Vec<(u32, Real)>,
) -> Real {
    let b = d.boundary;
    let me = n_fluid + k;
    entries.push((row_of[me], 1.0));
    let mut to_surface = 0.0;
    for p in d.pairs.range(k) {
        let j = d.pairs.j[p] as usize;
        if row_of[j] != NO_ROW {
            entries.push((row_of[j], -d.weights[p]));
        } else if j < n_fluid && f.free_surface[j] {
            to_surface += d.weights[p];
        }
    }
    let ve = d.edge_velocity[b.edge_of[k]];
    compress(entries);
    let rhs = -rho * b.mirror_distance[k] * (ve - b.wall_velocity(k)).dot(&b.normal[k]) / dt;
    if f.surface_pressure != 0.0 {
        rhs + to_surface * f.surface_pressure
    } else {
        rhs
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::{generate, presets, GeometryOptions};
    use crate::kernel::{Kernel, WendlandC2};
    use crate::neighbours::CellGrid;

    /// A still tank `width` x `depth` (walls as high as it is wide) at spacing `dx`: its
    /// geometry, particles, and the positions of fluid then dummies, the fluid displaced off
    /// the lattice by up to a twentieth of a spacing so that the coefficients differ from row
    /// to row.
    fn displaced_tank(
        width: Real,
        depth: Real,
        dx: Real,
    ) -> (
        crate::geometry::Geometry,
        crate::geometry::GeneratedParticles,
        Vec<Vector>,
    ) {
        let geometry = presets::still_tank(width, depth, width);
        let g = generate(&geometry, dx, &GeometryOptions::default()).expect("valid");
        let nf = g.fluid.len();
        let mut pos = g.fluid.clone();
        pos.extend(g.dummies.iter().map(|d| d.position));
        for (i, r) in pos.iter_mut().enumerate().take(nf) {
            r.x += 0.1 * dx * ((i * 7919 % 13) as f64 / 13.0 - 0.5);
            r.y += 0.1 * dx * ((i * 104729 % 11) as f64 / 11.0 - 0.5);
        }
        (geometry, g, pos)
    }

    /// `compress` against a sort of the whole row, bit for bit: rows sorted, sorted but for the
    /// first entry (moved to the front, the back and inside, on a column of its own or on one
    /// already there), and in other orders (an entry out of place last, none in place).
    #[test]
    fn compressing_a_nearly_sorted_row_is_sorting_it() {
        let reference = |e: &[(u32, Real)]| {
            let mut e = e.to_vec();
            e.sort_by_key(|x| x.0);
            let mut out: Vec<(u32, Real)> = Vec::new();
            for (c, v) in e {
                match out.last_mut() {
                    Some(last) if last.0 == c => last.1 += v,
                    _ => out.push((c, v)),
                }
            }
            out
        };
        let value = |c: u32| 0.1 + (c as Real * 0.37).sin();
        let sorted: Vec<(u32, Real)> = [2u32, 5, 6, 9, 14, 15, 21]
            .iter()
            .map(|&c| (c, value(c)))
            .collect();
        let mut rows = vec![sorted.clone(), Vec::new(), vec![(3, 1.0)]];
        for key in [0u32, 5, 7, 14, 30] {
            let mut last = sorted.clone();
            last.push((key, 2.5));
            rows.push(last);
            let mut first = vec![(key, -1.25)];
            first.extend_from_slice(&sorted);
            rows.push(first);
        }
        rows.push(vec![
            (9, 1.0),
            (2, 2.0),
            (30, 3.0),
            (5, 4.0),
            (2, 0.5),
            (7, 6.0),
        ]);
        for row in rows {
            let mut e = row.clone();
            compress(&mut e);
            let r = reference(&row);
            assert_eq!(e.len(), r.len(), "{row:?}");
            for (a, b) in e.iter().zip(&r) {
                assert!(
                    a.0 == b.0 && a.1.to_bits() == b.1.to_bits(),
                    "{row:?}: {e:?}"
                );
            }
        }
    }

    #[test]
    fn checked_matrices_refuse_what_try_new_refuses() {
        // 3 x 3 with rows [0, 1], [2], [] and more rows than one parallel chunk.
        let ok = csr_checked(3, vec![0, 2, 3, 3], vec![0, 1, 2], vec![1.0, 2.0, 3.0]).unwrap();
        assert_eq!(ok.nnz(), 3);
        assert_eq!(ok.outer_view(1).unwrap().indices(), &[2]);
        let n = 3 * ROW_CHUNK + 5;
        let diag = |n: usize| (0..=n).collect::<Vec<usize>>();
        let ind: Vec<u32> = (0..n as u32).collect();
        assert!(csr_checked(n, diag(n), ind.clone(), vec![1.0; n]).is_ok());
        let bad = [
            // offsets: too few, not from 0, decreasing, not ending at the entry count
            csr_checked(3, vec![0, 2, 3], vec![0, 1, 2], vec![1.0; 3]),
            csr_checked(3, vec![1, 2, 3, 3], vec![0, 1, 2], vec![1.0; 3]),
            csr_checked(3, vec![0, 2, 1, 3], vec![0, 1, 2], vec![1.0; 3]),
            csr_checked(3, vec![0, 1, 2, 2], vec![0, 1, 2], vec![1.0; 3]),
            // values and columns of different lengths
            csr_checked(3, vec![0, 2, 3, 3], vec![0, 1, 2], vec![1.0; 2]),
            // a repeated and a decreasing column, a column out of range
            csr_checked(3, vec![0, 2, 3, 3], vec![1, 1, 2], vec![1.0; 3]),
            csr_checked(3, vec![0, 2, 3, 3], vec![1, 0, 2], vec![1.0; 3]),
            csr_checked(3, vec![0, 2, 3, 3], vec![0, 1, 3], vec![1.0; 3]),
        ];
        for (k, r) in bad.iter().enumerate() {
            assert!(r.is_err(), "case {k} accepted");
        }
        // A bad row in the last parallel chunk.
        let mut late = ind;
        late[n - 1] = n as u32;
        assert!(csr_checked(n, diag(n), late, vec![1.0; n]).is_err());
    }

    /// Pinning particles of a system to `p = 0` gives, bit for bit, the system assembled with
    /// them on the free surface: fluid rows (their neighbours' columns dropped), dummy rows
    /// (their mirror weights' columns dropped, the dummy's own two entries summed either way)
    /// and the numbering of the unknowns. The system has rows enough for several of the in-place
    /// compaction's chunks.
    #[test]
    fn pinning_equals_assembling_with_those_particles_on_the_surface() {
        let dx = 0.01;
        let (geometry, g, pos) = displaced_tank(0.4, 0.3, dx);
        let nf = g.fluid.len();
        let h = 1.3 * dx;
        let k = WendlandC2::new(h);
        let grid = CellGrid::build(&pos, k.support());
        let pairs = Pairs::build(&pos[..nf], &pos, &grid, &k, |i, j| i != j);
        let mut boundary = Boundary::new(&g, &geometry.walls, Vector::new(0.0, 1.0));
        boundary.active.iter_mut().for_each(|a| *a = true);
        let mirror_pairs = Pairs::build(&boundary.mirror, &pos, &grid, &k, |_, j| j < nf);
        let (weights, _) = boundary.mirror_weights(&mirror_pairs, &pos, h, true);
        let correction = vec![Matrix::identity(); nf];
        let div_v: Vec<Real> = (0..nf).map(|i| ((i % 17) as f64 - 8.0) * 0.01).collect();
        let volume_error: Vec<Real> = (0..nf).map(|i| ((i % 5) as f64 - 2.0) * 1e-4).collect();
        let edge_velocity: Vec<Vector> = (0..boundary.edges.len())
            .map(|e| Vector::new(0.01 * (e % 3) as f64, -0.02 * (e % 2) as f64))
            .collect();
        let top = pos[..nf].iter().map(|r| r.y).fold(f64::MIN, f64::max);
        let surface: Vec<bool> = pos[..nf].iter().map(|r| r.y > top - 0.6 * dx).collect();
        let build_into = |free_surface: &[bool], storage: PpeStorage| {
            assemble_into(
                nf,
                &FluidRowInputs {
                    pairs: &pairs,
                    correction: &correction,
                    free_surface,
                    surface_pressure: 0.0,
                    div_v: &div_v,
                    volume_error: &volume_error,
                    gamma: 0.05,
                    volume: dx * dx,
                    eta2: (0.1 * h).powi(2),
                },
                &DummyRowInputs {
                    boundary: &boundary,
                    pairs: &mirror_pairs,
                    weights: &weights,
                    edge_velocity: &edge_velocity,
                },
                1000.0,
                1e-3,
                storage,
            )
            .expect("finite")
        };
        let build = |free_surface: &[bool]| build_into(free_surface, PpeStorage::default());
        let first = build(&surface);
        // Every seventh interior fluid particle, including some next to the walls, and one
        // surface particle (it has no row: its flag is ignored).
        let mut pinned = vec![false; pos.len()];
        let mut n_pinned = 0;
        for i in 0..nf {
            if !surface[i] && i % 7 == 3 {
                pinned[i] = true;
                n_pinned += 1;
            }
        }
        let surface_one = surface.iter().position(|&s| s).expect("a surface");
        pinned[surface_one] = true;
        assert!(n_pinned > 20, "{n_pinned} pinned");
        let first_rows = first.particle_of.len();
        assert!(first_rows > 3 * ROW_CHUNK, "{first_rows} rows");
        let pinned_sys = first.pin_to_zero(&pinned);
        let mut flags = surface.clone();
        for i in 0..nf {
            flags[i] |= pinned[i];
        }
        let direct = build(&flags);
        assert_eq!(pinned_sys.particle_of, direct.particle_of);
        assert_eq!(pinned_sys.row_of, direct.row_of);
        assert_eq!(pinned_sys.particle_of.len(), first_rows - n_pinned);
        assert_eq!(
            pinned_sys.matrix.indptr().raw_storage(),
            direct.matrix.indptr().raw_storage()
        );
        assert_eq!(pinned_sys.matrix.indices(), direct.matrix.indices());
        let bits = |v: &[Real]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(pinned_sys.matrix.data()), bits(direct.matrix.data()));
        assert_eq!(bits(&pinned_sys.rhs), bits(&direct.rhs));
        // Pinning twice is pinning the union.
        let mut more = vec![false; pos.len()];
        for i in (0..nf).filter(|i| i % 11 == 5) {
            more[i] = true;
            flags[i] = true;
        }
        let twice = pinned_sys.pin_to_zero(&more);
        let direct = build(&flags);
        assert_eq!(twice.particle_of, direct.particle_of);
        assert_eq!(bits(twice.matrix.data()), bits(direct.matrix.data()));
        assert_eq!(twice.matrix.indices(), direct.matrix.indices());
        // Assembled into the arrays of another system (larger: fewer particles on the surface),
        // which are longer and hold other entries: the same system, in those arrays.
        let larger = build(&surface);
        let room = larger.matrix.data().len();
        let reused = build_into(&flags, larger.into_storage());
        assert!(reused.matrix.data().len() < room);
        assert_eq!(reused.particle_of, direct.particle_of);
        assert_eq!(
            reused.matrix.indptr().raw_storage(),
            direct.matrix.indptr().raw_storage()
        );
        assert_eq!(reused.matrix.indices(), direct.matrix.indices());
        assert_eq!(bits(reused.matrix.data()), bits(direct.matrix.data()));
        assert_eq!(bits(&reused.rhs), bits(&direct.rhs));
        // And into the arrays of a smaller one, which grow.
        let smaller = build(&flags).into_storage();
        let grown = build_into(&surface, smaller);
        let fresh = build(&surface);
        assert_eq!(grown.matrix.indices(), fresh.matrix.indices());
        assert_eq!(bits(grown.matrix.data()), bits(fresh.matrix.data()));
    }

    /// A free-surface pressure `p_s` adds itself to the whole solution: the fluid rows hold
    /// pressure differences (each diagonal is the sum of the row's coefficients, surface
    /// neighbours included) and a dummy's mirror weights sum to one, so the system with the
    /// surface at `p_s` is solved by the one with the surface at zero plus `p_s`. Checked on a
    /// displaced still tank with random-like sources, solved to 1e-12 both ways.
    #[test]
    fn a_surface_pressure_adds_itself_to_the_solution() {
        use crate::linsolve::{BiCgStab, LinearSolver, Preconditioner};
        let dx = 0.01;
        let (geometry, g, pos) = displaced_tank(0.3, 0.2, dx);
        let nf = g.fluid.len();
        let h = 1.3 * dx;
        let k = WendlandC2::new(h);
        let grid = CellGrid::build(&pos, k.support());
        let pairs = Pairs::build(&pos[..nf], &pos, &grid, &k, |i, j| i != j);
        let mut boundary = Boundary::new(&g, &geometry.walls, Vector::new(0.0, 1.0));
        let mirror_pairs = Pairs::build(&boundary.mirror, &pos, &grid, &k, |_, j| j < nf);
        // Active as the solver makes them: fluid within the support of the mirror point.
        for d in 0..boundary.len() {
            boundary.active[d] = !mirror_pairs.range(d).is_empty();
        }
        let (weights, _) = boundary.mirror_weights(&mirror_pairs, &pos, h, true);
        let sums: Vec<Real> = (0..boundary.len())
            .filter(|&d| boundary.active[d])
            .map(|d| mirror_pairs.range(d).map(|p| weights[p]).sum())
            .collect();
        let correction = vec![Matrix::identity(); nf];
        let div_v: Vec<Real> = (0..nf).map(|i| ((i % 17) as f64 - 8.0) * 0.01).collect();
        let volume_error = vec![0.0; nf];
        let edge_velocity: Vec<Vector> = (0..boundary.edges.len())
            .map(|e| Vector::new(0.01 * (e % 3) as f64, -0.02 * (e % 2) as f64))
            .collect();
        let top = pos[..nf].iter().map(|r| r.y).fold(f64::MIN, f64::max);
        let surface: Vec<bool> = pos[..nf].iter().map(|r| r.y > top - 0.6 * dx).collect();
        // A dummy whose mirror stencil reaches the surface: the corner of a side wall.
        let reaching = (0..boundary.len()).any(|d| {
            mirror_pairs
                .range(d)
                .any(|p| (mirror_pairs.j[p] as usize) < nf && surface[mirror_pairs.j[p] as usize])
        });
        assert!(reaching, "no dummy row reaches the surface");
        let solve = |p_s: Real| {
            let system = assemble(
                nf,
                &FluidRowInputs {
                    pairs: &pairs,
                    correction: &correction,
                    free_surface: &surface,
                    surface_pressure: p_s,
                    div_v: &div_v,
                    volume_error: &volume_error,
                    gamma: 0.0,
                    volume: dx * dx,
                    eta2: (0.1 * h).powi(2),
                },
                &DummyRowInputs {
                    boundary: &boundary,
                    pairs: &mirror_pairs,
                    weights: &weights,
                    edge_velocity: &edge_velocity,
                },
                1000.0,
                1e-3,
            )
            .expect("finite");
            let mut x = vec![0.0; system.rhs.len()];
            BiCgStab::new(Preconditioner::Ilu0)
                .with_tolerance(1e-12)
                .solve(&system.matrix, &system.rhs, &mut x)
                .expect("converges");
            x
        };
        let p_s = 49.05; // rho g dx / 2 at dx = 0.01
        let (zero, offset) = (solve(0.0), solve(p_s));
        let scale = zero.iter().fold(0.0_f64, |m, x| m.max(x.abs()));
        let worst = zero
            .iter()
            .zip(&offset)
            .map(|(a, b)| (b - a - p_s).abs())
            .fold(0.0, f64::max);
        // The mirror weights sum to one up to rounding; the solves' own error is 1e-12 of the
        // right-hand side's scale, and the bound is 1e-7 of the solution's: an offset that
        // missed the dummy rows or a row's surface share would leave errors of order p_s.
        let off_one = sums.iter().map(|s| (s - 1.0).abs()).fold(0.0, f64::max);
        assert!(off_one < 1e-9, "mirror weights sum to 1 within {off_one}");
        assert!(
            worst < 1e-7 * (scale + p_s),
            "offset solution off by {worst} Pa (scale {scale} Pa)"
        );
    }
}
