//! An autopilot stand-in: PX4-like or ArduPilot-like MAVLink over UDP on
//! top of wellclear's vehicle dynamics, with ADS-B traffic and injected
//! faults, for testing the companion without SITL.
//!
//! ```no_run
//! use wellclear_mavlink::link::LinkAddress;
//! use wellclear_mavlink::standin::{StandIn, StandInOptions};
//! let address = LinkAddress::UdpIn("127.0.0.1:0".parse()?);
//! let standin = StandIn::spawn(&address, StandInOptions { duration_s: 10.0, ..Default::default() })?;
//! println!("listening on {}", standin.local_addr());
//! let report = standin.wait()?;
//! println!("closest approach {} m", report.min_horizontal_separation_m);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
//!
//! # The vehicle and its autopilot ([`Autopilot`])
//!
//! System 1, component 1. Home is PX4 SITL's, 47.397742° N, 8.545594° E,
//! 488 m AMSL; the mission is one waypoint 2000 m north of home (3000 m for
//! a fixed-wing) at 50 m above home. The vehicle starts airborne at 50 m in
//! Mission, flying north at its cruise speed ([`cruise_speed_mps`]: 10 m/s
//! for a multirotor, 22 m/s for a fixed-wing); in Mission it flies the
//! straight 3D line from where it is to the waypoint (after an avoidance
//! too, as PX4 and ArduPilot do), with the dynamics of
//! [`wellclear_core::vehicle::Vehicle`] and
//! [`VehicleConfig::default_of`](wellclear_core::vehicle::VehicleConfig::default_of)
//! stepped every [`STEP_S`] of sim time. Sim time is wall time ×
//! [`StandInOptions::clock_speed`].
//!
//! It sends `HEARTBEAT` at 1 Hz (`MAV_TYPE_QUADROTOR` or
//! `MAV_TYPE_FIXED_WING`, `MAV_AUTOPILOT_PX4` or `_ARDUPILOTMEGA`,
//! `base_mode` custom mode enabled and armed, `custom_mode` from
//! [`crate::modes`]), `MISSION_CURRENT` at 1 Hz, and `LOCAL_POSITION_NED`,
//! `GLOBAL_POSITION_INT`, `ATTITUDE` at 4 Hz until `SET_MESSAGE_INTERVAL`
//! says otherwise. It answers every command addressed to it (target system
//! 0 or 1, component 0 or 1) with `COMMAND_ACK`; see [`Autopilot`] for what
//! PX4 and ArduPilot each accept.
//!
//! # Traffic and faults
//!
//! [`TrafficPlan`] places the intruders; each sends `ADSB_VEHICLE` at 1 Hz
//! from system 1, component 1 (as an autopilot forwards its ADS-B
//! receiver's reports). [`Faults`] adds bad input.
//!
//! # The report
//!
//! [`StandIn::wait`] returns a [`StandInReport`]: mode changes, commands,
//! what the companion sent, and the ground truth of separation.

mod autopilot;
mod report;
mod traffic;

use std::net::{SocketAddr, UdpSocket};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use mavlink::dialects::common::MavMessage;
use wellclear_core::named::ParseNameError;
use wellclear_core::vehicle::VehicleModel;

pub use autopilot::{
    Autopilot, COMPONENT_ID, GUIDED_TIMEOUT_S, HOME_ALTITUDE_M, HOME_LATITUDE_DEG,
    HOME_LONGITUDE_DEG, MISSION_ALTITUDE_M, OFFBOARD_ENTRY_WINDOW_S, OFFBOARD_LOSS_TIMEOUT_S,
    STEP_S, SYSTEM_ID, cruise_speed_mps,
};
pub use report::{
    CommandRecord, FaultsSent, IntruderSeparation, MAX_RECORDS, ModeCause, ModeChange,
    StandInReport, TextRecord,
};
pub use traffic::{
    DECOY_ICAO, FAR_ICAO_BASE, HEAD_ON_ICAO, INTRUDER_SPEED_MPS, ON_OWNSHIP_ICAO,
    OUT_OF_RANGE_ICAO, SPOOF_JUMP_M, Traffic,
};

use crate::link::LinkAddress;
use crate::modes::{AutopilotKind, FlightMode};
use crate::signing::SigningKey;
use crate::wire::{Identity, Received, Wire};

/// Largest [`StandInOptions::clock_speed`].
pub const MAX_CLOCK_SPEED: f64 = 200.0;

