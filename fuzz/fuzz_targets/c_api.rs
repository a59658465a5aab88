//! Fuzzes the C interface: the input is read as a sequence of calls of the `extern "C"`
//! functions of `mdbc_isph::ffi`, with NULL pointers, short buffers, NaN, infinite, huge and
//! negative numbers, enum integers with no meaning, and calls in any order. The harness keeps
//! track of the live handles and passes only live handles or NULL (never a freed one).
//!
//! Checked on every call: the status is one of the codes of the header; a failure leaves a
//! message on the thread and on the (live) handle; NULL handles give `NULL_POINTER`; a solver
//! without geometry gives `NO_GEOMETRY`; a second geometry gives `GEOMETRY_ALREADY_SET`; after
//! a failed call the handle still answers a valid call; a failed step leaves the solver as it
//! was (time, step count, every field bit for bit); buffers are never written past their length
//! (AddressSanitizer) and short ones are refused with `BUFFER_TOO_SMALL` and the length needed;
//! a checkpoint written and read back leaves the solver where it was, and a file of fuzzed bytes
//! (half of them framed with a valid header and checksum, so that the decoder reads them) is
//! refused as `BAD_CHECKPOINT` with the solver unchanged; a handle's thread count reads back.
//! A panic anywhere, caught by the library or not, aborts the process (libFuzzer's panic hook),
//! so `MDBC_STATUS_PANIC` is never expected.
//!
//! The physics is kept cheap: at most a few steps per input, and a geometry is handed to a
//! solver only when the lattice points its generation visits stay few (`cost::visits`).

#![no_main]

#[path = "cost.rs"]
mod cost;

use std::ffi::{c_char, CStr};
use std::ptr::{null, null_mut};

use arbitrary::Unstructured;
use libfuzzer_sys::fuzz_target;
use mdbc_isph::ffi::geometry::*;
use mdbc_isph::ffi::params::*;
use mdbc_isph::ffi::solver::*;
use mdbc_isph::ffi::status::*;
use mdbc_isph::ffi::waves::*;
use mdbc_isph::ffi::*;

/// Calls read from one input.
const MAX_CALLS: usize = 64;
/// The highest status code of the header.
const LAST_CODE: i32 = MdbcStatus::CheckpointMismatch as i32;
/// Threads a handle may be given.
const MAX_THREADS: usize = 1024;
/// Solver steps (of any kind) per input.
const MAX_STEPS: i64 = 5;
/// Live handles of each kind.
const MAX_HANDLES: usize = 3;
/// Lattice points that generation may visit for a geometry to be handed to a solver.
const MAX_VISITS: f64 = 2_500.0;
/// Points of one array argument.
const MAX_POINTS: usize = 12;
/// Largest `ppe_max_iterations` handed to the library (a PPE that does not converge iterates
/// this often).
const MAX_PPE_ITERATIONS: i32 = 60;

/// What the harness knows of the content of a geometry handle: what the library accepted.
#[derive(Clone, Default)]
struct Shadow {
    /// Walls: (id, points, closed).
    walls: Vec<(i32, Vec<[f64; 2]>, bool)>,
    /// Fluid regions as bounding boxes.
    regions: Vec<([f64; 2], [f64; 2])>,
    explicit: usize,
}

struct Geom {
    ptr: *mut MdbcGeometry,
    shadow: Shadow,
}

struct Slv {
    ptr: *mut MdbcSolver,
    params: MdbcParams,
    built: bool,
    /// Length of the last step that succeeded: `advance_to` goes at most a few of these.
    last_dt: Option<f64>,
}

struct State {
    geoms: Vec<Geom>,
    solvers: Vec<Slv>,
    params: MdbcParams,
    steps_left: i64,
    vtk_path: std::path::PathBuf,
    checkpoint_path: std::path::PathBuf,
}

impl Drop for State {
    fn drop(&mut self) {
        for g in self.geoms.drain(..) {
            unsafe { mdbc_geometry_free(g.ptr) };
        }
        for s in self.solvers.drain(..) {
            unsafe { mdbc_solver_free(s.ptr) };
        }
    }
}

fn default_params() -> MdbcParams {
    let mut p = std::mem::MaybeUninit::<MdbcParams>::uninit();
    let s = unsafe { mdbc_params_init(p.as_mut_ptr()) };
    assert_eq!(s, MdbcStatus::Ok);
    let mut p = unsafe { p.assume_init() };
    // Coarse and cheap: a 0.4 m tank has 8 x 8 lattice points.
    p.dx = 0.05;
    p.ppe_max_iterations = 40;
    p
}

/// The status is one of the header's codes and has a name.
fn check_code(s: MdbcStatus) {
    let code = s as i32;
    assert!((0..=LAST_CODE).contains(&code), "status {code}");
    let name = unsafe { CStr::from_ptr(mdbc_status_name(code)) };
    assert_ne!(name.to_bytes(), b"MDBC_STATUS_UNKNOWN");
    assert_ne!(s, MdbcStatus::Panic, "a panic was caught in the library");
}

/// This thread's last error message.
fn thread_message() -> Vec<u8> {
    let mut len = 0usize;
    let s = unsafe { mdbc_last_error_message(null_mut(), 0, &mut len) };
    assert!(s == MdbcStatus::BufferTooSmall);
    let mut buf = vec![0 as c_char; len + 1];
    let s = unsafe { mdbc_last_error_message(buf.as_mut_ptr(), buf.len(), &mut len) };
    assert_eq!(s, MdbcStatus::Ok);
    let m = unsafe { CStr::from_ptr(buf.as_ptr()) }.to_bytes().to_vec();
    assert_eq!(m.len(), len, "the message holds a NUL");
    m
}

fn solver_message(s: *const MdbcSolver) -> Vec<u8> {
    let mut len = 0usize;
    let st = unsafe { mdbc_solver_last_error(s, null_mut(), 0, &mut len) };
    assert_eq!(st, MdbcStatus::BufferTooSmall);
    let mut buf = vec![0 as c_char; len + 1];
    let st = unsafe { mdbc_solver_last_error(s, buf.as_mut_ptr(), buf.len(), &mut len) };
    assert_eq!(st, MdbcStatus::Ok);
    unsafe { CStr::from_ptr(buf.as_ptr()) }.to_bytes().to_vec()
}

fn geometry_message(g: *const MdbcGeometry) -> Vec<u8> {
    let mut len = 0usize;
    let st = unsafe { mdbc_geometry_last_error(g, null_mut(), 0, &mut len) };
    assert_eq!(st, MdbcStatus::BufferTooSmall);
    let mut buf = vec![0 as c_char; len + 1];
    let st = unsafe { mdbc_geometry_last_error(g, buf.as_mut_ptr(), buf.len(), &mut len) };
    assert_eq!(st, MdbcStatus::Ok);
    unsafe { CStr::from_ptr(buf.as_ptr()) }.to_bytes().to_vec()
}

