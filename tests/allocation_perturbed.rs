//! Every bound-enforcing allocator on perturbed vehicles (`testing::perturbed_vehicle`), with
//! folding margins δ ∈ [0, 10 mN m], idle margins, per-call offsets `c` (the exact bound's),
//! warm-started sequences, and requests aimed at the folding faces `G_i u = c_i + δ` and at
//! their pairwise intersections (plus a little outward push): the hierarchical clamp and the
//! active set in f64 and f32, and Clarabel. Every check reads the method's raw output
//! (before the final projection onto the box), and the f32 answers are checked against the
//! **f64** model's `G` and box. 256 vehicles × 5 configurations × 24 requests: 6 144 calls per
//! configuration and allocator (`PROPTEST_CASES` raises it).

use hinged_quad::allocation::{
    ActiveSetAllocator, Allocation, AllocationProblem, AllocationSettings, Allocator,
    ClarabelAllocator, FoldingOffsets, HierarchicalAllocator, QpSettings,
};
use hinged_quad::testing::{
    check_finite, check_thrust_bounds, perturbed_vehicle, request_for, RequestKind,
};
use hinged_quad::{Configuration, VehicleModel};
use nalgebra::{Matrix2, Vector2, Vector4};
use proptest::prelude::*;

/// Holding torques `G_i u` of the raw output hold `c_i + δ − shortfall` to `tol` on every held
/// arm, and the shortfall is zero (to `tol`) when the safe thrusts meet `c + δ`: a method
/// cannot claim an unreachable margin where one is reachable.
fn check_holding(
    p64: &AllocationProblem<f64>,
    offsets: &FoldingOffsets<f64>,
    raw: &Vector4<f64>,
    shortfall: f64,
    tol: f64,
) -> Result<(), String> {
    // The oracle's own right-hand sides (not the problem's `call_bounds`): c_i + δ on every
    // arm the problem holds.
    let held: Vec<usize> = (0..4).filter(|i| p64.folding_arms.contains(*i)).collect();
    let need = |i: usize| p64.folding_margin + offsets.offsets[i];
    let g = p64.folding * raw;
    let safe = p64.folding * p64.safe_thrusts;
    let reachable = held.iter().all(|&i| safe[i] >= need(i) + 1e-9);
    if reachable && shortfall > tol {
        return Err(format!(
            "holding shortfall {shortfall:e} N m reported although the safe thrusts meet every offset"
        ));
    }
    for &i in &held {
        let need = need(i) - shortfall;
        if g[i].is_nan() || g[i] < need - tol {
            return Err(format!(
                "arm {}: G u = {:e} below c + δ − shortfall = {need:e} by {:e} N m",
                i + 1,
                g[i],
                need - g[i]
            ));
        }
    }
    Ok(())
}

/// A request on the face `G_S u = b_S` of one or two folding rows `S` (the thrusts moved
/// there from `u` by least squares), if that point stays inside the box.
fn on_faces(
    p: &AllocationProblem<f64>,
    offsets: &FoldingOffsets<f64>,
    u: Vector4<f64>,
    rows: &[usize],
) -> Option<Vector4<f64>> {
    let call = p.call_bounds(offsets);
    let g = |i: usize| p.folding.row(i).transpose();
    let moved = match *rows {
        [i] => {
            let gi = g(i);
            u + gi * ((call.rhs[8 + i] - gi.dot(&u)) / gi.norm_squared())
        }
        [i, j] => {
            let (gi, gj) = (g(i), g(j));
            let gram = Matrix2::new(gi.dot(&gi), gi.dot(&gj), gj.dot(&gi), gj.dot(&gj));
            let r = Vector2::new(call.rhs[8 + i] - gi.dot(&u), call.rhs[8 + j] - gj.dot(&u));
            let y = gram.try_inverse()? * r;
            u + gi * y[0] + gj * y[1]
        }
        _ => return None,
    };
    let inside = (0..4).all(|k| moved[k] >= p.bounds.lower[k] && moved[k] <= p.bounds.upper[k]);
    inside.then_some(moved)
}

