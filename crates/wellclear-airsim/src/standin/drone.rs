//! One simulated multirotor of the stand-in: its dynamics, what it is
//! doing (its flight mode) and the task whose answer is pending.
//!
//! Positions here are in the world NED frame (the `PlayerStart` origin);
//! the vehicle's local frame, AirSim's frame of `getMultirotorState` and
//! `simGetVehiclePose`, is the world frame translated to the spawn point.
//!
//! Control: every mode flies a velocity set-point through
//! [`VehicleCommand::Velocity`], which the multirotor follows as
//! `τ² v̈ + τ v̇ + v = v_c` (acceleration `(v_c − v)/τ`, lagged by `τ`).
//! Its stopping point, where it comes to rest if the set-point drops to
//! zero, is then `q = p + τ v + τ² a`, and `q̇ = v_c` exactly (no limit
//! reached): holding a position with `v_c = k (target − q)` approaches it
//! without the overshoot that feeding back `p` alone would give.

use nalgebra::{Point3, Quaternion, Vector3};
use wellclear_core::OwnshipState;
use wellclear_core::vehicle::{Vehicle, VehicleCommand, VehicleConfig, VehicleModel};

/// The id of a task whose answer is pending (given by the world).
pub(crate) type TaskId = u64;

/// How far `takeoff` climbs, m (simple_flight's `takeoff_z`, 3 m up).
pub(crate) const TAKEOFF_HEIGHT_M: f64 = 3.0;
/// The climb rate of `takeoff`, m/s (AirSim climbs at 0.5 m/s; faster
/// keeps unpaused tests short and is within the model's 3 m/s).
pub(crate) const TAKEOFF_SPEED_MPS: f64 = 1.5;
/// How close to the takeoff height counts as reached, m.
pub(crate) const TAKEOFF_REACHED_M: f64 = 0.1;
/// AirSim's `approx_zero_vel_` (MultirotorApiBase.hpp): faster than this
/// and `takeoff` refuses, m/s.
pub(crate) const APPROX_ZERO_SPEED_MPS: f64 = 0.05;
/// simple_flight's `kMovementTolerance` (OffboardApi.hpp): on the ground
/// and slower than this is landed, m/s.
const LANDED_SPEED_MPS: f64 = 0.08;
/// Gain of the stopping point's approach to a held position, 1/s.
const HOLD_GAIN_PER_S: f64 = 1.0;
/// Fastest approach to a held position, m/s.
const HOLD_MAX_SPEED_MPS: f64 = 5.0;
/// Down far beyond any descent limit: the set-point of an unpowered
/// vehicle, which then sinks at the model's descent limit.
const SINK_MPS: f64 = 100.0;
/// Above the ground by more than this is airborne, m.
const GROUND_TOLERANCE_M: f64 = 1e-6;

/// What the vehicle flies.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Mode {
    /// On the ground with idle motors: nothing is stepped.
    Parked,
    /// Holds `target_ned_m` (a hover), approaching it at `max_speed_mps`.
    Hold {
        target_ned_m: Point3<f64>,
        max_speed_mps: f64,
    },
    /// Flies `velocity_ned_mps`; with `hold_z_m`, its vertical part is
    /// replaced by holding that altitude (moveByVelocityZ).
    Velocity {
        velocity_ned_mps: Vector3<f64>,
        hold_z_m: Option<f64>,
    },
    /// Disarmed in the air: no thrust, it sinks to the ground.
    Unpowered,
}

/// What a task waits for.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Goal {
    /// Reaching the altitude `z_m` (true) before the deadline (false).
    Altitude { z_m: f64 },
    /// The deadline (true): a timed move.
    Deadline,
}

/// A blocking command in progress.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Task {
    id: TaskId,
    goal: Goal,
    deadline_ns: u64,
}

/// Why a command was refused (AirSim answers an exception for most; see
/// the server's messages).
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
pub(crate) enum ControlError {
    /// The vehicle is not under API control.
    #[error("vehicle is not under API control")]
    NoApiControl,
    /// The vehicle is not armed.
    #[error("vehicle is not armed")]
    NotArmed,
    /// `takeoff` while moving (speed, m/s).
    #[error("vehicle is moving at {0} m/s")]
    Moving(f64),
}

/// How a command ended or will end.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Started {
    /// Finished at once with this answer.
    Done(bool),
    /// Answered when the task finishes.
    Pending(TaskId),
}

/// One multirotor.
#[derive(Clone, Debug)]
pub(crate) struct Drone {
    name: String,
    spawn_ned_m: Point3<f64>,
    /// The ground under the vehicle (flat), world z, m.
    ground_z_m: f64,
    orientation: Quaternion<f64>,
    dynamics: Vehicle,
    /// The last step's acceleration (its velocity change over the step).
    acceleration_ned_mps2: Vector3<f64>,
    api_control: bool,
    armed: bool,
    mode: Mode,
    task: Option<Task>,
}

