//! Wave height and period from gauge records, and the separation of incident and reflected
//! regular waves from two gauges.
//!
//! Every function takes the sample times `t` (s, strictly increasing, not necessarily uniform)
//! and the surface elevations (m) as slices of equal length. A sample that is not finite (a dry
//! gauge, a missing value) is skipped: it takes no part in a least-squares fit, and a wave whose
//! record holds such a sample is left out of the zero up-crossing statistics.

use super::{positive, WaveError};
use crate::math::Real;
use std::f64::consts::PI;

fn check_times(t: &[Real], series: &[&[Real]]) -> Result<(), WaveError> {
    for (i, s) in series.iter().enumerate() {
        if s.len() != t.len() {
            return Err(WaveError(format!(
                "series {i} has {} samples but there are {} times",
                s.len(),
                t.len()
            )));
        }
    }
    if let Some(i) = t.iter().position(|v| !v.is_finite()) {
        return Err(WaveError(format!("time {i} is not finite")));
    }
    super::check_increasing(t)
}

/// One wave between two successive zero up-crossings.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct IndividualWave {
    /// Time of the up-crossing that starts the wave, s (linear interpolation between samples).
    pub start: Real,
    /// Period: the time to the next up-crossing, s.
    pub period: Real,
    /// Height: the highest crest minus the lowest trough between the two crossings, m (each
    /// extremum refined by the parabola through the extreme sample and its two neighbours).
    pub height: Real,
}

/// Half-width of the band about the mean level that a zero up-crossing must pass through,
/// as a fraction of the record's range (crest to trough): 0.1, a tenth of the wave height.
pub const HYSTERESIS: Real = 0.1;

/// Zero up-crossing statistics of a record.
#[derive(Clone, Debug, PartialEq)]
pub struct ZeroCrossing {
    /// Mean of the finite samples, m: the level the crossings are counted about.
    pub mean_level: Real,
    /// The complete waves found, in order (those with a non-finite sample left out).
    pub waves: Vec<IndividualWave>,
    /// Mean height of [`ZeroCrossing::waves`], m.
    pub mean_height: Real,
    /// Mean period of [`ZeroCrossing::waves`], s.
    pub mean_period: Real,
}

/// Zero up-crossing analysis of the elevation record `eta` (m) at times `t` (s): the waves between
/// successive up-crossings of the mean level (the mean of the finite samples over the whole
/// record, so pass the window of interest) and their mean height and period. An up-crossing
/// counts only between a dip below and a rise above a band of +-[`HYSTERESIS`] times the record's
/// range about the mean (the last up-crossing before the rise): ripples on a crest or trough
/// that brush the mean level, as an SPH gauge's do, are not waves. Only complete waves
/// count: the part before the first and after the last up-crossing is ignored, as is a wave with
/// a non-finite sample. Heights are limited by the sampling: with the parabolic refinement of the
/// extrema, a sinusoid sampled 20 times a period loses under 0.1 % of its height.
///
/// # Errors
///
/// Lengths that differ, times that are not finite or do not increase, fewer than two finite
/// samples, or no complete wave in the record.
pub fn zero_up_crossing(t: &[Real], eta: &[Real]) -> Result<ZeroCrossing, WaveError> {
    check_times(t, &[eta])?;
    let finite: Vec<Real> = eta.iter().copied().filter(|v| v.is_finite()).collect();
    if finite.len() < 2 {
        return Err(WaveError("fewer than two finite samples".into()));
    }
    let mean = finite.iter().sum::<Real>() / finite.len() as Real;
    let e: Vec<Real> = eta.iter().map(|v| v - mean).collect();
    let (lo, hi) = finite
        .iter()
        .fold((Real::INFINITY, Real::NEG_INFINITY), |(a, b), &v| {
            (a.min(v), b.max(v))
        });
    let band = HYSTERESIS * (hi - lo);
    // Up-crossings between samples i and i + 1, both finite: e[i] < 0 <= e[i + 1]; the last
    // one after a dip below -band is taken when the record next rises above +band.
    let mut crossings: Vec<(usize, Real)> = Vec::new();
    let mut armed = false;
    let mut candidate: Option<(usize, Real)> = None;
    for i in 0..e.len().saturating_sub(1) {
        let (a, b) = (e[i], e[i + 1]);
        if a.is_finite() && a <= -band {
            armed = true;
            candidate = None;
        }
        if a.is_finite() && b.is_finite() && a < 0.0 && b >= 0.0 {
            let s = a / (a - b);
            candidate = Some((i, t[i] + s * (t[i + 1] - t[i])));
        }
        if armed && b.is_finite() && b >= band {
            if let Some(c) = candidate.take() {
                crossings.push(c);
                armed = false;
            }
        }
    }
    let mut waves = Vec::new();
    for pair in crossings.windows(2) {
        let (i0, t0) = pair[0];
        let (i1, t1) = pair[1];
        let range = i0..=i1 + 1;
        if e[range.clone()].iter().any(|v| !v.is_finite()) {
            continue;
        }
        let (mut imax, mut imin) = (i0, i0);
        for i in range {
            if e[i] > e[imax] {
                imax = i;
            }
            if e[i] < e[imin] {
                imin = i;
            }
        }
        let crest = refine_extremum(t, &e, imax, i0, i1 + 1);
        let trough = refine_extremum(t, &e, imin, i0, i1 + 1);
        waves.push(IndividualWave {
            start: t0,
            period: t1 - t0,
            height: crest - trough,
        });
    }
    if waves.is_empty() {
        return Err(WaveError(
            "no complete wave (two up-crossings with finite samples between) in the record".into(),
        ));
    }
    let nw = waves.len() as Real;
    Ok(ZeroCrossing {
        mean_level: mean,
        mean_height: waves.iter().map(|w| w.height).sum::<Real>() / nw,
        mean_period: waves.iter().map(|w| w.period).sum::<Real>() / nw,
        waves,
    })
}

