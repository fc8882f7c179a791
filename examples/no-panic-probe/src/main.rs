//! Link-time proof that no panic path is reachable from the flight entry points.
//!
//! The panic handler calls `a_panic_path_is_reachable`, a symbol no object defines: if any
//! code this program can reach could panic (a bounds check, an `unwrap`, an `assert!`, an
//! arithmetic overflow check), the linker keeps the handler and fails on the undefined
//! symbol. The program reaches, with inputs the optimiser cannot see through (volatile
//! reads): the set-up of the model, of every allocator in every configuration and of the
//! flight context (by value and built in place); `allocate` of the pseudoinverse, the hierarchical clamp and the active set
//! (with and without folding offsets); the control step of the run-time flight state (with
//! and without measured hinges); the on-board re-derivation of a configuration (model,
//! bounds, allocator, gains by the Riccati solver) and the Riccati solver in `f64`; and
//! every transition. Built for `thumbv7em-none-eabihf` (Cortex-M4F) by `.ci/run`:
//!
//! ```sh
//! cd examples/no-panic-probe && cargo build --release
//! ```
#![no_std]
#![no_main]
// `--features hot-path` links only the per-tick entry points; the set-up drivers stay unused.
#![cfg_attr(feature = "hot-path", allow(dead_code, unused_imports))]

use core::mem::MaybeUninit;
use core::ptr::{addr_of, addr_of_mut, read_volatile, write_volatile};

use cortex_m_rt::entry;
use hinged_quad::allocation::{
    ActiveSetAllocator, AllocationProblem, AllocationSettings, Allocator, AnyAllocator,
    FoldingOffsets, HierarchicalAllocator, Method, PseudoinverseAllocator, QpSettings,
};
use hinged_quad::arm_swing::HingeState;
use hinged_quad::attitude_gains::AttitudeGains;
use hinged_quad::control::{PositionSetpoint, VehicleState};
use hinged_quad::riccati::{solve_attitude_riccati, RiccatiSettings};
use hinged_quad::states::{ControllerSettings, FlightContext, FlightState};
use hinged_quad::{
    Configuration, FoldingBoundSettings, InertiaSource, VehicleModel, VehicleParams,
};
use nalgebra::{Matrix3, UnitQuaternion, Vector3, Vector4};

#[panic_handler]
fn panic(_: &core::panic::PanicInfo) -> ! {
    extern "C" {
        fn a_panic_path_is_reachable() -> !;
    }
    // SAFETY: never defined: the program links only if no panic path is reachable.
    #[cfg(not(feature = "find-panics"))]
    unsafe {
        a_panic_path_is_reachable()
    }
    #[cfg(feature = "find-panics")]
    loop {}
}

/// Inputs the optimiser cannot know (read volatile).
static mut INPUT: [f32; 16] = [0.0; 16];
/// Outputs it must compute (written volatile).
static mut OUTPUT: [f32; 8] = [0.0; 8];

fn input(k: usize) -> f32 {
    // SAFETY: a plain static read through a raw pointer; single-threaded program.
    unsafe { read_volatile(addr_of!(INPUT).cast::<f32>().add(k % 16)) }
}

fn output(k: usize, x: f32) {
    // SAFETY: as above.
    unsafe { write_volatile(addr_of_mut!(OUTPUT).cast::<f32>().add(k % 8), x) }
}

fn request() -> Vector4<f32> {
    Vector4::new(input(0), input(1), input(2), input(3))
}

fn offsets() -> FoldingOffsets<f32> {
    FoldingOffsets::new(Vector4::new(input(4), input(5), input(6), input(7)))
}

fn state() -> VehicleState<f32> {
    VehicleState {
        position_e: Vector3::new(input(8), input(9), input(10)),
        velocity_e: Vector3::new(input(11), input(12), input(13)),
        attitude: UnitQuaternion::from_euler_angles(input(14), input(15), input(0)),
        angular_velocity_b: Vector3::new(input(1), input(2), input(3)),
        angular_acceleration_b: Vector3::new(input(4), input(5), input(6)),
    }
}

fn setpoint() -> PositionSetpoint<f32> {
    let mut sp = PositionSetpoint::hold(Vector3::new(input(4), input(5), input(6)), input(7));
    sp.yaw_rate = input(8);
    sp.yaw_acceleration = input(9);
    sp
}

fn report(a: &hinged_quad::allocation::Allocation<f32>) {
    for i in 0..4 {
        output(i, a.thrusts[i]);
    }
    output(4, f32::from(a.iterations));
}