/// The multirotor at rest at `position_ned_m`, or `None` for a position
/// that is not finite.
fn at_rest(position_ned_m: Point3<f64>) -> Option<Vehicle> {
    let config = VehicleConfig::default_of(VehicleModel::Multirotor);
    let state = OwnshipState::new(position_ned_m, Vector3::zeros());
    Vehicle::try_new(&config, &state, &Vector3::zeros()).ok()
}

/// The model's velocity response time, s.
fn response_time_s() -> f64 {
    match VehicleConfig::default_of(VehicleModel::Multirotor) {
        VehicleConfig::Multirotor(c) => c.response_time_s,
        _ => 1.0,
    }
}

/// `v` shortened to at most `max` long.
fn clamp_norm(v: Vector3<f64>, max: f64) -> Vector3<f64> {
    let norm = v.norm();
    if norm > max { v * (max / norm) } else { v }
}

impl Drone {
    /// A vehicle spawned at `spawn_ned_m` (world) facing `orientation`:
    /// landed, disarmed, without API control. The ground is the spawn's
    /// height, or the world origin's if the spawn is above it (where the
    /// vehicle, unpowered, sinks to it). `None` for a non-finite spawn.
    pub(crate) fn new(
        name: &str,
        spawn_ned_m: Point3<f64>,
        orientation: Quaternion<f64>,
    ) -> Option<Self> {
        let finite = orientation.coords.iter().all(|x| x.is_finite());
        let dynamics = at_rest(spawn_ned_m).filter(|_| finite)?;
        let mut drone = Self {
            name: name.to_owned(),
            spawn_ned_m,
            ground_z_m: spawn_ned_m.z.max(0.0),
            orientation,
            dynamics,
            acceleration_ned_mps2: Vector3::zeros(),
            api_control: false,
            armed: false,
            mode: Mode::Parked,
            task: None,
        };
        drone.settle();
        Some(drone)
    }

    /// The vehicle's name.
    pub(crate) fn name(&self) -> &str {
        &self.name
    }

    /// Where it spawned, world NED, m: the origin of its local frame.
    pub(crate) fn spawn_ned_m(&self) -> Point3<f64> {
        self.spawn_ned_m
    }

    /// Position, world NED, m.
    pub(crate) fn position_ned_m(&self) -> Point3<f64> {
        self.dynamics.ownship(&Vector3::zeros()).position_ned_m
    }

    /// Position in the vehicle's local frame (origin at its spawn), m.
    pub(crate) fn local_position_ned_m(&self) -> Point3<f64> {
        Point3::from(self.position_ned_m() - self.spawn_ned_m)
    }

    /// Velocity, NED, m/s.
    pub(crate) fn velocity_ned_mps(&self) -> Vector3<f64> {
        self.dynamics.ownship(&Vector3::zeros()).velocity_ned_mps
    }

    /// The last step's acceleration, NED, m/s².
    pub(crate) fn acceleration_ned_mps2(&self) -> Vector3<f64> {
        self.acceleration_ned_mps2
    }

    /// Orientation, body to NED (as set: the point mass does not turn).
    pub(crate) fn orientation(&self) -> Quaternion<f64> {
        self.orientation
    }

    /// Whether it is under API control.
    pub(crate) fn api_control(&self) -> bool {
        self.api_control
    }

    /// Whether it is armed.
    #[cfg(test)]
    pub(crate) fn armed(&self) -> bool {
        self.armed
    }

    /// Whether it is on the ground (to a micrometre).
    fn on_ground(&self) -> bool {
        self.position_ned_m().z >= self.ground_z_m - GROUND_TOLERANCE_M
    }

    /// Landed: on the ground and still (simple_flight's landing test);
    /// anything else is flying.
    pub(crate) fn landed(&self) -> bool {
        self.on_ground() && self.velocity_ned_mps().norm() < LANDED_SPEED_MPS
    }

    /// Where the vehicle comes to rest if its set-point drops to zero.
    fn stopping_point_ned_m(&self) -> Point3<f64> {
        let tau = response_time_s();
        self.position_ned_m()
            + self.velocity_ned_mps() * tau
            + self.acceleration_ned_mps2 * (tau * tau)
    }

    /// Gives or takes API control; taking it in the air cancels the task
    /// (answered false) and hovers.
    pub(crate) fn set_api_control(&mut self, enabled: bool, finished: &mut Vec<(TaskId, bool)>) {
        if self.api_control && !enabled {
            self.cancel(finished);
        }
        self.api_control = enabled;
    }

