//! Validation tooling for the dam break of Lobovsky et al. (2014): the shipped data load with
//! the rows and columns of their files, the nRMSE is zero for the measurement against itself
//! and matches hand computations, the noise measure matches a hand computation, plots are valid
//! PNG pictures, the report is written from a probe log alone, the sensor-2 peak check passes
//! and fails where it should, and a coarse dam-break run stays close to the measurement before
//! the impact.

use mdbc_isph::validation::lobovsky::{
    read_band, read_dat, shipped_data_dir, Experiment, Series, ARRIVAL_LEVEL, PRESSURE_SENSORS,
    SECONDARY_AVERAGE, SECONDARY_RISE, SECONDARY_RISE_TIME, SURGE_SETTLE, TANK_LENGTH,
    WATER_LEVEL_GAUGES,
};
use mdbc_isph::validation::nrmse::{interpolate, moving_average, noise_rms, nrmse, nrmse_points};
use mdbc_isph::validation::plot::{draw_png, Chart, Curve, Style, HEIGHT, WIDTH};
use mdbc_isph::validation::report::{ProbeTable, PAPER_NRMSE, PAPER_NRMSE_SECONDARY};
use mdbc_isph::validation::{
    pressure_scale, time_scale, write_report, write_report_with, ReportOptions, D,
};
use std::fs;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

/// A fresh, empty scratch directory for one test.
fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!(
        "mdbc_isph_test_validation_{name}_{}",
        std::process::id()
    ));
    let _ = fs::remove_dir_all(&dir);
    fs::create_dir_all(&dir).unwrap();
    dir
}

/// The data lines of a shipped file, split into columns, read without the crate's loader.
fn data_lines(path: &Path) -> Vec<Vec<f64>> {
    fs::read_to_string(path)
        .unwrap()
        .lines()
        .filter(|l| !l.trim().is_empty() && !l.starts_with('#'))
        .map(|l| l.split_whitespace().map(|c| c.parse().unwrap()).collect())
        .collect()
}

#[test]
fn the_shipped_files_load_with_their_rows_and_columns() {
    let dir = shipped_data_dir();
    let e = Experiment::shipped().unwrap();
    let mut files: Vec<(&str, PathBuf, &Series)> = Vec::new();
    for ((name, file, _), p) in PRESSURE_SENSORS.iter().zip(&e.pressure) {
        assert_eq!(p.name, *name);
        files.push((name, dir.join(file), &p.series));
    }
    for ((name, file, other, _), p) in WATER_LEVEL_GAUGES.iter().zip(&e.water_level) {
        assert_eq!(p.name, *name);
        files.push((name, dir.join(file), &p.series));
        if let Some(o) = other {
            files.push((name, dir.join(o), p.other.as_ref().unwrap()));
        } else {
            assert!(p.other.is_none());
        }
    }
    assert_eq!(files.len(), 11);
    for (name, path, series) in files {
        let lines = data_lines(&path);
        assert!(lines.iter().all(|l| l.len() == 2), "{}", path.display());
        // PROVENANCE.md: 25 001 pressure samples at 20 kHz, 590 water-level samples at 300 Hz.
        let expected = if name.starts_with('P') { 25_001 } else { 590 };
        assert_eq!(lines.len(), expected, "{}", path.display());
        assert_eq!(series.len(), expected);
        assert_eq!(series.t[0], lines[0][0]);
        assert_eq!(series.v[0], lines[0][1]);
        assert_eq!(*series.t.last().unwrap(), lines[expected - 1][0]);
        assert_eq!(*series.v.last().unwrap(), lines[expected - 1][1]);
        assert!(series.t.windows(2).all(|w| w[1] > w[0]));
    }
    // The pressure sampling is 20 kHz: dt sqrt(g/d) = 5e-5 / sqrt(0.3 / 9.81) = 2.859e-4.
    let p1 = &e.probe("P1").unwrap().series;
    let dt = (p1.t[1000] - p1.t[0]) / 1000.0;
    assert!((dt * time_scale() - 5e-5).abs() < 1e-7, "sample step {dt}");
    // H1 starts at the column's height.
    assert_eq!(e.probe("H1").unwrap().series.v[0], 1.0);

    // The repository must not carry the GPL-licensed percentile band.
    let mut stack = vec![dir.clone()];
    while let Some(d) = stack.pop() {
        for entry in fs::read_dir(&d).unwrap() {
            let path = entry.unwrap().path();
            if path.is_dir() {
                stack.push(path);
            } else {
                let name = path.file_name().unwrap().to_string_lossy().to_string();
                assert!(!name.starts_with("Fig31"), "{name} must not be shipped");
            }
        }
    }
    assert!(dir.join("PROVENANCE.md").is_file());
    assert!(dir.join("LICENSE_TNL-SPH").is_file());
}

