//! Validation of the multibody simulator against independent references.

use hinged_quad::configuration::FoldPattern;
use hinged_quad::folding_bounds::{FoldingBoundSettings, FoldingBounds, ForceModel};
use hinged_quad::geometry::Geometry;
use hinged_quad::mixer::Mixer;
use hinged_quad::simulation::{MultibodyModel, SimState, Simulator, SimulatorSettings, FOLDED};
use hinged_quad::{Configuration, VehicleParams};
use nalgebra::{UnitQuaternion, Vector3, Vector4};

fn model() -> MultibodyModel {
    MultibodyModel::new(&VehicleParams::experimental())
        .expect("derived body inertia is positive definite")
}

#[test]
fn the_derived_body_inertia_reproduces_the_measured_unfolded_inertia() {
    let m = model();
    let j = m.vehicle_inertia(&[0.0; 4]);
    assert!((j - m.params.inertia.unfolded).amax() < 1e-15);
    // The folded configurations follow from the geometry and agree with the file's measured
    // tensors: moments to 3 %, the two-arms product of inertia I_xy = −Σ m x y to 0.3 % with
    // the same sign (+1.068e-3 derived, +1.07e-3 in the file; the source prints −1.07e-3, a
    // CAD product P_xy = +Σ m x y).
    let j2 = m.vehicle_inertia(&[0.0, FOLDED, 0.0, FOLDED]);
    let measured = m.params.inertia.two_arms_folded_24;
    for k in 0..3 {
        assert!(
            (j2[(k, k)] - measured[(k, k)]).abs() < 0.03 * measured[(k, k)],
            "J_2f[{k}][{k}]"
        );
    }
    assert!((j2[(0, 1)] - measured[(0, 1)]).abs() < 0.003 * measured[(0, 1)].abs());
    assert!(j2[(0, 1)] > 0.0 && measured[(0, 1)] > 0.0);
}

#[test]
fn with_hinges_locked_it_matches_a_single_rigid_body() {
    let m = model();
    let settings = SimulatorSettings {
        hinges_locked: true,
        motor_time_constant: 1e-9,
        ..SimulatorSettings::default()
    };
    let u = [1.9, 1.4, 1.7, 1.2];
    let mut sim = Simulator::new(
        m.clone(),
        settings,
        SimState::at_rest(Vector3::zeros(), FoldPattern::UNFOLDED, u),
    );
    let p = VehicleParams::<f64>::experimental();
    let g = Geometry::new(&p, FoldPattern::UNFOLDED);
    let mixer = Mixer::from_geometry(&g, &p.propeller).matrix;
    let j = m.vehicle_inertia(&[0.0; 4]);
    let jinv = j.try_inverse().unwrap();
    let mass = p.total_mass(false);
    let wrench = mixer * Vector4::from(u);
    let start = sim.vehicle_state();
    // Reference: one rigid body, RK4 on (x, v, R, ω) with the same step.
    let (mut x, mut v, mut q, mut w) = (
        start.position_e,
        start.velocity_e,
        start.attitude,
        start.angular_velocity_b,
    );
    let h = settings.step;
    let deriv = |q: &UnitQuaternion<f64>, w: &Vector3<f64>| {
        let acc = q * Vector3::new(0.0, 0.0, wrench[0]) / mass - Vector3::new(0.0, 0.0, p.gravity);
        let tau = Vector3::new(wrench[1], wrench[2], wrench[3]);
        (acc, jinv * (tau - w.cross(&(j * w))))
    };
    for _ in 0..(1.0 / h).round() as usize {
        sim.step(&u);
        let (a1, b1) = deriv(&q, &w);
        let (q2, w2) = (
            q * UnitQuaternion::from_scaled_axis(w * h / 2.0),
            w + b1 * h / 2.0,
        );
        let (a2, b2) = deriv(&q2, &w2);
        let (q3, w3) = (
            q * UnitQuaternion::from_scaled_axis(w2 * h / 2.0),
            w + b2 * h / 2.0,
        );
        let (a3, b3) = deriv(&q3, &w3);
        let (q4, w4) = (q * UnitQuaternion::from_scaled_axis(w3 * h), w + b3 * h);
        let (a4, b4) = deriv(&q4, &w4);
        let vel = (v + (v + a1 * h / 2.0) * 2.0 + (v + a2 * h / 2.0) * 2.0 + (v + a3 * h)) / 6.0;
        x += vel * h;
        v += (a1 + a2 * 2.0 + a3 * 2.0 + a4) * h / 6.0;
        q *= UnitQuaternion::from_scaled_axis((w + w2 * 2.0 + w3 * 2.0 + w4) * h / 6.0);
        w += (b1 + b2 * 2.0 + b3 * 2.0 + b4) * h / 6.0;
    }
    let s = sim.vehicle_state();
    // After 1 s of tumbling: same position (1e-5 m) and attitude (1e-5 rad).
    assert!((s.position_e - x).norm() < 1e-5, "{} vs {x}", s.position_e);
    assert!(
        s.attitude.angle_to(&q) < 1e-5,
        "attitude differs by {}",
        s.attitude.angle_to(&q)
    );
    assert!(
        (s.angular_velocity_b - w).norm() < 1e-4,
        "{} vs {w}",
        s.angular_velocity_b
    );
}

