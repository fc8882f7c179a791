//! Configuration states as types, with only the paper's transitions (`sec:transitions`),
//! generic over the allocator.
//!
//! A [`FlightContext`] owns everything the controller needs, built and checked once: the
//! vehicle model, one allocator per configuration (any [`Allocator`]: the flight code's
//! [`ActiveSetAllocator`], the run-time choice [`AnyAllocator`](crate::allocation::AnyAllocator),
//! a boxed one on the host), the attitude gains and the settings. The states *borrow* it:
//! each is a small token (a reference, the yaw offset, a clock) whose type says which
//! configuration flies, so only that configuration's allocator and gains can be reached, and
//! a transition moves the token, never the allocators.
//!
//! ```text
//! FlightContext::start ─▶ Unfolded ──fold_two_arms::<P>──▶ FoldingTwoArms<P> ──complete──▶ P
//!                            ▲  ▲  │                                          (P = 24 or 13)
//!                            │  │  └──begin_fold_four──▶ FoldingFourArms ──complete──▶ FourArms
//!                            │  └──complete── UnfoldingFourArms ◀──begin_unfold_four──┘
//!                            └──complete── UnfoldingTwoArms<P> ◀──unfold_two_arms── P, 24+payload
//!          Unfolded ──land──▶ Landed ──grasp──▶ Grasping ──advance (2 s)──▶ TwoArms24Payload
//!                             Landed ──take_off──▶ Unfolded
//! ```
//!
//! - **Two-arms changes** fly the target configuration's cascade from the first instant, as
//!   the paper's immediate switch does, with the yaw target re-based on the current yaw (the
//!   reversing propellers yaw the vehicle, `sec:tunnel`); while the arms move, only the arms
//!   meant to stay keep their folding bounds (the moving arms' rows are released). With the
//!   hinges measured, a two-arms unfold limits the unfolding propellers by the approach law
//!   ([`Changing::control_with_hinges`], [`crate::arm_swing`]) so that the arms land on their
//!   stop slowly instead of kicking the staying arms off theirs.
//! - **Four-arms changes** own no allocator — the mixers are invalid while all arms move —
//!   and command a constant thrust on every propeller (−1 N to fold, +1 N to unfold,
//!   `sec:vertGap`); they have neither `allocate` nor `control`.
//! - Every change ends on [`complete`](Changing::complete) or
//!   [`complete_rebased`](Changing::complete_rebased) (the caller saw the arms settle:
//!   the library cannot see them) or when [`advance`](Changing::advance) passes its timeout
//!   ([`TransitionSettings`]). None can be reversed midway.
//! - **Grasping** (`sec:experiments`): the paper lands, turns the motors off, grasps the box
//!   with −2 N on arms 2 and 4 for 1 s and unfolds arms 1 and 3 with +1 N for 1 s, then takes
//!   off with two arms folded; it drops the box in flight by unfolding. So the payload
//!   configuration is entered only from [`Landed`], never by folding in the air.
//!
//! The only public ways into a state are [`FlightContext::start`] (unfolded, the initial
//! state) and [`FlightContext::resume`], the documented recovery entry for a controller that
//! restarts in flight: it classifies measured hinge angles and refuses anything that is not a
//! sustained configuration. [`FlightState`] is the run-time wrapper for loops that keep the
//! current state in one variable (opaque: its variants are not public); an illegal transition
//! returns it unchanged inside [`IllegalTransition`].
//!
//! Illegal moves do not compile: see `proofs/` (trybuild cases run by `cargo test`).

// Transitions return the unchanged state on refusal; the states are small tokens.
#![allow(clippy::result_large_err)]

use core::marker::PhantomData;
use core::mem::MaybeUninit;
use core::ptr::addr_of_mut;

use nalgebra::{UnitQuaternion, Vector4};

use crate::allocation::{
    ActiveSetAllocator, Allocation, AllocationError, AllocationProblem, AllocationSettings,
    Allocator, ArmSet, FoldingOffsets, QpSettings, Status,
};
use crate::arm_swing::{ApproachSettings, HingeState};
use crate::attitude_gains::AttitudeGains;
use crate::configuration::{Configuration, FoldPattern};
use crate::control::{
    attitude_control, position_control, wrap_angle, yaw_feedforward, InputLimits, PositionGains,
    PositionSetpoint, PropellerModel, VehicleState,
};
use crate::model::VehicleModel;
use crate::scalar::{c, to_f64, Real};
use crate::validation::{finite, positive, ParameterError};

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

/// A two-arms-folded configuration (with or without the payload): it unfolds back to
/// [`Unfolded`].
pub trait TwoArmsPair: Hovering {}

/// A two-arms-folded configuration that the unfolded vehicle can fold into in the air (the
/// payload configuration is entered by grasping on the ground).
pub trait FoldablePair: TwoArmsPair {}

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
impl FoldablePair for TwoArms24 {}
impl FoldablePair for TwoArms13 {}

/// Settings of the transitions: the four-arms thrusts, the grasping procedure and the
/// timeouts after which a change completes by itself (see [`TransitionSettings::for_vehicle`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TransitionSettings<T> {
    /// Constant thrust on every propeller while folding all four arms, N (default −1, the
    /// paper's `sec:vertGap` command).
    pub fold_four_thrust: T,
    /// Constant thrust on every propeller while unfolding them, N (default +1).
    pub unfold_four_thrust: T,
    /// Folding all four arms completes by itself after this long, s (default 0.76: twice the
    /// 0.38 s the paper's arms took, `sec:vertGap` t₁ → t₂).
    pub fold_four_timeout: T,
    /// Unfolding all four completes by itself after this long, s (default 0.5: twice the
    /// 0.25 s of t₃ → t₄).
    pub unfold_four_timeout: T,
    /// Folding two arms completes by itself after this long, s (default 0.5: twice the
    /// paper's 0.25 s, `sec:tunnel`).
    pub fold_two_timeout: T,
    /// Unfolding two arms completes by itself after this long, s (default 1.0: twice 0.5 s).
    pub unfold_two_timeout: T,
    /// Grasping: thrust on the grasping arms (2 and 4) while they close on the box, N
    /// (default −2, `sec:experiments`).
    pub grasp_thrust: T,
    /// Grasping: how long, s (default 1).
    pub grasp_duration: T,
    /// Grasping: thrust on arms 1 and 3 to unfold them fully before take-off, N (default 1).
    pub grasp_unfold_thrust: T,
    /// Grasping: how long, s (default 1).
    pub grasp_unfold_duration: T,
    /// The approach law that brings unfolding arms onto their stop slowly, when the hinge
    /// angles are measured ([`Changing::control_with_hinges`]).
    pub approach: ApproachSettings<T>,
}

impl<T: Real> TransitionSettings<T> {
    /// The default thrusts with timeouts of twice the vehicle's measured arm-motion times.
    pub fn for_vehicle(times: &crate::vehicle::TransitionTimes<T>) -> Self {
        TransitionSettings {
            fold_four_timeout: times.fold_four_arms * c(2.0),
            unfold_four_timeout: times.unfold_four_arms * c(2.0),
            fold_two_timeout: times.fold_two_arms * c(2.0),
            unfold_two_timeout: times.unfold_two_arms * c(2.0),
            ..Self::default()
        }
    }

    /// Checks every setting: finite thrusts of the right sign, positive durations.
    pub fn validate(&self) -> Result<(), ParameterError> {
        let negative = |field, x: T| {
            finite(field, x)?;
            if x < T::zero() {
                Ok(())
            } else {
                Err(ParameterError::new(
                    field,
                    x,
                    crate::validation::Problem::NotNegative,
                ))
            }
        };
        negative("transitions.fold_four_thrust", self.fold_four_thrust)?;
        positive("transitions.unfold_four_thrust", self.unfold_four_thrust)?;
        negative("transitions.grasp_thrust", self.grasp_thrust)?;
        positive("transitions.grasp_unfold_thrust", self.grasp_unfold_thrust)?;
        positive("transitions.fold_four_timeout", self.fold_four_timeout)?;
        positive("transitions.unfold_four_timeout", self.unfold_four_timeout)?;
        positive("transitions.fold_two_timeout", self.fold_two_timeout)?;
        positive("transitions.unfold_two_timeout", self.unfold_two_timeout)?;
        positive("transitions.grasp_duration", self.grasp_duration)?;
        positive(
            "transitions.grasp_unfold_duration",
            self.grasp_unfold_duration,
        )?;
        self.approach.validate()
    }
}

impl<T: Real> Default for TransitionSettings<T> {
    fn default() -> Self {
        TransitionSettings {
            fold_four_thrust: c(-1.0),
            unfold_four_thrust: c(1.0),
            fold_four_timeout: c(0.76),
            unfold_four_timeout: c(0.5),
            fold_two_timeout: c(0.5),
            unfold_two_timeout: c(1.0),
            grasp_thrust: c(-2.0),
            grasp_duration: c(1.0),
            grasp_unfold_thrust: c(1.0),
            grasp_unfold_duration: c(1.0),
            approach: ApproachSettings::default(),
        }
    }
}

/// Settings of the controller (everything but the model, the allocators and the gains).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ControllerSettings<T> {
    /// Position controller gains and limits.
    pub position: PositionGains<T>,
    /// Thrust-to-speed model.
    pub propeller: PropellerModel<T>,
    /// Transition thrusts and timeouts.
    pub transitions: TransitionSettings<T>,
    /// [`FlightContext::resume`] accepts a hinge angle within this of a stop, rad
    /// (default 5°).
    pub resume_tolerance: T,
    /// Period `h` of the control loop (the command is held this long), s (default 1 ms).
    pub control_period: T,
    /// Time constant `τ` of the propellers' first-order thrust response, s (default
    /// 0.02 s, the simulator's).
    pub motor_time_constant: T,
    /// The plausible range of the control step's inputs and of the transitions' yaw
    /// arguments ([`InputLimits`]; beyond it: a fault, or a refused transition).
    pub limits: InputLimits<T>,
}

impl<T: Real> ControllerSettings<T> {
    /// The defaults with the vehicle's transition timeouts.
    pub fn for_vehicle(model: &VehicleModel<T>) -> Self {
        ControllerSettings {
            position: PositionGains::default(),
            propeller: PropellerModel::default(),
            transitions: TransitionSettings::for_vehicle(&model.params.transition_times),
            resume_tolerance: c(5f64.to_radians()),
            control_period: c(1e-3),
            motor_time_constant: c(0.02),
            limits: InputLimits::default(),
        }
    }

    /// `T = h / (1 − e^{−h/τ})`: how far ahead the folding offsets are predicted
    /// ([`crate::folding_bounds::FoldingBounds::predicted_offsets`]), s. `h` for instant
    /// motors, `≈ τ + h/2` for slow ones.
    pub fn bound_lead_time(&self) -> T {
        let h = self.control_period;
        let step = T::one() - (-(h / self.motor_time_constant)).exp();
        if step > T::zero() {
            h / step
        } else {
            h
        }
    }

    /// Checks every setting, naming the first bad one.
    pub fn validate(&self) -> Result<(), ParameterError> {
        let p = &self.position;
        for k in 0..3 {
            positive("position.kp", p.kp[k])?;
            positive("position.kd", p.kd[k])?;
        }
        crate::validation::in_range(
            "position.max_tilt",
            p.max_tilt,
            0.0,
            core::f64::consts::FRAC_PI_2,
        )?;
        positive(
            "position.min_vertical_acceleration",
            p.min_vertical_acceleration,
        )?;
        positive(
            "propeller.forward_coefficient",
            self.propeller.forward_coefficient,
        )?;
        positive(
            "propeller.reverse_coefficient",
            self.propeller.reverse_coefficient,
        )?;
        self.transitions.validate()?;
        positive("control_period", self.control_period)?;
        positive("motor_time_constant", self.motor_time_constant)?;
        self.limits.validate()?;
        crate::validation::in_range(
            "resume_tolerance",
            self.resume_tolerance,
            0.0,
            core::f64::consts::FRAC_PI_4,
        )
    }
}

/// Why a flight context could not be built.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ContextError {
    /// A controller setting is out of range.
    Setting(ParameterError),
    /// An allocator could not be built (or belongs to another configuration or vehicle).
    Allocation(AllocationError),
    /// An attitude gain is not finite.
    Gains(Configuration),
}

impl core::fmt::Display for ContextError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            ContextError::Setting(e) => write!(f, "controller setting {e}"),
            ContextError::Allocation(e) => write!(f, "allocator: {e}"),
            ContextError::Gains(c) => write!(f, "attitude gains of {c} are not finite"),
        }
    }
}

impl core::error::Error for ContextError {
    fn source(&self) -> Option<&(dyn core::error::Error + 'static)> {
        match self {
            ContextError::Setting(e) => Some(e),
            ContextError::Allocation(e) => Some(e),
            ContextError::Gains(_) => None,
        }
    }
}

impl From<AllocationError> for ContextError {
    fn from(e: AllocationError) -> Self {
        ContextError::Allocation(e)
    }
}

impl From<ParameterError> for ContextError {
    fn from(e: ParameterError) -> Self {
        ContextError::Setting(e)
    }
}

/// Everything the states need, built and checked once and owned once: the model, one
/// allocator per configuration the vehicle has, the attitude gains, the settings. The states
/// borrow it ([`FlightContext::start`], [`FlightContext::resume`]).
#[derive(Clone, Debug)]
pub struct FlightContext<T: Real, A> {
    model: VehicleModel<T>,
    allocators: Allocators<A>,
    gains: [AttitudeGains<T>; 5],
    settings: ControllerSettings<T>,
}

/// One allocator per configuration: the four every vehicle has, and the payload one if the
/// vehicle has a payload.
#[derive(Clone, Debug)]
struct Allocators<A> {
    unfolded: A,
    two_24: A,
    two_13: A,
    four: A,
    payload: Option<A>,
}

impl<A> Allocators<A> {
    /// The allocator of `configuration`. A state of the payload configuration exists only
    /// when the payload allocator does; were it missing, the 2-4 pair's would answer.
    fn get(&self, configuration: Configuration) -> &A {
        match configuration {
            Configuration::Unfolded => &self.unfolded,
            Configuration::TwoArmsFolded24 => &self.two_24,
            Configuration::TwoArmsFolded13 => &self.two_13,
            Configuration::FourArmsFolded => &self.four,
            Configuration::TwoArmsFolded24Payload => self.payload.as_ref().unwrap_or(&self.two_24),
        }
    }

    fn get_mut(&mut self, configuration: Configuration) -> &mut A {
        match configuration {
            Configuration::Unfolded => &mut self.unfolded,
            Configuration::TwoArmsFolded24 => &mut self.two_24,
            Configuration::TwoArmsFolded13 => &mut self.two_13,
            Configuration::FourArmsFolded => &mut self.four,
            Configuration::TwoArmsFolded24Payload => match self.payload.as_mut() {
                Some(a) => a,
                None => &mut self.two_24,
            },
        }
    }
}

