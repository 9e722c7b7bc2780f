//! Robustness: arbitrary, hostile measurement sequences never panic and
//! never leave a non-finite state or a covariance that is not symmetric
//! positive definite.

use nalgebra::{Point3, Vector3};
use proptest::prelude::*;

use super::assert_healthy;
use crate::config::TrackerConfig;
use crate::measurement::{Angles, Measurement, MeasurementValue, Range};
use crate::tracker::Tracker;

/// Coordinates: ordinary, huge outliers, and NaN.
fn coordinate() -> impl Strategy<Value = f64> {
    prop_oneof![
        6 => -5e3..5e3f64,
        1 => Just(1e12),
        1 => Just(-1e12),
        1 => Just(f64::NAN),
    ]
}

/// σ: zero, ordinary, huge, negative or NaN.
fn sigma() -> impl Strategy<Value = f64> {
    prop_oneof![
        2 => Just(0.0),
        6 => 0.0..50.0f64,
        1 => Just(1e9),
        1 => Just(-1.0),
        1 => Just(f64::NAN),
    ]
}

/// Times: repeated, out of order, and the odd NaN.
fn time() -> impl Strategy<Value = f64> {
    prop_oneof![
        4 => (0u32..20).prop_map(|k| f64::from(k) * 0.25),
        1 => Just(f64::NAN),
        1 => Just(1e6),
    ]
}

fn point() -> impl Strategy<Value = Point3<f64>> {
    (coordinate(), coordinate(), coordinate()).prop_map(|(x, y, z)| Point3::new(x, y, z))
}

fn measurement() -> impl Strategy<Value = Measurement> {
    let position = (point(), sigma()).prop_map(|(p, s)| MeasurementValue::Position {
        position_ned_m: p,
        sigma_m: Vector3::new(s, s * 0.5, s),
    });
    let position_velocity = (
        point(),
        sigma(),
        point(),
        sigma(),
        proptest::option::of(0u32..3),
    )
        .prop_map(|(p, sp, v, sv, icao)| MeasurementValue::PositionVelocity {
            position_ned_m: p,
            position_sigma_m: Vector3::repeat(sp),
            velocity_ned_mps: v.coords * 0.01,
            velocity_sigma_mps: Vector3::repeat(sv),
            icao,
        });
    let angles = (
        point(),
        -4.0..4.0f64,
        -1.6..1.6f64,
        prop_oneof![Just(0.0), 0.0..0.05f64, Just(f64::NAN)],
        proptest::option::of((
            prop_oneof![Just(0.0), 0.5..1e4f64, Just(1e12)],
            sigma(),
            prop_oneof![Just(0.0), 0.0..0.5f64, Just(1e6), Just(f64::NAN)],
        )),
    )
        .prop_map(|(own, azimuth_rad, elevation_rad, sigma_rad, range)| {
            MeasurementValue::Angles(Angles {
                own_position_ned_m: own,
                azimuth_rad,
                elevation_rad,
                sigma_rad,
                range: range.map(|(range_m, sigma_m, scale_sigma)| Range {
                    range_m,
                    sigma_m,
                    scale_sigma,
                }),
            })
        });
    (
        time(),
        prop_oneof![position, position_velocity, angles],
        proptest::option::of(0usize..3),
        // Two sensors: a second camera's biased ranges meet a track whose
        // bias is the first's.
        0usize..2,
    )
        .prop_map(|(time_s, value, truth_index, sensor)| Measurement {
            time_s,
            sensor,
            value,
            truth_index,
        })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(200))]

    #[test]
    fn hostile_sequences_keep_every_track_healthy(
        scans in proptest::collection::vec(proptest::collection::vec(measurement(), 0..5), 1..25),
        psd in prop_oneof![Just(0.0), Just(4.0), Just(1e4)],
    ) {
        let config = TrackerConfig { acceleration_psd_m2ps3: psd, ..TrackerConfig::default() };
        let mut tracker = Tracker::try_new(config).unwrap();
        for scan in &scans {
            tracker.process_scan(scan);
            // A duplicate of the scan: zero time step, same measurements.
            tracker.process_scan(scan);
            assert_healthy(&tracker);
            if let Some(m) = scan.first() {
                tracker.prune(m.time_s);
                assert_healthy(&tracker);
            }
        }
        let invalid = scans.iter().flatten().filter(|m| !m.is_valid()).count() as u64;
        prop_assert_eq!(tracker.counters().invalid_measurements, 2 * invalid);
        prop_assert_eq!(tracker.counters().scans, 2 * scans.len() as u64);
    }

    /// Repeated measurements of one point at one time (zero time steps):
    /// the covariance shrinks but stays positive definite.
    #[test]
    fn repeated_identical_measurements(
        sigma_m in prop_oneof![Just(0.0), 1e-6..10.0f64],
        repeats in 1usize..200,
    ) {
        let mut tracker = Tracker::try_new(TrackerConfig::default()).unwrap();
        let m = Measurement {
            time_s: 1.0,
            sensor: 0,
            value: MeasurementValue::Position {
                position_ned_m: Point3::new(10.0, 20.0, -30.0),
                sigma_m: Vector3::repeat(sigma_m),
            },
            truth_index: None,
        };
        for _ in 0..repeats {
            tracker.process_scan(&[m]);
        }
        assert_healthy(&tracker);
        prop_assert_eq!(tracker.tracks().len(), 1);
    }
}
