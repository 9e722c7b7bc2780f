//! `wellclear mavlink` through the real binary against the in-repo autopilot
//! stand-in (`wellclear_mavlink::standin`): the head-on encounter avoided by
//! PX4 and ArduPilot multirotors and a fixed-wing, the mission resumed, one
//! test per failsafe, bad input on the link counted, spoofed traffic flagged,
//! signing, 100 intruders, and bad arguments.
//!
//! Both sides run on a scaled clock (`--clock-speed`), and one flight at a
//! time (a lock), so that a busy machine cannot starve one of them.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod common;

use std::process::{Command, Output};
use std::sync::Mutex;

use common::{binary, scratch, wellclear};
use serde_json::Value;
use wellclear_core::vehicle::VehicleModel;
use wellclear_mavlink::link::LinkAddress;
use wellclear_mavlink::modes::{AutopilotKind, FlightMode};
use wellclear_mavlink::standin::{Faults, StandIn, StandInOptions, StandInReport, TrafficPlan};

/// Simulated seconds per wall-clock second on both sides.
const CLOCK_SPEED: f64 = 8.0;

/// One flight at a time.
static FLIGHT: Mutex<()> = Mutex::new(());

/// A flight: the stand-in's report, and the companion's JSON
/// summary.
struct Flown {
    report: StandInReport,
    summary: Value,
}

impl Flown {
    fn companion(&self, key: &str) -> &Value {
        &self.summary["companion"][key]
    }

    fn count(&self, key: &str) -> u64 {
        self.companion(key)
            .as_u64()
            .unwrap_or_else(|| panic!("{key} in {}", self.summary))
    }

    fn modes(&self) -> Vec<(FlightMode, String)> {
        self.report
            .modes
            .iter()
            .map(|change| (change.mode, change.cause.to_string()))
            .collect()
    }

    fn commanded(&self, mode: FlightMode) -> bool {
        self.modes()
            .iter()
            .any(|(m, cause)| *m == mode && cause == "command")
    }
}

fn options(autopilot: AutopilotKind, vehicle: VehicleModel, duration_s: f64) -> StandInOptions {
    StandInOptions {
        autopilot,
        vehicle,
        traffic: TrafficPlan::HeadOn,
        clock_speed: CLOCK_SPEED,
        duration_s,
        signing: None,
        faults: Faults::default(),
    }
}

/// Flies the stand-in with `options` against `wellclear mavlink` with
/// `extra` arguments, for the stand-in's whole duration.
fn fly(options: StandInOptions, extra: &[&str]) -> Flown {
    let _one = FLIGHT.lock().unwrap_or_else(|e| e.into_inner());
    let duration_s = options.duration_s;
    let standin = StandIn::spawn(&"udpin:127.0.0.1:0".parse().unwrap(), options).unwrap();
    let connect = format!("udpout:{}", standin.local_addr());
    let max_time = format!("{}", duration_s - 1.0);
    let clock = format!("{CLOCK_SPEED}");
    let mut args = vec![
        "mavlink",
        "--connect",
        &connect,
        "--clock-speed",
        &clock,
        "--max-time-s",
        &max_time,
        "--json",
    ];
    args.extend_from_slice(extra);
    let output = wellclear(&args);
    let report = standin.wait().unwrap();
    let summary = serde_json::from_slice(&output.stdout).unwrap_or_else(|e| {
        panic!(
            "{e}: stdout {:?}, stderr {:?}",
            String::from_utf8_lossy(&output.stdout),
            String::from_utf8_lossy(&output.stderr)
        )
    });
    assert!(
        output.status.success(),
        "{:?}: {}",
        output.status,
        String::from_utf8_lossy(&output.stderr)
    );
    Flown { report, summary }
}

fn stderr(output: &Output) -> String {
    String::from_utf8_lossy(&output.stderr).into_owned()
}

/// The nominal head-on encounter: avoided with the F3442 volume kept, the
/// autopilot handed back to its mission, which it then completes.
fn assert_avoided_and_resumed(flown: &Flown, avoidance: FlightMode) {
    let report = &flown.report;
    assert!(!report.nmac, "{:?}", flown.summary);
    assert!(
        !report.loss_of_well_clear_f3442,
        "min horizontal {} m",
        report.min_horizontal_separation_m
    );
    assert!(flown.commanded(avoidance), "{:?}", flown.modes());
    assert!(flown.commanded(FlightMode::Mission), "{:?}", flown.modes());
    assert!(flown.count("takeovers") >= 1);
    assert!(flown.count("resumes") >= 1);
    assert_eq!(
        report.final_mode,
        FlightMode::Mission,
        "{:?}",
        flown.modes()
    );
    assert!(report.max_acceleration_mps2.is_finite());
}

