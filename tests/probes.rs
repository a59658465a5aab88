//! The probes' point readings through a cell grid ([`PointSampler`]) against the solver's scans
//! of every particle ([`Solver::pressure_at`], [`Solver::velocity_at`]) and against Shepard
//! sums written out here: the same values, bit for bit, on a moving state with dry points,
//! points outside the tank and inactive dummies; and the wall pressure at and above a still
//! surface.

use mdbc_isph::geometry::presets;
use mdbc_isph::kernel::Kernel;
use mdbc_isph::probes::{NamedProbe, PointSampler, Probe, ProbeSet};
use mdbc_isph::{Parameters, Solver, Vector};

/// The pressure and fluid velocity at `x` by a loop over every particle in index order: the
/// Shepard averages the probes document (active dummies count for the pressure only), the
/// pressure times the support's wet share `min(1, 2 F / (1 / V - D))`, `F` the fluid's and `D`
/// every dummy's kernel sum, `V = dx^2`.
fn by_hand(s: &Solver, x: Vector) -> (Option<f64>, Option<Vector>) {
    let p = s.particles();
    let (k, support) = (s.kernel(), s.kernel().support());
    let (mut pn, mut pd, mut vn, mut vd) = (0.0, 0.0, Vector::zeros(), 0.0);
    let mut dummies = 0.0;
    for i in 0..p.len() {
        let d = (p.position[i] - x).norm();
        if d >= support {
            continue;
        }
        let w = k.w(d);
        if i < p.n_fluid || s.boundary().active[i - p.n_fluid] {
            pn += w * p.pressure[i];
            pd += w;
        }
        if i < p.n_fluid {
            vn += p.velocity[i] * w;
            vd += w;
        } else {
            dummies += w;
        }
    }
    let full = 1.0 / (s.parameters().dx * s.parameters().dx) - dummies;
    let share = if full > 0.0 {
        (2.0 * vd / full).min(1.0)
    } else {
        1.0
    };
    let pressure = (vd > 0.0).then(|| pn / pd * share);
    (pressure, (vd > 0.0).then(|| vn / vd))
}

/// The coarse dam break 0.45 s after release, just after the impact on the far wall: water
/// running up the wall, dry and wet floor, dummies near the water active and the others not.
fn state() -> Solver {
    let params = Parameters {
        dx: 0.02,
        ..Parameters::default()
    };
    let mut s = Solver::new(params, &presets::lobovsky_tank()).expect("valid case");
    s.advance_to(0.45).expect("steps");
    s
}

#[test]
fn the_sampler_reads_what_the_scans_read() {
    let s = state();
    let active = &s.boundary().active;
    assert!(
        active.iter().any(|&a| a) && active.iter().any(|&a| !a),
        "the state must have active and inactive dummies"
    );
    let sampler = PointSampler::new(&s);
    let (mut wet, mut dry) = (0, 0);
    // Every 7 mm (not a divisor of the 20 mm spacing, so points fall everywhere in a cell) from
    // 0.1 m outside the tank's walls to 0.1 m beyond them.
    for a in 0..=260 {
        for b in 0..=114 {
            let x = Vector::new(-0.1 + 0.007 * a as f64, -0.1 + 0.007 * b as f64);
            let (p0, v0) = by_hand(&s, x);
            let bits = |v: Option<Vector>| v.map(|v| (v.x.to_bits(), v.y.to_bits()));
            let p = sampler.pressure_at(x);
            assert_eq!(p.map(f64::to_bits), p0.map(f64::to_bits), "p at {x:?}");
            assert_eq!(s.pressure_at(x).map(f64::to_bits), p0.map(f64::to_bits));
            assert_eq!(bits(sampler.velocity_at(x)), bits(v0), "v at {x:?}");
            assert_eq!(bits(s.velocity_at(x)), bits(v0), "v at {x:?}");
            if p.is_some() {
                wet += 1;
            } else {
                dry += 1;
            }
        }
    }
    assert!(wet > 1000 && dry > 1000, "{wet} wet and {dry} dry points");
}

