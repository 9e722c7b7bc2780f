//! Taking over, flying, giving back: the companion's control of the
//! vehicle.
//!
//! - **Take-over** when an intruder is critical, the autopilot flies its
//!   mission, the companion is not advising only, has fresh state and a
//!   plan, and is allowed to (not after a yield or lost link until the
//!   autopilot is back in its mission, not after giving up until clear).
//!   PX4 multirotor: set-points stream, and after [`OFFBOARD_STREAM_S`]
//!   `DO_SET_MODE` OFFBOARD (PX4 refuses OFFBOARD without a stream).
//!   ArduPilot Copter: `DO_SET_MODE` GUIDED, then the set-points (GUIDED
//!   holds the last velocity for `GUID_TIMEOUT`). Fixed-wing (PX4 or
//!   ArduPlane): `COMMAND_INT` `DO_REPOSITION` to the aiming point (PX4
//!   goes to Hold, ArduPlane to GUIDED), again when the point moves more
//!   than [`REPOSITION_MOVE_M`], at most once a second.
//! - **Flying**: a set-point at every tick while in control, unless the
//!   ownship state is stale (then none: the autopilot's own offboard-loss
//!   failsafe acts; `STATUSTEXT` once).
//! - **Resume** after [`RESUME_AFTER_CLEAR_S`] without a threat and with
//!   the mission's own straight path to the destination free (not critical
//!   to the planner, every track out of the F3442 volume for 120 s):
//!   `DO_SET_MODE` to the mission and `STATUSTEXT`.
//! - **Yield** when the mode changes to one the companion did not command
//!   while it is in control: it stops, says so, and takes over again only
//!   once the autopilot is back in its mission (the pilot's decision); a
//!   pilot who switches straight from the companion's mode back to the
//!   mission keeps the vehicle until the conflict is over (never a fight).
//! - **Refusals**: a mode change or reposition refused (`COMMAND_ACK`
//!   DENIED, FAILED, TEMPORARILY_REJECTED, …) is retried every
//!   [`RETRY_PERIOD_S`] at most [`MAX_RETRIES`] times, then the companion
//!   gives up and advises only until the conflict is over.

use mavlink::dialects::common::{
    COMMAND_ACK_DATA, COMMAND_INT_DATA, MavCmd, MavFrame, MavMessage, MavResult, MavSeverity,
    PositionTargetTypemask, SET_POSITION_TARGET_LOCAL_NED_DATA,
};
use nalgebra::{Point3, Vector3};
use wellclear_core::OwnshipState;
use wellclear_core::frame::GuidanceFrame;
use wellclear_core::named::Named;
use wellclear_core::planner::{Plan, PlanError, PlannerOptions, SequentialPlanner, Target};
use wellclear_core::steering::{AvoidanceSpeed, Steering};
use wellclear_core::vehicle::{MultirotorConfig, VehicleConfig, VehicleModel};

use super::log::Event;
use super::reports::{self, text};
use super::state::{AUTOPILOT_COMPONENT, command_long};
use super::{
    Companion, Failsafe, OFFBOARD_STREAM_S, RESUME_AFTER_CLEAR_S, SETPOINT_LEAD_S, SetpointKind,
};
use crate::modes::{self, AutopilotKind, FlightMode};

/// A refused command is sent again after this long, s.
pub const RETRY_PERIOD_S: f64 = 2.0;

/// A refused command is sent again at most this many times.
pub const MAX_RETRIES: u32 = 3;

/// A fixed-wing's reposition is sent again when the aiming point moved
/// farther than this, m.
pub const REPOSITION_MOVE_M: f64 = 50.0;

/// Repositions are sent at most this often, s.
const REPOSITION_PERIOD_S: f64 = 1.0;

/// `type_mask` of velocity-only set-points (positions, accelerations and
/// yaw ignored).
pub const VELOCITY_TYPE_MASK: u16 = 3527;

/// `type_mask` of acceleration-only set-points.
pub const ACCELERATION_TYPE_MASK: u16 = 3135;

/// `MAV_DO_REPOSITION_FLAGS_CHANGE_MODE`.
const REPOSITION_CHANGE_MODE: f32 = 1.0;

