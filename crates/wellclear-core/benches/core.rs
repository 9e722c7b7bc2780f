//! Criterion benchmarks of the per-step core: one obstacle assessment
//! (criticality plus aiming point) and one planning step with 1, 10 and 1000
//! obstacles; the assessment in each uncertainty mode, with a covariance;
//! one step of each vehicle model, turning and climbing.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]
#![allow(missing_docs)]

use std::hint::black_box;

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use nalgebra::{Matrix6, Point3, Vector3, Vector6};
use wellclear_core::Named;
use wellclear_core::OwnshipState;
use wellclear_core::assessment::{AssessmentOptions, Obstacle, ObstacleId, assess_obstacle};
use wellclear_core::ellipsoid::SafetyEllipsoid;
use wellclear_core::planner::{PlannerOptions, SequentialPlanner};
use wellclear_core::uncertainty::{UncertaintyMode, UncertaintyOptions};
use wellclear_core::vehicle::{Vehicle, VehicleCommand, VehicleConfig, VehicleModel};

fn ownship() -> OwnshipState {
    OwnshipState::new(Point3::new(1000.0, 0.0, 0.0), Vector3::new(32.0, 0.5, 0.5))
}

/// Scenario S's first obstacle, critical from the ownship state above.
fn critical_obstacle() -> Obstacle {
    Obstacle::exact(
        ObstacleId(0),
        Point3::new(2500.0, 100.0, -100.0),
        Vector3::zeros(),
        SafetyEllipsoid::try_new(Vector3::new(300.0, 250.0, 250.0)).unwrap(),
    )
}

/// Obstacles spread over the route, a few of them critical.
fn obstacles(count: usize) -> Vec<Obstacle> {
    (0..count)
        .map(|i| {
            let f = i as f64;
            Obstacle::exact(
                ObstacleId(i as u64),
                Point3::new(
                    1500.0 + 6000.0 * ((f * 0.618_034) % 1.0),
                    -2000.0 + 4000.0 * ((f * 0.414_214) % 1.0),
                    -300.0 + 600.0 * ((f * 0.732_051) % 1.0),
                ),
                Vector3::new(-10.0 * ((f * 0.1) % 1.0), 0.0, 0.0),
                SafetyEllipsoid::try_new(Vector3::new(300.0, 250.0, 100.0)).unwrap(),
            )
        })
        .collect()
}

fn bench_assessment(c: &mut Criterion) {
    let own = ownship();
    let obstacle = critical_obstacle();
    let options = AssessmentOptions::default();
    assert!(
        assess_obstacle(&own, &obstacle, 218.75, &options)
            .unwrap()
            .is_some()
    );
    c.bench_function("assess_obstacle/critical", |b| {
        b.iter(|| {
            assess_obstacle(
                black_box(&own),
                black_box(&obstacle),
                black_box(218.75),
                &options,
            )
        })
    });
    let clear = Obstacle {
        position_ned_m: Point3::new(2500.0, 3000.0, 0.0),
        ..obstacle
    };
    c.bench_function("assess_obstacle/not_critical", |b| {
        b.iter(|| {
            assess_obstacle(
                black_box(&own),
                black_box(&clear),
                black_box(218.75),
                &options,
            )
        })
    });
}

/// The assessment of a tracked obstacle (20 m, 0.5 m/s std per axis) in
/// each uncertainty mode, critical and not.
fn bench_uncertain_assessment(c: &mut Criterion) {
    let own = ownship();
    let covariance = Matrix6::from_diagonal(&Vector6::new(400.0, 400.0, 400.0, 0.25, 0.25, 0.25));
    let critical = Obstacle {
        covariance,
        ..critical_obstacle()
    };
    let clear = Obstacle {
        position_ned_m: Point3::new(2500.0, 3000.0, 0.0),
        ..critical
    };
    let mut group = c.benchmark_group("assess_uncertain");
    for mode in [
        UncertaintyMode::None,
        UncertaintyMode::Inflate,
        UncertaintyMode::Probability,
    ] {
        let options = AssessmentOptions {
            uncertainty: UncertaintyOptions {
                mode,
                ..UncertaintyOptions::default()
            },
            ..AssessmentOptions::default()
        };
        for (name, obstacle) in [("critical", &critical), ("not_critical", &clear)] {
            let expected = name == "critical";
            assert_eq!(
                assess_obstacle(&own, obstacle, 218.75, &options)
                    .unwrap()
                    .is_some(),
                expected,
                "{mode} {name}"
            );
            group.bench_function(BenchmarkId::new(mode.to_string(), name), |b| {
                b.iter(|| {
                    assess_obstacle(
                        black_box(&own),
                        black_box(obstacle),
                        black_box(218.75),
                        &options,
                    )
                })
            });
        }
    }
    group.finish();
}

fn bench_plan(c: &mut Criterion) {
    let own = ownship();
    let destination = Point3::new(8000.0, 250.0, -10.0);
    let mut group = c.benchmark_group("plan_step");
    for count in [1usize, 10, 1000] {
        let obstacles = if count == 1 {
            vec![critical_obstacle()]
        } else {
            obstacles(count)
        };
        let mut planner = SequentialPlanner::try_new(PlannerOptions::default()).unwrap();
        group.bench_with_input(
            BenchmarkId::from_parameter(count),
            &obstacles,
            |b, obstacles| {
                b.iter(|| {
                    planner.plan(
                        black_box(&own),
                        black_box(&destination),
                        black_box(obstacles),
                    )
                })
            },
        );
    }
    group.finish();
}

/// One step of each model under a command that turns, climbs and speeds
/// up (every response active; the fixed-wing's lateral demand within its
/// bank), in a wind, at the simulator's 15 Hz.
fn bench_vehicle_step(c: &mut Criterion) {
    let mut group = c.benchmark_group("vehicle_step");
    let wind = Vector3::new(3.0, -2.0, 0.0);
    // A turning, climbing, accelerating command, and straight flight (the
    // most common step of a Monte Carlo, whose unmitigated runs fly it).
    let turning = VehicleCommand::Acceleration(Vector3::new(0.5, 2.0, -0.5));
    let straight = VehicleCommand::Acceleration(Vector3::zeros());
    let cases = VehicleModel::ALL
        .iter()
        .map(|model| (*model, turning, model.name().to_owned()))
        .chain(std::iter::once((
            VehicleModel::FixedWing,
            straight,
            "fixed-wing straight".to_owned(),
        )));
    for (model, command, name) in cases {
        let start = OwnshipState::new(Point3::origin(), Vector3::new(14.0, 0.0, 0.0));
        let vehicle = Vehicle::try_new(&VehicleConfig::default_of(model), &start, &wind).unwrap();
        group.bench_function(name, |b| {
            let mut v = vehicle;
            b.iter(|| {
                v.step(black_box(&command), black_box(&wind), black_box(1.0 / 15.0));
                // Restart before the speed limits are reached (every 64
                // steps, 4 s), so each step does the same work.
                if v.ownship(&wind).position_ned_m.x > 60.0 {
                    v = vehicle;
                }
            });
        });
    }
    group.finish();
}

criterion_group!(
    benches,
    bench_assessment,
    bench_uncertain_assessment,
    bench_plan,
    bench_vehicle_step
);
criterion_main!(benches);
