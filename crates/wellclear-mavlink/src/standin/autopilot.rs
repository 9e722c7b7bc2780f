//! The autopilot itself, a pure state machine over sim time: it is handed
//! frames and stepped, and answers in messages (no socket, no clock).

use mavlink::MavHeader;
use mavlink::dialects::common::{
    ATTITUDE_DATA, COMMAND_ACK_DATA, COMMAND_INT_DATA, COMMAND_LONG_DATA, GLOBAL_POSITION_INT_DATA,
    HEARTBEAT_DATA, HOME_POSITION_DATA, LOCAL_POSITION_NED_DATA, MISSION_ACK_DATA,
    MISSION_CURRENT_DATA, MISSION_ITEM_INT_DATA, MISSION_ITEM_REACHED_DATA,
    MISSION_REQUEST_INT_DATA, MavCmd, MavFrame, MavMessage, MavMissionResult, MavModeFlag,
    MavResult, MavState, SET_POSITION_TARGET_LOCAL_NED_DATA,
};
use nalgebra::{Point3, Vector2, Vector3};
use wellclear_core::OwnshipState;
use wellclear_core::geodetic::{Geodetic, LocalNed};
use wellclear_core::vehicle::{
    STANDARD_GRAVITY_MPS2, Vehicle, VehicleCommand, VehicleConfig, VehicleModel,
};

use super::report::{
    CommandRecord, FaultsSent, ModeCause, ModeChange, StandInReport, TextRecord, keep,
};
use super::{Faults, StandInError};
use crate::modes::{self, AutopilotKind, FlightMode};
use crate::wire::{PerRejection, Received};

/// The stand-in's MAVLink system id.
pub const SYSTEM_ID: u8 = 1;
/// The stand-in's component id (`MAV_COMP_ID_AUTOPILOT1`).
pub const COMPONENT_ID: u8 = 1;
/// Home latitude, deg (PX4 SITL's).
pub const HOME_LATITUDE_DEG: f64 = 47.397_742;
/// Home longitude, deg.
pub const HOME_LONGITUDE_DEG: f64 = 8.545_594;
/// Home altitude, m AMSL.
pub const HOME_ALTITUDE_M: f64 = 488.0;
/// The mission's altitude above home, m (also the start's).
pub const MISSION_ALTITUDE_M: f64 = 50.0;
/// The dynamics' step, s of sim time (50 Hz).
pub const STEP_S: f64 = 0.02;
/// PX4 `COM_OF_LOSS_T`: OFFBOARD without a set-point this long fails safe
/// to AUTO.LOITER, s.
pub const OFFBOARD_LOSS_TIMEOUT_S: f64 = 1.0;
/// PX4 switches to OFFBOARD only if a set-point came within this, s.
pub const OFFBOARD_ENTRY_WINDOW_S: f64 = 0.5;
/// ArduPilot `GUID_TIMEOUT`: a GUIDED velocity or acceleration is held this
/// long after the last set-point, then the vehicle stops, s.
pub const GUIDED_TIMEOUT_S: f64 = 3.0;

/// Stream rate until `SET_MESSAGE_INTERVAL`: 4 Hz.
const DEFAULT_INTERVAL_S: f64 = 0.25;
/// Fastest stream: one per step.
const MIN_INTERVAL_S: f64 = STEP_S;
/// Slowest stream accepted, s.
const MAX_INTERVAL_S: f64 = 60.0;
/// The mission's distance north, m: multirotor, fixed-wing.
const MISSION_NORTH_M: [f64; 2] = [2000.0, 3000.0];
/// Waypoint acceptance radius, m (PX4 `NAV_ACC_RAD`; a fixed-wing's is
/// wider).
const ACCEPTANCE_M: [f64; 2] = [3.0, 25.0];
/// A fixed-wing's loiter radius, m (PX4 `NAV_LOITER_RAD`).
const LOITER_RADIUS_M: f64 = 80.0;
/// A multirotor's braking deceleration towards a point, m/s².
const BRAKING_MPS2: f64 = 1.5;
/// A multirotor's horizontal position gain near its point, 1/s: the
/// velocity loop lags twice (the command's response and the acceleration's),
/// and a higher gain rings.
const POSITION_GAIN_PER_S: f64 = 0.5;
/// A fixed-wing turns towards its guidance velocity in this time, s.
const FIXED_WING_TURN_TIME_S: f64 = 1.0;
/// A fixed-wing corrects its speed in this time, s.
const FIXED_WING_SPEED_TIME_S: f64 = 2.0;
/// Vertical position gain, 1/s.
const VERTICAL_GAIN_PER_S: f64 = 0.5;
/// A multirotor lands at this rate, m/s.
const LANDING_RATE_MPS: f64 = 1.0;
/// Farthest reposition accepted from home, m.
const MAX_REPOSITION_M: f64 = 100_000.0;
/// No wind in the stand-in.
const STILL: Vector3<f64> = Vector3::new(0.0, 0.0, 0.0);

/// The stand-in's cruise speed of `model`, m/s: 10 for a multirotor
/// (ArduPilot's `WPNAV_SPEED`), 22 for a fixed-wing (ArduPilot SITL
/// plane's cruise), each inside the model's default limits.
///
/// ```
/// use wellclear_core::vehicle::VehicleModel;
/// use wellclear_mavlink::standin::cruise_speed_mps;
/// assert_eq!(cruise_speed_mps(VehicleModel::Multirotor), 10.0);
/// assert_eq!(cruise_speed_mps(VehicleModel::FixedWing), 22.0);
/// ```
pub fn cruise_speed_mps(model: VehicleModel) -> f64 {
    match model {
        VehicleModel::FixedWing => 22.0,
        _ => 10.0,
    }
}

/// A set-point the companion streams.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Setpoint {
    Velocity(Vector3<f64>),
    Acceleration(Vector3<f64>),
}

/// A stream of a state message.
#[derive(Clone, Copy, Debug)]
struct Stream {
    message_id: u32,
    interval_s: Option<f64>,
    next_s: f64,
}

/// What the autopilot logs for the report.
#[derive(Clone, Debug, Default)]
struct Log {
    modes: Vec<ModeChange>,
    commands: Vec<CommandRecord>,
    status_texts: Vec<TextRecord>,
    setpoints_received: u64,
    setpoints_ignored: u64,
    repositions_received: u64,
    companion_heartbeats: u64,
    collisions_received: u64,
    guided_timeouts: u64,
    max_speed_mps: f64,
    max_acceleration_mps2: f64,
    records_dropped: u64,
}

