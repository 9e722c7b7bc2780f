//! Tests across the models: random streams, determinism and validity.

use nalgebra::{Point3, Vector3};
use proptest::prelude::*;
use wellclear_core::OwnshipState;

use super::test_support::{own_north, target_at};
use super::{SensorChannel, SensorModel, stream_number};
use crate::config::{AdsbSensor, CameraSensor, RadarSensor, SensorConfig};
use crate::kind::SensorKind;
use crate::measurement::{Measurement, TargetTruth};
use wellclear_core::named::Named;

/// Every kind, with settings that measure often (so that streams show).
fn configs() -> Vec<SensorConfig> {
    SensorKind::ALL
        .iter()
        .map(|kind| match SensorConfig::default_of(*kind) {
            SensorConfig::Radar(r) => SensorConfig::Radar(RadarSensor {
                detection_probability: 1.0,
                ..r
            }),
            SensorConfig::Adsb(a) => SensorConfig::Adsb(AdsbSensor {
                dropout_probability: 0.0,
                ..a
            }),
            SensorConfig::Camera(c) => SensorConfig::Camera(CameraSensor {
                max_detection_probability: 1.0,
                ..c
            }),
            other => other,
        })
        .collect()
}

fn run(
    model: &SensorModel,
    seed: u64,
    target_index: usize,
    target: &TargetTruth,
    n: usize,
) -> Vec<Option<Measurement>> {
    let mut channel = SensorChannel::new(seed, model.index(), target_index);
    (0..n)
        .map(|k| model.measure(&mut channel, k as f64, &own_north(), target, target_index))
        .collect()
}

#[test]
fn stream_numbers_split_sensor_and_target() {
    let channel = SensorChannel::new(1, 3, 9);
    assert_eq!(channel.stream(), (3 << 32) | 9);
    assert_eq!(SensorChannel::new(1, 0, 9).stream(), 9);
    assert_ne!(stream_number(1, 0), stream_number(0, 1));
}

#[test]
fn same_pair_same_draws_other_pairs_differ() {
    let target = target_at(800.0, 100.0, -20.0);
    for config in configs() {
        let model = SensorModel::new(config, 0);
        let other_sensor = SensorModel::new(config, 1);
        let a = run(&model, 7, 0, &target, 20);
        assert!(
            a.iter().filter(|m| m.is_some()).count() >= 10,
            "{:?}",
            config.kind()
        );
        assert_eq!(a, run(&model, 7, 0, &target, 20), "{}", config.kind());
        let values =
            |ms: &[Option<Measurement>]| ms.iter().map(|m| m.map(|m| m.value)).collect::<Vec<_>>();
        assert_ne!(
            values(&a),
            values(&run(&model, 7, 1, &target, 20)),
            "{}",
            config.kind()
        );
        assert_ne!(
            values(&a),
            values(&run(&other_sensor, 7, 0, &target, 20)),
            "{}",
            config.kind()
        );
        assert_ne!(
            values(&a),
            values(&run(&model, 8, 0, &target, 20)),
            "{}",
            config.kind()
        );
    }
}

#[test]
fn adding_a_target_changes_no_other_draws() {
    // Interleave a second target's channel (and a second sensor's) with the
    // first: the first target's measurements are the same as alone.
    let target = target_at(900.0, -50.0, -30.0);
    let newcomer = target_at(-400.0, 700.0, 10.0);
    for config in configs() {
        let model = SensorModel::new(config, 0);
        let alone = run(&model, 11, 0, &target, 30);
        let mut first = SensorChannel::new(11, 0, 0);
        let mut second = SensorChannel::new(11, 0, 1);
        let together: Vec<Option<Measurement>> = (0..30)
            .map(|k| {
                let t = k as f64;
                let _ = model.measure(&mut second, t, &own_north(), &newcomer, 1);
                model.measure(&mut first, t, &own_north(), &target, 0)
            })
            .collect();
        assert_eq!(alone, together, "{}", config.kind());
    }
}

