//! Mirror and edge points at the paper's three kinds of corner (section 3.3, Figures 4-6),
//! against coordinates worked out by hand.

use mdbc_isph::geometry::{
    generate, Dummy, FluidSide, GeneratedParticles, Geometry, GeometryOptions, MirrorRule, Wall,
    WallCondition, WallMotion,
};
use mdbc_isph::math::{vector, Real, Vector};

const DX: Real = 0.1;
const TOL: Real = 1e-12;

fn open_wall(points: &[(Real, Real)]) -> Geometry {
    Geometry {
        walls: vec![Wall {
            id: 7,
            points: points.iter().map(|&(x, y)| vector(x, y)).collect(),
            closed: false,
            fluid_side: FluidSide::Left,
            condition: WallCondition::NoSlip,
            motion: WallMotion::Fixed,
        }],
        ..Geometry::default()
    }
}

fn run(g: &Geometry) -> GeneratedParticles {
    generate(g, DX, &GeometryOptions::default()).expect("generation succeeds")
}

fn dummy_at(out: &GeneratedParticles, x: Real, y: Real) -> &Dummy {
    out.dummies
        .iter()
        .find(|d| (d.position - vector(x, y)).norm() < 1e-9)
        .unwrap_or_else(|| panic!("no dummy at ({x}, {y})"))
}

fn no_dummy_at(out: &GeneratedParticles, x: Real, y: Real) {
    assert!(
        out.dummies
            .iter()
            .all(|d| (d.position - vector(x, y)).norm() > 1e-9),
        "unexpected dummy at ({x}, {y})"
    );
}

fn close(a: Vector, b: Vector) -> bool {
    (a - b).norm() < TOL
}

/// Checks a dummy's mirror, edge point and rule; the normal and distances follow from them.
fn check(
    out: &GeneratedParticles,
    d: &Dummy,
    mirror: Vector,
    edge: Vector,
    rule: Option<MirrorRule>,
) {
    assert!(
        close(d.mirror, mirror),
        "mirror {:?}, expected {:?}",
        d.mirror,
        mirror
    );
    let e = out.edges[d.edge];
    assert!(close(e, edge), "edge {e:?}, expected {edge:?}");
    if let Some(rule) = rule {
        assert_eq!(d.rule, rule, "rule of the dummy at {:?}", d.position);
    }
    let md = (mirror - d.position).norm();
    assert!((d.mirror_distance - md).abs() < TOL);
    assert!(close(d.normal, (mirror - d.position) / md));
    assert!((d.wall_distance - (edge - d.position).norm()).abs() < TOL);
    assert_eq!(out.edge_walls[d.edge], 0);
    assert_eq!(d.wall, 0);
}

#[test]
fn right_angle_tank_corner() {
    let g = open_wall(&[(0.0, 2.0), (0.0, 0.0), (2.0, 0.0), (2.0, 2.0)]);
    let out = run(&g);
    // The n x n fan square behind the corner, mirrored through the vertex, one shared edge.
    let mut fan_edges = Vec::new();
    for a in [0.5, 1.5, 2.5] {
        for b in [0.5, 1.5, 2.5] {
            let d = dummy_at(&out, -a * DX, -b * DX);
            check(
                &out,
                d,
                vector(a * DX, b * DX),
                vector(0.0, 0.0),
                Some(MirrorRule::Vertex),
            );
            let r = (a * a + b * b).sqrt() * DX;
            assert!((d.wall_distance - r).abs() < TOL);
            assert!((d.mirror_distance - 2.0 * r).abs() < TOL);
            assert!(close(d.normal, vector(a, b) / (a * a + b * b).sqrt()));
            fan_edges.push(d.edge);
        }
    }
    fan_edges.dedup();
    assert_eq!(fan_edges.len(), 1, "the fan shares one edge point");
    let fan = out
        .dummies
        .iter()
        .filter(|d| d.position.x < 0.0 && d.position.y < 0.0)
        .count();
    assert_eq!(fan, 9);
    no_dummy_at(&out, -3.5 * DX, -0.5 * DX);
    no_dummy_at(&out, -0.5 * DX, -3.5 * DX);
    // A floor dummy and a wall dummy: reflections across the segment.
    let d = dummy_at(&out, 0.55, -0.15);
    check(
        &out,
        d,
        vector(0.55, 0.15),
        vector(0.55, 0.0),
        Some(MirrorRule::Segment),
    );
    assert!(close(d.normal, vector(0.0, 1.0)));
    assert!((d.wall_distance - 0.15).abs() < TOL && (d.mirror_distance - 0.3).abs() < TOL);
    let d = dummy_at(&out, -0.25, 0.35);
    check(
        &out,
        d,
        vector(0.25, 0.35),
        vector(0.0, 0.35),
        Some(MirrorRule::Segment),
    );
    assert!(close(d.normal, vector(1.0, 0.0)));
    // The third layer is the last one, and the open ends stop the wall dummies.
    no_dummy_at(&out, 0.55, -0.35);
    dummy_at(&out, -0.25, 1.95);
    no_dummy_at(&out, -0.25, 2.05);
    // Hand count: floor 20 columns x 3, two walls 20 rows x 3, two 3 x 3 fans.
    assert_eq!(out.dummies.len(), 20 * 3 + 2 * 20 * 3 + 2 * 9);
    assert_eq!(out.edges.len(), 20 + 2 * 20 + 2);
}

