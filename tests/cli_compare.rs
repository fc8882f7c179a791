//! `hinged-quad compare`: a small comparison end to end, and misuse.

use std::process::Command;

fn hinged_quad() -> Command {
    Command::new(env!("CARGO_BIN_EXE_hinged-quad"))
}

#[test]
fn a_small_comparison_writes_the_report_and_prints_the_table() {
    let dir = std::env::temp_dir().join(format!("hinged-quad-cli-compare-{}", std::process::id()));
    let out = hinged_quad()
        .args([
            "compare",
            "--scenario",
            "tunnel",
            "--allocator",
            "qp-active-set,pinv",
        ])
        .args(["--margin", "0", "--jobs", "2", "--out"])
        .arg(&dir)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(stdout.contains("| tunnel | qp_active_set |"), "{stdout}");
    assert!(
        stdout.contains("| tunnel | qp_active_set paper |"),
        "{stdout}"
    );
    assert!(stdout.contains("| tunnel | pinv |"), "{stdout}");
    assert!(
        String::from_utf8_lossy(&out.stderr).contains("[3/3]"),
        "progress per run"
    );
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
    let runs = json.as_array().unwrap();
    assert_eq!(runs.len(), 3);
    let bounds: Vec<_> = runs
        .iter()
        .map(|r| r["folding_bounds"].as_str().unwrap())
        .collect();
    assert_eq!(bounds, ["exact", "paper", "exact"]);
    for f in [
        "summary.md",
        "runs/tunnel__qp_active_set.csv",
        "runs/tunnel__qp_active_set__paper.csv",
        "runs/tunnel__pinv.csv",
        "plots/tunnel__qp_active_set_hinges.svg",
        "plots/tunnel__pinv_trajectory.svg",
    ] {
        assert!(dir.join(f).is_file(), "{f} missing");
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn bad_options_name_what_was_wrong_and_exit_2() {
    for (args, needle) in [
        (vec!["--scenario", "loop"], "unknown scenario `loop`"),
        (
            vec!["--scenario", "figure-eight:fast"],
            "ω must be a number",
        ),
        (vec!["--allocator", "lp"], "unknown allocator `lp`"),
        (vec!["--margin=-0.1"], "--margin = -0.1"),
        (vec!["--bounds", "lax"], "unknown bound `lax`"),
        (
            vec!["--motor-time-constant", "0"],
            "--motor-time-constant = 0",
        ),
        (vec!["--jobs", "0"], "--jobs = 0"),
        (
            vec!["--scenario", "tunnel", "--allocator", "conventional"],
            "conventional quadcopter flies the figure eights only",
        ),
    ] {
        let out = hinged_quad().arg("compare").args(&args).output().unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(needle), "{args:?}: {err}");
    }
}

#[test]
fn a_bad_vehicle_file_is_reported_before_any_run() {
    let file = std::env::temp_dir().join(format!("hinged-quad-bad-{}.toml", std::process::id()));
    std::fs::write(&file, "name = 3\n").unwrap();
    let out = hinged_quad()
        .args(["compare", "--scenario", "tunnel", "--vehicle"])
        .arg(&file)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains(&*file.to_string_lossy()));
    std::fs::remove_file(&file).unwrap();
}

/// A vehicle file gets its gains by LQR synthesis; for the experimental vehicle's file they
/// are the generated ones, so the flight is the embedded vehicle's.
#[test]
fn the_vehicle_file_of_the_embedded_vehicle_flies_the_same_run() {
    let summary = |vehicle: Option<&str>| {
        let dir = std::env::temp_dir().join(format!(
            "hinged-quad-cli-vehicle-{}-{}",
            std::process::id(),
            vehicle.is_some()
        ));
        let mut cmd = hinged_quad();
        cmd.args([
            "compare",
            "--scenario",
            "payload",
            "--allocator",
            "hierarchical",
        ])
        .args(["--margin", "0", "--no-plots", "--out"])
        .arg(&dir);
        if let Some(v) = vehicle {
            cmd.args(["--vehicle", v]);
        }
        let out = cmd.output().unwrap();
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let json: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap())
                .unwrap();
        std::fs::remove_dir_all(&dir).unwrap();
        json[0].clone()
    };
    let embedded = summary(None);
    let file = summary(Some(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/vehicles/experimental.toml"
    )));
    for key in [
        "position_error_mean_m",
        "position_error_max_m",
        "yaw_error_max_deg",
    ] {
        let (a, b) = (embedded[key].as_f64().unwrap(), file[key].as_f64().unwrap());
        assert!((a - b).abs() < 1e-6 * (1.0 + a.abs()), "{key}: {a} vs {b}");
    }
}

