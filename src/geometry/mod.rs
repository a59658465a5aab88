//! Wall geometry: walls as polylines become dummy particles, each with its normal, its mirror
//! point inside the fluid and the edge point on the wall; fluid regions become fluid particles.
//!
//! This module is pure geometry: it knows nothing of the time step. Its output,
//! [`GeneratedParticles`], is what the solver is built from.
//!
//! # Lattice
//! Every generated particle, fluid or dummy, sits at `origin + ((i + 1/2) dx, (j + 1/2) dx)` for
//! integers `i`, `j` ([`GeometryOptions::origin`]). A tank whose floor is `y = 0` and left wall
//! `x = 0` has its first fluid particles at `dx / 2` and its dummies at `-dx/2, -3dx/2, -5dx/2`.
//!
//! # Signed distance
//! The distance to the walls is the distance to the nearest point of any segment of any wall,
//! positive on the fluid side. At a vertex shared by two segments the sign comes from the
//! pseudo-normal (the sum of the two segment normals); at the open end of a polyline from the
//! half-plane of its one segment. The open ends of two walls that coincide (within `1e-9 dx`) are
//! joined into one vertex, so a paddle standing on a floor makes an ordinary corner; the corner
//! dummies of such a junction belong to the wall of lower index.
//!
//! # Fluid
//! Lattice points inside a region are kept when their signed distance is at least `dx / 2`
//! (up to `1e-9 dx`); points closer to a wall are dropped silently (a sloped wall cutting the
//! lattice). Points shared by overlapping regions are kept once.
//!
//! # Dummies and mirror points (paper section 3.3)
//! A lattice point on the solid side is a dummy when it lies within `n_layers dx` of the walls.
//! Near a vertex whose solid-side angle `alpha` exceeds `pi`, in the vertex's Voronoi region (the
//! fan between the two segment normals) that distance is the larger of the distances to the two
//! segment lines, so a right-angled tank corner gets a full `n x n` square of corner dummies.
//! Points nearest to an open end of a wall get no dummy. The mirror rules are
//! - segment interior: reflection across the segment ([`MirrorRule::Segment`]);
//! - `alpha < pi` (a convex solid corner, a berm crest): reflection across the nearest segment,
//!   through the vertex for points equidistant from both ([`MirrorRule::Vertex`]);
//! - `pi <= alpha <= 3 pi / 2`: reflection through the vertex in its fan;
//! - `alpha > 3 pi / 2` (acute fluid wedge): points behind both segment lines are reflected
//!   through the vertex; a point behind one segment `s` only whose reflection across `s` would land
//!   beyond the other segment `r` is mirrored onto `r` ([`MirrorRule::AcuteCorner`]: the line
//!   parallel to `s` through the point meets `r'`, the reflection of `r` about `s`, and that
//!   intersection is reflected across `s`).
//!
//! Every dummy gets a unit normal towards its mirror and a mirror point on the fluid side of the
//! walls (signed distance `>= -1e-9 dx`); otherwise [`generate`] fails naming the dummy.

use std::collections::{BTreeSet, HashMap, HashSet};

use crate::math::{Real, Vector};

mod lattice;
pub mod presets;
mod svg;
mod validate;
mod walls;

pub use lattice::MAX_LATTICE_POINTS;
pub use svg::to_svg;

use lattice::{bounds, region_bounds, region_contains, Lattice};
use walls::{WallSet, REL_TOL};

/// Which side of a polyline, looking along its direction of travel, the fluid lies on.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum FluidSide {
    /// The fluid is on the left of each segment (counter-clockwise closed polygon = fluid inside).
    Left,
    /// The fluid is on the right of each segment.
    Right,
}

/// Velocity condition a wall imposes on the fluid (paper Eq. 10-11).
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum WallCondition {
    /// No-slip (adherence): the dummy velocity is `2 v_wall - v_mirror`.
    NoSlip,
    /// Free-slip: the tangential velocity is copied, the normal one reflected.
    FreeSlip,
}

/// How a wall moves.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum WallMotion {
    /// The wall never moves.
    Fixed,
    /// The wall translates rigidly with a velocity the host prescribes before each step
    /// (paddles, coupled bodies). Its initial velocity is zero.
    Prescribed,
}