#[test]
fn without_gravity_and_thrust_momentum_is_conserved_and_energy_between_impacts() {
    let m = model();
    let settings = SimulatorSettings {
        gravity: false,
        ..SimulatorSettings::default()
    };
    // Free arms halfway, body tumbling: the arms swing and hit their stops (inelastic: energy
    // drops), angular momentum is conserved throughout.
    let mut s0 = SimState::at_rest(Vector3::zeros(), FoldPattern::UNFOLDED, [0.0; 4]);
    s0.hinge_angle = [0.7, 0.3, 1.1, 0.5];
    s0.angular_velocity = Vector3::new(0.8, -0.5, 2.0);
    let mut sim = Simulator::new(m.clone(), settings, s0);
    let h0 = sim.angular_momentum();
    let e0 = sim.energy();
    let mut worst_step = 0.0f64;
    let mut impacts = 0;
    let mut on_stop = [false; 4];
    for _ in 0..(10.0 / settings.step).round() as usize {
        let before = sim.angular_momentum();
        let speed_before = sim.state.hinge_rate;
        sim.step(&[0.0; 4]);
        worst_step = worst_step.max((sim.angular_momentum() - before).norm() / h0.norm());
        for i in 0..4 {
            let now = sim.resting_on_stop(i);
            if now && !on_stop[i] && speed_before[i].abs() > 1e-3 {
                impacts += 1;
            }
            on_stop[i] = now;
        }
    }
    println!(
        "worst single-step change {worst_step:e}, {impacts} impacts, hinges {:?}",
        sim.state.hinge_angle
    );
    assert!(impacts >= 4, "the test needs impacts: {impacts}");
    let dh = (sim.angular_momentum() - h0).norm() / h0.norm();
    println!("with impacts: angular momentum {dh:e} relative over 10 s");
    // Contact switches and impacts are resolved at step ends, so a step across one is only
    // first-order accurate: over 10 s of tumbling with 30 impacts the drift is 5.1e-5
    // relative (measured; asserted below 1e-4), against 9e-12 without impacts (below).
    assert!(
        dh < 1e-4,
        "angular momentum drifted by {dh:e} relative over 10 s"
    );
    assert!(sim.energy() <= e0 * (1.0 + 1e-9), "energy grew");
    // Free arms swinging without reaching a stop: energy and momentum both conserved.
    let mut s1 = SimState::at_rest(Vector3::zeros(), FoldPattern::UNFOLDED, [0.0; 4]);
    s1.hinge_angle = [0.8; 4];
    s1.hinge_rate = [0.02, -0.03, 0.01, -0.02];
    s1.angular_velocity = Vector3::new(0.01, -0.01, 0.02);
    let mut sim = Simulator::new(m, settings, s1);
    let e0 = sim.energy();
    let h0 = sim.angular_momentum();
    let mut touched = false;
    for _ in 0..(10.0 / settings.step).round() as usize {
        sim.step(&[0.0; 4]);
        touched |= sim
            .state
            .hinge_angle
            .iter()
            .any(|b| *b <= 0.0 || *b >= FOLDED);
    }
    assert!(!touched, "the test needs a motion without impacts");
    let de = (sim.energy() - e0).abs() / e0;
    let dh = (sim.angular_momentum() - h0).norm() / h0.norm();
    println!("free swing: energy {de:e}, angular momentum {dh:e} relative over 10 s");
    // Measured 3.9e-15 and 9.4e-12 (README).
    assert!(
        de < 4e-14 && dh < 1e-10,
        "energy {de:e}, angular momentum {dh:e} relative over 10 s"
    );
}