/// The allocator of `cfg` built by `allocator`, checked: `None` if the vehicle lacks the
/// configuration; an error if its gains are not finite or the allocator answers for another
/// configuration or mixer.
fn checked_allocator<T: Real, A: Allocator<T>>(
    cfg: Configuration,
    model: &VehicleModel<T>,
    gains: &[AttitudeGains<T>; 5],
    allocator: &mut impl FnMut(Configuration, &VehicleModel<T>) -> Result<A, AllocationError>,
) -> Result<Option<A>, ContextError> {
    let Some(m) = model.configuration(cfg) else {
        return Ok(None);
    };
    finite_gains(cfg, gains)?;
    let a = allocator(cfg, model)?;
    answers_for(&a, cfg, m)?;
    Ok(Some(a))
}

/// [`checked_allocator`] of a configuration the vehicle must have, built straight into
/// `dst` (no copy of the allocator through the stack). `Ok` means `dst` is initialised; on an
/// error it may hold the rejected allocator.
fn checked_allocator_into<T: Real, A: Allocator<T>>(
    dst: &mut MaybeUninit<A>,
    cfg: Configuration,
    model: &VehicleModel<T>,
    gains: &[AttitudeGains<T>; 5],
    allocator: &mut impl FnMut(Configuration, &VehicleModel<T>) -> Result<A, AllocationError>,
) -> Result<(), ContextError> {
    let Some(m) = model.configuration(cfg) else {
        return Err(ContextError::Allocation(
            AllocationError::MissingConfiguration(cfg),
        ));
    };
    finite_gains(cfg, gains)?;
    answers_for(dst.write(allocator(cfg, model)?), cfg, m)
}

/// An error unless every gain of `cfg` is finite.
fn finite_gains<T: Real>(
    cfg: Configuration,
    gains: &[AttitudeGains<T>; 5],
) -> Result<(), ContextError> {
    if gains[cfg.index()].k.iter().all(|x| x.is_finite()) {
        Ok(())
    } else {
        Err(ContextError::Gains(cfg))
    }
}

/// An error unless `a` answers for configuration `cfg` with its mixer `m`.
fn answers_for<T: Real, A: Allocator<T>>(
    a: &A,
    cfg: Configuration,
    m: &crate::model::ConfigurationModel<T>,
) -> Result<(), ContextError> {
    let p = a.problem();
    if p.configuration == cfg && p.mixer == m.mixer.matrix {
        Ok(())
    } else {
        Err(ContextError::Allocation(
            AllocationError::WrongConfiguration {
                expected: cfg,
                found: p.configuration,
            },
        ))
    }
}

/// The flight code's context: the `no_std` active-set QP in every configuration.
pub type QpFlightContext<T> = FlightContext<T, ActiveSetAllocator<T>>;

impl<T: Real, A: Allocator<T>> FlightContext<T, A> {
    /// A context for `model` with the gains of every configuration (in
    /// [`Configuration::ALL`] order), the settings, and an allocator for every configuration
    /// the vehicle has, built by `allocator(configuration, model)`. Each allocator must answer
    /// for its own configuration of this model (its mixer is compared).
    pub fn new(
        model: VehicleModel<T>,
        gains: [AttitudeGains<T>; 5],
        settings: ControllerSettings<T>,
        mut allocator: impl FnMut(Configuration, &VehicleModel<T>) -> Result<A, AllocationError>,
    ) -> Result<Self, ContextError> {
        settings.validate()?;
        let mut required = |cfg: Configuration| {
            checked_allocator(cfg, &model, &gains, &mut allocator)?.ok_or(ContextError::Allocation(
                AllocationError::MissingConfiguration(cfg),
            ))
        };
        let unfolded = required(Configuration::Unfolded)?;
        let two_24 = required(Configuration::TwoArmsFolded24)?;
        let two_13 = required(Configuration::TwoArmsFolded13)?;
        let four = required(Configuration::FourArmsFolded)?;
        let payload = checked_allocator(
            Configuration::TwoArmsFolded24Payload,
            &model,
            &gains,
            &mut allocator,
        )?;
        Ok(FlightContext {
            allocators: Allocators {
                unfolded,
                two_24,
                two_13,
                four,
                payload,
            },
            model,
            gains,
            settings,
        })
    }

    /// [`new`](FlightContext::new) built in place, in `slot` (a static, or caller storage):
    /// every part is written straight into it, so the stack never holds the whole context
    /// (≈ 15 KB in `f32`) — only one allocator at a time while it is built. On success the
    /// slot is initialised and returned; on an error it is left uninitialised (the parts
    /// already written are not dropped: an allocator that owns heap memory leaks it).
    pub fn new_in<'s>(
        slot: &'s mut MaybeUninit<Self>,
        model: &VehicleModel<T>,
        gains: &[AttitudeGains<T>; 5],
        settings: &ControllerSettings<T>,
        mut allocator: impl FnMut(Configuration, &VehicleModel<T>) -> Result<A, AllocationError>,
    ) -> Result<&'s mut Self, ContextError> {
        settings.validate()?;
        let p = slot.as_mut_ptr();
        // SAFETY (every write below): `p` points to the slot's storage, valid and aligned
        // for `Self`; `addr_of_mut!` takes a field's address without creating a reference to
        // uninitialised memory; each field is written exactly once.
        unsafe {
            addr_of_mut!((*p).model).write(*model);
            addr_of_mut!((*p).gains).write(*gains);
            addr_of_mut!((*p).settings).write(*settings);
        }
        for cfg in [
            Configuration::Unfolded,
            Configuration::TwoArmsFolded24,
            Configuration::TwoArmsFolded13,
            Configuration::FourArmsFolded,
        ] {
            // SAFETY: as above; `MaybeUninit<A>` has `A`'s layout.
            let field = unsafe {
                &mut *match cfg {
                    Configuration::Unfolded => addr_of_mut!((*p).allocators.unfolded),
                    Configuration::TwoArmsFolded24 => addr_of_mut!((*p).allocators.two_24),
                    Configuration::TwoArmsFolded13 => addr_of_mut!((*p).allocators.two_13),
                    _ => addr_of_mut!((*p).allocators.four),
                }
                .cast::<MaybeUninit<A>>()
            };
            checked_allocator_into(field, cfg, model, gains, &mut allocator)?;
        }
        let payload = checked_allocator(
            Configuration::TwoArmsFolded24Payload,
            model,
            gains,
            &mut allocator,
        )?;
        // SAFETY: as above; with this last field every field of `Self` is initialised.
        unsafe {
            addr_of_mut!((*p).allocators.payload).write(payload);
            Ok(slot.assume_init_mut())
        }
    }

    /// The vehicle model.
    pub fn model(&self) -> &VehicleModel<T> {
        &self.model
    }

    /// The settings.
    pub fn settings(&self) -> &ControllerSettings<T> {
        &self.settings
    }

    /// The attitude gains of a configuration.
    pub fn gains(&self, configuration: Configuration) -> &AttitudeGains<T> {
        &self.gains[configuration.index()]
    }

    /// The allocator of a configuration (read only: allocating goes through the states);
    /// `None` for the payload configuration of a vehicle without payload.
    pub fn allocator(&self, configuration: Configuration) -> Option<&A> {
        self.has(configuration)
            .then(|| self.allocators.get(configuration))
    }

    /// Whether the vehicle has this configuration (the payload one needs a payload).
    pub fn has(&self, configuration: Configuration) -> bool {
        configuration != Configuration::TwoArmsFolded24Payload || self.allocators.payload.is_some()
    }

    /// The initial state of a flight: unfolded.
    pub fn start(&mut self) -> Sustained<'_, T, A, Unfolded> {
        Sustained::enter(self, T::zero())
    }

    /// The recovery entry, for a controller that restarts in flight: the sustained
    /// configuration whose stops the measured hinge angles (rad, 0 unfolded, π/2 folded) lie
    /// on, each within [`ControllerSettings::resume_tolerance`]; `holds_payload` selects the
    /// payload configuration for arms 2 and 4 folded. Anything else is refused: an arm
    /// between its stops, a fold pattern that is not a configuration, a payload without arms
    /// 2 and 4 folded, a configuration the vehicle lacks.
    pub fn resume(
        &mut self,
        hinge_angles: [T; 4],
        holds_payload: bool,
    ) -> Result<FlightState<'_, T, A>, ResumeError> {
        let tol = self.settings.resume_tolerance;
        let half_pi: T = c(core::f64::consts::FRAC_PI_2);
        let mut folded = [false; 4];
        for (i, a) in hinge_angles.iter().enumerate() {
            if (*a - half_pi).abs() <= tol {
                folded[i] = true;
            } else if !(a.abs() <= tol) {
                return Err(ResumeError::ArmBetweenStops {
                    arm: i,
                    angle: to_f64(*a),
                });
            }
        }
        let pattern = FoldPattern(folded);
        let configuration = match (pattern, holds_payload) {
            (FoldPattern::UNFOLDED, false) => Configuration::Unfolded,
            (FoldPattern::ALL_FOLDED, false) => Configuration::FourArmsFolded,
            (FoldPattern([false, true, false, true]), false) => Configuration::TwoArmsFolded24,
            (FoldPattern([true, false, true, false]), false) => Configuration::TwoArmsFolded13,
            (FoldPattern([false, true, false, true]), true) => {
                Configuration::TwoArmsFolded24Payload
            }
            _ => {
                return Err(ResumeError::NotAConfiguration {
                    folded,
                    holds_payload,
                })
            }
        };
        if !self.has(configuration) {
            return Err(ResumeError::MissingConfiguration(configuration));
        }
        Ok(FlightState(match configuration {
            Configuration::Unfolded => Inner::Unfolded(Sustained::enter(self, T::zero())),
            Configuration::TwoArmsFolded24 => Inner::TwoArms24(Sustained::enter(self, T::zero())),
            Configuration::TwoArmsFolded13 => Inner::TwoArms13(Sustained::enter(self, T::zero())),
            Configuration::TwoArmsFolded24Payload => {
                Inner::TwoArms24Payload(Sustained::enter(self, T::zero()))
            }
            Configuration::FourArmsFolded => Inner::FourArms(Sustained::enter(self, T::zero())),
        }))
    }

    /// The yaw offset that re-bases the yaw target at a two-arms switch
    /// ([`rebased`]), after checking both yaws (rad): finite and within
    /// [`InputLimits::yaw`] (so the offset is finite), else the argument named.
    #[inline(never)]
    fn rebase(&self, current_yaw: T, setpoint_yaw: T) -> Result<T, ParameterError> {
        let limits = &self.settings.limits;
        for (field, yaw) in [("current_yaw", current_yaw), ("setpoint_yaw", setpoint_yaw)] {
            if !limits.admits_yaw(yaw) {
                finite(field, yaw)?;
                return Err(ParameterError::new(
                    field,
                    yaw,
                    crate::validation::Problem::TooLarge {
                        limit: to_f64(limits.yaw),
                    },
                ));
            }
        }
        Ok(rebased(current_yaw, setpoint_yaw))
    }

    /// The fault of a control step's inputs, if any: not finite, or beyond
    /// [`ControllerSettings::limits`].
    #[inline(never)]
    fn check_inputs(
        &self,
        state: &VehicleState<T>,
        setpoint: &PositionSetpoint<T>,
    ) -> Option<ControlFault> {
        let limits = &self.settings.limits;
        if !state.is_finite() {
            Some(ControlFault::NonFiniteState)
        } else if !setpoint.is_finite() {
            Some(ControlFault::NonFiniteSetpoint)
        } else if let Some(field) = limits.implausible_state(state) {
            Some(ControlFault::ImplausibleState { field })
        } else {
            limits
                .implausible_setpoint(setpoint)
                .map(|field| ControlFault::ImplausibleSetpoint { field })
        }
    }

    fn mass(&self, configuration: Configuration) -> T {
        self.model
            .configuration(configuration)
            .map_or(self.model.params.total_mass(false), |m| {
                m.geometry.total_mass
            })
    }

    /// The approach law during a two-arms unfold with the hinges measured
    /// ([`Changing::control_with_hinges`]): each unfolding propeller's thrust limited
    /// ([`crate::arm_swing::ArmSwing::unfold_thrust_limit`]; an arm whose measurement is not
    /// finite keeps its thrust), and the staying arms' propellers making up
    /// [`ApproachSettings::collective_share`] of the vertical thrust the limited ones no
    /// longer give, in equal parts, within `f_max`. `collective` is the commanded `f_Σ`: the
    /// specific force the hinges feel is `f_Σ / m_Σ`. An arm whose measurement is not
    /// plausible ([`InputLimits::admits_hinge`]) keeps its thrust, like one not finite.
    fn limit_unfolding(
        &self,
        thrusts: &mut Vector4<T>,
        collective: T,
        staying: ArmSet,
        hinges: &HingeState<T>,
    ) {
        let swing = &self.model.arm_swing;
        let specific_force = collective / self.mass(Configuration::Unfolded);
        let settings = &self.settings.transitions.approach;
        let tau = self.settings.motor_time_constant;
        // A moving arm's thrust tilts with it: `f cos β` along `z_B`.
        let mut missing = T::zero();
        for i in 0..4 {
            if staying.contains(i) {
                continue;
            }
            let (beta, rate) = (hinges.angle[i], hinges.rate[i]);
            if !self.settings.limits.admits_hinge(beta, rate) {
                continue;
            }
            if let Some(limit) =
                swing.unfold_thrust_limit(beta, rate, specific_force, tau, settings)
            {
                let allocated = thrusts[i];
                thrusts[i] = allocated.smaller(limit.thrust);
                missing += allocated - thrusts[i] * limit.tilt;
            }
        }
        if !staying.is_empty() && missing > T::zero() {
            let share = missing * settings.collective_share / c(staying.len() as f64);
            let most = self.model.params.propeller.thrust_max;
            for i in staying.iter() {
                thrusts[i] = (thrusts[i] + share).smaller(most);
            }
        }
    }

    /// Thrusts for `request` with `configuration`'s allocator under the arms `held`, the
    /// folding rows offset by the model's `c(ω)` at the measured body rate, predicted over
    /// the next control period ([`Self::folding_offsets`]; zero for the paper's bound).
    fn allocate(
        &mut self,
        configuration: Configuration,
        request: &Vector4<T>,
        held: ArmSet,
        state: &VehicleState<T>,
    ) -> Allocation<T> {
        let offsets = FoldingOffsets {
            offsets: self.folding_offsets(configuration, state),
            held,
        };
        self.allocators
            .get_mut(configuration)
            .allocate_with(request, &offsets)
    }

    /// The offsets of a configuration's folding rows at `state`: `c(ω) + T max(ċ, 0)`
    /// ([`crate::folding_bounds::FoldingBounds::predicted_offsets`] with the estimated
    /// angular acceleration and [`ControllerSettings::bound_lead_time`]); zero for the
    /// paper's bound.
    pub fn folding_offsets(
        &self,
        configuration: Configuration,
        state: &VehicleState<T>,
    ) -> Vector4<T> {
        let lead = self.settings.bound_lead_time();
        self.model
            .configuration(configuration)
            .map_or(Vector4::zeros(), |m| {
                m.folding_bounds.predicted_offsets(
                    &state.angular_velocity_b,
                    &state.angular_acceleration_b,
                    lead,
                )
            })
    }

    /// The safe command of a configuration: its allocator's zero-torque thrusts (hover
    /// thrust where the vehicle can hover).
    fn safe_thrusts(&self, configuration: Configuration) -> Vector4<T> {
        self.allocators.get(configuration).problem().safe_thrusts
    }

    /// One step of the cascade of `fig:control` in `configuration` with the arms `arms`.
    fn cascade(
        &mut self,
        configuration: Configuration,
        arms: StepArms<'_, T>,
        yaw_offset: T,
        state: &VehicleState<T>,
        setpoint: &PositionSetpoint<T>,
    ) -> ControlOutput<T> {
        if let Some(fault) = self.check_inputs(state, setpoint) {
            return self.fault(configuration, fault);
        }
        let mut sp = *setpoint;
        sp.yaw += yaw_offset;
        let g = self.model.params.gravity;
        let cmd = position_control(
            &self.settings.position,
            state,
            &sp,
            self.mass(configuration),
            g,
        );
        self.attitude_step(
            configuration,
            arms,
            state,
            &cmd.attitude,
            cmd.total_thrust,
            &sp,
        )
    }

    /// Attitude control toward `desired` with the setpoint's yaw feed-forward, then
    /// allocation (`first`: `f_Σ`, or the collective `Σ u` with four arms folded), the
    /// approach law's limit while arms unfold with their hinges measured
    /// ([`FlightContext::limit_unfolding`]) and speeds. Attitude control never goes off
    /// unreported: a request the allocator cannot use (not finite: it answers with its
    /// safe, zero-torque thrusts) or thrusts that are not finite give
    /// [`ControlFault::NonFiniteCommand`] (no input within the limits reaches it; tested).
    fn attitude_step(
        &mut self,
        configuration: Configuration,
        arms: StepArms<'_, T>,
        state: &VehicleState<T>,
        desired: &UnitQuaternion<T>,
        first: T,
        setpoint: &PositionSetpoint<T>,
    ) -> ControlOutput<T> {
        let inertia = self
            .model
            .configuration(configuration)
            .map_or(nalgebra::Matrix3::zeros(), |m| m.vehicle_inertia);
        let (rate, tau_ff) = yaw_feedforward(setpoint, &state.attitude, &inertia);
        let tau =
            attitude_control(&self.gains[configuration.index()], state, desired, &rate) + tau_ff;
        let request = Vector4::new(first, tau.x, tau.y, tau.z);
        let allocation = self.allocate(configuration, &request, arms.held, state);
        if allocation.status == Status::NonFiniteRequest {
            return self.fault(configuration, ControlFault::NonFiniteCommand);
        }
        let mut thrusts = allocation.thrusts;
        if let Some(hinges) = arms.unfolding {
            self.limit_unfolding(&mut thrusts, first, arms.held, hinges);
        }
        if !crate::scalar::all_finite(thrusts.iter().copied()) {
            return self.fault(configuration, ControlFault::NonFiniteCommand);
        }
        ControlOutput {
            request,
            thrusts,
            speeds: self.settings.propeller.speeds(&thrusts),
            allocation: Some(allocation),
            desired_attitude: *desired,
            fault: None,
        }
    }

    /// The defined safe command after a fault: the configuration's zero-torque thrusts
    /// (out of line: the cold path of every control step).
    #[cold]
    #[inline(never)]
    fn fault(&self, configuration: Configuration, fault: ControlFault) -> ControlOutput<T> {
        let thrusts = self.safe_thrusts(configuration);
        ControlOutput {
            request: Vector4::zeros(),
            thrusts,
            speeds: self.settings.propeller.speeds(&thrusts),
            allocation: None,
            desired_attitude: UnitQuaternion::identity(),
            fault: Some(fault),
        }
    }

    /// A constant thrust on every propeller (the four-arms transitions).
    fn constant(&self, thrusts: Vector4<T>) -> ControlOutput<T> {
        ControlOutput {
            request: Vector4::zeros(),
            thrusts,
            speeds: self.settings.propeller.speeds(&thrusts),
            allocation: None,
            desired_attitude: UnitQuaternion::identity(),
            fault: None,
        }
    }
}

