//! Properties of the generated dummies on random convex and star-shaped polygons (fluid inside),
//! checked against a signed distance computed independently in this file.

use std::collections::HashSet;
use std::f64::consts::PI;

use mdbc_isph::geometry::{
    generate, FluidRegion, FluidSide, Geometry, GeometryOptions, MirrorRule, Wall, WallCondition,
    WallMotion,
};
use mdbc_isph::math::{vector, Real, Vector};
use proptest::prelude::*;

const DX: Real = 0.01;

fn segment_distance(p: &Vector, a: &Vector, b: &Vector) -> Real {
    let ab = b - a;
    let u = ((p - a).dot(&ab) / ab.norm_squared()).clamp(0.0, 1.0);
    (p - (a + ab * u)).norm()
}

fn inside(poly: &[Vector], p: &Vector) -> bool {
    let mut c = false;
    let mut j = poly.len() - 1;
    for i in 0..poly.len() {
        let (a, b) = (poly[i], poly[j]);
        if (a.y > p.y) != (b.y > p.y) && p.x < a.x + (p.y - a.y) * (b.x - a.x) / (b.y - a.y) {
            c = !c;
        }
        j = i;
    }
    c
}

/// Signed distance to the polygon's boundary, positive inside.
fn sd(poly: &[Vector], p: &Vector) -> Real {
    let n = poly.len();
    let d = (0..n)
        .map(|i| segment_distance(p, &poly[i], &poly[(i + 1) % n]))
        .fold(Real::INFINITY, Real::min);
    if inside(poly, p) {
        d
    } else {
        -d
    }
}

/// Counter-clockwise polygon from angular gap weights and radius factors.
fn polygon(weights: &[Real], radii: &[Real], r: Real, rot: Real, c: Vector) -> Vec<Vector> {
    let total: Real = weights.iter().sum();
    let mut angle = rot;
    let mut pts = Vec::new();
    for (w, f) in weights.iter().zip(radii) {
        pts.push(c + vector(angle.cos(), angle.sin()) * (r * f));
        angle += 2.0 * PI * w / total;
    }
    pts
}

