//! Which autopilot flies the vehicle, and its flight modes as MAVLink
//! carries them: `HEARTBEAT.custom_mode`, and the parameters of
//! `MAV_CMD_DO_SET_MODE` that select a mode.
//!
//! - **PX4** packs a main mode and a sub mode into `custom_mode`:
//!   `main << 16 | sub << 24` (`px4_custom_mode.h`). Mission is AUTO (4)
//!   with sub mode MISSION (4); OFFBOARD is main mode 6. `DO_SET_MODE` takes
//!   `param1 = MAV_MODE_FLAG_CUSTOM_MODE_ENABLED`, `param2` the main mode,
//!   `param3` the sub mode.
//! - **ArduPilot** numbers its modes per vehicle (`Copter::Mode::Number`,
//!   `Plane::Mode::Number`): Copter AUTO 3, GUIDED 4, LOITER 5; Plane AUTO
//!   10, LOITER 12, GUIDED 15. `DO_SET_MODE` takes `param1 =
//!   MAV_MODE_FLAG_CUSTOM_MODE_ENABLED` and `param2` the number.
//!
//! The companion flies its avoidance in [`FlightMode::Avoidance`]: PX4's
//! OFFBOARD, ArduPilot's GUIDED.

use mavlink::dialects::common::{MavAutopilot, MavType};
use wellclear_core::named::{Named, name_traits};
use wellclear_core::vehicle::VehicleModel;

/// `MAV_MODE_FLAG_CUSTOM_MODE_ENABLED`: `DO_SET_MODE`'s `param1` when the
/// mode is given by the autopilot's own numbers.
pub const CUSTOM_MODE_ENABLED: f32 = 1.0;

/// The autopilot firmware on the other end of the link.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum AutopilotKind {
    /// PX4 (`MAV_AUTOPILOT_PX4`).
    Px4,
    /// ArduPilot: Copter, Plane (`MAV_AUTOPILOT_ARDUPILOTMEGA`).
    ArduPilot,
}

impl Named for AutopilotKind {
    const KIND: &'static str = "autopilot";
    const ALL: &'static [Self] = &[Self::Px4, Self::ArduPilot];

    fn name(self) -> &'static str {
        match self {
            Self::Px4 => "px4",
            Self::ArduPilot => "ardupilot",
        }
    }

    fn index(self) -> usize {
        self as usize
    }
}

name_traits!(AutopilotKind);

impl AutopilotKind {
    /// The firmware a `HEARTBEAT` names, if it is one we fly with.
    ///
    /// ```
    /// use mavlink::dialects::common::MavAutopilot;
    /// use wellclear_mavlink::modes::AutopilotKind;
    /// assert_eq!(AutopilotKind::from_mav(MavAutopilot::MAV_AUTOPILOT_PX4), Some(AutopilotKind::Px4));
    /// assert_eq!(AutopilotKind::from_mav(MavAutopilot::MAV_AUTOPILOT_GENERIC), None);
    /// ```
    pub fn from_mav(autopilot: MavAutopilot) -> Option<Self> {
        match autopilot {
            MavAutopilot::MAV_AUTOPILOT_PX4 => Some(Self::Px4),
            MavAutopilot::MAV_AUTOPILOT_ARDUPILOTMEGA => Some(Self::ArduPilot),
            _ => None,
        }
    }

    /// The `HEARTBEAT.autopilot` value of this firmware.
    pub fn to_mav(self) -> MavAutopilot {
        match self {
            Self::Px4 => MavAutopilot::MAV_AUTOPILOT_PX4,
            Self::ArduPilot => MavAutopilot::MAV_AUTOPILOT_ARDUPILOTMEGA,
        }
    }
}

/// The vehicle model a `HEARTBEAT.type` describes: multirotors and
/// helicopters fly as [`VehicleModel::Multirotor`], aeroplanes as
/// [`VehicleModel::FixedWing`]; anything else (a ground station, a rover)
/// is none.
pub fn vehicle_of(mav_type: MavType) -> Option<VehicleModel> {
    use MavType::*;
    match mav_type {
        MAV_TYPE_QUADROTOR | MAV_TYPE_HEXAROTOR | MAV_TYPE_OCTOROTOR | MAV_TYPE_TRICOPTER
        | MAV_TYPE_COAXIAL | MAV_TYPE_HELICOPTER | MAV_TYPE_DODECAROTOR | MAV_TYPE_DECAROTOR => {
            Some(VehicleModel::Multirotor)
        }
        MAV_TYPE_FIXED_WING => Some(VehicleModel::FixedWing),
        _ => None,
    }
}

