//! The intruders the stand-in flies and reports over ADS-B, and the bad
//! input it injects ([`Faults`]).

use mavlink::dialects::common::{AdsbFlags, HEARTBEAT_DATA, LOCAL_POSITION_NED_DATA, MavMessage};
use nalgebra::{Point3, Vector3};
use wellclear_core::OwnshipState;
use wellclear_core::geodetic::LocalNed;
use wellclear_core::vehicle::VehicleModel;

use super::autopilot::{COMPONENT_ID, SYSTEM_ID, cruise_speed_mps};
use super::report::{FaultsSent, IntruderSeparation};
use super::{Faults, TrafficPlan};
use crate::traffic::{AdsbReport, adsb_of};
use crate::wire::Wire;

/// The head-on (or crossing) intruder's ICAO address.
pub const HEAD_ON_ICAO: u32 = 0x3C_4A6B;
/// [`TrafficPlan::Many`]'s far intruders are numbered from this address.
pub const FAR_ICAO_BASE: u32 = 0xA0_0000;
/// [`Faults::duplicate_icao`]'s decoy.
pub const DECOY_ICAO: u32 = 0xDE_C0DE;
/// [`Faults::on_ownship`]'s spoof.
pub const ON_OWNSHIP_ICAO: u32 = 0x0E_0E0E;
/// [`Faults::out_of_range`]'s address ([`Faults::nan_fields`]' is the next).
pub const OUT_OF_RANGE_ICAO: u32 = 0x0B_AD00;
/// The head-on and crossing intruders' speed, m/s.
pub const INTRUDER_SPEED_MPS: f64 = 20.0;
/// [`Faults::spoof_jump_at_s`]'s jump, east, m.
pub const SPOOF_JUMP_M: f64 = 1500.0;

/// The head-on intruder's start, north of home, m.
const HEAD_ON_NORTH_M: f64 = 3000.0;
/// Its offset east of the leg, m: near enough for an NMAC, off the line so
/// that the geometry has a side.
const HEAD_ON_EAST_M: f64 = 20.0;
/// The far intruders' distance from home at the start, m.
const FAR_RADIUS_M: f64 = 8000.0;
/// Their speed away from home, m/s.
const FAR_SPEED_MPS: f64 = 15.0;
/// The decoy's position: east of home, m, and its altitude above home.
const DECOY_EAST_M: f64 = 6000.0;
/// How far the duplicate report of the decoy is placed, north, m.
const DUPLICATE_OFFSET_M: f64 = 20_000.0;
/// The bytes of [`Faults::garbage`]: text and binary, never a MAVLink start
/// byte (0xFD, 0xFE).
const GARBAGE: &[u8] =
    b"wellclear stand-in: garbage, not MAVLink \x00\x01\x02\x03\x7f\x80\x81\xaa\xfc\xff\x55";
/// [`Faults::unknown_messages`]' message id: no dialect has it.
const UNKNOWN_MESSAGE_ID: u32 = 0xAB_CDEF;

/// A fault that is bytes rather than a message.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum RawFault {
    /// [`GARBAGE`].
    Garbage,
    /// A heartbeat with its checksum flipped.
    BadCrc,
    /// A frame of [`UNKNOWN_MESSAGE_ID`].
    UnknownMessage,
}

/// The bytes of `fault`, appended to `out` (`wire` frames the bad-CRC
/// heartbeat, so that it is signed when the wire signs).
pub(crate) fn raw_fault(fault: RawFault, wire: &mut Wire, out: &mut Vec<u8>) {
    match fault {
        RawFault::Garbage => out.extend_from_slice(GARBAGE),
        RawFault::BadCrc => {
            let start = out.len();
            wire.encode(&heartbeat(), out);
            // MAVLink 2: 10 header bytes, the payload, then the checksum.
            if let Some(&length) = out.get(start + 1)
                && let Some(crc) = out.get_mut(start + 10 + usize::from(length))
            {
                *crc ^= 0xFF;
            }
        }
        RawFault::UnknownMessage => {
            let id = UNKNOWN_MESSAGE_ID.to_le_bytes();
            let start = out.len();
            out.extend_from_slice(&[0xFD, 4, 0, 0, 0, SYSTEM_ID, COMPONENT_ID]);
            out.extend_from_slice(&id[..3]);
            out.extend_from_slice(&[1, 2, 3, 4]);
            let crc = mavlink::calculate_crc(&out[start + 1..], 0);
            out.extend_from_slice(&crc.to_le_bytes());
        }
    }
}

