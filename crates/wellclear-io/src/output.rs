//! Run outputs: `summary.json` and `trajectory.csv`, each written whole or
//! not at all ([`crate::atomic`]), and the size of a trajectory before it is
//! written.

use std::fmt::Write as _;
use std::io::Write;
use std::path::Path;

use wellclear_core::planner::Target;
use wellclear_sim::trajectory::TrajectoryRow;
use wellclear_sim::{RunSummary, Scenario};

/// Failure to write an output.
#[derive(Debug, thiserror::Error)]
pub enum OutputError {
    /// File system error.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: String,
        /// Why.
        source: std::io::Error,
    },
    /// CSV encoding error.
    #[error("{path}: {source}")]
    Csv {
        /// The file.
        path: String,
        /// Why.
        source: csv::Error,
    },
    /// JSON encoding error.
    #[error("JSON: {0}")]
    Json(#[from] serde_json::Error),
    /// Plotting error.
    #[error("plot {path}: {message}")]
    Plot {
        /// The file.
        path: String,
        /// Why.
        message: String,
    },
}

impl OutputError {
    /// A file-system error on `path`.
    pub fn io(path: &Path, source: std::io::Error) -> Self {
        Self::Io {
            path: path.display().to_string(),
            source,
        }
    }
}

/// The summary as one pretty-printed JSON object.
pub fn summary_json(summary: &RunSummary) -> Result<String, OutputError> {
    Ok(serde_json::to_string_pretty(summary)?)
}

/// Writes `summary` as JSON to `path`.
pub fn write_summary_json(path: &Path, summary: &RunSummary) -> Result<(), OutputError> {
    let text = summary_json(summary)? + "\n";
    crate::atomic::write_atomically(path, text.as_bytes()).map(|_| ())
}

/// Largest `trajectory.csv` a run may write, bytes (1 GB). Larger files are
/// refused before the run: the recorder holds the rows in memory until the
/// end (about as much memory as the file's size), a file this large already
/// takes tens of seconds to write and more to load, and a thinned
/// trajectory (one row every N steps) serves every plot. The paper's
/// scenarios write 3–5 MB.
pub const MAX_TRAJECTORY_BYTES: u64 = 1_000_000_000;

/// Bytes a number takes in `trajectory.csv`, with its comma: most values
/// print 16–20 digits (the shortest representation that reads back exactly).
const BYTES_PER_NUMBER: u64 = 19;

/// The size of a run's `trajectory.csv`, known before the run: the ownship
/// flies at constant forward speed, so the run ends when it passes the
/// destination in x (its nominal flight time) or at the stop time.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct TrajectoryEstimate {
    /// Guidance steps of the run.
    pub steps: u64,
    /// Rows written: steps `0, every, 2·every, …`.
    pub rows: u64,
    /// Columns of a row.
    pub columns: u64,
    /// Estimated bytes of the file.
    pub bytes: u64,
}

impl TrajectoryEstimate {
    /// The estimate for `scenario` with one row every `every_steps` steps
    /// (at least 1).
    ///
    /// ```
    /// use wellclear_io::output::TrajectoryEstimate;
    /// let (d, _) = wellclear_io::builtin("D").unwrap().unwrap();
    /// let every_step = TrajectoryEstimate::of(&d, 1);
    /// assert_eq!((every_step.steps, every_step.rows, every_step.columns), (18751, 18751, 28));
    /// // 9.8 MB estimated, with the estimate columns (the estimate errs high).
    /// assert_eq!(every_step.bytes, 9_844_684);
    /// assert_eq!(TrajectoryEstimate::of(&d, 10).rows, 1876);
    /// assert!(every_step.thinning_within_limit(1).is_none());
    /// ```
    pub fn of(scenario: &Scenario, every_steps: u64) -> Self {
        let every = every_steps.max(1);
        let duration_s = scenario
            .nominal_flight_time_s()
            .min(scenario.max_time_s())
            .max(0.0);
        // Steps at t = k·dt for k = 0, 1, … while t ≤ the end; saturating
        // casts: validated scenarios have at most 10⁸ steps.
        let steps = (duration_s * scenario.simulation.rate_hz).floor() as u64 + 1;
        let rows = (steps - 1) / every + 1;
        let header = trajectory_header(scenario);
        let columns = header.len() as u64;
        let header_bytes: u64 = header.iter().map(|h| h.len() as u64 + 1).sum();
        let label_bytes = scenario
            .obstacles
            .iter()
            .map(|o| o.id.len() as u64)
            .chain(std::iter::once("destination".len() as u64))
            .max()
            .unwrap_or(0)
            + 1;
        let row_bytes = (columns - 1) * BYTES_PER_NUMBER + label_bytes;
        Self {
            steps,
            rows,
            columns,
            bytes: header_bytes.saturating_add(rows.saturating_mul(row_bytes)),
        }
    }

    /// `None` if the file fits in [`MAX_TRAJECTORY_BYTES`]; otherwise the
    /// least row interval, in steps, that makes it fit (this estimate was
    /// made with one row every `every_steps`).
    pub fn thinning_within_limit(&self, every_steps: u64) -> Option<u64> {
        (self.bytes > MAX_TRAJECTORY_BYTES).then(|| {
            every_steps
                .max(1)
                .saturating_mul(self.bytes.div_ceil(MAX_TRAJECTORY_BYTES))
        })
    }
}

