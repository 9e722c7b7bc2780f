//! ADS-B In: cooperative position and velocity reports of equipped targets.
//!
//! Defaults ([`AdsbSensor`], DO-260B): 1 Hz; NACp 9 (95 % horizontal
//! position error < 30 m) and NACv 2 (< 3 m/s horizontally, < 15 ft/s
//! vertically); 0.5 s latency; 50 % reception at 20 km, none beyond 40 km;
//! 2 % dropouts.
//!
//! A report is received only from an `adsb_equipped` target, with
//! probability [`adsb_reception_probability`] at the range between the
//! ownship now and the target's reported (stamped) position. A report
//! received at `t` describes the target at `t − latency` and is stamped so;
//! the caller passes the truth at that time.
//!
//! - Horizontal position: truth + N(0, σ_h²) per axis, `σ_h = NACp bound /`
//!   [`HORIZONTAL_95_PERCENT_SIGMAS`] (the 95 % radius of a circular 2-D
//!   Gaussian is 2.4477 σ; the NACp bound is taken as the actual 95 %
//!   radius, the worst its category allows).
//! - Altitude: the truth altitude reported as a pressure altitude quantised
//!   to 25 ft ([`ADSB_ALTITUDE_QUANTUM_M`], round to nearest), with the
//!   uniform quantisation σ = 7.62 m / √12 ≈ 2.2 m. Pressure and geometric
//!   altitudes are taken as equal (no barometric offset).
//! - Velocity: truth + N(0, σ²) per axis, horizontally `σ = NACv horizontal
//!   bound / 2.4477`, vertically `σ = NACv vertical bound /`
//!   [`VERTICAL_95_PERCENT_SIGMAS`] (1-D 95 %).
//! - Address: [`adsb_icao`] of the truth index, a fixed fake address per
//!   target.
//!
//! Draw order of an attempt (always all six, received or not): one uniform
//! for reception, then standard normals for the north and east position,
//! then the north, east and down velocity.

use nalgebra::{Point3, Vector3};
use wellclear_core::OwnshipState;

use super::SensorChannel;
use crate::config::{AdsbSensor, nacp_bound_m, nacv_bounds_mps};
use crate::measurement::{MeasurementValue, TargetTruth};

/// The 95 % radius of a circular 2-D Gaussian in σ: `√(−2 ln 0.05)`.
pub const HORIZONTAL_95_PERCENT_SIGMAS: f64 = 2.4477;
/// The 95 % half-width of a 1-D Gaussian in σ.
pub const VERTICAL_95_PERCENT_SIGMAS: f64 = 1.96;
/// The step of a reported pressure altitude: 25 ft, m.
pub const ADSB_ALTITUDE_QUANTUM_M: f64 = 7.62;
/// The first fake ICAO address: target `i` reports [`adsb_icao`]`(i)`.
pub const ADSB_ICAO_BASE: u32 = 0xA0_0000;

/// The fake 24-bit ICAO address of target `truth_index`: `0xA00000 +
/// truth_index` (modulo 2²⁴).
///
/// ```
/// use wellclear_sense::sensors::adsb_icao;
/// assert_eq!(adsb_icao(0), 0xA00000);
/// assert_eq!(adsb_icao(5), 0xA00005);
/// ```
pub fn adsb_icao(truth_index: usize) -> u32 {
    ADSB_ICAO_BASE.wrapping_add(truth_index as u32) & 0xFF_FFFF
}

/// ADS-B reception probability at `range_m`: `(1 − dropout) / (1 + (r /
/// reception_range_m)⁴)` within `max_range_m`, 0 beyond (and for a
/// non-finite range).
///
/// ```
/// use wellclear_sense::config::AdsbSensor;
/// use wellclear_sense::sensors::adsb_reception_probability;
/// let adsb = AdsbSensor::default(); // 2 % dropout, 50 % at 20 km, none beyond 40 km
/// assert!((adsb_reception_probability(&adsb, 0.0) - 0.98).abs() < 1e-12);
/// assert!((adsb_reception_probability(&adsb, 20_000.0) - 0.49).abs() < 1e-12);
/// assert!((adsb_reception_probability(&adsb, 40_000.0) - 0.98 / 17.0).abs() < 1e-12);
/// assert_eq!(adsb_reception_probability(&adsb, 40_001.0), 0.0);
/// ```
pub fn adsb_reception_probability(config: &AdsbSensor, range_m: f64) -> f64 {
    if !(range_m.abs() <= config.max_range_m) {
        return 0.0;
    }
    (1.0 - config.dropout_probability) / (1.0 + (range_m / config.reception_range_m).powi(4))
}

