//! Exact certificates: the design certificate of the embedded vehicle against the paper's
//! numbers; the independent checker against the issue's forgeries, a systematic mutation of
//! every field of a genuine certificate and the planted checker bugs nothing caught before;
//! the allocation certificates over the differential test's requests.
//!
//! The full allocation run (10⁵ requests per configuration) has its output committed in
//! `tests/logs/allocation_certificates.log`:
//!
//! ```sh
//! cargo test --release --test certificates -- --ignored full_differential --nocapture
//! ```

use std::sync::OnceLock;

use hinged_quad::allocation::{
    ActiveSetAllocator, AllocationProblem, AllocationSettings, Allocator, ClarabelAllocator,
    FoldingOffsets, QpSettings, Termination,
};
use hinged_quad::certificate::allocation::CertifiedQp;
use hinged_quad::certificate::checker::{check_certificate_text, check_document};
use hinged_quad::certificate::claims::Claim;
use hinged_quad::certificate::design::{certify_design, ArmAngleEnclosures};
use hinged_quad::certificate::document::{CheckError, Failure, ENCLOSURE_BITS};
use hinged_quad::certificate::exact_model::{ExactModel, ExactParams};
use hinged_quad::certificate::lp::LpCertificate;
use hinged_quad::certificate::rational::{
    from_text, int, parse_decimal, sin_cos_enclosure, solve, to_text, Enclosure, Q,
};
use hinged_quad::certificate::report::Report;
use hinged_quad::certificate::vehicle_digest::vehicle_digest;
use hinged_quad::folding_bounds::ForceModel;
use hinged_quad::testing::RequestGenerator;
use hinged_quad::{Configuration, VehicleModel, VehicleParams};
use num_traits::{Signed, Zero};
use serde_json::{json, Value};

/// The configurations that can hover (all but four arms folded).
const HOVERING: [Configuration; 4] = [
    Configuration::Unfolded,
    Configuration::TwoArmsFolded24,
    Configuration::TwoArmsFolded13,
    Configuration::TwoArmsFolded24Payload,
];

const NAME: &str = "Bucki-Tang-Mueller experimental vehicle";

fn experimental() -> ExactParams {
    ExactParams::from_params(&VehicleParams::experimental()).unwrap()
}

/// The genuine certificate of the embedded vehicle (paper bounds).
fn certificate() -> &'static Value {
    static DOC: OnceLock<Value> = OnceLock::new();
    DOC.get_or_init(|| certify_design(NAME, experimental(), ForceModel::ThrustAlongBodyZ).unwrap())
}

/// What the checker verified of [`certificate`].
fn report() -> &'static Report {
    static REPORT: OnceLock<Report> = OnceLock::new();
    REPORT.get_or_init(|| check_document(certificate()).expect("the genuine certificate checks"))
}

fn summary() -> &'static Value {
    static SUMMARY: OnceLock<Value> = OnceLock::new();
    SUMMARY.get_or_init(|| report().summary_json())
}

fn q(s: &str) -> Q {
    parse_decimal(s).unwrap()
}

fn exact(v: &Value) -> Q {
    from_text(v.as_str().unwrap_or_else(|| panic!("not a rational: {v}"))).unwrap()
}

fn text(x: &Q) -> Value {
    Value::String(to_text(x))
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
    let s = summary();
    let tz = &s["configurations"]["unfolded"]["authority"]["tau_z"];
    assert!(rounds_to(&exact(&tz["thrust_only"]), "0.105289"), "{tz}");
    assert!(rounds_to(&exact(&tz["with_folding"]), "0.067525"), "{tz}");
    let r = exact(&s["unfolded_yaw_authority_reduction"]);
    assert!(rounds_to(&r, "0.35867"), "{}", to_text(&r));
}

#[test]
fn hover_is_proven_feasible_in_every_hovering_configuration_and_impossible_with_four_arms() {
    let s = summary();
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
    let four = &s["configurations"]["four_arms_folded"];
    assert_eq!(four["hover_feasible"], Value::Bool(false));
    assert_eq!(four["hover_margin_n_m"], Value::Null);
}

#[test]
fn the_arm_angle_conditions_and_the_aggregate_bound_finding_are_proven() {
    let s = summary();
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
    assert!(&v[1] * &v[2] * &v[3] < Q::zero());
}

#[test]
fn the_checker_accepts_the_certificate_and_both_force_models() {
    // 17 LP claims in each of the five configurations, three arm-angle verdicts in each of the
    // two with arms 2 and 4 folded, the aggregate's implication and its counterexample.
    assert_eq!(report().statements, 5 * 17 + 2 * 3 + 2);
    assert_eq!(report().vehicle_digest, vehicle_digest(&experimental()));
    let full = certify_design(NAME, experimental(), ForceModel::FullThrustVector).unwrap();
    let r = check_document(&full).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(r.force_model, ForceModel::FullThrustVector);
    // A certificate for one force model does not pass as the other's.
    let mut swapped = full.clone();
    swapped["force_model"] = "paper".into();
    let f = refusals(&swapped);
    assert!(
        f.iter().all(|f| f.path.starts_with("configurations.")),
        "{f:?}"
    );
}

/// The failures of a document the checker must refuse.
fn refusals(doc: &Value) -> Vec<Failure> {
    match check_document(doc) {
        Err(CheckError::Refused(f)) => {
            assert!(!f.is_empty());
            f
        }
        Err(e) => panic!("refused without reasons: {e}"),
        Ok(_) => panic!("accepted"),
    }
}

/// Expects `doc` refused with a failure whose path contains `path` and whose text contains
/// `reason`; returns that failure's text.
fn refused_with(what: &str, doc: &Value, path: &str, reason: &str) -> String {
    let f = match check_document(doc) {
        Err(CheckError::Refused(f)) => f,
        Err(e) => panic!("{what}: {e}"),
        Ok(_) => panic!("{what}: accepted"),
    };
    f.iter()
        .find(|f| f.path.contains(path) && f.to_string().contains(reason))
        .unwrap_or_else(|| panic!("{what}: no failure at {path:?} with {reason:?} in {f:#?}"))
        .to_string()
}

fn bump(v: &mut Value, by: &str) {
    let x = exact(v) + q(by);
    *v = text(&x);
}

/// A copy of the genuine certificate with `corrupt` applied.
fn forged(corrupt: impl FnOnce(&mut Value)) -> Value {
    let mut doc = certificate().clone();
    corrupt(&mut doc);
    doc
}

/// The genuine certificate's vehicle replaced by `p`, with `p`'s digest.
fn with_vehicle(doc: &mut Value, p: &ExactParams) {
    doc["vehicle"] = p.to_json();
    doc["vehicle_digest"] = vehicle_digest(p).into();
}

