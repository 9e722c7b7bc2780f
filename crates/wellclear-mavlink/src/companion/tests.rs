//! The companion fed by hand: a small autopilot in the loop (modes, acks,
//! set-points flown at once) and ADS-B intruders at constant velocity.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use mavlink::MavHeader;
use mavlink::dialects::common::*;
use nalgebra::{Point3, Vector3};
use proptest::prelude::*;
use wellclear_core::OwnshipState;
use wellclear_core::geodetic::{Geodetic, LocalNed};
use wellclear_core::vehicle::VehicleModel;

use super::control::{ACCELERATION_TYPE_MASK, Limits, VELOCITY_TYPE_MASK};
use super::reports::{PREFIX, text};
use super::*;
use crate::modes::{self, AutopilotKind, FlightMode};
use crate::traffic::{AdsbRejection, AdsbReport, adsb_of};

const DT_S: f64 = 0.05;

fn home() -> Geodetic {
    Geodetic::try_from_degrees(47.397742, 8.545594, 488.0).unwrap()
}

fn frame() -> LocalNed {
    LocalNed::new(home())
}

fn rx(system_id: u32, component_id: u8, message: MavMessage) -> Received {
    Received {
        header: MavHeader {
            system_id,
            component_id,
            sequence: 0,
        },
        message,
        signed: false,
    }
}

fn heartbeat_of(kind: AutopilotKind, vehicle: VehicleModel, mode: FlightMode) -> MavMessage {
    MavMessage::HEARTBEAT(HEARTBEAT_DATA {
        custom_mode: modes::custom_mode(kind, vehicle, mode),
        mavtype: modes::mav_type_of(vehicle),
        autopilot: kind.to_mav(),
        base_mode: MavModeFlag::MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
            | MavModeFlag::MAV_MODE_FLAG_SAFETY_ARMED,
        system_status: MavState::MAV_STATE_ACTIVE,
        mavlink_version: 3,
    })
}

fn home_message() -> MavMessage {
    let h = home();
    MavMessage::HOME_POSITION(HOME_POSITION_DATA {
        latitude: (h.latitude_rad().to_degrees() * 1e7).round() as i32,
        longitude: (h.longitude_rad().to_degrees() * 1e7).round() as i32,
        altitude: (h.altitude_m() * 1000.0).round() as i32,
        ..HOME_POSITION_DATA::DEFAULT
    })
}

fn global_of(own: &OwnshipState) -> MavMessage {
    let g = frame().try_geodetic_from_ned(&own.position_ned_m).unwrap();
    let cm = |v: f64| (v * 100.0).round() as i16;
    MavMessage::GLOBAL_POSITION_INT(GLOBAL_POSITION_INT_DATA {
        time_boot_ms: 0,
        lat: (g.latitude_rad().to_degrees() * 1e7).round() as i32,
        lon: (g.longitude_rad().to_degrees() * 1e7).round() as i32,
        alt: (g.altitude_m() * 1000.0).round() as i32,
        relative_alt: (-own.position_ned_m.z * 1000.0).round() as i32,
        vx: cm(own.velocity_ned_mps.x),
        vy: cm(own.velocity_ned_mps.y),
        vz: cm(own.velocity_ned_mps.z),
        hdg: 0,
    })
}

fn adsb_message(icao: u32, position: Point3<f64>, velocity: Vector3<f64>, t: f64) -> MavMessage {
    let report = AdsbReport {
        icao,
        time_s: t,
        position_ned_m: position,
        velocity_ned_mps: velocity,
    };
    MavMessage::ADSB_VEHICLE(adsb_of(&report, &frame(), t))
}

/// An intruder flying at constant velocity.
#[derive(Clone, Copy, Debug)]
struct Intruder {
    icao: u32,
    position: Point3<f64>,
    velocity: Vector3<f64>,
}

/// The companion with a small autopilot around it.
struct Harness {
    companion: Companion,
    kind: AutopilotKind,
    vehicle: VehicleModel,
    mode: FlightMode,
    own: OwnshipState,
    destination: Point3<f64>,
    cruise_mps: f64,
    intruders: Vec<Intruder>,
    t: f64,
    /// Everything the companion sent, with the time.
    sent: Vec<(f64, MavMessage)>,
    decisions: Vec<Decision>,
    heartbeats: bool,
    state: bool,
    deny: bool,
    /// In the mission, the autopilot flies to the destination (else it
    /// holds its velocity).
    steer_mission: bool,
    /// The autopilot's replies waiting for the next step.
    replies: Vec<MavMessage>,
}

