//! Validation of regular wave trains (the paper's section 4.2) from a run's `probes.csv` and the
//! case it ran: wave height and period at the gauges against the wave maker's target, the height
//! lost along the channel, the reflection the damping zone leaves (two-gauge method of Goda &
//! Suzuki), and the horizontal velocity, total and dynamic pressure (Eq. 28) under a crest and a
//! trough against the stream-function theory of the same wave in a closed flume.
//!
//! What the case must hold (the shipped `cases/wave_train_h005.toml` and `wave_train_h010.toml`
//! do): a `piston` motion (its target height, depth and period are the reference; the paddle is
//! assumed to stand at x = 0 and make waves towards +x), `elevation` probes (the gauges), and for
//! the profiles `velocity` probes of the x component and `pressure` probes at one x, with an
//! `elevation` probe at that x.
//!
//! - **Analysis window** of a gauge at x: from `ramp + x / c_g + 2 T` (the wave maker's ramp, the
//!   time the front of the wave group needs to get there at the linear group velocity `c_g`, and
//!   two more periods for the front to pass) to the end of the record. Heights and periods are
//!   the zero up-crossing means over the complete waves in the window; the first-harmonic height
//!   of a least-squares fit at the target period is given beside them, with the fitted period
//!   (the one whose five-harmonic fit leaves the least residual), and the periodic fit's
//!   second harmonic next to Stokes's bound amplitude (a free second harmonic from the paddle
//!   makes it beat along the channel).
//! - **Height lost**: the first-harmonic height at the first gauge less that at the last gauge
//!   before the damping zone, over the first (the zero up-crossing heights carry the surface's
//!   particle noise).
//! - **Reflection**: of the gauge pairs before the damping zone whose spacing lies between 0.05
//!   and 0.45 wavelengths, the one closest to a quarter wavelength, over the window both share
//!   when it spans at least two periods.
//! - **Profiles**: at the profile's gauge, the third crest of the periodic wave fitted to its
//!   window (the first crest at or after the window's start, plus two periods) and the trough
//!   that follows it (the probe rows nearest those times; the record's own highest sample is
//!   moved by the surface's roughness and a gauge's spikes); each probe point in the water at
//!   that row against the stream-function wave (Fenton's Fourier
//!   method, Stokes' second definition of the celerity: no net flux, the closed flume's return
//!   current) at its crest or trough phase. The dynamic pressure of the run is Eq. 28 with the
//!   gauge's elevation at that row: `p - rho g (eta - z)`.

use super::plot::{draw_png, Area, Chart, Curve, Style};
use super::report::ProbeTable;
use super::ValidationError;
use crate::case::{Case, CaseProbe};
use crate::math::Real;
use crate::probes::Component;
use crate::waves::analysis::{
    fitted_period, goda_suzuki, harmonic_fit, periodic_fit, window_heights, zero_up_crossing,
    Reflection, WindowHeight,
};
use crate::waves::stream_function::{CurrentCriterion, StreamFunctionWave};
use crate::waves::{PistonWaveMaker, G};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// Water density of the comparison, kg/m³ (the solver's).
const RHO: Real = 1000.0;

/// Fourier terms of the stream-function solution: 24 resolves waves of these steepnesses to
/// well under 0.1 % (the wave-theory tests check convergence with the order).
const STREAM_FUNCTION_ORDER: usize = 24;

/// A wave gauge of the case.
#[derive(Clone, Debug, PartialEq)]
pub struct Gauge {
    /// Probe (column) name.
    pub name: String,
    /// Position along the channel, m.
    pub x: Real,
}

/// The profile probes at one x.
#[derive(Clone, Debug, PartialEq)]
pub struct ProfileSetup {
    /// Position along the channel, m.
    pub x: Real,
    /// The gauge at that x (for the crest and trough times and Eq. 28's `eta`).
    pub gauge: String,
    /// Horizontal-velocity probes: height above the floor (m) and column name, lowest first.
    pub velocity: Vec<(Real, String)>,
    /// Pressure probes: height above the floor (m) and column name, lowest first.
    pub pressure: Vec<(Real, String)>,
}

/// What a wave-train validation compares, read from the case.
#[derive(Clone, Debug)]
pub struct WaveTrainSetup {
    /// Case name.
    pub name: String,
    /// The wave maker (target height, depth, period, linear wavelength, ramp).
    pub maker: PistonWaveMaker,
    /// Start of the damping zone, m (`None`: no zone).
    pub damping_start: Option<Real>,
    /// The gauges, by increasing x.
    pub gauges: Vec<Gauge>,
    /// The profile probes, when the case has them.
    pub profile: Option<ProfileSetup>,
}

impl WaveTrainSetup {
    /// Reads the setup from a case (see the module documentation for what it must hold).
    ///
    /// # Errors
    ///
    /// No `piston` motion, a bad one, or no `elevation` probe.
    pub fn from_case(case: &Case) -> Result<Self, ValidationError> {
        let bad = |m: String| ValidationError::Case(m);
        let maker = case
            .motions
            .iter()
            .find_map(|m| m.piston().transpose())
            .ok_or_else(|| {
                bad("the case has no `piston` motion to take the target wave from".into())
            })?
            .map_err(|e| bad(format!("the piston motion: {e}")))?;
        let params = case
            .parameters()
            .map_err(|e| bad(format!("the parameters: {e}")))?;
        let damping_start = (params.damping_zone_end > params.damping_zone_start)
            .then_some(params.damping_zone_start);
        let mut gauges: Vec<Gauge> = case
            .probes
            .iter()
            .filter_map(|p| match p {
                CaseProbe::Elevation { name, x } => Some(Gauge {
                    name: name.clone(),
                    x: *x,
                }),
                _ => None,
            })
            .collect();
        if gauges.is_empty() {
            return Err(bad("the case has no `elevation` probe (wave gauge)".into()));
        }
        gauges.sort_by(|a, b| a.x.total_cmp(&b.x));
        let profile = profile_setup(case, &gauges);
        Ok(Self {
            name: case.name.clone(),
            maker,
            damping_start,
            gauges,
            profile,
        })
    }

