//! Solver parameters: one struct, documented defaults, validated on construction.

use crate::math::{vector, Real, Vector};
use serde::{Deserialize, Serialize};

/// How the time step is chosen.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum TimeStepping {
    /// A fixed step in seconds (the paper: 5e-5 s for the dam break, 1e-4 s for waves).
    Fixed(Real),
    /// `dt = min(cfl dx / v_max, 0.125 h^2 / nu, 0.25 sqrt(h / |a|_max), dt_max)`.
    Adaptive {
        /// Courant number on the particle spacing (paper: 0.1).
        cfl: Real,
        /// Upper bound in seconds. `None` derives it from the initial water column:
        /// `cfl dx / sqrt(2 g H)`, `H` the fluid's initial height, because at rest the Courant
        /// limit says nothing and still water needs a bound of its own.
        dt_max: Option<Real>,
    },
}

/// Preconditioner of the native BiCGStab pressure solver.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum PpePreconditioner {
    /// Inverse diagonal.
    Jacobi,
    /// Incomplete LU on the matrix pattern.
    Ilu0,
    /// Smoothed-aggregation algebraic multigrid (one V-cycle): iterations nearly independent of
    /// the particle count, every stage parallel.
    Amg,
}

/// Turbulence closure of Eq. 5's eddy viscosity `nu_T`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum Turbulence {
    /// No eddy viscosity (`nu_T = 0`, or a host's model set by `Solver::set_eddy_viscosity`).
    #[default]
    Laminar,
    /// The standard k-epsilon model of Launder & Spalding (1974) in SPH form, with log-law wall
    /// functions ([`crate::turbulence`]).
    KEpsilon,
}

/// The pressure gradient of the corrector, `v^{n+1} = v* - (dt / rho) grad p` (Eq. 7).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum PressureGradient {
    /// The paper's Eq. 3: `L_i sum_j V (p_j - p_i) grad W_ij`, first-order consistent (exact for
    /// a linear pressure on any particle distribution) but not antisymmetric: it exerts no force
    /// between two particles of equal pressure and does not conserve momentum or energy.
    #[default]
    Corrected,
    /// The symmetric form `sum_j V (p_i + p_j) grad W_ij` (the gradient of SPH's conservative
    /// momentum equation for equal masses and densities): pairwise antisymmetric, so it conserves
    /// momentum and pushes particles apart where the pressure is positive, but not consistent
    /// (its error is `p_i` times the kernel gradient's sum, which vanishes only on a regular
    /// distribution with a full support).
    Symmetric,
}

