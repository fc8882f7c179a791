//! The comparison harness end to end: what the bounds buy in the multibody simulator, the two
//! QP solvers flying the same flight, the transitions of the tunnel and the gap, and the
//! report's files.

use hinged_quad::allocation::Method;
use hinged_quad::comparison::{
    report, run, ComparisonVehicle, Flyer, RunResult, RunSettings, RunSpec,
};
use hinged_quad::scenario::Scenario;
use hinged_quad::FoldingBoundSettings;

const EIGHT_FAST: Scenario = Scenario::FigureEight {
    omega: 2.75,
    cycles: 2,
};

/// Flies with the exact locked-arm bound (the comparison's default).
fn fly(scenario: Scenario, flyer: Flyer, folding_margin: f64) -> RunResult {
    fly_with(scenario, flyer, folding_margin, FoldingBoundSettings::EXACT)
}

fn fly_with(
    scenario: Scenario,
    flyer: Flyer,
    folding_margin: f64,
    folding_bounds: FoldingBoundSettings,
) -> RunResult {
    let spec = RunSpec {
        scenario,
        flyer,
        folding_margin,
        folding_bounds,
    };
    run(
        &ComparisonVehicle::experimental(),
        &spec,
        &RunSettings::default(),
    )
    .expect("the experimental vehicle flies every scenario")
}

/// The largest distance between two runs' centres of mass at the same instants, m (the runs
/// must have recorded the same instants).
fn largest_position_gap(a: &RunResult, b: &RunResult) -> f64 {
    assert_eq!(a.samples.len(), b.samples.len());
    a.samples
        .iter()
        .zip(&b.samples)
        .map(|(x, y)| {
            assert_eq!(x.time, y.time);
            (x.position - y.position).norm()
        })
        .fold(0.0, f64::max)
}

/// At ω = 2.75 rad/s the yaw torque reaches the folding bounds (sec:figEight). Without them
/// (pseudoinverse) arms swing tens of degrees; welded hinges cannot move. The paper's bounds
/// at δ = 0 let arms lift by a few degrees (they leave out the `ω²` terms the simulator
/// keeps) and need a 5 mN m margin to keep every arm on its stop; the exact locked-arm bound
/// does it at δ = 0, with the folding bound active less often than the margin needs.
#[test]
fn the_folding_bounds_keep_the_arms_on_their_stops_where_the_pseudoinverse_does_not() {
    let pinv = fly(EIGHT_FAST, Flyer::Hinged(Method::Pseudoinverse), 0.0);
    assert!(pinv.summary.folding_bound_active_fraction > 0.05);
    assert!(pinv.summary.unintended_hinge_events > 0);
    assert!(
        pinv.summary.unintended_hinge_max_deg > 20.0,
        "{:?}",
        pinv.summary
    );

    for kind in [
        Flyer::Hinged(Method::Hierarchical),
        Flyer::Hinged(Method::QpActiveSet),
    ] {
        let margin = fly_with(EIGHT_FAST, kind, 0.005, FoldingBoundSettings::PAPER);
        assert!(margin.summary.folding_bound_active_fraction > 0.05);
        assert_eq!(
            margin.summary.unintended_hinge_events, 0,
            "{:?}",
            margin.summary
        );
        assert_eq!(margin.summary.unintended_hinge_max_deg, 0.0);
        let bare = fly_with(EIGHT_FAST, kind, 0.0, FoldingBoundSettings::PAPER);
        assert!(
            (0.5..10.0).contains(&bare.summary.unintended_hinge_max_deg),
            "{:?}",
            bare.summary
        );
        let exact = fly(EIGHT_FAST, kind, 0.0);
        assert_eq!(exact.summary.folding_bounds, "exact");
        assert_eq!(
            exact.summary.unintended_hinge_events, 0,
            "{:?}",
            exact.summary
        );
        assert!(
            exact.summary.folding_bound_active_fraction
                < margin.summary.folding_bound_active_fraction,
            "exact {} vs paper with margin {}",
            exact.summary.folding_bound_active_fraction,
            margin.summary.folding_bound_active_fraction
        );
    }

    let conventional = fly(EIGHT_FAST, Flyer::Conventional, 0.0);
    assert_eq!(conventional.summary.folding_bound_active_fraction, 0.0);
    assert_eq!(conventional.summary.unintended_hinge_events, 0);
    assert!(conventional.samples.iter().all(|s| s.hinge_deg == [0.0; 4]));
    // Tracking: the same as the hinged vehicle's to a few centimetres (sec:figEight).
    let hinged = fly(EIGHT_FAST, Flyer::Hinged(Method::QpActiveSet), 0.0);
    let d =
        (conventional.summary.position_error_mean_m - hinged.summary.position_error_mean_m).abs();
    assert!(d < 0.03, "mean position errors differ by {d} m");
    assert!(!hinged.summary.failed && !conventional.summary.failed);
}

