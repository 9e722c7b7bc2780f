//! `Simulation::step_flown_by`: the ownship flown outside the simulator by
//! a `Flight` (the AirSim bridge's way in). A flight that flies the
//! scenario's own vehicle gives the simulator's run bit for bit; the
//! flight's failures and non-finite states end the step with an error.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use nalgebra::{Point3, Vector3};
use wellclear_core::OwnshipState;
use wellclear_core::ellipsoid::SafetyEllipsoid;
use wellclear_core::planner::PlannerOptions;
use wellclear_core::vehicle::{Vehicle, VehicleCommand, VehicleConfig, VehicleModel};
use wellclear_sim::scenario::{DestinationConfig, ObstacleConfig, SensingConfig, SimulationConfig};
use wellclear_sim::wind::WindConfig;
use wellclear_sim::{
    Flight, FlightStep, NullObserver, Scenario, SimError, Simulation, StepOutcome, run,
};

/// A multirotor on a head-on intruder, which it must avoid.
fn head_on() -> Scenario {
    Scenario {
        name: "head-on".into(),
        description: String::new(),
        planner: PlannerOptions::default(),
        simulation: SimulationConfig::default(),
        sensing: SensingConfig::default(),
        ownship: OwnshipState::new(Point3::origin(), Vector3::new(10.0, 0.0, 0.0)),
        vehicle: VehicleConfig::default_of(VehicleModel::Multirotor),
        wind: WindConfig::default(),
        destination: DestinationConfig::at(Point3::new(800.0, 0.0, 0.0)),
        obstacles: vec![ObstacleConfig::constant_velocity(
            "intruder",
            Point3::new(600.0, 5.0, 0.0),
            Vector3::new(-10.0, 0.0, 0.0),
            SafetyEllipsoid::try_new(Vector3::new(50.0, 50.0, 20.0)).unwrap(),
        )],
    }
}

/// The scenario's vehicle, flown outside: what the simulator does inside.
struct OwnVehicle {
    vehicle: Vehicle,
    steps: usize,
    intruder_seen_at_start_m: Option<Point3<f64>>,
}

impl Flight for OwnVehicle {
    fn fly(&mut self, step: &FlightStep<'_>) -> Result<OwnshipState, String> {
        if self.steps == 0 {
            self.intruder_seen_at_start_m = step.obstacle_positions_ned_m.first().copied();
        }
        self.steps += 1;
        let still = Vector3::zeros();
        self.vehicle.step(
            &VehicleCommand::Acceleration(*step.acceleration_ned_mps2),
            &still,
            step.dt_s,
        );
        Ok(self.vehicle.ownship(&still))
    }
}

#[test]
fn a_flight_of_the_scenarios_own_vehicle_is_the_simulators_run_bit_for_bit() {
    let scenario = head_on();
    let alone = run(&scenario, &mut NullObserver).unwrap();
    assert!(alone.maneuvered && alone.reached_destination);
    let vehicle =
        Vehicle::try_new(&scenario.vehicle, &scenario.ownship, &Vector3::zeros()).unwrap();
    let mut flight = OwnVehicle {
        vehicle,
        steps: 0,
        intruder_seen_at_start_m: None,
    };
    let mut simulation = Simulation::try_new(&scenario).unwrap();
    simulation.start_from(scenario.ownship).unwrap();
    while simulation
        .step_flown_by(&mut NullObserver, &mut flight)
        .unwrap()
        == StepOutcome::Continue
    {}
    assert_eq!(format!("{:?}", simulation.summary()), format!("{alone:?}"));
    assert_eq!(flight.steps as u64, alone.steps);
    assert_eq!(
        flight.intruder_seen_at_start_m,
        Some(Point3::new(600.0, 5.0, 0.0))
    );
}

