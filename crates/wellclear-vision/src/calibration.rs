//! Calibrating the probabilistic camera model against the image pipeline.
//!
//! For each (wingspan, range) cell, `frames_per_range` frames are rendered
//! and detected with random geometry: the ownship at the origin, level at
//! 30 m/s on a random heading; the target at the cell's range in a random
//! direction within the central 80 % of the field of view (so its whole
//! silhouette stays in the frame), flying at 60 m/s on a random heading
//! with a flight-path angle within ±10° (all aspects: head-on, side,
//! quartering). Each cell has its own sky (clouds) and noise stream, all
//! from `seed`.
//!
//! Per cell: the detection rate (frames with a detection associated with
//! the target by [`ImageCameraSensor::observe`]'s rule), the RMS angular
//! error per axis of the associated detection nearest the truth
//! (azimuth error × cos elevation, and elevation error), the mean ratio of
//! size-based to true range, and the false alarms (unassociated
//! detections).
//!
//! Then the model `p(r, b) = p_max / (1 + (r / (r₅₀ · b / 10 m))⁴)` of
//! [`CameraSensor`] is fitted to the detection rates of all cells by least
//! squares: `p_max` in closed form for each `r₅₀`, `r₅₀` by a log-spaced
//! search refined by golden section. The angular σ is the pooled per-axis
//! RMS of the associated detections of the cells whose target spans at
//! most [`SMALL_TARGET_MAX_PX`].

use nalgebra::{Point3, Vector3};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use wellclear_core::OwnshipState;
use wellclear_sense::config::{CameraSensor, REFERENCE_WINGSPAN_M};
use wellclear_sense::measurement::{azimuth_elevation, line_of_sight};
use wellclear_sense::sensors::camera_detection_probability;
use wellclear_sense::{Measurement, MeasurementValue};

use crate::camera::ImageCamera;
use crate::detect::DetectorOptions;
use crate::error::{VisionError, invalid};
use crate::pipeline::ImageCameraSensor;
use crate::render::{SceneOptions, Sky, target_at};

/// The ownship's speed in the calibration geometry, m/s.
const OWN_SPEED_MPS: f64 = 30.0;
/// The target's speed in the calibration geometry, m/s.
const TARGET_SPEED_MPS: f64 = 60.0;
/// Largest flight-path angle of a calibration target, rad (10°).
const MAX_FLIGHT_PATH_RAD: f64 = 0.174_532_925_199_432_95;
/// Largest angular size (wingspan over range) of a cell whose angular
/// errors enter the pooled σ, px. Larger targets exceed the 7 px
/// structuring element: the top-hat passes only their thin parts (wings,
/// tail), whose centroid wanders by pixels (a 20 m aircraft at 250 m:
/// 15 mrad RMS), and a tracker would not use a camera bearing there anyway;
/// the probabilistic model's σ describes the small targets of the
/// detection range.
pub const SMALL_TARGET_MAX_PX: f64 = 16.0;
/// Fraction of the half field of view the target direction is drawn from.
const FOV_FRACTION: f64 = 0.8;

/// The results of one (wingspan, range) cell.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CalibrationCell {
    /// Target wingspan, m.
    pub wingspan_m: f64,
    /// Range, m.
    pub range_m: f64,
    /// Frames rendered.
    pub frames: usize,
    /// Frames in which the target was detected.
    pub detected_frames: usize,
    /// `detected_frames / frames`.
    pub detection_rate: f64,
    /// RMS per axis of the angular error of the detections, rad (`None`
    /// without detections).
    pub rms_angular_error_rad: Option<f64>,
    /// Mean of (size-based range / true range) over the detections (`None`
    /// without detections).
    pub mean_range_ratio: Option<f64>,
    /// Detections not associated with the target.
    pub false_alarms: usize,
}

