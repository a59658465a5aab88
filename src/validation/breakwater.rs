//! Wave loads on the vertical breakwater of Didier et al. (2014) (the paper's section 4.3) from a
//! run's `probes.csv`: per wall sensor, the impact peaks, their duration and the quasi-static
//! load of each wave, the quasi-static part against Goda's and Sainflou's formulas
//! ([`crate::waves::loads`]). No measured series of this experiment is available here, so
//! nothing is compared with a measurement: the formulas are estimates of the pulsating load, and
//! the impact figures are reported, not checked.
//!
//! - **Sensors**: the case's `pressure` probes whose names start with `S`, at their heights.
//! - **Wave part** of a sensor's pressure: the reading (a dry sensor reads 0) less its mean over
//!   the time the water is still at rest there: from 0.1 s to half the time the fastest linear
//!   wave, `sqrt(g d)`, needs from the paddle (x = 0) to the sensor. That is the hydrostatic
//!   pressure as the run resolves it (about `rho g (d - y - dx / 2)`: the surface row carries
//!   p = 0), so the wave part is zero at rest, as the formulas' is.
//! - **Waves at the wall**: from the first time, after the fastest wave can have come, that the
//!   lowest sensor's wave part averaged over `T / 20` exceeds `0.1 rho g H`: consecutive windows
//!   one period long, the first starting a quarter period before that time (so a window holds
//!   one wave's load); the last incomplete window is left out.
//! - **Quasi-static load** of a wave: the largest value in its window of the wave part averaged
//!   over a centred moving window of `T / 20` (65 ms for T = 1.3 s: impacts last about `0.01 T`,
//!   the quasi-static load `0.2-0.5 T`, the paper says), so an impact spike is averaged away and
//!   the pulsating load is kept.
//! - **Impact peak** of a wave: the largest raw wave part in the window; its **duration**: the
//!   time around the peak during which the raw signal stays above the midpoint between the
//!   quasi-static load and the peak (the width at half the excess over the quasi-static load).

use super::report::ProbeTable;
use super::ValidationError;
use crate::case::{Case, CaseProbe};
use crate::math::Real;
use crate::validation::nrmse::moving_average;
use crate::waves::loads::{goda, sainflou, Breakwater, GodaPressure, SainflouPressure};
use crate::waves::{PistonWaveMaker, G};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

const RHO: Real = 1000.0;

/// One wave's load at one sensor.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WaveLoad {
    /// Start of the wave's window, s.
    pub start: Real,
    /// Impact peak (wave part), Pa.
    pub peak: Real,
    /// Time of the peak, s.
    pub peak_time: Real,
    /// Width of the peak at half its excess over the quasi-static load, s.
    pub duration: Real,
    /// Quasi-static load (wave part), Pa.
    pub quasi_static: Real,
}

/// One sensor's loads.
#[derive(Clone, Debug, PartialEq)]
pub struct SensorLoads {
    /// Probe name.
    pub name: String,
    /// Height above the floor, m.
    pub y: Real,
    /// The waves at the wall, in order.
    pub waves: Vec<WaveLoad>,
    /// Goda's pressure at the sensor, Pa (wave part).
    pub goda: Real,
    /// Sainflou's pressure under the crest at the sensor, Pa (wave part).
    pub sainflou: Real,
}

impl SensorLoads {
    /// Mean of `f` over the waves, `None` without waves.
    pub fn mean(&self, f: impl Fn(&WaveLoad) -> Real) -> Option<Real> {
        (!self.waves.is_empty())
            .then(|| self.waves.iter().map(f).sum::<Real>() / self.waves.len() as Real)
    }
}

/// The whole comparison.
#[derive(Clone, Debug)]
pub struct BreakwaterSummary {
    /// Case name.
    pub name: String,
    /// The wave maker.
    pub maker: PistonWaveMaker,
    /// Goda's pressures (the coefficients in full).
    pub goda: GodaPressure,
    /// Sainflou's pressures.
    pub sainflou: SainflouPressure,
    /// Per sensor, lowest first.
    pub sensors: Vec<SensorLoads>,
    /// When the first wave reached the lowest sensor, s (`None`: never).
    pub arrival: Option<Real>,
    /// End of the record, s.
    pub t_end: Real,
    /// The report written.
    pub report: PathBuf,
}

