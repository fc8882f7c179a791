//! The independent checker of design certificates.
//!
//! It rebuilds the exact model from the decimals embedded in the certificate
//! ([`ExactModel::new`]) and each claim's LP from its definition ([`Claim::lp`]), and then
//! verifies, in exact arithmetic and without the LP solver ([`super::lp::solve_lp`]) or the
//! enclosure routines that produced the numbers:
//! - optimality certificates: `x` satisfies every row, `y_le ⪰ 0`,
//!   `A_eqᵀ y_eq + A_leᵀ y_le = c` and `cᵀx = bᵀy` (weak duality: `x` is optimal and the
//!   value is the optimum); Farkas certificates: `Aᵀy = 0`, `y_le ⪰ 0`, `bᵀy < 0`;
//! - enclosures: `lo² ≤ x ≤ hi²` for square roots, and for sines its own Taylor sum with the
//!   first omitted term as error; the arm-angle verdicts recomputed from them;
//! - the aggregate bound: `W M = G` exactly, the rows' equal magnitudes and signs, and the
//!   counterexample's rows `⪰ 0` with the aggregate `< 0`.

use num_traits::{Signed, Zero};
use serde_json::Value;

use super::claims::Claim;
use super::design::{force_model_from_name, FORMAT};
use super::exact_model::{ExactModel, ExactParams};
use super::lp::{Lp, LpCertificate};
use super::rational::{from_text, int, Q};
use crate::configuration::Configuration;

/// The checker's verdict on a certificate document.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct CheckReport {
    /// Every statement was verified and none failed.
    pub verified: bool,
    /// Statements verified.
    pub checked: usize,
    /// What failed, one line each.
    pub failures: Vec<String>,
}

impl CheckReport {
    fn require(&mut self, ok: bool, what: impl FnOnce() -> String) {
        if ok {
            self.checked += 1;
        } else {
            self.failures.push(what());
        }
    }
}

fn dot(a: &[Q], b: &[Q]) -> Q {
    a.iter().zip(b).fold(Q::zero(), |s, (x, y)| s + x * y)
}

/// Verifies one LP certificate against `lp`; `Ok(value)` (the optimum, or `None` when the
/// certificate proves infeasibility) or the reason.
pub fn verify_lp(lp: &Lp, cert: &LpCertificate) -> Result<Option<Q>, String> {
    let n = lp.objective.len();
    let (y_eq, y_le) = match cert {
        LpCertificate::Optimal { y_eq, y_le, .. } | LpCertificate::Infeasible { y_eq, y_le } => {
            (y_eq, y_le)
        }
    };
    if y_eq.len() != lp.equalities.len() || y_le.len() != lp.inequalities.len() {
        return Err("multiplier count differs from the LP's rows".into());
    }
    if y_le.iter().any(|y| y.is_negative()) {
        return Err("a negative inequality multiplier".into());
    }
    // Aᵀ y.
    let mut aty = vec![Q::zero(); n];
    for ((a, _), y) in lp.equalities.iter().zip(y_eq) {
        for (s, ai) in aty.iter_mut().zip(a) {
            *s += ai * y;
        }
    }
    for ((a, _), y) in lp.inequalities.iter().zip(y_le) {
        for (s, ai) in aty.iter_mut().zip(a) {
            *s += ai * y;
        }
    }
    let by: Q = lp
        .equalities
        .iter()
        .zip(y_eq)
        .chain(lp.inequalities.iter().zip(y_le))
        .fold(Q::zero(), |s, ((_, b), y)| s + b * y);
    match cert {
        LpCertificate::Optimal { value, x, .. } => {
            if x.len() != n {
                return Err("wrong number of variables".into());
            }
            for (k, (a, b)) in lp.equalities.iter().enumerate() {
                if dot(a, x) != *b {
                    return Err(format!("equality {k} does not hold at x"));
                }
            }
            for (k, (a, b)) in lp.inequalities.iter().enumerate() {
                if dot(a, x) > *b {
                    return Err(format!("inequality {k} is violated at x"));
                }
            }
            if aty != lp.objective {
                return Err("the multipliers do not reproduce the objective (Aᵀy ≠ c)".into());
            }
            let cx = dot(&lp.objective, x);
            if cx != by {
                return Err("duality gap: cᵀx ≠ bᵀy".into());
            }
            if *value != cx {
                return Err("the stated optimum is not cᵀx".into());
            }
            Ok(Some(cx))
        }
        LpCertificate::Infeasible { .. } => {
            if aty.iter().any(|v| !v.is_zero()) {
                return Err("Farkas: Aᵀy ≠ 0".into());
            }
            if !by.is_negative() {
                return Err("Farkas: bᵀy is not negative".into());
            }
            Ok(None)
        }
    }
}

