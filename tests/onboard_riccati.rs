//! The on-board attitude LQR (`riccati`, no_std, f32 and f64) against the host's faer
//! synthesis (`lqr`): every configuration of the experimental vehicle and perturbed vehicles.
#![allow(clippy::needless_range_loop)]

use hinged_quad::lqr::attitude_lqr as host_lqr;
use hinged_quad::riccati::{attitude_lqr, RiccatiSettings};
use hinged_quad::testing::perturbed_vehicle;
use hinged_quad::{ConfigurationModel, VehicleModel, VehicleParams};
use proptest::prelude::*;

/// The largest relative deviation of the on-board `K` from faer's, row by row:
/// `max_i ‖K_i − K_ref,i‖_∞ / ‖K_ref,i‖_∞` (each torque's gains against their own size, so
/// that the loose yaw row with four arms folded is checked at its own scale).
fn row_relative_deviation(k: &[[f64; 6]; 3], reference: &[[f64; 6]; 3]) -> f64 {
    (0..3)
        .map(|i| {
            let size = reference[i].iter().fold(0.0f64, |m, x| m.max(x.abs()));
            let err = (0..6).fold(0.0f64, |m, j| m.max((k[i][j] - reference[i][j]).abs()));
            err / size
        })
        .fold(0.0, f64::max)
}

fn f32_model(params: &VehicleParams<f64>) -> VehicleModel<f32> {
    let p32: VehicleParams<f32> = params.cast();
    VehicleModel::new(p32).expect("the f32 model of a valid vehicle")
}

/// Deviations of one configuration's on-board gains from faer's: (f64 solver on the f64
/// model, f32 solver against faer on the same f32 model's `J_Σ` and `M_τ⁺`, and the whole
/// f32 pipeline — f32 model and f32 solver — against the f64 one).
fn deviations(
    m64: &ConfigurationModel<f64>,
    m32: &ConfigurationModel<f32>,
    params: &VehicleParams<f64>,
) -> (f64, f64, f64) {
    let reference = host_lqr(m64, &params.attitude_costs)
        .expect("faer synthesis")
        .k;
    let mut same_inputs = *m64;
    same_inputs.vehicle_inertia = m32.vehicle_inertia.cast();
    same_inputs.torque_pseudoinverse = m32.torque_pseudoinverse.cast();
    let reference32 = host_lqr(&same_inputs, &params.attitude_costs)
        .expect("faer synthesis")
        .k;
    let (g64, s64) = attitude_lqr(m64, &params.attitude_costs, &RiccatiSettings::default())
        .expect("on-board synthesis f64");
    let costs32 = params.cast::<f32>().attitude_costs;
    let (g32, _) =
        attitude_lqr(m32, &costs32, &RiccatiSettings::default()).expect("on-board synthesis f32");
    assert!(s64.iterations <= 20, "{} iterations", s64.iterations);
    let k64 = core::array::from_fn(|i| core::array::from_fn(|j| g64.k[(i, j)]));
    let k32 = core::array::from_fn(|i| core::array::from_fn(|j| f64::from(g32.k[(i, j)])));
    (
        row_relative_deviation(&k64, &reference),
        row_relative_deviation(&k32, &reference32),
        row_relative_deviation(&k32, &reference),
    )
}

#[test]
fn every_configuration_matches_the_host_synthesis() {
    let params = VehicleParams::<f64>::experimental();
    let m64 = VehicleModel::new(params).unwrap();
    let m32 = f32_model(&params);
    let mut worst = (0.0f64, 0.0f64, 0.0f64);
    for c64 in m64.configurations() {
        let c32 = m32.configuration(c64.configuration).unwrap();
        let (d64, d32, pipeline) = deviations(c64, c32, &params);
        eprintln!(
            "{}: f64 {d64:.2e}, f32 {d32:.2e}, f32 pipeline {pipeline:.2e}",
            c64.configuration
        );
        // Measured ≤ 1.4e-14 (f64), ≤ 4e-5 (f32 and the f32 pipeline: four arms folded).
        assert!(d64 <= 1e-12, "{}: f64 {d64:e}", c64.configuration);
        assert!(d32 <= 1e-4, "{}: f32 {d32:e}", c64.configuration);
        assert!(
            pipeline <= 1e-4,
            "{}: f32 pipeline {pipeline:e}",
            c64.configuration
        );
        worst = (worst.0.max(d64), worst.1.max(d32), worst.2.max(pipeline));
    }
    eprintln!("worst: {:.2e} {:.2e} {:.2e}", worst.0, worst.1, worst.2);
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 128, ..ProptestConfig::default() })]

    #[test]
    fn perturbed_vehicles_match_the_host_synthesis(params in perturbed_vehicle()) {
        let Ok(m64) = VehicleModel::new(params) else { return Ok(()) };
        let Ok(m32) = VehicleModel::new(params.cast::<f32>()) else { return Ok(()) };
        for c64 in m64.configurations() {
            let Some(c32) = m32.configuration(c64.configuration) else { continue };
            let (d64, d32, pipeline) = deviations(c64, c32, &params);
            prop_assert!(d64 <= 1e-5, "{}: f64 {:e}", c64.configuration, d64);
            prop_assert!(d32 <= 1e-3, "{}: f32 {:e}", c64.configuration, d32);
            // The f32 model's M_τ⁺ carries ≈ 5e-5 relative error into R_τ, which the loose
            // yaw row with four arms folded amplifies: measured up to 5.6e-2 there (the
            // committed seeds), ≤ 1e-6 in every other configuration.
            prop_assert!(pipeline <= 1e-1, "{}: f32 pipeline {:e}", c64.configuration, pipeline);
        }
    }
}

