//! Every allocator in every configuration on a fixed, seeded set of requests: median, 99th
//! percentile and worst time per call, and active-set iterations. Each call is timed on its
//! own (`Instant` around one `allocate`), after a warm-up pass; timer overhead (~20 ns) is
//! included in every figure. Run: `cargo bench --bench allocation`.

use std::hint::black_box;
use std::time::Instant;

use hinged_quad::allocation::{
    ActiveSetAllocator, AllocationProblem, AllocationSettings, Allocator, ClarabelAllocator,
    HierarchicalAllocator, PseudoinverseAllocator, QpSettings,
};
use hinged_quad::testing::{request_for, RequestGenerator, RequestKind};
use hinged_quad::{Configuration, VehicleModel, VehicleParams};
use nalgebra::Vector4;

const PER_KIND: usize = 2000;

/// (name, requests): hover (a slow random walk around hover), aggressive (a faster walk
/// inside the thrust box), saturated (faces and vertices), infeasible (far outside).
fn request_sets(p: &AllocationProblem<f64>, weight: f64) -> Vec<(&'static str, Vec<Vector4<f64>>)> {
    let mut g = RequestGenerator::new(0xbe_5eed);
    let hover0 = if p.thrust_commanded {
        Vector4::new(weight, 0.0, 0.0, 0.0)
    } else {
        Vector4::zeros()
    };
    let walk = |g: &mut RequestGenerator, scale: Vector4<f64>| {
        let mut v = hover0;
        (0..PER_KIND)
            .map(|_| {
                for k in 0..4 {
                    v[k] = 0.9 * v[k] + 0.1 * hover0[k] + scale[k] * (g.unit() - 0.5);
                }
                v
            })
            .collect::<Vec<_>>()
    };
    let hover = walk(&mut g, Vector4::new(0.2, 0.01, 0.01, 0.005));
    let aggressive = walk(&mut g, Vector4::new(2.0, 0.15, 0.15, 0.04));
    let kind = |g: &mut RequestGenerator, k: RequestKind| {
        (0..PER_KIND)
            .map(|_| {
                let unit: [f64; 9] = std::array::from_fn(|_| g.unit());
                request_for(p, k, &unit)
            })
            .collect::<Vec<_>>()
    };
    let saturated = kind(&mut g, RequestKind::Boundary);
    let infeasible = kind(&mut g, RequestKind::FarOutside);
    vec![
        ("hover", hover),
        ("aggressive", aggressive),
        ("saturated", saturated),
        ("infeasible", infeasible),
    ]
}

struct Timing {
    samples: Vec<f64>,
    median_ns: f64,
    p99_ns: f64,
    worst_ns: f64,
    max_iterations: u16,
    mean_iterations: f64,
}

fn time<T: nalgebra::RealField + Copy>(
    alloc: &mut dyn Allocator<T>,
    requests: &[Vector4<T>],
    repeats: usize,
) -> Timing {
    for v in requests {
        black_box(alloc.allocate(black_box(v)));
    }
    let mut ns = Vec::with_capacity(requests.len() * repeats);
    let (mut max_it, mut sum_it) = (0u16, 0u64);
    for _ in 0..repeats {
        for v in requests {
            let t = Instant::now();
            let out = alloc.allocate(black_box(v));
            ns.push(t.elapsed().as_nanos() as f64);
            let out = black_box(out);
            max_it = max_it.max(out.iterations);
            sum_it += out.iterations as u64;
        }
    }
    ns.sort_by(|a, b| a.partial_cmp(b).unwrap());
    let n = ns.len();
    Timing {
        samples: ns.clone(),
        median_ns: ns[n / 2],
        p99_ns: ns[(n * 99) / 100],
        worst_ns: ns[n - 1],
        max_iterations: max_it,
        mean_iterations: sum_it as f64 / n as f64,
    }
}

fn main() {
    // `cargo bench` passes `--bench`; `cargo test --benches` passes nothing: then run briefly.
    let quick = !std::env::args().any(|a| a == "--bench");
    let repeats = if quick { 1 } else { 5 };
    let model = VehicleModel::<f64>::experimental();
    let model32 = VehicleModel::<f32>::new(VehicleParams::experimental()).unwrap();
    println!("| configuration | requests | allocator | median µs | p99 µs | worst µs | iterations mean / max |");
    println!("|---|---|---|---|---|---|---|");
    for cfg in Configuration::ALL {
        let p = AllocationProblem::new(&model, cfg, &AllocationSettings::default()).unwrap();
        let p32 = AllocationProblem::new(&model32, cfg, &AllocationSettings::default()).unwrap();
        let weight = model.params.gravity * model.configuration(cfg).unwrap().geometry.total_mass;
        let qp = QpSettings::recommended(cfg);
        let qp32 = QpSettings::<f32>::recommended(cfg);
        let mut pooled: Vec<Vec<f64>> = vec![Vec::new(); 5];
        let mut names: Vec<&str> = Vec::new();
        for (name, reqs) in request_sets(&p, weight) {
            let reqs = if quick { reqs[..50].to_vec() } else { reqs };
            let reqs32: Vec<Vector4<f32>> = reqs.iter().map(|v| v.cast()).collect();
            let mut rows: Vec<(&str, Timing)> = vec![
                (
                    "pseudoinverse",
                    time(&mut PseudoinverseAllocator::new(p), &reqs, repeats),
                ),
                (
                    "hierarchical",
                    time(&mut HierarchicalAllocator::new(p), &reqs, repeats),
                ),
                (
                    "active set f64",
                    time(&mut ActiveSetAllocator::new(p, qp).unwrap(), &reqs, repeats),
                ),
                (
                    "active set f32",
                    time(
                        &mut ActiveSetAllocator::new(p32, qp32).unwrap(),
                        &reqs32,
                        repeats,
                    ),
                ),
            ];
            rows.push((
                "Clarabel",
                time(&mut ClarabelAllocator::new(p, qp).unwrap(), &reqs, 1),
            ));
            for (alloc, t) in &rows {
                println!(
                    "| {} | {name} | {alloc} | {:.3} | {:.3} | {:.3} | {:.2} / {} |",
                    cfg.name(),
                    t.median_ns / 1e3,
                    t.p99_ns / 1e3,
                    t.worst_ns / 1e3,
                    t.mean_iterations,
                    t.max_iterations
                );
            }
            let ratio = rows[4].1.median_ns / rows[2].1.median_ns;
            println!(
                "| {} | {name} | Clarabel / active set f64 | {ratio:.0}× | | | |",
                cfg.name()
            );
            names = rows.iter().map(|r| r.0).collect();
            for (k, (_, t)) in rows.iter().enumerate() {
                pooled[k].extend_from_slice(&t.samples);
            }
        }
        // The four kinds pooled (Clarabel ran each request once, the others `repeats` times:
        // each pool still weighs the kinds equally).
        let mut medians = Vec::new();
        for (k, all) in pooled.iter_mut().enumerate() {
            all.sort_by(|a, b| a.partial_cmp(b).unwrap());
            let n = all.len();
            medians.push(all[n / 2]);
            println!(
                "| {} | **all four** | {} | {:.3} | {:.3} | {:.3} | |",
                cfg.name(),
                names[k],
                all[n / 2] / 1e3,
                all[(n * 99) / 100] / 1e3,
                all[n - 1] / 1e3
            );
        }
        println!(
            "| {} | **all four** | Clarabel / active set f64 | {:.0}× | | | |",
            cfg.name(),
            medians[4] / medians[2]
        );
    }
}
