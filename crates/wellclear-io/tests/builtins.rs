//! The acceptance criteria of the paper's reproduction on every built-in
//! scenario: with SPN and SOR, with and without noise, the ownship reaches the
//! destination within 2 m, keeps a normalized separation of at least 0.99
//! without noise and 0.95 with noise.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use wellclear_core::guidance::GuidanceLaw;
use wellclear_io::{BUILTINS, builtin};
use wellclear_sim::{NullObserver, Scenario, run};

#[test]
fn every_builtin_reaches_its_destination_well_clear() {
    for (name, _) in BUILTINS {
        let (base, _) = builtin(name).unwrap().unwrap();
        assert_acceptance(&base, name);
    }
}

/// The acceptance criteria, with both laws: noise-free and with noise
/// seeds 1–3, `base` reaches its destination within 2 m, maneuvers and
/// keeps its normalized separation ≥ 0.99 (noise-free) or ≥ 0.95.
fn assert_acceptance(base: &Scenario, name: &str) {
    for law in [
        GuidanceLaw::ProportionalNavigation,
        GuidanceLaw::OptimalRendezvous,
    ] {
        let mut scenario = base.clone();
        scenario.planner.law = law;
        let mut cases = vec![(scenario.clone().without_noise(), 0.99)];
        for seed in 1..=3 {
            let mut noisy = scenario.clone();
            noisy.sensing.seed = seed;
            cases.push((noisy, 0.95));
        }
        for (case, threshold) in cases {
            let r = run(&case, &mut NullObserver).unwrap();
            let label = format!("{name} {}", r.label());
            assert!(r.reached_destination, "{label}: {r:?}");
            assert!(r.arrival_error_m.unwrap() < 2.0, "{label}: {r:?}");
            let separation = r.min_normalized_separation.unwrap();
            assert!(separation >= threshold, "{label}: separation {separation}");
            assert!(r.maneuvered, "{label}: no maneuver");
            assert!(r.cost.is_finite() && r.max_acceleration_mps2.is_finite());
        }
    }
}

/// The noise-free costs of the README's reproduction table, bit for bit.
/// These runs use only `+ − × ÷` and `√`, which IEEE 754 rounds exactly, so
/// the values are the same on every platform. A speed change must keep them;
/// a change of method that moves them must re-measure the README.
#[test]
fn noise_free_costs_of_the_readme_are_reproduced_exactly() {
    let expected = [
        ("S", GuidanceLaw::ProportionalNavigation, 1.8366635705182741),
        ("S", GuidanceLaw::OptimalRendezvous, 3.259280907274821),
        ("D", GuidanceLaw::ProportionalNavigation, 12.066250555041869),
        ("D", GuidanceLaw::OptimalRendezvous, 50.62703913715925),
    ];
    for (name, law, cost) in expected {
        let (mut scenario, _) = builtin(name).unwrap().unwrap();
        scenario.planner.law = law;
        let r = run(&scenario.without_noise(), &mut NullObserver).unwrap();
        assert_eq!(r.cost, cost, "{name} {law}");
    }
}

/// The README table's `position` rows (S and D with the paper's noise and
/// the velocity estimated by the tracker, `demo --sensor position`): the
/// cost of the base-seed run, whose noise that sensor cannot switch off.
/// The noise's rare ziggurat tail draws call `ln` and `exp`, which a
/// platform's libm may round differently in the last bit, hence a relative
/// tolerance instead of bit equality; any change of the tracker's
/// arithmetic shows far above it.
#[test]
fn position_sensor_costs_of_the_readme_are_reproduced() {
    use wellclear_sense::SensorConfig;
    use wellclear_sense::kind::SensorKind;
    let expected = [
        ("S", GuidanceLaw::ProportionalNavigation, 3.593503504295626),
        ("S", GuidanceLaw::OptimalRendezvous, 2.430098633441782),
        ("D", GuidanceLaw::ProportionalNavigation, 36.812821269103836),
        ("D", GuidanceLaw::OptimalRendezvous, 46.05440003985101),
    ];
    for (name, law, cost) in expected {
        let (mut scenario, _) = builtin(name).unwrap().unwrap();
        scenario.planner.law = law;
        scenario.sensing.sensors = vec![SensorConfig::default_of(SensorKind::Position)];
        scenario.validate().unwrap();
        let r = run(&scenario.without_noise(), &mut NullObserver).unwrap();
        assert!(
            ((r.cost - cost) / cost).abs() < 1e-9,
            "{name} {law}: {} against {cost}",
            r.cost
        );
        assert!(r.reached_destination, "{name} {law}");
    }
}

