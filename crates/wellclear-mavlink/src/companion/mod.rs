//! The companion computer's decisions: a pure state machine of the MAVLink
//! messages it is handed and the time it is told (no I/O, no clock, no
//! threads). [`crate::run`] owns the link and the clock, hands every
//! message received to [`Companion::handle`], calls [`Companion::tick`] at
//! the set-point rate (20 Hz) and sends what either puts in the outbox.
//!
//! What it does:
//!
//! - **The autopilot** (`state.rs`): the first `HEARTBEAT` of a vehicle
//!   (autopilot not `MAV_AUTOPILOT_INVALID`, a vehicle type, component 1)
//!   names the autopilot's system; its firmware ([`AutopilotKind`]), vehicle
//!   ([`VehicleModel`], unless [`CompanionOptions::vehicle`] says; a
//!   multirotor if the type is unknown), flight mode and arming follow its
//!   heartbeats. Everything else of another sender is counted
//!   ([`CompanionStatus::foreign_frames`]) and ignored, but `ADSB_VEHICLE`
//!   from a component of the autopilot's system (an ADS-B receiver). It
//!   asks for `LOCAL_POSITION_NED` and `GLOBAL_POSITION_INT` at 20 Hz and
//!   `ATTITUDE` at 10 Hz (`MAV_CMD_SET_MESSAGE_INTERVAL`, again every 5 s
//!   until the position comes at 10 Hz or faster), for
//!   `HOME_POSITION` every second until it has it, and downloads the
//!   current mission item (`MISSION_CURRENT` → `MISSION_REQUEST_INT` →
//!   `MISSION_ITEM_INT`) as the destination unless
//!   [`CompanionOptions::destination`] gives one. Commands sent to it are
//!   never obeyed (counted in [`CompanionStatus::commands_ignored`]).
//! - **The ownship** in the home position's local NED frame: position from
//!   `GLOBAL_POSITION_INT`, velocity from it or from `LOCAL_POSITION_NED`
//!   when that is fresher; older than [`STATE_STALE_S`] it is stale.
//! - **Traffic** (`sensing.rs`): `ADSB_VEHICLE` → [`crate::traffic`]'s
//!   checks and plausibility → the tracker of `wellclear run`'s ADS-B
//!   sensor; the planner sees the confirmed tracks predicted to the tick.
//! - **Planning** at each tick with the recommended options of `wellclear
//!   run` (protect ASTM F3442, steering by velocity, avoidance speed within
//!   the vehicle's limits, leg frame).
//! - **Control** (`control.rs`): when an intruder is critical, the autopilot
//!   flies its mission and the companion is not advising only, it takes
//!   over — PX4 multirotor: set-points streamed, then `DO_SET_MODE`
//!   OFFBOARD after [`OFFBOARD_STREAM_S`]; ArduPilot Copter: `DO_SET_MODE`
//!   GUIDED, then the set-points; fixed-wing: `DO_REPOSITION` to the
//!   aiming point — and gives the mission back once clear of every threat
//!   for [`RESUME_AFTER_CLEAR_S`] with the mission's own straight path to
//!   the destination free (not critical to the planner, every track out of
//!   the F3442 volume for 120 s).
//! - **Reports** (`reports.rs`): `COLLISION` once a second per threat,
//!   `STATUSTEXT` on take-over, resume, yield, an advisory, refusals and
//!   stale state (not on a lost link: then only the heartbeat goes out).
//! - **Failsafes**: stale ownship state stops the set-points; no autopilot
//!   heartbeat for [`LINK_LOST_S`] ends control and silences everything
//!   but the companion's own heartbeat; a mode changed by someone else
//!   while in control makes the companion yield, and it takes over again
//!   only once the autopilot is back in its mission (the pilot's decision);
//!   a refused mode change is retried at most 3 times, 2 s apart.
//!   Set-points are always finite and inside the vehicle's limits.
//! - **Decisions** (`log.rs`, keys in [`Decision`]): one JSON object per
//!   tick while a threat exists or while in control, and one per event.
//!
//! After the first ticks (buffers grown to the number of tracks), neither
//! `handle` nor `tick` allocates, but for the decision log's JSON values.

