//! Results do not depend on the thread count: every parallel loop writes one result per particle
//! or row, and every reduction (the PPE solver's dot products, the time step's maxima) runs over
//! fixed blocks in a fixed order, so 1, 2 and 3 threads give bit-identical fields. The case is the
//! Lobovsky dam break at dx = 4 mm (11,250 fluid particles, a PPE of more than 10,000 unknowns),
//! large enough that the solver's vector kernels and matrix products take their parallel paths (from
//! 8,192 entries and 4,096 rows).

use mdbc_isph::geometry::presets;
use mdbc_isph::solver::Fields;
use mdbc_isph::{Parameters, Solver};

fn run(threads: usize) -> (Fields, Vec<usize>) {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    pool.install(|| {
        let params = Parameters {
            dx: 0.004,
            ..Parameters::default()
        };
        let mut s = Solver::new(params, &presets::lobovsky_tank()).unwrap();
        // 30 steps: past a reordering of the particles (every 25 steps).
        let iterations = (0..30)
            .map(|_| {
                let r = s.step().unwrap();
                assert!(r.ppe_unknowns > 10_000);
                r.ppe_iterations
            })
            .collect();
        (s.fields(), iterations)
    })
}

#[test]
fn one_two_and_three_threads_give_bit_identical_fields() {
    let (one, its_one) = run(1);
    for threads in [2, 3] {
        let (other, its) = run(threads);
        assert_eq!(its, its_one, "PPE iterations with {threads} threads");
        for (name, a, b) in [
            ("position", &one.position, &other.position),
            ("velocity", &one.velocity, &other.velocity),
        ] {
            for (i, (u, v)) in a.iter().zip(b.iter()).enumerate() {
                assert!(
                    u.x.to_bits() == v.x.to_bits() && u.y.to_bits() == v.y.to_bits(),
                    "{name} of particle {i} with {threads} threads: {u:?} against {v:?}"
                );
            }
        }
        for (i, (u, v)) in one.pressure.iter().zip(other.pressure.iter()).enumerate() {
            assert_eq!(u.to_bits(), v.to_bits(), "pressure of particle {i}");
        }
        assert_eq!(one.free_surface, other.free_surface);
    }
}