/// Differential: the active set and Clarabel solve the same QP, so they fly the same flight.
#[test]
fn the_active_set_and_clarabel_fly_the_same_figure_eight() {
    let a = fly(EIGHT_FAST, Flyer::Hinged(Method::QpActiveSet), 0.0);
    let b = fly(EIGHT_FAST, Flyer::Hinged(Method::QpClarabel), 0.0);
    let worst = largest_position_gap(&a, &b);
    assert!(worst < 1e-3, "trajectories differ by {worst} m");
    assert!(a.summary.allocation_time_median_us < b.summary.allocation_time_median_us);
}

/// The flight code's arithmetic: the f32 active set flies the f64 flight to a millimetre.
#[test]
fn the_f32_active_set_flies_the_f64_figure_eight() {
    let a = fly(EIGHT_FAST, Flyer::Hinged(Method::QpActiveSet), 0.005);
    let b = fly(EIGHT_FAST, Flyer::Hinged(Method::QpActiveSetF32), 0.005);
    let worst = largest_position_gap(&a, &b);
    assert!(worst < 1e-3, "f32 and f64 flights differ by {worst} m");
    assert_eq!(b.summary.unintended_hinge_events, 0);
}

#[test]
fn the_tunnel_folds_two_arms_flies_and_unfolds_without_unintended_hinge_motion() {
    let r = fly(Scenario::Tunnel, Flyer::Hinged(Method::QpActiveSet), 0.0);
    let names: Vec<_> = r.summary.transitions.iter().map(|t| t.name).collect();
    assert_eq!(names, ["fold_two_arms", "unfold_two_arms"]);
    let fold = r.summary.transitions[0]
        .arms_settled_after_s
        .expect("arms 2, 4 folded");
    let unfold = r.summary.transitions[1]
        .arms_settled_after_s
        .expect("arms unfolded");
    // Issue 11's targets: the fold no slower than the paper's immediate switch (0.19 s), the
    // unfold within 0.55 s (measured 0.37 s; sec:tunnel: 0.25 s and 0.5 s), arms 1 and 3
    // within 1° of their stops through both (measured 0° and 0.3°).
    assert!((0.1..=0.195).contains(&fold), "fold took {fold} s");
    assert!((0.2..=0.55).contains(&unfold), "unfold took {unfold} s");
    assert_eq!(r.summary.transitions[0].staying_arms_max_deg, 0.0);
    let swing = r.summary.transitions[1].staying_arms_max_deg;
    assert!(swing <= 1.0, "arms 1 and 3 swung {swing}°");
    let mid = r.samples.iter().find(|s| s.time > 6.0).unwrap();
    assert_eq!(mid.mode, "two_arms_folded_24");
    assert_eq!(mid.hinge_deg, [0.0, 90.0, 0.0, 90.0]);
    assert_eq!(r.summary.unintended_hinge_events, 0);
    let end = r.samples.last().unwrap();
    assert!(
        (end.position.x - 2.0).abs() < 0.1,
        "flew 2 m: {}",
        end.position
    );
    assert_eq!(end.hinge_deg, [0.0; 4]);
    assert!(!r.summary.failed);
}