    /// Arms (true) or disarms (false), as simple_flight: only under API
    /// control; arming an armed vehicle succeeds, disarming a disarmed one
    /// fails. Disarming cancels the task; in the air the vehicle sinks.
    pub(crate) fn arm_disarm(&mut self, arm: bool, finished: &mut Vec<(TaskId, bool)>) -> bool {
        if !self.api_control || (!arm && !self.armed) {
            return false;
        }
        if arm {
            self.armed = true;
        } else {
            self.finish(false, finished);
            self.armed = false;
            self.mode = Mode::Parked;
            self.settle();
        }
        true
    }

    /// `Ok` if commands may fly the vehicle.
    fn controllable(&self) -> Result<(), ControlError> {
        if !self.api_control {
            Err(ControlError::NoApiControl)
        } else if !self.armed {
            Err(ControlError::NotArmed)
        } else {
            Ok(())
        }
    }

    /// Answers the running task, if any.
    fn finish(&mut self, answer: bool, finished: &mut Vec<(TaskId, bool)>) {
        if let Some(task) = self.task.take() {
            finished.push((task.id, answer));
        }
    }

    /// Holds where the vehicle would come to rest (a hover).
    fn hold_here(&mut self) {
        self.mode = Mode::Hold {
            target_ned_m: self.stopping_point_ned_m(),
            max_speed_mps: HOLD_MAX_SPEED_MPS,
        };
    }

    /// Cancels the task (answered false) and hovers, if armed and flying.
    pub(crate) fn cancel(&mut self, finished: &mut Vec<(TaskId, bool)>) {
        self.finish(false, finished);
        if !matches!(self.mode, Mode::Parked | Mode::Unpowered) {
            self.hold_here();
        }
    }

    /// `takeoff`: climbs [`TAKEOFF_HEIGHT_M`] above where it is (AirSim's
    /// `moveToPosition(z + takeoff_z)`); true once there, false after
    /// `timeout_s` of sim time.
    pub(crate) fn takeoff(
        &mut self,
        id: TaskId,
        timeout_s: f64,
        now_ns: u64,
        finished: &mut Vec<(TaskId, bool)>,
    ) -> Result<Started, ControlError> {
        self.controllable()?;
        let speed = self.velocity_ned_mps().norm();
        if speed > APPROX_ZERO_SPEED_MPS {
            return Err(ControlError::Moving(speed));
        }
        self.finish(false, finished);
        if !(timeout_s > 0.0) {
            // AirSim's moveOnPath times out before its first command.
            return Ok(Started::Done(false));
        }
        let target = self.position_ned_m() - Vector3::new(0.0, 0.0, TAKEOFF_HEIGHT_M);
        self.mode = Mode::Hold {
            target_ned_m: target,
            max_speed_mps: TAKEOFF_SPEED_MPS,
        };
        Ok(self.start(id, Goal::Altitude { z_m: target.z }, timeout_s, now_ns))
    }

    /// `hover`: holds the stopping point; true at once.
    pub(crate) fn hover(
        &mut self,
        finished: &mut Vec<(TaskId, bool)>,
    ) -> Result<Started, ControlError> {
        self.controllable()?;
        self.finish(false, finished);
        self.hold_here();
        Ok(Started::Done(true))
    }

    /// `moveByVelocity` (`hold_z_m` `None`) or `moveByVelocityZ`: flies the
    /// world-frame velocity for `duration_s` of sim time (true), then
    /// hovers; false if a newer task cancels it. A duration ≤ 0 answers at
    /// once, true for moveByVelocity and false for moveByVelocityZ (as
    /// AirSim's MultirotorApiBase.cpp), and hovers.
    pub(crate) fn move_by_velocity(
        &mut self,
        id: TaskId,
        velocity_ned_mps: Vector3<f64>,
        hold_z_m: Option<f64>,
        duration_s: f64,
        now_ns: u64,
        finished: &mut Vec<(TaskId, bool)>,
    ) -> Result<Started, ControlError> {
        self.controllable()?;
        self.finish(false, finished);
        if !(duration_s > 0.0) {
            self.hold_here();
            return Ok(Started::Done(hold_z_m.is_none()));
        }
        self.mode = Mode::Velocity {
            velocity_ned_mps,
            hold_z_m,
        };
        Ok(self.start(id, Goal::Deadline, duration_s, now_ns))
    }