#[test]
fn the_stop_torque_agrees_with_the_folding_bound_model_near_hover() {
    let m = model();
    let p = VehicleParams::<f64>::experimental();
    for cfg in [
        Configuration::Unfolded,
        Configuration::TwoArmsFolded24,
        Configuration::FourArmsFolded,
    ] {
        let fold = cfg.fold_pattern();
        let beta: [f64; 4] = core::array::from_fn(|i| if fold.is_folded(i) { FOLDED } else { 0.0 });
        // G from the model with the simulator's own inertia and the full thrust vector.
        let mut pp = p;
        pp.inertia.unfolded = m.vehicle_inertia(&beta);
        let g = Geometry::new(&pp, fold);
        let mixer = Mixer::from_geometry(&g, &pp.propeller);
        let settings = FoldingBoundSettings {
            force_model: ForceModel::FullThrustVector,
            ..Default::default()
        };
        let bounds =
            FoldingBounds::new(&pp, &g, &mixer, &m.vehicle_inertia(&beta), &settings).unwrap();
        let mut worst = 0.0f64;
        for k in 0..40 {
            let t = k as f64;
            let u: [f64; 4] = core::array::from_fn(|i| {
                let base = if fold.is_folded(i) { -1.2 } else { 2.5 };
                base + 0.4 * ((t * 1.7 + i as f64 * 2.3).sin())
            });
            let mut s = SimState::at_rest(Vector3::zeros(), fold, u);
            s.attitude =
                UnitQuaternion::from_euler_angles(0.1 * (t * 0.3).sin(), 0.1 * (t * 0.7).cos(), t);
            let omega = Vector3::new((t * 1.1).sin(), (t * 0.9).cos(), (t * 0.5).sin()) * 0.05;
            s.angular_velocity = omega;
            let settings = SimulatorSettings {
                motor_time_constant: 1e-9,
                ..SimulatorSettings::default()
            };
            let mut sim = Simulator::new(m.clone(), settings, s);
            sim.step(&u);
            let model_torque = bounds.hinge_torque * Vector4::from(u);
            for i in 0..4 {
                // G's sign convention: y_A·τ_r is the torque the arm exerts on the body; the stop
                // torque acts on the arm, so λ = −y_A·τ_r.
                let diff = (sim.stop_torque[i] + model_torque[i]).abs();
                worst = worst.max(diff);
            }
        }
        println!("{cfg}: worst |λ − (−H u)| = {worst:e} N m at |ω| ≤ 0.087 rad/s");
        // Measured 8.0e-7 (unfolded), 3.0e-6 (two arms), 3.0e-6 N m (four arms): the
        // second-order rate terms at |ω| ≤ 0.087 rad/s that the paper's bound leaves out.
        assert!(
            worst < 5e-6,
            "{cfg}: stop torque and folding-bound model differ by {worst:e} N m"
        );
    }
}

