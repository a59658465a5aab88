//! Prepared walls: segments with their fluid normals, vertices with their solid-side angles, the
//! signed distance and the classification of a solid-side point into a dummy with its mirror.

use std::f64::consts::PI;

use super::{GeometryError, MirrorRule, Wall};
use crate::math::{cross, perp, Real, Vector};

use super::FluidSide;

/// Angular tolerance (radians) when comparing a corner angle with `pi` or `3 pi / 2`.
const ANGLE_TOL: Real = 1e-9;

/// Relative tolerance (in units of `dx`) of the geometric tests.
pub(crate) const REL_TOL: Real = 1e-9;

/// One straight piece of a wall.
#[derive(Clone, Debug)]
pub(crate) struct Segment {
    /// Start point.
    pub a: Vector,
    /// End point.
    pub b: Vector,
    /// Unit direction `a -> b`.
    pub t: Vector,
    /// Unit normal pointing into the fluid.
    pub n: Vector,
    /// Length.
    pub len: Real,
    /// Index of the wall in [`super::Geometry::walls`].
    pub wall: usize,
    /// Vertex at `a`.
    pub v0: usize,
    /// Vertex at `b`.
    pub v1: usize,
}

impl Segment {
    /// Signed distance of `p` to the line of the segment, positive on the fluid side.
    pub fn line_sd(&self, p: &Vector) -> Real {
        (p - self.a).dot(&self.n)
    }

    /// Unit direction of the segment pointing away from the vertex `v`.
    fn away_from(&self, v: usize) -> Vector {
        if v == self.v0 {
            self.t
        } else {
            -self.t
        }
    }

    /// Distance from `p` to the segment and the clamped parameter of its foot.
    fn distance(&self, p: &Vector) -> (Real, Real, Vector) {
        let u = ((p - self.a).dot(&self.t) / self.len).clamp(0.0, 1.0);
        let foot = self.a + self.t * (u * self.len);
        ((p - foot).norm(), u, foot)
    }
}

/// A polyline vertex, possibly joining the ends of two different walls.
#[derive(Clone, Debug)]
pub(crate) struct Vertex {
    /// Position.
    pub p: Vector,
    /// Adjacent segments: one at an open end, two elsewhere.
    pub segs: Vec<usize>,
    /// Wall owning the vertex (the lower index at a junction of two walls).
    pub wall: usize,
    /// Angle of the fluid wedge at the vertex (`2 pi - alpha`); `pi` at an open end.
    pub fluid_angle: Real,
    /// Pseudo-normal (sum of the two segment normals) used for the sign at the vertex.
    pub pseudo: Vector,
}

impl Vertex {
    /// Solid-side angle `alpha` of the paper.
    pub fn alpha(&self) -> Real {
        2.0 * PI - self.fluid_angle
    }

    /// Whether both sides of the vertex carry a segment.
    pub fn is_joined(&self) -> bool {
        self.segs.len() == 2
    }

    /// The adjacent segment other than `s`.
    fn other(&self, s: usize) -> Option<usize> {
        self.segs.iter().copied().find(|&k| k != s)
    }
}

/// The wall feature nearest to a point.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Feature {
    /// The interior of a segment.
    Interior(usize),
    /// A vertex.
    Vertex(usize),
}

/// The nearest wall point to a query point.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Nearest {
    /// Unsigned distance.
    pub dist: Real,
    /// Signed distance, positive on the fluid side.
    pub sd: Real,
    /// Nearest wall point.
    pub foot: Vector,
    /// Nearest feature.
    pub feature: Feature,
}

/// A dummy placement found by [`WallSet::classify`], before the edge points are shared.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Placement {
    /// Mirror point.
    pub mirror: Vector,
    /// Edge point on the wall.
    pub edge: Vector,
    /// Index of the wall of the nearest feature.
    pub wall: usize,
    /// Rule used.
    pub rule: MirrorRule,
}

/// All walls of a geometry, prepared for distance queries.
#[derive(Clone, Debug, Default)]
pub(crate) struct WallSet {
    /// Segments of all walls.
    pub segments: Vec<Segment>,
    /// Vertices of all walls, after the ends of different walls that coincide are joined.
    pub vertices: Vec<Vertex>,
}

