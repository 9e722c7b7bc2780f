//! Peer tests: pymavlink, as a ground station, against the autopilot
//! stand-in binary.
//!
//! Each test starts `wellclear-autopilot-standin --listen 127.0.0.1:0
//! --clock-speed 2 --duration-s 12` (6 s of wall-clock time), reads its port
//! from its first line `listening on 127.0.0.1:PORT`, and runs
//! `tests/peers/standin_peer.py` under the pymavlink venv's python for 4 s.
//! pymavlink (ArduPilot's MAVLink library, 2.4.50 from PyPI) is code nobody
//! here wrote: it checks the CRC (with each message's CRC_EXTRA) of every
//! frame the stand-in sends, and with a key every signature, so a pass shows
//! the stand-in speaks MAVLink 2 as PX4 and ArduPilot do, not just as our
//! own decoder reads it. The script prints one `peer-summary: {JSON}` line;
//! the assertions are here. The companion's own peer tests (the real
//! `wellclear mavlink` binary against a pymavlink autopilot) are in
//! crates/wellclear-cli/tests/mavlink_peers.rs.
//!
//! Environment: `WELLCLEAR_PEERS`, the absolute path of the directory
//! holding the venv `pymavlink/`, which `.ci/peers` creates (in
//! `target/peers`; `.ci/run` runs it and exports the variable). Unset, each
//! test prints a notice and passes; set, a missing venv or a failing peer
//! fails the test.
//!
//! Run them: `.ci/peers && WELLCLEAR_PEERS=$PWD/target/peers cargo test -p
//! wellclear-mavlink --test peers -- --nocapture`.
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::panic,
    clippy::print_stdout
)]

#[path = "peers/harness.rs"]
mod harness;

use std::path::Path;
use std::process::Command;
use std::time::Duration;

use harness::{Process, Scratch, assert_clean_reception, count, counts, field, number};
use serde_json::Value;
use wellclear_mavlink::standin::{
    HEAD_ON_ICAO, HOME_ALTITUDE_M, HOME_LATITUDE_DEG, HOME_LONGITUDE_DEG, MISSION_ALTITUDE_M,
};

const STANDIN: &str = env!("CARGO_BIN_EXE_wellclear-autopilot-standin");
const CLOCK_SPEED: f64 = 2.0;
/// The stand-in's run, simulated s (6 s of wall-clock time at speed 2).
const STANDIN_DURATION_S: f64 = 12.0;
/// The peer's run, wall s.
const PEER_DURATION_S: f64 = 4.0;
const LIMIT: Duration = Duration::from_secs(60);

/// PX4's custom_mode of AUTO.LOITER (main 4, sub 3) and AUTO.MISSION.
const PX4_LOITER: u64 = (4 << 16) | (3 << 24);
const PX4_MISSION: u64 = (4 << 16) | (4 << 24);
/// ArduPilot Copter's LOITER and AUTO.
const COPTER_LOITER: u64 = 5;
const COPTER_AUTO: u64 = 3;
/// MAV_RESULT_ACCEPTED; MAV_CMD_DO_SET_MODE, SET_MESSAGE_INTERVAL, REQUEST_MESSAGE.
const ACCEPTED: u64 = 0;
const DO_SET_MODE: u64 = 176;
const SET_MESSAGE_INTERVAL: u64 = 511;
const REQUEST_MESSAGE: u64 = 512;

/// The stand-in's report and the peer's summary.
struct Run {
    report: Value,
    peer: Value,
}

/// Runs the stand-in for `autopilot` and the peer against it; `signed`:
/// both with the same key, and the peer also sends unsigned heartbeats.
/// `None`: WELLCLEAR_PEERS is unset.
fn run(autopilot: &str, signed: bool) -> Option<Run> {
    let python = harness::pymavlink(&format!("the {autopilot} stand-in peer test"))?;
    let scratch = Scratch::new(&format!("standin-{autopilot}"));
    let key = signed.then(|| scratch.signing_key());
    let mut command = Command::new(STANDIN);
    command.args(["--listen", "127.0.0.1:0", "--autopilot", autopilot]);
    command.args(["--clock-speed", &CLOCK_SPEED.to_string()]);
    command.args(["--duration-s", &STANDIN_DURATION_S.to_string()]);
    add_key(&mut command, key.as_deref());
    let mut server = Process::spawn("wellclear-autopilot-standin", command);
    let address = server.listening_on();

    let mut peer = harness::python_command(&python, "standin_peer.py");
    peer.args([
        "--port",
        &address.port().to_string(),
        "--autopilot",
        autopilot,
    ]);
    peer.args(["--clock-speed", &CLOCK_SPEED.to_string()]);
    peer.args(["--duration-s", &PEER_DURATION_S.to_string()]);
    add_key(&mut peer, key.as_deref());
    if signed {
        peer.arg("--spoof");
    }
    let peer = Process::spawn("standin_peer.py", peer).finish(LIMIT);
    let peer = peer.peer_summary();
    let report = server.finish(LIMIT).last_json();
    println!("peer summary: {peer}\nstand-in report: {report}");
    Some(Run { report, peer })
}

