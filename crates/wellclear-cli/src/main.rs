//! `wellclear`: the command line of the wellclear detect-and-avoid toolkit.
//!
//! A thin layer: it parses arguments, loads scenarios through
//! `wellclear-io`, runs them with `wellclear-sim` and prints or writes the
//! results. Exit codes: 0 success, 2 bad input or usage, 1 internal failure.
// Everything on stdout goes through `out!` (stdout.rs), which cannot
// panic on a closed pipe; clippy's `print_stdout` keeps it that way.

mod mc;
mod names;
mod probe;
mod progress;
mod stdout;

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::Context;
use clap::{Parser, Subcommand};
use wellclear_core::guidance::GuidanceLaw;
use wellclear_io::probe::ProbeError;
use wellclear_io::scenario_file::parse_scenario_with_overrides;
use wellclear_io::{BUILTINS, InputError, builtin, builtin_text};
use wellclear_sim::reproduction::{ReproductionRow, reproduce};
use wellclear_sim::scenario::ScenarioWarning;
use wellclear_sim::{NullObserver, RunSummary, Scenario, TrajectoryRecorder, run};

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
        action: Option<ScenariosAction>,
    },
    /// Run one scenario (a TOML file or a built-in name).
    Run(RunArgs),
    /// Reproduce the paper's scenarios S and D with SPN and SOR: the cost
    /// table over noise seeds, and the plots.
    Demo(DemoArgs),
    /// Batch conflict probe: a CSV of ownship/intruder states in, the
    /// violation now and the conflict interval out (CSV on stdout).
    Probe(probe::ProbeArgs),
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

#[derive(Debug, Subcommand)]
enum ScenariosAction {
    /// Print a built-in scenario as TOML.
    Show {
        /// Built-in name (S, D, H, A).
        name: String,
    },
}

#[derive(Debug, clap::Args)]
struct RunArgs {
    /// Scenario: a TOML file, or a built-in name (see `wellclear scenarios`).
    scenario: String,
    /// Override the scenario's guidance law.
    #[arg(long, value_parser = names::guidance_law())]
    guidance: Option<GuidanceLaw>,
    /// Override the sensor noise seed.
    #[arg(long)]
    seed: Option<u64>,
    /// Switch sensor noise off.
    #[arg(long)]
    no_noise: bool,
    /// Print the summary as one JSON object on stdout.
    #[arg(long)]
    json: bool,
    /// Write trajectory.csv, summary.json and plots into this folder.
    #[arg(long, value_name = "DIR")]
    out: Option<PathBuf>,
    /// Override a scenario key before running, e.g. `--set avoidance.shape=sphere`
    /// or `--set obstacle[0].safe_distance_m=[600.0,600.0,100.0]` (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    overrides: Vec<String>,
}

#[derive(Debug, clap::Args)]
struct DemoArgs {
    /// Output folder for plots and tables.
    #[arg(long, value_name = "DIR", default_value = "wellclear-out")]
    out: PathBuf,
    /// Number of noise seeds per scenario and law (at least 2).
    #[arg(long, default_value_t = 20, value_parser = clap::value_parser!(u64).range(2..=10_000))]
    seeds: u64,
    /// Built-in scenarios to run, comma-separated.
    #[arg(long, value_delimiter = ',', default_value = "S,D")]
    scenarios: Vec<String>,
    /// Override a scenario key in every scenario (repeatable); see `run --set`.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    overrides: Vec<String>,
}

/// An error caused by the user's input: exit code 2.
#[derive(Debug)]
struct BadInput(String);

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
        Command::Scenarios { action } => scenarios(action),
        Command::Run(args) => run_command(&args),
        Command::Demo(args) => demo(&args),
        Command::Probe(args) => probe::run(&args),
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

fn scenarios(action: Option<ScenariosAction>) -> anyhow::Result<()> {
    match action {
        None => {
            for (name, _) in BUILTINS {
                let (scenario, _) = builtin(name)
                    .context("built-in table is inconsistent")?
                    .with_context(|| format!("built-in {name} does not parse"))?;
                out!("{name:<3} {}\n", scenario.description)?;
            }
            Ok(())
        }
        Some(ScenariosAction::Show { name }) => {
            let text = builtin_text(&name).ok_or_else(|| BadInput(unknown_builtin(&name)))?;
            out!("{text}")?;
            Ok(())
        }
    }
}

fn unknown_builtin(name: &str) -> String {
    let names: Vec<&str> = BUILTINS.iter().map(|(n, _)| *n).collect();
    format!(
        "no built-in scenario named {name:?} (built-ins: {})",
        names.join(", ")
    )
}