#[test]
fn the_issues_forgeries_are_each_refused_with_the_reason() {
    let yaw = "authority/tau_z/positive/with_folding";
    // 1. The arm-angle tolerance set to 1e-30 with its enclosures and sides adjusted and the
    //    verdict "refuted" (the true verdict is proven): the format's tolerance is fixed.
    let doc = forged(|d| {
        let p = experimental();
        let a = Q::new(1.into(), num_bigint::BigInt::from(10).pow(30));
        let sine = |x: &Q| {
            sin_cos_enclosure(x, 40)
                .unwrap()
                .0
                .rounded_outward(ENCLOSURE_BITS)
        };
        let e = &d["arm_angle"];
        let enc = |v: &Value| Enclosure {
            lo: exact(&v["lo"]),
            hi: exact(&v["hi"]),
        };
        let enclosures = ArmAngleEnclosures {
            sines: [
                enc(&e["sin_theta"]),
                sine(&(&p.arm_angle - &a)),
                sine(&(&p.arm_angle + &a)),
            ],
            sqrt2: enc(&e["sqrt2"]),
            distances: [0, 1, 2, 3].map(|i| enc(&e["adjacent_distances"][i])),
        };
        let model = ExactModel::new(p.clone(), ForceModel::ThrustAlongBodyZ).unwrap();
        let c = model.configuration(Configuration::TwoArmsFolded24).unwrap();
        let sides = enclosures.sides(&p, c);
        assert_eq!(
            sides.design_angle.name(),
            "refuted",
            "the forgery's own verdict"
        );
        let e = &mut d["arm_angle"];
        e["half_tenth_degree_lo"] = text(&a);
        let j = |x: &Enclosure| json!({"lo": to_text(&x.lo), "hi": to_text(&x.hi)});
        e["sin_theta_minus"] = j(&enclosures.sines[1]);
        e["sin_theta_plus"] = j(&enclosures.sines[2]);
        let da = &mut e["configurations"]["two_arms_folded_24"]["design_angle"];
        da["lower_side"] = j(&sides.lower_side);
        da["upper_side"] = j(&sides.upper_side);
        da["verdict"] = "refuted".into();
    });
    refused_with(
        "a tolerance of 1e-30",
        &doc,
        "arm_angle.half_tenth_degree_lo",
        "not the format's tolerance",
    );
    // 2. The unfolded inertia and claims deleted, arm-angle verdicts "refuted" and an invented
    //    counterexample v = (1, 2, 3, 4).
    let doc = forged(|d| {
        d["vehicle"]["vehicle_inertia"]
            .as_object_mut()
            .unwrap()
            .remove("unfolded");
        d["configurations"]
            .as_object_mut()
            .unwrap()
            .remove("unfolded");
        for (_, c) in d["arm_angle"]["configurations"].as_object_mut().unwrap() {
            for k in ["angle_condition", "thrust_condition", "design_angle"] {
                c[k]["verdict"] = "refuted".into();
            }
        }
        d["aggregate_bound"]["counterexample"] = json!(["1", "2", "3", "4"]);
    });
    refused_with(
        "the unfolded configuration deleted",
        &doc,
        "vehicle.vehicle_inertia.unfolded",
        "missing",
    );
    // 3. An empty certificate with an invented aggregate claim.
    let doc = forged(|d| {
        d["configurations"] = json!({});
        d["arm_angle"] = Value::Null;
        d["aggregate_bound"]["counterexample"] = json!(["1", "2", "3", "4"]);
        d["aggregate_bound"]["invented_claim"] = "the aggregate is exact".into();
    });
    refused_with(
        "an empty certificate",
        &doc,
        "configurations.unfolded",
        "missing",
    );
    // 4. Extra entries: an arm-angle entry for four arms folded.
    let doc = forged(|d| {
        let extra = d["arm_angle"]["configurations"]["two_arms_folded_24"].clone();
        d["arm_angle"]["configurations"]["four_arms_folded"] = extra;
    });
    refused_with(
        "an arm-angle entry for four arms folded",
        &doc,
        "arm_angle.configurations.four_arms_folded",
        "unknown field",
    );
    // 5. A configuration and its inertia dropped (the digest made to match).
    let doc = forged(|d| {
        let mut p = experimental();
        p.vehicle_inertia[Configuration::TwoArmsFolded13.index()] = None;
        with_vehicle(d, &p);
        d["configurations"]
            .as_object_mut()
            .unwrap()
            .remove("two_arms_folded_13");
    });
    refused_with(
        "a configuration dropped",
        &doc,
        "vehicle.vehicle_inertia.two_arms_folded_13",
        "missing",
    );
    // 6. rotation.angle_error_bound_rad = "1000", and as a JSON number.
    let doc = forged(|d| d["rotation"]["angle_error_bound_rad"] = "1000".into());
    refused_with(
        "a rotation bound of 1000 rad",
        &doc,
        "rotation.angle_error_bound_rad",
        "differs from the one rebuilt",
    );
    let doc = forged(|d| d["rotation"]["angle_error_bound_rad"] = json!(1000));
    refused_with(
        "a rotation bound as a JSON number",
        &doc,
        "rotation.angle_error_bound_rad",
        "not a number string",
    );
    // 7. The arm angle with a ~950-digit denominator (it took over 120 s before).
    let doc = forged(|d| {
        let den: num_bigint::BigInt = num_bigint::BigInt::from(10).pow(950u32) + 1;
        let theta = Q::new(den.clone() / 5, den);
        d["vehicle"]["arm_angle"] = text(&theta);
    });
    refused_with(
        "a 950-digit arm angle",
        &doc,
        "vehicle.arm_angle",
        "951 digits, the format allows at most 40",
    );
    // 8. Invented claims: an aggregate counterexample that is not one, another where the
    //    format has one but not this one, an extra claim, a missing counterexample.
    refused_with(
        "an invented counterexample",
        &forged(|d| d["aggregate_bound"]["counterexample"] = json!(["1", "2", "3", "4"])),
        "aggregate_bound.counterexample",
        "not a counterexample",
    );
    refused_with(
        "another counterexample",
        &forged(|d| bump(&mut d["aggregate_bound"]["counterexample"][0], "1")),
        "aggregate_bound.counterexample",
        "not the format's counterexample",
    );
    refused_with(
        "no counterexample",
        &forged(|d| d["aggregate_bound"]["counterexample"] = Value::Null),
        "aggregate_bound.counterexample",
        "missing",
    );
    refused_with(
        "an invented LP claim",
        &forged(|d| {
            let c = d["configurations"]["unfolded"][yaw].clone();
            d["configurations"]["unfolded"]["authority/tau_z/positive/invented"] = c;
        }),
        "configurations.unfolded.authority/tau_z/positive/invented",
        "unknown field",
    );
    refused_with(
        "an invented top-level claim",
        &forged(|d| d["claims"] = json!({"yaw_authority_lost": "1/2"})),
        "claims",
        "unknown field",
    );
    // 9. A flipped verdict, an old format, a wrong digest.
    refused_with(
        "a flipped verdict",
        &forged(|d| {
            d["arm_angle"]["configurations"]["two_arms_folded_24"]["design_angle"]["verdict"] =
                "refuted".into()
        }),
        "two_arms_folded_24.design_angle.verdict",
        "the check gives \"proven\"",
    );
    refused_with(
        "format v1",
        &forged(|d| d["format"] = "hinged-quad design certificate v1".into()),
        "format",
        "regenerate",
    );
    refused_with(
        "a digest of another vehicle",
        &forged(|d| {
            let mut p = experimental();
            p.thrust_max *= int(10);
            d["vehicle_digest"] = vehicle_digest(&p).into();
        }),
        "vehicle_digest",
        "not the digest of the certificate's vehicle",
    );
    // 10. A changed vehicle decimal with its digest: the claims no longer hold.
    let doc = forged(|d| {
        let mut p = experimental();
        p.thrust_max *= int(10);
        with_vehicle(d, &p);
    });
    refused_with(
        "f_max = 78 N with the claims of 7.8 N",
        &doc,
        "configurations.unfolded.authority/f_sigma/positive/thrust_only",
        "duality gap",
    );
    // 11. The earlier corruptions: a multiplier, an optimum, a point, the rotation, a
    //     missing claim, enclosures, W, a Farkas vector.
    rejects_each_earlier_corruption();
}

/// What is corrupted, where the refusal is, its reason, and the corruption.
type Corruption<'a> = (&'a str, &'a str, &'a str, Box<dyn Fn(&mut Value) + 'a>);

