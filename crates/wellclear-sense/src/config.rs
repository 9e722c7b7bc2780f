//! Sensor and tracker settings, their documented defaults and their checks.
//!
//! Every field has a default with its source; [`SensorConfig::validate`] and
//! [`TrackerConfig::validate`] name the field (as a scenario file writes it)
//! and say why a value is refused.

use crate::kind::SensorKind;

/// A setting out of its domain: the field (as files name it, without the
/// table prefix) and why.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("{field}: {reason}")]
pub struct SensorError {
    /// The field, e.g. `rate_hz`.
    pub field: &'static str,
    /// Why.
    pub reason: String,
}

fn error(field: &'static str, reason: impl Into<String>) -> SensorError {
    SensorError {
        field,
        reason: reason.into(),
    }
}

/// Lowest measurement rate, Hz: below it a whole run may see one
/// measurement (issue 7).
pub const MIN_RATE_HZ: f64 = 0.01;

fn check_rate(rate_hz: f64, simulation_rate_hz: f64) -> Result<(), SensorError> {
    if !rate_hz.is_finite() {
        return Err(error("rate_hz", format!("{rate_hz}: must be finite")));
    }
    if !(rate_hz >= MIN_RATE_HZ) {
        return Err(error(
            "rate_hz",
            format!(
                "{} Hz is below the limit of {MIN_RATE_HZ} Hz (a measurement every 100 s)",
                number_text(rate_hz)
            ),
        ));
    }
    if rate_hz > simulation_rate_hz {
        return Err(error(
            "rate_hz",
            format!("{rate_hz} Hz: must be at most the simulation rate ({simulation_rate_hz} Hz)"),
        ));
    }
    Ok(())
}

/// A number as people write it: `0.5`, `10000`; `1e300`, `1e-9` beyond.
fn number_text(value: f64) -> String {
    if value == 0.0 || !value.is_finite() || (1e-3..1e5).contains(&value.abs()) {
        format!("{value}")
    } else {
        format!("{value:e}")
    }
}

fn check_non_negative(field: &'static str, value: f64, max: f64) -> Result<(), SensorError> {
    if !(value.is_finite() && (0.0..=max).contains(&value)) {
        return Err(error(
            field,
            format!(
                "{}: must be in [0, {}]",
                number_text(value),
                number_text(max)
            ),
        ));
    }
    Ok(())
}

fn check_positive(field: &'static str, value: f64, max: f64) -> Result<(), SensorError> {
    if !(value.is_finite() && value > 0.0 && value <= max) {
        return Err(error(
            field,
            format!(
                "{}: must be in (0, {}]",
                number_text(value),
                number_text(max)
            ),
        ));
    }
    Ok(())
}

fn check_probability(field: &'static str, value: f64) -> Result<(), SensorError> {
    if !(0.0..=1.0).contains(&value) {
        return Err(error(
            field,
            format!("{value}: must be a probability in [0, 1]"),
        ));
    }
    Ok(())
}

fn check_field_of_regard(
    field: &'static str,
    value_deg: f64,
    max_deg: f64,
) -> Result<(), SensorError> {
    if !(value_deg.is_finite() && value_deg > 0.0 && value_deg <= max_deg) {
        return Err(error(
            field,
            format!("{value_deg}°: a field of regard must be in (0°, {max_deg}°]"),
        ));
    }
    Ok(())
}

/// Largest σ of a position or range, m.
pub const MAX_SIGMA_M: f64 = 1e4;
/// Largest σ of a velocity, m/s.
pub const MAX_SIGMA_MPS: f64 = 1e3;
/// Largest σ of an angle, rad.
pub const MAX_SIGMA_RAD: f64 = 1.0;
/// Largest sensing range, m.
pub const MAX_RANGE_M: f64 = 1e6;

/// The paper's sensor (§4.1): noisy positions at a fixed rate and velocities
/// with their own noise (σ = 0: exact), handed to the planner directly.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(
    feature = "serde",
    derive(serde::Serialize, serde::Deserialize),
    serde(deny_unknown_fields, default)
)]
pub struct PaperSensor {
    /// Measurement rate, Hz (the paper: 15 Hz).
    pub rate_hz: f64,
    /// Position noise per axis, m (the paper: 5 m).
    pub position_sigma_m: f64,
    /// Velocity noise per axis, m/s (the paper: 0).
    pub velocity_sigma_mps: f64,
    /// Between measurements, predict the last one forward at its measured
    /// velocity (`true`) or hold it (`false`).
    pub extrapolate: bool,
}

