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
use hinged_quad::testing::benchmark_requests;
use hinged_quad::{Configuration, VehicleModel, VehicleParams};
use nalgebra::Vector4;

/// The benchmark's request sets of one configuration ([`benchmark_requests`]).
fn request_sets(p: &AllocationProblem<f64>, weight: f64) -> Vec<(&'static str, Vec<Vector4<f64>>)> {
    benchmark_requests(p, weight, 2000)
}

struct Timing {
    samples: Vec<f64>,
    median_ns: f64,
    p99_ns: f64,
    worst_ns: f64,
    /// Mean cost per call from timing whole passes (no timer inside the loop).
    mean_ns: f64,
    max_iterations: u16,
    mean_iterations: f64,
}

fn time<T: hinged_quad::scalar::Real>(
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
    // The mean: whole passes timed, the best of `repeats` (preemption only adds).
    let mut mean_ns = f64::INFINITY;
    for _ in 0..repeats {
        let t = Instant::now();
        for v in requests {
            black_box(alloc.allocate(black_box(v)));
        }
        mean_ns = mean_ns.min(t.elapsed().as_nanos() as f64 / requests.len() as f64);
    }
    ns.sort_by(|a, b| a.partial_cmp(b).unwrap());
    let n = ns.len();
    Timing {
        samples: ns.clone(),
        median_ns: ns[n / 2],
        p99_ns: ns[(n * 99) / 100],
        worst_ns: ns[n - 1],
        mean_ns,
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
    println!("| configuration | requests | allocator | mean µs | median µs | p99 µs | worst µs | iterations mean / max |");
    println!("|---|---|---|---|---|---|---|---|");
    // Pooled over every kind and configuration: (samples, mean per call, max iterations).
    let mut everything: Vec<(Vec<f64>, f64, usize, u16)> = vec![(Vec::new(), 0.0, 0, 0); 5];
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
            for (k, (alloc, t)) in rows.iter().enumerate() {
                let e = &mut everything[k];
                e.0.extend_from_slice(&t.samples);
                e.1 += t.mean_ns * reqs.len() as f64;
                e.2 += reqs.len();
                e.3 = e.3.max(t.max_iterations);
                println!(
                    "| {} | {name} | {alloc} | {:.3} | {:.3} | {:.3} | {:.3} | {:.2} / {} |",
                    cfg.name(),
                    t.mean_ns / 1e3,
                    t.median_ns / 1e3,
                    t.p99_ns / 1e3,
                    t.worst_ns / 1e3,
                    t.mean_iterations,
                    t.max_iterations
                );
            }
            let ratio = rows[4].1.median_ns / rows[2].1.median_ns;
            println!(
                "| {} | {name} | Clarabel / active set f64 | | {ratio:.0}× | | | |",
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
                "| {} | **all four** | {} | | {:.3} | {:.3} | {:.3} | |",
                cfg.name(),
                names[k],
                all[n / 2] / 1e3,
                all[(n * 99) / 100] / 1e3,
                all[n - 1] / 1e3
            );
        }
        println!(
            "| {} | **all four** | Clarabel / active set f64 | | {:.0}× | | | |",
            cfg.name(),
            medians[4] / medians[2]
        );
    }
    println!();
    println!("Pooled over the four kinds and the five configurations:");
    println!();
    println!("| allocator | mean µs | median µs | p99 µs | iterations max |");
    println!("|---|---|---|---|---|");
    let names = [
        "pseudoinverse",
        "hierarchical",
        "active set f64",
        "active set f32",
        "Clarabel",
    ];
    for (k, (all, total, calls, max_it)) in everything.iter_mut().enumerate() {
        all.sort_by(|a, b| a.partial_cmp(b).unwrap());
        let n = all.len();
        println!(
            "| {} | {:.3} | {:.3} | {:.3} | {} |",
            names[k],
            *total / *calls as f64 / 1e3,
            all[n / 2] / 1e3,
            all[(n * 99) / 100] / 1e3,
            max_it
        );
    }
}