/// The calibration table and the fitted probabilistic model.
#[derive(Clone, Debug, PartialEq)]
pub struct Calibration {
    /// One cell per (wingspan, range), wingspans outer.
    pub cells: Vec<CalibrationCell>,
    /// Unassociated detections per frame, over all cells.
    pub false_alarms_per_frame: f64,
    /// Fitted `r₅₀` of the reference 10 m wingspan, m.
    pub half_detection_range_m: f64,
    /// Fitted `p_max`.
    pub max_detection_probability: f64,
    /// RMS of (measured − fitted) detection rate over the cells.
    pub fit_rms_residual: f64,
    /// `r₅₀` fitted to each wingspan alone, rescaled to the reference 10 m
    /// (equal across wingspans if the detection range scales with size),
    /// (wingspan m, r₅₀ m).
    pub half_detection_range_by_wingspan_m: Vec<(f64, f64)>,
    /// Pooled per-axis RMS angular error of the detections of small targets
    /// (at most [`SMALL_TARGET_MAX_PX`] across), rad (`None` without any).
    pub sigma_rad: Option<f64>,
}

impl std::fmt::Display for Calibration {
    /// The calibration table, one line per cell, then the fit: what the
    /// `print_default_calibration` test and the `calibration_plot` example
    /// print.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        writeln!(
            f,
            "wingspan_m range_m rate rms_mrad range_ratio false_alarms"
        )?;
        for c in &self.cells {
            writeln!(
                f,
                "{:5.1} {:6.0} {:5.3} {:6.3} {:6.3} {}",
                c.wingspan_m,
                c.range_m,
                c.detection_rate,
                c.rms_angular_error_rad.map_or(f64::NAN, |e| e * 1e3),
                c.mean_range_ratio.unwrap_or(f64::NAN),
                c.false_alarms
            )?;
        }
        write!(
            f,
            "r50 {:.0} m, p_max {:.3}, residual {:.3}, sigma {:.3} mrad, false alarms/frame {:.4}, r50 by wingspan {:?}",
            self.half_detection_range_m,
            self.max_detection_probability,
            self.fit_rms_residual,
            self.sigma_rad.unwrap_or(f64::NAN) * 1e3,
            self.false_alarms_per_frame,
            self.half_detection_range_by_wingspan_m
        )
    }
}

impl Calibration {
    /// `base` with the fitted `half_detection_range_m`,
    /// `max_detection_probability` and (if measured) `sigma_rad`.
    pub fn apply(&self, base: &CameraSensor) -> CameraSensor {
        CameraSensor {
            half_detection_range_m: self.half_detection_range_m,
            max_detection_probability: self.max_detection_probability,
            sigma_rad: self.sigma_rad.unwrap_or(base.sigma_rad),
            ..*base
        }
    }
}

/// The probabilistic model's per-frame detection probability,
/// `p_max / (1 + (r / (r₅₀ b / 10 m))⁴)`, for a given `r₅₀` (of the
/// reference 10 m wingspan) and `p_max`: the camera model's own
/// [`camera_detection_probability`] with those two settings.
///
/// ```
/// use wellclear_vision::calibration::detection_probability;
/// assert!((detection_probability(2000.0, 10.0, 2000.0, 0.98) - 0.49).abs() < 1e-12);
/// assert!((detection_probability(4000.0, 20.0, 2000.0, 1.0) - 0.5).abs() < 1e-12);
/// ```
pub fn detection_probability(
    range_m: f64,
    wingspan_m: f64,
    half_range_m: f64,
    max_probability: f64,
) -> f64 {
    let model = CameraSensor {
        half_detection_range_m: half_range_m,
        max_detection_probability: max_probability,
        ..CameraSensor::default()
    };
    camera_detection_probability(&model, range_m, wingspan_m)
}

/// [`calibrate_with`] with the default scene and detector.
pub fn calibrate(
    camera_settings: &CameraSensor,
    image_camera: &ImageCamera,
    ranges_m: &[f64],
    wingspans_m: &[f64],
    frames_per_range: usize,
    seed: u64,
) -> Result<Calibration, VisionError> {
    calibrate_with(
        camera_settings,
        image_camera,
        &SceneOptions::default(),
        &DetectorOptions::default(),
        ranges_m,
        wingspans_m,
        frames_per_range,
        seed,
    )
}

