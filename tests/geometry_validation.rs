//! Every rejected input gives its own error, whose message names the offending item.

use mdbc_isph::geometry::{
    generate, presets, ExplicitDummy, FluidRegion, FluidSide, Geometry, GeometryError,
    GeometryOptions, Wall, WallCondition, WallMotion,
};
use mdbc_isph::math::{vector, Real, Vector};

const DX: Real = 0.1;

fn wall(id: u32, points: &[(Real, Real)], closed: bool) -> Wall {
    Wall {
        id,
        points: points.iter().map(|&(x, y)| vector(x, y)).collect(),
        closed,
        fluid_side: FluidSide::Left,
        condition: WallCondition::NoSlip,
        motion: WallMotion::Fixed,
    }
}

fn tank() -> Geometry {
    presets::still_tank(2.0, 1.0, 2.0)
}

fn err(g: &Geometry) -> GeometryError {
    generate(g, DX, &GeometryOptions::default()).expect_err("must be rejected")
}

fn says(e: &GeometryError, words: &[&str]) {
    let msg = e.to_string();
    for w in words {
        assert!(msg.contains(w), "message {msg:?} lacks {w:?}");
    }
}

#[test]
fn accepts_the_reference_tank() {
    let out = generate(&tank(), DX, &GeometryOptions::default()).unwrap();
    assert_eq!(out.fluid.len(), 20 * 10);
}

#[test]
fn rejects_bad_spacing() {
    for dx in [0.0, -0.1, Real::NAN, Real::INFINITY] {
        let e = generate(&tank(), dx, &GeometryOptions::default()).unwrap_err();
        assert!(matches!(e, GeometryError::InvalidSpacing { .. }), "{e:?}");
        says(&e, &["dx"]);
    }
}

#[test]
fn rejects_zero_layers() {
    let opts = GeometryOptions {
        n_layers: 0,
        ..GeometryOptions::default()
    };
    let e = generate(&tank(), DX, &opts).unwrap_err();
    assert!(matches!(e, GeometryError::ZeroLayers));
    says(&e, &["n_layers"]);
}

#[test]
fn rejects_non_finite_coordinates() {
    let mut g = tank();
    g.walls[0].id = 5;
    g.walls[0].points[1] = vector(Real::NAN, 0.0);
    let e = err(&g);
    assert!(matches!(e, GeometryError::NonFinite { .. }), "{e:?}");
    says(&e, &["point 1", "wall id 5"]);

    let mut g = tank();
    g.fluid_regions.push(FluidRegion::Polygon(vec![
        vector(0.1, 0.1),
        vector(0.5, Real::INFINITY),
        vector(0.5, 0.5),
    ]));
    let e = err(&g);
    assert!(matches!(e, GeometryError::NonFinite { .. }), "{e:?}");
    says(&e, &["point 1", "fluid region 1"]);

    let mut g = tank();
    g.explicit_fluid = vec![vector(1.0, 1.0), vector(1.0, Real::NAN)];
    let e = err(&g);
    says(&e, &["explicit fluid particle 1"]);
}

#[test]
fn rejects_too_few_points() {
    let g = Geometry {
        walls: vec![wall(3, &[(0.0, 0.0)], false)],
        ..Geometry::default()
    };
    let e = err(&g);
    assert!(
        matches!(
            e,
            GeometryError::TooFewPoints {
                wall: 3,
                points: 1,
                closed: false
            }
        ),
        "{e:?}"
    );
    says(&e, &["wall id 3", "1 points"]);

    let g = Geometry {
        walls: vec![wall(4, &[(0.0, 0.0), (1.0, 0.0)], true)],
        ..Geometry::default()
    };
    let e = err(&g);
    assert!(matches!(
        e,
        GeometryError::TooFewPoints {
            wall: 4,
            closed: true,
            ..
        }
    ));
    says(&e, &["wall id 4", "closed", "3"]);
}

#[test]
fn rejects_zero_length_segments() {
    let g = Geometry {
        walls: vec![wall(
            9,
            &[(0.0, 1.0), (0.0, 0.0), (0.0, 0.0), (1.0, 0.0)],
            false,
        )],
        ..Geometry::default()
    };
    let e = err(&g);
    assert!(
        matches!(
            e,
            GeometryError::ZeroLengthSegment {
                wall: 9,
                segment: 1
            }
        ),
        "{e:?}"
    );
    says(&e, &["segment 1", "wall id 9"]);
}

