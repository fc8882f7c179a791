//! `hinged-quad certify`: exact certificates of a vehicle's design claims, and their check.

use std::fmt::Write as _;
use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Args, ValueEnum};
use hinged_quad::certificate::checker::{check_design, CheckReport};
use hinged_quad::certificate::design::{certify_design, summary};
use hinged_quad::certificate::exact_model::ExactParams;
use hinged_quad::certificate::rational::{from_text, to_f64};
use hinged_quad::folding_bounds::ForceModel;
use serde_json::Value;

use crate::{vehicle, EXIT_BAD_VEHICLE, EXIT_IO};

/// Exit code when a certificate does not check.
pub const EXIT_NOT_VERIFIED: u8 = 5;

/// Which folding-bound model the claims use (both at ω = 0).
#[derive(Clone, Copy, ValueEnum)]
pub enum Bounds {
    /// The paper's: `a = z_B f_Σ / m_Σ` (`eq:accCE`).
    Paper,
    /// The full thrust vector (the exact locked-arm bound at ω = 0).
    FullThrust,
}

/// Prove, in exact rational arithmetic, a vehicle's hover feasibility and margin, hover
/// authority with and without the folding bounds, the arm-angle conditions and the
/// aggregate-bound finding; or check a certificate file.
#[derive(Args)]
pub struct CertifyArgs {
    /// Vehicle file (TOML); default: the embedded experimental vehicle.
    #[arg(long)]
    vehicle: Option<PathBuf>,
    /// Print one JSON summary document instead of the text summary.
    #[arg(long)]
    json: bool,
    /// Write `certificate.json` (the full certificate) and `summary.txt` into this directory.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Check this certificate file instead (independent checker; nothing is re-solved).
    #[arg(long, conflicts_with_all = ["vehicle", "out"])]
    check: Option<PathBuf>,
    /// Folding-bound model of the claims.
    #[arg(long, value_enum, default_value = "paper")]
    bounds: Bounds,
}

fn decimal(v: &Value) -> String {
    match v.as_str().and_then(from_text) {
        Some(q) => format!("{:.6}", to_f64(&q)),
        None => "—".into(),
    }
}

fn text_summary(s: &Value, report: &CheckReport) -> String {
    let mut out = String::new();
    let _ = writeln!(
        out,
        "Certificate of {} (folding bounds: {}); checker: {} ({} statements{})",
        s["vehicle_name"].as_str().unwrap_or("?"),
        s["force_model"].as_str().unwrap_or("?"),
        if report.verified {
            "VERIFIED"
        } else {
            "NOT VERIFIED"
        },
        report.checked,
        if report.failures.is_empty() {
            String::new()
        } else {
            format!(", {} failures", report.failures.len())
        }
    );
    for f in &report.failures {
        let _ = writeln!(out, "  failed: {f}");
    }
    if let Some(cs) = s["configurations"].as_object() {
        let _ = writeln!(
            out,
            "\n{:<28} {:>8} {:>10} | {:>19} {:>19} {:>19} {:>19}",
            "configuration", "hover", "δ* (N m)", "τ_x (N m)", "τ_y (N m)", "τ_z (N m)", "f_Σ (N)"
        );
        let _ = writeln!(
            out,
            "{:<28} {:>8} {:>10} | {:>19} {:>19} {:>19} {:>19}",
            "", "", "", "box / +folding", "box / +folding", "box / +folding", "box / +folding"
        );
        for (name, c) in cs {
            let feasible = match c["hover_feasible"].as_bool() {
                Some(true) => "feasible",
                Some(false) => "NO",
                None => "no",
            };
            let mut line = format!(
                "{name:<28} {feasible:>8} {:>10} |",
                decimal(&c["hover_margin_n_m"])
            );
            for axis in ["tau_x", "tau_y", "tau_z", "f_sigma"] {
                let a = &c["authority"][axis];
                let _ = write!(
                    line,
                    " {:>9}/{:<9}",
                    decimal(&a["thrust_only"]),
                    decimal(&a["with_folding"])
                );
            }
            let _ = writeln!(out, "{line}");
        }
    }
    if let Some(r) = s["unfolded_yaw_authority_reduction"].as_str() {
        let _ = writeln!(
            out,
            "\nunfolded yaw authority lost to the folding bounds (sec:vehicleAgility): {} (the exact rational is in the JSON)",
            decimal(&Value::String(r.into()))
        );
    }
    if let Some(a) = s["arm_angle"].as_object() {
        for (name, v) in a {
            let _ = writeln!(
                out,
                "arm angle, {name}: eq:armAngleIneq angle {}, thrust {}; eq:armAngleComp within 0.05°: {}",
                v["angle_condition"].as_str().unwrap_or("?"),
                v["thrust_condition"].as_str().unwrap_or("?"),
                v["design_angle"].as_str().unwrap_or("?"),
            );
        }
    }
    let agg = &s["aggregate_bound"];
    let _ = writeln!(
        out,
        "eq:aggregateThrustBound implies the per-arm rows: {}; converse refuted by v = {}",
        if agg["implies_per_arm_rows"].as_bool() == Some(true) {
            "proven"
        } else {
            "not shown"
        },
        agg["converse_counterexample"]
            .as_array()
            .map(|v| format!("({})", v.iter().map(decimal).collect::<Vec<_>>().join(", ")))
            .unwrap_or_else(|| "—".into())
    );
    out
}