/// The angular errors of the associated detection nearest the truth:
/// (azimuth error × cos elevation, elevation error), rad, and its range
/// ratio.
fn nearest_hit(
    measurements: &[Measurement],
    truth_az_rad: f64,
    truth_el_rad: f64,
    true_range_m: f64,
) -> Option<((f64, f64), Option<f64>)> {
    measurements
        .iter()
        .filter(|m| m.truth_index == Some(0))
        .filter_map(|m| match m.value {
            MeasurementValue::Angles(a) => {
                let d_az = (a.azimuth_rad - truth_az_rad + std::f64::consts::PI)
                    .rem_euclid(std::f64::consts::TAU)
                    - std::f64::consts::PI;
                let errors = (d_az * truth_el_rad.cos(), a.elevation_rad - truth_el_rad);
                Some((errors, a.range.map(|r| r.range_m / true_range_m)))
            }
            _ => None,
        })
        .min_by(|a, b| a.0.0.hypot(a.0.1).total_cmp(&b.0.0.hypot(b.0.1)))
}

/// Calibrates (see the module documentation) over every (wingspan, range)
/// pair with `frames_per_range` frames each.
#[allow(clippy::too_many_arguments)]
pub fn calibrate_with(
    camera_settings: &CameraSensor,
    image_camera: &ImageCamera,
    scene: &SceneOptions,
    detector: &DetectorOptions,
    ranges_m: &[f64],
    wingspans_m: &[f64],
    frames_per_range: usize,
    seed: u64,
) -> Result<Calibration, VisionError> {
    check_sweep(ranges_m, wingspans_m, frames_per_range)?;
    let mut settings = *camera_settings;
    settings.range_from_size = true;
    let setup = CellSetup {
        settings,
        image_camera,
        scene,
        detector,
        frames_per_range,
        seed,
        half_h: FOV_FRACTION * 0.5 * image_camera.horizontal_fov_deg.to_radians(),
        half_v: FOV_FRACTION * 0.5 * image_camera.vertical_fov_rad(),
    };
    let mut cells = Vec::with_capacity(ranges_m.len() * wingspans_m.len());
    let (mut pooled_sq, mut pooled_n) = (0.0, 0usize);
    let mut cell_index = 0u64;
    for &wingspan_m in wingspans_m {
        for &range_m in ranges_m {
            let (cell, sq, n_err) = setup.calibrate_cell(wingspan_m, range_m, cell_index)?;
            // Only small targets enter the pooled σ (see
            // `SMALL_TARGET_MAX_PX`).
            if wingspan_m / range_m * image_camera.focal_length_px() <= SMALL_TARGET_MAX_PX {
                pooled_sq += sq;
                pooled_n += n_err;
            }
            cells.push(cell);
            cell_index += 1;
        }
    }
    let sigma_rad = (pooled_n > 0).then(|| (pooled_sq / pooled_n as f64).sqrt());
    Ok(fit_calibration(
        cells,
        ranges_m,
        wingspans_m,
        frames_per_range,
        sigma_rad,
    ))
}

/// Refuses a sweep without ranges, wingspans or frames, or with a range
/// or wingspan no frame could be rendered at.
fn check_sweep(
    ranges_m: &[f64],
    wingspans_m: &[f64],
    frames_per_range: usize,
) -> Result<(), VisionError> {
    if ranges_m.is_empty() || ranges_m.iter().any(|r| !(r.is_finite() && *r > 1.0)) {
        return Err(invalid(
            "ranges_m",
            "need at least one range, each finite and > 1 m",
        ));
    }
    if wingspans_m.is_empty() || wingspans_m.iter().any(|b| !(b.is_finite() && *b > 0.0)) {
        return Err(invalid(
            "wingspans_m",
            "need at least one wingspan, each finite and > 0",
        ));
    }
    if frames_per_range == 0 {
        return Err(invalid("frames_per_range", "0: must be at least 1"));
    }
    Ok(())
}

