//! Preconditioners of the native BiCGStab: Jacobi (inverse diagonal), ILU(0) and its
//! block-Jacobi form with parallel triangular solves.

use rayon::prelude::*;

use super::csr::{with_csr, CsrRef};
use super::vecops::for_chunks;
use super::{CsrMatrix, SolveError};

/// Which preconditioner [`BiCgStab`](super::BiCgStab) applies (from the right).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum Preconditioner {
    /// No preconditioning.
    None,
    /// Jacobi: multiplication by the inverse diagonal. Cheap, parallel, and enough to undo a
    /// bad row scaling.
    Jacobi,
    /// Incomplete LU factorisation with zero fill-in on the matrix's own sparsity pattern
    /// (the default). Much stronger than Jacobi; its triangular solves are sequential.
    #[default]
    Ilu0,
    /// Smoothed-aggregation algebraic multigrid, one V-cycle per application
    /// ([`Amg`](super::Amg)): iterations nearly independent of the problem size, every stage
    /// parallel.
    Amg,
}

impl Preconditioner {
    /// Short name: `"none"`, `"jacobi"`, `"ilu0"` or `"amg"`.
    pub fn name(&self) -> &'static str {
        match self {
            Preconditioner::None => "none",
            Preconditioner::Jacobi => "jacobi",
            Preconditioner::Ilu0 => "ilu0",
            Preconditioner::Amg => "amg",
        }
    }
}

fn square_check(what: &str, a: &CsrMatrix) -> Result<(), SolveError> {
    if a.rows() != a.cols() {
        return Err(SolveError::Dimension(format!(
            "{what}: matrix is {}x{}, not square",
            a.rows(),
            a.cols()
        )));
    }
    Ok(())
}

fn apply_check(what: &str, n: usize, r: &[f64], z: &[f64]) -> Result<(), SolveError> {
    if r.len() != n || z.len() != n {
        return Err(SolveError::Dimension(format!(
            "{what}: preconditioner of size {n} applied to vectors of length {} and {}",
            r.len(),
            z.len()
        )));
    }
    Ok(())
}

/// Jacobi preconditioner: `z = D^-1 r` with `D` the diagonal of the matrix.
#[derive(Clone, Debug, Default)]
pub struct Jacobi {
    inv_diag: Vec<f64>,
}

impl Jacobi {
    /// Builds the preconditioner of `a`.
    ///
    /// # Errors
    ///
    /// [`SolveError::Dimension`] for a non-square matrix, [`SolveError::Preconditioner`] for a
    /// zero, missing or non-finite diagonal entry (the message names the row).
    pub fn new(a: &CsrMatrix) -> Result<Self, SolveError> {
        let mut j = Jacobi::default();
        j.update(a)?;
        Ok(j)
    }

    /// Rebuilds the preconditioner for `a`, reusing the allocation.
    ///
    /// # Errors
    ///
    /// As [`Jacobi::new`].
    pub fn update(&mut self, a: &CsrMatrix) -> Result<(), SolveError> {
        square_check("Jacobi", a)?;
        with_csr(a, |m| self.update_csr(m))
    }

    pub(crate) fn update_csr(&mut self, a: &CsrRef<'_>) -> Result<(), SolveError> {
        self.inv_diag.clear();
        self.inv_diag.reserve(a.nrows);
        for i in 0..a.nrows {
            let (cols, vals) = a.row(i);
            let d = match cols.binary_search(&(i as u32)) {
                Ok(p) => vals[p],
                Err(_) => {
                    return Err(SolveError::Preconditioner(format!(
                        "Jacobi: row {i} has no diagonal entry"
                    )))
                }
            };
            let inv = 1.0 / d;
            if d == 0.0 || !d.is_finite() || !inv.is_finite() {
                return Err(SolveError::Preconditioner(format!(
                    "Jacobi: diagonal entry of row {i} is {d:e}"
                )));
            }
            self.inv_diag.push(inv);
        }
        Ok(())
    }

    /// Size of the preconditioned system.
    pub fn len(&self) -> usize {
        self.inv_diag.len()
    }

    /// Whether the preconditioner is empty (built for a 0x0 matrix or not built).
    pub fn is_empty(&self) -> bool {
        self.inv_diag.is_empty()
    }

    /// `z = D^-1 r` (parallel for long vectors).
    ///
    /// # Errors
    ///
    /// [`SolveError::Dimension`] when `r` or `z` does not have [`Jacobi::len`] entries.
    pub fn apply(&self, r: &[f64], z: &mut [f64]) -> Result<(), SolveError> {
        apply_check("Jacobi", self.len(), r, z)?;
        self.apply_unchecked(r, z);
        Ok(())
    }

