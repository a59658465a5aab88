//! Linear wave-maker theory (paper Eq. 24-26) and the paddle motions of case files.

use mdbc_isph::case::Case;
use mdbc_isph::waves::{
    angular_frequency, group_velocity, madsen_second_order, piston_stroke, stokes_second_harmonic,
    wave_number, PaddleSeries, PistonWaveMaker, G, MADSEN_URSELL_LIMIT,
};
use mdbc_isph::Solver;

#[test]
fn paper_wave_trains_by_hand() {
    // Section 4.2, d = 0.5 m. By hand: k = 2 pi / L, omega = sqrt(g k tanh(k d)), T = 2 pi /
    // omega; S = H (sinh 2kd + 2kd) / (2 (cosh 2kd - 1)). For L = 1.5 m: k = 4.18879,
    // tanh(2.0944) = 0.97002, omega = 6.31394, T = 0.99515 s; 2kd = 4.18879,
    // sinh = 32.9723, cosh = 32.9875, S = 0.05 x 37.1611 / 63.9750 = 0.029044 m.
    // The issue's figures are T = 0.9951 s, S = 0.0290 m and T = 1.5688 s, S = 0.0976 m.
    let first = PistonWaveMaker::from_wavelength(0.05, 1.5, 0.5, 0.0, G).unwrap();
    assert!((first.period() - 0.9951).abs() < 5e-5, "{}", first.period());
    assert!((first.stroke - 0.0290).abs() < 5e-5, "{}", first.stroke);
    let second = PistonWaveMaker::from_wavelength(0.1, 3.0, 0.5, 0.0, G).unwrap();
    assert!(
        (second.period() - 1.5688).abs() < 5e-5,
        "{}",
        second.period()
    );
    assert!((second.stroke - 0.0976).abs() < 5e-5, "{}", second.stroke);
    // The printed Eq. 25 (denominator 2 cosh(2kd) - 1) would give 0.0286 m and 0.0841 m.
    let x = 2.0 * first.k * 0.5;
    let printed = 0.05 * (x.sinh() + x) / (2.0 * x.cosh() - 1.0);
    assert!((printed - 0.0286).abs() < 5e-5 && (first.stroke - printed).abs() > 3e-4);
}

#[test]
fn breakwater_wavelengths_by_hand() {
    // Section 4.3: T = 1.3 s gives L = 1.879 m at d = 0.266 m and 1.965 m at d = 0.300 m (the
    // paper's figures, three digits). Our roots: 1.8774 and 1.9637 m.
    for (d, l) in [(0.266, 1.879), (0.300, 1.965)] {
        let k = wave_number(1.3, d, G).unwrap();
        let wavelength = 2.0 * std::f64::consts::PI / k;
        assert!((wavelength - l).abs() < 2.5e-3, "d = {d}: {wavelength}");
        // The root satisfies the dispersion relation to rounding.
        let omega = angular_frequency(k, d, G);
        assert!((omega - 2.0 * std::f64::consts::PI / 1.3).abs() < 1e-12);
    }
}

#[test]
fn dispersion_limits() {
    // Deep water (k d >> 1): omega^2 = g k, L = g T^2 / (2 pi). Shallow water (k d << 1):
    // c = sqrt(g d), L = T sqrt(g d).
    let t = 1.0;
    let deep = 2.0 * std::f64::consts::PI / wave_number(t, 100.0, G).unwrap();
    assert!((deep - G * t * t / (2.0 * std::f64::consts::PI)).abs() < 1e-9);
    let d = 0.01;
    let shallow = 2.0 * std::f64::consts::PI / wave_number(60.0, d, G).unwrap();
    assert!(
        (shallow / (60.0 * (G * d).sqrt()) - 1.0).abs() < 1e-5,
        "{shallow}"
    );
    // Group velocity: half the phase speed in deep water, the phase speed sqrt(g d) in shallow.
    let k = wave_number(t, 100.0, G).unwrap();
    let c = angular_frequency(k, 100.0, G) / k;
    assert!((group_velocity(k, 100.0, G) / (0.5 * c) - 1.0).abs() < 1e-12);
    let k = wave_number(60.0, d, G).unwrap();
    assert!((group_velocity(k, d, G) / (G * d).sqrt() - 1.0).abs() < 1e-5);
    // Shallow-water transfer function: H / S -> k d.
    let k = 1e-3;
    assert!((0.01 / piston_stroke(0.01, k, 1.0) / (k * 1.0) - 1.0).abs() < 1e-5);
    for bad in [0.0, -1.0, f64::NAN, f64::INFINITY] {
        assert!(wave_number(bad, 1.0, G).is_err());
        assert!(wave_number(1.0, bad, G).is_err());
    }
}

