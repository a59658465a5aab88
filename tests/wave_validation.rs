//! The wave-train and breakwater validation tools on synthetic probe logs whose answer is known:
//! a stream-function wave written at the shipped wave-train case's probes (with and without a
//! reflected wave), and wall-sensor records built from a known quasi-static load and impact.

use mdbc_isph::case::Case;
use mdbc_isph::validation::breakwater::{wave_loads, write_breakwater_report};
use mdbc_isph::validation::wave_train::{
    mean_error, paper_profile_rmse, rmse, write_wave_train_report, WaveTrainSetup, WaveTrainSummary,
};
use mdbc_isph::waves::analysis::harmonic_fit;
use mdbc_isph::waves::stream_function::{CurrentCriterion, StreamFunctionWave};
use std::f64::consts::PI;
use std::fmt::Write as _;
use std::path::PathBuf;

const G: f64 = 9.81;
const RHO: f64 = 1000.0;

fn shipped(name: &str) -> Case {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("cases")
        .join(name);
    Case::load(&path, &[]).unwrap().0
}

fn temp_dir(tag: &str) -> PathBuf {
    let dir =
        std::env::temp_dir().join(format!("mdbc-wave-validation-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// Writes a probe log with one column per probe of `setup`'s case: gauges from `eta(x, t)`
/// (elevation above still water), velocity and pressure probes from the theory (nan above the
/// surface), sampled every `dt` to `t_end`; `offsets` (m/s, Pa) added to every velocity and
/// pressure reading in the water.
fn synthetic_log(
    case: &Case,
    theory: &StreamFunctionWave,
    eta: &dyn Fn(f64, f64) -> f64,
    dt: f64,
    t_end: f64,
    offsets: (f64, f64),
) -> String {
    use mdbc_isph::case::CaseProbe;
    let d = theory.depth;
    let mut s = String::from("t");
    for p in &case.probes {
        let _ = write!(s, ",{}", p.name());
    }
    s.push('\n');
    let n = (t_end / dt).round() as usize;
    for i in 0..=n {
        let t = i as f64 * dt;
        let _ = write!(s, "{t:e}");
        for p in &case.probes {
            let v = match p {
                CaseProbe::Elevation { x, .. } => d + eta(*x, t),
                CaseProbe::Velocity { point, .. } => {
                    if point[1] < theory.surface_height(point[0], t) {
                        theory.velocity(point[0], point[1], t).0 + offsets.0
                    } else {
                        f64::NAN
                    }
                }
                CaseProbe::Pressure { point, .. } => {
                    if point[1] < theory.surface_height(point[0], t) {
                        theory.pressure(point[0], point[1], t, RHO) + offsets.1
                    } else {
                        f64::NAN
                    }
                }
                _ => f64::NAN,
            };
            let _ = write!(s, ",{v:e}");
        }
        s.push('\n');
    }
    s
}

fn closed_flume_wave(case: &Case) -> StreamFunctionWave {
    let m = WaveTrainSetup::from_case(case).unwrap().maker;
    StreamFunctionWave::new(
        m.depth,
        m.height,
        m.period(),
        G,
        CurrentCriterion::MassTransport(0.0),
        24,
    )
    .unwrap()
}

#[test]
fn shipped_wave_train_cases_have_gauges_a_reflection_pair_and_a_profile_at_three_wavelengths() {
    for (file, l) in [("wave_train_h005.toml", 1.5), ("wave_train_h010.toml", 3.0)] {
        let s = WaveTrainSetup::from_case(&shipped(file)).unwrap();
        let xs: Vec<f64> = s.gauges.iter().map(|g| g.x).collect();
        assert!(xs.contains(&l) && xs.contains(&(3.0 * l)), "{file}: {xs:?}");
        assert!(xs.iter().any(|x| (x - 3.25 * l).abs() < 1e-9), "{file}");
        let p = s.profile.unwrap();
        assert_eq!(p.x, 3.0 * l, "{file}");
        // From 0.025 m above the floor to above the crest (d + H/2 = 0.525 or 0.55 m).
        assert!(p.velocity.len() >= 11 && p.velocity.len() == p.pressure.len());
        assert_eq!(p.velocity[0].0, 0.025);
        assert!(p.velocity.last().unwrap().0 > s.maker.depth + 0.5 * s.maker.height);
        assert!(s.damping_start.unwrap() > 3.25 * l);
    }
}

/// The report of the shipped H = 0.1 m wave train on a record of the closed-flume stream-function
/// wave itself from t = 0 (sampled at the case's 200 Hz, to 20 s), with `offsets` on its
/// velocity and pressure readings (`synthetic_log`): the theory, the summary, the report's text
/// and the directory it was written to.
fn stream_function_report(
    offsets: (f64, f64),
    tag: &str,
) -> (StreamFunctionWave, WaveTrainSummary, String, PathBuf) {
    let case = shipped("wave_train_h010.toml");
    let theory = closed_flume_wave(&case);
    let log = synthetic_log(
        &case,
        &theory,
        &|x, t| theory.elevation(x, t),
        0.005,
        20.0,
        offsets,
    );
    let dir = temp_dir(tag);
    std::fs::write(dir.join("probes.csv"), log).unwrap();
    let s = write_wave_train_report(&case, &dir.join("probes.csv"), &dir).unwrap();
    let report = std::fs::read_to_string(&s.report).unwrap();
    (theory, s, report, dir)
}

#[test]
fn a_stream_function_wave_reads_back_its_height_period_and_profiles() {
    // The H = 0.1 m wave train's probes fed with the closed-flume stream-function wave itself
    // from t = 0, sampled at the case's 200 Hz. Every figure of the report is then known:
    // heights H, period T, no reflection, profiles equal to the theory.
    let (theory, s, report, dir) = stream_function_report((0.0, 0.0), "sf");
    let mut read = 0;
    for (g, r) in &s.gauges {
        let r = r.as_ref().unwrap_or_else(|| panic!("{}: no waves", g.name));
        // Crest and trough are refined by a parabola through three samples 0.0032 periods
        // apart: the height error is O((2 pi 0.0032)^2 / 8 * harmonics) < 1e-3 H.
        assert!(r.height_error(0.1).abs() < 1e-3, "{}: {}", g.name, r.height);
        // Five harmonics hold 99.9 % of this wave's height (tests/wave_theory.rs).
        assert!(
            (r.periodic_height / 0.1 - 1.0).abs() < 1e-3,
            "{}: periodic {}",
            g.name,
            r.periodic_height
        );
        // Up-crossings are interpolated linearly between samples: 1e-4 of the period.
        assert!(r.period_error(theory.period).abs() < 1e-4, "{}", g.name);
        // The record is the theory's periodic wave: the fit's residual vanishes at its period
        // (five harmonics leave 0.1 % of the height, the same at every period near it), and
        // the golden-section search narrows to 1e-12 of it; 1e-6 leaves room for the
        // residual's flat bottom.
        assert!(
            r.fitted_period_error(theory.period).abs() < 1e-6,
            "{}: fitted {}",
            g.name,
            r.fitted_period
        );
        // The mean over a window of W s that is not a whole number of periods: off by at most
        // the crest elevation times the leftover fraction T / W.
        let w = r.window.1 - r.window.0;
        let bound = theory.crest_elevation() * theory.period / w;
        assert!(r.mean_level.abs() < bound, "{}: {}", g.name, r.mean_level);
        // The record is periodic at the fit's period, so the least-squares fit returns the
        // theory's second harmonic (its Fourier amplitude by a 2,000-point sum over one
        // period, exact for a trigonometric polynomial of this order) to round-off.
        let n = 2000;
        let (mut c2, mut s2) = (0.0, 0.0);
        for i in 0..n {
            let t = theory.period * i as f64 / n as f64;
            let ph = 4.0 * std::f64::consts::PI * i as f64 / n as f64;
            c2 += theory.elevation(g.x, t) * ph.cos();
            s2 += theory.elevation(g.x, t) * ph.sin();
        }
        let a2 = 2.0 * c2.hypot(s2) / n as f64;
        // Read over the window after the free second harmonic's front (at 0.62 m/s for
        // T / 2 = 0.78 s), where that spans two periods: at 3 m, not at 9 m and beyond in 20 s.
        let start = s.setup.second_harmonic_start(g.x);
        if start + 2.0 * theory.period <= 20.0 {
            assert!(
                (r.second_harmonic - a2).abs() < 1e-6,
                "{}: {} vs {a2}",
                g.name,
                r.second_harmonic
            );
            read += 1;
        } else {
            assert!(r.second_harmonic.is_nan(), "{}", g.name);
        }
        assert!(report.contains(&g.name));
    }
    assert!(read >= 1, "no gauge's second harmonic was read");
    let (_, _, refl) = s.reflection.as_ref().unwrap();
    // A progressive wave: the second harmonic is bound (it travels at c, not at its own free
    // celerity), so the first-harmonic fit sees no reflected part but the leakage of a window
    // that is not a whole number of periods (as in the next test): under 5e-3.
    assert!(refl.kr < 5e-3, "Kr {}", refl.kr);
    let (crest, trough) = s.profiles.as_ref().unwrap();
    // The crest row is the sample nearest the crest: at most half a sample (2.5 ms, 4.8 mm at
    // c = 1.92 m/s) off, where u changes by 1 - cos(k 4.8 mm) ~ 5e-5 of its amplitude.
    for (what, p, tol) in [
        ("u crest", &crest.velocity, 1e-3),
        ("u trough", &trough.velocity, 1e-3),
        ("p crest", &crest.pressure, 2.0),
        ("p trough", &trough.pressure, 2.0),
        ("p_dyn crest", &crest.dynamic_pressure, 2.0),
        ("p_dyn trough", &trough.dynamic_pressure, 2.0),
    ] {
        assert!(p.len() >= 8, "{what}: {} points", p.len());
        let e = rmse(p).unwrap();
        assert!(e < tol, "{what}: RMSE {e}");
    }
    // The crest is the third complete wave after the window start at 3L.
    let start = s.setup.window_start(9.0);
    assert!(crest.t > start + 2.0 * theory.period && crest.t < start + 3.0 * theory.period);
    assert!((crest.eta - theory.surface_height(0.0, 0.0)).abs() < 1e-3);
    for png in [
        "profile_u.png",
        "profile_p.png",
        "profile_pdyn.png",
        "eta_gauge_3L.png",
    ] {
        assert!(dir.join(png).metadata().unwrap().len() > 1000, "{png}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_wave_slower_than_the_paddle_reads_back_its_own_period() {
    // The H = 0.1 m train's gauges fed with its stream-function wave slowed in time by 2 %
    // (eta(x, t / 1.02): the period 2 % longer, the shape the same): the fitted period and the
    // zero up-crossing period both read +2 %, measured against the paddle's period, and the
    // report prints the fitted one.
    let case = shipped("wave_train_h010.toml");
    let theory = closed_flume_wave(&case);
    let log = synthetic_log(
        &case,
        &theory,
        &|x, t| theory.elevation(x, t / 1.02),
        0.005,
        20.0,
        (0.0, 0.0),
    );
    let dir = temp_dir("slow");
    std::fs::write(dir.join("probes.csv"), log).unwrap();
    let s = write_wave_train_report(&case, &dir.join("probes.csv"), &dir).unwrap();
    let report = std::fs::read_to_string(&s.report).unwrap();
    let t = s.setup.maker.period();
    let mut read = 0;
    for (g, r) in &s.gauges {
        let Some(r) = r else { continue };
        // The record is exactly periodic at 1.02 T: the fit finds it as for the theory itself
        // (the test above), to 1e-6 of the period.
        assert!(
            (r.fitted_period_error(t) - 0.02).abs() < 1e-6,
            "{}: fitted {}",
            g.name,
            r.fitted_period
        );
        // A window of whole waves at the slower period: up-crossings as above, 1e-4.
        assert!((r.period_error(t) - 0.02).abs() < 1e-4, "{}", g.name);
        assert!(report.contains(&format!("{:.4} | +2.0 %", r.fitted_period)));
        read += 1;
    }
    assert!(read >= 3, "{read} gauges read");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn the_height_in_time_shows_a_modulated_train_and_not_a_steady_one() {
    // The H = 0.05 m train's stream-function record, steady and with its elevation scaled by
    // 1 + 0.15 sin(2 pi t / 6T). A window of two periods averages the modulation over a third
    // of its period, sin(pi / 3) / (pi / 3) = 0.827 of it: the windows' heights span about
    // +-12.4 % about their middle, at least +-10 % (the windows start a period apart, so one
    // lies within a sixth of a modulation period of each extreme: cos(pi / 3) of the extreme
    // at worst, and more than 12.4 % x 0.8 = 10 % with the extremes' neighbours) and at most
    // the modulation's +-15 %.
    let case = shipped("wave_train_h005.toml");
    let theory = closed_flume_wave(&case);
    let t_wave = WaveTrainSetup::from_case(&case).unwrap().maker.period();
    let mut spans = Vec::new();
    for (tag, depth) in [("steady", 0.0), ("modulated", 0.15)] {
        let a = move |t: f64| 1.0 + depth * (2.0 * PI * t / (6.0 * t_wave)).sin();
        let log = synthetic_log(
            &case,
            &theory,
            &|x, t| a(t) * theory.elevation(x, t),
            0.005,
            20.0,
            (0.0, 0.0),
        );
        let dir = temp_dir(tag);
        std::fs::write(dir.join("probes.csv"), log).unwrap();
        let s = write_wave_train_report(&case, &dir.join("probes.csv"), &dir).unwrap();
        let report = std::fs::read_to_string(&s.report).unwrap();
        assert!(report.contains("## The height in time"));
        assert!(report.contains("![height in time](height_in_time.png)"));
        assert!(dir.join("height_in_time.png").is_file());
        for (g, r) in &s.gauges {
            let Some(r) = r else { continue };
            if r.window_heights.len() < 6 {
                continue;
            }
            let h: Vec<f64> = r.window_heights.iter().map(|w| w.height).collect();
            let (lo, hi) = h
                .iter()
                .fold((f64::INFINITY, 0.0f64), |(l, u), &v| (l.min(v), u.max(v)));
            // Consecutive windows a period apart, the first at the gauge window's first sample
            // (within a sample, 5 ms, of its start).
            let first = r.window_heights[0].start;
            assert!((first - r.window.0).abs() <= 0.005 + 1e-9, "{}", g.name);
            for (k, w) in r.window_heights.iter().enumerate() {
                assert!((w.start - (first + k as f64 * t_wave)).abs() < 1e-9);
            }
            let row = report
                .lines()
                .find(|l| l.starts_with(&format!("| {} | {} | {lo:.4} |", g.name, h.len())))
                .unwrap_or_else(|| panic!("{tag}: no height-in-time row for {}", g.name));
            // The share of windows within the target's 5 %: the stream-function wave of the
            // target height has its first harmonic within 0.6 % of it (measured 0.9947-0.9950 H,
            // the higher harmonics holding the rest), so every steady window is within;
            // modulated by +-12 %, some are and some are not.
            let within = row.rsplit('|').nth(1).unwrap().trim();
            if depth == 0.0 {
                assert_eq!(within, "100 %", "{}", g.name);
            } else {
                assert!(within != "100 %" && within != "0 %", "{}: {within}", g.name);
            }
            spans.push((tag, g.name.clone(), lo, hi, r.harmonic_height));
        }
        let _ = std::fs::remove_dir_all(&dir);
    }
    let steady: Vec<_> = spans.iter().filter(|s| s.0 == "steady").collect();
    let modulated: Vec<_> = spans.iter().filter(|s| s.0 == "modulated").collect();
    assert!(steady.len() >= 3 && modulated.len() == steady.len());
    for (_, name, lo, hi, whole) in steady {
        // A periodic record: every window of whole periods reads the same height but for the
        // sampling (two periods of 0.9951 s are no whole number of 5 ms samples, so the
        // harmonics are not exactly orthogonal over the window): measured, 2.3e-4 of it at
        // most.
        assert!(hi - lo < 1e-3 * whole, "{name}: {lo} to {hi}");
    }
    for (_, name, lo, hi, _) in modulated {
        let mid = 0.5 * (lo + hi);
        let half = 0.5 * (hi - lo) / mid;
        assert!((0.10..0.15).contains(&half), "{name}: +-{half}");
    }
}

#[test]
fn a_spike_on_the_gauge_does_not_move_the_profiles_crest() {
    // The H = 0.1 m train's stream-function record with one sample at the profile gauge 0.08 m
    // high (a drop in the gauge's line) a quarter period before the third crest: the record's
    // highest sample in that wave is the spike, 0.39 s early, but the profile is read at the
    // crest of the periodic wave fitted to the whole window: the theory's crest to within half
    // a sample (2.5 ms) and the spike's pull on the fit (about 2 A / (N a1) = 2e-3 rad of phase
    // for A = 0.08 m over N = 1,740 samples of a wave of amplitude a1 = 0.05 m: 0.5 ms).
    let case = shipped("wave_train_h010.toml");
    let theory = closed_flume_wave(&case);
    let setup = WaveTrainSetup::from_case(&case).unwrap();
    let x = setup.profile.as_ref().unwrap().x;
    let t_period = theory.period;
    let c = theory.celerity;
    // Crests at the gauge where x - c t is a whole number of wavelengths; the third from the
    // window's start.
    let t0 = setup.window_start(x);
    let first = x / c + ((t0 - x / c) / t_period).ceil() * t_period;
    let crest = first + 2.0 * t_period;
    let spike_at = ((crest - 0.25 * t_period) / 0.005).round() * 0.005;
    let log = synthetic_log(
        &case,
        &theory,
        &|xx, t| {
            let e = theory.elevation(xx, t);
            if (xx - x).abs() < 1e-9 && (t - spike_at).abs() < 1e-9 {
                e + 0.08
            } else {
                e
            }
        },
        0.005,
        20.0,
        (0.0, 0.0),
    );
    let dir = temp_dir("spike");
    std::fs::write(dir.join("probes.csv"), log).unwrap();
    let s = write_wave_train_report(&case, &dir.join("probes.csv"), &dir).unwrap();
    let (c_row, _) = s.profiles.as_ref().unwrap();
    assert!(
        (c_row.t - crest).abs() <= 0.003,
        "crest read at {} s, the theory's at {crest} s",
        c_row.t
    );
    assert!((c_row.eta - theory.surface_height(0.0, 0.0)).abs() < 1e-3);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn the_profile_errors_are_reported_over_sqrt_g_d_and_rho_g_d_beside_the_papers() {
    // The H = 0.1 m wave train's probes fed with the stream-function wave, every velocity
    // reading 0.05 m/s and every pressure reading 200 Pa too high: the profile RMSE are then
    // 0.05 m/s and 200 Pa (to the round-off of the theory against itself, under 1e-3 and 2 Pa,
    // the test above), and over sqrt(g d) = sqrt(9.81 * 0.5) = 2.2147 m/s and rho g d = 4.905
    // kPa: 0.0226 and 0.0408 (by hand). The paper's Fig. 17 values stand beside them.
    let (_, s, report, dir) = stream_function_report((0.05, 200.0), "nd");
    let row = |q: &str| {
        report
            .lines()
            .find(|l| l.starts_with(&format!("| {q} |")))
            .unwrap_or_else(|| panic!("no {q} row"))
            .to_string()
    };
    for (q, by_hand, paper) in [
        ("u", "0.0226 / 0.0226", "0.062 / 0.0135"),
        ("p_tot", "0.0408 / 0.0408", "0.0054 / 0.0118"),
        ("p_dyn", "0.0408 / 0.0408", "0.0515 / 0.026"),
    ] {
        let r = row(q);
        assert!(r.contains(by_hand), "{r} lacks {by_hand}");
        assert!(r.contains(paper), "{r} lacks the paper's {paper}");
    }
    // A uniform offset is all bias: the mean error is the offset, within the theory's
    // round-off against itself (1e-3 m/s, 2 Pa), and the report prints it in its column.
    let (crest, trough) = s.profiles.as_ref().unwrap();
    for p in [crest, trough] {
        assert!((mean_error(&p.velocity).unwrap() - 0.05).abs() < 1e-3);
        for q in [&p.pressure, &p.dynamic_pressure] {
            assert!((mean_error(q).unwrap() - 200.0).abs() < 2.0);
        }
    }
    let shown = format!("{:+.4} m/s", mean_error(&crest.velocity).unwrap());
    assert!(row("u").contains(&shown), "{} lacks {shown}", row("u"));
    assert_eq!(mean_error(&[]), None);
    // Another wave has no value of the paper beside it.
    assert_eq!(paper_profile_rmse(0.5, 0.08), None);
    assert!(paper_profile_rmse(0.5, 0.05).is_some());
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_reflected_wave_is_measured_by_the_gauge_pair() {
    // Incident stream-function wave plus a linear reflected wave of amplitude a_R = 0.2 a_1,
    // a_1 the incident wave's first-harmonic amplitude: Kr = 0.2.
    let case = shipped("wave_train_h005.toml");
    let theory = closed_flume_wave(&case);
    let omega = 2.0 * PI / theory.period;
    let t: Vec<f64> = (0..4000).map(|i| i as f64 * 0.005).collect();
    let e: Vec<f64> = t.iter().map(|&t| theory.elevation(0.0, t)).collect();
    let a1 = harmonic_fit(&t, &e, theory.period).unwrap().amplitude;
    let k = theory.k;
    let eta = |x: f64, t: f64| theory.elevation(x, t) + 0.2 * a1 * (k * x + omega * t).cos();
    let log = synthetic_log(&case, &theory, &eta, 0.005, 20.0, (0.0, 0.0));
    let dir = temp_dir("refl");
    std::fs::write(dir.join("probes.csv"), log).unwrap();
    let s = write_wave_train_report(&case, &dir.join("probes.csv"), &dir).unwrap();
    let (a, b, r) = s.reflection.as_ref().unwrap();
    assert_eq!((a.as_str(), b.as_str()), ("gauge_3L", "gauge_3L_q"));
    // Whole periods are not fitted exactly (the window holds a non-integer number of them):
    // a leakage of order 1 / (periods in the window) ~ 1 % of the fitted amplitudes.
    assert!((r.kr - 0.2).abs() < 5e-3, "Kr {}", r.kr);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn wave_loads_find_the_quasi_static_load_the_impact_and_its_duration() {
    // Period T = 1.3 s sampled at 10 kHz: each wave a quasi-static hump Q sin^2 over 0.4 T and
    // an impact on its rise, a triangle of height P and base 2 w (half-height width w).
    let period = 1.3;
    let (q, p, w) = (800.0, 2000.0, 0.01);
    let dt = 1e-4;
    let t: Vec<f64> = (0..(6.0 / dt) as usize).map(|i| i as f64 * dt).collect();
    let arrival = 1.0;
    let v: Vec<f64> = t
        .iter()
        .map(|&t| {
            if t < arrival {
                return 0.0;
            }
            let phase = (t - arrival).rem_euclid(period);
            let hump = if phase < 0.4 * period {
                q * (PI * phase / (0.4 * period)).sin().powi(2)
            } else {
                0.0
            };
            let spike_at = 0.1 * period;
            let spike = (p * (1.0 - (phase - spike_at).abs() / w)).max(0.0);
            hump + spike
        })
        .collect();
    let waves = wave_loads(&t, &v, arrival, period);
    // Windows start T/4 before the arrival, at 0.675 s: 0.675 + 4 x 1.3 = 5.875 s <= 6 s.
    assert_eq!(waves.len(), 4);
    let hump_at_spike = q * (PI * 0.25_f64).sin().powi(2);
    for wv in &waves {
        // The T/20 moving average of a sin^2 hump 0.4 T long loses 1.5 % at its top, and the
        // averaged spike (area P w over a 65 ms window) adds at most where it sits, on the
        // rising flank: within 3 % of Q.
        assert!(
            (wv.quasi_static - q).abs() < 0.03 * q,
            "{}",
            wv.quasi_static
        );
        assert!(
            (wv.peak - (p + hump_at_spike)).abs() < 0.01 * p,
            "{}",
            wv.peak
        );
        // The excess over the quasi-static level at half height: the triangle's half-height
        // width w, shifted by the hump under it (less than 2 %), and one sample.
        let expected = w * (1.0 - (q - hump_at_spike) / (2.0 * p)).clamp(0.0, 2.0) * 2.0 * 0.5;
        assert!(
            (wv.duration - expected).abs() < 0.2 * w,
            "{} vs {expected}",
            wv.duration
        );
    }
}

#[test]
fn breakwater_report_takes_the_rest_reading_as_its_baseline() {
    // The d = 0.266 m case's sensors reading the run's at-rest hydrostatic pressure until the
    // waves come (from t = 3 s), then that plus a quasi-static hump of 600 Pa each period: the
    // report's quasi-static loads are 600 Pa at every wetted sensor, whatever the baseline.
    let case = shipped("breakwater_d0266.toml");
    let dt = 5e-4;
    let n = (9.0 / dt) as usize;
    let mut log = String::from("t");
    for p in &case.probes {
        let _ = write!(log, ",{}", p.name());
    }
    log.push('\n');
    for i in 0..=n {
        let t = i as f64 * dt;
        let _ = write!(log, "{t:e}");
        for p in &case.probes {
            let v = match p {
                mdbc_isph::case::CaseProbe::Pressure { point, .. } => {
                    let rest = (RHO * G * (0.266 - point[1] - 0.005)).max(0.0);
                    let phase = (t - 3.0).rem_euclid(1.3);
                    let hump = if t >= 3.0 && phase < 0.5 {
                        600.0 * (PI * phase / 0.5).sin().powi(2)
                    } else {
                        0.0
                    };
                    rest + hump
                }
                _ => 0.0,
            };
            let _ = write!(log, ",{v:e}");
        }
        log.push('\n');
    }
    let dir = temp_dir("bw");
    std::fs::write(dir.join("probes.csv"), log).unwrap();
    let s = write_breakwater_report(&case, &dir.join("probes.csv"), &dir).unwrap();
    let arrival = s.arrival.unwrap();
    // The T/20-averaged hump passes 0.1 rho g H = 98 Pa about 0.1 s into the wave.
    assert!((3.0..3.2).contains(&arrival), "arrival {arrival}");
    assert_eq!(s.sensors.len(), 6);
    for sn in &s.sensors {
        assert!(sn.waves.len() >= 4, "{}", sn.name);
        let q = sn.mean(|w| w.quasi_static).unwrap();
        // 1.5 % lost to the averaging at the hump's top (as above).
        assert!((q - 600.0).abs() < 0.02 * 600.0, "{}: {q}", sn.name);
    }
    // Goda's wave pressure at S1 from the formula's own numbers (p1, p3, the linear profile
    // between the base of the wall and still water).
    let g = &s.goda;
    let y = 0.2085;
    let expected = g.p3 + (g.p1 - g.p3) * (y - g.wall_base) / (g.still_water - g.wall_base);
    assert!((s.sensors[0].goda - expected).abs() < 1e-9 * expected);
    let text = std::fs::read_to_string(&s.report).unwrap();
    assert!(text.contains("| S1 |") && text.contains("Goda"));
    let _ = std::fs::remove_dir_all(&dir);
}
