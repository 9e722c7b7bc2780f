//! `wellclear mavlink`: the companion computer on a MAVLink link to PX4 or
//! ArduPilot (ADS-B traffic in, avoidance set-points and COLLISION reports
//! out). Everything is checked before the link opens: a bad option exits
//! with 2, a link that cannot be opened or fails with 1.

use std::fs::File;
use std::io::Write;
use std::path::PathBuf;
use std::sync::atomic::AtomicBool;
use std::time::Duration;

use nalgebra::Point3;
use wellclear_core::geodetic::Geodetic;
use wellclear_core::vehicle::VehicleModel;
use wellclear_mavlink::companion::{
    Companion, CompanionOptions, CompanionStatus, Destination, SetpointKind,
};
use wellclear_mavlink::link::{Link, LinkAddress};
use wellclear_mavlink::modes::AutopilotKind;
use wellclear_mavlink::run::{MAX_CLOCK_SPEED, RunOptions, RunReport, run_companion};
use wellclear_mavlink::signing::SigningKey;
use wellclear_mavlink::wire::Wire;

use crate::BadInput;
use crate::names::ned_triple;

/// The farthest destination from home, m: beyond it the local flat-earth
/// frame the planner flies in bends by more than 0.1° (and no small UAV
/// flies a 100 km leg on one battery).
const MAX_DESTINATION_RANGE_M: f64 = 100_000.0;

/// Options of `wellclear mavlink`.
#[derive(Debug, clap::Args)]
pub struct MavlinkArgs {
    /// The link, as the mavlink crate spells it: `udpin:0.0.0.0:14540`
    /// (PX4 SITL's offboard port), `udpout:127.0.0.1:14580`,
    /// `tcpout:127.0.0.1:5760` (ArduPilot SITL), `tcpin:…`,
    /// `serial:/dev/ttyACM0:57600`.
    #[arg(long, value_name = "URL")]
    connect: String,
    /// The autopilot's firmware: `auto` reads it from its HEARTBEAT.
    #[arg(long, value_name = "auto|px4|ardupilot", default_value = "auto")]
    autopilot: String,
    /// Fly to this point instead of the current mission item:
    /// latitude and longitude in degrees, altitude AMSL in metres.
    #[arg(
        long,
        value_name = "LAT,LON,ALT_M",
        value_delimiter = ',',
        num_args = 1,
        allow_hyphen_values = true,
        conflicts_with = "destination_ned"
    )]
    destination_geo: Vec<f64>,
    /// Fly to this point instead of the current mission item: north,
    /// east, down from the home position, m.
    #[arg(
        long,
        value_name = "N,E,D",
        value_delimiter = ',',
        num_args = 1,
        allow_hyphen_values = true
    )]
    destination_ned: Vec<f64>,
    /// The vehicle's dynamics (default: from its HEARTBEAT's type).
    #[arg(long, value_name = "multirotor|fixed-wing",
          value_parser = crate::names::named::<VehicleModel>())]
    vehicle: Option<VehicleModel>,
    /// Send COLLISION and STATUSTEXT advisories only: never take over.
    #[arg(long)]
    advise_only: bool,
    /// The set-points a multirotor is flown with.
    #[arg(long, value_name = "KIND", default_value_t = SetpointKind::Velocity,
          value_parser = crate::names::named::<SetpointKind>())]
    setpoint: SetpointKind,
    /// Write every decision to FILE as JSON lines.
    #[arg(long, value_name = "FILE")]
    log: Option<PathBuf>,
    /// Stop after T seconds (companion time).
    #[arg(long, value_name = "T")]
    max_time_s: Option<f64>,
    /// Sign what is sent and drop unsigned or wrongly signed input (MAVLink
    /// 2 signing); FILE holds the 32-byte key as 64 hex digits.
    #[arg(long, value_name = "FILE")]
    signing_key: Option<PathBuf>,
    /// Simulated seconds per wall-clock second: the SITL's speed-up
    /// (PX4_SIM_SPEED_FACTOR, sim_vehicle.py --speedup), 1 on a vehicle.
    #[arg(long, value_name = "X", default_value_t = 1.0)]
    clock_speed: f64,
    /// How long opening a TCP link may take, s.
    #[arg(long, value_name = "S", default_value_t = 10.0)]
    connect_timeout_s: f64,
    /// Print the end-of-run summary as JSON.
    #[arg(long)]
    json: bool,
}