    pub(crate) fn apply_unchecked(&self, r: &[f64], z: &mut [f64]) {
        let d = &self.inv_diag;
        for_chunks(z, |o, zc| {
            let n = zc.len();
            for ((zi, ri), di) in zc.iter_mut().zip(&r[o..o + n]).zip(&d[o..o + n]) {
                *zi = ri * di;
            }
        });
    }
}

/// ILU(0): incomplete LU factorisation `A ~ L U` restricted to the sparsity pattern of `A`.
///
/// The factors are stored together in CSR form on the pattern of `A`: the strictly lower part
/// holds `L` (unit diagonal, not stored), the diagonal and upper part hold `U`. The
/// factorisation is the row-wise IKJ variant and requires every row to have its column indices
/// strictly increasing (which `sprs` guarantees for every checked `CsMat`) and a diagonal entry.
/// Factorisation and the forward/back substitutions of [`Ilu0::apply`] are sequential: they
/// carry a dependency from row to row. Buffers are reused by [`Ilu0::factor`], so refactoring a
/// matrix whose number of non-zeros does not grow allocates nothing.
#[derive(Clone, Debug, Default)]
pub struct Ilu0 {
    n: usize,
    indptr: Vec<usize>,
    indices: Vec<u32>,
    values: Vec<f64>,
    diag: Vec<usize>,
    inv_pivot: Vec<f64>,
    work: Vec<usize>,
}

const NONE: usize = usize::MAX;

impl Ilu0 {
    /// Factorises `a`.
    ///
    /// # Errors
    ///
    /// [`SolveError::Dimension`] for a non-square matrix; [`SolveError::Preconditioner`] for a
    /// missing diagonal entry, unsorted or duplicate column indices, or a zero (or non-finite)
    /// pivot, naming the row. A pivot counts as zero when its magnitude is at most machine
    /// epsilon times the largest magnitude in the original row.
    pub fn new(a: &CsrMatrix) -> Result<Self, SolveError> {
        let mut f = Ilu0::default();
        f.factor(a)?;
        Ok(f)
    }

    /// Refactorises for `a` (any pattern), reusing the allocations.
    ///
    /// # Errors
    ///
    /// As [`Ilu0::new`]. After an error the preconditioner is empty.
    pub fn factor(&mut self, a: &CsrMatrix) -> Result<(), SolveError> {
        square_check("ILU(0)", a)?;
        with_csr(a, |m| self.factor_csr(m))
    }

    pub(crate) fn factor_csr(&mut self, a: &CsrRef<'_>) -> Result<(), SolveError> {
        let r = self.factor_inner(a);
        if r.is_err() {
            self.n = 0;
            self.indptr.clear();
            self.indices.clear();
            self.values.clear();
            self.diag.clear();
            self.inv_pivot.clear();
        }
        r
    }

    fn factor_inner(&mut self, a: &CsrRef<'_>) -> Result<(), SolveError> {
        let n = a.nrows;
        self.n = n;
        self.indptr.clear();
        self.indptr.extend_from_slice(&a.indptr);
        self.indices.clear();
        self.indices.extend_from_slice(a.indices);
        self.values.clear();
        self.values.extend_from_slice(a.data);
        self.diag.clear();
        self.inv_pivot.clear();
        self.work.clear();
        self.work.resize(n, NONE);

        // Pattern checks and diagonal positions.
        for i in 0..n {
            let cols = &self.indices[self.indptr[i]..self.indptr[i + 1]];
            if cols.windows(2).any(|w| w[0] >= w[1]) {
                return Err(SolveError::Preconditioner(format!(
                    "ILU(0): column indices of row {i} are not strictly increasing"
                )));
            }
            match cols.binary_search(&(i as u32)) {
                Ok(p) => self.diag.push(self.indptr[i] + p),
                Err(_) => {
                    return Err(SolveError::Preconditioner(format!(
                        "ILU(0): row {i} has no diagonal entry"
                    )))
                }
            }
        }

        for i in 0..n {
            let (rs, re) = (self.indptr[i], self.indptr[i + 1]);
            let scale = self.values[rs..re]
                .iter()
                .fold(0.0f64, |m, v| m.max(v.abs()));
            for p in rs..re {
                self.work[self.indices[p] as usize] = p;
            }
            for p in rs..self.diag[i] {
                let k = self.indices[p] as usize;
                let lik = self.values[p] * self.inv_pivot[k];
                self.values[p] = lik;
                for q in self.diag[k] + 1..self.indptr[k + 1] {
                    let w = self.work[self.indices[q] as usize];
                    if w != NONE {
                        self.values[w] -= lik * self.values[q];
                    }
                }
            }
            for p in rs..re {
                self.work[self.indices[p] as usize] = NONE;
            }
            let d = self.values[self.diag[i]];
            let inv = 1.0 / d;
            if !d.is_finite() || d.abs() <= f64::EPSILON * scale || !inv.is_finite() {
                return Err(SolveError::Preconditioner(format!(
                    "ILU(0): zero pivot in row {i} (pivot {d:e}, largest entry of the row {scale:e})"
                )));
            }
            self.inv_pivot.push(inv);
        }
        Ok(())
    }

