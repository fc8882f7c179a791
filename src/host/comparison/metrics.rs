//! The comparison's metrics as observers: each sees every control step ([`Step`]) and adds
//! its numbers to the run's summary. They share nothing and know nothing of the simulator or
//! the controller, so each is tested on synthetic steps.
//!
//! | observer | measures |
//! |---|---|
//! | [`Tracking`] | position and yaw error, mean and max, over the tracked steps |
//! | [`BoundActivity`] | the share of control steps with a thrust or folding bound active, per constraint, and reduced |
//! | [`UnintendedHingeMotion`] | arms off the stop their configuration puts them on, outside a change: events, time, largest angle |
//! | [`Transitions`] | each configuration change: when, how long until the arms settled, how far the arms meant to stay moved |

use std::collections::BTreeMap;

use serde::Serialize;

use crate::allocation::{Allocation, ConstraintSet, Status};
use crate::configuration::Configuration;
use crate::simulation::stop_angles;
use crate::states::StateKind;

/// What the observers see of one control step.
#[derive(Clone, Copy, Debug)]
pub struct Step<'a> {
    /// Time, s.
    pub time: f64,
    /// Duration of the step, s.
    pub dt: f64,
    /// The controller's state.
    pub state: StateKind,
    /// Whether this step counts toward the tracking errors (a hovering configuration, no
    /// change under way, following the scenario's reference).
    pub tracked: bool,
    /// `‖p_ref − p‖`, m.
    pub position_error: f64,
    /// `|ψ_ref − ψ|` wrapped, deg.
    pub yaw_error_deg: f64,
    /// Hinge angles, rad.
    pub hinge_angles: [f64; 4],
    /// Whether each arm rests on a stop.
    pub resting: [bool; 4],
    /// The allocation of this step, if the controller allocated.
    pub allocation: Option<&'a Allocation<f64>>,
}

/// Position and yaw error over the tracked steps.
#[derive(Clone, Debug, Default)]
pub struct Tracking {
    position_sum: f64,
    position_max: f64,
    yaw_sum: f64,
    yaw_max: f64,
    steps: usize,
}

impl Tracking {
    /// Adds a step.
    pub fn observe(&mut self, s: &Step) {
        if !s.tracked {
            return;
        }
        self.position_sum += s.position_error;
        self.position_max = self.position_max.max(s.position_error);
        self.yaw_sum += s.yaw_error_deg;
        self.yaw_max = self.yaw_max.max(s.yaw_error_deg);
        self.steps += 1;
    }

    /// `(position mean, position max, yaw mean, yaw max)` (m, m, deg, deg).
    pub fn result(&self) -> (f64, f64, f64, f64) {
        let n = self.steps.max(1) as f64;
        (
            self.position_sum / n,
            self.position_max,
            self.yaw_sum / n,
            self.yaw_max,
        )
    }
}

/// How often the bounds were active, over the steps with an allocation.
#[derive(Clone, Debug, Default)]
pub struct BoundActivity {
    steps: usize,
    thrust: usize,
    folding: usize,
    reduced: usize,
    per_constraint: [usize; ConstraintSet::COUNT],
}

impl BoundActivity {
    /// Adds a step. A clipped thrust (pseudoinverse) sits on its bound, so `active` has it;
    /// a violated folding bound (pseudoinverse) is not active but counts.
    pub fn observe(&mut self, s: &Step) {
        let Some(a) = s.allocation else {
            return;
        };
        self.steps += 1;
        let thrust = !a.active.thrust().is_empty() || !a.clipped().is_empty();
        let folding = !a.active.folding().is_empty() || !a.folding_violated.is_empty();
        self.thrust += thrust as usize;
        self.folding += folding as usize;
        for (k, n) in self.per_constraint.iter_mut().enumerate() {
            let violated = k >= 8 && a.folding_violated.contains(k - 8);
            *n += (a.active.contains(k) || violated) as usize;
        }
        self.reduced += matches!(a.status, Status::Reduced { .. }) as usize;
    }

    fn fraction(&self, n: usize) -> f64 {
        n as f64 / self.steps.max(1) as f64
    }

    /// Share of control steps with a thrust bound active (pinv: clipped).
    pub fn thrust_fraction(&self) -> f64 {
        self.fraction(self.thrust)
    }

    /// Share with a folding bound active (pinv: violated).
    pub fn folding_fraction(&self) -> f64 {
        self.fraction(self.folding)
    }

    /// Share where the request was reduced.
    pub fn reduced_fraction(&self) -> f64 {
        self.fraction(self.reduced)
    }

    /// Share per constraint, by name.
    pub fn per_constraint(&self) -> BTreeMap<&'static str, f64> {
        (0..ConstraintSet::COUNT)
            .map(|k| {
                (
                    ConstraintSet::name(k),
                    self.fraction(self.per_constraint[k]),
                )
            })
            .collect()
    }

    /// Number of steps with an allocation.
    pub fn steps(&self) -> usize {
        self.steps
    }
}