impl Default for PaperSensor {
    fn default() -> Self {
        Self {
            rate_hz: 15.0,
            position_sigma_m: 5.0,
            velocity_sigma_mps: 0.0,
            extrapolate: true,
        }
    }
}

/// Noisy positions only (the paper's rate and noise); the tracker estimates
/// velocities.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(
    feature = "serde",
    derive(serde::Serialize, serde::Deserialize),
    serde(deny_unknown_fields, default)
)]
pub struct PositionSensor {
    /// Measurement rate, Hz (the paper: 15 Hz).
    pub rate_hz: f64,
    /// Position noise per axis, m (the paper: 5 m).
    pub sigma_m: f64,
}

impl Default for PositionSensor {
    fn default() -> Self {
        Self {
            rate_hz: 15.0,
            sigma_m: 5.0,
        }
    }
}

/// ADS-B In (cooperative): reports of equipped intruders.
///
/// Defaults: 1 Hz position and velocity reports (DO-260B airborne position
/// and velocity messages, each ~2 Hz, combined as one report per second by
/// typical receivers); NACp 9 (95 % horizontal error < 30 m, a WAAS GNSS)
/// and NACv 2 (< 3 m/s); 0.5 s latency (DO-260B allows up to 0.6 s from
/// measurement to transmission); 50 % reception at 20 km and none beyond
/// 40 km (a low-power UAS receiver); 2 % independent dropouts.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(
    feature = "serde",
    derive(serde::Serialize, serde::Deserialize),
    serde(deny_unknown_fields, default)
)]
pub struct AdsbSensor {
    /// Report rate, Hz.
    pub rate_hz: f64,
    /// Navigation Accuracy Category for position, 8–11.
    pub nacp: u8,
    /// Navigation Accuracy Category for velocity, 1–4.
    pub nacv: u8,
    /// Time from the report's measurement to its reception, s; reports are
    /// stamped with their transmission time.
    pub latency_s: f64,
    /// Range at which half the reports are received, m.
    pub reception_range_m: f64,
    /// No report is received beyond this range, m.
    pub max_range_m: f64,
    /// Probability that a report is lost regardless of range.
    pub dropout_probability: f64,
}

impl Default for AdsbSensor {
    fn default() -> Self {
        Self {
            rate_hz: 1.0,
            nacp: 9,
            nacv: 2,
            latency_s: 0.5,
            reception_range_m: 20_000.0,
            max_range_m: 40_000.0,
            dropout_probability: 0.02,
        }
    }
}

/// The 95 % horizontal position bound of a NACp, m (DO-260B Table 2-71).
pub fn nacp_bound_m(nacp: u8) -> Option<f64> {
    match nacp {
        8 => Some(92.6),
        9 => Some(30.0),
        10 => Some(10.0),
        11 => Some(3.0),
        _ => None,
    }
}

/// The 95 % bounds of a NACv, (horizontal, vertical) m/s (DO-260B Table
/// 2-22: 10/3/1/0.3 m/s horizontally, 50/15/5/1.5 ft/s vertically).
pub fn nacv_bounds_mps(nacv: u8) -> Option<(f64, f64)> {
    match nacv {
        1 => Some((10.0, 15.24)),
        2 => Some((3.0, 4.572)),
        3 => Some((1.0, 1.524)),
        4 => Some((0.3, 0.4572)),
        _ => None,
    }
}

