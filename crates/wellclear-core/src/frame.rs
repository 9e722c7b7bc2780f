//! The frame the planner works in.
//!
//! Every interface of wellclear speaks world NED. The method of the paper,
//! though, flies "forward" along x: Eq. 23 takes the time to go from the
//! forward distance and Eq. 24 commands only the lateral and vertical
//! accelerations. So the planner works in a **mission frame** whose x runs
//! along the current leg, from where the ownship was when it was handed the
//! destination to the destination; a mission can then have any heading,
//! climb or descend. [`GuidanceFrame::World`] keeps the paper's reading:
//! NED itself is the planner's frame, and the leg should lie along x.
//!
//! The mission frame ([`MissionFrame`]) is a rotation of NED about its
//! origin, right-handed:
//! - x along the leg;
//! - y horizontal, to the right of the leg (east for a northbound leg);
//! - z completing the triad, down for a level leg, tilted by the leg's climb
//!   angle otherwise.
//!
//! A vertical leg has no "right": y is then east. Positions are rotated
//! about the NED origin, not moved to the leg's start, so a leg along +x
//! gives the identity and results bit for bit those of the world frame.
//! Safe distances (the semi-axes of a [`SafetyEllipsoid`]) are read along
//! the planner's axes, so along and across the leg in the mission frame.
//!
//! [`SafetyEllipsoid`]: crate::ellipsoid::SafetyEllipsoid

use nalgebra::{Matrix3, Matrix6, Point3, Rotation3, Vector3};

use crate::assessment::Obstacle;
use crate::named::{Named, name_traits};
use crate::{OwnshipState, Waypoint};

/// Which frame the planner works in.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum GuidanceFrame {
    /// x along the current leg ([`MissionFrame::try_along_leg`]): any
    /// heading, climb or descent. The default of scenario files.
    Leg,
    /// World NED: x is north, whatever the leg (the paper's reading, and
    /// the built-ins S and D). The default of [`crate::planner::PlannerOptions`].
    #[default]
    World,
}

impl Named for GuidanceFrame {
    const KIND: &'static str = "guidance frame";
    const ALL: &'static [Self] = &[Self::Leg, Self::World];

    fn name(self) -> &'static str {
        match self {
            Self::Leg => "leg",
            Self::World => "world",
        }
    }

    fn index(self) -> usize {
        self as usize
    }
}

name_traits!(GuidanceFrame);

/// Errors of building a mission frame.
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
pub enum FrameError {
    /// A leg's end holds a NaN or an infinity.
    #[error("non-finite leg start or destination")]
    NonFinite,
    /// The leg has no direction: the destination is where the ownship is
    /// (closer than [`MIN_LEG_LENGTH_M`]).
    #[error(
        "leg of {length_m} m has no direction (the destination must be at least {MIN_LEG_LENGTH_M} m away)"
    )]
    LegTooShort {
        /// The leg's length, m.
        length_m: f64,
    },
}

/// The shortest leg with a direction, m: below it the leg's direction is
/// rounding noise.
pub const MIN_LEG_LENGTH_M: f64 = 1e-6;

/// Below this horizontal share of the leg's unit vector the leg is taken as
/// vertical, and y is east.
const VERTICAL_LEG_HORIZONTAL: f64 = 1e-9;

/// A mission frame: the rotation `mission_from_ned` (see the module
/// documentation for its axes).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MissionFrame {
    mission_from_ned: Rotation3<f64>,
    /// Its transpose, `ned_from_mission`, kept so that both rotations read
    /// their matrix column by column from contiguous memory (the products
    /// are the same; only the layout differs).
    ned_from_mission: Matrix3<f64>,
}