#[test]
fn obtuse_floor_to_slope_junction() {
    // Floor meets a 1:3 slope at the origin: alpha = pi + atan(1/3).
    let g = open_wall(&[(-2.0, 0.0), (0.0, 0.0), (6.0, 2.0)]);
    let out = run(&g);
    let s10 = Real::sqrt(10.0);
    // In the vertex's fan (between the normals (0,-1) and (1,-3)/sqrt(10)): through the vertex.
    let d = dummy_at(&out, 0.05, -0.25);
    check(
        &out,
        d,
        vector(-0.05, 0.25),
        vector(0.0, 0.0),
        Some(MirrorRule::Vertex),
    );
    // On the slope's normal through the vertex both rules agree.
    let d = dummy_at(&out, 0.05, -0.15);
    check(&out, d, vector(-0.05, 0.15), vector(0.0, 0.0), None);
    // Behind the slope: the signed distance to the line is (-x + 3y)/sqrt(10) = -2/sqrt(10) dx,
    // so the foot is p + (2/sqrt(10)) (-1, 3)/sqrt(10) dx = (0.3, 0.1) dx and the mirror
    // p + 2 (2/10) (-1, 3) dx = (0.1, 0.7) dx.
    let d = dummy_at(&out, 0.05, -0.05);
    check(
        &out,
        d,
        vector(0.1 * DX, 0.7 * DX),
        vector(0.3 * DX, 0.1 * DX),
        Some(MirrorRule::Segment),
    );
    assert!(close(d.normal, vector(-1.0, 3.0) / s10));
    assert!((d.wall_distance - 2.0 / s10 * DX).abs() < TOL);
    // Behind the floor.
    let d = dummy_at(&out, -0.05, -0.15);
    check(
        &out,
        d,
        vector(-0.05, 0.15),
        vector(-0.05, 0.0),
        Some(MirrorRule::Segment),
    );
    // Fan points beyond three layers: max(3.5 dx, distance to the slope line) >= 3 dx.
    no_dummy_at(&out, 0.05, -0.35);
}

#[test]
fn convex_berm_crest() {
    // A 1:3 slope up to a crest at the origin, then a horizontal berm top: alpha = pi - atan(1/3).
    let g = open_wall(&[(-6.0, -2.0), (0.0, 0.0), (2.0, 0.0)]);
    let out = run(&g);
    // Nearest is the slope (distance 1/sqrt(10) dx): foot p + (1/10)(-1, 3) dx = (-0.6, -0.2) dx,
    // mirror p + (2/10)(-1, 3) dx = (-0.7, 0.1) dx.
    let d = dummy_at(&out, -0.05, -0.05);
    check(
        &out,
        d,
        vector(-0.7 * DX, 0.1 * DX),
        vector(-0.6 * DX, -0.2 * DX),
        Some(MirrorRule::Segment),
    );
    // Nearest is the berm top.
    let d = dummy_at(&out, 0.05, -0.05);
    check(
        &out,
        d,
        vector(0.05, 0.05),
        vector(0.05, 0.0),
        Some(MirrorRule::Segment),
    );
    // Distance 2.5 dx to the top, (0.5 + 7.5)/sqrt(10) = 2.53 dx to the slope: the top wins.
    let d = dummy_at(&out, 0.05, -0.25);
    check(
        &out,
        d,
        vector(0.05, 0.25),
        vector(0.05, 0.0),
        Some(MirrorRule::Segment),
    );
    // Signed distance (0.5 - 3 * 2.5)/sqrt(10) = -7/sqrt(10) = -2.21 dx to the slope line, and
    // the berm top's nearest point is the crest itself (sqrt(0.5^2 + 2.5^2) = 2.55 dx): the slope
    // wins; mirror p + 2 (7/10)(-1, 3) dx = (-1.9, 1.7) dx.
    let d = dummy_at(&out, -0.05, -0.25);
    let s = 7.0 / 10.0; // (distance / dx) / sqrt(10)
    let n = vector(-1.0, 3.0);
    check(
        &out,
        d,
        vector(-0.5, -2.5) * DX + n * (2.0 * s * DX),
        vector(-0.5, -2.5) * DX + n * (s * DX),
        Some(MirrorRule::Segment),
    );
    assert!(close(d.mirror, vector(-1.9 * DX, 1.7 * DX)));
}