/// Largest [`StandInOptions::duration_s`], s (a week).
pub const MAX_DURATION_S: f64 = 7.0 * 86_400.0;

/// Most intruders of [`TrafficPlan::Many`].
pub const MAX_INTRUDERS: u32 = 1000;

/// How long after [`Faults::vanish_at_s`] the companion may still send
/// set-points and commands before it must have noticed the loss: its 3 s
/// heartbeat time-out and half a second of slack, s.
pub const LINK_LOSS_GRACE_S: f64 = 3.5;

/// Which intruders fly.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum TrafficPlan {
    /// No traffic.
    None,
    /// One intruder head-on: 3000 m north of home, 20 m east of the leg, at
    /// the ownship's altitude, flying south at 20 m/s. Unflown around, it
    /// passes 20 m from the ownship at the same altitude, 100 s in for a
    /// multirotor (71 s for a fixed-wing): an NMAC. With `wellclear
    /// mavlink`'s recommended planner the closest approach was 820–870 m
    /// (PX4 and ArduPilot, multirotor and fixed-wing): F3442 kept.
    #[default]
    HeadOn,
    /// One intruder from the east at 90°, flying west at 20 m/s at the
    /// ownship's altitude, crossing the leg 20 m ahead of the ownship when
    /// the head-on one would meet it: an NMAC too, unflown around.
    Crossing,
    /// `N` intruders at least 5 km from the ownship all the time, flying
    /// away from home at 15 m/s at altitudes from 50 to 430 m, plus the
    /// head-on one.
    Many(u32),
}

impl std::fmt::Display for TrafficPlan {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::None => f.write_str("none"),
            Self::HeadOn => f.write_str("head-on"),
            Self::Crossing => f.write_str("crossing"),
            Self::Many(n) => write!(f, "many:{n}"),
        }
    }
}

impl std::str::FromStr for TrafficPlan {
    type Err = ParseNameError;

    /// `none`, `head-on`, `crossing` or `many:N` (N in 0..=1000).
    ///
    /// ```
    /// use wellclear_mavlink::standin::TrafficPlan;
    /// assert_eq!("many:99".parse::<TrafficPlan>(), Ok(TrafficPlan::Many(99)));
    /// assert_eq!(TrafficPlan::Crossing.to_string(), "crossing");
    /// assert!("many:x".parse::<TrafficPlan>().is_err());
    /// ```
    fn from_str(text: &str) -> Result<Self, Self::Err> {
        const KIND: &str = "traffic plan";
        match text {
            "none" => return Ok(Self::None),
            "head-on" => return Ok(Self::HeadOn),
            "crossing" => return Ok(Self::Crossing),
            _ => {}
        }
        let Some(count) = text.strip_prefix("many:") else {
            return Err(ParseNameError::unknown(
                KIND,
                text,
                ["none", "head-on", "crossing", "many:N"],
            ));
        };
        match count.parse::<u32>() {
            Ok(n) if n <= MAX_INTRUDERS => Ok(Self::Many(n)),
            _ => Err(ParseNameError {
                kind: KIND,
                value: text.to_owned(),
                reason: format!("expected many:N with N a whole number up to {MAX_INTRUDERS}"),
            }),
        }
    }
}

