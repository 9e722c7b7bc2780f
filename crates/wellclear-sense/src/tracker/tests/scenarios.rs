//! Whole-scenario behaviour: identities through a crossing, bearing-only
//! convergence, coasting and deletion, late ADS-B, determinism.

use nalgebra::{Point3, Vector3, Vector6};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use super::{angles, assert_healthy, average_band, nees, normal3, position, propagate_truth};
use crate::config::TrackerConfig;
use crate::measurement::{Measurement, MeasurementValue};
use crate::tracker::{TrackStatus, Tracker};

/// Truth of a constant-velocity target: position at `time_s`.
fn constant_velocity(
    start_m: Vector3<f64>,
    velocity_mps: Vector3<f64>,
    time_s: f64,
) -> Vector6<f64> {
    let p = start_m + velocity_mps * time_s;
    Vector6::new(
        p.x,
        p.y,
        p.z,
        velocity_mps.x,
        velocity_mps.y,
        velocity_mps.z,
    )
}

/// Runs two targets crossing at right angles (same altitude, same place
/// at t = 20 s) through a Position sensor and returns the tracker.
fn crossing(seed: u64) -> (Tracker, Vec<(u64, Option<usize>)>) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut tracker = Tracker::try_new(TrackerConfig::default()).unwrap();
    let centre = Vector3::new(2000.0, 0.0, -300.0);
    let velocities = [
        Vector3::new(30.0, 30.0, 0.0),
        Vector3::new(30.0, -30.0, 0.0),
    ];
    let mut before = Vec::new();
    for step in 0..=600 {
        let time_s = step as f64 / 15.0;
        let mut scan: Vec<Measurement> = velocities
            .iter()
            .enumerate()
            .map(|(k, v)| {
                let truth = constant_velocity(centre - v * 20.0, *v, time_s);
                position(&mut rng, time_s, &truth, 5.0, k)
            })
            .collect();
        if step % 2 == 1 {
            scan.reverse(); // the order of a scan carries no information
        }
        tracker.process_scan(&scan);
        tracker.prune(time_s);
        if step == 225 {
            // t = 15 s, before the crossing.
            before = tracker
                .tracks()
                .iter()
                .map(|t| (t.id.0, t.truth_index))
                .collect();
        }
    }
    (tracker, before)
}

#[test]
fn crossing_targets_keep_their_identities() {
    for seed in 0..20 {
        let (tracker, before) = crossing(seed);
        assert_eq!(before.len(), 2, "seed {seed}: {before:?}");
        let after: Vec<(u64, Option<usize>)> = tracker
            .tracks()
            .iter()
            .map(|t| (t.id.0, t.truth_index))
            .collect();
        assert_eq!(
            before, after,
            "seed {seed}: identities swapped or tracks lost"
        );
        for track in tracker.tracks() {
            assert_eq!(track.status, TrackStatus::Confirmed);
            // At t = 40 s, target k is at centre + 20 s × its velocity.
            let k = track.truth_index.unwrap();
            let v = if k == 0 {
                Vector3::new(30.0, 30.0, 0.0)
            } else {
                Vector3::new(30.0, -30.0, 0.0)
            };
            let expected = Vector3::new(2000.0, 0.0, -300.0) + v * 20.0;
            assert!((track.state.fixed_rows::<3>(0) - expected).norm() < 15.0);
            assert!((track.state.fixed_rows::<3>(3) - v).norm() < 5.0);
        }
        assert_healthy(&tracker);
    }
}

#[test]
fn identical_inputs_give_bitwise_identical_tracks() {
    let (a, _) = crossing(7);
    let (b, _) = crossing(7);
    let bits = |t: &Tracker| -> Vec<u64> {
        t.tracks()
            .iter()
            .flat_map(|t| {
                t.state
                    .iter()
                    .chain(t.covariance.iter())
                    .map(|v| v.to_bits())
                    .chain([t.id.0, t.time_s.to_bits()])
                    .collect::<Vec<_>>()
            })
            .collect()
    };
    assert_eq!(bits(&a), bits(&b));
    assert!(!bits(&a).is_empty());
    // A clone evolves identically; a reset tracker behaves like a new one.
    let mut reset = a.clone();
    reset.reset();
    assert!(reset.tracks().is_empty());
    assert_eq!(reset.counters().scans, 0);
}

