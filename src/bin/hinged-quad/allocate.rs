//! `hinged-quad allocate`: JSON lines in, one answer per line out.

use std::io::{BufRead, Write};
use std::path::PathBuf;
use std::process::ExitCode;

use clap::Args;
use hinged_quad::allocation::{
    method, Allocation, AllocationProblem, AllocationSettings, Allocator, AnyAllocator, ArmSet,
    FoldingOffsets, Method, QpSettings,
};
use hinged_quad::request_line::parse_request_line;
use hinged_quad::scalar::{to_f64, Real};
use hinged_quad::{Configuration, FoldingBoundSettings, FoldingBounds, VehicleModel};
use nalgebra::Vector4;

use crate::{vehicle, EXIT_BAD_VEHICLE, EXIT_IO, EXIT_MALFORMED_LINE, EXIT_USAGE};

/// Every line was answered, with the margins relaxed (`--relax-unreachable-margins`).
const EXIT_MARGINS_RELAXED: u8 = 5;

/// Allocate thrusts for requests read as JSON lines on stdin
/// (`{"f_sigma": N, "tau": [x, y, z]}`, optionally `"omega": [x, y, z]`: the body rate in rad/s,
/// frame B, for the exact bound's `c(ω)`), one JSON line out per request.
#[derive(Args)]
pub struct AllocateArgs {
    /// The allocator: pinv, hierarchical, qp-active-set, qp-active-set-f32 (the f32 solver
    /// behind the f64 interface), qp-clarabel.
    #[arg(long, value_parser = parse_method)]
    method: Method,
    /// The configuration.
    #[arg(long, value_parser = parse_configuration)]
    configuration: Configuration,
    /// Vehicle file (TOML); default: the embedded experimental vehicle.
    #[arg(long)]
    vehicle: Option<PathBuf>,
    /// QP priority weights s_f,s_x,s_y,s_z (default 1,40,40,10); QP methods only.
    #[arg(long, value_parser = parse_weights)]
    weights: Option<[f64; 4]>,
    /// QP regularisation λ > 0 (default 1e-9; 1e-4 with four arms folded); QP methods only.
    #[arg(long)]
    regularization: Option<f64>,
    /// Folding margin δ ≥ 0, N m: every hinge holds at least this torque (default 0).
    #[arg(long, default_value_t = 0.0)]
    margin: f64,
    /// Idle margin ≥ 0, N: no propeller comes closer than this to zero thrust.
    #[arg(long, default_value_t = 0.0)]
    idle_margin: f64,
    /// Fly margins that no zero-torque thrusts can meet relaxed to 0 instead of refusing
    /// them (exit 2, naming the margin): every answer then says "margin_relaxed": true, and
    /// the command exits 5 at the end.
    #[arg(long)]
    relax_unreachable_margins: bool,
    /// Compute in single precision (the flight controller's arithmetic).
    #[arg(long)]
    f32: bool,
    /// Folding bounds: exact (the locked-arm bound, `G u ⪰ c(ω) + δ` with a request's
    /// "omega"; the full thrust vector in `G`) or paper (`G u ⪰ δ`, "omega" ignored).
    #[arg(long, default_value = "exact", value_parser = parse_bounds)]
    bounds: FoldingBoundSettings,
}

fn parse_bounds(s: &str) -> Result<FoldingBoundSettings, String> {
    match s {
        "exact" => Ok(FoldingBoundSettings::EXACT),
        "paper" => Ok(FoldingBoundSettings::PAPER),
        other => Err(format!("unknown bound {other:?}; expected exact or paper")),
    }
}

fn parse_method(s: &str) -> Result<Method, String> {
    Method::parse(s).map_err(|e| format!("{s:?}: {e}"))
}

fn parse_configuration(s: &str) -> Result<Configuration, String> {
    Configuration::from_name(s).ok_or_else(|| {
        let names: Vec<&str> = Configuration::ALL.iter().map(|c| c.name()).collect();
        format!(
            "unknown configuration {s:?}; expected one of {}",
            names.join(", ")
        )
    })
}

