//! The ownship flown by an AirSim multirotor, one guidance step at a time
//! ([`wellclear_sim::Flight`]).
//!
//! Each step: the intruders are moved to their true poses, the planner's
//! acceleration `u` becomes a velocity set-point `v + u τ` sent with
//! `moveByVelocity` (a velocity loop that reaches its set-point with time
//! constant `τ` accelerates at `(v_c − v)/τ = u`: the vehicle flies the
//! planner's acceleration through its own lag, as the simulator's
//! multirotor does; `v + u dt` would ask for `u dt/τ`, a fiftieth of it at
//! 75 Hz), the simulator advances one step (`--lockstep`:
//! `simContinueForTime`, then `simIsPaused` until it has; otherwise the
//! wall clock), and the vehicle's state is read back with
//! `getMultirotorState`.

use std::time::{Duration, Instant};

use nalgebra::{Point3, Vector3};
use wellclear_core::OwnshipState;
use wellclear_sim::{FlightStep, Scenario};

use super::detections::DetectionReceiver;
use super::placement::Placement;
use super::{AirSimOptions, BridgeError, IntruderKind};
use crate::client::AirSimClient;
use crate::types::{DrivetrainType, Pose, Vector3r, YawMode};

/// How long a `moveByVelocity` set-point is held, in guidance steps: longer
/// than one, so that a late next set-point never lets the vehicle drop
/// into hover; each set-point cancels the last.
const SETPOINT_HOLD_STEPS: f64 = 4.0;

/// How long a lockstep step waits for AirSim to pause again, wall s: a
/// slow renderer takes several frames for one step, a hung one never
/// pauses.
const MAX_PAUSE_WAIT_S: f64 = 30.0;

/// Between two `simIsPaused` polls after the first few, wall s: short
/// against a frame, long enough not to flood the server.
const PAUSE_POLL_INTERVAL_S: f64 = 0.001;

/// `simIsPaused` polls sent back to back before the bridge starts to wait
/// between them (a server that pauses within its reply needs none).
const PROMPT_PAUSE_POLLS: u32 = 3;

/// An intruder AirSim shows: obstacle `obstacle` of the scenario as the
/// vehicle or scene object `name`.
#[derive(Clone, Debug, PartialEq)]
pub struct ShownIntruder {
    /// The scenario's obstacle index.
    pub obstacle: usize,
    /// Its name in AirSim.
    pub name: String,
    /// A vehicle's spawn point in the world, NED, m: AirSim's vehicle poses
    /// are in the vehicle's own frame, whose origin it is (zero for a
    /// scene object, whose poses are the world's).
    pub spawn_ned_m: Vector3<f64>,
}

/// The AirSim side of a run.
#[derive(Debug)]
pub struct AirSimFlight<'c> {
    pub(super) client: &'c mut AirSimClient,
    pub(super) vehicle_name: String,
    pub(super) intruders: Vec<ShownIntruder>,
    pub(super) intruder_kind: IntruderKind,
    pub(super) placement: Placement,
    /// The ownship's spawn point in the world, NED, m: its kinematics and
    /// vehicle poses are in its own frame, whose origin that is.
    pub(super) spawn_ned_m: Vector3<f64>,
    pub(super) lockstep: bool,
    /// The time constant `τ` of AirSim's velocity loop, s.
    pub(super) velocity_response_s: f64,
    /// Wall-clock pacing without lockstep: when the run started.
    pub(super) started: Option<Instant>,
    /// AirSim's clock at the last `getMultirotorState`, ns.
    pub(super) timestamp_ns: u64,
    /// External detections (`--detections`), drained after every step.
    pub(super) detections: Option<DetectionReceiver>,
}

impl<'c> AirSimFlight<'c> {
    /// The flight of `scenario` under `options` through `client`, as
    /// [`fly_in_airsim`](super::fly_in_airsim) sets it up before take-off:
    /// the ownship is `options.vehicle_name` (`""`: AirSim's first
    /// vehicle), obstacle `i` is shown as `options.intruder_names[i]`, and
    /// every spawn point is taken to be the world origin (nothing is asked
    /// of AirSim). For driving [`wellclear_sim::Simulation::step_flown_by`]
    /// directly (a benchmark, a run loop of one's own): the take-off, the
    /// pause of a lockstep run, the placement before the run and its start
    /// state ([`wellclear_sim::Simulation::start_from`]) are then the
    /// caller's.
    ///
    /// # Errors
    /// What [`check_scenario`](super::check_scenario) refuses.
    pub fn new(
        client: &'c mut AirSimClient,
        scenario: &Scenario,
        options: &AirSimOptions,
    ) -> Result<Self, BridgeError> {
        super::check_scenario(scenario, options)?;
        Ok(Self {
            client,
            vehicle_name: options.vehicle_name.clone(),
            intruders: options
                .intruder_names
                .iter()
                .enumerate()
                .map(|(obstacle, name)| ShownIntruder {
                    obstacle,
                    name: name.clone(),
                    spawn_ned_m: Vector3::zeros(),
                })
                .collect(),
            intruder_kind: options.intruder_kind,
            placement: options.placement,
            spawn_ned_m: Vector3::zeros(),
            lockstep: options.lockstep,
            velocity_response_s: super::velocity_response_s(scenario, options),
            started: None,
            timestamp_ns: 0,
            detections: None,
        })
    }

