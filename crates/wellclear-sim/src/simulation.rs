//! One simulated flight, a step at a time (paper §4.1).
//!
//! Each step of `dt = 1/rate` ([`Simulation::step`]):
//! 1. obstacles move to their true positions at `t`;
//! 2. the [`Perception`] senses them (each due sensor, then the tracker, or
//!    the paper's sensor alone) and hands the planner its estimates;
//! 3. the planner turns the estimates into a command (Eq. 24);
//! 4. separation metrics are taken on the true positions;
//! 5. the ownship's vehicle flies the command over the step
//!    ([`wellclear_core::vehicle`]): the paper's double integrator of
//!    Eq. 22 exactly with the command held (`p ← p + v dt + ½ u dt²`,
//!    `v ← v + u dt`), a multirotor or fixed-wing within its limits.
//!
//! The run ends when the ownship passes the destination along the planner's
//! x (north in the world frame, the leg in the leg frame; the crossing is
//! solved inside the step: exactly for the double integrator, whose forward
//! speed is constant, by linear interpolation for the others) or at the
//! maximum time. Normalized separations are measured along the planner's
//! axes, as the planner reads the safe distances.

use std::convert::Infallible;

use nalgebra::{Point3, Vector3};
use wellclear_core::OwnshipState;
use wellclear_core::assessment::Obstacle;
use wellclear_core::frame::{MissionFrame, planner_x};
use wellclear_core::planner::{Plan, SequentialPlanner, Target};

use crate::metrics::RunMetrics;
use crate::perception::Perception;
use crate::run::{RunSummary, SimError, StepObserver, StepRecord, propagate};
use crate::scenario::{Scenario, ScenarioWarning};
use crate::wind::Wind;
use wellclear_core::vehicle::{Vehicle, VehicleCommand, VehicleModel};

/// Still air: the wind of a scenario without one.
const STILL_AIR: Vector3<f64> = Vector3::new(0.0, 0.0, 0.0);

/// What an outside [`Flight`] is handed each step.
#[derive(Clone, Copy, Debug)]
pub struct FlightStep<'a> {
    /// Time at the step's start, s.
    pub time_s: f64,
    /// The step's length, s.
    pub dt_s: f64,
    /// The ownship's state at the step's start.
    pub ownship: &'a OwnshipState,
    /// The planner's command, world NED, m/s²; always finite.
    pub acceleration_ned_mps2: &'a Vector3<f64>,
    /// The obstacles' true positions at `time_s`, world NED, m (index `i`
    /// is the scenario's obstacle `i`).
    pub obstacle_positions_ned_m: &'a [Point3<f64>],
    /// Their true velocities, world NED, m/s.
    pub obstacle_velocities_ned_mps: &'a [Vector3<f64>],
}

/// Flies the ownship outside the simulator ([`Simulation::step_flown_by`]):
/// an AirSim vehicle, an autopilot's simulator.
pub trait Flight {
    /// Flies `step`'s command over `step.dt_s` and returns the ownship's
    /// state reached (world NED), or why it could not (one line: the link
    /// failed, the vehicle refused).
    fn fly(&mut self, step: &FlightStep<'_>) -> Result<OwnshipState, String>;
}

/// Whether a run goes on after a step.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum StepOutcome {
    /// More steps to fly.
    Continue,
    /// The ownship passed the destination (along the planner's x) during
    /// the step.
    Arrived,
    /// The maximum time was reached.
    TimedOut,
}

