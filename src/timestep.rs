//! Time-step control: fixed, or adaptive by the Courant, viscous and force limits.

use crate::math::Real;
use crate::params::{Parameters, TimeStepping};

/// The step for the next update. `v_max` and `a_max` are the largest fluid speed and
/// acceleration of the last step; `dt_max_default` the bound derived from the initial column.
pub fn choose(p: &Parameters, v_max: Real, a_max: Real, dt_max_default: Real) -> Real {
    match p.time_stepping {
        TimeStepping::Fixed(dt) => dt,
        TimeStepping::Adaptive { cfl, dt_max } => {
            let h = p.h();
            let mut dt = dt_max.unwrap_or(dt_max_default);
            if v_max > 0.0 {
                dt = dt.min(cfl * p.dx / v_max);
            }
            if p.nu > 0.0 {
                dt = dt.min(0.125 * h * h / p.nu);
            }
            if a_max > 0.0 {
                dt = dt.min(0.25 * (h / a_max).sqrt());
            }
            dt
        }
    }
}