/// Checks that `[lo, hi]` contains `sin x` by the checker's own alternating Taylor sum.
fn sine_contained(x: &Q, lo: &Q, hi: &Q) -> bool {
    if x.abs() > int(1) {
        return false;
    }
    let mut sum = Q::zero();
    let mut term = x.clone();
    let mut k = 1i64;
    for _ in 0..45 {
        sum += &term;
        term = -&term * x * x / (int(k + 1) * int(k + 2));
        k += 2;
    }
    let err = term.abs();
    *lo <= &sum - &err && &sum + &err <= *hi
}

fn q_at(v: &Value, path: &[&str]) -> Option<Q> {
    let mut cur = v;
    for p in path {
        cur = cur.get(p)?;
    }
    from_text(cur.as_str()?)
}

fn interval(v: &Value) -> Option<(Q, Q)> {
    Some((
        from_text(v.get("lo")?.as_str()?)?,
        from_text(v.get("hi")?.as_str()?)?,
    ))
}

fn mul(a: &(Q, Q), b: &(Q, Q)) -> (Q, Q) {
    // Positive intervals only (checked by the caller).
    (&a.0 * &b.0, &a.1 * &b.1)
}

fn verdict_of(lhs: &(Q, Q), rhs: &(Q, Q)) -> &'static str {
    if lhs.0 >= rhs.1 {
        "proven"
    } else if lhs.1 < rhs.0 {
        "refuted"
    } else {
        "undecided"
    }
}

/// Checks a design certificate document.
pub fn check_design(doc: &Value) -> CheckReport {
    let mut r = CheckReport::default();
    if doc.get("format").and_then(|f| f.as_str()) != Some(FORMAT) {
        r.failures.push(format!("not a {FORMAT:?} document"));
        return r;
    }
    let force = doc
        .get("force_model")
        .and_then(|f| f.as_str())
        .and_then(force_model_from_name);
    let params = doc.get("vehicle").map(ExactParams::from_json);
    let (Some(force), Some(Ok(params))) = (force, params) else {
        r.failures
            .push("the vehicle parameters or the force model cannot be read".into());
        return r;
    };
    let model = match ExactModel::new(params, force) {
        Ok(m) => m,
        Err(e) => {
            r.failures
                .push(format!("the exact model cannot be built: {e}"));
            return r;
        }
    };
    let t = q_at(doc, &["rotation", "half_angle_tangent"]);
    r.require(
        t.as_ref() == Some(&model.rotation.half_angle_tangent),
        || "the hinge rotation differs from the one rebuilt from θ".into(),
    );
    let configs = doc.get("configurations").and_then(|c| c.as_object());
    let count = configs.map_or(0, |c| c.len());
    r.require(count == model.configurations.len(), || {
        format!(
            "{count} configurations certified, the vehicle has {}",
            model.configurations.len()
        )
    });
    for c in &model.configurations {
        let name = c.configuration.name();
        let claims = configs.and_then(|m| m.get(name));
        for claim in Claim::all() {
            let key = claim.key();
            let cert = claims
                .and_then(|m| m.get(&key))
                .and_then(LpCertificate::from_json);
            let Some(cert) = cert else {
                r.failures
                    .push(format!("{name}: {key}: missing or malformed"));
                continue;
            };
            let lp = claim.lp(&model.params, c);
            match verify_lp(&lp, &cert) {
                Ok(_) => r.checked += 1,
                Err(e) => r.failures.push(format!("{name}: {key}: {e}")),
            }
        }
    }
    check_arm_angle(doc, &model, &mut r);
    check_aggregate(doc, &model, &mut r);
    r.verified = r.failures.is_empty() && r.checked > 0;
    r
}