/// A run in progress: the truth, the perception, the planner and the
/// metrics. [`crate::run()`] flies one to its end.
#[derive(Debug)]
pub struct Simulation<'a> {
    scenario: &'a Scenario,
    warnings: Vec<ScenarioWarning>,
    planner: SequentialPlanner,
    perception: Perception,
    dt: f64,
    max_time_s: f64,
    vehicle: Vehicle,
    /// The wind, unless the air is still.
    wind: Option<Wind>,
    /// The planner's frame, unless it is NED itself.
    mission: Option<MissionFrame>,
    own: OwnshipState,
    /// `own`'s and the destination's positions along the planner's x
    /// (module docs), m: the arrival test's, kept so that each step
    /// computes only the next position's (the leg frame's dot product).
    own_along_m: f64,
    destination_along_m: f64,
    step: u64,
    time_s: f64,
    truth: Vec<Point3<f64>>,
    truth_velocity: Vec<Vector3<f64>>,
    separation: Vec<f64>,
    metrics: RunMetrics,
    done: bool,
}

impl<'a> Simulation<'a> {
    /// A run of `scenario`, validated, at t = 0.
    pub fn try_new(scenario: &'a Scenario) -> Result<Self, SimError> {
        let warnings = scenario.validate()?;
        // The planner keeps to the vehicle's climb and descent rates
        // (`Arrival::Paced`) and speed range (`AvoidanceSpeed::WithinLimits`)
        // and times its maneuvers by its lateral limits (`SafeTime::Maneuver`);
        // the double integrator has none of them.
        let mut planner_options = scenario.planner;
        planner_options.vertical_rate_limits = scenario.vehicle.vertical_rate_limits();
        planner_options.assessment.lateral_limits = scenario.vehicle.lateral_limits();
        planner_options.speed_limits = scenario.vehicle.speed_limits();
        let planner =
            SequentialPlanner::try_new(planner_options).map_err(|source| SimError::Plan {
                time_s: 0.0,
                source,
            })?;
        let perception = Perception::try_new(scenario).map_err(SimError::Perception)?;
        // Validated with the scenario: an error here is a bug.
        let vehicle = Vehicle::try_new(
            &scenario.vehicle,
            &scenario.ownship,
            &scenario.wind.mean_ned_mps,
        )
        .map_err(|e| {
            SimError::Scenario(crate::scenario::ScenarioError::new(
                crate::scenario::ScenarioField::OwnshipVelocity,
                e.to_string(),
            ))
        })?;
        // Validated with the scenario: an error here is a bug.
        let mission = scenario.mission_frame().map_err(|e| {
            SimError::Scenario(crate::scenario::ScenarioError::new(
                crate::scenario::ScenarioField::DestinationPosition,
                e.to_string(),
            ))
        })?;
        let count = scenario.obstacles.len();
        let wind =
            (!scenario.wind.is_still()).then(|| Wind::new(scenario.wind, scenario.sensing.seed));
        let own = vehicle.ownship(&wind.as_ref().map_or(STILL_AIR, Wind::now_ned_mps));
        Ok(Self {
            scenario,
            warnings,
            planner,
            perception,
            dt: 1.0 / scenario.simulation.rate_hz,
            max_time_s: scenario.max_time_s(),
            own_along_m: planner_x(mission.as_ref(), &own.position_ned_m.coords),
            destination_along_m: planner_x(
                mission.as_ref(),
                &scenario.destination.position_ned_m.coords,
            ),
            own,
            vehicle,
            wind,
            mission,
            step: 0,
            time_s: 0.0,
            truth: scenario
                .obstacles
                .iter()
                .map(|o| o.position_at(0.0))
                .collect(),
            truth_velocity: vec![Vector3::zeros(); count],
            separation: vec![f64::INFINITY; count],
            metrics: RunMetrics::new(
                count,
                scenario.vehicle.model() == VehicleModel::DoubleIntegrator,
            ),
            done: false,
        })
    }

    /// The ownship's state now.
    pub fn ownship(&self) -> &OwnshipState {
        &self.own
    }

    /// The time now, s.
    pub fn time_s(&self) -> f64 {
        self.time_s
    }

    /// The perception (sensors, tracks, what the planner sees).
    pub fn perception(&self) -> &Perception {
        &self.perception
    }