/// A wall: an open or closed polyline in metres.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Wall {
    /// Identifier chosen by the host, unique among the walls; used for forces and motions.
    pub id: u32,
    /// Vertices in metres; at least two.
    pub points: Vec<Vector>,
    /// Whether the last vertex joins the first.
    pub closed: bool,
    /// The side of the polyline on which the fluid lies.
    pub fluid_side: FluidSide,
    /// Velocity condition.
    pub condition: WallCondition,
    /// Motion.
    pub motion: WallMotion,
}

/// A region filled with fluid particles on the square lattice of spacing `dx`.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub enum FluidRegion {
    /// Axis-aligned rectangle between two corners, in metres.
    Rectangle {
        /// Lower-left corner.
        min: Vector,
        /// Upper-right corner.
        max: Vector,
    },
    /// Simple polygon (either orientation), in metres.
    Polygon(Vec<Vector>),
}

/// A dummy particle given explicitly by a host that generates its own.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ExplicitDummy {
    /// Position in metres.
    pub position: Vector,
    /// Unit normal pointing into the fluid.
    pub normal: Vector,
    /// Distance from the dummy to the wall, in metres (> 0).
    pub wall_distance: Real,
    /// Index into [`Geometry::walls`] of the wall it belongs to (for its condition and motion).
    pub wall: usize,
}

/// Everything that describes the initial configuration.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Geometry {
    /// Walls.
    pub walls: Vec<Wall>,
    /// Fluid regions, filled on the lattice.
    pub fluid_regions: Vec<FluidRegion>,
    /// Fluid particle positions given explicitly, in metres.
    pub explicit_fluid: Vec<Vector>,
    /// Dummy particles given explicitly.
    pub explicit_dummies: Vec<ExplicitDummy>,
}

/// How a dummy's mirror point was found (the paper's corner rules, section 3.3).
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum MirrorRule {
    /// Reflection across one segment, along its normal.
    Segment,
    /// Reflection through a vertex (fan regions of concave-solid corners, bisectors).
    Vertex,
    /// Acute fluid corner (alpha > 3 pi / 2), the band between r' and the extension of r: the
    /// mirror is moved along the first wall onto the second (paper Fig. 4, second sub-case).
    AcuteCorner,
    /// Given explicitly by the host.
    Explicit,
}

/// One dummy particle with its wall data.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Dummy {
    /// Position in metres.
    pub position: Vector,
    /// Unit vector from the dummy towards its mirror point: the wall normal, pointing into the fluid.
    pub normal: Vector,
    /// Distance from the dummy to its edge point on the wall, in metres.
    pub wall_distance: Real,
    /// Mirror point, in metres (`position + mirror_distance * normal`).
    pub mirror: Vector,
    /// Distance dummy -> mirror point, `d_dm` of the paper's Eq. 19 (twice the wall distance except
    /// for [`MirrorRule::AcuteCorner`]).
    pub mirror_distance: Real,
    /// Index into [`GeneratedParticles::edges`] of its edge point.
    pub edge: usize,
    /// Index into [`Geometry::walls`] of the wall it belongs to.
    pub wall: usize,
    /// Which rule placed the mirror.
    pub rule: MirrorRule,
}

/// The particles generated from a [`Geometry`].
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct GeneratedParticles {
    /// Lattice spacing `dx` in metres.
    pub dx: Real,
    /// Fluid particle positions.
    pub fluid: Vec<Vector>,
    /// Dummy particles.
    pub dummies: Vec<Dummy>,
    /// Edge points on the walls, shared by the dummies of one normal column.
    pub edges: Vec<Vector>,
    /// For each edge point, the index into [`Geometry::walls`] of its wall.
    pub edge_walls: Vec<usize>,
}

/// Options of [`generate`].
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct GeometryOptions {
    /// Number of dummy layers behind each wall. Default 3 = `ceil(2 h / dx)` for `h = 1.3 dx`.
    pub n_layers: usize,
    /// Lattice origin in metres: particles sit at `origin + ((i + 1/2) dx, (j + 1/2) dx)`.
    /// Default `(0, 0)`.
    pub origin: Vector,
}

impl Default for GeometryOptions {
    fn default() -> Self {
        Self {
            n_layers: 3,
            origin: Vector::zeros(),
        }
    }
}

