//! Stages of the time step, each checked alone against a hand-computed or analytic value.

use mdbc_isph::geometry::{generate, presets, GeometryOptions};
use mdbc_isph::kernel::{Kernel, WendlandC2};
use mdbc_isph::neighbours::{CellGrid, Pairs};
use mdbc_isph::operators;
use mdbc_isph::{Parameters, Solver, Vector};

const DX: f64 = 0.01;

/// Fluid and dummy positions of a still tank 0.3 m wide with 0.2 m of water, and the number
/// of fluid particles; [`tank_pairs`] gives their neighbour lists.
fn tank() -> (Vec<Vector>, usize, WendlandC2) {
    let g = generate(
        &presets::still_tank(0.3, 0.2, 0.3),
        DX,
        &GeometryOptions::default(),
    )
    .expect("valid");
    let nf = g.fluid.len();
    let mut pos = g.fluid.clone();
    pos.extend(g.dummies.iter().map(|d| d.position));
    (pos, nf, WendlandC2::new(1.3 * DX))
}

/// The fluid particles' neighbour lists over both kinds of the positions of [`tank`].
fn tank_pairs<'a>(pos: &'a [Vector], nf: usize, k: &WendlandC2) -> Pairs<'a> {
    let grid = CellGrid::build(pos, k.support());
    Pairs::build(&pos[..nf], pos, &grid, k, |i, j| i != j)
}

#[test]
fn corrected_gradient_reproduces_a_linear_field() {
    let (pos, nf, k) = tank();
    let pairs = tank_pairs(&pos, nf, &k);
    let v = DX * DX;
    let operators::Corrections {
        matrices: l,
        fallbacks,
        ..
    } = operators::correction_matrices(&pairs, v, 0.2, operators::CORRECTION_EIGENVALUE_FLOOR);
    let f: Vec<f64> = pos.iter().map(|r| 3.0 + 2.0 * r.x - 5.0 * r.y).collect();
    let mut checked = 0;
    let mut near_wall = 0;
    let mut worst: f64 = 0.0;
    for i in 0..nf {
        // The free surface (top row) is cut by air, not dummies; the correction still holds there
        // unless it fell back to the identity, which this test counts separately.
        if l[i] == mdbc_isph::math::Matrix::identity() {
            continue;
        }
        let g = operators::gradient_scalar(&pairs, i, &l[i], v, &f, f[i]);
        worst = worst.max((g - Vector::new(2.0, -5.0)).norm());
        checked += 1;
        if pos[i].y < 0.03 || pos[i].x < 0.03 || pos[i].x > 0.27 {
            near_wall += 1;
        }
    }
    println!("{checked} particles checked ({near_wall} within 3 dx of a wall), {fallbacks} fallbacks, worst error {worst:.2e}");
    assert!(checked > nf - 40 && near_wall > 100);
    // Exact for linear fields: only round-off of sums of ~20 terms of size |grad| remains.
    assert!(worst < 1e-9 * 5.0, "worst {worst}");
}

#[test]
fn morris_laplacian_of_a_quadratic_field() {
    let (pos, nf, k) = tank();
    let pairs = tank_pairs(&pos, nf, &k);
    let v = DX * DX;
    let eta2 = (0.1 * k.h()).powi(2);
    let f: Vec<f64> = pos.iter().map(|r| r.x * r.x + r.y * r.y).collect();
    let mut worst: f64 = 0.0;
    let mut n = 0;
    for i in 0..nf {
        let r = pos[i];
        // Full supports only: the Morris operator is not consistent where the support is cut.
        if r.y > 0.2 - 3.0 * DX {
            continue;
        }
        let lap = operators::laplacian_scalar(&pairs, i, v, eta2, &f, f[i]);
        worst = worst.max((lap - 4.0).abs() / 4.0);
        n += 1;
    }
    // Second method: the same operator summed by hand over an infinite square lattice of
    // spacing dx around a particle. It gives 4 * 0.9627: the lattice sum of the kernel's second
    // moment at h = 1.3 dx falls 2.6 % short of the integral, and eta = 0.1 h removes 1.1 % more.
    let h = k.h();
    let mut lattice = 0.0;
    for a in -4i32..=4 {
        for b in -4i32..=4 {
            let r = DX * ((a * a + b * b) as f64).sqrt();
            if r > 0.0 {
                lattice += -2.0 * v * r * r * r * k.dw_dr(r) / (r * r + eta2);
            }
        }
    }
    let expected = lattice;
    println!(
        "{n} particles, worst relative error {worst:.4}; lattice prediction {:.4}",
        1.0 - expected / 4.0
    );
    assert!(
        (expected / 4.0 - 0.9627).abs() < 1e-3,
        "lattice sum {expected}, h = {h}"
    );
    // Particles of the tank sit on that lattice (dummies included), so the operator must match
    // the lattice prediction to round-off.
    for i in 0..nf {
        if pos[i].y > 0.2 - 3.0 * DX {
            continue;
        }
        let lap = operators::laplacian_scalar(&pairs, i, v, eta2, &f, f[i]);
        assert!(
            (lap - expected).abs() < 1e-9 * expected,
            "particle {i}: {lap} vs {expected}"
        );
    }
    assert!(worst < 0.04, "worst {worst}");
}