impl<T: Real> FlightContext<T, ActiveSetAllocator<T>> {
    /// The flight code's context for `model`: the active-set QP with
    /// [`QpSettings::recommended`] and `allocation` settings in every configuration.
    pub fn with_qp(
        model: VehicleModel<T>,
        gains: [AttitudeGains<T>; 5],
        allocation: &AllocationSettings<T>,
    ) -> Result<Self, ContextError> {
        let settings = ControllerSettings::for_vehicle(&model);
        Self::new(model, gains, settings, |cfg, m| {
            ActiveSetAllocator::new(
                AllocationProblem::new(m, cfg, allocation)?,
                QpSettings::recommended(cfg),
            )
        })
    }

    /// [`with_qp`](FlightContext::with_qp) built in place ([`FlightContext::new_in`]).
    pub fn with_qp_in<'s>(
        slot: &'s mut MaybeUninit<Self>,
        model: &VehicleModel<T>,
        gains: &[AttitudeGains<T>; 5],
        allocation: &AllocationSettings<T>,
    ) -> Result<&'s mut Self, ContextError> {
        let settings = ControllerSettings::for_vehicle(model);
        Self::new_in(slot, model, gains, &settings, |cfg, m| {
            ActiveSetAllocator::new(
                AllocationProblem::new(m, cfg, allocation)?,
                QpSettings::recommended(cfg),
            )
        })
    }

    /// Re-derives one configuration in place after a parameter change (payload mass and
    /// offset, an estimated inertia): the model adopts `params` and re-derives
    /// `configuration` (geometry, `J_Σ`, mixer, folding bounds), whose allocator (the active
    /// set with `allocation` settings) and attitude gains (the on-board Riccati solver,
    /// [`crate::riccati`]) are rebuilt ([`crate::rederivation`]). The controller settings
    /// and the other configurations are kept. On an error nothing changes.
    pub fn rederive(
        &mut self,
        configuration: Configuration,
        params: &crate::vehicle::VehicleParams<T>,
        allocation: &AllocationSettings<T>,
        riccati: &crate::riccati::RiccatiSettings<T>,
    ) -> Result<(), crate::rederivation::RederivationError> {
        let parts =
            crate::rederivation::rederive(&self.model, params, configuration, allocation, riccati)?;
        self.install(configuration, parts)
    }

    /// Installs a configuration re-derived elsewhere ([`crate::rederivation::rederive`], e.g.
    /// in a lower-priority task from a copy of [`Sustained::context`]'s model while the
    /// flight goes on): the model, the configuration's allocator and gains. Refused, with
    /// nothing changed, unless the allocator answers for `configuration` of that model and
    /// the gains are finite.
    pub fn install(
        &mut self,
        configuration: Configuration,
        parts: crate::rederivation::Rederived<T>,
    ) -> Result<(), crate::rederivation::RederivationError> {
        use crate::rederivation::RederivationError;
        let m = parts
            .model
            .configuration(configuration)
            .ok_or(RederivationError::MissingConfiguration(configuration))?;
        let p = parts.allocator.problem();
        if p.configuration != configuration || p.mixer != m.mixer.matrix {
            return Err(RederivationError::Allocation(
                AllocationError::WrongConfiguration {
                    expected: configuration,
                    found: p.configuration,
                },
            ));
        }
        if !parts.gains.k.iter().all(|x| x.is_finite()) {
            return Err(RederivationError::Riccati(
                configuration,
                crate::riccati::RiccatiError::NonFinite("K"),
            ));
        }
        self.model = parts.model;
        self.gains[configuration.index()] = parts.gains;
        match configuration {
            Configuration::TwoArmsFolded24Payload => {
                self.allocators.payload = Some(parts.allocator)
            }
            _ => *self.allocators.get_mut(configuration) = parts.allocator,
        }
        Ok(())
    }

    /// The experimental vehicle with its generated gains and default settings.
    pub fn experimental() -> Self {
        let gains = Configuration::ALL.map(AttitudeGains::experimental);
        match Self::with_qp(
            VehicleModel::experimental(),
            gains,
            &AllocationSettings::default(),
        ) {
            Ok(c) => c,
            Err(_) => unreachable!("the experimental vehicle's context is valid"),
        }
    }
}

/// Why [`FlightContext::resume`] refused the measured state.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ResumeError {
    /// Arm `arm` (0-based) is not within the tolerance of either stop (or its angle is not
    /// finite), rad.
    ArmBetweenStops {
        /// The arm.
        arm: usize,
        /// Its angle, rad.
        angle: f64,
    },
    /// The arms' stops form no sustained configuration (three folded, or 1 and 2 folded...),
    /// or the payload is held without arms 2 and 4 folded.
    NotAConfiguration {
        /// Which arms are folded.
        folded: [bool; 4],
        /// Whether the payload was said to be held.
        holds_payload: bool,
    },
    /// The vehicle lacks the configuration (the payload one of a vehicle without payload).
    MissingConfiguration(Configuration),
}

impl core::fmt::Display for ResumeError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            ResumeError::ArmBetweenStops { arm, angle } => write!(
                f,
                "arm {} is at {angle} rad, on neither stop: no configuration to resume",
                arm + 1
            ),
            ResumeError::NotAConfiguration {
                folded,
                holds_payload,
            } => write!(
                f,
                "folded arms {folded:?} (payload held: {holds_payload}) are no sustained configuration"
            ),
            ResumeError::MissingConfiguration(c) => write!(f, "the vehicle has no configuration {c}"),
        }
    }
}

impl core::error::Error for ResumeError {}

/// Why a control step did not run the cascade (it returned the configuration's safe,
/// zero-torque thrusts instead: no attitude control).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum ControlFault {
    /// The state estimate held NaN or infinity (or a non-unit attitude).
    NonFiniteState,
    /// The setpoint held NaN or infinity (or, for [`Sustained::control_attitude`], the
    /// desired attitude or the first command component did).
    NonFiniteSetpoint,
    /// A finite state estimate beyond its physical limit ([`ControllerSettings::limits`]).
    ImplausibleState {
        /// The field (`"state.angular_velocity_b"`, …).
        field: &'static str,
    },
    /// A finite setpoint beyond its physical limit ([`ControllerSettings::limits`]), or a
    /// desired attitude that is not a unit quaternion.
    ImplausibleSetpoint {
        /// The field (`"setpoint.yaw"`, …, `"desired_attitude"`).
        field: &'static str,
    },
    /// The cascade produced no usable command from usable inputs: the allocator could not
    /// use its request (not finite), or the thrusts were not finite. No input within the
    /// limits reaches it (tested); it guards that attitude control never goes off
    /// unreported.
    NonFiniteCommand,
}

impl core::fmt::Display for ControlFault {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            ControlFault::NonFiniteState => f.write_str("non_finite_state"),
            ControlFault::NonFiniteSetpoint => f.write_str("non_finite_setpoint"),
            ControlFault::ImplausibleState { field } => write!(f, "implausible_state({field})"),
            ControlFault::ImplausibleSetpoint { field } => {
                write!(f, "implausible_setpoint({field})")
            }
            ControlFault::NonFiniteCommand => f.write_str("non_finite_command"),
        }
    }
}

/// The arms in one control step: whose folding bounds hold and, during a two-arms unfold
/// with the hinges measured, the hinge state the approach law limits the unfolding
/// propellers by.
#[derive(Clone, Copy)]
struct StepArms<'h, T> {
    /// The arms whose folding bounds the allocator enforces.
    held: ArmSet,
    /// The measured hinges during a two-arms unfold (`None`: no limit).
    unfolding: Option<&'h HingeState<T>>,
}

impl<T> StepArms<'_, T> {
    /// Every folding bound held, no unfolding arm.
    const ALL_HELD: Self = StepArms {
        held: ArmSet::ALL,
        unfolding: None,
    };
}

/// What one control step produces.
#[derive(Clone, Copy, Debug, PartialEq)]
#[must_use = "a control step's thrusts (and its fault) must be used"]
pub struct ControlOutput<T: Real> {
    /// The requested `(f_Σ, τ)` (N, N m; zero during a four-arms transition or a fault).
    pub request: Vector4<T>,
    /// The allocation (thrusts, achieved wrench, status); `None` during a four-arms
    /// transition, on the ground and after a fault.
    pub allocation: Option<Allocation<T>>,
    /// Propeller thrusts commanded, N.
    pub thrusts: Vector4<T>,
    /// Propeller speed commands, rad/s (negative: reverse).
    pub speeds: Vector4<T>,
    /// The desired attitude used (identity during a transition or a fault).
    pub desired_attitude: UnitQuaternion<T>,
    /// Set when the inputs were not usable (not finite, or beyond their limits) or the
    /// cascade produced no usable command: the thrusts are then the configuration's safe,
    /// zero-torque thrusts — no attitude control — and the caller must handle it. Every
    /// step of a hovering state or a two-arms change that does not control attitude says so
    /// here.
    pub fault: Option<ControlFault>,
}

/// A sustained configuration `C`, borrowing the context. Neither `Copy` nor `Clone`: a
/// transition consumes it, and the old state cannot be used again.
#[derive(Debug)]
pub struct Sustained<'c, T: Real, A, C> {
    ctx: &'c mut FlightContext<T, A>,
    /// Added to every yaw setpoint (re-based at the two-arms switch), rad.
    yaw_offset: T,
    _c: PhantomData<C>,
}

/// Re-bases the yaw target at a two-arms switch: the offset makes the setpoint's yaw equal
/// the current yaw, so the yaw error right after the switch is zero (wrapped to (−π, π]).
fn rebased<T: Real>(current_yaw: T, setpoint_yaw: T) -> T {
    wrap_angle(current_yaw - setpoint_yaw)
}

/// A typed transition refused for its arguments (a yaw that is not finite or beyond
/// [`InputLimits::yaw`]): the state it was asked of, unchanged, and which argument was wrong.
#[derive(Debug)]
pub struct Refused<S> {
    /// The state, unchanged.
    pub state: S,
    /// The argument (`"current_yaw"` or `"setpoint_yaw"`), its value and what is wrong.
    pub error: ParameterError,
}

