#![allow(clippy::unwrap_used)]
use super::*;
use proptest::prelude::*;

const ICAO: u32 = 0xABCDEF;

/// A straight constant-velocity flight: 20 m/s south from 3 km north.
fn straight(time_s: f64) -> AdsbReport {
    let velocity = Vector3::new(-20.0, 0.0, 0.0);
    AdsbReport {
        icao: ICAO,
        time_s,
        position_ned_m: Point3::new(3000.0, 0.0, -50.0) + velocity * time_s,
        velocity_ned_mps: velocity,
    }
}

fn shifted(mut r: AdsbReport, north_m: f64, east_m: f64) -> AdsbReport {
    r.position_ned_m += Vector3::new(north_m, east_m, 0.0);
    r
}

fn fresh() -> Plausibility {
    Plausibility::new(PlausibilityOptions::default())
}

#[test]
fn traffic_plausibility_consistent_track_passes_100_reports() {
    let mut p = fresh();
    for i in 0..100 {
        assert_eq!(p.check(&straight(f64::from(i)), None), Ok(()), "report {i}");
    }
    assert_eq!(p.len(), 1);
}

#[test]
fn traffic_plausibility_jump_then_three_consistent_reports() {
    let mut p = fresh();
    for i in 0..10 {
        p.check(&straight(f64::from(i)), None).unwrap();
    }
    // From t = 10 s the track continues 2 km east of where it was.
    let jumped = |t: f64| shifted(straight(t), 0.0, 2000.0);
    assert_eq!(p.check(&jumped(10.0), None), Err(AdsbRejection::Jump));
    assert_eq!(p.check(&jumped(11.0), None), Err(AdsbRejection::Jump));
    // The third consistent report of the new track re-accepts it.
    assert_eq!(p.check(&jumped(12.0), None), Ok(()));
    for i in 13..30 {
        assert_eq!(p.check(&jumped(f64::from(i)), None), Ok(()), "report {i}");
    }
}

#[test]
fn traffic_plausibility_suspect_candidate_restarts_on_another_jump() {
    let mut p = fresh();
    p.check(&straight(0.0), None).unwrap();
    assert_eq!(
        p.check(&shifted(straight(3.0), 2000.0, 0.0), None),
        Err(AdsbRejection::Jump)
    );
    assert_eq!(
        p.check(&shifted(straight(6.0), 2000.0, 0.0), None),
        Err(AdsbRejection::Jump)
    );
    // Another 2 km away: a new candidate, not the third of the first.
    assert_eq!(
        p.check(&shifted(straight(9.0), -2000.0, 0.0), None),
        Err(AdsbRejection::Jump)
    );
}

#[test]
fn traffic_plausibility_report_on_ownship_is_rejected() {
    let mut p = fresh();
    let r = straight(0.0);
    let own = OwnshipState::new(
        r.position_ned_m + Vector3::new(6.0, 8.0, 0.0),
        Vector3::zeros(),
    );
    assert_eq!(p.check(&r, Some(&own)), Err(AdsbRejection::OnOwnship));
    // 10 m horizontally but 20 m vertically: another aircraft.
    let above = OwnshipState::new(
        own.position_ned_m + Vector3::new(0.0, 0.0, 20.0),
        Vector3::zeros(),
    );
    assert_eq!(p.check(&r, Some(&above)), Ok(()));
    // A NaN ownship does not reject (nor accept a NaN report).
    let nan = OwnshipState::new(Point3::new(f64::NAN, 0.0, 0.0), Vector3::zeros());
    assert_eq!(p.check(&straight(1.0), Some(&nan)), Ok(()));
}

#[test]
fn traffic_plausibility_duplicate_address_is_held_10_s() {
    let mut p = fresh();
    for i in 0..5 {
        p.check(&straight(f64::from(i)), None).unwrap();
    }
    // A second transmitter with the same address, 5 km east, 0.5 s later.
    let other = |t: f64| shifted(straight(t), 0.0, 5000.0);
    assert_eq!(p.check(&other(4.5), None), Err(AdsbRejection::Jump));
    assert_eq!(
        p.check(&straight(5.0), None),
        Err(AdsbRejection::DuplicateAddress)
    );
    // Held from t = 5 s: the other transmitter goes silent, and the real
    // track is still refused until the hold ends at 15 s.
    for i in 6..15 {
        let t = f64::from(i);
        assert_eq!(
            p.check(&straight(t), None),
            Err(AdsbRejection::DuplicateAddress),
            "t = {t}"
        );
    }
    assert_eq!(p.check(&straight(15.0), None), Ok(()));
    assert_eq!(p.check(&straight(16.0), None), Ok(()));
}

#[test]
fn traffic_plausibility_duplicates_that_persist_extend_the_hold() {
    let mut p = fresh();
    p.check(&straight(0.0), None).unwrap();
    let other = |t: f64| shifted(straight(t), 0.0, 5000.0);
    let mut results = Vec::new();
    for i in 1..40 {
        let t = f64::from(i);
        results.push(p.check(&other(t - 0.5), None));
        results.push(p.check(&straight(t), None));
    }
    // One jump, then duplicates for as long as both transmit.
    assert_eq!(results[0], Err(AdsbRejection::Jump));
    assert!(
        results[1..]
            .iter()
            .all(|r| *r == Err(AdsbRejection::DuplicateAddress))
    );
}