#[test]
fn rejects_crossing_segments() {
    // A bow tie: segments 0 and 2 cross.
    let g = Geometry {
        walls: vec![wall(
            2,
            &[(0.0, 0.0), (1.0, 1.0), (1.0, 0.0), (0.0, 1.0)],
            true,
        )],
        ..Geometry::default()
    };
    let e = err(&g);
    assert!(
        matches!(
            e,
            GeometryError::SelfIntersection {
                wall: 2,
                first: 0,
                second: 2
            }
        ),
        "{e:?}"
    );
    says(&e, &["wall id 2", "segments 0 and 2"]);
}

#[test]
fn rejects_folding_back() {
    // Segment 1 runs back over segment 0.
    let g = Geometry {
        walls: vec![wall(6, &[(0.0, 0.0), (2.0, 0.0), (1.0, 0.0)], false)],
        ..Geometry::default()
    };
    let e = err(&g);
    assert!(
        matches!(
            e,
            GeometryError::SelfIntersection {
                wall: 6,
                first: 0,
                second: 1
            }
        ),
        "{e:?}"
    );
    says(&e, &["wall id 6"]);
}

#[test]
fn rejects_touching_segments() {
    // Vertex 3 lands on segment 0, which is not adjacent to segments 2 and 3.
    let g = Geometry {
        walls: vec![wall(
            8,
            &[(0.0, 0.0), (2.0, 0.0), (2.0, 1.0), (1.0, 0.0), (0.0, 1.0)],
            false,
        )],
        ..Geometry::default()
    };
    let e = err(&g);
    assert!(
        matches!(e, GeometryError::SelfIntersection { wall: 8, .. }),
        "{e:?}"
    );
}

#[test]
fn rejects_duplicate_wall_ids() {
    let mut g = tank();
    g.walls.push(wall(1, &[(5.0, 0.0), (6.0, 0.0)], false));
    let e = err(&g);
    assert!(
        matches!(e, GeometryError::DuplicateWallId { wall: 1 }),
        "{e:?}"
    );
    says(&e, &["wall id 1"]);
}

#[test]
fn rejects_three_ends_at_one_point() {
    let g = Geometry {
        walls: vec![
            wall(1, &[(0.0, 1.0), (0.0, 0.0)], false),
            wall(2, &[(0.0, 0.0), (1.0, 0.0)], false),
            wall(3, &[(0.0, 0.0), (-1.0, -1.0)], false),
        ],
        ..Geometry::default()
    };
    let e = err(&g);
    assert!(
        matches!(e, GeometryError::AmbiguousJunction { ends: 3, .. }),
        "{e:?}"
    );
    says(&e, &["(0, 0)"]);
}

#[test]
fn rejects_contradicting_fluid_sides_at_a_junction() {
    let mut floor = wall(2, &[(0.0, 0.0), (1.0, 0.0)], false);
    floor.fluid_side = FluidSide::Right; // fluid below the floor, but right of the paddle
    let g = Geometry {
        walls: vec![wall(1, &[(0.0, 1.0), (0.0, 0.0)], false), floor],
        ..Geometry::default()
    };
    let e = err(&g);
    assert!(
        matches!(
            e,
            GeometryError::InconsistentFluidSide {
                first: 1,
                second: 2,
                ..
            }
        ),
        "{e:?}"
    );
    says(&e, &["id 1", "id 2"]);
}

#[test]
fn rejects_degenerate_regions() {
    let regions = [
        FluidRegion::Rectangle {
            min: vector(1.0, 0.1),
            max: vector(0.5, 0.5),
        },
        FluidRegion::Polygon(vec![vector(0.1, 0.1), vector(0.5, 0.1)]),
        FluidRegion::Polygon(vec![vector(0.1, 0.1), vector(0.5, 0.1), vector(0.9, 0.1)]),
    ];
    for region in regions {
        let mut g = tank();
        g.fluid_regions.push(region);
        let e = err(&g);
        assert!(
            matches!(e, GeometryError::DegenerateRegion { region: 1, .. }),
            "{e:?}"
        );
        says(&e, &["fluid region 1"]);
    }
}

#[test]
fn rejects_a_region_without_lattice_points() {
    let mut g = tank();
    g.fluid_regions = vec![FluidRegion::Rectangle {
        min: vector(0.51, 0.51),
        max: vector(0.54, 0.54),
    }];
    let e = err(&g);
    assert!(
        matches!(e, GeometryError::EmptyRegion { region: 0 }),
        "{e:?}"
    );
    says(&e, &["fluid region 0"]);
}

