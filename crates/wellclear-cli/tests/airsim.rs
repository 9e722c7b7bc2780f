//! `wellclear airsim` through the real binary against the in-repo AirSim
//! stand-in (`wellclear_airsim::standin`), in lockstep: the paper's H and A
//! end to end, and every way the link can fail.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod common;

use std::process::Output;

use common::{scratch, wellclear};
use nalgebra::Point3;
use wellclear_airsim::client::ServerFlavour;
use wellclear_airsim::standin::{Faults, StandIn, StandInOptions};
use wellclear_airsim::types::Pose;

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