#[test]
fn dummy_rows_give_the_hydrostatic_jump() {
    let params = Parameters {
        dx: DX,
        ..Parameters::default()
    };
    let rho_g = params.rho * params.gravity.norm();
    let mut solver = Solver::new(params, &presets::still_tank(0.5, 0.25, 0.4)).expect("valid");
    for _ in 0..10 {
        solver.step().expect("step");
    }
    let p = solver.particles();
    let b = solver.boundary();
    // The free-surface particles hold p = 0 at their centres, dx/2 below the nominal level.
    let surface = 0.25 - 0.5 * DX;
    let mut worst: f64 = 0.0;
    let mut n = 0;
    for k in 0..b.len() {
        let rd = p.position[p.n_fluid + k];
        // Floor dummies away from the side walls.
        if !(b.active[k] && b.normal[k].y > 0.999 && rd.x > 0.05 && rd.x < 0.45) {
            continue;
        }
        let expected = rho_g * (surface - rd.y);
        worst = worst.max((p.pressure[p.n_fluid + k] - expected).abs() / expected);
        n += 1;
    }
    println!(
        "{n} floor dummies, worst deviation from rho g (eta - y_d): {:.3} %",
        100.0 * worst
    );
    assert!(n >= 3 * 40);
    // Mirror extrapolation with first-order weights is exact for a linear pressure; what remains
    // is the fluid's own departure from hydrostatic after ten steps from rest: 1 %.
    assert!(worst < 0.01, "worst {worst}");
}

#[test]
fn free_surface_of_a_still_tank_is_its_top_row() {
    let solver = Solver::new(
        Parameters {
            dx: DX,
            ..Parameters::default()
        },
        &presets::still_tank(1.0, 0.5, 0.7),
    )
    .expect("valid");
    let p = solver.particles();
    let top = 0.5 - 0.5 * DX;
    let mut flagged_top = 0;
    for i in 0..p.n_fluid {
        let on_top = (p.position[i].y - top).abs() < 1e-9;
        assert_eq!(p.free_surface[i], on_top, "particle at {:?}", p.position[i]);
        flagged_top += on_top as usize;
    }
    // 1 m wide at dx = 0.01 m: a top row of 100 particles, and nothing else.
    assert_eq!(flagged_top, 100);
}

#[test]
fn dummy_velocities_follow_the_wall_condition() {
    use mdbc_isph::geometry::{WallCondition, WallMotion};
    use mdbc_isph::mdbc::Boundary;
    let mut geometry = presets::still_tank(0.3, 0.2, 0.3);
    let generated = generate(&geometry, DX, &GeometryOptions::default()).expect("valid");
    for (condition, motion) in [
        (WallCondition::NoSlip, WallMotion::Fixed),
        (WallCondition::FreeSlip, WallMotion::Fixed),
        (WallCondition::NoSlip, WallMotion::Prescribed),
        (WallCondition::FreeSlip, WallMotion::Prescribed),
    ] {
        geometry.walls[0].condition = condition;
        geometry.walls[0].motion = motion;
        let mut b = Boundary::new(&generated, &geometry.walls, Vector::new(0.0, 1.0));
        let vw = if motion == WallMotion::Prescribed {
            Vector::new(0.3, -0.1)
        } else {
            Vector::zeros()
        };
        b.walls[0].velocity = vw;
        let vm: Vec<Vector> = (0..b.len())
            .map(|k| Vector::new(1.0 + k as f64 * 1e-3, 0.5))
            .collect();
        let vd = b.dummy_velocities(&vm);
        for k in 0..b.len() {
            let n = b.normal[k];
            let t = Vector::new(-n.y, n.x);
            let (rel_m, rel_d) = (vm[k] - vw, vd[k] - vw);
            match condition {
                // Eq. 10 relative to the wall: v_d - v_w = -(v_m - v_w).
                WallCondition::NoSlip => assert!((rel_d + rel_m).norm() < 1e-12),
                // Eq. 11: tangential kept, normal reflected.
                WallCondition::FreeSlip => {
                    assert!((rel_d.dot(&t) - rel_m.dot(&t)).abs() < 1e-12);
                    assert!((rel_d.dot(&n) + rel_m.dot(&n)).abs() < 1e-12);
                }
            }
        }
    }
}

#[test]
fn a_failed_step_leaves_the_state_as_it_was() {
    let params = Parameters {
        dx: 0.02,
        ppe_max_iterations: 1,
        ..Parameters::default()
    };
    let mut solver = Solver::new(params, &presets::lobovsky_tank()).expect("valid");
    let before = solver.fields();
    let err = solver
        .step()
        .expect_err("one Krylov iteration cannot reach 1e-8");
    println!("{err}");
    assert!(matches!(err, mdbc_isph::StepError::Ppe { .. }));
    assert_eq!(solver.fields(), before);
    assert_eq!(solver.time(), 0.0);
    assert_eq!(solver.steps(), 0);
    assert!(matches!(
        solver.step_with(f64::NAN),
        Err(mdbc_isph::StepError::InvalidTimeStep(_))
    ));
}

/// A step that fails after its PPE solve (a time step so long that the fluid leaves the tank),
/// on a step that reorders the fluid by cell and from a state no longer in cell order, with the
/// k-epsilon model on, leaves every field as it was, bit for bit; the steps after it are those
/// of a run that never tried it.
#[test]
fn a_step_failing_after_its_solve_on_a_reordering_step_changes_nothing() {
    let params = Parameters {
        dx: 0.02,
        turbulence: mdbc_isph::params::Turbulence::KEpsilon,
        remove_escaped_fluid: false,
        ..Parameters::default()
    };
    let interval = params.reorder_interval;
    assert!(interval > 1);
    let mut tried = Solver::new(params.clone(), &presets::lobovsky_tank()).expect("valid");
    let mut straight = Solver::new(params, &presets::lobovsky_tank()).expect("valid");
    for _ in 0..interval {
        tried.step().expect("step");
        straight.step().expect("step");
    }
    let ids = |s: &Solver| s.particles().id.clone();
    let (before, turbulence, order) = (tried.fields(), tried.turbulence_fields(), ids(&tried));
    let err = tried
        .step_with(5.0)
        .expect_err("5 s throws the fluid out of the tank");
    assert!(
        matches!(
            err,
            mdbc_isph::StepError::LeftDomain { .. } | mdbc_isph::StepError::NonFinite { .. }
        ),
        "a failure after the solve, not {err}"
    );
    assert_eq!(tried.fields(), before);
    assert_eq!(tried.turbulence_fields(), turbulence);
    assert_eq!(ids(&tried), order, "the reordering is undone");
    assert_eq!(tried.steps(), interval as u64);
    for _ in 0..2 {
        tried.step().expect("step");
        straight.step().expect("step");
    }
    assert_ne!(
        ids(&straight),
        order,
        "the step after the state reorders the fluid"
    );
    assert_eq!(tried.fields(), straight.fields());
    assert_eq!(tried.turbulence_fields(), straight.turbulence_fields());
    assert_eq!(tried.time(), straight.time());
}