fn heartbeat() -> MavMessage {
    MavMessage::HEARTBEAT(HEARTBEAT_DATA::DEFAULT)
}

/// One intruder flying a straight line.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Intruder {
    icao: u32,
    position_ned_m: Point3<f64>,
    velocity_ned_mps: Vector3<f64>,
    /// When its next report is due, s (phases spread the reports over the
    /// second, as receivers hear them).
    next_report_s: f64,
}

/// A fault sent once a second at a phase.
#[derive(Clone, Copy, Debug)]
struct Periodic {
    next_s: f64,
}

impl Periodic {
    fn at(phase_s: f64) -> Self {
        Self { next_s: phase_s }
    }

    /// Whether it is due at `time_s` (and then the next one is a second on).
    fn due(&mut self, time_s: f64) -> bool {
        if time_s >= self.next_s - 1e-9 {
            self.next_s += 1.0;
            true
        } else {
            false
        }
    }
}

/// The traffic and the link faults: real intruders (and their ground
/// truth), the decoy, the spoofs.
#[derive(Clone, Debug)]
pub struct Traffic {
    intruders: Vec<Intruder>,
    separations: Vec<IntruderSeparation>,
    faults: Faults,
    spoof_sent: bool,
    garbage: Periodic,
    bad_crc: Periodic,
    unknown: Periodic,
    nan: Periodic,
    out_of_range: Periodic,
    duplicate: Periodic,
    on_ownship: Periodic,
    out_of_range_count: u64,
    sent: FaultsSent,
}

impl Traffic {
    /// The intruders of `plan` for an ownship of `model` (the head-on and
    /// crossing geometries meet it where it is after `3000 m / (v + 20)`),
    /// with the decoy of [`Faults::duplicate_icao`].
    pub fn new(plan: TrafficPlan, model: VehicleModel, faults: &Faults) -> Self {
        let mut intruders = Vec::new();
        let ownship_mps = cruise_speed_mps(model);
        let meet_s = HEAD_ON_NORTH_M / (ownship_mps + INTRUDER_SPEED_MPS);
        let z = -super::autopilot::MISSION_ALTITUDE_M;
        let head_on = Intruder {
            icao: HEAD_ON_ICAO,
            position_ned_m: Point3::new(HEAD_ON_NORTH_M, HEAD_ON_EAST_M, z),
            velocity_ned_mps: Vector3::new(-INTRUDER_SPEED_MPS, 0.0, 0.0),
            next_report_s: 0.0,
        };
        match plan {
            TrafficPlan::None => {}
            TrafficPlan::HeadOn => intruders.push(head_on),
            TrafficPlan::Crossing => intruders.push(Intruder {
                position_ned_m: Point3::new(
                    ownship_mps * meet_s + HEAD_ON_EAST_M,
                    INTRUDER_SPEED_MPS * meet_s,
                    z,
                ),
                velocity_ned_mps: Vector3::new(0.0, -INTRUDER_SPEED_MPS, 0.0),
                ..head_on
            }),
            TrafficPlan::Many(n) => {
                intruders.push(head_on);
                intruders.extend((0..n).map(far_intruder(n)));
            }
        }
        if faults.duplicate_icao {
            intruders.push(Intruder {
                icao: DECOY_ICAO,
                position_ned_m: Point3::new(0.0, DECOY_EAST_M, -300.0),
                velocity_ned_mps: Vector3::new(15.0, 0.0, 0.0),
                next_report_s: 0.3,
            });
        }
        let separations = intruders
            .iter()
            .map(|i| IntruderSeparation::new(i.icao))
            .collect();
        Self {
            intruders,
            separations,
            faults: *faults,
            spoof_sent: false,
            garbage: Periodic::at(0.15),
            bad_crc: Periodic::at(0.25),
            unknown: Periodic::at(0.35),
            out_of_range: Periodic::at(0.45),
            nan: Periodic::at(0.55),
            on_ownship: Periodic::at(0.65),
            duplicate: Periodic::at(0.8),
            out_of_range_count: 0,
            sent: FaultsSent::default(),
        }
    }

    /// The ground truth so far, one per real intruder.
    pub fn separations(&self) -> &[IntruderSeparation] {
        &self.separations
    }