/// Why a geometry was rejected.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum GeometryError {
    /// The lattice spacing is not a positive finite number.
    #[error("lattice spacing dx = {dx} must be positive and finite")]
    InvalidSpacing {
        /// The spacing given.
        dx: Real,
    },
    /// `n_layers` is zero.
    #[error("n_layers must be at least 1")]
    ZeroLayers,
    /// A coordinate is NaN or infinite.
    #[error("{item} has a non-finite coordinate")]
    NonFinite {
        /// The offending item, in words.
        item: String,
    },
    /// A polyline has too few points.
    #[error("wall id {wall} has {points} points; an {} polyline needs at least {}", if *.closed { "closed" } else { "open" }, if *.closed { 3 } else { 2 })]
    TooFewPoints {
        /// Wall id.
        wall: u32,
        /// Number of points given.
        points: usize,
        /// Whether the wall is closed.
        closed: bool,
    },
    /// A segment is shorter than `1e-9 dx`.
    #[error("segment {segment} of wall id {wall} has zero length")]
    ZeroLengthSegment {
        /// Wall id.
        wall: u32,
        /// Segment index (segment `k` joins points `k` and `k + 1`).
        segment: usize,
    },
    /// Two segments of one wall cross, touch or fold back onto each other.
    #[error("wall id {wall} intersects itself: segments {first} and {second} meet")]
    SelfIntersection {
        /// Wall id.
        wall: u32,
        /// First segment index.
        first: usize,
        /// Second segment index.
        second: usize,
    },
    /// Two walls share an id.
    #[error("wall id {wall} is used by more than one wall")]
    DuplicateWallId {
        /// The repeated id.
        wall: u32,
    },
    /// More than two wall ends meet at one point.
    #[error("{ends} wall ends meet at ({}, {}); at most two can be joined", .position.x, .position.y)]
    AmbiguousJunction {
        /// Where they meet.
        position: Vector,
        /// How many ends meet there.
        ends: usize,
    },
    /// Two joined segments disagree on which side the fluid is, or fold back onto each other.
    #[error("walls id {first} and id {second} meet at ({}, {}) with contradicting fluid sides or folding back", .position.x, .position.y)]
    InconsistentFluidSide {
        /// Id of the wall of the first segment.
        first: u32,
        /// Id of the wall of the second segment.
        second: u32,
        /// The shared vertex.
        position: Vector,
    },
    /// A fluid region is degenerate.
    #[error("fluid region {region} is degenerate: {reason}")]
    DegenerateRegion {
        /// Region index.
        region: usize,
        /// What is wrong.
        reason: &'static str,
    },
    /// A fluid region contains no lattice point.
    #[error("fluid region {region} contains no lattice point")]
    EmptyRegion {
        /// Region index.
        region: usize,
    },
    /// Most lattice points of a fluid region are on the solid side of the walls.
    #[error("fluid region {region} lies outside the walls: {solid} of its {total} lattice points are on the solid side")]
    RegionOutsideWalls {
        /// Region index.
        region: usize,
        /// Lattice points on the solid side.
        solid: usize,
        /// Lattice points in the region.
        total: usize,
    },
    /// Some lattice points of a fluid region are on the solid side of the walls.
    #[error("fluid region {region} overlaps a wall: {solid} of its {total} lattice points are on the solid side")]
    RegionOverlapsWall {
        /// Region index.
        region: usize,
        /// Lattice points on the solid side.
        solid: usize,
        /// Lattice points in the region.
        total: usize,
    },
    /// An explicit fluid particle is closer than `dx / 2` to a wall or behind it.
    #[error("explicit fluid particle {index} at ({}, {}) has signed distance {distance} to the walls, less than dx/2", .position.x, .position.y)]
    ExplicitFluidTooClose {
        /// Index into [`Geometry::explicit_fluid`].
        index: usize,
        /// Its position.
        position: Vector,
        /// Its signed distance to the walls.
        distance: Real,
    },
    /// An explicit dummy is invalid.
    #[error("explicit dummy {index}: {reason}")]
    InvalidExplicitDummy {
        /// Index into [`Geometry::explicit_dummies`].
        index: usize,
        /// What is wrong.
        reason: String,
    },
    /// A generated dummy has no valid mirror point (none on the fluid side, or no direction).
    #[error("dummy at ({}, {}) has no valid mirror point: {reason}", .position.x, .position.y)]
    DummyWithoutMirror {
        /// Dummy position.
        position: Vector,
        /// What went wrong.
        reason: String,
    },
    /// A bounding box spans more lattice points than [`MAX_LATTICE_POINTS`].
    #[error("{what} spans {count} lattice points, more than the limit; is dx too small?")]
    TooManyLatticePoints {
        /// The item whose box is too large.
        what: String,
        /// Lattice points in it.
        count: u64,
    },
}

