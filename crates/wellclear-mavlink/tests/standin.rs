//! The autopilot stand-in driven over UDP by a scripted peer speaking
//! through the crate's own wire: heartbeats, streams and their intervals,
//! mode changes (accepted, refused, denied, failsafes), the mission, ADS-B
//! traffic, every injected fault, signing, and the binary.
//!
//! Sim time runs 10–50× wall time; times in the assertions are sim time
//! read from the stand-in's `time_boot_ms`.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use std::net::{SocketAddr, UdpSocket};
use std::process::Command;
use std::time::{Duration, Instant};

use mavlink::Message;
use mavlink::dialects::common::*;
use nalgebra::Point3;
use wellclear_core::geodetic::{Geodetic, LocalNed};
use wellclear_core::vehicle::VehicleModel;
use wellclear_mavlink::link::LinkAddress;
use wellclear_mavlink::modes::{self, AutopilotKind, FlightMode};
use wellclear_mavlink::signing::SigningKey;
use wellclear_mavlink::standin::*;
use wellclear_mavlink::traffic::{AdsbOptions, AdsbRejection, report_from_adsb};
use wellclear_mavlink::wire::{Identity, Received, Rejection, Wire};

/// A companion-like peer: system 1, component 191.
struct Peer {
    socket: UdpSocket,
    to: SocketAddr,
    wire: Wire,
    log: Vec<Received>,
    /// The latest `time_boot_ms` seen, s.
    sim_time_s: f64,
}

impl Peer {
    fn new(to: SocketAddr, key: Option<SigningKey>) -> Self {
        let socket = UdpSocket::bind("127.0.0.1:0").unwrap();
        let identity = Identity {
            system_id: 1,
            component_id: 191,
        };
        Self {
            socket,
            to,
            wire: Wire::new(identity, key),
            log: Vec::new(),
            sim_time_s: 0.0,
        }
    }

    fn send(&mut self, message: &MavMessage) {
        let mut bytes = Vec::new();
        self.wire.encode(message, &mut bytes);
        self.socket.send_to(&bytes, self.to).unwrap();
    }

    fn heartbeat(&mut self) {
        self.send(&MavMessage::HEARTBEAT(HEARTBEAT_DATA {
            mavtype: MavType::MAV_TYPE_ONBOARD_CONTROLLER,
            autopilot: MavAutopilot::MAV_AUTOPILOT_INVALID,
            ..HEARTBEAT_DATA::DEFAULT
        }));
    }

    /// Receives for `wall` and logs what came; returns how many frames.
    fn pump(&mut self, wall: Duration) -> usize {
        let end = Instant::now() + wall;
        let mut buffer = [0u8; 2048];
        let mut frames = Vec::new();
        let before = self.log.len();
        loop {
            let left = end.saturating_duration_since(Instant::now());
            if left.is_zero() {
                break;
            }
            self.socket
                .set_read_timeout(Some(left.max(Duration::from_micros(100))))
                .unwrap();
            let Ok((n, _)) = self.socket.recv_from(&mut buffer) else {
                continue;
            };
            frames.clear();
            self.wire.decode_datagram(&buffer[..n], &mut frames);
            for frame in frames.drain(..) {
                if let Some(ms) = time_boot_ms(&frame.message) {
                    self.sim_time_s = self.sim_time_s.max(f64::from(ms) / 1000.0);
                }
                self.log.push(frame);
            }
        }
        self.log.len() - before
    }

    /// Pumps until a frame satisfies `what` (searching only frames logged
    /// from now on), at most `wall`.
    fn until(&mut self, wall: Duration, what: impl Fn(&MavMessage) -> bool) -> Option<MavMessage> {
        self.until_since(self.log.len(), wall, what)
    }

    /// [`Self::until`], searching the frames logged from `seen` on.
    fn until_since(
        &mut self,
        mut seen: usize,
        wall: Duration,
        what: impl Fn(&MavMessage) -> bool,
    ) -> Option<MavMessage> {
        let end = Instant::now() + wall;
        if let Some(found) = self.log[seen..].iter().find(|r| what(&r.message)) {
            return Some(found.message.clone());
        }
        while Instant::now() < end {
            self.pump(Duration::from_millis(5));
            if let Some(found) = self.log[seen..].iter().find(|r| what(&r.message)) {
                return Some(found.message.clone());
            }
            seen = self.log.len();
        }
        None
    }

