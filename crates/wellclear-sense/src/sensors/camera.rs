//! The passive EO/IR camera (PCAS-like): bearings, and optionally a range
//! from the target's apparent size.
//!
//! Defaults ([`CameraSensor`]): 15 Hz frames; σ = 0.5 mrad per angle; a
//! field of regard of 220° × 40° (±110° from the heading, DO-365; ±20°
//! elevation); detection `p_max / (1 + (r / r₅₀)⁴)` with `r₅₀ = 2 km ×
//! wingspan / 10 m` and `p_max = 0.98`; a size-based range with a 20 %
//! wingspan prior and a 0.5 mrad size error.
//!
//! A target inside the field of regard (see the frame module) is detected
//! in a frame with probability [`camera_detection_probability`]. Its
//! azimuth and elevation of (target − own), local NED, get N(0, σ²) each;
//! the azimuth is wrapped to (−π, π], the elevation clamped to ±π/2. No
//! velocity; the measurement carries the ownship's position.
//!
//! **Range from size.** The camera does not know the target's wingspan `w`:
//! it guesses it from the target's class, `ŵ = w (1 + e_prior)`, with
//! `e_prior ~ N(0, size_prior_sigma)` drawn **once per (sensor, target)
//! channel** (a wrong class guess is a bias, not noise; the factor is kept
//! ≥ [`MIN_CLASS_FACTOR`]). It measures the angular size `w / r` with a
//! relative error `e_size ~ N(0, size_sigma_rad · r / w)` per frame, so
//! `r̂ = r (1 + e_prior)(1 + e_size)` (the first order of `ŵ / θ̂`), clamped
//! to ≥ [`MIN_RANGE_M`](super::MIN_RANGE_M). The reported error is
//! split as the tracker needs it ([`Range`]): the per-frame σ
//! [`camera_size_range_sigma_m`] and the class prior's relative bias,
//! common to the channel's frames, `scale_sigma` =
//! [`camera_range_bias_sigma`]`(size_prior_sigma)` (relative to `r̂`; 0.25
//! for the default 20 % prior). Both are
//! evaluated at what the camera knows, its own `r̂` and `ŵ` (`r̂ / ŵ` is
//! its measured angular size); evaluated at the truth they would leak the
//! true range to the tracker.
//!
//! Draw order: the class-prior error (a standard normal, at the channel's
//! first attempt only), then per attempt, always all four: one uniform for
//! detection, standard normals for azimuth, elevation and size (the size
//! draw even without `range_from_size`).

use nalgebra::Vector3;
use wellclear_core::OwnshipState;

use super::frame::{FieldOfRegard, perturb_angles};
use super::{MIN_RANGE_M, SensorChannel};
use crate::config::{CameraSensor, REFERENCE_WINGSPAN_M};
use crate::measurement::{Angles, MeasurementValue, Range, TargetTruth, azimuth_elevation};

/// Smallest factor `1 + e_prior` of the camera's wingspan guess: a guess of
/// at least a tenth of the true wingspan (the clamp matters only for a
/// `size_prior_sigma` of 0.2 at 4.5 σ).
pub const MIN_CLASS_FACTOR: f64 = 0.1;

/// Probability that the camera detects a target of `wingspan_m` at
/// `range_m` in one frame: `p_max / (1 + (r / r₅₀)⁴)`, `r₅₀ =
/// half_detection_range_m × wingspan / REFERENCE_WINGSPAN_M`; 0 for a
/// wingspan ≤ 0 or non-finite input.
///
/// ```
/// use wellclear_sense::config::CameraSensor;
/// use wellclear_sense::sensors::camera_detection_probability;
/// let camera = CameraSensor::default(); // r50 = 2 km for 10 m, p_max = 0.98
/// assert!((camera_detection_probability(&camera, 2000.0, 10.0) - 0.49).abs() < 1e-12);
/// assert!((camera_detection_probability(&camera, 4000.0, 20.0) - 0.49).abs() < 1e-12);
/// assert!((camera_detection_probability(&camera, 4000.0, 10.0) - 0.98 / 17.0).abs() < 1e-12);
/// assert!((camera_detection_probability(&camera, 0.0, 10.0) - 0.98).abs() < 1e-12);
/// ```
pub fn camera_detection_probability(config: &CameraSensor, range_m: f64, wingspan_m: f64) -> f64 {
    let half_range_m = config.half_detection_range_m * wingspan_m / REFERENCE_WINGSPAN_M;
    let p = config.max_detection_probability / (1.0 + (range_m / half_range_m).powi(4));
    if half_range_m > 0.0 && p.is_finite() {
        p
    } else {
        0.0
    }
}