mod control;
mod log;
mod reports;
mod sensing;
mod state;
#[cfg(test)]
mod tests;
mod tick;

use mavlink::dialects::common::MavMessage;
use nalgebra::Point3;
use wellclear_core::enum_map::EnumMap;
use wellclear_core::geodetic::Geodetic;
use wellclear_core::named::{Named, name_traits};
use wellclear_core::planner::{PlanError, SequentialPlanner};
use wellclear_core::vehicle::VehicleModel;

use crate::modes::{AutopilotKind, FlightMode};
use crate::traffic::PerAdsbRejection;
use crate::wire::{Identity, Received};

/// Ownship state older than this is stale: set-points stop, s.
pub const STATE_STALE_S: f64 = 0.5;

/// No autopilot heartbeat for this long: the link is lost, s.
pub const LINK_LOST_S: f64 = 3.0;

/// Clear of every threat for this long, the mission is resumed, s.
pub const RESUME_AFTER_CLEAR_S: f64 = 3.0;

/// PX4 takes OFFBOARD only while set-points stream: they stream this long
/// before the mode is asked for, s.
pub const OFFBOARD_STREAM_S: f64 = 0.5;

/// A velocity set-point leads the planner's acceleration by this long: the
/// multirotor's velocity-loop response time (`MultirotorConfig`'s 0.67 s),
/// so that the velocity the autopilot flies to makes the commanded
/// acceleration, s.
pub const SETPOINT_LEAD_S: f64 = 0.67;

/// The farthest destination from home, m.
pub const MAX_DESTINATION_RANGE_M: f64 = 100_000.0;

/// The highest or lowest destination altitude, m.
pub const MAX_DESTINATION_ALTITUDE_M: f64 = 20_000.0;

/// Where the companion flies to when no mission item says.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Destination {
    /// A geodetic point (altitude AMSL, m).
    Geo(Geodetic),
    /// NED about the home position, m.
    Ned(Point3<f64>),
}

/// What a multirotor is flown with while the companion is in control.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum SetpointKind {
    /// Velocities (`type_mask` 3527): the velocity now plus the planned
    /// acceleration over [`SETPOINT_LEAD_S`], inside the speed and climb
    /// limits.
    #[default]
    Velocity,
    /// Accelerations (`type_mask` 3135): the planned acceleration inside
    /// the acceleration limits.
    Acceleration,
}

impl Named for SetpointKind {
    const KIND: &'static str = "setpoint";
    const ALL: &'static [Self] = &[Self::Velocity, Self::Acceleration];
    fn name(self) -> &'static str {
        match self {
            Self::Velocity => "velocity",
            Self::Acceleration => "acceleration",
        }
    }
    fn index(self) -> usize {
        self as usize
    }
}
name_traits!(SetpointKind);

/// How the companion runs.
#[derive(Clone, Debug, PartialEq)]
pub struct CompanionOptions {
    /// The autopilot's firmware; `None`: from its heartbeat (PX4 when the
    /// heartbeat names neither).
    pub autopilot: Option<AutopilotKind>,
    /// The vehicle's dynamics; `None`: from the heartbeat's type (a
    /// multirotor when unknown).
    pub vehicle: Option<VehicleModel>,
    /// Fly to this point instead of the current mission item.
    pub destination: Option<Destination>,
    /// Send `COLLISION` and `STATUSTEXT` only, never take over.
    pub advise_only: bool,
    /// The set-points a multirotor is flown with.
    pub setpoint: SetpointKind,
    /// The companion's own system and component ids.
    pub identity: Identity,
}

