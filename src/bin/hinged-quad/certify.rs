//! `hinged-quad certify`: exact certificates of a vehicle's design claims, and their check.
//!
//! `certify [--vehicle FILE] [--bounds B] [--out DIR] [--json]` proves the claims and checks
//! the certificate it wrote with the independent checker; `certify --check FILE` checks a
//! certificate file and binds it to a vehicle: `--vehicle V` if given, the embedded vehicle
//! otherwise (a certificate of another vehicle is refused, naming both digests), or none with
//! `--any-vehicle` (then only the digest and name of the vehicle it certifies are printed).

use std::fmt::Write as _;
use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Args, ValueEnum};
use hinged_quad::certificate::checker::{check_certificate_text, read_certificate_file};
use hinged_quad::certificate::claims::{Axis, Claim};
use hinged_quad::certificate::design::{certify_design, force_model_name};
use hinged_quad::certificate::document::{CheckError, Failure};
use hinged_quad::certificate::exact_model::ExactParams;
use hinged_quad::certificate::rational::{to_f64, Q};
use hinged_quad::certificate::report::Report;
use hinged_quad::folding_bounds::ForceModel;
use num_traits::Signed;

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
    /// Vehicle file (TOML); default: the embedded experimental vehicle. With `--check`: the
    /// vehicle the certificate must be of (default: the embedded vehicle).
    #[arg(long)]
    vehicle: Option<PathBuf>,
    /// Print one JSON summary document instead of the text summary.
    #[arg(long)]
    json: bool,
    /// Write `certificate.json` (the full certificate) and `summary.txt` into this directory.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Check this certificate file instead (independent checker; nothing is re-solved).
    #[arg(long, conflicts_with_all = ["out", "bounds"])]
    check: Option<PathBuf>,
    /// With `--check`: accept a certificate of any vehicle (it still must check); its digest
    /// and name are printed.
    #[arg(long, requires = "check", conflicts_with = "vehicle")]
    any_vehicle: bool,
    /// Folding-bound model of the claims (default: paper).
    #[arg(long, value_enum)]
    bounds: Option<Bounds>,
}

fn decimal(q: Option<&Q>) -> String {
    q.map_or_else(|| "—".into(), |q| format!("{:.6}", to_f64(q)))
}

fn text_summary(r: &Report, binding: &str) -> String {
    let mut out = String::new();
    let _ = writeln!(
        out,
        "Certificate of {} (folding bounds: {}); checker: VERIFIED ({} statements)",
        r.vehicle_name,
        force_model_name(r.force_model),
        r.statements,
    );
    let _ = writeln!(out, "vehicle digest {}, {binding}", r.vehicle_digest);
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
    let mut configs: Vec<_> = r.configurations.iter().collect();
    configs.sort_by_key(|c| c.configuration.name());
    for c in configs {
        let margin = c.value(Claim::HoverMargin);
        let feasible = if margin.is_some_and(|q| !q.is_negative()) {
            "feasible"
        } else {
            "no"
        };
        let mut line = format!(
            "{:<28} {feasible:>8} {:>10} |",
            c.configuration.name(),
            decimal(margin)
        );
        for axis in Axis::ALL {
            let v = |with_folding| {
                decimal(c.value(Claim::Authority {
                    axis,
                    positive: true,
                    with_folding,
                }))
            };
            let _ = write!(line, " {:>9}/{:<9}", v(false), v(true));
        }
        let _ = writeln!(out, "{line}");
    }
    if let Some(red) = r.unfolded_yaw_authority_reduction() {
        let _ = writeln!(
            out,
            "\nunfolded yaw authority lost to the folding bounds (sec:vehicleAgility): {} (the exact rational is in the JSON)",
            decimal(Some(&red))
        );
    }
    for (cfg, s) in &r.arm_angle {
        let _ = writeln!(
            out,
            "arm angle, {}: eq:armAngleIneq angle {}, thrust {}; eq:armAngleComp within 0.05°: {}",
            cfg.name(),
            s.angle_condition.name(),
            s.thrust_condition.name(),
            s.design_angle.name(),
        );
    }
    if let Some(a) = &r.aggregate {
        let _ = writeln!(
            out,
            "eq:aggregateThrustBound implies the per-arm rows: {}; converse refuted by v = {}",
            if a.implies_per_arm_rows {
                "proven"
            } else {
                "not shown"
            },
            a.converse_counterexample
                .as_ref()
                .map(|v| format!(
                    "({})",
                    v.iter()
                        .map(|q| decimal(Some(q)))
                        .collect::<Vec<_>>()
                        .join(", ")
                ))
                .unwrap_or_else(|| "—".into())
        );
    }
    out
}

