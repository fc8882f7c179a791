//! Hostile flights through the run-time wrapper `FlightState`: random sequences of
//! transitions (legal and not, with yaws that are now and then NaN, ±∞, ±MAX or huge),
//! clock steps and control steps whose inputs are now and then hostile
//! (`hinged_quad::testing::FlightOp`), in `f64` and `f32`, with the paper's and the exact
//! bound, on the active set and the hierarchical clamp. Every step keeps the invariants of
//! `testing::check_flight_step`: no panic, every internal number finite (the yaw offset in
//! `[−π, π]`, the clock), a transition refused exactly when it does not exist or a yaw is
//! not valid (and then nothing changes), and every control step either controls attitude or
//! reports a fault — exactly when an input is unusable. Issue 23 found 1 249 steps of a
//! 200 000-step random run flying with attitude control off and no fault (a NaN yaw at a
//! transition made the yaw offset NaN).

use hinged_quad::allocation::{
    AllocationProblem, AllocationSettings, Allocator, AnyAllocator, Method, QpSettings,
};
use hinged_quad::attitude_gains::AttitudeGains;
use hinged_quad::scalar::Real;
use hinged_quad::states::{FlightContext, FlightState, StateKind};
use hinged_quad::testing::{check_flight_step, flight_ops, FlightOp, RequestGenerator};
use hinged_quad::{Configuration, FoldingBoundSettings, VehicleModel, VehicleParams};
use proptest::prelude::*;

/// The flight context of `method` on the experimental vehicle with `bounds`.
fn context<T: Real>(
    method: Method,
    bounds: FoldingBoundSettings,
) -> FlightContext<T, AnyAllocator<T>> {
    let params = VehicleParams::<f64>::experimental().cast::<T>();
    let model = VehicleModel::with_settings(params, bounds).unwrap();
    let gains = Configuration::ALL.map(AttitudeGains::experimental);
    let settings = hinged_quad::states::ControllerSettings::for_vehicle(&model);
    FlightContext::new(model, gains, settings, |cfg, m| {
        AnyAllocator::new(
            method,
            AllocationProblem::new(m, cfg, &AllocationSettings::default())?,
            QpSettings::recommended(cfg),
        )
    })
    .unwrap()
}

/// What a flight went through.
#[derive(Debug, Default)]
struct Tally {
    steps: u64,
    controlled: u64,
    faults: u64,
    refused: u64,
    kinds: std::collections::BTreeSet<&'static str>,
}

/// Flies `ops` from the start, checking every step.
fn fly<T: Real, A: Allocator<T>>(
    ctx: &mut FlightContext<T, A>,
    ops: impl Iterator<Item = FlightOp>,
    tally: &mut Tally,
) -> Result<(), String> {
    let mut st = FlightState::start(ctx);
    for (n, op) in ops.enumerate() {
        let before = (st.kind(), st.yaw_offset(), st.elapsed());
        let step = op.apply(st);
        check_flight_step(before, &op, &step)
            .map_err(|e| format!("step {n} ({:?}): {e}", before.0))?;
        tally.steps += 1;
        tally.refused += u64::from(step.refused.is_some());
        if let Some(out) = &step.output {
            tally.faults += u64::from(out.fault.is_some());
            tally.controlled += u64::from(out.allocation.is_some());
        }
        st = step.flight;
        tally.kinds.insert(st.kind().name());
    }
    Ok(())
}

fn fly_all(ops: &[FlightOp], tally: &mut Tally) -> Result<(), String> {
    let (paper, exact) = (FoldingBoundSettings::PAPER, FoldingBoundSettings::EXACT);
    fly(
        &mut context::<f64>(Method::QpActiveSet, paper),
        ops.iter().copied(),
        tally,
    )?;
    fly(
        &mut context::<f32>(Method::QpActiveSet, exact),
        ops.iter().copied(),
        tally,
    )?;
    fly(
        &mut context::<f32>(Method::Hierarchical, exact),
        ops.iter().copied(),
        tally,
    )
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    #[test]
    fn no_hostile_flight_leaves_a_number_non_finite_or_attitude_control_off_unreported(
        ops in flight_ops(96),
    ) {
        fly_all(&ops, &mut Tally::default()).map_err(TestCaseError::fail)?;
    }
}

#[test]
fn the_random_flights_reach_every_state_and_both_outcomes() {
    // The strategy's own reach (else the property above could pass vacuously): 20 000
    // steps from fixed seeds visit every state, control most steps and fault some.
    let mut tally = Tally::default();
    let mut g = RequestGenerator::new(23);
    for _ in 0..100 {
        let ops: Vec<FlightOp> = (0..200).map(|_| FlightOp::draw(&mut g)).collect();
        fly(
            &mut context::<f32>(Method::QpActiveSet, FoldingBoundSettings::EXACT),
            ops.into_iter(),
            &mut tally,
        )
        .unwrap();
    }
    assert_eq!(
        tally.kinds.len(),
        StateKind::Grasping as usize + 1,
        "{tally:?}"
    );
    assert!(
        tally.controlled > 3_000 && tally.faults > 2_000 && tally.refused > 1_000,
        "{tally:?}"
    );
}

/// The long run: 10⁶ steps (in flights of 1 000 from fresh starts), each flown by every
/// context of `fly_all`.
#[test]
#[ignore]
fn a_million_hostile_steps_keep_every_invariant() {
    let started = std::time::Instant::now();
    let mut tally = Tally::default();
    let mut g = RequestGenerator::new(0x23_2300);
    for _ in 0..1_000 {
        let ops: Vec<FlightOp> = (0..1_000).map(|_| FlightOp::draw(&mut g)).collect();
        fly_all(&ops, &mut tally).unwrap();
    }
    println!(
        "{} steps ({} controlled, {} faults, {} transitions refused) in {:.1} s",
        tally.steps,
        tally.controlled,
        tally.faults,
        tally.refused,
        started.elapsed().as_secs_f64()
    );
    assert!(tally.steps >= 3_000_000);
}
