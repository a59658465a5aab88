//! The comparison of a run's probes with the experiment: nRMSE per probe next to the paper's
//! values, the sensor-2 impact peak against the percentile band and its impulse beside the
//! band's, the pressure noise, plots and `report.md`.

use super::lobovsky::{read_band, shipped_data_dir, Band, Experiment, Series, COLUMN_WIDTH};
use super::lobovsky::{ARRIVAL_LEVEL, ARRIVAL_PRESSURE, TANK_LENGTH};
use super::lobovsky::{SECONDARY_AVERAGE, SECONDARY_RISE, SECONDARY_RISE_TIME};
use super::nrmse::{integral, noise_rms, nrmse, nrmse_points, Nrmse};
use super::plot::{draw_png, Area, Chart, Curve, Style};
use super::{pressure_scale, time_scale, ValidationError, D};
use crate::math::Real;
use crate::output::{csv::parse_value, write_atomic};
use std::fmt::Write as _;
use std::fs;
use std::path::{Path, PathBuf};

/// The nRMSE values of Simone, Cannata and Fourtakas (2026) for this dam break, per probe; for
/// the water levels those of the first stage, the initial wave's propagation (the paper's
/// section 4.1, which gives [`PAPER_NRMSE_SECONDARY`] for the secondary wave's).
pub const PAPER_NRMSE: [(&str, Real); 9] = [
    ("front", 0.0331),
    ("H1", 0.0263),
    ("H2", 0.0551),
    ("H3", 0.085),
    ("H4", 0.074),
    ("P1", 0.0732),
    ("P2", 0.0765),
    ("P3", 0.0865),
    ("P4", 0.14),
];

/// The paper's nRMSE of the water levels over the secondary wave's propagation, per gauge.
pub const PAPER_NRMSE_SECONDARY: [(&str, Real); 4] = [
    ("H1", 0.0288),
    ("H2", 0.1455),
    ("H3", 0.1415),
    ("H4", 0.161),
];

/// Half width, in `t sqrt(g/d)`, of the time window around the band's peak within which the
/// simulated sensor-2 peak must lie.
pub const PEAK_TIME_TOLERANCE: Real = 0.1;

/// Half width, in `t sqrt(g/d)`, of the window around the band's peak searched for the
/// simulated sensor-2 peak.
pub const PEAK_SEARCH: Real = 0.5;

/// Half width, in `t sqrt(g/d)`, of the window around the band's peak over which the sensor-2
/// pressure impulse is integrated: twice [`PEAK_TIME_TOLERANCE`], so that a pulse peaking
/// anywhere within the tolerance, with its rise and fall, lies inside.
pub const IMPULSE_HALF_WIDTH: Real = 0.2;

/// A run's probe log as the `mdbc-isph` command writes it: a header `t,<name>,...` and one row
/// per sample in SI units, `nan` for a dry probe.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ProbeTable {
    /// The column names after `t`.
    pub columns: Vec<String>,
    /// Times in s.
    pub t: Vec<Real>,
    /// One vector per column, in the order of `columns`.
    pub values: Vec<Vec<Real>>,
}

impl ProbeTable {
    /// Reads a probe log. A last line cut short (a run killed while writing it) is ignored; any
    /// other line of the wrong length, or a value that is not a number, is an error.
    pub fn read(path: &Path) -> Result<Self, ValidationError> {
        let text = fs::read_to_string(path).map_err(|source| ValidationError::Read {
            path: path.to_path_buf(),
            source,
        })?;
        let error = |line: usize, message: String| ValidationError::Parse {
            path: path.to_path_buf(),
            line,
            message,
        };
        let mut lines = text.lines().enumerate();
        let header = lines.next().ok_or_else(|| error(1, "empty file".into()))?.1;
        let mut names = header.split(',').map(str::trim);
        if names.next() != Some("t") {
            return Err(error(1, "the first column must be `t`".into()));
        }
        let columns: Vec<String> = names.map(String::from).collect();
        let mut table = ProbeTable {
            values: vec![Vec::new(); columns.len()],
            columns,
            ..Self::default()
        };
        let n_lines = text.lines().count();
        for (i, line) in lines {
            if line.trim().is_empty() {
                continue;
            }
            let fields: Vec<&str> = line.split(',').collect();
            let last_cut = i + 1 == n_lines && !text.ends_with('\n');
            if fields.len() != table.columns.len() + 1 {
                if last_cut {
                    break;
                }
                return Err(error(
                    i + 1,
                    format!(
                        "{} fields, expected {}",
                        fields.len(),
                        table.columns.len() + 1
                    ),
                ));
            }
            let parsed: Option<Vec<Real>> = fields.iter().map(|f| parse_value(f)).collect();
            let Some(parsed) = parsed else {
                if last_cut {
                    break;
                }
                return Err(error(i + 1, "a value is not a number".into()));
            };
            table.t.push(parsed[0]);
            for (c, v) in table.values.iter_mut().zip(&parsed[1..]) {
                c.push(*v);
            }
        }
        Ok(table)
    }

