//! Progress of long commands, on stderr.
//!
//! On a terminal: a bar with rate and ETA. Off a terminal (a cluster job's
//! log, a CI log): one plain line at most every [`DEFAULT_LINE_INTERVAL`]
//! (or `WELLCLEAR_PROGRESS_SECONDS`), so a log shows that a long run is alive
//! without filling up; a command shorter than the interval prints nothing.

use std::io::{IsTerminal, Write};
use std::sync::Mutex;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::{Duration, Instant};

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressState, ProgressStyle};

/// Least time between two progress lines off a terminal.
pub const DEFAULT_LINE_INTERVAL: Duration = Duration::from_secs(10);

/// The environment variable that sets the interval between progress lines
/// off a terminal, in seconds (0: a line per item; large: fewer lines).
pub const INTERVAL_VARIABLE: &str = "WELLCLEAR_PROGRESS_SECONDS";

/// The interval between progress lines: [`INTERVAL_VARIABLE`] if set, else
/// [`DEFAULT_LINE_INTERVAL`].
pub fn line_interval() -> Result<Duration, crate::BadInput> {
    match std::env::var(INTERVAL_VARIABLE) {
        Err(std::env::VarError::NotPresent) => Ok(DEFAULT_LINE_INTERVAL),
        Ok(text) => text
            .trim()
            .parse::<f64>()
            .ok()
            .filter(|s| s.is_finite() && (0.0..=1e6).contains(s))
            .map(Duration::from_secs_f64)
            .ok_or_else(|| {
                crate::BadInput(format!(
                    "{INTERVAL_VARIABLE}={text:?}: expected a number of seconds in [0, 1e6]"
                ))
            }),
        Err(std::env::VarError::NotUnicode(_)) => Err(crate::BadInput(format!(
            "{INTERVAL_VARIABLE}: not valid UTF-8"
        ))),
    }
}

/// Progress towards `total` items of one kind (`runs`, `encounters`, …).
/// Shared by the worker threads: [`Progress::inc`] takes `&self`.
pub struct Progress {
    display: Display,
    total: u64,
    unit: &'static str,
    done: AtomicU64,
    /// `done` when the last plain line was printed (`u64::MAX`: none yet),
    /// so that [`Progress::finish`] does not repeat it.
    printed: AtomicU64,
    started: Instant,
}

enum Display {
    Bar(ProgressBar),
    Lines {
        interval: Duration,
        last: Mutex<Instant>,
    },
}

impl Progress {
    /// Progress of `total` `unit`s: a bar when stderr is a terminal, plain
    /// lines at most every [`line_interval`] otherwise.
    pub fn new(total: u64, unit: &'static str, message: &str) -> Result<Self, crate::BadInput> {
        let interval = line_interval()?;
        Ok(Self::with_display(
            total,
            unit,
            message,
            (!std::io::stderr().is_terminal()).then_some(interval),
        ))
    }

    /// A bar when `lines` is `None`, else lines at most every `lines`.
    fn with_display(
        total: u64,
        unit: &'static str,
        message: &str,
        lines: Option<Duration>,
    ) -> Self {
        let started = Instant::now();
        let display = if let Some(interval) = lines {
            Display::Lines {
                interval,
                last: Mutex::new(started),
            }
        } else {
            let bar = ProgressBar::with_draw_target(Some(total), ProgressDrawTarget::stderr());
            let template =
                format!("{{msg}} [{{bar:40}}] {{pos}}/{{len}} {unit}, {{rate}}, eta {{eta}}");
            if let Ok(style) = ProgressStyle::with_template(&template) {
                bar.set_style(
                    style
                        .with_key(
                            "rate",
                            |state: &ProgressState, w: &mut dyn std::fmt::Write| {
                                let _ = w.write_str(&format_rate(state.per_sec()));
                            },
                        )
                        .progress_chars("=> "),
                );
            }
            bar.set_message(message.to_owned());
            Display::Bar(bar)
        };
        Self {
            display,
            total,
            unit,
            done: AtomicU64::new(0),
            printed: AtomicU64::new(u64::MAX),
            started,
        }
    }

    /// One more item done.
    pub fn inc(&self) {
        self.inc_by(1);
    }