/// The experimental vehicle with a heavier payload held further out and the two-arms-folded
/// inertia estimated 10 % larger.
fn changed_params() -> VehicleParams<f64> {
    let mut p = VehicleParams::<f64>::experimental();
    let payload = p.payload.as_mut().unwrap();
    payload.mass *= 1.4;
    payload.com_from_body_com.x += 0.015;
    payload.vehicle_inertia *= 1.1;
    p.inertia.two_arms_folded_24 *= 1.1;
    p
}

#[test]
fn rederiving_in_place_equals_deriving_from_scratch() {
    use hinged_quad::allocation::{AllocationProblem, AllocationSettings, Allocator};
    use hinged_quad::states::FlightContext;
    use hinged_quad::Configuration;
    let params = changed_params();
    let fresh = VehicleModel::new(params).unwrap();
    let mut ctx = FlightContext::<f64, _>::experimental();
    for cfg in [
        Configuration::TwoArmsFolded24Payload,
        Configuration::TwoArmsFolded24,
    ] {
        let before = *ctx.model().configuration(cfg).unwrap();
        ctx.rederive(
            cfg,
            &params,
            &AllocationSettings::default(),
            &RiccatiSettings::default(),
        )
        .unwrap();
        let after = ctx.model().configuration(cfg).unwrap();
        assert_ne!(&before, after, "{cfg}: the change must change the model");
        assert_eq!(after, fresh.configuration(cfg).unwrap(), "{cfg}");
        let problem = AllocationProblem::new(&fresh, cfg, &AllocationSettings::default()).unwrap();
        assert_eq!(ctx.allocator(cfg).unwrap().problem(), &problem, "{cfg}");
        let reference = host_lqr(fresh.configuration(cfg).unwrap(), &params.attitude_costs)
            .unwrap()
            .k;
        let k = core::array::from_fn(|i| core::array::from_fn(|j| ctx.gains(cfg).k[(i, j)]));
        let d = row_relative_deviation(&k, &reference);
        assert!(d <= 1e-5, "{cfg}: {d:e}");
    }
    assert_eq!(ctx.model().params, params);
}

#[test]
fn a_failed_rederivation_changes_nothing() {
    use hinged_quad::allocation::AllocationSettings;
    use hinged_quad::rederivation::RederivationError;
    use hinged_quad::states::FlightContext;
    use hinged_quad::Configuration;
    let mut ctx = FlightContext::<f32, _>::experimental();
    let model = *ctx.model();
    let gains = *ctx.gains(Configuration::TwoArmsFolded24Payload);
    let cfg = Configuration::TwoArmsFolded24Payload;
    let rederive = |ctx: &mut FlightContext<f32, _>, p: &VehicleParams<f32>| {
        ctx.rederive(
            cfg,
            p,
            &AllocationSettings::default(),
            &RiccatiSettings::default(),
        )
    };
    let mut nan_mass = changed_params().cast::<f32>();
    nan_mass.payload.as_mut().unwrap().mass = f32::NAN;
    assert!(matches!(
        rederive(&mut ctx, &nan_mass),
        Err(RederivationError::Model(_))
    ));
    let mut no_payload = changed_params().cast::<f32>();
    no_payload.payload = None;
    assert_eq!(
        rederive(&mut ctx, &no_payload),
        Err(RederivationError::MissingConfiguration(cfg))
    );
    // Zero yaw cost: the yaw double integrator is undetectable (the model itself is valid).
    let mut free_yaw = changed_params().cast::<f32>();
    free_yaw.attitude_costs.yaw = 0.0;
    assert!(matches!(
        rederive(&mut ctx, &free_yaw),
        Err(RederivationError::Riccati(_, _)) | Err(RederivationError::Model(_))
    ));
    let relaxed = AllocationSettings {
        folding_margin: f32::INFINITY,
        ..AllocationSettings::default()
    };
    assert!(matches!(
        ctx.rederive(
            cfg,
            &changed_params().cast(),
            &relaxed,
            &RiccatiSettings::default()
        ),
        Err(RederivationError::Allocation(_))
    ));
    assert_eq!(ctx.model(), &model);
    assert_eq!(ctx.gains(cfg), &gains);
}

#[test]
fn parts_computed_elsewhere_install_only_where_they_belong() {
    use hinged_quad::allocation::AllocationSettings;
    use hinged_quad::rederivation::{rederive, RederivationError};
    use hinged_quad::states::FlightContext;
    use hinged_quad::Configuration;
    let params = changed_params().cast::<f32>();
    let mut ctx = FlightContext::<f32, _>::experimental();
    let cfg = Configuration::TwoArmsFolded24;
    let parts = rederive(
        ctx.model(),
        &params,
        cfg,
        &AllocationSettings::default(),
        &RiccatiSettings::default(),
    )
    .unwrap();
    let before = *ctx.model();
    assert!(matches!(
        ctx.install(Configuration::TwoArmsFolded13, parts.clone()),
        Err(RederivationError::Allocation(_))
    ));
    assert_eq!(ctx.model(), &before);
    ctx.install(cfg, parts.clone()).unwrap();
    assert_eq!(ctx.gains(cfg), &parts.gains);
    assert_eq!(ctx.model(), &parts.model);
    let mut again = FlightContext::<f32, _>::experimental();
    again
        .rederive(
            cfg,
            &params,
            &AllocationSettings::default(),
            &RiccatiSettings::default(),
        )
        .unwrap();
    assert_eq!(again.gains(cfg), ctx.gains(cfg));
}
