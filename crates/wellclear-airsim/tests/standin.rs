//! The stand-in server over TCP: through the crate's own AirSimClient, and
//! with raw msgpack (rmpv over a TcpStream) for the protocol's edges.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use std::io::{BufRead, BufReader, Read, Write};
use std::net::{SocketAddr, TcpStream};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use nalgebra::{Point3, Vector3};
use proptest::prelude::*;
use wellclear_airsim::client::{AirSimClient, ClientError, ServerFlavour};
use wellclear_airsim::rpc::{RpcError, Value};
use wellclear_airsim::standin::{Faults, GARBAGE, StandIn, StandInOptions};
use wellclear_airsim::types::{DrivetrainType, LandedState, Pose, YawMode};

const TIMEOUT: Duration = Duration::from_secs(20);

fn spawn(options: StandInOptions) -> StandIn {
    StandIn::spawn("127.0.0.1:0", options).unwrap()
}

/// The default world with `faults` injected.
fn spawn_faulty(faults: Faults) -> StandIn {
    spawn(StandInOptions {
        faults,
        ..StandInOptions::default()
    })
}

fn client(server: &StandIn) -> AirSimClient {
    AirSimClient::connect(&server.local_addr().to_string(), TIMEOUT).unwrap()
}

/// A client whose Drone1 is armed under API control.
fn armed(server: &StandIn) -> AirSimClient {
    let mut c = client(server);
    c.enable_api_control(true, "").unwrap();
    assert!(c.arm_disarm(true, "").unwrap());
    c
}

/// Raw msgpack-rpc over a TcpStream, encoded and decoded with rmpv alone.
struct Raw {
    stream: TcpStream,
}

impl Raw {
    fn connect(addr: SocketAddr) -> Self {
        let stream = TcpStream::connect(addr).unwrap();
        stream.set_read_timeout(Some(TIMEOUT)).unwrap();
        Self { stream }
    }

    fn send(&mut self, id: u32, method: &str, params: Vec<Value>) {
        let request = Value::Array(vec![
            Value::from(0),
            Value::from(id),
            Value::from(method),
            Value::Array(params),
        ]);
        let mut bytes = Vec::new();
        rmpv::encode::write_value(&mut bytes, &request).unwrap();
        self.stream.write_all(&bytes).unwrap();
    }

    /// The next response: id, error, result.
    fn recv(&mut self) -> (u32, Value, Value) {
        let value = rmpv::decode::read_value(&mut self.stream).unwrap();
        let Value::Array(items) = value else {
            panic!("not an array: {value}")
        };
        assert_eq!(items.len(), 4, "{items:?}");
        assert_eq!(items[0].as_u64(), Some(1));
        let id = items[1].as_u64().unwrap() as u32;
        (id, items[2].clone(), items[3].clone())
    }

    /// One call: its error and result.
    fn call(&mut self, id: u32, method: &str, params: Vec<Value>) -> (Value, Value) {
        self.send(id, method, params);
        let (got, error, result) = self.recv();
        assert_eq!(got, id);
        (error, result)
    }

    /// Whether the server closed the connection (within the timeout).
    fn closed(&mut self) -> bool {
        let mut byte = [0_u8; 1];
        match self.stream.read(&mut byte) {
            Ok(0) => true,
            Ok(_) => false,
            Err(e) => e.kind() == std::io::ErrorKind::ConnectionReset,
        }
    }
}

fn velocity_params(v: [f64; 3], duration_s: f64) -> Vec<Value> {
    vec![
        Value::F64(v[0]),
        Value::F64(v[1]),
        Value::F64(v[2]),
        Value::F64(duration_s),
        Value::from(0),
        YawMode::default().to_value(),
        Value::from(""),
    ]
}

fn map_get<'a>(value: &'a Value, key: &str) -> &'a Value {
    let Value::Map(entries) = value else {
        panic!("not a map: {value}")
    };
    &entries
        .iter()
        .find(|(k, _)| k.as_str() == Some(key))
        .unwrap()
        .1
}

#[test]
fn versions_follow_the_flavour() {
    for (flavour, version) in [(ServerFlavour::AirSim, 1), (ServerFlavour::CosysAirSim, 4)] {
        let server = spawn(StandInOptions {
            flavour,
            ..StandInOptions::default()
        });
        let mut c = client(&server);
        assert_eq!((c.flavour(), c.server_version()), (flavour, version));
        assert_eq!(c.get_min_required_client_version().unwrap(), version);
        assert!(c.ping().unwrap());
        let mut raw = Raw::connect(server.local_addr());
        assert_eq!(
            raw.call(7, "getServerVersion", vec![]),
            (Value::Nil, Value::from(version))
        );
    }
}

