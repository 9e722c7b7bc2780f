//! Criterion benchmarks of the tracker's per-measurement work: (a) one
//! prediction and Position update of a confirmed track, streaming (as in
//! the tracker; axes uncorrelated, as in a track started from positions,
//! or correlated by an earlier angles update) and on a fresh copy each
//! time, (b) one camera EKF
//! update (angles and range), both with the routines `process_scan`
//! applies to an associated pair ([`Track::predict_to`], [`Track::update`]),
//! and (c) a whole scan of one measurement on one track (gating,
//! assignment and management included).
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]
#![allow(missing_docs)]

use std::hint::black_box;

use criterion::{BatchSize, Criterion, criterion_group, criterion_main};
use nalgebra::{Point3, Vector3};
use wellclear_sense::config::TrackerConfig;
use wellclear_sense::measurement::{Angles, Range, azimuth_elevation};
use wellclear_sense::tracker::{Track, TrackStatus, Tracker};
use wellclear_sense::{Measurement, MeasurementValue};

const RATE_HZ: f64 = 15.0;

/// A deterministic ±5 m "noise" (no RNG in the measured loop).
fn wiggle(k: u64, axis: u64) -> f64 {
    (((k * 2_654_435_761 + axis * 40_503) % 1000) as f64 / 100.0) - 5.0
}

fn truth_m(time_s: f64) -> Vector3<f64> {
    Vector3::new(2000.0 - 40.0 * time_s, 300.0 + 5.0 * time_s, -400.0)
}

fn position_at(k: u64) -> Measurement {
    let time_s = k as f64 / RATE_HZ;
    let p = truth_m(time_s) + Vector3::new(wiggle(k, 0), wiggle(k, 1), wiggle(k, 2));
    Measurement {
        time_s,
        sensor: 0,
        value: MeasurementValue::Position {
            position_ned_m: Point3::from(p),
            sigma_m: Vector3::repeat(5.0),
        },
        truth_index: Some(0),
    }
}

/// A camera's angles and range at `time_s`, the range's bias of relative σ
/// `scale_sigma` (0: none).
fn angles_at(time_s: f64, scale_sigma: f64) -> Measurement {
    let own = Vector3::new(30.0 * time_s, 0.0, -300.0);
    let relative = truth_m(time_s) - own;
    let (azimuth_rad, elevation_rad) = azimuth_elevation(&relative);
    Measurement {
        time_s,
        sensor: 1,
        value: MeasurementValue::Angles(Angles {
            own_position_ned_m: Point3::from(own),
            azimuth_rad: azimuth_rad + 2e-4,
            elevation_rad: elevation_rad - 1e-4,
            sigma_rad: 0.5e-3,
            range: Some(Range {
                range_m: relative.norm() + 20.0,
                sigma_m: 50.0,
                scale_sigma,
            }),
        }),
        truth_index: Some(0),
    }
}

/// A tracker with one confirmed track after 10 s of Position scans.
fn steady_tracker() -> (Tracker, u64) {
    let mut tracker = Tracker::try_new(TrackerConfig::default()).unwrap();
    let steps = 150;
    for k in 0..steps {
        tracker.process_scan(&[position_at(k)]);
    }
    assert_eq!(tracker.tracks().len(), 1);
    assert_eq!(tracker.tracks()[0].status, TrackStatus::Confirmed);
    (tracker, steps)
}

const STREAM_LENGTH: usize = 1 << 14;

/// The per-measurement work of a steady track: one track, warm in the
/// cache as in the tracker, predicted to and updated with each of a stream
/// of 15 Hz measurements (precomputed, so the stream's arithmetic is not
/// timed; a fresh copy of `track` every `restart_every` measurements).
fn bench_stream(
    c: &mut Criterion,
    name: &str,
    track: &Track,
    stream: &[Measurement],
    restart_every: usize,
) {
    let config = TrackerConfig::default();
    let mut streaming = track.clone();
    let mut k = 0;
    c.bench_function(name, |b| {
        b.iter(|| {
            if k == restart_every {
                streaming = track.clone();
                k = 0;
            }
            let m = &stream[k];
            k += 1;
            streaming.predict_to(black_box(m.time_s), &config);
            streaming.update(black_box(m), &config).unwrap();
        })
    });
}

fn benches(c: &mut Criterion) {
    let config = TrackerConfig::default();
    let (tracker, next) = steady_tracker();
    let track: Track = tracker.tracks()[0].clone();

    let stream: Vec<Measurement> = (next..next + STREAM_LENGTH as u64)
        .map(position_at)
        .collect();
    // A track started from positions has uncorrelated axes, and keeps
    // them (the tracker's axis-by-axis shortcut).
    bench_stream(
        c,
        "tracker/predict_update_position",
        &track,
        &stream,
        STREAM_LENGTH,
    );
    // One angles update correlates the axes: the general 6 × 6 routines.
    // Position updates alone make the correlation decay geometrically
    // (through subnormal numbers, which are slow, after a few hundred
    // updates), so the track is restarted every 4 s (60 measurements) as
    // if the camera updated it again.
    let mut coupled = track.clone();
    coupled
        .update(&angles_at(track.time_s, 0.0), &config)
        .unwrap();
    bench_stream(
        c,
        "tracker/predict_update_position_coupled",
        &coupled,
        &stream,
        60,
    );

    // The same on a fresh copy of the track each time, out of the cache
    // (criterion's batched inputs): an upper bound.
    let measurement = position_at(next);
    c.bench_function("tracker/predict_update_position_fresh_copy", |b| {
        b.iter_batched_ref(
            || track.clone(),
            |t| {
                t.predict_to(black_box(measurement.time_s), &config);
                t.update(black_box(&measurement), &config).unwrap();
            },
            BatchSize::SmallInput,
        )
    });

    // Update only, at the track's own time (no prediction): a range of
    // white error (a radar's) ...
    let camera = angles_at(track.time_s, 0.0);
    c.bench_function("tracker/update_camera_angles_range", |b| {
        b.iter_batched_ref(
            || track.clone(),
            |t| t.update(black_box(&camera), &config).unwrap(),
            BatchSize::SmallInput,
        )
    });
    // ... and the default camera's size-based range, whose bias the track
    // already considers (the camera's every update after its first).
    let biased = angles_at(track.time_s, 0.25);
    let mut considering = track.clone();
    considering.update(&biased, &config).unwrap();
    assert!(considering.range_bias.is_some());
    c.bench_function("tracker/update_camera_angles_biased_range", |b| {
        b.iter_batched_ref(
            || considering.clone(),
            |t| t.update(black_box(&biased), &config).unwrap(),
            BatchSize::SmallInput,
        )
    });

    // A whole scan, the tracker advancing with the measurements.
    let mut scanning = tracker.clone();
    let mut k = next;
    c.bench_function("tracker/process_scan_1x1", |b| {
        b.iter(|| {
            let m = position_at(k);
            k += 1;
            scanning.process_scan(black_box(std::slice::from_ref(&m)));
        })
    });
    assert_eq!(scanning.tracks().len(), 1);
}

criterion_group!(tracker, benches);
criterion_main!(tracker);
