//! `wellclear scenarios`: the built-ins, listed or shown as TOML (with
//! their sensing as comments).

use anyhow::Context;
use wellclear_io::scenario_file::sensing_comment;
use wellclear_io::{BUILTINS, builtin, builtin_text};

use crate::BadInput;
use crate::load::unknown_builtin;

/// What `wellclear scenarios` does.
#[derive(Debug, clap::Subcommand)]
pub enum ScenariosAction {
    /// Print a built-in scenario as TOML: every key of the format, the
    /// defaulted ones with their defaults, ready to copy and edit; then, as
    /// comments, its sensors with every setting, the tracker (with sensors
    /// other than the paper's), the uncertainty mode and the obstacles'
    /// sensing keys.
    Show {
        /// Built-in name (S, D, H, A).
        name: String,
    },
}

/// `wellclear scenarios [show NAME]`.
pub fn scenarios(action: Option<ScenariosAction>) -> anyhow::Result<()> {
    match action {
        None => {
            for (name, _) in BUILTINS {
                let (scenario, _) = builtin(name)
                    .context("built-in table is inconsistent")?
                    .with_context(|| format!("built-in {name} does not parse"))?;
                crate::out!("{name:<3} {}\n", scenario.description)?;
            }
            Ok(())
        }
        Some(ScenariosAction::Show { name }) => {
            let text = builtin_text(&name).ok_or_else(|| BadInput(unknown_builtin(&name)))?;
            let (scenario, _) = builtin(&name)
                .context("built-in table is inconsistent")?
                .with_context(|| format!("built-in {name} does not parse"))?;
            // The file, then its sensing as comments (the sensors with every
            // setting, the tracker, the uncertainty mode): still a file.
            crate::out!("{text}{}", sensing_comment(&scenario))?;
            Ok(())
        }
    }
}
