//! `MdbcParams`: the C mirror of [`Parameters`], and its conversions.
//!
//! Adding a field to [`Parameters`] means adding it here in three places (the struct, the two
//! conversions), to the Fortran type `mdbc_params_t`, and regenerating the header. Until then the
//! C face uses the field's default; `tests/ffi_header.rs` fails, naming every field of
//! [`Parameters`] that `MdbcParams` does not mirror.

use super::ptr::{bad_enum, flag, out};
use super::status::{Failure, MdbcStatus};
use crate::math::Vector;
use crate::params::{Parameters, PpePreconditioner, PressureGradient, TimeStepping, Turbulence};

/// Values of `MdbcParams::time_stepping`.
#[repr(i32)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MdbcTimeStepping {
    /// Adaptive step from `cfl` and `dt_max`.
    Adaptive = 0,
    /// Fixed step `fixed_dt`.
    Fixed = 1,
}

/// Values of `MdbcParams::ppe_preconditioner`.
#[repr(i32)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MdbcPreconditioner {
    /// Inverse diagonal.
    Jacobi = 0,
    /// Incomplete LU on the matrix pattern.
    Ilu0 = 1,
    /// Smoothed-aggregation algebraic multigrid (one V-cycle per application).
    Amg = 2,
}

/// Values of `MdbcParams::pressure_gradient`.
#[repr(i32)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MdbcPressureGradient {
    /// The corrected difference form of Eq. 3 (the paper's).
    Corrected = 0,
    /// The symmetric form `sum_j V (p_i + p_j) grad W_ij`.
    Symmetric = 1,
}

/// Values of `MdbcParams::turbulence`.
#[repr(i32)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MdbcTurbulence {
    /// No eddy viscosity.
    Laminar = 0,
    /// The standard k-epsilon model with log-law wall functions.
    KEpsilon = 1,
}

