//! `hinged-quad`: the command-line front end of the hinged-quad library.

mod allocate;
mod analyze;
mod certify;
mod compare;

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Parser, Subcommand};
use hinged_quad::vehicle_file::{load_vehicle, Vehicle};
use hinged_quad::VehicleModel;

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

// Parsed once per process: the size difference between the variants costs nothing.
#[allow(clippy::large_enum_variant)]
#[derive(Subcommand)]
enum Command {
    /// The main job: fly the paper's experiments in the multibody simulator with every
    /// allocator and write the comparison report (summary table, CSV per run, plots).
    Compare(compare::CompareArgs),
    /// Merge the campaign.json files of a campaign's shards (`compare --shard K/N`) into the
    /// campaign's report, the same as one unsharded run.
    Merge(compare::MergeArgs),
    /// Mixers, folding bounds, hover agility and arm-angle conditions of a vehicle.
    Analyze(analyze::AnalyzeArgs),
    /// LQR attitude gains K (τ = −K x) of every configuration.
    Gains(analyze::GainsArgs),
    /// Allocate thrusts for requests read as JSON lines on stdin
    /// (`{"f_sigma": N, "tau": [x, y, z]}`), one JSON line out per request.
    Allocate(allocate::AllocateArgs),
    /// Prove a vehicle's design claims in exact arithmetic (hover margin, authority with and
    /// without the folding bounds, arm angle, aggregate bound), or check a certificate file.
    Certify(certify::CertifyArgs),
}

/// Exit code for an output that cannot be written.
const EXIT_IO: u8 = 1;
/// Exit code for a vehicle file that cannot be used.
const EXIT_BAD_VEHICLE: u8 = 2;
/// Exit code of a usage error (as clap uses for its own).
const EXIT_USAGE: u8 = 2;
/// Exit code of `allocate` when some input line was malformed (every other line answered).
const EXIT_MALFORMED_LINE: u8 = 3;
/// Exit code of `compare` when a run could not be set up or the report not written.
const EXIT_COMPARE_FAILED: u8 = 4;

/// The vehicle of a file, or the embedded one; on a bad file the error is printed, and every
/// way its measured inertias disagree with its parts is printed as a warning (unless the file
/// trusts them).
fn vehicle(path: Option<&PathBuf>) -> Result<Vehicle, ExitCode> {
    let v = match path {
        None => Vehicle::experimental(),
        Some(p) => load_vehicle(p).map_err(|e| {
            eprintln!("error: {}: {e}", p.display());
            ExitCode::from(EXIT_BAD_VEHICLE)
        })?,
    };
    for f in v.untrusted_inertia_findings().iter() {
        eprintln!("warning: inertia finding ({}): {f}", f.configuration);
    }
    Ok(v)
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

fn main() -> ExitCode {
    let result = match Cli::parse().command {
        Command::Compare(a) => compare::compare(&a),
        Command::Merge(a) => compare::merge(&a),
        Command::Analyze(a) => analyze::run_analyze(&a),
        Command::Gains(a) => analyze::run_gains(&a),
        Command::Allocate(a) => allocate::allocate(&a),
        Command::Certify(a) => certify::certify(&a),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(code) => code,
    }
}
