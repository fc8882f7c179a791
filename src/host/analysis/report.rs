//! The report of `hinged-quad analyze`: every configuration's matrices, the agility
//! comparison and the arm-angle conditions, as JSON for programs and as text for people.

use std::collections::BTreeMap;
use std::fmt::Write as _;

use nalgebra::{Dim, Matrix, RawStorage};
use serde::Serialize;

use super::agility::{hover_agility, HoverAgility, HoverAuthority};
use super::arm_angle::{arm_angle_analysis, ArmAngleAnalysis};
use super::feasible_set::{feasible_sets, FeasibleSets};
use crate::configuration::Configuration;
use crate::model::{ConfigurationModel, VehicleModel};

/// Rows of a matrix, for JSON.
pub fn rows<R: Dim, C: Dim, S: RawStorage<f64, R, C>>(m: &Matrix<f64, R, C, S>) -> Vec<Vec<f64>> {
    (0..m.nrows())
        .map(|i| (0..m.ncols()).map(|j| m[(i, j)]).collect())
        .collect()
}

/// Positions of one configuration's bodies (frame `B`, relative to `B`'s centre of mass, m).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct GeometryReport {
    /// `d_{H_iB}^B`.
    pub hinges_m: Vec<[f64; 3]>,
    /// `d_{A_iB}^B`.
    pub arm_coms_m: Vec<[f64; 3]>,
    /// `d_{P_iB}^B`.
    pub propellers_m: Vec<[f64; 3]>,
    /// `d_{CB}^B`.
    pub vehicle_com_m: [f64; 3],
    /// `m_Σ`, kg.
    pub total_mass_kg: f64,
}

/// One configuration's matrices.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ConfigurationReport {
    /// `M` (4×4).
    pub mixer: Vec<Vec<f64>>,
    /// `M⁻¹`, or null with four arms folded.
    pub mixer_inverse: Option<Vec<Vec<f64>>>,
    /// `M_τ⁺` (4×3).
    pub mixer_pseudoinverse: Option<Vec<Vec<f64>>>,
    /// `W = G M⁻¹` (command space), or null where `M` is singular.
    pub folding_bounds: Option<Vec<Vec<f64>>>,
    /// `G` (thrust space), N m per N.
    pub folding_bounds_thrust: Vec<Vec<f64>>,
    /// `J_Σ` used (kg m², at `C`, frame `B`).
    pub vehicle_inertia_kg_m2: Vec<Vec<f64>>,
    /// Positions of the bodies.
    pub geometry: GeometryReport,
}

/// Hover authority in the schema's shape.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct AuthorityReport {
    /// Largest `|τ_x|` at hover, N m.
    pub tau_x: f64,
    /// Largest `|τ_y|` at hover, N m.
    pub tau_y: f64,
    /// Largest `|τ_z|` at hover, N m.
    pub tau_z: f64,
    /// Largest `f_Σ` at zero torque, N.
    pub f_sigma_max: f64,
    /// Smallest `f_Σ` at zero torque, N.
    pub f_sigma_min: f64,
}

impl From<&HoverAuthority> for AuthorityReport {
    fn from(a: &HoverAuthority) -> Self {
        AuthorityReport {
            tau_x: a.tau_x,
            tau_y: a.tau_y,
            tau_z: a.tau_z,
            f_sigma_max: a.f_sigma_max,
            f_sigma_min: a.f_sigma_min,
        }
    }
}

/// Conventional vs hinged.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Comparison<X> {
    /// A conventional quadcopter (thrusts in `[0, f_max]`).
    pub conventional: X,
    /// The hinged vehicle (the same plus the folding bounds).
    pub hinged: X,
}

/// The agility section (`sec:vehicleAgility`), unfolded configuration.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct AgilityReport {
    /// Hover authority.
    pub hover: Comparison<AuthorityReport>,
    /// `1 − τ_z,hinged / τ_z,conventional` (paper: 0.36).
    pub yaw_reduction: f64,
    /// Shortest rest-to-rest 180° yaw, s (paper: 0.96 and 1.2).
    pub yaw_180_time_s: Comparison<f64>,
    /// The sets of `fig:feasInputs`.
    pub feasible_sets: Option<FeasibleSets>,
    /// Hover agility of the other invertible configurations, by name.
    pub other_configurations: BTreeMap<String, Comparison<AuthorityReport>>,
}

/// The arm-angle section in the schema's shape plus details.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ArmAngleReport {
    /// The vehicle's `θ`, deg.
    pub vehicle_deg: f64,
    /// `eq:armAngleComp`, deg.
    pub design_deg: Option<f64>,
    /// `eq:armAngleIneq` holds (two arms folded, no payload).
    pub hover_two_arms_feasible: bool,
    /// Everything computed.
    pub details: ArmAngleAnalysis,
}

/// The whole analysis.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct AnalysisReport {
    /// The vehicle's name.
    pub vehicle: String,
    /// `m_Σ` without payload, kg.
    pub mass_kg: f64,
    /// Per configuration.
    pub configurations: BTreeMap<String, ConfigurationReport>,
    /// Agility.
    pub agility: Option<AgilityReport>,
    /// Arm angle.
    pub arm_angle: Option<ArmAngleReport>,
    /// Where the measured inertias disagree with the vehicle's parts
    /// ([`crate::inertia_consistency`], default tolerances); empty when they agree.
    pub inertia_findings: Vec<InertiaFindingReport>,
}

