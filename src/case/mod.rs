//! Case files: a whole simulation (parameters, walls, fluid, wall motions, probes, outputs, end
//! time, PPE backend) in one TOML file, and the run driver that carries it out.
//!
//! The format is documented field by field in `docs/case-format.md`. Reading is strict: an
//! unknown key, a value of the wrong type or out of range is an error that names the key and,
//! where the file has it, the line ([`CaseError`]).
//!
//! ```
//! use mdbc_isph::case::Case;
//!
//! let text = r#"
//! t_end = 0.01
//! [parameters]
//! dx = 0.05
//! [[walls]]
//! id = 1
//! points = [[0.0, 0.7], [0.0, 0.0], [1.0, 0.0], [1.0, 0.7]]
//! fluid_side = "left"
//! [[fluid]]
//! type = "rectangle"
//! min = [0.0, 0.0]
//! max = [1.0, 0.5]
//! [[probes]]
//! name = "p_bottom"
//! type = "pressure"
//! point = [0.5, 0.0]
//! "#;
//! let case = Case::parse(text, "tank.toml").unwrap();
//! let mut solver = case.build_solver().unwrap();
//! assert_eq!(solver.particles().n_fluid, 200);
//! solver.step().unwrap();
//!
//! let err = Case::parse("t_end = 1\nfoo = 2\n", "bad.toml").unwrap_err();
//! assert_eq!(err.line, Some(2));
//! assert!(err.to_string().contains("foo"));
//! ```

pub mod run;

use crate::geometry::{self, FluidRegion, FluidSide, Geometry, Wall, WallCondition, WallMotion};
use crate::math::{Real, Vector};
use crate::params::{Parameters, PpePreconditioner, PressureGradient, TimeStepping, Turbulence};
use crate::probes::{Component, NamedProbe, Probe};
use crate::solver::Solver;
use serde::{Deserialize, Serialize};
use std::fmt;
use std::path::Path;

/// A case, as read from its file. Every field is documented with its unit and default in
/// `docs/case-format.md`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Case {
    /// Name of the case (used in messages and the summary). Default: empty.
    #[serde(default)]
    pub name: String,
    /// Free text. Default: empty.
    #[serde(default)]
    pub description: String,
    /// Simulated time at which the run ends, in s (the run starts at 0). Required.
    pub t_end: Real,
    /// Solver parameters.
    #[serde(default)]
    pub parameters: CaseParameters,
    /// Pressure Poisson solver backend.
    #[serde(default)]
    pub ppe: CasePpe,
    /// Walls.
    #[serde(default)]
    pub walls: Vec<CaseWall>,
    /// Fluid regions.
    #[serde(default)]
    pub fluid: Vec<CaseFluid>,
    /// Prescribed wall motions; a wall named here moves, the others are fixed.
    #[serde(default)]
    pub motions: Vec<CaseMotion>,
    /// Probes, one CSV column each.
    #[serde(default)]
    pub probes: Vec<CaseProbe>,
    /// Output settings.
    #[serde(default)]
    pub output: CaseOutput,
}

/// How the time step is chosen.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum CaseTimeStepping {
    /// CFL-limited adaptive step.
    Adaptive,
    /// Fixed step `dt`.
    Fixed,
}

/// Preconditioner of the native PPE solver.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum CasePreconditioner {
    /// Inverse diagonal.
    Jacobi,
    /// Incomplete LU(0).
    Ilu0,
    /// Smoothed-aggregation algebraic multigrid.
    Amg,
}

/// Turbulence closure (`turbulence = "laminar"` or `"k-epsilon"`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum CaseTurbulence {
    /// No eddy viscosity.
    #[serde(rename = "laminar")]
    Laminar,
    /// The standard k-epsilon model.
    #[serde(rename = "k-epsilon")]
    KEpsilon,
}

/// Every field of [`Parameters`], flat, with its defaults (see `Parameters` for the meaning of
/// each; the time stepping is spread over `time_stepping`, `cfl`, `dt_max` and `dt`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
#[allow(missing_docs)]
pub struct CaseParameters {
    pub dx: Real,
    pub h_over_dx: Real,
    pub n_layers: Option<usize>,
    pub rho: Real,
    pub nu: Real,
    pub gravity: [Real; 2],
    pub time_stepping: CaseTimeStepping,
    pub cfl: Real,
    pub dt_max: Option<Real>,
    pub dt: Option<Real>,
    pub free_surface_threshold: Real,
    pub free_surface_interior_eigenvalue: Real,
    pub shift_coefficient: Real,
    pub shift_velocity_coefficient: Real,
    pub shift_max_fraction: Real,
    pub shift_pairing_coefficient: Real,
    pub pressure_gradient: PressureGradient,
    pub shift_velocity_correction: bool,
    pub c_cut_beta: Real,
    pub c_cut: bool,
    pub edge_velocity_fill: Real,
    pub log_law_wall_shear: bool,
    pub free_surface_connected: bool,
    pub free_surface_depth: Real,
    pub c_van: bool,
    pub first_order_mirror: bool,
    pub mirror_includes_dummies: bool,
    pub particle_collisions: bool,
    pub clamp_negative_pressure: bool,
    pub wall_guard: bool,
    pub divergence_relaxation: Real,
    pub volume_relaxation: Real,
    pub volume_error_limit: Real,
    pub ppe_tolerance: Real,
    pub ppe_max_iterations: usize,
    pub ppe_preconditioner: CasePreconditioner,
    pub ppe_amg_reuse: usize,
    pub ppe_ilu_blocks: usize,
    pub reorder_interval: usize,
    pub correction_min_eigenvalue: Real,
    pub correction_eigenvalue_floor: Real,
    pub collision_distance: Real,
    pub damping_zone_start: Real,
    pub damping_zone_end: Real,
    pub damping_alpha: Real,
    pub damping_reference_dt: Real,
    pub remove_escaped_fluid: bool,
    pub turbulence: CaseTurbulence,
    pub turbulence_k0: Real,
    pub turbulence_eps0: Real,
}

