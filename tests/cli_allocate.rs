//! `hinged-quad allocate`: JSON lines in, one JSON line out per request, in order.

use std::io::Write;
use std::process::{Command, Stdio};

use serde_json::Value;

fn allocate(args: &[&str], input: &str) -> (Option<i32>, Vec<Value>, String) {
    let mut child = Command::new(env!("CARGO_BIN_EXE_hinged-quad"))
        .arg("allocate")
        .args(args)
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // A child that refuses its options exits before it reads: its closed pipe is no error.
    match child.stdin.take().unwrap().write_all(input.as_bytes()) {
        Err(e) if e.kind() != std::io::ErrorKind::BrokenPipe => panic!("stdin: {e}"),
        _ => {}
    }
    let out = child.wait_with_output().unwrap();
    let lines = String::from_utf8(out.stdout)
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).expect("every output line is JSON"))
        .collect();
    (
        out.status.code(),
        lines,
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

const REQUESTS: &str = "{\"f_sigma\": 6.12, \"tau\": [0.0, 0.0, 0.0]}\n{\"f_sigma\": 6.12, \"tau\": [0.0, 0.0, 0.2]}\n";

#[test]
fn every_method_answers_every_line_in_order() {
    for method in ["pinv", "hierarchical", "qp-clarabel", "qp-active-set"] {
        let (code, lines, err) = allocate(
            &["--method", method, "--configuration", "unfolded"],
            REQUESTS,
        );
        assert_eq!(code, Some(0), "{method}: {err}");
        assert_eq!(lines.len(), 2, "{method}");
        assert_eq!(lines[0]["status"], "exact", "{method}: {}", lines[0]);
        let u: Vec<f64> = lines[0]["thrusts"]
            .as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_f64().unwrap())
            .collect();
        for x in &u {
            assert!(
                (x - 6.12 / 4.0).abs() < 1e-6,
                "{method}: hover thrusts {u:?}"
            );
        }
        assert_eq!(lines[0]["achieved"].as_array().unwrap().len(), 4);
        assert!(lines[0]["iterations"].as_u64().is_some());
        // 0.2 N m of yaw at hover is beyond the folding bounds (0.0675 N m).
        let status = lines[1]["status"].as_str().unwrap();
        if method == "pinv" {
            assert_ne!(
                lines[1]["folding_violated"], 0,
                "{method}: pinv does not enforce folding bounds"
            );
        } else {
            assert!(
                status.starts_with("reduced(") && status.contains("tau_z"),
                "{method}: {status}"
            );
        }
    }
}

#[test]
fn a_malformed_line_gets_an_error_naming_its_line_and_the_run_goes_on() {
    let input = "{\"f_sigma\": 6.12, \"tau\": [0, 0, 0]}\nnot json\n{\"f_sigma\": 6.12, \"tau\": [0, 0]}\n{\"f_sigma\": 6.12, \"tau\": [0, 0, 0.01]}\n";
    let (code, lines, _) = allocate(
        &[
            "--method",
            "qp-active-set",
            "--configuration",
            "two_arms_folded_24",
        ],
        input,
    );
    assert_eq!(code, Some(3));
    assert_eq!(lines.len(), 4);
    assert!(
        lines[1]["error"].as_str().unwrap().starts_with("line 2:"),
        "{}",
        lines[1]
    );
    assert!(
        lines[2]["error"].as_str().unwrap().contains("tau"),
        "{}",
        lines[2]
    );
    assert_eq!(lines[2]["line"], 3);
    assert!(lines[3]["thrusts"].is_array());
}

#[test]
fn f32_and_options_are_accepted() {
    let (code, lines, err) = allocate(
        &[
            "--method",
            "qp-active-set",
            "--configuration",
            "four_arms_folded",
            "--f32",
            "--weights",
            "1,40,40,10",
            "--regularization",
            "1e-4",
            "--margin",
            "0.001",
        ],
        "{\"f_sigma\": 0, \"tau\": [0.01, 0.0, 0.0]}\n",
    );
    assert_eq!(code, Some(0), "{err}");
    let u: Vec<f64> = lines[0]["thrusts"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect();
    assert!(
        u.iter().all(|x| *x <= 0.0),
        "folded propellers stay reversed: {u:?}"
    );
    // The options took effect: f32 arithmetic (every thrust an f32 value), and the 1 mN m
    // margin makes folding rows active that the default (δ = 0) leaves free.
    assert!(
        u.iter().all(|x| (*x as f32) as f64 == *x),
        "not f32 values: {u:?}"
    );
    let active = |line: &serde_json::Value| -> Vec<String> {
        line["active"]
            .as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_str().unwrap().to_string())
            .collect()
    };
    assert!(
        active(&lines[0]).iter().any(|r| r.starts_with("fold")),
        "{}",
        lines[0]
    );
    let (code, default_lines, err) = allocate(
        &[
            "--method",
            "qp-active-set",
            "--configuration",
            "four_arms_folded",
        ],
        "{\"f_sigma\": 0, \"tau\": [0.01, 0.0, 0.0]}\n",
    );
    assert_eq!(code, Some(0), "{err}");
    assert!(
        !active(&default_lines[0])
            .iter()
            .any(|r| r.starts_with("fold")),
        "{}",
        default_lines[0]
    );
    assert_ne!(lines[0]["thrusts"], default_lines[0]["thrusts"]);
}

