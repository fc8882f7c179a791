//! The vehicle model in exact rational arithmetic: the twin of [`crate::geometry`],
//! [`crate::mixer`] and [`crate::folding_bounds`] (at `ω = 0`) over [`Q`].
//!
//! **What is exact.** Every parameter is the decimal of the vehicle file (see
//! [`rational::from_f64_decimal`]). The one irrational input is the hinge rotation
//! `R_z(ψ_1)`, `ψ_1 = θ − π/4`: it is replaced by the exactly orthogonal rational rotation
//! with half-angle tangent `t` (`cos = (1 − t²)/(1 + t²)`, `sin = 2t/(1 + t²)`), `t` a
//! dyadic within `2^−160` of `tan(ψ_1/2)`; [`RationalRotation::angle_error_bound`] is a
//! proven bound on `|ψ_1' − ψ_1|` (below 1e-40 rad for the experimental vehicle). Arms 2–4
//! are arm 1 mirrored (`ψ_2 = π − ψ_1`, `ψ_3 = ψ_1 − π`, `ψ_4 = −ψ_1`), exactly as the
//! hinges are (`HINGE_SIGNS`), so the model's symmetries hold exactly.
//!
//! Then, as in the `f64` model (same derivation, same paper labels):
//! `d_{A_iB} = −d_{BH_i} − R^{BA_i} d_{HA}`, `d_{P_iB} = d_{A_iB} + R^{BA_i} d_{PA}`,
//! `M` column `i` = `(z_i·z_B, (d_{P_iC} × z_i + κ_i z_i)ᵀ)`, and `G` row `i` = the holding
//! sign times arm `i`'s hinge torque `y_A·τ_r^A` per unit thrust with `ω̇ = J_Σ⁻¹ M_τ u`
//! (`eq:angaccCE`) and `a = z_B f_Σ / m_Σ` (`eq:accCE`, the paper's) or the full thrust vector.

use num_traits::{One, Signed, Zero};

use super::document::MAX_VEHICLE_DIGITS;
use super::rational::{
    self, decimal_digits, dot, from_f64_decimal, int, inverse, mat_mul, mat_vec, round_down,
    sin_cos_enclosure, sqrt_enclosure, to_text, Matrix, Vector, Q,
};
use super::CertifyError;
use crate::configuration::{Configuration, PropellerDirection};
use crate::folding_bounds::ForceModel;
use crate::vehicle::{InertiaSource, VehicleParams};

/// A 3-vector of rationals.
pub type V3 = [Q; 3];

/// The vehicle parameters as exact decimals (the fields the locked-arm model uses).
#[derive(Clone, Debug, PartialEq)]
pub struct ExactParams {
    /// `g`, m/s².
    pub gravity: Q,
    /// `m_A`, kg.
    pub arm_mass: Q,
    /// `m_B`, kg.
    pub body_mass: Q,
    /// `J_A`, kg m², arm frame.
    pub arm_inertia: [V3; 3],
    /// `d_{PA}^A`, m.
    pub propeller_from_arm_com: V3,
    /// `d_{HA}^A`, m.
    pub hinge_from_arm_com: V3,
    /// `d_{BH_1}^B`, m.
    pub body_com_from_hinge_1: V3,
    /// `θ`, rad.
    pub arm_angle: Q,
    /// `κ⁺`, m.
    pub kappa_forward: Q,
    /// `κ⁻`, m.
    pub kappa_reverse: Q,
    /// `f_min`, N.
    pub thrust_min: Q,
    /// `f_max`, N.
    pub thrust_max: Q,
    /// `f_des`, N.
    pub thrust_design_reverse: Q,
    /// Measured `J_Σ` per configuration in [`Configuration::ALL`] order (kg m², at `C`,
    /// frame `B`); `None` where the vehicle lacks the configuration.
    pub vehicle_inertia: [Option<[V3; 3]>; 5],
    /// Payload mass (kg) and `d_{DB}^B` (m).
    pub payload: Option<(Q, V3)>,
}

/// The decimal of `x`, refused when its numerator or denominator has more digits than the
/// format allows ([`MAX_VEHICLE_DIGITS`]).
fn dec(field: &'static str, x: f64) -> Result<Q, CertifyError> {
    let q = from_f64_decimal(x).ok_or(CertifyError::NotFinite { field })?;
    let digits = decimal_digits(q.numer()).max(decimal_digits(q.denom()));
    if digits > MAX_VEHICLE_DIGITS {
        return Err(CertifyError::TooManyDigits {
            field,
            value: x,
            digits,
        });
    }
    Ok(q)
}

