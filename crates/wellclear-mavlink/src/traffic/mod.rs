//! `ADSB_VEHICLE` reports: checked field by field, placed in the
//! companion's working frame, made plausible ([`plausibility`]) and turned
//! into the tracker's measurements.
//!
//! [`report_from_adsb`] accepts a message only when every field it uses is
//! flagged valid and in range; each refusal is an [`AdsbRejection`], counted
//! by the caller in a [`PerAdsbRejection`]. Units are converted at this
//! edge: 1e-7 deg, mm, cdeg and cm/s in the message, m, m/s and s in an
//! [`AdsbReport`]. [`adsb_of`] is the inverse, for the autopilot stand-in.

use mavlink::dialects::common::{ADSB_VEHICLE_DATA, AdsbAltitudeType, AdsbEmitterType, AdsbFlags};
use mavlink::types::CharArray;
use nalgebra::{Point3, Vector3};
use wellclear_core::all_finite_values;
use wellclear_core::enum_map::EnumMap;
use wellclear_core::geodetic::{Geodetic, GeodeticError, LocalNed};
use wellclear_core::named::{Named, name_traits};
use wellclear_sense::{Measurement, MeasurementValue};

pub mod plausibility;

/// Largest accepted |latitude|, 1e-7 deg.
const MAX_ABS_LATITUDE_E7: i32 = 900_000_000;
/// Largest accepted |longitude|, 1e-7 deg.
const MAX_ABS_LONGITUDE_E7: i32 = 1_800_000_000;
/// Lowest accepted altitude, mm AMSL (the Dead Sea shore is at −430 m).
pub const MIN_ALTITUDE_MM: i32 = -1_000_000;
/// Highest accepted altitude, mm AMSL (20 km, above the 60 000 ft ceiling
/// of airliners: anything higher is taken as corrupt).
pub const MAX_ALTITUDE_MM: i32 = 20_000_000;
/// Largest accepted horizontal speed, m/s (above any subsonic aircraft
/// near the ground).
pub const MAX_HORIZONTAL_SPEED_MPS: f64 = 400.0;
/// Largest accepted |vertical speed|, m/s.
pub const MAX_VERTICAL_SPEED_MPS: f64 = 100.0;
/// Largest heading, cdeg (360°, the same direction as 0).
const MAX_HEADING_CDEG: u16 = 36_000;

/// How `ADSB_VEHICLE` reports are read and how much they are trusted.
///
/// The σ are those of the measurements handed to the tracker. ADS-B does
/// not carry NACp/NACv in `ADSB_VEHICLE`, so they are assumed:
///
/// ```
/// let o = wellclear_mavlink::traffic::AdsbOptions::default();
/// assert_eq!((o.position_sigma_m, o.altitude_sigma_m), (15.0, 7.5));
/// assert_eq!((o.velocity_sigma_mps, o.vertical_velocity_sigma_mps), (1.5, 1.0));
/// assert_eq!(o.max_age_s, 3.0);
/// ```
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AdsbOptions {
    /// Horizontal position σ per axis, m. Default 15 m: a 95 % radius of
    /// 2.4477 σ = 37 m, a little worse than NACp 9's bound of 30 m (far
    /// better than NACp 8's 92.6 m): NACp 9, with margin.
    pub position_sigma_m: f64,
    /// Altitude σ, m. Default 7.5 m: 25 ft quantisation (2.2 m) and the
    /// pressure (QNH) and geometric altitudes both taken as AMSL.
    pub altitude_sigma_m: f64,
    /// Horizontal velocity σ per axis, m/s. Default 1.5 m/s: a 95 % radius
    /// of 3.7 m/s, about NACv 2 (3 m/s; NACv 1 allows 10 m/s).
    pub velocity_sigma_mps: f64,
    /// Vertical velocity σ, m/s. Default 1 m/s (95 %: 2 m/s, between NACv 2
    /// and NACv 3).
    pub vertical_velocity_sigma_mps: f64,
    /// Oldest accepted report (`tslc`), s. Default 3 s.
    pub max_age_s: f64,
}

impl Default for AdsbOptions {
    fn default() -> Self {
        Self {
            position_sigma_m: 15.0,
            altitude_sigma_m: 7.5,
            velocity_sigma_mps: 1.5,
            vertical_velocity_sigma_mps: 1.0,
            max_age_s: 3.0,
        }
    }
}