/// Prints a refusal (stdout: every reason; stderr: the first) and gives the exit code.
fn refused(what: &str, failures: &[Failure], json: bool) -> ExitCode {
    if json {
        let list: Vec<_> = failures
            .iter()
            .map(|f| serde_json::json!({"path": f.path, "value": f.value, "reason": f.reason}))
            .collect();
        println!(
            "{:#}",
            serde_json::json!({"verified": false, "failures": list})
        );
    } else {
        println!(
            "Certificate {what}: NOT VERIFIED ({} reasons)",
            failures.len()
        );
        for f in failures {
            println!("  refused: {f}");
        }
    }
    if let Some(first) = failures.first() {
        eprintln!("error: {what}: certificate refused: {first}");
    }
    ExitCode::from(EXIT_NOT_VERIFIED)
}

fn exact_params(path: Option<&PathBuf>) -> Result<(String, ExactParams), ExitCode> {
    let v = vehicle(path)?;
    // A certificate of a vehicle whose measured inertias its own parts contradict would
    // certify claims about a model the vehicle is not (unless the file says to trust them).
    if let Some(f) = v.untrusted_inertia_findings().first() {
        eprintln!(
            "error: cannot certify this vehicle: inertia finding ({}): {f}; set \
             inertia.trust_measured = true in the vehicle file to certify the measured values",
            f.configuration
        );
        return Err(ExitCode::from(EXIT_BAD_VEHICLE));
    }
    let params = ExactParams::from_params(&v.params).map_err(|e| {
        eprintln!("error: cannot certify this vehicle: {e}");
        ExitCode::from(EXIT_BAD_VEHICLE)
    })?;
    Ok((v.name, params))
}

/// Runs `certify`.
pub fn certify(args: &CertifyArgs) -> Result<(), ExitCode> {
    let (what, bytes, binding_params, binding) = match &args.check {
        Some(file) => {
            let what = file.display().to_string();
            let bytes = read_certificate_file(file).map_err(|e| match e {
                CheckError::Unreadable(why) => {
                    eprintln!("error: cannot read {why}");
                    ExitCode::from(EXIT_IO)
                }
                CheckError::Refused(f) => refused(&what, &f, args.json),
            })?;
            let (params, binding) = if args.any_vehicle {
                (None, "not bound to a vehicle (--any-vehicle)".to_string())
            } else {
                let name = args.vehicle.as_ref().map_or_else(
                    || "the embedded vehicle".into(),
                    |p| p.display().to_string(),
                );
                let (_, p) = exact_params(args.vehicle.as_ref())?;
                (Some((p, name.clone())), format!("bound to {name}"))
            };
            (what, bytes, params, binding)
        }
        None => {
            let (name, params) = exact_params(args.vehicle.as_ref())?;
            let force = match args.bounds.unwrap_or(Bounds::Paper) {
                Bounds::Paper => ForceModel::ThrustAlongBodyZ,
                Bounds::FullThrust => ForceModel::FullThrustVector,
            };
            let doc = certify_design(&name, params.clone(), force).map_err(|e| {
                eprintln!("error: cannot certify this vehicle: {e}");
                ExitCode::from(EXIT_NOT_VERIFIED)
            })?;
            let file = args.vehicle.as_ref().map_or_else(
                || "the embedded vehicle".to_string(),
                |p| p.display().to_string(),
            );
            let binding = format!("bound to {file}");
            (
                "just produced".to_string(),
                format!("{doc:#}\n").into_bytes(),
                Some((params, file)),
                binding,
            )
        }
    };
    let report = match check_certificate_text(&bytes) {
        Ok(r) => r,
        Err(CheckError::Refused(f)) => return Err(refused(&what, &f, args.json)),
        Err(CheckError::Unreadable(why)) => {
            eprintln!("error: cannot read {why}");
            return Err(ExitCode::from(EXIT_IO));
        }
    };
    if let Some((params, name)) = &binding_params {
        if let Err(f) = report.bound_to(params, name) {
            return Err(refused(&what, &[f], args.json));
        }
    }
    let text = text_summary(&report, &binding);
    if let Some(dir) = &args.out {
        std::fs::create_dir_all(dir).map_err(|e| {
            eprintln!("error: cannot create {}: {e}", dir.display());
            ExitCode::from(EXIT_IO)
        })?;
        for (name, content) in [
            ("certificate.json", &bytes),
            ("summary.txt", &text.clone().into_bytes()),
        ] {
            std::fs::write(dir.join(name), content).map_err(|e| {
                eprintln!("error: cannot write {}: {e}", dir.join(name).display());
                ExitCode::from(EXIT_IO)
            })?;
        }
    }
    if args.json {
        let mut s = report.summary_json();
        s["bound_to"] = serde_json::Value::String(binding);
        println!("{s:#}");
    } else {
        print!("{text}");
    }
    Ok(())
}