    /// Pumps until the stand-in's sim time reaches `time_s`.
    fn until_time(&mut self, time_s: f64) {
        let end = Instant::now() + Duration::from_secs(20);
        while self.sim_time_s < time_s && Instant::now() < end {
            self.pump(Duration::from_millis(5));
        }
    }

    fn command_long(&mut self, command: MavCmd, params: [f32; 7]) -> MavResult {
        let [param1, param2, param3, param4, param5, param6, param7] = params;
        self.send(&MavMessage::COMMAND_LONG(COMMAND_LONG_DATA {
            param1,
            param2,
            param3,
            param4,
            param5,
            param6,
            param7,
            command,
            target_system: 1,
            target_component: 1,
            confirmation: 0,
        }));
        self.ack(command)
    }

    fn ack(&mut self, command: MavCmd) -> MavResult {
        match self.until(
            Duration::from_secs(5),
            |m| matches!(m, MavMessage::COMMAND_ACK(a) if a.command == command),
        ) {
            Some(MavMessage::COMMAND_ACK(a)) => a.result,
            other => panic!("no COMMAND_ACK of {command:?}: {other:?}"),
        }
    }

    fn set_mode(
        &mut self,
        kind: AutopilotKind,
        vehicle: VehicleModel,
        mode: FlightMode,
    ) -> MavResult {
        let [p1, p2, p3] = modes::set_mode_params(kind, modes::custom_mode(kind, vehicle, mode));
        self.command_long(
            MavCmd::MAV_CMD_DO_SET_MODE,
            [p1, p2, p3, 0.0, 0.0, 0.0, 0.0],
        )
    }

    fn velocity(&mut self, v: [f32; 3]) {
        self.send(&MavMessage::SET_POSITION_TARGET_LOCAL_NED(
            SET_POSITION_TARGET_LOCAL_NED_DATA {
                vx: v[0],
                vy: v[1],
                vz: v[2],
                type_mask: PositionTargetTypemask::from_bits_truncate(3527),
                target_system: 1,
                target_component: 1,
                coordinate_frame: MavFrame::MAV_FRAME_LOCAL_NED,
                ..SET_POSITION_TARGET_LOCAL_NED_DATA::DEFAULT
            },
        ));
    }

    /// The mode of the next heartbeat.
    fn mode(&mut self, kind: AutopilotKind, vehicle: VehicleModel) -> Option<FlightMode> {
        match self.until(Duration::from_secs(5), |m| {
            matches!(m, MavMessage::HEARTBEAT(_))
        }) {
            Some(MavMessage::HEARTBEAT(h)) => modes::flight_mode(kind, vehicle, h.custom_mode),
            _ => None,
        }
    }

    fn messages(&self, id: u32) -> impl Iterator<Item = &MavMessage> {
        self.log
            .iter()
            .map(|r| &r.message)
            .filter(move |m| m.message_id() == id)
    }
}

fn time_boot_ms(message: &MavMessage) -> Option<u32> {
    match message {
        MavMessage::LOCAL_POSITION_NED(d) => Some(d.time_boot_ms),
        MavMessage::GLOBAL_POSITION_INT(d) => Some(d.time_boot_ms),
        MavMessage::ATTITUDE(d) => Some(d.time_boot_ms),
        _ => None,
    }
}

fn home() -> LocalNed {
    LocalNed::new(
        Geodetic::try_from_degrees(HOME_LATITUDE_DEG, HOME_LONGITUDE_DEG, HOME_ALTITUDE_M).unwrap(),
    )
}

fn listen() -> LinkAddress {
    LinkAddress::UdpIn("127.0.0.1:0".parse().unwrap())
}

fn spawn(options: StandInOptions) -> (StandIn, Peer) {
    spawn_signed(options, None)
}

fn spawn_signed(options: StandInOptions, key: Option<SigningKey>) -> (StandIn, Peer) {
    let standin = StandIn::spawn(&listen(), options).unwrap();
    let mut peer = Peer::new(standin.local_addr(), key);
    peer.heartbeat();
    (standin, peer)
}

