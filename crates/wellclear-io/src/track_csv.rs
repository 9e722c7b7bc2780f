//! `wellclear track`: recorded sensor measurements in (CSV), track states
//! out (CSV).
//!
//! **Input.** A header row naming the columns (any order; an unknown or
//! repeated column is an error), then one measurement per row. Every row
//! has `time_s` (finite, s) and `kind`, which says which other fields it
//! needs ("req."), which it may have ("opt.") and, by leaving out the rest,
//! which must be empty:
//!
//! | kind       | req.                                                        | opt.                                |
//! |------------|-------------------------------------------------------------|-------------------------------------|
//! | `position` | `n_m, e_m, d_m`                                             | `sigma_m`                           |
//! | `adsb`     | `n_m, e_m, d_m, vn_mps, ve_mps, vd_mps`                     | `nacp, nacv, icao` or `sigma_m` for `nacp` |
//! | `camera`   | `own_n_m, own_e_m, own_d_m, azimuth_rad, elevation_rad`     | `range_m, sigma_rad, sigma_range_m, range_scale_sigma` |
//! | `radar`    | `own_n_m, own_e_m, own_d_m, azimuth_rad, elevation_rad, range_m` | `sigma_rad, sigma_range_m, range_scale_sigma` |
//!
//! Positions are local NED (north, east, down), m; the `own_*` columns are
//! the ownship's position when the angles were measured. Azimuth is from
//! north towards east, elevation above the horizontal, with the ownship's
//! attitude already removed. A header may leave out the columns no row
//! needs (a file of `position` rows needs no angle columns).
//!
//! **Defaults of σ** (each the default of the simulated sensor of the same
//! kind in `wellclear-sense`, so a log and a simulation are tracked alike):
//! `position` 5 m per axis; `adsb` from NACp and NACv (default 9 and 2):
//! horizontal σ = 95 % bound / 2.4477 per axis (the radius holding 95 % of
//! a circular Gaussian is 2.4477 σ), vertical position σ = 7.62 m / √12
//! (the uniform error of 25 ft altitude quantisation), vertical velocity σ
//! = 95 % bound / 1.96; `sigma_m` replaces the NACp σ on all three axes;
//! `camera` 0.5 mrad per angle and, for a `range_m` (from apparent size),
//! the camera model's errors: per measurement `sigma_range_m` = 0.5 mrad ·
//! r² / 10 m (the size error; the log does not tell the target's size, so
//! it is the model's 10 m reference target) and a bias common to the
//! target's ranges of `range_scale_sigma` = 0.25 (relative to the range:
//! the 20 % wingspan prior, see `wellclear_sense::Range` and
//! `camera_range_bias_sigma`); `radar` 1° per angle,
//! 5 m in range, no bias. A `range_scale_sigma` given replaces the
//! default (0 for none).
//!
//! **Checks.** Numbers finite; positions within ±10⁷ m and speeds within
//! ±10⁴ m/s (the scenario limits of `wellclear-sim`); azimuth within ±2π
//! (wrapped to (−π, π]; a larger value is most likely degrees) and elevation
//! within ±π/2; range in (0, 10⁶] m; σ ≥ 0 and at most 10⁴ m or 1 rad,
//! `range_scale_sigma` at most [`MAX_RANGE_SCALE_SIGMA`];
//! `nacp` an integer 8–11, `nacv` 1–4; `icao` a 24-bit address in
//! hexadecimal as ADS-B decoders print it (`A1B2C3`, `a1b2c3` or
//! `0xA1B2C3`). Rows come in time order, except that a row may be up to
//! [`MAX_LATE_S`] earlier than the latest row before it (ADS-B reports are
//! stamped when sent and logged when received). The first bad row stops
//! the parse with one error `FILE: line N: COLUMN: reason`.
//!
//! **Scans.** Rows are tracked in file order. Consecutive rows with the
//! same `time_s` and `kind` are one scan of one sensor (say, the camera's
//! detections in one frame), associated together; each kind is one sensor
//! ([`sensor_index`]).
//!
//! **Dialect**, that of the `csv` crate's defaults as in the probe: `,`
//! separators, `\n`, `\r\n` or `\r` line ends, empty lines skipped, quoted
//! fields, fields trimmed, a leading UTF-8 byte-order mark ignored. Line
//! numbers count physical lines, from 1 for the header.
//!
//! **Output.** [`OUTPUT_HEADER`], then [`TrackRow`]s; numbers are written
//! as the shortest decimal that reads back to the same `f64`.

use std::io::{Read, Write};

use nalgebra::{Matrix6, Point3, Vector3, Vector6};
use wellclear_sense::config::{
    AdsbSensor, CameraSensor, MAX_RANGE_M, MAX_SIGMA_M, MAX_SIGMA_RAD, PositionSensor,
    REFERENCE_WINGSPAN_M, RadarSensor, nacp_bound_m, nacv_bounds_mps,
};
use wellclear_sense::sensors::{
    ADSB_ALTITUDE_QUANTUM_M, HORIZONTAL_95_PERCENT_SIGMAS, VERTICAL_95_PERCENT_SIGMAS,
    camera_range_bias_sigma, camera_size_range_sigma_m, wrap_angle_rad,
};
use wellclear_sense::{Angles, Measurement, MeasurementValue, Range, SensorKind};
use wellclear_sim::scenario::{MAX_POSITION_M, MAX_SPEED_MPS};

/// Input column names, in the documented order.
pub const INPUT_COLUMNS: [&str; 21] = [
    "time_s",
    "kind",
    "n_m",
    "e_m",
    "d_m",
    "vn_mps",
    "ve_mps",
    "vd_mps",
    "nacp",
    "nacv",
    "icao",
    "own_n_m",
    "own_e_m",
    "own_d_m",
    "azimuth_rad",
    "elevation_rad",
    "range_m",
    "sigma_m",
    "sigma_rad",
    "sigma_range_m",
    "range_scale_sigma",
];

/// Largest `range_scale_sigma`: a relative range bias of σ 10 (1000 %)
/// means no range at all.
pub const MAX_RANGE_SCALE_SIGMA: f64 = 10.0;

