//! What sensors report, and the truth they observe.

use nalgebra::{Point3, Vector3};
use wellclear_core::all_finite_values;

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

/// A range measurement with its errors: `r̂ = r (1 + b) + w`, with `w ~
/// N(0, sigma_m²)` new at every measurement and `b ~ N(0, scale_sigma²)`
/// one **bias** shared by every range this sensor reports of this target
/// (a camera's size-based range: its guess of the target's wingspan is
/// wrong by the same factor in every frame). Averaging many ranges
/// reduces `w`, never `b`: the tracker considers `b` (a track's covariance
/// keeps the bias's share, [`crate::tracker::RangeScaleBias`]) instead of
/// treating it as noise.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Range {
    /// Range from the ownship, m.
    pub range_m: f64,
    /// Standard deviation of the error new at each measurement, m.
    pub sigma_m: f64,
    /// Standard deviation of the relative bias `b` common to this
    /// sensor's ranges of this target (dimensionless; 0: none).
    pub scale_sigma: f64,
}

impl Range {
    /// A range with per-measurement noise only (no bias).
    ///
    /// ```
    /// let r = wellclear_sense::Range::unbiased(1500.0, 5.0);
    /// assert_eq!((r.range_m, r.sigma_m, r.scale_sigma), (1500.0, 5.0, 0.0));
    /// ```
    pub fn unbiased(range_m: f64, sigma_m: f64) -> Self {
        Self {
            range_m,
            sigma_m,
            scale_sigma: 0.0,
        }
    }

    /// The standard deviation of one range's whole error, `√(sigma_m² +
    /// (scale_sigma · range_m)²)`, m.
    ///
    /// ```
    /// let r = wellclear_sense::Range { range_m: 1000.0, sigma_m: 50.0, scale_sigma: 0.2 };
    /// assert!((r.total_sigma_m() - 50.0f64.hypot(200.0)).abs() < 1e-9);
    /// ```
    pub fn total_sigma_m(&self) -> f64 {
        self.sigma_m.hypot(self.scale_sigma * self.range_m)
    }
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
    /// Checked on every measurement, so without a branch per number.
    pub fn is_valid(&self) -> bool {
        let value_is_valid = match &self.value {
            MeasurementValue::Position {
                position_ned_m: p,
                sigma_m,
            } => {
                all_finite_values([p.x, p.y, p.z]) & sigmas_valid([sigma_m.x, sigma_m.y, sigma_m.z])
            }
            MeasurementValue::PositionVelocity {
                position_ned_m: p,
                position_sigma_m,
                velocity_ned_mps: v,
                velocity_sigma_mps,
                ..
            } => {
                all_finite_values([p.x, p.y, p.z, v.x, v.y, v.z])
                    & sigmas_valid([
                        position_sigma_m.x,
                        position_sigma_m.y,
                        position_sigma_m.z,
                        velocity_sigma_mps.x,
                        velocity_sigma_mps.y,
                        velocity_sigma_mps.z,
                    ])
            }
            MeasurementValue::Angles(a) => {
                let o = &a.own_position_ned_m;
                all_finite_values([o.x, o.y, o.z, a.azimuth_rad, a.elevation_rad])
                    & sigmas_valid([a.sigma_rad])
                    & a.range.is_none_or(|r| {
                        r.range_m.is_finite()
                            & (r.range_m > 0.0)
                            & sigmas_valid([r.sigma_m, r.scale_sigma])
                    })
            }
        };
        self.time_s.is_finite() & value_is_valid
    }
}

/// Whether every σ is finite and ≥ 0, without a branch per value (a NaN
/// compares false).
fn sigmas_valid<const N: usize>(sigmas: [f64; N]) -> bool {
    all_finite_values(sigmas) & sigmas.iter().fold(true, |ok, x| ok & (*x >= 0.0))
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

#[cfg(test)]
mod tests {
    use super::*;

    fn measurement(value: MeasurementValue) -> Measurement {
        Measurement {
            time_s: 2.5,
            sensor: 0,
            value,
            truth_index: None,
        }
    }

    fn examples() -> Vec<Measurement> {
        let angles = |range| {
            MeasurementValue::Angles(Angles {
                own_position_ned_m: Point3::new(1.0, -2.0, -300.0),
                azimuth_rad: -0.4,
                elevation_rad: 0.1,
                sigma_rad: 5e-4,
                range,
            })
        };
        vec![
            measurement(MeasurementValue::Position {
                position_ned_m: Point3::new(100.0, -50.0, -300.0),
                sigma_m: Vector3::repeat(5.0),
            }),
            measurement(MeasurementValue::PositionVelocity {
                position_ned_m: Point3::new(100.0, -50.0, -300.0),
                position_sigma_m: Vector3::new(10.0, 10.0, 4.0),
                velocity_ned_mps: Vector3::new(-40.0, 3.0, 0.5),
                velocity_sigma_mps: Vector3::new(1.0, 1.0, 0.5),
                icao: Some(0xABC123),
            }),
            measurement(angles(None)),
            measurement(angles(Some(Range {
                range_m: 1200.0,
                sigma_m: 30.0,
                scale_sigma: 0.2,
            }))),
        ]
    }

    /// Every number of `m`, each with whether it must also be ≥ 0 (a σ, or
    /// the range, which must be > 0).
    fn numbers(m: &mut Measurement) -> Vec<(&mut f64, bool)> {
        let mut out: Vec<(&mut f64, bool)> = vec![(&mut m.time_s, false)];
        match &mut m.value {
            MeasurementValue::Position {
                position_ned_m,
                sigma_m,
            } => {
                out.extend(position_ned_m.coords.iter_mut().map(|v| (v, false)));
                out.extend(sigma_m.iter_mut().map(|v| (v, true)));
            }
            MeasurementValue::PositionVelocity {
                position_ned_m,
                position_sigma_m,
                velocity_ned_mps,
                velocity_sigma_mps,
                ..
            } => {
                out.extend(position_ned_m.coords.iter_mut().map(|v| (v, false)));
                out.extend(velocity_ned_mps.iter_mut().map(|v| (v, false)));
                out.extend(position_sigma_m.iter_mut().map(|v| (v, true)));
                out.extend(velocity_sigma_mps.iter_mut().map(|v| (v, true)));
            }
            MeasurementValue::Angles(a) => {
                out.extend(a.own_position_ned_m.coords.iter_mut().map(|v| (v, false)));
                out.push((&mut a.azimuth_rad, false));
                out.push((&mut a.elevation_rad, false));
                out.push((&mut a.sigma_rad, true));
                if let Some(r) = &mut a.range {
                    out.push((&mut r.range_m, true));
                    out.push((&mut r.sigma_m, true));
                    out.push((&mut r.scale_sigma, true));
                }
            }
        }
        out
    }

    /// A NaN or an infinity in any number, or a negative σ or range, makes
    /// a measurement invalid; a negative coordinate or angle does not.
    #[test]
    fn every_number_is_checked() {
        for example in examples() {
            assert!(example.is_valid(), "{example:?}");
            let count = numbers(&mut { example }).len();
            for k in 0..count {
                for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY, -1.0] {
                    let mut m = example;
                    let signed = {
                        let mut fields = numbers(&mut m);
                        let (field, non_negative) = &mut fields[k];
                        **field = bad;
                        *non_negative
                    };
                    let expected = bad == -1.0 && !signed;
                    assert_eq!(m.is_valid(), expected, "number {k} = {bad} in {example:?}");
                }
            }
        }
    }
}