impl Default for CompanionOptions {
    /// Autopilot and vehicle from the heartbeat, the mission's destination,
    /// taking over with velocity set-points, as system 1 component 191
    /// (`MAV_COMP_ID_ONBOARD_COMPUTER`).
    fn default() -> Self {
        Self {
            autopilot: None,
            vehicle: None,
            destination: None,
            advise_only: false,
            setpoint: SetpointKind::Velocity,
            identity: Identity {
                system_id: 1,
                component_id: 191,
            },
        }
    }
}

/// Options the companion refuses, by field.
#[derive(Debug, thiserror::Error)]
#[error("{field}: {reason}")]
pub struct CompanionError {
    /// The option (`destination`, `vehicle`, `identity.system_id`, …).
    pub field: &'static str,
    /// Why.
    pub reason: String,
}

/// One line of the decision log: a JSON object per tick while a threat
/// exists or while in control (`"event": "tick"`), and one per event.
///
/// Every object has the keys
///
/// - `time_s`: companion time, s;
/// - `event`: `tick`, `mode` (a mode change seen), `takeover`, `resume`,
///   `yield`, `failsafe`, `command-ack`, `advisory` (a conflict while not
///   taking over) or `gave-up` (mode changes refused too often);
/// - `mode`: the autopilot's [`FlightMode`] name, or `null`;
/// - `in_control`: whether the companion flies the vehicle;
/// - `threats`: `[{icao, track_id, range_m, time_to_cpa_s,
///   horizontal_miss_m, vertical_miss_m, critical}]`, the closest approach
///   of each threatening track at constant velocities;
/// - `target`: the point steered to, `{ned_m: [n, e, d], track_id, lat_deg,
///   lon_deg, alt_m}` (`track_id` `null` for the destination), or `null`;
/// - `setpoint`: what was sent this tick, `{kind: velocity | acceleration
///   | reposition, ned: [n, e, d]}` (m/s, m/s², or the reposition point in
///   m), or `null`;
///
/// and by event: `from`, `to`, `autopilot_mode` (the autopilot's own name)
/// for `mode`; `to` for `yield`; `failsafe` ([`Failsafe`] name); `command`
/// (MAV_CMD id) and `result` (`accepted`, `denied`, …) for `command-ack`.
/// The state keys of an event are those of the last tick.
#[derive(Clone, Debug, PartialEq)]
pub struct Decision {
    /// Companion time, s.
    pub time_s: f64,
    /// The decision as a JSON object (keys above).
    pub json: serde_json::Value,
}

/// The companion's failsafes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Failsafe {
    /// The ownship state went stale while in control: set-points stopped.
    StateStale,
    /// The autopilot's heartbeat stopped: control ended, nothing but the
    /// companion's heartbeat is sent.
    LinkLost,
    /// Someone else changed the mode while the companion was in control:
    /// it yielded.
    ForeignModeChange,
    /// The autopilot refused a mode change or reposition.
    CommandRejected,
}

impl Named for Failsafe {
    const KIND: &'static str = "failsafe";
    const ALL: &'static [Self] = &[
        Self::StateStale,
        Self::LinkLost,
        Self::ForeignModeChange,
        Self::CommandRejected,
    ];
    fn name(self) -> &'static str {
        match self {
            Self::StateStale => "state-stale",
            Self::LinkLost => "link-lost",
            Self::ForeignModeChange => "foreign-mode-change",
            Self::CommandRejected => "command-rejected",
        }
    }
    fn index(self) -> usize {
        self as usize
    }
}
name_traits!(Failsafe);

/// A count per [`Failsafe`].
pub type PerFailsafe = EnumMap<Failsafe, u64, 4>;