/// The planner of `wellclear run` with the recommended options for
/// `vehicle`: steering by velocity, avoidance speed within the vehicle's
/// limits, in the leg's frame, limits from the vehicle's defaults.
pub(super) fn planner_for(vehicle: VehicleModel) -> Result<SequentialPlanner, PlanError> {
    let config = VehicleConfig::default_of(vehicle);
    let mut options = PlannerOptions {
        frame: GuidanceFrame::Leg,
        steering: Steering::Velocity,
        avoidance_speed: AvoidanceSpeed::WithinLimits,
        ..PlannerOptions::default()
    };
    options.vertical_rate_limits = config.vertical_rate_limits();
    options.assessment.lateral_limits = config.lateral_limits();
    options.speed_limits = config.speed_limits();
    SequentialPlanner::try_new(options)
}

/// The vehicle's limits every set-point keeps to.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct Limits {
    /// Largest horizontal speed, m/s.
    pub max_speed_mps: f64,
    /// Largest climb and descent rates, m/s.
    pub max_climb_rate_mps: f64,
    pub max_descent_rate_mps: f64,
    /// Largest horizontal and vertical accelerations, m/s².
    pub max_horizontal_acceleration_mps2: f64,
    pub max_vertical_acceleration_mps2: f64,
}

impl Limits {
    /// The default limits of `vehicle` (`VehicleConfig::default_of`).
    pub fn of(vehicle: VehicleModel) -> Self {
        match VehicleConfig::default_of(vehicle) {
            VehicleConfig::FixedWing(c) => Self {
                max_speed_mps: c.max_speed_mps,
                max_climb_rate_mps: c.max_climb_rate_mps,
                max_descent_rate_mps: c.max_descent_rate_mps,
                max_horizontal_acceleration_mps2: c.max_lateral_acceleration_mps2(),
                max_vertical_acceleration_mps2: c.max_lateral_acceleration_mps2(),
            },
            VehicleConfig::Multirotor(c) => Self::of_multirotor(&c),
            // Refused by the options: a multirotor's limits.
            VehicleConfig::DoubleIntegrator => Self::of_multirotor(&MultirotorConfig::default()),
        }
    }

    fn of_multirotor(c: &MultirotorConfig) -> Self {
        Self {
            max_speed_mps: c.max_speed_mps,
            max_climb_rate_mps: c.max_climb_rate_mps,
            max_descent_rate_mps: c.max_descent_rate_mps,
            max_horizontal_acceleration_mps2: c.max_horizontal_acceleration_mps2,
            max_vertical_acceleration_mps2: c.max_vertical_acceleration_mps2,
        }
    }

    /// Whether a velocity set-point keeps to the limits.
    #[cfg(test)]
    pub fn holds_velocity(&self, v: &Vector3<f64>) -> bool {
        v.x.hypot(v.y) <= self.max_speed_mps * (1.0 + 1e-6)
            && v.z >= -self.max_climb_rate_mps
            && v.z <= self.max_descent_rate_mps
    }

    /// Whether an acceleration set-point keeps to the limits.
    #[cfg(test)]
    pub fn holds_acceleration(&self, a: &Vector3<f64>) -> bool {
        a.x.hypot(a.y) <= self.max_horizontal_acceleration_mps2 * (1.0 + 1e-6)
            && a.z.abs() <= self.max_vertical_acceleration_mps2
    }
}

/// Scales the horizontal part of `v` down to `max` and clamps its
/// vertical part to `[-up, down]` (NED: down is positive).
fn clamp(v: &Vector3<f64>, max: f64, up: f64, down: f64) -> Vector3<f64> {
    let horizontal = v.x.hypot(v.y);
    let scale = if horizontal > max {
        max / horizontal
    } else {
        1.0
    };
    Vector3::new(v.x * scale, v.y * scale, v.z.clamp(-up, down))
}

/// The set-point of `kind` for the planned `acceleration` of `own`, inside
/// `limits`; `None` if anything is not finite (nothing non-finite leaves).
pub(super) fn setpoint_of(
    kind: SetpointKind,
    acceleration: &Vector3<f64>,
    own: &OwnshipState,
    limits: &Limits,
) -> Option<Vector3<f64>> {
    let value = match kind {
        SetpointKind::Velocity => clamp(
            &(own.velocity_ned_mps + acceleration * SETPOINT_LEAD_S),
            limits.max_speed_mps,
            limits.max_climb_rate_mps,
            limits.max_descent_rate_mps,
        ),
        SetpointKind::Acceleration => clamp(
            acceleration,
            limits.max_horizontal_acceleration_mps2,
            limits.max_vertical_acceleration_mps2,
            limits.max_vertical_acceleration_mps2,
        ),
    };
    value.iter().all(|x| x.is_finite()).then_some(value)
}