fn rejects_each_earlier_corruption() {
    let yaw = "authority/tau_z/positive/with_folding";
    let unfolded = "configurations.unfolded";
    let cases: Vec<Corruption> = vec![
        (
            "a perturbed multiplier",
            unfolded,
            "Aᵀy ≠ c",
            Box::new(|d| {
                let y = &mut d["configurations"]["unfolded"][yaw]["y_le"];
                let k = y.as_array().unwrap().iter().position(|e| e != "0").unwrap();
                bump(&mut y[k], "0.001");
            }),
        ),
        (
            "a wrong optimum",
            unfolded,
            "the stated optimum",
            Box::new(|d| {
                bump(
                    &mut d["configurations"]["unfolded"][yaw]["value"],
                    "0.000001",
                )
            }),
        ),
        (
            "a moved primal point",
            unfolded,
            "does not hold at x",
            Box::new(|d| bump(&mut d["configurations"]["unfolded"][yaw]["x"][0], "0.001")),
        ),
        (
            "a negative multiplier",
            unfolded,
            "is negative",
            Box::new(|d| d["configurations"]["unfolded"]["hover_margin"]["y_le"][0] = "-1".into()),
        ),
        (
            "a Farkas vector without sign",
            "four_arms_folded.hover_margin",
            "Farkas",
            Box::new(|d| {
                let y = &mut d["configurations"]["four_arms_folded"]["hover_margin"]["y_eq"][0];
                let x = -exact(y);
                *y = text(&x);
            }),
        ),
        (
            "an infeasible claim made optimal",
            "four_arms_folded.hover_margin",
            "missing",
            Box::new(|d| {
                d["configurations"]["four_arms_folded"]["hover_margin"]["status"] = "optimal".into()
            }),
        ),
        (
            "a changed hinge rotation",
            "rotation.half_angle_tangent",
            "rebuilt",
            Box::new(|d| bump(&mut d["rotation"]["half_angle_tangent"], "0.0001")),
        ),
        (
            "a missing claim",
            yaw,
            "missing",
            Box::new(|d| {
                d["configurations"]["unfolded"]
                    .as_object_mut()
                    .unwrap()
                    .remove(yaw);
            }),
        ),
        (
            "a shifted sine enclosure",
            "arm_angle.sin_theta",
            "does not enclose the sine",
            Box::new(|d| {
                bump(&mut d["arm_angle"]["sin_theta"]["lo"], "0.0009765625");
                bump(&mut d["arm_angle"]["sin_theta"]["hi"], "0.0009765625");
            }),
        ),
        (
            "an enclosure end that is not dyadic",
            "arm_angle.sqrt2.hi",
            "multiple of 2^-256",
            Box::new(|d| d["arm_angle"]["sqrt2"]["hi"] = "7/5".into()),
        ),
        (
            "a square root that is not one",
            "arm_angle.sqrt2",
            "does not enclose √2",
            Box::new(|d| d["arm_angle"]["sqrt2"] = json!({"lo": "1", "hi": "1"})),
        ),
        (
            "a loose enclosure",
            "arm_angle.sqrt2",
            "wider than the format's",
            Box::new(|d| d["arm_angle"]["sqrt2"]["hi"] = "3/2".into()),
        ),
        (
            "a side not recomputed",
            "angle_condition.lhs",
            "differs from the value recomputed",
            Box::new(|d| {
                bump(
                    &mut d["arm_angle"]["configurations"]["two_arms_folded_24"]["angle_condition"]
                        ["lhs"]["lo"],
                    "-0.001",
                )
            }),
        ),
        (
            "a perturbed W",
            "aggregate_bound.w",
            "W M ≠ G",
            Box::new(|d| bump(&mut d["aggregate_bound"]["w"][0][1], "0.001")),
        ),
        (
            "equal magnitudes denied",
            "aggregate_bound.equal_magnitudes",
            "W's rows give true",
            Box::new(|d| d["aggregate_bound"]["equal_magnitudes"] = false.into()),
        ),
    ];
    for (what, path, reason, corrupt) in cases {
        refused_with(what, &forged(|d| corrupt(d)), path, reason);
    }
}

#[test]
fn payload_verdicts_without_a_payload_are_refused_and_without_them_the_vehicle_certifies() {
    let mut p = experimental();
    p.payload = None;
    p.vehicle_inertia[Configuration::TwoArmsFolded24Payload.index()] = None;
    let mut doc = certificate().clone();
    with_vehicle(&mut doc, &p);
    doc["configurations"]
        .as_object_mut()
        .unwrap()
        .remove("two_arms_folded_24_payload");
    refused_with(
        "payload verdicts without a payload",
        &doc,
        "arm_angle.configurations.two_arms_folded_24_payload",
        "unknown field",
    );
    // Without them this is the genuine certificate of the vehicle without payload.
    doc["arm_angle"]["configurations"]
        .as_object_mut()
        .unwrap()
        .remove("two_arms_folded_24_payload");
    let r = check_document(&doc).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(r.configurations.len(), 4);
    assert_eq!(r.statements, 4 * 17 + 3 + 2);
    assert_eq!(
        doc,
        certify_design(NAME, p, ForceModel::ThrustAlongBodyZ).unwrap()
    );
}

#[test]
fn a_genuine_certificate_of_another_vehicle_under_this_name_is_not_bound_to_this_vehicle() {
    let mut p = experimental();
    p.thrust_max *= int(10);
    let other = certify_design(NAME, p.clone(), ForceModel::ThrustAlongBodyZ).unwrap();
    // It is genuine: the checker verifies it, for the vehicle it contains...
    let r = check_document(&other).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(r.vehicle_name, NAME);
    assert_eq!(r.vehicle_digest, vehicle_digest(&p));
    assert!(r.bound_to(&p, "the f_max = 78 N file").is_ok());
    // ...and binding it to the experimental vehicle refuses it, naming both digests.
    let f = r
        .bound_to(&experimental(), "the embedded vehicle")
        .unwrap_err();
    let text = f.to_string();
    assert!(
        text.contains(&vehicle_digest(&p)) && text.contains(&vehicle_digest(&experimental())),
        "{text}"
    );
}

#[test]
fn a_duplicate_key_is_refused_where_last_wins_would_hide_it() {
    let genuine = serde_json::to_string_pretty(certificate()).unwrap();
    let needle = "\"thrust_max\": \"39/5\"";
    assert!(genuine.contains(needle));
    // serde_json's default keeps the last: this document would read as the genuine one.
    let dup = genuine.replacen(needle, &format!("\"thrust_max\": \"78\", {needle}"), 1);
    assert_eq!(serde_json::from_str::<Value>(&dup).unwrap(), *certificate());
    match check_certificate_text(dup.as_bytes()) {
        Err(CheckError::Refused(f)) => {
            assert_eq!(f[0].path, "vehicle.thrust_max", "{f:?}");
            assert!(f[0].reason.contains("duplicate key"), "{f:?}");
        }
        other => panic!("{other:?}"),
    }
    assert!(check_certificate_text(genuine.as_bytes()).is_ok());
}

#[test]
fn semantically_neutral_rewritings_are_accepted() {
    // Key order, whitespace and JSON string escapes do not change the document; the vehicle's
    // name is free text (the digest identifies the vehicle) and is reported as given.
    let compact = serde_json::to_string(certificate()).unwrap();
    assert!(check_certificate_text(compact.as_bytes()).is_ok());
    let reordered = reversed_key_order(certificate());
    assert!(check_certificate_text(reordered.as_bytes()).is_ok());
    let escaped = compact.replacen("\"39/5\"", "\"\\u0033\\u0039/5\"", 1);
    assert_ne!(escaped, compact);
    assert!(check_certificate_text(escaped.as_bytes()).is_ok());
    let renamed = forged(|d| d["vehicle_name"] = "my quad".into());
    assert_eq!(check_document(&renamed).unwrap().vehicle_name, "my quad");
}

/// `v` as compact JSON text with every object's keys in reverse order.
fn reversed_key_order(v: &Value) -> String {
    match v {
        Value::Object(m) => {
            let items: Vec<String> = m
                .iter()
                .rev()
                .map(|(k, v)| format!("{}:{}", Value::String(k.clone()), reversed_key_order(v)))
                .collect();
            format!("{{{}}}", items.join(","))
        }
        Value::Array(a) => {
            let items: Vec<String> = a.iter().map(reversed_key_order).collect();
            format!("[{}]", items.join(","))
        }
        other => other.to_string(),
    }
}

