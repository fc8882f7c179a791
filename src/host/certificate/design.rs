//! The producer of a vehicle's design certificate: every LP claim of every configuration
//! ([`super::claims`]), the arm-angle conditions (`eq:armAngleIneq`, `eq:armAngleComp`) as
//! exact inequalities over proven enclosures, and the finding about
//! `eq:aggregateThrustBound` (the aggregate implies the per-arm rows; an exact counterexample
//! to the converse).
//!
//! **Arm angle.** With arms 2 and 4 folded, hover needs (`eq:armAngleIneq`)
//! `sin θ ≥ κ⁺ m_Σ g / (l √2 |f_min|)` and `f_max ≥ m_Σ g / 2`; the design choice
//! (`eq:armAngleComp`) is `sin θ_des = κ⁺ m_Σ g / (l √2 |f_des|)`, proven here to lie within
//! the paper's printed precision (±0.05°) of the file's `θ`. `l` is the mean planar distance
//! of adjacent unfolded propellers in the exact geometry. Each side is a product of positive
//! enclosures (`sin` by Taylor series, `√` by Newton from above), so an inequality is
//! *proven* when the enclosures separate, *refuted* when they separate the other way.

use num_traits::{Signed, Zero};
use serde_json::{json, Map, Value};

use super::claims::Claim;
use super::exact_model::{ExactConfiguration, ExactModel, ExactParams};
use super::lp::{solve_lp, LpCertificate};
use super::rational::{int, pi_enclosure};
use super::rational::{
    inverse, mat_mul, sin_cos_enclosure, sqrt_enclosure, to_text, Enclosure, Matrix, Q,
};
use super::CertifyError;
use crate::configuration::Configuration;
use crate::folding_bounds::ForceModel;

/// The certificate document's format tag.
pub const FORMAT: &str = "hinged-quad design certificate v1";

/// Bits of the square-root enclosures.
const SQRT_BITS: usize = 200;
/// Taylor terms of the sine enclosures.
const SIN_TERMS: usize = 40;

fn enc_json(e: &Enclosure) -> Value {
    json!({"lo": to_text(&e.lo), "hi": to_text(&e.hi)})
}

/// `"paper"` or `"full_thrust"`.
pub fn force_model_name(f: ForceModel) -> &'static str {
    match f {
        ForceModel::ThrustAlongBodyZ => "paper",
        ForceModel::FullThrustVector => "full_thrust",
    }
}

/// From [`force_model_name`].
pub fn force_model_from_name(s: &str) -> Option<ForceModel> {
    match s {
        "paper" => Some(ForceModel::ThrustAlongBodyZ),
        "full_thrust" => Some(ForceModel::FullThrustVector),
        _ => None,
    }
}

/// The whole certificate of `params` (a JSON document, rationals as exact strings).
pub fn certify_design(
    name: &str,
    params: ExactParams,
    force_model: ForceModel,
) -> Result<Value, CertifyError> {
    let model = ExactModel::new(params, force_model)?;
    let mut configurations = Map::new();
    for c in &model.configurations {
        let mut claims = Map::new();
        for claim in Claim::all() {
            let lp = claim.lp(&model.params, c);
            let cert = solve_lp(&lp).ok_or(CertifyError::Internal("an LP without certificate"))?;
            claims.insert(claim.key(), cert.to_json());
        }
        configurations.insert(c.configuration.name().to_string(), Value::Object(claims));
    }
    Ok(json!({
        "format": FORMAT,
        "vehicle_name": name,
        "force_model": force_model_name(force_model),
        "vehicle": model.params.to_json(),
        "rotation": {
            "half_angle_tangent": to_text(&model.rotation.half_angle_tangent),
            "angle_error_bound_rad": to_text(&model.rotation.angle_error_bound),
        },
        "configurations": configurations,
        "arm_angle": arm_angle(&model)?,
        "aggregate_bound": aggregate_bound(&model)?,
    }))
}

/// The enclosures of the adjacent unfolded propeller distances `d_12, d_23, d_34, d_41`.
pub fn adjacent_distances(c: &ExactConfiguration) -> Vec<(Q, Enclosure)> {
    let p = &c.propeller_from_body_com;
    (0..4)
        .filter_map(|i| {
            let (a, b) = (&p[i], &p[(i + 1) % 4]);
            let dx = &a[0] - &b[0];
            let dy = &a[1] - &b[1];
            let sq = &dx * &dx + &dy * &dy;
            sqrt_enclosure(&sq, SQRT_BITS).map(|e| (sq, e))
        })
        .collect()
}

/// `l √2 |f|` enclosed, from the distance enclosures and `√2`.
fn lever(distances: &[Enclosure], sqrt2: &Enclosure, f_abs: &Q) -> Enclosure {
    let sum = distances
        .iter()
        .fold(Enclosure::point(Q::zero()), |s, d| s.add(d));
    sum.scale(&(f_abs / int(4))).mul(sqrt2)
}

