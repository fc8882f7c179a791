//! `hinged-quad`: the command-line front end of the hinged-quad library.

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Parser, Subcommand};
use hinged_quad::analysis::{analyze, plot::feasible_sets_svg};
use hinged_quad::vehicle_file::{load_vehicle, Vehicle};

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
}

/// Exit code for a vehicle file that cannot be used.
const EXIT_BAD_VEHICLE: u8 = 2;
/// Exit code for an output that cannot be written.
const EXIT_IO: u8 = 1;

fn vehicle(path: Option<&PathBuf>) -> Result<Vehicle, ExitCode> {
    match path {
        None => Ok(Vehicle::experimental()),
        Some(p) => load_vehicle(p).map_err(|e| {
            eprintln!("error: {}: {e}", p.display());
            ExitCode::from(EXIT_BAD_VEHICLE)
        }),
    }
}

fn run(cli: Cli) -> Result<(), ExitCode> {
    match cli.command {
        Command::Analyze {
            vehicle: path,
            json,
            plot,
        } => {
            let v = vehicle(path.as_ref())?;
            let model = v.model().map_err(|e| {
                eprintln!("error: invalid vehicle: {e}");
                ExitCode::from(EXIT_BAD_VEHICLE)
            })?;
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
    }
}

fn main() -> ExitCode {
    match run(Cli::parse()) {
        Ok(()) => ExitCode::SUCCESS,
        Err(code) => code,
    }
}
