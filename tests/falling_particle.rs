//! Paper Fig. 2: a lone particle released 0.1 m above the floor (dx = 10 mm, 1 s).
//!
//! The paper reports that without C_cut the particle hovers at the kernel radius and with C_cut
//! it comes to rest half a spacing above the wall. Both are measured here in two configurations.
//!
//! Paper-literal scheme (`paper_literal_scheme_hovers_without_c_cut`): mirror pressures summed
//! over fluid and dummies (`mirror_includes_dummies`, Eq. 19-20 as printed), the exact inverse
//! of Eq. 3's moment matrix (`correction_eigenvalue_floor = 0`, `correction_min_eigenvalue =
//! 0`), first-order mirror weights (the default). Without C_cut the particle is stopped 1.79 dx
//! above the floor by t = 0.14 s and hovers there, sinking 0.02 dx/s: 1.787 dx at 0.5 s, 1.775
//! dx at 1 s. Only the three nearest dummies of the top layer (at -0.5 dx) are in its support,
//! 2.3 to 2.5 dx away, close to the kernel radius 2h = 2.6 dx; the smallest eigenvalue of its
//! moment matrix is 1.7e-4, and the exact inverse amplifies their plain pressure gradient
//! (about 95 Pa/m; the dummies, coupled through the mirror sums, hold up to 495 Pa) about a
//! hundred times, into a force equal to the weight (rho g = 9810 Pa/m). With C_cut the edge
//! velocity is cut off until contact, and it rests at 0.585 dx from 0.5 s on.
//! A stand-alone model of the lone particle gives the same heights (1.79 -> 1.78 dx, 0.58 dx).
//!
//! Default scheme (`c_cut_lets_the_particle_land_at_half_spacing`): mirror pressures from the
//! fluid only and the correction's moment matrix floored at 0.45 (at most 2.2 times
//! amplification). With C_cut the wall does not act on the particle until it is within about
//! one spacing of its rest position: braking starts at 0.55 dx and it rests at 0.35 dx after
//! 1 s (where the wall's pressure force at rest reaches its weight; the wall guard acts below
//! 0.4 dx). Without C_cut the edge points' Shepard average hands the particle's whole predicted
//! velocity to the wall as soon as the particle enters their support, so the wall starts braking
//! it before contact (1.25 dx above the floor), but it does not hover: it settles to 0.35 dx as
//! well. With fluid-only mirrors the dummies hold rho g d_dm (98, 294 and 490 Pa) whatever the
//! particle's height, and the bounded correction leaves a wall force of 0.20 of the weight at
//! 1 dx, 0.044 at 1.45 dx and 0.006 at 1.75 dx: too little to hold it up. Either departure alone
//! also ends the hover: dummies in the mirror sums with the floor at 0.45 leave it at 0.92 dx
//! after 1 s, still sinking; the exact inverse with fluid-only mirrors, 0.67 dx; and so does
//! keeping `correction_min_eigenvalue` at 0.2, which hands the hovering particle's matrix back
//! to the plain gradient (0.68 dx after 1 s). All without C_cut.

use mdbc_isph::geometry::presets;
use mdbc_isph::{Parameters, Solver, Vector};

struct Fall {
    /// Height of the particle's centre when its speed first fell 10 % below free fall.
    braking_height: f64,
    /// Height after 1 s.
    final_height: f64,
    /// Lowest and highest height over the last 0.5 s.
    late_range: (f64, f64),
}

/// The paper's scheme as printed: mirror sums over fluid and dummies, Eq. 3 inverted exactly.
fn paper_literal(c_cut: bool) -> Parameters {
    Parameters {
        mirror_includes_dummies: true,
        correction_eigenvalue_floor: 0.0,
        correction_min_eigenvalue: 0.0,
        ..defaults(c_cut)
    }
}

/// The solver's defaults at dx = 10 mm.
fn defaults(c_cut: bool) -> Parameters {
    Parameters {
        dx: 0.01,
        c_cut,
        ..Parameters::default()
    }
}

