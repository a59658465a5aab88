//! Ready-made geometries of the paper's test cases.

use super::{FluidRegion, FluidSide, Geometry, Wall, WallCondition, WallMotion};
use crate::math::{vector, Real};

/// Length of the Lobovsky et al. (2014) dam-break tank, in metres.
pub const LOBOVSKY_LENGTH: Real = 1.61;
/// Height of the Lobovsky tank, in metres.
pub const LOBOVSKY_HEIGHT: Real = 0.6;
/// Width of the Lobovsky water column, in metres.
pub const LOBOVSKY_COLUMN_WIDTH: Real = 0.6;
/// Height of the Lobovsky water column, in metres.
pub const LOBOVSKY_COLUMN_HEIGHT: Real = 0.3;

/// Distance from the paddle (x = 0) to the toe of the Didier et al. (2014) berm, in metres.
pub const DIDIER_TOE_X: Real = 3.62;
/// Height of the berm crest above the flume floor, in metres.
pub const DIDIER_BERM_HEIGHT: Real = 0.181;
/// Horizontal run of the seaward slope per unit rise (1:3).
pub const DIDIER_SLOPE_RUN: Real = 3.0;
/// Width of the horizontal berm top between the crest and the vertical wall, in metres.
pub const DIDIER_BERM_WIDTH: Real = 0.2;
/// Height of the vertical wall above the berm top, in metres.
pub const DIDIER_WALL_HEIGHT: Real = 0.385;

/// An open tank `(0, wall_height) -> (0, 0) -> (width, 0) -> (width, wall_height)`, fluid inside,
/// no-slip, fixed, id 1, holding the water `(0, 0)-(width, depth)`.
pub fn still_tank(width: Real, depth: Real, wall_height: Real) -> Geometry {
    Geometry {
        walls: vec![Wall {
            id: 1,
            points: vec![
                vector(0.0, wall_height),
                vector(0.0, 0.0),
                vector(width, 0.0),
                vector(width, wall_height),
            ],
            closed: false,
            fluid_side: FluidSide::Left,
            condition: WallCondition::NoSlip,
            motion: WallMotion::Fixed,
        }],
        fluid_regions: vec![FluidRegion::Rectangle {
            min: vector(0.0, 0.0),
            max: vector(width, depth),
        }],
        ..Geometry::default()
    }
}

/// The dam break of Lobovsky et al. (2014): an open tank 1.61 m x 0.6 m (no-slip, fixed, id 1)
/// with a water column 0.6 m wide and 0.3 m high against its left wall.
pub fn lobovsky_tank() -> Geometry {
    let mut g = still_tank(LOBOVSKY_LENGTH, LOBOVSKY_COLUMN_HEIGHT, LOBOVSKY_HEIGHT);
    g.fluid_regions = vec![FluidRegion::Rectangle {
        min: vector(0.0, 0.0),
        max: vector(LOBOVSKY_COLUMN_WIDTH, LOBOVSKY_COLUMN_HEIGHT),
    }];
    g
}

/// The vertical breakwater on a rubble berm of Didier et al. (2014), with water of the given
/// `depth` (the paper uses 0.266 m and 0.300 m).
///
/// Walls, in metres, with the paddle at x = 0:
/// - index 0, id 1, fixed, no-slip: the flume floor from the paddle `(0, 0)` to the berm toe
///   `(3.62, 0)`, the 1:3 seaward slope up to the crest `(4.163, 0.181)`, the horizontal berm top
///   of 0.2 m to `(4.363, 0.181)`, then the vertical wall, 0.385 m high above the berm top, up to
///   `(4.363, 0.566)`;
/// - index 1, id 2, prescribed motion, no-slip: the piston paddle from `(0, 0.566)` down to
///   `(0, 0)`. Its lower end meets the floor's first point, so the two walls form one corner whose
///   corner dummies belong to the fixed floor.
///
/// The water is a polygon from the paddle to the structure following the slope, up to `depth`;
/// a depth above the wall top is not meaningful. A non-positive depth gives a degenerate region,
/// which [`super::generate`] rejects.
pub fn didier_breakwater(depth: Real) -> Geometry {
    let toe = vector(DIDIER_TOE_X, 0.0);
    let crest = vector(
        DIDIER_TOE_X + DIDIER_SLOPE_RUN * DIDIER_BERM_HEIGHT,
        DIDIER_BERM_HEIGHT,
    );
    let wall_foot = vector(crest.x + DIDIER_BERM_WIDTH, DIDIER_BERM_HEIGHT);
    let top = DIDIER_BERM_HEIGHT + DIDIER_WALL_HEIGHT;
    let wall_top = vector(wall_foot.x, top);
    let structure = Wall {
        id: 1,
        points: vec![vector(0.0, 0.0), toe, crest, wall_foot, wall_top],
        closed: false,
        fluid_side: FluidSide::Left,
        condition: WallCondition::NoSlip,
        motion: WallMotion::Fixed,
    };
    let paddle = Wall {
        id: 2,
        points: vec![vector(0.0, top), vector(0.0, 0.0)],
        closed: false,
        fluid_side: FluidSide::Left,
        condition: WallCondition::NoSlip,
        motion: WallMotion::Prescribed,
    };
    let water = if depth > DIDIER_BERM_HEIGHT {
        vec![
            vector(0.0, 0.0),
            toe,
            crest,
            wall_foot,
            vector(wall_foot.x, depth),
            vector(0.0, depth),
        ]
    } else {
        vec![
            vector(0.0, 0.0),
            toe,
            vector(DIDIER_TOE_X + DIDIER_SLOPE_RUN * depth, depth),
            vector(0.0, depth),
        ]
    };
    Geometry {
        walls: vec![structure, paddle],
        fluid_regions: vec![FluidRegion::Polygon(water)],
        ..Geometry::default()
    }
}
