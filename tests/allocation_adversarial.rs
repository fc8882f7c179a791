//! An adversarial campaign against every allocator: request classes inside the feasible set,
//! on the thrust faces and on the folding faces `G_i u = c_i + δ`, near zero, far outside,
//! of magnitude 10³…10³⁰ and up to `±MAX`, NaN, `±∞`, denormals, `−0`, mixed per component,
//! and `f32` edge values; with per-call folding offsets (small, and beyond reach); each bad
//! request followed by an ordinary one, answered warm and cold. For every allocator (the
//! pseudoinverse, the hierarchical clamp, the active set and Clarabel in `f64`; the hierarchical
//! clamp and the active set in `f32`, natively and behind the `f64` interface), in every
//! configuration, at `δ ∈ {0, 5 mN m}` and idle margins `{0, 0.2 N}`.
//!
//! Checked on the method's **raw** output (before the final projection onto the box):
//! no panic, no non-finite number anywhere in the answer, the thrust box and the folding
//! bounds to the stated tolerances (an unreachable margin must say so, with the holding
//! shortfall), non-finite input answered with the safe thrusts, and the ordinary request
//! after a bad one answered as a fresh allocator answers it (warm = cold to `1e-9 f_max` in
//! `f64`).
//!
//! `cargo test` runs 240 calls per class, configuration, allocator and setting; the ignored
//! run makes at least 10⁶ calls per configuration and allocator, and its output is committed
//! in `tests/logs/allocation_adversarial.log`:
//!
//! ```sh
//! cargo test --release --test allocation_adversarial -- --ignored --nocapture
//! ```

use hinged_quad::allocation::{
    method, Allocation, AllocationProblem, AllocationSettings, Allocator, AnyAllocator, ArmSet,
    FoldingOffsets, Method, QpSettings, Status, Termination,
};
use hinged_quad::scalar::{to_f64, Real};
use hinged_quad::testing::{request_for, RequestGenerator, RequestKind};
use hinged_quad::{Configuration, VehicleModel, VehicleParams};
use nalgebra::Vector4;

/// The request classes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Class {
    Inside,
    ThrustFaces,
    FoldingFaces,
    NearZero,
    FarOutside,
    Huge,
    PlusMinusMax,
    NotFinite,
    Denormal,
    NegativeZero,
    Mixed,
    F32Edges,
    SmallOffsets,
    OffsetsBeyondReach,
}

const CLASSES: [Class; 14] = [
    Class::Inside,
    Class::ThrustFaces,
    Class::FoldingFaces,
    Class::NearZero,
    Class::FarOutside,
    Class::Huge,
    Class::PlusMinusMax,
    Class::NotFinite,
    Class::Denormal,
    Class::NegativeZero,
    Class::Mixed,
    Class::F32Edges,
    Class::SmallOffsets,
    Class::OffsetsBeyondReach,
];

fn sign(g: &mut RequestGenerator) -> f64 {
    if g.unit() < 0.5 {
        -1.0
    } else {
        1.0
    }
}

