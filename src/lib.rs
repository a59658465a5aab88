//! # mdbc_isph
//!
//! Incompressible SPH (ISPH) with modified Dynamic Boundary Conditions (mDBC) at solid walls, for
//! free-surface water flows in two dimensions, after Simone, Cannata and Fourtakas (2026).
#![warn(missing_docs)]

pub mod geometry;
pub mod linsolve;
pub mod math;
