//! Exact certificates: the design certificate of the embedded vehicle against the paper's
//! numbers, the independent checker against corrupted certificates, and the allocation
//! certificates over the differential test's requests.
//!
//! The full allocation run (10⁵ requests per configuration) has its output committed in
//! `tests/logs/allocation_certificates.log`:
//!
//! ```sh
//! cargo test --release --test certificates -- --ignored --nocapture
//! ```

use std::sync::OnceLock;

use hinged_quad::allocation::{
    ActiveSetAllocator, AllocationProblem, AllocationSettings, Allocator, ClarabelAllocator,
    FoldingOffsets, QpSettings, Termination,
};
use hinged_quad::certificate::allocation::CertifiedQp;
use hinged_quad::certificate::checker::check_design;
use hinged_quad::certificate::design::{certify_design, summary};
use hinged_quad::certificate::exact_model::ExactParams;
use hinged_quad::certificate::rational::{from_text, parse_decimal, to_text, Q};
use hinged_quad::folding_bounds::ForceModel;
use hinged_quad::testing::RequestGenerator;
use hinged_quad::{Configuration, VehicleModel, VehicleParams};
use serde_json::Value;

/// The configurations that can hover (all but four arms folded).
const HOVERING: [Configuration; 4] = [
    Configuration::Unfolded,
    Configuration::TwoArmsFolded24,
    Configuration::TwoArmsFolded13,
    Configuration::TwoArmsFolded24Payload,
];

fn certificate() -> &'static Value {
    static DOC: OnceLock<Value> = OnceLock::new();
    DOC.get_or_init(|| {
        let p = ExactParams::from_params(&VehicleParams::experimental()).unwrap();
        certify_design("experimental", p, ForceModel::ThrustAlongBodyZ).unwrap()
    })
}

fn q(s: &str) -> Q {
    parse_decimal(s).unwrap()
}

fn exact(v: &Value) -> Q {
    from_text(v.as_str().unwrap_or_else(|| panic!("not a rational: {v}"))).unwrap()
}

/// `x` rounds to `printed` at the printed digits: `|x − printed| ≤ ½ ulp of the last digit`.
fn rounds_to(x: &Q, printed: &str) -> bool {
    let digits = printed.split_once('.').map_or(0, |(_, f)| f.len());
    let half_ulp = Q::new(
        5.into(),
        num_bigint::BigInt::from(10).pow(digits as u32 + 1),
    );
    let d = x - q(printed);
    d <= half_ulp && -d <= half_ulp
}

#[test]
fn the_yaw_authority_reduction_is_proven_to_every_printed_digit() {
    // sec:vehicleAgility: 0.35867 of the conventional 0.105289 N m is lost, 0.067525 remains.
    let s = summary(certificate(), true);
    let tz = &s["configurations"]["unfolded"]["authority"]["tau_z"];
    assert!(rounds_to(&exact(&tz["thrust_only"]), "0.105289"), "{tz}");
    assert!(rounds_to(&exact(&tz["with_folding"]), "0.067525"), "{tz}");
    let r = exact(&s["unfolded_yaw_authority_reduction"]);
    assert!(rounds_to(&r, "0.35867"), "{}", to_text(&r));
}

#[test]
fn hover_is_proven_feasible_in_every_hovering_configuration_and_impossible_with_four_arms() {
    let s = summary(certificate(), true);
    for cfg in HOVERING {
        let c = &s["configurations"][cfg.name()];
        assert_eq!(c["hover_feasible"], Value::Bool(true), "{cfg}: {c}");
        assert!(exact(&c["hover_margin_n_m"]) > q("0.05"), "{cfg}: {c}");
    }
    // Unfolded, δ* is W_u's c_f m g (every arm equally loaded at the unique hover thrusts):
    // the f64 unit test's value 0.0880 N m.
    let unfolded = exact(&s["configurations"]["unfolded"]["hover_margin_n_m"]);
    assert!(rounds_to(&unfolded, "0.0880"), "{}", to_text(&unfolded));
    let four = &certificate()["configurations"]["four_arms_folded"]["hover_margin"];
    assert_eq!(four["status"], "infeasible", "{four}");
    assert_eq!(
        s["configurations"]["four_arms_folded"]["hover_feasible"],
        Value::Null
    );
}