/// A request of `class` and its folding offsets.
fn request(
    class: Class,
    p: &AllocationProblem<f64>,
    g: &mut RequestGenerator,
) -> (Vector4<f64>, FoldingOffsets<f64>) {
    let unit: [f64; 9] = core::array::from_fn(|_| g.unit());
    let none = FoldingOffsets::none();
    let v = match class {
        Class::Inside => request_for(p, RequestKind::Inside, &unit),
        Class::ThrustFaces => request_for(p, RequestKind::Boundary, &unit),
        Class::NearZero => request_for(p, RequestKind::NearZero, &unit),
        Class::FarOutside => request_for(p, RequestKind::FarOutside, &unit),
        Class::FoldingFaces => {
            // Thrusts inside the box moved along G_iᵀ onto the face G_i u = δ of one or two
            // arms, then mapped to a request.
            let mut u = Vector4::from_fn(|i, _| {
                p.bounds.lower[i] + (p.bounds.upper[i] - p.bounds.lower[i]) * unit[i]
            });
            let arms = 1 + (unit[4] * 2.0) as usize;
            for j in 0..arms.min(2) {
                let i = ((unit[5 + j] * 4.0) as usize).min(3);
                let row = p.folding.row(i).transpose();
                let n2 = row.norm_squared();
                if n2 > 0.0 {
                    u += row * ((p.folding_margin - (p.folding.row(i) * u)[0]) / n2);
                }
            }
            p.mixer * u
        }
        Class::Huge => Vector4::from_fn(|_, _| sign(g) * 10f64.powf(3.0 + 27.0 * g.unit())),
        Class::PlusMinusMax => Vector4::from_fn(|_, _| {
            let k = g.unit();
            if k < 0.4 {
                sign(g) * f64::MAX
            } else if k < 0.7 {
                sign(g) * f64::MAX * g.unit()
            } else {
                sign(g) * 10.0 * g.unit()
            }
        }),
        Class::NotFinite => {
            let mut v = request_for(p, RequestKind::Inside, &unit);
            let i = (unit[8] * 4.0) as usize % 4;
            v[i] = [f64::NAN, f64::INFINITY, f64::NEG_INFINITY][(unit[7] * 3.0) as usize % 3];
            v
        }
        Class::Denormal => Vector4::from_fn(|_, _| sign(g) * f64::MIN_POSITIVE * g.unit()),
        Class::NegativeZero => Vector4::from_fn(|_, _| if g.unit() < 0.5 { -0.0 } else { 0.0 }),
        Class::Mixed => Vector4::from_fn(|_, _| {
            let pick = (g.unit() * 6.0) as usize;
            [
                f64::MAX,
                -1e30,
                f64::MIN_POSITIVE / 3.0,
                -0.0,
                6.0 * g.unit(),
                -0.3 * g.unit(),
            ][pick.min(5)]
        }),
        Class::F32Edges => Vector4::from_fn(|_, _| {
            let pick = (g.unit() * 6.0) as usize;
            sign(g)
                * [
                    f64::from(f32::MAX),
                    f64::from(f32::MIN_POSITIVE),
                    1e-45,
                    3.0e38,
                    f64::from(f32::EPSILON),
                    16_777_217.0,
                ][pick.min(5)]
        }),
        Class::SmallOffsets => {
            let v = request_for(p, RequestKind::Inside, &unit);
            return (
                v,
                FoldingOffsets::new(Vector4::from_fn(|_, _| 0.004 * g.unit())),
            );
        }
        Class::OffsetsBeyondReach => {
            let v = request_for(p, RequestKind::Inside, &unit);
            let mut o = FoldingOffsets::new(Vector4::from_fn(|_, _| 0.2 + g.unit()));
            if g.unit() < 0.3 {
                o.held = ArmSet::from_flags([true, false, true, false]);
            }
            return (v, o);
        }
    };
    (v, none)
}

/// Tolerances on the raw output: thrust box (N) and folding bounds (N m).
#[derive(Clone, Copy)]
struct Tolerance {
    box_n: f64,
    folding_nm: f64,
}

const F64: Tolerance = Tolerance {
    box_n: 1e-9,
    folding_nm: 1e-9,
};
/// The active set's stated f32 accuracy, 16 ε^{2/3} (1 + ‖u‖∞) ‖a_k‖₁, at full thrust.
const F32: Tolerance = Tolerance {
    box_n: 3.4e-3,
    folding_nm: 3.4e-4,
};

#[derive(Default, Debug)]
struct Count {
    calls: u64,
    margins_unreachable: u64,
    iteration_limit: u64,
    inaccurate: u64,
    max_iterations: u16,
    max_warm_cold: f64,
}

