//! The producer of a vehicle's design certificate: every LP claim of every configuration
//! ([`super::claims`]), the arm-angle conditions (`eq:armAngleIneq`, `eq:armAngleComp`) as
//! exact inequalities over proven enclosures, and the finding about
//! `eq:aggregateThrustBound` (the aggregate implies the per-arm rows; an exact counterexample
//! to the converse).
//!
//! **Arm angle.** With arms 2 and 4 folded, hover needs (`eq:armAngleIneq`)
//! `sin θ ≥ κ⁺ m_Σ g / (l √2 |f_min|)` and `f_max ≥ m_Σ g / 2`; the design choice
//! (`eq:armAngleComp`) is `sin θ_des = κ⁺ m_Σ g / (l √2 |f_des|)`, proven here to lie within
//! `a` = [`design_angle_tolerance`] (the paper's printed precision 0.05°, rounded down) of
//! the file's `θ`. `l` is the mean planar distance of adjacent unfolded propellers in the
//! exact geometry. Each side is an interval product of enclosures (`sin` by Taylor series,
//! `√` by Newton from above, rounded outward to multiples of `2^−256`), so an inequality is
//! *proven* when the enclosures separate, *refuted* when they separate the other way.

use num_traits::{Signed, Zero};
use serde_json::{json, Map, Value};

use super::claims::Claim;
use super::document::ENCLOSURE_BITS;
use super::exact_model::{ExactConfiguration, ExactModel, ExactParams};
use super::lp::solve_lp;
use super::rational::{int, pi_enclosure};
use super::rational::{
    inverse, mat_mul, sin_cos_enclosure, sqrt_enclosure, to_text, Enclosure, Matrix, Q,
};
use super::vehicle_digest::vehicle_digest;
use super::CertifyError;
use crate::configuration::Configuration;
use crate::folding_bounds::ForceModel;

/// The certificate document's format tag.
pub const FORMAT: &str = "hinged-quad design certificate v2";

/// Bits of the square-root enclosures (before rounding to [`ENCLOSURE_BITS`]).
const SQRT_BITS: usize = 240;
/// Taylor terms of the sine enclosures.
const SIN_TERMS: usize = 40;

/// The configurations with arm-angle conditions (arms 2 and 4 folded), where the vehicle has
/// them.
pub const ARM_ANGLE_CONFIGURATIONS: [Configuration; 2] = [
    Configuration::TwoArmsFolded24,
    Configuration::TwoArmsFolded24Payload,
];

/// The statement of `eq:armAngleIneq`'s angle condition.
pub const ANGLE_CONDITION: &str = "sin θ · l √2 |f_min| ≥ κ⁺ m_Σ g  (eq:armAngleIneq)";
/// The statement of `eq:armAngleIneq`'s thrust condition.
pub const THRUST_CONDITION: &str = "f_max ≥ m_Σ g / 2  (eq:armAngleIneq)";
/// The statement of `eq:armAngleComp` (`a` = [`design_angle_tolerance`] ≤ 0.05°).
pub const DESIGN_ANGLE: &str =
    "|θ − asin(κ⁺ m_Σ g / (l √2 |f_des|))| ≤ a, a = π_lo/3600 ≤ 0.05°  (eq:armAngleComp)";

/// The format's tolerance of `eq:armAngleComp`: `a = π_lo / 3600` rad with `π_lo` π's lower
/// 40-decimal bound, just below the paper's printed precision 0.05° = π/3600.
pub fn design_angle_tolerance() -> Q {
    pi_enclosure().lo / int(3600)
}

/// What the exact comparison of two enclosed quantities shows.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Verdict {
    /// The inequality holds.
    Proven,
    /// Its negation holds.
    Refuted,
    /// The enclosures overlap (only within their widths, ≤ 2⁻²²⁴ relative, of a tie).
    Undecided,
    /// The condition does not apply to the configuration.
    NotApplicable,
}

impl Verdict {
    /// `"proven"`, `"refuted"`, `"undecided"`, `"not applicable"`.
    pub fn name(self) -> &'static str {
        match self {
            Verdict::Proven => "proven",
            Verdict::Refuted => "refuted",
            Verdict::Undecided => "undecided",
            Verdict::NotApplicable => "not applicable",
        }
    }

    /// `lhs ≥ rhs` for enclosures: proven when `lhs.lo ≥ rhs.hi`, refuted when
    /// `lhs.hi < rhs.lo`.
    pub fn at_least(lhs: &Enclosure, rhs: &Enclosure) -> Verdict {
        if lhs.lo >= rhs.hi {
            Verdict::Proven
        } else if lhs.hi < rhs.lo {
            Verdict::Refuted
        } else {
            Verdict::Undecided
        }
    }

    /// Both hold (proven), either fails (refuted), else undecided.
    pub fn both(a: Verdict, b: Verdict) -> Verdict {
        match (a, b) {
            (Verdict::Proven, Verdict::Proven) => Verdict::Proven,
            (Verdict::Refuted, _) | (_, Verdict::Refuted) => Verdict::Refuted,
            _ => Verdict::Undecided,
        }
    }
}