/// Loads a scenario from a file path, or a built-in by name, with overrides.
fn resolve_scenario(
    argument: &str,
    overrides: &[String],
) -> anyhow::Result<(Scenario, Vec<ScenarioWarning>, String)> {
    let path = Path::new(argument);
    if path.is_file() {
        let (origin, text) = wellclear_io::scenario_file::read_input(path)?;
        let (scenario, warnings) = parse_scenario_with_overrides(&text, &origin, overrides)?;
        return Ok((scenario, warnings, origin));
    }
    if builtin_text(argument).is_some() {
        return resolve_builtin(argument, overrides);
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

fn resolve_builtin(
    name: &str,
    overrides: &[String],
) -> anyhow::Result<(Scenario, Vec<ScenarioWarning>, String)> {
    let text = builtin_text(name).ok_or_else(|| BadInput(unknown_builtin(name)))?;
    let origin = format!("built-in {}", name.to_uppercase());
    let (scenario, warnings) = parse_scenario_with_overrides(text, &origin, overrides)?;
    Ok((scenario, warnings, origin))
}

fn print_warnings(origin: &str, warnings: &[ScenarioWarning]) {
    for warning in warnings {
        eprintln!("warning: {origin}: {warning}");
    }
}

fn run_command(args: &RunArgs) -> anyhow::Result<()> {
    let (mut scenario, warnings, origin) = resolve_scenario(&args.scenario, &args.overrides)?;
    print_warnings(&origin, &warnings);
    if let Some(guidance) = args.guidance {
        scenario.planner.law = guidance;
    }
    if let Some(seed) = args.seed {
        scenario.sensor.seed = seed;
    }
    if args.no_noise {
        scenario = scenario.without_noise();
    }
    let summary = if let Some(dir) = &args.out {
        let mut recorder = TrajectoryRecorder::new();
        let summary = run(&scenario, &mut recorder).with_context(|| format!("running {origin}"))?;
        wellclear_io::write_run_outputs(dir, &scenario, &recorder.rows, &summary)
            .with_context(|| format!("writing outputs to {}", dir.display()))?;
        summary
    } else {
        run(&scenario, &mut NullObserver).with_context(|| format!("running {origin}"))?
    };
    if args.json {
        out!("{}\n", wellclear_io::output::summary_json(&summary)?)?;
    } else {
        out!("{}", human_summary(&summary))?;
        if let Some(dir) = &args.out {
            out!("outputs written to {}\n", dir.display())?;
        }
    }
    Ok(())
}

fn human_summary(s: &RunSummary) -> String {
    let mut out = format!(
        "scenario {} ({}, {}, seed {}, noise {})\n",
        s.scenario,
        s.guidance,
        s.shape,
        s.seed,
        if s.noise { "on" } else { "off" }
    );
    match s.arrival_error_m {
        Some(error) => out.push_str(&format!(
            "  {} the destination at t = {:.2} s, arrival error {:.3} m\n",
            if s.reached_destination {
                "reached"
            } else {
                "missed"
            },
            s.flight_time_s,
            error
        )),
        None => out.push_str(&format!(
            "  did not pass the destination before t = {:.2} s\n",
            s.flight_time_s
        )),
    }
    out.push_str(&format!(
        "  cost J = {:.3} m²/s³ (trapezoidal ∫‖u‖² dt), max |u| = {:.3} m/s², {} steps\n",
        s.cost, s.max_acceleration_mps2, s.steps
    ));
    match s.first_maneuver_time_s {
        Some(t) => out.push_str(&format!(
            "  maneuvered from t = {t:.2} s, {:.2} s on aiming points\n",
            s.maneuver_time_s
        )),
        None => out.push_str("  no maneuver\n"),
    }
    for o in &s.obstacles {
        out.push_str(&format!(
            "  {}: min normalized separation {:.4} at t = {:.2} s, min distance {:.1} m{}\n",
            o.id,
            o.min_normalized_separation,
            o.time_of_min_s,
            o.min_distance_m,
            if o.violated { " — VIOLATED" } else { "" }
        ));
    }
    out
}

fn demo(args: &DemoArgs) -> anyhow::Result<()> {
    let combos: Vec<(&str, GuidanceLaw)> = args
        .scenarios
        .iter()
        .flat_map(|s| {
            [
                (s.as_str(), GuidanceLaw::ProportionalNavigation),
                (s.as_str(), GuidanceLaw::OptimalRendezvous),
            ]
        })
        .collect();
    let runs_per_combo = 1 + args.seeds + 1;
    let bar = progress::Progress::new(
        runs_per_combo * combos.len() as u64,
        "runs",
        &format!("reproducing {}", args.scenarios.join(", ")),
    )?;
    let mut rows: Vec<ReproductionRow> = Vec::new();
    for (name, guidance) in &combos {
        let (mut scenario, warnings, origin) = resolve_builtin(name, &args.overrides)?;
        print_warnings(&origin, &warnings);
        scenario.planner.law = *guidance;
        let (row, _) = reproduce(&scenario, args.seeds, &|| bar.inc())
            .with_context(|| format!("reproducing {name}"))?;
        rows.push(row);
        // Plots of the scenario's own seed, with noise, as in the paper's figures.
        let mut recorder = TrajectoryRecorder::new();
        let summary = run(&scenario, &mut recorder)?;
        let dir = args
            .out
            .join(format!("{}-{}", scenario.name, summary.guidance));
        wellclear_io::write_run_outputs(&dir, &scenario, &recorder.rows, &summary)
            .with_context(|| format!("writing outputs to {}", dir.display()))?;
        bar.inc();
    }
    bar.finish();
    let table = wellclear_io::report::markdown_table(&rows);
    out!(
        "Reproduction of the paper's §4.1 ({} noise seeds; cost J = trapezoidal ∫‖u‖² dt, no ½, no terminal term){}\n\n",
        args.seeds,
        if args.overrides.is_empty() {
            String::new()
        } else {
            format!("; overrides: {}", args.overrides.join(" "))
        }
    )?;
    out!("{table}")?;
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("creating {}", args.out.display()))?;
    let table_path = args.out.join("reproduction.md");
    std::fs::write(&table_path, &table)
        .with_context(|| format!("writing {}", table_path.display()))?;
    let json_path = args.out.join("reproduction.json");
    std::fs::write(&json_path, serde_json::to_string_pretty(&rows)? + "\n")
        .with_context(|| format!("writing {}", json_path.display()))?;
    out!("\nplots and tables written to {}\n", args.out.display())?;
    Ok(())
}
