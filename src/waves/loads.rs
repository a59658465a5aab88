//! Quasi-static wave pressures on a vertical wall: Sainflou's formula for non-breaking standing
//! waves and Goda's design formula, with the vertical breakwater on a rubble berm of Didier et
//! al. (2014) (the paper's section 4.3, `cases/breakwater_d0266.toml` and `_d0300.toml`).
//!
//! Heights `y` are measured up from the flume floor at the toe of the mound (the project's
//! coordinates: floor at `y = 0`, still water at `y = h`); pressures are in Pa. Goda (2000):
//! Y. Goda, Random Seas and Design of Maritime Structures, 2nd ed., World Scientific.
//!
//! Which applies:
//!
//! - **Sainflou** (1928), in the simplified form given by Goda (2000, chapter 4): the standing
//!   wave formed by the full reflection of non-breaking regular waves from a wall that rises from a
//!   flat bed of depth `h`. It is the theory for a wall in deep enough water (conventionally
//!   `h > 2 H`) with no mound that makes the waves break; on a high mound it underestimates.
//! - **Goda** (1974; 2000, chapter 4): the design formula for upright breakwaters on a rubble
//!   mound, calibrated on laboratory and prototype data, covering standing, breaking and broken
//!   waves (through `alpha2`, the effect of the mound). Here without the impulsive-pressure
//!   coefficient `alpha_I` of Takahashi et al. (1994), which would replace `alpha2` by
//!   `max(alpha2, alpha_I)`: the pressures are the quasi-static (pulsating) ones, not the
//!   short impact peaks.
//!
//! For Didier et al.'s breakwater the berm top lies 0.085 m (d = 0.266) or 0.119 m (d = 0.300)
//! below still water, less than or about the wave height of 0.1 m: the waves shoal and break on
//! the berm, outside Sainflou's scope, so Goda's formula is the applicable estimate (and an
//! estimate of the pulsating part only); Sainflou's is given for comparison, evaluated over the
//! wall as if the wall rose from the toe depth.

use super::{positive, wave_number, WaveError};
use crate::math::Real;
use std::f64::consts::PI;

/// Still-water density of fresh water in the laboratory, kg/m³.
pub const RHO_WATER: Real = 1000.0;

/// Heights above the floor of the six pressure sensors S1-S6 on the wall of
/// `cases/breakwater_d0266.toml` and `cases/breakwater_d0300.toml`, m: 0.055 m apart, the lowest
/// 0.0275 m above the berm top (0.181 m).
pub const DIDIER_SENSOR_HEIGHTS: [Real; 6] = [0.2085, 0.2635, 0.3185, 0.3735, 0.4285, 0.4835];

/// Wave height of the breakwater cases, m.
pub const DIDIER_WAVE_HEIGHT: Real = 0.1;

/// Wave period of the breakwater cases, s.
pub const DIDIER_PERIOD: Real = 1.3;

/// A vertical wall on a rubble berm: a flat floor, a seaward slope up to the berm crest, a flat
/// berm top and the wall, as `presets::didier_breakwater` builds it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Breakwater {
    /// Still-water depth `h` at the toe of the mound, m.
    pub toe_depth: Real,
    /// Height of the berm top above the floor, m.
    pub berm_height: Real,
    /// Seaward slope of the mound, horizontal run per unit rise (3 for 1:3).
    pub slope: Real,
    /// Width of the berm top from the slope's crest to the wall face, m.
    pub berm_width: Real,
    /// Height of the wall above the berm top, m.
    pub wall_height: Real,
}

impl Breakwater {
    /// The breakwater of Didier et al. (2014) with the given still-water depth at the toe (m):
    /// berm 0.181 m high with a 1:3 slope, wall 0.385 m high standing 0.2 m behind the crest.
    pub fn didier2014(toe_depth: Real) -> Self {
        Breakwater {
            toe_depth,
            berm_height: 0.181,
            slope: 3.0,
            berm_width: 0.2,
            wall_height: 0.385,
        }
    }

    fn validate(&self) -> Result<(), WaveError> {
        positive("toe depth", self.toe_depth)?;
        positive("berm height", self.berm_height)?;
        positive("slope", self.slope)?;
        positive("wall height", self.wall_height)?;
        if !(self.berm_width.is_finite() && self.berm_width >= 0.0) {
            return Err(WaveError(format!(
                "berm width must be finite and >= 0, got {}",
                self.berm_width
            )));
        }
        if self.berm_height >= self.toe_depth {
            return Err(WaveError(format!(
                "the berm top ({} m) must lie below still water ({} m)",
                self.berm_height, self.toe_depth
            )));
        }
        Ok(())
    }