#[test]
fn loaders_reject_malformed_files() {
    let dir = scratch("malformed");
    let bad = [
        ("three.dat", "# x\n0 1\n1 2 3\n"),
        ("word.dat", "0 1\n1 x\n"),
        ("back.dat", "0 1\n1 2\n0.5 3\n"),
    ];
    for (name, text) in bad {
        let path = dir.join(name);
        fs::write(&path, text).unwrap();
        assert!(read_dat(&path).is_err(), "{name}");
    }
    let path = dir.join("band.csv");
    fs::write(&path, "\"p2.5\",\"median\",\"p97.5\"\n0,1,2\n").unwrap();
    assert!(read_band(&path).is_err());
    fs::write(&path, "\"p2.5\",\"median\",\"p97.5\"\n0,1,2,3\n1,1,2,4\n").unwrap();
    let band = read_band(&path).unwrap();
    assert_eq!(band.t, vec![0.0, 1.0]);
    assert_eq!(band.upper, vec![3.0, 4.0]);

    // A probe log: a last line cut short (a run killed while writing it) is dropped, a bad line
    // elsewhere is an error.
    let path = dir.join("probes.csv");
    fs::write(&path, "t,a,b\n0,1,nan\n0.5,2,3\n1.0,4").unwrap();
    let t = ProbeTable::read(&path).unwrap();
    assert_eq!(t.columns, ["a", "b"]);
    assert_eq!(t.t, vec![0.0, 0.5]);
    assert!(t.column("b").unwrap()[0].is_nan());
    fs::write(&path, "t,a,b\n0,1,2\n0.5,2\n1.0,4,5\n").unwrap();
    assert!(ProbeTable::read(&path).is_err());
    fs::write(&path, "x,a\n0,1\n").unwrap();
    assert!(ProbeTable::read(&path).is_err());
    let _ = fs::remove_dir_all(&dir);
}

#[test]
fn interpolation_is_exact_at_samples_and_linear_between() {
    let t = [0.0, 1.0, 3.0, 3.0, 4.0];
    let v = [1.0, 3.0, -1.0, 5.0, 7.0];
    assert_eq!(interpolate(&t, &v, 0.0), Some(1.0));
    assert_eq!(interpolate(&t, &v, 1.0), Some(3.0));
    assert_eq!(interpolate(&t, &v, 0.25), Some(1.5));
    assert_eq!(interpolate(&t, &v, 2.0), Some(1.0));
    // At a repeated time the later sample holds.
    assert_eq!(interpolate(&t, &v, 3.0), Some(5.0));
    assert_eq!(interpolate(&t, &v, 3.5), Some(6.0));
    assert_eq!(interpolate(&t, &v, 4.0), Some(7.0));
    assert_eq!(interpolate(&t, &v, 4.0001), None);
    assert_eq!(interpolate(&t, &v, -1e-9), None);
    assert_eq!(interpolate(&t, &v, f64::NAN), None);
    assert_eq!(interpolate(&[], &[], 0.0), None);
}

#[test]
fn integrals_are_exact_for_piecewise_linear_series() {
    // The series of the test above, a jump from -1 to 5 at t = 3; trapezoids by hand:
    // [0.25, 1]: (1.5 + 3) / 2 * 0.75; [1, 3]: (3 - 1) / 2 * 2; [3, 3.5]: (5 + 6) / 2 * 0.5.
    let s = Series {
        t: vec![0.0, 1.0, 3.0, 3.0, 4.0],
        v: vec![1.0, 3.0, -1.0, 5.0, 7.0],
    };
    assert_eq!(s.integral(0.25, 3.5), Some(1.6875 + 2.0 + 2.75));
    assert_eq!(s.integral(0.0, 3.0), Some(2.0 + 2.0));
    assert_eq!(s.integral(3.0, 4.0), Some(6.0));
    assert_eq!(s.integral(2.0, 2.0), Some(0.0));
    assert_eq!(s.integral(-1.0, 1.0), None);
    assert_eq!(s.integral(1.0, 4.5), None);
    assert_eq!(s.integral(2.0, 1.0), None);
    let wet = Series {
        t: vec![0.0, 1.0, 2.0],
        v: vec![0.0, f64::NAN, 0.0],
    };
    assert_eq!(wet.integral(0.0, 2.0), None);
}

#[test]
fn nrmse_of_the_measurement_against_itself_is_zero() {
    let e = Experiment::shipped().unwrap();
    for p in e.pressure.iter().chain(&e.water_level) {
        let r = nrmse(&p.series, &p.series, (f64::NEG_INFINITY, f64::INFINITY)).unwrap();
        assert_eq!(r.value, 0.0, "{}", p.name);
        assert_eq!(r.points, p.series.len());
        assert_eq!(r.window, p.series.span().unwrap());
    }
}

