//! The leg frame (issue 9 §1): a mission flown along any heading gives the
//! results of the same mission flown north.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use nalgebra::{Rotation3, Vector3};
use wellclear_core::frame::GuidanceFrame;
use wellclear_core::guidance::GuidanceLaw;
use wellclear_core::vehicle::{MultirotorConfig, VehicleConfig};
use wellclear_io::builtin;
use wellclear_sim::scenario::{ObstacleMotion, Scenario};
use wellclear_sim::{NullObserver, RunSummary, run};

/// `scenario` turned about the vertical through the origin by `angle_deg`.
fn turned(scenario: &Scenario, angle_deg: f64) -> Scenario {
    let r = Rotation3::from_axis_angle(&Vector3::z_axis(), angle_deg.to_radians());
    let mut s = scenario.clone();
    s.ownship.position_ned_m = r * s.ownship.position_ned_m;
    s.ownship.velocity_ned_mps = r * s.ownship.velocity_ned_mps;
    s.destination.position_ned_m = r * s.destination.position_ned_m;
    for obstacle in &mut s.obstacles {
        match &mut obstacle.motion {
            ObstacleMotion::ConstantVelocity {
                position_ned_m,
                velocity_ned_mps,
            } => {
                *position_ned_m = r * *position_ned_m;
                *velocity_ned_mps = r * *velocity_ned_mps;
            }
            ObstacleMotion::Path(_) => panic!("the built-ins have no sampled paths"),
        }
    }
    s
}

/// `a` and `b` agree to 10⁻⁹ relative to `scale`.
fn close_to(a: f64, b: f64, scale: f64, what: &str) {
    assert!((a - b).abs() <= 1e-9 * scale, "{what}: {a} vs {b}");
}

fn close(a: f64, b: f64, what: &str) {
    close_to(a, b, a.abs().max(b.abs()), what);
}

fn assert_same(north: &RunSummary, turned: &RunSummary, leg_m: f64, label: &str) {
    close(north.cost, turned.cost, &format!("{label} cost"));
    // The arrival error is millimetres, the difference of positions some
    // kilometres from the origin: relative to the leg, where positions are
    // known to rounding.
    close_to(
        north.arrival_error_m.unwrap(),
        turned.arrival_error_m.unwrap(),
        leg_m,
        &format!("{label} arrival error"),
    );
    close(
        north.max_acceleration_mps2,
        turned.max_acceleration_mps2,
        &format!("{label} max acceleration"),
    );
    assert_eq!(north.steps, turned.steps, "{label}");
    assert_eq!(north.target_switches, turned.target_switches, "{label}");
    for (a, b) in north.obstacles.iter().zip(&turned.obstacles) {
        let what = format!("{label} obstacle {}", a.id);
        close(
            a.min_normalized_separation,
            b.min_normalized_separation,
            &what,
        );
        close(a.min_distance_m, b.min_distance_m, &what);
    }
}

/// Every built-in, both laws, the double integrator and the multirotor, in
/// the leg frame and without noise: turned by any angle, the same cost,
/// separations and arrival error to 10⁻⁹.
#[test]
fn a_turned_mission_gives_the_same_results() {
    for name in ["S", "D", "H", "A"] {
        let (mut scenario, _) = builtin(name).unwrap().unwrap();
        scenario.planner.frame = GuidanceFrame::Leg;
        // H's and A's legs end exactly on a step (500 m and 200 m at 10 m/s
        // and 75 Hz): whether that step arrives turns on the last bit of the
        // crossing, and a run one step longer costs one more step's
        // command. 0.1 m further, no step lands on the destination.
        scenario.destination.position_ned_m.x += 0.1;
        let scenario = scenario.without_noise();
        for vehicle in [
            VehicleConfig::DoubleIntegrator,
            VehicleConfig::Multirotor(MultirotorConfig::default()),
        ] {
            if matches!(vehicle, VehicleConfig::Multirotor(_)) && (name == "S" || name == "D") {
                // 32 m/s is beyond the multirotor's 12 m/s.
                continue;
            }
            for law in [
                GuidanceLaw::ProportionalNavigation,
                GuidanceLaw::OptimalRendezvous,
            ] {
                let mut s = scenario.clone();
                s.vehicle = vehicle;
                s.planner.law = law;
                let north = run(&s, &mut NullObserver).unwrap();
                assert!(north.reached_destination, "{name} {law}");
                for angle_deg in [37.0, 90.0, 180.0, -123.4] {
                    let label = format!("{name} {law} {} {angle_deg}°", vehicle.model());
                    let turned = run(&turned(&s, angle_deg), &mut NullObserver).unwrap();
                    let leg_m = (s.destination.position_ned_m - s.ownship.position_ned_m).norm();
                    assert_same(&north, &turned, leg_m, &label);
                }
            }
        }
    }
}

/// The world frame is the paper's: turned, a mission flies north-relative
/// axes and its results change (which is why S and D keep it, and why a
/// file can ask for it).
#[test]
fn the_world_frame_is_not_turned_with_the_mission() {
    let (scenario, _) = builtin("S").unwrap().unwrap();
    assert_eq!(scenario.planner.frame, GuidanceFrame::World);
    let scenario = scenario.without_noise();
    let mut leg = scenario.clone();
    leg.planner.frame = GuidanceFrame::Leg;
    let world = run(&scenario, &mut NullObserver).unwrap();
    let along_leg = run(&leg, &mut NullObserver).unwrap();
    // S's leg is 1.8° off north: the leg frame turns its ellipsoids and
    // its forward axis, and the cost moves.
    assert!((world.cost - along_leg.cost).abs() > 1e-6 * world.cost);
    // Turned by 100°, the destination is no longer north of the ownship:
    // the world frame refuses it rather than fly it wrongly.
    let error = run(&turned(&scenario, 100.0), &mut NullObserver).unwrap_err();
    assert!(error.to_string().contains("world frame"), "{error}");
}

/// H and A fly legs along +x from the origin: the leg frame is the
/// identity there, and their results are those of the world frame bit for
/// bit.
#[test]
fn a_northbound_leg_is_the_world_frame_bit_for_bit() {
    for name in ["H", "A"] {
        let (scenario, _) = builtin(name).unwrap().unwrap();
        assert_eq!(scenario.planner.frame, GuidanceFrame::Leg, "{name}");
        let mut world = scenario.clone();
        world.planner.frame = GuidanceFrame::World;
        let a = run(&scenario, &mut NullObserver).unwrap();
        let b = run(&world, &mut NullObserver).unwrap();
        assert_eq!(a.cost.to_bits(), b.cost.to_bits(), "{name}");
        assert_eq!(a.obstacles, b.obstacles, "{name}");
    }
}