/// The LP certificates of the genuine certificate, with their LPs.
fn genuine_lps() -> Vec<(
    Configuration,
    Claim,
    hinged_quad::certificate::lp::Lp,
    Value,
)> {
    let model = ExactModel::new(experimental(), ForceModel::ThrustAlongBodyZ).unwrap();
    let mut out = Vec::new();
    for c in &model.configurations {
        for claim in Claim::all() {
            let doc = certificate()["configurations"][c.configuration.name()][claim.key()].clone();
            out.push((c.configuration, claim, claim.lp(&model.params, c), doc));
        }
    }
    out
}

/// `x + ε d` breaking equality row `k` of `lp` alone: `d` solves `A_eq d = e_k`, `cᵀd = 0`
/// (so `cᵀx`, and the duality, are unchanged), `ε` small enough for every inequality.
fn breaking_only_equality(
    lp: &hinged_quad::certificate::lp::Lp,
    x: &[Q],
    k: usize,
) -> Option<Vec<Q>> {
    let n = lp.objective.len();
    let mut a: Vec<Vec<Q>> = lp.equalities.iter().map(|(r, _)| r.clone()).collect();
    a.push(lp.objective.clone());
    if a.len() != n {
        return None;
    }
    let rhs: Vec<Q> = (0..n)
        .map(|i| if i == k { int(1) } else { Q::zero() })
        .collect();
    let d = solve(&a, &rhs)?;
    let mut eps = q("0.001");
    for _ in 0..40 {
        for sign in [1, -1] {
            let step = &eps * int(sign);
            let moved: Vec<Q> = x.iter().zip(&d).map(|(xi, di)| xi + &step * di).collect();
            let keeps = lp.inequalities.iter().all(|(row, b)| {
                row.iter()
                    .zip(&moved)
                    .fold(Q::zero(), |s, (r, m)| s + r * m)
                    <= *b
            });
            if keeps {
                return Some(moved);
            }
        }
        eps /= int(2);
    }
    None
}

/// Planted bug "the checker skipping one equality row of an LP certificate" (caught by
/// nothing before): for every equality row index, an optimality certificate whose `x`
/// breaks that row and nothing else — every inequality holds, `Aᵀy = c`, `cᵀx = bᵀy`, the
/// value is `cᵀx` — so only the row's own check can refuse it.
#[test]
fn a_point_breaking_one_equality_row_alone_is_refused_for_every_row() {
    let mut doc = certificate().clone();
    let mut planted: Vec<(String, usize)> = Vec::new();
    let lps = genuine_lps();
    for k in 0..4 {
        let found = lps.iter().find_map(|(cfg, claim, lp, cert)| {
            if cert["status"] != "optimal" || k >= lp.equalities.len() {
                return None;
            }
            let path = format!("configurations.{}.{}", cfg.name(), claim.key());
            if planted.iter().any(|(p, _)| *p == path) {
                return None;
            }
            let x: Vec<Q> = cert["x"].as_array()?.iter().map(exact).collect();
            breaking_only_equality(lp, &x, k).map(|moved| (cfg.name(), claim.key(), path, moved))
        });
        let (cfg, key, path, moved) = found.unwrap_or_else(|| panic!("no LP to break row {k} in"));
        doc["configurations"][cfg][&key]["x"] = Value::Array(moved.iter().map(text).collect());
        planted.push((path, k));
    }
    let failures = refusals(&doc);
    assert_eq!(failures.len(), planted.len(), "{failures:#?}");
    for (path, k) in planted {
        let f = failures.iter().find(|f| f.path == path).unwrap();
        assert!(
            f.reason
                .starts_with(&format!("equality {k} does not hold at x"))
                && !f.reason.contains(';'),
            "{f}"
        );
    }
}

/// Planted bug "the checker not checking the sign of a Farkas certificate's inequality
/// multipliers": a Farkas "proof" that the unfolded hover is infeasible, from the two box
/// rows of arm 1 with multipliers −1 (`Aᵀy = −e₁ + e₁ = 0`, `bᵀy = −f_max < 0`): only
/// `y_le ⪰ 0` refuses it.
#[test]
fn a_farkas_certificate_with_negative_inequality_multipliers_is_refused() {
    let lps = genuine_lps();
    let (_, _, lp, _) = lps
        .iter()
        .find(|(c, claim, _, _)| *c == Configuration::Unfolded && *claim == Claim::HoverMargin)
        .unwrap();
    let mut y_le = vec![Q::zero(); lp.inequalities.len()];
    y_le[0] = int(-1);
    y_le[1] = int(-1);
    let forged_cert = LpCertificate::Infeasible {
        y_eq: vec![Q::zero(); lp.equalities.len()],
        y_le,
    };
    let why = hinged_quad::certificate::checker::verify_lp(lp, &forged_cert).unwrap_err();
    assert!(
        why.starts_with("inequality multiplier 0 is negative") && !why.contains(';'),
        "{why}"
    );
    let doc = forged(|d| d["configurations"]["unfolded"]["hover_margin"] = forged_cert.to_json());
    let f = refusals(&doc);
    assert_eq!(f.len(), 1, "{f:?}");
    assert_eq!(f[0].path, "configurations.unfolded.hover_margin");
    assert!(f[0].reason.contains("is negative"), "{f:?}");
    // The same with the sign flipped is no certificate at all (bᵀy > 0).
    let positive = LpCertificate::Infeasible {
        y_eq: vec![Q::zero(); lp.equalities.len()],
        y_le: (0..lp.inequalities.len())
            .map(|i| if i < 2 { int(1) } else { Q::zero() })
            .collect(),
    };
    assert!(hinged_quad::certificate::checker::verify_lp(lp, &positive)
        .unwrap_err()
        .contains("bᵀy"));
}

#[test]
fn the_committed_certificate_of_the_embedded_vehicle_checks_and_is_current() {
    // proofs/experimental.certificate.json: regenerate with
    // `cargo run --release -- certify --out DIR` and copy DIR/certificate.json.
    let bytes = std::fs::read(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/proofs/experimental.certificate.json"
    ))
    .unwrap();
    let r = check_certificate_text(&bytes).unwrap_or_else(|e| panic!("{e}"));
    assert!(r.bound_to(&experimental(), "the embedded vehicle").is_ok());
    let committed: Value = serde_json::from_slice(&bytes).unwrap();
    assert!(
        *certificate() == committed,
        "the committed certificate is stale: regenerate it"
    );
}

#[test]
fn a_vehicle_with_a_negative_arm_angle_is_certified_with_its_infeasible_claims_proven() {
    // arm_angle_rad = −0.2 (accepted by `analyze`) ended "an LP without certificate": with
    // two arms folded, hover is infeasible only through the thrust box (the yaw row cannot
    // be balanced), and the solver had Farkas certificates from the equalities alone. The
    // phase-one LP gives one with y_le ≠ 0.
    let mut v = VehicleParams::experimental();
    v.arm_angle = -0.2;
    let p = ExactParams::from_params(&v).unwrap();
    let doc = certify_design("θ = −0.2", p, ForceModel::ThrustAlongBodyZ).unwrap();
    let r = check_document(&doc).unwrap_or_else(|e| panic!("{e}"));
    let s = r.summary_json();
    for cfg in [
        Configuration::TwoArmsFolded24,
        Configuration::TwoArmsFolded13,
    ] {
        let cert = &doc["configurations"][cfg.name()]["hover_margin"];
        assert_eq!(cert["status"], "infeasible", "{cfg}");
        assert!(
            cert["y_le"].as_array().unwrap().iter().any(|y| y != "0"),
            "{cfg}: a Farkas certificate through the box"
        );
        assert_eq!(s["configurations"][cfg.name()]["hover_feasible"], false);
    }
    assert_eq!(s["configurations"]["unfolded"]["hover_feasible"], true);
    // sin θ < 0: the angle condition and the design angle are refuted.
    let a = &s["arm_angle"]["two_arms_folded_24"];
    assert_eq!(a["angle_condition"], "refuted", "{a}");
    assert_eq!(a["design_angle"], "refuted", "{a}");
}