fn options(kind: AutopilotKind, duration_s: f64) -> StandInOptions {
    StandInOptions {
        autopilot: kind,
        traffic: TrafficPlan::None,
        clock_speed: 10.0,
        duration_s,
        ..StandInOptions::default()
    }
}

#[test]
fn heartbeats_and_streams_at_4_hz_then_at_the_interval_asked() {
    let (standin, mut peer) = spawn(options(AutopilotKind::Px4, 6.0));
    let Some(MavMessage::HEARTBEAT(h)) = peer.until(Duration::from_secs(5), |m| {
        matches!(m, MavMessage::HEARTBEAT(_))
    }) else {
        panic!("no heartbeat");
    };
    assert_eq!(h.mavtype, MavType::MAV_TYPE_QUADROTOR);
    assert_eq!(h.autopilot, MavAutopilot::MAV_AUTOPILOT_PX4);
    assert!(h.base_mode.contains(
        MavModeFlag::MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | MavModeFlag::MAV_MODE_FLAG_SAFETY_ARMED
    ));
    assert_eq!(h.custom_mode, 0x0404_0000, "AUTO.MISSION");
    peer.until_time(1.0);
    let interval = |id: f32, us: f32| [id, us, 0.0, 0.0, 0.0, 0.0, 0.0];
    let set = MavCmd::MAV_CMD_SET_MESSAGE_INTERVAL;
    assert_eq!(
        peer.command_long(set, interval(32.0, 50_000.0)),
        MavResult::MAV_RESULT_ACCEPTED
    );
    assert_eq!(
        peer.command_long(set, interval(30.0, -1.0)),
        MavResult::MAV_RESULT_ACCEPTED
    );
    assert_eq!(
        peer.command_long(set, interval(999.0, 1.0)),
        MavResult::MAV_RESULT_DENIED
    );
    let from_s = peer.sim_time_s + 0.5;
    peer.until_time(from_s + 2.0);
    let in_window = |m: &&MavMessage| {
        time_boot_ms(m).is_some_and(|ms| (from_s..from_s + 2.0).contains(&(f64::from(ms) / 1000.0)))
    };
    let fast = peer.messages(32).filter(in_window).count();
    assert!((39..=41).contains(&fast), "20 Hz: {fast}");
    let slow = peer.messages(33).filter(in_window).count();
    assert!((7..=9).contains(&slow), "4 Hz: {slow}");
    assert_eq!(peer.messages(30).filter(in_window).count(), 0, "off");
    let report = standin.wait().unwrap();
    assert_eq!(report.companion_heartbeats, 1);
    assert_eq!(report.commands.len(), 3);
    assert_eq!(report.commands[0].command, 511);
    assert_eq!(report.final_mode, FlightMode::Mission);
}

