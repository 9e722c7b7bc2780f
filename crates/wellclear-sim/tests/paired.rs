//! The paired runs of `wellclear_sim::paired`: the unmitigated twin, split
//! off the mitigated run at its first plan that differs from the plan
//! without obstacles, gives bit for bit what flying it alone gives,
//! whatever the vehicle, wind, frame, steering, switching and arrival.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use nalgebra::{Point3, Rotation3, Vector3};
use proptest::prelude::*;
use wellclear_core::OwnshipState;
use wellclear_core::assessment::AvoidanceShape;
use wellclear_core::ellipsoid::SafetyEllipsoid;
use wellclear_core::frame::GuidanceFrame;
use wellclear_core::planner::{Arrival, PlannerOptions, Switching};
use wellclear_core::steering::Steering;
use wellclear_core::vehicle::{VehicleConfig, VehicleModel};
use wellclear_sim::monitor::WellClearMonitor;
use wellclear_sim::paired::{MonitoredRun, PairedRuns, run_paired};
use wellclear_sim::scenario::{DestinationConfig, ObstacleConfig, SensingConfig, SimulationConfig};
use wellclear_sim::simulation::{Simulation, StepOutcome};
use wellclear_sim::wind::WindConfig;
use wellclear_sim::{NullObserver, Scenario, SimError, run};

/// What a pair's run must match: the summary and the monitor, to the bit
/// (`Debug` prints every float in full, and tells -0 from 0).
fn fingerprint(run: &MonitoredRun) -> String {
    format!("{:?} {:?}", run.summary, run.monitor.metrics())
}

/// `scenario` flown alone with a monitor.
fn flown_alone(scenario: &Scenario) -> String {
    let mut monitor = WellClearMonitor::new(scenario.obstacles.len());
    let summary = run(scenario, &mut monitor).unwrap();
    fingerprint(&MonitoredRun { summary, monitor })
}

/// The settings a case varies.
#[derive(Clone, Copy, Debug)]
struct Case {
    vehicle: VehicleModel,
    /// The mission's heading, degrees from north (0: the world frame).
    heading_deg: f64,
    gust_sigma_mps: f64,
    steering: Steering,
    switching: Switching,
    arrival: Arrival,
    /// The intruder: where it starts, ahead along the leg and to its
    /// right, m, and how fast it flies back along the leg, m/s.
    intruder_ahead_m: f64,
    intruder_right_m: f64,
    intruder_closing_mps: f64,
}

impl Case {
    fn head_on(vehicle: VehicleModel) -> Self {
        Self {
            vehicle,
            heading_deg: 0.0,
            gust_sigma_mps: 0.0,
            steering: Steering::Waypoint,
            switching: Switching::EveryStep,
            arrival: Arrival::ConstantSpeed,
            intruder_ahead_m: 3000.0,
            intruder_right_m: 50.0,
            intruder_closing_mps: 30.0,
        }
    }

