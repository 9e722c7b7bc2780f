//! Intruder detections from an external tracker (the paper's PCAS-like
//! camera pipeline), as JSON datagrams on a UDP port, in place of a
//! camera's sensor model (`wellclear airsim --detections udp:PORT`).
//!
//! # The datagram
//!
//! One detection per datagram, a JSON object of numbers, at most
//! [`MAX_DATAGRAM_BYTES`]:
//!
//! ```json
//! {"time_s": 12.345, "azimuth_rad": 0.12, "elevation_rad": -0.03, "range_m": 850.0}
//! ```
//!
//! - `time_s`: when the image was taken, on **AirSim's clock** in seconds
//!   (the `timestamp` of `getMultirotorState` and of `simGetImages`'
//!   responses, ns, divided by 10⁹): the clock a pipeline reading AirSim's
//!   images has. In lockstep it moves only with the bridge's steps. The
//!   run's time (trajectory.csv's `t`) is AirSim's clock less its value at
//!   the run's start ([`DetectionReport::clock_origin_s`]).
//! - `azimuth_rad`, `elevation_rad`: the line of sight from the ownship to
//!   the intruder in the **world's local NED axes** (not the body's):
//!   azimuth from north towards east in [−π, π], elevation above the
//!   horizontal in [−π/2, π/2], exactly [`wellclear_sense::Angles`] and
//!   the built-in camera's ([`wellclear_sense::measurement::azimuth_elevation`]
//!   of target − own). A pipeline that measures in the camera's frame
//!   rotates by the vehicle's attitude first.
//! - `range_m` (optional, > 0): a range estimate (e.g. from the apparent
//!   size).
//!
//! Every other key, a missing one, a value that is not a number, a
//! non-finite value (`NaN`, `Infinity`, `null`, a number beyond f64),
//! an angle out of range, a range ≤ 0, a time more than
//! [`FUTURE_TOLERANCE_S`] after AirSim's latest time, more than
//! [`MAX_AGE_S`] before it or before the run's start, bytes that are not a JSON object, and a
//! datagram longer than [`MAX_DATAGRAM_BYTES`] are rejected and counted
//! by [`Rejection`]; nothing a datagram holds can stop the run.
//!
//! # Into the tracker
//!
//! The socket is drained without blocking after every guidance step (at
//! most [`MAX_DATAGRAMS_PER_DRAIN`] datagrams; the rest wait for the next
//! step). At each frame of the camera they replace (its `rate_hz`), the
//! detections received since are handed to the tracker as that camera's
//! scan, each an [`Angles`] measurement exactly as the built-in camera
//! makes: σ of each angle the camera's `sigma_rad`; the range, if sent and
//! the camera has `range_from_size`, with the size model's per-frame σ at
//! the camera's [`REFERENCE_WINGSPAN_M`] and its class-prior bias
//! ([`camera_size_range_sigma_m`], [`camera_range_bias_sigma`]); the
//! ownship's position at the detection's time, interpolated between the
//! states AirSim reported. A frame takes at most [`MAX_PENDING_DETECTIONS`]
//! detections (the rest are `excess`).

use std::collections::VecDeque;
use std::net::{SocketAddr, ToSocketAddrs, UdpSocket};
use std::sync::{Arc, Mutex, MutexGuard, PoisonError};

use nalgebra::Point3;
use wellclear_core::OwnshipState;
use wellclear_core::enum_map::EnumMap;
use wellclear_core::named::{Named, ParseNameError};
use wellclear_sense::config::{CameraSensor, REFERENCE_WINGSPAN_M};
use wellclear_sense::measurement::line_of_sight;
use wellclear_sense::sensors::{camera_range_bias_sigma, camera_size_range_sigma_m};
use wellclear_sense::{Angles, FrameSensor, Measurement, MeasurementValue, Range, TargetTruth};

/// The longest datagram accepted, bytes (1 KiB: a detection takes ~100).
pub const MAX_DATAGRAM_BYTES: usize = 1024;

