//! Properties every allocator keeps, in every configuration (proptest, with the strategies
//! and invariant checkers of `hinged_quad::testing`).

use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus, SupportedConeT::NonnegativeConeT,
};
use hinged_quad::allocation::hierarchical::ClampStep;
use hinged_quad::allocation::{
    ActiveSetAllocator, AllocationProblem, AllocationSettings, Allocator, ClarabelAllocator,
    FoldingOffsets, HierarchicalAllocator, PseudoinverseAllocator, QpSettings, Status, Termination,
};
use hinged_quad::testing::{
    check_achieved, check_finite, check_folding_bounds, check_thrust_bounds, non_finite_requests,
    requests,
};
use hinged_quad::thrust_bounds::ThrustBounds;
use hinged_quad::{Configuration, VehicleModel, VehicleParams};
use nalgebra::Vector4;
use proptest::prelude::*;

fn model() -> &'static VehicleModel<f64> {
    hinged_quad::testing::reference_model()
}

fn problem(cfg: Configuration) -> AllocationProblem<f64> {
    AllocationProblem::new(model(), cfg, &AllocationSettings::default()).unwrap()
}

fn problem32(cfg: Configuration) -> AllocationProblem<f32> {
    let m = VehicleModel::<f32>::new(VehicleParams::experimental()).unwrap();
    AllocationProblem::new(&m, cfg, &AllocationSettings::default()).unwrap()
}

/// Every configuration with a request drawn from its own feasible-set geometry.
fn configuration_and_request() -> impl Strategy<Value = (Configuration, Vector4<f64>)> {
    prop::sample::select(Configuration::ALL.to_vec())
        .prop_flat_map(|cfg| (Just(cfg), requests(problem(cfg))))
}