fn check_arm_angle(doc: &Value, model: &ExactModel, r: &mut CheckReport) {
    let Some(a) = doc.get("arm_angle").filter(|a| !a.is_null()) else {
        r.require(
            model.configuration(Configuration::Unfolded).is_none(),
            || "arm_angle: missing".into(),
        );
        return;
    };
    let p = &model.params;
    let theta = &p.arm_angle;
    let a_lo = q_at(a, &["half_tenth_degree_lo"]);
    // The stated lower end of 0.05° = π/3600 must be below it: π's first 40 decimals.
    let pi_lo = super::rational::parse_decimal("3.1415926535897932384626433832795028841971")
        .unwrap_or_else(Q::zero);
    r.require(
        a_lo.as_ref()
            .is_some_and(|x| x * int(3600) <= pi_lo && x.is_positive()),
        || "arm_angle: 0.05° lower end not below π/3600".into(),
    );
    let a_lo = a_lo.unwrap_or_else(Q::zero);
    let mut sines = Vec::new();
    for (key, x) in [
        ("sin_theta", theta.clone()),
        ("sin_theta_minus", theta - &a_lo),
        ("sin_theta_plus", theta + &a_lo),
    ] {
        let e = a.get(key).and_then(interval);
        let ok = e
            .as_ref()
            .is_some_and(|(lo, hi)| lo.is_positive() && sine_contained(&x, lo, hi));
        r.require(ok, || format!("arm_angle: {key} does not enclose the sine"));
        sines.push(e.unwrap_or((Q::zero(), Q::zero())));
    }
    let sqrt2 = a.get("sqrt2").and_then(interval);
    let two = int(2);
    r.require(
        sqrt2
            .as_ref()
            .is_some_and(|(lo, hi)| lo.is_positive() && lo * lo <= two && hi * hi >= two),
        || "arm_angle: sqrt2 does not enclose √2".into(),
    );
    let sqrt2 = sqrt2.unwrap_or((Q::zero(), Q::zero()));
    // The adjacent distances against the exact unfolded propeller positions.
    let mut l = (Q::zero(), Q::zero());
    if let Some(u) = model.configuration(Configuration::Unfolded) {
        let d = a.get("adjacent_distances").and_then(|d| d.as_array());
        for i in 0..4 {
            let pr = &u.propeller_from_body_com;
            let (pa, pb) = (&pr[i], &pr[(i + 1) % 4]);
            let dx = &pa[0] - &pb[0];
            let dy = &pa[1] - &pb[1];
            let sq = &dx * &dx + &dy * &dy;
            let e = d.and_then(|d| d.get(i)).and_then(interval);
            let ok = e
                .as_ref()
                .is_some_and(|(lo, hi)| lo.is_positive() && lo * lo <= sq && hi * hi >= sq);
            r.require(ok, || {
                format!("arm_angle: distance {i} does not enclose the root")
            });
            if let Some((lo, hi)) = e {
                l = (&l.0 + lo / int(4), &l.1 + hi / int(4));
            }
        }
    }
    let cs = a.get("configurations");
    for cfg in [
        Configuration::TwoArmsFolded24,
        Configuration::TwoArmsFolded24Payload,
    ] {
        let Some(c) = model.configuration(cfg) else {
            continue;
        };
        let doc_c = cs.and_then(|m| m.get(cfg.name()));
        let torque = &p.kappa_forward * c.weight(p);
        let t = (torque.clone(), torque);
        let lever = |f: &Q| {
            let f = f.abs();
            mul(&(&l.0 * &f, &l.1 * &f), &sqrt2)
        };
        let angle = verdict_of(&mul(&lever(&p.thrust_min), &sines[0]), &t);
        let thrust = if p.thrust_max >= c.weight(p) / int(2) {
            "proven"
        } else {
            "refuted"
        };
        let des = lever(&p.thrust_design_reverse);
        let below = verdict_of(&t, &mul(&des, &sines[1]));
        let above = verdict_of(&mul(&des, &sines[2]), &t);
        let design = if cfg.holds_payload() {
            // eq:armAngleComp sizes θ for the vehicle without payload.
            "not applicable"
        } else if below == "proven" && above == "proven" {
            "proven"
        } else if below == "refuted" || above == "refuted" {
            "refuted"
        } else {
            "undecided"
        };
        for (key, want) in [
            ("angle_condition", angle),
            ("thrust_condition", thrust),
            ("design_angle", design),
        ] {
            let got = doc_c
                .and_then(|d| d.get(key))
                .and_then(|d| d.get("verdict"))
                .and_then(|v| v.as_str());
            r.require(got == Some(want), || {
                format!(
                    "arm_angle: {}: {key}: the certificate says {got:?}, the check gives {want}",
                    cfg.name()
                )
            });
        }
    }
}