#[test]
fn px4_refuses_offboard_without_setpoints_and_fails_safe_on_their_loss() {
    let (kind, vehicle) = (AutopilotKind::Px4, VehicleModel::Multirotor);
    let (standin, mut peer) = spawn(options(kind, 12.0));
    assert_eq!(
        peer.set_mode(kind, vehicle, FlightMode::Avoidance),
        MavResult::MAV_RESULT_TEMPORARILY_REJECTED
    );
    // Stream 20 Hz of sim time (5 ms of wall time) for a second, then ask.
    let until_s = peer.sim_time_s + 1.0;
    while peer.sim_time_s < until_s {
        peer.velocity([0.0, 4.0, 0.0]);
        peer.pump(Duration::from_millis(5));
    }
    peer.velocity([0.0, 4.0, 0.0]);
    assert_eq!(
        peer.set_mode(kind, vehicle, FlightMode::Avoidance),
        MavResult::MAV_RESULT_ACCEPTED
    );
    let until_s = peer.sim_time_s + 2.0;
    while peer.sim_time_s < until_s {
        peer.velocity([0.0, 4.0, 0.0]);
        peer.pump(Duration::from_millis(5));
    }
    let mark = peer.log.len();
    let until_s = peer.sim_time_s + 1.1;
    while peer.sim_time_s < until_s {
        peer.velocity([0.0, 4.0, 0.0]);
        peer.pump(Duration::from_millis(5));
    }
    let heartbeat = peer.log[mark..].iter().find_map(|r| match &r.message {
        MavMessage::HEARTBEAT(h) => Some(h.custom_mode),
        _ => None,
    });
    assert_eq!(heartbeat, Some(6 << 16), "OFFBOARD");
    let Some(MavMessage::LOCAL_POSITION_NED(p)) = peer.messages(32).last().cloned() else {
        panic!()
    };
    assert!((p.vy - 4.0).abs() < 0.3 && p.vx.abs() < 1.0, "{p:?}");
    // No more set-points: COM_OF_LOSS_T later, AUTO.LOITER.
    let stopped_s = peer.sim_time_s;
    let hold = peer.until(
        Duration::from_secs(10),
        |m| matches!(m, MavMessage::HEARTBEAT(h) if h.custom_mode == 0x0304_0000),
    );
    assert!(hold.is_some(), "AUTO.LOITER after setpoint loss");
    let report = standin.wait().unwrap();
    let causes: Vec<_> = report.modes.iter().map(|m| (m.mode, m.cause)).collect();
    assert_eq!(
        causes,
        [
            (FlightMode::Mission, ModeCause::Start),
            (FlightMode::Avoidance, ModeCause::Command),
            (FlightMode::Hold, ModeCause::Failsafe),
        ]
    );
    let failsafe_s = report.modes[2].time_s;
    assert!(
        failsafe_s - stopped_s > 0.8 && failsafe_s - stopped_s < 1.5,
        "{failsafe_s} {stopped_s}"
    );
    assert!(report.setpoints_received > 20, "{report:?}");
}

#[test]
fn ardupilot_guided_holds_a_velocity_for_guid_timeout_then_stops() {
    let (kind, vehicle) = (AutopilotKind::ArduPilot, VehicleModel::Multirotor);
    let (standin, mut peer) = spawn(options(kind, 18.0));
    let Some(MavMessage::HEARTBEAT(h)) = peer.until(Duration::from_secs(5), |m| {
        matches!(m, MavMessage::HEARTBEAT(_))
    }) else {
        panic!()
    };
    assert_eq!(h.autopilot, MavAutopilot::MAV_AUTOPILOT_ARDUPILOTMEGA);
    assert_eq!(h.custom_mode, 3, "AUTO");
    assert_eq!(
        peer.set_mode(kind, vehicle, FlightMode::Avoidance),
        MavResult::MAV_RESULT_ACCEPTED
    );
    // Three seconds of set-points to reach the velocity, then the last.
    let until_s = peer.sim_time_s + 3.0;
    while peer.sim_time_s < until_s {
        peer.velocity([0.0, -5.0, 0.0]);
        peer.pump(Duration::from_millis(10));
    }
    let sent_s = peer.sim_time_s;
    peer.until_time(sent_s + 2.5);
    let vy_at = |peer: &Peer, t: f64| {
        peer.messages(32)
            .filter_map(|m| match m {
                MavMessage::LOCAL_POSITION_NED(p) if f64::from(p.time_boot_ms) / 1000.0 <= t => {
                    Some(p.vy)
                }
                _ => None,
            })
            .last()
            .unwrap()
    };
    let vy = vy_at(&peer, sent_s + 2.5);
    assert!((vy + 5.0).abs() < 0.3, "{vy} at {sent_s} + 2.5 s");
    peer.until_time(sent_s + 9.0);
    let vy = vy_at(&peer, sent_s + 9.0);
    assert!(vy.abs() < 0.3, "stopped: {vy} at {sent_s} + 9 s");
    assert_eq!(
        peer.mode(kind, vehicle),
        Some(FlightMode::Avoidance),
        "still GUIDED"
    );
    let report = standin.wait().unwrap();
    assert_eq!(report.guided_timeouts, 1, "{report:?}");
}