    /// How many of each fault were sent.
    pub fn faults_sent(&self) -> FaultsSent {
        self.sent
    }

    /// Moves the intruders by `dt_s` and measures them from the ownship.
    pub fn step(&mut self, dt_s: f64, ownship_ned_m: &Point3<f64>) {
        for (intruder, separation) in self.intruders.iter_mut().zip(&mut self.separations) {
            intruder.position_ned_m += intruder.velocity_ned_mps * dt_s;
            separation.observe(ownship_ned_m, &intruder.position_ned_m);
        }
    }

    /// Appends the reports and faults due at `time_s`: messages to
    /// `out`, byte faults to `raw`.
    pub(crate) fn emit(
        &mut self,
        time_s: f64,
        ownship: &OwnshipState,
        frame: &LocalNed,
        out: &mut Vec<MavMessage>,
        raw: &mut Vec<RawFault>,
    ) {
        let spoof_now = self
            .faults
            .spoof_jump_at_s
            .is_some_and(|t| time_s >= t && !self.spoof_sent);
        for (index, intruder) in self.intruders.iter_mut().enumerate() {
            if time_s < intruder.next_report_s - 1e-9 {
                continue;
            }
            intruder.next_report_s += 1.0;
            let mut report = report_of(intruder, time_s);
            if index == 0 && spoof_now {
                report.position_ned_m.y += SPOOF_JUMP_M;
                self.spoof_sent = true;
                self.sent.spoof_jumps += 1;
            }
            out.push(MavMessage::ADSB_VEHICLE(adsb_of(&report, frame, time_s)));
        }
        self.emit_raw(time_s, raw);
        self.emit_reports(time_s, ownship, frame, out);
    }

    fn emit_raw(&mut self, time_s: f64, raw: &mut Vec<RawFault>) {
        if self.faults.garbage && self.garbage.due(time_s) {
            raw.push(RawFault::Garbage);
            self.sent.garbage += 1;
        }
        if self.faults.bad_crc && self.bad_crc.due(time_s) {
            raw.push(RawFault::BadCrc);
            self.sent.bad_crc += 1;
        }
        if self.faults.unknown_messages && self.unknown.due(time_s) {
            raw.push(RawFault::UnknownMessage);
            self.sent.unknown_messages += 1;
        }
    }

    /// The faulty messages due: out of range, NaN, duplicate, on-ownship.
    fn emit_reports(
        &mut self,
        time_s: f64,
        ownship: &OwnshipState,
        frame: &LocalNed,
        out: &mut Vec<MavMessage>,
    ) {
        let own = AdsbReport {
            icao: ON_OWNSHIP_ICAO,
            time_s,
            position_ned_m: ownship.position_ned_m + Vector3::new(3.0, 4.0, 0.0),
            velocity_ned_mps: ownship.velocity_ned_mps,
        };
        if self.faults.out_of_range && self.out_of_range.due(time_s) {
            let mut data = adsb_of(
                &AdsbReport {
                    icao: OUT_OF_RANGE_ICAO,
                    ..own
                },
                frame,
                time_s,
            );
            // 91° of latitude, then 181° of longitude.
            if self.out_of_range_count.is_multiple_of(2) {
                data.lat = 910_000_000;
            } else {
                data.lon = 1_810_000_000;
            }
            self.out_of_range_count += 1;
            out.push(MavMessage::ADSB_VEHICLE(data));
            self.sent.out_of_range += 1;
        }
        if self.faults.nan_fields && self.nan.due(time_s) {
            out.push(MavMessage::LOCAL_POSITION_NED(LOCAL_POSITION_NED_DATA {
                time_boot_ms: crate::wire::time_boot_ms(time_s),
                x: f32::NAN,
                y: f32::NAN,
                z: f32::NAN,
                vx: f32::NAN,
                vy: f32::NAN,
                vz: f32::NAN,
            }));
            let mut data = adsb_of(
                &AdsbReport {
                    icao: OUT_OF_RANGE_ICAO + 1,
                    ..own
                },
                frame,
                time_s,
            );
            data.hor_velocity = u16::MAX;
            data.ver_velocity = i16::MAX;
            data.flags |= AdsbFlags::ADSB_FLAGS_VALID_VELOCITY;
            out.push(MavMessage::ADSB_VEHICLE(data));
            self.sent.nan_fields += 1;
        }
        if self.faults.on_ownship && self.on_ownship.due(time_s) {
            out.push(MavMessage::ADSB_VEHICLE(adsb_of(&own, frame, time_s)));
            self.sent.on_ownship += 1;
        }
        let decoy = self
            .intruders
            .iter()
            .find(|i| i.icao == DECOY_ICAO)
            .copied();
        if let Some(decoy) = decoy
            && self.duplicate.due(time_s)
        {
            let mut report = report_of(&decoy, time_s);
            report.position_ned_m.x += DUPLICATE_OFFSET_M;
            out.push(MavMessage::ADSB_VEHICLE(adsb_of(&report, frame, time_s)));
            self.sent.duplicate_icao += 1;
        }
    }
}