/// The largest margin `s` with which some `(f_Σ, y)`, `τ_z = y r_z`, `y ∈ [0, 1]`, keeps every
/// bound for fixed `(τ_x, τ_y)` — an LP solved by Clarabel, independent of the clamp's
/// polygon clipping.
fn best_margin_keeping_roll_pitch(p: &AllocationProblem<f64>, r: &Vector4<f64>) -> Option<f64> {
    // Variables (x = f_Σ, y, s); maximise s.
    let base = p.basis * Vector4::new(0.0, r[1], r[2], 0.0);
    let dx = p.basis.column(0).into_owned();
    let dy = p.basis.column(3).into_owned() * r[3];
    let mut a = Vec::new();
    let mut b = Vec::new();
    for k in 0..12 {
        let row = p.rows[k];
        // row·(base + x dx + y dy) − rhs ≥ s  ⇔  −(row·dx) x − (row·dy) y + s ≤ row·base − rhs
        a.push(vec![-(row * dx)[0], -(row * dy)[0], 1.0]);
        b.push((row * base)[0] - p.rhs[k]);
    }
    a.push(vec![0.0, -1.0, 0.0]); // y ≥ 0
    b.push(0.0);
    a.push(vec![0.0, 1.0, 0.0]); // y ≤ 1
    b.push(1.0);
    a.push(vec![0.0, 0.0, 1.0]); // s ≤ 1 (bounded)
    b.push(1.0);
    let n = a.len();
    let pm = CscMatrix::<f64>::zeros((3, 3));
    let settings = DefaultSettingsBuilder::default()
        .verbose(false)
        .build()
        .unwrap();
    let mut solver = DefaultSolver::new(
        &pm,
        &[0.0, 0.0, -1.0],
        &CscMatrix::from(&a),
        &b,
        &[NonnegativeConeT(n)],
        settings,
    )
    .ok()?;
    solver.solve();
    (solver.solution.status == SolverStatus::Solved).then(|| solver.solution.x[2])
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(400))]

    /// Pseudoinverse: thrust bounds hold exactly; a folding violation is always reported.
    #[test]
    fn pseudoinverse_keeps_thrust_bounds_and_reports_folding_violations((cfg, v) in configuration_and_request()) {
        let p = problem(cfg);
        let out = PseudoinverseAllocator::new(p).allocate(&v);
        check_thrust_bounds(&p, &out, f64::INFINITY).map_err(TestCaseError::fail)?;
        check_finite(&out).map_err(TestCaseError::fail)?;
        // Independent of the implementation: the sign of each hinge's holding torque, from G
        // and the thrusts, against a tolerance far from the boundary's rounding.
        let g = p.folding * out.thrusts;
        for i in 0..4 {
            if g[i].abs() > 1e-9 {
                prop_assert_eq!(g[i] < 0.0, out.folding_violated.contains(i), "arm {}: G u = {}", i + 1, g[i]);
            }
        }
    }

    /// The hierarchical clamp keeps every thrust and folding bound for every finite request.
    #[test]
    fn hierarchical_clamp_keeps_every_bound((cfg, v) in configuration_and_request()) {
        let p = problem(cfg);
        let mut clamp = HierarchicalAllocator::new(p);
        let out = clamp.allocate(&v);
        check_thrust_bounds(&p, &out, 1e-12).map_err(TestCaseError::fail)?;
        check_folding_bounds(&p, &out, 1e-12).map_err(TestCaseError::fail)?;
        check_achieved(&p, &out, 1e-12).map_err(TestCaseError::fail)?;
        prop_assert_eq!(clamp.repairs(), 0, "the rounding repair fired in f64");
    }

    /// The same in f32 (folding bounds to 1e-4 N m).
    #[test]
    fn hierarchical_clamp_keeps_every_bound_in_f32((cfg, v) in configuration_and_request()) {
        let p = problem32(cfg);
        let out = HierarchicalAllocator::new(p).allocate(&v.cast::<f32>());
        check_thrust_bounds(&p, &out, 1e-3).map_err(TestCaseError::fail)?;
        check_folding_bounds(&p, &out, 1e-4).map_err(TestCaseError::fail)?;
    }

    /// The clamp reduces roll or pitch only when no change of yaw (toward 0) and thrust
    /// could keep the bounds: checked by an independent LP.
    #[test]
    fn hierarchical_clamp_never_reduces_roll_pitch_while_yaw_or_thrust_could_give_way(
        (cfg, v) in configuration_and_request()
    ) {
        let p = problem(cfg);
        let (out, step) = HierarchicalAllocator::new(p).allocate_with_step(&v);
        let margin = best_margin_keeping_roll_pitch(&p, &p.within_reach(&v));
        match step {
            ClampStep::RollPitch => {
                prop_assert!(margin.is_some_and(|m| m < 1e-7), "roll/pitch reduced although margin {:?}", margin);
            }
            _ => {
                prop_assert!(out.shortfall[1].abs() < 1e-9 && out.shortfall[2].abs() < 1e-9, "{:?}", out);
            }
        }
        if margin.is_some_and(|m| m > 1e-7) {
            prop_assert_ne!(step, ClampStep::RollPitch);
        }
    }

    /// The hierarchical clamp never reverses the requested yaw torque.
    #[test]
    fn hierarchical_clamp_reduces_yaw_toward_zero_without_reversing_it((cfg, v) in configuration_and_request()) {
        prop_assume!(cfg.requires_invertible_mixer());
        let p = problem(cfg);
        let (out, step) = HierarchicalAllocator::new(p).allocate_with_step(&v);
        if step != ClampStep::Exact {
            prop_assert!(out.achieved[3] * v[3] >= -1e-9, "{} vs {}", out.achieved[3], v[3]);
            prop_assert!(out.achieved[3].abs() <= v[3].abs() + 1e-9);
        }
    }

    /// The active-set QP keeps every bound, f64 and f32.
    #[test]
    fn active_set_keeps_every_bound((cfg, v) in configuration_and_request()) {
        // f64: every bound to 1e-9 (N, N m) on the raw output, optimal with the recommended
        // settings; at λ = 1e-9 with four arms folded the collective has curvature 1e-9 only
        // (a condition number of 1e13), so there an answer may be flagged inaccurate, and is
        // then pulled back into the bounds; an answer it keeps holds every row to the solver's
        // stated accuracy (`ActiveSetAllocator::accuracy`, 2.6e-9 at |u| = 3.4 N; found by
        // this test at 1.5e-9 on a box row).
        let p = problem(cfg);
        for qp in [QpSettings::recommended(cfg), QpSettings::default()] {
            let mut a = ActiveSetAllocator::new(p, qp).unwrap();
            let out = a.allocate(&v);
            let ill_conditioned = qp.regularization < 1e-5 && !cfg.requires_invertible_mixer();
            let g_weight = (0..4)
                .map(|i| p.folding.row(i).iter().map(|x| x.abs()).sum::<f64>())
                .fold(1.0, f64::max);
            let (box_tol, fold_tol) = if ill_conditioned {
                let acc = a.accuracy(&out.raw_thrusts).max(1e-9);
                (acc, acc * g_weight)
            } else {
                (1e-9, 1e-9)
            };
            check_thrust_bounds(&p, &out, box_tol).map_err(TestCaseError::fail)?;
            check_folding_bounds(&p, &out, fold_tol).map_err(TestCaseError::fail)?;
            if qp.regularization > 1e-5 || cfg.requires_invertible_mixer() {
                prop_assert_eq!(out.termination, Termination::Optimal);
            }
        }
        // f32: every exit keeps the bounds to the solver's stated accuracy
        // 16 ε^{2/3} (1 + ‖u‖∞) ‖a_k‖₁ (3.4e-3 N, 3.4e-3 ‖G_i‖₁ N m at full thrust), with the
        // recommended settings and with λ = 1e-9 even where f32 cannot resolve it (four arms
        // folded: the answer is then pulled back and flagged inaccurate).
        let p32 = problem32(cfg);
        for qp in [QpSettings::recommended(cfg), QpSettings::default()] {
            let mut a32 = ActiveSetAllocator::new(p32, qp).unwrap();
            let out32 = a32.allocate(&v.cast::<f32>());
            check_thrust_bounds(&p32, &out32, 3.4e-3).map_err(TestCaseError::fail)?;
            check_folding_bounds(&p32, &out32, 3.4e-4).map_err(TestCaseError::fail)?;
            // With four arms folded a few f32 answers (26 in 10⁵ in the differential test,
            // which caps them at 1 %) are pulled back as inaccurate even at λ = 1e-4.
            if cfg.requires_invertible_mixer() {
                prop_assert_eq!(out32.termination, Termination::Optimal);
            } else {
                prop_assert!(matches!(
                    out32.termination,
                    Termination::Optimal | Termination::Inaccurate
                ));
            }
        }
    }

    /// A request that some thrusts inside every bound produce is met exactly by the QP
    /// (up to the regularisation bias, below 1e-7 relative).
    #[test]
    fn a_feasible_request_is_met_exactly_by_the_qp(cfg in prop::sample::select(Configuration::ALL.to_vec()), unit in prop::array::uniform4(0.0f64..1.0)) {
        prop_assume!(cfg.requires_invertible_mixer());
        let p = problem(cfg);
        let u = Vector4::from_fn(|i, _| p.bounds.lower[i] + (p.bounds.upper[i] - p.bounds.lower[i]) * unit[i]);
        prop_assume!(p.is_feasible(&u, 0.0));
        let v = p.mixer * u;
        let mut a = ActiveSetAllocator::new(p, QpSettings::default()).unwrap();
        let out = a.allocate(&v);
        prop_assert_eq!(out.status, Status::Exact, "{:?}", out);
        prop_assert!((out.achieved - v).amax() <= 1e-7 * (1.0 + v.amax()));
        let mut c = ClarabelAllocator::new(p, QpSettings::default()).unwrap();
        let outc = c.allocate(&v);
        prop_assert!((outc.achieved - v).amax() <= 1e-6 * (1.0 + v.amax()), "Clarabel {:?}", outc);
    }

    /// Non-finite requests never produce non-finite thrusts, for every allocator.
    #[test]
    fn non_finite_requests_return_the_safe_thrusts(cfg in prop::sample::select(Configuration::ALL.to_vec()), v in non_finite_requests()) {
        let p = problem(cfg);
        let mut allocators: Vec<Box<dyn Allocator<f64>>> = vec![
            Box::new(PseudoinverseAllocator::new(p)),
            Box::new(HierarchicalAllocator::new(p)),
            Box::new(ActiveSetAllocator::new(p, QpSettings::default()).unwrap()),
            Box::new(ClarabelAllocator::new(p, QpSettings::default()).unwrap()),
        ];
        for a in allocators.iter_mut() {
            let out = a.allocate(&v);
            check_finite(&out).map_err(TestCaseError::fail)?;
            prop_assert_eq!(out.status, Status::NonFiniteRequest);
            prop_assert_eq!(out.thrusts, p.safe_thrusts);
        }
    }

    /// Enormous finite requests are handled like any other.
    #[test]
    fn huge_requests_keep_every_bound(cfg in prop::sample::select(Configuration::ALL.to_vec()), v in prop::array::uniform4(-1e12f64..1e12)) {
        let v = Vector4::from(v);
        let p = problem(cfg);
        let out = HierarchicalAllocator::new(p).allocate(&v);
        check_thrust_bounds(&p, &out, 1e-9).map_err(TestCaseError::fail)?;
        check_folding_bounds(&p, &out, 1e-9).map_err(TestCaseError::fail)?;
        let out = ActiveSetAllocator::new(p, QpSettings::default()).unwrap().allocate(&v);
        check_thrust_bounds(&p, &out, 1e-9).map_err(TestCaseError::fail)?;
        check_folding_bounds(&p, &out, 1e-9).map_err(TestCaseError::fail)?;
    }
}

