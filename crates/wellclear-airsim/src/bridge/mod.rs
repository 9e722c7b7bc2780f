//! The paper's H and A (or any scenario) flown in AirSim, Colosseum or
//! Cosys-AirSim ([`fly_in_airsim`]).
//!
//! The same [`wellclear_sim::Simulation`] as `wellclear run` senses, plans
//! and scores the run; only the ownship's flight is AirSim's
//! ([`AirSimFlight`]). Before the run the ownship takes off, is placed
//! `run_up_s` behind its start on its initial velocity and flies that
//! velocity for `run_up_s`, so that it crosses its start moving as the
//! scenario says; the run starts from the state AirSim then reports.
//!
//! With external detections ([`fly_in_airsim_with`], [`detections`]) the
//! scenario's first camera is replaced by what a tracker outside sends.

pub mod detections;
mod flight;
mod placement;

use wellclear_core::named::{Named, ParseNameError};
use wellclear_core::vehicle::{MultirotorConfig, VehicleConfig, VehicleModel};
use wellclear_sense::SensorConfig;
use wellclear_sense::config::CameraSensor;
use wellclear_sim::plausibility::PlausibilityCheck;
use wellclear_sim::trajectory::TrajectoryRow;
use wellclear_sim::{RunSummary, Scenario, SimError, Simulation, StepOutcome, TrajectoryRecorder};

pub use detections::{
    DetectionAddress, DetectionCounts, DetectionError, DetectionReceiver, DetectionReport,
    Rejection, check_time, parse_datagram,
};
pub use flight::{AirSimFlight, ShownIntruder};
pub use placement::{DEFAULT_ORIGIN_NED_M, Placement};

use crate::client::{AirSimClient, ClientError};
use crate::types::LandedState;

/// How the intruders appear in AirSim.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum IntruderKind {
    /// A vehicle of settings.json, moved with `simSetVehiclePose`.
    #[default]
    Vehicle,
    /// A scene object (a mesh placed in the map), moved with
    /// `simSetObjectPose`.
    Object,
}

/// The names on the command line: `vehicle` and `object`.
impl Named for IntruderKind {
    const KIND: &'static str = "intruder kind";
    const ALL: &'static [Self] = &[Self::Vehicle, Self::Object];

    fn name(self) -> &'static str {
        match self {
            Self::Vehicle => "vehicle",
            Self::Object => "object",
        }
    }

    fn index(self) -> usize {
        self as usize
    }
}

impl std::fmt::Display for IntruderKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for IntruderKind {
    type Err = ParseNameError;

    fn from_str(text: &str) -> Result<Self, Self::Err> {
        Self::from_name(text)
    }
}