/// One step of a path into the document.
#[derive(Clone, Debug, PartialEq)]
enum Step {
    Key(String),
    Index(usize),
}

/// The checker's spelling of a path (`a.b[2].c`).
fn path_text(steps: &[Step]) -> String {
    let mut out = String::new();
    for s in steps {
        match s {
            Step::Key(k) if out.is_empty() => out.push_str(k),
            Step::Key(k) => {
                out.push('.');
                out.push_str(k);
            }
            Step::Index(i) => out.push_str(&format!("[{i}]")),
        }
    }
    out
}

fn at_mut<'a>(v: &'a mut Value, steps: &[Step]) -> &'a mut Value {
    steps.iter().fold(v, |v, s| match s {
        Step::Key(k) => &mut v[k.as_str()],
        Step::Index(i) => &mut v[*i],
    })
}

/// Every leaf, object and array of `v`, with their paths.
#[derive(Default)]
struct Tree {
    leaves: Vec<Vec<Step>>,
    objects: Vec<Vec<Step>>,
    arrays: Vec<Vec<Step>>,
}

fn walk(v: &Value, at: &mut Vec<Step>, tree: &mut Tree) {
    match v {
        Value::Object(m) => {
            tree.objects.push(at.clone());
            for (k, x) in m {
                at.push(Step::Key(k.clone()));
                walk(x, at, tree);
                at.pop();
            }
        }
        Value::Array(a) => {
            tree.arrays.push(at.clone());
            for (i, x) in a.iter().enumerate() {
                at.push(Step::Index(i));
                walk(x, at, tree);
                at.pop();
            }
        }
        _ => tree.leaves.push(at.clone()),
    }
}

fn genuine_tree() -> Tree {
    let mut tree = Tree::default();
    walk(certificate(), &mut Vec::new(), &mut tree);
    tree
}

/// The path with configuration names, claim keys and indices replaced by `*`: one schema
/// position (the default test mutates one instance of each).
fn schema_position(steps: &[Step]) -> String {
    let names: Vec<&str> = Configuration::ALL.iter().map(|c| c.name()).collect();
    steps
        .iter()
        .map(|s| match s {
            Step::Index(_) => "[*]".to_string(),
            Step::Key(k) if names.contains(&k.as_str()) => ".<configuration>".into(),
            Step::Key(k) if Claim::from_key(k).is_some() => ".<claim>".into(),
            Step::Key(k) => format!(".{k}"),
        })
        .collect()
}

/// One instance per schema position (or every path when `exhaustive`).
fn sample(paths: &[Vec<Step>], exhaustive: bool) -> Vec<Vec<Step>> {
    let mut seen = std::collections::BTreeSet::new();
    paths
        .iter()
        .filter(|p| exhaustive || seen.insert(schema_position(p)))
        .cloned()
        .collect()
}

const VERDICTS: [&str; 4] = ["proven", "refuted", "undecided", "not applicable"];

/// A different value of the same JSON type (an enclosure's `lo` moves down, everything else
/// up: the enclosure stays one, only wider).
fn changed_value_at(leaf: &Value, is_lo: bool) -> Value {
    match leaf {
        Value::String(s) => {
            if let Some(x) = from_text(s).filter(|x| to_text(x) == *s) {
                text(&(x + int(if is_lo { -1 } else { 1 })))
            } else if let Some(k) = VERDICTS.iter().position(|v| v == s) {
                VERDICTS[(k + 1) % 4].into()
            } else if s == "paper" {
                "full_thrust".into()
            } else if s == "full_thrust" {
                "paper".into()
            } else {
                format!("{s}x").into()
            }
        }
        Value::Bool(b) => (!b).into(),
        Value::Number(n) => json!(-n.as_i64().unwrap_or(0)),
        Value::Null => "0".into(),
        _ => unreachable!("a leaf"),
    }
}

fn changed_value(leaf: &Value) -> Value {
    changed_value_at(leaf, false)
}

/// The leaf as another JSON type.
fn other_type(leaf: &Value) -> Value {
    match leaf {
        Value::String(s) => s.parse::<i64>().map_or(json!(1), |n| json!(n)),
        Value::Number(n) => Value::String(n.to_string()),
        Value::Bool(b) => Value::String(b.to_string()),
        _ => json!(0),
    }
}

/// The same rational spelled otherwise (not in lowest terms, or with the denominator 1).
fn other_spelling(leaf: &Value) -> Option<Value> {
    let s = leaf.as_str()?;
    let x = from_text(s).filter(|x| to_text(x) == *s)?;
    let respelled = if x.denom() == &num_bigint::BigInt::from(1) {
        format!("{}/1", x.numer())
    } else {
        format!("{}/{}", x.numer() * 2, x.denom() * 2)
    };
    Some(respelled.into())
}

/// `v` as JSON text with the object at `target` holding its first key twice (the genuine
/// value last, as serde_json's default would keep).
fn with_duplicate_key(v: &Value, at: &mut Vec<Step>, target: &[Step]) -> String {
    match v {
        Value::Object(m) => {
            let mut items: Vec<String> = Vec::new();
            if at.as_slice() == target {
                if let Some((k, _)) = m.iter().next() {
                    items.push(format!("{}:\"forged\"", Value::String(k.clone())));
                }
            }
            for (k, x) in m {
                at.push(Step::Key(k.clone()));
                items.push(format!(
                    "{}:{}",
                    Value::String(k.clone()),
                    with_duplicate_key(x, at, target)
                ));
                at.pop();
            }
            format!("{{{}}}", items.join(","))
        }
        Value::Array(a) => {
            let mut items = Vec::new();
            for (i, x) in a.iter().enumerate() {
                at.push(Step::Index(i));
                items.push(with_duplicate_key(x, at, target));
                at.pop();
            }
            format!("[{}]", items.join(","))
        }
        other => other.to_string(),
    }
}

/// Expects `doc` refused (by the first, structural, check) with a reason.
fn expect_refused(what: &str, doc: &Value) -> Vec<Failure> {
    match check_document(doc) {
        Err(CheckError::Refused(f)) if !f.is_empty() && f.iter().all(|f| !f.reason.is_empty()) => f,
        other => panic!(
            "{what}: not refused with a reason: {:?}",
            other.map(|r| r.statements)
        ),
    }
}