/// The extremum of the parabola through samples `i - 1, i, i + 1` (when all three lie within
/// `lo..=hi`), else the sample value itself.
fn refine_extremum(t: &[Real], e: &[Real], i: usize, lo: usize, hi: usize) -> Real {
    if i == 0 || i <= lo || i >= hi || i + 1 >= e.len() {
        return e[i];
    }
    let (x0, x2) = (t[i - 1] - t[i], t[i + 1] - t[i]);
    let (y0, y1, y2) = (e[i - 1], e[i], e[i + 1]);
    // Parabola y = a x^2 + b x + y1 through the three points (the middle one at x = 0).
    let d = x0 * x2 * (x0 - x2);
    if d == 0.0 {
        return y1;
    }
    let a = (x2 * (y0 - y1) - x0 * (y2 - y1)) / d;
    let b = (x0 * x0 * (y2 - y1) - x2 * x2 * (y0 - y1)) / d;
    if a == 0.0 {
        return y1;
    }
    let xv = -b / (2.0 * a);
    if xv < x0 || xv > x2 {
        return y1;
    }
    y1 - b * b / (4.0 * a)
}

/// A least-squares fit `eta = mean + a cos(omega t) + b sin(omega t)`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HarmonicFit {
    /// Period of the fit, s.
    pub period: Real,
    /// Mean level, m.
    pub mean: Real,
    /// Coefficient of `cos(omega t)`, m.
    pub cos: Real,
    /// Coefficient of `sin(omega t)`, m.
    pub sin: Real,
    /// Amplitude `sqrt(a^2 + b^2)`, m.
    pub amplitude: Real,
    /// Height of the first harmonic, `2 x amplitude`, m.
    pub height: Real,
    /// Root-mean-square of the residual over the samples used, m.
    pub residual_rms: Real,
    /// Number of (finite) samples used.
    pub samples: usize,
}

/// Least-squares fit of the first harmonic at the given period (s) to the elevation record `eta`
/// (m) at times `t` (s), skipping non-finite samples; the wave height is twice the fitted
/// amplitude. The higher harmonics of a nonlinear wave do not bias the fit over a whole number
/// of periods (they are orthogonal to it); over a window that is not, they bias it by at most
/// their amplitude times about one over the number of periods in the window.
///
/// # Errors
///
/// Lengths that differ, bad times or period, fewer than three finite samples, or samples that
/// do not determine the fit (e.g. all at the same phase).
pub fn harmonic_fit(t: &[Real], eta: &[Real], period: Real) -> Result<HarmonicFit, WaveError> {
    let f = fit_harmonics(t, eta, period, 1)?;
    let (a, b) = (f.cos[0], f.sin[0]);
    let amplitude = a.hypot(b);
    Ok(HarmonicFit {
        period,
        mean: f.mean,
        cos: a,
        sin: b,
        amplitude,
        height: 2.0 * amplitude,
        residual_rms: f.residual_rms,
        samples: f.samples,
    })
}

