//! `hinged-quad compare`: the main job.

use std::path::PathBuf;
use std::process::ExitCode;

use std::io::IsTerminal;

use clap::Args;
use hinged_quad::comparison::{self, report};

use crate::{vehicle, EXIT_BAD_VEHICLE, EXIT_COMPARE_FAILED, EXIT_IO, EXIT_USAGE};

/// The main job: fly the paper's experiments in the multibody simulator with every allocator
/// and write the comparison report (summary table, CSV per run, plots).
#[derive(Args)]
pub struct CompareArgs {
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
    /// Allocators (repeatable or comma-separated): qp-active-set, qp-active-set-f32,
    /// qp-clarabel, hierarchical, pinv, conventional (default: all).
    #[arg(long, value_delimiter = ',')]
    allocator: Vec<String>,
    /// Parallel runs (default: the number of cores).
    #[arg(long)]
    jobs: Option<usize>,
    /// Skip the SVG figures.
    #[arg(long)]
    no_plots: bool,
    /// Folding margins δ ≥ 0 (N m, comma-separated): every allocator flies at δ = 0; QP
    /// (active set) and the hierarchical clamp fly again at each positive δ with the
    /// paper's bounds (default 0.005).
    #[arg(long, value_delimiter = ',', default_value = "0.005")]
    margin: Vec<f64>,
    /// Folding bounds (comma-separated): exact (`G u ⪰ c(ω) + δ`, every flyer), paper
    /// (`G u ⪰ δ`, again for the allocators that enforce the bounds). Default: exact,paper.
    #[arg(long, value_delimiter = ',', default_value = "exact,paper")]
    bounds: Vec<String>,
    /// The flight model's configuration inertias: the file's measured (published) ones, or
    /// derived from the geometry (the simulator's bodies; gains then synthesised by LQR).
    /// Overrides the vehicle file's `inertia.source`.
    #[arg(long, value_parser = parse_inertia)]
    inertia: Option<hinged_quad::InertiaSource>,
    /// Motor time constant of the simulator, s (default 0.02).
    #[arg(long, default_value_t = 0.02)]
    motor_time_constant: f64,
}

fn parse_inertia(s: &str) -> Result<hinged_quad::InertiaSource, String> {
    match s {
        "measured" => Ok(hinged_quad::InertiaSource::Measured),
        "derived" => Ok(hinged_quad::InertiaSource::Derived),
        other => Err(format!(
            "unknown inertia source {other:?}; expected measured or derived"
        )),
    }
}

/// Runs `compare`.
pub fn compare(args: &CompareArgs) -> Result<(), ExitCode> {
    let mut settings = hinged_quad::comparison::RunSettings::default();
    if let Some(bad) = args.margin.iter().find(|m| !(**m >= 0.0 && m.is_finite())) {
        eprintln!("error: --margin = {bad}: must be a finite δ ≥ 0 (N m)");
        return Err(ExitCode::from(EXIT_USAGE));
    }
    let tau = args.motor_time_constant;
    if !(tau > 0.0 && tau.is_finite()) {
        eprintln!("error: --motor-time-constant = {tau}: must be a finite time > 0 (s)");
        return Err(ExitCode::from(EXIT_USAGE));
    }
    settings.simulator.motor_time_constant = tau;
    let mut bounds = Vec::new();
    for b in &args.bounds {
        let parsed = match b.as_str() {
            "exact" => hinged_quad::FoldingBoundSettings::EXACT,
            "paper" => hinged_quad::FoldingBoundSettings::PAPER,
            other => {
                eprintln!("error: --bounds: unknown bound `{other}` (expected exact or paper)");
                return Err(ExitCode::from(EXIT_USAGE));
            }
        };
        if !bounds.contains(&parsed) {
            bounds.push(parsed);
        }
    }
    run_compare(
        args.vehicle.as_ref(),
        &args.out,
        (&args.scenario, &args.allocator, &args.margin, &bounds),
        args.inertia,
        args.jobs,
        !args.no_plots,
        &settings,
    )
}

fn run_compare(
    vehicle_path: Option<&PathBuf>,
    out: &std::path::Path,
    (scenario_args, allocator_args, margins, bounds): (
        &[String],
        &[String],
        &[f64],
        &[hinged_quad::FoldingBoundSettings],
    ),
    inertia: Option<hinged_quad::InertiaSource>,
    jobs: Option<usize>,
    plots: bool,
    settings: &hinged_quad::comparison::RunSettings,
) -> Result<(), ExitCode> {
    use hinged_quad::comparison::{ComparisonVehicle, Flyer};
    use hinged_quad::scenario::Scenario;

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
    // The embedded vehicle comes with its generated gains; a file's (or other inertias')
    // are synthesised.
    let cv = match (vehicle_path, inertia) {
        (None, None | Some(hinged_quad::InertiaSource::Measured)) => {
            ComparisonVehicle::experimental()
        }
        _ => {
            let mut v = vehicle(vehicle_path)?;
            if let Some(source) = inertia {
                v.params.inertia.source = source;
            }
            ComparisonVehicle::new(&v).map_err(|e| {
                eprintln!("error: invalid vehicle for the comparison: {e}");
                ExitCode::from(EXIT_BAD_VEHICLE)
            })?
        }
    };
    let plan = comparison::plan(&scenarios, &allocators, margins, bounds);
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
    let started = std::time::Instant::now();
    let progress = progress_line(started);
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
    print_summary(&ok, wall, out, files.files.len());
    if failed_setup {
        return Err(ExitCode::from(EXIT_COMPARE_FAILED));
    }
    Ok(())
}

/// The progress report of a comparison: a bar on a terminal, a line per run otherwise.
pub fn progress_line(
    started: std::time::Instant,
) -> impl Fn(usize, usize, &Result<comparison::RunResult, comparison::ComparisonError>) + Sync {
    let tty = std::io::stderr().is_terminal();
    move |done, total, r| {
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
    }
}

/// The table and the sweep limits on stdout.
fn print_summary(ok: &[comparison::RunResult], wall: f64, out: &std::path::Path, files: usize) {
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
        "\n{} runs in {wall:.1} s; report: {} ({files} files; summary.md, summary.json, runs/, plots/)",
        ok.len(),
        out.display(),
    );
}