    /// Lets `sensor` observe the frames of sensor `index` (a camera with
    /// `images = true`, whose images the simulator cannot render itself).
    pub fn set_frame_sensor(
        &mut self,
        index: usize,
        sensor: Box<dyn wellclear_sense::FrameSensor>,
    ) -> Result<(), SimError> {
        self.perception
            .set_frame_sensor(index, sensor)
            .map_err(SimError::Perception)
    }

    /// Flies one guidance step, reporting it to `observer`. After a step
    /// that did not return [`StepOutcome::Continue`], further calls do
    /// nothing and return the same outcome.
    #[inline]
    pub fn step<O: StepObserver + ?Sized>(
        &mut self,
        observer: &mut O,
    ) -> Result<StepOutcome, SimError> {
        self.step_then(observer, |_, _, _| {})
    }

    /// [`Self::step`], calling `planned` with the step's plan once the
    /// planner has made it and before anything else of the step happens (the
    /// metrics, the observer, the flight): the simulation it sees is the one before the
    /// step but for the planner's and the perception's state and the truth
    /// (the obstacles already at this step's time).
    #[inline(always)]
    pub(crate) fn step_then<O: StepObserver + ?Sized>(
        &mut self,
        observer: &mut O,
        planned: impl FnOnce(&Self, &Plan, &O),
    ) -> Result<StepOutcome, SimError> {
        self.step_flying(observer, planned, |simulation, u| simulation.fly_vehicle(u))
    }

    /// [`Self::step`] with the ownship flown by `flight` (an AirSim
    /// vehicle, an autopilot) instead of the scenario's vehicle: it is
    /// handed the step's command and the obstacles' true states and returns
    /// the state reached after `dt`; everything else of the step (sensing,
    /// planning, metrics, the observer, arrival) is the simulator's own.
    /// The scenario's wind is not applied (the flight has its own air).
    pub fn step_flown_by<O: StepObserver + ?Sized, F: Flight + ?Sized>(
        &mut self,
        observer: &mut O,
        flight: &mut F,
    ) -> Result<StepOutcome, SimError> {
        self.step_flying(
            observer,
            |_, _, _| {},
            |simulation, acceleration| {
                let step = FlightStep {
                    time_s: simulation.time_s,
                    dt_s: simulation.dt,
                    ownship: &simulation.own,
                    acceleration_ned_mps2: acceleration,
                    obstacle_positions_ned_m: &simulation.truth,
                    obstacle_velocities_ned_mps: &simulation.truth_velocity,
                };
                let next = flight.fly(&step).map_err(|message| SimError::Flight {
                    time_s: simulation.time_s,
                    message,
                })?;
                if !next.is_finite() {
                    return Err(SimError::Flight {
                        time_s: simulation.time_s,
                        message: "the flight reported a non-finite state".to_owned(),
                    });
                }
                let flown =
                    (next.velocity_ned_mps - simulation.own.velocity_ned_mps) / simulation.dt;
                simulation.metrics.record_flown(&flown);
                Ok((next, false))
            },
        )
    }

    /// Sets the ownship's state before the first step: where an outside
    /// [`Flight`] really is when the run starts (a vehicle never starts
    /// exactly on the scenario's state). Refused after the first step and
    /// for a non-finite state.
    pub fn start_from(&mut self, ownship: OwnshipState) -> Result<(), SimError> {
        let refused = if self.step != 0 {
            Some("the start state can only be set before the first step")
        } else if !ownship.is_finite() {
            Some("the start state is not finite")
        } else {
            None
        };
        if let Some(why) = refused {
            return Err(SimError::Flight {
                time_s: self.time_s,
                message: why.to_owned(),
            });
        }
        self.own = ownship;
        self.own_along_m = planner_x(self.mission.as_ref(), &ownship.position_ned_m.coords);
        Ok(())
    }