/// What a command in flight was for.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Purpose {
    Takeover,
    Resume,
}

/// A mode command or reposition waiting for its acknowledgement.
#[derive(Clone, Debug)]
struct Pending {
    message: MavMessage,
    command: MavCmd,
    purpose: Purpose,
    sent_s: f64,
    rejections: u32,
    rejected: bool,
}

/// The control state.
#[derive(Clone, Debug, Default)]
pub(super) struct Control {
    /// The companion flies the vehicle.
    pub in_control: bool,
    started_s: f64,
    mode_sent: bool,
    /// The autopilot is in the mode commanded.
    engaged: bool,
    expected: Option<FlightMode>,
    /// Since when no threat was seen (`None`: one now, or no plan).
    clear_since_s: Option<f64>,
    /// After a yield or a lost link: no take-over until the mission again.
    blocked_until_mission: bool,
    /// Given up (refusals, or the pilot's mission): until clear.
    gave_up: bool,
    /// The advisory of this conflict was sent.
    advised: bool,
    pending: Option<Pending>,
    last_reposition: Option<(Point3<f64>, f64)>,
    stale_reported: bool,
}

/// The mode `kind` flying `vehicle` is in once the companion took over.
fn avoidance_mode(kind: AutopilotKind, vehicle: VehicleModel) -> FlightMode {
    match (kind, vehicle) {
        (AutopilotKind::Px4, VehicleModel::FixedWing) => FlightMode::Hold,
        _ => FlightMode::Avoidance,
    }
}

/// A result's name for the log.
fn result_name(result: MavResult) -> &'static str {
    match result {
        MavResult::MAV_RESULT_ACCEPTED => "accepted",
        MavResult::MAV_RESULT_TEMPORARILY_REJECTED => "temporarily-rejected",
        MavResult::MAV_RESULT_DENIED => "denied",
        MavResult::MAV_RESULT_UNSUPPORTED => "unsupported",
        MavResult::MAV_RESULT_FAILED => "failed",
        MavResult::MAV_RESULT_IN_PROGRESS => "in-progress",
        MavResult::MAV_RESULT_CANCELLED => "cancelled",
        _ => "other",
    }
}

/// What one tick hands the control.
#[derive(Clone, Copy, Debug)]
pub(super) struct TickInput {
    pub time_s: f64,
    pub own: Option<OwnshipState>,
    pub plan: Option<Plan>,
    /// An intruder is critical (the planner steers around it).
    pub critical: bool,
    /// A threat exists (critical, or in the way back).
    pub threatened: bool,
    /// While in control: the mission's own straight path is not critical
    /// to the planner and keeps every track out of the F3442 volume (see
    /// `mission_path_clear`); out of control always `true`.
    pub mission_path_clear: bool,
}

impl Companion {
    /// Rebuilds the planner and limits for `vehicle` (its first heartbeat).
    pub(super) fn set_vehicle(&mut self, vehicle: VehicleModel) {
        if let Ok(planner) = planner_for(vehicle) {
            self.resume_probe = planner.clone();
            self.planner = planner;
            self.vehicle = vehicle;
            self.limits = Limits::of(vehicle);
            self.status.vehicle = Some(vehicle);
        }
    }

    /// The control's part of a tick: take-over, set-points, resume; the
    /// set-point sent, for the log.
    pub(super) fn control_tick(
        &mut self,
        input: &TickInput,
        outbox: &mut Vec<MavMessage>,
    ) -> Option<(&'static str, Vector3<f64>)> {
        let t = input.time_s;
        let control = &mut self.control;
        if input.threatened || input.plan.is_none() || !input.mission_path_clear {
            control.clear_since_s = None;
        } else if control.clear_since_s.is_none() {
            control.clear_since_s = Some(t);
        }
        let clear = control
            .clear_since_s
            .is_some_and(|since| t - since >= RESUME_AFTER_CLEAR_S);
        if clear {
            control.gave_up = false;
            control.advised = false;
        }
        self.retry_pending(t, outbox);
        if self.control.in_control {
            if clear {
                self.resume(t, outbox);
                return None;
            }
            return self.fly(input, outbox);
        }
        if !input.critical {
            return None;
        }
        let allowed = !self.options.advise_only
            && !self.control.blocked_until_mission
            && !self.control.gave_up
            && self.autopilot.mode == Some(FlightMode::Mission)
            && input.own.is_some();
        if allowed {
            self.take_over(t, outbox);
            return self.fly(input, outbox);
        }
        if !self.control.advised {
            self.control.advised = true;
            let status = &mut self.status;
            reports::statustext(
                MavSeverity::MAV_SEVERITY_WARNING,
                text::ADVISORY,
                outbox,
                status,
            );
            self.log.event(Event::Advisory);
        }
        None
    }

