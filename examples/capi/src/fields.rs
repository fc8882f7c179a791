//! The parameter paths the core names in its errors, as static C strings for
//! `HqError::field`. A test reads the core's sources and checks that every path a validation
//! there can report is listed (a path missing here would reach C as a NULL field).

use core::ffi::{c_char, CStr};
use core::ptr;

/// Every parameter path the core reports: the vehicle's fields, the allocation and QP
/// settings, and the controller settings the flight derives from the vehicle.
const CORE_FIELDS: &[&CStr] = &[
    c"gravity_m_s2",
    c"mass.arm_kg",
    c"mass.body_kg",
    c"arm.inertia_kg_m2",
    c"arm.propeller_from_arm_com_m",
    c"arm.hinge_from_arm_com_m",
    c"body.com_from_hinge_1_m",
    c"body.arm_angle_rad",
    c"propeller.kappa_forward_m",
    c"propeller.kappa_reverse_m",
    c"propeller.thrust_min_n",
    c"propeller.thrust_max_n",
    c"propeller.thrust_design_reverse_n",
    c"inertia.unfolded_kg_m2",
    c"inertia.two_arms_folded_24_kg_m2",
    c"inertia.two_arms_folded_13_kg_m2",
    c"inertia.four_arms_folded_kg_m2",
    c"payload.mass_kg",
    c"payload.com_from_body_com_m",
    c"payload.vehicle_inertia_kg_m2",
    c"attitude_costs.roll_pitch_rad2",
    c"attitude_costs.yaw_rad2",
    c"attitude_costs.roll_pitch_rate_s2_rad2",
    c"attitude_costs.yaw_rate_s2_rad2",
    c"attitude_costs.thrust_forward_n2",
    c"attitude_costs.thrust_reverse_n2",
    c"transition_times.fold_two_arms_s",
    c"transition_times.unfold_two_arms_s",
    c"transition_times.fold_four_arms_s",
    c"transition_times.unfold_four_arms_s",
    c"allocation.idle_margin",
    c"allocation.folding_margin",
    c"thrust_bounds.lower",
    c"thrust_bounds.upper",
    c"qp.weights.s_f",
    c"qp.weights.s_x",
    c"qp.weights.s_y",
    c"qp.weights.s_z",
    c"qp.regularization",
    c"qp.reference",
    c"qp.max_iterations",
    c"position.kp",
    c"position.kd",
    c"position.max_tilt",
    c"position.min_vertical_acceleration",
    c"propeller.forward_coefficient",
    c"propeller.reverse_coefficient",
    c"transitions.fold_four_thrust",
    c"transitions.unfold_four_thrust",
    c"transitions.grasp_thrust",
    c"transitions.grasp_unfold_thrust",
    c"transitions.fold_four_timeout",
    c"transitions.unfold_four_timeout",
    c"transitions.fold_two_timeout",
    c"transitions.unfold_two_timeout",
    c"transitions.grasp_duration",
    c"transitions.grasp_unfold_duration",
    c"transitions.approach.landing_speed",
    c"transitions.approach.braking_share",
    c"transitions.approach.collective_share",
    c"control_period",
    c"motor_time_constant",
    c"resume_tolerance",
    c"limits.position",
    c"limits.velocity",
    c"limits.acceleration",
    c"limits.body_rate",
    c"limits.angular_acceleration",
    c"limits.hinge_rate",
    c"limits.yaw",
    c"limits.yaw_rate",
    c"limits.yaw_acceleration",
];

/// The state and setpoint members the core's plausibility limits name (`ControlFault`'s
/// `field`): the C structs' members carry the core's names.
const MEMBERS: &[&CStr] = &[
    c"state.position_e",
    c"state.velocity_e",
    c"state.attitude_wxyz",
    c"state.angular_velocity_b",
    c"state.angular_acceleration_b",
    c"setpoint.position_e",
    c"setpoint.velocity_e",
    c"setpoint.acceleration_e",
    c"setpoint.yaw",
    c"setpoint.yaw_rate",
    c"setpoint.yaw_acceleration",
    c"desired_attitude",
];

