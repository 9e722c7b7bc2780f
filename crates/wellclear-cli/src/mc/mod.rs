//! `wellclear mc` and `wellclear mc merge`: their options, and how the
//! options make a configuration. The commands live one per file: `run`
//! (generated or replayed encounters), `inspect`, `merge`; `outputs` writes
//! what a run and a merge share.

mod inspect;
mod merge;
mod outputs;
mod run;

use std::path::PathBuf;

use wellclear_core::assessment::{AvoidanceShape, SafeTime, ThreatTime};
use wellclear_core::guidance::GuidanceLaw;
use wellclear_core::planner::{Arrival, Switching};
use wellclear_core::steering::{AvoidanceSpeed, Steering};
use wellclear_core::uncertainty::UncertaintyMode;
use wellclear_core::vehicle::{VehicleConfig, VehicleModel};
use wellclear_core::volume::Standard;
use wellclear_io::mc::load_mc_config_file;
use wellclear_mc::heading::MissionHeading;
use wellclear_mc::runner::Encounters;
use wellclear_mc::{McConfig, McError, Shard, SourceName};
use wellclear_sense::SensorKind;
use wellclear_sense::config::SensorConfig;

use crate::{BadInput, names};

pub use merge::merge;
pub use run::run;

/// `TEXT [default: VALUE]`, as clap prints a default: the value comes from
/// [`McConfig::default`], the one place defaults are set.
fn with_default(text: &str, default: impl std::fmt::Display) -> String {
    format!("{text} [default: {default}]")
}

fn joined<T: std::fmt::Display>(values: &[T]) -> String {
    values
        .iter()
        .map(ToString::to_string)
        .collect::<Vec<_>>()
        .join(",")
}