#[test]
fn the_arm_angle_conditions_and_the_aggregate_bound_finding_are_proven() {
    let s = summary(certificate(), true);
    let a = &s["arm_angle"]["two_arms_folded_24"];
    for key in ["angle_condition", "thrust_condition", "design_angle"] {
        assert_eq!(a[key], "proven", "{key}: {a}");
    }
    let payload = &s["arm_angle"]["two_arms_folded_24_payload"];
    assert_eq!(payload["angle_condition"], "proven");
    assert_eq!(payload["design_angle"], "not applicable");
    assert_eq!(
        s["aggregate_bound"]["implies_per_arm_rows"],
        Value::Bool(true)
    );
    // The counterexample has τ_x τ_y τ_z < 0 (the sign pattern no row sees against it).
    let v: Vec<Q> = s["aggregate_bound"]["converse_counterexample"]
        .as_array()
        .unwrap()
        .iter()
        .map(exact)
        .collect();
    assert!(&v[1] * &v[2] * &v[3] < Q::from_integer(0.into()));
}

#[test]
fn the_checker_accepts_the_certificate_and_both_force_models() {
    let r = check_design(certificate());
    assert!(r.verified, "{:?}", r.failures);
    assert_eq!(r.checked, 5 * 17 + 20);
    let p = ExactParams::from_params(&VehicleParams::experimental()).unwrap();
    let full = certify_design("experimental", p, ForceModel::FullThrustVector).unwrap();
    let r = check_design(&full);
    assert!(r.verified, "{:?}", r.failures);
    // A certificate for one force model does not pass as the other's.
    let mut swapped = full.clone();
    swapped["force_model"] = "paper".into();
    assert!(!check_design(&swapped).verified);
}

/// Applies `corrupt` to a copy and expects the checker to reject it with a failure that
/// mentions `expect`.
fn rejects(what: &str, expect: &str, corrupt: impl FnOnce(&mut Value)) {
    let mut doc = certificate().clone();
    corrupt(&mut doc);
    let r = check_design(&doc);
    assert!(!r.verified, "{what}: accepted");
    assert!(
        r.failures.iter().any(|f| f.contains(expect)),
        "{what}: failures {:?} lack {expect:?}",
        r.failures
    );
}

fn bump(v: &mut Value, by: &str) {
    let x = exact(v) + q(by);
    *v = Value::String(to_text(&x));
}

#[test]
fn the_checker_rejects_every_corrupted_certificate() {
    let yaw = "authority/tau_z/positive/with_folding";
    rejects("a perturbed multiplier", "unfolded: authority/tau_z", |d| {
        let y = &mut d["configurations"]["unfolded"][yaw]["y_le"];
        let k = y.as_array().unwrap().iter().position(|e| e != "0").unwrap();
        bump(&mut y[k], "0.001");
    });
    rejects("a wrong optimum", "the stated optimum", |d| {
        bump(
            &mut d["configurations"]["unfolded"][yaw]["value"],
            "0.000001",
        )
    });
    rejects("a moved primal point", "unfolded: authority/tau_z", |d| {
        bump(&mut d["configurations"]["unfolded"][yaw]["x"][0], "0.001")
    });
    rejects(
        "a negative multiplier",
        "negative inequality multiplier",
        |d| d["configurations"]["unfolded"]["hover_margin"]["y_le"][0] = "-1".into(),
    );
    rejects(
        "an infeasible claim made optimal",
        "four_arms_folded: hover_margin",
        |d| d["configurations"]["four_arms_folded"]["hover_margin"]["status"] = "optimal".into(),
    );
    rejects("a Farkas vector without sign", "Farkas", |d| {
        let y = &mut d["configurations"]["four_arms_folded"]["hover_margin"]["y_eq"][0];
        let x = -exact(y);
        *y = Value::String(to_text(&x));
    });
    rejects("a changed vehicle decimal", "unfolded", |d| {
        bump(&mut d["vehicle"]["kappa_forward"], "0.0001")
    });
    rejects("a changed hinge rotation", "hinge rotation", |d| {
        bump(&mut d["rotation"]["half_angle_tangent"], "0.0001")
    });
    rejects("a missing claim", "missing or malformed", |d| {
        d["configurations"]["unfolded"]
            .as_object_mut()
            .unwrap()
            .remove(yaw);
    });
    rejects("a shifted sine enclosure", "sin_theta", |d| {
        bump(&mut d["arm_angle"]["sin_theta"]["lo"], "0.00001");
        bump(&mut d["arm_angle"]["sin_theta"]["hi"], "0.00001");
    });
    rejects("a square root that is not one", "sqrt2", |d| {
        d["arm_angle"]["sqrt2"]["hi"] = "7/5".into()
    });
    rejects("a flipped verdict", "angle_condition", |d| {
        d["arm_angle"]["configurations"]["two_arms_folded_24"]["angle_condition"]["verdict"] =
            "refuted".into()
    });
    rejects("a non-counterexample", "counterexample", |d| {
        let v = &mut d["aggregate_bound"]["counterexample"][3];
        let x = -exact(v);
        *v = Value::String(to_text(&x));
    });
    rejects("a perturbed W", "W M ≠ G", |d| {
        bump(&mut d["aggregate_bound"]["w"][0][1], "0.001")
    });
    rejects("another format", "not a", |d| d["format"] = "v0".into());
}

