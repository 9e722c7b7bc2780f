//! What the companion knows of the autopilot (which system, firmware,
//! vehicle, mode, arming, when it was last heard), of the ownship (position
//! and velocity in the home frame, their age), of home and of the mission
//! item it flies to, and the requests that bring them.

use mavlink::MavHeader;
use mavlink::dialects::common::{
    COMMAND_LONG_DATA, GLOBAL_POSITION_INT_DATA, HEARTBEAT_DATA, HOME_POSITION_DATA,
    LOCAL_POSITION_NED_DATA, MISSION_ITEM_INT_DATA, MISSION_REQUEST_INT_DATA, MavAutopilot, MavCmd,
    MavFrame, MavMessage, MavModeFlag,
};
use nalgebra::{Point3, Vector3};
use wellclear_core::OwnshipState;
use wellclear_core::geodetic::{Geodetic, LocalNed};
use wellclear_core::vehicle::VehicleModel;

use super::log::Event;
use super::{Companion, Destination, STATE_STALE_S};
use crate::modes::{self, AutopilotKind, FlightMode};
use crate::wire::Received;

/// `MAV_COMP_ID_AUTOPILOT1`: the component whose heartbeat is the
/// autopilot's.
pub(super) const AUTOPILOT_COMPONENT: u8 = 1;

/// Message ids asked for with `MAV_CMD_SET_MESSAGE_INTERVAL`, and their
/// intervals, µs: LOCAL_POSITION_NED and GLOBAL_POSITION_INT at 20 Hz,
/// ATTITUDE at 10 Hz.
const INTERVALS: [(f32, f32); 3] = [(32.0, 50_000.0), (33.0, 50_000.0), (30.0, 100_000.0)];

/// `HOME_POSITION`'s message id, asked for with `MAV_CMD_REQUEST_MESSAGE`.
const HOME_POSITION_ID: f32 = 242.0;

/// Requests not answered are repeated this often, s.
const REQUEST_PERIOD_S: f64 = 1.0;

/// The intervals are asked for again this often until the position
/// arrives at least at 10 Hz, s.
const INTERVAL_PERIOD_S: f64 = 5.0;

/// The largest ownship speed believed, m/s.
const MAX_OWNSHIP_SPEED_MPS: f64 = 150.0;

/// Altitudes believed, AMSL, m.
const MAX_ABS_ALTITUDE_M: f64 = 20_000.0;

/// The autopilot, as its heartbeats say.
#[derive(Clone, Copy, Debug, Default)]
pub(super) struct Autopilot {
    /// Its system id, from its first heartbeat.
    pub system_id: Option<u8>,
    pub kind: Option<AutopilotKind>,
    pub vehicle: Option<VehicleModel>,
    pub custom_mode: Option<u32>,
    pub mode: Option<FlightMode>,
    pub armed: bool,
    pub last_heartbeat_s: Option<f64>,
    /// No heartbeat for [`super::LINK_LOST_S`]: until the next one.
    pub link_lost: bool,
}

impl Autopilot {
    /// Whether `header` is the autopilot's.
    pub fn is_sender(&self, header: &MavHeader) -> bool {
        self.system_id
            .is_some_and(|id| u32::from(id) == header.system_id)
            && header.component_id == AUTOPILOT_COMPONENT
    }

    /// Whether `header` is of the autopilot's system (any component).
    pub fn is_system(&self, header: &MavHeader, own_system_id: u8) -> bool {
        u32::from(self.system_id.unwrap_or(own_system_id)) == header.system_id
    }
}

/// The ownship's last state messages.
#[derive(Clone, Copy, Debug)]
pub(super) struct Ownship {
    position: Option<Geodetic>,
    global_velocity_ned_mps: Vector3<f64>,
    global_s: f64,
    local_velocity_ned_mps: Vector3<f64>,
    local_s: f64,
    /// The least interval seen between two GLOBAL_POSITION_INT, s.
    least_interval_s: f64,
}

impl Default for Ownship {
    fn default() -> Self {
        Self {
            position: None,
            global_velocity_ned_mps: Vector3::zeros(),
            global_s: f64::NEG_INFINITY,
            local_velocity_ned_mps: Vector3::zeros(),
            local_s: f64::NEG_INFINITY,
            least_interval_s: f64::INFINITY,
        }
    }
}

