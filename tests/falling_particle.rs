//! Paper Fig. 2: a lone particle released 0.1 m above the floor.
//!
//! With C_cut the wall does not act on it until it is within about one spacing of its rest
//! position, and it comes to rest near dx/2 above the wall. Without C_cut the edge points' Shepard
//! average hands the particle's whole velocity to the wall as soon as the particle enters their
//! support, so the wall starts braking it before contact (measured: 1.25 dx above the floor, against
//! 0.55 dx with C_cut). The paper reports that the particle then hovers at the kernel radius; here
//! the plain kernel gradient that a lone particle falls back to is too weak that far out to hold
//! it, so it brakes early and then settles, and the test asserts the early braking, not hovering.

use mdbc_isph::geometry::presets;
use mdbc_isph::{Parameters, Solver, Vector};

struct Fall {
    /// Height of the particle's centre when its speed first fell 10 % below free fall.
    braking_height: f64,
    /// Height after 1 s.
    final_height: f64,
}

fn fall(c_cut: bool) -> Fall {
    let dx = 0.01;
    let y0 = 0.105;
    let mut geometry = presets::still_tank(0.2, 0.1, 0.3);
    geometry.fluid_regions.clear();
    geometry.explicit_fluid = vec![Vector::new(0.105, y0)];
    let params = Parameters {
        dx,
        c_cut,
        ..Parameters::default()
    };
    let tolerance = params.ppe_tolerance;
    let g = params.gravity.norm();
    let mut solver = Solver::new(params, &geometry).expect("valid geometry");
    let mut braking_height = f64::NAN;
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
    }
    Fall {
        braking_height,
        final_height: solver.particles().position[0].y,
    }
}

#[test]
fn c_cut_lets_the_particle_land_at_half_spacing() {
    let with = fall(true);
    let without = fall(false);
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