#[test]
fn the_run_starts_where_the_flight_is() {
    let scenario = head_on();
    let mut simulation = Simulation::try_new(&scenario).unwrap();
    let start = OwnshipState::new(Point3::new(-3.0, 1.0, 0.5), Vector3::new(9.5, 0.2, 0.0));
    simulation.start_from(start).unwrap();
    assert_eq!(*simulation.ownship(), start);
    let nan = OwnshipState::new(Point3::new(f64::NAN, 0.0, 0.0), Vector3::zeros());
    assert!(matches!(
        simulation.start_from(nan),
        Err(SimError::Flight { .. })
    ));
    let vehicle = Vehicle::try_new(&scenario.vehicle, &start, &Vector3::zeros()).unwrap();
    let mut flight = OwnVehicle {
        vehicle,
        steps: 0,
        intruder_seen_at_start_m: None,
    };
    simulation
        .step_flown_by(&mut NullObserver, &mut flight)
        .unwrap();
    let late = simulation.start_from(start).unwrap_err().to_string();
    assert!(late.contains("before the first step"), "{late}");
}

/// The arrival inside a step is found from where the run started, even
/// when that is not the scenario's start: a start 0.1 m short of the
/// destination, at 10 m/s, arrives 0.01 s in (not a step's fraction
/// measured from the scenario's start, 800 m back).
#[test]
fn an_arrival_is_timed_from_the_state_the_run_started_from() {
    let mut scenario = head_on();
    scenario.obstacles.clear();
    let mut simulation = Simulation::try_new(&scenario).unwrap();
    let start = OwnshipState::new(Point3::new(799.9, 0.0, 0.0), Vector3::new(10.0, 0.0, 0.0));
    simulation.start_from(start).unwrap();
    let vehicle = Vehicle::try_new(&scenario.vehicle, &start, &Vector3::zeros()).unwrap();
    let mut flight = OwnVehicle {
        vehicle,
        steps: 0,
        intruder_seen_at_start_m: None,
    };
    let outcome = simulation
        .step_flown_by(&mut NullObserver, &mut flight)
        .unwrap();
    assert_eq!(outcome, StepOutcome::Arrived);
    let summary = simulation.summary();
    assert!(
        (summary.flight_time_s - 0.01).abs() < 1e-6,
        "{}",
        summary.flight_time_s
    );
    assert!(summary.reached_destination);
}

/// A flight that fails at its third step, or reports a NaN there.
struct Failing {
    steps: usize,
    nan: bool,
}

impl Flight for Failing {
    fn fly(&mut self, step: &FlightStep<'_>) -> Result<OwnshipState, String> {
        self.steps += 1;
        match (self.steps, self.nan) {
            (3, false) => Err("the link went down".into()),
            (3, true) => Ok(OwnshipState::new(
                Point3::new(f64::NAN, 0.0, 0.0),
                Vector3::zeros(),
            )),
            _ => Ok(OwnshipState::new(
                step.ownship.position_ned_m + step.ownship.velocity_ned_mps * step.dt_s,
                step.ownship.velocity_ned_mps,
            )),
        }
    }
}

#[test]
fn a_failing_flight_ends_the_step_with_its_reason_and_the_run_so_far_is_kept() {
    for nan in [false, true] {
        let scenario = head_on();
        let mut simulation = Simulation::try_new(&scenario).unwrap();
        let mut flight = Failing { steps: 0, nan };
        for _ in 0..2 {
            assert_eq!(
                simulation
                    .step_flown_by(&mut NullObserver, &mut flight)
                    .unwrap(),
                StepOutcome::Continue
            );
        }
        let error = simulation
            .step_flown_by(&mut NullObserver, &mut flight)
            .unwrap_err();
        let SimError::Flight { time_s, message } = &error else {
            panic!("{error:?}");
        };
        assert_eq!(*time_s, 2.0 / scenario.simulation.rate_hz);
        let expected = if nan {
            "non-finite state"
        } else {
            "the link went down"
        };
        assert!(message.contains(expected), "{message}");
        // The steps before the failure are kept; the failed one is not.
        let summary = simulation.summary();
        assert_eq!(summary.steps, 2);
        assert!(summary.incomplete.is_none());
        assert!(simulation.ownship().is_finite());
    }
}