impl Ownship {
    /// Takes a GLOBAL_POSITION_INT; false when a field is out of range.
    pub fn on_global(&mut self, time_s: f64, data: &GLOBAL_POSITION_INT_DATA) -> bool {
        // PX4 sends zeros before its first fix.
        if data.lat == 0 && data.lon == 0 {
            return false;
        }
        let Some(position) = geodetic_of(data.lat, data.lon, data.alt) else {
            return false;
        };
        let cm = |v: i16| f64::from(v) / 100.0;
        let velocity = Vector3::new(cm(data.vx), cm(data.vy), cm(data.vz));
        // As LOCAL_POSITION_NED's: cm/s in an i16 reach 327 m/s.
        if !(velocity.norm() <= MAX_OWNSHIP_SPEED_MPS) {
            return false;
        }
        self.least_interval_s = self.least_interval_s.min(time_s - self.global_s);
        self.position = Some(position);
        self.global_velocity_ned_mps = velocity;
        self.global_s = time_s;
        true
    }

    /// Takes a LOCAL_POSITION_NED's velocity; false when not finite or
    /// faster than any UAV.
    pub fn on_local(&mut self, time_s: f64, data: &LOCAL_POSITION_NED_DATA) -> bool {
        let v = Vector3::new(f64::from(data.vx), f64::from(data.vy), f64::from(data.vz));
        if !(v.norm() <= MAX_OWNSHIP_SPEED_MPS) {
            return false;
        }
        self.local_velocity_ned_mps = v;
        self.local_s = time_s;
        true
    }

    /// Age of the position, s (infinite before the first).
    pub fn age_s(&self, time_s: f64) -> f64 {
        time_s - self.global_s
    }

    /// Whether the position arrives at 10 Hz or faster.
    pub fn streams_fast(&self) -> bool {
        self.least_interval_s <= 0.1
    }

    /// The state in `frame` at `time_s`, if fresh: the position of the
    /// last GLOBAL_POSITION_INT, the velocity of the fresher message.
    pub fn state(&self, time_s: f64, frame: &LocalNed) -> Option<OwnshipState> {
        let position = self.position?;
        if !(self.age_s(time_s) <= STATE_STALE_S) {
            return None;
        }
        let velocity = if self.local_s > self.global_s {
            self.local_velocity_ned_mps
        } else {
            self.global_velocity_ned_mps
        };
        let state = OwnshipState::new(frame.ned_from_geodetic(&position), velocity);
        state.is_finite().then_some(state)
    }
}

/// The home position: the working frame.
#[derive(Clone, Copy, Debug, Default)]
pub(super) struct Home {
    pub frame: Option<LocalNed>,
}

/// The current mission item, the destination unless one is given.
#[derive(Clone, Copy, Debug, Default)]
pub(super) struct Mission {
    current_seq: Option<u16>,
    /// The item of `current_seq`, once downloaded: position with altitude
    /// AMSL, or relative to home (`true`).
    item: Option<(u16, Geodetic, bool)>,
    requested_s: Option<f64>,
}

impl Mission {
    /// The item's position in `home`'s frame.
    pub fn destination_ned_m(&self, home: &LocalNed) -> Option<Point3<f64>> {
        let (seq, point, relative) = self.item?;
        if Some(seq) != self.current_seq {
            return None;
        }
        let point = if relative {
            let amsl = point.altitude_m() + home.origin().altitude_m();
            Geodetic::try_new(point.latitude_rad(), point.longitude_rad(), amsl).ok()?
        } else {
            point
        };
        Some(home.ned_from_geodetic(&point))
    }

    /// Takes a MISSION_ITEM_INT of the current sequence number with a
    /// global position; false otherwise.
    fn on_item(&mut self, data: &MISSION_ITEM_INT_DATA) -> bool {
        if Some(data.seq) != self.current_seq {
            return false;
        }
        // The `_INT` frames are deprecated synonyms, still what PX4 and
        // ArduPilot send.
        #[allow(deprecated)]
        let relative = match data.frame {
            MavFrame::MAV_FRAME_GLOBAL_INT | MavFrame::MAV_FRAME_GLOBAL => false,
            MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT_INT
            | MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT => true,
            _ => return false,
        };
        let altitude_m = f64::from(data.z);
        if data.x == 0 && data.y == 0 || !(altitude_m.abs() <= MAX_ABS_ALTITUDE_M) {
            return false;
        }
        let Some(point) = geodetic_of(data.x, data.y, 0) else {
            return false;
        };
        let Ok(point) = Geodetic::try_new(point.latitude_rad(), point.longitude_rad(), altitude_m)
        else {
            return false;
        };
        self.item = Some((data.seq, point, relative));
        true
    }
}

