//! LQR attitude synthesis: Riccati accuracy, stability, the closed form of decoupled axes,
//! the committed no_std gains.
#![allow(clippy::needless_range_loop)]

use hinged_quad::attitude_gains::{AttitudeGains, EXPERIMENTAL_ATTITUDE_GAINS};
use hinged_quad::lqr::{all_attitude_gains, attitude_lqr, gains_module, FOUR_ARMS_YAW_COST_FACTOR};
use hinged_quad::vehicle_file::{Vehicle, EXPERIMENTAL_NAME};
use hinged_quad::{Configuration, VehicleModel};

#[test]
fn every_configuration_has_an_accurate_stabilizing_solution() {
    let m = VehicleModel::experimental();
    for g in all_attitude_gains(&m).unwrap() {
        assert!(
            g.solution.relative_residual <= 1e-9,
            "{}: {}",
            g.configuration,
            g.solution.relative_residual
        );
        for (re, _) in &g.solution.closed_loop_eigenvalues {
            assert!(*re < 0.0, "{}: eigenvalue {re}", g.configuration);
        }
        assert_eq!(g.solution.closed_loop_eigenvalues.len(), 6);
    }
}

#[test]
fn decoupled_axes_match_the_closed_form_double_integrator_lqr() {
    // Unfolded and four-arms-folded: J_Σ diagonal and M_τ's rows orthogonal, so R_τ is
    // diagonal and every axis is ẍ = τ/J with cost q x² + r τ²: k_p = √(q/r), k_d = √(2 J k_p)
    // (rate costs are 0, tab:vehicleControl).
    let m = VehicleModel::experimental();
    for cfg in [Configuration::Unfolded, Configuration::FourArmsFolded] {
        let c = m.configuration(cfg).unwrap();
        let g = attitude_lqr(c, &m.params.attitude_costs).unwrap();
        for axis in 0..3 {
            for other in 0..3 {
                if other != axis {
                    assert!(g.r_tau[axis][other].abs() < 1e-9 * g.r_tau[axis][axis]);
                    assert!(g.k[axis][other].abs() < 1e-9 && g.k[axis][other + 3].abs() < 1e-9);
                }
            }
            let q = g.q_diagonal[axis];
            let r = g.r_tau[axis][axis];
            let j = c.vehicle_inertia[(axis, axis)];
            let kp = (q / r).sqrt();
            let kd = (2.0 * j * kp).sqrt();
            assert!(
                (g.k[axis][axis] - kp).abs() <= 1e-9 * kp,
                "{cfg} axis {axis}: {} vs {kp}",
                g.k[axis][axis]
            );
            assert!(
                (g.k[axis][axis + 3] - kd).abs() <= 1e-9 * kd,
                "{cfg} axis {axis}: {} vs {kd}",
                g.k[axis][axis + 3]
            );
        }
    }
}

#[test]
fn four_arms_yaw_is_held_only_loosely() {
    let m = VehicleModel::experimental();
    let c = m.configuration(Configuration::FourArmsFolded).unwrap();
    let g = attitude_lqr(c, &m.params.attitude_costs).unwrap();
    assert!(
        (g.q_diagonal[2] - m.params.attitude_costs.yaw * FOUR_ARMS_YAW_COST_FACTOR).abs() < 1e-15
    );
    assert!(g.k[2][2] < 0.01 * g.k[0][0]);
}

#[test]
fn the_committed_no_std_gains_equal_a_fresh_synthesis() {
    // Numeric, not textual: the last bits of a dense eigen/LU pipeline may differ between
    // CPUs (SIMD paths). Regenerate with `cargo run -- gains --rust > src/attitude_gains_generated.rs`.
    let gains = all_attitude_gains(&Vehicle::experimental().model().unwrap()).unwrap();
    let text = gains_module(EXPERIMENTAL_NAME, &gains);
    assert!(text.contains("pub const EXPERIMENTAL_ATTITUDE_GAINS"));
    for g in &gains {
        let k: AttitudeGains<f64> = AttitudeGains::experimental(g.configuration);
        let scale = g.k.iter().flatten().fold(0.0f64, |m, x| m.max(x.abs()));
        for i in 0..3 {
            for j in 0..6 {
                let committed = EXPERIMENTAL_ATTITUDE_GAINS[g.configuration.index()][i][j];
                assert!(
                    (committed - g.k[i][j]).abs() <= 1e-10 * scale,
                    "{} K[{i}][{j}]: committed {committed} vs synthesised {}; regenerate the module",
                    g.configuration,
                    g.k[i][j]
                );
                assert_eq!(k.k[(i, j)], committed);
            }
        }
    }
}

#[test]
fn gains_json_follows_the_schema() {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_hinged-quad"))
        .args(["gains", "--json"])
        .output()
        .unwrap();
    assert!(out.status.success());
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    for c in Configuration::ALL {
        let k = v["configurations"][c.name()]["K"].as_array().unwrap();
        assert_eq!(k.len(), 3);
        assert!(k.iter().all(|r| r.as_array().unwrap().len() == 6));
    }
}