/// Options of `wellclear mc`; each overrides the `--config` file.
#[derive(Debug, clap::Args)]
pub struct McArgs {
    /// A TOML file with the same settings and more (see
    /// docs/monte-carlo.md); options given here override it.
    #[arg(long, value_name = "FILE")]
    config: Option<PathBuf>,
    #[arg(
        long,
        allow_negative_numbers = true,
        help = with_default("Number of encounters, at most 10^8", McConfig::default().encounters)
    )]
    encounters: Option<u64>,
    #[arg(
        long,
        value_parser = names::named::<SourceName>(),
        help = with_default("Intruder source", McConfig::default().model)
    )]
    model: Option<SourceName>,
    #[arg(
        long,
        allow_negative_numbers = true,
        help = with_default("Master seed, 0 to 2^63 - 1", McConfig::default().seed)
    )]
    seed: Option<u64>,
    #[arg(
        long,
        value_parser = names::guidance_law(),
        help = with_default("Guidance law", McConfig::default().guidance)
    )]
    guidance: Option<GuidanceLaw>,
    #[arg(
        long,
        value_name = "HZ",
        allow_negative_numbers = true,
        help = with_default(
            "Guidance and integration rate, in [10, 1000] Hz; the volumes are monitored at it too (the paper's 75 Hz; README, Performance: the risk ratios against the rate)",
            McConfig::default().rate_hz
        )
    )]
    rate_hz: Option<f64>,
    #[arg(
        long,
        value_parser = names::named::<AvoidanceShape>(),
        value_delimiter = ',',
        help = with_default(
            "Avoidance shapes, comma-separated; each is flown on every encounter, the first is the primary result",
            joined(&McConfig::default().shapes)
        )
    )]
    shape: Vec<AvoidanceShape>,
    #[arg(
        long,
        value_name = "X,Y,Z",
        value_delimiter = ',',
        num_args = 1,
        allow_hyphen_values = true,
        help = with_default(
            "Intruder safe distances X,Y,Z in m",
            joined(&McConfig::default().safe_distance_m)
        )
    )]
    safe_distance_m: Vec<f64>,
    /// Size the intruder's safe distances to contain this standard's
    /// cylinder (`nmac`, `astm-f3442`, `do365`: its DTHR and ZTHR), instead
    /// of `--safe-distance-m` [default: the configuration's, none]
    #[arg(
        long,
        value_name = "STANDARD",
        value_parser = names::named::<Standard>(),
        conflicts_with = "safe_distance_m"
    )]
    protect: Option<Standard>,
    #[arg(
        long,
        value_parser = names::named::<Steering>(),
        help = with_default(
            "How aiming points are steered to: `waypoint` (the paper's Eq. 24) or `velocity` (turn the velocity so the relative motion points at them)",
            McConfig::default().steering
        )
    )]
    steering: Option<Steering>,
    #[arg(
        long,
        value_parser = names::named::<AvoidanceSpeed>(),
        help = with_default(
            "The speed `--steering velocity` avoids at: `cruise` (the velocity only turned) or `within-limits` (any speed within the vehicle's limits, the least change of velocity)",
            McConfig::default().avoidance_speed
        )
    )]
    avoidance_speed: Option<AvoidanceSpeed>,
    #[arg(
        long,
        value_parser = names::named::<ThreatTime>(),
        help = with_default(
            "Which time of an encounter is compared with t_safe: `closest-approach` (the paper's) or `entry` into the volume",
            McConfig::default().threat_time
        )
    )]
    threat_time: Option<ThreatTime>,
    #[arg(
        long,
        value_parser = names::named::<SafeTime>(),
        help = with_default(
            "How t_safe is set: `constant` (the paper's, the configuration's t_safe_s) or `maneuver` (from the time the vehicle needs to clear the volume, times --safe-time-factor, at most t_safe)",
            McConfig::default().safe_time
        )
    )]
    safe_time: Option<SafeTime>,
    #[arg(
        long,
        value_name = "FACTOR",
        help = with_default(
            "Under --safe-time maneuver, how many times the least maneuver's time the ownship starts ahead, in [1, 10]",
            McConfig::default().safe_time_factor
        )
    )]
    safe_time_factor: Option<f64>,
    #[arg(
        long,
        value_parser = names::named::<Switching>(),
        help = with_default(
            "When to go back from an aiming point to the destination: `every-step` (re-assess every step), `latched` (hold the point until reached) or `hysteresis` (hold the velocity until the way back is clear)",
            McConfig::default().switching
        )
    )]
    switching: Option<Switching>,
    #[arg(
        long,
        value_name = "MARGIN",
        allow_negative_numbers = true,
        help = with_default(
            "Under --switching hysteresis, how far the way back must clear an avoided volume before the ownship turns back, a fraction of its size, in [0, 10]",
            McConfig::default().release_margin
        )
    )]
    release_margin: Option<f64>,
    #[arg(
        long,
        value_parser = names::named::<Arrival>(),
        help = with_default(
            "How the destination is flown to: `constant-speed` (the paper's) or `paced` (slowed down to the vehicle's climb and descent rates when needed)",
            McConfig::default().arrival
        )
    )]
    arrival: Option<Arrival>,
    /// Sensors of the mitigated runs, with their defaults: `paper`,
    /// `position`, `adsb`, `camera`, `radar`, or several joined by `+`
    /// (`adsb+camera`) [default: the configuration's, the paper sensor]
    #[arg(long, value_name = "KIND[+KIND]", value_parser = names::sensor_set())]
    sensor: Option<wellclear_sense::kind::SensorSet>,
    #[arg(
        long,
        allow_negative_numbers = true,
        help = with_default("Fraction of intruders carrying ADS-B Out, in [0, 1]", McConfig::default().equipage)
    )]
    equipage: Option<f64>,
    #[arg(
        long,
        value_parser = names::named::<UncertaintyMode>(),
        help = with_default(
            "How the track's uncertainty enters the criticality test",
            McConfig::default().uncertainty.mode
        )
    )]
    uncertainty: Option<UncertaintyMode>,
    /// The ownship's vehicle in both runs, with that model's defaults (a
    /// `[vehicle]` table of the `--config` file sets its settings):
    /// `double-integrator` (the paper's), `multirotor` or `fixed-wing`
    /// [default: the configuration's, the double integrator]
    #[arg(long, value_name = "MODEL", value_parser = names::named::<VehicleModel>())]
    vehicle: Option<VehicleModel>,
    /// The missions' heading: `uniform` over the compass, or degrees from
    /// north for every encounter (0: north, as before headings existed)
    /// [default: uniform]
    #[arg(
        long,
        value_name = "uniform|DEG",
        allow_hyphen_values = true,
        conflicts_with = "replay"
    )]
    heading: Option<MissionHeading>,
    #[arg(
        long,
        allow_negative_numbers = true,
        conflicts_with = "replay",
        help = with_default("The ownship's mission speed over ground, m/s", McConfig::default().mission.speed_mps)
    )]
    speed_mps: Option<f64>,
    /// Mean wind N,E,D, m/s (the air's velocity over ground)
    /// [default: still air]
    #[arg(
        long,
        value_name = "N,E,D",
        value_delimiter = ',',
        num_args = 1,
        allow_hyphen_values = true
    )]
    wind_mps: Vec<f64>,
    /// Gusts: σ per axis of the first-order Gauss–Markov gusts, m/s
    /// [default: 0, none]
    #[arg(long, allow_negative_numbers = true)]
    gust_sigma_mps: Option<f64>,
    /// Worker threads (they do not change the results) [default: all cores]
    #[arg(long, allow_negative_numbers = true)]
    threads: Option<usize>,
    /// Output folder: encounters.csv, summary.json, report.md, plots.
    #[arg(long, value_name = "DIR")]
    out: Option<PathBuf>,
    /// Print summary.json on stdout instead of the report.
    #[arg(long)]
    json: bool,
    /// Run only shard K of N (1-based): a contiguous block of encounters;
    /// run every K from 1 to N, then `mc merge` their folders.
    #[arg(long, value_name = "K/N")]
    shard: Option<String>,
    /// Also write the encounters run as JSON Lines, to share or replay.
    #[arg(long, value_name = "FILE")]
    save_encounters: Option<PathBuf>,
    /// Replay the encounters of a JSON Lines file (`-`: stdin) instead of
    /// generating them; the set gives their number and model.
    #[arg(long, value_name = "FILE", conflicts_with_all = ["encounters", "model"])]
    replay: Option<PathBuf>,
    /// Only fly encounter INDEX (repeatable) and write each of its runs
    /// (trajectory, summary, plots) to `<out>/encounter-INDEX/<run>/`.
    #[arg(
        long,
        value_name = "INDEX",
        requires = "out",
        allow_negative_numbers = true,
        conflicts_with_all = ["shard", "json", "save_encounters"]
    )]
    inspect: Vec<u64>,
    /// Thinning of the trajectories written (the worst encounter's, and
    /// those of `--inspect`).
    #[command(flatten)]
    trajectory: crate::outputs::TrajectoryArgs,
}

