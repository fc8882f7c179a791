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
    /// The controller does not measure the hinges: two arms unfold by the paper's
    /// immediate switch instead of the approach law (`arm_swing`).
    #[arg(long)]
    no_hinge_sensing: bool,
    /// Share of the lift the limited unfolding propellers do not give that the staying
    /// ones make up, in [0, 1] (default 0.5: between sinking at 0 and yawing at 1).
    #[arg(long, default_value_t = 0.5)]
    unfold_collective_share: f64,
    /// Scenario file (TOML, `[[scenario]]` tables with a `kind`): its scenarios are flown
    /// too (in a campaign: instead of the campaign's).
    #[arg(long)]
    scenario_file: Option<PathBuf>,
    /// Flight conditions: exact (the paper runs; the default of the deterministic runs),
    /// lab (the paper's laboratory: estimate noise, loop rates, latency, model error, drag)
    /// or outdoor (lab with wind, turbulence and a gust). In a campaign it replaces the
    /// campaign's nominal conditions (default lab without its model error, which the
    /// campaign draws); `--margin` and `--bounds` do not apply there (the campaign's
    /// `folding_margin_nm` and `bounds` do).
    #[arg(long)]
    conditions: Option<String>,
    /// Monte Carlo: draw this many runs of the campaign (default campaign: the stress
    /// manoeuvres under the lab conditions with model error and air drawn per run).
    #[arg(long)]
    monte_carlo: Option<usize>,
    /// Seed of the draws (campaign) or of the noise (deterministic runs); default 1.
    #[arg(long)]
    seed: Option<u64>,
    /// Campaign file (TOML): runs, seed, allocators, conditions, uncertainty, scenarios.
    #[arg(long)]
    campaign: Option<PathBuf>,
    /// Fly only shard K of N of the campaign (K/N, 1-based); `hinged-quad merge` combines
    /// the shards' campaign.json files.
    #[arg(long)]
    shard: Option<String>,
}

/// `hinged-quad merge`: combine the shards of a campaign into its report.
#[derive(Args)]
pub struct MergeArgs {
    /// The shards' campaign.json files (their timing.json beside them is merged too).
    #[arg(required = true)]
    inputs: Vec<PathBuf>,
    /// Report directory (created).
    #[arg(long, default_value = "campaign")]
    out: PathBuf,
    /// Skip the SVG figures.
    #[arg(long)]
    no_plots: bool,
}

fn parse_conditions(s: &str) -> Result<comparison::FlightConditions, String> {
    match s {
        "exact" => Ok(comparison::FlightConditions::default()),
        "lab" => Ok(comparison::FlightConditions::paper_lab()),
        "outdoor" => Ok(comparison::FlightConditions::outdoor()),
        other => Err(format!(
            "--conditions: unknown conditions `{other}` (expected exact, lab or outdoor)"
        )),
    }
}

fn read_scenario_file(
    path: &std::path::Path,
) -> Result<Vec<hinged_quad::scenario::Scenario>, ExitCode> {
    let text = std::fs::read_to_string(path).map_err(|e| {
        eprintln!("error: {}: {e}", path.display());
        ExitCode::from(EXIT_USAGE)
    })?;
    hinged_quad::scenario::ScenarioFile::parse(&text)
        .map(|f| f.scenario)
        .map_err(|e| {
            eprintln!("error: {}: {e}", path.display());
            ExitCode::from(EXIT_USAGE)
        })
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
    if args.monte_carlo.is_some() || args.campaign.is_some() {
        return run_campaign(args);
    }
    if args.shard.is_some() {
        eprintln!(
            "error: --shard splits a campaign: use it with --monte-carlo N or --campaign FILE"
        );
        return Err(ExitCode::from(EXIT_USAGE));
    }
    let conditions =
        parse_conditions(args.conditions.as_deref().unwrap_or("exact")).map_err(|e| {
            eprintln!("error: {e}");
            ExitCode::from(EXIT_USAGE)
        })?;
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
    settings.measured_hinges = !args.no_hinge_sensing;
    settings.approach.collective_share = args.unfold_collective_share;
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
    let extra = match &args.scenario_file {
        Some(p) => read_scenario_file(p)?,
        None => Vec::new(),
    };
    run_compare(
        args.vehicle.as_ref(),
        &args.out,
        (
            &args.scenario,
            &extra,
            &args.allocator,
            &args.margin,
            &bounds,
        ),
        args.inertia,
        args.jobs,
        !args.no_plots,
        &settings,
        (&conditions, args.seed.unwrap_or(1)),
    )
}