#[test]
fn denied_mode_changes_and_the_pilots_mode() {
    let (kind, vehicle) = (AutopilotKind::Px4, VehicleModel::Multirotor);
    let faults = Faults {
        deny_mode_changes: true,
        pilot_mode_at_s: Some((3.0, FlightMode::Hold)),
        ..Faults::default()
    };
    let (standin, mut peer) = spawn(StandInOptions {
        faults,
        ..options(kind, 5.0)
    });
    assert_eq!(
        peer.set_mode(kind, vehicle, FlightMode::Mission),
        MavResult::MAV_RESULT_DENIED
    );
    peer.until_time(3.5);
    assert_eq!(peer.mode(kind, vehicle), Some(FlightMode::Hold));
    let report = standin.wait().unwrap();
    assert_eq!(report.modes.last().unwrap().cause, ModeCause::Pilot);
    assert_eq!(report.commands[0].result, MavResult::MAV_RESULT_DENIED);
    assert_eq!(report.final_mode, FlightMode::Hold);
}

#[test]
fn the_mission_and_home_download() {
    for (kind, seq) in [(AutopilotKind::Px4, 0), (AutopilotKind::ArduPilot, 1)] {
        let (standin, mut peer) = spawn(options(kind, 3.0));
        let Some(MavMessage::MISSION_CURRENT(current)) = peer.until(Duration::from_secs(5), |m| {
            matches!(m, MavMessage::MISSION_CURRENT(_))
        }) else {
            panic!()
        };
        assert_eq!(current.seq, seq);
        peer.send(&MavMessage::MISSION_REQUEST_INT(MISSION_REQUEST_INT_DATA {
            seq,
            target_system: 1,
            target_component: 1,
        }));
        let Some(MavMessage::MISSION_ITEM_INT(item)) = peer.until(Duration::from_secs(5), |m| {
            matches!(m, MavMessage::MISSION_ITEM_INT(_))
        }) else {
            panic!()
        };
        assert_eq!(item.command, MavCmd::MAV_CMD_NAV_WAYPOINT);
        assert_eq!((item.target_system, item.target_component), (1, 191));
        #[allow(deprecated)]
        let relative = MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT_INT;
        assert_eq!(item.frame, relative);
        let waypoint = Geodetic::try_from_degrees(
            f64::from(item.x) * 1e-7,
            f64::from(item.y) * 1e-7,
            HOME_ALTITUDE_M + f64::from(item.z),
        )
        .unwrap();
        let ned = home().ned_from_geodetic(&waypoint);
        assert!(
            (ned - Point3::new(2000.0, 0.0, -50.0)).norm() < 1.0,
            "{ned}"
        );
        let request = MavCmd::MAV_CMD_REQUEST_MESSAGE;
        let mark = peer.log.len();
        let result = peer.command_long(request, [242.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]);
        assert_eq!(result, MavResult::MAV_RESULT_ACCEPTED);
        let Some(MavMessage::HOME_POSITION(h)) =
            peer.until_since(mark, Duration::from_secs(5), |m| {
                matches!(m, MavMessage::HOME_POSITION(_))
            })
        else {
            panic!()
        };
        assert_eq!(
            (h.latitude, h.longitude, h.altitude),
            (473_977_420, 85_455_940, 488_000)
        );
        standin.wait().unwrap();
    }
}

#[test]
fn adsb_reports_decode_to_the_intruders() {
    let (standin, mut peer) = spawn(StandInOptions {
        traffic: TrafficPlan::Many(10),
        clock_speed: 20.0,
        duration_s: 4.0,
        ..StandInOptions::default()
    });
    peer.until_time(3.5);
    let frame = home();
    let mut addresses = std::collections::BTreeSet::new();
    let mut head_on = 0;
    for message in peer.messages(246) {
        let MavMessage::ADSB_VEHICLE(data) = message else {
            unreachable!()
        };
        let report = report_from_adsb(data, 0.0, &frame, &AdsbOptions::default()).unwrap();
        addresses.insert(report.icao);
        if report.icao == HEAD_ON_ICAO {
            head_on += 1;
            let p = report.position_ned_m;
            assert!((p.y - 20.0).abs() < 0.5 && (p.z + 50.0).abs() < 1.0, "{p}");
            assert!(p.x > 2900.0 && p.x <= 3000.0, "{p}");
            assert!((report.velocity_ned_mps.x + INTRUDER_SPEED_MPS).abs() < 0.02);
        } else {
            assert!(report.position_ned_m.coords.xy().norm() > 7900.0);
        }
    }
    assert_eq!(addresses.len(), 11);
    assert!((3..=4).contains(&head_on), "1 Hz: {head_on}");
    standin.wait().unwrap();
}

