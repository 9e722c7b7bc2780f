//! Criterion benchmarks of one AirSim lockstep guidance step on the client
//! side (the target: at most 100 µs of client work per step, the server's
//! excluded). A step sends five requests: `simSetVehiclePose` (the
//! intruder), `moveByVelocity` (async), `simContinueForTime`, `simIsPaused`
//! and `getMultirotorState`.
//!
//! - `lockstep/client_codec`: encoding those five requests and decoding
//!   their replies, as the stand-in sends them (a float32
//!   `MultirotorState` map, bools, nils); no sockets.
//! - `lockstep/iteration_h`: one whole guidance step of the built-in H
//!   (sensing, planning, metrics and the flight) through
//!   `Simulation::step_flown_by` with the real `AirSimFlight`, over loopback
//!   TCP to a canned-reply server thread that answers every request at once
//!   from precomputed bytes and simulates nothing: the client's work plus
//!   the loopback syscalls and thread wake-ups of four round trips, an upper
//!   bound of the client's work.
//! - `lockstep/iteration_h_standin`: the same against the in-process
//!   stand-in server, whose world simulation is then included: for
//!   comparison, not the target.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]
#![allow(missing_docs)]

use std::hint::black_box;
use std::io::{Read, Write};
use std::net::{SocketAddr, TcpListener, TcpStream};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use criterion::{Criterion, criterion_group, criterion_main};
use nalgebra::{Point3, Vector3};
use wellclear_airsim::bridge::{AirSimFlight, AirSimOptions, Placement};
use wellclear_airsim::client::AirSimClient;
use wellclear_airsim::rpc::{FrameReader, Message, Value};
use wellclear_airsim::standin::{StandIn, StandInOptions};
use wellclear_airsim::types::{
    DrivetrainType, GeoPoint, KinematicsState, LandedState, MultirotorState, Pose, Vector3r,
    YawMode,
};
use wellclear_core::OwnshipState;
use wellclear_sim::plausibility::PlausibilityCheck;
use wellclear_sim::{Scenario, Simulation, StepObserver, StepOutcome, StepRecord};

const OWNSHIP: &str = "Drone1";
const INTRUDER: &str = "Intruder1";
/// The rpc timeout.
const TIMEOUT: Duration = Duration::from_secs(10);

fn scenario_h() -> Scenario {
    wellclear_io::builtin("H").unwrap().unwrap().0
}

/// H flown in lockstep, its one obstacle shown as [`INTRUDER`].
fn options() -> AirSimOptions {
    AirSimOptions {
        vehicle_name: OWNSHIP.to_owned(),
        intruder_names: vec![INTRUDER.to_owned()],
        lockstep: true,
        ..AirSimOptions::default()
    }
}

/// Where every canned `getMultirotorState` puts the ownship, in H's
/// frame: 150 m short of the intruder at H's 10 m/s, 15 s from closest
/// approach, inside t_safe = 20 s, so that every step plans around it
/// (the planner's costlier branch).
fn canned_ownship() -> OwnshipState {
    OwnshipState::new(Point3::new(250.0, 0.0, 0.0), Vector3::new(10.0, 0.0, 0.0))
}

/// [`canned_ownship`] as AirSim reports it (the vehicle spawned at the
/// world origin, so its local frame is the world's).
fn canned_state(placement: &Placement) -> MultirotorState {
    let own = canned_ownship();
    MultirotorState {
        kinematics_estimated: KinematicsState {
            position: Vector3r::from_ned(
                &placement.world_from_scenario(&own.position_ned_m).coords,
            ),
            linear_velocity: Vector3r::from_ned(&own.velocity_ned_mps),
            linear_acceleration: Vector3r {
                x_val: 0.01,
                y_val: -0.02,
                z_val: 0.03,
            },
            ..KinematicsState::default()
        },
        gps_location: GeoPoint {
            latitude: 47.643_714,
            longitude: -122.140_165,
            altitude: 162.0,
        },
        timestamp: 1_234_567_890_123,
        landed_state: LandedState::Flying,
        ..MultirotorState::default()
    }
}

/// One msgpack value's bytes.
fn msgpack(value: &Value) -> Vec<u8> {
    let mut bytes = Vec::new();
    rmpv::encode::write_value(&mut bytes, value).unwrap();
    bytes
}