fn all_checks(
    name: &str,
    p64: &AllocationProblem<f64>,
    offsets: &FoldingOffsets<f64>,
    out: &Allocation<f64>,
    (box_tol, fold_tol): (f64, f64),
) -> Result<(), TestCaseError> {
    let tag = |e: String| TestCaseError::fail(format!("{name} ({}): {e}", p64.configuration));
    check_finite(out).map_err(tag)?;
    check_thrust_bounds(p64, out, box_tol).map_err(tag)?;
    check_holding(
        p64,
        offsets,
        &out.raw_thrusts,
        out.holding_shortfall,
        fold_tol,
    )
    .map_err(tag)
}

/// An f32 answer: its final thrusts exactly inside its own (f32) box, its raw thrusts inside
/// the f64 box and the f64 folding bounds to the f32 tolerances.
fn f32_checks(
    name: &str,
    (p64, p32): (&AllocationProblem<f64>, &AllocationProblem<f32>),
    offsets: &FoldingOffsets<f64>,
    out32: &Allocation<f32>,
    (box_tol, fold_tol): (f64, f64),
) -> Result<(), TestCaseError> {
    let tag = |e: String| TestCaseError::fail(format!("{name} ({}): {e}", p64.configuration));
    check_thrust_bounds(p32, out32, box_tol).map_err(tag)?;
    let out = widen(out32);
    check_finite(&out).map_err(tag)?;
    for i in 0..4 {
        let raw = out.raw_thrusts[i];
        let (lo, hi) = (p64.bounds.lower[i], p64.bounds.upper[i]);
        if !(raw >= lo - box_tol && raw <= hi + box_tol) {
            return Err(tag(format!(
                "raw thrust {} = {raw} outside the f64 box [{lo}, {hi}]",
                i + 1
            )));
        }
    }
    check_holding(
        p64,
        offsets,
        &out.raw_thrusts,
        out.holding_shortfall,
        fold_tol,
    )
    .map_err(tag)
}