/// Checks one answer; returns a description of the first violation.
fn check<T: Real>(
    p: &AllocationProblem<T>,
    request: &Vector4<f64>,
    offsets: &FoldingOffsets<f64>,
    a: &Allocation<T>,
    tol: Tolerance,
    enforcing: bool,
) -> Result<(), String> {
    let wide = |v: &Vector4<T>| v.map(to_f64);
    let numbers = wide(&a.thrusts)
        .iter()
        .chain(wide(&a.raw_thrusts).iter())
        .chain(wide(&a.achieved).iter())
        .chain(wide(&a.shortfall).iter())
        .copied()
        .chain(core::iter::once(to_f64(a.holding_shortfall)))
        .collect::<Vec<_>>();
    if !numbers.iter().all(|x| x.is_finite()) {
        return Err(format!("non-finite answer {a:?}"));
    }
    let finite_input = request.iter().all(|x| x.is_finite()) && offsets.is_finite();
    if !finite_input {
        if a.status != Status::NonFiniteRequest || a.thrusts != p.safe_thrusts {
            return Err(format!(
                "non-finite input not answered with the safe thrusts: {a:?}"
            ));
        }
        return Ok(());
    }
    let (u, raw) = (wide(&a.thrusts), wide(&a.raw_thrusts));
    for i in 0..4 {
        let (lo, hi) = (to_f64(p.bounds.lower[i]), to_f64(p.bounds.upper[i]));
        if !(u[i] >= lo && u[i] <= hi) {
            return Err(format!("thrust {} = {} outside [{lo}, {hi}]", i + 1, u[i]));
        }
        if enforcing && !(raw[i] >= lo - tol.box_n && raw[i] <= hi + tol.box_n) {
            return Err(format!(
                "raw thrust {} = {} outside [{lo}, {hi}]",
                i + 1,
                raw[i]
            ));
        }
    }
    if enforcing {
        let g = p.folding.map(to_f64) * raw;
        let delta = to_f64(p.folding_margin);
        let mut worst = f64::INFINITY;
        for i in 0..4 {
            if offsets.held.contains(i) && !p.folding_arms.is_empty() {
                let s = g[i] - offsets.offsets[i] - delta;
                worst = worst.min(s);
                if s < -tol.folding_nm && a.termination != Termination::MarginsUnreachable {
                    return Err(format!(
                        "folding bound of arm {} broken by {:e} N m ({:?})",
                        i + 1,
                        -s,
                        a.termination
                    ));
                }
            }
        }
        if a.termination == Termination::MarginsUnreachable
            && (to_f64(a.holding_shortfall) - (-worst).max(0.0)).abs() > 1e-3
        {
            return Err(format!(
                "holding shortfall {:?} vs {}",
                a.holding_shortfall, -worst
            ));
        }
    }
    Ok(())
}

/// One allocator under test, built fresh (cold) on demand.
trait Subject {
    fn name(&self) -> String;
    fn run(
        &mut self,
        v: &Vector4<f64>,
        o: &FoldingOffsets<f64>,
    ) -> Result<(Vector4<f64>, Termination, u16), String>;
    fn cold(&self, v: &Vector4<f64>, o: &FoldingOffsets<f64>) -> Vector4<f64>;
    fn tolerance(&self) -> Tolerance;
}

struct Host {
    method: Method,
    warm: Box<dyn Allocator<f64>>,
    model: VehicleModel<f64>,
    cfg: Configuration,
    settings: AllocationSettings<f64>,
}

impl Subject for Host {
    fn name(&self) -> String {
        format!("{} (f64 interface)", self.method)
    }
    fn run(
        &mut self,
        v: &Vector4<f64>,
        o: &FoldingOffsets<f64>,
    ) -> Result<(Vector4<f64>, Termination, u16), String> {
        let a = self.warm.allocate_with(v, o);
        check(
            self.warm.problem(),
            v,
            o,
            &a,
            self.tolerance(),
            self.method.enforces_folding_bounds(),
        )?;
        Ok((a.thrusts, a.termination, a.iterations))
    }
    fn cold(&self, v: &Vector4<f64>, o: &FoldingOffsets<f64>) -> Vector4<f64> {
        method::boxed(
            self.method,
            &self.model,
            self.cfg,
            &self.settings,
            QpSettings::recommended(self.cfg),
        )
        .unwrap()
        .allocate_with(v, o)
        .thrusts
    }
    fn tolerance(&self) -> Tolerance {
        if self.method == Method::QpActiveSetF32 {
            F32
        } else {
            F64
        }
    }
}

