//! The position sensor: the paper's noisy positions without velocities (the
//! tracker estimates them), always measured.
//!
//! Defaults ([`PositionSensor`]): 15 Hz, σ = 5 m per axis (the paper's).
//!
//! Draw order of an attempt: three standard normals (north, east, down) × σ,
//! drawn even for σ = 0 (a fixed count per attempt). Reported σ: σ per axis.

use nalgebra::Vector3;

use super::SensorChannel;
use crate::config::PositionSensor;
use crate::measurement::{MeasurementValue, TargetTruth};

/// The position sensor with its σ.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct PositionModel {
    sigma_m: f64,
}

impl PositionModel {
    pub(super) fn new(config: &PositionSensor) -> Self {
        Self {
            sigma_m: config.sigma_m,
        }
    }

    /// One attempt: always a measurement.
    pub(super) fn measure(
        &self,
        channel: &mut SensorChannel,
        target: &TargetTruth,
    ) -> Option<MeasurementValue> {
        let noise = Vector3::from(channel.normals3()) * self.sigma_m;
        Some(MeasurementValue::Position {
            position_ned_m: target.position_ned_m + noise,
            sigma_m: Vector3::repeat(self.sigma_m),
        })
    }
}

#[cfg(test)]
mod tests {
    use nalgebra::Vector3;

    use super::super::test_support::{N, assert_spread, attempts, own_north, target_at};
    use crate::SensorKind;
    use crate::config::{PositionSensor, SensorConfig};
    use crate::measurement::MeasurementValue;

    #[test]
    fn noise_has_the_configured_spread_and_sigma() {
        let target = target_at(-2000.0, 500.0, -100.0);
        let got = attempts(
            SensorConfig::default_of(SensorKind::Position),
            &own_north(),
            &target,
            N,
        );
        let errors: Vec<Vector3<f64>> = got
            .iter()
            .map(|m| match m.map(|m| m.value) {
                Some(MeasurementValue::Position {
                    position_ned_m,
                    sigma_m,
                }) => {
                    assert_eq!(sigma_m, Vector3::repeat(5.0));
                    position_ned_m - target.position_ned_m
                }
                other => panic!("expected a position, got {other:?}"),
            })
            .collect();
        for axis in 0..3 {
            let samples: Vec<f64> = errors.iter().map(|e| e[axis]).collect();
            assert_spread(&samples, 0.0, 5.0, "position");
        }
    }

    #[test]
    fn zero_sigma_is_exact() {
        let target = target_at(100.0, 0.0, 0.0);
        let exact = SensorConfig::Position(PositionSensor {
            sigma_m: 0.0,
            ..PositionSensor::default()
        });
        for m in attempts(exact, &own_north(), &target, 5) {
            let m = m.expect("always measures");
            assert_eq!(
                m.value,
                MeasurementValue::Position {
                    position_ned_m: target.position_ned_m,
                    sigma_m: Vector3::zeros()
                }
            );
        }
    }
}
