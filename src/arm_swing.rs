//! The swing of one arm about its hinge between its stops, and the approach law that brings
//! an unfolding arm onto its unfolded stop slowly instead of at full speed.
//!
//! # The swing
//! While arm `i` moves the hinge passes no torque about its axis `y_{A_i}` (`sec:sysModel`:
//! `y_{A_i} · τ_{r_i} = 0` between the stops), so about the hinge point `H_i`
//!
//! ```text
//! I_H β̈ = −L f + m_A a r_x(β),        β = 0 unfolded, β = π/2 folded,
//! ```
//!
//! with
//! - `I_H = J_{A,yy} + m_A (d_{HA,x}² + d_{HA,z}²)`: the arm's inertia about its hinge axis;
//! - `L = d_{PA,x} − d_{HA,x}`: the lever of the thrust `f` (along `z_{A_i}`) about the hinge
//!   (positive thrust unfolds, `β̇ < 0`);
//! - `r_x(β) = a cos β + b sin β`, `(a, b) = (−d_{HA,x}, −d_{HA,z})`: the outward lever of the
//!   arm's centre of mass about the hinge, and `h(β) = b cos β − a sin β` its height above the
//!   hinge along `z_B` (`r_x = −h'`);
//! - `a`: the specific force the hinge feels along `−z_B` (`g` in hover).
//!
//! The terms dropped — the body's rotation and its recoil (the body is not an inertial
//! support) — are left to the feedback below; the hinge angle and rate are measured.
//!
//! # The approach law
//! The paper's unfold (`sec:tunnel`) switches to the unfolded cascade at once: the folded
//! arms' propellers push them through 90° and they hit the stop at ≈ 38 rad/s. The inelastic
//! impact kicks the arms meant to stay (held on their stops only by their own thrust) off
//! them. With the thrust cut to zero the arm still decelerates under `a`: from `β` to the stop
//! it loses the kinetic energy `m_A a (h(0) − h(β))`. The approach speed is the speed that
//! a share `η` of that braking brings down to a landing speed `v_ℓ`:
//!
//! ```text
//! v_ref(β)² = v_ℓ² + 2 η m_A a (h(0) − h(β)) / I_H,
//! ```
//!
//! and the thrust that makes the unfolding speed `s = −β̇` follow it with rate gain `k`,
//!
//! ```text
//! f(β, β̇) = ( I_H k (v_ref(β + β̇ τ_m) − s) + m_A a r_x(β) ) / L,    clamped to [0, ∞),
//! ```
//!
//! with the reference read `τ_m` ahead (the motors' time constant) and `k = 1/(2 τ_m)`, which
//! damps the speed loop through the first-order motor at `ζ = 1/√2`.
//!
//! is an upper limit on the moving propeller's commanded thrust. It never asks for reverse
//! thrust: a propeller reversing passes through a dead time (≈ 0.1 s) longer than the swing.

use crate::scalar::{c, Real};
use crate::validation::{at_most, finite, non_negative, positive, ParameterError};
use crate::vehicle::{field, VehicleParams};

/// The measured hinge angles and rates of the four arms (`β_i`, `β̇_i`; 0 unfolded, π/2
/// folded), from hinge encoders or an estimator.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HingeState<T> {
    /// `β_i`, rad.
    pub angle: [T; 4],
    /// `β̇_i`, rad/s (negative while unfolding).
    pub rate: [T; 4],
}

/// The approach law's settings.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ApproachSettings<T> {
    /// `v_ℓ`: unfolding speed at which the arm lands on its stop, rad/s (default 1).
    pub landing_speed: T,
    /// `η`: share of the zero-thrust braking the reference speed relies on, in (0, 1]
    /// (default 0.7: 30 % left for the motor lag and the unmodelled recoil).
    pub braking_share: T,
    /// Share of the vertical thrust the limited propellers do not give that the staying
    /// arms' propellers make up, in [0, 1] (default 0.5). Braking an arm needs its thrust
    /// below what balances the staying propellers' yaw torque (see the module docs), so the
    /// vehicle either sinks (share 0) or yaws (share 1) while the arms land; measured in the
    /// tunnel: share 0.3 → 46 cm / 32°, 0.5 → 33 cm / 47°, 0.75 → 15 cm / 82° (largest
    /// position / yaw error).
    pub collective_share: T,
}

impl<T: Real> Default for ApproachSettings<T> {
    fn default() -> Self {
        ApproachSettings {
            landing_speed: c(1.0),
            braking_share: c(0.7),
            collective_share: c(0.5),
        }
    }
}

