//! The ownship's body frame and a sensor's field of regard.
//!
//! The body frame is the ownship's heading `atan2(v_east, v_north)` of its
//! velocity, with level wings and no pitch: a sensor's field of regard is
//! centred on the heading in azimuth and on the horizon in elevation. A
//! target is inside when `|wrap(azimuth − heading)| ≤ azimuth_field / 2` and
//! `|elevation| ≤ elevation_field / 2`, with the angles of
//! [`azimuth_elevation`] (local NED). An ownship without horizontal speed
//! heads north. A target at the ownship's position (zero range) has no
//! bearing and is never inside.

use std::f64::consts::{FRAC_PI_2, PI, TAU};

use nalgebra::Vector3;
use wellclear_core::OwnshipState;

use crate::measurement::azimuth_elevation;

/// The heading of a velocity, rad in (−π, π]: `atan2(v_east, v_north)`, 0
/// (north) without horizontal speed.
///
/// ```
/// use nalgebra::Vector3;
/// use wellclear_sense::sensors::heading_rad;
/// let east = heading_rad(&Vector3::new(0.0, 30.0, -2.0));
/// assert!((east - std::f64::consts::FRAC_PI_2).abs() < 1e-12);
/// assert_eq!(heading_rad(&Vector3::new(0.0, 0.0, 5.0)), 0.0);
/// ```
pub fn heading_rad(velocity_ned_mps: &Vector3<f64>) -> f64 {
    if velocity_ned_mps.x == 0.0 && velocity_ned_mps.y == 0.0 {
        0.0
    } else {
        velocity_ned_mps.y.atan2(velocity_ned_mps.x)
    }
}

/// An angle wrapped to (−π, π], rad (non-finite stays non-finite).
///
/// ```
/// use std::f64::consts::PI;
/// use wellclear_sense::sensors::wrap_angle_rad;
/// assert!((wrap_angle_rad(1.5 * PI) + 0.5 * PI).abs() < 1e-12);
/// assert_eq!(wrap_angle_rad(-PI), PI);
/// ```
pub fn wrap_angle_rad(angle_rad: f64) -> f64 {
    let wrapped = angle_rad.rem_euclid(TAU);
    if wrapped > PI { wrapped - TAU } else { wrapped }
}

/// Noisy angles: the azimuth wrapped to (−π, π], the elevation clamped to
/// [−π/2, π/2] (a clamp, not a reflection over the pole: the noise of real
/// settings is far below the elevation limits).
pub(crate) fn perturb_angles(
    azimuth_rad: f64,
    elevation_rad: f64,
    azimuth_noise_rad: f64,
    elevation_noise_rad: f64,
) -> (f64, f64) {
    (
        wrap_angle_rad(azimuth_rad + azimuth_noise_rad),
        (elevation_rad + elevation_noise_rad).clamp(-FRAC_PI_2, FRAC_PI_2),
    )
}

/// A field of regard centred on the heading and the horizon.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct FieldOfRegard {
    half_azimuth_rad: f64,
    half_elevation_rad: f64,
}

impl FieldOfRegard {
    /// The field of regard of full widths `azimuth_field_deg` ×
    /// `elevation_field_deg`.
    pub(crate) fn new(azimuth_field_deg: f64, elevation_field_deg: f64) -> Self {
        Self {
            half_azimuth_rad: 0.5 * azimuth_field_deg.to_radians(),
            half_elevation_rad: 0.5 * elevation_field_deg.to_radians(),
        }
    }

