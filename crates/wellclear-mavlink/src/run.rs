//! The companion's loop over a link: it owns the clock the pure
//! [`Companion`] does not. Each turn it receives what the link holds
//! (waiting at most until the next tick), decodes it, hands every message
//! to the companion, and at the set-point rate calls the companion's tick;
//! whatever the companion asks to send is framed and sent at once.
//!
//! The companion's own work is timed here, not in the companion: per
//! `ADSB_VEHICLE` the time from its bytes received to its report handled
//! (decode, checks, tracker), and per tick the time from the tick's start to
//! its last message sent (planning, set-point, framing, the socket call).
//! An `ADSB_VEHICLE` becomes a set-point through one of each, so the sum of
//! their 99th percentiles bounds the 99th percentile of that path
//! ([`WorkSummary`]).

use std::io::Write;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use mavlink::dialects::common::MavMessage;
use wellclear_core::named::{Named, name_traits};

use crate::companion::{Companion, Decision};
use crate::link::{Link, LinkError};
use crate::wire::{PerRejection, Received, Wire};

/// How the loop runs.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RunOptions {
    /// Simulated seconds per wall-clock second: 1 on a real vehicle; the
    /// simulator's speed-up in SITL (PX4's `PX4_SIM_SPEED_FACTOR`,
    /// ArduPilot's `--speedup`) so that every time-out keeps its meaning.
    pub clock_speed: f64,
    /// Stop after this long (companion time), s; `None`: run until stopped.
    pub max_time_s: Option<f64>,
    /// The companion's tick rate (set-points, heartbeats, planning), Hz.
    pub tick_rate_hz: f64,
}

impl Default for RunOptions {
    /// Real time, no limit, 20 Hz (PX4 wants OFFBOARD set-points above
    /// 2 Hz and the issue asks for at least 10).
    fn default() -> Self {
        Self {
            clock_speed: 1.0,
            max_time_s: None,
            tick_rate_hz: 20.0,
        }
    }
}

/// Largest [`RunOptions::clock_speed`]: faster, a 20 Hz tick is a wall
/// period under 0.5 ms, below what a shared host schedules reliably.
pub const MAX_CLOCK_SPEED: f64 = 100.0;

/// Why the loop ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RunEnd {
    /// [`RunOptions::max_time_s`] was reached.
    MaxTime,
    /// The stop flag was raised.
    Stopped,
}

impl Named for RunEnd {
    const KIND: &'static str = "run end";
    const ALL: &'static [Self] = &[Self::MaxTime, Self::Stopped];

    fn name(self) -> &'static str {
        match self {
            Self::MaxTime => "max-time",
            Self::Stopped => "stopped",
        }
    }

    fn index(self) -> usize {
        self as usize
    }
}

name_traits!(RunEnd);

/// Errors that end the loop.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    /// The options are out of their domain.
    #[error("{field}: {reason}")]
    Options {
        /// The option.
        field: &'static str,
        /// Why.
        reason: String,
    },
    /// The link failed (a TCP peer closed, a socket error).
    #[error(transparent)]
    Link(#[from] LinkError),
    /// The decision log could not be written.
    #[error("decision log: {0}")]
    Log(std::io::Error),
}

/// Percentiles of one kind of work, µs.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Percentiles {
    /// How many were timed.
    pub count: u64,
    /// Median, µs.
    pub p50_us: f64,
    /// 99th percentile, µs.
    pub p99_us: f64,
    /// Largest, µs.
    pub max_us: f64,
}

/// Durations of one kind of work, kept to compute percentiles: at most
/// [`WorkTimes::CAPACITY`] samples (4 MiB); later ones are counted, not
/// kept (a day at 20 Hz is 1.7 million ticks: the first 12 hours are kept).
#[derive(Clone, Debug, Default)]
pub struct WorkTimes {
    samples_ns: Vec<u32>,
    dropped: u64,
}

impl WorkTimes {
    /// Samples kept at most.
    pub const CAPACITY: usize = 1 << 20;

    /// Adds one duration (saturating at 4.29 s).
    pub fn record(&mut self, duration: Duration) {
        if self.samples_ns.len() < Self::CAPACITY {
            let ns = u32::try_from(duration.as_nanos()).unwrap_or(u32::MAX);
            self.samples_ns.push(ns);
        } else {
            self.dropped += 1;
        }
    }

    /// The percentiles of the samples kept (nearest rank).
    ///
    /// ```
    /// use std::time::Duration;
    /// use wellclear_mavlink::run::WorkTimes;
    /// let mut times = WorkTimes::default();
    /// for us in 1..=100 {
    ///     times.record(Duration::from_micros(us));
    /// }
    /// let p = times.percentiles();
    /// assert_eq!((p.count, p.p50_us, p.p99_us, p.max_us), (100, 50.0, 99.0, 100.0));
    /// ```
    pub fn percentiles(&self) -> Percentiles {
        let mut sorted = self.samples_ns.clone();
        sorted.sort_unstable();
        let rank = |q: f64| -> f64 {
            if sorted.is_empty() {
                return 0.0;
            }
            let index = ((q * sorted.len() as f64).ceil() as usize).clamp(1, sorted.len()) - 1;
            f64::from(sorted[index]) / 1000.0
        };
        Percentiles {
            count: sorted.len() as u64 + self.dropped,
            p50_us: rank(0.5),
            p99_us: rank(0.99),
            max_us: rank(1.0),
        }
    }
}

