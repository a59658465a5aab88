//! Turbulence closure of Eq. 5: the standard k-epsilon model of Launder & Spalding (1974) in an
//! SPH form after Shao (2006) and Violeau & Issa (2007), one stage of the step.
//!
//! # Equations
//!
//! For each fluid particle,
//!
//! ```text
//! Dk/Dt   = div((nu + nu_T / sigma_k)   grad k)   + P_k - eps
//! Deps/Dt = div((nu + nu_T / sigma_eps) grad eps) + (eps / k) (C1 P_k - C2 eps)
//! nu_T    = C_mu k^2 / eps,      P_k = nu_T 2 S_ij S_ij,      S = (grad v + grad v^T) / 2
//! ```
//!
//! with `C_mu = 0.09`, `C1 = 1.44`, `C2 = 1.92`, `sigma_k = 1.0`, `sigma_eps = 1.3`.
//!
//! - **Velocity gradient**: the corrected SPH gradient (Eq. 3) of `v^n`, the dummies carrying their
//!   wall-condition velocities (Eq. 10-11), so a no-slip wall shears the first layer. The
//!   correction makes it exact for a linear field in a full support (`tests/turbulence.rs`).
//! - **Diffusion**: the Morris Laplacian (Eq. 4) with the diffusivity of a pair the mean of the two
//!   particles', `nu + (nu_T,i + nu_T,j) / (2 sigma)`; a dummy neighbour takes the fluid
//!   particle's own `nu_T`, as in the predictor.
//! - **Time integration**: one explicit-in-coefficients, point-implicit step from `k^n`,
//!   `eps^n`. The Laplacian is written `sum_j a_ij (f_j - f_i)` with `a_ij >= 0`; the gains
//!   (`sum_j a_ij f_j`, production) are explicit and the losses (`f_i sum_j a_ij`, the sinks
//!   `eps` and `C2 eps^2 / k`) implicit:
//!   `k^{n+1} = (k + dt (sum_j a_ij k_j + P_k)) / (1 + dt (sum_j a_ij + eps / k))`, and the same
//!   for `eps` with gain `C1 (eps / k) P_k` and loss rate `C2 eps / k`. Every term of the
//!   numerator and denominator is non-negative, so `k` and `eps` stay positive for any `dt`
//!   without clipping, and the diffusion needs no stability bound of its own.
//! - **Floors**: [`K_FLOOR`] and [`EPS_FLOOR`] only keep underflow away from the ratios
//!   `eps / k` and `k^2 / eps`; the update never produces a non-positive value to clip.
//! - **Limiters of `nu_T`**: Durbin's (1996) realizability bound on the time scale,
//!   `T = min(k / eps, alpha / (sqrt(6) C_mu |S|))`, `alpha` = [`DURBIN_ALPHA`], `|S| =
//!   sqrt(S_ij S_ij)`, so `nu_T = min(C_mu k^2 / eps, alpha k / (sqrt(6) |S|))`. The standard
//!   model over-produces `k` wherever the strain is large and irrotational, at a stagnation point:
//!   the dam break's impact on the far wall and a plunging jet, or the nearly potential flow
//!   under non-breaking waves, which would otherwise gather eddy viscosity that damps them
//!   (Larsen & Fuhrman 2018). The bound does nothing in a shear layer in equilibrium (`P_k =
//!   eps` gives `(k / eps) |S| = 1 / sqrt(2 C_mu) = 2.36`, below the limit's
//!   `alpha / (sqrt(6) C_mu) = 2.72`). Second,
//!   `nu_T <= NU_T_STABILITY h^2 / dt` ([`NU_T_STABILITY`]): the predictor is explicit in the
//!   viscous term, stable for `dt nu_E <= 0.125 h^2`; the bound keeps it there whatever `k` and
//!   `eps` do (it acts only in under-resolved spray, not in any flow the model describes).
//!
//! # Walls
//!
//! The dummies carry `k` and `eps` by the mDBC mirror: each active dummy takes the Shepard
//! average of the fluid values around its mirror point, so the Laplacian sees a field symmetric
//! about the wall, a zero normal gradient (the zero-flux condition for `k` of wall functions).
//! Fluid particles of the first layer at a no-slip wall (normal distance `y` to it below `dx`;
//! at rest the first layer sits at `dx / 2`) follow the log law of the wall (Launder &
//! Spalding 1974): with `u_k = C_mu^{1/4} k^{1/2}`,
//!
//! ```text
//! P_k = tau_w u_k / (kappa y),     eps = u_k^3 / (kappa y) = C_mu^{3/4} k^{3/2} / (kappa y),
//! ```
//!
//! `kappa` = [`KAPPA`], `tau_w = (nu + nu_T) sqrt(2 S_ij S_ij)` the wall shear stress of the
//! particle's own shear rate, the stress the no-slip dummies exert on it through the predictor;
//! `y` is bounded below by `dx / 4`. This is the standard wall function: at dx = 10-20 mm and the
//! speeds of a wave flume or a dam break (0.1-3 m/s) the first layer lies at `y+ = u_tau y /
//! nu` of order 100-1000, in the log layer, where a low-Reynolds-number treatment would need
//! spacings a hundred times finer. The resolved SPH gradient over the first half spacing is the
//! mean velocity over `dx / 2`, several times the log-law gradient there, so it is used only
//! for the wall stress and not for `P_k`. Free-slip walls have no shear stress and get the
//! zero-gradient condition alone.
//!
//! # Free surface
//!
//! Zero gradient for both: the Laplacian of a truncated support has no flux through the missing
//! side. No surface damping of `eps` or `k` is applied; at these resolutions the surface layer
//! is one particle thick and its production comes from the resolved strain like anywhere else.
//!
//! # State
//!
//! `k`, `eps` and the last step's `nu_T` live in [`crate::particles::Particles`] (`k`, `eps`,
//! `nu_t`, one per fluid particle, empty in laminar runs), so they move with the particles
//! wherever the particles move: reordering, removal of escaped fluid, checkpoints, and the
//! rollback of a failed step (the step makes its new `k`, `eps` and `nu_T` beside the old ones
//! and commits them with the rest of the new state).

