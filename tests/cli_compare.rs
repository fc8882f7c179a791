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

/// A small campaign: four draws of two half-second recoveries (one in each of two
/// configurations) under the lab conditions with the default spreads.
const TINY_CAMPAIGN: &str = r#"
name = "tiny"
runs = 4
seed = 5

[[scenario]]
kind = "attitude_recovery"
configuration = "unfolded"
tilt_deg = 20
duration_s = 0.5

[[scenario]]
kind = "attitude_recovery"
configuration = "two_arms_folded_24"
tilt_deg = 20
duration_s = 0.5
"#;

/// A scratch directory for one test, emptied first.
fn scratch(name: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("hinged-quad-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// Flies the tiny campaign (file `campaign.toml` in `dir`) into `dir/out` with `extra`
/// options; asserts success.
fn fly_tiny(dir: &std::path::Path, out: &str, extra: &[&str]) -> std::path::PathBuf {
    let o = hinged_quad()
        .args(["compare", "--no-plots", "--jobs", "2", "--campaign"])
        .arg(dir.join("campaign.toml"))
        .arg("--out")
        .arg(dir.join(out))
        .args(extra)
        .output()
        .unwrap();
    assert!(
        o.status.success(),
        "{extra:?}: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    dir.join(out).join("campaign.json")
}

/// `merge` of `inputs` into `dir/merged` with `extra` options: exit code and stderr.
fn merge(
    dir: &std::path::Path,
    inputs: &[&std::path::Path],
    extra: &[&str],
) -> (Option<i32>, String) {
    let o = hinged_quad()
        .args(["merge", "--no-plots", "--out"])
        .arg(dir.join("merged"))
        .args(extra)
        .args(inputs)
        .output()
        .unwrap();
    (
        o.status.code(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

/// Shards flown with any other vehicle or setting are refused, naming the field (on
/// 299cf6b only the campaign table and the vehicle's name were compared: every one of these
/// merged).
#[test]
fn merge_refuses_shards_flown_with_another_setting_or_vehicle_and_names_the_field() {
    let dir = scratch("merge-settings");
    std::fs::write(dir.join("campaign.toml"), TINY_CAMPAIGN).unwrap();
    // The experimental vehicle's file with a heavier arm, under the same name.
    let shipped = include_str!("../vehicles/experimental.toml");
    assert!(shipped.contains("arm_kg = 0.067"));
    std::fs::write(
        dir.join("heavy.toml"),
        shipped.replace("arm_kg = 0.067", "arm_kg = 0.07"),
    )
    .unwrap();
    let s1 = fly_tiny(&dir, "s1", &["--shard", "1/2"]);
    let s2 = fly_tiny(&dir, "s2", &["--shard", "2/2"]);
    let (code, err) = merge(&dir, &[&s1, &s2], &[]);
    assert_eq!(code, Some(0), "{err}");
    let heavy = dir.join("heavy.toml");
    let heavy = heavy.to_str().unwrap();
    for (options, field) in [
        (
            vec!["--motor-time-constant", "0.03"],
            "fingerprint.settings.simulator.motor_time_constant",
        ),
        (
            vec!["--inertia", "derived"],
            "fingerprint.vehicle.inertia.source",
        ),
        (
            vec!["--no-hinge-sensing"],
            "fingerprint.settings.measured_hinges",
        ),
        (
            vec!["--unfold-collective-share", "0.4"],
            "fingerprint.settings.approach.collective_share",
        ),
        (vec!["--vehicle", heavy], "fingerprint.vehicle.mass.arm_kg"),
        (vec!["--seed", "6"], "campaign.seed"),
    ] {
        let mut flags = vec!["--shard", "2/2"];
        flags.extend(&options);
        let other = fly_tiny(&dir, "other", &flags);
        let (code, err) = merge(&dir, &[&s1, &other], &[]);
        assert_eq!(code, Some(2), "{options:?} merged: {err}");
        assert!(err.contains(field), "{options:?}: {err}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// Edits a `campaign.json` and writes it to `path`.
fn edited(
    from: &std::path::Path,
    path: &std::path::Path,
    edit: impl FnOnce(&mut serde_json::Value),
) -> std::path::PathBuf {
    let mut j: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(from).unwrap()).unwrap();
    edit(&mut j);
    std::fs::write(path, serde_json::to_string_pretty(&j).unwrap()).unwrap();
    path.to_path_buf()
}

/// Tampered shards are refused with what was tampered with (on 299cf6b every edit but the
/// duplicate and the missing draw merged, `runs = 10¹⁵` aborted in an allocation and
/// `runs = 2⁶⁴ − 1` panicked with a capacity overflow).
#[test]
fn merge_refuses_tampered_draws_and_checks_counts_before_allocating() {
    let dir = scratch("merge-tampered");
    std::fs::write(dir.join("campaign.toml"), TINY_CAMPAIGN).unwrap();
    let s1 = fly_tiny(&dir, "s1", &["--shard", "1/2"]);
    let s2 = fly_tiny(&dir, "s2", &["--shard", "2/2"]);
    let t = dir.join("tampered.json");
    type Edit = Box<dyn FnOnce(&mut serde_json::Value)>;
    let cases: Vec<(&str, Edit, &str)> = vec![
        (
            "a drawn parameter",
            Box::new(|j| {
                let p = &mut j["draws"][0]["parameters"]["body_mass"];
                *p = serde_json::json!(p.as_f64().unwrap() + 0.01);
            }),
            "parameters.body_mass",
        ),
        (
            "a renamed scenario",
            Box::new(|j| {
                j["draws"][0]["scenario"] = "attitude_recovery_unfolded_t21".into();
            }),
            "scenario",
        ),
        (
            "a zeroed metric",
            Box::new(|j| {
                j["draws"][0]["results"]["qp_active_set"]["position_error_max_m"] = 0.0.into();
            }),
            "digest",
        ),
        (
            "an extra allocator",
            Box::new(|j| {
                let qp = j["draws"][0]["results"]["qp_active_set"].clone();
                j["draws"][0]["results"]["pinv"] = qp;
            }),
            "allocators",
        ),
        (
            "a draw without results",
            Box::new(|j| j["draws"][1]["results"] = serde_json::json!({})),
            "allocators",
        ),
        (
            "a duplicated draw",
            Box::new(|j| {
                let d = j["draws"][0].clone();
                j["draws"].as_array_mut().unwrap().push(d);
                j["runs"] = 3.into();
            }),
            "draw 1 is in two inputs",
        ),
        (
            "a missing draw",
            Box::new(|j| {
                j["draws"].as_array_mut().unwrap().pop();
                j["runs"] = 1.into();
            }),
            "draw 3 is in no input",
        ),
    ];
    for (what, edit, needle) in cases {
        let bad = edited(&s2, &t, edit);
        let (code, err) = merge(&dir, &[&s1, &bad], &[]);
        assert_eq!(code, Some(2), "{what} merged: {err}");
        assert!(err.contains(needle), "{what}: {err}");
    }
    // A draw moved to the other shard's file: every draw once, but in the wrong shard.
    let moved = std::cell::RefCell::new(None);
    let short = edited(&s2, &dir.join("short.json"), |j| {
        *moved.borrow_mut() = Some(j["draws"].as_array_mut().unwrap().remove(0));
        j["runs"] = 1.into();
    });
    let long = edited(&s1, &dir.join("long.json"), |j| {
        j["draws"]
            .as_array_mut()
            .unwrap()
            .push(moved.take().unwrap());
        j["runs"] = 3.into();
    });
    let (code, err) = merge(&dir, &[&long, &short], &[]);
    assert_eq!(code, Some(2), "a draw in the wrong shard merged: {err}");
    assert!(
        err.contains("holds draw 1, which is not one of its shard's"),
        "{err}"
    );
    // Counts far beyond any campaign are refused naming the field, before any allocation.
    for runs in [
        serde_json::json!(1_000_000_000_000_000u64),
        serde_json::json!(u64::MAX),
    ] {
        let bad = edited(&s2, &t, |j| j["campaign"]["runs"] = runs.clone());
        let (code, err) = merge(&dir, &[&bad], &[]);
        assert_eq!(code, Some(2), "runs = {runs}: {err}");
        assert!(err.contains(&format!("campaign.runs = {runs}")), "{err}");
    }
    let bad = edited(&s2, &t, |j| {
        j["shard"] = serde_json::json!({"index": 2, "count": u64::MAX})
    });
    let (code, err) = merge(&dir, &[&bad], &[]);
    assert_eq!(code, Some(2), "{err}");
    assert!(
        err.contains("more shards than the campaign's 4 draws"),
        "{err}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// What the digests cannot see — a forged metric whose digest was recomputed with this
/// code — `merge --verify K` finds by flying the draws again.
#[test]
fn merge_verify_flies_draws_again_and_refuses_a_forged_metric_with_a_recomputed_digest() {
    use hinged_quad::comparison::campaign::DrawRecord;
    let dir = scratch("merge-verify");
    std::fs::write(dir.join("campaign.toml"), TINY_CAMPAIGN).unwrap();
    let s1 = fly_tiny(&dir, "s1", &["--shard", "1/2"]);
    let s2 = fly_tiny(&dir, "s2", &["--shard", "2/2"]);
    let (code, err) = merge(&dir, &[&s1, &s2], &["--verify", "4"]);
    assert_eq!(code, Some(0), "{err}");
    assert!(err.contains("verified"), "{err}");
    let forged = edited(&s2, &dir.join("forged.json"), |j| {
        let fingerprint = j["fingerprint"]["digest"].as_str().unwrap().to_string();
        let draw = &mut j["draws"][0];
        draw["results"]["qp_active_set"]["position_error_max_m"] = 0.0.into();
        let mut record: DrawRecord = serde_json::from_value(draw.clone()).unwrap();
        record.digest = record.expected_digest(&fingerprint);
        *draw = serde_json::to_value(record).unwrap();
    });
    let (code, err) = merge(&dir, &[&s1, &forged], &[]);
    assert_eq!(
        code,
        Some(0),
        "the digests cannot see a recomputed forgery: {err}"
    );
    let (code, err) = merge(&dir, &[&s1, &forged], &["--verify", "4"]);
    assert_eq!(code, Some(2), "{err}");
    assert!(
        err.contains("draw 1 flown again differs from its record")
            && err.contains("results.qp_active_set.position_error_max_m"),
        "{err}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// Options that do not apply are refused, exit 2, naming the option (on 299cf6b `--bounds`
/// and `--margin` were silently ignored by a campaign, and a setting out of range was
/// found only by the runs: exit 4 after trying them, or flown).
#[test]
fn options_that_do_not_apply_or_are_implausible_are_refused_before_flying() {
    for (args, needle) in [
        (
            vec!["--monte-carlo", "2", "--bounds", "foo"],
            "--bounds does not apply to a campaign",
        ),
        (
            vec!["--monte-carlo", "2", "--margin", "0.01"],
            "--margin does not apply to a campaign",
        ),
        (
            vec!["--monte-carlo", "2", "--unfold-collective-share", "2"],
            "--unfold-collective-share = 2",
        ),
        (
            vec!["--monte-carlo", "2", "--motor-time-constant", "0"],
            "--motor-time-constant = 0",
        ),
        (
            vec!["--monte-carlo", "2", "--motor-time-constant", "5"],
            "--motor-time-constant = 5",
        ),
        (
            vec!["--monte-carlo", "2", "--jobs", "100000"],
            "--jobs = 100000",
        ),
        (
            vec!["--monte-carlo", "1000000000000000"],
            "--monte-carlo 1000000000000000",
        ),
        (
            vec!["--monte-carlo", "18446744073709551615"],
            "--monte-carlo 18446744073709551615",
        ),
        (
            vec!["--monte-carlo", "3", "--shard", "1/4"],
            "--shard 1/4: more shards",
        ),
        (
            vec!["--scenario", "tunnel", "--unfold-collective-share=-1"],
            "--unfold-collective-share = -1",
        ),
        (
            vec!["--scenario", "tunnel", "--margin", "1e9"],
            "--margin = 1000000000",
        ),
        (
            vec!["--scenario", "tunnel", "--seed", "3"],
            "--seed does not apply to the exact conditions",
        ),
        // Values that do not parse: clap names the option.
        (vec!["--monte-carlo", "many"], "--monte-carlo"),
        (
            vec!["--monte-carlo", "18446744073709551616"],
            "--monte-carlo",
        ),
        (vec!["--margin", "x"], "--margin"),
        (vec!["--jobs=-1"], "--jobs"),
    ] {
        let out = hinged_quad().arg("compare").args(&args).output().unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(needle), "{args:?}: {err}");
        assert!(!err.contains("[1/"), "{args:?} flew before refusing: {err}");
    }
}

/// Every run writes its own CSV: names are exact (two eights at ω = 3.001 and 3.004 wrote
/// one `figure_eight_w3.00` file on 299cf6b), two runs that would still share a file are
/// refused before flying, and a tiny margin gets a short exact name (`--margin 1e-300` flew
/// every run and then failed on a 300-character file name).
#[test]
fn every_run_writes_its_own_files_or_the_comparison_is_refused_before_flying() {
    let dir = scratch("compare-names");
    // `compare` with `args` on the scenarios `file` (written to `dir/<name>.toml`), report in
    // `dir/<name>`.
    let compare = |name: &str, file: &str, args: &[&str]| {
        let path = dir.join(format!("{name}.toml"));
        std::fs::write(&path, file).unwrap();
        let o = hinged_quad()
            .arg("compare")
            .args(args)
            .args(["--no-plots", "--scenario-file"])
            .arg(path)
            .arg("--out")
            .arg(dir.join(name))
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr).into_owned();
        (
            o.status.code(),
            String::from_utf8_lossy(&o.stdout).into_owned(),
            err,
        )
    };
    let eight = |omega: f64, cycles: u32| {
        format!("[[scenario]]\nkind = \"figure_eight\"\nomega = {omega}\ncycles = {cycles}\n\n")
    };
    let pinv = ["--allocator", "pinv", "--bounds", "exact", "--margin", "0"];
    let two = eight(4.001, 1) + &eight(4.004, 1);
    let (code, _, err) = compare("close", &two, &pinv);
    assert_eq!(code, Some(0), "{err}");
    let csvs = std::fs::read_dir(dir.join("close/runs")).unwrap().count();
    assert_eq!(csvs, 2, "one CSV per run");
    assert!(dir
        .join("close/runs/figure_eight_w4.001__pinv.csv")
        .is_file());
    // Eights that differ only in their cycles would write one file: refused, nothing flown.
    let (code, _, err) = compare("cycles", &(eight(4.0, 1) + &eight(4.0, 2)), &pinv);
    assert_eq!(code, Some(2), "{err}");
    assert!(
        err.contains("figure_eight_w4.00") && !err.contains("[1/"),
        "{err}"
    );
    // The same across `--scenario` and a scenario file: the ten-cycle eight at 2.75 and the
    // file's one-cycle eight at 2.75.
    let sweep_point = ["--allocator", "pinv", "--scenario", "figure-eight:2.75"];
    let (code, _, err) = compare("short", &eight(2.75, 1), &sweep_point);
    assert_eq!(code, Some(2), "{err}");
    assert!(
        err.contains("would both write runs/figure_eight_w2.75__pinv.csv") && !err.contains("[1/"),
        "{err}"
    );
    // A margin of 1e-300 flies and writes its runs under an exact, short name.
    let tiny = [
        "--allocator",
        "qp-active-set",
        "--bounds",
        "paper",
        "--margin",
        "1e-300",
    ];
    let (code, out, err) = compare("tiny-margin", &eight(4.0, 1), &tiny);
    assert_eq!(code, Some(0), "{err}");
    assert!(dir
        .join("tiny-margin/runs/figure_eight_w4.00__qp_active_set__paper__delta1e-300.csv")
        .is_file());
    assert!(out.contains("qp_active_set paper δ=1e-300"), "{out}");
    let _ = std::fs::remove_dir_all(&dir);
}