    /// Water depth over the berm top, m (Goda's `d`, and `h'` since the wall stands on it).
    pub fn depth_over_berm(&self) -> Real {
        self.toe_depth - self.berm_height
    }

    /// Still-water depth at the distance `s` (m) seaward of the wall face, m.
    pub fn depth_seaward_of_wall(&self, s: Real) -> Real {
        let past_crest = s - self.berm_width;
        let bed = if past_crest <= 0.0 {
            self.berm_height
        } else {
            (self.berm_height - past_crest / self.slope).max(0.0)
        };
        self.toe_depth - bed
    }

    /// Height of the wall's top above the floor, m.
    pub fn wall_top(&self) -> Real {
        self.berm_height + self.wall_height
    }
}

/// Goda's pressures on the wall (quasi-static, without Takahashi's impulsive coefficient).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GodaPressure {
    /// Linear wavelength `L` at the toe depth `h`, m.
    pub wavelength: Real,
    /// Depth `h` at the toe, m.
    pub h: Real,
    /// Depth `h'` from still water to the base of the wall, m.
    pub h_prime: Real,
    /// Depth `d` over the berm (the armour layer), m.
    pub d: Real,
    /// Depth `h_b` at the distance `5 H` seaward of the wall, m.
    pub h_b: Real,
    /// `alpha1 = 0.6 + 0.5 [ (4 pi h / L) / sinh(4 pi h / L) ]^2`.
    pub alpha1: Real,
    /// `alpha2 = min( (h_b - d) / (3 h_b) (H / d)^2, 2 d / H )`.
    pub alpha2: Real,
    /// `alpha3 = 1 - (h' / h) [1 - 1 / cosh(2 pi h / L)]`.
    pub alpha3: Real,
    /// Height above still water where the pressure vanishes, `eta* = 0.75 (1 + cos beta) H`, m.
    pub eta_star: Real,
    /// Pressure at the still-water level, `p1 = 0.5 (1 + cos beta) (alpha1 + alpha2 cos^2 beta)
    /// rho g H`, Pa.
    pub p1: Real,
    /// Pressure the linear profile would reach at the toe depth, `p2 = p1 / cosh(2 pi h / L)`, Pa.
    pub p2: Real,
    /// Pressure at the base of the wall, `p3 = alpha3 p1`, Pa.
    pub p3: Real,
    /// Height of still water above the floor (`= h`), m.
    pub still_water: Real,
    /// Height of the wall's base above the floor, m.
    pub wall_base: Real,
    /// Height of the wall's top above the floor, m.
    pub wall_top: Real,
}

/// Goda's formula (Goda 2000, chapter 4) for regular waves of height `height` (m, Goda's
/// `H_max`; for regular laboratory waves the wave height itself) and period `period` (s)
/// approaching at angle `beta` (rad, 0 for normal incidence) the wall of `breakwater`, in water
/// of density `rho` (kg/m³) under gravity `g`; the modification factors `lambda1 = lambda2 = 1`
/// (a plain upright wall) and no impulsive coefficient. `L` is the linear wavelength at the toe
/// depth, `h_b` the depth at `5 H` seaward of the wall (Goda's `5 H_1/3`).
///
/// # Errors
///
/// An input that is not finite and positive (`beta` finite with `|beta| < pi / 2`), or a
/// breakwater whose berm reaches still water.
pub fn goda(
    breakwater: &Breakwater,
    height: Real,
    period: Real,
    beta: Real,
    rho: Real,
    g: Real,
) -> Result<GodaPressure, WaveError> {
    breakwater.validate()?;
    positive("wave height", height)?;
    positive("density", rho)?;
    if !(beta.is_finite() && beta.abs() < 0.5 * PI) {
        return Err(WaveError(format!(
            "the angle of incidence must be finite and below pi/2 in magnitude, got {beta}"
        )));
    }
    let h = breakwater.toe_depth;
    let k = wave_number(period, h, g)?;
    let wavelength = 2.0 * PI / k;
    let d = breakwater.depth_over_berm();
    let h_prime = d;
    let h_b = breakwater.depth_seaward_of_wall(5.0 * height);
    let x = 2.0 * k * h;
    let alpha1 = 0.6 + 0.5 * (x / x.sinh()).powi(2);
    let alpha2 = ((h_b - d) / (3.0 * h_b) * (height / d).powi(2)).min(2.0 * d / height);
    let alpha3 = 1.0 - h_prime / h * (1.0 - 1.0 / (k * h).cosh());
    let cb = beta.cos();
    let eta_star = 0.75 * (1.0 + cb) * height;
    let p1 = 0.5 * (1.0 + cb) * (alpha1 + alpha2 * cb * cb) * rho * g * height;
    Ok(GodaPressure {
        wavelength,
        h,
        h_prime,
        d,
        h_b,
        alpha1,
        alpha2,
        alpha3,
        eta_star,
        p1,
        p2: p1 / (k * h).cosh(),
        p3: alpha3 * p1,
        still_water: h,
        wall_base: breakwater.berm_height,
        wall_top: breakwater.wall_top(),
    })
}