impl Default for CaseParameters {
    fn default() -> Self {
        Self::from_parameters(&Parameters::default())
    }
}

impl CaseParameters {
    /// The case form of `p`.
    pub fn from_parameters(p: &Parameters) -> Self {
        let (time_stepping, cfl, dt_max, dt) = match p.time_stepping {
            TimeStepping::Adaptive { cfl, dt_max } => {
                (CaseTimeStepping::Adaptive, cfl, dt_max, None)
            }
            TimeStepping::Fixed(dt) => (CaseTimeStepping::Fixed, 0.1, None, Some(dt)),
        };
        // Exhaustive destructuring: a new field of `Parameters` fails to compile here until the
        // case format has it too.
        let Parameters {
            dx,
            h_over_dx,
            n_layers,
            rho,
            nu,
            gravity,
            time_stepping: _,
            free_surface_threshold,
            free_surface_interior_eigenvalue,
            shift_coefficient,
            shift_velocity_coefficient,
            shift_max_fraction,
            shift_pairing_coefficient,
            pressure_gradient,
            shift_velocity_correction,
            c_cut_beta,
            c_cut,
            edge_velocity_fill,
            log_law_wall_shear,
            free_surface_connected,
            free_surface_depth,
            c_van,
            first_order_mirror,
            mirror_includes_dummies,
            particle_collisions,
            clamp_negative_pressure,
            wall_guard,
            divergence_relaxation,
            volume_relaxation,
            volume_error_limit,
            ppe_tolerance,
            ppe_max_iterations,
            ppe_preconditioner,
            ppe_amg_reuse,
            ppe_ilu_blocks,
            reorder_interval,
            correction_min_eigenvalue,
            correction_eigenvalue_floor,
            collision_distance,
            damping_zone_start,
            damping_zone_end,
            damping_alpha,
            damping_reference_dt,
            remove_escaped_fluid,
            turbulence,
            turbulence_k0,
            turbulence_eps0,
        } = p.clone();
        Self {
            dx,
            h_over_dx,
            n_layers,
            rho,
            nu,
            gravity: [gravity.x, gravity.y],
            time_stepping,
            cfl,
            dt_max,
            dt,
            free_surface_threshold,
            free_surface_interior_eigenvalue,
            shift_coefficient,
            shift_velocity_coefficient,
            shift_max_fraction,
            shift_pairing_coefficient,
            pressure_gradient,
            shift_velocity_correction,
            c_cut_beta,
            c_cut,
            edge_velocity_fill,
            log_law_wall_shear,
            free_surface_connected,
            free_surface_depth,
            c_van,
            first_order_mirror,
            mirror_includes_dummies,
            particle_collisions,
            clamp_negative_pressure,
            wall_guard,
            divergence_relaxation,
            volume_relaxation,
            volume_error_limit,
            ppe_tolerance,
            ppe_max_iterations,
            ppe_preconditioner: match ppe_preconditioner {
                PpePreconditioner::Jacobi => CasePreconditioner::Jacobi,
                PpePreconditioner::Ilu0 => CasePreconditioner::Ilu0,
                PpePreconditioner::Amg => CasePreconditioner::Amg,
            },
            ppe_amg_reuse,
            ppe_ilu_blocks,
            reorder_interval,
            correction_min_eigenvalue,
            correction_eigenvalue_floor,
            collision_distance,
            damping_zone_start,
            damping_zone_end,
            damping_alpha,
            damping_reference_dt,
            remove_escaped_fluid,
            turbulence: match turbulence {
                Turbulence::Laminar => CaseTurbulence::Laminar,
                Turbulence::KEpsilon => CaseTurbulence::KEpsilon,
            },
            turbulence_k0,
            turbulence_eps0,
        }
    }

    /// The solver parameters, validated; an error names the offending key (relative to
    /// `[parameters]`) and says why.
    pub fn to_parameters(&self) -> Result<Parameters, (String, String)> {
        let time_stepping = match self.time_stepping {
            CaseTimeStepping::Adaptive => {
                if self.dt.is_some() {
                    return Err((
                        "dt".into(),
                        "`dt` applies to time_stepping = \"fixed\" only".into(),
                    ));
                }
                TimeStepping::Adaptive {
                    cfl: self.cfl,
                    dt_max: self.dt_max,
                }
            }
            CaseTimeStepping::Fixed => {
                if self.dt_max.is_some() {
                    return Err((
                        "dt_max".into(),
                        "`dt_max` applies to time_stepping = \"adaptive\" only".into(),
                    ));
                }
                TimeStepping::Fixed(self.dt.ok_or_else(|| {
                    (
                        "dt".into(),
                        "time_stepping = \"fixed\" needs the step `dt` in s".to_string(),
                    )
                })?)
            }
        };
        let p = Parameters {
            dx: self.dx,
            h_over_dx: self.h_over_dx,
            n_layers: self.n_layers,
            rho: self.rho,
            nu: self.nu,
            gravity: Vector::new(self.gravity[0], self.gravity[1]),
            time_stepping,
            free_surface_threshold: self.free_surface_threshold,
            free_surface_interior_eigenvalue: self.free_surface_interior_eigenvalue,
            shift_coefficient: self.shift_coefficient,
            shift_velocity_coefficient: self.shift_velocity_coefficient,
            shift_max_fraction: self.shift_max_fraction,
            shift_pairing_coefficient: self.shift_pairing_coefficient,
            pressure_gradient: self.pressure_gradient,
            shift_velocity_correction: self.shift_velocity_correction,
            c_cut_beta: self.c_cut_beta,
            c_cut: self.c_cut,
            edge_velocity_fill: self.edge_velocity_fill,
            log_law_wall_shear: self.log_law_wall_shear,
            free_surface_connected: self.free_surface_connected,
            free_surface_depth: self.free_surface_depth,
            c_van: self.c_van,
            first_order_mirror: self.first_order_mirror,
            mirror_includes_dummies: self.mirror_includes_dummies,
            particle_collisions: self.particle_collisions,
            clamp_negative_pressure: self.clamp_negative_pressure,
            wall_guard: self.wall_guard,
            divergence_relaxation: self.divergence_relaxation,
            volume_relaxation: self.volume_relaxation,
            volume_error_limit: self.volume_error_limit,
            ppe_tolerance: self.ppe_tolerance,
            ppe_max_iterations: self.ppe_max_iterations,
            ppe_amg_reuse: self.ppe_amg_reuse,
            ppe_ilu_blocks: self.ppe_ilu_blocks,
            ppe_preconditioner: match self.ppe_preconditioner {
                CasePreconditioner::Jacobi => PpePreconditioner::Jacobi,
                CasePreconditioner::Ilu0 => PpePreconditioner::Ilu0,
                CasePreconditioner::Amg => PpePreconditioner::Amg,
            },
            reorder_interval: self.reorder_interval,
            correction_min_eigenvalue: self.correction_min_eigenvalue,
            correction_eigenvalue_floor: self.correction_eigenvalue_floor,
            collision_distance: self.collision_distance,
            damping_zone_start: self.damping_zone_start,
            damping_zone_end: self.damping_zone_end,
            damping_alpha: self.damping_alpha,
            damping_reference_dt: self.damping_reference_dt,
            remove_escaped_fluid: self.remove_escaped_fluid,
            turbulence: match self.turbulence {
                CaseTurbulence::Laminar => Turbulence::Laminar,
                CaseTurbulence::KEpsilon => Turbulence::KEpsilon,
            },
            turbulence_k0: self.turbulence_k0,
            turbulence_eps0: self.turbulence_eps0,
        };
        p.validate().map_err(|e| {
            // `time_stepping.cfl` and friends are flat keys in the case file.
            let key = e.name.strip_prefix("time_stepping.").unwrap_or(e.name);
            (key.to_string(), format!("= {}: {}", e.value, e.reason))
        })?;
        Ok(p)
    }
}

