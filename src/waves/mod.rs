//! Linear wave-maker theory for a piston paddle (paper section 4.2, Eq. 24-26).
//!
//! - Dispersion relation (Eq. 26): `omega^2 = g k tanh(k d)`.
//! - Piston transfer function (Dean & Dalrymple 1991, section 6.2):
//!   `H / S = 2 (cosh 2kd - 1) / (sinh 2kd + 2kd)`, so the stroke for a wave height `H` is
//!   `S = H (sinh 2kd + 2kd) / (2 (cosh 2kd - 1))`. The paper's Eq. 25 prints the denominator as
//!   `2 cosh(2kd) - 1`, a misplaced bracket: with it, the first wave train of the paper
//!   (d = 0.5 m, L = 1.5 m, H = 0.05 m) would get a stroke of 0.0286 m instead of 0.0290 m, the
//!   second (L = 3 m, H = 0.1 m) 0.0841 m instead of 0.0976 m.
//! - Paddle velocity (Eq. 24): `v = 0.5 S omega sin(omega t)`, displacement `0.5 S (1 - cos
//!   omega t)` from the rest position; here the displacement is multiplied by a ramp `r(t)`
//!   rising smoothly from 0 to 1 so that the paddle starts without a jolt and never moves behind
//!   its rest position.
//! - Second-order generation (optional, [`PistonWaveMaker::with_second_order`]): a paddle moved
//!   by linear theory also makes a *free* second harmonic, a wave of period `T / 2` that runs
//!   at its own speed and beats along the flume against the second harmonic bound to the
//!   primary wave. Madsen (1971) adds the paddle motion that cancels it,
//!   `A2 sin(2 theta)` beside the linear `(S / 2) sin(theta)`, with
//!   `A2 = H^2 / (32 d) (3 cosh kd / sinh^3 kd - 2 / m1)` and `m1 = H / S` the transfer
//!   function above ([`madsen_second_order`]); it holds for `H L^2 / d^3 < 8 pi^2 / 3`
//!   ([`MADSEN_URSELL_LIMIT`]). The bound harmonic it leaves is Stokes's,
//!   [`stokes_second_harmonic`].
//!
//! Beyond linear theory, for the analysis of wave runs:
//!
//! - [`stream_function`]: steady nonlinear regular waves by the Fourier-approximation method
//!   (Rienecker & Fenton 1981, Fenton 1988), with Stokes' first or second definition of the
//!   current (the second is the closed flume, with its return current);
//! - [`analysis`]: wave height and period from a gauge record (zero up-crossings, first-harmonic
//!   fit) and the two-gauge incident/reflected separation of Goda & Suzuki (1976);
//! - [`loads`]: quasi-static wave pressures on a vertical wall by Goda's (2000) and Sainflou's
//!   formulas, with the breakwater of Didier et al. (2014).

use crate::math::Real;

pub mod analysis;
pub mod loads;
pub mod stream_function;

/// Standard gravity used by the wave-maker helpers when none is given, m/s².
pub const G: Real = 9.81;

/// Why a wave-maker input is refused.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("{0}")]
pub struct WaveError(pub String);

fn positive(name: &str, v: Real) -> Result<(), WaveError> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(WaveError(format!("{name} must be finite and > 0, got {v}")))
    }
}

/// Angular frequency `omega = sqrt(g k tanh(k d))` of waves of wave number `k` (1/m) in water of
/// depth `d` (m) under gravity `g`.
pub fn angular_frequency(k: Real, depth: Real, g: Real) -> Real {
    (g * k * (k * depth).tanh()).sqrt()
}

/// Linear group velocity `c_g = (omega / k) (1 + 2kd / sinh 2kd) / 2` (m/s) of waves of wave
/// number `k` (1/m) in water of depth `d` (m) under gravity `g`.
pub fn group_velocity(k: Real, depth: Real, g: Real) -> Real {
    let x = 2.0 * k * depth;
    0.5 * angular_frequency(k, depth, g) / k * (1.0 + x / x.sinh())
}

