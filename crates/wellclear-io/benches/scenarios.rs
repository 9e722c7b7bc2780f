//! Criterion benchmarks of whole simulated flights: every built-in scenario,
//! with the paper's noisy sensor and no step recording (single thread).
#![allow(missing_docs, clippy::unwrap_used, clippy::expect_used)]

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use wellclear_io::{BUILTINS, builtin};
use wellclear_sim::{NullObserver, run};

fn bench_scenarios(c: &mut Criterion) {
    let mut group = c.benchmark_group("scenario");
    for (name, _) in BUILTINS {
        let (scenario, _) = builtin(name).unwrap().unwrap();
        group.bench_function(name, |b| {
            b.iter(|| run(black_box(&scenario), &mut NullObserver).unwrap())
        });
    }
    group.finish();
}

criterion_group!(benches, bench_scenarios);
criterion_main!(benches);