/// Every tunable of the solver, SI units. Fill it with `mdbc_params_init`, then change fields.
/// Flags are `int32_t` 0 or 1; enum fields take the `MDBC_...` constants; any other value is
/// rejected by `mdbc_solver_new` with `MDBC_STATUS_INVALID_ARGUMENT`, and a value out of range
/// with `MDBC_STATUS_INVALID_PARAMETER`. The struct grows between versions: use the header of
/// the library you link (`mdbc_params_size` returns the library's size of it); new fields are
/// appended at the end.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MdbcParams {
    /// Particle spacing in m. Default 0.01.
    pub dx: f64,
    /// Smoothing length over particle spacing. Default 1.3.
    pub h_over_dx: f64,
    /// Layers of dummy particles behind each wall; 0 derives `ceil(2 h / dx)`. Default 0.
    pub n_layers: i32,
    /// Reference density in kg/m^3. Default 1000.
    pub rho: f64,
    /// Kinematic viscosity in m^2/s. Default 1e-6.
    pub nu: f64,
    /// Gravitational acceleration, x component, in m/s^2. Default 0.
    pub gravity_x: f64,
    /// Gravitational acceleration, y component, in m/s^2. Default -9.81.
    pub gravity_y: f64,
    /// `MDBC_TIME_STEPPING_ADAPTIVE` or `MDBC_TIME_STEPPING_FIXED`. Default adaptive.
    pub time_stepping: i32,
    /// Step in s with fixed time stepping (ignored when adaptive). Default 1e-4.
    pub fixed_dt: f64,
    /// Courant number of the adaptive step (ignored when fixed). Default 0.1.
    pub cfl: f64,
    /// Upper bound of the adaptive step in s; 0 derives `cfl dx / sqrt(2 g H)` from the initial
    /// water column of height `H`. Default 0.
    pub dt_max: f64,
    /// Free-surface threshold on the divergence of position. Default 1.5.
    pub free_surface_threshold: f64,
    /// Shifting coefficient (<= 0.5; 0 disables shifting). Default 0.1.
    pub shift_coefficient: f64,
    /// Largest shift per step as a fraction of `dx`. Default 0.05.
    pub shift_max_fraction: f64,
    /// `beta` of C_cut. Default 0.1.
    pub c_cut_beta: f64,
    /// Apply C_cut to the edge-point velocity (0/1). Default 1.
    pub c_cut: i32,
    /// Apply C_van to dummies of non-horizontal walls (0/1). Default 1.
    pub c_van: i32,
    /// First-order mirror-point pressure weights instead of a Shepard average (0/1). Default 1.
    pub first_order_mirror: i32,
    /// Mirror-point pressure sums over active dummies as well as the fluid (0/1). Default 0.
    pub mirror_includes_dummies: i32,
    /// Relaxation coefficient of the volume-error source (in [0, 1]). Default 0.05.
    pub volume_relaxation: f64,
    /// Relative residual tolerance of the PPE solve. Default 1e-8.
    pub ppe_tolerance: f64,
    /// Iteration limit of the PPE solve (>= 1). Default 2000.
    pub ppe_max_iterations: i32,
    /// `MDBC_PRECONDITIONER_JACOBI`, `MDBC_PRECONDITIONER_ILU0` or `MDBC_PRECONDITIONER_AMG`.
    /// Default ILU(0).
    pub ppe_preconditioner: i32,
    /// Steps between reorderings of the fluid by cell; 0 never. Default 25.
    pub reorder_interval: i32,
    /// Smallest eigenvalue of the correction matrix below which the plain kernel gradient is
    /// used (in [0, 1)). Default 0.2.
    pub correction_min_eigenvalue: f64,
    /// Wall guard: a fluid particle closer than `dx / 2` to a wall and moving into it loses that
    /// normal velocity after the corrector (0/1). Default 1.
    pub wall_guard: i32,
    /// Largest volume error `|1 - C/C_ref|` the volume-error source acts on (> 0). Default 0.002.
    pub volume_error_limit: f64,
    /// Clip negative pressures of the PPE solution to zero (0/1). Default 1.
    pub clamp_negative_pressure: i32,
    /// Velocity-scaled shifting coefficient `A` (>= 0). Default 2.
    pub shift_velocity_coefficient: f64,
    /// Particle collisions closer than `collision_distance` (0/1). Default 1.
    pub particle_collisions: i32,
    /// Tikhonov floor of the kernel-gradient correction: smallest eigenvalue (dimensionless) the
    /// moment matrix is raised to before it is inverted (in [0, 1); 0 inverts it exactly, as
    /// the paper's Eq. 3). Default 0.45.
    pub correction_eigenvalue_floor: f64,
    /// Distance below which two approaching fluid particles collide, as a fraction of dx, in
    /// (0, 1]. Default 0.65.
    pub collision_distance: f64,
    /// Damping zone (paper Eq. 27) from this x (m)... Default 0 (with `damping_zone_end` 0: off).
    pub damping_zone_start: f64,
    /// ...to this x (m), where the fluid's velocity is zeroed. Equal ends: no damping. Default 0.
    pub damping_zone_end: f64,
    /// `alpha` of Eq. 27, 1/m (> 0). Default 2.
    pub damping_alpha: f64,
    /// Time over which the velocity is multiplied by Eq. 27's `f` once, s (> 0). Default 1e-4.
    pub damping_reference_dt: f64,
    /// Remove fluid particles that leave the domain instead of failing the step (0/1); the
    /// particle count then falls (query `mdbc_solver_particle_counts` again). Default 0.
    pub remove_escaped_fluid: i32,
    /// `MDBC_TURBULENCE_LAMINAR` or `MDBC_TURBULENCE_K_EPSILON` (the k-epsilon model of Eq. 5's
    /// eddy viscosity). Default laminar.
    pub turbulence: i32,
    /// Initial turbulent kinetic energy k of the fluid, m^2/s^2 (> 0). Default 1e-6.
    pub turbulence_k0: f64,
    /// Initial dissipation rate epsilon of the fluid, m^2/s^3 (> 0). Default 1e-6.
    pub turbulence_eps0: f64,
    /// With the AMG preconditioner, the most PPE solves one AMG hierarchy serves before it is
    /// built anew (>= 1; see the Rust `Parameters::ppe_amg_reuse`). Default 16.
    pub ppe_amg_reuse: i32,
    /// Share of the velocity divergence carried over from the last step that one step's pressure
    /// removes, in (0, 1] (see the Rust `Parameters::divergence_relaxation`; 1 is the paper's
    /// projection). Default 1.
    pub divergence_relaxation: f64,
    /// Above this smallest eigenvalue of its moment matrix a particle is interior without the
    /// free-surface scan, in [0, 1) (see the Rust `Parameters::free_surface_interior_eigenvalue`;
    /// Marrone et al. 2010: 0.75); 0 disables it. Default 0.75.
    pub free_surface_interior_eigenvalue: f64,
    /// Diagonal blocks of the ILU(0) preconditioner, factorised and applied in parallel (>= 1;
    /// see the Rust `Parameters::ppe_ilu_blocks`). Default 1: plain ILU(0).
    pub ppe_ilu_blocks: i32,
    /// Carry the velocity along with the shift by a first-order Taylor step (0/1; see the Rust
    /// `Parameters::shift_velocity_correction`). Default 1.
    pub shift_velocity_correction: i32,
    /// Share of a full fluid side below which an edge point's velocity is scaled by its fill, in
    /// [0, 1] (see the Rust `Parameters::edge_velocity_fill`). Default 0: off.
    pub edge_velocity_fill: f64,
    /// The log law's wall shear stress on the first layer of fluid at no-slip walls (0/1; see
    /// the Rust `Parameters::log_law_wall_shear`). Default 0: the laminar viscous stress alone.
    pub log_law_wall_shear: i32,
    /// Keep on the free surface only flagged particles linked by flagged neighbours to one whose
    /// divergence of position is below the threshold (0/1; see the Rust
    /// `Parameters::free_surface_connected`). Default 0: the scan's flags as they are.
    pub free_surface_connected: i32,
    /// Depth of the free-surface particles' centres under the surface in particle spacings,
    /// their Dirichlet pressure `rho |g| depth dx`, in [0, 1] (see the Rust
    /// `Parameters::free_surface_depth`). Default 0: `p = 0` (Eq. 22-23); 0.5 gives still water
    /// the pressure `rho g (H - y)`.
    pub free_surface_depth: f64,
    /// Anti-pairing coefficient `R` of the shifting, at least 0 (see the Rust
    /// `Parameters::shift_pairing_coefficient`). Default 0: off.
    pub shift_pairing_coefficient: f64,
    /// The corrector's pressure gradient, an `MdbcPressureGradient` (see the Rust
    /// `Parameters::pressure_gradient`). Default `MDBC_PRESSURE_GRADIENT_CORRECTED`.
    pub pressure_gradient: i32,
}

