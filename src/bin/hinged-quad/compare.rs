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
    /// Parallel runs, 1 to 1024 (default: the number of cores).
    #[arg(long)]
    jobs: Option<usize>,
    /// Skip the SVG figures.
    #[arg(long)]
    no_plots: bool,
    /// Folding margins δ in [0, 1000] (N m, comma-separated): every allocator flies at
    /// δ = 0; QP (active set) and the hierarchical clamp fly again at each positive δ with
    /// the paper's bounds (default 0.005). Not with a campaign (its `folding_margin_nm`).
    #[arg(long, value_delimiter = ',')]
    margin: Vec<f64>,
    /// Folding bounds (comma-separated): exact (`G u ⪰ c(ω) + δ`, every flyer), paper
    /// (`G u ⪰ δ`, again for the allocators that enforce the bounds). Default: exact,paper.
    /// Not with a campaign (its `bounds`).
    #[arg(long, value_delimiter = ',')]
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
    /// Seed of the draws (campaign) or of the noise (deterministic runs under lab or outdoor
    /// conditions; the exact conditions have none); default 1.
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
    /// Fly K draws of the merged campaign again (chosen at random) and refuse the merge if
    /// any metric differs from its record: what the digests cannot (a forger who recomputes
    /// them), this verifies.
    #[arg(long, default_value_t = 0)]
    verify: usize,
    /// Parallel runs for --verify, 1 to 1024 (default: the number of cores).
    #[arg(long)]
    jobs: Option<usize>,
}

/// The most threads `--jobs` accepts.
const MAX_JOBS: usize = 1024;

/// `--jobs`, checked (1 to [`MAX_JOBS`]), or the number of cores.
fn jobs(jobs: Option<usize>) -> Result<usize, ExitCode> {
    match jobs {
        Some(n) if n == 0 || n > MAX_JOBS => {
            eprintln!("error: --jobs = {n}: need 1 to {MAX_JOBS} parallel runs");
            Err(ExitCode::from(EXIT_USAGE))
        }
        Some(n) => Ok(n),
        None => Ok(std::thread::available_parallelism().map_or(1, std::num::NonZeroUsize::get)),
    }
}