#[test]
fn px4_multirotor_avoids_a_head_on_intruder_and_resumes_its_mission() {
    let scratch = scratch("mavlink-log");
    let log = scratch.join("decisions.jsonl");
    let flown = fly(
        options(AutopilotKind::Px4, VehicleModel::Multirotor, 220.0),
        &["--log", log.to_str().unwrap()],
    );
    assert_avoided_and_resumed(&flown, FlightMode::Avoidance);
    assert!(flown.report.setpoints_received > 100);
    assert_eq!(flown.report.repositions_received, 0);
    // Every line of the decision log is a JSON object with a time; the
    // takeover and the resume are among them.
    let text = std::fs::read_to_string(&log).unwrap();
    let lines: Vec<Value> = text
        .lines()
        .map(|line| serde_json::from_str(line).unwrap())
        .collect();
    assert!(lines.iter().all(|line| line["time_s"].is_f64()));
    for event in ["takeover", "resume"] {
        assert!(
            lines.iter().any(|line| line["event"] == event),
            "no {event} in the log"
        );
    }
}

#[test]
fn ardupilot_copter_avoids_in_guided_and_resumes_auto() {
    let flown = fly(
        options(AutopilotKind::ArduPilot, VehicleModel::Multirotor, 220.0),
        &[],
    );
    assert_avoided_and_resumed(&flown, FlightMode::Avoidance);
}

/// Regression: handed back as soon as the planner saw no threat, the
/// crossing encounter was handed back into its conflict and taken over
/// again 1.8 s later. Now the mission's own path must be clear first: one
/// take-over, one resume. (The 10 m/s multirotor climbs out of a 20 m/s
/// crossing intruder's way with the NMAC volume kept but, as the Monte
/// Carlo evidence for this vehicle predicts for some geometries, not the
/// whole F3442 volume: 82 m above it at 38 m horizontally.)
#[test]
fn px4_multirotor_avoids_a_crossing_intruder_and_resumes_once() {
    let mut options = options(AutopilotKind::Px4, VehicleModel::Multirotor, 220.0);
    options.traffic = TrafficPlan::Crossing;
    let flown = fly(options, &[]);
    assert!(!flown.report.nmac, "{}", flown.summary);
    assert_eq!(flown.count("takeovers"), 1, "{:?}", flown.modes());
    assert_eq!(flown.count("resumes"), 1, "{:?}", flown.modes());
    assert_eq!(flown.report.final_mode, FlightMode::Mission);
}

/// PX4 goes to Hold on the reposition, ArduPlane to GUIDED; both are
/// handed back to their mission once (regression: the fixed-wing was
/// handed back, then taken over again a second later).
#[test]
fn fixed_wing_is_repositioned_to_the_aiming_point() {
    for autopilot in [AutopilotKind::Px4, AutopilotKind::ArduPilot] {
        let flown = fly(options(autopilot, VehicleModel::FixedWing, 160.0), &[]);
        let report = &flown.report;
        assert!(report.repositions_received >= 1, "{}", flown.summary);
        assert_eq!(report.setpoints_received, 0);
        assert!(!report.nmac);
        assert!(
            !report.loss_of_well_clear_f3442,
            "{autopilot}: min horizontal {} m",
            report.min_horizontal_separation_m
        );
        assert_eq!(flown.count("takeovers"), 1, "{:?}", flown.modes());
        assert!(flown.commanded(FlightMode::Mission), "{:?}", flown.modes());
        assert_eq!(
            report.final_mode,
            FlightMode::Mission,
            "{:?}",
            flown.modes()
        );
    }
}

#[test]
fn advise_only_reports_the_threat_and_never_takes_over() {
    let flown = fly(
        options(AutopilotKind::Px4, VehicleModel::Multirotor, 160.0),
        &["--advise-only"],
    );
    assert_eq!(flown.report.setpoints_received, 0);
    assert_eq!(flown.report.repositions_received, 0);
    assert!(flown.report.commands.iter().all(|c| c.command != 176));
    assert!(flown.count("collisions_sent") >= 1);
    assert_eq!(flown.count("takeovers"), 0);
    // Unmitigated, the nominal head-on encounter is an NMAC.
    assert!(
        flown.report.nmac,
        "{}",
        flown.report.min_horizontal_separation_m
    );
}

