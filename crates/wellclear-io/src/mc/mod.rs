//! Files of the Monte Carlo runner, one module per format: the TOML
//! configuration, encounter sets (JSON Lines), the per-encounter CSV,
//! `summary.json`, the side-by-side markdown report and the plots; and the
//! output folder they are written to. Every file appears whole or not at
//! all ([`crate::atomic`]).

mod config;
mod encounter_set;
mod outcomes;
mod plots;
mod report;
mod summary;

pub use config::{McConfigFile, load_mc_config, load_mc_config_file, parse_mc_config};
pub use encounter_set::{EncounterSetWriter, load_encounters, read_encounters, write_encounters};
pub use outcomes::{OutcomeReader, OutcomeWriter, outcome_header, run_labels};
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