/// Every tunable of the solver, with SI units.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Parameters {
    /// Particle spacing `dx` in m. Default 0.01.
    pub dx: Real,
    /// Smoothing length over particle spacing, `h / dx`. Default 1.3: a Wendland C2 support of
    /// 2.6 dx holds about 21 neighbours in 2D, enough for a well-conditioned kernel correction,
    /// while larger values (1.6 was tried) smear the free surface and destabilise still water.
    pub h_over_dx: Real,
    /// Layers of dummy particles behind each wall. Default `ceil(2 h / dx)` = 3.
    pub n_layers: Option<usize>,
    /// Reference density in kg/m^3. Default 1000.
    pub rho: Real,
    /// Kinematic viscosity in m^2/s. Default 1e-6 (water at 20 C).
    pub nu: Real,
    /// Gravitational acceleration in m/s^2. Default (0, -9.81).
    pub gravity: Vector,
    /// Time stepping. Default adaptive, CFL 0.1.
    pub time_stepping: TimeStepping,
    /// Free-surface threshold on the divergence of position (2 inside a full 2D support).
    /// Default 1.5.
    pub free_surface_threshold: Real,
    /// Above this smallest eigenvalue of its moment matrix (the matrix Eq. 3 inverts) a particle
    /// is interior without the free-surface scan (Marrone et al. 2010: 0.75); 0 disables the
    /// gate. The scan flags particles of a disordered bulk that have a gap of about `h` on one
    /// side, often in the bottom layer, whose dummies keep them from the `div r` test; their
    /// `p = 0` is a hole in the pressure field. Default 0.75 (docs/VALIDATION.md: under waves
    /// it cuts the pressure noise 60-100 times at 9-12 s of the 18 m wave train).
    #[serde(default = "default_free_surface_interior_eigenvalue")]
    pub free_surface_interior_eigenvalue: Real,
    /// Keep on the free surface only the flagged particles that a chain of flagged neighbours
    /// links to one whose divergence of position is below `free_surface_threshold`
    /// ([`crate::free_surface::connected_to_open_surface`]): a cluster the scan alone flagged
    /// inside full supports (a gap of a disordered bulk, a void of a particle or two under the
    /// water) is interior. Its `p = 0` is otherwise a hole in the pressure field: on the dam
    /// break's far wall one such particle in the corner, 0.2 m under the water, pulled the
    /// sensors from 0.8 to 0.2 rho g d for a few steps, followed by a spike. Default false (the
    /// scan's flags as they are).
    #[serde(default)]
    pub free_surface_connected: bool,
    /// Depth under the free surface of the free-surface particles' centres, in particle spacings:
    /// their Dirichlet pressure is `rho |g| free_surface_depth dx`. A particle stands for the
    /// water of its cell, so the top row of still water, whose centres lie `dx / 2` under the
    /// surface, carries the hydrostatic pressure of that half spacing, and 0.5 makes still
    /// water's pressure `rho g (H - y)`; with 0 the surface particles hold `p = 0` as Eq. 22-23
    /// write it, and every pressure under a surface held by gravity is `rho g dx / 2` short (123
    /// Pa at the wave trains' dx = 25 mm, more than the paper's whole total-pressure error under
    /// their crests; the shipped wave trains set 0.5). The fluid rows hold pressure differences
    /// and the walls' mirror weights sum to one, so the value adds itself to the whole solution
    /// and moves no particle; only the cavitation passes (`clamp_negative_pressure`), which hold
    /// `p >= 0`, see it. Where the surface is not held by gravity (a jet falling freely) its
    /// pressure gradient is not hydrostatic and the value has no such reading; the dam break
    /// keeps 0 (docs/VALIDATION.md, "The free surface's pressure"). In [0, 1]; default 0.
    #[serde(default = "default_free_surface_depth")]
    pub free_surface_depth: Real,
    /// Constant shifting coefficient `C_shift` of Eq. 9 (<= 0.5): `C_shift h^2` is added to the
    /// shifting diffusivity. Default 0. The constant form shifts water at rest too: still water
    /// at dx = 0.01 m drifts into an instability within 2 s at 0.1 and within 5 s at 0.02.
    pub shift_coefficient: Real,
    /// Velocity-scaled shifting coefficient `A` (Skillen et al. 2013): `A h |v| dt` is added to
    /// the shifting diffusivity. Default 2; 0 disables it. It vanishes at rest and keeps a moving
    /// surge front from pairing its particles.
    pub shift_velocity_coefficient: Real,
    /// Largest shift per step, as a fraction of `dx`. Default 0.05.
    pub shift_max_fraction: Real,
    /// The corrector's pressure gradient. Default [`PressureGradient::Corrected`] (the paper's
    /// Eq. 3). In a 6 m flume of the H = 0.05 m wave train at dx = 25 mm the symmetric form cut
    /// the energy the corrector stage puts into the water from 16 to 2.3 W/m and the
    /// collisions' loss from 6.9 to 0.3 W/m, left no particle pair under 0.7 dx (nearest
    /// neighbour 1.005 dx against 0.78) and steadied the wave's height (a standard deviation of
    /// 2.0 mm over the windows against 4.8), but the wave is 9-13 % lower and loses height along
    /// the flume, and still water does not stay still with it: the 1 m tank at dx = 20 mm
    /// gains 0.5 J/m of kinetic energy in 1.5 s (0.19 m/s at most) as its particles rearrange
    /// under the form's error at the walls and the surface (docs/VALIDATION.md, "Where the
    /// wave's energy goes"). Checkpoints written before this field existed load with the
    /// corrected form, the step they ran with.
    #[serde(default)]
    pub pressure_gradient: PressureGradient,
    /// Anti-pairing coefficient `R` of the shifting (Lind et al. 2012): each neighbour's part of
    /// the concentration gradient is weighted by `1 + R (W(r_ij) / W(dx))^4`, so particles
    /// closer than `dx` push each other apart harder. Default 0 (off). In a 6 m flume of the
    /// H = 0.05 m wave train at dx = 25 mm, R = 0.2 leaves under 2 % of the particles within
    /// 0.7 dx of a neighbour against 23 %, but the wave loses 13-18 % of its height and is no
    /// steadier, and the dam break's pressures are worse at every sensor (docs/VALIDATION.md,
    /// "The shifting's anti-pairing term"); the shipped cases keep 0. At least 0; checkpoints
    /// written before this field existed load with 0, the step they ran with.
    #[serde(default)]
    pub shift_pairing_coefficient: Real,
    /// Carry the velocity along with the shift by a first-order Taylor step, `v += (grad v) dr`
    /// (Lind et al. 2012; the step the paper takes after Eq. 9). Default true. Without it the
    /// shifted particle keeps its velocity: the dam break's far-wall pressure noise at dx = 5 mm
    /// is about half (sensor 1: 0.25-0.42 against 0.63-0.77 rho g d), and its shipped case
    /// turns it off; the standing wave's period and the coarse dam break and breakwater fare
    /// worse without it (docs/VALIDATION.md, "Where the noise comes from: the velocity's Taylor
    /// step after shifting"). Checkpoints written before this field existed load with true,
    /// the step they ran with.
    #[serde(default = "shift_velocity_correction_before_it_was_a_parameter")]
    pub shift_velocity_correction: bool,
    /// `beta` of C_cut (Eq. 15). Default 0.1.
    pub c_cut_beta: Real,
    /// Apply C_cut to the edge-point velocity (Eq. 14-15). Default true.
    pub c_cut: bool,
    /// Share `s` of a full fluid side below which an edge point's velocity (Eq. 14) is scaled by
    /// how much of that side is filled, in [0, 1]. The fill `f` of an edge point is the fluid's
    /// kernel sum there over what a full fluid side gives (`1 / V` less the kernel sum of every
    /// dummy there: half a support on a flat wall, a quarter in a tank's corner); with `f < s`
    /// the velocity is multiplied by `f / s`. Eq. 14 is a Shepard average, so a single particle
    /// within reach hands the wall's dummy rows its whole normal velocity, which they remove in
    /// one step with pressures of `rho d_dm u / dt` (the one-step spikes where a surge's thin tip
    /// meets a wall, docs/VALIDATION.md); with `s > 0` a wall brakes a partly filled side by its
    /// fill. A full side in still water fills 0.987-0.998 at dx = 5 mm, so 0.9 leaves full
    /// sides as they are. Default 0 (off: the paper's Eq. 14); the shipped dam break uses 0.9.
    #[serde(default)]
    pub edge_velocity_fill: Real,
    /// The log law's wall shear stress on the first layer of fluid at no-slip walls: a fluid
    /// particle less than `dx` from a no-slip wall loses each step the tangential momentum
    /// `rho u_tau^2 dt` of the slab `dx` thick it stands for, `u_tau` the smooth-wall log law's
    /// friction velocity of its speed along the wall at its distance (the viscous sublayer's
    /// below `y+` = 11; `predictor::apply_log_law_wall_shear`). Without it (the paper's scheme)
    /// the wall's only tangential stress is the laminar viscous one of the no-slip dummies,
    /// `rho nu |u_t| / y`: 1.4 Pa on water at 3.4 m/s 2.5 mm from a wall, where the log law puts
    /// 28 Pa. The no-slip dummies' viscous stress acts as well (a twentieth of the log law's
    /// there, more with a k-epsilon eddy viscosity). Default false; the shipped dam break sets
    /// it (docs/VALIDATION.md, "Walls with the log law's friction").
    #[serde(default)]
    pub log_law_wall_shear: bool,
    /// Apply C_van to dummies of non-horizontal walls (section 3.2). Default true.
    pub c_van: bool,
    /// First-order consistent (moving least squares) mirror-point pressure weights instead of the
    /// paper's Shepard average. Default true.
    pub first_order_mirror: bool,
    /// Let the mirror-point pressure extrapolation of the dummy rows (Eq. 19) sum over the active
    /// dummies as well as the fluid, as the paper does. Default false: fluid only. With dummies in
    /// the sum, a stretch of wall that the fluid barely touches (a surge front) couples its dummy
    /// rows into a nearly singular block whose pressures blow up; first-order weights over the
    /// fluid alone reproduce the hydrostatic pressure exactly and keep every dummy row bounded.
    pub mirror_includes_dummies: bool,
    /// Particle collisions: two fluid particles closer than `collision_distance` that still
    /// approach each other lose the approaching part of their relative velocity (counted in the
    /// step report). Default true.
    pub particle_collisions: bool,
    /// Keep the pressure non-negative. Default true. Water at a free surface cannot hold
    /// tension; negative solutions appear where a surge front spreads and, left in, pull its
    /// particles into clusters. Fluid particles whose solved pressure is negative are made
    /// Dirichlet p = 0 particles and the PPE is solved again (at most three extra solves per
    /// step, counted in the step's PPE iterations); negative values left after that are clipped.
    pub clamp_negative_pressure: bool,
    /// Wall guard: a fluid particle closer than `0.4 dx` to a wall that still moves into it loses
    /// that normal velocity after the corrector (counted in the step report). Default true.
    pub wall_guard: bool,
    /// Share `alpha` of the velocity divergence carried over from the last step that this step's
    /// pressure removes, in (0, 1]. The PPE source is the divergence of the predicted velocity,
    /// `div v* = div v^n + dt div(a)`; its first part is not the flow's but what the last
    /// projection left (its Laplacian is not the divergence of its gradient) and what the
    /// particles' motion since did to the discrete operator. Removing all of it in one step (1,
    /// the paper's projection) turns each step's fresh error into a pressure of size `1 / dt`:
    /// white noise that grows as the step shrinks. A share below 1 removes it over `1 / alpha`
    /// steps instead, so the pressure averages that error out; the wall rows, the free surface,
    /// the body force and the volume-error source act in full. Default 1 (measured effect of
    /// 0.5 in docs/VALIDATION.md: a half to a third of the pressure noise in the first seconds
    /// of a wave train, little later).
    #[serde(default = "default_divergence_relaxation")]
    pub divergence_relaxation: Real,
    /// Relaxation coefficient `gamma` of the volume-error source `gamma rho (1 - C/C_ref) / dt^2`
    /// in the PPE. Default 0.05; 0 gives the paper's pure divergence source.
    pub volume_relaxation: Real,
    /// Largest volume error `|1 - C/C_ref|` the source acts on; larger errors are clipped to it.
    /// Default 0.002. The term exists to stop the slow volume drift of a projection scheme
    /// (small errors, accumulated over many steps); where the kernel sum is far from its reference (a
    /// thin, spreading surge front, spray) the reference itself is unreliable, and an unclipped
    /// term turns it into suction of thousands of pascals.
    pub volume_error_limit: Real,
    /// Relative residual tolerance of the PPE solve. Default 1e-8.
    pub ppe_tolerance: Real,
    /// Iteration limit of the PPE solve. Default 2000.
    pub ppe_max_iterations: usize,
    /// Preconditioner of the PPE solve. Default ILU(0), the configuration the dam-break
    /// validation ran with. AMG takes 5 instead of about 50 iterations on the dam break at
    /// dx = 5 mm, keeps them nearly flat as the particle count grows, and solves about 1.8 times
    /// faster there; ILU(0) is cheaper on small, nearly steady systems (still water), where a warm
    /// start leaves a few iterations.
    pub ppe_preconditioner: PpePreconditioner,
    /// With the AMG preconditioner: the most PPE solves one AMG hierarchy serves before it is
    /// built anew (the solve it was built for included; the cavitation passes of a step count as
    /// solves). A kept hierarchy keeps its coarse levels and its prolongator, matched to the new
    /// system's unknowns by particle id, and smooths with the new matrix; it is built anew sooner
    /// once its solves have taken 8 iterations more than its first, summed (about what a build
    /// costs), or when a tenth of the unknowns are new to it. Default 16; 1 builds a hierarchy
    /// for every solve. Results with and without reuse agree to the solver tolerance, not bit for
    /// bit; a restart from a checkpoint continues bit for bit either way (the hierarchy is built
    /// anew after every checkpoint). On the dam break at dx = 5 mm, 2 threads, 16 against 1: the
    /// step 36 % cheaper over the first 0.05 s, 8 % over 0.01 s from t = 1.0 s, the same from
    /// t = 1.5 s (docs/PERFORMANCE.md).
    #[serde(default = "default_ppe_amg_reuse")]
    pub ppe_amg_reuse: usize,
    /// With the ILU(0) preconditioner (and ILU(0) as AMG's fallback): the number of diagonal
    /// blocks it is built on, factorised and applied in parallel (block-Jacobi ILU(0),
    /// [`crate::linsolve::BlockIlu0`]). Default 1: plain ILU(0), whose triangular solves run on
    /// one thread. A value of the thread count lets them run on every thread, at the cost of more
    /// iterations (the couplings between blocks are left out of the preconditioner: 7-18 % more
    /// with 2 blocks on the dam break at dx = 5 mm). Measured there: 2 blocks solve 7-8 % faster
    /// on two threads and a third slower on one (docs/PERFORMANCE.md). The result depends on
    /// this number, never on the thread count.
    #[serde(default = "default_ppe_ilu_blocks")]
    pub ppe_ilu_blocks: usize,
    /// Steps between reorderings of the fluid particles by cell. Default 25; 0 never.
    pub reorder_interval: usize,
    /// Fall back to the plain kernel gradient where the smallest eigenvalue of the correction
    /// moment matrix (1 for a full support) is below this. Default 0.2.
    pub correction_min_eigenvalue: Real,
    /// Tikhonov floor of the kernel-gradient correction (dimensionless, in [0, 1)): the moment
    /// matrix whose symmetric part's smallest eigenvalue (1 for a full support; the matrix is
    /// normalised by the particle volume) is below this is raised by a multiple of the identity
    /// to reach it before it is inverted, so the correction amplifies a gradient at most
    /// `1 / floor` times. Default 0.45 ([`crate::operators::CORRECTION_EIGENVALUE_FLOOR`]): the
    /// top row of still water (0.487 at h = 1.3 dx) is still corrected exactly, while sparse
    /// spray and surge-front supports are amplified at most 2.2 times instead of up to five
    /// (the exact inverse threw single particles out of the dam break at the far-wall impact).
    /// 0 is the paper's Eq. 3 as printed: the exact, unbounded inverse wherever that eigenvalue
    /// is positive and at least `correction_min_eigenvalue`. Checkpoints written before this
    /// field existed load with the default, the value they ran with.
    #[serde(default = "default_correction_eigenvalue_floor")]
    pub correction_eigenvalue_floor: Real,
    /// Distance below which two approaching fluid particles collide, in units of `dx`, in
    /// (0, 1]. Default 0.65. The difference-form pressure gradient pulls a particle of higher
    /// pressure than its neighbours towards the nearest of them, so a pair that comes closer than
    /// a spacing under an impact keeps closing and its pressure keeps growing: in the dam break of
    /// Lobovsky et al. at dx = 10 mm most of the particles that gained energy in the steps where
    /// the total energy rose had their nearest neighbour at 0.47-0.61 dx. With collisions from
    /// 0.5 dx the total energy rose by 36 % by t = 1.3 s and a particle was thrown out of the
    /// tank; from 0.6, 0.65 and 0.7 dx it fell over the 3 s (0.65: but for rises of under 1 %);
    /// from 0.75 and 0.85 dx the run ended early too. At rest neighbours sit a spacing apart and never collide. Checkpoints written
    /// before this field existed load with 0.5, the value they ran with.
    #[serde(default = "collision_distance_before_it_was_a_parameter")]
    pub collision_distance: Real,
    /// Damping zone (paper Eq. 27), in m: between `damping_zone_start` and `damping_zone_end`
    /// (either order) the fluid's velocity is multiplied in each step by
    /// `f^(dt / damping_reference_dt)`, `f = 1 - exp(-damping_alpha |x - damping_zone_end|)`, so
    /// it is stopped at `damping_zone_end` and left almost alone at the zone's start. The
    /// exponent makes the damping a rate: the same over a given time whatever the time step
    /// (the paper applies `f` once per step of 1e-4 s). Equal ends (the default, 0 and 0) switch
    /// it off.
    #[serde(default)]
    pub damping_zone_start: Real,
    /// A fluid particle that leaves the domain (the box of the walls and particles grown by half
    /// its larger side, at least ten kernel supports) is removed and counted
    /// (`StepReport::n_removed`) instead of failing the step with `LeftDomain`: for open tanks
    /// whose spray may fly out. Dummies must still stay inside. Default false. The particle
    /// count then falls; fields and frames carry the particles left, ids unchanged.
    #[serde(default)]
    pub remove_escaped_fluid: bool,
    /// Far end of the damping zone (where the velocity is zeroed), x in m. Default 0.
    #[serde(default)]
    pub damping_zone_end: Real,
    /// `alpha` of Eq. 27 in 1/m (> 0). Default 2, the paper's.
    #[serde(default = "default_damping_alpha")]
    pub damping_alpha: Real,
    /// Time over which the velocity is multiplied by `f` once, in s (> 0). Default 1e-4, the
    /// paper's time step.
    #[serde(default = "default_damping_reference_dt")]
    pub damping_reference_dt: Real,
    /// Turbulence closure of Eq. 5. Default [`Turbulence::Laminar`], bit for bit the solver
    /// without the model. With [`Turbulence::KEpsilon`] every fluid particle carries `k` and
    /// `eps`, starting from `turbulence_k0` and `turbulence_eps0`.
    #[serde(default)]
    pub turbulence: Turbulence,
    /// Initial turbulent kinetic energy `k` of every fluid particle, m^2/s^2 (finite, > 0).
    /// Default 1e-6 (velocity fluctuations of about 1 mm/s: water at rest).
    #[serde(default = "default_turbulence_k0")]
    pub turbulence_k0: Real,
    /// Initial dissipation rate `eps` of every fluid particle, m^2/s^3 (finite, > 0). Default
    /// 1e-6: with the default `k`, an initial eddy viscosity `C_mu k^2 / eps` = 9e-8 m^2/s, a
    /// tenth of water's viscosity, and a turbulent time scale `k / eps` of 1 s.
    #[serde(default = "default_turbulence_eps0")]
    pub turbulence_eps0: Real,
}