/// The ADS-B model with its σ.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct AdsbModel {
    config: AdsbSensor,
    horizontal_sigma_m: f64,
    velocity_sigma_mps: Vector3<f64>,
}

impl AdsbModel {
    /// The model; a NACp or NACv outside its table gives NaN σ, hence no
    /// valid report.
    pub(super) fn new(config: &AdsbSensor) -> Self {
        let horizontal_sigma_m =
            nacp_bound_m(config.nacp).map_or(f64::NAN, |b| b / HORIZONTAL_95_PERCENT_SIGMAS);
        let (h, v) = nacv_bounds_mps(config.nacv).unwrap_or((f64::NAN, f64::NAN));
        let h = h / HORIZONTAL_95_PERCENT_SIGMAS;
        Self {
            config: *config,
            horizontal_sigma_m,
            velocity_sigma_mps: Vector3::new(h, h, v / VERTICAL_95_PERCENT_SIGMAS),
        }
    }

    /// Whether a target at `relative_ned_m` is within the maximum range.
    pub(super) fn can_see(&self, relative_ned_m: &Vector3<f64>) -> bool {
        relative_ned_m.norm() <= self.config.max_range_m
    }

    /// One attempt (see the module docs).
    pub(super) fn measure(
        &self,
        channel: &mut SensorChannel,
        own: &OwnshipState,
        target: &TargetTruth,
        truth_index: usize,
    ) -> Option<MeasurementValue> {
        let reception = channel.uniform();
        let position_north = channel.normal();
        let position_east = channel.normal();
        let velocity_noise =
            Vector3::from(channel.normals3()).component_mul(&self.velocity_sigma_mps);
        let range_m = (target.position_ned_m - own.position_ned_m).norm();
        if !(target.adsb_equipped && reception < adsb_reception_probability(&self.config, range_m))
        {
            return None;
        }
        let truth = &target.position_ned_m;
        let altitude_m = (-truth.z / ADSB_ALTITUDE_QUANTUM_M).round() * ADSB_ALTITUDE_QUANTUM_M;
        Some(MeasurementValue::PositionVelocity {
            position_ned_m: Point3::new(
                truth.x + self.horizontal_sigma_m * position_north,
                truth.y + self.horizontal_sigma_m * position_east,
                -altitude_m,
            ),
            position_sigma_m: Vector3::new(
                self.horizontal_sigma_m,
                self.horizontal_sigma_m,
                ADSB_ALTITUDE_QUANTUM_M / 12_f64.sqrt(),
            ),
            velocity_ned_mps: target.velocity_ned_mps + velocity_noise,
            velocity_sigma_mps: self.velocity_sigma_mps,
            icao: Some(adsb_icao(truth_index)),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::super::test_support::{
        N, assert_rate, assert_spread, attempts, own_north, target_at,
    };
    use super::super::{SensorChannel, SensorModel};
    use super::*;
    use crate::SensorKind;
    use crate::config::SensorConfig;
    use crate::measurement::Measurement;

    fn adsb(config: AdsbSensor) -> SensorConfig {
        SensorConfig::Adsb(config)
    }

    fn lossless() -> AdsbSensor {
        AdsbSensor {
            dropout_probability: 0.0,
            reception_range_m: 1e6,
            max_range_m: 1e6,
            ..AdsbSensor::default()
        }
    }

    /// The fields of a report.
    struct Report {
        position: Point3<f64>,
        position_sigma: Vector3<f64>,
        velocity: Vector3<f64>,
        velocity_sigma: Vector3<f64>,
        icao: Option<u32>,
    }

    fn parts(m: &Measurement) -> Report {
        match m.value {
            MeasurementValue::PositionVelocity {
                position_ned_m,
                position_sigma_m,
                velocity_ned_mps,
                velocity_sigma_mps,
                icao,
            } => Report {
                position: position_ned_m,
                position_sigma: position_sigma_m,
                velocity: velocity_ned_mps,
                velocity_sigma: velocity_sigma_mps,
                icao,
            },
            other => panic!("expected a position-velocity, got {other:?}"),
        }
    }

    #[test]
    fn unequipped_targets_never_report() {
        let mut target = target_at(1000.0, 0.0, 0.0);
        target.adsb_equipped = false;
        let got = attempts(adsb(lossless()), &own_north(), &target, 2000);
        assert!(got.iter().all(Option::is_none));
    }

    #[test]
    fn noise_matches_nacp_and_nacv() {
        for (nacp, nacv) in [(9, 2), (11, 4), (8, 1)] {
            let config = AdsbSensor {
                nacp,
                nacv,
                ..lossless()
            };
            let target = target_at(3000.0, -1000.0, -300.0);
            let got: Vec<Measurement> = attempts(adsb(config), &own_north(), &target, N)
                .into_iter()
                .flatten()
                .collect();
            assert_eq!(got.len(), N);
            let sigma_h = nacp_bound_m(nacp).unwrap() / 2.4477;
            let (vh, vv) = nacv_bounds_mps(nacv).unwrap();
            let sigma_v = [vh / 2.4477, vh / 2.4477, vv / 1.96];
            let first = parts(&got[0]);
            let (p0, ps0, vs0) = (first.position, first.position_sigma, first.velocity_sigma);
            assert_eq!(ps0.xy(), nalgebra::Vector2::repeat(sigma_h));
            assert!((ps0.z - 2.19970).abs() < 1e-5);
            assert_eq!(vs0, Vector3::from(sigma_v));
            assert!(
                (p0.z - -7.62 * 39.0).abs() < 1e-9,
                "300 m is 39.37 steps: {}",
                p0.z
            );
            for axis in 0..2 {
                let e: Vec<f64> = got
                    .iter()
                    .map(|m| parts(m).position[axis] - target.position_ned_m[axis])
                    .collect();
                assert_spread(&e, 0.0, sigma_h, "horizontal position");
            }
            for (axis, sigma) in sigma_v.iter().enumerate() {
                let e: Vec<f64> = got
                    .iter()
                    .map(|m| parts(m).velocity[axis] - target.velocity_ned_mps[axis])
                    .collect();
                assert_spread(&e, 0.0, *sigma, "velocity");
            }
        }
    }

    #[test]
    fn altitude_is_quantised_to_25_ft() {
        let model = SensorModel::new(adsb(lossless()), 0);
        let mut channel = SensorChannel::new(3, 0, 0);
        for (altitude_m, expected_m) in [
            (0.0, 0.0),
            (3.7, 0.0),
            (3.9, 7.62),
            (300.0, 297.18),
            (-12.0, -15.24),
        ] {
            let target = target_at(500.0, 0.0, -altitude_m);
            let m = model
                .measure(&mut channel, 0.0, &own_north(), &target, 0)
                .unwrap();
            let z = parts(&m).position.z;
            assert!(
                (-z - expected_m).abs() < 1e-9,
                "{altitude_m} m reported as {}",
                -z
            );
            let steps = -z / ADSB_ALTITUDE_QUANTUM_M;
            assert!((steps - steps.round()).abs() < 1e-9);
        }
    }

    #[test]
    fn reception_falls_with_range_as_the_formula() {
        let config = AdsbSensor::default();
        let mut previous = 1.0;
        for range_m in [1000.0, 15_000.0, 20_000.0, 30_000.0] {
            let p = adsb_reception_probability(&config, range_m);
            assert!(p < previous);
            previous = p;
            let got = attempts(adsb(config), &own_north(), &target_at(range_m, 0.0, 0.0), N);
            assert_rate(&got, p, "reception");
        }
        let beyond = attempts(
            adsb(config),
            &own_north(),
            &target_at(40_500.0, 0.0, 0.0),
            1000,
        );
        assert!(beyond.iter().all(Option::is_none));
        assert_eq!(adsb_reception_probability(&config, f64::NAN), 0.0);
    }

    #[test]
    fn stamps_transmission_time_and_fixed_address() {
        let config = AdsbSensor {
            latency_s: 0.6,
            ..lossless()
        };
        let model = SensorModel::new(adsb(config), 2);
        assert!((model.stamp_time_s(10.0) - 9.4).abs() < 1e-12);
        let mut channel = SensorChannel::new(9, 2, 4);
        let m = model
            .measure(
                &mut channel,
                10.0,
                &own_north(),
                &target_at(800.0, 0.0, 0.0),
                4,
            )
            .unwrap();
        assert!((m.time_s - 9.4).abs() < 1e-12);
        assert_eq!(m.sensor, 2);
        assert_eq!(m.truth_index, Some(4));
        assert_eq!(parts(&m).icao, Some(0xA00004));
        let paper = SensorModel::new(SensorConfig::default_of(SensorKind::Paper), 0);
        assert_eq!(paper.stamp_time_s(10.0), 10.0);
    }

    #[test]
    fn sees_within_maximum_range() {
        let model = SensorModel::new(adsb(AdsbSensor::default()), 0);
        assert!(model.can_see(&own_north(), &Point3::new(0.0, 39_000.0, 0.0)));
        assert!(!model.can_see(&own_north(), &Point3::new(0.0, 41_000.0, 0.0)));
    }

    #[test]
    fn an_unchecked_nacp_never_reports() {
        let config = AdsbSensor {
            nacp: 3,
            ..lossless()
        };
        let got = attempts(adsb(config), &own_north(), &target_at(100.0, 0.0, 0.0), 100);
        assert!(got.iter().all(Option::is_none));
    }
}
