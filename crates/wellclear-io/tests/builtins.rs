//! The acceptance criteria of the paper's reproduction on every built-in
//! scenario: with SPN and SOR, with and without noise, the ownship reaches the
//! destination within 2 m, keeps a normalized separation of at least 0.99
//! without noise and 0.95 with noise.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use wellclear_core::guidance::GuidanceLaw;
use wellclear_io::{BUILTINS, builtin};
use wellclear_sim::{NullObserver, run};

#[test]
fn every_builtin_reaches_its_destination_well_clear() {
    for (name, _) in BUILTINS {
        let (base, _) = builtin(name).unwrap().unwrap();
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