// Indices into `INPUT_COLUMNS`.
const TIME_S: usize = 0;
const KIND: usize = 1;
const N_M: usize = 2;
const E_M: usize = 3;
const D_M: usize = 4;
const VN_MPS: usize = 5;
const VE_MPS: usize = 6;
const VD_MPS: usize = 7;
const NACP: usize = 8;
const NACV: usize = 9;
const ICAO: usize = 10;
const OWN_N_M: usize = 11;
const OWN_E_M: usize = 12;
const OWN_D_M: usize = 13;
const AZIMUTH_RAD: usize = 14;
const ELEVATION_RAD: usize = 15;
const RANGE_M: usize = 16;
const SIGMA_M: usize = 17;
const SIGMA_RAD: usize = 18;
const SIGMA_RANGE_M: usize = 19;
const RANGE_SCALE_SIGMA: usize = 20;

/// How much earlier than the latest row before it a row may be, s: the
/// largest ADS-B latency the sensor settings accept (`latency_s` ≤ 10 s).
pub const MAX_LATE_S: f64 = 10.0;

/// The kinds of measurement a log may hold, in the order of their sensor
/// index. (The paper's sensor is a simulation device, not a log kind.)
pub const LOG_KINDS: [SensorKind; 4] = [
    SensorKind::Position,
    SensorKind::Adsb,
    SensorKind::Camera,
    SensorKind::Radar,
];

/// The sensor index ([`Measurement::sensor`]) of a log kind: position 0,
/// ADS-B 1, camera 2, radar 3; `None` for the paper's sensor.
pub fn sensor_index(kind: SensorKind) -> Option<usize> {
    LOG_KINDS.iter().position(|k| *k == kind)
}

/// The output's header row.
pub const OUTPUT_HEADER: &str = "time_s,track_id,confirmed,n_m,e_m,d_m,vn_mps,ve_mps,vd_mps,position_sigma_m,velocity_sigma_mps,icao\n";

/// A measurement file that cannot be read.
#[derive(Debug, thiserror::Error)]
pub enum TrackCsvError {
    /// The header is wrong.
    #[error("{origin}: line {line}: {reason}")]
    Header {
        /// Input name.
        origin: String,
        /// 1-based line number.
        line: u64,
        /// Why.
        reason: String,
    },
    /// A row has the wrong number of fields.
    #[error("{origin}: line {line}: {reason}")]
    Record {
        /// Input name.
        origin: String,
        /// 1-based line number.
        line: u64,
        /// Why.
        reason: String,
    },
    /// A field of a row is wrong.
    #[error("{origin}: line {line}: {column}: {reason}")]
    Field {
        /// Input name.
        origin: String,
        /// 1-based line number.
        line: u64,
        /// The column, as the header names it.
        column: &'static str,
        /// Why.
        reason: String,
    },
    /// Reading failed.
    #[error("{origin}: {source}")]
    Read {
        /// Input name.
        origin: String,
        /// Why.
        source: std::io::Error,
    },
}

/// Reads every measurement of a log (see the module documentation for the
/// format), checking all of it before returning any. `origin` names the
/// input in errors.
///
/// ```
/// use wellclear_io::track_csv::read_measurements;
/// let log = "time_s,kind,n_m,e_m,d_m\n0,position,1000,0,-100\n";
/// let m = read_measurements(log.as_bytes(), "log.csv").unwrap();
/// assert_eq!(m[0].sensor, 0);
/// let bad = "time_s,kind,n_m,e_m,d_m\n0,position,1000,,-100\n";
/// let e = read_measurements(bad.as_bytes(), "log.csv").unwrap_err();
/// assert_eq!(e.to_string(), "log.csv: line 2: e_m: empty; a position row needs it");
/// ```
pub fn read_measurements<R: Read>(
    mut input: R,
    origin: &str,
) -> Result<Vec<Measurement>, TrackCsvError> {
    // Whole, so that line numbers can be counted from byte offsets (the
    // csv crate's own line count skips blank `\r\n` lines); the tracker
    // needs every row before it writes anything anyway.
    let mut bytes = Vec::new();
    input
        .read_to_end(&mut bytes)
        .map_err(|source| TrackCsvError::Read {
            origin: origin.to_owned(),
            source,
        })?;
    let mut reader = csv::ReaderBuilder::new()
        .has_headers(false)
        .trim(csv::Trim::All)
        .from_reader(bytes.as_slice());
    let mut lines = LineCounter::new(&bytes);
    let mut record = csv::ByteRecord::new();
    let mut next = |record: &mut csv::ByteRecord, lines: &mut LineCounter<'_>| match reader
        .read_byte_record(record)
    {
        Ok(more) => {
            let start = record.position().map_or(0, csv::Position::byte);
            Ok(more.then(|| lines.line_at(start)))
        }
        Err(error) => Err(csv_error(origin, &error, lines)),
    };

    let header_line = next(&mut record, &mut lines)?.unwrap_or(1);
    let header = Header::parse(&record, origin, header_line)?;
    let mut measurements = Vec::new();
    let mut latest: Option<(f64, u64)> = None;
    while let Some(line) = next(&mut record, &mut lines)? {
        let row = Row {
            record: &record,
            header: &header,
            origin,
            line,
        };
        let measurement = row.measurement()?;
        if let Some((latest_s, latest_line)) = latest
            && measurement.time_s < latest_s - MAX_LATE_S
        {
            return Err(row.error(
                TIME_S,
                format!(
                    "{} s is more than {MAX_LATE_S} s before line {latest_line}'s {latest_s} s \
                     (rows must be in time order; late by at most {MAX_LATE_S} s)",
                    measurement.time_s
                ),
            ));
        }
        if latest.is_none_or(|(latest_s, _)| measurement.time_s > latest_s) {
            latest = Some((measurement.time_s, line));
        }
        measurements.push(measurement);
    }
    Ok(measurements)
}

/// The scans of a log: runs of consecutive measurements with the same time
/// and sensor.
pub fn scans(measurements: &[Measurement]) -> impl Iterator<Item = &[Measurement]> {
    measurements.chunk_by(|a, b| a.time_s == b.time_s && a.sensor == b.sensor)
}