/// Central differences of the paddle's displacement against its velocity through and after a
/// 2.6 s ramp, to the difference's truncation error (h^2 |x'''| / 6, below 1e-8 m/s at
/// h = 1e-4 s for these waves).
fn velocity_is_the_derivative(m: &PistonWaveMaker) {
    for t in [0.05, 0.4, 1.3, 2.0, 2.59, 2.61, 3.7, 8.0] {
        let h = 1e-4;
        let fd = (m.displacement(t + h) - m.displacement(t - h)) / (2.0 * h);
        assert!(
            (fd - m.velocity(t)).abs() < 1e-7,
            "t = {t}: {fd} vs {}",
            m.velocity(t)
        );
    }
}

#[test]
fn piston_velocity_is_the_derivative_of_its_displacement() {
    let m = PistonWaveMaker::from_period(0.1, 1.3, 0.3, 2.6, G).unwrap();
    velocity_is_the_derivative(&m);
    assert_eq!(m.velocity(0.0), 0.0);
    assert_eq!(m.displacement(0.0), 0.0);
    // After the ramp the paddle sweeps its full stroke S in each period.
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for i in 0..=2000 {
        let x = m.displacement(5.0 + 1.3 * i as f64 / 2000.0);
        lo = lo.min(x);
        hi = hi.max(x);
    }
    assert!(
        (hi - lo - m.stroke).abs() < 1e-6 * m.stroke,
        "{} vs {}",
        hi - lo,
        m.stroke
    );
    // ... between its rest position and S in front of it, as Eq. 24 without a ramp; during the
    // ramp it never goes behind its rest position (where the flume's floor ends).
    assert!(lo.abs() < 1e-6 * m.stroke && (hi - m.stroke).abs() < 1e-6 * m.stroke);
    for i in 0..=2600 {
        let t = i as f64 * 1e-3;
        assert!(m.displacement(t) >= 0.0, "t = {t}: {}", m.displacement(t));
    }
}

#[test]
fn madsen_second_order_by_hand() {
    // A2 = H^2 / (32 d) (3 cosh kd / sinh^3 kd - 2 / m1), m1 = H / S. By hand for the paper's
    // second wave train (H = 0.1 m, L = 3 m, d = 0.5 m): kd = 1.04720, cosh = 1.60029,
    // sinh = 1.24937, 3 cosh / sinh^3 = 2.46178; cosh 2kd = 4.12184, sinh 2kd = 3.99869,
    // m1 = 2 (4.12184 - 1) / (3.99869 + 2.09440) = 1.02471, 2 / m1 = 1.95176;
    // A2 = 0.01 / 16 x 0.51002 = 3.1876e-4 m. For the first (H = 0.05 m, L = 1.5 m):
    // kd = 2.09440, 3 cosh / sinh^3 = 0.19340, m1 = 1.72149, 2 / m1 = 1.16178,
    // A2 = 0.0025 / 16 x (-0.96838) = -1.5131e-4 m (deeper water: the opposite phase).
    let cases = [
        (
            PistonWaveMaker::from_wavelength(0.1, 3.0, 0.5, 0.0, G).unwrap(),
            3.1876e-4,
        ),
        (
            PistonWaveMaker::from_wavelength(0.05, 1.5, 0.5, 0.0, G).unwrap(),
            -1.5131e-4,
        ),
    ];
    for (m, by_hand) in cases {
        let a2 = madsen_second_order(m.height, m.k, m.depth);
        // Five digits by hand.
        assert!((a2 / by_hand - 1.0).abs() < 2e-4, "{a2} vs {by_hand}");
        let second = m.with_second_order().unwrap();
        assert_eq!(second.second_order, a2);
        assert_eq!((second.stroke, second.k), (m.stroke, m.k));
        assert_eq!(m.second_order, 0.0);
    }
}