impl<T: Real> ApproachSettings<T> {
    /// Checks every setting: finite and positive, `η ≤ 1`.
    pub fn validate(&self) -> Result<(), ParameterError> {
        positive("transitions.approach.landing_speed", self.landing_speed)?;
        positive("transitions.approach.braking_share", self.braking_share)?;
        at_most(
            "transitions.approach.braking_share",
            self.braking_share,
            1.0,
        )?;
        non_negative(
            "transitions.approach.collective_share",
            self.collective_share,
        )?;
        at_most(
            "transitions.approach.collective_share",
            self.collective_share,
            1.0,
        )
    }
}

/// One arm's swing about its hinge (the four arms are identical).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ArmSwing<T> {
    /// `I_H`: inertia about the hinge axis, kg m².
    pub hinge_inertia: T,
    /// `L`: lever of the thrust about the hinge, m.
    pub thrust_lever: T,
    /// `a`: outward offset of the centre of mass from the hinge, unfolded, m.
    pub com_outward: T,
    /// `b`: height of the centre of mass above the hinge, unfolded, m.
    pub com_up: T,
    /// `m_A`, kg.
    pub arm_mass: T,
}

/// The approach law's limit on one unfolding arm ([`ArmSwing::unfold_thrust_limit`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct UnfoldLimit<T> {
    /// The upper limit on the arm's thrust, N (≥ 0).
    pub thrust: T,
    /// `cos β`: the share of the arm's thrust along `z_B`.
    pub tilt: T,
}

impl<T: Real> ArmSwing<T> {
    /// The swing of `params`' arms. An error if the thrust does not unfold the arm (`L ≤ 0`)
    /// or a parameter is not finite.
    pub fn new(params: &VehicleParams<T>) -> Result<Self, ParameterError> {
        let d_ha = &params.hinge_from_arm_com;
        let d_pa = &params.propeller_from_arm_com;
        let hinge_inertia =
            params.arm_inertia[(1, 1)] + params.arm_mass * (d_ha.x * d_ha.x + d_ha.z * d_ha.z);
        positive(field::ARM_INERTIA, hinge_inertia)?;
        let thrust_lever = d_pa.x - d_ha.x;
        positive(field::PROPELLER_FROM_ARM_COM, thrust_lever)?;
        finite(field::HINGE_FROM_ARM_COM, d_ha.z)?;
        finite(field::ARM_MASS, params.arm_mass)?;
        Ok(ArmSwing {
            hinge_inertia,
            thrust_lever,
            com_outward: -d_ha.x,
            com_up: -d_ha.z,
            arm_mass: params.arm_mass,
        })
    }

    /// `h(β) = b cos β − a sin β`: height of the centre of mass above the hinge, m.
    pub fn com_height(&self, beta: T) -> T {
        let (s, co) = beta.sine_cosine();
        self.com_up * co - self.com_outward * s
    }

    /// `r_x(β) = a cos β + b sin β`: outward lever of the centre of mass, m.
    pub fn com_lever(&self, beta: T) -> T {
        let (s, co) = beta.sine_cosine();
        self.com_lever_at(s, co)
    }

    /// `r_x` from `sin β` and `cos β`.
    fn com_lever_at(&self, sine: T, cosine: T) -> T {
        self.com_outward * cosine + self.com_up * sine
    }

    /// `v_ref(β)`: the approach speed at hinge angle `β` under specific force `a`, rad/s.
    pub fn approach_speed(&self, beta: T, specific_force: T, settings: &ApproachSettings<T>) -> T {
        // `h(0) = b`.
        let lost = (self.com_up - self.com_height(beta)).larger(T::zero());
        let v2 = settings.landing_speed * settings.landing_speed
            + c::<T>(2.0) * settings.braking_share * self.arm_mass * specific_force * lost
                / self.hinge_inertia;
        v2.larger(T::zero()).square_root()
    }