#[test]
fn the_paper_s_immediate_unfold_kicks_the_staying_arms_off_their_stops() {
    // Without hinge measurements the unfold is the paper's immediate switch: arms 2 and 4
    // hit their unfolded stop at ≈ 38 rad/s and the inelastic impact swings arms 1 and 3 up
    // by ≈ 47° (held only by their own thrust), whatever the bounds.
    let spec = RunSpec {
        scenario: Scenario::Tunnel,
        flyer: Flyer::Hinged(Method::QpActiveSet),
        folding_margin: 0.0,
        folding_bounds: FoldingBoundSettings::EXACT,
    };
    let settings = RunSettings {
        measured_hinges: false,
        ..RunSettings::default()
    };
    let r = run(&ComparisonVehicle::experimental(), &spec, &settings).unwrap();
    let swing = r.summary.transitions[1].staying_arms_max_deg;
    assert!((45.0..50.0).contains(&swing), "arms 1 and 3 swung {swing}°");
    let unfold = r.summary.transitions[1].arms_settled_after_s.unwrap();
    assert!((0.5..0.55).contains(&unfold), "unfold took {unfold} s");
}

#[test]
fn the_gap_folds_all_four_arms_falls_unfolds_and_stops() {
    let r = fly(
        Scenario::VerticalGap,
        Flyer::Hinged(Method::QpActiveSet),
        0.0,
    );
    let t = &r.summary.transitions;
    assert_eq!(t.len(), 2);
    let fold = t[0].arms_settled_after_s.expect("folded");
    let unfold = t[1].arms_settled_after_s.expect("unfolded");
    // sec:vertGap: about 0.38 s to fold and 0.25 s to unfold at ∓1 N.
    assert!((0.15..0.6).contains(&fold), "fold took {fold} s");
    assert!((0.1..0.5).contains(&unfold), "unfold took {unfold} s");
    assert!(r
        .samples
        .iter()
        .any(|s| s.mode == "four_arms_folded" && s.hinge_deg == [90.0; 4]));
    // Ballistic while folded: the vehicle falls below where it folded.
    let folded_at = r
        .samples
        .iter()
        .find(|s| s.time >= t[0].commanded_at_s)
        .unwrap();
    let lowest = r
        .samples
        .iter()
        .map(|s| s.position.z)
        .fold(f64::MAX, f64::min);
    assert!(lowest < folded_at.position.z - 0.1);
    // It stops: at the end it holds the point where it unfolded.
    let end = r.samples.last().unwrap();
    assert!(
        (end.position - end.reference).norm() < 0.1,
        "{} vs {}",
        end.position,
        end.reference
    );
    assert_eq!(r.summary.unintended_hinge_events, 0);
}

#[test]
fn the_payload_is_carried_with_two_arms_folded() {
    let r = fly(Scenario::Payload, Flyer::Hinged(Method::Hierarchical), 0.0);
    assert!(r
        .samples
        .iter()
        .all(|s| s.mode == "two_arms_folded_24_payload"));
    assert!(r.summary.position_error_max_m < 0.15, "{:?}", r.summary);
    assert_eq!(r.summary.unintended_hinge_events, 0);
}

