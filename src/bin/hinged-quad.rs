//! `hinged-quad`: the command-line front end of the hinged-quad library.

use std::path::PathBuf;
use std::process::ExitCode;

use std::io::{BufRead, Write};

use clap::{Parser, Subcommand, ValueEnum};
use hinged_quad::allocation::{
    ActiveSetAllocator, Allocation, AllocationProblem, AllocationSettings, Allocator,
    ClarabelAllocator, HierarchicalAllocator, PseudoinverseAllocator, QpSettings,
};
use hinged_quad::analysis::{analyze, plot::feasible_sets_svg};
use hinged_quad::scalar::{to_f64, Real};
use hinged_quad::vehicle_file::{load_vehicle, Vehicle};
use hinged_quad::{Configuration, VehicleModel};
use nalgebra::Vector4;

#[derive(Parser)]
#[command(
    name = "hinged-quad",
    version,
    about = "Model, allocation and control of a quadcopter with free hinges"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Mixers, folding bounds, hover agility and arm-angle conditions of a vehicle.
    Analyze {
        /// Vehicle file (TOML); default: the embedded experimental vehicle.
        #[arg(long)]
        vehicle: Option<PathBuf>,
        /// Print one JSON document instead of the text report.
        #[arg(long)]
        json: bool,
        /// Write the feasible sets of fig:feasInputs as an SVG to this file.
        #[arg(long)]
        plot: Option<PathBuf>,
    },
    /// LQR attitude gains K (τ = −K x) of every configuration.
    Gains {
        /// Vehicle file (TOML); default: the embedded experimental vehicle.
        #[arg(long)]
        vehicle: Option<PathBuf>,
        /// Print one JSON document.
        #[arg(long)]
        json: bool,
        /// Print the Rust module that carries the gains into the no_std core.
        #[arg(long, conflicts_with = "json")]
        rust: bool,
    },
    /// Allocate thrusts for requests read as JSON lines on stdin
    /// (`{"f_sigma": N, "tau": [x, y, z]}`), one JSON line out per request.
    Allocate {
        /// The allocator.
        #[arg(long, value_enum)]
        method: Method,
        /// The configuration.
        #[arg(long, value_parser = parse_configuration)]
        configuration: Configuration,
        /// Vehicle file (TOML); default: the embedded experimental vehicle.
        #[arg(long)]
        vehicle: Option<PathBuf>,
        /// QP priority weights s_f,s_x,s_y,s_z (default 1,40,40,10).
        #[arg(long, value_parser = parse_weights)]
        weights: Option<[f64; 4]>,
        /// QP regularisation λ > 0 (default 1e-9; 1e-4 with four arms folded).
        #[arg(long)]
        regularization: Option<f64>,
        /// Folding margin δ ≥ 0, N m: every hinge holds at least this torque (default 0).
        #[arg(long, default_value_t = 0.0)]
        margin: f64,
        /// Idle margin ≥ 0, N: no propeller comes closer than this to zero thrust.
        #[arg(long, default_value_t = 0.0)]
        idle_margin: f64,
        /// Compute in single precision (the flight controller's arithmetic).
        #[arg(long)]
        f32: bool,
    },
}