fn dec3(field: &'static str, v: &nalgebra::Vector3<f64>) -> Result<V3, CertifyError> {
    Ok([dec(field, v.x)?, dec(field, v.y)?, dec(field, v.z)?])
}

fn dec33(field: &'static str, m: &nalgebra::Matrix3<f64>) -> Result<[V3; 3], CertifyError> {
    let row = |r: usize| -> Result<V3, CertifyError> {
        Ok([
            dec(field, m[(r, 0)])?,
            dec(field, m[(r, 1)])?,
            dec(field, m[(r, 2)])?,
        ])
    };
    Ok([row(0)?, row(1)?, row(2)?])
}

impl ExactParams {
    /// The decimals of `params`. Whole-vehicle inertias must be the measured ones (the
    /// certificates are about the file's numbers; derived inertias are not supported yet),
    /// and every decimal's numerator and denominator must have at most
    /// [`MAX_VEHICLE_DIGITS`] digits (the format's limit; `1e-30` has 31).
    pub fn from_params(params: &VehicleParams<f64>) -> Result<Self, CertifyError> {
        use crate::vehicle::field as f;
        if params.inertia.source != InertiaSource::Measured {
            return Err(CertifyError::DerivedInertia);
        }
        let mut vehicle_inertia: [Option<[V3; 3]>; 5] = Default::default();
        for (slot, cfg) in vehicle_inertia.iter_mut().zip(Configuration::ALL) {
            if let Some(j) = params.measured_vehicle_inertia(cfg) {
                *slot = Some(dec33(VehicleParams::<f64>::inertia_field(cfg), &j)?);
            }
        }
        let payload = match &params.payload {
            Some(p) => Some((
                dec(f::PAYLOAD_MASS, p.mass)?,
                dec3(f::PAYLOAD_COM, &p.com_from_body_com)?,
            )),
            None => None,
        };
        let prop = &params.propeller;
        Ok(ExactParams {
            gravity: dec(f::GRAVITY, params.gravity)?,
            arm_mass: dec(f::ARM_MASS, params.arm_mass)?,
            body_mass: dec(f::BODY_MASS, params.body_mass)?,
            arm_inertia: dec33(f::ARM_INERTIA, &params.arm_inertia)?,
            propeller_from_arm_com: dec3(
                f::PROPELLER_FROM_ARM_COM,
                &params.propeller_from_arm_com,
            )?,
            hinge_from_arm_com: dec3(f::HINGE_FROM_ARM_COM, &params.hinge_from_arm_com)?,
            body_com_from_hinge_1: dec3(f::BODY_COM_FROM_HINGE_1, &params.body_com_from_hinge_1)?,
            arm_angle: dec(f::ARM_ANGLE, params.arm_angle)?,
            kappa_forward: dec(f::KAPPA_FORWARD, prop.kappa_forward)?,
            kappa_reverse: dec(f::KAPPA_REVERSE, prop.kappa_reverse)?,
            thrust_min: dec(f::THRUST_MIN, prop.thrust_min)?,
            thrust_max: dec(f::THRUST_MAX, prop.thrust_max)?,
            thrust_design_reverse: dec(f::THRUST_DESIGN_REVERSE, prop.thrust_design_reverse)?,
            vehicle_inertia,
            payload,
        })
    }

    /// The parameters as JSON: every value an exact rational string.
    pub fn to_json(&self) -> serde_json::Value {
        let s = |x: &Q| serde_json::Value::String(to_text(x));
        let v3 = |v: &V3| serde_json::Value::Array(v.iter().map(s).collect());
        let m33 = |m: &[V3; 3]| serde_json::Value::Array(m.iter().map(v3).collect());
        let mut inertia = serde_json::Map::new();
        for (j, cfg) in self.vehicle_inertia.iter().zip(Configuration::ALL) {
            if let Some(j) = j {
                inertia.insert(cfg.name().to_string(), m33(j));
            }
        }
        serde_json::json!({
            "gravity": s(&self.gravity),
            "arm_mass": s(&self.arm_mass),
            "body_mass": s(&self.body_mass),
            "arm_inertia": m33(&self.arm_inertia),
            "propeller_from_arm_com": v3(&self.propeller_from_arm_com),
            "hinge_from_arm_com": v3(&self.hinge_from_arm_com),
            "body_com_from_hinge_1": v3(&self.body_com_from_hinge_1),
            "arm_angle": s(&self.arm_angle),
            "kappa_forward": s(&self.kappa_forward),
            "kappa_reverse": s(&self.kappa_reverse),
            "thrust_min": s(&self.thrust_min),
            "thrust_max": s(&self.thrust_max),
            "thrust_design_reverse": s(&self.thrust_design_reverse),
            "vehicle_inertia": inertia,
            "payload": self.payload.as_ref().map(|(m, d)| serde_json::json!({
                "mass": s(m), "com_from_body_com": v3(d)
            })),
        })
    }
}