#[test]
fn rejects_a_region_overlapping_a_wall() {
    let mut g = tank();
    // One column of 10 of the 11 columns lies behind the right wall x = 2.
    g.fluid_regions = vec![FluidRegion::Rectangle {
        min: vector(1.0, 0.0),
        max: vector(2.1, 0.5),
    }];
    let e = err(&g);
    assert!(
        matches!(
            e,
            GeometryError::RegionOverlapsWall {
                region: 0,
                solid: 5,
                total: 55
            }
        ),
        "{e:?}"
    );
    says(&e, &["fluid region 0", "5 of its 55"]);
}

#[test]
fn rejects_a_region_outside_the_walls() {
    let mut g = tank();
    g.fluid_regions.push(FluidRegion::Rectangle {
        min: vector(3.0, 0.0),
        max: vector(4.0, 1.0),
    });
    let e = err(&g);
    assert!(
        matches!(e, GeometryError::RegionOutsideWalls { region: 1, .. }),
        "{e:?}"
    );
    says(&e, &["fluid region 1"]);
}

#[test]
fn rejects_explicit_fluid_near_a_wall() {
    let mut g = tank();
    g.explicit_fluid = vec![vector(1.0, 1.5), vector(1.0, 1.7), vector(1.96, 1.5)];
    let e = err(&g);
    match &e {
        GeometryError::ExplicitFluidTooClose {
            index, distance, ..
        } => {
            assert_eq!(*index, 2);
            assert!((distance - 0.04).abs() < 1e-12);
        }
        other => panic!("{other:?}"),
    }
    says(&e, &["explicit fluid particle 2"]);
}

#[test]
fn rejects_bad_explicit_dummies() {
    let good = ExplicitDummy {
        position: vector(1.0, -0.05),
        normal: vector(0.0, 1.0),
        wall_distance: 0.05,
        wall: 0,
    };
    let mut g = tank();
    g.explicit_dummies = vec![good.clone()];
    let out = generate(&g, DX, &GeometryOptions::default()).unwrap();
    let d = out.dummies.last().unwrap();
    assert!((d.mirror - vector(1.0, 0.05)).norm() < 1e-12);
    assert!((out.edges[d.edge] - vector(1.0, 0.0)).norm() < 1e-12);

    let bad: [(ExplicitDummy, &str); 3] = [
        (
            ExplicitDummy {
                normal: vector(0.0, 2.0),
                ..good.clone()
            },
            "normal",
        ),
        (
            ExplicitDummy {
                wall_distance: 0.0,
                ..good.clone()
            },
            "wall distance",
        ),
        (
            ExplicitDummy {
                wall: 3,
                ..good.clone()
            },
            "wall index 3",
        ),
    ];
    for (dummy, word) in bad {
        let mut g = tank();
        g.explicit_dummies = vec![good.clone(), dummy];
        let e = err(&g);
        assert!(
            matches!(e, GeometryError::InvalidExplicitDummy { index: 1, .. }),
            "{e:?}"
        );
        says(&e, &["explicit dummy 1", word]);
    }
}

#[test]
fn rejects_a_dummy_whose_mirror_is_behind_another_wall() {
    // A slot 2 dx high: the third layer's mirror at y = 2.5 dx is behind the ceiling.
    let g = Geometry {
        walls: vec![wall(
            1,
            &[(0.0, 0.0), (2.0, 0.0), (2.0, 0.2), (0.0, 0.2)],
            true,
        )],
        ..Geometry::default()
    };
    let e = err(&g);
    match &e {
        GeometryError::DummyWithoutMirror { position, .. } => {
            let p: Vector = *position;
            assert!(p.y < 0.0 || p.y > 0.2, "{p:?}");
        }
        other => panic!("{other:?}"),
    }
    says(&e, &["dummy at (", "behind a wall"]);
    // Two layers fit.
    let opts = GeometryOptions {
        n_layers: 2,
        ..GeometryOptions::default()
    };
    assert!(generate(&g, DX, &opts).is_ok());
}

#[test]
fn rejects_a_lattice_too_fine() {
    let e = generate(&tank(), 1e-7, &GeometryOptions::default()).unwrap_err();
    assert!(
        matches!(e, GeometryError::TooManyLatticePoints { .. }),
        "{e:?}"
    );
    says(&e, &["fluid region 0"]);
}
