//! Dense vector kernels of the native solver: dot products, norms and element-wise updates.
//!
//! Vectors shorter than [`PAR_THRESHOLD`] are processed sequentially, longer ones with rayon.
//!
//! # Determinism
//!
//! Dot products are summed in fixed blocks of [`DOT_BLOCK`] entries: every block is summed
//! sequentially (by one thread, in a fixed order), then the block sums are added in block order.
//! The same blocking is used on the sequential path, so the result depends neither on rayon's
//! scheduling nor on the number of threads: a solve is bit-for-bit reproducible on any machine
//! with the same floating-point semantics. Element-wise updates are independent per entry and
//! therefore exact regardless of how they are split.

/// Vector length from which the kernels run in parallel.
pub const PAR_THRESHOLD: usize = 4096;

/// Block length of the deterministic dot-product reduction.
pub const DOT_BLOCK: usize = 4096;

/// Chunk length of parallel element-wise updates.
const UPDATE_CHUNK: usize = 1024;

/// `sum_k vals[k] * x[cols[k]]`: one sparse row times a dense vector, summed in storage order
/// (so the result does not depend on how rows are split among threads).
///
/// `x` is read without bounds checks, and the function is always inlined: with the checks and
/// a call per row, the products of the PPE solve (rows of about 25 entries) took a fifth more
/// time. Four interleaved partial sums instead of one were no faster.
///
/// # Safety
///
/// Every entry of `cols` must be less than `x.len()`.
#[inline(always)]
pub(crate) unsafe fn sparse_dot(cols: &[u32], vals: &[f64], x: &[f64]) -> f64 {
    debug_assert!(cols.iter().all(|&c| (c as usize) < x.len()));
    // SAFETY: the caller guarantees that every column is an index of `x`.
    let g = |c: u32| unsafe { *x.get_unchecked(c as usize) };
    let mut s = 0.0;
    for (&c, &v) in cols.iter().zip(vals) {
        s += v * g(c);
    }
    s
}

/// Sum of `x[i] * y[i]` over one block, with four interleaved accumulators (fixed order).
#[inline]
fn block_dot(x: &[f64], y: &[f64]) -> f64 {
    let mut acc = [0.0f64; 4];
    let xc = x.chunks_exact(4);
    let yc = y.chunks_exact(4);
    let (xr, yr) = (xc.remainder(), yc.remainder());
    for (a, b) in xc.zip(yc) {
        acc[0] += a[0] * b[0];
        acc[1] += a[1] * b[1];
        acc[2] += a[2] * b[2];
        acc[3] += a[3] * b[3];
    }
    let mut tail = 0.0;
    for (a, b) in xr.iter().zip(yr) {
        tail += a * b;
    }
    ((acc[0] + acc[1]) + (acc[2] + acc[3])) + tail
}

/// Deterministic dot product `x . y` (see the module documentation). The slices must have equal
/// length (checked in debug builds; the shorter length is used otherwise).
pub fn dot(x: &[f64], y: &[f64]) -> f64 {
    debug_assert_eq!(x.len(), y.len());
    if x.len() < PAR_THRESHOLD {
        x.chunks(DOT_BLOCK)
            .zip(y.chunks(DOT_BLOCK))
            .fold(0.0, |s, (a, b)| s + block_dot(a, b))
    } else {
        let mut partial = vec![0.0; x.len().div_ceil(DOT_BLOCK)];
        super::team::chunks_mut(&mut partial, 1, |c, s| {
            let (start, end) = (c * DOT_BLOCK, ((c + 1) * DOT_BLOCK).min(x.len()));
            s[0] = block_dot(&x[start..end], &y[start..end]);
        });
        partial.iter().fold(0.0, |s, v| s + v)
    }
}

/// Euclidean norm, computed with [`dot`] (deterministic).
pub fn norm2(x: &[f64]) -> f64 {
    dot(x, x).sqrt()
}