/// What the companion knows and has done so far.
#[derive(Clone, Debug, Default, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct CompanionStatus {
    /// The autopilot's firmware, once its heartbeat came (or as told).
    pub autopilot: Option<AutopilotKind>,
    /// The vehicle's dynamics the planner flies with.
    pub vehicle: Option<VehicleModel>,
    /// The autopilot's flight mode, if one of [`FlightMode`]'s.
    pub mode: Option<FlightMode>,
    /// Whether the autopilot says it is armed.
    pub armed: bool,
    /// Whether `HOME_POSITION` has come (the working frame).
    pub home_known: bool,
    /// Whether the destination is known (given, or the mission item).
    pub destination_known: bool,
    /// Whether the companion flies the vehicle now.
    pub in_control: bool,
    /// Take-overs started.
    pub takeovers: u64,
    /// Missions resumed after a conflict.
    pub resumes: u64,
    /// Times control was yielded to a mode changed by someone else.
    pub yields: u64,
    /// Failsafes, by kind.
    pub failsafes: PerFailsafe,
    /// `SET_POSITION_TARGET_LOCAL_NED` sent.
    pub setpoints_sent: u64,
    /// `DO_REPOSITION` sent (fixed-wing).
    pub repositions_sent: u64,
    /// `COLLISION` sent.
    pub collisions_sent: u64,
    /// `STATUSTEXT` sent.
    pub statustexts_sent: u64,
    /// Mode commands (`DO_SET_MODE`) sent.
    pub mode_commands_sent: u64,
    /// `ADSB_VEHICLE` reports that reached the tracker.
    pub adsb_accepted: u64,
    /// `ADSB_VEHICLE` reports refused, by reason.
    pub adsb_rejected: PerAdsbRejection,
    /// `ADSB_VEHICLE` reports ignored because the home position (the
    /// working frame) was not known yet.
    pub adsb_before_home: u64,
    /// Frames of senders other than the autopilot, ignored.
    pub foreign_frames: u64,
    /// `COMMAND_LONG` / `COMMAND_INT` received: never obeyed.
    pub commands_ignored: u64,
    /// Ownship-state or home messages with a field out of range, ignored.
    pub state_rejected: u64,
    /// Planning steps that failed (no plan, no set-point that tick).
    pub plan_errors: u64,
    /// Confirmed tracks at the last tick.
    pub tracks_confirmed: u64,
    /// Least horizontal distance to a confirmed track so far, as the
    /// companion believes it (tracks against its ownship state), m.
    pub min_horizontal_separation_m: f64,
    /// The vertical distance at that least horizontal distance, m.
    pub min_vertical_separation_at_min_m: f64,
}

/// The companion computer (see the module's documentation). A clone
/// goes on from the same state (benchmarks, what-ifs).
#[derive(Clone, Debug)]
pub struct Companion {
    options: CompanionOptions,
    status: CompanionStatus,
    autopilot: state::Autopilot,
    ownship: state::Ownship,
    home: state::Home,
    mission: state::Mission,
    requests: state::Requests,
    sensing: sensing::Sensing,
    vehicle: VehicleModel,
    planner: SequentialPlanner,
    /// The same planner asked whether the mission's own path would be
    /// critical (before handing the vehicle back); its own, since a
    /// planner keeps its leg between steps.
    resume_probe: SequentialPlanner,
    limits: control::Limits,
    control: control::Control,
    reports: reports::Reports,
    log: log::Log,
    /// Where to fly without a destination: straight on, fixed when first
    /// needed.
    fallback_destination_ned_m: Option<Point3<f64>>,
    last_heartbeat_sent_s: Option<f64>,
}