/// A least-squares fit of a mean and harmonics `1..=H` of one period, phases referred to
/// t = 0: `mean + sum_k cos[k-1] cos(k w t) + sin[k-1] sin(k w t)`.
struct Harmonics {
    mean: Real,
    cos: Vec<Real>,
    sin: Vec<Real>,
    residual_rms: Real,
    samples: usize,
}

impl Harmonics {
    /// The fitted wave less its mean at phase `ph = w t`.
    fn wave(&self, ph: Real) -> Real {
        self.cos
            .iter()
            .zip(&self.sin)
            .enumerate()
            .map(|(k, (a, b))| {
                let (s, c) = ((k + 1) as Real * ph).sin_cos();
                a * c + b * s
            })
            .sum()
    }
}

/// The least squares behind [`harmonic_fit`] and [`periodic_fit`]: normal equations in the
/// basis `1, cos(k w (t - t0)), sin(k w (t - t0))` (shifted to the window's first time for
/// accuracy, then moved back to t = 0), solved by Cholesky; non-finite samples skipped.
fn fit_harmonics(
    t: &[Real],
    eta: &[Real],
    period: Real,
    harmonics: usize,
) -> Result<Harmonics, WaveError> {
    check_times(t, &[eta])?;
    positive("period", period)?;
    if harmonics == 0 {
        return Err(WaveError(
            "a harmonic fit needs at least one harmonic".into(),
        ));
    }
    let omega = 2.0 * PI / period;
    let m = 2 * harmonics + 1;
    let t0 = t.first().copied().unwrap_or(0.0);
    let basis = |ti: Real, f: &mut Vec<Real>| {
        f.clear();
        f.push(1.0);
        let ph = omega * (ti - t0);
        for k in 1..=harmonics {
            let (s, c) = (k as Real * ph).sin_cos();
            f.push(c);
            f.push(s);
        }
    };
    let mut normal = nalgebra::DMatrix::<Real>::zeros(m, m);
    let mut rhs = nalgebra::DVector::<Real>::zeros(m);
    let mut f = Vec::with_capacity(m);
    let mut n = 0;
    for (&ti, &ei) in t.iter().zip(eta) {
        if !ei.is_finite() {
            continue;
        }
        basis(ti, &mut f);
        for i in 0..m {
            for j in 0..m {
                normal[(i, j)] += f[i] * f[j];
            }
            rhs[i] += f[i] * ei;
        }
        n += 1;
    }
    if n < m {
        return Err(WaveError(format!(
            "a fit of {harmonics} harmonic(s) needs at least {m} finite samples, got {n}"
        )));
    }
    // The normal matrix is n/2 on its diagonal over whole periods; a pivot far below that
    // means the samples do not separate the harmonics.
    let x = normal
        .cholesky()
        .filter(|c| {
            let l = c.l_dirty();
            (0..m).all(|i| l[(i, i)] * l[(i, i)] > 1e-8 * n as Real)
        })
        .map(|c| c.solve(&rhs))
        .ok_or_else(|| {
            WaveError(format!(
                "the samples do not determine {harmonics} harmonic(s) (window too short, one \
                 phase, or sampled too coarsely)"
            ))
        })?;
    let mut ss = 0.0;
    for (&ti, &ei) in t.iter().zip(eta) {
        if ei.is_finite() {
            basis(ti, &mut f);
            let v: Real = f.iter().zip(x.iter()).map(|(a, b)| a * b).sum();
            ss += (ei - v) * (ei - v);
        }
    }
    // a cos(k w (t - t0)) + b sin(k w (t - t0)) = A cos(k w t) + B sin(k w t)
    let (mut cos, mut sin) = (Vec::with_capacity(harmonics), Vec::with_capacity(harmonics));
    for k in 1..=harmonics {
        let (s0, c0) = (k as Real * omega * t0).sin_cos();
        let (a, b) = (x[2 * k - 1], x[2 * k]);
        cos.push(a * c0 - b * s0);
        sin.push(a * s0 + b * c0);
    }
    Ok(Harmonics {
        mean: x[0],
        cos,
        sin,
        residual_rms: (ss / n as Real).sqrt(),
        samples: n,
    })
}