/// Failsafe: the ownship's state stops during the avoidance. The companion
/// stops its set-points; PX4's offboard-loss failsafe takes the vehicle
/// to Hold.
#[test]
fn stale_ownship_state_stops_the_setpoints() {
    let mut options = options(AutopilotKind::Px4, VehicleModel::Multirotor, 160.0);
    options.faults.stop_state_at_s = Some(95.0);
    let flown = fly(options, &[]);
    assert!(flown.count("takeovers") >= 1);
    assert!(
        flown.companion("failsafes")["state-stale"]
            .as_u64()
            .unwrap()
            >= 1
    );
    let failsafe = flown
        .modes()
        .iter()
        .any(|(mode, cause)| *mode == FlightMode::Hold && cause == "failsafe");
    assert!(failsafe, "{:?}", flown.modes());
}

/// Failsafe: the autopilot vanishes mid-avoidance. Nothing but the
/// companion's heartbeat may reach it after.
#[test]
fn after_the_link_is_lost_no_setpoint_is_ever_sent() {
    let mut options = options(AutopilotKind::Px4, VehicleModel::Multirotor, 150.0);
    options.faults.vanish_at_s = Some(95.0);
    let flown = fly(options, &[]);
    assert!(flown.count("takeovers") >= 1);
    assert_eq!(flown.report.setpoints_after_vanish, 0);
    assert!(flown.companion("failsafes")["link-lost"].as_u64().unwrap() >= 1);
}

/// Failsafe: the pilot switches to Hold mid-avoidance. The companion
/// yields, and does not take the vehicle back until it is in its mission.
#[test]
fn a_pilots_mode_change_is_not_fought() {
    let mut options = options(AutopilotKind::Px4, VehicleModel::Multirotor, 160.0);
    options.faults.pilot_mode_at_s = Some((95.0, FlightMode::Hold));
    let flown = fly(options, &[]);
    assert!(flown.count("yields") >= 1, "{}", flown.summary);
    let modes = flown.modes();
    let pilot = modes
        .iter()
        .position(|(mode, cause)| *mode == FlightMode::Hold && cause == "pilot")
        .unwrap_or_else(|| panic!("{modes:?}"));
    assert!(
        modes[pilot + 1..]
            .iter()
            .all(|(_, cause)| cause != "command"),
        "{modes:?}"
    );
}

#[test]
fn refused_mode_changes_are_counted_not_fought() {
    let mut options = options(AutopilotKind::Px4, VehicleModel::Multirotor, 140.0);
    options.faults.deny_mode_changes = true;
    let flown = fly(options, &[]);
    assert!(
        flown.companion("failsafes")["command-rejected"]
            .as_u64()
            .unwrap()
            >= 1
    );
    // Retries are bounded.
    let set_modes = flown
        .report
        .commands
        .iter()
        .filter(|c| c.command == 176)
        .count();
    assert!((1..=8).contains(&set_modes), "{set_modes}");
}

#[test]
fn bad_bytes_and_bad_fields_on_the_link_are_counted_never_a_crash() {
    let mut options = options(AutopilotKind::Px4, VehicleModel::Multirotor, 220.0);
    options.faults = Faults {
        garbage: true,
        bad_crc: true,
        unknown_messages: true,
        nan_fields: true,
        out_of_range: true,
        ..Faults::default()
    };
    let flown = fly(options, &[]);
    for reason in ["garbage-bytes", "bad-crc", "unknown-message"] {
        assert!(
            flown.summary["rejected"][reason].as_u64().unwrap() > 0,
            "{reason}: {}",
            flown.summary
        );
    }
    let adsb = flown.companion("adsb_rejected");
    for reason in ["latitude-out-of-range", "longitude-out-of-range"] {
        assert!(adsb[reason].as_u64().unwrap() > 0, "{reason}: {adsb}");
    }
    // The encounter is still avoided.
    assert!(!flown.report.nmac);
    assert!(flown.commanded(FlightMode::Mission), "{:?}", flown.modes());
}

