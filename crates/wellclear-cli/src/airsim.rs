//! `wellclear airsim`: a scenario flown in AirSim, Colosseum or
//! Cosys-AirSim, the ownship an AirSim multirotor, with the sensing,
//! planner and metrics of `wellclear run`.

use std::net::ToSocketAddrs;
use std::time::Duration;

use anyhow::Context;
use nalgebra::Vector3;
use wellclear_airsim::bridge::{
    AirSimOptions, AirSimRun, DEFAULT_ORIGIN_NED_M, DetectionAddress, DetectionReceiver,
    DetectionReport, IntruderKind, Placement, check_scenario, detection_camera, fly_in_airsim_with,
};
use wellclear_airsim::client::AirSimClient;
use wellclear_airsim::rpc::DEFAULT_PORT;
use wellclear_core::named::Named;

use crate::BadInput;
use crate::load::load_scenario;
use crate::run::{ReportArgs, ScenarioChoices};

/// The longest take-off, s (AirSim's Python client's default).
const TAKEOFF_TIMEOUT_S: f64 = 20.0;

/// Options of `wellclear airsim`.
#[derive(Debug, clap::Args)]
pub struct AirSimArgs {
    /// AirSim's RPC address, `HOST:PORT`.
    #[arg(long, default_value_t = format!("127.0.0.1:{DEFAULT_PORT}"))]
    address: String,
    /// Scenario: a TOML file, `-` for stdin, or a built-in name (the
    /// paper's `H` and `A`).
    #[arg(long)]
    scenario: String,
    #[command(flatten)]
    choices: ScenarioChoices,
    /// The ownship's vehicle in AirSim's settings.json (default: its first).
    #[arg(long, value_name = "NAME", default_value = "")]
    vehicle_name: String,
    /// The names in AirSim of the scenario's obstacles, in order
    /// (comma-separated); obstacles beyond them are avoided but not shown.
    #[arg(long, value_name = "NAME[,NAME]", value_delimiter = ',')]
    intruder_name: Vec<String>,
    /// Whether the intruders are settings.json vehicles or scene objects.
    #[arg(long, value_name = "KIND", default_value_t = IntruderKind::Vehicle,
          value_parser = crate::names::named::<IntruderKind>())]
    intruder: IntruderKind,
    /// Pause AirSim and advance it one guidance step at a time
    /// (reproducible, independent of the wall clock).
    #[arg(long)]
    lockstep: bool,
    /// Where the scenario's origin lies in AirSim's world, NED from the
    /// PlayerStart, m [default: 0,0,-40, 40 m above it].
    #[arg(
        long,
        value_name = "N,E,D",
        value_delimiter = ',',
        num_args = 1,
        allow_hyphen_values = true
    )]
    origin_ned: Vec<f64>,
    /// How long the ownship flies its initial velocity before the run, s.
    #[arg(long, value_name = "S", default_value_t = 5.0)]
    run_up_s: f64,
    /// The time constant of AirSim's velocity loop, s: the planner's
    /// acceleration u is sent as the velocity v + u·S (default: the
    /// scenario's multirotor's response_time_s, 0.67 s).
    #[arg(long, value_name = "S")]
    velocity_response_s: Option<f64>,
    /// Take the intruder detections from an external tracker, as JSON
    /// datagrams {"time_s", "azimuth_rad", "elevation_rad", "range_m"?}
    /// (AirSim's clock, world NED angles) on this UDP port, instead of the
    /// scenario's first camera's model (docs/airsim.md); `udp:PORT` listens
    /// on 127.0.0.1.
    #[arg(long, value_name = "udp:[HOST:]PORT")]
    detections: Option<String>,
    /// Time-out of each RPC, s; the take-off, which AirSim answers when it
    /// is done, is given 90 % of it, at most 20 s.
    #[arg(long, value_name = "S", default_value_t = 30.0)]
    timeout_s: f64,
    #[command(flatten)]
    report: ReportArgs,
    /// Override a scenario key before running (repeatable), as `run --set`.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    overrides: Vec<String>,
}

/// Refuses bad options (exit 2) before anything connects.
fn options_of(args: &AirSimArgs) -> anyhow::Result<(AirSimOptions, Duration)> {
    if args.address.to_socket_addrs().is_err() {
        return Err(BadInput(format!(
            "--address {:?}: not HOST:PORT (e.g. 127.0.0.1:{DEFAULT_PORT})",
            args.address
        ))
        .into());
    }
    if !(args.timeout_s.is_finite() && args.timeout_s > 0.0 && args.timeout_s <= 3600.0) {
        return Err(BadInput(format!(
            "--timeout-s {}: must be in (0, 3600]",
            args.timeout_s
        ))
        .into());
    }
    let origin = Vector3::from(
        crate::names::ned_triple("--origin-ned", &args.origin_ned)?.unwrap_or(DEFAULT_ORIGIN_NED_M),
    );
    if !origin.iter().all(|x| x.is_finite() && x.abs() <= 1e6) {
        return Err(BadInput(format!(
            "--origin-ned {},{},{}: each must be finite and within 1000 km",
            origin.x, origin.y, origin.z
        ))
        .into());
    }
    if let Some(name) = args.intruder_name.iter().find(|n| n.is_empty()) {
        return Err(BadInput(format!("--intruder-name {name:?}: an empty name")).into());
    }
    let options = AirSimOptions {
        vehicle_name: args.vehicle_name.clone(),
        intruder_names: args.intruder_name.clone(),
        intruder_kind: args.intruder,
        lockstep: args.lockstep,
        placement: Placement {
            origin_ned_m: origin,
        },
        run_up_s: args.run_up_s,
        velocity_response_s: args.velocity_response_s,
        takeoff_timeout_s: TAKEOFF_TIMEOUT_S.min(0.9 * args.timeout_s),
        record_every: args.report.record_every(),
    };
    Ok((options, Duration::from_secs_f64(args.timeout_s)))
}