fn add_key(command: &mut Command, key: Option<&Path>) {
    if let Some(key) = key {
        command.arg("--signing-key").arg(key);
    }
}

/// The COMMAND_ACKs the peer received for `command`, in order.
fn acks_of(peer: &Value, command: u64) -> Vec<u64> {
    field(peer, "acks")
        .as_array()
        .unwrap()
        .iter()
        .filter(|a| a["command"].as_u64() == Some(command))
        .map(|a| a["result"].as_u64().unwrap())
        .collect()
}

/// What every run shows, whichever the autopilot: the streams decoded by
/// pymavlink, at the rates asked; HOME_POSITION and the mission item as the
/// stand-in's design places them; ADS-B traffic in range.
fn assert_common(run: &Run, autopilot: &str, signed: bool) {
    let peer = &run.peer;
    assert_clean_reception(peer, signed);
    let first_item = if autopilot == "ardupilot" { 1 } else { 0 };
    assert_eq!(count(peer, "mission_current"), first_item, "{peer:#}");
    // One system, the autopilot (component 1), sends everything.
    let senders = field(peer, "receiver.senders").as_object().unwrap();
    assert_eq!(senders.keys().collect::<Vec<_>>(), ["1/1"], "{peer:#}");
    for kind in [
        "HEARTBEAT",
        "GLOBAL_POSITION_INT",
        "ADSB_VEHICLE",
        "COMMAND_ACK",
    ] {
        assert!(
            count(peer, &format!("receiver.frames.{kind}")) > 0,
            "no {kind}: {peer:#}"
        );
    }
    // 1 Hz heartbeats of simulated time: 8 in 4 s at speed 2 (some slack).
    assert!(count(peer, "heartbeats.count") >= 5, "{peer:#}");
    // GLOBAL_POSITION_INT at the 20 Hz asked with SET_MESSAGE_INTERVAL.
    let rate = number(peer, "global_position.rate_hz");
    assert!(
        (15.0..=25.0).contains(&rate),
        "GLOBAL_POSITION_INT at {rate} Hz: {peer:#}"
    );
    assert_eq!(count(peer, "global_position.out_of_range"), 0);
    assert_eq!(acks_of(peer, SET_MESSAGE_INTERVAL), [ACCEPTED]);
    assert_eq!(acks_of(peer, REQUEST_MESSAGE), [ACCEPTED]);
    // PX4 SITL's home, and the mission's current item: the waypoint 2 km
    // north, 50 m above home (PX4 numbers it 0; ArduPilot 1, its item 0
    // being home).
    let home = field(peer, "home");
    assert!(
        (number(home, "lat_deg") - HOME_LATITUDE_DEG).abs() < 1e-6,
        "{home}"
    );
    assert!(
        (number(home, "lon_deg") - HOME_LONGITUDE_DEG).abs() < 1e-6,
        "{home}"
    );
    assert!(
        (number(home, "alt_m") - HOME_ALTITUDE_M).abs() < 0.01,
        "{home}"
    );
    let item = field(peer, "mission_item");
    let north_m = (number(item, "lat_deg") - HOME_LATITUDE_DEG) * 111_200.0;
    assert!(
        (north_m - 2000.0).abs() < 20.0,
        "waypoint {north_m} m north: {item}"
    );
    assert_eq!(count(item, "command"), 16, "MAV_CMD_NAV_WAYPOINT: {item}");
    assert_eq!(
        count(item, "frame"),
        6,
        "MAV_FRAME_GLOBAL_RELATIVE_ALT_INT: {item}"
    );
    assert!(
        (number(item, "z_m") - MISSION_ALTITUDE_M).abs() < 0.01,
        "{item}"
    );
    assert_eq!(count(item, "seq"), count(peer, "mission_current"), "{item}");
    // The head-on intruder's reports, every field in range.
    assert!(count(peer, "adsb.count") >= 3, "{peer:#}");
    assert_eq!(counts(peer, "adsb.icao"), [u64::from(HEAD_ON_ICAO)]);
    assert_eq!(count(peer, "adsb.out_of_range"), 0);
    // The stand-in saw the peer's heartbeats as a companion's.
    assert!(
        count(&run.report, "companion_heartbeats") >= 3,
        "{:#}",
        run.report
    );
}