#[test]
fn nrmse_matches_hand_computations() {
    // Measured 0, 2, 1, 3 at t = 0..3; simulated the line v = t from two samples, so the
    // interpolated values are 0, 1, 2, 3 and the errors 0, -1, 1, 0: RMSE = sqrt(2 / 4), range
    // 3 - 0 = 3, nRMSE = sqrt(0.5) / 3.
    let m = Series {
        t: vec![0.0, 1.0, 2.0, 3.0],
        v: vec![0.0, 2.0, 1.0, 3.0],
    };
    let s = Series {
        t: vec![0.0, 3.0],
        v: vec![0.0, 3.0],
    };
    let r = nrmse(&m, &s, (0.0, 3.0)).unwrap();
    assert_eq!(r.points, 4);
    assert!((r.rmse - 0.5f64.sqrt()).abs() < 1e-15);
    assert_eq!(r.range, 3.0);
    assert!((r.value - 0.5f64.sqrt() / 3.0).abs() < 1e-15);
    // The window [1, 2] keeps the samples at 1 and 2: errors -1 and 1, range 2 - 1 = 1.
    let r = nrmse(&m, &s, (1.0, 2.0)).unwrap();
    assert_eq!((r.points, r.range, r.rmse, r.value), (2, 1.0, 1.0, 1.0));
    // A simulation that ends at t = 2 is compared at t = 0, 1, 2 only: errors 0, -1, 1, range 2.
    let short = Series {
        t: vec![0.0, 2.0],
        v: vec![0.0, 2.0],
    };
    let r = nrmse(&m, &short, (0.0, 3.0)).unwrap();
    assert_eq!(r.points, 3);
    assert!((r.value - (2.0f64 / 3.0).sqrt() / 2.0).abs() < 1e-15);
    // A NaN in the simulation drops the samples it touches.
    let gap = Series {
        t: vec![0.0, 1.0, 2.0, 3.0],
        v: vec![0.0, f64::NAN, 2.0, 3.0],
    };
    let r = nrmse(&m, &gap, (0.0, 3.0)).unwrap();
    assert_eq!(r.points, 3);
    // No overlap, or a constant measurement: no value.
    assert!(nrmse(&m, &s, (5.0, 6.0)).is_none());
    let flat = Series {
        t: vec![0.0, 1.0],
        v: vec![2.0, 2.0],
    };
    assert!(nrmse(&flat, &s, (0.0, 3.0)).is_none());

    // The measured H1 raised by 0.01 over t sqrt(g/d) in [0, 2]: RMSE 0.01 exactly (up to
    // rounding), nRMSE 0.01 over the measurement's range in that window.
    let h1 = Experiment::shipped()
        .unwrap()
        .probe("H1")
        .unwrap()
        .series
        .clone();
    let raised = Series {
        t: h1.t.clone(),
        v: h1.v.iter().map(|v| v + 0.01).collect(),
    };
    let (mut lo, mut hi, mut n) = (f64::INFINITY, f64::NEG_INFINITY, 0);
    for (&t, &v) in h1.t.iter().zip(&h1.v) {
        if (0.0..=2.0).contains(&t) {
            lo = lo.min(v);
            hi = hi.max(v);
            n += 1;
        }
    }
    let r = nrmse(&h1, &raised, (0.0, 2.0)).unwrap();
    assert_eq!(r.points, n);
    assert_eq!(r.range, hi - lo);
    assert!((r.value - 0.01 / (hi - lo)).abs() < 1e-12, "{}", r.value);

    // Points against a given range: front at 3 and 4 where the simulation says 3.1 and 3.8,
    // RMSE sqrt((0.01 + 0.04) / 2), over a range of 2.
    let front = Series {
        t: vec![0.0, 1.0, 2.0],
        v: vec![2.0, 3.1, 3.8],
    };
    let r = nrmse_points(&[(1.0, 3.0), (2.0, 4.0), (9.0, 5.0)], &front, 2.0).unwrap();
    assert_eq!(r.points, 2);
    assert!((r.value - (0.025f64).sqrt() / 2.0).abs() < 1e-15);
}

#[test]
fn noise_is_the_rms_about_the_moving_average() {
    // 1 ms samples of 10 + a (-1)^i, a 5 ms average (five samples, i - 2..=i + 2): the mean of
    // five alternating values is 10 + a (-1)^i / 5, so the signal minus it is +-4a/5 everywhere
    // away from the ends, and the RMS 0.8 a.
    let a = 0.3;
    let t: Vec<f64> = (0..200).map(|i| i as f64 * 1e-3).collect();
    let v: Vec<f64> = (0..200)
        .map(|i| 10.0 + if i % 2 == 0 { a } else { -a })
        .collect();
    let mean = moving_average(&t, &v, 5.0e-3 + 1e-9);
    assert!((mean[100] - (10.0 + a / 5.0)).abs() < 1e-12);
    assert!((mean[0] - (10.0 + a / 3.0)).abs() < 1e-12, "{}", mean[0]);
    let s = Series { t, v };
    let rms = noise_rms(&s, 5.0e-3 + 1e-9, (0.01, 0.19)).unwrap();
    assert!((rms - 0.8 * a).abs() < 1e-12, "{rms}");
    // A smooth signal has next to no noise: a line is its own moving average away from the ends.
    let line = Series {
        t: s.t.clone(),
        v: s.t.iter().map(|t| 3.0 * t).collect(),
    };
    assert!(noise_rms(&line, 5e-3, (0.01, 0.19)).unwrap() < 1e-12);
    assert!(noise_rms(&line, 5e-3, (1.0, 2.0)).is_none());
}

#[test]
fn front_arrivals_come_from_the_gauges_and_sensor_1() {
    let e = Experiment::shipped().unwrap();
    let arrivals = e.front_arrivals();
    let x: Vec<f64> = arrivals.iter().map(|a| a.1 * D).collect();
    assert_eq!(x.len(), 3);
    for (got, want) in x.iter().zip([0.865, 1.114, 1.3625]) {
        assert!((got - want).abs() < 1e-12);
    }
    let t: Vec<f64> = arrivals.iter().map(|a| a.0).collect();
    let wall = e.wall_arrival().unwrap();
    assert!(
        t.windows(2).all(|w| w[1] > w[0]) && wall > t[2],
        "{t:?} {wall}"
    );
    // H2's record first exceeds 0.01 d between the samples at 0.991 (0.0068) and 1.010 (0.016).
    assert!(t[0] > 0.991 && t[0] < 1.011, "{}", t[0]);
    assert_eq!(
        e.probe("H2").unwrap().series.first_crossing(ARRIVAL_LEVEL),
        Some(t[0])
    );
    // Sensor 1 rises at t = 0.427 s: the README's measured arrival at the far wall, 0.43 s.
    assert!(
        (wall * time_scale() - 0.427).abs() < 0.002,
        "{} s",
        wall * time_scale()
    );
    assert!(TANK_LENGTH / D > arrivals[2].1);
}

