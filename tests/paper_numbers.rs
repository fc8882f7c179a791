//! Every number of the paper that the model reproduces, from the shipped vehicle file.

use std::path::Path;

use hinged_quad::analysis::{analyze, arm_angle_analysis, hover_agility};
use hinged_quad::vehicle_file::load_vehicle;
use hinged_quad::{Configuration, VehicleModel};
use nalgebra::Matrix4;

fn shipped_model() -> VehicleModel<f64> {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("vehicles/experimental.toml");
    load_vehicle(&path)
        .expect("shipped vehicle file is valid")
        .model()
        .unwrap()
}

/// Asserts that `ours` rounds to each printed entry at the printed number of decimals.
fn assert_matches_printed(ours: &Matrix4<f64>, printed: [[&str; 4]; 4], what: &str) {
    for i in 0..4 {
        for j in 0..4 {
            let text = printed[i][j];
            let decimals = text.split('.').nth(1).map_or(0, str::len) as i32;
            let published: f64 = text.parse().unwrap();
            let scale = 10f64.powi(decimals);
            let rounded = (ours[(i, j)] * scale).round() / scale;
            assert!(
                (rounded - published).abs() < 0.5 / scale,
                "{what}[{i}][{j}]: ours {} rounds to {rounded}, paper prints {text}",
                ours[(i, j)]
            );
        }
    }
}

#[test]
fn unfolded_folding_bounds_reproduce_the_published_w_u_to_every_printed_digit() {
    // sec:vehicleAgility, W_u.
    let m = shipped_model();
    let w = m
        .configuration(Configuration::Unfolded)
        .unwrap()
        .command_space_folding_bounds()
        .unwrap();
    assert_matches_printed(
        &w,
        [
            ["0.0144", "-0.0421", "-0.0252", "-1.304"],
            ["0.0144", "-0.0421", "0.0252", "1.304"],
            ["0.0144", "0.0421", "0.0252", "-1.304"],
            ["0.0144", "0.0421", "-0.0252", "1.304"],
        ],
        "W_u",
    );
}

/// The shipped vehicle with `J_Σ,2f` as the source prints it: the product of inertia in the
/// CAD convention `P_xy = +Σ m x y` (−1.07e-3), where the shipped file has the tensor entry
/// `J_xy = −Σ m x y` (+1.07e-3). The paper's `W_2f` was computed from the printed values.
fn shipped_model_with_the_printed_two_arms_inertia() -> VehicleModel<f64> {
    let mut params = shipped_model().params;
    let j = &mut params.inertia.two_arms_folded_24;
    assert_eq!(
        (j[(0, 1)], j[(1, 0)]),
        (1.07e-3, 1.07e-3),
        "the shipped tensor entry"
    );
    j[(0, 1)] = -1.07e-3;
    j[(1, 0)] = -1.07e-3;
    VehicleModel::new(params).unwrap()
}

#[test]
fn two_arms_folding_bounds_reproduce_the_published_w_2f_to_every_printed_digit() {
    // sec:vehicleAgility, W_2f (arms 2 and 4 folded), from J_Σ,2f as printed (see above).
    let m = shipped_model_with_the_printed_two_arms_inertia();
    let w = m
        .configuration(Configuration::TwoArmsFolded24)
        .unwrap()
        .command_space_folding_bounds()
        .unwrap();
    assert_matches_printed(
        &w,
        [
            ["0.0369", "0.08", "0.0225", "0.0059"],
            ["0.0237", "0.345", "-0.289", "1.26"],
            ["0.0369", "-0.08", "-0.0225", "0.0059"],
            ["0.0237", "-0.345", "0.289", "1.26"],
        ],
        "W_2f",
    );
    // With the tensor entry the vehicle's geometry gives (the shipped file), W_2f's yaw column
    // moves: the printed digits are the source's sign convention, not the vehicle's.
    let shipped = shipped_model()
        .configuration(Configuration::TwoArmsFolded24)
        .unwrap()
        .command_space_folding_bounds()
        .unwrap();
    assert!((shipped - w).amax() > 1e-3, "{shipped} vs {w}");
}

#[test]
fn unfolded_thrust_coefficient_equals_the_closed_form_of_eq_cf() {
    // eq:cf: c_f = d_{PH,x}/4 − d_{AH,x} m_A / m_Σ, with d_{PH,x} = 0.0144 + 0.0756 m.
    let m = shipped_model();
    let w = m
        .configuration(Configuration::Unfolded)
        .unwrap()
        .command_space_folding_bounds()
        .unwrap();
    let cf = (0.0144 + 0.0756) / 4.0 - 0.0756 * 0.067 / 0.624;
    for i in 0..4 {
        assert!(
            (w[(i, 0)] - cf).abs() < 1e-12,
            "row {i}: {} vs {cf}",
            w[(i, 0)]
        );
    }
}

#[test]
fn yaw_authority_at_hover_drops_by_36_percent_and_slows_a_180_degree_turn_to_1_2_s() {
    // sec:vehicleAgility: 36 %, 0.96 s conventional, 1.2 s hinged.
    let m = shipped_model();
    let a = hover_agility(m.configuration(Configuration::Unfolded).unwrap(), 7.8, 9.81).unwrap();
    assert!(
        (a.yaw_reduction - 0.36).abs() <= 0.005,
        "yaw reduction {}",
        a.yaw_reduction
    );
    assert!(
        (a.yaw_180_time_conventional_s - 0.96).abs() <= 0.01,
        "{}",
        a.yaw_180_time_conventional_s
    );
    assert!(
        (a.yaw_180_time_hinged_s - 1.2).abs() <= 0.01,
        "{}",
        a.yaw_180_time_hinged_s
    );
}

