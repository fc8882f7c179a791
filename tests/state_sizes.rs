//! The states are small tokens that borrow one context: a transition moves a few words,
//! never the allocators. Sizes on this (64-bit) host; on the Cortex-M4F target (32-bit
//! pointers) the firmware example prints its own.

use hinged_quad::allocation::ActiveSetAllocator;
use hinged_quad::states::{
    FlightContext, FlightState, FoldingFourArms, Sustained, TwoArms24, Unfolded, UnfoldingTwoArms,
};
use std::mem::size_of;

type A32 = ActiveSetAllocator<f32>;

#[test]
fn a_state_is_a_reference_a_yaw_offset_and_at_most_a_clock() {
    // &mut FlightContext (8) + yaw offset (4) + padding.
    assert_eq!(size_of::<Sustained<'static, f32, A32, Unfolded>>(), 16);
    // + the clock.
    assert_eq!(size_of::<FoldingFourArms<'static, f32, A32>>(), 16);
    assert_eq!(
        size_of::<UnfoldingTwoArms<'static, f32, A32, TwoArms24>>(),
        16
    );
    // The run-time wrapper adds its tag.
    assert_eq!(size_of::<FlightState<'static, f32, A32>>(), 24);
    assert_eq!(
        size_of::<FlightState<'static, f64, ActiveSetAllocator<f64>>>(),
        32
    );
}

#[test]
fn the_context_owns_each_configuration_s_allocator_once() {
    // Five active-set allocators in f32, the model and the gains: printed for the record and
    // bounded (the allocators' own size times five, plus the model and settings).
    let ctx = size_of::<FlightContext<f32, A32>>();
    let one = size_of::<A32>();
    let model = size_of::<hinged_quad::VehicleModel<f32>>();
    println!(
        "FlightContext<f32, ActiveSetAllocator<f32>>: {ctx} bytes; one allocator {one} bytes; the model {model} bytes"
    );
    // Five allocators, the model, five gain matrices (72 B each) and the settings: nothing
    // is held twice.
    assert!(
        ctx <= 5 * one + model + 5 * 72 + 256,
        "{ctx} = 5 × {one} + {model} + …"
    );
}