    /// The column called `name`.
    pub fn column(&self, name: &str) -> Option<&[Real]> {
        let i = self.columns.iter().position(|c| c == name)?;
        Some(&self.values[i])
    }

    /// The column `name` as a non-dimensional series: times divided by [`time_scale`], values by
    /// `scale`, and non-finite values replaced by `dry` when given.
    pub fn series(&self, name: &str, scale: Real, dry: Option<Real>) -> Option<Series> {
        let column = self.column(name)?;
        let ts = time_scale();
        Some(Series {
            t: self.t.iter().map(|t| t / ts).collect(),
            v: column
                .iter()
                .map(|&v| match (v.is_finite(), dry) {
                    (false, Some(d)) => d,
                    _ => v / scale,
                })
                .collect(),
        })
    }
}

/// What [`write_report_with`] uses besides the probe log.
#[derive(Clone, Debug)]
pub struct ReportOptions<'a> {
    /// The measured data ([`Experiment::load`]); [`shipped_data_dir`] by default.
    pub data_dir: PathBuf,
    /// The sensor-2 percentile band ([`read_band`]); without it the peak check is skipped.
    pub band_file: Option<&'a Path>,
    /// The quasi-static window of the pressure-noise measure, in `t sqrt(g/d)`: 4 to 5 by
    /// default (0.70 s to 0.87 s, after the impact, when the water piles up against the far wall
    /// and the band's median stays near 0.6).
    pub noise_window: (Real, Real),
    /// Width in s of the centred moving average the noise is measured against: 5 ms by default.
    pub noise_average: Real,
}

impl Default for ReportOptions<'_> {
    fn default() -> Self {
        Self {
            data_dir: shipped_data_dir(),
            band_file: None,
            noise_window: (4.0, 5.0),
            noise_average: 0.005,
        }
    }
}

/// The comparison of one probe.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct ProbeResult {
    /// `front`, `H1`..`H4`, `P1`..`P4`.
    pub name: String,
    /// What is compared, non-dimensional (`x/d`, `h/d`, `p/(rho g d)`).
    pub quantity: String,
    /// The nRMSE against the measurement over the window the paper's value refers to: the
    /// whole time the run and the measurement share, for a water level up to the end of its
    /// first stage ([`Stages`]). `None` when the run has no such column or does not overlap the
    /// measurement.
    pub nrmse: Option<Nrmse>,
    /// The nRMSE against the gauge's other measurement series over the same window, if it has
    /// one.
    pub other_series: Option<Nrmse>,
    /// The paper's value ([`PAPER_NRMSE`]).
    pub paper: Real,
    /// For a water level, the comparison over the secondary wave and over the whole record.
    pub stages: Option<Stages>,
    /// A remark for the table, e.g. that the window ends before the impact.
    pub note: Option<String>,
}

/// A water level's comparison after its first stage, as the paper reports it, and over the
/// whole record.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Stages {
    /// When the first stage ends, `t sqrt(g/d)`: the secondary wave's arrival in the
    /// measurement ([`super::lobovsky::Probe::first_stage_end`]).
    pub first_stage_end: Real,
    /// The nRMSE from `first_stage_end` to the end of the window the run and the measurement
    /// share; `None` if the run ends before.
    pub secondary: Option<Nrmse>,
    /// The same against the other series.
    pub secondary_other: Option<Nrmse>,
    /// The paper's value for the secondary wave ([`PAPER_NRMSE_SECONDARY`]).
    pub paper_secondary: Real,
    /// The nRMSE over the whole window the run and the measurement share.
    pub whole: Option<Nrmse>,
    /// The same against the other series.
    pub whole_other: Option<Nrmse>,
}