    /// Size of the factorised system.
    pub fn len(&self) -> usize {
        self.n
    }

    /// Whether the factorisation is empty (of a 0x0 matrix, not built, or failed).
    pub fn is_empty(&self) -> bool {
        self.n == 0
    }

    /// `z = U^-1 L^-1 r` by a forward then a back substitution (sequential).
    ///
    /// # Errors
    ///
    /// [`SolveError::Dimension`] when `r` or `z` does not have [`Ilu0::len`] entries.
    pub fn apply(&self, r: &[f64], z: &mut [f64]) -> Result<(), SolveError> {
        apply_check("ILU(0)", self.n, r, z)?;
        self.apply_unchecked(r, z);
        Ok(())
    }

    pub(crate) fn apply_unchecked(&self, r: &[f64], z: &mut [f64]) {
        let (ip, ix, v) = (&self.indptr, &self.indices, &self.values);
        for i in 0..self.n {
            let mut s = r[i];
            for p in ip[i]..self.diag[i] {
                s -= v[p] * z[ix[p] as usize];
            }
            z[i] = s;
        }
        for i in (0..self.n).rev() {
            let mut s = z[i];
            for p in self.diag[i] + 1..ip[i + 1] {
                s -= v[p] * z[ix[p] as usize];
            }
            z[i] = s * self.inv_pivot[i];
        }
    }
}

/// Passes of the relabelling of cut-off rows that ends [`BlockIlu0`]'s partition.
const PARTITION_PASSES: usize = 2;

/// Rows per parallel task of that relabelling.
const PARTITION_CHUNK: usize = 1024;

/// Block-Jacobi ILU(0): the rows are split into a number of blocks, and ILU(0) (as [`Ilu0`]) is
/// built and applied on each diagonal block alone, the blocks in parallel. The couplings between
/// blocks are left out of the preconditioner (the Krylov iteration still sees the whole matrix),
/// which costs some iterations and buys triangular solves that run on as many threads as there
/// are blocks. With one block it is [`Ilu0`] itself, bit for bit.
///
/// The partition depends on the matrix alone, never on the thread count, so a solve gives the
/// same result on any number of threads. The rows are ordered by a breadth-first search of the
/// matrix graph from a far end of each connected part, and that order is cut into equal ranges:
/// each block is a band of search levels, and blocks meet across fronts as short as the flow is
/// thin (a surge spread along a floor is cut across its depth, not along it). Two passes then
/// move each row that has no off-diagonal entry in its own block to the block that holds most of
/// its off-diagonal weight (the sum of `|a_ij|`): a wall dummy's row that a cut separated from
/// all the fluid rows it interpolates joins them.
#[derive(Clone, Debug, Default)]
pub struct BlockIlu0 {
    n: usize,
    /// The rows of the system in block order (each block in increasing row order); empty with
    /// a single block.
    order: Vec<usize>,
    /// `order[start[b]..start[b + 1]]` are the rows of block `b`.
    start: Vec<usize>,
    /// One factorisation per block, in local row numbers.
    factors: Vec<Ilu0>,
}

impl BlockIlu0 {
    /// Factorises `a` in (at most) `blocks` diagonal blocks; `blocks` of 0 counts as 1, and a
    /// system never gets more blocks than rows.
    ///
    /// # Errors
    ///
    /// [`SolveError::Dimension`] for a non-square matrix; [`SolveError::Preconditioner`] as
    /// [`Ilu0::new`] for any block (with more than one block the message names the block and
    /// its rows in the system's numbering, and the row of the pivot counted within the block).
    pub fn new(a: &CsrMatrix, blocks: usize) -> Result<Self, SolveError> {
        let mut f = BlockIlu0::default();
        f.factor(a, blocks)?;
        Ok(f)
    }

