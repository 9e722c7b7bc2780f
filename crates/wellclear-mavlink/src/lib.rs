//! wellclear's MAVLink bridge.
//!
//! - [`wire`]: MAVLink 2 frames in and out, every rejected byte and frame
//!   counted by reason, signing ([`signing`]) when a key is given.
//! - [`link`]: the connections, as the `mavlink` crate spells them
//!   (`udpin:`, `udpout:`, `tcpin:`, `tcpout:`, `serial:`).
//! - [`modes`]: PX4's and ArduPilot's flight modes.
//! - [`traffic`]: `ADSB_VEHICLE` reports checked, made plausible and turned
//!   into the tracker's measurements.
//! - [`companion`]: the companion computer's decisions, a pure function of
//!   the messages it is handed and the time (no I/O, no clock).
//! - [`run`]: the companion's loop over a link, with its clock.
//! - [`standin`]: an autopilot stand-in (PX4-like and ArduPilot-like) over
//!   wellclear's vehicle dynamics, for tests and demonstrations.

pub mod companion;
pub mod link;
pub mod modes;
pub mod run;
pub mod signing;
pub mod standin;
pub mod traffic;
pub mod wire;

pub use mavlink::dialects::common::MavMessage;
