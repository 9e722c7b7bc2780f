//! Sensor models: truth in, time-stamped measurements out.
//!
//! A [`SensorModel`] is one sensor of the ownship (its settings and its
//! index in the ownship's sensor list); each [`SensorModel::measure`] is one
//! measurement attempt of one target, at the sensor's rate (the caller
//! schedules the attempts). The models, each documented in its file:
//!
//! | kind       | measures                                   | misses                                          |
//! |------------|--------------------------------------------|-------------------------------------------------|
//! | `paper`    | position and velocity, Gaussian per axis   | never                                           |
//! | `position` | position, Gaussian per axis                | never                                           |
//! | `adsb`     | position and velocity from NACp/NACv       | unequipped, out of range, range-falling reception |
//! | `camera`   | azimuth, elevation, optional size range    | outside the field of regard, range-falling detection |
//! | `radar`    | range, azimuth, elevation                  | outside field or range, detection probability   |
//!
//! # Random streams and determinism
//!
//! Every (sensor, target) pair draws from its own [`SensorChannel`]: stream
//! `(sensor_index << 32) | target_index` of `ChaCha8Rng::seed_from_u64(seed)`.
//! Sensor 0's streams are the simulator's per-obstacle streams, so a `paper`
//! sensor at index 0 reproduces `wellclear_sim::sensor::ObstacleTrack` bit for
//! bit; adding a sensor or a target changes no other pair's draws.
//!
//! Every attempt draws its model's **full set** of random numbers first,
//! whatever its outcome (miss, out of field, unequipped, invalid truth), so
//! that attempt `k` of a channel always uses the same numbers: a detection
//! or a miss never shifts later attempts' noise. The only exception is the
//! camera's class-prior error, drawn once, at the channel's first camera
//! attempt (see the camera's docs). The `paper` sensor keeps the simulator's
//! rule (no draw for a zero σ) so as to reproduce it.
//!
//! # Validity
//!
//! Non-finite inputs (time, ownship state, any number of the target's truth)
//! give `None`, after the attempt's draws; so does a result with a
//! non-finite number ([`Measurement::is_valid`]), e.g. from a truth so huge
//! that the noise arithmetic overflows. A measurement is never invalid.

mod adsb;
mod camera;
mod frame;
mod paper;
mod position;
mod radar;

use nalgebra::Point3;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal, StandardUniform};
use wellclear_core::{OwnshipState, all_finite_values};

use crate::config::SensorConfig;
use crate::measurement::{Measurement, MeasurementValue, TargetTruth};

pub use adsb::{
    ADSB_ALTITUDE_QUANTUM_M, ADSB_ICAO_BASE, HORIZONTAL_95_PERCENT_SIGMAS,
    VERTICAL_95_PERCENT_SIGMAS, adsb_icao, adsb_reception_probability,
};
pub use camera::{
    MIN_CLASS_FACTOR, camera_detection_probability, camera_range_bias_sigma, camera_range_sigma_m,
    camera_size_range_sigma_m,
};
pub use frame::{heading_rad, wrap_angle_rad};
pub use paper::PaperModel;

/// Smallest range an angle sensor reports, m: noisy ranges are clamped to it.
pub const MIN_RANGE_M: f64 = 1.0;

/// The stream number of a (sensor, target) pair: `(sensor_index << 32) |
/// target_index` (each index taken modulo 2³²).
///
/// ```
/// use wellclear_sense::sensors::stream_number;
/// assert_eq!(stream_number(0, 7), 7);
/// assert_eq!(stream_number(2, 7), (2 << 32) | 7);
/// ```
pub fn stream_number(sensor_index: usize, target_index: usize) -> u64 {
    ((sensor_index as u64 & 0xFFFF_FFFF) << 32) | (target_index as u64 & 0xFFFF_FFFF)
}

/// The random stream of one (sensor, target) pair: stream number
/// [`stream_number`]`(sensor_index, target_index)` of
/// `ChaCha8Rng::seed_from_u64(seed)`, so sensor 0 reproduces the paper's
/// stream `target_index`, and adding a sensor or target changes no other
/// pair's draws.
#[derive(Clone, Debug)]
pub struct SensorChannel {
    rng: ChaCha8Rng,
    /// The camera's class-prior error, a standard normal drawn at the first
    /// camera attempt (see the camera model).
    class_error: Option<f64>,
}

impl SensorChannel {
    /// The channel of target `target_index` for sensor `sensor_index`.
    pub fn new(seed: u64, sensor_index: usize, target_index: usize) -> Self {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        rng.set_stream(stream_number(sensor_index, target_index));
        Self {
            rng,
            class_error: None,
        }
    }