impl WallSet {
    /// Builds the segments and vertices. The walls must already be validated (finite points,
    /// enough points, no zero-length segments).
    pub fn new(walls: &[Wall], dx: Real) -> Result<Self, GeometryError> {
        let mut segments = Vec::new();
        let mut vertices: Vec<Vertex> = Vec::new();
        for (w, wall) in walls.iter().enumerate() {
            let m = wall.points.len();
            let base = vertices.len();
            for p in &wall.points {
                vertices.push(Vertex {
                    p: *p,
                    segs: Vec::with_capacity(2),
                    wall: w,
                    fluid_angle: PI,
                    pseudo: Vector::zeros(),
                });
            }
            let nseg = if wall.closed { m } else { m - 1 };
            for k in 0..nseg {
                let (i0, i1) = (k, (k + 1) % m);
                let a = wall.points[i0];
                let b = wall.points[i1];
                let len = (b - a).norm();
                let t = (b - a) / len;
                let n = match wall.fluid_side {
                    FluidSide::Left => perp(&t),
                    FluidSide::Right => -perp(&t),
                };
                let s = segments.len();
                segments.push(Segment {
                    a,
                    b,
                    t,
                    n,
                    len,
                    wall: w,
                    v0: base + i0,
                    v1: base + i1,
                });
                vertices[base + i0].segs.push(s);
                vertices[base + i1].segs.push(s);
            }
        }

        // Join the open ends of different walls (or of one wall) that coincide.
        let tol = REL_TOL * dx;
        let ends: Vec<usize> = (0..vertices.len())
            .filter(|&v| vertices[v].segs.len() == 1)
            .collect();
        let mut joined = vec![false; vertices.len()];
        for (ia, &va) in ends.iter().enumerate() {
            if joined[va] {
                continue;
            }
            let partners: Vec<usize> = ends[ia + 1..]
                .iter()
                .copied()
                .filter(|&vb| (vertices[vb].p - vertices[va].p).norm() <= tol)
                .collect();
            match partners.as_slice() {
                [] => {}
                [vb] => {
                    let vb = *vb;
                    let sb = vertices[vb].segs[0];
                    joined[va] = true;
                    joined[vb] = true;
                    vertices[va].segs.push(sb);
                    vertices[va].wall = vertices[va].wall.min(vertices[vb].wall);
                    vertices[vb].segs.clear();
                    let seg = &mut segments[sb];
                    if seg.v0 == vb {
                        seg.v0 = va;
                    } else {
                        seg.v1 = va;
                    }
                }
                _ => {
                    return Err(GeometryError::AmbiguousJunction {
                        position: vertices[va].p,
                        ends: partners.len() + 1,
                    })
                }
            }
        }

        // Angles and pseudo-normals.
        for (v, vx) in vertices.iter_mut().enumerate() {
            if vx.segs.len() != 2 {
                continue;
            }
            let (s1, s2) = (vx.segs[0], vx.segs[1]);
            let e1 = segments[s1].away_from(v);
            let e2 = segments[s2].away_from(v);
            let n1 = segments[s1].n;
            let n2 = segments[s2].n;
            let c = cross(&e1, &e2);
            let phi = c.abs().atan2(e1.dot(&e2));
            let side1 = e2.dot(&n1);
            let side2 = e1.dot(&n2);
            let wall_a = walls[segments[s1].wall].id;
            let wall_b = walls[segments[s2].wall].id;
            let theta = if phi < ANGLE_TOL {
                // Folding back onto itself; within one wall this is caught earlier.
                return Err(GeometryError::InconsistentFluidSide {
                    first: wall_a,
                    second: wall_b,
                    position: vx.p,
                });
            } else if PI - phi < ANGLE_TOL {
                if n1.dot(&n2) <= 0.0 {
                    return Err(GeometryError::InconsistentFluidSide {
                        first: wall_a,
                        second: wall_b,
                        position: vx.p,
                    });
                }
                PI
            } else {
                if (side1 > 0.0) != (side2 > 0.0) {
                    return Err(GeometryError::InconsistentFluidSide {
                        first: wall_a,
                        second: wall_b,
                        position: vx.p,
                    });
                }
                if side1 > 0.0 {
                    phi
                } else {
                    2.0 * PI - phi
                }
            };
            vx.fluid_angle = theta;
            vx.pseudo = n1 + n2;
        }
        Ok(Self { segments, vertices })
    }

    /// Whether there are no walls.
    pub fn is_empty(&self) -> bool {
        self.segments.is_empty()
    }

    /// Nearest wall point to `p`, or `None` without walls.
    pub fn nearest(&self, p: &Vector) -> Option<Nearest> {
        let mut best: Option<(Real, usize, Real, Vector)> = None;
        for (k, seg) in self.segments.iter().enumerate() {
            let (d, u, foot) = seg.distance(p);
            if best.map_or(true, |b| d < b.0) {
                best = Some((d, k, u, foot));
            }
        }
        let (dist, k, u, foot) = best?;
        let seg = &self.segments[k];
        let feature = if u <= 0.0 {
            Feature::Vertex(seg.v0)
        } else if u >= 1.0 {
            Feature::Vertex(seg.v1)
        } else {
            Feature::Interior(k)
        };
        let side = match feature {
            Feature::Interior(_) => (p - foot).dot(&seg.n),
            Feature::Vertex(v) => {
                let vx = &self.vertices[v];
                if vx.is_joined() {
                    (p - vx.p).dot(&vx.pseudo)
                } else {
                    seg.line_sd(p)
                }
            }
        };
        let sd = if side < 0.0 { -dist } else { dist };
        Some(Nearest {
            dist,
            sd,
            foot,
            feature,
        })
    }