#[test]
fn parameters_are_validated() {
    let bad = [
        Parameters {
            dx: 0.0,
            ..Parameters::default()
        },
        Parameters {
            dx: f64::NAN,
            ..Parameters::default()
        },
        Parameters {
            shift_coefficient: 0.7,
            ..Parameters::default()
        },
        Parameters {
            ppe_tolerance: 2.0,
            ..Parameters::default()
        },
    ];
    let names = ["dx", "dx", "shift_coefficient", "ppe_tolerance"];
    for (p, name) in bad.iter().zip(names) {
        let e = p.validate().expect_err("invalid");
        assert_eq!(e.name, name);
        assert!(Solver::new(p.clone(), &presets::still_tank(0.2, 0.1, 0.2)).is_err());
    }
    assert!(Parameters::default().validate().is_ok());
}

/// `divergence_relaxation` scales only the divergence the velocity carries in: a compactly
/// supported divergent velocity added to a still tank changes the next pressure by exactly
/// `alpha` times the change it makes with the full projection (`alpha = 1`), since the PPE is
/// linear in its source and the perturbation reaches neither the walls' edge velocities nor the
/// free surface.
#[test]
fn divergence_relaxation_scales_the_carried_divergence() {
    // One step from the same state: undisturbed, and with the bump, for alpha 1 and 0.5.
    let pressure_change = |alpha: f64| -> (Vec<f64>, f64) {
        let run = |bump: bool| -> Vec<f64> {
            let params = Parameters {
                dx: DX,
                divergence_relaxation: alpha,
                ..Parameters::default()
            };
            let mut solver =
                Solver::new(params, &presets::still_tank(0.5, 0.25, 0.4)).expect("valid");
            let mut state = solver.checkpoint_state();
            if bump {
                let p = &mut state.particles;
                for i in 0..p.n_fluid {
                    // A radial source v = (2e-3 / R) d (1 - |d|^2 / R^2)^2, R = 6 dx (at most
                    // 0.6 mm/s), centred 12 dx above the floor, 13 dx below the surface and
                    // 25 dx from the side walls: its divergence is nonzero only within R.
                    let d = p.position[i] - Vector::new(0.25, 0.12);
                    let r = d.norm() / (6.0 * DX);
                    if r < 1.0 {
                        let s = (1.0 - r * r).powi(2);
                        p.velocity[i] += d * (2e-3 / (6.0 * DX)) * s;
                    }
                }
            }
            solver.restore_state(state).expect("same tank");
            solver.step_with(2e-4).expect("step");
            let p = solver.particles();
            p.pressure[..p.n_fluid].to_vec()
        };
        let (still, bumped) = (run(false), run(true));
        let change: Vec<f64> = bumped.iter().zip(&still).map(|(b, s)| b - s).collect();
        let size = change.iter().map(|c| c * c).sum::<f64>().sqrt();
        (change, size)
    };
    let (full, full_size) = pressure_change(1.0);
    let (half, half_size) = pressure_change(0.5);
    println!("pressure change: {full_size:.3} Pa (alpha 1), {half_size:.3} Pa (alpha 0.5)");
    // The bump's pressure is rho div v / dt over its area, some hundred pascals; far above the
    // solver's tolerance (1e-8 of the right-hand side).
    assert!(
        full_size > 100.0,
        "the bump moved the pressure by {full_size} Pa"
    );
    // Linear in the source: the same field at half the size. What else the bump touches (its
    // viscous term, nu dt / dx^2 = 2e-6 of it, and the 1e-8 solves) is far below 1e-4.
    let worst = full
        .iter()
        .zip(&half)
        .map(|(f, h)| (h - 0.5 * f).abs())
        .fold(0.0, f64::max);
    assert!(
        worst < 1e-4 * full_size,
        "alpha 0.5 changed the pressure by up to {worst} Pa more than half of alpha 1's"
    );
}