#[test]
fn spoofed_traffic_is_flagged() {
    let mut options = options(AutopilotKind::Px4, VehicleModel::Multirotor, 160.0);
    options.faults.duplicate_icao = true;
    options.faults.on_ownship = true;
    options.faults.spoof_jump_at_s = Some(40.0);
    let flown = fly(options, &[]);
    let adsb = flown.companion("adsb_rejected");
    for reason in ["duplicate-address", "on-ownship", "position-jump"] {
        assert!(adsb[reason].as_u64().unwrap() > 0, "{reason}: {adsb}");
    }
    assert!(!flown.report.nmac);
}

#[test]
fn a_hundred_intruders_are_tracked_and_the_threat_avoided() {
    let mut options = options(AutopilotKind::Px4, VehicleModel::Multirotor, 160.0);
    options.traffic = TrafficPlan::Many(100);
    let flown = fly(options, &[]);
    assert!(flown.count("tracks_confirmed") >= 100, "{}", flown.summary);
    assert!(flown.count("takeovers") >= 1);
    assert!(!flown.report.nmac);
}

fn key_file(dir: &std::path::Path, name: &str, byte: u8) -> std::path::PathBuf {
    let path = dir.join(name);
    std::fs::write(&path, format!("{byte:02x}").repeat(32) + "\n").unwrap();
    path
}

#[test]
fn signed_links_fly_and_unsigned_input_is_dropped() {
    let scratch = scratch("mavlink-key");
    let key = key_file(&scratch, "key.hex", 0x5a);
    let mut signed = options(AutopilotKind::Px4, VehicleModel::Multirotor, 160.0);
    signed.signing = Some(wellclear_mavlink::signing::SigningKey::load(&key).unwrap());
    let flown = fly(signed, &["--signing-key", key.to_str().unwrap()]);
    assert!(flown.count("takeovers") >= 1);
    assert_eq!(
        flown
            .report
            .frames_rejected
            .iter()
            .map(|(_, n)| *n)
            .sum::<u64>(),
        0
    );

    // An unsigned autopilot (or an attacker without the key): all it sends
    // is dropped, and nothing is commanded.
    let unsigned = options(AutopilotKind::Px4, VehicleModel::Multirotor, 40.0);
    let flown = fly(unsigned, &["--signing-key", key.to_str().unwrap()]);
    assert!(flown.summary["rejected"]["unsigned"].as_u64().unwrap() > 0);
    assert_eq!(flown.report.setpoints_received, 0);
    assert!(
        flown.report.commands.is_empty(),
        "{:?}",
        flown.report.commands
    );
}