#[test]
fn takeoff_flies_to_three_metres() {
    let server = spawn(StandInOptions {
        clock_speed: 10.0,
        ..StandInOptions::default()
    });
    let mut c = armed(&server);
    let before = c.get_multirotor_state("").unwrap();
    assert_eq!(before.landed_state, LandedState::Landed);
    assert!(c.takeoff(20.0, "").unwrap());
    let state = c.get_multirotor_state("Drone1").unwrap();
    assert_eq!(state.landed_state, LandedState::Flying);
    let z = state.kinematics_estimated.position.z_val;
    assert!((z + 3.0).abs() <= 0.1, "{z}");
    assert!(state.timestamp > before.timestamp + 2_000_000_000);
}

#[test]
fn a_paused_move_advances_with_continue_for_time() {
    let server = spawn(StandInOptions {
        clock_speed: 10.0,
        ..StandInOptions::default()
    });
    let mut c = armed(&server);
    assert!(c.takeoff(20.0, "").unwrap());
    c.sim_pause(true).unwrap();
    c.sim_continue_for_time(10.0).unwrap(); // settle the hover
    let start = c.get_multirotor_state("").unwrap();
    let v = Vector3::new(1.0, 0.5, 0.0);
    c.move_by_velocity_async(
        &v,
        2.0,
        DrivetrainType::MaxDegreeOfFreedom,
        YawMode::default(),
        "",
    )
    .unwrap();
    let mut north = Vec::new();
    for _ in 0..4 {
        c.sim_continue_for_time(0.5).unwrap();
        assert!(c.sim_is_paused().unwrap());
        north.push(
            c.get_multirotor_state("")
                .unwrap()
                .kinematics_estimated
                .position
                .x_val,
        );
    }
    assert!(north.windows(2).all(|w| w[1] > w[0]), "{north:?}");
    let end = c.get_multirotor_state("").unwrap();
    assert_eq!(end.timestamp - start.timestamp, 2_000_000_000);
    // The move's reply (true) came in while the client read: dropped.
    assert_eq!(c.rpc_stats().async_error_replies, 0);
    // At rest where a linear response puts it: v t in all.
    c.sim_continue_for_time(15.0).unwrap();
    let rest = c.get_multirotor_state("").unwrap().kinematics_estimated;
    let moved = rest.position.to_ned() - start.kinematics_estimated.position.to_ned();
    assert!((moved - v * 2.0).norm() < 0.1, "{moved}");
    assert!(rest.linear_velocity.to_ned().norm() < 0.02);
}

#[test]
fn a_pipelined_move_is_cancelled_by_the_next_and_replies_come_out_of_order() {
    let server = spawn(StandInOptions::default());
    let mut raw = Raw::connect(server.local_addr());
    raw.call(1, "simPause", vec![Value::from(true)]);
    raw.call(
        2,
        "enableApiControl",
        vec![Value::from(true), Value::from("")],
    );
    assert_eq!(
        raw.call(3, "armDisarm", vec![Value::from(true), Value::from("")])
            .1,
        Value::from(true)
    );
    raw.send(10, "moveByVelocity", velocity_params([1.0, 0.0, 0.0], 10.0));
    raw.send(11, "moveByVelocity", velocity_params([0.0, 1.0, 0.0], 0.5));
    raw.send(12, "ping", vec![]);
    raw.send(13, "simContinueForTime", vec![Value::F64(1.0)]);
    let replies: Vec<_> = (0..4).map(|_| raw.recv()).collect();
    let order: Vec<u32> = replies.iter().map(|r| r.0).collect();
    assert_eq!(order, [10, 12, 11, 13]);
    assert_eq!(
        (replies[0].1.clone(), replies[0].2.clone()),
        (Value::Nil, Value::from(false))
    );
    assert_eq!(replies[1].2, Value::from(true));
    assert_eq!(replies[2].2, Value::from(true));
    assert_eq!(replies[3].2, Value::Nil);
    // cancelLastTask answers the running move false.
    raw.send(14, "moveByVelocity", velocity_params([1.0, 0.0, 0.0], 10.0));
    raw.send(15, "cancelLastTask", vec![Value::from("Drone1")]);
    assert_eq!(raw.recv(), (14, Value::Nil, Value::from(false)));
    assert_eq!(raw.recv(), (15, Value::Nil, Value::Nil));
}

