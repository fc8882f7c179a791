//! Configuration states as types, with only the paper's transitions (`sec:transitions`).
//!
//! A sustained state [`Sustained<T, C>`] owns its configuration's allocator and attitude
//! gains, both typed by the configuration marker `C`, so one configuration's allocator or
//! gains cannot be used in another. Transitions take the state by value:
//!
//! ```text
//! Unfolded ──fold_two_arms::<P>──▶ TwoArms P ──unfold_two_arms──▶ Unfolded       (immediate)
//! Unfolded ──begin_fold_four──▶ FoldingFourArms ──complete / timeout──▶ FourArms
//!                                      └──abort──▶ Unfolded
//! FourArms ──begin_unfold_four──▶ UnfoldingFourArms ──complete / timeout──▶ Unfolded
//!                                      └──abort──▶ FourArms
//! ```
//!
//! The two-arms change is, as in the paper, an immediate switch of controller; the yaw
//! target is re-based so that the yaw error right after the switch is small (the reversing
//! propellers yaw the vehicle, `sec:tunnel`). The four-arms changes are transition states with
//! no allocator at all — the mixers are invalid while the arms move — whose only command is a
//! constant thrust on every propeller (−1 N to fold, +1 N to unfold, `sec:vertGap`). They end
//! on an explicit [`complete`](FoldingFourArms::complete) (the caller saw the arms settle: the
//! library cannot see them) or when [`advance`](FoldingFourArms::advance) passes the timeout
//! of [`TransitionSettings`], and can be aborted back to where they started. [`FlightState`]
//! is the runtime wrapper for loops that keep "the current state" in one variable.
//!
//! Illegal moves do not compile: see `proofs/` (trybuild cases run by `cargo test`).

// Transitions return the unchanged state on refusal, by value: there is no heap to box it in.
#![allow(clippy::result_large_err)]

use core::marker::PhantomData;

use nalgebra::{UnitQuaternion, Vector3, Vector4};

use crate::allocation::{
    ActiveSetAllocator, Allocation, AllocationError, AllocationProblem, AllocationSettings,
    Allocator, QpSettings,
};
use crate::attitude_gains::AttitudeGains;
use crate::configuration::Configuration;
use crate::control::{
    attitude_control, position_control, PositionGains, PositionSetpoint, PropellerModel,
    VehicleState,
};
use crate::model::VehicleModel;
use crate::scalar::{c, Real};

mod sealed {
    pub trait Sealed {}
}

/// A sustained configuration (marker types only; sealed).
pub trait SustainedConfiguration: sealed::Sealed + Copy + core::fmt::Debug {
    /// The configuration this marker stands for.
    const CONFIGURATION: Configuration;
}

/// A configuration that can hover and track a position (thrust along `z_B` exists).
pub trait Hovering: SustainedConfiguration {}

/// One of the two-arms-folded configurations.
pub trait TwoArmsPair: Hovering {}

