//! Where a scenario sits in AirSim's world.
//!
//! AirSim's world frame is NED with its origin at the map's PlayerStart,
//! whose z = 0 is (about) the ground. A scenario's NED frame is placed in it
//! by a translation only, so that its axes, and therefore every velocity
//! and acceleration, are the same in both: `world = scenario + origin`.
//! The default origin lifts the scenario 40 m above the PlayerStart, so
//! that the paper's H and A (flown at z = 0 with intruders 10 m lower) stay
//! clear of the ground.

use nalgebra::{Point3, UnitQuaternion, Vector3};

use crate::types::{Pose, Quaternionr, Vector3r};

/// The default origin of a scenario in AirSim's world, NED, m.
pub const DEFAULT_ORIGIN_NED_M: [f64; 3] = [0.0, 0.0, -40.0];

/// A scenario's place in AirSim's world: `world = scenario + origin`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Placement {
    /// The scenario's origin in AirSim's world frame, NED, m.
    pub origin_ned_m: Vector3<f64>,
}

impl Default for Placement {
    fn default() -> Self {
        Self {
            origin_ned_m: Vector3::from(DEFAULT_ORIGIN_NED_M),
        }
    }
}

impl Placement {
    /// A scenario point in AirSim's world frame.
    ///
    /// ```
    /// # use nalgebra::Point3;
    /// # use wellclear_airsim::bridge::Placement;
    /// let world = Placement::default().world_from_scenario(&Point3::new(400.0, 0.0, 10.0));
    /// assert_eq!(world, Point3::new(400.0, 0.0, -30.0));
    /// ```
    pub fn world_from_scenario(&self, scenario_ned_m: &Point3<f64>) -> Point3<f64> {
        scenario_ned_m + self.origin_ned_m
    }

    /// An AirSim world point in the scenario's frame.
    pub fn scenario_from_world(&self, world_ned_m: &Point3<f64>) -> Point3<f64> {
        world_ned_m - self.origin_ned_m
    }

    /// The world pose of something at `scenario_ned_m` moving along
    /// `velocity_ned_mps`: its nose along the horizontal velocity (level,
    /// north when it hovers), so that a camera sees an intruder side on.
    pub fn pose_of(&self, scenario_ned_m: &Point3<f64>, velocity_ned_mps: &Vector3<f64>) -> Pose {
        let yaw_rad = if velocity_ned_mps.x == 0.0 && velocity_ned_mps.y == 0.0 {
            0.0
        } else {
            velocity_ned_mps.y.atan2(velocity_ned_mps.x)
        };
        // Yaw about NED's z (down): positive turns north towards east.
        Pose {
            position: Vector3r::from_ned(&self.world_from_scenario(scenario_ned_m).coords),
            orientation: Quaternionr::from_unit(&UnitQuaternion::from_euler_angles(
                0.0, 0.0, yaw_rad,
            )),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn world_and_scenario_frames_are_inverse() {
        let placement = Placement {
            origin_ned_m: Vector3::new(10.0, -5.0, -40.0),
        };
        let p = Point3::new(1.0, 2.0, 3.0);
        assert_eq!(
            placement.scenario_from_world(&placement.world_from_scenario(&p)),
            p
        );
    }

    #[test]
    fn an_eastbound_intruder_points_east() {
        let pose = Placement::default().pose_of(&Point3::origin(), &Vector3::new(0.0, 20.0, 0.0));
        // Yaw 90°: q = (cos 45°, 0, 0, sin 45°).
        assert_relative_eq!(pose.orientation.w_val, 0.5f64.sqrt(), epsilon = 1e-12);
        assert_relative_eq!(pose.orientation.z_val, 0.5f64.sqrt(), epsilon = 1e-12);
        assert_relative_eq!(pose.position.z_val, -40.0);
    }

    #[test]
    fn a_hovering_intruder_points_north() {
        let pose = Placement::default().pose_of(&Point3::origin(), &Vector3::zeros());
        assert_eq!(pose.orientation.w_val, 1.0);
    }
}