impl MissionFrame {
    /// The frame of the leg from `start_ned_m` to `destination_ned_m`.
    ///
    /// ```
    /// use nalgebra::{Point3, Vector3};
    /// use wellclear_core::frame::MissionFrame;
    /// // An eastbound leg: mission x is east, mission y south (its right).
    /// let frame = MissionFrame::try_along_leg(
    ///     &Point3::new(100.0, 0.0, 0.0),
    ///     &Point3::new(100.0, 5000.0, 0.0),
    /// )
    /// .unwrap();
    /// let v = frame.mission_from_ned_vector(&Vector3::new(0.0, 20.0, 1.0));
    /// assert!((v - Vector3::new(20.0, 0.0, 1.0)).norm() < 1e-12);
    /// let south = frame.ned_from_mission_vector(&Vector3::new(0.0, 1.0, 0.0));
    /// assert!((south - Vector3::new(-1.0, 0.0, 0.0)).norm() < 1e-12);
    /// ```
    pub fn try_along_leg(
        start_ned_m: &Point3<f64>,
        destination_ned_m: &Point3<f64>,
    ) -> Result<Self, FrameError> {
        let leg_m = destination_ned_m - start_ned_m;
        if !crate::all_finite(&leg_m) {
            return Err(FrameError::NonFinite);
        }
        let length_m = leg_m.norm();
        if !(length_m >= MIN_LEG_LENGTH_M) {
            return Err(FrameError::LegTooShort { length_m });
        }
        let x = leg_m / length_m;
        let horizontal = x.x.hypot(x.y);
        let y = if horizontal > VERTICAL_LEG_HORIZONTAL {
            // Down × x, normalised: horizontal, to the right of the leg.
            Vector3::new(-x.y / horizontal, x.x / horizontal, 0.0)
        } else {
            Vector3::y()
        };
        let z = x.cross(&y);
        // The rows of mission_from_ned are the mission axes in NED.
        let matrix = Matrix3::from_rows(&[x.transpose(), y.transpose(), z.transpose()]);
        Ok(Self {
            mission_from_ned: Rotation3::from_matrix_unchecked(matrix),
            ned_from_mission: matrix.transpose(),
        })
    }

    /// The planner's frame for `frame` and a leg: `None` when the planner
    /// works in NED itself, for [`GuidanceFrame::World`] and for a leg
    /// whose frame is exactly the identity (a leg along +x), so such a leg
    /// gives the world frame's results bit for bit.
    pub fn try_for(
        frame: GuidanceFrame,
        start_ned_m: &Point3<f64>,
        destination_ned_m: &Point3<f64>,
    ) -> Result<Option<Self>, FrameError> {
        match frame {
            GuidanceFrame::World => Ok(None),
            GuidanceFrame::Leg => {
                let leg = Self::try_along_leg(start_ned_m, destination_ned_m)?;
                Ok((!leg.is_identity()).then_some(leg))
            }
        }
    }

    /// Whether the frame is NED itself (exactly, `−0` counting as `0`).
    pub fn is_identity(&self) -> bool {
        *self.mission_from_ned.matrix() == Matrix3::identity()
    }

    /// The rotation from NED to the mission frame.
    pub fn mission_from_ned(&self) -> &Rotation3<f64> {
        &self.mission_from_ned
    }

    /// The leg's direction (mission x) in NED, a unit vector.
    #[inline]
    pub fn leg_direction_ned(&self) -> Vector3<f64> {
        self.mission_from_ned.matrix().row(0).transpose()
    }

    /// A NED vector's component along the leg (its mission x), without
    /// rotating the rest.
    #[inline]
    pub fn along_leg(&self, vector_ned: &Vector3<f64>) -> f64 {
        // Mission x's row of the column-major matrix, dotted left to right
        // as nalgebra's dot product does.
        let (m, v) = (self.mission_from_ned.matrix().as_slice(), vector_ned);
        m[0] * v.x + m[3] * v.y + m[6] * v.z
    }

    /// A NED vector's mission z, without rotating the rest.
    #[inline]
    pub fn vertical_of(&self, vector_ned: &Vector3<f64>) -> f64 {
        let (m, v) = (self.mission_from_ned.matrix().as_slice(), vector_ned);
        m[2] * v.x + m[5] * v.y + m[8] * v.z
    }