/// Time (s) until every arm in `arms` has reached `target`, from the state `s0` under the
/// constant command `u`.
fn time_to_reach(s0: SimState, u: [f64; 4], arms: &[usize], target: f64) -> f64 {
    let mut sim = Simulator::new(model(), SimulatorSettings::default(), s0);
    for _ in 0..8000 {
        sim.step(&u);
        if arms
            .iter()
            .all(|i| (sim.state.hinge_angle[*i] - target).abs() < 1e-9)
        {
            return sim.state.time;
        }
    }
    f64::INFINITY
}

#[test]
fn arms_fold_and_unfold_in_times_of_the_order_of_the_papers() {
    let weight = 0.624 * 9.81;
    // Four arms at −1 N from hover thrusts (sec:vertGap: about 0.38 s).
    let hover = SimState::at_rest(Vector3::zeros(), FoldPattern::UNFOLDED, [weight / 4.0; 4]);
    let fold4 = time_to_reach(hover, [-1.0; 4], &[0, 1, 2, 3], FOLDED);
    // All four back at +1 N (about 0.25 s).
    let folded = SimState::at_rest(Vector3::zeros(), FoldPattern::ALL_FOLDED, [-1.0; 4]);
    let unfold4 = time_to_reach(folded, [1.0; 4], &[0, 1, 2, 3], 0.0);
    // Arms 2 and 4 at f_des = −1.5 N while 1 and 3 carry the weight (sec:tunnel: 0.25 s).
    let fold2 = time_to_reach(
        hover,
        [weight / 2.0, -1.5, weight / 2.0, -1.5],
        &[1, 3],
        FOLDED,
    );
    // And back with hover thrust (0.5 s).
    let two = SimState::at_rest(
        Vector3::zeros(),
        Configuration::TwoArmsFolded24.fold_pattern(),
        [weight / 2.0, -1.5, weight / 2.0, -1.5],
    );
    let unfold2 = time_to_reach(two, [weight / 4.0; 4], &[1, 3], 0.0);
    println!("fold four {fold4:.3} s, unfold four {unfold4:.3} s, fold two {fold2:.3} s, unfold two {unfold2:.3} s");
    // Measured 0.317, 0.298, 0.196, 0.290 s (README: 0.20–0.32 s), pinned to 5 ms; the
    // paper's (0.38, 0.25, 0.25, 0.5 s) are within a factor of 1.8 of them.
    for (t, measured, paper) in [
        (fold4, 0.317, 0.38),
        (unfold4, 0.298, 0.25),
        (fold2, 0.196, 0.25),
        (unfold2, 0.290, 0.5),
    ] {
        assert!(
            (t - measured).abs() < 5e-3,
            "{t} s vs the measured {measured} s"
        );
        assert!(
            t > paper / 1.8 && t < paper * 1.8,
            "{t} s vs the paper's {paper} s"
        );
    }
}

/// The composite-rigid-body reduction and the general ten-speed equations are the same
/// mechanics: a flight that holds, releases (two arms fold under reversed thrust), impacts
/// and holds again ends in the same state on both paths.
#[test]
fn the_composite_rigid_body_path_and_the_general_path_fly_the_same_fold() {
    let w = 0.624 * 9.81 / 4.0;
    let fly = |composite_rigid_body: bool| {
        let settings = SimulatorSettings {
            composite_rigid_body,
            ..SimulatorSettings::default()
        };
        let mut sim = Simulator::new(
            model(),
            settings,
            SimState::at_rest(Vector3::new(0.0, 0.0, 2.0), FoldPattern::UNFOLDED, [w; 4]),
        );
        for k in 0..1500 {
            let cmd = if k < 300 {
                [w * 1.02, w, w * 0.98, w]
            } else {
                [2.0 * w, -1.0, 2.0 * w, -1.0]
            };
            sim.step(&cmd);
        }
        sim.state
    };
    let fast = fly(true);
    let slow = fly(false);
    assert!(fast.hinge_angle[1] == FOLDED && fast.hinge_angle[3] == FOLDED);
    assert!(fast.hinge_angle[0] == 0.0 && fast.hinge_angle[2] == 0.0);
    assert!(
        (fast.position - slow.position).norm() < 1e-7,
        "{} vs {}",
        fast.position,
        slow.position
    );
    assert!((fast.velocity - slow.velocity).norm() < 1e-7);
    assert!(fast.attitude.angle_to(&slow.attitude) < 1e-7);
    assert!((fast.angular_velocity - slow.angular_velocity).norm() < 1e-6);
}