/// The PPE solver backend.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum CaseBackend {
    /// The built-in BiCGStab.
    Native,
    /// PETSc KSP (builds with the `petsc` feature).
    Petsc,
}

/// `[ppe]`: which linear solver solves the pressure Poisson equation.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct CasePpe {
    /// Backend. Default native.
    pub backend: CaseBackend,
    /// PETSc options string (petsc only). Default empty.
    pub petsc_options: String,
}

impl Default for CasePpe {
    fn default() -> Self {
        Self {
            backend: CaseBackend::Native,
            petsc_options: String::new(),
        }
    }
}

/// Which side of a wall the fluid is on, looking along the wall.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum CaseSide {
    /// On the left.
    Left,
    /// On the right.
    Right,
}

/// The wall's velocity condition.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum CaseCondition {
    /// No-slip.
    #[default]
    NoSlip,
    /// Free-slip.
    FreeSlip,
}

/// `[[walls]]`: a polyline.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CaseWall {
    /// Unique id (used by motions and wall-force probes).
    pub id: u32,
    /// Vertices `[x, y]` in m.
    pub points: Vec<[Real; 2]>,
    /// Whether the last vertex joins the first. Default false.
    #[serde(default)]
    pub closed: bool,
    /// Side of the fluid. Required.
    pub fluid_side: CaseSide,
    /// Velocity condition. Default no-slip.
    #[serde(default)]
    pub condition: CaseCondition,
}

/// `[[fluid]]`: a region filled with fluid particles.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "type", rename_all = "kebab-case", deny_unknown_fields)]
pub enum CaseFluid {
    /// An axis-aligned rectangle.
    Rectangle {
        /// Lower-left corner `[x, y]` in m.
        min: [Real; 2],
        /// Upper-right corner `[x, y]` in m.
        max: [Real; 2],
    },
    /// A simple polygon.
    Polygon {
        /// Vertices `[x, y]` in m.
        points: Vec<[Real; 2]>,
    },
}

/// `[[motions]]`: the velocity of a moving wall as a function of time.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "type", rename_all = "kebab-case", deny_unknown_fields)]
pub enum CaseMotion {
    /// A constant velocity between `start` and `stop`, zero outside.
    Constant {
        /// Wall id.
        wall: u32,
        /// Velocity `[u, v]` in m/s.
        velocity: [Real; 2],
        /// Start time in s. Default 0.
        #[serde(default)]
        start: Real,
        /// Stop time in s. Default: never.
        #[serde(default)]
        stop: Option<Real>,
    },
    /// Velocities at given times, interpolated linearly; before the first time the first
    /// velocity, after the last the last one.
    Table {
        /// Times in s, increasing.
        t: Vec<Real>,
        /// Wall id.
        wall: u32,
        /// Velocities `[u, v]` in m/s, one per time.
        velocity: Vec<[Real; 2]>,
    },
    /// A sinusoidal displacement `r(t) amplitude sin(2 pi t / period + phase)`, `r` ramping
    /// linearly from 0 to 1 over `ramp` s; the wall's velocity is its derivative.
    Sine {
        /// Wall id.
        wall: u32,
        /// Displacement amplitude `[ax, ay]` in m.
        amplitude: [Real; 2],
        /// Period in s.
        period: Real,
        /// Phase in rad. Default 0.
        #[serde(default)]
        phase: Real,
        /// Ramp-up time in s. Default 0 (none).
        #[serde(default)]
        ramp: Real,
    },
    /// A piston wave maker for regular waves by linear theory (paper Eq. 24-26, the stroke from
    /// Dean & Dalrymple's transfer function, see [`crate::waves`]): the wall moves along
    /// `direction` by `x(t) = r(t) S (1 - cos(omega t)) / 2` (so over `[0, S]`, never behind its
    /// start, with `order = 1`), `r` rising as `(1 - cos(pi t / ramp)) / 2` over `ramp` s; the
    /// velocity is the derivative of `x`. Exactly one of `wavelength` and `period` is given; gravity is
    /// [`crate::waves::G`]. With `order = 2` the paddle also makes Madsen's (1971) second-order
    /// motion, which cancels the free second harmonic of linear generation
    /// ([`crate::waves::PistonWaveMaker::with_second_order`]).
    Piston {
        /// Wall id.
        wall: u32,
        /// Target wave height `H` in m.
        wave_height: Real,
        /// Still-water depth at the paddle in m.
        depth: Real,
        /// Wavelength in m.
        #[serde(default)]
        wavelength: Option<Real>,
        /// Period in s.
        #[serde(default)]
        period: Option<Real>,
        /// Ramp-up time in s. Default 0 (none).
        #[serde(default)]
        ramp: Real,
        /// Direction of the stroke (normalised). Default `[1, 0]`.
        #[serde(default = "default_direction")]
        direction: [Real; 2],
        /// Order of the wave-maker theory: 1 (linear, the paper's Eq. 24-26) or 2 (Madsen's
        /// second-order correction added). Default 1.
        #[serde(default = "default_order")]
        order: u32,
    },
    /// A paddle following a position record `x(t)` along `direction`: velocity the slope of the
    /// piecewise-linear interpolant, at rest before the first and after the last sample (for
    /// irregular or measured motions).
    Paddle {
        /// Wall id.
        wall: u32,
        /// Times in s, increasing.
        t: Vec<Real>,
        /// Paddle positions in m, one per time (relative to any fixed origin).
        x: Vec<Real>,
        /// Direction of the stroke (normalised). Default `[1, 0]`.
        #[serde(default = "default_direction")]
        direction: [Real; 2],
    },
}