/// The sensor-2 impact peak against the percentile band.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct PeakCheck {
    /// Time of the band median's largest value, `t sqrt(g/d)`.
    pub band_time: Real,
    /// The band median's largest value, `p / (rho g d)`.
    pub band_median: Real,
    /// The largest 2.5th and 97.5th percentiles within [`PEAK_TIME_TOLERANCE`] of `band_time`:
    /// the band at the peak.
    pub band_lower: Real,
    /// See `band_lower`.
    pub band_upper: Real,
    /// Time and value of the simulated P2 maximum within [`PEAK_SEARCH`] of `band_time`, if
    /// the run reaches `band_time + PEAK_TIME_TOLERANCE`.
    pub simulated: Option<(Real, Real)>,
    /// Whether the simulated peak lies within [`PEAK_TIME_TOLERANCE`] of `band_time`.
    pub time_ok: bool,
    /// Whether the simulated peak lies between `band_lower` and `band_upper`.
    pub value_ok: bool,
    /// The impulse of the band's median, `integral p / (rho g d) d(t sqrt(g/d))` over
    /// [`IMPULSE_HALF_WIDTH`] either side of `band_time`. An incompressible model resolves
    /// the impact's impulse, not its peak: in pressure-impulse theory the impulse follows from
    /// the change of velocity at the wall, the peak from how short the change is, which in a
    /// model with time steps is set by the step. And the pointwise median of pulses that vary
    /// in time is lower than their peaks but keeps about their area.
    pub band_impulse: Real,
    /// The same integral of the 2.5th and 97.5th percentiles. They are pointwise in time, so
    /// this is no percentile of the repetitions' impulses, only a scale of their spread.
    pub band_impulse_lower: Real,
    /// See `band_impulse_lower`.
    pub band_impulse_upper: Real,
    /// The same integral of the simulated P2 (dry read as 0), if the run covers the window.
    pub simulated_impulse: Option<Real>,
}

impl PeakCheck {
    /// Both time and value inside the band.
    pub fn passed(&self) -> bool {
        self.time_ok && self.value_ok
    }
}

/// When the front reaches the far wall, `t sqrt(g/d)`: when the pressure at sensor 1 first
/// reaches [`ARRIVAL_PRESSURE`].
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct WallArrival {
    /// In the measurement.
    pub measured: Option<Real>,
    /// In the run, if its P1 rises that far.
    pub simulated: Option<Real>,
}

impl WallArrival {
    /// Simulated minus measured, when both are known.
    pub fn difference(&self) -> Option<Real> {
        Some(self.simulated? - self.measured?)
    }
}

/// When the surge reaches a water-level gauge beyond the column (H2-H4), `t sqrt(g/d)`: when
/// its level first reaches [`ARRIVAL_LEVEL`], in the measurement and in the run alike.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct GaugeArrival {
    /// `H2`..`H4`.
    pub name: String,
    /// The gauge's distance from the reservoir wall, m.
    pub position: Real,
    /// In the measurement.
    pub measured: Option<Real>,
    /// In the run, if its level rises that far.
    pub simulated: Option<Real>,
}

impl GaugeArrival {
    /// Simulated minus measured, when both are known.
    pub fn difference(&self) -> Option<Real> {
        Some(self.simulated? - self.measured?)
    }
}

/// The surge front's mean speed between two of its arrivals (gauges H2-H4, then the far wall),
/// in the measurement and in the run, m/s: the distance over the time between the two
/// arrivals of [`Summary::gauge_arrivals`] and [`Summary::wall_arrival`].
///
/// The measured gauge records and the measured sensor-1 record are different records of the
/// experiment (Lobovsky et al.'s Fig. 16 and their Fig. 18 "peak event 5";
/// `data/lobovsky2014/PROVENANCE.md`), so the last leg's measured speed mixes the two records'
/// clocks.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct FrontSpeed {
    /// Where the leg starts: `H2`, `H3` or `H4`.
    pub from: String,
    /// Where it ends: `H3`, `H4` or `wall`.
    pub to: String,
    /// Its length, m.
    pub length: Real,
    /// In the measurement, when both of its arrivals are known.
    pub measured: Option<Real>,
    /// In the run, when both of its arrivals are known.
    pub simulated: Option<Real>,
}

/// The front's speed over each leg between consecutive arrivals: the gauges in order of
/// distance, then the far wall.
fn front_speeds(gauges: &[GaugeArrival], wall: &WallArrival) -> Vec<FrontSpeed> {
    let mut points: Vec<(String, Real, Option<Real>, Option<Real>)> = gauges
        .iter()
        .map(|g| (g.name.clone(), g.position, g.measured, g.simulated))
        .collect();
    points.sort_by(|a, b| a.1.total_cmp(&b.1));
    points.push(("wall".into(), TANK_LENGTH, wall.measured, wall.simulated));
    let speed = |length: Real, a: Option<Real>, b: Option<Real>| {
        let dt = (b? - a?) * time_scale();
        (dt > 0.0).then(|| length / dt)
    };
    points
        .windows(2)
        .map(|w| {
            let length = w[1].1 - w[0].1;
            FrontSpeed {
                from: w[0].0.clone(),
                to: w[1].0.clone(),
                length,
                measured: speed(length, w[0].2, w[1].2),
                simulated: speed(length, w[0].3, w[1].3),
            }
        })
        .collect()
}

/// The pressure noise of one sensor, `p / (rho g d)`.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct NoiseResult {
    /// `P1`..`P4`.
    pub name: String,
    /// The simulated signal's noise, if the run covers the window.
    pub simulated: Option<Real>,
    /// The measured signal's noise over the same window, for comparison.
    pub measured: Option<Real>,
}