    fn take_over(&mut self, t: f64, outbox: &mut Vec<MavMessage>) {
        let (kind, vehicle) = (self.autopilot_kind(), self.vehicle);
        self.control = Control {
            in_control: true,
            started_s: t,
            expected: Some(avoidance_mode(kind, vehicle)),
            clear_since_s: None,
            advised: true,
            ..Control::default()
        };
        self.status.takeovers += 1;
        self.status.in_control = true;
        reports::statustext(
            MavSeverity::MAV_SEVERITY_WARNING,
            text::TAKEOVER,
            outbox,
            &mut self.status,
        );
        self.log.event(Event::Takeover);
        // ArduPilot Copter flies set-points only in GUIDED: the mode first.
        if kind == AutopilotKind::ArduPilot && vehicle != VehicleModel::FixedWing {
            self.send_mode(t, FlightMode::Avoidance, Purpose::Takeover, outbox);
            self.control.mode_sent = true;
        }
    }

    /// `DO_SET_MODE` to `mode`, awaiting its acknowledgement.
    fn send_mode(
        &mut self,
        t: f64,
        mode: FlightMode,
        purpose: Purpose,
        outbox: &mut Vec<MavMessage>,
    ) {
        let Some(target) = self.autopilot.system_id else {
            return;
        };
        let kind = self.autopilot_kind();
        let custom = modes::custom_mode(kind, self.vehicle, mode);
        let [p1, p2, p3] = modes::set_mode_params(kind, custom);
        let command = MavCmd::MAV_CMD_DO_SET_MODE;
        let message = command_long(target, command, [p1, p2, p3, 0.0, 0.0, 0.0, 0.0]);
        outbox.push(message.clone());
        self.status.mode_commands_sent += 1;
        self.control.pending = Some(Pending {
            message,
            command,
            purpose,
            sent_s: t,
            rejections: 0,
            rejected: false,
        });
    }

    /// Sends a refused command again when due, or forgets it when its
    /// purpose is gone.
    fn retry_pending(&mut self, t: f64, outbox: &mut Vec<MavMessage>) {
        let in_control = self.control.in_control;
        let Some(pending) = self.control.pending.as_mut() else {
            return;
        };
        let relevant = match pending.purpose {
            Purpose::Takeover => in_control,
            Purpose::Resume => !in_control,
        };
        if !relevant {
            self.control.pending = None;
            return;
        }
        if pending.rejected && t - pending.sent_s >= RETRY_PERIOD_S {
            pending.rejected = false;
            pending.sent_s = t;
            outbox.push(pending.message.clone());
            if pending.command == MavCmd::MAV_CMD_DO_REPOSITION {
                self.status.repositions_sent += 1;
            } else {
                self.status.mode_commands_sent += 1;
            }
        }
    }

    /// One tick in control: the set-point or reposition, and PX4's
    /// OFFBOARD once the set-points have streamed.
    fn fly(
        &mut self,
        input: &TickInput,
        outbox: &mut Vec<MavMessage>,
    ) -> Option<(&'static str, Vector3<f64>)> {
        let t = input.time_s;
        let (Some(own), Some(plan)) = (input.own, input.plan) else {
            if !self.control.stale_reported {
                self.control.stale_reported = true;
                self.status.failsafes[Failsafe::StateStale] += 1;
                reports::statustext(
                    MavSeverity::MAV_SEVERITY_WARNING,
                    text::STALE,
                    outbox,
                    &mut self.status,
                );
                self.log.event(Event::Failsafe(Failsafe::StateStale));
            }
            return None;
        };
        self.control.stale_reported = false;
        if self.vehicle == VehicleModel::FixedWing {
            return self.reposition(t, &plan, outbox);
        }
        let kind = self.options.setpoint;
        let setpoint = setpoint_of(kind, &plan.acceleration_ned_mps2, &own, &self.limits)?;
        let target_system = self.autopilot.system_id?;
        outbox.push(setpoint_message(t, kind, &setpoint, target_system));
        self.status.setpoints_sent += 1;
        let px4 = self.autopilot_kind() == AutopilotKind::Px4;
        if px4 && !self.control.mode_sent && t - self.control.started_s >= OFFBOARD_STREAM_S {
            self.control.mode_sent = true;
            self.send_mode(t, FlightMode::Avoidance, Purpose::Takeover, outbox);
        }
        Some((kind.name(), setpoint))
    }

