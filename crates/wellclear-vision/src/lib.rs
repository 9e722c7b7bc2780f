//! # wellclear-vision
//!
//! An image-in-the-loop camera, the counterpart of the paper's passive
//! electro-optical tracker (PCAS, §4.2): instead of drawing detections from
//! the probabilistic model of [`wellclear_sense::config::CameraSensor`], it
//!
//! 1. **renders** an 8-bit frame ([`render`]): a sky with a vertical
//!    gradient and smooth clouds (built once per run, [`render::Sky`]),
//!    per-pixel Gaussian sensor noise, and each intruder as the
//!    anti-aliased silhouette of a box-model aircraft projected through a
//!    pinhole camera ([`camera::ImageCamera`]);
//! 2. **detects** small dark targets ([`mod@detect`]): black top-hat
//!    (closing − image) with a square structuring element made of separable
//!    min/max passes, a robust (median/MAD) threshold with hysteresis,
//!    connected components, and per-blob centroid, extent and contrast;
//! 3. **measures** ([`pipeline::ImageCameraSensor`]): each detection becomes a
//!    bearing [`wellclear_sense::Measurement`] with a size-based range;
//! 4. **calibrates** ([`calibration`]) the probabilistic model's half-detection
//!    range, maximum detection probability and angular σ against 1–3.
//!
//! Like the other library crates it does no I/O: frames are returned as
//! [`image::GrayImage`] / [`image::RgbImage`] for a caller to write, and every
//! random draw comes from a seeded stream the caller owns.
//!
//! Frames: world NED (x north, y east, z down), metres, radians; azimuth from
//! north towards east, elevation above the horizontal. Pixels: `u` to the
//! right, `v` down, pixel `(i, j)` covers `[i, i+1) × [j, j+1)`, so its
//! centre is `(i + 0.5, j + 0.5)`.

pub mod calibration;
pub mod camera;
pub mod detect;
pub mod error;
pub mod frame_sensor;
pub mod pipeline;
pub mod render;

pub use calibration::{Calibration, CalibrationCell, calibrate, calibrate_with};
pub use camera::ImageCamera;
pub use detect::{Detection, DetectorOptions, detect};
pub use error::VisionError;
pub use frame_sensor::{ImageFrameSensor, KeptFrame, KeptFrames};
pub use pipeline::{ImageCameraSensor, Observation, annotate};
pub use render::{SceneOptions, Sky, render_frame};
