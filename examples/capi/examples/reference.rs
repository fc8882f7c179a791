//! The C example's sequence (`examples/c/fly.c`) through the Rust API, printed the same
//! way: `.ci/run` diffs the two outputs, so the C interface must give the Rust results bit
//! for bit. It is built here, against the same `no_std` configuration of the core as the
//! static library (nalgebra with `libm`): a host build with `std` maths (glibc's `sinf`,
//! `atan2f`) would differ from the library in the last bit.
//!
//! ```sh
//! cd examples/capi && cargo run --release --example reference
//! ```

use hinged_quad::allocation::{
    AllocationProblem, AllocationSettings, Allocator, AnyAllocator, FoldingOffsets, Method,
    QpSettings,
};
use hinged_quad::arm_swing::HingeState;
use hinged_quad::attitude_gains::AttitudeGains;
use hinged_quad::control::{PositionSetpoint, VehicleState};
use hinged_quad::states::{FlightContext, FlightState};
use hinged_quad::{Configuration, FoldingBoundSettings, VehicleModel, VehicleParams};
use nalgebra::{Quaternion, UnitQuaternion, Vector3, Vector4};

struct Lcg(u32);

impl Lcg {
    fn unit(&mut self) -> f32 {
        self.0 = self.0.wrapping_mul(1_103_515_245).wrapping_add(12_345);
        (self.0 >> 8) as f32 / 16_777_216.0
    }
}

fn print4(label: &str, k: usize, u: &[f32; 4]) {
    println!(
        "{label} {k}: {:08x} {:08x} {:08x} {:08x}",
        u[0].to_bits(),
        u[1].to_bits(),
        u[2].to_bits(),
        u[3].to_bits()
    );
}

fn state_at(g: &mut Lcg) -> VehicleState<f32> {
    let mut p = [0.0f32; 3];
    let mut v = [0.0f32; 3];
    let mut w = [0.0f32; 3];
    let mut a = [0.0f32; 3];
    for i in 0..3 {
        p[i] = 0.2 * (g.unit() - 0.5);
        v[i] = 0.4 * (g.unit() - 0.5);
        w[i] = 2.0 * (g.unit() - 0.5);
        a[i] = 4.0 * (g.unit() - 0.5);
    }
    p[2] += 1.0;
    let qa = 0.1 * (g.unit() - 0.5);
    let qb = 0.1 * (g.unit() - 0.5);
    let qc = 0.4 * (g.unit() - 0.5);
    let n = (1.0 + qa * qa + qb * qb + qc * qc).sqrt();
    VehicleState {
        position_e: Vector3::from(p),
        velocity_e: Vector3::from(v),
        attitude: UnitQuaternion::new_unchecked(Quaternion::new(1.0 / n, qa / n, qb / n, qc / n)),
        angular_velocity_b: Vector3::from(w),
        angular_acceleration_b: Vector3::from(a),
    }
}

fn main() {
    let mut g = Lcg(12_345);
    let mut bad = VehicleParams::<f32>::experimental();
    bad.arm_mass = -1.0;
    let e = VehicleModel::with_settings(bad, FoldingBoundSettings::EXACT).unwrap_err();
    let hinged_quad::ModelError::Parameter(p) = e else {
        panic!("{e}")
    };
    println!("refused: {} = {}", p.field, p.value);
    let model = VehicleModel::<f32>::with_settings(
        VehicleParams::experimental(),
        FoldingBoundSettings::EXACT,
    )
    .unwrap();
    for cfg in Configuration::ALL {
        for (m, method) in [
            Method::Pseudoinverse,
            Method::Hierarchical,
            Method::QpActiveSet,
        ]
        .into_iter()
        .enumerate()
        {
            let p = AllocationProblem::new(&model, cfg, &AllocationSettings::default()).unwrap();
            let mut a = AnyAllocator::new(method, p, QpSettings::recommended(cfg)).unwrap();
            let bounds = model.configuration(cfg).unwrap().folding_bounds;
            for k in 0..20 {
                let request = Vector4::new(
                    6.0 + 4.0 * (g.unit() - 0.5),
                    0.4 * (g.unit() - 0.5),
                    0.4 * (g.unit() - 0.5),
                    0.1 * (g.unit() - 0.5),
                );
                let omega = Vector3::new(g.unit() - 0.5, g.unit() - 0.5, 6.0 * (g.unit() - 0.5));
                let offsets = if k % 2 == 1 {
                    FoldingOffsets::new(bounds.offsets(&omega))
                } else {
                    FoldingOffsets::none()
                };
                let out = a.allocate_with(&request, &offsets);
                print4(
                    &format!("alloc {} {m}", cfg.index()),
                    k,
                    &out.thrusts.into(),
                );
            }
        }
    }
    let gains = Configuration::ALL.map(AttitudeGains::experimental);
    let mut ctx = FlightContext::with_qp(model, gains, &AllocationSettings::default()).unwrap();
    let mut flight = FlightState::start(&mut ctx);
    let sp = PositionSetpoint {
        position_e: Vector3::new(0.0, 0.0, 1.0),
        velocity_e: Vector3::zeros(),
        acceleration_e: Vector3::zeros(),
        yaw: 0.3,
        yaw_rate: 0.0,
        yaw_acceleration: 0.0,
    };
    let mut step = 0;
    let script = [
        "fly",
        "fold_two_arms",
        "fly",
        "complete",
        "fly",
        "illegal",
        "unfold_two_arms",
        "fly_hinged",
        "complete_rebased",
        "fly",
        "begin_fold_four",
        "advance",
        "fly",
        "begin_unfold_four",
        "complete",
        "fly",
    ];
    for a in script {
        flight = match a {
            "fly" => {
                for _ in 0..60 {
                    let s = state_at(&mut g);
                    let out = flight.control(&s, &sp);
                    print4("control", step, &out.thrusts.into());
                    step += 1;
                }
                flight
            }
            "fly_hinged" => {
                for k in 0..60 {
                    let s = state_at(&mut g);
                    let beta = 1.570_796_4_f32 - 0.026 * k as f32;
                    let h = HingeState {
                        angle: [0.0, beta, 0.0, beta],
                        rate: [0.0, -26.0, 0.0, -26.0],
                    };
                    let out = flight.control_with_hinges(&s, &sp, &h);
                    print4("control", step, &out.thrusts.into());
                    step += 1;
                }
                flight
            }
            "complete_rebased" => flight.complete_rebased(0.5, 0.3).unwrap(),
            "fold_two_arms" => flight
                .fold_two_arms(Configuration::TwoArmsFolded24, 0.3, 0.3)
                .unwrap(),
            "complete" => flight.complete().unwrap(),
            "illegal" => match flight.begin_fold_four() {
                Err(e) => e.state,
                Ok(_) => panic!("four arms folded from two arms folded"),
            },
            "unfold_two_arms" => flight.unfold_two_arms(0.3, 0.3).unwrap(),
            "begin_fold_four" => flight.begin_fold_four().unwrap(),
            "advance" => flight.advance(1.0),
            "begin_unfold_four" => flight.begin_unfold_four().unwrap(),
            other => unreachable!("{other}"),
        };
        println!(
            "state after {a}: {} (configuration {})",
            flight.name(),
            flight.configuration().map_or(-1, |c| c.index() as i32)
        );
    }
}