/// A passive EO/IR camera (PCAS-like).
///
/// Defaults: 15 Hz frames; 0.5 mrad angular noise; a field of regard of
/// 220° in azimuth (±110° from the heading, the DO-365 DAA field of regard)
/// and 40° in elevation (±20°); per-frame detection probability
/// `p_max / (1 + (r / r₅₀)⁴)` with `r₅₀ = 2 km × wingspan / 10 m` (apparent
/// size is wingspan over range, so a target twice the size is seen twice as
/// far) and `p_max = 0.98`; range from apparent size with the relative
/// error of a wingspan guessed within 20 % and a size measured to 0.5 mrad:
/// in all `σ_r = r √(0.2² + (0.5 mrad · r / wingspan)²)`, reported as its
/// two parts (see `sensors::camera`): the size error, new in every frame,
/// and the wingspan guess's, drawn once per target, a bias of all its
/// ranges that the tracker considers.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(
    feature = "serde",
    derive(serde::Serialize, serde::Deserialize),
    serde(deny_unknown_fields, default)
)]
pub struct CameraSensor {
    /// Frame rate, Hz.
    pub rate_hz: f64,
    /// Angular noise of each of azimuth and elevation, rad.
    pub sigma_rad: f64,
    /// Full width of the field of regard in azimuth, centred on the heading,
    /// degrees.
    pub azimuth_field_deg: f64,
    /// Full height of the field of regard in elevation, centred on the
    /// horizon, degrees.
    pub elevation_field_deg: f64,
    /// Range at which a 10 m wingspan is detected in half of the frames
    /// (before `max_detection_probability`), m.
    pub half_detection_range_m: f64,
    /// Per-frame detection probability at short range.
    pub max_detection_probability: f64,
    /// Estimate range from the apparent size.
    pub range_from_size: bool,
    /// Relative error of the assumed wingspan (1σ), drawn once per target:
    /// a bias of the size-based ranges, which the tracker considers.
    pub size_prior_sigma: f64,
    /// Error of the measured angular size (1σ), rad.
    pub size_sigma_rad: f64,
    /// Render and detect images instead of the probabilistic model (single
    /// runs only; needs the CLI's image pipeline).
    pub images: bool,
}

impl Default for CameraSensor {
    fn default() -> Self {
        Self {
            rate_hz: 15.0,
            sigma_rad: 0.5e-3,
            azimuth_field_deg: 220.0,
            elevation_field_deg: 40.0,
            half_detection_range_m: 2000.0,
            max_detection_probability: 0.98,
            range_from_size: true,
            size_prior_sigma: 0.2,
            size_sigma_rad: 0.5e-3,
            images: false,
        }
    }
}

/// Wingspan of the reference target of [`CameraSensor::half_detection_range_m`], m.
pub const REFERENCE_WINGSPAN_M: f64 = 10.0;

/// An airborne radar.
///
/// Defaults: 5 Hz; σ = 5 m in range, 1° in azimuth and elevation; a field
/// of regard of 120° × 40° (±60° azimuth, ±20° elevation, a typical
/// electronically scanned panel); 5 km maximum range; 90 % detection per
/// scan within it.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(
    feature = "serde",
    derive(serde::Serialize, serde::Deserialize),
    serde(deny_unknown_fields, default)
)]
pub struct RadarSensor {
    /// Scan rate, Hz.
    pub rate_hz: f64,
    /// Range noise, m.
    pub range_sigma_m: f64,
    /// Azimuth noise, degrees.
    pub azimuth_sigma_deg: f64,
    /// Elevation noise, degrees.
    pub elevation_sigma_deg: f64,
    /// Full width of the field of regard in azimuth, degrees.
    pub azimuth_field_deg: f64,
    /// Full height of the field of regard in elevation, degrees.
    pub elevation_field_deg: f64,
    /// Maximum range, m.
    pub max_range_m: f64,
    /// Detection probability per scan within range and field.
    pub detection_probability: f64,
}

impl Default for RadarSensor {
    fn default() -> Self {
        Self {
            rate_hz: 5.0,
            range_sigma_m: 5.0,
            azimuth_sigma_deg: 1.0,
            elevation_sigma_deg: 1.0,
            azimuth_field_deg: 120.0,
            elevation_field_deg: 40.0,
            max_range_m: 5000.0,
            detection_probability: 0.9,
        }
    }
}

/// One sensor of the ownship, with its settings. With the `serde` feature
/// it is a table with `kind = "adsb"` (the [`SensorKind`] name) beside the
/// kind's fields, each optional.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(
    feature = "serde",
    derive(serde::Serialize, serde::Deserialize),
    serde(tag = "kind", rename_all = "lowercase")
)]
pub enum SensorConfig {
    /// [`PaperSensor`].
    Paper(PaperSensor),
    /// [`PositionSensor`].
    Position(PositionSensor),
    /// [`AdsbSensor`].
    Adsb(AdsbSensor),
    /// [`CameraSensor`].
    Camera(CameraSensor),
    /// [`RadarSensor`].
    Radar(RadarSensor),
}