fn default_direction() -> [Real; 2] {
    [1.0, 0.0]
}

fn default_order() -> u32 {
    1
}

impl CaseMotion {
    /// The wave maker of a `piston` motion (`None` for the other kinds).
    ///
    /// # Errors
    ///
    /// A message when its inputs are invalid (as validation reports them).
    pub fn piston(&self) -> Result<Option<crate::waves::PistonWaveMaker>, String> {
        use crate::waves::{PistonWaveMaker, G};
        let CaseMotion::Piston {
            wave_height,
            depth,
            wavelength,
            period,
            ramp,
            order,
            ..
        } = self
        else {
            return Ok(None);
        };
        let m = match (wavelength, period) {
            (Some(l), None) => PistonWaveMaker::from_wavelength(*wave_height, *l, *depth, *ramp, G),
            (None, Some(t)) => PistonWaveMaker::from_period(*wave_height, *t, *depth, *ramp, G),
            _ => return Err("give exactly one of `wavelength` and `period`".to_string()),
        }
        .and_then(|m| m.with_order(i64::from(*order)));
        m.map(Some).map_err(|e| e.to_string())
    }

    /// The wall id it moves.
    pub fn wall(&self) -> u32 {
        match self {
            CaseMotion::Constant { wall, .. }
            | CaseMotion::Table { wall, .. }
            | CaseMotion::Sine { wall, .. }
            | CaseMotion::Piston { wall, .. }
            | CaseMotion::Paddle { wall, .. } => *wall,
        }
    }

    /// The wall velocity at time `t` (s), in m/s.
    pub fn velocity(&self, t: Real) -> Vector {
        let v = |a: &[Real; 2]| Vector::new(a[0], a[1]);
        match self {
            CaseMotion::Constant {
                velocity,
                start,
                stop,
                ..
            } => {
                if t >= *start && stop.map_or(true, |s| t < s) {
                    v(velocity)
                } else {
                    Vector::zeros()
                }
            }
            CaseMotion::Table {
                t: times, velocity, ..
            } => {
                let k = times.partition_point(|&ti| ti <= t);
                if k == 0 {
                    v(&velocity[0])
                } else if k == times.len() {
                    v(&velocity[k - 1])
                } else {
                    let s = (t - times[k - 1]) / (times[k] - times[k - 1]);
                    v(&velocity[k - 1]) * (1.0 - s) + v(&velocity[k]) * s
                }
            }
            CaseMotion::Sine {
                amplitude,
                period,
                phase,
                ramp,
                ..
            } => {
                let w = 2.0 * std::f64::consts::PI / period;
                let arg = w * t + phase;
                let (r, dr) = if *ramp > 0.0 && t < *ramp {
                    (t.max(0.0) / ramp, if t >= 0.0 { 1.0 / ramp } else { 0.0 })
                } else {
                    (1.0, 0.0)
                };
                v(amplitude) * (dr * arg.sin() + r * w * arg.cos())
            }
            CaseMotion::Piston { direction, .. } => match self.piston() {
                Ok(Some(m)) => unit(direction) * m.velocity(t),
                _ => Vector::zeros(),
            },
            CaseMotion::Paddle {
                t: times,
                x,
                direction,
                ..
            } => match crate::waves::PaddleSeries::new(times.clone(), x.clone()) {
                Ok(p) => unit(direction) * p.velocity(t),
                Err(_) => Vector::zeros(),
            },
        }
    }
}

/// `d` normalised (zero for a zero vector).
fn unit(d: &[Real; 2]) -> Vector {
    let v = Vector::new(d[0], d[1]);
    let n = v.norm();
    if n > 0.0 {
        v / n
    } else {
        Vector::zeros()
    }
}

/// `[[probes]]`: a named probe, one CSV column (see [`crate::probes`]).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "type", rename_all = "kebab-case", deny_unknown_fields)]
pub enum CaseProbe {
    /// Pressure in Pa.
    Pressure {
        /// Column name.
        name: String,
        /// Sensor centre `[x, y]` in m.
        point: [Real; 2],
        /// Sensor diameter in m. Default 0 (a point).
        #[serde(default)]
        size: Real,
        /// Direction of the sensor face. Default `[0, 1]`.
        #[serde(default = "vertical")]
        along: [Real; 2],
    },
    /// Free-surface elevation (y) in m.
    Elevation {
        /// Column name.
        name: String,
        /// Horizontal position in m.
        x: Real,
    },
    /// Surge-front position (x) in m.
    Front {
        /// Column name.
        name: String,
        /// Floor height in m. Default 0.
        #[serde(default)]
        floor: Real,
        /// Band thickness in m. Default `2 dx`.
        #[serde(default)]
        band: Option<Real>,
        /// Largest connecting gap in m. Default `2 dx`.
        #[serde(default)]
        gap: Option<Real>,
        /// Start (reservoir) x in m. Default: the first particle.
        #[serde(default)]
        from: Option<Real>,
    },
    /// One component of the fluid velocity at a point, in m/s (the Shepard average of the fluid
    /// particles within a kernel support); several at one x make a profile.
    Velocity {
        /// Column name.
        name: String,
        /// Where, `[x, y]` in m.
        point: [Real; 2],
        /// `"x"` or `"y"`.
        component: Component,
    },
    /// One component of the force per unit width on a wall, in N/m.
    WallForce {
        /// Column name.
        name: String,
        /// Wall id.
        wall: u32,
        /// `"x"` or `"y"`.
        component: Component,
    },
}

