//! The paper's geometries: particle counts of the Lobovsky tank against a hand count, and the
//! validity of every dummy of the Didier breakwater.

use mdbc_isph::geometry::{
    generate, presets, signed_distance, GeneratedParticles, Geometry, GeometryOptions, MirrorRule,
};

fn check_dummies(g: &Geometry, out: &GeneratedParticles) {
    let dx = out.dx;
    for (k, d) in out.dummies.iter().enumerate() {
        assert!(
            (d.normal.norm() - 1.0).abs() < 1e-12,
            "dummy {k}: normal {:?}",
            d.normal
        );
        let sd = signed_distance(g, dx, d.mirror).unwrap();
        assert!(
            sd >= -1e-9 * dx,
            "dummy {k} at {:?}: mirror sd {sd}",
            d.position
        );
        let sdp = signed_distance(g, dx, d.position).unwrap();
        assert!(sdp < 0.0, "dummy {k} is not on the solid side");
        let back = d.position + d.normal * d.mirror_distance;
        assert!(
            (back - d.mirror).norm() < 1e-12,
            "dummy {k}: mirror off its normal"
        );
        let e = out.edges[d.edge];
        assert!(((e - d.position).norm() - d.wall_distance).abs() < 1e-12);
        assert!(
            signed_distance(g, dx, e).unwrap().abs() < 1e-9 * dx,
            "dummy {k}: edge not on a wall"
        );
        assert!(d.wall < g.walls.len());
        assert_eq!(out.edge_walls.len(), out.edges.len());
    }
}

#[test]
fn lobovsky_tank_counts() {
    let g = presets::lobovsky_tank();
    let dx = 0.005;
    let out = generate(&g, dx, &GeometryOptions::default()).unwrap();
    let n = 3;
    let floor_columns = 322; // 1.61 / 0.005
    let wall_rows = 120; // 0.6 / 0.005
    println!(
        "Lobovsky dx = {dx}: fluid {}, dummies {}, mirrors {}, edges {}",
        out.fluid.len(),
        out.dummies.len(),
        out.dummies.len(),
        out.edges.len()
    );
    assert_eq!(out.fluid.len(), 120 * 60);
    let expected_dummies = floor_columns * n + 2 * wall_rows * n + 2 * n * n;
    assert_eq!(expected_dummies, 1704);
    assert_eq!(out.dummies.len(), expected_dummies);
    // One edge per floor column, one per wall row, one per corner vertex shared by its fan.
    let expected_edges = floor_columns + 2 * wall_rows + 2;
    assert_eq!(out.edges.len(), expected_edges);
    let vertex = out
        .dummies
        .iter()
        .filter(|d| d.rule == MirrorRule::Vertex)
        .count();
    assert_eq!(vertex, 2 * n * n);
    // Lowest fluid particle at (dx/2, dx/2), highest at (0.6 - dx/2, 0.3 - dx/2).
    let min_x = out.fluid.iter().map(|p| p.x).fold(f64::INFINITY, f64::min);
    let max_y = out
        .fluid
        .iter()
        .map(|p| p.y)
        .fold(f64::NEG_INFINITY, f64::max);
    assert!((min_x - 0.0025).abs() < 1e-12);
    assert!((max_y - 0.2975).abs() < 1e-12);
    // Dummies at -dx/2, -3dx/2, -5dx/2 below the floor.
    let mut ys: Vec<i64> = out
        .dummies
        .iter()
        .map(|d| (d.position.y / dx * 2.0).round() as i64)
        .filter(|&y| y < 0)
        .collect();
    ys.sort();
    ys.dedup();
    assert_eq!(ys, vec![-5, -3, -1]);
    check_dummies(&g, &out);
}

#[test]
fn didier_breakwater_dummies_are_valid() {
    let g = presets::didier_breakwater(0.266);
    let dx = 0.005;
    let out = generate(&g, dx, &GeometryOptions::default()).unwrap();
    let count = |rule| out.dummies.iter().filter(|d| d.rule == rule).count();
    println!(
        "Didier d = 0.266, dx = {dx}: fluid {}, dummies {}, mirrors {}, edges {} (segment {}, vertex {}, acute {})",
        out.fluid.len(),
        out.dummies.len(),
        out.dummies.len(),
        out.edges.len(),
        count(MirrorRule::Segment),
        count(MirrorRule::Vertex),
        count(MirrorRule::AcuteCorner)
    );
    check_dummies(&g, &out);
    assert_eq!(count(MirrorRule::AcuteCorner), 0, "no acute corner here");
    // Vertex rule: the paddle-floor and berm-wall right angles have 3 x 3 fans each; the toe
    // (alpha = pi + atan(1/3)) has (0.5, -2.5) dx in its fan and (0.5, -1.5) dx on the fan's
    // edge, where the slope and vertex reflections coincide.
    let vertex = count(MirrorRule::Vertex);
    assert!(
        (2 * 9 + 1..=2 * 9 + 2).contains(&vertex),
        "vertex-rule dummies {vertex}"
    );
    // The fluid area is the water polygon's area minus a thin band; the count is within a few
    // hundred of area / dx^2.
    let area = 4.363 * 0.266 - 0.5 * 0.543 * 0.181 - 0.2 * 0.181;
    let estimate = area / (dx * dx);
    assert!(
        (out.fluid.len() as f64 - estimate).abs() < 400.0,
        "fluid {} vs area estimate {estimate}",
        out.fluid.len()
    );
    // The paddle (wall index 1) carries 3 layers over its 0.566 m height: 113 full rows
    // (0.566 / 0.005 = 113.2).
    let paddle = out.dummies.iter().filter(|d| d.wall == 1).count();
    assert_eq!(paddle, 113 * 3);
    let svg = mdbc_isph::geometry::to_svg(&g, &out);
    assert!(svg.starts_with("<svg") && svg.trim_end().ends_with("</svg>"));
}
