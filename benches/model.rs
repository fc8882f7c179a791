//! Cost of deriving the model: what a flight controller pays to recompute mixers and folding
//! bounds after a payload change (`no_std` code path, f32 and f64).

use std::hint::black_box;

use criterion::{criterion_group, criterion_main, Criterion};
use hinged_quad::{
    Configuration, ConfigurationModel, FoldingBoundSettings, VehicleModel, VehicleParams,
};

fn model(c: &mut Criterion) {
    let p64 = VehicleParams::<f64>::experimental();
    let p32 = VehicleParams::<f32>::experimental();
    let settings = FoldingBoundSettings::default();
    c.bench_function("vehicle_model_all_configurations_f64", |b| {
        b.iter(|| VehicleModel::new(black_box(p64)))
    });
    c.bench_function("vehicle_model_all_configurations_f32", |b| {
        b.iter(|| VehicleModel::new(black_box(p32)))
    });
    c.bench_function("configuration_model_payload_f32", |b| {
        b.iter(|| {
            ConfigurationModel::new(
                black_box(&p32),
                Configuration::TwoArmsFolded24Payload,
                &settings,
            )
        })
    });
}

criterion_group!(benches, model);
criterion_main!(benches);
