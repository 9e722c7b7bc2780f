//! `wellclear-airsim-standin`: the in-repo AirSim stand-in server on a TCP
//! port, for tests and demos without AirSim.
//!
//! Prints exactly one line, `listening on 127.0.0.1:PORT`, once bound, then
//! serves until killed or until its standard input closes (so a parent
//! holding the pipe stops it by closing it, or by exiting).

use std::io::{Read, Write};
use std::process::ExitCode;
use std::str::FromStr;

use clap::Parser;
use nalgebra::Point3;
use wellclear_airsim::client::ServerFlavour;
use wellclear_airsim::standin::{StandIn, StandInOptions};
use wellclear_airsim::types::Pose;

/// A named pose from `NAME` (at the origin) or `NAME=N,E,D` (world NED, m).
#[derive(Clone, Debug, PartialEq)]
struct Placed {
    name: String,
    position_ned_m: Point3<f64>,
}

impl FromStr for Placed {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let (name, position) = match s.split_once('=') {
            Some((name, position)) => (name, Some(position)),
            None => (s, None),
        };
        if name.is_empty() {
            return Err(format!("{s:?}: empty name (expected NAME or NAME=N,E,D)"));
        }
        let position_ned_m = match position {
            None => Point3::origin(),
            Some(text) => {
                let numbers: Result<Vec<f64>, _> =
                    text.split(',').map(|x| x.trim().parse()).collect();
                match numbers.as_deref() {
                    Ok([n, e, d]) if [n, e, d].iter().all(|x| x.is_finite()) => {
                        Point3::new(*n, *e, *d)
                    }
                    _ => {
                        return Err(format!(
                            "{s:?}: expected NAME=N,E,D with three finite numbers (m)"
                        ));
                    }
                }
            }
        };
        Ok(Self {
            name: name.to_owned(),
            position_ned_m,
        })
    }
}

/// The in-repo AirSim stand-in server (msgpack-rpc, AirSim's multirotor
/// methods over wellclear's multirotor dynamics).
#[derive(Debug, Parser)]
#[command(version)]
struct Cli {
    /// Address to listen on (port 0 picks a free port).
    #[arg(long, default_value = "127.0.0.1:41451")]
    listen: String,
    /// Which server to be: `airsim` (versions 1/1) or `cosys-airsim` (4/4).
    #[arg(long, default_value = "airsim")]
    flavour: ServerFlavour,
    /// Sim seconds per wall second when running (AirSim's ClockSpeed).
    #[arg(long, default_value_t = 1.0)]
    clock_speed: f64,
    /// A vehicle `NAME` or `NAME=N,E,D` (spawn, world NED, m); repeatable.
    /// Default: one `Drone1` at the origin.
    #[arg(long = "vehicle", value_name = "NAME[=N,E,D]")]
    vehicles: Vec<Placed>,
    /// A scene object `NAME` or `NAME=N,E,D` (world NED, m); repeatable.
    #[arg(long = "object", value_name = "NAME[=N,E,D]")]
    objects: Vec<Placed>,
    /// Serve until killed, whatever happens to standard input (for a
    /// server started with no stdin, whose EOF would stop it at once).
    #[arg(long)]
    ignore_stdin: bool,
}

fn poses(placed: &[Placed]) -> Vec<(String, Pose)> {
    placed
        .iter()
        .map(|p| (p.name.clone(), Pose::from_position_ned_m(&p.position_ned_m)))
        .collect()
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let mut options = StandInOptions {
        flavour: cli.flavour,
        clock_speed: cli.clock_speed,
        objects: poses(&cli.objects),
        ..StandInOptions::default()
    };
    if !cli.vehicles.is_empty() {
        options.vehicles = poses(&cli.vehicles);
    }
    let server = match StandIn::spawn(&cli.listen, options) {
        Ok(server) => server,
        Err(e) => {
            eprintln!(
                "wellclear-airsim-standin: cannot serve on {}: {e}",
                cli.listen
            );
            return ExitCode::FAILURE;
        }
    };
    let mut stdout = std::io::stdout().lock();
    if writeln!(stdout, "listening on {}", server.local_addr())
        .and_then(|()| stdout.flush())
        .is_err()
    {
        return ExitCode::FAILURE;
    }
    drop(stdout);
    if cli.ignore_stdin {
        loop {
            std::thread::park();
        }
    }
    // Until EOF (or an error) on stdin: what is read is ignored.
    let mut sink = [0_u8; 1024];
    let mut stdin = std::io::stdin().lock();
    while matches!(stdin.read(&mut sink), Ok(n) if n > 0) {}
    server.shutdown();
    ExitCode::SUCCESS
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    #[test]
    fn placements_parse() {
        let p: Placed = "Drone2=10,-5.5,-2".parse().unwrap();
        assert_eq!(p.name, "Drone2");
        assert_eq!(p.position_ned_m, Point3::new(10.0, -5.5, -2.0));
        assert_eq!(
            "Cube".parse::<Placed>().unwrap().position_ned_m,
            Point3::origin()
        );
        for bad in ["=1,2,3", "A=1,2", "A=1,2,x", "A=1,2,inf", "A=1,2,3,4"] {
            assert!(bad.parse::<Placed>().is_err(), "{bad}");
        }
    }

    #[test]
    fn the_command_line_reads() {
        let cli = Cli::try_parse_from([
            "standin",
            "--listen",
            "127.0.0.1:0",
            "--flavour",
            "cosys-airsim",
            "--vehicle",
            "A",
            "--vehicle",
            "B=1,2,3",
            "--clock-speed",
            "10",
        ])
        .unwrap();
        assert_eq!(cli.flavour, ServerFlavour::CosysAirSim);
        assert_eq!(cli.vehicles.len(), 2);
        assert_eq!(cli.clock_speed, 10.0);
        assert!(Cli::try_parse_from(["standin", "--flavour", "unreal"]).is_err());
    }
}
