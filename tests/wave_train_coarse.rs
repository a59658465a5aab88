//! A coarse wave train: the second wave train of the paper (d = 0.5 m, H = 0.1 m, L = 3.0 m,
//! T = 1.5688 s) made by the piston wave maker in a short channel at dx = 25 mm, the paper's
//! resolution, for 8 s. The three gauges near the paddle must read the target wave height within
//! 10 % on average (15 % each) and the period within 2 % (fitted to the record), and the damping
//! zone must leave little reflection.
//!
//! The channel is two wavelengths long, the second a damping zone, so the waves reflected from
//! the zone are back at the gauges after about 4.5 s. The zone's rate uses
//! `damping_reference_dt = 0.01` s: Eq. 27's factor applied once per 1e-4 s (the paper's step)
//! damps at 25 /s already at the zone's entrance, six times the wave's angular frequency, and the
//! zone then reflects like a wall (Kr = 0.37 measured in this channel, wave heights between
//! 0.09 and 0.17 m along it); once per 0.01 s the rate rises from 0.25 /s at the entrance to
//! past the wave's frequency 1.6 m in, and Kr was 0.02-0.06 without the free-surface interior
//! gate, 0.14 with it (the default since) and is 0.06 with the shipped wave trains' volume-error
//! limit of 1 % (2026-12-25): two gauges over two periods read the wave-to-wave scatter of the
//! train as well as the reflection.

use mdbc_isph::case::run::Run;
use mdbc_isph::case::Case;
use mdbc_isph::validation::report::ProbeTable;
use mdbc_isph::validation::wave_train::PERIODIC_HARMONICS;
use mdbc_isph::waves::analysis::{
    fitted_period, goda_suzuki, harmonic_fit, periodic_fit, zero_up_crossing,
};

/// Length of the channel, m: two wavelengths, the second a damping zone (Eq. 27) in front of
/// the end wall, so the gauges see little of what comes back.
const CHANNEL: f64 = 6.0;
/// End of the run, s.
const T_END: f64 = 8.0;

fn case() -> Case {
    let text = format!(
        r#"
name = "wave-train-coarse"
t_end = {T_END}

[parameters]
dx = 0.025
damping_zone_start = 3.0
damping_zone_end = {CHANNEL}
damping_alpha = 2.0
damping_reference_dt = 0.01
# The adaptive step's cap: 2 ms instead of cfl dx / sqrt(2 g d) = 0.8 ms. The wave's velocities
# (under 0.4 m/s) put the Courant limit at 6 ms, and the first-harmonic heights at the four
# gauges of a test run were the same within 6 % at both caps; 2.5 times fewer steps.
dt_max = 0.002
# As the shipped wave trains: the volume-error source acts on errors up to 1 %, and the
# free-surface particles hold the hydrostatic pressure of half a spacing.
volume_error_limit = 0.01
free_surface_depth = 0.5

[[walls]]
id = 1
points = [[0.0, 0.0], [{CHANNEL}, 0.0], [{CHANNEL}, 0.8]]
fluid_side = "left"

[[walls]]
id = 2
points = [[0.0, 0.8], [0.0, 0.0]]
fluid_side = "left"

[[fluid]]
type = "rectangle"
min = [0.0, 0.0]
max = [{CHANNEL}, 0.5]

[[motions]]
type = "piston"
wall = 2
wave_height = 0.1
wavelength = 3.0
depth = 0.5
ramp = 2.0

[[probes]]
name = "g075"
type = "elevation"
x = 0.75

[[probes]]
name = "g100"
type = "elevation"
x = 1.0

[[probes]]
name = "g150"
type = "elevation"
x = 1.5

[output]
frame_interval = {T_END}
probe_interval = 0.005
format = "vtk"
"#
    );
    Case::parse(&text, "wave-train-coarse").expect("the coarse case parses")
}

/// The part of a probe column at or after `from`: times and values.
fn after(table: &ProbeTable, name: &str, from: f64) -> (Vec<f64>, Vec<f64>) {
    let column = table.column(name).unwrap();
    table
        .t
        .iter()
        .zip(column)
        .filter(|(t, _)| **t >= from)
        .map(|(t, v)| (*t, *v))
        .unzip()
}