/// Bad input and events to inject. `Default`: none.
///
/// The periodic faults are sent once a second each, at different phases
/// of the second; see [`FaultsSent`] for what each one is.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Faults {
    /// A datagram of bytes that hold no MAVLink frame (no 0xFD or 0xFE).
    pub garbage: bool,
    /// A `HEARTBEAT` frame with its checksum flipped.
    pub bad_crc: bool,
    /// A well-formed frame of message id 0xABCDEF, which no dialect has
    /// (its checksum uses CRC_EXTRA 0; it is never signed).
    pub unknown_messages: bool,
    /// NaN where MAVLink has floats: a `LOCAL_POSITION_NED` with NaN
    /// position and velocity after every regular one second. `ADSB_VEHICLE`
    /// holds integers only, so it gets the nearest thing: a report of
    /// address [`OUT_OF_RANGE_ICAO`] + 1 with the largest horizontal speed
    /// (655.35 m/s) and vertical speed (327.67 m/s).
    pub nan_fields: bool,
    /// `ADSB_VEHICLE` of address [`OUT_OF_RANGE_ICAO`] with latitude 91°
    /// and longitude 181° in turn.
    pub out_of_range: bool,
    /// A real intruder [`DECOY_ICAO`] 6 km east of home flying north, and
    /// a second report of its address 20 km north of it, 0.5 s after each
    /// of its own.
    pub duplicate_icao: bool,
    /// At this sim time, one report of the first intruder 1500 m east of
    /// where it is ([`SPOOF_JUMP_M`]); its later reports are true again.
    pub spoof_jump_at_s: Option<f64>,
    /// `ADSB_VEHICLE` of address [`ON_OWNSHIP_ICAO`] 5 m from the ownship
    /// with its velocity.
    pub on_ownship: bool,
    /// From this sim time the state streams (`LOCAL_POSITION_NED`,
    /// `GLOBAL_POSITION_INT`, `ATTITUDE`) stop; heartbeats and traffic go
    /// on.
    pub stop_state_at_s: Option<f64>,
    /// From this sim time nothing is sent and nothing received is obeyed
    /// (a radio link lost); what the companion still sends is counted in
    /// [`StandInReport::frames_after_vanish`] and
    /// [`StandInReport::setpoints_after_vanish`].
    pub vanish_at_s: Option<f64>,
    /// At this sim time "the pilot" switches to this mode.
    pub pilot_mode_at_s: Option<(f64, FlightMode)>,
    /// Every mode change asked for (`DO_SET_MODE`, `DO_REPOSITION` that
    /// would change the mode) is answered `MAV_RESULT_DENIED`.
    pub deny_mode_changes: bool,
}

/// What the stand-in simulates.
#[derive(Clone, Debug, PartialEq)]
pub struct StandInOptions {
    /// PX4-like or ArduPilot-like.
    pub autopilot: AutopilotKind,
    /// Multirotor or fixed-wing (the double integrator is no aircraft).
    pub vehicle: VehicleModel,
    /// The intruders.
    pub traffic: TrafficPlan,
    /// Sim seconds per wall second, in (0, [`MAX_CLOCK_SPEED`]].
    pub clock_speed: f64,
    /// Sim time to run, s, in (0, [`MAX_DURATION_S`]].
    pub duration_s: f64,
    /// With a key, everything sent is signed and unsigned or wrongly
    /// signed input is dropped (counted in
    /// [`StandInReport::frames_rejected`]).
    pub signing: Option<SigningKey>,
    /// Faults to inject.
    pub faults: Faults,
}

impl Default for StandInOptions {
    /// PX4 multirotor, head-on traffic, real time, 120 s, no signing, no
    /// fault.
    fn default() -> Self {
        Self {
            autopilot: AutopilotKind::Px4,
            vehicle: VehicleModel::Multirotor,
            traffic: TrafficPlan::HeadOn,
            clock_speed: 1.0,
            duration_s: 120.0,
            signing: None,
            faults: Faults::default(),
        }
    }
}

/// Why the stand-in could not run.
#[derive(Debug, thiserror::Error)]
pub enum StandInError {
    /// An option out of its domain.
    #[error("{field}: {reason}")]
    Options {
        /// The option.
        field: &'static str,
        /// Why.
        reason: String,
    },
    /// A link the stand-in does not speak (it speaks UDP only).
    #[error("{address}: the stand-in speaks udpin and udpout only")]
    Unsupported {
        /// The address asked for.
        address: String,
    },
    /// The socket failed.
    #[error("{address}: {source}")]
    Io {
        /// The address.
        address: String,
        /// The error.
        source: std::io::Error,
    },
    /// The stand-in's thread ended abnormally.
    #[error("the stand-in's thread panicked")]
    Panicked,
}

/// A running stand-in, on its own thread.
#[derive(Debug)]
pub struct StandIn {
    local_addr: SocketAddr,
    stop: Arc<AtomicBool>,
    thread: JoinHandle<Result<StandInReport, StandInError>>,
}