impl<S> core::fmt::Display for Refused<S> {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        write!(f, "transition refused: {}", self.error)
    }
}

impl<S: core::fmt::Debug> core::error::Error for Refused<S> {
    fn source(&self) -> Option<&(dyn core::error::Error + 'static)> {
        Some(&self.error)
    }
}

impl<'c, T: Real, A: Allocator<T>, C: SustainedConfiguration> Sustained<'c, T, A, C> {
    fn enter(ctx: &'c mut FlightContext<T, A>, yaw_offset: T) -> Self {
        Sustained {
            ctx,
            yaw_offset,
            _c: PhantomData,
        }
    }

    /// The configuration.
    pub fn configuration(&self) -> Configuration {
        C::CONFIGURATION
    }

    /// The yaw offset added to setpoints, rad.
    pub fn yaw_offset(&self) -> T {
        self.yaw_offset
    }

    /// The context (read only).
    pub fn context(&self) -> &FlightContext<T, A> {
        self.ctx
    }

    /// Thrusts for a requested `(f_Σ, τ)` with this configuration's allocator under
    /// `offsets`.
    pub fn allocate(&mut self, request: &Vector4<T>, offsets: &FoldingOffsets<T>) -> Allocation<T> {
        self.ctx
            .allocators
            .get_mut(C::CONFIGURATION)
            .allocate_with(request, offsets)
    }

    /// Attitude control toward `desired` (with `first`: `f_Σ`, or the collective `Σ u` with
    /// four arms folded) and the setpoint's yaw feed-forward, then allocation and speeds.
    /// `desired` must be a unit quaternion (to 1e-3) and `first` finite; like the state and
    /// the setpoint, anything else is a fault with the safe command.
    pub fn control_attitude(
        &mut self,
        state: &VehicleState<T>,
        desired: &UnitQuaternion<T>,
        first: T,
        setpoint: &PositionSetpoint<T>,
    ) -> ControlOutput<T> {
        let norm = crate::scalar::norm(&desired.coords);
        let fault = if !crate::scalar::all_finite([norm, first]) {
            Some(ControlFault::NonFiniteSetpoint)
        } else if !((norm - T::one()).abs() < c(1e-3)) {
            Some(ControlFault::ImplausibleSetpoint {
                field: "desired_attitude",
            })
        } else {
            self.ctx.check_inputs(state, setpoint)
        };
        if let Some(fault) = fault {
            return self.ctx.fault(C::CONFIGURATION, fault);
        }
        self.ctx.attitude_step(
            C::CONFIGURATION,
            StepArms::ALL_HELD,
            state,
            desired,
            first,
            setpoint,
        )
    }
}

impl<'c, T: Real, A: Allocator<T>, C: Hovering> Sustained<'c, T, A, C> {
    /// One step of the full cascade of `fig:control`: position → attitude (with the
    /// setpoint's yaw feed-forward) → allocation → speeds. The setpoint's yaw is shifted by the
    /// state's yaw offset. A non-finite state or setpoint returns the safe command with
    /// [`ControlOutput::fault`] set.
    pub fn control(
        &mut self,
        state: &VehicleState<T>,
        setpoint: &PositionSetpoint<T>,
    ) -> ControlOutput<T> {
        self.ctx.cascade(
            C::CONFIGURATION,
            StepArms::ALL_HELD,
            self.yaw_offset,
            state,
            setpoint,
        )
    }
}

impl<'c, T: Real, A: Allocator<T>> Sustained<'c, T, A, Unfolded> {
    /// Starts folding the pair `P` (arms 2 and 4, or 1 and 3) in the air: `P`'s cascade flies
    /// at once (the paper's immediate switch), the yaw target re-based on the current yaw.
    /// Both yaws (rad) must be finite and within [`InputLimits::yaw`]; otherwise the state
    /// is handed back unchanged in [`Refused`].
    pub fn fold_two_arms<P: FoldablePair>(
        self,
        current_yaw: T,
        setpoint_yaw: T,
    ) -> Result<Changing<'c, T, A, Unfolded, P>, Refused<Self>> {
        match self.ctx.rebase(current_yaw, setpoint_yaw) {
            Ok(offset) => Ok(Changing::begin(self.ctx, offset)),
            Err(error) => Err(Refused { state: self, error }),
        }
    }

    /// Starts folding all four arms (constant reverse thrust on every propeller).
    pub fn begin_fold_four(self) -> Changing<'c, T, A, Unfolded, FourArms> {
        Changing::begin(self.ctx, T::zero())
    }

    /// The vehicle has landed (the caller saw it): motors off.
    pub fn land(self) -> Landed<'c, T, A> {
        Landed { ctx: self.ctx }
    }
}

impl<'c, T: Real, A: Allocator<T>, P: TwoArmsPair> Sustained<'c, T, A, P> {
    /// Starts unfolding the folded pair (dropping the payload, if held): the unfolded
    /// cascade flies at once, the yaw target re-based on the current yaw. Both yaws (rad)
    /// must be finite and within [`InputLimits::yaw`]; otherwise the state is handed back
    /// unchanged in [`Refused`].
    pub fn unfold_two_arms(
        self,
        current_yaw: T,
        setpoint_yaw: T,
    ) -> Result<Changing<'c, T, A, P, Unfolded>, Refused<Self>> {
        match self.ctx.rebase(current_yaw, setpoint_yaw) {
            Ok(offset) => Ok(Changing::begin(self.ctx, offset)),
            Err(error) => Err(Refused { state: self, error }),
        }
    }
}

impl<'c, T: Real, A: Allocator<T>> Sustained<'c, T, A, FourArms> {
    /// Attitude control only — there is no thrust along `z_B`, so no position control (the
    /// setpoint's position is ignored): toward a level attitude at the setpoint's heading,
    /// with the collective of the four-arms fold command (`Σ u = 4 f`).
    pub fn hold_level(
        &mut self,
        state: &VehicleState<T>,
        setpoint: &PositionSetpoint<T>,
    ) -> ControlOutput<T> {
        if let Some(fault) = self.ctx.check_inputs(state, setpoint) {
            return self.ctx.fault(Configuration::FourArmsFolded, fault);
        }
        let half = setpoint.yaw * c(0.5);
        let (s, co) = half.sine_cosine();
        let level =
            UnitQuaternion::new_unchecked(nalgebra::Quaternion::new(co, T::zero(), T::zero(), s));
        let collective = self.ctx.settings.transitions.fold_four_thrust * c(4.0);
        self.ctx.attitude_step(
            Configuration::FourArmsFolded,
            StepArms::ALL_HELD,
            state,
            &level,
            collective,
            setpoint,
        )
    }

    /// Starts unfolding all four arms (constant forward thrust on every propeller).
    pub fn begin_unfold_four(self) -> Changing<'c, T, A, FourArms, Unfolded> {
        Changing::begin(self.ctx, T::zero())
    }
}

/// Progress of a change after [`Changing::advance`] (or of [`Grasping::advance`]).
#[derive(Debug)]
pub enum Progress<Running, Done> {
    /// Still moving.
    Running(Running),
    /// The timeout fired: the change completed.
    Done(Done),
}

/// Which configuration change is under way.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum ChangeKind {
    /// Unfolded → two arms folded.
    FoldTwoArms,
    /// Two arms folded → unfolded.
    UnfoldTwoArms,
    /// Unfolded → four arms folded.
    FoldFourArms,
    /// Four arms folded → unfolded.
    UnfoldFourArms,
}

impl ChangeKind {
    fn of(from: Configuration, to: Configuration) -> Self {
        match (from, to) {
            (Configuration::Unfolded, Configuration::FourArmsFolded) => ChangeKind::FoldFourArms,
            (Configuration::FourArmsFolded, _) => ChangeKind::UnfoldFourArms,
            (Configuration::Unfolded, _) => ChangeKind::FoldTwoArms,
            _ => ChangeKind::UnfoldTwoArms,
        }
    }

    /// `fold_two_arms`, `unfold_two_arms`, `fold_four_arms`, `unfold_four_arms`.
    pub const fn name(self) -> &'static str {
        match self {
            ChangeKind::FoldTwoArms => "fold_two_arms",
            ChangeKind::UnfoldTwoArms => "unfold_two_arms",
            ChangeKind::FoldFourArms => "fold_four_arms",
            ChangeKind::UnfoldFourArms => "unfold_four_arms",
        }
    }
}

/// A configuration change from `From` to `To` under way: the arms move. Two-arms changes fly
/// `To`'s cascade with only the staying arms' folding bounds ([`Changing::control`]);
/// four-arms changes only command a constant thrust ([`Changing::command`]).
#[derive(Debug)]
pub struct Changing<'c, T: Real, A, From, To> {
    ctx: &'c mut FlightContext<T, A>,
    yaw_offset: T,
    elapsed: T,
    _c: PhantomData<(From, To)>,
}

/// Unfolded → the pair `P` folded.
pub type FoldingTwoArms<'c, T, A, P> = Changing<'c, T, A, Unfolded, P>;
/// The pair `P` (with or without payload) → unfolded.
pub type UnfoldingTwoArms<'c, T, A, P> = Changing<'c, T, A, P, Unfolded>;
/// Unfolded → four arms folded.
pub type FoldingFourArms<'c, T, A> = Changing<'c, T, A, Unfolded, FourArms>;
/// Four arms folded → unfolded.
pub type UnfoldingFourArms<'c, T, A> = Changing<'c, T, A, FourArms, Unfolded>;

impl<'c, T: Real, A: Allocator<T>, From: SustainedConfiguration, To: SustainedConfiguration>
    Changing<'c, T, A, From, To>
{
    fn begin(ctx: &'c mut FlightContext<T, A>, yaw_offset: T) -> Self {
        Changing {
            ctx,
            yaw_offset,
            elapsed: T::zero(),
            _c: PhantomData,
        }
    }

    /// Which change this is.
    pub fn kind(&self) -> ChangeKind {
        ChangeKind::of(From::CONFIGURATION, To::CONFIGURATION)
    }

    /// The configuration the change started from.
    pub fn from(&self) -> Configuration {
        From::CONFIGURATION
    }

    /// The configuration the change ends in.
    pub fn to(&self) -> Configuration {
        To::CONFIGURATION
    }

    /// The arms meant to stay on their stops (the same stop before and after).
    pub fn staying_arms(&self) -> ArmSet {
        let (a, b) = (
            From::CONFIGURATION.fold_pattern(),
            To::CONFIGURATION.fold_pattern(),
        );
        ArmSet::from_flags(core::array::from_fn(|i| a.is_folded(i) == b.is_folded(i)))
    }

    /// Time since the change began, s.
    pub fn elapsed(&self) -> T {
        self.elapsed
    }

    /// The yaw offset added to setpoints, rad.
    pub fn yaw_offset(&self) -> T {
        self.yaw_offset
    }

    /// The context (read only).
    pub fn context(&self) -> &FlightContext<T, A> {
        self.ctx
    }

    /// The change completes by itself after this long, s.
    pub fn timeout(&self) -> T {
        let t = &self.ctx.settings.transitions;
        match self.kind() {
            ChangeKind::FoldTwoArms => t.fold_two_timeout,
            ChangeKind::UnfoldTwoArms => t.unfold_two_timeout,
            ChangeKind::FoldFourArms => t.fold_four_timeout,
            ChangeKind::UnfoldFourArms => t.unfold_four_timeout,
        }
    }

    /// Advances the clock by `dt` (s); completes when the timeout passes. A `dt` that is not
    /// finite, or not positive, does not advance it (an infinite step leaves the change
    /// running).
    pub fn advance(mut self, dt: T) -> Progress<Self, Sustained<'c, T, A, To>> {
        if dt > T::zero() && to_f64(dt).is_finite() {
            self.elapsed += dt;
        }
        if self.elapsed >= self.timeout() {
            Progress::Done(self.complete())
        } else {
            Progress::Running(self)
        }
    }

    /// The caller saw the arms settle on their new stops: `To` takes over.
    pub fn complete(self) -> Sustained<'c, T, A, To> {
        Sustained::enter(self.ctx, self.yaw_offset)
    }

    /// [`complete`](Changing::complete) with the yaw target re-based on the current yaw: the
    /// paper's choice of "the post-transition desired yaw angle such that once the maneuver
    /// is completed the yaw error is small" (`sec:transitions`; the reversing propellers
    /// cannot offset the staying ones' yaw torque, so every two-arms change yaws the
    /// vehicle). Both yaws (rad) must be finite and within [`InputLimits::yaw`]; otherwise
    /// the change is handed back unchanged in [`Refused`].
    pub fn complete_rebased(
        self,
        current_yaw: T,
        setpoint_yaw: T,
    ) -> Result<Sustained<'c, T, A, To>, Refused<Self>> {
        match self.ctx.rebase(current_yaw, setpoint_yaw) {
            Ok(offset) => Ok(Sustained::enter(self.ctx, offset)),
            Err(error) => Err(Refused { state: self, error }),
        }
    }
}

impl<'c, T: Real, A: Allocator<T>, From: Hovering, To: Hovering> Changing<'c, T, A, From, To> {
    /// One step of `To`'s cascade while the arms move: the folding bounds of the arms meant to
    /// stay apply, the moving arms' are released.
    pub fn control(
        &mut self,
        state: &VehicleState<T>,
        setpoint: &PositionSetpoint<T>,
    ) -> ControlOutput<T> {
        let arms = StepArms {
            held: self.staying_arms(),
            unfolding: None,
        };
        self.ctx
            .cascade(To::CONFIGURATION, arms, self.yaw_offset, state, setpoint)
    }
}

impl<'c, T: Real, A: Allocator<T>, P: TwoArmsPair> Changing<'c, T, A, P, Unfolded> {
    /// [`control`](Changing::control) with the hinges measured: the approach law
    /// ([`crate::arm_swing`]) limits the thrust of each unfolding propeller so that its arm
    /// lands on the unfolded stop at the landing speed instead of at full speed (whose impact
    /// kicks the staying arms off their stops); the staying arms' propellers make up
    /// [`ApproachSettings::collective_share`] of the vertical thrust the moving ones do not
    /// give (limited, and tilted with their arms: `f cos β`), within `f_max`. The allocation
    /// in the output is the allocator's, unchanged; `thrusts` and `speeds` carry the limit.
    /// An arm whose measurement is not finite keeps the allocator's thrust.
    pub fn control_with_hinges(
        &mut self,
        state: &VehicleState<T>,
        setpoint: &PositionSetpoint<T>,
        hinges: &HingeState<T>,
    ) -> ControlOutput<T> {
        let arms = StepArms {
            held: self.staying_arms(),
            unfolding: Some(hinges),
        };
        self.ctx.cascade(
            Configuration::Unfolded,
            arms,
            self.yaw_offset,
            state,
            setpoint,
        )
    }
}