fn check_polygon(poly: Vec<Vector>, origin: Vector) -> Result<(), TestCaseError> {
    let n_layers = 3;
    let g = Geometry {
        walls: vec![Wall {
            id: 1,
            points: poly.clone(),
            closed: true,
            fluid_side: FluidSide::Left,
            condition: WallCondition::NoSlip,
            motion: WallMotion::Fixed,
        }],
        fluid_regions: vec![FluidRegion::Polygon(poly.clone())],
        ..Geometry::default()
    };
    let opts = GeometryOptions { n_layers, origin };
    let out = generate(&g, DX, &opts).map_err(|e| TestCaseError::fail(e.to_string()))?;
    let tol = 1e-9 * DX;
    let key = |p: &Vector| {
        let q = (p - origin) / DX;
        ((q.x - 0.5).round() as i64, (q.y - 0.5).round() as i64)
    };
    let mut positions = HashSet::new();
    for d in &out.dummies {
        let p = d.position;
        let on_lattice = {
            let q = (p - origin) / DX - vector(0.5, 0.5);
            (q.x - q.x.round()).abs() < 1e-6 && (q.y - q.y.round()).abs() < 1e-6
        };
        prop_assert!(on_lattice, "dummy {:?} off the lattice", p);
        prop_assert!(positions.insert(key(&p)), "dummy {:?} twice", p);
        prop_assert!((d.normal.norm() - 1.0).abs() < 1e-12);
        let sdp = sd(&poly, &p);
        prop_assert!(sdp < 0.0, "dummy {:?} inside the fluid", p);
        let sdm = sd(&poly, &d.mirror);
        prop_assert!(
            sdm >= -tol,
            "mirror {:?} of {:?} in the solid ({})",
            d.mirror,
            p,
            sdm
        );
        prop_assert!(((d.mirror - p).norm() - d.mirror_distance).abs() < 1e-12);
        prop_assert!((p + d.normal * d.mirror_distance - d.mirror).norm() < 1e-12);
        let e = out.edges[d.edge];
        prop_assert!(sd(&poly, &e).abs() < tol, "edge {:?} off the wall", e);
        prop_assert!(((e - p).norm() - d.wall_distance).abs() < 1e-12);
        match d.rule {
            MirrorRule::Segment => {
                prop_assert!((d.mirror_distance - 2.0 * d.wall_distance).abs() < tol);
                prop_assert!(
                    (sdp + d.wall_distance).abs() < tol,
                    "edge is the nearest point"
                );
                prop_assert!(((p + d.mirror) * 0.5 - e).norm() < tol);
                prop_assert!(sdm <= d.wall_distance + tol);
            }
            MirrorRule::Vertex => {
                prop_assert!((d.mirror_distance - 2.0 * d.wall_distance).abs() < tol);
                prop_assert!(((p + d.mirror) * 0.5 - e).norm() < tol);
                prop_assert!(
                    poly.iter().any(|v| (v - e).norm() < tol),
                    "edge not a vertex"
                );
            }
            MirrorRule::AcuteCorner => {
                prop_assert!(sdm.abs() < 1e-9, "acute mirror on the wall, sd {}", sdm);
            }
            MirrorRule::Explicit => prop_assert!(false, "no explicit dummies here"),
        }
    }
    // Completeness: every lattice point within n_layers dx behind the wall is a dummy, and the
    // fluid is every lattice point at least dx/2 inside.
    let lo = poly
        .iter()
        .fold(Vector::repeat(Real::INFINITY), |a, p| a.inf(p));
    let hi = poly
        .iter()
        .fold(Vector::repeat(Real::NEG_INFINITY), |a, p| a.sup(p));
    let pad = (n_layers + 1) as Real * DX;
    let (i0, j0) = key(&(lo - Vector::repeat(pad)));
    let (i1, j1) = key(&(hi + Vector::repeat(pad)));
    let fluid: HashSet<_> = out.fluid.iter().map(key).collect();
    prop_assert_eq!(fluid.len(), out.fluid.len());
    for j in j0..=j1 {
        for i in i0..=i1 {
            let p = origin + vector((i as Real + 0.5) * DX, (j as Real + 0.5) * DX);
            let s = sd(&poly, &p);
            if s < -1e-6 * DX && s > -(n_layers as Real) * DX * (1.0 - 1e-9) {
                prop_assert!(
                    positions.contains(&(i, j)),
                    "missing dummy at {:?} (sd {})",
                    p,
                    s
                );
            }
            if s >= 0.5 * DX + 1e-6 * DX {
                prop_assert!(fluid.contains(&(i, j)), "missing fluid at {:?}", p);
            }
            if fluid.contains(&(i, j)) {
                prop_assert!(s >= 0.5 * DX - 1e-6 * DX);
            }
        }
    }
    Ok(())
}

fn frame() -> impl Strategy<Value = (Real, Real, Vector, Vector)> {
    (
        0.3..0.5f64,
        0.0..(2.0 * PI),
        (-1.0..1.0f64, -1.0..1.0f64),
        (0.0..DX, 0.0..DX),
    )
        .prop_map(|(r, rot, (cx, cy), (ox, oy))| (r, rot, vector(cx, cy), vector(ox, oy)))
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    /// Convex polygons with fluid inside; adjacent gaps up to 2/3 of a turn make fluid angles
    /// down to 60 degrees (acute corners).
    #[test]
    fn convex_polygons(weights in prop::collection::vec(1.0..2.0f64, 4..10), f in frame()) {
        let (r, rot, c, origin) = f;
        let radii = vec![1.0; weights.len()];
        check_polygon(polygon(&weights, &radii, r, rot, c), origin)?;
    }

    /// Star-shaped polygons with fluid inside: radii vary, so some vertices are reflex (convex
    /// solid corners) and some are sharper fluid corners.
    #[test]
    fn star_polygons(
        pairs in prop::collection::vec((1.0..2.0f64, 0.7..1.0f64), 5..12),
        f in frame(),
    ) {
        let (r, rot, c, origin) = f;
        let weights: Vec<Real> = pairs.iter().map(|p| p.0).collect();
        let radii: Vec<Real> = pairs.iter().map(|p| p.1).collect();
        check_polygon(polygon(&weights, &radii, r, rot, c), origin)?;
    }
}