/// Largest certified distance (N) of the active set's and Clarabel's answers over `cases`
/// differential-test requests of `cfg`; every active-set answer is asserted within
/// `ACTIVE_SET_DISTANCE` f_max and exactly feasible to `ACTIVE_SET_INFEASIBILITY`.
fn certify_allocations(
    cfg: Configuration,
    cases: usize,
    seed: u64,
) -> (f64, f64, f64, usize, usize) {
    let model = VehicleModel::<f64>::experimental();
    let problem = AllocationProblem::new(&model, cfg, &AllocationSettings::default()).unwrap();
    let settings = QpSettings::recommended(cfg);
    let mut active = ActiveSetAllocator::new(problem, settings).unwrap();
    let mut clarabel = ClarabelAllocator::new(problem, settings).unwrap();
    let qp = CertifiedQp::new(&problem, &settings, &FoldingOffsets::none()).unwrap();
    let f_max = model.params.propeller.thrust_max;
    let mut gen = RequestGenerator::new(seed);
    let (mut worst, mut worst_infeasible, mut worst_clarabel) = (0.0f64, 0.0f64, 0.0f64);
    let mut clarabel_failed = 0;
    let mut exact_optimum = 0;
    for _ in 0..cases {
        let (kind, v) = gen.next_request(&problem);
        let a = active.allocate(&v);
        assert_eq!(a.termination, Termination::Optimal, "{cfg} {kind:?} {v}");
        let c = qp.certify(&v, &a.thrusts).unwrap();
        let inf = hinged_quad::certificate::rational::to_f64(&c.infeasibility);
        assert!(
            c.distance_bound <= ACTIVE_SET_DISTANCE * f_max,
            "{cfg} {kind:?} {v}: certified distance {:e} N",
            c.distance_bound
        );
        assert!(
            inf <= ACTIVE_SET_INFEASIBILITY * f_max,
            "{cfg} {kind:?} {v}: {inf:e}"
        );
        worst = worst.max(c.distance_bound);
        exact_optimum += usize::from(c.optimum_exact);
        worst_infeasible = worst_infeasible.max(inf);
        let b = clarabel.allocate(&v);
        if b.termination == Termination::Optimal {
            let cb = qp.certify(&v, &b.thrusts).unwrap();
            worst_clarabel = worst_clarabel.max(cb.distance_bound);
        } else {
            clarabel_failed += 1;
        }
    }
    (
        worst / f_max,
        worst_infeasible / f_max,
        worst_clarabel / f_max,
        clarabel_failed,
        exact_optimum,
    )
}

/// Asserted on every active-set answer: certified `‖u − u*‖ ≤` this × f_max.
const ACTIVE_SET_DISTANCE: f64 = 1e-13;
/// Asserted: no row broken by more than this × f_max (rounding of the returned thrusts).
const ACTIVE_SET_INFEASIBILITY: f64 = 1e-15;

#[test]
fn every_active_set_allocation_is_certified_near_the_true_optimum() {
    for cfg in Configuration::ALL {
        let (d, inf, dc, failed, exact) = certify_allocations(cfg, 400, 0xce47);
        println!(
            "{cfg}: active set ≤ {d:.2e} f_max (infeasible ≤ {inf:.1e}, {exact} optima exact), Clarabel ≤ {dc:.2e} f_max ({failed} failed)"
        );
    }
}

