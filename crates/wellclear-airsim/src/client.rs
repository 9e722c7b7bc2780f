//! AirSim's client methods, with the RPC names, argument orders and
//! encodings of AirSim's own Python clients (`airsim` 1.8.1 and
//! `cosysairsim` 3.5.0), so that any AirSim, Colosseum or Cosys-AirSim
//! server sees exactly what it sees from Python.
//!
//! The two Python clients differ, for these methods, only in
//! `simGetObjectPose`: Cosys-AirSim's sends `[name, true]` (NED), AirSim's
//! `[name]`. [`AirSimClient::connect`] reads the server version to choose.
//!
//! Floats go out as float64 like Python's; every float argument is checked
//! finite first ([`ClientError::NonFinite`]), because AirSim would fly a NaN.
//! A method Python declares `bool` must answer a bool
//! ([`ClientError::Reply`] otherwise); the result of a void method is
//! ignored, as Python ignores it (AirSim sends nil).
//!
//! The `*Async` moves of Python are [`AirSimClient::move_by_velocity_async`]
//! and friends: they send and return at once, and their reply (`true` when
//! the duration elapsed, `false` when the next command cancelled the move)
//! is dropped when it arrives; see [`crate::rpc`]. The waiting forms wait
//! for that reply, as Python's `.join()` does.

use std::time::Duration;

use nalgebra::Vector3;
use wellclear_core::named::{Named, ParseNameError};

use crate::rpc::{RpcClient, RpcError, RpcStats, Value, kind_of};
use crate::types::{DrivetrainType, MultirotorState, Pose, TypeError, YawMode};

/// The client version this client speaks (Cosys-AirSim's, the highest
/// known); a server requiring more is refused.
pub const CLIENT_VERSION: i64 = 4;

/// Which AirSim a server is, from its `getServerVersion`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Default)]
pub enum ServerFlavour {
    /// Microsoft AirSim or Colosseum (server versions 1 to 3).
    #[default]
    AirSim,
    /// Cosys-AirSim (server version 4 and later).
    CosysAirSim,
}

impl ServerFlavour {
    /// The flavour of a server reporting `server_version`; `None` below 1.
    ///
    /// ```
    /// use wellclear_airsim::client::ServerFlavour;
    /// assert_eq!(ServerFlavour::from_server_version(1), Some(ServerFlavour::AirSim));
    /// assert_eq!(ServerFlavour::from_server_version(4), Some(ServerFlavour::CosysAirSim));
    /// assert_eq!(ServerFlavour::from_server_version(0), None);
    /// ```
    #[must_use]
    pub fn from_server_version(server_version: i64) -> Option<Self> {
        match server_version {
            i64::MIN..=0 => None,
            1..=3 => Some(Self::AirSim),
            _ => Some(Self::CosysAirSim),
        }
    }

    /// The `getServerVersion` a server of this flavour answers (AirSim 1,
    /// Cosys-AirSim 4).
    #[must_use]
    pub fn server_version(self) -> i64 {
        match self {
            Self::AirSim => 1,
            Self::CosysAirSim => 4,
        }
    }

    /// The `getMinRequiredClientVersion` a server of this flavour answers
    /// (AirSim 1, Cosys-AirSim 4).
    #[must_use]
    pub fn min_required_client_version(self) -> i64 {
        self.server_version()
    }
}

/// The names on command lines: `airsim` and `cosys-airsim`.
impl Named for ServerFlavour {
    const KIND: &'static str = "AirSim flavour";
    const ALL: &'static [Self] = &[Self::AirSim, Self::CosysAirSim];

    fn name(self) -> &'static str {
        match self {
            Self::AirSim => "airsim",
            Self::CosysAirSim => "cosys-airsim",
        }
    }

    fn index(self) -> usize {
        self as usize
    }
}

impl std::fmt::Display for ServerFlavour {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for ServerFlavour {
    type Err = ParseNameError;

    fn from_str(text: &str) -> Result<Self, Self::Err> {
        Self::from_name(text)
    }
}

/// A failed AirSim client call.
#[derive(Debug, thiserror::Error)]
pub enum ClientError {
    /// The rpc call failed.
    #[error(transparent)]
    Rpc(#[from] RpcError),
    /// The server's result is not what the method returns.
    #[error("unexpected reply to {method}: {source}")]
    Reply {
        /// The rpc method.
        method: String,
        /// What is wrong with the result.
        source: TypeError,
    },
    /// The server's version is not one this client can talk to.
    #[error(
        "unsupported AirSim server: version {server_version}, requiring client version \
         {min_required_client_version} (this client is version {CLIENT_VERSION})"
    )]
    Version {
        /// `getServerVersion`.
        server_version: i64,
        /// `getMinRequiredClientVersion`.
        min_required_client_version: i64,
    },
    /// A NaN or infinite argument, refused before sending.
    #[error("{method}: argument {argument} is not finite")]
    NonFinite {
        /// The rpc method.
        method: String,
        /// The argument, e.g. `velocity_ned_mps.z` or `pose.position.x_val`.
        argument: String,
    },
}

