//! # wellclear-io
//!
//! File formats around the simulator: scenario files in TOML (and the
//! built-in scenarios), run outputs as JSON and CSV, and plots as SVG and PNG.
//! Every error names the file, the key and the reason on one line.

pub mod atomic;
pub mod builtin;
pub mod folder;
pub mod keys;
pub mod mc;
pub mod output;
pub mod plot;
pub mod probe;
pub mod report;
pub mod scenario_file;
pub mod track_csv;

pub use builtin::{BUILTINS, builtin, builtin_text};
pub use folder::OutputFolder;
pub use output::OutputError;
pub use scenario_file::{InputError, ScenarioFile, load_scenario, parse_scenario};

use std::path::Path;

use wellclear_sim::trajectory::TrajectoryRow;
use wellclear_sim::{RunSummary, Scenario};

/// Writes the full output of one run into `dir` (created if needed):
/// `trajectory.csv`, `summary.json` and the plots. Returns the files written.
pub fn write_run_outputs(
    dir: &Path,
    scenario: &Scenario,
    rows: &[TrajectoryRow],
    summary: &RunSummary,
) -> Result<Vec<std::path::PathBuf>, OutputError> {
    std::fs::create_dir_all(dir).map_err(|e| OutputError::io(dir, e))?;
    let trajectory = dir.join("trajectory.csv");
    output::write_trajectory_file(&trajectory, scenario, rows)?;
    let summary_path = dir.join("summary.json");
    output::write_summary_json(&summary_path, summary)?;
    let mut written = vec![trajectory, summary_path];
    written.extend(plot::write_run_plots(dir, scenario, rows, summary)?);
    Ok(written)
}

#[cfg(doctest)]
#[doc = include_str!("../../../README.md")]
pub struct ReadmeDoctests;