fn shift_velocity_correction_before_it_was_a_parameter() -> bool {
    true
}

fn default_free_surface_interior_eigenvalue() -> Real {
    0.75
}

fn default_free_surface_depth() -> Real {
    0.0
}

fn default_divergence_relaxation() -> Real {
    1.0
}

fn default_ppe_amg_reuse() -> usize {
    16
}

fn default_ppe_ilu_blocks() -> usize {
    1
}

fn default_turbulence_k0() -> Real {
    1e-6
}

fn default_turbulence_eps0() -> Real {
    1e-6
}

fn default_damping_alpha() -> Real {
    2.0
}

fn default_damping_reference_dt() -> Real {
    1e-4
}

fn collision_distance_before_it_was_a_parameter() -> Real {
    0.5
}

fn default_correction_eigenvalue_floor() -> Real {
    crate::operators::CORRECTION_EIGENVALUE_FLOOR
}

impl Default for Parameters {
    fn default() -> Self {
        Self {
            dx: 0.01,
            h_over_dx: 1.3,
            n_layers: None,
            rho: 1000.0,
            nu: 1e-6,
            gravity: vector(0.0, -9.81),
            time_stepping: TimeStepping::Adaptive {
                cfl: 0.1,
                dt_max: None,
            },
            free_surface_threshold: 1.5,
            free_surface_interior_eigenvalue: default_free_surface_interior_eigenvalue(),
            free_surface_connected: false,
            free_surface_depth: default_free_surface_depth(),
            shift_coefficient: 0.0,
            shift_velocity_coefficient: 2.0,
            shift_max_fraction: 0.05,
            shift_pairing_coefficient: 0.0,
            pressure_gradient: PressureGradient::Corrected,
            shift_velocity_correction: true,
            c_cut_beta: 0.1,
            c_cut: true,
            edge_velocity_fill: 0.0,
            log_law_wall_shear: false,
            c_van: true,
            first_order_mirror: true,
            mirror_includes_dummies: false,
            wall_guard: true,
            clamp_negative_pressure: true,
            particle_collisions: true,
            divergence_relaxation: default_divergence_relaxation(),
            volume_relaxation: 0.05,
            volume_error_limit: 0.002,
            ppe_tolerance: 1e-8,
            ppe_max_iterations: 2000,
            ppe_preconditioner: PpePreconditioner::Ilu0,
            ppe_amg_reuse: default_ppe_amg_reuse(),
            ppe_ilu_blocks: default_ppe_ilu_blocks(),
            reorder_interval: 25,
            correction_min_eigenvalue: 0.2,
            correction_eigenvalue_floor: default_correction_eigenvalue_floor(),
            collision_distance: 0.65,
            damping_zone_start: 0.0,
            remove_escaped_fluid: false,
            damping_zone_end: 0.0,
            damping_alpha: default_damping_alpha(),
            damping_reference_dt: default_damping_reference_dt(),
            turbulence: Turbulence::Laminar,
            turbulence_k0: default_turbulence_k0(),
            turbulence_eps0: default_turbulence_eps0(),
        }
    }
}