    /// Linear group velocity of the target wave, m/s.
    pub fn group_velocity(&self) -> Real {
        let m = &self.maker;
        crate::waves::group_velocity(m.k, m.depth, crate::waves::G)
    }

    /// Start of the analysis window of a gauge at `x`, s (module documentation).
    pub fn window_start(&self, x: Real) -> Real {
        let m = &self.maker;
        m.ramp + x.max(0.0) / self.group_velocity() + 2.0 * m.period()
    }

    /// Start of the window of a gauge's second harmonic at `x`, s: the free second harmonic a
    /// paddle makes runs at the group velocity of waves of period `T / 2`, slower than the
    /// wave's, so the window starts when its front has passed, `ramp + x / c_g(T / 2) + T`.
    pub fn second_harmonic_start(&self, x: Real) -> Real {
        let m = &self.maker;
        m.ramp + x.max(0.0) / self.free_second_harmonic().1 + m.period()
    }

    /// Wave number (1/m) and group velocity (m/s) of a free second harmonic, a linear wave of
    /// period `T / 2` (NaN for a period the dispersion relation refuses).
    pub fn free_second_harmonic(&self) -> (Real, Real) {
        let m = &self.maker;
        crate::waves::wave_number(0.5 * m.period(), m.depth, crate::waves::G)
            .map(|k2| {
                (
                    k2,
                    crate::waves::group_velocity(k2, m.depth, crate::waves::G),
                )
            })
            .unwrap_or((Real::NAN, Real::NAN))
    }

    /// True when a gauge at `x` lies before the damping zone.
    fn before_damping(&self, x: Real) -> bool {
        self.damping_start.map_or(true, |s| x < s)
    }
}

/// The profile probes: the x with the most x-velocity probes that also has a gauge.
fn profile_setup(case: &Case, gauges: &[Gauge]) -> Option<ProfileSetup> {
    let same = |a: Real, b: Real| (a - b).abs() < 1e-9;
    let mut best: Option<ProfileSetup> = None;
    for g in gauges {
        let mut velocity: Vec<(Real, String)> = Vec::new();
        let mut pressure: Vec<(Real, String)> = Vec::new();
        for p in &case.probes {
            match p {
                CaseProbe::Velocity {
                    name,
                    point,
                    component: Component::X,
                } if same(point[0], g.x) => velocity.push((point[1], name.clone())),
                CaseProbe::Pressure { name, point, .. } if same(point[0], g.x) => {
                    pressure.push((point[1], name.clone()))
                }
                _ => {}
            }
        }
        if velocity.is_empty() && pressure.is_empty() {
            continue;
        }
        velocity.sort_by(|a, b| a.0.total_cmp(&b.0));
        pressure.sort_by(|a, b| a.0.total_cmp(&b.0));
        let n = velocity.len() + pressure.len();
        if best
            .as_ref()
            .map_or(true, |b| n > b.velocity.len() + b.pressure.len())
        {
            best = Some(ProfileSetup {
                x: g.x,
                gauge: g.name.clone(),
                velocity,
                pressure,
            });
        }
    }
    best
}

/// Wave statistics at one gauge.
#[derive(Clone, Debug, PartialEq)]
pub struct GaugeResult {
    /// The gauge.
    pub gauge: Gauge,
    /// The analysis window, s.
    pub window: (Real, Real),
    /// Complete waves in the window.
    pub waves: usize,
    /// Mean zero up-crossing height, m.
    pub height: Real,
    /// Mean zero up-crossing period, s.
    pub period: Real,
    /// The period whose fit of the mean and [`PERIODIC_HARMONICS`] harmonics leaves the
    /// smallest residual over the window, searched within 10 % of the target
    /// ([`fitted_period`]), s: every sample counts, where a zero up-crossing period rests on the
    /// crossings, which the surface's particle-scale roughness moves and multiplies. NaN where
    /// the fit fails.
    pub fitted_period: Real,
    /// First-harmonic height at the target period, m.
    pub harmonic_height: Real,
    /// Crest-to-trough height of the periodic part of the record, its first
    /// [`PERIODIC_HARMONICS`] harmonics at the target period fitted by least squares, m.
    pub periodic_height: Real,
    /// Amplitude of the second harmonic, m, from the periodic fit over the window from
    /// [`WaveTrainSetup::second_harmonic_start`] to the end of the record (NaN when that is
    /// shorter than two periods): constant along the flume where only the bound harmonic is
    /// there, beating where the paddle also made a free one.
    pub second_harmonic: Real,
    /// Mean level in the window less the still-water depth, m.
    pub mean_level: Real,
    /// First-harmonic height over windows of [`HEIGHT_WINDOW_PERIODS`] periods a period apart
    /// across the window ([`window_heights`]): how the train's height at the gauge moves in
    /// time, which the height over the whole window averages.
    pub window_heights: Vec<WindowHeight>,
}

impl GaugeResult {
    /// Height error relative to the target `h`.
    pub fn height_error(&self, h: Real) -> Real {
        self.height / h - 1.0
    }

    /// Period error relative to the target `t`.
    pub fn period_error(&self, t: Real) -> Real {
        self.period / t - 1.0
    }