/// The ownship in the scenario's frame, from its state (as the flight
/// reads it).
fn ownship_of(state: &MultirotorState, placement: &Placement) -> OwnshipState {
    let k = &state.kinematics_estimated;
    OwnshipState::new(
        placement.scenario_from_world(&Point3::from(k.position.to_ned())),
        k.linear_velocity.to_ned(),
    )
}

// --- lockstep/client_codec ---------------------------------------------

/// The replies' ids: those of a step some 4000 steps into a run.
const FIRST_ID: u32 = 20_000;

/// The method of each of a step's requests, in order.
const STEP_METHODS: [&str; 5] = [
    "simSetVehiclePose",
    "moveByVelocity",
    "simContinueForTime",
    "simIsPaused",
    "getMultirotorState",
];

/// The reply to request `index` of a step with id `id`.
fn step_reply(index: usize, id: u32, state: &Value) -> Vec<u8> {
    let result = match STEP_METHODS[index] {
        "simSetVehiclePose" | "simContinueForTime" => Value::Nil,
        // The move's reply (true: its duration elapsed); the client reads
        // and drops it.
        "moveByVelocity" | "simIsPaused" => Value::from(true),
        _ => state.clone(),
    };
    let mut bytes = Vec::new();
    Message::Response {
        id,
        error: Value::Nil,
        result,
    }
    .encode(&mut bytes);
    bytes
}

/// The next message of `reader`, which must be the successful reply to `id`.
fn reply_to(reader: &mut FrameReader, id: u32) -> Value {
    match reader.next_message().unwrap() {
        Some(Message::Response {
            id: got,
            error: Value::Nil,
            result,
        }) if got == id => result,
        other => panic!("expected the reply to {id}, got {other:?}"),
    }
}

fn bench_client_codec(c: &mut Criterion) {
    let placement = Placement::default();
    let state = canned_state(&placement).to_value_f32();
    let replies: Vec<Vec<u8>> = (0..STEP_METHODS.len())
        .map(|i| step_reply(i, FIRST_ID + i as u32, &state))
        .collect();
    // The requests are kept and their ids and params replaced, so that the
    // method names are not allocated again: the client writes them from
    // `&str`.
    let mut requests: Vec<Message> = STEP_METHODS
        .iter()
        .map(|method| Message::Request {
            id: 0,
            method: (*method).to_owned(),
            params: Vec::new(),
        })
        .collect();
    let mut out = Vec::with_capacity(1024);
    let mut reader = FrameReader::new();
    let intruder_at = Point3::new(400.0, 0.0, 10.0);
    let intruder_velocity = Vector3::zeros();
    let setpoint = Vector3::new(10.0, 0.4, -0.3);
    let dt_s = 1.0 / 75.0;
    // The client's per-request work: build the params, encode the request
    // into its write buffer, push the received bytes, decode the reply.
    let mut round_trip = |index: usize, params: Vec<Value>| -> Value {
        let id = FIRST_ID + index as u32;
        let Message::Request {
            id: request_id,
            params: request_params,
            ..
        } = &mut requests[index]
        else {
            unreachable!()
        };
        *request_id = id;
        *request_params = params;
        out.clear();
        requests[index].encode(&mut out);
        black_box(out.as_slice());
        reader.push(black_box(&replies[index]));
        reply_to(&mut reader, id)
    };
    c.bench_function("lockstep/client_codec", |b| {
        b.iter(|| {
            let pose = placement.pose_of(black_box(&intruder_at), black_box(&intruder_velocity));
            round_trip(
                0,
                vec![pose.to_value(), Value::from(true), Value::from(INTRUDER)],
            );
            let v = black_box(&setpoint);
            let moved = round_trip(
                1,
                vec![
                    Value::F64(v.x),
                    Value::F64(v.y),
                    Value::F64(v.z),
                    Value::F64(4.0 * dt_s),
                    DrivetrainType::MaxDegreeOfFreedom.to_value(),
                    YawMode::default().to_value(),
                    Value::from(OWNSHIP),
                ],
            );
            black_box(moved.as_bool());
            round_trip(2, vec![Value::F64(black_box(dt_s))]);
            let paused = round_trip(3, Vec::new()).as_bool().unwrap();
            assert!(paused);
            let result = round_trip(4, vec![Value::from(OWNSHIP)]);
            let state = MultirotorState::try_from_value(&result).unwrap();
            ownship_of(&state, &placement)
        });
    });
    assert_eq!(reader.buffered_bytes(), 0);
}