/// Every structural mutation: each leaf as another type and (numbers) another spelling of
/// the same value; each object with each key dropped, an unknown key added, its first key
/// duplicated; each array one element shorter and one longer. Each is refused, with the
/// path of the field (or of the object that lacks or has too much).
fn structural_mutations(exhaustive: bool) -> usize {
    let tree = genuine_tree();
    let genuine = certificate();
    let mut count = 0;
    for leaf in sample(&tree.leaves, exhaustive) {
        let path = path_text(&leaf);
        let original = at_mut(&mut genuine.clone(), &leaf).clone();
        let mut variants = vec![("another type", other_type(&original))];
        variants.extend(other_spelling(&original).map(|v| ("another spelling", v)));
        for (kind, v) in variants {
            let mut doc = genuine.clone();
            *at_mut(&mut doc, &leaf) = v;
            let f = expect_refused(&format!("{path}: {kind}"), &doc);
            assert!(
                f.iter()
                    .any(|f| path.starts_with(&f.path) || f.path == "vehicle_digest"),
                "{path}: {kind}: {f:?}"
            );
            count += 1;
        }
    }
    for obj in sample(&tree.objects, exhaustive) {
        let path = path_text(&obj);
        let keys: Vec<String> = at_mut(&mut genuine.clone(), &obj)
            .as_object()
            .unwrap()
            .keys()
            .cloned()
            .collect();
        for k in &keys {
            let mut doc = genuine.clone();
            at_mut(&mut doc, &obj).as_object_mut().unwrap().remove(k);
            let f = expect_refused(&format!("{path}: {k} dropped"), &doc);
            assert!(
                f.iter()
                    .any(|f| f.reason.contains("missing") || f.path == "vehicle_digest"),
                "{path}: {k} dropped: {f:?}"
            );
            count += 1;
        }
        let mut doc = genuine.clone();
        at_mut(&mut doc, &obj)["an_unknown_field"] = "1".into();
        let f = expect_refused(&format!("{path}: a key added"), &doc);
        assert!(
            f.iter()
                .any(|f| f.path.ends_with("an_unknown_field") || f.path == "vehicle_digest"),
            "{path}: {f:?}"
        );
        let dup = with_duplicate_key(genuine, &mut Vec::new(), &obj);
        match check_certificate_text(dup.as_bytes()) {
            Err(CheckError::Refused(f)) => {
                assert!(f[0].reason.contains("duplicate key"), "{path}: {f:?}");
                assert!(f[0].path.starts_with(&path), "{path}: {f:?}");
            }
            other => panic!("{path}: a duplicate key: {:?}", other.map(|r| r.statements)),
        }
        count += 2;
    }
    for arr in sample(&tree.arrays, exhaustive) {
        let path = path_text(&arr);
        let mut shorter = genuine.clone();
        at_mut(&mut shorter, &arr).as_array_mut().unwrap().pop();
        let mut longer = genuine.clone();
        let a = at_mut(&mut longer, &arr).as_array_mut().unwrap();
        a.push(a[0].clone());
        for (kind, doc) in [("shorter", shorter), ("longer", longer)] {
            let f = expect_refused(&format!("{path}: {kind}"), &doc);
            assert!(
                f.iter()
                    .any(|f| f.path.starts_with(&path) || f.path == "vehicle_digest"),
                "{path}: {kind}: {f:?}"
            );
            count += 1;
        }
    }
    count
}

/// The unit a value mutation is refused at: the path of the failure the checker reports
/// for it (one LP certificate, one compared number or enclosure, `W`, the signs...).
fn refusal_unit(steps: &[Step]) -> String {
    let depth = match steps.first() {
        Some(Step::Key(k)) if k == "configurations" => 3,
        Some(Step::Key(k)) if k == "aggregate_bound" => 2,
        Some(Step::Key(k)) if k == "arm_angle" => {
            if matches!(steps.get(1), Some(Step::Key(k)) if k == "configurations") {
                // weight_torque, or angle_condition.{lhs, verdict}, ...
                if steps.len() >= 5 {
                    5
                } else {
                    4
                }
            } else if matches!(steps.get(1), Some(Step::Key(k)) if k == "adjacent_distances") {
                3
            } else {
                2
            }
        }
        _ => steps.len(),
    };
    path_text(&steps[..depth.min(steps.len())])
}

/// Units whose failures another's mutation can cause: never in one batch.
fn conflict_class(unit: &str) -> &'static str {
    if unit.starts_with("arm_angle.configurations") {
        "arm-angle sides (from the enclosures)"
    } else if unit.starts_with("arm_angle") {
        "arm-angle enclosures"
    } else if unit == "aggregate_bound.w" {
        "W (its failure ends the aggregate's check)"
    } else if unit.starts_with("aggregate_bound") {
        "the aggregate's other fields"
    } else {
        "independent"
    }
}

fn conflicts(a: &'static str, b: &'static str) -> bool {
    let pairs = [
        (
            "arm-angle sides (from the enclosures)",
            "arm-angle enclosures",
        ),
        (
            "W (its failure ends the aggregate's check)",
            "the aggregate's other fields",
        ),
    ];
    pairs
        .iter()
        .any(|&(x, y)| (a == x && b == y) || (a == y && b == x))
}

/// Every value mutation: each leaf given another value of its type. The vehicle's leaves
/// (and its digest) are refused by the digest, before any claim is checked; the force model
/// by the claims; the name is free text (accepted). The other leaves are mutated in
/// batches, at most one per refusal unit and no two units that can cause each other's
/// failures, and each must be refused at its own unit; `exhaustive` checks them one by one.
fn value_mutations(exhaustive: bool) -> usize {
    let tree = genuine_tree();
    let genuine = certificate();
    let mut count = 0;
    let mut batches: Vec<Vec<(Vec<Step>, String)>> = Vec::new();
    let mutate = |doc: &mut Value, leaf: &[Step]| {
        let is_lo = leaf.last() == Some(&Step::Key("lo".into()));
        let v = at_mut(doc, leaf);
        *v = changed_value_at(v, is_lo);
    };
    for leaf in &tree.leaves {
        let path = path_text(leaf);
        let first = match leaf.first() {
            Some(Step::Key(k)) => k.as_str(),
            _ => "",
        };
        match first {
            "vehicle" | "vehicle_digest" => {
                if exhaustive || leaf.len() <= 2 {
                    let mut doc = genuine.clone();
                    mutate(&mut doc, leaf);
                    // The digest no longer matches, or the vehicle itself is refused first.
                    let f = expect_refused(&path, &doc);
                    assert!(
                        f[0].path == "vehicle_digest" || path.starts_with(&f[0].path),
                        "{path}: {f:?}"
                    );
                    count += 1;
                }
                continue;
            }
            "vehicle_name" => {
                let mut doc = genuine.clone();
                mutate(&mut doc, leaf);
                assert!(check_document(&doc).is_ok(), "the name is free text");
                count += 1;
                continue;
            }
            "format" | "force_model" => {
                let mut doc = genuine.clone();
                mutate(&mut doc, leaf);
                expect_refused(&path, &doc);
                count += 1;
                continue;
            }
            _ => {}
        }
        // Constants of the format (an LP's status, a claim's text, the tolerance): refused
        // as the document is read, before any other check.
        let last = match leaf.last() {
            Some(Step::Key(k)) => k.as_str(),
            _ => "",
        };
        if matches!(last, "status" | "claim" | "half_tenth_degree_lo") {
            let mut doc = genuine.clone();
            mutate(&mut doc, leaf);
            let f = expect_refused(&path, &doc);
            assert!(path.starts_with(&f[0].path), "{path}: {f:?}");
            count += 1;
            continue;
        }
        let unit = refusal_unit(leaf);
        if exhaustive {
            batches.push(vec![(leaf.clone(), unit)]);
            continue;
        }
        let class = conflict_class(&unit);
        let slot = batches.iter_mut().find(|b| {
            b.iter()
                .all(|(_, u)| *u != unit && !conflicts(conflict_class(u), class))
        });
        match slot {
            Some(b) => b.push((leaf.clone(), unit)),
            None => batches.push(vec![(leaf.clone(), unit)]),
        }
    }
    let mut queue: Vec<Vec<(Vec<Step>, String)>> = batches;
    let mut checks = 0;
    while let Some(batch) = queue.pop() {
        if batch.is_empty() {
            continue;
        }
        checks += 1;
        let mut doc = genuine.clone();
        for (leaf, _) in &batch {
            mutate(&mut doc, leaf);
        }
        let f = match check_document(&doc) {
            Err(CheckError::Refused(f)) => f,
            other => panic!(
                "a batch of {} accepted: {:?}",
                batch.len(),
                other.map(|r| r.statements)
            ),
        };
        if f.len() == 1 && batch.len() > 1 {
            // Refused as it was read (one structural failure): the mutation it names alone,
            // the rest again as a batch.
            let (named, rest): (Vec<_>, Vec<_>) = batch.into_iter().partition(|(leaf, _)| {
                let p = path_text(leaf);
                p.starts_with(&f[0].path) || f[0].path.starts_with(&p)
            });
            if named.is_empty() {
                queue.extend(rest.into_iter().map(|m| vec![m]));
            } else {
                queue.extend(named.into_iter().map(|m| vec![m]));
                queue.push(rest);
            }
            continue;
        }
        for (leaf, unit) in &batch {
            let path = path_text(leaf);
            assert!(
                f.iter()
                    .any(|f| f.path.starts_with(unit.as_str()) && path.starts_with(&f.path)),
                "{path} (unit {unit}) not refused in its batch: {f:#?}"
            );
            count += 1;
        }
    }
    println!("{count} value mutations in {checks} checks");
    count
}