/// How long before AirSim's latest time a detection may have been taken, s.
pub const MAX_AGE_S: f64 = 1.0;

/// How far after AirSim's latest time a detection may be stamped, s: the
/// rounding of a clock of 10⁹ s in f64, not a real lead.
pub const FUTURE_TOLERANCE_S: f64 = 1e-3;

/// Datagrams read per drain at most; more wait in the socket.
pub const MAX_DATAGRAMS_PER_DRAIN: usize = 4096;

/// Detections waiting for one camera frame at most; more are `excess`.
pub const MAX_PENDING_DETECTIONS: usize = 64;

/// The port of `udp:PORT` is bound on this host.
pub const DEFAULT_DETECTION_HOST: &str = "127.0.0.1";

/// A detection whose line of sight is within this angle of an obstacle's
/// true one is counted as that obstacle's in the summary's statistics, rad
/// (bookkeeping only: the tracker never reads it).
pub const ATTRIBUTION_GATE_RAD: f64 = 0.05;

/// Why a datagram was not used.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Rejection {
    /// Longer than [`MAX_DATAGRAM_BYTES`].
    Oversize,
    /// Not UTF-8 JSON, or not an object.
    Malformed,
    /// A key other than the four.
    UnknownField,
    /// `time_s`, `azimuth_rad` or `elevation_rad` missing.
    MissingField,
    /// A value that is not a number (a string, a boolean, …).
    NotANumber,
    /// `NaN`, an infinity, `null`, or a number beyond f64.
    NotFinite,
    /// Azimuth outside [−π, π] or elevation outside [−π/2, π/2].
    AngleOutOfRange,
    /// `range_m` ≤ 0.
    RangeNotPositive,
    /// Stamped after AirSim's latest time (by more than
    /// [`FUTURE_TOLERANCE_S`]).
    Future,
    /// Stamped more than [`MAX_AGE_S`] before AirSim's latest time, or
    /// before the run's start (the take-off and run-up, whose ownship
    /// positions the bridge does not know).
    Stale,
    /// More than [`MAX_PENDING_DETECTIONS`] for one camera frame.
    Excess,
    /// The socket answered an error instead of a datagram.
    ReceiveError,
}

/// The names in the summary.
impl Named for Rejection {
    const KIND: &'static str = "detection rejection";
    const ALL: &'static [Self] = &[
        Self::Oversize,
        Self::Malformed,
        Self::UnknownField,
        Self::MissingField,
        Self::NotANumber,
        Self::NotFinite,
        Self::AngleOutOfRange,
        Self::RangeNotPositive,
        Self::Future,
        Self::Stale,
        Self::Excess,
        Self::ReceiveError,
    ];

    fn name(self) -> &'static str {
        match self {
            Self::Oversize => "oversize",
            Self::Malformed => "malformed",
            Self::UnknownField => "unknown-field",
            Self::MissingField => "missing-field",
            Self::NotANumber => "not-a-number",
            Self::NotFinite => "not-finite",
            Self::AngleOutOfRange => "angle-out-of-range",
            Self::RangeNotPositive => "range-not-positive",
            Self::Future => "future",
            Self::Stale => "stale",
            Self::Excess => "excess",
            Self::ReceiveError => "receive-error",
        }
    }

    fn index(self) -> usize {
        self as usize
    }
}

impl std::fmt::Display for Rejection {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for Rejection {
    type Err = ParseNameError;

    fn from_str(text: &str) -> Result<Self, Self::Err> {
        Self::from_name(text)
    }
}

/// A count per [`Rejection`].
pub type PerRejection<T> = EnumMap<Rejection, T, 12>;

/// What came in over a run.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct DetectionCounts {
    /// Datagrams read (and receive errors).
    pub received: u64,
    /// Detections handed to the tracker.
    pub accepted: u64,
    /// Detections checked but not yet handed to the tracker (at a run's
    /// end: those after the camera's last frame).
    pub pending: u64,
    /// The others, by why.
    pub rejected: PerRejection<u64>,
}