#[test]
fn a_sharded_campaign_merged_on_the_command_line_equals_the_unsharded_one() {
    let base =
        std::env::temp_dir().join(format!("hinged-quad-cli-campaign-{}", std::process::id()));
    let scenarios = base.join("scenarios.toml");
    std::fs::create_dir_all(&base).unwrap();
    std::fs::write(
        &scenarios,
        "[[scenario]]\nkind = \"climb_and_stop\"\nheight = 1.0\nduration = 1.0\n\n[[scenario]]\nkind = \"yaw_spin_up\"\nyaw_rate = 4.0\n",
    )
    .unwrap();
    let campaign = |out: &std::path::Path, shard: Option<&str>| {
        let mut c = hinged_quad();
        c.args(["compare", "--monte-carlo", "6", "--seed", "9", "--no-plots"])
            .arg("--scenario-file")
            .arg(&scenarios)
            .arg("--out")
            .arg(out);
        if let Some(s) = shard {
            c.args(["--shard", s]);
        }
        let o = c.output().unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        o
    };
    let whole = campaign(&base.join("whole"), None);
    assert!(String::from_utf8_lossy(&whole.stdout).contains("## Where the allocators differ"));
    campaign(&base.join("s1"), Some("1/2"));
    campaign(&base.join("s2"), Some("2/2"));
    let merged = hinged_quad()
        .args(["merge", "--no-plots", "--out"])
        .arg(base.join("merged"))
        .arg(base.join("s2/campaign.json"))
        .arg(base.join("s1/campaign.json"))
        .output()
        .unwrap();
    assert!(
        merged.status.success(),
        "{}",
        String::from_utf8_lossy(&merged.stderr)
    );
    let read = |d: &str| std::fs::read_to_string(base.join(d).join("campaign.json")).unwrap();
    assert_eq!(read("merged"), read("whole"));
    assert!(read("s1").contains("\"shard\": {"));
    // One shard alone is not the campaign.
    let alone = hinged_quad()
        .args(["merge", "--out"])
        .arg(base.join("bad"))
        .arg(base.join("s1/campaign.json"))
        .output()
        .unwrap();
    assert_eq!(alone.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&alone.stderr).contains("draw 1 is in no input"));
    // Misuse names what was wrong.
    let bad = hinged_quad()
        .args(["compare", "--monte-carlo", "3", "--shard", "3/2"])
        .output()
        .unwrap();
    assert_eq!(bad.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&bad.stderr).contains("--shard 3/2"));
    let bad = hinged_quad()
        .args(["compare", "--shard", "1/2"])
        .output()
        .unwrap();
    assert_eq!(bad.status.code(), Some(2));
    let _ = std::fs::remove_dir_all(&base);
}

#[test]
fn the_deterministic_comparison_flies_in_the_lab_conditions_when_asked() {
    let dir = std::env::temp_dir().join(format!("hinged-quad-cli-lab-{}", std::process::id()));
    let fly = |conditions: &str, out: &str| {
        let o = hinged_quad()
            .args([
                "compare",
                "--scenario",
                "tunnel",
                "--allocator",
                "qp-active-set",
            ])
            .args([
                "--bounds",
                "exact",
                "--margin",
                "0",
                "--no-plots",
                "--conditions",
            ])
            .arg(conditions)
            .arg("--out")
            .arg(dir.join(out))
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let text = std::fs::read_to_string(dir.join(out).join("summary.json")).unwrap();
        let j: serde_json::Value = serde_json::from_str(&text).unwrap();
        j[0]["position_error_mean_m"].as_f64().unwrap()
    };
    let exact = fly("exact", "exact");
    let lab = fly("lab", "lab");
    assert!(lab.is_finite() && exact.is_finite());
    assert_ne!(lab, exact, "the lab conditions change the flight");
    let bad = hinged_quad()
        .args(["compare", "--conditions", "space"])
        .output()
        .unwrap();
    assert_eq!(bad.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&bad.stderr).contains("unknown conditions `space`"));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn conditions_given_to_a_campaign_replace_its_nominal_ones() {
    let dir = std::env::temp_dir().join(format!(
        "hinged-quad-cli-campaign-conditions-{}",
        std::process::id()
    ));
    let o = hinged_quad()
        .args([
            "compare",
            "--monte-carlo",
            "2",
            "--scenario",
            "figure-eight:2.0",
        ])
        .args(["--conditions", "exact", "--no-plots", "--out"])
        .arg(&dir)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = std::fs::read_to_string(dir.join("campaign.json")).unwrap();
    let j: serde_json::Value = serde_json::from_str(&text).unwrap();
    let c = &j["campaign"]["conditions"];
    assert!(c["timing"]["position_loop_hz"].is_null(), "{c}");
    assert_eq!(c["sensing"]["gyro_bias"], 0.0);
    let _ = std::fs::remove_dir_all(&dir);
}