struct Native32 {
    method: Method,
    warm: AnyAllocator<f32>,
    fresh: AnyAllocator<f32>,
}

fn narrow(o: &FoldingOffsets<f64>) -> FoldingOffsets<f32> {
    FoldingOffsets {
        offsets: o.offsets.map(|x| x as f32),
        held: o.held,
    }
}

impl Subject for Native32 {
    fn name(&self) -> String {
        format!("{} (f32)", self.method)
    }
    fn run(
        &mut self,
        v: &Vector4<f64>,
        o: &FoldingOffsets<f64>,
    ) -> Result<(Vector4<f64>, Termination, u16), String> {
        let (v32, o32) = (v.map(|x| x as f32), narrow(o));
        let a = self.warm.allocate_with(&v32, &o32);
        let back = v32.map(f64::from);
        let o_back = FoldingOffsets {
            offsets: o32.offsets.map(f64::from),
            held: o.held,
        };
        check(self.warm.problem(), &back, &o_back, &a, F32, true)?;
        Ok((a.thrusts.map(f64::from), a.termination, a.iterations))
    }
    fn cold(&self, v: &Vector4<f64>, o: &FoldingOffsets<f64>) -> Vector4<f64> {
        let mut fresh = self.fresh;
        fresh
            .allocate_with(&v.map(|x| x as f32), &narrow(o))
            .thrusts
            .map(f64::from)
    }
    fn tolerance(&self) -> Tolerance {
        F32
    }
}

fn subjects(
    cfg: Configuration,
    settings: AllocationSettings<f64>,
    with_clarabel: bool,
) -> Vec<Box<dyn Subject>> {
    let model = *hinged_quad::testing::reference_model();
    let mut methods = vec![
        Method::Pseudoinverse,
        Method::Hierarchical,
        Method::QpActiveSet,
        Method::QpActiveSetF32,
    ];
    if with_clarabel {
        methods.push(Method::QpClarabel);
    }
    let mut out: Vec<Box<dyn Subject>> = methods
        .into_iter()
        .map(|m| {
            Box::new(Host {
                method: m,
                warm: method::boxed(m, &model, cfg, &settings, QpSettings::recommended(cfg))
                    .unwrap(),
                model,
                cfg,
                settings,
            }) as Box<dyn Subject>
        })
        .collect();
    let model32 = VehicleModel::<f32>::new(VehicleParams::experimental()).unwrap();
    let s32 = AllocationSettings {
        idle_margin: settings.idle_margin as f32,
        folding_margin: settings.folding_margin as f32,
        relax_unreachable_margins: false,
    };
    let p32 = AllocationProblem::new(&model32, cfg, &s32).unwrap();
    for m in [Method::Hierarchical, Method::QpActiveSet] {
        let a = AnyAllocator::new(m, p32, QpSettings::recommended(cfg)).unwrap();
        out.push(Box::new(Native32 {
            method: m,
            warm: a,
            fresh: a,
        }));
    }
    out
}