impl Harness {
    fn new(options: CompanionOptions, kind: AutopilotKind, vehicle: VehicleModel) -> Self {
        let cruise_mps = if vehicle == VehicleModel::FixedWing {
            20.0
        } else {
            10.0
        };
        let destination = Point3::new(3000.0, 0.0, -50.0);
        let options = CompanionOptions {
            destination: Some(Destination::Ned(destination)),
            ..options
        };
        Self {
            companion: Companion::try_new(options).unwrap(),
            kind,
            vehicle,
            mode: FlightMode::Mission,
            own: OwnshipState::new(
                Point3::new(0.0, 0.0, -50.0),
                Vector3::new(cruise_mps, 0.0, 0.0),
            ),
            destination,
            cruise_mps,
            intruders: Vec::new(),
            t: 0.0,
            sent: Vec::new(),
            decisions: Vec::new(),
            heartbeats: true,
            state: true,
            deny: false,
            steer_mission: true,
            replies: Vec::new(),
        }
    }

    /// A head-on intruder 2.7 km ahead at the ownship's altitude, 20 m/s:
    /// critical (closest approach within t_safe = 60 s) from t = 30 s.
    fn head_on(mut self) -> Self {
        self.intruders.push(Intruder {
            icao: 0xABC123,
            position: Point3::new(2700.0, 0.0, -50.0),
            velocity: Vector3::new(-20.0, 0.0, 0.0),
        });
        self
    }

    fn feed(&mut self, message: MavMessage) {
        let mut outbox = Vec::new();
        self.companion
            .handle(self.t, &rx(1, 1, message), &mut outbox);
        self.take(outbox);
    }

    fn take(&mut self, outbox: Vec<MavMessage>) {
        for message in outbox {
            self.autopilot_reply(&message);
            self.sent.push((self.t, message));
        }
        self.companion.take_decisions(&mut self.decisions);
    }

    /// The autopilot's part: modes, acknowledgements, set-points flown.
    fn autopilot_reply(&mut self, message: &MavMessage) {
        match message {
            MavMessage::COMMAND_LONG(c) if c.command == MavCmd::MAV_CMD_DO_SET_MODE => {
                let result = if self.deny {
                    MavResult::MAV_RESULT_DENIED
                } else {
                    let custom =
                        modes::mode_of_set_mode(self.kind, [c.param1, c.param2, c.param3]).unwrap();
                    self.mode = modes::flight_mode(self.kind, self.vehicle, custom).unwrap();
                    self.replies
                        .push(heartbeat_of(self.kind, self.vehicle, self.mode));
                    MavResult::MAV_RESULT_ACCEPTED
                };
                self.replies.push(MavMessage::COMMAND_ACK(COMMAND_ACK_DATA {
                    command: c.command,
                    result,
                }));
            }
            MavMessage::COMMAND_LONG(c)
                if c.command == MavCmd::MAV_CMD_REQUEST_MESSAGE && c.param1 == 242.0 =>
            {
                self.replies.push(home_message());
            }
            MavMessage::COMMAND_INT(c) if c.command == MavCmd::MAV_CMD_DO_REPOSITION => {
                self.mode = match self.kind {
                    AutopilotKind::Px4 => FlightMode::Hold,
                    AutopilotKind::ArduPilot => FlightMode::Avoidance,
                };
                let aim = frame().ned_from_geodetic(
                    &Geodetic::try_from_degrees(
                        f64::from(c.x) * 1e-7,
                        f64::from(c.y) * 1e-7,
                        f64::from(c.z),
                    )
                    .unwrap(),
                );
                let to = aim - self.own.position_ned_m;
                self.own.velocity_ned_mps = to / to.norm() * self.cruise_mps;
                self.replies
                    .push(heartbeat_of(self.kind, self.vehicle, self.mode));
                self.replies.push(MavMessage::COMMAND_ACK(COMMAND_ACK_DATA {
                    command: c.command,
                    result: MavResult::MAV_RESULT_ACCEPTED,
                }));
            }
            MavMessage::SET_POSITION_TARGET_LOCAL_NED(s)
                if self.mode == FlightMode::Avoidance
                    && s.type_mask.bits() == VELOCITY_TYPE_MASK =>
            {
                self.own.velocity_ned_mps =
                    Vector3::new(f64::from(s.vx), f64::from(s.vy), f64::from(s.vz));
            }
            _ => {}
        }
    }

    /// Runs to `end_s`, a step of 50 ms at a time.
    fn run_until(&mut self, end_s: f64) {
        while self.t < end_s - 1e-9 {
            self.step();
        }
    }

    fn step(&mut self) {
        let second = ((self.t / DT_S).round() as u64).is_multiple_of(20);
        for reply in std::mem::take(&mut self.replies) {
            self.feed(reply);
        }
        if second && self.heartbeats {
            self.feed(heartbeat_of(self.kind, self.vehicle, self.mode));
        }
        if self.state {
            self.feed(global_of(&self.own));
        }
        if second {
            for i in 0..self.intruders.len() {
                let x = self.intruders[i];
                self.feed(adsb_message(x.icao, x.position, x.velocity, self.t));
            }
        }
        let mut outbox = Vec::new();
        self.companion.tick(self.t, &mut outbox);
        self.take(outbox);
        self.fly();
        self.t = ((self.t / DT_S).round() + 1.0) * DT_S;
    }

