//! # wellclear-core
//!
//! The pure core of wellclear: the optimal guidance law of the paper's §2, the
//! safety-ellipsoid geometry of §3.2 and the sequential (SPN/SOR) planner of
//! §3.1. There is no I/O, no clock, no thread and no global state here: time
//! and time steps are arguments, and the per-step path does not allocate, so
//! the same code runs in the simulator, in Monte Carlo and on a flight
//! computer.
//!
//! Frame and units everywhere: the paper's NED frame — x forward (north),
//! y right (east), z down — in metres, seconds, m/s and m/s².
//!
//! Equation numbers refer to the specification paper, "Optimal Intruder
//! Collision Avoidance for UAVs via Waypoint Tracking".

pub mod assessment;
pub mod ellipsoid;
pub mod guidance;
pub mod planner;
pub mod wellclear;

use nalgebra::{Point3, Vector3};

/// Ownship kinematic state (the state of Eq. 22), NED frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OwnshipState {
    /// Position, NED, m.
    pub position_ned_m: Point3<f64>,
    /// Velocity, NED, m/s. `x` is the constant, uncontrolled forward speed.
    pub velocity_ned_mps: Vector3<f64>,
}

impl OwnshipState {
    /// A state from position (m) and velocity (m/s).
    pub fn new(position_ned_m: Point3<f64>, velocity_ned_mps: Vector3<f64>) -> Self {
        Self {
            position_ned_m,
            velocity_ned_mps,
        }
    }

    /// True when every component is finite.
    pub fn is_finite(&self) -> bool {
        self.position_ned_m.iter().all(|c| c.is_finite())
            && self.velocity_ned_mps.iter().all(|c| c.is_finite())
    }
}

/// A point the guidance steers to, which may move at constant velocity (an
/// aiming point attached to a moving obstacle).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Waypoint {
    /// Position now, NED, m.
    pub position_ned_m: Point3<f64>,
    /// Velocity, NED, m/s (zero for the destination and static obstacles).
    pub velocity_ned_mps: Vector3<f64>,
}

impl Waypoint {
    /// A waypoint fixed in space.
    pub fn fixed(position_ned_m: Point3<f64>) -> Self {
        Self {
            position_ned_m,
            velocity_ned_mps: Vector3::zeros(),
        }
    }
}

pub(crate) fn all_finite(v: &Vector3<f64>) -> bool {
    v.iter().all(|c| c.is_finite())
}
