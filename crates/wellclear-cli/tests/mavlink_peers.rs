//! Peer tests: the real `wellclear mavlink` binary (the companion) against a
//! PX4 or ArduPilot Copter autopilot played by pymavlink.
//!
//! `crates/wellclear-mavlink/tests/peers/companion_peer.py` listens on UDP,
//! prints `listening on 127.0.0.1:PORT`, and once the companion
//! (`--connect udpout:127.0.0.1:PORT`) is heard flies a multirotor in its
//! mission (PX4 AUTO.MISSION, ArduPilot AUTO) north at 10 m/s with a
//! head-on ADS-B intruder 2.5 km ahead flying south at 20 m/s, at the clock
//! speed both are given, with each firmware's rules for its avoidance mode
//! (PX4 OFFBOARD only while set-points stream; ArduPilot GUIDED at any
//! time). pymavlink (ArduPilot's MAVLink library, 2.4.50 from PyPI, written
//! by nobody here) decodes every frame the companion sends with its CRC
//! (and CRC_EXTRA) checked, and with a key every signature; the script
//! prints one `peer-summary: {JSON}` line of what it saw, and the
//! assertions are here: our framing, message contents, the requests, the
//! take-over (velocity set-points with type_mask 3527 and DO_SET_MODE in
//! each firmware's order), COLLISION reports, the resume, advise-only, and
//! with signing the companion's drop counts (its `--json` summary).
//!
//! Environment: `WELLCLEAR_PEERS` (see crates/wellclear-mavlink/tests/peers.rs
//! and `.ci/peers`); unset, each test prints a notice and passes.
//!
//! Run them: `.ci/peers && WELLCLEAR_PEERS=$PWD/target/peers cargo test -p
//! wellclear-cli --test mavlink_peers -- --nocapture`.
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::panic,
    clippy::print_stdout
)]

#[path = "../../wellclear-mavlink/tests/peers/harness.rs"]
mod harness;

use std::process::Command;
use std::time::Duration;

use harness::{Process, Scratch, assert_clean_reception, count, counts, field, number};
use serde_json::Value;

const WELLCLEAR: &str = env!("CARGO_BIN_EXE_wellclear");
/// Simulated seconds per wall second, for both sides.
const CLOCK_SPEED: f64 = 5.0;
const LIMIT: Duration = Duration::from_secs(120);

/// MAVLink numbers the assertions name.
const MAV_TYPE_ONBOARD_CONTROLLER: u64 = 18;
const MAV_AUTOPILOT_INVALID: u64 = 8;
const MAV_FRAME_LOCAL_NED: u64 = 1;
const MAV_COLLISION_SRC_ADSB: u64 = 0;
const MAV_COLLISION_ACTION_REPORT: u64 = 1;
const VELOCITY_ONLY: u64 = 3527;
const DO_SET_MODE: u64 = 176;
const ACCEPTED: u64 = 0;
const INTRUDER_ICAO: u64 = 0xABC123;
const SPOOF_ICAOS: [u64; 2] = [0x5900F1, 0x5900F2];
/// The multirotor's limits (VehicleConfig::default_of(Multirotor)).
const MAX_SPEED_MPS: f64 = 12.0;
const MAX_CLIMB_MPS: f64 = 3.0;
const MAX_DESCENT_MPS: f64 = 1.5;

/// The peer's summary and the companion's `--json` summary.
struct Run {
    peer: Value,
    companion: Value,
    autopilot: &'static str,
}

/// Flies the companion for `seconds` (simulated) against the pymavlink
/// autopilot (`px4` or `ardupilot`), with `extra` companion options;
/// `signed`: both with one key, and the peer also sends unsigned and
/// wrongly signed traffic.
fn fly(
    test: &str,
    autopilot: &'static str,
    seconds: f64,
    signed: bool,
    extra: &[&str],
) -> Option<Run> {
    let python = harness::pymavlink(test)?;
    let scratch = Scratch::new("mavlink-peer");
    let key = signed.then(|| scratch.signing_key());
    let mut peer = harness::python_command(&python, "companion_peer.py");
    peer.args(["--autopilot", autopilot]);
    peer.args(["--clock-speed", &CLOCK_SPEED.to_string()]);
    // The peer outlives the companion; it ends when the companion falls silent.
    peer.args(["--duration-s", &(seconds + 30.0).to_string()]);
    if let Some(key) = &key {
        peer.arg("--signing-key").arg(key).arg("--spoof");
    }
    let mut peer = Process::spawn("companion_peer.py", peer);
    let address = peer.listening_on();

    let mut companion = Command::new(WELLCLEAR);
    companion.args(["mavlink", "--connect", &format!("udpout:{address}")]);
    companion.args(["--clock-speed", &CLOCK_SPEED.to_string()]);
    companion.args(["--max-time-s", &seconds.to_string(), "--json"]);
    companion.arg("--log").arg(scratch.join("decisions.jsonl"));
    if let Some(key) = &key {
        companion.arg("--signing-key").arg(key);
    }
    companion.args(extra);
    let companion = Process::spawn("wellclear mavlink", companion).finish(LIMIT);
    let peer = peer.finish(LIMIT);
    let run = Run {
        peer: peer.peer_summary(),
        companion: companion.last_json(),
        autopilot,
    };
    println!("peer summary: {}\ncompanion: {}", run.peer, run.companion);
    let log = std::fs::read_to_string(scratch.join("decisions.jsonl")).unwrap();
    for line in log.lines() {
        serde_json::from_str::<Value>(line)
            .unwrap_or_else(|e| panic!("decision log line {line:?}: {e}"));
    }
    Some(run)
}