/// The periodic part of a regular-wave record: the mean and the first harmonics at the paddle's
/// period, fitted by least squares ([`periodic_fit`]).
#[derive(Clone, Debug, PartialEq)]
pub struct PeriodicFit {
    /// Period of the fit, s.
    pub period: Real,
    /// Mean level, m.
    pub mean: Real,
    /// Amplitude of each harmonic, the first first, m.
    pub amplitudes: Vec<Real>,
    /// Highest point of the fitted wave over its mean, m.
    pub crest: Real,
    /// Lowest point of the fitted wave under its mean (negative), m.
    pub trough: Real,
    /// Phase `omega t` (rad, in `[0, 2 pi)`) where the fitted wave has its crest: crests at
    /// `t = (crest_phase + 2 pi n) / omega`.
    pub crest_phase: Real,
    /// Phase `omega t` (rad, in `[0, 2 pi)`) of the fitted wave's trough.
    pub trough_phase: Real,
    /// Crest-to-trough height of the fitted wave, `crest - trough`, m.
    pub height: Real,
    /// Root-mean-square of the residual over the samples used, m: what is not periodic at the
    /// period (noise, free waves of other periods, a drifting level).
    pub residual_rms: Real,
    /// Number of (finite) samples used.
    pub samples: usize,
}

/// Least-squares fit of the mean and `harmonics` harmonics of the given period (s) to the
/// elevation record `eta` (m) at times `t` (s), skipping non-finite samples. Its crest-to-trough
/// height is the height of the record's periodic wave, which a regular-wave theory predicts:
/// unlike a zero up-crossing height it is not raised by noise or by the wave-to-wave
/// scatter, and unlike the first-harmonic height it keeps a nonlinear wave's higher
/// harmonics. Crest and trough are found on 64 points per harmonic and period, refined by
/// golden-section search.
///
/// # Errors
///
/// Lengths that differ, bad times or period, no harmonic, fewer than `2 harmonics + 1` finite
/// samples, or samples that do not determine the fit (a window too short for the harmonics,
/// or sampled too coarsely for the highest).
pub fn periodic_fit(
    t: &[Real],
    eta: &[Real],
    period: Real,
    harmonics: usize,
) -> Result<PeriodicFit, WaveError> {
    let f = fit_harmonics(t, eta, period, harmonics)?;
    let samples = 64 * harmonics;
    let step = 2.0 * PI / samples as Real;
    let extreme = |sign: Real| -> (Real, Real) {
        let g = |ph: Real| sign * f.wave(ph);
        let best = (0..samples)
            .map(|i| i as Real * step)
            .max_by(|a, b| g(*a).total_cmp(&g(*b)))
            .unwrap_or(0.0);
        // The maximum of g within one step either side.
        let ph = golden_section(best - step, best + step, |ph| {
            Ok::<_, std::convert::Infallible>(-g(ph))
        });
        let ph = ph.unwrap_or_else(|e| match e {});
        (f.wave(ph), ph.rem_euclid(2.0 * PI))
    };
    let ((crest, crest_phase), (trough, trough_phase)) = (extreme(1.0), extreme(-1.0));
    Ok(PeriodicFit {
        period,
        mean: f.mean,
        amplitudes: f.cos.iter().zip(&f.sin).map(|(a, b)| a.hypot(*b)).collect(),
        crest,
        trough,
        crest_phase,
        trough_phase,
        height: crest - trough,
        residual_rms: f.residual_rms,
        samples: f.samples,
    })
}

/// The period (s) of the record's periodic wave: the period, within `guess (1 +- spread)`, whose
/// least-squares fit of the mean and `harmonics` harmonics ([`periodic_fit`]) leaves the
/// smallest residual. It uses every sample of the window, where a zero up-crossing period rests
/// on two crossings, each moved by the surface's noise: on a record of a few waves it is the
/// steadier measure of the frequency. The residual is scanned on 64 periods across the interval
/// and its minimum refined by golden-section search between the scan's neighbours of the best.
///
/// # Errors
///
/// As [`periodic_fit`] at any period of the interval, and a `spread` outside (0, 1).
pub fn fitted_period(
    t: &[Real],
    eta: &[Real],
    guess: Real,
    spread: Real,
    harmonics: usize,
) -> Result<Real, WaveError> {
    if !(spread > 0.0 && spread < 1.0) {
        return Err(WaveError(format!("spread {spread} outside (0, 1)")));
    }
    positive("guess period", guess)?;
    let residual = |period: Real| -> Result<Real, WaveError> {
        fit_harmonics(t, eta, period, harmonics).map(|f| f.residual_rms)
    };
    let scan = 64;
    let (lo, hi) = (guess * (1.0 - spread), guess * (1.0 + spread));
    let step = (hi - lo) / scan as Real;
    let mut best = (lo, Real::INFINITY);
    for i in 0..=scan {
        let period = lo + i as Real * step;
        let r = residual(period)?;
        if r < best.1 {
            best = (period, r);
        }
    }
    golden_section((best.0 - step).max(lo), (best.0 + step).min(hi), residual)
}