    /// The mitigated scenario and its unmitigated twin.
    fn pair(&self) -> (Scenario, Scenario) {
        let speed_mps = match self.vehicle {
            VehicleModel::DoubleIntegrator => 32.0,
            VehicleModel::FixedWing => 22.0,
            VehicleModel::Multirotor => 10.0,
        };
        let turn = Rotation3::from_axis_angle(&Vector3::z_axis(), self.heading_deg.to_radians());
        let leg = turn * Vector3::x();
        let right = turn * Vector3::y();
        let intruder_start = Point3::from(
            leg * self.intruder_ahead_m
                + right * self.intruder_right_m
                + Vector3::new(0.0, 0.0, -20.0),
        );
        let safety = SafetyEllipsoid::try_new(Vector3::new(600.0, 600.0, 250.0)).unwrap();
        let mitigated = Scenario {
            name: "mitigated".into(),
            description: String::new(),
            planner: PlannerOptions {
                frame: if self.heading_deg == 0.0 {
                    GuidanceFrame::World
                } else {
                    GuidanceFrame::Leg
                },
                steering: self.steering,
                switching: self.switching,
                arrival: self.arrival,
                ..PlannerOptions::default()
            },
            simulation: SimulationConfig::default(),
            sensing: SensingConfig::default(),
            ownship: OwnshipState::new(Point3::origin(), leg * speed_mps),
            vehicle: VehicleConfig::default_of(self.vehicle),
            wind: WindConfig {
                mean_ned_mps: if self.gust_sigma_mps > 0.0 {
                    Vector3::new(1.0, -0.5, 0.0)
                } else {
                    Vector3::zeros()
                },
                gust_sigma_mps: self.gust_sigma_mps,
                ..WindConfig::default()
            },
            destination: DestinationConfig::at(Point3::from(
                leg * (speed_mps * 120.0) + Vector3::new(0.0, 0.0, -60.0),
            )),
            obstacles: vec![ObstacleConfig::constant_velocity(
                "intruder",
                intruder_start,
                -leg * self.intruder_closing_mps,
                safety,
            )],
        };
        let mut unmitigated = mitigated.clone();
        unmitigated.name = "unmitigated".into();
        unmitigated.simulation.avoidance = false;
        unmitigated.planner.assessment.shape = AvoidanceShape::Sphere;
        (mitigated, unmitigated)
    }

    /// Flies the pair both ways; returns the pair.
    fn check(&self) -> PairedRuns {
        let (mitigated, unmitigated) = self.pair();
        let pair = run_paired(&mitigated, &unmitigated).unwrap();
        assert_eq!(
            fingerprint(&pair.mitigated),
            flown_alone(&mitigated),
            "{self:?}"
        );
        assert_eq!(
            fingerprint(&pair.unmitigated),
            flown_alone(&unmitigated),
            "{self:?}"
        );
        pair
    }
}

#[test]
fn a_head_on_pair_splits_at_the_first_threat_and_matches_its_runs_alone() {
    for vehicle in [
        VehicleModel::DoubleIntegrator,
        VehicleModel::Multirotor,
        VehicleModel::FixedWing,
    ] {
        let pair = Case::head_on(vehicle).check();
        let split_s = pair.split_time_s;
        // Every-step switching of the paper: the first threat is the
        // first maneuver, and the unmitigated run never maneuvers.
        let first = pair.mitigated.summary.first_maneuver_time_s.unwrap();
        assert_eq!(split_s, first, "{vehicle}");
        assert!(!pair.unmitigated.summary.maneuvered);
        assert!(pair.unmitigated.summary.min_normalized_separation < Some(0.2));
    }
}

#[test]
fn a_pair_without_a_threat_splits_at_the_end() {
    let case = Case {
        intruder_right_m: 8000.0,
        ..Case::head_on(VehicleModel::FixedWing)
    };
    let pair = case.check();
    let split_s = pair.split_time_s;
    assert!(!pair.mitigated.summary.maneuvered);
    // At its last step, the one that arrived.
    let flight_time_s = pair.mitigated.summary.flight_time_s;
    assert!(split_s <= flight_time_s && split_s > flight_time_s - 1.0 / 75.0);
    assert_eq!(
        split_s,
        (pair.mitigated.summary.steps - 1) as f64 * (1.0 / 75.0)
    );
}

/// The first time the planner of `scenario`, flown alone, is threatened.
fn first_threat_s(scenario: &Scenario) -> Option<f64> {
    let mut simulation = Simulation::try_new(scenario).unwrap();
    let mut threat_s = None;
    while simulation.step(&mut NullObserver).unwrap() == StepOutcome::Continue {
        if threat_s.is_none() && simulation.planner().threatened() {
            threat_s = Some(simulation.time_s());
        }
    }
    threat_s
}

/// An intruder overtaking from behind: a threat whose aiming points lie
/// behind the ownship, which waypoint steering cannot fly to.
fn overtaking(heading_deg: f64) -> Case {
    Case {
        heading_deg,
        intruder_ahead_m: -1500.0,
        intruder_right_m: 100.0,
        intruder_closing_mps: -40.0,
        ..Case::head_on(VehicleModel::FixedWing)
    }
}