/// Final position error of a bearing-only track, the ownship weaving
/// laterally (`weave_m` amplitude) or flying straight.
fn bearing_only_error_m(weave_m: f64, seed: u64) -> f64 {
    let config = TrackerConfig {
        acceleration_psd_m2ps3: 0.05,
        max_position_sigma_m: 1e5,
        ..TrackerConfig::default()
    };
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut tracker = Tracker::try_new(config).unwrap();
    let target = |t: f64| {
        constant_velocity(
            Vector3::new(1800.0, 300.0, -400.0),
            Vector3::new(15.0, 0.0, 0.0),
            t,
        )
    };
    let omega = std::f64::consts::TAU / 30.0;
    let own = |t: f64| Vector3::new(20.0 * t, weave_m * (omega * t).sin(), -300.0);
    let end_s = 60.0;
    let mut time_s = 0.0;
    while time_s <= end_s {
        let m = angles(
            &mut rng,
            time_s,
            &own(time_s),
            &target(time_s),
            0.5e-3,
            None,
        );
        tracker.process_scan(&[m]);
        time_s += 1.0 / 15.0;
    }
    assert_healthy(&tracker);
    assert_eq!(tracker.tracks().len(), 1, "{:?}", tracker.tracks());
    let track = &tracker.tracks()[0];
    (track.state.fixed_rows::<3>(0) - target(track.time_s).fixed_rows::<3>(0)).norm()
}

#[test]
fn bearing_only_track_converges_when_the_ownship_weaves() {
    let prior_sigma_m = TrackerConfig::default().bearing_range_prior_sigma_m;
    for seed in 0..5 {
        // ±150 m every 30 s: at most 6.6 m/s² of lateral acceleration.
        let weaving = bearing_only_error_m(150.0, seed);
        let straight = bearing_only_error_m(0.0, seed);
        // The prior is 3 km for a target at 1.85 km: 1.15 km off.
        assert!(
            weaving < prior_sigma_m / 20.0,
            "seed {seed}: weaving error {weaving} m"
        );
        assert!(
            straight > 4.0 * weaving,
            "seed {seed}: straight {straight} m, weaving {weaving} m"
        );
    }
}

#[test]
fn a_target_that_leaves_is_coasted_then_deleted() {
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let mut tracker = Tracker::try_new(TrackerConfig::default()).unwrap();
    let velocity = Vector3::new(40.0, 10.0, -2.0);
    let target = |t: f64| constant_velocity(Vector3::new(1000.0, 200.0, -300.0), velocity, t);
    let mut step = 0;
    loop {
        let time_s = f64::from(step) / 15.0;
        if time_s > 12.0 {
            break;
        }
        // Seen for 5 s, then out of the field of regard: empty scans.
        let scan = if time_s <= 5.0 {
            vec![position(&mut rng, time_s, &target(time_s), 5.0, 0)]
        } else {
            vec![]
        };
        tracker.process_scan(&scan);
        tracker.prune(time_s);
        let alive = !tracker.tracks().is_empty();
        assert_eq!(alive, time_s <= 9.0 + 1e-9, "t = {time_s}");
        if let (true, Some(track)) = (time_s > 5.0, tracker.tracks().first()) {
            assert_eq!(track.status, TrackStatus::Confirmed);
            assert!((track.last_update_s - 5.0).abs() < 1e-9);
        }
        step += 1;
    }
    // Coasting: a scan of another target predicts the missed track.
    let mut tracker = Tracker::try_new(TrackerConfig::default()).unwrap();
    for step in 0..=30 {
        let time_s = f64::from(step) / 15.0;
        tracker.process_scan(&[position(&mut rng, time_s, &target(time_s), 5.0, 0)]);
    }
    let far = constant_velocity(Vector3::new(-5000.0, 0.0, 0.0), Vector3::zeros(), 0.0);
    tracker.process_scan(&[position(&mut rng, 4.0, &far, 5.0, 1)]);
    let coasted = &tracker.tracks()[0];
    assert_eq!((coasted.time_s, coasted.last_update_s), (4.0, 2.0));
    assert!((coasted.state.fixed_rows::<3>(0) - target(4.0).fixed_rows::<3>(0)).norm() < 20.0);
    assert_eq!(tracker.tracks().len(), 2);
}

/// ADS-B position and velocity of `truth` stamped `latency_s` earlier.
fn adsb(rng: &mut ChaCha8Rng, time_s: f64, truth: &Vector6<f64>) -> Measurement {
    let (position_sigma_m, velocity_sigma_mps) = (15.0, 1.5);
    let p = truth.fixed_rows::<3>(0) + normal3(rng) * position_sigma_m;
    let v = truth.fixed_rows::<3>(3) + normal3(rng) * velocity_sigma_mps;
    Measurement {
        time_s,
        sensor: 1,
        value: MeasurementValue::PositionVelocity {
            position_ned_m: Point3::from(p),
            position_sigma_m: Vector3::repeat(position_sigma_m),
            velocity_ned_mps: v,
            velocity_sigma_mps: Vector3::repeat(velocity_sigma_mps),
            icao: Some(0xA1B2C3),
        },
        truth_index: Some(0),
    }
}