/// The arm-angle verdicts of one configuration, from the enclosures (the definitions the
/// producer and the checker share).
#[derive(Clone, Debug, PartialEq)]
pub struct ArmAngleSides {
    /// `κ⁺ m_Σ g`, N m.
    pub weight_torque: Q,
    /// `sin θ · l √2 |f_min|`.
    pub lhs: Enclosure,
    /// `m_Σ g / 2`, N.
    pub half_weight: Q,
    /// `sin(θ − a) · l √2 |f_des|`.
    pub lower_side: Enclosure,
    /// `sin(θ + a) · l √2 |f_des|`.
    pub upper_side: Enclosure,
    /// `eq:armAngleIneq`, the angle.
    pub angle_condition: Verdict,
    /// `eq:armAngleIneq`, the thrust.
    pub thrust_condition: Verdict,
    /// `eq:armAngleComp` (not applicable with the payload: it sizes θ without).
    pub design_angle: Verdict,
}

/// The enclosures `eq:armAngleIneq` and `eq:armAngleComp` are decided from.
#[derive(Clone, Debug, PartialEq)]
pub struct ArmAngleEnclosures {
    /// `sin θ`, `sin(θ − a)`, `sin(θ + a)`.
    pub sines: [Enclosure; 3],
    /// `√2`.
    pub sqrt2: Enclosure,
    /// The adjacent unfolded propeller distances `d_12, d_23, d_34, d_41`, m.
    pub distances: [Enclosure; 4],
}

impl ArmAngleEnclosures {
    /// `l √2 |f|` enclosed, `l` the mean of the distances.
    pub fn lever(&self, f_abs: &Q) -> Enclosure {
        let sum = self
            .distances
            .iter()
            .fold(Enclosure::point(Q::zero()), |s, d| s.add(d));
        sum.scale(&(f_abs / int(4))).mul(&self.sqrt2)
    }

    /// The sides and verdicts of `c` (`p` the parameters).
    pub fn sides(&self, p: &ExactParams, c: &ExactConfiguration) -> ArmAngleSides {
        let weight = c.weight(p);
        let weight_torque = &p.kappa_forward * &weight;
        let torque = Enclosure::point(weight_torque.clone());
        let lhs = self.lever(&p.thrust_min.abs()).mul(&self.sines[0]);
        let half_weight = weight / int(2);
        let des = self.lever(&p.thrust_design_reverse.abs());
        let lower_side = des.mul(&self.sines[1]);
        let upper_side = des.mul(&self.sines[2]);
        let design_angle = if c.configuration.holds_payload() {
            Verdict::NotApplicable
        } else {
            Verdict::both(
                Verdict::at_least(&torque, &lower_side),
                Verdict::at_least(&upper_side, &torque),
            )
        };
        ArmAngleSides {
            angle_condition: Verdict::at_least(&lhs, &torque),
            thrust_condition: if p.thrust_max >= half_weight {
                Verdict::Proven
            } else {
                Verdict::Refuted
            },
            design_angle,
            weight_torque,
            lhs,
            half_weight,
            lower_side,
            upper_side,
        }
    }
}

/// An enclosure as `{"lo", "hi"}`.
pub fn enclosure_json(e: &Enclosure) -> Value {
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
        "vehicle_digest": vehicle_digest(&model.params),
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
            sqrt_enclosure(&sq, SQRT_BITS).map(|e| (sq, e.rounded_outward(ENCLOSURE_BITS)))
        })
        .collect()
}

fn arm_angle(model: &ExactModel) -> Result<Value, CertifyError> {
    let p = &model.params;
    let Some(unfolded) = model.configuration(Configuration::Unfolded) else {
        return Ok(Value::Null);
    };
    let distances: Vec<Enclosure> = adjacent_distances(unfolded)
        .into_iter()
        .map(|(_, e)| e)
        .collect();
    let distances: [Enclosure; 4] = distances
        .try_into()
        .map_err(|_| CertifyError::Internal("a propeller distance"))?;
    let sqrt2 = sqrt_enclosure(&int(2), SQRT_BITS)
        .ok_or(CertifyError::Internal("√2"))?
        .rounded_outward(ENCLOSURE_BITS);
    let theta = &p.arm_angle;
    let a = design_angle_tolerance();
    let sine = |x: &Q| -> Result<Enclosure, CertifyError> {
        let (s, _) = sin_cos_enclosure(x, SIN_TERMS).ok_or(CertifyError::ArmAngleRange)?;
        Ok(s.rounded_outward(ENCLOSURE_BITS))
    };
    let enclosures = ArmAngleEnclosures {
        sines: [sine(theta)?, sine(&(theta - &a))?, sine(&(theta + &a))?],
        sqrt2,
        distances,
    };
    let mut per_config = Map::new();
    for cfg in ARM_ANGLE_CONFIGURATIONS {
        let Some(c) = model.configuration(cfg) else {
            continue;
        };
        let s = enclosures.sides(p, c);
        per_config.insert(
            cfg.name().to_string(),
            json!({
                "weight_torque": to_text(&s.weight_torque),
                "angle_condition": {
                    "claim": ANGLE_CONDITION,
                    "lhs": enclosure_json(&s.lhs),
                    "verdict": s.angle_condition.name(),
                },
                "thrust_condition": {
                    "claim": THRUST_CONDITION,
                    "half_weight": to_text(&s.half_weight),
                    "verdict": s.thrust_condition.name(),
                },
                "design_angle": {
                    "claim": DESIGN_ANGLE,
                    "lower_side": enclosure_json(&s.lower_side),
                    "upper_side": enclosure_json(&s.upper_side),
                    "verdict": s.design_angle.name(),
                },
            }),
        );
    }
    let [s0, s1, s2] = &enclosures.sines;
    Ok(json!({
        "sin_theta": enclosure_json(s0),
        "sin_theta_minus": enclosure_json(s1),
        "sin_theta_plus": enclosure_json(s2),
        "half_tenth_degree_lo": to_text(&a),
        "sqrt2": enclosure_json(&enclosures.sqrt2),
        "adjacent_distances": enclosures.distances.iter().map(enclosure_json).collect::<Vec<_>>(),
        "configurations": per_config,
    }))
}

