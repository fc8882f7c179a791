//! Real-time factor of the multibody simulator: 10 s of flight per run (hover under constant
//! thrust with all arms on their stops, and a tumbling free swing of the arms), wall time
//! measured five times, median reported; then closed-loop runs of the comparison (simulator
//! plus controller plus allocator) and the whole default comparison (`hinged-quad compare`
//! without options, without writing the report). Run: `cargo bench --bench simulation`.

use std::time::Instant;

use hinged_quad::allocation::Method;
use hinged_quad::comparison::{self, ComparisonVehicle, Flyer, RunSettings, RunSpec};
use hinged_quad::configuration::FoldPattern;
use hinged_quad::scenario::Scenario;
use hinged_quad::simulation::{MultibodyModel, SimState, Simulator, SimulatorSettings};
use hinged_quad::VehicleParams;
use nalgebra::Vector3;

fn run(
    name: &str,
    state: SimState,
    settings: SimulatorSettings,
    command: [f64; 4],
    seconds: f64,
    repeats: usize,
) {
    let model = MultibodyModel::new(&VehicleParams::experimental()).unwrap();
    let steps = (seconds / settings.step) as usize;
    let mut walls = Vec::new();
    for _ in 0..repeats {
        let mut sim = Simulator::new(model.clone(), settings, state);
        let t = Instant::now();
        for _ in 0..steps {
            sim.step(&command);
        }
        walls.push(t.elapsed().as_secs_f64());
        std::hint::black_box(&sim.state);
    }
    walls.sort_by(|a, b| a.partial_cmp(b).unwrap());
    let median = walls[walls.len() / 2];
    println!(
        "| {name} | {:.1} µs | {:.0}× |",
        median / steps as f64 * 1e6,
        seconds / median
    );
}

fn main() {
    let quick = !std::env::args().any(|a| a == "--bench");
    let (seconds, repeats) = if quick { (0.05, 1) } else { (10.0, 5) };
    println!("| run (step 1 ms, RKMK4) | wall time per step | real-time factor |");
    println!("|---|---|---|");
    let w = 0.624 * 9.81 / 4.0;
    run(
        "hover, arms on their stops",
        SimState::at_rest(Vector3::zeros(), FoldPattern::UNFOLDED, [w; 4]),
        SimulatorSettings::default(),
        [w; 4],
        seconds,
        repeats,
    );
    let mut swing = SimState::at_rest(Vector3::zeros(), FoldPattern::UNFOLDED, [0.0; 4]);
    swing.hinge_angle = [0.7, 0.3, 1.1, 0.5];
    swing.angular_velocity = Vector3::new(0.8, -0.5, 2.0);
    let free = SimulatorSettings {
        gravity: false,
        ..SimulatorSettings::default()
    };
    run(
        "tumbling, free arms with impacts",
        swing,
        free,
        [0.0; 4],
        seconds,
        repeats,
    );

    let vehicle = ComparisonVehicle::experimental();
    let settings = RunSettings::default();
    let cycles = if quick { 1 } else { 10 };
    println!();
    println!("| closed loop (1 kHz control) | simulated | wall time (median of {repeats}) | real-time factor |");
    println!("|---|---|---|---|");
    for (scenario, allocator) in [
        (
            Scenario::FigureEight {
                omega: 2.75,
                cycles,
            },
            Flyer::Hinged(Method::QpActiveSet),
        ),
        (
            Scenario::FigureEight {
                omega: 2.75,
                cycles,
            },
            Flyer::Hinged(Method::Hierarchical),
        ),
        (
            Scenario::FigureEight {
                omega: 2.75,
                cycles,
            },
            Flyer::Hinged(Method::QpClarabel),
        ),
        (Scenario::Tunnel, Flyer::Hinged(Method::QpActiveSet)),
    ] {
        let spec = RunSpec {
            scenario,
            flyer: allocator,
            folding_margin: 0.0,
            folding_bounds: hinged_quad::FoldingBoundSettings::EXACT,
        };
        let mut walls = Vec::new();
        let mut simulated = 0.0;
        for _ in 0..repeats {
            let t = Instant::now();
            let r = comparison::run(&vehicle, &spec, &settings).unwrap();
            walls.push(t.elapsed().as_secs_f64());
            simulated = r.summary.duration_s;
        }
        walls.sort_by(|a, b| a.partial_cmp(b).unwrap());
        let median = walls[walls.len() / 2];
        println!(
            "| {} with {} | {simulated:.1} s | {:.3} s | {:.0}× |",
            scenario.name(),
            allocator.name(),
            median,
            simulated / median
        );
    }
    if !quick {
        let plan = comparison::plan(
            &Scenario::default_set(),
            &Flyer::ALL,
            &[0.005],
            &[
                hinged_quad::FoldingBoundSettings::EXACT,
                hinged_quad::FoldingBoundSettings::PAPER,
            ],
        );
        let jobs = std::thread::available_parallelism().map_or(1, |n| n.get());
        let t = Instant::now();
        let results = comparison::run_all(&vehicle, &plan, &settings, jobs, &|_, _, _| {});
        let wall = t.elapsed().as_secs_f64();
        let simulated: f64 = results
            .iter()
            .filter_map(|r| r.as_ref().ok())
            .map(|r| r.summary.duration_s)
            .sum();
        println!();
        println!(
            "default comparison: {} runs, {simulated:.0} s simulated, {wall:.1} s wall on {jobs} threads",
            plan.len()
        );
        // The default Monte Carlo campaign (stress manoeuvres under the lab conditions).
        let campaign = comparison::campaign::Campaign {
            runs: 1000,
            ..Default::default()
        };
        let t = Instant::now();
        let (out, timing) = comparison::campaign::run_campaign(
            &vehicle,
            &campaign,
            None,
            &settings,
            jobs,
            &|_, _, _| {},
        )
        .expect("the default campaign flies");
        let wall = t.elapsed().as_secs_f64();
        println!(
            "default campaign: {} draws, {} runs, {wall:.1} s wall on {jobs} threads ({:.0} runs/s)",
            out.runs,
            timing.len(),
            timing.len() as f64 / wall
        );
    }
}
