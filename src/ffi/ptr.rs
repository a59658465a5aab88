//! Checked conversions of the raw pointers that cross the boundary.

use super::status::{Failure, MdbcStatus};
use crate::math::Vector;

/// The NULL-pointer failure for argument `name`.
pub(crate) fn null(name: &str) -> Failure {
    Failure::new(MdbcStatus::NullPointer, format!("`{name}` is NULL"))
}

/// A mutable reference to the single output `ptr`, or NULL_POINTER naming `name`.
///
/// # Safety
/// `ptr` must be NULL or valid for writes of one `T`.
pub(crate) unsafe fn out<'a, T>(ptr: *mut T, name: &str) -> Result<&'a mut T, Failure> {
    ptr.as_mut().ok_or_else(|| null(name))
}

/// A shared reference to the single input `ptr`, or NULL_POINTER naming `name`.
///
/// # Safety
/// `ptr` must be NULL or valid for reads of one `T`.
pub(crate) unsafe fn input<'a, T>(ptr: *const T, name: &str) -> Result<&'a T, Failure> {
    ptr.as_ref().ok_or_else(|| null(name))
}

/// `n * per` without overflow.
pub(crate) fn length(n: usize, per: usize, name: &str) -> Result<usize, Failure> {
    n.checked_mul(per)
        .filter(|&l| l <= isize::MAX as usize / std::mem::size_of::<f64>())
        .ok_or_else(|| {
            Failure::new(
                MdbcStatus::InvalidArgument,
                format!("`{name}`: count {n} is too large"),
            )
        })
}

/// The input array `ptr` of `len` values; NULL is accepted only when `len` is 0.
///
/// # Safety
/// `ptr` must be NULL or valid for reads of `len` values.
pub(crate) unsafe fn slice<'a, T>(
    ptr: *const T,
    len: usize,
    name: &str,
) -> Result<&'a [T], Failure> {
    if len == 0 {
        return Ok(&[]);
    }
    if ptr.is_null() {
        return Err(null(name));
    }
    Ok(std::slice::from_raw_parts(ptr, len))
}

/// The output array `ptr` of `len` values; NULL is an error.
///
/// # Safety
/// `ptr` must be NULL or valid for writes of `len` values.
pub(crate) unsafe fn slice_mut<'a, T>(
    ptr: *mut T,
    len: usize,
    name: &str,
) -> Result<&'a mut [T], Failure> {
    if ptr.is_null() {
        return Err(null(name));
    }
    if len == 0 {
        return Ok(&mut []);
    }
    Ok(std::slice::from_raw_parts_mut(ptr, len))
}

/// `n` points from an interleaved `x0, y0, x1, y1, ...` array, every coordinate finite.
///
/// # Safety
/// `ptr` must be NULL or valid for reads of `2 n` doubles.
pub(crate) unsafe fn points(ptr: *const f64, n: usize, name: &str) -> Result<Vec<Vector>, Failure> {
    let xy = slice(ptr, length(n, 2, name)?, name)?;
    let v: Vec<Vector> = xy
        .chunks_exact(2)
        .map(|c| Vector::new(c[0], c[1]))
        .collect();
    if let Some(k) = v.iter().position(|p| !(p.x.is_finite() && p.y.is_finite())) {
        return Err(Failure::new(
            MdbcStatus::InvalidArgument,
            format!("`{name}`: point {k} has a non-finite coordinate"),
        ));
    }
    Ok(v)
}

/// Checks that `value` is finite.
pub(crate) fn finite(value: f64, name: &str) -> Result<f64, Failure> {
    if value.is_finite() {
        Ok(value)
    } else {
        Err(Failure::new(
            MdbcStatus::InvalidArgument,
            format!("`{name}` = {value} is not finite"),
        ))
    }
}

/// A C flag: 0 false, 1 true, anything else an error.
pub(crate) fn flag(value: i32, name: &str) -> Result<bool, Failure> {
    match value {
        0 => Ok(false),
        1 => Ok(true),
        _ => Err(Failure::new(
            MdbcStatus::InvalidArgument,
            format!("`{name}` = {value}: a flag must be 0 or 1"),
        )),
    }
}

/// An enum integer that matched none of the values of `what`.
pub(crate) fn bad_enum(name: &str, value: i32, allowed: &str) -> Failure {
    Failure::new(
        MdbcStatus::InvalidArgument,
        format!("`{name}` = {value} is out of range: expected {allowed}"),
    )
}