/// Wave number `k` (1/m) of waves of the given period (s) in water of depth `d` (m): the root
/// of the dispersion relation, by Newton's method from the deep-water value (to machine
/// precision; the relation is monotone in `k`, so the root is unique).
///
/// # Errors
///
/// When the period, depth or gravity is not finite and positive.
pub fn wave_number(period: Real, depth: Real, g: Real) -> Result<Real, WaveError> {
    positive("period", period)?;
    positive("depth", depth)?;
    positive("gravity", g)?;
    let omega = 2.0 * std::f64::consts::PI / period;
    // f(k) = g k tanh(k d) - omega^2, increasing for k > 0. Start above the root: the
    // deep-water k0 = omega^2 / g is a lower bound and the shallow-water omega / sqrt(g d) too;
    // their maximum times a small factor converges monotonically from above.
    let k0 = omega * omega / g;
    let mut k = (k0.max(omega / (g * depth).sqrt())) * 1.5;
    for _ in 0..100 {
        let t = (k * depth).tanh();
        let f = g * k * t - omega * omega;
        let df = g * t + g * k * depth * (1.0 - t * t);
        let next = k - f / df;
        if (next - k).abs() <= 1e-15 * k {
            return Ok(next);
        }
        k = next;
    }
    Ok(k)
}

/// Piston stroke `S` (m, the full travel) that makes waves of height `height` (m) with wave
/// number `k` (1/m) in water of depth `d` (m): the Dean & Dalrymple transfer function.
pub fn piston_stroke(height: Real, k: Real, depth: Real) -> Real {
    let x = 2.0 * k * depth;
    height * (x.sinh() + x) / (2.0 * (x.cosh() - 1.0))
}

/// Amplitude `A2` (m) of Madsen's (1971) second-order paddle displacement for regular waves of
/// height `height` (m) and wave number `k` (1/m) in water of depth `d` (m):
/// `A2 = H^2 / (32 d) (3 cosh kd / sinh^3 kd - 2 / m1)`, `m1 = H / S` the piston transfer
/// function ([`piston_stroke`]). A paddle at `(S / 2) sin(theta) + A2 sin(2 theta)` makes the
/// wave of height `H` with Stokes's bound second harmonic and no free one. Negative in deeper
/// water (the paper's first wave train, kd = 2.09): the correction then moves in the opposite
/// phase.
pub fn madsen_second_order(height: Real, k: Real, depth: Real) -> Real {
    let kd = k * depth;
    let m1 = height / piston_stroke(height, k, depth);
    height * height / (32.0 * depth) * (3.0 * kd.cosh() / kd.sinh().powi(3) - 2.0 / m1)
}

/// The largest `H L^2 / d^3` (an Ursell number) for which Madsen's (1971) second-order
/// theory holds, `8 pi^2 / 3`: his condition for the second-order terms to stay small.
pub const MADSEN_URSELL_LIMIT: Real = 8.0 * std::f64::consts::PI * std::f64::consts::PI / 3.0;

/// Amplitude (m) of the second harmonic bound to a regular wave of height `height` (m) and wave
/// number `k` (1/m) in water of depth `d` (m), by Stokes's second-order theory:
/// `a2 = k H^2 / 16 cosh kd (2 + cosh 2kd) / sinh^3 kd` (the surface
/// `(H / 2) cos theta + a2 cos 2 theta`; in deep water `k H^2 / 8`).
pub fn stokes_second_harmonic(height: Real, k: Real, depth: Real) -> Real {
    let kd = k * depth;
    k * height * height / 16.0 * kd.cosh() * (2.0 + (2.0 * kd).cosh()) / kd.sinh().powi(3)
}

/// A piston wave maker driven by linear theory for regular waves, optionally with Madsen's
/// second-order correction.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PistonWaveMaker {
    /// Target wave height `H` in m.
    pub height: Real,
    /// Still-water depth `d` at the paddle in m.
    pub depth: Real,
    /// Wave number `k` in 1/m.
    pub k: Real,
    /// Angular frequency `omega` in rad/s.
    pub omega: Real,
    /// Stroke `S` in m.
    pub stroke: Real,
    /// Ramp time in s: the motion is multiplied by `r(t) = (1 - cos(pi t / ramp)) / 2` for
    /// `t < ramp` (0: no ramp).
    pub ramp: Real,
    /// Amplitude of the second-order displacement in m, [`madsen_second_order`]: 0 for linear
    /// generation (the paper's), set by [`PistonWaveMaker::with_second_order`].
    pub second_order: Real,
}

