//! The built-in scenarios, embedded in the binary as TOML so that
//! `wellclear scenarios show NAME` prints a file users can copy and edit.

use wellclear_sim::Scenario;
use wellclear_sim::scenario::ScenarioWarning;

use crate::scenario_file::{InputError, parse_scenario};

/// Name and TOML text of every built-in scenario.
pub const BUILTINS: [(&str, &str); 5] = [
    ("S", include_str!("../scenarios/S.toml")),
    ("D", include_str!("../scenarios/D.toml")),
    ("H", include_str!("../scenarios/H.toml")),
    ("A", include_str!("../scenarios/A.toml")),
    ("O", include_str!("../scenarios/O.toml")),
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
        // The paper's sensor, from the [sensor] table, as before issue 8.
        let paper = wellclear_sense::config::PaperSensor {
            rate_hz: 15.0,
            position_sigma_m: 5.0,
            velocity_sigma_mps: 0.0,
            extrapolate: true,
        };
        assert_eq!(
            s.sensing,
            wellclear_sim::scenario::SensingConfig::paper(paper, 1)
        );
        assert_eq!(s.planner.assessment.t_safe_s, 60.0);
        let (d, _) = builtin("D").unwrap().unwrap();
        assert_eq!(d.obstacles[0].state_at(0.0).1.x, -41.0);
    }

    /// Every built-in flies the paper's sensor at the paper's settings,
    /// with the paper's criticality test (no uncertainty) and sensed,
    /// ADS-B-equipped obstacles of the default wingspan: the keys of issue
    /// 8 at their defaults, so the reproduction is unchanged.
    #[test]
    fn builtins_keep_the_paper_sensing() {
        for (name, _) in BUILTINS {
            let (s, _) = builtin(name).unwrap().unwrap();
            let paper = s.sensing.as_paper().copied();
            assert_eq!(
                paper,
                Some(wellclear_sense::config::PaperSensor::default()),
                "{name}"
            );
            assert_eq!(s.sensing.seed, 1, "{name}");
            assert_eq!(
                s.planner.assessment.uncertainty,
                wellclear_core::uncertainty::UncertaintyOptions::default(),
                "{name}"
            );
            for o in &s.obstacles {
                assert_eq!(
                    o.wingspan_m,
                    wellclear_sim::scenario::ObstacleConfig::DEFAULT_WINGSPAN_M
                );
                assert!(o.adsb_equipped && !o.known, "{name}");
            }
        }
    }
}
