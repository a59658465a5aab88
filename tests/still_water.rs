//! Paper Fig. 3: water 0.5 m deep at rest in a tank 1 m wide must stay at rest.
//!
//! 5 s at dx = 0.02 m (1,250 fluid particles, 25 over the depth) in the suite, and at dx = 0.01 m
//! (5,000 fluid particles) in an ignored test of the same checks (`cargo test --release --test
//! still_water -- --ignored`; about 6 minutes on one core). Checked every step: largest speed
//! below 1 % of sqrt(g H), every PPE solve converged, no particle through a wall; at the end:
//! floor pressure within 1 % of the hydrostatic value, free surface flat within dx / 2. The same
//! tank with C_van switched off must do visibly worse, which shows the mechanism matters.

use mdbc_isph::geometry::presets;
use mdbc_isph::{Parameters, Solver, Vector};

const DEPTH: f64 = 0.5;
const WIDTH: f64 = 1.0;
/// The suite's resolution.
const DX: f64 = 0.02;

struct Run {
    max_speed: f64,
    floor_pressure: f64,
    surface_min: f64,
    surface_max: f64,
    crossed: usize,
}

fn run(dx: f64, c_van: bool, t_end: f64) -> Run {
    let params = Parameters {
        dx,
        c_van,
        ..Parameters::default()
    };
    let tolerance = params.ppe_tolerance;
    let mut solver =
        Solver::new(params, &presets::still_tank(WIDTH, DEPTH, 0.7)).expect("valid case");
    let mut max_speed: f64 = 0.0;
    let mut crossed = 0;
    while solver.time() < t_end {
        let r = match solver.step() {
            Ok(r) => r,
            Err(e) => {
                println!(
                    "c_van {c_van}: step failed at t = {:.3}: {e}",
                    solver.time()
                );
                max_speed = f64::INFINITY;
                break;
            }
        };
        assert!(
            r.ppe_residual <= tolerance,
            "PPE residual {} at t = {}",
            r.ppe_residual,
            r.time
        );
        max_speed = max_speed.max(r.max_speed);
        let p = solver.particles();
        // Through a wall: a fluid centre beyond the floor or a side wall.
        crossed = crossed.max(
            p.position[..p.n_fluid]
                .iter()
                .filter(|r| r.y < 0.0 || r.x < 0.0 || r.x > WIDTH)
                .count(),
        );
    }
    let floor_pressure = solver
        .pressure_at(Vector::new(0.5 * WIDTH, 0.0))
        .unwrap_or(f64::NAN);
    let gauges: Vec<f64> = (1..10)
        .map(|k| solver.surface_elevation(0.1 * k as f64).unwrap_or(f64::NAN))
        .collect();
    Run {
        max_speed,
        floor_pressure,
        surface_min: gauges.iter().copied().fold(f64::INFINITY, f64::min),
        surface_max: gauges.iter().copied().fold(f64::NEG_INFINITY, f64::max),
        crossed,
    }
}

/// The checks of a run with C_van at resolution `dx`.
fn assert_still(r: &Run, dx: f64, label: &str) {
    let g = 9.81;
    let rho_g_h = 1000.0 * g * DEPTH;
    // The probe is a Shepard average over the particles within one support of the floor's
    // centre, fluid and dummies; at rest it reads the hydrostatic pressure half a spacing under
    // the surface, rho g (H - dx / 2) (measured: 0.9800 rho g H at dx = 0.02 and 0.9900 at
    // 0.01, both within 1e-4 of it). The bound, 1 % of that, is half the offset at dx = 0.02,
    // so a probe that lost the dummies' share, or a drifting column, fails it.
    let hydrostatic = 1000.0 * g * (DEPTH - 0.5 * dx);
    println!(
        "{label}: max speed {:.2e} m/s ({:.4} % of sqrt(gH)), floor pressure {:.4} rho g H \
         ({:+.4} % of rho g (H - dx/2)), surface {:.5}..{:.5} m, crossed {}",
        r.max_speed,
        100.0 * r.max_speed / (g * DEPTH).sqrt(),
        r.floor_pressure / rho_g_h,
        100.0 * (r.floor_pressure / hydrostatic - 1.0),
        r.surface_min,
        r.surface_max,
        r.crossed
    );
    assert!(
        r.max_speed < 0.01 * (g * DEPTH).sqrt(),
        "{label}: max speed {}",
        r.max_speed
    );
    assert!(
        (r.floor_pressure / hydrostatic - 1.0).abs() < 0.01,
        "{label}: floor {}",
        r.floor_pressure
    );
    assert!(
        r.surface_max - r.surface_min < 0.5 * dx,
        "{label}: surface {}..{}",
        r.surface_min,
        r.surface_max
    );
    assert_eq!(r.crossed, 0, "{label}");
}