    /// The ownship's state now, in the scenario's frame.
    pub(super) fn read_ownship(&mut self) -> Result<OwnshipState, BridgeError> {
        let state = self.client.get_multirotor_state(&self.vehicle_name)?;
        self.timestamp_ns = state.timestamp;
        let k = &state.kinematics_estimated;
        let world = Point3::from(k.position.to_ned() + self.spawn_ned_m);
        let own = OwnshipState::new(
            self.placement.scenario_from_world(&world),
            k.linear_velocity.to_ned(),
        );
        if !own.is_finite() {
            return Err(BridgeError::Vehicle(format!(
                "{:?}: getMultirotorState returned a non-finite state",
                self.vehicle_name
            )));
        }
        Ok(own)
    }

    /// Where vehicle `name` spawned, world NED, m: its world pose
    /// (`simGetObjectPose`, which finds a vehicle by its name) less its pose
    /// in its own frame (`simGetVehiclePose`). A map whose vehicle actors
    /// are not named after the vehicles answers a NaN pose: the vehicle is
    /// then taken to have spawned at the PlayerStart, as settings.json's
    /// default X, Y, Z of 0 place it.
    pub(super) fn spawn_of(&mut self, name: &str) -> Result<(Vector3<f64>, bool), BridgeError> {
        let local = self.client.sim_get_vehicle_pose(name)?.position.to_ned();
        match self.client.sim_get_object_pose(name) {
            Ok(world) => Ok((world.position.to_ned() - local, true)),
            // A NaN pose is refused by the client as a reply error.
            Err(crate::client::ClientError::Reply { .. }) => Ok((Vector3::zeros(), false)),
            Err(e) => Err(e.into()),
        }
    }

    /// Finds the spawn points of the ownship and of the intruder vehicles; a
    /// vehicle whose spawn could not be found is named in the returned notes
    /// (taken to have spawned at the PlayerStart).
    pub(super) fn find_spawns(&mut self) -> Result<Vec<String>, BridgeError> {
        let mut notes = Vec::new();
        let mut note = |name: &str, found: bool| {
            if !found {
                notes.push(format!(
                    "AirSim: simGetObjectPose({name:?}) found no actor; its spawn is taken to be the PlayerStart"
                ));
            }
        };
        if self.vehicle_name.is_empty() {
            // AirSim's default vehicle is its first; its actor has its name.
            self.vehicle_name =
                self.client
                    .list_vehicles()?
                    .into_iter()
                    .next()
                    .ok_or_else(|| {
                        BridgeError::Vehicle("listVehicles: AirSim has no vehicle".to_owned())
                    })?;
        }
        let own = self.vehicle_name.clone();
        let (spawn, found) = self.spawn_of(&own)?;
        self.spawn_ned_m = spawn;
        note(&own, found);
        if self.intruder_kind == IntruderKind::Vehicle {
            for i in 0..self.intruders.len() {
                let name = self.intruders[i].name.clone();
                let (spawn, found) = self.spawn_of(&name)?;
                self.intruders[i].spawn_ned_m = spawn;
                note(&name, found);
            }
        }
        Ok(notes)
    }

    /// Teleports the ownship to the world pose `pose`.
    pub(super) fn place_ownship(&mut self, pose: &Pose) -> Result<(), BridgeError> {
        let pose = in_own_frame(pose, &self.spawn_ned_m);
        self.client
            .sim_set_vehicle_pose(&pose, true, &self.vehicle_name)?;
        Ok(())
    }

