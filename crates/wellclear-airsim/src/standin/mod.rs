//! An in-repo AirSim stand-in server: AirSim's msgpack-rpc methods for
//! multirotors over the multirotor dynamics of [`wellclear_core::vehicle`],
//! for testing the bridge without Unreal.
//!
//! ```no_run
//! use wellclear_airsim::standin::{StandIn, StandInOptions};
//! let server = StandIn::spawn("127.0.0.1:0", StandInOptions::default())?;
//! println!("AirSim stand-in on {}", server.local_addr());
//! server.shutdown();
//! # Ok::<(), std::io::Error>(())
//! ```
//!
//! # The world
//!
//! - World NED frame: the `PlayerStart` origin. Each vehicle has a spawn
//!   pose ([`StandInOptions::vehicles`], or `simAddVehicle`'s pose) and, as
//!   in AirSim, its own local NED frame at its spawn point:
//!   `getMultirotorState`'s kinematics, `simGetVehiclePose` and
//!   `simSetVehiclePose` are in it, `simAddVehicle` and `simGetObjectPose`
//!   in the world frame (a vehicle is also an object named after it).
//! - Vehicles start landed, disarmed and without API control. A command
//!   without API control, or unarmed, is answered an error (simple_flight
//!   would accept it and ignore the goal: an error shows the mistake).
//! - Dynamics: [`Multirotor`](wellclear_core::vehicle::Multirotor) with
//!   its default (PX4) limits, still air, at a 200 Hz physics step, flown
//!   by velocity set-points. A vehicle does not turn: yaw modes and
//!   drivetrains are checked, not flown; orientations are as set.
//! - The ground is flat at each vehicle's spawn height (or the world
//!   origin's, if it spawned higher); a vehicle stops on it.
//! - At most 256 vehicles: `simAddVehicle` beyond them answers false (a
//!   peer cannot grow the world without end).
//!
//! # Tasks (MultirotorApiBase semantics)
//!
//! - `takeoff(timeout)`: climbs 3 m above where it is at 1.5 m/s, answers
//!   true when within 0.1 m, false at `timeout` of sim time; refused
//!   while moving faster than 0.05 m/s.
//! - `hover`: holds where it comes to rest, true at once.
//! - `moveByVelocity(v, duration)`: flies the velocity (world axes) for
//!   `duration` of sim time and answers true, then hovers where it comes
//!   to rest; `moveByVelocityZ` holds the altitude `z` (local frame)
//!   instead of a vertical velocity. A duration ≤ 0 answers at once, true
//!   for moveByVelocity and false for moveByVelocityZ.
//! - A newer task on the same vehicle, `cancelLastTask`, disarming or
//!   releasing API control cancel the task: it answers false.
//!
//! # Time
//!
//! Running, a clock thread advances sim time at `clock_speed` × wall time.
//! Paused (`simPause(true)`), only `simContinueForTime(s)` moves it: the
//! world is advanced by `s` in physics steps *before* the call is answered,
//! and stays paused. Real AirSim answers at once, runs for `s` and pauses
//! again; a client that polls `simIsPaused` sees the same (true once the
//! time has passed). Blocking tasks answer when they finish in sim time,
//! out of order: each connection keeps reading while replies are pending.
//! `timestamp` is sim time in ns since the server started (AirSim's is
//! its clock's, wall-clock based).
//!
//! # Protocol
//!
//! Versions: 1/1 for [`ServerFlavour::AirSim`], 4/4 for
//! [`ServerFlavour::CosysAirSim`]; `simGetObjectPose` takes 1 or 2
//! arguments with either. Errors are rpclib's strings: an unknown method
//! `rpclib: server could not find function 'X' with argument count N.`,
//! a wrong count `rpclib: client error C0002: Function 'X' was called with
//! an invalid number of arguments. Expected: E, got: N`, anything else
//! `rpclib: function 'X' (called with N arg(s)) threw an exception. The
//! exception contained this information: ...` (with `std::bad_cast (...)`
//! for an argument of the wrong type). Floats are sent as float32. Bytes
//! that are not msgpack-rpc close that connection (counted by
//! [`StandIn::malformed_connections`]); the server goes on serving.

mod args;
mod dispatch;
mod drone;
mod server;
mod world;

pub use server::StandIn;

use crate::client::ServerFlavour;
use crate::types::Pose;

/// What the stand-in simulates (AirSim's settings.json, in short).
#[derive(Clone, Debug)]
pub struct StandInOptions {
    /// Which server it claims to be: versions 1/1 (AirSim) or 4/4
    /// (Cosys-AirSim).
    pub flavour: ServerFlavour,
    /// AirSim's `ClockSpeed`: sim seconds per wall second when running
    /// (default 1; finite and > 0).
    pub clock_speed: f64,
    /// settings.json's `Vehicles`: names and spawn poses, world NED (default
    /// `Drone1` at the origin).
    pub vehicles: Vec<(String, Pose)>,
    /// Scene objects `simGetObjectPose` finds and `simSetObjectPose` moves,
    /// world NED.
    pub objects: Vec<(String, Pose)>,
    /// Failures to inject.
    pub faults: Faults,
}

impl Default for StandInOptions {
    fn default() -> Self {
        Self {
            flavour: ServerFlavour::AirSim,
            clock_speed: 1.0,
            vehicles: vec![("Drone1".to_owned(), Pose::default())],
            objects: Vec::new(),
            faults: Faults::default(),
        }
    }
}

/// Failures to inject, for the bridge's failure tests. Requests are
/// counted from 1 over every connection, in the order received.
#[derive(Clone, Debug, Default)]
pub struct Faults {
    /// This method answers an rpclib exception (`... The exception
    /// contained this information: fault injected by the stand-in
    /// (error_on).`) and does nothing.
    pub error_on: Option<String>,
    /// This method's replies are held back this many wall seconds (the
    /// connection goes on serving meanwhile).
    pub delay_on: Option<(String, f64)>,
    /// Requests after the first N are not answered: the server closes every
    /// connection and stops listening (a crashed simulator).
    pub vanish_after_calls: Option<usize>,
    /// Requests after the first N are answered with bytes that are not
    /// msgpack-rpc ([`GARBAGE`]) and not run.
    pub garbage_after_calls: Option<usize>,
}

/// What [`Faults::garbage_after_calls`] answers.
pub const GARBAGE: &[u8] = server::GARBAGE;