/// Checks a geometry and prepares its walls.
fn prepare(
    geometry: &Geometry,
    dx: Real,
    options: &GeometryOptions,
) -> Result<WallSet, GeometryError> {
    validate::check_options(dx, options)?;
    validate::check_finite(geometry)?;
    validate::check_walls(geometry, dx)?;
    validate::check_regions(geometry, dx)?;
    WallSet::new(&geometry.walls, dx)
}

/// Signed distance from `point` to the walls of `geometry` (positive on the fluid side), with the
/// sign conventions of [`generate`]; `+inf` when there are no walls. `dx` sets the tolerances.
pub fn signed_distance(
    geometry: &Geometry,
    dx: Real,
    point: Vector,
) -> Result<Real, GeometryError> {
    let walls = prepare(geometry, dx, &GeometryOptions::default())?;
    Ok(walls.signed_distance(&point))
}

/// Shares edge points between dummies: points equal to `1e-6 dx` are one edge.
struct EdgeTable {
    quantum: Real,
    origin: Vector,
    index: HashMap<(i64, i64), usize>,
    edges: Vec<Vector>,
    walls: Vec<usize>,
}

impl EdgeTable {
    fn new(dx: Real, origin: Vector) -> Self {
        Self {
            quantum: 1e-6 * dx,
            origin,
            index: HashMap::new(),
            edges: Vec::new(),
            walls: Vec::new(),
        }
    }

    fn insert(&mut self, p: Vector, wall: usize) -> usize {
        let q = (p - self.origin) / self.quantum;
        let key = (q.x.round() as i64, q.y.round() as i64);
        *self.index.entry(key).or_insert_with(|| {
            self.edges.push(p);
            self.walls.push(wall);
            self.edges.len() - 1
        })
    }
}