/// What [`write_report`] found and wrote.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Summary {
    /// First and last time of the probe log, `t sqrt(g/d)`.
    pub simulated_span: Option<(Real, Real)>,
    /// One result per probe, in the order of [`PAPER_NRMSE`].
    pub probes: Vec<ProbeResult>,
    /// When the front reaches the far wall.
    pub wall_arrival: WallArrival,
    /// When the surge reaches gauges H2-H4.
    pub gauge_arrivals: Vec<GaugeArrival>,
    /// The front's speed between those arrivals and the far wall's.
    pub front_speeds: Vec<FrontSpeed>,
    /// The sensor-2 peak check, when a band file was given.
    pub peak: Option<PeakCheck>,
    /// Noise window, `t sqrt(g/d)`, and moving-average width in s.
    pub noise_window: (Real, Real),
    /// See `noise_window`.
    pub noise_average: Real,
    /// The pressure noise per sensor.
    pub noise: Vec<NoiseResult>,
    /// The PNG files written.
    pub plots: Vec<PathBuf>,
    /// The report written.
    pub report: PathBuf,
}

impl Summary {
    /// The result of probe `name`.
    pub fn probe(&self, name: &str) -> Option<&ProbeResult> {
        self.probes.iter().find(|p| p.name == name)
    }
}

/// Compares the probe log `probes_csv` with the measurements shipped with the crate and writes
/// `report.md` and one PNG per probe into `out_dir` (created if needed); with `band_file`, also
/// checks the sensor-2 impact peak against the percentile band read from it. See
/// [`write_report_with`].
pub fn write_report(
    probes_csv: &Path,
    band_file: Option<&Path>,
    out_dir: &Path,
) -> Result<Summary, ValidationError> {
    write_report_with(
        probes_csv,
        out_dir,
        &ReportOptions {
            band_file,
            ..ReportOptions::default()
        },
    )
}