/// A guarded call's status: a known code, and a failure leaves a thread message.
fn guarded(s: MdbcStatus) -> MdbcStatus {
    check_code(s);
    if s != MdbcStatus::Ok {
        assert!(!thread_message().is_empty(), "{s:?} without a message");
    }
    s
}

/// A real number: mostly on a coarse grid of a tank's size, sometimes special.
fn real(u: &mut Unstructured) -> f64 {
    let tag: u8 = u.arbitrary().unwrap_or(0);
    match tag {
        0..=199 => f64::from(tag % 40) * 0.05 - 0.5,
        200 => f64::NAN,
        201 => f64::INFINITY,
        202 => f64::NEG_INFINITY,
        203 => 0.0,
        204 => -0.0,
        205 => 1e300,
        206 => -1e300,
        207 => 1e-300,
        208 => f64::MIN_POSITIVE,
        209 => 5e-324,
        210 => 1e17,
        211 => -1e9,
        212 => f64::MAX,
        213 => 1e6,
        214 => -1.0,
        215 => 1.0 + f64::EPSILON,
        216..=239 => f64::from(u.arbitrary::<i16>().unwrap_or(0)) * 1e-3,
        _ => f64::from_bits(u.arbitrary().unwrap_or(0)),
    }
}

/// An `int32_t` argument: mostly small, sometimes out of any range.
fn int(u: &mut Unstructured) -> i32 {
    let tag: u8 = u.arbitrary().unwrap_or(0);
    match tag {
        0..=223 => i32::from(tag % 4),
        224 => -1,
        225 => i32::MIN,
        226 => i32::MAX,
        227 => 2,
        228 => 1000,
        _ => u.arbitrary().unwrap_or(0),
    }
}

/// A count argument: mostly the true length, sometimes more (never passed with a buffer), fewer
/// or absurd.
fn count(u: &mut Unstructured, len: usize) -> usize {
    match u.arbitrary::<u8>().unwrap_or(0) {
        0..=199 => len,
        200..=219 => len.saturating_sub(1),
        220..=229 => 0,
        230 => usize::MAX,
        231 => usize::MAX / 2,
        232 => isize::MAX as usize / 8 + 1,
        _ => len / 2,
    }
}

/// Points for a wall or polygon: a shape of the coarse grid or arbitrary numbers.
fn points(u: &mut Unstructured) -> Vec<f64> {
    match u.arbitrary::<u8>().unwrap_or(0) % 8 {
        // The tank of the C example: left wall, floor, right wall.
        0 => vec![0.0, 0.5, 0.0, 0.0, 1.0, 0.0, 1.0, 0.5],
        // A closed box, counter-clockwise.
        1 => vec![0.0, 0.0, 0.6, 0.0, 0.6, 0.6, 0.0, 0.6],
        // A floor.
        2 => vec![-0.2, 0.0, 1.2, 0.0],
        _ => {
            let n = u.int_in_range(0..=MAX_POINTS).unwrap_or(0);
            (0..2 * n).map(|_| real(u)).collect()
        }
    }
}

/// An input pointer for `xy` with `n` points claimed: NULL, or the data when `n` fits in it.
/// Returns `None` when the count would overrun the data (never passed: that is the caller's
/// undefined behaviour, not the library's).
fn array_arg(u: &mut Unstructured, xy: &[f64], per: usize) -> Option<(*const f64, usize)> {
    let n = count(u, xy.len() / per);
    let null_it = u.ratio(1, 16).unwrap_or(false);
    if null_it {
        return Some((null(), n));
    }
    match n.checked_mul(per) {
        Some(l) if l <= xy.len() => Some((if xy.is_empty() { null() } else { xy.as_ptr() }, n)),
        // An absurd count with a real pointer: the library must refuse it before reading.
        _ if n > isize::MAX as usize / 16 => Some((xy.as_ptr(), n)),
        _ => None,
    }
}

/// Geometry handle argument: a live one (index) or NULL.
fn pick_geom(u: &mut Unstructured, st: &State) -> Option<usize> {
    if st.geoms.is_empty() || u.ratio(1, 10).unwrap_or(false) {
        None
    } else {
        Some(u.choose_index(st.geoms.len()).unwrap_or(0))
    }
}

fn pick_solver(u: &mut Unstructured, st: &State) -> Option<usize> {
    if st.solvers.is_empty() || u.ratio(1, 10).unwrap_or(false) {
        None
    } else {
        Some(u.choose_index(st.solvers.len()).unwrap_or(0))
    }
}

fn gptr(st: &State, k: Option<usize>) -> *mut MdbcGeometry {
    k.map_or(null_mut(), |k| st.geoms[k].ptr)
}

fn sptr(st: &State, k: Option<usize>) -> *mut MdbcSolver {
    k.map_or(null_mut(), |k| st.solvers[k].ptr)
}

/// After a failed call on a live geometry: its message is set and it takes a valid call.
fn geometry_still_usable(g: *mut MdbcGeometry) {
    assert!(!geometry_message(g).is_empty());
    let s = unsafe { mdbc_geometry_add_fluid_particles(g, null(), 0) };
    assert_eq!(s, MdbcStatus::Ok);
}

/// After a failed call on a live solver: its message is set and it takes a valid call.
fn solver_still_usable(s: *mut MdbcSolver, built: bool) {
    assert!(!solver_message(s).is_empty());
    let mut t = 0.0;
    let st = unsafe { mdbc_solver_time(s, &mut t) };
    if built {
        assert_eq!(st, MdbcStatus::Ok);
        assert!(t.is_finite() && t >= 0.0);
    } else {
        assert_eq!(st, MdbcStatus::NoGeometry);
    }
}

/// The result of a guarded call on a solver handle (NULL or live).
fn on_solver(st: &State, k: Option<usize>, s: MdbcStatus, needs_geometry: bool) -> MdbcStatus {
    guarded(s);
    match k {
        None => assert_eq!(s, MdbcStatus::NullPointer),
        Some(k) => {
            let h = &st.solvers[k];
            if needs_geometry && !h.built {
                assert_eq!(s, MdbcStatus::NoGeometry);
            }
            if s != MdbcStatus::Ok {
                solver_still_usable(h.ptr, h.built);
            }
        }
    }
    s
}

fn on_geometry(st: &State, k: Option<usize>, s: MdbcStatus) -> MdbcStatus {
    guarded(s);
    match k {
        None => assert_eq!(s, MdbcStatus::NullPointer),
        Some(k) if s != MdbcStatus::Ok => geometry_still_usable(st.geoms[k].ptr),
        Some(_) => {}
    }
    s
}

/// Dummy layers as the library derives them.
fn layers(p: &MdbcParams) -> f64 {
    if p.n_layers > 0 {
        f64::from(p.n_layers)
    } else {
        (2.0 * p.h_over_dx - 1e-9).ceil()
    }
}

/// Whether the geometry is small enough to hand to a solver built with `p`.
fn cheap(g: &Shadow, p: &MdbcParams) -> bool {
    let walls: Vec<(Vec<[f64; 2]>, bool)> =
        g.walls.iter().map(|(_, p, c)| (p.clone(), *c)).collect();
    cost::visits(&walls, &g.regions, g.explicit, p.dx, layers(p)) <= MAX_VISITS
}

