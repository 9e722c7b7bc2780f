//! `wellclear-autopilot-standin`: the in-repo autopilot stand-in (PX4-like
//! or ArduPilot-like MAVLink over UDP, wellclear's vehicle dynamics, ADS-B
//! traffic, injected faults), for tests and demos without SITL.
//!
//! Prints `listening on ADDR` once bound, runs for `--duration-s` of sim
//! time, then prints its report as one line of JSON. Bad arguments: exit 2
//! with one line on standard error; a socket that cannot be bound: exit 1.

use std::io::Write;
use std::net::{SocketAddr, ToSocketAddrs};
use std::path::PathBuf;
use std::process::ExitCode;

use clap::Parser;
use wellclear_core::vehicle::VehicleModel;
use wellclear_mavlink::link::LinkAddress;
use wellclear_mavlink::modes::{AutopilotKind, FlightMode};
use wellclear_mavlink::signing::SigningKey;
use wellclear_mavlink::standin::{Faults, StandIn, StandInOptions, TrafficPlan};

/// The program's name in messages.
const NAME: &str = "wellclear-autopilot-standin";

/// The faults `--fault` names.
const FAULTS: [&str; 8] = [
    "garbage",
    "bad-crc",
    "unknown-messages",
    "nan-fields",
    "out-of-range",
    "duplicate-icao",
    "on-ownship",
    "deny-mode-changes",
];

/// The autopilot stand-in: PX4-like or ArduPilot-like MAVLink over UDP on
/// wellclear's vehicle dynamics, with ADS-B traffic and injected faults.
#[derive(Debug, Parser)]
#[command(version)]
struct Cli {
    /// Listen on this UDP address (IP:PORT, port 0 picks one) and answer
    /// the last peer heard from.
    #[arg(long, value_name = "ADDR", required_unless_present = "connect", conflicts_with = "connect", value_parser = socket_address)]
    listen: Option<SocketAddr>,
    /// Send to this UDP address (IP:PORT) from an ephemeral port.
    #[arg(long, value_name = "ADDR", value_parser = socket_address)]
    connect: Option<SocketAddr>,
    /// `px4` or `ardupilot`.
    #[arg(long, default_value = "px4")]
    autopilot: AutopilotKind,
    /// `multirotor` or `fixed-wing`.
    #[arg(long, default_value = "multirotor", value_parser = vehicle)]
    vehicle: VehicleModel,
    /// `none`, `head-on`, `crossing` or `many:N`.
    #[arg(long, default_value = "head-on")]
    traffic: TrafficPlan,
    /// Sim seconds per wall second.
    #[arg(long, default_value_t = 1.0)]
    clock_speed: f64,
    /// Sim time to run, s.
    #[arg(long, default_value_t = 120.0)]
    duration_s: f64,
    /// Sign everything sent and drop unsigned input, with this key (64 hex
    /// digits).
    #[arg(long, value_name = "FILE")]
    signing_key: Option<PathBuf>,
    /// Faults to inject (repeatable, or comma-separated): garbage,
    /// bad-crc, unknown-messages, nan-fields, out-of-range, duplicate-icao,
    /// on-ownship, deny-mode-changes.
    #[arg(long = "fault", value_name = "NAME", value_delimiter = ',', value_parser = FAULTS)]
    faults: Vec<String>,
    /// Send one spoofed jump of the first intruder at this sim time, s.
    #[arg(long, value_name = "T")]
    spoof_jump_at_s: Option<f64>,
    /// Stop the state streams at this sim time, s.
    #[arg(long, value_name = "T")]
    stop_state_at_s: Option<f64>,
    /// Vanish (send nothing, obey nothing) at this sim time, s.
    #[arg(long, value_name = "T")]
    vanish_at_s: Option<f64>,
    /// "The pilot" switches mode: `T:MODE` (e.g. `40:hold`).
    #[arg(long, value_name = "T:MODE", value_parser = pilot_mode)]
    pilot_mode: Option<(f64, FlightMode)>,
}

/// `IP:PORT` or `localhost:PORT`.
fn socket_address(text: &str) -> Result<SocketAddr, String> {
    if let Ok(address) = text.parse() {
        return Ok(address);
    }
    let bad = || format!("{text:?}: expected IP:PORT (an IP literal or localhost)");
    let (host, _) = text.rsplit_once(':').ok_or_else(bad)?;
    if host != "localhost" {
        return Err(bad());
    }
    text.to_socket_addrs()
        .ok()
        .and_then(|mut all| all.find(SocketAddr::is_ipv4))
        .ok_or_else(bad)
}

/// A vehicle the stand-in flies.
fn vehicle(text: &str) -> Result<VehicleModel, String> {
    match text.parse::<VehicleModel>() {
        Ok(VehicleModel::DoubleIntegrator) | Err(_) => {
            Err(format!("{text:?}: expected multirotor or fixed-wing"))
        }
        Ok(model) => Ok(model),
    }
}

