//! The C interface driven from Rust through its exported functions: every failure gives its
//! documented status and a message, and the handle keeps working afterwards.

use std::ffi::{c_char, CStr};
use std::ptr::{null, null_mut};

use mdbc_isph::ffi::geometry::*;
use mdbc_isph::ffi::hdf5::*;
use mdbc_isph::ffi::params::*;
use mdbc_isph::ffi::solver::*;
use mdbc_isph::ffi::status::*;
use mdbc_isph::ffi::*;

const RHO_G: f64 = 1000.0 * 9.81;

/// This thread's last error message.
fn thread_message() -> String {
    let mut len = 0usize;
    let mut buf = vec![0 as c_char; 1024];
    let s = unsafe { mdbc_last_error_message(buf.as_mut_ptr(), buf.len(), &mut len) };
    assert_eq!(s, MdbcStatus::Ok);
    unsafe { CStr::from_ptr(buf.as_ptr()) }
        .to_str()
        .unwrap()
        .to_string()
}

fn solver_message(s: *const MdbcSolver) -> String {
    let mut len = 0usize;
    let mut buf = vec![0 as c_char; 1024];
    assert_eq!(
        unsafe { mdbc_solver_last_error(s, buf.as_mut_ptr(), buf.len(), &mut len) },
        MdbcStatus::Ok
    );
    let m = unsafe { CStr::from_ptr(buf.as_ptr()) }.to_str().unwrap();
    assert_eq!(m.len(), len);
    m.to_string()
}

fn geometry_message(g: *const MdbcGeometry) -> String {
    let mut len = 0usize;
    let mut buf = vec![0 as c_char; 1024];
    assert_eq!(
        unsafe { mdbc_geometry_last_error(g, buf.as_mut_ptr(), buf.len(), &mut len) },
        MdbcStatus::Ok
    );
    unsafe { CStr::from_ptr(buf.as_ptr()) }
        .to_str()
        .unwrap()
        .to_string()
}

/// Asserts `status` and that the thread's message contains `needle`.
#[track_caller]
fn expect(status: MdbcStatus, want: MdbcStatus, needle: &str) {
    assert_eq!(status, want);
    let m = thread_message();
    assert!(
        m.contains(needle),
        "message {m:?} should mention {needle:?}"
    );
}

fn params(dx: f64) -> MdbcParams {
    let mut p = std::mem::MaybeUninit::<MdbcParams>::uninit();
    assert_eq!(unsafe { mdbc_params_init(p.as_mut_ptr()) }, MdbcStatus::Ok);
    let mut p = unsafe { p.assume_init() };
    p.dx = dx;
    p
}

/// A tank `width` wide with water `depth` deep: floor id 1, left wall id 2, right wall id 3.
fn tank(width: f64, depth: f64) -> *mut MdbcGeometry {
    let mut g = null_mut();
    assert_eq!(unsafe { mdbc_geometry_new(&mut g) }, MdbcStatus::Ok);
    let h = 1.4 * depth;
    let walls: [(&[f64], i32); 3] = [
        (&[0.0, 0.0, width, 0.0], 1),
        (&[0.0, h, 0.0, 0.0], 2),
        (&[width, 0.0, width, h], 3),
    ];
    for (pts, id) in walls {
        let s = unsafe {
            mdbc_geometry_add_wall(
                g,
                pts.as_ptr(),
                pts.len() / 2,
                0,
                MdbcFluidSide::Left as i32,
                MdbcWallCondition::NoSlip as i32,
                MdbcWallMotion::Fixed as i32,
                id,
            )
        };
        assert_eq!(s, MdbcStatus::Ok, "{}", thread_message());
    }
    assert_eq!(
        unsafe { mdbc_geometry_add_fluid_rectangle(g, 0.0, 0.0, width, depth) },
        MdbcStatus::Ok
    );
    g
}

fn solver(p: &MdbcParams, g: *const MdbcGeometry) -> *mut MdbcSolver {
    let mut s = null_mut();
    let st = unsafe { mdbc_solver_new(p, g, &mut s) };
    assert_eq!(st, MdbcStatus::Ok, "{}", thread_message());
    assert!(!s.is_null());
    s
}

struct Fields {
    pos: Vec<f64>,
    vel: Vec<f64>,
    p: Vec<f64>,
    kind: Vec<i32>,
    fs: Vec<i32>,
}

fn fields(s: *mut MdbcSolver) -> Fields {
    let (mut nf, mut nd) = (0usize, 0usize);
    assert_eq!(
        unsafe { mdbc_solver_particle_counts(s, &mut nf, &mut nd) },
        MdbcStatus::Ok
    );
    let n = nf + nd;
    let mut f = Fields {
        pos: vec![0.0; 2 * n],
        vel: vec![0.0; 2 * n],
        p: vec![0.0; n],
        kind: vec![0; n],
        fs: vec![0; n],
    };
    let mut got = 0usize;
    let st = unsafe {
        mdbc_solver_get_fields(
            s,
            f.pos.as_mut_ptr(),
            f.vel.as_mut_ptr(),
            f.p.as_mut_ptr(),
            f.kind.as_mut_ptr(),
            f.fs.as_mut_ptr(),
            n,
            &mut got,
        )
    };
    assert_eq!(st, MdbcStatus::Ok);
    assert_eq!(got, n);
    f
}

#[test]
fn version_matches_the_crate() {
    let (mut a, mut b, mut c) = (0u32, 0u32, 0u32);
    assert_eq!(
        unsafe { mdbc_version(&mut a, &mut b, &mut c) },
        MdbcStatus::Ok
    );
    assert_eq!(format!("{a}.{b}.{c}"), env!("CARGO_PKG_VERSION"));
    let s = unsafe { CStr::from_ptr(mdbc_version_string()) };
    assert_eq!(s.to_str().unwrap(), env!("CARGO_PKG_VERSION"));
    expect(
        unsafe { mdbc_version(null_mut(), &mut b, &mut c) },
        MdbcStatus::NullPointer,
        "major_out",
    );
}

#[test]
fn status_names_cover_every_code() {
    for s in MdbcStatus::ALL {
        let name = unsafe { CStr::from_ptr(mdbc_status_name(s as i32)) };
        assert!(name.to_str().unwrap().starts_with("MDBC_STATUS_"));
        assert_ne!(name.to_str().unwrap(), "MDBC_STATUS_UNKNOWN");
    }
    let name = unsafe { CStr::from_ptr(mdbc_status_name(9999)) };
    assert_eq!(name.to_str().unwrap(), "MDBC_STATUS_UNKNOWN");
    assert_eq!(MdbcStatus::Ok as i32, 0);
    assert_eq!(MdbcStatus::NullPointer as i32, 1);
    assert_eq!(MdbcStatus::BufferTooSmall as i32, 3);
    assert_eq!(MdbcStatus::Panic as i32, 8);
    assert_eq!(MdbcStatus::IoError as i32, 15);
}