fn vertical() -> [Real; 2] {
    [0.0, 1.0]
}

impl CaseProbe {
    /// The column name.
    pub fn name(&self) -> &str {
        match self {
            CaseProbe::Pressure { name, .. }
            | CaseProbe::Elevation { name, .. }
            | CaseProbe::Front { name, .. }
            | CaseProbe::Velocity { name, .. }
            | CaseProbe::WallForce { name, .. } => name,
        }
    }

    /// The library probe.
    pub fn to_probe(&self) -> NamedProbe {
        let v = |a: &[Real; 2]| Vector::new(a[0], a[1]);
        let probe = match self {
            CaseProbe::Pressure {
                point, size, along, ..
            } => Probe::Pressure {
                point: v(point),
                size: *size,
                along: v(along),
            },
            CaseProbe::Elevation { x, .. } => Probe::Elevation { x: *x },
            CaseProbe::Front {
                floor,
                band,
                gap,
                from,
                ..
            } => Probe::Front {
                floor: *floor,
                band: *band,
                gap: *gap,
                from: *from,
            },
            CaseProbe::Velocity {
                point, component, ..
            } => Probe::Velocity {
                point: v(point),
                component: *component,
            },
            CaseProbe::WallForce {
                wall, component, ..
            } => Probe::WallForce {
                wall: *wall,
                component: *component,
            },
        };
        NamedProbe::new(self.name(), probe)
    }
}

/// Format of the particle frames.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum FrameFormat {
    /// VTK XML PolyData frames and a `.pvd` collection.
    Vtk,
    /// One HDF5 file (builds with the `hdf5` feature).
    Hdf5,
}

/// `[output]`: what the run writes, and when.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct CaseOutput {
    /// Time between particle frames in s; 0 writes the first and last frame only. Default 0.1.
    pub frame_interval: Real,
    /// Frame format. Default vtk.
    pub format: FrameFormat,
    /// Time between probe rows in s; 0 samples after every step. Default 0.
    pub probe_interval: Real,
    /// Time between checkpoints in s; 0 writes none. Default 0.
    pub checkpoint_interval: Real,
    /// Checkpoint files kept (the latest ones); 0 keeps all. Default 2.
    pub checkpoint_keep: usize,
}

impl Default for CaseOutput {
    fn default() -> Self {
        Self {
            frame_interval: 0.1,
            format: FrameFormat::Vtk,
            probe_interval: 0.0,
            checkpoint_interval: 0.0,
            checkpoint_keep: 2,
        }
    }
}

/// A case that could not be read: where and why.
#[derive(Clone, Debug, PartialEq)]
pub struct CaseError {
    /// The file (or other source) it came from.
    pub source: String,
    /// Line (1-based) in the case text, where known.
    pub line: Option<u32>,
    /// Column (1-based), where known.
    pub column: Option<u32>,
    /// The key concerned, dotted (`parameters.dx`, `probes.2.x`), where known.
    pub key: Option<String>,
    /// The `--set KEY=VALUE` override the error comes from, if any.
    pub from_override: Option<String>,
    /// What is wrong.
    pub message: String,
}

impl fmt::Display for CaseError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.source)?;
        if let Some(o) = &self.from_override {
            write!(f, ": in `--set {o}`")?;
        } else if let Some(l) = self.line {
            write!(f, ":{l}")?;
            if let Some(c) = self.column {
                write!(f, ":{c}")?;
            }
        }
        write!(f, ": ")?;
        if let Some(k) = &self.key {
            if !self.message.contains(&format!("`{k}`")) {
                write!(f, "`{k}`")?;
                if !self.message.starts_with('=') {
                    write!(f, ":")?;
                }
                write!(f, " ")?;
            }
        }
        write!(f, "{}", self.message)
    }
}

impl std::error::Error for CaseError {}

/// One `--set KEY=VALUE` override: a dotted key (`parameters.dx`, `probes.0.x`) and a TOML
/// value (a bare word that is not valid TOML is taken as a string).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Override {
    /// Dotted key.
    pub key: String,
    /// Value as written.
    pub value: String,
}

impl Override {
    /// Parses `KEY=VALUE`.
    pub fn parse(s: &str) -> Result<Self, String> {
        let (k, v) = s
            .split_once('=')
            .ok_or_else(|| format!("`{s}`: expected KEY=VALUE"))?;
        let key = k.trim();
        if key.is_empty() || key.split('.').any(|p| p.trim().is_empty()) {
            return Err(format!("`{s}`: the key is empty or has an empty part"));
        }
        Ok(Self {
            key: key.to_string(),
            value: v.trim().to_string(),
        })
    }

    /// A key and value.
    pub fn new(key: impl Into<String>, value: impl Into<String>) -> Self {
        Self {
            key: key.into(),
            value: value.into(),
        }
    }
}

impl fmt::Display for Override {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}={}", self.key, self.value)
    }
}

/// 1-based line and column of byte `offset` in `text`.
fn line_column(text: &str, offset: usize) -> (u32, u32) {
    let offset = offset.min(text.len());
    let before = &text[..offset];
    let line = before.matches('\n').count() + 1;
    let col = before.rfind('\n').map_or(offset, |i| offset - i - 1) + 1;
    let clamp = |v: usize| u32::try_from(v).unwrap_or(u32::MAX);
    (clamp(line), clamp(col))
}

