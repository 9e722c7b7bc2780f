//! The Monte Carlo configuration file (TOML).

use std::path::Path;

use wellclear_mc::McConfig;

use crate::scenario_file::InputError;

/// Parses a Monte Carlo configuration (TOML; keys as [`McConfig`], unknown
/// keys are errors, missing ones take the defaults).
///
/// ```
/// let c = wellclear_io::mc::parse_mc_config("encounters = 50\nmodel = \"geometric\"\nshapes = [\"sphere\"]", "mc.toml").unwrap();
/// assert_eq!(c.encounters, 50);
/// let e = wellclear_io::mc::parse_mc_config("encounterz = 50", "mc.toml").unwrap_err();
/// assert!(e.to_string().starts_with("mc.toml:1:1: encounterz: unknown field"));
/// ```
pub fn parse_mc_config(text: &str, origin: &str) -> Result<McConfig, InputError> {
    crate::scenario_file::deserialize_toml(text, origin)
}

/// Reads a Monte Carlo configuration file.
pub fn load_mc_config(path: &Path) -> Result<McConfig, InputError> {
    let (origin, text) = crate::scenario_file::read_input(path)?;
    parse_mc_config(&text, &origin)
}