/// When the requests were last sent.
#[derive(Clone, Copy, Debug, Default)]
pub(super) struct Requests {
    intervals_s: Option<f64>,
    home_s: Option<f64>,
}

/// A position from MAVLink's 1e-7° and mm, if in range.
fn geodetic_of(lat_e7: i32, lon_e7: i32, alt_mm: i32) -> Option<Geodetic> {
    let altitude_m = f64::from(alt_mm) / 1000.0;
    if !(altitude_m.abs() <= MAX_ABS_ALTITUDE_M) {
        return None;
    }
    Geodetic::try_from_degrees(
        f64::from(lat_e7) * 1e-7,
        f64::from(lon_e7) * 1e-7,
        altitude_m,
    )
    .ok()
}

/// A COMMAND_LONG to the autopilot.
pub(super) fn command_long(target_system: u8, command: MavCmd, params: [f32; 7]) -> MavMessage {
    MavMessage::COMMAND_LONG(COMMAND_LONG_DATA {
        param1: params[0],
        param2: params[1],
        param3: params[2],
        param4: params[3],
        param5: params[4],
        param6: params[5],
        param7: params[6],
        command,
        target_system,
        target_component: AUTOPILOT_COMPONENT,
        confirmation: 0,
    })
}

impl Companion {
    /// [`Companion::handle`] of a finite time.
    pub(super) fn dispatch(
        &mut self,
        time_s: f64,
        received: &Received,
        outbox: &mut Vec<MavMessage>,
    ) {
        let header = &received.header;
        match &received.message {
            MavMessage::ADSB_VEHICLE(data) => {
                if self
                    .autopilot
                    .is_system(header, self.options.identity.system_id)
                {
                    self.on_adsb(time_s, data);
                } else {
                    self.status.foreign_frames += 1;
                }
            }
            MavMessage::COMMAND_LONG(_) | MavMessage::COMMAND_INT(_) => {
                // Never obeyed: the companion is not steerable by its link.
                self.status.commands_ignored += 1;
            }
            MavMessage::HEARTBEAT(data) => self.on_heartbeat(time_s, header, data, outbox),
            message => {
                if self.autopilot.is_sender(header) {
                    self.on_autopilot_message(time_s, message, outbox);
                } else {
                    self.status.foreign_frames += 1;
                }
            }
        }
    }

    fn on_autopilot_message(
        &mut self,
        time_s: f64,
        message: &MavMessage,
        outbox: &mut Vec<MavMessage>,
    ) {
        let accepted = match message {
            MavMessage::GLOBAL_POSITION_INT(data) => self.ownship.on_global(time_s, data),
            MavMessage::LOCAL_POSITION_NED(data) => self.ownship.on_local(time_s, data),
            MavMessage::HOME_POSITION(data) => self.on_home(data),
            MavMessage::MISSION_CURRENT(data) => {
                if self.mission.current_seq != Some(data.seq) {
                    self.mission.current_seq = Some(data.seq);
                    self.mission.requested_s = None;
                }
                true
            }
            MavMessage::MISSION_ITEM_INT(data) => {
                if self.mission.on_item(data) && self.options.destination.is_none() {
                    self.status.destination_known = true;
                }
                true
            }
            MavMessage::COMMAND_ACK(data) => {
                self.on_ack(time_s, data, outbox);
                true
            }
            _ => true,
        };
        if !accepted {
            self.status.state_rejected += 1;
        }
    }

    /// The first home position sets the working frame; later ones are
    /// ignored (the tracks and the destination are in the first's frame).
    fn on_home(&mut self, data: &HOME_POSITION_DATA) -> bool {
        if self.home.frame.is_some() {
            return true;
        }
        if data.latitude == 0 && data.longitude == 0 {
            return false;
        }
        let Some(home) = geodetic_of(data.latitude, data.longitude, data.altitude) else {
            return false;
        };
        self.home.frame = Some(LocalNed::new(home));
        self.status.home_known = true;
        true
    }

