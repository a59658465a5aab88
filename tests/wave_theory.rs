//! Wave theory for the analysis of wave runs: the stream-function solution against Fenton's
//! published program output and linear theory, the gauge analysis on synthetic records, and
//! Goda's and Sainflou's wall pressures against hand arithmetic.

use mdbc_isph::validation::wave_train::PERIODIC_HARMONICS;
use mdbc_isph::waves::analysis::{
    fitted_period, goda_suzuki, harmonic_fit, periodic_fit, zero_up_crossing,
};
use mdbc_isph::waves::loads::{
    goda, goda_at_sensors, sainflou, sainflou_at_sensors, Breakwater, DIDIER_SENSOR_HEIGHTS,
};
use mdbc_isph::waves::stream_function::{max_height_ratio, CurrentCriterion, StreamFunctionWave};
use mdbc_isph::waves::wave_number;
use std::f64::consts::PI;

const G: f64 = 9.81;
const RHO: f64 = 1000.0;

fn close(a: f64, b: f64, tol: f64, what: &str) {
    assert!((a - b).abs() <= tol, "{what}: {a} vs {b} (tolerance {tol})");
}

/// Deterministic uniform noise in [-1, 1] (a 64-bit LCG), so the tests do not depend on a seed
/// source.
struct Noise(u64);
impl Noise {
    fn next(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((self.0 >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
    }
}

// ---------------------------------------------------------------------------------------------
// Stream function
// ---------------------------------------------------------------------------------------------

/// Fenton's FOURIER program (Fenton 1988; http://johndfenton.com/Steady-waves/Fourier.html), its
/// `Solution.res` for H/d = 0.375, T (g/d)^1/2 = 9.9045, Eulerian current 0, N = 8, as shipped in
/// erdc/proteus (`nonlinearWaves/Solution.res`): L/d = 9.7556, c/(gd)^1/2 = 0.9850,
/// Stokes current u2/(gd)^1/2 = 0.0165, Q/(g d^3)^1/2 = 0.9684, R/(gd) = 1.4901, and surface
/// coefficients E_j (scaled by k) whose sum with E_N halved, over kd = 2 pi / 9.7556, gives
/// the crest 0.2564 d above the mean level. A second file (dbarre5/tutorials,
/// `simulation_files/Solution.res`): H/d = 0.0971, T (g/d)^1/2 = 3.7971, Eulerian current 0:
/// L/d = 2.3152, c = 0.6097, u2 = 0.0019, R = 1.1859. The figures are printed to four decimals
/// and the inputs too, so 1.5e-4 allows for half a unit in the last place of each (the
/// sensitivity of L to the rounding of T is below one).
#[test]
fn stream_function_reproduces_fentons_fourier_program() {
    for n in [8, 16, 32] {
        let w =
            StreamFunctionWave::new(1.0, 0.375, 9.9045, 1.0, CurrentCriterion::Eulerian(0.0), n)
                .unwrap();
        close(w.wavelength, 9.7556, 1.5e-4, "L/d");
        close(w.celerity, 0.9850, 1.5e-4, "c");
        close(w.eulerian_current, 0.0, 1e-12, "c_E");
        close(w.mass_transport_velocity, 0.0165, 1.5e-4, "c_S");
        close(w.volume_flux, 0.9684, 1.5e-4, "Q");
        close(w.bernoulli, 1.4901, 1.5e-4, "R");
        close(w.crest_elevation(), 0.2564, 1.5e-4, "crest");
        close(
            w.crest_elevation() - w.trough_elevation(),
            0.375,
            1e-12,
            "H",
        );
        // "53% of the maximum of H/d = 0.707 for this length"
        close(w.fraction_of_max_height, 0.53, 0.005, "H / H_max");
        close(
            max_height_ratio(w.wavelength, 1.0),
            0.707,
            5e-4,
            "H_max / d",
        );

        let w =
            StreamFunctionWave::new(1.0, 0.0971, 3.7971, 1.0, CurrentCriterion::Eulerian(0.0), n)
                .unwrap();
        close(w.wavelength, 2.3152, 1.5e-4, "L/d");
        close(w.celerity, 0.6097, 1.5e-4, "c");
        close(w.mass_transport_velocity, 0.0019, 1.5e-4, "c_S");
        close(w.bernoulli, 1.1859, 1.5e-4, "R");
    }
}

/// The solution does not depend on the units: d = 0.375 m, g = 9.81 m/s² gives the
/// dimensionless results above scaled by d and (g d)^1/2.
#[test]
fn stream_function_is_dimensionally_consistent() {
    let d = 0.4;
    let t = 9.9045 * (d / G).sqrt();
    let w =
        StreamFunctionWave::new(d, 0.375 * d, t, G, CurrentCriterion::Eulerian(0.0), 16).unwrap();
    let v = (G * d).sqrt();
    close(w.wavelength / d, 9.7556, 1.5e-4, "L/d");
    close(w.celerity / v, 0.9850, 1.5e-4, "c");
    close(w.mass_transport_velocity / v, 0.0165, 1.5e-4, "c_S");
    close(w.wavelength, w.celerity * w.period, 1e-12, "L = c T");
}

/// At small steepness the first harmonics are those of linear (Airy) theory. Stokes'
/// expansion corrects the first-harmonic amplitudes and the dispersion relation at relative
/// order (ka)^2 (third order), with coefficients of order one at kd ~ 1.5, so `2 (kH)^2` bounds
/// the difference; the even harmonics are removed by taking half the difference between crest
/// and trough phases.
#[test]
fn small_waves_match_linear_theory() {
    let (d, t, h) = (0.5, 1.2, 0.002);
    let k_lin = wave_number(t, d, G).unwrap();
    let omega = 2.0 * PI / t;
    let a = 0.5 * h;
    let tol = 2.0 * (k_lin * h).powi(2); // 7.5e-5 (measured errors: 1e-5 and below)
    for current in [
        CurrentCriterion::Eulerian(0.0),
        CurrentCriterion::MassTransport(0.0),
    ] {
        let w = StreamFunctionWave::new(d, h, t, G, current, 16).unwrap();
        close(w.k / k_lin, 1.0, tol, "k / k_linear");
        let half_l = 0.5 * w.wavelength;
        for y in [0.1, 0.25, 0.45] {
            let u1 = 0.5 * (w.velocity(0.0, y, 0.0).0 - w.velocity(half_l, y, 0.0).0);
            let u_lin = a * omega * (k_lin * y).cosh() / (k_lin * d).sinh();
            close(u1 / u_lin, 1.0, tol, "u amplitude");
            // w = a omega sinh(ky) / sinh(kd) sin(kx - omega t): largest a quarter wave behind
            // the crest.
            let w1 = w.velocity(0.5 * half_l, y, 0.0).1;
            let w_lin = a * omega * (k_lin * y).sinh() / (k_lin * d).sinh();
            close(w1 / w_lin, 1.0, tol, "w amplitude");
            let p1 = 0.5
                * (w.excess_pressure(0.0, y, 0.0, RHO) - w.excess_pressure(half_l, y, 0.0, RHO));
            let p_lin = RHO * G * a * (k_lin * y).cosh() / (k_lin * d).cosh();
            close(p1 / p_lin, 1.0, tol, "excess pressure amplitude");
        }
        // Total pressure at the bed under the crest: hydrostatic plus the wave part.
        let p_bed = w.pressure(0.0, 0.0, 0.0, RHO);
        let expect = RHO * G * d + RHO * G * a / (k_lin * d).cosh();
        close(p_bed / expect, 1.0, 1e-4, "bed pressure");
    }
    // The return current of the closed flume balances the Stokes drift, whose depth mean is
    // the wave's mass flux over the depth: g H^2 / (8 c d) to relative order (kH)^2.
    let w = StreamFunctionWave::new(d, h, t, G, CurrentCriterion::MassTransport(0.0), 16).unwrap();
    let drift = G * h * h / (8.0 * w.celerity * d);
    close(-w.eulerian_current / drift, 1.0, 1e-2, "return current");
}

/// The free-surface conditions hold between the collocation nodes, where nothing forces them:
/// Bernoulli's pressure vanishes on the interpolated surface and the flow is tangent to it. For
/// the breakwater wave (H/d = 0.376, 57 % of breaking) the Fourier coefficients fall by about
/// a factor of 3 to 10 per order: at N = 24 the residuals, relative to the scales `rho g H` and
/// `c k H / 2`, are 5e-10 and 5e-9 (measured), at N = 16 3e-7 and 1e-6; 1e-7 separates a
/// converged solution from a truncated or wrong one.
#[test]
fn surface_conditions_hold_between_nodes() {
    let (d, h, t) = (0.266, 0.1, 1.3);
    let n = 24;
    let w = StreamFunctionWave::new(d, h, t, G, CurrentCriterion::MassTransport(0.0), n).unwrap();
    let l = w.wavelength;
    let mut worst_p: f64 = 0.0;
    let mut worst_kin: f64 = 0.0;
    for i in 0..(4 * n) {
        // Midway between nodes (X_m = m L / 2N) and across the whole wavelength.
        let x = (i as f64 + 0.5) * l / (2.0 * n as f64) - 0.5 * l;
        let t0 = 0.37;
        let xs = x + w.celerity * t0;
        let eta = w.surface_height(xs, t0);
        let p = w.pressure(xs, eta - 1e-12, t0, RHO);
        worst_p = worst_p.max(p.abs() / (RHO * G * h));
        let dx = 1e-5 * l;
        let slope = (w.surface_height(xs + dx, t0) - w.surface_height(xs - dx, t0)) / (2.0 * dx);
        let (u, vw) = w.velocity(xs, eta, t0);
        let kin = vw - (u - w.celerity) * slope;
        worst_kin = worst_kin.max(kin.abs() / (w.celerity * w.k * h / 2.0));
    }
    assert!(worst_p < 1e-7, "Bernoulli residual {worst_p:e}");
    assert!(worst_kin < 1e-7, "kinematic residual {worst_kin:e}");
    // The bed is a streamline.
    for i in 0..10 {
        let (_, vw) = w.velocity(0.1 * i as f64 * l, 0.0, 0.0);
        close(vw, 0.0, 1e-14, "w at the bed");
    }
    // The mean level is the still-water level.
    let m = 400;
    let mean: f64 = (0..m)
        .map(|i| w.elevation(i as f64 * l / m as f64, 0.0))
        .sum::<f64>()
        / m as f64;
    close(mean, 0.0, 1e-14, "mean level");
    // Dynamic pressure of Eq. 28 is zero at the surface and the excess over still water is the
    // total less rho g (d - y).
    let (xs, y) = (0.2, 0.1);
    let eta = w.surface_height(xs, 0.0);
    close(
        w.dynamic_pressure(xs, y, 0.0, RHO),
        w.pressure(xs, y, 0.0, RHO) - RHO * G * (eta - y),
        1e-9,
        "Eq. 28",
    );
    close(
        w.excess_pressure(xs, y, 0.0, RHO),
        w.pressure(xs, y, 0.0, RHO) - RHO * G * (d - y),
        1e-9,
        "excess pressure",
    );
    assert_eq!(w.pressure(xs, eta + 1e-6, 0.0, RHO), 0.0);
}

/// Mean of the depth-integrated flux at a fixed point over one period (trapezoidal rule in time,
/// exact for the periodic integrand; Simpson's rule in depth up to the surface).
fn mean_flux(w: &StreamFunctionWave, x: f64) -> f64 {
    let nt = 128;
    let ny = 400;
    let mut total = 0.0;
    for it in 0..nt {
        let t = it as f64 * w.period / nt as f64;
        let top = w.surface_height(x, t);
        let dy = top / ny as f64;
        let mut s = 0.0;
        for iy in 0..=ny {
            let c = if iy == 0 || iy == ny {
                1.0
            } else if iy % 2 == 1 {
                4.0
            } else {
                2.0
            };
            s += c * w.velocity(x, iy as f64 * dy, t).0;
        }
        total += s * dy / 3.0;
    }
    total / nt as f64
}

/// Stokes' second definition is the closed flume: no net flux at any section, carried by a
/// return current (negative mean Eulerian velocity below the troughs). Under the first, the
/// mean velocity below the troughs is zero and the net flux is c_S d. Quadrature errors are
/// below 1e-9 m²/s against fluxes of c d = 0.39 m²/s.
#[test]
fn current_criteria_give_zero_flux_or_zero_eulerian_current() {
    let (d, h, t) = (0.266, 0.1, 1.3);
    let w2 = StreamFunctionWave::new(d, h, t, G, CurrentCriterion::MassTransport(0.0), 24).unwrap();
    close(
        mean_flux(&w2, 0.3),
        0.0,
        1e-8,
        "net flux, second definition",
    );
    assert!(
        w2.eulerian_current < -0.02,
        "return current {}",
        w2.eulerian_current
    );
    let w1 = StreamFunctionWave::new(d, h, t, G, CurrentCriterion::Eulerian(0.0), 24).unwrap();
    close(
        mean_flux(&w1, 0.3),
        w1.mass_transport_velocity * d,
        1e-8,
        "net flux, first definition",
    );
    // Mean of u over a period at a point below the troughs (y = 0.1 m; trough at 0.23 m).
    for (w, expect) in [(&w1, 0.0), (&w2, w2.eulerian_current)] {
        let nt = 128;
        let mean_u: f64 = (0..nt)
            .map(|i| w.velocity(0.7, 0.1, i as f64 * t / nt as f64).0)
            .sum::<f64>()
            / nt as f64;
        close(mean_u, expect, 1e-12, "mean Eulerian velocity");
    }
    // The wave is slower in the return current. At a fixed period, omega = sigma(k) + k U gives
    // dc/dU = c / c_g (not 1: the wave number changes too); with the linear group velocity
    // c_g = c (1 + 2kh / sinh 2kh) / 2 at kh = 0.89, c / c_g = 1.25, and the shift
    // 1.25 x 0.029 = 0.036 m/s. 5 % covers the nonlinear change of c / c_g.
    assert!(w2.celerity < w1.celerity);
    let kh = w1.k * d;
    let c_over_cg = 2.0 / (1.0 + 2.0 * kh / (2.0 * kh).sinh());
    close(
        (w1.celerity - w2.celerity) / (-w2.eulerian_current * c_over_cg),
        1.0,
        0.05,
        "Doppler shift",
    );
    // A prescribed current is honoured.
    let w3 = StreamFunctionWave::new(d, h, t, G, CurrentCriterion::Eulerian(0.05), 16).unwrap();
    close(w3.eulerian_current, 0.05, 1e-12, "c_E");
    let w4 =
        StreamFunctionWave::new(d, h, t, G, CurrentCriterion::MassTransport(-0.02), 16).unwrap();
    close(w4.mass_transport_velocity, -0.02, 1e-12, "c_S");
}

/// A steep wave converges with the order: at T (g/d)^1/2 = 8 and 95 % of the breaking height at
/// the linear wavelength (92 % at its own, longer, wavelength) N = 24 and N = 40 agree on L to
/// 5e-7 of itself and on the crest to 3e-7 of the depth (measured), so 2e-6 is asked; the Fourier
/// coefficients of such a wave decay slowly, and an error in the Jacobian or the height
/// stepping would stop the iteration well before this.
#[test]
fn steep_wave_converges_with_order() {
    let (d, t) = (1.0, 8.0 * (1.0 / G).sqrt());
    let k = wave_number(t, d, G).unwrap();
    let hmax = max_height_ratio(2.0 * PI / k, d) * d;
    let h = 0.95 * hmax;
    let a = StreamFunctionWave::new(d, h, t, G, CurrentCriterion::Eulerian(0.0), 24).unwrap();
    let b = StreamFunctionWave::new(d, h, t, G, CurrentCriterion::Eulerian(0.0), 40).unwrap();
    assert!(
        a.fraction_of_max_height > 0.9 && a.fraction_of_max_height < 0.95,
        "{}",
        a.fraction_of_max_height
    );
    close(a.wavelength / b.wavelength, 1.0, 2e-6, "L");
    close(a.crest_elevation(), b.crest_elevation(), 2e-6, "crest");
    // Nonlinear waves have sharper crests than troughs: here the crest is 72 % of H.
    assert!(a.crest_elevation() > 0.7 * h, "{}", a.crest_elevation() / h);
}

#[test]
fn stream_function_refuses_bad_input() {
    let ok = |d: f64, h: f64, t: f64, n: usize| {
        StreamFunctionWave::new(d, h, t, G, CurrentCriterion::MassTransport(0.0), n)
    };
    assert!(ok(f64::NAN, 0.1, 1.3, 16).is_err());
    assert!(ok(0.266, -0.1, 1.3, 16).is_err());
    assert!(ok(0.266, 0.1, f64::INFINITY, 16).is_err());
    assert!(ok(0.266, 0.1, 1.3, 1).is_err());
    assert!(ok(0.266, 0.1, 1.3, 100).is_err());
    assert!(
        StreamFunctionWave::new(0.266, 0.1, 1.3, G, CurrentCriterion::Eulerian(f64::NAN), 16)
            .is_err()
    );
    // Higher than any steady wave in this depth.
    assert!(ok(0.266, 0.25, 1.3, 16).is_err());
    // Steeper than the breaking limit in deep water: H = 0.2 L_linear; the highest wave is
    // at most about 20 % longer than the linear one, so H / L > 0.16 > 0.142.
    let l = 2.0 * PI / wave_number(0.8, 2.0, G).unwrap();
    let e = ok(2.0, 0.2 * l, 0.8, 16).unwrap_err();
    assert!(e.0.contains("break") || e.0.contains("converge"), "{e}");
}

// ---------------------------------------------------------------------------------------------
// Gauge analysis
// ---------------------------------------------------------------------------------------------

fn times(dt: f64, n: usize) -> Vec<f64> {
    (0..n).map(|i| i as f64 * dt).collect()
}

/// Zero up-crossing heights and periods of a sinusoid with a second harmonic (a Stokes-like
/// crest), noise and gaps. Noise-free, the parabolic refinement of the extrema at 130 samples a
/// period leaves errors of order (omega dt)^4 H ~ 1e-6 H; with uniform noise of +-0.5 mm each
/// crest and trough can move by up to 0.5 mm, so the mean height may be off by up to 1 mm, and a
/// crossing time by noise / slope = 0.5 mm / (0.24 m/s) = 2 ms.
#[test]
fn zero_crossing_recovers_height_and_period() {
    let (h, period, dt) = (0.1, 1.3, 0.01);
    let t = times(dt, 2700); // 20.8 periods
    let omega = 2.0 * PI / period;
    // a1 cos + a2 cos 2(.) with the crest at phase 0: height = 2 a1 exactly (the second
    // harmonic adds a2 at both crest and trough).
    let (a1, a2) = (0.5 * h, 0.008);
    let clean: Vec<f64> = t
        .iter()
        .map(|&ti| {
            let ph = omega * ti - 1.0;
            0.02 + a1 * ph.cos() + a2 * (2.0 * ph).cos()
        })
        .collect();
    let z = zero_up_crossing(&t, &clean).unwrap();
    close(z.mean_height, h, 1e-6, "height");
    close(z.mean_period, period, 1e-6, "period");
    assert_eq!(z.waves.len(), 19);

    let mut noise = Noise(7);
    let mut noisy: Vec<f64> = clean.iter().map(|v| v + 5e-4 * noise.next()).collect();
    // Three gaps (a dry gauge): each spoils the wave it falls in.
    for start in [400, 1300, 2200] {
        for v in &mut noisy[start..start + 15] {
            *v = f64::NAN;
        }
    }
    let z = zero_up_crossing(&t, &noisy).unwrap();
    // 19 waves less those the three gaps fall in (one each, two where a gap covers a crossing).
    assert!(
        z.waves.len() >= 13 && z.waves.len() <= 16,
        "{} waves",
        z.waves.len()
    );
    close(z.mean_height, h, 1e-3, "noisy height");
    close(z.mean_period, period, 2e-3, "noisy period");

    // A ripple of 8 % of the height at 15.3 times the wave's frequency (so it meets each
    // crossing at another phase) makes the record cross its mean several times at many up- and
    // down-crossings; the band about the mean keeps one crossing per wave, the wave heights and
    // the periods (the mean period is the first to last crossing over the waves, each crossing
    // moved by under a ripple period, 0.085 s, so the mean by under 2 x 0.085 / 19 s).
    let rippled: Vec<f64> = clean
        .iter()
        .zip(&t)
        .map(|(v, &ti)| v + 0.008 * (15.3 * omega * ti).sin())
        .collect();
    let naive = (1..t.len())
        .filter(|&i| rippled[i - 1] < 0.02 && rippled[i] >= 0.02)
        .count();
    assert!(
        naive > 25,
        "{naive} raw up-crossings: the ripple should add some"
    );
    let z = zero_up_crossing(&t, &rippled).unwrap();
    assert_eq!(z.waves.len(), 19);
    close(z.mean_period, period, 2.0 * 0.085 / 19.0, "rippled period");
    // The ripple adds up to 0.008 at the crest and takes up to 0.008 from the trough.
    assert!(
        (z.mean_height - h).abs() <= 0.016 + 1e-9,
        "{}",
        z.mean_height
    );

    assert!(zero_up_crossing(&t[..50], &clean[..50]).is_err());
    assert!(zero_up_crossing(&t, &clean[..10]).is_err());
    assert!(zero_up_crossing(&[0.0, 0.0], &[1.0, -1.0]).is_err());
}

/// The fitted period of a short record such as the coarse wave-train test's: a wave of
/// H = 0.1 m and T = 1.5688 s with a second harmonic, sampled every 5 ms for 4.4 s (2.8 periods),
/// the search started from a guess 5 % off. Noise-free the record is exactly a two-harmonic wave,
/// whose fit leaves no residual at the true period only: the search finds it within 1e-6.
/// With uniform noise of +-12.5 mm (half of dx = 25 mm, a surface particle's roughness;
/// standard deviation 7.2 mm) the Cramer-Rao bound on a sinusoid's frequency from N = 880
/// samples over T_r = 4.4 s, sqrt(12 sigma^2 / (A^2 N T_r^2)), is 3.8e-3 rad/s, 1e-3 of omega:
/// 0.5 % is five of those. The zero up-crossing period of the same record rests on two
/// crossings, each moved by noise / slope = 12.5 mm / (omega A = 0.2 m/s), about 60 ms.
#[test]
fn fitted_period_of_a_short_noisy_record() {
    let (h, period, dt) = (0.1, 1.5688, 0.005);
    let t: Vec<f64> = times(dt, 880).iter().map(|ti| ti + 3.6).collect();
    let omega = 2.0 * PI / period;
    let wave = |ti: f64| {
        let ph = omega * ti + 0.7;
        0.5 * h * ph.cos() + 0.008 * (2.0 * ph).cos()
    };
    let clean: Vec<f64> = t.iter().map(|&ti| wave(ti)).collect();
    for guess in [0.95 * period, 1.05 * period] {
        let p = fitted_period(&t, &clean, guess, 0.1, 2).unwrap();
        close(p / period, 1.0, 1e-6, "clean fitted period");
    }
    let mut noise = Noise(5);
    let noisy: Vec<f64> = clean.iter().map(|v| v + 0.0125 * noise.next()).collect();
    let p = fitted_period(&t, &noisy, 1.05 * period, 0.1, 5).unwrap();
    let z = zero_up_crossing(&t, &noisy).unwrap();
    eprintln!(
        "noisy record: fitted period {p:.5} s, zero up-crossing {:.5} s, target {period} s",
        z.mean_period
    );
    close(p / period, 1.0, 5e-3, "noisy fitted period");
    assert!(fitted_period(&t, &noisy, period, 0.0, 5).is_err());
    assert!(fitted_period(&t, &noisy, period, 1.0, 5).is_err());
    assert!(fitted_period(&t, &noisy, -1.0, 0.1, 5).is_err());
    assert!(fitted_period(&t[..3], &noisy[..3], period, 0.1, 5).is_err());
}

/// The first-harmonic fit returns the amplitude exactly for a noise-free record over whole
/// periods (higher harmonics are orthogonal), also with gaps; with +-0.5 mm uniform noise
/// (standard deviation 0.29 mm) over 2600 samples the amplitude's standard error is
/// 0.29 mm (2 / 2600)^1/2 = 8 um, so 0.05 mm on the height is more than six of them.
#[test]
fn harmonic_fit_recovers_first_harmonic() {
    let (h, period, dt) = (0.1, 1.3, 0.01);
    // 20 periods exactly, the last sample one step before the twentieth period ends: over
    // equispaced samples of whole periods the harmonics are exactly orthogonal.
    let t = times(dt, 2600);
    let omega = 2.0 * PI / period;
    let series = |noise: &mut Option<Noise>| -> Vec<f64> {
        t.iter()
            .map(|&ti| {
                let ph = omega * ti + 0.4;
                let n = noise.as_mut().map_or(0.0, |n| 5e-4 * n.next());
                0.5 * h * ph.cos() + 0.01 * (2.0 * ph).cos() + n
            })
            .collect()
    };
    let mut clean = series(&mut None);
    let f = harmonic_fit(&t, &clean, period).unwrap();
    close(f.height, h, 1e-10, "height");
    close(f.mean, 0.0, 1e-10, "mean");
    // 0.05 cos(omega t + 0.4) = 0.05 cos 0.4 cos(omega t) - 0.05 sin 0.4 sin(omega t)
    close(f.cos, 0.05 * 0.4f64.cos(), 1e-10, "cos");
    close(f.sin, -0.05 * 0.4f64.sin(), 1e-10, "sin");
    // Gaps remove samples and so break the orthogonality a little: the second harmonic's
    // leakage is bounded by its amplitude times the fraction of samples lost.
    for v in &mut clean[100..160] {
        *v = f64::NAN;
    }
    let f = harmonic_fit(&t, &clean, period).unwrap();
    assert_eq!(f.samples, 2600 - 60);
    close(f.height, h, 2.0 * 0.01 * 60.0 / 2600.0, "height with a gap");
    let noisy = series(&mut Some(Noise(11)));
    let f = harmonic_fit(&t, &noisy, period).unwrap();
    close(f.height, h, 5e-5, "noisy height");
    assert!(harmonic_fit(&t[..2], &noisy[..2], period).is_err());
    assert!(harmonic_fit(&t, &noisy, -1.0).is_err());
    assert!(harmonic_fit(&t, &vec![f64::NAN; t.len()], period).is_err());
}

/// The periodic fit on a nonlinear regular wave, 0.05 cos(ph) + 0.01 cos(2 ph), ph = omega t +
/// 0.4: by hand its crest is 0.06 m at ph = 0 and its trough -0.04 m at ph = pi (the slope
/// -sin ph (0.05 + 0.04 cos ph) vanishes only there), so H = 0.1 m, where the first harmonic
/// alone says 0.1 m as well but puts the crest at 0.05 m. Noise-free, over a window that is not
/// a whole number of periods, the fit is exact (1e-9 asked for the golden-section extremes).
/// Then one sample per period near the trough dips by 12.5 mm (half of dx = 25 mm, what a gauge
/// does when a surface particle leaves its support): the zero up-crossing height reads the dip
/// in full, 0.1125 m, while the least-squares fit of 5 harmonics spreads each dip over the
/// period: the fitted harmonics (mean left out) of one dip of A per S = 130 samples per period
/// are A (D_5 - 1) / S with D_5 the Dirichlet kernel, 10 A / S deeper at the dip and 2 A / S
/// higher half a period away, so the height grows by at most 12 A / S = 1.15 mm.
#[test]
fn periodic_fit_keeps_the_harmonics_and_ignores_spikes() {
    let (period, dt) = (1.3, 0.01);
    let t = times(dt, 2345);
    let omega = 2.0 * PI / period;
    let wave = |ti: f64| {
        let ph = omega * ti + 0.4;
        0.5 + 0.05 * ph.cos() + 0.01 * (2.0 * ph).cos()
    };
    let clean: Vec<f64> = t.iter().map(|&ti| wave(ti)).collect();
    let f = periodic_fit(&t, &clean, period, 5).unwrap();
    close(f.height, 0.1, 1e-9, "height");
    close(f.crest, 0.06, 1e-9, "crest");
    close(f.trough, -0.04, 1e-9, "trough");
    close(f.mean, 0.5, 1e-9, "mean");
    // Crest where omega t + 0.4 = 0 (mod 2 pi), trough at pi (there -0.05 + 0.01): the phases
    // omega t of the extremes, to the golden-section search's 1e-9 in the value, which is
    // quadratic in the phase, so about 1e-4 rad.
    close(f.crest_phase, 2.0 * PI - 0.4, 1e-4, "crest phase");
    close(f.trough_phase, PI - 0.4, 1e-4, "trough phase");
    close(f.amplitudes[0], 0.05, 1e-9, "first harmonic");
    close(f.amplitudes[1], 0.01, 1e-9, "second harmonic");
    assert!(f.amplitudes[2..].iter().all(|a| *a < 1e-9));
    assert!(f.residual_rms < 1e-9);
    // The first harmonic alone puts the crest at 0.05; over a window that is not a whole
    // number of periods (18.04 here) the second harmonic leaks into that fit by less than its
    // amplitude over the number of periods, 0.01 / 18 = 5.6e-4.
    let f1 = periodic_fit(&t, &clean, period, 1).unwrap();
    close(f1.crest, 0.05, 5.6e-4, "first-harmonic crest");

    let mut spiky = clean.clone();
    let mut n = 0;
    for (i, &ti) in t.iter().enumerate() {
        let ph = (omega * ti + 0.4).rem_euclid(2.0 * PI);
        if (ph - PI).abs() < 0.5 * omega * dt {
            spiky[i] -= 0.0125;
            n += 1;
        }
    }
    assert!(n >= 17, "{n} dips");
    let zc = zero_up_crossing(&t, &spiky).unwrap();
    close(
        zc.mean_height,
        0.1125,
        1e-6,
        "zero up-crossing height with dips",
    );
    let f = periodic_fit(&t, &spiky, period, 5).unwrap();
    assert!(
        f.height > 0.1 && f.height < 0.1 + 12.0 * 0.0125 / 130.0 + 1e-6,
        "periodic height with dips {}",
        f.height
    );
    assert!(periodic_fit(&t, &clean, period, 0).is_err());
    assert!(periodic_fit(&t[..5], &clean[..5], period, 5).is_err());
    // Sampled twice per period, the sines vanish at every sample: no fit.
    let coarse: Vec<f64> = (0..40).map(|i| i as f64 * 0.5 * period).collect();
    let v: Vec<f64> = coarse.iter().map(|&ti| wave(ti)).collect();
    assert!(periodic_fit(&coarse, &v, period, 5).is_err());
}

/// Five harmonics hold the shipped wave trains' crest-to-trough height (the claim behind the
/// wave-train report's periodic height): the stream-function waves of cases/wave_train_h005
/// and _h010 (order 24, closed flume), sampled every 5 ms as the probes are over four periods,
/// give a 5-harmonic periodic height within 0.1 % of H.
#[test]
fn five_harmonics_hold_the_shipped_waves_heights() {
    for (h, period) in [(0.05, 0.9951), (0.1, 1.5688)] {
        let w =
            StreamFunctionWave::new(0.5, h, period, G, CurrentCriterion::MassTransport(0.0), 24)
                .unwrap();
        let t = times(0.005, (4.0 * period / 0.005) as usize);
        let eta: Vec<f64> = t.iter().map(|&ti| w.elevation(0.0, ti)).collect();
        let f = periodic_fit(&t, &eta, period, PERIODIC_HARMONICS).unwrap();
        assert!(
            (f.height / h - 1.0).abs() < 1e-3,
            "H = {h}: periodic height {}",
            f.height
        );
    }
}

/// Incident and reflected regular waves with Kr = 0.2 at the breakwater's period and depth,
/// gauges 0.3 m apart (dx / L = 0.16). Noise-free and over whole periods the separation is exact
/// (1e-3 asked, 1e-12 expected); with +-0.5 mm noise on each gauge the amplitudes' standard
/// errors are about 8 um / (2 sin k dx) = 5 um, so 2e-3 on Kr (0.1 mm on a_R) is ample.
#[test]
fn goda_suzuki_separates_incident_and_reflected() {
    let (depth, period, dx) = (0.266, 1.3, 0.3);
    let k = wave_number(period, depth, G).unwrap();
    let omega = 2.0 * PI / period;
    let (ai, kr, phi_i, phi_r) = (0.05, 0.2, 0.3, -1.1);
    let ar = kr * ai;
    let t = times(0.01, 2600); // 20 periods
    let x1 = 3.1; // gauge 1 position: the separation refers phases to it
    let gauge = |x: f64, noise: &mut Option<Noise>| -> Vec<f64> {
        t.iter()
            .map(|&ti| {
                let n = noise.as_mut().map_or(0.0, |n| 5e-4 * n.next());
                ai * (k * (x - x1) - omega * ti + phi_i).cos()
                    + ar * (k * (x - x1) + omega * ti - phi_r).cos()
                    + n
            })
            .collect()
    };
    let (e1, e2) = (gauge(x1, &mut None), gauge(x1 + dx, &mut None));
    let r = goda_suzuki(&t, &e1, &e2, dx, k, period).unwrap();
    close(r.kr, kr, 1e-3, "Kr");
    close(r.kr, kr, 1e-10, "Kr (exact)");
    close(r.incident_amplitude, ai, 1e-10, "a_I");
    close(r.reflected_amplitude, ar, 1e-10, "a_R");
    close(r.incident_phase, phi_i, 1e-9, "incident phase");
    close(r.reflected_phase, phi_r, 1e-9, "reflected phase");
    close(
        r.spacing_over_wavelength,
        dx * k / (2.0 * PI),
        1e-14,
        "dx / L",
    );

    let mut nz = Some(Noise(3));
    let (mut n1, mut n2) = (gauge(x1, &mut nz), gauge(x1 + dx, &mut nz));
    n1[500] = f64::NAN;
    n2[900..920].iter_mut().for_each(|v| *v = f64::NAN);
    let r = goda_suzuki(&t, &n1, &n2, dx, k, period).unwrap();
    close(r.kr, kr, 2e-3, "noisy Kr");

    // Gauge 2 taken first, with gauge 1 seen one wavelength on (the same phase): the spacing
    // L - dx (dx / L = 0.84) gives the same two waves.
    let r = goda_suzuki(&t, &e2, &e1, 2.0 * PI / k - dx, k, period).unwrap();
    close(r.incident_amplitude, ai, 1e-10, "a_I from the far gauge");
    close(r.kr, kr, 1e-10, "Kr from the far gauge");

    // Ill-conditioned spacings: a multiple of L / 2, and too close to one.
    let l = 2.0 * PI / k;
    for bad in [0.5 * l, l, 0.02 * l, 0.48 * l, 0.97 * l] {
        let e = goda_suzuki(&t, &e1, &e2, bad, k, period).unwrap_err();
        assert!(e.0.contains("0.05"), "{e}");
    }
    for fine in [0.06 * l, 0.25 * l, 0.44 * l, 0.7 * l] {
        assert!(goda_suzuki(&t, &e1, &e2, fine, k, period).is_ok());
    }
    assert!(goda_suzuki(&t, &e1, &e2, f64::NAN, k, period).is_err());
    assert!(goda_suzuki(&t, &e1, &e2[..10], dx, k, period).is_err());
}

/// The separation of the stream-function wave's own record: a progressive nonlinear wave has
/// no reflection; its bound second harmonic does not leak into the first-harmonic fit.
#[test]
fn goda_suzuki_sees_no_reflection_in_a_progressive_nonlinear_wave() {
    let w = StreamFunctionWave::new(0.266, 0.1, 1.3, G, CurrentCriterion::MassTransport(0.0), 20)
        .unwrap();
    let t = times(1.3 / 100.0, 2000); // 20 periods
    let dx = 0.25 * w.wavelength;
    let e1: Vec<f64> = t.iter().map(|&ti| w.elevation(1.0, ti)).collect();
    let e2: Vec<f64> = t.iter().map(|&ti| w.elevation(1.0 + dx, ti)).collect();
    let r = goda_suzuki(&t, &e1, &e2, dx, w.k, w.period).unwrap();
    close(r.kr, 0.0, 1e-9, "Kr");
    // The first harmonic of the nonlinear wave is a little below H / 2.
    assert!(r.incident_amplitude < 0.05 && r.incident_amplitude > 0.045);
    let z = zero_up_crossing(&t, &e1).unwrap();
    close(z.mean_height, 0.1, 1e-5, "zero-crossing height");
    close(z.mean_period, 1.3, 1e-9, "zero-crossing period");
}

// ---------------------------------------------------------------------------------------------
// Wall pressures
// ---------------------------------------------------------------------------------------------

/// Goda's formula for Didier et al.'s breakwater at d = 0.266 m, by hand:
///
/// - dispersion at h = 0.266 m, T = 1.3 s: omega = 2 pi / 1.3 = 4.833219 rad/s,
///   omega^2 / g = 2.381245 = k tanh(0.266 k) -> k = 3.346749 1/m, kh = 0.890235,
///   L = 2 pi / k = 1.877400 m; cosh kh = 1.423131;
/// - alpha1 = 0.6 + 0.5 (2kh / sinh 2kh)^2 = 0.6 + 0.5 (1.780470 / 2.882044)^2
///   = 0.6 + 0.5 x 0.617781^2 = 0.790826;
/// - d = h' = 0.266 - 0.181 = 0.085 m; h_b at 5 H = 0.5 m seaward of the wall: 0.3 m down the
///   1:3 slope from the crest, bed 0.181 - 0.1 = 0.081 m, h_b = 0.185 m;
///   alpha2 = min((0.185 - 0.085) / (3 x 0.185) x (0.1 / 0.085)^2, 2 x 0.085 / 0.1)
///   = min(0.180180 x 1.384083, 1.7) = 0.249384;
/// - p1 = (alpha1 + alpha2) rho g H = 1.040211 x 981 = 1020.447 Pa;
/// - p2 = p1 / cosh kh = 717.044 Pa; alpha3 = 1 - (0.085 / 0.266)(1 - 1 / 1.423131) = 0.904990,
///   p3 = 923.495 Pa; eta* = 1.5 H = 0.15 m;
/// - sensors (y above the floor, z = y - 0.266): S1 z = -0.0575: p1 - (p1 - p3) 0.0575 / 0.085
///   = 954.861 Pa; S2 z = -0.0025: 1017.595 Pa; S3 z = 0.0525: p1 (1 - 0.35) = 663.290 Pa;
///   S4 z = 0.1075: p1 (1 - 0.716667) = 289.127 Pa; S5, S6 above eta*: 0.
///
/// The arithmetic is carried to seven figures: 2e-6 relative.
#[test]
fn goda_pressures_by_hand() {
    let p = goda(&Breakwater::didier2014(0.266), 0.1, 1.3, 0.0, RHO, G).unwrap();
    let rel = |a: f64, b: f64, what: &str| close(a / b, 1.0, 2e-6, what);
    rel(p.wavelength, 1.877400, "L");
    rel(p.alpha1, 0.790826, "alpha1");
    rel(p.alpha2, 0.249384, "alpha2");
    rel(p.alpha3, 0.904990, "alpha3");
    rel(p.h_b, 0.185, "h_b");
    rel(p.p1, 1020.447, "p1");
    rel(p.p2, 717.044, "p2");
    rel(p.p3, 923.495, "p3");
    rel(p.eta_star, 0.15, "eta*");
    let s = goda_at_sensors(0.266).unwrap();
    for (i, e) in [954.861, 1017.595, 663.290, 289.127].iter().enumerate() {
        rel(s[i], *e, "sensor");
    }
    assert_eq!(s[4], 0.0);
    assert_eq!(s[5], 0.0);
    // The profile: p1 at still water, p3 at the wall's base, zero at eta*; off the wall refused.
    close(p.pressure_at(0.266).unwrap(), p.p1, 1e-9, "p at SWL");
    close(p.pressure_at(0.181).unwrap(), p.p3, 1e-9, "p at base");
    close(p.pressure_at(0.416).unwrap(), 0.0, 1e-9, "p at eta*");
    assert!(p.pressure_at(0.1).is_err());
    assert!(p.pressure_at(0.6).is_err());
    assert!(p.pressure_at(f64::NAN).is_err());
    close(
        p.total_pressure_at(0.2085, RHO, G).unwrap(),
        954.861 + RHO * G * 0.0575,
        1e-2,
        "total",
    );
    // Oblique waves load less; bad inputs are refused.
    let ob = goda(&Breakwater::didier2014(0.266), 0.1, 1.3, 0.5, RHO, G).unwrap();
    assert!(ob.p1 < p.p1);
    assert!(goda(&Breakwater::didier2014(0.15), 0.1, 1.3, 0.0, RHO, G).is_err());
    assert!(goda(&Breakwater::didier2014(0.266), 0.0, 1.3, 0.0, RHO, G).is_err());
    assert!(goda(&Breakwater::didier2014(0.266), 0.1, 1.3, 2.0, RHO, G).is_err());
}

/// Sainflou's formula at h = 0.266 m, H = 0.1 m, T = 1.3 s (L = 1.877400 m, kh = 0.890235 as
/// above), by hand:
///
/// - h0 = pi H^2 / L coth kh = 0.0167337 x 1.405462 = 0.0235186 m;
/// - p2 = rho g H / cosh kh = 981 / 1.423131 = 689.325 Pa;
/// - p1 = (p2 + rho g h)(H + h0) / (h + H + h0) = (689.325 + 2609.46) x 0.1235186 / 0.3895186
///   = 1046.064 Pa;
/// - under the crest the total pressure is linear from 0 at y = 0.3895186 m to p1 at y = h and
///   to rho g h + p2 = 3298.785 Pa at the bed; the wave pressure (total less rho g (h - y)):
///   S1 y = 0.2085: total p1 + (3298.785 - p1) 0.0575 / 0.266 = 1533.025, wave 968.950 Pa;
///   S2 y = 0.2635: total 1067.236, wave 1042.711 Pa; S3 y = 0.3185: p1 (0.3895186 - 0.3185)
///   / 0.1235186 = 601.448 Pa; S4 y = 0.3735: 135.660 Pa; S5, S6 above the crest: 0.
///
/// Seven figures: 2e-6 relative.
#[test]
fn sainflou_pressures_by_hand() {
    let s = sainflou(0.266, 0.1, 1.3, RHO, G).unwrap();
    let rel = |a: f64, b: f64, what: &str| close(a / b, 1.0, 2e-6, what);
    rel(s.h0, 0.0235186, "h0");
    rel(s.p2, 689.325, "p2");
    rel(s.p1, 1046.064, "p1");
    rel(s.total_pressure_crest(0.2085), 1533.025, "S1 total");
    let at = sainflou_at_sensors(0.266).unwrap();
    for (i, e) in [968.950, 1042.711, 601.448, 135.660].iter().enumerate() {
        rel(at[i], *e, "sensor");
    }
    assert_eq!(at[4], 0.0);
    assert_eq!(at[5], 0.0);
    // The profile's ends: wave pressure p2 at the bed, p1 at still water, zero at the crest.
    close(s.pressure_crest(0.0), s.p2, 1e-9, "bed");
    close(s.pressure_crest(0.266), s.p1, 1e-9, "SWL");
    close(
        s.total_pressure_crest(0.266 + 0.1 + s.h0),
        0.0,
        1e-9,
        "crest",
    );
    // Under the trough: -rho g (H - h0) at the trough, -p2 at the bed.
    let trough_y = 0.266 - (0.1 - s.h0);
    close(
        s.pressure_trough(trough_y),
        -RHO * G * (0.1 - s.h0),
        1e-9,
        "trough",
    );
    close(s.pressure_trough(0.0), -s.p2, 1e-9, "bed under trough");
    assert!(sainflou(-0.266, 0.1, 1.3, RHO, G).is_err());
    assert!(sainflou(0.266, f64::NAN, 1.3, RHO, G).is_err());
}

/// Both depths: the sensor helpers agree with the profiles, and the deeper case (berm 0.119 m
/// under water instead of 0.085 m) has the smaller Goda p1, since its alpha2 (the mound's
/// breaking effect) is less than half.
#[test]
fn sensor_helpers_for_both_depths() {
    for d in [0.266, 0.300] {
        let bw = Breakwater::didier2014(d);
        let g = goda(&bw, 0.1, 1.3, 0.0, RHO, G).unwrap();
        let s = sainflou(d, 0.1, 1.3, RHO, G).unwrap();
        let gs = goda_at_sensors(d).unwrap();
        let ss = sainflou_at_sensors(d).unwrap();
        for (i, &y) in DIDIER_SENSOR_HEIGHTS.iter().enumerate() {
            close(gs[i], g.pressure_at(y).unwrap(), 1e-12, "goda");
            close(ss[i], s.pressure_crest(y), 1e-12, "sainflou");
            assert!(gs[i] >= 0.0 && ss[i] >= 0.0);
        }
        close(bw.depth_over_berm(), d - 0.181, 1e-15, "berm depth");
        close(bw.wall_top(), 0.566, 1e-15, "wall top");
    }
    let g266 = goda(&Breakwater::didier2014(0.266), 0.1, 1.3, 0.0, RHO, G).unwrap();
    let g300 = goda(&Breakwater::didier2014(0.300), 0.1, 1.3, 0.0, RHO, G).unwrap();
    assert!(g300.alpha2 < 0.5 * g266.alpha2);
    assert!(g300.p1 < g266.p1);
}
