//! What a campaign's results depend on, recorded with them: the campaign's [`Fingerprint`].
//!
//! A draw's metrics are a function of the campaign table ([`Campaign`]: the draws, the
//! conditions, the scenarios, the allocators, their bounds and margin), the vehicle (every
//! parameter, and the attitude gains and controller settings derived from it), the run
//! settings ([`RunSettings`]: the simulator's step and motors, the hinge sensing, the
//! approach law, the observers' thresholds) and the code (the crate version). Every output
//! of [`super::run_campaign`] carries all of them — not a hash alone but the values, in a
//! canonical form — and their digest, so that [`super::merge`] can refuse shards that
//! differ in any of them and name the field (`settings.simulator.motor_time_constant`,
//! `vehicle.mass.arm_kg`, `gains.unfolded[2][5]`, `campaign.conditions.air.drag_horizontal`).
//! What does not change a result is not recorded: the number of threads, the report's
//! plots, the command-line options that do not apply to a campaign.
//!
//! **Digests.** [`digest`] is FNV-1a with 128 bits over the canonical JSON text of a value
//! ([`canonical_json`]: objects with sorted keys, no white space, numbers as serde writes
//! them, which reads back to the same `f64`). It is an integrity check, not a signature: it
//! detects accidental corruption (a changed byte always changes FNV-1a) and edits by someone
//! who does not recompute it, while a deliberate forger with this code can recompute it.
//! What a forger cannot fake is checked otherwise: every draw's parameters are recomputed
//! from `(seed, index)`, and `merge --verify K` flies `K` draws again and compares their
//! metrics bit for bit ([`super::fly_again`]).

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};
use serde_json::Value;

use super::Campaign;
use crate::comparison::{ComparisonVehicle, RunSettings};
use crate::configuration::Configuration;
use crate::vehicle_file::{to_table, vehicle_from_table, Vehicle, EXPERIMENTAL_NAME};

/// The crate version that flies (and merges) campaigns.
pub const CRATE_VERSION: &str = env!("CARGO_PKG_VERSION");

/// Everything besides the campaign table and the draw that a campaign's results depend on,
/// and the digest of all of it with the campaign table (see the module docs).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Fingerprint {
    /// [`digest`] of the canonical JSON of `{campaign, crate_version, vehicle, gains,
    /// derived, settings}` ([`Fingerprint::expected_digest`]).
    pub digest: String,
    /// The crate version that flew the campaign.
    pub crate_version: String,
    /// The vehicle as its file's table ([`crate::vehicle_file::to_table`]): its name and
    /// every parameter.
    pub vehicle: Value,
    /// The attitude gains `K` the controller flew, per configuration name (rows `τ_x, τ_y,
    /// τ_z`): the embedded vehicle's generated ones, or those synthesised for a file's.
    pub gains: BTreeMap<String, [[f64; 6]; 3]>,
    /// The controller settings and simulated bodies derived from the vehicle
    /// (`controller`, `plant`, `plant_with_payload`), as their debug text (exact: every
    /// float is written to read back to itself).
    pub derived: BTreeMap<String, String>,
    /// The run settings.
    pub settings: SettingsRecord,
}

