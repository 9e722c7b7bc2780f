//! Scenarios named on the command line: a TOML file, `-` (stdin), or a
//! built-in, with `--set` overrides.

use std::io::Read;
use std::path::Path;

use wellclear_io::scenario_file::parse_scenario_with_overrides;
use wellclear_io::{BUILTINS, InputError, builtin_text};
use wellclear_sim::Scenario;
use wellclear_sim::scenario::ScenarioWarning;

use crate::BadInput;

/// A validated scenario, its warnings, and its name in messages (the file,
/// `stdin` or `built-in S`).
pub struct Loaded {
    /// The scenario.
    pub scenario: Scenario,
    /// Its warnings (not yet printed).
    pub warnings: Vec<ScenarioWarning>,
    /// Where it came from.
    pub origin: String,
}

impl Loaded {
    /// Prints the warnings on stderr, one line each.
    pub fn print_warnings(&self) {
        for warning in &self.warnings {
            eprintln!("warning: {}: {warning}", self.origin);
        }
    }
}

/// The message for a name that is no built-in.
pub fn unknown_builtin(name: &str) -> String {
    let names: Vec<&str> = BUILTINS.iter().map(|(n, _)| *n).collect();
    format!(
        "no built-in scenario named {name:?} (built-ins: {})",
        names.join(", ")
    )
}

/// Loads a scenario from a file path, `-` (stdin) or a built-in name, with
/// overrides.
pub fn load_scenario(argument: &str, overrides: &[String]) -> anyhow::Result<Loaded> {
    if argument == "-" {
        let mut text = String::new();
        std::io::stdin()
            .lock()
            .read_to_string(&mut text)
            .map_err(|source| InputError::Read {
                origin: "stdin".to_owned(),
                source,
            })?;
        return parse("stdin".to_owned(), &text, overrides);
    }
    let path = Path::new(argument);
    if path.is_file() {
        let (origin, text) = wellclear_io::scenario_file::read_input(path)?;
        return parse(origin, &text, overrides);
    }
    if builtin_text(argument).is_some() {
        return load_builtin(argument, overrides);
    }
    Err(BadInput(if path.exists() {
        format!("{argument}: not a regular file")
    } else {
        format!(
            "{argument}: no such file, and {}",
            unknown_builtin(argument)
        )
    })
    .into())
}

/// Loads built-in `name` (case-insensitive) with overrides.
pub fn load_builtin(name: &str, overrides: &[String]) -> anyhow::Result<Loaded> {
    let text = builtin_text(name).ok_or_else(|| BadInput(unknown_builtin(name)))?;
    parse(format!("built-in {}", name.to_uppercase()), text, overrides)
}

fn parse(origin: String, text: &str, overrides: &[String]) -> anyhow::Result<Loaded> {
    let (scenario, warnings) = parse_scenario_with_overrides(text, &origin, overrides)?;
    Ok(Loaded {
        scenario,
        warnings,
        origin,
    })
}