/// Allocation methods of `allocate`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
enum Method {
    /// Pseudoinverse with clipping.
    Pinv,
    /// The paper's hierarchical clamp, generalised.
    Hierarchical,
    /// The QP solved by Clarabel (f64 only).
    QpClarabel,
    /// The QP solved by the no_std active-set solver.
    QpActiveSet,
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

/// Exit code for a vehicle file that cannot be used.
const EXIT_BAD_VEHICLE: u8 = 2;
/// Exit code for an output that cannot be written.
const EXIT_IO: u8 = 1;
/// Exit code of `allocate` when some input line was malformed (every other line answered).
const EXIT_MALFORMED_LINE: u8 = 3;

fn vehicle(path: Option<&PathBuf>) -> Result<Vehicle, ExitCode> {
    match path {
        None => Ok(Vehicle::experimental()),
        Some(p) => load_vehicle(p).map_err(|e| {
            eprintln!("error: {}: {e}", p.display());
            ExitCode::from(EXIT_BAD_VEHICLE)
        }),
    }
}

/// The vehicle and its model, or the exit code after the error has been printed.
fn vehicle_and_model(path: Option<&PathBuf>) -> Result<(Vehicle, VehicleModel<f64>), ExitCode> {
    let v = vehicle(path)?;
    let model = v.model().map_err(|e| {
        eprintln!("error: invalid vehicle: {e}");
        ExitCode::from(EXIT_BAD_VEHICLE)
    })?;
    Ok((v, model))
}

fn run(cli: Cli) -> Result<(), ExitCode> {
    match cli.command {
        Command::Analyze {
            vehicle: path,
            json,
            plot,
        } => {
            let (v, model) = vehicle_and_model(path.as_ref())?;
            let report = analyze(&v.name, &model);
            if let Some(file) = plot {
                let Some(sets) = report
                    .agility
                    .as_ref()
                    .and_then(|a| a.feasible_sets.as_ref())
                else {
                    eprintln!("error: no feasible sets to plot (unfolded mixer unavailable)");
                    return Err(ExitCode::from(EXIT_IO));
                };
                let title = format!("{}: feasible (f_Σ, τ_z) at τ_x = τ_y = 0, unfolded", v.name);
                std::fs::write(&file, feasible_sets_svg(sets, &title)).map_err(|e| {
                    eprintln!("error: cannot write {}: {e}", file.display());
                    ExitCode::from(EXIT_IO)
                })?;
            }
            if json {
                match serde_json::to_string_pretty(&report) {
                    Ok(s) => println!("{s}"),
                    Err(e) => {
                        eprintln!("error: cannot serialise the report: {e}");
                        return Err(ExitCode::from(EXIT_IO));
                    }
                }
            } else {
                print!("{}", report.to_text());
            }
            Ok(())
        }
        Command::Gains {
            vehicle: path,
            json,
            rust,
        } => {
            let (v, model) = vehicle_and_model(path.as_ref())?;
            let gains = hinged_quad::lqr::all_attitude_gains(&model).map_err(|(cfg, e)| {
                eprintln!("error: configuration {cfg}: {e}");
                ExitCode::from(EXIT_BAD_VEHICLE)
            })?;
            if rust {
                print!("{}", hinged_quad::lqr::gains_module(&v.name, &gains));
            } else if json {
                let mut cfgs = serde_json::Map::new();
                for g in &gains {
                    cfgs.insert(
                        g.configuration.name().to_string(),
                        serde_json::json!({
                            "K": g.k,
                            "Q_diagonal": g.q_diagonal,
                            "R_tau": g.r_tau,
                            "riccati_relative_residual": g.solution.relative_residual,
                            "closed_loop_eigenvalues": g.solution.closed_loop_eigenvalues,
                        }),
                    );
                }
                println!(
                    "{}",
                    serde_json::json!({ "vehicle": v.name, "configurations": cfgs })
                );
            } else {
                println!(
                    "Attitude LQR gains of {} (τ = −K x, x = (φ_e, θ_e, ψ_e, ω_x, ω_y, ω_z))",
                    v.name
                );
                for g in &gains {
                    println!(
                        "\n== {} ==  (Riccati residual {:.1e})",
                        g.configuration, g.solution.relative_residual
                    );
                    for row in g.k {
                        let cells: Vec<String> = row.iter().map(|x| format!("{x:>10.4}")).collect();
                        println!("  [{} ]", cells.join(""));
                    }
                }
            }
            Ok(())
        }
        Command::Allocate {
            method,
            configuration,
            vehicle: path,
            weights,
            regularization,
            margin,
            idle_margin,
            f32,
        } => {
            let v = vehicle(path.as_ref())?;
            let o = AllocateOptions {
                method,
                configuration,
                weights,
                regularization,
                margin,
                idle_margin,
            };
            allocate_command(&v, &o, f32)
        }
    }
}

/// One request line: `{"f_sigma": N, "tau": [x, y, z]}`.
fn parse_request(line: &str) -> Result<Vector4<f64>, String> {
    let v: serde_json::Value = serde_json::from_str(line).map_err(|e| format!("not JSON: {e}"))?;
    let obj = v
        .as_object()
        .ok_or("expected an object {\"f_sigma\": .., \"tau\": [x, y, z]}")?;
    for key in obj.keys() {
        if key != "f_sigma" && key != "tau" {
            return Err(format!("unknown field {key:?}"));
        }
    }
    let f = obj.get("f_sigma").ok_or("missing field \"f_sigma\"")?;
    let f = f
        .as_f64()
        .ok_or_else(|| format!("f_sigma = {f}: not a number"))?;
    let tau = obj.get("tau").ok_or("missing field \"tau\"")?;
    let tau = tau
        .as_array()
        .filter(|a| a.len() == 3)
        .ok_or_else(|| format!("tau = {tau}: expected [x, y, z]"))?;
    let mut out = Vector4::new(f, 0.0, 0.0, 0.0);
    for k in 0..3 {
        out[k + 1] = tau[k]
            .as_f64()
            .ok_or_else(|| format!("tau[{k}] = {}: not a number", tau[k]))?;
    }
    Ok(out)
}

fn answer<T: Real>(a: &Allocation<T>) -> serde_json::Value {
    let v = |x: &Vector4<T>| (0..4).map(|k| to_f64(x[k])).collect::<Vec<f64>>();
    serde_json::json!({
        "thrusts": v(&a.thrusts),
        "achieved": v(&a.achieved),
        "status": a.status.label(),
        "iterations": a.iterations,
        "active": a.active.iter().map(hinged_quad::allocation::ConstraintSet::name).collect::<Vec<_>>(),
        "margin_relaxed": a.margin_relaxed,
        "folding_violated": a.folding_violated,
        "clipped": a.clipped,
    })
}

/// Answers every stdin line; returns whether every line was well formed.
fn serve<T: Real>(alloc: &mut dyn Allocator<T>) -> Result<bool, ExitCode> {
    let stdin = std::io::stdin();
    let mut out = std::io::BufWriter::new(std::io::stdout().lock());
    let mut all_ok = true;
    for (n, line) in stdin.lock().lines().enumerate() {
        let line = line.map_err(|e| {
            eprintln!("error: reading stdin: {e}");
            ExitCode::from(EXIT_IO)
        })?;
        if line.trim().is_empty() {
            continue;
        }
        let reply = match parse_request(&line) {
            Ok(v) => answer(&alloc.allocate(&v.map(|x| hinged_quad::scalar::c::<T>(x)))),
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

struct AllocateOptions {
    method: Method,
    configuration: Configuration,
    weights: Option<[f64; 4]>,
    regularization: Option<f64>,
    margin: f64,
    idle_margin: f64,
}

/// The QP settings: recommended for the configuration, with the command line's overrides.
fn qp_settings<T: Real>(o: &AllocateOptions) -> QpSettings<T> {
    let mut qp = QpSettings::<T>::recommended(o.configuration);
    if let Some(w) = o.weights {
        qp.weights = Vector4::from(w).map(|x| hinged_quad::scalar::c::<T>(x));
    }
    if let Some(l) = o.regularization {
        qp.regularization = hinged_quad::scalar::c::<T>(l);
    }
    qp
}

fn build_and_serve<T: Real>(
    model: &VehicleModel<T>,
    o: &AllocateOptions,
) -> Result<bool, ExitCode> {
    let misuse = |e: hinged_quad::allocation::AllocationError| {
        eprintln!("error: {e}");
        ExitCode::from(EXIT_BAD_VEHICLE)
    };
    let settings = AllocationSettings {
        idle_margin: hinged_quad::scalar::c::<T>(o.idle_margin),
        folding_margin: hinged_quad::scalar::c::<T>(o.margin),
    };
    let problem = AllocationProblem::new(model, o.configuration, &settings).map_err(misuse)?;
    if problem.margin_relaxed {
        eprintln!(
            "warning: the margins cannot be met at zero torque in {}; relaxed to 0",
            o.configuration
        );
    }
    let qp = qp_settings::<T>(o);
    match o.method {
        Method::Pinv => serve(&mut PseudoinverseAllocator::new(problem)),
        Method::Hierarchical => serve(&mut HierarchicalAllocator::new(problem)),
        Method::QpActiveSet => serve(&mut ActiveSetAllocator::new(problem, qp).map_err(misuse)?),
        Method::QpClarabel => unreachable!("handled by the f64 path"),
    }
}

fn allocate_command(v: &Vehicle, o: &AllocateOptions, single: bool) -> Result<(), ExitCode> {
    let bad = |e: hinged_quad::ModelError| {
        eprintln!("error: invalid vehicle: {e}");
        ExitCode::from(EXIT_BAD_VEHICLE)
    };
    let ok = if o.method == Method::QpClarabel {
        if single {
            eprintln!("error: --f32 is not available with qp-clarabel (Clarabel computes in f64)");
            return Err(ExitCode::from(EXIT_BAD_VEHICLE));
        }
        let model = v.model().map_err(bad)?;
        let settings = AllocationSettings {
            idle_margin: o.idle_margin,
            folding_margin: o.margin,
        };
        let misuse = |e: hinged_quad::allocation::AllocationError| {
            eprintln!("error: {e}");
            ExitCode::from(EXIT_BAD_VEHICLE)
        };
        let problem = AllocationProblem::new(&model, o.configuration, &settings).map_err(misuse)?;
        serve(&mut ClarabelAllocator::new(problem, qp_settings(o)).map_err(misuse)?)?
    } else if single {
        let model = VehicleModel::<f32>::new(v.params.cast()).map_err(bad)?;
        build_and_serve(&model, o)?
    } else {
        build_and_serve(&v.model().map_err(bad)?, o)?
    };
    if ok {
        Ok(())
    } else {
        Err(ExitCode::from(EXIT_MALFORMED_LINE))
    }
}

fn main() -> ExitCode {
    match run(Cli::parse()) {
        Ok(()) => ExitCode::SUCCESS,
        Err(code) => code,
    }
}