/// Why an `ADSB_VEHICLE` report was not used.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum AdsbRejection {
    /// `ADSB_FLAGS_VALID_COORDS` not set, or the position not finite.
    NoPosition,
    /// `ADSB_FLAGS_VALID_ALTITUDE` not set.
    NoAltitude,
    /// `ADSB_FLAGS_VALID_VELOCITY` or `ADSB_FLAGS_VALID_HEADING` not set
    /// (no direction without a heading), a heading above 360°, or the
    /// velocity not finite.
    NoVelocity,
    /// Latitude outside [−90°, 90°].
    LatitudeOutOfRange,
    /// Longitude outside [−180°, 180°].
    LongitudeOutOfRange,
    /// Altitude outside [−1 km, 20 km] AMSL.
    AltitudeOutOfRange,
    /// Horizontal speed above 400 m/s or vertical speed above 100 m/s.
    SpeedOutOfRange,
    /// Older (`tslc`) than [`AdsbOptions::max_age_s`], or no finite time.
    Stale,
    /// Farther from the address's last accepted report than any aircraft
    /// could have flown ([`plausibility`]), or the address is suspect.
    Jump,
    /// On the ownship: a spoofed target placed on us ([`plausibility`]).
    OnOwnship,
    /// The address is at two places at once ([`plausibility`]).
    DuplicateAddress,
    /// A new address while [`plausibility::PlausibilityOptions::max_addresses`]
    /// are remembered: a flood of made-up addresses.
    TooManyAddresses,
}

impl Named for AdsbRejection {
    const KIND: &'static str = "ADS-B rejection";
    const ALL: &'static [Self] = &[
        Self::NoPosition,
        Self::NoAltitude,
        Self::NoVelocity,
        Self::LatitudeOutOfRange,
        Self::LongitudeOutOfRange,
        Self::AltitudeOutOfRange,
        Self::SpeedOutOfRange,
        Self::Stale,
        Self::Jump,
        Self::OnOwnship,
        Self::DuplicateAddress,
        Self::TooManyAddresses,
    ];
    fn name(self) -> &'static str {
        match self {
            Self::NoPosition => "no-position",
            Self::NoAltitude => "no-altitude",
            Self::NoVelocity => "no-velocity",
            Self::LatitudeOutOfRange => "latitude-out-of-range",
            Self::LongitudeOutOfRange => "longitude-out-of-range",
            Self::AltitudeOutOfRange => "altitude-out-of-range",
            Self::SpeedOutOfRange => "speed-out-of-range",
            Self::Stale => "stale",
            Self::Jump => "position-jump",
            Self::OnOwnship => "on-ownship",
            Self::DuplicateAddress => "duplicate-address",
            Self::TooManyAddresses => "too-many-addresses",
        }
    }
    fn index(self) -> usize {
        self as usize
    }
}
name_traits!(AdsbRejection);

/// A count per [`AdsbRejection`].
pub type PerAdsbRejection = EnumMap<AdsbRejection, u64, 12>;

/// One checked ADS-B report in the companion's working frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AdsbReport {
    /// The 24-bit ICAO address.
    pub icao: u32,
    /// The time the report describes: its reception less `tslc`, s.
    pub time_s: f64,
    /// Position, NED about home, m.
    pub position_ned_m: Point3<f64>,
    /// Velocity, NED, m/s.
    pub velocity_ned_mps: Vector3<f64>,
}

impl AdsbReport {
    /// Whether its time, position and velocity are all finite.
    pub fn is_finite(&self) -> bool {
        let (p, v) = (&self.position_ned_m, &self.velocity_ned_mps);
        all_finite_values([self.time_s, p.x, p.y, p.z, v.x, v.y, v.z])
    }
}