    /// Refactorises for `a` in `blocks` blocks, reusing the factors' allocations.
    ///
    /// # Errors
    ///
    /// As [`BlockIlu0::new`]. After an error the preconditioner is empty.
    pub fn factor(&mut self, a: &CsrMatrix, blocks: usize) -> Result<(), SolveError> {
        square_check("block ILU(0)", a)?;
        with_csr(a, |m| self.factor_csr(m, blocks))
    }

    pub(crate) fn factor_csr(&mut self, a: &CsrRef<'_>, blocks: usize) -> Result<(), SolveError> {
        let r = self.factor_inner(a, blocks);
        if r.is_err() {
            self.n = 0;
            self.order.clear();
            self.start.clear();
            self.factors.clear();
        }
        r
    }

    fn factor_inner(&mut self, a: &CsrRef<'_>, blocks: usize) -> Result<(), SolveError> {
        let n = a.nrows;
        let k = blocks.clamp(1, n.max(1));
        self.n = n;
        self.order.clear();
        self.start.clear();
        self.factors.resize_with(k, Ilu0::default);
        if k == 1 {
            return self.factors[0].factor_csr(a);
        }
        let label = partition(a, k);
        // Counting sort of the rows by block, stable: each block keeps increasing row order.
        self.start.resize(k + 1, 0);
        for &l in &label {
            self.start[l as usize + 1] += 1;
        }
        for b in 0..k {
            self.start[b + 1] += self.start[b];
        }
        let mut fill = self.start.clone();
        self.order.resize(n, 0);
        let mut local = vec![0u32; n];
        for (i, &l) in label.iter().enumerate() {
            let l = l as usize;
            self.order[fill[l]] = i;
            local[i] = (fill[l] - self.start[l]) as u32;
            fill[l] += 1;
        }
        let (order, start) = (&self.order, &self.start);
        self.factors
            .par_iter_mut()
            .enumerate()
            .try_for_each(|(b, f)| {
                let rows = &order[start[b]..start[b + 1]];
                let mut indptr = Vec::with_capacity(rows.len() + 1);
                indptr.push(0);
                let mut indices = Vec::new();
                let mut data = Vec::new();
                for &i in rows {
                    let (cols, vals) = a.row(i);
                    for (&c, &v) in cols.iter().zip(vals) {
                        let c = c as usize;
                        if label[c] as usize == b {
                            // Local numbers increase with the row numbers inside a block, so
                            // each row's columns stay strictly increasing.
                            indices.push(local[c]);
                            data.push(v);
                        }
                    }
                    indptr.push(indices.len());
                }
                let m = CsrRef {
                    nrows: rows.len(),
                    ncols: rows.len(),
                    indptr: std::borrow::Cow::Owned(indptr),
                    indices: &indices,
                    data: &data,
                };
                f.factor_csr(&m).map_err(|e| match e {
                    SolveError::Preconditioner(msg) => SolveError::Preconditioner(format!(
                        "block {b} of {k} (rows {}): {msg}",
                        describe_rows(rows)
                    )),
                    other => other,
                })
            })
    }

    /// Size of the factorised system.
    pub fn len(&self) -> usize {
        self.n
    }

    /// Whether the factorisation is empty (of a 0x0 matrix, not built, or failed).
    pub fn is_empty(&self) -> bool {
        self.n == 0
    }

    /// Number of blocks of the last factorisation.
    pub fn blocks(&self) -> usize {
        self.factors.len()
    }

    /// The rows of block `b` of the last factorisation, in increasing order (all rows with a
    /// single block).
    pub fn block_rows(&self, b: usize) -> Vec<usize> {
        if self.factors.len() <= 1 {
            return if b == 0 {
                (0..self.n).collect()
            } else {
                Vec::new()
            };
        }
        match (self.start.get(b), self.start.get(b + 1)) {
            (Some(&s), Some(&e)) => self.order[s..e].to_vec(),
            _ => Vec::new(),
        }
    }

    /// `z = M^-1 r` with `M` the block-diagonal ILU(0): each block's forward and back
    /// substitution on its own rows, the blocks in parallel.
    ///
    /// # Errors
    ///
    /// [`SolveError::Dimension`] when `r` or `z` does not have [`BlockIlu0::len`] entries.
    pub fn apply(&self, r: &[f64], z: &mut [f64]) -> Result<(), SolveError> {
        apply_check("block ILU(0)", self.n, r, z)?;
        self.apply_unchecked(r, z);
        Ok(())
    }