/// The `HEARTBEAT.type` a stand-in of `vehicle` reports.
pub fn mav_type_of(vehicle: VehicleModel) -> MavType {
    match vehicle {
        VehicleModel::FixedWing => MavType::MAV_TYPE_FIXED_WING,
        _ => MavType::MAV_TYPE_QUADROTOR,
    }
}

/// The flight modes the companion tells apart.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum FlightMode {
    /// Flying the uploaded mission (PX4 AUTO.MISSION, ArduPilot AUTO).
    Mission,
    /// Flying an onboard computer's set-points (PX4 OFFBOARD, ArduPilot
    /// GUIDED): where the companion avoids.
    Avoidance,
    /// Holding position or circling (PX4 AUTO.LOITER, ArduPilot LOITER).
    Hold,
    /// Taking off (PX4 AUTO.TAKEOFF, ArduPilot Plane TAKEOFF; Copter takes
    /// off in GUIDED or AUTO).
    Takeoff,
    /// Returning to launch (PX4 AUTO.RTL, ArduPilot RTL).
    ReturnToLaunch,
    /// Landing (PX4 AUTO.LAND, ArduPilot LAND).
    Land,
    /// A pilot's mode (PX4 POSCTL, ArduPilot Copter POSHOLD / Plane FBWA).
    Manual,
}

impl Named for FlightMode {
    const KIND: &'static str = "flight mode";
    const ALL: &'static [Self] = &[
        Self::Mission,
        Self::Avoidance,
        Self::Hold,
        Self::Takeoff,
        Self::ReturnToLaunch,
        Self::Land,
        Self::Manual,
    ];

    fn name(self) -> &'static str {
        match self {
            Self::Mission => "mission",
            Self::Avoidance => "avoidance",
            Self::Hold => "hold",
            Self::Takeoff => "takeoff",
            Self::ReturnToLaunch => "return-to-launch",
            Self::Land => "land",
            Self::Manual => "manual",
        }
    }

    fn index(self) -> usize {
        self as usize
    }
}

name_traits!(FlightMode);

/// PX4's main modes (`PX4_CUSTOM_MAIN_MODE_*`) and AUTO sub modes
/// (`PX4_CUSTOM_SUB_MODE_AUTO_*`).
mod px4 {
    pub const MAIN_POSCTL: u32 = 3;
    pub const MAIN_AUTO: u32 = 4;
    pub const MAIN_OFFBOARD: u32 = 6;
    pub const SUB_TAKEOFF: u32 = 2;
    pub const SUB_LOITER: u32 = 3;
    pub const SUB_MISSION: u32 = 4;
    pub const SUB_RTL: u32 = 5;
    pub const SUB_LAND: u32 = 6;

    pub fn pack(main: u32, sub: u32) -> u32 {
        (main << 16) | (sub << 24)
    }

    pub fn unpack(custom_mode: u32) -> (u32, u32) {
        ((custom_mode >> 16) & 0xff, (custom_mode >> 24) & 0xff)
    }
}

/// ArduPilot's mode numbers per vehicle: (mode, Copter's, Plane's).
const ARDUPILOT_MODES: [(FlightMode, u32, u32); 7] = [
    (FlightMode::Mission, 3, 10),
    (FlightMode::Avoidance, 4, 15),
    (FlightMode::Hold, 5, 12),
    (FlightMode::Takeoff, 4, 13),
    (FlightMode::ReturnToLaunch, 6, 11),
    (FlightMode::Land, 9, 20),
    (FlightMode::Manual, 16, 5),
];

/// The `custom_mode` of `mode` on `kind` flying `vehicle`.
///
/// ```
/// use wellclear_core::vehicle::VehicleModel;
/// use wellclear_mavlink::modes::{AutopilotKind, FlightMode, custom_mode};
/// // PX4 AUTO.MISSION: main mode 4, sub mode 4.
/// assert_eq!(custom_mode(AutopilotKind::Px4, VehicleModel::Multirotor, FlightMode::Mission), 0x0404_0000);
/// assert_eq!(custom_mode(AutopilotKind::ArduPilot, VehicleModel::FixedWing, FlightMode::Avoidance), 15);
/// ```
pub fn custom_mode(kind: AutopilotKind, vehicle: VehicleModel, mode: FlightMode) -> u32 {
    match kind {
        AutopilotKind::Px4 => match mode {
            FlightMode::Mission => px4::pack(px4::MAIN_AUTO, px4::SUB_MISSION),
            FlightMode::Avoidance => px4::pack(px4::MAIN_OFFBOARD, 0),
            FlightMode::Hold => px4::pack(px4::MAIN_AUTO, px4::SUB_LOITER),
            FlightMode::Takeoff => px4::pack(px4::MAIN_AUTO, px4::SUB_TAKEOFF),
            FlightMode::ReturnToLaunch => px4::pack(px4::MAIN_AUTO, px4::SUB_RTL),
            FlightMode::Land => px4::pack(px4::MAIN_AUTO, px4::SUB_LAND),
            FlightMode::Manual => px4::pack(px4::MAIN_POSCTL, 0),
        },
        AutopilotKind::ArduPilot => {
            let (_, copter, plane) = ARDUPILOT_MODES[mode.index()];
            if vehicle == VehicleModel::FixedWing {
                plane
            } else {
                copter
            }
        }
    }
}