/// Checks an `ADSB_VEHICLE` received at `received_s` and places it in
/// `frame` (the companion's NED frame about home; the report's altitude,
/// pressure or geometric, is taken as AMSL like home's).
///
/// Checks, in order: the validity flags (coordinates, altitude, velocity
/// and heading), latitude, longitude and altitude ranges, speeds, age. The
/// report describes the aircraft at `received_s − tslc`.
///
/// ```
/// use mavlink::dialects::common::{ADSB_VEHICLE_DATA, AdsbFlags};
/// use wellclear_core::geodetic::{Geodetic, LocalNed};
/// use wellclear_mavlink::traffic::{AdsbOptions, report_from_adsb};
///
/// let frame = LocalNed::new(Geodetic::try_from_degrees(47.397742, 8.545594, 488.0).unwrap());
/// let data = ADSB_VEHICLE_DATA {
///     ICAO_address: 0xABCDEF,
///     lat: 474_067_365, // 47.4067365°: 1000 m north of home
///     lon: 85_455_940,
///     altitude: 538_000,  // 538 m AMSL: 50 m above home
///     heading: 18_000,    // flying south
///     hor_velocity: 2_000, // 20 m/s
///     ver_velocity: 100,  // climbing 1 m/s
///     flags: AdsbFlags::all(),
///     tslc: 1,
///     ..ADSB_VEHICLE_DATA::DEFAULT
/// };
/// let r = report_from_adsb(&data, 10.0, &frame, &AdsbOptions::default()).unwrap();
/// assert_eq!((r.icao, r.time_s), (0xABCDEF, 9.0));
/// assert!((r.position_ned_m.x - 1000.0).abs() < 1.0 && r.position_ned_m.y.abs() < 0.01);
/// assert!((r.position_ned_m.z + 50.0).abs() < 0.2); // Earth's curvature: 0.08 m
/// assert!((r.velocity_ned_mps.x + 20.0).abs() < 1e-9 && r.velocity_ned_mps.y.abs() < 1e-9);
/// assert_eq!(r.velocity_ned_mps.z, -1.0);
/// ```
pub fn report_from_adsb(
    data: &ADSB_VEHICLE_DATA,
    received_s: f64,
    frame: &LocalNed,
    options: &AdsbOptions,
) -> Result<AdsbReport, AdsbRejection> {
    check_flags(data.flags)?;
    check_ranges(data)?;
    let time_s = report_time_s(data, received_s, options)?;
    let position_ned_m = position_ned_m(data, frame)?;
    let velocity_ned_mps = velocity_ned_mps(data)?;
    Ok(AdsbReport {
        icao: data.ICAO_address,
        time_s,
        position_ned_m,
        velocity_ned_mps,
    })
}

/// The validity flags the report needs.
fn check_flags(flags: AdsbFlags) -> Result<(), AdsbRejection> {
    if !flags.contains(AdsbFlags::ADSB_FLAGS_VALID_COORDS) {
        return Err(AdsbRejection::NoPosition);
    }
    if !flags.contains(AdsbFlags::ADSB_FLAGS_VALID_ALTITUDE) {
        return Err(AdsbRejection::NoAltitude);
    }
    // A speed without a heading has no direction: of no use to the tracker.
    if !flags.contains(AdsbFlags::ADSB_FLAGS_VALID_VELOCITY | AdsbFlags::ADSB_FLAGS_VALID_HEADING) {
        return Err(AdsbRejection::NoVelocity);
    }
    Ok(())
}

/// The integer fields' ranges, before any conversion.
fn check_ranges(data: &ADSB_VEHICLE_DATA) -> Result<(), AdsbRejection> {
    if !(-MAX_ABS_LATITUDE_E7..=MAX_ABS_LATITUDE_E7).contains(&data.lat) {
        return Err(AdsbRejection::LatitudeOutOfRange);
    }
    if !(-MAX_ABS_LONGITUDE_E7..=MAX_ABS_LONGITUDE_E7).contains(&data.lon) {
        return Err(AdsbRejection::LongitudeOutOfRange);
    }
    if !(MIN_ALTITUDE_MM..=MAX_ALTITUDE_MM).contains(&data.altitude) {
        return Err(AdsbRejection::AltitudeOutOfRange);
    }
    // 0xFFFF is a common "unknown" heading: no direction.
    if data.heading > MAX_HEADING_CDEG {
        return Err(AdsbRejection::NoVelocity);
    }
    let horizontal_mps = f64::from(data.hor_velocity) / 100.0;
    let vertical_mps = f64::from(data.ver_velocity) / 100.0;
    if horizontal_mps > MAX_HORIZONTAL_SPEED_MPS || vertical_mps.abs() > MAX_VERTICAL_SPEED_MPS {
        return Err(AdsbRejection::SpeedOutOfRange);
    }
    Ok(())
}

