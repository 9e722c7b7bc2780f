//! What sensors report, and the truth they observe.

use nalgebra::{Point3, Vector3};

/// The true state of one target at one instant, as a sensor model sees it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TargetTruth {
    /// Position, NED, m.
    pub position_ned_m: Point3<f64>,
    /// Velocity, NED, m/s.
    pub velocity_ned_mps: Vector3<f64>,
    /// Wingspan (largest dimension), m: what a camera sees and sizes.
    pub wingspan_m: f64,
    /// Whether it carries ADS-B Out.
    pub adsb_equipped: bool,
}

/// A range measurement with its standard deviation.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Range {
    /// Range from the ownship, m.
    pub range_m: f64,
    /// Its standard deviation, m.
    pub sigma_m: f64,
}

/// A bearing (and optional range) measurement from the ownship.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Angles {
    /// The ownship's position when the measurement was taken, NED, m.
    pub own_position_ned_m: Point3<f64>,
    /// Azimuth from north towards east, local NED, rad, in (−π, π].
    pub azimuth_rad: f64,
    /// Elevation above the horizontal, rad, in [−π/2, π/2].
    pub elevation_rad: f64,
    /// Standard deviation of each angle, rad.
    pub sigma_rad: f64,
    /// Range, if the sensor measures it (radar, or a camera's size-based
    /// estimate).
    pub range: Option<Range>,
}

/// The content of one measurement.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum MeasurementValue {
    /// A Cartesian position (the `position` sensor).
    Position {
        /// Position, NED, m.
        position_ned_m: Point3<f64>,
        /// Standard deviation per axis, m.
        sigma_m: Vector3<f64>,
    },
    /// A position and a velocity (ADS-B; the paper's sensor).
    PositionVelocity {
        /// Position, NED, m.
        position_ned_m: Point3<f64>,
        /// Standard deviation per axis, m.
        position_sigma_m: Vector3<f64>,
        /// Velocity, NED, m/s.
        velocity_ned_mps: Vector3<f64>,
        /// Standard deviation per axis, m/s.
        velocity_sigma_mps: Vector3<f64>,
        /// The transmitter's 24-bit ICAO address, if known: reports with the
        /// same address belong to the same aircraft.
        icao: Option<u32>,
    },
    /// Azimuth and elevation, with optional range (camera, radar).
    Angles(Angles),
}

/// One time-stamped measurement of one target by one sensor.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Measurement {
    /// The time the measurement describes (for ADS-B, the transmission
    /// time, earlier than its reception by the latency), s.
    pub time_s: f64,
    /// Index of the sensor in the ownship's sensor list.
    pub sensor: usize,
    /// What was measured.
    pub value: MeasurementValue,
    /// Simulation bookkeeping only: the index of the true target that
    /// produced it, for scoring tracks against the truth. The tracker never
    /// reads it to associate; it only carries it to the track it updates.
    pub truth_index: Option<usize>,
}

impl Measurement {
    /// Whether every number in it is finite and every σ finite and ≥ 0.
    pub fn is_valid(&self) -> bool {
        let finite = |v: &[f64]| v.iter().all(|x| x.is_finite());
        let sigma = |v: &[f64]| v.iter().all(|x| x.is_finite() && *x >= 0.0);
        finite(&[self.time_s])
            && match &self.value {
                MeasurementValue::Position {
                    position_ned_m,
                    sigma_m,
                } => finite(position_ned_m.coords.as_slice()) && sigma(sigma_m.as_slice()),
                MeasurementValue::PositionVelocity {
                    position_ned_m,
                    position_sigma_m,
                    velocity_ned_mps,
                    velocity_sigma_mps,
                    ..
                } => {
                    finite(position_ned_m.coords.as_slice())
                        && finite(velocity_ned_mps.as_slice())
                        && sigma(position_sigma_m.as_slice())
                        && sigma(velocity_sigma_mps.as_slice())
                }
                MeasurementValue::Angles(a) => {
                    finite(a.own_position_ned_m.coords.as_slice())
                        && finite(&[a.azimuth_rad, a.elevation_rad])
                        && sigma(&[a.sigma_rad])
                        && a.range.is_none_or(|r| {
                            r.range_m.is_finite() && r.range_m > 0.0 && sigma(&[r.sigma_m])
                        })
                }
            }
    }
}

/// Azimuth (from north towards east) and elevation (above the horizontal)
/// of `relative_ned_m`, rad.
///
/// ```
/// use nalgebra::Vector3;
/// use wellclear_sense::measurement::azimuth_elevation;
/// // 1 km east and 1 km up (z is down).
/// let (az, el) = azimuth_elevation(&Vector3::new(0.0, 1000.0, -1000.0));
/// assert!((az - std::f64::consts::FRAC_PI_2).abs() < 1e-12);
/// assert!((el - std::f64::consts::FRAC_PI_4).abs() < 1e-12);
/// ```
pub fn azimuth_elevation(relative_ned_m: &Vector3<f64>) -> (f64, f64) {
    let horizontal = relative_ned_m.x.hypot(relative_ned_m.y);
    (
        relative_ned_m.y.atan2(relative_ned_m.x),
        (-relative_ned_m.z).atan2(horizontal),
    )
}

/// The unit line of sight of an azimuth and elevation, NED.
///
/// ```
/// use wellclear_sense::measurement::{azimuth_elevation, line_of_sight};
/// let u = line_of_sight(0.3, -0.2);
/// let (az, el) = azimuth_elevation(&u);
/// assert!((az - 0.3).abs() < 1e-12 && (el + 0.2).abs() < 1e-12);
/// assert!((u.norm() - 1.0).abs() < 1e-12);
/// ```
pub fn line_of_sight(azimuth_rad: f64, elevation_rad: f64) -> Vector3<f64> {
    let (sa, ca) = azimuth_rad.sin_cos();
    let (se, ce) = elevation_rad.sin_cos();
    Vector3::new(ce * ca, ce * sa, -se)
}