fn parse_weights(s: &str) -> Result<[f64; 4], String> {
    let parts: Vec<&str> = s.split(',').collect();
    if parts.len() != 4 {
        return Err(format!(
            "expected four comma-separated weights s_f,s_x,s_y,s_z, got {s:?}"
        ));
    }
    let mut w = [0.0; 4];
    for (k, p) in parts.iter().enumerate() {
        w[k] = p
            .trim()
            .parse()
            .map_err(|_| format!("weight {} = {p:?} is not a number", k + 1))?;
    }
    Ok(w)
}

/// Runs `allocate`.
pub fn allocate(args: &AllocateArgs) -> Result<(), ExitCode> {
    let qp = matches!(
        args.method,
        Method::QpActiveSet | Method::QpActiveSetF32 | Method::QpClarabel
    );
    for (given, option) in [
        (args.weights.is_some(), "--weights"),
        (args.regularization.is_some(), "--regularization"),
    ] {
        if given && !qp {
            eprintln!(
                "error: {option} does not apply to --method {}: it sets the QP (qp-active-set, qp-active-set-f32, qp-clarabel)",
                args.method
            );
            return Err(ExitCode::from(EXIT_USAGE));
        }
    }
    let v = vehicle(args.vehicle.as_ref())?;
    allocate_command(&v, args, args.f32)
}

fn arms(set: ArmSet) -> Vec<usize> {
    set.iter().map(|i| i + 1).collect()
}

fn answer<T: Real>(a: &Allocation<T>) -> serde_json::Value {
    let v = |x: &Vector4<T>| (0..4).map(|k| to_f64(x[k])).collect::<Vec<f64>>();
    serde_json::json!({
        "thrusts": v(&a.thrusts),
        "achieved": v(&a.achieved),
        "shortfall": v(&a.shortfall),
        "status": a.status.to_string(),
        "termination": a.termination.label(),
        "iterations": a.iterations,
        "active": a.active.iter().map(hinged_quad::allocation::ConstraintSet::name).collect::<Vec<_>>(),
        "margin_relaxed": a.margin_relaxed,
        "holding_shortfall_nm": to_f64(a.holding_shortfall),
        "folding_violated": arms(a.folding_violated),
        "clipped": arms(a.clipped()),
    })
}

/// Answers every stdin line; returns whether every line was well formed. A line that is not
/// UTF-8 is a malformed line like any other (answered with an error, the rest goes on).
fn serve<T: Real>(
    alloc: &mut dyn Allocator<T>,
    bounds: &FoldingBounds<T>,
) -> Result<bool, ExitCode> {
    let stdin = std::io::stdin();
    let mut out = std::io::BufWriter::new(std::io::stdout().lock());
    let mut all_ok = true;
    for (n, bytes) in stdin.lock().split(b'\n').enumerate() {
        let bytes = bytes.map_err(|e| {
            eprintln!("error: reading stdin: {e}");
            ExitCode::from(EXIT_IO)
        })?;
        let parsed = std::str::from_utf8(&bytes)
            .map_err(|e| format!("not UTF-8 ({e})"))
            .map(|line| line.trim_end_matches('\r').to_string());
        if parsed.as_ref().is_ok_and(|l| l.trim().is_empty()) {
            continue;
        }
        let reply = match parsed.and_then(|line| parse_request_line(&line)) {
            Ok(r) => {
                let omega = r.omega.map(|x| hinged_quad::scalar::c::<T>(x));
                let offsets = FoldingOffsets::new(bounds.offsets(&omega));
                let wrench = r.wrench.map(|x| hinged_quad::scalar::c::<T>(x));
                answer(&alloc.allocate_with(&wrench, &offsets))
            }
            Err(e) => {
                all_ok = false;
                serde_json::json!({ "error": format!("line {}: {e}", n + 1), "line": n + 1 })
            }
        };
        writeln!(out, "{reply}").map_err(|_| ExitCode::from(EXIT_IO))?;
    }
    out.flush().map_err(|_| ExitCode::from(EXIT_IO))?;
    Ok(all_ok)
}