/// The error of the csv reader (a row with the wrong number of fields, or
/// a read failure), on one line.
fn csv_error(origin: &str, error: &csv::Error, lines: &mut LineCounter<'_>) -> TrackCsvError {
    let line = error.position().map_or(0, |p| lines.line_at(p.byte()));
    match error.kind() {
        csv::ErrorKind::UnequalLengths {
            expected_len, len, ..
        } => TrackCsvError::Record {
            origin: origin.to_owned(),
            line,
            reason: format!("{len} fields, expected {expected_len} (as the header)"),
        },
        _ => TrackCsvError::Record {
            origin: origin.to_owned(),
            line,
            reason: error.to_string(),
        },
    }
}

/// Line numbers of byte offsets, counted forwards (offsets only grow).
struct LineCounter<'a> {
    bytes: &'a [u8],
    /// Counted up to here.
    position: usize,
    /// Line breaks before `position`.
    breaks: u64,
}

impl<'a> LineCounter<'a> {
    fn new(bytes: &'a [u8]) -> Self {
        Self {
            bytes,
            position: 0,
            breaks: 0,
        }
    }

    /// The 1-based line of the record that starts at `start` or after the
    /// empty lines that follow it (the csv reader's record positions are
    /// the end of the record before).
    fn line_at(&mut self, start: u64) -> u64 {
        let start = usize::try_from(start)
            .unwrap_or(usize::MAX)
            .min(self.bytes.len());
        let mut end = start.max(self.position);
        while end < self.bytes.len() && matches!(self.bytes[end], b'\n' | b'\r') {
            end += 1;
        }
        let mut i = self.position;
        while i < end {
            match self.bytes[i] {
                b'\n' => self.breaks += 1,
                // `\r\n` is one line break, counted at its `\n`.
                b'\r' if self.bytes.get(i + 1) != Some(&b'\n') => self.breaks += 1,
                _ => {}
            }
            i += 1;
        }
        self.position = end;
        self.breaks + 1
    }
}

/// Where each column is.
struct Header {
    /// Field index of each of [`INPUT_COLUMNS`], if the header has it.
    field_of_column: [Option<usize>; INPUT_COLUMNS.len()],
}

impl Header {
    fn parse(record: &csv::ByteRecord, origin: &str, line: u64) -> Result<Self, TrackCsvError> {
        let error = |reason| TrackCsvError::Header {
            origin: origin.to_owned(),
            line,
            reason,
        };
        let mut field_of_column = [None; INPUT_COLUMNS.len()];
        for (i, name) in record.iter().enumerate() {
            let name = String::from_utf8_lossy(name);
            let Some(k) = INPUT_COLUMNS.iter().position(|c| *c == name) else {
                return Err(error(format!(
                    "unknown column {name:?} (expected: {})",
                    INPUT_COLUMNS.join(",")
                )));
            };
            if field_of_column[k].is_some() {
                return Err(error(format!("column {name:?} appears twice")));
            }
            field_of_column[k] = Some(i);
        }
        for k in [TIME_S, KIND] {
            if field_of_column[k].is_none() {
                return Err(error(format!("missing column {:?}", INPUT_COLUMNS[k])));
            }
        }
        Ok(Self { field_of_column })
    }
}

/// The columns a kind needs and may have; every other column must be empty.
fn columns_of(kind: SensorKind) -> (&'static [usize], &'static [usize]) {
    match kind {
        SensorKind::Adsb => (
            &[N_M, E_M, D_M, VN_MPS, VE_MPS, VD_MPS],
            &[NACP, NACV, ICAO, SIGMA_M],
        ),
        SensorKind::Camera => (
            &[OWN_N_M, OWN_E_M, OWN_D_M, AZIMUTH_RAD, ELEVATION_RAD],
            &[RANGE_M, SIGMA_RAD, SIGMA_RANGE_M, RANGE_SCALE_SIGMA],
        ),
        SensorKind::Radar => (
            &[
                OWN_N_M,
                OWN_E_M,
                OWN_D_M,
                AZIMUTH_RAD,
                ELEVATION_RAD,
                RANGE_M,
            ],
            &[SIGMA_RAD, SIGMA_RANGE_M, RANGE_SCALE_SIGMA],
        ),
        // `Paper` never gets here (refused with the kind).
        SensorKind::Position | SensorKind::Paper => (&[N_M, E_M, D_M], &[SIGMA_M]),
    }
}

/// One data row being read.
struct Row<'a> {
    record: &'a csv::ByteRecord,
    header: &'a Header,
    origin: &'a str,
    line: u64,
}