/// One [`crate::InertiaFinding`], for the report.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct InertiaFindingReport {
    /// The configuration.
    pub configuration: String,
    /// The vehicle-file field.
    pub field: String,
    /// Row and column of the entry (0-based).
    pub entry: [u8; 2],
    /// The file's value, kg m².
    pub measured: f64,
    /// The parts' value, kg m².
    pub derived: f64,
    /// `moment`, `product_magnitude`, `product_sign` or `body_not_physical`.
    pub kind: &'static str,
    /// The finding in words.
    pub message: String,
}

impl From<&crate::InertiaFinding<f64>> for InertiaFindingReport {
    fn from(f: &crate::InertiaFinding<f64>) -> Self {
        InertiaFindingReport {
            configuration: f.configuration.name().to_string(),
            field: f.field.to_string(),
            entry: [f.row, f.col],
            measured: f.measured,
            derived: f.derived,
            kind: f.kind.name(),
            message: f.to_string(),
        }
    }
}

fn v3(v: &nalgebra::Vector3<f64>) -> [f64; 3] {
    [v.x, v.y, v.z]
}

fn configuration_report(c: &ConfigurationModel<f64>) -> ConfigurationReport {
    let g = &c.geometry;
    ConfigurationReport {
        mixer: rows(&c.mixer.matrix),
        mixer_inverse: c.mixer_inverse.as_ref().map(rows),
        mixer_pseudoinverse: Some(rows(&c.torque_pseudoinverse)),
        folding_bounds: c.command_space_folding_bounds().as_ref().map(rows),
        folding_bounds_thrust: rows(&c.folding_bounds.thrust_space),
        vehicle_inertia_kg_m2: rows(&c.vehicle_inertia),
        geometry: GeometryReport {
            hinges_m: g.hinge_from_body_com.iter().map(v3).collect(),
            arm_coms_m: g.arm_com_from_body_com.iter().map(v3).collect(),
            propellers_m: g.propeller_from_body_com.iter().map(v3).collect(),
            vehicle_com_m: v3(&g.vehicle_com_from_body_com),
            total_mass_kg: g.total_mass,
        },
    }
}

fn comparison(a: &HoverAgility) -> Comparison<AuthorityReport> {
    Comparison {
        conventional: (&a.conventional).into(),
        hinged: (&a.hinged).into(),
    }
}

/// Analyses a vehicle.
pub fn analyze(name: &str, model: &VehicleModel<f64>) -> AnalysisReport {
    let p = &model.params;
    let configurations = model
        .configurations()
        .map(|c| (c.configuration.name().to_string(), configuration_report(c)))
        .collect();
    let f_max = p.propeller.thrust_max;
    let agility = model
        .configuration(Configuration::Unfolded)
        .and_then(|unfolded| {
            let a = hover_agility(unfolded, f_max, p.gravity)?;
            let other_configurations = model
                .configurations()
                .filter(|c| c.configuration != Configuration::Unfolded)
                .filter_map(|c| {
                    let bounds = crate::thrust_bounds::ThrustBounds::for_configuration(
                        c.configuration,
                        &p.propeller,
                        0.0,
                    );
                    let conventional =
                        super::agility::hover_authority(c, &bounds, false, p.gravity)?;
                    let hinged = super::agility::hover_authority(c, &bounds, true, p.gravity)?;
                    Some((
                        c.configuration.name().to_string(),
                        Comparison {
                            conventional: (&conventional).into(),
                            hinged: (&hinged).into(),
                        },
                    ))
                })
                .collect();
            Some(AgilityReport {
                hover: comparison(&a),
                yaw_reduction: a.yaw_reduction,
                yaw_180_time_s: Comparison {
                    conventional: a.yaw_180_time_conventional_s,
                    hinged: a.yaw_180_time_hinged_s,
                },
                feasible_sets: feasible_sets(unfolded, p.propeller.thrust_min, f_max, p.gravity),
                other_configurations,
            })
        });
    let arm_angle = arm_angle_analysis(model).map(|details| ArmAngleReport {
        vehicle_deg: details.vehicle_deg,
        design_deg: details.design_deg,
        hover_two_arms_feasible: details.two_arms.feasible,
        details,
    });
    AnalysisReport {
        vehicle: name.to_string(),
        mass_kg: p.total_mass(false),
        configurations,
        agility,
        arm_angle,
        inertia_findings: model.inertia_findings().iter().map(Into::into).collect(),
    }
}

fn write_matrix(out: &mut String, label: &str, m: &[Vec<f64>]) {
    let _ = writeln!(out, "  {label}");
    for row in m {
        let cells: Vec<String> = row.iter().map(|x| format!("{x:>10.4}")).collect();
        let _ = writeln!(out, "    [{} ]", cells.join(""));
    }
}