/// The minimum of `f` on `[a, b]` (where it has one, no other) by 60 steps of golden-section
/// search: the midpoint of the last interval. An error of `f` ends the search.
fn golden_section<E>(
    mut a: Real,
    mut b: Real,
    f: impl Fn(Real) -> Result<Real, E>,
) -> Result<Real, E> {
    let r = 0.5 * (5.0f64.sqrt() - 1.0);
    for _ in 0..60 {
        let (c, d) = (b - r * (b - a), a + r * (b - a));
        if f(c)? < f(d)? {
            b = d;
        } else {
            a = c;
        }
    }
    Ok(0.5 * (a + b))
}

/// The first-harmonic height of one window of a record ([`window_heights`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WindowHeight {
    /// Start of the window, s.
    pub start: Real,
    /// First-harmonic height at the period over the window, m ([`harmonic_fit`]).
    pub height: Real,
}

/// The first-harmonic height ([`harmonic_fit`] at `period`) over consecutive windows of `span`
/// periods, each starting `stride` periods after the last, from `t[0]` for as long as a whole
/// window lies within the record. A regular train gives the same height in every window (its
/// higher harmonics are orthogonal to the first over whole periods); how much the heights move
/// from window to window is how much the train's height moves in time, which a fit over the
/// whole record averages away and a difference between two gauges cannot tell from a loss of
/// height along the flume. A window with fewer than half its samples finite (a gauge dry for
/// part of it) is left out, as is one whose fit fails.
///
/// # Errors
///
/// Lengths that differ, bad times, and a `period`, `span` or `stride` that is not positive and
/// finite.
pub fn window_heights(
    t: &[Real],
    eta: &[Real],
    period: Real,
    span: Real,
    stride: Real,
) -> Result<Vec<WindowHeight>, WaveError> {
    check_times(t, &[eta])?;
    positive("period", period)?;
    positive("window span", span)?;
    positive("window stride", stride)?;
    let (Some(&first), Some(&last)) = (t.first(), t.last()) else {
        return Ok(Vec::new());
    };
    let (length, step) = (span * period, stride * period);
    let mut out = Vec::new();
    for k in 0.. {
        let start = first + k as Real * step;
        let end = start + length;
        // A millionth of a period of slack lets a window end on the record's last sample.
        if end > last + 1e-6 * period {
            break;
        }
        let (a, b) = (
            t.partition_point(|&v| v < start),
            t.partition_point(|&v| v < end),
        );
        let finite = eta[a..b].iter().filter(|v| v.is_finite()).count();
        if 2 * finite < b - a {
            continue;
        }
        if let Ok(f) = harmonic_fit(&t[a..b], &eta[a..b], period) {
            out.push(WindowHeight {
                start,
                height: f.height,
            });
        }
    }
    Ok(out)
}

/// Incident and reflected waves separated from two gauges.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Reflection {
    /// Amplitude of the incident wave (travelling towards +x), m.
    pub incident_amplitude: Real,
    /// Amplitude of the reflected wave (travelling towards -x), m.
    pub reflected_amplitude: Real,
    /// Reflection coefficient `Kr = a_R / a_I`.
    pub kr: Real,
    /// Phase of the incident wave at gauge 1, rad: `eta_I = a_I cos(k (x - x1) - omega t +
    /// phase)`.
    pub incident_phase: Real,
    /// Phase of the reflected wave at gauge 1, rad: `eta_R = a_R cos(k (x - x1) + omega t -
    /// phase)`.
    pub reflected_phase: Real,
    /// `dx / L`, the gauge spacing in wavelengths.
    pub spacing_over_wavelength: Real,
}