/// `T:MODE`.
fn pilot_mode(text: &str) -> Result<(f64, FlightMode), String> {
    let bad = |why: String| format!("{text:?}: expected T:MODE ({why})");
    let (time, mode) = text
        .split_once(':')
        .ok_or_else(|| bad("no colon".to_owned()))?;
    let time_s: f64 = time
        .parse()
        .map_err(|_| bad(format!("{time:?} is no number")))?;
    let mode: FlightMode = mode.parse().map_err(|e| bad(format!("{e}")))?;
    Ok((time_s, mode))
}

impl Cli {
    fn faults(&self) -> Faults {
        let on = |name: &str| self.faults.iter().any(|f| f == name);
        Faults {
            garbage: on("garbage"),
            bad_crc: on("bad-crc"),
            unknown_messages: on("unknown-messages"),
            nan_fields: on("nan-fields"),
            out_of_range: on("out-of-range"),
            duplicate_icao: on("duplicate-icao"),
            on_ownship: on("on-ownship"),
            deny_mode_changes: on("deny-mode-changes"),
            spoof_jump_at_s: self.spoof_jump_at_s,
            stop_state_at_s: self.stop_state_at_s,
            vanish_at_s: self.vanish_at_s,
            pilot_mode_at_s: self.pilot_mode,
        }
    }
}

/// One line on standard error, and the exit code.
fn fail(code: u8, message: &str) -> ExitCode {
    let line = message.lines().next().unwrap_or("").trim();
    let _ = writeln!(std::io::stderr(), "{NAME}: {line}");
    ExitCode::from(code)
}

fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) if !e.use_stderr() => {
            // --help, --version.
            let _ = write!(std::io::stdout(), "{e}");
            return ExitCode::SUCCESS;
        }
        Err(e) => {
            let text = e.to_string();
            return fail(2, text.strip_prefix("error: ").unwrap_or(&text));
        }
    };
    let signing = match &cli.signing_key {
        Some(path) => match SigningKey::load(path) {
            Ok(key) => Some(key),
            Err(e) => return fail(2, &e.to_string()),
        },
        None => None,
    };
    let address = match (cli.listen, cli.connect) {
        (Some(at), _) => LinkAddress::UdpIn(at),
        (None, Some(to)) => LinkAddress::UdpOut(to),
        (None, None) => return fail(2, "one of --listen and --connect is needed"),
    };
    let options = StandInOptions {
        autopilot: cli.autopilot,
        vehicle: cli.vehicle,
        traffic: cli.traffic,
        clock_speed: cli.clock_speed,
        duration_s: cli.duration_s,
        signing,
        faults: cli.faults(),
    };
    let standin = match StandIn::spawn(&address, options) {
        Ok(standin) => standin,
        Err(e @ wellclear_mavlink::standin::StandInError::Options { .. }) => {
            return fail(2, &e.to_string());
        }
        Err(e) => return fail(1, &e.to_string()),
    };
    let mut stdout = std::io::stdout().lock();
    if writeln!(stdout, "listening on {}", standin.local_addr())
        .and_then(|()| stdout.flush())
        .is_err()
    {
        return ExitCode::FAILURE;
    }
    let report = match standin.wait() {
        Ok(report) => report,
        Err(e) => return fail(1, &e.to_string()),
    };
    let written = serde_json::to_writer(&mut stdout, &report)
        .map_err(std::io::Error::from)
        .and_then(|()| writeln!(stdout))
        .and_then(|()| stdout.flush());
    match written {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => fail(1, &format!("writing the report: {e}")),
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    #[test]
    fn the_command_line_reads() {
        let cli = Cli::try_parse_from([
            NAME,
            "--listen",
            "127.0.0.1:0",
            "--autopilot",
            "ardupilot",
            "--vehicle",
            "fixed-wing",
            "--traffic",
            "many:10",
            "--fault",
            "garbage,bad-crc",
            "--fault",
            "on-ownship",
            "--pilot-mode",
            "40:hold",
        ])
        .unwrap();
        assert_eq!(cli.autopilot, AutopilotKind::ArduPilot);
        assert_eq!(cli.traffic, TrafficPlan::Many(10));
        let faults = cli.faults();
        assert!(faults.garbage && faults.bad_crc && faults.on_ownship && !faults.nan_fields);
        assert_eq!(faults.pilot_mode_at_s, Some((40.0, FlightMode::Hold)));
        assert_eq!(
            socket_address("localhost:5").unwrap(),
            "127.0.0.1:5".parse().unwrap()
        );
        for bad in [
            vec![NAME],
            vec![NAME, "--listen", "example.com:5"],
            vec![NAME, "--listen", "127.0.0.1:0", "--connect", "127.0.0.1:1"],
            vec![
                NAME,
                "--listen",
                "127.0.0.1:0",
                "--vehicle",
                "double-integrator",
            ],
            vec![NAME, "--listen", "127.0.0.1:0", "--fault", "fire"],
            vec![NAME, "--listen", "127.0.0.1:0", "--pilot-mode", "x:hold"],
        ] {
            assert!(Cli::try_parse_from(&bad).is_err(), "{bad:?}");
        }
    }
}
