//! The pinhole camera: NED ↔ pixel.
//!
//! The camera is fixed to the ownship, looks along its heading
//! (`atan2(v_e, v_n)`), level (no pitch, no roll) with the boresight on the
//! horizon. Its frame: forward `f = (cos ψ, sin ψ, 0)`, right
//! `r = (−sin ψ, cos ψ, 0)`, down `d = (0, 0, 1)` (NED). A relative position
//! `p` projects to `u = c_u + F (p·r)/(p·f)`, `v = c_v + F (p·d)/(p·f)` with
//! the focal length `F = (W/2) / tan(FoV_h/2)` px and the principal point
//! `(c_u, c_v) = (W/2, H/2)` (the image centre, in continuous pixel
//! coordinates where pixel `(i, j)` covers `[i, i+1) × [j, j+1)`).

use nalgebra::Vector3;
use wellclear_core::OwnshipState;
use wellclear_sense::measurement::azimuth_elevation;

use crate::error::{VisionError, check_range, invalid};

/// Nothing closer than this along the boresight is projected, m: the
/// pinhole model divides by the depth.
pub const MIN_DEPTH_M: f64 = 0.1;

/// A pinhole camera.
///
/// Defaults: 1280 × 720 px (720p, a common machine-vision and DAA-camera
/// format) and a 60° horizontal field of view, so one pixel subtends
/// 60°/1280 ≈ 0.82 mrad on average and `1/F` ≈ 0.90 mrad at the boresight;
/// the vertical field is ≈ 36°.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ImageCamera {
    /// Image width, px.
    pub width_px: u32,
    /// Image height, px.
    pub height_px: u32,
    /// Full horizontal field of view, degrees.
    pub horizontal_fov_deg: f64,
}

impl Default for ImageCamera {
    fn default() -> Self {
        Self {
            width_px: 1280,
            height_px: 720,
            horizontal_fov_deg: 60.0,
        }
    }
}

/// The camera's heading for an ownship state: `atan2(v_e, v_n)`, rad; north
/// (0) when the ownship is not moving horizontally (a hover has no heading
/// to look along).
///
/// ```
/// use nalgebra::{Point3, Vector3};
/// use wellclear_core::OwnshipState;
/// use wellclear_vision::camera::heading_rad;
/// let own = OwnshipState::new(Point3::origin(), Vector3::new(0.0, 10.0, 0.0));
/// assert!((heading_rad(&own) - std::f64::consts::FRAC_PI_2).abs() < 1e-12);
/// ```
pub fn heading_rad(own: &OwnshipState) -> f64 {
    let v = own.velocity_ned_mps;
    if v.x.hypot(v.y) > 1e-9 {
        v.y.atan2(v.x)
    } else {
        0.0
    }
}

impl ImageCamera {
    /// Checks the sizes (16 to 16384 px: the renderer needs room for its
    /// structuring element and the labelling for 32-bit pixel counts) and
    /// the field of view (1° to 170°: beyond, a pinhole stretches the edges
    /// without bound).
    pub fn validate(&self) -> Result<(), VisionError> {
        for (field, value) in [("width_px", self.width_px), ("height_px", self.height_px)] {
            if !(16..=16_384).contains(&value) {
                return Err(invalid(
                    field,
                    format!("{value}: must be in [16, 16384] px"),
                ));
            }
        }
        check_range("horizontal_fov_deg", self.horizontal_fov_deg, 1.0, 170.0)
    }

    /// The focal length `F = (W/2) / tan(FoV_h/2)`, px.
    ///
    /// ```
    /// use wellclear_vision::ImageCamera;
    /// let f = ImageCamera::default().focal_length_px();
    /// assert!((f - 1108.51).abs() < 0.01);
    /// ```
    pub fn focal_length_px(&self) -> f64 {
        0.5 * f64::from(self.width_px) / (0.5 * self.horizontal_fov_deg.to_radians()).tan()
    }