/// Regression test of the split: the overtaking intruder's threat changes
/// no plan, every one stays the destination's. The twin was split off at
/// that first threat and flown on for the rest of the run; it is now the
/// mitigated run itself, in the world frame and in a leg's.
#[test]
fn a_threat_that_changes_no_plan_splits_at_the_end() {
    for heading_deg in [0.0, 40.0] {
        let case = overtaking(heading_deg);
        let threat_s = first_threat_s(&case.pair().0).expect("the overtaker is a threat");
        let pair = case.check();
        assert!(!pair.mitigated.summary.maneuvered);
        let last_s = (pair.mitigated.summary.steps - 1) as f64 * (1.0 / 75.0);
        assert_eq!(pair.split_time_s, last_s, "threat at {threat_s} s");
        assert!(threat_s < last_s - 10.0, "threat at {threat_s} s");
    }
}

/// A threat that changes no plan (the overtaker), then one that does (a
/// head-on intruder met later): the twin is split at the second, after
/// steps shared under the first, and both runs are their runs alone.
#[test]
fn a_pair_splits_at_the_first_changed_plan_after_a_threat_that_changed_none() {
    let (mut mitigated, mut unmitigated) = overtaking(40.0).pair();
    let leg = Rotation3::from_axis_angle(&Vector3::z_axis(), 40f64.to_radians()) * Vector3::x();
    let head_on = ObstacleConfig::constant_velocity(
        "head-on",
        Point3::from(leg * 5500.0 + Vector3::new(0.0, 0.0, -20.0)),
        -leg * 30.0,
        SafetyEllipsoid::try_new(Vector3::new(600.0, 600.0, 250.0)).unwrap(),
    );
    for scenario in [&mut mitigated, &mut unmitigated] {
        scenario.obstacles.push(head_on.clone());
    }
    let threat_s = first_threat_s(&mitigated).unwrap();
    let pair = run_paired(&mitigated, &unmitigated).unwrap();
    assert_eq!(fingerprint(&pair.mitigated), flown_alone(&mitigated));
    assert_eq!(fingerprint(&pair.unmitigated), flown_alone(&unmitigated));
    let first_maneuver_s = pair.mitigated.summary.first_maneuver_time_s.unwrap();
    assert_eq!(pair.split_time_s, first_maneuver_s);
    assert!(
        threat_s + 5.0 < pair.split_time_s,
        "threat at {threat_s} s, split at {} s",
        pair.split_time_s
    );
}

#[test]
fn a_pair_timed_out_without_a_threat_splits_at_its_last_step() {
    let case = Case {
        intruder_right_m: 8000.0,
        ..Case::head_on(VehicleModel::Multirotor)
    };
    let (mut mitigated, mut unmitigated) = case.pair();
    for scenario in [&mut mitigated, &mut unmitigated] {
        scenario.simulation.max_time_s = Some(30.0);
    }
    let pair = run_paired(&mitigated, &unmitigated).unwrap();
    assert_eq!(fingerprint(&pair.mitigated), flown_alone(&mitigated));
    assert_eq!(fingerprint(&pair.unmitigated), flown_alone(&unmitigated));
    assert!(!pair.unmitigated.summary.reached_destination);
    assert!(pair.split_time_s > 30.0 && pair.split_time_s < 30.0 + 1.0 / 75.0);
}

/// Each option off the paper's, alone, on a head-on fixed-wing encounter:
/// split in the middle of the run, and both runs their runs alone.
#[test]
fn each_option_splits_mid_run_and_matches_its_runs_alone() {
    let base = Case {
        intruder_ahead_m: 5000.0,
        ..Case::head_on(VehicleModel::FixedWing)
    };
    let cases = [
        Case {
            steering: Steering::Velocity,
            ..base
        },
        Case {
            steering: Steering::Velocity,
            switching: Switching::Hysteresis,
            ..base
        },
        Case {
            switching: Switching::Latched,
            ..base
        },
        Case {
            switching: Switching::Hysteresis,
            ..base
        },
        Case {
            arrival: Arrival::Paced,
            ..base
        },
        Case {
            gust_sigma_mps: 1.5,
            ..base
        },
        Case {
            heading_deg: 40.0,
            ..base
        },
        Case {
            heading_deg: -100.0,
            steering: Steering::Velocity,
            vehicle: VehicleModel::Multirotor,
            intruder_ahead_m: 3000.0,
            ..base
        },
    ];
    for case in cases {
        let split_s = case.check().split_time_s;
        assert!(split_s > 1.0 && split_s < 90.0, "{case:?}: {split_s}");
    }
}

