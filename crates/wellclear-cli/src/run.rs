//! `wellclear run`: one scenario, a summary, and optionally every output.

use std::path::PathBuf;

use wellclear_core::guidance::GuidanceLaw;
use wellclear_core::vehicle::{VehicleConfig, VehicleModel};
use wellclear_io::scenario_file::{SensorTables, toml_key};
use wellclear_sim::RunSummary;

use wellclear_io::OutputFolder;

use crate::load::{Loaded, load_scenario};
use crate::names;
use crate::outputs::{TrajectoryArgs, check_trajectory_size, fly, prepare_out_dir, write_outputs};

/// Options of `wellclear run`.
#[derive(Debug, clap::Args)]
pub struct RunArgs {
    /// Scenario: a TOML file, `-` for stdin, or a built-in name (see
    /// `wellclear scenarios`).
    scenario: String,
    #[command(flatten)]
    choices: ScenarioChoices,
    #[command(flatten)]
    report: ReportArgs,
    /// Override a scenario key before running, e.g. `--set avoidance.shape=sphere`
    /// or `--set 'obstacle[0].safe_distance_m=[600.0,600.0,100.0]'` (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    overrides: Vec<String>,
}

/// What `run` and `airsim` may change of a loaded scenario.
#[derive(Debug, clap::Args)]
pub struct ScenarioChoices {
    /// Override the scenario's guidance law.
    #[arg(long, value_parser = names::guidance_law())]
    guidance: Option<GuidanceLaw>,
    /// Override the sensor noise seed, an integer in [0, 2^63 - 1].
    #[arg(long, allow_negative_numbers = true,
          value_parser = clap::value_parser!(u64).range(..=wellclear_sim::scenario::MAX_SEED))]
    seed: Option<u64>,
    /// Switch the paper sensor's noise off.
    #[arg(long)]
    no_noise: bool,
    /// Replace the scenario's sensors by these, with their defaults:
    /// `paper`, `position`, `adsb`, `camera`, `radar`, or several joined by
    /// `+` (`adsb+camera`).
    #[arg(long, value_name = "KIND[+KIND]", value_parser = names::sensor_set())]
    sensor: Option<wellclear_sense::kind::SensorSet>,
    /// Replace the scenario's vehicle by this model with its defaults:
    /// `double-integrator` (the paper's), `multirotor` or `fixed-wing`
    /// (`--set vehicle.KEY=VALUE` sets one of its settings instead).
    #[arg(long, value_name = "MODEL", value_parser = names::named::<VehicleModel>())]
    vehicle: Option<VehicleModel>,
}

impl ScenarioChoices {
    /// Applies the choices to `loaded`, checking the scenario again where
    /// they changed what was checked.
    pub fn apply(&self, loaded: &mut Loaded) -> anyhow::Result<()> {
        let scenario = &mut loaded.scenario;
        if let Some(guidance) = self.guidance {
            scenario.planner.law = guidance;
        }
        if let Some(seed) = self.seed {
            scenario.sensing.seed = seed;
        }
        if let Some(set) = &self.sensor {
            scenario.sensing.sensors = set
                .0
                .iter()
                .map(|kind| wellclear_sense::SensorConfig::default_of(*kind))
                .collect();
            // The scenario was checked with its own sensors.
            scenario
                .validate()
                .map_err(|e| crate::BadInput(format!("--sensor {set}: {e}")))?;
        }
        if let Some(model) = self.vehicle {
            scenario.vehicle = VehicleConfig::default_of(model);
            // Only the vehicle changed: its errors name the vehicle's or the
            // ownship's velocity, whose keys do not depend on the sensor tables.
            scenario.validate().map_err(|e| {
                let key = toml_key(e.field, SensorTables::Paper);
                crate::BadInput(format!(
                    "{}: --vehicle {model}: {key}: {}",
                    loaded.origin, e.reason
                ))
            })?;
        }
        if self.no_noise {
            loaded.scenario = loaded.scenario.clone().without_noise();
        }
        Ok(())
    }
}

/// How `run` and `airsim` report a run: the summary on stdout, as text or
/// JSON, and the files of an output folder.
#[derive(Debug, clap::Args)]
pub struct ReportArgs {
    /// Print the summary as one JSON object on stdout.
    #[arg(long)]
    json: bool,
    /// Write trajectory.csv, summary.json and plots into this folder.
    #[arg(long, value_name = "DIR")]
    out: Option<PathBuf>,
    #[command(flatten)]
    trajectory: TrajectoryArgs,
}

impl ReportArgs {
    /// The folder of `--out` (`None` without it), prepared once the
    /// trajectory is known to fit, before anything is flown.
    pub fn prepare(&self, loaded: &Loaded) -> anyhow::Result<Option<OutputFolder>> {
        let Some(dir) = &self.out else {
            return Ok(None);
        };
        check_trajectory_size(
            &loaded.scenario,
            &loaded.origin,
            self.trajectory.trajectory_every,
        )?;
        Ok(Some(prepare_out_dir(dir)?))
    }

    /// Whether the summary is printed as JSON (`--json`).
    pub fn is_json(&self) -> bool {
        self.json
    }

    /// One trajectory row every this many steps, recorded only for `--out`.
    pub fn record_every(&self) -> Option<u64> {
        self.out.as_ref().map(|_| self.trajectory.trajectory_every)
    }

    /// Prints the summary: JSON, or `preface` then the lines for a person.
    pub fn print(
        &self,
        summary: &RunSummary,
        implausible: &[String],
        preface: &str,
    ) -> anyhow::Result<()> {
        if self.json {
            crate::out!("{}\n", wellclear_io::output::summary_json(summary)?)?;
            return Ok(());
        }
        crate::out!("{preface}{}", human_summary(summary, implausible))?;
        if let Some(dir) = &self.out {
            crate::out!("outputs written to {}\n", dir.display())?;
        }
        Ok(())
    }
}

/// `wellclear run`: everything is checked (the scenario, the output folder,
/// the size of the trajectory) before the run, and every file is written
/// whole or not at all.
pub fn run(args: &RunArgs) -> anyhow::Result<()> {
    let mut loaded = load_scenario(&args.scenario, &args.overrides)?;
    args.choices.apply(&mut loaded)?;
    let folder = args.report.prepare(&loaded)?;
    loaded.print_warnings();
    let record_every = args.report.record_every();
    let flight = fly(&loaded.scenario, &loaded.origin, record_every, true)?;
    if let Some(folder) = folder {
        write_outputs(folder.path(), &loaded.scenario, &flight)?;
        folder.keep();
    }
    args.report.print(&flight.summary, &flight.implausible, "")
}

/// A few lines for a person: what flew, how it ended, what it cost, each
/// obstacle's closest approach, and the run's plausibility warnings (the
/// scenario's own warnings went to stderr when it was loaded).
fn human_summary(s: &RunSummary, implausible: &[String]) -> String {
    let mut out = format!("scenario {} ({})\n", s.scenario, s.label());
    if s.vehicle != wellclear_core::vehicle::VehicleModel::DoubleIntegrator {
        out.push_str(&format!("  vehicle {}\n", s.vehicle));
    }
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
        "  cost J = {:.3} m²/s³ (trapezoidal ∫‖u‖² dt), max |a| flown = {:.3} m/s², {} steps\n",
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
    for warning in implausible {
        out.push_str(&format!("  warning: {warning}\n"));
    }
    out
}