/// What every cell of one calibration shares.
struct CellSetup<'a> {
    /// The camera model's settings, reading the range from size.
    settings: CameraSensor,
    image_camera: &'a ImageCamera,
    scene: &'a SceneOptions,
    detector: &'a DetectorOptions,
    frames_per_range: usize,
    seed: u64,
    /// Half the horizontal and vertical angles the target's direction is
    /// drawn within, rad.
    half_h: f64,
    half_v: f64,
}

impl CellSetup<'_> {
    /// The results of the cell `cell_index` (its own sky and stream), and
    /// its sum of squared angular errors and their number, which the
    /// pooled σ adds up.
    fn calibrate_cell(
        &self,
        wingspan_m: f64,
        range_m: f64,
        cell_index: u64,
    ) -> Result<(CalibrationCell, f64, usize), VisionError> {
        // Independent, reproducible streams per cell: ChaCha's 64-bit
        // stream selector instead of neighbouring seeds.
        let mut rng = ChaCha8Rng::seed_from_u64(self.seed);
        rng.set_stream(cell_index);
        let sky = Sky::new(self.image_camera, self.scene, rng.random())?;
        let mut sensor = ImageCameraSensor::new(self.settings, *self.image_camera, sky, 0)?;
        sensor.detector = *self.detector;
        sensor.validate()?;
        let (mut detected, mut false_alarms) = (0usize, 0usize);
        let (mut sq, mut n_err) = (0.0, 0usize);
        let (mut ratio_sum, mut n_ratio) = (0.0, 0usize);
        for frame in 0..self.frames_per_range {
            let (own, position, velocity) = self.draw_frame(&mut rng, range_m);
            let target = target_at(position, velocity, wingspan_m);
            let obs = sensor.observe(frame as f64, &own, &[target], &mut rng)?;
            false_alarms += obs
                .measurements
                .iter()
                .filter(|m| m.truth_index.is_none())
                .count();
            let (truth_az, truth_el) = azimuth_elevation(&position.coords);
            if let Some(((e_h, e_v), ratio)) =
                nearest_hit(&obs.measurements, truth_az, truth_el, range_m)
            {
                detected += 1;
                sq += e_h * e_h + e_v * e_v;
                n_err += 2;
                if let Some(ratio) = ratio {
                    ratio_sum += ratio;
                    n_ratio += 1;
                }
            }
        }
        let cell = CalibrationCell {
            wingspan_m,
            range_m,
            frames: self.frames_per_range,
            detected_frames: detected,
            detection_rate: detected as f64 / self.frames_per_range as f64,
            rms_angular_error_rad: (n_err > 0).then(|| (sq / n_err as f64).sqrt()),
            mean_range_ratio: (n_ratio > 0).then(|| ratio_sum / n_ratio as f64),
            false_alarms,
        };
        Ok((cell, sq, n_err))
    }

    /// The random geometry of one frame at `range_m`: the ownship, and the
    /// target's position and velocity (drawn in this order: the ownship's
    /// heading, the target's direction, its track and flight-path angle).
    fn draw_frame(
        &self,
        rng: &mut ChaCha8Rng,
        range_m: f64,
    ) -> (OwnshipState, Point3<f64>, Vector3<f64>) {
        let (half_h, half_v) = (self.half_h, self.half_v);
        let heading: f64 = rng.random_range(-std::f64::consts::PI..std::f64::consts::PI);
        let own = OwnshipState::new(
            Point3::origin(),
            Vector3::new(
                OWN_SPEED_MPS * heading.cos(),
                OWN_SPEED_MPS * heading.sin(),
                0.0,
            ),
        );
        // Uniform over the image area, approximately: the pinhole's
        // angles are close to linear in pixels within ±24°.
        let az_off = rng.random_range(-half_h..=half_h);
        let el = rng.random_range(-half_v..=half_v);
        let position = Point3::from(line_of_sight(heading + az_off, el) * range_m);
        let track: f64 = rng.random_range(-std::f64::consts::PI..std::f64::consts::PI);
        let gamma = rng.random_range(-MAX_FLIGHT_PATH_RAD..=MAX_FLIGHT_PATH_RAD);
        let velocity = Vector3::new(
            TARGET_SPEED_MPS * gamma.cos() * track.cos(),
            TARGET_SPEED_MPS * gamma.cos() * track.sin(),
            -TARGET_SPEED_MPS * gamma.sin(),
        );
        (own, position, velocity)
    }
}