#[test]
fn with_zero_margins_the_qp_is_feasible_at_u_equals_zero_in_every_configuration() {
    for cfg in Configuration::ALL {
        let p = problem(cfg);
        assert!(p.is_feasible(&Vector4::zeros(), 0.0), "{cfg}");
        assert!(!p.margin_relaxed);
    }
}

#[test]
fn an_unreachable_margin_is_refused_by_default_and_when_relaxed_every_answer_says_so() {
    for (idle, delta) in [(0.0, 5.0), (100.0, 0.0), (0.0, f64::MAX)] {
        let mut settings = AllocationSettings {
            idle_margin: idle,
            folding_margin: delta,
            relax_unreachable_margins: false,
        };
        for cfg in Configuration::ALL {
            assert!(
                matches!(
                    AllocationProblem::new(model(), cfg, &settings),
                    Err(hinged_quad::allocation::AllocationError::UnreachableMargin { .. })
                ),
                "{cfg}: idle {idle}, δ {delta}"
            );
            for m in hinged_quad::allocation::Method::ALL {
                assert!(
                    hinged_quad::allocation::method::boxed(
                        m,
                        model(),
                        cfg,
                        &settings,
                        QpSettings::recommended(cfg)
                    )
                    .is_err(),
                    "{m} {cfg}"
                );
            }
        }
        settings.relax_unreachable_margins = true;
        for cfg in Configuration::ALL {
            let p = AllocationProblem::new(model(), cfg, &settings).unwrap();
            assert!(p.margin_relaxed);
            for m in hinged_quad::allocation::Method::ALL {
                let built = hinged_quad::allocation::method::boxed(
                    m,
                    model(),
                    cfg,
                    &settings,
                    QpSettings::recommended(cfg),
                );
                if m == hinged_quad::allocation::Method::QpActiveSetF32 && delta == f64::MAX {
                    // f64::MAX is not an f32: refused as not finite, relaxation or not.
                    assert!(built.is_err());
                    continue;
                }
                let mut a = built.unwrap();
                for v in [
                    Vector4::new(6.0, 0.0, 0.0, 0.0),
                    Vector4::new(30.0, 1.0, -1.0, 0.3),
                    Vector4::new(f64::NAN, 0.0, 0.0, 0.0),
                ] {
                    let out = a.allocate(&v);
                    assert!(out.margin_relaxed, "{m} {cfg} {v}: {out:?}");
                    // The relaxed bounds (δ = 0) still hold (f32: its stated accuracy).
                    let tol = if m == hinged_quad::allocation::Method::QpActiveSetF32 {
                        4e-4
                    } else {
                        1e-6
                    };
                    if m.enforces_folding_bounds() && v[0].is_finite() {
                        check_folding_bounds(&p, &out, tol)
                            .map_err(|e| format!("{m} {cfg} {v}: {e}"))
                            .unwrap();
                    }
                }
            }
        }
    }
}