/// A PX4-like or ArduPilot-like autopilot flying wellclear's vehicle
/// dynamics: a pure function of the frames handed to it and of its steps.
///
/// - Modes change by `MAV_CMD_DO_SET_MODE` (parameters of
///   [`modes::set_mode_params`]), answered `COMMAND_ACK`: `ACCEPTED`, or
///   `DENIED` for an unknown mode (or with
///   [`Faults::deny_mode_changes`]).
/// - **PX4** switches to OFFBOARD only if a set-point came within
///   [`OFFBOARD_ENTRY_WINDOW_S`]; otherwise it answers
///   `MAV_RESULT_TEMPORARILY_REJECTED`, as PX4's commander answers a denied
///   mode transition. In OFFBOARD, no set-point for
///   [`OFFBOARD_LOSS_TIMEOUT_S`] (`COM_OF_LOSS_T`) fails safe to
///   AUTO.LOITER (cause `failsafe`). Set-points count as the offboard
///   signal in any mode; they are flown in OFFBOARD only.
/// - **ArduPilot** accepts GUIDED at any time and holds position in it
///   until a set-point comes; set-points outside GUIDED are ignored (as
///   Copter does). A velocity or acceleration is held for
///   [`GUIDED_TIMEOUT_S`] (`GUID_TIMEOUT`) after the last set-point, then
///   a multirotor's velocity target becomes zero (it stops) and a
///   fixed-wing loiters where it is (mode unchanged).
/// - `SET_POSITION_TARGET_LOCAL_NED` in `MAV_FRAME_LOCAL_NED` with type
///   mask velocity only (3527 or any mask using exactly vx, vy, vz) or
///   acceleration only (3135); velocities are clamped to the vehicle's
///   speed and climb limits (PX4's `MPC_XY_VEL_MAX`), NaN or other masks
///   ignored.
/// - `MAV_CMD_DO_REPOSITION` (`COMMAND_INT`, frames GLOBAL(_INT) or
///   GLOBAL_RELATIVE_ALT(_INT), z NaN keeps the altitude): with
///   `MAV_DO_REPOSITION_FLAGS_CHANGE_MODE` PX4 goes to AUTO.LOITER and
///   ArduPilot to GUIDED (cause `reposition`); without it, it is accepted
///   only in that mode. The vehicle flies to the point and holds there
///   (a fixed-wing orbits it at 80 m).
/// - `MAV_CMD_SET_MESSAGE_INTERVAL` for `ATTITUDE` (30),
///   `LOCAL_POSITION_NED` (32), `GLOBAL_POSITION_INT` (33): interval µs,
///   0 the default (4 Hz), -1 off, clamped to [20 ms, 60 s]; other ids
///   `DENIED`. `MAV_CMD_REQUEST_MESSAGE` sends `HOME_POSITION` (242) or
///   one of those three once. Other commands: `UNSUPPORTED`.
/// - The mission: `MISSION_CURRENT` at 1 Hz; `MISSION_REQUEST_INT` is
///   answered `MISSION_ITEM_INT` (a `NAV_WAYPOINT` in
///   `MAV_FRAME_GLOBAL_RELATIVE_ALT_INT`); PX4 numbers the waypoint 0,
///   ArduPilot 1 (its item 0 is home, in `MAV_FRAME_GLOBAL_INT`). Another
///   sequence is answered `MISSION_ACK` `MAV_MISSION_INVALID_SEQUENCE`.
///   The vehicle flies the straight 3D line from where it is to the
///   waypoint at its cruise speed (climbing or descending no faster than
///   its altitude controller) and holds there, still in Mission, sending
///   `MISSION_ITEM_REACHED` once.
/// - Hold (and Manual, Takeoff): a multirotor stops and hovers, a
///   fixed-wing orbits where it entered; Return to launch flies home at
///   50 m; Land descends (a multirotor) at 1 m/s.
#[derive(Clone, Debug)]
pub struct Autopilot {
    kind: AutopilotKind,
    model: VehicleModel,
    config: VehicleConfig,
    vehicle: Vehicle,
    frame: LocalNed,
    cruise_mps: f64,
    time_s: f64,
    mode: FlightMode,
    faults: Faults,
    pilot_done: bool,
    waypoint: Geodetic,
    waypoint_ned_m: Point3<f64>,
    waypoint_reached: bool,
    reached_unsent: bool,
    hold_ned_m: Point3<f64>,
    reposition_ned_m: Option<Point3<f64>>,
    setpoint: Option<Setpoint>,
    last_setpoint_s: Option<f64>,
    acceleration_mps2: Vector3<f64>,
    yaw_rad: f64,
    streams: [Stream; 3],
    next_heartbeat_s: f64,
    next_mission_current_s: f64,
    log: Log,
}

impl Autopilot {
    /// The autopilot `kind` flying a `model` airborne in Mission at the
    /// start of its leg (see the module docs), with the autopilot's part of
    /// `faults` (pilot mode, denied mode changes, state stopping).
    ///
    /// # Errors
    /// [`StandInError::Options`] for the double integrator, which is no
    /// aircraft.
    pub fn new(
        kind: AutopilotKind,
        model: VehicleModel,
        faults: &Faults,
    ) -> Result<Self, StandInError> {
        let options = |reason: String| StandInError::Options {
            field: "vehicle",
            reason,
        };
        if model == VehicleModel::DoubleIntegrator {
            return Err(options(
                "the stand-in flies a multirotor or a fixed-wing".to_owned(),
            ));
        }
        let home =
            Geodetic::try_from_degrees(HOME_LATITUDE_DEG, HOME_LONGITUDE_DEG, HOME_ALTITUDE_M)
                .map_err(|e| options(e.to_string()))?;
        let frame = LocalNed::new(home);
        let fixed = usize::from(model == VehicleModel::FixedWing);
        // The waypoint as the mission item carries it (1e-7 deg): the
        // companion's frame then puts it exactly where the stand-in does.
        let north = frame
            .try_geodetic_from_ned(&Point3::new(MISSION_NORTH_M[fixed], 0.0, 0.0))
            .map_err(|e| options(e.to_string()))?;
        let waypoint = Geodetic::try_from_degrees(
            quantized_deg(north.latitude_rad().to_degrees()),
            quantized_deg(north.longitude_rad().to_degrees()),
            HOME_ALTITUDE_M + MISSION_ALTITUDE_M,
        )
        .map_err(|e| options(e.to_string()))?;
        let waypoint_ned_m = frame.ned_from_geodetic(&waypoint);
        let config = VehicleConfig::default_of(model);
        let cruise_mps = cruise_speed_mps(model);
        let start = OwnshipState::new(
            Point3::new(0.0, 0.0, waypoint_ned_m.z),
            Vector3::new(cruise_mps, 0.0, 0.0),
        );
        let vehicle =
            Vehicle::try_new(&config, &start, &STILL).map_err(|e| options(e.to_string()))?;
        let stream = |message_id| Stream {
            message_id,
            interval_s: Some(DEFAULT_INTERVAL_S),
            next_s: 0.0,
        };
        let mut log = Log::default();
        log.modes.push(ModeChange {
            time_s: 0.0,
            mode: FlightMode::Mission,
            cause: ModeCause::Start,
        });
        Ok(Self {
            kind,
            model,
            config,
            vehicle,
            frame,
            cruise_mps,
            time_s: 0.0,
            mode: FlightMode::Mission,
            faults: *faults,
            pilot_done: false,
            waypoint,
            waypoint_ned_m,
            waypoint_reached: false,
            reached_unsent: false,
            hold_ned_m: start.position_ned_m,
            reposition_ned_m: None,
            setpoint: None,
            last_setpoint_s: None,
            acceleration_mps2: Vector3::zeros(),
            yaw_rad: 0.0,
            streams: [stream(30), stream(32), stream(33)],
            next_heartbeat_s: 0.0,
            next_mission_current_s: 0.0,
            log,
        })
    }