/// The calibration of `cells`: the model fitted to all of them and to each
/// wingspan's, and the false-alarm rate.
fn fit_calibration(
    cells: Vec<CalibrationCell>,
    ranges_m: &[f64],
    wingspans_m: &[f64],
    frames_per_range: usize,
    sigma_rad: Option<f64>,
) -> Calibration {
    let total_frames = (cells.len() * frames_per_range) as f64;
    let false_alarms_per_frame =
        cells.iter().map(|c| c.false_alarms as f64).sum::<f64>() / total_frames;
    let r_lo = ranges_m.iter().copied().fold(f64::INFINITY, f64::min);
    let r_hi = ranges_m.iter().copied().fold(0.0, f64::max);
    let (b_lo, b_hi) = (
        wingspans_m.iter().copied().fold(f64::INFINITY, f64::min),
        wingspans_m.iter().copied().fold(0.0, f64::max),
    );
    // Search r₅₀ (of 10 m) where some cell's scaled r₅₀ falls within a
    // decade of the swept ranges.
    let search = (
        0.1 * r_lo * REFERENCE_WINGSPAN_M / b_hi,
        10.0 * r_hi * REFERENCE_WINGSPAN_M / b_lo,
    );
    let all: Vec<&CalibrationCell> = cells.iter().collect();
    let (half_detection_range_m, max_detection_probability, sse) = fit(&all, search);
    let half_detection_range_by_wingspan_m = wingspans_m
        .iter()
        .map(|&b| {
            let own: Vec<&CalibrationCell> = cells.iter().filter(|c| c.wingspan_m == b).collect();
            (b, fit(&own, search).0)
        })
        .collect();
    Calibration {
        false_alarms_per_frame,
        half_detection_range_m,
        max_detection_probability,
        fit_rms_residual: (sse / cells.len() as f64).sqrt(),
        half_detection_range_by_wingspan_m,
        sigma_rad,
        cells,
    }
}

/// For a given r₅₀: the least-squares `p_max` (clamped to [0, 1]) and the
/// sum of squared residuals.
fn fit_p_max(cells: &[&CalibrationCell], half_range_m: f64) -> (f64, f64) {
    let shape =
        |c: &CalibrationCell| detection_probability(c.range_m, c.wingspan_m, half_range_m, 1.0);
    let (num, den) = cells.iter().fold((0.0, 0.0), |(n, d), c| {
        let g = shape(c);
        (n + c.detection_rate * g, d + g * g)
    });
    let p_max = if den > 0.0 {
        (num / den).clamp(0.0, 1.0)
    } else {
        0.0
    };
    let sse = cells
        .iter()
        .map(|c| (c.detection_rate - p_max * shape(c)).powi(2))
        .sum();
    (p_max, sse)
}