/// The time the report describes, `received_s − tslc`.
fn report_time_s(
    data: &ADSB_VEHICLE_DATA,
    received_s: f64,
    options: &AdsbOptions,
) -> Result<f64, AdsbRejection> {
    let age_s = f64::from(data.tslc);
    // Written so that a NaN reception time or maximum age rejects.
    if !(age_s <= options.max_age_s) || !received_s.is_finite() {
        return Err(AdsbRejection::Stale);
    }
    Ok(received_s - age_s)
}

/// The report's position in `frame`.
fn position_ned_m(
    data: &ADSB_VEHICLE_DATA,
    frame: &LocalNed,
) -> Result<Point3<f64>, AdsbRejection> {
    let geodetic = Geodetic::try_from_degrees(
        f64::from(data.lat) * 1e-7,
        f64::from(data.lon) * 1e-7,
        f64::from(data.altitude) / 1000.0,
    )
    .map_err(|error| match error {
        GeodeticError::Latitude(_) => AdsbRejection::LatitudeOutOfRange,
        GeodeticError::Longitude(_) => AdsbRejection::LongitudeOutOfRange,
        GeodeticError::Altitude(_) => AdsbRejection::AltitudeOutOfRange,
        _ => AdsbRejection::NoPosition,
    })?;
    let p = frame.ned_from_geodetic(&geodetic);
    if !all_finite_values([p.x, p.y, p.z]) {
        return Err(AdsbRejection::NoPosition);
    }
    Ok(p)
}

/// The report's velocity, NED: the course over ground is clockwise from
/// north, and MAVLink's vertical velocity is positive up.
fn velocity_ned_mps(data: &ADSB_VEHICLE_DATA) -> Result<Vector3<f64>, AdsbRejection> {
    let course_rad = (f64::from(data.heading) / 100.0).to_radians();
    let speed_mps = f64::from(data.hor_velocity) / 100.0;
    let (sin, cos) = course_rad.sin_cos();
    let v = Vector3::new(
        speed_mps * cos,
        speed_mps * sin,
        -f64::from(data.ver_velocity) / 100.0,
    );
    if !all_finite_values([v.x, v.y, v.z]) {
        return Err(AdsbRejection::NoVelocity);
    }
    Ok(v)
}

/// The tracker's measurement of a report, from sensor `sensor`, with the
/// σ of `options` and the report's ICAO address.
///
/// ```
/// use nalgebra::{Point3, Vector3};
/// use wellclear_mavlink::traffic::{AdsbOptions, AdsbReport, measurement_of};
/// use wellclear_sense::MeasurementValue;
///
/// let report = AdsbReport {
///     icao: 0xABCDEF,
///     time_s: 9.0,
///     position_ned_m: Point3::new(1000.0, 0.0, -50.0),
///     velocity_ned_mps: Vector3::new(-20.0, 0.0, 0.0),
/// };
/// let m = measurement_of(&report, &AdsbOptions::default(), 0);
/// assert!(m.is_valid() && m.time_s == 9.0 && m.truth_index.is_none());
/// assert!(matches!(
///     m.value,
///     MeasurementValue::PositionVelocity { icao: Some(0xABCDEF), position_sigma_m: s, .. }
///         if (s.x, s.y, s.z) == (15.0, 15.0, 7.5)
/// ));
/// ```
pub fn measurement_of(report: &AdsbReport, options: &AdsbOptions, sensor: usize) -> Measurement {
    let (h, v) = (options.position_sigma_m, options.velocity_sigma_mps);
    Measurement {
        time_s: report.time_s,
        sensor,
        value: MeasurementValue::PositionVelocity {
            position_ned_m: report.position_ned_m,
            position_sigma_m: Vector3::new(h, h, options.altitude_sigma_m),
            velocity_ned_mps: report.velocity_ned_mps,
            velocity_sigma_mps: Vector3::new(v, v, options.vertical_velocity_sigma_mps),
            icao: Some(report.icao),
        },
        truth_index: None,
    }
}

