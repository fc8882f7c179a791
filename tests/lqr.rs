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
        // Measured ≤ 1.0e-15 (the payload configuration; README), asserted ≤ 1e-14.
        assert!(
            g.solution.relative_residual <= 1e-14,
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

/// `eq:inputCost` derived by hand for the unfolded vehicle: every thrust along `z_B`, so
/// `M_τ = [y_i; −x_i; κ_i]` with `(x_i, y_i)` the propellers' positions about the vehicle's
/// centre of mass (from the geometry, not from the mixer); its rows are orthogonal by the
/// vehicle's symmetry, so `M_τ⁺ = M_τᵀ (M_τ M_τᵀ)⁻¹` with a diagonal Gram matrix and, with
/// `R_u = r⁺ I`, `R_τ = r⁺ diag(1/Σy², 1/Σx², 1/Σκ²)`.
#[test]
fn the_unfolded_torque_cost_is_r_plus_over_the_row_norms_of_the_hand_mixer() {
    let m = VehicleModel::experimental();
    let c = m.configuration(Configuration::Unfolded).unwrap();
    let g = &c.geometry;
    let centre = g.vehicle_com_from_body_com;
    let rows: [[f64; 4]; 3] = [
        core::array::from_fn(|i| (g.propeller_from_body_com[i] - centre).y),
        core::array::from_fn(|i| -(g.propeller_from_body_com[i] - centre).x),
        core::array::from_fn(|i| {
            let kappa = m.params.propeller.kappa_forward;
            // Propellers 1 and 3 spin one way, 2 and 4 the other (the mixer's convention).
            if i % 2 == 0 {
                -kappa
            } else {
                kappa
            }
        }),
    ];
    let dot = |a: &[f64; 4], b: &[f64; 4]| (0..4).map(|i| a[i] * b[i]).sum::<f64>();
    for a in 0..3 {
        for b in (a + 1)..3 {
            let cos = dot(&rows[a], &rows[b])
                / (dot(&rows[a], &rows[a]) * dot(&rows[b], &rows[b])).sqrt();
            assert!(
                cos.abs() < 1e-12,
                "rows {a}, {b} of M_τ not orthogonal: {cos}"
            );
        }
    }
    let r_plus = m.params.attitude_costs.thrust_forward;
    let r_tau = hinged_quad::lqr::torque_cost(c, &m.params.attitude_costs);
    for a in 0..3 {
        let want = r_plus / dot(&rows[a], &rows[a]);
        assert!(
            (r_tau[a][a] - want).abs() <= 1e-12 * want,
            "R_τ[{a}][{a}] = {} vs {want}",
            r_tau[a][a]
        );
        for b in 0..3 {
            if b != a {
                assert!(
                    r_tau[a][b].abs() <= 1e-12 * want,
                    "R_τ[{a}][{b}] = {}",
                    r_tau[a][b]
                );
            }
        }
    }
}

/// `τᵀ R_τ τ` is the `R_u`-cost of the least-squares (minimum Euclidean norm) thrusts that
/// produce `τ`: solved here from the KKT system `[I M_τᵀ; M_τ 0] [u; λ] = [0; τ]` by LU, not
/// by the pseudoinverse the library uses; every configuration.
#[test]
fn the_torque_cost_is_the_thrust_cost_of_the_minimum_norm_thrusts() {
    let m = VehicleModel::experimental();
    for cfg in Configuration::ALL {
        let Some(c) = m.configuration(cfg) else {
            continue;
        };
        let r_tau = hinged_quad::lqr::torque_cost(c, &m.params.attitude_costs);
        let mt = c.mixer.matrix.fixed_rows::<3>(1).into_owned();
        let mut kkt = nalgebra::SMatrix::<f64, 7, 7>::zeros();
        kkt.fixed_view_mut::<4, 4>(0, 0).fill_with_identity();
        kkt.fixed_view_mut::<3, 4>(4, 0).copy_from(&mt);
        kkt.fixed_view_mut::<4, 3>(0, 4).copy_from(&mt.transpose());
        let lu = kkt.lu();
        let r_u: Vec<f64> = (0..4)
            .map(|i| match cfg.propeller_direction(i) {
                hinged_quad::configuration::PropellerDirection::Forward => {
                    m.params.attitude_costs.thrust_forward
                }
                hinged_quad::configuration::PropellerDirection::Reverse => {
                    m.params.attitude_costs.thrust_reverse
                }
            })
            .collect();
        for tau in [
            nalgebra::Vector3::new(0.1, 0.0, 0.0),
            nalgebra::Vector3::new(0.0, -0.07, 0.0),
            nalgebra::Vector3::new(0.0, 0.0, 0.02),
            nalgebra::Vector3::new(0.03, 0.05, -0.01),
        ] {
            let mut rhs = nalgebra::SVector::<f64, 7>::zeros();
            rhs.fixed_rows_mut::<3>(4).copy_from(&tau);
            let x = lu.solve(&rhs).expect("M_τ has full row rank");
            let u = x.fixed_rows::<4>(0);
            let by_thrusts: f64 = (0..4).map(|i| r_u[i] * u[i] * u[i]).sum();
            let by_r_tau: f64 = (0..3)
                .map(|a| (0..3).map(|b| tau[a] * r_tau[a][b] * tau[b]).sum::<f64>())
                .sum();
            assert!(
                (by_thrusts - by_r_tau).abs() <= 1e-9 * by_thrusts,
                "{cfg} τ = {tau:?}: {by_thrusts} vs {by_r_tau}"
            );
        }
    }
}
