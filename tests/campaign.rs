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

#[test]
fn a_campaign_file_may_change_a_spread_s_kind() {
    // Laid over the default `{ normal = 0.03 }` key by key, this was a table of both kinds and
    // refused on 299cf6b ("wanted exactly 1 element").
    let c = Campaign::parse("[uncertainty]\nbody_mass = { uniform = 0.05 }\ninertia = \"fixed\"\n")
        .unwrap();
    assert_eq!(c.uncertainty.body_mass, Spread::Uniform(0.05));
    assert_eq!(c.uncertainty.inertia, Spread::Fixed);
    assert_eq!(c.uncertainty.kappa, Uncertainty::default().kappa);
    let c = Campaign::parse("[uncertainty]\nmean_wind_speed = { normal = 0.2 }\n").unwrap();
    assert_eq!(c.uncertainty.mean_wind_speed, Spread::Normal(0.2));
    // Still one kind per spread, and unknown kinds are named.
    let e =
        Campaign::parse("[uncertainty]\nkappa = { normal = 0.1, uniform = 0.1 }\n").unwrap_err();
    assert!(e.contains("uncertainty.kappa"), "{e}");
    let e = Campaign::parse("[uncertainty]\nkappa = { cauchy = 0.1 }\n").unwrap_err();
    assert!(e.contains("cauchy"), "{e}");
}

#[test]
fn every_scenario_kind_refuses_a_key_it_does_not_have() {
    // On 299cf6b the kinds without parameters ignored any key (serde's internally tagged
    // unit variants): `payload_drop` with `mass_kg = 5` flew a plain payload drop.
    for (kind, rest) in [
        ("payload_drop", "mass_kg = 5"),
        ("tunnel", "speed = 3"),
        ("vertical_gap", "height = 2"),
        ("payload", "mass_kg = 1"),
        ("figure_eight", "omega = 2.0\ncycles = 1\nradius = 2"),
        ("yaw_spin_up", "yaw_rate = 3\nramp = 1"),
        ("climb_and_stop", "height = 1\nduration = 1\nspeed = 2"),
        (
            "attitude_recovery",
            "configuration = \"unfolded\"\ntilt_deg = 10\nroll = 1",
        ),
    ] {
        let text = format!("[[scenario]]\nkind = \"{kind}\"\n{rest}\n");
        let e = ScenarioFile::parse(&text).unwrap_err();
        let key = rest.lines().last().unwrap().split(' ').next().unwrap();
        assert!(
            e.contains("unknown field") && e.contains(key),
            "{kind}: {e}"
        );
        // The same in a campaign file, and in JSON (as merge reads a campaign back).
        let e = Campaign::parse(&text).unwrap_err();
        assert!(e.contains(key), "{kind} in a campaign: {e}");
        let json = format!("{{\"kind\": \"{kind}\", \"{key}\": 1}}");
        assert!(serde_json::from_str::<Scenario>(&json).is_err(), "{json}");
    }
    // Every kind without a stray key still reads, with its defaults.
    let file = ScenarioFile::parse(
        "[[scenario]]\nkind = \"tunnel\"\n[[scenario]]\nkind = \"payload_drop\"\n[[scenario]]\nkind = \"attitude_recovery\"\nconfiguration = \"unfolded\"\ntilt_deg = 10\n",
    )
    .unwrap();
    assert_eq!(file.scenario[0], Scenario::Tunnel);
    assert_eq!(file.scenario[1], Scenario::PayloadDrop);
    assert_eq!(
        file.scenario[2],
        Scenario::AttitudeRecovery {
            configuration: Configuration::Unfolded,
            tilt_deg: 10.0,
            axis_deg: 30.0,
            duration_s: 4.0
        }
    );
}