/// The companion's own work, timed by the loop.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct WorkSummary {
    /// Per `ADSB_VEHICLE`: bytes received to report handled.
    pub adsb: Percentiles,
    /// Per tick: planning to the last message sent.
    pub tick: Percentiles,
}

impl WorkSummary {
    /// A bound on the 99th percentile from an `ADSB_VEHICLE` received to
    /// the set-point sent: the two 99th percentiles added, µs.
    pub fn adsb_to_setpoint_p99_bound_us(&self) -> f64 {
        self.adsb.p99_us + self.tick.p99_us
    }
}

/// What a run of the loop did.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RunReport {
    /// Why it ended.
    pub end: RunEnd,
    /// Companion time at the end, s.
    pub time_s: f64,
    /// Bytes received.
    pub bytes_received: u64,
    /// Frames accepted by the wire.
    pub frames_received: u64,
    /// Frames sent.
    pub frames_sent: u64,
    /// Frames not sent because no peer had been heard yet (`udpin`).
    pub frames_unsent: u64,
    /// Rejected input, by reason.
    pub rejected: PerRejection,
    /// Decision-log lines written.
    pub decisions_logged: u64,
    /// The companion's own work.
    pub work: WorkSummary,
}

/// The loop's buffers and counters.
struct Loop<'a> {
    link: &'a mut Link,
    wire: &'a mut Wire,
    companion: &'a mut Companion,
    log: Option<&'a mut dyn Write>,
    bytes: Vec<u8>,
    frame: Vec<u8>,
    received: Vec<Received>,
    outbox: Vec<MavMessage>,
    decisions: Vec<Decision>,
    line: Vec<u8>,
    bytes_received: u64,
    frames_sent: u64,
    frames_unsent: u64,
    decisions_logged: u64,
    adsb_times: WorkTimes,
    tick_times: WorkTimes,
}

impl Loop<'_> {
    /// Frames and sends the outbox, then logs the companion's decisions.
    fn flush(&mut self) -> Result<(), RunError> {
        for message in self.outbox.drain(..) {
            self.frame.clear();
            self.wire.encode(&message, &mut self.frame);
            if self.link.send(&self.frame)? {
                self.frames_sent += 1;
            } else {
                self.frames_unsent += 1;
            }
        }
        self.companion.take_decisions(&mut self.decisions);
        if let Some(log) = self.log.as_deref_mut() {
            for decision in &self.decisions {
                // One write per line: a line is whole even if the process
                // is killed between two.
                self.line.clear();
                serde_json::to_writer(&mut self.line, &decision.json)
                    .map_err(|e| RunError::Log(e.into()))?;
                self.line.push(b'\n');
                log.write_all(&self.line).map_err(RunError::Log)?;
                self.decisions_logged += 1;
            }
        }
        self.decisions.clear();
        Ok(())
    }

    /// One tick of the companion at `time_s`, timed.
    fn tick(&mut self, time_s: f64) -> Result<(), RunError> {
        let started = Instant::now();
        self.companion.tick(time_s, &mut self.outbox);
        self.flush()?;
        self.tick_times.record(started.elapsed());
        Ok(())
    }

    /// Receives for at most `wait` and hands what came to the companion.
    fn receive(&mut self, wait: Duration, time_s: f64) -> Result<(), RunError> {
        let count = self.link.recv(wait, &mut self.bytes)?;
        if count == 0 {
            return Ok(());
        }
        let started = Instant::now();
        self.bytes_received += count as u64;
        self.received.clear();
        if self.link.is_datagram() {
            self.wire.decode_datagram(&self.bytes, &mut self.received);
        } else {
            self.wire.decode_stream(&self.bytes, &mut self.received);
        }
        let mut adsb = 0u32;
        for received in &self.received {
            adsb += u32::from(matches!(received.message, MavMessage::ADSB_VEHICLE(_)));
            self.companion.handle(time_s, received, &mut self.outbox);
        }
        self.flush()?;
        if adsb > 0 {
            // A batch's time shared by its reports: a datagram holds one
            // report from PX4 and ArduPilot, so this is per report.
            let each = started.elapsed() / adsb;
            for _ in 0..adsb {
                self.adsb_times.record(each);
            }
        }
        Ok(())
    }
}