// --- lockstep/iteration_h ------------------------------------------------

/// A loopback server of one connection that answers each request at once
/// with canned result bytes, simulating nothing: `getMultirotorState`
/// answers `state`, the bools `true`, the versions 1, the void methods
/// nil, anything else an error.
struct CannedServer {
    address: SocketAddr,
    thread: Option<JoinHandle<()>>,
}

impl CannedServer {
    fn spawn(state: &MultirotorState) -> Self {
        let state = msgpack(&state.to_value_f32());
        let listener = TcpListener::bind("127.0.0.1:0").unwrap();
        let address = listener.local_addr().unwrap();
        let thread = std::thread::spawn(move || {
            let (stream, _) = listener.accept().unwrap();
            serve(stream, &state);
        });
        Self {
            address,
            thread: Some(thread),
        }
    }

    /// Waits for the server thread (it ends when the client disconnects).
    fn join(mut self) {
        if let Some(thread) = self.thread.take() {
            thread.join().unwrap();
        }
    }
}

fn serve(mut stream: TcpStream, state: &[u8]) {
    stream.set_nodelay(true).unwrap();
    let mut buf = vec![0_u8; 64 * 1024];
    let mut pending = Vec::with_capacity(64 * 1024);
    let mut out = Vec::with_capacity(4096);
    loop {
        let n = match stream.read(&mut buf) {
            Ok(0) | Err(_) => return,
            Ok(n) => n,
        };
        pending.extend_from_slice(&buf[..n]);
        let mut used = 0;
        while let Some(len) = frame_len(&pending[used..]) {
            let (id, method) = request_head(&pending[used..used + len]);
            answer(&mut out, id, method, state);
            used += len;
        }
        pending.drain(..used);
        if !out.is_empty() {
            if stream.write_all(&out).is_err() {
                return;
            }
            out.clear();
        }
    }
}

/// The length of the msgpack value at the start of `bytes`, `None` if it
/// is not all there; only what the client sends is understood.
fn frame_len(bytes: &[u8]) -> Option<usize> {
    let mut pos = 0_usize;
    // Values still to skip.
    let mut items = 1_usize;
    while items > 0 {
        items -= 1;
        let marker = *bytes.get(pos)?;
        let length = |n: usize| -> Option<usize> {
            let field = bytes.get(pos + 1..pos + 1 + n)?;
            Some(field.iter().fold(0, |acc, &b| (acc << 8) | usize::from(b)))
        };
        let (size, children) = match marker {
            0x00..=0x7f | 0xe0..=0xff | 0xc0 | 0xc2 | 0xc3 => (1, 0),
            0x80..=0x8f => (1, 2 * usize::from(marker & 0x0f)),
            0x90..=0x9f => (1, usize::from(marker & 0x0f)),
            0xa0..=0xbf => (1 + usize::from(marker & 0x1f), 0),
            0xcc | 0xd0 => (2, 0),
            0xcd | 0xd1 => (3, 0),
            0xca | 0xce | 0xd2 => (5, 0),
            0xcb | 0xcf | 0xd3 => (9, 0),
            0xd9 => (2 + length(1)?, 0),
            0xda => (3 + length(2)?, 0),
            0xdc => (3, length(2)?),
            0xde => (3, 2 * length(2)?),
            other => panic!("canned server: unexpected msgpack marker {other:#04x}"),
        };
        pos += size;
        items += children;
    }
    (pos <= bytes.len()).then_some(pos)
}

