//! `summary.json` of a Monte Carlo run.

use std::path::Path;

use wellclear_mc::McSummary;

use crate::output::OutputError;
use crate::scenario_file::InputError;

/// Writes `summary.json` (whole or not at all).
pub fn write_mc_summary(path: &Path, summary: &McSummary) -> Result<(), OutputError> {
    let text = serde_json::to_string_pretty(summary)? + "\n";
    crate::atomic::write_atomically(path, text.as_bytes()).map(|_| ())
}

/// Reads a `summary.json`.
pub fn read_mc_summary(path: &Path) -> Result<McSummary, InputError> {
    let (origin, text) = crate::scenario_file::read_input(path)?;
    serde_json::from_str(&text).map_err(|e| InputError::Field {
        origin,
        location: format!(":{}:{}", e.line(), e.column()),
        key: "summary".into(),
        reason: e.to_string(),
    })
}