#[test]
fn roll_pitch_and_thrust_authority_are_not_reduced_by_the_folding_bounds() {
    // sec:vehicleAgility: "no less than those of a conventional quadcopter".
    let m = shipped_model();
    let a = hover_agility(m.configuration(Configuration::Unfolded).unwrap(), 7.8, 9.81).unwrap();
    let (c, h) = (a.conventional, a.hinged);
    assert!((c.tau_x - h.tau_x).abs() < 1e-12 && (c.tau_y - h.tau_y).abs() < 1e-12);
    assert!((c.f_sigma_max - h.f_sigma_max).abs() < 1e-12);
    assert!((c.f_sigma_min - h.f_sigma_min).abs() < 1e-12);
    // And the yaw authority is strictly reduced.
    assert!(h.tau_z < c.tau_z);
}

#[test]
fn design_arm_angle_is_11_9_degrees_and_two_arms_hover_is_feasible() {
    // eq:armAngleComp with f_des = −1.5 N: 11.9°.
    let m = shipped_model();
    let a = arm_angle_analysis(&m).unwrap();
    let design = a.design_deg.unwrap();
    // The paper prints 11.9°: within half a unit of the last digit.
    assert!((design - 11.9).abs() <= 0.05, "design angle {design}");
    // The file's θ (chosen by the authors) and the design formula (from κ⁺, m_Σ g, the
    // derived l and f_des) are independent: they agree to the printed precision (0.037°;
    // proven exactly by `hinged-quad certify`).
    assert!(
        (design - a.vehicle_deg).abs() <= 0.05,
        "{design} vs {}",
        a.vehicle_deg
    );
    assert!(a.two_arms.feasible && a.two_arms.exact_hover_feasible);
    // The exact hover thrusts: f_1 = f_3 = m g / 2 and f_2 = f_4 balancing yaw, close to f_des.
    let u = a.two_arms.exact_hover_thrusts_n.unwrap();
    assert!((u[0] - 0.624 * 9.81 / 2.0).abs() < 1e-9);
    assert!((u[1] - -1.5).abs() < 0.05, "{u:?}");
}

#[test]
fn two_arms_mixer_equals_the_closed_form_of_eq_two_arms_folded_mixer() {
    // eq:twoArmsFoldedMixer, p_x, p_y from d_{P_2C,z}, θ and κ⁻; p_z = (l√2/2) sin θ with
    // l = 0.24 m (tab:vehicleParams). The closed form idealises the unfolded lever arms as
    // ±l/2 (the geometry has 0.1202 and 0.1204 m; "24 cm" is rounded) and the folded thrust
    // line's offset as (l√2/2) sin θ: those entries agree to 5e-4 m. The entries built from
    // d_{P_2C,z}, θ and κ^± are exact (1e-12).
    let m = shipped_model();
    let cfg = m.configuration(Configuration::TwoArmsFolded24).unwrap();
    let p = &m.params;
    let d_z: Vec<f64> = (0..4)
        .map(|i| cfg.geometry.propeller_from_vehicle_com(i).z)
        .collect();
    // "the arms are of equal length": the folded propellers share d_{P_iC,z}.
    assert!((d_z[1] - d_z[3]).abs() < 1e-15);
    let th = p.arm_angle;
    let a = std::f64::consts::FRAC_PI_4 + th;
    let km = p.propeller.kappa_reverse;
    let kp = p.propeller.kappa_forward;
    let px = d_z[1] * a.cos() - km * a.sin();
    let py = d_z[1] * a.sin() + km * a.cos();
    let pz = 0.24 * 2f64.sqrt() / 2.0 * th.sin();
    let l2 = 0.12;
    let closed = Matrix4::new(
        1.0, 0.0, 1.0, 0.0, //
        -l2, px, l2, -px, //
        -l2, -py, l2, py, //
        -kp, -pz, -kp, -pz,
    );
    let ours = cfg.mixer.matrix;
    // The README's finding: the derived lever arm 0.03486 m against the closed form's
    // 0.03491 m (each to its printed digits).
    assert!(
        (-ours[(3, 1)] - 0.03486).abs() <= 5e-6,
        "derived p_z {}",
        -ours[(3, 1)]
    );
    assert!((pz - 0.03491).abs() <= 5e-6, "closed-form p_z {pz}");
    for i in 0..4 {
        for j in 0..4 {
            let uses_l = (i == 1 || i == 2) && j % 2 == 0 || (i == 3 && j % 2 == 1);
            let tol = if uses_l { 5e-4 } else { 1e-12 };
            assert!(
                (ours[(i, j)] - closed[(i, j)]).abs() <= tol,
                "M_2f[{i}][{j}]: derived {} vs closed form {}",
                ours[(i, j)],
                closed[(i, j)]
            );
        }
    }
}

#[test]
fn analysis_report_has_every_configuration() {
    let m = shipped_model();
    let r = analyze("test", &m);
    for c in Configuration::ALL {
        assert!(r.configurations.contains_key(c.name()), "{c}");
    }
    assert!(r.configurations["four_arms_folded"].mixer_inverse.is_none());
    assert!(r.configurations["four_arms_folded"]
        .folding_bounds
        .is_none());
}