/// Byte span of the value at a dotted key path in a TOML text (`None` where absent).
fn span_of(text: &str, key: &str) -> Option<std::ops::Range<usize>> {
    use toml::de::{DeTable, DeValue};
    let root = DeTable::parse(text).ok()?;
    let mut span = root.span();
    let mut value: Option<&DeValue<'_>> = None;
    let mut table: Option<&DeTable<'_>> = Some(root.get_ref());
    for part in key.split('.') {
        let next = if let Ok(i) = part.parse::<usize>() {
            match value {
                Some(DeValue::Array(a)) => a.get(i),
                _ => None,
            }
        } else {
            table.and_then(|t| t.get(part))
        }?;
        span = next.span();
        value = Some(next.get_ref());
        table = match next.get_ref() {
            DeValue::Table(t) => Some(t),
            _ => None,
        };
    }
    Some(span)
}

impl Case {
    /// Reads a case from TOML text; `source` names it in errors (a file name).
    pub fn parse(text: &str, source: &str) -> Result<Self, CaseError> {
        Self::parse_with(text, source, &[])
    }

    /// Reads a case from TOML text after applying `overrides` (see [`Case::apply_overrides`]).
    pub fn parse_with_overrides(
        text: &str,
        source: &str,
        overrides: &[Override],
    ) -> Result<(Self, String), CaseError> {
        let as_run = Self::apply_overrides(text, source, overrides)?;
        let case = Self::parse_with(&as_run, source, overrides)?;
        Ok((case, as_run))
    }