    /// A fixed-wing's `DO_REPOSITION` to the aiming point, when it moved.
    fn reposition(
        &mut self,
        t: f64,
        plan: &Plan,
        outbox: &mut Vec<MavMessage>,
    ) -> Option<(&'static str, Vector3<f64>)> {
        let aim = match plan.target {
            Target::Obstacle { .. } => plan.waypoint.position_ned_m,
            // Clear, before the resume: the last point is held.
            Target::Destination => {
                return self
                    .control
                    .last_reposition
                    .map(|(p, _)| ("reposition", p.coords));
            }
        };
        if !aim.coords.iter().all(|x| x.is_finite()) {
            return None;
        }
        let due = self.control.last_reposition.is_none_or(|(last, last_s)| {
            (aim - last).norm() > REPOSITION_MOVE_M && t - last_s >= REPOSITION_PERIOD_S
        });
        if !due {
            return self
                .control
                .last_reposition
                .map(|(p, _)| ("reposition", p.coords));
        }
        let frame = self.home.frame?;
        let target_system = self.autopilot.system_id?;
        let geo = frame.try_geodetic_from_ned(&aim).ok()?;
        let e7 = |rad: f64| (rad.to_degrees() * 1e7).round() as i32;
        #[allow(deprecated)] // The agreed frame (5); PX4 and ArduPilot take it.
        let frame_global_int = MavFrame::MAV_FRAME_GLOBAL_INT;
        let message = MavMessage::COMMAND_INT(COMMAND_INT_DATA {
            param1: -1.0,
            param2: REPOSITION_CHANGE_MODE,
            param3: 0.0,
            // Fixed-wing autopilots ignore the yaw of a reposition; 0, not
            // MAVLink's NaN "unchanged": nothing non-finite is sent.
            param4: 0.0,
            x: e7(geo.latitude_rad()),
            y: e7(geo.longitude_rad()),
            z: geo.altitude_m() as f32,
            command: MavCmd::MAV_CMD_DO_REPOSITION,
            target_system,
            target_component: AUTOPILOT_COMPONENT,
            frame: frame_global_int,
            current: 0,
            autocontinue: 0,
        });
        outbox.push(message.clone());
        self.status.repositions_sent += 1;
        self.control.last_reposition = Some((aim, t));
        let rejections = self.control.pending.as_ref().map_or(0, |p| p.rejections);
        self.control.pending = Some(Pending {
            message,
            command: MavCmd::MAV_CMD_DO_REPOSITION,
            purpose: Purpose::Takeover,
            sent_s: t,
            rejections,
            rejected: false,
        });
        Some(("reposition", aim.coords))
    }

    fn resume(&mut self, t: f64, outbox: &mut Vec<MavMessage>) {
        self.control.in_control = false;
        self.status.in_control = false;
        self.control.last_reposition = None;
        self.status.resumes += 1;
        self.send_mode(t, FlightMode::Mission, Purpose::Resume, outbox);
        reports::statustext(
            MavSeverity::MAV_SEVERITY_NOTICE,
            text::RESUME,
            outbox,
            &mut self.status,
        );
        self.log.event(Event::Resume);
    }

    /// Ends control without a command (a yield, a lost link, giving up).
    pub(super) fn release(&mut self) {
        self.control.in_control = false;
        self.status.in_control = false;
        self.control.pending = None;
        self.control.last_reposition = None;
    }