/// σ of the camera's size-based range, m: `r √(size_prior_sigma² +
/// (size_sigma_rad · r / wingspan)²)` (infinite for a wingspan ≤ 0).
///
/// ```
/// use wellclear_sense::config::CameraSensor;
/// use wellclear_sense::sensors::camera_range_sigma_m;
/// let camera = CameraSensor::default(); // 20 % prior, 0.5 mrad size error
/// // 1 km, 10 m: 1000 √(0.2² + 0.05²) ≈ 206 m.
/// assert!((camera_range_sigma_m(&camera, 1000.0, 10.0) - 206.155_281).abs() < 1e-6);
/// // 4 km, 10 m: the size term equals the prior.
/// assert!((camera_range_sigma_m(&camera, 4000.0, 10.0) - 4000.0 * 0.08_f64.sqrt()).abs() < 1e-9);
/// ```
pub fn camera_range_sigma_m(config: &CameraSensor, range_m: f64, wingspan_m: f64) -> f64 {
    if !(wingspan_m > 0.0) {
        return f64::INFINITY;
    }
    range_m
        * config
            .size_prior_sigma
            .hypot(config.size_sigma_rad * range_m / wingspan_m)
}

/// The per-frame σ of the camera's size-based range, m: `size_sigma_rad ·
/// r² / wingspan` (the error of the angular size alone; infinite for a
/// wingspan ≤ 0). The class prior adds a bias of `size_prior_sigma · r`
/// common to all frames of a target (see the module docs).
///
/// ```
/// use wellclear_sense::config::CameraSensor;
/// use wellclear_sense::sensors::camera_size_range_sigma_m;
/// let camera = CameraSensor::default(); // 0.5 mrad size error
/// // 1 km, 10 m: 0.5e-3 × 1000² / 10 = 50 m.
/// assert!((camera_size_range_sigma_m(&camera, 1000.0, 10.0) - 50.0).abs() < 1e-9);
/// ```
pub fn camera_size_range_sigma_m(config: &CameraSensor, range_m: f64, wingspan_m: f64) -> f64 {
    if !(wingspan_m > 0.0) {
        return f64::INFINITY;
    }
    config.size_sigma_rad * range_m * range_m / wingspan_m
}

/// The σ of the class prior's bias relative to the *size-based* range, the
/// `scale_sigma` the camera reports: `√E[(b / (1 + b))²]` for the class
/// factor `1 + b`, `b ~ N(0, size_prior_sigma²)`, kept ≥
/// [`MIN_CLASS_FACTOR`]. The range the camera reports is `r̂ = r (1 + b)`
/// (less per-frame noise), so its error `r̂ − r` is `r̂ b / (1 + b)`: as a
/// fraction of what the camera and the tracker know, `r̂`, the error is
/// `b / (1 + b)`, whose spread is wider than `b`'s (a short guess of the
/// wingspan shrinks `r̂` and the error with it less than a long one grows
/// them). By the trapezoidal rule over ±10 σ of `b` in 4000 steps.
///
/// ```
/// use wellclear_sense::sensors::camera_range_bias_sigma;
/// assert_eq!(camera_range_bias_sigma(0.0), 0.0);
/// // Small priors: ≈ σ √(1 + 9σ²).
/// assert!((camera_range_bias_sigma(0.01) - 0.01 * (1.0f64 + 9e-4).sqrt()).abs() < 1e-7);
/// // The default 20 % prior: 25 %.
/// assert!((camera_range_bias_sigma(0.2) - 0.25).abs() < 0.01);
/// ```
pub fn camera_range_bias_sigma(size_prior_sigma: f64) -> f64 {
    if !(size_prior_sigma > 0.0 && size_prior_sigma.is_finite()) {
        return 0.0;
    }
    const STEPS: u32 = 4_000;
    const HALF_WIDTH: f64 = 10.0;
    let step = 2.0 * HALF_WIDTH / f64::from(STEPS);
    let mut sum = 0.0;
    for k in 0..=STEPS {
        let n = -HALF_WIDTH + f64::from(k) * step;
        let b = size_prior_sigma * n;
        let factor = (1.0 + b).max(MIN_CLASS_FACTOR);
        let relative = (factor - 1.0) / factor;
        let weight = if k == 0 || k == STEPS { 0.5 } else { 1.0 };
        sum += weight * relative * relative * (-0.5 * n * n).exp();
    }
    (sum * step / (2.0 * std::f64::consts::PI).sqrt()).sqrt()
}

