//! A vehicle file whose measured inertias contradict its parts is reported, naming the field.

use std::process::Command;

fn analyze(tag: &str, file_text: &str) -> (bool, String) {
    let dir = std::env::temp_dir().join(format!("hq-inertia-{tag}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("vehicle.toml");
    std::fs::write(&path, file_text).unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_hinged-quad"))
        .args(["analyze", "--vehicle"])
        .arg(&path)
        .output()
        .unwrap();
    (
        out.status.success(),
        String::from_utf8_lossy(&out.stdout).into_owned(),
    )
}

fn shipped() -> String {
    std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/vehicles/experimental.toml"
    ))
    .unwrap()
}

#[test]
fn the_shipped_vehicle_agrees_with_its_parts() {
    let (ok, text) = analyze("shipped", &shipped());
    assert!(ok);
    assert!(text.contains("every configuration agrees"), "{text}");
    assert!(!text.contains("FINDING"), "{text}");
}

#[test]
fn the_source_s_printed_two_arms_inertia_is_a_wrong_sign_named_with_both_values() {
    // J_Σ,2f as the source prints it (the CAD product of inertia, −1.07e-3 for arms 2 and 4).
    let printed = shipped().replace(
        "two_arms_folded_24_kg_m2 = [[4.12e-3, 1.07e-3, 0.0], [1.07e-3, 3.33e-3, 0.0]",
        "two_arms_folded_24_kg_m2 = [[4.12e-3, -1.07e-3, 0.0], [-1.07e-3, 3.33e-3, 0.0]",
    );
    assert_ne!(printed, shipped());
    let (ok, text) = analyze("printed", &printed);
    assert!(ok, "a finding is a report, not a refusal");
    let findings: Vec<&str> = text.lines().filter(|l| l.contains("FINDING")).collect();
    assert_eq!(findings.len(), 1, "{text}");
    let f = findings[0];
    assert!(
        f.contains("inertia.two_arms_folded_24_kg_m2[0][1] = -1.0700e-3"),
        "{f}"
    );
    assert!(f.contains("the parts give 1.0678e-3"), "{f}");
    assert!(f.contains("wrong sign"), "{f}");
    // The same finding in the JSON report.
    let dir = std::env::temp_dir().join(format!("hq-inertia-json-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("vehicle.toml");
    std::fs::write(&path, &printed).unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_hinged-quad"))
        .args(["analyze", "--json", "--vehicle"])
        .arg(&path)
        .output()
        .unwrap();
    let json: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let list = json["inertia_findings"].as_array().unwrap();
    assert_eq!(list.len(), 1);
    assert_eq!(list[0]["kind"], "product_sign");
    assert_eq!(list[0]["field"], "inertia.two_arms_folded_24_kg_m2");
    assert_eq!(list[0]["measured"], -1.07e-3);
}

fn printed_sign_file() -> String {
    shipped().replace(
        "two_arms_folded_24_kg_m2 = [[4.12e-3, 1.07e-3, 0.0], [1.07e-3, 3.33e-3, 0.0]",
        "two_arms_folded_24_kg_m2 = [[4.12e-3, -1.07e-3, 0.0], [-1.07e-3, 3.33e-3, 0.0]",
    )
}

fn run_with_vehicle(tag: &str, file_text: &str, args: &[&str]) -> (bool, String) {
    let dir = std::env::temp_dir().join(format!("hq-inertia-{tag}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("vehicle.toml");
    std::fs::write(&path, file_text).unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_hinged-quad"))
        .args(args)
        .arg("--vehicle")
        .arg(&path)
        .arg("--out")
        .arg(dir.join("out"))
        .output()
        .unwrap();
    let _ = std::fs::remove_dir_all(&dir);
    (
        out.status.success(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

#[test]
fn compare_warns_of_every_finding_unless_the_file_trusts_its_measured_inertias() {
    let args = [
        "compare",
        "--scenario",
        "figure-eight:2.25",
        "--allocator",
        "pinv",
        "--no-plots",
    ];
    let (ok, err) = run_with_vehicle("compare", &printed_sign_file(), &args);
    assert!(ok, "{err}");
    let warnings: Vec<&str> = err
        .lines()
        .filter(|l| l.starts_with("warning: inertia finding"))
        .collect();
    assert_eq!(warnings.len(), 1, "{err}");
    assert!(
        warnings[0].contains("inertia.two_arms_folded_24_kg_m2[0][1]")
            && warnings[0].contains("wrong sign"),
        "{}",
        warnings[0]
    );
    // `inertia.trust_measured = true` silences it; the shipped file has nothing to say.
    let trusted = printed_sign_file().replace("[inertia]\n", "[inertia]\ntrust_measured = true\n");
    assert_ne!(trusted, printed_sign_file());
    let (ok, err) = run_with_vehicle("trusted", &trusted, &args);
    assert!(ok && !err.contains("inertia finding"), "{err}");
    let (ok, err) = run_with_vehicle("shipped-compare", &shipped(), &args);
    assert!(ok && !err.contains("inertia finding"), "{err}");
}

#[test]
fn trust_measured_must_be_a_boolean() {
    let bad = shipped().replace("[inertia]\n", "[inertia]\ntrust_measured = 1\n");
    let err = hinged_quad::vehicle_file::parse_vehicle(&bad).unwrap_err();
    assert!(
        err.to_string().contains("inertia.trust_measured = 1"),
        "{err}"
    );
    let good = shipped().replace("[inertia]\n", "[inertia]\ntrust_measured = true\n");
    let v = hinged_quad::vehicle_file::parse_vehicle(&good).unwrap();
    assert!(v.trust_measured_inertia);
    // It survives the file's round trip.
    let again = hinged_quad::vehicle_file::parse_vehicle(&hinged_quad::vehicle_file::to_toml(&v));
    assert!(again.unwrap().trust_measured_inertia);
}

#[test]
fn certify_refuses_a_vehicle_its_parts_contradict_unless_the_file_trusts_it() {
    let (ok, err) = run_with_vehicle("certify", &printed_sign_file(), &["certify"]);
    assert!(!ok);
    assert!(
        err.contains("cannot certify this vehicle")
            && err.contains("inertia.two_arms_folded_24_kg_m2[0][1]")
            && err.contains("inertia.trust_measured = true"),
        "{err}"
    );
}