/// The waves' loads of one sensor's wave-part record (see the module documentation).
pub fn wave_loads(t: &[Real], wave_part: &[Real], arrival: Real, period: Real) -> Vec<WaveLoad> {
    let smooth = moving_average(t, wave_part, period / 20.0);
    let end = t.last().copied().unwrap_or(0.0);
    let mut out = Vec::new();
    let mut a = arrival - 0.25 * period;
    while a + period <= end {
        let b = a + period;
        let rows: Vec<usize> = (0..t.len()).filter(|&i| t[i] >= a && t[i] < b).collect();
        let peak_row = rows
            .iter()
            .copied()
            .max_by(|&i, &j| wave_part[i].total_cmp(&wave_part[j]));
        let quasi = rows
            .iter()
            .map(|&i| smooth[i])
            .fold(Real::NEG_INFINITY, Real::max);
        if let Some(p) = peak_row {
            let peak = wave_part[p];
            let level = 0.5 * (peak + quasi);
            let (mut lo, mut hi) = (p, p);
            while lo > 0 && t[lo - 1] >= a && wave_part[lo - 1] > level {
                lo -= 1;
            }
            while hi + 1 < t.len() && t[hi + 1] < b && wave_part[hi + 1] > level {
                hi += 1;
            }
            // Half a sample on each side: the crossing lies between the last sample above the
            // level and the first below it.
            let left = if lo > 0 {
                0.5 * (t[lo] + t[lo - 1])
            } else {
                t[lo]
            };
            let right = if hi + 1 < t.len() {
                0.5 * (t[hi] + t[hi + 1])
            } else {
                t[hi]
            };
            out.push(WaveLoad {
                start: a,
                peak,
                peak_time: t[p],
                duration: right - left,
                quasi_static: quasi,
            });
        }
        a = b;
    }
    out
}

/// Compares the run's wall sensors with Goda's and Sainflou's formulas and writes
/// `out_dir/report.md`.
///
/// # Errors
///
/// A case without a piston motion or `S` pressure probes, a probe log that cannot be read or
/// lacks a column, a formula that refuses the input, or a file that cannot be written.
pub fn write_breakwater_report(
    case: &Case,
    probes_csv: &Path,
    out_dir: &Path,
) -> Result<BreakwaterSummary, ValidationError> {
    let bad = |m: String| ValidationError::Case(m);
    let maker = case
        .motions
        .iter()
        .find_map(|m| m.piston().transpose())
        .ok_or_else(|| bad("the case has no `piston` motion".into()))?
        .map_err(|e| bad(format!("the piston motion: {e}")))?;
    let d = maker.depth;
    let period = maker.period();
    let mut sensors: Vec<(String, Real, Real)> = case
        .probes
        .iter()
        .filter_map(|p| match p {
            CaseProbe::Pressure { name, point, .. } if name.starts_with('S') => {
                Some((name.clone(), point[1], point[0]))
            }
            _ => None,
        })
        .collect();
    if sensors.is_empty() {
        return Err(bad(
            "the case has no wall sensor (a `pressure` probe named S...)".into(),
        ));
    }
    sensors.sort_by(|a, b| a.1.total_cmp(&b.1));
    let formula = |e: crate::waves::WaveError| bad(format!("the load formulas: {e}"));
    let bw = Breakwater::didier2014(d);
    let goda_p = goda(&bw, maker.height, period, 0.0, RHO, G).map_err(formula)?;
    let sainflou_p = sainflou(d, maker.height, period, RHO, G).map_err(formula)?;
    let table = ProbeTable::read(probes_csv)?;
    // The fastest linear wave, sqrt(g d), sets when the water at a sensor is still at rest.
    let rest_until = |x: Real| x.max(0.0) / (G * d).sqrt();
    let wave_part = |name: &str, x: Real| -> Result<Vec<Real>, ValidationError> {
        let c = table
            .column(name)
            .ok_or_else(|| bad(format!("probes.csv has no column `{name}`")))?;
        let reading: Vec<Real> = c
            .iter()
            .map(|&p| if p.is_finite() { p } else { 0.0 })
            .collect();
        let rest: Vec<Real> = table
            .t
            .iter()
            .zip(&reading)
            .filter(|(t, _)| **t >= 0.1 && **t <= 0.5 * rest_until(x))
            .map(|(_, p)| *p)
            .collect();
        let baseline = if rest.is_empty() {
            0.0
        } else {
            rest.iter().sum::<Real>() / rest.len() as Real
        };
        Ok(reading.iter().map(|p| p - baseline).collect())
    };
    let lowest = wave_part(&sensors[0].0, sensors[0].2)?;
    let smooth = moving_average(&table.t, &lowest, period / 20.0);
    let threshold = 0.1 * RHO * G * maker.height;
    let arrival = table
        .t
        .iter()
        .zip(&smooth)
        .find(|(t, p)| **t >= rest_until(sensors[0].2) && **p > threshold)
        .map(|(t, _)| *t);
    let mut out = Vec::new();
    for (name, y, x) in &sensors {
        let w = wave_part(name, *x)?;
        let waves = arrival
            .map(|a| wave_loads(&table.t, &w, a, period))
            .unwrap_or_default();
        out.push(SensorLoads {
            name: name.clone(),
            y: *y,
            waves,
            goda: goda_p.pressure_at(*y).unwrap_or(0.0),
            sainflou: sainflou_p.pressure_crest(*y),
        });
    }
    std::fs::create_dir_all(out_dir)
        .map_err(|e| crate::output::OutputError::new(out_dir, "create directory", e))?;
    let report = out_dir.join("report.md");
    let summary = BreakwaterSummary {
        name: case.name.clone(),
        maker,
        goda: goda_p,
        sainflou: sainflou_p,
        sensors: out,
        arrival,
        t_end: table.t.last().copied().unwrap_or(0.0),
        report: report.clone(),
    };
    crate::output::write_atomic(&report, markdown(&summary, probes_csv).as_bytes())?;
    Ok(summary)
}