/// Marrone's interior gate of the free-surface detection. The smallest eigenvalue of the moment
/// matrix is about 1 in a full support (0.974 on this lattice) and about 1/2 in the top row, whose support is empty above. The gate (0.75) sits
/// between: the still tank's flags are the top row with or without it, and a particle under a
/// gap of four particles in the bottom layer (smallest eigenvalue about 0.68: its support is cut
/// that much) is left to the scan. The gate only ever unflags: with it, no particle is flagged
/// that the scan alone does not flag. In a jittered lattice the scan alone flags particles deep
/// in the bulk, and the gate unflags them.
#[test]
fn interior_gate_sits_between_the_bulk_and_the_surface() {
    use mdbc_isph::free_surface;
    let g = generate(
        &presets::still_tank(0.3, 0.2, 0.3),
        DX,
        &GeometryOptions::default(),
    )
    .expect("valid");
    let near =
        |r: &Vector, x: f64, y: f64| (r.x - x).abs() < 0.25 * DX && (r.y - y).abs() < 0.25 * DX;
    let (x0, y0) = (0.155, 0.5 * DX);
    // The smallest eigenvalues and the flags without and with the gate, for these fluid
    // particles in the tank.
    let detect = |fluid: Vec<Vector>| {
        let nf = fluid.len();
        let mut pos = fluid;
        pos.extend(g.dummies.iter().map(|d| d.position));
        let k = WendlandC2::new(1.3 * DX);
        let grid = CellGrid::build(&pos, k.support());
        let pairs = Pairs::build(&pos[..nf], &pos, &grid, &k, |i, j| i != j);
        let v = DX * DX;
        let div_r = operators::position_divergence(&pairs, v);
        let lambda = operators::correction_matrices(&pairs, v, 0.2, 0.45).smallest_eigenvalue;
        let scan = free_surface::detect(&pairs, &div_r, 1.5, 0.0, &lambda, k.h(), nf);
        let gated = free_surface::detect(&pairs, &div_r, 1.5, 0.75, &lambda, k.h(), nf);
        (pos, nf, lambda, scan, gated)
    };
    let flags = |gap: &[(f64, f64)]| {
        let fluid: Vec<Vector> = g
            .fluid
            .iter()
            .copied()
            .filter(|r| !gap.iter().any(|(a, b)| near(r, x0 + a * DX, y0 + b * DX)))
            .collect();
        assert_eq!(fluid.len(), g.fluid.len() - gap.len());
        detect(fluid)
    };

    let (pos, nf, lambda, scan, gated) = flags(&[]);
    let mut interior: f64 = 0.0;
    let mut top: (f64, f64) = (1.0, 0.0);
    for i in 0..nf {
        let (x, y) = (pos[i].x, pos[i].y);
        if x > 0.05 && x < 0.25 && y > 0.05 && y < 0.15 {
            interior = interior.max((lambda[i] - 1.0).abs());
        }
        if x > 0.05 && x < 0.25 && y > 0.2 - DX {
            top = (top.0.min(lambda[i]), top.1.max(lambda[i]));
        }
        assert_eq!(scan[i], gated[i], "still tank, particle at {:?}", pos[i]);
    }
    println!("smallest eigenvalue: interior within {interior:.2e} of 1, top row {top:.3?}");
    // On a lattice the moment matrix is the identity up to the quadrature error of the
    // kernel's first moment at h = 1.3 dx (2.6 % here), far above the gate; the top row's half
    // support gives about 1/2, far below it.
    assert!(interior < 0.05, "interior {interior}");
    assert!(top.0 > 0.4 && top.1 < 0.6, "top row {top:?}");

    let gap = [(0.0, 1.0), (0.0, 2.0), (-1.0, 2.0), (1.0, 2.0)];
    let (pos, nf, lambda, scan, gated) = flags(&gap);
    let target = (0..nf)
        .find(|&i| near(&pos[i], x0, y0))
        .expect("the bottom particle");
    println!("under the gap: smallest eigenvalue {:.3}", lambda[target]);
    assert!(lambda[target] > 0.6 && lambda[target] < 0.75);
    assert!(
        (0..nf).all(|i| !gated[i] || scan[i]),
        "the gate flagged a particle"
    );

    // A disordered bulk: the lattice with every particle moved by up to +-0.2 or +-0.25 dx in
    // each direction (a fixed pseudo-random sequence; the waves' bulk reaches a mean
    // nearest-neighbour distance of 0.79 dx). The scan alone flags particles more than 3 dx
    // below the surface, each a p = 0 hole; with the gate none is flagged there, and the top
    // row (30 particles) stays flagged but for at most one, whose jitter filled its support.
    let columns = (0.3 / DX).round() as usize;
    for amplitude in [0.2, 0.25] {
        let mut seed: u64 = 12345;
        let mut jitter = || {
            seed = seed
                .wrapping_mul(6_364_136_223_846_793_005)
                .wrapping_add(1_442_695_040_888_963_407);
            2.0 * amplitude * DX * ((seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5)
        };
        let fluid: Vec<Vector> = g
            .fluid
            .iter()
            .map(|r| r + Vector::new(jitter(), jitter()))
            .collect();
        let (pos, nf, _, scan, gated) = detect(fluid);
        let deep = |i: usize| pos[i].y < 0.2 - 3.0 * DX;
        let count = |f: &[bool], d: bool| (0..nf).filter(|&i| deep(i) == d && f[i]).count();
        let (deep_scan, deep_gated) = (count(&scan, true), count(&gated, true));
        let top_gated = count(&gated, false);
        println!(
            "jitter {amplitude} dx: deep flags {deep_scan} (scan) / {deep_gated} (gate), \
             top flags {} / {top_gated}",
            count(&scan, false)
        );
        assert!(deep_scan > 0, "the scan flagged no deep particle");
        assert_eq!(deep_gated, 0, "the gate left deep particles flagged");
        assert!(
            top_gated + 1 >= columns,
            "{top_gated} top flags of {columns}"
        );
    }
}

/// The free surface kept to what is open to the air (`free_surface::connected_to_open_surface`).
/// The still tank (0.3 m x 0.2 m, dx = 10 mm) with every particle moved by up to +-0.25 dx in
/// each direction (the interior gate's test's disordered bulk), without the gate: the scan flags
/// particles more than 3 dx under the surface, each a p = 0 hole in the water. With a void cut
/// in it, the particles within 3.6 dx of (0.205, 0.105) (37 of the lattice: the points (i, j) dx
/// from the particle there with i^2 + j^2 <= 12), and a drop of one particle 5 dx above the
/// surface. None of the deep flags (more than 6 dx from the void's centre: the scan's flags
/// next to the rim's are linked to it) is linked to the air and none stays; of the top row's
/// flags and the void's rim, all stay, as does the drop.
#[test]
fn only_flags_linked_to_open_air_stay_on_the_free_surface() {
    use mdbc_isph::free_surface;
    let g = generate(
        &presets::still_tank(0.3, 0.2, 0.3),
        DX,
        &GeometryOptions::default(),
    )
    .expect("valid");
    let void = Vector::new(0.205, 0.105);
    let mut seed: u64 = 12345;
    let mut jitter = || {
        seed = seed
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        0.5 * DX * ((seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5)
    };
    let lattice: Vec<Vector> = g
        .fluid
        .iter()
        .copied()
        .filter(|r| (r - void).norm() > 3.6 * DX)
        .collect();
    assert_eq!(g.fluid.len() - lattice.len(), 37);
    let mut fluid: Vec<Vector> = lattice
        .iter()
        .map(|r| r + Vector::new(jitter(), jitter()))
        .collect();
    fluid.push(Vector::new(0.155, 0.2 + 5.0 * DX));
    let nf = fluid.len();
    let mut pos = fluid;
    pos.extend(g.dummies.iter().map(|d| d.position));
    let k = WendlandC2::new(1.3 * DX);
    let grid = CellGrid::build(&pos, k.support());
    let pairs = Pairs::build(&pos[..nf], &pos, &grid, &k, |i, j| i != j);
    let v = DX * DX;
    let div_r = operators::position_divergence(&pairs, v);
    let lambda = operators::correction_matrices(&pairs, v, 0.2, 0.45).smallest_eigenvalue;
    let flags = free_surface::detect(&pairs, &div_r, 1.5, 0.0, &lambda, k.h(), nf);
    let kept = free_surface::connected_to_open_surface(&pairs, &div_r, 1.5, &flags, k.h(), nf);
    let count =
        |f: &[bool], sel: &dyn Fn(usize) -> bool| (0..nf).filter(|&i| f[i] && sel(i)).count();
    let rim = |i: usize| (lattice.get(i).unwrap_or(&pos[i]) - void).norm() < 6.0 * DX;
    let top = |i: usize| i + 1 < nf && lattice[i].y > 0.2 - DX;
    let deep = |i: usize| i + 1 < nf && lattice[i].y < 0.2 - 3.0 * DX && !rim(i);
    println!(
        "flags: deep {} -> {}, void rim {} -> {}, top row {} -> {}, drop {} -> {}",
        count(&flags, &deep),
        count(&kept, &deep),
        count(&flags, &rim),
        count(&kept, &rim),
        count(&flags, &top),
        count(&kept, &top),
        flags[nf - 1],
        kept[nf - 1]
    );
    // It only ever unflags.
    assert!((0..nf).all(|i| !kept[i] || flags[i]));
    assert!(
        count(&flags, &deep) > 0,
        "the scan flagged no deep particle"
    );
    assert_eq!(count(&kept, &deep), 0, "deep flags stayed");
    let rim_flags = count(&flags, &rim);
    assert!(rim_flags > 0);
    assert_eq!(
        count(&kept, &rim),
        rim_flags,
        "the void lost its free surface"
    );
    let top_flags = count(&flags, &top);
    assert!(top_flags > 0);
    assert_eq!(
        count(&kept, &top),
        top_flags,
        "the top row lost its free surface"
    );
    assert!(flags[nf - 1] && kept[nf - 1], "the drop");
}

/// The neighbour lists against a brute-force search over every pair: the same neighbours in
/// index order, and the kernel data bit for bit what the kernel gives for each pair (the
/// gradient included where a point coincides with a particle, which the kernel sets to zero),
/// on one thread and on three.
#[test]
fn neighbour_lists_match_a_brute_force_search() {
    let k = WendlandC2::new(1.3 * DX);
    let s2 = k.support() * k.support();
    // 2,000 particles scattered over 0.3 m x 0.2 m by a fixed linear congruential sequence,
    // 700 query points over a slightly larger box (some outside the particles' bounding box),
    // the first of them on particle 0.
    let mut state: u64 = 0x2545_f491_4f6c_dd1d;
    let mut next = || {
        state = state
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        (state >> 11) as f64 / (1u64 << 53) as f64
    };
    let positions: Vec<Vector> = (0..2000)
        .map(|_| Vector::new(0.3 * next(), 0.2 * next()))
        .collect();
    let mut points: Vec<Vector> = (0..700)
        .map(|_| Vector::new(0.34 * next() - 0.02, 0.24 * next() - 0.02))
        .collect();
    points[0] = positions[0];
    let accept = |i: usize, j: usize| (i + j) % 7 != 3;
    let grid = CellGrid::build(&positions, k.support());
    let build = |threads: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| Pairs::build(&points, &positions, &grid, &k, accept))
    };
    let pairs = build(1);
    assert_eq!(pairs.len(), points.len());
    let mut total = 0;
    let mut coincident = 0;
    for (i, x) in points.iter().enumerate() {
        let expected: Vec<usize> = (0..positions.len())
            .filter(|&j| (x - positions[j]).norm_squared() < s2 && accept(i, j))
            .collect();
        let got: Vec<usize> = pairs.range(i).map(|p| pairs.j[p] as usize).collect();
        assert_eq!(got, expected, "point {i}");
        for p in pairs.range(i) {
            let d = x - positions[pairs.j[p] as usize];
            let r = d.norm();
            assert_eq!(pairs.rij(i, p), d);
            assert_eq!(pairs.r(i, p).to_bits(), r.to_bits());
            assert_eq!(pairs.w[p].to_bits(), k.w(r).to_bits());
            let (g, want) = (pairs.gw(i, p), k.grad(&d, r));
            assert!(g.x.to_bits() == want.x.to_bits() && g.y.to_bits() == want.y.to_bits());
            if r == 0.0 {
                assert_eq!(g, Vector::zeros());
                coincident += 1;
            }
        }
        total += expected.len();
    }
    assert_eq!(coincident, 1, "point 0 lies on particle 0");
    // About 2,000 / 0.06 m^2 * pi (2.6 dx)^2 * 6/7 = 61 neighbours per point inside the box.
    assert!(total > 700 * 30, "{total} pairs");
    let three = build(3);
    assert_eq!(three.offsets, pairs.offsets);
    assert_eq!(three.j, pairs.j);
    assert_eq!(three.w, pairs.w);
    for i in 0..points.len() {
        for p in pairs.range(i) {
            assert_eq!(three.rij(i, p), pairs.rij(i, p));
            assert_eq!(three.gw(i, p), pairs.gw(i, p));
        }
    }
    // The list without kernel values: the same neighbours, distances and gradients, no `w`,
    // and kernel sums from the distances equal to those summed from the stored values.
    let lean = Pairs::build_gradients(&points, &positions, &grid, &k, accept);
    assert!(pairs.has_kernel_values() && !lean.has_kernel_values());
    assert!(lean.w.is_empty());
    assert_eq!(lean.offsets, pairs.offsets);
    assert_eq!(lean.j, pairs.j);
    for i in 0..points.len() {
        for p in pairs.range(i) {
            assert_eq!(lean.rij(i, p), pairs.rij(i, p));
            assert_eq!(lean.gw(i, p), pairs.gw(i, p));
        }
    }
    let volume = DX * DX;
    let sums = operators::kernel_sums(&lean, &k, volume);
    for (i, c) in sums.iter().enumerate() {
        let stored = volume * (k.w(0.0) + pairs.range(i).map(|p| pairs.w[p]).sum::<f64>());
        assert_eq!(c.to_bits(), stored.to_bits(), "point {i}");
    }
}