    /// Its ChaCha8 stream number.
    pub fn stream(&self) -> u64 {
        self.rng.get_stream()
    }

    /// A standard normal draw.
    fn normal(&mut self) -> f64 {
        StandardNormal.sample(&mut self.rng)
    }

    /// Three standard normal draws, in order.
    fn normals3(&mut self) -> [f64; 3] {
        let first = self.normal();
        let second = self.normal();
        [first, second, self.normal()]
    }

    /// A uniform draw in [0, 1).
    fn uniform(&mut self) -> f64 {
        StandardUniform.sample(&mut self.rng)
    }

    /// The channel's class-prior error (standard normal), drawn at the first
    /// call and then fixed.
    fn class_error(&mut self) -> f64 {
        match self.class_error {
            Some(error) => error,
            None => {
                let error = self.normal();
                self.class_error = Some(error);
                error
            }
        }
    }
}

/// One kind's model with its precomputed constants.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Model {
    Paper(paper::PaperModel),
    Position(position::PositionModel),
    Adsb(adsb::AdsbModel),
    Camera(camera::CameraModel),
    Radar(radar::RadarModel),
}

/// One sensor of the ownship: its settings, its index in the ownship's
/// sensor list and its precomputed noise constants.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SensorModel {
    config: SensorConfig,
    index: usize,
    model: Model,
}

impl SensorModel {
    /// The model of `config` (already checked with
    /// [`SensorConfig::validate`]; an unchecked NACp or NACv outside its
    /// table gives an ADS-B sensor that never reports) at `index` in the
    /// sensor list.
    pub fn new(config: SensorConfig, index: usize) -> Self {
        let model = match config {
            SensorConfig::Paper(c) => Model::Paper(paper::PaperModel::new(&c)),
            SensorConfig::Position(c) => Model::Position(position::PositionModel::new(&c)),
            SensorConfig::Adsb(c) => Model::Adsb(adsb::AdsbModel::new(&c)),
            SensorConfig::Camera(c) => Model::Camera(camera::CameraModel::new(&c)),
            SensorConfig::Radar(c) => Model::Radar(radar::RadarModel::new(&c)),
        };
        Self {
            config,
            index,
            model,
        }
    }

    /// Its settings.
    pub fn config(&self) -> &SensorConfig {
        &self.config
    }

    /// Its index in the ownship's sensor list.
    pub fn index(&self) -> usize {
        self.index
    }

    /// The time a measurement taken (received) at `time_s` describes:
    /// `time_s − latency` for ADS-B, `time_s` otherwise, s.
    pub fn stamp_time_s(&self, time_s: f64) -> f64 {
        match &self.config {
            SensorConfig::Adsb(c) => time_s - c.latency_s,
            _ => time_s,
        }
    }

    /// One measurement attempt of `target` (its truth at
    /// [`stamp_time_s`](Self::stamp_time_s)`(time_s)`) by the ownship `own`
    /// (at `time_s`); `truth_index` is carried into the measurement (and
    /// makes the ADS-B address).
    ///
    /// `None`: missed (out of range or field of regard, not equipped,
    /// detection failed, dropout) or invalid input. The attempt's random
    /// numbers are drawn from `channel` in every case (see the module docs).
    pub fn measure(
        &self,
        channel: &mut SensorChannel,
        time_s: f64,
        own: &OwnshipState,
        target: &TargetTruth,
        truth_index: usize,
    ) -> Option<Measurement> {
        let value: Option<MeasurementValue> = match &self.model {
            Model::Paper(m) => m.measure(channel, target),
            Model::Position(m) => m.measure(channel, target),
            Model::Adsb(m) => m.measure(channel, own, target, truth_index),
            Model::Camera(m) => m.measure(channel, own, target),
            Model::Radar(m) => m.measure(channel, own, target),
        };
        if !inputs_are_finite(time_s, own, target) {
            return None;
        }
        let measurement = Measurement {
            time_s: self.stamp_time_s(time_s),
            sensor: self.index,
            value: value?,
            truth_index: Some(truth_index),
        };
        measurement.is_valid().then_some(measurement)
    }