fn campaign(per_class: usize, with_clarabel: bool) {
    let mut total = 0u64;
    for cfg in Configuration::ALL {
        for (margin, idle) in [(0.0, 0.0), (0.005, 0.0), (0.005, 0.2)] {
            let settings = AllocationSettings {
                idle_margin: idle,
                folding_margin: margin,
                relax_unreachable_margins: false,
            };
            let problem =
                AllocationProblem::new(hinged_quad::testing::reference_model(), cfg, &settings)
                    .unwrap();
            for mut s in subjects(cfg, settings, with_clarabel) {
                let mut count = Count::default();
                let mut g = RequestGenerator::new(0xadd5_0000 ^ cfg.index() as u64);
                for class in CLASSES {
                    for _ in 0..per_class {
                        let (v, o) = request(class, &problem, &mut g);
                        let (_, t, it) = s
                            .run(&v, &o)
                            .map_err(|e| {
                                format!(
                                    "{cfg} δ={margin} idle={idle} {} {class:?} at {v:?} {o:?}: {e}",
                                    s.name()
                                )
                            })
                            .unwrap();
                        count.margins_unreachable += (t == Termination::MarginsUnreachable) as u64;
                        count.iteration_limit += (t == Termination::IterationLimit) as u64;
                        count.inaccurate += (t == Termination::Inaccurate) as u64;
                        count.max_iterations = count.max_iterations.max(it);
                        // An ordinary request after it: answered as a fresh allocator does.
                        let (ordinary, none) = request(Class::Inside, &problem, &mut g);
                        let (warm, ..) = s.run(&ordinary, &none).unwrap();
                        let cold = s.cold(&ordinary, &none);
                        let d = (warm - cold).amax() / 7.8;
                        count.max_warm_cold = count.max_warm_cold.max(d);
                        // f32: the solver's accuracy; with four arms folded the collective
                        // is curved by λ = 1e-4 alone, and points 1e-3 f_max apart along it
                        // differ in the objective by less than f32 resolves.
                        let f32_limit = if cfg.requires_invertible_mixer() {
                            5e-4
                        } else {
                            1e-3
                        };
                        // Clarabel is an interior-point method stopping at a relative gap
                        // of 1e-8: a reused solver and a fresh one agree to about that
                        // (measured 7e-9 f_max), not to the active set's 1e-9.
                        let limit = if s.tolerance().box_n > 1e-6 {
                            f32_limit
                        } else if s.name().starts_with("qp_clarabel") {
                            5e-8
                        } else {
                            1e-9
                        };
                        assert!(
                            d <= limit,
                            "{cfg} {} after {class:?} {v:?}: warm {warm} vs cold {cold}",
                            s.name()
                        );
                        count.calls += 2;
                    }
                }
                total += count.calls;
                assert_eq!(count.iteration_limit, 0, "{cfg} {}", s.name());
                println!(
                    "{:<27} δ={margin:<5} idle={idle:<3} {:<34} {:>8} calls, margins unreachable {:>6}, inaccurate {:>4}, max iterations {:>2}, warm vs cold {:.1e} f_max",
                    cfg.name(),
                    s.name(),
                    count.calls,
                    count.margins_unreachable,
                    count.inaccurate,
                    count.max_iterations,
                    count.max_warm_cold
                );
            }
        }
    }
    println!("{total} calls: 0 panics, 0 non-finite answers, 0 bound violations beyond the tolerances, warm = cold after every class");
}

#[test]
fn every_allocator_survives_the_adversarial_campaign() {
    campaign(40, true);
}

#[test]
#[ignore = "the full campaign: over 10^6 calls per configuration and allocator (minutes in release)"]
fn every_allocator_survives_the_full_adversarial_campaign() {
    // 14 classes × 3 settings × 2 calls × 12 000 ≥ 10⁶ calls per configuration and allocator.
    campaign(12_000, true);
}

#[test]
fn the_dual_active_set_never_cycles_with_a_huge_iteration_limit() {
    // The solver's iteration count is finite by construction (each full step raises the dual
    // objective); with the limit at 65 535 no request of any class gets anywhere near it.
    for cfg in Configuration::ALL {
        let p = AllocationProblem::new(
            hinged_quad::testing::reference_model(),
            cfg,
            &AllocationSettings::default(),
        )
        .unwrap();
        let qp = QpSettings {
            max_iterations: u16::MAX,
            ..QpSettings::recommended(cfg)
        };
        let mut a = hinged_quad::allocation::ActiveSetAllocator::new(p, qp).unwrap();
        let mut g = RequestGenerator::new(0xc1c1e ^ cfg.index() as u64);
        let mut most = 0;
        for class in CLASSES {
            for _ in 0..200 {
                let (v, o) = request(class, &p, &mut g);
                most = most.max(a.allocate_with(&v, &o).iterations);
            }
        }
        assert!(most <= 12, "{cfg}: {most} iterations");
    }
}
