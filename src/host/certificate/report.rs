//! What the checker verified ([`Report`]) and its summary document: every value printed is
//! one the checker verified, none is read from the certificate unchecked.

use num_traits::{Signed, Zero};
use serde_json::{json, Map, Value};

use super::claims::{Axis, Claim};
use super::design::{force_model_name, ArmAngleSides};
use super::document::Failure;
use super::exact_model::ExactParams;
use super::rational::{int, to_text, Q};
use super::vehicle_digest::vehicle_digest;
use crate::configuration::Configuration;
use crate::folding_bounds::ForceModel;

/// The LP claims of one configuration, as verified.
#[derive(Clone, Debug, PartialEq)]
pub struct ConfigurationClaims {
    /// Which configuration.
    pub configuration: Configuration,
    /// Each claim with its proven optimum, `None` where the LP was proven infeasible.
    pub claims: Vec<(Claim, Option<Q>)>,
}

impl ConfigurationClaims {
    /// The proven optimum of `claim` (`None`: infeasible, or not verified).
    pub fn value(&self, claim: Claim) -> Option<&Q> {
        self.claims
            .iter()
            .find(|(c, _)| *c == claim)
            .and_then(|(_, v)| v.as_ref())
    }

    /// Whether `claim` was verified (optimal or infeasible).
    pub fn verified(&self, claim: Claim) -> bool {
        self.claims.iter().any(|(c, _)| *c == claim)
    }
}

/// The verified finding about `eq:aggregateThrustBound`.
#[derive(Clone, Debug, PartialEq)]
pub struct AggregateFinding {
    /// The rows of `W` have equal magnitudes: the aggregate implies every per-arm row.
    pub implies_per_arm_rows: bool,
    /// A command `v` with every row `≥ 0` and the aggregate `< 0` (the converse refuted).
    pub converse_counterexample: Option<Vec<Q>>,
}

/// Everything a verified certificate proves.
#[derive(Clone, Debug, PartialEq)]
pub struct Report {
    /// The vehicle's name as the certificate gives it (free text: the digest identifies it).
    pub vehicle_name: String,
    /// The digest of the certified vehicle ([`vehicle_digest`]).
    pub vehicle_digest: String,
    /// The folding bounds' acceleration model.
    pub force_model: ForceModel,
    /// The certified vehicle's exact parameters.
    pub params: ExactParams,
    /// The LP claims, per configuration of the vehicle.
    pub configurations: Vec<ConfigurationClaims>,
    /// The arm-angle conditions, per configuration with arms 2 and 4 folded.
    pub arm_angle: Vec<(Configuration, ArmAngleSides)>,
    /// The aggregate bound's finding.
    pub aggregate: Option<AggregateFinding>,
    /// The statements verified: the LP claims, three arm-angle verdicts per configuration,
    /// the aggregate's implication (when shown) and its counterexample (when given).
    pub statements: usize,
}

impl Report {
    /// `Ok` when the certificate is of `params` (the same digest); otherwise the failure
    /// names both digests.
    pub fn bound_to(&self, params: &ExactParams, what: &str) -> Result<(), Failure> {
        let expected = vehicle_digest(params);
        if expected == self.vehicle_digest {
            Ok(())
        } else {
            Err(Failure::new(
                "vehicle_digest",
                self.vehicle_digest.clone(),
                format!(
                    "the certificate is of another vehicle than {what} (digest {expected}); it \
                     certifies the vehicle it contains, named {:?}",
                    self.vehicle_name
                ),
            ))
        }
    }

    /// The verified claims of `configuration`.
    pub fn configuration(&self, configuration: Configuration) -> Option<&ConfigurationClaims> {
        self.configurations
            .iter()
            .find(|c| c.configuration == configuration)
    }

    /// `1 − τ_z^{with folding} / τ_z^{thrust only}` unfolded (`sec:vehicleAgility`).
    pub fn unfolded_yaw_authority_reduction(&self) -> Option<Q> {
        let u = self.configuration(Configuration::Unfolded)?;
        let yaw = |with_folding| Claim::Authority {
            axis: Axis::TauZ,
            positive: true,
            with_folding,
        };
        let (a, b) = (u.value(yaw(false))?, u.value(yaw(true))?);
        (!a.is_zero()).then(|| int(1) - b / a)
    }

    /// The summary document of `certify --json` (rationals as exact strings).
    pub fn summary_json(&self) -> Value {
        let text = |q: Option<&Q>| q.map_or(Value::Null, |q| Value::String(to_text(q)));
        let mut configs = Map::new();
        for c in &self.configurations {
            let mut authority = Map::new();
            let mut negative = Map::new();
            for axis in Axis::ALL {
                let pair = |positive: bool| {
                    let v = |with_folding| {
                        let q = c.value(Claim::Authority {
                            axis,
                            positive,
                            with_folding,
                        });
                        // The most negative value is −max(−x).
                        text(q.map(|q| if positive { q.clone() } else { -q }).as_ref())
                    };
                    json!({"thrust_only": v(false), "with_folding": v(true)})
                };
                authority.insert(axis.name().to_string(), pair(true));
                negative.insert(axis.name().to_string(), pair(false));
            }
            let margin = c.value(Claim::HoverMargin);
            configs.insert(
                c.configuration.name().to_string(),
                json!({
                    // Proven infeasible (Farkas) or δ* < 0: hover with the folding bounds is not.
                    "hover_feasible": margin.is_some_and(|q| !q.is_negative()),
                    "hover_margin_n_m": text(margin),
                    "authority": authority,
                    "authority_negative": negative,
                }),
            );
        }
        let mut arm = Map::new();
        for (cfg, s) in &self.arm_angle {
            arm.insert(
                cfg.name().to_string(),
                json!({
                    "angle_condition": s.angle_condition.name(),
                    "thrust_condition": s.thrust_condition.name(),
                    "design_angle": s.design_angle.name(),
                }),
            );
        }
        json!({
            "verified": true,
            "statements": self.statements,
            "vehicle_name": self.vehicle_name,
            "vehicle_digest": self.vehicle_digest,
            "force_model": force_model_name(self.force_model),
            "configurations": configs,
            "unfolded_yaw_authority_reduction": text(self.unfolded_yaw_authority_reduction().as_ref()),
            "arm_angle": arm,
            "aggregate_bound": self.aggregate.as_ref().map(|a| json!({
                "implies_per_arm_rows": a.implies_per_arm_rows,
                "converse_counterexample": a.converse_counterexample.as_ref()
                    .map(|v| v.iter().map(to_text).collect::<Vec<_>>()),
            })),
        })
    }
}