#[test]
fn still_water_stays_still_for_five_seconds() {
    // Measured: max speed 7.2e-4 m/s (0.03 % of sqrt(g H)), floor within 3e-5 of hydrostatic.
    assert_still(&run(DX, true, 5.0), DX, "dx = 0.02, 5 s");
}

#[test]
#[ignore = "about 6 minutes on one core: the suite runs the same checks at dx = 0.02"]
fn still_water_stays_still_for_five_seconds_at_one_centimetre() {
    // Measured: max speed 3.6e-4 m/s (0.016 % of sqrt(g H)), floor within 1e-5 of hydrostatic.
    assert_still(&run(0.01, true, 5.0), 0.01, "dx = 0.01, 5 s");
}

#[test]
fn still_water_without_c_van_is_worse() {
    let g = 9.81;
    let with = run(DX, true, 0.5);
    let without = run(DX, false, 0.5);
    println!(
        "dx = 0.02, 0.5 s: max speed with C_van {:.2e} m/s, without {:.2e} m/s; surface spread with {:.2e} m, without {:.2e} m",
        with.max_speed,
        without.max_speed,
        with.surface_max - with.surface_min,
        without.surface_max - without.surface_min
    );
    // Visibly worse: an order of magnitude faster spurious motion (measured: 7.2e-4 against
    // 8.8e-2 m/s, 120 times; at dx = 0.01 over 1.5 s 3.6e-4 against 0.72 m/s).
    assert!(
        without.max_speed > 10.0 * with.max_speed.max(1e-6),
        "{} vs {}",
        without.max_speed,
        with.max_speed
    );
    assert!(with.max_speed < 0.01 * (g * DEPTH).sqrt());
}

/// `Parameters::free_surface_depth = 0.5`: the surface particles hold the hydrostatic pressure
/// of the half spacing above their centres, and still water's pressure is `rho g (H - y)`,
/// the surface at the water's height H; with 0 (Eq. 22-23) every pressure is `rho g dx / 2`
/// short of it. The value adds itself to the whole solution, so the particles move as without
/// it.
#[test]
fn a_surface_at_half_a_spacing_makes_still_water_hydrostatic_to_its_surface() {
    let (dx, depth) = (DX, 0.3);
    let run = |free_surface_depth: f64| {
        let params = Parameters {
            dx,
            free_surface_depth,
            ..Parameters::default()
        };
        let mut s = Solver::new(params, &presets::still_tank(0.6, depth, 0.5)).expect("valid case");
        s.advance_to(0.1).expect("steps");
        let p = s.particles();
        let nf = p.n_fluid;
        (p.position[..nf].to_vec(), p.pressure[..nf].to_vec())
    };
    let (rho, g) = (1000.0, 9.81);
    let offset = 0.5 * rho * g * dx; // 98.1 Pa
    let worst = |pos: &[Vector], p: &[f64], surface: f64| {
        pos.iter()
            .zip(p)
            .map(|(r, p)| (p - rho * g * (surface - r.y)).abs())
            .fold(0.0, f64::max)
    };
    let (pos0, p0) = run(0.0);
    let (pos1, p1) = run(0.5);
    // Measured at this spacing, 0.1 s from rest: 7.3 Pa (0.25 % of rho g H) against
    // rho g (H - y) with the surface at half a spacing, and the same without the offset against
    // the surface at the particles' centres, H - dx / 2 (the start's pressure waves). The bound,
    // 1 % of rho g H plus a tenth of the offset (39 Pa), fails a surface held at zero, off by
    // the whole offset (98 Pa, 3.3 % of rho g H).
    let bound = 0.01 * rho * g * depth + 0.1 * offset;
    let at_surface = worst(&pos1, &p1, depth);
    let at_centres = worst(&pos0, &p0, depth - 0.5 * dx);
    println!("largest error: {at_surface:.1} Pa (0.5), {at_centres:.1} Pa (0, against H - dx/2)");
    assert!(at_surface < bound, "{at_surface} Pa against rho g (H - y)");
    assert!(
        at_centres < bound,
        "{at_centres} Pa against rho g (H - dx/2 - y)"
    );
    assert!(
        worst(&pos0, &p0, depth) > 0.9 * offset,
        "without the offset the pressure should miss rho g (H - y) by about {offset} Pa"
    );
    // The particles move as without the offset. The runs differ only where a cavitation pass
    // pins a particle at zero, which the offset spares near the surface (measured: 9e-8 m, 5e-6
    // dx); the bound, 1e-4 dx (2 micrometres), is a millionth of what an unbalanced 98 Pa over a
    // spacing would move a particle in 0.1 s (about 2.5 cm).
    let moved = pos0
        .iter()
        .zip(&pos1)
        .map(|(a, b)| (a - b).norm())
        .fold(0.0, f64::max);
    assert!(moved < 1e-4 * dx, "positions differ by {moved} m");
}