fn markdown(s: &BreakwaterSummary, probes_csv: &Path) -> String {
    let m = &s.maker;
    let mut o = String::new();
    let _ = writeln!(o, "# Breakwater wave loads: {}\n", s.name);
    let _ = writeln!(
        o,
        "From `{}` (to t = {:.2} s). Waves: H = {} m, T = {:.3} s, d = {} m at the toe. No \
         measured series is compared: the formulas estimate the quasi-static (pulsating) load.\n",
        probes_csv.display(),
        s.t_end,
        m.height,
        m.period(),
        m.depth
    );
    let g = &s.goda;
    let _ =
        writeln!(
        o,
        "Goda: alpha1 {:.3}, alpha2 {:.3}, alpha3 {:.3}, eta* {:.4} m, p1 {:.0} Pa, p3 {:.0} Pa. \
         Sainflou: set-up h0 {:.4} m, p1 {:.0} Pa, p2 {:.0} Pa.\n",
        g.alpha1, g.alpha2, g.alpha3, g.eta_star, g.p1, g.p3, s.sainflou.h0, s.sainflou.p1,
        s.sainflou.p2
    );
    match s.arrival {
        Some(a) => {
            let _ = writeln!(o, "First wave at the lowest sensor: t = {a:.3} s.\n");
        }
        None => {
            let _ = writeln!(o, "No wave reached the lowest sensor.\n");
        }
    }
    let _ = writeln!(
        o,
        "| sensor | y (m) | waves | quasi-static, mean (Pa) | Goda (Pa) | Sainflou (Pa) | run / Goda | run / Sainflou | impact peak, mean / max (Pa) | peak / quasi-static | peak duration, mean (ms) |"
    );
    let _ = writeln!(o, "|---|---|---|---|---|---|---|---|---|---|---|");
    for sn in &s.sensors {
        let q = sn.mean(|w| w.quasi_static);
        let p = sn.mean(|w| w.peak);
        let pmax = sn.waves.iter().map(|w| w.peak).fold(Real::NAN, Real::max);
        let dur = sn.mean(|w| w.duration);
        let ratio = |a: Option<Real>, b: Real| match a {
            Some(a) if b > 0.0 => format!("{:.2}", a / b),
            _ => "-".into(),
        };
        let f0 = |v: Option<Real>| v.map_or("-".into(), |v| format!("{v:.0}"));
        let _ = writeln!(
            o,
            "| {} | {} | {} | {} | {:.0} | {:.0} | {} | {} | {} / {} | {} | {} |",
            sn.name,
            sn.y,
            sn.waves.len(),
            f0(q),
            sn.goda,
            sn.sainflou,
            ratio(q, sn.goda),
            ratio(q, sn.sainflou),
            f0(p),
            if pmax.is_finite() {
                format!("{pmax:.0}")
            } else {
                "-".into()
            },
            match (p, q) {
                (Some(p), Some(q)) if q > 0.0 => format!("{:.2}", p / q),
                _ => "-".into(),
            },
            dur.map_or("-".into(), |d| format!("{:.1}", 1e3 * d)),
        );
    }
    o
}
