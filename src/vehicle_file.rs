//! The human-editable vehicle file (TOML) and its loader.
//!
//! The file holds exactly the content of [`VehicleParams`] plus a name. Every field is
//! required (the `[payload]` table is optional as a whole); unknown fields are errors, so a typo
//! never silently falls back to a default. Field paths in errors are those of the file, e.g.
//! `mass.arm_kg`. `vehicles/experimental.toml` is the paper's vehicle in this format.

use std::path::Path;

use nalgebra::{Matrix3, Vector3};
use serde::{Deserialize, Serialize};

use crate::model::{ModelError, VehicleModel};
use crate::vehicle::{
    AttitudeCosts, ConfigurationInertias, PayloadParams, PropellerParams, TransitionTimes,
    VehicleParams,
};

/// A vehicle read from a file: its name and its parameters.
#[derive(Clone, Debug, PartialEq)]
pub struct Vehicle {
    /// Free-form name of the vehicle.
    pub name: String,
    /// The parameters.
    pub params: VehicleParams<f64>,
}

impl Vehicle {
    /// The paper's experimental vehicle (the embedded default).
    pub fn experimental() -> Self {
        Vehicle {
            name: EXPERIMENTAL_NAME.to_string(),
            params: VehicleParams::experimental(),
        }
    }

    /// Derives the model of every configuration.
    pub fn model(&self) -> Result<VehicleModel<f64>, ModelError> {
        VehicleModel::new(self.params)
    }
}

/// Name of the embedded experimental vehicle.
pub const EXPERIMENTAL_NAME: &str = "Bucki-Tang-Mueller experimental vehicle";

/// Why a vehicle file could not be used.
#[derive(Debug)]
pub enum VehicleFileError {
    /// The file could not be read.
    Io {
        /// The path.
        path: String,
        /// The underlying error.
        source: std::io::Error,
    },
    /// The file is not valid TOML or does not have the expected fields (missing, unknown or
    /// mistyped fields are reported with their name and position).
    Format(String),
    /// The values are not a physical vehicle, or a mixer that must be invertible is singular.
    Invalid(ModelError),
}

impl std::fmt::Display for VehicleFileError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            VehicleFileError::Io { path, source } => write!(f, "cannot read {path}: {source}"),
            VehicleFileError::Format(m) => write!(f, "malformed vehicle file: {m}"),
            VehicleFileError::Invalid(e) => write!(f, "invalid vehicle: {e}"),
        }
    }
}

impl std::error::Error for VehicleFileError {}

type V3 = [f64; 3];
type M3 = [[f64; 3]; 3];

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct FileRoot {
    name: String,
    gravity_m_s2: f64,
    mass: FileMass,
    arm: FileArm,
    body: FileBody,
    propeller: FilePropeller,
    inertia: FileInertia,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    payload: Option<FilePayload>,
    attitude_costs: FileCosts,
    transition_times: FileTransitions,
}

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct FileTransitions {
    fold_two_arms_s: f64,
    unfold_two_arms_s: f64,
    fold_four_arms_s: f64,
    unfold_four_arms_s: f64,
}

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct FileMass {
    arm_kg: f64,
    body_kg: f64,
}

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct FileArm {
    inertia_kg_m2: M3,
    propeller_from_arm_com_m: V3,
    hinge_from_arm_com_m: V3,
}

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct FileBody {
    com_from_hinge_1_m: V3,
    arm_angle_rad: f64,
}

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct FilePropeller {
    kappa_forward_m: f64,
    kappa_reverse_m: f64,
    thrust_min_n: f64,
    thrust_max_n: f64,
    thrust_design_reverse_n: f64,
}

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct FileInertia {
    unfolded_kg_m2: M3,
    two_arms_folded_24_kg_m2: M3,
    two_arms_folded_13_kg_m2: M3,
    four_arms_folded_kg_m2: M3,
}

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct FilePayload {
    mass_kg: f64,
    com_from_body_com_m: V3,
    vehicle_inertia_kg_m2: M3,
}

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct FileCosts {
    roll_pitch_rad2: f64,
    yaw_rad2: f64,
    roll_pitch_rate_s2_rad2: f64,
    yaw_rate_s2_rad2: f64,
    thrust_forward_n2: f64,
    thrust_reverse_n2: f64,
}