#[test]
fn a_reachable_folding_margin_is_kept_by_every_bound_enforcing_allocator() {
    let settings = AllocationSettings {
        idle_margin: 0.2,
        folding_margin: 0.02,
        relax_unreachable_margins: false,
    };
    for cfg in Configuration::ALL {
        let p = AllocationProblem::new(model(), cfg, &settings).unwrap();
        assert!(!p.margin_relaxed, "{cfg}");
        let v = Vector4::new(6.0, 0.3, -0.2, 0.15);
        for out in [
            HierarchicalAllocator::new(p).allocate(&v),
            ActiveSetAllocator::new(p, QpSettings::default())
                .unwrap()
                .allocate(&v),
        ] {
            check_thrust_bounds(&p, &out, 1e-9).unwrap();
            check_folding_bounds(&p, &out, 1e-9).unwrap();
            for i in 0..4 {
                assert!(
                    out.thrusts[i].abs() >= 0.2 - 1e-12,
                    "{cfg}: idle margin {}",
                    out.thrusts
                );
            }
        }
    }
}

#[test]
fn with_four_arms_folded_and_no_active_bound_the_qp_is_the_pseudoinverse() {
    // sec:contorl: the paper allocates with M_τ⁺ there. The pseudoinverse adds the requested
    // collective along the null vector; the QP's regularisation pulls toward u_ref + n v₀, so
    // with no active bound both must coincide — at the fold command's collective −4 N (the
    // flight state's), all four propellers reversed — and a reference adds along n.
    let cfg = Configuration::FourArmsFolded;
    let p = problem(cfg);
    let tau = Vector4::new(-4.0, 0.02, -0.03, 0.01);
    let pinv = PseudoinverseAllocator::new(p).allocate(&tau);
    assert!(
        pinv.clipped().is_empty() && pinv.folding_violated.is_empty(),
        "{pinv:?}"
    );
    assert!(pinv.thrusts.iter().all(|u| *u < 0.0));
    // λ = 1e-9 (the default): the torque is matched to 1e-9 relative (the recommended 1e-4
    // biases it by up to 2e-4).
    let qp = ActiveSetAllocator::new(p, QpSettings::default())
        .unwrap()
        .allocate(&tau);
    assert!(qp.active.is_empty(), "{qp:?}");
    assert!(
        (qp.thrusts - pinv.thrusts).amax() < 1e-6,
        "{} vs {}",
        qp.thrusts,
        pinv.thrusts
    );
    assert!(
        (qp.thrusts.sum() + 4.0).abs() < 1e-6,
        "{}",
        qp.thrusts.sum()
    );
    assert!((qp.achieved - tau).fixed_rows::<3>(1).amax() < 1e-7);
    // A reference of −0.5 N each adds −2 N of collective to the requested −2 N.
    let settings = QpSettings {
        reference: Vector4::repeat(-0.5),
        ..QpSettings::default()
    };
    let half = Vector4::new(-2.0, 0.02, -0.03, 0.01);
    let qp = ActiveSetAllocator::new(p, settings)
        .unwrap()
        .allocate(&half);
    assert!(
        (qp.thrusts - pinv.thrusts).amax() < 1e-6,
        "{} vs {}",
        qp.thrusts,
        pinv.thrusts
    );
}

