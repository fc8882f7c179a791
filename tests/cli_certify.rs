//! `hinged-quad certify`: the JSON summary's schema, `--out` and `--check`, a corrupted
//! certificate, and bad input.

use std::process::Command;

use serde_json::Value;

fn hinged_quad() -> Command {
    Command::new(env!("CARGO_BIN_EXE_hinged-quad"))
}

fn is_rational(v: &Value) -> bool {
    v.as_str().is_some_and(|s| {
        let (p, q) = s.split_once('/').unwrap_or((s, "1"));
        p.trim_start_matches('-')
            .chars()
            .all(|c| c.is_ascii_digit())
            && q.chars().all(|c| c.is_ascii_digit())
            && !p.is_empty()
    })
}

#[test]
fn json_summary_follows_the_documented_schema_and_is_verified() {
    let out = hinged_quad().args(["certify", "--json"]).output().unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: Value = serde_json::from_slice(&out.stdout).expect("one JSON document");
    assert_eq!(v["verified"], Value::Bool(true));
    let unfolded = &v["configurations"]["unfolded"];
    assert!(is_rational(&unfolded["hover_margin_n_m"]), "{unfolded}");
    for key in ["authority", "authority_negative"] {
        for axis in ["tau_x", "tau_y", "tau_z", "f_sigma"] {
            for bound in ["thrust_only", "with_folding"] {
                assert!(
                    is_rational(&unfolded[key][axis][bound]),
                    "{key} {axis} {bound}"
                );
            }
        }
    }
    // The most negative yaw torque is the mirror of the largest (unfolded symmetry).
    assert_eq!(
        unfolded["authority_negative"]["tau_z"]["with_folding"]
            .as_str()
            .map(|s| s.trim_start_matches('-').to_string()),
        unfolded["authority"]["tau_z"]["with_folding"]
            .as_str()
            .map(String::from)
    );
}

#[test]
fn out_writes_a_certificate_that_check_accepts_and_a_corrupted_one_it_rejects() {
    let dir = std::env::temp_dir().join(format!("hq-certify-{}", std::process::id()));
    let out = hinged_quad()
        .args(["certify", "--out"])
        .arg(&dir)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("VERIFIED"), "{text}");
    assert!(dir.join("summary.txt").exists());
    let file = dir.join("certificate.json");
    let ok = hinged_quad()
        .args(["certify", "--check"])
        .arg(&file)
        .output()
        .unwrap();
    assert!(
        ok.status.success(),
        "{}",
        String::from_utf8_lossy(&ok.stdout)
    );
    // Corrupt the unfolded yaw optimum.
    let mut doc: Value = serde_json::from_str(&std::fs::read_to_string(&file).unwrap()).unwrap();
    doc["configurations"]["unfolded"]["authority/tau_z/positive/with_folding"]["value"] =
        "1/10".into();
    let bad = dir.join("corrupted.json");
    std::fs::write(&bad, doc.to_string()).unwrap();
    let rejected = hinged_quad()
        .args(["certify", "--check"])
        .arg(&bad)
        .output()
        .unwrap();
    assert_eq!(rejected.status.code(), Some(5));
    let text = String::from_utf8_lossy(&rejected.stdout);
    assert!(
        text.contains("NOT VERIFIED") && text.contains("authority/tau_z"),
        "{text}"
    );
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn a_file_that_is_not_json_or_missing_is_refused_clearly() {
    let dir = std::env::temp_dir().join(format!("hq-certify-bad-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let f = dir.join("x.json");
    std::fs::write(&f, "not json").unwrap();
    let out = hinged_quad()
        .args(["certify", "--check"])
        .arg(&f)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(5));
    assert!(String::from_utf8_lossy(&out.stderr).contains("not JSON"));
    let out = hinged_quad()
        .args(["certify", "--check", "/nonexistent/c.json"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("cannot read"));
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn a_vehicle_with_derived_inertias_is_refused_with_the_reason() {
    let dir = std::env::temp_dir().join(format!("hq-certify-derived-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/vehicles/experimental.toml"
    ))
    .unwrap()
    .replace("[inertia]\n", "[inertia]\nsource = \"derived\"\n");
    let f = dir.join("derived.toml");
    std::fs::write(&f, text).unwrap();
    let out = hinged_quad()
        .args(["certify", "--vehicle"])
        .arg(&f)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(
        String::from_utf8_lossy(&out.stderr).contains("derived"),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    std::fs::remove_dir_all(&dir).ok();
}