impl DetectionCounts {
    /// Every datagram rejected.
    pub fn rejected_total(&self) -> u64 {
        self.rejected.values().iter().sum()
    }
}

/// One detection as sent: on AirSim's clock, world NED angles.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Detection {
    /// When it was taken, AirSim's clock, s.
    pub time_s: f64,
    /// Azimuth from north towards east, rad, in [−π, π].
    pub azimuth_rad: f64,
    /// Elevation above the horizontal, rad, in [−π/2, π/2].
    pub elevation_rad: f64,
    /// Range, m (> 0), if sent.
    pub range_m: Option<f64>,
}

/// Reads one datagram's content (everything but its time, which
/// [`check_time`] judges against AirSim's clock).
///
/// ```
/// use wellclear_airsim::bridge::{Rejection, parse_datagram};
/// let d = parse_datagram(br#"{"time_s": 3.5, "azimuth_rad": 0.1, "elevation_rad": 0}"#).unwrap();
/// assert_eq!((d.time_s, d.range_m), (3.5, None));
/// assert_eq!(parse_datagram(b"{}"), Err(Rejection::MissingField));
/// ```
///
/// # Errors
/// Why it is not a detection.
pub fn parse_datagram(bytes: &[u8]) -> Result<Detection, Rejection> {
    if bytes.len() > MAX_DATAGRAM_BYTES {
        return Err(Rejection::Oversize);
    }
    let text = std::str::from_utf8(bytes).map_err(|_| Rejection::Malformed)?;
    let object = parse_object(text)?;
    let mut values = [None; 4];
    for (key, value) in &object {
        let slot = FIELDS
            .iter()
            .position(|f| f == key)
            .ok_or(Rejection::UnknownField)?;
        values[slot] = Some(number(value)?);
    }
    let [
        Some(time_s),
        Some(azimuth_rad),
        Some(elevation_rad),
        range_m,
    ] = values
    else {
        return Err(Rejection::MissingField);
    };
    if !(azimuth_rad.abs() <= std::f64::consts::PI
        && elevation_rad.abs() <= std::f64::consts::FRAC_PI_2)
    {
        return Err(Rejection::AngleOutOfRange);
    }
    if range_m.is_some_and(|r| !(r > 0.0)) {
        return Err(Rejection::RangeNotPositive);
    }
    Ok(Detection {
        time_s,
        // Angles' azimuth is in (−π, π].
        azimuth_rad: if azimuth_rad == -std::f64::consts::PI {
            std::f64::consts::PI
        } else {
            azimuth_rad
        },
        elevation_rad,
        range_m,
    })
}

/// The keys, in [`Detection`]'s order.
const FIELDS: [&str; 4] = ["time_s", "azimuth_rad", "elevation_rad", "range_m"];

/// A JSON object; Python's `NaN`, `Infinity` and `-Infinity` (what
/// `json.dumps` writes for them) read as `null`, a non-finite value.
fn parse_object(text: &str) -> Result<serde_json::Map<String, serde_json::Value>, Rejection> {
    let parsed = serde_json::from_str::<serde_json::Value>(text).or_else(|e| {
        if e.to_string().starts_with("number out of range") {
            return Err(Rejection::NotFinite);
        }
        let nulled = text
            .replace("-Infinity", "null")
            .replace("Infinity", "null")
            .replace("NaN", "null");
        if nulled == text {
            return Err(Rejection::Malformed);
        }
        serde_json::from_str(&nulled).map_err(|_| Rejection::Malformed)
    })?;
    match parsed {
        serde_json::Value::Object(object) => Ok(object),
        _ => Err(Rejection::Malformed),
    }
}

/// A value as a finite number.
fn number(value: &serde_json::Value) -> Result<f64, Rejection> {
    match value {
        serde_json::Value::Null => Err(Rejection::NotFinite),
        serde_json::Value::Number(n) => n
            .as_f64()
            .filter(|x| x.is_finite())
            .ok_or(Rejection::NotFinite),
        _ => Err(Rejection::NotANumber),
    }
}

