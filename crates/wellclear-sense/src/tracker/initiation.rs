//! The first estimate of a new track, from the one measurement that
//! started it.
//!
//! - Position: `p = z`, `v = 0` with σ = `initial_velocity_sigma_mps` per
//!   axis (the target's velocity is unknown; zero is the unbiased guess
//!   over directions).
//! - Position and velocity: the measurement itself.
//! - Angles with range: `p = own + r u` (`u` the line of sight), position
//!   covariance `σ_r² u uᵀ + (r σ_θ)² (I − u uᵀ)`: the range error along
//!   the line of sight, the angular error across it. A range with a bias
//!   ([`crate::Range`]: `σ_r² = σ_w² + (σ_b r)²`) also starts the track's
//!   [`RangeScaleBias`], correlated with the start's error along the line
//!   of sight: the error (truth minus estimate) is `−(r b + w) u`, so `c =
//!   −σ_b² r u`.
//! - Angles alone (a camera without range): the same with the range prior
//!   `bearing_range_prior_m ± bearing_range_prior_sigma_m` along the line of
//!   sight. The prior is wide and the across-line σ uses the prior range;
//!   the range becomes observable only when the ownship manoeuvres.
//!
//! A floor on every variance keeps the covariance positive definite when a
//! σ is zero; the result is refused (`None`) unless it is finite and
//! positive definite.

use nalgebra::{Matrix3, Matrix6, Vector3, Vector6};

use super::consider::RangeScaleBias;
use super::filter::{
    POSITION_VARIANCE_FLOOR_M2, VELOCITY_VARIANCE_FLOOR_M2PS2, is_positive_definite,
};
use crate::config::TrackerConfig;
use crate::measurement::{Measurement, MeasurementValue, line_of_sight};

