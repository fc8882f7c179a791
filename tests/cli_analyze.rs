//! `hinged-quad analyze`: the JSON schema, the text report, the plot and bad input.

use std::process::Command;

use serde_json::Value;

fn hinged_quad() -> Command {
    Command::new(env!("CARGO_BIN_EXE_hinged-quad"))
}

fn analyze_json(extra: &[&str]) -> Value {
    let out = hinged_quad()
        .arg("analyze")
        .arg("--json")
        .args(extra)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("one JSON document on stdout")
}

fn matrix(v: &Value, rows: usize, cols: usize) {
    let r = v.as_array().expect("matrix is an array of rows");
    assert_eq!(r.len(), rows);
    for row in r {
        let row = row.as_array().unwrap();
        assert_eq!(row.len(), cols);
        assert!(row.iter().all(|x| x.as_f64().is_some_and(f64::is_finite)));
    }
}

#[test]
fn json_follows_the_documented_schema() {
    let v = analyze_json(&[]);
    assert!(v["vehicle"].is_string());
    assert!((v["mass_kg"].as_f64().unwrap() - 0.624).abs() < 1e-12);
    for name in [
        "unfolded",
        "two_arms_folded_24",
        "two_arms_folded_13",
        "four_arms_folded",
        "two_arms_folded_24_payload",
    ] {
        let c = &v["configurations"][name];
        matrix(&c["mixer"], 4, 4);
        matrix(&c["folding_bounds_thrust"], 4, 4);
        matrix(&c["mixer_pseudoinverse"], 4, 3);
        if name == "four_arms_folded" {
            assert!(c["mixer_inverse"].is_null() && c["folding_bounds"].is_null());
        } else {
            matrix(&c["mixer_inverse"], 4, 4);
            matrix(&c["folding_bounds"], 4, 4);
        }
    }
    let hover = &v["agility"]["hover"];
    for who in ["conventional", "hinged"] {
        for key in ["tau_x", "tau_y", "tau_z", "f_sigma_max"] {
            assert!(hover[who][key].as_f64().unwrap() > 0.0, "{who}.{key}");
        }
    }
    let red = v["agility"]["yaw_reduction"].as_f64().unwrap();
    assert!((red - 0.36).abs() < 0.005);
    assert!(v["agility"]["yaw_180_time_s"]["conventional"]
        .as_f64()
        .is_some());
    assert!(v["agility"]["yaw_180_time_s"]["hinged"].as_f64().is_some());
    assert!(v["arm_angle"]["vehicle_deg"].as_f64().is_some());
    assert!(v["arm_angle"]["design_deg"].as_f64().is_some());
    assert_eq!(v["arm_angle"]["hover_two_arms_feasible"], Value::Bool(true));
    // The W_u entry the paper prints as -1.304.
    let w = v["configurations"]["unfolded"]["folding_bounds"][0][3]
        .as_f64()
        .unwrap();
    assert!((w - -1.304).abs() < 5e-4);
}

#[test]
fn the_shipped_file_gives_the_same_report_as_the_embedded_vehicle() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/vehicles/experimental.toml");
    let a = analyze_json(&[]);
    let b = analyze_json(&["--vehicle", path]);
    assert_eq!(a["configurations"], b["configurations"]);
    assert_eq!(a["agility"], b["agility"]);
}

#[test]
fn text_report_labels_matrices_and_agility() {
    let out = hinged_quad().arg("analyze").output().unwrap();
    assert!(out.status.success());
    let s = String::from_utf8(out.stdout).unwrap();
    for needle in [
        "== unfolded ==",
        "W = G M⁻¹",
        "yaw torque reduction: 35.9 %",
        "PASS",
    ] {
        assert!(s.contains(needle), "missing {needle:?} in\n{s}");
    }
}

#[test]
fn plot_writes_an_svg_with_the_three_sets() {
    let dir = std::env::temp_dir().join(format!("hq-plot-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("feasible.svg");
    let out = hinged_quad()
        .args(["analyze", "--plot"])
        .arg(&file)
        .output()
        .unwrap();
    assert!(out.status.success());
    let svg = std::fs::read_to_string(&file).unwrap();
    assert!(svg.starts_with("<svg"));
    assert_eq!(svg.matches("<polygon").count(), 3);
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn a_bad_vehicle_file_exits_2_naming_the_field() {
    let dir = std::env::temp_dir().join(format!("hq-bad-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("bad.toml");
    let text =
        include_str!("../vehicles/experimental.toml").replace("arm_kg = 0.067", "arm_kg = -1.0");
    std::fs::write(&file, text).unwrap();
    let out = hinged_quad()
        .args(["analyze", "--vehicle"])
        .arg(&file)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("mass.arm_kg") && err.contains("-1"), "{err}");
    assert!(out.stdout.is_empty());
    let missing = hinged_quad()
        .args(["analyze", "--vehicle", "/nonexistent/v.toml"])
        .output()
        .unwrap();
    assert_eq!(missing.status.code(), Some(2));
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn an_implausible_vehicle_exits_2_naming_the_field_instead_of_printing_nan() {
    // On 299cf6b `analyze` accepted each of these and printed NaN % and inf s.
    let dir = std::env::temp_dir().join(format!("hq-implausible-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let shipped = include_str!("../vehicles/experimental.toml");
    for (from, to, field) in [
        (
            "gravity_m_s2 = 9.81",
            "gravity_m_s2 = 1e300",
            "gravity_m_s2",
        ),
        (
            "gravity_m_s2 = 9.81",
            "gravity_m_s2 = 5e-324",
            "gravity_m_s2",
        ),
        ("body_kg = 0.356", "body_kg = 1e300", "mass.body_kg"),
        ("mass_kg = 0.083", "mass_kg = 1e6", "payload.mass_kg"),
    ] {
        assert!(shipped.contains(from), "{from}");
        let file = dir.join("v.toml");
        std::fs::write(&file, shipped.replace(from, to)).unwrap();
        let out = hinged_quad()
            .args(["analyze", "--vehicle"])
            .arg(&file)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{to}: {err}");
        assert!(
            err.contains(field) && err.contains("implausible"),
            "{to}: {err}"
        );
        let stdout = String::from_utf8_lossy(&out.stdout);
        assert!(
            !stdout.contains("NaN") && !stdout.contains("inf"),
            "{stdout}"
        );
    }
    std::fs::remove_dir_all(&dir).ok();
}
