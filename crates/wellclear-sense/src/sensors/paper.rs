//! The paper's sensor (§4.1), as `wellclear_sim::sensor::ObstacleTrack` has
//! it: a position and a velocity with independent Gaussian noise per axis,
//! always measured (no range limit, no miss).
//!
//! Defaults ([`PaperSensor`]): 15 Hz, σ_p = 5 m, σ_v = 0 (exact velocities).
//!
//! Draw order of an attempt, the simulator's exactly: if σ_p > 0, three
//! standard normals (north, east, down) × σ_p added to the position; then,
//! if σ_v > 0, three × σ_v added to the velocity. A zero σ draws nothing.
//! The reported σ are σ_p and σ_v per axis; no ICAO address.

use nalgebra::{Point3, Vector3};
use wellclear_core::all_finite_values;

use super::SensorChannel;
use crate::config::PaperSensor;
use crate::measurement::{MeasurementValue, TargetTruth};

/// The paper's sensor with its σ.
///
/// [`measure_state`](Self::measure_state) is its attempt without the
/// [`Measurement`](crate::Measurement) record, for a caller that measures
/// with this sensor alone (the simulator's reproduction of §4.1, which
/// measures every obstacle at 15 Hz and so makes this the Monte Carlo's
/// most frequent sensor call); [`SensorModel::measure`](super::SensorModel::measure)
/// with a `paper` sensor draws the same numbers and reports the same
/// position and velocity.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PaperModel {
    position_sigma_m: f64,
    velocity_sigma_mps: f64,
}

impl PaperModel {
    /// The model of `config` (checked with
    /// [`SensorConfig::validate`](crate::SensorConfig::validate)).
    pub fn new(config: &PaperSensor) -> Self {
        Self {
            position_sigma_m: config.position_sigma_m,
            velocity_sigma_mps: config.velocity_sigma_mps,
        }
    }

    /// One attempt on a target at `position_ned_m` moving at
    /// `velocity_ned_mps`: the measured position and velocity, or `None`
    /// when either is not finite (a non-finite truth, or one so huge that
    /// the noise overflows). The draws are made in every case.
    ///
    /// ```
    /// use nalgebra::{Point3, Vector3};
    /// use wellclear_sense::config::PaperSensor;
    /// use wellclear_sense::sensors::{PaperModel, SensorChannel};
    ///
    /// let exact = PaperModel::new(&PaperSensor { position_sigma_m: 0.0, ..PaperSensor::default() });
    /// let mut channel = SensorChannel::new(1, 0, 0);
    /// let (p, v) = exact
    ///     .measure_state(&mut channel, Point3::new(900.0, 20.0, -5.0), Vector3::new(-40.0, 0.0, 0.0))
    ///     .unwrap();
    /// assert_eq!((p, v), (Point3::new(900.0, 20.0, -5.0), Vector3::new(-40.0, 0.0, 0.0)));
    /// assert!(exact.measure_state(&mut channel, Point3::new(f64::NAN, 0.0, 0.0), v).is_none());
    /// ```
    #[inline]
    pub fn measure_state(
        &self,
        channel: &mut SensorChannel,
        position_ned_m: Point3<f64>,
        velocity_ned_mps: Vector3<f64>,
    ) -> Option<(Point3<f64>, Vector3<f64>)> {
        let position_noise = noise(channel, self.position_sigma_m);
        let velocity_noise = noise(channel, self.velocity_sigma_mps);
        let (p, v) = (
            position_ned_m + position_noise,
            velocity_ned_mps + velocity_noise,
        );
        all_finite_values([p.x, p.y, p.z, v.x, v.y, v.z]).then_some((p, v))
    }