    /// Fitted-period error relative to the target `t`.
    pub fn fitted_period_error(&self, t: Real) -> Real {
        self.fitted_period / t - 1.0
    }
}

/// One profile (a crest or a trough) against the theory.
#[derive(Clone, Debug, PartialEq)]
pub struct ProfileResult {
    /// Time of the row, s.
    pub t: Real,
    /// The gauge's surface height above the floor at that time, m.
    pub eta: Real,
    /// Heights (m) and values of the run and the theory: horizontal velocity, m/s.
    pub velocity: Vec<(Real, Real, Real)>,
    /// Total pressure, Pa.
    pub pressure: Vec<(Real, Real, Real)>,
    /// Dynamic pressure (Eq. 28), Pa.
    pub dynamic_pressure: Vec<(Real, Real, Real)>,
}

/// The RMSE of the paper's profiles against SAWW under the third crest and trough (section
/// 4.2: Fig. 16, H = 0.05 m; Fig. 17, H = 0.1 m; both at d = 0.5 m), as (crest, trough) for
/// u, p_tot and p_dyn, printed as the paper gives them (it states no units); `None` for another
/// wave.
pub fn paper_profile_rmse(depth: Real, height: Real) -> Option<[(&'static str, &'static str); 3]> {
    let near = |a: Real, b: Real| (a - b).abs() < 1e-6;
    if !near(depth, 0.5) {
        return None;
    }
    if near(height, 0.05) {
        Some([
            ("0.0655", "0.036"),
            ("0.0114", "0.0111"),
            ("0.034", "0.0159"),
        ])
    } else if near(height, 0.1) {
        Some([
            ("0.062", "0.0135"),
            ("0.0054", "0.0118"),
            ("0.0515", "0.026"),
        ])
    } else {
        None
    }
}

/// Root-mean-square difference of the run against the theory over the points, `None` for none.
pub fn rmse(points: &[(Real, Real, Real)]) -> Option<Real> {
    if points.is_empty() {
        return None;
    }
    let s: Real = points.iter().map(|(_, a, b)| (a - b) * (a - b)).sum();
    Some((s / points.len() as Real).sqrt())
}

/// Mean difference of the run against the theory over the points (the RMSE's bias: the RMSE
/// squared is this squared plus the variance of the difference), `None` for none. Under a
/// crest or trough a uniform offset of the pressure is a mean level that differs from the
/// still water's.
pub fn mean_error(points: &[(Real, Real, Real)]) -> Option<Real> {
    if points.is_empty() {
        return None;
    }
    let s: Real = points.iter().map(|(_, a, b)| a - b).sum();
    Some(s / points.len() as Real)
}

/// Everything a wave-train validation found.
#[derive(Clone, Debug)]
pub struct WaveTrainSummary {
    /// The setup compared.
    pub setup: WaveTrainSetup,
    /// The stream-function wave of the target height and period.
    pub theory: StreamFunctionWave,
    /// Per gauge, by increasing x; `None` where the record has no complete wave in its window.
    pub gauges: Vec<(Gauge, Option<GaugeResult>)>,
    /// First-harmonic height lost from the first to the last gauge before the damping zone:
    /// (first, last, fraction lost).
    pub height_lost: Option<(String, String, Real)>,
    /// The two gauges and the separation, or why there is none.
    pub reflection: Result<(String, String, Reflection), String>,
    /// Under the third crest and trough: (crest, trough), or why there is none.
    pub profiles: Result<(ProfileResult, ProfileResult), String>,
    /// The report written.
    pub report: PathBuf,
}

/// Harmonics of the periodic fit of a gauge record: the stream-function waves of the shipped
/// cases have 99.9 % of their crest-to-trough height in their first five.
pub const PERIODIC_HARMONICS: usize = 5;

/// How far from the paddle's period the fitted period is searched, as a fraction: ten times
/// the 1 % target, so that a miss of the target is measured, not cut off at the edge.
/// The scan's 64 periods across the interval are 0.3 % of the period apart, finer than the
/// residual's minimum is wide (about one period over the number of waves in the window: 7 % for
/// 14 waves), so the scan lands in it before the golden-section refinement.
const FITTED_PERIOD_SPREAD: Real = 0.1;

/// Periods in each window of [`GaugeResult::window_heights`]: two, so that the surface's
/// particle-scale roughness (of the order of a spacing at a crest and at a trough, over a few
/// samples) is averaged over two crests and troughs, while a change of the train's height over
/// a few periods still shows. The windows start a period apart.
pub const HEIGHT_WINDOW_PERIODS: Real = 2.0;

/// Fewest wave periods in the window of a two-gauge reflection estimate: over a shorter one the
/// first-harmonic fits are biased by the higher harmonics and the noise (the fit's error falls
/// as one over the number of periods).
const MIN_REFLECTION_PERIODS: Real = 2.0;

/// The part of a column inside `[a, b]`: times and values.
fn window(t: &[Real], v: &[Real], (a, b): (Real, Real)) -> (Vec<Real>, Vec<Real>) {
    t.iter()
        .zip(v)
        .filter(|(t, _)| **t >= a && **t <= b)
        .map(|(t, v)| (*t, *v))
        .unzip()
}

fn column<'a>(table: &'a ProbeTable, name: &str) -> Result<&'a [Real], ValidationError> {
    table
        .column(name)
        .ok_or_else(|| ValidationError::Case(format!("probes.csv has no column `{name}`")))
}