    /// `n` more items done.
    pub fn inc_by(&self, n: u64) {
        let done = self.done.fetch_add(n, Ordering::Relaxed) + n;
        match &self.display {
            Display::Bar(bar) => bar.inc(n),
            Display::Lines { interval, last } => {
                let now = Instant::now();
                let Ok(mut last) = last.lock() else { return };
                if now.duration_since(*last) >= *interval {
                    *last = now;
                    let line = progress_line(
                        done,
                        self.total,
                        self.unit,
                        now.duration_since(self.started),
                    );
                    // A log that cannot be written to is no reason to stop.
                    let _ = writeln!(std::io::stderr().lock(), "{line}");
                    self.printed.store(done, Ordering::Relaxed);
                }
            }
        }
    }

    /// Removes the bar; off a terminal, closes a long command's log with a
    /// last line (a command shorter than the interval stays silent).
    pub fn finish(&self) {
        match &self.display {
            Display::Bar(bar) => bar.finish_and_clear(),
            Display::Lines { interval, .. } => {
                let elapsed = self.started.elapsed();
                let done = self.done.load(Ordering::Relaxed);
                // The last line already said it (the last item came after
                // an interval): no second, identical line.
                if elapsed >= *interval && self.printed.load(Ordering::Relaxed) != done {
                    let line = progress_line(done, self.total, self.unit, elapsed);
                    let _ = writeln!(std::io::stderr().lock(), "{line}");
                }
            }
        }
    }
}

/// `"1017/s"`: whole items per second from 10/s up, two significant digits
/// below (indicatif's own `{per_sec}` prints "1,017.2915/s").
pub fn format_rate(per_second: f64) -> String {
    if !per_second.is_finite() || per_second <= 0.0 {
        "-/s".to_owned()
    } else if per_second >= 10.0 {
        format!("{per_second:.0}/s")
    } else {
        format!("{per_second:.2}/s")
    }
}

/// One progress line: `"progress: 2560/10000 encounters (25.6 %), 1017/s, eta 7 s"`.
fn progress_line(done: u64, total: u64, unit: &str, elapsed: Duration) -> String {
    let seconds = elapsed.as_secs_f64();
    let rate = if seconds > 0.0 {
        done as f64 / seconds
    } else {
        0.0
    };
    let percent = if total > 0 {
        100.0 * done as f64 / total as f64
    } else {
        100.0
    };
    let eta = if rate > 0.0 {
        format!("{:.0} s", total.saturating_sub(done) as f64 / rate)
    } else {
        "-".to_owned()
    };
    format!(
        "progress: {done}/{total} {unit} ({percent:.1} %), {}, eta {eta}",
        format_rate(rate)
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rates_are_short() {
        assert_eq!(format_rate(1017.2915), "1017/s");
        assert_eq!(format_rate(12.5), "12/s");
        assert_eq!(format_rate(2.3456), "2.35/s");
        assert_eq!(format_rate(0.0), "-/s");
        assert_eq!(format_rate(f64::NAN), "-/s");
    }

    #[test]
    fn a_line_says_how_far_how_fast_and_how_long() {
        let line = progress_line(2560, 10_000, "encounters", Duration::from_secs(2));
        assert_eq!(
            line,
            "progress: 2560/10000 encounters (25.6 %), 1280/s, eta 6 s"
        );
        let line = progress_line(0, 10, "runs", Duration::ZERO);
        assert_eq!(line, "progress: 0/10 runs (0.0 %), -/s, eta -");
    }

    #[test]
    fn off_a_terminal_a_short_command_prints_nothing_and_counts_everything() {
        let progress = Progress::with_display(100, "runs", "test", Some(Duration::from_secs(3600)));
        for _ in 0..100 {
            progress.inc();
        }
        progress.finish();
        assert_eq!(progress.done.load(Ordering::Relaxed), 100);
        let Display::Lines { last, .. } = &progress.display else {
            panic!("expected lines off a terminal");
        };
        // No line was due: the last-line time is still the start.
        assert_eq!(*last.lock().unwrap(), progress.started);
    }

    #[test]
    fn increments_add_up_and_a_printed_count_is_not_repeated() {
        let progress = Progress::with_display(10, "steps", "test", Some(Duration::ZERO));
        progress.inc_by(4);
        progress.inc_by(6);
        assert_eq!(progress.done.load(Ordering::Relaxed), 10);
        // With a zero interval every increment prints: the last printed
        // count is the total, so finish adds no duplicate.
        assert_eq!(progress.printed.load(Ordering::Relaxed), 10);
    }
}
