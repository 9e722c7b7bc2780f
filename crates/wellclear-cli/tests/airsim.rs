//! `wellclear airsim` through the real binary against the in-repo AirSim
//! stand-in (`wellclear_airsim::standin`), in lockstep: the paper's H and A
//! end to end, every way the link can fail, and detections from an
//! external tracker over UDP (`--detections`).
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod common;

use std::net::UdpSocket;
use std::process::Output;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

use common::{scratch, wellclear};
use nalgebra::{Point3, Vector3};
use wellclear_airsim::bridge::DEFAULT_ORIGIN_NED_M;
use wellclear_airsim::client::{AirSimClient, ServerFlavour};
use wellclear_airsim::standin::{Faults, StandIn, StandInOptions};
use wellclear_airsim::types::Pose;
use wellclear_sense::measurement::azimuth_elevation;

fn stdout(output: &Output) -> String {
    String::from_utf8_lossy(&output.stdout).into_owned()
}

fn stderr(output: &Output) -> String {
    String::from_utf8_lossy(&output.stderr).into_owned()
}

/// A stand-in with the ownship `Drone1` at the PlayerStart and the
/// intruder vehicle `Intruder` spawned elsewhere (its poses are then in
/// its own frame, as in AirSim), running fast for the take-off.
fn standin(flavour: ServerFlavour, faults: Faults) -> StandIn {
    StandIn::spawn(
        "127.0.0.1:0",
        StandInOptions {
            flavour,
            clock_speed: 50.0,
            vehicles: vec![
                ("Drone1".to_owned(), Pose::default()),
                (
                    "Intruder".to_owned(),
                    Pose::from_position_ned_m(&Point3::new(30.0, 20.0, 0.0)),
                ),
            ],
            objects: vec![(
                "Balloon".to_owned(),
                Pose::from_position_ned_m(&Point3::new(0.0, 50.0, -5.0)),
            )],
            faults,
        },
    )
    .unwrap()
}

fn fly(server: &StandIn, scenario: &str, extra: &[&str]) -> Output {
    let address = server.local_addr().to_string();
    let mut args = vec![
        "airsim",
        "--address",
        &address,
        "--scenario",
        scenario,
        "--vehicle-name",
        "Drone1",
        "--lockstep",
    ];
    args.extend_from_slice(extra);
    wellclear(&args)
}

fn summary_of(output: &Output) -> serde_json::Value {
    serde_json::from_str(&stdout(output))
        .unwrap_or_else(|e| panic!("{e}: {} / {}", stdout(output), stderr(output)))
}

#[test]
fn h_and_a_are_flown_well_clear_in_the_standin_with_the_outputs_of_run() {
    for (scenario, flavour) in [
        ("H", ServerFlavour::AirSim),
        ("A", ServerFlavour::CosysAirSim),
    ] {
        let server = standin(flavour, Faults::default());
        let dir = scratch(&format!("airsim-{scenario}"));
        let out = dir.join("out");
        let output = fly(
            &server,
            scenario,
            &[
                "--intruder-name",
                "Intruder",
                "--json",
                "--out",
                out.to_str().unwrap(),
            ],
        );
        assert!(output.status.success(), "{scenario}: {}", stderr(&output));
        let summary = summary_of(&output);
        assert_eq!(summary["vehicle"], "multirotor");
        assert_eq!(
            summary["reached_destination"], true,
            "{scenario}: {summary}"
        );
        let separation = summary["min_normalized_separation"].as_f64().unwrap();
        // The simulator's own multirotor keeps 1.12 (H) and 1.09 (A).
        assert!(separation > 1.0, "{scenario}: {separation}");
        assert!(summary.get("incomplete").is_none());
        for file in ["trajectory.csv", "summary.json", "side_view.png"] {
            assert!(out.join(file).is_file(), "{scenario}: no {file}");
        }
        let calls = server.calls();
        for method in [
            "takeoff",
            "simPause",
            "simContinueForTime",
            "simIsPaused",
            "moveByVelocity",
            "getMultirotorState",
            "simSetVehiclePose",
        ] {
            assert!(calls.iter().any(|c| c == method), "{scenario}: no {method}");
        }
        // The Cosys-AirSim client asks for object poses in NED.
        assert!(calls.iter().any(|c| c == "simGetObjectPose"));
    }
}

#[test]
fn a_lockstep_run_is_reproducible() {
    let runs: Vec<_> = (0..2)
        .map(|_| {
            let server = standin(ServerFlavour::AirSim, Faults::default());
            summary_of(&fly(
                &server,
                "H",
                &["--intruder-name", "Intruder", "--json"],
            ))
        })
        .collect();
    assert_eq!(runs[0], runs[1]);
}