/// The id and method name of the request `frame`, `[0, id, method, params]`.
fn request_head(frame: &[u8]) -> (u32, &[u8]) {
    assert_eq!(frame[..2], [0x94, 0x00], "canned server: not a request");
    let (id, rest) = match frame[2] {
        id @ 0x00..=0x7f => (u32::from(id), &frame[3..]),
        0xcc => (u32::from(frame[3]), &frame[4..]),
        0xcd => (
            u32::from(u16::from_be_bytes([frame[3], frame[4]])),
            &frame[5..],
        ),
        0xce => (
            u32::from_be_bytes([frame[3], frame[4], frame[5], frame[6]]),
            &frame[7..],
        ),
        other => panic!("canned server: unexpected id marker {other:#04x}"),
    };
    let (len, rest) = match rest[0] {
        marker @ 0xa0..=0xbf => (usize::from(marker & 0x1f), &rest[1..]),
        0xd9 => (usize::from(rest[1]), &rest[2..]),
        other => panic!("canned server: unexpected method marker {other:#04x}"),
    };
    (id, &rest[..len])
}

/// Appends the reply `[1, id, nil, result]` to `out`.
fn answer(out: &mut Vec<u8>, id: u32, method: &[u8], state: &[u8]) {
    let result: &[u8] = match method {
        // moveByVelocity is answered at once (true: as if its duration
        // had elapsed); the client drops the reply.
        b"ping" | b"moveByVelocity" | b"simIsPaused" => &[0xc3],
        b"getServerVersion" | b"getMinRequiredClientVersion" => &[0x01],
        b"simSetVehiclePose" | b"simContinueForTime" => &[0xc0],
        b"getMultirotorState" => state,
        other => {
            Message::Response {
                id,
                error: Value::from(format!(
                    "canned server: no reply for {}",
                    String::from_utf8_lossy(other)
                )),
                result: Value::Nil,
            }
            .encode(out);
            return;
        }
    };
    out.extend_from_slice(&[0x94, 0x01]);
    match id {
        0..=0x7f => out.push(id as u8),
        0x80..=0xff => out.extend_from_slice(&[0xcc, id as u8]),
        0x100..=0xffff => {
            out.push(0xcd);
            out.extend_from_slice(&(id as u16).to_be_bytes());
        }
        _ => {
            out.push(0xce);
            out.extend_from_slice(&id.to_be_bytes());
        }
    }
    out.push(0xc0);
    out.extend_from_slice(result);
}

// --- the runs ------------------------------------------------------------

/// A run of H in progress and its observer (fly_in_airsim's).
struct Run<'s> {
    simulation: Simulation<'s>,
    check: PlausibilityCheck,
}

impl<'s> Run<'s> {
    fn new(scenario: &'s Scenario, start: OwnshipState) -> Self {
        let mut simulation = Simulation::try_new(scenario).unwrap();
        simulation.start_from(start).unwrap();
        Self {
            simulation,
            check: PlausibilityCheck::new(scenario),
        }
    }
}

/// Times `iters` steps flown through `client`, starting the run again
/// with `restart` (untimed) whenever it ends, so that every timed step is
/// a step of a run in progress.
fn time_steps<'s>(
    iters: u64,
    client: &mut AirSimClient,
    scenario: &'s Scenario,
    options: &AirSimOptions,
    run: &mut Run<'s>,
    restart: &mut impl FnMut(&mut AirSimClient) -> OwnshipState,
) -> Duration {
    let mut total = Duration::ZERO;
    let mut left = iters;
    while left > 0 {
        let mut flight = AirSimFlight::new(client, scenario, options).unwrap();
        let started = Instant::now();
        let mut ended = false;
        while left > 0 && !ended {
            let outcome = run
                .simulation
                .step_flown_by(&mut run.check, &mut flight)
                .unwrap();
            left -= 1;
            ended = outcome != StepOutcome::Continue;
        }
        total += started.elapsed();
        drop(flight);
        if ended {
            *run = Run::new(scenario, restart(client));
        }
    }
    total
}

/// Whether the planner steered around an obstacle in any step seen.
#[derive(Default)]
struct Avoided(bool);

impl StepObserver for Avoided {
    fn on_step(&mut self, record: &StepRecord<'_>) {
        self.0 |= record.target_obstacle.is_some();
    }
}