use crate::math::{Matrix, Real, Vector};
use crate::mdbc::Boundary;
use crate::neighbours::Pairs;
use crate::operators;
use crate::predictor::EddyViscosity;
use crate::WallCondition;
use rayon::prelude::*;

/// `C_mu` of the standard model.
pub const C_MU: Real = 0.09;
/// `C1` (`C_eps1`) of the standard model.
pub const C1: Real = 1.44;
/// `C2` (`C_eps2`) of the standard model.
pub const C2: Real = 1.92;
/// Turbulent Prandtl number of `k`.
pub const SIGMA_K: Real = 1.0;
/// Turbulent Prandtl number of `eps`.
pub const SIGMA_EPS: Real = 1.3;
/// Von Karman constant of the log law at the wall.
pub const KAPPA: Real = 0.41;
/// Constant `E` of the smooth-wall log law `u / u_tau = ln(E y+) / kappa` (`B = ln(E) / kappa =
/// 5.57`; Launder & Spalding 1974).
pub const LOG_LAW_E: Real = 9.793;
/// `y+` where the viscous sublayer `u+ = y+` gives way to the log law (their crossing for
/// `kappa` = 0.41 and `E` = 9.793).
pub const SUBLAYER_Y_PLUS: Real = 11.06;
/// Smallest `k` in m^2/s^2: keeps `eps / k` finite (the update never makes `k` non-positive).
pub const K_FLOOR: Real = 1e-14;
/// Smallest `eps` in m^2/s^3: keeps `k^2 / eps` finite.
pub const EPS_FLOOR: Real = 1e-16;
/// `alpha` of Durbin's (1996) realizability limit on the turbulent time scale.
pub const DURBIN_ALPHA: Real = 0.6;
/// Bound of `nu_T dt / h^2`: below the explicit predictor's viscous limit of 0.125.
pub const NU_T_STABILITY: Real = 0.1;

/// `S_ij S_ij` of a velocity gradient `G` (`G_ab = d v_a / d x_b`), `S = (G + G^T) / 2`.
#[inline]
pub fn strain_rate_squared(g: &Matrix) -> Real {
    let s = (g + g.transpose()) * 0.5;
    s.iter().map(|x| x * x).sum()
}

/// Eddy viscosity `C_mu k^2 / eps` bounded by Durbin's realizability limit
/// `alpha k / (sqrt(6) |S|)` (`ss` = `S_ij S_ij`) and by `nu_max`, in m^2/s.
#[inline]
pub fn eddy_viscosity(k: Real, eps: Real, ss: Real, nu_max: Real) -> Real {
    let k = k.max(K_FLOOR);
    let eps = eps.max(EPS_FLOOR);
    let mut nu_t = C_MU * k * k / eps;
    let s = ss.max(0.0).sqrt();
    if s > 0.0 {
        nu_t = nu_t.min(DURBIN_ALPHA * k / (6.0_f64.sqrt() * s));
    }
    nu_t.min(nu_max)
}

/// Production of `k`, `P_k = nu_T 2 S_ij S_ij`, in m^2/s^3.
#[inline]
pub fn production(nu_t: Real, ss: Real) -> Real {
    2.0 * nu_t * ss
}