/// The vehicle file's `J_{Σ,2f+D}` is the authors' approximation `J_{Σ,2f} + diag(1e-3, 1e-3, 0)`
/// (`experimental-vehicle.md`); a 0.083 kg box 0.157 m below the body adds more than that
/// (its parallel-axis term alone is ≈ 1.3e-3 about x and y), and the box's own inertia is
/// unknown, so the simulator holds the box as a point mass. Check: the two-body (reduced-mass) parallel-axis theorem on the geometry-derived
/// two-arms vehicle gives the simulator's inertia, and the file's approximation is within 25 %.
#[test]
fn the_payload_is_held_as_a_point_mass_below_the_body() {
    let p = VehicleParams::experimental();
    let bare = model();
    let m = MultibodyModel::with_payload(&p).expect("the experimental vehicle has a payload");
    let pl = p.payload.unwrap();
    let beta = [0.0, FOLDED, 0.0, FOLDED];
    let m0 = p.total_mass(false);
    let mu = m0 * pl.mass / (m0 + pl.mass);
    let d = pl.com_from_body_com - bare.vehicle_com(&beta);
    let expected = bare.vehicle_inertia(&beta)
        + (nalgebra::Matrix3::identity() * d.norm_squared() - d * d.transpose()) * mu;
    let j = m.vehicle_inertia(&beta);
    assert!((j - expected).amax() < 1e-12, "{j} vs {expected}");
    for k in 0..3 {
        let file = pl.vehicle_inertia[(k, k)];
        assert!(
            (j[(k, k)] - file).abs() < 0.25 * file,
            "J[{k}][{k}] = {} vs file {file}",
            j[(k, k)]
        );
    }
    assert!((m.total_mass() - p.total_mass(true)).abs() < 1e-12);
    assert!(MultibodyModel::with_payload(&VehicleParams { payload: None, ..p }).is_none());
}

/// What the folding bounds leave out (`ω²` terms): spinning about `z_B` at rate `r`, each arm's
/// centre of mass needs the centripetal acceleration `−r² ρ_i` (`ρ_i` its horizontal offset
/// from the vehicle's centre of mass), and since it sits `d_z` above its hinge that takes a
/// hinge torque `y_i · ((r_i − h_i) × m_A (−r² ρ_i))` that `G u` does not contain: 3.6 mN m
/// at 5 rad/s, 2.8 mN m at the 4.4 rad/s the figure eight's yaw reaches at ω = 2.75 — the
/// size of the folding margin the comparison needs (δ = 5 mN m) to keep every arm on its stop.
#[test]
fn the_stop_torque_at_a_yaw_rate_differs_from_g_u_by_the_centripetal_term() {
    let m = model();
    let p = VehicleParams::<f64>::experimental();
    let w = p.total_mass(false) * p.gravity / 4.0;
    let torque_at = |rate: f64| {
        let mut s = SimState::at_rest(Vector3::zeros(), FoldPattern::UNFOLDED, [w; 4]);
        s.angular_velocity = Vector3::new(0.0, 0.0, rate);
        let settings = SimulatorSettings {
            motor_time_constant: 1e-9,
            ..SimulatorSettings::default()
        };
        let mut sim = Simulator::new(m.clone(), settings, s);
        sim.step(&[w; 4]);
        sim.stop_torque
    };
    let still = torque_at(0.0);
    let rate = 5.0;
    let spinning = torque_at(rate);
    let c = m.vehicle_com(&[0.0; 4]);
    let mut largest: f64 = 0.0;
    for i in 0..4 {
        let com = m.arm_com(i, 0.0);
        let hinge = com + m.body_from_arm(i, 0.0) * p.hinge_from_arm_com;
        let rho = Vector3::new(com.x - c.x, com.y - c.y, 0.0);
        let y = m.body_from_arm(i, 0.0).column(1).into_owned();
        let expected = y.dot(&((com - hinge).cross(&(-rho * rate * rate * p.arm_mass))));
        let got = spinning[i] - still[i];
        assert!(
            (got - expected).abs() < 0.05 * expected.abs(),
            "arm {}: Δλ = {got:e}, centripetal term {expected:e}",
            i + 1
        );
        largest = largest.max(got.abs());
    }
    println!("largest centripetal hinge torque at 5 rad/s: {largest:e} N m");
    assert!((0.003..0.005).contains(&largest), "{largest:e} N m");
}