    fn fly(&mut self) {
        if self.mode == FlightMode::Mission && self.steer_mission {
            let to = self.destination - self.own.position_ned_m;
            self.own.velocity_ned_mps = to / to.norm() * self.cruise_mps;
        } else if self.mode == FlightMode::Hold && self.vehicle == VehicleModel::Multirotor {
            self.own.velocity_ned_mps = Vector3::zeros();
        }
        self.own.position_ned_m += self.own.velocity_ned_mps * DT_S;
        for x in &mut self.intruders {
            x.position += x.velocity * DT_S;
        }
    }

    fn sent_after(&self, from_s: f64) -> impl Iterator<Item = &(f64, MavMessage)> {
        self.sent.iter().filter(move |(t, _)| *t >= from_s)
    }

    fn first(&self, pred: impl Fn(&MavMessage) -> bool) -> Option<f64> {
        self.sent.iter().find(|(_, m)| pred(m)).map(|(t, _)| *t)
    }

    fn count(&self, pred: impl Fn(&MavMessage) -> bool) -> usize {
        self.sent.iter().filter(|(_, m)| pred(m)).count()
    }
}

fn is_setpoint(m: &MavMessage) -> bool {
    matches!(m, MavMessage::SET_POSITION_TARGET_LOCAL_NED(_))
}

fn is_set_mode(m: &MavMessage) -> bool {
    matches!(m, MavMessage::COMMAND_LONG(c) if c.command == MavCmd::MAV_CMD_DO_SET_MODE)
}

fn set_mode_params(m: &MavMessage) -> Option<[f32; 3]> {
    match m {
        MavMessage::COMMAND_LONG(c) if c.command == MavCmd::MAV_CMD_DO_SET_MODE => {
            Some([c.param1, c.param2, c.param3])
        }
        _ => None,
    }
}

fn is_reposition(m: &MavMessage) -> bool {
    matches!(m, MavMessage::COMMAND_INT(c) if c.command == MavCmd::MAV_CMD_DO_REPOSITION)
}

fn statustext_of(m: &MavMessage) -> Option<String> {
    match m {
        MavMessage::STATUSTEXT(s) => Some(s.text.to_str().unwrap().to_owned()),
        _ => None,
    }
}

fn texts(h: &Harness) -> Vec<String> {
    h.sent
        .iter()
        .filter_map(|(_, m)| statustext_of(m))
        .collect()
}

fn px4() -> Harness {
    Harness::new(
        CompanionOptions::default(),
        AutopilotKind::Px4,
        VehicleModel::Multirotor,
    )
}

#[test]
fn heartbeats_tell_px4_from_ardupilot() {
    let mut companion = Companion::try_new(CompanionOptions::default()).unwrap();
    let mut outbox = Vec::new();
    // A ground station's heartbeat is not an autopilot's.
    let gcs = MavMessage::HEARTBEAT(HEARTBEAT_DATA {
        mavtype: MavType::MAV_TYPE_GCS,
        autopilot: MavAutopilot::MAV_AUTOPILOT_INVALID,
        ..HEARTBEAT_DATA::DEFAULT
    });
    companion.handle(0.0, &rx(255, 190, gcs), &mut outbox);
    assert_eq!(companion.status().autopilot, None);
    assert_eq!(companion.status().foreign_frames, 1);
    let px4 = heartbeat_of(
        AutopilotKind::Px4,
        VehicleModel::Multirotor,
        FlightMode::Mission,
    );
    companion.handle(0.1, &rx(1, 1, px4), &mut outbox);
    let status = companion.status();
    assert_eq!(status.autopilot, Some(AutopilotKind::Px4));
    assert_eq!(status.vehicle, Some(VehicleModel::Multirotor));
    assert_eq!(status.mode, Some(FlightMode::Mission));
    assert!(status.armed);

    let mut companion = Companion::try_new(CompanionOptions::default()).unwrap();
    let plane = heartbeat_of(
        AutopilotKind::ArduPilot,
        VehicleModel::FixedWing,
        FlightMode::Hold,
    );
    companion.handle(0.0, &rx(1, 1, plane), &mut outbox);
    let status = companion.status();
    assert_eq!(status.autopilot, Some(AutopilotKind::ArduPilot));
    assert_eq!(status.vehicle, Some(VehicleModel::FixedWing));
    assert_eq!(status.mode, Some(FlightMode::Hold));
    // Its state is the autopilot's; another system's is foreign.
    let own = OwnshipState::new(Point3::new(0.0, 0.0, -50.0), Vector3::zeros());
    companion.handle(0.2, &rx(2, 1, global_of(&own)), &mut outbox);
    assert_eq!(companion.status().foreign_frames, 1);
}