impl StandIn {
    /// Starts the stand-in on `address`: `udpin:` listens there and
    /// answers the last peer heard from (it sends nothing before one is
    /// heard), `udpout:` sends to it from an ephemeral port.
    ///
    /// # Errors
    /// [`StandInError::Options`] for options out of range,
    /// [`StandInError::Unsupported`] for a link other than UDP,
    /// [`StandInError::Io`] if the socket cannot be bound.
    pub fn spawn(address: &LinkAddress, options: StandInOptions) -> Result<StandIn, StandInError> {
        check(&options)?;
        let autopilot = Autopilot::new(options.autopilot, options.vehicle, &options.faults)?;
        let traffic = Traffic::new(options.traffic, options.vehicle, &options.faults);
        let socket = Socket::open(address)?;
        let local_addr = socket.local_addr()?;
        let stop = Arc::new(AtomicBool::new(false));
        let flag = Arc::clone(&stop);
        let wire = Wire::new(
            Identity {
                system_id: SYSTEM_ID,
                component_id: COMPONENT_ID,
            },
            options.signing.clone(),
        );
        let thread = std::thread::Builder::new()
            .name("autopilot-standin".to_owned())
            .spawn(move || {
                let mut run = Run::new(socket, wire, autopilot, traffic, &options);
                run.run(&flag);
                Ok(run.report())
            })
            .map_err(|source| StandInError::Io {
                address: address.to_string(),
                source,
            })?;
        Ok(StandIn {
            local_addr,
            stop,
            thread,
        })
    }

    /// The address the stand-in's socket is bound to.
    pub fn local_addr(&self) -> SocketAddr {
        self.local_addr
    }

    /// Waits until [`StandInOptions::duration_s`] of sim time have passed
    /// and returns the report.
    ///
    /// # Errors
    /// [`StandInError::Panicked`] if the thread did not end normally.
    pub fn wait(self) -> Result<StandInReport, StandInError> {
        self.thread.join().map_err(|_| StandInError::Panicked)?
    }

    /// Ends the run now and returns the report so far.
    ///
    /// # Errors
    /// As [`Self::wait`].
    pub fn stop(self) -> Result<StandInReport, StandInError> {
        self.stop.store(true, Ordering::Relaxed);
        self.wait()
    }
}

fn check(options: &StandInOptions) -> Result<(), StandInError> {
    let bad = |field, reason: String| Err(StandInError::Options { field, reason });
    if !(options.clock_speed > 0.0 && options.clock_speed <= MAX_CLOCK_SPEED) {
        return bad(
            "clock_speed",
            format!("{}: must be in (0, {MAX_CLOCK_SPEED}]", options.clock_speed),
        );
    }
    if !(options.duration_s > 0.0 && options.duration_s <= MAX_DURATION_S) {
        return bad(
            "duration_s",
            format!("{}: must be in (0, {MAX_DURATION_S}] s", options.duration_s),
        );
    }
    if let TrafficPlan::Many(n) = options.traffic
        && n > MAX_INTRUDERS
    {
        return bad("traffic", format!("many:{n}: at most {MAX_INTRUDERS}"));
    }
    let times = [
        ("faults.spoof_jump_at_s", options.faults.spoof_jump_at_s),
        ("faults.stop_state_at_s", options.faults.stop_state_at_s),
        ("faults.vanish_at_s", options.faults.vanish_at_s),
        (
            "faults.pilot_mode_at_s",
            options.faults.pilot_mode_at_s.map(|(t, _)| t),
        ),
    ];
    for (field, time) in times {
        if let Some(t) = time
            && !(t.is_finite() && t >= 0.0)
        {
            return bad(field, format!("{t}: must be finite and >= 0 s"));
        }
    }
    Ok(())
}

/// The stand-in's UDP socket: listening (answering the last peer) or
/// connected.
struct Socket {
    socket: UdpSocket,
    listening: bool,
    peer: Option<SocketAddr>,
    address: String,
}

impl Socket {
    fn open(address: &LinkAddress) -> Result<Self, StandInError> {
        let text = address.to_string();
        let io = |source| StandInError::Io {
            address: text.clone(),
            source,
        };
        let (socket, listening) = match address {
            LinkAddress::UdpIn(at) => (UdpSocket::bind(at).map_err(io)?, true),
            LinkAddress::UdpOut(to) => {
                let any: SocketAddr = if to.is_ipv4() {
                    SocketAddr::from(([0, 0, 0, 0], 0))
                } else {
                    SocketAddr::from(([0u16; 8], 0))
                };
                let socket = UdpSocket::bind(any).map_err(io)?;
                socket.connect(to).map_err(io)?;
                (socket, false)
            }
            _ => return Err(StandInError::Unsupported { address: text }),
        };
        Ok(Self {
            socket,
            listening,
            peer: None,
            address: text,
        })
    }

    fn local_addr(&self) -> Result<SocketAddr, StandInError> {
        self.socket.local_addr().map_err(|source| StandInError::Io {
            address: self.address.clone(),
            source,
        })
    }