/// The rational stand-in for `R_z(ψ_1)`.
#[derive(Clone, Debug, PartialEq)]
pub struct RationalRotation {
    /// `t ≈ tan(ψ_1 / 2)`, a dyadic rational.
    pub half_angle_tangent: Q,
    /// `cos ψ_1' = (1 − t²)/(1 + t²)`.
    pub cos: Q,
    /// `sin ψ_1' = 2t/(1 + t²)`.
    pub sin: Q,
    /// A proven bound on `|ψ_1' − ψ_1|`, rad.
    pub angle_error_bound: Q,
}

impl RationalRotation {
    /// The rotation for hinge yaw `ψ_1 = θ − π/4` (`|θ| ≤ 1`).
    pub fn for_arm_angle(theta: &Q) -> Result<Self, CertifyError> {
        let (s_t, c_t) = sin_cos_enclosure(theta, 40).ok_or(CertifyError::ArmAngleRange)?;
        let half = Q::new(1.into(), 2.into());
        let r2 = sqrt_enclosure(&half, 200).ok_or(CertifyError::ArmAngleRange)?;
        // cos ψ_1 = (cos θ + sin θ)/√2, sin ψ_1 = (sin θ − cos θ)/√2.
        let minus_c = c_t.scale(&int(-1));
        let cos_psi = c_t.add(&s_t).mul(&r2);
        let sin_psi = s_t.add(&minus_c).mul(&r2);
        let (c, s) = (cos_psi.mid(), sin_psi.mid());
        let t = round_down(&(&s / (int(1) + &c)), 160);
        let d = int(1) + &t * &t;
        let cos = (int(1) - &t * &t) / &d;
        let sin = (int(2) * &t) / &d;
        // |cos' − cos ψ| ≤ |cos' − mid| + width/2, and the same for sin; the angle between
        // two unit vectors is at most (π/2) × chord < 2 × (Δcos + Δsin).
        let dc = (&cos - &c).abs() + cos_psi.width() / int(2);
        let ds = (&sin - &s).abs() + sin_psi.width() / int(2);
        Ok(RationalRotation {
            half_angle_tangent: t,
            cos,
            sin,
            // Rounded up to a multiple of 2^−256 (still a bound; a short number).
            angle_error_bound: rational::round_up(&(int(2) * (dc + ds)), 256),
        })
    }

    /// `(cos ψ_i, sin ψ_i)` of arm `i` (0-based): arm 1 mirrored as the hinges are.
    pub fn arm(&self, i: usize) -> (Q, Q) {
        let (c, s) = (self.cos.clone(), self.sin.clone());
        match i {
            0 => (c, s),
            1 => (-c, s),
            2 => (-c, -s),
            _ => (c, -s),
        }
    }
}

/// One configuration of the exact model.
#[derive(Clone, Debug, PartialEq)]
pub struct ExactConfiguration {
    /// Which configuration.
    pub configuration: Configuration,
    /// `M` (4×4): `(f_Σ, τ) = M u`.
    pub mixer: Matrix,
    /// `G` (4×4): `G u ⪰ 0` holds every arm (N m per N).
    pub folding: Matrix,
    /// Thrust box lower ends (direction-restricted: `0` or `f_min`), N.
    pub lower: Vector,
    /// Thrust box upper ends (`f_max` or `0`), N.
    pub upper: Vector,
    /// `m_Σ`, kg.
    pub total_mass: Q,
    /// Unfolded propeller positions `d_{P_iB}^B` (m), for the arm-angle conditions.
    pub propeller_from_body_com: [V3; 4],
}

impl ExactConfiguration {
    /// `m_Σ g`, N.
    pub fn weight(&self, params: &ExactParams) -> Q {
        &self.total_mass * &params.gravity
    }
}