fn gauge_result(
    setup: &WaveTrainSetup,
    table: &ProbeTable,
    g: &Gauge,
) -> Result<Option<GaugeResult>, ValidationError> {
    let end = table.t.last().copied().unwrap_or(0.0);
    let w = (setup.window_start(g.x), end);
    let (t, v) = window(&table.t, column(table, &g.name)?, w);
    let Ok(zc) = zero_up_crossing(&t, &v) else {
        return Ok(None);
    };
    let harmonic = harmonic_fit(&t, &v, setup.maker.period())
        .map(|f| f.height)
        .unwrap_or(Real::NAN);
    let periodic = periodic_fit(&t, &v, setup.maker.period(), PERIODIC_HARMONICS)
        .map(|f| f.height)
        .unwrap_or(Real::NAN);
    let fitted = fitted_period(
        &t,
        &v,
        setup.maker.period(),
        FITTED_PERIOD_SPREAD,
        PERIODIC_HARMONICS,
    )
    .unwrap_or(Real::NAN);
    let windows = window_heights(&t, &v, setup.maker.period(), HEIGHT_WINDOW_PERIODS, 1.0)
        .unwrap_or_default();
    let w2 = (setup.second_harmonic_start(g.x), end);
    let second = if w2.1 - w2.0 >= 2.0 * setup.maker.period() {
        let (t2, v2) = window(&table.t, column(table, &g.name)?, w2);
        periodic_fit(&t2, &v2, setup.maker.period(), PERIODIC_HARMONICS)
            .map(|f| f.amplitudes.get(1).copied().unwrap_or(Real::NAN))
            .unwrap_or(Real::NAN)
    } else {
        Real::NAN
    };
    Ok(Some(GaugeResult {
        gauge: g.clone(),
        window: w,
        waves: zc.waves.len(),
        height: zc.mean_height,
        period: zc.mean_period,
        fitted_period: fitted,
        harmonic_height: harmonic,
        periodic_height: periodic,
        second_harmonic: second,
        mean_level: zc.mean_level - setup.maker.depth,
        window_heights: windows,
    }))
}

fn reflection(
    setup: &WaveTrainSetup,
    table: &ProbeTable,
    theory: &StreamFunctionWave,
) -> Result<Result<(String, String, Reflection), String>, ValidationError> {
    let l = theory.wavelength;
    let usable: Vec<&Gauge> = setup
        .gauges
        .iter()
        .filter(|g| setup.before_damping(g.x))
        .collect();
    let mut best: Option<(&Gauge, &Gauge, Real)> = None;
    for (i, a) in usable.iter().enumerate() {
        for b in &usable[i + 1..] {
            let r = (b.x - a.x) / l;
            if (0.05..=0.45).contains(&r)
                && best.map_or(true, |(_, _, s)| (r - 0.25).abs() < (s - 0.25).abs())
            {
                best = Some((a, b, r));
            }
        }
    }
    let Some((a, b, _)) = best else {
        return Ok(Err(
            "no two gauges before the damping zone are 0.05-0.45 wavelengths apart".into(),
        ));
    };
    let end = table.t.last().copied().unwrap_or(0.0);
    let w = (setup.window_start(b.x), end);
    let period = setup.maker.period();
    if w.1 - w.0 < MIN_REFLECTION_PERIODS * period {
        return Ok(Err(format!(
            "the record ends {:.2} s after `{}`'s window opens at {:.2} s: under {MIN_REFLECTION_PERIODS} periods",
            (w.1 - w.0).max(0.0),
            b.name,
            w.0
        )));
    }
    let (t, va) = window(&table.t, column(table, &a.name)?, w);
    let (_, vb) = window(&table.t, column(table, &b.name)?, w);
    Ok(
        goda_suzuki(&t, &va, &vb, b.x - a.x, theory.k, setup.maker.period())
            .map(|r| (a.name.clone(), b.name.clone(), r))
            .map_err(|e| e.to_string()),
    )
}

/// The profile at row `row` against the theory at phase `x - c t = phase` (0: crest, L/2:
/// trough).
fn profile_at(
    profile: &ProfileSetup,
    table: &ProbeTable,
    row: usize,
    theory: &StreamFunctionWave,
    phase: Real,
) -> Result<ProfileResult, ValidationError> {
    let eta = column(table, &profile.gauge)?[row];
    let surface = theory.surface_height(phase, 0.0);
    let wet = |z: Real, v: Real| v.is_finite() && z < eta && z < surface;
    let mut velocity = Vec::new();
    for (z, name) in &profile.velocity {
        let v = column(table, name)?[row];
        if wet(*z, v) {
            velocity.push((*z, v, theory.velocity(phase, *z, 0.0).0));
        }
    }
    let mut pressure = Vec::new();
    let mut dynamic_pressure = Vec::new();
    for (z, name) in &profile.pressure {
        let p = column(table, name)?[row];
        if wet(*z, p) {
            pressure.push((*z, p, theory.pressure(phase, *z, 0.0, RHO)));
            dynamic_pressure.push((
                *z,
                p - RHO * theory.g * (eta - z),
                theory.dynamic_pressure(phase, *z, 0.0, RHO),
            ));
        }
    }
    Ok(ProfileResult {
        t: table.t[row],
        eta,
        velocity,
        pressure,
        dynamic_pressure,
    })
}

