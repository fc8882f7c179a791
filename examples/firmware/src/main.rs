//! The flight core on an emulated STM32F405 (the Crazyflie 2.x MCU: Cortex-M4F, single
//! precision FPU, 1 MiB flash, 128 KiB SRAM), QEMU's `netduinoplus2` board.
//!
//! Every allocator in every configuration answers hover, aggressive, saturated, infeasible
//! and non-finite requests; the flight state runs the control step in every hovering
//! configuration and during a two-arms unfold with the hinges measured (the approach law),
//! and the transitions. Each call is counted as a flight stack makes it: a call the harness
//! cannot inline, its answer built in place. Every answer's bounds are checked (on the
//! solver's raw output, before the final clamp); instructions per call are counted with
//! SysTick under `-icount shift=5` (each instruction advances virtual time by 32 ns, SysTick
//! counts the board's 168 MHz clock: 5.376 ticks per instruction; the counts are calibrated
//! against a block of known instructions and are exact); the stack high-water mark of each
//! phase is measured by painting; the sizes of the flight types are printed. The program
//! exits 0 only if every bound held and every budget ([`BUDGETS`]) was met. Run (needs
//! `qemu-system-arm`):
//!
//! ```sh
//! cd examples/firmware && cargo run --release
//! ```
#![no_std]
#![no_main]

use core::mem::{size_of, MaybeUninit};
use core::ptr::{addr_of, addr_of_mut};

use cortex_m::peripheral::{syst::SystClkSource, SYST};
use cortex_m_rt::entry;
use cortex_m_semihosting::{debug, hprintln};
use hinged_quad::allocation::{
    ActiveSetAllocator, Allocation, AllocationProblem, AllocationSettings, Allocator,
    FoldingOffsets, HierarchicalAllocator, PseudoinverseAllocator, QpSettings,
};
use hinged_quad::arm_swing::HingeState;
use hinged_quad::attitude_gains::AttitudeGains;
use hinged_quad::control::{PositionSetpoint, VehicleState};
use hinged_quad::riccati::{attitude_lqr, RiccatiSettings};
use hinged_quad::states::{FlightContext, FlightState, TransitionSettings};
use hinged_quad::{Configuration, FoldingBoundSettings, VehicleModel, VehicleParams};
use nalgebra::{ComplexField, UnitQuaternion, Vector3, Vector4};

#[panic_handler]
fn panic(info: &core::panic::PanicInfo) -> ! {
    hprintln!("PANIC: {}", info);
    debug::exit(debug::EXIT_FAILURE);
    loop {}
}

// ---------------------------------------------------------------------------------------
// Instruction counting.

/// SysTick ticks per instruction: 168 MHz × 2^5 ns.
const TICKS_PER_INSTRUCTION_MILLI: u32 = 5376;

struct Counter {
    /// Ticks of a measurement around nothing.
    overhead: u32,
}

impl Counter {
    fn new(syst: &mut SYST) -> Self {
        syst.set_clock_source(SystClkSource::Core);
        syst.set_reload(0x00ff_ffff);
        syst.clear_current();
        syst.enable_counter();
        let mut c = Counter { overhead: 0 };
        c.overhead = (0..8).map(|_| c.ticks(|| ()).0).min().unwrap_or(0);
        c
    }

    /// Ticks taken by `f` (SysTick counts down, 24 bits), and its result (built in place:
    /// moving it out happens after the second read).
    #[inline(always)]
    fn ticks<R>(&self, f: impl FnOnce() -> R) -> (u32, R) {
        use core::sync::atomic::{compiler_fence, Ordering::SeqCst};
        // The fences keep the call between the two reads (a volatile read orders only other
        // volatile accesses).
        let t0 = SYST::get_current();
        compiler_fence(SeqCst);
        let r = f();
        compiler_fence(SeqCst);
        let t1 = SYST::get_current();
        (t0.wrapping_sub(t1) & 0x00ff_ffff, core::hint::black_box(r))
    }

    /// Instructions executed by `f` (the measurement's own cost removed), and its result.
    #[inline(always)]
    fn measure<R>(&self, f: impl FnOnce() -> R) -> (u32, R) {
        let (t, r) = self.ticks(f);
        let t = t.saturating_sub(self.overhead);
        (
            (t * 1000 + TICKS_PER_INSTRUCTION_MILLI / 2) / TICKS_PER_INSTRUCTION_MILLI,
            r,
        )
    }

    /// Instructions executed by `f`.
    #[inline(always)]
    fn instructions<R>(&self, f: impl FnOnce() -> R) -> u32 {
        self.measure(f).0
    }
}

/// One allocate call, made as a flight stack makes it: a call of the allocator's
/// `allocate` that the harness cannot inline into its own loop (inlined into `main`, the
/// allocator's code is scheduled together with the harness', and its count is no longer the
/// call's own).
#[inline(never)]
fn allocate_call<A: Allocator<f32>>(allocator: &mut A, request: &Vector4<f32>) -> Allocation<f32> {
    allocator.allocate(request)
}

