//! Smoothed-aggregation algebraic multigrid (Vaněk, Mandel & Brezina 1996), used as a
//! preconditioner: one V-cycle per application.
//!
//! # Set-up
//!
//! The hierarchy is built for `D^-1 A` (every row divided by its diagonal, the residual likewise
//! on application), so that the row scaling of the matrix does not matter. `D^-1 A` is not
//! stored: the finest level reads the caller's matrix through the row scale, entry by entry
//! (`a_ij * (1 / a_ii)`, the value a scaled copy would hold), at the set-up and in every cycle,
//! so [`Amg::apply`] takes the matrix the hierarchy was set up for. Only the coarser levels are
//! stored. Level by level:
//!
//! 1. **Strength.** `j` is strongly connected to `i` when `|a_ij| >= theta sqrt(|a_ii a_jj|)`
//!    ([`Amg::strength_threshold`], 0.08 by default, a common choice in two dimensions).
//! 2. **Aggregation** (the three greedy passes of Vaněk et al.). Pass 1 walks the unknowns in
//!    order and makes an aggregate of every unknown whose strong neighbours are all still free,
//!    together with those neighbours. Pass 2 attaches each unknown left over to the pass-1
//!    aggregate it is most strongly connected to. Pass 3 groups what is still left (unknowns with
//!    no strong connection to an aggregate) with their free strong neighbours.
//! 3. **Prolongation.** The tentative prolongator `P0` is piecewise constant over the aggregates
//!    (the constant is the near null space of the PPE: a Laplacian with unit row scaling). It is
//!    smoothed by one damped Jacobi step with the filtered matrix `A_F` (the strong connections,
//!    the weak ones added to the diagonal so that row sums are kept):
//!    `P = (I - omega D_F^-1 A_F) P0`, `omega = 4 / (3 rho)`, `rho` the spectral radius of
//!    `D^-1 A` estimated by eight power iterations, times 1.1 (the estimate approaches it from
//!    below), capped by the Gershgorin bound.
//! 4. **Coarse operator.** `A_c = R A P` with `R = P^T` (Galerkin).
//!
//! Coarsening stops when a level has at most [`Amg::coarse_size`] unknowns (solved exactly by a
//! dense LU), when aggregation no longer cuts the number of unknowns by a third (to at most two
//! thirds; halving, the rule before, left the dam break's hierarchies with a dense coarsest level
//! of 230-300 unknowns, factorised at every build and solved at every cycle), or after
//! [`MAX_LEVELS`] levels.
//!
//! # Application
//!
//! A V-cycle with damped Jacobi smoothing (`omega = 4 / (3 rho)` again), [`Amg::pre_sweeps`]
//! before and [`Amg::post_sweeps`] after the coarse-grid correction, from a zero initial guess.
//! The cycle is a fixed linear operator, so it can precondition BiCGStab. Every kernel
//! (Jacobi, matrix-vector products, restriction, prolongation) is parallel over rows and sums
//! each row in storage order, and the set-up is sequential or row-parallel with per-row sums in
//! a fixed order: the result does not depend on the thread count.
//!
//! # Reuse
//!
//! [`Amg::setup_keyed`] lets one hierarchy serve a run of systems whose rows carry stable keys
//! (the PPE's particle ids), as consecutive time steps' systems differ little: the finest level
//! is the new matrix with its own inverse diagonal (and the built-for system's spectral radius
//! for the damping), the prolongator to the next level is the built one with its rows taken by
//! key (rows of new keys get none: the smoother alone treats them), and the coarser levels,
//! which make up most of the set-up's cost (the Galerkin products), are kept. It is built anew
//! after [`Amg::reuse_limit`] systems, once the solves after the first have taken
//! [`REUSE_EXTRA_ITERATIONS`] more iterations than the first (summed; about the cost of a build),
//! or when fewer than [`REUSE_MIN_KNOWN`] of the keys are known. What a kept hierarchy serves
//! worst is unknowns eliminated inside the domain (Dirichlet points its coarse levels do not
//! know: on the dam break after the impact, the particles the cavitation passes pin to p = 0,
//! about 130 of 7,500 per step; its solves then take 8-9 iterations instead of 5-6).
//!
//! Unlike ILU(0), whose iterations grow with the number of unknowns (like `1/dx` for a
//! Laplacian), the number of Krylov iterations with this preconditioner stays nearly constant as
//! the particle count grows, and its application runs in parallel (the aggregation of the
//! set-up, a greedy pass, and the coarsest LU are sequential).

use super::csr::{with_csr, CsrRef};
use super::vecops::{norm2, sparse_dot};
use super::{CsrMatrix, SolveError};

/// Largest number of levels of the hierarchy, the finest included.
pub const MAX_LEVELS: usize = 25;

/// Rows from which the kernels of this module run in parallel.
const PAR_ROWS: usize = 4096;

/// Rows per parallel task.
const CHUNK_ROWS: usize = 1024;

/// Rows from which the V-cycle's row loops (products, sweeps, prolongation) are shared with the
/// solve's team, and the rows of each of their tasks. Small tasks: a loop of the finest level
/// of the dam break at dx = 5 mm (about 6,300 rows) in tasks of 1,024 rows left one thread
/// idle for up to a task at its end, and its second level (about 1,000 rows) ran on one thread.
/// Each row is summed alone, so the split changes no result.
const CYCLE_PAR_ROWS: usize = 512;
const CYCLE_CHUNK_ROWS: usize = 256;

/// Coarse rows per parallel task of the Galerkin product.
const GALERKIN_BLOCK_ROWS: usize = 128;

const FREE: u32 = u32::MAX;

/// Sparse matrix in compressed sparse row form with 32-bit column indices.
///
/// Every column index is less than `ncols`: [`Rows::row_dot`] reads the vector at them
/// unchecked. The two constructors keep it: [`build_blocks`] files each column through a marker
/// of `ncols` entries (which panics on a larger one) and [`transpose_rows`] stores row numbers.
#[derive(Clone, Debug, Default)]
struct Csr {
    nrows: usize,
    ncols: usize,
    indptr: Vec<usize>,
    indices: Vec<u32>,
    values: Vec<f64>,
}

impl Csr {
    #[inline]
    fn row(&self, i: usize) -> (&[u32], &[f64]) {
        let (s, e) = (self.indptr[i], self.indptr[i + 1]);
        (&self.indices[s..e], &self.values[s..e])
    }

    /// `y = A x`.
    fn mul_vec(&self, x: &[f64], y: &mut [f64]) {
        self.product(x, y, false);
    }

    /// `y += A x`.
    fn mul_vec_add(&self, x: &[f64], y: &mut [f64]) {
        self.product(x, y, true);
    }

    /// `y = A x`, or `y += A x` with `add`; rows in parallel for large matrices.
    fn product(&self, x: &[f64], y: &mut [f64], add: bool) {
        product(self, x, y, add);
    }

    /// The transpose, columns of each row in increasing order.
    fn transpose(&self) -> Csr {
        transpose_rows(self.nrows, self.ncols, |i| self.row(i))
    }
}

