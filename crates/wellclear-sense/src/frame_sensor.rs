//! Sensors that observe the whole scene at once.

use wellclear_core::OwnshipState;

use crate::measurement::{Measurement, TargetTruth};

/// A sensor that observes every target at once, one frame at a time: an
/// image-in-the-loop camera renders the scene, detects what it can (false
/// alarms included) and reports bearings. The probabilistic models of
/// [`crate::sensors`] decide target by target instead.
///
/// The simulator calls [`FrameSensor::observe`] when the sensor's frame is
/// due; implementations own their random streams (seeded by their maker).
pub trait FrameSensor: std::fmt::Debug + Send {
    /// Observes `targets` (their truth at `time_s`; index `i` is the
    /// scenario's obstacle `i`) from `ownship`, appending the measurements
    /// of sensor `sensor` (its index in the ownship's list) to
    /// `measurements`.
    fn observe(
        &mut self,
        time_s: f64,
        sensor: usize,
        ownship: &OwnshipState,
        targets: &[TargetTruth],
        measurements: &mut Vec<Measurement>,
    );
}