#[test]
fn scenario_names_are_exact_and_two_scenarios_never_share_one() {
    let eight = |omega, cycles| Scenario::FigureEight { omega, cycles };
    // The rounded name where it is exact (every default name is unchanged) ...
    assert_eq!(eight(2.75, 10).name(), "figure_eight_w2.75");
    assert_eq!(
        Scenario::ClimbAndStop {
            height: 2.0,
            duration: 1.0
        }
        .name(),
        "climb_and_stop_h2.0_d1.0"
    );
    assert_eq!(
        Scenario::stress_set()[0].name(),
        "attitude_recovery_unfolded_t60"
    );
    // ... and the exact value where rounding would merge two scenarios (on 299cf6b both
    // were `figure_eight_w2.75`, and their runs wrote one file).
    assert_eq!(eight(2.751, 10).name(), "figure_eight_w2.751");
    assert_ne!(eight(2.751, 10).name(), eight(2.754, 10).name());
    assert_eq!(
        Scenario::YawSpinUp { yaw_rate: 6.04 }.name(),
        "yaw_spin_up_r6.04"
    );
    // Two different scenarios with one name (the cycles are not in it) are refused, in a
    // scenario file and in a campaign; the same scenario twice is one scenario.
    let text = "[[scenario]]\nkind = \"figure_eight\"\nomega = 2.75\ncycles = 1\n\n[[scenario]]\nkind = \"figure_eight\"\nomega = 2.75\ncycles = 2\n";
    let e = ScenarioFile::parse(text).unwrap_err();
    assert!(
        e.contains("scenarios 1 and 2") && e.contains("figure_eight_w2.75"),
        "{e}"
    );
    assert!(Campaign::parse(text)
        .unwrap_err()
        .contains("figure_eight_w2.75"));
    let twice = "[[scenario]]\nkind = \"tunnel\"\n\n[[scenario]]\nkind = \"tunnel\"\n";
    assert!(ScenarioFile::parse(twice).is_ok());
}

/// A campaign of `runs` draws flown as two shards: the campaign, the vehicle and the shard
/// files.
fn two_shards(runs: usize) -> (Campaign, ComparisonVehicle, Vec<campaign::ShardFile>) {
    let v = vehicle();
    let c = Campaign {
        runs,
        scenario: vec![hover(Configuration::Unfolded, 0.5)],
        ..small_campaign(runs)
    };
    let quiet = |_: usize, _: usize, _: &str| {};
    let shards = (1..=2)
        .map(|k| {
            let shard = Shard { index: k, count: 2 };
            let (out, _) =
                campaign::run_campaign(&v, &c, Some(shard), &RunSettings::default(), 2, &quiet)
                    .unwrap();
            serde_json::from_str(&report::campaign_json(&out)).unwrap()
        })
        .collect();
    (c, v, shards)
}

/// Merges `shards` with the second one's fingerprint made for `vehicle` and `settings`
/// (its digest consistent: only the difference is left); the field merge names.
fn refused_field(
    shards: &[campaign::ShardFile],
    campaign: &Campaign,
    vehicle: &ComparisonVehicle,
    settings: &RunSettings,
) -> String {
    let mut other = shards[1].clone();
    other.campaign = campaign.clone();
    other.fingerprint = campaign::Fingerprint::new(campaign, vehicle, settings).unwrap();
    match campaign::merge(vec![shards[0].clone(), other]) {
        Err(campaign::MergeError::DifferentCampaign {
            input: 1, field, ..
        }) => field,
        other => panic!("not refused as another campaign: {other:?}"),
    }
}

