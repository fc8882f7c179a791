//! Campaigns (`comparison::campaign`) and the flight conditions they fly in
//! (`comparison::conditions`): hand-derivable steady states of the realistic plant, the
//! stress scenarios' references, shards that merge into the unsharded output, and the
//! finding the default campaign reports (the allocators differ on the climb and stop).

use hinged_quad::allocation::Method;
use hinged_quad::comparison::campaign::{self, report, Campaign, Shard, Spread, Uncertainty};
use hinged_quad::comparison::{
    run_in, ComparisonVehicle, FlightConditions, Flyer, RunResult, RunSettings, RunSpec,
};
use hinged_quad::scenario::{Scenario, ScenarioFile, SPIN_HOLD, SPIN_RAMP, SPIN_START};
use hinged_quad::{Configuration, FoldingBoundSettings};

fn vehicle() -> ComparisonVehicle {
    ComparisonVehicle::experimental()
}

fn fly(scenario: Scenario, conditions: &FlightConditions) -> RunResult {
    let spec = RunSpec {
        scenario,
        flyer: Flyer::Hinged(Method::QpActiveSet),
        folding_margin: 0.0,
        folding_bounds: FoldingBoundSettings::EXACT,
    };
    run_in(&vehicle(), &spec, &RunSettings::default(), conditions, 7).unwrap()
}

fn hover(configuration: Configuration, duration_s: f64) -> Scenario {
    Scenario::AttitudeRecovery {
        configuration,
        tilt_deg: 0.0,
        axis_deg: 0.0,
        duration_s,
    }
}

/// The mean of the last second's position error, frame `E`.
fn final_offset(run: &RunResult) -> nalgebra::Vector3<f64> {
    let end = run.samples.last().unwrap().time;
    let last: Vec<_> = run.samples.iter().filter(|s| s.time > end - 1.0).collect();
    last.iter()
        .map(|s| s.position - s.reference)
        .sum::<nalgebra::Vector3<f64>>()
        / last.len() as f64
}

#[test]
fn steady_wind_pushes_the_hovering_vehicle_downwind_by_drag_over_position_stiffness() {
    // Rotor drag F = d_h w = 0.15 × 2 = 0.3 N along x_E; the PD position loop (no integral)
    // balances it at e = F / (m K_p) = 0.3 / (0.624 × 4) = 0.1202 m downwind.
    let mut c = FlightConditions::default();
    c.air.drag_horizontal = 0.15;
    c.air.mean_wind_e = [2.0, 0.0, 0.0];
    let run = fly(hover(Configuration::Unfolded, 12.0), &c);
    let e = final_offset(&run);
    let want = 0.3 / (0.624 * 4.0);
    assert!((e.x - want).abs() < 0.01 * want, "offset {e} vs {want}");
    // Leaning 2.8° into the wind tilts the drag matrix: (d_v − d_h)(z_B · w) z_B lifts the
    // vehicle by ≈ 0.01 N / (m K_p) ≈ 4 mm.
    assert!(e.y.abs() < 1e-3 && e.z.abs() < 0.01, "{e}");
}

#[test]
fn a_dropped_payload_leaves_the_vehicle_above_its_reference_by_the_lost_weight_over_stiffness() {
    // The controller keeps the payload's mass m_Σ + m_D: thrust (m_Σ + m_D)(g + K_p e) on
    // m_Σ balances at e = −m_D g / ((m_Σ + m_D) K_p) = −0.083 × 9.81 / (0.707 × 4) = −0.288 m
    // (the vehicle is above the reference: e = p − p_ref > 0).
    let run = fly(
        Scenario::PayloadDrop,
        &FlightConditions {
            // Any non-exact condition selects the realistic path; a tiny drag changes nothing.
            air: hinged_quad::comparison::conditions::Air {
                drag_vertical: 1e-9,
                ..Default::default()
            },
            ..FlightConditions::default()
        },
    );
    let before = run
        .samples
        .iter()
        .find(|s| (s.time - 1.9).abs() < 1e-9)
        .unwrap();
    assert!(
        (before.position - before.reference).norm() < 1e-3,
        "hovering before the drop"
    );
    let e = final_offset(&run);
    let want = 0.083 * 9.81 / (0.707 * 4.0);
    assert!((e.z - want).abs() < 0.05 * want, "offset {e} vs {want}");
    assert_eq!(
        run.summary.unintended_hinge_events, 0,
        "the folded arms stay folded"
    );
}