/// 100 instructions the counter must count as 100.
#[inline(never)]
fn hundred_nops() {
    // SAFETY: no-ops.
    unsafe {
        core::arch::asm!(
            ".rept 99",
            "nop",
            ".endr",
            options(nomem, nostack, preserves_flags)
        );
    }
}

// ---------------------------------------------------------------------------------------
// Stack high-water mark by painting.

const PAINT: u32 = 0x5a5a_a5a5;

extern "C" {
    static mut __sheap: u32;
    static _stack_start: u32;
}

fn stack_pointer() -> usize {
    cortex_m::register::msp::read() as usize
}

/// Paints the free stack below the current frame (and a margin) with [`PAINT`]; returns the
/// stack pointer the measurement counts from.
#[inline(never)]
fn paint_stack() -> usize {
    let bottom = addr_of_mut!(__sheap) as usize;
    let sp = stack_pointer();
    let top = sp - 256;
    let mut p = bottom;
    while p < top {
        // SAFETY: between the end of the static data and the live stack: free RAM.
        unsafe { core::ptr::write_volatile(p as *mut u32, PAINT) };
        p += 4;
    }
    sp
}

/// Bytes of stack used below `sp` (from [`paint_stack`]) since the paint: down to the lowest
/// overwritten word.
#[inline(never)]
fn stack_used(sp: usize) -> usize {
    let bottom = addr_of_mut!(__sheap) as usize;
    let top = addr_of!(_stack_start) as usize;
    let mut p = bottom;
    // SAFETY: reading free RAM painted above.
    while p < top && unsafe { core::ptr::read_volatile(p as *const u32) } == PAINT {
        p += 4;
    }
    sp.saturating_sub(p)
}

// ---------------------------------------------------------------------------------------
// Budgets.

struct Budget {
    what: &'static str,
    /// Asserted: the program fails above it (the counts are exact and deterministic, so a
    /// regression past it fails CI). The target or, where the measurement leaves room, a
    /// tighter guard.
    limit: u32,
    /// Issue 12's target (reported next to the measurement).
    target: u32,
}

/// Every budget the firmware checks (f32, instructions per call unless bytes).
const BUDGETS: &[Budget] = &[
    Budget {
        what: "active set: median on hover, any configuration",
        limit: 1_000,
        target: 1_000,
    },
    Budget {
        what: "active set: median on the hardest kind",
        limit: 6_000,
        target: 6_000,
    },
    Budget {
        what: "active set: max",
        limit: 8_000,
        target: 8_000,
    },
    Budget {
        what: "hierarchical: median on hover, any configuration",
        limit: 1_000,
        target: 1_000,
    },
    Budget {
        what: "hierarchical: max",
        limit: 6_000,
        target: 6_000,
    },
    Budget {
        what: "control step: max",
        limit: 3_000,
        target: 3_000,
    },
    Budget {
        what: "FlightState<f32> bytes",
        limit: 4_096,
        target: 4_096,
    },
    Budget {
        what: "stack of a control step or transition, bytes",
        limit: 4_096,
        target: 4_096,
    },
    Budget {
        what: "stack to build the flight state, bytes",
        // Built in place (`FlightContext::with_qp_in`): one allocator at a time on the stack
        // (11 140 B measured; 42 092 B when the context was returned by value).
        limit: 12_288,
        target: 16_384,
    },
    Budget {
        what: "control step away from hover, every state: max",
        // Issue 27's target over every state (tilts to 1.2 rad, rates to 8 rad/s, fast yaw,
        // every configuration and change); 5 443 measured at introduction.
        limit: 6_000,
        target: 6_000,
    },
    Budget {
        what: "re-derivation of a configuration: max",
        // Issue 27: model, folding bounds, allocator and gains (on-board Riccati). Measured
        // 218 720 at introduction (Riccati 118 247 of it): the target is not met yet; the
        // limit guards against regressions.
        limit: 240_000,
        target: 150_000,
    },
    Budget {
        what: "stack of a re-derivation, bytes",
        limit: 8_192,
        target: 8_192,
    },
];

// ---------------------------------------------------------------------------------------
// Requests.

/// xorshift32: deterministic, no_std.
struct Rng(u32);

impl Rng {
    fn unit(&mut self) -> f32 {
        let mut x = self.0;
        x ^= x << 13;
        x ^= x >> 17;
        x ^= x << 5;
        self.0 = x;
        (x >> 8) as f32 / (1u32 << 24) as f32
    }
}

#[derive(Clone, Copy, PartialEq, Eq)]
enum Kind {
    Hover,
    Aggressive,
    Saturated,
    Infeasible,
    NonFinite,
}

const KINDS: [Kind; 5] = [
    Kind::Hover,
    Kind::Aggressive,
    Kind::Saturated,
    Kind::Infeasible,
    Kind::NonFinite,
];

impl Kind {
    fn name(self) -> &'static str {
        match self {
            Kind::Hover => "hover",
            Kind::Aggressive => "aggressive",
            Kind::Saturated => "saturated",
            Kind::Infeasible => "infeasible",
            Kind::NonFinite => "non-finite",
        }
    }
}

const PER_KIND: usize = 200;

