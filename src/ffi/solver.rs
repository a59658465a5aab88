//! The solver handle: construction, stepping, fields, probes, wall motion and wall forces.

use std::ffi::{c_char, CStr};
use std::panic::{catch_unwind, AssertUnwindSafe};

use super::geometry::{parse_wall_id, MdbcGeometry};
use super::params::MdbcParams;
use super::ptr::{finite, input, out, slice_mut};
use super::status::{copy_message, panic_message, run_quiet, Failure, FfiResult, MdbcStatus};
use crate::checkpoint::{self, Checkpoint, CheckpointError};
use crate::geometry::{Geometry, Wall, WallMotion};
use crate::math::Vector;
use crate::output;
use crate::params::Parameters;
use crate::solver::{BuildError, Solver, StepError, StepReport};

/// What one step did (the mirror of the Rust `StepReport`).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct MdbcStepReport {
    /// Time after the step, in s.
    pub time: f64,
    /// Step length in s.
    pub dt: f64,
    /// Krylov iterations of the PPE solve.
    pub ppe_iterations: i64,
    /// Final relative residual of the PPE solve.
    pub ppe_residual: f64,
    /// Unknowns of the PPE.
    pub ppe_unknowns: i64,
    /// Fluid particles.
    pub n_fluid: i64,
    /// Fluid particles flagged free surface.
    pub n_free_surface: i64,
    /// Dummies that took part in the step.
    pub n_active_dummies: i64,
    /// Largest fluid speed after the step, in m/s.
    pub max_speed: f64,
    /// Fluid particles whose velocity into a wall the wall guard removed this step.
    pub n_wall_guarded: i64,
    /// Fluid particles whose approach to a neighbour closer than `collision_distance` was
    /// removed this step.
    pub n_collisions: i64,
    /// Fluid particles removed this step because they left the domain
    /// (`remove_escaped_fluid`).
    pub n_removed: i64,
    /// Kinetic energy of the fluid after the step, in J per metre of width.
    pub kinetic_energy: f64,
    /// Potential energy of the fluid after the step (zero at the origin), in J/m.
    pub potential_energy: f64,
    /// Change of the fluid's kinetic plus potential energy from the step's start through the
    /// corrector and the position update (pressure, viscosity, gravity), in J/m.
    pub energy_change_corrector: f64,
    /// Change of the fluid's kinetic energy by the wall guard, in J/m.
    pub energy_change_wall_guard: f64,
    /// Change of the fluid's kinetic energy by the particle collisions, in J/m.
    pub energy_change_collisions: f64,
    /// Change of the fluid's kinetic energy in the damping zone, in J/m.
    pub energy_change_damping: f64,
    /// Change of the fluid's kinetic plus potential energy by the shifting, in J/m.
    pub energy_change_shifting: f64,
    /// Change of the fluid's kinetic plus potential energy by the removal of escaped
    /// particles, in J/m. The changes sum to the step's change of the fluid's energy.
    pub energy_change_removed: f64,
}

fn c_i64(n: impl TryInto<i64>) -> i64 {
    n.try_into().unwrap_or(i64::MAX)
}

impl From<&StepReport> for MdbcStepReport {
    fn from(r: &StepReport) -> Self {
        MdbcStepReport {
            time: r.time,
            dt: r.dt,
            ppe_iterations: c_i64(r.ppe_iterations),
            ppe_residual: r.ppe_residual,
            ppe_unknowns: c_i64(r.ppe_unknowns),
            n_fluid: c_i64(r.n_fluid),
            n_free_surface: c_i64(r.n_free_surface),
            n_active_dummies: c_i64(r.n_active_dummies),
            max_speed: r.max_speed,
            n_wall_guarded: c_i64(r.n_wall_guarded),
            n_collisions: c_i64(r.n_collisions),
            n_removed: c_i64(r.n_removed),
            kinetic_energy: r.kinetic_energy,
            potential_energy: r.potential_energy,
            energy_change_corrector: r.energy_change_corrector,
            energy_change_wall_guard: r.energy_change_wall_guard,
            energy_change_collisions: r.energy_change_collisions,
            energy_change_damping: r.energy_change_damping,
            energy_change_shifting: r.energy_change_shifting,
            energy_change_removed: r.energy_change_removed,
        }
    }
}

/// A solver (opaque). One thread at a time may use a handle; different handles may be used from
/// different threads at once. A handle from `mdbc_solver_create` holds parameters only until
/// `mdbc_solver_set_geometry` builds the solver; one from `mdbc_solver_new` is built at once.
pub struct MdbcSolver {
    /// The validated parameters the solver is (or will be) built with.
    params: Parameters,
    /// The solver, once a geometry has been set.
    built: Option<Built>,
    last_error: String,
    poisoned: bool,
    /// The handle's own thread pool (`mdbc_solver_set_threads`); `None`: rayon's global pool.
    pool: Option<std::sync::Arc<rayon::ThreadPool>>,
}

