//! Inputs found by the fuzz targets (`fuzz/`), kept as tests, and the same limits through the
//! Rust API.

use std::ptr::null_mut;

use mdbc_isph::ffi::geometry::*;
use mdbc_isph::ffi::params::*;
use mdbc_isph::ffi::solver::*;
use mdbc_isph::ffi::status::MdbcStatus;

fn params(dx: f64) -> MdbcParams {
    let mut p = std::mem::MaybeUninit::<MdbcParams>::uninit();
    assert_eq!(unsafe { mdbc_params_init(p.as_mut_ptr()) }, MdbcStatus::Ok);
    let mut p = unsafe { p.assume_init() };
    p.dx = dx;
    p
}

/// `mdbc_solver_new` on a geometry of explicit fluid particles at `xy`.
fn new_with_particles(xy: &[f64]) -> MdbcStatus {
    let mut g = null_mut();
    assert_eq!(unsafe { mdbc_geometry_new(&mut g) }, MdbcStatus::Ok);
    let s = unsafe { mdbc_geometry_add_fluid_particles(g, xy.as_ptr(), xy.len() / 2) };
    assert_eq!(s, MdbcStatus::Ok);
    let mut solver = null_mut();
    let p = params(0.05);
    let s = unsafe { mdbc_solver_new(&p, g, &mut solver) };
    assert_eq!(s == MdbcStatus::Ok, !solver.is_null());
    unsafe {
        mdbc_solver_free(solver);
        mdbc_geometry_free(g);
    }
    s
}

/// Finite coordinates far apart made the first neighbour search overflow its cell count (a
/// panic, `MDBC_STATUS_PANIC`, with overflow checks; a wrapped grid without them) or allocate a
/// grid of petabytes (an abort). They are refused as a geometry error.
#[test]
fn particles_far_apart_are_a_geometry_error() {
    assert_eq!(
        new_with_particles(&[0.0, 0.0, 1e300, 1e300]),
        MdbcStatus::GeometryError
    );
    assert_eq!(
        new_with_particles(&[0.0, 0.0, 1e6, 1e6]),
        MdbcStatus::GeometryError
    );
    // Far from the origin, where round-off swallows dx.
    assert_eq!(
        new_with_particles(&[1e17, 1e17, 1e17 + 64.0, 1e17]),
        MdbcStatus::GeometryError
    );
    // Nearby particles still build.
    assert_eq!(
        new_with_particles(&[0.0, 0.0, 0.05, 0.0, 100.0, 100.0]),
        MdbcStatus::Ok
    );
}

/// The same limit through `mdbc_solver_create` and `mdbc_solver_set_geometry`: the handle is
/// left without a geometry and takes a valid one afterwards.
#[test]
fn a_refused_far_geometry_leaves_the_handle_usable() {
    let p = params(0.05);
    let mut solver = null_mut();
    assert_eq!(
        unsafe { mdbc_solver_create(&p, &mut solver) },
        MdbcStatus::Ok
    );
    let mut g = null_mut();
    assert_eq!(unsafe { mdbc_geometry_new(&mut g) }, MdbcStatus::Ok);
    let far = [0.1, 0.1, 1e7, 0.1];
    assert_eq!(
        unsafe { mdbc_geometry_add_fluid_particles(g, far.as_ptr(), 2) },
        MdbcStatus::Ok
    );
    assert_eq!(
        unsafe { mdbc_solver_set_geometry(solver, g) },
        MdbcStatus::GeometryError
    );
    unsafe { mdbc_geometry_free(g) };

    let mut g = null_mut();
    assert_eq!(unsafe { mdbc_geometry_new(&mut g) }, MdbcStatus::Ok);
    let wall = [0.0, 0.3, 0.0, 0.0, 0.4, 0.0, 0.4, 0.3];
    let s = unsafe { mdbc_geometry_add_wall(g, wall.as_ptr(), 4, 0, 0, 0, 0, 1) };
    assert_eq!(s, MdbcStatus::Ok);
    let s = unsafe { mdbc_geometry_add_fluid_rectangle(g, 0.0, 0.0, 0.2, 0.1) };
    assert_eq!(s, MdbcStatus::Ok);
    assert_eq!(
        unsafe { mdbc_solver_set_geometry(solver, g) },
        MdbcStatus::Ok
    );
    let mut report = MdbcStepReport::default();
    assert_eq!(
        unsafe { mdbc_solver_step(solver, &mut report) },
        MdbcStatus::Ok
    );
    unsafe {
        mdbc_geometry_free(g);
        mdbc_solver_free(solver);
    }
}

/// The Rust API refuses the same extent: two short walls 10^6 m apart hold few particles but a
/// domain whose neighbour grid would need about 10^16 cells.
#[test]
fn the_rust_api_refuses_walls_far_apart() {
    use mdbc_isph::geometry::presets;
    use mdbc_isph::solver::BuildError;
    use mdbc_isph::{Parameters, Solver, Vector, Wall};
    let mut geometry = presets::still_tank(0.2, 0.1, 0.3);
    let mut far: Wall = geometry.walls[0].clone();
    far.id = 2;
    far.points = vec![Vector::new(1e6, 1e6), Vector::new(1e6 + 0.2, 1e6)];
    geometry.walls.push(far);
    let params = Parameters {
        dx: 0.01,
        ..Parameters::default()
    };
    match Solver::new(params.clone(), &geometry) {
        Err(BuildError::Extent(m)) => assert!(m.contains("neighbour grid"), "{m}"),
        other => panic!("expected an extent error, got {:?}", other.err()),
    }
    geometry.walls.pop();
    assert!(Solver::new(params, &geometry).is_ok());
}

/// A wall given a prescribed speed that carries it out of the domain in one step (the C-API
/// fuzzer drove one towards 1e300 m) ends the step with `LeftDomain`, and the solver is left as
/// it was: the same time, step count and fields.
#[test]
fn a_wall_driven_out_of_the_domain_fails_the_step_and_changes_nothing() {
    use mdbc_isph::geometry::presets;
    use mdbc_isph::{Parameters, Solver, StepError, Vector, WallMotion};
    let mut geometry = presets::still_tank(0.4, 0.1, 0.3);
    let mut paddle = geometry.walls[0].clone();
    paddle.id = 2;
    paddle.points = vec![Vector::new(0.2, 0.25), Vector::new(0.2, 0.2)];
    paddle.motion = WallMotion::Prescribed;
    geometry.walls.push(paddle);
    let params = Parameters {
        dx: 0.02,
        ..Parameters::default()
    };
    let mut solver = Solver::new(params, &geometry).unwrap();
    solver.step().unwrap();
    let (t, steps, before) = (solver.time(), solver.steps(), solver.fields());
    solver
        .set_wall_velocity(2, Vector::new(1e300, 1e300))
        .unwrap();
    match solver.step() {
        Err(StepError::LeftDomain { x, y, .. }) => assert!(x > 1e6 || y > 1e6, "({x}, {y})"),
        other => panic!("expected LeftDomain, got {other:?}"),
    }
    assert_eq!((solver.time(), solver.steps()), (t, steps));
    assert!(solver.fields() == before);
    // Brought back to rest, the wall steps again.
    solver.set_wall_velocity(2, Vector::zeros()).unwrap();
    solver.step().unwrap();
}