/// The true report of `intruder` at `time_s`.
fn report_of(intruder: &Intruder, time_s: f64) -> AdsbReport {
    AdsbReport {
        icao: intruder.icao,
        time_s,
        position_ned_m: intruder.position_ned_m,
        velocity_ned_mps: intruder.velocity_ned_mps,
    }
}

/// The `i`th of `n` far intruders: on a circle of [`FAR_RADIUS_M`] about
/// home, flying away from it, at 50–430 m above home, reports spread over
/// the second.
fn far_intruder(n: u32) -> impl Fn(u32) -> Intruder {
    move |i| {
        let angle = std::f64::consts::TAU * f64::from(i) / f64::from(n.max(1));
        let (sin, cos) = angle.sin_cos();
        let radius = FAR_RADIUS_M + 100.0 * f64::from(i % 10);
        Intruder {
            icao: FAR_ICAO_BASE + i,
            position_ned_m: Point3::new(
                radius * cos,
                radius * sin,
                -(50.0 + 20.0 * f64::from(i % 20)),
            ),
            velocity_ned_mps: Vector3::new(FAR_SPEED_MPS * cos, FAR_SPEED_MPS * sin, 0.0),
            next_report_s: (f64::from(i) * 0.618_034).fract(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_head_on_intruder_meets_an_unflown_ownship_in_an_nmac() {
        for model in [VehicleModel::Multirotor, VehicleModel::FixedWing] {
            let mut traffic = Traffic::new(TrafficPlan::HeadOn, model, &Faults::default());
            let v = cruise_speed_mps(model);
            for step in 1..=6000 {
                let t = f64::from(step) * 0.02;
                traffic.step(0.02, &Point3::new(v * t, 0.0, -50.0));
            }
            let s = traffic.separations()[0];
            assert!(
                (s.min_horizontal_separation_m - HEAD_ON_EAST_M).abs() < 1.0,
                "{s:?}"
            );
            assert!(s.nmac && s.loss_of_well_clear_f3442);
        }
    }

    #[test]
    fn far_intruders_stay_far() {
        let mut traffic = Traffic::new(
            TrafficPlan::Many(100),
            VehicleModel::Multirotor,
            &Faults::default(),
        );
        for step in 1..=6000 {
            let t = f64::from(step) * 0.02;
            traffic.step(0.02, &Point3::new(10.0 * t.min(200.0), 0.0, -50.0));
        }
        let far = &traffic.separations()[1..];
        assert_eq!(far.len(), 100);
        assert!(far.iter().all(|s| s.min_horizontal_separation_m >= 5000.0));
    }

    #[test]
    fn byte_faults_are_what_they_say() {
        let identity = crate::wire::Identity {
            system_id: SYSTEM_ID,
            component_id: COMPONENT_ID,
        };
        let mut wire = Wire::new(identity, None);
        let mut unknown = Vec::new();
        raw_fault(RawFault::UnknownMessage, &mut wire, &mut unknown);
        assert_eq!(unknown.len(), 16);
        let crc = mavlink::calculate_crc(&unknown[1..14], 0);
        assert_eq!(unknown[14..], crc.to_le_bytes());
        let mut good = Vec::new();
        wire.encode(&heartbeat(), &mut good);
        let mut bad = Vec::new();
        raw_fault(RawFault::BadCrc, &mut wire, &mut bad);
        assert_eq!(good.len(), bad.len());
        let mut decoded = Vec::new();
        let mut peer = Wire::new(identity, None);
        peer.decode_datagram(&bad, &mut decoded);
        peer.decode_datagram(&unknown, &mut decoded);
        assert!(decoded.is_empty());
        assert!(GARBAGE.iter().all(|b| *b != 0xFD && *b != 0xFE));
    }
}
