//! Checks of the input geometry that do not need the prepared walls.

use std::collections::HashSet;

use super::lattice::polygon_area;
use super::walls::REL_TOL;
use super::{FluidRegion, Geometry, GeometryError, GeometryOptions};
use crate::math::{cross, Real, Vector};

fn finite(p: &Vector) -> bool {
    p.x.is_finite() && p.y.is_finite()
}

/// Checks the spacing and the options.
pub(crate) fn check_options(dx: Real, options: &GeometryOptions) -> Result<(), GeometryError> {
    if !(dx.is_finite() && dx > 0.0) {
        return Err(GeometryError::InvalidSpacing { dx });
    }
    if options.n_layers == 0 {
        return Err(GeometryError::ZeroLayers);
    }
    if !finite(&options.origin) {
        return Err(GeometryError::NonFinite {
            item: "the lattice origin".to_string(),
        });
    }
    Ok(())
}

/// Checks that every coordinate of the input is finite.
pub(crate) fn check_finite(geometry: &Geometry) -> Result<(), GeometryError> {
    for (w, wall) in geometry.walls.iter().enumerate() {
        if let Some(k) = wall.points.iter().position(|p| !finite(p)) {
            return Err(GeometryError::NonFinite {
                item: format!("point {k} of wall id {} (index {w})", wall.id),
            });
        }
    }
    for (r, region) in geometry.fluid_regions.iter().enumerate() {
        let bad = match region {
            FluidRegion::Rectangle { min, max } => (!finite(min) || !finite(max)).then_some(0),
            FluidRegion::Polygon(points) => points.iter().position(|p| !finite(p)),
        };
        if let Some(k) = bad {
            return Err(GeometryError::NonFinite {
                item: format!("point {k} of fluid region {r}"),
            });
        }
    }
    if let Some(k) = geometry.explicit_fluid.iter().position(|p| !finite(p)) {
        return Err(GeometryError::NonFinite {
            item: format!("explicit fluid particle {k}"),
        });
    }
    for (k, d) in geometry.explicit_dummies.iter().enumerate() {
        if !finite(&d.position) || !finite(&d.normal) || !d.wall_distance.is_finite() {
            return Err(GeometryError::NonFinite {
                item: format!("explicit dummy {k}"),
            });
        }
    }
    Ok(())
}

/// Distance from `p` to the segment `a b`.
fn point_segment_distance(p: &Vector, a: &Vector, b: &Vector) -> Real {
    let ab = b - a;
    let l2 = ab.norm_squared();
    if l2 <= 0.0 {
        return (p - a).norm();
    }
    let u = ((p - a).dot(&ab) / l2).clamp(0.0, 1.0);
    (p - (a + ab * u)).norm()
}

/// Whether two segments cross or touch (within `tol`).
fn segments_meet(a: &Vector, b: &Vector, c: &Vector, d: &Vector, tol: Real) -> bool {
    let lab = (b - a).norm();
    let lcd = (d - c).norm();
    let d1 = cross(&(d - c), &(a - c)) / lcd;
    let d2 = cross(&(d - c), &(b - c)) / lcd;
    let d3 = cross(&(b - a), &(c - a)) / lab;
    let d4 = cross(&(b - a), &(d - a)) / lab;
    let proper = ((d1 > tol && d2 < -tol) || (d1 < -tol && d2 > tol))
        && ((d3 > tol && d4 < -tol) || (d3 < -tol && d4 > tol));
    proper
        || point_segment_distance(a, c, d) <= tol
        || point_segment_distance(b, c, d) <= tol
        || point_segment_distance(c, a, b) <= tol
        || point_segment_distance(d, a, b) <= tol
}

/// Checks point counts, segment lengths, unique ids and self-intersections of the walls.
pub(crate) fn check_walls(geometry: &Geometry, dx: Real) -> Result<(), GeometryError> {
    let tol = REL_TOL * dx;
    let mut ids = HashSet::new();
    for wall in &geometry.walls {
        if !ids.insert(wall.id) {
            return Err(GeometryError::DuplicateWallId { wall: wall.id });
        }
        let m = wall.points.len();
        let needed = if wall.closed { 3 } else { 2 };
        if m < needed {
            return Err(GeometryError::TooFewPoints {
                wall: wall.id,
                points: m,
                closed: wall.closed,
            });
        }
        let nseg = if wall.closed { m } else { m - 1 };
        let seg = |k: usize| (wall.points[k], wall.points[(k + 1) % m]);
        for k in 0..nseg {
            let (a, b) = seg(k);
            if (b - a).norm() < tol {
                return Err(GeometryError::ZeroLengthSegment {
                    wall: wall.id,
                    segment: k,
                });
            }
        }
        for k in 0..nseg {
            let (a, b) = seg(k);
            for l in k + 1..nseg {
                let (c, d) = seg(l);
                let adjacent_next = l == k + 1;
                let adjacent_wrap = wall.closed && k == 0 && l == nseg - 1;
                let meets = if adjacent_next {
                    // Shared vertex b == c: overlap if a folds onto (c, d) or d onto (a, b).
                    point_segment_distance(&a, &c, &d) <= tol
                        || point_segment_distance(&d, &a, &b) <= tol
                } else if adjacent_wrap {
                    // Shared vertex a == d.
                    point_segment_distance(&b, &c, &d) <= tol
                        || point_segment_distance(&c, &a, &b) <= tol
                } else {
                    segments_meet(&a, &b, &c, &d, tol)
                };
                if meets {
                    return Err(GeometryError::SelfIntersection {
                        wall: wall.id,
                        first: k,
                        second: l,
                    });
                }
            }
        }
    }
    Ok(())
}

/// Checks that no region is degenerate.
pub(crate) fn check_regions(geometry: &Geometry, dx: Real) -> Result<(), GeometryError> {
    for (r, region) in geometry.fluid_regions.iter().enumerate() {
        match region {
            FluidRegion::Rectangle { min, max } => {
                if min.x >= max.x || min.y >= max.y {
                    return Err(GeometryError::DegenerateRegion {
                        region: r,
                        reason:
                            "the rectangle's min corner is not below and left of its max corner",
                    });
                }
            }
            FluidRegion::Polygon(points) => {
                if points.len() < 3 {
                    return Err(GeometryError::DegenerateRegion {
                        region: r,
                        reason: "a polygon needs at least three points",
                    });
                }
                if polygon_area(points).abs() <= REL_TOL * dx * dx {
                    return Err(GeometryError::DegenerateRegion {
                        region: r,
                        reason: "the polygon has zero area",
                    });
                }
            }
        }
    }
    Ok(())
}
