//! Wall geometry: walls as polylines become dummy particles, each with its normal, its mirror
//! point inside the fluid and the edge point on the wall; fluid regions become fluid particles.
//!
//! This module is pure geometry: it knows nothing of the time step. Its output,
//! [`GeneratedParticles`], is what the solver is built from.

use crate::math::{Real, Vector};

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