/// The run settings ([`RunSettings`]) as a campaign records them, one key per setting (named
/// by its path in [`RunSettings`]); an infinite slew limit is `null`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SettingsRecord {
    /// [`crate::simulation::SimulatorSettings::step`], s.
    #[serde(rename = "simulator.step")]
    pub step: f64,
    /// [`crate::simulation::SimulatorSettings::motor_time_constant`], s.
    #[serde(rename = "simulator.motor_time_constant")]
    pub motor_time_constant: f64,
    /// [`crate::simulation::SimulatorSettings::reversal_delay`], s.
    #[serde(rename = "simulator.reversal_delay")]
    pub reversal_delay: f64,
    /// [`crate::simulation::SimulatorSettings::thrust_rate_limit`], N/s (`None`: infinite).
    #[serde(rename = "simulator.thrust_rate_limit")]
    pub thrust_rate_limit: Option<f64>,
    /// [`crate::simulation::SimulatorSettings::gravity`].
    #[serde(rename = "simulator.gravity")]
    pub gravity: bool,
    /// [`crate::simulation::SimulatorSettings::hinges_locked`] (set per flyer in a run).
    #[serde(rename = "simulator.hinges_locked")]
    pub hinges_locked: bool,
    /// [`crate::simulation::SimulatorSettings::composite_rigid_body`].
    #[serde(rename = "simulator.composite_rigid_body")]
    pub composite_rigid_body: bool,
    /// [`RunSettings::record_interval`], s.
    pub record_interval: f64,
    /// [`RunSettings::hinge_tolerance_deg`].
    pub hinge_tolerance_deg: f64,
    /// [`RunSettings::hinge_settle_s`].
    pub hinge_settle_s: f64,
    /// [`RunSettings::tracking_failure_m`].
    pub tracking_failure_m: f64,
    /// [`RunSettings::divergence_m`].
    pub divergence_m: f64,
    /// [`RunSettings::yaw_feedforward`].
    pub yaw_feedforward: bool,
    /// [`RunSettings::measured_hinges`] (false: `--no-hinge-sensing`).
    pub measured_hinges: bool,
    /// [`crate::arm_swing::ApproachSettings::landing_speed`], rad/s.
    #[serde(rename = "approach.landing_speed")]
    pub landing_speed: f64,
    /// [`crate::arm_swing::ApproachSettings::braking_share`].
    #[serde(rename = "approach.braking_share")]
    pub braking_share: f64,
    /// [`crate::arm_swing::ApproachSettings::collective_share`]
    /// (`--unfold-collective-share`).
    #[serde(rename = "approach.collective_share")]
    pub collective_share: f64,
    /// [`crate::allocation::AllocationSettings::idle_margin`], N.
    #[serde(rename = "allocation.idle_margin")]
    pub idle_margin: f64,
    /// [`crate::allocation::AllocationSettings::folding_margin`], N m (each run replaces it
    /// with the campaign's `folding_margin_nm`).
    #[serde(rename = "allocation.folding_margin")]
    pub folding_margin: f64,
    /// [`crate::allocation::AllocationSettings::relax_unreachable_margins`].
    #[serde(rename = "allocation.relax_unreachable_margins")]
    pub relax_unreachable_margins: bool,
}

impl SettingsRecord {
    /// The record of `settings`. Every field is named (no `..`), so a setting added to
    /// [`RunSettings`] or its parts does not compile until it is recorded here.
    pub fn of(settings: &RunSettings) -> Self {
        let RunSettings {
            simulator,
            record_interval,
            hinge_tolerance_deg,
            hinge_settle_s,
            tracking_failure_m,
            divergence_m,
            yaw_feedforward,
            measured_hinges,
            approach,
            allocation,
        } = *settings;
        let crate::simulation::SimulatorSettings {
            step,
            motor_time_constant,
            reversal_delay,
            thrust_rate_limit,
            gravity,
            hinges_locked,
            composite_rigid_body,
        } = simulator;
        let crate::arm_swing::ApproachSettings {
            landing_speed,
            braking_share,
            collective_share,
        } = approach;
        let crate::allocation::AllocationSettings {
            idle_margin,
            folding_margin,
            relax_unreachable_margins,
        } = allocation;
        SettingsRecord {
            step,
            motor_time_constant,
            reversal_delay,
            thrust_rate_limit: thrust_rate_limit.is_finite().then_some(thrust_rate_limit),
            gravity,
            hinges_locked,
            composite_rigid_body,
            record_interval,
            hinge_tolerance_deg,
            hinge_settle_s,
            tracking_failure_m,
            divergence_m,
            yaw_feedforward,
            measured_hinges,
            landing_speed,
            braking_share,
            collective_share,
            idle_margin,
            folding_margin,
            relax_unreachable_margins,
        }
    }

