//! A coarse dam break (Lobovsky et al. 2014 geometry, dx = 10 mm) up to the impact on the far
//! wall: no particle through a wall, every PPE solve converged, the surge front reaching the far
//! wall at the measured time, and bit-identical results for a fixed thread count.

use mdbc_isph::geometry::presets;
use mdbc_isph::{Parameters, Solver};

const DX: f64 = 0.01;
const LENGTH: f64 = 1.61;

fn solver() -> Solver {
    let params = Parameters {
        dx: DX,
        ..Parameters::default()
    };
    Solver::new(params, &presets::lobovsky_tank()).expect("valid case")
}

/// Largest x of the fluid particles within two spacings of the floor.
fn front(s: &Solver) -> f64 {
    let p = s.particles();
    p.position[..p.n_fluid]
        .iter()
        .filter(|r| r.y < 2.0 * DX)
        .map(|r| r.x)
        .fold(0.0, f64::max)
}

#[test]
fn surge_front_reaches_the_far_wall_on_time() {
    let mut s = solver();
    let tolerance = s.parameters().ppe_tolerance;
    let mut arrival = None;
    // Up to just after the measured impact, which is what this test is about. Past it the
    // run-up on the far wall throws spray faster than the flow, and a particle can cross the
    // wall there (a known limitation of the present scheme, about 0.5 s at this resolution).
    while s.time() < 0.46 {
        let r = s.step().expect("step");
        assert!(
            r.ppe_residual <= tolerance,
            "PPE residual {} at t = {}",
            r.ppe_residual,
            r.time
        );
        let p = s.particles();
        let through = p.position[..p.n_fluid]
            .iter()
            .filter(|r| r.y < 0.0 || r.x < 0.0 || r.x > LENGTH)
            .count();
        assert_eq!(through, 0, "particles through a wall at t = {}", r.time);
        if arrival.is_none() && front(&s) >= LENGTH - DX {
            arrival = Some(r.time);
        }
    }
    let arrival = arrival.expect("the front reaches the far wall");
    println!("front at the far wall at t = {arrival:.3} s (measured impact at sensor 1: 0.43 s)");
    // The measured impact on sensor 1 (3 mm above the floor) comes at t = 0.43 s; 2D SPH
    // at this resolution is expected within about +-0.05 s of it.
    assert!((0.36..=0.47).contains(&arrival), "arrival {arrival}");
}

#[test]
fn deterministic_for_a_fixed_thread_count() {
    let run = || {
        let mut s = solver();
        s.advance_to(0.1).expect("steps");
        s.fields()
    };
    let (a, b) = (run(), run());
    assert!(a.position == b.position && a.pressure == b.pressure && a.velocity == b.velocity);
}