fn profiles(
    setup: &WaveTrainSetup,
    table: &ProbeTable,
    theory: &StreamFunctionWave,
) -> Result<Result<(ProfileResult, ProfileResult), String>, ValidationError> {
    let Some(profile) = &setup.profile else {
        return Ok(Err("the case has no profile probes".into()));
    };
    let eta = column(table, &profile.gauge)?;
    let end = table.t.last().copied().unwrap_or(0.0);
    let t0 = setup.window_start(profile.x);
    let (t, v) = window(&table.t, eta, (t0, end));
    // The crest and trough times of the periodic wave fitted to the gauge's whole window: the
    // record's own highest sample is moved by the surface's particle-scale roughness and a
    // gauge's one-sample spikes (docs/VALIDATION.md, "The paper's wave trains with both
    // changes").
    let period = setup.maker.period();
    let Ok(fit) = periodic_fit(&t, &v, period, PERIODIC_HARMONICS) else {
        return Ok(Err(format!(
            "no periodic fit at `{}` after t = {t0:.2} s",
            profile.gauge
        )));
    };
    let omega = 2.0 * std::f64::consts::PI / period;
    // The first time at or after `from` with phase `ph`.
    let next = |from: Real, ph: Real| {
        let t = ph / omega;
        t + ((from - t) / period).ceil() * period
    };
    // The third crest from the window's start, and the trough after it.
    let crest_t = next(t0, fit.crest_phase) + 2.0 * period;
    let trough_t = next(crest_t, fit.trough_phase);
    if trough_t > end {
        return Ok(Err(format!(
            "the record at `{}` ends at {end:.2} s, before the third wave's trough ({trough_t:.2} s)",
            profile.gauge
        )));
    }
    let nearest = |at: Real| {
        (0..table.t.len())
            .filter(|&i| eta[i].is_finite())
            .min_by(|&i, &j| (table.t[i] - at).abs().total_cmp(&(table.t[j] - at).abs()))
    };
    let (Some(crest), Some(trough)) = (nearest(crest_t), nearest(trough_t)) else {
        return Ok(Err(format!("`{}` has no finite sample", profile.gauge)));
    };
    Ok(Ok((
        profile_at(profile, table, crest, theory, 0.0)?,
        profile_at(profile, table, trough, theory, 0.5 * theory.wavelength)?,
    )))
}

/// Compares the run in `run_dir` (its `probes.csv`) with the case's target wave and writes
/// `out_dir/report.md` and the plots `eta_<gauge>.png`, `profile_u.png`, `profile_p.png` and
/// `profile_pdyn.png`.
///
/// # Errors
///
/// A case without a piston or gauges, a probe log that cannot be read or lacks a column, a
/// stream-function solution that fails, or a file that cannot be written.
pub fn write_wave_train_report(
    case: &Case,
    probes_csv: &Path,
    out_dir: &Path,
) -> Result<WaveTrainSummary, ValidationError> {
    let setup = WaveTrainSetup::from_case(case)?;
    let table = ProbeTable::read(probes_csv)?;
    let m = &setup.maker;
    let theory = StreamFunctionWave::new(
        m.depth,
        m.height,
        m.period(),
        G,
        CurrentCriterion::MassTransport(0.0),
        STREAM_FUNCTION_ORDER,
    )
    .map_err(|e| ValidationError::Case(format!("the stream-function wave: {e}")))?;
    let mut gauges = Vec::new();
    for g in &setup.gauges {
        gauges.push((g.clone(), gauge_result(&setup, &table, g)?));
    }
    let before: Vec<&GaugeResult> = gauges
        .iter()
        .filter_map(|(_, r)| r.as_ref())
        .filter(|r| setup.before_damping(r.gauge.x))
        .collect();
    let height_lost = match (before.first(), before.last()) {
        (Some(a), Some(b)) if b.gauge.x > a.gauge.x => Some((
            a.gauge.name.clone(),
            b.gauge.name.clone(),
            1.0 - b.harmonic_height / a.harmonic_height,
        )),
        _ => None,
    };
    let reflection = reflection(&setup, &table, &theory)?;
    let profiles = profiles(&setup, &table, &theory)?;
    std::fs::create_dir_all(out_dir)
        .map_err(|e| crate::output::OutputError::new(out_dir, "create directory", e))?;
    let report = out_dir.join("report.md");
    let mut summary = WaveTrainSummary {
        setup,
        theory,
        gauges,
        height_lost,
        reflection,
        profiles,
        report: report.clone(),
    };
    draw_plots(&summary, &table, out_dir)?;
    let text = markdown(&summary, probes_csv, &table);
    crate::output::write_atomic(&report, text.as_bytes())?;
    summary.report = report;
    Ok(summary)
}

/// `height_in_time.png`: the first three gauges' window heights ([`GaugeResult::window_heights`])
/// at their windows' middles against the target and its 5 % band; nothing without windows.
fn draw_height_in_time(s: &WaveTrainSummary, out_dir: &Path) -> Result<(), ValidationError> {
    let h = s.setup.maker.height;
    let half = 0.5 * HEIGHT_WINDOW_PERIODS * s.setup.maker.period();
    let series: Vec<(String, Vec<Real>, Vec<Real>)> = s
        .gauges
        .iter()
        .filter_map(|(g, r)| {
            let w = &r.as_ref()?.window_heights;
            (!w.is_empty()).then(|| {
                (
                    format!("{} (x = {} m)", g.name, g.x),
                    w.iter().map(|w| w.start + half).collect(),
                    w.iter().map(|w| w.height).collect(),
                )
            })
        })
        .take(3)
        .collect();
    let Some((first, last)) = series.iter().flat_map(|(_, t, _)| t.iter().copied()).fold(
        None,
        |acc: Option<(Real, Real)>, t| match acc {
            None => Some((t, t)),
            Some((a, b)) => Some((a.min(t), b.max(t))),
        },
    ) else {
        return Ok(());
    };
    // The legend sits in the upper right corner: the range runs on past the last window by
    // two fifths of the windows' span, so that it covers no window.
    let span = [
        first - half,
        last + half + 0.4 * (last - first + 2.0 * half),
    ];
    let (target, lower, upper) = ([h, h], [0.95 * h, 0.95 * h], [1.05 * h, 1.05 * h]);
    let styles = [Style::Simulated, Style::Points, Style::OtherMeasured];
    let mut curves = vec![Curve {
        label: format!("target H = {h} m"),
        t: &span,
        v: &target,
        style: Style::Measured,
    }];
    for ((label, t, v), style) in series.iter().zip(styles) {
        curves.push(Curve {
            label: label.clone(),
            t,
            v,
            style,
        });
    }
    draw_png(
        &out_dir.join("height_in_time.png"),
        &Chart {
            title: format!(
                "first-harmonic height over {HEIGHT_WINDOW_PERIODS}-period windows, at their middles"
            ),
            x_label: "t (s)".into(),
            y_label: "H (m)".into(),
            x_range: Some((span[0], span[1])),
            curves,
            area: Some(Area {
                label: "target +- 5 %".into(),
                t: &span,
                lower: &lower,
                upper: &upper,
            }),
        },
    )
}