/// `wellclear mc merge`.
#[derive(Debug, clap::Args)]
pub struct MergeArgs {
    /// Shard output folders: every shard of one run, in any order.
    #[arg(required = true)]
    dirs: Vec<PathBuf>,
    /// Output folder of the merged run (not one of the shards').
    #[arg(long, value_name = "DIR")]
    out: PathBuf,
    /// The encounter set, when the shards replayed one (`-`: stdin).
    #[arg(long, value_name = "FILE")]
    replay: Option<PathBuf>,
    /// Print summary.json on stdout instead of the report.
    #[arg(long)]
    json: bool,
    /// Thinning of the worst encounter's trajectory.
    #[command(flatten)]
    trajectory: crate::outputs::TrajectoryArgs,
}

/// Refuses, before anything runs, trajectories above the size limit among
/// those a run in `range` may write (the worst encounter's): every
/// encounter of a generated run flies the configuration's mission, so one
/// stands for all; of a replayed set, the longest mission does, as the
/// size grows with the flight time only.
fn check_trajectories(
    config: &McConfig,
    encounters: Encounters<'_>,
    range: std::ops::Range<u64>,
    every: u64,
) -> anyhow::Result<()> {
    if range.is_empty() {
        return Ok(());
    }
    let index = match encounters {
        Encounters::Generated(_) => range.start,
        Encounters::Given(set) => set
            .iter()
            .filter(|e| range.contains(&e.index))
            .max_by(|a, b| {
                a.mission
                    .mission_time_s
                    .total_cmp(&b.mission.mission_time_s)
            })
            .map_or(range.start, |e| e.index),
    };
    let encounter = encounters.get(config, index).map_err(mc_error)?;
    let scenario = config
        .scenario(&encounter, config.shapes.first().copied())
        .map_err(mc_error)?;
    crate::outputs::check_trajectory_size(&scenario, &format!("encounter {index}"), every)
}

fn bad(message: impl Into<String>) -> anyhow::Error {
    BadInput(message.into()).into()
}

/// A Monte Carlo error: the user's (exit 2) unless a run itself failed.
fn mc_error(error: McError) -> anyhow::Error {
    match error {
        McError::Config { .. } | McError::Path { .. } | McError::Model(_) => bad(error.to_string()),
        other => other.into(),
    }
}

/// The configuration of `args`: the `--config` file's (or the defaults),
/// overridden by the options. With `--replay` the set gives the number of
/// encounters and their model, so a file that sets either is refused.
fn configure(args: &McArgs) -> anyhow::Result<McConfig> {
    let mut config = base_config(args)?;
    apply_encounter_options(args, &mut config);
    apply_flight_options(args, &mut config)?;
    apply_avoidance_options(args, &mut config)?;
    Ok(config)
}

/// The `--config` file's configuration, or the defaults: what the options
/// override.
fn base_config(args: &McArgs) -> anyhow::Result<McConfig> {
    Ok(match &args.config {
        Some(path) => {
            let file = load_mc_config_file(path)?;
            if args.replay.is_some()
                && let Some(key) = file
                    .keys
                    .iter()
                    .find(|k| *k == "encounters" || *k == "model")
            {
                return Err(bad(format!(
                    "{}: {key}: not with --replay (the set gives the encounters and their model)",
                    file.origin
                )));
            }
            file.config
        }
        None => McConfig::default(),
    })
}

