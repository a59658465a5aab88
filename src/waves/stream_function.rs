//! Steady nonlinear regular waves by the Fourier-approximation (stream-function) method of
//! Rienecker & Fenton (1981), in the form of Fenton (1988), "The numerical solution of steady
//! water wave problems", Computers & Geosciences 14(3), 357-368.
//!
//! # Formulation
//!
//! In a frame moving with the wave at the celerity `c`, with `X = x - c t` and `y` up from the
//! bed, the flow is steady and the stream function is
//!
//! `psi(X, y) = -ubar y + sum_{j=1..N} B_j sinh(j k y) / cosh(j k d) cos(j k X)`,
//!
//! with the velocity `(U, W) = (d psi/dy, -d psi/dX)` in the moving frame, so that `-ubar` is the
//! mean horizontal velocity under the troughs in that frame. The bed `y = 0` is the streamline
//! `psi = 0`; the free surface `y = eta(X)` is the streamline `psi = -Q`, where `Q` is the volume
//! flux per unit width under the wave in the moving frame, and there Bernoulli's equation with a
//! zero gauge pressure reads `(U^2 + W^2) / 2 + g eta = R`. Both conditions are imposed at the
//! `N + 1` points `X_m = m L / (2 N)`, `m = 0..N`, from crest to trough; with the mean water
//! level (the mean of `eta` over a wavelength, by the trapezoidal rule over the nodes) equal to
//! the still-water depth `d`, the crest-to-trough height `eta_0 - eta_N = H`, the period
//! `k c T = 2 pi` and the current criterion, the `2 N + 6` unknowns (`k`, `c`, `ubar`, `Q`, `R`,
//! the `N + 1` surface heights and the `N` coefficients) have as many equations. They are solved
//! by Newton's method with the analytic Jacobian, in dimensionless form (lengths over `d`,
//! velocities over `sqrt(g d)`), stepping the height up from a small fraction of `H` (each step
//! starts from the linear extrapolation of the two previous solutions) for robustness.
//!
//! # Current criterion
//!
//! In the fixed (lab) frame the mean Eulerian current, the time mean of `u` at a point below the
//! troughs, is `c_E = c - ubar` (Stokes' first definition of the celerity sets it to zero: waves
//! on otherwise still water in an open sea), and the mass-transport velocity, the mean volume
//! flux over the depth, is `c_S = c - Q / d` (Stokes' second definition sets it to zero: a closed
//! wave flume, where the Stokes drift near the surface is returned by a current below, so that
//! `c_E < 0`).
//!
//! # Coordinates and outputs
//!
//! All outputs are dimensional and in the lab frame, with the project's coordinates: `x` along
//! the flume in the direction of propagation, `y` up from the bed (the floor at `y = 0`, the
//! still-water surface at `y = d`). [`StreamFunctionWave::elevation`] is the surface above the
//! still-water level, whose mean over a wavelength is zero.

use super::{positive, wave_number, WaveError};
use crate::math::Real;
use nalgebra::{DMatrix, DVector};
use std::f64::consts::PI;

/// Which mean current the wave carries (dimensional, m/s, positive in the direction of
/// propagation).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum CurrentCriterion {
    /// The mean Eulerian current `c_E` (time mean of `u` at a point below the troughs);
    /// `Eulerian(0.0)` is Stokes' first definition of the celerity (open sea).
    Eulerian(Real),
    /// The mass-transport (depth-averaged mean) velocity `c_S = c - Q / d`; `MassTransport(0.0)`
    /// is Stokes' second definition: no net flux, as in a closed flume, with a return current.
    MassTransport(Real),
}