#[test]
fn kinematics_are_local_and_object_poses_world_after_add_vehicle() {
    let server = spawn(StandInOptions::default());
    let mut c = client(&server);
    c.sim_pause(true).unwrap();
    let spawn_at = Point3::new(10.0, 5.0, 0.0);
    assert!(
        c.sim_add_vehicle(
            "Drone2",
            "simpleflight",
            &Pose::from_position_ned_m(&spawn_at),
            ""
        )
        .unwrap()
    );
    assert!(
        !c.sim_add_vehicle("Drone2", "simpleflight", &Pose::default(), "")
            .unwrap()
    );
    assert!(
        !c.sim_add_vehicle("Car1", "physxcar", &Pose::default(), "")
            .unwrap()
    );
    assert_eq!(c.list_vehicles().unwrap(), ["Drone1", "Drone2"]);
    let state = c.get_multirotor_state("Drone2").unwrap();
    assert_eq!(
        state.kinematics_estimated.position.to_ned(),
        Vector3::zeros()
    );
    assert_eq!(
        c.sim_get_vehicle_pose("Drone2").unwrap().position_ned_m(),
        Point3::origin()
    );
    assert_eq!(
        c.sim_get_object_pose("Drone2").unwrap().position_ned_m(),
        spawn_at
    );
    // Flown up 3 m and teleported 2 m north in its local frame.
    c.enable_api_control(true, "Drone2").unwrap();
    assert!(c.arm_disarm(true, "Drone2").unwrap());
    c.sim_set_vehicle_pose(
        &Pose::from_position_ned_m(&Point3::new(2.0, 0.0, -3.0)),
        true,
        "Drone2",
    )
    .unwrap();
    let local = c
        .get_multirotor_state("Drone2")
        .unwrap()
        .kinematics_estimated
        .position;
    assert_eq!(local.to_ned(), Vector3::new(2.0, 0.0, -3.0));
    assert_eq!(
        c.sim_get_vehicle_pose("Drone2").unwrap().position_ned_m(),
        Point3::new(2.0, 0.0, -3.0)
    );
    let world = c.sim_get_object_pose("Drone2").unwrap().position_ned_m();
    assert_eq!(world, Point3::new(12.0, 5.0, -3.0));
    c.sim_continue_for_time(2.0).unwrap();
    let hover = c.get_multirotor_state("Drone2").unwrap();
    assert_eq!(hover.landed_state, LandedState::Flying);
    assert!(
        (hover.kinematics_estimated.position.to_ned() - Vector3::new(2.0, 0.0, -3.0)).norm() < 1e-6
    );
}

#[test]
fn objects_unknown_are_nan_poses_and_known_ones_move() {
    let cube = Pose::from_position_ned_m(&Point3::new(1.0, 2.0, -3.0));
    let server = spawn(StandInOptions {
        objects: vec![("Cube".to_owned(), cube)],
        ..StandInOptions::default()
    });
    let mut c = client(&server);
    assert_eq!(c.sim_get_object_pose("Cube").unwrap(), cube);
    assert!(matches!(
        c.sim_get_object_pose("Sphere"),
        Err(ClientError::Reply { .. })
    ));
    let moved = Pose::from_position_ned_m(&Point3::new(4.0, 5.0, -6.0));
    assert!(c.sim_set_object_pose("Cube", &moved, true).unwrap());
    assert!(!c.sim_set_object_pose("Sphere", &moved, true).unwrap());
    assert_eq!(c.sim_get_object_pose("Cube").unwrap(), moved);
    // On the wire: float32 NaNs, with one argument or with Cosys' two.
    let mut raw = Raw::connect(server.local_addr());
    for params in [
        vec![Value::from("Sphere")],
        vec![Value::from("Sphere"), Value::from(true)],
    ] {
        let (error, pose) = raw.call(1, "simGetObjectPose", params);
        assert_eq!(error, Value::Nil);
        for part in ["position", "orientation"] {
            let Value::Map(entries) = map_get(&pose, part) else {
                panic!()
            };
            assert!(
                entries
                    .iter()
                    .all(|(_, v)| matches!(v, Value::F32(x) if x.is_nan())),
                "{pose}"
            );
        }
    }
}