/// An `int32_t` field that holds a count, converted to `usize`; negative is out of range.
fn count(value: i32, name: &str) -> Result<usize, Failure> {
    usize::try_from(value).map_err(|_| {
        Failure::new(
            MdbcStatus::InvalidParameter,
            format!("invalid parameter `{name}` = {value}: must be >= 0"),
        )
    })
}

/// A count of the Rust parameters as an `int32_t`, saturated.
fn c_count(value: usize) -> i32 {
    i32::try_from(value).unwrap_or(i32::MAX)
}

impl From<&Parameters> for MdbcParams {
    fn from(p: &Parameters) -> Self {
        let (mode, fixed_dt, cfl, dt_max) = match p.time_stepping {
            TimeStepping::Fixed(dt) => (MdbcTimeStepping::Fixed, dt, 0.1, 0.0),
            TimeStepping::Adaptive { cfl, dt_max } => {
                (MdbcTimeStepping::Adaptive, 1e-4, cfl, dt_max.unwrap_or(0.0))
            }
        };
        MdbcParams {
            dx: p.dx,
            h_over_dx: p.h_over_dx,
            n_layers: p.n_layers.map_or(0, c_count),
            rho: p.rho,
            nu: p.nu,
            gravity_x: p.gravity.x,
            gravity_y: p.gravity.y,
            time_stepping: mode as i32,
            fixed_dt,
            cfl,
            dt_max,
            free_surface_threshold: p.free_surface_threshold,
            shift_coefficient: p.shift_coefficient,
            shift_max_fraction: p.shift_max_fraction,
            c_cut_beta: p.c_cut_beta,
            c_cut: p.c_cut.into(),
            c_van: p.c_van.into(),
            first_order_mirror: p.first_order_mirror.into(),
            mirror_includes_dummies: p.mirror_includes_dummies.into(),
            volume_relaxation: p.volume_relaxation,
            ppe_tolerance: p.ppe_tolerance,
            ppe_max_iterations: c_count(p.ppe_max_iterations),
            ppe_preconditioner: match p.ppe_preconditioner {
                PpePreconditioner::Jacobi => MdbcPreconditioner::Jacobi,
                PpePreconditioner::Ilu0 => MdbcPreconditioner::Ilu0,
                PpePreconditioner::Amg => MdbcPreconditioner::Amg,
            } as i32,
            reorder_interval: c_count(p.reorder_interval),
            correction_min_eigenvalue: p.correction_min_eigenvalue,
            wall_guard: p.wall_guard.into(),
            volume_error_limit: p.volume_error_limit,
            clamp_negative_pressure: p.clamp_negative_pressure.into(),
            shift_velocity_coefficient: p.shift_velocity_coefficient,
            particle_collisions: p.particle_collisions.into(),
            correction_eigenvalue_floor: p.correction_eigenvalue_floor,
            collision_distance: p.collision_distance,
            damping_zone_start: p.damping_zone_start,
            damping_zone_end: p.damping_zone_end,
            damping_alpha: p.damping_alpha,
            damping_reference_dt: p.damping_reference_dt,
            remove_escaped_fluid: p.remove_escaped_fluid.into(),
            turbulence: match p.turbulence {
                Turbulence::Laminar => MdbcTurbulence::Laminar,
                Turbulence::KEpsilon => MdbcTurbulence::KEpsilon,
            } as i32,
            turbulence_k0: p.turbulence_k0,
            turbulence_eps0: p.turbulence_eps0,
            ppe_amg_reuse: c_count(p.ppe_amg_reuse),
            divergence_relaxation: p.divergence_relaxation,
            free_surface_interior_eigenvalue: p.free_surface_interior_eigenvalue,
            ppe_ilu_blocks: c_count(p.ppe_ilu_blocks),
            shift_velocity_correction: p.shift_velocity_correction.into(),
            edge_velocity_fill: p.edge_velocity_fill,
            log_law_wall_shear: p.log_law_wall_shear.into(),
            free_surface_connected: p.free_surface_connected.into(),
            free_surface_depth: p.free_surface_depth,
            shift_pairing_coefficient: p.shift_pairing_coefficient,
            pressure_gradient: match p.pressure_gradient {
                PressureGradient::Corrected => MdbcPressureGradient::Corrected,
                PressureGradient::Symmetric => MdbcPressureGradient::Symmetric,
            } as i32,
        }
    }
}