#[test]
fn second_order_limits_and_validity() {
    // Shallow water (kd -> 0): 3 cosh / sinh^3 ~ 3 / (kd)^3 dominates 2 / m1 ~ 2 / (kd), so
    // A2 -> 3 H^2 / (32 k^3 d^4). Deep water: the first term vanishes and m1 -> 2, so
    // A2 -> -H^2 / (32 d), itself vanishing as 1 / d.
    let (h, k, d): (f64, f64, f64) = (0.01, 0.01, 1.0);
    let shallow = 3.0 * h * h / (32.0 * k.powi(3) * d.powi(4));
    assert!((madsen_second_order(h, k, d) / shallow - 1.0).abs() < 1e-3);
    let deep = madsen_second_order(0.1, 2.0, 20.0);
    assert!((deep / (-0.01 / 640.0) - 1.0).abs() < 1e-9, "{deep}");
    // Stokes's bound harmonic: deep water k H^2 / 8; the paper's second train (kd = 1.0472) by
    // hand: k H^2 / 16 = 1.30900e-3, cosh kd (2 + cosh 2kd) / sinh^3 kd = 1.60029 x 6.12184 /
    // 1.95015 = 5.02355, a2 = 6.5758e-3 m (the 6.6 mm bound of docs/VALIDATION.md).
    assert!((stokes_second_harmonic(0.1, 2.0, 20.0) / (2.0 * 0.01 / 8.0) - 1.0).abs() < 1e-12);
    let m = PistonWaveMaker::from_wavelength(0.1, 3.0, 0.5, 0.0, G).unwrap();
    assert!((stokes_second_harmonic(m.height, m.k, m.depth) / 6.5758e-3 - 1.0).abs() < 2e-4);
    // Madsen's theory needs H L^2 / d^3 < 8 pi^2 / 3 = 26.32: 0.1 x 9 / 0.125 = 7.2 passes;
    // L = 6 m gives 28.8 and is refused with the bound in the message.
    assert!((MADSEN_URSELL_LIMIT - 26.3189).abs() < 1e-4);
    let long = PistonWaveMaker::from_wavelength(0.1, 6.0, 0.5, 0.0, G).unwrap();
    let e = long.with_second_order().unwrap_err().to_string();
    assert!(e.contains("8 pi^2 / 3") && e.contains("28.80"), "{e}");
}

#[test]
fn second_order_paddle_motion_is_consistent() {
    // The d = 0.266 m breakwater's waves, with a 2.6 s ramp. By hand (T = 1.3 s,
    // L = 1.8774 m): kd = 0.89024, 3 cosh / sinh^3 = 4.11234, m1 = 0.87961, 2 / m1 = 2.27373,
    // A2 = 0.01 / (32 x 0.266) x 1.83861 = 2.1600e-3 m.
    let linear = PistonWaveMaker::from_period(0.1, 1.3, 0.266, 2.6, G).unwrap();
    let m = linear.with_second_order().unwrap();
    assert!(
        (m.second_order / 2.1600e-3 - 1.0).abs() < 2e-4,
        "{}",
        m.second_order
    );
    velocity_is_the_derivative(&m);
    // After the ramp the displacement is the linear one less A2 sin(2 omega t).
    for t in [3.0, 4.321, 7.7] {
        let extra = m.displacement(t) - linear.displacement(t);
        let expected = -m.second_order * (2.0 * m.omega * t).sin();
        assert!((extra - expected).abs() < 1e-15, "t = {t}");
    }
    // ... and goes behind its rest position, by at most 4 A2^2 / S (0.16 mm).
    let back = (0..=13000)
        .map(|i| m.displacement(3.0 + 1e-4 * i as f64))
        .fold(f64::INFINITY, f64::min);
    let bound = 4.0 * m.second_order.powi(2) / m.stroke;
    assert!(
        back < 0.0 && -back <= bound * (1.0 + 1e-6),
        "{back} vs {bound}"
    );
}

#[test]
fn paddle_series_velocity_is_the_slope() {
    let p = PaddleSeries::new(vec![0.0, 1.0, 3.0], vec![0.0, 0.2, -0.2]).unwrap();
    assert_eq!(p.velocity(-1.0), 0.0);
    assert!((p.velocity(0.5) - 0.2).abs() < 1e-15);
    assert!((p.velocity(2.0) + 0.2).abs() < 1e-15);
    assert_eq!(p.velocity(3.5), 0.0);
    assert!((p.position(2.0) - 0.0).abs() < 1e-15);
    assert!(PaddleSeries::new(vec![0.0], vec![0.0]).is_err());
    assert!(PaddleSeries::new(vec![0.0, 0.0], vec![0.0, 1.0]).is_err());
    assert!(PaddleSeries::new(vec![0.0, 1.0], vec![0.0]).is_err());
    assert!(PaddleSeries::new(vec![0.0, f64::NAN], vec![0.0, 1.0]).is_err());
}