#[test]
fn home_and_state_without_threat_never_take_over() {
    let mut h = px4();
    h.run_until(20.0);
    let status = h.companion.status();
    assert!(status.home_known && status.destination_known);
    assert_eq!(status.takeovers, 0);
    assert_eq!(h.count(is_setpoint) + h.count(is_set_mode), 0);
    // Intervals and home asked for; home once (it came at once).
    let requests =
        |id: MavCmd| h.count(|m| matches!(m, MavMessage::COMMAND_LONG(c) if c.command == id));
    assert_eq!(requests(MavCmd::MAV_CMD_SET_MESSAGE_INTERVAL), 3);
    assert_eq!(requests(MavCmd::MAV_CMD_REQUEST_MESSAGE), 1);
    // The companion's heartbeat at 1 Hz.
    let beats = h.count(|m| matches!(m, MavMessage::HEARTBEAT(_)));
    assert!((20..=21).contains(&beats), "{beats}");
    assert!(h.decisions.iter().all(|d| d.json["event"] != "tick"));
}

#[test]
fn home_is_requested_until_it_comes() {
    let mut companion = Companion::try_new(CompanionOptions::default()).unwrap();
    let mut outbox = Vec::new();
    let beat = heartbeat_of(
        AutopilotKind::Px4,
        VehicleModel::Multirotor,
        FlightMode::Mission,
    );
    companion.handle(0.0, &rx(1, 1, beat), &mut outbox);
    for step in 0..60 {
        companion.tick(f64::from(step) * DT_S, &mut outbox);
    }
    let home_requests = outbox
        .iter()
        .filter(|m| matches!(m, MavMessage::COMMAND_LONG(c) if c.command == MavCmd::MAV_CMD_REQUEST_MESSAGE && c.param1 == 242.0))
        .count();
    assert_eq!(home_requests, 3);
}

#[test]
fn px4_head_on_streams_then_switches_to_offboard_then_resumes() {
    let mut h = px4().head_on();
    h.run_until(150.0);
    let first_setpoint = h.first(is_setpoint).expect("set-points");
    let offboard = h
        .first(|m| set_mode_params(m) == Some([1.0, 6.0, 0.0]))
        .expect("OFFBOARD asked for");
    assert!(offboard - first_setpoint >= OFFBOARD_STREAM_S - 1e-9);
    assert!(offboard - first_setpoint < OFFBOARD_STREAM_S + 2.0 * DT_S);
    let (_, sample) = h.sent.iter().find(|(_, m)| is_setpoint(m)).unwrap();
    let MavMessage::SET_POSITION_TARGET_LOCAL_NED(s) = sample else {
        unreachable!()
    };
    assert_eq!(s.type_mask.bits(), VELOCITY_TYPE_MASK);
    assert_eq!((s.target_system, s.target_component), (1, 1));
    assert_eq!(s.coordinate_frame, MavFrame::MAV_FRAME_LOCAL_NED);
    // COLLISION for the ICAO address: low while later than t_safe, then
    // high with the avoidance's axis.
    let collisions: Vec<_> = h
        .sent
        .iter()
        .filter_map(|(_, m)| match m {
            MavMessage::COLLISION(c) => Some(c.clone()),
            _ => None,
        })
        .collect();
    assert!(
        collisions
            .iter()
            .all(|c| c.id == 0xABC123 && c.src == MavCollisionSrc::MAV_COLLISION_SRC_ADSB)
    );
    assert_eq!(
        collisions[0].threat_level,
        MavCollisionThreatLevel::MAV_COLLISION_THREAT_LEVEL_LOW
    );
    assert!(collisions.iter().any(|c| c.threat_level
        == MavCollisionThreatLevel::MAV_COLLISION_THREAT_LEVEL_HIGH
        && c.action != MavCollisionAction::MAV_COLLISION_ACTION_REPORT));
    // Clear: the mission again (PX4 AUTO.MISSION: 4, 4), said so.
    let status = h.companion.status();
    assert_eq!((status.takeovers, status.resumes), (1, 1), "{status:?}");
    assert!(!status.in_control);
    assert_eq!(h.mode, FlightMode::Mission);
    let resume = h.first(|m| set_mode_params(m) == Some([1.0, 4.0, 4.0]));
    assert!(resume.is_some_and(|t| t > offboard));
    let texts = texts(&h);
    assert!(texts.contains(&format!("{PREFIX}{}", text::TAKEOVER)));
    assert!(texts.contains(&format!("{PREFIX}{}", text::RESUME)));
    // F3442 kept, as the companion believes.
    assert!(
        status.min_horizontal_separation_m > 609.6
            || status.min_vertical_separation_at_min_m > 76.2,
        "{status:?}"
    );
    assert_decisions_logged(&h);
}

/// Ticks in control, the take-over and the resume logged, with their keys.
fn assert_decisions_logged(h: &Harness) {
    // Decisions: ticks in control, the take-over and the resume.
    let events: Vec<_> = h
        .decisions
        .iter()
        .map(|d| d.json["event"].as_str().unwrap().to_owned())
        .collect();
    for event in ["tick", "takeover", "resume", "mode", "command-ack"] {
        assert!(events.iter().any(|e| e == event), "{event}: {events:?}");
    }
    let tick = h
        .decisions
        .iter()
        .find(|d| d.json["event"] == "tick" && !d.json["setpoint"].is_null())
        .unwrap();
    for key in [
        "time_s",
        "mode",
        "in_control",
        "threats",
        "target",
        "setpoint",
    ] {
        assert!(tick.json.get(key).is_some(), "{key}");
    }
    let threat = &tick.json["threats"][0];
    for key in [
        "icao",
        "track_id",
        "range_m",
        "time_to_cpa_s",
        "horizontal_miss_m",
        "vertical_miss_m",
        "critical",
    ] {
        assert!(threat.get(key).is_some(), "{key}");
    }
    assert_eq!(tick.json["setpoint"]["kind"], "velocity");
    assert!(tick.json["target"]["lat_deg"].is_f64());
}