#[test]
fn scenarios_that_are_not_a_pair_are_refused() {
    let (mitigated, unmitigated) = Case::head_on(VehicleModel::FixedWing).pair();
    let refused = |m: &Scenario, u: &Scenario| run_paired(m, u).unwrap_err();
    assert_eq!(
        refused(&mitigated, &mitigated),
        SimError::NotPaired("the unmitigated run avoids")
    );
    assert_eq!(
        refused(&unmitigated, &unmitigated),
        SimError::NotPaired("the mitigated run does not avoid")
    );
    let mut other = unmitigated.clone();
    other.ownship.velocity_ned_mps.x += 1.0;
    assert_eq!(
        refused(&mitigated, &other),
        SimError::NotPaired("ownship differs")
    );
    let mut other = unmitigated.clone();
    other.planner.steering = Steering::Velocity;
    assert_eq!(
        refused(&mitigated, &other),
        SimError::NotPaired("planner differs")
    );
    let mut other = unmitigated.clone();
    other.sensing.seed += 1;
    assert_eq!(
        refused(&mitigated, &other),
        SimError::NotPaired("sensing differs")
    );
    let mut other = unmitigated;
    other.obstacles[0].wingspan_m += 1.0;
    assert_eq!(
        refused(&mitigated, &other),
        SimError::NotPaired("obstacles differ")
    );
    // An invalid scenario is its own error, not a mismatch.
    let (mut bad, mut bad_twin) = Case::head_on(VehicleModel::FixedWing).pair();
    bad.ownship.velocity_ned_mps.y = f64::NAN;
    bad_twin.ownship.velocity_ned_mps.y = f64::NAN;
    assert!(matches!(refused(&bad, &bad_twin), SimError::Scenario(_)));
    assert_eq!(
        SimError::NotPaired("ownship differs").to_string(),
        "not a mitigated and an unmitigated run of one scenario: ownship differs"
    );
}

fn case() -> impl Strategy<Value = Case> {
    (
        prop_oneof![
            Just(VehicleModel::DoubleIntegrator),
            Just(VehicleModel::Multirotor),
            Just(VehicleModel::FixedWing)
        ],
        prop_oneof![Just(0.0), -180.0..180.0],
        prop_oneof![Just(0.0), 0.5..2.0],
        prop_oneof![Just(Steering::Waypoint), Just(Steering::Velocity)],
        prop_oneof![
            Just(Switching::EveryStep),
            Just(Switching::Latched),
            Just(Switching::Hysteresis)
        ],
        prop_oneof![Just(Arrival::ConstantSpeed), Just(Arrival::Paced)],
        (1500.0..4000.0, -1500.0..1500.0, -10.0..40.0),
    )
        .prop_map(
            |(
                vehicle,
                heading_deg,
                gust,
                steering,
                switching,
                arrival,
                (ahead, right, closing),
            )| Case {
                vehicle,
                heading_deg,
                gust_sigma_mps: gust,
                steering,
                switching,
                arrival,
                intruder_ahead_m: ahead,
                intruder_right_m: right,
                intruder_closing_mps: closing,
            },
        )
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(96))]

    /// Whatever the settings and the geometry (threat or not, a fixed-wing
    /// turned past 90°, an intruder overtaken), both runs of a pair are
    /// the runs alone.
    #[test]
    fn both_runs_of_a_pair_are_their_runs_alone(case in case()) {
        case.check();
    }
}