/// A client of one AirSim server (one TCP connection).
///
/// `vehicle_name` `""` is the first vehicle of settings.json, as in Python.
#[derive(Debug)]
pub struct AirSimClient {
    rpc: RpcClient,
    flavour: ServerFlavour,
    server_version: i64,
}

impl AirSimClient {
    /// Connects, pings, reads getServerVersion and
    /// getMinRequiredClientVersion, picks the flavour; refuses a server that
    /// requires a client version above [`CLIENT_VERSION`]
    /// ([`ClientError::Version`]). `address` and `timeout` are as for
    /// [`RpcClient::connect`].
    ///
    /// # Errors
    /// [`ClientError::Version`], or the errors of the three calls.
    pub fn connect(address: &str, timeout: Duration) -> Result<Self, ClientError> {
        let rpc = RpcClient::connect(address, timeout)?;
        let mut client = Self {
            rpc,
            flavour: ServerFlavour::AirSim,
            server_version: 0,
        };
        client.ping()?;
        let server_version = client.get_server_version()?;
        let min_required_client_version = client.get_min_required_client_version()?;
        let refused = ClientError::Version {
            server_version,
            min_required_client_version,
        };
        let Some(flavour) = ServerFlavour::from_server_version(server_version) else {
            return Err(refused);
        };
        if min_required_client_version > CLIENT_VERSION {
            return Err(refused);
        }
        client.flavour = flavour;
        client.server_version = server_version;
        Ok(client)
    }

    /// The server's flavour, from its version.
    #[must_use]
    pub fn flavour(&self) -> ServerFlavour {
        self.flavour
    }

    /// The server's `getServerVersion` at connection.
    #[must_use]
    pub fn server_version(&self) -> i64 {
        self.server_version
    }

    /// The rpc client's counters.
    #[must_use]
    pub fn rpc_stats(&self) -> RpcStats {
        self.rpc.stats()
    }

    /// `ping()`: whether the server is there (it answers `true`).
    ///
    /// # Errors
    /// See [`ClientError`].
    pub fn ping(&mut self) -> Result<bool, ClientError> {
        self.call_bool("ping", Vec::new())
    }

    /// `getServerVersion()`: AirSim 1, Cosys-AirSim 4.
    ///
    /// # Errors
    /// See [`ClientError`].
    pub fn get_server_version(&mut self) -> Result<i64, ClientError> {
        self.call_int("getServerVersion")
    }

    /// `getMinRequiredClientVersion()`: AirSim 1, Cosys-AirSim 4.
    ///
    /// # Errors
    /// See [`ClientError`].
    pub fn get_min_required_client_version(&mut self) -> Result<i64, ClientError> {
        self.call_int("getMinRequiredClientVersion")
    }

    /// `enableApiControl(is_enabled, vehicle_name)`.
    ///
    /// # Errors
    /// See [`ClientError`].
    pub fn enable_api_control(
        &mut self,
        is_enabled: bool,
        vehicle_name: &str,
    ) -> Result<(), ClientError> {
        self.call_void(
            "enableApiControl",
            vec![Value::from(is_enabled), Value::from(vehicle_name)],
        )
    }

    /// `armDisarm(arm, vehicle_name)`: whether it succeeded.
    ///
    /// # Errors
    /// See [`ClientError`].
    pub fn arm_disarm(&mut self, arm: bool, vehicle_name: &str) -> Result<bool, ClientError> {
        self.call_bool(
            "armDisarm",
            vec![Value::from(arm), Value::from(vehicle_name)],
        )
    }

    /// `takeoffAsync(timeout_sec, vehicle_name).join()`: waits until the
    /// vehicle has climbed (AirSim: about 3 m) or `timeout_s` passed.
    /// The rpc timeout must exceed `timeout_s`.
    ///
    /// # Errors
    /// See [`ClientError`].
    pub fn takeoff(&mut self, timeout_s: f64, vehicle_name: &str) -> Result<bool, ClientError> {
        finite("takeoff", "timeout_s", timeout_s)?;
        self.call_bool(
            "takeoff",
            vec![Value::F64(timeout_s), Value::from(vehicle_name)],
        )
    }

    /// `hoverAsync(vehicle_name).join()`: waits until the vehicle holds.
    ///
    /// # Errors
    /// See [`ClientError`].
    pub fn hover(&mut self, vehicle_name: &str) -> Result<bool, ClientError> {
        self.call_bool("hover", vec![Value::from(vehicle_name)])
    }

