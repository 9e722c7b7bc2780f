//! The built-in scenarios, embedded in the binary as TOML so that
//! `wellclear scenarios show NAME` prints a file users can copy and edit.

use wellclear_sim::Scenario;
use wellclear_sim::scenario::ScenarioWarning;

use crate::scenario_file::{InputError, parse_scenario};

/// Name and TOML text of every built-in scenario.
pub const BUILTINS: [(&str, &str); 4] = [
    ("S", include_str!("../scenarios/S.toml")),
    ("D", include_str!("../scenarios/D.toml")),
    ("H", include_str!("../scenarios/H.toml")),
    ("A", include_str!("../scenarios/A.toml")),
];

/// The TOML text of built-in `name` (case-insensitive).
pub fn builtin_text(name: &str) -> Option<&'static str> {
    BUILTINS
        .iter()
        .find(|(n, _)| n.eq_ignore_ascii_case(name))
        .map(|(_, text)| *text)
}

/// The parsed built-in `name` (case-insensitive), or `None` if there is none.
///
/// ```
/// let (s, _) = wellclear_io::builtin("S").unwrap().unwrap();
/// assert_eq!(s.obstacles.len(), 2);
/// assert!(wellclear_io::builtin("nope").is_none());
/// ```
pub fn builtin(name: &str) -> Option<Result<(Scenario, Vec<ScenarioWarning>), InputError>> {
    BUILTINS
        .iter()
        .find(|(n, _)| n.eq_ignore_ascii_case(name))
        .map(|(n, text)| parse_scenario(text, &format!("built-in {n}")))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_builtin_parses_without_warnings() {
        for (name, _) in BUILTINS {
            let (scenario, warnings) = builtin(name).unwrap().unwrap();
            assert_eq!(scenario.name, name);
            assert!(warnings.is_empty(), "{name}: {warnings:?}");
        }
    }

    #[test]
    fn paper_values_are_kept() {
        let (s, _) = builtin("s").unwrap().unwrap();
        assert_eq!(s.simulation.rate_hz, 75.0);
        assert_eq!(s.sensor.rate_hz, 15.0);
        assert_eq!(s.sensor.position_sigma_m, 5.0);
        assert_eq!(s.planner.assessment.t_safe_s, 60.0);
        let (d, _) = builtin("D").unwrap().unwrap();
        assert_eq!(d.obstacles[0].state_at(0.0).1.x, -41.0);
    }
}