/// The comparison vehicle of the arguments (embedded, or a file's with synthesised gains).
fn comparison_vehicle(
    vehicle_path: Option<&PathBuf>,
    inertia: Option<hinged_quad::InertiaSource>,
) -> Result<comparison::ComparisonVehicle, ExitCode> {
    match (vehicle_path, inertia) {
        (None, None | Some(hinged_quad::InertiaSource::Measured)) => {
            Ok(comparison::ComparisonVehicle::experimental())
        }
        _ => {
            let mut v = vehicle(vehicle_path)?;
            if let Some(source) = inertia {
                v.params.inertia.source = source;
            }
            comparison::ComparisonVehicle::new(&v).map_err(|e| {
                eprintln!("error: invalid vehicle for the comparison: {e}");
                ExitCode::from(EXIT_BAD_VEHICLE)
            })
        }
    }
}

/// `compare --monte-carlo N` / `--campaign FILE` (optionally `--shard K/N`).
fn run_campaign(args: &CompareArgs) -> Result<(), ExitCode> {
    use comparison::campaign::{self, Campaign, Shard};
    let misuse = |msg: String| {
        eprintln!("error: {msg}");
        ExitCode::from(EXIT_USAGE)
    };
    let mut c = match &args.campaign {
        Some(p) => {
            let text =
                std::fs::read_to_string(p).map_err(|e| misuse(format!("{}: {e}", p.display())))?;
            Campaign::parse(&text).map_err(|e| misuse(format!("{}: {e}", p.display())))?
        }
        None => Campaign::default(),
    };
    if let Some(n) = args.monte_carlo {
        c.runs = n;
    }
    if let Some(s) = args.seed {
        c.seed = s;
    }
    if let Some(name) = &args.conditions {
        c.conditions = parse_conditions(name).map_err(misuse)?;
    }
    if !args.allocator.is_empty() {
        c.allocators = args.allocator.clone();
    }
    let mut scenarios = Vec::new();
    for a in &args.scenario {
        scenarios.extend(
            hinged_quad::scenario::Scenario::parse(a)
                .map_err(|e| misuse(format!("--scenario: {e}")))?,
        );
    }
    if let Some(p) = &args.scenario_file {
        scenarios.extend(read_scenario_file(p)?);
    }
    if !scenarios.is_empty() {
        c.scenario = scenarios;
    }
    c.validate().map_err(|e| misuse(format!("campaign: {e}")))?;
    let shard = match &args.shard {
        Some(s) => Some(Shard::parse(s).map_err(misuse)?),
        None => None,
    };
    if args.jobs == Some(0) {
        return Err(misuse("--jobs = 0: need at least one".into()));
    }
    let cv = comparison_vehicle(args.vehicle.as_ref(), args.inertia)?;
    let jobs = args.jobs.unwrap_or_else(|| {
        std::thread::available_parallelism().map_or(1, std::num::NonZeroUsize::get)
    });
    let mut settings = comparison::RunSettings::default();
    settings.simulator.motor_time_constant = args.motor_time_constant;
    settings.measured_hinges = !args.no_hinge_sensing;
    settings.approach.collective_share = args.unfold_collective_share;
    let flyers = c.flyers().map_err(misuse)?.len();
    eprintln!(
        "hinged-quad compare: campaign `{}`, {} draws{} × {flyers} allocators, {jobs} parallel",
        c.name,
        c.runs,
        shard.map_or(String::new(), |s| format!(
            " (shard {}/{})",
            s.index, s.count
        )),
    );
    let started = std::time::Instant::now();
    let bar = progress_bar(started);
    let (output, timing) =
        campaign::run_campaign(&cv, &c, shard, &settings, jobs, &bar).map_err(|e| {
            eprintln!("error: {e}");
            ExitCode::from(EXIT_COMPARE_FAILED)
        })?;
    write_campaign(&args.out, &output, &timing, !args.no_plots)?;
    eprintln!(
        "{} draws in {:.1} s",
        output.runs,
        started.elapsed().as_secs_f64()
    );
    Ok(())
}

