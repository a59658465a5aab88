//! The geometry builder handle: walls, fluid regions and explicit particles, added one by one.

use std::ffi::c_char;

use super::ptr::{bad_enum, finite, flag, input, length, out, points, slice};
use super::status::{copy_message, run_quiet, Failure, FfiResult, MdbcStatus};
use crate::geometry::{
    ExplicitDummy, FluidRegion, FluidSide, Geometry, Wall, WallCondition, WallMotion,
};
use crate::math::Vector;

/// Values of the `fluid_side` argument of `mdbc_geometry_add_wall`.
#[repr(i32)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MdbcFluidSide {
    /// The fluid is on the left of each segment, looking along the polyline.
    Left = 0,
    /// The fluid is on the right of each segment.
    Right = 1,
}

/// Values of the `condition` argument of `mdbc_geometry_add_wall`.
#[repr(i32)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MdbcWallCondition {
    /// No-slip.
    NoSlip = 0,
    /// Free-slip.
    FreeSlip = 1,
}

/// Values of the `motion` argument of `mdbc_geometry_add_wall`.
#[repr(i32)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MdbcWallMotion {
    /// The wall never moves.
    Fixed = 0,
    /// The wall translates with the velocity set by `mdbc_solver_set_wall_velocity`.
    Prescribed = 1,
}

/// A geometry under construction (opaque). Create with `mdbc_geometry_new`, free with
/// `mdbc_geometry_free`. A solver copies what it needs: the geometry may be freed, changed or
/// reused once `mdbc_solver_new` or `mdbc_solver_set_geometry` has returned.
pub struct MdbcGeometry {
    pub(crate) geometry: Geometry,
    last_error: String,
}

/// Runs `body` on the geometry behind `ptr`, recording a failure's message on the handle.
///
/// # Safety
/// `ptr` must be NULL or a live handle from `mdbc_geometry_new`.
unsafe fn with_geometry(
    ptr: *mut MdbcGeometry,
    body: impl FnOnce(&mut Geometry) -> FfiResult,
) -> FfiResult {
    let handle = out(ptr, "geometry")?;
    body(&mut handle.geometry).inspect_err(|f| handle.last_error.clone_from(&f.message))
}

fn parse_fluid_side(value: i32) -> Result<FluidSide, Failure> {
    match value {
        0 => Ok(FluidSide::Left),
        1 => Ok(FluidSide::Right),
        _ => Err(bad_enum(
            "fluid_side",
            value,
            "MDBC_FLUID_SIDE_LEFT (0) or MDBC_FLUID_SIDE_RIGHT (1)",
        )),
    }
}

fn parse_condition(value: i32) -> Result<WallCondition, Failure> {
    match value {
        0 => Ok(WallCondition::NoSlip),
        1 => Ok(WallCondition::FreeSlip),
        _ => Err(bad_enum(
            "condition",
            value,
            "MDBC_WALL_CONDITION_NO_SLIP (0) or MDBC_WALL_CONDITION_FREE_SLIP (1)",
        )),
    }
}

fn parse_motion(value: i32) -> Result<WallMotion, Failure> {
    match value {
        0 => Ok(WallMotion::Fixed),
        1 => Ok(WallMotion::Prescribed),
        _ => Err(bad_enum(
            "motion",
            value,
            "MDBC_WALL_MOTION_FIXED (0) or MDBC_WALL_MOTION_PRESCRIBED (1)",
        )),
    }
}

/// A wall id from C: non-negative.
pub(crate) fn parse_wall_id(value: i32) -> Result<u32, Failure> {
    u32::try_from(value).map_err(|_| {
        Failure::new(
            MdbcStatus::InvalidArgument,
            format!("wall id {value} is negative"),
        )
    })
}

/// Creates an empty geometry and writes it to `geometry_out`.
///
/// # Safety
/// `geometry_out` must be NULL or valid for writing one pointer.
#[no_mangle]
pub unsafe extern "C" fn mdbc_geometry_new(geometry_out: *mut *mut MdbcGeometry) -> MdbcStatus {
    guard!({
        let slot = out(geometry_out, "geometry_out")?;
        *slot = Box::into_raw(Box::new(MdbcGeometry {
            geometry: Geometry::default(),
            last_error: String::new(),
        }));
        Ok(())
    })
}

/// Frees a geometry. NULL is a no-op.
///
/// # Safety
/// `geometry` must be NULL or a live handle from `mdbc_geometry_new`, not used afterwards.
#[no_mangle]
pub unsafe extern "C" fn mdbc_geometry_free(geometry: *mut MdbcGeometry) {
    let _ = run_quiet(|| {
        if !geometry.is_null() {
            drop(Box::from_raw(geometry));
        }
        MdbcStatus::Ok
    });
}