    /// Sim time, s.
    pub fn time_s(&self) -> f64 {
        self.time_s
    }

    /// The flight mode.
    pub fn mode(&self) -> FlightMode {
        self.mode
    }

    /// The `HEARTBEAT.custom_mode` of the mode.
    pub fn custom_mode(&self) -> u32 {
        modes::custom_mode(self.kind, self.model, self.mode)
    }

    /// Position and velocity, NED about home.
    pub fn ownship(&self) -> OwnshipState {
        self.vehicle.ownship(&STILL)
    }

    /// The NED frame about home.
    pub fn frame(&self) -> &LocalNed {
        &self.frame
    }

    /// The mission's waypoint, NED about home, m.
    pub fn waypoint_ned_m(&self) -> Point3<f64> {
        self.waypoint_ned_m
    }

    /// Whether the waypoint has been reached.
    pub fn waypoint_reached(&self) -> bool {
        self.waypoint_reached
    }

    /// The report's part the autopilot knows (separations, counts of the
    /// link and faults are the stand-in's).
    pub fn report(&self) -> StandInReport {
        let p = self.ownship().position_ned_m;
        StandInReport {
            time_s: self.time_s,
            modes: self.log.modes.clone(),
            commands: self.log.commands.clone(),
            setpoints_received: self.log.setpoints_received,
            setpoints_ignored: self.log.setpoints_ignored,
            repositions_received: self.log.repositions_received,
            companion_heartbeats: self.log.companion_heartbeats,
            collisions_received: self.log.collisions_received,
            status_texts: self.log.status_texts.clone(),
            frames_rejected: PerRejection::default(),
            min_horizontal_separation_m: f64::INFINITY,
            min_vertical_separation_at_min_m: f64::INFINITY,
            loss_of_well_clear_f3442: false,
            nmac: false,
            intruders: Vec::new(),
            waypoint_reached: self.waypoint_reached,
            final_mode: self.mode,
            final_position_ned_m: [p.x, p.y, p.z],
            setpoints_after_vanish: 0,
            frames_after_vanish: 0,
            guided_timeouts: self.log.guided_timeouts,
            max_speed_mps: self.log.max_speed_mps,
            max_acceleration_mps2: self.log.max_acceleration_mps2,
            faults_sent: FaultsSent::default(),
            frames_sent: 0,
            frames_unsent: 0,
            records_dropped: self.log.records_dropped,
        }
    }

    /// One step of [`STEP_S`]: the pilot's and the failsafes' mode changes
    /// due, then the dynamics under the mode's guidance.
    pub fn step(&mut self) {
        self.events();
        let command = self.guidance();
        let acceleration = self.vehicle.step(&command, &STILL, STEP_S);
        self.time_s += STEP_S;
        let own = self.ownship();
        if acceleration.iter().all(|a| a.is_finite()) {
            self.acceleration_mps2 = acceleration;
            self.log.max_acceleration_mps2 =
                self.log.max_acceleration_mps2.max(acceleration.norm());
        }
        let speed = own.velocity_ned_mps.norm();
        self.log.max_speed_mps = self.log.max_speed_mps.max(speed);
        if own.velocity_ned_mps.xy().norm() > 0.5 {
            self.yaw_rad = own.velocity_ned_mps.y.atan2(own.velocity_ned_mps.x);
        }
        let fixed = usize::from(self.model == VehicleModel::FixedWing);
        let to_waypoint = self.waypoint_ned_m - own.position_ned_m;
        if self.mode == FlightMode::Mission
            && !self.waypoint_reached
            && to_waypoint.xy().norm() <= ACCEPTANCE_M[fixed]
        {
            self.waypoint_reached = true;
            self.reached_unsent = true;
        }
    }

    /// The pilot's mode change and the failsafes due now.
    fn events(&mut self) {
        if let Some((at_s, mode)) = self.faults.pilot_mode_at_s
            && !self.pilot_done
            && self.time_s >= at_s
        {
            self.pilot_done = true;
            self.set_mode(mode, ModeCause::Pilot);
        }
        if self.mode != FlightMode::Avoidance {
            return;
        }
        match self.kind {
            AutopilotKind::Px4 => {
                if !self.offboard_signal(OFFBOARD_LOSS_TIMEOUT_S) {
                    self.set_mode(FlightMode::Hold, ModeCause::Failsafe);
                }
            }
            AutopilotKind::ArduPilot => {
                let late = self
                    .last_setpoint_s
                    .is_some_and(|t| self.time_s - t > GUIDED_TIMEOUT_S);
                if self.setpoint.is_some() && late {
                    // Copter zeroes its velocity target; a plane cannot
                    // stop, it loiters where it is.
                    self.setpoint = (self.model != VehicleModel::FixedWing)
                        .then_some(Setpoint::Velocity(Vector3::zeros()));
                    self.last_setpoint_s = None;
                    self.hold_ned_m = self.stopping_point();
                    self.log.guided_timeouts += 1;
                }
            }
        }
    }

    /// Whether a set-point came within `window_s`.
    fn offboard_signal(&self, window_s: f64) -> bool {
        self.last_setpoint_s
            .is_some_and(|t| self.time_s - t <= window_s + 1e-9)
    }

    /// Where a multirotor comes to rest braking now; a fixed-wing's
    /// position (it orbits there).
    fn stopping_point(&self) -> Point3<f64> {
        let own = self.ownship();
        if self.model == VehicleModel::FixedWing {
            return own.position_ned_m;
        }
        let v = own.velocity_ned_mps.xy();
        let braking = v * (v.norm() / (2.0 * BRAKING_MPS2));
        Point3::new(
            own.position_ned_m.x + braking.x,
            own.position_ned_m.y + braking.y,
            own.position_ned_m.z,
        )
    }

    /// Changes the mode (nothing if it is the mode already).
    fn set_mode(&mut self, mode: FlightMode, cause: ModeCause) {
        if mode == self.mode {
            return;
        }
        self.mode = mode;
        self.reposition_ned_m = None;
        self.hold_ned_m = self.stopping_point();
        if self.kind == AutopilotKind::ArduPilot {
            // A fresh GUIDED holds until told otherwise.
            self.setpoint = None;
        }
        let change = ModeChange {
            time_s: self.time_s,
            mode,
            cause,
        };
        keep(&mut self.log.modes, change, &mut self.log.records_dropped);
    }

    /// The vehicle command of the mode now.
    fn guidance(&self) -> VehicleCommand {
        let own = self.ownship();
        match self.mode {
            FlightMode::Mission => {
                let wp = self.waypoint_ned_m;
                if self.waypoint_reached {
                    self.hold_at(&own, &wp)
                } else {
                    self.fly_to(&own, &wp)
                }
            }
            FlightMode::Avoidance => match self.setpoint {
                Some(Setpoint::Velocity(v)) => VehicleCommand::Velocity(v),
                Some(Setpoint::Acceleration(a)) => VehicleCommand::Acceleration(a),
                None => self.hold_or_go(&own),
            },
            FlightMode::ReturnToLaunch => {
                let home = Point3::new(0.0, 0.0, self.waypoint_ned_m.z);
                self.hold_at(&own, &home)
            }
            FlightMode::Land if self.model != VehicleModel::FixedWing => {
                let at = self.hold_ned_m;
                let VehicleCommand::Velocity(mut v) = self.fly_to(&own, &at) else {
                    return VehicleCommand::Velocity(Vector3::zeros());
                };
                v.z = if own.position_ned_m.z < 0.0 {
                    LANDING_RATE_MPS
                } else {
                    0.0
                };
                VehicleCommand::Velocity(v)
            }
            _ => self.hold_or_go(&own),
        }
    }