macro_rules! marker {
    ($(#[$doc:meta])* $name:ident, $cfg:expr) => {
        $(#[$doc])*
        #[derive(Clone, Copy, Debug, PartialEq, Eq)]
        pub struct $name;
        impl sealed::Sealed for $name {}
        impl SustainedConfiguration for $name {
            const CONFIGURATION: Configuration = $cfg;
        }
    };
}

marker!(
    /// All arms unfolded.
    Unfolded,
    Configuration::Unfolded
);
marker!(
    /// Arms 2 and 4 folded.
    TwoArms24,
    Configuration::TwoArmsFolded24
);
marker!(
    /// Arms 1 and 3 folded.
    TwoArms13,
    Configuration::TwoArmsFolded13
);
marker!(
    /// Arms 2 and 4 folded, holding the payload.
    TwoArms24Payload,
    Configuration::TwoArmsFolded24Payload
);
marker!(
    /// All four arms folded (attitude control only).
    FourArms,
    Configuration::FourArmsFolded
);

impl Hovering for Unfolded {}
impl Hovering for TwoArms24 {}
impl Hovering for TwoArms13 {}
impl Hovering for TwoArms24Payload {}
impl TwoArmsPair for TwoArms24 {}
impl TwoArmsPair for TwoArms13 {}
impl TwoArmsPair for TwoArms24Payload {}

/// Settings of the four-arms transitions (timeouts: see [`TransitionSettings::for_vehicle`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TransitionSettings<T> {
    /// Constant thrust on every propeller while folding all four arms, N (default −1, the
    /// paper's `sec:vertGap` command).
    pub fold_four_thrust: T,
    /// Constant thrust on every propeller while unfolding them, N (default +1).
    pub unfold_four_thrust: T,
    /// Folding completes by itself after this long, s (default 0.76: twice the 0.38 s the
    /// paper's arms took, `sec:vertGap` t₁ → t₂).
    pub fold_four_timeout: T,
    /// Unfolding completes by itself after this long, s (default 0.5: twice the 0.25 s of
    /// t₃ → t₄).
    pub unfold_four_timeout: T,
}

impl<T: Real> TransitionSettings<T> {
    /// The default thrusts with timeouts of twice the vehicle's measured arm-motion times.
    pub fn for_vehicle(times: &crate::vehicle::TransitionTimes<T>) -> Self {
        TransitionSettings {
            fold_four_timeout: times.fold_four_arms * c(2.0),
            unfold_four_timeout: times.unfold_four_arms * c(2.0),
            ..Self::default()
        }
    }
}

impl<T: Real> Default for TransitionSettings<T> {
    fn default() -> Self {
        TransitionSettings {
            fold_four_thrust: c(-1.0),
            unfold_four_thrust: c(1.0),
            fold_four_timeout: c(0.76),
            unfold_four_timeout: c(0.5),
        }
    }
}

/// Everything the states need, built and checked once: the model, an allocator and gains for
/// every configuration, the position-controller gains, the propeller model.
#[derive(Clone, Copy, Debug)]
pub struct FlightContext<T: Real> {
    /// The vehicle model.
    pub model: VehicleModel<T>,
    allocators: [Option<ActiveSetAllocator<T>>; 5],
    gains: [AttitudeGains<T>; 5],
    /// Position controller gains and limits.
    pub position: PositionGains<T>,
    /// Thrust-to-speed model.
    pub propeller: PropellerModel<T>,
    /// Four-arms transition settings.
    pub transitions: TransitionSettings<T>,
}

impl<T: Real> FlightContext<T> {
    /// A context for `model` with the given attitude gains (in [`Configuration::ALL`] order),
    /// allocation settings and the recommended QP settings per configuration.
    pub fn new(
        model: VehicleModel<T>,
        gains: [AttitudeGains<T>; 5],
        allocation: &AllocationSettings<T>,
    ) -> Result<Self, AllocationError> {
        let mut allocators = [None; 5];
        for cfg in Configuration::ALL {
            if model.configuration(cfg).is_some() {
                let problem = AllocationProblem::new(&model, cfg, allocation)?;
                allocators[cfg.index()] = Some(ActiveSetAllocator::new(
                    problem,
                    QpSettings::recommended(cfg),
                )?);
            }
        }
        Ok(FlightContext {
            model,
            allocators,
            gains,
            position: PositionGains::default(),
            propeller: PropellerModel::default(),
            transitions: TransitionSettings::for_vehicle(&model.params.transition_times),
        })
    }

    /// The experimental vehicle with its generated gains and default settings.
    pub fn experimental() -> Self {
        let gains = Configuration::ALL.map(AttitudeGains::experimental);
        match Self::new(
            VehicleModel::experimental(),
            gains,
            &AllocationSettings::default(),
        ) {
            Ok(c) => c,
            Err(_) => unreachable!("default settings are valid"),
        }
    }

    fn allocator<C: SustainedConfiguration>(&self) -> Option<ConfigAllocator<T, C>> {
        self.allocators[C::CONFIGURATION.index()].map(|inner| ConfigAllocator {
            inner,
            _c: PhantomData,
        })
    }

    fn gains<C: SustainedConfiguration>(&self) -> ConfigGains<T, C> {
        ConfigGains {
            gains: self.gains[C::CONFIGURATION.index()],
            _c: PhantomData,
        }
    }

    fn weight(&self, configuration: Configuration) -> T {
        self.model
            .configuration(configuration)
            .map_or(T::zero(), |m| {
                m.geometry.total_mass * self.model.params.gravity
            })
    }
}

/// An allocator that belongs to configuration `C`.
#[derive(Clone, Copy, Debug)]
pub struct ConfigAllocator<T, C> {
    inner: ActiveSetAllocator<T>,
    _c: PhantomData<C>,
}

impl<T: Real, C: SustainedConfiguration> ConfigAllocator<T, C> {
    /// The QP allocator of `C` for `model`.
    pub fn new(
        model: &VehicleModel<T>,
        allocation: &AllocationSettings<T>,
        qp: QpSettings<T>,
    ) -> Result<Self, AllocationError> {
        let problem = AllocationProblem::new(model, C::CONFIGURATION, allocation)?;
        Ok(ConfigAllocator {
            inner: ActiveSetAllocator::new(problem, qp)?,
            _c: PhantomData,
        })
    }
}

/// Attitude gains that belong to configuration `C`.
#[derive(Clone, Copy, Debug)]
pub struct ConfigGains<T, C> {
    gains: AttitudeGains<T>,
    _c: PhantomData<C>,
}

impl<T: Real, C: SustainedConfiguration> ConfigGains<T, C> {
    /// The experimental vehicle's gains of `C`.
    pub fn experimental() -> Self {
        ConfigGains {
            gains: AttitudeGains::experimental(C::CONFIGURATION),
            _c: PhantomData,
        }
    }

    /// Gains of `C` from rows (e.g. `hinged-quad gains --json` of another vehicle).
    pub fn from_rows(rows: &[[f64; 6]; 3]) -> Self {
        ConfigGains {
            gains: AttitudeGains::from_rows(rows),
            _c: PhantomData,
        }
    }
}

/// What one control step produces.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ControlOutput<T: Real> {
    /// The allocation (thrusts, achieved wrench, status); `None` during a transition.
    pub allocation: Option<Allocation<T>>,
    /// Propeller thrusts commanded, N.
    pub thrusts: Vector4<T>,
    /// Propeller speed commands, rad/s (negative: reverse).
    pub speeds: Vector4<T>,
    /// The desired attitude used (identity during a transition).
    pub desired_attitude: UnitQuaternion<T>,
}