fn read_json(path: &PathBuf) -> Result<Value, ExitCode> {
    let text = std::fs::read_to_string(path).map_err(|e| {
        eprintln!("error: cannot read {}: {e}", path.display());
        ExitCode::from(EXIT_IO)
    })?;
    serde_json::from_str(&text).map_err(|e| {
        eprintln!("error: {}: not JSON: {e}", path.display());
        ExitCode::from(EXIT_NOT_VERIFIED)
    })
}

/// Runs `certify`.
pub fn certify(args: &CertifyArgs) -> Result<(), ExitCode> {
    let doc = match &args.check {
        Some(file) => read_json(file)?,
        None => {
            let v = vehicle(args.vehicle.as_ref())?;
            let params = ExactParams::from_params(&v.params).map_err(|e| {
                eprintln!("error: cannot certify this vehicle: {e}");
                ExitCode::from(EXIT_BAD_VEHICLE)
            })?;
            let force = match args.bounds {
                Bounds::Paper => ForceModel::ThrustAlongBodyZ,
                Bounds::FullThrust => ForceModel::FullThrustVector,
            };
            certify_design(&v.name, params, force).map_err(|e| {
                eprintln!("error: {e}");
                ExitCode::from(EXIT_NOT_VERIFIED)
            })?
        }
    };
    let report = check_design(&doc);
    let s = summary(&doc, report.verified);
    let text = text_summary(&s, &report);
    if let Some(dir) = &args.out {
        let write = |name: &str, content: String| {
            std::fs::write(dir.join(name), content).map_err(|e| {
                eprintln!("error: cannot write {}: {e}", dir.join(name).display());
                ExitCode::from(EXIT_IO)
            })
        };
        std::fs::create_dir_all(dir).map_err(|e| {
            eprintln!("error: cannot create {}: {e}", dir.display());
            ExitCode::from(EXIT_IO)
        })?;
        write("certificate.json", format!("{doc:#}\n"))?;
        write("summary.txt", text.clone())?;
    }
    if args.json {
        let mut s = s;
        s["checker"] = serde_json::json!({"checked": report.checked, "failures": report.failures});
        println!("{s:#}");
    } else {
        print!("{text}");
    }
    if report.verified {
        Ok(())
    } else {
        Err(ExitCode::from(EXIT_NOT_VERIFIED))
    }
}