/// Wave height limit `H_max / d` for a wave of length `L` (m) in depth `d` (m): Fenton's (1990)
/// rational fit to the highest waves computed by Williams (1981), within 0.1 % of them from
/// shallow to deep water. A steady wave above this height does not exist: it breaks.
pub fn max_height_ratio(wavelength: Real, depth: Real) -> Real {
    let l = wavelength / depth;
    (0.141063 * l + 0.0095721 * l * l + 0.0077829 * l * l * l)
        / (1.0 + 0.0788340 * l + 0.0317567 * l * l + 0.0093407 * l * l * l)
}

/// `sinh(a) / cosh(b)` without overflow for large `a` and `b >= 0`.
fn sinh_over_cosh(a: Real, b: Real) -> Real {
    ((a - b).exp() - (-a - b).exp()) / (1.0 + (-2.0 * b).exp())
}

/// `cosh(a) / cosh(b)` without overflow for large `a` and `b >= 0`.
fn cosh_over_cosh(a: Real, b: Real) -> Real {
    ((a - b).exp() + (-a - b).exp()) / (1.0 + (-2.0 * b).exp())
}

/// A steady nonlinear regular wave: the converged Fourier solution and its derived quantities.
///
/// Built by [`StreamFunctionWave::new`]; every field is dimensional (SI units) unless noted.
#[derive(Clone, Debug, PartialEq)]
pub struct StreamFunctionWave {
    /// Still-water (= mean) depth `d`, m.
    pub depth: Real,
    /// Crest-to-trough height `H`, m.
    pub height: Real,
    /// Period `T` seen at a fixed point, s.
    pub period: Real,
    /// Gravity `g`, m/s².
    pub g: Real,
    /// Number of Fourier terms `N`.
    pub order: usize,
    /// Wave number `k = 2 pi / L`, 1/m.
    pub k: Real,
    /// Wavelength `L`, m.
    pub wavelength: Real,
    /// Celerity `c = L / T`, m/s.
    pub celerity: Real,
    /// Mean Eulerian current `c_E = c - ubar`, m/s.
    pub eulerian_current: Real,
    /// Mass-transport velocity `c_S = c - Q / d`, m/s.
    pub mass_transport_velocity: Real,
    /// Volume flux `Q` per unit width under the wave in the moving frame, m²/s.
    pub volume_flux: Real,
    /// Bernoulli constant `R` of the moving frame (with the bed as datum), m²/s².
    pub bernoulli: Real,
    /// `H / H_max` with `H_max` from [`max_height_ratio`] at the computed wavelength.
    pub fraction_of_max_height: Real,
    // Dimensionless solution (lengths / d, velocities / sqrt(g d)).
    kd: Real,
    ubar: Real,
    b: Vec<Real>,
    /// Cosine coefficients of eta / d: eta(theta) = sum_j e[j] cos(j theta), j = 0..N.
    e: Vec<Real>,
}

/// Unknown indices of the Newton system.
const IK: usize = 0;
const IC: usize = 1;
const IU: usize = 2;
const IQ: usize = 3;
const IR: usize = 4;
const IETA: usize = 5;

struct System {
    n: usize,
    h: Real,
    t: Real,
    current: CurrentCriterion,
    // current value, dimensionless
    cur: Real,
    cos: Vec<Real>, // cos(j m pi / N) at [m * (n + 1) + j]
    sin: Vec<Real>,
}

impl System {
    fn size(&self) -> usize {
        2 * self.n + 6
    }

    fn ib(&self, j: usize) -> usize {
        IETA + self.n + j // j = 1..N -> 6 + N .. 5 + 2N
    }