/// An f32 answer as an f64 one, for the checks against the f64 model.
fn widen(a: &Allocation<f32>) -> Allocation<f64> {
    Allocation {
        thrusts: a.thrusts.cast(),
        raw_thrusts: a.raw_thrusts.cast(),
        achieved: a.achieved.cast(),
        shortfall: a.shortfall.cast(),
        status: a.status,
        termination: a.termination,
        iterations: a.iterations,
        active: a.active,
        folding_violated: a.folding_violated,
        holding_shortfall: a.holding_shortfall as f64,
        margin_relaxed: a.margin_relaxed,
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    #[test]
    fn every_enforcing_allocator_keeps_every_bound_on_perturbed_vehicles(
        params in perturbed_vehicle(),
        delta in 0.0f64..0.01,
        idle in 0.0f64..0.2,
        offset_scale in 0.0f64..0.004,
        units in prop::collection::vec(prop::array::uniform9(0.0f64..1.0), 24),
    ) {
        let Ok(model) = VehicleModel::<f64>::new(params) else { return Ok(()) };
        let Ok(model32) = VehicleModel::<f32>::new(params.cast()) else { return Ok(()) };
        // Relaxed where a perturbed vehicle cannot meet the margins at zero torque (as before
        // refusal became the default): the checks read the problem's margin in effect.
        let settings = AllocationSettings { folding_margin: delta, idle_margin: idle, relax_unreachable_margins: true };
        let f_max = model.params.propeller.thrust_max;
        for cfg in Configuration::ALL {
            let Ok(p64) = AllocationProblem::new(&model, cfg, &settings) else { continue };
            let settings32 = AllocationSettings { folding_margin: delta as f32, idle_margin: idle as f32, relax_unreachable_margins: true };
            let Ok(p32) = AllocationProblem::new(&model32, cfg, &settings32) else { continue };
            let qp = QpSettings::recommended(cfg);
            let qp32 = QpSettings {
                weights: qp.weights.cast(),
                regularization: qp.regularization as f32,
                reference: qp.reference.cast(),
                max_iterations: qp.max_iterations,
            };
            let mut hier = HierarchicalAllocator::new(p64);
            let mut hier32 = HierarchicalAllocator::new(p32);
            let mut active = ActiveSetAllocator::new(p64, qp).unwrap();
            let mut active32 = ActiveSetAllocator::new(p32, qp32).unwrap();
            let mut clarabel = ClarabelAllocator::new(p64, qp).unwrap();
            for (k, unit) in units.iter().enumerate() {
                // Offsets of the exact bound, 0 … 4 mN m per arm, changing every call.
                let offsets = FoldingOffsets::new(Vector4::from_fn(|i, _| offset_scale * unit[(i + k) % 9]));
                let u = Vector4::from_fn(|i, _| {
                    p64.bounds.lower[i] + (p64.bounds.upper[i] - p64.bounds.lower[i]) * unit[i]
                });
                let i = (unit[4] * 4.0) as usize % 4;
                let j = (i + 1 + (unit[5] * 3.0) as usize % 3) % 4;
                let face = match k % 6 {
                    0 | 1 => on_faces(&p64, &offsets, u, &[i]),
                    2 | 3 => on_faces(&p64, &offsets, u, &[i, j]),
                    _ => None,
                };
                let v = match face {
                    // On the face(s), pushed outward by up to 1e-3 of the request's scale.
                    Some(uf) => p64.mixer * uf - (p64.mixer * p64.folding.row(i).transpose()) * (1e-3 * unit[6]),
                    None => request_for(&p64, [RequestKind::Inside, RequestKind::Boundary, RequestKind::FarOutside, RequestKind::NearZero][k % 4], unit),
                };
                let v32 = v.cast::<f32>();
                let offsets32 = FoldingOffsets::new(offsets.offsets.cast::<f32>());
                let f64_tol = (1e-9 * f_max, 1e-9 * f_max);
                // f32 against the f64 model: the solver's stated accuracy
                // 16 ε^{2/3}(1 + ‖u‖∞)‖a‖₁ at full thrust (3.4134e-3 N: the box rows, ‖a‖₁ = 1;
                // asserted as 3.4e-3 until the committed seed 531a… found an optimal answer
                // 3.4103e-3 N outside, within the accuracy the solver states), plus the f32
                // box's own rounding (7.8f32 − 7.8 = 1.9e-7 N); the folding rows that times
                // ‖G_i‖₁ (≈ 0.05 m) plus G's own rounding.
                let f32_accuracy = 16.0 * f64::from(f32::EPSILON).powf(2.0 / 3.0) * (1.0 + f_max);
                let f32_tol = (f32_accuracy + 1e-6, 4e-4);
                // The clamp's f32 polygon vertices on perturbed vehicles are less accurate than
                // the active set's (found by this test: 4.2 mN, and 8.1 mN on a −46.8 N request,
                // both at a box vertex of a vehicle with θ = −17°; the reference vehicle's
                // property test holds 1e-3 N): asserted to 1e-2 N and 1e-3 N m, scaled by
                // 1 + ‖v‖∞ / f_max since the reductions work on the request itself (their
                // planes carry the request's products with B, up to 3·10⁴ on these nearly
                // singular two-arms mixers). The committed seed 27c9… broke it by 14 mN at
                // scale 1.03 (−3.41403 N against −3.4 N): the polygons were clipped from
                // |f_Σ| ≤ span, whose corners' f32 rounding (|a| span ≈ 2·10⁴ N) exceeded the
                // few millinewtons the box leaves f_Σ there; clipped from the |f_Σ| the box
                // allows, that answer is 2.4e-5 N outside. What remains is B's conditioning
                // (u = B w in f32 with |B| up to 3·10⁴): measured on the same 4 096 vehicles
                // (PROPTEST_RNG_SEED=4242 PROPTEST_CASES=4096) box 6.4e-3 N and folding
                // 5.0e-4 N m per unit of that scale, against 1.04e-2 (over the bound) and 7.9e-4
                // before.
                let scale = 1.0 + v.amax() / f_max;
                let clamp32_tol = (1e-2 * scale, 1e-3 * scale);
                let out = hier.allocate_with(&v, &offsets);
                all_checks("hierarchical", &p64, &offsets, &out, f64_tol)?;
                let out = active.allocate_with(&v, &offsets);
                all_checks("active set", &p64, &offsets, &out, f64_tol)?;
                let out = clarabel.allocate_with(&v, &offsets);
                all_checks("clarabel", &p64, &offsets, &out, (1e-6 * f_max, 1e-6 * f_max))?;
                let out = hier32.allocate_with(&v32, &offsets32);
                f32_checks("hierarchical f32", (&p64, &p32), &offsets, &out, clamp32_tol)?;
                let out = active32.allocate_with(&v32, &offsets32);
                f32_checks("active set f32", (&p64, &p32), &offsets, &out, f32_tol)?;
            }
        }
    }
}