impl Row<'_> {
    fn error(&self, column: usize, reason: String) -> TrackCsvError {
        TrackCsvError::Field {
            origin: self.origin.to_owned(),
            line: self.line,
            column: INPUT_COLUMNS[column],
            reason,
        }
    }

    /// The field of `column`: `None` when the header lacks the column or
    /// the field is empty.
    fn text(&self, column: usize) -> Result<Option<&str>, TrackCsvError> {
        let Some(bytes) = self.header.field_of_column[column].and_then(|i| self.record.get(i))
        else {
            return Ok(None);
        };
        if bytes.is_empty() {
            return Ok(None);
        }
        std::str::from_utf8(bytes)
            .map(Some)
            .map_err(|_| self.error(column, "not UTF-8".to_owned()))
    }

    fn number(&self, column: usize) -> Result<Option<f64>, TrackCsvError> {
        let Some(text) = self.text(column)? else {
            return Ok(None);
        };
        match text.parse::<f64>() {
            Ok(value) if value.is_finite() => Ok(Some(value)),
            _ => Err(self.error(column, format!("{text:?} is not a finite number"))),
        }
    }

    /// The number of a column the row's kind needs.
    fn required(&self, column: usize, kind: SensorKind) -> Result<f64, TrackCsvError> {
        self.number(column)?.ok_or_else(|| {
            let what = if self.header.field_of_column[column].is_some() {
                "empty"
            } else {
                "no such column"
            };
            self.error(
                column,
                format!("{what}; {} {kind} row needs it", article(kind)),
            )
        })
    }

    /// A value for a message: as the file writes it (`1e200`, not 201
    /// digits).
    fn shown(&self, column: usize, value: f64) -> String {
        match self.text(column) {
            Ok(Some(text)) => text.to_owned(),
            _ => value.to_string(),
        }
    }

    /// A number within ±`limit` (`unit` for the message).
    fn within(
        &self,
        column: usize,
        value: f64,
        limit: f64,
        unit: &str,
    ) -> Result<f64, TrackCsvError> {
        if value.abs() > limit {
            return Err(self.error(
                column,
                format!("{} is outside ±{limit:e} {unit}", self.shown(column, value)),
            ));
        }
        Ok(value)
    }

    fn position(
        &self,
        columns: [usize; 3],
        kind: SensorKind,
    ) -> Result<Point3<f64>, TrackCsvError> {
        let mut p = [0.0; 3];
        for (value, column) in p.iter_mut().zip(columns) {
            *value = self.within(column, self.required(column, kind)?, MAX_POSITION_M, "m")?;
        }
        Ok(Point3::from(p))
    }

    /// An optional σ in [0, `max`].
    fn sigma(&self, column: usize, max: f64, unit: &str) -> Result<Option<f64>, TrackCsvError> {
        let Some(value) = self.number(column)? else {
            return Ok(None);
        };
        if !(0.0..=max).contains(&value) {
            return Err(self.error(
                column,
                format!(
                    "{} must be in [0, {max}]{}{unit}",
                    self.shown(column, value),
                    if unit.is_empty() { "" } else { " " }
                ),
            ));
        }
        Ok(Some(value))
    }

    /// An optional navigation accuracy category: an integer for which
    /// `bound` (the DO-260B table of `wellclear-sense`) has a value.
    fn category<T>(
        &self,
        column: usize,
        bound: fn(u8) -> Option<T>,
        valid: &str,
    ) -> Result<Option<(u8, T)>, TrackCsvError> {
        let Some(text) = self.text(column)? else {
            return Ok(None);
        };
        text.parse::<u8>()
            .ok()
            .and_then(|category| Some((category, bound(category)?)))
            .map(Some)
            .ok_or_else(|| self.error(column, format!("{text:?} must be {valid}")))
    }

    fn icao(&self) -> Result<Option<u32>, TrackCsvError> {
        let Some(text) = self.text(ICAO)? else {
            return Ok(None);
        };
        let digits = text
            .strip_prefix("0x")
            .or_else(|| text.strip_prefix("0X"))
            .unwrap_or(text);
        // `from_str_radix` takes a sign; an address has none.
        let parsed = (!digits.is_empty()
            && digits.len() <= 6
            && digits.bytes().all(|b| b.is_ascii_hexdigit()))
        .then(|| u32::from_str_radix(digits, 16).ok())
        .flatten();
        parsed.map(Some).ok_or_else(|| {
            self.error(
                ICAO,
                format!("{text:?} is not a 24-bit address in hexadecimal (like A1B2C3)"),
            )
        })
    }

    fn kind(&self) -> Result<SensorKind, TrackCsvError> {
        let text = self.text(KIND)?.unwrap_or_default();
        match text.parse::<SensorKind>() {
            Ok(kind) if kind != SensorKind::Paper => Ok(kind),
            _ => Err(self.error(
                KIND,
                format!("{text:?}: expected position, adsb, camera or radar"),
            )),
        }
    }

    fn measurement(&self) -> Result<Measurement, TrackCsvError> {
        let time_s = self
            .number(TIME_S)?
            .ok_or_else(|| self.error(TIME_S, "empty".to_owned()))?;
        let kind = self.kind()?;
        let (required, optional) = columns_of(kind);
        for column in 0..INPUT_COLUMNS.len() {
            if column == TIME_S
                || column == KIND
                || required.contains(&column)
                || optional.contains(&column)
            {
                continue;
            }
            if let Some(text) = self.text(column)? {
                return Err(self.error(
                    column,
                    format!("{text:?}: must be empty in {} {kind} row", article(kind)),
                ));
            }
        }
        let value = match kind {
            SensorKind::Adsb => self.adsb()?,
            SensorKind::Camera | SensorKind::Radar => self.angles(kind)?,
            SensorKind::Position | SensorKind::Paper => {
                let sigma_m = self
                    .sigma(SIGMA_M, MAX_SIGMA_M, "m")?
                    .unwrap_or(PositionSensor::default().sigma_m);
                MeasurementValue::Position {
                    position_ned_m: self.position([N_M, E_M, D_M], kind)?,
                    sigma_m: Vector3::repeat(sigma_m),
                }
            }
        };
        Ok(Measurement {
            time_s,
            sensor: sensor_index(kind).unwrap_or(0),
            value,
            truth_index: None,
        })
    }

    fn adsb(&self) -> Result<MeasurementValue, TrackCsvError> {
        let kind = SensorKind::Adsb;
        let position_ned_m = self.position([N_M, E_M, D_M], kind)?;
        let mut velocity = [0.0; 3];
        for (value, column) in velocity.iter_mut().zip([VN_MPS, VE_MPS, VD_MPS]) {
            *value = self.within(column, self.required(column, kind)?, MAX_SPEED_MPS, "m/s")?;
        }
        let defaults = AdsbSensor::default();
        let nacp = self.category(NACP, nacp_bound_m, "8, 9, 10 or 11")?;
        let nacv = self.category(NACV, nacv_bounds_mps, "1, 2, 3 or 4")?;
        let sigma_m = self.sigma(SIGMA_M, MAX_SIGMA_M, "m")?;
        if sigma_m.is_some() && nacp.is_some() {
            return Err(self.error(
                SIGMA_M,
                "given with nacp: give one of them (both set the position σ)".to_owned(),
            ));
        }
        let position_sigma_m = match sigma_m {
            Some(sigma_m) => Vector3::repeat(sigma_m),
            None => {
                // The defaults are valid categories (the sensor settings'
                // check); NaN would only show a broken default.
                let bound_m = nacp
                    .map(|(_, bound_m)| bound_m)
                    .or_else(|| nacp_bound_m(defaults.nacp))
                    .unwrap_or(f64::NAN);
                let horizontal = bound_m / HORIZONTAL_95_PERCENT_SIGMAS;
                Vector3::new(
                    horizontal,
                    horizontal,
                    ADSB_ALTITUDE_QUANTUM_M / 12f64.sqrt(),
                )
            }
        };
        let (horizontal_mps, vertical_mps) = nacv
            .map(|(_, bounds)| bounds)
            .or_else(|| nacv_bounds_mps(defaults.nacv))
            .unwrap_or((f64::NAN, f64::NAN));
        let horizontal = horizontal_mps / HORIZONTAL_95_PERCENT_SIGMAS;
        Ok(MeasurementValue::PositionVelocity {
            position_ned_m,
            position_sigma_m,
            velocity_ned_mps: Vector3::from(velocity),
            velocity_sigma_mps: Vector3::new(
                horizontal,
                horizontal,
                vertical_mps / VERTICAL_95_PERCENT_SIGMAS,
            ),
            icao: self.icao()?,
        })
    }

    fn angles(&self, kind: SensorKind) -> Result<MeasurementValue, TrackCsvError> {
        let own_position_ned_m = self.position([OWN_N_M, OWN_E_M, OWN_D_M], kind)?;
        let azimuth = self.required(AZIMUTH_RAD, kind)?;
        if azimuth.abs() > std::f64::consts::TAU {
            return Err(self.error(
                AZIMUTH_RAD,
                format!(
                    "{} is outside ±2π rad (degrees?)",
                    self.shown(AZIMUTH_RAD, azimuth)
                ),
            ));
        }
        let elevation_rad = self.required(ELEVATION_RAD, kind)?;
        if elevation_rad.abs() > std::f64::consts::FRAC_PI_2 {
            return Err(self.error(
                ELEVATION_RAD,
                format!(
                    "{} is outside ±π/2 rad (degrees?)",
                    self.shown(ELEVATION_RAD, elevation_rad)
                ),
            ));
        }
        let range_m = match kind {
            SensorKind::Radar => Some(self.required(RANGE_M, kind)?),
            _ => self.number(RANGE_M)?,
        };
        if let Some(range_m) = range_m
            && !(range_m > 0.0 && range_m <= MAX_RANGE_M)
        {
            return Err(self.error(
                RANGE_M,
                format!(
                    "{} must be in (0, {MAX_RANGE_M:e}] m",
                    self.shown(RANGE_M, range_m)
                ),
            ));
        }
        let sigma_range_m = self.sigma(SIGMA_RANGE_M, MAX_SIGMA_M, "m")?;
        if sigma_range_m.is_some() && range_m.is_none() {
            return Err(self.error(SIGMA_RANGE_M, "given without range_m".to_owned()));
        }
        let range_scale_sigma = self.sigma(RANGE_SCALE_SIGMA, MAX_RANGE_SCALE_SIGMA, "")?;
        if range_scale_sigma.is_some() && range_m.is_none() {
            return Err(self.error(RANGE_SCALE_SIGMA, "given without range_m".to_owned()));
        }
        let (default_sigma_rad, default_range_sigma_m, default_scale_sigma) =
            default_angle_sigmas(kind, range_m);
        let sigma_rad = self
            .sigma(SIGMA_RAD, MAX_SIGMA_RAD, "rad")?
            .unwrap_or(default_sigma_rad);
        Ok(MeasurementValue::Angles(Angles {
            own_position_ned_m,
            azimuth_rad: wrap_angle_rad(azimuth),
            elevation_rad,
            sigma_rad,
            range: range_m.map(|range_m| Range {
                range_m,
                sigma_m: sigma_range_m.unwrap_or(default_range_sigma_m),
                scale_sigma: range_scale_sigma.unwrap_or(default_scale_sigma),
            }),
        }))
    }
}