/// The camera model with its field of regard.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct CameraModel {
    config: CameraSensor,
    field: FieldOfRegard,
    /// [`camera_range_bias_sigma`] of the settings' prior.
    range_bias_sigma: f64,
}

impl CameraModel {
    pub(super) fn new(config: &CameraSensor) -> Self {
        Self {
            config: *config,
            field: FieldOfRegard::new(config.azimuth_field_deg, config.elevation_field_deg),
            range_bias_sigma: camera_range_bias_sigma(config.size_prior_sigma),
        }
    }

    /// Whether a target at `relative_ned_m` is in the field of regard.
    pub(super) fn can_see(&self, own: &OwnshipState, relative_ned_m: &Vector3<f64>) -> bool {
        self.field.contains(own, relative_ned_m)
    }

    /// One frame (see the module docs).
    pub(super) fn measure(
        &self,
        channel: &mut SensorChannel,
        own: &OwnshipState,
        target: &TargetTruth,
    ) -> Option<MeasurementValue> {
        let class_error = channel.class_error();
        let detection = channel.uniform();
        let azimuth_noise = channel.normal();
        let elevation_noise = channel.normal();
        let size_noise = channel.normal();
        let relative_ned_m = target.position_ned_m - own.position_ned_m;
        let range_m = relative_ned_m.norm();
        let p = camera_detection_probability(&self.config, range_m, target.wingspan_m);
        if !(self.field.contains(own, &relative_ned_m) && detection < p) {
            return None;
        }
        let (azimuth_rad, elevation_rad) = azimuth_elevation(&relative_ned_m);
        let sigma_rad = self.config.sigma_rad;
        let (azimuth_rad, elevation_rad) = perturb_angles(
            azimuth_rad,
            elevation_rad,
            sigma_rad * azimuth_noise,
            sigma_rad * elevation_noise,
        );
        let range = self
            .config
            .range_from_size
            .then(|| self.size_range(range_m, target.wingspan_m, class_error, size_noise));
        Some(MeasurementValue::Angles(Angles {
            own_position_ned_m: own.position_ned_m,
            azimuth_rad,
            elevation_rad,
            sigma_rad,
            range,
        }))
    }

    /// The size-based range from the standard normals of the class prior
    /// and of this frame's size measurement.
    fn size_range(
        &self,
        range_m: f64,
        wingspan_m: f64,
        class_error: f64,
        size_noise: f64,
    ) -> Range {
        let class_factor = (1.0 + self.config.size_prior_sigma * class_error).max(MIN_CLASS_FACTOR);
        let size_factor = 1.0 + self.config.size_sigma_rad * range_m / wingspan_m * size_noise;
        let estimate_m = (range_m * class_factor * size_factor).max(MIN_RANGE_M);
        Range {
            range_m: estimate_m,
            sigma_m: camera_size_range_sigma_m(&self.config, estimate_m, wingspan_m * class_factor),
            scale_sigma: self.range_bias_sigma,
        }
    }
}

#[cfg(test)]
mod tests {
    use nalgebra::Point3;

    use super::super::test_support::{
        N, assert_rate, assert_spread, attempts, mean_sd, own_north, target_at,
    };
    use super::super::{SensorChannel, SensorModel};
    use super::*;
    use crate::SensorKind;
    use crate::config::SensorConfig;
    use crate::measurement::Measurement;

    fn camera(config: CameraSensor) -> SensorConfig {
        SensorConfig::Camera(config)
    }

    fn angles(m: &Measurement) -> Angles {
        match m.value {
            MeasurementValue::Angles(a) => a,
            other => panic!("expected angles, got {other:?}"),
        }
    }

    fn sure() -> CameraSensor {
        CameraSensor {
            max_detection_probability: 1.0,
            half_detection_range_m: 1e6,
            ..CameraSensor::default()
        }
    }