#[test]
fn every_fault_is_sent_and_counted() {
    let faults = Faults {
        garbage: true,
        bad_crc: true,
        unknown_messages: true,
        nan_fields: true,
        out_of_range: true,
        duplicate_icao: true,
        spoof_jump_at_s: Some(2.0),
        on_ownship: true,
        ..Faults::default()
    };
    let (standin, mut peer) = spawn(StandInOptions {
        faults,
        clock_speed: 20.0,
        duration_s: 4.2,
        ..StandInOptions::default()
    });
    peer.until_time(4.0);
    let rejected = *peer.wire.rejected();
    assert!(rejected[Rejection::Garbage] >= 3 * 50, "{rejected:?}");
    assert!(rejected[Rejection::BadCrc] >= 3, "{rejected:?}");
    assert!(rejected[Rejection::UnknownMessage] >= 3, "{rejected:?}");
    let nan_state = peer
        .messages(32)
        .filter(|m| matches!(m, MavMessage::LOCAL_POSITION_NED(p) if p.vx.is_nan()))
        .count();
    assert!(nan_state >= 3);
    let frame = home();
    let mut rejections = Vec::new();
    let mut decoy = Vec::new();
    let mut head_on_east = Vec::new();
    let mut on_ownship = 0;
    for message in peer.messages(246) {
        let MavMessage::ADSB_VEHICLE(data) = message else {
            unreachable!()
        };
        match report_from_adsb(data, 0.0, &frame, &AdsbOptions::default()) {
            Err(why) => rejections.push(why),
            Ok(r) if r.icao == DECOY_ICAO => decoy.push(r.position_ned_m),
            Ok(r) if r.icao == HEAD_ON_ICAO => head_on_east.push(r.position_ned_m.y),
            Ok(r) if r.icao == ON_OWNSHIP_ICAO => {
                on_ownship += 1;
                assert!(
                    r.position_ned_m.coords.xy().norm() < 60.0,
                    "near the ownship"
                );
            }
            Ok(r) => panic!("{r:?}"),
        }
    }
    for why in [
        AdsbRejection::LatitudeOutOfRange,
        AdsbRejection::LongitudeOutOfRange,
        AdsbRejection::SpeedOutOfRange,
    ] {
        assert!(rejections.contains(&why), "{why:?} in {rejections:?}");
    }
    assert!(on_ownship >= 3);
    let far = decoy.iter().filter(|p| p.x > 19_000.0).count();
    assert!(far >= 3 && decoy.len() - far >= 3, "{decoy:?}");
    let jumps = head_on_east.iter().filter(|y| **y > 1000.0).count();
    assert_eq!(jumps, 1, "{head_on_east:?}");
    let sent = standin.wait().unwrap().faults_sent;
    assert!(sent.garbage >= 4 && sent.bad_crc >= 4 && sent.unknown_messages >= 4);
    assert!(sent.nan_fields >= 4 && sent.out_of_range >= 4 && sent.on_ownship >= 4);
    assert!(sent.duplicate_icao >= 3);
    assert_eq!(sent.spoof_jumps, 1);
}