    /// A NED vector in the mission frame.
    #[inline]
    pub fn mission_from_ned_vector(&self, vector_ned: &Vector3<f64>) -> Vector3<f64> {
        times(self.mission_from_ned.matrix(), vector_ned)
    }

    /// A mission-frame vector in NED.
    #[inline]
    pub fn ned_from_mission_vector(&self, vector_mission: &Vector3<f64>) -> Vector3<f64> {
        times(&self.ned_from_mission, vector_mission)
    }

    /// A NED point in the mission frame (rotated about the origin).
    #[inline]
    pub fn mission_from_ned_point(&self, point_ned_m: &Point3<f64>) -> Point3<f64> {
        Point3::from(self.mission_from_ned_vector(&point_ned_m.coords))
    }

    /// A mission-frame point in NED.
    #[inline]
    pub fn ned_from_mission_point(&self, point_mission_m: &Point3<f64>) -> Point3<f64> {
        Point3::from(self.ned_from_mission_vector(&point_mission_m.coords))
    }

    /// The ownship's NED state in the mission frame.
    #[inline]
    pub fn ownship_in_mission(&self, ownship: &OwnshipState) -> OwnshipState {
        OwnshipState::new(
            self.mission_from_ned_point(&ownship.position_ned_m),
            self.mission_from_ned_vector(&ownship.velocity_ned_mps),
        )
    }

    /// A mission-frame waypoint in NED.
    #[inline]
    pub fn waypoint_in_ned(&self, waypoint: &Waypoint) -> Waypoint {
        Waypoint {
            position_ned_m: self.ned_from_mission_point(&waypoint.position_ned_m),
            velocity_ned_mps: self.ned_from_mission_vector(&waypoint.velocity_ned_mps),
        }
    }

    /// A NED obstacle estimate in the mission frame: position, velocity
    /// and, when `with_covariance`, the covariance `R C Rᵀ` block by block
    /// (the criticality test of the uncertainty mode `none` never reads it,
    /// and it is then copied as it is). Identifier and safe distances are
    /// kept: they are read along the planner's axes.
    #[inline]
    pub fn obstacle_in_mission(&self, obstacle: &Obstacle, with_covariance: bool) -> Obstacle {
        let mut in_mission = *obstacle;
        self.update_obstacle_in_mission(obstacle, with_covariance, &mut in_mission);
        in_mission
    }

    /// [`Self::obstacle_in_mission`] written over `in_mission`, a copy kept
    /// from an earlier step: without `with_covariance` the covariance (288
    /// bytes, never read then) is left as it is instead of copied, which
    /// was a tenth of the turned leg's planning step.
    #[inline]
    pub fn update_obstacle_in_mission(
        &self,
        obstacle: &Obstacle,
        with_covariance: bool,
        in_mission: &mut Obstacle,
    ) {
        in_mission.id = obstacle.id;
        in_mission.position_ned_m = self.mission_from_ned_point(&obstacle.position_ned_m);
        in_mission.velocity_ned_mps = self.mission_from_ned_vector(&obstacle.velocity_ned_mps);
        in_mission.safety = obstacle.safety;
        if with_covariance {
            in_mission.covariance = self.covariance_in_mission(&obstacle.covariance);
        }
    }

    /// A covariance of `[position; velocity]` in NED rotated into the
    /// mission frame: each 3 × 3 block `R B Rᵀ`.
    pub fn covariance_in_mission(&self, covariance_ned: &Matrix6<f64>) -> Matrix6<f64> {
        let r = self.mission_from_ned.matrix();
        let mut rotated = Matrix6::zeros();
        for (row, col) in [(0, 0), (0, 3), (3, 0), (3, 3)] {
            let block = covariance_ned.fixed_view::<3, 3>(row, col);
            rotated
                .fixed_view_mut::<3, 3>(row, col)
                .copy_from(&(r * block * r.transpose()));
        }
        rotated
    }
}

