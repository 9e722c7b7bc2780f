//! Files of the Monte Carlo runner, one module per format: the TOML
//! configuration, encounter sets (JSON Lines), the per-encounter CSV,
//! `summary.json`, the side-by-side markdown report and the plots.

mod config;
mod encounter_set;
mod outcomes;
mod plots;
mod report;
mod summary;

pub use config::{load_mc_config, parse_mc_config};
pub use encounter_set::{read_encounters, write_encounters};
pub use outcomes::{OutcomeWriter, outcome_header, read_outcomes, run_labels};
pub use plots::write_mc_plots;
pub use report::markdown_report;
pub use summary::{read_mc_summary, write_mc_summary};

use crate::scenario_file::InputError;

pub(crate) fn field(origin: &str, key: impl Into<String>, reason: impl Into<String>) -> InputError {
    InputError::Field {
        origin: origin.to_owned(),
        location: String::new(),
        key: key.into(),
        reason: reason.into(),
    }
}