    /// The run settings it records.
    pub fn settings(&self) -> RunSettings {
        RunSettings {
            simulator: crate::simulation::SimulatorSettings {
                step: self.step,
                motor_time_constant: self.motor_time_constant,
                reversal_delay: self.reversal_delay,
                thrust_rate_limit: self.thrust_rate_limit.unwrap_or(f64::INFINITY),
                gravity: self.gravity,
                hinges_locked: self.hinges_locked,
                composite_rigid_body: self.composite_rigid_body,
            },
            record_interval: self.record_interval,
            hinge_tolerance_deg: self.hinge_tolerance_deg,
            hinge_settle_s: self.hinge_settle_s,
            tracking_failure_m: self.tracking_failure_m,
            divergence_m: self.divergence_m,
            yaw_feedforward: self.yaw_feedforward,
            measured_hinges: self.measured_hinges,
            approach: crate::arm_swing::ApproachSettings {
                landing_speed: self.landing_speed,
                braking_share: self.braking_share,
                collective_share: self.collective_share,
            },
            allocation: crate::allocation::AllocationSettings {
                idle_margin: self.idle_margin,
                folding_margin: self.folding_margin,
                relax_unreachable_margins: self.relax_unreachable_margins,
            },
        }
    }
}

/// The gains of a comparison vehicle by configuration name.
fn gains_of(vehicle: &ComparisonVehicle) -> BTreeMap<String, [[f64; 6]; 3]> {
    Configuration::ALL
        .iter()
        .map(|c| {
            let k = &vehicle.gains[c.index()].k;
            let rows = core::array::from_fn(|i| core::array::from_fn(|j| k[(i, j)]));
            (c.name().to_string(), rows)
        })
        .collect()
}

/// The controller settings and bodies derived from the vehicle, as debug text.
fn derived_of(vehicle: &ComparisonVehicle) -> BTreeMap<String, String> {
    BTreeMap::from([
        (
            "controller".to_string(),
            format!("{:?}", vehicle.controller),
        ),
        ("plant".to_string(), format!("{:?}", vehicle.plant)),
        (
            "plant_with_payload".to_string(),
            format!("{:?}", vehicle.plant_with_payload),
        ),
    ])
}

impl Fingerprint {
    /// The fingerprint of flying `campaign` with `vehicle` and `settings` in this build.
    pub fn new(
        campaign: &Campaign,
        vehicle: &ComparisonVehicle,
        settings: &RunSettings,
    ) -> Result<Self, String> {
        let table = to_table(&Vehicle::new(vehicle.name.clone(), vehicle.model.params));
        let mut f = Fingerprint {
            digest: String::new(),
            crate_version: CRATE_VERSION.to_string(),
            vehicle: serde_json::to_value(table).map_err(|e| format!("vehicle: {e}"))?,
            gains: gains_of(vehicle),
            derived: derived_of(vehicle),
            settings: SettingsRecord::of(settings),
        };
        f.digest = f.expected_digest(campaign)?;
        Ok(f)
    }

    /// Everything the digest covers, as one JSON value: the fingerprint without its digest,
    /// and the campaign.
    pub fn inputs(&self, campaign: &Campaign) -> Result<Value, String> {
        let mut v = serde_json::to_value(self).map_err(|e| e.to_string())?;
        let campaign = serde_json::to_value(campaign).map_err(|e| e.to_string())?;
        if let Value::Object(m) = &mut v {
            m.remove("digest");
            m.insert("campaign".into(), campaign);
        }
        Ok(v)
    }

    /// The digest of [`Fingerprint::inputs`].
    pub fn expected_digest(&self, campaign: &Campaign) -> Result<String, String> {
        Ok(digest(&self.inputs(campaign)?))
    }

    /// Checks that the stored digest is the digest of the stored inputs.
    pub fn check(&self, campaign: &Campaign) -> Result<(), String> {
        let want = self.expected_digest(campaign)?;
        if self.digest == want {
            Ok(())
        } else {
            Err(format!(
                "fingerprint.digest = {}: the recorded settings, vehicle and campaign give {want} (edited after the run?)",
                self.digest
            ))
        }
    }