    /// To the reposition point if there is one, else holding.
    fn hold_or_go(&self, own: &OwnshipState) -> VehicleCommand {
        match self.reposition_ned_m {
            Some(target) => self.hold_at(own, &target),
            None => self.hold_at(own, &self.hold_ned_m),
        }
    }

    fn vertical_rate_mps(&self, own: &OwnshipState, target_z_m: f64) -> f64 {
        let (climb, descent) = self.config.vertical_rate_limits().map_or((1.0, 1.0), |l| {
            (l.max_climb_rate_mps, l.max_descent_rate_mps)
        });
        ((target_z_m - own.position_ned_m.z) * VERTICAL_GAIN_PER_S).clamp(-climb, descent)
    }

    /// Flies to `target` along the straight 3D line from here to it, the
    /// climb or descent never faster than the altitude controller's: a
    /// multirotor braking to stop on it, a fixed-wing at cruise speed
    /// (and on: [`Self::hold_at`] rounds a point).
    fn fly_to(&self, own: &OwnshipState, target: &Point3<f64>) -> VehicleCommand {
        let to_3d = target - own.position_ned_m;
        let to: Vector2<f64> = to_3d.xy();
        let distance = to.norm();
        // Along the straight 3D line to the target, as PX4's and
        // ArduPilot's missions fly, never faster than the altitude
        // controller (which alone would dive or climb first).
        let vz_hold = self.vertical_rate_mps(own, target.z);
        let distance_3d = to_3d.norm();
        let vz_line = if distance_3d > 1e-9 {
            to_3d.z / distance_3d * self.cruise_mps
        } else {
            0.0
        };
        let vz = if vz_line.abs() < vz_hold.abs() {
            vz_line
        } else {
            vz_hold
        };
        if self.model == VehicleModel::FixedWing {
            let speed = (self.cruise_mps.powi(2) - vz * vz).max(0.0).sqrt();
            // Right over the point there is no direction to it: straight on.
            let direction = if distance > 1e-9 {
                to / distance
            } else {
                own.velocity_ned_mps
                    .xy()
                    .try_normalize(1e-9)
                    .unwrap_or(Vector2::x())
            };
            let v = direction * speed;
            return self.fixed_wing_command(own, &Vector3::new(v.x, v.y, vz));
        }
        let speed = self
            .cruise_mps
            .min((2.0 * BRAKING_MPS2 * distance).sqrt())
            .min(POSITION_GAIN_PER_S * distance);
        let v = if distance > 1e-9 {
            to / distance * speed
        } else {
            Vector2::zeros()
        };
        VehicleCommand::Velocity(Vector3::new(v.x, v.y, vz))
    }

    /// Holds at `center`: a multirotor on it, a fixed-wing orbiting it.
    fn hold_at(&self, own: &OwnshipState, center: &Point3<f64>) -> VehicleCommand {
        if self.model == VehicleModel::FixedWing {
            self.orbit(own, center)
        } else {
            self.fly_to(own, center)
        }
    }

    /// A fixed-wing's clockwise orbit of [`LOITER_RADIUS_M`] about
    /// `center`, at cruise speed.
    fn orbit(&self, own: &OwnshipState, center: &Point3<f64>) -> VehicleCommand {
        let r: Vector2<f64> = (own.position_ned_m - center).xy();
        let d = r.norm();
        let vz = self.vertical_rate_mps(own, center.z);
        let speed = (self.cruise_mps.powi(2) - vz * vz).max(0.0).sqrt();
        let direction = if d < 1e-6 {
            own.velocity_ned_mps.xy()
        } else {
            let out = r / d;
            // Clockwise seen from above: north → east.
            let tangent = Vector2::new(-out.y, out.x);
            let error = ((d - LOITER_RADIUS_M) / LOITER_RADIUS_M * 2.0).clamp(-1.0, 3.0);
            tangent - out * error
        };
        let n = direction.norm();
        let v = if n > 1e-9 {
            direction / n * speed
        } else {
            Vector2::new(speed, 0.0)
        };
        self.fixed_wing_command(own, &Vector3::new(v.x, v.y, vz))
    }

    /// A fixed-wing's guidance to `velocity`: the turn towards it as an
    /// acceleration across the path (the wing's own velocity response, 5 s,
    /// is too slow to hold an orbit), the speed held along it.
    fn fixed_wing_command(&self, own: &OwnshipState, velocity: &Vector3<f64>) -> VehicleCommand {
        let v = own.velocity_ned_mps;
        let speed = v.norm();
        if speed < 1e-6 {
            return VehicleCommand::Velocity(*velocity);
        }
        let along = v / speed;
        let turn = (velocity - v) / FIXED_WING_TURN_TIME_S;
        let across = turn - along * turn.dot(&along);
        let speed_up = (self.cruise_mps - speed) / FIXED_WING_SPEED_TIME_S;
        VehicleCommand::Acceleration(across + along * speed_up)
    }

    /// Handles one frame, answering in `out`.
    pub fn handle(&mut self, received: &Received, out: &mut Vec<MavMessage>) {
        let header = &received.header;
        if header.system_id == u32::from(SYSTEM_ID) && header.component_id == COMPONENT_ID {
            return;
        }
        match &received.message {
            MavMessage::HEARTBEAT(_) => self.log.companion_heartbeats += 1,
            MavMessage::COLLISION(_) => self.log.collisions_received += 1,
            MavMessage::STATUSTEXT(d) => {
                let end = d.text.iter().position(|b| *b == 0).unwrap_or(d.text.len());
                let text = TextRecord {
                    time_s: self.time_s,
                    severity: d.severity as u8,
                    text: String::from_utf8_lossy(&d.text[..end]).into_owned(),
                };
                keep(
                    &mut self.log.status_texts,
                    text,
                    &mut self.log.records_dropped,
                );
            }
            MavMessage::COMMAND_LONG(d) if addressed(d.target_system, d.target_component) => {
                self.command_long(d, out);
            }
            MavMessage::COMMAND_INT(d) if addressed(d.target_system, d.target_component) => {
                self.command_int(d, out);
            }
            MavMessage::SET_POSITION_TARGET_LOCAL_NED(d)
                if addressed(d.target_system, d.target_component) =>
            {
                self.take_setpoint(d);
            }
            MavMessage::MISSION_REQUEST_INT(d)
                if addressed(d.target_system, d.target_component) =>
            {
                self.mission_item(d, header, out);
            }
            _ => {}
        }
    }

    fn command_long(&mut self, d: &COMMAND_LONG_DATA, out: &mut Vec<MavMessage>) {
        let params = [d.param1, d.param2, d.param3];
        let (result, reply) = match d.command {
            MavCmd::MAV_CMD_DO_SET_MODE => (self.set_mode_command(params), None),
            MavCmd::MAV_CMD_SET_MESSAGE_INTERVAL => (self.set_interval(d.param1, d.param2), None),
            MavCmd::MAV_CMD_REQUEST_MESSAGE => self.request_message(d.param1),
            _ => (MavResult::MAV_RESULT_UNSUPPORTED, None),
        };
        self.acknowledge(d.command, result, out);
        out.extend(reply);
    }