/// The run settings of the options (`--motor-time-constant`, `--no-hinge-sensing`,
/// `--unfold-collective-share`), checked against their plausible ranges before anything
/// flies; the error names the option.
fn run_settings(args: &CompareArgs) -> Result<comparison::RunSettings, ExitCode> {
    let mut settings = comparison::RunSettings::default();
    settings.simulator.motor_time_constant = args.motor_time_constant;
    settings.measured_hinges = !args.no_hinge_sensing;
    settings.approach.collective_share = args.unfold_collective_share;
    settings.validate().map_err(|e| {
        let option = match &e {
            comparison::ComparisonError::Setting(p) => match p.field {
                "simulator.motor_time_constant" => "--motor-time-constant",
                "transitions.approach.collective_share" => "--unfold-collective-share",
                other => other,
            },
            _ => "settings",
        };
        let value = match &e {
            comparison::ComparisonError::Setting(p) => p.value.to_string(),
            _ => String::new(),
        };
        eprintln!("error: {option} = {value}: {e}");
        ExitCode::from(EXIT_USAGE)
    })?;
    Ok(settings)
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
    let misuse = |msg: String| {
        eprintln!("error: {msg}");
        ExitCode::from(EXIT_USAGE)
    };
    if args.monte_carlo.is_some() || args.campaign.is_some() {
        for (given, option, instead) in [
            (!args.margin.is_empty(), "--margin", "folding_margin_nm"),
            (!args.bounds.is_empty(), "--bounds", "bounds"),
        ] {
            if given {
                return Err(misuse(format!(
                    "{option} does not apply to a campaign (--monte-carlo, --campaign): set `{instead}` in a campaign file"
                )));
            }
        }
        return run_campaign(args);
    }
    if args.shard.is_some() {
        return Err(misuse(
            "--shard splits a campaign: use it with --monte-carlo N or --campaign FILE".into(),
        ));
    }
    let conditions =
        parse_conditions(args.conditions.as_deref().unwrap_or("exact")).map_err(misuse)?;
    if args.seed.is_some() && conditions.is_exact() {
        return Err(misuse(
            "--seed does not apply to the exact conditions (they have no noise): use it with --conditions lab|outdoor or a campaign".into(),
        ));
    }
    let margins = if args.margin.is_empty() {
        vec![0.005]
    } else {
        args.margin.clone()
    };
    let mut unique_margins: Vec<f64> = Vec::new();
    for &m in &margins {
        let range = comparison::plausible::FOLDING_MARGIN;
        if !(m.is_finite() && range.contains(m)) {
            return Err(misuse(format!(
                "--margin = {m}: must be a δ in [0, {}] N m",
                range.high
            )));
        }
        if !unique_margins.contains(&m) {
            unique_margins.push(m);
        }
    }
    let settings = run_settings(args)?;
    let bound_names = if args.bounds.is_empty() {
        vec!["exact".to_string(), "paper".to_string()]
    } else {
        args.bounds.clone()
    };
    let mut bounds = Vec::new();
    for b in &bound_names {
        let parsed = match b.as_str() {
            "exact" => hinged_quad::FoldingBoundSettings::EXACT,
            "paper" => hinged_quad::FoldingBoundSettings::PAPER,
            other => {
                return Err(misuse(format!(
                    "--bounds: unknown bound `{other}` (expected exact or paper)"
                )));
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
            &unique_margins,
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
        let most = campaign::MAX_RUNS;
        if n == 0 || n > most {
            return Err(misuse(format!(
                "--monte-carlo {n}: the number of draws must be in 1..={most}"
            )));
        }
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
        Some(s) => {
            let shard = Shard::parse(s).map_err(misuse)?;
            shard.check(c.runs).map_err(|e| misuse(format!("--{e}")))?;
            Some(shard)
        }
        None => None,
    };
    let jobs = jobs(args.jobs)?;
    let settings = run_settings(args)?;
    let cv = comparison_vehicle(args.vehicle.as_ref(), args.inertia)?;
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
    let refused = |e: campaign::MergeError| {
        eprintln!("error: cannot merge: {e}");
        ExitCode::from(EXIT_USAGE)
    };
    let output = campaign::merge(shards).map_err(refused)?;
    if args.verify > 0 {
        let jobs = jobs(args.jobs)?;
        let draws = random_draws(output.campaign.runs, args.verify);
        eprintln!(
            "hinged-quad merge: flying {} of the {} draws again to verify them ({draws:?})",
            draws.len(),
            output.campaign.runs
        );
        let bar = progress_bar(std::time::Instant::now());
        campaign::fly_again(&output, &draws, jobs, &bar).map_err(refused)?;
        eprintln!(
            "verified: every metric of the {} draws flown again equals its record",
            draws.len()
        );
    }
    write_campaign(&args.out, &output, &timing, !args.no_plots)
}

/// `k` distinct draws of `0..runs` chosen at random (every draw when `k ≥ runs`), ascending.
/// The randomness is the process's hash seed (the operating system's entropy), so a forger
/// cannot know which draws will be flown again.
fn random_draws(runs: usize, k: usize) -> Vec<usize> {
    use std::hash::BuildHasher;
    if k >= runs {
        return (0..runs).collect();
    }
    let state = std::collections::hash_map::RandomState::new();
    let mut chosen = std::collections::BTreeSet::new();
    let mut counter = 0u64;
    while chosen.len() < k {
        counter += 1;
        chosen.insert((state.hash_one(counter) % runs as u64) as usize);
    }
    chosen.into_iter().collect()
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
    let jobs = self::jobs(jobs)?;
    // The embedded vehicle comes with its generated gains; a file's (or other inertias')
    // are synthesised.
    let cv: ComparisonVehicle = comparison_vehicle(vehicle_path, inertia)?;
    let plan = comparison::plan(&scenarios, &allocators, margins, bounds);
    if plan.is_empty() {
        return Err(misuse(
            "no run: the conventional quadcopter flies the figure eights only".into(),
        ));
    }
    // Every run writes its own files: refused before anything flies if two would share one.
    report::check_unique_stems(&plan).map_err(misuse)?;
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
