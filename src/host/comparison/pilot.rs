//! The pilot: flies a [`Scenario`]'s script through the library's [`FlightState`]. It
//! commands the scenario's configuration changes as the state's own transitions (an illegal
//! one is an error, never dropped), completes a change when the simulator's arms have
//! settled on their new stops, holds the four-arms configuration for the scripted time, and
//! gives the controller its setpoint (the reference with its yaw feed-forward, or a hold
//! point after the vertical gap).

use nalgebra::Vector3;

use crate::allocation::Allocator;
use crate::control::{yaw_of, PositionSetpoint};
use crate::scenario::{Action, Scenario, GAP_RECOVERY};
use crate::simulation::{stop_angles, Simulator};
use crate::states::{FlightState, StateKind};

/// A scripted action the controller's state does not allow.
#[derive(Clone, Debug, PartialEq)]
pub struct IllegalAction {
    /// When, s.
    pub time: f64,
    /// The state it was asked in.
    pub state: &'static str,
    /// The transition.
    pub action: &'static str,
}

/// The scenario's script, as flown.
#[derive(Clone, Debug)]
pub struct Pilot {
    scenario: Scenario,
    /// Actions still to come, the next one last.
    actions: Vec<(f64, Action)>,
    /// Time with four arms folded before unfolding again, s.
    four_arms_hold: Option<f64>,
    /// When the four-arms configuration was reached, s.
    four_arms_since: Option<f64>,
    /// After the gap: hold this point.
    hold_point: Option<Vector3<f64>>,
    /// When the run ends, s.
    end_time: f64,
    /// Feed the reference's yaw rate and acceleration forward.
    yaw_feedforward: bool,
}

/// Whether every arm rests on the stops of `to`.
fn settled(sim: &Simulator, to: crate::Configuration) -> bool {
    let target = stop_angles(to.fold_pattern());
    (0..4).all(|i| sim.resting_on_stop(i) && (sim.state.hinge_angle[i] - target[i]).abs() < 1e-6)
}

impl Pilot {
    /// The pilot of `scenario`.
    pub fn new(scenario: Scenario, yaw_feedforward: bool) -> Self {
        let mut actions = scenario.actions();
        actions.reverse();
        Pilot {
            scenario,
            actions,
            four_arms_hold: None,
            four_arms_since: None,
            hold_point: None,
            end_time: scenario.duration(),
            yaw_feedforward,
        }
    }

    /// When the run ends, s (the gap's end moves to [`GAP_RECOVERY`] after the unfold).
    pub fn end_time(&self) -> f64 {
        self.end_time
    }

    /// Whether the vehicle flies the scenario's reference (not a hold point).
    pub fn follows_reference(&self) -> bool {
        self.hold_point.is_none()
    }

    /// Applies what is due at `t` (of step `h`): the scripted changes, completing a change
    /// whose arms have settled, the four-arms hold.
    pub fn fly<'c, A: Allocator<f64>>(
        &mut self,
        mut flight: FlightState<'c, f64, A>,
        t: f64,
        h: f64,
        sim: &Simulator,
    ) -> Result<FlightState<'c, f64, A>, (FlightState<'c, f64, A>, IllegalAction)> {
        let illegal = |e: crate::states::IllegalTransition<'c, f64, A>, action| {
            let state = e.state.name();
            (
                e.state,
                IllegalAction {
                    time: t,
                    state,
                    action,
                },
            )
        };
        while let Some(&(at, action)) = self.actions.last() {
            if t + 0.5 * h < at {
                break;
            }
            self.actions.pop();
            let yaw_now = yaw_of(&sim.state.attitude);
            let ref_yaw = self.scenario.reference(t).yaw;
            flight = match action {
                Action::FoldTwoArms(c) => flight
                    .fold_two_arms(c, yaw_now, ref_yaw)
                    .map_err(|e| illegal(e, "fold_two_arms"))?,
                Action::UnfoldTwoArms => flight
                    .unfold_two_arms(yaw_now, ref_yaw)
                    .map_err(|e| illegal(e, "unfold_two_arms"))?,
                Action::FoldFourArmsAndBack { hold } => {
                    self.four_arms_hold = Some(hold);
                    flight
                        .begin_fold_four()
                        .map_err(|e| illegal(e, "begin_fold_four"))?
                }
            };
        }
        if let Some((_, to)) = flight.kind().change() {
            if settled(sim, to) {
                let unfolding_four = flight.kind() == StateKind::UnfoldingFourArms;
                let two_arms = matches!(
                    flight.kind(),
                    StateKind::UnfoldingTwoArms24
                        | StateKind::UnfoldingTwoArms13
                        | StateKind::UnfoldingTwoArms24Payload
                );
                flight = if two_arms {
                    let yaw_now = yaw_of(&sim.state.attitude);
                    let ref_yaw = self.scenario.reference(t).yaw;
                    flight
                        .complete_rebased(yaw_now, ref_yaw)
                        .map_err(|e| illegal(e, "complete_rebased"))?
                } else {
                    flight.complete().map_err(|e| illegal(e, "complete"))?
                };
                if unfolding_four {
                    // The gap: stop where the arms are unfolded again.
                    self.hold_point = Some(sim.vehicle_state().position_e);
                    self.end_time = t + GAP_RECOVERY;
                }
            }
        }
        match flight.kind() {
            StateKind::FourArms => {
                let since = *self.four_arms_since.get_or_insert(t);
                if self.four_arms_hold.is_some_and(|hold| t - since >= hold) {
                    self.four_arms_hold = None;
                    flight = flight
                        .begin_unfold_four()
                        .map_err(|e| illegal(e, "begin_unfold_four"))?;
                }
            }
            _ => self.four_arms_since = None,
        }
        Ok(flight)
    }

    /// The setpoint at `t`: the scenario's reference with its yaw rate and acceleration fed
    /// forward (when enabled, and not with four arms folded or changing), or the hold point.
    pub fn setpoint(&self, t: f64, state: StateKind) -> PositionSetpoint<f64> {
        let r = self.scenario.reference(t);
        if let Some(p) = self.hold_point {
            return PositionSetpoint::hold(p, r.yaw);
        }
        let four_arms = matches!(
            state,
            StateKind::FourArms | StateKind::FoldingFourArms | StateKind::UnfoldingFourArms
        );
        if self.yaw_feedforward && !four_arms {
            let (rate, acc) = self.scenario.yaw_rate_and_acceleration(t);
            PositionSetpoint {
                yaw_rate: rate,
                yaw_acceleration: acc,
                ..r
            }
        } else {
            r
        }
    }
}
