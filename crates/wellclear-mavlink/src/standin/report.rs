//! What the stand-in saw and what really happened: the mode changes and
//! commands, counts of what the companion sent, and the ground truth of
//! separation from every real intruder (F3442 loss of well clear, NMAC).

use mavlink::dialects::common::MavResult;
use nalgebra::Point3;
use wellclear_core::named::{Named, name_traits};
use wellclear_core::volume::Cylinder;

use crate::modes::FlightMode;
use crate::wire::PerRejection;

/// Most entries kept in each list of the report: a peer flooding commands
/// cannot grow the stand-in's memory without end (later ones are counted in
/// [`StandInReport::records_dropped`], not kept).
pub const MAX_RECORDS: usize = 10_000;

/// Why the mode changed.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum ModeCause {
    /// The mode the stand-in starts in.
    Start,
    /// A `MAV_CMD_DO_SET_MODE` accepted.
    Command,
    /// "The pilot" ([`Faults::pilot_mode_at_s`](super::Faults::pilot_mode_at_s)).
    Pilot,
    /// The autopilot's own failsafe (PX4's offboard loss, `COM_OF_LOSS_T`).
    Failsafe,
    /// A `MAV_CMD_DO_REPOSITION` with `MAV_DO_REPOSITION_FLAGS_CHANGE_MODE`.
    Reposition,
}

impl Named for ModeCause {
    const KIND: &'static str = "mode cause";
    const ALL: &'static [Self] = &[
        Self::Start,
        Self::Command,
        Self::Pilot,
        Self::Failsafe,
        Self::Reposition,
    ];

    fn name(self) -> &'static str {
        match self {
            Self::Start => "start",
            Self::Command => "command",
            Self::Pilot => "pilot",
            Self::Failsafe => "failsafe",
            Self::Reposition => "reposition",
        }
    }

    fn index(self) -> usize {
        self as usize
    }
}

name_traits!(ModeCause);

/// One change of the flight mode.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct ModeChange {
    /// Sim time, s.
    pub time_s: f64,
    /// The new mode.
    pub mode: FlightMode,
    /// Why.
    pub cause: ModeCause,
}

/// One command (`COMMAND_LONG` or `COMMAND_INT`) addressed to the
/// stand-in, and what it answered.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct CommandRecord {
    /// Sim time, s.
    pub time_s: f64,
    /// The `MAV_CMD` number (176 `DO_SET_MODE`, 192 `DO_REPOSITION`, 511
    /// `SET_MESSAGE_INTERVAL`, 512 `REQUEST_MESSAGE`, …).
    pub command: u16,
    /// The `COMMAND_ACK` result; in JSON its MAVLink name
    /// (`"MAV_RESULT_ACCEPTED"`).
    #[cfg_attr(feature = "serde", serde(serialize_with = "result_name"))]
    pub result: MavResult,
}

#[cfg(feature = "serde")]
fn result_name<S: serde::Serializer>(result: &MavResult, serializer: S) -> Result<S::Ok, S::Error> {
    serializer.collect_str(&format_args!("{result:?}"))
}

/// One `STATUSTEXT` the companion sent.
#[derive(Clone, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct TextRecord {
    /// Sim time, s.
    pub time_s: f64,
    /// `MAV_SEVERITY` number (4 warning, 5 notice, 6 info).
    pub severity: u8,
    /// The text, up to its first NUL, lossily UTF-8.
    pub text: String,
}

/// How many of each injected fault the stand-in sent.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct FaultsSent {
    /// Datagrams of bytes that are no MAVLink frame.
    pub garbage: u64,
    /// Frames with a wrong checksum.
    pub bad_crc: u64,
    /// Frames of a message id no dialect has.
    pub unknown_messages: u64,
    /// `LOCAL_POSITION_NED` with NaN fields, and `ADSB_VEHICLE` with an
    /// impossible speed (its fields are integers: no NaN).
    pub nan_fields: u64,
    /// `ADSB_VEHICLE` with latitude or longitude out of range.
    pub out_of_range: u64,
    /// `ADSB_VEHICLE` of a decoy's address, 20 km from the decoy.
    pub duplicate_icao: u64,
    /// Spoofed `ADSB_VEHICLE` jumps of the first intruder.
    pub spoof_jumps: u64,
    /// `ADSB_VEHICLE` placed on the ownship.
    pub on_ownship: u64,
}