    /// The run settings it records.
    pub fn run_settings(&self) -> RunSettings {
        self.settings.settings()
    }

    /// The comparison vehicle it records, rebuilt in this build: the embedded vehicle (with
    /// its generated gains) when the recorded one is it, else the vehicle of the recorded
    /// parameters with gains synthesised by LQR. Refused when the rebuilt gains or derived
    /// settings are not the recorded ones (another build), naming the first that differs.
    pub fn comparison_vehicle(&self) -> Result<ComparisonVehicle, String> {
        let table: toml::Table = serde_json::from_value(self.vehicle.clone())
            .map_err(|e| format!("fingerprint.vehicle: {e}"))?;
        let v = vehicle_from_table(&table).map_err(|e| format!("fingerprint.vehicle: {e}"))?;
        let embedded = v.name == EXPERIMENTAL_NAME && v == Vehicle::experimental();
        let rebuilt = if embedded && self.gains == gains_of(&ComparisonVehicle::experimental()) {
            ComparisonVehicle::experimental()
        } else {
            ComparisonVehicle::new(&v).map_err(|e| format!("fingerprint.vehicle: {e}"))?
        };
        let got = serde_json::json!({"gains": gains_of(&rebuilt), "derived": derived_of(&rebuilt)});
        let want = serde_json::json!({"gains": self.gains, "derived": self.derived});
        match first_difference(&want, &got, "") {
            None => Ok(rebuilt),
            Some(d) => Err(format!(
                "the recorded vehicle does not rebuild to what it flew in this build: {} = {} recorded, {} rebuilt",
                d.field, d.first, d.other
            )),
        }
    }
}

/// The canonical JSON text of a value: object keys sorted, no white space, numbers and
/// strings as serde_json writes them.
pub fn canonical_json(value: &Value) -> String {
    let mut out = String::new();
    write_canonical(value, &mut out);
    out
}

fn write_canonical(value: &Value, out: &mut String) {
    match value {
        Value::Object(m) => {
            let mut keys: Vec<&String> = m.keys().collect();
            keys.sort();
            out.push('{');
            for (i, k) in keys.into_iter().enumerate() {
                if i > 0 {
                    out.push(',');
                }
                out.push_str(&Value::String(k.clone()).to_string());
                out.push(':');
                if let Some(v) = m.get(k) {
                    write_canonical(v, out);
                }
            }
            out.push('}');
        }
        Value::Array(a) => {
            out.push('[');
            for (i, v) in a.iter().enumerate() {
                if i > 0 {
                    out.push(',');
                }
                write_canonical(v, out);
            }
            out.push(']');
        }
        other => out.push_str(&other.to_string()),
    }
}

/// FNV-1a, 128 bits (offset basis and prime of the FNV specification), of `bytes`.
pub fn fnv1a_128(bytes: &[u8]) -> u128 {
    const OFFSET: u128 = 0x6c62_272e_07bb_0142_62b8_2175_6295_c58d;
    const PRIME: u128 = 0x0000_0000_0100_0000_0000_0000_0000_013b;
    bytes
        .iter()
        .fold(OFFSET, |h, b| (h ^ u128::from(*b)).wrapping_mul(PRIME))
}

/// The digest of a value: `fnv1a128:` and the 32 hex digits of [`fnv1a_128`] of its
/// [`canonical_json`].
pub fn digest(value: &Value) -> String {
    format!(
        "fnv1a128:{:032x}",
        fnv1a_128(canonical_json(value).as_bytes())
    )
}

/// Where two JSON values first differ.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Difference {
    /// The dotted path of the field (`settings.simulator.motor_time_constant`,
    /// `gains.unfolded[0][3]`).
    pub field: String,
    /// Its value in the first (`absent` when it has none).
    pub first: String,
    /// Its value in the other.
    pub other: String,
}