#[test]
fn convex_right_angle_step_bisector() {
    // Solid quadrant x < 0, y < 0 (alpha = pi / 2): points on its bisector go through the vertex.
    let g = open_wall(&[(-2.0, 0.0), (0.0, 0.0), (0.0, -2.0)]);
    let out = run(&g);
    for a in [0.5, 1.5, 2.5] {
        let d = dummy_at(&out, -a * DX, -a * DX);
        check(
            &out,
            d,
            vector(a * DX, a * DX),
            vector(0.0, 0.0),
            Some(MirrorRule::Vertex),
        );
        assert!((d.mirror_distance - 2.0 * d.wall_distance).abs() < TOL);
        assert!(close(d.normal, vector(1.0, 1.0) / Real::sqrt(2.0)));
    }
    // Off the bisector: the nearest segment.
    let d = dummy_at(&out, -0.15, -0.05);
    check(
        &out,
        d,
        vector(-0.15, 0.05),
        vector(-0.15, 0.0),
        Some(MirrorRule::Segment),
    );
    let d = dummy_at(&out, -0.05, -0.25);
    check(
        &out,
        d,
        vector(0.05, -0.25),
        vector(0.0, -0.25),
        Some(MirrorRule::Segment),
    );
}

#[test]
fn acute_sixty_degree_wedge() {
    // Fluid wedge of 60 degrees between s (the x axis, x > 0) and r (the ray at 60 degrees):
    // alpha = 300 degrees.
    let (c, s) = (0.5, Real::sqrt(3.0) / 2.0);
    let g = open_wall(&[(3.0 * c, 3.0 * s), (0.0, 0.0), (3.0, 0.0)]);
    let out = run(&g);
    let tan60 = s / c;

    // Behind s, in its strip, but the reflection (0.05, 0.25) lies beyond r: the line y = -0.25
    // meets r' (the ray at -60 degrees) at x = 0.25 / tan 60; mirrored across s that is
    // (0.25 / tan 60, 0.25), on r. The edge is the midpoint, on s.
    let p = vector(0.05, -0.25);
    let m = vector(0.25 / tan60, 0.25);
    let d = dummy_at(&out, p.x, p.y);
    check(
        &out,
        d,
        m,
        vector(0.5 * (p.x + m.x), 0.0),
        Some(MirrorRule::AcuteCorner),
    );
    assert!((m.y - m.x * tan60).abs() < TOL, "the mirror lies on r");

    // Same band, in the vertex's Voronoi fan (x < 0): the same construction.
    let p = vector(-0.05, -0.25);
    let d = dummy_at(&out, p.x, p.y);
    check(
        &out,
        d,
        m,
        vector(0.5 * (p.x + m.x), 0.0),
        Some(MirrorRule::AcuteCorner),
    );

    // Between the extensions of r and s: through the vertex.
    let d = dummy_at(&out, -0.05, -0.05);
    check(
        &out,
        d,
        vector(0.05, 0.05),
        vector(0.0, 0.0),
        Some(MirrorRule::Vertex),
    );

    // Behind s, reflection inside the wedge (angle 11.3 < 60 degrees): across s.
    let d = dummy_at(&out, 0.25, -0.05);
    check(
        &out,
        d,
        vector(0.25, 0.05),
        vector(0.25, 0.0),
        Some(MirrorRule::Segment),
    );

    // Behind r only, in r's band: the distance to r's line is 0.25 sin 60 + 0.05 cos 60; the
    // mirror lands on s at that distance / sin 60 from the vertex.
    let p = vector(-0.25, 0.05);
    let dist = 0.25 * s + 0.05 * c;
    let m = vector(dist / s, 0.0);
    let d = dummy_at(&out, p.x, p.y);
    let mid = (p + m) * 0.5;
    // The edge is the foot of the midpoint on r.
    let e_r = vector(c, s);
    let edge = e_r * mid.dot(&e_r);
    check(&out, d, m, edge, Some(MirrorRule::AcuteCorner));
    assert!(d.mirror_distance > 0.0 && d.mirror_distance < 2.0 * 3.0 * DX);

    // Every mirror lies in the wedge (or on its walls).
    for d in &out.dummies {
        let m = d.mirror;
        let inside = m.y >= -1e-9 * DX && (m.y * c - m.x * s) <= 1e-9 * DX;
        assert!(
            inside,
            "mirror {:?} of {:?} outside the wedge",
            m, d.position
        );
    }
}