/// The QP settings: recommended for the configuration, with the command line's overrides.
fn qp_settings<T: Real>(o: &AllocateArgs) -> QpSettings<T> {
    let mut qp = QpSettings::<T>::recommended(o.configuration);
    if let Some(w) = o.weights {
        qp.weights = Vector4::from(w).map(|x| hinged_quad::scalar::c::<T>(x));
    }
    if let Some(l) = o.regularization {
        qp.regularization = hinged_quad::scalar::c::<T>(l);
    }
    qp
}

/// The configuration's folding bounds (for `c(ω)`).
fn folding_bounds<T: Real>(
    model: &VehicleModel<T>,
    configuration: Configuration,
) -> Result<FoldingBounds<T>, ExitCode> {
    model
        .configuration(configuration)
        .map(|m| m.folding_bounds)
        .ok_or_else(|| {
            eprintln!("error: the vehicle has no configuration {configuration} (no [payload])");
            ExitCode::from(EXIT_BAD_VEHICLE)
        })
}

fn allocate_command(
    v: &hinged_quad::vehicle_file::Vehicle,
    o: &AllocateArgs,
    single: bool,
) -> Result<(), ExitCode> {
    let bad = |e: hinged_quad::ModelError| {
        eprintln!("error: invalid vehicle: {e}");
        ExitCode::from(EXIT_BAD_VEHICLE)
    };
    let misuse = |e: hinged_quad::allocation::AllocationError| {
        eprintln!("error: {e}");
        ExitCode::from(match e {
            hinged_quad::allocation::AllocationError::UnreachableMargin { .. } => EXIT_USAGE,
            _ => EXIT_BAD_VEHICLE,
        })
    };
    let warn_relaxed = |relaxed: bool| {
        if relaxed {
            eprintln!(
                "warning: the margins cannot be met at zero torque in {}; relaxed to 0 \
                 (every answer says \"margin_relaxed\": true; exit code {EXIT_MARGINS_RELAXED})",
                o.configuration
            );
        }
        relaxed
    };
    let (ok, relaxed) = if single {
        if matches!(o.method, Method::QpClarabel | Method::QpActiveSetF32) {
            eprintln!(
                "error: --f32 is not available with {} (use qp-active-set --f32, or qp-active-set-f32)",
                o.method
            );
            return Err(ExitCode::from(EXIT_USAGE));
        }
        let model = VehicleModel::<f32>::with_settings(v.params.cast(), o.bounds).map_err(bad)?;
        let settings = AllocationSettings {
            idle_margin: o.idle_margin as f32,
            folding_margin: o.margin as f32,
            relax_unreachable_margins: o.relax_unreachable_margins,
        };
        let problem = AllocationProblem::new(&model, o.configuration, &settings).map_err(misuse)?;
        let relaxed = warn_relaxed(problem.margin_relaxed);
        let mut a = AnyAllocator::new(o.method, problem, qp_settings::<f32>(o)).map_err(misuse)?;
        (
            serve(&mut a, &folding_bounds(&model, o.configuration)?)?,
            relaxed,
        )
    } else {
        let model = VehicleModel::with_settings(v.params, o.bounds).map_err(bad)?;
        let settings = AllocationSettings {
            idle_margin: o.idle_margin,
            folding_margin: o.margin,
            relax_unreachable_margins: o.relax_unreachable_margins,
        };
        let mut a = method::boxed(
            o.method,
            &model,
            o.configuration,
            &settings,
            qp_settings::<f64>(o),
        )
        .map_err(misuse)?;
        let relaxed = warn_relaxed(a.problem().margin_relaxed);
        (
            serve(&mut *a, &folding_bounds(&model, o.configuration)?)?,
            relaxed,
        )
    };
    match (ok, relaxed) {
        (false, _) => Err(ExitCode::from(EXIT_MALFORMED_LINE)),
        (true, true) => Err(ExitCode::from(EXIT_MARGINS_RELAXED)),
        (true, false) => Ok(()),
    }
}