/// The transpose of the `nrows x ncols` matrix whose row `i` is `row(i)` (columns, values),
/// columns of each row of the result in increasing order.
fn transpose_rows<'a>(
    nrows: usize,
    ncols: usize,
    row: impl Fn(usize) -> (&'a [u32], &'a [f64]),
) -> Csr {
    let mut count = vec![0usize; ncols + 1];
    for i in 0..nrows {
        for &c in row(i).0 {
            count[c as usize + 1] += 1;
        }
    }
    for k in 0..ncols {
        count[k + 1] += count[k];
    }
    let nnz = count[ncols];
    let indptr = count.clone();
    let mut next = count;
    let mut indices = vec![0u32; nnz];
    let mut values = vec![0.0; nnz];
    for i in 0..nrows {
        let (cols, vals) = row(i);
        for (&c, &v) in cols.iter().zip(vals) {
            let p = next[c as usize];
            indices[p] = i as u32;
            values[p] = v;
            next[c as usize] += 1;
        }
    }
    Csr {
        nrows: ncols,
        ncols: nrows,
        indptr,
        indices,
        values,
    }
}

/// Row access shared by the stored levels ([`Csr`]), the caller's matrix ([`CsrRef`]) and the
/// finest operator `D^-1 A` ([`Scaled`]), which the hierarchy does not copy: every function of
/// the set-up and the cycle reads a level through it, entry by entry in storage order.
trait Rows: Sync {
    fn nrows(&self) -> usize;
    fn ncols(&self) -> usize;
    /// Stored entries.
    fn nnz(&self) -> usize;
    /// Stored entries of row `i`.
    fn row_len(&self, i: usize) -> usize;
    /// Entries `(column, value)` of row `i`, in storage order.
    fn entries(&self, i: usize) -> impl Iterator<Item = (u32, f64)> + '_;
    /// Row `i` times `x`, summed in storage order; panics when `x` is shorter than a row of
    /// the matrix.
    fn row_dot(&self, i: usize, x: &[f64]) -> f64;
}

impl Rows for Csr {
    fn nrows(&self) -> usize {
        self.nrows
    }
    fn ncols(&self) -> usize {
        self.ncols
    }
    fn nnz(&self) -> usize {
        self.values.len()
    }
    fn row_len(&self, i: usize) -> usize {
        self.indptr[i + 1] - self.indptr[i]
    }
    #[inline]
    fn entries(&self, i: usize) -> impl Iterator<Item = (u32, f64)> + '_ {
        let (cols, vals) = self.row(i);
        cols.iter().copied().zip(vals.iter().copied())
    }
    #[inline]
    fn row_dot(&self, i: usize, x: &[f64]) -> f64 {
        assert!(x.len() >= self.ncols);
        let (cols, vals) = self.row(i);
        // SAFETY: every column index is below `ncols` (the invariant of the type).
        unsafe { sparse_dot(cols, vals, x) }
    }
}

impl Rows for CsrRef<'_> {
    fn nrows(&self) -> usize {
        self.nrows
    }
    fn ncols(&self) -> usize {
        self.ncols
    }
    fn nnz(&self) -> usize {
        self.indices.len()
    }
    fn row_len(&self, i: usize) -> usize {
        self.indptr[i + 1] - self.indptr[i]
    }
    #[inline]
    fn entries(&self, i: usize) -> impl Iterator<Item = (u32, f64)> + '_ {
        let (cols, vals) = self.row(i);
        cols.iter().copied().zip(vals.iter().copied())
    }
    #[inline]
    fn row_dot(&self, i: usize, x: &[f64]) -> f64 {
        assert!(x.len() >= self.ncols);
        let (cols, vals) = self.row(i);
        // SAFETY: every column index is below `ncols` (the invariant of the type).
        unsafe { sparse_dot(cols, vals, x) }
    }
}

/// `D^-1 A` without a copy: row `i` of `a` times `scale[i]`, each entry `a_ij * scale[i]` (the
/// value a scaled copy would store, bit for bit).
struct Scaled<'a, 'b> {
    a: &'a CsrRef<'b>,
    scale: &'a [f64],
}

impl Rows for Scaled<'_, '_> {
    fn nrows(&self) -> usize {
        self.a.nrows
    }
    fn ncols(&self) -> usize {
        self.a.ncols
    }
    fn nnz(&self) -> usize {
        self.a.indices.len()
    }
    fn row_len(&self, i: usize) -> usize {
        self.a.row_len(i)
    }
    #[inline]
    fn entries(&self, i: usize) -> impl Iterator<Item = (u32, f64)> + '_ {
        let (cols, vals) = self.a.row(i);
        let s = self.scale[i];
        cols.iter().copied().zip(vals.iter().map(move |&v| v * s))
    }
    /// `scale[i] * (row i of a) . x`: the row's scale applied once to its sum, not to every
    /// entry (the products differ from those of the scaled entries by round-off only).
    #[inline]
    fn row_dot(&self, i: usize, x: &[f64]) -> f64 {
        assert!(x.len() >= self.a.ncols);
        let (cols, vals) = self.a.row(i);
        // SAFETY: every column index of a `CsrRef` is below its `ncols`.
        self.scale[i] * unsafe { sparse_dot(cols, vals, x) }
    }
}

/// `y = A x`, or `y += A x` with `add`; rows in parallel for large matrices, each row summed in
/// storage order.
fn product<M: Rows>(a: &M, x: &[f64], y: &mut [f64], add: bool) {
    par_rows(y, |first, out| {
        for (k, yi) in out.iter_mut().enumerate() {
            let s = a.row_dot(first + k, x);
            *yi = if add { *yi + s } else { s };
        }
    });
}

/// `A B` by Gustavson's row-by-row algorithm; the columns of a row come in the order they are
/// first reached, and each entry is summed in a fixed order. (The set-up forms its products
/// with [`galerkin`]; this is the reference the tests compare it with.)
#[cfg(test)]
fn matmul<M: Rows>(a: &M, b: &Csr) -> Csr {
    build_rows(a.nrows(), b.ncols, |i, acc| {
        for (k, aik) in a.entries(i) {
            let (bc, bv) = b.row(k as usize);
            for (&j, &bkj) in bc.iter().zip(bv) {
                acc.add(j, aik * bkj);
            }
        }
    })
}

/// Sums the entries of one row being built: `marker[j]` is the position of column `j` in the
/// block's storage while the row is open, `usize::MAX` otherwise.
struct RowAccumulator<'a> {
    marker: &'a mut [usize],
    indices: Vec<u32>,
    values: Vec<f64>,
}

impl RowAccumulator<'_> {
    #[inline]
    fn add(&mut self, j: u32, v: f64) {
        let m = self.marker[j as usize];
        if m == usize::MAX {
            self.marker[j as usize] = self.indices.len();
            self.indices.push(j);
            self.values.push(v);
        } else {
            self.values[m] += v;
        }
    }
}

