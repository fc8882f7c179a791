//! `hinged-quad certify`: the JSON summary's schema, `--out` and `--check`, a corrupted
//! certificate, the binding of a certificate to a vehicle, files that are not certificates
//! (not JSON, missing, too large, a device, a FIFO, a directory), and bad input.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::time::{Duration, Instant};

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
    assert!(
        v["vehicle_digest"]
            .as_str()
            .is_some_and(|d| d.starts_with("sha256:") && d.len() == 71),
        "{}",
        v["vehicle_digest"]
    );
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

/// A fresh directory for one test.
fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("hq-certify-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// The experimental vehicle file with `from` replaced by `to`.
fn vehicle_file(dir: &Path, name: &str, from: &str, to: &str) -> PathBuf {
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/vehicles/experimental.toml"
    ))
    .unwrap();
    assert!(text.contains(from), "{from}");
    let f = dir.join(name);
    std::fs::write(&f, text.replacen(from, to, 1)).unwrap();
    f
}

fn stdout(out: &Output) -> String {
    String::from_utf8_lossy(&out.stdout).into_owned()
}

fn digest_line(text: &str) -> &str {
    text.lines()
        .find(|l| l.starts_with("vehicle digest sha256:"))
        .unwrap_or_else(|| panic!("no digest in {text}"))
}

#[test]
fn a_genuine_certificate_of_another_vehicle_under_the_same_name_is_refused_unless_bound_to_it() {
    // The forgery: a vehicle with f_max = 78 N, under the experimental vehicle's name.
    let dir = scratch("binding");
    let v78 = vehicle_file(
        &dir,
        "v78.toml",
        "thrust_max_n = 7.8 ",
        "thrust_max_n = 78 ",
    );
    let made = hinged_quad()
        .args(["certify", "--out"])
        .arg(dir.join("78"))
        .arg("--vehicle")
        .arg(&v78)
        .output()
        .unwrap();
    assert!(
        made.status.success(),
        "{}",
        String::from_utf8_lossy(&made.stderr)
    );
    let made_text = stdout(&made);
    assert!(made_text.contains("Certificate of Bucki-Tang-Mueller experimental vehicle"));
    let digest_78 = digest_line(&made_text)
        .split_whitespace()
        .nth(2)
        .unwrap()
        .trim_end_matches(',')
        .to_string();
    let file = dir.join("78").join("certificate.json");
    // Without --vehicle the certificate is checked against the embedded vehicle: refused,
    // naming both digests.
    let out = hinged_quad()
        .args(["certify", "--check"])
        .arg(&file)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(5), "{}", stdout(&out));
    let text = stdout(&out);
    let embedded = hinged_quad().args(["certify", "--json"]).output().unwrap();
    let embedded: Value = serde_json::from_slice(&embedded.stdout).unwrap();
    let embedded_digest = embedded["vehicle_digest"].as_str().unwrap();
    assert!(
        text.contains("NOT VERIFIED")
            && text.contains(&digest_78)
            && text.contains(embedded_digest)
            && text.contains("another vehicle"),
        "{text}"
    );
    // Bound to its own vehicle file it verifies, printing the same digest as `certify`.
    let out = hinged_quad()
        .args(["certify", "--check"])
        .arg(&file)
        .arg("--vehicle")
        .arg(&v78)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", stdout(&out));
    assert_eq!(
        digest_line(&stdout(&out)).split(',').next(),
        digest_line(&made_text).split(',').next()
    );
    // Unbound on request: it verifies and says which vehicle it certifies.
    let out = hinged_quad()
        .args(["certify", "--any-vehicle", "--check"])
        .arg(&file)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", stdout(&out));
    let text = stdout(&out);
    assert!(
        text.contains(&digest_78) && text.contains("not bound"),
        "{text}"
    );
    std::fs::remove_dir_all(&dir).ok();
}

/// Runs the command, killing it (and failing) after 60 s.
fn run_with_deadline(cmd: &mut Command) -> Output {
    let mut child = cmd
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let start = Instant::now();
    while child.try_wait().unwrap().is_none() {
        if start.elapsed() > Duration::from_secs(60) {
            child.kill().ok();
            panic!("still running after 60 s");
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    child.wait_with_output().unwrap()
}

#[test]
fn a_device_a_fifo_a_directory_and_an_oversized_file_are_refused_at_once() {
    let dir = scratch("special");
    let fifo = dir.join("fifo.json");
    let made = Command::new("mkfifo").arg(&fifo).status();
    let mut cases: Vec<(PathBuf, &str)> = vec![
        (PathBuf::from("/dev/zero"), "not a regular file (a device)"),
        (dir.clone(), "not a regular file (a directory)"),
    ];
    if made.is_ok_and(|s| s.success()) {
        cases.push((fifo, "not a regular file (a FIFO)"));
    }
    let big = dir.join("big.json");
    let limit = hinged_quad::certificate::document::MAX_FILE_BYTES;
    std::fs::write(&big, vec![b' '; limit + 1]).unwrap();
    cases.push((big, "larger than the format's limit"));
    for (path, reason) in cases {
        let out = run_with_deadline(hinged_quad().args(["certify", "--check"]).arg(&path));
        assert_eq!(out.status.code(), Some(5), "{}", path.display());
        let text = stdout(&out);
        assert!(text.contains(reason), "{}: {text}", path.display());
    }
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn a_vehicle_with_a_negative_arm_angle_gets_a_certificate() {
    // Accepted by `analyze`; `certify` ended "an LP without certificate" before. The
    // measured inertias belong to the real angle (its parts no longer match them), so the
    // file says to trust them.
    let dir = scratch("negative-angle");
    let v = vehicle_file(
        &dir,
        "neg.toml",
        "arm_angle_rad = 0.20717058",
        "arm_angle_rad = -0.2",
    );
    let text = std::fs::read_to_string(&v).unwrap();
    std::fs::write(
        &v,
        text.replacen("[inertia]\n", "[inertia]\ntrust_measured = true\n", 1),
    )
    .unwrap();
    let out = hinged_quad()
        .args(["certify", "--out"])
        .arg(&dir)
        .arg("--vehicle")
        .arg(&v)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = stdout(&out);
    assert!(text.contains("VERIFIED"), "{text}");
    assert!(
        text.contains("two_arms_folded_24: eq:armAngleIneq angle refuted"),
        "{text}"
    );
    let check = hinged_quad()
        .args(["certify", "--check"])
        .arg(dir.join("certificate.json"))
        .arg("--vehicle")
        .arg(&v)
        .output()
        .unwrap();
    assert!(check.status.success(), "{}", stdout(&check));
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn options_that_do_not_apply_are_refused_as_misuse() {
    for args in [
        vec!["certify", "--check", "x.json", "--bounds", "paper"],
        vec!["certify", "--check", "x.json", "--out", "d"],
        vec!["certify", "--any-vehicle"],
        vec![
            "certify",
            "--check",
            "x.json",
            "--any-vehicle",
            "--vehicle",
            "v.toml",
        ],
    ] {
        let out = hinged_quad().args(&args).output().unwrap();
        assert_eq!(out.status.code(), Some(2), "{args:?}");
    }
}