impl PistonWaveMaker {
    /// Regular waves of the given height, wavelength (m) and depth.
    ///
    /// # Errors
    ///
    /// When an input is not finite and positive, or the ramp is negative or not finite.
    pub fn from_wavelength(
        height: Real,
        wavelength: Real,
        depth: Real,
        ramp: Real,
        g: Real,
    ) -> Result<Self, WaveError> {
        positive("wavelength", wavelength)?;
        let k = 2.0 * std::f64::consts::PI / wavelength;
        Self::build(height, k, depth, ramp, g)
    }

    /// Regular waves of the given height, period (s) and depth.
    ///
    /// # Errors
    ///
    /// As [`PistonWaveMaker::from_wavelength`].
    pub fn from_period(
        height: Real,
        period: Real,
        depth: Real,
        ramp: Real,
        g: Real,
    ) -> Result<Self, WaveError> {
        let k = wave_number(period, depth, g)?;
        Self::build(height, k, depth, ramp, g)
    }

    fn build(height: Real, k: Real, depth: Real, ramp: Real, g: Real) -> Result<Self, WaveError> {
        positive("wave height", height)?;
        positive("depth", depth)?;
        positive("gravity", g)?;
        if !(ramp.is_finite() && ramp >= 0.0) {
            return Err(WaveError(format!(
                "ramp must be finite and >= 0, got {ramp}"
            )));
        }
        Ok(PistonWaveMaker {
            height,
            depth,
            k,
            omega: angular_frequency(k, depth, g),
            stroke: piston_stroke(height, k, depth),
            ramp,
            second_order: 0.0,
        })
    }

    /// The same waves made to second order: the paddle gains Madsen's (1971) displacement
    /// `-r(t)^2 A2 sin(2 omega t)` ([`madsen_second_order`]; the linear motion here is
    /// `(S / 2) sin(omega t - pi / 2)` about its mean, so Madsen's `A2 sin(2 theta)` has
    /// `theta = omega t - pi / 2`). The ramp enters squared, as the second harmonic grows with
    /// the square of the first. With it the paddle can move behind its rest position, by at most
    /// `4 A2^2 / S` (0.004 mm for the paper's H = 0.1 m wave train, 0.16 mm for its
    /// d = 0.266 m breakwater).
    ///
    /// # Errors
    ///
    /// When `H L^2 / d^3` is not below [`MADSEN_URSELL_LIMIT`], where the theory does not hold.
    pub fn with_second_order(mut self) -> Result<Self, WaveError> {
        let l = self.wavelength();
        let ursell = self.height * l * l / self.depth.powi(3);
        if !(ursell < MADSEN_URSELL_LIMIT) {
            return Err(WaveError(format!(
                "second-order generation needs H L^2 / d^3 < 8 pi^2 / 3 = {MADSEN_URSELL_LIMIT:.2} \
                 (Madsen 1971), got {ursell:.2}"
            )));
        }
        self.second_order = madsen_second_order(self.height, self.k, self.depth);
        Ok(self)
    }

    /// The same waves made by wave-maker theory of order `order`: 1 is linear generation (as
    /// built), 2 adds Madsen's second-order motion ([`PistonWaveMaker::with_second_order`]).
    ///
    /// # Errors
    ///
    /// Another order, or the limit of [`PistonWaveMaker::with_second_order`].
    pub fn with_order(self, order: i64) -> Result<Self, WaveError> {
        match order {
            1 => Ok(self),
            2 => self.with_second_order(),
            _ => Err(WaveError(format!(
                "`order` must be 1 (linear) or 2 (Madsen's second order), got {order}"
            ))),
        }
    }

    /// Wave period `2 pi / omega` in s.
    pub fn period(&self) -> Real {
        2.0 * std::f64::consts::PI / self.omega
    }

    /// Wavelength `2 pi / k` in m.
    pub fn wavelength(&self) -> Real {
        2.0 * std::f64::consts::PI / self.k
    }

    fn ramp_at(&self, t: Real) -> (Real, Real) {
        if self.ramp > 0.0 && t < self.ramp {
            if t <= 0.0 {
                return (0.0, 0.0);
            }
            let a = std::f64::consts::PI / self.ramp;
            (0.5 * (1.0 - (a * t).cos()), 0.5 * a * (a * t).sin())
        } else {
            (1.0, 0.0)
        }
    }

