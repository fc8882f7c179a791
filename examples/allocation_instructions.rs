//! Instructions per allocator call, for `valgrind --tool=callgrind` (`benches/instructions.sh`
//! runs it twice, with one and with two passes, and divides the difference by the calls of
//! one pass, so set-up cancels). The requests are the benchmark's
//! ([`hinged_quad::testing::benchmark_requests`]), 500 per kind, every configuration (or the
//! one named by the environment variable `CONFIGURATION`).
//!
//! ```sh
//! cargo run --release --example allocation_instructions -- qp_active_set 2
//! ```

use std::hint::black_box;

use hinged_quad::allocation::{
    AllocationProblem, AllocationSettings, Allocator, AnyAllocator, Method, QpSettings,
};
use hinged_quad::testing::benchmark_requests;
use hinged_quad::{Configuration, VehicleModel, VehicleParams};

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let (Some(name), Some(passes)) = (
        args.get(1),
        args.get(2).and_then(|p| p.parse::<usize>().ok()),
    ) else {
        eprintln!("usage: allocation_instructions METHOD PASSES [KIND]  (METHOD: pinv, hierarchical, qp_active_set, qp_active_set_f32)");
        std::process::exit(2);
    };
    let only = args.get(3);
    // `CONFIGURATION=unfolded` (any configuration's name) restricts the run to one.
    let configuration = std::env::var("CONFIGURATION").ok();
    let model = VehicleModel::<f64>::experimental();
    let model32 = VehicleModel::<f32>::new(VehicleParams::experimental()).unwrap();
    let mut calls = 0usize;
    for cfg in Configuration::ALL {
        if configuration
            .as_ref()
            .is_some_and(|c| *c != cfg.to_string())
        {
            continue;
        }
        let p = AllocationProblem::new(&model, cfg, &AllocationSettings::default()).unwrap();
        let weight = model.params.gravity * model.configuration(cfg).unwrap().geometry.total_mass;
        let sets = benchmark_requests(&p, weight, 500);
        let sets = sets.iter().filter(|(k, _)| only.is_none_or(|o| o == k));
        match name.as_str() {
            "qp_active_set_f32" => {
                let p32 =
                    AllocationProblem::new(&model32, cfg, &AllocationSettings::default()).unwrap();
                let mut a =
                    AnyAllocator::new(Method::QpActiveSet, p32, QpSettings::recommended(cfg))
                        .unwrap();
                for (_, reqs) in sets {
                    let reqs: Vec<_> = reqs.iter().map(|v| v.cast::<f32>()).collect();
                    for _ in 0..passes {
                        for v in &reqs {
                            black_box(a.allocate(black_box(v)));
                        }
                    }
                    calls += reqs.len();
                }
            }
            m => {
                let method = Method::parse(m).unwrap_or_else(|_| {
                    eprintln!("unknown method {m}");
                    std::process::exit(2)
                });
                let mut a = AnyAllocator::new(method, p, QpSettings::recommended(cfg)).unwrap();
                for (_, reqs) in sets {
                    for _ in 0..passes {
                        for v in reqs {
                            black_box(a.allocate(black_box(v)));
                        }
                    }
                    calls += reqs.len();
                }
            }
        }
    }
    println!("{calls}");
}