#[test]
fn ardupilot_copter_goes_guided_before_its_setpoints() {
    let mut h = Harness::new(
        CompanionOptions::default(),
        AutopilotKind::ArduPilot,
        VehicleModel::Multirotor,
    )
    .head_on();
    h.run_until(45.0);
    let guided = h
        .first(|m| set_mode_params(m) == Some([1.0, 4.0, 0.0]))
        .expect("GUIDED");
    let first_setpoint = h.first(is_setpoint).expect("set-points");
    assert!(guided <= first_setpoint);
    let index = |pred: fn(&MavMessage) -> bool| h.sent.iter().position(|(_, m)| pred(m));
    assert!(index(is_set_mode) < index(is_setpoint));
    assert_eq!(h.mode, FlightMode::Avoidance);
}

#[test]
fn fixed_wing_repositions_to_the_aiming_point() {
    for kind in [AutopilotKind::Px4, AutopilotKind::ArduPilot] {
        let mut h = Harness::new(CompanionOptions::default(), kind, VehicleModel::FixedWing);
        h.intruders.push(Intruder {
            icao: 0x00BEEF,
            position: Point3::new(2500.0, 0.0, -50.0),
            velocity: Vector3::new(-25.0, 0.0, 0.0),
        });
        h.run_until(30.0);
        assert_eq!(h.count(is_setpoint), 0, "{kind}");
        let (_, reposition) = h
            .sent
            .iter()
            .find(|(_, m)| is_reposition(m))
            .expect("DO_REPOSITION");
        let MavMessage::COMMAND_INT(c) = reposition else {
            unreachable!()
        };
        #[allow(deprecated)]
        let global_int = MavFrame::MAV_FRAME_GLOBAL_INT;
        assert_eq!(c.frame, global_int);
        assert_eq!((c.param1, c.param2), (-1.0, 1.0));
        assert!(c.z.is_finite() && (c.z - 538.0).abs() < 500.0, "{}", c.z);
        let status = h.companion.status();
        assert!(
            status.repositions_sent >= 1 && status.takeovers == 1,
            "{status:?}"
        );
        // At most one a second.
        let times: Vec<f64> = h
            .sent
            .iter()
            .filter(|(_, m)| is_reposition(m))
            .map(|(t, _)| *t)
            .collect();
        assert!(times.windows(2).all(|w| w[1] - w[0] >= 1.0 - 1e-9));
    }
}

/// Regression: a fixed-wing handed back while loitering at its aiming
/// point (PX4's Hold sweeps every heading), between two critical arcs of
/// the loiter, was taken over again 0.7 s later. The mission is handed back
/// only when no level heading at the cruise speed is critical, not only
/// the mission's own.
#[test]
fn the_mission_is_handed_back_only_when_no_heading_is_critical() {
    let mut h = Harness::new(
        CompanionOptions::default(),
        AutopilotKind::Px4,
        VehicleModel::FixedWing,
    );
    h.intruders.push(Intruder {
        icao: 0x00CAFE,
        position: Point3::new(-900.0, 0.0, -50.0),
        velocity: Vector3::zeros(),
    });
    h.run_until(6.0);
    assert_eq!(h.companion.status().takeovers, 0);
    let track = h.companion.sensing.obstacles[0].position_ned_m;
    let destination = h.destination;
    // Flying north to the destination, `behind_m` ahead of the track.
    let ahead_of_track = |behind_m: f64| {
        OwnshipState::new(
            track + Vector3::new(behind_m, 0.0, 0.0),
            Vector3::new(20.0, 0.0, 0.0),
        )
    };
    // 1 km on (outside the track's avoided ellipsoid, 862 m across the
    // horizontal), the mission's own path is free: the track is behind.
    // Turned about, the ownship would reach the ellipsoid within t_safe.
    let own = ahead_of_track(1000.0);
    assert!(
        !h.companion
            .critical_flying(&own, &own.velocity_ned_mps, &destination)
    );
    assert!(!h.companion.mission_path_clear(&own, &destination));
    // 5 km on, no heading is critical.
    assert!(
        h.companion
            .mission_path_clear(&ahead_of_track(5000.0), &destination)
    );
}

