//! One tick: the companion's heartbeat, the link failsafe, requests,
//! traffic predicted to now, the plan, the threats and their reports, the
//! control, the log.

use mavlink::dialects::common::{
    HEARTBEAT_DATA, MavAutopilot, MavMessage, MavModeFlag, MavState, MavType,
};
use nalgebra::{Point3, Vector3};
use wellclear_core::OwnshipState;
use wellclear_core::geodetic::LocalNed;
use wellclear_core::planner::{Plan, Target};
use wellclear_core::volume::{RelativeState, Standard, compute_conflict_interval};

use super::Companion;
use super::control::TickInput;
use super::log::TargetPoint;
use super::reports::threat_of;

/// The companion's heartbeat period, s (a tick's jitter allowed).
const HEARTBEAT_PERIOD_S: f64 = 1.0 - 1e-6;

/// Without a destination the leg goes this far straight on, m.
const FALLBACK_LEG_M: f64 = 5000.0;

/// Below this speed there is no "straight on", m/s.
const FALLBACK_MIN_SPEED_MPS: f64 = 1.0;

/// How far ahead the mission's own path must be clear of every track
/// before the companion hands the vehicle back, s.
pub(super) const RESUME_LOOKAHEAD_S: f64 = 120.0;

/// How many level headings, evenly spaced, the hand-back probes at the
/// cruise speed besides the mission's own velocity.
pub(super) const RESUME_HEADINGS: u32 = 8;

/// `HEARTBEAT` of an onboard controller.
fn heartbeat() -> MavMessage {
    MavMessage::HEARTBEAT(HEARTBEAT_DATA {
        custom_mode: 0,
        mavtype: MavType::MAV_TYPE_ONBOARD_CONTROLLER,
        autopilot: MavAutopilot::MAV_AUTOPILOT_INVALID,
        base_mode: MavModeFlag::empty(),
        system_status: MavState::MAV_STATE_ACTIVE,
        mavlink_version: 3,
    })
}

impl Companion {
    /// [`Companion::tick`] at a finite time.
    pub(super) fn step(&mut self, time_s: f64, outbox: &mut Vec<MavMessage>) {
        if self
            .last_heartbeat_sent_s
            .is_none_or(|last| time_s - last >= HEARTBEAT_PERIOD_S)
        {
            self.last_heartbeat_sent_s = Some(time_s);
            outbox.push(heartbeat());
        }
        if self.link_lost(time_s) {
            // Nothing stale is ever sent: only the heartbeat above.
            self.log.snapshot.threats.clear();
            self.log.snapshot.target = None;
            self.log.snapshot.setpoint = None;
            self.flush_log(time_s, false);
            return;
        }
        self.send_requests(time_s, outbox);
        self.sensing.update(time_s);
        self.status.tracks_confirmed = self.sensing.obstacles.len() as u64;
        let frame = self.home.frame;
        let own = frame.and_then(|f| self.ownship.state(time_s, &f));
        let planned = match (own.as_ref(), frame.as_ref()) {
            (Some(own), Some(frame)) => self.plan_now(own, frame),
            _ => None,
        };
        let plan = planned.map(|(plan, _, _)| plan);
        // Asked only while in control: it gates the hand-back alone. Out of
        // control it must not hold the clear timer back, or a give-up (or a
        // pilot's resume) would last beyond its conflict.
        let mission_path_clear = !self.control.in_control
            || match (own.as_ref(), planned) {
                (Some(own), Some((_, _, destination))) => {
                    self.mission_path_clear(own, &destination)
                }
                _ => false,
            };
        let critical = matches!(plan.map(|p| p.target), Some(Target::Obstacle { .. }));
        self.assess_threats(own.as_ref(), plan.as_ref());
        let input = TickInput {
            time_s,
            own,
            plan,
            critical,
            threatened: planned.is_some_and(|(_, threatened, _)| threatened),
            mission_path_clear,
        };
        let setpoint = self.control_tick(&input, outbox);
        let axis = (self.control.in_control && !self.options.advise_only)
            .then(|| plan.map(|p| p.acceleration_ned_mps2))
            .flatten();
        let status = &mut self.status;
        self.reports.collisions(
            time_s,
            &self.log.snapshot.threats,
            axis.as_ref(),
            outbox,
            status,
        );
        self.log.snapshot.setpoint = setpoint;
        self.log.snapshot.target = plan.and_then(|p| target_of(&p, frame.as_ref()));
        let tick = !self.log.snapshot.threats.is_empty() || self.control.in_control;
        self.flush_log(time_s, tick);
    }

    /// The plan of this tick, whether a threat exists (critical, or in
    /// the way back) and the destination, if the destination is known or
    /// straight on is.
    fn plan_now(
        &mut self,
        own: &OwnshipState,
        frame: &LocalNed,
    ) -> Option<(Plan, bool, Point3<f64>)> {
        let destination = match self.destination_ned_m(frame) {
            Some(d) => {
                self.status.destination_known = true;
                self.fallback_destination_ned_m = None;
                d
            }
            None => {
                self.status.destination_known = false;
                self.fallback_destination(own)?
            }
        };
        // Each tick's threat on its own: every-step switching keeps no
        // latch, so this only clears the flag.
        self.planner.forget_obstacles();
        match self
            .planner
            .plan(own, &destination, &self.sensing.obstacles)
        {
            Ok(plan) if plan.acceleration_ned_mps2.iter().all(|a| a.is_finite()) => {
                Some((plan, self.planner.threatened(), destination))
            }
            _ => {
                self.status.plan_errors += 1;
                None
            }
        }
    }