    fn command_int(&mut self, d: &COMMAND_INT_DATA, out: &mut Vec<MavMessage>) {
        let result = match d.command {
            MavCmd::MAV_CMD_DO_REPOSITION => self.reposition(d),
            MavCmd::MAV_CMD_DO_SET_MODE => self.set_mode_command([d.param1, d.param2, d.param3]),
            _ => MavResult::MAV_RESULT_UNSUPPORTED,
        };
        self.acknowledge(d.command, result, out);
    }

    fn acknowledge(&mut self, command: MavCmd, result: MavResult, out: &mut Vec<MavMessage>) {
        out.push(MavMessage::COMMAND_ACK(COMMAND_ACK_DATA {
            command,
            result,
        }));
        let record = CommandRecord {
            time_s: self.time_s,
            command: command as u16,
            result,
        };
        keep(
            &mut self.log.commands,
            record,
            &mut self.log.records_dropped,
        );
    }

    fn set_mode_command(&mut self, params: [f32; 3]) -> MavResult {
        let mode = modes::mode_of_set_mode(self.kind, params)
            .and_then(|custom| modes::flight_mode(self.kind, self.model, custom));
        let Some(mode) = mode else {
            return MavResult::MAV_RESULT_DENIED;
        };
        if self.faults.deny_mode_changes {
            return MavResult::MAV_RESULT_DENIED;
        }
        if mode == FlightMode::Avoidance
            && self.kind == AutopilotKind::Px4
            && self.mode != FlightMode::Avoidance
            && !self.offboard_signal(OFFBOARD_ENTRY_WINDOW_S)
        {
            return MavResult::MAV_RESULT_TEMPORARILY_REJECTED;
        }
        self.set_mode(mode, ModeCause::Command);
        MavResult::MAV_RESULT_ACCEPTED
    }

    fn set_interval(&mut self, id: f32, interval_us: f32) -> MavResult {
        let Some(stream) = self
            .streams
            .iter_mut()
            .find(|s| id.fract() == 0.0 && s.message_id as f32 == id)
        else {
            return MavResult::MAV_RESULT_DENIED;
        };
        let interval_s = match interval_us {
            -1.0 => None,
            0.0 => Some(DEFAULT_INTERVAL_S),
            x if x > 0.0 && x.is_finite() => {
                Some((f64::from(x) * 1e-6).clamp(MIN_INTERVAL_S, MAX_INTERVAL_S))
            }
            _ => return MavResult::MAV_RESULT_DENIED,
        };
        stream.interval_s = interval_s;
        stream.next_s = self.time_s;
        MavResult::MAV_RESULT_ACCEPTED
    }

    fn request_message(&self, id: f32) -> (MavResult, Option<MavMessage>) {
        let message = match id {
            242.0 => Some(self.home_position()),
            30.0 => Some(self.attitude()),
            32.0 => Some(self.local_position()),
            33.0 => self.global_position(),
            _ => None,
        };
        match message {
            Some(m) => (MavResult::MAV_RESULT_ACCEPTED, Some(m)),
            None => (MavResult::MAV_RESULT_DENIED, None),
        }
    }

    fn reposition(&mut self, d: &COMMAND_INT_DATA) -> MavResult {
        self.log.repositions_received += 1;
        let Some(target) = self.reposition_target(d) else {
            return MavResult::MAV_RESULT_DENIED;
        };
        let mode = match self.kind {
            AutopilotKind::Px4 => FlightMode::Hold,
            AutopilotKind::ArduPilot => FlightMode::Avoidance,
        };
        let change_mode = d.param2.is_finite() && d.param2 >= 1.0 && (d.param2 as u32) & 1 == 1;
        if self.mode != mode {
            if !change_mode || self.faults.deny_mode_changes {
                return MavResult::MAV_RESULT_DENIED;
            }
            self.set_mode(mode, ModeCause::Reposition);
        }
        self.reposition_ned_m = Some(target);
        MavResult::MAV_RESULT_ACCEPTED
    }

    /// The point of a `DO_REPOSITION`, NED, if it is one.
    // The `_INT` frames are deprecated synonyms that PX4 and ArduPilot
    // still send and expect.
    #[allow(deprecated)]
    fn reposition_target(&self, d: &COMMAND_INT_DATA) -> Option<Point3<f64>> {
        let relative = match d.frame {
            MavFrame::MAV_FRAME_GLOBAL | MavFrame::MAV_FRAME_GLOBAL_INT => false,
            MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT
            | MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT_INT => true,
            _ => return None,
        };
        let own = self.ownship();
        let altitude_m = if d.z.is_nan() {
            HOME_ALTITUDE_M - own.position_ned_m.z
        } else if d.z.is_finite() {
            f64::from(d.z) + if relative { HOME_ALTITUDE_M } else { 0.0 }
        } else {
            return None;
        };
        let point =
            Geodetic::try_from_degrees(f64::from(d.x) * 1e-7, f64::from(d.y) * 1e-7, altitude_m)
                .ok()?;
        let ned = self.frame.ned_from_geodetic(&point);
        (ned.coords.norm() <= MAX_REPOSITION_M).then_some(ned)
    }

    fn take_setpoint(&mut self, d: &SET_POSITION_TARGET_LOCAL_NED_DATA) {
        let setpoint = setpoint_of(d).map(|s| self.limited(s));
        let guided = self.kind == AutopilotKind::Px4 || self.mode == FlightMode::Avoidance;
        match setpoint {
            Some(s) if guided => {
                self.setpoint = Some(s);
                self.last_setpoint_s = Some(self.time_s);
                self.log.setpoints_received += 1;
            }
            _ => self.log.setpoints_ignored += 1,
        }
    }

    /// `setpoint` inside the vehicle's speed, climb and acceleration
    /// limits.
    fn limited(&self, setpoint: Setpoint) -> Setpoint {
        match setpoint {
            Setpoint::Velocity(v) => {
                let max = self
                    .config
                    .speed_limits()
                    .map_or(self.cruise_mps, |l| l.max_speed_mps);
                let h = v.xy();
                let h = if h.norm() > max {
                    h * (max / h.norm())
                } else {
                    h
                };
                let (climb, descent) = self.config.vertical_rate_limits().map_or((1.0, 1.0), |l| {
                    (l.max_climb_rate_mps, l.max_descent_rate_mps)
                });
                Setpoint::Velocity(Vector3::new(h.x, h.y, v.z.clamp(-climb, descent)))
            }
            Setpoint::Acceleration(a) => {
                let max = self
                    .config
                    .lateral_limits()
                    .map_or(5.0, |l| l.max_acceleration_mps2);
                let a = if a.norm() > max {
                    a * (max / a.norm())
                } else {
                    a
                };
                Setpoint::Acceleration(a)
            }
        }
    }

