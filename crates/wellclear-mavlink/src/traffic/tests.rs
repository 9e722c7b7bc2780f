#![allow(clippy::unwrap_used)]
use super::*;
use proptest::prelude::*;

fn home() -> LocalNed {
    LocalNed::new(Geodetic::try_from_degrees(47.397742, 8.545594, 488.0).unwrap())
}

fn valid() -> ADSB_VEHICLE_DATA {
    ADSB_VEHICLE_DATA {
        ICAO_address: 0x123456,
        lat: 474_067_365,
        lon: 85_455_940,
        altitude: 538_000,
        heading: 9_000,
        hor_velocity: 2_000,
        ver_velocity: -250,
        flags: AdsbFlags::all(),
        tslc: 0,
        ..ADSB_VEHICLE_DATA::DEFAULT
    }
}

fn check(data: &ADSB_VEHICLE_DATA) -> Result<AdsbReport, AdsbRejection> {
    report_from_adsb(data, 100.0, &home(), &AdsbOptions::default())
}

#[test]
fn traffic_valid_report_is_placed_and_oriented() {
    let r = check(&valid()).unwrap();
    assert!((r.position_ned_m.x - 1000.0).abs() < 0.1, "{r:?}");
    assert!(r.position_ned_m.y.abs() < 0.01);
    assert!((r.velocity_ned_mps.y - 20.0).abs() < 1e-9 && r.velocity_ned_mps.x.abs() < 1e-9);
    assert_eq!(r.velocity_ned_mps.z, 2.5); // descending 2.5 m/s: down positive
    assert_eq!(r.time_s, 100.0);
}

#[test]
fn traffic_missing_flags_are_rejected() {
    let cases = [
        (
            AdsbFlags::ADSB_FLAGS_VALID_COORDS,
            AdsbRejection::NoPosition,
        ),
        (
            AdsbFlags::ADSB_FLAGS_VALID_ALTITUDE,
            AdsbRejection::NoAltitude,
        ),
        (
            AdsbFlags::ADSB_FLAGS_VALID_VELOCITY,
            AdsbRejection::NoVelocity,
        ),
        (
            AdsbFlags::ADSB_FLAGS_VALID_HEADING,
            AdsbRejection::NoVelocity,
        ),
    ];
    for (flag, rejection) in cases {
        let mut d = valid();
        d.flags -= flag;
        assert_eq!(check(&d), Err(rejection), "{flag:?}");
    }
}

#[test]
fn traffic_out_of_range_fields_are_rejected() {
    let mut d = valid();
    d.lat = 900_000_001;
    assert_eq!(check(&d), Err(AdsbRejection::LatitudeOutOfRange));
    d = valid();
    d.lon = -1_800_000_001;
    assert_eq!(check(&d), Err(AdsbRejection::LongitudeOutOfRange));
    d = valid();
    d.altitude = 20_000_001;
    assert_eq!(check(&d), Err(AdsbRejection::AltitudeOutOfRange));
    d.altitude = -1_000_001;
    assert_eq!(check(&d), Err(AdsbRejection::AltitudeOutOfRange));
    d = valid();
    d.hor_velocity = 40_001;
    assert_eq!(check(&d), Err(AdsbRejection::SpeedOutOfRange));
    d = valid();
    d.ver_velocity = -10_001;
    assert_eq!(check(&d), Err(AdsbRejection::SpeedOutOfRange));
    d = valid();
    d.heading = u16::MAX;
    assert_eq!(check(&d), Err(AdsbRejection::NoVelocity));
    // The limits themselves are accepted.
    d = valid();
    (d.lat, d.lon, d.hor_velocity, d.ver_velocity) = (900_000_000, 1_800_000_000, 40_000, 10_000);
    assert!(check(&d).is_ok());
}