#[test]
fn shifting_carries_the_velocity_only_with_the_taylor_step() {
    use mdbc_isph::math::Matrix;
    use mdbc_isph::shifting;
    // Hand-computed: v += (grad v) dr with grad v = [[1, 2], [3, 4]] and dr = (0.1, 0.2) gives
    // (1 + 0.1 + 0.4, 2 + 0.3 + 0.8) = (1.5, 3.1); positions move by dr either way.
    let grad = [Matrix::new(1.0, 2.0, 3.0, 4.0), Matrix::zeros()];
    let dr = vec![Vector::new(0.1, 0.2), Vector::new(-0.1, 0.0)];
    let start_r = vec![Vector::new(0.0, 0.0), Vector::new(1.0, 0.0)];
    let start_v = vec![Vector::new(1.0, 2.0), Vector::new(3.0, 4.0)];
    for with in [true, false] {
        let (mut r, mut v) = (start_r.clone(), start_v.clone());
        shifting::apply(&mut r, &mut v, with.then_some(&grad[..]), &dr);
        assert!((r[0] - Vector::new(0.1, 0.2)).norm() < 1e-15);
        assert!((r[1] - Vector::new(0.9, 0.0)).norm() < 1e-15);
        let v0 = if with {
            Vector::new(1.5, 3.1)
        } else {
            start_v[0]
        };
        assert!((v[0] - v0).norm() < 1e-14, "{with}: {}", v[0]);
        assert_eq!(v[1], start_v[1], "a zero gradient leaves the velocity");
    }
}