/// The checks every run passes: the companion's frames are clean MAVLink 2
/// from system 1 component 191, its heartbeat says onboard controller, it
/// asks for the streams, home and the mission item as agreed, and every
/// COLLISION is the ADS-B intruder's with finite numbers.
fn assert_companion_basics(run: &Run, signed: bool) {
    let peer = &run.peer;
    assert_clean_reception(peer, signed);
    let senders = field(peer, "receiver.senders").as_object().unwrap();
    assert_eq!(senders.keys().collect::<Vec<_>>(), ["1/191"], "{peer:#}");
    assert_eq!(
        counts(peer, "heartbeats.types"),
        [MAV_TYPE_ONBOARD_CONTROLLER]
    );
    assert_eq!(
        counts(peer, "heartbeats.autopilots"),
        [MAV_AUTOPILOT_INVALID]
    );
    let intervals = field(peer, "intervals_requested");
    for (message, interval_us) in [("32", 50_000.0), ("33", 50_000.0), ("30", 100_000.0)] {
        assert_eq!(
            number(intervals, message),
            interval_us,
            "message {message}: {intervals}"
        );
    }
    assert!(
        counts(peer, "messages_requested").contains(&242),
        "HOME_POSITION: {peer:#}"
    );
    // The current item: PX4's waypoint is item 0, ArduPilot's item 1 (its
    // item 0 is home).
    let current = if run.autopilot == "ardupilot" { 1 } else { 0 };
    assert_eq!(counts(peer, "mission_requests"), [current], "{peer:#}");
    assert_eq!(count(peer, "misaddressed_commands"), 0);
    assert!(count(peer, "collision.count") > 0, "no COLLISION: {peer:#}");
    assert_eq!(counts(peer, "collision.ids"), [INTRUDER_ICAO], "{peer:#}");
    assert_eq!(counts(peer, "collision.srcs"), [MAV_COLLISION_SRC_ADSB]);
    assert_eq!(count(peer, "collision.nonfinite"), 0);
    for level in counts(peer, "collision.threat_levels") {
        assert!((1..=2).contains(&level), "threat level {level}: {peer:#}");
    }
    for text in field(peer, "statustext").as_array().unwrap() {
        let text = text["text"].as_str().unwrap();
        assert!(
            text.starts_with("wellclear: ") && text.len() <= 50,
            "{text:?}"
        );
    }
    assert_eq!(
        field(&run.companion, "end"),
        "max-time",
        "{:#}",
        run.companion
    );
    assert!(count(&run.companion, "frames_received") > 0);
}

/// DO_SET_MODE commands the peer received: (param2 main mode, its result).
fn mode_commands(peer: &Value) -> Vec<(u64, u64)> {
    field(peer, "commands")
        .as_array()
        .unwrap()
        .iter()
        .filter(|c| c["command"].as_u64() == Some(DO_SET_MODE))
        .map(|c| {
            (
                c["params"][1].as_f64().unwrap() as u64,
                c["result"].as_u64().unwrap(),
            )
        })
        .collect()
}

/// Velocity-only set-points in the local NED frame, addressed to the
/// autopilot, finite and inside the multirotor's limits.
fn assert_setpoints_clean(peer: &Value) {
    assert!(count(peer, "setpoints.count") >= 20, "{peer:#}");
    assert_eq!(counts(peer, "setpoints.type_masks"), [VELOCITY_ONLY]);
    assert_eq!(counts(peer, "setpoints.frames"), [MAV_FRAME_LOCAL_NED]);
    assert_eq!(
        field(peer, "setpoints.targets"),
        &serde_json::json!(["1/1"])
    );
    assert_eq!(count(peer, "setpoints.nonfinite"), 0);
    assert!(number(peer, "setpoints.max_horizontal_mps") <= MAX_SPEED_MPS * 1.001);
    assert!(number(peer, "setpoints.max_climb_mps") <= MAX_CLIMB_MPS * 1.001);
    assert!(number(peer, "setpoints.max_descent_mps") <= MAX_DESCENT_MPS * 1.001);
}