#[test]
fn the_companion_listens_where_it_is_told() {
    // PX4 SITL's direction: the autopilot sends to the companion's port.
    let _one = FLIGHT.lock().unwrap_or_else(|e| e.into_inner());
    let port = std::net::UdpSocket::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port();
    let listen = format!("udpin:127.0.0.1:{port}");
    let clock = format!("{CLOCK_SPEED}");
    let companion = Command::new(binary())
        .args(["mavlink", "--connect", &listen, "--clock-speed", &clock])
        .args(["--max-time-s", "30", "--json"])
        .stdout(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let address: LinkAddress = format!("udpout:127.0.0.1:{port}").parse().unwrap();
    let mut options = options(AutopilotKind::Px4, VehicleModel::Multirotor, 32.0);
    options.traffic = TrafficPlan::None;
    let standin = StandIn::spawn(&address, options).unwrap();
    let report = standin.wait().unwrap();
    let output = companion.wait_with_output().unwrap();
    assert!(output.status.success());
    assert!(
        report.companion_heartbeats >= 10,
        "{}",
        report.companion_heartbeats
    );
}

#[test]
fn bad_arguments_exit_2_with_one_line() {
    for (args, needle) in [
        (vec!["--connect", "udp:1.2.3.4"], "--connect"),
        (vec!["--connect", "udpin:0.0.0.0"], "--connect"),
        (vec!["--connect", "udpout:example.com:14550"], "--connect"),
        (
            vec![
                "--connect",
                "udpin:127.0.0.1:0",
                "--destination-ned",
                "200000,0,0",
            ],
            "--destination-ned",
        ),
        (
            vec![
                "--connect",
                "udpin:127.0.0.1:0",
                "--destination-geo",
                "91,0,10",
            ],
            "--destination-geo",
        ),
        (
            vec![
                "--connect",
                "udpin:127.0.0.1:0",
                "--destination-ned",
                "nan,0,0",
            ],
            "--destination-ned",
        ),
        (
            vec!["--connect", "udpin:127.0.0.1:0", "--clock-speed", "0"],
            "--clock-speed",
        ),
        (
            vec![
                "--connect",
                "udpin:127.0.0.1:0",
                "--autopilot",
                "betaflight",
            ],
            "--autopilot",
        ),
        (
            vec![
                "--connect",
                "udpin:127.0.0.1:0",
                "--signing-key",
                "/nonexistent/key",
            ],
            "--signing-key",
        ),
    ] {
        let mut all = vec!["mavlink"];
        all.extend(args.iter());
        let output = wellclear(&all);
        let text = stderr(&output);
        assert_eq!(output.status.code(), Some(2), "{args:?}: {text}");
        assert_eq!(text.trim_end().lines().count(), 1, "{args:?}: {text}");
        assert!(text.contains(needle), "{args:?}: {text}");
    }
}

#[test]
fn an_unreachable_link_exits_1_with_one_line() {
    let closed = std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap();
    let tcp = format!("tcpout:{closed}");
    for connect in [tcp.as_str(), "serial:/dev/wellclear-no-such-port:57600"] {
        let output = wellclear(&["mavlink", "--connect", connect, "--connect-timeout-s", "1"]);
        let text = stderr(&output);
        assert_eq!(output.status.code(), Some(1), "{connect}: {text}");
        assert_eq!(text.trim_end().lines().count(), 1, "{connect}: {text}");
        assert!(text.contains(connect), "{connect}: {text}");
    }
}

/// The companion on a serial port: a pseudo-terminal pair, whose other end
/// plays a PX4 that only sends its heartbeat.
#[cfg(unix)]
#[test]
fn the_companion_talks_over_a_serial_port() {
    use mavlink::dialects::common::{HEARTBEAT_DATA, MavAutopilot, MavModeFlag, MavState, MavType};
    use serialport::SerialPort as _;
    use std::io::{Read as _, Write as _};
    use wellclear_mavlink::MavMessage;
    use wellclear_mavlink::wire::{Identity, Wire};

    let (mut autopilot, port) = serialport::TTYPort::pair().unwrap();
    let path = port.name().unwrap();
    drop(port);
    let connect = format!("serial:{path}:57600");
    let companion = Command::new(binary())
        .args([
            "mavlink",
            "--connect",
            &connect,
            "--max-time-s",
            "3",
            "--json",
        ])
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let mut wire = Wire::new(
        Identity {
            system_id: 1,
            component_id: 1,
        },
        None,
    );
    let heartbeat = MavMessage::HEARTBEAT(HEARTBEAT_DATA {
        custom_mode: wellclear_mavlink::modes::custom_mode(
            AutopilotKind::Px4,
            VehicleModel::Multirotor,
            FlightMode::Mission,
        ),
        mavtype: MavType::MAV_TYPE_QUADROTOR,
        autopilot: MavAutopilot::MAV_AUTOPILOT_PX4,
        base_mode: MavModeFlag::MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
            | MavModeFlag::MAV_MODE_FLAG_SAFETY_ARMED,
        system_status: MavState::MAV_STATE_ACTIVE,
        mavlink_version: 3,
    });
    autopilot
        .set_timeout(std::time::Duration::from_millis(50))
        .unwrap();
    let (mut frame, mut bytes, mut received) = (Vec::new(), [0u8; 512], Vec::new());
    let mut companion_heartbeats = 0;
    let started = std::time::Instant::now();
    while started.elapsed() < std::time::Duration::from_secs(4) {
        frame.clear();
        wire.encode(&heartbeat, &mut frame);
        // The companion may not have opened the port yet: then it is lost.
        let _ = autopilot.write_all(&frame);
        if let Ok(count) = autopilot.read(&mut bytes) {
            received.clear();
            wire.decode_stream(&bytes[..count], &mut received);
            companion_heartbeats += received
                .iter()
                .filter(|r| {
                    r.header.component_id == 191 && matches!(r.message, MavMessage::HEARTBEAT(_))
                })
                .count();
        }
    }
    let output = companion.wait_with_output().unwrap();
    assert!(output.status.success(), "{}", stderr(&output));
    let summary: Value = serde_json::from_slice(&output.stdout).unwrap();
    assert_eq!(summary["companion"]["autopilot"], "px4", "{summary}");
    assert!(
        summary["frames_received"].as_u64().unwrap() >= 10,
        "{summary}"
    );
    assert!(companion_heartbeats >= 2, "{companion_heartbeats}");
}