/// Decides `lhs ≥ rhs` for enclosures: `Some(true)` proven, `Some(false)` refuted, `None` open.
fn at_least(lhs: &Enclosure, rhs: &Enclosure) -> Option<bool> {
    if lhs.lo >= rhs.hi {
        Some(true)
    } else if lhs.hi < rhs.lo {
        Some(false)
    } else {
        None
    }
}

fn verdict(v: Option<bool>) -> &'static str {
    match v {
        Some(true) => "proven",
        Some(false) => "refuted",
        None => "undecided",
    }
}

fn arm_angle(model: &ExactModel) -> Result<Value, CertifyError> {
    let p = &model.params;
    let Some(unfolded) = model.configuration(Configuration::Unfolded) else {
        return Ok(Value::Null);
    };
    let distances = adjacent_distances(unfolded);
    let d_enc: Vec<Enclosure> = distances.iter().map(|(_, e)| e.clone()).collect();
    let sqrt2 = sqrt_enclosure(&int(2), SQRT_BITS).ok_or(CertifyError::Internal("√2"))?;
    let theta = &p.arm_angle;
    let (sin_theta, _) = sin_cos_enclosure(theta, SIN_TERMS).ok_or(CertifyError::ArmAngleRange)?;
    let a_lo = pi_enclosure().lo / int(3600);
    let (sin_minus, _) =
        sin_cos_enclosure(&(theta - &a_lo), SIN_TERMS).ok_or(CertifyError::ArmAngleRange)?;
    let (sin_plus, _) =
        sin_cos_enclosure(&(theta + &a_lo), SIN_TERMS).ok_or(CertifyError::ArmAngleRange)?;
    let mut per_config = Map::new();
    for cfg in [
        Configuration::TwoArmsFolded24,
        Configuration::TwoArmsFolded24Payload,
    ] {
        let Some(c) = model.configuration(cfg) else {
            continue;
        };
        let torque = Enclosure::point(&p.kappa_forward * c.weight(p));
        // eq:armAngleIneq: sin θ · l √2 |f_min| ≥ κ⁺ m_Σ g.
        let lhs = lever(&d_enc, &sqrt2, &p.thrust_min.abs()).mul(&sin_theta);
        let angle = at_least(&lhs, &torque);
        let half_weight = c.weight(p) / int(2);
        let thrust = p.thrust_max >= half_weight;
        // eq:armAngleComp within ±0.05°: sin(θ − a) l√2|f_des| ≤ κ⁺ m g ≤ sin(θ + a) l√2|f_des|.
        let des = lever(&d_enc, &sqrt2, &p.thrust_design_reverse.abs());
        let below = at_least(&torque, &des.mul(&sin_minus));
        let above = at_least(&des.mul(&sin_plus), &torque);
        let design = match (below, above) {
            (Some(true), Some(true)) => Some(true),
            (Some(false), _) | (_, Some(false)) => Some(false),
            _ => None,
        };
        // eq:armAngleComp sizes θ for the vehicle without payload.
        let design_verdict = if cfg.holds_payload() {
            "not applicable"
        } else {
            verdict(design)
        };
        per_config.insert(
            cfg.name().to_string(),
            json!({
                "weight_torque": to_text(&torque.lo),
                "angle_condition": {
                    "claim": "sin θ · l √2 |f_min| ≥ κ⁺ m_Σ g  (eq:armAngleIneq)",
                    "lhs": enc_json(&lhs),
                    "verdict": verdict(angle),
                },
                "thrust_condition": {
                    "claim": "f_max ≥ m_Σ g / 2  (eq:armAngleIneq)",
                    "half_weight": to_text(&half_weight),
                    "verdict": verdict(Some(thrust)),
                },
                "design_angle": {
                    "claim": "|θ − asin(κ⁺ m_Σ g / (l √2 |f_des|))| ≤ 0.05°  (eq:armAngleComp)",
                    "lower_side": enc_json(&des.mul(&sin_minus)),
                    "upper_side": enc_json(&des.mul(&sin_plus)),
                    "verdict": design_verdict,
                },
            }),
        );
    }
    Ok(json!({
        "sin_theta": enc_json(&sin_theta),
        "sin_theta_minus": enc_json(&sin_minus),
        "sin_theta_plus": enc_json(&sin_plus),
        "half_tenth_degree_lo": to_text(&a_lo),
        "sqrt2": enc_json(&sqrt2),
        "adjacent_distances": distances.iter().map(|(_, e)| enc_json(e)).collect::<Vec<_>>(),
        "configurations": per_config,
    }))
}

