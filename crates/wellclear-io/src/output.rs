//! Run outputs: `summary.json` and `trajectory.csv`.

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
    let text = summary_json(summary)?;
    std::fs::write(path, text + "\n").map_err(|e| OutputError::io(path, e))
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
        for suffix in ["n_m", "e_m", "d_m", "normalized_separation"] {
            header.push(format!("{}_{suffix}", o.id));
        }
    }
    header
}

/// The `target` column: `destination` or the obstacle's id.
pub fn target_label(scenario: &Scenario, target: &Target) -> String {
    match target {
        Target::Destination => "destination".to_owned(),
        Target::Obstacle { id, .. } => wellclear_sim::run::obstacle_index(*id)
            .and_then(|index| scenario.obstacles.get(index))
            .map_or_else(|| format!("obstacle {id}"), |o| o.id.clone()),
    }
}

/// Writes the trajectory as CSV (one row per recorded step, SI units, NED).
pub fn write_trajectory_csv<W: Write>(
    writer: W,
    scenario: &Scenario,
    rows: &[TrajectoryRow],
) -> Result<(), csv::Error> {
    let mut csv = csv::Writer::from_writer(writer);
    csv.write_record(trajectory_header(scenario))?;
    let mut record: Vec<String> = Vec::new();
    for row in rows {
        record.clear();
        record.push(row.time_s.to_string());
        record.extend(row.position_ned_m.iter().map(f64::to_string));
        record.extend(row.velocity_ned_mps.iter().map(f64::to_string));
        record.extend(row.command_ned_mps2.iter().map(f64::to_string));
        record.push(target_label(scenario, &row.target));
        record.extend(row.waypoint_ned_m.iter().map(f64::to_string));
        record.push(row.time_to_go_s.to_string());
        for (position, separation) in row
            .obstacle_positions_ned_m
            .iter()
            .zip(&row.normalized_separation)
        {
            record.extend(position.iter().map(f64::to_string));
            record.push(separation.to_string());
        }
        csv.write_record(&record)?;
    }
    csv.flush()?;
    Ok(())
}

/// Writes `trajectory.csv` to `path`.
pub fn write_trajectory_file(
    path: &Path,
    scenario: &Scenario,
    rows: &[TrajectoryRow],
) -> Result<(), OutputError> {
    let file = std::fs::File::create(path).map_err(|e| OutputError::io(path, e))?;
    write_trajectory_csv(std::io::BufWriter::new(file), scenario, rows).map_err(|source| {
        OutputError::Csv {
            path: path.display().to_string(),
            source,
        }
    })
}