#[test]
fn with_four_arms_folded_the_qp_follows_the_requested_collective_until_a_bound_stops_it() {
    // Σu = v₀ while every propeller stays reversed; v₀ = 0 is the minimum-norm allocation,
    // which puts the largest reversed thrust on its bound (zero speed); a collective beyond
    // the box stops at it. Clarabel solves the same objective.
    let cfg = Configuration::FourArmsFolded;
    let p = problem(cfg);
    let mut qp = ActiveSetAllocator::new(p, QpSettings::recommended(cfg)).unwrap();
    for v0 in [-1.0, -4.0, -8.0] {
        let a = qp.allocate(&Vector4::new(v0, 0.01, 0.0, -0.005));
        assert!(a.active.is_empty(), "{v0}: {a:?}");
        assert!((a.thrusts.sum() - v0).abs() < 1e-6, "{v0}: {}", a.thrusts);
    }
    let zero = qp.allocate(&Vector4::new(0.0, 0.01, 0.0, -0.005));
    assert!(!zero.active.upper_thrust().is_empty(), "{zero:?}");
    let far = qp.allocate(&Vector4::new(-100.0, 0.0, 0.0, 0.0));
    assert!(
        (far.thrusts.sum() + 4.0 * 3.4).abs() < 1e-6,
        "{}",
        far.thrusts
    );
    let mut cl = ClarabelAllocator::new(p, QpSettings::recommended(cfg)).unwrap();
    for v0 in [-1.0, -4.0, 0.0] {
        let v = Vector4::new(v0, 0.01, 0.0, -0.005);
        let (a, b) = (qp.allocate(&v), cl.allocate(&v));
        assert!(
            (a.thrusts - b.thrusts).amax() < 1e-6,
            "{v0}: {} vs {}",
            a.thrusts,
            b.thrusts
        );
    }
}