#[test]
fn misuse_is_an_error_with_exit_code_2() {
    let (code, _, err) = allocate(
        &[
            "--method",
            "qp-clarabel",
            "--configuration",
            "unfolded",
            "--f32",
        ],
        "",
    );
    assert_eq!(code, Some(2));
    assert!(err.contains("--f32"), "{err}");
    let (code, _, err) = allocate(
        &[
            "--method",
            "qp-active-set",
            "--configuration",
            "unfolded",
            "--weights",
            "1,2,3",
        ],
        "",
    );
    assert_eq!(code, Some(2));
    assert!(err.contains("four"), "{err}");
    let (code, _, err) = allocate(
        &["--method", "qp-active-set", "--configuration", "folded"],
        "",
    );
    assert_eq!(code, Some(2));
    assert!(err.contains("unknown configuration"), "{err}");
    let (code, _, err) = allocate(
        &[
            "--method",
            "qp-active-set",
            "--configuration",
            "unfolded",
            "--regularization=-1",
        ],
        "",
    );
    assert_eq!(code, Some(2));
    assert!(err.contains("regularization"), "{err}");
}

/// A request's `"omega"` (body rate) offsets the exact bound by `c(ω)`: spinning about `z_B`
/// at 5 rad/s each arm needs ≈ 3.6 mN m more holding torque, so less yaw torque is left; with
/// the paper's bound it has no effect. Every enforcing method keeps `G u ⪰ c(ω)`.
#[test]
fn omega_per_request_offsets_the_exact_bound() {
    let input = "{\"f_sigma\": 6.12, \"tau\": [0.0, 0.0, 0.1]}\n\
                 {\"f_sigma\": 6.12, \"tau\": [0.0, 0.0, 0.1], \"omega\": [0.0, 0.0, 5.0]}\n";
    for method in [
        "hierarchical",
        "qp-clarabel",
        "qp-active-set",
        "qp-active-set-f32",
    ] {
        let (code, lines, err) =
            allocate(&["--method", method, "--configuration", "unfolded"], input);
        assert_eq!(code, Some(0), "{method}: {err}");
        let yaw = |l: &Value| l["achieved"][3].as_f64().unwrap();
        let still = yaw(&lines[0]);
        let spinning = yaw(&lines[1]);
        assert!(
            spinning < still - 1e-3,
            "{method}: yaw {spinning} spinning vs {still} still"
        );
        assert!(lines[1]["folding_violated"].as_array().unwrap().is_empty());
        let (_, paper, _) = allocate(
            &[
                "--method",
                method,
                "--configuration",
                "unfolded",
                "--bounds",
                "paper",
            ],
            input,
        );
        // The same request twice (warm start): the same thrusts, to f32 rounding for the
        // f32 solver.
        let tol = if method.ends_with("f32") { 1e-5 } else { 1e-9 };
        let thrusts = |l: &Value| -> Vec<f64> {
            l["thrusts"]
                .as_array()
                .unwrap()
                .iter()
                .map(|x| x.as_f64().unwrap())
                .collect()
        };
        let (a, b) = (thrusts(&paper[0]), thrusts(&paper[1]));
        assert!(
            a.iter().zip(&b).all(|(x, y)| (x - y).abs() < tol),
            "{method}: {a:?} vs {b:?}"
        );
    }
    let (code, lines, _) = allocate(
        &["--method", "qp-active-set", "--configuration", "unfolded"],
        "{\"f_sigma\": 6.12, \"tau\": [0, 0, 0], \"omega\": [0, \"fast\", 0]}\n",
    );
    assert_eq!(code, Some(3));
    assert!(
        lines[0]["error"].as_str().unwrap().contains("omega[1]"),
        "{}",
        lines[0]
    );
}

