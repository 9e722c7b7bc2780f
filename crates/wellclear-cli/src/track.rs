//! `wellclear track`: recorded measurements in, tracks out.
//!
//! The whole input is read and checked first (`wellclear_io::track_csv`),
//! then tracked, then written: a bad row writes nothing, and `--out` gets
//! its file whole or not at all.

use std::fmt;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::str::FromStr;

use anyhow::Context as _;
use wellclear_io::InputError;
use wellclear_io::atomic::AtomicFile;
use wellclear_io::output::OutputError;
use wellclear_io::track_csv::{OUTPUT_HEADER, TrackRow, read_measurements, scans};
use wellclear_sense::config::TrackerConfig;
use wellclear_sense::tracker::{TrackStatus, Tracker};
use wellclear_sense::{Measurement, SensorError};

use crate::BadInput;

#[derive(Debug, clap::Args)]
pub(crate) struct TrackArgs {
    /// Measurements CSV (`-` for stdin): `time_s`, `kind` (position, adsb,
    /// camera or radar) and the kind's fields; see docs/track.md.
    measurements: PathBuf,
    /// Write the tracks to FILE (whole or not at all) instead of stdout.
    #[arg(long, value_name = "FILE")]
    out: Option<PathBuf>,
    /// Write confirmed tracks only.
    #[arg(long)]
    confirmed_only: bool,
    /// White-acceleration power spectral density per axis, m²/s³ (how much
    /// targets manoeuvre), in [0, 1e4].
    #[arg(long, value_name = "M2PS3", allow_negative_numbers = true,
          default_value_t = TrackerConfig::default().acceleration_psd_m2ps3)]
    acceleration_psd_m2ps3: f64,
    /// Probability mass inside the association gate, in (0, 1).
    #[arg(long, value_name = "P", allow_negative_numbers = true,
          default_value_t = TrackerConfig::default().gate_probability)]
    gate_probability: f64,
    /// Confirm a track on M hits within N scans of its sensors (1 ≤ M ≤ N ≤ 64).
    #[arg(long, value_name = "M/N", default_value_t = Confirm::default())]
    confirm: Confirm,
    /// Delete a track after this long without an update, s, in (0, 1e4].
    #[arg(long, value_name = "S", allow_negative_numbers = true,
          default_value_t = TrackerConfig::default().delete_after_s)]
    delete_after_s: f64,
}

/// An M-of-N confirmation rule, written `M/N`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
struct Confirm {
    hits: u32,
    window: u32,
}

impl Default for Confirm {
    fn default() -> Self {
        let config = TrackerConfig::default();
        Self {
            hits: config.confirm_hits,
            window: config.confirm_window,
        }
    }
}

impl fmt::Display for Confirm {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}/{}", self.hits, self.window)
    }
}

impl FromStr for Confirm {
    type Err = String;

    fn from_str(text: &str) -> Result<Self, String> {
        let parsed = text
            .split_once('/')
            .and_then(|(m, n)| Some((m.trim().parse().ok()?, n.trim().parse().ok()?)));
        match parsed {
            Some((hits, window)) => Ok(Self { hits, window }),
            None => Err(format!("{text:?}: expected M/N, e.g. 3/5")),
        }
    }
}

impl TrackArgs {
    /// The tracker settings, checked; an error names the option.
    fn tracker_config(&self) -> Result<TrackerConfig, BadInput> {
        let config = TrackerConfig {
            acceleration_psd_m2ps3: self.acceleration_psd_m2ps3,
            gate_probability: self.gate_probability,
            confirm_hits: self.confirm.hits,
            confirm_window: self.confirm.window,
            delete_after_s: self.delete_after_s,
            ..TrackerConfig::default()
        };
        config.validate().map_err(|e| option_error(&e))?;
        Ok(config)
    }
}