impl GodaPressure {
    /// Goda's pressure (Pa, in excess of the still-water hydrostatic pressure, which the design
    /// formula leaves out) at the height `y` above the floor on the wall: `p1 (1 - z / eta*)`
    /// for `0 <= z < eta*` (`z = y - h` above still water), zero above `eta*`, and linear from `p1`
    /// at still water to `p3` at the wall's base below it.
    ///
    /// # Errors
    ///
    /// When `y` is not finite or lies off the wall (below its base or above its top).
    pub fn pressure_at(&self, y: Real) -> Result<Real, WaveError> {
        if !(y.is_finite() && y >= self.wall_base && y <= self.wall_top) {
            return Err(WaveError(format!(
                "height {y} m is off the wall ({} m to {} m)",
                self.wall_base, self.wall_top
            )));
        }
        let z = y - self.still_water;
        Ok(if z >= self.eta_star {
            0.0
        } else if z >= 0.0 {
            self.p1 * (1.0 - z / self.eta_star)
        } else {
            self.p1 + (self.p3 - self.p1) * (-z / self.h_prime)
        })
    }

    /// [`GodaPressure::pressure_at`] plus the still-water hydrostatic pressure
    /// `rho g max(h - y, 0)`: the total gauge pressure a sensor reads at the wave crest phase.
    ///
    /// # Errors
    ///
    /// As [`GodaPressure::pressure_at`].
    pub fn total_pressure_at(&self, y: Real, rho: Real, g: Real) -> Result<Real, WaveError> {
        Ok(self.pressure_at(y)? + rho * g * (self.still_water - y).max(0.0))
    }
}

/// Sainflou's pressures on a wall in a standing wave (simplified form, as in Goda 2000, chapter 4).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SainflouPressure {
    /// Linear wavelength `L` at the depth `h`, m.
    pub wavelength: Real,
    /// Depth `h` in front of the wall, m.
    pub h: Real,
    /// Incident wave height `H`, m.
    pub height: Real,
    /// Rise of the mean level of the standing wave, `h0 = (pi H^2 / L) coth(2 pi h / L)`, m.
    pub h0: Real,
    /// Wave pressure at the bed under the crest, `p2 = rho g H / cosh(2 pi h / L)`, Pa.
    pub p2: Real,
    /// Wave pressure at still water under the crest, `p1 = (p2 + rho g h) (H + h0) / (h + H +
    /// h0)`, Pa.
    pub p1: Real,
    /// Density times gravity, `rho g`, N/m³.
    pub rho_g: Real,
}

/// Sainflou's formula for regular non-breaking waves of height `height` (m) and period `period`
/// (s) fully reflected by a vertical wall rising from a flat bed of depth `depth` (m), in water of
/// density `rho` (kg/m³) under gravity `g`. Under the crest of the standing wave (the largest
/// shoreward load) the total pressure is linear from zero at the crest, `H + h0` above still
/// water, to `p1` at still water and on to `rho g h + p2` at the bed.
///
/// # Errors
///
/// An input that is not finite and positive.
pub fn sainflou(
    depth: Real,
    height: Real,
    period: Real,
    rho: Real,
    g: Real,
) -> Result<SainflouPressure, WaveError> {
    positive("wave height", height)?;
    positive("density", rho)?;
    let k = wave_number(period, depth, g)?;
    let wavelength = 2.0 * PI / k;
    let h0 = PI * height * height / wavelength / (k * depth).tanh();
    let p2 = rho * g * height / (k * depth).cosh();
    let p1 = (p2 + rho * g * depth) * (height + h0) / (depth + height + h0);
    Ok(SainflouPressure {
        wavelength,
        h: depth,
        height,
        h0,
        p2,
        p1,
        rho_g: rho * g,
    })
}