#[test]
fn advise_only_reports_and_never_commands() {
    let options = CompanionOptions {
        advise_only: true,
        ..CompanionOptions::default()
    };
    let mut h = Harness::new(options, AutopilotKind::Px4, VehicleModel::Multirotor).head_on();
    h.run_until(50.0);
    assert_eq!(
        h.count(is_setpoint) + h.count(is_set_mode) + h.count(is_reposition),
        0
    );
    let collisions: Vec<_> = h
        .sent
        .iter()
        .filter_map(|(_, m)| match m {
            MavMessage::COLLISION(c) => Some(c.clone()),
            _ => None,
        })
        .collect();
    assert!(!collisions.is_empty());
    assert!(
        collisions
            .iter()
            .all(|c| c.action == MavCollisionAction::MAV_COLLISION_ACTION_REPORT)
    );
    // About once a second.
    let status = h.companion.status();
    assert_eq!(status.takeovers, 0);
    assert!(texts(&h).contains(&format!("{PREFIX}{}", text::ADVISORY)));
}

/// Runs `h` until the companion is in control, and a little more.
fn until_in_control(h: &mut Harness) -> f64 {
    while !h.companion.status().in_control {
        h.step();
        assert!(h.t < 60.0, "never took over");
    }
    h.run_until(h.t + 1.5);
    h.t
}

#[test]
fn stale_state_stops_setpoints() {
    let mut h = px4().head_on();
    let t = until_in_control(&mut h);
    h.state = false;
    h.run_until(t + 5.0);
    let last = h
        .sent
        .iter()
        .rev()
        .find(|(_, m)| is_setpoint(m))
        .map(|(t, _)| *t)
        .unwrap();
    assert!(last <= t + STATE_STALE_S + 1e-9, "{last} after {t}");
    let status = h.companion.status();
    assert_eq!(status.failsafes[Failsafe::StateStale], 1);
    assert!(texts(&h).contains(&format!("{PREFIX}{}", text::STALE)));
}

#[test]
fn lost_heartbeat_leaves_only_our_heartbeat() {
    let mut h = px4().head_on();
    let t = until_in_control(&mut h);
    h.heartbeats = false;
    let last_beat = t - t % 1.0;
    h.run_until(t + 10.0);
    let lost_s = last_beat + LINK_LOST_S + DT_S + 1e-9;
    assert!(
        h.sent_after(lost_s)
            .all(|(_, m)| matches!(m, MavMessage::HEARTBEAT(_))),
        "{:?}",
        h.sent_after(lost_s).map(|(_, m)| m).collect::<Vec<_>>()
    );
    let status = h.companion.status();
    assert_eq!(status.failsafes[Failsafe::LinkLost], 1);
    assert!(!status.in_control);
    // Back, still in OFFBOARD: no take-over until the mission again.
    h.heartbeats = true;
    h.run_until(t + 15.0);
    assert_eq!(h.companion.status().takeovers, 1);
}

#[test]
fn foreign_mode_change_yields_until_the_mission_again() {
    let mut h = px4().head_on();
    let t = until_in_control(&mut h);
    assert_eq!(h.mode, FlightMode::Avoidance);
    h.mode = FlightMode::Hold; // the pilot
    h.feed(heartbeat_of(h.kind, h.vehicle, h.mode));
    let status = h.companion.status();
    assert_eq!((status.yields, status.in_control), (1, false));
    assert_eq!(status.failsafes[Failsafe::ForeignModeChange], 1);
    h.run_until(t + 3.0);
    assert_eq!(
        h.sent_after(t + DT_S)
            .filter(|(_, m)| is_setpoint(m))
            .count(),
        0
    );
    assert_eq!(h.companion.status().takeovers, 1);
    assert!(texts(&h).contains(&format!("{PREFIX}{}", text::YIELD)));
    // The pilot resumes the mission while the intruder is still critical:
    // the companion may take over again.
    h.mode = FlightMode::Mission;
    h.feed(heartbeat_of(h.kind, h.vehicle, h.mode));
    h.run_until(t + 5.0);
    assert_eq!(h.companion.status().takeovers, 2);
}

#[test]
fn refused_mode_changes_are_retried_then_given_up() {
    let mut h = px4().head_on();
    h.deny = true;
    h.run_until(50.0);
    let status = h.companion.status();
    assert_eq!(status.failsafes[Failsafe::CommandRejected], 4, "{status:?}");
    assert_eq!(h.count(is_set_mode), 4);
    assert!(!status.in_control);
    let times: Vec<f64> = h
        .sent
        .iter()
        .filter(|(_, m)| is_set_mode(m))
        .map(|(t, _)| *t)
        .collect();
    assert!(
        times.windows(2).all(|w| w[1] - w[0] >= 2.0 - 1e-9),
        "{times:?}"
    );
    assert!(texts(&h).contains(&format!("{PREFIX}{}", text::GAVE_UP)));
}

#[test]
fn giving_up_lasts_only_for_its_conflict() {
    let mut h = px4().head_on();
    h.deny = true;
    h.run_until(50.0);
    assert_eq!(h.companion.status().takeovers, 1);
    // The first intruder passes (about t = 90 s); a second one comes.
    h.deny = false;
    h.run_until(100.0);
    assert!(!h.companion.status().in_control);
    h.intruders.clear();
    h.intruders.push(Intruder {
        icao: 0xABC124,
        position: h.own.position_ned_m + Vector3::new(2700.0, 0.0, 0.0),
        velocity: Vector3::new(-20.0, 0.0, 0.0),
    });
    h.run_until(140.0);
    assert_eq!(
        h.companion.status().takeovers,
        2,
        "{:?}",
        h.companion.status()
    );
}