#[test]
fn the_state_stops_then_the_standin_vanishes() {
    let faults = Faults {
        stop_state_at_s: Some(1.0),
        vanish_at_s: Some(2.0),
        ..Faults::default()
    };
    let (standin, mut peer) = spawn(StandInOptions {
        faults,
        ..options(AutopilotKind::Px4, 7.0)
    });
    let end = Instant::now() + Duration::from_millis(650);
    while Instant::now() < end {
        peer.heartbeat();
        peer.velocity([0.0, 1.0, 0.0]);
        peer.pump(Duration::from_millis(10));
    }
    let state_after = peer
        .log
        .iter()
        .filter_map(|r| time_boot_ms(&r.message))
        .filter(|ms| *ms > 1000)
        .count();
    assert_eq!(state_after, 0, "no state after stop_state_at_s");
    let heartbeats = peer.messages(0).count();
    // At 1 s and maybe 0 s (the peer may be heard after it); 2 s is vanished.
    assert!(
        (1..=2).contains(&heartbeats),
        "heartbeats until the vanish: {heartbeats}"
    );
    let report = standin.wait().unwrap();
    assert!(report.frames_after_vanish > 0);
    assert!(report.setpoints_after_vanish > 0, "the peer kept streaming");
    assert!(report.setpoints_after_vanish < report.frames_after_vanish);
}

#[test]
fn with_a_key_everything_is_signed_and_unsigned_input_dropped() {
    let key = SigningKey::from_bytes([42; 32]);
    let (standin, mut peer) = spawn_signed(
        StandInOptions {
            signing: Some(key.clone()),
            ..options(AutopilotKind::Px4, 2.0)
        },
        Some(key),
    );
    let mut stranger = Peer::new(standin.local_addr(), None);
    peer.pump(Duration::from_millis(100));
    stranger.heartbeat();
    stranger.command_long_unanswered();
    peer.heartbeat();
    peer.pump(Duration::from_millis(100));
    assert!(!peer.log.is_empty());
    assert!(peer.log.iter().all(|r| r.signed), "every frame signed");
    let report = standin.wait().unwrap();
    assert_eq!(report.companion_heartbeats, 2);
    assert_eq!(report.frames_rejected[Rejection::Unsigned], 2);
    assert!(
        report.commands.is_empty(),
        "the unsigned command was not obeyed"
    );
}

impl Peer {
    /// A DO_SET_MODE to Hold, whose answer is not awaited.
    fn command_long_unanswered(&mut self) {
        self.send(&MavMessage::COMMAND_LONG(COMMAND_LONG_DATA {
            param1: 1.0,
            param2: 4.0,
            param3: 3.0,
            command: MavCmd::MAV_CMD_DO_SET_MODE,
            target_system: 1,
            target_component: 1,
            ..COMMAND_LONG_DATA::DEFAULT
        }));
    }
}

#[test]
fn unflown_the_head_on_and_crossing_intruders_are_nmacs() {
    let cases = [
        (TrafficPlan::HeadOn, VehicleModel::Multirotor, 110.0),
        (TrafficPlan::HeadOn, VehicleModel::FixedWing, 80.0),
        (TrafficPlan::Crossing, VehicleModel::Multirotor, 110.0),
    ];
    let runs: Vec<_> = cases
        .iter()
        .map(|&(traffic, vehicle, duration_s)| {
            let options = StandInOptions {
                vehicle,
                traffic,
                clock_speed: 50.0,
                duration_s,
                ..StandInOptions::default()
            };
            StandIn::spawn(&listen(), options).unwrap()
        })
        .collect();
    for (run, case) in runs.into_iter().zip(cases) {
        let report = run.wait().unwrap();
        assert!(
            report.nmac && report.loss_of_well_clear_f3442,
            "{case:?}: {report:?}"
        );
        assert!(report.min_horizontal_separation_m < 25.0, "{case:?}");
        assert!(report.min_vertical_separation_at_min_m < 1.0, "{case:?}");
        assert_eq!(report.final_mode, FlightMode::Mission);
        assert!(report.companion_heartbeats == 0 && report.frames_sent == 0);
        assert!(report.frames_unsent > 0, "nobody to send to");
    }
}

#[test]
fn the_mission_is_flown_to_its_waypoint() {
    let options = StandInOptions {
        traffic: TrafficPlan::None,
        clock_speed: 100.0,
        duration_s: 215.0,
        ..StandInOptions::default()
    };
    let report = StandIn::spawn(&listen(), options).unwrap().wait().unwrap();
    assert!(report.waypoint_reached, "{report:?}");
    let [n, e, d] = report.final_position_ned_m;
    assert!((n - 2000.0).abs() < 3.0 && e.abs() < 1.0 && (d + 50.0).abs() < 1.0);
    assert!(report.max_speed_mps <= 10.5);
}