/// A solver built from a geometry, with what the wall functions need of that geometry.
pub(super) struct Built {
    pub(super) solver: Solver,
    /// The walls as given, for the force integral.
    walls: Vec<Wall>,
    /// Per wall, one of its edge points and where it started, to follow the wall's displacement.
    edge_ref: Vec<Option<(usize, Vector)>>,
}

impl Built {
    fn new(params: Parameters, geometry: &Geometry) -> Result<Self, Failure> {
        let solver = Solver::new(params, geometry).map_err(build_failure)?;
        let edges = &solver.boundary().edges;
        let edge_walls = &solver.boundary().edge_wall;
        let edge_ref = (0..geometry.walls.len())
            .map(|w| {
                edge_walls
                    .iter()
                    .position(|&ew| ew == w)
                    .map(|e| (e, edges[e]))
            })
            .collect();
        Ok(Built {
            walls: geometry.walls.clone(),
            edge_ref,
            solver,
        })
    }
}

fn build_failure(e: BuildError) -> Failure {
    let status = match &e {
        BuildError::Parameter(_) => MdbcStatus::InvalidParameter,
        BuildError::Geometry(_) | BuildError::Extent(_) => MdbcStatus::GeometryError,
        BuildError::NoFluid => MdbcStatus::NoFluid,
    };
    Failure::new(status, e.to_string())
}

fn step_failure(e: StepError) -> Failure {
    let status = match &e {
        StepError::Ppe { .. } => MdbcStatus::PpeNotConverged,
        StepError::Assembly { .. } => MdbcStatus::PpeAssembly,
        StepError::NonFinite { .. } => MdbcStatus::NonFinite,
        StepError::LeftDomain { .. } => MdbcStatus::LeftDomain,
        StepError::InvalidTimeStep(_) => MdbcStatus::InvalidArgument,
    };
    Failure::new(status, e.to_string())
}

impl Built {
    fn wall_index(&self, id: u32) -> Result<usize, Failure> {
        self.walls
            .iter()
            .position(|w| w.id == id)
            .ok_or_else(|| Failure::new(MdbcStatus::UnknownWall, format!("no wall with id {id}")))
    }

    /// How far wall `w` has moved since the start, from one of its edge points.
    fn displacement(&self, w: usize) -> Vector {
        self.edge_ref[w].map_or(Vector::zeros(), |(e, start)| {
            self.solver.boundary().edges[e] - start
        })
    }

    /// The force per unit width that the fluid exerts on wall `w`, in N/m:
    /// `F = -sum p(x) n ds` over the wall's segments (at their current position), each cut into
    /// pieces of at most `dx / 2` sampled at their midpoints, `n` the unit normal of the segment
    /// towards the fluid, `p` the probe pressure of `pressure_at`, zero at dry samples.
    fn wall_force(&self, w: usize) -> Vector {
        crate::probes::wall_force(&self.solver, &self.walls[w], self.displacement(w))
    }
}

/// A call's body and its handle, run on the handle's pool by a worker thread while the calling
/// thread waits in `ThreadPool::install`.
struct OnPool<T>(T);

// SAFETY: `install` returns only once the closure has finished, and the calling thread does
// nothing until then, so what the body borrows or points to (the handle, the caller's buffers)
// is used by one thread at a time and outlives the call, as on the calling thread. What the
// interface keeps per thread (the last error message) is written by the calling thread, after
// the body has returned its result.
unsafe impl<T> Send for OnPool<T> {}

impl<T> OnPool<T> {
    fn into_inner(self) -> T {
        self.0
    }
}

/// Runs `body` on the handle behind `ptr` (on the handle's own thread pool when it has one, see
/// `mdbc_solver_set_threads`): a panic inside marks the handle unusable, and a
/// failure's message is kept on the handle as well as on the thread.
///
/// # Safety
/// `ptr` must be NULL or a live handle from `mdbc_solver_create` or `mdbc_solver_new`.
unsafe fn with_handle(
    ptr: *mut MdbcSolver,
    body: impl FnOnce(&mut MdbcSolver) -> FfiResult,
) -> FfiResult {
    let handle = out(ptr, "solver")?;
    if handle.poisoned {
        return Err(Failure::new(
            MdbcStatus::Panic,
            "an earlier call on this solver panicked; free it and build a new one",
        ));
    }
    let pool = handle.pool.clone();
    let result = match catch_unwind(AssertUnwindSafe(|| match &pool {
        Some(pool) => {
            let job = OnPool((body, std::ptr::from_mut(handle)));
            pool.install(move || {
                let (body, handle) = job.into_inner();
                body(&mut *handle)
            })
        }
        None => body(&mut *handle),
    })) {
        Ok(r) => r,
        Err(payload) => {
            handle.poisoned = true;
            Err(Failure::new(
                MdbcStatus::Panic,
                panic_message(payload.as_ref()),
            ))
        }
    };
    result.inspect_err(|f| handle.last_error.clone_from(&f.message))
}