/// The mission given back once clear (`mission`: its mode number in
/// DO_SET_MODE's param2, `final_mode` the peer's name of it), said so, and
/// the intruder kept out of ASTM F3442's well clear: unmitigated this
/// head-on geometry is a collision; flown by the peer's point-mass vehicle
/// (velocity lag 0.5 s) the set-points keep well clear (so no near
/// mid-air collision either).
fn assert_resumed_well_clear(run: &Run, mission: u64, final_mode: &str) {
    let peer = &run.peer;
    assert!(
        mode_commands(peer).contains(&(mission, ACCEPTED)),
        "no resume: {peer:#}"
    );
    assert_eq!(field(peer, "final_mode"), final_mode, "{peer:#}");
    let texts: Vec<&str> = field(peer, "statustext")
        .as_array()
        .unwrap()
        .iter()
        .map(|t| t["text"].as_str().unwrap())
        .collect();
    assert!(
        texts.contains(&"wellclear: clear of traffic, resuming mission"),
        "{texts:?}"
    );
    assert_eq!(field(peer, "nmac"), false, "{peer:#}");
    assert_eq!(field(peer, "loss_of_well_clear_f3442"), false, "{peer:#}");
    assert_eq!(count(&run.companion, "rejected.unsigned"), 0);
}

/// The peer's first mode change after the start: (time s, mode name).
fn first_mode_change(peer: &Value) -> (f64, &str) {
    let change = &field(peer, "modes")[1];
    (number(change, "time_s"), change["mode"].as_str().unwrap())
}

#[test]
fn the_companion_takes_over_from_a_pymavlink_px4_and_gives_the_mission_back() {
    let Some(run) = fly("the companion peer test", "px4", 120.0, false, &[]) else {
        return;
    };
    assert_companion_basics(&run, false);
    let peer = &run.peer;
    assert_setpoints_clean(peer);
    // OFFBOARD (6) asked after the set-points streamed, so PX4 accepts it
    // at once; then the mission (AUTO, 4).
    assert_eq!(
        mode_commands(peer).first(),
        Some(&(6, ACCEPTED)),
        "{peer:#}"
    );
    let (offboard_s, mode) = first_mode_change(peer);
    assert_eq!(mode, "OFFBOARD", "{peer:#}");
    assert!(
        number(peer, "setpoints.first_time_s") < offboard_s,
        "{peer:#}"
    );
    assert_resumed_well_clear(&run, 4, "AUTO.MISSION");
}

#[test]
fn the_companion_flies_a_pymavlink_ardupilot_copter_in_guided_and_gives_auto_back() {
    let Some(run) = fly("the ArduPilot peer test", "ardupilot", 120.0, false, &[]) else {
        return;
    };
    assert_companion_basics(&run, false);
    let peer = &run.peer;
    assert_setpoints_clean(peer);
    // GUIDED (4) first (ArduPilot ignores set-points outside it), then the
    // set-points; then AUTO (3).
    assert_eq!(
        mode_commands(peer).first(),
        Some(&(4, ACCEPTED)),
        "{peer:#}"
    );
    let (guided_s, mode) = first_mode_change(peer);
    assert_eq!(mode, "GUIDED", "{peer:#}");
    assert!(
        number(peer, "setpoints.first_time_s") >= guided_s,
        "{peer:#}"
    );
    assert_resumed_well_clear(&run, 3, "AUTO");
}

#[test]
fn the_advise_only_companion_reports_to_a_pymavlink_px4_and_never_takes_over() {
    let Some(run) = fly(
        "the advise-only peer test",
        "px4",
        60.0,
        false,
        &["--advise-only"],
    ) else {
        return;
    };
    assert_companion_basics(&run, false);
    let peer = &run.peer;
    assert_eq!(count(peer, "setpoints.count"), 0, "{peer:#}");
    assert!(mode_commands(peer).is_empty(), "{peer:#}");
    assert_eq!(
        counts(peer, "collision.actions"),
        [MAV_COLLISION_ACTION_REPORT]
    );
    assert_eq!(field(peer, "final_mode"), "AUTO.MISSION");
}

/// With one key on both sides, every frame of the companion carries a
/// signature pymavlink verifies; the peer's unsigned and wrongly signed
/// traffic (two more intruders on the collision course, a heartbeat in
/// another mode) is dropped and counted by the companion and never
/// reported.
#[test]
fn the_signing_companion_signs_for_pymavlink_and_drops_its_unsigned_frames() {
    let Some(run) = fly("the signing peer test", "px4", 60.0, true, &[]) else {
        return;
    };
    assert_companion_basics(&run, true);
    let peer = &run.peer;
    assert!(!counts(peer, "receiver.link_ids").is_empty());
    for icao in counts(peer, "collision.ids") {
        assert!(
            !SPOOF_ICAOS.contains(&icao),
            "reported a spoof {icao:#x}: {peer:#}"
        );
    }
    // The companion stops first; the frames sent after it are not counted.
    let unsigned = count(&run.companion, "rejected.unsigned");
    let sent = count(peer, "spoof.unsigned_sent");
    assert!(
        unsigned >= 10 && unsigned <= sent,
        "{unsigned} of {sent}: {:#}",
        run.companion
    );
    let bad = count(&run.companion, "rejected.bad-signature");
    let sent = count(peer, "spoof.wrong_key_sent");
    assert!(
        bad >= 5 && bad <= sent,
        "{bad} of {sent}: {:#}",
        run.companion
    );
}