#[test]
fn the_secondary_wave_is_found_where_a_synthetic_record_rises() {
    // Dry to t = 1, a surge to 0.2 by t = 1.5, a slow filling of 0.02 per unit of time (the
    // first stage's, measured up to 0.1 per unit), then a bore from t = 5: 0.3 within 0.3.
    let level = |t: f64| match t {
        t if t < 1.0 => 0.0,
        t if t < 1.5 => 0.4 * (t - 1.0),
        t if t < 5.0 => 0.2 + 0.02 * (t - 1.5),
        t if t < 5.3 => 0.27 + (t - 5.0),
        _ => 0.57,
    };
    let t: Vec<f64> = (0..=3000).map(|i| i as f64 * 3e-3).collect();
    let record = Series {
        v: t.iter().map(|&t| level(t)).collect(),
        t,
    };
    let arrival = record.secondary_wave_arrival().unwrap();
    // The averaged rise reaches 0.05 once the later average's window has climbed the bore by
    // about that much: the arrival lies at most a rise time and an average's width before the
    // bore's foot (here 0.2, the averages over [4.8, 4.9] and [5.0, 5.1] 0.053 apart).
    let lead = SECONDARY_RISE_TIME + SECONDARY_AVERAGE;
    assert!(arrival > 5.0 - lead && arrival <= 5.0, "arrival {arrival}");
    // The surge's own rise (0.4 per unit, 0.08 within the rise time) was not taken for it: the
    // search starts SURGE_SETTLE after the wetting. Without a bore, none is found.
    let calm = Series {
        v: record.t.iter().map(|&t| level(t.min(4.9))).collect(),
        t: record.t.clone(),
    };
    assert_eq!(calm.secondary_wave_arrival(), None);
    // A record that starts wet (H1, inside the column) and falls is searched from its start.
    let falling = Series {
        v: record
            .t
            .iter()
            .map(|&t| if t < 6.0 { 1.0 - 0.1 * t } else { 0.7 })
            .collect(),
        t: record.t.clone(),
    };
    let a = falling.secondary_wave_arrival().unwrap();
    assert!(a > 6.0 - lead && a <= 6.0, "{a}");
}

#[test]
fn the_measured_secondary_wave_runs_back_from_the_far_wall() {
    let e = Experiment::shipped().unwrap();
    let mut ends = Vec::new();
    for p in &e.water_level {
        let end = p.first_stage_end().unwrap();
        for s in std::iter::once(&p.series).chain(&p.other) {
            let a = s.secondary_wave_arrival().unwrap();
            assert!(a >= end);
            // A bore: within one unit of time after the arrival the level rises by at least
            // 0.09 within a rise time (the records: 0.095 at H1 to 0.35 at H4) ...
            let rise = |t: f64| {
                let late = t + SECONDARY_RISE_TIME;
                s.mean_in(late, late + SECONDARY_AVERAGE).unwrap()
                    - s.mean_in(t, t + SECONDARY_AVERAGE).unwrap()
            };
            let steps = |a: f64, b: f64| (0..100).map(move |i| a + (b - a) * i as f64 / 100.0);
            let bore = steps(a, a + 1.0).map(rise).fold(f64::MIN, f64::max);
            assert!(bore > 0.09, "{}: bore rises {bore}", p.name);
            // ... while up to half a unit before it the first stage fills at most 0.4 of
            // SECONDARY_RISE that fast (the records: 0.012-0.020).
            let wet = s.first_crossing(ARRIVAL_LEVEL).unwrap();
            let from = if wet > s.t[0] {
                wet + SURGE_SETTLE
            } else {
                s.t[0]
            };
            let calm = steps(from, a - 0.5).map(rise).fold(f64::MIN, f64::max);
            assert!(
                calm < 0.4 * SECONDARY_RISE,
                "{}: first stage rises {calm}",
                p.name
            );
        }
        ends.push(end);
    }
    // The gauges nearest the far wall see it first: H4, H3, H2, then H1, in the order of their
    // distance from the wall, after the splash-down (t sqrt(g/d) about 5 at the far wall).
    assert!(ends.windows(2).all(|w| w[0] > w[1]), "{ends:?}");
    assert!(ends[3] > 5.0 && ends[0] < 10.0, "{ends:?}");
}

/// Whether the report has the arrivals table with a row per gauge H2-H4.
fn report_mentions_arrivals(report: &Path) -> bool {
    let text = fs::read_to_string(report).unwrap();
    let Some((_, arrivals)) = text.split_once("## Arrivals") else {
        return false;
    };
    ["H2", "H3", "H4"].iter().all(|g| {
        arrivals
            .lines()
            .any(|l| l.starts_with(&format!("| {g} | ")))
    }) && ["H2 to H3", "H3 to H4", "H4 to wall"].iter().all(|leg| {
        arrivals
            .lines()
            .any(|l| l.starts_with(&format!("| {leg} | ")))
    })
}

/// Checks the PNG signature and header and returns the decoded RGB pixels.
fn read_png(path: &Path) -> Vec<u8> {
    let bytes = fs::read(path).unwrap();
    assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n", "{}", path.display());
    assert_eq!(&bytes[12..16], b"IHDR");
    let w = u32::from_be_bytes(bytes[16..20].try_into().unwrap());
    let h = u32::from_be_bytes(bytes[20..24].try_into().unwrap());
    assert_eq!((w, h), (WIDTH, HEIGHT));
    // A chart with text, axes and curves compresses to well over 5 kB; a blank one to under 3.
    assert!(
        bytes.len() > 5_000,
        "{}: {} bytes",
        path.display(),
        bytes.len()
    );
    assert!(bytes.len() < 2_000_000);
    let decoder = png::Decoder::new(std::io::Cursor::new(bytes));
    let mut reader = decoder.read_info().unwrap();
    let mut buf = vec![0; reader.output_buffer_size().unwrap()];
    let info = reader.next_frame(&mut buf).unwrap();
    assert_eq!((info.width, info.height), (WIDTH, HEIGHT));
    assert_eq!(info.color_type, png::ColorType::Rgb);
    buf.truncate(info.buffer_size());
    buf
}