/// Runs `body` on the built solver behind `ptr` as [`with_handle`] does; a handle without a
/// geometry gives `NO_GEOMETRY`.
///
/// # Safety
/// As for [`with_handle`].
pub(super) unsafe fn with_solver(
    ptr: *mut MdbcSolver,
    body: impl FnOnce(&mut Built) -> FfiResult,
) -> FfiResult {
    with_handle(ptr, |h| match h.built.as_mut() {
        Some(b) => body(b),
        None => Err(Failure::new(
            MdbcStatus::NoGeometry,
            "the solver has no geometry yet: call mdbc_solver_set_geometry first",
        )),
    })
}

/// Builds `handle`'s solver from `geometry` (copied). `GEOMETRY_ALREADY_SET` when it has one.
fn set_geometry(handle: &mut MdbcSolver, geometry: &Geometry) -> FfiResult {
    if handle.built.is_some() {
        return Err(Failure::new(
            MdbcStatus::GeometryAlreadySet,
            "the solver already has a geometry; free it and create a new one to change it",
        ));
    }
    handle.built = Some(Built::new(handle.params.clone(), geometry)?);
    Ok(())
}

/// Creates a solver handle holding the validated parameters `params` but no geometry, and
/// writes it to `solver_out` (NULL on failure; read the reason with `mdbc_last_error_message`).
/// Give it a geometry with `mdbc_solver_set_geometry`; until then every other solver function
/// except `mdbc_solver_last_error` and `mdbc_solver_free` returns `NO_GEOMETRY`.
///
/// Errors: `INVALID_ARGUMENT` (an enum or flag field out of range), `INVALID_PARAMETER`.
///
/// # Safety
/// `params` must be NULL or point to an `MdbcParams`; `solver_out` NULL or valid for writing
/// one pointer.
#[no_mangle]
pub unsafe extern "C" fn mdbc_solver_create(
    params: *const MdbcParams,
    solver_out: *mut *mut MdbcSolver,
) -> MdbcStatus {
    guard!({
        let slot = out(solver_out, "solver_out")?;
        *slot = std::ptr::null_mut();
        let params = input(params, "params")?.to_parameters()?;
        *slot = Box::into_raw(Box::new(MdbcSolver {
            params,
            built: None,
            last_error: String::new(),
            poisoned: false,
            pool: None,
        }));
        Ok(())
    })
}

/// Builds the solver of a handle from `mdbc_solver_create` from a geometry, which is copied and
/// may be freed, changed or reused afterwards. A handle takes a geometry once: a second call
/// gives `GEOMETRY_ALREADY_SET` and leaves the solver untouched. A failed call leaves the handle
/// without a geometry, ready for another try.
///
/// Errors: `NULL_POINTER`, `GEOMETRY_ERROR`, `NO_FLUID`, `GEOMETRY_ALREADY_SET`.
///
/// # Safety
/// `solver` must be NULL or a live handle; `geometry` NULL or a live geometry handle.
#[no_mangle]
pub unsafe extern "C" fn mdbc_solver_set_geometry(
    solver: *mut MdbcSolver,
    geometry: *const MdbcGeometry,
) -> MdbcStatus {
    guard!(with_handle(solver, |h| {
        let geometry = &input(geometry, "geometry")?.geometry;
        set_geometry(h, geometry)
    }))
}

/// Builds a solver from parameters and a geometry and writes it to `solver_out` (NULL on
/// failure; read the reason with `mdbc_last_error_message`): `mdbc_solver_create` followed by
/// `mdbc_solver_set_geometry`. The geometry is copied.
///
/// Errors: `INVALID_ARGUMENT` (an enum or flag field out of range), `INVALID_PARAMETER`,
/// `GEOMETRY_ERROR`, `NO_FLUID`.
///
/// # Safety
/// `params` must be NULL or point to an `MdbcParams`; `geometry` NULL or a live handle;
/// `solver_out` NULL or valid for writing one pointer.
#[no_mangle]
pub unsafe extern "C" fn mdbc_solver_new(
    params: *const MdbcParams,
    geometry: *const MdbcGeometry,
    solver_out: *mut *mut MdbcSolver,
) -> MdbcStatus {
    guard!({
        let slot = out(solver_out, "solver_out")?;
        *slot = std::ptr::null_mut();
        let params = input(params, "params")?.to_parameters()?;
        let geometry = &input(geometry, "geometry")?.geometry;
        let mut handle = Box::new(MdbcSolver {
            params,
            built: None,
            last_error: String::new(),
            poisoned: false,
            pool: None,
        });
        set_geometry(&mut handle, geometry)?;
        *slot = Box::into_raw(handle);
        Ok(())
    })
}