    /// One step, the ownship flown by `fly` (the scenario's vehicle or an
    /// outside [`Flight`]), which returns the state reached and whether it
    /// flew the command exactly as the double integrator does.
    #[inline(always)]
    fn step_flying<O: StepObserver + ?Sized, E: Into<SimError>>(
        &mut self,
        observer: &mut O,
        planned: impl FnOnce(&Self, &Plan, &O),
        fly: impl FnOnce(&mut Self, &Vector3<f64>) -> Result<(OwnshipState, bool), E>,
    ) -> Result<StepOutcome, SimError> {
        if self.done {
            return Ok(self.final_outcome());
        }
        if let Some(index) = self.perception.missing_frame_sensor() {
            return Err(SimError::Perception(crate::perception::PerceptionError(
                format!(
                    "sensor {index}: a camera with images = true needs an image pipeline (wellclear run provides one)"
                ),
            )));
        }
        if self.time_s > self.max_time_s {
            self.done = true;
            return Ok(StepOutcome::TimedOut);
        }
        let (scenario, time_s) = (self.scenario, self.time_s);
        let avoidance = scenario.simulation.avoidance;
        for (i, obstacle) in scenario.obstacles.iter().enumerate() {
            (self.truth[i], self.truth_velocity[i]) = obstacle.state_at(time_s);
        }
        if avoidance {
            self.perception.update(
                self.step,
                time_s,
                &self.own,
                &scenario.obstacles,
                (&self.truth, &self.truth_velocity),
            );
        }
        let avoided: &[Obstacle] = &[];
        let seen = if avoidance {
            self.perception.estimates()
        } else {
            avoided
        };
        let destination = scenario.destination.position_ned_m;
        let plan = self
            .planner
            .plan(&self.own, &destination, seen)
            .map_err(|source| SimError::Plan { time_s, source })?;
        planned(self, &plan, observer);
        self.metrics.record_separation(
            time_s,
            self.mission.as_ref(),
            &self.own,
            &scenario.obstacles,
            &self.truth,
            &mut self.separation,
        );
        let target_obstacle = match plan.target {
            Target::Destination => None,
            Target::Obstacle { id, .. } => self.perception.obstacle_of(id),
        };
        observer.on_step(&StepRecord {
            step: self.step,
            time_s,
            ownship: &self.own,
            plan: &plan,
            estimates: seen,
            target_obstacle,
            views: self.perception.views(),
            obstacle_positions_ned_m: &self.truth,
            obstacle_velocities_ned_mps: &self.truth_velocity,
            normalized_separation_squared: &self.separation,
        });
        self.metrics.record_command(time_s, self.dt, &plan);

        let u = plan.acceleration_ned_mps2;
        let (next, exact) = fly(self, &u).map_err(Into::into)?;
        self.step += 1;
        Ok(self.advance_to(next, exact, &u, time_s))
    }

    /// The end of a step flown from `time_s` under the command `u`: `next`
    /// becomes the ownship's state, unless it crossed the destination's
    /// plane, whose crossing inside the step is then the arrival (`exact`:
    /// at constant forward speed, so found exactly; otherwise interpolated
    /// along the step).
    #[inline(always)]
    fn advance_to(
        &mut self,
        next: OwnshipState,
        exact: bool,
        u: &Vector3<f64>,
        time_s: f64,
    ) -> StepOutcome {
        let mission = self.mission.as_ref();
        let (own_m, destination_m) = (self.own_along_m, self.destination_along_m);
        let next_m = planner_x(mission, &next.position_ned_m.coords);
        if next_m >= destination_m {
            let own = &self.own;
            let (tau, crossing) = if exact {
                // Constant forward speed: the crossing inside the step is exact.
                let forward_mps = planner_x(mission, &own.velocity_ned_mps);
                let tau = (destination_m - own_m) / forward_mps;
                (tau, propagate(own, u, tau).position_ned_m)
            } else {
                let fraction = (destination_m - own_m) / (next_m - own_m);
                let fraction = if fraction.is_finite() {
                    fraction.clamp(0.0, 1.0)
                } else {
                    1.0
                };
                (
                    fraction * self.dt,
                    own.position_ned_m + (next.position_ned_m - own.position_ned_m) * fraction,
                )
            };
            let destination = self.scenario.destination.position_ned_m;
            self.metrics.arrival = Some((time_s + tau, (crossing - destination).norm()));
            self.done = true;
            return StepOutcome::Arrived;
        }
        self.own = next;
        self.own_along_m = next_m;
        self.time_s = self.step as f64 * self.dt;
        StepOutcome::Continue
    }