#[test]
fn every_kind_of_structural_mutation_is_refused_at_its_field() {
    // One instance of every schema position (the exhaustive run below does every path).
    let n = structural_mutations(false);
    assert!(n > 150, "{n} mutations");
}

#[test]
fn every_field_given_another_value_is_refused_at_its_own_claim() {
    let n = value_mutations(false);
    assert!(n > 1000, "{n} mutations");
}

#[test]
fn a_vehicle_parameter_changed_with_its_digest_is_refused_by_the_claims() {
    // A sample (the exhaustive run does every vehicle leaf): f_max, θ, gravity, an arm
    // inertia entry, the payload's position.
    for path in [
        vec!["thrust_max"],
        vec!["arm_angle"],
        vec!["gravity"],
        vec!["payload", "com_from_body_com"],
    ] {
        let mut leaf = vec![Step::Key("vehicle".into())];
        leaf.extend(path.iter().map(|k| Step::Key(k.to_string())));
        if path[0] == "payload" {
            leaf.push(Step::Index(2));
        }
        vehicle_mutation_with_its_digest(&leaf);
    }
    let mut leaf = vec![Step::Key("vehicle".into()), Step::Key("arm_inertia".into())];
    leaf.extend([Step::Index(1), Step::Index(1)]);
    vehicle_mutation_with_its_digest(&leaf);
}

#[test]
#[ignore = "every path one by one: minutes (`cargo test --release --test certificates -- --ignored exhaustively`)"]
fn every_mutation_of_every_field_is_refused_exhaustively() {
    let s = structural_mutations(true);
    let v = value_mutations(true);
    println!("{s} structural and {v} value mutations refused");
    // The vehicle's leaves with the digest made to match: the claims themselves refuse them.
    let tree = genuine_tree();
    let vehicle: Vec<_> = tree
        .leaves
        .iter()
        .filter(|l| l.first() == Some(&Step::Key("vehicle".into())))
        .collect();
    for leaf in &vehicle {
        vehicle_mutation_with_its_digest(leaf);
    }
    println!(
        "{} vehicle mutations with a matching digest refused",
        vehicle.len()
    );
}

/// The digest of a (mutated) document's vehicle, from the checker's own refusal of a wrong
/// digest; `None` when the vehicle itself is refused first.
fn digest_of_vehicle_in(doc: &Value) -> Option<String> {
    let mut probe = doc.clone();
    probe["vehicle_digest"] = "sha256:probe".into();
    match check_document(&probe) {
        Err(CheckError::Refused(f)) if f[0].path == "vehicle_digest" => {
            f[0].reason.rsplit(' ').next().map(String::from)
        }
        _ => None,
    }
}

/// A vehicle leaf given another value and the digest made to match: refused by the claims
/// (or by the vehicle's own checks), never accepted.
fn vehicle_mutation_with_its_digest(leaf: &[Step]) {
    let mut doc = certificate().clone();
    let v = at_mut(&mut doc, leaf);
    *v = changed_value(v);
    let path = path_text(leaf);
    match digest_of_vehicle_in(&doc) {
        Some(digest) => {
            doc["vehicle_digest"] = digest.into();
            let f = expect_refused(&path, &doc);
            assert!(
                f.iter().all(|f| f.path != "vehicle_digest"),
                "{path}: {f:?}"
            );
        }
        None => {
            expect_refused(&path, &doc);
        }
    }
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
    let s = summary();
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

/// The numbers of `v` replaced by `f(path, number)` (strings that are rationals only).
fn map_numbers(v: &mut Value, path: &str, f: &mut dyn FnMut(&str, &Q) -> Option<Q>) {
    match v {
        Value::Object(m) => {
            for (k, x) in m.iter_mut() {
                map_numbers(x, &format!("{path}.{k}"), f);
            }
        }
        Value::Array(a) => {
            for (i, x) in a.iter_mut().enumerate() {
                map_numbers(x, &format!("{path}[{i}]"), f);
            }
        }
        Value::String(s) => {
            if let Some(x) = from_text(s).filter(|x| to_text(x) == *s) {
                if let Some(y) = f(path, &x) {
                    *s = to_text(&y);
                }
            }
        }
        _ => {}
    }
}

/// `x` moved by a relative `7·10^−k`, `k` as large as keeps numerator and denominator within
/// `digits` (a zero becomes `7·10^−(digits−1)`): the longest numbers a vehicle may have.
fn longest_near(x: &Q, digits: usize) -> Q {
    use hinged_quad::certificate::rational::decimal_digits;
    let ten = num_bigint::BigInt::from(10);
    if x.is_zero() {
        return Q::new(7.into(), ten.pow(digits as u32 - 1));
    }
    for k in (1..digits as u32).rev() {
        let n = ten.pow(k);
        let y = x * Q::new(&n + 7, n);
        if decimal_digits(y.numer()) <= digits && decimal_digits(y.denom()) <= digits {
            return y;
        }
    }
    x.clone()
}

/// A number of `digits` digits over the odd `digits`-digit `den`, coprime to it.
fn long_fraction(seed: &mut u64, digits: usize, den: &num_bigint::BigInt) -> Q {
    use num_integer::Integer;
    let mut s = String::with_capacity(digits);
    for i in 0..digits {
        *seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        let d = (*seed >> 60) % 10;
        s.push(char::from(
            b'0' + if i == 0 { 1 + d as u8 % 9 } else { d as u8 },
        ));
    }
    let mut p: num_bigint::BigInt = s.parse().unwrap();
    while !p.gcd(den).is_one() {
        p += 1;
    }
    Q::new(p, den.clone())
}

use num_traits::One;

/// The checker's worst cases under the format's limits (measured, not asserted: see
/// `proofs/README.md`). Writes them to `target/adversarial-certificates/` for the command
/// line's measurement and prints the library's time for each.
#[test]
#[ignore = "writes the adversarial certificates and times the checker on them (`-- --ignored adversarial --nocapture`)"]
fn adversarial_certificates_within_the_limits_are_checked_in_bounded_time() {
    use hinged_quad::certificate::document::{MAX_DIGITS, MAX_FILE_BYTES, MAX_VEHICLE_DIGITS};
    let dir =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("target/adversarial-certificates");
    std::fs::create_dir_all(&dir).unwrap();
    // 1. Every vehicle number as long as allowed (the model's cost), with its digest.
    let mut long_vehicle = certificate().clone();
    map_numbers(&mut long_vehicle["vehicle"], "vehicle", &mut |_, x| {
        Some(longest_near(x, MAX_VEHICLE_DIGITS))
    });
    if let Some(d) = digest_of_vehicle_in(&long_vehicle) {
        long_vehicle["vehicle_digest"] = d.into();
    }
    // 2. As many LP numbers as fit at MAX_DIGITS / MAX_DIGITS over one odd denominator per LP,
    //    the remaining LPs' numbers 0.
    let ten = num_bigint::BigInt::from(10);
    let den: num_bigint::BigInt = ten.pow(MAX_DIGITS as u32 - 1) * 3 + 1;
    let budget = MAX_FILE_BYTES - 120_000;
    let per_number = 2 * MAX_DIGITS + 4;
    let mut seed = 0xadd5u64;
    let mut lp_numbers = |doc: &mut Value, spread: bool| {
        let mut used = 0usize;
        let mut per_lp: std::collections::HashMap<String, usize> = Default::default();
        map_numbers(
            &mut doc["configurations"],
            "configurations",
            &mut |path, _| {
                let lp = path.rsplit_once('.').map_or(path, |(a, _)| a).to_string();
                let n = per_lp.entry(lp).or_default();
                *n += 1;
                let take = used + per_number <= budget && (!spread || *n <= 5);
                if take {
                    used += per_number;
                    Some(long_fraction(&mut seed, MAX_DIGITS, &den))
                } else {
                    Some(Q::zero())
                }
            },
        );
    };
    let mut concentrated = certificate().clone();
    lp_numbers(&mut concentrated, false);
    let mut spread = long_vehicle.clone();
    lp_numbers(&mut spread, true);
    let mut both = long_vehicle.clone();
    lp_numbers(&mut both, false);
    // 3. The enclosures' numerators and W as long as allowed.
    let mut enclosures = long_vehicle.clone();
    let two = num_bigint::BigInt::from(2);
    let dyadic = two.pow(ENCLOSURE_BITS as u32);
    let big = long_fraction(&mut 7, MAX_DIGITS, &two).numer().clone();
    map_numbers(&mut enclosures["arm_angle"], "arm_angle", &mut |path, _| {
        if path.ends_with(".lo") {
            Some(Q::new(big.clone(), dyadic.clone()))
        } else if path.ends_with(".hi") {
            Some(Q::new(&big + 1, dyadic.clone()))
        } else {
            None
        }
    });
    let w_den: num_bigint::BigInt = ten.pow(MAX_DIGITS as u32 - 1) * 7 + 1;
    map_numbers(
        &mut enclosures["aggregate_bound"],
        "aggregate_bound",
        &mut |_, _| Some(long_fraction(&mut 11, MAX_DIGITS, &w_den)),
    );
    println!("case                                   bytes    check (s)  outcome");
    for (name, doc) in [
        ("genuine", certificate().clone()),
        ("longest-vehicle", long_vehicle),
        ("lp-numbers-concentrated", concentrated),
        ("lp-numbers-spread-longest-vehicle", spread),
        ("lp-numbers-longest-vehicle", both),
        ("enclosures-and-w-longest-vehicle", enclosures),
    ] {
        let text = serde_json::to_string(&doc).unwrap();
        assert!(text.len() <= MAX_FILE_BYTES, "{name}: {} bytes", text.len());
        std::fs::write(dir.join(format!("{name}.json")), &text).unwrap();
        let t = std::time::Instant::now();
        let r = check_certificate_text(text.as_bytes());
        let outcome = match &r {
            Ok(_) => "verified".to_string(),
            Err(CheckError::Refused(f)) => format!("refused ({} reasons; {})", f.len(), f[0]),
            Err(e) => e.to_string(),
        };
        let outcome: String = outcome.chars().take(90).collect();
        println!(
            "{name:<38} {:>8} {:>9.2}  {outcome}",
            text.len(),
            t.elapsed().as_secs_f64()
        );
    }
}

fn corpus_dir() -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("fuzz/corpus/certificate")
}