    /// Straight on along the horizontal velocity, fixed when first needed.
    fn fallback_destination(&mut self, own: &OwnshipState) -> Option<Point3<f64>> {
        if let Some(d) = self.fallback_destination_ned_m {
            return Some(d);
        }
        let v = own.velocity_ned_mps;
        let speed = v.x.hypot(v.y);
        if !(speed >= FALLBACK_MIN_SPEED_MPS) {
            return None;
        }
        let ahead = nalgebra::Vector3::new(v.x, v.y, 0.0) * (FALLBACK_LEG_M / speed);
        let d = own.position_ned_m + ahead;
        self.fallback_destination_ned_m = Some(d);
        Some(d)
    }

    /// Whether the path the autopilot's mission would fly from here — a
    /// straight line to the destination at the leg's cruise speed — is
    /// free: no track critical to the planner for an ownship flying it, nor
    /// flying any of [`RESUME_HEADINGS`] level headings at that speed, and
    /// every track, flying on at its velocity, out of the ASTM F3442 volume
    /// for [`RESUME_LOOKAHEAD_S`]. Handing back on the planner's "no
    /// threat" alone handed a crossing encounter back into its conflict:
    /// the planner's way back keeps clear, the mission's straight line need
    /// not.
    pub(super) fn mission_path_clear(
        &mut self,
        own: &OwnshipState,
        destination_ned_m: &Point3<f64>,
    ) -> bool {
        let to = destination_ned_m - own.position_ned_m;
        let distance_m = to.norm();
        let speed_mps = self
            .planner
            .cruise_speed_mps()
            .unwrap_or_else(|| own.velocity_ned_mps.norm());
        let velocity_ned_mps = if distance_m > 1.0 && speed_mps.is_finite() {
            to * (speed_mps / distance_m)
        } else {
            Vector3::zeros()
        };
        if self.critical_flying(own, &velocity_ned_mps, destination_ned_m) {
            return false;
        }
        // Nor for any heading at the cruise speed: until the autopilot has
        // switched, a fixed-wing loitering at the aiming point (PX4's Hold)
        // sweeps through every heading, and its turn back to the mission
        // can pass through any. Handed back between two critical arcs of
        // its loiter, it was taken over again 0.7 s later (regression).
        let speed_mps = if speed_mps.is_finite() {
            speed_mps
        } else {
            0.0
        };
        for i in 0..RESUME_HEADINGS {
            let heading_rad = std::f64::consts::TAU * f64::from(i) / f64::from(RESUME_HEADINGS);
            let (sin, cos) = heading_rad.sin_cos();
            let velocity = Vector3::new(speed_mps * cos, speed_mps * sin, 0.0);
            if self.critical_flying(own, &velocity, destination_ned_m) {
                return false;
            }
        }
        let volume = Standard::AstmF3442.volume();
        self.sensing.obstacles.iter().all(|obstacle| {
            let relative = RelativeState::between(
                &own.position_ned_m.coords,
                &velocity_ned_mps,
                &obstacle.position_ned_m.coords,
                &obstacle.velocity_ned_mps,
            );
            // A state the volume cannot judge (non-finite) is not clear.
            matches!(
                compute_conflict_interval(&volume, &relative, RESUME_LOOKAHEAD_S),
                Ok(None)
            )
        })
    }

    /// Whether a track is critical to the resume probe (the planner) for an
    /// ownship where `own` is, flying `velocity_ned_mps`. No answer is no
    /// licence to hand back: critical.
    pub(super) fn critical_flying(
        &mut self,
        own: &OwnshipState,
        velocity_ned_mps: &Vector3<f64>,
        destination_ned_m: &Point3<f64>,
    ) -> bool {
        let flying = OwnshipState::new(own.position_ned_m, *velocity_ned_mps);
        self.resume_probe.forget_obstacles();
        match self
            .resume_probe
            .plan(&flying, destination_ned_m, &self.sensing.obstacles)
        {
            Ok(plan) => matches!(plan.target, Target::Obstacle { .. }),
            Err(_) => true,
        }
    }

    /// The threats of this tick (into the log's snapshot) and the least
    /// separations so far.
    fn assess_threats(&mut self, own: Option<&OwnshipState>, plan: Option<&Plan>) {
        let threats = &mut self.log.snapshot.threats;
        threats.clear();
        let Some(own) = own else {
            return;
        };
        let target = match plan.map(|p| p.target) {
            Some(Target::Obstacle { id, .. }) => Some(id),
            _ => None,
        };
        let t_safe_s = self.planner.options().assessment.t_safe_s;
        let status = &mut self.status;
        for (obstacle, icao) in self.sensing.obstacles.iter().zip(&self.sensing.icao) {
            let d = obstacle.position_ned_m - own.position_ned_m;
            let horizontal_m = d.x.hypot(d.y);
            if horizontal_m < status.min_horizontal_separation_m {
                status.min_horizontal_separation_m = horizontal_m;
                status.min_vertical_separation_at_min_m = d.z.abs();
            }
            let is_target = target == Some(obstacle.id);
            if let Some(threat) = threat_of(own, obstacle, *icao, is_target, t_safe_s) {
                threats.push(threat);
            }
        }
    }
}

/// The point steered to, with its geodetic position.
fn target_of(plan: &Plan, frame: Option<&LocalNed>) -> Option<TargetPoint> {
    let ned_m = plan.waypoint.position_ned_m;
    let track_id = match plan.target {
        Target::Obstacle { id, .. } => Some(id.0),
        Target::Destination => None,
    };
    Some(TargetPoint {
        ned_m,
        geo: frame.and_then(|f| f.try_geodetic_from_ned(&ned_m).ok()),
        track_id,
    })
}
