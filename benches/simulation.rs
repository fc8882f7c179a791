//! Real-time factor of the multibody simulator: 10 s of flight per run (hover under constant
//! thrust with all arms on their stops, and a tumbling free swing of the arms), wall time
//! measured five times, median reported. Run: `cargo bench --bench simulation`.

use std::time::Instant;

use hinged_quad::configuration::FoldPattern;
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
    println!("| run (step 1 ms, RK4) | wall time per step | real-time factor |");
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
}