/// Whether some pixel is pure-ish red (a simulated curve), black (text, axes) and white.
fn has_colours(rgb: &[u8]) -> (bool, bool, bool) {
    let px = rgb.chunks(3);
    let red = px.clone().any(|p| p[0] > 180 && p[1] < 80 && p[2] < 80);
    let black = px.clone().any(|p| p.iter().all(|&c| c < 40));
    let white = px.clone().any(|p| p.iter().all(|&c| c > 250));
    (red, black, white)
}

#[test]
fn plots_are_valid_png_pictures() {
    let dir = scratch("plots");
    let t: Vec<f64> = (0..1000).map(|i| i as f64 * 0.01).collect();
    let m: Vec<f64> = t.iter().map(|t| t.sin()).collect();
    let mut s: Vec<f64> = t.iter().map(|t| 0.9 * (t - 0.1).sin()).collect();
    s[500] = f64::NAN;
    let path = dir.join("chart.png");
    draw_png(
        &path,
        &Chart {
            title: "test chart: p / (ρ g d)".into(),
            x_label: "t √(g/d)".into(),
            y_label: "value".into(),
            x_range: Some((0.0, 8.0)),
            curves: vec![
                Curve {
                    label: "measured".into(),
                    t: &t,
                    v: &m,
                    style: Style::Measured,
                },
                Curve {
                    label: "simulated".into(),
                    t: &t,
                    v: &s,
                    style: Style::Simulated,
                },
                Curve {
                    label: "points".into(),
                    t: &t[..3],
                    v: &m[..3],
                    style: Style::Points,
                },
            ],
            area: None,
        },
    )
    .unwrap();
    let rgb = read_png(&path);
    assert_eq!(has_colours(&rgb), (true, true, true));
    assert!(!dir.join("chart.png.tmp").exists());
    let _ = fs::remove_dir_all(&dir);
}

/// Writes a probe log with the given columns, sampled at `dt` seconds from 0 to `t_end`.
fn write_probes(path: &Path, columns: &[(&str, &dyn Fn(f64) -> f64)], dt: f64, t_end: f64) {
    let mut text = String::from("t");
    for (name, _) in columns {
        text.push(',');
        text.push_str(name);
    }
    text.push('\n');
    let n = (t_end / dt).round() as usize;
    for i in 0..=n {
        let t = i as f64 * dt;
        text.push_str(&format!("{t:e}"));
        for (_, f) in columns {
            let v = f(t);
            if v.is_nan() {
                text.push_str(",nan");
            } else {
                text.push_str(&format!(",{v:e}"));
            }
        }
        text.push('\n');
    }
    fs::write(path, text).unwrap();
}

/// A probe-log column: its value at time t in s.
type Column<'a> = Box<dyn Fn(f64) -> f64 + 'a>;

/// A function of t in s giving the measured value of `series` in SI units (scaled by `scale`),
/// interpolated: the measurement itself as a simulation would log it.
fn measured_si(series: &Series, scale: f64) -> impl Fn(f64) -> f64 + '_ {
    move |t| interpolate(&series.t, &series.v, t / time_scale()).map_or(f64::NAN, |v| v * scale)
}