    /// Residual vector and Jacobian at `z`.
    fn eval(&self, z: &DVector<Real>) -> (DVector<Real>, DMatrix<Real>) {
        let n = self.n;
        let size = self.size();
        let mut f = DVector::zeros(size);
        let mut jac = DMatrix::zeros(size, size);
        let k = z[IK];
        let c = z[IC];
        let ubar = z[IU];
        let q = z[IQ];
        let r = z[IR];
        for m in 0..=n {
            let eta = z[IETA + m];
            let (mut psi, mut uu, mut ww) = (-ubar * eta, -ubar, 0.0);
            // derivatives with respect to k and eta_m
            let (mut psi_k, mut psi_e) = (0.0, 0.0);
            let (mut u_k, mut u_e, mut w_k, mut w_e) = (0.0, 0.0, 0.0, 0.0);
            let row_k = m;
            let row_d = n + 1 + m;
            for j in 1..=n {
                let jf = j as Real;
                let bj = z[self.ib(j)];
                let cs = self.cos[m * (n + 1) + j];
                let sn = self.sin[m * (n + 1) + j];
                let a = jf * k * eta;
                let bb = jf * k;
                let s = sinh_over_cosh(a, bb);
                let ch = cosh_over_cosh(a, bb);
                let th = bb.tanh();
                let jk = jf * k;
                // d/dk of S and C
                let s_k = jf * eta * ch - jf * s * th;
                let c_k = jf * eta * s - jf * ch * th;
                psi += bj * s * cs;
                uu += bj * jk * ch * cs;
                ww += bj * jk * s * sn;
                psi_k += bj * s_k * cs;
                psi_e += bj * jk * ch * cs;
                u_k += bj * (jf * ch + jk * c_k) * cs;
                u_e += bj * jk * jk * s * cs;
                w_k += bj * (jf * s + jk * s_k) * sn;
                w_e += bj * jk * jk * ch * sn;
                jac[(row_k, self.ib(j))] = s * cs;
            }
            psi_e -= ubar;
            // kinematic: psi(eta_m) + Q = 0
            f[row_k] = psi + q;
            jac[(row_k, IK)] = psi_k;
            jac[(row_k, IU)] = -eta;
            jac[(row_k, IQ)] = 1.0;
            jac[(row_k, IETA + m)] = psi_e;
            // dynamic: (U^2 + W^2)/2 + eta - R = 0
            f[row_d] = 0.5 * (uu * uu + ww * ww) + eta - r;
            jac[(row_d, IK)] = uu * u_k + ww * w_k;
            jac[(row_d, IU)] = -uu;
            jac[(row_d, IR)] = -1.0;
            jac[(row_d, IETA + m)] = uu * u_e + ww * w_e + 1.0;
            for j in 1..=n {
                let jf = j as Real;
                let cs = self.cos[m * (n + 1) + j];
                let sn = self.sin[m * (n + 1) + j];
                let a = jf * k * eta;
                let bb = jf * k;
                let jk = jf * k;
                let du = jk * cosh_over_cosh(a, bb) * cs;
                let dw = jk * sinh_over_cosh(a, bb) * sn;
                jac[(row_d, self.ib(j))] = uu * du + ww * dw;
            }
        }
        // Mean level: trapezoidal mean of eta over the half wave = 1.
        let row = 2 * n + 2;
        let nf = n as Real;
        let mut mean = 0.0;
        for m in 0..=n {
            let w = if m == 0 || m == n { 0.5 } else { 1.0 } / nf;
            mean += w * z[IETA + m];
            jac[(row, IETA + m)] = w;
        }
        f[row] = mean - 1.0;
        // Height.
        let row = 2 * n + 3;
        f[row] = z[IETA] - z[IETA + n] - self.h;
        jac[(row, IETA)] = 1.0;
        jac[(row, IETA + n)] = -1.0;
        // Period: k c T = 2 pi.
        let row = 2 * n + 4;
        f[row] = k * c * self.t - 2.0 * PI;
        jac[(row, IK)] = c * self.t;
        jac[(row, IC)] = k * self.t;
        // Current.
        let row = 2 * n + 5;
        match self.current {
            CurrentCriterion::Eulerian(_) => {
                f[row] = c - ubar - self.cur;
                jac[(row, IC)] = 1.0;
                jac[(row, IU)] = -1.0;
            }
            CurrentCriterion::MassTransport(_) => {
                f[row] = c - q - self.cur;
                jac[(row, IC)] = 1.0;
                jac[(row, IQ)] = -1.0;
            }
        }
        (f, jac)
    }