fn draw_plots(
    s: &WaveTrainSummary,
    table: &ProbeTable,
    out_dir: &Path,
) -> Result<(), ValidationError> {
    let d = s.setup.maker.depth;
    for (g, r) in &s.gauges {
        let eta: Vec<Real> = column(table, &g.name)?.iter().map(|v| v - d).collect();
        let mut curves = vec![Curve {
            label: "simulated".into(),
            t: &table.t,
            v: &eta,
            style: Style::Simulated,
        }];
        // The stream-function elevation, phase-fitted to the run's first harmonic over the
        // analysis window, drawn over that window.
        let (tw, theory) = match r {
            Some(r) => phase_fitted(s, table, g, r)?,
            None => (Vec::new(), Vec::new()),
        };
        if !tw.is_empty() {
            curves.push(Curve {
                label: "stream function (target H, T), phase-fitted".into(),
                t: &tw,
                v: &theory,
                style: Style::Measured,
            });
        }
        draw_png(
            &out_dir.join(format!("eta_{}.png", g.name)),
            &Chart {
                title: format!("{}: surface elevation at x = {} m", g.name, g.x),
                x_label: "t (s)".into(),
                y_label: "eta (m)".into(),
                x_range: None,
                curves,
                area: None,
            },
        )?;
    }
    draw_height_in_time(s, out_dir)?;
    if let Ok((crest, trough)) = &s.profiles {
        let pick = |p: &ProfileResult, which: usize| -> [Vec<Real>; 3] {
            let pts = match which {
                0 => &p.velocity,
                1 => &p.pressure,
                _ => &p.dynamic_pressure,
            };
            [
                pts.iter().map(|x| x.0).collect(),
                pts.iter().map(|x| x.1).collect(),
                pts.iter().map(|x| x.2).collect(),
            ]
        };
        for (which, file, label) in [
            (0, "profile_u.png", "horizontal velocity u (m/s)"),
            (1, "profile_p.png", "total pressure p (Pa)"),
            (2, "profile_pdyn.png", "dynamic pressure p_dyn (Pa, Eq. 28)"),
        ] {
            let c = pick(crest, which);
            let t = pick(trough, which);
            draw_png(
                &out_dir.join(file),
                &Chart {
                    title: format!("{label} under the third crest and trough"),
                    x_label: "height above the floor z (m)".into(),
                    y_label: label.into(),
                    x_range: None,
                    curves: vec![
                        Curve {
                            label: "crest, stream function".into(),
                            t: &c[0],
                            v: &c[2],
                            style: Style::Measured,
                        },
                        Curve {
                            label: "crest, simulated".into(),
                            t: &c[0],
                            v: &c[1],
                            style: Style::Simulated,
                        },
                        Curve {
                            label: "trough, stream function".into(),
                            t: &t[0],
                            v: &t[2],
                            style: Style::OtherMeasured,
                        },
                        Curve {
                            label: "trough, simulated".into(),
                            t: &t[0],
                            v: &t[1],
                            style: Style::Points,
                        },
                    ],
                    area: None,
                },
            )?;
        }
    }
    Ok(())
}

/// The theory's elevation over a gauge's window, its phase set by the run's first harmonic.
fn phase_fitted(
    s: &WaveTrainSummary,
    table: &ProbeTable,
    g: &Gauge,
    r: &GaugeResult,
) -> Result<(Vec<Real>, Vec<Real>), ValidationError> {
    let (t, v) = window(&table.t, column(table, &g.name)?, r.window);
    let Ok(fit) = harmonic_fit(&t, &v, s.setup.maker.period()) else {
        return Ok((Vec::new(), Vec::new()));
    };
    // eta_1 = a cos(w t) + b sin(w t) = A cos(w (t - t_c)): crests at t_c = atan2(b, a) / w.
    let w = 2.0 * std::f64::consts::PI / fit.period;
    let t_c = fit.sin.atan2(fit.cos) / w;
    let c = s.theory.celerity;
    let eta = t
        .iter()
        .map(|&ti| s.theory.elevation(-c * (ti - t_c), 0.0))
        .collect();
    Ok((t, eta))
}

fn pct(x: Real) -> String {
    format!("{:+.1} %", 100.0 * x)
}

