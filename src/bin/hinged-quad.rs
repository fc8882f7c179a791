//! `hinged-quad`: the command-line front end of the hinged-quad library.

use std::path::PathBuf;
use std::process::ExitCode;

use std::io::{BufRead, Write};

use clap::{Parser, Subcommand};
use hinged_quad::allocation::{
    method, Allocation, AllocationProblem, AllocationSettings, Allocator, AnyAllocator, ArmSet,
    Method, QpSettings,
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
    /// The main job: fly the paper's experiments in the multibody simulator with every
    /// allocator and write the comparison report (summary table, CSV per run, plots).
    Compare {
        /// Vehicle file (TOML); default: the embedded experimental vehicle.
        #[arg(long)]
        vehicle: Option<PathBuf>,
        /// Report directory (created; existing files are overwritten).
        #[arg(long, default_value = "report")]
        out: PathBuf,
        /// Scenarios (repeatable or comma-separated): figure-eight, figure-eight:Ω, sweep,
        /// tunnel, gap, payload, all (default: all).
        #[arg(long, value_delimiter = ',')]
        scenario: Vec<String>,
        /// Allocators (repeatable or comma-separated): qp-active-set, qp-active-set-f32, qp-clarabel,
        /// hierarchical, pinv, conventional (default: all).
        #[arg(long, value_delimiter = ',')]
        allocator: Vec<String>,
        /// Parallel runs (default: the number of cores).
        #[arg(long)]
        jobs: Option<usize>,
        /// Skip the SVG figures.
        #[arg(long)]
        no_plots: bool,
        /// Folding margins δ ≥ 0 (N m, comma-separated): every allocator flies at δ = 0 (the
        /// paper's bounds); QP (active set) and the hierarchical clamp fly again at each
        /// positive δ (default 0.005).
        #[arg(long, value_delimiter = ',', default_value = "0.005")]
        margin: Vec<f64>,
        /// Motor time constant of the simulator, s (default 0.02).
        #[arg(long, default_value_t = 0.02)]
        motor_time_constant: f64,
    },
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
        Command::Compare {
            vehicle,
            out,
            scenario,
            allocator,
            jobs,
            no_plots,
            margin,
            motor_time_constant,
        } => {
            let mut settings = hinged_quad::comparison::RunSettings::default();
            if let Some(bad) = margin.iter().find(|m| !(**m >= 0.0 && m.is_finite())) {
                eprintln!("error: --margin = {bad}: must be a finite δ ≥ 0 (N m)");
                return Err(ExitCode::from(EXIT_USAGE));
            }
            if !(motor_time_constant > 0.0 && motor_time_constant.is_finite()) {
                eprintln!(
                    "error: --motor-time-constant = {motor_time_constant}: must be a finite time > 0 (s)"
                );
                return Err(ExitCode::from(EXIT_USAGE));
            }
            settings.simulator.motor_time_constant = motor_time_constant;
            compare(
                vehicle.as_ref(),
                &out,
                (&scenario, &allocator, &margin),
                jobs,
                !no_plots,
                &settings,
            )
        }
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
        "clipped": arms(a.clipped),
    })
}

