//! `wellclear`: the command line of the wellclear detect-and-avoid toolkit.
//!
//! A thin layer: it parses arguments, loads scenarios through
//! `wellclear-io`, runs them with `wellclear-sim` and prints or writes the
//! results. Exit codes: 0 success, 2 bad input or usage, 1 internal failure.
// Everything on stdout goes through `out!` (stdout.rs), which cannot
// panic on a closed pipe; clippy's `print_stdout` keeps it that way.

mod airsim;
mod demo;
mod load;
mod mavlink;
mod mc;
mod names;
mod outputs;
mod probe;
mod progress;
mod run;
mod scenarios;
mod stdout;
mod track;

use std::process::ExitCode;

use clap::{Parser, Subcommand};
use wellclear_io::InputError;
use wellclear_io::probe::ProbeError;

/// Detect-and-avoid guidance that keeps a UAV well clear of obstacles and
/// intruders (safety ellipsoid + SPN/SOR), with the paper's simulator.
#[derive(Debug, Parser)]
#[command(name = "wellclear", version, about, long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// List the built-in scenarios, or print one as TOML.
    Scenarios {
        #[command(subcommand)]
        action: Option<scenarios::ScenariosAction>,
    },
    /// Run one scenario (a TOML file, `-` for stdin, or a built-in name).
    Run(run::RunArgs),
    /// Reproduce the paper's scenarios S and D with SPN and SOR: the cost
    /// table over noise seeds, and the plots.
    Demo(demo::DemoArgs),
    /// Batch conflict probe: a CSV of ownship/intruder states in, the
    /// violation now and the conflict interval out (CSV on stdout).
    Probe(probe::ProbeArgs),
    /// Track recorded measurements: a CSV of position, ADS-B, camera and
    /// radar measurements in, track states out (CSV on stdout or --out).
    Track(track::TrackArgs),
    /// Fly a scenario in AirSim, Colosseum or Cosys-AirSim (the paper's H
    /// and A), the ownship an AirSim multirotor.
    Airsim(Box<airsim::AirSimArgs>),
    /// Be the companion computer of a PX4 or ArduPilot autopilot over
    /// MAVLink: ADS-B traffic in, avoidance set-points and COLLISION
    /// reports out.
    Mavlink(Box<mavlink::MavlinkArgs>),
    /// Monte Carlo safety evaluation: NMAC and loss-of-well-clear risk ratios
    /// over many encounters, unmitigated against mitigated.
    #[command(args_conflicts_with_subcommands = true)]
    Mc {
        #[command(subcommand)]
        action: Option<McAction>,
        #[command(flatten)]
        args: Box<mc::McArgs>,
    },
}

#[derive(Debug, Subcommand)]
enum McAction {
    /// Combine shard outputs into one output folder.
    Merge(mc::MergeArgs),
}

/// An error caused by the user's input: exit code 2.
#[derive(Debug)]
pub struct BadInput(pub String);

impl std::fmt::Display for BadInput {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for BadInput {}

fn is_bad_input(error: &anyhow::Error) -> bool {
    error.chain().any(|cause| {
        cause.is::<BadInput>()
            || cause.is::<InputError>()
            || cause
                .downcast_ref::<ProbeError>()
                .is_some_and(ProbeError::is_bad_input)
    })
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Scenarios { action } => scenarios::scenarios(action),
        Command::Run(args) => run::run(&args),
        Command::Demo(args) => demo::demo(&args),
        Command::Probe(args) => probe::run(&args),
        Command::Track(args) => track::run(&args),
        Command::Airsim(args) => airsim::run(&args),
        Command::Mavlink(args) => mavlink::run(&args),
        Command::Mc { action: None, args } => mc::run(&args),
        Command::Mc {
            action: Some(McAction::Merge(args)),
            ..
        } => mc::merge(&args),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        // The reader went away (`wellclear demo | head -1`): a quiet end.
        Err(error) if stdout::is_closed_pipe(&error) => ExitCode::SUCCESS,
        Err(error) => {
            eprintln!("error: {}", stdout::one_line(&error));
            if is_bad_input(&error) {
                ExitCode::from(2)
            } else {
                ExitCode::from(1)
            }
        }
    }
}