#[test]
fn the_taylor_step_switch_acts_only_through_the_shift() {
    // 40 steps of the dam break at dx = 40 mm. Without shifting the switch changes no bit;
    // with shifting (the default coefficient) the velocities differ.
    let run = |shift: f64, taylor: bool| -> Vec<Vector> {
        let params = Parameters {
            dx: 0.04,
            shift_velocity_coefficient: shift,
            shift_velocity_correction: taylor,
            ..Parameters::default()
        };
        let mut s = Solver::new(params, &presets::lobovsky_tank()).expect("valid");
        for _ in 0..40 {
            s.step().expect("step");
        }
        s.particles().velocity.clone()
    };
    assert_eq!(run(0.0, true), run(0.0, false));
    let (with, without) = (run(2.0, true), run(2.0, false));
    let moved = with
        .iter()
        .zip(&without)
        .filter(|(a, b)| (*a - *b).norm() > 1e-9)
        .count();
    assert!(moved > 0, "the Taylor step changed no velocity");
    // A parameter set written before the switch existed (a checkpoint's) reads with the step on.
    let mut json = serde_json::to_value(Parameters::default()).unwrap();
    json.as_object_mut()
        .unwrap()
        .remove("shift_velocity_correction");
    let old: Parameters = serde_json::from_value(json).unwrap();
    assert!(old.shift_velocity_correction);
}