impl SensorConfig {
    /// The sensor of `kind` with its defaults.
    pub fn default_of(kind: SensorKind) -> Self {
        match kind {
            SensorKind::Paper => Self::Paper(PaperSensor::default()),
            SensorKind::Position => Self::Position(PositionSensor::default()),
            SensorKind::Adsb => Self::Adsb(AdsbSensor::default()),
            SensorKind::Camera => Self::Camera(CameraSensor::default()),
            SensorKind::Radar => Self::Radar(RadarSensor::default()),
        }
    }

    /// Its kind.
    pub fn kind(&self) -> SensorKind {
        match self {
            Self::Paper(_) => SensorKind::Paper,
            Self::Position(_) => SensorKind::Position,
            Self::Adsb(_) => SensorKind::Adsb,
            Self::Camera(_) => SensorKind::Camera,
            Self::Radar(_) => SensorKind::Radar,
        }
    }

    /// Its measurement rate, Hz.
    pub fn rate_hz(&self) -> f64 {
        match self {
            Self::Paper(s) => s.rate_hz,
            Self::Position(s) => s.rate_hz,
            Self::Adsb(s) => s.rate_hz,
            Self::Camera(s) => s.rate_hz,
            Self::Radar(s) => s.rate_hz,
        }
    }

    /// Checks every field against its domain; rates may not exceed
    /// `simulation_rate_hz`.
    ///
    /// ```
    /// use wellclear_sense::config::{AdsbSensor, SensorConfig};
    /// let bad = SensorConfig::Adsb(AdsbSensor { nacp: 7, ..AdsbSensor::default() });
    /// assert_eq!(bad.validate(75.0).unwrap_err().to_string(), "nacp: 7: must be 8, 9, 10 or 11");
    /// ```
    pub fn validate(&self, simulation_rate_hz: f64) -> Result<(), SensorError> {
        check_rate(self.rate_hz(), simulation_rate_hz)?;
        match self {
            Self::Paper(s) => {
                check_non_negative("position_sigma_m", s.position_sigma_m, MAX_SIGMA_M)?;
                check_non_negative("velocity_sigma_mps", s.velocity_sigma_mps, MAX_SIGMA_MPS)
            }
            Self::Position(s) => check_non_negative("sigma_m", s.sigma_m, MAX_SIGMA_M),
            Self::Adsb(s) => {
                if nacp_bound_m(s.nacp).is_none() {
                    return Err(error("nacp", format!("{}: must be 8, 9, 10 or 11", s.nacp)));
                }
                if nacv_bounds_mps(s.nacv).is_none() {
                    return Err(error("nacv", format!("{}: must be 1, 2, 3 or 4", s.nacv)));
                }
                check_non_negative("latency_s", s.latency_s, 10.0)?;
                check_positive("reception_range_m", s.reception_range_m, MAX_RANGE_M)?;
                check_positive("max_range_m", s.max_range_m, MAX_RANGE_M)?;
                check_probability("dropout_probability", s.dropout_probability)
            }
            Self::Camera(s) => {
                check_non_negative("sigma_rad", s.sigma_rad, MAX_SIGMA_RAD)?;
                check_field_of_regard("azimuth_field_deg", s.azimuth_field_deg, 360.0)?;
                check_field_of_regard("elevation_field_deg", s.elevation_field_deg, 180.0)?;
                check_positive(
                    "half_detection_range_m",
                    s.half_detection_range_m,
                    MAX_RANGE_M,
                )?;
                check_probability("max_detection_probability", s.max_detection_probability)?;
                check_non_negative("size_prior_sigma", s.size_prior_sigma, 10.0)?;
                check_non_negative("size_sigma_rad", s.size_sigma_rad, MAX_SIGMA_RAD)
            }
            Self::Radar(s) => {
                check_non_negative("range_sigma_m", s.range_sigma_m, MAX_SIGMA_M)?;
                check_non_negative("azimuth_sigma_deg", s.azimuth_sigma_deg, 90.0)?;
                check_non_negative("elevation_sigma_deg", s.elevation_sigma_deg, 90.0)?;
                check_field_of_regard("azimuth_field_deg", s.azimuth_field_deg, 360.0)?;
                check_field_of_regard("elevation_field_deg", s.elevation_field_deg, 180.0)?;
                check_positive("max_range_m", s.max_range_m, MAX_RANGE_M)?;
                check_probability("detection_probability", s.detection_probability)
            }
        }
    }
}

