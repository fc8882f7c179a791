//! Properties of the folding bounds, checked against an independent formulation.

use hinged_quad::testing::{command, configuration, perturbed_vehicle, reference_model, thrusts};
use hinged_quad::{
    Configuration, ConfigurationModel, FoldingBoundSettings, ForceModel, VehicleModel,
    VehicleParams,
};
use nalgebra::{Matrix3, Vector3, Vector4};
use proptest::prelude::*;

/// The hinge torque `y_A · τ_r` of every arm, from the arm's moment balance about its *hinge*
/// written in frame `B` (the library balances moments about the arm's centre of mass in frame
/// `A`). Geometry is rebuilt here from the parameters, and the body torque from a direct sum
/// over the propellers rather than from the mixer.
///
/// About `H`, the reaction force has no moment, so for the locked arm with `ω ≈ 0`:
/// `τ_r = (P − H) × z f + κ z f + (A − H) × m_A g − J_A ω̇ − (A − H) × m_A a_A`,
/// with `a_A = g + a_C + ω̇ × (A − C)`; gravity cancels.
fn hinge_torques_about_hinge(
    p: &VehicleParams<f64>,
    cfg: Configuration,
    u: &Vector4<f64>,
    force_model: ForceModel,
) -> Vector4<f64> {
    let fold = cfg.fold_pattern();
    let mut hinge = [Vector3::zeros(); 4];
    let mut arm = [Vector3::zeros(); 4];
    let mut prop = [Vector3::zeros(); 4];
    let mut x_axis = [Vector3::zeros(); 4];
    let mut y_axis = [Vector3::zeros(); 4];
    let mut z_axis = [Vector3::zeros(); 4];
    let signs = [(1.0, 1.0), (-1.0, 1.0), (-1.0, -1.0), (1.0, -1.0)];
    let th = p.arm_angle;
    let psi = [
        (-45f64).to_radians() + th,
        (-135f64).to_radians() - th,
        (-225f64).to_radians() + th,
        (-315f64).to_radians() - th,
    ];
    for i in 0..4 {
        let d = p.body_com_from_hinge_1;
        hinge[i] = -Vector3::new(d.x * signs[i].0, d.y * signs[i].1, d.z);
        let out = Vector3::new(psi[i].cos(), psi[i].sin(), 0.0);
        let side = Vector3::new(-psi[i].sin(), psi[i].cos(), 0.0);
        let up = Vector3::z();
        // Folding rotates the arm about its hinge axis y so that x -> −z_H and z -> x_H.
        let (x, z) = if fold.is_folded(i) {
            (-up, out)
        } else {
            (out, up)
        };
        x_axis[i] = x;
        y_axis[i] = side;
        z_axis[i] = z;
        let in_b = |v: &Vector3<f64>| x * v.x + side * v.y + z * v.z;
        arm[i] = hinge[i] - in_b(&p.hinge_from_arm_com);
        prop[i] = arm[i] + in_b(&p.propeller_from_arm_com);
    }
    let (payload_mass, payload_pos) = match (cfg.holds_payload(), &p.payload) {
        (true, Some(pl)) => (pl.mass, pl.com_from_body_com),
        _ => (0.0, Vector3::zeros()),
    };
    let mass = p.body_mass + 4.0 * p.arm_mass + payload_mass;
    let com = (arm.iter().map(|a| a * p.arm_mass).sum::<Vector3<f64>>()
        + payload_pos * payload_mass)
        / mass;
    let kappa = |i: usize| {
        let k = if fold.is_folded(i) {
            p.propeller.kappa_reverse
        } else {
            p.propeller.kappa_forward
        };
        if i.is_multiple_of(2) {
            -k
        } else {
            k
        }
    };
    let mut torque = Vector3::zeros();
    let mut force = Vector3::zeros();
    for i in 0..4 {
        torque += (prop[i] - com).cross(&z_axis[i]) * u[i] + z_axis[i] * (kappa(i) * u[i]);
        force += z_axis[i] * u[i];
    }
    let j = p.vehicle_inertia(cfg).unwrap();
    let wdot = j.try_inverse().unwrap() * torque;
    let a_c = match force_model {
        ForceModel::ThrustAlongBodyZ => Vector3::new(0.0, 0.0, force.z) / mass,
        ForceModel::FullThrustVector => force / mass,
    };
    let mut out = Vector4::zeros();
    for i in 0..4 {
        let r_ba = Matrix3::from_columns(&[x_axis[i], y_axis[i], z_axis[i]]);
        let j_arm_b = r_ba * p.arm_inertia * r_ba.transpose();
        let a_arm = a_c + wdot.cross(&(arm[i] - com));
        let tau_r = (prop[i] - hinge[i]).cross(&z_axis[i]) * u[i] + z_axis[i] * (kappa(i) * u[i])
            - j_arm_b * wdot
            - (arm[i] - hinge[i]).cross(&(a_arm * p.arm_mass));
        out[i] = y_axis[i].dot(&tau_r);
    }
    out
}

fn model_of(p: VehicleParams<f64>, force_model: ForceModel) -> Option<VehicleModel<f64>> {
    VehicleModel::with_settings(
        p,
        FoldingBoundSettings {
            force_model,
            ..Default::default()
        },
    )
    .ok()
}