/// Fills the fluid regions and the dummy layers of `geometry` on the lattice of spacing `dx`.
///
/// See the [module documentation](self) for the rules. Fluid particles come region by region
/// (row by row inside each), then the explicit ones; dummies row by row, then the explicit ones.
///
/// Explicit dummies get `mirror = position + 2 d n` and `edge = position + d n`; their normal is
/// normalised when within `1e-6` of unit length, their mirror is the host's responsibility and
/// is not checked against the walls. Edge points of explicit and generated dummies are shared
/// when they coincide within `1e-6 dx`; `edge_walls` records the wall of the first dummy that
/// created each edge point.
pub fn generate(
    geometry: &Geometry,
    dx: Real,
    options: &GeometryOptions,
) -> Result<GeneratedParticles, GeometryError> {
    let walls = prepare(geometry, dx, options)?;
    let lattice = Lattice {
        origin: options.origin,
        dx,
    };
    let tol = REL_TOL * dx;

    // Fluid.
    let mut seen = HashSet::new();
    let mut fluid = Vec::new();
    for (r, region) in geometry.fluid_regions.iter().enumerate() {
        let (lo, hi) = region_bounds(region);
        let boxed = lattice.index_box(lo, hi, &format!("fluid region {r}"))?;
        let (mut total, mut solid) = (0usize, 0usize);
        let mut kept = Vec::new();
        for (i, j) in boxed.iter() {
            let p = lattice.point(i, j);
            if !region_contains(region, &p) {
                continue;
            }
            total += 1;
            let sd = walls.signed_distance(&p);
            if sd < -tol {
                solid += 1;
            } else if sd >= 0.5 * dx - tol {
                kept.push((i, j));
            }
        }
        if total == 0 {
            return Err(GeometryError::EmptyRegion { region: r });
        }
        if 2 * solid > total {
            return Err(GeometryError::RegionOutsideWalls {
                region: r,
                solid,
                total,
            });
        }
        if solid > 0 {
            return Err(GeometryError::RegionOverlapsWall {
                region: r,
                solid,
                total,
            });
        }
        for (i, j) in kept {
            if seen.insert((i, j)) {
                fluid.push(lattice.point(i, j));
            }
        }
    }
    for (index, p) in geometry.explicit_fluid.iter().enumerate() {
        let sd = walls.signed_distance(p);
        if sd < 0.5 * dx - tol {
            return Err(GeometryError::ExplicitFluidTooClose {
                index,
                position: *p,
                distance: sd,
            });
        }
        fluid.push(*p);
    }

    // Dummy candidates: lattice points around every segment and every concave-solid vertex.
    let limit = options.n_layers as Real * dx;
    let mut candidates = BTreeSet::new();
    if !walls.is_empty() {
        let (wlo, whi) = bounds(geometry.walls.iter().flat_map(|w| w.points.iter()));
        let extent = (whi - wlo).norm() + limit;
        let pad = Vector::repeat(limit + dx);
        for (k, seg) in walls.segments.iter().enumerate() {
            let lo = seg.a.inf(&seg.b) - pad;
            let hi = seg.a.sup(&seg.b) + pad;
            let what = format!(
                "the dummy layer of segment {k} of wall id {}",
                geometry.walls[seg.wall].id
            );
            for (i, j) in lattice.index_box(lo, hi, &what)?.iter() {
                candidates.insert((j, i));
            }
        }
        for (v, vx) in walls.vertices.iter().enumerate() {
            if !vx.is_joined() {
                continue;
            }
            let radius = walls.fan_radius(v, limit, extent) + dx;
            let pad = Vector::repeat(radius);
            let what = format!("the corner fan at ({}, {})", vx.p.x, vx.p.y);
            for (i, j) in lattice.index_box(vx.p - pad, vx.p + pad, &what)?.iter() {
                candidates.insert((j, i));
            }
        }
    }

    let mut edges = EdgeTable::new(dx, options.origin);
    let mut dummies = Vec::new();
    for &(j, i) in &candidates {
        let p = lattice.point(i, j);
        let Some(place) = walls.classify(&p, limit, dx) else {
            continue;
        };
        let offset = place.mirror - p;
        let mirror_distance = offset.norm();
        if !(mirror_distance.is_finite() && mirror_distance > tol) {
            return Err(GeometryError::DummyWithoutMirror {
                position: p,
                reason: format!("mirror at distance {mirror_distance} gives no normal"),
            });
        }
        let mirror_sd = walls.signed_distance(&place.mirror);
        if mirror_sd < -tol {
            return Err(GeometryError::DummyWithoutMirror {
                position: p,
                reason: format!(
                    "the {:?} rule puts the mirror at ({}, {}), {} behind a wall",
                    place.rule, place.mirror.x, place.mirror.y, -mirror_sd
                ),
            });
        }
        let wall_distance = (place.edge - p).norm();
        if !(wall_distance.is_finite() && wall_distance > 0.0) {
            return Err(GeometryError::DummyWithoutMirror {
                position: p,
                reason: "its edge point coincides with it".to_string(),
            });
        }
        let edge = edges.insert(place.edge, place.wall);
        dummies.push(Dummy {
            position: p,
            normal: offset / mirror_distance,
            wall_distance,
            mirror: place.mirror,
            mirror_distance,
            edge,
            wall: place.wall,
            rule: place.rule,
        });
    }

    for (index, d) in geometry.explicit_dummies.iter().enumerate() {
        let bad = |reason: String| GeometryError::InvalidExplicitDummy { index, reason };
        if d.wall >= geometry.walls.len() {
            return Err(bad(format!(
                "wall index {} is out of range ({} walls)",
                d.wall,
                geometry.walls.len()
            )));
        }
        if d.wall_distance <= 0.0 {
            return Err(bad(format!(
                "wall distance {} must be positive",
                d.wall_distance
            )));
        }
        let len = d.normal.norm();
        if (len - 1.0).abs() > 1e-6 {
            return Err(bad(format!("normal has length {len}, not 1")));
        }
        let normal = d.normal / len;
        let edge_point = d.position + normal * d.wall_distance;
        let edge = edges.insert(edge_point, d.wall);
        dummies.push(Dummy {
            position: d.position,
            normal,
            wall_distance: d.wall_distance,
            mirror: d.position + normal * (2.0 * d.wall_distance),
            mirror_distance: 2.0 * d.wall_distance,
            edge,
            wall: d.wall,
            rule: MirrorRule::Explicit,
        });
    }

    Ok(GeneratedParticles {
        dx,
        fluid,
        dummies,
        edges: edges.edges,
        edge_walls: edges.walls,
    })
}