    /// `moveByVelocityAsync(vx, vy, vz, duration, drivetrain, yaw_mode,
    /// vehicle_name).join()`: flies `velocity_ned_mps` for `duration_s`,
    /// waiting until it has elapsed (`true`) or a command from another
    /// client cancelled the move (`false`).
    ///
    /// # Errors
    /// See [`ClientError`].
    pub fn move_by_velocity(
        &mut self,
        velocity_ned_mps: &Vector3<f64>,
        duration_s: f64,
        drivetrain: DrivetrainType,
        yaw_mode: YawMode,
        vehicle_name: &str,
    ) -> Result<bool, ClientError> {
        let command = VelocityMove::velocity(velocity_ned_mps);
        let params = command.params(duration_s, drivetrain, yaw_mode, vehicle_name)?;
        self.call_bool(command.method, params)
    }

    /// `moveByVelocityAsync(...)` without waiting: the move runs until
    /// `duration_s` elapses or the next move command replaces it.
    ///
    /// # Errors
    /// See [`ClientError`].
    pub fn move_by_velocity_async(
        &mut self,
        velocity_ned_mps: &Vector3<f64>,
        duration_s: f64,
        drivetrain: DrivetrainType,
        yaw_mode: YawMode,
        vehicle_name: &str,
    ) -> Result<(), ClientError> {
        let command = VelocityMove::velocity(velocity_ned_mps);
        let params = command.params(duration_s, drivetrain, yaw_mode, vehicle_name)?;
        self.rpc.call_async(command.method, params)?;
        Ok(())
    }