#[test]
fn errors_are_rpclibs() {
    let server = spawn(StandInOptions::default());
    let mut raw = Raw::connect(server.local_addr());
    let cases = [
        (
            "fly",
            vec![Value::from(1), Value::from(2)],
            "rpclib: server could not find function 'fly' with argument count 2.",
        ),
        (
            "hover",
            vec![],
            "rpclib: client error C0002: Function 'hover' was called with an invalid number of arguments. Expected: 1, got: 0",
        ),
        (
            "simPause",
            vec![Value::from("yes")],
            "rpclib: function 'simPause' (called with 1 arg(s)) threw an exception. The exception contained this information: std::bad_cast (argument 0, is_paused: expected a bool, got a string).",
        ),
        (
            "moveByVelocity",
            velocity_params([1.0, 0.0, 0.0], 1.0),
            "rpclib: function 'moveByVelocity' (called with 7 arg(s)) threw an exception. The exception contained this information: Vehicle cannot be controlled because it is not in API control mode: requestApiControl() must be called before using API control.",
        ),
        (
            "getMultirotorState",
            vec![Value::from("Drone9")],
            "rpclib: function 'getMultirotorState' (called with 1 arg(s)) threw an exception. The exception contained this information: Vehicle API for 'Drone9' is not available. This could either because this is simulation-only API or this vehicle does not exist.",
        ),
    ];
    for (id, (method, params, message)) in cases.into_iter().enumerate() {
        let (error, result) = raw.call(id as u32, method, params);
        assert_eq!((error.as_str(), result), (Some(message), Value::Nil));
    }
    // The connection serves on.
    assert_eq!(
        raw.call(99, "ping", vec![]),
        (Value::Nil, Value::from(true))
    );
    // Through the client: the error's text is kept.
    let mut c = client(&server);
    match c.takeoff(5.0, "") {
        Err(ClientError::Rpc(RpcError::Remote { message, .. })) => {
            assert!(message.contains("API control"), "{message}")
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn garbage_closes_only_its_connection() {
    let server = spawn(StandInOptions::default());
    let mut good = Raw::connect(server.local_addr());
    assert_eq!(good.call(1, "ping", vec![]).1, Value::from(true));
    let mut bad = Raw::connect(server.local_addr());
    bad.stream
        .write_all(&[0x94, 0x00, 0x01, 0xc1, 0xff, 0xff])
        .unwrap();
    assert!(bad.closed());
    let mut not_rpc = Raw::connect(server.local_addr());
    rmpv::encode::write_value(&mut not_rpc.stream, &Value::from("hello")).unwrap();
    assert!(not_rpc.closed());
    assert_eq!(good.call(2, "ping", vec![]).1, Value::from(true));
    assert_eq!(server.malformed_connections(), 2);
    assert!(client(&server).ping().unwrap());
}

#[test]
fn several_clients_share_the_world() {
    let server = spawn(StandInOptions::default());
    let mut a = armed(&server);
    let mut b = client(&server);
    assert!(
        b.arm_disarm(true, "").unwrap(),
        "API control is the vehicle's, not the connection's"
    );
    a.sim_pause(true).unwrap();
    assert!(b.sim_is_paused().unwrap());
    b.sim_pause(false).unwrap();
    assert!(!a.sim_is_paused().unwrap());
    assert_eq!(server.calls().iter().filter(|m| *m == "ping").count(), 2);
}

#[test]
fn fault_error_on_answers_an_rpclib_exception() {
    let server = spawn_faulty(Faults {
        error_on: Some("getMultirotorState".to_owned()),
        ..Faults::default()
    });
    let mut c = client(&server);
    match c.get_multirotor_state("") {
        Err(ClientError::Rpc(RpcError::Remote { message, .. })) => {
            assert!(
                message.starts_with("rpclib: function 'getMultirotorState'"),
                "{message}"
            );
            assert!(message.contains("error_on"), "{message}");
        }
        other => panic!("{other:?}"),
    }
    assert!(c.ping().unwrap());
}

#[test]
fn fault_delay_on_holds_a_reply_while_others_are_served() {
    let server = spawn_faulty(Faults {
        delay_on: Some(("simIsPaused".to_owned(), 0.3)),
        ..Faults::default()
    });
    let mut raw = Raw::connect(server.local_addr());
    let start = Instant::now();
    raw.send(1, "simIsPaused", vec![]);
    raw.send(2, "ping", vec![]);
    // The ping, sent after it, is answered first.
    assert_eq!(raw.recv().0, 2);
    assert_eq!(raw.recv(), (1, Value::Nil, Value::from(false)));
    assert!(start.elapsed() >= Duration::from_millis(300));
}

#[test]
fn fault_vanish_after_calls_closes_everything_and_stops_listening() {
    let server = spawn_faulty(Faults {
        vanish_after_calls: Some(5),
        ..Faults::default()
    });
    let mut other = Raw::connect(server.local_addr());
    let mut c = client(&server); // ping, getServerVersion, getMinRequiredClientVersion
    assert!(c.ping().unwrap()); // 4
    assert_eq!(other.call(1, "ping", vec![]).1, Value::from(true)); // 5
    assert!(matches!(
        c.ping(),
        Err(ClientError::Rpc(RpcError::Closed { .. }))
    ));
    assert!(other.closed());
    assert!(!server.is_serving());
    let deadline = Instant::now() + Duration::from_secs(2);
    while TcpStream::connect(server.local_addr()).is_ok() {
        assert!(Instant::now() < deadline, "still listening");
        std::thread::sleep(Duration::from_millis(10));
    }
}

#[test]
fn fault_garbage_after_calls_answers_bytes_that_are_not_msgpack_rpc() {
    let server = spawn_faulty(Faults {
        garbage_after_calls: Some(3),
        ..Faults::default()
    });
    let mut c = client(&server);
    assert!(matches!(
        c.ping(),
        Err(ClientError::Rpc(RpcError::Protocol(_)))
    ));
    let mut raw = Raw::connect(server.local_addr());
    raw.send(1, "ping", vec![]);
    let mut got = vec![0_u8; GARBAGE.len()];
    raw.stream.read_exact(&mut got).unwrap();
    assert_eq!(got, GARBAGE);
}

#[test]
fn the_binary_prints_its_address_and_stops_when_stdin_closes() {
    let mut child = Command::new(env!("CARGO_BIN_EXE_wellclear-airsim-standin"))
        .args([
            "--listen",
            "127.0.0.1:0",
            "--flavour",
            "cosys-airsim",
            "--vehicle",
            "A",
            "--vehicle",
            "B=10,0,0",
        ])
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .spawn()
        .unwrap();
    let mut line = String::new();
    BufReader::new(child.stdout.take().unwrap())
        .read_line(&mut line)
        .unwrap();
    let address = line
        .trim()
        .strip_prefix("listening on ")
        .unwrap()
        .to_owned();
    assert!(address.starts_with("127.0.0.1:"), "{line}");
    let mut c = AirSimClient::connect(&address, TIMEOUT).unwrap();
    assert_eq!(c.flavour(), ServerFlavour::CosysAirSim);
    assert_eq!(c.list_vehicles().unwrap(), ["A", "B"]);
    assert_eq!(
        c.sim_get_object_pose("B").unwrap().position_ned_m(),
        Point3::new(10.0, 0.0, 0.0)
    );
    drop(child.stdin.take());
    let deadline = Instant::now() + Duration::from_secs(10);
    loop {
        if let Some(status) = child.try_wait().unwrap() {
            assert!(status.success());
            break;
        }
        assert!(
            Instant::now() < deadline,
            "still running after stdin closed"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 48, ..ProptestConfig::default() })]

    /// Whatever bytes a client sends, the server lives: a fresh connection
    /// is still answered.
    #[test]
    fn random_bytes_never_kill_the_server(
        chunks in proptest::collection::vec(proptest::collection::vec(any::<u8>(), 0..256), 1..8),
        request_first in any::<bool>(),
    ) {
        let server = spawn(StandInOptions::default());
        let mut raw = Raw::connect(server.local_addr());
        if request_first {
            // A valid request then noise: the reply may or may not come.
            raw.send(1, "moveByVelocity", velocity_params([1.0, 0.0, 0.0], 1.0));
        }
        for chunk in &chunks {
            if raw.stream.write_all(chunk).is_err() {
                break;
            }
        }
        drop(raw);
        let mut fresh = Raw::connect(server.local_addr());
        prop_assert_eq!(fresh.call(7, "ping", vec![]), (Value::Nil, Value::from(true)));
        prop_assert!(server.is_serving());
    }
}