/// The flight model of `params` with the exact locked-arm bound and the inertias the
/// simulator's bodies have.
fn exact_model_with_derived_inertias() -> hinged_quad::VehicleModel<f64> {
    let mut p = VehicleParams::<f64>::experimental();
    p.inertia.source = hinged_quad::InertiaSource::Derived;
    hinged_quad::VehicleModel::with_settings(p, FoldingBoundSettings::EXACT).unwrap()
}

/// The simulator's stop torques `λ_i` (on the arm, about its hinge axis) at one instant: the
/// state `s` with thrusts `u`, hinges welded so that every arm's constraint torque exists
/// whatever its sign; `composite` picks the composite-rigid-body evaluation or the general
/// ten-speed equations.
fn stop_torques_at(m: &MultibodyModel, s: SimState, u: [f64; 4], composite: bool) -> [f64; 4] {
    let settings = SimulatorSettings {
        motor_time_constant: 1e-12,
        reversal_delay: 0.0,
        hinges_locked: true,
        composite_rigid_body: composite,
        ..SimulatorSettings::default()
    };
    let mut sim = Simulator::new(m.clone(), settings, s);
    // The stop torques of a step are those of its first evaluation, at `s` with the motors
    // at `u` (a time constant of 1e-12 s reaches the command within the step's update).
    sim.step(&u);
    sim.stop_torque
}