fn allocators(model: &VehicleModel<f32>) {
    let settings = AllocationSettings {
        idle_margin: input(10),
        folding_margin: input(11),
        relax_unreachable_margins: input(12) > 0.0,
    };
    for cfg in Configuration::ALL {
        let Ok(problem) = AllocationProblem::new(model, cfg, &settings) else {
            continue;
        };
        let mut pinv = PseudoinverseAllocator::new(problem);
        let mut clamp = HierarchicalAllocator::new(problem);
        report(&pinv.allocate(&request()));
        report(&clamp.allocate(&request()));
        report(&clamp.allocate_with(&request(), &offsets()));
        if let Ok(mut qp) = ActiveSetAllocator::new(problem, QpSettings::recommended(cfg)) {
            report(&qp.allocate(&request()));
            report(&qp.allocate_with(&request(), &offsets()));
        }
        if let Ok(mut any) =
            AnyAllocator::new(Method::Hierarchical, problem, QpSettings::recommended(cfg))
        {
            report(&any.allocate(&request()));
        }
    }
}

/// One of the transitions (`pick` modulo 10; an illegal one leaves the state), or time
/// passing.
fn transition(
    flight: FlightState<'_, f32, ActiveSetAllocator<f32>>,
    pick: u32,
) -> FlightState<'_, f32, ActiveSetAllocator<f32>> {
    let cfg = if input(13) > 0.0 {
        Configuration::TwoArmsFolded24
    } else {
        Configuration::TwoArmsFolded13
    };
    match pick % 10 {
        0 => flight
            .fold_two_arms(cfg, input(14), input(15))
            .unwrap_or_else(|e| e.state),
        1 => flight
            .unfold_two_arms(input(14), input(15))
            .unwrap_or_else(|e| e.state),
        2 => flight.begin_fold_four().unwrap_or_else(|e| e.state),
        3 => flight.begin_unfold_four().unwrap_or_else(|e| e.state),
        4 if input(10) > 0.0 => flight
            .complete_rebased(input(14), input(15))
            .unwrap_or_else(|e| e.state),
        4 => flight.complete().unwrap_or_else(|e| e.state),
        5 => flight.land().unwrap_or_else(|e| e.state),
        6 => flight.take_off().unwrap_or_else(|e| e.state),
        7 => flight.grasp().unwrap_or_else(|e| e.state),
        _ => flight.advance(input(0)),
    }
}

/// One control step, with measured hinges or without, its thrusts written out.
fn control_step(flight: &mut FlightState<'_, f32, ActiveSetAllocator<f32>>) {
    let out = if input(11) > 0.0 {
        let hinges = HingeState {
            angle: [input(1), input(2), input(3), input(4)],
            rate: [input(5), input(6), input(7), input(8)],
        };
        flight.control_with_hinges(&state(), &setpoint(), &hinges)
    } else {
        flight.control(&state(), &setpoint())
    };
    for i in 0..4 {
        output(i, out.thrusts[i]);
    }
}

fn fly(model: VehicleModel<f32>) {
    let gains = Configuration::ALL.map(AttitudeGains::experimental);
    let settings = ControllerSettings::for_vehicle(&model);
    let Ok(mut ctx) = FlightContext::new(model, gains, settings, |cfg, m| {
        ActiveSetAllocator::new(
            AllocationProblem::new(m, cfg, &AllocationSettings::default())?,
            QpSettings::recommended(cfg),
        )
    }) else {
        return;
    };
    rederive(&mut ctx);
    let mut flight = FlightState::start(&mut ctx);
    for step in 0..64u32 {
        control_step(&mut flight);
        flight = transition(flight, (input(12) as u32).wrapping_add(step));
    }
    output(7, flight.yaw_offset());
}

/// The on-board re-derivation of a configuration after a parameter change (model, bounds,
/// allocator, gains by the Riccati solver), and the Riccati solver alone in `f64`, on
/// unknown inputs.
fn rederive(ctx: &mut FlightContext<f32, ActiveSetAllocator<f32>>) {
    let mut params = ctx.model().params;
    if let Some(p) = params.payload.as_mut() {
        p.mass = input(1);
        p.com_from_body_com.x = input(2);
    }
    params.inertia.unfolded[(0, 1)] = input(3);
    params.attitude_costs.yaw = input(4);
    let cfg = Configuration::ALL[(input(5) as usize) % 5];
    let ok = ctx
        .rederive(
            cfg,
            &params,
            &AllocationSettings::default(),
            &RiccatiSettings::default(),
        )
        .is_ok();
    output(6, if ok { 1.0 } else { 0.0 });
    let j = Matrix3::from_fn(|i, k| f64::from(input(i * 3 + k)));
    let q = [0, 1, 2, 3, 4, 5].map(|i| f64::from(input(6 + i)));
    let r = Matrix3::from_fn(|i, k| f64::from(input(i + k + 9)));
    if let Ok(s) = solve_attitude_riccati(&j, &q, &r, &RiccatiSettings::default()) {
        output(7, s.k[(0, 0)] as f32);
    }
}