fn write_campaign(
    out: &std::path::Path,
    output: &comparison::campaign::CampaignOutput,
    timing: &[comparison::campaign::TimingRecord],
    plots: bool,
) -> Result<(), ExitCode> {
    let files = comparison::campaign::report::write_campaign_report(out, output, timing, plots)
        .map_err(|e| {
            eprintln!("error: cannot write the report: {e}");
            ExitCode::from(EXIT_IO)
        })?;
    println!(
        "{}",
        comparison::campaign::report::campaign_markdown(output, timing)
    );
    println!(
        "report: {} ({} files; campaign.json, campaign.md, timing.json, plots/)",
        out.display(),
        files.len()
    );
    Ok(())
}

/// `hinged-quad merge`.
pub fn merge(args: &MergeArgs) -> Result<(), ExitCode> {
    use comparison::campaign;
    let mut shards = Vec::new();
    let mut timing = Vec::new();
    for p in &args.inputs {
        let (s, t) = campaign::report::read_shard(p).map_err(|e| {
            eprintln!("error: {e}");
            ExitCode::from(EXIT_USAGE)
        })?;
        shards.push(s);
        timing.extend(t);
    }
    let output = campaign::merge(shards).map_err(|e| {
        eprintln!("error: cannot merge: {e}");
        ExitCode::from(EXIT_USAGE)
    })?;
    write_campaign(&args.out, &output, &timing, !args.no_plots)
}

/// What the deterministic comparison flies: `--scenario` values, scenario-file scenarios,
/// `--allocator` values, margins, bounds.
type Selection<'a> = (
    &'a [String],
    &'a [hinged_quad::scenario::Scenario],
    &'a [String],
    &'a [f64],
    &'a [hinged_quad::FoldingBoundSettings],
);

#[allow(clippy::too_many_arguments)]
fn run_compare(
    vehicle_path: Option<&PathBuf>,
    out: &std::path::Path,
    (scenario_args, extra_scenarios, allocator_args, margins, bounds): Selection<'_>,
    inertia: Option<hinged_quad::InertiaSource>,
    jobs: Option<usize>,
    plots: bool,
    settings: &hinged_quad::comparison::RunSettings,
    (conditions, seed): (&comparison::FlightConditions, u64),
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
    for s in extra_scenarios {
        if !scenarios.contains(s) {
            scenarios.push(*s);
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
    let cv: ComparisonVehicle = comparison_vehicle(vehicle_path, inertia)?;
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
    let results = comparison::run_all_in(&cv, &plan, settings, conditions, seed, jobs, &progress);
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
    let bar = progress_bar(started);
    move |done, total, r| {
        let what = match r {
            Ok(r) => format!("{} / {}", r.summary.scenario, r.summary.label()),
            Err(e) => format!("error: {e}"),
        };
        bar(done, total, &what);
    }
}

/// A progress bar on a terminal (a line per finished run otherwise; every 1 % of a long
/// campaign).
pub fn progress_bar(started: std::time::Instant) -> impl Fn(usize, usize, &str) + Sync {
    let tty = std::io::stderr().is_terminal();
    move |done, total, what| {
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
        } else if total <= 200 || done % (total / 100).max(1) == 0 || done == total {
            eprintln!(
                "[{done}/{total}] {:.1} s {what}",
                started.elapsed().as_secs_f64()
            );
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
