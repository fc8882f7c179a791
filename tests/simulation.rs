//! Validation of the multibody simulator against independent references.

use hinged_quad::configuration::FoldPattern;
use hinged_quad::folding_bounds::{FoldingBoundSettings, FoldingBounds, ForceModel};
use hinged_quad::geometry::Geometry;
use hinged_quad::mixer::Mixer;
use hinged_quad::simulation::{MultibodyModel, SimState, Simulator, SimulatorSettings, FOLDED};
use hinged_quad::{Configuration, VehicleParams};
use nalgebra::{Quaternion, UnitQuaternion, Vector3, Vector4};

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
    // Reference: one rigid body, classical RK4 on (x, v, q, ω) with the quaternion's four
    // components as coordinates (`q̇ = ½ q ⊗ (0, ω)`, rotations taken from q/|q|, normalised
    // after each step): fourth order like the simulator's RKMK4, but another scheme.
    let (mut x, mut v, mut q, mut w) = (
        start.position_e,
        start.velocity_e,
        *start.attitude.quaternion(),
        start.angular_velocity_b,
    );
    let h = settings.step;
    let deriv = |v: &Vector3<f64>, q: &Quaternion<f64>, w: &Vector3<f64>| {
        let r = UnitQuaternion::new_normalize(*q);
        let acc = r * Vector3::new(0.0, 0.0, wrench[0]) / mass - Vector3::new(0.0, 0.0, p.gravity);
        let tau = Vector3::new(wrench[1], wrench[2], wrench[3]);
        let q_dot = q * Quaternion::from_imag(*w) * 0.5;
        (*v, acc, q_dot, jinv * (tau - w.cross(&(j * w))))
    };
    for _ in 0..(1.0 / h).round() as usize {
        sim.step(&u);
        let k1 = deriv(&v, &q, &w);
        let k2 = deriv(
            &(v + k1.1 * (h / 2.0)),
            &(q + k1.2 * (h / 2.0)),
            &(w + k1.3 * (h / 2.0)),
        );
        let k3 = deriv(
            &(v + k2.1 * (h / 2.0)),
            &(q + k2.2 * (h / 2.0)),
            &(w + k2.3 * (h / 2.0)),
        );
        let k4 = deriv(&(v + k3.1 * h), &(q + k3.2 * h), &(w + k3.3 * h));
        x += (k1.0 + k2.0 * 2.0 + k3.0 * 2.0 + k4.0) * (h / 6.0);
        v += (k1.1 + k2.1 * 2.0 + k3.1 * 2.0 + k4.1) * (h / 6.0);
        q = (q + (k1.2 + k2.2 * 2.0 + k3.2 * 2.0 + k4.2) * (h / 6.0)).normalize();
        w += (k1.3 + k2.3 * 2.0 + k3.3 * 2.0 + k4.3) * (h / 6.0);
    }
    let q = UnitQuaternion::new_normalize(q);
    let s = sim.vehicle_state();
    println!(
        "welded vs one rigid body after 1 s: position {:e} m, attitude {:e} rad, rate {:e} rad/s, |ω| {} rad/s",
        (s.position_e - x).norm(),
        s.attitude.angle_to(&q),
        (s.angular_velocity_b - w).norm(),
        w.norm()
    );
    // After 1 s of tumbling (up to 11 rad/s): measured 5.5e-12 m, 1.6e-11 rad and 6.5e-15
    // rad/s (the second-order attitude step this simulator had: 7.0e-7 m, 1.9e-6 rad).
    assert!((s.position_e - x).norm() < 2e-11, "{} vs {x}", s.position_e);
    assert!(
        s.attitude.angle_to(&q) < 5e-11,
        "attitude differs by {}",
        s.attitude.angle_to(&q)
    );
    assert!(
        (s.angular_velocity_b - w).norm() < 1e-12,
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
    // relative (measured; asserted below 1e-4), against 8e-15 without impacts (below).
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
    // Measured 1.2e-14 and 8.2e-15 at |ω| ≤ 0.02 rad/s (README; round-off: the
    // second-order attitude step this simulator had gave 3.9e-15 and 9.4e-12).
    assert!(
        de < 4e-14 && dh < 4e-14,
        "energy {de:e}, angular momentum {dh:e} relative over 10 s"
    );
}

/// Largest relative change of the energy and of the angular momentum (about the centre of
/// mass, frame `E`) over `seconds` without gravity and thrust, and whether any arm touched a
/// stop on the way (a free hinge only: welded ones sit on their stops).
fn conservation(s0: SimState, settings: SimulatorSettings, seconds: f64) -> (f64, f64, bool) {
    let settings = SimulatorSettings {
        gravity: false,
        ..settings
    };
    let mut sim = Simulator::new(model(), settings, s0);
    let (e0, h0) = (sim.energy(), sim.angular_momentum());
    let (mut de, mut dh, mut touched) = (0.0f64, 0.0f64, false);
    for _ in 0..(seconds / settings.step).round() as usize {
        sim.step(&[0.0; 4]);
        de = de.max((sim.energy() - e0).abs() / e0);
        dh = dh.max((sim.angular_momentum() - h0).norm() / h0.norm());
        touched |= sim
            .state
            .hinge_angle
            .iter()
            .any(|b| *b <= 0.0 || *b >= FOLDED);
    }
    (de, dh, touched && !settings.hinges_locked)
}