fn bench_iteration_h(c: &mut Criterion) {
    let scenario = scenario_h();
    let options = options();
    let server = CannedServer::spawn(&canned_state(&options.placement));
    let mut client = AirSimClient::connect(&server.address.to_string(), TIMEOUT).unwrap();
    let start = canned_ownship();

    // What each step costs the client: five calls, one simIsPaused poll,
    // the move's reply dropped; and the planner avoids.
    let before = client.rpc_stats();
    let mut run = Run::new(&scenario, start);
    let mut avoided = Avoided::default();
    let steps = 20;
    {
        let mut flight = AirSimFlight::new(&mut client, &scenario, &options).unwrap();
        for _ in 0..steps {
            let outcome = run
                .simulation
                .step_flown_by(&mut (&mut run.check, &mut avoided), &mut flight)
                .unwrap();
            assert_eq!(outcome, StepOutcome::Continue);
        }
    }
    let after = client.rpc_stats();
    assert_eq!(after.calls - before.calls, 5 * steps);
    assert_eq!(
        after.async_replies_dropped - before.async_replies_dropped,
        steps
    );
    assert!(
        avoided.0,
        "the canned state must make H's intruder critical"
    );

    run = Run::new(&scenario, start);
    bench_steps(
        c,
        "lockstep/iteration_h",
        &mut client,
        &scenario,
        &options,
        &mut run,
        |_: &mut AirSimClient| start,
    );
    drop(client);
    server.join();
}

/// Benchmarks `name`: guidance steps of `run` through `client`, a run
/// that ends restarted from `restart`'s state (not timed).
fn bench_steps<'s>(
    c: &mut Criterion,
    name: &str,
    client: &mut AirSimClient,
    scenario: &'s Scenario,
    options: &AirSimOptions,
    run: &mut Run<'s>,
    mut restart: impl FnMut(&mut AirSimClient) -> OwnshipState,
) {
    c.bench_function(name, |b| {
        b.iter_custom(|iters| time_steps(iters, client, scenario, options, run, &mut restart));
    });
}

// --- lockstep/iteration_h_standin ----------------------------------------

/// How long the ownship flies H's initial velocity before a run, s (as
/// fly_in_airsim's run-up).
const RUN_UP_S: f64 = 5.0;

/// Places the stand-in's ownship behind H's start, flies it onto its
/// start velocity, and returns the state it reached.
fn standin_start(
    client: &mut AirSimClient,
    scenario: &Scenario,
    options: &AirSimOptions,
) -> OwnshipState {
    let start = &scenario.ownship;
    let behind = start.position_ned_m - start.velocity_ned_mps * RUN_UP_S;
    let pose = options.placement.pose_of(&behind, &start.velocity_ned_mps);
    client.sim_set_vehicle_pose(&pose, true, OWNSHIP).unwrap();
    client
        .move_by_velocity_async(
            &start.velocity_ned_mps,
            RUN_UP_S + 1.0,
            DrivetrainType::MaxDegreeOfFreedom,
            YawMode::default(),
            OWNSHIP,
        )
        .unwrap();
    client.sim_continue_for_time(RUN_UP_S).unwrap();
    assert!(client.sim_is_paused().unwrap());
    let state = client.get_multirotor_state(OWNSHIP).unwrap();
    ownship_of(&state, &options.placement)
}

fn bench_iteration_h_standin(c: &mut Criterion) {
    let scenario = scenario_h();
    let options = options();
    let server = StandIn::spawn(
        "127.0.0.1:0",
        StandInOptions {
            // Only the take-off runs on the clock.
            clock_speed: 20.0,
            vehicles: vec![
                (OWNSHIP.to_owned(), Pose::default()),
                (INTRUDER.to_owned(), Pose::default()),
            ],
            ..StandInOptions::default()
        },
    )
    .unwrap();
    let mut client = AirSimClient::connect(&server.local_addr().to_string(), TIMEOUT).unwrap();
    client.enable_api_control(true, OWNSHIP).unwrap();
    assert!(client.arm_disarm(true, OWNSHIP).unwrap());
    assert!(client.takeoff(20.0, OWNSHIP).unwrap());
    client.sim_pause(true).unwrap();
    let restart = |client: &mut AirSimClient| standin_start(client, &scenario, &options);
    let mut run = Run::new(&scenario, restart(&mut client));
    bench_steps(
        c,
        "lockstep/iteration_h_standin",
        &mut client,
        &scenario,
        &options,
        &mut run,
        restart,
    );
    drop(client);
    server.shutdown();
}

criterion_group!(
    benches,
    bench_client_codec,
    bench_iteration_h,
    bench_iteration_h_standin
);
criterion_main!(benches);
