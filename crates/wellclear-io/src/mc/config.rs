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
    load_mc_config_file(path).map(|file| file.config)
}

/// A Monte Carlo configuration file as read: the configuration, and which
/// of its top-level keys the file sets (the others took their defaults).
#[derive(Clone, Debug, PartialEq)]
pub struct McConfigFile {
    /// The file's name, as errors give it.
    pub origin: String,
    /// The configuration.
    pub config: McConfig,
    /// The top-level keys the file sets (`encounters`, `sensor`, …).
    pub keys: Vec<String>,
}

/// Reads a Monte Carlo configuration file, and the keys it sets.
///
/// ```
/// # let dir = std::env::temp_dir().join(format!("wellclear-doc-{}", std::process::id()));
/// # std::fs::create_dir_all(&dir).unwrap();
/// let path = dir.join("mc.toml");
/// std::fs::write(&path, "seed = 7\n[sensor]\nrate_hz = 10.0\n").unwrap();
/// let file = wellclear_io::mc::load_mc_config_file(&path).unwrap();
/// assert_eq!(file.config.seed, 7);
/// assert_eq!(file.keys, ["seed", "sensor"]);
/// # std::fs::remove_dir_all(&dir).unwrap();
/// ```
pub fn load_mc_config_file(path: &Path) -> Result<McConfigFile, InputError> {
    let (origin, text) = crate::scenario_file::read_input(path)?;
    let config = parse_mc_config(&text, &origin)?;
    // The text parsed as a configuration, so it is a table.
    let keys = text
        .parse::<toml::Table>()
        .map(|table| table.keys().cloned().collect())
        .unwrap_or_default();
    Ok(McConfigFile {
        origin,
        config,
        keys,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The example of docs/monte-carlo.md ("All keys and their defaults")
    /// is the default configuration.
    #[test]
    fn the_documented_defaults_are_the_defaults() {
        let doc = include_str!("../../../../docs/monte-carlo.md");
        let start = doc
            .find("All keys and their\ndefaults:\n\n```toml\n")
            .expect("the documented defaults");
        let text = &doc[start..];
        let text = &text[text.find("```toml\n").unwrap() + 8..];
        let text = &text[..text.find("```").unwrap()];
        assert_eq!(parse_mc_config(text, "docs").unwrap(), McConfig::default());
    }

    /// The vehicle and the wind read as in scenario files; a key of another
    /// vehicle model is refused, naming it.
    #[test]
    fn vehicle_wind_and_heading_keys() {
        let c = parse_mc_config(
            "heading = 45\n[vehicle]\nmodel = \"fixed-wing\"\nmax_bank_deg = 30.0\n[wind]\nvelocity_mps = [0.0, 5.0, 0.0]\n",
            "mc.toml",
        )
        .unwrap();
        assert_eq!(
            c.heading,
            wellclear_mc::heading::MissionHeading::Fixed(45.0)
        );
        assert_eq!(c.vehicle.model().to_string(), "fixed-wing");
        assert_eq!(c.wind.mean_ned_mps.y, 5.0);
        let e = parse_mc_config(
            "[vehicle]\nmodel = \"multirotor\"\nmax_bank_deg = 30.0\n",
            "mc.toml",
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("vehicle") && e.contains("max_bank_deg"), "{e}");
        let e = parse_mc_config("[wind]\nvelocity_mps = [1.0, 2.0]\n", "mc.toml")
            .unwrap_err()
            .to_string();
        assert!(e.contains("wind.velocity_mps"), "{e}");
        let e = parse_mc_config("heading = \"east\"\n", "mc.toml")
            .unwrap_err()
            .to_string();
        assert!(e.contains("heading") && e.contains("uniform"), "{e}");
    }
}