#[test]
fn merging_shards_that_differ_in_any_single_setting_is_refused_naming_it() {
    use campaign::fingerprint::SettingsRecord;
    let (c, v, shards) = two_shards(4);
    assert!(campaign::merge(shards.clone()).is_ok());
    // Every run setting, one at a time: a number moved, a boolean flipped, `null` (an
    // infinite slew limit) made finite.
    let base = RunSettings::default();
    let record = serde_json::to_value(SettingsRecord::of(&base)).unwrap();
    let keys: Vec<String> = record.as_object().unwrap().keys().cloned().collect();
    assert_eq!(keys.len(), 20, "every setting of RunSettings is recorded");
    for key in keys {
        let mut changed = record.clone();
        let x = &mut changed[key.as_str()];
        *x = match x.clone() {
            serde_json::Value::Bool(b) => (!b).into(),
            serde_json::Value::Null => 50.0.into(),
            n => (n.as_f64().unwrap() * 0.5 + 1e-3).into(),
        };
        let settings = serde_json::from_value::<SettingsRecord>(changed)
            .unwrap()
            .settings();
        assert_ne!(settings, base, "{key}");
        let field = refused_field(&shards, &c, &v, &settings);
        assert_eq!(field, format!("fingerprint.settings.{key}"));
    }
    // Every vehicle parameter, one at a time (the same name: only the numbers differ).
    let experimental = hinged_quad::VehicleParams::<f64>::experimental();
    for f in hinged_quad::VehicleParams::<f64>::fields() {
        let mut params = experimental;
        let x = &mut (f.get_mut)(&mut params).unwrap()[0];
        *x = if *x == 0.0 { 1e-3 } else { *x * 1.001 };
        let file = hinged_quad::vehicle_file::Vehicle::new(
            hinged_quad::vehicle_file::EXPERIMENTAL_NAME,
            params,
        );
        let other = ComparisonVehicle::new(&file).unwrap();
        let field = refused_field(&shards, &c, &other, &base);
        assert!(
            field.starts_with(&format!("fingerprint.vehicle.{}", f.path)),
            "{}: {field}",
            f.path
        );
    }
    // The inertias' source and the vehicle's name.
    let mut derived = hinged_quad::vehicle_file::Vehicle::experimental();
    derived.params.inertia.source = hinged_quad::InertiaSource::Derived;
    let field = refused_field(
        &shards,
        &c,
        &ComparisonVehicle::new(&derived).unwrap(),
        &base,
    );
    assert_eq!(field, "fingerprint.vehicle.inertia.source");
    let mut renamed = v.clone();
    renamed.name = "another".into();
    let mut other = shards[1].clone();
    other.vehicle = "another".into();
    other.fingerprint = campaign::Fingerprint::new(&c, &renamed, &base).unwrap();
    let e = campaign::merge(vec![shards[0].clone(), other]).unwrap_err();
    assert!(
        matches!(e, campaign::MergeError::DifferentCampaign { ref field, .. } if field == "vehicle"),
        "{e}"
    );
    // Every part of the campaign table.
    let mut variants: Vec<(&str, Campaign)> = vec![
        (
            "campaign.name",
            Campaign {
                name: "other".into(),
                ..c.clone()
            },
        ),
        (
            "campaign.runs",
            Campaign {
                runs: 5,
                ..c.clone()
            },
        ),
        (
            "campaign.seed",
            Campaign {
                seed: 12,
                ..c.clone()
            },
        ),
        (
            "campaign.allocators",
            Campaign {
                allocators: vec!["qp_active_set".into()],
                ..c.clone()
            },
        ),
        (
            "campaign.folding_margin_nm",
            Campaign {
                folding_margin_nm: 0.001,
                ..c.clone()
            },
        ),
        (
            "campaign.bounds",
            Campaign {
                bounds: "paper".into(),
                ..c.clone()
            },
        ),
        (
            "campaign.scenario",
            Campaign {
                scenario: vec![hover(Configuration::Unfolded, 0.6)],
                ..c.clone()
            },
        ),
    ];
    let mut air = c.clone();
    air.conditions.air.drag_horizontal = 0.2;
    variants.push(("campaign.conditions.air.drag_horizontal", air));
    let mut spread = c.clone();
    spread.uncertainty.kappa = Spread::Uniform(0.1);
    variants.push(("campaign.uncertainty.kappa", spread));
    for (want, variant) in variants {
        let field = refused_field(&shards, &variant, &v, &base);
        assert!(field.starts_with(want), "{want}: {field}");
    }
}