/// Adds a wall: the polyline of `n_points` vertices `points_xy = x0, y0, x1, y1, ...` in m,
/// `closed` 0 or 1 (whether the last vertex joins the first), `fluid_side`, `condition` and
/// `motion` from the `MDBC_FLUID_SIDE_...`, `MDBC_WALL_CONDITION_...` and `MDBC_WALL_MOTION_...`
/// constants, and an `id` (>= 0) unique among the walls, by which forces, velocities and
/// explicit dummies name it.
///
/// Errors: `INVALID_ARGUMENT` for an enum or flag out of range, a negative id or a non-finite
/// coordinate; `GEOMETRY_ERROR` for an id already used. The rest (too few points, crossing
/// segments, ...) is checked by `mdbc_solver_new`.
///
/// # Safety
/// `geometry` must be NULL or a live handle; `points_xy` NULL or valid for `2 n_points` doubles.
#[no_mangle]
pub unsafe extern "C" fn mdbc_geometry_add_wall(
    geometry: *mut MdbcGeometry,
    points_xy: *const f64,
    n_points: usize,
    closed: i32,
    fluid_side: i32,
    condition: i32,
    motion: i32,
    id: i32,
) -> MdbcStatus {
    guard!(with_geometry(geometry, |g| {
        let wall = Wall {
            id: parse_wall_id(id)?,
            points: points(points_xy, n_points, "points_xy")?,
            closed: flag(closed, "closed")?,
            fluid_side: parse_fluid_side(fluid_side)?,
            condition: parse_condition(condition)?,
            motion: parse_motion(motion)?,
        };
        if g.walls.iter().any(|w| w.id == wall.id) {
            return Err(Failure::new(
                MdbcStatus::GeometryError,
                format!("wall id {id} is already used"),
            ));
        }
        g.walls.push(wall);
        Ok(())
    }))
}

/// Adds an axis-aligned rectangle of fluid between `(x_min, y_min)` and `(x_max, y_max)`, in m.
///
/// # Safety
/// `geometry` must be NULL or a live handle.
#[no_mangle]
pub unsafe extern "C" fn mdbc_geometry_add_fluid_rectangle(
    geometry: *mut MdbcGeometry,
    x_min: f64,
    y_min: f64,
    x_max: f64,
    y_max: f64,
) -> MdbcStatus {
    guard!(with_geometry(geometry, |g| {
        let min = Vector::new(finite(x_min, "x_min")?, finite(y_min, "y_min")?);
        let max = Vector::new(finite(x_max, "x_max")?, finite(y_max, "y_max")?);
        g.fluid_regions.push(FluidRegion::Rectangle { min, max });
        Ok(())
    }))
}

/// Adds a simple polygon of fluid, `n_points` vertices interleaved `x0, y0, x1, y1, ...` in m.
///
/// # Safety
/// `geometry` must be NULL or a live handle; `points_xy` NULL or valid for `2 n_points` doubles.
#[no_mangle]
pub unsafe extern "C" fn mdbc_geometry_add_fluid_polygon(
    geometry: *mut MdbcGeometry,
    points_xy: *const f64,
    n_points: usize,
) -> MdbcStatus {
    guard!(with_geometry(geometry, |g| {
        let p = points(points_xy, n_points, "points_xy")?;
        g.fluid_regions.push(FluidRegion::Polygon(p));
        Ok(())
    }))
}

/// Adds `n` fluid particles at `positions_xy = x0, y0, ...`, in m.
///
/// # Safety
/// `geometry` must be NULL or a live handle; `positions_xy` NULL or valid for `2 n` doubles.
#[no_mangle]
pub unsafe extern "C" fn mdbc_geometry_add_fluid_particles(
    geometry: *mut MdbcGeometry,
    positions_xy: *const f64,
    n: usize,
) -> MdbcStatus {
    guard!(with_geometry(geometry, |g| {
        let p = points(positions_xy, n, "positions_xy")?;
        g.explicit_fluid.extend(p);
        Ok(())
    }))
}

/// Adds `n` dummy particles of the wall `wall_id` (already added): positions and unit normals
/// (towards the fluid) interleaved `x0, y0, ...`, and each dummy's distance to the wall in m
/// (> 0). The mirror point is at twice that distance along the normal.
///
/// Errors: `UNKNOWN_WALL` when no wall with that id has been added yet; `INVALID_ARGUMENT` for a
/// non-finite value; the rest is checked by `mdbc_solver_new`.
///
/// # Safety
/// `geometry` must be NULL or a live handle; `positions_xy` and `normals_xy` NULL or valid for
/// `2 n` doubles, `distances` for `n`.
#[no_mangle]
pub unsafe extern "C" fn mdbc_geometry_add_dummy_particles(
    geometry: *mut MdbcGeometry,
    positions_xy: *const f64,
    normals_xy: *const f64,
    distances: *const f64,
    n: usize,
    wall_id: i32,
) -> MdbcStatus {
    guard!(with_geometry(geometry, |g| {
        let id = parse_wall_id(wall_id)?;
        let wall = g.walls.iter().position(|w| w.id == id).ok_or_else(|| {
            Failure::new(
                MdbcStatus::UnknownWall,
                format!("no wall with id {id} has been added; add the wall before its dummies"),
            )
        })?;
        let pos = points(positions_xy, n, "positions_xy")?;
        let nrm = points(normals_xy, n, "normals_xy")?;
        let dist = slice(distances, length(n, 1, "distances")?, "distances")?;
        for (k, &d) in dist.iter().enumerate() {
            finite(d, &format!("distances[{k}]"))?;
        }
        g.explicit_dummies.extend((0..n).map(|k| ExplicitDummy {
            position: pos[k],
            normal: nrm[k],
            wall_distance: dist[k],
            wall,
        }));
        Ok(())
    }))
}

/// Copies the message of the most recent failed call on `geometry` (empty when none failed); the
/// buffer rules are those of `mdbc_last_error_message`.
///
/// # Safety
/// `geometry` must be NULL or a live handle; `buf` NULL or valid for `capacity` bytes; `len_out`
/// NULL or valid for one write.
#[no_mangle]
pub unsafe extern "C" fn mdbc_geometry_last_error(
    geometry: *const MdbcGeometry,
    buf: *mut c_char,
    capacity: usize,
    len_out: *mut usize,
) -> MdbcStatus {
    run_quiet(|| match input(geometry, "geometry") {
        Ok(h) => copy_message(&h.last_error, buf, capacity, len_out),
        Err(f) => f.status,
    })
}