    /// This run as it was before its current step, flown from there on
    /// without avoidance under `scenario`: this run's scenario with
    /// `simulation.avoidance = false` (checked by [`crate::paired`], whose
    /// job this is). Valid only while every plan before this step was the
    /// one of no obstacles, bit for bit (so the flight was), and the
    /// planner's state is restored by
    /// [`SequentialPlanner::forget_obstacles`] (what the obstacles made of
    /// it is all it forgets). The perception starts afresh: a run without
    /// avoidance never senses.
    pub(crate) fn unmitigated_twin<'b>(
        &self,
        scenario: &'b Scenario,
    ) -> Result<Simulation<'b>, SimError> {
        let mut planner = self.planner.clone();
        planner.forget_obstacles();
        Ok(Simulation {
            scenario,
            warnings: scenario.validate()?,
            planner,
            perception: Perception::try_new(scenario).map_err(SimError::Perception)?,
            dt: self.dt,
            max_time_s: self.max_time_s,
            vehicle: self.vehicle,
            wind: self.wind.clone(),
            mission: self.mission,
            own: self.own,
            own_along_m: self.own_along_m,
            destination_along_m: self.destination_along_m,
            step: self.step,
            time_s: self.time_s,
            truth: self.truth.clone(),
            truth_velocity: self.truth_velocity.clone(),
            separation: self.separation.clone(),
            metrics: self.metrics.clone(),
            done: self.done,
        })
    }

    /// Flies the scenario's vehicle over the step under `u`, in the wind.
    #[inline(always)]
    fn fly_vehicle(&mut self, u: &Vector3<f64>) -> Result<(OwnshipState, bool), Infallible> {
        let u = *u;
        // The double integrator directly, in still air (the Monte Carlo's
        // every step: no dispatch, no wind); it flies the planner's finite
        // command exactly, which the metrics took as the acceleration flown.
        Ok(match (&mut self.vehicle, &mut self.wind) {
            (Vehicle::DoubleIntegrator(v), None) => (v.step_in_still_air(&u, self.dt), true),
            (vehicle, wind) => {
                let air = wind.as_ref().map_or(STILL_AIR, Wind::now_ned_mps);
                let flown = vehicle.step(&VehicleCommand::Acceleration(u), &air, self.dt);
                // The acceleration flown through the air; a gust moves the
                // aircraft over ground but is not its acceleration.
                self.metrics.record_flown(&flown);
                let air = match wind {
                    Some(wind) => {
                        let airspeed = (vehicle.ownship(&air).velocity_ned_mps - air).norm();
                        wind.advance(airspeed, self.dt);
                        wind.now_ned_mps()
                    }
                    None => air,
                };
                (vehicle.ownship(&air), false)
            }
        })
    }

    /// The scenario flown.
    pub fn scenario(&self) -> &Scenario {
        self.scenario
    }

    /// The guidance step, s.
    pub fn dt_s(&self) -> f64 {
        self.dt
    }

    /// The planner, in its state after the last step planned.
    pub fn planner(&self) -> &SequentialPlanner {
        &self.planner
    }

    fn final_outcome(&self) -> StepOutcome {
        if self.metrics.arrival.is_some() {
            StepOutcome::Arrived
        } else {
            StepOutcome::TimedOut
        }
    }

    /// The results of the run so far (its end, after the last step).
    pub fn summary(&self) -> RunSummary {
        self.metrics.summary(
            self.scenario,
            &self.warnings,
            self.step,
            self.time_s,
            self.dt,
            self.perception.stats(),
        )
    }
}