/// Settings of the tracker (see [`crate::tracker`]).
///
/// Defaults: white-acceleration spectral density 4 m²/s³ (a ~2 m/s² random
/// acceleration over a second: general-aviation turns and climbs);
/// a 99.9 % χ² gate; confirmation on 3 hits in 5 scans; deletion after 4 s
/// without an update or when the position σ exceeds 2 km (above the
/// √(2000²/3) = 1155 m of a new bearing-only track); a new track's
/// velocity σ of 60 m/s per axis (faster than most intruders of the MIT LL
/// models); a bearing-only track starts at 3 km with σ = 2 km along the
/// line of sight.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(
    feature = "serde",
    derive(serde::Serialize, serde::Deserialize),
    serde(deny_unknown_fields, default)
)]
pub struct TrackerConfig {
    /// Power spectral density of the white acceleration per axis, m²/s³.
    pub acceleration_psd_m2ps3: f64,
    /// Probability mass inside the association gate (χ² of the
    /// measurement's dimension).
    pub gate_probability: f64,
    /// Hits needed to confirm a track (M of M-of-N).
    pub confirm_hits: u32,
    /// Within this many scans of its sensors (N of M-of-N).
    pub confirm_window: u32,
    /// Delete a track after this long without an update, s.
    pub delete_after_s: f64,
    /// Delete a track whose position σ (√(trace/3)) exceeds this, m.
    pub max_position_sigma_m: f64,
    /// Velocity σ per axis of a track started from a position, m/s.
    pub initial_velocity_sigma_mps: f64,
    /// Range prior of a track started from a bearing alone, m.
    pub bearing_range_prior_m: f64,
    /// Its σ, m.
    pub bearing_range_prior_sigma_m: f64,
}

impl Default for TrackerConfig {
    fn default() -> Self {
        Self {
            acceleration_psd_m2ps3: 4.0,
            gate_probability: 0.999,
            confirm_hits: 3,
            confirm_window: 5,
            delete_after_s: 4.0,
            max_position_sigma_m: 2000.0,
            initial_velocity_sigma_mps: 60.0,
            bearing_range_prior_m: 3000.0,
            bearing_range_prior_sigma_m: 2000.0,
        }
    }
}

impl TrackerConfig {
    /// Checks every field against its domain.
    pub fn validate(&self) -> Result<(), SensorError> {
        check_non_negative("acceleration_psd_m2ps3", self.acceleration_psd_m2ps3, 1e4)?;
        if !(self.gate_probability > 0.0 && self.gate_probability < 1.0) {
            return Err(error(
                "gate_probability",
                format!("{}: must be in (0, 1)", self.gate_probability),
            ));
        }
        if self.confirm_hits == 0
            || self.confirm_hits > self.confirm_window
            || self.confirm_window > 64
        {
            return Err(error(
                "confirm_hits",
                format!(
                    "{} of {}: need 1 <= hits <= window <= 64",
                    self.confirm_hits, self.confirm_window
                ),
            ));
        }
        check_positive("delete_after_s", self.delete_after_s, 1e4)?;
        check_positive(
            "max_position_sigma_m",
            self.max_position_sigma_m,
            MAX_RANGE_M,
        )?;
        check_positive(
            "initial_velocity_sigma_mps",
            self.initial_velocity_sigma_mps,
            MAX_SIGMA_MPS,
        )?;
        check_positive(
            "bearing_range_prior_m",
            self.bearing_range_prior_m,
            MAX_RANGE_M,
        )?;
        check_positive(
            "bearing_range_prior_sigma_m",
            self.bearing_range_prior_sigma_m,
            MAX_RANGE_M,
        )
    }
}