/// Builds an `nrows x ncols` matrix row by row, `row(i, acc)` adding the entries of row `i`
/// (duplicates summed, columns in the order first added). Blocks of rows are built in parallel
/// for large matrices and concatenated in order, so the result does not depend on the thread
/// count.
fn build_rows(
    nrows: usize,
    ncols: usize,
    row: impl Fn(usize, &mut RowAccumulator<'_>) + Sync,
) -> Csr {
    let parallel = nrows >= PAR_ROWS;
    build_blocks(
        nrows,
        ncols,
        CHUNK_ROWS,
        parallel,
        |_, _, _| (),
        |i, _, acc| row(i, acc),
    )
}

/// [`build_rows`] with data made for each block of rows: `prepare(first, last, marker)` makes
/// it before the block's rows `first..last` are built (`marker`, of `ncols` entries all
/// `usize::MAX`, is free for its use if it leaves it so), and `row(i, data, acc)` reads it.
/// With `parallel`, blocks of `block_rows` rows are built in parallel; otherwise all rows are
/// one block. The result is the same either way.
fn build_blocks<D>(
    nrows: usize,
    ncols: usize,
    block_rows: usize,
    parallel: bool,
    prepare: impl Fn(usize, usize, &mut [usize]) -> D + Sync,
    row: impl Fn(usize, &D, &mut RowAccumulator<'_>) + Sync,
) -> Csr {
    let block = |first: usize, last: usize, marker: &mut Vec<usize>| {
        marker.resize(ncols, usize::MAX);
        let data = prepare(first, last, marker);
        sum_rows(first..last, marker, |i, acc| row(i, &data, acc))
    };
    let blocks: Vec<RowBlock> = if !parallel {
        let mut marker = Vec::new();
        vec![block(0, nrows, &mut marker)]
    } else {
        let block_rows = block_rows.max(1);
        let mut slots: Vec<Option<RowBlock>> =
            (0..nrows.div_ceil(block_rows)).map(|_| None).collect();
        super::team::chunks_mut_init(&mut slots, 1, Vec::new, |marker, b, slot| {
            let s = b * block_rows;
            slot[0] = Some(block(s, (s + block_rows).min(nrows), marker));
        });
        slots
            .into_iter()
            .map(|b| b.expect("every block is built"))
            .collect()
    };
    let nnz: usize = blocks.iter().map(|b| b.indices.len()).sum();
    let mut out = Csr {
        nrows,
        ncols,
        indptr: Vec::with_capacity(nrows + 1),
        indices: Vec::with_capacity(nnz),
        values: Vec::with_capacity(nnz),
    };
    out.indptr.push(0);
    for b in blocks {
        let base = out.indices.len();
        out.indptr.extend(b.offsets[1..].iter().map(|&o| base + o));
        out.indices.extend_from_slice(&b.indices);
        out.values.extend_from_slice(&b.values);
    }
    out
}

/// Rows summed by [`sum_rows`]: their columns and values, row after row, and where each row
/// starts in them (one offset more than rows, the first 0).
struct RowBlock {
    offsets: Vec<usize>,
    indices: Vec<u32>,
    values: Vec<f64>,
}

/// Sums the rows `rows` (in that order) with `row(i, acc)`; `marker` has an entry per column,
/// all `usize::MAX`, and is left so.
fn sum_rows(
    rows: impl ExactSizeIterator<Item = usize>,
    marker: &mut [usize],
    row: impl Fn(usize, &mut RowAccumulator<'_>),
) -> RowBlock {
    let n = rows.len();
    let mut offsets = Vec::with_capacity(n + 1);
    offsets.push(0);
    let mut acc = RowAccumulator {
        marker,
        indices: Vec::with_capacity(16 * n),
        values: Vec::with_capacity(16 * n),
    };
    for i in rows {
        let start = acc.indices.len();
        row(i, &mut acc);
        for &j in &acc.indices[start..] {
            acc.marker[j as usize] = usize::MAX;
        }
        offsets.push(acc.indices.len());
    }
    // Without the capacity beyond the entries (16 a row was reserved), which would otherwise be
    // held until the blocks are copied into the matrix.
    acc.indices.shrink_to_fit();
    acc.values.shrink_to_fit();
    RowBlock {
        offsets,
        indices: acc.indices,
        values: acc.values,
    }
}

/// The Galerkin product `R A P` (`R = P^T`), the same sums in the same order as
/// `matmul(r, &matmul(a, p))`, without holding `A P`: each block of coarse rows makes the rows
/// of `A P` it reads (the fine rows of its restriction rows), so only the blocks being built
/// hold any. Rows of `A P` read by two blocks are made by both.
fn galerkin<M: Rows>(r: &Csr, a: &M, p: &Csr) -> Csr {
    let ap_row = |i: usize, acc: &mut RowAccumulator<'_>| {
        for (k, aik) in a.entries(i) {
            let (pc, pv) = p.row(k as usize);
            for (&j, &pkj) in pc.iter().zip(pv) {
                acc.add(j, aik * pkj);
            }
        }
    };
    // Blocks of coarse rows are built in parallel once the finer level is large: a coarse
    // level has a few times fewer rows than its finer one (977 under 6,341 on the dam break at
    // dx = 5 mm), and each of its rows costs many of the finer level's, so the blocks are
    // smaller than `build_rows`'s.
    let parallel = a.nrows() >= PAR_ROWS && r.nrows > GALERKIN_BLOCK_ROWS;
    build_blocks(
        r.nrows,
        p.ncols,
        GALERKIN_BLOCK_ROWS,
        parallel,
        |first, last, marker| {
            let mut fine: Vec<u32> = r.indices[r.indptr[first]..r.indptr[last]].to_vec();
            fine.sort_unstable();
            fine.dedup();
            let ap = sum_rows(fine.iter().map(|&i| i as usize), marker, ap_row);
            (fine, ap)
        },
        |c, (fine, ap), acc| {
            let (rc, rv) = r.row(c);
            for (&i, &rci) in rc.iter().zip(rv) {
                // `fine` holds every column of this block's rows of `R`.
                let Ok(k) = fine.binary_search(&i) else {
                    continue;
                };
                let (s, e) = (ap.offsets[k], ap.offsets[k + 1]);
                for (&j, &v) in ap.indices[s..e].iter().zip(&ap.values[s..e]) {
                    acc.add(j, rci * v);
                }
            }
        },
    )
}

/// One level of the hierarchy.
#[derive(Clone, Debug, Default)]
struct Level {
    /// Operator of this level; on the finest level only its size, the operator being the
    /// caller's matrix scaled by [`Amg`]'s row scale (`fine`).
    a: Csr,
    /// Whether the operator is the caller's matrix (the finest level of a hierarchy of more
    /// than one level), not `a`.
    fine: bool,
    /// Stored entries of the operator.
    nnz: usize,
    /// `omega / a_ii` of the damped Jacobi smoother.
    scaled_inv_diag: Vec<f64>,
    /// Spectral-radius estimate of `D^-1 A` (`omega = 4 / (3 rho)`).
    rho: f64,
    /// Prolongation from the next coarser level (`n x n_coarse`); empty on the coarsest level,
    /// and on the finest level of a kept hierarchy, which reads it through `p_rows`.
    p: Csr,
    /// On the finest level of a kept hierarchy ([`Amg::setup_keyed`]; otherwise empty): row `i`
    /// of the prolongation is row `p_rows[i]` of the kept one ([`Frozen::p`]), none for
    /// [`FREE`]. The prolongator is held once, not copied for every system it serves.
    p_rows: Vec<u32>,
    /// Restriction to the next coarser level (`P^T`).
    r: Csr,
}

/// Dense LU factors of the coarsest operator.
#[derive(Clone, Debug)]
struct CoarseLu(nalgebra::LU<f64, nalgebra::Dyn, nalgebra::Dyn>);

/// Scratch vectors of one V-cycle, per level.
#[derive(Clone, Debug, Default)]
pub struct AmgWork {
    x: Vec<Vec<f64>>,
    b: Vec<Vec<f64>>,
    t: Vec<Vec<f64>>,
}

/// Smoothed-aggregation algebraic multigrid preconditioner (see the module documentation).
#[derive(Clone, Debug)]
pub struct Amg {
    /// Strength-of-connection threshold `theta`. Default 0.08.
    pub strength_threshold: f64,
    /// Largest coarsest level, solved by a dense LU. Default 128.
    pub coarse_size: usize,
    /// Jacobi sweeps before the coarse-grid correction. Default 2.
    pub pre_sweeps: usize,
    /// Jacobi sweeps after the coarse-grid correction. Default 2.
    pub post_sweeps: usize,
    /// Most systems one hierarchy serves through [`Amg::setup_keyed`] before it is built anew
    /// (the one it was built for included); `BiCgStab` sets it from its `amg_reuse`. Default 1:
    /// every set-up builds.
    pub(crate) reuse_limit: usize,
    levels: Vec<Level>,
    coarse: Option<CoarseLu>,
    /// `1 / a_ii` of the matrix given to [`Amg::setup`]: the hierarchy is built for `D^-1 A`.
    row_scale: Vec<f64>,
    /// What a keyed set-up keeps to serve later systems.
    frozen: Option<Frozen>,
}

/// A hierarchy kept for later systems by [`Amg::setup_keyed`]: its coarse levels serve them
/// unchanged, its finest prolongator is read by their rows through the key map.
#[derive(Clone, Debug)]
struct Frozen {
    /// Row of the built-for matrix of every key, [`FREE`] for a key it did not have.
    row_of_key: Vec<u32>,
    /// The finest prolongator as built, rows in the built-for matrix's order.
    p: Csr,
    /// Spectral-radius estimate of the built-for `D^-1 A`, kept for the smoother's damping.
    rho: f64,
    /// Systems served, the built-for one included.
    served: usize,
    /// Krylov iterations of the solve with the built-for system.
    first_iterations: Option<usize>,
    /// Iterations the later solves took beyond `first_iterations`, summed.
    extra_iterations: usize,
}

/// Fewest rows of a system, as a fraction, whose keys a kept hierarchy must know to serve it.
pub const REUSE_MIN_KNOWN: f64 = 0.9;

/// Krylov iterations a kept hierarchy may cost beyond those of its first solve, summed over the
/// solves it serves, before it is built anew: about what a build costs. On the dam break at
/// dx = 5 mm (7,500 unknowns) from t = 1.5 s, a build took 9.6 ms and an iteration 1.8 ms on one
/// thread, 8.4 and 1.1 ms on two; over 100 steps there 8 gave a 10 % cheaper solve than 4 on two
/// threads (6 and 12 between them) and the same on one.
pub const REUSE_EXTRA_ITERATIONS: usize = 8;

impl Default for Amg {
    fn default() -> Self {
        Amg {
            strength_threshold: 0.08,
            coarse_size: 128,
            pre_sweeps: 2,
            post_sweeps: 2,
            reuse_limit: 1,
            levels: Vec::new(),
            coarse: None,
            row_scale: Vec::new(),
            frozen: None,
        }
    }
}

impl Amg {
    /// Builds the hierarchy of `a` with the default settings.
    ///
    /// # Errors
    ///
    /// As [`Amg::setup`].
    pub fn new(a: &CsrMatrix) -> Result<Self, SolveError> {
        let mut m = Amg::default();
        m.setup(a)?;
        Ok(m)
    }

    /// (Re)builds the hierarchy of `a` with the current settings.
    ///
    /// # Errors
    ///
    /// [`SolveError::Dimension`] for a non-square matrix; [`SolveError::Preconditioner`] for a
    /// zero, missing or non-finite diagonal entry (naming the row) on any level, or a singular
    /// coarsest operator. After an error the preconditioner is empty.
    pub fn setup(&mut self, a: &CsrMatrix) -> Result<(), SolveError> {
        if a.rows() != a.cols() {
            return Err(SolveError::Dimension(format!(
                "AMG: matrix is {}x{}, not square",
                a.rows(),
                a.cols()
            )));
        }
        with_csr(a, |m| self.setup_csr(m))
    }

    pub(crate) fn setup_csr(&mut self, a: &CsrRef<'_>) -> Result<(), SolveError> {
        self.levels.clear();
        self.coarse = None;
        self.frozen = None;
        if a.nrows > u32::MAX as usize {
            return Err(SolveError::Dimension(format!(
                "AMG: {} unknowns, more than its 32-bit indices hold",
                a.nrows
            )));
        }
        let r = inverse_diagonal(a, 0).and_then(|(inv, _)| {
            self.row_scale = inv;
            self.build(a)
        });
        if r.is_err() {
            self.forget();
        }
        r
    }

    /// Set-up for a system whose rows carry keys (`keys[i]` names row `i`, the same key the same
    /// unknown from one system to the next, such as a particle's id), which may serve it with the
    /// hierarchy of an earlier keyed system: the finest level is that of `a` (its operator and
    /// smoother, rebuilt), the prolongator to the next level is the kept one with its rows
    /// re-indexed by key (rows of keys it did not have are left out of the coarse correction),
    /// and the coarser levels are the kept ones. The hierarchy is built anew when there is none,
    /// when it has served [`Amg::reuse_limit`] systems, when the solves after its first have
    /// taken more than [`REUSE_EXTRA_ITERATIONS`] iterations beyond the first's, summed
    /// ([`Amg::record_iterations`]), or when fewer than [`REUSE_MIN_KNOWN`] of `a`'s keys are
    /// known to it. Whether it builds or serves depends on the systems and iterations since the
    /// last build alone; [`Amg::forget`] starts afresh. Returns whether it built.
    ///
    /// # Errors
    ///
    /// As [`Amg::setup`], and [`SolveError::Dimension`] when `keys` does not have a key per row.
    pub(crate) fn setup_keyed(&mut self, a: &CsrRef<'_>, keys: &[u32]) -> Result<bool, SolveError> {
        if keys.len() != a.nrows {
            return Err(SolveError::Dimension(format!(
                "AMG: {} row keys for a matrix of {} rows",
                keys.len(),
                a.nrows
            )));
        }
        let reuse = self.reuse_limit > 1
            && self.frozen.as_ref().is_some_and(|f| {
                f.served < self.reuse_limit && f.extra_iterations <= REUSE_EXTRA_ITERATIONS
            });
        if reuse {
            match self.refresh_finest(a, keys) {
                Ok(true) => return Ok(false),
                Ok(false) => {}
                Err(e) => {
                    self.forget();
                    return Err(e);
                }
            }
        }
        self.setup_csr(a)?;
        if self.reuse_limit > 1 && self.levels.len() > 1 {
            self.frozen = freeze(keys, &mut self.levels[0]);
        }
        Ok(true)
    }

    /// Serves `a` with the kept hierarchy (see [`Amg::setup_keyed`]); `Ok(false)` when too few
    /// of its keys are known.
    fn refresh_finest(&mut self, a: &CsrRef<'_>, keys: &[u32]) -> Result<bool, SolveError> {
        let Some(frozen) = self.frozen.as_mut() else {
            return Ok(false);
        };
        let known = |k: u32| {
            frozen
                .row_of_key
                .get(k as usize)
                .copied()
                .filter(|&r| r != FREE)
        };
        let n_known = keys.iter().filter(|&&k| known(k).is_some()).count();
        if (n_known as f64) < REUSE_MIN_KNOWN * a.nrows as f64 {
            return Ok(false);
        }
        // The finest level of the last system goes before the new one is made, so that the two
        // are never held at once (each as large as the matrix). On an error `setup_keyed`
        // forgets the whole hierarchy anyway.
        self.levels[0] = Level::default();
        // `D^-1 A` of the new system has unit diagonal like the old: its own inverse diagonal
        // is 1 up to rounding, and the kept spectral radius damps the smoother.
        let (inv, inv_diag) = finest_inverse_diagonals(a)?;
        let omega = 4.0 / (3.0 * frozen.rho);
        let p_rows: Vec<u32> = keys.iter().map(|&k| known(k).unwrap_or(FREE)).collect();
        let kept = &frozen.p;
        let r = transpose_rows(a.nrows, kept.ncols, |i| match p_rows[i] {
            FREE => (&[], &[]),
            row => kept.row(row as usize),
        });
        frozen.served += 1;
        self.row_scale = inv;
        self.levels[0] = Level {
            a: Csr {
                nrows: a.nrows,
                ncols: a.ncols,
                ..Csr::default()
            },
            fine: true,
            nnz: a.indices.len(),
            scaled_inv_diag: inv_diag.iter().map(|d| omega * d).collect(),
            rho: frozen.rho,
            p: Csr::default(),
            p_rows,
            r,
        };
        Ok(true)
    }

    /// Records the Krylov iterations of a solve with the current hierarchy, for the rebuild rule
    /// of [`Amg::setup_keyed`].
    pub(crate) fn record_iterations(&mut self, iterations: usize) {
        if let Some(f) = self.frozen.as_mut() {
            match f.first_iterations {
                None => f.first_iterations = Some(iterations),
                Some(first) => f.extra_iterations += iterations.saturating_sub(first),
            }
        }
    }

    /// Drops the hierarchy (and what a keyed set-up kept for later systems): the next set-up
    /// builds.
    pub fn forget(&mut self) {
        self.levels.clear();
        self.coarse = None;
        self.row_scale.clear();
        self.frozen = None;
    }

    /// Builds the hierarchy of `D^-1 A` for the caller's `a` (the row scale set): the finest
    /// level reads `a` through the row scale, the coarser ones are stored.
    fn build(&mut self, a: &CsrRef<'_>) -> Result<(), SolveError> {
        let scale = std::mem::take(&mut self.row_scale);
        let first = self.push_level(&Scaled { a, scale: &scale }, true);
        self.row_scale = scale;
        let mut next = first?;
        while let Some(a) = next {
            next = self.push_level(&a, false)?;
            if let Some(level) = self.levels.last_mut() {
                level.a = a;
            }
        }
        Ok(())
    }

    /// Adds the level of operator `a` (the caller's finest when `fine`, otherwise a coarse
    /// operator the caller then stores in it) and returns the next coarser operator, `None` when
    /// this level is the coarsest (its LU factors made).
    fn push_level<M: Rows>(&mut self, a: &M, fine: bool) -> Result<Option<Csr>, SolveError> {
        let depth = self.levels.len();
        let (inv_diag, rho) = jacobi_data(a, depth)?;
        let omega = 4.0 / (3.0 * rho);
        let scaled_inv_diag: Vec<f64> = inv_diag.iter().map(|d| omega * d).collect();
        let n = a.nrows();
        let shape = Csr {
            nrows: n,
            ncols: a.ncols(),
            ..Csr::default()
        };
        let nnz = a.nnz();
        let coarsest = n <= self.coarse_size || depth + 1 >= MAX_LEVELS;
        let aggregates = if coarsest {
            None
        } else {
            let strength = Strength::of(a, self.strength_threshold);
            let (agg, n_agg) = aggregate(a, &strength);
            // Stop when aggregation stalls (isolated unknowns) or produces nothing.
            // (`3 n_agg <= 2 n`: see the module documentation.)
            (n_agg > 0 && 3 * n_agg <= 2 * n).then_some((strength, agg, n_agg))
        };
        let Some((strength, agg, n_agg)) = aggregates else {
            self.coarse = Some(coarse_lu(a, depth)?);
            // The coarsest level is solved by its factors alone: a finest level that is also the
            // coarsest (a small system) is never read through the caller's matrix.
            self.levels.push(Level {
                a: shape,
                fine: false,
                nnz,
                scaled_inv_diag,
                rho,
                p: Csr::default(),
                p_rows: Vec::new(),
                r: Csr::default(),
            });
            return Ok(None);
        };
        let p = smoothed_prolongator(a, &strength, omega, &agg, n_agg);
        drop(strength);
        let r = p.transpose();
        let coarse = galerkin(&r, a, &p);
        self.levels.push(Level {
            a: shape,
            fine,
            nnz,
            scaled_inv_diag,
            rho,
            p,
            p_rows: Vec::new(),
            r,
        });
        Ok(Some(coarse))
    }

    /// Size of the operator (0 when not built).
    pub fn len(&self) -> usize {
        self.levels.first().map_or(0, |l| l.a.nrows)
    }

    /// Whether the preconditioner is empty (not built, built for a 0x0 matrix, or failed).
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Number of unknowns on each level, finest first.
    pub fn level_sizes(&self) -> Vec<usize> {
        self.levels.iter().map(|l| l.a.nrows).collect()
    }

    /// Operator complexity: stored entries of all levels over those of the finest.
    pub fn operator_complexity(&self) -> f64 {
        let fine = self.levels.first().map_or(0, |l| l.nnz);
        if fine == 0 {
            return 0.0;
        }
        self.levels.iter().map(|l| l.nnz).sum::<usize>() as f64 / fine as f64
    }

    /// Applies one V-cycle, `z = M^-1 r`, for the matrix `a` the hierarchy was set up for: the
    /// finest level is not copied but read from `a` (scaled by its inverse diagonal as at the
    /// set-up), so `a` must be that matrix, unchanged.
    ///
    /// # Errors
    ///
    /// [`SolveError::Dimension`] when `a` is not [`Amg::len`] square or does not have the
    /// finest level's number of stored entries, or `r` or `z` does not have [`Amg::len`]
    /// entries.
    pub fn apply(&self, a: &CsrMatrix, r: &[f64], z: &mut [f64]) -> Result<(), SolveError> {
        let n = self.len();
        let nnz = self.levels.first().map_or(0, |l| l.nnz);
        if a.rows() != n || a.cols() != n || a.nnz() != nnz {
            return Err(SolveError::Dimension(format!(
                "AMG: preconditioner of size {n} with {nnz} entries applied with a {}x{} \
                 matrix of {} entries",
                a.rows(),
                a.cols(),
                a.nnz()
            )));
        }
        if r.len() != n || z.len() != n {
            return Err(SolveError::Dimension(format!(
                "AMG: preconditioner of size {n} applied to vectors of length {} and {}",
                r.len(),
                z.len()
            )));
        }
        let mut work = AmgWork::default();
        with_csr(a, |m| self.apply_with(m, r, z, &mut work));
        Ok(())
    }

    /// One V-cycle with caller-provided scratch (sizes are adjusted as needed); `a` is the
    /// matrix the hierarchy was set up for.
    pub(crate) fn apply_with(&self, a: &CsrRef<'_>, r: &[f64], z: &mut [f64], work: &mut AmgWork) {
        if self.levels.is_empty() {
            z.copy_from_slice(r);
            return;
        }
        let nl = self.levels.len();
        for v in [&mut work.x, &mut work.b, &mut work.t] {
            v.resize_with(nl, Vec::new);
        }
        for (l, level) in self.levels.iter().enumerate() {
            let n = level.a.nrows;
            work.x[l].resize(n, 0.0);
            work.b[l].resize(n, 0.0);
            work.t[l].resize(n, 0.0);
        }
        for ((b, ri), s) in work.b[0].iter_mut().zip(r).zip(&self.row_scale) {
            *b = ri * s;
        }
        self.cycle(0, work, a);
        z.copy_from_slice(&work.x[0]);
    }

    fn cycle(&self, l: usize, w: &mut AmgWork, fine: &CsrRef<'_>) {
        let level = &self.levels[l];
        if level.fine {
            let a = Scaled {
                a: fine,
                scale: &self.row_scale,
            };
            self.cycle_on(l, level, &a, w, fine);
        } else {
            self.cycle_on(l, level, &level.a, w, fine);
        }
    }

    /// The cycle from level `l` down, `a` the operator of that level.
    fn cycle_on<M: Rows>(
        &self,
        l: usize,
        level: &Level,
        a: &M,
        w: &mut AmgWork,
        fine: &CsrRef<'_>,
    ) {
        if l + 1 == self.levels.len() {
            let coarse = self
                .coarse
                .as_ref()
                .expect("the coarsest level has its factors");
            let b = nalgebra::DVector::from_column_slice(&w.b[l]);
            match coarse.0.solve(&b) {
                Some(x) => w.x[l].copy_from_slice(x.as_slice()),
                None => w.x[l].fill(0.0),
            }
            return;
        }
        // Pre-smoothing from x = 0: the first sweep is x = omega D^-1 b.
        {
            let (x, b) = (&mut w.x[l], &w.b[l]);
            par_rows(x, |o, xc| {
                for (k, xi) in xc.iter_mut().enumerate() {
                    *xi = level.scaled_inv_diag[o + k] * b[o + k];
                }
            });
        }
        for _ in 1..self.pre_sweeps.max(1) {
            jacobi_sweep(level, a, &mut w.x[l], &w.b[l], &mut w.t[l]);
        }
        // Residual, restricted to the coarse level.
        {
            let (x, b, t) = (&w.x[l], &w.b[l], &mut w.t[l]);
            product(a, x, t, false);
            par_rows(t, |o, tc| {
                for (k, ti) in tc.iter_mut().enumerate() {
                    *ti = b[o + k] - *ti;
                }
            });
        }
        {
            let (lo, hi) = w.b.split_at_mut(l + 1);
            level.r.mul_vec(&w.t[l], &mut hi[0]);
            let _ = lo;
        }
        self.cycle(l + 1, w, fine);
        {
            let (lo, hi) = w.x.split_at_mut(l + 1);
            match &self.frozen {
                Some(frozen) if !level.p_rows.is_empty() => {
                    prolong_by_rows(&frozen.p, &level.p_rows, &hi[0], &mut lo[l]);
                }
                _ => level.p.mul_vec_add(&hi[0], &mut lo[l]),
            }
        }
        for _ in 0..self.post_sweeps {
            jacobi_sweep(level, a, &mut w.x[l], &w.b[l], &mut w.t[l]);
        }
    }
}

/// Runs `f(offset, chunk)` over `v` (a value per row), in parallel for long vectors.
fn par_rows<T: Send>(v: &mut [T], f: impl Fn(usize, &mut [T]) + Sync) {
    if v.len() < CYCLE_PAR_ROWS {
        f(0, v);
    } else {
        super::team::chunks_mut(v, CYCLE_CHUNK_ROWS, f);
    }
}

/// `x += P xc` for the prolongation whose row `i` is row `rows[i]` of `kept` (none for
/// [`FREE`]): bit for bit the product with those rows copied out.
fn prolong_by_rows(kept: &Csr, rows: &[u32], xc: &[f64], x: &mut [f64]) {
    par_rows(x, |first, out| {
        for (k, xi) in out.iter_mut().enumerate() {
            let s = match rows[first + k] {
                FREE => 0.0,
                r => kept.row_dot(r as usize, xc),
            };
            *xi += s;
        }
    });
}

/// One damped Jacobi sweep `x += omega D^-1 (b - A x)`; `t` is scratch.
fn jacobi_sweep<M: Rows>(level: &Level, a: &M, x: &mut [f64], b: &[f64], t: &mut [f64]) {
    product(a, x, t, false);
    par_rows(x, |o, xc| {
        for (k, xi) in xc.iter_mut().enumerate() {
            let i = o + k;
            *xi += level.scaled_inv_diag[i] * (b[i] - t[i]);
        }
    });
}

/// Inverse diagonal and an estimate of the spectral radius of `D^-1 A`: power iteration,
/// capped by the Gershgorin bound.
fn jacobi_data<M: Rows>(a: &M, depth: usize) -> Result<(Vec<f64>, f64), SolveError> {
    let (inv, bound) = inverse_diagonal(a, depth)?;
    let rho = power_estimate(a, &inv, bound);
    Ok((inv, rho))
}

/// `1 / a_ii` of every row and the Gershgorin bound on the spectral radius of `D^-1 A`.
fn inverse_diagonal<M: Rows>(a: &M, depth: usize) -> Result<(Vec<f64>, f64), SolveError> {
    let n = a.nrows();
    let row = |i: usize| -> Result<(f64, f64), SolveError> {
        let mut d = 0.0;
        let mut found = false;
        let mut abs_sum = 0.0;
        for (c, v) in a.entries(i) {
            if c as usize == i {
                d += v;
                found = true;
            }
            abs_sum += v.abs();
        }
        Ok((checked_inverse(i, depth, found, d)?, abs_sum / d.abs()))
    };
    // Rows in parallel; a bad row leaves `None`, and the first is asked again for its error.
    let mut rows: Vec<Option<(f64, f64)>> = vec![None; n];
    par_rows(&mut rows, |o, c| {
        for (k, r) in c.iter_mut().enumerate() {
            *r = row(o + k).ok();
        }
    });
    let mut inv = Vec::with_capacity(n);
    let mut bound = 0.0f64;
    for (i, r) in rows.into_iter().enumerate() {
        let Some((di, ratio)) = r else {
            return Err(row(i).expect_err("the row failed before"));
        };
        inv.push(di);
        bound = bound.max(ratio);
    }
    if !(bound.is_finite() && bound > 0.0) {
        bound = 1.0;
    }
    Ok((inv, bound))
}

/// `1 / d` for the diagonal `d` of row `i` on level `depth` (`found`: whether the row has one),
/// or the error that names the row.
#[inline(always)]
fn checked_inverse(i: usize, depth: usize, found: bool, d: f64) -> Result<f64, SolveError> {
    let di = 1.0 / d;
    if !found || d == 0.0 || !d.is_finite() || !di.is_finite() {
        return Err(bad_diagonal(i, depth, found.then_some(d)));
    }
    Ok(di)
}

/// The error of a row whose diagonal entry is `d` (`None`: missing).
#[cold]
#[inline(never)]
fn bad_diagonal(i: usize, depth: usize, d: Option<f64>) -> SolveError {
    SolveError::Preconditioner(format!(
        "AMG: diagonal entry of row {i} on level {depth} is {}",
        match d {
            Some(d) => format!("{d:e}"),
            None => "missing".to_string(),
        }
    ))
}

/// The inverse diagonal of the caller's `a` (the row scale) and that of `D^-1 A` read through
/// it, in one pass over the rows: bit for bit the first members of [`inverse_diagonal`] of `a`
/// and of [`Scaled`] with that row scale, without the Gershgorin bounds, which a kept hierarchy
/// does not use. An error names the first bad row (of either).
fn finest_inverse_diagonals(a: &CsrRef<'_>) -> Result<(Vec<f64>, Vec<f64>), SolveError> {
    let row = |i: usize| -> Result<(f64, f64), SolveError> {
        let (cols, vals) = a.row(i);
        let (mut d, mut count, mut at) = (0.0, 0usize, 0usize);
        for (k, &c) in cols.iter().enumerate() {
            if c as usize == i {
                d += vals[k];
                count += 1;
                at = k;
            }
        }
        let inv = checked_inverse(i, 0, count > 0, d)?;
        // `0.0 + v * inv` is `v * inv`: a row with one diagonal entry (every row of a `sprs`
        // matrix) needs no second pass.
        let ds = if count == 1 {
            vals[at] * inv
        } else {
            let mut ds = 0.0;
            for (&c, &v) in cols.iter().zip(vals) {
                if c as usize == i {
                    ds += v * inv;
                }
            }
            ds
        };
        Ok((inv, checked_inverse(i, 0, count > 0, ds)?))
    };
    let mut rows = vec![[f64::NAN; 2]; a.nrows];
    par_rows(&mut rows, |o, c| {
        for (k, r) in c.iter_mut().enumerate() {
            if let Ok((inv, inv_scaled)) = row(o + k) {
                *r = [inv, inv_scaled];
            }
        }
    });
    // A good row's inverses are finite: a NaN marks a bad one, asked again for its error.
    if let Some(i) = rows.iter().position(|r| r[0].is_nan()) {
        return Err(row(i).expect_err("the row failed before"));
    }
    Ok(rows.into_iter().map(|[a, b]| (a, b)).unzip())
}

/// Estimate of the spectral radius of `D^-1 A` by power iteration, at most `bound`.
fn power_estimate<M: Rows>(a: &M, inv_diag: &[f64], bound: f64) -> f64 {
    let n = a.nrows();
    if n == 0 {
        return bound;
    }
    let mut x: Vec<f64> = (0..n)
        .map(|i| 1.0 + ((i.wrapping_mul(2654435761) >> 7) % 1000) as f64 * 1e-3)
        .collect();
    let mut y = vec![0.0; n];
    let mut est = bound;
    for _ in 0..POWER_ITERATIONS {
        let nx = norm2(&x);
        if nx == 0.0 {
            return bound;
        }
        product(a, &x, &mut y, false);
        par_rows(&mut y, |o, yc| {
            for (k, yi) in yc.iter_mut().enumerate() {
                *yi *= inv_diag[o + k];
            }
        });
        est = norm2(&y) / nx;
        std::mem::swap(&mut x, &mut y);
    }
    (POWER_SAFETY * est).min(bound)
}

const POWER_ITERATIONS: usize = 8;

/// Factor on the power estimate, which approaches the spectral radius from below.
const POWER_SAFETY: f64 = 1.1;

/// Greedy aggregation of the strength graph (module documentation); returns the aggregate of
/// every unknown and the number of aggregates.
fn aggregate<M: Rows>(a: &M, strength: &Strength) -> (Vec<u32>, usize) {
    let n = a.nrows();
    // Strong neighbours of every row, in storage order, with the connection's magnitude.
    let mut strong_ptr = Vec::with_capacity(n + 1);
    let mut strong: Vec<(u32, f64)> = Vec::with_capacity(strength.count());
    strong_ptr.push(0);
    for i in 0..n {
        for ((c, v), &is) in a.entries(i).zip(strength.row(i)) {
            if is && v != 0.0 {
                strong.push((c, v.abs()));
            }
        }
        strong_ptr.push(strong.len());
    }
    let nbrs = |i: usize| &strong[strong_ptr[i]..strong_ptr[i + 1]];
    let mut agg = vec![FREE; n];
    let mut count = 0u32;
    // Pass 1: roots whose whole strong neighbourhood is free.
    for i in 0..n {
        if agg[i] != FREE || nbrs(i).is_empty() {
            continue;
        }
        if nbrs(i).iter().all(|&(j, _)| agg[j as usize] == FREE) {
            agg[i] = count;
            for &(j, _) in nbrs(i) {
                agg[j as usize] = count;
            }
            count += 1;
        }
    }
    // Pass 2: attach leftovers to the pass-1 aggregate they are most strongly connected to.
    let first = agg.clone();
    for (i, gi) in agg.iter_mut().enumerate() {
        if *gi != FREE {
            continue;
        }
        let best = nbrs(i)
            .iter()
            .filter(|&&(j, _)| first[j as usize] != FREE)
            .fold(None, |best: Option<(u32, f64)>, &(j, s)| match best {
                Some((_, b)) if b >= s => best,
                _ => Some((first[j as usize], s)),
            });
        if let Some((g, _)) = best {
            *gi = g;
        }
    }
    // Pass 3: what is left forms new aggregates with its free strong neighbours.
    for i in 0..n {
        if agg[i] != FREE {
            continue;
        }
        agg[i] = count;
        for &(j, _) in nbrs(i) {
            if agg[j as usize] == FREE {
                agg[j as usize] = count;
            }
        }
        count += 1;
    }
    (agg, count as usize)
}

/// `P = (I - omega D_F^-1 A_F) P0`, `P0` the piecewise-constant prolongator of `agg` and `A_F`
/// the filtered matrix: the strong connections of `A` (threshold `theta`), the weak ones added
/// to the diagonal so that the row sums, and with them the smoothing of the constant, are kept.
fn smoothed_prolongator<M: Rows>(
    a: &M,
    strength: &Strength,
    omega: f64,
    agg: &[u32],
    n_agg: usize,
) -> Csr {
    build_rows(a.nrows(), n_agg, |i, acc| {
        let row = || a.entries(i).zip(strength.row(i));
        let mut d = 0.0;
        for ((_, v), &is) in row() {
            if !is {
                d += v;
            }
        }
        let s = if d != 0.0 && d.is_finite() {
            omega / d
        } else {
            0.0
        };
        acc.add(agg[i], 1.0 - s * d);
        for ((c, v), &is) in row() {
            if is {
                acc.add(agg[c as usize], -s * v);
            }
        }
    })
}

/// Which stored entries of a level are strong connections, `j != i` and
/// `|a_ij| >= theta sqrt(|a_ii a_jj|)`, in storage order: found once for both the aggregation
/// (which also leaves out zero entries) and the prolongator's filter, rows in parallel blocks.
struct Strength {
    /// Position of every row's first entry, and the number of entries at the end.
    offsets: Vec<usize>,
    /// Whether each stored entry is strong.
    strong: Vec<bool>,
}

impl Strength {
    fn of<M: Rows>(a: &M, theta: f64) -> Strength {
        let n = a.nrows();
        let diag = abs_diagonal(a);
        let mut offsets = Vec::with_capacity(n + 1);
        offsets.push(0);
        for i in 0..n {
            offsets.push(offsets[i] + a.row_len(i));
        }
        let block = |b: usize, out: &mut Vec<bool>| {
            let rows = b * CHUNK_ROWS..((b + 1) * CHUNK_ROWS).min(n);
            out.reserve_exact(offsets[rows.end] - offsets[rows.start]);
            for i in rows {
                out.extend(a.entries(i).map(|(c, v)| {
                    let j = c as usize;
                    j != i && v.abs() >= theta * (diag[i] * diag[j]).sqrt()
                }));
            }
        };
        let mut blocks: Vec<Vec<bool>> = vec![Vec::new(); n.div_ceil(CHUNK_ROWS)];
        if n >= PAR_ROWS {
            super::team::chunks_mut_init(
                &mut blocks,
                1,
                || (),
                |_, b, slot| {
                    block(b, &mut slot[0]);
                },
            );
        } else {
            for (b, out) in blocks.iter_mut().enumerate() {
                block(b, out);
            }
        }
        Strength {
            offsets,
            strong: blocks.concat(),
        }
    }

    /// The flags of row `i`'s entries.
    fn row(&self, i: usize) -> &[bool] {
        &self.strong[self.offsets[i]..self.offsets[i + 1]]
    }

    /// Strong entries.
    fn count(&self) -> usize {
        self.strong.iter().filter(|&&s| s).count()
    }
}

/// `|a_ii|` of every row (0 for a missing diagonal).
fn abs_diagonal<M: Rows>(a: &M) -> Vec<f64> {
    let mut d = vec![0.0; a.nrows()];
    par_rows(&mut d, |o, c| {
        for (k, di) in c.iter_mut().enumerate() {
            let i = o + k;
            *di = a
                .entries(i)
                .filter(|&(c, _)| c as usize == i)
                .map(|(_, v)| v.abs())
                .sum();
        }
    });
    d
}

/// Dense LU of the coarsest operator.
fn coarse_lu<M: Rows>(a: &M, depth: usize) -> Result<CoarseLu, SolveError> {
    let n = a.nrows();
    let mut m = nalgebra::DMatrix::<f64>::zeros(n, n);
    for i in 0..n {
        for (c, v) in a.entries(i) {
            m[(i, c as usize)] += v;
        }
    }
    let lu = m.lu();
    if n > 0 && !lu.is_invertible() {
        return Err(SolveError::Preconditioner(format!(
            "AMG: the coarsest operator (level {depth}, {n} unknowns) is singular"
        )));
    }
    Ok(CoarseLu(lu))
}

/// What [`Amg::setup_keyed`] keeps of a hierarchy built for rows named `keys` with finest level
/// `fine`, whose prolongator it takes (`fine` then reads it through its `p_rows`); `None`
/// (nothing kept, `fine` unchanged) for keys given twice or too large to index densely.
fn freeze(keys: &[u32], fine: &mut Level) -> Option<Frozen> {
    let max = keys.iter().copied().max().unwrap_or(0) as usize;
    if max > 4 * keys.len() + 1024 {
        return None;
    }
    let mut row_of_key = vec![FREE; max + 1];
    for (i, &k) in keys.iter().enumerate() {
        if row_of_key[k as usize] != FREE {
            return None;
        }
        row_of_key[k as usize] = i as u32;
    }
    // The finest level reads its prolongator from the kept one from now on, as the levels of
    // the systems it will serve do.
    fine.p_rows = (0..fine.p.nrows as u32).collect();
    Some(Frozen {
        row_of_key,
        p: std::mem::take(&mut fine.p),
        rho: fine.rho,
        served: 1,
        first_iterations: None,
        extra_iterations: 0,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The 9-point `-Δ` (all eight neighbours, weights 1 and 1/2) on an `m x m` grid whose
    /// nodes are numbered in the order `perm` gives them, Dirichlet all round; off-diagonal
    /// weights vary with the nodes so that no two rows are alike.
    fn grid(m: usize, perm: &[usize]) -> Csr {
        let n = m * m;
        let mut row_of = vec![0; n];
        for (row, &node) in perm.iter().enumerate() {
            row_of[node] = row;
        }
        build_rows(n, n, |row, acc| {
            let node = perm[row];
            let (i, j) = ((node / m) as isize, (node % m) as isize);
            let mut diag = 0.0;
            for (di, dj) in (-1..=1).flat_map(|a| (-1..=1).map(move |b| (a, b))) {
                let (ii, jj) = (i + di, j + dj);
                if (di, dj) == (0, 0) || ii < 0 || jj < 0 || ii >= m as isize || jj >= m as isize {
                    continue;
                }
                let other = (ii as usize) * m + jj as usize;
                let w = if di == 0 || dj == 0 { 1.0 } else { 0.5 };
                let w = w * (1.0 + 0.1 * ((node + other) as f64).sin());
                diag += w;
                acc.add(row_of[other] as u32, -w);
            }
            acc.add(row as u32, diag + 0.5);
        })
    }

    /// `galerkin` against the two products it replaces: the same entries, bit for bit, in the
    /// same order, on a system large enough for its coarse rows to be built in parallel blocks.
    /// With the nodes shuffled a block's restriction rows read fine rows all over the matrix,
    /// the case where blocks share the most rows of `A P`.
    #[test]
    fn galerkin_is_the_two_products() {
        let m = 230;
        let n = m * m;
        let in_order: Vec<usize> = (0..n).collect();
        // A fixed shuffle: multiplication by a unit coprime with n.
        let shuffled: Vec<usize> = (0..n).map(|k| (k * 7919 + 13) % n).collect();
        for perm in [&in_order, &shuffled] {
            let a = grid(m, perm);
            let strength = Strength::of(&a, 0.08);
            let (agg, n_agg) = aggregate(&a, &strength);
            assert!(
                n_agg >= PAR_ROWS,
                "{n_agg} coarse rows: not built in blocks"
            );
            let p = smoothed_prolongator(&a, &strength, 0.6, &agg, n_agg);
            let r = p.transpose();
            let fused = galerkin(&r, &a, &p);
            let reference = matmul(&r, &matmul(&a, &p));
            assert_eq!(fused.indptr, reference.indptr);
            assert_eq!(fused.indices, reference.indices);
            let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            assert_eq!(bits(&fused.values), bits(&reference.values));
        }
    }

    /// The one-pass inverse diagonals of a kept hierarchy's finest level against the two calls
    /// of `inverse_diagonal` they replace, bit for bit (rows of diagonals far from 1, with a
    /// row's diagonal stored in two entries), and the error of a zero diagonal.
    #[test]
    fn finest_inverse_diagonals_are_the_two_passes() {
        let m = 70;
        let n = m * m;
        let mut a = grid(m, &(0..n).collect::<Vec<_>>());
        for i in 0..n {
            let (s, e) = (a.indptr[i], a.indptr[i + 1]);
            for v in &mut a.values[s..e] {
                *v *= 1e-3 * (1.0 + (i % 17) as f64);
            }
        }
        // Row 5's first entry made a second diagonal entry (columns need not be sorted here).
        let first = a.indptr[5];
        a.indices[first] = 5;
        fn view(a: &Csr) -> CsrRef<'_> {
            CsrRef {
                nrows: a.nrows,
                ncols: a.ncols,
                indptr: std::borrow::Cow::Borrowed(&a.indptr),
                indices: &a.indices,
                data: &a.values,
            }
        }
        let v = view(&a);
        let (inv, inv_scaled) = finest_inverse_diagonals(&v).unwrap();
        let (reference, _) = inverse_diagonal(&v, 0).unwrap();
        let (reference_scaled, _) = inverse_diagonal(
            &Scaled {
                a: &v,
                scale: &reference,
            },
            0,
        )
        .unwrap();
        let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(&inv), bits(&reference));
        assert_eq!(bits(&inv_scaled), bits(&reference_scaled));
        assert!(inv_scaled.iter().any(|&d| d != 1.0), "all exactly 1");
        let mut zero = a.clone();
        for k in zero.indptr[4321]..zero.indptr[4322] {
            if zero.indices[k] == 4321 {
                zero.values[k] = 0.0;
            }
        }
        let err = finest_inverse_diagonals(&view(&zero))
            .unwrap_err()
            .to_string();
        assert!(err.contains("row 4321 on level 0 is 0e0"), "{err}");
    }
}