    /// The mean instantaneous field of view of a pixel, FoV_h / W, rad.
    ///
    /// ```
    /// use wellclear_vision::ImageCamera;
    /// let ifov = ImageCamera::default().ifov_rad();
    /// assert!((ifov - 0.818e-3).abs() < 1e-6); // 60° / 1280
    /// ```
    pub fn ifov_rad(&self) -> f64 {
        self.horizontal_fov_deg.to_radians() / f64::from(self.width_px)
    }

    /// The angle one pixel subtends at the boresight, `1/F`, rad: larger than
    /// [`Self::ifov_rad`] because a flat focal plane compresses angles
    /// towards the edges. Sizes and centroid errors near the centre convert
    /// with it.
    ///
    /// ```
    /// use wellclear_vision::ImageCamera;
    /// let ifov = ImageCamera::default().boresight_ifov_rad();
    /// assert!((ifov - 0.902e-3).abs() < 1e-6);
    /// ```
    pub fn boresight_ifov_rad(&self) -> f64 {
        1.0 / self.focal_length_px()
    }

    /// The full vertical field of view, `2 atan((H/2) / F)`, rad.
    pub fn vertical_fov_rad(&self) -> f64 {
        2.0 * (0.5 * f64::from(self.height_px) / self.focal_length_px()).atan()
    }

    /// The principal point (image centre), px.
    pub fn centre_px(&self) -> (f64, f64) {
        (
            0.5 * f64::from(self.width_px),
            0.5 * f64::from(self.height_px),
        )
    }

    /// The camera axes for `heading_rad`: (forward, right, down), NED.
    pub fn axes(heading_rad: f64) -> (Vector3<f64>, Vector3<f64>, Vector3<f64>) {
        let (s, c) = heading_rad.sin_cos();
        (
            Vector3::new(c, s, 0.0),
            Vector3::new(-s, c, 0.0),
            Vector3::new(0.0, 0.0, 1.0),
        )
    }

    /// The pixel `(u, v)` of `relative_ned_m` (target minus ownship) seen by
    /// a camera looking along `heading_rad`, with its depth along the
    /// boresight, m; `None` behind (or within [`MIN_DEPTH_M`] of) the focal
    /// plane. The pixel may lie outside the image (see [`Self::contains`]).
    ///
    /// ```
    /// use nalgebra::Vector3;
    /// use wellclear_vision::ImageCamera;
    /// let cam = ImageCamera::default();
    /// // 1 km ahead (north) and 10 m to the right (east): F·10/1000 ≈ 11 px right of centre.
    /// let ((u, v), depth_m) = cam.project(0.0, &Vector3::new(1000.0, 10.0, 0.0)).unwrap();
    /// assert!((u - 651.085).abs() < 1e-3 && (v - 360.0).abs() < 1e-9 && depth_m == 1000.0);
    /// ```
    pub fn project(
        &self,
        heading_rad: f64,
        relative_ned_m: &Vector3<f64>,
    ) -> Option<((f64, f64), f64)> {
        let (f, r, d) = Self::axes(heading_rad);
        let depth_m = relative_ned_m.dot(&f);
        if !(depth_m > MIN_DEPTH_M) {
            return None;
        }
        let focal_px = self.focal_length_px();
        let (cu, cv) = self.centre_px();
        Some((
            (
                cu + focal_px * relative_ned_m.dot(&r) / depth_m,
                cv + focal_px * relative_ned_m.dot(&d) / depth_m,
            ),
            depth_m,
        ))
    }

    /// Whether a pixel position lies inside the image.
    pub fn contains(&self, (u, v): (f64, f64)) -> bool {
        (0.0..f64::from(self.width_px)).contains(&u)
            && (0.0..f64::from(self.height_px)).contains(&v)
    }

    /// The unit line of sight (NED) through pixel position `(u, v)`.
    pub fn pixel_to_ray(&self, heading_rad: f64, (u, v): (f64, f64)) -> Vector3<f64> {
        let (f, r, d) = Self::axes(heading_rad);
        let focal_px = self.focal_length_px();
        let (cu, cv) = self.centre_px();
        (f + r * ((u - cu) / focal_px) + d * ((v - cv) / focal_px)).normalize()
    }