/// Runs `f(offset, chunk)` over `y` split into chunks (in parallel for long vectors). `offset` is
/// the index of `chunk[0]` in `y`, so `f` can address other vectors with the same range.
pub fn for_chunks<F>(y: &mut [f64], f: F)
where
    F: Fn(usize, &mut [f64]) + Sync + Send,
{
    if y.len() < PAR_THRESHOLD {
        f(0, y);
    } else {
        super::team::chunks_mut(y, UPDATE_CHUNK, f);
    }
}

/// `y += a * x`.
pub fn axpy(a: f64, x: &[f64], y: &mut [f64]) {
    for_chunks(y, |o, yc| {
        let m = yc.len();
        for (yi, xi) in yc.iter_mut().zip(&x[o..o + m]) {
            *yi += a * xi;
        }
    });
}

/// `y.copy_from_slice(x)`, in parallel for long vectors.
pub fn copy(x: &[f64], y: &mut [f64]) {
    for_chunks(y, |o, yc| yc.copy_from_slice(&x[o..o + yc.len()]));
}

/// Entries per task of [`first_non_finite`].
const SCAN_CHUNK: usize = 8192;

/// Index and value of the first non-finite entry of `x`, if any. Blocks of 8,192 (`SCAN_CHUNK`)
/// entries are checked in parallel without a branch per entry (the check vectorises), and only
/// a block that holds a non-finite entry is searched for the first one.
pub fn first_non_finite(x: &[f64]) -> Option<(usize, f64)> {
    use rayon::prelude::*;
    let all_finite = |c: &[f64]| c.iter().fold(true, |ok, v| ok & v.is_finite());
    let block = if x.len() < PAR_THRESHOLD {
        x.chunks(SCAN_CHUNK).position(|c| !all_finite(c))
    } else {
        x.par_chunks(SCAN_CHUNK).position_first(|c| !all_finite(c))
    }?;
    let start = block * SCAN_CHUNK;
    x[start..]
        .iter()
        .position(|v| !v.is_finite())
        .map(|k| (start + k, x[start + k]))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dot_is_blockwise_and_path_independent() {
        let n = 3 * DOT_BLOCK + 17 + PAR_THRESHOLD;
        let x: Vec<f64> = (0..n)
            .map(|i| ((i * 7919) % 1013) as f64 * 1e-3 - 0.5)
            .collect();
        let y: Vec<f64> = (0..n).map(|i| ((i * 104729) % 997) as f64 * 1e-2).collect();
        let reference = x
            .chunks(DOT_BLOCK)
            .zip(y.chunks(DOT_BLOCK))
            .fold(0.0, |s, (a, b)| s + block_dot(a, b));
        assert_eq!(dot(&x, &y).to_bits(), reference.to_bits());
        let naive: f64 = x.iter().zip(&y).map(|(a, b)| a * b).sum();
        assert!((dot(&x, &y) - naive).abs() <= 1e-9 * naive.abs().max(1.0));
    }

    #[test]
    fn the_first_non_finite_entry_is_found_on_both_paths() {
        for n in [0, 10, PAR_THRESHOLD - 1, 5 * SCAN_CHUNK + 3] {
            let mut x: Vec<f64> = (0..n).map(|i| i as f64 * 0.5 - 7.0).collect();
            assert_eq!(first_non_finite(&x), None, "n = {n}");
            if n == 0 {
                continue;
            }
            // Two bad entries in different blocks (or one block), the later one first written.
            let (early, late) = (n / 3, n - 1);
            x[late] = f64::NAN;
            x[early] = f64::NEG_INFINITY;
            assert_eq!(
                first_non_finite(&x),
                Some((early, f64::NEG_INFINITY)),
                "n = {n}"
            );
            x[early] = 1.0;
            let (i, v) = first_non_finite(&x).unwrap();
            assert!(i == late && v.is_nan(), "n = {n}");
        }
    }

    #[test]
    fn axpy_and_copy_long_vectors() {
        let n = PAR_THRESHOLD * 2 + 5;
        let x: Vec<f64> = (0..n).map(|i| i as f64).collect();
        let mut y = vec![1.0; n];
        axpy(2.0, &x, &mut y);
        assert!(y
            .iter()
            .enumerate()
            .all(|(i, v)| *v == 1.0 + 2.0 * i as f64));
        copy(&x, &mut y);
        assert_eq!(x, y);
    }
}
