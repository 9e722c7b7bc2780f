//! Criterion benchmarks of the Monte Carlo runner: one encounter (one
//! unmitigated and one mitigated run of 200 s at 75 Hz with one intruder),
//! geometric and fixed-wing model, and a batch on 1 and 2 threads.
#![allow(missing_docs, clippy::unwrap_used, clippy::expect_used)]

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use wellclear_core::Named;
use wellclear_core::assessment::AvoidanceShape;
use wellclear_mc::runner::{Encounters, run_range};
use wellclear_mc::{McConfig, ModelKind, SourceName, run_encounter};

fn config(model: SourceName) -> McConfig {
    McConfig {
        model,
        shapes: vec![AvoidanceShape::Ellipsoid],
        ..McConfig::default()
    }
}

fn bench_encounter(c: &mut Criterion) {
    let mut group = c.benchmark_group("encounter");
    for model in [SourceName::Geometric, SourceName::Model(ModelKind::Fwse)] {
        let config = config(model);
        let source = config.source().unwrap();
        let encounters: Vec<_> = (0..32)
            .map(|i| Encounters::Generated(&source).get(&config, i).unwrap())
            .collect();
        let mut k = 0;
        group.bench_function(model.name(), |b| {
            b.iter(|| {
                k = (k + 1) % encounters.len();
                run_encounter(black_box(&config), black_box(&encounters[k])).unwrap()
            })
        });
    }
    group.finish();
}

fn bench_batch(c: &mut Criterion) {
    let mut group = c.benchmark_group("batch_64_fwse_encounters");
    group.sample_size(10);
    let config = config(SourceName::Model(ModelKind::Fwse));
    let source = config.source().unwrap();
    for threads in [1usize, 2] {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        group.bench_function(format!("{threads}_threads"), |b| {
            b.iter(|| {
                pool.install(|| {
                    run_range::<std::convert::Infallible>(
                        &config,
                        Encounters::Generated(&source),
                        0..64,
                        64,
                        |chunk| {
                            black_box(chunk);
                            Ok(())
                        },
                        &|| {},
                    )
                    .unwrap()
                })
            })
        });
    }
    group.finish();
}

criterion_group!(benches, bench_encounter, bench_batch);
criterion_main!(benches);