impl<'c, T: Real, A: Allocator<T>> Changing<'c, T, A, Unfolded, FourArms> {
    /// The only command while all four arms fold: the same constant reverse thrust on every
    /// propeller (there is no allocator while the arms move).
    pub fn command(&self) -> ControlOutput<T> {
        self.ctx.constant(Vector4::repeat(
            self.ctx.settings.transitions.fold_four_thrust,
        ))
    }
}

impl<'c, T: Real, A: Allocator<T>> Changing<'c, T, A, FourArms, Unfolded> {
    /// The only command while all four arms unfold: the same constant forward thrust on
    /// every propeller.
    pub fn command(&self) -> ControlOutput<T> {
        self.ctx.constant(Vector4::repeat(
            self.ctx.settings.transitions.unfold_four_thrust,
        ))
    }
}

/// On the ground, motors off (after [`Sustained::land`]).
#[derive(Debug)]
pub struct Landed<'c, T: Real, A> {
    ctx: &'c mut FlightContext<T, A>,
}

impl<'c, T: Real, A: Allocator<T>> Landed<'c, T, A> {
    /// The command on the ground: every motor off.
    pub fn command(&self) -> ControlOutput<T> {
        self.ctx.constant(Vector4::zeros())
    }

    /// Take off unfolded.
    pub fn take_off(self) -> Sustained<'c, T, A, Unfolded> {
        Sustained::enter(self.ctx, T::zero())
    }

    /// Starts the paper's grasping procedure on the payload under the vehicle; `Err(self)` if
    /// the vehicle has no payload.
    pub fn grasp(self) -> Result<Grasping<'c, T, A>, Self> {
        if self.ctx.has(Configuration::TwoArmsFolded24Payload) {
            Ok(Grasping {
                ctx: self.ctx,
                elapsed: T::zero(),
            })
        } else {
            Err(self)
        }
    }

    /// The context (read only).
    pub fn context(&self) -> &FlightContext<T, A> {
        self.ctx
    }
}

/// The paper's grasping procedure, on the ground (`sec:experiments`): arms 2 and 4 close on
/// the box under [`TransitionSettings::grasp_thrust`] for
/// [`TransitionSettings::grasp_duration`], then arms 1 and 3 unfold fully under
/// [`TransitionSettings::grasp_unfold_thrust`] for
/// [`TransitionSettings::grasp_unfold_duration`] (arms 2 and 4 keep their grasp); then the
/// vehicle takes off holding the payload.
#[derive(Debug)]
pub struct Grasping<'c, T: Real, A> {
    ctx: &'c mut FlightContext<T, A>,
    elapsed: T,
}

impl<'c, T: Real, A: Allocator<T>> Grasping<'c, T, A> {
    /// The procedure's command at its current time.
    pub fn command(&self) -> ControlOutput<T> {
        let t = &self.ctx.settings.transitions;
        let (outer, grasping) = if self.elapsed < t.grasp_duration {
            (T::zero(), t.grasp_thrust)
        } else {
            (t.grasp_unfold_thrust, t.grasp_thrust)
        };
        self.ctx
            .constant(Vector4::new(outer, grasping, outer, grasping))
    }

    /// Time since the grasp began, s.
    pub fn elapsed(&self) -> T {
        self.elapsed
    }

    /// Advances the clock by `dt` (s); when both phases have passed the vehicle holds the
    /// payload with arms 2 and 4 folded.
    pub fn advance(mut self, dt: T) -> Progress<Self, Sustained<'c, T, A, TwoArms24Payload>> {
        if dt > T::zero() && to_f64(dt).is_finite() {
            self.elapsed += dt;
        }
        let t = &self.ctx.settings.transitions;
        if self.elapsed >= t.grasp_duration + t.grasp_unfold_duration {
            Progress::Done(Sustained::enter(self.ctx, T::zero()))
        } else {
            Progress::Running(self)
        }
    }
}

macro_rules! flight_states {
    ($( $variant:ident($ty:ty) => $name:literal, $config:expr, $change:expr; )*) => {
        /// The run-time wrapper's states (what [`FlightState::kind`] reports).
        #[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
        pub enum StateKind {
            $(
                #[doc = concat!("`", $name, "`.")]
                $variant,
            )*
        }

        impl StateKind {
            /// The state's name (a configuration name, or the change under way).
            pub const fn name(self) -> &'static str {
                match self {
                    $(StateKind::$variant => $name,)*
                }
            }

            /// The sustained configuration, if the state is one.
            pub const fn configuration(self) -> Option<Configuration> {
                match self {
                    $(StateKind::$variant => $config,)*
                }
            }

            /// The change under way, if the state is one (`(from, to)`).
            pub const fn change(self) -> Option<(Configuration, Configuration)> {
                match self {
                    $(StateKind::$variant => $change,)*
                }
            }
        }

        #[derive(Debug)]
        enum Inner<'c, T: Real, A> {
            $($variant($ty),)*
        }

        $(
            impl<'c, T: Real, A> From<$ty> for FlightState<'c, T, A> {
                fn from(s: $ty) -> Self {
                    FlightState(Inner::$variant(s))
                }
            }
        )*

        impl<'c, T: Real, A> FlightState<'c, T, A> {
            /// Which state this is.
            pub fn kind(&self) -> StateKind {
                match &self.0 {
                    $(Inner::$variant(_) => StateKind::$variant,)*
                }
            }
        }
    };
}

use Configuration as Cfg;