    // MAV_FRAME_GLOBAL_RELATIVE_ALT_INT is what PX4 and ArduPilot send.
    #[allow(deprecated)]
    fn mission_item(
        &self,
        d: &MISSION_REQUEST_INT_DATA,
        header: &MavHeader,
        out: &mut Vec<MavMessage>,
    ) {
        let target_system = u8::try_from(header.system_id).unwrap_or(0);
        let target_component = header.component_id;
        let waypoint_seq = self.mission_seq();
        let (point, frame, z) = if d.seq == waypoint_seq {
            (
                self.waypoint,
                MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
                MISSION_ALTITUDE_M as f32,
            )
        } else if d.seq == 0 && self.kind == AutopilotKind::ArduPilot {
            (
                self.frame.origin(),
                MavFrame::MAV_FRAME_GLOBAL_INT,
                HOME_ALTITUDE_M as f32,
            )
        } else {
            out.push(MavMessage::MISSION_ACK(MISSION_ACK_DATA {
                target_system,
                target_component,
                mavtype: MavMissionResult::MAV_MISSION_INVALID_SEQUENCE,
            }));
            return;
        };
        let fixed = usize::from(self.model == VehicleModel::FixedWing);
        out.push(MavMessage::MISSION_ITEM_INT(MISSION_ITEM_INT_DATA {
            param1: 0.0,
            param2: ACCEPTANCE_M[fixed] as f32,
            param3: 0.0,
            param4: f32::NAN,
            x: e7(point.latitude_rad().to_degrees()),
            y: e7(point.longitude_rad().to_degrees()),
            z,
            seq: d.seq,
            command: MavCmd::MAV_CMD_NAV_WAYPOINT,
            target_system,
            target_component,
            frame,
            current: u8::from(d.seq == waypoint_seq),
            autocontinue: 1,
        }));
    }

    /// The waypoint's sequence number: PX4 counts from 0, ArduPilot's item
    /// 0 is home.
    fn mission_seq(&self) -> u16 {
        match self.kind {
            AutopilotKind::Px4 => 0,
            AutopilotKind::ArduPilot => 1,
        }
    }

    /// Appends the messages due now: heartbeat, mission, state streams.
    pub fn emit(&mut self, out: &mut Vec<MavMessage>) {
        if self.time_s >= self.next_heartbeat_s - 1e-9 {
            self.next_heartbeat_s += 1.0;
            out.push(self.heartbeat());
        }
        if self.time_s >= self.next_mission_current_s - 1e-9 {
            self.next_mission_current_s += 1.0;
            out.push(MavMessage::MISSION_CURRENT(MISSION_CURRENT_DATA {
                seq: self.mission_seq(),
            }));
        }
        if self.reached_unsent {
            self.reached_unsent = false;
            out.push(MavMessage::MISSION_ITEM_REACHED(
                MISSION_ITEM_REACHED_DATA {
                    seq: self.mission_seq(),
                },
            ));
        }
        let stopped = self
            .faults
            .stop_state_at_s
            .is_some_and(|t| self.time_s >= t);
        for i in 0..self.streams.len() {
            let stream = self.streams[i];
            let Some(interval_s) = stream.interval_s else {
                continue;
            };
            if self.time_s < stream.next_s - 1e-9 {
                continue;
            }
            // Never more than one late message: catch up by skipping.
            self.streams[i].next_s = (stream.next_s + interval_s).max(self.time_s);
            if stopped {
                continue;
            }
            let message = match stream.message_id {
                30 => Some(self.attitude()),
                32 => Some(self.local_position()),
                _ => self.global_position(),
            };
            out.extend(message);
        }
    }

    fn time_boot_ms(&self) -> u32 {
        crate::wire::time_boot_ms(self.time_s)
    }

    fn heartbeat(&self) -> MavMessage {
        MavMessage::HEARTBEAT(HEARTBEAT_DATA {
            custom_mode: self.custom_mode(),
            mavtype: modes::mav_type_of(self.model),
            autopilot: self.kind.to_mav(),
            base_mode: MavModeFlag::MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
                | MavModeFlag::MAV_MODE_FLAG_SAFETY_ARMED,
            system_status: MavState::MAV_STATE_ACTIVE,
            mavlink_version: 3,
        })
    }

    fn home_position(&self) -> MavMessage {
        let home = self.frame.origin();
        MavMessage::HOME_POSITION(HOME_POSITION_DATA {
            latitude: e7(home.latitude_rad().to_degrees()),
            longitude: e7(home.longitude_rad().to_degrees()),
            altitude: (home.altitude_m() * 1000.0).round() as i32,
            x: 0.0,
            y: 0.0,
            z: 0.0,
            q: [1.0, 0.0, 0.0, 0.0],
            approach_x: 0.0,
            approach_y: 0.0,
            approach_z: 0.0,
        })
    }

    fn local_position(&self) -> MavMessage {
        let own = self.ownship();
        let (p, v) = (own.position_ned_m, own.velocity_ned_mps);
        MavMessage::LOCAL_POSITION_NED(LOCAL_POSITION_NED_DATA {
            time_boot_ms: self.time_boot_ms(),
            x: p.x as f32,
            y: p.y as f32,
            z: p.z as f32,
            vx: v.x as f32,
            vy: v.y as f32,
            vz: v.z as f32,
        })
    }

    fn global_position(&self) -> Option<MavMessage> {
        let own = self.ownship();
        let at = self.frame.try_geodetic_from_ned(&own.position_ned_m).ok()?;
        let v = own.velocity_ned_mps;
        let cm = |x: f64| (x * 100.0).round().clamp(-32768.0, 32767.0) as i16;
        let heading_cdeg = (self.yaw_rad.to_degrees().rem_euclid(360.0) * 100.0).round();
        Some(MavMessage::GLOBAL_POSITION_INT(GLOBAL_POSITION_INT_DATA {
            time_boot_ms: self.time_boot_ms(),
            lat: e7(at.latitude_rad().to_degrees()),
            lon: e7(at.longitude_rad().to_degrees()),
            alt: (at.altitude_m() * 1000.0).round() as i32,
            relative_alt: ((at.altitude_m() - HOME_ALTITUDE_M) * 1000.0).round() as i32,
            vx: cm(v.x),
            vy: cm(v.y),
            vz: cm(v.z),
            hdg: (heading_cdeg as u16) % 36000,
        }))
    }

    fn attitude(&self) -> MavMessage {
        // Tilt from the acceleration flown: forward accelerating pitches
        // down, turning right rolls right.
        let (sin_yaw, cos_yaw) = self.yaw_rad.sin_cos();
        let a = self.acceleration_mps2;
        let forward = a.x * cos_yaw + a.y * sin_yaw;
        let right = -a.x * sin_yaw + a.y * cos_yaw;
        MavMessage::ATTITUDE(ATTITUDE_DATA {
            time_boot_ms: self.time_boot_ms(),
            roll: right.atan2(STANDARD_GRAVITY_MPS2) as f32,
            pitch: (-forward).atan2(STANDARD_GRAVITY_MPS2) as f32,
            yaw: self.yaw_rad as f32,
            rollspeed: 0.0,
            pitchspeed: 0.0,
            yawspeed: 0.0,
        })
    }
}

/// Whether a message's target is the stand-in (or everyone).
fn addressed(target_system: u8, target_component: u8) -> bool {
    (target_system == 0 || target_system == SYSTEM_ID)
        && (target_component == 0 || target_component == COMPONENT_ID)
}

