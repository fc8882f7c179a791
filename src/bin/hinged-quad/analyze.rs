//! `hinged-quad analyze` and `hinged-quad gains`.

use std::path::PathBuf;
use std::process::ExitCode;

use clap::Args;
use hinged_quad::analysis::{analyze, plot::feasible_sets_svg};

use crate::{vehicle_and_model, EXIT_BAD_VEHICLE, EXIT_IO};

/// Mixers, folding bounds, hover agility and arm-angle conditions of a vehicle.
#[derive(Args)]
pub struct AnalyzeArgs {
    /// Vehicle file (TOML); default: the embedded experimental vehicle.
    #[arg(long)]
    vehicle: Option<PathBuf>,
    /// Print one JSON document instead of the text report.
    #[arg(long)]
    json: bool,
    /// Write the feasible sets of fig:feasInputs as an SVG to this file.
    #[arg(long)]
    plot: Option<PathBuf>,
}

/// LQR attitude gains K (τ = −K x) of every configuration.
#[derive(Args)]
pub struct GainsArgs {
    /// Vehicle file (TOML); default: the embedded experimental vehicle.
    #[arg(long)]
    vehicle: Option<PathBuf>,
    /// Print one JSON document.
    #[arg(long)]
    json: bool,
    /// Print the Rust module that carries the gains into the no_std core.
    #[arg(long, conflicts_with = "json")]
    rust: bool,
}

/// Runs `analyze`.
pub fn run_analyze(args: &AnalyzeArgs) -> Result<(), ExitCode> {
    let (path, json, plot) = (&args.vehicle, args.json, &args.plot);

    let (v, model) = vehicle_and_model(path.as_ref())?;
    let report = analyze(&v.name, &model);
    if let Some(file) = plot.as_ref() {
        let Some(sets) = report
            .agility
            .as_ref()
            .and_then(|a| a.feasible_sets.as_ref())
        else {
            eprintln!("error: no feasible sets to plot (unfolded mixer unavailable)");
            return Err(ExitCode::from(EXIT_IO));
        };
        let title = format!("{}: feasible (f_Σ, τ_z) at τ_x = τ_y = 0, unfolded", v.name);
        std::fs::write(file, feasible_sets_svg(sets, &title)).map_err(|e| {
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

/// Runs `gains`.
pub fn run_gains(args: &GainsArgs) -> Result<(), ExitCode> {
    let (path, json, rust) = (&args.vehicle, args.json, args.rust);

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