const FLUME: &str = r#"
t_end = 0.5
[parameters]
dx = 0.05
[[walls]]
id = 1
points = [[0.0, 0.0], [3.0, 0.0], [3.0, 0.8]]
fluid_side = "left"
[[walls]]
id = 2
points = [[0.0, 0.8], [0.0, 0.0]]
fluid_side = "left"
[[fluid]]
type = "rectangle"
min = [0.0, 0.0]
max = [3.0, 0.5]
"#;

#[test]
fn piston_case_moves_the_paddle_as_linear_theory_says() {
    let text = format!(
        "{FLUME}[[motions]]\ntype = \"piston\"\nwall = 2\nwave_height = 0.05\nwavelength = 1.5\n\
         depth = 0.5\nramp = 1.0\n"
    );
    let case = Case::parse(&text, "flume.toml").unwrap();
    let maker = case.motions[0].piston().unwrap().unwrap();
    assert!((maker.stroke - 0.0290).abs() < 5e-5);
    let mut solver = Solver::new(case.parameters().unwrap(), &case.geometry()).unwrap();
    let nf = solver.particles().n_fluid;
    let b = solver.boundary();
    let paddle: Vec<usize> = (0..solver.particles().n_dummy())
        .filter(|&d| b.walls[b.wall_of[d]].id == 2)
        .collect();
    assert!(!paddle.is_empty());
    let start: Vec<f64> = paddle
        .iter()
        .map(|&d| solver.particles().position[nf + d].x)
        .collect();
    let x0 = start[0];
    while solver.time() < 0.5 {
        let v = case.motions[0].velocity(solver.time());
        solver.set_wall_velocity(2, v).unwrap();
        solver.step().unwrap();
    }
    // The wall moves with the velocity at the start of each step (explicit Euler on a smooth
    // motion): its displacement matches the exact integral to O(dt) of the total, here below
    // 2 % of it (dt ~ 1e-3 s, the motion accelerating over the 1 s ramp).
    let moved = solver.particles().position[nf + paddle[0]].x - x0;
    let exact = maker.displacement(solver.time());
    assert!(exact > 1e-4, "{exact}");
    assert!(
        (moved - exact).abs() < 0.02 * exact,
        "moved {moved}, theory {exact}"
    );
    // Every dummy of the paddle moved by the same amount (a rigid wall).
    for (&d, x_start) in paddle.iter().zip(&start) {
        let x = solver.particles().position[nf + d].x;
        assert!(
            (x - x_start - moved).abs() < 1e-12,
            "paddle dummy {d} at {x}"
        );
    }
}

#[test]
fn a_second_order_piston_case_moves_the_paddle_by_madsen() {
    // `order = 2` in a case file: the wave maker carries Madsen's amplitude and the wall's
    // velocity is that maker's, along the stroke's direction; `order = 1` (the default) is the
    // linear maker.
    let motion = |order: &str| {
        format!(
            "{FLUME}[[motions]]\ntype = \"piston\"\nwall = 2\nwave_height = 0.1\nwavelength = 3.0\n\
             depth = 0.5\nramp = 1.0\n{order}"
        )
    };
    let linear = Case::parse(&motion(""), "o1.toml").unwrap();
    let second = Case::parse(&motion("order = 2\n"), "o2.toml").unwrap();
    let m1 = linear.motions[0].piston().unwrap().unwrap();
    let m2 = second.motions[0].piston().unwrap().unwrap();
    assert_eq!(m1.second_order, 0.0);
    assert_eq!(m2, m1.with_second_order().unwrap());
    for t in [0.3, 0.9, 1.7, 2.2] {
        let v = second.motions[0].velocity(t);
        assert_eq!((v.x, v.y), (m2.velocity(t), 0.0), "t = {t}");
        // After the ramp the second-order velocity differs from the linear one by
        // -2 omega A2 cos(2 omega t), up to 4.0 mm/s here.
        if t > 1.0 {
            let dv = v.x - linear.motions[0].velocity(t).x;
            let expected = -2.0 * m2.omega * m2.second_order * (2.0 * m2.omega * t).cos();
            assert!((dv - expected).abs() < 1e-15, "t = {t}: {dv} vs {expected}");
        }
    }
}