/// The mode a `custom_mode` is, if it is one of [`FlightMode`]'s.
/// ArduPilot Copter's GUIDED is [`FlightMode::Avoidance`] (its take-off
/// shares the number).
///
/// ```
/// use wellclear_core::vehicle::VehicleModel;
/// use wellclear_mavlink::modes::{AutopilotKind, FlightMode, flight_mode};
/// assert_eq!(flight_mode(AutopilotKind::Px4, VehicleModel::Multirotor, 6 << 16), Some(FlightMode::Avoidance));
/// assert_eq!(flight_mode(AutopilotKind::ArduPilot, VehicleModel::Multirotor, 3), Some(FlightMode::Mission));
/// assert_eq!(flight_mode(AutopilotKind::ArduPilot, VehicleModel::Multirotor, 77), None);
/// ```
pub fn flight_mode(
    kind: AutopilotKind,
    vehicle: VehicleModel,
    custom_mode: u32,
) -> Option<FlightMode> {
    match kind {
        AutopilotKind::Px4 => {
            let (main, sub) = px4::unpack(custom_mode);
            match (main, sub) {
                (px4::MAIN_AUTO, px4::SUB_MISSION) => Some(FlightMode::Mission),
                (px4::MAIN_OFFBOARD, _) => Some(FlightMode::Avoidance),
                (px4::MAIN_AUTO, px4::SUB_LOITER) => Some(FlightMode::Hold),
                (px4::MAIN_AUTO, px4::SUB_TAKEOFF) => Some(FlightMode::Takeoff),
                (px4::MAIN_AUTO, px4::SUB_RTL) => Some(FlightMode::ReturnToLaunch),
                (px4::MAIN_AUTO, px4::SUB_LAND) => Some(FlightMode::Land),
                (px4::MAIN_POSCTL, _) => Some(FlightMode::Manual),
                _ => None,
            }
        }
        AutopilotKind::ArduPilot => FlightMode::ALL
            .iter()
            .copied()
            .find(|mode| self::custom_mode(kind, vehicle, *mode) == custom_mode),
    }
}

/// The autopilot's own name of a `custom_mode`, for messages and the log
/// (`AUTO.MISSION`, `OFFBOARD`, `GUIDED`, …; `custom 0x…` for others).
///
/// ```
/// use wellclear_core::vehicle::VehicleModel;
/// use wellclear_mavlink::modes::{AutopilotKind, mode_name};
/// assert_eq!(mode_name(AutopilotKind::Px4, VehicleModel::Multirotor, 0x0404_0000), "AUTO.MISSION");
/// assert_eq!(mode_name(AutopilotKind::ArduPilot, VehicleModel::FixedWing, 15), "GUIDED");
/// assert_eq!(mode_name(AutopilotKind::Px4, VehicleModel::Multirotor, 0x0102_0000), "custom 0x01020000");
/// ```
pub fn mode_name(kind: AutopilotKind, vehicle: VehicleModel, custom_mode: u32) -> String {
    let Some(mode) = flight_mode(kind, vehicle, custom_mode) else {
        return format!("custom {custom_mode:#010x}");
    };
    let name = match (kind, mode) {
        (AutopilotKind::Px4, FlightMode::Mission) => "AUTO.MISSION",
        (AutopilotKind::Px4, FlightMode::Avoidance) => "OFFBOARD",
        (AutopilotKind::Px4, FlightMode::Hold) => "AUTO.LOITER",
        (AutopilotKind::Px4, FlightMode::Takeoff) => "AUTO.TAKEOFF",
        (AutopilotKind::Px4, FlightMode::ReturnToLaunch) => "AUTO.RTL",
        (AutopilotKind::Px4, FlightMode::Land) => "AUTO.LAND",
        (AutopilotKind::Px4, FlightMode::Manual) => "POSCTL",
        (AutopilotKind::ArduPilot, FlightMode::Mission) => "AUTO",
        (AutopilotKind::ArduPilot, FlightMode::Avoidance) => "GUIDED",
        (AutopilotKind::ArduPilot, FlightMode::Hold) => "LOITER",
        (AutopilotKind::ArduPilot, FlightMode::Takeoff) => "TAKEOFF",
        (AutopilotKind::ArduPilot, FlightMode::ReturnToLaunch) => "RTL",
        (AutopilotKind::ArduPilot, FlightMode::Land) => "LAND",
        (AutopilotKind::ArduPilot, FlightMode::Manual) if vehicle == VehicleModel::FixedWing => {
            "FBWA"
        }
        (AutopilotKind::ArduPilot, FlightMode::Manual) => "POSHOLD",
    };
    name.to_owned()
}

