//! The piston wave maker for hosts that drive a paddle wall themselves
//! (`mdbc_solver_set_wall_velocity`): the motion of a case file's `piston` (`crate::waves`).

use super::ptr::{finite, input, out};
use super::status::{Failure, MdbcStatus};
use crate::waves::PistonWaveMaker;

/// A piston wave maker for regular waves, as `mdbc_piston_init` fills it: linear wave-maker
/// theory (the paper's Eq. 24-26 with Dean & Dalrymple's transfer function) and optionally
/// Madsen's (1971) second-order motion. The paddle's displacement from its rest position is
/// `r(t) S (1 - cos(omega t)) / 2 - r(t)^2 A2 sin(2 omega t)`, `r` rising as
/// `(1 - cos(pi t / ramp)) / 2` over `ramp` s; its velocity is the derivative.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MdbcPiston {
    /// Target wave height `H`, m.
    pub height: f64,
    /// Still-water depth at the paddle, m.
    pub depth: f64,
    /// Wave number `k`, 1/m.
    pub wave_number: f64,
    /// Angular frequency `omega`, rad/s.
    pub omega: f64,
    /// Stroke `S` (the full travel), m.
    pub stroke: f64,
    /// Ramp time, s (0: none).
    pub ramp: f64,
    /// Amplitude `A2` of the second-order displacement, m (0 for linear generation).
    pub second_order: f64,
}

impl From<PistonWaveMaker> for MdbcPiston {
    fn from(m: PistonWaveMaker) -> Self {
        MdbcPiston {
            height: m.height,
            depth: m.depth,
            wave_number: m.k,
            omega: m.omega,
            stroke: m.stroke,
            ramp: m.ramp,
            second_order: m.second_order,
        }
    }
}

impl MdbcPiston {
    /// The wave maker it describes, or `INVALID_ARGUMENT` naming the first bad field (a host
    /// may have filled or changed it by hand).
    fn maker(&self) -> Result<PistonWaveMaker, Failure> {
        for (name, v) in [
            ("height", self.height),
            ("depth", self.depth),
            ("wave_number", self.wave_number),
            ("omega", self.omega),
            ("stroke", self.stroke),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(invalid(format!(
                    "piston `{name}` = {v} must be finite and > 0"
                )));
            }
        }
        if !(self.ramp.is_finite() && self.ramp >= 0.0) {
            return Err(invalid(format!(
                "piston `ramp` = {} must be finite and >= 0",
                self.ramp
            )));
        }
        finite(self.second_order, "second_order")?;
        Ok(PistonWaveMaker {
            height: self.height,
            depth: self.depth,
            k: self.wave_number,
            omega: self.omega,
            stroke: self.stroke,
            ramp: self.ramp,
            second_order: self.second_order,
        })
    }
}

fn invalid(message: String) -> Failure {
    Failure::new(MdbcStatus::InvalidArgument, message)
}

/// Fills `*piston_out` with the wave maker for regular waves of height `height` (m) and period
/// `period` (s) in water `depth` m deep under gravity `gravity` (m/s², its magnitude), ramped up
/// over `ramp` s; `order` 1 is linear generation (the paper's), 2 adds Madsen's second-order
/// motion. The same motion as a case file's `piston` with these values (which uses gravity
/// 9.81). Errors: `INVALID_ARGUMENT` for a height, period, depth or gravity that is not finite
/// and positive, a negative ramp, an order other than 1 or 2, or, with order 2, waves beyond
/// Madsen's theory (`H L^2 / d^3` not below `8 pi^2 / 3`), or inputs so extreme that the stroke
/// is not finite; `*piston_out` is then unchanged.
///
/// # Safety
/// `piston_out` must be NULL or valid for one write.
#[no_mangle]
pub unsafe extern "C" fn mdbc_piston_init(
    height: f64,
    period: f64,
    depth: f64,
    ramp: f64,
    order: i32,
    gravity: f64,
    piston_out: *mut MdbcPiston,
) -> MdbcStatus {
    guard!({
        let o = out(piston_out, "piston_out")?;
        let m = PistonWaveMaker::from_period(height, period, depth, ramp, gravity)
            .and_then(|m| m.with_order(i64::from(order)))
            .map_err(|e| invalid(e.to_string()))?;
        let p = MdbcPiston::from(m);
        // Inputs of extreme size can give a stroke or amplitude that is not finite.
        p.maker()?;
        *o = p;
        Ok(())
    })
}

/// Writes the paddle's displacement from its rest position (m) and its velocity (m/s) at time
/// `t` (s; both 0 before `t = 0`). Give the velocity to `mdbc_solver_set_wall_velocity` (times
/// the stroke's direction) before each step. Errors: `INVALID_ARGUMENT` for a non-finite `t` or
/// a `*piston` that `mdbc_piston_init` could not have made (a field not finite, or not positive
/// where it must be); `NON_FINITE` when fields of extreme size overflow the motion; nothing is
/// written then.
///
/// # Safety
/// `piston` must be NULL or valid for one read; each output NULL or valid for one write.
#[no_mangle]
pub unsafe extern "C" fn mdbc_piston_motion(
    piston: *const MdbcPiston,
    t: f64,
    displacement_out: *mut f64,
    velocity_out: *mut f64,
) -> MdbcStatus {
    guard!({
        let p = input(piston, "piston")?;
        let x = out(displacement_out, "displacement_out")?;
        let v = out(velocity_out, "velocity_out")?;
        let t = finite(t, "t")?;
        let m = p.maker()?;
        let (d, u) = (m.displacement(t), m.velocity(t));
        if !(d.is_finite() && u.is_finite()) {
            return Err(Failure::new(
                MdbcStatus::NonFinite,
                format!("the paddle's motion at t = {t} is not finite ({d} m, {u} m/s)"),
            ));
        }
        *x = d;
        *v = u;
        Ok(())
    })
}