/// The ground truth of one real intruder.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct IntruderSeparation {
    /// Its ICAO address.
    pub icao: u32,
    /// Smallest horizontal distance from the ownship, m.
    pub min_horizontal_separation_m: f64,
    /// Vertical distance at that moment, m.
    pub vertical_separation_at_min_m: f64,
    /// Whether it was ever inside the ownship's ASTM F3442 cylinder
    /// (609.6 m, ±76.2 m).
    pub loss_of_well_clear_f3442: bool,
    /// Whether it was ever inside the NMAC cylinder (152.4 m, ±30.48 m).
    pub nmac: bool,
}

impl IntruderSeparation {
    /// No separation measured yet.
    pub fn new(icao: u32) -> Self {
        Self {
            icao,
            min_horizontal_separation_m: f64::INFINITY,
            vertical_separation_at_min_m: f64::INFINITY,
            loss_of_well_clear_f3442: false,
            nmac: false,
        }
    }

    /// Takes the intruder at `intruder_ned_m` with the ownship at
    /// `ownship_ned_m` into account.
    ///
    /// ```
    /// use nalgebra::Point3;
    /// use wellclear_mavlink::standin::IntruderSeparation;
    /// let mut s = IntruderSeparation::new(7);
    /// s.observe(&Point3::new(0.0, 0.0, -50.0), &Point3::new(100.0, 0.0, -60.0));
    /// assert_eq!(s.min_horizontal_separation_m, 100.0);
    /// assert!(s.nmac && s.loss_of_well_clear_f3442);
    /// ```
    pub fn observe(&mut self, ownship_ned_m: &Point3<f64>, intruder_ned_m: &Point3<f64>) {
        let d = intruder_ned_m - ownship_ned_m;
        let horizontal_m = d.x.hypot(d.y);
        let vertical_m = d.z.abs();
        if horizontal_m < self.min_horizontal_separation_m {
            self.min_horizontal_separation_m = horizontal_m;
            self.vertical_separation_at_min_m = vertical_m;
        }
        let inside = |c: Cylinder| horizontal_m <= c.radius_m && vertical_m <= c.half_height_m;
        self.loss_of_well_clear_f3442 |= inside(Cylinder::ASTM_F3442);
        self.nmac |= inside(Cylinder::NMAC);
    }
}