#[test]
fn latency_and_estimate_noise_cost_tracking_and_the_default_conditions_cost_nothing() {
    let s = Scenario::AttitudeRecovery {
        configuration: Configuration::Unfolded,
        tilt_deg: 45.0,
        axis_deg: 30.0,
        duration_s: 4.0,
    };
    let exact = fly(s, &FlightConditions::default()).summary;
    let mut late = FlightConditions::default();
    late.timing.actuation_latency_s = 0.03;
    let late = fly(s, &late).summary;
    assert!(
        late.position_error_max_m > exact.position_error_max_m * 1.05,
        "30 ms of latency: {} vs {}",
        late.position_error_max_m,
        exact.position_error_max_m
    );
    let mut noisy = FlightConditions::default();
    noisy.sensing.position_error = 0.02;
    noisy.sensing.position_error_correlation_s = 0.2;
    let noisy = fly(hover(Configuration::Unfolded, 4.0), &noisy).summary;
    let still = fly(
        hover(Configuration::Unfolded, 4.0),
        &FlightConditions::default(),
    )
    .summary;
    assert!(
        still.position_error_max_m < 1e-9,
        "{}",
        still.position_error_max_m
    );
    assert!(
        noisy.position_error_mean_m > 0.003,
        "2 cm of estimate error moves the vehicle: {}",
        noisy.position_error_mean_m
    );
}

#[test]
fn the_stress_scenarios_start_and_move_as_stated() {
    // Attitude recovery: body z at the stated tilt from z_E.
    let s = Scenario::AttitudeRecovery {
        configuration: Configuration::TwoArmsFolded13,
        tilt_deg: 60.0,
        axis_deg: 30.0,
        duration_s: 4.0,
    };
    let z = s.initial_attitude() * nalgebra::Vector3::z();
    assert!((z.z.acos().to_degrees() - 60.0).abs() < 1e-9);
    assert_eq!(s.start_configuration(), Configuration::TwoArmsFolded13);
    assert!(
        s.changes_shape(),
        "a conventional quadcopter cannot fly folded"
    );
    // Yaw spin-up: the peak rate mid-hold, and the total angle r (hold + ramp).
    let rate = 6.0;
    let spin = Scenario::YawSpinUp { yaw_rate: rate };
    let mid = SPIN_START + SPIN_RAMP + 0.5 * SPIN_HOLD;
    let (r, a) = spin.yaw_rate_and_acceleration(mid);
    assert!((r - rate).abs() < 1e-6 && a.abs() < 1e-3, "{r} {a}");
    let (r_up, _) = spin.yaw_rate_and_acceleration(SPIN_START + 0.5 * SPIN_RAMP);
    assert!(
        (r_up - 0.5 * rate).abs() < 1e-6,
        "half-way up the ramp: {r_up}"
    );
    let total = rate * (SPIN_HOLD + SPIN_RAMP);
    let end = spin.reference(spin.duration()).yaw;
    let wrapped = hinged_quad::control::wrap_angle(total);
    assert!((end - wrapped).abs() < 1e-9, "{end} vs {wrapped}");
    // Climb and stop: at rest at both ends, the height change in between.
    let climb = Scenario::ClimbAndStop {
        height: 2.0,
        duration: 1.0,
    };
    let top = climb.reference(2.0);
    assert!((top.position_e.z - 3.0).abs() < 1e-12 && top.velocity_e.norm() < 1e-12);
    // Peak vertical speed of the minimum-jerk move: 1.875 h / T.
    assert!((climb.reference(1.5).velocity_e.z - 3.75).abs() < 1e-12);
}

#[test]
fn scenario_files_round_trip_and_bad_ones_name_the_scenario_and_field() {
    let file = ScenarioFile {
        scenario: Scenario::stress_set(),
    };
    let text = toml::to_string(&file).unwrap();
    assert_eq!(ScenarioFile::parse(&text).unwrap(), file);
    let bad = "[[scenario]]\nkind = \"yaw_spin_up\"\nyaw_rate = 6\n\n[[scenario]]\nkind = \"climb_and_stop\"\nheight = 2\nduration = 0.01\n";
    let e = ScenarioFile::parse(bad).unwrap_err();
    assert!(
        e.contains("scenario 2") && e.contains("climb_and_stop.duration"),
        "{e}"
    );
    let e = ScenarioFile::parse("[[scenario]]\nkind = \"loop\"\n").unwrap_err();
    assert!(e.contains("loop"), "{e}");
    let e = ScenarioFile::parse(
        "[[scenario]]\nkind = \"attitude_recovery\"\nconfiguration = \"folded\"\ntilt_deg = 10\n",
    )
    .unwrap_err();
    assert!(e.contains("unknown configuration `folded`"), "{e}");
}