    /// Newton's method from `z`; the converged vector or why it failed.
    fn solve(&self, mut z: DVector<Real>) -> Result<DVector<Real>, String> {
        for _ in 0..60 {
            let (f, jac) = self.eval(&z);
            if f.iter().any(|v| !v.is_finite()) {
                return Err("the residual became non-finite".into());
            }
            let dz = jac
                .lu()
                .solve(&(-f))
                .ok_or_else(|| "singular Jacobian".to_string())?;
            // Damp steps that would flip the sign of k or of the depth of a node.
            let mut lambda: Real = 1.0;
            if z[IK] + dz[IK] <= 0.0 {
                lambda = lambda.min(0.5 * z[IK] / dz[IK].abs());
            }
            for m in 0..=self.n {
                if z[IETA + m] + dz[IETA + m] <= 0.0 {
                    lambda = lambda.min(0.5 * z[IETA + m] / dz[IETA + m].abs());
                }
            }
            z += lambda * &dz;
            if z.iter().any(|v| !v.is_finite()) {
                return Err("the iterate became non-finite".into());
            }
            let step = dz.amax();
            if lambda == 1.0 && step < 1e-13 {
                let (f, _) = self.eval(&z);
                if f.amax() < 1e-10 {
                    return Ok(z);
                }
            }
        }
        let (f, _) = self.eval(&z);
        if f.amax() < 1e-10 {
            Ok(z)
        } else {
            Err(format!(
                "Newton's method did not converge (largest residual {:.3e})",
                f.amax()
            ))
        }
    }
}