/// The first leaf (in sorted key order) where `a` and `b` differ, with its dotted path under
/// `prefix`.
pub fn first_difference(a: &Value, b: &Value, prefix: &str) -> Option<Difference> {
    let join = |k: &str| {
        if prefix.is_empty() {
            k.to_string()
        } else {
            format!("{prefix}.{k}")
        }
    };
    match (a, b) {
        (Value::Object(x), Value::Object(y)) => {
            let mut keys: Vec<&String> = x.keys().chain(y.keys()).collect();
            keys.sort();
            keys.dedup();
            keys.into_iter().find_map(|k| match (x.get(k), y.get(k)) {
                (Some(p), Some(q)) => first_difference(p, q, &join(k)),
                (p, q) => Some(Difference {
                    field: join(k),
                    first: p.map_or("absent".into(), Value::to_string),
                    other: q.map_or("absent".into(), Value::to_string),
                }),
            })
        }
        (Value::Array(x), Value::Array(y)) if x.len() == y.len() => x
            .iter()
            .zip(y)
            .enumerate()
            .find_map(|(i, (p, q))| first_difference(p, q, &format!("{prefix}[{i}]"))),
        _ if a == b => None,
        _ => Some(Difference {
            field: prefix.to_string(),
            first: a.to_string(),
            other: b.to_string(),
        }),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fnv1a_128_matches_the_specification_s_test_vectors() {
        // The FNV-1a 128 values of "" (the offset basis), "a" and "foobar"
        // (draft-eastlake-fnv's test vectors).
        assert_eq!(fnv1a_128(b""), 0x6c62_272e_07bb_0142_62b8_2175_6295_c58d);
        assert_eq!(fnv1a_128(b"a"), 0xd228_cb69_6f1a_8caf_7891_2b70_4e4a_8964);
        assert_eq!(
            fnv1a_128(b"foobar"),
            0x343e_1662_793c_64bf_6f0d_3597_ba44_6f18
        );
    }

    #[test]
    fn the_canonical_text_sorts_keys_at_every_depth() {
        let v: Value = serde_json::from_str(r#"{"b": [1, {"z": 2, "a": 3}], "a": 0.1}"#).unwrap();
        assert_eq!(canonical_json(&v), r#"{"a":0.1,"b":[1,{"a":3,"z":2}]}"#);
        let w: Value = serde_json::from_str(r#"{"a": 0.1, "b": [1, {"a": 3, "z": 2}]}"#).unwrap();
        assert_eq!(digest(&v), digest(&w));
    }

    #[test]
    fn the_first_difference_names_the_leaf() {
        let a: Value = serde_json::from_str(r#"{"s": {"x": 1, "y": [1, 2]}, "t": 0}"#).unwrap();
        let b: Value = serde_json::from_str(r#"{"s": {"x": 1, "y": [1, 3]}, "t": 0}"#).unwrap();
        let d = first_difference(&a, &b, "").unwrap();
        assert_eq!(
            (d.field.as_str(), d.first.as_str(), d.other.as_str()),
            ("s.y[1]", "2", "3")
        );
        let c: Value = serde_json::from_str(r#"{"s": {"x": 1, "y": [1, 2]}}"#).unwrap();
        assert_eq!(first_difference(&a, &c, "").unwrap().field, "t");
        assert_eq!(first_difference(&a, &a, ""), None);
    }

    #[test]
    fn the_settings_record_reads_back_as_the_settings() {
        let mut s = RunSettings::default();
        s.simulator.motor_time_constant = 0.03;
        s.simulator.thrust_rate_limit = 50.0;
        s.measured_hinges = false;
        let r = SettingsRecord::of(&s);
        assert_eq!(r.settings(), s);
        let text = serde_json::to_string(&r).unwrap();
        assert!(
            text.contains("\"simulator.motor_time_constant\":0.03"),
            "{text}"
        );
        let back: SettingsRecord = serde_json::from_str(&text).unwrap();
        assert_eq!(back, r);
        // The default's infinite slew limit is recorded as null and read back infinite.
        let d = SettingsRecord::of(&RunSettings::default());
        assert_eq!(d.thrust_rate_limit, None);
        assert_eq!(d.settings(), RunSettings::default());
    }
}