/// A parameter that is out of range.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("invalid parameter `{name}` = {value}: {reason}")]
pub struct ParameterError {
    /// Field name.
    pub name: &'static str,
    /// Offending value, printed.
    pub value: String,
    /// What the valid range is.
    pub reason: &'static str,
}

impl Parameters {
    /// The free-surface particles' Dirichlet pressure in Pa, `rho |g| free_surface_depth dx`.
    pub fn free_surface_pressure(&self) -> Real {
        self.rho * self.gravity.norm() * self.free_surface_depth * self.dx
    }

    /// Smoothing length `h` in m.
    pub fn h(&self) -> Real {
        self.h_over_dx * self.dx
    }

    /// Dummy layers: the explicit value or `ceil(2 h / dx)`.
    pub fn layers(&self) -> usize {
        self.n_layers
            .unwrap_or_else(|| (2.0 * self.h_over_dx - 1e-9).ceil() as usize)
    }

    /// Checks every field; the first offending one is named in the error.
    pub fn validate(&self) -> Result<(), ParameterError> {
        fn bad(
            name: &'static str,
            value: impl std::fmt::Debug,
            reason: &'static str,
        ) -> ParameterError {
            ParameterError {
                name,
                value: format!("{value:?}"),
                reason,
            }
        }
        let pos = |name, v: Real| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(bad(name, v, "must be finite and > 0"))
            }
        };
        let nonneg = |name, v: Real| {
            if v.is_finite() && v >= 0.0 {
                Ok(())
            } else {
                Err(bad(name, v, "must be finite and >= 0"))
            }
        };
        pos("dx", self.dx)?;
        if !(self.h_over_dx.is_finite() && (0.5..=4.0).contains(&self.h_over_dx)) {
            return Err(bad("h_over_dx", self.h_over_dx, "must lie in [0.5, 4]"));
        }
        if self.n_layers == Some(0) {
            return Err(bad("n_layers", 0, "must be at least 1"));
        }
        pos("rho", self.rho)?;
        nonneg("nu", self.nu)?;
        if !(self.gravity.x.is_finite() && self.gravity.y.is_finite()) {
            return Err(bad("gravity", self.gravity, "must be finite"));
        }
        match self.time_stepping {
            TimeStepping::Fixed(dt) => pos("time_stepping.dt", dt)?,
            TimeStepping::Adaptive { cfl, dt_max } => {
                if !(cfl.is_finite() && cfl > 0.0 && cfl <= 1.0) {
                    return Err(bad("time_stepping.cfl", cfl, "must lie in (0, 1]"));
                }
                if let Some(d) = dt_max {
                    pos("time_stepping.dt_max", d)?;
                }
            }
        }
        if !(self.free_surface_threshold.is_finite()
            && self.free_surface_threshold > 0.0
            && self.free_surface_threshold < 2.0)
        {
            return Err(bad(
                "free_surface_threshold",
                self.free_surface_threshold,
                "must lie in (0, 2)",
            ));
        }
        if !(self.free_surface_depth.is_finite() && (0.0..=1.0).contains(&self.free_surface_depth))
        {
            return Err(bad(
                "free_surface_depth",
                self.free_surface_depth,
                "must lie in [0, 1]",
            ));
        }
        if !(self.shift_coefficient.is_finite() && (0.0..=0.5).contains(&self.shift_coefficient)) {
            return Err(bad(
                "shift_coefficient",
                self.shift_coefficient,
                "must lie in [0, 0.5]",
            ));
        }
        nonneg(
            "shift_velocity_coefficient",
            self.shift_velocity_coefficient,
        )?;
        nonneg("shift_max_fraction", self.shift_max_fraction)?;
        nonneg("shift_pairing_coefficient", self.shift_pairing_coefficient)?;
        pos("c_cut_beta", self.c_cut_beta)?;
        if !(self.edge_velocity_fill.is_finite() && (0.0..=1.0).contains(&self.edge_velocity_fill))
        {
            return Err(bad(
                "edge_velocity_fill",
                self.edge_velocity_fill,
                "must lie in [0, 1]",
            ));
        }
        if !(self.free_surface_interior_eigenvalue.is_finite()
            && (0.0..1.0).contains(&self.free_surface_interior_eigenvalue))
        {
            return Err(bad(
                "free_surface_interior_eigenvalue",
                self.free_surface_interior_eigenvalue,
                "must lie in [0, 1)",
            ));
        }
        if !(self.divergence_relaxation.is_finite()
            && self.divergence_relaxation > 0.0
            && self.divergence_relaxation <= 1.0)
        {
            return Err(bad(
                "divergence_relaxation",
                self.divergence_relaxation,
                "must lie in (0, 1]",
            ));
        }
        if !(self.volume_relaxation.is_finite() && (0.0..=1.0).contains(&self.volume_relaxation)) {
            return Err(bad(
                "volume_relaxation",
                self.volume_relaxation,
                "must lie in [0, 1]",
            ));
        }
        pos("volume_error_limit", self.volume_error_limit)?;
        if !(self.ppe_tolerance.is_finite() && self.ppe_tolerance > 0.0 && self.ppe_tolerance < 1.0)
        {
            return Err(bad(
                "ppe_tolerance",
                self.ppe_tolerance,
                "must lie in (0, 1)",
            ));
        }
        if self.ppe_max_iterations == 0 {
            return Err(bad("ppe_max_iterations", 0, "must be at least 1"));
        }
        if self.ppe_amg_reuse == 0 {
            return Err(bad("ppe_amg_reuse", 0, "must be at least 1"));
        }
        if self.ppe_ilu_blocks == 0 {
            return Err(bad("ppe_ilu_blocks", 0, "must be at least 1"));
        }
        if !(self.correction_min_eigenvalue.is_finite()
            && (0.0..1.0).contains(&self.correction_min_eigenvalue))
        {
            return Err(bad(
                "correction_min_eigenvalue",
                self.correction_min_eigenvalue,
                "must lie in [0, 1)",
            ));
        }
        for (name, v) in [
            ("damping_zone_start", self.damping_zone_start),
            ("damping_zone_end", self.damping_zone_end),
        ] {
            if !v.is_finite() {
                return Err(bad(name, v, "must be finite (m)"));
            }
        }
        if !(self.damping_alpha.is_finite() && self.damping_alpha > 0.0) {
            return Err(bad(
                "damping_alpha",
                self.damping_alpha,
                "must be finite and > 0 (1/m)",
            ));
        }
        if !(self.damping_reference_dt.is_finite() && self.damping_reference_dt > 0.0) {
            return Err(bad(
                "damping_reference_dt",
                self.damping_reference_dt,
                "must be finite and > 0 (s)",
            ));
        }
        if !(self.collision_distance.is_finite()
            && self.collision_distance > 0.0
            && self.collision_distance <= 1.0)
        {
            return Err(bad(
                "collision_distance",
                self.collision_distance,
                "must lie in (0, 1] (a fraction of dx)",
            ));
        }
        if !(self.correction_eigenvalue_floor.is_finite()
            && (0.0..1.0).contains(&self.correction_eigenvalue_floor))
        {
            return Err(bad(
                "correction_eigenvalue_floor",
                self.correction_eigenvalue_floor,
                "must lie in [0, 1) (dimensionless smallest eigenvalue of the moment matrix)",
            ));
        }
        for (name, v, reason) in [
            (
                "turbulence_k0",
                self.turbulence_k0,
                "must be finite and > 0 (initial k, m^2/s^2)",
            ),
            (
                "turbulence_eps0",
                self.turbulence_eps0,
                "must be finite and > 0 (initial epsilon, m^2/s^3)",
            ),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(bad(name, v, reason));
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn correction_eigenvalue_floor_lies_in_0_1() {
        for ok in [0.0, 0.45, 0.99] {
            let p = Parameters {
                correction_eigenvalue_floor: ok,
                ..Parameters::default()
            };
            assert!(p.validate().is_ok(), "{ok}");
        }
        for bad in [-0.1, 1.0, Real::NAN, Real::INFINITY] {
            let p = Parameters {
                correction_eigenvalue_floor: bad,
                ..Parameters::default()
            };
            let e = p.validate().unwrap_err();
            assert_eq!(e.name, "correction_eigenvalue_floor", "{bad}");
        }
    }
}