/// Compares the probe log `probes_csv` with the experiment:
///
/// - columns `P1`..`P4` (Pa; a dry sensor, `nan`, reads 0), `H1`..`H4` (m; a dry gauge reads 0)
///   and `front` (m), each optional, against the measured series over the whole time the log
///   and the measurement share ([`nrmse`]); the water levels also over their first stage (the
///   window of [`ProbeResult::nrmse`]) and the secondary wave's ([`Stages`]);
/// - `front` against the front positions derived from the measurements at gauges H2-H4
///   ([`Experiment::front_arrivals`]), normalised by the front's travel from the column's face
///   to the far wall, and the arrival at the far wall as the time P1 rises in both
///   ([`Experiment::wall_arrival`], [`Summary::wall_arrival`]);
/// - P2's peak against the band, and its impulse beside the band's ([`PeakCheck`]), when
///   `options.band_file` is given;
/// - the pressure noise of P1..P4 ([`noise_rms`]).
///
/// Writes `front.png`, `H1.png`..`H4.png`, `P1.png`..`P4.png` and `report.md` into `out_dir`
/// (created if needed).
pub fn write_report_with(
    probes_csv: &Path,
    out_dir: &Path,
    options: &ReportOptions,
) -> Result<Summary, ValidationError> {
    let table = ProbeTable::read(probes_csv)?;
    let experiment = Experiment::load(&options.data_dir)?;
    let band = options.band_file.map(read_band).transpose()?;
    fs::create_dir_all(out_dir)
        .map_err(|e| crate::output::OutputError::new(out_dir, "create directory", e))?;
    let ts = time_scale();
    let span = match (table.t.first(), table.t.last()) {
        (Some(a), Some(b)) => Some((a / ts, b / ts)),
        _ => None,
    };
    let window = span.unwrap_or((0.0, 0.0));
    let impact = experiment.wall_arrival();

    let mut probes = Vec::new();
    let mut plots = Vec::new();
    let x_range = span.filter(|s| s.1 > s.0);
    let paper = |name: &str| {
        PAPER_NRMSE
            .iter()
            .find(|p| p.0 == name)
            .map_or(Real::NAN, |p| p.1)
    };

    // The front, against its arrivals at the gauges; its arrival at the far wall, by the rise
    // of the pressure at sensor 1 in both the measurement and the run.
    let arrivals = experiment.front_arrivals();
    let front = table.series("front", D, None);
    let travel = (TANK_LENGTH - COLUMN_WIDTH) / D;
    let front_nrmse = front
        .as_ref()
        .and_then(|s| nrmse_points(&arrivals, s, travel));
    probes.push(ProbeResult {
        name: "front".into(),
        quantity: "x/d".into(),
        nrmse: front_nrmse,
        other_series: None,
        paper: paper("front"),
        stages: None,
        note: Some(format!(
            "at the arrival times at H2, H3 and H4 ({} of {} within the run), normalised by \
             the front's travel from the column to the far wall, {travel:.3}; the paper's value \
             is over a continuous front record",
            front_nrmse.map_or(0, |n| n.points),
            arrivals.len()
        )),
    });
    let wall_arrival = WallArrival {
        measured: impact,
        simulated: table
            .series("P1", pressure_scale(), Some(0.0))
            .and_then(|s| s.first_crossing(ARRIVAL_PRESSURE)),
    };
    let gauge_arrivals = experiment
        .water_level
        .iter()
        .filter(|p| p.position > COLUMN_WIDTH)
        .map(|p| GaugeArrival {
            name: p.name.into(),
            position: p.position,
            measured: p.series.first_crossing(ARRIVAL_LEVEL),
            simulated: table
                .series(p.name, D, Some(0.0))
                .and_then(|s| s.first_crossing(ARRIVAL_LEVEL)),
        })
        .collect::<Vec<_>>();
    let front_speeds = front_speeds(&gauge_arrivals, &wall_arrival);
    let (mut arr_t, mut arr_x): (Vec<Real>, Vec<Real>) = arrivals.iter().copied().unzip();
    if let Some(t) = impact {
        arr_t.push(t);
        arr_x.push(TANK_LENGTH / D);
    }
    let mut curves = vec![Curve {
        label: "measured arrivals (H2-H4, P1)".into(),
        t: &arr_t,
        v: &arr_x,
        style: Style::Points,
    }];
    if let Some(s) = &front {
        curves.push(Curve {
            label: "simulated".into(),
            t: &s.t,
            v: &s.v,
            style: Style::Simulated,
        });
    }
    let path = out_dir.join("front.png");
    draw_png(
        &path,
        &Chart {
            title: "Surge front".into(),
            x_label: "t √(g/d)".into(),
            y_label: "x / d".into(),
            x_range,
            curves,
            area: None,
        },
    )?;
    plots.push(path);

    // Water levels and pressures.
    for (probe, quantity, scale) in experiment.water_level.iter().map(|p| (p, "h/d", D)).chain(
        experiment
            .pressure
            .iter()
            .map(|p| (p, "p/(rho g d)", pressure_scale())),
    ) {
        let simulated = table.series(probe.name, scale, Some(0.0));
        let is_pressure = quantity.starts_with('p');
        let compare = |w: (Real, Real)| {
            let Some(s) = &simulated else {
                return (None, None);
            };
            (
                nrmse(&probe.series, s, w),
                probe.other.as_ref().and_then(|o| nrmse(o, s, w)),
            )
        };
        let (whole, whole_other) = compare(window);
        let stage_end = (!is_pressure).then(|| probe.first_stage_end()).flatten();
        let (result, other, stages) = match stage_end {
            Some(end) => {
                let (first, first_other) = compare((window.0, window.1.min(end)));
                let (secondary, secondary_other) = if window.1 > end {
                    compare((end, window.1))
                } else {
                    (None, None)
                };
                let paper_secondary = PAPER_NRMSE_SECONDARY
                    .iter()
                    .find(|p| p.0 == probe.name)
                    .map_or(Real::NAN, |p| p.1);
                let stages = Stages {
                    first_stage_end: end,
                    secondary,
                    secondary_other,
                    paper_secondary,
                    whole,
                    whole_other,
                };
                (first, first_other, Some(stages))
            }
            None => (whole, whole_other, None),
        };
        let note = match impact {
            _ if simulated.is_none() => Some(format!("no column `{}` in the run", probe.name)),
            Some(t) if is_pressure && window.1 < t + PEAK_SEARCH => Some(
                "the run ends before the impact: the measurement is noise, not comparable \
                 with the paper's value"
                    .to_string(),
            ),
            _ => None,
        };
        probes.push(ProbeResult {
            name: probe.name.into(),
            quantity: quantity.into(),
            nrmse: result,
            other_series: other,
            paper: paper(probe.name),
            stages,
            note,
        });

        let mut curves = Vec::new();
        if let Some(o) = &probe.other {
            curves.push(Curve {
                label: "measured, other series".into(),
                t: &o.t,
                v: &o.v,
                style: Style::OtherMeasured,
            });
        }
        curves.push(Curve {
            label: "measured".into(),
            t: &probe.series.t,
            v: &probe.series.v,
            style: Style::Measured,
        });
        if let Some(s) = &simulated {
            curves.push(Curve {
                label: "simulated".into(),
                t: &s.t,
                v: &s.v,
                style: Style::Simulated,
            });
        }
        let area = match (&band, probe.name) {
            (Some(b), "P2") => Some(Area {
                label: "2.5-97.5 % of the repetitions".into(),
                t: &b.t,
                lower: &b.lower,
                upper: &b.upper,
            }),
            _ => None,
        };
        let title = if is_pressure {
            format!(
                "{}: pressure {} mm above the bed",
                probe.name,
                probe.position * 1e3
            )
        } else {
            format!(
                "{}: water level at x = {} mm",
                probe.name,
                probe.position * 1e3
            )
        };
        let path = out_dir.join(format!("{}.png", probe.name));
        draw_png(
            &path,
            &Chart {
                title,
                x_label: "t √(g/d)".into(),
                y_label: if is_pressure { "p / (ρ g d)" } else { "h / d" }.into(),
                x_range,
                curves,
                area,
            },
        )?;
        plots.push(path);
    }
    // Keep the order of PAPER_NRMSE (front, H1..H4, P1..P4).
    probes.sort_by_key(|p| PAPER_NRMSE.iter().position(|q| q.0 == p.name));

    let peak = band
        .as_ref()
        .map(|b| peak_check(b, table.series("P2", pressure_scale(), Some(0.0)).as_ref()));

    let width = options.noise_average / ts;
    let noise = experiment
        .pressure
        .iter()
        .map(|p| NoiseResult {
            name: p.name.into(),
            simulated: table
                .series(p.name, pressure_scale(), Some(0.0))
                .filter(|s| {
                    s.span().is_some_and(|(a, b)| {
                        a <= options.noise_window.0 && b >= options.noise_window.1
                    })
                })
                .and_then(|s| noise_rms(&s, width, options.noise_window)),
            measured: noise_rms(&p.series, width, options.noise_window),
        })
        .collect();

    let report = out_dir.join("report.md");
    let summary = Summary {
        simulated_span: span,
        probes,
        wall_arrival,
        gauge_arrivals,
        front_speeds,
        peak,
        noise_window: options.noise_window,
        noise_average: options.noise_average,
        noise,
        plots,
        report: report.clone(),
    };
    write_atomic(
        &report,
        markdown(&summary, probes_csv, table.t.len(), options).as_bytes(),
    )?;
    Ok(summary)
}