/// The exact model of every configuration the vehicle has.
#[derive(Clone, Debug, PartialEq)]
pub struct ExactModel {
    /// The parameters.
    pub params: ExactParams,
    /// The hinge rotation.
    pub rotation: RationalRotation,
    /// The acceleration model of the folding bounds.
    pub force_model: ForceModel,
    /// The configurations, in [`Configuration::ALL`] order (absent ones skipped).
    pub configurations: Vec<ExactConfiguration>,
}

fn cross(a: &V3, b: &V3) -> V3 {
    [
        &a[1] * &b[2] - &a[2] * &b[1],
        &a[2] * &b[0] - &a[0] * &b[2],
        &a[0] * &b[1] - &a[1] * &b[0],
    ]
}

fn add(a: &V3, b: &V3) -> V3 {
    [&a[0] + &b[0], &a[1] + &b[1], &a[2] + &b[2]]
}

fn sub(a: &V3, b: &V3) -> V3 {
    [&a[0] - &b[0], &a[1] - &b[1], &a[2] - &b[2]]
}

fn scale(a: &V3, k: &Q) -> V3 {
    [&a[0] * k, &a[1] * k, &a[2] * k]
}

fn m3v(m: &[V3; 3], v: &V3) -> V3 {
    [dot(&m[0], v), dot(&m[1], v), dot(&m[2], v)]
}

fn m3_to_matrix(m: &[V3; 3]) -> Matrix {
    m.iter().map(|r| r.to_vec()).collect()
}

fn matrix_to_m3(m: &Matrix) -> Option<[V3; 3]> {
    let r = |i: usize| -> Option<V3> {
        let row = m.get(i)?;
        Some([
            row.first()?.clone(),
            row.get(1)?.clone(),
            row.get(2)?.clone(),
        ])
    };
    Some([r(0)?, r(1)?, r(2)?])
}

fn transpose3(m: &[V3; 3]) -> [V3; 3] {
    core::array::from_fn(|i| core::array::from_fn(|j| m[j][i].clone()))
}

impl ExactModel {
    /// Builds the exact model of `params` with the folding bounds' `force_model`. Refused:
    /// a non-positive gravity, arm, body or payload mass (the model divides by `m_Σ`), an arm
    /// angle outside `[−1, 1]` rad, a singular inertia.
    pub fn new(params: ExactParams, force_model: ForceModel) -> Result<Self, CertifyError> {
        for (field, x) in [
            ("gravity", &params.gravity),
            ("arm_mass", &params.arm_mass),
            ("body_mass", &params.body_mass),
        ]
        .into_iter()
        .chain(params.payload.as_ref().map(|(m, _)| ("payload.mass", m)))
        {
            if !x.is_positive() {
                return Err(CertifyError::NotPositive { field });
            }
        }
        let rotation = RationalRotation::for_arm_angle(&params.arm_angle)?;
        let mut configurations = Vec::new();
        for (k, cfg) in Configuration::ALL.into_iter().enumerate() {
            let Some(j) = &params.vehicle_inertia[k] else {
                continue;
            };
            if cfg.holds_payload() && params.payload.is_none() {
                continue;
            }
            configurations.push(build_configuration(
                &params,
                &rotation,
                cfg,
                j,
                force_model,
            )?);
        }
        Ok(ExactModel {
            params,
            rotation,
            force_model,
            configurations,
        })
    }

    /// The configuration, if the vehicle has it.
    pub fn configuration(&self, cfg: Configuration) -> Option<&ExactConfiguration> {
        self.configurations.iter().find(|c| c.configuration == cfg)
    }
}