/// Frees a solver. NULL is a no-op.
///
/// # Safety
/// `solver` must be NULL or a live handle from `mdbc_solver_create` or `mdbc_solver_new`, not
/// used afterwards.
#[no_mangle]
pub unsafe extern "C" fn mdbc_solver_free(solver: *mut MdbcSolver) {
    let _ = run_quiet(|| {
        if !solver.is_null() {
            drop(Box::from_raw(solver));
        }
        MdbcStatus::Ok
    });
}

/// Copies the message of the most recent failed call on `solver` (empty when none failed); the
/// buffer rules are those of `mdbc_last_error_message`. Never changes the message.
///
/// # Safety
/// `solver` must be NULL or a live handle; `buf` NULL or valid for `capacity` bytes; `len_out`
/// NULL or valid for one write.
#[no_mangle]
pub unsafe extern "C" fn mdbc_solver_last_error(
    solver: *const MdbcSolver,
    buf: *mut c_char,
    capacity: usize,
    len_out: *mut usize,
) -> MdbcStatus {
    run_quiet(|| match input(solver, "solver") {
        Ok(h) => copy_message(&h.last_error, buf, capacity, len_out),
        Err(f) => f.status,
    })
}

/// Advances one step with the time-step rule of the parameters and writes its report.
/// On failure (`PPE_NOT_CONVERGED`, `PPE_ASSEMBLY`, `NON_FINITE`, `LEFT_DOMAIN`) the solver is
/// left exactly as before the call.
///
/// # Safety
/// `solver` must be NULL or a live handle; `report_out` NULL or valid for one write.
#[no_mangle]
pub unsafe extern "C" fn mdbc_solver_step(
    solver: *mut MdbcSolver,
    report_out: *mut MdbcStepReport,
) -> MdbcStatus {
    guard!(with_solver(solver, |h| {
        let report = out(report_out, "report_out")?;
        let r = h.solver.step().map_err(step_failure)?;
        *report = MdbcStepReport::from(&r);
        Ok(())
    }))
}

/// Advances one step of length `dt` (s, finite and > 0, else `INVALID_ARGUMENT`); otherwise as
/// `mdbc_solver_step`.
///
/// # Safety
/// `solver` must be NULL or a live handle; `report_out` NULL or valid for one write.
#[no_mangle]
pub unsafe extern "C" fn mdbc_solver_step_with(
    solver: *mut MdbcSolver,
    dt: f64,
    report_out: *mut MdbcStepReport,
) -> MdbcStatus {
    guard!(with_solver(solver, |h| {
        let report = out(report_out, "report_out")?;
        let r = h.solver.step_with(dt).map_err(step_failure)?;
        *report = MdbcStepReport::from(&r);
        Ok(())
    }))
}

/// Steps until the time reaches `t_end` (s), the last step shortened to land on it. Writes the
/// report of the last step taken (zeros when none was needed) and the number of steps taken.
/// `t_end` must be finite and not behind the current time. On a failed step the solver holds the
/// state after the steps that succeeded, `steps_out` counts them and `report_out` is zeroed; the
/// failed step itself changed nothing.
///
/// # Safety
/// `solver` must be NULL or a live handle; `report_out` and `steps_out` NULL or valid for one
/// write.
#[no_mangle]
pub unsafe extern "C" fn mdbc_solver_advance_to(
    solver: *mut MdbcSolver,
    t_end: f64,
    report_out: *mut MdbcStepReport,
    steps_out: *mut i64,
) -> MdbcStatus {
    guard!(with_solver(solver, |h| {
        let report = out(report_out, "report_out")?;
        let steps = out(steps_out, "steps_out")?;
        let t_end = finite(t_end, "t_end")?;
        let now = h.solver.time();
        if t_end < now - 1e-12 {
            return Err(Failure::new(
                MdbcStatus::InvalidArgument,
                format!("t_end = {t_end} s lies behind the current time {now} s"),
            ));
        }
        *report = MdbcStepReport::default();
        let before = h.solver.steps();
        let result = h.solver.advance_to(t_end);
        *steps = c_i64(h.solver.steps() - before);
        let reports = result.map_err(step_failure)?;
        if let Some(last) = reports.last() {
            *report = MdbcStepReport::from(last);
        }
        Ok(())
    }))
}

/// Writes the simulated time in s.
///
/// # Safety
/// `solver` must be NULL or a live handle; `time_out` NULL or valid for one write.
#[no_mangle]
pub unsafe extern "C" fn mdbc_solver_time(
    solver: *mut MdbcSolver,
    time_out: *mut f64,
) -> MdbcStatus {
    guard!(with_solver(solver, |h| {
        *out(time_out, "time_out")? = h.solver.time();
        Ok(())
    }))
}