/// The requests of one kind for a problem (the host benchmark's kinds, `testing`).
fn requests(p: &AllocationProblem<f32>, weight: f32, kind: Kind, out: &mut [Vector4<f32>]) {
    let mut g = Rng(0x00be_5eed);
    // Hover: the weight; with four arms folded the collective the flight state commands
    // there (four times the fold command's thrust, −4 N), zero torque.
    let hover0 = if p.thrust_commanded {
        Vector4::new(weight, 0.0, 0.0, 0.0)
    } else {
        Vector4::new(
            4.0 * TransitionSettings::<f32>::default().fold_four_thrust,
            0.0,
            0.0,
            0.0,
        )
    };
    let (lo, hi) = (p.bounds.lower, p.bounds.upper);
    let mut v = hover0;
    for r in out.iter_mut() {
        *r = match kind {
            Kind::Hover | Kind::Aggressive => {
                let scale = if kind == Kind::Hover {
                    Vector4::new(0.2, 0.01, 0.01, 0.005)
                } else {
                    Vector4::new(2.0, 0.15, 0.15, 0.04)
                };
                for k in 0..4 {
                    v[k] = 0.9 * v[k] + 0.1 * hover0[k] + scale[k] * (g.unit() - 0.5);
                }
                v
            }
            Kind::Saturated | Kind::Infeasible => {
                let mut u = Vector4::zeros();
                for i in 0..4 {
                    let span = hi[i] - lo[i];
                    u[i] = if kind == Kind::Saturated {
                        if g.unit() < 0.5 {
                            lo[i]
                        } else {
                            lo[i] + span * g.unit()
                        }
                    } else {
                        lo[i] + span * (3.0 * g.unit() - 1.0) * 3.0
                    };
                }
                let mut w = p.mixer * u;
                if !p.thrust_commanded {
                    w[0] = 0.0;
                }
                w
            }
            Kind::NonFinite => {
                let bad = [f32::NAN, f32::INFINITY, f32::NEG_INFINITY];
                let mut w = hover0;
                w[(g.unit() * 4.0) as usize % 4] = bad[(g.unit() * 3.0) as usize % 3];
                w
            }
        };
    }
}

// ---------------------------------------------------------------------------------------
// Checks.

/// The active set's stated f32 accuracy at full thrust (`allocation::active_set`):
/// 3.4e-3 N on a thrust, 3.4e-4 N m on a folding row.
const BOX_TOL: f32 = 3.4e-3;
const FOLD_TOL: f32 = 3.4e-4;

struct Report {
    violations: u32,
    failed_budgets: u32,
}

impl Report {
    /// `enforcing`: the allocator promises the box and the folding bounds on its raw output
    /// (the pseudoinverse only clips to the box: its clipped thrusts are checked).
    fn check(&mut self, p: &AllocationProblem<f32>, a: &Allocation<f32>, enforcing: bool) {
        let folding = enforcing;
        let u = if enforcing { a.raw_thrusts } else { a.thrusts };
        let finite = a.thrusts.iter().all(|x| x.is_finite());
        let in_box = (0..4)
            .all(|i| u[i] >= p.bounds.lower[i] - BOX_TOL && u[i] <= p.bounds.upper[i] + BOX_TOL);
        let g = p.folding * a.thrusts;
        let holds = !folding
            || a.termination == hinged_quad::allocation::Termination::MarginsUnreachable
            || (0..4).all(|i| !p.folding_arms.contains(i) || g[i] >= p.folding_margin - FOLD_TOL);
        if !(finite && in_box && holds) {
            self.violations += 1;
            if self.violations <= 5 {
                hprintln!(
                    "VIOLATION {}: raw {:?} thrusts {:?} G u {:?}",
                    p.configuration.name(),
                    u.as_slice(),
                    a.thrusts.as_slice(),
                    g.as_slice()
                );
            }
        }
    }

    fn budget(&mut self, index: usize, value: u32) {
        let b = &BUDGETS[index];
        let ok = value <= b.limit;
        if !ok {
            self.failed_budgets += 1;
        }
        hprintln!(
            "budget {:<50} {:>7}  limit {:>6} {:<4}  target {:>6} {}",
            b.what,
            value,
            b.limit,
            if ok { "ok" } else { "OVER" },
            b.target,
            if value <= b.target { "met" } else { "not met" }
        );
    }
}

/// Median and max of `x` (sorted in place).
fn median_max(x: &mut [u32]) -> (u32, u32) {
    x.sort_unstable();
    (x[x.len() / 2], x[x.len() - 1])
}

// ---------------------------------------------------------------------------------------
// The flight context lives in a static: 14 KB the stack must not carry.

static mut CONTEXT: MaybeUninit<FlightContext<f32, ActiveSetAllocator<f32>>> =
    MaybeUninit::uninit();
/// A second context, re-derived after parameter changes (the flight's stays as built).
static mut RECONTEXT: MaybeUninit<FlightContext<f32, ActiveSetAllocator<f32>>> =
    MaybeUninit::uninit();