#[test]
fn the_report_holds_the_summary_keys_a_csv_per_run_and_readable_figures() {
    let runs = vec![
        fly(EIGHT_FAST, Flyer::Hinged(Method::Hierarchical), 0.0),
        fly(EIGHT_FAST, Flyer::Hinged(Method::Pseudoinverse), 0.0),
    ];
    let dir = std::env::temp_dir().join(format!("hinged-quad-report-{}", std::process::id()));
    let v = ComparisonVehicle::experimental();
    let files = report::write_report(&dir, &v.name, &v.model, &runs, 1.0, true).unwrap();
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
    let list = json.as_array().unwrap();
    assert_eq!(list.len(), 2);
    for key in [
        "scenario",
        "allocator",
        "position_error_mean_m",
        "position_error_max_m",
        "yaw_error_mean_deg",
        "yaw_error_max_deg",
        "unintended_hinge_events",
        "unintended_hinge_max_deg",
        "allocation_time_median_us",
        "folding_bounds",
        "folding_margin_nm",
    ] {
        assert!(list.iter().all(|o| o.get(key).is_some()), "missing {key}");
    }
    assert_eq!(list[1]["allocator"], "pinv");
    let csv = std::fs::read_to_string(dir.join("runs/figure_eight_w2.75__pinv.csv")).unwrap();
    let mut lines = csv.lines();
    let header: Vec<_> = lines.next().unwrap().split(',').collect();
    assert_eq!(header[0], "time_s");
    let rows: Vec<_> = lines.collect();
    assert_eq!(rows.len(), runs[1].samples.len());
    assert!(rows.iter().all(|r| r.split(',').count() == header.len()));
    let md = std::fs::read_to_string(dir.join("summary.md")).unwrap();
    assert!(md.contains("| figure_eight_w2.75 | pinv |"));
    for plot in ["_commands.svg", "_hinges.svg", "_trajectory.svg"] {
        let p = dir.join(format!("plots/figure_eight_w2.75__hierarchical{plot}"));
        let svg = std::fs::read_to_string(&p).unwrap();
        assert!(svg.starts_with("<svg") && svg.trim_end().ends_with("</svg>"));
        assert!(
            !svg.contains("NaN") && !svg.contains("inf"),
            "{}",
            p.display()
        );
    }
    assert!(files.files.iter().any(|f| f.ends_with("plots/sweep.svg")));
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_vehicle_without_payload_cannot_fly_the_payload_scenario() {
    let mut v = hinged_quad::vehicle_file::Vehicle::experimental();
    v.params.payload = None;
    let cv = ComparisonVehicle::new(&v).expect("valid vehicle");
    let spec = RunSpec {
        scenario: Scenario::Payload,
        flyer: Flyer::Hinged(Method::QpActiveSet),
        folding_margin: 0.0,
        folding_bounds: FoldingBoundSettings::EXACT,
    };
    let err = run(&cv, &spec, &RunSettings::default()).unwrap_err();
    assert!(err.to_string().contains("[payload]"), "{err}");
}

#[test]
fn the_plan_flies_every_allocator_that_applies_and_the_margins_once_more() {
    let plan = hinged_quad::comparison::plan(
        &[EIGHT_FAST, Scenario::Tunnel],
        &Flyer::ALL,
        &[0.0, 0.005],
        &[FoldingBoundSettings::EXACT, FoldingBoundSettings::PAPER],
    );
    // Eight: 6 flyers with the exact bound, the 4 that enforce it again with the paper's,
    // 2 with the paper's and δ; tunnel: the same without the conventional quadcopter.
    assert_eq!(plan.len(), (6 + 4 + 2) + (5 + 4 + 2));
    assert!(!plan
        .iter()
        .any(|r| r.scenario == Scenario::Tunnel && r.flyer == Flyer::Conventional));
    let with_margin: Vec<_> = plan.iter().filter(|r| r.folding_margin > 0.0).collect();
    assert_eq!(with_margin.len(), 4);
    assert!(with_margin
        .iter()
        .all(|r| r.folding_bounds == FoldingBoundSettings::PAPER));
    assert_eq!(
        plan.iter()
            .filter(|r| r.folding_bounds == FoldingBoundSettings::PAPER)
            .count(),
        2 * (4 + 2)
    );
    assert_eq!(
        Flyer::parse("qp-active-set").unwrap(),
        Flyer::Hinged(Method::QpActiveSet)
    );
    assert!(Flyer::parse("lp")
        .unwrap_err()
        .contains("unknown allocator `lp`"));
}

/// The yaw feed-forward comes from the library's setpoint: switching it off in the run
/// settings changes the flight (the LQR then lags the turning heading).
#[test]
fn the_yaw_feedforward_of_the_setpoint_changes_the_flight() {
    let scenario = Scenario::FigureEight {
        omega: 2.75,
        cycles: 1,
    };
    let vehicle = ComparisonVehicle::experimental();
    let spec = RunSpec {
        scenario,
        flyer: Flyer::Hinged(Method::QpActiveSet),
        folding_margin: 0.0,
        folding_bounds: FoldingBoundSettings::EXACT,
    };
    let off = RunSettings {
        yaw_feedforward: false,
        ..RunSettings::default()
    };
    let without = run(&vehicle, &spec, &off).unwrap();
    let with = run(&vehicle, &spec, &RunSettings::default()).unwrap();
    assert!(largest_position_gap(&with, &without) > 1e-3);
    assert!(
        with.summary.yaw_error_mean_deg * 2.0 < without.summary.yaw_error_mean_deg,
        "{} vs {}",
        with.summary.yaw_error_mean_deg,
        without.summary.yaw_error_mean_deg
    );
}

/// Bad input gets an error naming the setting, and no run starts (a NaN ω would otherwise
/// never end).
#[test]
fn bad_settings_and_scenarios_are_refused_by_name() {
    let v = ComparisonVehicle::experimental();
    let spec = |scenario| RunSpec {
        scenario,
        flyer: Flyer::Hinged(Method::Hierarchical),
        folding_margin: 0.0,
        folding_bounds: FoldingBoundSettings::EXACT,
    };
    for (scenario, field) in [
        (
            Scenario::FigureEight {
                omega: f64::NAN,
                cycles: 10,
            },
            "figure_eight.omega",
        ),
        (
            Scenario::FigureEight {
                omega: -1.0,
                cycles: 10,
            },
            "figure_eight.omega",
        ),
        (
            Scenario::FigureEight {
                omega: 2.0,
                cycles: 0,
            },
            "figure_eight.cycles",
        ),
        (
            Scenario::FigureEight {
                omega: 0.01,
                cycles: 10,
            },
            "duration_s",
        ),
    ] {
        let e = run(&v, &spec(scenario), &RunSettings::default()).unwrap_err();
        assert!(e.to_string().starts_with(field), "{e}");
    }
    let mut s = RunSettings::default();
    s.simulator.step = 0.0;
    let e = run(&v, &spec(Scenario::Tunnel), &s).unwrap_err();
    assert!(e.to_string().starts_with("simulator.step = 0"), "{e}");
    let s = RunSettings {
        record_interval: f64::INFINITY,
        ..RunSettings::default()
    };
    assert!(run(&v, &spec(Scenario::Tunnel), &s).is_err());
    let mut bad = spec(Scenario::Tunnel);
    bad.folding_margin = f64::NAN;
    let e = run(&v, &bad, &RunSettings::default()).unwrap_err();
    assert!(e.to_string().starts_with("folding_margin = NaN"), "{e}");
}

/// Carrying the payload with the flight model's inertias from three sources: the measured ones
/// (the shipped tensor entries, `I_xy > 0` with arms 2 and 4 folded), the ones derived from
/// the parts (the simulator's bodies), and the two-arms product of inertia as the source
/// prints it (`I_xy < 0`, a CAD product `P_xy = +Σ m x y`). The measured and the derived
/// inertias agree (measured: mean 2.12 / 2.10 cm, largest 5.73 / 5.68 cm); the printed sign
/// tracks worse (measured: mean 2.86 cm, largest 7.89 cm).
#[test]
fn the_measured_inertias_track_the_payload_as_the_parts_do_and_the_printed_sign_does_not() {
    let fly_payload = |source, printed_sign: bool| {
        let mut v = hinged_quad::vehicle_file::Vehicle::experimental();
        v.params.inertia.source = source;
        if printed_sign {
            let pl = v.params.payload.as_mut().unwrap();
            for j in [
                &mut v.params.inertia.two_arms_folded_24,
                &mut pl.vehicle_inertia,
            ] {
                j[(0, 1)] = -j[(0, 1)];
                j[(1, 0)] = -j[(1, 0)];
            }
        }
        let cv = ComparisonVehicle::new(&v).expect("valid vehicle");
        let spec = RunSpec {
            scenario: Scenario::Payload,
            flyer: Flyer::Hinged(Method::QpActiveSet),
            folding_margin: 0.0,
            folding_bounds: FoldingBoundSettings::EXACT,
        };
        run(&cv, &spec, &RunSettings::default()).unwrap().summary
    };
    let measured = fly_payload(hinged_quad::InertiaSource::Measured, false);
    let derived = fly_payload(hinged_quad::InertiaSource::Derived, false);
    let printed = fly_payload(hinged_quad::InertiaSource::Measured, true);
    println!(
        "payload: measured inertias {:.4} / {:.4} m, derived {:.4} / {:.4} m, printed sign {:.4} / {:.4} m",
        measured.position_error_mean_m,
        measured.position_error_max_m,
        derived.position_error_mean_m,
        derived.position_error_max_m,
        printed.position_error_mean_m,
        printed.position_error_max_m
    );
    assert!((0.019..0.023).contains(&measured.position_error_mean_m));
    assert!((0.019..0.023).contains(&derived.position_error_mean_m));
    assert!((measured.position_error_max_m - derived.position_error_max_m).abs() < 0.002);
    assert!(printed.position_error_max_m > measured.position_error_max_m + 0.01);
    assert!(printed.position_error_mean_m > measured.position_error_mean_m + 0.004);
    assert_eq!(measured.unintended_hinge_events, 0);
    assert_eq!(derived.unintended_hinge_events, 0);
}

/// The whole default campaign with the exact bound at δ = 0 (`.ci/run` runs it in release;
/// about 15 s on two cores): no unintended hinge motion for any allocator that enforces the
/// bounds, in every figure eight of the sweep and the tunnel, gap and payload runs; the
/// paper's bound at δ = 0 lets arms lift in the same sweep.
#[test]
#[ignore = "long: the whole sweep; run with --release -- --ignored"]
fn the_exact_bound_keeps_every_arm_on_its_stop_in_the_whole_campaign() {
    let flyers: Vec<Flyer> = Flyer::ALL
        .into_iter()
        .filter(|f| f.enforces_folding_bounds())
        .collect();
    let plan = hinged_quad::comparison::plan(
        &Scenario::default_set(),
        &flyers,
        &[],
        &[FoldingBoundSettings::EXACT, FoldingBoundSettings::PAPER],
    );
    let results = hinged_quad::comparison::run_all(
        &ComparisonVehicle::experimental(),
        &plan,
        &RunSettings::default(),
        2,
        &|_, _, _| {},
    );
    let mut paper_events = 0;
    for r in results {
        let s = r.expect("every run flies").summary;
        if s.folding_bounds == "exact" {
            assert_eq!(
                s.unintended_hinge_events,
                0,
                "{} with {}: {} events, {:.3}°",
                s.scenario,
                s.label(),
                s.unintended_hinge_events,
                s.unintended_hinge_max_deg
            );
        } else {
            paper_events += s.unintended_hinge_events;
        }
    }
    assert!(paper_events > 100, "paper's bound: {paper_events} events");
}

/// The README's comparison findings (its opening section), on the default comparison's own
/// runs: the whole sweep, the tunnel, the gap and the payload with every flyer, the exact and
/// the paper's bounds, and the paper's bound again at δ = 5 mN m (165 runs, ≈ 25 s in
/// release). Release only; `.ci/run` runs it; its output is committed in
/// `tests/logs/comparison_findings.log`:
///
/// ```sh
/// cargo test --release --test comparison -- --ignored --nocapture the_default_comparison_reproduces_the_readme_findings
/// ```
#[test]
#[ignore = "release: flies the default comparison (165 runs)"]
fn the_default_comparison_reproduces_the_readme_findings() {
    let plan = hinged_quad::comparison::plan(
        &Scenario::default_set(),
        &Flyer::ALL,
        &[0.005],
        &[FoldingBoundSettings::EXACT, FoldingBoundSettings::PAPER],
    );
    assert_eq!(plan.len(), 165, "the README's run count");
    let results: Vec<RunResult> = hinged_quad::comparison::run_all(
        &ComparisonVehicle::experimental(),
        &plan,
        &RunSettings::default(),
        2,
        &|_, _, _| {},
    )
    .into_iter()
    .map(|r| r.expect("every run flies"))
    .collect();
    let find = |scenario: &str, label: &str| {
        results
            .iter()
            .map(|r| &r.summary)
            .find(|s| s.scenario == scenario && s.label() == label)
            .unwrap_or_else(|| panic!("no run {scenario} / {label}"))
    };
    let omegas: Vec<f64> = (0..=10).map(|k| 2.0 + 0.25 * k as f64).collect();
    let eight = |w: f64| format!("figure_eight_w{w:.2}");
    println!("ω | pinv max° | paper δ=0 events, max° | paper δ=5m events | exact events | pos mean qp − conv cm | yaw max qp / conv °");
    let mut largest_position_gap_cm: f64 = 0.0;
    for &w in &omegas {
        let e = eight(w);
        let (pinv, paper, margin, exact, conv) = (
            find(&e, "pinv"),
            find(&e, "qp_active_set paper"),
            find(&e, "qp_active_set paper δ=0.005"),
            find(&e, "qp_active_set"),
            find(&e, "conventional"),
        );
        let gap_cm = 100.0 * (exact.position_error_mean_m - conv.position_error_mean_m).abs();
        largest_position_gap_cm = largest_position_gap_cm.max(gap_cm);
        println!(
            "{w:.2} | {:.1} | {}, {:.2} | {} | {} | {gap_cm:.2} | {:.2} / {:.2}",
            pinv.unintended_hinge_max_deg,
            paper.unintended_hinge_events,
            paper.unintended_hinge_max_deg,
            margin.unintended_hinge_events,
            exact.unintended_hinge_events,
            exact.yaw_error_max_deg,
            conv.yaw_error_max_deg
        );
    }
    for &w in &omegas {
        let e = eight(w);
        let (pinv, exact, conv) = (
            find(&e, "pinv"),
            find(&e, "qp_active_set"),
            find(&e, "conventional"),
        );
        // The exact bound: every arm on its stop at δ = 0, every enforcing allocator.
        for label in [
            "qp_active_set",
            "qp_active_set_f32",
            "qp_clarabel",
            "hierarchical",
        ] {
            assert_eq!(find(&e, label).unintended_hinge_events, 0, "{e} {label}");
        }
        // The paper's bound with δ = 5 mN m: clean up to ω = 4.25.
        if w <= 4.25 + 1e-9 {
            for label in ["qp_active_set paper δ=0.005", "hierarchical paper δ=0.005"] {
                assert_eq!(find(&e, label).unintended_hinge_events, 0, "{e} {label}");
            }
        }
        // Without bounds, arms swing fully from ω = 3 (a folded arm sits at 90°).
        if w >= 3.0 - 1e-9 {
            assert!(
                pinv.unintended_hinge_max_deg > 80.0,
                "{e}: pinv {}",
                pinv.unintended_hinge_max_deg
            );
        }
        // The yaw crossover: not higher than the conventional's up to 3.25 rad/s (equal
        // where no folding bound binds), higher from 3.5.
        if w <= 3.25 + 1e-9 {
            assert!(
                exact.yaw_error_max_deg <= conv.yaw_error_max_deg + 1e-3,
                "{e}"
            );
        } else if w >= 3.5 - 1e-9 {
            assert!(exact.yaw_error_max_deg > conv.yaw_error_max_deg, "{e}");
        }
    }
    // Stated: 66° (pinv at 2.75); 2.4° and 100 events (paper δ = 0 at 2.75); 28° at 4.25;
    // 1.2 cm (position mean against the conventional quadcopter at every ω; measured 1.17).
    let pinv = find(&eight(2.75), "pinv").unintended_hinge_max_deg;
    assert!((pinv - 66.0).abs() < 1.0, "pinv at 2.75: {pinv}°");
    let paper = find(&eight(2.75), "qp_active_set paper");
    assert!(
        (paper.unintended_hinge_max_deg - 2.4).abs() < 0.1,
        "{}",
        paper.unintended_hinge_max_deg
    );
    assert!(
        paper.unintended_hinge_events.abs_diff(100) <= 5,
        "{}",
        paper.unintended_hinge_events
    );
    let paper_425 = find(&eight(4.25), "qp_active_set paper").unintended_hinge_max_deg;
    assert!(
        (paper_425 - 28.0).abs() < 1.0,
        "paper δ=0 at 4.25: {paper_425}°"
    );
    assert!(
        largest_position_gap_cm <= 1.25,
        "position gap {largest_position_gap_cm} cm"
    );
    // The tunnel's unfold under the approach law: arms 1 and 3 within 1° (measured 0.3°) of
    // their stops, every enforcing allocator.
    for name in [
        "qp_active_set",
        "qp_active_set_f32",
        "qp_clarabel",
        "hierarchical",
    ] {
        let tunnel = find("tunnel", name);
        let unfold = tunnel
            .transitions
            .iter()
            .find(|t| t.name.starts_with("unfold"))
            .expect("the tunnel unfolds");
        println!(
            "tunnel unfold ({name}): staying arms {:.2}°, {:.2} s",
            unfold.staying_arms_max_deg,
            unfold.arms_settled_after_s.unwrap_or(f64::NAN)
        );
        assert!(
            unfold.staying_arms_max_deg <= 1.0,
            "{name}: {}",
            unfold.staying_arms_max_deg
        );
        assert!(unfold.arms_settled_after_s.is_some_and(|t| t <= 0.55));
    }
}