/// Writes the number of steps taken.
///
/// # Safety
/// `solver` must be NULL or a live handle; `steps_out` NULL or valid for one write.
#[no_mangle]
pub unsafe extern "C" fn mdbc_solver_steps(
    solver: *mut MdbcSolver,
    steps_out: *mut i64,
) -> MdbcStatus {
    guard!(with_solver(solver, |h| {
        *out(steps_out, "steps_out")? = c_i64(h.solver.steps());
        Ok(())
    }))
}

/// Writes the numbers of fluid and dummy particles. The fields hold `n_fluid + n_dummy`
/// particles.
///
/// # Safety
/// `solver` must be NULL or a live handle; `n_fluid_out` and `n_dummy_out` NULL or valid for one
/// write.
#[no_mangle]
pub unsafe extern "C" fn mdbc_solver_particle_counts(
    solver: *mut MdbcSolver,
    n_fluid_out: *mut usize,
    n_dummy_out: *mut usize,
) -> MdbcStatus {
    guard!(with_solver(solver, |h| {
        let nf = out(n_fluid_out, "n_fluid_out")?;
        let nd = out(n_dummy_out, "n_dummy_out")?;
        *nf = h.solver.particles().n_fluid;
        *nd = h.solver.particles().n_dummy();
        Ok(())
    }))
}

/// Copies the fields of every particle, fluid first and then dummies, each in a stable order
/// (the order of generation): positions and velocities interleaved `x0, y0, x1, y1, ...` (each
/// buffer `2 capacity` doubles, m and m/s), pressure in Pa, kind (0 fluid, 1 dummy) and the
/// free-surface flag (0/1, 0 for dummies), each `capacity` values. Writes the particle count to
/// `n_out`; when `capacity` is smaller, nothing is copied and the status is `BUFFER_TOO_SMALL`.
///
/// # Safety
/// `solver` must be NULL or a live handle; each buffer NULL or valid for the length above;
/// `n_out` NULL or valid for one write.
#[no_mangle]
pub unsafe extern "C" fn mdbc_solver_get_fields(
    solver: *mut MdbcSolver,
    positions_xy: *mut f64,
    velocities_xy: *mut f64,
    pressure: *mut f64,
    kind: *mut i32,
    free_surface: *mut i32,
    capacity: usize,
    n_out: *mut usize,
) -> MdbcStatus {
    guard!(with_solver(solver, |h| {
        let n_out = out(n_out, "n_out")?;
        let n = h.solver.particles().len();
        *n_out = n;
        for (null, name) in [
            (positions_xy.is_null(), "positions_xy"),
            (velocities_xy.is_null(), "velocities_xy"),
            (pressure.is_null(), "pressure"),
            (kind.is_null(), "kind"),
            (free_surface.is_null(), "free_surface"),
        ] {
            if null {
                return Err(super::ptr::null(name));
            }
        }
        if capacity < n {
            return Err(Failure::new(
                MdbcStatus::BufferTooSmall,
                format!("the fields hold {n} particles; the buffers hold {capacity}"),
            ));
        }
        let f = h.solver.fields();
        let pos = slice_mut(positions_xy, 2 * n, "positions_xy")?;
        let vel = slice_mut(velocities_xy, 2 * n, "velocities_xy")?;
        let prs = slice_mut(pressure, n, "pressure")?;
        let knd = slice_mut(kind, n, "kind")?;
        let fs = slice_mut(free_surface, n, "free_surface")?;
        for i in 0..n {
            pos[2 * i] = f.position[i].x;
            pos[2 * i + 1] = f.position[i].y;
            vel[2 * i] = f.velocity[i].x;
            vel[2 * i + 1] = f.velocity[i].y;
            prs[i] = f.pressure[i];
            knd[i] = i32::from(f.kind[i]);
            fs[i] = i32::from(f.free_surface[i]);
        }
        Ok(())
    }))
}

/// Writes the pressure at `(x, y)` in Pa: a Shepard average over the fluid and active dummy
/// particles within one kernel support, times the support's wet share (one where the water
/// fills at least half of what the walls leave of it, less below; `mdbc_isph::Solver::pressure_at`).
/// `DRY` (and NaN written) when no fluid particle is that close.
///
/// # Safety
/// `solver` must be NULL or a live handle; `pressure_out` NULL or valid for one write.
#[no_mangle]
pub unsafe extern "C" fn mdbc_solver_pressure_at(
    solver: *mut MdbcSolver,
    x: f64,
    y: f64,
    pressure_out: *mut f64,
) -> MdbcStatus {
    guard!(with_solver(solver, |h| {
        let p = out(pressure_out, "pressure_out")?;
        let point = Vector::new(finite(x, "x")?, finite(y, "y")?);
        *p = f64::NAN;
        *p = h.solver.pressure_at(point).ok_or_else(|| {
            Failure::new(
                MdbcStatus::Dry,
                format!("no fluid particle near ({x}, {y}): the probe is dry"),
            )
        })?;
        Ok(())
    }))
}