#[test]
fn params_defaults_and_validation() {
    let p = params(0.01);
    assert_eq!(p.dx, 0.01);
    assert_eq!(p.h_over_dx, 1.3);
    assert_eq!(p.rho, 1000.0);
    assert_eq!(p.gravity_y, -9.81);
    assert_eq!(p.time_stepping, MdbcTimeStepping::Adaptive as i32);
    assert_eq!(p.ppe_preconditioner, MdbcPreconditioner::Ilu0 as i32);
    assert_eq!((p.c_cut, p.c_van, p.mirror_includes_dummies), (1, 1, 0));
    assert_eq!(mdbc_params_size(), std::mem::size_of::<MdbcParams>());
    assert_eq!(
        mdbc_step_report_size(),
        std::mem::size_of::<MdbcStepReport>()
    );
    expect(
        unsafe { mdbc_params_init(null_mut()) },
        MdbcStatus::NullPointer,
        "params_out",
    );

    let g = tank(0.4, 0.2);
    let mut s = 1usize as *mut MdbcSolver;
    type Change = Box<dyn Fn(&mut MdbcParams)>;
    let cases: Vec<(Change, MdbcStatus, &str)> = vec![
        (
            Box::new(|p| p.dx = f64::NAN),
            MdbcStatus::InvalidParameter,
            "dx",
        ),
        (
            Box::new(|p| p.dx = -0.01),
            MdbcStatus::InvalidParameter,
            "dx",
        ),
        (
            Box::new(|p| p.rho = 0.0),
            MdbcStatus::InvalidParameter,
            "rho",
        ),
        (
            Box::new(|p| p.nu = -1.0),
            MdbcStatus::InvalidParameter,
            "nu",
        ),
        (
            Box::new(|p| p.gravity_x = f64::INFINITY),
            MdbcStatus::InvalidParameter,
            "gravity",
        ),
        (
            Box::new(|p| p.cfl = f64::NAN),
            MdbcStatus::InvalidParameter,
            "cfl",
        ),
        (
            Box::new(|p| p.n_layers = -2),
            MdbcStatus::InvalidParameter,
            "n_layers",
        ),
        (
            Box::new(|p| p.ppe_max_iterations = 0),
            MdbcStatus::InvalidParameter,
            "ppe_max_iterations",
        ),
        (
            Box::new(|p| p.ppe_amg_reuse = 0),
            MdbcStatus::InvalidParameter,
            "ppe_amg_reuse",
        ),
        (
            Box::new(|p| p.ppe_amg_reuse = -3),
            MdbcStatus::InvalidParameter,
            "ppe_amg_reuse",
        ),
        (
            Box::new(|p| p.ppe_ilu_blocks = 0),
            MdbcStatus::InvalidParameter,
            "ppe_ilu_blocks",
        ),
        (
            Box::new(|p| p.ppe_ilu_blocks = -1),
            MdbcStatus::InvalidParameter,
            "ppe_ilu_blocks",
        ),
        (
            Box::new(|p| p.free_surface_interior_eigenvalue = 1.0),
            MdbcStatus::InvalidParameter,
            "free_surface_interior_eigenvalue",
        ),
        (
            Box::new(|p| p.free_surface_interior_eigenvalue = -0.1),
            MdbcStatus::InvalidParameter,
            "free_surface_interior_eigenvalue",
        ),
        (
            Box::new(|p| p.divergence_relaxation = 0.0),
            MdbcStatus::InvalidParameter,
            "divergence_relaxation",
        ),
        (
            Box::new(|p| p.divergence_relaxation = 1.5),
            MdbcStatus::InvalidParameter,
            "divergence_relaxation",
        ),
        (
            Box::new(|p| p.divergence_relaxation = f64::NAN),
            MdbcStatus::InvalidParameter,
            "divergence_relaxation",
        ),
        (
            Box::new(|p| p.time_stepping = 2),
            MdbcStatus::InvalidArgument,
            "time_stepping",
        ),
        (
            Box::new(|p| p.ppe_preconditioner = -1),
            MdbcStatus::InvalidArgument,
            "ppe_preconditioner",
        ),
        (
            Box::new(|p| p.c_van = 7),
            MdbcStatus::InvalidArgument,
            "c_van",
        ),
        (
            Box::new(|p| p.wall_guard = 2),
            MdbcStatus::InvalidArgument,
            "wall_guard",
        ),
        (
            Box::new(|p| p.shift_velocity_correction = -1),
            MdbcStatus::InvalidArgument,
            "shift_velocity_correction",
        ),
        (
            Box::new(|p| p.edge_velocity_fill = -0.1),
            MdbcStatus::InvalidParameter,
            "edge_velocity_fill",
        ),
        (
            Box::new(|p| p.edge_velocity_fill = f64::NAN),
            MdbcStatus::InvalidParameter,
            "edge_velocity_fill",
        ),
        (
            Box::new(|p| p.log_law_wall_shear = 2),
            MdbcStatus::InvalidArgument,
            "log_law_wall_shear",
        ),
        (
            Box::new(|p| p.free_surface_connected = -1),
            MdbcStatus::InvalidArgument,
            "free_surface_connected",
        ),
        (
            Box::new(|p| p.free_surface_depth = 1.5),
            MdbcStatus::InvalidParameter,
            "free_surface_depth",
        ),
        (
            Box::new(|p| p.free_surface_depth = f64::NAN),
            MdbcStatus::InvalidParameter,
            "free_surface_depth",
        ),
        (
            Box::new(|p| p.shift_pairing_coefficient = -0.2),
            MdbcStatus::InvalidParameter,
            "shift_pairing_coefficient",
        ),
        (
            Box::new(|p| p.shift_pairing_coefficient = f64::INFINITY),
            MdbcStatus::InvalidParameter,
            "shift_pairing_coefficient",
        ),
        (
            Box::new(|p| p.pressure_gradient = 2),
            MdbcStatus::InvalidArgument,
            "pressure_gradient",
        ),
        (
            Box::new(|p| {
                p.time_stepping = MdbcTimeStepping::Fixed as i32;
                p.fixed_dt = 0.0
            }),
            MdbcStatus::InvalidParameter,
            "dt",
        ),
    ];
    for (change, status, needle) in cases {
        let mut p = params(0.02);
        change(&mut p);
        expect(unsafe { mdbc_solver_new(&p, g, &mut s) }, status, needle);
        assert!(s.is_null(), "a failed constructor writes NULL");
    }
    let p = params(0.02);
    expect(
        unsafe { mdbc_solver_new(null(), g, &mut s) },
        MdbcStatus::NullPointer,
        "params",
    );
    expect(
        unsafe { mdbc_solver_new(&p, null(), &mut s) },
        MdbcStatus::NullPointer,
        "geometry",
    );
    expect(
        unsafe { mdbc_solver_new(&p, g, null_mut()) },
        MdbcStatus::NullPointer,
        "solver_out",
    );
    unsafe { mdbc_geometry_free(g) };
}

#[test]
fn geometry_rejects_bad_input_and_keeps_working() {
    let mut g = null_mut();
    expect(
        unsafe { mdbc_geometry_new(null_mut()) },
        MdbcStatus::NullPointer,
        "geometry_out",
    );
    assert_eq!(unsafe { mdbc_geometry_new(&mut g) }, MdbcStatus::Ok);
    let pts = [0.0, 0.3, 0.0, 0.0, 0.4, 0.0, 0.4, 0.3];
    let add = |pts: *const f64, n: usize, closed, side, cond, motion, id| unsafe {
        mdbc_geometry_add_wall(g, pts, n, closed, side, cond, motion, id)
    };
    expect(
        add(pts.as_ptr(), 4, 0, 2, 0, 0, 1),
        MdbcStatus::InvalidArgument,
        "fluid_side",
    );
    assert!(geometry_message(g).contains("fluid_side"));
    expect(
        add(pts.as_ptr(), 4, 0, 0, -1, 0, 1),
        MdbcStatus::InvalidArgument,
        "condition",
    );
    expect(
        add(pts.as_ptr(), 4, 0, 0, 0, 9, 1),
        MdbcStatus::InvalidArgument,
        "motion",
    );
    expect(
        add(pts.as_ptr(), 4, 3, 0, 0, 0, 1),
        MdbcStatus::InvalidArgument,
        "closed",
    );
    expect(
        add(pts.as_ptr(), 4, 0, 0, 0, 0, -1),
        MdbcStatus::InvalidArgument,
        "negative",
    );
    expect(
        add(null(), 4, 0, 0, 0, 0, 1),
        MdbcStatus::NullPointer,
        "points_xy",
    );
    expect(
        add(pts.as_ptr(), usize::MAX, 0, 0, 0, 0, 1),
        MdbcStatus::InvalidArgument,
        "too large",
    );
    let nan = [0.0, f64::NAN, 1.0, 0.0];
    expect(
        add(nan.as_ptr(), 2, 0, 0, 0, 0, 1),
        MdbcStatus::InvalidArgument,
        "point 0",
    );
    expect(
        unsafe { mdbc_geometry_add_wall(null_mut(), pts.as_ptr(), 4, 0, 0, 0, 0, 1) },
        MdbcStatus::NullPointer,
        "geometry",
    );
    // The handle still works: a good wall, then the same id again.
    assert_eq!(add(pts.as_ptr(), 4, 0, 0, 0, 0, 1), MdbcStatus::Ok);
    expect(
        add(pts.as_ptr(), 4, 0, 0, 0, 0, 1),
        MdbcStatus::GeometryError,
        "already used",
    );

    expect(
        unsafe { mdbc_geometry_add_fluid_rectangle(g, 0.0, f64::NAN, 0.4, 0.2) },
        MdbcStatus::InvalidArgument,
        "y_min",
    );
    expect(
        unsafe { mdbc_geometry_add_fluid_polygon(g, null(), 3) },
        MdbcStatus::NullPointer,
        "points_xy",
    );
    expect(
        unsafe { mdbc_geometry_add_fluid_particles(g, null(), 1) },
        MdbcStatus::NullPointer,
        "positions_xy",
    );
    assert_eq!(
        unsafe { mdbc_geometry_add_fluid_particles(g, null(), 0) },
        MdbcStatus::Ok,
        "an empty array may be NULL"
    );
    // Dummies must name a wall that exists already.
    let (pos, nrm, d) = ([0.2, -0.01], [0.0, 1.0], [0.01]);
    expect(
        unsafe {
            mdbc_geometry_add_dummy_particles(g, pos.as_ptr(), nrm.as_ptr(), d.as_ptr(), 1, 5)
        },
        MdbcStatus::UnknownWall,
        "add the wall before",
    );
    let bad_d = [f64::NAN];
    expect(
        unsafe {
            mdbc_geometry_add_dummy_particles(g, pos.as_ptr(), nrm.as_ptr(), bad_d.as_ptr(), 1, 1)
        },
        MdbcStatus::InvalidArgument,
        "distances[0]",
    );
    expect(
        unsafe { mdbc_geometry_add_dummy_particles(g, pos.as_ptr(), nrm.as_ptr(), null(), 1, 1) },
        MdbcStatus::NullPointer,
        "distances",
    );

    // No fluid yet: the constructor says so; a rectangle outside the walls is a geometry error.
    let p = params(0.02);
    let mut s = null_mut();
    expect(
        unsafe { mdbc_solver_new(&p, g, &mut s) },
        MdbcStatus::NoFluid,
        "no fluid",
    );
    assert_eq!(
        unsafe { mdbc_geometry_add_fluid_rectangle(g, 2.0, 2.0, 3.0, 3.0) },
        MdbcStatus::Ok
    );
    expect(
        unsafe { mdbc_solver_new(&p, g, &mut s) },
        MdbcStatus::GeometryError,
        "fluid region 0",
    );
    assert!(s.is_null());
    unsafe { mdbc_geometry_free(g) };
    unsafe { mdbc_geometry_free(null_mut()) };
    unsafe { mdbc_solver_free(null_mut()) };
}

