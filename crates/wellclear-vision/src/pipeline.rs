//! Render → detect → measurements: the image-in-the-loop camera sensor.

use image::{GrayImage, Rgb, RgbImage};
use imageproc::drawing::{draw_cross_mut, draw_hollow_rect_mut};
use imageproc::rect::Rect;
use rand_chacha::ChaCha8Rng;
use wellclear_core::OwnshipState;
use wellclear_sense::config::{CameraSensor, REFERENCE_WINGSPAN_M};
use wellclear_sense::sensors::camera_range_bias_sigma;
use wellclear_sense::{Angles, Measurement, MeasurementValue, Range, TargetTruth};

use crate::camera::{ImageCamera, heading_rad};
use crate::detect::{Detection, DetectorOptions, detect};
use crate::error::{VisionError, check_range};
use crate::render::{Sky, projected_extent_px, render_frame, truth_pixel};

/// A camera that renders and detects instead of drawing from the
/// probabilistic model.
///
/// From the [`CameraSensor`] settings it uses `sigma_rad` (the angular σ
/// reported with each bearing, floored at the pixel quantisation
/// `1/(F √12)`, 0.26 mrad at the defaults), `range_from_size`,
/// `size_prior_sigma` and `size_sigma_rad` (the range σ). Its field of
/// regard is the image's field of view (60° × 36° at the defaults), not the
/// settings' 220° × 40°: one camera sees what its optics see.
#[derive(Clone, Debug, PartialEq)]
pub struct ImageCameraSensor {
    /// The probabilistic camera's settings (see above for what is used).
    pub settings: CameraSensor,
    /// The optics.
    pub camera: ImageCamera,
    /// The run's background.
    pub sky: Sky,
    /// The detector.
    pub detector: DetectorOptions,
    /// Index of this sensor in the ownship's sensor list, copied into every
    /// measurement.
    pub sensor_index: usize,
    /// Wingspan assumed for the size-based range, m (default the reference
    /// 10 m of the probabilistic model: the camera cannot know the type).
    pub assumed_wingspan_m: f64,
    /// A detection belongs to a target if its centroid is within this many
    /// pixels of the target's projection (or within its projected half
    /// extent, if larger), px.
    pub association_radius_px: f64,
}

/// One frame's worth of output.
#[derive(Clone, Debug, PartialEq)]
pub struct Observation {
    /// The rendered frame.
    pub frame: GrayImage,
    /// Its detections, strongest first.
    pub detections: Vec<Detection>,
    /// One bearing measurement per detection, in the same order.
    pub measurements: Vec<Measurement>,
    /// Each target's projected position, px, if in front of the camera
    /// (possibly outside the image).
    pub truth_px: Vec<Option<(f64, f64)>>,
}

impl ImageCameraSensor {
    /// A sensor with the default detector, the reference wingspan and a
    /// 3 px association radius.
    pub fn new(
        settings: CameraSensor,
        camera: ImageCamera,
        sky: Sky,
        sensor_index: usize,
    ) -> Result<Self, VisionError> {
        let sensor = Self {
            settings,
            camera,
            sky,
            detector: DetectorOptions::default(),
            sensor_index,
            assumed_wingspan_m: REFERENCE_WINGSPAN_M,
            association_radius_px: 3.0,
        };
        sensor.validate()?;
        Ok(sensor)
    }

    /// Checks the parts and that the sky fits the camera.
    pub fn validate(&self) -> Result<(), VisionError> {
        self.camera.validate()?;
        self.detector.validate()?;
        self.sky.scene().validate()?;
        if self.sky.size_px() != (self.camera.width_px, self.camera.height_px) {
            return Err(VisionError::SizeMismatch {
                expected_px: (self.camera.width_px, self.camera.height_px),
                actual_px: self.sky.size_px(),
            });
        }
        check_range("assumed_wingspan_m", self.assumed_wingspan_m, 0.1, 1000.0)?;
        check_range(
            "association_radius_px",
            self.association_radius_px,
            0.0,
            1e4,
        )?;
        check_range("sigma_rad", self.settings.sigma_rad, 0.0, 1.0)?;
        check_range(
            "size_prior_sigma",
            self.settings.size_prior_sigma,
            0.0,
            10.0,
        )?;
        check_range("size_sigma_rad", self.settings.size_sigma_rad, 0.0, 1.0)
    }

    /// The σ reported with each bearing, rad: the settings' σ, at least the
    /// quantisation of a one-pixel centroid (`1/(F √12)`).
    pub fn bearing_sigma_rad(&self) -> f64 {
        self.settings
            .sigma_rad
            .max(self.camera.boresight_ifov_rad() / 12f64.sqrt())
    }