/// The σ of an angles row's columns left empty, by its sensor's defaults:
/// the angles' (rad), the range's (m) and the range's scale.
fn default_angle_sigmas(kind: SensorKind, range_m: Option<f64>) -> (f64, f64, f64) {
    if kind == SensorKind::Radar {
        let radar = RadarSensor::default();
        (
            radar.azimuth_sigma_deg.to_radians(),
            radar.range_sigma_m,
            0.0,
        )
    } else {
        // The camera's range comes from apparent size: its σ grows with
        // it. The log does not say the target's size: that of the camera
        // model's reference target.
        let camera = CameraSensor::default();
        (
            camera.sigma_rad,
            range_m.map_or(0.0, |range_m| {
                camera_size_range_sigma_m(&camera, range_m, REFERENCE_WINGSPAN_M)
            }),
            camera_range_bias_sigma(camera.size_prior_sigma),
        )
    }
}

/// "a" or "an", before the kind's name.
fn article(kind: SensorKind) -> &'static str {
    if kind == SensorKind::Adsb { "an" } else { "a" }
}

/// One output row: a track's state at a time.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TrackRow {
    /// The time of the state, s.
    pub time_s: f64,
    /// The track's identifier.
    pub track_id: u64,
    /// Whether the track is confirmed (else tentative).
    pub confirmed: bool,
    /// Position, NED, m.
    pub position_ned_m: [f64; 3],
    /// Velocity, NED, m/s.
    pub velocity_ned_mps: [f64; 3],
    /// √(trace/3) of the position covariance, m.
    pub position_sigma_m: f64,
    /// √(trace/3) of the velocity covariance, m/s.
    pub velocity_sigma_mps: f64,
    /// The ICAO address of the ADS-B reports the track holds, if any:
    /// written as six upper-case hexadecimal digits, as decoders print it.
    pub icao: Option<u32>,
}

impl TrackRow {
    /// The row of a state `(n, e, d, vn, ve, vd)` and its covariance, of a
    /// track holding the ICAO address `icao`.
    pub fn from_state(
        time_s: f64,
        track_id: u64,
        confirmed: bool,
        state: &Vector6<f64>,
        covariance: &Matrix6<f64>,
        icao: Option<u32>,
    ) -> Self {
        let block_sigma = |from: usize| {
            ((covariance[(from, from)]
                + covariance[(from + 1, from + 1)]
                + covariance[(from + 2, from + 2)])
                / 3.0)
                .max(0.0)
                .sqrt()
        };
        Self {
            time_s,
            track_id,
            confirmed,
            position_ned_m: [state[0], state[1], state[2]],
            velocity_ned_mps: [state[3], state[4], state[5]],
            position_sigma_m: block_sigma(0),
            velocity_sigma_mps: block_sigma(3),
            icao,
        }
    }