    /// Whether a target at `target_position_ned_m` lies inside the field of
    /// regard and range (it may still be missed): always for `paper` and
    /// `position`; within the maximum range for ADS-B (equipage aside); in
    /// the field of regard for the camera (whose detection probability
    /// falls with range but has no hard limit); in the field of regard and
    /// the maximum range for the radar. False for non-finite positions.
    pub fn can_see(&self, own: &OwnshipState, target_position_ned_m: &Point3<f64>) -> bool {
        let p = target_position_ned_m;
        if !(own.is_finite() && all_finite_values([p.x, p.y, p.z])) {
            return false;
        }
        let relative_ned_m = target_position_ned_m - own.position_ned_m;
        match &self.model {
            Model::Paper(_) | Model::Position(_) => true,
            Model::Adsb(m) => m.can_see(&relative_ned_m),
            Model::Camera(m) => m.can_see(own, &relative_ned_m),
            Model::Radar(m) => m.can_see(own, &relative_ned_m),
        }
    }
}

/// Whether the time, the ownship's state and the target's truth are all
/// finite: one test of 14 numbers (it runs on every measurement).
fn inputs_are_finite(time_s: f64, own: &OwnshipState, target: &TargetTruth) -> bool {
    let (o, u) = (&own.position_ned_m, &own.velocity_ned_mps);
    let (p, v) = (&target.position_ned_m, &target.velocity_ned_mps);
    all_finite_values([
        time_s,
        o.x,
        o.y,
        o.z,
        u.x,
        u.y,
        u.z,
        p.x,
        p.y,
        p.z,
        v.x,
        v.y,
        v.z,
        target.wingspan_m,
    ])
}

/// Helpers shared by the models' tests.
#[cfg(test)]
pub(crate) mod test_support {
    use nalgebra::{Point3, Vector3};
    use wellclear_core::OwnshipState;

    use super::{SensorChannel, SensorModel};
    use crate::config::SensorConfig;
    use crate::measurement::{Measurement, TargetTruth};

    /// Draws per statistical test.
    pub(crate) const N: usize = 20_000;

    /// An ownship at the origin flying north at 40 m/s.
    pub(crate) fn own_north() -> OwnshipState {
        OwnshipState::new(Point3::origin(), Vector3::new(40.0, 0.0, 0.0))
    }

    /// An equipped 10 m target at `position`, flying south at 30 m/s.
    pub(crate) fn target_at(x: f64, y: f64, z: f64) -> TargetTruth {
        TargetTruth {
            position_ned_m: Point3::new(x, y, z),
            velocity_ned_mps: Vector3::new(-30.0, 0.0, 0.0),
            wingspan_m: 10.0,
            adsb_equipped: true,
        }
    }

    /// `n` attempts by sensor `config` (index 0, seed 1, target 0).
    pub(crate) fn attempts(
        config: SensorConfig,
        own: &OwnshipState,
        target: &TargetTruth,
        n: usize,
    ) -> Vec<Option<Measurement>> {
        let model = SensorModel::new(config, 0);
        let mut channel = SensorChannel::new(1, 0, 0);
        (0..n)
            .map(|k| model.measure(&mut channel, k as f64 * 0.1, own, target, 0))
            .collect()
    }

    /// Mean and standard deviation.
    pub(crate) fn mean_sd(samples: &[f64]) -> (f64, f64) {
        let n = samples.len() as f64;
        let mean = samples.iter().sum::<f64>() / n;
        let var = samples.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0);
        (mean, var.sqrt())
    }

    /// Asserts that `samples` are centred on `centre` with spread `sigma`
    /// (6 standard errors of tolerance on both).
    pub(crate) fn assert_spread(samples: &[f64], centre: f64, sigma: f64, what: &str) {
        let (mean, sd) = mean_sd(samples);
        let n = samples.len() as f64;
        assert!(
            (mean - centre).abs() < 6.0 * sigma / n.sqrt(),
            "{what}: mean {mean}, expected {centre}"
        );
        assert!(
            (sd / sigma - 1.0).abs() < 6.0 / (2.0 * n).sqrt(),
            "{what}: sd {sd}, expected {sigma}"
        );
    }

    /// Asserts that the detection rate of `outcomes` is `p` within 6
    /// standard errors.
    pub(crate) fn assert_rate(outcomes: &[Option<Measurement>], p: f64, what: &str) {
        let n = outcomes.len() as f64;
        let rate = outcomes.iter().filter(|m| m.is_some()).count() as f64 / n;
        let tolerance = 6.0 * (p * (1.0 - p) / n).sqrt() + 1e-9;
        assert!(
            (rate - p).abs() <= tolerance,
            "{what}: rate {rate}, expected {p}"
        );
    }
}

#[cfg(test)]
mod tests;
