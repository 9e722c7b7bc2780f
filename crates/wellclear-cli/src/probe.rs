//! `wellclear probe`: arguments, and the input file or stdin.

use std::path::PathBuf;

use wellclear_core::volume::Standard;
use wellclear_io::InputError;
use wellclear_io::probe::ProbeOptions;

#[derive(Debug, clap::Args)]
pub(crate) struct ProbeArgs {
    /// Well-clear standard: astm-f3442 (2000 ft / 250 ft), do365 (DO-365
    /// DWC, Phase I) or nmac (500 ft / 100 ft).
    #[arg(long, value_parser = crate::names::named::<Standard>())]
    standard: Standard,
    /// Lookahead of the conflict interval, s (> 0).
    #[arg(long, default_value_t = 180.0, allow_negative_numbers = true)]
    lookahead_s: f64,
    /// Input CSV (`-` for stdin).
    states: PathBuf,
}

pub(crate) fn run(args: &ProbeArgs) -> anyhow::Result<()> {
    let options = ProbeOptions {
        lookahead_s: args.lookahead_s,
        ..ProbeOptions::default()
    };
    let stdout = stdout_file()?;
    if args.states.as_os_str() == "-" {
        wellclear_io::probe::probe(std::io::stdin(), "stdin", args.standard, &options, stdout)?;
    } else {
        let origin = args.states.display().to_string();
        let file = std::fs::File::open(&args.states).map_err(|source| InputError::Read {
            origin: origin.clone(),
            source,
        })?;
        wellclear_io::probe::probe(file, &origin, args.standard, &options, stdout)?;
    }
    Ok(())
}

/// Stdout as a file, on Unix: the probe writes its result in big blocks,
/// which the line-buffered `Stdout` would split at line ends.
#[cfg(unix)]
fn stdout_file() -> anyhow::Result<std::fs::File> {
    use std::os::fd::AsFd;
    Ok(std::fs::File::from(
        std::io::stdout().as_fd().try_clone_to_owned()?,
    ))
}

#[cfg(not(unix))]
fn stdout_file() -> anyhow::Result<std::io::StdoutLock<'static>> {
    Ok(std::io::stdout().lock())
}