/// Whether a detection stamped `time_s` may be used when AirSim's clock
/// reads `now_s` (both AirSim's clock, s).
///
/// # Errors
/// [`Rejection::Future`] or [`Rejection::Stale`].
pub fn check_time(time_s: f64, now_s: f64) -> Result<(), Rejection> {
    if time_s > now_s + FUTURE_TOLERANCE_S {
        Err(Rejection::Future)
    } else if time_s < now_s - MAX_AGE_S {
        Err(Rejection::Stale)
    } else {
        Ok(())
    }
}

/// Where detections are listened for: `udp:PORT` (on
/// [`DEFAULT_DETECTION_HOST`]) or `udp:HOST:PORT` (`HOST` a name, an IPv4
/// address or `[IPv6]`).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct DetectionAddress {
    /// The host to bind.
    pub host: String,
    /// The port (0: any free one).
    pub port: u16,
}

/// Why `--detections` could not be used.
#[derive(Debug, thiserror::Error)]
pub enum DetectionError {
    /// Not `udp:PORT` or `udp:HOST:PORT`.
    #[error("{0:?}: expected udp:PORT or udp:HOST:PORT (e.g. udp:5600)")]
    Address(String),
    /// The socket could not be bound.
    #[error("udp:{address}: cannot listen: {source}")]
    Bind {
        /// The address asked for.
        address: String,
        /// The socket's error.
        source: std::io::Error,
    },
}

impl std::str::FromStr for DetectionAddress {
    type Err = DetectionError;

    fn from_str(text: &str) -> Result<Self, Self::Err> {
        let bad = || DetectionError::Address(text.to_owned());
        let rest = text.strip_prefix("udp:").ok_or_else(bad)?;
        let (host, port) = match rest.rsplit_once(':') {
            Some((host, port)) => {
                let host = host
                    .strip_prefix('[')
                    .and_then(|h| h.strip_suffix(']'))
                    .unwrap_or(host);
                (host, port)
            }
            None => (DEFAULT_DETECTION_HOST, rest),
        };
        let valid_host = !host.is_empty() && !host.contains(['[', ']']);
        let numeric = !port.is_empty() && port.bytes().all(|b| b.is_ascii_digit());
        match port.parse::<u16>() {
            Ok(port) if valid_host && numeric => Ok(Self {
                host: host.to_owned(),
                port,
            }),
            _ => Err(bad()),
        }
    }
}

impl std::fmt::Display for DetectionAddress {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        if self.host.contains(':') {
            write!(f, "udp:[{}]:{}", self.host, self.port)
        } else {
            write!(f, "udp:{}:{}", self.host, self.port)
        }
    }
}

/// What the detections of a run came to.
#[derive(Clone, Debug, PartialEq)]
pub struct DetectionReport {
    /// Where they were listened for (the bound address).
    pub address: String,
    /// AirSim's clock at the run's start, s: a detection's run time is its
    /// `time_s` less this (`None`: the run never started).
    pub clock_origin_s: Option<f64>,
    /// The counts.
    pub counts: DetectionCounts,
}

/// What the receiver (drained by the flight) and the sensor (read by the
/// tracker at the camera's frames) share.
#[derive(Debug, Default)]
struct Inbox {
    /// Checked detections not yet handed to the tracker.
    pending: Vec<Detection>,
    counts: DetectionCounts,
    /// AirSim's clock at the run's start, s.
    origin_s: Option<f64>,
    /// The ownship's positions (scenario NED, m) on AirSim's clock (s),
    /// oldest first, over the last [`MAX_AGE_S`] and a little more.
    history: VecDeque<(f64, Point3<f64>)>,
}

fn lock(inbox: &Mutex<Inbox>) -> MutexGuard<'_, Inbox> {
    // Nothing holding the lock can panic half-way through a change that
    // matters: counts and queues stay usable.
    inbox.lock().unwrap_or_else(PoisonError::into_inner)
}