#[test]
fn a_propeller_pinned_by_equal_bounds_is_handled_without_cycling() {
    // lower = upper for propeller 1: two opposite, always-active rows (redundant pair).
    let cfg = Configuration::Unfolded;
    let mut b = ThrustBounds::for_configuration(cfg, &model().params.propeller, 0.0);
    b.lower[0] = 2.0;
    b.upper[0] = 2.0;
    let p = AllocationProblem::with_bounds(model(), cfg, b, 0.0).unwrap();
    let mut a = ActiveSetAllocator::new(p, QpSettings::default()).unwrap();
    for v in [
        Vector4::new(6.1, 0.0, 0.0, 0.0),
        Vector4::new(9.0, 0.4, -0.3, 0.05),
        Vector4::zeros(),
    ] {
        let out = a.allocate(&v);
        assert_eq!(out.termination, Termination::Optimal, "{out:?}");
        assert_eq!(out.thrusts[0], 2.0);
        check_folding_bounds(&p, &out, 1e-9).unwrap();
    }
}

#[test]
fn at_the_iteration_limit_the_output_is_still_feasible_and_flagged() {
    // A dual method's iterates are not primal feasible: at the limit the last one is pulled
    // back toward the safe thrusts as far as it stays feasible.
    let p = problem(Configuration::Unfolded);
    let settings = QpSettings {
        max_iterations: 1,
        ..QpSettings::default()
    };
    let mut a = ActiveSetAllocator::new(p, settings).unwrap();
    let out = a.allocate(&Vector4::new(40.0, 2.0, -2.0, 0.5));
    assert_eq!(out.termination, Termination::IterationLimit);
    assert_eq!(out.iterations, 1);
    check_thrust_bounds(&p, &out, 1e-12).unwrap();
    check_folding_bounds(&p, &out, 1e-12).unwrap();
}