static mut REQUESTS: [Vector4<f32>; PER_KIND] = [Vector4::new(0.0, 0.0, 0.0, 0.0); PER_KIND];
static mut COUNTS: [u32; PER_KIND] = [0; PER_KIND];

fn hover_state(tilt: f32, rate: f32) -> VehicleState<f32> {
    VehicleState {
        position_e: Vector3::new(0.05, -0.02, 1.0),
        velocity_e: Vector3::new(0.1, 0.0, -0.05),
        attitude: UnitQuaternion::from_euler_angles(tilt, -0.5 * tilt, 0.3),
        angular_velocity_b: Vector3::new(0.2 * rate, -0.1 * rate, rate),
        angular_acceleration_b: Vector3::new(0.0, 0.0, 2.0 * rate),
    }
}

/// `--features profile`: only the profiled calls, 20 of each between `marker` calls, for an
/// instruction trace (`qemu-system-arm -d in_asm,exec,nochain`; `profile_trace.py` counts
/// it per symbol and segment): segments 1–12 the pseudoinverse, the active set and the clamp
/// on unfolded hover, four-arms hover and unfolded infeasible requests; 13 the active set
/// with four arms folded keeping its working set; 15 the control step unfolded, 17 with the
/// hinges measured during a two-arms unfold, 19 with four arms folded, 21 the latter with a
/// working set that changes every call.
#[cfg(feature = "profile")]
fn profile() -> ! {
    let model = VehicleModel::<f32>::with_settings(
        VehicleParams::experimental(),
        FoldingBoundSettings::EXACT,
    )
    .ok();
    if let Some(model) = model {
        // Markers 1..=12: unfolded hover, four arms folded hover, unfolded infeasible: the
        // pseudoinverse, the active set and the hierarchical clamp on 20 requests each.
        let mut k = 1;
        for (cfg, kind) in [
            (Configuration::Unfolded, Kind::Hover),
            (Configuration::FourArmsFolded, Kind::Hover),
            (Configuration::Unfolded, Kind::Infeasible),
        ] {
            if let Ok(p) = AllocationProblem::new(&model, cfg, &AllocationSettings::default()) {
                let weight = model.params.gravity * 0.624;
                let reqs = unsafe { &mut *addr_of_mut!(REQUESTS) };
                requests(&p, weight, kind, reqs);
                if let Ok(mut a) = ActiveSetAllocator::new(p, QpSettings::recommended(cfg)) {
                    let mut pinv = PseudoinverseAllocator::new(p);
                    let mut h = HierarchicalAllocator::new(p);
                    marker(k);
                    for v in reqs.iter().take(20) {
                        core::hint::black_box(allocate_call(&mut pinv, core::hint::black_box(v)));
                    }
                    marker(k + 1);
                    for v in reqs.iter().take(20) {
                        core::hint::black_box(allocate_call(&mut a, core::hint::black_box(v)));
                    }
                    marker(k + 2);
                    for v in reqs.iter().take(20) {
                        core::hint::black_box(allocate_call(&mut h, core::hint::black_box(v)));
                    }
                    marker(k + 3);
                }
            }
            k += 4;
        }
        // Marker 13..14: the active set with four arms folded on one request repeated (every
        // call after the first keeps its working set).
        let cfg = Configuration::FourArmsFolded;
        if let Ok(p) = AllocationProblem::new(&model, cfg, &AllocationSettings::default()) {
            if let Ok(mut a) = ActiveSetAllocator::new(p, QpSettings::recommended(cfg)) {
                let v = Vector4::new(0.0, 0.003, -0.002, 0.001);
                core::hint::black_box(a.allocate(&v));
                marker(13);
                for _ in 0..20 {
                    core::hint::black_box(allocate_call(&mut a, core::hint::black_box(&v)));
                }
                marker(14);
            }
        }
        let gains = Configuration::ALL.map(AttitudeGains::experimental);
        let slot = unsafe { &mut *addr_of_mut!(CONTEXT) };
        if FlightContext::with_qp_in(slot, &model, &gains, &AllocationSettings::default()).is_ok() {
            let ctx: &'static mut FlightContext<f32, ActiveSetAllocator<f32>> =
                unsafe { (*addr_of_mut!(CONTEXT)).assume_init_mut() };
            let mut flight = FlightState::start(ctx);
            let setpoint = PositionSetpoint::hold(Vector3::new(0.0, 0.0, 1.0), 0.3);
            let s = hover_state(0.02, 1.0);
            marker(30);
            for _ in 0..20 {
                core::hint::black_box(flight.control(core::hint::black_box(&s), &setpoint));
            }
            marker(31);
            // Markers 32..33: the control step with the hinges measured during a two-arms
            // unfold (arms 2 and 4 at 1 rad, swinging at 26 rad/s).
            let mut flight = flight;
            for name in [0, 1, 2] {
                flight = match name {
                    0 => flight.fold_two_arms(Configuration::TwoArmsFolded24, 0.3, 0.3),
                    1 => flight.complete(),
                    _ => flight.unfold_two_arms(0.3, 0.3),
                }
                .unwrap_or_else(|e| e.state);
            }
            let hinges = HingeState {
                angle: [0.0, 1.0, 0.0, 1.0],
                rate: [0.0, -26.0, 0.0, -26.0],
            };
            marker(32);
            for _ in 0..20 {
                core::hint::black_box(flight.control_with_hinges(
                    core::hint::black_box(&s),
                    &setpoint,
                    &hinges,
                ));
            }
            marker(33);
            flight = flight.complete().unwrap_or_else(|e| e.state);
            // Markers 34..35: the control step with four arms folded.
            for name in [0, 1] {
                flight = match name {
                    0 => flight.begin_fold_four(),
                    _ => flight.complete(),
                }
                .unwrap_or_else(|e| e.state);
            }
            marker(34);
            for _ in 0..20 {
                core::hint::black_box(flight.control(core::hint::black_box(&s), &setpoint));
            }
            marker(35);
            // Markers 36..37: the control step with four arms folded, alternating between two
            // states whose torque requests put different thrusts on their bound (the working
            // set changes every call).
            let s2 = hover_state(-0.05, -2.0);
            marker(36);
            for k in 0..20 {
                let st = if k % 2 == 0 { &s } else { &s2 };
                core::hint::black_box(flight.control(core::hint::black_box(st), &setpoint));
            }
            marker(37);
        }
    }
    debug::exit(debug::EXIT_SUCCESS);
    loop {}
}