    #[test]
    fn detection_rate_follows_range_and_wingspan() {
        let config = CameraSensor::default();
        let half = config.max_detection_probability * 0.5;
        let small = target_at(2000.0, 0.0, 0.0);
        assert_rate(
            &attempts(camera(config), &own_north(), &small, N),
            half,
            "10 m at 2 km",
        );
        // A 20 m wingspan is seen twice as far: half at 4 km, more at 2 km.
        let big_far = TargetTruth {
            wingspan_m: 20.0,
            ..target_at(4000.0, 0.0, 0.0)
        };
        let big_near = TargetTruth {
            wingspan_m: 20.0,
            ..small
        };
        assert_rate(
            &attempts(camera(config), &own_north(), &big_far, N),
            half,
            "20 m at 4 km",
        );
        let p = 0.98 / (1.0 + 1.0 / 16.0);
        assert_rate(
            &attempts(camera(config), &own_north(), &big_near, N),
            p,
            "20 m at 2 km",
        );
        let far = target_at(4000.0, 0.0, 0.0);
        assert_rate(
            &attempts(camera(config), &own_north(), &far, N),
            0.98 / 17.0,
            "10 m at 4 km",
        );
        let near = target_at(200.0, 0.0, 0.0);
        assert_rate(
            &attempts(camera(config), &own_north(), &near, N),
            0.98 / (1.0 + 1e-4),
            "near",
        );
    }

    #[test]
    fn never_detects_outside_the_field_of_regard() {
        let behind = target_at(-500.0, 0.0, 0.0);
        let above = target_at(500.0, 0.0, -500.0 * 21_f64.to_radians().tan());
        let beside = target_at(
            500.0 * 120_f64.to_radians().cos(),
            500.0 * 120_f64.to_radians().sin(),
            0.0,
        );
        for target in [behind, above, beside] {
            let got = attempts(camera(sure()), &own_north(), &target, 2000);
            assert!(got.iter().all(Option::is_none), "{target:?}");
            let model = SensorModel::new(camera(sure()), 0);
            assert!(!model.can_see(&own_north(), &target.position_ned_m));
        }
        // 19° up and 100° right are inside.
        let (s, c) = 100_f64.to_radians().sin_cos();
        let inside = target_at(500.0 * c, 500.0 * s, -500.0 * 19_f64.to_radians().tan());
        assert!(
            attempts(camera(sure()), &own_north(), &inside, 10)
                .iter()
                .all(Option::is_some)
        );
    }

    #[test]
    fn field_of_regard_follows_the_heading() {
        let east_bound = OwnshipState::new(
            Point3::new(100.0, 100.0, -50.0),
            Vector3::new(0.0, 35.0, 0.0),
        );
        let to_east = target_at(100.0, 1100.0, -50.0);
        let to_west = target_at(100.0, -900.0, -50.0);
        let got = attempts(camera(sure()), &east_bound, &to_east, 10);
        assert!(got.iter().all(Option::is_some));
        let a = angles(&got[0].unwrap());
        assert!((a.azimuth_rad - std::f64::consts::FRAC_PI_2).abs() < 0.01);
        assert_eq!(a.own_position_ned_m, east_bound.position_ned_m);
        assert!(
            attempts(camera(sure()), &east_bound, &to_west, 100)
                .iter()
                .all(Option::is_none)
        );
    }

    #[test]
    fn angle_noise_has_the_configured_spread() {
        let config = CameraSensor {
            sigma_rad: 2e-3,
            ..sure()
        };
        // North-west and a little up: azimuth −π/4.
        let target = target_at(1000.0, -1000.0, -100.0);
        let (az, el) = azimuth_elevation(&(target.position_ned_m - Point3::origin()));
        let got: Vec<Angles> = attempts(camera(config), &own_north(), &target, N)
            .iter()
            .flatten()
            .map(angles)
            .collect();
        assert_eq!(got.len(), N);
        let az_samples: Vec<f64> = got.iter().map(|a| a.azimuth_rad).collect();
        let el_samples: Vec<f64> = got.iter().map(|a| a.elevation_rad).collect();
        assert_spread(&az_samples, az, 2e-3, "azimuth");
        assert_spread(&el_samples, el, 2e-3, "elevation");
        assert!(got.iter().all(|a| a.sigma_rad == 2e-3));
    }