#[test]
fn a_degenerate_answer_near_zero_thrust_is_certified_exactly() {
    // u* at the vertex u = 0 of the unfolded box where the folding rows meet it too (eight
    // rows tight, four variables): found once by the full run.
    let model = VehicleModel::<f64>::experimental();
    let cfg = Configuration::Unfolded;
    let problem = AllocationProblem::new(&model, cfg, &AllocationSettings::default()).unwrap();
    let settings = QpSettings::recommended(cfg);
    let mut active = ActiveSetAllocator::new(problem, settings).unwrap();
    let qp = CertifiedQp::new(&problem, &settings, &FoldingOffsets::none()).unwrap();
    let v = nalgebra::Vector4::new(
        0.0000000015764442228117674,
        -0.00000000003392437524424138,
        0.000000000021008953907938938,
        0.000000000018416643959279088,
    );
    let a = active.allocate(&v);
    let c = qp.certify(&v, &a.thrusts).unwrap();
    assert!(c.optimum_exact, "{c:?}");
    assert!(c.distance_bound <= ACTIVE_SET_DISTANCE * 7.8, "{c:?}");
}

#[test]
#[ignore = "10⁵ requests per configuration: minutes; output in tests/logs/allocation_certificates.log"]
fn every_active_set_allocation_is_certified_on_the_full_differential_set() {
    println!("certified distance to the QP's optimum, 10⁵ differential requests per configuration");
    println!("(RequestGenerator seed 0xd1ff, the differential test's kinds in turn)");
    let results: Vec<_> = std::thread::scope(|scope| {
        let handles: Vec<_> = Configuration::ALL
            .map(|cfg| scope.spawn(move || (cfg, certify_allocations(cfg, 100_000, 0xd1ff))))
            .into_iter()
            .collect();
        handles.into_iter().map(|h| h.join().unwrap()).collect()
    });
    for (cfg, (d, inf, dc, failed, exact)) in results {
        println!(
            "{cfg:<28} active set max {d:.3e} f_max ({exact} optima found exactly), max row violation {inf:.1e} f_max; Clarabel max {dc:.3e} f_max ({failed} Clarabel failures)"
        );
    }
}

#[test]
fn the_committed_certificate_of_the_embedded_vehicle_checks_and_is_current() {
    // proofs/experimental.certificate.json: regenerate with
    // `cargo run --release -- certify --out DIR` and copy DIR/certificate.json.
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/proofs/experimental.certificate.json"
    ))
    .unwrap();
    let committed: Value = serde_json::from_str(&text).unwrap();
    let r = check_design(&committed);
    assert!(r.verified, "{:?}", r.failures);
    let mut current = certificate().clone();
    current["vehicle_name"] = committed["vehicle_name"].clone();
    assert!(
        current == committed,
        "the committed certificate is stale: regenerate it"
    );
}

mod perturbed {
    use super::*;
    use hinged_quad::testing::{configuration, perturbed_vehicle, request_for, RequestKind};
    use proptest::prelude::*;

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(24))]

        /// On perturbed vehicles, with a folding margin δ ∈ [0, 10 mN m] and an idle margin,
        /// a warm-started sequence of 16 requests of every kind: every answer the active set
        /// calls optimal is certified within 1e-12 f_max of the exact optimum.
        #[test]
        fn active_set_answers_are_certified_optimal_on_perturbed_vehicles_and_margins(
            p in perturbed_vehicle(),
            cfg in configuration(),
            delta in 0.0f64..0.01,
            idle in 0.0f64..0.2,
            units in prop::collection::vec(prop::array::uniform9(0.0f64..1.0), 16),
        ) {
            let Ok(model) = VehicleModel::<f64>::new(p) else { return Ok(()) };
            let settings = AllocationSettings { folding_margin: delta, idle_margin: idle, relax_unreachable_margins: true };
            let Ok(problem) = AllocationProblem::new(&model, cfg, &settings) else { return Ok(()) };
            let qp_settings = QpSettings::recommended(cfg);
            let Ok(qp) = CertifiedQp::new(&problem, &qp_settings, &FoldingOffsets::none()) else {
                return Ok(()); // no interior (δ beyond what the box allows): nothing to certify
            };
            let mut active = ActiveSetAllocator::new(problem, qp_settings).unwrap();
            let f_max = model.params.propeller.thrust_max;
            const KINDS: [RequestKind; 4] = [
                RequestKind::Inside, RequestKind::Boundary, RequestKind::FarOutside, RequestKind::NearZero,
            ];
            for (k, unit) in units.iter().enumerate() {
                let v = request_for(&problem, KINDS[k % 4], unit);
                let a = active.allocate(&v);
                if a.termination != Termination::Optimal {
                    continue;
                }
                let c = qp.certify(&v, &a.thrusts).unwrap();
                prop_assert!(
                    c.distance_bound <= 1e-12 * f_max,
                    "{cfg} request {k} {v}: certified distance {:e} N", c.distance_bound
                );
            }
        }
    }
}