    /// The NED (azimuth, elevation) through pixel position `(u, v)`, rad:
    /// the inverse of [`Self::project`].
    ///
    /// ```
    /// use wellclear_vision::ImageCamera;
    /// let cam = ImageCamera::default();
    /// // The image centre is the heading, on the horizon.
    /// let (az, el) = cam.pixel_to_bearing(0.5, (640.0, 360.0));
    /// assert!((az - 0.5).abs() < 1e-12 && el.abs() < 1e-12);
    /// ```
    pub fn pixel_to_bearing(&self, heading_rad: f64, px: (f64, f64)) -> (f64, f64) {
        azimuth_elevation(&self.pixel_to_ray(heading_rad, px))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use wellclear_sense::measurement::line_of_sight;

    #[test]
    fn default_validates_and_has_documented_geometry() {
        let cam = ImageCamera::default();
        cam.validate().unwrap();
        assert_relative_eq!(cam.ifov_rad(), 60f64.to_radians() / 1280.0);
        assert_relative_eq!(cam.vertical_fov_rad().to_degrees(), 35.98, epsilon = 0.01);
    }

    #[test]
    fn centre_pixel_is_the_heading_on_the_horizon() {
        let cam = ImageCamera::default();
        for heading in [-3.0, -1.0, 0.0, 0.7, 2.5] {
            let (az, el) = cam.pixel_to_bearing(heading, cam.centre_px());
            assert_relative_eq!(az, heading, epsilon = 1e-12);
            assert_relative_eq!(el, 0.0, epsilon = 1e-12);
            let ((u, v), _) = cam
                .project(heading, &(line_of_sight(heading, 0.0) * 500.0))
                .unwrap();
            assert_relative_eq!(u, 640.0, epsilon = 1e-9);
            assert_relative_eq!(v, 360.0, epsilon = 1e-9);
        }
    }

    #[test]
    fn project_then_back_project_round_trips() {
        let cam = ImageCamera::default();
        for (heading, az_off, el) in [
            (0.3, 0.2, 0.1),
            (-2.0, -0.45, -0.2),
            (3.1, 0.4, 0.25),
            (1.0, 0.0, -0.3),
        ] {
            let az = heading + az_off;
            let rel = line_of_sight(az, el) * 2345.0;
            let (px, depth_m) = cam.project(heading, &rel).unwrap();
            assert!(cam.contains(px), "{px:?}");
            assert!(depth_m > 0.0 && depth_m < 2345.0 + 1e-9);
            let (az2, el2) = cam.pixel_to_bearing(heading, px);
            let d_az = (az2 - az + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU)
                - std::f64::consts::PI;
            assert!(d_az.abs() < 1e-12, "{d_az}");
            assert_relative_eq!(el2, el, epsilon = 1e-12);
        }
    }

    #[test]
    fn up_is_up_and_right_is_right() {
        let cam = ImageCamera::default();
        // Heading east; a target above (z < 0) and to the south (right of an
        // east-looking camera).
        let ((u, v), _) = cam
            .project(
                std::f64::consts::FRAC_PI_2,
                &Vector3::new(-50.0, 1000.0, -50.0),
            )
            .unwrap();
        assert!(u > 640.0 && v < 360.0, "{u} {v}");
    }

    #[test]
    fn behind_is_not_projected() {
        let cam = ImageCamera::default();
        assert!(cam.project(0.0, &Vector3::new(-10.0, 0.0, 0.0)).is_none());
        assert!(cam.project(0.0, &Vector3::new(0.0, 100.0, 0.0)).is_none());
    }

    #[test]
    fn bad_settings_are_refused() {
        let narrow = ImageCamera {
            width_px: 8,
            ..ImageCamera::default()
        };
        assert!(matches!(
            narrow.validate(),
            Err(VisionError::Invalid {
                field: "width_px",
                ..
            })
        ));
        let wide = ImageCamera {
            horizontal_fov_deg: 180.0,
            ..ImageCamera::default()
        };
        assert!(wide.validate().is_err());
        let nan = ImageCamera {
            horizontal_fov_deg: f64::NAN,
            ..ImageCamera::default()
        };
        assert!(nan.validate().is_err());
    }
}