/// What `eq:aggregateThrustBound`'s finding is, read off `W = G M⁻¹` (unfolded): the
/// definitions the producer and the checker share.
#[derive(Clone, Debug, PartialEq)]
pub struct AggregateShape {
    /// Every row has the same `c_f = W_{i0}` and the same magnitudes `c_k = |W_{ik}|` as row 0:
    /// then `c_f v_0 − Σ c_k |v_k| ≥ 0` (the aggregate) implies every row `W_i v ≥ 0`.
    pub equal_magnitudes: bool,
    /// The signs of `W_{ik}`, `k = 1..3`, per row (`+1` for zero).
    pub row_signs: Vec<[i64; 3]>,
    /// A sign pattern `p` of `(τ_x, τ_y, τ_z)` no row has the opposite of, when the magnitudes
    /// are equal and `c_f`, `c_k` positive: then `v = (m g, ε p_k / c_k)`, `ε = c_f m g / 2`,
    /// has the aggregate `c_f m g − 3ε < 0` and every row `≥ c_f m g − ε > 0`, refuting the
    /// converse. The format requires a counterexample exactly when this exists.
    pub counterexample_pattern: Option<[i64; 3]>,
}

impl AggregateShape {
    /// The shape of `w` (4 × 4).
    pub fn of(w: &[Vec<Q>]) -> AggregateShape {
        let cf = w[0][0].clone();
        let mags: Vec<Q> = (1..4).map(|k| w[0][k].abs()).collect();
        let equal_magnitudes = w
            .iter()
            .all(|row| row[0] == cf && (1..4).all(|k| row[k].abs() == mags[k - 1]));
        let sign = |x: &Q| if x.is_negative() { -1 } else { 1 };
        let row_signs: Vec<[i64; 3]> = w
            .iter()
            .map(|row| [sign(&row[1]), sign(&row[2]), sign(&row[3])])
            .collect();
        let positive = cf.is_positive() && mags.iter().all(|m| m.is_positive());
        let counterexample_pattern = (equal_magnitudes && positive)
            .then(|| {
                (0..8)
                    .map(|b| [b & 1, b & 2, b & 4].map(|bit| if bit == 0 { 1 } else { -1 }))
                    .find(|p| row_signs.iter().all(|s| !(0..3).all(|k| s[k] == -p[k])))
            })
            .flatten();
        AggregateShape {
            equal_magnitudes,
            row_signs,
            counterexample_pattern,
        }
    }

    /// The format's counterexample `v = (m g, ε p_k / c_k)`, `ε = c_f m g / 2`, for the
    /// pattern `p` (`w` the `W` this shape is of, `weight` = `m_Σ g`).
    pub fn counterexample(&self, w: &[Vec<Q>], weight: &Q) -> Option<Vec<Q>> {
        let p = self.counterexample_pattern?;
        let eps = &w[0][0] * weight / int(2);
        let mut v = vec![weight.clone()];
        for k in 0..3 {
            v.push(&eps * int(p[k]) / w[0][k + 1].abs());
        }
        Some(v)
    }
}

/// `W = G M⁻¹` of the unfolded configuration, its sign patterns, and the counterexample.
fn aggregate_bound(model: &ExactModel) -> Result<Value, CertifyError> {
    let Some(c) = model.configuration(Configuration::Unfolded) else {
        return Ok(Value::Null);
    };
    let m_inv = inverse(&c.mixer).ok_or(CertifyError::Internal("unfolded M singular"))?;
    let w: Matrix = mat_mul(&c.folding, &m_inv);
    let shape = AggregateShape::of(&w);
    let counterexample = shape.counterexample(&w, &c.weight(&model.params));
    Ok(json!({
        "w": w.iter().map(|r| r.iter().map(to_text).collect::<Vec<_>>()).collect::<Vec<_>>(),
        "equal_magnitudes": shape.equal_magnitudes,
        "row_signs": shape.row_signs,
        "counterexample": counterexample.map(|v| v.iter().map(to_text).collect::<Vec<_>>()),
    }))
}
