//! Monte Carlo consistency of the filter: the average NEES and NIS over
//! runs at fixed times against their χ² bands.

use nalgebra::{Vector3, Vector6};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use super::{
    angles, assert_healthy, average_band, nees, normal, normal3, position, propagate_truth,
};
use crate::config::TrackerConfig;
use crate::measurement::{Angles, MeasurementValue, Range};
use crate::sensors::camera_range_bias_sigma;
use crate::tracker::Tracker;

const RUNS: u32 = 100;
const RATE_HZ: f64 = 15.0;
/// The truth's white-acceleration spectral density, m²/s³.
const TRUTH_PSD: f64 = 1.0;
/// Times (in steps) at which the averages are checked: 1 s apart.
const CHECKS: [usize; 10] = [30, 45, 60, 75, 90, 105, 120, 135, 150, 165];

/// A gate so wide that the single target is never lost to it (a 0.999
/// gate would drop ~15 of the 16 500 updates, and start spurious tracks).
fn config(filter_psd: f64) -> TrackerConfig {
    TrackerConfig {
        acceleration_psd_m2ps3: filter_psd,
        gate_probability: 1.0 - 1e-9,
        ..TrackerConfig::default()
    }
}

/// The initial truth: position anywhere, velocity drawn from the
/// tracker's own prior (0 ± 60 m/s), so the filter is Bayes-consistent
/// from its first update.
fn initial_truth(rng: &mut ChaCha8Rng, velocity_sigma_mps: f64) -> Vector6<f64> {
    let p = Vector3::new(2000.0, -500.0, -300.0) + normal3(rng) * 100.0;
    let v = normal3(rng) * velocity_sigma_mps;
    Vector6::new(p.x, p.y, p.z, v.x, v.y, v.z)
}

/// What measures the target.
#[derive(Clone, Copy, PartialEq)]
enum Sensor {
    /// Positions, σ = 5 m.
    Position,
    /// A camera with a range of white error, σ = 30 m.
    Camera,
    /// A camera whose ranges also share a bias `b ~ N(0, 0.2²)` drawn per
    /// run (a wrong wingspan guess), reported as such (`considered`) or
    /// folded into a white σ, as if each range's error were new.
    BiasedCamera { considered: bool },
}

/// The relative σ of [`Sensor::BiasedCamera`]'s bias.
const RANGE_SCALE_SIGMA: f64 = 0.2;

/// Averages over the runs of (NEES, NIS) at each of [`CHECKS`] (15 Hz).
fn averages(filter_psd: f64, sensor: Sensor) -> (Vec<f64>, Vec<f64>) {
    let config = config(filter_psd);
    let (mut nees_sum, mut nis_sum) = (vec![0.0; CHECKS.len()], vec![0.0; CHECKS.len()]);
    let last = CHECKS[CHECKS.len() - 1];
    for run in 0..RUNS {
        let mut rng = ChaCha8Rng::seed_from_u64(u64::from(run));
        let mut tracker = Tracker::try_new(config).unwrap();
        let mut truth = initial_truth(&mut rng, config.initial_velocity_sigma_mps);
        let bias = RANGE_SCALE_SIGMA * normal(&mut rng);
        let dt = 1.0 / RATE_HZ;
        for step in 0..=last {
            let time_s = step as f64 * dt;
            if step > 0 {
                propagate_truth(&mut rng, &mut truth, dt, TRUTH_PSD);
            }
            // The ownship flies north at 30 m/s (only the camera uses it).
            let own = Vector3::new(30.0 * time_s, 0.0, -300.0);
            let m = match sensor {
                Sensor::Position => position(&mut rng, time_s, &truth, 5.0, 0),
                Sensor::Camera => angles(&mut rng, time_s, &own, &truth, 0.5e-3, Some(30.0)),
                Sensor::BiasedCamera { considered } => {
                    let mut m = angles(&mut rng, time_s, &own, &truth, 0.5e-3, Some(30.0));
                    if let MeasurementValue::Angles(Angles {
                        range: Some(range), ..
                    }) = &mut m.value
                    {
                        let true_range_m = (truth.fixed_rows::<3>(0) - own).norm();
                        range.range_m += true_range_m * bias;
                        *range = if considered {
                            Range {
                                scale_sigma: camera_range_bias_sigma(RANGE_SCALE_SIGMA),
                                ..*range
                            }
                        } else {
                            Range::unbiased(
                                range.range_m,
                                range
                                    .total_sigma_m()
                                    .hypot(RANGE_SCALE_SIGMA * range.range_m),
                            )
                        };
                    }
                    m
                }
            };
            let nis = tracker
                .tracks()
                .first()
                .and_then(|t| t.distance_squared(&m, &config));
            tracker.process_scan(&[m]);
            assert_eq!(
                tracker.tracks().len(),
                1,
                "run {run} step {step}: the target was lost"
            );
            if let Some(k) = CHECKS.iter().position(|&c| c == step) {
                let track = &tracker.tracks()[0];
                nees_sum[k] += nees(&track.state, &track.covariance, &truth);
                nis_sum[k] += nis.map(|(d2, _)| d2).unwrap_or(f64::NAN);
            }
        }
        assert_healthy(&tracker);
    }
    let n = f64::from(RUNS);
    (
        nees_sum.iter().map(|s| s / n).collect(),
        nis_sum.iter().map(|s| s / n).collect(),
    )
}