#[test]
fn an_intruder_may_be_a_scene_object_and_a_missing_one_is_named() {
    let server = standin(ServerFlavour::AirSim, Faults::default());
    let shown = fly(
        &server,
        "H",
        &[
            "--intruder",
            "object",
            "--intruder-name",
            "Balloon",
            "--json",
        ],
    );
    assert!(shown.status.success(), "{}", stderr(&shown));
    assert!(server.calls().iter().any(|c| c == "simSetObjectPose"));
    let server = standin(ServerFlavour::AirSim, Faults::default());
    let missing = fly(
        &server,
        "H",
        &["--intruder", "object", "--intruder-name", "Nothing"],
    );
    assert_eq!(missing.status.code(), Some(1), "{}", stderr(&missing));
    assert!(
        stderr(&missing).contains("no object named \"Nothing\""),
        "{}",
        stderr(&missing)
    );
}

#[test]
fn a_server_that_vanishes_mid_run_leaves_outputs_marked_incomplete() {
    // The take-off, spawn and run-up need about 20 requests; a step 5.
    let server = standin(
        ServerFlavour::AirSim,
        Faults {
            vanish_after_calls: Some(600),
            ..Faults::default()
        },
    );
    let dir = scratch("airsim-vanish");
    let out = dir.join("out");
    let output = fly(
        &server,
        "H",
        &[
            "--intruder-name",
            "Intruder",
            "--out",
            out.to_str().unwrap(),
        ],
    );
    assert_eq!(output.status.code(), Some(1), "{}", stderr(&output));
    let err = stderr(&output);
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(err.contains("incomplete"), "{err}");
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    let why = summary["incomplete"].as_str().unwrap();
    assert!(why.starts_with("stopped at t = "), "{why}");
    assert!(summary["steps"].as_u64().unwrap() > 50);
    assert!(out.join("trajectory.csv").is_file());
}

#[test]
fn link_failures_end_with_one_line_and_exit_1() {
    let cases: [(Faults, &[&str], &str); 4] = [
        (
            Faults {
                error_on: Some("getMultirotorState".to_owned()),
                ..Faults::default()
            },
            &[],
            "fault injected by the stand-in",
        ),
        (
            Faults {
                delay_on: Some(("simContinueForTime".to_owned(), 8.0)),
                ..Faults::default()
            },
            // The take-off (2 s of simulated time, 40 ms at the stand-in's
            // clock) must fit in the 90 % of the time-out it is given.
            &["--timeout-s", "4"],
            "timed out",
        ),
        (
            Faults {
                garbage_after_calls: Some(3),
                ..Faults::default()
            },
            &[],
            "msgpack",
        ),
        (
            Faults {
                vanish_after_calls: Some(5),
                ..Faults::default()
            },
            &[],
            "closed",
        ),
    ];
    for (faults, extra, expected) in cases {
        let server = standin(ServerFlavour::AirSim, faults.clone());
        let output = fly(&server, "H", extra);
        let err = stderr(&output);
        assert_eq!(output.status.code(), Some(1), "{faults:?}: {err}");
        assert_eq!(err.lines().count(), 1, "{faults:?}: {err}");
        assert!(err.to_lowercase().contains(expected), "{faults:?}: {err}");
    }
}

#[test]
fn an_unreachable_server_is_exit_1_and_bad_options_exit_2() {
    // A port nobody listens on any more: a stand-in's, after it shut down.
    let gone = standin(ServerFlavour::AirSim, Faults::default());
    let address = gone.local_addr().to_string();
    gone.shutdown();
    let output = wellclear(&["airsim", "--address", &address, "--scenario", "H"]);
    assert_eq!(output.status.code(), Some(1), "{}", stderr(&output));
    assert!(stderr(&output).contains(&address), "{}", stderr(&output));

    let bad: [(&[&str], &str); 7] = [
        (&["--address", "nowhere"], "--address"),
        (&["--origin-ned", "0,0"], "--origin-ned"),
        (&["--timeout-s", "0"], "--timeout-s"),
        (&["--origin-ned", "0,nan,0"], "--origin-ned"),
        (&["--vehicle", "fixed-wing"], "vehicle.model"),
        (&["--set", "wind.velocity_mps=[1.0,0.0,0.0]"], "wind"),
        (&["--intruder-name", "a,b"], "2 names for 1 obstacles"),
    ];
    for (extra, expected) in bad {
        let mut args = vec!["airsim", "--scenario", "H"];
        args.extend_from_slice(extra);
        if !extra.contains(&"--address") {
            // Nothing listens there: bad input must be refused before connecting.
            args.extend_from_slice(&["--address", "127.0.0.1:9"]);
        }
        let output = wellclear(&args);
        let err = stderr(&output);
        assert_eq!(output.status.code(), Some(2), "{extra:?}: {err}");
        assert!(err.contains(expected), "{extra:?}: {err}");
        assert_eq!(err.lines().count(), 1, "{extra:?}: {err}");
    }
}