proptest::proptest! {
    #![proptest_config(proptest::prelude::ProptestConfig::with_cases(96))]

    /// The exact locked-arm bound against the simulator (an independent computation: Kane's
    /// equations of the five bodies, or their composite rigid body): for any configuration,
    /// attitude, angular velocity up to 10 rad/s and thrusts in the box, each arm's holding torque
    /// `−s_i λ_i` equals `G_i u − c_i(ω)` to 1e-12 N m when both use the same inertias (the
    /// issue asked for 1e-9; measured below 1e-13).
    #[test]
    fn stop_torques_equal_the_exact_bound_at_any_angular_velocity(
        k in 0usize..5,
        w in proptest::array::uniform3(-1.0f64..1.0),
        speed in 0.0f64..10.0,
        unit in proptest::array::uniform4(0.0f64..1.0),
        euler in proptest::array::uniform3(-3.0f64..3.0),
    ) {
        let cfg = Configuration::ALL[k];
        let model = exact_model_with_derived_inertias();
        let cm = model.configuration(cfg).unwrap();
        let p = model.params;
        let m = if cfg.holds_payload() {
            MultibodyModel::with_payload(&p).unwrap()
        } else {
            MultibodyModel::new(&p).unwrap()
        };
        let fold = cfg.fold_pattern();
        // Thrusts in the configuration's box: forward propellers on unfolded arms, reversed
        // ones on folded arms (the mixer's κ is the direction's).
        let u: [f64; 4] = core::array::from_fn(|i| {
            if fold.is_folded(i) { p.propeller.thrust_min * unit[i] } else { p.propeller.thrust_max * unit[i] }
        });
        let n = Vector3::from(w);
        let omega = if n.norm() > 1e-9 { n.normalize() * speed } else { Vector3::zeros() };
        let mut s = SimState::at_rest(Vector3::zeros(), fold, u);
        s.attitude = UnitQuaternion::from_euler_angles(euler[0], euler[1], euler[2]);
        s.angular_velocity = omega;
        let expected = cm.folding_bounds.holding_torques(&Vector4::from(u), &omega);
        for composite in [true, false] {
            let lambda = stop_torques_at(&m, s, u, composite);
            for i in 0..4 {
                let sign = if fold.is_folded(i) { 1.0 } else { -1.0 };
                let holding = -sign * lambda[i];
                proptest::prop_assert!(
                    (holding - expected[i]).abs() < 1e-12,
                    "{cfg} arm {} (composite {composite}): simulator {holding:e}, G u − c(ω) {:e}, |ω| {speed}",
                    i + 1,
                    expected[i]
                );
            }
        }
    }
}

/// The flight model's holding torque `G u − c(ω)` with the vehicle's own (measured) inertias
/// against the simulator's stop torques, which integrate the parts (issue: a measured tensor
/// of the wrong sign made the two differ by 0.18 N m with two arms folded). What is left is
/// the measured inertias' own disagreement with the parts (moments within 3.4 %, see
/// `inertia_consistency`), over the whole thrust box and |ω| ≤ 5 rad/s.
#[test]
fn the_flight_model_s_holding_torque_agrees_with_the_parts_in_every_configuration() {
    let p = VehicleParams::<f64>::experimental();
    let model = hinged_quad::VehicleModel::with_settings(p, FoldingBoundSettings::EXACT).unwrap();
    // Measured over 4000 states per configuration (printed below); asserted a little above.
    let limits = [1e-12, 3.0e-3, 3.0e-3, 1.5e-3, 2.0e-3];
    let mut seed = 0x9e37_79b9_7f4a_7c15u64;
    let mut uniform = move || {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        (seed >> 11) as f64 / (1u64 << 53) as f64
    };
    for (cfg, limit) in Configuration::ALL.into_iter().zip(limits) {
        let cm = model.configuration(cfg).unwrap();
        let m = if cfg.holds_payload() {
            MultibodyModel::with_payload(&p).unwrap()
        } else {
            MultibodyModel::new(&p).unwrap()
        };
        let fold = cfg.fold_pattern();
        let mut worst = 0.0f64;
        for _ in 0..4000 {
            let u: [f64; 4] = core::array::from_fn(|i| {
                let f = uniform();
                if fold.is_folded(i) {
                    p.propeller.thrust_min * f
                } else {
                    p.propeller.thrust_max * f
                }
            });
            let dir = Vector3::new(uniform() - 0.5, uniform() - 0.5, uniform() - 0.5);
            let omega = dir.normalize() * (5.0 * uniform());
            let mut s = SimState::at_rest(Vector3::zeros(), fold, u);
            s.angular_velocity = omega;
            let lambda = stop_torques_at(&m, s, u, true);
            let model_torque = cm.folding_bounds.holding_torques(&Vector4::from(u), &omega);
            for i in 0..4 {
                let sign = if fold.is_folded(i) { 1.0 } else { -1.0 };
                worst = worst.max((-sign * lambda[i] - model_torque[i]).abs());
            }
        }
        println!("{cfg}: largest |flight model − parts| = {worst:.3e} N m (asserted ≤ {limit:e})");
        assert!(worst <= limit, "{cfg}: {worst:e} N m");
    }
}