#[test]
fn message_buffers_are_length_checked() {
    expect(
        unsafe { mdbc_geometry_new(null_mut()) },
        MdbcStatus::NullPointer,
        "geometry_out",
    );
    let full = thread_message();
    let mut len = 0usize;
    // Length query.
    assert_eq!(
        unsafe { mdbc_last_error_message(null_mut(), 0, &mut len) },
        MdbcStatus::BufferTooSmall
    );
    assert_eq!(len, full.len());
    // Short buffer: truncated, NUL-terminated, and the message itself is unchanged.
    let mut buf = [1 as c_char; 5];
    assert_eq!(
        unsafe { mdbc_last_error_message(buf.as_mut_ptr(), buf.len(), &mut len) },
        MdbcStatus::BufferTooSmall
    );
    assert_eq!(buf[4], 0);
    let part = unsafe { CStr::from_ptr(buf.as_ptr()) }.to_str().unwrap();
    assert_eq!(part, &full[..4]);
    assert_eq!(thread_message(), full);
    assert_eq!(
        unsafe { mdbc_last_error_message(buf.as_mut_ptr(), 5, null_mut()) },
        MdbcStatus::NullPointer
    );
    assert_eq!(
        unsafe { mdbc_last_error_message(null_mut(), 5, &mut len) },
        MdbcStatus::NullPointer
    );
    assert_eq!(
        unsafe { mdbc_solver_last_error(null(), buf.as_mut_ptr(), 5, &mut len) },
        MdbcStatus::NullPointer
    );
}

