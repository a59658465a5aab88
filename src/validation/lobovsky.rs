//! The measured series of the dam break of Lobovsky et al. (2014), H = 300 mm, in their
//! non-dimensional form (see `data/lobovsky2014/PROVENANCE.md`).

use super::{ValidationError, D};
use crate::math::Real;
use std::fs;
use std::path::{Path, PathBuf};

/// A time series: times and values, both non-dimensional.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Series {
    /// Times, `t sqrt(g/d)`, non-decreasing.
    pub t: Vec<Real>,
    /// Values at those times.
    pub v: Vec<Real>,
}

impl Series {
    /// Samples.
    pub fn len(&self) -> usize {
        self.t.len()
    }

    /// Whether there is no sample.
    pub fn is_empty(&self) -> bool {
        self.t.is_empty()
    }

    /// First and last time, if any sample.
    pub fn span(&self) -> Option<(Real, Real)> {
        Some((*self.t.first()?, *self.t.last()?))
    }

    /// The samples with `a <= t <= b`.
    pub fn window(&self, a: Real, b: Real) -> Series {
        let (t, v) = self
            .t
            .iter()
            .zip(&self.v)
            .filter(|(&t, _)| t >= a && t <= b)
            .map(|(&t, &v)| (t, v))
            .unzip();
        Series { t, v }
    }

    /// The largest finite value with `a <= t <= b` and its time (the first if repeated).
    pub fn max_in(&self, a: Real, b: Real) -> Option<(Real, Real)> {
        let mut best: Option<(Real, Real)> = None;
        for (&t, &v) in self.t.iter().zip(&self.v) {
            if t >= a && t <= b && v.is_finite() && best.map_or(true, |(_, m)| v > m) {
                best = Some((t, v));
            }
        }
        best
    }

    /// The time at which the series first reaches `threshold`, interpolated linearly between the
    /// samples on either side; `None` if it never does. A series that starts at or above it
    /// gives its first time.
    pub fn first_crossing(&self, threshold: Real) -> Option<Real> {
        let i = self.v.iter().position(|&v| v >= threshold)?;
        if i == 0 {
            return Some(self.t[0]);
        }
        let (t0, t1, v0, v1) = (self.t[i - 1], self.t[i], self.v[i - 1], self.v[i]);
        if !(v0.is_finite() && v1 > v0) {
            return Some(t1);
        }
        Some(t0 + (t1 - t0) * (threshold - v0) / (v1 - v0))
    }

    /// The integral over `[a, b]` of the series taken as linear between its samples
    /// ([`super::nrmse::integral`]).
    pub fn integral(&self, a: Real, b: Real) -> Option<Real> {
        super::nrmse::integral(&self.t, &self.v, a, b)
    }

    /// The mean of the finite values with `a <= t <= b`, if any.
    pub fn mean_in(&self, a: Real, b: Real) -> Option<Real> {
        let (sum, n) = self
            .t
            .iter()
            .zip(&self.v)
            .filter(|(&t, v)| t >= a && t <= b && v.is_finite())
            .fold((0.0, 0usize), |(s, n), (_, &v)| (s + v, n + 1));
        (n > 0).then(|| sum / n as Real)
    }

    /// When the secondary wave (the bore the run-up sends back from the far wall) reaches a
    /// water-level gauge whose record this is: the first time `t` after the first stage's surge
    /// has settled at which the level, averaged over [`SECONDARY_AVERAGE`], rises by
    /// [`SECONDARY_RISE`] within [`SECONDARY_RISE_TIME`]: the mean over `[t + rise time, t +
    /// rise time + average]` exceeds the mean over `[t, t + average]` by that much. The search
    /// starts [`SURGE_SETTLE`] after the record first reaches [`ARRIVAL_LEVEL`], or at its
    /// start if it starts wet (H1, inside the column). `None` if no such rise.
    pub fn secondary_wave_arrival(&self) -> Option<Real> {
        let wet = self.first_crossing(ARRIVAL_LEVEL)?;
        let (t0, end) = self.span()?;
        let start = if wet <= t0 { t0 } else { wet + SURGE_SETTLE };
        let reach = SECONDARY_RISE_TIME + SECONDARY_AVERAGE;
        self.t
            .iter()
            .copied()
            .filter(|&t| t >= start && t + reach <= end)
            .find(|&t| {
                let before = self.mean_in(t, t + SECONDARY_AVERAGE);
                let after = self.mean_in(t + SECONDARY_RISE_TIME, t + reach);
                matches!((before, after), (Some(b), Some(a)) if a - b >= SECONDARY_RISE)
            })
    }
}