/// The table of the gauges' first-harmonic heights over two-period windows
/// ([`GaugeResult::window_heights`]).
fn height_in_time(o: &mut String, s: &WaveTrainSummary) {
    let h = s.setup.maker.height;
    let _ = writeln!(o, "## The height in time\n");
    let _ = writeln!(
        o,
        "First-harmonic height over windows of {HEIGHT_WINDOW_PERIODS} periods starting a period \
         apart across each gauge's window: how far the train's height moves in time, which the \
         heights above average. Standard deviation over the windows; within 5 %: the share of \
         windows within the target's 5 %.\n"
    );
    let _ = writeln!(
        o,
        "| gauge | windows | lowest (m) | median (m) | highest (m) | standard deviation (m) | within 5 % |"
    );
    let _ = writeln!(o, "|---|---|---|---|---|---|---|");
    for (g, r) in &s.gauges {
        let mut v: Vec<Real> = r
            .as_ref()
            .map(|r| r.window_heights.iter().map(|w| w.height).collect())
            .unwrap_or_default();
        if v.is_empty() {
            let _ = writeln!(o, "| {} | 0 | - | - | - | - | - |", g.name);
            continue;
        }
        v.sort_by(|a, b| a.total_cmp(b));
        let n = v.len() as Real;
        let mean = v.iter().sum::<Real>() / n;
        let sd = (v.iter().map(|x| (x - mean).powi(2)).sum::<Real>() / n).sqrt();
        let median = if v.len() % 2 == 1 {
            v[v.len() / 2]
        } else {
            0.5 * (v[v.len() / 2 - 1] + v[v.len() / 2])
        };
        let within = v.iter().filter(|x| (*x / h - 1.0).abs() <= 0.05).count();
        let _ = writeln!(
            o,
            "| {} | {} | {:.4} | {:.4} | {:.4} | {:.4} | {:.0} % |",
            g.name,
            v.len(),
            v[0],
            median,
            v[v.len() - 1],
            sd,
            100.0 * within as Real / n
        );
    }
    let _ = writeln!(o);
    let drawn = s
        .gauges
        .iter()
        .any(|(_, r)| r.as_ref().is_some_and(|r| !r.window_heights.is_empty()));
    if drawn {
        let _ = writeln!(o, "![height in time](height_in_time.png)\n");
    }
}