#[test]
fn a_report_of_the_measurement_resampled_shows_small_errors() {
    let dir = scratch("report");
    let e = Experiment::shipped().unwrap();
    let arrivals = e.front_arrivals();
    let front = |t: f64| {
        // Linear between the measured arrivals, from the column's face at t = 0 to the wall.
        let mut pts = vec![(0.0, 0.6 / D)];
        pts.extend(arrivals.iter().copied());
        pts.push((e.wall_arrival().unwrap(), TANK_LENGTH / D));
        pts.push((100.0, TANK_LENGTH / D));
        let (ts, xs): (Vec<f64>, Vec<f64>) = pts.into_iter().unzip();
        interpolate(&ts, &xs, t / time_scale()).map_or(f64::NAN, |x| x * D)
    };
    let p = |name: &str| &e.probe(name).unwrap().series;
    let ps = pressure_scale();
    let columns: Vec<(&str, Column)> = vec![
        ("P1", Box::new(measured_si(p("P1"), ps))),
        ("P2", Box::new(measured_si(p("P2"), ps))),
        ("P3", Box::new(measured_si(p("P3"), ps))),
        ("P4", Box::new(measured_si(p("P4"), ps))),
        ("H1", Box::new(measured_si(p("H1"), D))),
        ("H2", Box::new(measured_si(p("H2"), D))),
        ("H3", Box::new(measured_si(p("H3"), D))),
        ("H4", Box::new(measured_si(p("H4"), D))),
        ("front", Box::new(front)),
    ];
    let refs: Vec<(&str, &dyn Fn(f64) -> f64)> =
        columns.iter().map(|(n, f)| (*n, f.as_ref())).collect();
    let csv = dir.join("probes.csv");
    // 1 ms steps to 1.2 s (t sqrt(g/d) to 6.9): past the impact and the noise window.
    write_probes(&csv, &refs, 1e-3, 1.2);
    let out = dir.join("report");
    let summary = write_report(&csv, None, &out).unwrap();

    assert_eq!(summary.probes.len(), 9);
    for (p, (name, paper)) in summary.probes.iter().zip(PAPER_NRMSE) {
        assert_eq!((p.name.as_str(), p.paper), (name, paper));
        let n = p.nrmse.unwrap_or_else(|| panic!("{name}: no nRMSE"));
        // Water levels (300 Hz) resampled at 1 kHz are compared at their own samples: only the
        // interpolation between the 1 ms samples separates them, and their curves are smooth
        // on that scale. The front, straight between the arrivals, is cut at its corners by the
        // 1 ms samples: at most its speed (about 8 d/s) times 0.5 ms, 0.004 d, against a travel
        // of 3.4 d. The pressures (20 kHz) lose the noise between 1 ms samples, which over the
        // impact's range (about 3) stays below 0.01.
        let bound = match name {
            "front" => 2e-3,
            n if n.starts_with('P') => 0.01,
            _ => 1e-3,
        };
        assert!(n.value < bound, "{name}: nRMSE {}", n.value);
        assert!(!p
            .note
            .as_deref()
            .unwrap_or("")
            .contains("before the impact"));
    }
    // The other series of H2-H4 differ from the one compared with: that is the spread.
    for name in ["H2", "H3", "H4"] {
        let o = summary.probe(name).unwrap().other_series.unwrap();
        assert!(o.value > 0.01 && o.value < 0.5, "{name}: {}", o.value);
    }
    assert!(summary.probe("H1").unwrap().other_series.is_none());
    assert_eq!(summary.probe("front").unwrap().nrmse.unwrap().points, 3);
    // The levels are compared over their first stage, and over the secondary wave where the
    // log (to t sqrt(g/d) = 6.9) reaches past its arrival: at H3 (6.44) and H4 (5.24).
    for (name, paper) in PAPER_NRMSE_SECONDARY {
        let p = summary.probe(name).unwrap();
        let st = p.stages.as_ref().unwrap();
        assert_eq!(st.paper_secondary, paper);
        let first = p.nrmse.unwrap();
        assert!(first.window.1 <= st.first_stage_end, "{name}: {first:?}");
        let whole = st.whole.unwrap();
        match name {
            "H3" | "H4" => {
                let sec = st.secondary.unwrap();
                // The resampling errs most on the bore's front, which rises up to about 3 d per
                // unit of t sqrt(g/d): at most 0.009 d at a corner of the record, half a 1 ms
                // sample (0.0029) from a sample. The bound, 0.01 of the window's range of about
                // 0.2, is an RMSE of 0.002 d, a quarter of that corner error (measured: 0.0023,
                // an RMSE of 0.0005 d, at H3).
                assert!(
                    sec.window.0 >= st.first_stage_end && sec.value < 0.01,
                    "{name}: {sec:?}"
                );
                // The windows split the whole one; a sample at the split time counts in both.
                let parts = first.points + sec.points;
                assert!(parts == whole.points || parts == whole.points + 1, "{name}");
            }
            _ => assert!(st.secondary.is_none(), "{name}"),
        }
    }
    assert!(summary.probe("P1").unwrap().stages.is_none());
    // The resampled levels are the measurement's, so they reach ARRIVAL_LEVEL at H2-H4 within a
    // 1 ms sample of the measured records.
    let names: Vec<&str> = summary
        .gauge_arrivals
        .iter()
        .map(|a| a.name.as_str())
        .collect();
    assert_eq!(names, ["H2", "H3", "H4"]);
    for a in &summary.gauge_arrivals {
        assert!(a.difference().unwrap().abs() * time_scale() < 1e-3, "{a:?}");
    }
    assert!(report_mentions_arrivals(&summary.report));
    // The resampled P1 rises within a 1 ms sample of the measured one.
    let wall = summary.wall_arrival;
    assert!(
        wall.difference().unwrap().abs() * time_scale() < 1e-3,
        "{wall:?}"
    );
    // The front's speeds between the arrivals, by hand from the records with the threshold
    // crossings interpolated between samples: H2 0.99776, H3 1.64040, H4 2.14711 (level 0.01 d)
    // and sensor 1 2.44310 (0.05 rho g d), in t sqrt(g/d); over 0.249, 0.2485 and 0.2475 m
    // that is 2.2156, 2.8044 and 4.7816 m/s (the hand values rounded to 1e-4).
    let legs: Vec<(&str, &str)> = summary
        .front_speeds
        .iter()
        .map(|f| (f.from.as_str(), f.to.as_str()))
        .collect();
    assert_eq!(legs, [("H2", "H3"), ("H3", "H4"), ("H4", "wall")]);
    for (f, hand) in summary.front_speeds.iter().zip([2.2156, 2.8044, 4.7816]) {
        let measured = f.measured.unwrap();
        assert!((measured - hand).abs() < 1e-3, "{f:?}");
        // The "run" is the measurement resampled at 1 ms: each arrival within a sample of the
        // measured one (above), so each leg's 52-112 ms within 2 ms, its speed within 4 %.
        let simulated = f.simulated.unwrap();
        assert!((simulated - measured).abs() < 0.04 * measured, "{f:?}");
    }
    // Noise: the resampled pressure has some (1 ms samples of the 20 kHz record), the
    // measurement more (the full 20 kHz record).
    for n in &summary.noise {
        let (s, m) = (n.simulated.unwrap(), n.measured.unwrap());
        assert!(s > 0.0 && m > 0.0 && s <= m * 1.5, "{}: {s} {m}", n.name);
    }
    assert!(summary.peak.is_none());

    // The files.
    assert_eq!(summary.plots.len(), 9);
    for plot in &summary.plots {
        let rgb = read_png(plot);
        assert_eq!(has_colours(&rgb), (true, true, true), "{}", plot.display());
    }
    let report = fs::read_to_string(&summary.report).unwrap();
    for (name, paper) in PAPER_NRMSE {
        let row = report
            .lines()
            .find(|l| l.starts_with(&format!("| {name} |")))
            .unwrap_or_else(|| panic!("no row for {name}:\n{report}"));
        assert!(row.contains(&format!("| {paper} |")), "{row}");
    }
    assert!(report.contains("Not checked: no percentile band file"));
    assert!(report.contains("![P2](P2.png)"));
    let _ = fs::remove_dir_all(&dir);
}