/// Arms that leave the stop their sustained configuration puts them on. An event starts
/// when an arm is more than the tolerance off its stop and lasts until it has rested on the
/// stop again for the settle time (so chatter at the stop is one event). Changes under way
/// (and the ground states) are not judged.
#[derive(Clone, Debug)]
pub struct UnintendedHingeMotion {
    tolerance_rad: f64,
    settle_s: f64,
    /// Per arm: `None` on its stop; `Some(since)` lifted (since: back on the stop since).
    lifted: [Option<Option<f64>>; 4],
    /// Events, total time any arm was off, largest angle (deg).
    pub events: u32,
    /// Total time any arm was off its stop, s.
    pub duration_s: f64,
    /// Largest angle off the stop, deg.
    pub max_deg: f64,
}

impl UnintendedHingeMotion {
    /// An observer with the tolerance (deg) and the settle time (s).
    pub fn new(tolerance_deg: f64, settle_s: f64) -> Self {
        UnintendedHingeMotion {
            tolerance_rad: tolerance_deg.to_radians(),
            settle_s,
            lifted: [None; 4],
            events: 0,
            duration_s: 0.0,
            max_deg: 0.0,
        }
    }

    /// Adds a step.
    pub fn observe(&mut self, s: &Step) {
        let intended = s
            .state
            .configuration()
            .map(|c| stop_angles(c.fold_pattern()));
        let mut any_off = false;
        for i in 0..4 {
            let Some(d) = intended.map(|b| (s.hinge_angles[i] - b[i]).abs()) else {
                self.lifted[i] = None;
                continue;
            };
            match self.lifted[i] {
                None if d > self.tolerance_rad => {
                    self.events += 1;
                    self.lifted[i] = Some(None);
                }
                Some(_) if d > 0.0 => self.lifted[i] = Some(None),
                Some(None) => self.lifted[i] = Some(Some(s.time)),
                Some(Some(since)) if s.time - since >= self.settle_s => self.lifted[i] = None,
                _ => {}
            }
            if self.lifted[i].is_some() && d > 0.0 {
                self.max_deg = self.max_deg.max(d.to_degrees());
                any_off = true;
            }
        }
        if any_off {
            self.duration_s += s.dt;
        }
    }
}

/// A configuration change as flown.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct TransitionRecord {
    /// What was commanded (`fold_two_arms`, `unfold_two_arms`, `fold_four_arms`,
    /// `unfold_four_arms`).
    pub name: &'static str,
    /// When, s.
    pub commanded_at_s: f64,
    /// Time until every arm rested on its new stop, s (`None`: the change ended on its
    /// timeout).
    pub arms_settled_after_s: Option<f64>,
    /// Largest excursion from their stop of the arms that were to stay where they were
    /// (arms 1 and 3 in a two-arms change), deg, during the change.
    pub staying_arms_max_deg: f64,
}

/// Every configuration change: opened when the controller enters a change, closed when it
/// leaves it (the arms settled, or the timeout).
#[derive(Clone, Debug, Default)]
pub struct Transitions {
    open: Option<(usize, [f64; 4], [bool; 4])>,
    /// The changes, in order.
    pub records: Vec<TransitionRecord>,
}

fn change_name(from: Configuration, to: Configuration) -> &'static str {
    match (from, to) {
        (Configuration::Unfolded, Configuration::FourArmsFolded) => "fold_four_arms",
        (Configuration::FourArmsFolded, _) => "unfold_four_arms",
        (Configuration::Unfolded, _) => "fold_two_arms",
        _ => "unfold_two_arms",
    }
}

impl Transitions {
    /// Adds a step.
    pub fn observe(&mut self, s: &Step) {
        match (self.open, s.state.change()) {
            (None, Some((from, to))) => {
                let (a, b) = (from.fold_pattern(), to.fold_pattern());
                self.records.push(TransitionRecord {
                    name: change_name(from, to),
                    commanded_at_s: s.time,
                    arms_settled_after_s: None,
                    staying_arms_max_deg: 0.0,
                });
                self.open = Some((
                    self.records.len() - 1,
                    stop_angles(b),
                    core::array::from_fn(|i| a.is_folded(i) == b.is_folded(i)),
                ));
                self.track(s);
            }
            (Some(_), Some(_)) => self.track(s),
            (Some((k, target, _)), None) => {
                let settled =
                    (0..4).all(|i| s.resting[i] && (s.hinge_angles[i] - target[i]).abs() < 1e-6);
                if settled {
                    let r = &mut self.records[k];
                    r.arms_settled_after_s = Some(s.time - r.commanded_at_s);
                }
                self.open = None;
            }
            (None, None) => {}
        }
    }