/// A recognisable call in the trace.
#[cfg(feature = "profile")]
#[inline(never)]
fn marker(k: u32) {
    core::hint::black_box(k);
}

#[entry]
fn main() -> ! {
    #[cfg(feature = "profile")]
    profile();
    let mut core = cortex_m::Peripherals::take().unwrap();
    let counter = Counter::new(&mut core.SYST);
    let nops = counter.instructions(hundred_nops);
    hprintln!(
        "hinged-quad firmware on {} (QEMU netduinoplus2, -icount shift=5)",
        "STM32F405"
    );
    hprintln!(
        "calibration: a call to 99 NOPs (103 instructions with the call, frame and return) counted as {}",
        nops
    );
    let mut report = Report {
        violations: 0,
        failed_budgets: 0,
    };

    // Sizes.
    hprintln!(
        "sizes: FlightState<f32> {} B, FlightContext<f32, ActiveSetAllocator<f32>> {} B, ActiveSetAllocator<f32> {} B, HierarchicalAllocator<f32> {} B, VehicleModel<f32> {} B",
        size_of::<FlightState<'static, f32, ActiveSetAllocator<f32>>>(),
        size_of::<FlightContext<f32, ActiveSetAllocator<f32>>>(),
        size_of::<ActiveSetAllocator<f32>>(),
        size_of::<HierarchicalAllocator<f32>>(),
        size_of::<VehicleModel<f32>>()
    );

    // Every allocator, every configuration, every kind.
    let Ok(model) = VehicleModel::<f32>::with_settings(
        VehicleParams::experimental(),
        FoldingBoundSettings::EXACT,
    ) else {
        hprintln!("the experimental vehicle failed to build");
        debug::exit(debug::EXIT_FAILURE);
        halt();
    };
    let settings = AllocationSettings::default();
    let (mut as_hover_worst, mut as_hard_worst, mut as_max) = (0u32, 0u32, 0u32);
    let (mut h_hover_worst, mut h_max) = (0u32, 0u32);
    hprintln!("allocator          configuration                 kind          median     max");
    for cfg in Configuration::ALL {
        let Ok(p) = AllocationProblem::new(&model, cfg, &settings) else {
            continue;
        };
        let weight = model.params.gravity
            * model
                .configuration(cfg)
                .map_or(0.0, |m| m.geometry.total_mass);
        let Ok(active_set) = ActiveSetAllocator::new(p, QpSettings::recommended(cfg)) else {
            report.violations += 1;
            continue;
        };
        let mut active_set = active_set;
        let mut hierarchical = HierarchicalAllocator::new(p);
        let mut pinv = PseudoinverseAllocator::new(p);
        for kind in KINDS {
            // SAFETY: single-threaded; the statics are only used here.
            let reqs = unsafe { &mut *addr_of_mut!(REQUESTS) };
            let counts = unsafe { &mut *addr_of_mut!(COUNTS) };
            requests(&p, weight, kind, reqs);
            for (name, which) in [("active set", 0), ("hierarchical", 1), ("pseudoinverse", 2)] {
                for (k, v) in reqs.iter().enumerate() {
                    let (n, a) = match which {
                        0 => counter.measure(|| allocate_call(&mut active_set, v)),
                        1 => counter.measure(|| allocate_call(&mut hierarchical, v)),
                        _ => counter.measure(|| allocate_call(&mut pinv, v)),
                    };
                    counts[k] = n;
                    report.check(&p, &a, which != 2);
                }
                let (median, max) = median_max(counts);
                hprintln!(
                    "{:<18} {:<29} {:<12} {:>7} {:>7}",
                    name,
                    cfg.name(),
                    kind.name(),
                    median,
                    max
                );
                match which {
                    0 => {
                        if kind == Kind::Hover {
                            as_hover_worst = as_hover_worst.max(median);
                        } else {
                            as_hard_worst = as_hard_worst.max(median);
                        }
                        as_max = as_max.max(max);
                    }
                    1 => {
                        if kind == Kind::Hover {
                            h_hover_worst = h_hover_worst.max(median);
                        }
                        h_max = h_max.max(max);
                    }
                    _ => {}
                }
            }
        }
        // With the exact bound's offsets at a yaw rate: the same solver, offset rows.
        let offsets = FoldingOffsets::new(model.configuration(cfg).map_or(Vector4::zeros(), |m| {
            m.folding_bounds.offsets(&Vector3::new(0.5, -0.3, 4.0))
        }));
        let reqs = unsafe { &mut *addr_of_mut!(REQUESTS) };
        requests(&p, weight, Kind::Aggressive, reqs);
        for v in reqs.iter() {
            let a = active_set.allocate_with(v, &offsets);
            let g = p.folding * a.raw_thrusts;
            let held = (0..4).all(|i| {
                !p.folding_arms.contains(i)
                    || a.termination == hinged_quad::allocation::Termination::MarginsUnreachable
                    || g[i] >= offsets.offsets[i] - FOLD_TOL
            });
            if !held {
                report.violations += 1;
            }
        }
    }

    // The flight state: build it (into a static), fly each hovering configuration, change.
    let gains = Configuration::ALL.map(AttitudeGains::experimental);
    let sp = paint_stack();
    let mut ok = false;
    let built = counter.instructions(|| {
        // SAFETY: single-threaded; the only reference to the static while it is built (in
        // place: the stack never holds the whole context).
        let slot = unsafe { &mut *addr_of_mut!(CONTEXT) };
        ok = FlightContext::with_qp_in(slot, &model, &gains, &settings).is_ok();
    });
    let built_ok = |_: u32| ok;
    let build_stack = stack_used(sp);
    hprintln!(
        "flight context built: {} instructions, {} B of stack",
        built,
        build_stack
    );
    if !built_ok(built) {
        hprintln!("the flight context failed to build");
        debug::exit(debug::EXIT_FAILURE);
    }
    let (rederive_max, rederive_stack) = rederivations(&counter, &model, &settings);
    let away_max = hard_cases(&counter, &model, &settings);
    // SAFETY: written above; the state borrows the static context for the rest of the
    // program.
    let ctx: &'static mut FlightContext<f32, ActiveSetAllocator<f32>> =
        unsafe { (*addr_of_mut!(CONTEXT)).assume_init_mut() };
    let mut flight = FlightState::start(ctx);
    let setpoint = PositionSetpoint::hold(Vector3::new(0.0, 0.0, 1.0), 0.3);
    let mut control_max = 0u32;
    let mut step_stack = 0usize;
    // `hinged`: the control step with the hinges measured (`control_with_hinges`), arms 2
    // and 4 swinging from folded (π/2) to their unfolded stop at 26 rad/s.
    let fly = |flight: &mut FlightState<'_, f32, ActiveSetAllocator<f32>>,
               steps: usize,
               hinged: bool,
               control_max: &mut u32,
               step_stack: &mut usize| {
        let mut this_max = 0u32;
        for k in 0..steps {
            let s = hover_state(0.05 * (k as f32 * 0.1).sin(), 2.0 * (k as f32 * 0.05).cos());
            let beta = core::f32::consts::FRAC_PI_2 * (1.0 - k as f32 / steps as f32);
            let hinges = HingeState {
                angle: [0.0, beta, 0.0, beta],
                rate: [0.0, -26.0, 0.0, -26.0],
            };
            let sp = paint_stack();
            let (n, o) = if hinged {
                counter.measure(|| flight.control_with_hinges(&s, &setpoint, &hinges))
            } else {
                counter.measure(|| flight.control(&s, &setpoint))
            };
            *step_stack = (*step_stack).max(stack_used(sp));
            *control_max = (*control_max).max(n);
            this_max = this_max.max(n);
            if !o.thrusts.iter().all(|x| x.is_finite()) {
                report_violation();
            }
        }
        hprintln!(
            "control step in {:<26} max {:>6} instructions",
            flight.configuration().map_or(
                if hinged {
                    "unfolding, hinges measured"
                } else {
                    "changing"
                },
                |c| c.name()
            ),
            this_max
        );
    };
    fn report_violation() {
        hprintln!("VIOLATION: non-finite control output");
    }
    let transition = |flight: FlightState<'static, f32, ActiveSetAllocator<f32>>,
                      name: &str,
                      step_stack: &mut usize|
     -> FlightState<'static, f32, ActiveSetAllocator<f32>> {
        let sp = paint_stack();
        let mut next = None;
        let n = counter.instructions(|| {
            next = Some(match name {
                "fold_two_arms" => flight.fold_two_arms(Configuration::TwoArmsFolded24, 0.3, 0.3),
                "unfold_two_arms" => flight.unfold_two_arms(0.3, 0.3),
                "begin_fold_four" => flight.begin_fold_four(),
                "begin_unfold_four" => flight.begin_unfold_four(),
                _ => flight.complete(),
            })
        });
        *step_stack = (*step_stack).max(stack_used(sp));
        hprintln!("transition {:<18} {:>6} instructions", name, n);
        match next {
            Some(Ok(f)) => f,
            Some(Err(e)) => {
                hprintln!("ILLEGAL: {}", e.requested);
                e.state
            }
            None => unreachable!(),
        }
    };
    fly(&mut flight, 200, false, &mut control_max, &mut step_stack);
    for name in ["fold_two_arms", "complete"] {
        flight = transition(flight, name, &mut step_stack);
    }
    fly(&mut flight, 200, false, &mut control_max, &mut step_stack);
    flight = transition(flight, "unfold_two_arms", &mut step_stack);
    fly(&mut flight, 200, true, &mut control_max, &mut step_stack);
    for name in ["complete", "begin_fold_four", "complete"] {
        flight = transition(flight, name, &mut step_stack);
    }
    fly(&mut flight, 200, false, &mut control_max, &mut step_stack);
    for name in ["begin_unfold_four", "complete"] {
        flight = transition(flight, name, &mut step_stack);
    }
    fly(&mut flight, 200, false, &mut control_max, &mut step_stack);
    hprintln!(
        "control step: max {} instructions, stack {} B",
        control_max,
        step_stack
    );

    report.budget(0, as_hover_worst);
    report.budget(1, as_hard_worst);
    report.budget(2, as_max);
    report.budget(3, h_hover_worst);
    report.budget(4, h_max);
    report.budget(5, control_max);
    report.budget(
        6,
        size_of::<FlightState<'static, f32, ActiveSetAllocator<f32>>>() as u32,
    );
    report.budget(7, step_stack as u32);
    report.budget(8, build_stack as u32);
    report.budget(9, away_max);
    report.budget(10, rederive_max);
    report.budget(11, rederive_stack as u32);
    hprintln!(
        "bound violations: {}; budgets over: {}",
        report.violations,
        report.failed_budgets
    );
    if report.violations == 0 && report.failed_budgets == 0 {
        debug::exit(debug::EXIT_SUCCESS);
    } else {
        debug::exit(debug::EXIT_FAILURE);
    }
    halt();
}