    /// Starts a task that ends by `timeout_s` from `now_ns` at the latest.
    fn start(&mut self, id: TaskId, goal: Goal, timeout_s: f64, now_ns: u64) -> Started {
        if !(timeout_s > 0.0) {
            return Started::Done(false);
        }
        // `as` saturates: a huge timeout is the end of time.
        let deadline_ns = now_ns.saturating_add((timeout_s * 1e9).round() as u64);
        self.task = Some(Task {
            id,
            goal,
            deadline_ns,
        });
        Started::Pending(id)
    }

    /// Teleports to `position_ned_m` (world; clamped above the ground) and
    /// `orientation`, at rest: a hover holds the new position, a timed move
    /// goes on from there.
    pub(crate) fn teleport(&mut self, position_ned_m: Point3<f64>, orientation: Quaternion<f64>) {
        let mut position = position_ned_m;
        position.z = position.z.min(self.ground_z_m);
        if let Some(dynamics) = at_rest(position) {
            self.dynamics = dynamics;
            self.acceleration_ned_mps2 = Vector3::zeros();
        }
        if orientation.coords.iter().all(|x| x.is_finite()) {
            self.orientation = orientation;
        }
        if let Mode::Hold { target_ned_m, .. } = &mut self.mode {
            *target_ned_m = position;
        }
        self.settle();
    }

    /// The mode that fits the vehicle's state after a change of it: parked
    /// in the air, armed it hovers and disarmed it sinks.
    fn settle(&mut self) {
        if self.mode == Mode::Parked && !self.on_ground() {
            if self.armed {
                self.hold_here();
            } else {
                self.mode = Mode::Unpowered;
            }
        }
    }

    /// The velocity set-point of the mode.
    fn set_point_ned_mps(&self) -> Vector3<f64> {
        let q = self.stopping_point_ned_m();
        match self.mode {
            Mode::Parked => Vector3::zeros(),
            Mode::Hold {
                target_ned_m,
                max_speed_mps,
            } => clamp_norm((target_ned_m - q) * HOLD_GAIN_PER_S, max_speed_mps),
            Mode::Velocity {
                velocity_ned_mps,
                hold_z_m: None,
            } => velocity_ned_mps,
            Mode::Velocity {
                velocity_ned_mps,
                hold_z_m: Some(z),
            } => {
                let vz =
                    ((z - q.z) * HOLD_GAIN_PER_S).clamp(-HOLD_MAX_SPEED_MPS, HOLD_MAX_SPEED_MPS);
                Vector3::new(velocity_ned_mps.x, velocity_ned_mps.y, vz)
            }
            Mode::Unpowered => Vector3::new(0.0, 0.0, SINK_MPS),
        }
    }

    /// One physics step of `dt_s` ending at `now_ns`: flies the mode, stops
    /// on the ground, then answers a task that has reached its goal or
    /// deadline.
    pub(crate) fn step(&mut self, dt_s: f64, now_ns: u64, finished: &mut Vec<(TaskId, bool)>) {
        if self.mode != Mode::Parked {
            let command = VehicleCommand::Velocity(self.set_point_ned_mps());
            self.acceleration_ned_mps2 = self.dynamics.step(&command, &Vector3::zeros(), dt_s);
            self.stop_on_ground();
        }
        self.check_task(now_ns, finished);
    }

    /// Keeps the vehicle out of the ground: its downward velocity is lost.
    fn stop_on_ground(&mut self) {
        let state = self.dynamics.ownship(&Vector3::zeros());
        if state.position_ned_m.z < self.ground_z_m {
            return;
        }
        let mut position = state.position_ned_m;
        position.z = self.ground_z_m;
        let mut velocity = state.velocity_ned_mps;
        velocity.z = velocity.z.min(0.0);
        let config = VehicleConfig::default_of(VehicleModel::Multirotor);
        let touched = OwnshipState::new(position, velocity);
        if let Ok(dynamics) = Vehicle::try_new(&config, &touched, &Vector3::zeros()) {
            self.dynamics = dynamics;
            self.acceleration_ned_mps2.z = 0.0;
        }
        if self.mode == Mode::Unpowered && self.landed() {
            self.mode = Mode::Parked;
        }
    }

    /// Answers the task if its goal or deadline is reached.
    fn check_task(&mut self, now_ns: u64, finished: &mut Vec<(TaskId, bool)>) {
        let Some(task) = self.task else {
            return;
        };
        let reached = match task.goal {
            Goal::Altitude { z_m } => (self.position_ned_m().z - z_m).abs() <= TAKEOFF_REACHED_M,
            Goal::Deadline => false,
        };
        if reached {
            self.finish(true, finished);
        } else if now_ns >= task.deadline_ns {
            // A timed move succeeds at its deadline; a takeoff fails.
            self.finish(task.goal == Goal::Deadline, finished);
            self.hold_here();
        }
    }
}