    /// Whether the target at `relative_ned_m` from the ownship `own` is
    /// inside (false for zero or non-finite range).
    pub(crate) fn contains(&self, own: &OwnshipState, relative_ned_m: &Vector3<f64>) -> bool {
        let range_m = relative_ned_m.norm();
        if !(range_m > 0.0 && range_m.is_finite()) {
            return false;
        }
        let (azimuth_rad, elevation_rad) = azimuth_elevation(relative_ned_m);
        let off_heading_rad =
            wrap_angle_rad(azimuth_rad - heading_rad(&own.velocity_ned_mps)).abs();
        off_heading_rad <= self.half_azimuth_rad && elevation_rad.abs() <= self.half_elevation_rad
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Point3;

    fn own_with_velocity(velocity_ned_mps: Vector3<f64>) -> OwnshipState {
        OwnshipState::new(Point3::origin(), velocity_ned_mps)
    }

    #[test]
    fn wrap_stays_in_half_open_interval() {
        for k in -50..=50 {
            let angle = f64::from(k) * 0.37;
            let wrapped = wrap_angle_rad(angle);
            assert!(wrapped > -PI && wrapped <= PI, "{angle} -> {wrapped}");
            let turns = (angle - wrapped) / TAU;
            assert!((turns - turns.round()).abs() < 1e-9);
        }
        assert_eq!(wrap_angle_rad(PI), PI);
        assert!(wrap_angle_rad(f64::NAN).is_nan());
    }

    #[test]
    fn field_is_relative_to_heading() {
        let field = FieldOfRegard::new(120.0, 40.0);
        let east_bound = own_with_velocity(Vector3::new(0.0, 40.0, 0.0));
        let north_bound = own_with_velocity(Vector3::new(40.0, 0.0, 0.0));
        let to_east = Vector3::new(0.0, 1000.0, 0.0);
        assert!(field.contains(&east_bound, &to_east));
        assert!(!field.contains(&north_bound, &to_east));
        // 50° right of an eastward heading: inside ±60°; 70°: outside.
        let at = |deg: f64| {
            let az = (90.0 + deg).to_radians();
            Vector3::new(az.cos(), az.sin(), 0.0) * 1000.0
        };
        assert!(field.contains(&east_bound, &at(50.0)));
        assert!(field.contains(&east_bound, &at(-50.0)));
        assert!(!field.contains(&east_bound, &at(70.0)));
        assert!(!field.contains(&east_bound, &at(180.0)));
    }

    #[test]
    fn field_limits_elevation_and_needs_a_range() {
        let field = FieldOfRegard::new(360.0, 40.0);
        let own = own_with_velocity(Vector3::new(40.0, 0.0, 0.0));
        let up =
            |deg: f64| Vector3::new(deg.to_radians().cos(), 0.0, -deg.to_radians().sin()) * 1000.0;
        assert!(field.contains(&own, &up(19.0)));
        assert!(field.contains(&own, &up(-19.0)));
        assert!(!field.contains(&own, &up(21.0)));
        assert!(!field.contains(&own, &up(-21.0)));
        // A full azimuth field sees behind.
        assert!(field.contains(&own, &Vector3::new(-1000.0, 0.0, 0.0)));
        assert!(!field.contains(&own, &Vector3::zeros()));
        assert!(!field.contains(&own, &Vector3::new(f64::NAN, 0.0, 0.0)));
        assert!(!field.contains(&own, &Vector3::new(f64::INFINITY, 0.0, 0.0)));
    }

    #[test]
    fn hovering_ownship_looks_north() {
        let field = FieldOfRegard::new(120.0, 40.0);
        let own = own_with_velocity(Vector3::new(0.0, 0.0, -1.0));
        assert!(field.contains(&own, &Vector3::new(1000.0, 0.0, 0.0)));
        assert!(!field.contains(&own, &Vector3::new(-1000.0, 0.0, 0.0)));
    }

    #[test]
    fn perturbed_angles_stay_in_range() {
        let (az, el) = perturb_angles(3.0, 1.5, 0.5, 0.5);
        assert!((az - (3.5 - TAU)).abs() < 1e-12);
        assert_eq!(el, FRAC_PI_2);
        let (_, el) = perturb_angles(0.0, -1.5, 0.0, -0.5);
        assert_eq!(el, -FRAC_PI_2);
    }
}
