//! An upper bound on the work of particle generation, shared by the targets: the harnesses hand
//! a geometry to the library only when this stays small, so that each input runs in
//! milliseconds. The library itself only refuses a box of more than `MAX_LATTICE_POINTS`
//! (2e8) lattice points, which takes seconds to visit.

/// The library refuses a box of more lattice points than this before visiting any of them.
const LIBRARY_LATTICE_LIMIT: f64 = 2.0e8;

/// An upper bound on the lattice points that `mdbc_isph::geometry::generate` visits, in its
/// order: the bounding box of each fluid region, the dummy band around each wall segment, the
/// fan around each joined wall vertex, plus the explicit particles; up to the first box that
/// the library refuses for its size. `walls` are (points, closed), `regions` bounding boxes.
/// Infinite when it cannot tell.
pub fn visits(
    walls: &[(Vec<[f64; 2]>, bool)],
    regions: &[([f64; 2], [f64; 2])],
    explicit: usize,
    dx: f64,
    layers: f64,
) -> f64 {
    if !(dx.is_finite() && dx > 0.0 && layers.is_finite()) {
        return 0.0; // refused by the parameter checks
    }
    // (at least, at most) the lattice points of the box [lo, hi].
    let count = |lo: [f64; 2], hi: [f64; 2]| {
        let n = |a: f64, b: f64, slack: f64| ((b - a) / dx + slack).max(0.0);
        (
            n(lo[0], hi[0], -1.0) * n(lo[1], hi[1], -1.0),
            n(lo[0], hi[0], 2.0) * n(lo[1], hi[1], 2.0),
        )
    };
    let mut boxes: Vec<(f64, f64)> = regions.iter().map(|(lo, hi)| count(*lo, *hi)).collect();
    let limit = layers * dx;
    let pad = limit + dx;
    let mut wlo = [f64::INFINITY; 2];
    let mut whi = [f64::NEG_INFINITY; 2];
    for (pts, closed) in walls {
        let n = pts.len();
        let segments = if *closed { n } else { n.saturating_sub(1) };
        for k in 0..segments {
            let (a, b) = (pts[k], pts[(k + 1) % n]);
            boxes.push(count(
                [a[0].min(b[0]) - pad, a[1].min(b[1]) - pad],
                [a[0].max(b[0]) + pad, a[1].max(b[1]) + pad],
            ));
        }
        for q in pts {
            for k in 0..2 {
                wlo[k] = wlo[k].min(q[k]);
                whi[k] = whi[k].max(q[k]);
            }
        }
    }
    let extent = ((whi[0] - wlo[0]).powi(2) + (whi[1] - wlo[1]).powi(2)).sqrt() + limit;
    let ends: Vec<[f64; 2]> = walls
        .iter()
        .filter(|(p, closed)| !closed && p.len() >= 2)
        .flat_map(|(p, _)| [p[0], p[p.len() - 1]])
        .collect();
    let near = |a: [f64; 2], b: [f64; 2]| (a[0] - b[0]).hypot(a[1] - b[1]) <= 2.0 * dx;
    for (pts, closed) in walls {
        let n = pts.len();
        for (k, &v) in pts.iter().enumerate() {
            let interior = *closed || (k > 0 && k + 1 < n);
            let radius = if interior {
                // limit / sin(half the fluid angle), at most the extent (fan_radius).
                let a = pts[(k + n - 1) % n];
                let b = pts[(k + 1) % n];
                let (u, w) = ([a[0] - v[0], a[1] - v[1]], [b[0] - v[0], b[1] - v[1]]);
                let theta = (u[0] * w[1] - u[1] * w[0])
                    .atan2(u[0] * w[0] + u[1] * w[1])
                    .abs();
                let s = (0.5 * theta).sin();
                if s > 1e-3 {
                    (limit / s).min(extent)
                } else {
                    extent
                }
            } else if ends.iter().filter(|&&e| near(e, v)).count() > 1 {
                // An open end that may be joined to another wall's end.
                extent
            } else {
                continue;
            };
            let r = radius + 2.0 * dx;
            let (_, most) = count([v[0] - r, v[1] - r], [v[0] + r, v[1] + r]);
            boxes.push((0.0, most));
        }
    }
    let mut total = explicit as f64;
    for (least, most) in boxes {
        if least > LIBRARY_LATTICE_LIMIT {
            break;
        }
        total += most;
    }
    if total.is_nan() {
        f64::INFINITY
    } else {
        total
    }
}