/// Answers every stdin line; returns whether every line was well formed. A line that is not
/// UTF-8 is a malformed line like any other (answered with an error, the rest goes on).
fn serve<T: Real>(alloc: &mut dyn Allocator<T>) -> Result<bool, ExitCode> {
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
        let reply = match parsed.and_then(|line| parse_request(&line)) {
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

fn allocate_command(v: &Vehicle, o: &AllocateOptions, single: bool) -> Result<(), ExitCode> {
    let bad = |e: hinged_quad::ModelError| {
        eprintln!("error: invalid vehicle: {e}");
        ExitCode::from(EXIT_BAD_VEHICLE)
    };
    let misuse = |e: hinged_quad::allocation::AllocationError| {
        eprintln!("error: {e}");
        ExitCode::from(EXIT_BAD_VEHICLE)
    };
    let warn_relaxed = |relaxed: bool| {
        if relaxed {
            eprintln!(
                "warning: the margins cannot be met at zero torque in {}; relaxed to 0",
                o.configuration
            );
        }
    };
    let ok = if single {
        if matches!(o.method, Method::QpClarabel | Method::QpActiveSetF32) {
            eprintln!(
                "error: --f32 is not available with {} (use qp-active-set --f32, or qp-active-set-f32)",
                o.method
            );
            return Err(ExitCode::from(EXIT_USAGE));
        }
        let model = VehicleModel::<f32>::new(v.params.cast()).map_err(bad)?;
        let settings = AllocationSettings {
            idle_margin: o.idle_margin as f32,
            folding_margin: o.margin as f32,
        };
        let problem = AllocationProblem::new(&model, o.configuration, &settings).map_err(misuse)?;
        warn_relaxed(problem.margin_relaxed);
        let mut a = AnyAllocator::new(o.method, problem, qp_settings::<f32>(o)).map_err(misuse)?;
        serve(&mut a)?
    } else {
        let model = v.model().map_err(bad)?;
        let settings = AllocationSettings {
            idle_margin: o.idle_margin,
            folding_margin: o.margin,
        };
        let mut a = method::boxed(
            o.method,
            &model,
            o.configuration,
            &settings,
            qp_settings::<f64>(o),
        )
        .map_err(misuse)?;
        warn_relaxed(a.problem().margin_relaxed);
        serve(&mut *a)?
    };
    if ok {
        Ok(())
    } else {
        Err(ExitCode::from(EXIT_MALFORMED_LINE))
    }
}

/// Exit code of `compare` when a run could not be set up or the report not written.
const EXIT_COMPARE_FAILED: u8 = 4;

/// Exit code of a usage error (as clap uses for its own).
const EXIT_USAGE: u8 = 2;

fn compare(
    vehicle_path: Option<&PathBuf>,
    out: &std::path::Path,
    (scenario_args, allocator_args, margins): (&[String], &[String], &[f64]),
    jobs: Option<usize>,
    plots: bool,
    settings: &hinged_quad::comparison::RunSettings,
) -> Result<(), ExitCode> {
    use hinged_quad::comparison::{self, report, ComparisonVehicle, Flyer};
    use hinged_quad::scenario::Scenario;
    use std::io::IsTerminal;

    let misuse = |msg: String| {
        eprintln!("error: {msg}");
        ExitCode::from(EXIT_USAGE)
    };
    let mut scenarios: Vec<Scenario> = Vec::new();
    for a in scenario_args {
        for s in Scenario::parse(a).map_err(|e| misuse(format!("--scenario: {e}")))? {
            if !scenarios.contains(&s) {
                scenarios.push(s);
            }
        }
    }
    if scenarios.is_empty() {
        scenarios = Scenario::default_set();
    }
    let mut allocators = Vec::new();
    for a in allocator_args {
        let k = Flyer::parse(a).map_err(|e| misuse(format!("--allocator: {e}")))?;
        if !allocators.contains(&k) {
            allocators.push(k);
        }
    }
    if allocators.is_empty() {
        allocators = Flyer::ALL.to_vec();
    }
    if jobs == Some(0) {
        return Err(misuse("--jobs = 0: need at least one".into()));
    }
    // The embedded vehicle comes with its generated gains; a file's are synthesised.
    let cv = match vehicle_path {
        None => ComparisonVehicle::experimental(),
        Some(_) => ComparisonVehicle::new(&vehicle(vehicle_path)?).map_err(|e| {
            eprintln!("error: invalid vehicle for the comparison: {e}");
            ExitCode::from(EXIT_BAD_VEHICLE)
        })?,
    };
    let plan = comparison::plan(&scenarios, &allocators, margins);
    if plan.is_empty() {
        return Err(misuse(
            "no run: the conventional quadcopter flies the figure eights only".into(),
        ));
    }
    let jobs = jobs.unwrap_or_else(|| {
        std::thread::available_parallelism().map_or(1, std::num::NonZeroUsize::get)
    });
    let simulated: f64 = plan.iter().map(|r| r.scenario.duration()).sum();
    eprintln!(
        "hinged-quad compare: {} runs ({} scenarios, each with the allocators that apply), {simulated:.0} s of flight, {jobs} parallel",
        plan.len(),
        scenarios.len()
    );
    let tty = std::io::stderr().is_terminal();
    let started = std::time::Instant::now();
    let progress =
        |done: usize,
         total: usize,
         r: &Result<comparison::RunResult, comparison::ComparisonError>| {
            let what = match r {
                Ok(r) => format!("{} / {}", r.summary.scenario, r.summary.label()),
                Err(e) => format!("error: {e}"),
            };
            if tty {
                let width = 30;
                let filled = width * done / total.max(1);
                eprint!(
                    "\r[{}{}] {done}/{total} {:5.1} s  {what:<48}",
                    "#".repeat(filled),
                    ".".repeat(width - filled),
                    started.elapsed().as_secs_f64()
                );
                if done == total {
                    eprintln!();
                }
            } else {
                eprintln!("[{done}/{total}] {what}");
            }
        };
    let results = comparison::run_all(&cv, &plan, settings, jobs, &progress);
    let wall = started.elapsed().as_secs_f64();
    let mut ok = Vec::new();
    let mut failed_setup = false;
    for (spec, r) in plan.iter().zip(results) {
        match r {
            Ok(r) => ok.push(r),
            Err(e) => {
                eprintln!("error: {} with {}: {e}", spec.scenario.name(), spec.label());
                failed_setup = true;
            }
        }
    }
    let files = report::write_report(out, &cv.name, &cv.model, &ok, wall, plots).map_err(|e| {
        eprintln!("error: cannot write the report: {e}");
        ExitCode::from(EXIT_IO)
    })?;
    let summaries: Vec<_> = ok.iter().map(|r| &r.summary).collect();
    println!("{}", report::summary_markdown_table(&summaries));
    for (a, last, fail) in report::sweep_limits(&summaries) {
        if let Some(f) = fail {
            println!(
                "sweep: {a} tracks the figure eight up to ω = {} rad/s, fails at {f:.2}",
                last.map_or("–".into(), |w| format!("{w:.2}"))
            );
        } else if let Some(w) = last {
            println!("sweep: {a} tracks every swept ω (up to {w:.2} rad/s)");
        }
    }
    println!(
        "\n{} runs in {wall:.1} s; report: {} ({} files; summary.md, summary.json, runs/, plots/)",
        ok.len(),
        out.display(),
        files.files.len()
    );
    if failed_setup {
        return Err(ExitCode::from(EXIT_COMPARE_FAILED));
    }
    Ok(())
}

fn main() -> ExitCode {
    match run(Cli::parse()) {
        Ok(()) => ExitCode::SUCCESS,
        Err(code) => code,
    }
}