    /// Called when the heartbeat's mode changed: yield to a mode the
    /// companion did not command.
    pub(super) fn on_mode_change(&mut self, _time_s: f64, outbox: &mut Vec<MavMessage>) {
        let mode = self.autopilot.mode;
        if mode == Some(FlightMode::Mission) {
            self.control.blocked_until_mission = false;
        }
        if !self.control.in_control {
            return;
        }
        if mode.is_some() && mode == self.control.expected {
            self.control.engaged = true;
            return;
        }
        if mode == Some(FlightMode::Mission) && !self.control.engaged {
            return; // not switched yet
        }
        self.release();
        self.status.yields += 1;
        self.status.failsafes[Failsafe::ForeignModeChange] += 1;
        if mode == Some(FlightMode::Mission) {
            // The pilot resumed the mission in the conflict: theirs.
            self.control.gave_up = true;
        } else {
            self.control.blocked_until_mission = true;
        }
        reports::statustext(
            MavSeverity::MAV_SEVERITY_WARNING,
            text::YIELD,
            outbox,
            &mut self.status,
        );
        self.log.event(Event::Yield { to: mode });
    }

    /// A `COMMAND_ACK` from the autopilot.
    pub(super) fn on_ack(
        &mut self,
        _time_s: f64,
        data: &COMMAND_ACK_DATA,
        outbox: &mut Vec<MavMessage>,
    ) {
        let Some(pending) = self.control.pending.as_mut() else {
            return;
        };
        if pending.command != data.command {
            return;
        }
        self.log.event(Event::CommandAck {
            command: data.command as u32 as u16,
            result: result_name(data.result).to_owned(),
        });
        match data.result {
            MavResult::MAV_RESULT_ACCEPTED => {
                self.control.pending = None;
            }
            MavResult::MAV_RESULT_IN_PROGRESS => {}
            _ => {
                pending.rejections += 1;
                pending.rejected = true;
                let rejections = pending.rejections;
                self.status.failsafes[Failsafe::CommandRejected] += 1;
                self.log.event(Event::Failsafe(Failsafe::CommandRejected));
                if rejections > MAX_RETRIES {
                    self.give_up(outbox);
                } else {
                    reports::statustext(
                        MavSeverity::MAV_SEVERITY_WARNING,
                        text::REFUSED,
                        outbox,
                        &mut self.status,
                    );
                }
            }
        }
    }

    fn give_up(&mut self, outbox: &mut Vec<MavMessage>) {
        self.release();
        self.control.gave_up = true;
        reports::statustext(
            MavSeverity::MAV_SEVERITY_WARNING,
            text::GAVE_UP,
            outbox,
            &mut self.status,
        );
        self.log.event(Event::GaveUp);
    }

    /// The companion's own link failsafe: `true` while the autopilot's
    /// heartbeat is missing (only the companion's heartbeat goes out).
    pub(super) fn link_lost(&mut self, t: f64) -> bool {
        let Some(last) = self.autopilot.last_heartbeat_s else {
            return false;
        };
        if t - last <= super::LINK_LOST_S {
            return false;
        }
        if !self.autopilot.link_lost {
            self.autopilot.link_lost = true;
            self.status.failsafes[Failsafe::LinkLost] += 1;
            self.log.event(Event::Failsafe(Failsafe::LinkLost));
            if self.control.in_control {
                self.control.blocked_until_mission = true;
            }
            self.release();
        }
        true
    }
}

/// A `SET_POSITION_TARGET_LOCAL_NED` of `kind` to the autopilot.
fn setpoint_message(
    t: f64,
    kind: SetpointKind,
    value: &Vector3<f64>,
    target_system: u8,
) -> MavMessage {
    let (velocity, acceleration, mask) = match kind {
        SetpointKind::Velocity => (*value, Vector3::zeros(), VELOCITY_TYPE_MASK),
        SetpointKind::Acceleration => (Vector3::zeros(), *value, ACCELERATION_TYPE_MASK),
    };
    MavMessage::SET_POSITION_TARGET_LOCAL_NED(SET_POSITION_TARGET_LOCAL_NED_DATA {
        time_boot_ms: crate::wire::time_boot_ms(t),
        x: 0.0,
        y: 0.0,
        z: 0.0,
        vx: velocity.x as f32,
        vy: velocity.y as f32,
        vz: velocity.z as f32,
        afx: acceleration.x as f32,
        afy: acceleration.y as f32,
        afz: acceleration.z as f32,
        yaw: 0.0,
        yaw_rate: 0.0,
        type_mask: PositionTargetTypemask::from_bits_retain(mask),
        target_system,
        target_component: AUTOPILOT_COMPONENT,
        coordinate_frame: MavFrame::MAV_FRAME_LOCAL_NED,
    })
}