fn opt_deg(x: Option<f64>) -> String {
    x.map_or("none".to_string(), |v| format!("{v:.2} deg"))
}

impl AnalysisReport {
    /// The report for people: labelled matrices and an agility table.
    pub fn to_text(&self) -> String {
        let mut s = String::new();
        let _ = writeln!(
            s,
            "Vehicle: {}  (m_Σ = {:.3} kg)",
            self.vehicle, self.mass_kg
        );
        for cfg in Configuration::ALL {
            let Some(c) = self.configurations.get(cfg.name()) else {
                continue;
            };
            let _ = writeln!(s, "\n== {} ==", cfg.name());
            write_matrix(
                &mut s,
                "M (rows f_Σ [N], τ_x, τ_y, τ_z [N m]; columns propellers 1..4):",
                &c.mixer,
            );
            match &c.mixer_inverse {
                Some(m) => write_matrix(&mut s, "M⁻¹:", m),
                None => {
                    let _ = writeln!(s, "  M is singular (no thrust along z_B).");
                }
            }
            if let Some(m) = &c.mixer_pseudoinverse {
                write_matrix(&mut s, "M_τ⁺ (minimum-norm thrusts per torque):", m);
            }
            match &c.folding_bounds {
                Some(w) => write_matrix(
                    &mut s,
                    "W = G M⁻¹ (W [f_Σ; τ] ⪰ 0 keeps every arm; column 1 in m):",
                    w,
                ),
                None => {
                    let _ = writeln!(s, "  W does not exist (M singular); use G.");
                }
            }
            write_matrix(
                &mut s,
                "G (G u ⪰ 0 keeps every arm; rows in N m per N):",
                &c.folding_bounds_thrust,
            );
        }
        if let Some(a) = &self.agility {
            let _ = writeln!(
                s,
                "\n== Hover agility, unfolded (each axis alone, from hover) =="
            );
            let _ = writeln!(s, "  {:<22}{:>14}{:>14}", "", "conventional", "hinged");
            let (c, h) = (&a.hover.conventional, &a.hover.hinged);
            for (label, x, y) in [
                ("max |τ_x| [N m]", c.tau_x, h.tau_x),
                ("max |τ_y| [N m]", c.tau_y, h.tau_y),
                ("max |τ_z| [N m]", c.tau_z, h.tau_z),
                ("max f_Σ [N]", c.f_sigma_max, h.f_sigma_max),
                ("min f_Σ [N]", c.f_sigma_min, h.f_sigma_min),
                (
                    "180° yaw, rest to rest [s]",
                    a.yaw_180_time_s.conventional,
                    a.yaw_180_time_s.hinged,
                ),
            ] {
                let _ = writeln!(s, "  {label:<22}{x:>14.4}{y:>14.4}");
            }
            let _ = writeln!(
                s,
                "  yaw torque reduction: {:.1} % (paper: 36 %)",
                100.0 * a.yaw_reduction
            );
            for (name, cmp) in &a.other_configurations {
                let _ = writeln!(
                    s,
                    "  {name}: max |τ| = ({:.3}, {:.3}, {:.3}) N m, f_Σ ∈ [{:.2}, {:.2}] N with folding bounds",
                    cmp.hinged.tau_x, cmp.hinged.tau_y, cmp.hinged.tau_z, cmp.hinged.f_sigma_min, cmp.hinged.f_sigma_max
                );
            }
        }
        let _ = writeln!(s, "\n== Measured inertias against the parts ==");
        if self.inertia_findings.is_empty() {
            let _ = writeln!(
                s,
                "  every configuration agrees (moments within 5 %, products within 5 % of the \
                 largest moment)"
            );
        }
        for f in &self.inertia_findings {
            let _ = writeln!(s, "  FINDING {}: {}", f.configuration, f.message);
        }
        if let Some(a) = &self.arm_angle {
            let d = &a.details;
            let _ = writeln!(s, "\n== Arm angle (eq:armAngleComp, eq:armAngleIneq) ==");
            let _ = writeln!(
                s,
                "  vehicle θ = {:.2} deg, design θ = {} (l = {:.4} m)",
                a.vehicle_deg,
                opt_deg(a.design_deg),
                d.adjacent_propeller_distance_m
            );
            for (label, h) in [
                ("two arms folded", Some(&d.two_arms)),
                ("with payload", d.two_arms_payload.as_ref()),
            ] {
                let Some(h) = h else { continue };
                let _ = writeln!(
                    s,
                    "  {label} (m = {:.3} kg): θ_min = {}, margin {}; f_max − m g/2 = {:.3} N → {}; exact hover thrusts {} → {}",
                    h.mass_kg,
                    opt_deg(h.min_arm_angle_deg),
                    opt_deg(h.arm_angle_margin_deg),
                    h.thrust_margin_n,
                    if h.feasible { "PASS" } else { "FAIL" },
                    h.exact_hover_thrusts_n.map_or("none".into(), |u| format!("({:.3}, {:.3}, {:.3}, {:.3}) N", u[0], u[1], u[2], u[3])),
                    if h.exact_hover_feasible { "feasible" } else { "infeasible" },
                );
            }
        }
        s
    }
}
