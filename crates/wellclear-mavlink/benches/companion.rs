//! Criterion benchmarks of the companion's own work with 100 tracked
//! ADS-B intruders (the target: from an `ADSB_VEHICLE` received to
//! the set-point sent, ≤ 1 ms at the 99th percentile).
//!
//! The companion is brought to a steady state first: a PX4 multirotor in
//! OFFBOARD, taken over for a head-on intruder 1.5 km ahead, with 99 more
//! confirmed tracks spread 3–9 km around it (reported at 1 Hz each, so
//! 100 reports a second). Each measured call starts from a clone of that
//! state, advanced by the reports and ticks of the time since (untimed),
//! so that every call is a steady-state one.
//!
//! - `companion/handle_adsb`: one `ADSB_VEHICLE` handled (the checks,
//!   plausibility, the tracker's scan with 100 tracks).
//! - `companion/tick_setpoint`: one 20 Hz tick in control (prune, 100
//!   tracks predicted, the plan over them, threats, the set-point, its
//!   `COLLISION` reports).
//!
//! Besides criterion's means, the percentiles of 20 000 individually timed
//! calls of each are printed, and their 99th percentiles' sum: the bound
//! on the ADS-B-to-set-point work that `wellclear mavlink` reports too.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]
#![allow(missing_docs, clippy::print_stdout)]

use std::hint::black_box;
use std::time::{Duration, Instant};

use criterion::{Criterion, criterion_group, criterion_main};
use mavlink::MavHeader;
use mavlink::dialects::common::*;
use nalgebra::{Point3, Vector3};
use wellclear_core::OwnshipState;
use wellclear_core::geodetic::{Geodetic, LocalNed};
use wellclear_core::vehicle::VehicleModel;
use wellclear_mavlink::companion::{Companion, CompanionOptions, Destination};
use wellclear_mavlink::modes::{self, AutopilotKind, FlightMode};
use wellclear_mavlink::traffic::{AdsbReport, adsb_of};
use wellclear_mavlink::wire::Received;

const INTRUDERS: usize = 100;
const TICK_S: f64 = 0.05;

fn frame() -> LocalNed {
    LocalNed::new(Geodetic::try_from_degrees(47.397742, 8.545594, 488.0).unwrap())
}

fn rx(message: MavMessage) -> Received {
    Received {
        header: MavHeader {
            system_id: 1,
            component_id: 1,
            sequence: 0,
        },
        message,
        signed: false,
    }
}

fn heartbeat(mode: FlightMode) -> MavMessage {
    MavMessage::HEARTBEAT(HEARTBEAT_DATA {
        custom_mode: modes::custom_mode(AutopilotKind::Px4, VehicleModel::Multirotor, mode),
        mavtype: MavType::MAV_TYPE_QUADROTOR,
        autopilot: MavAutopilot::MAV_AUTOPILOT_PX4,
        base_mode: MavModeFlag::MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
            | MavModeFlag::MAV_MODE_FLAG_SAFETY_ARMED,
        system_status: MavState::MAV_STATE_ACTIVE,
        mavlink_version: 3,
    })
}

fn home() -> MavMessage {
    MavMessage::HOME_POSITION(HOME_POSITION_DATA {
        latitude: 473_977_420,
        longitude: 85_455_940,
        altitude: 488_000,
        ..HOME_POSITION_DATA::DEFAULT
    })
}

/// The ownship 50 m up, flying north at 10 m/s.
fn ownship(t: f64) -> OwnshipState {
    OwnshipState::new(
        Point3::new(10.0 * t, 0.0, -50.0),
        Vector3::new(10.0, 0.0, 0.0),
    )
}

fn global(t: f64) -> MavMessage {
    let own = ownship(t);
    let g = frame().try_geodetic_from_ned(&own.position_ned_m).unwrap();
    MavMessage::GLOBAL_POSITION_INT(GLOBAL_POSITION_INT_DATA {
        time_boot_ms: 0,
        lat: (g.latitude_rad().to_degrees() * 1e7).round() as i32,
        lon: (g.longitude_rad().to_degrees() * 1e7).round() as i32,
        alt: (g.altitude_m() * 1000.0).round() as i32,
        relative_alt: 50_000,
        vx: 1000,
        vy: 0,
        vz: 0,
        hdg: 0,
    })
}