    /// Reads the case file at `path` with `overrides`; returns the case and its text as run
    /// (the file with the overrides applied, comments kept).
    pub fn load(path: &Path, overrides: &[Override]) -> Result<(Self, String), CaseError> {
        let source = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|e| CaseError {
            source: source.clone(),
            line: None,
            column: None,
            key: None,
            from_override: None,
            message: format!("cannot read the case file: {e}"),
        })?;
        Self::parse_with_overrides(&text, &source, overrides)
    }

    /// Applies `--set` overrides to TOML text, keeping its comments and layout: each dotted key
    /// (numeric parts index arrays of tables and arrays, missing tables are created) gets the
    /// value, parsed as TOML (a bare word that is not valid TOML is taken as a string).
    pub fn apply_overrides(
        text: &str,
        source: &str,
        overrides: &[Override],
    ) -> Result<String, CaseError> {
        if overrides.is_empty() {
            return Ok(text.to_string());
        }
        let mut doc: toml_edit::DocumentMut = text.parse().map_err(|e: toml_edit::TomlError| {
            let (line, column) = e.span().map_or((None, None), |s| {
                let (l, c) = line_column(text, s.start);
                (Some(l), Some(c))
            });
            CaseError {
                source: source.to_string(),
                line,
                column,
                key: None,
                from_override: None,
                message: first_line(e.message()),
            }
        })?;
        for o in overrides {
            set_dotted(&mut doc, o).map_err(|message| CaseError {
                source: source.to_string(),
                line: None,
                column: None,
                key: Some(o.key.clone()),
                from_override: Some(o.to_string()),
                message,
            })?;
        }
        Ok(doc.to_string())
    }

    fn parse_with(text: &str, source: &str, overrides: &[Override]) -> Result<Self, CaseError> {
        let error = |span: Option<std::ops::Range<usize>>, key: Option<String>, message: String| {
            let (line, column) = span.as_ref().map_or((None, None), |s| {
                let (l, c) = line_column(text, s.start);
                (Some(l), Some(c))
            });
            // An error on the line of an overridden value comes from that override.
            let from_override = line.and_then(|l| {
                overrides.iter().find_map(|o| {
                    let s = span_of(text, &o.key)?;
                    (line_column(text, s.start).0 == l).then(|| o.to_string())
                })
            });
            CaseError {
                source: source.to_string(),
                line,
                column,
                key,
                from_override,
                message,
            }
        };
        let case: Case = toml::from_str(text).map_err(|e| {
            let message = first_line(e.message());
            error(refine_span(text, e.span(), &message), None, message)
        })?;
        case.check().map_err(|(key, message)| {
            let span = span_of(text, &key).or_else(|| {
                // A missing key with a default: point at its table where it exists.
                let parent = key.rsplit_once('.').map(|(p, _)| p)?;
                span_of(text, parent)
            });
            error(span, Some(key), message)
        })?;
        Ok(case)
    }

    /// Checks every value that the format's types do not; an error names the dotted key.
    pub fn check(&self) -> Result<(), (String, String)> {
        let err = |key: String, m: &str| Err((key, m.to_string()));
        if !(self.t_end.is_finite() && self.t_end > 0.0) {
            return Err((
                "t_end".into(),
                format!(
                    "= {} s ends before the run starts (t = 0 s): must be finite and > 0",
                    self.t_end
                ),
            ));
        }
        self.parameters
            .to_parameters()
            .map_err(|(k, m)| (format!("parameters.{k}"), m))?;
        let finite2 = |a: &[Real; 2]| a[0].is_finite() && a[1].is_finite();
        for (i, w) in self.walls.iter().enumerate() {
            if !w.points.iter().all(finite2) {
                return err(format!("walls.{i}.points"), "a coordinate is not finite");
            }
            if self.walls[..i].iter().any(|v| v.id == w.id) {
                return err(format!("walls.{i}.id"), "is used by another wall");
            }
        }
        for (i, f) in self.fluid.iter().enumerate() {
            let ok = match f {
                CaseFluid::Rectangle { min, max } => {
                    finite2(min) && finite2(max) && min[0] < max[0] && min[1] < max[1]
                }
                CaseFluid::Polygon { points } => points.len() >= 3 && points.iter().all(finite2),
            };
            if !ok {
                return err(
                    format!("fluid.{i}"),
                    "must be a rectangle with min < max or a polygon of at least 3 points, finite",
                );
            }
        }
        for (i, m) in self.motions.iter().enumerate() {
            let key = |k: &str| format!("motions.{i}.{k}");
            if !self.walls.iter().any(|w| w.id == m.wall()) {
                return err(key("wall"), "names no wall of the case");
            }
            if self.motions[..i].iter().any(|n| n.wall() == m.wall()) {
                return err(key("wall"), "the wall already has a motion");
            }
            match m {
                CaseMotion::Constant {
                    velocity,
                    start,
                    stop,
                    ..
                } => {
                    if !finite2(velocity) || !start.is_finite() {
                        return err(key("velocity"), "must be finite");
                    }
                    if stop.is_some_and(|s| !(s > *start)) {
                        return err(key("stop"), "must be after `start`");
                    }
                }
                CaseMotion::Table { t, velocity, .. } => {
                    if t.is_empty() || t.len() != velocity.len() {
                        return err(key("velocity"), "needs one velocity per time, at least one");
                    }
                    if !t.iter().all(|x| x.is_finite()) || !t.windows(2).all(|w| w[1] > w[0]) {
                        return err(key("t"), "times must be finite and increasing");
                    }
                    if !velocity.iter().all(finite2) {
                        return err(key("velocity"), "must be finite");
                    }
                }
                CaseMotion::Sine {
                    amplitude,
                    period,
                    phase,
                    ramp,
                    ..
                } => {
                    if !finite2(amplitude) || !phase.is_finite() {
                        return err(key("amplitude"), "amplitude and phase must be finite");
                    }
                    if !(period.is_finite() && *period > 0.0) {
                        return err(key("period"), "must be finite and > 0");
                    }
                    if !(ramp.is_finite() && *ramp >= 0.0) {
                        return err(key("ramp"), "must be finite and >= 0");
                    }
                }
                CaseMotion::Piston {
                    direction, order, ..
                } => {
                    if !finite2(direction) || unit(direction) == Vector::zeros() {
                        return err(key("direction"), "must be finite and non-zero");
                    }
                    if !(1..=2).contains(order) {
                        return err(
                            key("order"),
                            "must be 1 (linear) or 2 (Madsen's second order)",
                        );
                    }
                    if let Err(e) = m.piston() {
                        return err(key("wave_height"), &e);
                    }
                }
                CaseMotion::Paddle {
                    t, x, direction, ..
                } => {
                    if !finite2(direction) || unit(direction) == Vector::zeros() {
                        return err(key("direction"), "must be finite and non-zero");
                    }
                    if let Err(e) = crate::waves::PaddleSeries::new(t.clone(), x.clone()) {
                        return err(key("x"), &e.to_string());
                    }
                }
            }
        }
        for (i, p) in self.probes.iter().enumerate() {
            let name = p.name();
            if name.is_empty() || name.contains([',', '"', '\n', '\r']) || name == "t" {
                return err(
                    format!("probes.{i}.name"),
                    "must be non-empty, not `t`, and hold no comma, quote or line break",
                );
            }
            if self.probes[..i].iter().any(|q| q.name() == name) {
                return Err((
                    format!("probes.{i}.name"),
                    format!("`{name}` is used by another probe"),
                ));
            }
            match p {
                CaseProbe::Pressure {
                    point, size, along, ..
                } => {
                    if !finite2(point) {
                        return err(format!("probes.{i}.point"), "must be finite");
                    }
                    if !(size.is_finite() && *size >= 0.0) {
                        return err(format!("probes.{i}.size"), "must be finite and >= 0");
                    }
                    if !finite2(along) || along[0] == 0.0 && along[1] == 0.0 {
                        return err(format!("probes.{i}.along"), "must be a non-zero vector");
                    }
                }
                CaseProbe::Elevation { x, .. } => {
                    if !x.is_finite() {
                        return err(format!("probes.{i}.x"), "must be finite");
                    }
                }
                CaseProbe::Front {
                    floor,
                    band,
                    gap,
                    from,
                    ..
                } => {
                    if !floor.is_finite() || from.is_some_and(|f| !f.is_finite()) {
                        return err(format!("probes.{i}.floor"), "floor and from must be finite");
                    }
                    if band.is_some_and(|b| !(b.is_finite() && b > 0.0)) {
                        return err(format!("probes.{i}.band"), "must be finite and > 0");
                    }
                    if gap.is_some_and(|b| !(b.is_finite() && b > 0.0)) {
                        return err(format!("probes.{i}.gap"), "must be finite and > 0");
                    }
                }
                CaseProbe::Velocity { point, .. } => {
                    if !finite2(point) {
                        return err(format!("probes.{i}.point"), "must be finite");
                    }
                }
                CaseProbe::WallForce { wall, .. } => {
                    if !self.walls.iter().any(|w| w.id == *wall) {
                        return err(format!("probes.{i}.wall"), "names no wall of the case");
                    }
                }
            }
        }
        let o = &self.output;
        for (k, v) in [
            ("frame_interval", o.frame_interval),
            ("probe_interval", o.probe_interval),
            ("checkpoint_interval", o.checkpoint_interval),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err((
                    format!("output.{k}"),
                    format!("= {v}: must be finite and >= 0"),
                ));
            }
        }
        if self.ppe.backend == CaseBackend::Native && !self.ppe.petsc_options.trim().is_empty() {
            return err(
                "ppe.petsc_options".into(),
                "applies to backend = \"petsc\" only",
            );
        }
        Ok(())
    }

    /// The solver parameters, validated; the error names the key and says why.
    pub fn parameters(&self) -> Result<Parameters, String> {
        self.parameters
            .to_parameters()
            .map_err(|(k, m)| format!("`parameters.{k}` {m}"))
    }

    /// The geometry: walls (moving when a motion names them) and fluid regions.
    pub fn geometry(&self) -> Geometry {
        let v = |a: &[Real; 2]| Vector::new(a[0], a[1]);
        Geometry {
            walls: self
                .walls
                .iter()
                .map(|w| Wall {
                    id: w.id,
                    points: w.points.iter().map(v).collect(),
                    closed: w.closed,
                    fluid_side: match w.fluid_side {
                        CaseSide::Left => FluidSide::Left,
                        CaseSide::Right => FluidSide::Right,
                    },
                    condition: match w.condition {
                        CaseCondition::NoSlip => WallCondition::NoSlip,
                        CaseCondition::FreeSlip => WallCondition::FreeSlip,
                    },
                    motion: if self.motions.iter().any(|m| m.wall() == w.id) {
                        WallMotion::Prescribed
                    } else {
                        WallMotion::Fixed
                    },
                })
                .collect(),
            fluid_regions: self
                .fluid
                .iter()
                .map(|f| match f {
                    CaseFluid::Rectangle { min, max } => FluidRegion::Rectangle {
                        min: v(min),
                        max: v(max),
                    },
                    CaseFluid::Polygon { points } => {
                        FluidRegion::Polygon(points.iter().map(v).collect())
                    }
                })
                .collect(),
            ..Geometry::default()
        }
    }

    /// The probes, in column order.
    pub fn probes(&self) -> Vec<NamedProbe> {
        self.probes.iter().map(CaseProbe::to_probe).collect()
    }

    /// Generates the particles of the geometry with the case's `dx` and dummy layers, as the
    /// solver does. The error is one line.
    pub fn generate(&self) -> Result<geometry::GeneratedParticles, String> {
        let p = self.parameters()?;
        let options = geometry::GeometryOptions {
            n_layers: p.layers(),
            ..geometry::GeometryOptions::default()
        };
        geometry::generate(&self.geometry(), p.dx, &options).map_err(|e| e.to_string())
    }

    /// Builds the solver: parameters, geometry and the PPE backend
    /// ([`crate::linsolve::backend_by_name`]). The error is one line.
    pub fn build_solver(&self) -> Result<Solver, String> {
        let params = self.parameters()?;
        let mut solver =
            Solver::new(params.clone(), &self.geometry()).map_err(|e| e.to_string())?;
        let backend = match self.ppe.backend {
            CaseBackend::Native => "native",
            CaseBackend::Petsc => "petsc",
        };
        let linear = crate::linsolve::backend_by_name(backend, &self.ppe.petsc_options, &params)
            .map_err(|e| format!("PPE backend `{backend}`: {e}"))?;
        solver.set_linear_solver(linear);
        Ok(solver)
    }

    /// The case with what a resumed run may change set aside (`t_end`, and the checkpoint
    /// interval and count, which do not change the solution), as JSON: a run resumes only a
    /// checkpoint written by a case that agrees on this.
    pub fn resume_key(&self) -> serde_json::Value {
        let mut c = self.clone();
        c.t_end = 0.0;
        c.output.checkpoint_interval = 0.0;
        c.output.checkpoint_keep = 0;
        serde_json::to_value(&c).unwrap_or(serde_json::Value::Null)
    }
}