#[test]
fn coarse_wave_train_is_within_ten_percent_of_the_target_height() {
    let case = case();
    let maker = case.motions[0].piston().unwrap().unwrap();
    let period = maker.period();
    let dx = case.parameters.dx;
    let dir = std::env::temp_dir().join(format!("mdbc-wave-coarse-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let outcome = Run::start(&case, "", &dir).unwrap().run(|_| {}).unwrap();
    assert_eq!(outcome.failure, None);
    let table = ProbeTable::read(&dir.join("probes.csv")).unwrap();

    // Group velocity of the target wave: the end of the paddle's ramp reaches a gauge at x
    // after ramp + x / c_g; from then on the gauge sees the full wave.
    let kd = maker.k * maker.depth;
    let c = maker.omega / maker.k;
    let cg = 0.5 * c * (1.0 + 2.0 * kd / (2.0 * kd).sinh());
    let (mut first_harmonic, mut crest_to_trough, mut periodic) =
        (Vec::new(), Vec::new(), Vec::new());
    for (name, x) in [("g075", 0.75), ("g100", 1.0), ("g150", 1.5)] {
        let start = maker.ramp + x / cg;
        let (t, eta) = after(&table, name, start);
        let zc = zero_up_crossing(&t, &eta).unwrap();
        let fit = harmonic_fit(&t, &eta, period).unwrap();
        let fit5 = periodic_fit(&t, &eta, period, PERIODIC_HARMONICS).unwrap();
        let fitted = fitted_period(&t, &eta, period, 0.1, PERIODIC_HARMONICS).unwrap();
        let heights: Vec<f64> = zc.waves.iter().map(|w| w.height).collect();
        eprintln!(
            "{name}: from {start:.2} s, waves {heights:.4?}, mean H {:.4} m, T {:.4} s, \
             fitted T {fitted:.4} s, first-harmonic H {:.4} m, periodic H {:.4} m",
            zc.mean_height, zc.mean_period, fit.height, fit5.height
        );
        assert!(
            zc.waves.len() >= 2,
            "{name}: {} complete waves",
            zc.waves.len()
        );
        // One gauge's first harmonic moves with the particle noise of a surface four
        // particles high: the same case with a frame every second (steps land on frame times,
        // so the step sequence differs a little) read 0.1003 instead of 0.0892 m at g100,
        // 0.0947 instead of 0.1015 m at g150. Each gauge within 15 %, their mean (below)
        // within the issue's 10 %.
        assert!(
            (fit.height / maker.height - 1.0).abs() < 0.15,
            "{name}: first-harmonic height {} m",
            fit.height
        );
        // The period of the periodic wave fitted to the whole window, within 2 %: that catches
        // a wave maker at the wrong frequency. It used to be the zero up-crossing period, which
        // with two or three waves rests on two crossings, each moved by the surface's
        // roughness (+-dx / 2 over a slope of omega H / 2 = 0.2 m/s: up to 60 ms). Changes of
        // the solver by round-off (the same equations, the same tolerance) moved the crossing
        // periods at g075 / g100 / g150 from -0.24 / -0.41 / -0.15 % of the paddle's to
        // -2.6 / +2.1 / -4.5 % (the PPE by GMRES) and -4.3 / -0.8 / +0.4 % (the kernel
        // gradient in closed form, commit 61ae268 and again since), the fitted ones from
        // -0.34 / +0.24 / -0.03 % to -0.52 / +0.66 / +0.40 % and -1.86 / -0.06 / -0.91 %. The
        // window, 2.8 periods from the end of the paddle's ramp, holds the ramp's transient
        // and, after 4.5 s, the waves reflected from the damping zone, and the fit reads their
        // beat as well; so 2 % is a bound on the scatter of this short record, not the 1 %
        // the issue asks of the full wave trains (there: docs/VALIDATION.md). On a synthetic
        // record of this length and roughness without them the fit is within 0.2 %, the
        // crossings 0.7 % (tests/wave_theory.rs).
        assert!(
            (fitted / period - 1.0).abs() < 0.02,
            "{name}: fitted period {fitted} s against {period} s"
        );
        first_harmonic.push(fit.height);
        periodic.push(fit5.height);
        crest_to_trough.push(zc.mean_height);
    }
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
    // The wave train's height is that of its first harmonic at the paddle's period; over the
    // three gauges, within 10 % of the target (the issue's bound).
    let h1 = mean(&first_harmonic);
    assert!(
        (h1 / maker.height - 1.0).abs() < 0.10,
        "mean first-harmonic height {h1} m"
    );
    // The periodic wave (five harmonics at the paddle's period), crest to trough, is what the
    // regular-wave theory's H describes: its mean over the gauges within the same 10 %.
    let hp = mean(&periodic);
    assert!(
        (hp / maker.height - 1.0).abs() < 0.10,
        "mean periodic height {hp} m"
    );
    // Crest to trough, a wave also carries the free surface's particle-scale roughness, about
    // +-dx / 2 at a crest and at a trough: the mean zero up-crossing height must lie between
    // 10 % under the target and the target plus dx.
    let hz = mean(&crest_to_trough);
    assert!(
        hz > 0.9 * maker.height && hz < maker.height + dx,
        "mean zero up-crossing height {hz} m"
    );

    // Reflection from the damping zone: the gauges 0.75 m apart (a quarter wavelength) from
    // 4.8 s, when the waves reflected from the zone's entrance have reached both, to the end:
    // 3.2 s, two periods. A sponge with Kr < 0.15 moves the local wave height by under 15 %;
    // the paper's once-per-1e-4 s form left 0.37 here (0.06 with this one; 0.14 with the
    // volume-error limit at its default 0.2 %, 0.02-0.06 before the interior gate became the
    // default).
    let (t, a) = after(&table, "g075", 4.8);
    let (_, b) = after(&table, "g150", 4.8);
    let r = goda_suzuki(&t, &a, &b, 0.75, maker.k, period).unwrap();
    eprintln!(
        "reflection: incident {:.4} m, reflected {:.4} m, Kr {:.3}",
        r.incident_amplitude, r.reflected_amplitude, r.kr
    );
    assert!(r.kr < 0.15, "Kr = {}", r.kr);
    let _ = std::fs::remove_dir_all(&dir);
}