/// Writes the pressures in Pa at `n` points (`points_xy`: `x0, y0, x1, y1, ...` in m, `2 n`
/// doubles) to `pressures` (`n` doubles): the readings of `mdbc_solver_pressure_at`, bit for bit,
/// found through one cell grid of the particles instead of a scan of every particle per point,
/// the way to read many points of one state (the nodes of a coupled structure's surface, a
/// sensor array). A dry point reads NaN and is not an error. A NULL pointer or a non-finite
/// coordinate fails with nothing written.
///
/// # Safety
/// `solver` must be NULL or a live handle; `points_xy` NULL or valid for reads of `2 n` doubles
/// (NULL only when `n` is 0); `pressures` NULL or valid for writes of `n` doubles.
#[no_mangle]
pub unsafe extern "C" fn mdbc_solver_pressures_at(
    solver: *mut MdbcSolver,
    points_xy: *const f64,
    n: usize,
    pressures: *mut f64,
) -> MdbcStatus {
    guard!(with_solver(solver, |h| {
        let points = super::ptr::points(points_xy, n, "points_xy")?;
        let out = slice_mut(pressures, n, "pressures")?;
        let sampler = crate::probes::PointSampler::new(&h.solver);
        for (o, x) in out.iter_mut().zip(&points) {
            *o = sampler.pressure_at(*x).unwrap_or(f64::NAN);
        }
        Ok(())
    }))
}

/// Writes the free-surface elevation in m at horizontal position `x` (a wave gauge: the lowest
/// point of the vertical through `x` where the fluid's kernel sum reaches one half plus the
/// length over which it is at least one half, the surface of water standing in one body; gaps
/// under spray and air pockets are left out). `DRY` (and NaN written) when the vertical is dry.
///
/// # Safety
/// `solver` must be NULL or a live handle; `elevation_out` NULL or valid for one write.
#[no_mangle]
pub unsafe extern "C" fn mdbc_solver_surface_elevation(
    solver: *mut MdbcSolver,
    x: f64,
    elevation_out: *mut f64,
) -> MdbcStatus {
    guard!(with_solver(solver, |h| {
        let e = out(elevation_out, "elevation_out")?;
        let x = finite(x, "x")?;
        *e = f64::NAN;
        *e = h.solver.surface_elevation(x).ok_or_else(|| {
            Failure::new(
                MdbcStatus::Dry,
                format!("no fluid near x = {x}: the gauge is dry"),
            )
        })?;
        Ok(())
    }))
}

/// Sets the velocity (m/s) of the wall `wall_id`, which must have been added with
/// `MDBC_WALL_MOTION_PRESCRIBED`, for the next steps. Errors: `UNKNOWN_WALL`,
/// `WALL_NOT_MOVABLE`, `INVALID_ARGUMENT` (a non-finite component).
///
/// # Safety
/// `solver` must be NULL or a live handle.
#[no_mangle]
pub unsafe extern "C" fn mdbc_solver_set_wall_velocity(
    solver: *mut MdbcSolver,
    wall_id: i32,
    vx: f64,
    vy: f64,
) -> MdbcStatus {
    guard!(with_solver(solver, |h| {
        let id = parse_wall_id(wall_id)?;
        let w = h.wall_index(id)?;
        let v = Vector::new(finite(vx, "vx")?, finite(vy, "vy")?);
        if h.walls[w].motion != WallMotion::Prescribed {
            return Err(Failure::new(
                MdbcStatus::WallNotMovable,
                format!("wall {id} is fixed; only walls with prescribed motion can move"),
            ));
        }
        h.solver
            .set_wall_velocity(id, v)
            .map_err(|m| Failure::new(MdbcStatus::InvalidArgument, m))
    }))
}

/// Writes the force per unit width (N/m) that the fluid exerts on the wall `wall_id`:
/// `F = -sum p n ds` along the wall's segments at their current position, each segment cut into
/// pieces of at most `dx / 2` sampled at their midpoints, `n` the segment's unit normal towards
/// the fluid and `p` the pressure of `mdbc_solver_pressure_at` (zero where dry). On a floor under
/// still water of depth `H` and length `L` this is `(0, -rho g H L)`. Errors: `UNKNOWN_WALL`.
///
/// # Safety
/// `solver` must be NULL or a live handle; `fx_out` and `fy_out` NULL or valid for one write.
#[no_mangle]
pub unsafe extern "C" fn mdbc_solver_wall_force(
    solver: *mut MdbcSolver,
    wall_id: i32,
    fx_out: *mut f64,
    fy_out: *mut f64,
) -> MdbcStatus {
    guard!(with_solver(solver, |h| {
        let fx = out(fx_out, "fx_out")?;
        let fy = out(fy_out, "fy_out")?;
        let w = h.wall_index(parse_wall_id(wall_id)?)?;
        let f = h.wall_force(w);
        *fx = f.x;
        *fy = f.y;
        Ok(())
    }))
}