/// A sustained configuration `C`: owns `C`'s allocator and gains. Deliberately neither
/// `Copy` nor `Clone`: a transition consumes it, and the old state cannot be used again.
#[derive(Debug)]
pub struct Sustained<T: Real, C> {
    ctx: FlightContext<T>,
    allocator: ConfigAllocator<T, C>,
    gains: ConfigGains<T, C>,
    /// Added to every yaw setpoint (re-based at the two-arms switch), rad.
    yaw_offset: T,
}

impl<T: Real, C: SustainedConfiguration> Sustained<T, C> {
    /// The state from its own allocator and gains (typed: they must belong to `C`).
    pub fn new(
        ctx: FlightContext<T>,
        allocator: ConfigAllocator<T, C>,
        gains: ConfigGains<T, C>,
    ) -> Self {
        Sustained {
            ctx,
            allocator,
            gains,
            yaw_offset: T::zero(),
        }
    }

    fn enter(ctx: FlightContext<T>, yaw_offset: T) -> Option<Self> {
        Some(Sustained {
            allocator: ctx.allocator::<C>()?,
            gains: ctx.gains::<C>(),
            ctx,
            yaw_offset,
        })
    }

    /// The configuration.
    pub fn configuration(&self) -> Configuration {
        C::CONFIGURATION
    }

    /// The yaw offset added to setpoints, rad.
    pub fn yaw_offset(&self) -> T {
        self.yaw_offset
    }

    /// Thrusts for a requested `(f_Σ, τ)` with this configuration's allocator.
    pub fn allocate(&mut self, request: &Vector4<T>) -> Allocation<T> {
        self.allocator.inner.allocate(request)
    }

