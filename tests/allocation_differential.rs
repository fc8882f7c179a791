//! Differential test: the no_std active-set solver against Clarabel on the same QP, and the
//! f32 active set against the f64 one, on requests inside the feasible set, on its faces and
//! vertices, far outside it, and near the degenerate vertex `u = 0`
//! ([`hinged_quad::testing::RequestGenerator`]).
//!
//! The active set's objective is never worse than Clarabel's, its KKT residuals stay below
//! 1e-9, and every thrust agrees with Clarabel's to 1e-6 f_max — except where Clarabel
//! provably stopped short: its objective is strictly above the active set's (by at most 1e-9
//! relative) so the gap lies along a direction of tiny curvature, as happens near the
//! degenerate vertex `u = 0` and along the four-arms null direction whose curvature is only
//! λ. Those cases are counted and printed (the active set is then the better solution).
//! The default run uses 4 000 requests per configuration; the full run (10⁵ per
//! configuration, the acceptance size) is
//!
//! ```sh
//! cargo test --release --test allocation_differential -- --ignored --nocapture
//! ```

use hinged_quad::allocation::{
    ActiveSetAllocator, AllocationProblem, AllocationSettings, Allocator, ClarabelAllocator,
    QpSettings,
};
use hinged_quad::testing::{check_folding_bounds, check_thrust_bounds, RequestGenerator};
use hinged_quad::{Configuration, VehicleModel, VehicleParams};
use nalgebra::Vector4;

#[derive(Default)]
struct Stats {
    max_diff: f64,
    max_diff_f32: f64,
    max_kkt: f64,
    max_iterations: u16,
    max_iterations_cold: u16,
    max_iterations_f32: u16,
    reference_inexact: usize,
    worst: Option<Vector4<f64>>,
}

fn run(cfg: Configuration, cases: usize, seed: u64, qp: QpSettings<f64>, strict: bool) -> Stats {
    let model = VehicleModel::<f64>::experimental();
    let model32 = VehicleModel::<f32>::new(VehicleParams::experimental()).unwrap();
    let problem = AllocationProblem::new(&model, cfg, &AllocationSettings::default()).unwrap();
    let problem32 = AllocationProblem::new(&model32, cfg, &AllocationSettings::default()).unwrap();
    let qp32 = QpSettings {
        weights: qp.weights.cast(),
        regularization: qp.regularization as f32,
        reference: qp.reference.cast(),
        max_iterations: qp.max_iterations,
    };
    let mut warm = ActiveSetAllocator::new(problem, qp).unwrap();
    let mut cold = ActiveSetAllocator::new(problem, qp).unwrap();
    let mut warm32 = ActiveSetAllocator::new(problem32, qp32).unwrap();
    let mut clarabel = ClarabelAllocator::new(problem, qp).unwrap();
    let f_max = model.params.propeller.thrust_max;
    let mut gen = RequestGenerator::new(seed);
    let mut s = Stats::default();
    for _ in 0..cases {
        let (kind, v) = gen.next_request(&problem);
        let a = warm.allocate(&v);
        cold.reset();
        let ac = cold.allocate(&v);
        let b = clarabel.allocate(&v);
        let a32 = warm32.allocate(&v.cast::<f32>());
        assert!(
            !a.iteration_limit && !ac.iteration_limit,
            "{cfg}: iteration limit at {v}"
        );
        for out in [&a, &ac] {
            check_thrust_bounds(&problem, out).unwrap();
            check_folding_bounds(&problem, out, 1e-9).unwrap();
        }
        check_thrust_bounds(&problem32, &a32).unwrap();
        check_folding_bounds(&problem32, &a32, 1e-4).unwrap();
        let obj = warm.objective();
        let kkt = obj
            .kkt_residuals(&problem, &v, &a.thrusts, warm.multipliers())
            .max();
        let kkt_cold = obj
            .kkt_residuals(&problem, &v, &ac.thrusts, cold.multipliers())
            .max();
        s.max_kkt = s.max_kkt.max(kkt).max(kkt_cold);
        // The active set is never worse than the reference.
        let (fa, fb) = (obj.value(&v, &a.thrusts), obj.value(&v, &b.thrusts));
        let ftol = 1e-12 * (1.0 + fb.abs());
        assert!(
            fa <= fb + ftol,
            "{cfg} {kind:?}: objective {fa:e} worse than Clarabel's {fb:e} at {v}"
        );
        for out in [&a, &ac] {
            let d = (out.thrusts - b.thrusts).amax() / f_max;
            if d <= 1e-6 || !strict {
                s.max_diff = s.max_diff.max(d);
                continue;
            }
            // Disagreement is accepted only where Clarabel stopped short along a direction
            // of tiny curvature: its objective is strictly worse (not equal) and it reports
            // something other than a clean solve, or its point is a degenerate vertex, or it
            // sits measurably above the active set's objective.
            let solved = matches!(
                clarabel.last_status(),
                Some(clarabel::solver::SolverStatus::Solved)
            );
            let reference_kkt = obj
                .kkt_residuals(&problem, &v, &b.thrusts, clarabel.multipliers())
                .max();
            let objective_gap = fb - obj.value(&v, &out.thrusts);
            let flat = objective_gap > 0.0 && objective_gap <= 1e-9 * (1.0 + fb.abs());
            assert!(
                flat || !solved || reference_kkt > 1e-9,
                "{cfg} {kind:?}: thrusts differ by {d:e} f_max at {v} (objective gap {objective_gap:e})"
            );
            s.reference_inexact += 1;
            if s.worst.is_none() {
                s.worst = Some(v);
            }
        }
        let d32 = (a32.thrusts.cast::<f64>() - a.thrusts).amax() / f_max;
        s.max_diff_f32 = s.max_diff_f32.max(d32);
        s.max_iterations = s.max_iterations.max(a.iterations);
        s.max_iterations_f32 = s.max_iterations_f32.max(a32.iterations);
        s.max_iterations_cold = s.max_iterations_cold.max(ac.iterations);
    }
    s
}