#[test]
fn a_probe_set_reads_the_scans_values() {
    // The wall force is the sum of pressures every dx / 2 along the wall; read through the probe
    // set's sampler it must equal the same sum of the solver's scans, in the same order.
    let s = state();
    let geometry = presets::lobovsky_tank();
    let probes = ProbeSet::new(
        &s,
        &geometry.walls,
        vec![
            NamedProbe::new("p", Probe::pressure(Vector::new(1.61, 0.015))),
            NamedProbe::new(
                "fx",
                Probe::WallForce {
                    wall: geometry.walls[0].id,
                    component: mdbc_isph::probes::Component::X,
                },
            ),
        ],
    )
    .unwrap();
    let values = probes.sample(&s);
    assert_eq!(
        values[0].to_bits(),
        s.pressure_at(Vector::new(1.61, 0.015)).unwrap().to_bits()
    );
    let wall = &geometry.walls[0];
    let (mut fx, mut wet) = (0.0, 0);
    let n = wall.points.len();
    let segments = if wall.closed { n } else { n - 1 };
    for k in 0..segments {
        let a = wall.points[k];
        let t = wall.points[(k + 1) % n] - a;
        let len = t.norm();
        let side = match wall.fluid_side {
            mdbc_isph::geometry::FluidSide::Left => 1.0,
            mdbc_isph::geometry::FluidSide::Right => -1.0,
        };
        let normal_x = -t.y * (side / len);
        let m = (len / (0.5 * 0.02)).ceil().max(1.0) as usize;
        let ds = len / m as f64;
        for j in 0..m {
            let x = a + t * ((j as f64 + 0.5) / m as f64);
            if let Some(p) = s.pressure_at(x) {
                fx -= normal_x * (p * ds);
                wet += 1;
            }
        }
    }
    // The water covers the floor from wall to wall (161 samples) and runs up the far wall.
    assert!(wet > 161, "{wet} wet samples");
    assert!(fx != 0.0, "the walls carry a horizontal load");
    assert_eq!(
        values[1].to_bits(),
        fx.to_bits(),
        "{} against {fx}",
        values[1]
    );
}

#[test]
fn a_wall_point_above_still_water_reads_what_covers_it() {
    // Still water 0.3 m deep at dx = 20 mm after it has settled: a point on the side wall reads
    // the hydrostatic pressure below the surface and falls to nothing above it, where only the
    // rim of its support reaches the top layers. (The top layers' pressures are small, so the
    // bare Shepard average passes this too; the wet share itself is pinned by the rule written
    // out in `by_hand` and checked on the moving state above.)
    let (dx, depth) = (0.02, 0.3);
    let params = Parameters {
        dx,
        ..Parameters::default()
    };
    let mut s = Solver::new(params, &presets::still_tank(0.6, depth, 0.6)).expect("valid case");
    s.advance_to(0.2).expect("steps");
    let (rho, g) = (1000.0, 9.81);
    let h = s.kernel().h();
    let read = |y: f64| s.pressure_at(Vector::new(0.0, y));
    // Two smoothing lengths under the surface the support is full: hydrostatic within 1 % of
    // rho g (depth - dx / 2 - y), the zero of the scheme's pressure lying at the centres of the
    // top layer, where the free surface's Dirichlet condition holds (0.1-0.6 % off at this
    // depth and spacing; the still-water test holds the floor within 2 %).
    let y = depth - 2.0 * h;
    let p = read(y).expect("wet");
    let hydro = rho * g * (depth - 0.5 * dx - y);
    assert!(
        (p - hydro).abs() < 0.01 * hydro,
        "{p} Pa at y = {y} against {hydro}"
    );
    // From there up the readings fall (allowing 1 % of rho g dx between neighbouring points
    // for the particles' roughness) and vanish within one support above the surface.
    let mut last = f64::INFINITY;
    let mut y = depth - 2.0 * h;
    while y < depth + 2.0 * h {
        let p = read(y).unwrap_or(0.0);
        assert!(
            p <= last + 0.01 * rho * g * dx,
            "{p} Pa at y = {y} after {last}"
        );
        last = p;
        y += 0.25 * dx;
    }
    assert!(
        last < 0.01 * rho * g * dx,
        "{last} Pa one support above the surface"
    );
}