impl Companion {
    /// A companion with `options`, checked: a destination not finite,
    /// farther than [`MAX_DESTINATION_RANGE_M`] from home or higher than
    /// [`MAX_DESTINATION_ALTITUDE_M`], the double integrator, or system id
    /// 0 are refused by field.
    ///
    /// ```
    /// use nalgebra::Point3;
    /// use wellclear_mavlink::companion::{Companion, CompanionOptions, Destination};
    /// assert!(Companion::try_new(CompanionOptions::default()).is_ok());
    /// let far = CompanionOptions {
    ///     destination: Some(Destination::Ned(Point3::new(150_000.0, 0.0, 0.0))),
    ///     ..CompanionOptions::default()
    /// };
    /// assert_eq!(Companion::try_new(far).unwrap_err().field, "destination");
    /// ```
    pub fn try_new(options: CompanionOptions) -> Result<Self, CompanionError> {
        check_options(&options)?;
        let vehicle = options.vehicle.unwrap_or(VehicleModel::Multirotor);
        let planner = control::planner_for(vehicle).map_err(planner_error)?;
        let sensing = sensing::Sensing::try_new().map_err(|reason| CompanionError {
            field: "tracker",
            reason,
        })?;
        let status = CompanionStatus {
            autopilot: options.autopilot,
            vehicle: Some(vehicle),
            destination_known: options.destination.is_some(),
            min_horizontal_separation_m: f64::INFINITY,
            min_vertical_separation_at_min_m: f64::INFINITY,
            ..CompanionStatus::default()
        };
        Ok(Self {
            status,
            autopilot: state::Autopilot::default(),
            ownship: state::Ownship::default(),
            home: state::Home::default(),
            mission: state::Mission::default(),
            requests: state::Requests::default(),
            sensing,
            vehicle,
            resume_probe: planner.clone(),
            planner,
            limits: control::Limits::of(vehicle),
            control: control::Control::default(),
            reports: reports::Reports::default(),
            log: log::Log::default(),
            fallback_destination_ned_m: None,
            last_heartbeat_sent_s: None,
            options,
        })
    }

    /// Handles one message received at `time_s`; what it answers goes to
    /// `outbox`.
    pub fn handle(&mut self, time_s: f64, received: &Received, outbox: &mut Vec<MavMessage>) {
        if !time_s.is_finite() {
            return;
        }
        self.dispatch(time_s, received, outbox);
        self.flush_log(time_s, false);
    }

    /// One tick at `time_s` (20 Hz): the companion's heartbeat, requests,
    /// planning, set-points, reports; what it sends goes to `outbox`.
    pub fn tick(&mut self, time_s: f64, outbox: &mut Vec<MavMessage>) {
        if !time_s.is_finite() {
            return;
        }
        self.step(time_s, outbox);
    }

    /// Moves the decisions made since the last call to `into`.
    pub fn take_decisions(&mut self, into: &mut Vec<Decision>) {
        into.append(&mut self.log.decisions);
    }

    /// What the companion knows and has done so far.
    pub fn status(&self) -> &CompanionStatus {
        &self.status
    }
}

fn planner_error(e: PlanError) -> CompanionError {
    CompanionError {
        field: "planner",
        reason: e.to_string(),
    }
}

fn check_options(options: &CompanionOptions) -> Result<(), CompanionError> {
    let bad = |field, reason: String| Err(CompanionError { field, reason });
    match options.destination {
        Some(Destination::Ned(p)) if !(p.coords.norm() <= MAX_DESTINATION_RANGE_M) => {
            return bad(
                "destination",
                format!(
                    "{}, {}, {} m: must be finite and within {MAX_DESTINATION_RANGE_M} m of home",
                    p.x, p.y, p.z
                ),
            );
        }
        Some(Destination::Geo(g)) if !(g.altitude_m().abs() <= MAX_DESTINATION_ALTITUDE_M) => {
            return bad(
                "destination",
                format!(
                    "altitude {} m: must be within ±{MAX_DESTINATION_ALTITUDE_M} m",
                    g.altitude_m()
                ),
            );
        }
        _ => {}
    }
    if options.vehicle == Some(VehicleModel::DoubleIntegrator) {
        return bad(
            "vehicle",
            "double-integrator: no autopilot flies it; expected multirotor or fixed-wing".into(),
        );
    }
    if options.identity.system_id == 0 || options.identity.component_id == 0 {
        return bad(
            "identity.system_id",
            "system and component ids must be 1 to 255 (0 is broadcast)".into(),
        );
    }
    Ok(())
}