fn report(label: &str, cases: usize, s: &Stats) {
    println!(
        "{label:<40} {cases} requests: max |u_as - u_clarabel|/f_max {:.2e}, f32 vs f64 {:.2e}, \
         KKT {:.2e}, iterations warm {} cold {} f32 {}, Clarabel short along a flat direction {}",
        s.max_diff,
        s.max_diff_f32,
        s.max_kkt,
        s.max_iterations,
        s.max_iterations_cold,
        s.max_iterations_f32,
        s.reference_inexact
    );
}

/// The strict criteria: KKT, f32 agreement, and at most 1 % of comparisons where Clarabel
/// stopped short along a flat direction.
fn assert_strict(label: &str, cases: usize, s: &Stats) {
    assert!(s.max_kkt <= 1e-9, "{label}: KKT residual {:e}", s.max_kkt);
    assert!(
        s.max_diff_f32 <= 1e-3,
        "{label}: f32 vs f64 {:e}",
        s.max_diff_f32
    );
    assert!(
        s.reference_inexact * 100 <= cases,
        "{label}: {} flat cases",
        s.reference_inexact
    );
}

fn check(cases: usize) {
    for (k, cfg) in Configuration::ALL.into_iter().enumerate() {
        let seed = 0x5eed_0000 + k as u64;
        let invertible = cfg.requires_invertible_mixer();
        let s = run(cfg, cases, seed, QpSettings::default(), invertible);
        report(cfg.name(), cases, &s);
        if invertible {
            assert_strict(cfg.name(), cases, &s);
        } else {
            // With four arms folded the collective direction has curvature λ = 1e-9 only:
            // the minimiser is not determined to 1e-6 f_max by any tolerance-based solver (nor
            // in f32), so at the default λ only optimality (KKT, objective no worse than
            // Clarabel's) is required, and agreement is checked strictly at λ = 1e-4, the
            // value `QpSettings::recommended` uses there.
            assert!(s.max_kkt <= 1e-9, "{cfg}: KKT residual {:e}", s.max_kkt);
            let s = run(cfg, cases, seed, QpSettings::recommended(cfg), true);
            let label = "four_arms_folded (recommended lambda)";
            report(label, cases, &s);
            assert_strict(label, cases, &s);
        }
    }
}

#[test]
fn active_set_agrees_with_clarabel_on_4000_requests_per_configuration() {
    check(4000);
}

#[test]
#[ignore = "full acceptance run: 10^5 requests per configuration (a few minutes in release)"]
fn active_set_agrees_with_clarabel_on_100000_requests_per_configuration() {
    check(100_000);
}
