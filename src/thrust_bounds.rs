//! Per-propeller thrust bounds and the exact 1-D reduction over the thrust and folding bounds.
//!
//! In a sustained configuration forward propellers stay in `[0, f_max]` and reversed ones in
//! `[f_min, 0]`, so no propeller crosses zero in flight (`sec:design`, powertrain). Written in
//! command space these are `eq:thrustLimsAsCtrlInputs`; here they stay in thrust space, where
//! they are a box.
//!
//! [`feasible_interval`] solves the one-dimensional linear programme that every agility figure
//! and every step of the hierarchical clamp reduces to: along a line `u(t) = u₀ + t w` in
//! thrust space, the set of `t` with `lower ⪯ u(t) ⪯ upper` and `G u(t) ⪰ δ` is an interval
//! (possibly empty), found exactly in closed form.

use nalgebra::{Matrix4, Vector4};

use crate::configuration::{Configuration, PropellerDirection};
use crate::scalar::{c, Real};
use crate::vehicle::PropellerParams;

/// Lower and upper thrust of each propeller, N.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ThrustBounds<T> {
    /// Lowest thrust of each propeller, N.
    pub lower: Vector4<T>,
    /// Highest thrust of each propeller, N.
    pub upper: Vector4<T>,
}

impl<T: Real> ThrustBounds<T> {
    /// The bounds of a sustained configuration: forward propellers `[idle, f_max]`, reversed
    /// ones `[f_min, −idle]`, with `idle ≥ 0` an optional margin away from zero (clamped so the
    /// interval never becomes empty).
    pub fn for_configuration(
        configuration: Configuration,
        propeller: &PropellerParams<T>,
        idle_margin: T,
    ) -> Self {
        let mut lower = Vector4::zeros();
        let mut upper = Vector4::zeros();
        for i in 0..4 {
            match configuration.propeller_direction(i) {
                PropellerDirection::Forward => {
                    upper[i] = propeller.thrust_max;
                    lower[i] = idle_margin.larger(T::zero()).smaller(propeller.thrust_max);
                }
                PropellerDirection::Reverse => {
                    lower[i] = propeller.thrust_min;
                    upper[i] = (-idle_margin.larger(T::zero())).larger(propeller.thrust_min);
                }
            }
        }
        ThrustBounds { lower, upper }
    }

    /// Every propeller in `[low, high]`.
    pub fn uniform(low: T, high: T) -> Self {
        ThrustBounds {
            lower: Vector4::repeat(low),
            upper: Vector4::repeat(high),
        }
    }

    /// Whether `u` lies in the box, with tolerance `tol` (N).
    pub fn contains(&self, u: &Vector4<T>, tol: T) -> bool {
        (0..4).all(|i| u[i] >= self.lower[i] - tol && u[i] <= self.upper[i] + tol)
    }

    /// `u` clamped into the box.
    pub fn clamp(&self, u: &Vector4<T>) -> Vector4<T> {
        Vector4::from_fn(|i, _| u[i].larger(self.lower[i]).smaller(self.upper[i]))
    }
}

/// The interval `[t_lo, t_hi]` of `t` for which `u₀ + t w` satisfies the box and, if given,
/// `G (u₀ + t w) ⪰ margin`; `None` when it is empty. Unbounded ends are `±∞`.
///
/// Each row `a·u ≥ b` gives `(a·w) t ≥ b − a·u₀`: an upper limit on `t` where `a·w < 0`, a
/// lower one where `a·w > 0`, and where `a·w = 0` the row is either always or never satisfied.
pub fn feasible_interval<T: Real>(
    bounds: &ThrustBounds<T>,
    folding: Option<&Matrix4<T>>,
    margin: T,
    u0: &Vector4<T>,
    w: &Vector4<T>,
) -> Option<(T, T)> {
    let mut line = LineInterval::new();
    for i in 0..4 {
        if !line.constrain(w[i], u0[i] - bounds.lower[i])
            || !line.constrain(-w[i], bounds.upper[i] - u0[i])
        {
            return None;
        }
    }
    if let Some(g) = folding {
        let gu = g * u0;
        let gw = g * w;
        for i in 0..4 {
            if !line.constrain(gw[i], gu[i] - margin) {
                return None;
            }
        }
    }
    line.interval()
}

/// The set of `t` that meets rows `slope t + excess ≥ 0`, narrowed one row at a time: an
/// upper limit where `slope < 0`, a lower one where `slope > 0`; where `slope = 0` the row
/// holds for every `t` or for none.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LineInterval<T> {
    lo: T,
    hi: T,
}

impl<T: Real> LineInterval<T> {
    /// Every `t`.
    pub fn new() -> Self {
        LineInterval {
            lo: c(f64::NEG_INFINITY),
            hi: c(f64::INFINITY),
        }
    }

    /// Adds the row `slope t + excess ≥ 0`; `false` when it holds for no `t`.
    pub fn constrain(&mut self, slope: T, excess: T) -> bool {
        if slope > T::zero() {
            self.lo = self.lo.larger(-excess / slope);
        } else if slope < T::zero() {
            self.hi = self.hi.smaller(-excess / slope);
        } else if excess < T::zero() {
            return false;
        }
        true
    }

    /// `[lo, hi]`, or `None` when empty.
    pub fn interval(&self) -> Option<(T, T)> {
        (self.lo <= self.hi).then_some((self.lo, self.hi))
    }
}

impl<T: Real> Default for LineInterval<T> {
    fn default() -> Self {
        Self::new()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::vehicle::VehicleParams;

    #[test]
    fn two_arms_bounds_reverse_the_folded_propellers() {
        let p = VehicleParams::<f64>::experimental().propeller;
        let b = ThrustBounds::for_configuration(Configuration::TwoArmsFolded24, &p, 0.1);
        assert_eq!(b.lower, Vector4::new(0.1, -3.4, 0.1, -3.4));
        assert_eq!(b.upper, Vector4::new(7.8, -0.1, 7.8, -0.1));
    }

    #[test]
    fn interval_along_a_single_thrust_is_its_box() {
        let b = ThrustBounds::uniform(0.0, 7.8);
        let (lo, hi) =
            feasible_interval(&b, None, 0.0, &Vector4::repeat(1.0), &Vector4::x()).unwrap();
        assert_eq!((lo, hi), (-1.0, 6.8));
    }

    #[test]
    fn a_start_outside_a_direction_it_cannot_leave_is_infeasible() {
        let b = ThrustBounds::uniform(0.0, 7.8);
        let u0 = Vector4::new(1.0, -1.0, 1.0, 1.0);
        assert_eq!(feasible_interval(&b, None, 0.0, &u0, &Vector4::x()), None);
    }
}