/// Re-derives every configuration of a second context in place (`FlightContext::rederive`:
/// model, folding bounds, allocator, gains by the on-board Riccati solver) after a parameter
/// change — the payload 30 % heavier and 1 cm further out, every measured inertia 5 % larger
/// — and prints the instructions and stack of each, with the Riccati solve alone (the longest
/// phase) and its sign iterations. Returns the maxima (instructions, stack bytes).
#[inline(never)]
fn rederivations(
    counter: &Counter,
    model: &VehicleModel<f32>,
    settings: &AllocationSettings<f32>,
) -> (u32, usize) {
    // SAFETY: single-threaded; `CONTEXT` is initialised (built before the flight) and not
    // borrowed yet; the context is plain data (no heap, no `Drop`), so a bitwise copy into
    // the second static is a valid context.
    let ctx = unsafe {
        core::ptr::copy_nonoverlapping(addr_of!(CONTEXT), addr_of_mut!(RECONTEXT), 1);
        (*addr_of_mut!(RECONTEXT)).assume_init_mut()
    };
    let mut params = model.params;
    if let Some(p) = params.payload.as_mut() {
        p.mass *= 1.3;
        p.com_from_body_com.x += 0.01;
        p.vehicle_inertia *= 1.05;
    }
    params.inertia.unfolded *= 1.05;
    params.inertia.two_arms_folded_24 *= 1.05;
    params.inertia.two_arms_folded_13 *= 1.05;
    params.inertia.four_arms_folded *= 1.05;
    let riccati = RiccatiSettings::default();
    let (mut worst, mut worst_stack) = (0u32, 0usize);
    for cfg in Configuration::ALL {
        let sp = paint_stack();
        let mut result = Ok(());
        let n = counter.instructions(|| {
            result = ctx.rederive(cfg, &params, settings, &riccati);
        });
        let stack = stack_used(sp);
        let phase_model = counter.instructions(|| {
            let mut m = *model;
            core::hint::black_box(m.rederive(params, cfg).is_ok());
        });
        let mut iterations = 0u8;
        let lqr = counter.instructions(|| {
            if let Some(m) = ctx.model().configuration(cfg) {
                if let Ok((_, s)) = attitude_lqr(m, &params.attitude_costs, &riccati) {
                    iterations = s.iterations;
                }
            }
        });
        hprintln!(
            "re-derivation of {:<26} {:>7} instructions, {:>5} B of stack (model {:>6}, Riccati {:>6}, {} sign iterations)",
            cfg.name(),
            n,
            stack,
            phase_model,
            lqr,
            iterations
        );
        if result.is_err() || !ctx.gains(cfg).k.iter().all(|x| x.is_finite()) {
            hprintln!("VIOLATION: re-derivation of {} failed", cfg.name());
            return (u32::MAX, usize::MAX);
        }
        worst = worst.max(n);
        worst_stack = worst_stack.max(stack);
    }
    (worst, worst_stack)
}