fn check_against_independent(
    p: &VehicleParams<f64>,
    cfg: &ConfigurationModel<f64>,
    u: &Vector4<f64>,
    force_model: ForceModel,
) -> Result<(), TestCaseError> {
    let direct = hinge_torques_about_hinge(p, cfg.configuration, u, force_model);
    let from_matrix = cfg.folding_bounds.hinge_torque * u;
    let g_u = cfg.folding_bounds.margins(u);
    for i in 0..4 {
        prop_assert!(
            (direct[i] - from_matrix[i]).abs() <= 1e-12 * (1.0 + direct[i].abs()),
            "{} arm {}: direct {} vs H u {}",
            cfg.configuration,
            i + 1,
            direct[i],
            from_matrix[i]
        );
        let sign = if cfg.configuration.fold_pattern().is_folded(i) {
            1.0
        } else {
            -1.0
        };
        prop_assert!((g_u[i] - sign * direct[i]).abs() <= 1e-12 * (1.0 + direct[i].abs()));
    }
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(512))]

    /// G u is the hinge torque of the arm's own force and moment balance, for the reference
    /// vehicle in every configuration and both force models.
    #[test]
    fn g_u_equals_the_hinge_torque_of_an_independent_newton_euler_balance(
        cfg in configuration(), u in thrusts(), full in any::<bool>()
    ) {
        let fm = if full { ForceModel::FullThrustVector } else { ForceModel::ThrustAlongBodyZ };
        let model = model_of(VehicleParams::experimental(), fm).unwrap();
        let c = model.configuration(cfg).unwrap();
        check_against_independent(&model.params, c, &u, fm)?;
    }

    /// The same on randomly perturbed vehicles (no symmetry to hide a sign error behind).
    #[test]
    fn g_u_matches_the_independent_balance_on_perturbed_vehicles(
        p in perturbed_vehicle(), cfg in configuration(), u in thrusts()
    ) {
        let Some(model) = model_of(p, ForceModel::ThrustAlongBodyZ) else {
            return Ok(()); // a perturbation may make a mixer singular; that is tested elsewhere
        };
        let c = model.configuration(cfg).unwrap();
        check_against_independent(&model.params, c, &u, ForceModel::ThrustAlongBodyZ)?;
    }

    /// eq:aggregateThrustBound implies the four per-arm rows of eq:thrustLimitPerArm
    /// (unfolded), and the converse holds whenever τ_x τ_y τ_z ≥ 0.
    #[test]
    fn aggregate_bound_implies_the_four_rows_and_is_exact_when_the_torque_signs_allow(
        v in command()
    ) {
        let c = reference_model().configuration(Configuration::Unfolded).unwrap();
        let w = c.command_space_folding_bounds().unwrap();
        let rows = w * v;
        let four_hold = rows.iter().all(|r| *r >= 0.0);
        let (cf, cx, cy, cz) = (w[(0, 0)], w[(0, 1)].abs(), w[(0, 2)].abs(), w[(0, 3)].abs());
        let aggregate = cf * v[0] - (cx * v[1]).abs() - (cy * v[2]).abs() - (cz * v[3]).abs();
        // The aggregate is the smallest of the rows whenever the row with the needed sign
        // pattern exists; otherwise it is smaller still (conservative).
        prop_assert!(aggregate <= rows.min() + 1e-12);
        if aggregate >= 0.0 {
            prop_assert!(four_hold, "aggregate {aggregate} ≥ 0 but rows {rows}");
        }
        if v[1] * v[2] * v[3] >= 0.0 {
            prop_assert!((aggregate - rows.min()).abs() < 1e-12);
            prop_assert_eq!(four_hold, aggregate >= 0.0);
        }
    }
}

#[test]
fn aggregate_bound_is_strictly_conservative_when_tau_x_tau_y_tau_z_is_negative() {
    // The four rows' sign patterns (s_x, s_y, s_z) satisfy s_z = −s_x s_y, so with
    // τ_x, τ_y > 0 and τ_z < 0 no row sees all three torques against it: the rows hold while
    // the aggregate fails. (The paper's aggregation is sufficient, not necessary.)
    let c = reference_model()
        .configuration(Configuration::Unfolded)
        .unwrap();
    let w = c.command_space_folding_bounds().unwrap();
    let v = Vector4::new(6.0, 0.5, 0.5, -0.05);
    let rows = w * v;
    let (cf, cx, cy, cz) = (w[(0, 0)], w[(0, 1)].abs(), w[(0, 2)].abs(), w[(0, 3)].abs());
    let aggregate = cf * v[0] - cx * v[1] - cy * v[2] - cz * v[3].abs();
    assert!(rows.iter().all(|r| *r >= 0.0), "{rows}");
    assert!(aggregate < 0.0, "{aggregate}");
}

#[test]
fn unfolded_rows_have_the_equal_magnitudes_the_aggregation_needs() {
    // sec:thrustLimits: "Because of the equal magnitudes of the constants" (diagonal J_Σ,u).
    let c = reference_model()
        .configuration(Configuration::Unfolded)
        .unwrap();
    let w = c.command_space_folding_bounds().unwrap();
    for i in 1..4 {
        for j in 0..4 {
            assert!(
                (w[(i, j)].abs() - w[(0, j)].abs()).abs() < 1e-12,
                "W[{i}][{j}]"
            );
        }
    }
}