    /// One attempt: always a measurement (see the module docs).
    pub(super) fn measure(
        &self,
        channel: &mut SensorChannel,
        target: &TargetTruth,
    ) -> Option<MeasurementValue> {
        let position_noise = noise(channel, self.position_sigma_m);
        let velocity_noise = noise(channel, self.velocity_sigma_mps);
        Some(MeasurementValue::PositionVelocity {
            position_ned_m: target.position_ned_m + position_noise,
            position_sigma_m: Vector3::repeat(self.position_sigma_m),
            velocity_ned_mps: target.velocity_ned_mps + velocity_noise,
            velocity_sigma_mps: Vector3::repeat(self.velocity_sigma_mps),
            icao: None,
        })
    }
}

/// The simulator's noise: three normals × σ, or nothing drawn for σ = 0.
fn noise(channel: &mut SensorChannel, sigma: f64) -> Vector3<f64> {
    if sigma > 0.0 {
        Vector3::from(channel.normals3()) * sigma
    } else {
        Vector3::zeros()
    }
}

#[cfg(test)]
mod tests {
    use nalgebra::{Point3, Vector3};
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;
    use rand_distr::{Distribution, StandardNormal};

    use super::super::test_support::{N, assert_spread, attempts, own_north, target_at};
    use super::super::{SensorChannel, SensorModel};
    use crate::config::{PaperSensor, SensorConfig};
    use crate::measurement::{MeasurementValue, TargetTruth};

    /// `wellclear_sim::sensor::ObstacleTrack::measure`, re-created.
    struct SimTrack {
        rng: ChaCha8Rng,
        position_sigma_m: f64,
        velocity_sigma_mps: f64,
    }

    impl SimTrack {
        fn new(seed: u64, index: usize, position_sigma_m: f64, velocity_sigma_mps: f64) -> Self {
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            rng.set_stream(index as u64);
            Self {
                rng,
                position_sigma_m,
                velocity_sigma_mps,
            }
        }

        fn noise(&mut self, sigma: f64) -> Vector3<f64> {
            if sigma > 0.0 {
                let mut draw = || -> f64 { StandardNormal.sample(&mut self.rng) };
                Vector3::new(draw(), draw(), draw()) * sigma
            } else {
                Vector3::zeros()
            }
        }

        fn measure(
            &mut self,
            position: Point3<f64>,
            velocity: Vector3<f64>,
        ) -> (Point3<f64>, Vector3<f64>) {
            let position_noise = self.noise(self.position_sigma_m);
            let velocity_noise = self.noise(self.velocity_sigma_mps);
            (position + position_noise, velocity + velocity_noise)
        }
    }

    fn truth(k: usize) -> TargetTruth {
        let t = k as f64 / 15.0;
        TargetTruth {
            position_ned_m: Point3::new(3000.0 - 40.0 * t, 200.0 + 3.0 * t, -50.0),
            velocity_ned_mps: Vector3::new(-40.0, 3.0, 0.0),
            wingspan_m: 10.0,
            adsb_equipped: false,
        }
    }

    #[test]
    fn reproduces_the_simulator_bit_for_bit() {
        for (position_sigma_m, velocity_sigma_mps) in
            [(5.0, 0.0), (5.0, 1.5), (0.0, 2.0), (0.0, 0.0)]
        {
            let config = PaperSensor {
                position_sigma_m,
                velocity_sigma_mps,
                ..PaperSensor::default()
            };
            let model = SensorModel::new(SensorConfig::Paper(config), 0);
            for (seed, target) in [(0_u64, 0_usize), (42, 3), (u64::MAX, 17)] {
                let mut sim = SimTrack::new(seed, target, position_sigma_m, velocity_sigma_mps);
                let mut channel = SensorChannel::new(seed, 0, target);
                for k in 0..200 {
                    let truth = truth(k);
                    let expected = sim.measure(truth.position_ned_m, truth.velocity_ned_mps);
                    let got =
                        model.measure(&mut channel, k as f64 / 15.0, &own_north(), &truth, target);
                    let Some(MeasurementValue::PositionVelocity {
                        position_ned_m,
                        velocity_ned_mps,
                        icao,
                        ..
                    }) = got.map(|m| m.value)
                    else {
                        panic!("no measurement at {k}");
                    };
                    assert_eq!(
                        position_ned_m.coords.map(f64::to_bits),
                        expected.0.coords.map(f64::to_bits)
                    );
                    assert_eq!(
                        velocity_ned_mps.map(f64::to_bits),
                        expected.1.map(f64::to_bits)
                    );
                    assert_eq!(icao, None);
                }
            }
        }
    }