/// `S_ij S_ij` of each fluid particle from the corrected gradient of `v` (fluid velocities
/// followed by the dummies' wall-condition velocities).
pub fn strain_rates(pairs: &Pairs, correction: &[Matrix], v: &[Vector], volume: Real) -> Vec<Real> {
    crate::pool::par_range(pairs.len())
        .map(|i| {
            let g = operators::gradient_vector(pairs, i, &correction[i], volume, v, &v[i]);
            strain_rate_squared(&g)
        })
        .collect()
}

/// A field of eddy viscosities, one per fluid particle, as the predictor reads it.
#[derive(Clone, Debug, Default)]
pub struct EddyField(pub Vec<Real>);

impl EddyViscosity for EddyField {
    fn nu_t(&self, i: usize) -> Real {
        self.0[i]
    }
}

/// What the k-epsilon stage reads.
pub struct Inputs<'a> {
    /// Pairs of the fluid particles (fluid and active dummies).
    pub pairs: &'a Pairs<'a>,
    /// Pairs of the mirror points (dummy `k` is query point `k`).
    pub mirror_pairs: &'a Pairs<'a>,
    /// Kernel-gradient correction matrices of the fluid particles.
    pub correction: &'a [Matrix],
    /// Velocities `v^n`: fluid, then the dummies' wall-condition velocities.
    pub velocity: &'a [Vector],
    /// Positions of all particles.
    pub position: &'a [Vector],
    /// The wall data.
    pub boundary: &'a Boundary,
    /// Number of fluid particles.
    pub n_fluid: usize,
    /// Laminar kinematic viscosity in m^2/s.
    pub nu: Real,
    /// Particle volume `dx^2`.
    pub volume: Real,
    /// `eta^2` of the Morris Laplacian.
    pub eta2: Real,
    /// Particle spacing in m.
    pub dx: Real,
    /// Smoothing length in m.
    pub h: Real,
    /// Time step in s.
    pub dt: Real,
}

/// Result of the stage.
#[derive(Clone, Debug, Default)]
pub struct Update {
    /// Eddy viscosity from `k^n`, `eps^n` and `v^n`, for the predictor of this step, m^2/s.
    pub nu_t: Vec<Real>,
    /// `k^{n+1}` in m^2/s^2.
    pub k: Vec<Real>,
    /// `eps^{n+1}` in m^2/s^3.
    pub eps: Vec<Real>,
}

/// Shepard average of a fluid field at the mirror point of each dummy (the dummies' value,
/// a zero normal gradient across the wall); `fallback` where no fluid is near.
fn mirror_values(mirror_pairs: &Pairs, n_fluid: usize, f: &[Real], fallback: Real) -> Vec<Real> {
    crate::pool::par_range(mirror_pairs.len())
        .map(|d| {
            let (mut num, mut den) = (0.0, 0.0);
            for p in mirror_pairs.range(d) {
                let j = mirror_pairs.j[p] as usize;
                if j < n_fluid {
                    num += f[j] * mirror_pairs.w[p];
                    den += mirror_pairs.w[p];
                }
            }
            if den > 0.0 {
                num / den
            } else {
                fallback
            }
        })
        .collect()
}