impl StreamFunctionWave {
    /// Solves for the steady wave of height `height` (m) and period `period` (s) in still-water
    /// depth `depth` (m) under gravity `g` (m/s²), with the given mean current and `order` Fourier
    /// terms (`N`; 16-32 for engineering accuracy, more for waves near breaking).
    ///
    /// # Errors
    ///
    /// - an input that is not finite and positive, or a current that is not finite;
    /// - `order` outside `2..=64`;
    /// - a wave higher than the breaking limit [`max_height_ratio`] (checked at the wavelength of
    ///   each height step, and beforehand against the absolute limit `H / d <= 0.8333`);
    /// - Newton's method failing to converge at some height step (very near breaking).
    pub fn new(
        depth: Real,
        height: Real,
        period: Real,
        g: Real,
        current: CurrentCriterion,
        order: usize,
    ) -> Result<Self, WaveError> {
        positive("depth", depth)?;
        positive("wave height", height)?;
        positive("period", period)?;
        positive("gravity", g)?;
        let cur = match current {
            CurrentCriterion::Eulerian(v) | CurrentCriterion::MassTransport(v) => v,
        };
        if !cur.is_finite() {
            return Err(WaveError(format!("current must be finite, got {cur}")));
        }
        if !(2..=64).contains(&order) {
            return Err(WaveError(format!(
                "order must be between 2 and 64, got {order}"
            )));
        }
        let h = height / depth;
        if h > 0.8333 {
            return Err(WaveError(format!(
                "H / d = {h:.4} exceeds the highest steady wave in any depth (0.833): it breaks"
            )));
        }
        let vel = (g * depth).sqrt();
        let tnd = period * (g / depth).sqrt();
        let cur_nd = cur / vel;
        let n = order;
        let (cos, sin) = trig_table(n);
        // Linear theory for the first guess, with the Doppler shift of the current ignored.
        let k0 = wave_number(tnd, 1.0, 1.0)?;
        let l0 = 2.0 * PI / k0;
        let ratio0 = h / max_height_ratio(l0, 1.0);
        let steps = ((ratio0 / 0.1).ceil() as usize).clamp(1, 20);

        let mut sys = System {
            n,
            h: 0.0,
            t: tnd,
            current,
            cur: cur_nd,
            cos,
            sin,
        };
        let size = sys.size();
        let guess = |hh: Real| {
            let mut z = DVector::zeros(size);
            let c = 2.0 * PI / (k0 * tnd);
            let ub = c - cur_nd;
            z[IK] = k0;
            z[IC] = c;
            z[IU] = ub;
            z[IQ] = ub;
            z[IR] = 0.5 * ub * ub + 1.0;
            for m in 0..=n {
                z[IETA + m] = 1.0 + 0.5 * hh * (m as Real * PI / n as Real).cos();
            }
            z[IETA + n + 1] = 0.5 * hh * ub / k0.tanh();
            z
        };
        // Height stepping: (height, solution) of the last two converged steps; a step that fails
        // is halved (up to six times) before giving up.
        let mut prev: Option<(Real, DVector<Real>)> = None;
        let mut last: Option<(Real, DVector<Real>)> = None;
        let mut fraction = 0.0;
        let mut dh = h / steps as Real;
        let mut halvings = 0;
        loop {
            let h_last = last.as_ref().map_or(0.0, |l| l.0);
            if h_last >= h {
                break;
            }
            let hh = if h - h_last <= 1.000001 * dh {
                h
            } else {
                h_last + dh
            };
            sys.h = hh;
            let start = match (&prev, &last) {
                (Some((hp, p)), Some((hl, l))) => l + (l - p) * ((hh - hl) / (hl - hp)),
                (None, Some((hl, l))) => {
                    // scale the wave part of the last solution up to the new height
                    let mut z = l.clone();
                    let s = hh / hl;
                    for m in 0..=n {
                        z[IETA + m] = 1.0 + s * (l[IETA + m] - 1.0);
                    }
                    for j in 1..=n {
                        z[IETA + n + j] = s * l[IETA + n + j];
                    }
                    z
                }
                _ => guess(hh),
            };
            let z = match sys.solve(start) {
                Ok(z) => z,
                Err(e) => {
                    if halvings < 6 {
                        halvings += 1;
                        dh *= 0.5;
                        continue;
                    }
                    return Err(WaveError(format!(
                        "stream function, H / d = {hh:.4}: {e}, even in height steps of \
                         {dh:.2e}; the last converged height, H / d = {h_last:.4}, was {:.0} % \
                         of the breaking limit: the wave is at or beyond breaking, or needs \
                         more terms",
                        100.0 * fraction
                    )));
                }
            };
            let l = 2.0 * PI / z[IK];
            fraction = hh / max_height_ratio(l, 1.0);
            if fraction > 1.0 {
                return Err(WaveError(format!(
                    "H / d = {hh:.4} is {:.0} % of the breaking limit H_max / d = {:.4} at L / d = \
                     {l:.3}: the wave breaks",
                    100.0 * fraction,
                    max_height_ratio(l, 1.0)
                )));
            }
            if (0..=n).any(|m| z[IETA + m] <= 0.0) {
                return Err(WaveError(format!(
                    "H / d = {hh:.4}: the trough reaches the bed"
                )));
            }
            prev = last.take();
            last = Some((hh, z));
        }
        let (_, z) = last.expect("at least one height step");
        // Cosine coefficients of the surface from the nodes (exact interpolation).
        let nf = n as Real;
        let mut e = vec![0.0; n + 1];
        for (j, ej) in e.iter_mut().enumerate() {
            let mut s = 0.0;
            for m in 0..=n {
                let w = if m == 0 || m == n { 0.5 } else { 1.0 };
                s += w * z[IETA + m] * sys.cos[m * (n + 1) + j];
            }
            let w = if j == 0 || j == n { 0.5 } else { 1.0 };
            *ej = 2.0 / nf * s * w;
        }
        let k = z[IK] / depth;
        let c = z[IC] * vel;
        Ok(StreamFunctionWave {
            depth,
            height,
            period,
            g,
            order: n,
            k,
            wavelength: 2.0 * PI / k,
            celerity: c,
            eulerian_current: (z[IC] - z[IU]) * vel,
            mass_transport_velocity: (z[IC] - z[IQ]) * vel,
            volume_flux: z[IQ] * vel * depth,
            bernoulli: z[IR] * g * depth,
            fraction_of_max_height: fraction,
            kd: z[IK],
            ubar: z[IU],
            b: (1..=n).map(|j| z[IETA + n + j]).collect(),
            e,
        })
    }