/// Errors of a run in AirSim.
#[derive(Debug, thiserror::Error)]
pub enum BridgeError {
    /// Talking to AirSim failed.
    #[error(transparent)]
    Client(#[from] ClientError),
    /// The scenario cannot be flown in AirSim.
    #[error("{0}")]
    Scenario(String),
    /// AirSim's vehicle did not do what it was asked.
    #[error("{0}")]
    Vehicle(String),
    /// The simulation failed (a bug for a validated scenario).
    #[error(transparent)]
    Sim(#[from] SimError),
}

/// How a scenario is flown in AirSim.
#[derive(Clone, Debug, PartialEq)]
pub struct AirSimOptions {
    /// The ownship's vehicle name (`""`: AirSim's first vehicle).
    pub vehicle_name: String,
    /// Obstacle `i` is shown as `intruder_names[i]`; obstacles beyond the
    /// list are sensed and avoided but not shown.
    pub intruder_names: Vec<String>,
    /// Whether the intruders are vehicles or scene objects.
    pub intruder_kind: IntruderKind,
    /// Pause the simulator and advance it one guidance step at a time
    /// (reproducible, independent of the wall clock); otherwise the run
    /// is paced by the wall clock.
    pub lockstep: bool,
    /// Where the scenario sits in AirSim's world.
    pub placement: Placement,
    /// How long the ownship flies its initial velocity before the run, s.
    pub run_up_s: f64,
    /// The time constant of AirSim's velocity loop, s (`None`: the
    /// scenario's multirotor's `response_time_s`, 0.67 s by default; see
    /// [`AirSimFlight`]).
    pub velocity_response_s: Option<f64>,
    /// `takeoff`'s time-out, s.
    pub takeoff_timeout_s: f64,
    /// Record one trajectory row every this many steps (`None`: none).
    pub record_every: Option<u64>,
}

impl Default for AirSimOptions {
    fn default() -> Self {
        Self {
            vehicle_name: String::new(),
            intruder_names: Vec::new(),
            intruder_kind: IntruderKind::Vehicle,
            lockstep: false,
            placement: Placement::default(),
            run_up_s: 5.0,
            velocity_response_s: None,
            takeoff_timeout_s: 20.0,
            record_every: None,
        }
    }
}

/// A run flown in AirSim.
#[derive(Clone, Debug)]
pub struct AirSimRun {
    /// The summary, with the plausibility warnings among its `warnings`;
    /// `incomplete` says why a run stopped early.
    pub summary: RunSummary,
    /// The recorded rows (none unless recording).
    pub rows: Vec<TrajectoryRow>,
    /// The plausibility warnings of the run.
    pub implausible: Vec<String>,
    /// What the external detections came to (`None` without them).
    pub detections: Option<DetectionReport>,
}

impl AirSimRun {
    /// Whether the run stopped before its end.
    pub fn is_incomplete(&self) -> bool {
        self.summary.incomplete.is_some()
    }
}

/// Refuses what AirSim cannot fly: a wind (AirSim has its own), a
/// fixed-wing (AirSim's multirotor flies the ownship; the planner keeps to
/// the scenario's vehicle's limits, so a multirotor or the paper's double
/// integrator), a camera with rendered images, and a bad option.
pub fn check_scenario(scenario: &Scenario, options: &AirSimOptions) -> Result<(), BridgeError> {
    if !scenario.wind.is_still() {
        return Err(BridgeError::Scenario(
            "wind: AirSim flies in its own wind; the scenario's must be still".to_owned(),
        ));
    }
    if scenario.vehicle.model() == VehicleModel::FixedWing {
        return Err(BridgeError::Scenario(
            "vehicle.model: AirSim flies a multirotor; use multirotor or double-integrator"
                .to_owned(),
        ));
    }
    if let Some(index) = scenario
        .sensing
        .sensors
        .iter()
        .position(|s| matches!(s, SensorConfig::Camera(c) if c.images))
    {
        return Err(BridgeError::Scenario(format!(
            "sensor {index}: a camera with images = true: AirSim's images are not fetched; use images = false"
        )));
    }
    if options.intruder_names.len() > scenario.obstacles.len() {
        return Err(BridgeError::Scenario(format!(
            "--intruder-name: {} names for {} obstacles",
            options.intruder_names.len(),
            scenario.obstacles.len()
        )));
    }
    if !(options.run_up_s.is_finite() && options.run_up_s >= 0.0 && options.run_up_s <= 600.0) {
        return Err(BridgeError::Scenario(format!(
            "run-up: {} s is outside [0, 600]",
            options.run_up_s
        )));
    }
    if let Some(tau) = options.velocity_response_s
        && !(tau.is_finite() && tau > 0.0 && tau <= 60.0)
    {
        return Err(BridgeError::Scenario(format!(
            "velocity response: {tau} s is outside (0, 60]"
        )));
    }
    if !crate::all_finite(&options.placement.origin_ned_m) {
        return Err(BridgeError::Scenario("origin: not finite".to_owned()));
    }
    Ok(())
}

/// The index of the sensor external detections replace: the scenario's
/// first camera.
///
/// # Errors
/// A scenario without a camera.
pub fn detection_camera(scenario: &Scenario) -> Result<(usize, CameraSensor), BridgeError> {
    scenario
        .sensing
        .sensors
        .iter()
        .enumerate()
        .find_map(|(index, sensor)| match sensor {
            SensorConfig::Camera(camera) => Some((index, *camera)),
            _ => None,
        })
        .ok_or_else(|| {
            BridgeError::Scenario(format!(
                "--detections replaces a camera sensor, and the scenario's sensors are {}: add one (--sensor camera)",
                scenario.sensing.label()
            ))
        })
}

/// Flies `scenario` in AirSim through `client` (module docs). A link that
/// fails during the run ends it early: the run so far is returned, its
/// summary marked `incomplete`; a failure before the run is an error.
pub fn fly_in_airsim(
    client: &mut AirSimClient,
    scenario: &Scenario,
    options: &AirSimOptions,
) -> Result<AirSimRun, BridgeError> {
    fly_in_airsim_with(client, scenario, options, None)
}

/// [`fly_in_airsim`], with the scenario's first camera
/// ([`detection_camera`]) replaced by the detections `detections` receives
/// ([`detections`]): drained after every step, handed to the tracker at
/// the camera's frames.
///
/// # Errors
/// As [`fly_in_airsim`]; a scenario without a camera, given detections.
pub fn fly_in_airsim_with(
    client: &mut AirSimClient,
    scenario: &Scenario,
    options: &AirSimOptions,
    detections: Option<DetectionReceiver>,
) -> Result<AirSimRun, BridgeError> {
    let mut flight = AirSimFlight::new(client, scenario, options)?;
    let mut simulation = Simulation::try_new(scenario)?;
    if let Some(receiver) = &detections {
        let (index, camera) = detection_camera(scenario)?;
        simulation.set_frame_sensor(index, Box::new(receiver.sensor(&camera)))?;
    }
    flight.detections = detections;
    take_off(&mut flight, options)?;
    let mut notes = flight.find_spawns()?;
    run_up(&mut flight, scenario, options)?;
    let start = flight.read_ownship()?;
    let now_s = flight.clock_s();
    if let Some(receiver) = &mut flight.detections {
        receiver.start(now_s, start.position_ned_m);
    }
    simulation.start_from(start)?;

    let mut check = PlausibilityCheck::new(scenario);
    let mut recorder = options.record_every.map(TrajectoryRecorder::with_stride);
    let mut incomplete = None;
    loop {
        let stepped = match &mut recorder {
            Some(recorder) => {
                simulation.step_flown_by(&mut (&mut check, &mut *recorder), &mut flight)
            }
            None => simulation.step_flown_by(&mut check, &mut flight),
        };
        match stepped {
            Ok(StepOutcome::Continue) => {}
            Ok(StepOutcome::Arrived | StepOutcome::TimedOut) => break,
            Err(SimError::Flight { time_s, message }) => {
                incomplete = Some(format!("stopped at t = {time_s:.3} s: {message}"));
                break;
            }
            Err(e) => return Err(e.into()),
        }
    }
    if incomplete.is_none() {
        finish(&mut flight)?;
    }
    let mut summary = simulation.summary();
    let implausible = check.warnings();
    check.add_warnings_to(&mut summary);
    summary.warnings.append(&mut notes);
    summary.incomplete = incomplete;
    Ok(AirSimRun {
        summary,
        rows: recorder.map(|r| r.rows).unwrap_or_default(),
        implausible,
        detections: flight.detections.as_ref().map(DetectionReceiver::report),
    })
}

/// The velocity loop's time constant: the option, or the scenario's
/// multirotor's response time (the default multirotor's for the double
/// integrator, which has none).
fn velocity_response_s(scenario: &Scenario, options: &AirSimOptions) -> f64 {
    options
        .velocity_response_s
        .unwrap_or(match scenario.vehicle {
            VehicleConfig::Multirotor(config) => config.response_time_s,
            _ => MultirotorConfig::default().response_time_s,
        })
}

/// API control, arming and take-off (before any pause: a take-off waits for
/// simulated time to pass), then the pause of a lockstep run.
fn take_off(flight: &mut AirSimFlight<'_>, options: &AirSimOptions) -> Result<(), BridgeError> {
    let name = options.vehicle_name.as_str();
    flight.client.enable_api_control(true, name)?;
    if !flight.client.arm_disarm(true, name)? {
        return Err(BridgeError::Vehicle(format!(
            "armDisarm: vehicle {name:?} refused to arm"
        )));
    }
    // A vehicle already flying (a run before this one) is not taken off
    // again: AirSim refuses a take-off while moving.
    let landed = flight.client.get_multirotor_state(name)?.landed_state;
    if landed == LandedState::Flying {
        flight.client.hover(name)?;
    } else if !flight.client.takeoff(options.takeoff_timeout_s, name)? {
        return Err(BridgeError::Vehicle(format!(
            "takeoff: vehicle {name:?} did not take off within {} s",
            options.takeoff_timeout_s
        )));
    }
    if options.lockstep {
        flight.client.sim_pause(true)?;
    }
    Ok(())
}

/// Places the ownship `run_up_s` behind its start on its initial velocity
/// and the intruders at their starts, learns the vehicle's kinematics
/// frame, and flies the run-up.
fn run_up(
    flight: &mut AirSimFlight<'_>,
    scenario: &Scenario,
    options: &AirSimOptions,
) -> Result<(), BridgeError> {
    let start = &scenario.ownship;
    let behind = start.position_ned_m - start.velocity_ned_mps * options.run_up_s;
    let pose = options.placement.pose_of(&behind, &start.velocity_ned_mps);
    flight.place_ownship(&pose)?;
    let truth: Vec<_> = scenario.obstacles.iter().map(|o| o.state_at(0.0)).collect();
    let (positions, velocities): (Vec<_>, Vec<_>) = truth.into_iter().unzip();
    flight.place_intruders(&positions, &velocities)?;
    if options.run_up_s > 0.0 {
        flight.command_velocity(&start.velocity_ned_mps, options.run_up_s + 1.0)?;
        flight.advance(options.run_up_s, options.run_up_s)?;
        // The run's own clock starts now.
        flight.started = None;
    }
    Ok(())
}

/// After a whole run: the ownship hovers and a lockstep simulator runs on.
fn finish(flight: &mut AirSimFlight<'_>) -> Result<(), BridgeError> {
    let name = flight.vehicle_name.clone();
    flight.client.cancel_last_task(&name)?;
    if flight.lockstep {
        flight.client.sim_pause(false)?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    fn h() -> Scenario {
        wellclear_io::builtin::builtin("H").unwrap().unwrap().0
    }

    #[test]
    fn what_airsim_cannot_fly_is_refused_before_connecting() {
        let options = AirSimOptions::default();
        assert!(check_scenario(&h(), &options).is_ok());
        let mut camera = h();
        let config = wellclear_sense::config::CameraSensor {
            images: true,
            ..wellclear_sense::config::CameraSensor::default()
        };
        camera.sensing.sensors = vec![SensorConfig::Camera(config)];
        let e = check_scenario(&camera, &options).unwrap_err().to_string();
        assert!(e.contains("sensor 0: a camera with images = true"), "{e}");
        for (options, expected) in [
            (
                AirSimOptions {
                    run_up_s: -1.0,
                    ..AirSimOptions::default()
                },
                "run-up",
            ),
            (
                AirSimOptions {
                    velocity_response_s: Some(0.0),
                    ..AirSimOptions::default()
                },
                "velocity response",
            ),
            (
                AirSimOptions {
                    intruder_names: vec!["a".into(), "b".into()],
                    ..AirSimOptions::default()
                },
                "2 names for 1",
            ),
        ] {
            let e = check_scenario(&h(), &options).unwrap_err().to_string();
            assert!(e.contains(expected), "{e}");
        }
    }

    #[test]
    fn intruder_kinds_round_trip_their_names() {
        for &kind in IntruderKind::ALL {
            assert_eq!(kind.to_string().parse::<IntruderKind>(), Ok(kind));
        }
        let err = "drone".parse::<IntruderKind>().unwrap_err();
        assert_eq!(
            err.to_string(),
            "invalid intruder kind \"drone\": expected vehicle or object"
        );
    }
}