fn m3(a: &M3) -> Matrix3<f64> {
    Matrix3::from_fn(|i, j| a[i][j])
}
fn v3(a: &V3) -> Vector3<f64> {
    Vector3::new(a[0], a[1], a[2])
}
fn a3(m: &Matrix3<f64>) -> M3 {
    [0, 1, 2].map(|i| [0, 1, 2].map(|j| m[(i, j)]))
}
fn b3(v: &Vector3<f64>) -> V3 {
    [v.x, v.y, v.z]
}

impl From<&FileRoot> for VehicleParams<f64> {
    fn from(f: &FileRoot) -> Self {
        VehicleParams {
            gravity: f.gravity_m_s2,
            arm_mass: f.mass.arm_kg,
            body_mass: f.mass.body_kg,
            arm_inertia: m3(&f.arm.inertia_kg_m2),
            propeller_from_arm_com: v3(&f.arm.propeller_from_arm_com_m),
            hinge_from_arm_com: v3(&f.arm.hinge_from_arm_com_m),
            body_com_from_hinge_1: v3(&f.body.com_from_hinge_1_m),
            arm_angle: f.body.arm_angle_rad,
            propeller: PropellerParams {
                kappa_forward: f.propeller.kappa_forward_m,
                kappa_reverse: f.propeller.kappa_reverse_m,
                thrust_min: f.propeller.thrust_min_n,
                thrust_max: f.propeller.thrust_max_n,
                thrust_design_reverse: f.propeller.thrust_design_reverse_n,
            },
            inertia: ConfigurationInertias {
                unfolded: m3(&f.inertia.unfolded_kg_m2),
                two_arms_folded_24: m3(&f.inertia.two_arms_folded_24_kg_m2),
                two_arms_folded_13: m3(&f.inertia.two_arms_folded_13_kg_m2),
                four_arms_folded: m3(&f.inertia.four_arms_folded_kg_m2),
            },
            payload: f.payload.as_ref().map(|p| PayloadParams {
                mass: p.mass_kg,
                com_from_body_com: v3(&p.com_from_body_com_m),
                vehicle_inertia: m3(&p.vehicle_inertia_kg_m2),
            }),
            attitude_costs: AttitudeCosts {
                roll_pitch: f.attitude_costs.roll_pitch_rad2,
                yaw: f.attitude_costs.yaw_rad2,
                roll_pitch_rate: f.attitude_costs.roll_pitch_rate_s2_rad2,
                yaw_rate: f.attitude_costs.yaw_rate_s2_rad2,
                thrust_forward: f.attitude_costs.thrust_forward_n2,
                thrust_reverse: f.attitude_costs.thrust_reverse_n2,
            },
            transition_times: TransitionTimes {
                fold_two_arms: f.transition_times.fold_two_arms_s,
                unfold_two_arms: f.transition_times.unfold_two_arms_s,
                fold_four_arms: f.transition_times.fold_four_arms_s,
                unfold_four_arms: f.transition_times.unfold_four_arms_s,
            },
        }
    }
}