fn small_campaign(runs: usize) -> Campaign {
    Campaign {
        name: "test".into(),
        runs,
        seed: 11,
        scenario: vec![
            Scenario::ClimbAndStop {
                height: 2.0,
                duration: 1.0,
            },
            Scenario::AttitudeRecovery {
                configuration: Configuration::TwoArmsFolded24,
                tilt_deg: 60.0,
                axis_deg: 30.0,
                duration_s: 4.0,
            },
        ],
        ..Campaign::default()
    }
}

#[test]
fn shards_merged_equal_the_unsharded_campaign_byte_for_byte() {
    let v = vehicle();
    let c = small_campaign(9);
    let settings = RunSettings::default();
    let quiet = |_: usize, _: usize, _: &str| {};
    let (whole, _) = campaign::run_campaign(&v, &c, None, &settings, 2, &quiet).unwrap();
    let mut shards = Vec::new();
    for k in 1..=4 {
        let shard = Shard { index: k, count: 4 };
        let (out, _) = campaign::run_campaign(&v, &c, Some(shard), &settings, 1, &quiet).unwrap();
        assert!(out.draws.iter().all(|d| shard.includes(d.draw)));
        // Through the file format, as `merge` reads it.
        let text = report::campaign_json(&out);
        shards.push(serde_json::from_str(&text).unwrap());
    }
    shards.reverse();
    let merged = campaign::merge(shards).unwrap();
    assert_eq!(
        report::campaign_json(&merged),
        report::campaign_json(&whole)
    );
    assert_eq!(whole.runs, 9);
    assert_eq!(whole.draws.len(), 9);
    // The deterministic output does not depend on the number of threads.
    let (serial, _) = campaign::run_campaign(&v, &c, None, &settings, 1, &quiet).unwrap();
    assert_eq!(
        report::campaign_json(&serial),
        report::campaign_json(&whole)
    );
    // A missing shard is refused.
    let (one, _) = campaign::run_campaign(
        &v,
        &c,
        Some(Shard { index: 1, count: 2 }),
        &settings,
        2,
        &quiet,
    )
    .unwrap();
    let text = report::campaign_json(&one);
    let e = campaign::merge(vec![serde_json::from_str(&text).unwrap()]).unwrap_err();
    assert_eq!(e, campaign::MergeError::Missing { draw: 1 });
}

#[test]
fn the_campaign_json_has_the_documented_keys() {
    let v = vehicle();
    let c = small_campaign(4);
    let quiet = |_: usize, _: usize, _: &str| {};
    let (out, timing) =
        campaign::run_campaign(&v, &c, None, &RunSettings::default(), 2, &quiet).unwrap();
    assert_eq!(timing.len(), 8, "two allocators on four draws");
    let j: serde_json::Value = serde_json::from_str(&report::campaign_json(&out)).unwrap();
    assert_eq!(j["runs"], 4);
    for a in ["qp_active_set", "hierarchical"] {
        let m = &j["allocators"][a]["position_error_max_m"];
        for k in ["median", "p95", "worst"] {
            assert!(m[k].as_f64().is_some(), "{a} {k}: {m}");
        }
    }
    // The report: both figures, one line per allocator in every distribution panel.
    let dir = std::env::temp_dir().join(format!(
        "hinged-quad-campaign-report-{}",
        std::process::id()
    ));
    let files = report::write_campaign_report(&dir, &out, &timing, true).unwrap();
    assert_eq!(files.len(), 5, "{files:?}");
    let svg = std::fs::read_to_string(dir.join("plots/campaign_distributions.svg")).unwrap();
    assert!(
        svg.starts_with("<svg") && svg.contains("qp_active_set") && svg.contains("hierarchical")
    );
    let svg = std::fs::read_to_string(dir.join("plots/campaign_paired.svg")).unwrap();
    assert!(svg.contains("qp_active_set − hierarchical"));
    let md = std::fs::read_to_string(dir.join("campaign.md")).unwrap();
    assert!(md.contains("| qp_active_set | 4 |"), "{md}");
    let _ = std::fs::remove_dir_all(&dir);
    let paired = j["paired"].as_array().unwrap();
    assert!(!paired.is_empty());
    for k in ["a", "b", "metric", "median_difference", "p_value"] {
        assert!(!paired[0][k].is_null(), "{k}");
    }
}

