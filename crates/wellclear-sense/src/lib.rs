//! # wellclear-sense
//!
//! How the ownship perceives other aircraft: **sensors** turn the truth into
//! time-stamped measurements (with misses, limited range and field of
//! regard), and a **tracker** turns measurements into tracks (identifier,
//! state, covariance, status) that the planner of `wellclear-core` consumes.
//!
//! Like the core, this crate does no I/O, reads no clock, spawns no thread
//! and holds no global: time is an argument and every random draw comes from
//! a seeded stream the caller owns, so the same code runs in the simulator,
//! in the Monte Carlo and on a flight computer.
//!
//! Frames: world NED (x north, y east, z down), metres, seconds, radians.
//! Angles are azimuth from north towards east and elevation above the
//! horizontal (so a target above has positive elevation although its `z` is
//! smaller), in the local NED frame with the ownship's attitude removed.

pub mod config;
pub mod frame_sensor;
pub mod kind;
pub mod measurement;
pub mod sensors;
pub mod tracker;

pub use config::{SensorConfig, SensorError, TrackerConfig};
pub use frame_sensor::FrameSensor;
pub use kind::SensorKind;
pub use measurement::{Angles, Measurement, MeasurementValue, Range, TargetTruth};
pub use tracker::{Track, TrackId, TrackStatus, Tracker};