/// Writes the fields of every particle to a VTK PolyData file (`.vtp`) at the UTF-8 path `path`,
/// atomically (a temporary file renamed over it). Errors: `INVALID_ARGUMENT` (not UTF-8),
/// `IO_ERROR`.
///
/// # Safety
/// `solver` must be NULL or a live handle; `path` NULL or a NUL-terminated string.
#[no_mangle]
pub unsafe extern "C" fn mdbc_solver_write_vtk(
    solver: *mut MdbcSolver,
    path: *const c_char,
) -> MdbcStatus {
    guard!(with_solver(solver, |h| {
        let path = path_arg(path)?;
        let fields = h.solver.fields();
        let time = h.solver.time();
        output::write_atomic_with(path, |w| output::vtk::write_vtp(w, time, &fields))
            .map_err(|e| Failure::new(MdbcStatus::IoError, e.to_string()))
    }))
}

/// The UTF-8 path `path` points to: `NULL_POINTER` when NULL, `INVALID_ARGUMENT` when not UTF-8.
///
/// # Safety
/// `path` must be NULL or a NUL-terminated string that outlives the result.
pub(super) unsafe fn path_arg<'a>(path: *const c_char) -> Result<&'a std::path::Path, Failure> {
    if path.is_null() {
        return Err(super::ptr::null("path"));
    }
    CStr::from_ptr(path)
        .to_str()
        .map(std::path::Path::new)
        .map_err(|_| Failure::new(MdbcStatus::InvalidArgument, "`path` is not valid UTF-8"))
}

fn checkpoint_failure(e: CheckpointError) -> Failure {
    let status = match &e {
        CheckpointError::Io(_) => MdbcStatus::IoError,
        CheckpointError::Format(_) => MdbcStatus::BadCheckpoint,
        CheckpointError::Mismatch(_) => MdbcStatus::CheckpointMismatch,
    };
    Failure::new(status, e.to_string())
}

/// Writes a checkpoint of the solver to the UTF-8 path `path`, atomically (a temporary file
/// renamed over it, so a crash while writing leaves an earlier checkpoint at `path` whole): the
/// complete state the next steps read (`mdbc_solver_read_checkpoint`). A solver built from the
/// same parameters and geometry that reads it takes the same steps as this one, bit for bit on
/// the same number of threads. The format is that of the `mdbc-isph` command's checkpoint files
/// (described in `src/checkpoint.rs`: a checksummed binary file). Errors: `INVALID_ARGUMENT`
/// (not UTF-8), `IO_ERROR`.
///
/// # Safety
/// `solver` must be NULL or a live handle; `path` NULL or a NUL-terminated string.
#[no_mangle]
pub unsafe extern "C" fn mdbc_solver_write_checkpoint(
    solver: *mut MdbcSolver,
    path: *const c_char,
) -> MdbcStatus {
    guard!(with_solver(solver, |h| {
        let path = path_arg(path)?;
        let state = Checkpoint::new(h.solver.checkpoint_state());
        checkpoint::write(path, &state).map_err(checkpoint_failure)
    }))
}

/// Puts the state of the checkpoint at the UTF-8 path `path` (`mdbc_solver_write_checkpoint`)
/// into the solver, which must have been
/// built from the same parameters and geometry: time, step count, every particle and the walls'
/// positions and velocities are the checkpoint's afterwards. Wall velocities set by the host
/// (`mdbc_solver_set_wall_velocity`) are part of the state. Errors: `INVALID_ARGUMENT` (not
/// UTF-8), `IO_ERROR` (the file cannot be read), `BAD_CHECKPOINT` (not a checkpoint, truncated
/// or corrupted: its checksum fails), `CHECKPOINT_MISMATCH` (written by another case: the
/// message names what differs). On error the solver is left as it was.
///
/// # Safety
/// `solver` must be NULL or a live handle; `path` NULL or a NUL-terminated string.
#[no_mangle]
pub unsafe extern "C" fn mdbc_solver_read_checkpoint(
    solver: *mut MdbcSolver,
    path: *const c_char,
) -> MdbcStatus {
    guard!(with_solver(solver, |h| {
        let path = path_arg(path)?;
        let state = checkpoint::read(path).map_err(checkpoint_failure)?.state;
        h.solver.restore_state(state).map_err(checkpoint_failure)
    }))
}