/// Degrees to MAVLink's 1e-7 deg.
fn e7(deg: f64) -> i32 {
    (deg * 1e7)
        .round()
        .clamp(f64::from(i32::MIN), f64::from(i32::MAX)) as i32
}

/// Degrees as MAVLink carries them (a whole number of 1e-7 deg).
fn quantized_deg(deg: f64) -> f64 {
    f64::from(e7(deg)) * 1e-7
}

/// The set-point a `SET_POSITION_TARGET_LOCAL_NED` asks for, if it is one
/// the stand-in flies: `MAV_FRAME_LOCAL_NED`, velocity only or
/// acceleration only (yaw bits free), finite.
fn setpoint_of(d: &SET_POSITION_TARGET_LOCAL_NED_DATA) -> Option<Setpoint> {
    const POSITION: u16 = 0b111;
    const VELOCITY: u16 = 0b111 << 3;
    const ACCELERATION: u16 = 0b111 << 6;
    const FORCE: u16 = 1 << 9;
    if d.coordinate_frame != MavFrame::MAV_FRAME_LOCAL_NED {
        return None;
    }
    let mask = d.type_mask.bits();
    let ignored = |bits: u16| mask & bits == bits;
    let used = |bits: u16| mask & bits == 0;
    if !ignored(POSITION) || mask & FORCE != 0 {
        return None;
    }
    let setpoint = if used(VELOCITY) && ignored(ACCELERATION) {
        Setpoint::Velocity(Vector3::new(d.vx, d.vy, d.vz).cast())
    } else if ignored(VELOCITY) && used(ACCELERATION) {
        Setpoint::Acceleration(Vector3::new(d.afx, d.afy, d.afz).cast())
    } else {
        return None;
    };
    let finite = match setpoint {
        Setpoint::Velocity(v) | Setpoint::Acceleration(v) => v.iter().all(|x| x.is_finite()),
    };
    finite.then_some(setpoint)
}

#[cfg(test)]
mod tests {
    // The `_INT` frames PX4 and ArduPilot use are deprecated synonyms.
    #![allow(clippy::unwrap_used, deprecated)]
    use super::*;
    use mavlink::dialects::common::PositionTargetTypemask;

    fn header() -> MavHeader {
        MavHeader {
            system_id: 1,
            component_id: 191,
            sequence: 0,
        }
    }

    fn frame(message: MavMessage) -> Received {
        Received {
            header: header(),
            message,
            signed: false,
        }
    }

    fn pilot(kind: AutopilotKind, model: VehicleModel) -> Autopilot {
        Autopilot::new(kind, model, &Faults::default()).unwrap()
    }

    fn set_mode(ap: &mut Autopilot, mode: FlightMode) -> MavResult {
        let custom = modes::custom_mode(ap.kind, ap.model, mode);
        let [p1, p2, p3] = modes::set_mode_params(ap.kind, custom);
        let mut out = Vec::new();
        ap.handle(
            &frame(MavMessage::COMMAND_LONG(COMMAND_LONG_DATA {
                param1: p1,
                param2: p2,
                param3: p3,
                command: MavCmd::MAV_CMD_DO_SET_MODE,
                target_system: 1,
                target_component: 1,
                ..COMMAND_LONG_DATA::DEFAULT
            })),
            &mut out,
        );
        match out.as_slice() {
            [MavMessage::COMMAND_ACK(ack)] => ack.result,
            other => panic!("{other:?}"),
        }
    }

    fn velocity(ap: &mut Autopilot, v: [f32; 3]) {
        let mut out = Vec::new();
        ap.handle(
            &frame(MavMessage::SET_POSITION_TARGET_LOCAL_NED(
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
            )),
            &mut out,
        );
        assert!(out.is_empty());
    }

    fn run_for(ap: &mut Autopilot, seconds: f64) {
        for _ in 0..(seconds / STEP_S).round() as usize {
            ap.step();
        }
    }

    #[test]
    fn it_starts_in_mission_at_cruise_speed_and_flies_north() {
        let mut ap = pilot(AutopilotKind::Px4, VehicleModel::Multirotor);
        assert_eq!(ap.mode(), FlightMode::Mission);
        assert_eq!(ap.custom_mode(), 0x0404_0000);
        run_for(&mut ap, 10.0);
        let own = ap.ownship();
        assert!((own.position_ned_m.x - 100.0).abs() < 0.5, "{own:?}");
        assert!((own.position_ned_m.z + 50.0).abs() < 0.5);
        assert!((ap.waypoint_ned_m().x - 2000.0).abs() < 0.1);
    }

    #[test]
    fn both_models_fly_the_mission_and_hold_at_its_waypoint() {
        for model in [VehicleModel::Multirotor, VehicleModel::FixedWing] {
            let mut ap = pilot(AutopilotKind::ArduPilot, model);
            run_for(&mut ap, 250.0);
            assert!(ap.waypoint_reached(), "{model}");
            let off = ap.ownship().position_ned_m - ap.waypoint_ned_m();
            let radius = if model == VehicleModel::FixedWing {
                110.0
            } else {
                1.0
            };
            assert!(
                off.xy().norm() < radius && off.z.abs() < 1.0,
                "{model}: {off}"
            );
            assert_eq!(ap.mode(), FlightMode::Mission);
            let report = ap.report();
            assert!(
                report.max_speed_mps <= cruise_speed_mps(model) + 1.0,
                "{report:?}"
            );
        }
    }

    #[test]
    fn px4_refuses_offboard_without_setpoints_and_leaves_it_on_their_loss() {
        let mut ap = pilot(AutopilotKind::Px4, VehicleModel::Multirotor);
        assert_eq!(
            set_mode(&mut ap, FlightMode::Avoidance),
            MavResult::MAV_RESULT_TEMPORARILY_REJECTED
        );
        velocity(&mut ap, [0.0, 5.0, 0.0]);
        assert_eq!(ap.mode(), FlightMode::Mission, "not flown outside OFFBOARD");
        assert_eq!(
            set_mode(&mut ap, FlightMode::Avoidance),
            MavResult::MAV_RESULT_ACCEPTED
        );
        for _ in 0..100 {
            velocity(&mut ap, [0.0, 5.0, 0.0]);
            run_for(&mut ap, 0.05);
        }
        assert!((ap.ownship().velocity_ned_mps.y - 5.0).abs() < 0.1);
        run_for(&mut ap, OFFBOARD_LOSS_TIMEOUT_S - 0.1);
        assert_eq!(ap.mode(), FlightMode::Avoidance);
        run_for(&mut ap, 0.2);
        assert_eq!(ap.mode(), FlightMode::Hold);
        let last = ap.report().modes.last().copied().unwrap();
        assert_eq!(last.cause, ModeCause::Failsafe);
        run_for(&mut ap, 10.0);
        assert!(ap.ownship().velocity_ned_mps.norm() < 0.2, "holds");
    }