/// How many of `values` are inside `band`, and whether their mean is.
fn inside(values: &[f64], band: (f64, f64)) -> (usize, bool) {
    let count = values
        .iter()
        .filter(|v| (band.0..=band.1).contains(*v))
        .count();
    let mean = values.iter().sum::<f64>() / values.len() as f64;
    (count, (band.0..=band.1).contains(&mean))
}

/// At 95 % each time is outside its band with probability 5 %: of ten
/// times, at most one may be (probability of two or more ≈ 9 %, fixed by
/// the seeds), and the mean over the times must be inside (it is no more
/// variable than one time's average, so the band is conservative).
fn assert_consistent(name: &str, values: &[f64], dof: u32) {
    let band = average_band(dof, RUNS);
    let (count, mean_inside) = inside(values, band);
    assert!(
        count + 1 >= values.len() && mean_inside,
        "{name}: {values:?} against the 95 % band {band:?}"
    );
}

#[test]
fn position_filter_nees_and_nis_are_consistent() {
    let (nees, nis) = averages(TRUTH_PSD, Sensor::Position);
    assert_consistent("NEES", &nees, 6);
    assert_consistent("NIS", &nis, 3);
}

/// The same check refuses a filter whose process noise is 100 times too
/// small: its covariance is too optimistic.
#[test]
fn mistuned_filter_fails_the_nees_check() {
    let (nees, _) = averages(TRUTH_PSD / 100.0, Sensor::Position);
    let (count, mean_inside) = inside(&nees, average_band(6, RUNS));
    assert!(count < nees.len() / 2 && !mean_inside, "{nees:?}");
    assert!(nees.iter().all(|v| *v > 6.0));
}

#[test]
fn camera_ekf_with_range_nis_is_consistent() {
    let (nees, nis) = averages(TRUTH_PSD, Sensor::Camera);
    assert_consistent("camera NIS", &nis, 3);
    // The EKF's linearisation is excellent at 2 km and 0.5 mrad: the NEES
    // is consistent too.
    assert_consistent("camera NEES", &nees, 6);
}

/// A camera whose size-based ranges share a bias: the filter that
/// considers it is consistent (the regression test of the overconfident
/// camera tracks of runs A and H)...
#[test]
fn camera_with_a_range_bias_is_consistent() {
    let (nees, nis) = averages(TRUTH_PSD, Sensor::BiasedCamera { considered: true });
    assert_consistent("biased camera NIS", &nis, 3);
    assert_consistent("biased camera NEES", &nees, 6);
}

/// ... where the same ranges taken as white noise (each with the bias's
/// share in its σ) average the bias away and make the filter
/// overconfident.
#[test]
fn a_range_bias_taken_as_noise_fails_the_nees_check() {
    let (nees, _) = averages(TRUTH_PSD, Sensor::BiasedCamera { considered: false });
    let (count, mean_inside) = inside(&nees, average_band(6, RUNS));
    assert!(count < nees.len() / 2 && !mean_inside, "{nees:?}");
}