/// Experiment 2 of the README (issue 9 §3, return to course): with
/// `switching = "hysteresis"` SOR no longer chatters along the cone's edge
/// (1 486 target switches in S, 2 074 in D, every step), and costs less;
/// both laws stay outside the inflated ellipsoids. Noise-free, so exact.
#[test]
fn hysteresis_ends_the_sor_chattering_of_the_readme() {
    use wellclear_core::planner::Switching;
    let expected = [
        (
            "S",
            GuidanceLaw::ProportionalNavigation,
            4,
            1.9586335140097817,
        ),
        ("S", GuidanceLaw::OptimalRendezvous, 4, 0.809153642852683),
        (
            "D",
            GuidanceLaw::ProportionalNavigation,
            2,
            12.330345669923236,
        ),
        ("D", GuidanceLaw::OptimalRendezvous, 2, 15.854643968287144),
    ];
    for (name, law, switches, cost) in expected {
        let (mut scenario, _) = builtin(name).unwrap().unwrap();
        scenario.planner.law = law;
        let every_step = run(&scenario.clone().without_noise(), &mut NullObserver).unwrap();
        scenario.planner.switching = Switching::Hysteresis;
        let r = run(&scenario.without_noise(), &mut NullObserver).unwrap();
        assert_eq!(
            (r.target_switches, r.cost),
            (switches, cost),
            "{name} {law}"
        );
        assert!(
            r.min_normalized_separation.unwrap() >= 1.0099,
            "{name} {law}: {r:?}"
        );
        if law == GuidanceLaw::OptimalRendezvous {
            assert!(every_step.target_switches > 1000, "{name}: {every_step:?}");
            assert!(r.cost < every_step.cost / 3.0, "{name}");
        }
    }
}

/// The README's mixed reading of a moving obstacle (issue 9 §3): the
/// relative motion in the test and Eq. 28, the aiming point flown to as if
/// fixed. D's intruder then gets into its ellipsoid; S (static obstacles)
/// is unchanged.
#[test]
fn the_mixed_reading_lets_d_intruder_in_and_leaves_s_alone() {
    use wellclear_core::assessment::MovingObstacleModel;
    for (name, law, separation, cost) in [
        ("D", GuidanceLaw::ProportionalNavigation, 0.909, 860.259),
        ("D", GuidanceLaw::OptimalRendezvous, 0.976, 522.052),
    ] {
        let (mut scenario, _) = builtin(name).unwrap().unwrap();
        scenario.planner.law = law;
        scenario.planner.assessment.moving_obstacles = MovingObstacleModel::Mixed;
        let r = run(&scenario.without_noise(), &mut NullObserver).unwrap();
        let close = |a: f64, b: f64, tolerance: f64| (a - b).abs() <= tolerance;
        assert!(
            close(r.min_normalized_separation.unwrap(), separation, 1e-3),
            "{r:?}"
        );
        assert!(close(r.cost, cost, 1e-3), "{name} {law}: {}", r.cost);
    }
    let (scenario, _) = builtin("S").unwrap().unwrap();
    let mut mixed = scenario.clone();
    mixed.planner.assessment.moving_obstacles = MovingObstacleModel::Mixed;
    let paper = run(&scenario.without_noise(), &mut NullObserver).unwrap();
    let mixed = run(&mixed.without_noise(), &mut NullObserver).unwrap();
    assert_eq!(paper.cost, mixed.cost);
}

/// Issue 9 §5: H and A flown by the multirotor, as the paper's AirSim
/// quadcopter flew them, meet the acceptance criteria above once the
/// arrival is paced to its climb and descent rates (at constant speed it
/// arrives 6.5 m above H's destination: PX4's 1.5 m/s descent limit).
#[test]
fn h_and_a_fly_the_multirotor_well_clear_with_a_paced_arrival() {
    use wellclear_core::planner::Arrival;
    use wellclear_core::vehicle::{VehicleConfig, VehicleModel};
    for name in ["H", "A"] {
        let (mut base, _) = builtin(name).unwrap().unwrap();
        base.vehicle = VehicleConfig::default_of(VehicleModel::Multirotor);
        base.planner.arrival = Arrival::Paced;
        assert_acceptance(&base, &format!("{name} multirotor"));
        // The README's multirotor rows, noise-free (the multirotor's
        // response calls `exp`, which a platform's libm may round
        // differently in the last bit: relative 1e-9).
        for (law, cost) in [
            (
                GuidanceLaw::ProportionalNavigation,
                if name == "H" {
                    2.281876897354729
                } else {
                    11.31116828831593
                },
            ),
            (
                GuidanceLaw::OptimalRendezvous,
                if name == "H" {
                    3.9818163437832865
                } else {
                    10.968535143922235
                },
            ),
        ] {
            let mut scenario = base.clone();
            scenario.planner.law = law;
            let r = run(&scenario.without_noise(), &mut NullObserver).unwrap();
            assert!(
                (r.cost - cost).abs() <= 1e-9 * cost,
                "{name} {law}: {}",
                r.cost
            );
        }
        // The regression: at constant speed H's noisy runs arrive high.
        let mut constant = base.clone();
        constant.planner.arrival = Arrival::ConstantSpeed;
        constant.sensing.seed = 1;
        let r = run(&constant, &mut NullObserver).unwrap();
        if name == "H" {
            assert!(r.arrival_error_m.unwrap() > 5.0, "{r:?}");
        }
    }
}