/// Writes the fuzzing seed corpus (`fuzz/corpus/certificate/`): genuine certificates and
/// forgeries of the kinds the issue lists. Run once after a format change.
#[test]
#[ignore = "writes fuzz/corpus/certificate/ (`-- --ignored write_the_fuzz_seed_corpus`)"]
fn write_the_fuzz_seed_corpus() {
    let dir = corpus_dir();
    std::fs::create_dir_all(&dir).unwrap();
    let compact = |v: &Value| serde_json::to_string(v).unwrap();
    let full = certify_design(NAME, experimental(), ForceModel::FullThrustVector).unwrap();
    let mut f78 = certificate().clone();
    let mut p = experimental();
    p.thrust_max *= int(10);
    with_vehicle(&mut f78, &p);
    let genuine = compact(certificate());
    let files: Vec<(&str, String)> = vec![
        ("genuine-experimental-paper.json", genuine.clone()),
        ("genuine-experimental-full-thrust.json", compact(&full)),
        (
            "forged-rotation-bound-1000.json",
            compact(&forged(|d| d["rotation"]["angle_error_bound_rad"] = "1000".into())),
        ),
        (
            "forged-empty-with-invented-claim.json",
            compact(&forged(|d| {
                d["configurations"] = json!({});
                d["arm_angle"] = Value::Null;
                d["aggregate_bound"]["counterexample"] = json!(["1", "2", "3", "4"]);
            })),
        ),
        (
            "forged-arm-angle-entry-for-four-arms.json",
            compact(&forged(|d| {
                let extra = d["arm_angle"]["configurations"]["two_arms_folded_24"].clone();
                d["arm_angle"]["configurations"]["four_arms_folded"] = extra;
            })),
        ),
        ("forged-f-max-78-with-its-digest.json", compact(&f78)),
        (
            "forged-duplicate-key.json",
            genuine.replacen("\"thrust_max\":\"39/5\"", "\"thrust_max\":\"78\",\"thrust_max\":\"39/5\"", 1),
        ),
        (
            "forged-arm-angle-too-many-digits.json",
            r#"{"format":"hinged-quad design certificate v2","vehicle":{"arm_angle":"1/1000000000000000000000000000000000000000000000000001"}}"#.into(),
        ),
        ("forged-not-json.txt", "certificate: yes".into()),
        ("forged-deep-nesting.json", "[".repeat(64) + &"]".repeat(64)),
        ("forged-format-v1.json", r#"{"format":"hinged-quad design certificate v1"}"#.into()),
    ];
    for (name, text) in files {
        std::fs::write(dir.join(name), text).unwrap();
    }
}

#[test]
fn the_fuzz_seed_corpus_is_what_its_names_say() {
    let mut n = 0;
    for entry in std::fs::read_dir(corpus_dir()).unwrap() {
        let path = entry.unwrap().path();
        let name = path.file_name().unwrap().to_string_lossy().to_string();
        let bytes = std::fs::read(&path).unwrap();
        let r = check_certificate_text(&bytes);
        if name.starts_with("genuine-") {
            assert!(r.is_ok(), "{name}: {:?}", r.err());
        } else {
            assert!(
                matches!(&r, Err(CheckError::Refused(f)) if !f.is_empty()),
                "{name}: {:?}",
                r.map(|r| r.statements)
            );
        }
        n += 1;
    }
    assert!(n >= 8, "{n} seeds");
}

#[test]
fn arbitrary_bytes_truncations_and_byte_edits_are_refused_without_panicking() {
    let genuine = serde_json::to_string(certificate()).unwrap().into_bytes();
    let mut seed = 0x5eedu64;
    let mut next = |m: usize| {
        seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (seed >> 33) as usize % m
    };
    for _ in 0..100 {
        let cut = next(genuine.len());
        assert!(
            check_certificate_text(&genuine[..cut]).is_err(),
            "cut at {cut}"
        );
        let len = next(300);
        let junk: Vec<u8> = (0..len).map(|_| next(256) as u8).collect();
        assert!(check_certificate_text(&junk).is_err());
    }
    // A byte changed inside a number or a key (the compact text has no whitespace to edit;
    // the vehicle's name is free text, and left alone).
    let name_at = String::from_utf8_lossy(&genuine).find(NAME).unwrap();
    for _ in 0..25 {
        let mut edited = genuine.clone();
        let at = next(edited.len());
        if (name_at..name_at + NAME.len()).contains(&at) {
            continue;
        }
        let old = edited[at];
        edited[at] = if old.is_ascii_digit() {
            b'0' + (old - b'0' + 1) % 10
        } else {
            b'#'
        };
        assert!(check_certificate_text(&edited).is_err(), "byte {at}");
    }
}