#[test]
fn traffic_age_sets_time_and_stale_is_rejected() {
    let mut d = valid();
    d.tslc = 3;
    assert_eq!(check(&d).unwrap().time_s, 97.0);
    d.tslc = 4;
    assert_eq!(check(&d), Err(AdsbRejection::Stale));
    let nan = report_from_adsb(&valid(), f64::NAN, &home(), &AdsbOptions::default());
    assert_eq!(nan, Err(AdsbRejection::Stale));
}

#[test]
fn traffic_round_trip_report_adsb_report() {
    let frame = home();
    let report = AdsbReport {
        icao: 0xC0FFEE,
        time_s: 42.0,
        position_ned_m: Point3::new(-2345.678, 1234.567, -61.234),
        velocity_ned_mps: Vector3::new(-13.21, 7.89, -1.23),
    };
    let data = adsb_of(&report, &frame, 42.0);
    assert_eq!((data.squawk, data.tslc), (1200, 0));
    assert_eq!(data.callsign.to_str().unwrap(), "WCC0FFEE");
    let back = report_from_adsb(&data, 42.0, &frame, &AdsbOptions::default()).unwrap();
    assert_eq!((back.icao, back.time_s), (report.icao, report.time_s));
    // 1e-7 deg is ≈ 1.1 cm of latitude, 0.75 cm of longitude here; mm.
    assert!(
        (back.position_ned_m - report.position_ned_m).norm() < 0.015,
        "{back:?}"
    );
    // cm/s and cdeg: 0.005 cdeg of 15.4 m/s is 0.13 mm/s.
    assert!(
        (back.velocity_ned_mps - report.velocity_ned_mps).norm() < 0.01,
        "{back:?}"
    );
}

#[test]
fn traffic_adsb_of_an_impossible_position_has_no_valid_coords() {
    let report = AdsbReport {
        icao: 1,
        time_s: 0.0,
        position_ned_m: Point3::new(f64::NAN, 0.0, 0.0),
        velocity_ned_mps: Vector3::new(f64::INFINITY, 0.0, 0.0),
    };
    let data = adsb_of(&report, &home(), 0.0);
    assert_eq!(check(&data), Err(AdsbRejection::NoPosition));
}

#[test]
fn traffic_measurement_carries_sigmas_and_address() {
    let r = check(&valid()).unwrap();
    let m = measurement_of(&r, &AdsbOptions::default(), 3);
    assert!(m.is_valid());
    assert_eq!((m.sensor, m.time_s), (3, 100.0));
    let MeasurementValue::PositionVelocity {
        icao,
        velocity_sigma_mps,
        position_ned_m,
        ..
    } = m.value
    else {
        panic!("not a position-velocity measurement")
    };
    assert_eq!(icao, Some(0x123456));
    assert_eq!(position_ned_m, r.position_ned_m);
    assert_eq!(velocity_sigma_mps, Vector3::new(1.5, 1.5, 1.0));
}

proptest! {
    /// Any message either is rejected or gives a finite report inside the
    /// accepted ranges; nothing panics.
    #[test]
    fn traffic_any_message_is_rejected_or_finite(
        lat: i32, lon: i32, altitude: i32, heading: u16, hor: u16, ver: i16,
        flags: u16, tslc: u8, received_s in -1e9f64..1e9,
    ) {
        let d = ADSB_VEHICLE_DATA {
            lat, lon, altitude, heading, hor_velocity: hor, ver_velocity: ver,
            flags: AdsbFlags::from_bits_truncate(flags), tslc,
            ..ADSB_VEHICLE_DATA::DEFAULT
        };
        if let Ok(r) = report_from_adsb(&d, received_s, &home(), &AdsbOptions::default()) {
            prop_assert!(r.is_finite());
            prop_assert!(r.velocity_ned_mps.xy().norm() <= MAX_HORIZONTAL_SPEED_MPS + 1e-9);
            prop_assert!(r.time_s <= received_s && r.time_s >= received_s - 3.0);
        }
    }
}