/// The CSV header of a trajectory of `scenario`.
pub fn trajectory_header(scenario: &Scenario) -> Vec<String> {
    let mut header: Vec<String> = [
        "time_s",
        "own_n_m",
        "own_e_m",
        "own_d_m",
        "own_vn_mps",
        "own_ve_mps",
        "own_vd_mps",
        "cmd_n_mps2",
        "cmd_e_mps2",
        "cmd_d_mps2",
        "target",
        "waypoint_n_m",
        "waypoint_e_m",
        "waypoint_d_m",
        "time_to_go_s",
    ]
    .iter()
    .map(|s| (*s).to_owned())
    .collect();
    for o in &scenario.obstacles {
        for suffix in ["n_m", "e_m", "d_m", "normalized_separation"]
            .iter()
            .chain(&ESTIMATE_COLUMNS)
        {
            header.push(format!("{}_{suffix}", o.id));
        }
    }
    header
}

/// The columns of what the ownship believes of each obstacle, after its
/// truth: the track following it (empty for the paper sensor and known
/// obstacles), the estimate and its σ (`√(trace/3)` of the position and
/// velocity covariances). All empty while it is not tracked.
pub const ESTIMATE_COLUMNS: [&str; 9] = [
    "track_id",
    "est_n_m",
    "est_e_m",
    "est_d_m",
    "est_vn_mps",
    "est_ve_mps",
    "est_vd_mps",
    "position_sigma_m",
    "velocity_sigma_mps",
];

/// The `target` column: `destination`, the id of the obstacle steered
/// around (`target_obstacle`, its index), or `track N` for a track of no
/// obstacle (a false alarm).
pub fn target_label(
    scenario: &Scenario,
    target: &Target,
    target_obstacle: Option<usize>,
) -> String {
    match target {
        Target::Destination => "destination".to_owned(),
        Target::Obstacle { id, .. } => target_obstacle
            .and_then(|index| scenario.obstacles.get(index))
            .map_or_else(|| format!("track {id}"), |o| o.id.clone()),
    }
}

/// Writes the trajectory as CSV (one row per recorded step, SI units, NED).
/// Numbers print as `f64`'s `Display` (the shortest text that reads back
/// exactly), formatted into one reused buffer.
pub fn write_trajectory_csv<W: Write>(
    writer: W,
    scenario: &Scenario,
    rows: &[TrajectoryRow],
) -> Result<(), csv::Error> {
    let mut csv = csv::Writer::from_writer(writer);
    csv.write_record(trajectory_header(scenario))?;
    let mut text = String::new();
    let mut field = |csv: &mut csv::Writer<W>, value: f64| {
        text.clear();
        // Writing into a String cannot fail.
        let _ = write!(text, "{value}");
        csv.write_field(&text)
    };
    for row in rows {
        field(&mut csv, row.time_s)?;
        for v in row
            .position_ned_m
            .iter()
            .chain(row.velocity_ned_mps.iter())
            .chain(row.command_ned_mps2.iter())
        {
            field(&mut csv, *v)?;
        }
        csv.write_field(target_label(scenario, &row.target, row.target_obstacle))?;
        for v in row.waypoint_ned_m.iter() {
            field(&mut csv, *v)?;
        }
        field(&mut csv, row.time_to_go_s)?;
        for ((position, separation), view) in row
            .obstacle_positions_ned_m
            .iter()
            .zip(&row.normalized_separation)
            .zip(&row.views)
        {
            for v in position.iter() {
                field(&mut csv, *v)?;
            }
            field(&mut csv, *separation)?;
            match view {
                Some(view) => {
                    match view.track_id {
                        Some(id) => csv.write_field(id.to_string())?,
                        None => csv.write_field("")?,
                    }
                    for v in view
                        .position_ned_m
                        .iter()
                        .chain(view.velocity_ned_mps.iter())
                        .chain([view.position_sigma_m, view.velocity_sigma_mps].iter())
                    {
                        field(&mut csv, *v)?;
                    }
                }
                None => {
                    for _ in ESTIMATE_COLUMNS {
                        csv.write_field("")?;
                    }
                }
            }
        }
        csv.write_record(None::<&[u8]>)?;
    }
    csv.flush()?;
    Ok(())
}

/// Writes `image` as a PNG to `path`, whole or not at all (the annotated
/// frames of an image-in-the-loop camera).
pub fn write_png(path: &Path, image: &image::RgbImage) -> Result<(), OutputError> {
    let mut bytes = std::io::Cursor::new(Vec::new());
    image
        .write_to(&mut bytes, image::ImageFormat::Png)
        .map_err(|e| OutputError::Plot {
            path: path.display().to_string(),
            message: e.to_string(),
        })?;
    crate::atomic::write_atomically(path, bytes.get_ref()).map(|_| ())
}

/// Writes `trajectory.csv` to `path`, whole or not at all.
pub fn write_trajectory_file(
    path: &Path,
    scenario: &Scenario,
    rows: &[TrajectoryRow],
) -> Result<(), OutputError> {
    let mut file = crate::atomic::AtomicFile::create(path)?;
    write_trajectory_csv(&mut file, scenario, rows).map_err(|source| OutputError::Csv {
        path: path.display().to_string(),
        source,
    })?;
    file.commit().map(|_| ())
}