fn check(options: &RunOptions) -> Result<(), RunError> {
    let bad = |field, reason: String| Err(RunError::Options { field, reason });
    if !(options.clock_speed > 0.0 && options.clock_speed <= MAX_CLOCK_SPEED) {
        return bad(
            "clock_speed",
            format!("{}: must be in (0, {MAX_CLOCK_SPEED}]", options.clock_speed),
        );
    }
    if !(options.tick_rate_hz >= 10.0 && options.tick_rate_hz <= 1000.0) {
        return bad(
            "tick_rate_hz",
            format!(
                "{} Hz: must be in [10, 1000] (PX4 and the issue ask for at least 10 Hz)",
                options.tick_rate_hz
            ),
        );
    }
    if let Some(max) = options.max_time_s
        && !(max > 0.0 && max.is_finite())
    {
        return bad("max_time_s", format!("{max}: must be finite and > 0"));
    }
    Ok(())
}

/// Runs `companion` over `link` until `options.max_time_s` or until `stop`
/// is raised, writing its decisions to `log` as JSON lines.
///
/// A link error (a TCP peer gone, a socket failure) ends the run with
/// [`RunError::Link`]; a UDP peer falling silent does not — the companion's
/// own failsafes handle that, and the run goes on waiting for it.
pub fn run_companion<'a>(
    link: &'a mut Link,
    wire: &'a mut Wire,
    companion: &'a mut Companion,
    options: &RunOptions,
    log: Option<&'a mut dyn Write>,
    stop: &AtomicBool,
) -> Result<RunReport, RunError> {
    check(options)?;
    let accepted_before = wire.accepted();
    let mut run = Loop {
        link,
        wire,
        companion,
        log,
        bytes: Vec::with_capacity(64 * 1024),
        frame: Vec::with_capacity(300),
        received: Vec::with_capacity(64),
        outbox: Vec::with_capacity(16),
        decisions: Vec::with_capacity(16),
        line: Vec::with_capacity(1024),
        bytes_received: 0,
        frames_sent: 0,
        frames_unsent: 0,
        decisions_logged: 0,
        adsb_times: WorkTimes::default(),
        tick_times: WorkTimes::default(),
    };
    let start = Instant::now();
    let clock = || start.elapsed().as_secs_f64() * options.clock_speed;
    let period_s = 1.0 / options.tick_rate_hz;
    let mut next_tick_s = 0.0;
    let end = loop {
        if stop.load(Ordering::Relaxed) {
            break RunEnd::Stopped;
        }
        let now_s = clock();
        if options.max_time_s.is_some_and(|max| now_s >= max) {
            break RunEnd::MaxTime;
        }
        if now_s >= next_tick_s {
            run.tick(now_s)?;
            next_tick_s += period_s;
            // Ticks missed (a stalled host) are skipped, not caught up:
            // a burst of stale set-points helps nobody.
            if next_tick_s <= now_s {
                next_tick_s = now_s + period_s;
            }
        }
        // Wait for input until the next tick, but look at the stop flag
        // at least every 50 ms of wall-clock time.
        let wait_s = ((next_tick_s - clock()) / options.clock_speed).clamp(0.0, 0.05);
        run.receive(Duration::from_secs_f64(wait_s), clock())?;
    };
    Ok(RunReport {
        end,
        time_s: clock(),
        bytes_received: run.bytes_received,
        frames_received: run.wire.accepted() - accepted_before,
        frames_sent: run.frames_sent,
        frames_unsent: run.frames_unsent,
        rejected: *run.wire.rejected(),
        decisions_logged: run.decisions_logged,
        work: WorkSummary {
            adsb: run.adsb_times.percentiles(),
            tick: run.tick_times.percentiles(),
        },
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn options_out_of_range_are_refused_by_name() {
        for (options, field) in [
            (
                RunOptions {
                    clock_speed: 0.0,
                    ..Default::default()
                },
                "clock_speed",
            ),
            (
                RunOptions {
                    clock_speed: f64::NAN,
                    ..Default::default()
                },
                "clock_speed",
            ),
            (
                RunOptions {
                    clock_speed: 1000.0,
                    ..Default::default()
                },
                "clock_speed",
            ),
            (
                RunOptions {
                    tick_rate_hz: 5.0,
                    ..Default::default()
                },
                "tick_rate_hz",
            ),
            (
                RunOptions {
                    max_time_s: Some(f64::INFINITY),
                    ..Default::default()
                },
                "max_time_s",
            ),
            (
                RunOptions {
                    max_time_s: Some(-1.0),
                    ..Default::default()
                },
                "max_time_s",
            ),
        ] {
            match check(&options) {
                Err(RunError::Options { field: f, .. }) => assert_eq!(f, field),
                other => panic!("{options:?}: {other:?}"),
            }
        }
        assert!(check(&RunOptions::default()).is_ok());
    }

    #[test]
    fn percentiles_of_nothing_are_zero_and_saturation_is_kept() {
        assert_eq!(WorkTimes::default().percentiles(), Percentiles::default());
        let mut times = WorkTimes::default();
        times.record(Duration::from_secs(10));
        assert_eq!(times.percentiles().max_us, f64::from(u32::MAX) / 1000.0);
    }
}