#[cfg(not(feature = "hot-path"))]
#[entry]
fn main() -> ! {
    let mut params = VehicleParams::<f32>::experimental();
    params.arm_mass = input(0).max(0.01);
    // The paper's bound and the exact locked-arm bound (c(ω), derived inertias).
    if let Ok(model) = VehicleModel::new(params) {
        allocators(&model);
        in_place(&model);
        fly(model);
    }
    params.inertia.source = InertiaSource::Derived;
    if let Ok(model) = VehicleModel::with_settings(params, FoldingBoundSettings::EXACT) {
        fly(model);
    }
    if let Ok(again) = ctx_resume() {
        output(6, again);
    }
    loop {
        cortex_m_rt_free_spin();
    }
}

/// `--features hot-path`: only the per-tick entry points, on objects behind pointers the
/// optimiser cannot see (null at run time: the program is only linked), so that its text is
/// the code of `allocate` (the pseudoinverse, the hierarchical clamp, the active set, with and
/// without offsets) and of the control step in every configuration (with and without
/// measured hinges), with every transition (the full probe's). `.ci/run` checks its size
/// against issue 12's 64 KB (and links it with the same unlinkable panic handler).
#[cfg(feature = "hot-path")]
#[entry]
fn main() -> ! {
    let ctx: *mut FlightContext<f32, ActiveSetAllocator<f32>> =
        core::hint::black_box(core::ptr::null_mut());
    let qp: *mut ActiveSetAllocator<f32> = core::hint::black_box(core::ptr::null_mut());
    let clamp: *mut HierarchicalAllocator<f32> = core::hint::black_box(core::ptr::null_mut());
    let pinv: *mut PseudoinverseAllocator<f32> = core::hint::black_box(core::ptr::null_mut());
    // SAFETY: `as_mut` of a null pointer is `None`; nothing is dereferenced at run time.
    unsafe {
        if let Some(a) = qp.as_mut() {
            report(&a.allocate(&request()));
            report(&a.allocate_with(&request(), &offsets()));
        }
        if let Some(a) = clamp.as_mut() {
            report(&a.allocate(&request()));
            report(&a.allocate_with(&request(), &offsets()));
        }
        if let Some(a) = pinv.as_mut() {
            report(&a.allocate(&request()));
            report(&a.allocate_with(&request(), &offsets()));
        }
        if let Some(ctx) = ctx.as_mut() {
            if let Ok(flight) = ctx.resume([input(0), input(1), input(2), input(3)], input(4) > 0.0)
            {
                hot_loop(flight);
            }
        }
    }
    loop {
        cortex_m_rt_free_spin();
    }
}

/// The flight loop of `--features hot-path`: control (with and without hinges) and the
/// transitions, in whatever configuration the state is.
#[cfg(feature = "hot-path")]
fn hot_loop(mut flight: FlightState<'_, f32, ActiveSetAllocator<f32>>) {
    loop {
        control_step(&mut flight);
        flight = transition(flight, input(12) as u32);
    }
}

static mut SLOT: MaybeUninit<FlightContext<f32, ActiveSetAllocator<f32>>> = MaybeUninit::uninit();

/// The context built in place (`with_qp_in`), then one control step.
fn in_place(model: &VehicleModel<f32>) {
    let gains = Configuration::ALL.map(AttitudeGains::experimental);
    // SAFETY: single-threaded; the only reference to the static.
    let slot = unsafe { &mut *addr_of_mut!(SLOT) };
    if let Ok(ctx) = FlightContext::with_qp_in(slot, model, &gains, &AllocationSettings::default())
    {
        output(
            5,
            FlightState::start(ctx)
                .control(&state(), &setpoint())
                .thrusts[1],
        );
    }
}

fn ctx_resume() -> Result<f32, ()> {
    let Ok(model) = VehicleModel::new(VehicleParams::<f32>::experimental()) else {
        return Err(());
    };
    let gains = Configuration::ALL.map(AttitudeGains::experimental);
    let mut ctx =
        FlightContext::with_qp(model, gains, &AllocationSettings::default()).map_err(|_| ())?;
    let mut flight = ctx
        .resume([input(0), input(1), input(2), input(3)], input(4) > 0.0)
        .map_err(|_| ())?;
    Ok(flight.control(&state(), &setpoint()).thrusts[0])
}

#[inline(never)]
fn cortex_m_rt_free_spin() {
    // SAFETY: a volatile read keeps the loop from being optimised into UB-free nothing.
    let _ = input(0);
}
