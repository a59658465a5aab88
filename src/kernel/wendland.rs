use super::Kernel;
use crate::math::Real;

/// The Wendland C2 kernel in two dimensions:
/// `W(q) = 7 / (4 pi h^2) (1 - q/2)^4 (2 q + 1)` for `q = r/h <= 2`.
///
/// The default is the kernel of zero support (`h = 0`: zero value and gradient at every `r > 0`),
/// the kernel of an empty neighbour list.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct WendlandC2 {
    h: Real,
    alpha: Real,
    /// `1 / (2h)`.
    half_inv_h: Real,
    /// `-5 alpha / h^2`, the factor of `t^3` in [`Kernel::grad_factor`].
    grad_c: Real,
}

impl WendlandC2 {
    /// A kernel of smoothing length `h` (metres, > 0).
    pub fn new(h: Real) -> Self {
        let alpha = 7.0 / (4.0 * std::f64::consts::PI * h * h);
        Self {
            h,
            alpha,
            half_inv_h: 0.5 / h,
            grad_c: -5.0 * alpha / (h * h),
        }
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

    /// `(dW/dr) / r = -5 alpha / h^2 (1 - q/2)^3`: the `q / r = 1 / h` of
    /// [`Kernel::dw_dr`] cancelled, so no division (the neighbour lists evaluate it at every use
    /// of a pair's gradient).
    #[inline]
    fn grad_factor(&self, r: Real) -> Real {
        if r >= 2.0 * self.h || r <= Real::EPSILON * self.h {
            return 0.0;
        }
        let t = 1.0 - r * self.half_inv_h;
        self.grad_c * t * t * t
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

    /// The closed form of `(dW/dr) / r` against the quotient it replaces, inside the support,
    /// at its edge and for coincident points.
    #[test]
    fn grad_factor_is_derivative_over_distance() {
        let k = WendlandC2::new(0.013);
        // The factor is largest (in magnitude) at r -> 0 and falls to 0 at the support.
        let largest = (k.dw_dr(1e-9) / 1e-9).abs();
        for i in 1..1000 {
            let r = i as Real * 1e-3 * k.support();
            let quotient = k.dw_dr(r) / r;
            // Both are a few roundings of the same polynomial: 1e-12 of the largest value is a
            // few thousand ulps of it, far below any physical effect and far above the rounding
            // of either (near the support both are tiny and their relative difference large).
            assert!(
                (k.grad_factor(r) - quotient).abs() <= 1e-12 * largest,
                "r = {r}: {} against {quotient}",
                k.grad_factor(r)
            );
        }
        assert_eq!(k.grad_factor(k.support()), 0.0);
        assert_eq!(k.grad_factor(1.5 * k.support()), 0.0);
        assert_eq!(k.grad_factor(0.0), 0.0);
        assert!(k.grad_factor(1e-9) < 0.0);
    }

    #[test]
    fn second_moment_of_gradient_is_identity() {
        // -int r_x dW/dx dA = 1 in each direction, i.e. -1/2 int r W'(r) dA = 1 in 2D.
        let k = WendlandC2::new(0.01);
        let m = radial_integral(&k, |r| -0.5 * r * k.dw_dr(r));
        assert!((m - 1.0).abs() < 1e-7, "moment {m}");
    }
}