fn read_text(path: &Path) -> Result<String, ValidationError> {
    fs::read_to_string(path).map_err(|source| ValidationError::Read {
        path: path.to_path_buf(),
        source,
    })
}

fn parse_error(path: &Path, line: usize, message: String) -> ValidationError {
    ValidationError::Parse {
        path: path.to_path_buf(),
        line,
        message,
    }
}

/// Reads a measured series: two whitespace-separated numeric columns per line (time, value);
/// lines starting with `#` and blank lines are skipped. Times must not decrease.
pub fn read_dat(path: &Path) -> Result<Series, ValidationError> {
    let text = read_text(path)?;
    let mut s = Series::default();
    for (i, line) in text.lines().enumerate() {
        let line = line.trim();
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        let mut cols = line.split_whitespace();
        let mut next = |what: &str| -> Result<Real, ValidationError> {
            let c = cols
                .next()
                .ok_or_else(|| parse_error(path, i + 1, format!("no {what} column")))?;
            c.parse()
                .map_err(|_| parse_error(path, i + 1, format!("{what} `{c}` is not a number")))
        };
        let (t, v) = (next("time")?, next("value")?);
        if cols.next().is_some() {
            return Err(parse_error(path, i + 1, "more than two columns".into()));
        }
        if s.t.last().is_some_and(|&last| !(t >= last)) {
            return Err(parse_error(path, i + 1, format!("time {t} goes back")));
        }
        s.t.push(t);
        s.v.push(v);
    }
    Ok(s)
}

/// The 2.5 %, 50 % and 97.5 % percentiles over the repetitions of the experiment, at each time,
/// of the pressure at sensor 2 (the paper's Fig. 31), non-dimensional.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Band {
    /// Times, `t sqrt(g/d)`.
    pub t: Vec<Real>,
    /// 2.5th percentile of `p / (rho g d)`.
    pub lower: Vec<Real>,
    /// Median.
    pub median: Vec<Real>,
    /// 97.5th percentile.
    pub upper: Vec<Real>,
}

impl Band {
    /// The median as a series.
    pub fn median_series(&self) -> Series {
        Series {
            t: self.t.clone(),
            v: self.median.clone(),
        }
    }
}

/// Reads the sensor-2 band: a header line, then four comma-separated columns (time, 2.5th
/// percentile, median, 97.5th percentile), as in the file the paper's Fig. 31 is drawn from.
pub fn read_band(path: &Path) -> Result<Band, ValidationError> {
    let text = read_text(path)?;
    let mut b = Band::default();
    for (i, line) in text.lines().enumerate() {
        let line = line.trim();
        if line.is_empty() || (i == 0 && line.starts_with('"')) {
            continue;
        }
        let cols: Vec<&str> = line.split(',').map(str::trim).collect();
        if cols.len() != 4 {
            return Err(parse_error(
                path,
                i + 1,
                format!("{} columns, expected 4", cols.len()),
            ));
        }
        let mut v = [0.0; 4];
        for (x, c) in v.iter_mut().zip(&cols) {
            *x = c
                .parse()
                .map_err(|_| parse_error(path, i + 1, format!("`{c}` is not a number")))?;
        }
        if b.t.last().is_some_and(|&last| !(v[0] >= last)) {
            return Err(parse_error(path, i + 1, format!("time {} goes back", v[0])));
        }
        b.t.push(v[0]);
        b.lower.push(v[1]);
        b.median.push(v[2]);
        b.upper.push(v[3]);
    }
    if b.t.is_empty() {
        return Err(parse_error(path, 1, "no data".into()));
    }
    Ok(b)
}

