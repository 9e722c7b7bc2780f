//! Scenario tests of the tracker: filter consistency (NEES, NIS), track
//! identity through a crossing, bearing-only convergence, coasting and
//! deletion, out-of-sequence ADS-B, determinism, and property tests of
//! robustness. The truth is simulated here (not by `sensors`), exactly as
//! the filter models it, so that the statistics have known distributions.

mod consistency;
mod properties;
mod scenarios;

use nalgebra::{Matrix6, Point3, Vector3, Vector6};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

use super::Tracker;
use super::chi2::chi2_quantile;
use crate::measurement::{Angles, Measurement, MeasurementValue, Range};

/// A standard normal draw.
fn normal(rng: &mut ChaCha8Rng) -> f64 {
    StandardNormal.sample(rng)
}

/// Three independent standard normal draws.
fn normal3(rng: &mut ChaCha8Rng) -> Vector3<f64> {
    Vector3::new(normal(rng), normal(rng), normal(rng))
}

/// A Position measurement of `truth` with noise σ per axis.
fn position(
    rng: &mut ChaCha8Rng,
    time_s: f64,
    truth: &Vector6<f64>,
    sigma_m: f64,
    truth_index: usize,
) -> Measurement {
    let p = truth.fixed_rows::<3>(0).into_owned() + normal3(rng) * sigma_m;
    Measurement {
        time_s,
        sensor: 0,
        value: MeasurementValue::Position {
            position_ned_m: Point3::from(p),
            sigma_m: Vector3::repeat(sigma_m),
        },
        truth_index: Some(truth_index),
    }
}

/// An angles measurement (and range if `range_sigma_m` is given) of
/// `truth` from `own_m`.
fn angles(
    rng: &mut ChaCha8Rng,
    time_s: f64,
    own_m: &Vector3<f64>,
    truth: &Vector6<f64>,
    sigma_rad: f64,
    range_sigma_m: Option<f64>,
) -> Measurement {
    let relative = truth.fixed_rows::<3>(0) - own_m;
    let (azimuth, elevation) = crate::measurement::azimuth_elevation(&relative);
    let range = range_sigma_m
        .map(|sigma_m| Range::unbiased(relative.norm() + sigma_m * normal(rng), sigma_m));
    Measurement {
        time_s,
        sensor: 1,
        value: MeasurementValue::Angles(Angles {
            own_position_ned_m: Point3::from(*own_m),
            azimuth_rad: super::filter::wrap_angle_rad(azimuth + sigma_rad * normal(rng)),
            elevation_rad: elevation + sigma_rad * normal(rng),
            sigma_rad,
            range,
        }),
        truth_index: Some(0),
    }
}

/// One step of the exact discrete NCV truth: `x ← F x + w`,
/// `w ~ N(0, Q(dt))` (per axis, by the Cholesky factor of the 2×2 `Q`).
fn propagate_truth(rng: &mut ChaCha8Rng, truth: &mut Vector6<f64>, dt_s: f64, psd_m2ps3: f64) {
    let l11 = (psd_m2ps3 * dt_s.powi(3) / 3.0).sqrt();
    let l21 = if l11 > 0.0 {
        psd_m2ps3 * dt_s * dt_s / 2.0 / l11
    } else {
        0.0
    };
    let l22 = (psd_m2ps3 * dt_s - l21 * l21).max(0.0).sqrt();
    for axis in 0..3 {
        let (z1, z2) = (normal(rng), normal(rng));
        truth[axis] += dt_s * truth[axis + 3] + l11 * z1;
        truth[axis + 3] += l21 * z1 + l22 * z2;
    }
}

/// Normalised estimation error squared `eᵀ P⁻¹ e`.
fn nees(state: &Vector6<f64>, covariance: &Matrix6<f64>, truth: &Vector6<f64>) -> f64 {
    let error = state - truth;
    let cholesky = covariance.cholesky().unwrap();
    error.dot(&cholesky.solve(&error))
}

/// Two-sided 95 % band of the average of `runs` χ²(dof) draws
/// (Bar-Shalom et al. §5.4.2: `runs × average ~ χ²(runs × dof)`).
fn average_band(dof: u32, runs: u32) -> (f64, f64) {
    let n = f64::from(runs);
    (
        chi2_quantile(0.025, dof * runs) / n,
        chi2_quantile(0.975, dof * runs) / n,
    )
}

/// Every track finite, its covariance exactly symmetric and positive
/// definite, identifiers strictly increasing.
fn assert_healthy(tracker: &Tracker) {
    let mut previous = 0;
    for track in tracker.tracks() {
        assert!(track.id.0 > previous, "ids not increasing");
        previous = track.id.0;
        assert!(track.state.iter().all(|v| v.is_finite()), "{track:?}");
        assert!(track.time_s.is_finite() && track.last_update_s.is_finite());
        assert_eq!(
            track.covariance,
            track.covariance.transpose(),
            "asymmetric {track:?}"
        );
        assert!(
            track.covariance.cholesky().is_some(),
            "not positive definite {track:?}"
        );
    }
}