#[test]
fn the_f64_hover_authority_agrees_with_the_exact_lps_in_every_hovering_configuration() {
    // Two independent computations: the closed-form line reduction of `analysis::agility`
    // (f64, along M⁻¹'s columns) and the exact vertex-enumeration LPs of the certificate.
    use hinged_quad::analysis::agility::hover_authority;
    use hinged_quad::thrust_bounds::ThrustBounds;
    let model = VehicleModel::<f64>::experimental();
    let s = summary(certificate(), true);
    for cfg in HOVERING {
        let c = model.configuration(cfg).unwrap();
        let bounds = ThrustBounds::for_configuration(cfg, &model.params.propeller, 0.0);
        for (with, key) in [(false, "thrust_only"), (true, "with_folding")] {
            let a = hover_authority(c, &bounds, with, model.params.gravity).unwrap();
            let ex = |group: &str, axis: &str| {
                hinged_quad::certificate::rational::to_f64(&exact(
                    &s["configurations"][cfg.name()][group][axis][key],
                ))
            };
            let pairs = [
                (a.ranges[1].high, ex("authority", "tau_x")),
                (a.ranges[1].low, ex("authority_negative", "tau_x")),
                (a.ranges[2].high, ex("authority", "tau_y")),
                (a.ranges[2].low, ex("authority_negative", "tau_y")),
                (a.ranges[3].high, ex("authority", "tau_z")),
                (a.ranges[3].low, ex("authority_negative", "tau_z")),
                (a.f_sigma_max, ex("authority", "f_sigma")),
                (a.f_sigma_min, ex("authority_negative", "f_sigma")),
            ];
            for (k, (f64_value, exact_value)) in pairs.iter().enumerate() {
                assert!(
                    (f64_value - exact_value).abs() <= 1e-12 * (1.0 + exact_value.abs()),
                    "{cfg} {key} #{k}: f64 {f64_value} vs exact {exact_value}"
                );
            }
        }
    }
}

#[test]
fn a_moved_answer_is_certified_at_least_as_far_from_the_optimum_as_it_was_moved() {
    // Soundness, whichever path the certificate takes (exact optimum or dual bound): thrusts
    // moved by d from the active set's optimal answer are certified at distance ≥ |d| − the
    // answer's own certified distance.
    let model = VehicleModel::<f64>::experimental();
    let mut gen = RequestGenerator::new(0x5eed);
    for cfg in Configuration::ALL {
        let problem = AllocationProblem::new(&model, cfg, &AllocationSettings::default()).unwrap();
        let settings = QpSettings::recommended(cfg);
        let mut active = ActiveSetAllocator::new(problem, settings).unwrap();
        let qp = CertifiedQp::new(&problem, &settings, &FoldingOffsets::none()).unwrap();
        for k in 0..20 {
            let (_, v) = gen.next_request(&problem);
            let a = active.allocate(&v);
            let own = qp.certify(&v, &a.thrusts).unwrap().distance_bound;
            let step = 1e-3 * (1.0 + k as f64 % 3.0);
            let d = nalgebra::Vector4::from_fn(|i, _| if (i + k) % 2 == 0 { step } else { -step });
            let moved = problem.bounds.clamp(&(a.thrusts + d));
            let c = qp.certify(&v, &moved).unwrap();
            let true_move = (moved - a.thrusts).norm();
            assert!(
                c.distance_bound >= true_move - own - 1e-12,
                "{cfg} #{k}: certified {:e} < moved {true_move:e}",
                c.distance_bound
            );
        }
    }
}
