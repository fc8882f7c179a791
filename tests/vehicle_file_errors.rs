//! Every kind of bad vehicle file gives its own clear error naming the field and the value.

use hinged_quad::vehicle_file::{parse_vehicle, VehicleFileError};

const SHIPPED: &str = include_str!("../vehicles/experimental.toml");

/// The shipped file with one line replaced (the line starting with `key =`).
fn with_line(key: &str, replacement: &str) -> String {
    let mut found = false;
    let out: Vec<String> = SHIPPED
        .lines()
        .map(|l| {
            if l.trim_start().starts_with(&format!("{key} =")) && !found {
                found = true;
                replacement.to_string()
            } else {
                l.to_string()
            }
        })
        .collect();
    assert!(found, "no line for {key}");
    out.join("\n")
}

fn error_of(text: &str) -> String {
    match parse_vehicle(text) {
        Ok(_) => panic!("expected an error"),
        Err(e) => e.to_string(),
    }
}

fn assert_mentions(text: &str, needles: &[&str]) {
    let msg = error_of(text);
    for n in needles {
        assert!(msg.contains(n), "error {msg:?} does not mention {n:?}");
    }
}

#[test]
fn the_shipped_file_parses() {
    assert!(parse_vehicle(SHIPPED).is_ok());
}

#[test]
fn negative_arm_mass_names_the_field_and_value() {
    assert_mentions(
        &with_line("arm_kg", "arm_kg = -0.067"),
        &["mass.arm_kg", "-0.067", "positive"],
    );
}

#[test]
fn nan_body_mass_is_not_finite() {
    assert_mentions(
        &with_line("body_kg", "body_kg = nan"),
        &["mass.body_kg", "finite"],
    );
}

#[test]
fn infinite_gravity_is_not_finite() {
    assert_mentions(
        &with_line("gravity_m_s2", "gravity_m_s2 = inf"),
        &["gravity_m_s2", "finite"],
    );
}

#[test]
fn asymmetric_arm_inertia_is_rejected() {
    assert_mentions(
        &with_line(
            "inertia_kg_m2",
            "inertia_kg_m2 = [[3.3e-5, 1e-5, 0.0], [0.0, 6.8e-5, 0.0], [0.0, 0.0, 7.6e-5]]",
        ),
        &["arm.inertia_kg_m2", "not symmetric"],
    );
}

#[test]
fn indefinite_vehicle_inertia_names_its_configuration() {
    assert_mentions(
        &with_line("four_arms_folded_kg_m2", "four_arms_folded_kg_m2 = [[3.53e-3, 0.0, 0.0], [0.0, -2.37e-3, 0.0], [0.0, 0.0, 3.52e-3]]"),
        &["inertia.four_arms_folded_kg_m2", "positive definite", "-2.37e-3"],
    );
}

#[test]
fn inertia_breaking_the_triangle_inequality_is_not_physical() {
    assert_mentions(
        &with_line(
            "unfolded_kg_m2",
            "unfolded_kg_m2 = [[1e-3, 0.0, 0.0], [0.0, 1e-3, 0.0], [0.0, 0.0, 7.79e-3]]",
        ),
        &["inertia.unfolded_kg_m2", "J1 + J2 >= J3"],
    );
}

#[test]
fn non_negative_minimum_thrust_is_rejected() {
    assert_mentions(
        &with_line("thrust_min_n", "thrust_min_n = 0.5"),
        &["propeller.thrust_min_n", "0.5", "negative"],
    );
}

#[test]
fn non_positive_maximum_thrust_is_rejected() {
    assert_mentions(
        &with_line("thrust_max_n", "thrust_max_n = 0.0"),
        &["propeller.thrust_max_n", "positive"],
    );
}

#[test]
fn zero_kappa_is_rejected() {
    assert_mentions(
        &with_line("kappa_reverse_m", "kappa_reverse_m = 0.0"),
        &["propeller.kappa_reverse_m", "positive"],
    );
}

#[test]
fn arm_angle_beyond_45_degrees_is_out_of_range() {
    assert_mentions(
        &with_line("arm_angle_rad", "arm_angle_rad = 0.8"),
        &["body.arm_angle_rad", "0.8", "between"],
    );
}

#[test]
fn design_reverse_thrust_beyond_f_min_is_out_of_range() {
    assert_mentions(
        &with_line("thrust_design_reverse_n", "thrust_design_reverse_n = -4.0"),
        &["propeller.thrust_design_reverse_n", "-4", "between"],
    );
}

#[test]
fn unknown_field_is_named() {
    let text = SHIPPED.replace("arm_kg = 0.067", "arm_kg = 0.067\narm_gramms = 67");
    assert_mentions(&text, &["unknown field", "arm_gramms"]);
}

#[test]
fn missing_field_is_named() {
    let text = with_line("kappa_forward_m", "");
    assert_mentions(&text, &["missing field", "kappa_forward_m"]);
}

#[test]
fn mistyped_value_is_reported_with_its_key() {
    assert_mentions(&with_line("arm_kg", "arm_kg = \"heavy\""), &["arm_kg"]);
}

#[test]
fn malformed_toml_is_a_format_error() {
    let err = parse_vehicle("name = \"x\"\n[mass\narm_kg = 1").unwrap_err();
    assert!(matches!(err, VehicleFileError::Format(_)), "{err}");
}