    #[test]
    fn measure_state_is_the_measurement_without_its_record() {
        for (position_sigma_m, velocity_sigma_mps) in [(5.0, 0.0), (5.0, 1.5), (0.0, 2.0)] {
            let config = PaperSensor {
                position_sigma_m,
                velocity_sigma_mps,
                ..PaperSensor::default()
            };
            let model = SensorModel::new(SensorConfig::Paper(config), 0);
            let lean = super::PaperModel::new(&config);
            let (mut a, mut b) = (SensorChannel::new(9, 0, 2), SensorChannel::new(9, 0, 2));
            for k in 0..200 {
                let mut truth = truth(k);
                if k % 50 == 7 {
                    // A non-finite truth: no state, the same draws.
                    truth.position_ned_m.y = [f64::NAN, f64::INFINITY, f64::NEG_INFINITY][k % 3];
                }
                let record = model.measure(&mut a, 0.0, &own_north(), &truth, 2);
                let state =
                    lean.measure_state(&mut b, truth.position_ned_m, truth.velocity_ned_mps);
                let record = record.map(|m| match m.value {
                    MeasurementValue::PositionVelocity {
                        position_ned_m,
                        velocity_ned_mps,
                        ..
                    } => (position_ned_m, velocity_ned_mps),
                    _ => panic!("not a position-velocity"),
                });
                let bits = |s: Option<(Point3<f64>, Vector3<f64>)>| {
                    s.map(|(p, v)| (p.coords.map(f64::to_bits), v.map(f64::to_bits)))
                };
                assert_eq!(bits(state), bits(record), "attempt {k}");
                assert_eq!(state.is_none(), k % 50 == 7, "attempt {k}");
            }
        }
    }

    #[test]
    fn reports_sigmas_and_stamps_now_without_range_limit() {
        let far = target_at(5e5, -3e5, -2e4);
        let got = attempts(
            SensorConfig::default_of(crate::SensorKind::Paper),
            &own_north(),
            &far,
            3,
        );
        for (k, m) in got.iter().enumerate() {
            let m = m.expect("paper always measures");
            assert_eq!(m.time_s, k as f64 * 0.1);
            assert_eq!(m.truth_index, Some(0));
            let MeasurementValue::PositionVelocity {
                position_sigma_m,
                velocity_ned_mps,
                velocity_sigma_mps,
                ..
            } = m.value
            else {
                panic!("not a position-velocity");
            };
            assert_eq!(position_sigma_m, Vector3::repeat(5.0));
            assert_eq!(velocity_sigma_mps, Vector3::zeros());
            assert_eq!(velocity_ned_mps, far.velocity_ned_mps);
        }
    }

    #[test]
    fn noise_has_the_configured_spread() {
        let config = PaperSensor {
            velocity_sigma_mps: 2.0,
            ..PaperSensor::default()
        };
        let target = target_at(1000.0, 0.0, 0.0);
        let got = attempts(SensorConfig::Paper(config), &own_north(), &target, N);
        let values: Vec<_> = got.iter().flatten().map(|m| m.value).collect();
        assert_eq!(values.len(), N);
        for axis in 0..3 {
            let (p, v): (Vec<f64>, Vec<f64>) = values
                .iter()
                .map(|value| match value {
                    MeasurementValue::PositionVelocity {
                        position_ned_m,
                        velocity_ned_mps,
                        ..
                    } => (
                        position_ned_m[axis] - target.position_ned_m[axis],
                        velocity_ned_mps[axis] - target.velocity_ned_mps[axis],
                    ),
                    _ => panic!("not a position-velocity"),
                })
                .unzip();
            assert_spread(&p, 0.0, 5.0, "position");
            assert_spread(&v, 0.0, 2.0, "velocity");
        }
    }
}