/// A free local UDP port (bound and released: nothing else on this machine
/// takes it in the moment before the binary binds it).
fn free_udp_port() -> u16 {
    std::net::UdpSocket::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port()
}

/// Sends datagrams to `port` from a thread until the returned flag is set:
/// `datagrams(client)` gives what to send next (reading the stand-in through
/// its own connection), `None` for nothing yet.
fn sender(
    server: &StandIn,
    port: u16,
    mut datagrams: impl FnMut(&mut AirSimClient) -> Vec<Vec<u8>> + Send + 'static,
) -> (Arc<AtomicBool>, std::thread::JoinHandle<u64>) {
    let stop = Arc::new(AtomicBool::new(false));
    let address = server.local_addr().to_string();
    let thread = {
        let stop = Arc::clone(&stop);
        std::thread::spawn(move || {
            let mut client = AirSimClient::connect(&address, Duration::from_secs(10)).unwrap();
            let socket = UdpSocket::bind("127.0.0.1:0").unwrap();
            let mut sent = 0;
            while !stop.load(Ordering::SeqCst) {
                for datagram in datagrams(&mut client) {
                    // Before the binary listens the port refuses: not counted.
                    if socket.send_to(&datagram, ("127.0.0.1", port)).is_ok() {
                        sent += 1;
                    }
                }
                std::thread::sleep(Duration::from_micros(50));
            }
            sent
        })
    };
    (stop, thread)
}

/// The detection a camera pipeline would send at AirSim's time `timestamp`
/// (ns): the line of sight from the stand-in's ownship to the intruder at
/// `intruder_ned_m` (world NED), and the range. `Drone1` spawned at the
/// PlayerStart, so its own frame is the world's.
fn detection_from_truth(
    client: &mut AirSimClient,
    intruder_ned_m: &Vector3<f64>,
    last_frame: &mut u64,
) -> Vec<Vec<u8>> {
    let state = client.get_multirotor_state("Drone1").unwrap();
    // 15 frames per second of AirSim's clock.
    let frame = state.timestamp / (1_000_000_000 / 15);
    if frame == *last_frame {
        return Vec::new();
    }
    *last_frame = frame;
    let relative = intruder_ned_m - state.kinematics_estimated.position.to_ned();
    let (azimuth_rad, elevation_rad) = azimuth_elevation(&relative);
    let time_s = state.timestamp as f64 * 1e-9;
    let range_m = relative.norm();
    vec![
        format!(
            r#"{{"time_s": {time_s}, "azimuth_rad": {azimuth_rad}, "elevation_rad": {elevation_rad}, "range_m": {range_m}}}"#
        )
        .into_bytes(),
    ]
}

#[test]
fn detections_from_an_external_tracker_are_counted_tracked_and_avoided() {
    let server = standin(ServerFlavour::AirSim, Faults::default());
    let port = free_udp_port();
    // H's intruder hovers: its truth in AirSim's world is its start, placed
    // at the default origin (the stand-in's intruder vehicle itself sinks
    // between the bridge's placements, before the run's first step).
    let (scenario, _) = wellclear_io::builtin::builtin("H").unwrap().unwrap();
    let start_ned_m = scenario.obstacles[0].state_at(0.0).0;
    let intruder_ned_m = start_ned_m.coords + Vector3::from(DEFAULT_ORIGIN_NED_M);
    let mut last_frame = u64::MAX;
    let (stop, thread) = sender(&server, port, move |client| {
        detection_from_truth(client, &intruder_ned_m, &mut last_frame)
    });
    let dir = scratch("airsim-detections");
    let out = dir.join("out");
    let detections = format!("udp:127.0.0.1:{port}");
    let output = fly(
        &server,
        "H",
        &[
            "--sensor",
            "camera",
            "--intruder-name",
            "Intruder",
            "--detections",
            &detections,
            "--json",
            "--out",
            out.to_str().unwrap(),
        ],
    );
    stop.store(true, Ordering::SeqCst);
    let sent = thread.join().unwrap();
    assert!(output.status.success(), "{}", stderr(&output));
    let summary = summary_of(&output);
    let counts = &summary["detections"];
    assert_eq!(counts["address"], detections.as_str());
    let number = |key: &str| counts[key].as_u64().unwrap();
    let rejected: u64 = counts["rejected"]
        .as_object()
        .unwrap()
        .values()
        .map(|n| n.as_u64().unwrap())
        .sum();
    assert_eq!(
        number("received"),
        number("accepted") + number("pending") + rejected,
        "{counts}"
    );
    assert!(number("received") <= sent, "{counts} of {sent}");
    // H lasts ~53 s: 15 detections a second reach the tracker, ~800 when
    // the sender sees every frame (a frame is five lockstep steps, ~1.5 ms
    // of wall time: a busy machine may miss some).
    assert!(number("accepted") > 300, "{counts}");
    for reason in ["malformed", "not-finite", "future", "oversize"] {
        assert_eq!(counts["rejected"][reason], 0, "{counts}");
    }
    let obstacle = &summary["obstacles"][0];
    assert!(
        obstacle["first_track_time_s"].as_f64().unwrap() < 1.0,
        "{obstacle}"
    );
    // The detections are exact (the intruder hovers): the track is exact
    // only if the bridge reads their frame, clock and ownship as sent.
    let error_m = obstacle["track_rms_position_error_m"].as_f64().unwrap();
    assert!(error_m < 0.01, "{obstacle}");
    assert_eq!(summary["maneuvered"], true);
    assert_eq!(summary["reached_destination"], true);
    let separation = summary["min_normalized_separation"].as_f64().unwrap();
    assert!(separation > 0.9, "{separation}");
    // summary.json holds them too.
    let written: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(written["detections"], *counts);
}