/// Intruder `i` at `t`: 0 head-on, the others on a spiral 3–9 km out,
/// flying across at 20–60 m/s.
fn intruder(i: usize, t: f64) -> (Point3<f64>, Vector3<f64>) {
    if i == 0 {
        let v = Vector3::new(-20.0, 0.0, 0.0);
        return (Point3::new(1500.0, 0.0, -50.0) + v * t, v);
    }
    let k = i as f64;
    let bearing = k * 2.399_963; // the golden angle: spread evenly
    let range = 3000.0 + 6000.0 * (k / INTRUDERS as f64);
    let (s, c) = bearing.sin_cos();
    let speed = 20.0 + 40.0 * ((k * 0.37).fract());
    let v = Vector3::new(-s * speed, c * speed, 0.0);
    let p0 = Point3::new(c * range, s * range, -50.0 - 100.0 * (k * 0.61).fract());
    (p0 + v * t, v)
}

fn adsb(i: usize, t: f64) -> MavMessage {
    let (position_ned_m, velocity_ned_mps) = intruder(i, t);
    let report = AdsbReport {
        icao: 0x100000 + i as u32,
        time_s: t,
        position_ned_m,
        velocity_ned_mps,
    };
    MavMessage::ADSB_VEHICLE(adsb_of(&report, &frame(), t))
}

/// The companion in OFFBOARD with 100 confirmed tracks at `START_S`.
const START_S: f64 = 4.0;

fn steady_companion() -> Companion {
    let options = CompanionOptions {
        destination: Some(Destination::Ned(Point3::new(3000.0, 0.0, -50.0))),
        ..CompanionOptions::default()
    };
    let mut companion = Companion::try_new(options).unwrap();
    let mut outbox = Vec::new();
    let mut mode = FlightMode::Mission;
    let mut step = 0u32;
    loop {
        let t = f64::from(step) * TICK_S;
        if t > START_S + 1e-9 {
            break;
        }
        if step.is_multiple_of(20) {
            companion.handle(t, &rx(heartbeat(mode)), &mut outbox);
            for i in 0..INTRUDERS {
                companion.handle(t, &rx(adsb(i, t)), &mut outbox);
            }
        }
        companion.handle(t, &rx(global(t)), &mut outbox);
        companion.tick(t, &mut outbox);
        for message in outbox.drain(..) {
            match message {
                MavMessage::COMMAND_LONG(c) if c.command == MavCmd::MAV_CMD_REQUEST_MESSAGE => {
                    companion.handle(t, &rx(home()), &mut Vec::new());
                }
                MavMessage::COMMAND_LONG(c) if c.command == MavCmd::MAV_CMD_DO_SET_MODE => {
                    mode = FlightMode::Avoidance;
                    companion.handle(t, &rx(heartbeat(mode)), &mut Vec::new());
                }
                _ => {}
            }
        }
        step += 1;
    }
    let status = companion.status();
    assert!(status.in_control, "{status:?}");
    assert_eq!(status.tracks_confirmed, INTRUDERS as u64, "{status:?}");
    companion.take_decisions(&mut Vec::new());
    companion
}

/// A stream of the companion's inputs after [`START_S`]: 100 reports a
/// second (intruder `n % 100` at report `n`), the state and a tick every
/// 50 ms.
struct Feed {
    companion: Companion,
    report: usize,
    outbox: Vec<MavMessage>,
    decisions: Vec<wellclear_mavlink::companion::Decision>,
}

impl Feed {
    fn new(steady: &Companion) -> Self {
        Self {
            companion: steady.clone(),
            report: 0,
            outbox: Vec::with_capacity(64),
            decisions: Vec::with_capacity(64),
        }
    }

    fn report_time_s(&self) -> f64 {
        START_S + 0.01 * (self.report + 1) as f64
    }