    /// `moveByVelocityZAsync(vx, vy, z, duration, drivetrain, yaw_mode,
    /// vehicle_name).join()`: horizontal velocity at the NED height `z_m`.
    ///
    /// # Errors
    /// See [`ClientError`].
    #[allow(
        clippy::too_many_arguments,
        reason = "the arguments of AirSim's moveByVelocityZ"
    )]
    pub fn move_by_velocity_z(
        &mut self,
        vx_mps: f64,
        vy_mps: f64,
        z_m: f64,
        duration_s: f64,
        drivetrain: DrivetrainType,
        yaw_mode: YawMode,
        vehicle_name: &str,
    ) -> Result<bool, ClientError> {
        let command = VelocityMove::velocity_z(vx_mps, vy_mps, z_m);
        let params = command.params(duration_s, drivetrain, yaw_mode, vehicle_name)?;
        self.call_bool(command.method, params)
    }

    /// `moveByVelocityZAsync(...)` without waiting.
    ///
    /// # Errors
    /// See [`ClientError`].
    #[allow(
        clippy::too_many_arguments,
        reason = "the arguments of AirSim's moveByVelocityZ"
    )]
    pub fn move_by_velocity_z_async(
        &mut self,
        vx_mps: f64,
        vy_mps: f64,
        z_m: f64,
        duration_s: f64,
        drivetrain: DrivetrainType,
        yaw_mode: YawMode,
        vehicle_name: &str,
    ) -> Result<(), ClientError> {
        let command = VelocityMove::velocity_z(vx_mps, vy_mps, z_m);
        let params = command.params(duration_s, drivetrain, yaw_mode, vehicle_name)?;
        self.rpc.call_async(command.method, params)?;
        Ok(())
    }

    /// `getMultirotorState(vehicle_name)`.
    ///
    /// # Errors
    /// See [`ClientError`].
    pub fn get_multirotor_state(
        &mut self,
        vehicle_name: &str,
    ) -> Result<MultirotorState, ClientError> {
        let method = "getMultirotorState";
        let result = self.rpc.call(method, vec![Value::from(vehicle_name)])?;
        MultirotorState::try_from_value(&result).map_err(|source| reply_error(method, source))
    }

    /// `simGetVehiclePose(vehicle_name)`.
    ///
    /// # Errors
    /// See [`ClientError`].
    pub fn sim_get_vehicle_pose(&mut self, vehicle_name: &str) -> Result<Pose, ClientError> {
        self.call_pose("simGetVehiclePose", vec![Value::from(vehicle_name)])
    }

    /// `simSetVehiclePose(pose, ignore_collision, vehicle_name)`.
    ///
    /// # Errors
    /// See [`ClientError`].
    pub fn sim_set_vehicle_pose(
        &mut self,
        pose: &Pose,
        ignore_collision: bool,
        vehicle_name: &str,
    ) -> Result<(), ClientError> {
        finite_pose("simSetVehiclePose", pose)?;
        self.call_void(
            "simSetVehiclePose",
            vec![
                pose.to_value(),
                Value::from(ignore_collision),
                Value::from(vehicle_name),
            ],
        )
    }

    /// `simGetObjectPose(object_name)`, sent as `[name]` to AirSim and
    /// `[name, true]` (NED) to Cosys-AirSim. AirSim answers a NaN pose for
    /// an unknown object, which is a [`ClientError::Reply`] here.
    ///
    /// # Errors
    /// See [`ClientError`].
    pub fn sim_get_object_pose(&mut self, object_name: &str) -> Result<Pose, ClientError> {
        let mut params = vec![Value::from(object_name)];
        if self.flavour == ServerFlavour::CosysAirSim {
            params.push(Value::from(true));
        }
        self.call_pose("simGetObjectPose", params)
    }

    /// `simSetObjectPose(object_name, pose, teleport)`: whether the object
    /// was found and moved.
    ///
    /// # Errors
    /// See [`ClientError`].
    pub fn sim_set_object_pose(
        &mut self,
        object_name: &str,
        pose: &Pose,
        teleport: bool,
    ) -> Result<bool, ClientError> {
        finite_pose("simSetObjectPose", pose)?;
        self.call_bool(
            "simSetObjectPose",
            vec![
                Value::from(object_name),
                pose.to_value(),
                Value::from(teleport),
            ],
        )
    }

    /// `listVehicles()`: the vehicles' names.
    ///
    /// # Errors
    /// See [`ClientError`].
    pub fn list_vehicles(&mut self) -> Result<Vec<String>, ClientError> {
        let method = "listVehicles";
        let result = self.rpc.call(method, Vec::new())?;
        let Value::Array(items) = &result else {
            return Err(reply_mismatch(method, "an array of strings", &result));
        };
        items
            .iter()
            .map(|item| {
                item.as_str()
                    .map(str::to_owned)
                    .ok_or_else(|| reply_mismatch(method, "a string", item))
            })
            .collect()
    }

    /// `simAddVehicle(vehicle_name, vehicle_type, pose, pawn_path)`, e.g.
    /// vehicle type `"simpleflight"`, pawn path `""` (the default pawn).
    ///
    /// # Errors
    /// See [`ClientError`].
    pub fn sim_add_vehicle(
        &mut self,
        vehicle_name: &str,
        vehicle_type: &str,
        pose: &Pose,
        pawn_path: &str,
    ) -> Result<bool, ClientError> {
        finite_pose("simAddVehicle", pose)?;
        let params = vec![
            Value::from(vehicle_name),
            Value::from(vehicle_type),
            pose.to_value(),
            Value::from(pawn_path),
        ];
        self.call_bool("simAddVehicle", params)
    }

    /// `simPause(is_paused)`.
    ///
    /// # Errors
    /// See [`ClientError`].
    pub fn sim_pause(&mut self, is_paused: bool) -> Result<(), ClientError> {
        self.call_void("simPause", vec![Value::from(is_paused)])
    }

    /// `simIsPause()`, the rpc `simIsPaused`.
    ///
    /// # Errors
    /// See [`ClientError`].
    pub fn sim_is_paused(&mut self) -> Result<bool, ClientError> {
        self.call_bool("simIsPaused", Vec::new())
    }

    /// `simContinueForTime(seconds)`: unpauses for `seconds` of sim time,
    /// then pauses again (the call returns at once).
    ///
    /// # Errors
    /// See [`ClientError`].
    pub fn sim_continue_for_time(&mut self, seconds: f64) -> Result<(), ClientError> {
        finite("simContinueForTime", "seconds", seconds)?;
        self.call_void("simContinueForTime", vec![Value::F64(seconds)])
    }

    /// `cancelLastTask(vehicle_name)`: cancels the running move.
    ///
    /// # Errors
    /// See [`ClientError`].
    pub fn cancel_last_task(&mut self, vehicle_name: &str) -> Result<(), ClientError> {
        self.call_void("cancelLastTask", vec![Value::from(vehicle_name)])
    }

    fn call_void(&mut self, method: &str, params: Vec<Value>) -> Result<(), ClientError> {
        self.rpc.call(method, params)?;
        Ok(())
    }

    fn call_bool(&mut self, method: &str, params: Vec<Value>) -> Result<bool, ClientError> {
        let result = self.rpc.call(method, params)?;
        result
            .as_bool()
            .ok_or_else(|| reply_mismatch(method, "a bool", &result))
    }

    fn call_int(&mut self, method: &str) -> Result<i64, ClientError> {
        let result = self.rpc.call(method, Vec::new())?;
        result
            .as_i64()
            .ok_or_else(|| reply_mismatch(method, "an integer", &result))
    }

    fn call_pose(&mut self, method: &str, params: Vec<Value>) -> Result<Pose, ClientError> {
        let result = self.rpc.call(method, params)?;
        Pose::try_from_value(&result).map_err(|source| reply_error(method, source))
    }
}

fn reply_error(method: &str, source: TypeError) -> ClientError {
    ClientError::Reply {
        method: method.to_owned(),
        source,
    }
}