/// The sensor-2 peak check of `simulated` (P2, non-dimensional) against `band`.
fn peak_check(band: &Band, simulated: Option<&Series>) -> PeakCheck {
    let median = band.median_series();
    let (band_time, band_median) = median
        .max_in(Real::NEG_INFINITY, Real::INFINITY)
        .unwrap_or((Real::NAN, Real::NAN));
    let near = |v: &[Real]| {
        band.t
            .iter()
            .zip(v)
            .filter(|(&t, _)| (t - band_time).abs() <= PEAK_TIME_TOLERANCE)
            .map(|(_, &v)| v)
            .fold(Real::NEG_INFINITY, Real::max)
    };
    let (band_lower, band_upper) = (near(&band.lower), near(&band.upper));
    let (a, b) = (
        band_time - IMPULSE_HALF_WIDTH,
        band_time + IMPULSE_HALF_WIDTH,
    );
    let impulse = |v: &[Real]| integral(&band.t, v, a, b).unwrap_or(Real::NAN);
    let simulated_impulse = simulated.and_then(|s| s.integral(a, b));
    let simulated = simulated
        .filter(|s| {
            s.span()
                .is_some_and(|(_, end)| end >= band_time + PEAK_TIME_TOLERANCE)
        })
        .and_then(|s| s.max_in(band_time - PEAK_SEARCH, band_time + PEAK_SEARCH));
    let (time_ok, value_ok) = match simulated {
        Some((t, p)) => (
            (t - band_time).abs() <= PEAK_TIME_TOLERANCE,
            p >= band_lower && p <= band_upper,
        ),
        None => (false, false),
    };
    PeakCheck {
        band_time,
        band_median,
        band_lower,
        band_upper,
        simulated,
        time_ok,
        value_ok,
        band_impulse: impulse(&band.median),
        band_impulse_lower: impulse(&band.lower),
        band_impulse_upper: impulse(&band.upper),
        simulated_impulse,
    }
}

fn fmt_opt(v: Option<Real>, digits: usize) -> String {
    v.map_or_else(|| "–".into(), |v| format!("{v:.digits$}"))
}