#[test]
fn merge_checks_every_record_against_the_campaign() {
    let (_, _, shards) = two_shards(4);
    let merged = campaign::merge(shards.clone()).unwrap();
    assert_eq!(merged.runs, 4);
    let tampered = |edit: &dyn Fn(&mut campaign::ShardFile)| {
        let mut s = shards.clone();
        edit(&mut s[1]);
        campaign::merge(s).unwrap_err()
    };
    let record = |e: campaign::MergeError| match e {
        campaign::MergeError::Record { draw, message } => (draw, message),
        other => panic!("{other}"),
    };
    let (draw, m) = record(tampered(&|s| {
        *s.draws[0].parameters.get_mut("kappa").unwrap() += 1e-9
    }));
    assert!(draw == 1 && m.contains("parameters.kappa"), "{m}");
    let (_, m) = record(tampered(&|s| {
        s.draws[0].parameters.insert("extra".into(), 1.0);
    }));
    assert!(m.contains("parameters.extra"), "{m}");
    let (_, m) = record(tampered(&|s| {
        let qp = s.draws[0].results["qp_active_set"].clone();
        s.draws[0].results.insert("hierarchical paper".into(), qp);
    }));
    assert!(m.contains("allocators"), "{m}");
    let (_, m) = record(tampered(&|s| {
        s.draws[0]
            .results
            .get_mut("hierarchical")
            .unwrap()
            .insert("lost_tracking".into(), 0.5);
    }));
    assert!(m.contains("lost_tracking = 0.5"), "{m}");
    let (_, m) = record(tampered(&|s| {
        *s.draws[1]
            .results
            .get_mut("qp_active_set")
            .unwrap()
            .get_mut("yaw_error_max_deg")
            .unwrap() *= 0.5
    }));
    assert!(m.contains("digest"), "{m}");
    let e = tampered(&|s| s.fingerprint.digest = "fnv1a128:0".into());
    assert!(
        matches!(e, campaign::MergeError::Fingerprint { input: 1, .. }),
        "{e}"
    );
    let e = tampered(&|s| s.shard = Some(Shard { index: 1, count: 2 }));
    assert!(
        matches!(e, campaign::MergeError::Sharding { input: 1, .. }),
        "{e}"
    );
    let e = tampered(&|s| s.shard = None);
    assert!(e.to_string().contains("a whole campaign"), "{e}");
    // A text that is not a campaign.json is named too.
    let e = campaign::merge_texts(&["{}"]).unwrap_err();
    assert!(
        matches!(e, campaign::MergeError::Unreadable { input: 0, .. }),
        "{e}"
    );
    assert_eq!(
        campaign::merge_texts(&[]).unwrap_err(),
        campaign::MergeError::Empty
    );
}

#[test]
fn every_shipped_campaign_file_parses() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/campaigns");
    let mut files = Vec::new();
    let mut dirs = vec![root];
    while let Some(d) = dirs.pop() {
        for e in std::fs::read_dir(d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                dirs.push(p);
            } else if p.extension().is_some_and(|x| x == "toml") {
                files.push(p);
            }
        }
    }
    assert!(files.len() >= 8, "{files:?}");
    for f in files {
        let text = std::fs::read_to_string(&f).unwrap();
        if let Err(e) = Campaign::parse(&text) {
            panic!("{}: {e}", f.display());
        }
    }
}

#[test]
fn a_spread_that_takes_a_draw_out_of_the_conditions_range_is_refused_before_flying() {
    // Nominal mass error −0.5 and a 3σ spread of 0.45: a draw could reach −0.95, below the
    // −0.9 a plant keeps positive mass at; refused up front, not at that draw.
    let e = Campaign::parse(
        "[conditions.model_error]\nbody_mass = -0.5\n[uncertainty]\nbody_mass = { normal = 0.15 }\n",
    )
    .unwrap_err();
    assert!(e.contains("conditions.model_error.body_mass"), "{e}");
    let e = Campaign::parse("[conditions.air]\nmean_wind_e = [45.0, 0.0, 0.0]\n[uncertainty]\nmean_wind_speed = { uniform = 10.0 }\n")
        .unwrap_err();
    assert!(e.contains("air.mean_wind_e[0]"), "{e}");
    let e = Campaign::parse("[conditions.air]\nmean_wind_e = [1e6, 0.0, 0.0]\n").unwrap_err();
    assert!(
        e.contains("air.mean_wind_e[0]") && e.contains("implausible"),
        "{e}"
    );
}