impl MdbcParams {
    /// The Rust parameters, validated: enum and flag integers (`InvalidArgument`), then ranges
    /// (`InvalidParameter`).
    pub(crate) fn to_parameters(self) -> Result<Parameters, Failure> {
        let time_stepping = match self.time_stepping {
            x if x == MdbcTimeStepping::Adaptive as i32 => TimeStepping::Adaptive {
                cfl: self.cfl,
                dt_max: (self.dt_max != 0.0).then_some(self.dt_max),
            },
            x if x == MdbcTimeStepping::Fixed as i32 => TimeStepping::Fixed(self.fixed_dt),
            x => {
                return Err(bad_enum(
                    "params.time_stepping",
                    x,
                    "MDBC_TIME_STEPPING_ADAPTIVE (0) or MDBC_TIME_STEPPING_FIXED (1)",
                ))
            }
        };
        let ppe_preconditioner = match self.ppe_preconditioner {
            x if x == MdbcPreconditioner::Jacobi as i32 => PpePreconditioner::Jacobi,
            x if x == MdbcPreconditioner::Ilu0 as i32 => PpePreconditioner::Ilu0,
            x if x == MdbcPreconditioner::Amg as i32 => PpePreconditioner::Amg,
            x => {
                return Err(bad_enum(
                    "params.ppe_preconditioner",
                    x,
                    "MDBC_PRECONDITIONER_JACOBI (0), MDBC_PRECONDITIONER_ILU0 (1) or MDBC_PRECONDITIONER_AMG (2)",
                ))
            }
        };
        let pressure_gradient =
            match self.pressure_gradient {
                x if x == MdbcPressureGradient::Corrected as i32 => PressureGradient::Corrected,
                x if x == MdbcPressureGradient::Symmetric as i32 => PressureGradient::Symmetric,
                x => return Err(bad_enum(
                    "params.pressure_gradient",
                    x,
                    "MDBC_PRESSURE_GRADIENT_CORRECTED (0) or MDBC_PRESSURE_GRADIENT_SYMMETRIC (1)",
                )),
            };
        let turbulence = match self.turbulence {
            x if x == MdbcTurbulence::Laminar as i32 => Turbulence::Laminar,
            x if x == MdbcTurbulence::KEpsilon as i32 => Turbulence::KEpsilon,
            x => {
                return Err(bad_enum(
                    "params.turbulence",
                    x,
                    "MDBC_TURBULENCE_LAMINAR (0) or MDBC_TURBULENCE_K_EPSILON (1)",
                ))
            }
        };
        let n_layers = count(self.n_layers, "n_layers")?;
        // The update gives any field not mirrored yet its default.
        #[allow(clippy::needless_update)]
        let p = Parameters {
            dx: self.dx,
            h_over_dx: self.h_over_dx,
            n_layers: (n_layers > 0).then_some(n_layers),
            rho: self.rho,
            nu: self.nu,
            gravity: Vector::new(self.gravity_x, self.gravity_y),
            time_stepping,
            free_surface_threshold: self.free_surface_threshold,
            shift_coefficient: self.shift_coefficient,
            shift_max_fraction: self.shift_max_fraction,
            c_cut_beta: self.c_cut_beta,
            c_cut: flag(self.c_cut, "params.c_cut")?,
            c_van: flag(self.c_van, "params.c_van")?,
            first_order_mirror: flag(self.first_order_mirror, "params.first_order_mirror")?,
            mirror_includes_dummies: flag(
                self.mirror_includes_dummies,
                "params.mirror_includes_dummies",
            )?,
            volume_relaxation: self.volume_relaxation,
            ppe_tolerance: self.ppe_tolerance,
            ppe_max_iterations: count(self.ppe_max_iterations, "ppe_max_iterations")?,
            ppe_preconditioner,
            reorder_interval: count(self.reorder_interval, "reorder_interval")?,
            correction_min_eigenvalue: self.correction_min_eigenvalue,
            wall_guard: flag(self.wall_guard, "params.wall_guard")?,
            volume_error_limit: self.volume_error_limit,
            clamp_negative_pressure: flag(
                self.clamp_negative_pressure,
                "params.clamp_negative_pressure",
            )?,
            shift_velocity_coefficient: self.shift_velocity_coefficient,
            particle_collisions: flag(self.particle_collisions, "params.particle_collisions")?,
            correction_eigenvalue_floor: self.correction_eigenvalue_floor,
            collision_distance: self.collision_distance,
            damping_zone_start: self.damping_zone_start,
            damping_zone_end: self.damping_zone_end,
            damping_alpha: self.damping_alpha,
            damping_reference_dt: self.damping_reference_dt,
            remove_escaped_fluid: flag(self.remove_escaped_fluid, "params.remove_escaped_fluid")?,
            turbulence,
            turbulence_k0: self.turbulence_k0,
            turbulence_eps0: self.turbulence_eps0,
            ppe_amg_reuse: count(self.ppe_amg_reuse, "ppe_amg_reuse")?,
            ppe_ilu_blocks: count(self.ppe_ilu_blocks, "ppe_ilu_blocks")?,
            divergence_relaxation: self.divergence_relaxation,
            free_surface_interior_eigenvalue: self.free_surface_interior_eigenvalue,
            shift_velocity_correction: flag(
                self.shift_velocity_correction,
                "params.shift_velocity_correction",
            )?,
            edge_velocity_fill: self.edge_velocity_fill,
            log_law_wall_shear: flag(self.log_law_wall_shear, "params.log_law_wall_shear")?,
            free_surface_connected: flag(
                self.free_surface_connected,
                "params.free_surface_connected",
            )?,
            free_surface_depth: self.free_surface_depth,
            shift_pairing_coefficient: self.shift_pairing_coefficient,
            pressure_gradient,
            ..Parameters::default()
        };
        p.validate()
            .map_err(|e| Failure::new(MdbcStatus::InvalidParameter, e.to_string()))?;
        Ok(p)
    }
}

/// Fills `params_out` with the documented defaults (those of the Rust `Parameters::default`).
///
/// # Safety
/// `params_out` must be NULL or valid for writing one `MdbcParams`.
#[no_mangle]
pub unsafe extern "C" fn mdbc_params_init(params_out: *mut MdbcParams) -> MdbcStatus {
    guard!({
        *out(params_out, "params_out")? = MdbcParams::from(&Parameters::default());
        Ok(())
    })
}

/// `sizeof(MdbcParams)` as the library was built, to check a binding's layout against.
#[no_mangle]
pub extern "C" fn mdbc_params_size() -> usize {
    std::mem::size_of::<MdbcParams>()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_round_trip() {
        let p = Parameters::default();
        let c = MdbcParams::from(&p);
        assert_eq!(c.to_parameters().unwrap(), p);
    }
}