/// Mean squared position error and mean NEES (over runs and the last
/// 20 s) of a target seen by a coarse Position sensor at 1 Hz, with or
/// without ADS-B reports delivered 0.5 s late (after the position scan of
/// the same second, so out of sequence).
fn late_adsb(with_adsb: bool) -> (f64, f64) {
    let psd = 0.5;
    let config = TrackerConfig {
        acceleration_psd_m2ps3: psd,
        gate_probability: 1.0 - 1e-9,
        ..TrackerConfig::default()
    };
    let (mut squared_error, mut nees_sum, mut count) = (0.0, 0.0, 0.0);
    for run in 0..50 {
        let mut rng = ChaCha8Rng::seed_from_u64(1000 + run);
        let mut tracker = Tracker::try_new(config).unwrap();
        let mut truth = Vector6::new(3000.0, 0.0, -500.0, -40.0, 5.0, 0.0);
        let mut truth_late = truth;
        for step in 0..=40 {
            let time_s = f64::from(step);
            if step > 0 {
                // The truth half a second ago, then now.
                propagate_truth(&mut rng, &mut truth, 0.5, psd);
                truth_late = truth;
                propagate_truth(&mut rng, &mut truth, 0.5, psd);
            }
            tracker.process_scan(&[position(&mut rng, time_s, &truth, 30.0, 0)]);
            if with_adsb && step > 0 {
                tracker.process_scan(&[adsb(&mut rng, time_s - 0.5, &truth_late)]);
            }
            assert_healthy(&tracker);
            assert_eq!(tracker.tracks().len(), 1, "run {run} step {step}");
            let track = &tracker.tracks()[0];
            assert_eq!(track.time_s, time_s);
            if step >= 20 {
                squared_error +=
                    (track.state.fixed_rows::<3>(0) - truth.fixed_rows::<3>(0)).norm_squared();
                nees_sum += nees(&track.state, &track.covariance, &truth);
                count += 1.0;
            }
        }
        if with_adsb {
            assert_eq!(tracker.tracks()[0].icao, Some(0xA1B2C3));
        }
    }
    (squared_error / count, nees_sum / count)
}

#[test]
fn late_adsb_reports_improve_the_estimate() {
    let (without, nees_without) = late_adsb(false);
    let (with, nees_with) = late_adsb(true);
    // 15 m ADS-B against 30 m positions: well under half the squared error.
    assert!(
        with < 0.5 * without,
        "{with} m² with ADS-B, {without} m² without"
    );
    // Neither over-confident: the mean NEES does not exceed the upper 95 %
    // bound of an average of 50 runs (the retrodiction is conservative).
    let (_, upper) = average_band(6, 50);
    assert!(
        nees_with < upper && nees_without < upper,
        "{nees_with} {nees_without}"
    );
}

#[test]
fn icao_reports_follow_their_track_or_move_to_a_new_one() {
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let mut tracker = Tracker::try_new(TrackerConfig::default()).unwrap();
    let truth = constant_velocity(
        Vector3::new(3000.0, 0.0, -500.0),
        Vector3::new(-40.0, 0.0, 0.0),
        0.0,
    );
    tracker.process_scan(&[adsb(&mut rng, 0.0, &truth)]);
    tracker.process_scan(&[adsb(
        &mut rng,
        1.0,
        &constant_velocity(
            Vector3::new(3000.0, 0.0, -500.0),
            Vector3::new(-40.0, 0.0, 0.0),
            1.0,
        ),
    )]);
    assert_eq!(tracker.tracks().len(), 1);
    assert_eq!(tracker.tracks()[0].icao, Some(0xA1B2C3));
    // The same address 5 km away: a new track takes the address.
    let jumped = constant_velocity(
        Vector3::new(-2000.0, 0.0, -500.0),
        Vector3::new(-40.0, 0.0, 0.0),
        2.0,
    );
    tracker.process_scan(&[adsb(&mut rng, 2.0, &jumped)]);
    let icaos: Vec<Option<u32>> = tracker.tracks().iter().map(|t| t.icao).collect();
    assert_eq!(icaos, vec![None, Some(0xA1B2C3)]);
    assert_eq!(tracker.tracks()[1].id.0, 2);
}