/// `W = G M⁻¹` of the unfolded configuration, its sign patterns, and the counterexample.
fn aggregate_bound(model: &ExactModel) -> Result<Value, CertifyError> {
    let Some(c) = model.configuration(Configuration::Unfolded) else {
        return Ok(Value::Null);
    };
    let m_inv = inverse(&c.mixer).ok_or(CertifyError::Internal("unfolded M singular"))?;
    let w: Matrix = mat_mul(&c.folding, &m_inv);
    let cf = w[0][0].clone();
    let mags: Vec<Q> = (1..4).map(|k| w[0][k].abs()).collect();
    let mut signs = Vec::new();
    let mut equal = true;
    for row in &w {
        equal &= row[0] == cf;
        let s: Vec<i64> = (1..4)
            .map(|k| {
                equal &= row[k].abs() == mags[k - 1];
                if row[k].is_negative() {
                    -1
                } else {
                    1
                }
            })
            .collect();
        signs.push(s);
    }
    // A sign pattern of v no row has the opposite of: aggregate < 0 while every row ≥ 0.
    let patterns: Vec<[i64; 3]> = (0..8)
        .map(|b| {
            [
                if b & 1 == 0 { 1 } else { -1 },
                if b & 2 == 0 { 1 } else { -1 },
                if b & 4 == 0 { 1 } else { -1 },
            ]
        })
        .collect();
    let missing = patterns
        .into_iter()
        .find(|p| signs.iter().all(|s| !(0..3).all(|k| s[k] == -p[k])));
    let weight = c.weight(&model.params);
    let counterexample = match (missing, equal && mags.iter().all(|m| m.is_positive())) {
        (Some(p), true) => {
            // v = (m g, ε p_x / c_x, ε p_y / c_y, ε p_z / c_z), ε = c_f m g / 2: the aggregate
            // is c_f m g − 3ε < 0, every row c_f m g + ε (±1 or +3) ≥ c_f m g / 2.
            let eps = &cf * &weight / int(2);
            let mut v = vec![weight.clone()];
            for k in 0..3 {
                v.push(&eps * int(p[k]) / &mags[k]);
            }
            Some(v)
        }
        _ => None,
    };
    Ok(json!({
        "w": w.iter().map(|r| r.iter().map(to_text).collect::<Vec<_>>()).collect::<Vec<_>>(),
        "equal_magnitudes": equal,
        "row_signs": signs,
        "counterexample": counterexample.map(|v| v.iter().map(to_text).collect::<Vec<_>>()),
    }))
}

/// The summary document of `--json` (values read from a certificate document).
pub fn summary(certificate: &Value, verified: bool) -> Value {
    let mut configs = Map::new();
    if let Some(all) = certificate
        .get("configurations")
        .and_then(|v| v.as_object())
    {
        for (name, claims) in all {
            let value = |key: &str| -> Value {
                claims
                    .get(key)
                    .and_then(LpCertificate::from_json)
                    .and_then(|c| c.value().map(|v| Value::String(to_text(v))))
                    .unwrap_or(Value::Null)
            };
            let mut authority = Map::new();
            let mut negative = Map::new();
            for axis in ["tau_x", "tau_y", "tau_z", "f_sigma"] {
                let pair = |sign: &str| {
                    // The most negative value is −max(−x).
                    let neg = |v: Value| match v.as_str().and_then(super::rational::from_text) {
                        Some(q) if sign == "negative" => Value::String(to_text(&-q)),
                        _ => v,
                    };
                    json!({
                        "thrust_only": neg(value(&format!("authority/{axis}/{sign}/thrust_only"))),
                        "with_folding": neg(value(&format!("authority/{axis}/{sign}/with_folding"))),
                    })
                };
                authority.insert(axis.to_string(), pair("positive"));
                negative.insert(axis.to_string(), pair("negative"));
            }
            let margin = value("hover_margin");
            configs.insert(
                name.clone(),
                json!({
                    "hover_feasible": margin.as_str().and_then(super::rational::from_text)
                        .map(|q| !q.is_negative()),
                    "hover_margin_n_m": margin,
                    "authority": authority,
                    "authority_negative": negative,
                }),
            );
        }
    }
    let yaw = configs.get("unfolded").and_then(|u| {
        let t = |k: &str| {
            u["authority"]["tau_z"][k]
                .as_str()
                .and_then(super::rational::from_text)
        };
        let (a, b) = (t("thrust_only")?, t("with_folding")?);
        (!a.is_zero()).then(|| to_text(&(int(1) - b / a)))
    });
    json!({
        "verified": verified,
        "vehicle_name": certificate.get("vehicle_name"),
        "force_model": certificate.get("force_model"),
        "configurations": configs,
        "unfolded_yaw_authority_reduction": yaw,
        "arm_angle": certificate.get("arm_angle").map(|a| {
            let mut m = Map::new();
            if let Some(cs) = a.get("configurations").and_then(|c| c.as_object()) {
                for (k, v) in cs {
                    m.insert(k.clone(), json!({
                        "angle_condition": v["angle_condition"]["verdict"],
                        "thrust_condition": v["thrust_condition"]["verdict"],
                        "design_angle": v["design_angle"]["verdict"],
                    }));
                }
            }
            Value::Object(m)
        }),
        "aggregate_bound": certificate.get("aggregate_bound").map(|a| json!({
            "implies_per_arm_rows": a["equal_magnitudes"],
            "converse_counterexample": a["counterexample"],
        })),
    })
}