    /// The size-based range of a detection `extent_px` across, with its
    /// errors: `r = b / θ`, `θ = extent / F` for the assumed wingspan `b`,
    /// the per-frame `σ_w = σ_θ r² / b` and the wingspan prior's relative
    /// bias, common to a target's frames (`camera_range_bias_sigma` of
    /// `size_prior_sigma`), as in the probabilistic model.
    ///
    /// The model reads the detection's extent ([`Detection::extent_px`]:
    /// the thresholded blob extended over the faint columns along its axes,
    /// see [`mod@crate::detect`]) as the wingspan. What remains of its error,
    /// as the mean of estimated / true range of a 10 m target assumed 10 m
    /// over the calibration's random aspects ([`crate::calibration`], 20
    /// frames per cell, seed 1, the default scene):
    ///
    /// * aspect: the silhouette's largest extent is the span seen head-on or
    ///   from above, but the 8 m fuselage seen from the side, so even exact
    ///   extents read long on average (1.06 for the bounding box of the
    ///   projected silhouette over these aspects);
    /// * faint parts and whole pixels: 1.06 at 500 m, 1.18 at 1 km, 1.15 at
    ///   1.5 km, 1.07 at 2 km, 1.03 at 2.5 km, 0.95 at 3 km (the
    ///   extension's overrun of a pixel or so takes over from the missed
    ///   faint parts as the target shrinks to a few pixels); with the blob's
    ///   Feret diameter alone (`extension_k: None`) 1.08, 1.38, 1.46, 1.44,
    ///   1.53 and 1.85;
    /// * a target wider than the detector's structuring element in both
    ///   directions (a 10 m one inside ~300 m, a 20 m one inside ~600 m)
    ///   shows only fragments: 1.7 at 250 m (2.6 with the blob alone);
    /// * the wingspan guess scales the range: a 5 m target reads about 2×
    ///   far, a 20 m one 0.5× (what `size_prior_sigma` stands for in σ_r).
    pub fn range_from_extent(&self, extent_px: f64) -> Option<Range> {
        let angle_rad = extent_px / self.camera.focal_length_px();
        if !(angle_rad > 0.0) {
            return None;
        }
        let b = self.assumed_wingspan_m;
        let range_m = b / angle_rad;
        Some(Range {
            range_m,
            sigma_m: self.settings.size_sigma_rad * range_m * range_m / b,
            scale_sigma: camera_range_bias_sigma(self.settings.size_prior_sigma),
        })
    }

    /// Renders, detects and measures one frame at `time_s`.
    ///
    /// A measurement's `truth_index` is the nearest target whose projection
    /// is within the association radius of the detection (or within its
    /// projected half extent); `None` marks a false alarm (noise or clutter).
    pub fn observe(
        &self,
        time_s: f64,
        own: &OwnshipState,
        targets: &[TargetTruth],
        rng: &mut ChaCha8Rng,
    ) -> Result<Observation, VisionError> {
        let frame = render_frame(&self.camera, &self.sky, own, targets, rng)?;
        let detections = detect(&frame, &self.detector)?;
        let truth_px: Vec<Option<(f64, f64)>> = targets
            .iter()
            .map(|t| truth_pixel(&self.camera, own, t).map(|(px, _)| px))
            .collect();
        let radii_px: Vec<f64> = targets
            .iter()
            .map(|t| {
                projected_extent_px(&self.camera, own, t)
                    .map_or(0.0, |e| 0.5 * e)
                    .max(self.association_radius_px)
            })
            .collect();
        let heading = heading_rad(own);
        let sigma_rad = self.bearing_sigma_rad();
        let measurements = detections
            .iter()
            .map(|d| {
                let (azimuth_rad, elevation_rad) =
                    self.camera.pixel_to_bearing(heading, d.centroid_px);
                let truth_index = truth_px
                    .iter()
                    .zip(&radii_px)
                    .enumerate()
                    .filter_map(|(i, (px, &radius))| {
                        let (u, v) = (*px)?;
                        let distance = (u - d.centroid_px.0).hypot(v - d.centroid_px.1);
                        (distance <= radius).then_some((i, distance))
                    })
                    .min_by(|a, b| a.1.total_cmp(&b.1))
                    .map(|(i, _)| i);
                Measurement {
                    time_s,
                    sensor: self.sensor_index,
                    value: MeasurementValue::Angles(Angles {
                        own_position_ned_m: own.position_ned_m,
                        azimuth_rad,
                        elevation_rad,
                        sigma_rad,
                        range: if self.settings.range_from_size {
                            self.range_from_extent(d.extent_px)
                        } else {
                            None
                        },
                    }),
                    truth_index,
                }
            })
            .collect();
        Ok(Observation {
            frame,
            detections,
            measurements,
            truth_px,
        })
    }
}