fn fall(params: Parameters) -> Fall {
    let y0 = 0.105;
    let mut geometry = presets::still_tank(0.2, 0.1, 0.3);
    geometry.fluid_regions.clear();
    geometry.explicit_fluid = vec![Vector::new(0.105, y0)];
    let tolerance = params.ppe_tolerance;
    let g = params.gravity.norm();
    let mut solver = Solver::new(params, &geometry).expect("valid geometry");
    let mut braking_height = f64::NAN;
    let mut late_range = (f64::INFINITY, f64::NEG_INFINITY);
    while solver.time() < 1.0 {
        let r = solver.step().expect("every step succeeds");
        assert!(
            r.ppe_residual <= tolerance,
            "PPE residual {} above tolerance",
            r.ppe_residual
        );
        let p = &solver.particles();
        let (y, vy) = (p.position[0].y, p.velocity[0].y);
        let free_fall = (2.0 * g * (y0 - y).max(0.0)).sqrt();
        if braking_height.is_nan() && free_fall > 0.5 && -vy < 0.9 * free_fall {
            braking_height = y;
        }
        if solver.time() >= 0.5 {
            late_range = (late_range.0.min(y), late_range.1.max(y));
        }
    }
    Fall {
        braking_height,
        final_height: solver.particles().position[0].y,
        late_range,
    }
}

#[test]
fn c_cut_lets_the_particle_land_at_half_spacing() {
    let with = fall(defaults(true));
    let without = fall(defaults(false));
    println!(
        "with C_cut: braking starts at y = {:.4} m, rests at y = {:.5} m",
        with.braking_height, with.final_height
    );
    println!(
        "without C_cut: braking starts at y = {:.4} m, y = {:.5} m after 1 s",
        without.braking_height, without.final_height
    );
    let dx = 0.01;
    // At rest the centre belongs half a spacing above the wall; a quarter spacing either way is
    // the resolution of the method.
    assert!(
        (with.final_height - 0.5 * dx).abs() < 0.25 * dx,
        "{}",
        with.final_height
    );
    // With C_cut the wall acts only at contact: C_cut is about 1e-5 a spacing above the rest
    // position and reaches 1 there, so braking starts within a quarter spacing of dx/2.
    assert!(with.braking_height < 0.75 * dx, "{}", with.braking_height);
    // Without it the wall brakes the particle before contact, more than a spacing above the
    // wall.
    assert!(without.braking_height > dx, "{}", without.braking_height);
}

#[test]
fn paper_literal_scheme_hovers_without_c_cut() {
    let dx = 0.01;
    let with = fall(paper_literal(true));
    let without = fall(paper_literal(false));
    for (name, f) in [("with", &with), ("without", &without)] {
        println!(
            "paper-literal, {name} C_cut: braking starts at {:.3} dx, {:.3} to {:.3} dx over the \
             last 0.5 s, {:.3} dx after 1 s",
            f.braking_height / dx,
            f.late_range.0 / dx,
            f.late_range.1 / dx,
            f.final_height / dx
        );
    }
    // Without C_cut it hovers at 1.775 to 1.787 dx over the last 0.5 s (0.02 dx/s of drift).
    // 1.5 dx is a quarter spacing below that, so the bound allows for the drift and small
    // changes of the scheme, and lies above 1.25 dx, where the default scheme without C_cut only
    // starts braking on its way down to 0.35 dx: a particle that lands fails it.
    assert!(
        without.late_range.0 > 1.5 * dx,
        "the particle came down to {} dx without C_cut",
        without.late_range.0 / dx
    );
    // With C_cut it rests at 0.585 dx: within the quarter spacing of dx/2 of the default test
    // (the resolution of the method), for the whole last half second.
    assert!(
        (with.late_range.0 - 0.5 * dx).abs() < 0.25 * dx
            && (with.late_range.1 - 0.5 * dx).abs() < 0.25 * dx,
        "with C_cut it ranged over {:?} dx in the last 0.5 s",
        (with.late_range.0 / dx, with.late_range.1 / dx)
    );
}