fn bad(message: String) -> anyhow::Error {
    BadInput(message).into()
}

fn autopilot_of(text: &str) -> anyhow::Result<Option<AutopilotKind>> {
    if text == "auto" {
        return Ok(None);
    }
    text.parse::<AutopilotKind>().map(Some).map_err(|_| {
        bad(format!(
            "--autopilot {text:?}: expected auto, px4 or ardupilot"
        ))
    })
}

fn destination_of(args: &MavlinkArgs) -> anyhow::Result<Option<Destination>> {
    if let Some([n, e, d]) = ned_triple("--destination-ned", &args.destination_ned)? {
        let range_m = (n * n + e * e + d * d).sqrt();
        if !(range_m <= MAX_DESTINATION_RANGE_M) {
            return Err(bad(format!(
                "--destination-ned {n},{e},{d}: {range_m:.0} m from home, beyond the {MAX_DESTINATION_RANGE_M:.0} m limit"
            )));
        }
        return Ok(Some(Destination::Ned(Point3::new(n, e, d))));
    }
    match args.destination_geo.as_slice() {
        [] => Ok(None),
        [lat, lon, alt] => {
            if !(alt.abs() <= 20_000.0) {
                return Err(bad(format!(
                    "--destination-geo {lat},{lon},{alt}: altitude {alt} m is outside ±20000 m"
                )));
            }
            let point = Geodetic::try_from_degrees(*lat, *lon, *alt)
                .map_err(|e| bad(format!("--destination-geo {lat},{lon},{alt}: {e}")))?;
            Ok(Some(Destination::Geo(point)))
        }
        values => Err(bad(format!(
            "--destination-geo: expected LAT,LON,ALT_M (3 numbers), got {}",
            values.len()
        ))),
    }
}

fn run_options_of(args: &MavlinkArgs) -> anyhow::Result<RunOptions> {
    if !(args.clock_speed > 0.0 && args.clock_speed <= MAX_CLOCK_SPEED) {
        return Err(bad(format!(
            "--clock-speed {}: must be in (0, {MAX_CLOCK_SPEED}]",
            args.clock_speed
        )));
    }
    if let Some(t) = args.max_time_s
        && !(t > 0.0 && t <= 1e7)
    {
        return Err(bad(format!("--max-time-s {t}: must be in (0, 1e7]")));
    }
    if !(args.connect_timeout_s > 0.0 && args.connect_timeout_s <= 600.0) {
        return Err(bad(format!(
            "--connect-timeout-s {}: must be in (0, 600]",
            args.connect_timeout_s
        )));
    }
    Ok(RunOptions {
        clock_speed: args.clock_speed,
        max_time_s: args.max_time_s,
        ..RunOptions::default()
    })
}

/// Everything `wellclear mavlink` needs, checked: exit 2 on any error.
struct Checked {
    address: LinkAddress,
    companion: CompanionOptions,
    run: RunOptions,
    key: Option<SigningKey>,
}

fn check(args: &MavlinkArgs) -> anyhow::Result<Checked> {
    let address: LinkAddress = args
        .connect
        .parse()
        .map_err(|e| bad(format!("--connect: {e}")))?;
    if args.vehicle == Some(VehicleModel::DoubleIntegrator) {
        return Err(bad(
            "--vehicle double-integrator: no autopilot flies it; expected multirotor or fixed-wing"
                .into(),
        ));
    }
    let key = args
        .signing_key
        .as_deref()
        .map(SigningKey::load)
        .transpose()
        .map_err(|e| bad(format!("--signing-key: {e}")))?;
    let companion = CompanionOptions {
        autopilot: autopilot_of(&args.autopilot)?,
        vehicle: args.vehicle,
        destination: destination_of(args)?,
        advise_only: args.advise_only,
        setpoint: args.setpoint,
        ..CompanionOptions::default()
    };
    Ok(Checked {
        address,
        companion,
        run: run_options_of(args)?,
        key,
    })
}

