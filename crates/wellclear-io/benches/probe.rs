//! Criterion benchmark of `wellclear probe`: parsing, testing and writing
//! 10⁴ and 10⁶ rows (all three standards), in memory, on the global rayon
//! pool (all cores). At 10⁶ rows the result (~40 MB) goes through the
//! temporary-file staging, as in the command.
#![allow(missing_docs, clippy::unwrap_used, clippy::expect_used)]

use std::fmt::Write;
use std::hint::black_box;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use wellclear_core::Named;
use wellclear_core::volume::Standard;
use wellclear_io::probe::{COLUMNS, ProbeOptions, probe};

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
    for (rows, label, samples) in [
        (10_000, "probe_10k_rows", 50),
        (1_000_000, "probe_1m_rows", 10),
    ] {
        let text = input(rows);
        let mut group = c.benchmark_group(label);
        group.sample_size(samples);
        group.throughput(Throughput::Elements(rows as u64));
        for &standard in Standard::ALL {
            group.bench_function(standard.name(), |b| {
                b.iter(|| {
                    let mut out = Vec::with_capacity(48 * rows);
                    probe(
                        black_box(text.as_bytes()),
                        "bench",
                        standard,
                        &ProbeOptions::default(),
                        &mut out,
                    )
                    .unwrap();
                    out
                })
            });
        }
        group.finish();
    }
}

criterion_group!(benches, bench_probe);
criterion_main!(benches);