#[test]
fn outcomes_do_not_shift_later_noise() {
    // A channel whose target is out of view for the first frames gives the
    // same later measurements as one that saw it throughout.
    let visible = target_at(1000.0, 0.0, 0.0);
    let hidden = target_at(-1000.0, 0.0, 0.0);
    let unequipped = TargetTruth {
        adsb_equipped: false,
        ..visible
    };
    for config in configs() {
        let model = SensorModel::new(config, 0);
        let blind = if config.kind() == SensorKind::Adsb {
            unequipped
        } else {
            hidden
        };
        let mut seen = SensorChannel::new(2, 0, 0);
        let mut unseen = SensorChannel::new(2, 0, 0);
        for k in 0..10 {
            let t = f64::from(k);
            let _ = model.measure(&mut seen, t, &own_north(), &visible, 0);
            let bad = TargetTruth {
                position_ned_m: Point3::new(f64::NAN, 0.0, 0.0),
                ..blind
            };
            let _ = model.measure(
                &mut unseen,
                t,
                &own_north(),
                if k % 2 == 0 { &blind } else { &bad },
                0,
            );
        }
        for k in 10..20 {
            let t = f64::from(k);
            let a = model.measure(&mut seen, t, &own_north(), &visible, 0);
            let b = model.measure(&mut unseen, t, &own_north(), &visible, 0);
            assert_eq!(a, b, "{}", config.kind());
        }
    }
}

fn any_number() -> impl Strategy<Value = f64> {
    prop_oneof![
        4 => -1e4..1e4_f64,
        1 => any::<f64>(),
        1 => Just(f64::NAN),
        1 => Just(f64::INFINITY),
        1 => Just(0.0),
        1 => prop_oneof![Just(1e300), Just(-1e300), Just(f64::MAX), Just(f64::MIN_POSITIVE)],
    ]
}

fn any_vector() -> impl Strategy<Value = Vector3<f64>> {
    (any_number(), any_number(), any_number()).prop_map(|(x, y, z)| Vector3::new(x, y, z))
}

proptest! {
    #[test]
    fn never_panics_nor_yields_invalid_numbers(
        own_position in any_vector(),
        own_velocity in any_vector(),
        position in any_vector(),
        velocity in any_vector(),
        wingspan_m in any_number(),
        adsb_equipped in any::<bool>(),
        time_s in any_number(),
        seed in any::<u64>(),
    ) {
        let own = OwnshipState::new(Point3::from(own_position), own_velocity);
        let target = TargetTruth {
            position_ned_m: Point3::from(position),
            velocity_ned_mps: velocity,
            wingspan_m,
            adsb_equipped,
        };
        let inputs_finite = [own_position, own_velocity, position, velocity]
            .iter()
            .all(|v| v.iter().all(|x| x.is_finite()))
            && wingspan_m.is_finite()
            && time_s.is_finite();
        for (index, config) in configs().into_iter().enumerate() {
            let model = SensorModel::new(config, index);
            let mut channel = SensorChannel::new(seed, index, 0);
            for _ in 0..3 {
                let m = model.measure(&mut channel, time_s, &own, &target, 0);
                if let Some(m) = m {
                    prop_assert!(m.is_valid(), "{m:?}");
                    prop_assert!(inputs_finite);
                }
            }
            let _ = model.can_see(&own, &target.position_ned_m);
        }
    }
}

#[test]
fn every_model_measures_a_plain_target() {
    let target = target_at(1500.0, 200.0, -50.0);
    for config in configs() {
        let model = SensorModel::new(config, 0);
        assert_eq!(model.config(), &config);
        assert!(
            model.can_see(&own_north(), &target.position_ned_m),
            "{}",
            config.kind().name()
        );
        let got = run(&model, 3, 0, &target, 20);
        assert!(got.iter().flatten().all(Measurement::is_valid));
        assert!(got.iter().any(Option::is_some), "{}", config.kind());
    }
}