#[test]
fn the_sensor_2_peak_check_passes_and_fails_where_it_should() {
    let dir = scratch("peak");
    // A band with its median peak 1.9 at t sqrt(g/d) = 2.6, between 1.7 and 2.1 there.
    let band = dir.join("band.csv");
    let mut text = String::from("\"p2.5\",\"median\",\"p97.5\"\n");
    for i in 0..=3000 {
        let t = i as f64 * 1e-3 + 1.5;
        let bump = (-((t - 2.6) / 0.05).powi(2)).exp();
        text.push_str(&format!(
            "{t},{},{},{}\n",
            1.7 * bump,
            1.9 * bump,
            2.1 * bump + 0.05
        ));
    }
    fs::write(&band, text).unwrap();
    let cases = [
        // (peak time, peak value, time ok, value ok)
        (2.65, 1.95, true, true),
        (2.75, 1.95, false, true),
        (2.58, 2.5, true, false),
        (2.45, 1.2, false, false),
    ];
    for (k, (t_peak, p_peak, time_ok, value_ok)) in cases.into_iter().enumerate() {
        let csv = dir.join(format!("probes_{k}.csv"));
        let p2 = move |t: f64| {
            let ts = t / time_scale();
            p_peak * (-((ts - t_peak) / 0.03).powi(2)).exp() * pressure_scale()
        };
        write_probes(&csv, &[("P2", &p2)], 2e-4, 0.6);
        let out = dir.join(format!("report_{k}"));
        let summary = write_report_with(
            &csv,
            &out,
            &ReportOptions {
                band_file: Some(&band),
                ..ReportOptions::default()
            },
        )
        .unwrap();
        // Only P2 is logged: the other probes say so and have no value.
        let h1 = summary.probe("H1").unwrap();
        assert!(h1.nrmse.is_none() && h1.note.as_deref() == Some("no column `H1` in the run"));
        assert!(summary.probe("front").unwrap().nrmse.is_none());
        let c = summary.peak.unwrap();
        assert!((c.band_time - 2.6).abs() < 1e-9);
        assert!((c.band_median - 1.9).abs() < 1e-9);
        assert!((c.band_lower - 1.7).abs() < 1e-9 && (c.band_upper - 2.15).abs() < 1e-9);
        let (t, p) = c.simulated.unwrap();
        // Sampled every 2e-4 s (1.1e-3 in t sqrt(g/d)): the peak is found to that.
        assert!(
            (t - t_peak).abs() < 2e-3 && (p - p_peak).abs() < 1e-2,
            "{t} {p}"
        );
        assert_eq!((c.time_ok, c.value_ok), (time_ok, value_ok), "case {k}");
        // The impulses over t sqrt(g/d) 2.4-2.8: the band's bumps (e-folding half width 0.05)
        // lie inside to 4 widths, where erf(4) = 1 - 1.5e-8, so each integrates to its height
        // times 0.05 sqrt(pi), the upper one plus its offset 0.05 over the window's 0.4. The
        // simulated pulse (half width 0.03) lies inside to 5 widths in the cases peaking at
        // 2.65 and 2.58, to 1.67 (erf = 0.982) at 2.75 and 2.45, so there it loses about 1 %
        // of its area. The trapezoidal rule on samples 1/26 and 1/50 of a width apart is
        // exact to far better than the 1e-4 asked here.
        let area = |height: f64, width: f64| height * width * std::f64::consts::PI.sqrt();
        assert!((c.band_impulse - area(1.9, 0.05)).abs() < 1e-4 * area(1.9, 0.05));
        assert!((c.band_impulse_lower - area(1.7, 0.05)).abs() < 1e-4);
        assert!((c.band_impulse_upper - area(2.1, 0.05) - 0.05 * 0.4).abs() < 1e-4);
        let j = c.simulated_impulse.unwrap();
        if k % 2 == 0 {
            assert!(
                (j - area(p_peak, 0.03)).abs() < 1e-4 * area(p_peak, 0.03),
                "{k} {j}"
            );
        } else {
            let inside = 0.5 * (1.0 + 0.981_578);
            assert!((j / area(p_peak, 0.03) - inside).abs() < 1e-4, "{k} {j}");
        }
        let report = fs::read_to_string(&summary.report).unwrap();
        let verdict = if time_ok && value_ok {
            "**Passed**"
        } else {
            "**Not passed**"
        };
        assert!(report.contains(verdict), "case {k}:\n{report}");
        // The P2 plot shows the band: light blue pixels.
        let rgb = read_png(&out.join("P2.png"));
        assert!(rgb
            .chunks(3)
            .any(|p| p[2] > 200 && p[0] < 215 && p[0] > 150 && p[1] > 180));
    }
    // A run that ends before the impact cannot pass.
    let csv = dir.join("short.csv");
    write_probes(&csv, &[("P2", &|_| 0.0)], 1e-3, 0.4);
    let summary = write_report_with(
        &csv,
        &dir.join("short"),
        &ReportOptions {
            band_file: Some(&band),
            ..ReportOptions::default()
        },
    )
    .unwrap();
    let c = summary.peak.unwrap();
    assert!(c.simulated.is_none() && !c.passed());
    assert!(c.simulated_impulse.is_none());
    let _ = fs::remove_dir_all(&dir);
}