fn check_aggregate(doc: &Value, model: &ExactModel, r: &mut CheckReport) {
    let Some(c) = model.configuration(Configuration::Unfolded) else {
        return;
    };
    let a = doc.get("aggregate_bound");
    let w: Option<Vec<Vec<Q>>> = a.and_then(|a| a.get("w")).and_then(|w| {
        w.as_array()?
            .iter()
            .map(|row| {
                row.as_array()?
                    .iter()
                    .map(|e| from_text(e.as_str()?))
                    .collect::<Option<Vec<Q>>>()
            })
            .collect()
    });
    let Some(w) = w.filter(|w| w.len() == 4 && w.iter().all(|r| r.len() == 4)) else {
        r.failures
            .push("aggregate_bound: W missing or malformed".into());
        return;
    };
    // W M = G, so W = G M⁻¹ (M is invertible unfolded: checked by M's rows reproducing G).
    let wm_is_g = (0..4).all(|i| {
        (0..4).all(|j| {
            let s = (0..4).fold(Q::zero(), |s, k| s + &w[i][k] * &c.mixer[k][j]);
            s == c.folding[i][j]
        })
    });
    r.require(wm_is_g, || "aggregate_bound: W M ≠ G".into());
    check_w_claims(a, &w, r);
}

fn check_w_claims(a: Option<&Value>, w: &[Vec<Q>], r: &mut CheckReport) {
    let cf = w[0][0].clone();
    let mags: Vec<Q> = (1..4).map(|k| w[0][k].abs()).collect();
    let equal = w
        .iter()
        .all(|row| row[0] == cf && (1..4).all(|k| row[k].abs() == mags[k - 1]));
    let stated = a
        .and_then(|a| a.get("equal_magnitudes"))
        .and_then(|v| v.as_bool());
    r.require(stated == Some(equal), || {
        format!("aggregate_bound: equal magnitudes stated {stated:?}, found {equal}")
    });
    // The implication: row_i(v) = c_f v_0 + Σ s_k c_k v_k ≥ c_f v_0 − Σ c_k |v_k| = aggregate.
    // It needs the equal magnitudes only (checked above) — nothing else to verify.
    let v: Option<Vec<Q>> = a
        .and_then(|a| a.get("counterexample"))
        .and_then(|v| v.as_array())
        .and_then(|v| v.iter().map(|e| from_text(e.as_str()?)).collect());
    match v {
        Some(v) if v.len() == 4 => {
            let rows_hold = w.iter().all(|row| !dot(row, &v).is_negative());
            let aggregate =
                &cf * &v[0] - (1..4).fold(Q::zero(), |s, k| s + &mags[k - 1] * v[k].abs());
            r.require(rows_hold && aggregate.is_negative(), || {
                "aggregate_bound: the counterexample is not one (rows ≥ 0, aggregate < 0)".into()
            });
        }
        _ => r.require(!equal, || "aggregate_bound: counterexample missing".into()),
    }
}