fn reply_mismatch(method: &str, expected: &str, got: &Value) -> ClientError {
    let source = TypeError {
        path: "result".to_owned(),
        reason: format!("expected {expected}, got {}", kind_of(got)),
    };
    reply_error(method, source)
}

fn finite(method: &str, argument: &str, x: f64) -> Result<(), ClientError> {
    if x.is_finite() {
        Ok(())
    } else {
        Err(ClientError::NonFinite {
            method: method.to_owned(),
            argument: argument.to_owned(),
        })
    }
}

fn finite_pose(method: &str, pose: &Pose) -> Result<(), ClientError> {
    let (p, q) = (&pose.position, &pose.orientation);
    finite(method, "pose.position.x_val", p.x_val)?;
    finite(method, "pose.position.y_val", p.y_val)?;
    finite(method, "pose.position.z_val", p.z_val)?;
    finite(method, "pose.orientation.w_val", q.w_val)?;
    finite(method, "pose.orientation.x_val", q.x_val)?;
    finite(method, "pose.orientation.y_val", q.y_val)?;
    finite(method, "pose.orientation.z_val", q.z_val)
}

/// A velocity move's method and its first three arguments, each with the
/// name a [`ClientError::NonFinite`] gives it.
struct VelocityMove {
    method: &'static str,
    axes: [(&'static str, f64); 3],
}

impl VelocityMove {
    /// `moveByVelocity(vx, vy, vz, ...)`.
    fn velocity(velocity_ned_mps: &Vector3<f64>) -> Self {
        Self {
            method: "moveByVelocity",
            axes: [
                ("velocity_ned_mps.x", velocity_ned_mps.x),
                ("velocity_ned_mps.y", velocity_ned_mps.y),
                ("velocity_ned_mps.z", velocity_ned_mps.z),
            ],
        }
    }

    /// `moveByVelocityZ(vx, vy, z, ...)`.
    fn velocity_z(vx_mps: f64, vy_mps: f64, z_m: f64) -> Self {
        Self {
            method: "moveByVelocityZ",
            axes: [("vx_mps", vx_mps), ("vy_mps", vy_mps), ("z_m", z_m)],
        }
    }

    /// `[a, b, c, duration, drivetrain, yaw_mode, vehicle_name]`, as
    /// Python's `moveByVelocityAsync` and `moveByVelocityZAsync` send them,
    /// every float checked finite first.
    fn params(
        &self,
        duration_s: f64,
        drivetrain: DrivetrainType,
        yaw_mode: YawMode,
        vehicle_name: &str,
    ) -> Result<Vec<Value>, ClientError> {
        let mut params = Vec::with_capacity(7);
        for (argument, x) in self.axes {
            finite(self.method, argument, x)?;
            params.push(Value::F64(x));
        }
        finite(self.method, "duration_s", duration_s)?;
        finite(self.method, "yaw_mode.yaw_or_rate", yaw_mode.yaw_or_rate)?;
        params.extend([
            Value::F64(duration_s),
            drivetrain.to_value(),
            yaw_mode.to_value(),
            Value::from(vehicle_name),
        ]);
        Ok(params)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rpc::Message;
    use crate::rpc::test_server::{Action, Server, ok};
    use crate::types::{LandedState, Vector3r};

    fn hex(text: &str) -> Vec<u8> {
        (0..text.len())
            .step_by(2)
            .map(|i| u8::from_str_radix(&text[i..i + 2], 16).unwrap())
            .collect()
    }

    fn contains(haystack: &[u8], needle: &[u8]) -> bool {
        haystack.windows(needle.len()).any(|w| w == needle)
    }

    /// A server with these `(server, min client)` versions answering the
    /// handshake and, for other
    /// methods, `reply(method, params)`.
    fn server(
        versions: (i64, i64),
        mut reply: impl FnMut(&str, &[Value]) -> Value + Send + 'static,
    ) -> Server {
        Server::spawn(move |m| {
            let Message::Request { id, method, params } = m else {
                return Action::Nothing;
            };
            let result = match method.as_str() {
                "ping" => Value::from(true),
                "getServerVersion" => Value::from(versions.0),
                "getMinRequiredClientVersion" => Value::from(versions.1),
                other => reply(other, params),
            };
            Action::Send(vec![ok(*id, result)])
        })
    }

    fn connect(server: &Server) -> Result<AirSimClient, ClientError> {
        AirSimClient::connect(&server.address(), Duration::from_secs(2))
    }

    fn params_of(server: &Server, method: &str) -> Vec<Vec<Value>> {
        server
            .requests()
            .into_iter()
            .filter_map(|m| match m {
                Message::Request {
                    method: name,
                    params,
                    ..
                } if name == method => Some(params),
                _ => None,
            })
            .collect()
    }

    #[test]
    fn flavour_names_and_versions() {
        for flavour in [ServerFlavour::AirSim, ServerFlavour::CosysAirSim] {
            assert_eq!(flavour.to_string().parse::<ServerFlavour>(), Ok(flavour));
            assert_eq!(
                ServerFlavour::from_server_version(flavour.server_version()),
                Some(flavour)
            );
        }
        assert_eq!(ServerFlavour::default(), ServerFlavour::AirSim);
        assert_eq!(
            ServerFlavour::from_server_version(3),
            Some(ServerFlavour::AirSim)
        );
        assert_eq!(ServerFlavour::from_server_version(-1), None);
        let err = "colosseum".parse::<ServerFlavour>().unwrap_err();
        assert_eq!(
            err.to_string(),
            "invalid AirSim flavour \"colosseum\": expected airsim or cosys-airsim"
        );
    }

    #[test]
    fn connect_handshakes_like_confirm_connection() {
        let airsim = server((1, 1), |_, _| Value::Nil);
        let client = connect(&airsim).unwrap();
        assert_eq!(
            (client.flavour(), client.server_version()),
            (ServerFlavour::AirSim, 1)
        );
        assert_eq!(client.rpc_stats().calls, 3);
        drop(client);
        // The exact bytes of airsim 1.8.1's confirmConnection (its log).
        assert_eq!(
            airsim.bytes(),
            hex(concat!(
                "940000a470696e6790",
                "940001b067657453657276657256657273696f6e90",
                "940002bb6765744d696e5265717569726564436c69656e7456657273696f6e90"
            ))
        );
        let cosys = server((4, 4), |_, _| Value::Nil);
        let client = connect(&cosys).unwrap();
        assert_eq!(
            (client.flavour(), client.server_version()),
            (ServerFlavour::CosysAirSim, 4)
        );
    }

    #[test]
    fn unsupported_servers_are_refused() {
        let err = connect(&server((5, 5), |_, _| Value::Nil)).unwrap_err();
        assert!(
            matches!(
                err,
                ClientError::Version {
                    server_version: 5,
                    min_required_client_version: 5
                }
            ),
            "{err}"
        );
        assert!(
            err.to_string().contains("this client is version 4"),
            "{err}"
        );
        let err = connect(&server((0, 0), |_, _| Value::Nil)).unwrap_err();
        assert!(
            matches!(
                err,
                ClientError::Version {
                    server_version: 0,
                    ..
                }
            ),
            "{err}"
        );
        let err =
            connect(&server((1, 1), |_, _| Value::Nil)).and_then(|mut c| c.get_server_version());
        assert_eq!(err.unwrap(), 1);
    }

    fn pose_reply() -> Value {
        Pose::from_position_ned_m(&nalgebra::Point3::new(1.0, 2.0, -3.0)).to_value_f32()
    }

    #[test]
    fn sim_get_object_pose_sends_what_each_python_client_sends() {
        // Bytes packed by airsim 1.8.1's and cosysairsim 3.5.0's own packers
        // for simGetObjectPose("Intruder") as request id 3.
        let cases = [
            (
                (1, 1),
                "940003b073696d4765744f626a656374506f736591a8496e747275646572",
            ),
            (
                (4, 4),
                "940003b073696d4765744f626a656374506f736592a8496e747275646572c3",
            ),
        ];
        for (versions, python) in cases {
            let server = server(versions, |_, _| pose_reply());
            let mut client = connect(&server).unwrap();
            let pose = client.sim_get_object_pose("Intruder").unwrap();
            assert_eq!(
                pose.position,
                Vector3r {
                    x_val: 1.0,
                    y_val: 2.0,
                    z_val: -3.0
                }
            );
            drop(client);
            assert!(contains(&server.bytes(), &hex(python)), "{versions:?}");
        }
    }

    #[test]
    fn move_by_velocity_sends_what_python_sends() {
        // airsim 1.8.1's packer: moveByVelocity(1.0, 2.5, -0.5, 0.1, 0,
        // YawMode(), "Drone1") as request id 3.
        let python = hex(concat!(
            "940003ae6d6f7665427956656c6f6369747997cb3ff0000000000000cb4004000000000000",
            "cbbfe0000000000000cb3fb999999999999a0082a769735f72617465c3ab7961775f6f725f",
            "72617465cb0000000000000000a644726f6e6531"
        ));
        let server = server((1, 1), |_, _| Value::from(true));
        let mut client = connect(&server).unwrap();
        let v = Vector3::new(1.0, 2.5, -0.5);
        let done = client.move_by_velocity(
            &v,
            0.1,
            DrivetrainType::MaxDegreeOfFreedom,
            YawMode::default(),
            "Drone1",
        );
        assert!(done.unwrap());
        drop(client);
        assert!(contains(&server.bytes(), &python));
    }

    #[test]
    fn async_moves_do_not_wait_and_their_replies_are_dropped() {
        let server = server((1, 1), |method, _| match method {
            "moveByVelocityZ" | "moveByVelocity" => Value::from(false),
            "getMultirotorState" => crate::types::MultirotorState::default().to_value_f32(),
            _ => Value::Nil,
        });
        let mut client = connect(&server).unwrap();
        let yaw = YawMode {
            is_rate: false,
            yaw_or_rate: 90.0,
        };
        client
            .move_by_velocity_z_async(
                1.0,
                0.0,
                -10.0,
                0.1,
                DrivetrainType::ForwardOnly,
                yaw,
                "Drone1",
            )
            .unwrap();
        client
            .move_by_velocity_async(&Vector3::zeros(), 1.0, DrivetrainType::ForwardOnly, yaw, "")
            .unwrap();
        let state = client.get_multirotor_state("Drone1").unwrap();
        assert_eq!(state.landed_state, LandedState::Landed);
        let stats = client.rpc_stats();
        assert_eq!((stats.calls, stats.async_replies_dropped), (6, 2));
        drop(client);
        let params = &params_of(&server, "moveByVelocityZ")[0];
        assert_eq!(
            params,
            &vec![
                Value::F64(1.0),
                Value::F64(0.0),
                Value::F64(-10.0),
                Value::F64(0.1),
                Value::from(1),
                yaw.to_value(),
                Value::from("Drone1"),
            ]
        );
    }

    #[test]
    fn every_method_sends_pythons_params() {
        let server = server((1, 1), |method, _| match method {
            "armDisarm" | "takeoff" | "hover" | "simSetObjectPose" | "simAddVehicle"
            | "simIsPaused" => Value::from(true),
            "listVehicles" => Value::Array(vec![Value::from("Drone1"), Value::from("Intruder")]),
            "simGetVehiclePose" => pose_reply(),
            _ => Value::Nil,
        });
        let mut c = connect(&server).unwrap();
        let pose = Pose::from_position_ned_m(&nalgebra::Point3::new(10.0, 0.0, -5.0));
        c.enable_api_control(true, "Drone1").unwrap();
        assert!(c.arm_disarm(true, "Drone1").unwrap());
        assert!(c.takeoff(20.0, "Drone1").unwrap());
        assert!(c.hover("Drone1").unwrap());
        assert_eq!(
            c.sim_get_vehicle_pose("Drone1").unwrap().position.z_val,
            -3.0
        );
        c.sim_set_vehicle_pose(&pose, true, "Intruder").unwrap();
        assert!(c.sim_set_object_pose("Intruder", &pose, true).unwrap());
        assert_eq!(c.list_vehicles().unwrap(), ["Drone1", "Intruder"]);
        assert!(
            c.sim_add_vehicle("Intruder", "simpleflight", &pose, "")
                .unwrap()
        );
        c.sim_pause(true).unwrap();
        assert!(c.sim_is_paused().unwrap());
        c.sim_continue_for_time(0.05).unwrap();
        c.cancel_last_task("Drone1").unwrap();
        drop(c);
        let s = |text: &str| Value::from(text);
        let expected: Vec<(&str, Vec<Value>)> = vec![
            ("enableApiControl", vec![Value::from(true), s("Drone1")]),
            ("armDisarm", vec![Value::from(true), s("Drone1")]),
            ("takeoff", vec![Value::F64(20.0), s("Drone1")]),
            ("hover", vec![s("Drone1")]),
            ("simGetVehiclePose", vec![s("Drone1")]),
            (
                "simSetVehiclePose",
                vec![pose.to_value(), Value::from(true), s("Intruder")],
            ),
            (
                "simSetObjectPose",
                vec![s("Intruder"), pose.to_value(), Value::from(true)],
            ),
            ("listVehicles", vec![]),
            (
                "simAddVehicle",
                vec![s("Intruder"), s("simpleflight"), pose.to_value(), s("")],
            ),
            ("simPause", vec![Value::from(true)]),
            ("simIsPaused", vec![]),
            ("simContinueForTime", vec![Value::F64(0.05)]),
            ("cancelLastTask", vec![s("Drone1")]),
        ];
        let got: Vec<(String, Vec<Value>)> = server
            .requests()
            .into_iter()
            .skip(3)
            .filter_map(|m| match m {
                Message::Request { method, params, .. } => Some((method, params)),
                _ => None,
            })
            .collect();
        let expected: Vec<(String, Vec<Value>)> = expected
            .into_iter()
            .map(|(m, p)| (m.to_owned(), p))
            .collect();
        assert_eq!(got, expected);
        // simContinueForTime(0.05) as airsim 1.8.1 packs it (request id 14).
        assert!(contains(
            &server.bytes(),
            &hex("94000eb273696d436f6e74696e7565466f7254696d6591cb3fa999999999999a")
        ));
    }

    #[test]
    fn results_of_the_wrong_type_are_reply_errors() {
        let server = server((1, 1), |method, _| match method {
            "listVehicles" => Value::Array(vec![Value::from(1)]),
            "getMultirotorState" => Value::from("no"),
            _ => Value::Nil,
        });
        let mut c = connect(&server).unwrap();
        let err = c.arm_disarm(true, "").unwrap_err();
        assert_eq!(
            err.to_string(),
            "unexpected reply to armDisarm: result: expected a bool, got nil"
        );
        assert!(matches!(c.list_vehicles(), Err(ClientError::Reply { .. })));
        let err = c.get_multirotor_state("").unwrap_err();
        assert_eq!(
            err.to_string(),
            "unexpected reply to getMultirotorState: MultirotorState: expected a map, got a string"
        );
        // void methods accept nil
        c.sim_pause(false).unwrap();
    }

    #[test]
    fn an_unknown_objects_nan_pose_is_refused() {
        let nan_pose = Pose {
            position: Vector3r {
                x_val: f64::NAN,
                y_val: f64::NAN,
                z_val: f64::NAN,
            },
            ..Pose::default()
        };
        let server = server((1, 1), move |_, _| nan_pose.to_value_f32());
        let err = connect(&server)
            .unwrap()
            .sim_get_object_pose("Nobody")
            .unwrap_err();
        assert!(
            matches!(&err, ClientError::Reply { method, source }
                if method == "simGetObjectPose" && source.path == "position.x_val"),
            "{err}"
        );
    }

    #[test]
    fn non_finite_arguments_are_refused_before_sending() {
        let server = server((1, 1), |_, _| Value::from(true));
        let mut c = connect(&server).unwrap();
        let yaw = YawMode::default();
        let drive = DrivetrainType::MaxDegreeOfFreedom;
        let nan_z = Vector3::new(0.0, 0.0, f64::NAN);
        let err = c.move_by_velocity(&nan_z, 1.0, drive, yaw, "").unwrap_err();
        assert_eq!(
            err.to_string(),
            "moveByVelocity: argument velocity_ned_mps.z is not finite"
        );
        let bad_yaw = YawMode {
            is_rate: true,
            yaw_or_rate: f64::INFINITY,
        };
        assert!(
            c.move_by_velocity_async(&Vector3::zeros(), 1.0, drive, bad_yaw, "")
                .is_err()
        );
        let err = c
            .move_by_velocity_z(0.0, 0.0, 0.0, f64::NAN, drive, yaw, "")
            .unwrap_err();
        assert!(
            matches!(&err, ClientError::NonFinite { argument, .. } if argument == "duration_s"),
            "{err}"
        );
        assert!(
            c.move_by_velocity_z_async(0.0, 0.0, f64::NEG_INFINITY, 1.0, drive, yaw, "")
                .is_err()
        );
        assert!(c.takeoff(f64::NAN, "").is_err());
        assert!(c.sim_continue_for_time(f64::INFINITY).is_err());
        let mut pose = Pose::default();
        pose.orientation.x_val = f64::NAN;
        let err = c.sim_set_vehicle_pose(&pose, true, "").unwrap_err();
        assert!(
            matches!(&err, ClientError::NonFinite { argument, .. }
                if argument == "pose.orientation.x_val"),
            "{err}"
        );
        assert!(c.sim_set_object_pose("o", &pose, true).is_err());
        assert!(c.sim_add_vehicle("v", "simpleflight", &pose, "").is_err());
        assert_eq!(c.rpc_stats().calls, 3, "nothing sent after the handshake");
    }

    #[test]
    fn remote_errors_come_through() {
        let server = Server::spawn(|m| {
            let Message::Request { id, method, .. } = m else {
                return Action::Nothing;
            };
            let id = *id;
            match method.as_str() {
                "ping" => Action::Send(vec![ok(id, Value::from(true))]),
                "getServerVersion" | "getMinRequiredClientVersion" => {
                    Action::Send(vec![ok(id, Value::from(1))])
                }
                _ => Action::Send(vec![Message::Response {
                    id,
                    error: Value::from(
                        "rpclib: function 'hover' (called with 1 arg(s)) threw an exception.",
                    ),
                    result: Value::Nil,
                }]),
            }
        });
        let err = connect(&server).unwrap().hover("Drone1").unwrap_err();
        assert!(
            matches!(err, ClientError::Rpc(RpcError::Remote { .. })),
            "{err}"
        );
        assert!(
            err.to_string()
                .starts_with("rpc call hover failed on the server: rpclib: function 'hover'")
        );
    }
}
