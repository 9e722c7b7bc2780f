//! Render + detect one default 1280 × 720 frame (a 10 m target at 1.5 km),
//! and each stage alone.

// A bench aborts on a broken setup like a test does.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]
#![allow(missing_docs)]

use criterion::{Criterion, criterion_group, criterion_main};
use nalgebra::{Point3, Vector3};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use std::hint::black_box;
use std::time::Duration;
use wellclear_core::OwnshipState;
use wellclear_vision::detect::black_top_hat;
use wellclear_vision::render::target_at;
use wellclear_vision::{DetectorOptions, ImageCamera, SceneOptions, Sky, detect, render_frame};

/// The calling thread's CPU time so far (the first field of
/// `/proc/thread-self/schedstat`, ns), if the kernel reports it.
fn cpu_time() -> Option<Duration> {
    let stat = std::fs::read_to_string("/proc/thread-self/schedstat").ok()?;
    let ns: u64 = stat.split_whitespace().next()?.parse().ok()?;
    Some(Duration::from_nanos(ns))
}

fn bench(c: &mut Criterion) {
    let camera = ImageCamera::default();
    let sky = Sky::new(&camera, &SceneOptions::default(), 1).unwrap();
    let own = OwnshipState::new(Point3::origin(), Vector3::new(20.0, 0.0, 0.0));
    let target = target_at(
        Point3::new(1500.0, 80.0, -40.0),
        Vector3::new(-60.0, 10.0, 0.0),
        10.0,
    );
    let options = DetectorOptions::default();
    let mut rng = ChaCha8Rng::seed_from_u64(2);
    c.bench_function("render+detect 1280x720", |b| {
        b.iter(|| {
            let frame = render_frame(&camera, &sky, &own, &[target], &mut rng).unwrap();
            black_box(detect(&frame, &options).unwrap())
        })
    });
    // The same, timed by the thread's CPU time (Linux schedstat) rather
    // than the wall clock: on a loaded machine the wall clock counts the
    // time spent waiting for a core.
    if cpu_time().is_some() {
        c.bench_function("render+detect 1280x720 (CPU time)", |b| {
            b.iter_custom(|iterations| {
                let start = cpu_time().unwrap_or_default();
                for _ in 0..iterations {
                    let frame = render_frame(&camera, &sky, &own, &[target], &mut rng).unwrap();
                    black_box(detect(&frame, &options).unwrap());
                }
                cpu_time().unwrap_or_default().saturating_sub(start)
            })
        });
    }
    c.bench_function("render 1280x720", |b| {
        b.iter(|| black_box(render_frame(&camera, &sky, &own, &[target], &mut rng).unwrap()))
    });
    let frame = render_frame(&camera, &sky, &own, &[target], &mut rng).unwrap();
    c.bench_function("black top-hat 7x7 1280x720", |b| {
        b.iter(|| black_box(black_top_hat(&frame, 3)))
    });
    c.bench_function("detect 1280x720", |b| {
        b.iter(|| black_box(detect(&frame, &options).unwrap()))
    });
    c.bench_function("sky (once per run)", |b| {
        b.iter(|| black_box(Sky::new(&camera, &SceneOptions::default(), 3).unwrap()))
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