/// Narrows the span of an "unknown field" error to the line of that key where the span points at
/// its table's header (as it does for the tagged tables `[[fluid]]`, `[[motions]]`, `[[probes]]`).
fn refine_span(
    text: &str,
    span: Option<std::ops::Range<usize>>,
    message: &str,
) -> Option<std::ops::Range<usize>> {
    let span = span?;
    let key = message
        .strip_prefix("unknown field `")
        .and_then(|r| r.split_once('`'))
        .map(|(k, _)| k);
    let Some(key) = key else {
        return Some(span);
    };
    // The table runs from the span to the next table header.
    let start = span.start.min(text.len());
    let mut offset = start;
    for (k, line) in text[start..].split_inclusive('\n').enumerate() {
        let trimmed = line.trim_start();
        if k > 0 && trimmed.starts_with('[') {
            break;
        }
        if let Some(rest) = trimmed.strip_prefix(key) {
            if rest.trim_start().starts_with('=') {
                let at = offset + (line.len() - trimmed.len());
                return Some(at..at + key.len());
            }
        }
        offset += line.len();
    }
    Some(span)
}

/// The first line of a possibly multi-line message.
fn first_line(s: &str) -> String {
    s.lines().next().unwrap_or("").trim().to_string()
}

/// Sets a dotted key in a TOML document (see [`Case::apply_overrides`]).
fn set_dotted(doc: &mut toml_edit::DocumentMut, o: &Override) -> Result<(), String> {
    use toml_edit::{Item, Table, Value};
    let new: Value = o
        .value
        .parse::<Value>()
        .unwrap_or_else(|_| Value::from(o.value.as_str()));
    let parts: Vec<&str> = o.key.split('.').map(str::trim).collect();
    let mut item: &mut Item = doc.as_item_mut();
    let mut path = String::new();
    for (k, part) in parts.iter().enumerate() {
        let last = k + 1 == parts.len();
        if !path.is_empty() {
            path.push('.');
        }
        path.push_str(part);
        let next = if let Ok(i) = part.parse::<usize>() {
            let len = match &*item {
                Item::ArrayOfTables(a) => a.len(),
                Item::Value(Value::Array(a)) => a.len(),
                _ => return Err(format!("`{path}`: the key before it is not an array")),
            };
            if i >= len {
                return Err(format!(
                    "`{path}`: index {i} is past the end ({len} entries)"
                ));
            }
            item.get_mut(i).expect("index checked")
        } else {
            if !(item.is_table_like()) {
                return Err(format!("`{path}`: the key before it is not a table"));
            }
            let slot = item.get_mut(part).expect("a table-like item");
            if slot.is_none() && !last {
                *slot = Item::Table(Table::new());
            }
            // `get_mut` on a table inserts a placeholder; it is replaced below.
            item.get_mut(part).expect("inserted")
        };
        item = next;
    }
    match item {
        Item::Value(old) => {
            let decor = old.decor().clone();
            *old = new;
            *old.decor_mut() = decor;
        }
        Item::None => *item = Item::Value(new),
        _ => {
            return Err(format!(
                "`{}` is a table; set one of its keys instead",
                o.key
            ))
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_parameters_round_trip() {
        let p = Parameters::default();
        assert_eq!(
            CaseParameters::from_parameters(&p).to_parameters().unwrap(),
            p
        );
    }

    #[test]
    fn line_and_column() {
        assert_eq!(line_column("ab\ncd\n", 4), (2, 2));
        assert_eq!(line_column("ab", 0), (1, 1));
    }
}