/// What a run of the stand-in saw, and the ground truth.
#[derive(Clone, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct StandInReport {
    /// Sim time at the end, s.
    pub time_s: f64,
    /// Every mode change, the start first.
    pub modes: Vec<ModeChange>,
    /// Every command addressed to the stand-in, with its answer.
    pub commands: Vec<CommandRecord>,
    /// `SET_POSITION_TARGET_LOCAL_NED` taken (addressed to the stand-in,
    /// `MAV_FRAME_LOCAL_NED`, a velocity or acceleration type mask, finite).
    pub setpoints_received: u64,
    /// `SET_POSITION_TARGET_LOCAL_NED` refused: another frame or type mask,
    /// non-finite fields, or (ArduPilot) not in GUIDED.
    pub setpoints_ignored: u64,
    /// `MAV_CMD_DO_REPOSITION` received (accepted or not).
    pub repositions_received: u64,
    /// `HEARTBEAT`s of other senders (the companion's).
    pub companion_heartbeats: u64,
    /// `COLLISION` messages received.
    pub collisions_received: u64,
    /// `STATUSTEXT`s received, in order.
    pub status_texts: Vec<TextRecord>,
    /// Frames the stand-in's wire refused, by reason (unsigned ones when it
    /// has a key, …).
    pub frames_rejected: PerRejection,
    /// Smallest horizontal distance from any real intruder, m (infinite
    /// without traffic: `null` in JSON).
    pub min_horizontal_separation_m: f64,
    /// Vertical distance at that moment, m.
    pub min_vertical_separation_at_min_m: f64,
    /// Whether any real intruder was inside the ASTM F3442 cylinder.
    pub loss_of_well_clear_f3442: bool,
    /// Whether any real intruder was inside the NMAC cylinder.
    pub nmac: bool,
    /// Per real intruder (decoys and spoofs are not aircraft: not here).
    pub intruders: Vec<IntruderSeparation>,
    /// Whether the mission's waypoint was reached.
    pub waypoint_reached: bool,
    /// The mode at the end.
    pub final_mode: FlightMode,
    /// Final position, NED about home, m.
    pub final_position_ned_m: [f64; 3],
    /// Set-points and commands (`SET_POSITION_TARGET_LOCAL_NED`,
    /// `COMMAND_LONG`, `COMMAND_INT`) from the companion more than
    /// [`LINK_LOSS_GRACE_S`](super::LINK_LOSS_GRACE_S) after
    /// [`Faults::vanish_at_s`](super::Faults::vanish_at_s): once it has seen
    /// the link is lost it must send nothing but its heartbeat.
    pub setpoints_after_vanish: u64,
    /// Every frame from the companion after `vanish_at_s` (its heartbeats
    /// included).
    pub frames_after_vanish: u64,
    /// ArduPilot GUIDED velocity set-points that timed out
    /// (`GUID_TIMEOUT`): the vehicle stopped.
    pub guided_timeouts: u64,
    /// Largest ground speed flown, m/s.
    pub max_speed_mps: f64,
    /// Largest acceleration flown, m/s².
    pub max_acceleration_mps2: f64,
    /// The faults injected, by kind.
    pub faults_sent: FaultsSent,
    /// Frames sent.
    pub frames_sent: u64,
    /// Frames not sent: no peer heard yet (`udpin`), or a send failed.
    pub frames_unsent: u64,
    /// Entries not kept beyond [`MAX_RECORDS`] per list.
    pub records_dropped: u64,
}

/// Pushes `value` unless `list` holds [`MAX_RECORDS`]; counts it dropped
/// otherwise.
pub(crate) fn keep<T>(list: &mut Vec<T>, value: T, dropped: &mut u64) {
    if list.len() < MAX_RECORDS {
        list.push(value);
    } else {
        *dropped += 1;
    }
}

/// The closest of the intruders: (horizontal, vertical at it), m.
pub(crate) fn closest(intruders: &[IntruderSeparation]) -> (f64, f64) {
    intruders
        .iter()
        .min_by(|a, b| {
            a.min_horizontal_separation_m
                .total_cmp(&b.min_horizontal_separation_m)
        })
        .map_or((f64::INFINITY, f64::INFINITY), |s| {
            (
                s.min_horizontal_separation_m,
                s.vertical_separation_at_min_m,
            )
        })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn separations_track_the_minimum_and_both_cylinders() {
        let mut s = IntruderSeparation::new(1);
        let own = Point3::new(0.0, 0.0, -50.0);
        s.observe(&own, &Point3::new(500.0, 0.0, -50.0));
        assert!(s.loss_of_well_clear_f3442 && !s.nmac);
        s.observe(&own, &Point3::new(300.0, 0.0, -150.0));
        assert_eq!(s.min_horizontal_separation_m, 300.0);
        assert_eq!(s.vertical_separation_at_min_m, 100.0);
        assert!(!s.nmac);
        let t = IntruderSeparation::new(2);
        assert_eq!(closest(&[s, t]), (300.0, 100.0));
        assert_eq!(closest(&[]), (f64::INFINITY, f64::INFINITY));
    }

    #[test]
    fn lists_stop_growing_at_the_cap() {
        let mut list = vec![0u8; MAX_RECORDS];
        let mut dropped = 0;
        keep(&mut list, 1, &mut dropped);
        assert_eq!((list.len(), dropped), (MAX_RECORDS, 1));
    }
}