fn build_configuration(
    p: &ExactParams,
    rot: &RationalRotation,
    cfg: Configuration,
    vehicle_inertia: &[V3; 3],
    force_model: ForceModel,
) -> Result<ExactConfiguration, CertifyError> {
    let zero = || Q::zero();
    let one = Q::one;
    let pattern = cfg.fold_pattern();
    let mut body_from_arm: Vec<[V3; 3]> = Vec::new();
    let mut arm_com: Vec<V3> = Vec::new();
    let mut prop: Vec<V3> = Vec::new();
    let signs = [(1, 1), (-1, 1), (-1, -1), (1, -1)];
    for (i, (sx, sy)) in signs.into_iter().enumerate() {
        let (c, s) = rot.arm(i);
        let r_bh: [V3; 3] = [
            [c.clone(), -s.clone(), zero()],
            [s, c, zero()],
            [zero(), zero(), one()],
        ];
        // R_y(90°): x → −z, z → x.
        let r_ba = if pattern.is_folded(i) {
            let fold = [
                [zero(), zero(), one()],
                [zero(), one(), zero()],
                [-one(), zero(), zero()],
            ];
            let m = mat_mul(&m3_to_matrix(&r_bh), &m3_to_matrix(&fold));
            matrix_to_m3(&m).ok_or(CertifyError::Internal("rotation"))?
        } else {
            r_bh
        };
        let d = &p.body_com_from_hinge_1;
        let hinge = [-(&d[0] * int(sx)), -(&d[1] * int(sy)), -d[2].clone()];
        let com = sub(&hinge, &m3v(&r_ba, &p.hinge_from_arm_com));
        let pr = add(&com, &m3v(&r_ba, &p.propeller_from_arm_com));
        body_from_arm.push(r_ba);
        arm_com.push(com);
        prop.push(pr);
    }
    let payload = if cfg.holds_payload() {
        p.payload.clone()
    } else {
        None
    };
    let total_mass = &p.body_mass
        + &p.arm_mass * int(4)
        + payload.as_ref().map_or_else(Q::zero, |(m, _)| m.clone());
    let mut moment = [zero(), zero(), zero()];
    for a in &arm_com {
        moment = add(&moment, &scale(a, &p.arm_mass));
    }
    if let Some((m, d)) = &payload {
        moment = add(&moment, &scale(d, m));
    }
    let vcom = scale(&moment, &total_mass.recip());
    // The mixer.
    let mut mixer: Matrix = vec![vec![zero(); 4]; 4];
    let mut kappa = Vec::new();
    let mut axes = Vec::new();
    for i in 0..4 {
        let magnitude = match cfg.propeller_direction(i) {
            PropellerDirection::Reverse => p.kappa_reverse.clone(),
            PropellerDirection::Forward => p.kappa_forward.clone(),
        };
        let k = if i % 2 == 0 { -magnitude } else { magnitude };
        let z = [
            body_from_arm[i][0][2].clone(),
            body_from_arm[i][1][2].clone(),
            body_from_arm[i][2][2].clone(),
        ];
        let torque = add(&cross(&sub(&prop[i], &vcom), &z), &scale(&z, &k));
        mixer[0][i] = z[2].clone();
        for r in 0..3 {
            mixer[r + 1][i] = torque[r].clone();
        }
        kappa.push(k);
        axes.push(z);
    }
    // The folding bounds.
    let j_inv =
        inverse(&m3_to_matrix(vehicle_inertia)).ok_or(CertifyError::SingularInertia(cfg))?;
    let mut folding: Matrix = vec![vec![zero(); 4]; 4];
    for j in 0..4 {
        let torque = vec![
            mixer[1][j].clone(),
            mixer[2][j].clone(),
            mixer[3][j].clone(),
        ];
        let ang = mat_vec(&j_inv, &torque);
        let ang = [ang[0].clone(), ang[1].clone(), ang[2].clone()];
        let force = match force_model {
            ForceModel::ThrustAlongBodyZ => [zero(), zero(), mixer[0][j].clone()],
            ForceModel::FullThrustVector => axes[j].clone(),
        };
        let com_acc = scale(&force, &total_mass.recip());
        for i in 0..4 {
            let r = sub(&arm_com[i], &vcom);
            let arm_acc = add(&com_acc, &cross(&ang, &r));
            let r_ab = transpose3(&body_from_arm[i]);
            let thrust = if i == j { one() } else { zero() };
            let z = [zero(), zero(), one()];
            let f_r = sub(
                &scale(&z, &thrust),
                &scale(&m3v(&r_ab, &arm_acc), &p.arm_mass),
            );
            let tau = sub(
                &sub(
                    &add(
                        &scale(&cross(&p.propeller_from_arm_com, &z), &thrust),
                        &scale(&z, &(&kappa[i] * &thrust)),
                    ),
                    &cross(&p.hinge_from_arm_com, &f_r),
                ),
                &m3v(&p.arm_inertia, &m3v(&r_ab, &ang)),
            );
            let holding = if pattern.is_folded(i) { one() } else { -one() };
            folding[i][j] = &tau[1] * holding;
        }
    }
    let mut lower = Vec::new();
    let mut upper = Vec::new();
    for i in 0..4 {
        match cfg.propeller_direction(i) {
            PropellerDirection::Forward => {
                lower.push(zero());
                upper.push(p.thrust_max.clone());
            }
            PropellerDirection::Reverse => {
                lower.push(p.thrust_min.clone());
                upper.push(zero());
            }
        }
    }
    Ok(ExactConfiguration {
        configuration: cfg,
        mixer,
        folding,
        lower,
        upper,
        total_mass,
        propeller_from_body_com: [
            prop[0].clone(),
            prop[1].clone(),
            prop[2].clone(),
            prop[3].clone(),
        ],
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::VehicleModel;
    use crate::FoldingBoundSettings;

    fn exact(force: ForceModel) -> ExactModel {
        let p = ExactParams::from_params(&VehicleParams::experimental()).unwrap();
        ExactModel::new(p, force).unwrap()
    }

    #[test]
    fn the_rational_rotation_is_within_1e_40_rad_of_the_files_angle() {
        let m = exact(ForceModel::ThrustAlongBodyZ);
        let r = &m.rotation;
        assert_eq!(&r.cos * &r.cos + &r.sin * &r.sin, int(1));
        assert!(
            r.angle_error_bound
                < rational::parse_decimal("0.0000000000000000000000000000000000000001").unwrap()
        );
        let psi = 0.20717058f64 - std::f64::consts::FRAC_PI_4;
        assert!((rational::to_f64(&r.cos) - psi.cos()).abs() < 1e-16);
        assert!((rational::to_f64(&r.sin) - psi.sin()).abs() < 1e-16);
    }

    #[test]
    fn exact_mixers_and_folding_bounds_match_the_f64_model_to_1e_13() {
        for (force, settings) in [
            (ForceModel::ThrustAlongBodyZ, FoldingBoundSettings::PAPER),
            (
                ForceModel::FullThrustVector,
                FoldingBoundSettings {
                    force_model: ForceModel::FullThrustVector,
                    ..FoldingBoundSettings::PAPER
                },
            ),
        ] {
            let e = exact(force);
            let f = VehicleModel::<f64>::with_settings(VehicleParams::experimental(), settings)
                .unwrap();
            assert_eq!(e.configurations.len(), 5);
            for c in &e.configurations {
                let fc = f.configuration(c.configuration).unwrap();
                for i in 0..4 {
                    for j in 0..4 {
                        let m = rational::to_f64(&c.mixer[i][j]);
                        let g = rational::to_f64(&c.folding[i][j]);
                        let (mf, gf) = (
                            fc.mixer.matrix[(i, j)],
                            fc.folding_bounds.thrust_space[(i, j)],
                        );
                        assert!((m - mf).abs() <= 1e-13 * (1.0 + mf.abs()), "{c:?} M {i}{j}");
                        assert!((g - gf).abs() <= 1e-13 * (1.0 + gf.abs()), "{c:?} G {i}{j}");
                    }
                }
            }
        }
    }

    #[test]
    fn the_unfolded_rows_have_exactly_equal_magnitudes() {
        // The symmetry the paper's aggregation needs holds exactly, not to rounding.
        let e = exact(ForceModel::ThrustAlongBodyZ);
        let c = e.configuration(Configuration::Unfolded).unwrap();
        for j in 0..4 {
            let a = c.folding[0][j].abs();
            for i in 1..4 {
                assert_eq!(c.folding[i][(j + i) % 4].abs().is_zero(), a.is_zero());
            }
        }
        let weights: Vec<Q> = (0..4).map(|i| c.folding[i].iter().sum()).collect();
        assert!(weights.windows(2).all(|w| w[0] == w[1]), "{weights:?}");
    }

    #[test]
    fn decimals_longer_than_the_format_allows_are_refused_naming_the_field() {
        let mut v = VehicleParams::experimental();
        v.body_mass = 1e-45;
        assert_eq!(
            ExactParams::from_params(&v),
            Err(CertifyError::TooManyDigits {
                field: crate::vehicle::field::BODY_MASS,
                value: 1e-45,
                digits: 46
            })
        );
        v.body_mass = 1e-30;
        assert!(ExactParams::from_params(&v).is_ok());
    }

    #[test]
    fn a_massless_vehicle_is_refused_not_divided_by() {
        let mut p = ExactParams::from_params(&VehicleParams::experimental()).unwrap();
        p.body_mass = -&p.arm_mass * int(4);
        assert_eq!(
            ExactModel::new(p, ForceModel::ThrustAlongBodyZ),
            Err(CertifyError::NotPositive { field: "body_mass" })
        );
    }
}