#[test]
fn at_the_iteration_limit_under_offsets_the_safe_thrusts_break_the_pull_back_starts_feasible() {
    // Offsets 20 mN m above what the hover thrusts hold (the unfolded hover holds 0.088 N m
    // per arm) but below what more thrust holds: the safe thrusts break every folding row of
    // the call, so the pull-back must start from the margin LP's point, not from them.
    for cfg in Configuration::ALL {
        let p = problem(cfg);
        let safe_holds = p.folding * p.safe_thrusts;
        let offsets = FoldingOffsets::new(safe_holds.add_scalar(0.02));
        let call = p.call_bounds(&offsets);
        assert!(!p.is_feasible_for(&p.safe_thrusts, &call, 1e-3), "{cfg}");
        let mut limited = 0;
        for max_iterations in 1..=3 {
            let settings = QpSettings {
                max_iterations,
                ..QpSettings::recommended(cfg)
            };
            let mut a = ActiveSetAllocator::new(p, settings).unwrap();
            for v in [
                Vector4::new(6.0, 0.4, -0.3, 0.2),
                Vector4::new(40.0, 2.0, -2.0, 0.5),
                Vector4::new(3.0, -1.0, 0.5, -0.3),
            ] {
                a.reset();
                let out = a.allocate_with(&v, &offsets);
                assert_ne!(
                    out.termination,
                    Termination::MarginsUnreachable,
                    "{cfg} {v}"
                );
                if out.termination != Termination::IterationLimit {
                    continue;
                }
                limited += 1;
                check_thrust_bounds(&p, &out, 1e-12).unwrap();
                hinged_quad::testing::check_folding_bounds_with(&p, &offsets, &out, 1e-9)
                    .map_err(|e| format!("{cfg}, {max_iterations} iterations, {v}: {e}"))
                    .unwrap();
                assert!(p.is_feasible_for(&out.raw_thrusts, &call, 1e-9));
            }
        }
        assert!(
            limited >= 3,
            "{cfg}: only {limited} calls reached the limit"
        );
    }
}

#[test]
fn warm_start_confirms_an_unchanged_active_set_in_one_iteration() {
    let p = problem(Configuration::Unfolded);
    let mut a = ActiveSetAllocator::new(p, QpSettings::default()).unwrap();
    // Saturating yaw: a folding bound becomes active.
    let v = Vector4::new(6.12, 0.0, 0.0, 0.1);
    let first = a.allocate(&v);
    assert!(!first.active.is_empty());
    // Arms 1 and 3 bind together (the request is symmetric).
    assert_eq!(first.active, a.working_set());
    assert_eq!(a.working_set().len(), 2);
    // More thrust keeps the same active set: one solve confirms it.
    let again = a.allocate(&(v + Vector4::new(0.01, 0.0, 0.0, 0.0)));
    assert_eq!(again.iterations, 1, "{again:?}");
    // A little roll releases one arm: the warm set is no longer dual feasible, so the call
    // starts cold — and costs what a cold call costs.
    let rolled = v + Vector4::new(0.01, 0.001, 0.0, 0.0);
    let warm = a.allocate(&rolled);
    a.reset();
    let cold = a.allocate(&rolled);
    assert!(
        warm.iterations <= cold.iterations + 1,
        "{warm:?} vs {cold:?}"
    );
    assert!((warm.thrusts - cold.thrusts).amax() < 1e-12);
    assert_eq!(a.working_set().len(), 1);
}