/// Least-squares (r₅₀, p_max, SSE) over `cells`, r₅₀ within `search`.
fn fit(cells: &[&CalibrationCell], (lo, hi): (f64, f64)) -> (f64, f64, f64) {
    let cost = |log_r: f64| fit_p_max(cells, log_r.exp()).1;
    let (log_lo, log_hi) = (lo.ln(), hi.ln());
    const GRID: usize = 400;
    let step = (log_hi - log_lo) / GRID as f64;
    // The SSE is flat where every cell is saturated (all 0 or all p_max);
    // the grid's first minimum keeps the estimate at the edge of the data.
    let mut best = (log_lo, f64::INFINITY);
    for k in 0..=GRID {
        let x = log_lo + step * k as f64;
        let c = cost(x);
        if c < best.1 - 1e-12 {
            best = (x, c);
        }
    }
    // Golden-section refinement within one grid step either side.
    let (mut a, mut b) = (best.0 - step, best.0 + step);
    let g = 0.5 * (5f64.sqrt() - 1.0);
    for _ in 0..60 {
        let (x1, x2) = (b - g * (b - a), a + g * (b - a));
        if cost(x1) < cost(x2) {
            b = x2;
        } else {
            a = x1;
        }
    }
    let log_r = 0.5 * (a + b);
    let (log_r, sse) = if cost(log_r) <= best.1 {
        (log_r, cost(log_r))
    } else {
        (best.0, best.1)
    };
    let r50 = log_r.exp();
    (r50, fit_p_max(cells, r50).0, sse)
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    fn cell(range_m: f64, wingspan_m: f64, detection_rate: f64) -> CalibrationCell {
        CalibrationCell {
            wingspan_m,
            range_m,
            frames: 100,
            detected_frames: (detection_rate * 100.0).round() as usize,
            detection_rate,
            rms_angular_error_rad: None,
            mean_range_ratio: None,
            false_alarms: 0,
        }
    }

    #[test]
    fn the_fit_recovers_a_model_curve() {
        let cells: Vec<CalibrationCell> = [5.0, 10.0, 20.0]
            .iter()
            .flat_map(|&b| {
                [500.0, 1000.0, 1500.0, 2000.0, 3000.0, 4000.0, 6000.0]
                    .map(|r| cell(r, b, detection_probability(r, b, 1700.0, 0.93)))
            })
            .collect();
        let refs: Vec<&CalibrationCell> = cells.iter().collect();
        let (r50, p_max, sse) = fit(&refs, (50.0, 1e5));
        assert_relative_eq!(r50, 1700.0, max_relative = 1e-4);
        assert_relative_eq!(p_max, 0.93, max_relative = 1e-4);
        assert!(sse < 1e-10);
    }

    #[test]
    fn calibration_of_the_pipeline() {
        let camera = ImageCamera::default();
        let ranges = [500.0, 1000.0, 2000.0, 3000.0, 4500.0, 7000.0];
        let cal = calibrate(
            &CameraSensor::default(),
            &camera,
            &ranges,
            &[5.0, 20.0],
            24,
            42,
        )
        .unwrap();
        assert_eq!(cal.cells.len(), 12);
        let rate = |b: f64, r: f64| {
            cal.cells
                .iter()
                .find(|c| c.wingspan_m == b && c.range_m == r)
                .map(|c| c.detection_rate)
                .unwrap()
        };
        for b in [5.0, 20.0] {
            // Detection rate falls with range: near certain close in,
            // (nearly) nothing at the far end, and no upward steps beyond
            // sampling noise (24 frames: one σ ≈ 0.1).
            assert!(rate(b, 500.0) >= 0.9, "{b} m at 500 m: {}", rate(b, 500.0));
            for pair in ranges.windows(2) {
                assert!(
                    rate(b, pair[1]) <= rate(b, pair[0]) + 0.2,
                    "{b} m: {:?}",
                    cal.cells
                );
            }
        }
        assert!(rate(5.0, 7000.0) <= 0.1);
        // The bigger aircraft is seen farther.
        let sum = |b: f64| ranges.iter().map(|&r| rate(b, r)).sum::<f64>();
        assert!(sum(20.0) > sum(5.0) + 1.0, "{:?}", cal.cells);
        assert!(rate(20.0, 3000.0) > rate(5.0, 3000.0));
        // The fitted r₅₀ of a 10 m aircraft is within the swept ranges, and
        // p_max near one.
        assert!(
            (500.0..=7000.0).contains(&cal.half_detection_range_m),
            "{}",
            cal.half_detection_range_m
        );
        assert!(
            cal.max_detection_probability > 0.85,
            "{}",
            cal.max_detection_probability
        );
        // Angular error at short range (a target about 11 px across):
        // sub-pixel to about a pixel. (Much larger targets show only their
        // parts thinner than the 7 px element, and the centroid of those
        // wanders by a few pixels.)
        let ifov = camera.boresight_ifov_rad();
        for (b, r) in [(5.0, 500.0), (20.0, 2000.0)] {
            let near = cal
                .cells
                .iter()
                .find(|c| c.wingspan_m == b && c.range_m == r)
                .unwrap();
            let rms = near.rms_angular_error_rad.unwrap();
            assert!(rms < 1.5 * ifov, "{b} m at {r} m: {rms} rad");
        }
        let sigma = cal.sigma_rad.unwrap();
        assert!(sigma > 0.0 && sigma < 2.0 * ifov, "{sigma}");
        // Few false alarms.
        assert!(
            cal.false_alarms_per_frame < 0.5,
            "{}",
            cal.false_alarms_per_frame
        );
        let applied = cal.apply(&CameraSensor::default());
        assert_eq!(applied.half_detection_range_m, cal.half_detection_range_m);
        assert_eq!(applied.rate_hz, 15.0);
    }

    /// The range from size of a 10 m target (assumed 10 m) over the
    /// calibration's random aspects reads true on average within
    /// 0.8–1.25 at 2 km, 1 km and 500 m. Without the extension of the
    /// blob over its faint columns (`extension_k: None`: the thresholded
    /// blob's Feret diameter alone, the extent before the extension
    /// existed) the 2 km cell (the same frames: the first cell's stream)
    /// reads ≥ 1.3× long: the wings of head-on and quartering targets never
    /// join the blob. (Seed 3: 1.13, 1.02 and 1.05, and 1.59 without; seeds
    /// 0–7: 0.98–1.16, and 1.34–1.66 without.)
    #[test]
    fn range_from_size_reads_true_on_average() {
        let camera = ImageCamera::default();
        let ranges = [2000.0, 1000.0, 500.0];
        let ratios = |extension_k: Option<f64>, ranges: &[f64]| -> Vec<f64> {
            let detector = DetectorOptions {
                extension_k,
                ..DetectorOptions::default()
            };
            let cal = calibrate_with(
                &CameraSensor::default(),
                &camera,
                &SceneOptions::default(),
                &detector,
                ranges,
                &[REFERENCE_WINGSPAN_M],
                40,
                3,
            )
            .unwrap();
            cal.cells
                .iter()
                .map(|c| {
                    assert!(c.detected_frames >= 30, "{c:?}");
                    c.mean_range_ratio.unwrap()
                })
                .collect()
        };
        let extended = ratios(DetectorOptions::default().extension_k, &ranges);
        let blob_only = ratios(None, &ranges[..1]);
        for (r, ratio) in ranges.iter().zip(&extended) {
            assert!(
                (0.8..=1.25).contains(ratio),
                "{r} m: {ratio} ({extended:?})"
            );
        }
        // The extension only ever lengthens the extent: never longer ranges.
        assert!(
            blob_only[0] > 1.3 && blob_only[0] >= extended[0],
            "{blob_only:?}"
        );
    }

    /// The calibration table of the defaults (run with `--ignored
    /// --nocapture`; slow outside release).
    #[test]
    #[ignore]
    fn print_default_calibration() {
        let camera = ImageCamera::default();
        let ranges = [
            250.0, 500.0, 1000.0, 1500.0, 2000.0, 2500.0, 3000.0, 4000.0, 5000.0, 6500.0, 8000.0,
        ];
        let frames = std::env::var("CAL_FRAMES")
            .ok()
            .and_then(|f| f.parse().ok())
            .unwrap_or(40);
        let cal = calibrate(
            &CameraSensor::default(),
            &camera,
            &ranges,
            &[5.0, 10.0, 20.0],
            frames,
            1,
        )
        .unwrap();
        println!("{cal}");
    }

    #[test]
    fn bad_inputs_are_refused() {
        let camera = ImageCamera::default();
        let s = CameraSensor::default();
        assert!(calibrate(&s, &camera, &[], &[10.0], 1, 0).is_err());
        assert!(calibrate(&s, &camera, &[1000.0], &[-1.0], 1, 0).is_err());
        assert!(calibrate(&s, &camera, &[1000.0], &[10.0], 0, 0).is_err());
    }
}
