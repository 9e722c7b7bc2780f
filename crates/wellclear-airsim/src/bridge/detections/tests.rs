#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use std::time::{Duration, Instant};

use nalgebra::{Point3, Vector3};
use proptest::prelude::*;
use wellclear_sense::measurement::azimuth_elevation;

use super::*;

const GOOD: &str =
    r#"{"time_s": 10.5, "azimuth_rad": 0.25, "elevation_rad": -0.1, "range_m": 800}"#;

#[test]
fn a_detection_is_read_with_or_without_its_range() {
    let d = parse_datagram(GOOD.as_bytes()).unwrap();
    assert_eq!(
        d,
        Detection {
            time_s: 10.5,
            azimuth_rad: 0.25,
            elevation_rad: -0.1,
            range_m: Some(800.0),
        }
    );
    let d =
        parse_datagram(br#" {"elevation_rad":0,"azimuth_rad":-3.141592653589793,"time_s":1e3} "#)
            .unwrap();
    assert_eq!(d.range_m, None);
    // −π is π, as Angles has it.
    assert_eq!(d.azimuth_rad, std::f64::consts::PI);
    assert_eq!(d.time_s, 1000.0);
}

#[test]
fn every_rejection_of_a_datagram_names_its_reason() {
    let long = format!(
        r#"{{"time_s": 1, "azimuth_rad": 0, "elevation_rad": 0{}}}"#,
        " ".repeat(MAX_DATAGRAM_BYTES)
    );
    let cases: &[(&[u8], Rejection)] = &[
        (long.as_bytes(), Rejection::Oversize),
        (b"", Rejection::Malformed),
        (b"not json", Rejection::Malformed),
        (b"[1, 2, 3]", Rejection::Malformed),
        (b"{\"time_s\": 1", Rejection::Malformed),
        (b"\xff\xfe{}", Rejection::Malformed),
        (b"\"time_s\"", Rejection::Malformed),
        (
            br#"{"time_s": 1, "azimuth_rad": 0, "elevation_rad": 0, "range": 5}"#,
            Rejection::UnknownField,
        ),
        (
            br#"{"time_s": 1, "azimuth_rad": 0}"#,
            Rejection::MissingField,
        ),
        (
            br#"{"azimuth_rad": 0, "elevation_rad": 0}"#,
            Rejection::MissingField,
        ),
        (
            br#"{"time_s": "1", "azimuth_rad": 0, "elevation_rad": 0}"#,
            Rejection::NotANumber,
        ),
        (
            br#"{"time_s": 1, "azimuth_rad": [0], "elevation_rad": 0}"#,
            Rejection::NotANumber,
        ),
        (
            br#"{"time_s": 1, "azimuth_rad": 0, "elevation_rad": true}"#,
            Rejection::NotANumber,
        ),
        (
            br#"{"time_s": NaN, "azimuth_rad": 0, "elevation_rad": 0}"#,
            Rejection::NotFinite,
        ),
        (
            br#"{"time_s": 1, "azimuth_rad": Infinity, "elevation_rad": 0}"#,
            Rejection::NotFinite,
        ),
        (
            br#"{"time_s": 1, "azimuth_rad": 0, "elevation_rad": -Infinity}"#,
            Rejection::NotFinite,
        ),
        (
            br#"{"time_s": 1, "azimuth_rad": null, "elevation_rad": 0}"#,
            Rejection::NotFinite,
        ),
        (
            br#"{"time_s": 1e400, "azimuth_rad": 0, "elevation_rad": 0}"#,
            Rejection::NotFinite,
        ),
        (
            br#"{"time_s": 1, "azimuth_rad": 3.2, "elevation_rad": 0}"#,
            Rejection::AngleOutOfRange,
        ),
        (
            br#"{"time_s": 1, "azimuth_rad": 0, "elevation_rad": -1.6}"#,
            Rejection::AngleOutOfRange,
        ),
        (
            br#"{"time_s": 1, "azimuth_rad": 0, "elevation_rad": 0, "range_m": -5}"#,
            Rejection::RangeNotPositive,
        ),
        (
            br#"{"time_s": 1, "azimuth_rad": 0, "elevation_rad": 0, "range_m": 0}"#,
            Rejection::RangeNotPositive,
        ),
    ];
    for (bytes, expected) in cases {
        assert_eq!(
            parse_datagram(bytes),
            Err(*expected),
            "{}",
            String::from_utf8_lossy(bytes)
        );
    }
    // Exactly at the limit is fine.
    let padded = format!("{GOOD:<MAX_DATAGRAM_BYTES$}");
    assert_eq!(padded.len(), MAX_DATAGRAM_BYTES);
    assert!(parse_datagram(padded.as_bytes()).is_ok());
}

#[test]
fn times_after_airsims_clock_or_older_than_a_second_are_refused() {
    assert_eq!(check_time(100.0, 100.0), Ok(()));
    assert_eq!(check_time(99.0, 100.0), Ok(()));
    assert_eq!(check_time(100.0005, 100.0), Ok(()));
    assert_eq!(check_time(100.01, 100.0), Err(Rejection::Future));
    assert_eq!(check_time(98.99, 100.0), Err(Rejection::Stale));
}

#[test]
fn addresses_are_udp_port_or_udp_host_port() {
    let parse = |s: &str| s.parse::<DetectionAddress>();
    let at = |host: &str, port| DetectionAddress {
        host: host.to_owned(),
        port,
    };
    assert_eq!(parse("udp:5600").unwrap(), at("127.0.0.1", 5600));
    assert_eq!(parse("udp:0.0.0.0:5600").unwrap(), at("0.0.0.0", 5600));
    assert_eq!(parse("udp:localhost:1").unwrap(), at("localhost", 1));
    assert_eq!(parse("udp:[::1]:5600").unwrap(), at("::1", 5600));
    assert_eq!(
        parse("udp:[::1]:5600").unwrap().to_string(),
        "udp:[::1]:5600"
    );
    assert_eq!(parse("udp:5600").unwrap().to_string(), "udp:127.0.0.1:5600");
    for bad in [
        "5600",
        "tcp:5600",
        "udp:",
        "udp:65536",
        "udp:-1",
        "udp:+5",
        "udp::5600",
        "udp:host:",
        "udp:[::1:5",
        "udp:x",
    ] {
        let e = parse(bad).unwrap_err().to_string();
        assert!(
            e.contains("expected udp:PORT or udp:HOST:PORT"),
            "{bad}: {e}"
        );
    }
}

#[test]
fn rejection_names_round_trip() {
    for &reason in Rejection::ALL {
        assert_eq!(reason.to_string().parse::<Rejection>(), Ok(reason));
    }
    assert_eq!(
        PerRejection::<u8>::default().iter().count(),
        Rejection::ALL.len()
    );
}

/// A receiver on a free local port and a socket to send to it from.
fn pair() -> (DetectionReceiver, UdpSocket) {
    let receiver = DetectionReceiver::bind(&"udp:0".parse().unwrap()).unwrap();
    let sender = UdpSocket::bind("127.0.0.1:0").unwrap();
    sender.connect(receiver.local_addr()).unwrap();
    (receiver, sender)
}

/// Drains until `count` datagrams were read (local UDP is not instant).
fn drain_until(receiver: &mut DetectionReceiver, now_s: f64, count: u64) {
    drain_at_until(receiver, now_s, Point3::origin(), count);
}

fn drain_at_until(receiver: &mut DetectionReceiver, now_s: f64, own: Point3<f64>, count: u64) {
    let deadline = Instant::now() + Duration::from_secs(5);
    while receiver.report().counts.received < count && Instant::now() < deadline {
        receiver.drain(now_s, own);
        std::thread::sleep(Duration::from_millis(1));
    }
}

#[test]
fn a_port_in_use_or_an_unknown_host_cannot_be_listened_on() {
    let (receiver, _) = pair();
    let taken = format!("udp:{}", receiver.local_addr().port());
    let e = DetectionReceiver::bind(&taken.parse().unwrap()).unwrap_err();
    assert!(e.to_string().contains("cannot listen"), "{e}");
    let e = DetectionReceiver::bind(&"udp:no-such-host.invalid:5".parse().unwrap()).unwrap_err();
    assert!(e.to_string().contains("cannot listen"), "{e}");
}

#[test]
fn datagrams_are_counted_and_become_the_cameras_angles() {
    let (mut receiver, sender) = pair();
    let camera = CameraSensor::default();
    let mut sensor = receiver.sensor(&camera);
    // AirSim's clock reads 1000 s at the run's start, the ownship at the
    // origin; 1/75 s later it is 1 m north.
    receiver.start(1000.0, Point3::origin());
    let target = Vector3::new(600.0, 300.0, -50.0);
    let (azimuth_rad, elevation_rad) = azimuth_elevation(&(target - Vector3::new(0.5, 0.0, 0.0)));
    let detection = format!(
        r#"{{"time_s": {}, "azimuth_rad": {azimuth_rad}, "elevation_rad": {elevation_rad}, "range_m": 700}}"#,
        1000.0 + 0.5 / 75.0
    );
    sender.send(detection.as_bytes()).unwrap();
    sender.send(b"{}").unwrap();
    sender
        .send(br#"{"time_s": 5, "azimuth_rad": 0, "elevation_rad": 0}"#)
        .unwrap();
    sender.send(&[b' '; 2000]).unwrap();
    // Within a second, but before the run's start.
    sender
        .send(br#"{"time_s": 999.9, "azimuth_rad": 0, "elevation_rad": 0}"#)
        .unwrap();
    drain_at_until(
        &mut receiver,
        1000.0 + 1.0 / 75.0,
        Point3::new(1.0, 0.0, 0.0),
        5,
    );
    let counts = receiver.report().counts;
    assert_eq!((counts.received, counts.pending), (5, 1));
    assert_eq!(counts.rejected[Rejection::MissingField], 1);
    assert_eq!(counts.rejected[Rejection::Stale], 2);
    assert_eq!(counts.rejected[Rejection::Oversize], 1);

    let own = OwnshipState::new(Point3::new(1.0, 0.0, 0.0), Vector3::new(75.0, 0.0, 0.0));
    let truth = |p: Vector3<f64>| TargetTruth {
        position_ned_m: Point3::from(p),
        velocity_ned_mps: Vector3::zeros(),
        wingspan_m: 10.0,
        adsb_equipped: false,
    };
    let targets = [truth(Vector3::new(-500.0, 0.0, 0.0)), truth(target)];
    let mut scan = Vec::new();
    sensor.observe(1.0 / 75.0, 3, &own, &targets, &mut scan);
    assert_eq!(scan.len(), 1);
    let m = &scan[0];
    assert!((m.time_s - 0.5 / 75.0).abs() < 1e-9, "{}", m.time_s);
    assert_eq!((m.sensor, m.truth_index), (3, Some(1)));
    let MeasurementValue::Angles(angles) = m.value else {
        panic!("{m:?}");
    };
    // The ownship's position half-way between the two states.
    assert!((angles.own_position_ned_m - Point3::new(0.5, 0.0, 0.0)).norm() < 1e-9);
    assert_eq!(angles.sigma_rad, camera.sigma_rad);
    let range = angles.range.unwrap();
    // The size model's per-frame σ at 10 m: 0.5e-3 × 700² / 10.
    assert!((range.sigma_m - 24.5).abs() < 1e-9, "{range:?}");
    assert!((range.scale_sigma - 0.25).abs() < 0.01);
    assert!(m.is_valid());
    let counts = receiver.report().counts;
    assert_eq!((counts.accepted, counts.pending), (1, 0));

    // A camera that does not range drops the range.
    let mut bearing_only = receiver.sensor(&CameraSensor {
        range_from_size: false,
        ..camera
    });
    sender.send(detection.as_bytes()).unwrap();
    drain_until(&mut receiver, 1000.0 + 1.0 / 75.0, 6);
    assert_eq!(receiver.report().counts.received, 6);
    scan.clear();
    bearing_only.observe(1.0 / 75.0, 0, &own, &targets, &mut scan);
    assert!(matches!(scan[0].value, MeasurementValue::Angles(a) if a.range.is_none()));
}

#[test]
fn a_frame_takes_at_most_its_share_and_the_rest_is_excess() {
    let (mut receiver, sender) = pair();
    receiver.start(10.0, Point3::origin());
    let total = MAX_PENDING_DETECTIONS as u64 + 5;
    for _ in 0..total {
        sender
            .send(br#"{"time_s": 10, "azimuth_rad": 0, "elevation_rad": 0}"#)
            .unwrap();
    }
    drain_until(&mut receiver, 10.0, total);
    let counts = receiver.report().counts;
    assert_eq!(counts.received, total);
    assert_eq!(counts.pending, MAX_PENDING_DETECTIONS as u64);
    assert_eq!(counts.rejected[Rejection::Excess], 5);
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(512))]

    /// Nothing in a datagram panics the parser.
    #[test]
    fn random_bytes_never_panic(bytes in proptest::collection::vec(any::<u8>(), 0..1200)) {
        let _ = parse_datagram(&bytes);
    }

    /// Near-miss JSON (the good datagram with bytes changed) never panics
    /// either, and whatever is accepted is a usable measurement.
    #[test]
    fn mutated_datagrams_never_panic(edits in proptest::collection::vec((0..GOOD.len(), any::<u8>()), 1..4)) {
        let mut bytes = GOOD.as_bytes().to_vec();
        for (at, byte) in edits {
            bytes[at] = byte;
        }
        if let Ok(d) = parse_datagram(&bytes) {
            prop_assert!(d.time_s.is_finite() && d.azimuth_rad.abs() <= std::f64::consts::PI);
            prop_assert!(d.elevation_rad.abs() <= std::f64::consts::FRAC_PI_2);
            prop_assert!(d.range_m.is_none_or(|r| r > 0.0 && r.is_finite()));
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(16))]

    /// Every datagram sent is read and counted once: accepted, pending or
    /// rejected for one reason.
    #[test]
    fn every_datagram_is_counted(datagrams in proptest::collection::vec(
        prop_oneof![
            proptest::collection::vec(any::<u8>(), 0..1100),
            Just(GOOD.as_bytes().to_vec()),
        ],
        1..20,
    )) {
        let (mut receiver, sender) = pair();
        receiver.start(10.0, Point3::origin());
        for datagram in &datagrams {
            sender.send(datagram).unwrap();
        }
        drain_until(&mut receiver, 10.5, datagrams.len() as u64);
        let counts = receiver.report().counts;
        prop_assert_eq!(counts.received, datagrams.len() as u64);
        prop_assert_eq!(counts.accepted + counts.pending + counts.rejected_total(), counts.received);
    }
}