/// The socket the detections come in on.
#[derive(Debug)]
pub struct DetectionReceiver {
    socket: UdpSocket,
    address: SocketAddr,
    inbox: Arc<Mutex<Inbox>>,
    buffer: Vec<u8>,
}

impl DetectionReceiver {
    /// Listens on `address`, without blocking.
    ///
    /// # Errors
    /// The bind's (a host that does not resolve, a port in use).
    pub fn bind(address: &DetectionAddress) -> Result<Self, DetectionError> {
        let failed = |source| DetectionError::Bind {
            address: format!("{}:{}", address.host, address.port),
            source,
        };
        let mut candidates = (address.host.as_str(), address.port)
            .to_socket_addrs()
            .map_err(failed)?;
        let target = candidates.next().ok_or_else(|| {
            failed(std::io::Error::new(
                std::io::ErrorKind::NotFound,
                "the host has no address",
            ))
        })?;
        let socket = UdpSocket::bind(target).map_err(failed)?;
        socket.set_nonblocking(true).map_err(failed)?;
        let address = socket.local_addr().map_err(failed)?;
        Ok(Self {
            socket,
            address,
            inbox: Arc::default(),
            // One byte more than the limit: a longer datagram fills it.
            buffer: vec![0; MAX_DATAGRAM_BYTES + 1],
        })
    }

    /// The address it listens on.
    pub fn local_addr(&self) -> SocketAddr {
        self.address
    }

    /// The sensor that hands the detections to the tracker as the frames
    /// of `camera` (its σ and whether it ranges).
    pub fn sensor(&self, camera: &CameraSensor) -> DetectionSensor {
        DetectionSensor {
            inbox: Arc::clone(&self.inbox),
            sigma_rad: camera.sigma_rad,
            range: camera.range_from_size.then_some(*camera),
            range_bias_sigma: camera_range_bias_sigma(camera.size_prior_sigma),
        }
    }

    /// The run starts: AirSim's clock reads `now_s`, the ownship is at
    /// `own_position_ned_m` (scenario NED).
    pub fn start(&mut self, now_s: f64, own_position_ned_m: Point3<f64>) {
        lock(&self.inbox).origin_s = Some(now_s);
        self.drain(now_s, own_position_ned_m);
    }

    /// After a step: AirSim's clock reads `now_s` and the ownship is at
    /// `own_position_ned_m`; reads every datagram waiting (at most
    /// [`MAX_DATAGRAMS_PER_DRAIN`]) without blocking.
    pub fn drain(&mut self, now_s: f64, own_position_ned_m: Point3<f64>) {
        let mut inbox = lock(&self.inbox);
        inbox.remember(now_s, own_position_ned_m);
        // Before the run's start the bridge knows no ownship position.
        let earliest_s = inbox.origin_s.unwrap_or(f64::NEG_INFINITY);
        for _ in 0..MAX_DATAGRAMS_PER_DRAIN {
            let verdict = match self.socket.recv_from(&mut self.buffer) {
                Ok((length, _)) => self
                    .buffer
                    .get(..length)
                    .map_or(Err(Rejection::Oversize), parse_datagram)
                    .and_then(|d| check_time(d.time_s, now_s).map(|()| d))
                    .and_then(|d| {
                        if d.time_s < earliest_s {
                            Err(Rejection::Stale)
                        } else {
                            Ok(d)
                        }
                    }),
                Err(e) if e.kind() == std::io::ErrorKind::WouldBlock => break,
                Err(_) => Err(Rejection::ReceiveError),
            };
            inbox.counts.received += 1;
            match verdict {
                Ok(_) if inbox.pending.len() >= MAX_PENDING_DETECTIONS => {
                    inbox.counts.rejected[Rejection::Excess] += 1;
                }
                Ok(detection) => inbox.pending.push(detection),
                Err(why) => inbox.counts.rejected[why] += 1,
            }
        }
    }

    /// What came in so far.
    pub fn report(&self) -> DetectionReport {
        let inbox = lock(&self.inbox);
        DetectionReport {
            address: format!("udp:{}", self.address),
            clock_origin_s: inbox.origin_s,
            counts: DetectionCounts {
                pending: inbox.pending.len() as u64,
                ..inbox.counts.clone()
            },
        }
    }
}