/// `m v` written out, column by column: `(m₀ v₀ + m₁ v₁) + m₂ v₂` with
/// `mⱼ` the columns. Bit for bit nalgebra's `Rotation3 * v` (its
/// matrix-vector product accumulates the columns in that order) and, for
/// `m = rᵀ`, its `r.inverse_transform_vector(v)` (each component the dot
/// product of a column of `r` with `v`, left to right: the same sums). The
/// generic products cost the leg frame's planning step twice these.
#[inline(always)]
fn times(m: &Matrix3<f64>, v: &Vector3<f64>) -> Vector3<f64> {
    // Column-major: m[(i, j)] is m[3 j + i].
    let m = m.as_slice();
    Vector3::new(
        m[0] * v.x + m[3] * v.y + m[6] * v.z,
        m[1] * v.x + m[4] * v.y + m[7] * v.z,
        m[2] * v.x + m[5] * v.y + m[8] * v.z,
    )
}

/// A NED vector in the planner's frame: `frame`'s, or NED itself when
/// there is none (the world frame, or a leg along +x).
///
/// ```
/// use nalgebra::{Point3, Vector3};
/// use wellclear_core::frame::{MissionFrame, planner_from_ned_vector};
/// let v = Vector3::new(1.0, 2.0, 3.0);
/// assert_eq!(planner_from_ned_vector(None, &v), v);
/// let east = MissionFrame::try_along_leg(&Point3::origin(), &Point3::new(0.0, 9.0, 0.0)).unwrap();
/// assert!((planner_from_ned_vector(Some(&east), &v) - Vector3::new(2.0, -1.0, 3.0)).norm() < 1e-12);
/// ```
#[inline]
pub fn planner_from_ned_vector(
    frame: Option<&MissionFrame>,
    vector_ned: &Vector3<f64>,
) -> Vector3<f64> {
    match frame {
        Some(frame) => frame.mission_from_ned_vector(vector_ned),
        None => *vector_ned,
    }
}

