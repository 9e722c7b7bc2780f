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
//! y right (east), z down — in metres, seconds, m/s and m/s². The planner
//! may work in a frame along the leg instead ([`frame`]); what it takes and
//! gives is still NED.
//!
//! Relative states are always those of the obstacle (or intruder, or
//! waypoint) relative to the ownship: `relative_position_m = p_obs − p_own`
//! and, in [`volume::RelativeState`], the relative velocity `v_obs − v_own`.
//! The paper's `v_rel` of Eqs. 26–28 is the opposite, `v_own − v_obs`: the
//! velocity at which the ownship closes on the obstacle. It is called the
//! *closing velocity* (`closing_velocity_mps`) wherever an equation uses it,
//! and keeps the paper's symbol `v_rel` in formulas.
//!
//! Equation numbers refer to the specification paper, "Optimal Intruder
//! Collision Avoidance for UAVs via Waypoint Tracking".

pub mod assessment;
pub mod ellipsoid;
pub mod enum_map;
#[cfg(feature = "serde")]
pub mod exact_array;
pub mod frame;
pub mod geodetic;
pub mod guidance;
pub mod named;
pub mod planner;
pub mod steering;
pub mod uncertainty;
pub mod vehicle;
pub mod volume;

pub use named::{Named, ParseNameError};

use nalgebra::{Point3, Vector3};

/// Ownship kinematic state (the state of Eq. 22), NED frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OwnshipState {
    /// Position, NED, m.
    pub position_ned_m: Point3<f64>,
    /// Velocity, NED, m/s. Its component along the planner's x (north, or
    /// the leg: [`frame`]) is the constant, uncontrolled forward speed of
    /// the paper's method.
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
    #[inline]
    pub fn is_finite(&self) -> bool {
        let (p, v) = (&self.position_ned_m, &self.velocity_ned_mps);
        all_finite_values([p.x, p.y, p.z, v.x, v.y, v.z])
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

#[inline]
pub(crate) fn all_finite(v: &Vector3<f64>) -> bool {
    all_finite_values([v.x, v.y, v.z])
}

/// Whether every value is finite, without a branch per value (this runs
/// several times per guidance step, and on every measurement of the
/// sensors): `x · 0` is ±0 for a finite `x` and NaN for an infinity or a
/// NaN, and a NaN survives the sum.
///
/// ```
/// use wellclear_core::all_finite_values;
/// assert!(all_finite_values([1.0, -2.5e300, 0.0]));
/// assert!(!all_finite_values([1.0, f64::INFINITY, 0.0]));
/// assert!(!all_finite_values([f64::NAN]));
/// ```
#[inline]
pub fn all_finite_values<const N: usize>(values: [f64; N]) -> bool {
    values.iter().fold(0.0, |sum, x| sum + x * 0.0) == 0.0
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn all_finite_values_agrees_with_is_finite() {
        let specials = [
            0.0,
            -0.0,
            1.0,
            -3.5e300,
            f64::MAX,
            f64::MIN,
            f64::MIN_POSITIVE,
            5e-324,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NAN,
        ];
        for &a in &specials {
            for &b in &specials {
                for &c in &specials {
                    let expected = a.is_finite() && b.is_finite() && c.is_finite();
                    assert_eq!(all_finite_values([a, b, c]), expected, "{a} {b} {c}");
                    assert_eq!(all_finite(&Vector3::new(a, b, c)), expected);
                }
            }
        }
        let state = OwnshipState::new(Point3::new(1.0, 2.0, 3.0), Vector3::new(4.0, 5.0, 6.0));
        assert!(state.is_finite());
        let mut bad = state;
        bad.velocity_ned_mps.z = f64::NAN;
        assert!(!bad.is_finite());
    }
}