impl SainflouPressure {
    /// Height above still water of the standing wave's crest at the wall, `H + h0`, m.
    pub fn crest_elevation(&self) -> Real {
        self.height + self.h0
    }

    /// Depth below still water of the standing wave's trough at the wall, `H - h0`, m.
    pub fn trough_depth(&self) -> Real {
        self.height - self.h0
    }

    /// Total gauge pressure (Pa) at height `y` (m) above the bed under the crest: linear from 0 at
    /// `h + H + h0` to `p1` at `h` and to `rho g h + p2` at the bed; zero above the crest.
    pub fn total_pressure_crest(&self, y: Real) -> Real {
        let top = self.h + self.crest_elevation();
        if y >= top {
            0.0
        } else if y >= self.h {
            self.p1 * (top - y) / self.crest_elevation()
        } else {
            let bottom = self.rho_g * self.h + self.p2;
            self.p1 + (bottom - self.p1) * (self.h - y) / self.h
        }
    }

    /// Wave pressure (Pa) under the crest: [`SainflouPressure::total_pressure_crest`] less the
    /// still-water hydrostatic pressure `rho g max(h - y, 0)`; `p1` at still water, `p2` at the
    /// bed.
    pub fn pressure_crest(&self, y: Real) -> Real {
        self.total_pressure_crest(y) - self.rho_g * (self.h - y).max(0.0)
    }

    /// Total gauge pressure (Pa) at height `y` above the bed under the trough: linear from 0 at
    /// the trough, `H - h0` below still water, to `rho g h - p2` at the bed; zero above it.
    pub fn total_pressure_trough(&self, y: Real) -> Real {
        let surface = self.h - self.trough_depth();
        if y >= surface {
            0.0
        } else {
            (self.rho_g * self.h - self.p2) * (surface - y) / surface
        }
    }

    /// Wave pressure (Pa, negative: seaward) under the trough: the total less the still-water
    /// hydrostatic pressure; `-rho g (H - h0)` at the trough, `-p2` at the bed.
    pub fn pressure_trough(&self, y: Real) -> Real {
        self.total_pressure_trough(y) - self.rho_g * (self.h - y).max(0.0)
    }
}

/// Goda's wave pressure (Pa, excluding the still-water hydrostatic part) at the six sensors
/// [`DIDIER_SENSOR_HEIGHTS`] of the Didier et al. breakwater with toe depth `toe_depth` (m),
/// for its waves (`H` = 0.1 m, `T` = 1.3 s, normal incidence), fresh water and `g` = 9.81 m/s².
///
/// # Errors
///
/// As [`goda`].
pub fn goda_at_sensors(toe_depth: Real) -> Result<[Real; 6], WaveError> {
    let p = goda(
        &Breakwater::didier2014(toe_depth),
        DIDIER_WAVE_HEIGHT,
        DIDIER_PERIOD,
        0.0,
        RHO_WATER,
        super::G,
    )?;
    let mut out = [0.0; 6];
    for (o, &y) in out.iter_mut().zip(&DIDIER_SENSOR_HEIGHTS) {
        *o = p.pressure_at(y)?;
    }
    Ok(out)
}

/// Sainflou's wave pressure under the crest (Pa, excluding the still-water hydrostatic part) at
/// the six sensors [`DIDIER_SENSOR_HEIGHTS`], with the toe depth `toe_depth` (m) as the depth in
/// front of the wall, for the case's waves, fresh water and `g` = 9.81 m/s² (outside the
/// formula's validity for this breakwater: see the module's documentation).
///
/// # Errors
///
/// As [`sainflou`].
pub fn sainflou_at_sensors(toe_depth: Real) -> Result<[Real; 6], WaveError> {
    let p = sainflou(
        toe_depth,
        DIDIER_WAVE_HEIGHT,
        DIDIER_PERIOD,
        RHO_WATER,
        super::G,
    )?;
    let mut out = [0.0; 6];
    for (o, &y) in out.iter_mut().zip(&DIDIER_SENSOR_HEIGHTS) {
        *o = p.pressure_crest(y);
    }
    Ok(out)
}