/// One k-epsilon step: `nu_T^n` for the predictor and `k^{n+1}`, `eps^{n+1}` (see the module
/// documentation). `k` and `eps` are the fluid particles' `k^n`, `eps^n`.
pub fn advance(inp: &Inputs, k: &[Real], eps: &[Real]) -> Update {
    let nf = inp.n_fluid;
    let pairs = inp.pairs;
    let nu_max = NU_T_STABILITY * inp.h * inp.h / inp.dt;
    let ss = strain_rates(pairs, inp.correction, inp.velocity, inp.volume);
    let nu_t: Vec<Real> = crate::pool::par_range(nf)
        .map(|i| eddy_viscosity(k[i], eps[i], ss[i], nu_max))
        .collect();
    // Fields with the dummies' mirror values appended.
    let mut kk = k.to_vec();
    kk.extend(mirror_values(inp.mirror_pairs, nf, k, K_FLOOR));
    let mut ee = eps.to_vec();
    ee.extend(mirror_values(inp.mirror_pairs, nf, eps, EPS_FLOOR));
    let b = inp.boundary;
    let dt = inp.dt;
    let out: Vec<(Real, Real)> = crate::pool::par_range(nf)
        .map(|i| {
            let (ki, ei) = (k[i].max(K_FLOOR), eps[i].max(EPS_FLOOR));
            // Diffusion gains and loss rates, nearest wall.
            let (mut gain_k, mut rate_k, mut gain_e, mut rate_e) = (0.0, 0.0, 0.0, 0.0);
            let mut wall: Option<(Real, usize)> = None;
            for p in pairs.range(i) {
                let j = pairs.j[p] as usize;
                let nu_tj = if j < nf {
                    nu_t[j]
                } else {
                    let d = j - nf;
                    let y = b.normal_distance(d, inp.position[i]);
                    if wall.map_or(true, |(s, _)| y < s) {
                        wall = Some((y, d));
                    }
                    nu_t[i]
                };
                let r2 = pairs.r(i, p) * pairs.r(i, p);
                let c = (-2.0 * inp.volume * pairs.rij(i, p).dot(&pairs.gw(i, p))
                    / (r2 + inp.eta2))
                    .max(0.0);
                let mean = 0.5 * (nu_t[i] + nu_tj);
                let ak = c * (inp.nu + mean / SIGMA_K);
                let ae = c * (inp.nu + mean / SIGMA_EPS);
                gain_k += ak * kk[j];
                rate_k += ak;
                gain_e += ae * ee[j];
                rate_e += ae;
            }
            let no_slip_wall = wall.filter(|&(y, d)| {
                y < inp.dx && b.walls[b.wall_of[d]].condition == WallCondition::NoSlip
            });
            let pk = match no_slip_wall {
                Some((y, _)) => {
                    let y = y.max(0.25 * inp.dx);
                    let u_k = C_MU.sqrt().sqrt() * ki.sqrt();
                    let tau_w = (inp.nu + nu_t[i]) * (2.0 * ss[i]).sqrt();
                    tau_w * u_k / (KAPPA * y)
                }
                None => production(nu_t[i], ss[i]),
            };
            let k_new = (ki + dt * (gain_k + pk)) / (1.0 + dt * (rate_k + ei / ki));
            let k_new = k_new.max(K_FLOOR);
            let e_new = match no_slip_wall {
                Some((y, _)) => {
                    let y = y.max(0.25 * inp.dx);
                    C_MU.powf(0.75) * k_new.powf(1.5) / (KAPPA * y)
                }
                None => {
                    (ei + dt * (gain_e + C1 * ei / ki * pk)) / (1.0 + dt * (rate_e + C2 * ei / ki))
                }
            };
            (k_new, e_new.max(EPS_FLOOR))
        })
        .collect();
    let (k, eps) = out.into_iter().unzip();
    Update { nu_t, k, eps }
}

/// Friction velocity `u_tau` (m/s) of a flow that moves at `u` (m/s, >= 0) parallel to a smooth
/// wall at distance `y` (m, > 0), kinematic viscosity `nu`: the log law
/// `u = u_tau / kappa ln(E y u_tau / nu)` where the flow's Reynolds number `u y / nu` exceeds
/// the sublayer's `y+^2` at [`SUBLAYER_Y_PLUS`] (122.3), the viscous sublayer `u_tau^2 = nu u / y`
/// below it. The wall shear stress is `rho u_tau^2`.
pub fn friction_velocity(u: Real, y: Real, nu: Real) -> Real {
    if !(u > 0.0) {
        return 0.0;
    }
    if u * y / nu <= SUBLAYER_Y_PLUS * SUBLAYER_Y_PLUS {
        return (nu * u / y).sqrt();
    }
    // Fixed point: the map's slope at the root is 1 / ln(E y+), under 0.22 in the log layer,
    // so 40 iterations from the sublayer's value (which lies below the root) leave round-off.
    let mut tau = (nu * u / y).sqrt();
    for _ in 0..40 {
        tau = KAPPA * u / (LOG_LAW_E * y * tau / nu).ln();
    }
    tau
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn strain_of_simple_shear_is_half_gamma_squared() {
        let g = Matrix::new(0.0, 3.0, 0.0, 0.0);
        assert!((strain_rate_squared(&g) - 4.5).abs() < 1e-14);
        // Solid rotation has no strain.
        let w = Matrix::new(0.0, -1.0, 1.0, 0.0);
        assert_eq!(strain_rate_squared(&w), 0.0);
    }

    #[test]
    fn eddy_viscosity_limits() {
        // Unlimited: C_mu k^2 / eps.
        let nu = eddy_viscosity(1e-2, 1e-2, 0.0, 1.0);
        assert!((nu - 9e-4).abs() < 1e-15);
        // Durbin: large strain caps it at alpha k / (sqrt 6 |S|).
        let nu = eddy_viscosity(1e-2, 1e-6, 100.0, 1.0);
        assert!((nu - 0.6 * 1e-2 / (6.0_f64.sqrt() * 10.0)).abs() < 1e-15);
        // Stability bound.
        assert_eq!(eddy_viscosity(1.0, 1e-9, 0.0, 1e-3), 1e-3);
        // Floors keep it finite.
        assert!(eddy_viscosity(0.0, 0.0, 0.0, Real::INFINITY).is_finite());
    }
}