    fn track(&mut self, s: &Step) {
        if let Some((k, target, staying)) = self.open {
            let r = &mut self.records[k];
            for i in 0..4 {
                if staying[i] {
                    let d = (s.hinge_angles[i] - target[i]).abs().to_degrees();
                    r.staying_arms_max_deg = r.staying_arms_max_deg.max(d);
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::allocation::{ArmSet, AxisSet, Termination};
    use nalgebra::Vector4;

    fn step(time: f64, state: StateKind, hinge_deg: [f64; 4]) -> Step<'static> {
        Step {
            time,
            dt: 0.001,
            state,
            tracked: state.configuration().is_some(),
            position_error: 0.1,
            yaw_error_deg: 2.0,
            hinge_angles: hinge_deg.map(f64::to_radians),
            resting: hinge_deg.map(|b| b == 0.0 || b == 90.0),
            allocation: None,
        }
    }

    #[test]
    fn tracking_averages_only_the_tracked_steps() {
        let mut t = Tracking::default();
        let mut s = step(0.0, StateKind::Unfolded, [0.0; 4]);
        t.observe(&s);
        s.position_error = 0.3;
        s.yaw_error_deg = 4.0;
        t.observe(&s);
        s.tracked = false;
        s.position_error = 9.0;
        t.observe(&s);
        let (pm, px, ym, yx) = t.result();
        assert!((pm - 0.2).abs() < 1e-15 && px == 0.3 && (ym - 3.0).abs() < 1e-15 && yx == 4.0);
    }

    #[test]
    fn bound_activity_counts_active_rows_and_pinv_violations() {
        let a = Allocation {
            thrusts: Vector4::zeros(),
            raw_thrusts: Vector4::zeros(),
            achieved: Vector4::zeros(),
            shortfall: Vector4::zeros(),
            status: Status::Reduced {
                axes: AxisSet::TAU_Z,
            },
            termination: Termination::ClosedForm,
            iterations: 0,
            active: ConstraintSet::EMPTY.with(9),
            folding_violated: ArmSet::NONE.with(0),
            holding_shortfall: 0.0,
            margin_relaxed: false,
        };
        let mut b = BoundActivity::default();
        let mut s = step(0.0, StateKind::Unfolded, [0.0; 4]);
        s.allocation = Some(&a);
        b.observe(&s);
        s.allocation = None;
        b.observe(&s);
        assert_eq!(b.steps(), 1);
        assert_eq!(
            (
                b.thrust_fraction(),
                b.folding_fraction(),
                b.reduced_fraction()
            ),
            (0.0, 1.0, 1.0)
        );
        let per = b.per_constraint();
        assert_eq!((per["fold1"], per["fold2"], per["fold3"]), (1.0, 1.0, 0.0));
    }

    #[test]
    fn a_lift_with_chatter_is_one_event_and_changes_are_not_judged() {
        let mut h = UnintendedHingeMotion::new(0.01, 0.05);
        let mut t = 0.0;
        let mut feed = |h: &mut UnintendedHingeMotion, state, deg: f64, n: usize| {
            for _ in 0..n {
                h.observe(&step(t, state, [deg, 0.0, 0.0, 0.0]));
                t += 0.001;
            }
        };
        feed(&mut h, StateKind::Unfolded, 0.0, 10);
        feed(&mut h, StateKind::Unfolded, 2.0, 10); // lifted 2°
        feed(&mut h, StateKind::Unfolded, 0.0, 20); // back, < 50 ms
        feed(&mut h, StateKind::Unfolded, 0.5, 5); // chatter: the same event
        feed(&mut h, StateKind::Unfolded, 0.0, 60); // settled
        feed(&mut h, StateKind::FoldingTwoArms24, 40.0, 10); // a change: not judged
        assert_eq!(h.events, 1);
        assert!((h.max_deg - 2.0).abs() < 1e-12);
        assert!((h.duration_s - 0.015).abs() < 1e-9, "{}", h.duration_s);
        feed(&mut h, StateKind::Unfolded, 1.0, 1);
        assert_eq!(h.events, 2);
    }

    #[test]
    fn a_change_is_timed_until_the_arms_settle_and_the_staying_arms_are_watched() {
        let mut tr = Transitions::default();
        tr.observe(&step(1.0, StateKind::Unfolded, [0.0; 4]));
        tr.observe(&step(
            1.001,
            StateKind::UnfoldingTwoArms24,
            [3.0, 80.0, 0.0, 85.0],
        ));
        tr.observe(&step(
            1.2,
            StateKind::UnfoldingTwoArms24,
            [1.5, 10.0, 0.5, 0.0],
        ));
        tr.observe(&step(1.3, StateKind::Unfolded, [0.0; 4]));
        assert_eq!(tr.records.len(), 1);
        let r = &tr.records[0];
        assert_eq!(r.name, "unfold_two_arms");
        assert!((r.arms_settled_after_s.unwrap() - 0.299).abs() < 1e-12);
        assert!((r.staying_arms_max_deg - 3.0).abs() < 1e-12);
        // A change that ends with the arms not on their stops: the timeout.
        tr.observe(&step(2.0, StateKind::FoldingFourArms, [10.0; 4]));
        tr.observe(&step(2.5, StateKind::FourArms, [89.0; 4]));
        assert_eq!(tr.records[1].arms_settled_after_s, None);
        assert_eq!(tr.records[1].name, "fold_four_arms");
    }
}