    fn phase(&self, x: Real, t: Real) -> Real {
        self.k * (x - self.celerity * t)
    }

    /// Height of the free surface above the bed at `x` (m) and time `t` (s), m.
    pub fn surface_height(&self, x: Real, t: Real) -> Real {
        let th = self.phase(x, t);
        let s: Real = self
            .e
            .iter()
            .enumerate()
            .map(|(j, ej)| ej * (j as Real * th).cos())
            .sum();
        s * self.depth
    }

    /// Free-surface elevation above the still-water level at `x` (m) and time `t` (s), m: a
    /// function of `x - c t` alone, with zero mean over a wavelength and the crest at
    /// `x - c t = 0`.
    pub fn elevation(&self, x: Real, t: Real) -> Real {
        self.surface_height(x, t) - self.depth
    }

    /// Crest elevation above the still-water level, m.
    pub fn crest_elevation(&self) -> Real {
        self.elevation(0.0, 0.0)
    }

    /// Trough elevation above the still-water level (negative), m.
    pub fn trough_elevation(&self) -> Real {
        self.elevation(0.5 * self.wavelength, 0.0)
    }

    /// Velocity in the moving frame, dimensionless, at dimensionless height `yn` and phase `th`.
    fn moving_velocity(&self, th: Real, yn: Real) -> (Real, Real) {
        let (mut u, mut w) = (-self.ubar, 0.0);
        for (i, bj) in self.b.iter().enumerate() {
            let j = (i + 1) as Real;
            let jk = j * self.kd;
            u += bj * jk * cosh_over_cosh(jk * yn, jk) * (j * th).cos();
            w += bj * jk * sinh_over_cosh(jk * yn, jk) * (j * th).sin();
        }
        (u, w)
    }

    /// Fluid velocity `(u, w)` (m/s) in the lab frame at `x` (m), height `y` above the bed (m)
    /// and time `t` (s). Meaningful for `0 <= y <` [`StreamFunctionWave::surface_height`]; above
    /// the surface it is the analytic continuation of the series.
    pub fn velocity(&self, x: Real, y: Real, t: Real) -> (Real, Real) {
        let vel = (self.g * self.depth).sqrt();
        let (u, w) = self.moving_velocity(self.phase(x, t), y / self.depth);
        (self.celerity + u * vel, w * vel)
    }

    /// Total gauge pressure (Pa) at `x` (m), height `y` above the bed (m) and time `t` (s) in
    /// water of density `rho` (kg/m³): Bernoulli's equation of the steady flow in the moving
    /// frame, `p = rho (R - g y - (U^2 + W^2) / 2)`, which is zero on the free surface (to the
    /// accuracy of the solution) and includes the hydrostatic part. Zero above the surface.
    pub fn pressure(&self, x: Real, y: Real, t: Real, rho: Real) -> Real {
        if y >= self.surface_height(x, t) {
            return 0.0;
        }
        let vel = (self.g * self.depth).sqrt();
        let (u, w) = self.moving_velocity(self.phase(x, t), y / self.depth);
        rho * (self.bernoulli - self.g * y - 0.5 * vel * vel * (u * u + w * w))
    }

