//! wellclear's AirSim bridge.
//!
//! - [`rpc`]: msgpack-rpc over TCP, the wire protocol of AirSim's rpclib
//!   server (request `[0, id, method, params]`, response
//!   `[1, id, error, result]`).
//! - [`types`]: AirSim's structs as msgpack maps with AirSim's field names.
//! - [`client`]: the methods of AirSim's own Python client, same names and
//!   argument orders, for AirSim, Colosseum and Cosys-AirSim.
//! - [`bridge`]: a scenario flown in AirSim with wellclear's sensing,
//!   planner and metrics, the ownship flown by AirSim's multirotor.
//! - [`standin`]: an in-repo AirSim stand-in server over the multirotor
//!   dynamics of `wellclear_core::vehicle`, for tests without AirSim.

pub mod bridge;
pub mod client;
pub mod rpc;
pub mod standin;
pub mod types;

/// Whether every component of `v` is finite.
pub(crate) fn all_finite(v: &nalgebra::Vector3<f64>) -> bool {
    v.iter().all(|x| x.is_finite())
}
