//! The k-epsilon model of Eq. 5 (`src/turbulence.rs`): production against the analytic value of a
//! uniform shear, positivity of k and epsilon through a dam break, the still tank kept still, the
//! laminar default unchanged bit for bit, bad parameters refused; and (ignored, run by hand) the
//! dam break with the model against the laminar run, for docs/VALIDATION.md.

use mdbc_isph::case::Case;
use mdbc_isph::geometry::presets;
use mdbc_isph::kernel::{Kernel, WendlandC2};
use mdbc_isph::math::{Real, Vector};
use mdbc_isph::mdbc::Boundary;
use mdbc_isph::neighbours::{CellGrid, Pairs};
use mdbc_isph::operators;
use mdbc_isph::params::Turbulence;
use mdbc_isph::predictor::Laminar;
use mdbc_isph::solver::BuildError;
use mdbc_isph::turbulence::{self, C_MU};
use mdbc_isph::{Parameters, Solver};

fn fnv(h: &mut u64, x: f64) {
    for b in x.to_bits().to_le_bytes() {
        *h ^= b as u64;
        *h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
}

/// FNV-1a of the positions, velocities and pressures (by id) and the time after `steps` steps
/// on one thread.
fn checksum(mut s: Solver, steps: usize) -> u64 {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    pool.install(|| {
        for _ in 0..steps {
            s.step().unwrap();
        }
        let f = s.fields();
        let mut h: u64 = 0xcbf2_9ce4_8422_2325;
        for i in 0..f.position.len() {
            fnv(&mut h, f.position[i].x);
            fnv(&mut h, f.position[i].y);
            fnv(&mut h, f.velocity[i].x);
            fnv(&mut h, f.velocity[i].y);
            fnv(&mut h, f.pressure[i]);
        }
        fnv(&mut h, s.time());
        h
    })
}

fn dambreak(dx: Real, turbulence: Turbulence) -> Solver {
    dambreak_gated(
        dx,
        turbulence,
        Parameters::default().free_surface_interior_eigenvalue,
    )
}

/// The dam break with the free-surface interior gate at `interior_gate` (0: off).
fn dambreak_gated(dx: Real, turbulence: Turbulence, interior_gate: Real) -> Solver {
    let p = Parameters {
        dx,
        turbulence,
        free_surface_interior_eigenvalue: interior_gate,
        ..Parameters::default()
    };
    Solver::new(p, &presets::lobovsky_tank()).expect("valid case")
}

/// (4) The laminar default is the solver as it was before the model existed: 60 steps of the
/// dam break at dx = 20 mm (past two reorderings) give the same checksum with the parameter set
/// to laminar explicitly and with the laminar eddy-viscosity object set by hand, and the value
/// the laminar solver has given since the kernel gradient took its closed form (commit
/// 61ae268, on one thread; a change of rounding in every step). Until that commit the value was
/// 0x00da0586d48cbb56, the checksum of the commit before the model, so the laminar path is that
/// solver with only the gradient's rounding changed. That solver had no interior gate in the
/// free-surface detection, so these runs turn it off; with every parameter at its default (the
/// gate on) the same three ways of asking for laminar flow agree with each other.
#[test]
fn laminar_default_is_bit_identical_to_the_solver_before_the_model() {
    const BEFORE: u64 = 0xf820_bb8d_e871_cf81;
    assert_eq!(Parameters::default().turbulence, Turbulence::Laminar);
    let no_gate = Parameters {
        dx: 0.02,
        free_surface_interior_eigenvalue: 0.0,
        ..Parameters::default()
    };
    let plain = checksum(Solver::new(no_gate, &presets::lobovsky_tank()).unwrap(), 60);
    let explicit = checksum(dambreak_gated(0.02, Turbulence::Laminar, 0.0), 60);
    let mut s = dambreak_gated(0.02, Turbulence::Laminar, 0.0);
    s.set_eddy_viscosity(Box::new(Laminar));
    let object = checksum(s, 60);
    assert_eq!(plain, BEFORE, "{plain:#018x}");
    assert_eq!(explicit, BEFORE);
    assert_eq!(object, BEFORE);
    // With every parameter at its default (the interior gate on).
    let gate = Parameters::default().free_surface_interior_eigenvalue;
    assert!(gate > 0.0);
    let default = checksum(
        Solver::new(
            Parameters {
                dx: 0.02,
                ..Parameters::default()
            },
            &presets::lobovsky_tank(),
        )
        .unwrap(),
        60,
    );
    let mut s = dambreak_gated(0.02, Turbulence::Laminar, gate);
    s.set_eddy_viscosity(Box::new(Laminar));
    assert_eq!(
        checksum(dambreak_gated(0.02, Turbulence::Laminar, gate), 60),
        default
    );
    assert_eq!(checksum(s, 60), default);
    assert_ne!(default, BEFORE, "the gate changes this run");
    // The model does change the run.
    let k_eps = checksum(dambreak_gated(0.02, Turbulence::KEpsilon, gate), 60);
    assert_ne!(k_eps, default);
    assert!(dambreak_gated(0.02, Turbulence::Laminar, gate)
        .turbulence_fields()
        .is_none());
}

/// (2) Uniform shear `u = gamma y` on a square lattice: `P_k = 2 nu_T S_ij S_ij = nu_T
/// gamma^2`. The corrected gradient (Eq. 3) reproduces a linear field exactly wherever its
/// moment matrix is inverted unregularised (smallest eigenvalue 1 in a full support, above the
/// floor of 0.45), so interior particles agree to round-off: the tolerance, 1e-10 relative, is
/// a million times the double-precision error of a sum of 21 terms. The point-implicit update
/// then gives `(k^{n+1} - k^n) / dt = P_k - eps` for a uniform k to O(dt) (tested at dt = 1e-7
/// s, 1e-5 relative).
#[test]
fn production_of_a_uniform_shear_matches_nu_t_gamma_squared() {
    let dx = 0.01;
    let n = 30;
    let gamma = 2.5;
    let kernel = WendlandC2::new(1.3 * dx);
    let pos: Vec<Vector> = (0..n * n)
        .map(|m| Vector::new((m % n) as Real * dx, (m / n) as Real * dx))
        .collect();
    let vel: Vec<Vector> = pos.iter().map(|r| Vector::new(gamma * r.y, 0.0)).collect();
    let grid = CellGrid::build(&pos, kernel.support());
    let pairs = Pairs::build(&pos, &pos, &grid, &kernel, |i, j| i != j);
    let volume = dx * dx;
    let corr = operators::correction_matrices(&pairs, volume, 0.2, 0.45).matrices;
    let ss = turbulence::strain_rates(&pairs, &corr, &vel, volume);
    let margin = 3.0 * kernel.support();
    let lo = margin;
    let hi = (n - 1) as Real * dx - margin;
    let interior: Vec<usize> = (0..pos.len())
        .filter(|&i| {
            let r = pos[i];
            r.x >= lo && r.x <= hi && r.y >= lo && r.y <= hi
        })
        .collect();
    assert!(interior.len() > 100);
    let (k0, e0) = (1e-3, 1e-3);
    let nu_t = turbulence::eddy_viscosity(k0, e0, 0.5 * gamma * gamma, Real::INFINITY);
    // Durbin's limit does not bind at this strain: nu_T is C_mu k^2 / eps.
    assert!((nu_t - C_MU * k0 * k0 / e0).abs() <= 1e-15 * nu_t);
    let exact = nu_t * gamma * gamma;
    let mut worst: Real = 0.0;
    for &i in &interior {
        let p = turbulence::production(nu_t, ss[i]);
        worst = worst.max((p - exact).abs() / exact);
    }
    println!(
        "production: {} interior particles, worst relative error {worst:.2e}",
        interior.len()
    );
    assert!(worst < 1e-10, "relative error {worst}");

    // Through the stage: uniform k and eps, no walls.
    let dt = 1e-7;
    let boundary = Boundary::default();
    let mirror_pairs = Pairs::default();
    let k = vec![k0; pos.len()];
    let eps = vec![e0; pos.len()];
    let up = turbulence::advance(
        &turbulence::Inputs {
            pairs: &pairs,
            mirror_pairs: &mirror_pairs,
            correction: &corr,
            velocity: &vel,
            position: &pos,
            boundary: &boundary,
            n_fluid: pos.len(),
            nu: 1e-6,
            volume,
            eta2: (0.13 * dx) * (0.13 * dx),
            dx,
            h: 1.3 * dx,
            dt,
        },
        &k,
        &eps,
    );
    let mut worst_rate: Real = 0.0;
    for &i in &interior {
        assert!((up.nu_t[i] - nu_t).abs() <= 1e-12 * nu_t);
        let rate = (up.k[i] - k0) / dt;
        worst_rate = worst_rate.max((rate - (exact - e0)).abs() / (exact - e0).abs());
    }
    println!("dk/dt against P_k - eps: worst relative error {worst_rate:.2e}");
    assert!(worst_rate < 1e-5, "{worst_rate}");
}

/// (1) k and eps stay positive and finite through the strong shear of a dam break (dx = 20
/// mm, 0.8 s: the collapse, the surge along the floor, the impact on the far wall and the
/// run-up), checked after every step.
#[test]
fn k_and_eps_stay_positive_through_a_dam_break() {
    let mut s = dambreak(0.02, Turbulence::KEpsilon);
    let (mut k_min, mut e_min) = (Real::INFINITY, Real::INFINITY);
    let (mut k_max, mut nu_t_max): (Real, Real) = (0.0, 0.0);
    let mut steps = 0;
    while s.time() < 0.8 {
        s.step().expect("step");
        steps += 1;
        let p = s.particles();
        assert_eq!(p.k.len(), p.n_fluid);
        for i in 0..p.n_fluid {
            let (k, e, nu) = (p.k[i], p.eps[i], p.nu_t[i]);
            assert!(
                k > 0.0 && e > 0.0 && k.is_finite() && e.is_finite() && nu.is_finite(),
                "k = {k}, eps = {e}, nu_T = {nu} at t = {}",
                s.time()
            );
            k_min = k_min.min(k);
            e_min = e_min.min(e);
            k_max = k_max.max(k);
            nu_t_max = nu_t_max.max(nu);
        }
    }
    println!(
        "{steps} steps: k in [{k_min:.3e}, {k_max:.3e}] m^2/s^2, eps >= {e_min:.3e} m^2/s^3, \
         nu_T <= {nu_t_max:.3e} m^2/s"
    );
    // The flow is turbulent: production has raised k far above its initial 1e-6.
    assert!(k_max > 1e-3, "k_max {k_max}");
    assert!(steps > 200);
}

/// (3) Still water 0.5 m deep in a tank 1 m wide at dx = 20 mm for 1 s with the model on: as
/// calm as the laminar run (largest speed below 1 % of sqrt(g H), the threshold of
/// tests/still_water.rs), with an eddy viscosity that stays of the order of the molecular one.
#[test]
fn the_still_tank_stays_still_with_the_model_on() {
    let run = |turbulence| {
        let p = Parameters {
            dx: 0.02,
            turbulence,
            ..Parameters::default()
        };
        let mut s = Solver::new(p, &presets::still_tank(1.0, 0.5, 0.7)).unwrap();
        let mut v_max: Real = 0.0;
        let mut nu_t_max: Real = 0.0;
        while s.time() < 1.0 {
            let r = s.step().expect("step");
            v_max = v_max.max(r.max_speed);
            nu_t_max = s.particles().nu_t.iter().copied().fold(nu_t_max, Real::max);
        }
        let k_max = s.particles().k.iter().copied().fold(0.0, Real::max);
        (v_max, nu_t_max, k_max)
    };
    let (v_lam, _, _) = run(Turbulence::Laminar);
    let (v_ke, nu_t_max, k_max) = run(Turbulence::KEpsilon);
    println!(
        "still tank 1 s: max speed {v_ke:.3e} m/s with k-epsilon, {v_lam:.3e} m/s laminar; \
         nu_T <= {nu_t_max:.3e} m^2/s, k <= {k_max:.3e} m^2/s^2 at the end"
    );
    let limit = 0.01 * (9.81 * 0.5_f64).sqrt();
    assert!(v_ke < limit, "{v_ke}");
    assert!(v_ke < 2.0 * v_lam + 1e-3, "{v_ke} vs {v_lam}");
    assert!(nu_t_max < 1e-5, "nu_T {nu_t_max}");
    assert!(k_max <= 1e-6 * (1.0 + 1e-9), "k {k_max}");
}

/// Reordering and a failed step: the turbulence fields move with their particles and a failed
/// step leaves them as they were.
#[test]
fn turbulence_fields_follow_particles_and_failed_steps_roll_back() {
    let mut s = dambreak(0.02, Turbulence::KEpsilon);
    for _ in 0..30 {
        s.step().unwrap();
    }
    let before = s.turbulence_fields().unwrap();
    let state = s.checkpoint_state();
    assert!(s.step_with(Real::NAN).is_err());
    assert_eq!(s.turbulence_fields().unwrap(), before);
    // A PPE that cannot converge in one iteration fails the step: nothing changes.
    let mut strict = Solver::new(
        Parameters {
            dx: 0.02,
            turbulence: Turbulence::KEpsilon,
            ppe_max_iterations: 1,
            ppe_tolerance: 1e-14,
            ..Parameters::default()
        },
        &presets::lobovsky_tank(),
    )
    .unwrap();
    let k0 = strict.particles().k.clone();
    assert!(strict.step().is_err(), "one PPE iteration to 1e-14");
    assert_eq!(strict.particles().k, k0);
    assert_eq!(strict.steps(), 0);
    // A checkpoint through the file format restores k and eps: the next steps are identical.
    let bytes =
        mdbc_isph::checkpoint::encode(&mdbc_isph::checkpoint::Checkpoint::new(state.clone()));
    let mut resumed = dambreak(0.02, Turbulence::KEpsilon);
    resumed
        .restore_state(mdbc_isph::checkpoint::decode(&bytes).unwrap().state)
        .unwrap();
    for _ in 0..5 {
        assert_eq!(s.step().unwrap(), resumed.step().unwrap());
    }
    assert_eq!(s.turbulence_fields(), resumed.turbulence_fields());
    // Ids: the fields by id are the same whatever the internal order (reordered every 25 steps).
    let p = &state.particles;
    for (i, &id) in p.id[..p.n_fluid].iter().enumerate() {
        assert_eq!(before.k[id as usize], p.k[i]);
    }
}

/// (5) Bad parameters are refused with an error that names them; a case file with an unknown
/// model names the key.
#[test]
fn bad_turbulence_parameters_are_refused() {
    for (k0, e0, name) in [
        (0.0, 1e-6, "turbulence_k0"),
        (-1e-6, 1e-6, "turbulence_k0"),
        (Real::NAN, 1e-6, "turbulence_k0"),
        (1e-6, 0.0, "turbulence_eps0"),
        (1e-6, Real::INFINITY, "turbulence_eps0"),
    ] {
        let p = Parameters {
            dx: 0.02,
            turbulence: Turbulence::KEpsilon,
            turbulence_k0: k0,
            turbulence_eps0: e0,
            ..Parameters::default()
        };
        match Solver::new(p, &presets::lobovsky_tank()) {
            Err(BuildError::Parameter(e)) => {
                assert_eq!(e.name, name);
                assert!(e.to_string().contains("must be finite and > 0"), "{e}");
            }
            Err(e) => panic!("wrong error {e}"),
            Ok(_) => panic!("{name} = {k0}, {e0} accepted"),
        }
    }
    let case = |params: &str| {
        format!(
            "name = \"t\"\nt_end = 0.1\n[parameters]\ndx = 0.05\n{params}\n\
             [[walls]]\nid = 1\npoints = [[0.0, 0.5], [0.0, 0.0], [1.0, 0.0], [1.0, 0.5]]\n\
             fluid_side = \"left\"\n\
             [[fluid]]\ntype = \"rectangle\"\nmin = [0.0, 0.0]\nmax = [0.5, 0.3]\n"
        )
    };
    let ok = Case::parse(
        &case("turbulence = \"k-epsilon\"\nturbulence_k0 = 1e-5"),
        "t.toml",
    )
    .expect("valid case");
    let p = ok.parameters().expect("valid parameters");
    assert_eq!(p.turbulence, Turbulence::KEpsilon);
    assert_eq!(p.turbulence_k0, 1e-5);
    // The parser names the line and the values it accepts.
    let e = Case::parse(&case("turbulence = \"k-eps\""), "t.toml").unwrap_err();
    let e = e.to_string();
    assert!(e.contains("t.toml:5") && e.contains("`k-epsilon`"), "{e}");
    let e = match Case::parse(&case("turbulence_eps0 = -1.0"), "t.toml") {
        Err(e) => e.to_string(),
        Ok(c) => c.parameters().expect_err("refused"),
    };
    assert!(e.contains("turbulence_eps0"), "{e}");
}

/// Largest x of the connected sheet on the floor (`probes::surge_front`).
fn front(s: &Solver) -> Real {
    mdbc_isph::probes::surge_front(s, 0.0, None, None, None).unwrap_or(0.0)
}

/// The dam break with the model against the laminar run: surge front and the pressure at sensor
/// 1 (x = 1.61 m, 3 mm above the floor) every 0.05 s, and the peak of sensor 1, to 0.6 s. Run by
/// hand: `cargo test --release --test turbulence -- --ignored --nocapture` (`MDBC_DX` sets the
/// spacing, default 0.01 m; `MDBC_T_END` the end, default 0.6 s).
#[test]
#[ignore]
fn dam_break_with_the_model_against_laminar() {
    let dx: Real = std::env::var("MDBC_DX")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(0.01);
    let t_end: Real = std::env::var("MDBC_T_END")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(0.6);
    let sensor = Vector::new(1.61, 0.003);
    let mut runs = Vec::new();
    for turbulence in [Turbulence::Laminar, Turbulence::KEpsilon] {
        let mut s = dambreak(dx, turbulence);
        let mut rows = Vec::new();
        let mut peak: (Real, Real) = (0.0, 0.0);
        let mut arrival = None;
        let mut t_next = 0.05;
        // Time-weighted means of sensor 1 over windows of the impact and after it.
        let windows = [(0.40, 0.50), (0.50, 0.75), (0.75, 1.0)];
        let mut means = [(0.0, 0.0); 3];
        let started = std::time::Instant::now();
        while s.time() < t_end - 1e-9 {
            let r = s.step().expect("step");
            let p = s.pressure_at(sensor).unwrap_or(0.0);
            for (w, m) in windows.iter().zip(means.iter_mut()) {
                if s.time() > w.0 && s.time() <= w.1 {
                    m.0 += p * r.dt;
                    m.1 += r.dt;
                }
            }
            if p > peak.1 {
                peak = (s.time(), p);
            }
            if arrival.is_none() && front(&s) >= 1.61 - dx {
                arrival = Some(s.time());
            }
            if s.time() >= t_next - 1e-9 {
                let nu_t = s.particles().nu_t.iter().copied().fold(0.0, Real::max);
                rows.push((s.time(), front(&s), p, nu_t));
                t_next += 0.05;
            }
        }
        println!(
            "{turbulence:?} dx = {dx}: {} steps in {:.0} s; front at the far wall at {:?} s; \
             sensor 1 peak {:.0} Pa at {:.3} s",
            s.steps(),
            started.elapsed().as_secs_f64(),
            arrival,
            peak.1,
            peak.0
        );
        for (w, m) in windows.iter().zip(&means) {
            if m.1 > 0.0 {
                println!(
                    "  mean P1 over ({:.2}, {:.2}] s: {:.0} Pa",
                    w.0,
                    w.1,
                    m.0 / m.1
                );
            }
        }
        for (t, x, p, nu) in &rows {
            println!("  t = {t:.3} s  front {x:.3} m  P1 {p:8.1} Pa  max nu_T {nu:.2e} m^2/s");
        }
        runs.push((rows, peak, arrival));
    }
}

/// (5, C face) `MdbcParams::turbulence` out of its enum is an invalid argument, a non-positive
/// initial k or eps an invalid parameter, each with a message naming the field; the model runs
/// through the C interface.
#[test]
fn the_c_interface_refuses_bad_turbulence_fields_and_runs_the_model() {
    use mdbc_isph::ffi::geometry::*;
    use mdbc_isph::ffi::params::*;
    use mdbc_isph::ffi::solver::*;
    use mdbc_isph::ffi::status::*;
    use std::ffi::{c_char, CStr};
    use std::ptr::null_mut;

    let message = || {
        let mut len = 0usize;
        let mut buf = vec![0 as c_char; 1024];
        let s = unsafe { mdbc_last_error_message(buf.as_mut_ptr(), buf.len(), &mut len) };
        assert_eq!(s, MdbcStatus::Ok);
        unsafe { CStr::from_ptr(buf.as_ptr()) }
            .to_str()
            .unwrap()
            .to_string()
    };
    let mut g = null_mut();
    assert_eq!(unsafe { mdbc_geometry_new(&mut g) }, MdbcStatus::Ok);
    let pts = [0.0, 0.5, 0.0, 0.0, 1.0, 0.0, 1.0, 0.5];
    let st = unsafe {
        mdbc_geometry_add_wall(
            g,
            pts.as_ptr(),
            4,
            0,
            MdbcFluidSide::Left as i32,
            MdbcWallCondition::NoSlip as i32,
            MdbcWallMotion::Fixed as i32,
            1,
        )
    };
    assert_eq!(st, MdbcStatus::Ok);
    assert_eq!(
        unsafe { mdbc_geometry_add_fluid_rectangle(g, 0.0, 0.0, 0.4, 0.3) },
        MdbcStatus::Ok
    );
    let params = || {
        let mut p = std::mem::MaybeUninit::<MdbcParams>::uninit();
        assert_eq!(unsafe { mdbc_params_init(p.as_mut_ptr()) }, MdbcStatus::Ok);
        let mut p = unsafe { p.assume_init() };
        p.dx = 0.05;
        p
    };
    type Case = (fn(&mut MdbcParams), MdbcStatus, &'static str);
    let cases: [Case; 4] = [
        (
            |p| p.turbulence = 2,
            MdbcStatus::InvalidArgument,
            "turbulence",
        ),
        (
            |p| p.turbulence = -1,
            MdbcStatus::InvalidArgument,
            "MDBC_TURBULENCE_K_EPSILON",
        ),
        (
            |p| p.turbulence_k0 = 0.0,
            MdbcStatus::InvalidParameter,
            "turbulence_k0",
        ),
        (
            |p| p.turbulence_eps0 = f64::NAN,
            MdbcStatus::InvalidParameter,
            "turbulence_eps0",
        ),
    ];
    for (change, status, needle) in cases {
        let mut p = params();
        change(&mut p);
        let mut s = null_mut();
        assert_eq!(unsafe { mdbc_solver_new(&p, g, &mut s) }, status);
        assert!(s.is_null());
        let m = message();
        assert!(m.contains(needle), "{m:?} should name {needle:?}");
    }
    let mut p = params();
    assert_eq!(p.turbulence, MdbcTurbulence::Laminar as i32);
    p.turbulence = MdbcTurbulence::KEpsilon as i32;
    let mut s = null_mut();
    assert_eq!(unsafe { mdbc_solver_new(&p, g, &mut s) }, MdbcStatus::Ok);
    let mut report = std::mem::MaybeUninit::<MdbcStepReport>::uninit();
    for _ in 0..3 {
        assert_eq!(
            unsafe { mdbc_solver_step(s, report.as_mut_ptr()) },
            MdbcStatus::Ok
        );
    }
    unsafe {
        mdbc_solver_free(s);
        mdbc_geometry_free(g);
    }
}

/// Frames: with the model on, the VTK frame carries `k`, `eps` and `nu_T` per particle (0 on
/// dummies); laminar frames have no such arrays.
#[test]
fn vtk_frames_carry_the_turbulence_fields() {
    let mut s = dambreak(0.05, Turbulence::KEpsilon);
    s.step().unwrap();
    let f = s.fields();
    assert_eq!(f.k.len(), f.position.len());
    let t = s.turbulence_fields().unwrap();
    let fluid_k: Vec<Real> =
        f.k.iter()
            .zip(&f.kind)
            .filter(|(_, &kind)| kind == 0)
            .map(|(k, _)| *k)
            .collect();
    assert_eq!(fluid_k, t.k);
    let mut xml = Vec::new();
    mdbc_isph::output::vtk::write_vtp(&mut xml, s.time(), &f).unwrap();
    let xml = String::from_utf8(xml).unwrap();
    for name in ["k", "eps", "nu_T"] {
        assert!(xml.contains(&format!("Name=\"{name}\"")), "{name}");
    }
    let laminar = dambreak(0.05, Turbulence::Laminar).fields();
    assert!(laminar.k.is_empty());
    let mut xml = Vec::new();
    mdbc_isph::output::vtk::write_vtp(&mut xml, 0.0, &laminar).unwrap();
    assert!(!String::from_utf8(xml).unwrap().contains("Name=\"nu_T\""));
}