/// The fill of an edge point's fluid side (`Boundary::edge_fill`, used by
/// `Parameters::edge_velocity_fill`): a full lattice of fluid fills a flat wall's side, a lone
/// particle fills it by its own kernel weight over what the dummies leave, and only edge points
/// filled to less than the share have their velocity scaled, by fill over share.
#[test]
fn edge_fill_is_the_filled_share_of_the_fluid_side() {
    use mdbc_isph::mdbc::Boundary;
    let geometry = presets::still_tank(0.3, 0.2, 0.3);
    let generated = generate(&geometry, DX, &GeometryOptions::default()).expect("valid");
    let b = Boundary::new(&generated, &geometry.walls, Vector::new(0.0, 1.0));
    let (pos, nf, k) = tank();
    let volume = DX * DX;
    let fill_of = |pos: &[Vector], nf: usize| {
        let grid = CellGrid::build(pos, k.support());
        let fluid = Pairs::build(&b.edges, pos, &grid, &k, |_, j| j < nf);
        let dummies = Pairs::build(&b.edges, pos, &grid, &k, |_, j| j >= nf);
        b.edge_fill(&fluid, &b.edge_dummy_sums(&dummies), volume)
    };

    // Still water on the lattice: every edge point of the floor away from the corners, and of
    // the side walls from 3 cm up to 3 cm under the surface (0.2 m), is filled. A lattice's
    // kernel sum differs from 1 / V by under 1.3 % at h = 1.3 dx (0.987-0.998 measured at
    // dx = 5 mm), hence the band [0.98, 1.01]; the share 0.9 of the shipped dam break lies
    // below it, so a full side is never scaled.
    let full = fill_of(&pos, nf);
    let mut checked = 0;
    for (e, x) in b.edges.iter().enumerate() {
        let floor = x.y.abs() < 1e-9 && x.x > 0.03 && x.x < 0.27;
        let side = (x.x.abs() < 1e-9 || (x.x - 0.3).abs() < 1e-9) && x.y > 0.03 && x.y < 0.17;
        if floor || side {
            assert!(
                (0.98..=1.01).contains(&full[e]),
                "edge {e} at {x:?}: fill {}",
                full[e]
            );
            checked += 1;
        }
    }
    assert!(checked >= 24 + 2 * 14, "{checked} edge points checked");

    // One fluid particle half a spacing above the middle of the floor: the edge point under
    // it is filled by the particle's kernel value over 1 / V less the dummies' kernel sum,
    // written out here over every dummy.
    let lone = Vector::new(0.15, 0.5 * DX);
    let mut one = vec![lone];
    one.extend_from_slice(&pos[nf..]);
    let fill = fill_of(&one, 1);
    let (e, x) = b
        .edges
        .iter()
        .enumerate()
        .filter(|(_, x)| x.y.abs() < 1e-9)
        .min_by(|a, b| (a.1 - lone).norm().total_cmp(&(b.1 - lone).norm()))
        .expect("floor edge points");
    let dummies: f64 = pos[nf..].iter().map(|d| k.w((d - x).norm())).sum();
    let expected = k.w((lone - x).norm()) / (1.0 / volume - dummies);
    assert!(
        (fill[e] - expected).abs() <= 1e-12 * expected,
        "fill {} against {expected}",
        fill[e]
    );
    // A flat wall's dummies leave about half a support to the fluid side, and one particle
    // fills much less than the share.
    assert!((volume * (1.0 / volume - dummies) - 0.5).abs() < 0.02);
    assert!(expected < 0.9 && expected > 0.0);

    // Scaling: the partly filled edge point's velocity by fill / share, a full one's not at all.
    let share = 0.9;
    let v0 = Vector::new(1.0, -2.0);
    let mut v = vec![v0; b.edges.len()];
    b.scale_edge_velocities_by_fill(&mut v, &fill, share);
    assert_eq!(v[e], v0 * (fill[e] / share));
    let mut v = vec![v0; b.edges.len()];
    b.scale_edge_velocities_by_fill(&mut v, &full, share);
    for (i, vi) in v.iter().enumerate() {
        assert_eq!(*vi == v0, full[i] >= share, "edge {i}: fill {}", full[i]);
    }
}

/// C_cut (Eq. 14-15) weighs the fluid's velocity relative to the edge point's wall: a fixed
/// wall's edge velocity is the paper's `sum_j v_j W_ej C_cut,j / sum_j W_ej` (by hand, over
/// one edge point), water moving with a moving wall gives the wall's velocity whatever C_cut
/// is, and the edge velocities follow a uniform velocity added to wall and water (Galilean
/// invariance); the fill scaling scales the velocity relative to the wall too.
#[test]
fn edge_velocities_weigh_the_water_relative_to_its_wall() {
    use mdbc_isph::mdbc::Boundary;
    let geometry = presets::still_tank(0.3, 0.2, 0.3);
    let generated = generate(&geometry, DX, &GeometryOptions::default()).expect("valid");
    let mut b = Boundary::new(&generated, &geometry.walls, Vector::new(0.0, 1.0));
    let (pos, nf, k) = tank();
    let grid = CellGrid::build(&pos, k.support());
    let pairs = Pairs::build(&b.edges, &pos, &grid, &k, |_, j| j < nf);
    // Every particle flagged free-surface, a spacing from the walls: C_cut = exp(-5) for
    // beta = 0.1, so the weights matter. Velocities vary from particle to particle.
    let flags = vec![true; nf];
    let dist = vec![DX; nf];
    let v: Vec<Vector> = pos[..nf]
        .iter()
        .map(|r| Vector::new(0.3 + r.y, -0.2 + 2.0 * r.x))
        .collect();
    let edges =
        |b: &Boundary, v: &[Vector]| b.edge_velocities(&pairs, v, &flags, &dist, DX, 0.1, true);

    // Fixed walls: the paper's Eq. 14 by hand at the floor's middle edge point.
    let fixed = edges(&b, &v);
    let (e, _) = b
        .edges
        .iter()
        .enumerate()
        .min_by(|a, c| {
            (a.1 - Vector::new(0.15, 0.0))
                .norm()
                .total_cmp(&(c.1 - Vector::new(0.15, 0.0)).norm())
        })
        .unwrap();
    let c = (-5.0f64).exp();
    let (mut num, mut den) = (Vector::zeros(), 0.0);
    for p in pairs.range(e) {
        let j = pairs.j[p] as usize;
        num += v[j] * (pairs.w[p] * c);
        den += pairs.w[p];
    }
    assert!(den > 0.0);
    assert!((fixed[e] - num / den).norm() <= 1e-15 * (num / den).norm());

    // Water moving with its walls: the walls' velocity, not C_cut's share of it (exp(-5)).
    let u = Vector::new(0.7, -0.4);
    for w in &mut b.walls {
        w.velocity = u;
    }
    let along = edges(&b, &vec![u; nf]);
    for (i, ve) in along.iter().enumerate() {
        assert!((ve - u).norm() < 1e-14, "edge {i}: {ve:?}");
    }
    // Galilean invariance: wall and water both moving by u more.
    let shifted: Vec<Vector> = v.iter().map(|x| x + u).collect();
    let moved = edges(&b, &shifted);
    for (i, (a, f)) in moved.iter().zip(&fixed).enumerate() {
        assert!(
            (a - (f + u)).norm() < 1e-14,
            "edge {i}: {a:?} against {:?}",
            f + u
        );
    }
    // The fill scaling, relative to the wall: a half-filled side at share 0.9.
    let fill = vec![0.45; b.edges.len()];
    let mut scaled = moved.clone();
    b.scale_edge_velocities_by_fill(&mut scaled, &fill, 0.9);
    for (s, m) in scaled.iter().zip(&moved) {
        assert!((s - (u + (m - u) * 0.5)).norm() < 1e-14);
    }
}