#[test]
fn a_mixer_that_must_be_invertible_but_is_singular_names_the_configuration() {
    // Hinge 1 at x = −0.0754 m, the arm's reach along x (0.09 m · cos(−45° + θ)): every
    // propeller on the y axis, valid and plausible on its own, but no thrust pitches.
    assert_mentions(
        &with_line(
            "com_from_hinge_1_m",
            "com_from_hinge_1_m = [0.07536893960465081, 0.071, -0.0017]",
        ),
        &["unfolded", "singular"],
    );
}

#[test]
fn propeller_on_the_hinge_axis_is_degenerate() {
    let text = with_line(
        "propeller_from_arm_com_m",
        "propeller_from_arm_com_m = [-0.0756, 0.0, 0.0]",
    );
    assert_mentions(&text, &["arm.propeller_from_arm_com_m", "degenerate"]);
}

#[test]
fn negative_payload_mass_names_the_payload_field() {
    assert_mentions(
        &with_line("mass_kg", "mass_kg = -0.083"),
        &["payload.mass_kg", "positive"],
    );
}

#[test]
fn negative_state_cost_is_rejected() {
    assert_mentions(
        &with_line("yaw_rad2", "yaw_rad2 = -1.0"),
        &["attitude_costs.yaw_rad2", "negative"],
    );
}

#[test]
fn a_non_positive_transition_time_is_rejected() {
    assert_mentions(
        &with_line("fold_four_arms_s", "fold_four_arms_s = 0.0"),
        &["transition_times.fold_four_arms_s", "positive"],
    );
}

#[test]
fn without_a_payload_table_the_vehicle_is_still_valid() {
    let start = SHIPPED.find("[payload]").unwrap();
    let end = SHIPPED.find("[attitude_costs]").unwrap();
    let text = format!("{}{}", &SHIPPED[..start], &SHIPPED[end..]);
    let v = parse_vehicle(&text).expect("payload is optional");
    assert!(v.params.payload.is_none());
}

#[test]
fn a_vector_of_four_entries_is_refused_naming_the_field() {
    assert_mentions(
        &with_line(
            "propeller_from_arm_com_m",
            "propeller_from_arm_com_m = [0.0144, 0.0, 0.0, 9.0]",
        ),
        &["arm.propeller_from_arm_com_m", "4 entries", "vector of 3"],
    );
}

#[test]
fn a_matrix_row_of_four_entries_is_refused_naming_the_row() {
    assert_mentions(
        &with_line(
            "inertia_kg_m2",
            "inertia_kg_m2 = [[3.3e-5, 0.0, 0.0, 1.0], [0.0, 6.8e-5, 0.0], [0.0, 0.0, 7.6e-5]]",
        ),
        &["arm.inertia_kg_m2[0]", "4 entries", "row of 3"],
    );
}

#[test]
fn magnitudes_no_vehicle_has_are_refused_naming_the_field() {
    // Each of these was accepted on 299cf6b (`analyze` then printed NaN % and inf s); 1e308
    // was refused only when m_Σ g overflowed.
    for (key, line, needle) in [
        (
            "gravity_m_s2",
            "gravity_m_s2 = 1e300",
            "gravity_m_s2 = 1e300",
        ),
        (
            "gravity_m_s2",
            "gravity_m_s2 = 5e-324",
            "gravity_m_s2 = 5e-324",
        ),
        ("gravity_m_s2", "gravity_m_s2 = 0.05", "gravity_m_s2 = 0.05"),
        ("body_kg", "body_kg = 1e300", "mass.body_kg = 1e300"),
        ("body_kg", "body_kg = 1e308", "mass.body_kg = 1e308"),
        ("arm_kg", "arm_kg = 1e300", "mass.arm_kg = 1e300"),
        ("mass_kg", "mass_kg = 1e6", "payload.mass_kg = 1e6"),
        (
            "thrust_max_n",
            "thrust_max_n = 1e9",
            "propeller.thrust_max_n = 1e9",
        ),
        (
            "thrust_min_n",
            "thrust_min_n = -1e9",
            "propeller.thrust_min_n = -1e9",
        ),
        (
            "kappa_forward_m",
            "kappa_forward_m = 1e-18",
            "propeller.kappa_forward_m = 1e-18",
        ),
        (
            "kappa_reverse_m",
            "kappa_reverse_m = 3",
            "propeller.kappa_reverse_m = 3",
        ),
        (
            "com_from_hinge_1_m",
            "com_from_hinge_1_m = [-0.045, 1e3, -0.0017]",
            "body.com_from_hinge_1_m = 1000",
        ),
        (
            "com_from_body_com_m",
            "com_from_body_com_m = [0.0, 0.0, -20.0]",
            "payload.com_from_body_com_m = -20",
        ),
        (
            "inertia_kg_m2",
            "inertia_kg_m2 = [[3.3e5, 0.0, 0.0], [0.0, 6.8e5, 0.0], [0.0, 0.0, 7.6e5]]",
            "arm.inertia_kg_m2 = 330000",
        ),
        (
            "roll_pitch_rad2",
            "roll_pitch_rad2 = 1e20",
            "attitude_costs.roll_pitch_rad2 = 1e20",
        ),
        (
            "thrust_forward_n2",
            "thrust_forward_n2 = 1e-20",
            "attitude_costs.thrust_forward_n2 = 1e-20",
        ),
        (
            "fold_two_arms_s",
            "fold_two_arms_s = 1e4",
            "transition_times.fold_two_arms_s = 10000",
        ),
    ] {
        assert_mentions(&with_line(key, line), &[needle, "implausible"]);
    }
}