    /// One datagram, waiting at most `wait`; 0 if none came. Errors (a
    /// refused port of a connected socket) are taken as nothing received:
    /// a UDP peer comes and goes.
    fn recv(&mut self, wait: Duration, buffer: &mut [u8]) -> usize {
        if self
            .socket
            .set_read_timeout(Some(wait.max(Duration::from_micros(100))))
            .is_err()
        {
            return 0;
        }
        match self.socket.recv_from(buffer) {
            Ok((count, from)) => {
                if self.listening {
                    self.peer = Some(from);
                }
                count
            }
            Err(_) => 0,
        }
    }

    /// Sends one datagram; false if there is no peer yet or it failed.
    fn send(&self, bytes: &[u8]) -> bool {
        if self.listening {
            self.peer
                .is_some_and(|peer| self.socket.send_to(bytes, peer).is_ok())
        } else {
            self.socket.send(bytes).is_ok()
        }
    }
}

/// The stand-in's loop state.
struct Run {
    socket: Socket,
    wire: Wire,
    autopilot: Autopilot,
    traffic: Traffic,
    clock_speed: f64,
    duration_s: f64,
    vanish_at_s: Option<f64>,
    outbox: Vec<MavMessage>,
    raw: Vec<traffic::RawFault>,
    frame: Vec<u8>,
    received: Vec<Received>,
    frames_sent: u64,
    frames_unsent: u64,
    frames_after_vanish: u64,
    setpoints_after_vanish: u64,
}

impl Run {
    fn new(
        socket: Socket,
        wire: Wire,
        autopilot: Autopilot,
        traffic: Traffic,
        options: &StandInOptions,
    ) -> Self {
        Self {
            socket,
            wire,
            autopilot,
            traffic,
            clock_speed: options.clock_speed,
            duration_s: options.duration_s,
            vanish_at_s: options.faults.vanish_at_s,
            outbox: Vec::with_capacity(64),
            raw: Vec::with_capacity(8),
            frame: Vec::with_capacity(300),
            received: Vec::with_capacity(64),
            frames_sent: 0,
            frames_unsent: 0,
            frames_after_vanish: 0,
            setpoints_after_vanish: 0,
        }
    }

    fn vanished(&self) -> bool {
        self.vanish_at_s
            .is_some_and(|t| self.autopilot.time_s() >= t)
    }

    /// Steps in sim time as wall time allows and serves the socket until
    /// the duration or the stop flag.
    fn run(&mut self, stop: &AtomicBool) {
        let start = Instant::now();
        let mut buffer = vec![0u8; 65_536];
        self.emit();
        loop {
            if stop.load(Ordering::Relaxed) {
                break;
            }
            let wall_sim_s = start.elapsed().as_secs_f64() * self.clock_speed;
            // Behind (a slow host), the steps catch up: sim time stays in
            // whole steps and the dynamics never take a longer one.
            while self.autopilot.time_s() + STEP_S <= wall_sim_s + 1e-9
                && self.autopilot.time_s() < self.duration_s - 1e-9
            {
                self.step();
            }
            if self.autopilot.time_s() >= self.duration_s - 1e-9 {
                break;
            }
            let ahead_s = self.autopilot.time_s() + STEP_S - wall_sim_s;
            let wait_s = (ahead_s / self.clock_speed).clamp(0.0, 0.02);
            let count = self
                .socket
                .recv(Duration::from_secs_f64(wait_s), &mut buffer);
            if count > 0 {
                self.handle(&buffer[..count]);
            }
        }
    }

    /// One step of the vehicle and the traffic, and what is then due.
    fn step(&mut self) {
        self.autopilot.step();
        let ownship = self.autopilot.ownship();
        self.traffic.step(STEP_S, &ownship.position_ned_m);
        self.emit();
    }

    /// Sends what is due at the current sim time.
    fn emit(&mut self) {
        self.outbox.clear();
        self.raw.clear();
        self.autopilot.emit(&mut self.outbox);
        let ownship = self.autopilot.ownship();
        self.traffic.emit(
            self.autopilot.time_s(),
            &ownship,
            self.autopilot.frame(),
            &mut self.outbox,
            &mut self.raw,
        );
        self.flush();
    }