/// Chooses the solver of the pressure Poisson equation, by `name`: `"native"` (the default, the
/// library's BiCGStab; `options` must be NULL or empty) or `"petsc"` (PETSc's KSP: BiCGStab with
/// ILU(0) unless `options`, a PETSc options string such as `"-ksp_type gmres -pc_type gamg"`,
/// says otherwise; docs/PETSC.md). Both use the tolerance and iteration limit of the
/// parameters. `options` may be NULL for none. The solver must have its geometry.
///
/// Errors: `NULL_POINTER` (`solver` or `name`), `NO_GEOMETRY`, `INVALID_ARGUMENT` (an unknown
/// name, a string that is not UTF-8, options that PETSc rejects or given to `"native"`),
/// `NOT_BUILT` (`"petsc"` in a library built without the `petsc` feature). On error the solver
/// keeps the linear solver it had.
///
/// # Safety
/// `solver` must be NULL or a live handle; `name` and `options` NULL or NUL-terminated strings.
#[no_mangle]
pub unsafe extern "C" fn mdbc_solver_set_linear_solver(
    solver: *mut MdbcSolver,
    name: *const c_char,
    options: *const c_char,
) -> MdbcStatus {
    guard!(with_solver(solver, |h| {
        let text = |p: *const c_char, what: &str| -> Result<String, Failure> {
            CStr::from_ptr(p).to_str().map(str::to_string).map_err(|_| {
                Failure::new(
                    MdbcStatus::InvalidArgument,
                    format!("`{what}` is not valid UTF-8"),
                )
            })
        };
        if name.is_null() {
            return Err(super::ptr::null("name"));
        }
        let name = text(name, "name")?;
        let options = if options.is_null() {
            String::new()
        } else {
            text(options, "options")?
        };
        let linear = crate::linsolve::backend_by_name(&name, &options, h.solver.parameters())
            .map_err(|m| {
                let status = if m == crate::linsolve::NO_PETSC {
                    MdbcStatus::NotBuilt
                } else {
                    MdbcStatus::InvalidArgument
                };
                Failure::new(status, m)
            })?;
        h.solver.set_linear_solver(linear);
        Ok(())
    }))
}

/// Most threads `mdbc_solver_set_threads` gives a handle.
const MAX_THREADS: usize = 1024;

/// Sets the threads the handle's calls run on: `n > 0` gives it a pool of its own with `n`
/// threads (made here, freed with the handle or the next call), `n = 0` puts it back on the
/// process's shared pool (as many threads as cores, or `RAYON_NUM_THREADS`), the default. A host
/// that runs its own threads (OpenMP, one MPI rank per core) keeps the library off its cores
/// this way; two handles with pools of their own can step at once on different host threads
/// without sharing workers. Results do not depend on the number of threads, bit for bit. May
/// be called before the geometry is set. Errors: `NULL_POINTER`, `INVALID_ARGUMENT` (`n` above
/// 1024, or the system refused the threads); on error the handle keeps the threads it had.
///
/// # Safety
/// `solver` must be NULL or a live handle.
#[no_mangle]
pub unsafe extern "C" fn mdbc_solver_set_threads(solver: *mut MdbcSolver, n: usize) -> MdbcStatus {
    guard!(with_handle(solver, |handle| {
        if n > MAX_THREADS {
            return Err(Failure::new(
                MdbcStatus::InvalidArgument,
                format!("n = {n} threads: at most {MAX_THREADS}"),
            ));
        }
        handle.pool = if n == 0 {
            None
        } else {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(n)
                .thread_name(|i| format!("mdbc-isph-{i}"))
                .build()
                .map_err(|e| {
                    Failure::new(
                        MdbcStatus::InvalidArgument,
                        format!("{n} threads could not be started: {e}"),
                    )
                })?;
            Some(std::sync::Arc::new(pool))
        };
        Ok(())
    }))
}

/// Writes the number of threads the handle's calls run on to `n_out`: those of its own pool
/// (`mdbc_solver_set_threads`), or of the process's shared pool. Errors: `NULL_POINTER`.
///
/// # Safety
/// `solver` must be NULL or a live handle; `n_out` NULL or valid for one write.
#[no_mangle]
pub unsafe extern "C" fn mdbc_solver_threads(
    solver: *mut MdbcSolver,
    n_out: *mut usize,
) -> MdbcStatus {
    guard!(with_handle(solver, |handle| {
        let n = out(n_out, "n_out")?;
        // On the handle's own pool this runs on one of its workers.
        *n = handle
            .pool
            .as_ref()
            .map_or_else(rayon::current_num_threads, |p| p.current_num_threads());
        Ok(())
    }))
}