/// A C string argument: NULL, valid UTF-8 from a list, or bytes that are not UTF-8.
fn c_string(u: &mut Unstructured, words: &[&'static [u8]]) -> Option<Vec<u8>> {
    let k = u.int_in_range(0..=words.len() + 1).unwrap_or(0);
    if k == words.len() {
        return None;
    }
    let mut v = if k == words.len() + 1 {
        vec![0xff, 0xfe, b'x']
    } else {
        words[k].to_vec()
    };
    v.push(0);
    Some(v)
}

/// Positions, velocities, pressures, kinds and free-surface flags.
type Fields = (Vec<f64>, Vec<f64>, Vec<f64>, Vec<i32>, Vec<i32>);

fn fields(s: *mut MdbcSolver, n: usize) -> Fields {
    let mut pos = vec![0.0; 2 * n];
    let mut vel = vec![0.0; 2 * n];
    let mut prs = vec![0.0; n];
    let mut kind = vec![0; n];
    let mut fs = vec![0; n];
    let mut n_out = 0;
    let st = unsafe {
        mdbc_solver_get_fields(
            s,
            pos.as_mut_ptr(),
            vel.as_mut_ptr(),
            prs.as_mut_ptr(),
            kind.as_mut_ptr(),
            fs.as_mut_ptr(),
            n,
            &mut n_out,
        )
    };
    assert_eq!(st, MdbcStatus::Ok);
    assert_eq!(n_out, n);
    (pos, vel, prs, kind, fs)
}

/// Time, step count, particle counts and every field, bit for bit.
#[derive(PartialEq)]
struct Snapshot {
    time: u64,
    steps: i64,
    counts: (usize, usize),
    bits: Vec<u64>,
    flags: Vec<i32>,
}

fn snapshot(s: *mut MdbcSolver) -> Snapshot {
    let mut t = 0.0;
    let mut steps = 0;
    let (mut nf, mut nd) = (0, 0);
    unsafe {
        assert_eq!(mdbc_solver_time(s, &mut t), MdbcStatus::Ok);
        assert_eq!(mdbc_solver_steps(s, &mut steps), MdbcStatus::Ok);
        assert_eq!(
            mdbc_solver_particle_counts(s, &mut nf, &mut nd),
            MdbcStatus::Ok
        );
    }
    let (pos, vel, prs, kind, fs) = fields(s, nf + nd);
    let bits = pos
        .iter()
        .chain(&vel)
        .chain(&prs)
        .map(|v| v.to_bits())
        .collect();
    let flags = kind.into_iter().chain(fs).collect();
    Snapshot {
        time: t.to_bits(),
        steps,
        counts: (nf, nd),
        bits,
        flags,
    }
}

/// Checks the report of a step that succeeded against the solver.
fn check_report(s: *mut MdbcSolver, r: &MdbcStepReport, before: &Snapshot) {
    let after = snapshot(s);
    assert_eq!(after.steps, before.steps + 1);
    assert_eq!(after.time, r.time.to_bits());
    assert!(r.dt.is_finite() && r.dt > 0.0, "dt = {}", r.dt);
    assert_eq!(r.n_fluid as usize, after.counts.0);
    assert_eq!(after.counts, before.counts);
    assert!(r.n_free_surface >= 0 && r.n_free_surface <= r.n_fluid);
    assert!(r.n_active_dummies >= 0 && r.n_active_dummies as usize <= after.counts.1);
}

/// A step call: at most `MAX_STEPS` per input; a failure leaves the solver as it was.
/// `by_rule`: the step length is the parameters' rule (kept for `advance_to`).
fn step_call(
    st: &mut State,
    k: Option<usize>,
    call: impl FnOnce(*mut MdbcSolver, *mut MdbcStepReport) -> MdbcStatus,
    null_report: bool,
    by_rule: bool,
) {
    let p = sptr(st, k);
    let built = k.is_some_and(|k| st.solvers[k].built);
    if built && !null_report {
        if st.steps_left <= 0 {
            return;
        }
        st.steps_left -= 1;
    }
    let before = built.then(|| snapshot(p));
    let mut report = MdbcStepReport::default();
    let rp: *mut MdbcStepReport = if null_report { null_mut() } else { &mut report };
    let s = on_solver(st, k, call(p, rp), true);
    if let Some(before) = before {
        if s == MdbcStatus::Ok {
            check_report(p, &report, &before);
            if let (Some(k), true) = (k, by_rule) {
                st.solvers[k].last_dt = Some(report.dt);
            }
        } else {
            assert!(
                snapshot(p) == before,
                "a failed step ({s:?}) changed the solver"
            );
        }
    }
}

fn set_param(u: &mut Unstructured, p: &mut MdbcParams) {
    let v = real(u);
    let i = int(u);
    match u.int_in_range(0..=51u8).unwrap_or(0) {
        0 => p.dx = v,
        1 => p.h_over_dx = v,
        2 => p.n_layers = i,
        3 => p.rho = v,
        4 => p.nu = v,
        5 => p.gravity_x = v,
        6 => p.gravity_y = v,
        7 => p.time_stepping = i,
        8 => p.fixed_dt = v,
        9 => p.cfl = v,
        10 => p.dt_max = v,
        11 => p.free_surface_threshold = v,
        12 => p.shift_coefficient = v,
        13 => p.shift_max_fraction = v,
        14 => p.c_cut_beta = v,
        15 => p.c_cut = i,
        16 => p.c_van = i,
        17 => p.first_order_mirror = i,
        18 => p.mirror_includes_dummies = i,
        19 => p.volume_relaxation = v,
        20 => p.ppe_tolerance = v,
        21 => p.ppe_max_iterations = i.min(MAX_PPE_ITERATIONS),
        22 => p.ppe_preconditioner = i,
        23 => p.reorder_interval = i,
        24 => p.correction_min_eigenvalue = v,
        25 => p.wall_guard = i,
        26 => p.volume_error_limit = v,
        27 => p.clamp_negative_pressure = i,
        28 => p.shift_velocity_coefficient = v,
        29 => p.particle_collisions = i,
        30 => p.correction_eigenvalue_floor = v,
        31 => p.collision_distance = v,
        32 => p.damping_zone_start = v,
        33 => p.damping_zone_end = v,
        34 => p.damping_alpha = v,
        35 => p.damping_reference_dt = v,
        36 => p.remove_escaped_fluid = i,
        37 => p.turbulence = i,
        38 => p.turbulence_k0 = v,
        39 => p.turbulence_eps0 = v,
        40 => p.ppe_amg_reuse = i,
        41 => p.divergence_relaxation = v,
        42 => p.free_surface_interior_eigenvalue = v,
        43 => p.ppe_ilu_blocks = i,
        44 => p.shift_velocity_correction = i,
        45 => p.edge_velocity_fill = v,
        46 => p.log_law_wall_shear = i,
        47 => p.free_surface_connected = i,
        48 => p.free_surface_depth = v,
        49 => p.shift_pairing_coefficient = v,
        50 => p.pressure_gradient = i,
        _ => *p = default_params(),
    }
    // A wide kernel makes every particle a neighbour of hundreds: slow steps, nothing new.
    if p.h_over_dx > 2.0 && p.h_over_dx <= 4.0 {
        p.h_over_dx = 2.0;
    }
    // A coarse spacing keeps particle counts small; finer ones are refused by `cheap`.
    if p.dx.is_finite() && p.dx > 0.0 && p.dx < 0.04 {
        p.dx = 0.04;
    }
}

/// Reads the message functions with a buffer of exactly `capacity` bytes.
fn message_call(u: &mut Unstructured, st: &State) {
    let capacity = match u.arbitrary::<u8>().unwrap_or(0) % 4 {
        0 => 0,
        1 => 1,
        2 => u.int_in_range(2..=16).unwrap_or(2),
        _ => 512,
    };
    let mut buf = vec![0x55 as c_char; capacity];
    // NULL: allowed with capacity 0, refused otherwise.
    let null_buf = if capacity == 0 {
        u.ratio(1, 2).unwrap_or(false)
    } else {
        u.ratio(1, 16).unwrap_or(false)
    };
    let bp = if null_buf {
        null_mut()
    } else {
        buf.as_mut_ptr()
    };
    let null_len = u.ratio(1, 16).unwrap_or(false);
    let mut len = usize::MAX;
    let lp: *mut usize = if null_len { null_mut() } else { &mut len };
    let which = u.arbitrary::<u8>().unwrap_or(0) % 3;
    let before = thread_message();
    let (s, handle_null) = match which {
        0 => (unsafe { mdbc_last_error_message(bp, capacity, lp) }, false),
        1 => {
            let k = pick_geom(u, st);
            let g = gptr(st, k);
            (
                unsafe { mdbc_geometry_last_error(g, bp, capacity, lp) },
                g.is_null(),
            )
        }
        _ => {
            let k = pick_solver(u, st);
            let h = sptr(st, k);
            (
                unsafe { mdbc_solver_last_error(h, bp, capacity, lp) },
                h.is_null(),
            )
        }
    };
    check_code(s);
    assert_eq!(thread_message(), before, "reading a message changed it");
    if null_len || handle_null || (bp.is_null() && capacity > 0) {
        assert_eq!(s, MdbcStatus::NullPointer);
        return;
    }
    assert_ne!(len, usize::MAX);
    if capacity == 0 {
        assert_eq!(s, MdbcStatus::BufferTooSmall);
        return;
    }
    let written = buf.iter().position(|&c| c == 0).expect("NUL-terminated");
    assert_eq!(written, len.min(capacity - 1));
    let want = if len < capacity {
        MdbcStatus::Ok
    } else {
        MdbcStatus::BufferTooSmall
    };
    assert_eq!(s, want);
}

fn one_call(u: &mut Unstructured, st: &mut State) -> arbitrary::Result<()> {
    let op: u8 = u.arbitrary()?;
    match op % 32 {
        // mdbc_geometry_new
        0 => {
            if st.geoms.len() >= MAX_HANDLES || u.ratio(1, 8)? {
                let s = guarded(unsafe { mdbc_geometry_new(null_mut()) });
                assert_eq!(s, MdbcStatus::NullPointer);
            } else {
                let mut g = null_mut();
                let s = guarded(unsafe { mdbc_geometry_new(&mut g) });
                assert_eq!(s, MdbcStatus::Ok);
                assert!(!g.is_null());
                st.geoms.push(Geom {
                    ptr: g,
                    shadow: Shadow::default(),
                });
            }
        }
        // mdbc_geometry_free
        1 => match pick_geom(u, st) {
            Some(k) => unsafe { mdbc_geometry_free(st.geoms.swap_remove(k).ptr) },
            None => unsafe { mdbc_geometry_free(null_mut()) },
        },
        // mdbc_geometry_add_wall
        2 => {
            let k = pick_geom(u, st);
            let xy = points(u);
            let Some((p, n)) = array_arg(u, &xy, 2) else {
                return Ok(());
            };
            let closed = int(u);
            let side = int(u);
            let cond = int(u);
            let motion = int(u);
            let id = int(u);
            let s = unsafe {
                mdbc_geometry_add_wall(gptr(st, k), p, n, closed, side, cond, motion, id)
            };
            on_geometry(st, k, s);
            if let (Some(k), MdbcStatus::Ok) = (k, s) {
                let pts = xy[..2 * n].chunks(2).map(|c| [c[0], c[1]]).collect();
                st.geoms[k].shadow.walls.push((id, pts, closed == 1));
            }
            if let Some(k) = k {
                let used = st.geoms[k]
                    .shadow
                    .walls
                    .iter()
                    .filter(|w| w.0 == id)
                    .count();
                if s == MdbcStatus::Ok {
                    assert_eq!(used, 1, "a wall id was accepted twice");
                }
            }
        }
        // mdbc_geometry_add_fluid_rectangle
        3 => {
            let k = pick_geom(u, st);
            let (x0, y0, x1, y1) = (real(u), real(u), real(u), real(u));
            let s = unsafe { mdbc_geometry_add_fluid_rectangle(gptr(st, k), x0, y0, x1, y1) };
            on_geometry(st, k, s);
            let finite = [x0, y0, x1, y1].iter().all(|v| v.is_finite());
            if k.is_some() {
                assert_eq!(s == MdbcStatus::Ok, finite);
            }
            if let (Some(k), MdbcStatus::Ok) = (k, s) {
                st.geoms[k].shadow.regions.push(([x0, y0], [x1, y1]));
            }
        }
        // mdbc_geometry_add_fluid_polygon
        4 => {
            let k = pick_geom(u, st);
            let xy = points(u);
            let Some((p, n)) = array_arg(u, &xy, 2) else {
                return Ok(());
            };
            let s = unsafe { mdbc_geometry_add_fluid_polygon(gptr(st, k), p, n) };
            on_geometry(st, k, s);
            if let (Some(k), MdbcStatus::Ok) = (k, s) {
                let mut lo = [f64::INFINITY; 2];
                let mut hi = [f64::NEG_INFINITY; 2];
                for c in xy[..2 * n].chunks(2) {
                    for d in 0..2 {
                        lo[d] = lo[d].min(c[d]);
                        hi[d] = hi[d].max(c[d]);
                    }
                }
                st.geoms[k].shadow.regions.push((lo, hi));
            }
        }
        // mdbc_geometry_add_fluid_particles
        5 => {
            let k = pick_geom(u, st);
            let xy = points(u);
            let Some((p, n)) = array_arg(u, &xy, 2) else {
                return Ok(());
            };
            let s = unsafe { mdbc_geometry_add_fluid_particles(gptr(st, k), p, n) };
            on_geometry(st, k, s);
            if let (Some(k), MdbcStatus::Ok) = (k, s) {
                st.geoms[k].shadow.explicit += n;
            }
        }
        // mdbc_geometry_add_dummy_particles
        6 => {
            let k = pick_geom(u, st);
            let xy = points(u);
            let normals: Vec<f64> = match u.arbitrary::<u8>()? % 3 {
                0 => xy.chunks(2).flat_map(|_| [0.0, 1.0]).collect(),
                1 => xy.chunks(2).flat_map(|_| [1.0, 0.0]).collect(),
                _ => xy.iter().map(|_| real(u)).collect(),
            };
            let dist: Vec<f64> = xy.chunks(2).map(|_| real(u)).collect();
            let Some((p, n)) = array_arg(u, &xy, 2) else {
                return Ok(());
            };
            let np = if u.ratio(1, 16)? {
                null()
            } else {
                normals.as_ptr()
            };
            let dp = if u.ratio(1, 16)? {
                null()
            } else {
                dist.as_ptr()
            };
            let id = int(u);
            let s = unsafe { mdbc_geometry_add_dummy_particles(gptr(st, k), p, np, dp, n, id) };
            on_geometry(st, k, s);
            if let (Some(k), MdbcStatus::Ok) = (k, s) {
                st.geoms[k].shadow.explicit += n;
            }
        }
        // The message functions.
        7 => message_call(u, st),
        // A field of the parameters.
        8 => set_param(u, &mut st.params),
        // mdbc_params_init
        9 => {
            if u.ratio(1, 4)? {
                let s = guarded(unsafe { mdbc_params_init(null_mut()) });
                assert_eq!(s, MdbcStatus::NullPointer);
            } else {
                let mut p = st.params;
                let s = guarded(unsafe { mdbc_params_init(&mut p) });
                assert_eq!(s, MdbcStatus::Ok);
                st.params = default_params();
            }
        }
        // mdbc_solver_create
        10 => {
            let null_params = u.ratio(1, 16)?;
            let null_out = st.solvers.len() >= MAX_HANDLES || u.ratio(1, 16)?;
            let pp: *const MdbcParams = if null_params { null() } else { &st.params };
            let mut h = 0x10 as *mut MdbcSolver;
            let op: *mut *mut MdbcSolver = if null_out { null_mut() } else { &mut h };
            let s = guarded(unsafe { mdbc_solver_create(pp, op) });
            if null_out || null_params {
                assert_eq!(s, MdbcStatus::NullPointer);
            }
            if !null_out {
                assert_eq!(s == MdbcStatus::Ok, !h.is_null(), "{s:?}");
            }
            if s == MdbcStatus::Ok {
                st.solvers.push(Slv {
                    ptr: h,
                    params: st.params,
                    built: false,
                    last_dt: None,
                });
            }
        }
        // mdbc_solver_new
        11 => {
            let kg = pick_geom(u, st);
            if let Some(k) = kg {
                if !cheap(&st.geoms[k].shadow, &st.params) {
                    return Ok(());
                }
            }
            let null_out = st.solvers.len() >= MAX_HANDLES || u.ratio(1, 16)?;
            let mut h = 0x10 as *mut MdbcSolver;
            let op: *mut *mut MdbcSolver = if null_out { null_mut() } else { &mut h };
            let s = guarded(unsafe { mdbc_solver_new(&st.params, gptr(st, kg), op) });
            if null_out || kg.is_none() {
                assert_ne!(s, MdbcStatus::Ok);
            }
            if !null_out {
                assert_eq!(s == MdbcStatus::Ok, !h.is_null(), "{s:?}");
            }
            if s == MdbcStatus::Ok {
                st.solvers.push(Slv {
                    ptr: h,
                    params: st.params,
                    built: true,
                    last_dt: None,
                });
            }
        }
        // mdbc_solver_set_geometry
        12 => {
            let ks = pick_solver(u, st);
            let kg = pick_geom(u, st);
            if let (Some(ks), Some(kg)) = (ks, kg) {
                let h = &st.solvers[ks];
                if !h.built && !cheap(&st.geoms[kg].shadow, &h.params) {
                    return Ok(());
                }
            }
            let s = unsafe { mdbc_solver_set_geometry(sptr(st, ks), gptr(st, kg)) };
            on_solver(st, ks, s, false);
            if let Some(ks) = ks {
                if kg.is_none() {
                    assert_eq!(s, MdbcStatus::NullPointer);
                } else if st.solvers[ks].built {
                    assert_eq!(s, MdbcStatus::GeometryAlreadySet);
                }
                if s == MdbcStatus::Ok {
                    st.solvers[ks].built = true;
                }
            }
        }
        // mdbc_solver_free
        13 => match pick_solver(u, st) {
            Some(k) => unsafe { mdbc_solver_free(st.solvers.swap_remove(k).ptr) },
            None => unsafe { mdbc_solver_free(null_mut()) },
        },
        // mdbc_solver_step
        14 => {
            let k = pick_solver(u, st);
            let null_report = u.ratio(1, 16)?;
            step_call(
                st,
                k,
                |p, r| unsafe { mdbc_solver_step(p, r) },
                null_report,
                true,
            );
        }
        // mdbc_solver_step_with
        15 => {
            let k = pick_solver(u, st);
            let dt = match u.arbitrary::<u8>()? % 4 {
                0 => 1e-4,
                1 => 1e-3,
                2 => 1e-5,
                _ => real(u),
            };
            let null_report = u.ratio(1, 16)?;
            step_call(
                st,
                k,
                |p, r| unsafe { mdbc_solver_step_with(p, dt, r) },
                null_report,
                false,
            );
        }
        // mdbc_solver_advance_to
        16 => {
            let k = pick_solver(u, st);
            let p = sptr(st, k);
            let built = k.is_some_and(|k| st.solvers[k].built);
            let null_report = u.ratio(1, 16)?;
            let null_steps = u.ratio(1, 16)?;
            let mut now = 0.0;
            if built {
                assert_eq!(unsafe { mdbc_solver_time(p, &mut now) }, MdbcStatus::Ok);
            }
            // Far targets only where the call must stop before stepping; near ones a few
            // steps of the last length ahead (the adaptive rule may shorten the next ones).
            let last_dt = k.and_then(|k| st.solvers[k].last_dt);
            let stops = null_report || null_steps || !built;
            let t_end = match u.arbitrary::<u8>()? % 8 {
                0 => now,
                1 => now - 1.0,
                2 => f64::NAN,
                3 => f64::INFINITY,
                4 if stops => 1e300,
                _ => match last_dt {
                    Some(dt) => now + dt * f64::from(u.int_in_range(1..=4u8)?) * 0.5,
                    None if stops => now + 1.0,
                    None => now,
                },
            };
            let before = built.then(|| snapshot(p));
            if built && t_end > now && !stops {
                if st.steps_left < 3 {
                    return Ok(());
                }
                st.steps_left -= 3;
            }
            let mut report = MdbcStepReport::default();
            let mut steps = -7i64;
            let rp: *mut MdbcStepReport = if null_report { null_mut() } else { &mut report };
            let sp: *mut i64 = if null_steps { null_mut() } else { &mut steps };
            let s = on_solver(
                st,
                k,
                unsafe { mdbc_solver_advance_to(p, t_end, rp, sp) },
                true,
            );
            if let Some(before) = before {
                let after = snapshot(p);
                if s == MdbcStatus::Ok {
                    assert!(steps >= 0);
                    assert_eq!(after.steps, before.steps + steps);
                    if steps > 0 {
                        assert_eq!(after.time, report.time.to_bits());
                        assert_eq!(report.time.to_bits(), t_end.to_bits());
                        st.solvers[k.unwrap()].last_dt = Some(report.dt);
                    }
                } else if steps == -7 {
                    // Refused before stepping: nothing changed.
                    assert!(after == before, "a refused advance_to changed the solver");
                } else {
                    assert_eq!(after.steps, before.steps + steps);
                    assert!(report == MdbcStepReport::default());
                }
            }
        }
        // mdbc_solver_time, mdbc_solver_steps, mdbc_solver_particle_counts
        17 => {
            let k = pick_solver(u, st);
            let p = sptr(st, k);
            let null_out = u.ratio(1, 8)?;
            let mut t = -1.0;
            let mut n = -1i64;
            let (mut nf, mut nd) = (usize::MAX, usize::MAX);
            let s = match u.arbitrary::<u8>()? % 3 {
                0 => unsafe { mdbc_solver_time(p, if null_out { null_mut() } else { &mut t }) },
                1 => unsafe { mdbc_solver_steps(p, if null_out { null_mut() } else { &mut n }) },
                _ => unsafe {
                    mdbc_solver_particle_counts(
                        p,
                        &mut nf,
                        if null_out { null_mut() } else { &mut nd },
                    )
                },
            };
            on_solver(st, k, s, true);
            if null_out && s != MdbcStatus::NoGeometry {
                assert_eq!(s, MdbcStatus::NullPointer);
            }
        }
        // mdbc_solver_get_fields
        18 => {
            let k = pick_solver(u, st);
            let p = sptr(st, k);
            let mut total = None;
            if k.is_some_and(|k| st.solvers[k].built) {
                let (mut nf, mut nd) = (0, 0);
                assert_eq!(
                    unsafe { mdbc_solver_particle_counts(p, &mut nf, &mut nd) },
                    MdbcStatus::Ok
                );
                total = Some(nf + nd);
            }
            let n = total.unwrap_or(4);
            let capacity = match u.arbitrary::<u8>()? % 4 {
                0 => n,
                1 => n.saturating_sub(1),
                2 => 0,
                _ => n + 3,
            };
            let sentinel = -12345.0;
            let mut pos = vec![sentinel; 2 * capacity];
            let mut vel = vec![sentinel; 2 * capacity];
            let mut prs = vec![sentinel; capacity];
            let mut kind = vec![-9; capacity];
            let mut fs = vec![-9; capacity];
            let nulls: u8 = if u.ratio(1, 8)? { u.arbitrary()? } else { 0 };
            let ptr_or_null = |bit: u8, ptr: *mut f64| {
                if nulls & (1 << bit) != 0 {
                    null_mut()
                } else {
                    ptr
                }
            };
            let ip = |bit: u8, ptr: *mut i32| {
                if nulls & (1 << bit) != 0 {
                    null_mut()
                } else {
                    ptr
                }
            };
            let mut n_out = usize::MAX;
            let np: *mut usize = if nulls & 32 != 0 {
                null_mut()
            } else {
                &mut n_out
            };
            let s = unsafe {
                mdbc_solver_get_fields(
                    p,
                    ptr_or_null(0, pos.as_mut_ptr()),
                    ptr_or_null(1, vel.as_mut_ptr()),
                    ptr_or_null(2, prs.as_mut_ptr()),
                    ip(3, kind.as_mut_ptr()),
                    ip(4, fs.as_mut_ptr()),
                    capacity,
                    np,
                )
            };
            on_solver(st, k, s, true);
            if let Some(n) = total {
                if nulls & 63 != 0 {
                    assert_eq!(s, MdbcStatus::NullPointer);
                } else if capacity < n {
                    assert_eq!(s, MdbcStatus::BufferTooSmall);
                    assert_eq!(n_out, n);
                } else {
                    assert_eq!(s, MdbcStatus::Ok);
                    assert_eq!(n_out, n);
                    // Nothing past the particle count is written.
                    assert!(pos[2 * n..].iter().all(|&v| v == sentinel));
                    assert!(prs[n..].iter().all(|&v| v == sentinel));
                    assert!(kind[..n].iter().all(|&v| v == 0 || v == 1));
                    assert!(fs[..n].iter().all(|&v| v == 0 || v == 1));
                }
                if s != MdbcStatus::Ok {
                    assert!(pos.iter().chain(&vel).all(|&v| v == sentinel));
                }
            }
        }
        // mdbc_solver_pressure_at
        19 => {
            let k = pick_solver(u, st);
            let (x, y) = (real(u), real(u));
            let null_out = u.ratio(1, 16)?;
            let mut v = 0.0;
            let vp: *mut f64 = if null_out { null_mut() } else { &mut v };
            let s = on_solver(
                st,
                k,
                unsafe { mdbc_solver_pressure_at(sptr(st, k), x, y, vp) },
                true,
            );
            if s == MdbcStatus::Ok {
                assert!(!v.is_nan());
            } else if s == MdbcStatus::Dry {
                assert!(v.is_nan());
            } else if s == MdbcStatus::InvalidArgument {
                assert!(!(x.is_finite() && y.is_finite()));
            }
            // mdbc_solver_pressures_at on fuzzed points: a success gives each point's single
            // reading bit for bit (NaN where dry), a failure writes nothing.
            let xy = points(u);
            if let Some((pp, n)) = array_arg(u, &xy, 2) {
                // With NULL points, or an absurd count beside real points, the count is not
                // backed by data (and may be huge): the call must fail before it writes, or
                // succeed for 0 points. The output buffer is then one value long.
                let backed = !pp.is_null() && n.checked_mul(2).is_some_and(|l| l <= xy.len());
                let mut many = vec![-7.0; if backed { n.max(1) } else { 1 }];
                let out: *mut f64 = if u.ratio(1, 16)? {
                    null_mut()
                } else {
                    many.as_mut_ptr()
                };
                let s = on_solver(
                    st,
                    k,
                    unsafe { mdbc_solver_pressures_at(sptr(st, k), pp, n, out) },
                    true,
                );
                if s == MdbcStatus::Ok {
                    for (j, &got) in many.iter().enumerate().take(n) {
                        let mut one = 0.0;
                        let s1 = unsafe {
                            mdbc_solver_pressure_at(sptr(st, k), xy[2 * j], xy[2 * j + 1], &mut one)
                        };
                        assert!(s1 == MdbcStatus::Ok || s1 == MdbcStatus::Dry);
                        assert_eq!(got.to_bits(), one.to_bits());
                    }
                } else {
                    assert!(many.iter().all(|&m| m == -7.0));
                }
            }
        }
        // mdbc_solver_surface_elevation
        20 => {
            let k = pick_solver(u, st);
            let x = real(u);
            let null_out = u.ratio(1, 16)?;
            let mut v = 0.0;
            let vp: *mut f64 = if null_out { null_mut() } else { &mut v };
            let s = on_solver(
                st,
                k,
                unsafe { mdbc_solver_surface_elevation(sptr(st, k), x, vp) },
                true,
            );
            if s == MdbcStatus::Ok {
                assert!(v.is_finite());
            } else if s == MdbcStatus::Dry {
                assert!(v.is_nan());
            }
        }
        // mdbc_solver_set_wall_velocity
        21 => {
            let k = pick_solver(u, st);
            let (id, vx, vy) = (int(u), real(u), real(u));
            let s = unsafe { mdbc_solver_set_wall_velocity(sptr(st, k), id, vx, vy) };
            on_solver(st, k, s, true);
            if s == MdbcStatus::Ok {
                assert!(vx.is_finite() && vy.is_finite() && id >= 0);
            }
        }
        // mdbc_solver_wall_force
        22 => {
            let k = pick_solver(u, st);
            let id = int(u);
            let null_out = u.ratio(1, 16)?;
            let (mut fx, mut fy) = (0.0, 0.0);
            let fp: *mut f64 = if null_out { null_mut() } else { &mut fy };
            let s = unsafe { mdbc_solver_wall_force(sptr(st, k), id, &mut fx, fp) };
            on_solver(st, k, s, true);
            if s == MdbcStatus::Ok {
                assert!(id >= 0);
            }
        }
        // mdbc_solver_write_vtk
        23 => {
            let k = pick_solver(u, st);
            let path = match u.arbitrary::<u8>()? % 5 {
                0 => None,
                1 => Some(b"\0".to_vec()),
                2 => Some(b"\xff\xfe.vtp\0".to_vec()),
                3 => Some(b"/nonexistent-mdbc-fuzz-dir/frame.vtp\0".to_vec()),
                _ => {
                    let mut v = st.vtk_path.to_str().unwrap().as_bytes().to_vec();
                    v.push(0);
                    Some(v)
                }
            };
            let pp = path
                .as_ref()
                .map_or(null(), |v| v.as_ptr().cast::<c_char>());
            let s = unsafe { mdbc_solver_write_vtk(sptr(st, k), pp) };
            on_solver(st, k, s, true);
            if path.is_none() && k.is_some_and(|k| st.solvers[k].built) {
                assert_eq!(s, MdbcStatus::NullPointer);
            }
            let _ = std::fs::remove_file(&st.vtk_path);
        }
        // mdbc_solver_set_linear_solver
        24 => {
            let k = pick_solver(u, st);
            let name = c_string(u, &[b"native", b"petsc", b"", b"NATIVE", b"bicgstab"]);
            let options = c_string(u, &[b"", b"-ksp_type gmres", b"  ", b"-pc_type gamg"]);
            let np = name
                .as_ref()
                .map_or(null(), |v| v.as_ptr().cast::<c_char>());
            let op = options
                .as_ref()
                .map_or(null(), |v| v.as_ptr().cast::<c_char>());
            let s = unsafe { mdbc_solver_set_linear_solver(sptr(st, k), np, op) };
            on_solver(st, k, s, true);
        }
        // The functions without handles.
        25 => {
            let (mut a, mut b, mut c) = (0u32, 0u32, 0u32);
            let nulls: u8 = u.arbitrary()?;
            let pa: *mut u32 = if nulls & 1 != 0 { null_mut() } else { &mut a };
            let pb: *mut u32 = if nulls & 2 != 0 { null_mut() } else { &mut b };
            let pc: *mut u32 = if nulls & 4 != 0 { null_mut() } else { &mut c };
            let s = guarded(unsafe { mdbc_version(pa, pb, pc) });
            assert_eq!(s == MdbcStatus::Ok, nulls & 7 == 0);
            let v = unsafe { CStr::from_ptr(mdbc_version_string()) };
            assert!(!v.to_bytes().is_empty());
            let code: i32 = u.arbitrary()?;
            let name = unsafe { CStr::from_ptr(mdbc_status_name(code)) };
            assert_eq!(
                name.to_bytes() == b"MDBC_STATUS_UNKNOWN",
                !(0..=LAST_CODE).contains(&code)
            );
            assert_eq!(mdbc_params_size(), std::mem::size_of::<MdbcParams>());
            assert_eq!(
                mdbc_step_report_size(),
                std::mem::size_of::<MdbcStepReport>()
            );
        }
        // A tank the solver accepts, in one go (to reach the stepping code quickly).
        26 => {
            let Some(k) = pick_geom(u, st) else {
                return Ok(());
            };
            let g = st.geoms[k].ptr;
            let wall = [0.0, 0.3, 0.0, 0.0, 0.4, 0.0, 0.4, 0.3];
            let id = int(u);
            let motion = int(u) & 1;
            let s = guarded(unsafe {
                mdbc_geometry_add_wall(g, wall.as_ptr(), 4, 0, 0, 0, motion, id)
            });
            if s == MdbcStatus::Ok {
                let pts = wall.chunks(2).map(|c| [c[0], c[1]]).collect();
                st.geoms[k].shadow.walls.push((id, pts, false));
            }
            let h = 0.1 + 0.05 * f64::from(u.int_in_range(0..=2u8)?);
            let s = guarded(unsafe { mdbc_geometry_add_fluid_rectangle(g, 0.0, 0.0, 0.2, h) });
            assert_eq!(s, MdbcStatus::Ok);
            st.geoms[k].shadow.regions.push(([0.0, 0.0], [0.2, h]));
        }
        // mdbc_solver_set_threads and mdbc_solver_threads.
        27 => {
            let k = pick_solver(u, st);
            let n = match u.arbitrary::<u8>()? % 4 {
                0 => 0,
                1 => 1,
                2 => 2,
                _ => usize::MAX,
            };
            let s = unsafe { mdbc_solver_set_threads(sptr(st, k), n) };
            on_solver(st, k, s, false);
            if let Some(k) = k {
                assert_eq!(s == MdbcStatus::Ok, n <= MAX_THREADS, "{s:?}");
                let mut m = 0usize;
                let s2 = guarded(unsafe { mdbc_solver_threads(st.solvers[k].ptr, &mut m) });
                assert_eq!(s2, MdbcStatus::Ok);
                assert!(m >= 1);
                if s == MdbcStatus::Ok && n > 0 {
                    assert_eq!(m, n);
                }
            }
        }
        // mdbc_solver_write_checkpoint, then mdbc_solver_read_checkpoint of what it wrote: the
        // solver is where it was.
        28 => {
            let k = pick_solver(u, st);
            let mut path = st.checkpoint_path.to_str().unwrap().as_bytes().to_vec();
            path.push(0);
            let null_path = u.ratio(1, 8)?;
            let pp = if null_path {
                null()
            } else {
                path.as_ptr().cast::<c_char>()
            };
            let s = unsafe { mdbc_solver_write_checkpoint(sptr(st, k), pp) };
            on_solver(st, k, s, true);
            if let Some(k) = k.filter(|&k| st.solvers[k].built) {
                let h = st.solvers[k].ptr;
                assert_eq!(s == MdbcStatus::Ok, !null_path, "{s:?}");
                if s == MdbcStatus::Ok {
                    // The framing op 29 rebuilds by hand is the library's: the file written is
                    // its own payload framed again (a format change fails here, not silently).
                    let file = std::fs::read(&st.checkpoint_path).unwrap();
                    assert_eq!(framed_checkpoint(&file[20..file.len() - 8]), file);
                    let (t0, n0) = (solver_time(h), solver_steps(h));
                    let s = guarded(unsafe { mdbc_solver_read_checkpoint(h, pp) });
                    assert_eq!(s, MdbcStatus::Ok);
                    assert_eq!(
                        (solver_time(h).to_bits(), solver_steps(h)),
                        (t0.to_bits(), n0)
                    );
                }
            }
            let _ = std::fs::remove_file(&st.checkpoint_path);
        }
        // mdbc_solver_read_checkpoint of a file of fuzzed bytes, half the time framed with a
        // valid header and checksum so that the decoder reads them: refused as a bad
        // checkpoint, the solver unchanged.
        29 => {
            let k = pick_solver(u, st);
            let n = u.int_in_range(0..=48usize)?;
            let payload = u.bytes(n)?.to_vec();
            let bytes = if u.ratio(1, 2)? {
                framed_checkpoint(&payload)
            } else {
                payload
            };
            std::fs::write(&st.checkpoint_path, &bytes).unwrap();
            let mut path = st.checkpoint_path.to_str().unwrap().as_bytes().to_vec();
            path.push(0);
            let before = k.filter(|&k| st.solvers[k].built).map(|k| {
                (
                    solver_time(st.solvers[k].ptr),
                    solver_steps(st.solvers[k].ptr),
                )
            });
            let s = unsafe { mdbc_solver_read_checkpoint(sptr(st, k), path.as_ptr().cast()) };
            on_solver(st, k, s, true);
            if let (Some(k), Some((t0, n0))) = (k, before) {
                // 48 bytes cannot hold the fields of any checkpoint.
                assert_eq!(s, MdbcStatus::BadCheckpoint);
                let h = st.solvers[k].ptr;
                assert_eq!(
                    (solver_time(h).to_bits(), solver_steps(h)),
                    (t0.to_bits(), n0)
                );
            }
            let _ = std::fs::remove_file(&st.checkpoint_path);
        }
        // mdbc_piston_init with fuzzed waves, then mdbc_piston_motion of what it made and of
        // a struct with fuzzed fields: a success writes finite values, a failure nothing.
        30 => {
            let (height, period, depth, ramp) = (real(u), real(u), real(u), real(u));
            let (order, gravity) = (int(u), real(u));
            let mut p = MdbcPiston {
                height: real(u),
                depth: real(u),
                wave_number: real(u),
                omega: real(u),
                stroke: real(u),
                ramp: real(u),
                second_order: real(u),
            };
            let before = p;
            let s = guarded(unsafe {
                mdbc_piston_init(height, period, depth, ramp, order, gravity, &mut p)
            });
            if s != MdbcStatus::Ok {
                assert_eq!(s, MdbcStatus::InvalidArgument);
                assert_eq!(format!("{p:?}"), format!("{before:?}"));
            }
            let t = real(u);
            let (mut x, mut v) = (f64::NAN, f64::NAN);
            let s = guarded(unsafe { mdbc_piston_motion(&p, t, &mut x, &mut v) });
            if s == MdbcStatus::Ok {
                assert!(x.is_finite() && v.is_finite(), "{p:?} at {t}: {x}, {v}");
            } else {
                assert!(x.is_nan() && v.is_nan());
            }
        }
        // mdbc_solver_new with a NULL params pointer, then mdbc_solver_create with a NULL out.
        _ => {
            let mut h = 0x10 as *mut MdbcSolver;
            let kg = pick_geom(u, st);
            let s = guarded(unsafe { mdbc_solver_new(null(), gptr(st, kg), &mut h) });
            assert_eq!(s, MdbcStatus::NullPointer);
            assert!(h.is_null());
            let s = guarded(unsafe { mdbc_solver_create(&st.params, null_mut()) });
            assert_eq!(s, MdbcStatus::NullPointer);
        }
    }
    Ok(())
}

/// A checkpoint file around `payload`: magic, format version 2, length, payload and the FNV-1a
/// hash of all before it (the layout of `src/checkpoint.rs`; op 28 checks it against the files
/// the library writes).
fn framed_checkpoint(payload: &[u8]) -> Vec<u8> {
    let mut v = b"MDBCCKPT".to_vec();
    v.extend_from_slice(&2u32.to_le_bytes());
    v.extend_from_slice(&(payload.len() as u64).to_le_bytes());
    v.extend_from_slice(payload);
    let hash = v.iter().fold(0xcbf2_9ce4_8422_2325u64, |h, &b| {
        (h ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01b3)
    });
    v.extend_from_slice(&hash.to_le_bytes());
    v
}

fn solver_time(h: *mut MdbcSolver) -> f64 {
    let mut t = f64::NAN;
    assert_eq!(
        guarded(unsafe { mdbc_solver_time(h, &mut t) }),
        MdbcStatus::Ok
    );
    t
}

fn solver_steps(h: *mut MdbcSolver) -> i64 {
    let mut n = -1;
    assert_eq!(
        guarded(unsafe { mdbc_solver_steps(h, &mut n) }),
        MdbcStatus::Ok
    );
    n
}

/// One thread, entered once per input: the library's parallel loops then run inline instead of
/// handing every loop to a worker thread and waiting for it (slow on a busy machine).
static POOL: std::sync::LazyLock<rayon::ThreadPool> = std::sync::LazyLock::new(|| {
    rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .expect("a thread pool")
});

fuzz_target!(|data: &[u8]| POOL.install(|| run(data)));

fn run(data: &[u8]) {
    let mut u = Unstructured::new(data);
    let mut st = State {
        geoms: Vec::new(),
        solvers: Vec::new(),
        params: default_params(),
        steps_left: MAX_STEPS,
        vtk_path: std::env::temp_dir().join(format!("mdbc-fuzz-{}.vtp", std::process::id())),
        checkpoint_path: std::env::temp_dir()
            .join(format!("mdbc-fuzz-{}.ckpt", std::process::id())),
    };
    for _ in 0..MAX_CALLS {
        if u.is_empty() || one_call(&mut u, &mut st).is_err() {
            break;
        }
    }
}