/// The README's `allocate` example: its input line, run with its options, prints what the
/// README shows, to the digits shown.
#[test]
fn the_readme_allocate_example_prints_what_the_readme_shows() {
    let readme =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/README.md")).unwrap();
    let start = readme
        .find("echo '{\"f_sigma\"")
        .expect("the README's allocate example");
    let block = &readme[start..readme[start..].find("```").unwrap() + start];
    let input = block.split('\'').nth(1).unwrap();
    assert!(
        block.contains("--method qp-active-set --configuration unfolded"),
        "{block}"
    );
    let shown: String = block
        .lines()
        .filter_map(|l| l.trim_start().strip_prefix('#'))
        .map(str::trim)
        .collect();
    let (code, lines, err) = allocate(
        &["--method", "qp-active-set", "--configuration", "unfolded"],
        &format!("{input}\n"),
    );
    assert_eq!(code, Some(0), "{err}");
    let out = &lines[0];
    let array = |key: &str| -> Vec<String> {
        let at = shown.find(&format!("\"{key}\":[")).unwrap() + key.len() + 4;
        let end = at + shown[at..].find(']').unwrap();
        shown[at..end]
            .split(',')
            .map(|s| s.trim().to_string())
            .collect()
    };
    for key in ["achieved", "thrusts"] {
        let got = out[key].as_array().unwrap();
        for (k, text) in array(key).iter().enumerate() {
            let value: f64 = text.parse().unwrap();
            let decimals = text.split('.').nth(1).map_or(0, str::len) as i32;
            let half_unit = 0.5 * 10f64.powi(-decimals) + 1e-12;
            let actual = got[k].as_f64().unwrap();
            assert!(
                (actual - value).abs() <= half_unit,
                "{key}[{k}]: README {text}, output {actual}"
            );
        }
    }
    let active: Vec<String> = array("active")
        .iter()
        .map(|s| s.trim_matches('"').to_string())
        .collect();
    let got: Vec<String> = out["active"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_str().unwrap().to_string())
        .collect();
    assert_eq!(active, got);
    assert!(
        shown.contains(&format!("\"iterations\":{}", out["iterations"])),
        "iterations {}",
        out["iterations"]
    );
    assert!(
        shown.contains(&format!("\"status\":{}", out["status"])),
        "status {}",
        out["status"]
    );
}

/// The QP's options do not apply to the other methods: refused (on 299cf6b they were
/// silently ignored), naming the option, before any line is read.
#[test]
fn qp_options_with_a_method_that_is_not_a_qp_are_refused() {
    for method in ["pinv", "hierarchical"] {
        for option in [["--weights", "1,40,40,10"], ["--regularization", "1e-4"]] {
            let mut args = vec!["--method", method, "--configuration", "unfolded"];
            args.extend(option);
            let (code, lines, err) = allocate(&args, "{\"f_sigma\": 6.12, \"tau\": [0, 0, 0]}\n");
            assert_eq!(code, Some(2), "{args:?}: {err}");
            assert!(
                err.contains(option[0]) && err.contains("does not apply"),
                "{err}"
            );
            assert!(lines.is_empty(), "{args:?} answered: {lines:?}");
        }
    }
}

#[test]
fn an_unreachable_margin_is_refused_naming_it_unless_relaxed_and_then_every_line_says_so() {
    for (option, value, field) in [
        ("--margin", "1", "allocation.folding_margin"),
        ("--idle-margin", "100", "allocation.idle_margin"),
    ] {
        for f32 in [false, true] {
            let mut args = vec![
                "--method",
                "qp-active-set",
                "--configuration",
                "unfolded",
                option,
                value,
            ];
            if f32 {
                args.push("--f32");
            }
            let (code, lines, err) = allocate(&args, REQUESTS);
            assert_eq!(code, Some(2), "{option} {value}: {err}");
            assert!(lines.is_empty());
            assert!(
                err.contains(field) && err.contains(value),
                "{option} {value}: {err}"
            );
            args.push("--relax-unreachable-margins");
            let (code, lines, err) = allocate(&args, REQUESTS);
            assert_eq!(code, Some(5), "{option} {value}: {err}");
            assert_eq!(lines.len(), 2);
            for line in &lines {
                assert_eq!(line["margin_relaxed"], true, "{line}");
            }
            assert!(err.contains("relaxed"), "{err}");
        }
    }
    // A reachable margin: every line says it was not relaxed, exit 0.
    let (code, lines, err) = allocate(
        &[
            "--method",
            "hierarchical",
            "--configuration",
            "unfolded",
            "--margin",
            "0.005",
            "--relax-unreachable-margins",
        ],
        REQUESTS,
    );
    assert_eq!(code, Some(0), "{err}");
    assert!(lines.iter().all(|l| l["margin_relaxed"] == false));
}