/// A refused tracker setting, named by its option.
fn option_error(error: &SensorError) -> BadInput {
    let option = match error.field {
        "acceleration_psd_m2ps3" => "--acceleration-psd-m2ps3",
        "gate_probability" => "--gate-probability",
        "confirm_hits" | "confirm_window" => "--confirm",
        "delete_after_s" => "--delete-after-s",
        // A default refused: not the user's doing, but say which.
        other => return BadInput(format!("tracker setting {other}: {}", error.reason)),
    };
    BadInput(format!("{option}: {}", error.reason))
}

pub(crate) fn run(args: &TrackArgs) -> anyhow::Result<()> {
    let config = args.tracker_config()?;
    let measurements = if args.measurements.as_os_str() == "-" {
        read_measurements(std::io::stdin().lock(), "stdin")
    } else {
        let origin = args.measurements.display().to_string();
        let file = std::fs::File::open(&args.measurements).map_err(|source| InputError::Read {
            origin: origin.clone(),
            source,
        })?;
        read_measurements(file, &origin)
    }
    // The messages already say file, line and column.
    .map_err(|e| BadInput(e.to_string()))?;
    let mut tracker = Tracker::try_new(config).map_err(|e| option_error(&e))?;
    match &args.out {
        Some(path) => write_file(path, |out| {
            track(
                &mut tracker,
                &config,
                &measurements,
                args.confirmed_only,
                out,
            )
        }),
        None => {
            let mut out = std::io::BufWriter::with_capacity(1 << 16, std::io::stdout().lock());
            track(
                &mut tracker,
                &config,
                &measurements,
                args.confirmed_only,
                &mut out,
            )
            .and_then(|()| out.flush())
            .context("writing the tracks")
        }
    }
}

/// Writes `path` atomically with `write`.
fn write_file(
    path: &Path,
    write: impl FnOnce(&mut AtomicFile) -> std::io::Result<()>,
) -> anyhow::Result<()> {
    let mut file = AtomicFile::create(path)?;
    write(&mut file).map_err(|e| OutputError::io(path, e))?;
    file.commit()?;
    Ok(())
}

/// Tracks `measurements` scan by scan (see
/// [`wellclear_io::track_csv::scans`]) and writes the output CSV: after
/// the last scan of each time, every track predicted to that time. A scan
/// earlier than one before it (a late ADS-B report) updates the tracks
/// without a block of its own: the output's times only grow, each once.
fn track<W: Write>(
    tracker: &mut Tracker,
    config: &TrackerConfig,
    measurements: &[Measurement],
    confirmed_only: bool,
    out: &mut W,
) -> std::io::Result<()> {
    out.write_all(OUTPUT_HEADER.as_bytes())?;
    let scans: Vec<&[Measurement]> = scans(measurements).collect();
    let mut latest_s = f64::NEG_INFINITY;
    for (i, scan) in scans.iter().enumerate() {
        let Some(first) = scan.first() else {
            continue;
        };
        tracker.process_scan(scan);
        latest_s = latest_s.max(first.time_s);
        let next_s = scans.get(i + 1).and_then(|s| s.first()).map(|m| m.time_s);
        if next_s.is_some_and(|next_s| next_s <= latest_s) {
            continue;
        }
        tracker.prune(latest_s);
        let mut tracks: Vec<_> = tracker
            .tracks()
            .iter()
            .filter(|t| !confirmed_only || t.status == TrackStatus::Confirmed)
            .collect();
        tracks.sort_by_key(|t| t.id.0);
        for t in tracks {
            let (state, covariance) = t.predicted(latest_s, config);
            TrackRow::from_state(
                latest_s,
                t.id.0,
                t.status == TrackStatus::Confirmed,
                &state,
                &covariance,
                t.icao,
            )
            .write(out)?;
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn confirm_rules_parse_and_print() {
        assert_eq!("2/4".parse::<Confirm>(), Ok(Confirm { hits: 2, window: 4 }));
        assert_eq!(Confirm::default().to_string(), "3/5");
        for bad in ["3", "3/", "a/5", "-1/5", "3/5/7"] {
            assert!(bad.parse::<Confirm>().is_err(), "{bad}");
        }
    }
}