#[test]
fn a_coarse_dam_break_follows_the_measurement_before_the_impact() {
    let dir = scratch("dambreak");
    let run = dir.join("run");
    let status = Command::new(env!("CARGO_BIN_EXE_mdbc-isph"))
        .args(["dambreak", "--out"])
        .arg(&run)
        .args([
            "--dx",
            "0.02",
            "--t-end",
            "0.45",
            "--frame-interval",
            "0.15",
        ])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .status()
        .unwrap();
    assert!(status.success(), "mdbc-isph dambreak failed: {status}");
    let summary = write_report(&run.join("probes.csv"), None, &dir.join("report")).unwrap();
    let front = summary.probe("front").unwrap().nrmse.unwrap();
    let h1 = summary.probe("H1").unwrap().nrmse.unwrap();
    let value = |name: &str| summary.probe(name).unwrap().nrmse.map(|n| n.value);
    println!(
        "dx = 0.02, t <= 0.45 s: front nRMSE {:.4} ({} arrivals, RMSE {:.1} mm), H1 {:.4} \
         (RMSE {:.1} mm over t sqrt(g/d) {:.2}-{:.2}); H2 {:?}, H3 {:?}, H4 {:?}",
        front.value,
        front.points,
        front.rmse * D * 1e3,
        h1.value,
        h1.rmse * D * 1e3,
        h1.window.0,
        h1.window.1,
        value("H2"),
        value("H3"),
        value("H4"),
    );
    let wall = summary.wall_arrival;
    println!(
        "far wall reached at t sqrt(g/d) = {:?}, measured {:?}; gauges {:?}",
        wall.simulated, wall.measured, summary.gauge_arrivals
    );
    // The run covers the first stage: the collapse and the surge up to the impact (measured at
    // the far wall at t sqrt(g/d) = 2.44), every gauge arrival included.
    assert_eq!(front.points, 3);
    assert!(h1.window.1 > 2.5, "H1 compared up to {}", h1.window.1);
    // Measured at dx = 0.02 (15 particles over the column's height), with two states of the
    // solver's numerics: front 0.042 and 0.024, H1 0.045 and 0.047, against the paper's 0.0331
    // and 0.0263 at a finer resolution. The bounds, 0.07 both, leave a margin of 1.5 over the
    // worst. Front: 0.07 is a mean position error of 71 mm, an arrival about 28 ms off at the
    // surge's 2.5 m/s; the shallow-water (Ritter) front, 2 sqrt(g d) = 3.4 m/s, scores 0.35 and
    // a column that does not move 0.55. H1: 0.07 is a mean level error of 6 mm over the fall of
    // 91 mm in the window; a column that does not fall scores 0.51.
    assert!(front.value < 0.07, "front nRMSE {}", front.value);
    assert!(h1.value < 0.07, "H1 nRMSE {}", h1.value);
    // The far wall is reached within 0.2 (35 ms) of the measurement (measured: 4 ms late and
    // 22 ms early with the two states above; the README's dx = 0.01 run, 10 ms early).
    let dt = wall.difference().expect("the run's P1 rises before 0.45 s");
    assert!(dt.abs() < 0.2, "arrival at the wall {dt} off");
    // The pressures are compared too, but before the impact they are not comparable with the
    // paper, and the report says so.
    for name in ["P1", "P2", "P3", "P4"] {
        let note = summary
            .probe(name)
            .unwrap()
            .note
            .clone()
            .unwrap_or_default();
        assert!(note.contains("before the impact"), "{name}: {note:?}");
    }
    let _ = fs::remove_dir_all(&dir);
}

#[test]
fn a_coarse_dam_break_reads_the_far_wall_pressures() {
    // The shipped case at dx = 20 mm for its whole 3 s (15 particles over the column's height;
    // about 1,400 steps, a few seconds of wall-clock), through the impact, the run-up and the
    // splash-down, compared with the measured pressures over t sqrt(g/d) = 0-7.1.
    let dir = scratch("dambreak_pressures");
    let run = dir.join("run");
    let status = Command::new(env!("CARGO_BIN_EXE_mdbc-isph"))
        .args(["validate", "dambreak", "--dx", "0.02", "--out"])
        .arg(&run)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .status()
        .unwrap();
    assert!(
        status.success(),
        "mdbc-isph validate dambreak failed: {status}"
    );
    let summary = write_report(&run.join("probes.csv"), None, &dir.join("report")).unwrap();
    // Measured at dx = 20 mm, two realisations each (PPE tolerance 1e-6 and 1.1e-6), with and
    // without `free_surface_connected`: P1-P4 0.115-0.117 / 0.152-0.156 / 0.175-0.181 /
    // 0.253-0.258 (0.07-0.10 / 0.10-0.11 / 0.11-0.12 / 0.14-0.15 at dx = 5 mm, the paper's
    // 0.073 / 0.077 / 0.087 / 0.14). The bounds leave 1.3 times the worst. For scale: a sensor
    // that reads nothing scores 0.24 / 0.36 / 0.40 / 0.47, and the measurement itself moved by
    // 17 ms (0.1 in t sqrt(g/d)) 0.094 / 0.106 / 0.096 / 0.052, the impact's spike being most
    // of what a time error costs.
    for (name, bound) in [("P1", 0.15), ("P2", 0.20), ("P3", 0.23), ("P4", 0.33)] {
        let probe = summary.probe(name).unwrap();
        let nrmse = probe.nrmse.unwrap();
        println!(
            "dx = 0.02, 3 s: {name} nRMSE {:.4} over t sqrt(g/d) {:.2}-{:.2}",
            nrmse.value, nrmse.window.0, nrmse.window.1
        );
        assert!(probe.note.is_none(), "{name}: {:?}", probe.note);
        assert!(
            nrmse.window.1 > 7.0,
            "{name} compared up to {}",
            nrmse.window.1
        );
        assert!(
            nrmse.value < bound,
            "{name} nRMSE {} (bound {bound})",
            nrmse.value
        );
    }
    let _ = fs::remove_dir_all(&dir);
}