/// Length of the tank in m: the far wall with the pressure sensors is at x = 1.61 m.
pub const TANK_LENGTH: Real = 1.61;

/// Width of the initial water column in m: its face is at x = 0.6 m.
pub const COLUMN_WIDTH: Real = 0.6;

/// Pressure sensors: name, file under the data directory, height above the bed in m.
pub const PRESSURE_SENSORS: [(&str, &str, Real); 4] = [
    ("P1", "pressure/Fig18_peak_event_5_sensors_5.dat", 0.003),
    ("P2", "pressure/Fig18_peak_event_5_sensors_4.dat", 0.015),
    ("P3", "pressure/Fig18_peak_event_5_sensors_2.dat", 0.03),
    ("P4", "pressure/Fig18_peak_event_5_sensors_1.dat", 0.08),
];

/// Water-level gauges: name, file of the series compared with, file of the other series if
/// any, distance from the reservoir wall in m.
pub const WATER_LEVEL_GAUGES: [(&str, &str, Option<&str>, Real); 4] = [
    ("H1", "waterLevel/Fig16_WaterLevels_H1_2.dat", None, 0.3),
    (
        "H2",
        "waterLevel/Fig16_WaterLevels_H2_3.dat",
        Some("waterLevel/Fig16_WaterLevels_H2_4.dat"),
        0.865,
    ),
    (
        "H3",
        "waterLevel/Fig16_WaterLevels_H3_3.dat",
        Some("waterLevel/Fig16_WaterLevels_H3_4.dat"),
        1.114,
    ),
    (
        "H4",
        "waterLevel/Fig16_WaterLevels_H4_4.dat",
        Some("waterLevel/Fig16_WaterLevels_H4_5.dat"),
        1.3625,
    ),
];

/// Water level `h / d` at which the surge front counts as arrived at a gauge: 0.01 (3 mm). The
/// gauge records read exactly 0 before the water comes and step by about 0.001 d, while the
/// surge is about 0.1 d deep a moment later, so the crossing time hardly depends on the value.
pub const ARRIVAL_LEVEL: Real = 0.01;

/// Rise of the water level, `h / d`, that marks the secondary wave's arrival at a gauge
/// ([`Series::secondary_wave_arrival`]): 0.05 (15 mm) within [`SECONDARY_RISE_TIME`]. In the
/// shipped records the first stage's level never rises by more than 0.020 that fast (measured
/// up to half a unit of time before the arrival found), and the secondary wave's front by
/// 0.095 (H1) to 0.35 (H4) within the unit of time after it.
pub const SECONDARY_RISE: Real = 0.05;

/// Time, `t sqrt(g/d)`, within which the level must rise by [`SECONDARY_RISE`]: 0.2 (35 ms).
pub const SECONDARY_RISE_TIME: Real = 0.2;

/// Width, `t sqrt(g/d)`, of the averages the rise is measured between: 0.1 (17 ms, five or six
/// samples at 300 Hz), so that a one-sample step of the record does not count.
pub const SECONDARY_AVERAGE: Real = 0.1;

/// Time, `t sqrt(g/d)`, after the surge first wets a gauge before the search for the secondary
/// wave starts: 1.0. The surge's own front raises the level from 0 to 0.1-0.2 within about 0.7.
pub const SURGE_SETTLE: Real = 1.0;

/// Pressure `p / (rho g d)` at which the front counts as arrived at the far wall (sensor 1,
/// 3 mm above the bed): 0.05 (147 Pa), ten times the sensor's noise before the impact.
pub const ARRIVAL_PRESSURE: Real = 0.05;