    /// Attitude control toward `desired` (with `first`: `f_Σ`, or the collective `Σ u` with
    /// four arms folded), then allocation and speeds.
    pub fn control_attitude(
        &mut self,
        state: &VehicleState<T>,
        desired: &UnitQuaternion<T>,
        first: T,
    ) -> ControlOutput<T> {
        let tau = attitude_control(&self.gains.gains, state, desired, &Vector3::zeros());
        let allocation = self.allocate(&Vector4::new(first, tau.x, tau.y, tau.z));
        ControlOutput {
            thrusts: allocation.thrusts,
            speeds: self.ctx.propeller.speeds(&allocation.thrusts),
            allocation: Some(allocation),
            desired_attitude: *desired,
        }
    }
}

impl<T: Real, C: Hovering> Sustained<T, C> {
    /// One step of the full cascade of `fig:control`: position → attitude → allocation →
    /// speeds. The setpoint's yaw is shifted by the state's yaw offset.
    pub fn control(
        &mut self,
        state: &VehicleState<T>,
        setpoint: &PositionSetpoint<T>,
    ) -> ControlOutput<T> {
        let mut sp = *setpoint;
        sp.yaw += self.yaw_offset;
        let mass = self.ctx.weight(C::CONFIGURATION) / self.ctx.model.params.gravity;
        let cmd = position_control(
            &self.ctx.position,
            state,
            &sp,
            mass,
            self.ctx.model.params.gravity,
        );
        self.control_attitude(state, &cmd.attitude, cmd.total_thrust)
    }
}

/// Re-bases the yaw target at a two-arms switch: the offset makes the setpoint's yaw equal
/// the current yaw, so the yaw error right after the switch is zero (wrapped to (−π, π]).
fn rebased<T: Real>(current_yaw: T, setpoint_yaw: T) -> T {
    crate::control::wrap_angle(current_yaw - setpoint_yaw)
}

impl<T: Real> Sustained<T, Unfolded> {
    /// The initial state of a flight: unfolded, with the context's allocator and gains.
    pub fn start(ctx: FlightContext<T>) -> Self {
        match Self::enter(ctx, T::zero()) {
            Some(s) => s,
            None => unreachable!("every vehicle has the unfolded configuration"),
        }
    }

    /// Immediate switch to two arms folded (pair `P`), the yaw target re-based on the current
    /// yaw. `Err(self)` only if the vehicle lacks `P` (the payload configuration of a vehicle
    /// without payload).
    pub fn fold_two_arms<P: TwoArmsPair>(
        self,
        current_yaw: T,
        setpoint_yaw: T,
    ) -> Result<Sustained<T, P>, Self> {
        let offset = rebased(current_yaw, setpoint_yaw);
        Sustained::<T, P>::enter(self.ctx, offset).ok_or(self)
    }

    /// Starts folding all four arms (constant reverse thrust on every propeller).
    pub fn begin_fold_four(self) -> FoldingFourArms<T> {
        FoldingFourArms {
            origin: self,
            elapsed: T::zero(),
        }
    }
}

impl<T: Real, P: TwoArmsPair> Sustained<T, P> {
    /// Immediate switch back to unfolded, the yaw target re-based on the current yaw.
    pub fn unfold_two_arms(self, current_yaw: T, setpoint_yaw: T) -> Sustained<T, Unfolded> {
        let offset = rebased(current_yaw, setpoint_yaw);
        match Sustained::<T, Unfolded>::enter(self.ctx, offset) {
            Some(s) => s,
            None => unreachable!("every vehicle has the unfolded configuration"),
        }
    }
}

impl<T: Real> Sustained<T, FourArms> {
    /// Starts unfolding all four arms (constant forward thrust on every propeller).
    pub fn begin_unfold_four(self) -> UnfoldingFourArms<T> {
        UnfoldingFourArms {
            origin: self,
            elapsed: T::zero(),
        }
    }
}

/// Progress of a transition after [`FoldingFourArms::advance`].
#[derive(Debug)]
pub enum Progress<Running, Done> {
    /// Still moving.
    Running(Running),
    /// The timeout fired: the transition completed.
    Done(Done),
}