    #[test]
    fn azimuth_is_wrapped_near_south() {
        let south_bound = OwnshipState::new(Point3::origin(), Vector3::new(-40.0, 0.0, 0.0));
        let config = CameraSensor {
            sigma_rad: 0.05,
            ..sure()
        };
        let target = target_at(-1000.0, 0.0, 0.0);
        let got: Vec<Angles> = attempts(camera(config), &south_bound, &target, 500)
            .iter()
            .flatten()
            .map(angles)
            .collect();
        assert!(got.iter().all(
            |a| a.azimuth_rad > -std::f64::consts::PI && a.azimuth_rad <= std::f64::consts::PI
        ));
        assert!(got.iter().any(|a| a.azimuth_rad < 0.0) && got.iter().any(|a| a.azimuth_rad > 0.0));
    }

    #[test]
    fn size_range_bias_is_per_channel_and_noise_per_frame() {
        let target = target_at(1000.0, 0.0, 0.0);
        let config = sure();
        let model = SensorModel::new(camera(config), 0);
        let mut channel_biases = Vec::new();
        for target_index in 0..400 {
            let mut channel = SensorChannel::new(5, 0, target_index);
            let ranges: Vec<f64> = (0..200)
                .filter_map(|_| {
                    model.measure(&mut channel, 0.0, &own_north(), &target, target_index)
                })
                .map(|m| angles(&m).range.unwrap().range_m)
                .collect();
            let (mean, sd) = mean_sd(&ranges);
            // Per frame only the size error: 1000 · 0.5e-3 · 1000 / 10 = 5 % of the biased range.
            assert!(
                (sd / mean - 0.05).abs() < 0.015,
                "frame spread {sd} of {mean}"
            );
            channel_biases.push(mean / 1000.0 - 1.0);
        }
        // Across channels, the class prior: 20 %.
        assert_spread(&channel_biases, 0.0, 0.2 * 1.0, "class prior");
    }

    #[test]
    fn size_range_sigmas_are_the_formulas_at_the_estimate() {
        let target = target_at(2000.0, 0.0, 0.0);
        let config = CameraSensor {
            size_prior_sigma: 0.0,
            ..sure()
        };
        for m in attempts(camera(config), &own_north(), &target, 50)
            .iter()
            .flatten()
        {
            let range = angles(m).range.unwrap();
            let expected = camera_size_range_sigma_m(&config, range.range_m, 10.0);
            assert!((range.sigma_m - expected).abs() < 1e-9 * expected);
            assert_eq!(range.scale_sigma, 0.0);
            let total = camera_range_sigma_m(&config, range.range_m, 10.0);
            assert!((range.total_sigma_m() - total).abs() < 1e-9 * total);
        }
        // The class prior is reported as the bias common to the frames.
        for m in attempts(camera(sure()), &own_north(), &target, 5)
            .iter()
            .flatten()
        {
            assert_eq!(
                angles(m).range.unwrap().scale_sigma,
                camera_range_bias_sigma(0.2)
            );
        }
        let without = CameraSensor {
            range_from_size: false,
            ..sure()
        };
        let got = attempts(camera(without), &own_north(), &target, 5);
        assert!(got.iter().flatten().all(|m| angles(m).range.is_none()));
        assert_eq!(camera_range_sigma_m(&config, 10.0, 0.0), f64::INFINITY);
    }

    #[test]
    fn far_size_ranges_stay_positive() {
        let config = CameraSensor {
            size_sigma_rad: 5e-2,
            size_prior_sigma: 3.0,
            ..sure()
        };
        let target = target_at(30_000.0, 0.0, 0.0);
        let got: Vec<Measurement> = attempts(camera(config), &own_north(), &target, 2000)
            .into_iter()
            .flatten()
            .collect();
        assert_eq!(got.len(), 2000);
        assert!(
            got.iter()
                .all(|m| m.is_valid() && angles(m).range.unwrap().range_m >= MIN_RANGE_M)
        );
    }

    #[test]
    fn zero_wingspan_is_never_detected() {
        let target = TargetTruth {
            wingspan_m: 0.0,
            ..target_at(10.0, 0.0, 0.0)
        };
        assert!(
            attempts(camera(CameraSensor::default()), &own_north(), &target, 200)
                .iter()
                .all(Option::is_none)
        );
        assert_eq!(
            camera_detection_probability(&CameraSensor::default(), 0.0, 0.0),
            0.0
        );
        let default = SensorModel::new(SensorConfig::default_of(SensorKind::Camera), 0);
        assert!(default.can_see(&own_north(), &Point3::new(50_000.0, 0.0, 0.0)));
    }
}