/// The text of `report.md`.
fn markdown(s: &Summary, probes_csv: &Path, rows: usize, options: &ReportOptions) -> String {
    let mut m = String::new();
    let _ = writeln!(m, "# Dam break of Lobovsky et al. (2014): validation\n");
    let _ = writeln!(
        m,
        "Run: `{}`, {rows} probe rows{}.",
        probes_csv.display(),
        s.simulated_span.map_or(String::new(), |(a, b)| format!(
            ", t sqrt(g/d) from {a:.3} to {b:.3} (t = {:.4} s to {:.4} s)",
            a * time_scale(),
            b * time_scale()
        ))
    );
    let _ = writeln!(
        m,
        "Measured: one repetition of the H = 300 mm case (`{}`; `data/lobovsky2014/PROVENANCE.md`). \
         Scales: d = {D} m, t sqrt(g/d), p/(rho g d) with rho g d = {:.1} Pa, h/d, x/d.\n",
        options.data_dir.display(),
        pressure_scale()
    );
    let _ = writeln!(m, "## nRMSE\n");
    let _ = writeln!(
        m,
        "nRMSE = RMSE / (max - min of the measurement in the window), the simulation \
         interpolated linearly to the measured times (docs/VALIDATION.md).\n"
    );
    let _ = writeln!(
        m,
        "| probe | quantity | window t sqrt(g/d) | samples | nRMSE | other series | paper | note |"
    );
    let _ = writeln!(m, "|---|---|---|---|---|---|---|---|");
    for p in &s.probes {
        let window = p.nrmse.map_or("–".into(), |n| {
            format!("{:.3}–{:.3}", n.window.0, n.window.1)
        });
        let note = match (&p.stages, p.note.as_deref()) {
            (_, Some(note)) => note.to_string(),
            (Some(st), None) => format!(
                "first stage: to the secondary wave's arrival in the measurement, {:.3}",
                st.first_stage_end
            ),
            (None, None) => String::new(),
        };
        let _ = writeln!(
            m,
            "| {} | {} | {window} | {} | {} | {} | {} | {note} |",
            p.name,
            p.quantity,
            p.nrmse.map_or(0, |n| n.points),
            fmt_opt(p.nrmse.map(|n| n.value), 4),
            fmt_opt(p.other_series.map(|n| n.value), 4),
            p.paper,
        );
    }
    let _ = writeln!(m, "\n## Water levels by stage\n");
    let _ = writeln!(
        m,
        "The paper gives the levels' nRMSE for the first stage (the initial wave's propagation, \
         the table above) and for the secondary wave's (the bore the run-up sends back from the \
         far wall). The first stage ends where the secondary wave reaches the gauge in the \
         measurement: the first time after the surge has settled that the measured level, \
         averaged over {SECONDARY_AVERAGE}, rises by {SECONDARY_RISE} within \
         {SECONDARY_RISE_TIME} (in either series of the gauge). Each window is normalised by \
         the measurement's range within it. In parentheses: against the other series.\n"
    );
    let _ = writeln!(
        m,
        "| gauge | first stage ends, t sqrt(g/d) | first stage | paper | secondary wave | window | paper | whole record |"
    );
    let _ = writeln!(m, "|---|---|---|---|---|---|---|---|");
    let with_other = |a: Option<Nrmse>, b: Option<Nrmse>| match b {
        Some(b) => format!("{} ({:.4})", fmt_opt(a.map(|n| n.value), 4), b.value),
        None => fmt_opt(a.map(|n| n.value), 4),
    };
    for p in &s.probes {
        let Some(st) = &p.stages else { continue };
        let window = st.secondary.map_or("–".into(), |n| {
            format!("{:.3}–{:.3}", n.window.0, n.window.1)
        });
        let _ = writeln!(
            m,
            "| {} | {:.3} | {} | {} | {} | {window} | {} | {} |",
            p.name,
            st.first_stage_end,
            with_other(p.nrmse, p.other_series),
            p.paper,
            with_other(st.secondary, st.secondary_other),
            st.paper_secondary,
            with_other(st.whole, st.whole_other),
        );
    }
    let _ = writeln!(m, "\n## Arrivals\n");
    let _ = writeln!(
        m,
        "When the level at a gauge first reaches h/d = {ARRIVAL_LEVEL}, in the measurement \
         and in the run:\n"
    );
    let _ = writeln!(
        m,
        "| gauge | measured t sqrt(g/d) | simulated | difference | difference (ms) |"
    );
    let _ = writeln!(m, "|---|---|---|---|---|");
    for a in &s.gauge_arrivals {
        let _ = writeln!(
            m,
            "| {} | {} | {} | {} | {} |",
            a.name,
            fmt_opt(a.measured, 3),
            fmt_opt(a.simulated, 3),
            a.difference()
                .map_or_else(|| "–".to_string(), |d| format!("{d:+.3}")),
            a.difference().map_or_else(
                || "–".to_string(),
                |d| format!("{:+.1}", d * time_scale() * 1e3)
            ),
        );
    }
    let _ = writeln!(m);
    let w = &s.wall_arrival;
    let _ = writeln!(
        m,
        "When p/(rho g d) at sensor 1 first reaches {ARRIVAL_PRESSURE}: measured t sqrt(g/d) = \
         {} ({} s), simulated {} ({} s); difference {}.",
        fmt_opt(w.measured, 3),
        fmt_opt(w.measured.map(|t| t * time_scale()), 4),
        fmt_opt(w.simulated, 3),
        fmt_opt(w.simulated.map(|t| t * time_scale()), 4),
        w.difference().map_or_else(
            || "–".to_string(),
            |d| format!("{d:+.3} ({:+.1} ms)", d * time_scale() * 1e3)
        )
    );
    let _ = writeln!(
        m,
        "\nThe front's mean speed between those arrivals (m/s). The measured gauges and \
         sensor 1 are different records of the experiment (Lobovsky et al.'s Fig. 16 and \
         Fig. 18), so the \
         last leg's measured speed mixes two records' clocks:\n"
    );
    let _ = writeln!(m, "| leg | length (m) | measured | simulated |");
    let _ = writeln!(m, "|---|---|---|---|");
    for f in &s.front_speeds {
        let _ = writeln!(
            m,
            "| {} to {} | {:.4} | {} | {} |",
            f.from,
            f.to,
            f.length,
            fmt_opt(f.measured, 2),
            fmt_opt(f.simulated, 2)
        );
    }
    let _ = writeln!(m, "\n## Sensor 2 impact peak\n");
    match &s.peak {
        None => {
            let _ = writeln!(
                m,
                "Not checked: no percentile band file was given (it is not shipped; see \
                 `data/lobovsky2014/PROVENANCE.md`)."
            );
        }
        Some(c) => {
            let _ = writeln!(
                m,
                "Band: median peak {:.3} at t sqrt(g/d) = {:.3}; within ±{PEAK_TIME_TOLERANCE} \
                 of it the 2.5 % percentile reaches {:.3} and the 97.5 % percentile {:.3}.\n",
                c.band_median, c.band_time, c.band_lower, c.band_upper
            );
            match c.simulated {
                None => {
                    let _ = writeln!(
                        m,
                        "**Not passed**: the run ends before t sqrt(g/d) = {:.3}.",
                        c.band_time + PEAK_TIME_TOLERANCE
                    );
                }
                Some((t, p)) => {
                    let _ = writeln!(
                        m,
                        "Simulated peak {p:.3} at {t:.3}: time {}, value {}. **{}**.",
                        if c.time_ok { "inside" } else { "outside" },
                        if c.value_ok {
                            "inside the band"
                        } else {
                            "outside the band"
                        },
                        if c.passed() { "Passed" } else { "Not passed" }
                    );
                }
            }
            let _ = writeln!(
                m,
                "\nImpulse, the integral of p/(rho g d) over t sqrt(g/d) {:.3}–{:.3}: band median \
                 {:.4} (the 2.5 % and 97.5 % percentiles, pointwise in time, integrate to {:.4} \
                 and {:.4}); simulated {}. An incompressible model resolves an impact's impulse, \
                 not its peak (docs/VALIDATION.md).",
                c.band_time - IMPULSE_HALF_WIDTH,
                c.band_time + IMPULSE_HALF_WIDTH,
                c.band_impulse,
                c.band_impulse_lower,
                c.band_impulse_upper,
                c.simulated_impulse.map_or_else(
                    || "– (the run does not cover the window)".to_string(),
                    |j| format!(
                        "{j:.4}, {:+.1} % of the median's",
                        100.0 * (j / c.band_impulse - 1.0)
                    )
                )
            );
        }
    }
    let _ = writeln!(m, "\n## Pressure noise\n");
    let _ = writeln!(
        m,
        "RMS of the signal minus its centred {:.1} ms moving average, over t sqrt(g/d) {}–{}.\n",
        s.noise_average * 1e3,
        s.noise_window.0,
        s.noise_window.1
    );
    let _ = writeln!(
        m,
        "| sensor | simulated p/(rho g d) | simulated Pa | measured p/(rho g d) | measured Pa |"
    );
    let _ = writeln!(m, "|---|---|---|---|---|");
    let pa = |v: Option<Real>| v.map(|v| v * pressure_scale());
    for n in &s.noise {
        let _ = writeln!(
            m,
            "| {} | {} | {} | {} | {} |",
            n.name,
            fmt_opt(n.simulated, 4),
            fmt_opt(pa(n.simulated), 1),
            fmt_opt(n.measured, 4),
            fmt_opt(pa(n.measured), 1)
        );
    }
    let _ = writeln!(m, "\n## Plots\n");
    for p in &s.plots {
        if let Some(name) = p.file_name().and_then(|n| n.to_str()) {
            let _ = writeln!(m, "![{}]({name})", name.trim_end_matches(".png"));
        }
    }
    m
}
