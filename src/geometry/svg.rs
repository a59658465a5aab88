//! A self-contained SVG picture of a geometry and its generated particles, for checking by eye.

use std::fmt::Write;

use super::lattice::bounds;
use super::{GeneratedParticles, Geometry};
use crate::math::{Real, Vector};

/// Width of the drawing area in pixels.
const WIDTH_PX: Real = 1200.0;
/// Margin around the drawing in pixels.
const MARGIN_PX: Real = 20.0;

/// Maps metres (y up) to pixels (y down).
struct View {
    lo: Vector,
    hi: Vector,
    scale: Real,
}

impl View {
    fn x(&self, p: &Vector) -> Real {
        MARGIN_PX + (p.x - self.lo.x) * self.scale
    }
    fn y(&self, p: &Vector) -> Real {
        MARGIN_PX + (self.hi.y - p.y) * self.scale
    }
}

/// Draws the walls (black polylines), fluid particles (blue), dummies (red), mirror points
/// (magenta crosses), edge points (light blue) and the dummy normals (short arrows), with a
/// legend. The picture is about 1200 px wide, y axis up.
pub fn to_svg(geometry: &Geometry, particles: &GeneratedParticles) -> String {
    let all = geometry
        .walls
        .iter()
        .flat_map(|w| w.points.iter())
        .chain(particles.fluid.iter())
        .chain(particles.dummies.iter().map(|d| &d.position))
        .chain(particles.dummies.iter().map(|d| &d.mirror))
        .chain(particles.edges.iter());
    let (mut lo, mut hi) = bounds(all);
    if !(lo.x.is_finite() && hi.x.is_finite() && lo.y.is_finite() && hi.y.is_finite()) {
        lo = Vector::zeros();
        hi = Vector::repeat(1.0);
    }
    let span = (hi - lo).max().max(Real::MIN_POSITIVE);
    let width_m = (hi.x - lo.x).max(1e-3 * span);
    let height_m = (hi.y - lo.y).max(1e-3 * span);
    let scale = WIDTH_PX / width_m;
    let view = View { lo, hi, scale };
    let width = WIDTH_PX + 2.0 * MARGIN_PX;
    let height = height_m * scale + 2.0 * MARGIN_PX + 90.0;
    let dx = if particles.dx > 0.0 && particles.dx.is_finite() {
        particles.dx
    } else {
        1e-2 * span
    };
    let r = (0.3 * dx * scale).clamp(0.4, 6.0);

    let mut s = String::new();
    let _ = writeln!(
        s,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{width:.0}" height="{height:.0}" viewBox="0 0 {width:.1} {height:.1}">"#
    );
    let _ = writeln!(
        s,
        r#"<defs><marker id="arrow" viewBox="0 0 10 10" refX="10" refY="5" markerWidth="4" markerHeight="4" orient="auto-start-reverse"><path d="M0,0 L10,5 L0,10 z" fill="darkgreen"/></marker></defs>"#
    );
    let _ = writeln!(
        s,
        r#"<rect x="0" y="0" width="{width:.1}" height="{height:.1}" fill="white"/>"#
    );

    // Fluid particles.
    let _ = writeln!(s, r#"<g fill="royalblue">"#);
    for p in &particles.fluid {
        let _ = writeln!(
            s,
            r#"<circle cx="{:.2}" cy="{:.2}" r="{r:.2}"/>"#,
            view.x(p),
            view.y(p)
        );
    }
    let _ = writeln!(s, "</g>");
    // Dummies.
    let _ = writeln!(s, r#"<g fill="red">"#);
    for d in &particles.dummies {
        let _ = writeln!(
            s,
            r#"<circle cx="{:.2}" cy="{:.2}" r="{r:.2}"/>"#,
            view.x(&d.position),
            view.y(&d.position)
        );
    }
    let _ = writeln!(s, "</g>");
    // Normals.
    let _ = writeln!(
        s,
        r#"<g stroke="darkgreen" stroke-width="{:.2}" marker-end="url(#arrow)">"#,
        (0.4 * r).max(0.3)
    );
    for d in &particles.dummies {
        let tip = d.position + d.normal * (0.4 * dx);
        let _ = writeln!(
            s,
            r#"<line x1="{:.2}" y1="{:.2}" x2="{:.2}" y2="{:.2}"/>"#,
            view.x(&d.position),
            view.y(&d.position),
            view.x(&tip),
            view.y(&tip)
        );
    }
    let _ = writeln!(s, "</g>");
    // Edge points.
    let _ = writeln!(s, r#"<g fill="lightskyblue">"#);
    for e in &particles.edges {
        let _ = writeln!(
            s,
            r#"<circle cx="{:.2}" cy="{:.2}" r="{:.2}"/>"#,
            view.x(e),
            view.y(e),
            0.6 * r
        );
    }
    let _ = writeln!(s, "</g>");
    // Mirror points.
    let _ = writeln!(
        s,
        r#"<g stroke="magenta" stroke-width="{:.2}">"#,
        (0.4 * r).max(0.3)
    );
    for d in &particles.dummies {
        let (x, y) = (view.x(&d.mirror), view.y(&d.mirror));
        let _ = writeln!(
            s,
            r#"<path d="M{:.2},{:.2} L{:.2},{:.2} M{:.2},{:.2} L{:.2},{:.2}"/>"#,
            x - r,
            y - r,
            x + r,
            y + r,
            x - r,
            y + r,
            x + r,
            y - r
        );
    }
    let _ = writeln!(s, "</g>");
    // Walls.
    for wall in &geometry.walls {
        let pts: Vec<String> = wall
            .points
            .iter()
            .map(|p| format!("{:.2},{:.2}", view.x(p), view.y(p)))
            .collect();
        let tag = if wall.closed { "polygon" } else { "polyline" };
        let _ = writeln!(
            s,
            r#"<{tag} points="{}" fill="none" stroke="black" stroke-width="1.5"><title>wall id {}</title></{tag}>"#,
            pts.join(" "),
            wall.id
        );
    }
    // Legend.
    let ly = height - 80.0;
    let _ = writeln!(
        s,
        r#"<g font-family="sans-serif" font-size="12"><rect x="{:.1}" y="{:.1}" width="560" height="70" fill="white" stroke="gray"/>"#,
        MARGIN_PX, ly
    );
    let items = [
        ("royalblue", "fluid", particles.fluid.len()),
        ("red", "dummies", particles.dummies.len()),
        ("magenta", "mirror points", particles.dummies.len()),
        ("lightskyblue", "edge points", particles.edges.len()),
    ];
    for (k, (color, label, count)) in items.iter().enumerate() {
        let x = MARGIN_PX + 10.0 + 135.0 * k as Real;
        let _ = writeln!(
            s,
            r#"<circle cx="{:.1}" cy="{:.1}" r="5" fill="{color}"/><text x="{:.1}" y="{:.1}">{label} ({count})</text>"#,
            x + 5.0,
            ly + 20.0,
            x + 15.0,
            ly + 24.0
        );
    }
    let _ = writeln!(
        s,
        r#"<line x1="{:.1}" y1="{:.1}" x2="{:.1}" y2="{:.1}" stroke="black" stroke-width="1.5"/><text x="{:.1}" y="{:.1}">walls</text>"#,
        MARGIN_PX + 10.0,
        ly + 50.0,
        MARGIN_PX + 30.0,
        ly + 50.0,
        MARGIN_PX + 35.0,
        ly + 54.0
    );
    let _ = writeln!(
        s,
        r#"<line x1="{:.1}" y1="{:.1}" x2="{:.1}" y2="{:.1}" stroke="darkgreen" marker-end="url(#arrow)"/><text x="{:.1}" y="{:.1}">dummy normals; dx = {} m</text></g>"#,
        MARGIN_PX + 145.0,
        ly + 50.0,
        MARGIN_PX + 165.0,
        ly + 50.0,
        MARGIN_PX + 170.0,
        ly + 54.0,
        particles.dx
    );
    s.push_str("</svg>\n");
    s
}