impl Inbox {
    /// Keeps the ownship's position at `time_s` (AirSim's clock).
    fn remember(&mut self, time_s: f64, position_ned_m: Point3<f64>) {
        if self.history.back().is_some_and(|(t, _)| *t >= time_s) {
            return;
        }
        self.history.push_back((time_s, position_ned_m));
        while self
            .history
            .get(1)
            .is_some_and(|(t, _)| *t < time_s - 2.0 * MAX_AGE_S)
        {
            self.history.pop_front();
        }
    }

    /// The ownship's position at `time_s` (AirSim's clock): interpolated
    /// between the states around it, the first or last one outside them.
    fn own_position_at(&self, time_s: f64) -> Option<Point3<f64>> {
        let after = self.history.iter().position(|(t, _)| *t >= time_s);
        match after {
            Some(0) => self.history.front().map(|(_, p)| *p),
            Some(k) => {
                let (t0, p0) = self.history[k - 1];
                let (t1, p1) = self.history[k];
                let f = (time_s - t0) / (t1 - t0);
                Some(p0 + (p1 - p0) * f)
            }
            None => self.history.back().map(|(_, p)| *p),
        }
    }
}

/// The detections as one camera's frames ([`FrameSensor`]; made by
/// [`DetectionReceiver::sensor`]).
#[derive(Debug)]
pub struct DetectionSensor {
    inbox: Arc<Mutex<Inbox>>,
    sigma_rad: f64,
    /// The camera, if it ranges.
    range: Option<CameraSensor>,
    range_bias_sigma: f64,
}

impl FrameSensor for DetectionSensor {
    fn observe(
        &mut self,
        _time_s: f64,
        sensor: usize,
        ownship: &OwnshipState,
        targets: &[TargetTruth],
        measurements: &mut Vec<Measurement>,
    ) {
        let mut inbox = lock(&self.inbox);
        let origin_s = inbox.origin_s.unwrap_or(0.0);
        let pending = std::mem::take(&mut inbox.pending);
        for detection in &pending {
            let own = inbox
                .own_position_at(detection.time_s)
                .unwrap_or(ownship.position_ned_m);
            inbox.counts.accepted += 1;
            let range = match (self.range, detection.range_m) {
                (Some(camera), Some(range_m)) => Some(Range {
                    range_m,
                    sigma_m: camera_size_range_sigma_m(&camera, range_m, REFERENCE_WINGSPAN_M),
                    scale_sigma: self.range_bias_sigma,
                }),
                _ => None,
            };
            measurements.push(Measurement {
                time_s: detection.time_s - origin_s,
                sensor,
                value: MeasurementValue::Angles(Angles {
                    own_position_ned_m: own,
                    azimuth_rad: detection.azimuth_rad,
                    elevation_rad: detection.elevation_rad,
                    sigma_rad: self.sigma_rad,
                    range,
                }),
                truth_index: attribute(detection, &own, targets),
            });
        }
        // The buffer's allocation is kept for the next frame.
        inbox.pending = pending;
        inbox.pending.clear();
    }
}

/// The obstacle whose true line of sight from `own` is nearest the
/// detection's, within [`ATTRIBUTION_GATE_RAD`] (the summary's statistics
/// only).
fn attribute(detection: &Detection, own: &Point3<f64>, targets: &[TargetTruth]) -> Option<usize> {
    let seen = line_of_sight(detection.azimuth_rad, detection.elevation_rad);
    targets
        .iter()
        .enumerate()
        .filter_map(|(i, target)| {
            let towards = (target.position_ned_m - own).try_normalize(1e-9)?;
            Some((i, seen.dot(&towards).clamp(-1.0, 1.0).acos()))
        })
        .filter(|(_, angle)| *angle <= ATTRIBUTION_GATE_RAD)
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .map(|(i, _)| i)
}

#[cfg(test)]
mod tests;