#[test]
fn the_friction_velocity_solves_the_log_law() {
    use mdbc_isph::turbulence::{friction_velocity, KAPPA, LOG_LAW_E};
    let nu = 1e-6;
    // The log layer: the root of u = u_tau / kappa ln(E y u_tau / nu), by bisection here.
    for (u, y) in [(3.4, 0.0025), (0.5, 0.005), (0.05, 0.02)] {
        let law = |t: f64| t / KAPPA * (LOG_LAW_E * y * t / nu).ln() - u;
        let (mut lo, mut hi) = (1e-6, 1.0);
        for _ in 0..200 {
            let m = 0.5 * (lo + hi);
            if law(m) < 0.0 {
                lo = m;
            } else {
                hi = m;
            }
        }
        let t = friction_velocity(u, y, nu);
        assert!(
            (t - lo).abs() <= 1e-12 * lo,
            "u {u}, y {y}: {t} against {lo}"
        );
        assert!(t * y / nu > 11.06, "in the log layer");
    }
    // Water at 3.4 m/s 2.5 mm from a wall: u_tau = 0.16756 m/s, a stress of 28.08 Pa
    // (the root computed once by hand, to five figures).
    assert!((friction_velocity(3.4, 0.0025, nu) - 0.16756).abs() < 5e-6);
    // The viscous sublayer (u y / nu = 5): u_tau^2 = nu u / y.
    let t = friction_velocity(1e-3, 0.005, nu);
    assert!((t * t - nu * 1e-3 / 0.005).abs() < 1e-18);
    assert_eq!(friction_velocity(0.0, 0.005, nu), 0.0);
}

#[test]
fn log_law_wall_shear_slows_the_first_layer_at_no_slip_walls() {
    use mdbc_isph::geometry::{WallCondition, WallMotion};
    use mdbc_isph::mdbc::Boundary;
    use mdbc_isph::predictor::apply_log_law_wall_shear;
    use mdbc_isph::turbulence::friction_velocity;
    let mut geometry = presets::still_tank(0.3, 0.2, 0.3);
    let generated = generate(&geometry, DX, &GeometryOptions::default()).expect("valid");
    let (pos, nf, k) = tank();
    let pairs = tank_pairs(&pos, nf, &k);
    let (nu, dt, u) = (1e-6, 1e-3, 2.0);
    let flow = Vector::new(u, 0.0);
    let mut v_n = vec![flow; nf];
    v_n.extend(std::iter::repeat(Vector::zeros()).take(pos.len() - nf));
    let run = |b: &Boundary, dt: f64| {
        let mut v = vec![flow; nf];
        apply_log_law_wall_shear(&pairs, &pos, &v_n, b, nu, DX, dt, &mut v);
        v
    };

    // Fixed no-slip walls: the floor's first layer (half a spacing up) loses u_tau^2 dt / dx
    // of its speed along the floor, u_tau of 2 m/s at 5 mm; the layers from one spacing up and
    // the side walls' first layers, which the flow meets head on (no tangential velocity), keep
    // theirs.
    let b = Boundary::new(&generated, &geometry.walls, Vector::new(0.0, 1.0));
    let v = run(&b, dt);
    let tau = friction_velocity(u, 0.5 * DX, nu);
    let slowed = Vector::new(u - tau * tau * dt / DX, 0.0);
    let (mut first, mut kept) = (0, 0);
    for i in 0..nf {
        let x = pos[i];
        let near_side = x.x < DX || x.x > 0.3 - DX;
        if x.y < DX && !near_side {
            assert!((v[i] - slowed).norm() < 1e-12, "{i} at {x:?}: {:?}", v[i]);
            first += 1;
        } else if x.y > DX {
            assert_eq!(v[i], flow, "{i} at {x:?}");
            kept += 1;
        }
    }
    assert!(first >= 26 && kept > 400, "{first} slowed, {kept} kept");
    // The stress stops the slab at most: a step long enough to take more leaves it at rest
    // along the wall, not moving back.
    let v = run(&b, 1e3);
    let i = (0..nf)
        .find(|&i| pos[i].y < DX && (pos[i].x - 0.15).abs() < DX)
        .unwrap();
    assert!(v[i].norm() < 1e-12, "{:?}", v[i]);

    // A free-slip wall has no shear stress; a wall moving with the flow none either.
    geometry.walls[0].condition = WallCondition::FreeSlip;
    let b = Boundary::new(&generated, &geometry.walls, Vector::new(0.0, 1.0));
    assert!(run(&b, dt).iter().all(|&vi| vi == flow));
    geometry.walls[0].condition = WallCondition::NoSlip;
    geometry.walls[0].motion = WallMotion::Prescribed;
    let mut b = Boundary::new(&generated, &geometry.walls, Vector::new(0.0, 1.0));
    b.walls[0].velocity = flow;
    assert!(run(&b, dt).iter().all(|&vi| vi == flow));
}