#[test]
fn the_mission_item_is_the_destination() {
    let mut companion = Companion::try_new(CompanionOptions::default()).unwrap();
    let mut outbox = Vec::new();
    let beat = heartbeat_of(
        AutopilotKind::Px4,
        VehicleModel::Multirotor,
        FlightMode::Mission,
    );
    companion.handle(0.0, &rx(1, 1, beat), &mut outbox);
    companion.handle(0.0, &rx(1, 1, home_message()), &mut outbox);
    let current = MavMessage::MISSION_CURRENT(MISSION_CURRENT_DATA { seq: 1 });
    companion.handle(0.0, &rx(1, 1, current), &mut outbox);
    companion.tick(0.0, &mut outbox);
    let request = outbox.iter().find_map(|m| match m {
        MavMessage::MISSION_REQUEST_INT(r) => Some(r.clone()),
        _ => None,
    });
    assert_eq!(request.map(|r| (r.seq, r.target_system)), Some((1, 1)));
    #[allow(deprecated)]
    let relative = MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT_INT;
    let north = frame()
        .try_geodetic_from_ned(&Point3::new(2000.0, 0.0, 0.0))
        .unwrap();
    let item = MavMessage::MISSION_ITEM_INT(MISSION_ITEM_INT_DATA {
        seq: 1,
        frame: relative,
        command: MavCmd::MAV_CMD_NAV_WAYPOINT,
        x: (north.latitude_rad().to_degrees() * 1e7).round() as i32,
        y: (north.longitude_rad().to_degrees() * 1e7).round() as i32,
        z: 50.0,
        ..MISSION_ITEM_INT_DATA::DEFAULT
    });
    companion.handle(0.1, &rx(1, 1, item), &mut outbox);
    let destination = companion.destination_ned_m(&frame()).unwrap();
    assert!((destination - Point3::new(2000.0, 0.0, -50.0)).norm() < 1.0);
}

#[test]
fn bad_adsb_is_counted_by_reason() {
    let mut h = px4();
    let good = |t: f64| adsb_message(7, Point3::new(4000.0, 0.0, -50.0), Vector3::zeros(), t);
    // Before home: ignored and counted.
    h.feed(good(0.0));
    assert_eq!(h.companion.status().adsb_before_home, 1);
    h.run_until(1.0);
    let mut no_coords = good(1.0);
    let mut bad_lat = good(1.0);
    if let MavMessage::ADSB_VEHICLE(d) = &mut no_coords {
        d.flags -= AdsbFlags::ADSB_FLAGS_VALID_COORDS;
    }
    if let MavMessage::ADSB_VEHICLE(d) = &mut bad_lat {
        d.lat = 950_000_000;
    }
    h.feed(no_coords);
    h.feed(bad_lat);
    let own = h.own;
    h.feed(adsb_message(9, own.position_ned_m, Vector3::zeros(), 1.0));
    h.feed(good(1.0));
    let status = h.companion.status();
    assert_eq!(status.adsb_rejected[AdsbRejection::NoPosition], 1);
    assert_eq!(status.adsb_rejected[AdsbRejection::LatitudeOutOfRange], 1);
    assert_eq!(status.adsb_rejected[AdsbRejection::OnOwnship], 1);
    assert_eq!(status.adsb_accepted, 1);
    // Commands to the companion are never obeyed.
    h.feed(MavMessage::COMMAND_LONG(COMMAND_LONG_DATA {
        command: MavCmd::MAV_CMD_DO_SET_MODE,
        target_system: 1,
        target_component: 191,
        ..COMMAND_LONG_DATA::DEFAULT
    }));
    assert_eq!(h.companion.status().commands_ignored, 1);
}

#[test]
fn options_out_of_range_are_refused_by_field() {
    for (options, field) in [
        (
            CompanionOptions {
                destination: Some(Destination::Ned(Point3::new(f64::NAN, 0.0, 0.0))),
                ..CompanionOptions::default()
            },
            "destination",
        ),
        (
            CompanionOptions {
                destination: Some(Destination::Ned(Point3::new(0.0, 100_001.0, 0.0))),
                ..CompanionOptions::default()
            },
            "destination",
        ),
        (
            CompanionOptions {
                vehicle: Some(VehicleModel::DoubleIntegrator),
                ..CompanionOptions::default()
            },
            "vehicle",
        ),
    ] {
        assert_eq!(Companion::try_new(options).unwrap_err().field, field);
    }
}

#[test]
fn statustexts_fit_in_fifty_bytes() {
    for t in [
        text::TAKEOVER,
        text::RESUME,
        text::YIELD,
        text::STALE,
        text::REFUSED,
        text::GAVE_UP,
        text::ADVISORY,
    ] {
        assert!(PREFIX.len() + t.len() <= 50, "{t}");
    }
}

