//! Validation against the dam break of Lobovsky et al. (2014): the measured series, the paper's
//! error measure, plots and a report, all working from a run's `probes.csv`, so that they can be
//! used and tested without running the solver.
//!
//! - [`lobovsky`]: the measured pressures (sensors 1-4 on the far wall) and water levels
//!   (gauges H1-H4) of one repetition, shipped in `data/lobovsky2014/`; the sensor-2 percentile
//!   band, read from a file the user supplies; front positions derived from the measurements.
//! - [`nrmse`]: linear interpolation, the normalised RMSE and the pressure noise.
//! - [`plot`]: PNG line charts (no system fonts needed).
//! - [`report`]: reads `probes.csv`, compares every probe, and writes the plots and `report.md`
//!   ([`write_report`]).
//! - [`wave_train`]: regular wave trains (the paper's section 4.2) against the wave maker's
//!   target and the stream-function theory: heights, periods, reflection, profiles
//!   ([`wave_train::write_wave_train_report`]).
//! - [`breakwater`]: wall loads on the breakwater of Didier et al. (2014): impact peaks, their
//!   duration and the quasi-static load against Goda's and Sainflou's formulas
//!   ([`breakwater::write_breakwater_report`]).
//!
//! Everything is compared in the paper's non-dimensional form, with `d` = [`D`] = 0.3 m the
//! initial water depth: time `t sqrt(g/d)`, pressure `p / (rho g d)`, water level `h / d` and
//! position `x / d`, with `rho` = [`RHO`] and `g` = [`G`] (the values the measured files are
//! normalised with). `docs/VALIDATION.md` describes the method.

pub mod breakwater;
pub mod lobovsky;
pub mod nrmse;
pub mod plot;
pub mod report;
pub mod wave_train;

pub use report::{write_report, write_report_with, ReportOptions, Summary};

use crate::math::Real;
use std::io;
use std::path::PathBuf;

/// The initial water depth of the experiment, d = 0.3 m: the length scale.
pub const D: Real = 0.3;

/// Gravity the measured series are normalised with, in m/s².
pub const G: Real = 9.81;

/// Water density the measured pressures are normalised with, in kg/m³.
pub const RHO: Real = 1000.0;

/// The time scale `sqrt(d/g)` in s: `t sqrt(g/d) = t / time_scale()`.
pub fn time_scale() -> Real {
    (D / G).sqrt()
}

/// The pressure scale `rho g d` in Pa.
pub fn pressure_scale() -> Real {
    RHO * G * D
}

/// Why a validation step failed.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ValidationError {
    /// A file could not be read.
    #[error("could not read `{}`: {source}", path.display())]
    Read {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        source: io::Error,
    },
    /// A file's content is not what it should be.
    #[error("`{}` line {line}: {message}", path.display())]
    Parse {
        /// The file.
        path: PathBuf,
        /// Line number, from 1.
        line: usize,
        /// What is wrong.
        message: String,
    },
    /// A plot could not be drawn.
    #[error("could not draw `{}`: {message}", path.display())]
    Plot {
        /// The picture.
        path: PathBuf,
        /// What went wrong.
        message: String,
    },
    /// The case does not hold what the comparison needs, or its probe log lacks a column.
    #[error("{0}")]
    Case(String),
    /// An output file could not be written.
    #[error(transparent)]
    Output(#[from] crate::output::OutputError),
}