fn markdown(s: &WaveTrainSummary, probes_csv: &Path, table: &ProbeTable) -> String {
    let m = &s.setup.maker;
    let th = &s.theory;
    let mut o = String::new();
    let _ = writeln!(o, "# Wave-train validation: {}\n", s.setup.name);
    let _ = writeln!(
        o,
        "From `{}` ({} rows, to t = {:.2} s).\n",
        probes_csv.display(),
        table.t.len(),
        table.t.last().copied().unwrap_or(0.0)
    );
    let _ = writeln!(
        o,
        "Target (piston wave maker, {}): H = {} m, T = {:.4} s, L = {:.4} m, d = {} m, \
         stroke {:.4} m, ramp {} s. Stream function (order {}, closed flume: no net flux): \
         L = {:.4} m, c = {:.4} m/s, crest {:+.4} m, trough {:+.4} m, return current {:.4} m/s.\n",
        if m.second_order == 0.0 {
            "linear theory".to_string()
        } else {
            format!(
                "linear theory and Madsen's second order, A2 = {:.3} mm",
                1e3 * m.second_order
            )
        },
        m.height,
        m.period(),
        m.wavelength(),
        m.depth,
        m.stroke,
        m.ramp,
        th.order,
        th.wavelength,
        th.celerity,
        th.crest_elevation(),
        th.trough_elevation(),
        th.eulerian_current,
    );
    let bound = crate::waves::stokes_second_harmonic(m.height, m.k, m.depth);
    let (k2, group) = s.setup.free_second_harmonic();
    let beat = 2.0 * std::f64::consts::PI / (k2 - 2.0 * m.k);
    let _ = writeln!(
        o,
        "Second harmonic: Stokes's bound amplitude {:.2} mm; a free second harmonic from the \
         paddle would beat against it with a period of {:.3} m along the flume. It runs at \
         {:.3} m/s (the wave at {:.3} m/s), so the gauges' second harmonic below is fitted from \
         `ramp + x / {:.3} m/s + T` to the end of the record ('-' where that is shorter than \
         two periods).\n",
        1e3 * bound,
        beat,
        group,
        s.setup.group_velocity(),
        group
    );
    let _ = writeln!(o, "## Gauges\n");
    let _ = writeln!(
        o,
        "Zero up-crossing means over the complete waves from the window's start to the end of \
         the record, and the first harmonic at the paddle's period over the same window; the \
         targets are 5 % in height and 1 % in period. Crest to trough, the zero up-crossing \
         height also carries what is not periodic: the surface's particle-scale roughness, \
         the gauge's one-sample spikes and the wave-to-wave scatter. The periodic height is \
         crest to trough of the record's first {PERIODIC_HARMONICS} harmonics at the paddle's \
         period (least squares over the window), the height a regular-wave theory predicts; \
         the first-harmonic height leaves out the higher harmonics. The fitted period is the \
         one, within 10 % of the paddle's, whose fit of the mean and {PERIODIC_HARMONICS} \
         harmonics leaves the least residual over the window: it rests on every sample, where \
         the zero up-crossing period rests on the crossings, which the surface's roughness \
         moves and, where it crosses the band about the mean, adds.\n"
    );
    let _ = writeln!(
        o,
        "| gauge | x (m) | window (s) | waves | H (m) | H error | T (s) | T error | fitted T (s) | fitted T error | periodic H (m) | periodic error | first-harmonic H (m) | first-harmonic error | second harmonic (mm) | mean level (m) |"
    );
    let _ = writeln!(
        o,
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"
    );
    for (g, r) in &s.gauges {
        match r {
            Some(r) => {
                let _ = writeln!(
                    o,
                    "| {} | {} | {:.2}-{:.2} | {} | {:.4} | {} | {:.4} | {} | {:.4} | {} | {:.4} | {} | {:.4} | {} | {} | {:+.4} |",
                    g.name,
                    g.x,
                    r.window.0,
                    r.window.1,
                    r.waves,
                    r.height,
                    pct(r.height_error(m.height)),
                    r.period,
                    pct(r.period_error(m.period())),
                    r.fitted_period,
                    pct(r.fitted_period_error(m.period())),
                    r.periodic_height,
                    pct(r.periodic_height / m.height - 1.0),
                    r.harmonic_height,
                    pct(r.harmonic_height / m.height - 1.0),
                    if r.second_harmonic.is_finite() {
                        format!("{:.2}", 1e3 * r.second_harmonic)
                    } else {
                        "-".to_string()
                    },
                    r.mean_level
                );
            }
            None => {
                let _ = writeln!(
                    o,
                    "| {} | {} | from {:.2} | 0 | - | - | - | - | - | - | - | - | - | - | - | - |",
                    g.name,
                    g.x,
                    s.setup.window_start(g.x)
                );
            }
        }
    }
    let _ = writeln!(o);
    match &s.height_lost {
        Some((a, b, f)) => {
            let _ = writeln!(
                o,
                "First-harmonic height lost from `{a}` to `{b}`: {}.\n",
                pct(*f)
            );
        }
        None => {
            let _ = writeln!(o, "Height lost: fewer than two gauges with waves.\n");
        }
    }
    height_in_time(&mut o, s);
    let _ = writeln!(o, "## Reflection (Goda & Suzuki, two gauges)\n");
    match &s.reflection {
        Ok((a, b, r)) => {
            let _ = writeln!(
                o,
                "`{a}` and `{b}` ({:.3} L apart): incident amplitude {:.4} m, reflected {:.4} m, \
                 Kr = {:.3}.\n",
                r.spacing_over_wavelength, r.incident_amplitude, r.reflected_amplitude, r.kr
            );
        }
        Err(e) => {
            let _ = writeln!(o, "Not computed: {e}.\n");
        }
    }
    let _ = writeln!(o, "## Profiles under the third crest and trough\n");
    match &s.profiles {
        Ok((crest, trough)) => {
            let _ = writeln!(
                o,
                "At the profile gauge, the crest at t = {:.3} s (surface {:.4} m above the floor, \
                 theory {:.4} m) and the trough at t = {:.3} s (surface {:.4} m, theory {:.4} m). \
                 RMSE of the run against the stream function over the probe points in the water:\n",
                crest.t,
                crest.eta,
                m.depth + th.crest_elevation(),
                trough.t,
                trough.eta,
                m.depth + th.trough_elevation()
            );
            let _ = writeln!(
                o,
                "| quantity | crest RMSE | trough RMSE | crest / trough, over sqrt(g d) or \
                 rho g d | the paper, crest / trough | mean error (run - theory), crest / trough | \
                 points (crest, trough) |"
            );
            let _ = writeln!(o, "|---|---|---|---|---|---|---|");
            let f = |x: Option<Real>, scale: Real, unit: &str| {
                x.map_or("-".to_string(), |v| format!("{:.4} {unit}", v * scale))
            };
            let signed = |x: Option<Real>, scale: Real, unit: &str| {
                x.map_or("-".to_string(), |v| format!("{:+.4} {unit}", v * scale))
            };
            let paper = paper_profile_rmse(m.depth, m.height);
            let (u_ref, p_ref) = ((G * m.depth).sqrt(), RHO * G * m.depth);
            for (k, (label, c, t, scale, unit, reference)) in [
                ("u", &crest.velocity, &trough.velocity, 1.0, "m/s", u_ref),
                (
                    "p_tot",
                    &crest.pressure,
                    &trough.pressure,
                    1e-3,
                    "kPa",
                    p_ref,
                ),
                (
                    "p_dyn",
                    &crest.dynamic_pressure,
                    &trough.dynamic_pressure,
                    1e-3,
                    "kPa",
                    p_ref,
                ),
            ]
            .into_iter()
            .enumerate()
            {
                let nd = |x: Option<Real>| {
                    x.map_or("-".to_string(), |v| format!("{:.4}", v / reference))
                };
                let _ = writeln!(
                    o,
                    "| {label} | {} | {} | {} / {} | {} | {} / {} | {}, {} |",
                    f(rmse(c), scale, unit),
                    f(rmse(t), scale, unit),
                    nd(rmse(c)),
                    nd(rmse(t)),
                    paper.map_or("-".to_string(), |p| format!("{} / {}", p[k].0, p[k].1)),
                    signed(mean_error(c), scale, unit),
                    signed(mean_error(t), scale, unit),
                    c.len(),
                    t.len()
                );
            }
            if paper.is_some() {
                let _ = writeln!(
                    o,
                    "\nThe paper's values (its Fig. 16 for H = 0.05 m, Fig. 17 for H = 0.1 m, \
                     against SAWW) come without units. They are of the size of the \
                     non-dimensional column (velocity over sqrt(g d) = {u_ref:.3} m/s, pressure \
                     over rho g d = {:.3} kPa), which is this report's reading of them.",
                    p_ref * 1e-3
                );
            }
            let _ = writeln!(
                o,
                "\n![u](profile_u.png)\n![p](profile_p.png)\n![p_dyn](profile_pdyn.png)\n"
            );
        }
        Err(e) => {
            let _ = writeln!(o, "Not computed: {e}.\n");
        }
    }
    for (g, _) in &s.gauges {
        let _ = writeln!(o, "![{0}](eta_{0}.png)", g.name);
    }
    o
}