    /// Moves every shown intruder to its true pose at this step.
    pub(super) fn place_intruders(
        &mut self,
        positions_ned_m: &[Point3<f64>],
        velocities_ned_mps: &[Vector3<f64>],
    ) -> Result<(), BridgeError> {
        for intruder in &self.intruders {
            let (Some(p), Some(v)) = (
                positions_ned_m.get(intruder.obstacle),
                velocities_ned_mps.get(intruder.obstacle),
            ) else {
                continue;
            };
            let pose = self.placement.pose_of(p, v);
            match self.intruder_kind {
                IntruderKind::Vehicle => self.client.sim_set_vehicle_pose(
                    &in_own_frame(&pose, &intruder.spawn_ned_m),
                    true,
                    &intruder.name,
                )?,
                IntruderKind::Object => {
                    if !self
                        .client
                        .sim_set_object_pose(&intruder.name, &pose, true)?
                    {
                        return Err(BridgeError::Vehicle(format!(
                            "simSetObjectPose: AirSim has no object named {:?}",
                            intruder.name
                        )));
                    }
                }
            }
        }
        Ok(())
    }

    /// Sends the velocity set-point `velocity_ned_mps`, held for
    /// `hold_s`, without waiting for it to complete.
    pub(super) fn command_velocity(
        &mut self,
        velocity_ned_mps: &Vector3<f64>,
        hold_s: f64,
    ) -> Result<(), BridgeError> {
        self.client.move_by_velocity_async(
            velocity_ned_mps,
            hold_s,
            DrivetrainType::MaxDegreeOfFreedom,
            YawMode::default(),
            &self.vehicle_name,
        )?;
        Ok(())
    }

    /// Lets `dt_s` of simulated time pass: in lockstep the simulator runs
    /// for it and pauses again; otherwise until the wall clock reaches the
    /// end of step `step_end_s` of the run.
    pub(super) fn advance(&mut self, dt_s: f64, step_end_s: f64) -> Result<(), BridgeError> {
        if self.lockstep {
            self.client.sim_continue_for_time(dt_s)?;
            // A real AirSim answers at once and pauses again when the time
            // has passed: wait for it.
            let deadline = Instant::now() + Duration::from_secs_f64(MAX_PAUSE_WAIT_S);
            let mut polls = 0u32;
            while !self.client.sim_is_paused()? {
                if Instant::now() >= deadline {
                    return Err(BridgeError::Vehicle(format!(
                        "simContinueForTime({dt_s}): AirSim did not pause again within {MAX_PAUSE_WAIT_S} s"
                    )));
                }
                polls += 1;
                if polls >= PROMPT_PAUSE_POLLS {
                    std::thread::sleep(Duration::from_secs_f64(PAUSE_POLL_INTERVAL_S));
                }
            }
            return Ok(());
        }
        let started = *self.started.get_or_insert_with(Instant::now);
        // A run's steps end within its maximum time: a duration out of
        // range is never reached, so there is nothing to wait for.
        let Ok(offset) = Duration::try_from_secs_f64(step_end_s.max(0.0)) else {
            return Ok(());
        };
        if let Some(wait) = (started + offset).checked_duration_since(Instant::now()) {
            std::thread::sleep(wait);
        }
        Ok(())
    }
}

/// A world pose in the own frame of a vehicle spawned at `spawn_ned_m`, in
/// which AirSim's vehicle poses are.
fn in_own_frame(pose: &Pose, spawn_ned_m: &Vector3<f64>) -> Pose {
    Pose {
        position: Vector3r::from_ned(&(pose.position.to_ned() - spawn_ned_m)),
        orientation: pose.orientation,
    }
}

impl wellclear_sim::Flight for AirSimFlight<'_> {
    fn fly(&mut self, step: &FlightStep<'_>) -> Result<OwnshipState, String> {
        self.fly_step(step).map_err(|e| e.to_string())
    }
}

impl AirSimFlight<'_> {
    /// [`wellclear_sim::Flight::fly`], with the bridge's error.
    fn fly_step(&mut self, step: &FlightStep<'_>) -> Result<OwnshipState, BridgeError> {
        self.place_intruders(
            step.obstacle_positions_ned_m,
            step.obstacle_velocities_ned_mps,
        )?;
        let setpoint_ned_mps =
            step.ownship.velocity_ned_mps + step.acceleration_ned_mps2 * self.velocity_response_s;
        self.command_velocity(&setpoint_ned_mps, SETPOINT_HOLD_STEPS * step.dt_s)?;
        self.advance(step.dt_s, step.time_s + step.dt_s)?;
        let own = self.read_ownship()?;
        let now_s = self.clock_s();
        if let Some(detections) = &mut self.detections {
            detections.drain(now_s, own.position_ned_m);
        }
        Ok(own)
    }

    /// AirSim's clock at the last state read, s.
    pub(super) fn clock_s(&self) -> f64 {
        self.timestamp_ns as f64 * 1e-9
    }
}