#[test]
fn traffic_plausibility_forgets_silent_addresses() {
    let mut p = fresh();
    p.check(&straight(0.0), None).unwrap();
    let mut other = straight(30.0);
    other.icao = 1;
    p.check(&other, None).unwrap();
    assert_eq!(p.len(), 2);
    p.forget_older_than(10.0);
    assert_eq!(p.len(), 1);
    // Heard again after 60 s far away: a new address, accepted.
    let mut p = fresh();
    p.check(&straight(0.0), None).unwrap();
    let mut silent = other;
    silent.icao = 2;
    p.check(&silent, None).unwrap();
    let back = shifted(straight(61.0), 0.0, 9000.0);
    assert_eq!(p.check(&back, None), Ok(()));
}

/// Regression: a flood of made-up addresses grew the state without bound
/// (60 s of memory of every address ever heard).
#[test]
fn traffic_plausibility_a_flood_of_addresses_is_capped() {
    let mut p = fresh();
    let max = PlausibilityOptions::default().max_addresses;
    let flood = |icao: u32| AdsbReport {
        icao,
        ..shifted(straight(1.0), 0.0, 100.0 * f64::from(icao))
    };
    for icao in 0..max as u32 {
        assert_eq!(p.check(&flood(icao), None), Ok(()));
    }
    assert_eq!(
        p.check(&flood(max as u32), None),
        Err(AdsbRejection::TooManyAddresses)
    );
    assert_eq!(p.len(), max);
    // Addresses already known go on being judged; once the flood is
    // forgotten, new ones are heard again.
    assert_eq!(p.check(&flood(7), None), Ok(()));
    p.forget_older_than(100.0);
    assert_eq!(p.check(&flood(max as u32 + 1), None), Ok(()));
}

#[test]
fn traffic_plausibility_nan_is_never_accepted() {
    let mut p = fresh();
    p.check(&straight(0.0), None).unwrap();
    let mut r = straight(1.0);
    r.position_ned_m.y = f64::NAN;
    assert_eq!(p.check(&r, None), Err(AdsbRejection::NoPosition));
    let mut r = straight(1.0);
    r.velocity_ned_mps.z = f64::INFINITY;
    assert_eq!(p.check(&r, None), Err(AdsbRejection::NoVelocity));
    let mut r = straight(1.0);
    r.time_s = f64::NAN;
    assert_eq!(p.check(&r, None), Err(AdsbRejection::Stale));
    // A NaN report of an unknown address is refused too.
    let mut r = straight(1.0);
    (r.icao, r.position_ned_m.x) = (7, f64::NAN);
    assert!(p.check(&r, None).is_err());
    assert_eq!(p.check(&straight(1.0), None), Ok(()));
}

/// A standard normal from two uniforms in (0, 1] (Box–Muller).
fn normal(u1: f64, u2: f64) -> f64 {
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

proptest! {
    /// Reports of a straight constant-velocity flight, position noise σ
    /// = 15 m per axis (velocity 1.5 m/s), always pass.
    #[test]
    fn traffic_plausibility_noisy_straight_flight_always_passes(
        north_mps in -250.0f64..250.0,
        east_mps in -250.0f64..250.0,
        down_mps in -20.0f64..20.0,
        period_s in 0.2f64..5.0,
        uniforms in prop::collection::vec((1e-12f64..1.0, 0.0f64..1.0), 60 * 6),
    ) {
        let options = PlausibilityOptions::default();
        let mut p = Plausibility::new(options);
        let velocity = Vector3::new(north_mps, east_mps, down_mps);
        let start = Point3::new(-5000.0, 2000.0, -300.0);
        let noise = |i: usize| -> f64 {
            let (u1, u2) = uniforms[i];
            normal(u1, u2)
        };
        for k in 0..60 {
            let t = k as f64 * period_s;
            let n = |j: usize| noise(6 * k + j);
            let report = AdsbReport {
                icao: ICAO,
                time_s: t,
                position_ned_m: start + velocity * t
                    + Vector3::new(n(0), n(1), n(2)) * options.position_sigma_m,
                velocity_ned_mps: velocity
                    + Vector3::new(n(3), n(4), n(5)) * options.velocity_sigma_mps,
            };
            prop_assert_eq!(p.check(&report, None), Ok(()), "report {}", k);
        }
    }

    /// Whatever the numbers, a report with a NaN is refused and nothing
    /// panics.
    #[test]
    fn traffic_plausibility_any_nan_is_refused(
        values in prop::collection::vec(prop_oneof![Just(f64::NAN), -1e6f64..1e6], 7),
        nan_at in 0usize..7,
    ) {
        let mut p = fresh();
        p.check(&straight(0.0), None).unwrap();
        let mut v = values.clone();
        v[nan_at] = f64::NAN;
        let r = AdsbReport {
            icao: ICAO,
            time_s: v[0],
            position_ned_m: Point3::new(v[1], v[2], v[3]),
            velocity_ned_mps: Vector3::new(v[4], v[5], v[6]),
        };
        prop_assert!(p.check(&r, None).is_err());
    }
}