/// A NED vector's component along the planner's x: the leg's direction
/// in `frame`, north when there is none. Exactly [`planner_from_ned_vector`]'s
/// x, for less work.
#[inline]
pub fn planner_x(frame: Option<&MissionFrame>, vector_ned: &Vector3<f64>) -> f64 {
    match frame {
        Some(frame) => frame.along_leg(vector_ned),
        None => vector_ned.x,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::assessment::ObstacleId;
    use crate::ellipsoid::SafetyEllipsoid;
    use approx::assert_relative_eq;
    use proptest::prelude::*;

    fn p(x: f64, y: f64, z: f64) -> Point3<f64> {
        Point3::new(x, y, z)
    }

    #[test]
    fn frames_have_one_name_each() {
        crate::named::tests::check_names::<GuidanceFrame>();
        assert_eq!("leg".parse(), Ok(GuidanceFrame::Leg));
        assert_eq!(GuidanceFrame::default(), GuidanceFrame::World);
    }

    #[test]
    fn a_northbound_leg_is_the_world_frame() {
        let start = p(0.0, 0.0, 0.0);
        let frame = MissionFrame::try_along_leg(&start, &p(200.0, 0.0, 0.0)).unwrap();
        assert!(frame.is_identity());
        assert_eq!(
            MissionFrame::try_for(GuidanceFrame::Leg, &start, &p(500.0, 0.0, 0.0)),
            Ok(None)
        );
        // Off by a little: a rotation.
        assert!(
            MissionFrame::try_for(GuidanceFrame::Leg, &start, &p(8000.0, 250.0, -10.0))
                .unwrap()
                .is_some()
        );
        assert_eq!(
            MissionFrame::try_for(GuidanceFrame::World, &start, &p(0.0, 8000.0, 0.0)),
            Ok(None)
        );
    }

    #[test]
    fn axes_follow_the_leg() {
        // South-west and climbing 30°: x along the leg, y to its right
        // (north-west), z below x and y.
        let (h, v) = (30f64.to_radians().cos(), 30f64.to_radians().sin());
        let (c, s) = (-(0.5f64.sqrt()), -(0.5f64.sqrt()));
        let leg = Vector3::new(h * c, h * s, -v) * 1000.0;
        let frame =
            MissionFrame::try_along_leg(&p(3.0, 4.0, 5.0), &(p(3.0, 4.0, 5.0) + leg)).unwrap();
        let x = frame.ned_from_mission_vector(&Vector3::x());
        let y = frame.ned_from_mission_vector(&Vector3::y());
        let z = frame.ned_from_mission_vector(&Vector3::z());
        assert_relative_eq!(x, leg / 1000.0, epsilon = 1e-12);
        assert_relative_eq!(y, Vector3::new(-s, c, 0.0), epsilon = 1e-12);
        assert!(z.z > 0.0, "z points down-ish: {z}");
        assert_relative_eq!(x.cross(&y), z, epsilon = 1e-12);
        assert_relative_eq!(
            frame.mission_from_ned().matrix().determinant(),
            1.0,
            epsilon = 1e-12
        );
    }

    #[test]
    fn a_vertical_leg_takes_east_as_its_right() {
        let frame = MissionFrame::try_along_leg(&p(0.0, 0.0, 0.0), &p(0.0, 0.0, -100.0)).unwrap();
        assert_relative_eq!(
            frame.ned_from_mission_vector(&Vector3::x()),
            Vector3::new(0.0, 0.0, -1.0)
        );
        assert_relative_eq!(frame.ned_from_mission_vector(&Vector3::y()), Vector3::y());
    }

    #[test]
    fn bad_legs_are_refused() {
        let o = p(1.0, 2.0, 3.0);
        assert!(matches!(
            MissionFrame::try_along_leg(&o, &o),
            Err(FrameError::LegTooShort { .. })
        ));
        assert_eq!(
            MissionFrame::try_along_leg(&o, &p(f64::NAN, 0.0, 0.0)),
            Err(FrameError::NonFinite)
        );
        assert_eq!(
            MissionFrame::try_along_leg(&p(f64::INFINITY, 0.0, 0.0), &o),
            Err(FrameError::NonFinite)
        );
    }

    #[test]
    fn the_covariance_rotates_with_the_state() {
        // An obstacle known to 10 m along north and 1 m elsewhere, seen on
        // an eastbound leg: 10 m across the leg (mission y).
        let frame = MissionFrame::try_along_leg(&p(0.0, 0.0, 0.0), &p(0.0, 100.0, 0.0)).unwrap();
        let mut covariance = Matrix6::identity();
        covariance[(0, 0)] = 100.0;
        covariance[(0, 3)] = 7.0;
        covariance[(3, 0)] = 7.0;
        let obstacle = Obstacle {
            covariance,
            ..Obstacle::exact(
                ObstacleId(3),
                p(50.0, 60.0, 0.0),
                Vector3::new(1.0, 2.0, 3.0),
                SafetyEllipsoid::try_new(Vector3::new(1.0, 2.0, 3.0)).unwrap(),
            )
        };
        let seen = frame.obstacle_in_mission(&obstacle, true);
        assert_eq!(seen.id, ObstacleId(3));
        assert_eq!(seen.safety, obstacle.safety);
        assert_relative_eq!(seen.position_ned_m, p(60.0, -50.0, 0.0), epsilon = 1e-12);
        assert_relative_eq!(
            seen.velocity_ned_mps,
            Vector3::new(2.0, -1.0, 3.0),
            epsilon = 1e-12
        );
        assert_relative_eq!(seen.covariance[(1, 1)], 100.0, epsilon = 1e-12);
        assert_relative_eq!(seen.covariance[(0, 0)], 1.0, epsilon = 1e-12);
        assert_relative_eq!(seen.covariance[(1, 4)], 7.0, epsilon = 1e-12);
        assert_relative_eq!(seen.covariance[(4, 1)], 7.0, epsilon = 1e-12);
        assert_eq!(
            frame.obstacle_in_mission(&obstacle, false).covariance,
            covariance
        );
    }

    /// Bit for bit the rotations of nalgebra, signed zeros included.
    fn same_bits(a: &Vector3<f64>, b: &Vector3<f64>) -> bool {
        a.iter()
            .zip(b.iter())
            .all(|(x, y)| x.to_bits() == y.to_bits())
    }

    #[test]
    fn rotations_are_nalgebras_bit_for_bit_with_zeros() {
        let legs = [
            p(0.0, 9.0, 0.0),
            p(-3.0, 0.0, 0.0),
            p(0.0, 0.0, -5.0),
            p(1.0, -2.0, 0.5),
        ];
        let values = [0.0, -0.0, 1.0, -1.0, 3.5e-310, 1e300];
        for leg in legs {
            let frame = MissionFrame::try_along_leg(&Point3::origin(), &leg).unwrap();
            let r = frame.mission_from_ned();
            for &a in &values {
                for &b in &values {
                    for &c in &values {
                        let v = Vector3::new(a, b, c);
                        assert!(same_bits(&frame.mission_from_ned_vector(&v), &(r * v)));
                        assert!(same_bits(
                            &frame.ned_from_mission_vector(&v),
                            &r.inverse_transform_vector(&v)
                        ));
                        assert!(same_bits(
                            &frame.mission_from_ned_point(&Point3::from(v)).coords,
                            &(r * Point3::from(v)).coords
                        ));
                        assert!(same_bits(
                            &frame.ned_from_mission_point(&Point3::from(v)).coords,
                            &r.inverse_transform_point(&Point3::from(v)).coords
                        ));
                        let along = r.matrix().row(0).transpose().dot(&v);
                        assert_eq!(frame.along_leg(&v).to_bits(), along.to_bits());
                    }
                }
            }
        }
    }

    proptest! {
        #[test]
        fn points_and_vectors_round_trip(
            leg in prop::array::uniform3(-1e4f64..1e4),
            point in prop::array::uniform3(-1e5f64..1e5),
        ) {
            let leg = Vector3::from(leg);
            prop_assume!(leg.norm() > 1.0);
            let frame = MissionFrame::try_along_leg(&Point3::origin(), &Point3::from(leg)).unwrap();
            let point = Point3::from(point);
            let back = frame.ned_from_mission_point(&frame.mission_from_ned_point(&point));
            prop_assert!((back - point).norm() <= 1e-9 * (1.0 + point.coords.norm()));
            // The leg itself lies along mission x.
            let along = frame.mission_from_ned_vector(&leg);
            prop_assert!((along - Vector3::new(leg.norm(), 0.0, 0.0)).norm() <= 1e-9 * leg.norm());
            // The component along the leg is the rotated vector's x.
            let v = point.coords;
            prop_assert!(
                (frame.along_leg(&v) - frame.mission_from_ned_vector(&v).x).abs()
                    <= 1e-12 * (1.0 + v.norm())
            );
            prop_assert!((frame.leg_direction_ned() - leg / leg.norm()).norm() <= 1e-12);
            // Mission y is horizontal.
            prop_assert!(frame.ned_from_mission_vector(&Vector3::y()).z.abs() <= 1e-12);
            // Bit for bit nalgebra's products.
            let r = frame.mission_from_ned();
            prop_assert!(same_bits(&frame.mission_from_ned_vector(&v), &(r * v)));
            prop_assert!(same_bits(&frame.ned_from_mission_vector(&v), &r.inverse_transform_vector(&v)));
            prop_assert_eq!(
                frame.along_leg(&v).to_bits(),
                r.matrix().row(0).transpose().dot(&v).to_bits()
            );
        }
    }
}
