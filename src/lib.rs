//! # mdbc_isph
//!
//! Incompressible SPH (ISPH) with modified Dynamic Boundary Conditions (mDBC) at solid walls, for
//! free-surface water flows in two dimensions, after Simone, Cannata and Fourtakas (2026).
#![warn(missing_docs)]
// `!(x > 0.0)` is used on purpose throughout: it is true for NaN, which must fail every check.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod case;
pub mod checkpoint;
pub mod corrector;
pub mod ffi;
pub mod free_surface;
pub mod geometry;
pub mod kernel;
pub mod linsolve;
pub mod math;
pub mod mdbc;
pub mod memory;
pub mod neighbours;
pub mod operators;
pub mod output;
pub mod params;
pub mod particles;
mod pool;
pub mod ppe;
pub mod predictor;
pub mod probes;
pub mod shifting;
pub mod solver;
pub mod timestep;
pub mod timing;
pub mod turbulence;
pub mod validation;
pub mod waves;

pub use geometry::{FluidRegion, Geometry, Wall, WallCondition, WallMotion};
pub use math::{Real, Vector};
pub use params::Parameters;
pub use solver::{Fields, Solver, StepError, StepReport};
