use super::Kernel;
use crate::math::Real;

/// The Wendland C2 kernel in two dimensions:
/// `W(q) = 7 / (4 pi h^2) (1 - q/2)^4 (2 q + 1)` for `q = r/h <= 2`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WendlandC2 {
    h: Real,
    alpha: Real,
}

impl WendlandC2 {
    /// A kernel of smoothing length `h` (metres, > 0).
    pub fn new(h: Real) -> Self {
        let alpha = 7.0 / (4.0 * std::f64::consts::PI * h * h);
        Self { h, alpha }
    }
}

impl Kernel for WendlandC2 {
    #[inline]
    fn h(&self) -> Real {
        self.h
    }

    #[inline]
    fn support(&self) -> Real {
        2.0 * self.h
    }

    #[inline]
    fn w(&self, r: Real) -> Real {
        let q = r / self.h;
        if q >= 2.0 {
            return 0.0;
        }
        let t = 1.0 - 0.5 * q;
        let t2 = t * t;
        self.alpha * t2 * t2 * (2.0 * q + 1.0)
    }

    #[inline]
    fn dw_dr(&self, r: Real) -> Real {
        let q = r / self.h;
        if q >= 2.0 {
            return 0.0;
        }
        let t = 1.0 - 0.5 * q;
        -5.0 * self.alpha / self.h * q * t * t * t
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Integrates `f(r) 2 pi r dr` over the support with the midpoint rule.
    fn radial_integral(k: &WendlandC2, f: impl Fn(Real) -> Real) -> Real {
        let n = 20_000;
        let dr = k.support() / n as Real;
        (0..n)
            .map(|i| {
                let r = (i as Real + 0.5) * dr;
                f(r) * 2.0 * std::f64::consts::PI * r * dr
            })
            .sum()
    }

    #[test]
    fn normalised_to_one() {
        let k = WendlandC2::new(0.013);
        let total = radial_integral(&k, |r| k.w(r));
        // Midpoint rule with 2e4 intervals on a C2 function: error far below 1e-8.
        assert!((total - 1.0).abs() < 1e-8, "integral {total}");
    }

    #[test]
    fn derivative_matches_finite_difference() {
        let k = WendlandC2::new(0.02);
        for i in 1..40 {
            let r = i as Real * 0.001;
            let e = 1e-7;
            let fd = (k.w(r + e) - k.w(r - e)) / (2.0 * e);
            // Central difference error O(e^2 W''') ~ 1e-14 relative to W' ~ 1e3: use 1e-5 relative.
            assert!(
                (fd - k.dw_dr(r)).abs() <= 1e-5 * k.dw_dr(r).abs().max(1.0),
                "r={r}"
            );
        }
        assert_eq!(k.w(0.04), 0.0);
        assert_eq!(k.dw_dr(0.05), 0.0);
    }

    #[test]
    fn second_moment_of_gradient_is_identity() {
        // -int r_x dW/dx dA = 1 in each direction, i.e. -1/2 int r W'(r) dA = 1 in 2D.
        let k = WendlandC2::new(0.01);
        let m = radial_integral(&k, |r| -0.5 * r * k.dw_dr(r));
        assert!((m - 1.0).abs() < 1e-7, "moment {m}");
    }
}