    /// Writes it as one CSV line of [`OUTPUT_HEADER`]'s columns.
    pub fn write<W: Write>(&self, out: &mut W) -> std::io::Result<()> {
        let [n, e, d] = self.position_ned_m;
        let [vn, ve, vd] = self.velocity_ned_mps;
        // `{}` of an `f64` is the shortest decimal that reads back to it.
        write!(
            out,
            "{},{},{},{n},{e},{d},{vn},{ve},{vd},{},{},",
            self.time_s,
            self.track_id,
            self.confirmed,
            self.position_sigma_m,
            self.velocity_sigma_mps
        )?;
        match self.icao {
            Some(icao) => writeln!(out, "{icao:06X}"),
            None => writeln!(out),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    const FULL: &str = "time_s,kind,n_m,e_m,d_m,vn_mps,ve_mps,vd_mps,nacp,nacv,icao,own_n_m,own_e_m,own_d_m,azimuth_rad,elevation_rad,range_m,sigma_m,sigma_rad,sigma_range_m";

    fn read(text: &str) -> Result<Vec<Measurement>, TrackCsvError> {
        read_measurements(text.as_bytes(), "t.csv")
    }

    fn error(text: &str) -> String {
        read(text).unwrap_err().to_string()
    }

    #[test]
    fn each_kind_with_its_defaults() {
        let input = format!(
            "{FULL}\n\
             0,position,1,2,3,,,,,,,,,,,,,,,\n\
             0.5,adsb,10,20,-30,1,2,3,,,A1B2C3,,,,,,,,,\n\
             1,camera,,,,,,,,,,100,200,-300,0.5,-0.25,,,,\n\
             1,camera,,,,,,,,,,100,200,-300,0.5,-0.25,2000,,,\n\
             1.5,radar,,,,,,,,,,100,200,-300,-0.5,0.25,1500,,,\n"
        );
        let m = read(&input).unwrap();
        assert_eq!(m.len(), 5);
        assert_eq!(
            m.iter().map(|m| m.sensor).collect::<Vec<_>>(),
            [0, 1, 2, 2, 3]
        );
        assert_eq!(
            m[0].value,
            MeasurementValue::Position {
                position_ned_m: Point3::new(1.0, 2.0, 3.0),
                sigma_m: Vector3::repeat(5.0),
            }
        );
        let MeasurementValue::PositionVelocity {
            position_ned_m,
            position_sigma_m,
            velocity_ned_mps,
            velocity_sigma_mps,
            icao,
        } = m[1].value
        else {
            panic!("{:?}", m[1]);
        };
        assert_eq!(m[1].time_s, 0.5);
        assert_eq!(position_ned_m, Point3::new(10.0, 20.0, -30.0));
        assert_eq!(velocity_ned_mps, Vector3::new(1.0, 2.0, 3.0));
        // NACp 9: 30 m; NACv 2: 3 m/s, 15 ft/s.
        assert_relative_eq!(position_sigma_m.x, 30.0 / 2.4477);
        assert_relative_eq!(position_sigma_m.y, 30.0 / 2.4477);
        assert_relative_eq!(position_sigma_m.z, 7.62 / 12f64.sqrt());
        assert_relative_eq!(velocity_sigma_mps.x, 3.0 / 2.4477);
        assert_relative_eq!(velocity_sigma_mps.z, 4.572 / 1.96);
        assert_eq!(icao, Some(0xA1B2C3));
        let MeasurementValue::Angles(camera) = m[2].value else {
            panic!("{:?}", m[2]);
        };
        assert_eq!(camera.own_position_ned_m, Point3::new(100.0, 200.0, -300.0));
        assert_eq!((camera.azimuth_rad, camera.elevation_rad), (0.5, -0.25));
        assert_eq!(camera.sigma_rad, 0.5e-3);
        assert_eq!(camera.range, None);
        let MeasurementValue::Angles(camera) = m[3].value else {
            panic!("{:?}", m[3]);
        };
        // Per frame 0.5 mrad · 2000² / 10 m; the 20 % prior as a bias.
        let range = camera.range.unwrap();
        assert_relative_eq!(range.sigma_m, 200.0);
        assert_eq!(range.scale_sigma, camera_range_bias_sigma(0.2));
        let MeasurementValue::Angles(radar) = m[4].value else {
            panic!("{:?}", m[4]);
        };
        assert_relative_eq!(radar.sigma_rad, 1f64.to_radians());
        assert_eq!(radar.range, Some(Range::unbiased(1500.0, 5.0)));
    }

    #[test]
    fn range_scale_sigma_replaces_the_default_bias() {
        let input = "time_s,kind,own_n_m,own_e_m,own_d_m,azimuth_rad,elevation_rad,range_m,range_scale_sigma\n\
             0,camera,0,0,0,0.1,0,900,0\n\
             0,radar,0,0,0,0.1,0,900,0.05\n";
        let m = read(input).unwrap();
        let scales: Vec<f64> = m
            .iter()
            .map(|m| match m.value {
                MeasurementValue::Angles(a) => a.range.unwrap().scale_sigma,
                _ => panic!("{m:?}"),
            })
            .collect();
        assert_eq!(scales, [0.0, 0.05]);
    }

    #[test]
    fn overrides_of_sigma_and_nac() {
        let input = format!(
            "{FULL}\n\
             0,position,1,2,3,,,,,,,,,,,,,0,,\n\
             0,adsb,1,2,3,0,0,0,11,4,0x00ab,,,,,,,,,\n\
             0,adsb,1,2,3,0,0,0,,,,,,,,,,7,,\n\
             0,camera,,,,,,,,,,0,0,0,4,0,100,,0.01,3\n\
             0,radar,,,,,,,,,,0,0,0,-4,0,100,,0.02,1\n"
        );
        let m = read(&input).unwrap();
        assert!(
            matches!(m[0].value, MeasurementValue::Position { sigma_m, .. } if sigma_m == Vector3::zeros())
        );
        let MeasurementValue::PositionVelocity {
            position_sigma_m,
            velocity_sigma_mps,
            icao,
            ..
        } = m[1].value
        else {
            panic!();
        };
        assert_relative_eq!(position_sigma_m.x, 3.0 / 2.4477);
        assert_relative_eq!(velocity_sigma_mps.y, 0.3 / 2.4477);
        assert_relative_eq!(velocity_sigma_mps.z, 0.4572 / 1.96);
        assert_eq!(icao, Some(0xAB));
        assert!(
            matches!(m[2].value, MeasurementValue::PositionVelocity { position_sigma_m, .. } if position_sigma_m == Vector3::repeat(7.0))
        );
        let MeasurementValue::Angles(camera) = m[3].value else {
            panic!();
        };
        // 4 rad wraps to 4 − 2π.
        assert_relative_eq!(camera.azimuth_rad, 4.0 - std::f64::consts::TAU);
        assert_eq!(camera.sigma_rad, 0.01);
        assert_eq!(camera.range.unwrap().sigma_m, 3.0);
        let MeasurementValue::Angles(radar) = m[4].value else {
            panic!();
        };
        assert_relative_eq!(radar.azimuth_rad, std::f64::consts::TAU - 4.0);
        assert_eq!((radar.sigma_rad, radar.range.unwrap().sigma_m), (0.02, 1.0));
    }

    #[test]
    fn columns_in_any_order_and_only_those_needed() {
        let a = read("time_s,kind,n_m,e_m,d_m\n2,position,1,2,3\n").unwrap();
        let b = read("d_m,kind,e_m,time_s,n_m\n3,position,2,2,1\n").unwrap();
        assert_eq!(a, b);
        // A BOM, CRLF, blank lines, quotes and spaces.
        let c = read("\u{feff}\"time_s\",kind,n_m,e_m,d_m\r\n\r\n 2 , position ,\"1\",2,3\r\n\n")
            .unwrap();
        assert_eq!(a, c);
        assert!(read("time_s,kind\n").unwrap().is_empty());
    }

    #[test]
    fn bad_headers() {
        for (input, expected) in [
            (
                "time_s,kind,speed\n",
                "t.csv: line 1: unknown column \"speed\" (expected: time_s,kind,",
            ),
            ("time_s,n_m\n", "t.csv: line 1: missing column \"kind\""),
            ("", "t.csv: line 1: missing column \"time_s\""),
            (
                "\n\ntime_s,kind,kind\n",
                "t.csv: line 3: column \"kind\" appears twice",
            ),
        ] {
            let e = error(input);
            assert!(e.starts_with(expected), "{e} is not {expected}");
        }
    }

    #[test]
    fn bad_rows_name_their_line_and_column() {
        let p = "time_s,kind,n_m,e_m,d_m,vn_mps,ve_mps,vd_mps,sigma_m";
        let ok = "0,position,1,2,3,,,,";
        for (body, expected) in [
            (
                "x,position,1,2,3,,,,",
                "line 2: time_s: \"x\" is not a finite number",
            ),
            (",position,1,2,3,,,,", "line 2: time_s: empty"),
            (
                "0,lidar,1,2,3,,,,",
                "line 2: kind: \"lidar\": expected position, adsb, camera or radar",
            ),
            ("0,paper,1,2,3,,,,", "line 2: kind: \"paper\": expected"),
            ("0,,1,2,3,,,,", "line 2: kind: \"\": expected"),
            (
                "0,position,1,,3,,,,",
                "line 2: e_m: empty; a position row needs it",
            ),
            (
                "0,position,1,2,NaN,,,,",
                "line 2: d_m: \"NaN\" is not a finite number",
            ),
            (
                "0,position,1,2,inf,,,,",
                "line 2: d_m: \"inf\" is not a finite number",
            ),
            (
                "0,position,1e8,2,3,,,,",
                "line 2: n_m: 1e8 is outside ±1e7 m",
            ),
            (
                "0,position,1,2,3,4,,,",
                "line 2: vn_mps: \"4\": must be empty in a position row",
            ),
            (
                "0,position,1,2,3,,,,-1",
                "line 2: sigma_m: -1 must be in [0, 10000] m",
            ),
            (
                "0,adsb,1,2,3,4,5,",
                "line 2: 8 fields, expected 9 (as the header)",
            ),
            (
                "0,adsb,1,2,3,4,5,,",
                "line 2: vd_mps: empty; an adsb row needs it",
            ),
            (
                "0,adsb,1,2,3,4,5,2e4,",
                "line 2: vd_mps: 2e4 is outside ±1e4 m/s",
            ),
            (
                "0,camera,1,2,3,,,,",
                "line 2: n_m: \"1\": must be empty in a camera row",
            ),
            (
                "0,camera,,,,,,,",
                "line 2: own_n_m: no such column; a camera row needs it",
            ),
            (
                &format!("{ok}\n\n\"two\nlines\",position,1,2,3,,,,"),
                "line 4: time_s: \"two\\nlines\" is not a finite number",
            ),
            (
                &format!("{ok}\r\n\r\n\r\n5,position,1,2,3,,,,x"),
                "line 5: sigma_m: \"x\" is not a finite number",
            ),
            (
                &format!("20,position,1,2,3,,,,\n{ok}"),
                "line 3: time_s: 0 s is more than 10 s before line 2's 20 s",
            ),
        ] {
            let e = error(&format!("{p}\n{body}\n"));
            assert!(e.starts_with("t.csv: "), "{e}");
            assert!(e.contains(expected), "{e} lacks {expected}");
            assert_eq!(e.lines().count(), 1, "{e}");
        }
        // Late by up to 10 s: accepted.
        assert_eq!(
            read(&format!(
                "{p}\n20,position,1,2,3,,,,\n10,position,1,2,3,,,,\n"
            ))
            .unwrap()
            .len(),
            2
        );
    }

    #[test]
    fn bad_fields_of_each_kind() {
        let row = |fields: &[(usize, &str)]| {
            let mut values = vec![""; INPUT_COLUMNS.len()];
            for (column, value) in fields {
                values[*column] = value;
            }
            error(&format!(
                "{}\n{}\n",
                INPUT_COLUMNS.join(","),
                values.join(",")
            ))
        };
        let camera = [
            (TIME_S, "1"),
            (KIND, "camera"),
            (OWN_N_M, "0"),
            (OWN_E_M, "0"),
            (OWN_D_M, "0"),
            (AZIMUTH_RAD, "0.1"),
            (ELEVATION_RAD, "0.1"),
        ];
        let with = |base: &[(usize, &str)], extra: &[(usize, &str)]| {
            let mut all = base.to_vec();
            for (column, value) in extra {
                all.retain(|(c, _)| c != column);
                all.push((*column, value));
            }
            row(&all)
        };
        let adsb = [
            (TIME_S, "1"),
            (KIND, "adsb"),
            (N_M, "0"),
            (E_M, "0"),
            (D_M, "0"),
            (VN_MPS, "0"),
            (VE_MPS, "0"),
            (VD_MPS, "0"),
        ];
        for (e, expected) in [
            (
                with(&camera, &[(AZIMUTH_RAD, "45")]),
                "line 2: azimuth_rad: 45 is outside ±2π rad (degrees?)",
            ),
            (
                with(&camera, &[(ELEVATION_RAD, "-1.6")]),
                "line 2: elevation_rad: -1.6 is outside ±π/2 rad",
            ),
            (
                with(&camera, &[(RANGE_M, "0")]),
                "line 2: range_m: 0 must be in (0, 1e6] m",
            ),
            (
                with(&camera, &[(SIGMA_RANGE_M, "3")]),
                "line 2: sigma_range_m: given without range_m",
            ),
            (
                with(&camera, &[(RANGE_SCALE_SIGMA, "0.2")]),
                "line 2: range_scale_sigma: given without range_m",
            ),
            (
                with(&camera, &[(RANGE_M, "900"), (RANGE_SCALE_SIGMA, "11")]),
                "line 2: range_scale_sigma: 11 must be in [0, 10]",
            ),
            (
                with(&camera, &[(SIGMA_RAD, "2")]),
                "line 2: sigma_rad: 2 must be in [0, 1] rad",
            ),
            (
                with(&camera, &[(ICAO, "ABC")]),
                "line 2: icao: \"ABC\": must be empty in a camera row",
            ),
            (
                with(&camera, &[(KIND, "radar")]),
                "line 2: range_m: empty; a radar row needs it",
            ),
            (
                with(&adsb, &[(NACP, "7")]),
                "line 2: nacp: \"7\" must be 8, 9, 10 or 11",
            ),
            (
                with(&adsb, &[(NACP, "9.0")]),
                "line 2: nacp: \"9.0\" must be 8, 9, 10 or 11",
            ),
            (
                with(&adsb, &[(NACV, "5")]),
                "line 2: nacv: \"5\" must be 1, 2, 3 or 4",
            ),
            (
                with(&adsb, &[(NACP, "9"), (SIGMA_M, "3")]),
                "line 2: sigma_m: given with nacp",
            ),
            (
                with(&adsb, &[(ICAO, "1000000")]),
                "line 2: icao: \"1000000\" is not a 24-bit address in hexadecimal",
            ),
            (with(&adsb, &[(ICAO, "+1")]), "line 2: icao: \"+1\" is not"),
            (with(&adsb, &[(ICAO, "0x")]), "line 2: icao: \"0x\" is not"),
            (with(&adsb, &[(ICAO, "G1")]), "line 2: icao: \"G1\" is not"),
            (
                with(&adsb, &[(AZIMUTH_RAD, "1")]),
                "line 2: azimuth_rad: \"1\": must be empty in an adsb row",
            ),
        ] {
            assert!(e.contains(expected), "{e} lacks {expected}");
        }
    }

    #[test]
    fn icao_addresses_in_hexadecimal() {
        for (text, value) in [
            ("A1B2C3", 0xA1B2C3),
            ("a1b2c3", 0xA1B2C3),
            ("0XFFFFFF", 0xFF_FFFF),
            ("0x0", 0),
            ("12", 0x12),
        ] {
            let input = format!(
                "time_s,kind,n_m,e_m,d_m,vn_mps,ve_mps,vd_mps,icao\n0,adsb,0,0,0,0,0,0,{text}\n"
            );
            let m = read(&input).unwrap();
            assert!(
                matches!(m[0].value, MeasurementValue::PositionVelocity { icao: Some(v), .. } if v == value),
                "{text}"
            );
        }
    }

    #[test]
    fn not_utf8_is_named() {
        let mut input = b"time_s,kind,n_m,e_m,d_m\n0,position,1,2,".to_vec();
        input.extend_from_slice(b"\xff\n");
        let e = read_measurements(input.as_slice(), "t.csv").unwrap_err();
        assert_eq!(e.to_string(), "t.csv: line 2: d_m: not UTF-8");
    }

    #[test]
    fn scans_are_runs_of_one_time_and_sensor() {
        let m = read(
            "time_s,kind,n_m,e_m,d_m,vn_mps,ve_mps,vd_mps\n\
             0,position,1,0,0,,,\n0,position,2,0,0,,,\n0,adsb,1,0,0,0,0,0\n\
             1,position,1,0,0,,,\n0,adsb,1,0,0,0,0,0\n0,adsb,1,0,0,0,0,0\n",
        )
        .unwrap();
        let lengths: Vec<usize> = scans(&m).map(<[Measurement]>::len).collect();
        assert_eq!(lengths, [2, 1, 1, 2]);
    }

    #[test]
    fn rows_round_trip_and_sigma_is_the_rms_of_the_block() {
        let state = Vector6::new(1.5, -2.0, 0.1 + 0.2, 3.0, 4.0, -0.0);
        let covariance = Matrix6::from_diagonal(&Vector6::new(1.0, 4.0, 7.0, 0.5, 0.5, 2.0));
        let row = TrackRow::from_state(2.5, 7, true, &state, &covariance, None);
        assert_relative_eq!(row.position_sigma_m, 2.0);
        assert_relative_eq!(row.velocity_sigma_mps, 1.0);
        let mut out = Vec::new();
        row.write(&mut out).unwrap();
        let line = String::from_utf8(out).unwrap();
        assert_eq!(line, "2.5,7,true,1.5,-2,0.30000000000000004,3,4,-0,2,1,\n");
        // An address prints as decoders print it, zero-padded to six digits.
        let mut out = Vec::new();
        TrackRow::from_state(2.5, 7, true, &state, &covariance, Some(0xAB12))
            .write(&mut out)
            .unwrap();
        assert!(String::from_utf8(out).unwrap().ends_with(",00AB12\n"));
        assert_eq!(line.split(',').count(), OUTPUT_HEADER.split(',').count());
        let back: Vec<f64> = line
            .trim()
            .split(',')
            .skip(3)
            .take(8)
            .map(|f| f.parse().unwrap())
            .collect();
        assert_eq!(back[2], 0.1 + 0.2);
    }
}