#[test]
fn garbage_on_the_detection_port_is_counted_and_the_run_goes_on() {
    let server = standin(ServerFlavour::AirSim, Faults::default());
    let port = free_udp_port();
    let garbage: Vec<Vec<u8>> = [
        &b"\x00\xff garbage"[..],
        br#"{"time_s": 1, "azimuth_rad": 0}"#,
        br#"{"time_s": 1, "azimuth_rad": 0, "elevation_rad": 0, "extra": 1}"#,
        br#"{"time_s": "now", "azimuth_rad": 0, "elevation_rad": 0}"#,
        br#"{"time_s": NaN, "azimuth_rad": 0, "elevation_rad": 0}"#,
        br#"{"time_s": 1, "azimuth_rad": 7, "elevation_rad": 0}"#,
        br#"{"time_s": 1, "azimuth_rad": 0, "elevation_rad": 0, "range_m": -3}"#,
        br#"{"time_s": 1e12, "azimuth_rad": 0, "elevation_rad": 0}"#,
        br#"{"time_s": -50, "azimuth_rad": 0, "elevation_rad": 0}"#,
        &[b'{'; 1500][..],
    ]
    .iter()
    .map(|d| d.to_vec())
    .collect();
    let mut round = 0u32;
    let (stop, thread) = sender(&server, port, move |_| {
        round += 1;
        // A round every 200 loops (~10-20 ms).
        if round % 200 == 1 {
            garbage.clone()
        } else {
            Vec::new()
        }
    });
    let output = fly(
        &server,
        "H",
        &[
            "--sensor",
            "camera",
            "--detections",
            &format!("udp:{port}"),
            "--json",
        ],
    );
    stop.store(true, Ordering::SeqCst);
    thread.join().unwrap();
    assert!(output.status.success(), "{}", stderr(&output));
    let counts = &summary_of(&output)["detections"];
    assert_eq!(counts["accepted"], 0, "{counts}");
    for reason in [
        "malformed",
        "missing-field",
        "unknown-field",
        "not-a-number",
        "not-finite",
        "angle-out-of-range",
        "range-not-positive",
        "future",
        "stale",
        "oversize",
    ] {
        assert!(
            counts["rejected"][reason].as_u64().unwrap() > 0,
            "{reason}: {counts}"
        );
    }
    assert_eq!(counts["rejected"]["excess"], 0);
}

#[test]
fn bad_detection_options_are_exit_2_before_connecting() {
    let taken = UdpSocket::bind("127.0.0.1:0").unwrap();
    let in_use = format!("udp:{}", taken.local_addr().unwrap().port());
    let cases: [(&[&str], &str); 4] = [
        (
            &["--sensor", "camera", "--detections", "5600"],
            "expected udp:PORT",
        ),
        (
            &["--sensor", "camera", "--detections", "udp:99999"],
            "expected udp:PORT",
        ),
        (&["--detections", "udp:5600"], "replaces a camera sensor"),
        (
            &["--sensor", "camera", "--detections", &in_use],
            "cannot listen",
        ),
    ];
    for (extra, expected) in cases {
        let mut args = vec!["airsim", "--scenario", "H", "--address", "127.0.0.1:9"];
        args.extend_from_slice(extra);
        let output = wellclear(&args);
        let err = stderr(&output);
        assert_eq!(output.status.code(), Some(2), "{extra:?}: {err}");
        assert!(err.contains(expected), "{extra:?}: {err}");
        assert_eq!(err.lines().count(), 1, "{extra:?}: {err}");
    }
}