    fn on_heartbeat(
        &mut self,
        time_s: f64,
        header: &MavHeader,
        data: &HEARTBEAT_DATA,
        outbox: &mut Vec<MavMessage>,
    ) {
        if self.autopilot.system_id.is_none() {
            self.discover(header, data);
        }
        if !self.autopilot.is_sender(header)
            || data.autopilot == MavAutopilot::MAV_AUTOPILOT_INVALID
        {
            self.status.foreign_frames += 1;
            return;
        }
        self.autopilot.last_heartbeat_s = Some(time_s);
        if self.autopilot.link_lost {
            self.autopilot.link_lost = false;
            // Asked again: the autopilot may have rebooted.
            self.requests = Requests::default();
        }
        self.autopilot.armed = data
            .base_mode
            .contains(MavModeFlag::MAV_MODE_FLAG_SAFETY_ARMED);
        self.status.armed = self.autopilot.armed;
        if self.autopilot.custom_mode == Some(data.custom_mode) {
            return;
        }
        let (kind, vehicle) = (self.autopilot_kind(), self.vehicle);
        let mode = modes::flight_mode(kind, vehicle, data.custom_mode);
        let before = self.autopilot.mode;
        self.autopilot.custom_mode = Some(data.custom_mode);
        self.autopilot.mode = mode;
        self.status.mode = mode;
        self.log.event(Event::ModeChange {
            from: before,
            to: mode,
            name: modes::mode_name(kind, vehicle, data.custom_mode),
        });
        self.on_mode_change(time_s, outbox);
    }

    /// Takes the first vehicle heartbeat of component 1 as the autopilot.
    fn discover(&mut self, header: &MavHeader, data: &HEARTBEAT_DATA) {
        let Some(vehicle) = modes::vehicle_of(data.mavtype) else {
            return;
        };
        let Ok(system_id) = u8::try_from(header.system_id) else {
            return;
        };
        if data.autopilot == MavAutopilot::MAV_AUTOPILOT_INVALID
            || header.component_id != AUTOPILOT_COMPONENT
        {
            return;
        }
        self.autopilot.system_id = Some(system_id);
        let kind = self
            .options
            .autopilot
            .or(AutopilotKind::from_mav(data.autopilot))
            .unwrap_or(AutopilotKind::Px4);
        self.autopilot.kind = Some(kind);
        self.autopilot.vehicle = Some(vehicle);
        self.status.autopilot = Some(kind);
        let vehicle = self.options.vehicle.unwrap_or(vehicle);
        if vehicle != self.vehicle {
            self.set_vehicle(vehicle);
        }
    }

    /// The firmware flown with: the heartbeat's, as told, or PX4.
    pub(super) fn autopilot_kind(&self) -> AutopilotKind {
        self.autopilot
            .kind
            .or(self.options.autopilot)
            .unwrap_or(AutopilotKind::Px4)
    }

    /// The destination in the home frame, if known.
    pub(super) fn destination_ned_m(&self, home: &LocalNed) -> Option<Point3<f64>> {
        match self.options.destination {
            Some(Destination::Ned(p)) => Some(p),
            Some(Destination::Geo(g)) => Some(home.ned_from_geodetic(&g)),
            None => self.mission.destination_ned_m(home),
        }
    }

    /// The interval, home and mission requests that are due.
    pub(super) fn send_requests(&mut self, time_s: f64, outbox: &mut Vec<MavMessage>) {
        let Some(target) = self.autopilot.system_id else {
            return;
        };
        let due = |last: Option<f64>, period_s: f64| last.is_none_or(|t| time_s - t >= period_s);
        if !self.ownship.streams_fast() && due(self.requests.intervals_s, INTERVAL_PERIOD_S) {
            self.requests.intervals_s = Some(time_s);
            for (id, interval_us) in INTERVALS {
                let params = [id, interval_us, 0.0, 0.0, 0.0, 0.0, 0.0];
                outbox.push(command_long(
                    target,
                    MavCmd::MAV_CMD_SET_MESSAGE_INTERVAL,
                    params,
                ));
            }
        }
        if self.home.frame.is_none() && due(self.requests.home_s, REQUEST_PERIOD_S) {
            self.requests.home_s = Some(time_s);
            let params = [HOME_POSITION_ID, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0];
            outbox.push(command_long(
                target,
                MavCmd::MAV_CMD_REQUEST_MESSAGE,
                params,
            ));
        }
        let wanted = self
            .mission
            .current_seq
            .filter(|seq| self.mission.item.is_none_or(|(have, _, _)| have != *seq));
        if let Some(seq) = wanted
            && self.options.destination.is_none()
            && due(self.mission.requested_s, REQUEST_PERIOD_S)
        {
            self.mission.requested_s = Some(time_s);
            outbox.push(MavMessage::MISSION_REQUEST_INT(MISSION_REQUEST_INT_DATA {
                seq,
                target_system: target,
                target_component: AUTOPILOT_COMPONENT,
            }));
        }
    }
}
