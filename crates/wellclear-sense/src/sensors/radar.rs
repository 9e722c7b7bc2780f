//! The airborne radar: range, azimuth and elevation.
//!
//! Defaults ([`RadarSensor`]): 5 Hz scans; σ = 5 m in range, 1° in azimuth
//! and elevation; a field of regard of 120° × 40° (±60° from the heading,
//! ±20° from the horizon, an electronically scanned panel); 5 km maximum
//! range; 90 % detection per scan.
//!
//! A target inside the field of regard (see the frame module) and within
//! the maximum range is detected with `detection_probability`. The range
//! gets N(0, σ_r²) and is clamped to ≥ [`MIN_RANGE_M`]; azimuth and
//! elevation get N(0, σ²) each (σ in degrees converted to radians), the
//! azimuth wrapped to (−π, π], the elevation clamped to ±π/2. No velocity
//! (no Doppler); the measurement carries the ownship's position.
//!
//! [`Angles`] has one σ for both angles: it reports the **larger** of the
//! azimuth and elevation σ, conservative for the smaller one (equal in the
//! defaults).
//!
//! Draw order of an attempt (always all four, detected or not): one
//! uniform for detection, then standard normals for range, azimuth and
//! elevation.

use nalgebra::Vector3;
use wellclear_core::OwnshipState;

use super::frame::{FieldOfRegard, perturb_angles};
use super::{MIN_RANGE_M, SensorChannel};
use crate::config::RadarSensor;
use crate::measurement::{Angles, MeasurementValue, Range, TargetTruth, azimuth_elevation};

/// The radar model with its σ in radians and its field of regard.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct RadarModel {
    config: RadarSensor,
    azimuth_sigma_rad: f64,
    elevation_sigma_rad: f64,
    field: FieldOfRegard,
}

impl RadarModel {
    pub(super) fn new(config: &RadarSensor) -> Self {
        Self {
            config: *config,
            azimuth_sigma_rad: config.azimuth_sigma_deg.to_radians(),
            elevation_sigma_rad: config.elevation_sigma_deg.to_radians(),
            field: FieldOfRegard::new(config.azimuth_field_deg, config.elevation_field_deg),
        }
    }

    /// Whether a target at `relative_ned_m` is in the field of regard and
    /// within the maximum range.
    pub(super) fn can_see(&self, own: &OwnshipState, relative_ned_m: &Vector3<f64>) -> bool {
        relative_ned_m.norm() <= self.config.max_range_m && self.field.contains(own, relative_ned_m)
    }

    /// One scan (see the module docs).
    pub(super) fn measure(
        &self,
        channel: &mut SensorChannel,
        own: &OwnshipState,
        target: &TargetTruth,
    ) -> Option<MeasurementValue> {
        let detection = channel.uniform();
        let range_noise = channel.normal();
        let azimuth_noise = channel.normal();
        let elevation_noise = channel.normal();
        let relative_ned_m = target.position_ned_m - own.position_ned_m;
        if !(self.can_see(own, &relative_ned_m) && detection < self.config.detection_probability) {
            return None;
        }
        let (azimuth_rad, elevation_rad) = azimuth_elevation(&relative_ned_m);
        let (azimuth_rad, elevation_rad) = perturb_angles(
            azimuth_rad,
            elevation_rad,
            self.azimuth_sigma_rad * azimuth_noise,
            self.elevation_sigma_rad * elevation_noise,
        );
        let range_m =
            (relative_ned_m.norm() + self.config.range_sigma_m * range_noise).max(MIN_RANGE_M);
        Some(MeasurementValue::Angles(Angles {
            own_position_ned_m: own.position_ned_m,
            azimuth_rad,
            elevation_rad,
            sigma_rad: self.azimuth_sigma_rad.max(self.elevation_sigma_rad),
            range: Some(Range::unbiased(range_m, self.config.range_sigma_m)),
        }))
    }
}

#[cfg(test)]
mod tests {
    use nalgebra::Point3;

    use super::super::SensorModel;
    use super::super::test_support::{
        N, assert_rate, assert_spread, attempts, own_north, target_at,
    };
    use super::*;
    use crate::SensorKind;
    use crate::config::SensorConfig;
    use crate::measurement::Measurement;