    /// The approach law's upper limit on an unfolding arm's thrust, N (≥ 0), for hinge angle
    /// `beta` (rad), hinge rate `beta_rate` (rad/s), specific force `a` (m/s²) and the
    /// motors' time constant `τ_m` (s). The thrust commanded now acts about `τ_m` later, so
    /// the reference speed is taken where the arm will be then, `β + β̇ τ_m`, and the speed
    /// gain is `k = 1/(2 τ_m)`: the speed loop through the first-order motor,
    /// `τ_m s² + s + k = 0`, is then damped at `ζ = 1/√2`. With the limit, `cos β` (one
    /// sine and cosine of `β` serve both). `None` when an input is not finite or `τ_m ≤ 0`.
    pub fn unfold_thrust_limit(
        &self,
        beta: T,
        beta_rate: T,
        specific_force: T,
        motor_time_constant: T,
        settings: &ApproachSettings<T>,
    ) -> Option<UnfoldLimit<T>> {
        let tau = motor_time_constant;
        if !crate::scalar::all_finite([beta, beta_rate, specific_force, tau]) || tau <= T::zero() {
            return None;
        }
        let speed = -beta_rate;
        let ahead = (beta + beta_rate * tau).larger(T::zero());
        let wanted = self.approach_speed(ahead, specific_force, settings);
        let gain = (c::<T>(2.0) * tau).recip();
        let (s, co) = beta.sine_cosine();
        let torque = self.hinge_inertia * gain * (wanted - speed)
            + self.arm_mass * specific_force * self.com_lever_at(s, co);
        Some(UnfoldLimit {
            thrust: (torque / self.thrust_lever).larger(T::zero()),
            tilt: co,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::vehicle::VehicleParams;

    fn swing() -> ArmSwing<f64> {
        ArmSwing::new(&VehicleParams::<f64>::experimental()).unwrap()
    }

    #[test]
    fn the_experimental_arm_swings_about_its_hinge_with_the_noted_levers() {
        let s = swing();
        // J_yy + m (0.0756² + 0.0143²) = 6.8e-5 + 0.067 · 0.00591985.
        assert!((s.hinge_inertia - (6.8e-5 + 0.067 * 0.005_919_85)).abs() < 1e-12);
        assert!((s.thrust_lever - 0.09).abs() < 1e-12);
        // Unfolded the centre of mass is 1.43 cm above the hinge, folded 7.56 cm below.
        assert!((s.com_height(0.0) - 0.0143).abs() < 1e-12);
        assert!((s.com_height(core::f64::consts::FRAC_PI_2) + 0.0756).abs() < 1e-12);
        assert!((s.com_lever(core::f64::consts::FRAC_PI_2) - 0.0143).abs() < 1e-12);
    }

    #[test]
    fn the_lever_is_minus_the_slope_of_the_height() {
        let s = swing();
        for k in 0..=10 {
            let b = k as f64 * 0.157;
            let e = 1e-6;
            let slope = (s.com_height(b + e) - s.com_height(b - e)) / (2.0 * e);
            assert!((s.com_lever(b) + slope).abs() < 1e-9);
        }
    }

    #[test]
    fn on_the_reference_speed_the_thrust_balances_the_weight_torque() {
        let s = swing();
        let set = ApproachSettings::default();
        let g = 9.81;
        let tau = 0.02;
        for k in 0..=10 {
            let b = k as f64 * 0.157;
            // The speed that equals the reference read τ ahead: v = v_ref(β − v τ).
            let mut v = 0.0;
            for _ in 0..200 {
                v = s.approach_speed((b - v * tau).max(0.0), g, &set);
            }
            let f = s.unfold_thrust_limit(b, -v, g, tau, &set).unwrap().thrust;
            assert!(
                (f * 0.09 - 0.067 * g * s.com_lever(b)).abs() < 1e-9,
                "{b}: {f}"
            );
        }
        // A speed error of 1 rad/s asks I_H / (2 τ) N m more.
        let v = s.approach_speed(0.0, g, &set);
        let slow = s
            .unfold_thrust_limit(0.0, -(v - 1.0), g, tau, &set)
            .unwrap()
            .thrust;
        let on = s.unfold_thrust_limit(0.0, -v, g, tau, &set).unwrap().thrust;
        assert!(((slow - on) * 0.09 - s.hinge_inertia / (2.0 * tau)).abs() < 1e-12);
        // At the stop the reference is the landing speed.
        assert!((s.approach_speed(0.0, g, &set) - 1.0).abs() < 1e-12);
    }

    #[test]
    fn a_too_fast_arm_gets_no_thrust_and_a_slow_one_more() {
        let s = swing();
        let set = ApproachSettings::default();
        let b = 0.5;
        let v = s.approach_speed(b, 9.81, &set);
        let stopped = s.unfold_thrust_limit(b, -(v + 5.0), 9.81, 0.02, &set);
        assert_eq!(stopped.map(|l| l.thrust), Some(0.0));
        // The tilt is the arm's `cos β`.
        assert!((stopped.unwrap().tilt - b.cos()).abs() < 1e-15);
        let on = s
            .unfold_thrust_limit(b, -v, 9.81, 0.02, &set)
            .unwrap()
            .thrust;
        assert!(
            s.unfold_thrust_limit(b, -(v - 1.0), 9.81, 0.02, &set)
                .unwrap()
                .thrust
                > on
        );
        assert_eq!(s.unfold_thrust_limit(f64::NAN, 0.0, 9.81, 0.02, &set), None);
        assert_eq!(
            s.unfold_thrust_limit(0.1, f64::INFINITY, 9.81, 0.02, &set),
            None
        );
    }

    #[test]
    fn a_thrust_that_folds_the_arm_is_refused() {
        let mut p = VehicleParams::<f64>::experimental();
        p.propeller_from_arm_com.x = -0.2;
        assert_eq!(
            ArmSwing::new(&p).unwrap_err().field,
            field::PROPELLER_FROM_ARM_COM
        );
    }
}