impl From<&Vehicle> for FileRoot {
    fn from(v: &Vehicle) -> Self {
        let p = &v.params;
        FileRoot {
            name: v.name.clone(),
            gravity_m_s2: p.gravity,
            mass: FileMass {
                arm_kg: p.arm_mass,
                body_kg: p.body_mass,
            },
            arm: FileArm {
                inertia_kg_m2: a3(&p.arm_inertia),
                propeller_from_arm_com_m: b3(&p.propeller_from_arm_com),
                hinge_from_arm_com_m: b3(&p.hinge_from_arm_com),
            },
            body: FileBody {
                com_from_hinge_1_m: b3(&p.body_com_from_hinge_1),
                arm_angle_rad: p.arm_angle,
            },
            propeller: FilePropeller {
                kappa_forward_m: p.propeller.kappa_forward,
                kappa_reverse_m: p.propeller.kappa_reverse,
                thrust_min_n: p.propeller.thrust_min,
                thrust_max_n: p.propeller.thrust_max,
                thrust_design_reverse_n: p.propeller.thrust_design_reverse,
            },
            inertia: FileInertia {
                unfolded_kg_m2: a3(&p.inertia.unfolded),
                two_arms_folded_24_kg_m2: a3(&p.inertia.two_arms_folded_24),
                two_arms_folded_13_kg_m2: a3(&p.inertia.two_arms_folded_13),
                four_arms_folded_kg_m2: a3(&p.inertia.four_arms_folded),
            },
            payload: p.payload.as_ref().map(|pl| FilePayload {
                mass_kg: pl.mass,
                com_from_body_com_m: b3(&pl.com_from_body_com),
                vehicle_inertia_kg_m2: a3(&pl.vehicle_inertia),
            }),
            attitude_costs: FileCosts {
                roll_pitch_rad2: p.attitude_costs.roll_pitch,
                yaw_rad2: p.attitude_costs.yaw,
                roll_pitch_rate_s2_rad2: p.attitude_costs.roll_pitch_rate,
                yaw_rate_s2_rad2: p.attitude_costs.yaw_rate,
                thrust_forward_n2: p.attitude_costs.thrust_forward,
                thrust_reverse_n2: p.attitude_costs.thrust_reverse,
            },
            transition_times: FileTransitions {
                fold_two_arms_s: p.transition_times.fold_two_arms,
                unfold_two_arms_s: p.transition_times.unfold_two_arms,
                fold_four_arms_s: p.transition_times.fold_four_arms,
                unfold_four_arms_s: p.transition_times.unfold_four_arms,
            },
        }
    }
}

/// Parses and validates a vehicle file's text; the model is built once to check the mixers.
pub fn parse_vehicle(text: &str) -> Result<Vehicle, VehicleFileError> {
    let root: FileRoot =
        toml::from_str(text).map_err(|e| VehicleFileError::Format(e.to_string()))?;
    let vehicle = Vehicle {
        name: root.name.clone(),
        params: VehicleParams::from(&root),
    };
    vehicle.model().map_err(VehicleFileError::Invalid)?;
    Ok(vehicle)
}

/// Reads, parses and validates a vehicle file.
pub fn load_vehicle(path: &Path) -> Result<Vehicle, VehicleFileError> {
    let text = std::fs::read_to_string(path).map_err(|source| VehicleFileError::Io {
        path: path.display().to_string(),
        source,
    })?;
    parse_vehicle(&text)
}

/// Writes a vehicle in the file format (without comments).
pub fn to_toml(vehicle: &Vehicle) -> String {
    toml::to_string(&FileRoot::from(vehicle)).unwrap_or_default()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_written_vehicle_reads_back_identically() {
        let v = Vehicle::experimental();
        let back = parse_vehicle(&to_toml(&v)).expect("round trip");
        assert_eq!(back, v);
    }

    #[test]
    fn the_shipped_experimental_file_equals_the_embedded_vehicle() {
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/vehicles/experimental.toml");
        let v = load_vehicle(Path::new(path)).expect("shipped file is valid");
        let built_in = Vehicle::experimental();
        assert_eq!(v.name, built_in.name);
        // Costs are written as decimals of 1/(15°)² and 1/(30°)²: equal to the last bit is not
        // promised, 1e-12 relative is.
        let (a, b) = (v.params.attitude_costs, built_in.params.attitude_costs);
        assert!((a.roll_pitch - b.roll_pitch).abs() < 1e-12 * b.roll_pitch);
        assert!((a.yaw - b.yaw).abs() < 1e-12 * b.yaw);
        let mut same = v.params;
        same.attitude_costs = b;
        assert_eq!(same, built_in.params);
    }
}