/// Issue 9 §5, S and D with the limited vehicles (the README's rows): the
/// fixed-wing, its top speed raised to 35 m/s for their 32 m/s, reaches
/// S's destination only with a paced arrival (at constant speed its 5 m/s
/// climb cannot make good S's 280 m descent: 26.6 m off, not reached).
#[test]
fn s_and_d_fly_the_fixed_wing_with_a_paced_arrival() {
    use wellclear_core::planner::Arrival;
    use wellclear_core::vehicle::{FixedWingConfig, VehicleConfig};
    let fast = VehicleConfig::FixedWing(FixedWingConfig {
        max_speed_mps: 35.0,
        ..FixedWingConfig::default()
    });
    for name in ["S", "D"] {
        let (mut scenario, _) = builtin(name).unwrap().unwrap();
        scenario.vehicle = fast;
        scenario.planner.arrival = Arrival::Paced;
        for law in [
            GuidanceLaw::ProportionalNavigation,
            GuidanceLaw::OptimalRendezvous,
        ] {
            scenario.planner.law = law;
            let r = run(&scenario.clone().without_noise(), &mut NullObserver).unwrap();
            let label = format!("{name} fixed-wing {}", r.label());
            assert!(r.reached_destination, "{label}: {r:?}");
            assert!(r.arrival_error_m.unwrap() < 1.0, "{label}: {r:?}");
            assert!(
                r.min_normalized_separation.unwrap() >= 0.99,
                "{label}: {r:?}"
            );
        }
    }
    let (mut s, _) = builtin("S").unwrap().unwrap();
    s.vehicle = fast;
    let r = run(&s.without_noise(), &mut NullObserver).unwrap();
    assert!(!r.reached_destination, "{r:?}");
}

/// `safe_time = "maneuver"` with a factor of 5: O's fixed-wing starts its
/// turn when its lateral limits need it (47.2 s instead of 32.8 s into the
/// run, noise-free), and O still meets the acceptance criteria. (With the
/// default 8 it starts at 32.8 s, as with the constant 60 s.)
#[test]
fn maneuver_safe_time_starts_o_later_and_keeps_it_well_clear() {
    use wellclear_core::assessment::SafeTime;
    let (constant, _) = builtin("O").unwrap().unwrap();
    let mut maneuver = constant.clone();
    maneuver.planner.assessment.safe_time = SafeTime::Maneuver;
    maneuver.planner.assessment.safe_time_factor = 5.0;
    assert_acceptance(&maneuver, "O maneuver");
    let first = |s: &Scenario| {
        run(&s.clone().without_noise(), &mut NullObserver)
            .unwrap()
            .first_maneuver_time_s
            .unwrap()
    };
    let (early, late) = (first(&constant), first(&maneuver));
    assert!((early - 32.787).abs() < 1e-3, "{early}");
    assert!((late - 47.187).abs() < 1e-3, "{late}");
}

/// `speed = "within-limits"`: O's fixed-wing may change speed as well as
/// turn while it avoids the overtaker, and O still meets the acceptance
/// criteria (its noise-free costs pinned: 9.772 at the cruise speed,
/// 11.518 within the limits).
#[test]
fn speed_changes_within_the_limits_keep_o_well_clear() {
    use wellclear_core::steering::AvoidanceSpeed;
    let (cruise, _) = builtin("O").unwrap().unwrap();
    let mut within = cruise.clone();
    within.planner.avoidance_speed = AvoidanceSpeed::WithinLimits;
    assert_acceptance(&within, "O within-limits");
    let cost = |s: &Scenario| {
        run(&s.clone().without_noise(), &mut NullObserver)
            .unwrap()
            .cost
    };
    let (constant, changed) = (cost(&cruise), cost(&within));
    assert!((constant - 9.772).abs() < 1e-3, "{constant}");
    assert!((changed - 11.518).abs() < 1e-3, "{changed}");
}