#[test]
fn bad_piston_and_paddle_inputs_name_the_key() {
    let cases = [
        (
            "type = \"piston\"\nwall = 2\nwave_height = 0.05\ndepth = 0.5\n",
            "motions.0.wave_height",
            "exactly one",
        ),
        (
            "type = \"piston\"\nwall = 2\nwave_height = 0.05\ndepth = 0.5\nwavelength = 1.5\nperiod = 1.0\n",
            "motions.0.wave_height",
            "exactly one",
        ),
        (
            "type = \"piston\"\nwall = 2\nwave_height = -0.05\ndepth = 0.5\nwavelength = 1.5\n",
            "motions.0.wave_height",
            "wave height",
        ),
        (
            "type = \"piston\"\nwall = 2\nwave_height = 0.05\ndepth = 0.5\nperiod = 1.0\ndirection = [0.0, 0.0]\n",
            "motions.0.direction",
            "non-zero",
        ),
        (
            "type = \"piston\"\nwall = 2\nwave_height = 0.05\ndepth = 0.5\nperiod = 1.0\norder = 3\n",
            "motions.0.order",
            "1 (linear) or 2",
        ),
        (
            "type = \"piston\"\nwall = 2\nwave_height = 0.1\ndepth = 0.5\nwavelength = 6.0\norder = 2\n",
            "motions.0.wave_height",
            "8 pi^2 / 3",
        ),
        (
            "type = \"paddle\"\nwall = 2\nt = [0.0, 1.0, 1.0]\nx = [0.0, 0.1, 0.2]\n",
            "motions.0.x",
            "increase",
        ),
    ];
    for (motion, key, words) in cases {
        let text = format!("{FLUME}[[motions]]\n{motion}");
        let e = Case::parse(&text, "bad.toml").unwrap_err();
        let msg = e.to_string();
        assert!(msg.contains(words), "{motion}: {msg}");
        assert_eq!(e.key.as_deref(), Some(key), "{motion}: {msg}");
    }
}

#[test]
fn damping_factor_is_a_rate() {
    use mdbc_isph::solver::damping_factor;
    // Eq. 27: f = 1 - exp(-alpha |x - end|); zero at the end, near 1 far from it.
    assert_eq!(damping_factor(18.0, 18.0, 2.0, 1.0), 0.0);
    let f = damping_factor(16.5, 18.0, 2.0, 1.0);
    assert!((f - (1.0 - (-3.0f64).exp())).abs() < 1e-15, "{f}");
    // Two half steps damp as one whole step (f^a f^b = f^(a+b)), so the damping over a time
    // does not depend on how it is cut into steps.
    for x in [16.6, 17.0, 17.5, 17.99] {
        let whole = damping_factor(x, 18.0, 2.0, 2.0);
        let half = damping_factor(x, 18.0, 2.0, 1.0);
        assert!(
            (half * half - whole).abs() <= 1e-15 * whole.max(1e-300),
            "x = {x}"
        );
    }
}

#[test]
fn damping_zone_scales_the_velocity_by_the_factor_and_nothing_else() {
    // The same state stepped with and without a damping zone over the far half of the dam-break
    // tank (shifting off, so that damping is the last change to the velocity): every fluid
    // particle in the zone ends the step with exactly the undamped velocity times
    // f^(dt / reference_dt); every other particle and every position is unchanged.
    use mdbc_isph::geometry::presets;
    use mdbc_isph::solver::damping_factor;
    use mdbc_isph::Parameters;
    let base = Parameters {
        dx: 0.02,
        shift_coefficient: 0.0,
        shift_velocity_coefficient: 0.0,
        ..Parameters::default()
    };
    let damped = Parameters {
        damping_zone_start: 0.8,
        damping_zone_end: 1.61,
        damping_alpha: 2.0,
        damping_reference_dt: 1e-3,
        ..base.clone()
    };
    let geometry = presets::lobovsky_tank();
    let mut a = Solver::new(base.clone(), &geometry).unwrap();
    while a.time() < 0.45 {
        a.step().unwrap();
    }
    let state = a.checkpoint_state();
    let mut b = Solver::new(damped.clone(), &geometry).unwrap();
    let mut s = state.clone();
    s.parameters = damped.clone();
    b.restore_state(s).unwrap();
    let dt = 5e-4;
    a.step_with(dt).unwrap();
    b.step_with(dt).unwrap();
    let (pa, pb) = (a.particles(), b.particles());
    let mut in_zone = 0;
    for i in 0..pa.n_fluid {
        assert_eq!(pa.position[i], pb.position[i]);
        let x = pb.position[i].x;
        let expected = if (0.8..=1.61).contains(&x) {
            in_zone += 1;
            pa.velocity[i] * damping_factor(x, 1.61, 2.0, dt / 1e-3)
        } else {
            pa.velocity[i]
        };
        assert_eq!(pb.velocity[i], expected, "particle {i} at x = {x}");
    }
    // The front has passed x = 0.8 m by t = 0.45 s (it reaches the far wall at 0.43 s).
    assert!(in_zone > 20, "{in_zone} particles in the zone");
}