    fn radar(config: RadarSensor) -> SensorConfig {
        SensorConfig::Radar(config)
    }

    fn sure() -> RadarSensor {
        RadarSensor {
            detection_probability: 1.0,
            ..RadarSensor::default()
        }
    }

    fn angles(m: &Measurement) -> Angles {
        match m.value {
            MeasurementValue::Angles(a) => a,
            other => panic!("expected angles, got {other:?}"),
        }
    }

    #[test]
    fn detects_only_within_maximum_range() {
        let near = attempts(
            radar(sure()),
            &own_north(),
            &target_at(4900.0, 0.0, 0.0),
            200,
        );
        assert!(near.iter().all(Option::is_some));
        let far = attempts(
            radar(sure()),
            &own_north(),
            &target_at(5100.0, 0.0, 0.0),
            200,
        );
        assert!(far.iter().all(Option::is_none));
        let model = SensorModel::new(radar(sure()), 0);
        assert!(model.can_see(&own_north(), &Point3::new(4900.0, 0.0, 0.0)));
        assert!(!model.can_see(&own_north(), &Point3::new(5100.0, 0.0, 0.0)));
    }

    #[test]
    fn detects_only_in_the_field_of_regard() {
        let (s, c) = 65_f64.to_radians().sin_cos();
        for target in [
            target_at(1000.0 * c, 1000.0 * s, 0.0),
            target_at(1000.0 * c, -1000.0 * s, 0.0),
            target_at(-1000.0, 0.0, 0.0),
            target_at(1000.0, 0.0, -1000.0 * 21_f64.to_radians().tan()),
            target_at(1000.0, 0.0, 1000.0 * 21_f64.to_radians().tan()),
        ] {
            let got = attempts(radar(sure()), &own_north(), &target, 200);
            assert!(got.iter().all(Option::is_none), "{target:?}");
        }
        let (s, c) = 55_f64.to_radians().sin_cos();
        let inside = target_at(1000.0 * c, -1000.0 * s, -1000.0 * 19_f64.to_radians().tan());
        assert!(
            attempts(radar(sure()), &own_north(), &inside, 200)
                .iter()
                .all(Option::is_some)
        );
    }

    #[test]
    fn detection_rate_is_the_configured_probability() {
        let default = SensorConfig::default_of(SensorKind::Radar);
        let got = attempts(default, &own_north(), &target_at(3000.0, 500.0, -100.0), N);
        assert_rate(&got, 0.9, "radar detection");
    }

    #[test]
    fn noise_has_the_configured_spread() {
        let config = RadarSensor {
            azimuth_sigma_deg: 2.0,
            ..sure()
        };
        let target = target_at(3000.0, 400.0, -200.0);
        let relative = target.position_ned_m - Point3::origin();
        let (az, el) = azimuth_elevation(&relative);
        let got: Vec<Angles> = attempts(radar(config), &own_north(), &target, N)
            .iter()
            .flatten()
            .map(angles)
            .collect();
        assert_eq!(got.len(), N);
        let ranges: Vec<f64> = got.iter().map(|a| a.range.unwrap().range_m).collect();
        assert_spread(&ranges, relative.norm(), 5.0, "range");
        let azimuths: Vec<f64> = got.iter().map(|a| a.azimuth_rad).collect();
        assert_spread(&azimuths, az, 2_f64.to_radians(), "azimuth");
        let elevations: Vec<f64> = got.iter().map(|a| a.elevation_rad).collect();
        assert_spread(&elevations, el, 1_f64.to_radians(), "elevation");
        // One σ for both angles: the larger.
        assert!(
            got.iter()
                .all(|a| a.sigma_rad == 2_f64.to_radians() && a.range.unwrap().sigma_m == 5.0)
        );
    }

    #[test]
    fn short_ranges_stay_positive() {
        let config = RadarSensor {
            range_sigma_m: 50.0,
            ..sure()
        };
        let got = attempts(radar(config), &own_north(), &target_at(2.0, 0.0, 0.0), 500);
        assert!(
            got.iter()
                .flatten()
                .all(|m| m.is_valid() && angles(m).range.unwrap().range_m >= MIN_RANGE_M)
        );
    }
}