    #[test]
    fn ardupilot_guided_holds_a_velocity_for_its_timeout_then_stops() {
        let mut ap = pilot(AutopilotKind::ArduPilot, VehicleModel::Multirotor);
        velocity(&mut ap, [0.0, 5.0, 0.0]);
        assert_eq!(ap.report().setpoints_ignored, 1, "ignored outside GUIDED");
        assert_eq!(
            set_mode(&mut ap, FlightMode::Avoidance),
            MavResult::MAV_RESULT_ACCEPTED
        );
        assert_eq!(ap.custom_mode(), 4);
        velocity(&mut ap, [0.0, 5.0, 0.0]);
        run_for(&mut ap, GUIDED_TIMEOUT_S - 0.1);
        assert!((ap.ownship().velocity_ned_mps.y - 5.0).abs() < 0.3);
        run_for(&mut ap, 8.0);
        assert!(ap.ownship().velocity_ned_mps.norm() < 0.2);
        assert_eq!(ap.mode(), FlightMode::Avoidance);
        assert_eq!(ap.report().guided_timeouts, 1);
    }

    #[test]
    fn denied_mode_changes_and_the_pilot() {
        let faults = Faults {
            deny_mode_changes: true,
            pilot_mode_at_s: Some((1.0, FlightMode::Hold)),
            ..Faults::default()
        };
        let mut ap =
            Autopilot::new(AutopilotKind::ArduPilot, VehicleModel::FixedWing, &faults).unwrap();
        assert_eq!(
            set_mode(&mut ap, FlightMode::Avoidance),
            MavResult::MAV_RESULT_DENIED
        );
        run_for(&mut ap, 1.1);
        assert_eq!(ap.mode(), FlightMode::Hold);
        assert_eq!(ap.custom_mode(), 12);
        let modes: Vec<_> = ap.report().modes.iter().map(|m| m.cause).collect();
        assert_eq!(modes, [ModeCause::Start, ModeCause::Pilot]);
    }

    #[test]
    fn a_fixed_wing_orbits_in_hold_and_repositions() {
        let mut ap = pilot(AutopilotKind::Px4, VehicleModel::FixedWing);
        let target = ap
            .frame()
            .try_geodetic_from_ned(&Point3::new(500.0, 500.0, -50.0))
            .unwrap();
        let mut out = Vec::new();
        ap.handle(
            &frame(MavMessage::COMMAND_INT(COMMAND_INT_DATA {
                param1: -1.0,
                param2: 1.0,
                x: e7(target.latitude_rad().to_degrees()),
                y: e7(target.longitude_rad().to_degrees()),
                z: target.altitude_m() as f32,
                command: MavCmd::MAV_CMD_DO_REPOSITION,
                target_system: 1,
                target_component: 1,
                frame: MavFrame::MAV_FRAME_GLOBAL_INT,
                ..COMMAND_INT_DATA::DEFAULT
            })),
            &mut out,
        );
        assert!(
            matches!(&out[..], [MavMessage::COMMAND_ACK(a)] if a.result == MavResult::MAV_RESULT_ACCEPTED)
        );
        assert_eq!(ap.mode(), FlightMode::Hold);
        run_for(&mut ap, 120.0);
        let p = ap.ownship().position_ned_m;
        let r = ((p.x - 500.0).powi(2) + (p.y - 500.0).powi(2)).sqrt();
        assert!((r - LOITER_RADIUS_M).abs() < 30.0, "{p:?}");
        let speed = ap.ownship().velocity_ned_mps.norm();
        assert!((speed - 22.0).abs() < 2.0, "{speed} at r = {r}");
    }

    #[test]
    fn intervals_are_honoured_and_bad_ones_denied() {
        let mut ap = pilot(AutopilotKind::Px4, VehicleModel::Multirotor);
        assert_eq!(
            ap.set_interval(32.0, 50_000.0),
            MavResult::MAV_RESULT_ACCEPTED
        );
        assert_eq!(ap.set_interval(30.0, -1.0), MavResult::MAV_RESULT_ACCEPTED);
        assert_eq!(
            ap.set_interval(33.0, f32::NAN),
            MavResult::MAV_RESULT_DENIED
        );
        assert_eq!(ap.set_interval(246.0, 1000.0), MavResult::MAV_RESULT_DENIED);
        let mut out = Vec::new();
        for _ in 0..50 {
            ap.emit(&mut out);
            ap.step();
        }
        let count = |id: u32| {
            out.iter()
                .filter(|m| mavlink::Message::message_id(*m) == id)
                .count()
        };
        assert_eq!(count(32), 20);
        assert_eq!(count(30), 0);
        assert_eq!(count(33), 4);
        assert_eq!(count(0), 1);
    }

    #[test]
    fn the_mission_item_is_the_waypoint() {
        for kind in [AutopilotKind::Px4, AutopilotKind::ArduPilot] {
            let ap = pilot(kind, VehicleModel::Multirotor);
            let mut out = Vec::new();
            let request = |seq| MISSION_REQUEST_INT_DATA {
                seq,
                target_system: 1,
                target_component: 1,
            };
            ap.mission_item(&request(ap.mission_seq()), &header(), &mut out);
            ap.mission_item(&request(7), &header(), &mut out);
            let [
                MavMessage::MISSION_ITEM_INT(item),
                MavMessage::MISSION_ACK(ack),
            ] = &out[..]
            else {
                panic!("{out:?}");
            };
            assert_eq!(item.frame, MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT_INT);
            assert_eq!(item.z, 50.0);
            let wp = Geodetic::try_from_degrees(
                f64::from(item.x) * 1e-7,
                f64::from(item.y) * 1e-7,
                HOME_ALTITUDE_M + 50.0,
            )
            .unwrap();
            let ned = ap.frame().ned_from_geodetic(&wp);
            assert!((ned - ap.waypoint_ned_m()).norm() < 1e-6);
            assert_eq!(ack.mavtype, MavMissionResult::MAV_MISSION_INVALID_SEQUENCE);
        }
    }

    #[test]
    fn setpoints_are_checked_and_limited() {
        let base = SET_POSITION_TARGET_LOCAL_NED_DATA {
            vx: 100.0,
            type_mask: PositionTargetTypemask::from_bits_truncate(3527),
            coordinate_frame: MavFrame::MAV_FRAME_LOCAL_NED,
            ..SET_POSITION_TARGET_LOCAL_NED_DATA::DEFAULT
        };
        let ap = pilot(AutopilotKind::Px4, VehicleModel::Multirotor);
        let Some(Setpoint::Velocity(v)) = setpoint_of(&base).map(|s| ap.limited(s)) else {
            panic!()
        };
        assert_eq!(v.x, 12.0);
        let nan = SET_POSITION_TARGET_LOCAL_NED_DATA {
            vy: f32::NAN,
            ..base.clone()
        };
        assert_eq!(setpoint_of(&nan), None);
        let body = SET_POSITION_TARGET_LOCAL_NED_DATA {
            coordinate_frame: MavFrame::MAV_FRAME_BODY_NED,
            ..base.clone()
        };
        assert_eq!(setpoint_of(&body), None);
        let accel = SET_POSITION_TARGET_LOCAL_NED_DATA {
            afy: 2.0,
            type_mask: PositionTargetTypemask::from_bits_truncate(3135),
            ..base
        };
        assert_eq!(
            setpoint_of(&accel),
            Some(Setpoint::Acceleration(Vector3::new(0.0, 2.0, 0.0)))
        );
    }
}