    /// Signed distance to the walls (positive on the fluid side); `+inf` without walls.
    pub fn signed_distance(&self, p: &Vector) -> Real {
        self.nearest(p).map_or(Real::INFINITY, |n| n.sd)
    }

    /// Radius around vertex `v` within which its fan of dummies can reach, for `limit = n dx`.
    pub fn fan_radius(&self, v: usize, limit: Real, extent: Real) -> Real {
        let vx = &self.vertices[v];
        if !vx.is_joined() || vx.fluid_angle >= PI {
            return limit;
        }
        let s = (0.5 * vx.fluid_angle).sin();
        if s <= 0.0 {
            return extent;
        }
        (limit / s).min(extent)
    }

    /// Decides whether the solid-side lattice point `p` is a dummy and where its mirror is.
    ///
    /// Returns `None` for points in the fluid, on the wall, farther than `n_layers dx` or nearest
    /// to an open end of a wall.
    pub fn classify(&self, p: &Vector, limit: Real, dx: Real) -> Option<Placement> {
        let tol = REL_TOL * dx;
        let near = self.nearest(p)?;
        if near.sd >= 0.0 || near.dist <= tol {
            return None;
        }
        match near.feature {
            Feature::Interior(s) => {
                if near.dist >= limit {
                    return None;
                }
                let seg = &self.segments[s];
                for v in [seg.v0, seg.v1] {
                    let vx = &self.vertices[v];
                    if !vx.is_joined() || vx.alpha() <= 1.5 * PI + ANGLE_TOL {
                        continue;
                    }
                    if let Some(r) = vx.other(s) {
                        if let Some(pl) = self.acute(p, s, r, v, seg.wall, tol) {
                            return Some(pl);
                        }
                    }
                }
                for v in [seg.v0, seg.v1] {
                    let vx = &self.vertices[v];
                    if !vx.is_joined() || vx.alpha() >= PI - ANGLE_TOL {
                        continue;
                    }
                    if let Some(r) = vx.other(s) {
                        let (dr, _, _) = self.segments[r].distance(p);
                        if (dr - near.dist).abs() <= tol {
                            return Some(Placement {
                                mirror: vx.p * 2.0 - p,
                                edge: vx.p,
                                wall: vx.wall,
                                rule: MirrorRule::Vertex,
                            });
                        }
                    }
                }
                Some(Placement {
                    mirror: p + seg.n * (2.0 * near.dist),
                    edge: near.foot,
                    wall: seg.wall,
                    rule: MirrorRule::Segment,
                })
            }
            Feature::Vertex(v) => {
                let vx = &self.vertices[v];
                if !vx.is_joined() {
                    return None;
                }
                let (s, r) = (vx.segs[0], vx.segs[1]);
                let ls = self.segments[s].line_sd(p);
                let lr = self.segments[r].line_sd(p);
                let crit = if vx.alpha() < PI - ANGLE_TOL {
                    near.dist
                } else {
                    ls.abs().max(lr.abs())
                };
                if crit >= limit {
                    return None;
                }
                if vx.alpha() > 1.5 * PI + ANGLE_TOL {
                    let s_solid = ls < -tol;
                    let r_solid = lr < -tol;
                    if s_solid && !r_solid {
                        if let Some(pl) = self.acute(p, s, r, v, vx.wall, tol) {
                            return Some(pl);
                        }
                    } else if r_solid && !s_solid {
                        if let Some(pl) = self.acute(p, r, s, v, vx.wall, tol) {
                            return Some(pl);
                        }
                    }
                }
                Some(Placement {
                    mirror: vx.p * 2.0 - p,
                    edge: vx.p,
                    wall: vx.wall,
                    rule: MirrorRule::Vertex,
                })
            }
        }
    }

    /// The acute-corner rule (paper Fig. 4, second sub-case) for `p` behind segment `s` at the
    /// vertex `v` shared with `r`, when the reflection of `p` across `s` lands beyond `r`.
    fn acute(
        &self,
        p: &Vector,
        s: usize,
        r: usize,
        v: usize,
        wall: usize,
        tol: Real,
    ) -> Option<Placement> {
        let vx = &self.vertices[v];
        let seg_s = &self.segments[s];
        let seg_r = &self.segments[r];
        let d = -seg_s.line_sd(p);
        if d <= tol {
            return None;
        }
        let reflected = p + seg_s.n * (2.0 * d);
        if (reflected - vx.p).dot(&seg_r.n) >= -tol {
            return None;
        }
        // The line parallel to s through p meets r' (r mirrored about s) at q; q mirrored across
        // s lies on r at distance mu = d / (e_r . n_s) from the vertex.
        let e_r = seg_r.away_from(v);
        let denom = e_r.dot(&seg_s.n);
        if denom <= REL_TOL {
            return None;
        }
        let mirror = vx.p + e_r * (d / denom);
        let mid = (p + mirror) * 0.5;
        let edge = self.nearest(&mid).map_or(mid, |n| n.foot);
        Some(Placement {
            mirror,
            edge,
            wall,
            rule: MirrorRule::AcuteCorner,
        })
    }
}