/// State, covariance and range bias of a track started from `measurement`.
pub(crate) fn initial_estimate(
    measurement: &Measurement,
    config: &TrackerConfig,
) -> Option<(Vector6<f64>, Matrix6<f64>, Option<RangeScaleBias>)> {
    let mut range_bias = None;
    let velocity_variance = config.initial_velocity_sigma_mps.powi(2);
    let (position, position_covariance, velocity, velocity_covariance) = match &measurement.value {
        MeasurementValue::Position {
            position_ned_m,
            sigma_m,
        } => (
            position_ned_m.coords,
            Matrix3::from_diagonal(&sigma_m.map(|s| s * s)),
            Vector3::zeros(),
            Matrix3::from_diagonal_element(velocity_variance),
        ),
        MeasurementValue::PositionVelocity {
            position_ned_m,
            position_sigma_m,
            velocity_ned_mps,
            velocity_sigma_mps,
            ..
        } => (
            position_ned_m.coords,
            Matrix3::from_diagonal(&position_sigma_m.map(|s| s * s)),
            *velocity_ned_mps,
            Matrix3::from_diagonal(&velocity_sigma_mps.map(|s| s * s)),
        ),
        MeasurementValue::Angles(angles) => {
            let (range_m, range_sigma_m) = match angles.range {
                Some(range) => (range.range_m, range.total_sigma_m()),
                None => (
                    config.bearing_range_prior_m,
                    config.bearing_range_prior_sigma_m,
                ),
            };
            let u = line_of_sight(angles.azimuth_rad, angles.elevation_rad);
            if let Some(range) = angles.range.filter(|r| r.scale_sigma > 0.0) {
                let mut bias = RangeScaleBias::new(measurement.sensor, range.scale_sigma.powi(2));
                bias.cross_covariance
                    .fixed_rows_mut::<3>(0)
                    .copy_from(&(u * (-bias.variance * range.range_m)));
                range_bias = Some(bias);
            }
            let along = u * u.transpose();
            let across = Matrix3::identity() - along;
            (
                angles.own_position_ned_m.coords + u * range_m,
                along * range_sigma_m.powi(2) + across * (range_m * angles.sigma_rad).powi(2),
                Vector3::zeros(),
                Matrix3::from_diagonal_element(velocity_variance),
            )
        }
    };
    let mut state = Vector6::zeros();
    state.fixed_rows_mut::<3>(0).copy_from(&position);
    state.fixed_rows_mut::<3>(3).copy_from(&velocity);
    let mut covariance = Matrix6::zeros();
    covariance.fixed_view_mut::<3, 3>(0, 0).copy_from(
        &(position_covariance + Matrix3::from_diagonal_element(POSITION_VARIANCE_FLOOR_M2)),
    );
    covariance.fixed_view_mut::<3, 3>(3, 3).copy_from(
        &(velocity_covariance + Matrix3::from_diagonal_element(VELOCITY_VARIANCE_FLOOR_M2PS2)),
    );
    let covariance = super::filter::symmetrise(&covariance);
    let bias_finite =
        range_bias.is_none_or(|b: RangeScaleBias| b.cross_covariance.iter().all(|v| v.is_finite()));
    (state.iter().all(|v| v.is_finite()) && bias_finite && is_positive_definite(&covariance))
        .then_some((state, covariance, range_bias))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::measurement::{Angles, Range};
    use approx::assert_relative_eq;
    use nalgebra::Point3;

    fn angles(range: Option<Range>) -> Measurement {
        Measurement {
            time_s: 1.0,
            sensor: 0,
            value: MeasurementValue::Angles(Angles {
                own_position_ned_m: Point3::new(100.0, 0.0, -500.0),
                azimuth_rad: std::f64::consts::FRAC_PI_2,
                elevation_rad: 0.0,
                sigma_rad: 1e-3,
                range,
            }),
            truth_index: None,
        }
    }

    #[test]
    fn range_and_bearing_start_on_the_line_of_sight() {
        let config = TrackerConfig::default();
        let m = angles(Some(Range::unbiased(2000.0, 50.0)));
        let (x, p, bias) = initial_estimate(&m, &config).unwrap();
        assert_eq!(bias, None);
        // Due east, level.
        assert_relative_eq!(
            x.fixed_rows::<3>(0).into_owned(),
            Vector3::new(100.0, 2000.0, -500.0),
            epsilon = 1e-9
        );
        // σ along the line of sight (east) is the range σ, across it r σ_θ.
        assert_relative_eq!(p[(1, 1)].sqrt(), 50.0, epsilon = 1e-6);
        assert_relative_eq!(p[(0, 0)].sqrt(), 2.0, epsilon = 1e-6);
        assert_relative_eq!(p[(2, 2)].sqrt(), 2.0, epsilon = 1e-6);
        assert_relative_eq!(p[(3, 3)].sqrt(), 60.0, epsilon = 1e-6);
    }

    #[test]
    fn a_biased_range_starts_the_bias_along_the_line_of_sight() {
        let m = angles(Some(Range {
            range_m: 2000.0,
            sigma_m: 50.0,
            scale_sigma: 0.2,
        }));
        let (_, p, bias) = initial_estimate(&m, &TrackerConfig::default()).unwrap();
        let bias = bias.unwrap();
        // σ along the line of sight (east): √(50² + (0.2 × 2000)²).
        assert_relative_eq!(p[(1, 1)].sqrt(), 50.0f64.hypot(400.0), epsilon = 1e-6);
        assert_eq!((bias.sensor, bias.variance), (0, 0.2f64.powi(2)));
        // c = −σ_b² r u, u = east.
        let c = bias.cross_covariance;
        assert_relative_eq!(c[1], -0.04 * 2000.0, epsilon = 1e-9);
        assert!(c[0].abs() < 1e-9 && c[2].abs() < 1e-9);
        assert_eq!(c.fixed_rows::<3>(3).into_owned(), Vector3::zeros());
    }

    #[test]
    fn bearing_alone_uses_the_range_prior() {
        let config = TrackerConfig::default();
        let (x, p, _) = initial_estimate(&angles(None), &config).unwrap();
        assert_relative_eq!(x[1], config.bearing_range_prior_m, epsilon = 1e-9);
        assert_relative_eq!(
            p[(1, 1)].sqrt(),
            config.bearing_range_prior_sigma_m,
            epsilon = 1e-6
        );
        assert_relative_eq!(p[(0, 0)].sqrt(), 3.0, epsilon = 1e-6);
    }

    #[test]
    fn zero_sigmas_still_give_a_positive_definite_covariance() {
        let m = Measurement {
            time_s: 0.0,
            sensor: 0,
            value: MeasurementValue::PositionVelocity {
                position_ned_m: Point3::origin(),
                position_sigma_m: Vector3::zeros(),
                velocity_ned_mps: Vector3::new(1.0, 2.0, 3.0),
                velocity_sigma_mps: Vector3::zeros(),
                icao: Some(7),
            },
            truth_index: None,
        };
        let (x, p, _) = initial_estimate(&m, &TrackerConfig::default()).unwrap();
        assert_eq!(x[4], 2.0);
        assert!(is_positive_definite(&p));
        // A σ whose square overflows is refused rather than stored.
        let huge = Measurement {
            value: MeasurementValue::Position {
                position_ned_m: Point3::origin(),
                sigma_m: Vector3::repeat(1e200),
            },
            ..m
        };
        assert!(initial_estimate(&huge, &TrackerConfig::default()).is_none());
    }
}