/// `wellclear airsim`: checks everything it can (scenario, options, the
/// output folder) before connecting; a link that fails mid-run still writes
/// the outputs of the steps flown, marked incomplete, and exits with 1.
pub fn run(args: &AirSimArgs) -> anyhow::Result<()> {
    let mut loaded = load_scenario(&args.scenario, &args.overrides)?;
    args.choices.apply(&mut loaded)?;
    let (options, timeout) = options_of(args)?;
    check_scenario(&loaded.scenario, &options)
        .map_err(|e| BadInput(format!("{}: {e}", loaded.origin)))?;
    let detections = detections_of(args, &loaded)?;
    let folder = args.report.prepare(&loaded)?;
    loaded.print_warnings();
    let mut client = AirSimClient::connect(&args.address, timeout)
        .with_context(|| format!("connecting to AirSim at {}", args.address))?;
    let flown = fly_in_airsim_with(&mut client, &loaded.scenario, &options, detections)
        .with_context(|| format!("flying {} in AirSim", loaded.origin))?;
    if let Some(folder) = folder {
        wellclear_io::write_run_outputs(
            folder.path(),
            &loaded.scenario,
            &flown.rows,
            &flown.summary,
        )
        .with_context(|| format!("writing outputs to {}", folder.path().display()))?;
        if flown.detections.is_some() {
            let path = folder.path().join("summary.json");
            let text = serde_json::to_string_pretty(&summary_value(&flown)?)? + "\n";
            wellclear_io::atomic::write_atomically(&path, text.as_bytes())
                .with_context(|| format!("writing {}", path.display()))?;
        }
        folder.keep();
    }
    let mut preface = format!(
        "AirSim server version {} ({})\n",
        client.server_version(),
        client.flavour()
    );
    match &flown.detections {
        Some(_) if args.report.is_json() => {
            crate::out!(
                "{}\n",
                serde_json::to_string_pretty(&summary_value(&flown)?)?
            )?;
        }
        detections => {
            if let Some(report) = detections {
                preface.push_str(&detections_line(report));
            }
            args.report
                .print(&flown.summary, &flown.implausible, &preface)?;
        }
    }
    match &flown.summary.incomplete {
        Some(why) => Err(anyhow::anyhow!("the run is incomplete: {why}")),
        None => Ok(()),
    }
}

/// The `--detections` socket, bound before anything connects (a bad
/// address, a port in use or a scenario without a camera is exit 2).
fn detections_of(
    args: &AirSimArgs,
    loaded: &crate::load::Loaded,
) -> anyhow::Result<Option<DetectionReceiver>> {
    let Some(text) = &args.detections else {
        return Ok(None);
    };
    let address: DetectionAddress = text
        .parse()
        .map_err(|e| BadInput(format!("--detections {e}")))?;
    detection_camera(&loaded.scenario).map_err(|e| BadInput(format!("{}: {e}", loaded.origin)))?;
    let receiver =
        DetectionReceiver::bind(&address).map_err(|e| BadInput(format!("--detections {e}")))?;
    Ok(Some(receiver))
}

/// The run's summary with its `detections` (their counts per reason).
fn summary_value(flown: &AirSimRun) -> anyhow::Result<serde_json::Value> {
    let mut value = serde_json::to_value(&flown.summary)?;
    if let (Some(report), Some(object)) = (&flown.detections, value.as_object_mut()) {
        let counts = &report.counts;
        let rejected: serde_json::Map<String, serde_json::Value> = counts
            .rejected
            .iter()
            .map(|(reason, n)| (reason.name().to_owned(), (*n).into()))
            .collect();
        object.insert(
            "detections".to_owned(),
            serde_json::json!({
                "address": report.address,
                "clock_origin_s": report.clock_origin_s,
                "received": counts.received,
                "accepted": counts.accepted,
                "pending": counts.pending,
                "rejected": rejected,
            }),
        );
    }
    Ok(value)
}

/// The human summary's line of the detections.
fn detections_line(report: &DetectionReport) -> String {
    let counts = &report.counts;
    let rejected: Vec<String> = counts
        .rejected
        .iter()
        .filter(|(_, n)| **n > 0)
        .map(|(reason, n)| format!("{reason} {n}"))
        .collect();
    format!(
        "detections on {}: {} received, {} to the tracker, {} rejected{}\n",
        report.address,
        counts.received,
        counts.accepted,
        counts.rejected_total(),
        if rejected.is_empty() {
            String::new()
        } else {
            format!(" ({})", rejected.join(", "))
        }
    )
}