/// The entry of `table` spelling `path`.
fn find(table: &[&'static CStr], path: &str) -> Option<&'static CStr> {
    table
        .iter()
        .find(|c| c.to_bytes() == path.as_bytes())
        .copied()
}

/// The static C string of a core parameter path (NULL for a path not listed, which the
/// test below rules out for every path the core's validations name).
pub(crate) fn core_field(path: &str) -> *const c_char {
    find(CORE_FIELDS, path).map_or(ptr::null(), CStr::as_ptr)
}

/// The C member a control fault names (`"state"` for a member not listed).
pub(crate) fn member_field(path: &str) -> &'static CStr {
    find(MEMBERS, path).unwrap_or(c"state")
}

#[cfg(test)]
mod tests {
    extern crate std;
    use super::*;
    use std::string::{String, ToString};
    use std::vec::Vec;

    /// The validation helpers of the core whose first argument is the field's path.
    const VALIDATORS: &[&str] = &[
        "finite(",
        "positive(",
        "negative(",
        "non_negative(",
        "in_range(",
        "at_most(",
        "derived_finite(",
        "inertia(",
        "finite_vector(",
        "ParameterError::new(",
    ];

    /// Every string literal that is the first argument of a validation call, every entry of
    /// an array of paths such a call indexes, and every `pub const …: &str` (the paths of
    /// `vehicle::field`), in the core's `no_std` sources (the ones the C interface links).
    fn validated_paths() -> Vec<String> {
        let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../src");
        let mut files = Vec::new();
        let mut dirs = std::vec![root.clone()];
        while let Some(d) = dirs.pop() {
            for entry in std::fs::read_dir(&d).unwrap() {
                let p = entry.unwrap().path();
                let skip = p.starts_with(root.join("host")) || p.starts_with(root.join("bin"));
                if p.is_dir() && !skip {
                    dirs.push(p);
                } else if p.extension().is_some_and(|e| e == "rs") && !skip {
                    files.push(p);
                }
            }
        }
        let literal = |s: &str| -> Option<String> {
            let s = s.trim_start();
            let rest = s.strip_prefix('"')?;
            Some(rest[..rest.find('"')?].to_string())
        };
        let mut paths = Vec::new();
        for f in files {
            let text = std::fs::read_to_string(&f).unwrap();
            // Unit tests name made-up fields; stop at the test module.
            let text = text.split("#[cfg(test)]").next().unwrap();
            // Arrays of paths a validation indexes (`positive(NAMES[k], …)`).
            let mut arrays = Vec::new();
            for v in VALIDATORS {
                for (at, _) in text.match_indices(v) {
                    let before = text[..at].chars().next_back();
                    if before.is_some_and(|c| c.is_alphanumeric() || c == '_') {
                        continue; // `non_negative(` is not `negative(`.
                    }
                    let rest = text[at + v.len()..].trim_start();
                    if let Some(p) = literal(rest) {
                        paths.push(p);
                    } else if let Some((ident, _)) = rest.split_once('[') {
                        if ident.chars().all(|c| c.is_alphanumeric() || c == '_') {
                            arrays.push(ident.to_string());
                        }
                    }
                }
            }
            for line in text.lines() {
                let l = line.trim();
                if l.starts_with("pub const") && l.contains(": &str = ") {
                    paths.extend(literal(l.split(" = ").nth(1).unwrap()));
                }
            }
            for a in arrays {
                let decl = std::format!("const {a}: [&str;");
                let at = text.find(&decl).expect("the array a validation indexes");
                let block = &text[at..at + text[at..].find("];").unwrap()];
                let list = &block[block.find("= [").unwrap() + 3..];
                paths.extend(list.split(',').filter_map(literal));
            }
        }
        paths.sort();
        paths.dedup();
        paths
    }

    #[test]
    fn every_path_the_core_validates_has_a_c_string() {
        let paths = validated_paths();
        // The scan finds the vehicle's fields, the settings and the derived controller
        // settings (if it found next to nothing, it would prove nothing).
        for known in [
            "mass.arm_kg",
            "qp.weights.s_z",
            "transitions.grasp_unfold_duration",
        ] {
            assert!(
                paths.iter().any(|p| p == known),
                "{known} not found: {paths:?}"
            );
        }
        assert!(paths.len() >= 55, "{} paths: {paths:?}", paths.len());
        let missing: Vec<&String> = paths.iter().filter(|p| core_field(p).is_null()).collect();
        assert!(missing.is_empty(), "paths with no C string: {missing:?}");
        // And nothing listed that the core does not report (a misspelt or stale path).
        let stale: Vec<&&CStr> = CORE_FIELDS
            .iter()
            .filter(|c| !paths.iter().any(|p| p.as_bytes() == c.to_bytes()))
            .collect();
        assert!(stale.is_empty(), "listed but never reported: {stale:?}");
    }

    #[test]
    fn a_listed_path_comes_back_as_its_c_string() {
        let p = core_field("allocation.folding_margin");
        assert_eq!(unsafe { CStr::from_ptr(p) }, c"allocation.folding_margin");
        assert!(core_field("allocation.folding").is_null());
    }
}