flight_states! {
    Unfolded(Sustained<'c, T, A, Unfolded>) => "unfolded", Some(Cfg::Unfolded), None;
    TwoArms24(Sustained<'c, T, A, TwoArms24>) => "two_arms_folded_24", Some(Cfg::TwoArmsFolded24), None;
    TwoArms13(Sustained<'c, T, A, TwoArms13>) => "two_arms_folded_13", Some(Cfg::TwoArmsFolded13), None;
    TwoArms24Payload(Sustained<'c, T, A, TwoArms24Payload>) => "two_arms_folded_24_payload", Some(Cfg::TwoArmsFolded24Payload), None;
    FourArms(Sustained<'c, T, A, FourArms>) => "four_arms_folded", Some(Cfg::FourArmsFolded), None;
    FoldingTwoArms24(Changing<'c, T, A, Unfolded, TwoArms24>) => "folding_two_arms_24", None, Some((Cfg::Unfolded, Cfg::TwoArmsFolded24));
    FoldingTwoArms13(Changing<'c, T, A, Unfolded, TwoArms13>) => "folding_two_arms_13", None, Some((Cfg::Unfolded, Cfg::TwoArmsFolded13));
    UnfoldingTwoArms24(Changing<'c, T, A, TwoArms24, Unfolded>) => "unfolding_two_arms_24", None, Some((Cfg::TwoArmsFolded24, Cfg::Unfolded));
    UnfoldingTwoArms13(Changing<'c, T, A, TwoArms13, Unfolded>) => "unfolding_two_arms_13", None, Some((Cfg::TwoArmsFolded13, Cfg::Unfolded));
    UnfoldingTwoArms24Payload(Changing<'c, T, A, TwoArms24Payload, Unfolded>) => "unfolding_two_arms_24_payload", None, Some((Cfg::TwoArmsFolded24Payload, Cfg::Unfolded));
    FoldingFourArms(Changing<'c, T, A, Unfolded, FourArms>) => "folding_four_arms", None, Some((Cfg::Unfolded, Cfg::FourArmsFolded));
    UnfoldingFourArms(Changing<'c, T, A, FourArms, Unfolded>) => "unfolding_four_arms", None, Some((Cfg::FourArmsFolded, Cfg::Unfolded));
    Landed(Landed<'c, T, A>) => "landed", None, None;
    Grasping(Grasping<'c, T, A>) => "grasping", None, None;
}

/// The run-time wrapper: "the current state" in one variable, offering only the legal
/// transitions; an illegal one returns the unchanged state inside [`IllegalTransition`].
/// Opaque: a `FlightState` comes from [`FlightContext::start`], [`FlightContext::resume`], a
/// typed state (`From`), or a transition of another `FlightState`.
#[derive(Debug)]
pub struct FlightState<'c, T: Real, A>(Inner<'c, T, A>);

/// A transition refused: one the current state does not have (or whose target the vehicle
/// lacks), or one whose arguments are not valid ([`IllegalTransition::invalid_argument`]).
/// Either way the state is unchanged.
#[derive(Debug)]
pub struct IllegalTransition<'c, T: Real, A> {
    /// The state, unchanged.
    pub state: FlightState<'c, T, A>,
    /// The transition that was asked for.
    pub requested: &'static str,
    /// `None`: the state has no such transition. `Some`: it has, but an argument is not
    /// valid (a yaw that is not finite or beyond [`InputLimits::yaw`]), named here.
    pub invalid_argument: Option<ParameterError>,
}

impl<'c, T: Real, A> core::fmt::Display for IllegalTransition<'c, T, A> {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        let (requested, state) = (self.requested, self.state.kind().name());
        match &self.invalid_argument {
            None => write!(f, "{requested} is not a transition of {state}"),
            Some(e) => write!(f, "{requested} refused in {state}: {e}"),
        }
    }
}

impl<'c, T: Real, A: core::fmt::Debug> core::error::Error for IllegalTransition<'c, T, A> {}

impl<'c, T: Real, A: Allocator<T>> FlightState<'c, T, A> {
    /// Starts a flight unfolded ([`FlightContext::start`]).
    pub fn start(ctx: &'c mut FlightContext<T, A>) -> Self {
        ctx.start().into()
    }

    /// The sustained configuration in force (`None` during a change, landed or grasping).
    pub fn configuration(&self) -> Option<Configuration> {
        self.kind().configuration()
    }

    /// Name of the state.
    pub fn name(&self) -> &'static str {
        self.kind().name()
    }

    /// The context (read only).
    pub fn context(&self) -> &FlightContext<T, A> {
        self.parts().0
    }

    /// The yaw offset added to setpoints (0 outside the two-arms configurations), rad.
    pub fn yaw_offset(&self) -> T {
        self.parts().1
    }

    /// The context and the yaw offset of whichever state this is.
    fn parts(&self) -> (&FlightContext<T, A>, T) {
        match &self.0 {
            Inner::Unfolded(s) => (s.ctx, s.yaw_offset),
            Inner::TwoArms24(s) => (s.ctx, s.yaw_offset),
            Inner::TwoArms13(s) => (s.ctx, s.yaw_offset),
            Inner::TwoArms24Payload(s) => (s.ctx, s.yaw_offset),
            Inner::FourArms(s) => (s.ctx, s.yaw_offset),
            Inner::FoldingTwoArms24(t) => (t.ctx, t.yaw_offset),
            Inner::FoldingTwoArms13(t) => (t.ctx, t.yaw_offset),
            Inner::UnfoldingTwoArms24(t) => (t.ctx, t.yaw_offset),
            Inner::UnfoldingTwoArms13(t) => (t.ctx, t.yaw_offset),
            Inner::UnfoldingTwoArms24Payload(t) => (t.ctx, t.yaw_offset),
            Inner::FoldingFourArms(t) => (t.ctx, t.yaw_offset),
            Inner::UnfoldingFourArms(t) => (t.ctx, t.yaw_offset),
            Inner::Landed(l) => (l.ctx, T::zero()),
            Inner::Grasping(g) => (g.ctx, T::zero()),
        }
    }

    fn illegal(self, requested: &'static str) -> Result<Self, IllegalTransition<'c, T, A>> {
        Err(IllegalTransition {
            state: self,
            requested,
            invalid_argument: None,
        })
    }

    /// A typed transition's answer: the new state, or the old one with the argument refused.
    fn typed<S: Into<Self>, N: Into<Self>>(
        answer: Result<N, Refused<S>>,
        requested: &'static str,
    ) -> Result<Self, IllegalTransition<'c, T, A>> {
        answer.map(Into::into).map_err(|r| IllegalTransition {
            state: r.state.into(),
            requested,
            invalid_argument: Some(r.error),
        })
    }

    /// Time since the change (or the grasp) began, s; 0 in a sustained state or landed.
    pub fn elapsed(&self) -> T {
        match &self.0 {
            Inner::FoldingTwoArms24(t) => t.elapsed,
            Inner::FoldingTwoArms13(t) => t.elapsed,
            Inner::UnfoldingTwoArms24(t) => t.elapsed,
            Inner::UnfoldingTwoArms13(t) => t.elapsed,
            Inner::UnfoldingTwoArms24Payload(t) => t.elapsed,
            Inner::FoldingFourArms(t) => t.elapsed,
            Inner::UnfoldingFourArms(t) => t.elapsed,
            Inner::Grasping(g) => g.elapsed,
            _ => T::zero(),
        }
    }

    /// Unfolded → folding two arms (`configuration`: [`Configuration::TwoArmsFolded24`] or
    /// [`Configuration::TwoArmsFolded13`]); refused, unchanged, with a yaw (rad) that is not
    /// finite or beyond [`InputLimits::yaw`] ([`IllegalTransition::invalid_argument`]).
    pub fn fold_two_arms(
        self,
        configuration: Configuration,
        current_yaw: T,
        setpoint_yaw: T,
    ) -> Result<Self, IllegalTransition<'c, T, A>> {
        let (y, sp, name) = (current_yaw, setpoint_yaw, "fold_two_arms");
        match (self.0, configuration) {
            (Inner::Unfolded(s), Configuration::TwoArmsFolded24) => {
                Self::typed(s.fold_two_arms::<TwoArms24>(y, sp), name)
            }
            (Inner::Unfolded(s), Configuration::TwoArmsFolded13) => {
                Self::typed(s.fold_two_arms::<TwoArms13>(y, sp), name)
            }
            (other, _) => FlightState(other).illegal(name),
        }
    }

    /// Two arms folded (with or without payload) → unfolding; refused, unchanged, with a yaw
    /// (rad) that is not finite or beyond [`InputLimits::yaw`].
    pub fn unfold_two_arms(
        self,
        current_yaw: T,
        setpoint_yaw: T,
    ) -> Result<Self, IllegalTransition<'c, T, A>> {
        let (y, sp, name) = (current_yaw, setpoint_yaw, "unfold_two_arms");
        match self.0 {
            Inner::TwoArms24(s) => Self::typed(s.unfold_two_arms(y, sp), name),
            Inner::TwoArms13(s) => Self::typed(s.unfold_two_arms(y, sp), name),
            Inner::TwoArms24Payload(s) => Self::typed(s.unfold_two_arms(y, sp), name),
            other => FlightState(other).illegal(name),
        }
    }

    /// Unfolded → folding all four arms.
    pub fn begin_fold_four(self) -> Result<Self, IllegalTransition<'c, T, A>> {
        match self.0 {
            Inner::Unfolded(s) => Ok(s.begin_fold_four().into()),
            other => FlightState(other).illegal("begin_fold_four"),
        }
    }

    /// Four arms folded → unfolding.
    pub fn begin_unfold_four(self) -> Result<Self, IllegalTransition<'c, T, A>> {
        match self.0 {
            Inner::FourArms(s) => Ok(s.begin_unfold_four().into()),
            other => FlightState(other).illegal("begin_unfold_four"),
        }
    }

    /// Unfolded → landed (motors off).
    pub fn land(self) -> Result<Self, IllegalTransition<'c, T, A>> {
        match self.0 {
            Inner::Unfolded(s) => Ok(s.land().into()),
            other => FlightState(other).illegal("land"),
        }
    }

    /// Landed → unfolded, in the air.
    pub fn take_off(self) -> Result<Self, IllegalTransition<'c, T, A>> {
        match self.0 {
            Inner::Landed(s) => Ok(s.take_off().into()),
            other => FlightState(other).illegal("take_off"),
        }
    }

    /// Landed → grasping the payload.
    pub fn grasp(self) -> Result<Self, IllegalTransition<'c, T, A>> {
        match self.0 {
            Inner::Landed(s) => match s.grasp() {
                Ok(g) => Ok(g.into()),
                Err(s) => FlightState(Inner::Landed(s)).illegal("grasp"),
            },
            other => FlightState(other).illegal("grasp"),
        }
    }

    /// Completes a configuration change (the arms settled).
    pub fn complete(self) -> Result<Self, IllegalTransition<'c, T, A>> {
        Ok(match self.0 {
            Inner::FoldingTwoArms24(t) => t.complete().into(),
            Inner::FoldingTwoArms13(t) => t.complete().into(),
            Inner::UnfoldingTwoArms24(t) => t.complete().into(),
            Inner::UnfoldingTwoArms13(t) => t.complete().into(),
            Inner::UnfoldingTwoArms24Payload(t) => t.complete().into(),
            Inner::FoldingFourArms(t) => t.complete().into(),
            Inner::UnfoldingFourArms(t) => t.complete().into(),
            other => return FlightState(other).illegal("complete"),
        })
    }

    /// Completes a configuration change with the yaw target re-based on the current yaw
    /// ([`Changing::complete_rebased`]); refused, unchanged, with a yaw (rad) that is not
    /// finite or beyond [`InputLimits::yaw`].
    pub fn complete_rebased(
        self,
        current_yaw: T,
        setpoint_yaw: T,
    ) -> Result<Self, IllegalTransition<'c, T, A>> {
        let (y, s, name) = (current_yaw, setpoint_yaw, "complete_rebased");
        match self.0 {
            Inner::FoldingTwoArms24(t) => Self::typed(t.complete_rebased(y, s), name),
            Inner::FoldingTwoArms13(t) => Self::typed(t.complete_rebased(y, s), name),
            Inner::UnfoldingTwoArms24(t) => Self::typed(t.complete_rebased(y, s), name),
            Inner::UnfoldingTwoArms13(t) => Self::typed(t.complete_rebased(y, s), name),
            Inner::UnfoldingTwoArms24Payload(t) => Self::typed(t.complete_rebased(y, s), name),
            Inner::FoldingFourArms(t) => Self::typed(t.complete_rebased(y, s), name),
            Inner::UnfoldingFourArms(t) => Self::typed(t.complete_rebased(y, s), name),
            other => FlightState(other).illegal(name),
        }
    }

    /// Advances a change's (or the grasp's) clock by `dt`, s; no effect on other states.
    pub fn advance(self, dt: T) -> Self {
        fn step<'c, R, D, T: Real, A>(p: Progress<R, D>) -> FlightState<'c, T, A>
        where
            R: Into<FlightState<'c, T, A>>,
            D: Into<FlightState<'c, T, A>>,
        {
            match p {
                Progress::Running(r) => r.into(),
                Progress::Done(d) => d.into(),
            }
        }
        match self.0 {
            Inner::FoldingTwoArms24(t) => step(t.advance(dt)),
            Inner::FoldingTwoArms13(t) => step(t.advance(dt)),
            Inner::UnfoldingTwoArms24(t) => step(t.advance(dt)),
            Inner::UnfoldingTwoArms13(t) => step(t.advance(dt)),
            Inner::UnfoldingTwoArms24Payload(t) => step(t.advance(dt)),
            Inner::FoldingFourArms(t) => step(t.advance(dt)),
            Inner::UnfoldingFourArms(t) => step(t.advance(dt)),
            Inner::Grasping(g) => step(g.advance(dt)),
            other => FlightState(other),
        }
    }

    /// [`control`](FlightState::control) with the hinges measured: during a two-arms unfold
    /// the approach law limits the unfolding propellers
    /// ([`Changing::control_with_hinges`]); in every other state the same as `control`.
    pub fn control_with_hinges(
        &mut self,
        state: &VehicleState<T>,
        setpoint: &PositionSetpoint<T>,
        hinges: &HingeState<T>,
    ) -> ControlOutput<T> {
        match &mut self.0 {
            Inner::UnfoldingTwoArms24(t) => t.control_with_hinges(state, setpoint, hinges),
            Inner::UnfoldingTwoArms13(t) => t.control_with_hinges(state, setpoint, hinges),
            Inner::UnfoldingTwoArms24Payload(t) => t.control_with_hinges(state, setpoint, hinges),
            _ => self.control(state, setpoint),
        }
    }

    /// One control step: the cascade in the hovering configurations and during two-arms
    /// changes, attitude toward a level attitude at the setpoint's heading with four arms
    /// folded, the constant command during a four-arms change, the grasping procedure's
    /// command, motors off when landed.
    pub fn control(
        &mut self,
        state: &VehicleState<T>,
        setpoint: &PositionSetpoint<T>,
    ) -> ControlOutput<T> {
        match &mut self.0 {
            Inner::Unfolded(s) => s.control(state, setpoint),
            Inner::TwoArms24(s) => s.control(state, setpoint),
            Inner::TwoArms13(s) => s.control(state, setpoint),
            Inner::TwoArms24Payload(s) => s.control(state, setpoint),
            Inner::FourArms(s) => s.hold_level(state, setpoint),
            Inner::FoldingTwoArms24(t) => t.control(state, setpoint),
            Inner::FoldingTwoArms13(t) => t.control(state, setpoint),
            Inner::UnfoldingTwoArms24(t) => t.control(state, setpoint),
            Inner::UnfoldingTwoArms13(t) => t.control(state, setpoint),
            Inner::UnfoldingTwoArms24Payload(t) => t.control(state, setpoint),
            Inner::FoldingFourArms(t) => t.command(),
            Inner::UnfoldingFourArms(t) => t.command(),
            Inner::Landed(l) => l.command(),
            Inner::Grasping(g) => g.command(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::folding_bounds::FoldingBoundSettings;
    use crate::vehicle::VehicleParams;
    use core::f64::consts::FRAC_PI_2;
    use nalgebra::Vector3;

    /// The contexts every flight test here flies: the default (the paper's bound, where
    /// `c ≡ 0`) and the exact locked-arm bound (`c(ω)` with its lead term, which the
    /// comparison flies).
    fn contexts() -> [QpFlightContext<f64>; 2] {
        let gains = Configuration::ALL.map(AttitudeGains::experimental);
        let exact =
            VehicleModel::with_settings(VehicleParams::experimental(), FoldingBoundSettings::EXACT)
                .unwrap();
        [
            FlightContext::experimental(),
            FlightContext::with_qp(exact, gains, &AllocationSettings::default()).unwrap(),
        ]
    }

    fn hover() -> (VehicleState<f64>, PositionSetpoint<f64>) {
        let s = VehicleState {
            position_e: Vector3::zeros(),
            velocity_e: Vector3::zeros(),
            attitude: UnitQuaternion::identity(),
            angular_velocity_b: Vector3::zeros(),
            angular_acceleration_b: Vector3::zeros(),
        };
        (s, PositionSetpoint::hold(Vector3::zeros(), 0.0))
    }

    #[test]
    fn unfolded_hover_commands_a_quarter_of_the_weight_per_propeller() {
        for mut ctx in contexts() {
            let mut s = ctx.start();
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
            assert!(out.fault.is_none());
        }
    }

    #[test]
    fn the_paper_sequence_of_states_runs_and_four_arms_changes_command_constant_thrust() {
        for mut ctx in contexts() {
            let s = ctx.start();
            let folding = s.fold_two_arms::<TwoArms24>(0.3, 0.0).unwrap();
            assert_eq!(
                folding.staying_arms(),
                ArmSet::from_flags([true, false, true, false])
            );
            let two = folding.complete();
            assert!((two.yaw_offset() - 0.3).abs() < 1e-12);
            let s = two.unfold_two_arms(0.0, 0.0).unwrap().complete();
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
            assert_eq!(
                unfolding.complete().configuration(),
                Configuration::Unfolded
            );
        }
    }

    #[test]
    fn the_payload_is_grasped_on_the_ground_and_dropped_by_unfolding() {
        for mut ctx in contexts() {
            let landed = ctx.start().land();
            assert_eq!(landed.command().thrusts, Vector4::zeros());
            let grasping = landed.grasp().unwrap();
            assert_eq!(
                grasping.command().thrusts,
                Vector4::new(0.0, -2.0, 0.0, -2.0)
            );
            let grasping = match grasping.advance(1.5) {
                Progress::Running(g) => g,
                Progress::Done(_) => panic!("two phases of 1 s"),
            };
            assert_eq!(
                grasping.command().thrusts,
                Vector4::new(1.0, -2.0, 1.0, -2.0)
            );
            let Progress::Done(holding) = grasping.advance(0.5) else {
                panic!("done after 2 s")
            };
            assert_eq!(
                holding.configuration(),
                Configuration::TwoArmsFolded24Payload
            );
            let dropped = holding.unfold_two_arms(0.0, 0.0).unwrap().complete();
            assert_eq!(dropped.configuration(), Configuration::Unfolded);
        }
    }

    #[test]
    fn measured_hinges_limit_only_the_unfolding_propellers_and_make_up_half_their_lift() {
        for mut ctx in contexts() {
            let two = ctx
                .start()
                .fold_two_arms::<TwoArms24>(0.0, 0.0)
                .unwrap()
                .complete();
            let mut unfolding = two.unfold_two_arms(0.0, 0.0).unwrap();
            let (state, sp) = hover();
            let free = unfolding.control(&state, &sp);
            // Arms 2 and 4 at 30° and moving at 20 rad/s toward the stop: far above the
            // approach speed, so their propellers get no thrust, and half of the vertical thrust
            // the allocator meant them to give goes to arms 1 and 3.
            let beta = 30f64.to_radians();
            let hinges = HingeState {
                angle: [0.0, beta, 0.0, beta],
                rate: [0.0, -20.0, 0.0, -20.0],
            };
            let out = unfolding.control_with_hinges(&state, &sp, &hinges);
            assert_eq!(out.thrusts[1], 0.0);
            assert_eq!(out.thrusts[3], 0.0);
            let missing = free.thrusts[1] + free.thrusts[3];
            for i in [0, 2] {
                assert!((out.thrusts[i] - (free.thrusts[i] + missing / 4.0)).abs() < 1e-12);
            }
            assert_eq!(
                out.allocation, free.allocation,
                "the allocator's answer is kept"
            );
            // At rest on the folded stop the limit is far above the allocation, so arms 2 and 4
            // keep their thrust; but it is horizontal there, and half of it is made up.
            let folded = HingeState {
                angle: [0.0, FRAC_PI_2, 0.0, FRAC_PI_2],
                rate: [0.0; 4],
            };
            let start = unfolding.control_with_hinges(&state, &sp, &folded);
            assert_eq!(start.thrusts[1], free.thrusts[1]);
            assert_eq!(start.thrusts[3], free.thrusts[3]);
            for i in [0, 2] {
                assert!((start.thrusts[i] - (free.thrusts[i] + missing / 4.0)).abs() < 1e-12);
            }
            // A measurement that is not finite leaves that arm's thrust as allocated.
            let broken = HingeState {
                angle: [0.0, f64::NAN, 0.0, beta],
                rate: [0.0, -20.0, 0.0, -20.0],
            };
            let out = unfolding.control_with_hinges(&state, &sp, &broken);
            assert_eq!(out.thrusts[1], free.thrusts[1]);
            assert_eq!(out.thrusts[3], 0.0);
            // Outside a two-arms unfold the hinges change nothing.
            let mut st = FlightState::start(&mut ctx);
            let plain = st.control(&state, &sp);
            assert_eq!(
                st.control_with_hinges(&state, &sp, &hinges).thrusts,
                plain.thrusts
            );
        }
    }

    #[test]
    fn a_context_built_in_place_flies_as_the_one_built_by_value() {
        let model = VehicleModel::<f32>::experimental();
        let gains = Configuration::ALL.map(AttitudeGains::experimental);
        let settings = AllocationSettings::default();
        let mut by_value = FlightContext::with_qp(model, gains, &settings).unwrap();
        let mut slot = MaybeUninit::uninit();
        let in_place = FlightContext::with_qp_in(&mut slot, &model, &gains, &settings).unwrap();
        assert_eq!(in_place.settings(), by_value.settings());
        assert_eq!(in_place.model(), by_value.model());
        for cfg in Configuration::ALL {
            assert_eq!(in_place.gains(cfg), by_value.gains(cfg));
            assert_eq!(
                in_place.allocator(cfg).map(|a| a.problem().mixer),
                by_value.allocator(cfg).map(|a| a.problem().mixer)
            );
        }
        let s = VehicleState {
            position_e: Vector3::new(0.1f32, -0.2, 0.05),
            velocity_e: Vector3::new(0.3, 0.0, -0.1),
            attitude: UnitQuaternion::from_euler_angles(0.1, -0.05, 0.4),
            angular_velocity_b: Vector3::new(0.5, -0.3, 2.0),
            angular_acceleration_b: Vector3::zeros(),
        };
        let sp = PositionSetpoint::hold(Vector3::zeros(), 0.2);
        let a = FlightState::start(in_place).control(&s, &sp);
        let b = FlightState::start(&mut by_value).control(&s, &sp);
        assert_eq!(a.thrusts, b.thrusts);
        // A bad gain is refused in place as by value, naming the configuration.
        let mut bad = gains;
        bad[3].k[(0, 0)] = f32::NAN;
        let mut slot = MaybeUninit::uninit();
        let e = FlightContext::with_qp_in(&mut slot, &model, &bad, &settings).unwrap_err();
        assert_eq!(e, ContextError::Gains(Configuration::ALL[3]));
    }

    #[test]
    fn the_runtime_wrapper_refuses_illegal_transitions_and_keeps_the_state() {
        let mut ctx = FlightContext::<f64, _>::experimental();
        let st = FlightState::start(&mut ctx)
            .fold_two_arms(Configuration::TwoArmsFolded13, 0.0, 0.0)
            .unwrap();
        assert_eq!(st.kind(), StateKind::FoldingTwoArms13);
        let st = st.complete().unwrap();
        let err = st.begin_fold_four().unwrap_err();
        assert_eq!(err.requested, "begin_fold_four");
        assert_eq!(
            err.to_string(),
            "begin_fold_four is not a transition of two_arms_folded_13"
        );
        let st = err
            .state
            .unfold_two_arms(0.0, 0.0)
            .unwrap()
            .complete()
            .unwrap()
            .begin_fold_four()
            .unwrap();
        assert_eq!(st.configuration(), None);
        assert!(
            st.complete().unwrap().complete().is_err(),
            "a transition completes once"
        );
        let mut ctx = FlightContext::<f64, _>::experimental();
        let st = FlightState::start(&mut ctx);
        let err = st
            .fold_two_arms(Configuration::TwoArmsFolded24Payload, 0.0, 0.0)
            .unwrap_err();
        assert_eq!(err.state.kind(), StateKind::Unfolded, "no grasp in the air");
    }

    #[test]
    fn resuming_classifies_the_hinge_angles_and_refuses_what_is_no_configuration() {
        let mut ctx = FlightContext::<f64, _>::experimental();
        let h = core::f64::consts::FRAC_PI_2;
        assert_eq!(
            ctx.resume([0.01, h, 0.0, h - 0.02], false).unwrap().kind(),
            StateKind::TwoArms24
        );
        assert_eq!(
            ctx.resume([0.0, h, 0.0, h], true).unwrap().kind(),
            StateKind::TwoArms24Payload
        );
        assert_eq!(
            ctx.resume([h; 4], false).unwrap().kind(),
            StateKind::FourArms
        );
        assert!(matches!(
            ctx.resume([0.0, 0.7, 0.0, 0.0], false),
            Err(ResumeError::ArmBetweenStops { arm: 1, .. })
        ));
        assert!(matches!(
            ctx.resume([h, h, 0.0, 0.0], false),
            Err(ResumeError::NotAConfiguration { .. })
        ));
        assert!(matches!(
            ctx.resume([h, 0.0, h, 0.0], true),
            Err(ResumeError::NotAConfiguration { .. })
        ));
        assert!(ctx.resume([f64::NAN, 0.0, 0.0, 0.0], false).is_err());
    }

    #[test]
    fn a_non_finite_state_is_a_fault_with_the_safe_hover_command() {
        for mut ctx in contexts() {
            let mut s = ctx.start();
            let (mut state, sp) = hover();
            state.position_e.x = f64::NAN;
            let out = s.control(&state, &sp);
            assert_eq!(out.fault, Some(ControlFault::NonFiniteState));
            assert!(out.allocation.is_none());
            assert!((out.thrusts - Vector4::repeat(0.624 * 9.81 / 4.0)).amax() < 1e-12);
            let (state, mut sp) = hover();
            sp.yaw_rate = f64::INFINITY;
            assert_eq!(
                s.control(&state, &sp).fault,
                Some(ControlFault::NonFiniteSetpoint)
            );
        }
    }

    #[test]
    fn states_are_small_tokens_and_the_context_is_owned_once() {
        // A reference, the yaw offset and a clock: transitions move a few words, never the
        // allocators (tests/state_sizes.rs pins the f32 sizes on the target type).
        assert!(
            core::mem::size_of::<Sustained<'static, f32, ActiveSetAllocator<f32>, Unfolded>>()
                <= 16
        );
        assert!(core::mem::size_of::<FlightState<'static, f32, ActiveSetAllocator<f32>>>() <= 24);
    }

    #[test]
    fn an_allocator_of_another_configuration_is_refused() {
        let model = VehicleModel::<f64>::experimental();
        let gains = Configuration::ALL.map(AttitudeGains::experimental);
        let settings = ControllerSettings::for_vehicle(&model);
        let e = FlightContext::new(model, gains, settings, |_, m| {
            Ok(crate::allocation::HierarchicalAllocator::new(
                AllocationProblem::new(m, Configuration::Unfolded, &AllocationSettings::default())?,
            ))
        })
        .unwrap_err();
        assert!(matches!(
            e,
            ContextError::Allocation(AllocationError::WrongConfiguration {
                expected: Configuration::TwoArmsFolded24,
                ..
            })
        ));
    }

    /// An allocator that records what each call asked of it and can be told to fail.
    #[derive(Clone, Debug)]
    struct Probe {
        inner: ActiveSetAllocator<f64>,
        calls: usize,
        last: Option<(Vector4<f64>, FoldingOffsets<f64>)>,
        /// 0: answer; 1: answer as for a request that is not finite; 2: NaN thrusts.
        sabotage: core::cell::Cell<u8>,
    }

    impl Allocator<f64> for Probe {
        fn problem(&self) -> &AllocationProblem<f64> {
            self.inner.problem()
        }

        fn allocate_with(
            &mut self,
            request: &Vector4<f64>,
            offsets: &FoldingOffsets<f64>,
        ) -> Allocation<f64> {
            self.calls += 1;
            self.last = Some((*request, *offsets));
            match self.sabotage.get() {
                1 => self.inner.problem().non_finite(),
                2 => {
                    let mut a = self.inner.allocate_with(request, offsets);
                    a.thrusts[0] = f64::NAN;
                    a
                }
                _ => self.inner.allocate_with(request, offsets),
            }
        }
    }

    fn probe_context(bounds: FoldingBoundSettings) -> FlightContext<f64, Probe> {
        let model = VehicleModel::with_settings(VehicleParams::experimental(), bounds).unwrap();
        let gains = Configuration::ALL.map(AttitudeGains::experimental);
        let settings = ControllerSettings::for_vehicle(&model);
        FlightContext::new(model, gains, settings, |cfg, m| {
            Ok(Probe {
                inner: ActiveSetAllocator::new(
                    AllocationProblem::new(m, cfg, &AllocationSettings::default())?,
                    QpSettings::recommended(cfg),
                )?,
                calls: 0,
                last: None,
                sabotage: core::cell::Cell::new(0),
            })
        })
        .unwrap()
    }

    /// A state away from hover: tilted, offset, turning, with an angular acceleration.
    fn moving() -> (VehicleState<f64>, PositionSetpoint<f64>) {
        let s = VehicleState {
            position_e: Vector3::new(0.3, -0.2, 0.1),
            velocity_e: Vector3::new(0.5, 0.2, -0.1),
            attitude: UnitQuaternion::from_euler_angles(0.15, -0.1, 0.4),
            angular_velocity_b: Vector3::new(1.5, -1.0, 4.0),
            angular_acceleration_b: Vector3::new(20.0, -10.0, 60.0),
        };
        (s, PositionSetpoint::hold(Vector3::zeros(), 0.2))
    }

    const HOSTILE_YAWS: [f64; 9] = [
        f64::NAN,
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::MAX,
        -f64::MAX,
        1e308,
        -3e38,
        1e4 * (1.0 + 1e-9),
        -2e4,
    ];

    #[test]
    fn a_transition_refuses_a_yaw_that_is_not_finite_or_beyond_the_limit_and_keeps_the_state() {
        let mut ctx = FlightContext::<f64, _>::experimental();
        let limit = ctx.settings().limits.yaw;
        assert_eq!(limit, 1e4);
        let mut s = ctx.start();
        for y in HOSTILE_YAWS {
            for (current, setpoint, field) in [(y, 0.0, "current_yaw"), (0.3, y, "setpoint_yaw")] {
                let r = s.fold_two_arms::<TwoArms24>(current, setpoint).unwrap_err();
                assert_eq!(r.error.field, field, "{y}");
                assert!(r.error.value.to_bits() == y.to_bits(), "{y}: {:?}", r.error);
                assert!(r.to_string().contains(field));
                s = r.state;
                assert_eq!(s.yaw_offset(), 0.0);
            }
        }
        // At the limit: accepted, and the offset is wrapped (finite, within π).
        let folding = s.fold_two_arms::<TwoArms24>(limit, -limit).unwrap();
        let offset = folding.yaw_offset();
        assert!(offset.abs() <= core::f64::consts::PI, "{offset}");
        let Progress::Running(mut folding) = folding.advance(0.1) else {
            panic!("0.1 s of 0.5")
        };
        for y in HOSTILE_YAWS {
            let r = folding.complete_rebased(y, 0.0).unwrap_err();
            assert_eq!(r.error.field, "current_yaw");
            assert_eq!((r.state.elapsed(), r.state.yaw_offset()), (0.1, offset));
            folding = r.state;
        }
        let two = folding.complete_rebased(0.5, 0.2).unwrap();
        assert!((two.yaw_offset() - 0.3).abs() < 1e-12);
        let r = two.unfold_two_arms(0.0, f64::INFINITY).unwrap_err();
        assert_eq!(r.error.field, "setpoint_yaw");
        assert!((r.state.yaw_offset() - 0.3).abs() < 1e-12);
    }

    #[test]
    fn the_runtime_wrapper_refuses_a_bad_yaw_naming_it_and_keeps_the_state() {
        let mut ctx = FlightContext::<f32, _>::experimental();
        let mut st = FlightState::start(&mut ctx);
        for y in [f32::NAN, f32::INFINITY, f32::MAX, -3e38, 2e4] {
            let e = st
                .fold_two_arms(Configuration::TwoArmsFolded13, y, 0.0)
                .unwrap_err();
            assert_eq!(e.requested, "fold_two_arms");
            assert_eq!(e.invalid_argument.map(|p| p.field), Some("current_yaw"));
            assert!(
                e.to_string()
                    .starts_with("fold_two_arms refused in unfolded: current_yaw = "),
                "{e}"
            );
            st = e.state;
            assert_eq!((st.kind(), st.yaw_offset()), (StateKind::Unfolded, 0.0));
        }
        let st = st
            .fold_two_arms(Configuration::TwoArmsFolded13, 0.4, 0.0)
            .unwrap()
            .advance(0.2);
        let e = st.complete_rebased(0.0, f32::NEG_INFINITY).unwrap_err();
        assert_eq!(e.invalid_argument.map(|p| p.field), Some("setpoint_yaw"));
        let st = e.state;
        assert_eq!(st.kind(), StateKind::FoldingTwoArms13);
        assert_eq!((st.elapsed(), st.yaw_offset()), (0.2, 0.4));
        let st = st.complete().unwrap();
        let e = st.unfold_two_arms(f32::NAN, 0.0).unwrap_err();
        assert_eq!(e.state.kind(), StateKind::TwoArms13);
        // A transition the state does not have names no argument.
        let e = e.state.begin_fold_four().unwrap_err();
        assert_eq!(e.invalid_argument, None);
    }

    #[test]
    fn implausible_inputs_are_faults_naming_the_field_and_plausible_ones_fly() {
        type Edit = fn(&mut VehicleState<f64>, &mut PositionSetpoint<f64>, f64);
        let limits = InputLimits::<f64>::default();
        let cases: [(&str, f64, Edit); 10] = [
            ("state.position_e", limits.position, |s, _, x| {
                s.position_e.y = -x
            }),
            ("state.velocity_e", limits.velocity, |s, _, x| {
                s.velocity_e.z = x
            }),
            ("state.angular_velocity_b", limits.body_rate, |s, _, x| {
                s.angular_velocity_b.x = x
            }),
            (
                "state.angular_acceleration_b",
                limits.angular_acceleration,
                |s, _, x| s.angular_acceleration_b.z = -x,
            ),
            ("setpoint.position_e", limits.position, |_, p, x| {
                p.position_e.x = x
            }),
            ("setpoint.velocity_e", limits.velocity, |_, p, x| {
                p.velocity_e.y = -x
            }),
            ("setpoint.acceleration_e", limits.acceleration, |_, p, x| {
                p.acceleration_e.z = x
            }),
            ("setpoint.yaw", limits.yaw, |_, p, x| p.yaw = -x),
            ("setpoint.yaw_rate", limits.yaw_rate, |_, p, x| {
                p.yaw_rate = x
            }),
            (
                "setpoint.yaw_acceleration",
                limits.yaw_acceleration,
                |_, p, x| p.yaw_acceleration = -x,
            ),
        ];
        for mut ctx in contexts() {
            let safe = ctx.safe_thrusts(Configuration::Unfolded);
            let mut st = FlightState::start(&mut ctx);
            for (field, limit, edit) in cases {
                for (x, faults) in [(limit * 1.01, true), (limit * 0.99, false)] {
                    let (mut s, mut p) = hover();
                    edit(&mut s, &mut p, x);
                    let out = st.control(&s, &p);
                    if faults {
                        let expected = if field.starts_with("state") {
                            ControlFault::ImplausibleState { field }
                        } else {
                            ControlFault::ImplausibleSetpoint { field }
                        };
                        assert_eq!(out.fault, Some(expected), "{field} = {x}");
                        assert_eq!(out.thrusts, safe);
                        assert!(out.allocation.is_none());
                    } else {
                        assert_eq!(out.fault, None, "{field} = {x}");
                        assert!(out.allocation.is_some());
                    }
                }
            }
            // The issue's case: a body rate of 1e20 rad/s no longer commands full thrust.
            let (mut s, p) = hover();
            s.angular_velocity_b.z = 1e20;
            let out = st.control(&s, &p);
            assert_eq!(
                out.fault,
                Some(ControlFault::ImplausibleState {
                    field: "state.angular_velocity_b"
                })
            );
            assert_eq!(out.to_owned().thrusts, safe);
            assert_eq!(
                out.fault.unwrap().to_string(),
                "implausible_state(state.angular_velocity_b)"
            );
        }
        // A limit that is not positive, or a yaw limit above 1e6, is refused.
        let mut settings = ControllerSettings::for_vehicle(&VehicleModel::<f64>::experimental());
        settings.limits.yaw = 2e6;
        assert_eq!(settings.validate().unwrap_err().field, "limits.yaw");
        settings.limits.yaw = 1e4;
        settings.limits.body_rate = 0.0;
        assert_eq!(settings.validate().unwrap_err().field, "limits.body_rate");
    }

    #[test]
    fn an_attitude_command_that_is_not_finite_or_not_a_rotation_is_a_fault() {
        let mut ctx = FlightContext::<f64, _>::experimental();
        let mut two = ctx
            .start()
            .fold_two_arms::<TwoArms24>(0.0, 0.0)
            .unwrap()
            .complete();
        let (state, sp) = hover();
        let level = UnitQuaternion::identity();
        let weight = 0.624 * 9.81;
        assert_eq!(
            two.control_attitude(&state, &level, weight, &sp).fault,
            None
        );
        let stretched =
            UnitQuaternion::new_unchecked(nalgebra::Quaternion::new(1.5, 0.0, 0.0, 0.0));
        let nan = UnitQuaternion::new_unchecked(nalgebra::Quaternion::new(f64::NAN, 0.0, 0.0, 0.0));
        for (desired, first, fault) in [
            (level, f64::NAN, ControlFault::NonFiniteSetpoint),
            (level, f64::INFINITY, ControlFault::NonFiniteSetpoint),
            (nan, weight, ControlFault::NonFiniteSetpoint),
            (
                stretched,
                weight,
                ControlFault::ImplausibleSetpoint {
                    field: "desired_attitude",
                },
            ),
        ] {
            let out = two.control_attitude(&state, &desired, first, &sp);
            assert_eq!(out.fault, Some(fault), "{desired:?} {first}");
            assert_eq!(
                out.thrusts,
                two.context()
                    .allocator(Configuration::TwoArmsFolded24)
                    .unwrap()
                    .problem()
                    .safe_thrusts
            );
        }
    }

    #[test]
    fn a_step_whose_request_the_allocator_cannot_use_is_a_fault_not_silent_safe_thrusts() {
        let mut ctx = probe_context(FoldingBoundSettings::PAPER);
        let (state, sp) = moving();
        let mut st = FlightState::start(&mut ctx);
        assert_eq!(st.control(&state, &sp).fault, None);
        for (sabotage, what) in [(1u8, "safe thrusts"), (2, "NaN thrusts")] {
            let probe = st.context().allocator(Configuration::Unfolded).unwrap();
            probe.sabotage.set(sabotage);
            let out = st.control(&state, &sp);
            assert_eq!(out.fault, Some(ControlFault::NonFiniteCommand), "{what}");
            assert!(out.thrusts.iter().all(|u| u.is_finite()));
            probe_reset(&st);
        }
    }

    fn probe_reset(st: &FlightState<'_, f64, Probe>) {
        for cfg in Configuration::ALL {
            if let Some(p) = st.context().allocator(cfg) {
                p.sabotage.set(0);
            }
        }
    }

    #[test]
    fn advancing_by_a_step_that_is_not_finite_or_not_positive_leaves_the_clock_and_the_change() {
        for dt in [f64::INFINITY, f64::NAN, f64::NEG_INFINITY, -1.0, 0.0, -0.0] {
            let mut ctx = FlightContext::<f64, _>::experimental();
            let folding = ctx.start().begin_fold_four();
            let Progress::Running(folding) = folding.advance(dt) else {
                panic!("dt = {dt} completed the change")
            };
            assert_eq!(folding.elapsed(), 0.0, "dt = {dt}");
            let folding = match folding.advance(0.3) {
                Progress::Running(f) => f,
                Progress::Done(_) => panic!("0.3 s of 0.76"),
            };
            let Progress::Running(folding) = folding.advance(dt) else {
                panic!("dt = {dt}")
            };
            assert_eq!(folding.elapsed(), 0.3);
            let four = match folding.advance(0.5) {
                Progress::Done(four) => four,
                Progress::Running(_) => panic!("0.8 s passed the 0.76 s timeout"),
            };
            // The grasp's clock, and the runtime wrapper's.
            let grasping = four.begin_unfold_four().complete().land().grasp().unwrap();
            let Progress::Running(grasping) = grasping.advance(dt) else {
                panic!("dt = {dt} completed the grasp")
            };
            assert_eq!(grasping.elapsed(), 0.0);
            let mut ctx = FlightContext::<f64, _>::experimental();
            let st = FlightState::start(&mut ctx)
                .fold_two_arms(Configuration::TwoArmsFolded24, 0.0, 0.0)
                .unwrap()
                .advance(dt);
            assert_eq!(
                (st.kind(), st.elapsed()),
                (StateKind::FoldingTwoArms24, 0.0)
            );
            assert_eq!(st.advance(0.6).kind(), StateKind::TwoArms24);
        }
    }

    #[test]
    fn a_fault_commands_the_safe_thrusts_of_the_configuration_that_flies() {
        let h = FRAC_PI_2;
        for mut ctx in contexts() {
            let unfolded_safe = ctx.safe_thrusts(Configuration::Unfolded);
            let (mut bad, sp) = hover();
            bad.velocity_e.x = f64::NAN;
            for cfg in Configuration::ALL {
                let safe = ctx.safe_thrusts(cfg);
                if cfg != Configuration::Unfolded {
                    assert!((safe - unfolded_safe).amax() > 0.1, "{cfg}: {safe}");
                }
                let angles = cfg.fold_pattern().0.map(|f| if f { h } else { 0.0 });
                let mut st = ctx.resume(angles, cfg.holds_payload()).unwrap();
                let out = st.control(&bad, &sp);
                assert_eq!(out.fault, Some(ControlFault::NonFiniteState), "{cfg}");
                assert_eq!(out.thrusts, safe, "{cfg}");
                // During a two-arms change the configuration that flies is the target.
                let changing = match cfg {
                    Configuration::TwoArmsFolded24
                    | Configuration::TwoArmsFolded13
                    | Configuration::TwoArmsFolded24Payload => st.unfold_two_arms(0.0, 0.0),
                    Configuration::Unfolded => {
                        st.fold_two_arms(Configuration::TwoArmsFolded13, 0.0, 0.0)
                    }
                    Configuration::FourArmsFolded => continue,
                };
                let mut changing = changing.unwrap();
                let to = changing.kind().change().unwrap().1;
                let out = changing.control(&bad, &sp);
                assert_eq!(out.thrusts, ctx_safe(&changing, to), "{cfg} → {to}");
                let hinges = HingeState {
                    angle: [0.3; 4],
                    rate: [-5.0; 4],
                };
                let out = changing.control_with_hinges(&bad, &sp, &hinges);
                assert_eq!(out.thrusts, ctx_safe(&changing, to), "{cfg} → {to}");
            }
        }
    }

    fn ctx_safe<A: Allocator<f64>>(
        st: &FlightState<'_, f64, A>,
        cfg: Configuration,
    ) -> Vector4<f64> {
        st.context().safe_thrusts(cfg)
    }

    #[test]
    fn a_step_allocates_under_the_folding_rows_of_the_arms_meant_to_stay_and_the_offsets_of_its_state(
    ) {
        let (state, sp) = moving();
        let hinges = HingeState {
            angle: [0.0, 1.0, 0.0, 1.0],
            rate: [0.0; 4],
        };
        let odd = ArmSet::from_flags([true, false, true, false]);
        let even = ArmSet::from_flags([false, true, false, true]);
        for bounds in [FoldingBoundSettings::PAPER, FoldingBoundSettings::EXACT] {
            let mut ctx = probe_context(bounds);
            let h = FRAC_PI_2;
            let check = |st: &mut FlightState<'_, f64, Probe>, cfg: Configuration, held: ArmSet| {
                let calls = st.context().allocator(cfg).unwrap().calls;
                for with_hinges in [false, true] {
                    let out = if with_hinges {
                        st.control_with_hinges(&state, &sp, &hinges)
                    } else {
                        st.control(&state, &sp)
                    };
                    assert_eq!(out.fault, None);
                    let probe = st.context().allocator(cfg).unwrap();
                    let (_, offsets) = probe.last.unwrap();
                    assert_eq!(offsets.held, held, "{} ({cfg})", st.name());
                    assert_eq!(offsets.offsets, st.context().folding_offsets(cfg, &state));
                }
                assert_eq!(
                    st.context().allocator(cfg).unwrap().calls,
                    calls + 2,
                    "{} allocates with {cfg}'s allocator",
                    st.name()
                );
            };
            let mut st = FlightState::start(&mut ctx);
            check(&mut st, Configuration::Unfolded, ArmSet::ALL);
            for (pair, staying) in [
                (Configuration::TwoArmsFolded24, odd),
                (Configuration::TwoArmsFolded13, even),
            ] {
                st = st.fold_two_arms(pair, 0.0, 0.0).unwrap();
                check(&mut st, pair, staying);
                st = st.complete().unwrap();
                check(&mut st, pair, ArmSet::ALL);
                st = st.unfold_two_arms(0.0, 0.0).unwrap();
                check(&mut st, Configuration::Unfolded, staying);
                st = st.complete().unwrap();
            }
            let mut st = ctx.resume([0.0, h, 0.0, h], true).unwrap();
            check(&mut st, Configuration::TwoArmsFolded24Payload, ArmSet::ALL);
            let mut st = st.unfold_two_arms(0.0, 0.0).unwrap();
            check(&mut st, Configuration::Unfolded, odd);
            let mut st = ctx.resume([h; 4], false).unwrap();
            check(&mut st, Configuration::FourArmsFolded, ArmSet::ALL);
        }
    }

    #[test]
    fn every_configuration_flies_its_own_attitude_gains() {
        let (state, mut sp) = moving();
        sp.yaw_rate = 0.0;
        let h = FRAC_PI_2;
        let gains = Configuration::ALL.map(AttitudeGains::<f64>::experimental);
        let expected = |cfg: Configuration, desired: &UnitQuaternion<f64>| {
            let r = crate::control::attitude_error(&state.attitude, desired);
            gains[cfg.index()].torque(&r, &state.angular_velocity_b)
        };
        for mut ctx in contexts() {
            for cfg in Configuration::ALL {
                let angles = cfg.fold_pattern().0.map(|f| if f { h } else { 0.0 });
                let mut st = ctx.resume(angles, cfg.holds_payload()).unwrap();
                let flies = |st: &mut FlightState<'_, f64, ActiveSetAllocator<f64>>, cfg| {
                    let out = st.control(&state, &sp);
                    let tau = Vector3::new(out.request[1], out.request[2], out.request[3]);
                    let own = expected(cfg, &out.desired_attitude);
                    assert!((tau - own).amax() < 1e-12, "{}: {tau} vs {own}", st.name());
                    for other in Configuration::ALL {
                        if gains[other.index()] != gains[cfg.index()] {
                            let theirs = expected(other, &out.desired_attitude);
                            assert!((tau - theirs).amax() > 1e-4, "{cfg} vs {other}");
                        }
                    }
                };
                flies(&mut st, cfg);
                if cfg == Configuration::Unfolded {
                    let mut folding = st
                        .fold_two_arms(Configuration::TwoArmsFolded13, 0.0, 0.0)
                        .unwrap();
                    flies(&mut folding, Configuration::TwoArmsFolded13);
                } else if cfg != Configuration::FourArmsFolded {
                    let mut unfolding = st.unfold_two_arms(0.0, 0.0).unwrap();
                    flies(&mut unfolding, Configuration::Unfolded);
                }
            }
        }
        // The gains differ between the configurations (else the test could not fail).
        assert!(gains[0] != gains[1] && gains[1] != gains[2] && gains[0] != gains[3]);
    }

    #[test]
    fn the_exact_bound_leads_its_offsets_by_the_rate_they_grow_at_over_the_lead_time() {
        let [paper, mut exact] = contexts();
        let (state, sp) = moving();
        let settings = exact.settings();
        // T = h / (1 − e^{−h/τ}) for h = 1 ms, τ = 20 ms: 20.5 ms.
        let lead = 1e-3 / (1.0 - (-1e-3f64 / 0.02).exp());
        assert!((settings.bound_lead_time() - lead).abs() < 1e-15);
        assert!((lead - 0.0205).abs() < 1e-4);
        let (mut led, mut shrinking) = (0, 0);
        for cfg in Configuration::ALL {
            let bounds = exact.model().configuration(cfg).unwrap().folding_bounds;
            let c = |w: &Vector3<f64>| bounds.offsets(w);
            for sign in [1.0, -1.0] {
                let mut s = state;
                s.angular_acceleration_b *= sign;
                // ċ by a central difference along ω̇ (exact for the quadratic c).
                let e = 1e-3;
                let (w, wdot) = (s.angular_velocity_b, s.angular_acceleration_b);
                let rate = (c(&(w + wdot * e)) - c(&(w - wdot * e))) / (2.0 * e);
                let expected = c(&w) + rate.map(|r| r.max(0.0)) * lead;
                let offsets = exact.folding_offsets(cfg, &s);
                assert!(
                    (offsets - expected).amax() < 1e-12,
                    "{cfg}: {offsets} vs {expected}"
                );
                led += (0..4).filter(|i| rate[*i] > 1e-3).count();
                shrinking += (0..4).filter(|i| rate[*i] < -1e-3).count();
                assert_eq!(paper.folding_offsets(cfg, &s), Vector4::zeros());
            }
        }
        assert!(
            led > 4 && shrinking > 4,
            "the lead acts and is cut at 0: {led}, {shrinking}"
        );
        // The cascade allocates under them: the raw thrusts keep G u ⪰ c + T max(ċ, 0).
        let expected = exact.folding_offsets(Configuration::Unfolded, &state);
        let g = exact
            .model()
            .configuration(Configuration::Unfolded)
            .unwrap()
            .folding_bounds
            .thrust_space;
        let out = exact.start().control(&state, &sp);
        let a = out.allocation.unwrap();
        let held = g * a.raw_thrusts - expected;
        assert!(held.min() > -1e-9, "{held}");
        assert!(held.min() < 1e-6, "a folding row is active: {held}");
    }

    #[test]
    fn an_implausible_hinge_measurement_leaves_that_arm_as_allocated() {
        for mut ctx in contexts() {
            let two = ctx
                .start()
                .fold_two_arms::<TwoArms24>(0.0, 0.0)
                .unwrap()
                .complete();
            let mut unfolding = two.unfold_two_arms(0.0, 0.0).unwrap();
            let (state, sp) = hover();
            let free = unfolding.control(&state, &sp);
            let beta = 30f64.to_radians();
            // Arm 2 too fast (or beyond the stops) to be a measurement; arm 4 limited.
            for (angle, rate) in [(beta, -501.0), (beta, 1e30), (2.5, -20.0), (-1.0, -20.0)] {
                let hinges = HingeState {
                    angle: [0.0, angle, 0.0, beta],
                    rate: [0.0, rate, 0.0, -20.0],
                };
                let out = unfolding.control_with_hinges(&state, &sp, &hinges);
                assert_eq!(out.fault, None);
                assert_eq!(out.thrusts[1], free.thrusts[1], "{angle}, {rate}");
                assert_eq!(out.thrusts[3], 0.0, "{angle}, {rate}");
            }
            // At the limits the measurement is used.
            let hinges = HingeState {
                angle: [0.0, beta, 0.0, beta],
                rate: [0.0, -500.0, 0.0, -20.0],
            };
            let out = unfolding.control_with_hinges(&state, &sp, &hinges);
            assert_eq!(out.thrusts[1], 0.0);
        }
    }
}
