//! The obstacle sensor and the estimate the guidance sees (paper §4.1).
//!
//! Position measurements arrive at the sensor rate with zero-mean Gaussian
//! noise on each axis; velocities likewise (σ = 0 in the paper). Between
//! measurements the estimate is the last measurement, optionally predicted
//! forward at its measured velocity.

use nalgebra::{Point3, Vector3};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

use crate::scenario::SensorConfig;

/// One measurement of one obstacle.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Measurement {
    /// Time of the measurement, s.
    pub time_s: f64,
    /// Measured position, NED, m.
    pub position_ned_m: Point3<f64>,
    /// Measured velocity, NED, m/s.
    pub velocity_ned_mps: Vector3<f64>,
}

/// The sensor channel of one obstacle: its own noise stream and its latest
/// measurement.
#[derive(Clone, Debug)]
pub struct ObstacleTrack {
    rng: ChaCha8Rng,
    position_sigma_m: f64,
    velocity_sigma_mps: f64,
    extrapolate: bool,
    last: Option<Measurement>,
}

impl ObstacleTrack {
    /// The channel of obstacle `index`: stream `index` of the seed's ChaCha8
    /// generator, so adding an obstacle does not change the others' noise.
    pub fn new(config: &SensorConfig, index: usize) -> Self {
        let mut rng = ChaCha8Rng::seed_from_u64(config.seed);
        rng.set_stream(index as u64);
        Self {
            rng,
            position_sigma_m: config.position_sigma_m,
            velocity_sigma_mps: config.velocity_sigma_mps,
            extrapolate: config.extrapolate,
            last: None,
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

    /// Takes a measurement of the true state at `time_s`.
    pub fn measure(
        &mut self,
        time_s: f64,
        position_ned_m: Point3<f64>,
        velocity_ned_mps: Vector3<f64>,
    ) {
        let position_noise = self.noise(self.position_sigma_m);
        let velocity_noise = self.noise(self.velocity_sigma_mps);
        self.last = Some(Measurement {
            time_s,
            position_ned_m: position_ned_m + position_noise,
            velocity_ned_mps: velocity_ned_mps + velocity_noise,
        });
    }

    /// The latest measurement.
    pub fn last(&self) -> Option<&Measurement> {
        self.last.as_ref()
    }

    /// The estimate at `time_s` (position, velocity), or `None` before the
    /// first measurement.
    pub fn estimate(&self, time_s: f64) -> Option<(Point3<f64>, Vector3<f64>)> {
        self.last.map(|m| {
            let position = if self.extrapolate {
                m.position_ned_m + m.velocity_ned_mps * (time_s - m.time_s)
            } else {
                m.position_ned_m
            };
            (position, m.velocity_ned_mps)
        })
    }
}

/// Decides at which simulation steps a measurement is taken: measurement `k`
/// is due at `k / sensor_rate` and taken at the first step at or after it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MeasurementSchedule {
    simulation_rate_hz: f64,
    sensor_rate_hz: f64,
    next: u64,
}

impl MeasurementSchedule {
    /// A schedule; the first measurement is due at t = 0.
    pub fn new(simulation_rate_hz: f64, sensor_rate_hz: f64) -> Self {
        Self {
            simulation_rate_hz,
            sensor_rate_hz,
            next: 0,
        }
    }

    /// Whether a measurement is due at simulation step `step`; advances the
    /// schedule when it is.
    pub fn is_due(&mut self, step: u64) -> bool {
        // step / f_sim >= k / f_sensor, with a tolerance of 1e-9 of a step.
        let due = step as f64 * self.sensor_rate_hz + 1e-9 * self.sensor_rate_hz
            >= self.next as f64 * self.simulation_rate_hz;
        if due {
            // Skip measurements that fell entirely inside one step.
            while (self.next as f64) * self.simulation_rate_hz
                <= step as f64 * self.sensor_rate_hz + 1e-9 * self.sensor_rate_hz
            {
                self.next += 1;
            }
        }
        due
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paper_rates_measure_every_fifth_step() {
        let mut schedule = MeasurementSchedule::new(75.0, 15.0);
        let due: Vec<u64> = (0..21).filter(|s| schedule.is_due(*s)).collect();
        assert_eq!(due, vec![0, 5, 10, 15, 20]);
    }

    #[test]
    fn non_integer_ratio_keeps_the_average_rate() {
        let mut schedule = MeasurementSchedule::new(75.0, 10.0);
        let count = (0..7500).filter(|s| schedule.is_due(*s)).count();
        assert_eq!(count, 1000);
    }

    #[test]
    fn same_seed_same_noise_and_streams_differ() {
        let config = SensorConfig::default();
        let mut a = ObstacleTrack::new(&config, 0);
        let mut b = ObstacleTrack::new(&config, 0);
        let mut c = ObstacleTrack::new(&config, 1);
        for track in [&mut a, &mut b, &mut c] {
            track.measure(0.0, Point3::origin(), Vector3::zeros());
        }
        assert_eq!(a.last(), b.last());
        assert_ne!(a.last(), c.last());
    }

    #[test]
    fn noise_has_the_configured_spread() {
        let config = SensorConfig {
            position_sigma_m: 5.0,
            ..SensorConfig::default()
        };
        let mut track = ObstacleTrack::new(&config, 0);
        let n = 20_000;
        let (mut sum, mut sum_sq) = (0.0, 0.0);
        for _ in 0..n {
            track.measure(0.0, Point3::origin(), Vector3::zeros());
            let x = track.last().unwrap().position_ned_m.x;
            sum += x;
            sum_sq += x * x;
        }
        let mean = sum / n as f64;
        let sd = (sum_sq / n as f64 - mean * mean).sqrt();
        assert!(mean.abs() < 0.15, "mean {mean}");
        assert!((sd - 5.0).abs() < 0.1, "sd {sd}");
    }

    #[test]
    fn estimate_extrapolates_or_holds() {
        let config = SensorConfig {
            position_sigma_m: 0.0,
            ..SensorConfig::default()
        };
        let mut track = ObstacleTrack::new(&config, 0);
        assert!(track.estimate(0.0).is_none());
        track.measure(
            1.0,
            Point3::new(100.0, 0.0, 0.0),
            Vector3::new(-40.0, 0.0, 0.0),
        );
        assert_eq!(track.estimate(1.5).unwrap().0, Point3::new(80.0, 0.0, 0.0));
        let mut held = ObstacleTrack::new(
            &SensorConfig {
                extrapolate: false,
                ..config
            },
            0,
        );
        held.measure(
            1.0,
            Point3::new(100.0, 0.0, 0.0),
            Vector3::new(-40.0, 0.0, 0.0),
        );
        assert_eq!(held.estimate(1.5).unwrap().0, Point3::new(100.0, 0.0, 0.0));
    }
}