#[test]
fn still_tank_through_the_abi() {
    let (width, depth) = (1.0, 0.5);
    let g = tank(width, depth);
    let p = params(0.02);
    let s = solver(&p, g);
    unsafe { mdbc_geometry_free(g) };

    let (mut nf, mut nd) = (0usize, 0usize);
    assert_eq!(
        unsafe { mdbc_solver_particle_counts(s, &mut nf, &mut nd) },
        MdbcStatus::Ok
    );
    assert_eq!(nf, 50 * 25);
    assert!(nd > 0);
    let mut report = MdbcStepReport::default();
    for k in 1..=4 {
        let st = unsafe { mdbc_solver_step(s, &mut report) };
        assert_eq!(st, MdbcStatus::Ok, "{}", solver_message(s));
        assert!(report.dt > 0.0 && report.ppe_iterations > 0);
        assert_eq!(report.n_fluid as usize, nf);
        let mut steps = 0i64;
        assert_eq!(unsafe { mdbc_solver_steps(s, &mut steps) }, MdbcStatus::Ok);
        assert_eq!(steps, k);
    }
    let mut t = 0.0;
    assert_eq!(unsafe { mdbc_solver_time(s, &mut t) }, MdbcStatus::Ok);
    assert_eq!(t, report.time);
    assert_eq!(
        unsafe { mdbc_solver_step_with(s, 1e-4, &mut report) },
        MdbcStatus::Ok
    );
    assert!((report.time - (t + 1e-4)).abs() < 1e-15);
    let mut steps = 0i64;
    assert_eq!(
        unsafe { mdbc_solver_advance_to(s, t + 5e-3, &mut report, &mut steps) },
        MdbcStatus::Ok
    );
    assert!(steps >= 1);
    assert!((report.time - (t + 5e-3)).abs() < 1e-12);

    // Fields: fluid first, kinds and flags in range, water still at rest.
    let f = fields(s);
    let n = nf + nd;
    assert!(f.kind[..nf].iter().all(|&k| k == 0) && f.kind[nf..].iter().all(|&k| k == 1));
    assert!(f.fs.iter().all(|&x| x == 0 || x == 1) && f.fs[nf..].iter().all(|&x| x == 0));
    assert!(f.fs.contains(&1));
    assert!(f.vel.iter().all(|v| v.abs() < 0.05));
    assert!(f.pos.iter().chain(&f.p).all(|v| v.is_finite()));

    // Probes.
    let mut pr = 0.0;
    assert_eq!(
        unsafe { mdbc_solver_pressure_at(s, 0.5, 0.02, &mut pr) },
        MdbcStatus::Ok
    );
    let hydro = RHO_G * (depth - 0.02);
    assert!(
        (pr - hydro).abs() < 0.05 * hydro,
        "p = {pr}, hydrostatic {hydro}"
    );
    expect(
        unsafe { mdbc_solver_pressure_at(s, 5.0, 5.0, &mut pr) },
        MdbcStatus::Dry,
        "dry",
    );
    assert!(pr.is_nan());
    expect(
        unsafe { mdbc_solver_pressure_at(s, f64::NAN, 0.0, &mut pr) },
        MdbcStatus::InvalidArgument,
        "`x`",
    );
    // Many points at once: each the single reading, bit for bit; NaN where dry; a bad point
    // fails the call with nothing written.
    let points: Vec<f64> = (0..40)
        .flat_map(|k| [0.025 * k as f64 - 0.05, 0.02 * k as f64])
        .collect();
    let mut many = vec![-1.0; 40];
    assert_eq!(
        unsafe { mdbc_solver_pressures_at(s, points.as_ptr(), 40, many.as_mut_ptr()) },
        MdbcStatus::Ok
    );
    let mut dry = 0;
    for (k, &got) in many.iter().enumerate() {
        let mut one = 0.0;
        let status =
            unsafe { mdbc_solver_pressure_at(s, points[2 * k], points[2 * k + 1], &mut one) };
        if status == MdbcStatus::Dry {
            assert!(
                got.is_nan(),
                "point {k}: {got} where the single reading is dry"
            );
            dry += 1;
        } else {
            assert_eq!(status, MdbcStatus::Ok);
            assert_eq!(got.to_bits(), one.to_bits(), "point {k}");
        }
    }
    assert!(dry > 0 && dry < 40, "{dry} dry points of 40");
    let mut bad = points.clone();
    bad[11] = f64::INFINITY;
    let mut untouched = vec![-1.0; 40];
    expect(
        unsafe { mdbc_solver_pressures_at(s, bad.as_ptr(), 40, untouched.as_mut_ptr()) },
        MdbcStatus::InvalidArgument,
        "point 5",
    );
    assert!(untouched.iter().all(|&v| v == -1.0));
    expect(
        unsafe { mdbc_solver_pressures_at(s, std::ptr::null(), 40, untouched.as_mut_ptr()) },
        MdbcStatus::NullPointer,
        "points_xy",
    );
    expect(
        unsafe { mdbc_solver_pressures_at(s, points.as_ptr(), 40, std::ptr::null_mut()) },
        MdbcStatus::NullPointer,
        "pressures",
    );
    let mut eta = 0.0;
    assert_eq!(
        unsafe { mdbc_solver_surface_elevation(s, 0.5, &mut eta) },
        MdbcStatus::Ok
    );
    assert!((eta - depth).abs() < p.dx, "eta = {eta}");
    expect(
        unsafe { mdbc_solver_surface_elevation(s, 7.0, &mut eta) },
        MdbcStatus::Dry,
        "dry",
    );

    // Forces: the floor carries the water's weight, the left wall the hydrostatic thrust.
    let (mut fx, mut fy) = (0.0, 0.0);
    assert_eq!(
        unsafe { mdbc_solver_wall_force(s, 1, &mut fx, &mut fy) },
        MdbcStatus::Ok
    );
    let weight = RHO_G * depth * width;
    assert!(
        (fy + weight).abs() < 0.03 * weight,
        "floor force {fy}, expected {}",
        -weight
    );
    assert!(fx.abs() < 0.01 * weight, "floor fx {fx}");
    assert_eq!(
        unsafe { mdbc_solver_wall_force(s, 2, &mut fx, &mut fy) },
        MdbcStatus::Ok
    );
    let thrust = 0.5 * RHO_G * depth * depth;
    assert!(
        (fx + thrust).abs() < 0.06 * thrust,
        "left wall force {fx}, expected {}",
        -thrust
    );
    assert_eq!(
        unsafe { mdbc_solver_wall_force(s, 3, &mut fx, &mut fy) },
        MdbcStatus::Ok
    );
    assert!((fx - thrust).abs() < 0.06 * thrust, "right wall force {fx}");
    expect(
        unsafe { mdbc_solver_wall_force(s, 4, &mut fx, &mut fy) },
        MdbcStatus::UnknownWall,
        "no wall with id 4",
    );
    assert!(solver_message(s).contains("no wall with id 4"));

    // Short, NULL and missing buffers.
    let mut small = Fields {
        pos: vec![-7.0; 2 * (n - 1)],
        vel: vec![0.0; 2 * (n - 1)],
        p: vec![0.0; n - 1],
        kind: vec![0; n - 1],
        fs: vec![0; n - 1],
    };
    let mut got = 0usize;
    let st = unsafe {
        mdbc_solver_get_fields(
            s,
            small.pos.as_mut_ptr(),
            small.vel.as_mut_ptr(),
            small.p.as_mut_ptr(),
            small.kind.as_mut_ptr(),
            small.fs.as_mut_ptr(),
            n - 1,
            &mut got,
        )
    };
    expect(
        st,
        MdbcStatus::BufferTooSmall,
        &format!("hold {n} particles"),
    );
    assert_eq!(got, n);
    assert!(small.pos.iter().all(|&v| v == -7.0), "nothing copied");
    let st = unsafe {
        mdbc_solver_get_fields(
            s,
            small.pos.as_mut_ptr(),
            small.vel.as_mut_ptr(),
            null_mut(),
            small.kind.as_mut_ptr(),
            small.fs.as_mut_ptr(),
            n - 1,
            &mut got,
        )
    };
    expect(st, MdbcStatus::NullPointer, "pressure");

    // Wrong calls: moving a fixed wall, NULL outputs, bad times. The solver is unchanged.
    expect(
        unsafe { mdbc_solver_set_wall_velocity(s, 1, 0.1, 0.0) },
        MdbcStatus::WallNotMovable,
        "fixed",
    );
    expect(
        unsafe { mdbc_solver_set_wall_velocity(s, 9, 0.1, 0.0) },
        MdbcStatus::UnknownWall,
        "9",
    );
    expect(
        unsafe { mdbc_solver_step(s, null_mut()) },
        MdbcStatus::NullPointer,
        "report_out",
    );
    expect(
        unsafe { mdbc_solver_step(null_mut(), &mut report) },
        MdbcStatus::NullPointer,
        "solver",
    );
    expect(
        unsafe { mdbc_solver_step_with(s, f64::NAN, &mut report) },
        MdbcStatus::InvalidArgument,
        "time step",
    );
    expect(
        unsafe { mdbc_solver_step_with(s, -1e-4, &mut report) },
        MdbcStatus::InvalidArgument,
        "time step",
    );
    expect(
        unsafe { mdbc_solver_advance_to(s, 0.0, &mut report, &mut steps) },
        MdbcStatus::InvalidArgument,
        "behind",
    );
    expect(
        unsafe { mdbc_solver_advance_to(s, f64::NAN, &mut report, &mut steps) },
        MdbcStatus::InvalidArgument,
        "t_end",
    );
    let after = fields(s);
    assert_eq!(after.pos, f.pos);
    assert_eq!(after.p, f.p);
    let mut t2 = 0.0;
    assert_eq!(unsafe { mdbc_solver_time(s, &mut t2) }, MdbcStatus::Ok);
    assert_eq!(t2, report_time(s));
    assert_eq!(unsafe { mdbc_solver_step(s, &mut report) }, MdbcStatus::Ok);

    // VTK output.
    let dir = std::env::temp_dir().join(format!("mdbc_ffi_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("tank.vtp");
    let c_path = std::ffi::CString::new(file.to_str().unwrap()).unwrap();
    assert_eq!(
        unsafe { mdbc_solver_write_vtk(s, c_path.as_ptr()) },
        MdbcStatus::Ok
    );
    assert!(std::fs::metadata(&file).unwrap().len() > 0);
    let missing = std::ffi::CString::new(dir.join("no/such/dir/x.vtp").to_str().unwrap()).unwrap();
    expect(
        unsafe { mdbc_solver_write_vtk(s, missing.as_ptr()) },
        MdbcStatus::IoError,
        "no/such/dir",
    );
    expect(
        unsafe { mdbc_solver_write_vtk(s, null()) },
        MdbcStatus::NullPointer,
        "path",
    );
    std::fs::remove_dir_all(&dir).unwrap();
    unsafe { mdbc_solver_free(s) };
}

fn report_time(s: *mut MdbcSolver) -> f64 {
    let mut t = 0.0;
    assert_eq!(unsafe { mdbc_solver_time(s, &mut t) }, MdbcStatus::Ok);
    t
}

#[test]
fn a_failed_step_leaves_the_solver_as_it_was() {
    let g = tank(0.4, 0.2);
    let mut p = params(0.02);
    p.ppe_max_iterations = 1;
    p.ppe_tolerance = 1e-14;
    let s = solver(&p, g);
    unsafe { mdbc_geometry_free(g) };
    let before = fields(s);
    let mut report = MdbcStepReport::default();
    expect(
        unsafe { mdbc_solver_step(s, &mut report) },
        MdbcStatus::PpeNotConverged,
        "did not converge",
    );
    assert!(solver_message(s).contains("did not converge"));
    let mut steps = -1i64;
    expect(
        unsafe { mdbc_solver_advance_to(s, 0.01, &mut report, &mut steps) },
        MdbcStatus::PpeNotConverged,
        "did not converge",
    );
    assert_eq!(steps, 0);
    assert_eq!(report, MdbcStepReport::default());
    let after = fields(s);
    assert_eq!(before.pos, after.pos);
    assert_eq!(before.vel, after.vel);
    assert_eq!(before.p, after.p);
    assert_eq!(before.fs, after.fs);
    assert_eq!(report_time(s), 0.0);
    let mut n = -1i64;
    assert_eq!(unsafe { mdbc_solver_steps(s, &mut n) }, MdbcStatus::Ok);
    assert_eq!(n, 0);
    // The handle still answers.
    let mut pr = 0.0;
    assert_eq!(
        unsafe { mdbc_solver_pressure_at(s, 0.2, 0.1, &mut pr) },
        MdbcStatus::Ok
    );
    unsafe { mdbc_solver_free(s) };
}

#[test]
fn a_prescribed_wall_moves_and_feels_the_fluid() {
    // A piston (id 2) standing on the floor (id 1) at x = 0, a fixed wall at x = 0.4.
    let mut g = null_mut();
    assert_eq!(unsafe { mdbc_geometry_new(&mut g) }, MdbcStatus::Ok);
    let floor = [0.0, 0.0, 0.4, 0.0, 0.4, 0.3];
    let piston = [0.0, 0.3, 0.0, 0.0];
    let left = MdbcFluidSide::Left as i32;
    let noslip = MdbcWallCondition::NoSlip as i32;
    assert_eq!(
        unsafe { mdbc_geometry_add_wall(g, floor.as_ptr(), 3, 0, left, noslip, 0, 1) },
        MdbcStatus::Ok
    );
    assert_eq!(
        unsafe {
            mdbc_geometry_add_wall(
                g,
                piston.as_ptr(),
                2,
                0,
                left,
                noslip,
                MdbcWallMotion::Prescribed as i32,
                2,
            )
        },
        MdbcStatus::Ok
    );
    assert_eq!(
        unsafe { mdbc_geometry_add_fluid_rectangle(g, 0.0, 0.0, 0.4, 0.2) },
        MdbcStatus::Ok
    );
    let s = solver(&params(0.02), g);
    unsafe { mdbc_geometry_free(g) };
    expect(
        unsafe { mdbc_solver_set_wall_velocity(s, 2, f64::NAN, 0.0) },
        MdbcStatus::InvalidArgument,
        "vx",
    );
    assert_eq!(
        unsafe { mdbc_solver_set_wall_velocity(s, 2, 0.05, 0.0) },
        MdbcStatus::Ok
    );
    let before = fields(s);
    let mut report = MdbcStepReport::default();
    for _ in 0..3 {
        assert_eq!(
            unsafe { mdbc_solver_step_with(s, 1e-3, &mut report) },
            MdbcStatus::Ok,
            "{}",
            solver_message(s)
        );
    }
    let after = fields(s);
    // The piston's dummies (right after the fluid) moved by 3 ms * 0.05 m/s.
    let moved = (0..before.kind.len())
        .filter(|&i| {
            before.kind[i] == 1 && (after.pos[2 * i] - before.pos[2 * i] - 1.5e-4).abs() < 1e-12
        })
        .count();
    assert!(moved > 0);
    let (mut fx, mut fy) = (0.0, 0.0);
    assert_eq!(
        unsafe { mdbc_solver_wall_force(s, 2, &mut fx, &mut fy) },
        MdbcStatus::Ok
    );
    let thrust = 0.5 * RHO_G * 0.2 * 0.2;
    assert!(
        fx < -0.5 * thrust,
        "the water pushes the piston back: fx = {fx}"
    );
    unsafe { mdbc_solver_free(s) };
}

#[test]
fn two_handles_on_two_threads_match_one_after_the_other() {
    fn run() -> (Vec<f64>, Vec<f64>) {
        let g = tank(0.4, 0.2);
        let s = solver(&params(0.04), g);
        unsafe { mdbc_geometry_free(g) };
        let mut report = MdbcStepReport::default();
        for _ in 0..3 {
            assert_eq!(unsafe { mdbc_solver_step(s, &mut report) }, MdbcStatus::Ok);
        }
        let f = fields(s);
        unsafe { mdbc_solver_free(s) };
        (f.pos, f.p)
    }
    let first = run();
    let second = run();
    assert_eq!(first, second);
    let a = std::thread::spawn(run);
    let b = std::thread::spawn(run);
    assert_eq!(a.join().unwrap(), first);
    assert_eq!(b.join().unwrap(), first);
}

/// A handle from `mdbc_solver_create`, which must succeed.
fn created(p: &MdbcParams) -> *mut MdbcSolver {
    let mut s = null_mut();
    let st = unsafe { mdbc_solver_create(p, &mut s) };
    assert_eq!(st, MdbcStatus::Ok, "{}", thread_message());
    assert!(!s.is_null());
    s
}

#[test]
fn create_checks_its_arguments_and_parameters() {
    let good = params(0.02);
    let mut s = null_mut();
    expect(
        unsafe { mdbc_solver_create(null(), &mut s) },
        MdbcStatus::NullPointer,
        "params",
    );
    assert!(s.is_null());
    expect(
        unsafe { mdbc_solver_create(&good, null_mut()) },
        MdbcStatus::NullPointer,
        "solver_out",
    );
    let mut bad = good;
    bad.dx = f64::NAN;
    s = std::ptr::NonNull::dangling().as_ptr();
    expect(
        unsafe { mdbc_solver_create(&bad, &mut s) },
        MdbcStatus::InvalidParameter,
        "dx",
    );
    assert!(s.is_null(), "a failed create writes NULL");
    let mut bad = good;
    bad.ppe_preconditioner = 9;
    expect(
        unsafe { mdbc_solver_create(&bad, &mut s) },
        MdbcStatus::InvalidArgument,
        "ppe_preconditioner",
    );
    assert!(s.is_null());
    let s = created(&good);
    assert_eq!(solver_message(s), "");
    unsafe { mdbc_solver_free(s) };
}

#[test]
fn every_solver_function_before_the_geometry_gives_no_geometry() {
    let s = created(&params(0.02));
    let mut report = MdbcStepReport::default();
    let (mut x, mut y) = (0.0, 0.0);
    let (mut a, mut b) = (0usize, 0usize);
    let mut steps = 0i64;
    let (mut pos, mut vel, mut prs) = ([0.0; 2], [0.0; 2], [0.0; 1]);
    let (mut kind, mut fs) = ([0i32; 1], [0i32; 1]);
    let path = c"never_written.vtp";
    let calls: Vec<(&str, MdbcStatus)> = unsafe {
        vec![
            ("step", mdbc_solver_step(s, &mut report)),
            ("step_with", mdbc_solver_step_with(s, 1e-3, &mut report)),
            (
                "advance_to",
                mdbc_solver_advance_to(s, 0.01, &mut report, &mut steps),
            ),
            ("time", mdbc_solver_time(s, &mut x)),
            ("steps", mdbc_solver_steps(s, &mut steps)),
            (
                "particle_counts",
                mdbc_solver_particle_counts(s, &mut a, &mut b),
            ),
            (
                "get_fields",
                mdbc_solver_get_fields(
                    s,
                    pos.as_mut_ptr(),
                    vel.as_mut_ptr(),
                    prs.as_mut_ptr(),
                    kind.as_mut_ptr(),
                    fs.as_mut_ptr(),
                    1,
                    &mut a,
                ),
            ),
            ("pressure_at", mdbc_solver_pressure_at(s, 0.1, 0.1, &mut x)),
            (
                "pressures_at",
                mdbc_solver_pressures_at(s, [0.1, 0.1].as_ptr(), 1, &mut x),
            ),
            (
                "surface_elevation",
                mdbc_solver_surface_elevation(s, 0.1, &mut x),
            ),
            (
                "set_wall_velocity",
                mdbc_solver_set_wall_velocity(s, 1, 0.1, 0.0),
            ),
            ("wall_force", mdbc_solver_wall_force(s, 1, &mut x, &mut y)),
            ("write_vtk", mdbc_solver_write_vtk(s, path.as_ptr())),
            (
                "write_checkpoint",
                mdbc_solver_write_checkpoint(s, path.as_ptr()),
            ),
            (
                "read_checkpoint",
                mdbc_solver_read_checkpoint(s, path.as_ptr()),
            ),
        ]
    };
    for (name, status) in calls {
        assert_eq!(status, MdbcStatus::NoGeometry, "{name}");
    }
    assert!(thread_message().contains("no geometry"));
    assert!(solver_message(s).contains("mdbc_solver_set_geometry"));
    assert!(!std::path::Path::new("never_written.vtp").exists());
    let name = unsafe { CStr::from_ptr(mdbc_status_name(MdbcStatus::NoGeometry as i32)) };
    assert_eq!(name.to_str().unwrap(), "MDBC_STATUS_NO_GEOMETRY");
    // Still usable: a geometry, then a step.
    let g = tank(0.4, 0.1);
    assert_eq!(
        unsafe { mdbc_solver_set_geometry(s, g) },
        MdbcStatus::Ok,
        "{}",
        thread_message()
    );
    unsafe { mdbc_geometry_free(g) };
    assert_eq!(unsafe { mdbc_solver_step(s, &mut report) }, MdbcStatus::Ok);
    assert!(report.time > 0.0);
    unsafe { mdbc_solver_free(s) };
}

#[test]
fn set_geometry_checks_its_arguments_and_can_be_retried() {
    let p = params(0.02);
    let s = created(&p);
    let g = tank(0.4, 0.1);
    expect(
        unsafe { mdbc_solver_set_geometry(null_mut(), g) },
        MdbcStatus::NullPointer,
        "solver",
    );
    expect(
        unsafe { mdbc_solver_set_geometry(s, null()) },
        MdbcStatus::NullPointer,
        "geometry",
    );
    assert!(solver_message(s).contains("geometry"));

    // A geometry without fluid, then one with fluid outside the walls: both rejected, and the
    // handle stays without a geometry.
    let mut dry = null_mut();
    assert_eq!(unsafe { mdbc_geometry_new(&mut dry) }, MdbcStatus::Ok);
    let walls = [0.0, 0.0, 0.4, 0.0, 0.4, 0.3];
    assert_eq!(
        unsafe { mdbc_geometry_add_wall(dry, walls.as_ptr(), 3, 0, 0, 0, 0, 1) },
        MdbcStatus::Ok
    );
    let st = unsafe { mdbc_solver_set_geometry(s, dry) };
    assert_eq!(st, MdbcStatus::NoFluid);
    assert!(!solver_message(s).is_empty());
    let mut t = 0.0;
    assert_eq!(
        unsafe { mdbc_solver_time(s, &mut t) },
        MdbcStatus::NoGeometry
    );
    assert_eq!(
        unsafe { mdbc_geometry_add_fluid_rectangle(dry, 2.0, 2.0, 3.0, 3.0) },
        MdbcStatus::Ok
    );
    let st = unsafe { mdbc_solver_set_geometry(s, dry) };
    assert_eq!(st, MdbcStatus::GeometryError, "{}", thread_message());
    assert_eq!(
        unsafe { mdbc_solver_time(s, &mut t) },
        MdbcStatus::NoGeometry
    );
    unsafe { mdbc_geometry_free(dry) };

    // The good geometry, copied: freed straight away, the solver matches one from
    // `mdbc_solver_new` on the same input.
    assert_eq!(
        unsafe { mdbc_solver_set_geometry(s, g) },
        MdbcStatus::Ok,
        "{}",
        thread_message()
    );
    let reference = solver(&p, g);
    unsafe { mdbc_geometry_free(g) };
    let mut r1 = MdbcStepReport::default();
    let mut r2 = MdbcStepReport::default();
    assert_eq!(unsafe { mdbc_solver_step(s, &mut r1) }, MdbcStatus::Ok);
    assert_eq!(
        unsafe { mdbc_solver_step(reference, &mut r2) },
        MdbcStatus::Ok
    );
    assert_eq!(r1, r2);
    let (a, b) = (fields(s), fields(reference));
    assert_eq!(a.pos, b.pos);
    assert_eq!(a.vel, b.vel);
    assert_eq!(a.p, b.p);
    assert_eq!(a.kind, b.kind);
    assert_eq!(a.fs, b.fs);
    unsafe {
        mdbc_solver_free(reference);
        mdbc_solver_free(s);
    }
}

#[test]
fn a_second_geometry_is_refused_and_changes_nothing() {
    let s = created(&params(0.02));
    let g = tank(0.4, 0.1);
    assert_eq!(unsafe { mdbc_solver_set_geometry(s, g) }, MdbcStatus::Ok);
    let mut report = MdbcStepReport::default();
    assert_eq!(unsafe { mdbc_solver_step(s, &mut report) }, MdbcStatus::Ok);
    let before = fields(s);
    let t = report_time(s);

    let other = tank(0.6, 0.2);
    expect(
        unsafe { mdbc_solver_set_geometry(s, other) },
        MdbcStatus::GeometryAlreadySet,
        "already",
    );
    assert!(solver_message(s).contains("already"));
    expect(
        unsafe { mdbc_solver_set_geometry(s, g) },
        MdbcStatus::GeometryAlreadySet,
        "already",
    );
    let after = fields(s);
    assert_eq!(before.pos, after.pos);
    assert_eq!(before.vel, after.vel);
    assert_eq!(before.p, after.p);
    assert_eq!(report_time(s), t);
    let mut n = -1i64;
    assert_eq!(unsafe { mdbc_solver_steps(s, &mut n) }, MdbcStatus::Ok);
    assert_eq!(n, 1);

    // A solver from `mdbc_solver_new` has its geometry already.
    let built = solver(&params(0.02), g);
    expect(
        unsafe { mdbc_solver_set_geometry(built, other) },
        MdbcStatus::GeometryAlreadySet,
        "already",
    );
    unsafe {
        mdbc_geometry_free(other);
        mdbc_geometry_free(g);
        assert_eq!(mdbc_solver_step(s, &mut report), MdbcStatus::Ok);
        assert_eq!(mdbc_solver_step(built, &mut report), MdbcStatus::Ok);
        mdbc_solver_free(built);
        mdbc_solver_free(s);
    }
    let name = unsafe { CStr::from_ptr(mdbc_status_name(MdbcStatus::GeometryAlreadySet as i32)) };
    assert_eq!(name.to_str().unwrap(), "MDBC_STATUS_GEOMETRY_ALREADY_SET");
    assert_eq!(MdbcStatus::NoGeometry as i32, 16);
    assert_eq!(MdbcStatus::GeometryAlreadySet as i32, 17);
}

/// A checkpoint written through the ABI, read into a second solver built from the same
/// parameters and geometry, continues the run bit for bit: after 5 more steps both solvers have
/// the same fields, time and step count (the state covers everything a step reads, so any
/// difference, even of one bit, is a missing field). Then the errors: a missing file, a file with
/// one byte flipped (its checksum fails), a checkpoint of another case, NULL; each leaves the
/// solver exactly as it was, which the same comparison checks.
#[test]
fn a_checkpoint_continues_the_run_bit_for_bit_and_bad_ones_change_nothing() {
    let dir = std::env::temp_dir().join(format!("mdbc_ffi_ckpt_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("state.bin");
    let c_path = std::ffi::CString::new(path.to_str().unwrap()).unwrap();
    let g = tank(0.4, 0.2);
    let p = params(0.02);
    let a = solver(&p, g);
    let b = solver(&p, g);
    let mut report = MdbcStepReport::default();
    for _ in 0..8 {
        assert_eq!(unsafe { mdbc_solver_step(a, &mut report) }, MdbcStatus::Ok);
    }
    assert_eq!(
        unsafe { mdbc_solver_write_checkpoint(a, c_path.as_ptr()) },
        MdbcStatus::Ok,
        "{}",
        thread_message()
    );
    assert_eq!(
        unsafe { mdbc_solver_read_checkpoint(b, c_path.as_ptr()) },
        MdbcStatus::Ok,
        "{}",
        thread_message()
    );
    assert_eq!(report_time(b), report_time(a));
    for _ in 0..5 {
        assert_eq!(unsafe { mdbc_solver_step(a, &mut report) }, MdbcStatus::Ok);
        assert_eq!(unsafe { mdbc_solver_step(b, &mut report) }, MdbcStatus::Ok);
    }
    let same = |x: &Fields, y: &Fields| {
        assert_eq!(x.pos, y.pos);
        assert_eq!(x.vel, y.vel);
        assert_eq!(x.p, y.p);
        assert_eq!(x.fs, y.fs);
    };
    same(&fields(a), &fields(b));
    assert_eq!(report_time(a), report_time(b));
    let (mut na, mut nb) = (0i64, 0i64);
    assert_eq!(unsafe { mdbc_solver_steps(a, &mut na) }, MdbcStatus::Ok);
    assert_eq!(unsafe { mdbc_solver_steps(b, &mut nb) }, MdbcStatus::Ok);
    assert_eq!((na, nb), (13, 13));

    // Errors leave `b` as it was.
    let before = fields(b);
    let t_before = report_time(b);
    let missing = std::ffi::CString::new(dir.join("none.bin").to_str().unwrap()).unwrap();
    expect(
        unsafe { mdbc_solver_read_checkpoint(b, missing.as_ptr()) },
        MdbcStatus::IoError,
        "none.bin",
    );
    let mut bytes = std::fs::read(&path).unwrap();
    let mid = bytes.len() / 2;
    bytes[mid] ^= 0x10;
    let corrupt = dir.join("corrupt.bin");
    std::fs::write(&corrupt, &bytes).unwrap();
    let c_corrupt = std::ffi::CString::new(corrupt.to_str().unwrap()).unwrap();
    expect(
        unsafe { mdbc_solver_read_checkpoint(b, c_corrupt.as_ptr()) },
        MdbcStatus::BadCheckpoint,
        "not a valid checkpoint",
    );
    std::fs::write(&corrupt, &bytes[..mid]).unwrap();
    expect(
        unsafe { mdbc_solver_read_checkpoint(b, c_corrupt.as_ptr()) },
        MdbcStatus::BadCheckpoint,
        "not a valid checkpoint",
    );
    // A checkpoint of the same tank at another resolution.
    let other = solver(&params(0.025), g);
    let other_path = std::ffi::CString::new(dir.join("other.bin").to_str().unwrap()).unwrap();
    assert_eq!(
        unsafe { mdbc_solver_write_checkpoint(other, other_path.as_ptr()) },
        MdbcStatus::Ok
    );
    expect(
        unsafe { mdbc_solver_read_checkpoint(b, other_path.as_ptr()) },
        MdbcStatus::CheckpointMismatch,
        "dx",
    );
    expect(
        unsafe { mdbc_solver_read_checkpoint(b, std::ptr::null()) },
        MdbcStatus::NullPointer,
        "path",
    );
    expect(
        unsafe { mdbc_solver_write_checkpoint(b, std::ptr::null()) },
        MdbcStatus::NullPointer,
        "path",
    );
    // A directory cannot be written over.
    let c_dir = std::ffi::CString::new(dir.to_str().unwrap()).unwrap();
    assert_eq!(
        unsafe { mdbc_solver_write_checkpoint(b, c_dir.as_ptr()) },
        MdbcStatus::IoError
    );
    same(&fields(b), &before);
    assert_eq!(report_time(b), t_before);
    // And it still steps like `a`.
    assert_eq!(unsafe { mdbc_solver_step(a, &mut report) }, MdbcStatus::Ok);
    assert_eq!(unsafe { mdbc_solver_step(b, &mut report) }, MdbcStatus::Ok);
    same(&fields(a), &fields(b));
    for s in [a, b, other] {
        unsafe { mdbc_solver_free(s) };
    }
    unsafe { mdbc_geometry_free(g) };
    std::fs::remove_dir_all(&dir).unwrap();
}

/// HDF5 output through the ABI: two frames and two probe rows written from a still tank read
/// back through the Rust reader equal what the solver gave (fields bit for bit, times, steps,
/// probe values, the parameters attribute); a rejected probe name, a row of the wrong length,
/// a missing directory and NULL handles give their codes; closing NULL does nothing.
#[cfg(feature = "hdf5")]
#[test]
fn hdf5_frames_and_probes_read_back_as_written() {
    use mdbc_isph::output::hdf5::Hdf5Run;
    let dir = std::env::temp_dir().join(format!("mdbc_ffi_h5_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("run.h5");
    let c_path = std::ffi::CString::new(path.to_str().unwrap()).unwrap();
    let g = tank(0.4, 0.2);
    let s = solver(&params(0.02), g);
    unsafe { mdbc_geometry_free(g) };
    let names = [c"p_floor", c"p_wall"];
    let name_ptrs: Vec<*const std::ffi::c_char> = names.iter().map(|n| n.as_ptr()).collect();
    let mut h5: *mut MdbcHdf5 = std::ptr::null_mut();
    // A probe named `t` is refused (it is the time column).
    let bad = [c"t".as_ptr()];
    expect(
        unsafe { mdbc_hdf5_create(s, c_path.as_ptr(), bad.as_ptr(), 1, &mut h5) },
        MdbcStatus::InvalidArgument,
        "\"t\"",
    );
    assert!(h5.is_null());
    let missing = std::ffi::CString::new(dir.join("no/such/run.h5").to_str().unwrap()).unwrap();
    assert_eq!(
        unsafe { mdbc_hdf5_create(s, missing.as_ptr(), name_ptrs.as_ptr(), 2, &mut h5) },
        MdbcStatus::IoError
    );
    assert!(h5.is_null());
    expect(
        unsafe { mdbc_hdf5_create(s, c_path.as_ptr(), std::ptr::null(), 2, &mut h5) },
        MdbcStatus::NullPointer,
        "probe_names",
    );
    assert_eq!(
        unsafe { mdbc_hdf5_create(s, c_path.as_ptr(), name_ptrs.as_ptr(), 2, &mut h5) },
        MdbcStatus::Ok,
        "{}",
        thread_message()
    );
    assert!(!h5.is_null());
    let mut written = Vec::new();
    let mut rows = Vec::new();
    let mut report = MdbcStepReport::default();
    for _ in 0..2 {
        assert_eq!(unsafe { mdbc_solver_step(s, &mut report) }, MdbcStatus::Ok);
        let (mut pf, mut pw) = (0.0, 0.0);
        assert_eq!(
            unsafe { mdbc_solver_pressure_at(s, 0.2, 0.0, &mut pf) },
            MdbcStatus::Ok
        );
        assert_eq!(
            unsafe { mdbc_solver_pressure_at(s, 0.4, 0.05, &mut pw) },
            MdbcStatus::Ok
        );
        let t = report_time(s);
        assert_eq!(
            unsafe { mdbc_hdf5_append_probes(h5, t, [pf, pw].as_ptr(), 2) },
            MdbcStatus::Ok
        );
        rows.push((t, vec![pf, pw]));
        assert_eq!(unsafe { mdbc_hdf5_write_frame(h5, s) }, MdbcStatus::Ok);
        written.push((t, fields(s)));
    }
    expect(
        unsafe { mdbc_hdf5_append_probes(h5, 1.0, [0.0].as_ptr(), 1) },
        MdbcStatus::InvalidArgument,
        "1 probe values for a file of 2 probes",
    );
    expect(
        unsafe { mdbc_hdf5_append_probes(h5, f64::NAN, [0.0, 0.0].as_ptr(), 2) },
        MdbcStatus::InvalidArgument,
        "t",
    );
    assert_eq!(
        unsafe { mdbc_hdf5_write_frame(std::ptr::null_mut(), s) },
        MdbcStatus::NullPointer
    );
    assert_eq!(
        unsafe { mdbc_hdf5_write_frame(h5, std::ptr::null_mut()) },
        MdbcStatus::NullPointer
    );
    assert_eq!(unsafe { mdbc_hdf5_close(h5) }, MdbcStatus::Ok);
    assert_eq!(
        unsafe { mdbc_hdf5_close(std::ptr::null_mut()) },
        MdbcStatus::Ok
    );
    unsafe { mdbc_solver_free(s) };

    let run = Hdf5Run::open(&path).unwrap();
    assert_eq!(run.frame_count(), 2);
    assert_eq!(run.probe_names(), ["p_floor", "p_wall"]);
    assert_eq!(run.read_probes().unwrap(), rows);
    let attributes = run.attributes().unwrap();
    let params = attributes.iter().find(|(k, _)| k == "parameters").unwrap();
    assert!(params.1.contains("\"dx\":0.02"), "{}", params.1);
    for (k, (t, f)) in written.iter().enumerate() {
        let frame = run.read_frame(k).unwrap();
        assert_eq!(frame.time, *t);
        assert_eq!(frame.step, k as u64 + 1);
        let pos: Vec<f64> = frame
            .fields
            .position
            .iter()
            .flat_map(|v| [v.x, v.y])
            .collect();
        let p: Vec<f64> = frame.fields.pressure.clone();
        assert_eq!(pos, f.pos);
        assert_eq!(p, f.p);
    }
    drop(run);
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Without the `hdf5` feature the functions exist and say so.
#[cfg(not(feature = "hdf5"))]
#[test]
fn hdf5_without_the_feature_is_not_built() {
    let g = tank(0.4, 0.2);
    let s = solver(&params(0.02), g);
    unsafe { mdbc_geometry_free(g) };
    let mut h5: *mut MdbcHdf5 = std::ptr::null_mut();
    expect(
        unsafe { mdbc_hdf5_create(s, c"never.h5".as_ptr(), std::ptr::null(), 0, &mut h5) },
        MdbcStatus::NotBuilt,
        "--features hdf5",
    );
    assert!(h5.is_null());
    assert!(!std::path::Path::new("never.h5").exists());
    assert_eq!(
        unsafe { mdbc_hdf5_close(std::ptr::null_mut()) },
        MdbcStatus::Ok
    );
    unsafe { mdbc_solver_free(s) };
}

/// Threads of this process named as the handles' pools name theirs (`mdbc-isph-N`), polled
/// every 10 ms until `done` holds of the count or `seconds` have passed: threads name themselves
/// when they start and end asynchronously after their pool is dropped.
#[cfg(target_os = "linux")]
fn named_pool_threads(done: impl Fn(usize) -> bool, seconds: u64) -> usize {
    let count = || {
        std::fs::read_dir("/proc/self/task")
            .unwrap()
            .filter_map(|t| std::fs::read_to_string(t.ok()?.path().join("comm")).ok())
            .filter(|c| c.starts_with("mdbc-isph-"))
            .count()
    };
    let start = std::time::Instant::now();
    while !done(count()) && start.elapsed() < std::time::Duration::from_secs(seconds) {
        std::thread::sleep(std::time::Duration::from_millis(10));
    }
    count()
}

/// The threads of a handle's pool end once the pool is replaced or the handle freed: after 100
/// handles each given a pool of 3 threads, then one of 2, stepped and freed, the process is back
/// to a few named pool threads (the other tests of this binary hold at most 4 at a time), where
/// pools that outlived their handles would leave 500. A pool's threads end asynchronously after
/// it is dropped, so the count is polled for up to 10 s.
#[test]
fn the_pools_of_freed_handles_end_their_threads() {
    let g = tank(0.2, 0.1);
    let p = params(0.02);
    let mut report = MdbcStepReport::default();
    for _ in 0..100 {
        let s = solver(&p, g);
        assert_eq!(unsafe { mdbc_solver_set_threads(s, 3) }, MdbcStatus::Ok);
        assert_eq!(unsafe { mdbc_solver_step(s, &mut report) }, MdbcStatus::Ok);
        assert_eq!(unsafe { mdbc_solver_set_threads(s, 2) }, MdbcStatus::Ok);
        assert_eq!(unsafe { mdbc_solver_step(s, &mut report) }, MdbcStatus::Ok);
        unsafe { mdbc_solver_free(s) };
    }
    unsafe { mdbc_geometry_free(g) };
    #[cfg(target_os = "linux")]
    {
        let n = named_pool_threads(|n| n <= 8, 10);
        assert!(n <= 8, "{n} pool threads left");
    }
}

/// Threads per handle: a handle on a pool of its own with 1 thread and one with 3 take the same
/// steps as one on the shared pool, bit for bit (the parallel sums do not depend on the thread
/// count); the counts read back; the pool's threads exist (by name, on Linux); a count above the
/// limit is refused and the handle keeps its pool; 0 puts it back on the shared pool.
#[test]
fn a_handle_runs_on_threads_of_its_own_with_the_same_results() {
    let g = tank(1.0, 0.5);
    let p = params(0.01);
    let (one, three, shared) = (solver(&p, g), solver(&p, g), solver(&p, g));
    unsafe { mdbc_geometry_free(g) };
    let threads = |s: *mut MdbcSolver| {
        let mut n = 0usize;
        assert_eq!(unsafe { mdbc_solver_threads(s, &mut n) }, MdbcStatus::Ok);
        n
    };
    assert_eq!(unsafe { mdbc_solver_set_threads(one, 1) }, MdbcStatus::Ok);
    assert_eq!(unsafe { mdbc_solver_set_threads(three, 3) }, MdbcStatus::Ok);
    assert_eq!(threads(one), 1);
    assert_eq!(threads(three), 3);
    assert_eq!(threads(shared), rayon::current_num_threads());
    // A new thread names itself when it starts running, which can be after the pool is built:
    // the count is polled for up to 5 s (on a loaded machine the start takes milliseconds).
    #[cfg(target_os = "linux")]
    {
        let n = named_pool_threads(|n| n >= 4, 5);
        assert!(n >= 4, "{n} pool threads");
    }
    let mut report = MdbcStepReport::default();
    for _ in 0..4 {
        for s in [one, three, shared] {
            assert_eq!(unsafe { mdbc_solver_step(s, &mut report) }, MdbcStatus::Ok);
        }
    }
    let (a, b, c) = (fields(one), fields(three), fields(shared));
    assert!(a.p.iter().any(|&v| v > 0.0));
    for f in [&b, &c] {
        assert_eq!(a.pos, f.pos);
        assert_eq!(a.vel, f.vel);
        assert_eq!(a.p, f.p);
    }
    expect(
        unsafe { mdbc_solver_set_threads(std::ptr::null_mut(), 1) },
        MdbcStatus::NullPointer,
        "solver",
    );
    expect(
        unsafe { mdbc_solver_set_threads(three, 5000) },
        MdbcStatus::InvalidArgument,
        "at most 1024",
    );
    assert_eq!(threads(three), 3);
    expect(
        unsafe { mdbc_solver_threads(three, std::ptr::null_mut()) },
        MdbcStatus::NullPointer,
        "n_out",
    );
    assert_eq!(unsafe { mdbc_solver_set_threads(three, 0) }, MdbcStatus::Ok);
    assert_eq!(threads(three), rayon::current_num_threads());
    assert_eq!(
        unsafe { mdbc_solver_step(three, &mut report) },
        MdbcStatus::Ok
    );
    for s in [one, three, shared] {
        unsafe { mdbc_solver_free(s) };
    }
}

#[test]
fn the_piston_wave_maker_of_the_c_interface_is_the_case_files_piston() {
    use mdbc_isph::case::Case;
    use mdbc_isph::ffi::waves::*;
    // The same waves through a case file (gravity 9.81) and through `mdbc_piston_init`: the
    // same displacement and velocity, bit for bit, through the ramp and after it, for both
    // orders.
    for order in [1, 2] {
        let text = format!(
            "t_end = 0.1\n[parameters]\ndx = 0.05\n[[walls]]\nid = 1\n\
             points = [[0.0, 0.0], [3.0, 0.0], [3.0, 0.8]]\nfluid_side = \"left\"\n\
             [[walls]]\nid = 2\npoints = [[0.0, 0.8], [0.0, 0.0]]\nfluid_side = \"left\"\n\
             [[fluid]]\ntype = \"rectangle\"\nmin = [0.0, 0.0]\nmax = [3.0, 0.266]\n\
             [[motions]]\ntype = \"piston\"\nwall = 2\nwave_height = 0.1\nperiod = 1.3\n\
             depth = 0.266\nramp = 2.6\norder = {order}\n"
        );
        let case = Case::parse(&text, "piston.toml").unwrap();
        let maker = case.motions[0].piston().unwrap().unwrap();
        let mut p = MdbcPiston {
            height: 0.0,
            depth: 0.0,
            wave_number: 0.0,
            omega: 0.0,
            stroke: 0.0,
            ramp: 0.0,
            second_order: 0.0,
        };
        let s = unsafe { mdbc_piston_init(0.1, 1.3, 0.266, 2.6, order, 9.81, &mut p) };
        assert_eq!(s, MdbcStatus::Ok);
        assert_eq!(p, MdbcPiston::from(maker));
        for t in [-1.0, 0.0, 0.7, 2.59, 3.3, 8.0] {
            let (mut x, mut v) = (f64::NAN, f64::NAN);
            let s = unsafe { mdbc_piston_motion(&p, t, &mut x, &mut v) };
            assert_eq!(s, MdbcStatus::Ok);
            assert_eq!(
                (x, v),
                (maker.displacement(t), maker.velocity(t)),
                "t = {t}"
            );
            assert_eq!(v, case.motions[0].velocity(t).x, "t = {t}");
        }
    }
    // An order the theory does not have, and a wave beyond Madsen's limit with order 2, are
    // refused with a message and leave the output as it was.
    let mut p = MdbcPiston::from(
        mdbc_isph::waves::PistonWaveMaker::from_period(0.1, 1.3, 0.266, 2.6, 9.81).unwrap(),
    );
    let before = p;
    for (order, period, words) in [(0, 1.3, "order"), (2, 3.0, "8 pi^2 / 3")] {
        let s = unsafe { mdbc_piston_init(0.1, period, 0.5, 2.6, order, 9.81, &mut p) };
        assert_eq!(s, MdbcStatus::InvalidArgument);
        assert!(thread_message().contains(words), "{}", thread_message());
        assert_eq!(p, before);
    }
}