#[test]
fn the_binary_prints_where_it_listens_then_a_json_report() {
    let binary = env!("CARGO_BIN_EXE_wellclear-autopilot-standin");
    let output = Command::new(binary)
        .args([
            "--listen",
            "127.0.0.1:0",
            "--clock-speed",
            "20",
            "--duration-s",
            "2",
        ])
        .args([
            "--autopilot",
            "ardupilot",
            "--vehicle",
            "fixed-wing",
            "--fault",
            "garbage",
        ])
        .output()
        .unwrap();
    assert!(output.status.success(), "{output:?}");
    let stdout = String::from_utf8(output.stdout).unwrap();
    let mut lines = stdout.lines();
    let first = lines.next().unwrap();
    assert!(first.starts_with("listening on 127.0.0.1:"), "{first}");
    let report: serde_json::Value = serde_json::from_str(lines.next().unwrap()).unwrap();
    assert_eq!(report["final_mode"], "mission");
    assert_eq!(report["modes"][0]["cause"], "start");
    assert_eq!(report["frames_rejected"]["unsigned"], 0);
    assert!(report["faults_sent"]["garbage"].as_u64().unwrap() >= 1);

    for bad in [
        vec!["--listen", "nowhere"],
        vec!["--listen", "127.0.0.1:0", "--clock-speed", "0"],
        vec!["--listen", "127.0.0.1:0", "--traffic", "many:x"],
        vec![
            "--listen",
            "127.0.0.1:0",
            "--signing-key",
            "/nonexistent/key",
        ],
        vec![],
    ] {
        let output = Command::new(binary).args(&bad).output().unwrap();
        assert_eq!(output.status.code(), Some(2), "{bad:?}: {output:?}");
        let stderr = String::from_utf8(output.stderr).unwrap();
        assert_eq!(stderr.lines().count(), 1, "{bad:?}: {stderr}");
        assert!(output.stdout.is_empty());
    }
}

#[test]
fn udpout_sends_to_its_peer_from_the_start() {
    let socket = UdpSocket::bind("127.0.0.1:0").unwrap();
    let address = LinkAddress::UdpOut(socket.local_addr().unwrap());
    let standin = StandIn::spawn(&address, options(AutopilotKind::ArduPilot, 1.5)).unwrap();
    socket
        .set_read_timeout(Some(Duration::from_secs(5)))
        .unwrap();
    let mut buffer = [0u8; 2048];
    let (n, from) = socket.recv_from(&mut buffer).unwrap();
    assert_eq!(from, standin.local_addr());
    let mut wire = Wire::new(
        Identity {
            system_id: 1,
            component_id: 191,
        },
        None,
    );
    let mut frames = Vec::new();
    wire.decode_datagram(&buffer[..n], &mut frames);
    assert!(
        matches!(frames[0].message, MavMessage::HEARTBEAT(_)),
        "{frames:?}"
    );
    let report = standin.wait().unwrap();
    assert_eq!(report.frames_unsent, 0);
}

#[test]
fn random_bytes_never_stop_the_standin_and_are_counted() {
    let standin = StandIn::spawn(&listen(), options(AutopilotKind::Px4, 2.0)).unwrap();
    let socket = UdpSocket::bind("127.0.0.1:0").unwrap();
    let mut state = 0x2545_f491_4f6c_dd1d_u64;
    for i in 0..300 {
        let len = 1 + (i * 7) % 300;
        let bytes: Vec<u8> = (0..len)
            .map(|_| {
                // xorshift: deterministic noise, with MAVLink start bytes.
                state ^= state << 13;
                state ^= state >> 7;
                state ^= state << 17;
                if state.is_multiple_of(16) {
                    0xFD
                } else {
                    (state >> 24) as u8
                }
            })
            .collect();
        socket.send_to(&bytes, standin.local_addr()).unwrap();
    }
    let report = standin.wait().unwrap();
    assert!(
        report.frames_rejected[Rejection::Garbage] > 1000,
        "{report:?}"
    );
    assert!(report.commands.is_empty() && report.setpoints_received == 0);
    assert_eq!(report.final_mode, FlightMode::Mission);
}