    /// Dynamic pressure (Pa) after the paper's Eq. 28, `p_dyn = p_tot - rho g (eta - z)`: the
    /// total pressure less the hydrostatic pressure under the instantaneous local surface. Here
    /// `eta` and `z` are heights above the bed (`eta` from
    /// [`StreamFunctionWave::surface_height`], `z = y`); `eta - z`, the depth below the local
    /// surface, is the same if both are measured from the still-water level. Zero above the
    /// surface.
    pub fn dynamic_pressure(&self, x: Real, y: Real, t: Real, rho: Real) -> Real {
        let eta = self.surface_height(x, t);
        if y >= eta {
            return 0.0;
        }
        self.pressure(x, y, t, rho) - rho * self.g * (eta - y)
    }

    /// Pressure in excess of the still-water hydrostatic pressure (Pa), `p_tot - rho g (d - y)`
    /// below the surface (the "wave pressure" of linear theory, `rho g a cosh(k y) / cosh(k d)
    /// cos(k x - omega t)` for small waves), and `p_tot` (zero) above it.
    pub fn excess_pressure(&self, x: Real, y: Real, t: Real, rho: Real) -> Real {
        if y >= self.surface_height(x, t) {
            return 0.0;
        }
        self.pressure(x, y, t, rho) - rho * self.g * (self.depth - y).max(0.0)
    }

    /// The Fourier coefficients `B_j` (dimensionless, by `sqrt(g d) d`), `j = 1..N`.
    pub fn coefficients(&self) -> &[Real] {
        &self.b
    }
}

/// `cos(j m pi / n)` and `sin(j m pi / n)` for `m, j` in `0..=n`, row `m`, column `j`.
fn trig_table(n: usize) -> (Vec<Real>, Vec<Real>) {
    let mut cos = vec![0.0; (n + 1) * (n + 1)];
    let mut sin = vec![0.0; (n + 1) * (n + 1)];
    for m in 0..=n {
        for j in 0..=n {
            let a = (j * m) as Real * PI / n as Real;
            cos[m * (n + 1) + j] = a.cos();
            sin[m * (n + 1) + j] = a.sin();
        }
    }
    (cos, sin)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn helpers_match_hyperbolic_functions() {
        for (a, b) in [(0.3, 0.5), (1.2, 1.0), (0.0, 2.0)] {
            let s: Real = sinh_over_cosh(a, b);
            let c: Real = cosh_over_cosh(a, b);
            assert!((s - a.sinh() / b.cosh()).abs() < 1e-14);
            assert!((c - a.cosh() / b.cosh()).abs() < 1e-14);
        }
        // no overflow far beyond exp's range
        assert!(sinh_over_cosh(900.0, 1000.0).is_finite());
    }

    #[test]
    fn jacobian_matches_finite_differences() {
        let n = 6;
        let (cos, sin) = trig_table(n);
        for current in [
            CurrentCriterion::Eulerian(0.0),
            CurrentCriterion::MassTransport(0.0),
        ] {
            let sys = System {
                n,
                h: 0.3,
                t: 8.0,
                current,
                cur: 0.0,
                cos: cos.clone(),
                sin: sin.clone(),
            };
            let size = sys.size();
            let z = DVector::from_fn(size, |i, _| 0.7 + 0.05 * ((i * 7) % 11) as Real);
            let (_, jac) = sys.eval(&z);
            for col in 0..size {
                let mut zp = z.clone();
                let mut zm = z.clone();
                let hstep = 1e-6;
                zp[col] += hstep;
                zm[col] -= hstep;
                let fd = (sys.eval(&zp).0 - sys.eval(&zm).0) / (2.0 * hstep);
                for row in 0..size {
                    assert!(
                        (fd[row] - jac[(row, col)]).abs() < 1e-6 * (1.0 + fd[row].abs()),
                        "J[{row},{col}] = {} vs {}",
                        jac[(row, col)],
                        fd[row]
                    );
                }
            }
        }
    }
}