#[test]
fn bad_damping_parameters_are_refused() {
    use mdbc_isph::Parameters;
    for (p, name) in [
        (
            Parameters {
                damping_alpha: 0.0,
                ..Parameters::default()
            },
            "damping_alpha",
        ),
        (
            Parameters {
                damping_reference_dt: -1e-4,
                ..Parameters::default()
            },
            "damping_reference_dt",
        ),
        (
            Parameters {
                damping_zone_end: f64::NAN,
                ..Parameters::default()
            },
            "damping_zone_end",
        ),
    ] {
        let e = p.validate().unwrap_err();
        assert_eq!(e.name, name, "{e}");
    }
}

fn shipped(name: &str) -> (Case, String) {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("cases")
        .join(name);
    let text = std::fs::read_to_string(&path).unwrap();
    (Case::parse(&text, name).unwrap(), text)
}

#[test]
fn shipped_wave_cases_parse_with_the_paper_values() {
    for (file, period, stroke) in [
        ("wave_train_h005.toml", 0.9951, 0.0290),
        ("wave_train_h010.toml", 1.5688, 0.0976),
    ] {
        let (case, _) = shipped(file);
        let m = case.motions[0].piston().unwrap().unwrap();
        assert!((m.period() - period).abs() < 5e-5, "{file}");
        assert!((m.stroke - stroke).abs() < 5e-5, "{file}");
        let p = case.parameters().unwrap();
        assert_eq!(
            (p.dx, p.damping_zone_end, p.damping_alpha),
            (0.025, 18.0, 2.0)
        );
        // The damping zone spans the last wavelength.
        assert!((p.damping_zone_end - p.damping_zone_start - m.wavelength()).abs() < 1e-9);
    }
    for (file, depth, wavelength) in [
        ("breakwater_d0266.toml", 0.266, 1.877),
        ("breakwater_d0300.toml", 0.300, 1.964),
    ] {
        let (case, _) = shipped(file);
        // The same walls and water as the preset the geometry tests check.
        let g = case.geometry();
        let preset = mdbc_isph::geometry::presets::didier_breakwater(depth);
        for (a, b) in g.walls.iter().zip(&preset.walls) {
            assert_eq!(a.points.len(), b.points.len(), "{file}");
            for (p, q) in a.points.iter().zip(&b.points) {
                assert!((p - q).norm() < 1e-12, "{file}: {p:?} vs {q:?}");
            }
        }
        assert_eq!(g.fluid_regions, preset.fluid_regions, "{file}");
        let m = case.motions[0].piston().unwrap().unwrap();
        assert!(
            (m.wavelength() - wavelength).abs() < 1e-3,
            "{file}: {}",
            m.wavelength()
        );
        assert!((m.period() - 1.3).abs() < 1e-12);
        let sensors: Vec<_> = case
            .probes
            .iter()
            .filter(|p| p.name().starts_with('S'))
            .collect();
        assert_eq!(sensors.len(), 6, "{file}");
    }
}

