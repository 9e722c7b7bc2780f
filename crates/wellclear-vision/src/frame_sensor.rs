//! The image pipeline as a [`FrameSensor`] of the simulator: each due frame
//! is rendered, detected and reported, and a few annotated frames are kept
//! for the run's outputs.

use std::sync::{Arc, Mutex};

use image::RgbImage;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use wellclear_core::OwnshipState;
use wellclear_sense::{FrameSensor, Measurement, TargetTruth};

use crate::pipeline::{ImageCameraSensor, annotate};

/// An annotated frame kept for the outputs.
#[derive(Clone, Debug)]
pub struct KeptFrame {
    /// Time of the frame, s.
    pub time_s: f64,
    /// The frame with its detections boxed and the truth crossed.
    pub image: RgbImage,
}

/// Frames kept by an [`ImageFrameSensor`], shared with whoever writes them.
pub type KeptFrames = Arc<Mutex<Vec<KeptFrame>>>;

/// The image-in-the-loop camera as a [`FrameSensor`]: renders each frame
/// from its own seeded stream, detects, reports the detections' bearings
/// (and size-based ranges), and keeps the first frame with a detection and
/// then one every `keep_every_s` seconds with one, at most `max_kept`.
#[derive(Debug)]
pub struct ImageFrameSensor {
    sensor: ImageCameraSensor,
    rng: ChaCha8Rng,
    kept: KeptFrames,
    max_kept: usize,
    keep_every_s: f64,
    last_kept_s: Option<f64>,
    /// Frames that failed to render or detect (counted, not fatal).
    pub failed_frames: u64,
}

impl ImageFrameSensor {
    /// The default image camera (1280 × 720 over 60°, the default sky
    /// seeded by `seed`) with the detection settings of `settings`, as
    /// sensor `sensor_index`, keeping at most `max_kept` frames in `kept`.
    pub fn for_camera(
        settings: wellclear_sense::config::CameraSensor,
        sensor_index: usize,
        seed: u64,
        kept: KeptFrames,
        max_kept: usize,
    ) -> Result<Self, crate::VisionError> {
        let camera = crate::ImageCamera::default();
        let sky = crate::Sky::new(&camera, &crate::SceneOptions::default(), seed)?;
        let sensor = ImageCameraSensor::new(settings, camera, sky, sensor_index)?;
        Ok(Self::new(sensor, seed, kept, max_kept))
    }

    /// A frame sensor of `sensor`, its noise seeded by `seed`, keeping at
    /// most `max_kept` annotated frames in `kept`.
    pub fn new(sensor: ImageCameraSensor, seed: u64, kept: KeptFrames, max_kept: usize) -> Self {
        Self {
            sensor,
            rng: ChaCha8Rng::seed_from_u64(seed),
            kept,
            max_kept,
            keep_every_s: 5.0,
            last_kept_s: None,
            failed_frames: 0,
        }
    }
}

impl FrameSensor for ImageFrameSensor {
    fn observe(
        &mut self,
        time_s: f64,
        _sensor: usize,
        ownship: &OwnshipState,
        targets: &[TargetTruth],
        measurements: &mut Vec<Measurement>,
    ) {
        let Ok(observation) = self.sensor.observe(time_s, ownship, targets, &mut self.rng) else {
            self.failed_frames += 1;
            return;
        };
        measurements.extend_from_slice(&observation.measurements);
        let due = self
            .last_kept_s
            .is_none_or(|last| time_s - last >= self.keep_every_s);
        if !observation.detections.is_empty() && due {
            // A poisoned lock only loses the kept frames, never the run.
            if let Ok(mut kept) = self.kept.lock()
                && kept.len() < self.max_kept
            {
                let truth = observation.truth_px.iter().flatten().next().copied();
                kept.push(KeptFrame {
                    time_s,
                    image: annotate(&observation.frame, &observation.detections, truth),
                });
                self.last_kept_s = Some(time_s);
            }
        }
    }
}