/// Every float of a message sent, for the finiteness check.
fn floats_of(m: &MavMessage) -> Vec<f32> {
    match m {
        MavMessage::SET_POSITION_TARGET_LOCAL_NED(s) => {
            vec![
                s.x, s.y, s.z, s.vx, s.vy, s.vz, s.afx, s.afy, s.afz, s.yaw, s.yaw_rate,
            ]
        }
        MavMessage::COMMAND_LONG(c) => vec![
            c.param1, c.param2, c.param3, c.param4, c.param5, c.param6, c.param7,
        ],
        MavMessage::COMMAND_INT(c) => vec![c.param1, c.param2, c.param3, c.param4, c.z],
        MavMessage::COLLISION(c) => vec![
            c.time_to_minimum_delta,
            c.altitude_minimum_delta,
            c.horizontal_minimum_delta,
        ],
        _ => vec![],
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]

    /// Whatever the ownship and intruder do, every set-point is finite and
    /// inside the vehicle's limits, and nothing sent holds a NaN.
    #[test]
    fn setpoints_are_finite_and_within_limits(
        own_v in prop::array::uniform3(-15.0f64..15.0),
        ahead_m in 800.0f64..2000.0,
        bearing in -1.0f64..1.0,
        intruder_speed in 5.0f64..60.0,
        miss in prop::array::uniform3(-1.0f64..1.0),
        acceleration in any::<bool>(),
    ) {
        let options = CompanionOptions {
            setpoint: if acceleration { SetpointKind::Acceleration } else { SetpointKind::Velocity },
            ..CompanionOptions::default()
        };
        let mut h = Harness::new(options, AutopilotKind::Px4, VehicleModel::Multirotor);
        h.own.velocity_ned_mps = Vector3::from(own_v);
        h.steer_mission = false;
        // Aimed at the ownship's position in a minute, give or take.
        let (s, c) = bearing.sin_cos();
        let position = Point3::new(c * ahead_m, s * ahead_m, -50.0 + 40.0 * miss[2]);
        let meet = h.own.position_ned_m + h.own.velocity_ned_mps * 60.0
            + Vector3::new(300.0 * miss[0], 300.0 * miss[1], 0.0);
        let velocity = (meet - position).normalize() * intruder_speed;
        h.intruders.push(Intruder { icao: 0x123456, position, velocity });
        h.run_until(20.0);
        let limits = Limits::of(VehicleModel::Multirotor);
        for (_, m) in &h.sent {
            prop_assert!(floats_of(m).iter().all(|x| x.is_finite()), "{m:?}");
            if let MavMessage::SET_POSITION_TARGET_LOCAL_NED(s) = m {
                let v = Vector3::new(f64::from(s.vx), f64::from(s.vy), f64::from(s.vz));
                let a = Vector3::new(f64::from(s.afx), f64::from(s.afy), f64::from(s.afz));
                if acceleration {
                    prop_assert_eq!(s.type_mask.bits(), ACCELERATION_TYPE_MASK);
                    prop_assert!(limits.holds_acceleration(&a), "{a:?}");
                } else {
                    prop_assert!(limits.holds_velocity(&v), "{v:?}");
                }
            }
        }
    }
}

#[test]
fn a_hundred_intruders_all_confirm() {
    let mut h = px4();
    for i in 0..100u32 {
        let bearing = f64::from(i) * 2.399_963;
        let range = 5000.0 + 40.0 * f64::from(i);
        let (s, c) = bearing.sin_cos();
        h.intruders.push(Intruder {
            icao: 0x200000 + i,
            position: Point3::new(c * range, s * range, -300.0),
            velocity: Vector3::new(-s * 30.0, c * 30.0, 0.0),
        });
    }
    h.run_until(4.0);
    let status = h.companion.status();
    assert_eq!(status.tracks_confirmed, 100, "{status:?}");
    // The first round came before the home position.
    assert_eq!((status.adsb_before_home, status.adsb_accepted), (100, 300));
    assert_eq!(status.takeovers, 0);
}

/// Failsafe: traffic that falls silent. Its track coasts (predicted on at
/// its velocity, still avoided) for the tracker's `delete_after_s`, 4 s,
/// then is dropped.
#[test]
fn silent_traffic_coasts_then_is_dropped() {
    let mut h = px4();
    h.intruders.push(Intruder {
        icao: 0x300000,
        position: Point3::new(6000.0, 3000.0, -300.0),
        velocity: Vector3::new(0.0, -30.0, 0.0),
    });
    h.run_until(6.0);
    assert_eq!(h.companion.status().tracks_confirmed, 1);
    h.intruders.clear();
    h.run_until(8.0);
    assert_eq!(h.companion.status().tracks_confirmed, 1, "coasting");
    h.run_until(12.0);
    assert_eq!(h.companion.status().tracks_confirmed, 0, "dropped");
}