/// `MAV_CMD_DO_SET_MODE`'s `param1`, `param2`, `param3` selecting
/// `custom_mode` on `kind`.
///
/// ```
/// use wellclear_mavlink::modes::{AutopilotKind, set_mode_params};
/// assert_eq!(set_mode_params(AutopilotKind::Px4, 0x0404_0000), [1.0, 4.0, 4.0]);
/// assert_eq!(set_mode_params(AutopilotKind::ArduPilot, 4), [1.0, 4.0, 0.0]);
/// ```
pub fn set_mode_params(kind: AutopilotKind, custom_mode: u32) -> [f32; 3] {
    match kind {
        AutopilotKind::Px4 => {
            let (main, sub) = px4::unpack(custom_mode);
            [CUSTOM_MODE_ENABLED, main as f32, sub as f32]
        }
        AutopilotKind::ArduPilot => [CUSTOM_MODE_ENABLED, custom_mode as f32, 0.0],
    }
}

/// The `custom_mode` a `MAV_CMD_DO_SET_MODE` asks `kind` for, if its
/// parameters are well formed (custom modes enabled, whole numbers in
/// range): the inverse of [`set_mode_params`].
///
/// ```
/// use wellclear_mavlink::modes::{AutopilotKind, mode_of_set_mode};
/// assert_eq!(mode_of_set_mode(AutopilotKind::Px4, [1.0, 6.0, 0.0]), Some(6 << 16));
/// assert_eq!(mode_of_set_mode(AutopilotKind::ArduPilot, [0.0, 4.0, 0.0]), None);
/// assert_eq!(mode_of_set_mode(AutopilotKind::ArduPilot, [1.0, f32::NAN, 0.0]), None);
/// ```
pub fn mode_of_set_mode(kind: AutopilotKind, params: [f32; 3]) -> Option<u32> {
    let whole = |value: f32, max: f32| -> Option<u32> {
        (value.fract() == 0.0 && (0.0..=max).contains(&value)).then_some(value as u32)
    };
    // param1 is a MAV_MODE_FLAG bit set: the custom-mode bit must be on.
    let flags = whole(params[0], 255.0)?;
    if flags & 1 == 0 {
        return None;
    }
    match kind {
        AutopilotKind::Px4 => Some(px4::pack(
            whole(params[1], 255.0)?,
            whole(params[2], 255.0)?,
        )),
        AutopilotKind::ArduPilot => whole(params[1], 255.0),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_mode_round_trips_through_custom_mode_and_set_mode() {
        for kind in AutopilotKind::ALL {
            for vehicle in [VehicleModel::Multirotor, VehicleModel::FixedWing] {
                for mode in FlightMode::ALL {
                    let custom = custom_mode(*kind, vehicle, *mode);
                    let back = flight_mode(*kind, vehicle, custom);
                    // Copter's take-off is GUIDED: it reads back as avoidance.
                    let expected = if *kind == AutopilotKind::ArduPilot
                        && vehicle == VehicleModel::Multirotor
                        && *mode == FlightMode::Takeoff
                    {
                        FlightMode::Avoidance
                    } else {
                        *mode
                    };
                    assert_eq!(back, Some(expected), "{kind} {vehicle} {mode}");
                    let params = set_mode_params(*kind, custom);
                    assert_eq!(mode_of_set_mode(*kind, params), Some(custom));
                }
            }
        }
    }

    #[test]
    fn names_parse_back() {
        assert_eq!(
            "ardupilot".parse::<AutopilotKind>(),
            Ok(AutopilotKind::ArduPilot)
        );
        assert!("auto".parse::<AutopilotKind>().is_err());
        assert_eq!(FlightMode::ReturnToLaunch.to_string(), "return-to-launch");
    }

    #[test]
    fn heartbeat_types_map_to_vehicles() {
        assert_eq!(
            vehicle_of(MavType::MAV_TYPE_HEXAROTOR),
            Some(VehicleModel::Multirotor)
        );
        assert_eq!(
            vehicle_of(MavType::MAV_TYPE_FIXED_WING),
            Some(VehicleModel::FixedWing)
        );
        assert_eq!(vehicle_of(MavType::MAV_TYPE_GCS), None);
        assert_eq!(
            vehicle_of(mav_type_of(VehicleModel::FixedWing)),
            Some(VehicleModel::FixedWing)
        );
    }
}