#[test]
fn coarse_breakwater_runs_a_second_with_the_paddle_moving() {
    // The d = 0.266 m breakwater at dx = 20 mm for 1 s: the paddle ramps up and every corner
    // kind of the geometry (the right angles at the paddle foot and the wall foot, the obtuse
    // toe, the convex crest) is under water. The run must finish with no step failure, and the
    // water at the wall, which the first waves reach only after about 2.5 s (toe 3.62 m away at
    // c = L / T = 1.44 m/s), must read hydrostatic pressure on average: at S1, 0.0575 m below
    // the surface, rho g (0.0575 - dx/2) = 466 Pa, the surface row carrying p = 0 (as in still
    // water). The mean over the last half second within 25 %: the layer over the berm is four
    // particles thick at this dx and sloshes from the start, single samples swing between 195
    // and 709 Pa.
    let (mut case, text) = shipped("breakwater_d0266.toml");
    case.parameters.dx = 0.02;
    case.t_end = 1.0;
    case.output.frame_interval = 1.0;
    let dir = std::env::temp_dir().join(format!("mdbc-breakwater-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let outcome = mdbc_isph::case::run::Run::start(&case, &text, &dir)
        .unwrap()
        .run(|_| {})
        .unwrap();
    assert_eq!(outcome.failure, None);
    let log = std::fs::read_to_string(dir.join("probes.csv")).unwrap();
    let header: Vec<&str> = log.lines().next().unwrap().split(',').collect();
    let s1 = header.iter().position(|h| *h == "S1").unwrap();
    let rows: Vec<Vec<f64>> = log
        .lines()
        .skip(1)
        .map(|l| {
            l.split(',')
                .map(|c| mdbc_isph::output::csv::parse_value(c).unwrap())
                .collect()
        })
        .collect();
    let late: Vec<f64> = rows.iter().filter(|r| r[0] >= 0.5).map(|r| r[s1]).collect();
    assert!(late.len() > 100 && late.iter().all(|p| p.is_finite()));
    let mean = late.iter().sum::<f64>() / late.len() as f64;
    let expected = 1000.0 * 9.81 * (0.0575 - 0.01);
    assert!(
        (mean - expected).abs() < 0.25 * expected,
        "S1 mean {mean} Pa against {expected} Pa"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn velocity_probe_reads_the_fluid_velocity() {
    // At rest the probe reads zero; next to a paddle pushing at a constant 0.05 m/s for 0.3 s
    // the water moves with it: the probe 1.5 spacings from the paddle face, half-way down,
    // reads a positive u of the order of the paddle's speed (between 0.3 and 1.5 times it; the
    // water further out moves less, and the kernel average reaches 2.6 dx), and v stays small
    // against it.
    let text = format!(
        "{FLUME}[[motions]]\ntype = \"constant\"\nwall = 2\nvelocity = [0.05, 0.0]\n\
         [[probes]]\nname = \"u\"\ntype = \"velocity\"\npoint = [0.075, 0.25]\ncomponent = \"x\"\n\
         [[probes]]\nname = \"v\"\ntype = \"velocity\"\npoint = [0.075, 0.25]\ncomponent = \"y\"\n"
    );
    let case = Case::parse(&text, "flume.toml").unwrap();
    let mut solver = Solver::new(case.parameters().unwrap(), &case.geometry()).unwrap();
    let probes =
        mdbc_isph::probes::ProbeSet::new(&solver, &case.geometry().walls, case.probes()).unwrap();
    let before = probes.sample(&solver);
    assert!(
        before[0].abs() < 1e-9 && before[1].abs() < 1e-9,
        "{before:?}"
    );
    while solver.time() < 0.3 {
        solver
            .set_wall_velocity(2, case.motions[0].velocity(solver.time()))
            .unwrap();
        solver.step().unwrap();
    }
    let after = probes.sample(&solver);
    assert!(
        after[0] > 0.3 * 0.05 && after[0] < 1.5 * 0.05,
        "u = {} next to a paddle at 0.05 m/s",
        after[0]
    );
    assert!(after[1].abs() < 0.5 * after[0], "v = {}", after[1]);
}

#[test]
fn escaped_fluid_is_removed_and_counted_when_asked() {
    // Gravity pointing up in an open tank: the water falls out of the top. Without
    // `remove_escaped_fluid` the first particle to leave the domain ends the run (LeftDomain,
    // state unchanged); with it the particles that leave are removed and counted, the rest
    // carry on, their ids stay unique, and the fields (by id) still cover every particle left.
    use mdbc_isph::geometry::presets;
    use mdbc_isph::params::TimeStepping;
    use mdbc_isph::solver::StepError;
    use mdbc_isph::Parameters;
    let params = |remove| Parameters {
        dx: 0.02,
        gravity: mdbc_isph::math::Vector::new(0.0, 9.81),
        time_stepping: TimeStepping::Fixed(1e-3),
        remove_escaped_fluid: remove,
        ..Parameters::default()
    };
    let g = presets::still_tank(0.4, 0.2, 0.3);
    let mut strict = Solver::new(params(false), &g).unwrap();
    let nf0 = strict.particles().n_fluid;
    let failure = loop {
        match strict.step() {
            Ok(_) => assert!(strict.time() < 2.0, "nothing left the domain"),
            Err(e) => break e,
        }
    };
    assert!(matches!(failure, StepError::LeftDomain { .. }), "{failure}");
    assert_eq!(strict.particles().n_fluid, nf0);

    let mut lenient = Solver::new(params(true), &g).unwrap();
    let mut removed = 0;
    while lenient.time() < strict.time() + 0.2 {
        removed += lenient.step().unwrap().n_removed;
    }
    let p = lenient.particles();
    assert!(removed > 0);
    assert_eq!(p.n_fluid + removed, nf0);
    let mut ids = p.id.clone();
    ids.sort_unstable();
    ids.dedup();
    assert_eq!(ids.len(), p.len());
    let f = lenient.fields();
    assert_eq!(f.position.len(), p.len());
    assert_eq!(f.kind.iter().filter(|&&k| k == 0).count(), p.n_fluid);
    // A checkpoint after the removal (ids with gaps, fewer fluid particles than the case)
    // reads back and restores into a new solver of the case, which goes on bit for bit.
    use mdbc_isph::checkpoint::{self, Checkpoint};
    let bytes = checkpoint::encode(&Checkpoint::new(lenient.checkpoint_state()));
    let state = checkpoint::decode(&bytes).unwrap().state;
    let mut resumed = Solver::new(params(true), &g).unwrap();
    resumed.restore_state(state).unwrap();
    for _ in 0..5 {
        lenient.step().unwrap();
        resumed.step().unwrap();
    }
    let (a, b) = (lenient.particles(), resumed.particles());
    assert_eq!(a.id, b.id);
    assert!(a
        .position
        .iter()
        .zip(&b.position)
        .all(|(u, v)| u.x.to_bits() == v.x.to_bits() && u.y.to_bits() == v.y.to_bits()));
    // A state holding an id twice is refused.
    let mut twice = lenient.checkpoint_state();
    twice.particles.id[1] = twice.particles.id[0];
    let e = checkpoint::decode(&checkpoint::encode(&Checkpoint::new(twice))).unwrap_err();
    assert!(e.to_string().contains("inconsistent"), "{e}");
}

#[test]
fn a_case_run_carries_on_past_escaped_fluid_and_reports_it() {
    // The same upside-down tank as a case run with frames: the run completes, summary.json
    // counts the removed particles, and the last frame holds exactly the particles left.
    let text = r#"
t_end = 0.6
[parameters]
dx = 0.02
gravity = [0.0, 9.81]
remove_escaped_fluid = true
[[walls]]
id = 1
points = [[0.0, 0.3], [0.0, 0.0], [0.4, 0.0], [0.4, 0.3]]
fluid_side = "left"
[[fluid]]
type = "rectangle"
min = [0.0, 0.0]
max = [0.4, 0.2]
[output]
frame_interval = 0.1
"#;
    let case = Case::parse(text, "upside-down.toml").unwrap();
    let dir = std::env::temp_dir().join(format!("mdbc-escape-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let outcome = mdbc_isph::case::run::Run::start(&case, text, &dir)
        .unwrap()
        .run(|_| {})
        .unwrap();
    assert_eq!(outcome.failure, None);
    let particles = &outcome.summary["particles"];
    let removed = particles["fluid_removed"].as_u64().unwrap();
    let fluid = particles["fluid"].as_u64().unwrap();
    assert!(removed > 0, "{particles}");
    assert_eq!(fluid + removed, 200, "{particles}"); // 20 x 10 particles at the start
    let last = std::fs::read_dir(&dir)
        .unwrap()
        .filter_map(|e| e.ok().map(|e| e.file_name().into_string().unwrap()))
        .filter(|n| n.starts_with("frame_") && n.ends_with(".vtp"))
        .max()
        .unwrap();
    let vtp = std::fs::read_to_string(dir.join(last)).unwrap();
    let total = particles["total"].as_u64().unwrap();
    assert!(
        vtp.contains(&format!("NumberOfPoints=\"{total}\"")),
        "last frame does not hold {total} points"
    );
    let _ = std::fs::remove_dir_all(&dir);
}