/// The options of what is flown against what: the encounters, the
/// guidance, the volumes and the sensing.
fn apply_encounter_options(args: &McArgs, config: &mut McConfig) {
    if let Some(n) = args.encounters {
        config.encounters = n;
    }
    if let Some(model) = args.model {
        config.model = model;
    }
    if let Some(seed) = args.seed {
        config.seed = seed;
    }
    if let Some(guidance) = args.guidance {
        config.guidance = guidance;
    }
    if let Some(rate_hz) = args.rate_hz {
        config.rate_hz = rate_hz;
    }
    if !args.shape.is_empty() {
        config.shapes = args.shape.clone();
    }
    if let Some(set) = &args.sensor {
        // The paper sensor is the `[sensor]` table's; the others come with
        // their defaults.
        config.sensors = match set.0.as_slice() {
            [SensorKind::Paper] => Vec::new(),
            kinds => kinds.iter().map(|k| SensorConfig::default_of(*k)).collect(),
        };
    }
    if let Some(equipage) = args.equipage {
        config.equipage = equipage;
    }
    if let Some(mode) = args.uncertainty {
        config.uncertainty.mode = mode;
    }
}

/// The options of the ownship's flight: vehicle, heading, speed and wind.
fn apply_flight_options(args: &McArgs, config: &mut McConfig) -> anyhow::Result<()> {
    // A file's settings of the same model are kept; another model comes
    // with its defaults.
    if let Some(model) = args.vehicle
        && config.vehicle.model() != model
    {
        config.vehicle = VehicleConfig::default_of(model);
    }
    if let Some(heading) = args.heading {
        config.heading = heading;
    }
    if let Some(speed) = args.speed_mps {
        config.mission.speed_mps = speed;
    }
    if let Some(wind) = crate::names::ned_triple("--wind-mps", &args.wind_mps)? {
        config.wind.mean_ned_mps = wind.into();
    }
    if let Some(sigma) = args.gust_sigma_mps {
        config.wind.gust_sigma_mps = sigma;
    }
    Ok(())
}

/// The options of how the planner avoids: the protected volume, steering,
/// timing, switching and arrival.
fn apply_avoidance_options(args: &McArgs, config: &mut McConfig) -> anyhow::Result<()> {
    if let Some(standard) = args.protect {
        config.protect = Some(standard);
    }
    if let Some(steering) = args.steering {
        config.steering = steering;
    }
    if let Some(speed) = args.avoidance_speed {
        config.avoidance_speed = speed;
    }
    if let Some(threat_time) = args.threat_time {
        config.threat_time = threat_time;
    }
    if let Some(safe_time) = args.safe_time {
        config.safe_time = safe_time;
    }
    if let Some(factor) = args.safe_time_factor {
        config.safe_time_factor = factor;
    }
    if let Some(switching) = args.switching {
        config.switching = switching;
    }
    if let Some(margin) = args.release_margin {
        config.release_margin = margin;
    }
    if let Some(arrival) = args.arrival {
        config.arrival = arrival;
    }
    if !args.safe_distance_m.is_empty() {
        // A file's `protect` gives way to the command line's distances.
        config.protect = None;
        let [x, y, z] = args.safe_distance_m[..] else {
            return Err(bad(format!(
                "--safe-distance-m: expected X,Y,Z (3 values), got {}",
                args.safe_distance_m.len()
            )));
        };
        config.safe_distance_m = [x, y, z];
    }
    Ok(())
}

/// The `--shard` of a run of `encounters`: at most one shard per encounter,
/// so no shard is empty.
fn parse_shard(text: &str, encounters: u64) -> anyhow::Result<Shard> {
    let shard: Shard = text
        .parse()
        .map_err(|e: wellclear_mc::shard::ParseShardError| bad(format!("--shard {e}")))?;
    if shard.count > encounters {
        return Err(bad(format!(
            "--shard {text}: {} shards of {encounters} encounters would leave some empty",
            shard.count
        )));
    }
    Ok(shard)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shards_are_parsed_and_checked_against_the_run() {
        assert_eq!(
            parse_shard("2/8", 1000).unwrap(),
            Shard { index: 2, count: 8 }
        );
        assert_eq!(
            parse_shard("4/3", 10).unwrap_err().to_string(),
            "--shard 4/3: expected K/N with 1 <= K <= N"
        );
        assert!(
            parse_shard("1/9", 8)
                .unwrap_err()
                .to_string()
                .contains("leave some empty")
        );
    }

    #[test]
    fn help_shows_the_defaults_of_the_configuration() {
        assert_eq!(
            with_default("Seed", McConfig::default().seed),
            "Seed [default: 1]"
        );
        assert_eq!(
            joined(&McConfig::default().safe_distance_m),
            "609.6,609.6,76.2"
        );
    }
}