    /// Frames and sends the outbox and the raw faults (nothing once
    /// vanished).
    fn flush(&mut self) {
        if self.vanished() {
            self.outbox.clear();
            self.raw.clear();
            return;
        }
        for message in self.outbox.drain(..) {
            self.frame.clear();
            self.wire.encode(&message, &mut self.frame);
            if self.socket.send(&self.frame) {
                self.frames_sent += 1;
            } else {
                self.frames_unsent += 1;
            }
        }
        for fault in self.raw.drain(..) {
            self.frame.clear();
            traffic::raw_fault(fault, &mut self.wire, &mut self.frame);
            if self.socket.send(&self.frame) {
                self.frames_sent += 1;
            } else {
                self.frames_unsent += 1;
            }
        }
    }

    /// Decodes one datagram and hands its frames to the autopilot (or, once
    /// vanished, counts them).
    fn handle(&mut self, bytes: &[u8]) {
        self.received.clear();
        self.wire.decode_datagram(bytes, &mut self.received);
        let vanished = self.vanished();
        self.outbox.clear();
        let received = std::mem::take(&mut self.received);
        for frame in &received {
            if vanished {
                self.count_after_vanish(frame);
            } else {
                self.autopilot.handle(frame, &mut self.outbox);
            }
        }
        self.received = received;
        self.flush();
    }

    fn count_after_vanish(&mut self, received: &Received) {
        let own = received.header.system_id == u32::from(SYSTEM_ID)
            && received.header.component_id == COMPONENT_ID;
        if own {
            return;
        }
        self.frames_after_vanish += 1;
        let command = matches!(
            received.message,
            MavMessage::SET_POSITION_TARGET_LOCAL_NED(_)
                | MavMessage::COMMAND_LONG(_)
                | MavMessage::COMMAND_INT(_)
        );
        let late = self
            .vanish_at_s
            .is_some_and(|t| self.autopilot.time_s() >= t + LINK_LOSS_GRACE_S);
        if command && late {
            self.setpoints_after_vanish += 1;
        }
    }

    fn report(&self) -> StandInReport {
        let mut report = self.autopilot.report();
        let intruders = self.traffic.separations().to_vec();
        let (horizontal, vertical) = report::closest(&intruders);
        report.min_horizontal_separation_m = horizontal;
        report.min_vertical_separation_at_min_m = vertical;
        report.loss_of_well_clear_f3442 = intruders.iter().any(|s| s.loss_of_well_clear_f3442);
        report.nmac = intruders.iter().any(|s| s.nmac);
        report.intruders = intruders;
        report.frames_rejected = *self.wire.rejected();
        report.setpoints_after_vanish = self.setpoints_after_vanish;
        report.frames_after_vanish = self.frames_after_vanish;
        report.faults_sent = self.traffic.faults_sent();
        report.frames_sent = self.frames_sent;
        report.frames_unsent = self.frames_unsent;
        report
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn traffic_plans_parse_and_print() {
        for plan in [
            TrafficPlan::None,
            TrafficPlan::HeadOn,
            TrafficPlan::Crossing,
            TrafficPlan::Many(100),
        ] {
            assert_eq!(plan.to_string().parse::<TrafficPlan>(), Ok(plan));
        }
        assert!("many:1001".parse::<TrafficPlan>().is_err());
        assert!("head_on".parse::<TrafficPlan>().is_err());
    }

    #[test]
    fn options_out_of_range_are_refused_by_name() {
        let cases = [
            (
                StandInOptions {
                    clock_speed: f64::NAN,
                    ..Default::default()
                },
                "clock_speed",
            ),
            (
                StandInOptions {
                    duration_s: 0.0,
                    ..Default::default()
                },
                "duration_s",
            ),
            (
                StandInOptions {
                    faults: Faults {
                        vanish_at_s: Some(f64::INFINITY),
                        ..Faults::default()
                    },
                    ..Default::default()
                },
                "faults.vanish_at_s",
            ),
        ];
        for (options, field) in cases {
            match check(&options) {
                Err(StandInError::Options { field: f, .. }) => assert_eq!(f, field),
                other => panic!("{field}: {other:?}"),
            }
        }
        assert!(check(&StandInOptions::default()).is_ok());
    }

    #[test]
    fn only_udp_is_spoken() {
        let address = LinkAddress::TcpIn(SocketAddr::from(([127, 0, 0, 1], 0)));
        let error = StandIn::spawn(&address, StandInOptions::default());
        assert!(matches!(error, Err(StandInError::Unsupported { .. })));
    }
}
