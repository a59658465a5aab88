//! The error measure of the comparison: a simulated series linearly interpolated to the measured
//! times, its RMSE against the measurement, normalised by the range of the measurement; and the
//! noise of a pressure signal.

use super::lobovsky::Series;
use crate::math::Real;

/// The value at time `at` of the series `(t, v)` (times non-decreasing), interpolated linearly
/// between its two neighbouring samples; exactly `v[i]` at a sample time `t[i]`. `None` outside
/// `[t[0], t[last]]`, for an empty series or mismatched lengths.
pub fn interpolate(t: &[Real], v: &[Real], at: Real) -> Option<Real> {
    if t.is_empty() || t.len() != v.len() || !(at >= t[0] && at <= t[t.len() - 1]) {
        return None;
    }
    // The first sample later than `at`; `at` lies in [t[i - 1], t[i]).
    let i = t.partition_point(|&x| x <= at);
    if t[i - 1] == at {
        // A sample time (the last one included, so `i < t.len()` below).
        return Some(v[i - 1]);
    }
    let (t0, t1) = (t[i - 1], t[i]);
    Some(v[i - 1] + (v[i] - v[i - 1]) * (at - t0) / (t1 - t0))
}

/// The integral over `[a, b]` of the series `(t, v)` taken as linear between its samples (the
/// trapezoidal rule, with the values at `a` and `b` from [`interpolate`]): exact for a piecewise
/// linear signal sampled at its corners. `None` if `[a, b]` is not inside the series' span or a
/// value in it is not finite (a dry pressure probe is read as 0 before this is asked).
pub fn integral(t: &[Real], v: &[Real], a: Real, b: Real) -> Option<Real> {
    let (va, vb) = (interpolate(t, v, a)?, interpolate(t, v, b)?);
    if !(a <= b) {
        return None;
    }
    let (mut t0, mut v0, mut sum) = (a, va, 0.0);
    for (&ti, &vi) in t.iter().zip(v) {
        // A repeated time is a jump: the sample at `a` is the later one (`interpolate`'s
        // value), every sample up to `b` is integrated, so the segment ending at `b` ends at
        // the value before a jump there.
        if ti > a && ti <= b {
            sum += 0.5 * (v0 + vi) * (ti - t0);
            (t0, v0) = (ti, vi);
        }
    }
    sum += 0.5 * (v0 + vb) * (b - t0);
    sum.is_finite().then_some(sum)
}

/// A normalised RMSE and what it was computed from.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct Nrmse {
    /// RMSE / range.
    pub value: Real,
    /// Root mean square of simulated minus measured, in the series' unit.
    pub rmse: Real,
    /// The normalising range (max - min of the measurement), in the series' unit.
    pub range: Real,
    /// Measured samples compared.
    pub points: usize,
    /// First and last time compared.
    pub window: (Real, Real),
}

/// The nRMSE of `simulated` against `measured` over the measured samples with time in
/// `window` (inclusive) that the simulated series spans:
///
/// `sqrt(mean_i (s(t_i) - m_i)^2) / (max_i m_i - min_i m_i)`,
///
/// with `s(t_i)` the simulated series interpolated linearly ([`interpolate`]) to the measured
/// time `t_i`, and the range taken over the same samples. Samples where either value is not
/// finite are left out. `None` when fewer than two samples remain or their range is zero.
pub fn nrmse(measured: &Series, simulated: &Series, window: (Real, Real)) -> Option<Nrmse> {
    let pairs: Vec<(Real, Real, Real)> = measured
        .t
        .iter()
        .zip(&measured.v)
        .filter(|(&t, _)| t >= window.0 && t <= window.1)
        .filter_map(|(&t, &m)| {
            let s = interpolate(&simulated.t, &simulated.v, t)?;
            (s.is_finite() && m.is_finite()).then_some((t, m, s))
        })
        .collect();
    let (lo, hi) = pairs
        .iter()
        .fold((Real::INFINITY, Real::NEG_INFINITY), |(lo, hi), p| {
            (lo.min(p.1), hi.max(p.1))
        });
    from_pairs(&pairs, hi - lo)
}

/// The nRMSE of `simulated` against measured points `(t, value)`, normalised by a given
/// `range` (for a few points that do not span the quantity's range themselves). Points outside
/// the simulated series' span are left out. `None` when no point remains or the range is not
/// positive.
pub fn nrmse_points(measured: &[(Real, Real)], simulated: &Series, range: Real) -> Option<Nrmse> {
    let pairs: Vec<(Real, Real, Real)> = measured
        .iter()
        .filter_map(|&(t, m)| {
            let s = interpolate(&simulated.t, &simulated.v, t)?;
            (s.is_finite() && m.is_finite()).then_some((t, m, s))
        })
        .collect();
    if pairs.is_empty() {
        return None;
    }
    from_pairs(&pairs, range)
}

fn from_pairs(pairs: &[(Real, Real, Real)], range: Real) -> Option<Nrmse> {
    if pairs.is_empty() || !(range > 0.0) {
        return None;
    }
    let sum: Real = pairs.iter().map(|p| (p.2 - p.1).powi(2)).sum();
    let rmse = (sum / pairs.len() as Real).sqrt();
    Some(Nrmse {
        value: rmse / range,
        rmse,
        range,
        points: pairs.len(),
        window: (pairs[0].0, pairs[pairs.len() - 1].0),
    })
}

/// The centred moving average of `(t, v)` over a time window of total width `width`: at each
/// sample, the mean of the samples within `width / 2` of it. Times must not decrease; the
/// samples need not be evenly spaced.
pub fn moving_average(t: &[Real], v: &[Real], width: Real) -> Vec<Real> {
    let half = 0.5 * width;
    let n = t.len().min(v.len());
    let mut out = Vec::with_capacity(n);
    let (mut lo, mut hi, mut sum) = (0usize, 0usize, 0.0);
    for i in 0..n {
        while hi < n && t[hi] <= t[i] + half {
            sum += v[hi];
            hi += 1;
        }
        while t[lo] < t[i] - half {
            sum -= v[lo];
            lo += 1;
        }
        out.push(sum / (hi - lo) as Real);
    }
    out
}

/// The noise of a signal: the RMS of the signal minus its centred moving average of width
/// `width` ([`moving_average`], computed over the whole series), over the samples with time in
/// `window`. Non-finite samples are left out of the whole computation. `None` when fewer than
/// two samples lie in the window.
pub fn noise_rms(series: &Series, width: Real, window: (Real, Real)) -> Option<Real> {
    let (t, v): (Vec<Real>, Vec<Real>) = series
        .t
        .iter()
        .zip(&series.v)
        .filter(|(t, v)| t.is_finite() && v.is_finite())
        .map(|(&t, &v)| (t, v))
        .unzip();
    let mean = moving_average(&t, &v, width);
    let deviations: Vec<Real> = t
        .iter()
        .zip(v.iter().zip(&mean))
        .filter(|(&t, _)| t >= window.0 && t <= window.1)
        .map(|(_, (v, m))| v - m)
        .collect();
    if deviations.len() < 2 {
        return None;
    }
    let sum: Real = deviations.iter().map(|d| d * d).sum();
    Some((sum / deviations.len() as Real).sqrt())
}