fn summary_json(report: &RunReport, status: &CompanionStatus) -> anyhow::Result<serde_json::Value> {
    let percentiles = |p: &wellclear_mavlink::run::Percentiles| {
        serde_json::json!({
            "count": p.count, "p50_us": p.p50_us, "p99_us": p.p99_us, "max_us": p.max_us,
        })
    };
    let rejected: serde_json::Map<String, serde_json::Value> = report
        .rejected
        .iter()
        .map(|(reason, n)| (reason.to_string(), (*n).into()))
        .collect();
    Ok(serde_json::json!({
        "end": report.end.to_string(),
        "time_s": report.time_s,
        "bytes_received": report.bytes_received,
        "frames_received": report.frames_received,
        "frames_sent": report.frames_sent,
        "frames_unsent": report.frames_unsent,
        "rejected": rejected,
        "decisions_logged": report.decisions_logged,
        "work": {
            "adsb": percentiles(&report.work.adsb),
            "tick": percentiles(&report.work.tick),
            "adsb_to_setpoint_p99_bound_us": report.work.adsb_to_setpoint_p99_bound_us(),
        },
        "companion": serde_json::to_value(status)?,
    }))
}

fn human_summary(report: &RunReport, status: &CompanionStatus) -> String {
    let rejected: u64 = report.rejected.iter().map(|(_, n)| *n).sum();
    let adsb_rejected: u64 = status.adsb_rejected.iter().map(|(_, n)| *n).sum();
    let failsafes: u64 = status.failsafes.iter().map(|(_, n)| *n).sum();
    format!(
        "ended ({}) at t = {:.1} s: {} frames in, {} out, {} rejected (bytes or frames), {} decisions logged\n\
         traffic: {} ADS-B reports accepted, {} rejected, {} tracks confirmed\n\
         control: {} takeovers, {} resumes, {} yields, {} failsafes, {} set-points, {} repositions, {} COLLISION reports\n\
         own work: ADS-B report p99 {:.1} µs, tick p99 {:.1} µs (ADS-B to set-point p99 ≤ {:.1} µs)\n",
        report.end,
        report.time_s,
        report.frames_received,
        report.frames_sent,
        rejected,
        report.decisions_logged,
        status.adsb_accepted,
        adsb_rejected,
        status.tracks_confirmed,
        status.takeovers,
        status.resumes,
        status.yields,
        failsafes,
        status.setpoints_sent,
        status.repositions_sent,
        status.collisions_sent,
        report.work.adsb.p99_us,
        report.work.tick.p99_us,
        report.work.adsb_to_setpoint_p99_bound_us(),
    )
}

/// `wellclear mavlink`.
pub fn run(args: &MavlinkArgs) -> anyhow::Result<()> {
    let checked = check(args)?;
    let mut companion =
        Companion::try_new(checked.companion.clone()).map_err(|e| bad(e.to_string()))?;
    let mut link = Link::open(
        &checked.address,
        Duration::from_secs_f64(args.connect_timeout_s),
    )?;
    // Created once the link is open, so that a link that cannot be opened
    // leaves no empty log behind.
    let mut log = match &args.log {
        Some(path) => Some(
            File::create(path)
                .map_err(|e| bad(format!("--log {}: cannot create: {e}", path.display())))?,
        ),
        None => None,
    };
    let mut wire = Wire::new(checked.companion.identity, checked.key);
    let stop = AtomicBool::new(false);
    let report = run_companion(
        &mut link,
        &mut wire,
        &mut companion,
        &checked.run,
        log.as_mut().map(|f| f as &mut dyn Write),
        &stop,
    )?;
    if args.json {
        let mut text = serde_json::to_string(&summary_json(&report, companion.status())?)?;
        text.push('\n');
        crate::stdout::write_stdout(&text)?;
    } else {
        crate::stdout::write_stdout(&human_summary(&report, companion.status()))?;
    }
    Ok(())
}
