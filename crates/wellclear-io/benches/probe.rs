//! Criterion benchmark of `wellclear probe`: parsing, testing and writing
//! 10 000 rows (all three standards).
#![allow(missing_docs, clippy::unwrap_used, clippy::expect_used)]

use std::fmt::Write;
use std::hint::black_box;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use wellclear_core::Named;
use wellclear_core::volume::Standard;
use wellclear_io::probe::{COLUMNS, probe};

fn input(rows: usize) -> String {
    let mut text = COLUMNS.join(",") + "\n";
    for i in 0..rows {
        let f = i as f64;
        let _ = writeln!(
            text,
            "enc-{i},{},{},{},32,0.5,0,{},{},{},{},{},{}",
            f % 100.0,
            (f * 7.0) % 50.0,
            -100.0,
            3000.0 + (f * 13.0) % 4000.0,
            -1500.0 + (f * 17.0) % 3000.0,
            -150.0 + (f * 3.0) % 300.0,
            -60.0 + (f * 0.37) % 40.0,
            -20.0 + (f * 0.23) % 40.0,
            -3.0 + (f * 0.11) % 6.0,
        );
    }
    text
}

fn bench_probe(c: &mut Criterion) {
    let rows = 10_000;
    let text = input(rows);
    let mut group = c.benchmark_group("probe_10k_rows");
    group.throughput(Throughput::Elements(rows as u64));
    for &standard in Standard::ALL {
        group.bench_function(standard.name(), |b| {
            b.iter(|| {
                let mut out = Vec::with_capacity(1 << 20);
                probe(
                    black_box(text.as_bytes()),
                    "bench",
                    standard,
                    180.0,
                    &mut out,
                )
                .unwrap();
                out
            })
        });
    }
    group.finish();
}

criterion_group!(benches, bench_probe);
criterion_main!(benches);
