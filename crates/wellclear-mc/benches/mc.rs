//! Criterion benchmarks of the Monte Carlo runner: one encounter (one
//! unmitigated and one mitigated run of 200 s at 75 Hz with one intruder),
//! geometric and fixed-wing model with the double integrator, and the
//! fixed-wing model with the fixed-wing vehicle (both runs flown, issue 9
//! §6), at 75 Hz and at half that (`--rate-hz 37.5`, README: the Monte
//! Carlo's step rate); a batch of each vehicle on 1 and 2 threads.
#![allow(missing_docs, clippy::unwrap_used, clippy::expect_used)]

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use wellclear_core::Named;
use wellclear_core::assessment::AvoidanceShape;
use wellclear_core::vehicle::{VehicleConfig, VehicleModel};
use wellclear_mc::runner::{Encounters, run_range};
use wellclear_mc::{McConfig, ModelKind, SourceName, run_encounter};

fn config(model: SourceName) -> McConfig {
    McConfig {
        model,
        shapes: vec![AvoidanceShape::Ellipsoid],
        ..McConfig::default()
    }
}

/// The fixed-wing model's encounters flown by the fixed-wing vehicle at its
/// 22 m/s cruise (`wellclear mc --model fwse --vehicle fixed-wing
/// --speed-mps 22`).
fn fixed_wing_config() -> McConfig {
    let mut config = config(SourceName::Model(ModelKind::Fwse));
    config.vehicle = VehicleConfig::default_of(VehicleModel::FixedWing);
    config.mission.speed_mps = 22.0;
    config
}

fn bench_encounter(c: &mut Criterion) {
    let mut group = c.benchmark_group("encounter");
    let cases = [
        (
            SourceName::Geometric.name().to_owned(),
            config(SourceName::Geometric),
        ),
        (
            SourceName::Model(ModelKind::Fwse).name().to_owned(),
            config(SourceName::Model(ModelKind::Fwse)),
        ),
        ("fwse-fixed-wing".to_owned(), fixed_wing_config()),
        (
            "fwse-fixed-wing-37.5hz".to_owned(),
            McConfig {
                rate_hz: 37.5,
                ..fixed_wing_config()
            },
        ),
    ];
    for (name, config) in cases {
        let source = config.source().unwrap();
        let encounters: Vec<_> = (0..32)
            .map(|i| Encounters::Generated(&source).get(&config, i).unwrap())
            .collect();
        let mut k = 0;
        group.bench_function(name, |b| {
            b.iter(|| {
                k = (k + 1) % encounters.len();
                run_encounter(black_box(&config), black_box(&encounters[k])).unwrap()
            })
        });
    }
    group.finish();
}

fn bench_batch(c: &mut Criterion) {
    let cases = [
        (
            "batch_64_fwse_encounters",
            config(SourceName::Model(ModelKind::Fwse)),
        ),
        ("batch_64_fwse_fixed_wing_encounters", fixed_wing_config()),
    ];
    for (group_name, config) in cases {
        batch(c, group_name, &config);
    }
}

fn batch(c: &mut Criterion, group_name: &str, config: &McConfig) {
    let mut group = c.benchmark_group(group_name);
    group.sample_size(10);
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
                        config,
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