macro_rules! four_arms_transition {
    ($(#[$doc:meta])* $name:ident, $from:ty, $to:ty, $thrust:ident, $timeout:ident) => {
        $(#[$doc])*
        #[derive(Debug)]
        pub struct $name<T: Real> {
            origin: Sustained<T, $from>,
            elapsed: T,
        }

        impl<T: Real> $name<T> {
            /// The transition's only command: the same constant thrust on every propeller
            /// (there is no allocator while the arms move).
            pub fn command(&self) -> ControlOutput<T> {
                let thrusts = Vector4::repeat(self.origin.ctx.transitions.$thrust);
                ControlOutput {
                    allocation: None,
                    thrusts,
                    speeds: self.origin.ctx.propeller.speeds(&thrusts),
                    desired_attitude: UnitQuaternion::identity(),
                }
            }

            /// Time since the transition began, s.
            pub fn elapsed(&self) -> T {
                self.elapsed
            }

            /// Advances the clock by `dt` (s); completes when the timeout passes. A
            /// non-finite or negative `dt` does not advance it.
            pub fn advance(mut self, dt: T) -> Progress<Self, Sustained<T, $to>> {
                if dt > T::zero() && crate::scalar::to_f64(dt).is_finite() {
                    self.elapsed += dt;
                }
                if self.elapsed >= self.origin.ctx.transitions.$timeout {
                    Progress::Done(self.complete())
                } else {
                    Progress::Running(self)
                }
            }

            /// The caller saw the arms settle: the target configuration takes over.
            pub fn complete(self) -> Sustained<T, $to> {
                match Sustained::<T, $to>::enter(self.origin.ctx, T::zero()) {
                    Some(s) => s,
                    None => unreachable!("four arms folded and unfolded always exist"),
                }
            }

            /// Back to where the transition started.
            pub fn abort(self) -> Sustained<T, $from> {
                self.origin
            }
        }
    };
}

four_arms_transition!(
    /// Folding all four arms: constant reverse thrust until the arms settle or the timeout.
    FoldingFourArms,
    Unfolded,
    FourArms,
    fold_four_thrust,
    fold_four_timeout
);
four_arms_transition!(
    /// Unfolding all four arms: constant forward thrust until the arms settle or the timeout.
    UnfoldingFourArms,
    FourArms,
    Unfolded,
    unfold_four_thrust,
    unfold_four_timeout
);

/// The runtime wrapper: "the current state" in one variable, offering only the legal
/// transitions; an illegal one returns the unchanged state with an error.
#[derive(Debug)]
pub enum FlightState<T: Real> {
    /// All arms unfolded.
    Unfolded(Sustained<T, Unfolded>),
    /// Arms 2 and 4 folded.
    TwoArms24(Sustained<T, TwoArms24>),
    /// Arms 1 and 3 folded.
    TwoArms13(Sustained<T, TwoArms13>),
    /// Arms 2 and 4 folded with the payload.
    TwoArms24Payload(Sustained<T, TwoArms24Payload>),
    /// All four arms folded.
    FourArms(Sustained<T, FourArms>),
    /// Folding all four arms.
    FoldingFourArms(FoldingFourArms<T>),
    /// Unfolding all four arms.
    UnfoldingFourArms(UnfoldingFourArms<T>),
}

/// A transition the current state does not have (or the vehicle lacks its target).
#[derive(Debug)]
pub struct IllegalTransition<T: Real> {
    /// The state, unchanged.
    pub state: FlightState<T>,
    /// The transition that was asked for.
    pub requested: &'static str,
}

impl<T: Real> FlightState<T> {
    /// Starts a flight unfolded.
    pub fn start(ctx: FlightContext<T>) -> Self {
        FlightState::Unfolded(Sustained::start(ctx))
    }

    /// The configuration in force (`None` during a four-arms transition).
    pub fn configuration(&self) -> Option<Configuration> {
        match self {
            FlightState::Unfolded(s) => Some(s.configuration()),
            FlightState::TwoArms24(s) => Some(s.configuration()),
            FlightState::TwoArms13(s) => Some(s.configuration()),
            FlightState::TwoArms24Payload(s) => Some(s.configuration()),
            FlightState::FourArms(s) => Some(s.configuration()),
            FlightState::FoldingFourArms(_) | FlightState::UnfoldingFourArms(_) => None,
        }
    }

    /// Name of the state.
    pub fn name(&self) -> &'static str {
        match self {
            FlightState::FoldingFourArms(_) => "folding_four_arms",
            FlightState::UnfoldingFourArms(_) => "unfolding_four_arms",
            s => s.configuration().map_or("?", |c| c.name()),
        }
    }

    fn illegal(self, requested: &'static str) -> Result<Self, IllegalTransition<T>> {
        Err(IllegalTransition {
            state: self,
            requested,
        })
    }

    /// Unfolded → two arms folded (`configuration` one of the two-arms ones).
    pub fn fold_two_arms(
        self,
        configuration: Configuration,
        current_yaw: T,
        setpoint_yaw: T,
    ) -> Result<Self, IllegalTransition<T>> {
        let FlightState::Unfolded(s) = self else {
            return self.illegal("fold_two_arms");
        };
        let back = |s| IllegalTransition {
            state: FlightState::Unfolded(s),
            requested: "fold_two_arms",
        };
        match configuration {
            Configuration::TwoArmsFolded24 => s
                .fold_two_arms::<TwoArms24>(current_yaw, setpoint_yaw)
                .map(FlightState::TwoArms24)
                .map_err(back),
            Configuration::TwoArmsFolded13 => s
                .fold_two_arms::<TwoArms13>(current_yaw, setpoint_yaw)
                .map(FlightState::TwoArms13)
                .map_err(back),
            Configuration::TwoArmsFolded24Payload => s
                .fold_two_arms::<TwoArms24Payload>(current_yaw, setpoint_yaw)
                .map(FlightState::TwoArms24Payload)
                .map_err(back),
            _ => Err(back(s)),
        }
    }

    /// Two arms folded → unfolded.
    pub fn unfold_two_arms(
        self,
        current_yaw: T,
        setpoint_yaw: T,
    ) -> Result<Self, IllegalTransition<T>> {
        match self {
            FlightState::TwoArms24(s) => Ok(FlightState::Unfolded(
                s.unfold_two_arms(current_yaw, setpoint_yaw),
            )),
            FlightState::TwoArms13(s) => Ok(FlightState::Unfolded(
                s.unfold_two_arms(current_yaw, setpoint_yaw),
            )),
            FlightState::TwoArms24Payload(s) => Ok(FlightState::Unfolded(
                s.unfold_two_arms(current_yaw, setpoint_yaw),
            )),
            other => other.illegal("unfold_two_arms"),
        }
    }

    /// Unfolded → folding all four arms.
    pub fn begin_fold_four(self) -> Result<Self, IllegalTransition<T>> {
        match self {
            FlightState::Unfolded(s) => Ok(FlightState::FoldingFourArms(s.begin_fold_four())),
            other => other.illegal("begin_fold_four"),
        }
    }

    /// Four arms folded → unfolding.
    pub fn begin_unfold_four(self) -> Result<Self, IllegalTransition<T>> {
        match self {
            FlightState::FourArms(s) => Ok(FlightState::UnfoldingFourArms(s.begin_unfold_four())),
            other => other.illegal("begin_unfold_four"),
        }
    }

    /// Completes a four-arms transition (the arms settled).
    pub fn complete(self) -> Result<Self, IllegalTransition<T>> {
        match self {
            FlightState::FoldingFourArms(t) => Ok(FlightState::FourArms(t.complete())),
            FlightState::UnfoldingFourArms(t) => Ok(FlightState::Unfolded(t.complete())),
            other => other.illegal("complete"),
        }
    }

    /// Aborts a four-arms transition back to where it started.
    pub fn abort(self) -> Result<Self, IllegalTransition<T>> {
        match self {
            FlightState::FoldingFourArms(t) => Ok(FlightState::Unfolded(t.abort())),
            FlightState::UnfoldingFourArms(t) => Ok(FlightState::FourArms(t.abort())),
            other => other.illegal("abort"),
        }
    }

    /// Advances a transition's clock (no effect on sustained states).
    pub fn advance(self, dt: T) -> Self {
        match self {
            FlightState::FoldingFourArms(t) => match t.advance(dt) {
                Progress::Running(t) => FlightState::FoldingFourArms(t),
                Progress::Done(s) => FlightState::FourArms(s),
            },
            FlightState::UnfoldingFourArms(t) => match t.advance(dt) {
                Progress::Running(t) => FlightState::UnfoldingFourArms(t),
                Progress::Done(s) => FlightState::Unfolded(s),
            },
            other => other,
        }
    }

    /// One control step: the cascade in hovering configurations, attitude toward a level
    /// attitude at the setpoint's yaw with four arms folded, the constant command during a
    /// four-arms transition.
    pub fn control(
        &mut self,
        state: &VehicleState<T>,
        setpoint: &PositionSetpoint<T>,
    ) -> ControlOutput<T> {
        match self {
            FlightState::Unfolded(s) => s.control(state, setpoint),
            FlightState::TwoArms24(s) => s.control(state, setpoint),
            FlightState::TwoArms13(s) => s.control(state, setpoint),
            FlightState::TwoArms24Payload(s) => s.control(state, setpoint),
            FlightState::FourArms(s) => {
                let level = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), setpoint.yaw);
                let collective = s.ctx.transitions.fold_four_thrust * c(4.0);
                s.control_attitude(state, &level, collective)
            }
            FlightState::FoldingFourArms(t) => t.command(),
            FlightState::UnfoldingFourArms(t) => t.command(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn hover() -> (VehicleState<f64>, PositionSetpoint<f64>) {
        let s = VehicleState {
            position_e: Vector3::zeros(),
            velocity_e: Vector3::zeros(),
            attitude: UnitQuaternion::identity(),
            angular_velocity_b: Vector3::zeros(),
        };
        let sp = PositionSetpoint {
            position_e: Vector3::zeros(),
            velocity_e: Vector3::zeros(),
            acceleration_e: Vector3::zeros(),
            yaw: 0.0,
        };
        (s, sp)
    }

    #[test]
    fn unfolded_hover_commands_a_quarter_of_the_weight_per_propeller() {
        let mut s = Sustained::start(FlightContext::<f64>::experimental());
        let (state, sp) = hover();
        let out = s.control(&state, &sp);
        for i in 0..4 {
            assert!(
                (out.thrusts[i] - 0.624 * 9.81 / 4.0).abs() < 1e-6,
                "{}",
                out.thrusts
            );
            assert!(out.speeds[i] > 0.0);
        }
    }

    #[test]
    fn the_paper_sequence_of_states_runs_and_transitions_command_constant_thrust() {
        let s = Sustained::start(FlightContext::<f64>::experimental());
        let two = s.fold_two_arms::<TwoArms24>(0.3, 0.0).unwrap();
        assert!((two.yaw_offset() - 0.3).abs() < 1e-12);
        let s = two.unfold_two_arms(0.0, 0.0);
        let folding = s.begin_fold_four();
        assert_eq!(folding.command().thrusts, Vector4::repeat(-1.0));
        assert!(folding.command().allocation.is_none());
        let folding = match folding.advance(0.1) {
            Progress::Running(t) => t,
            Progress::Done(_) => panic!("not yet"),
        };
        let four = match folding.advance(1.0) {
            Progress::Done(s) => s,
            Progress::Running(_) => panic!("timeout passed"),
        };
        assert_eq!(four.configuration(), Configuration::FourArmsFolded);
        let unfolding = four.begin_unfold_four();
        assert_eq!(unfolding.command().thrusts, Vector4::repeat(1.0));
        let back = unfolding.abort();
        assert_eq!(back.configuration(), Configuration::FourArmsFolded);
    }

    #[test]
    fn the_runtime_wrapper_refuses_illegal_transitions_and_keeps_the_state() {
        let st = FlightState::start(FlightContext::<f64>::experimental());
        let st = st
            .fold_two_arms(Configuration::TwoArmsFolded13, 0.0, 0.0)
            .unwrap();
        let err = st.begin_fold_four().unwrap_err();
        assert_eq!(err.requested, "begin_fold_four");
        assert_eq!(
            err.state.configuration(),
            Some(Configuration::TwoArmsFolded13)
        );
        let st = err
            .state
            .unfold_two_arms(0.0, 0.0)
            .unwrap()
            .begin_fold_four()
            .unwrap();
        assert_eq!(st.configuration(), None);
        assert!(
            st.complete().unwrap().complete().is_err(),
            "a transition completes once"
        );
    }
}