    /// The next report, timed.
    fn handle_next(&mut self) -> Duration {
        let t = self.report_time_s();
        let message = rx(adsb(self.report % INTRUDERS, t));
        self.report += 1;
        let started = Instant::now();
        self.companion
            .handle(t, black_box(&message), &mut self.outbox);
        let elapsed = started.elapsed();
        // Every fifth report, the state and a tick (untimed).
        if self.report.is_multiple_of(5) {
            self.heartbeat(t);
            self.companion.handle(t, &rx(global(t)), &mut self.outbox);
            self.tick(t);
        }
        elapsed
    }

    /// The autopilot's heartbeat (OFFBOARD) once a second.
    fn heartbeat(&mut self, t: f64) {
        if self.report % 100 < 5 {
            let beat = rx(heartbeat(FlightMode::Avoidance));
            self.companion.handle(t, &beat, &mut self.outbox);
        }
    }

    fn tick(&mut self, t: f64) -> Duration {
        let started = Instant::now();
        self.companion.tick(t, &mut self.outbox);
        let elapsed = started.elapsed();
        self.outbox.clear();
        self.companion.take_decisions(&mut self.decisions);
        self.decisions.clear();
        elapsed
    }

    /// The next tick, timed, after its five reports and the state.
    fn tick_next(&mut self) -> Duration {
        let mut t = self.report_time_s();
        for _ in 0..5 {
            t = self.report_time_s();
            let message = rx(adsb(self.report % INTRUDERS, t));
            self.report += 1;
            self.companion.handle(t, &message, &mut self.outbox);
        }
        self.heartbeat(t);
        self.companion.handle(t, &rx(global(t)), &mut self.outbox);
        let sent_before = self.companion.status().setpoints_sent;
        let elapsed = self.tick(t);
        assert_eq!(self.companion.status().setpoints_sent, sent_before + 1);
        elapsed
    }

    /// Fresh from the steady state every 10 s of companion time, so that
    /// the conflict never ends.
    fn renew(&mut self, steady: &Companion) {
        if self.report >= 1000 {
            *self = Self::new(steady);
        }
    }
}

fn percentiles_us(mut samples: Vec<Duration>) -> (f64, f64, f64) {
    samples.sort_unstable();
    let at = |q: f64| {
        let i = ((q * samples.len() as f64).ceil() as usize).clamp(1, samples.len()) - 1;
        samples[i].as_secs_f64() * 1e6
    };
    (at(0.5), at(0.99), at(1.0))
}

/// 20 000 individually timed calls of each, their percentiles printed.
fn print_percentiles(steady: &Companion) {
    let mut feed = Feed::new(steady);
    let mut handles = Vec::with_capacity(20_000);
    let mut ticks = Vec::with_capacity(20_000);
    while handles.len() < 20_000 {
        feed.renew(steady);
        handles.push(feed.handle_next());
    }
    let mut feed = Feed::new(steady);
    while ticks.len() < 20_000 {
        feed.renew(steady);
        ticks.push(feed.tick_next());
    }
    let (h50, h99, hmax) = percentiles_us(handles);
    let (t50, t99, tmax) = percentiles_us(ticks);
    println!(
        "companion, {INTRUDERS} tracks: handle(ADSB_VEHICLE) p50 {h50:.1} µs, p99 {h99:.1} µs, max {hmax:.1} µs; \
         tick (set-point) p50 {t50:.1} µs, p99 {t99:.1} µs, max {tmax:.1} µs; \
         ADS-B to set-point p99 ≤ {:.1} µs (target 1000 µs)",
        h99 + t99
    );
}

fn companion(c: &mut Criterion) {
    let steady = steady_companion();
    print_percentiles(&steady);
    let mut group = c.benchmark_group("companion");
    group.bench_function("handle_adsb", |b| {
        let mut feed = Feed::new(&steady);
        b.iter_custom(|iters| {
            let mut total = Duration::ZERO;
            for _ in 0..iters {
                feed.renew(&steady);
                total += feed.handle_next();
            }
            total
        });
    });
    group.bench_function("tick_setpoint", |b| {
        let mut feed = Feed::new(&steady);
        b.iter_custom(|iters| {
            let mut total = Duration::ZERO;
            for _ in 0..iters {
                feed.renew(&steady);
                total += feed.tick_next();
            }
            total
        });
    });
    group.finish();
}

criterion_group!(benches, companion);
criterion_main!(benches);