/// The two-gauge separation of Goda & Suzuki (1976), "Estimation of incident and reflected
/// waves in random wave experiments", Proc. 15th ICCE, for regular waves of one period: the first
/// harmonic of each record is fitted by least squares at `period` (s) ([`harmonic_fit`], skipping
/// non-finite samples), and with complex amplitudes `Z_n` (`eta_n = Re[Z_n e^{-i omega t}]`) the
/// incident and reflected waves `Z_1 = Z_I + Z_R`, `Z_2 = Z_I e^{i k dx} + Z_R e^{-i k dx}` give
/// `Z_I = (Z_2 - Z_1 e^{-i k dx}) / (2 i sin k dx)` and `Z_R = (Z_1 e^{i k dx} - Z_2) / (2 i
/// sin k dx)`. Gauge 2 stands `dx` (m) beyond gauge 1 in the direction of the incident waves; `k`
/// (1/m) is their wave number (from [`super::wave_number`] or a nonlinear theory).
///
/// The method divides by `sin(k dx)`: it fails when `dx` is a multiple of `L / 2`, and noise is
/// amplified by `1 / (2 |sin k dx|)`. Goda & Suzuki recommend `0.05 < dx / L < 0.45`; spacings
/// within `0.05 L` of a multiple of `L / 2` (where `|sin k dx| < sin(0.1 pi) = 0.31`) are
/// refused. Higher harmonics of nonlinear waves (bound, not free) are left out by the fit.
///
/// # Errors
///
/// As [`harmonic_fit`], a `dx` or `k` that is not finite and positive, or a spacing within
/// `0.05 L` of a multiple of `L / 2`.
pub fn goda_suzuki(
    t: &[Real],
    eta1: &[Real],
    eta2: &[Real],
    dx: Real,
    k: Real,
    period: Real,
) -> Result<Reflection, WaveError> {
    check_times(t, &[eta1, eta2])?;
    positive("gauge spacing", dx)?;
    positive("wave number", k)?;
    positive("period", period)?;
    let ratio = dx * k / (2.0 * PI);
    let frac = (2.0 * ratio).fract() / 2.0; // dx / L modulo 1/2
    if !(0.05..=0.45).contains(&frac) {
        return Err(WaveError(format!(
            "gauge spacing dx / L = {ratio:.4} lies within 0.05 of a multiple of 1/2: the \
             two-gauge separation is ill-conditioned there (Goda & Suzuki: 0.05 < dx / L < 0.45)"
        )));
    }
    // Use only the times where both gauges have a finite sample, so that both fits see the
    // same window.
    let both: Vec<usize> = (0..t.len())
        .filter(|&i| eta1[i].is_finite() && eta2[i].is_finite())
        .collect();
    let tt: Vec<Real> = both.iter().map(|&i| t[i]).collect();
    let e1: Vec<Real> = both.iter().map(|&i| eta1[i]).collect();
    let e2: Vec<Real> = both.iter().map(|&i| eta2[i]).collect();
    let f1 = harmonic_fit(&tt, &e1, period)?;
    let f2 = harmonic_fit(&tt, &e2, period)?;
    // Complex arithmetic by hand: (re, im).
    let z1 = (f1.cos, f1.sin);
    let z2 = (f2.cos, f2.sin);
    let kd = k * dx;
    let (c, s) = (kd.cos(), kd.sin());
    let mul = |a: (Real, Real), b: (Real, Real)| (a.0 * b.0 - a.1 * b.1, a.0 * b.1 + a.1 * b.0);
    let sub = |a: (Real, Real), b: (Real, Real)| (a.0 - b.0, a.1 - b.1);
    // divide by 2 i s: (x + i y) / (2 i s) = (y - i x) / (2 s)
    let div2is = |a: (Real, Real)| (a.1 / (2.0 * s), -a.0 / (2.0 * s));
    let zi = div2is(sub(z2, mul(z1, (c, -s))));
    let zr = div2is(sub(mul(z1, (c, s)), z2));
    let ai = zi.0.hypot(zi.1);
    let ar = zr.0.hypot(zr.1);
    if !(ai > 0.0) {
        return Err(WaveError("no incident wave in the records".into()));
    }
    Ok(Reflection {
        incident_amplitude: ai,
        reflected_amplitude: ar,
        kr: ar / ai,
        incident_phase: zi.1.atan2(zi.0),
        reflected_phase: zr.1.atan2(zr.0),
        spacing_over_wavelength: ratio,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parabola_refines_a_sampled_peak() {
        let t: Vec<Real> = (0..5).map(|i| i as Real * 0.1).collect();
        let e: Vec<Real> = t.iter().map(|x| 1.0 - (x - 0.17) * (x - 0.17)).collect();
        let v = refine_extremum(&t, &e, 2, 0, 4);
        assert!((v - 1.0).abs() < 1e-14, "{v}");
    }

    /// A record sampled at 100 Hz: `mean + a(t) cos(w t) + 0.2 a(t) cos(2 w t)`.
    fn modulated(period: Real, a: impl Fn(Real) -> Real, end: Real) -> (Vec<Real>, Vec<Real>) {
        let w = 2.0 * PI / period;
        let t: Vec<Real> = (0..=(end * 100.0).round() as usize)
            .map(|i| i as Real * 0.01)
            .collect();
        let e = t
            .iter()
            .map(|&t| 0.5 + a(t) * (w * t).cos() + 0.2 * a(t) * (2.0 * w * t).cos())
            .collect();
        (t, e)
    }

    #[test]
    fn window_heights_are_steady_on_a_regular_train() {
        let (t, e) = modulated(1.0, |_| 0.025, 10.0);
        let w = window_heights(&t, &e, 1.0, 2.0, 1.0).unwrap();
        // Windows of two periods every period from 0 to 8 s: nine, the last ending on the
        // record's last sample.
        assert_eq!(w.len(), 9);
        assert!((w[8].start - 8.0).abs() < 1e-12);
        for x in &w {
            // 200 samples over two whole periods: the sampled harmonics are orthogonal, so the
            // second leaves the first's fit exact but for round-off.
            assert!((x.height - 0.05).abs() < 1e-12, "{x:?}");
        }
    }

    #[test]
    fn window_heights_follow_a_slow_modulation() {
        // Height 0.05 m +- 20 % over 8 s. A window of two 1 s periods reads twice the mean of
        // the amplitude over it; what else the fit takes up (the modulated harmonics' leakage
        // into the first's fit) is of the order of the modulation's change over a window, a
        // tenth of the amplitude, times a few per cent: measured, at most 0.19 % of the height.
        let a = |t: Real| 0.025 * (1.0 + 0.2 * (2.0 * PI * t / 8.0).sin());
        let (t, e) = modulated(1.0, a, 16.0);
        let w = window_heights(&t, &e, 1.0, 2.0, 1.0).unwrap();
        assert_eq!(w.len(), 15);
        for x in &w {
            let inside: Vec<Real> = t
                .iter()
                .copied()
                .filter(|&v| v >= x.start && v < x.start + 2.0)
                .collect();
            let expected = 2.0 * inside.iter().map(|&v| a(v)).sum::<Real>() / inside.len() as Real;
            assert!(
                (x.height - expected).abs() < 0.005 * expected,
                "{x:?} against {expected}"
            );
        }
        let (lo, hi) = w.iter().fold((Real::INFINITY, 0.0), |(lo, hi), x| {
            (x.height.min(lo), x.height.max(hi))
        });
        assert!(lo < 0.042 && hi > 0.058, "{lo} {hi}");
    }

    #[test]
    fn window_heights_reject_a_bad_span_and_skip_a_dry_window() {
        let (t, mut e) = modulated(1.0, |_| 0.025, 6.0);
        assert!(window_heights(&t, &e, 1.0, 0.0, 1.0).is_err());
        assert!(window_heights(&t, &e, 1.0, 2.0, Real::NAN).is_err());
        assert!(window_heights(&t, &e[1..], 1.0, 2.0, 1.0).is_err());
        // A dry gauge over 0-3.5 s: of the windows starting at 0-4 s, those at 0 and 1 s hold
        // no finite sample and the one at 2 s a quarter of its samples; they are left out.
        for v in e.iter_mut().take(350) {
            *v = Real::NAN;
        }
        let w = window_heights(&t, &e, 1.0, 2.0, 1.0).unwrap();
        assert_eq!(w.first().map(|x| x.start), Some(3.0));
        assert_eq!(w.len(), 2);
        // The window at 3 s holds 1.5 periods of samples, over which the 5 mm second harmonic
        // is not orthogonal to the first; `harmonic_fit` bounds that bias by about its
        // amplitude over the number of periods (3 mm); measured: 0.1 mm.
        assert!((w[0].height - 0.05).abs() < 5e-4, "{:?}", w[0]);
    }
}