/// One measured probe.
#[derive(Clone, Debug, PartialEq)]
pub struct Probe {
    /// `P1`..`P4` or `H1`..`H4`, as the columns of a run's `probes.csv`.
    pub name: &'static str,
    /// The series compared with.
    pub series: Series,
    /// The other measurement series of the same gauge, if any (the experimental spread).
    pub other: Option<Series>,
    /// Position: x of a gauge, height above the bed of a pressure sensor, in m.
    pub position: Real,
}

impl Probe {
    /// For a water-level gauge, when its first stage ends: the earliest arrival of the
    /// secondary wave ([`Series::secondary_wave_arrival`]) in the series compared with and the
    /// other series, so that neither carries the secondary wave before it. The paper (section
    /// 4.1) gives the levels' nRMSE for the first stage, the initial wave's propagation, and for
    /// the secondary wave's, without saying where the one ends; this is where the measurement
    /// shows it. `None` for a record without that rise (a pressure sensor's).
    pub fn first_stage_end(&self) -> Option<Real> {
        std::iter::once(&self.series)
            .chain(&self.other)
            .filter_map(Series::secondary_wave_arrival)
            .reduce(Real::min)
    }
}

/// The measured series of one repetition of the experiment.
#[derive(Clone, Debug, PartialEq)]
pub struct Experiment {
    /// Pressure sensors P1-P4, `p / (rho g d)`.
    pub pressure: Vec<Probe>,
    /// Water-level gauges H1-H4, `h / d`.
    pub water_level: Vec<Probe>,
}

/// The data directory shipped with the crate, `data/lobovsky2014` in its source tree.
pub fn shipped_data_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("data/lobovsky2014")
}

impl Experiment {
    /// Reads the files named in [`PRESSURE_SENSORS`] and [`WATER_LEVEL_GAUGES`] under `dir`.
    pub fn load(dir: &Path) -> Result<Self, ValidationError> {
        let mut pressure = Vec::new();
        for (name, file, height) in PRESSURE_SENSORS {
            pressure.push(Probe {
                name,
                series: read_dat(&dir.join(file))?,
                other: None,
                position: height,
            });
        }
        let mut water_level = Vec::new();
        for (name, file, other, x) in WATER_LEVEL_GAUGES {
            water_level.push(Probe {
                name,
                series: read_dat(&dir.join(file))?,
                other: other.map(|f| read_dat(&dir.join(f))).transpose()?,
                position: x,
            });
        }
        Ok(Self {
            pressure,
            water_level,
        })
    }

    /// Reads the data shipped with the crate ([`shipped_data_dir`]).
    pub fn shipped() -> Result<Self, ValidationError> {
        Self::load(&shipped_data_dir())
    }

    /// The probe called `name` (`P1`..`P4`, `H1`..`H4`).
    pub fn probe(&self, name: &str) -> Option<&Probe> {
        self.pressure
            .iter()
            .chain(&self.water_level)
            .find(|p| p.name == name)
    }

    /// Front positions derived from the measurements, `(t sqrt(g/d), x / d)`: the times at
    /// which the water reaches gauges H2, H3 and H4 ([`ARRIVAL_LEVEL`]). H1 stands inside the
    /// initial column and gives none.
    pub fn front_arrivals(&self) -> Vec<(Real, Real)> {
        self.water_level
            .iter()
            .filter(|p| p.position > COLUMN_WIDTH)
            .filter_map(|p| {
                let t = p.series.first_crossing(ARRIVAL_LEVEL)?;
                Some((t, p.position / D))
            })
            .collect()
    }

    /// The time, `t sqrt(g/d)`, at which the front reaches the far wall: when the pressure at
    /// sensor 1 first reaches [`ARRIVAL_PRESSURE`].
    pub fn wall_arrival(&self) -> Option<Real> {
        self.probe("P1")?.series.first_crossing(ARRIVAL_PRESSURE)
    }
}