/// The `ADSB_VEHICLE` of a report, as an ADS-B receiver received at
/// `received_s` would forward it (the autopilot stand-in's traffic):
/// everything flagged valid except when the position has no geodetic
/// equivalent (then `ADSB_FLAGS_VALID_COORDS` is cleared), geometric
/// altitude, callsign `WC` and the address in hex, a UAV emitter, squawk
/// 1200 (VFR), `tslc` the report's age rounded to whole seconds (0 when
/// `received_s` is the report's time). Values are rounded to the
/// message's units and saturated to its integer ranges.
///
/// ```
/// use nalgebra::{Point3, Vector3};
/// use wellclear_core::geodetic::{Geodetic, LocalNed};
/// use wellclear_mavlink::traffic::{AdsbReport, adsb_of};
///
/// let frame = LocalNed::new(Geodetic::try_from_degrees(47.397742, 8.545594, 488.0).unwrap());
/// let report = AdsbReport {
///     icao: 0xABCDEF,
///     time_s: 9.0,
///     position_ned_m: Point3::new(0.0, 0.0, -50.0),
///     velocity_ned_mps: Vector3::new(0.0, -20.0, 1.0),
/// };
/// let data = adsb_of(&report, &frame, 9.0);
/// assert_eq!((data.lat, data.lon, data.altitude), (473_977_420, 85_455_940, 538_000));
/// assert_eq!((data.heading, data.hor_velocity, data.ver_velocity, data.tslc), (27_000, 2_000, -100, 0));
/// assert_eq!(data.callsign.to_str().unwrap(), "WCABCDEF");
/// ```
pub fn adsb_of(report: &AdsbReport, frame: &LocalNed, received_s: f64) -> ADSB_VEHICLE_DATA {
    let (lat, lon, altitude, coords_valid) =
        match frame.try_geodetic_from_ned(&report.position_ned_m) {
            Ok(g) => (
                round_i32(g.latitude_rad().to_degrees() * 1e7),
                round_i32(g.longitude_rad().to_degrees() * 1e7),
                round_i32(g.altitude_m() * 1000.0),
                true,
            ),
            Err(_) => (0, 0, 0, false),
        };
    let v = &report.velocity_ned_mps;
    let course_deg = v.y.atan2(v.x).to_degrees().rem_euclid(360.0);
    // `as` saturates (and takes NaN to 0): the message's ranges bound it.
    let heading = ((course_deg * 100.0).round() as u16) % MAX_HEADING_CDEG;
    let mut flags =
        AdsbFlags::all() - AdsbFlags::ADSB_FLAGS_SIMULATED - AdsbFlags::ADSB_FLAGS_SOURCE_UAT;
    if !coords_valid {
        flags -= AdsbFlags::ADSB_FLAGS_VALID_COORDS;
    }
    ADSB_VEHICLE_DATA {
        ICAO_address: report.icao & 0x00FF_FFFF,
        lat,
        lon,
        altitude,
        heading,
        hor_velocity: (v.x.hypot(v.y) * 100.0).round() as u16,
        ver_velocity: (-v.z * 100.0).round() as i16,
        flags,
        squawk: 1200,
        altitude_type: AdsbAltitudeType::ADSB_ALTITUDE_TYPE_GEOMETRIC,
        callsign: callsign_of(report.icao),
        emitter_type: AdsbEmitterType::ADSB_EMITTER_TYPE_UAV,
        tslc: (received_s - report.time_s).round() as u8,
    }
}

/// A rounded value, saturated to `i32` (NaN to 0).
fn round_i32(x: f64) -> i32 {
    x.round() as i32
}

/// `WC` and the 24-bit address in six upper-case hex digits, NUL-ended.
fn callsign_of(icao: u32) -> CharArray<9> {
    const HEX: &[u8; 16] = b"0123456789ABCDEF";
    let mut bytes = [0u8; 9];
    bytes[0] = b'W';
    bytes[1] = b'C';
    for (i, byte) in bytes[2..8].iter_mut().enumerate() {
        let nibble = (icao >> (20 - 4 * i)) & 0xF;
        *byte = HEX[nibble as usize];
    }
    CharArray::new(bytes)
}

#[cfg(test)]
mod tests;