/// A tumble at `speed` rad/s about a generic axis with the arms free near the unfolded stop
/// (the spin's centrifugal moment holds them off it: they swing between 0.04 and 0.31 rad).
fn free_tumble(speed: f64) -> SimState {
    let mut s = SimState::at_rest(Vector3::zeros(), FoldPattern::UNFOLDED, [0.0; 4]);
    s.hinge_angle = [0.30, 0.28, 0.31, 0.29];
    s.hinge_rate = [0.05, -0.04, 0.03, -0.02];
    s.angular_velocity = Vector3::new(0.8, -0.5, 2.0).normalize() * speed;
    s
}

/// Issue 24: energy and angular momentum conserved to 1e-10 relative over 1 s at
/// |ω| = 5 rad/s, h = 1 ms, without gravity and thrust — free hinges between impacts, and
/// welded hinges (two arms folded: a tumbling asymmetric rigid body) on both evaluation
/// paths. The second-order attitude step this simulator had drifted 1.2e-9 (energy) and
/// 8.2e-7 (angular momentum) on the free tumble, 1.2e-8 and 1.3e-6 welded (measured); the
/// drifts scale as h⁴ (free: 2.3e-10 at h = 4 ms, 1.4e-11 at 2 ms, 6.6e-14 at 0.5 ms).
#[test]
fn at_five_radians_per_second_energy_and_angular_momentum_are_conserved_to_1e_10() {
    let free = conservation(free_tumble(5.0), SimulatorSettings::default(), 1.0);
    println!(
        "free hinges, |ω| = 5 rad/s: energy {:e}, angular momentum {:e} relative over 1 s",
        free.0, free.1
    );
    assert!(!free.2, "the test needs a motion without impacts");
    let mut welded = SimState::at_rest(
        Vector3::zeros(),
        Configuration::TwoArmsFolded24.fold_pattern(),
        [0.0; 4],
    );
    welded.angular_velocity = Vector3::new(-1.0, 2.0, 1.5).normalize() * 5.0;
    for composite_rigid_body in [true, false] {
        let settings = SimulatorSettings {
            hinges_locked: true,
            composite_rigid_body,
            ..SimulatorSettings::default()
        };
        let (de, dh, _) = conservation(welded, settings, 1.0);
        println!(
            "welded (composite {composite_rigid_body}), |ω| = 5 rad/s: energy {de:e}, angular momentum {dh:e} relative over 1 s"
        );
        // Measured 4.7e-14 (energy) and 1.9e-12 (angular momentum) on both paths.
        assert!(
            de < 1e-13 && dh < 4e-12,
            "welded: energy {de:e}, angular momentum {dh:e}"
        );
    }
    // Measured 9.2e-13 (energy) and 9.0e-13 (angular momentum); h⁴: 2.3e-10 at h = 4 ms.
    assert!(
        free.0 < 2e-12 && free.1 < 2e-12,
        "free: energy {:e}, angular momentum {:e} relative over 1 s",
        free.0,
        free.1
    );
}

/// The attitude step is fourth order: the attitude after 0.4 s of the free tumble at
/// |ω| = 5 rad/s (no stop reached) with h = 4, 2 and 1 ms, against h = 1/8 ms; the error
/// falls 2⁴ = 16-fold per halving (the second-order step's fell 4-fold). The hinge angles
/// and body rate are checked alike.
#[test]
fn the_attitude_converges_at_fourth_order_in_the_step() {
    let seconds = 0.4;
    let fly = |h: f64| {
        let settings = SimulatorSettings {
            step: h,
            gravity: false,
            ..SimulatorSettings::default()
        };
        let mut sim = Simulator::new(model(), settings, free_tumble(5.0));
        for _ in 0..(seconds / h).round() as usize {
            sim.step(&[0.0; 4]);
            assert!(
                (0..4).all(|i| sim.state.hinge_angle[i] > 0.0 && sim.state.hinge_angle[i] < FOLDED),
                "the test needs a motion without impacts"
            );
        }
        sim.state
    };
    let reference = fly(1e-3 / 8.0);
    let errors: Vec<(f64, f64, f64)> = [4e-3, 2e-3, 1e-3]
        .into_iter()
        .map(|h| {
            let s = fly(h);
            let hinge = (0..4)
                .map(|i| (s.hinge_angle[i] - reference.hinge_angle[i]).abs())
                .fold(0.0, f64::max);
            (
                s.attitude.angle_to(&reference.attitude),
                hinge,
                (s.angular_velocity - reference.angular_velocity).norm(),
            )
        })
        .collect();
    for (k, e) in errors.iter().enumerate() {
        println!(
            "h = {} ms: attitude {:e} rad, hinge angles {:e} rad, body rate {:e} rad/s",
            4 >> k,
            e.0,
            e.1,
            e.2
        );
    }
    for pair in errors.windows(2) {
        let order = |a: f64, b: f64| (a / b).log2();
        let (attitude, hinge, rate) = (
            order(pair[0].0, pair[1].0),
            order(pair[0].1, pair[1].1),
            order(pair[0].2, pair[1].2),
        );
        println!(
            "observed order: attitude {attitude:.2}, hinge angles {hinge:.2}, body rate {rate:.2}"
        );
        for (name, p) in [
            ("attitude", attitude),
            ("hinge angles", hinge),
            ("body rate", rate),
        ] {
            assert!((3.7..4.3).contains(&p), "{name}: observed order {p:.2}");
        }
    }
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