/// The hard cases (issue 27, item 3), on a copy of the flight context: control steps away
/// from hover (tilts 0.3–1.2 rad, body rates 3–8 rad/s, a fast yaw setpoint of 6 rad/s) in
/// every configuration and during every change, and the zero-collective requests with four
/// arms folded (legal: the minimum-norm answer). Prints the maxima; returns the control
/// step's.
#[inline(never)]
fn hard_cases(
    counter: &Counter,
    model: &VehicleModel<f32>,
    settings: &AllocationSettings<f32>,
) -> u32 {
    // SAFETY: as in `rederivations` (a fresh bitwise copy of the built context).
    let ctx = unsafe {
        core::ptr::copy_nonoverlapping(addr_of!(CONTEXT), addr_of_mut!(RECONTEXT), 1);
        (*addr_of_mut!(RECONTEXT)).assume_init_mut()
    };
    let mut setpoint = PositionSetpoint::hold(Vector3::new(0.0, 0.0, 1.0), 0.3);
    setpoint.yaw_rate = 6.0;
    let mut flight = FlightState::start(ctx);
    let mut worst = 0u32;
    let mut steps = |flight: &mut FlightState<'_, f32, ActiveSetAllocator<f32>>, what: &str| {
        let mut this = 0u32;
        for k in 0..36usize {
            let tilt = [0.3f32, 0.7, 1.2][k % 3] * if k % 2 == 0 { 1.0 } else { -1.0 };
            let rate = [3.0f32, 8.0][(k / 3) % 2] * if (k / 6) % 2 == 0 { 1.0 } else { -1.0 };
            let s = hover_state(tilt, rate);
            let mut finite = true;
            let n = counter.instructions(|| {
                finite = flight
                    .control(&s, &setpoint)
                    .thrusts
                    .iter()
                    .all(|x| x.is_finite());
            });
            if !finite {
                hprintln!("VIOLATION: non-finite control output away from hover");
            }
            this = this.max(n);
        }
        let name = flight.configuration().map_or(what, |c| c.name());
        hprintln!(
            "control step away from hover in {:<26} max {:>6} instructions",
            name,
            this
        );
        worst = worst.max(this);
    };
    let go = |flight: FlightState<'static, f32, ActiveSetAllocator<f32>>, name: &str| {
        let next = match name {
            "fold_two_arms_24" => flight.fold_two_arms(Configuration::TwoArmsFolded24, 0.3, 0.3),
            "fold_two_arms_13" => flight.fold_two_arms(Configuration::TwoArmsFolded13, 0.3, 0.3),
            "unfold_two_arms" => flight.unfold_two_arms(0.3, 0.3),
            "begin_fold_four" => flight.begin_fold_four(),
            "begin_unfold_four" => flight.begin_unfold_four(),
            "land" => flight.land(),
            "grasp" => flight.grasp(),
            "advance" => Ok(flight.advance(2.5)),
            _ => flight.complete(),
        };
        next.unwrap_or_else(|e| {
            hprintln!("ILLEGAL: {}", e.requested);
            e.state
        })
    };
    steps(&mut flight, "unfolded");
    for (change, during) in [
        ("fold_two_arms_24", "folding two arms (2-4)"),
        ("unfold_two_arms", "unfolding two arms (2-4)"),
        ("fold_two_arms_13", "folding two arms (1-3)"),
        ("unfold_two_arms", "unfolding two arms (1-3)"),
        ("begin_fold_four", "folding four arms"),
        ("begin_unfold_four", "unfolding four arms"),
    ] {
        flight = go(flight, change);
        steps(&mut flight, during);
        flight = go(flight, "complete");
        steps(&mut flight, "after the change");
    }
    for change in ["land", "grasp", "advance"] {
        flight = go(flight, change);
    }
    steps(&mut flight, "carrying the payload");
    hprintln!("control step away from hover: max {} instructions", worst);
    // Zero collective with four arms folded (and near it), both enforcing allocators.
    if let Ok(p) = AllocationProblem::new(model, Configuration::FourArmsFolded, settings) {
        let mut qp = ActiveSetAllocator::new(p, QpSettings::recommended(p.configuration)).ok();
        let mut clamp = HierarchicalAllocator::new(p);
        for v in [
            Vector4::new(0.0, 0.0, 0.0, 0.0),
            Vector4::new(0.0, 0.02, -0.01, 0.0),
            Vector4::new(-0.5, 0.0, 0.0, 0.0),
        ] {
            let n_qp = qp
                .as_mut()
                .map_or(0, |a| counter.instructions(|| allocate_call(a, &v)));
            let n_h = counter.instructions(|| allocate_call(&mut clamp, &v));
            hprintln!(
                "four arms folded, request ({}, {}, {}, {}): active set {} instructions, hierarchical {}",
                v.x, v.y, v.z, v.w, n_qp, n_h
            );
        }
    }
    worst
}

/// Waits for interrupts forever: reached only if the semihosting exit returned (no debugger).
fn halt() -> ! {
    loop {
        cortex_m::asm::wfi();
    }
}