    pub(crate) fn apply_unchecked(&self, r: &[f64], z: &mut [f64]) {
        if self.factors.len() <= 1 {
            if let Some(f) = self.factors.first() {
                f.apply_unchecked(r, z);
            }
            return;
        }
        let (order, start) = (&self.order, &self.start);
        let solved: Vec<Vec<f64>> = self
            .factors
            .par_iter()
            .enumerate()
            .map(|(b, f)| {
                let rows = &order[start[b]..start[b + 1]];
                let rl: Vec<f64> = rows.iter().map(|&i| r[i]).collect();
                let mut zl = vec![0.0; rl.len()];
                f.apply_unchecked(&rl, &mut zl);
                zl
            })
            .collect();
        for (b, zl) in solved.iter().enumerate() {
            for (&i, &v) in order[start[b]..start[b + 1]].iter().zip(zl) {
                z[i] = v;
            }
        }
    }
}

/// "i..j" for a contiguous run of rows, otherwise the first and the count.
fn describe_rows(rows: &[usize]) -> String {
    match (rows.first(), rows.last()) {
        (Some(&f), Some(&l)) if l + 1 - f == rows.len() => format!("{f}..={l}"),
        (Some(&f), _) => format!("{} rows from {f}", rows.len()),
        _ => "none".to_string(),
    }
}

/// Block of every row of `a` (see [`BlockIlu0`]): the rows in the order of a breadth-first
/// search of the matrix graph (from a far end of each connected part, found by a first search),
/// cut into `k` equal ranges, so that each block is a band of consecutive search levels and the
/// blocks meet across short fronts; then [`PARTITION_PASSES`] passes that move each row with no
/// off-diagonal weight in its own block to the block holding most of it, every pass reading the
/// labels of the pass before (so the result does not depend on the thread count).
fn partition(a: &CsrRef<'_>, k: usize) -> Vec<u32> {
    let n = a.nrows;
    let mut probe = vec![false; n];
    let mut seen = vec![false; n];
    let mut order = Vec::with_capacity(n);
    let mut queue = Vec::with_capacity(n);
    for s in 0..n {
        if seen[s] {
            continue;
        }
        // The row the search from `s` reaches last: a far end of this connected part.
        queue.clear();
        breadth_first(a, s, &mut probe, &mut queue);
        let far = queue.last().copied().unwrap_or(s);
        let from = order.len();
        breadth_first(a, far, &mut seen, &mut order);
        debug_assert!(order.len() > from);
    }
    let mut label = vec![0u32; n];
    for (pos, &i) in order.iter().enumerate() {
        label[i] = (pos * k / n) as u32;
    }
    // Rows cut off from everything they couple to by a range's end (a wall dummy whose fluid
    // neighbours all lie on the other side) move to the block with most of their weight.
    let mut next = vec![0u32; n];
    for _ in 0..PARTITION_PASSES {
        next.par_chunks_mut(PARTITION_CHUNK)
            .enumerate()
            .for_each(|(c, out)| {
                let mut weight = vec![0.0f64; k];
                for (o, slot) in out.iter_mut().enumerate() {
                    let i = c * PARTITION_CHUNK + o;
                    let own = label[i] as usize;
                    let (cols, vals) = a.row(i);
                    weight.iter_mut().for_each(|w| *w = 0.0);
                    for (&j, &v) in cols.iter().zip(vals) {
                        let j = j as usize;
                        if j != i {
                            weight[label[j] as usize] += v.abs();
                        }
                    }
                    let mut best = own;
                    if weight[own] == 0.0 {
                        for (b, &w) in weight.iter().enumerate() {
                            if w > weight[best] {
                                best = b;
                            }
                        }
                    }
                    *slot = best as u32;
                }
            });
        std::mem::swap(&mut label, &mut next);
    }
    label
}

/// Appends to `out` the rows reached from `start` (not yet marked in `seen`) in breadth-first
/// order, following the columns of each row, and marks them.
fn breadth_first(a: &CsrRef<'_>, start: usize, seen: &mut [bool], out: &mut Vec<usize>) {
    let mut head = out.len();
    seen[start] = true;
    out.push(start);
    while head < out.len() {
        let i = out[head];
        head += 1;
        for &j in a.row(i).0 {
            let j = j as usize;
            if !seen[j] {
                seen[j] = true;
                out.push(j);
            }
        }
    }
}