#[test]
fn the_qp_tracks_the_climb_and_stop_better_than_the_hierarchical_clamp() {
    // The finding of the default campaign (README, "Campaigns"): on the 2 m climb in 1 s the
    // thrust bounds bind; the hierarchical clamp gives up τ_z and then the attitude torques
    // in its fixed order, the QP trades the wrench error in its metric and keeps the
    // position. Pinned on 24 draws of that scenario alone (every pair differs in the same
    // direction: exact p = 2/2²⁴).
    let c = Campaign {
        runs: 24,
        scenario: vec![Scenario::ClimbAndStop {
            height: 2.0,
            duration: 1.0,
        }],
        ..Campaign::default()
    };
    let quiet = |_: usize, _: usize, _: &str| {};
    let (out, _) =
        campaign::run_campaign(&vehicle(), &c, None, &RunSettings::default(), 2, &quiet).unwrap();
    let find = |metric: &str| {
        out.statistics
            .paired
            .iter()
            .find(|p| p.metric == metric && p.scenario == "all")
            .unwrap()
    };
    let pos = find("position_error_max_m");
    assert_eq!(
        (pos.a.as_str(), pos.b.as_str()),
        ("qp_active_set", "hierarchical")
    );
    assert!(pos.p_value < 1e-4, "{pos:?}");
    assert_eq!(pos.better.as_deref(), Some("qp_active_set"), "{pos:?}");
    assert!(pos.median_difference < -0.2, "{pos:?}");
    let qp = &out.statistics.allocators["qp_active_set"];
    let hier = &out.statistics.allocators["hierarchical"];
    assert!(
        qp.lost_tracking_share < hier.lost_tracking_share,
        "{qp:?} {hier:?}"
    );
}

#[test]
fn a_campaign_file_with_every_section_parses_and_its_errors_name_the_field() {
    let text = r#"
name = "gusty eights"
runs = 12
seed = 3
allocators = ["qp-active-set", "hierarchical", "pinv"]
bounds = "paper"
folding_margin_nm = 0.005

[conditions.timing]
position_loop_hz = 50
actuation_latency_s = 0.002

[conditions.air]
drag_horizontal = 0.15
turbulence_sigma = [1.52, 1.52, 0.77]

[uncertainty]
body_mass = { normal = 0.03 }
gust_speed = { uniform = 2.0 }
kappa = "fixed"

[[scenario]]
kind = "figure_eight"
omega = 2.75
cycles = 1
"#;
    let c = Campaign::parse(text).unwrap();
    assert_eq!(c.runs, 12);
    assert_eq!(c.flyers().unwrap().len(), 3);
    assert_eq!(c.uncertainty.kappa, Spread::Fixed);
    assert_eq!(c.uncertainty.body_mass, Spread::Normal(0.03));
    assert_eq!(c.conditions.timing.position_loop_hz, Some(50.0));
    assert_eq!(
        c.uncertainty.inertia,
        Uncertainty::default().inertia,
        "unset spreads keep their defaults"
    );
    // Unset conditions keep the lab's, at every depth.
    let lab = FlightConditions::paper_lab();
    assert_eq!(c.conditions.sensing, lab.sensing);
    assert_eq!(c.conditions.air.drag_vertical, lab.air.drag_vertical);
    assert_eq!(
        c.conditions.timing.position_latency_s,
        lab.timing.position_latency_s
    );
    assert_eq!(c.conditions.air.turbulence_sigma, [1.52, 1.52, 0.77]);
    let e = Campaign::parse("runs = 3\n[conditions.sensing]\ngyro_bias = -1\n").unwrap_err();
    assert!(e.contains("sensing.gyro_bias"), "{e}");
    let e = Campaign::parse("bounds = \"tight\"\n").unwrap_err();
    assert!(e.contains("tight"), "{e}");
}