/// A colour copy of `frame` with each detection boxed in green (its
/// bounding box grown by 3 px so a one-pixel target stays visible) and the
/// truth, if given, marked by a red cross; nothing is written anywhere.
pub fn annotate(
    frame: &GrayImage,
    detections: &[Detection],
    truth_px: Option<(f64, f64)>,
) -> RgbImage {
    let mut out = RgbImage::from_fn(frame.width(), frame.height(), |x, y| {
        let g = frame.get_pixel(x, y)[0];
        Rgb([g, g, g])
    });
    const MARGIN_PX: i32 = 3;
    for d in detections {
        let (x0, y0, x1, y1) = d.bbox_px;
        // Frame coordinates fit in i32 (the camera is at most 16384 px).
        let (x0, y0) = (x0 as i32 - MARGIN_PX, y0 as i32 - MARGIN_PX);
        let (w, h) = (
            x1 - d.bbox_px.0 + 1 + 2 * MARGIN_PX as u32,
            y1 - d.bbox_px.1 + 1 + 2 * MARGIN_PX as u32,
        );
        draw_hollow_rect_mut(&mut out, Rect::at(x0, y0).of_size(w, h), Rgb([0, 255, 0]));
    }
    // Far-off-image truths are skipped: their pixel does not fit an i32.
    if let Some((u, v)) = truth_px
        && u.is_finite()
        && v.is_finite()
        && u.abs() < 1e6
        && v.abs() < 1e6
    {
        draw_cross_mut(
            &mut out,
            Rgb([255, 0, 0]),
            u.floor() as i32,
            v.floor() as i32,
        );
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::render::{SceneOptions, target_at};
    use nalgebra::{Point3, Vector3};
    use rand::SeedableRng;
    use wellclear_sense::measurement::azimuth_elevation;

    fn sensor() -> ImageCameraSensor {
        let camera = ImageCamera::default();
        let sky = Sky::new(&camera, &SceneOptions::default(), 11).unwrap();
        ImageCameraSensor::new(CameraSensor::default(), camera, sky, 2).unwrap()
    }

    #[test]
    fn a_near_target_is_measured_at_its_bearing_and_range() {
        let sensor = sensor();
        let own = OwnshipState::new(
            Point3::new(100.0, -50.0, -300.0),
            Vector3::new(0.0, 20.0, 0.0),
        );
        // Heading east; the target 800 m ahead, a little right and up,
        // crossing (seen from the side, 8 m fuselage).
        let position = Point3::new(100.0 + 40.0, -50.0 + 800.0, -300.0 - 30.0);
        let target = target_at(position, Vector3::new(50.0, 0.0, 0.0), 10.0);
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let obs = sensor.observe(12.5, &own, &[target], &mut rng).unwrap();
        let hits: Vec<&Measurement> = obs
            .measurements
            .iter()
            .filter(|m| m.truth_index == Some(0))
            .collect();
        assert_eq!(hits.len(), 1, "{:?}", obs.detections);
        let m = hits[0];
        assert!(m.is_valid());
        assert_eq!((m.time_s, m.sensor), (12.5, 2));
        let MeasurementValue::Angles(a) = m.value else {
            panic!("not angles: {m:?}")
        };
        let (az, el) = azimuth_elevation(&(position - own.position_ned_m));
        // Within a pixel and a half (the box model's centroid is not the
        // reference point: the fin pulls it up).
        let ifov = sensor.camera.boresight_ifov_rad();
        assert!(
            (a.azimuth_rad - az).abs() < 1.5 * ifov,
            "{} vs {az}",
            a.azimuth_rad
        );
        assert!(
            (a.elevation_rad - el).abs() < 1.5 * ifov,
            "{} vs {el}",
            a.elevation_rad
        );
        assert_eq!(a.sigma_rad, 0.5e-3);
        assert_eq!(a.own_position_ned_m, own.position_ned_m);
        // Seen from the side the blob is the 8 m fuselage: the 10 m
        // assumption reads it 25 % far; within the reported σ (the whole:
        // the wingspan prior's bias dominates).
        let range = a.range.unwrap();
        let true_range = (position - own.position_ned_m).norm();
        assert!(
            (range.range_m - true_range).abs() < 2.0 * range.total_sigma_m(),
            "{range:?} vs {true_range}"
        );
        assert!(
            range.range_m > 0.8 * true_range && range.range_m < 1.6 * true_range,
            "{range:?}"
        );
    }

    #[test]
    fn a_far_target_is_not_seen_and_range_can_be_off() {
        let mut sensor = sensor();
        sensor.settings.range_from_size = false;
        let own = OwnshipState::new(Point3::origin(), Vector3::new(10.0, 0.0, 0.0));
        let target = target_at(
            Point3::new(15_000.0, 0.0, 0.0),
            Vector3::new(-80.0, 0.0, 0.0),
            10.0,
        );
        let mut rng = ChaCha8Rng::seed_from_u64(2);
        let obs = sensor.observe(0.0, &own, &[target], &mut rng).unwrap();
        assert!(obs.measurements.iter().all(|m| m.truth_index.is_none()));
        assert!(obs.measurements.iter().all(|m| match m.value {
            MeasurementValue::Angles(a) => a.range.is_none(),
            _ => false,
        }));
        assert_eq!(obs.measurements.len(), obs.detections.len());
        assert!(obs.truth_px[0].is_some());
    }

    #[test]
    fn range_from_extent_follows_the_formula() {
        let sensor = sensor();
        let f = sensor.camera.focal_length_px();
        let r = sensor.range_from_extent(11.085_127).unwrap();
        assert!((r.range_m - 10.0 * f / 11.085_127).abs() < 1e-9);
        // Per frame σ_θ r² / b; the 20 % prior as the bias of r̂.
        assert!((r.sigma_m - 0.5e-3 * r.range_m * r.range_m / 10.0).abs() < 1e-9);
        assert_eq!(r.scale_sigma, camera_range_bias_sigma(0.2));
        assert!(sensor.range_from_extent(0.0).is_none());
        assert!((sensor.bearing_sigma_rad() - 0.5e-3).abs() < 1e-15);
        let mut fine = sensor.clone();
        fine.settings.sigma_rad = 0.0;
        assert!(
            (fine.bearing_sigma_rad() - sensor.camera.boresight_ifov_rad() / 12f64.sqrt()).abs()
                < 1e-15
        );
    }

    #[test]
    fn annotation_draws_boxes_and_the_truth() {
        let frame = GrayImage::from_pixel(64, 48, image::Luma([100]));
        let d = Detection {
            centroid_px: (20.5, 20.5),
            extent_px: 1.41,
            area_px: 1,
            peak_contrast: 30.0,
            bbox_px: (20, 20, 20, 20),
        };
        let out = annotate(&frame, &[d], Some((40.5, 30.5)));
        assert_eq!(out.dimensions(), (64, 48));
        assert_eq!(*out.get_pixel(17, 17), Rgb([0, 255, 0]));
        assert_eq!(*out.get_pixel(20, 20), Rgb([100, 100, 100]));
        assert_eq!(*out.get_pixel(40, 30), Rgb([255, 0, 0]));
        // Boxes at the border are clipped, not refused.
        let edge = Detection {
            bbox_px: (0, 0, 1, 1),
            ..d
        };
        let _ = annotate(&frame, &[edge], Some((-5.0, 1e9)));
    }

    #[test]
    fn a_mismatched_sky_is_refused() {
        let camera = ImageCamera::default();
        let small = ImageCamera {
            width_px: 320,
            height_px: 240,
            ..camera
        };
        let sky = Sky::new(&small, &SceneOptions::default(), 1).unwrap();
        assert!(matches!(
            ImageCameraSensor::new(CameraSensor::default(), camera, sky, 0),
            Err(VisionError::SizeMismatch { .. })
        ));
    }
}

#[cfg(test)]
mod diagnostics {
    use super::*;
    use crate::detect::detect_with_statistics;
    use crate::render::SceneOptions;
    use nalgebra::{Point3, Vector3};
    use rand::SeedableRng;

    /// Detections on empty default frames (run with `--ignored --nocapture`).
    #[test]
    #[ignore]
    fn print_empty_frame_detections() {
        let camera = ImageCamera::default();
        for (name, scene) in [
            ("default", SceneOptions::default()),
            (
                "no clouds",
                SceneOptions {
                    cloud_amplitude_grey: 0.0,
                    ..SceneOptions::default()
                },
            ),
        ] {
            let sky = Sky::new(&camera, &scene, 5).unwrap();
            let own = OwnshipState::new(Point3::origin(), Vector3::new(10.0, 0.0, 0.0));
            let mut rng = ChaCha8Rng::seed_from_u64(1);
            for _ in 0..3 {
                let frame = render_frame(&camera, &sky, &own, &[], &mut rng).unwrap();
                let (d, stats) =
                    detect_with_statistics(&frame, &DetectorOptions::default()).unwrap();
                println!("{name}: {stats:?}");
                for x in d {
                    println!("   {x:?}");
                }
            }
        }
    }
}