    /// Paddle velocity at time `t` (s), m/s: the derivative of
    /// [`PistonWaveMaker::displacement`], `r(t) 0.5 S omega sin(omega t) + r'(t) 0.5 S (1 - cos
    /// omega t)`; after the ramp exactly Eq. 24. With the second order, also the derivative of
    /// `-r(t)^2 A2 sin(2 omega t)`. Zero before `t = 0`.
    pub fn velocity(&self, t: Real) -> Real {
        if t <= 0.0 {
            return 0.0;
        }
        let (r, dr) = self.ramp_at(t);
        let wt = self.omega * t;
        let first = 0.5 * self.stroke * (r * self.omega * wt.sin() + dr * (1.0 - wt.cos()));
        if self.second_order == 0.0 {
            return first;
        }
        let a2 = self.second_order;
        first - a2 * (2.0 * r * dr * (2.0 * wt).sin() + r * r * 2.0 * self.omega * (2.0 * wt).cos())
    }

    /// Paddle displacement from its rest position at time `t` (s), m: `r(t) 0.5 S (1 - cos omega
    /// t)`, the ramp applied to Eq. 24's displacement. Linear, the paddle never moves behind its
    /// rest position and, after the ramp, sweeps `[0, S]` as without one. (Ramping the velocity
    /// instead would leave the paddle oscillating about a mean that the ramp sets, up to `S / 2`
    /// behind its rest position, where a flume's floor usually ends.) With the second order,
    /// plus `-r(t)^2 A2 sin(2 omega t)` ([`PistonWaveMaker::with_second_order`]).
    pub fn displacement(&self, t: Real) -> Real {
        if t <= 0.0 {
            return 0.0;
        }
        let (r, _) = self.ramp_at(t);
        let wt = self.omega * t;
        r * 0.5 * self.stroke * (1.0 - wt.cos()) - r * r * self.second_order * (2.0 * wt).sin()
    }
}

/// A paddle driven by a measured or designed position record `x(t)`: its velocity is the slope
/// of the piecewise-linear interpolant (before the first and after the last sample, at rest).
#[derive(Clone, Debug, PartialEq)]
pub struct PaddleSeries {
    t: Vec<Real>,
    x: Vec<Real>,
}

impl PaddleSeries {
    /// A record of positions `x` (m) at increasing times `t` (s).
    ///
    /// # Errors
    ///
    /// Fewer than two samples, lengths that differ, non-finite values or times that do not
    /// increase strictly.
    pub fn new(t: Vec<Real>, x: Vec<Real>) -> Result<Self, WaveError> {
        if t.len() != x.len() {
            return Err(WaveError(format!(
                "{} times but {} positions",
                t.len(),
                x.len()
            )));
        }
        if t.len() < 2 {
            return Err(WaveError(
                "a paddle record needs at least two samples".into(),
            ));
        }
        if let Some(i) = (0..t.len()).find(|&i| !(t[i].is_finite() && x[i].is_finite())) {
            return Err(WaveError(format!("sample {i} is not finite")));
        }
        check_increasing(&t)?;
        Ok(PaddleSeries { t, x })
    }

    /// Paddle velocity at time `t` (s), m/s.
    pub fn velocity(&self, t: Real) -> Real {
        let k = self.t.partition_point(|&ti| ti <= t);
        if k == 0 || k == self.t.len() {
            return 0.0;
        }
        (self.x[k] - self.x[k - 1]) / (self.t[k] - self.t[k - 1])
    }

    /// Paddle position at time `t` (s), m (the first sample before it, the last after it).
    pub fn position(&self, t: Real) -> Real {
        let k = self.t.partition_point(|&ti| ti <= t);
        if k == 0 {
            return self.x[0];
        }
        if k == self.t.len() {
            return self.x[k - 1];
        }
        let s = (t - self.t[k - 1]) / (self.t[k] - self.t[k - 1]);
        self.x[k - 1] * (1.0 - s) + self.x[k] * s
    }
}

/// An error naming the first time that does not exceed the one before it.
pub(crate) fn check_increasing(t: &[Real]) -> Result<(), WaveError> {
    match (1..t.len()).find(|&i| t[i] <= t[i - 1]) {
        Some(i) => Err(WaveError(format!(
            "times must increase: t[{i}] = {} after t[{}] = {}",
            t[i],
            i - 1,
            t[i - 1]
        ))),
        None => Ok(()),
    }
}