/// The stand-in's `commands` entries for DO_SET_MODE.
fn standin_mode_commands(report: &Value) -> usize {
    field(report, "commands")
        .as_array()
        .unwrap()
        .iter()
        .filter(|c| c["command"].as_u64() == Some(DO_SET_MODE))
        .count()
}

#[test]
fn pymavlink_ground_station_talks_to_the_px4_standin() {
    let Some(run) = run("px4", false) else {
        return;
    };
    assert_common(&run, "px4", false);
    let peer = &run.peer;
    assert_eq!(
        counts(peer, "heartbeats.autopilots"),
        [12],
        "MAV_AUTOPILOT_PX4"
    );
    assert_eq!(counts(peer, "heartbeats.types"), [2], "MAV_TYPE_QUADROTOR");
    // Mission at start, then AUTO.LOITER as asked; OFFBOARD with no
    // set-points streaming is refused, as PX4 refuses it.
    let modes = counts(peer, "heartbeats.custom_modes");
    assert_eq!(modes.first(), Some(&PX4_MISSION), "{peer:#}");
    assert!(modes.contains(&PX4_LOITER), "{peer:#}");
    let acks = acks_of(peer, DO_SET_MODE);
    assert_eq!(acks.len(), 2, "{peer:#}");
    assert_eq!(acks[0], ACCEPTED, "AUTO.LOITER: {peer:#}");
    assert_ne!(acks[1], ACCEPTED, "OFFBOARD without set-points: {peer:#}");
    assert_eq!(standin_mode_commands(&run.report), 2, "{:#}", run.report);
    assert_eq!(field(&run.report, "final_mode"), "hold", "{:#}", run.report);
}

#[test]
fn pymavlink_ground_station_talks_to_the_ardupilot_standin() {
    let Some(run) = run("ardupilot", false) else {
        return;
    };
    assert_common(&run, "ardupilot", false);
    let peer = &run.peer;
    assert_eq!(
        counts(peer, "heartbeats.autopilots"),
        [3],
        "MAV_AUTOPILOT_ARDUPILOTMEGA"
    );
    let modes = counts(peer, "heartbeats.custom_modes");
    assert_eq!(modes.first(), Some(&COPTER_AUTO), "{peer:#}");
    assert!(modes.contains(&COPTER_LOITER), "{peer:#}");
    assert_eq!(acks_of(peer, DO_SET_MODE), [ACCEPTED], "LOITER: {peer:#}");
    assert_eq!(field(&run.report, "final_mode"), "hold", "{:#}", run.report);
}

/// With a key on both sides: every frame of the stand-in carries a
/// signature pymavlink verifies, the signed requests are obeyed, and the
/// peer's unsigned heartbeats are dropped and counted by the stand-in.
#[test]
fn pymavlink_verifies_the_standins_signatures_and_the_standin_drops_unsigned_frames() {
    let Some(run) = run("px4", true) else {
        return;
    };
    assert_common(&run, "px4", true);
    let peer = &run.peer;
    assert!(!counts(peer, "receiver.link_ids").is_empty());
    assert_eq!(
        acks_of(peer, DO_SET_MODE).first(),
        Some(&ACCEPTED),
        "{peer:#}"
    );
    let sent = count(peer, "spoof.unsigned_sent");
    assert!(sent >= 3, "{peer:#}");
    let unsigned = count(&run.report, "frames_rejected.unsigned");
    assert_eq!(unsigned, sent, "unsigned frames dropped: {:#}", run.report);
    assert_eq!(count(&run.report, "frames_rejected.bad-signature"), 0);
}
