//! Safety-ellipsoid geometry (paper §3.2, Eqs. 25–29).
//!
//! An obstacle is surrounded by an axis-aligned ellipsoid with semi-axes
//! `d_safe = [d_x, d_y, d_z]`. With the obstacle's position relative to the
//! ownship `p_rel = p_obs − p_own` and the closing velocity
//! `v_rel = v_own − v_obs` (the paper's symbols; see the crate's
//! conventions), the quadratic form `C` of Eq. 26 decides whether the
//! straight relative path enters the ellipsoid (the generalised collision
//! cone) and gives the two tangent ("aiming") points of Eq. 28 in the plane of
//! `p_rel` and `v_rel`.
//!
//! A sphere is the special case `d_x = d_y = d_z` (the collision cone of §3.1).

use nalgebra::{Matrix3, Vector3};

use crate::all_finite;

/// Why a geometric query cannot be answered.
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
pub enum GeometryError {
    /// An input holds a NaN or an infinity.
    #[error("non-finite input")]
    NonFinite,
    /// Finite inputs so large that an intermediate overflowed.
    #[error("numeric overflow (inputs too large)")]
    Overflow,
    /// A semi-axis is not finite and strictly positive.
    #[error("safe distance {value} m on axis {axis} must be finite and > 0")]
    InvalidSafeDistance {
        /// `'x'`, `'y'` or `'z'`.
        axis: char,
        /// The rejected value, m.
        value: f64,
    },
    /// The inflation fraction is not in [0, 1).
    #[error("inflation must be in [0, 1), got {0}")]
    InvalidInflation(f64),
    /// The ownship is on or inside the ellipsoid: no tangent exists.
    #[error("ownship is inside the ellipsoid (normalized distance {normalized_distance})")]
    InsideEllipsoid {
        /// `√(p_relᵀ D p_rel)`; ≤ 1.
        normalized_distance: f64,
    },
    /// The closing velocity (or in-plane direction) is zero: there is no
    /// relative motion.
    #[error("relative velocity is zero")]
    ZeroRelativeVelocity,
    /// `v_rel` is parallel to `p_rel` (`K = 0` in Eq. 27): the plane of Eq. 28
    /// is undefined and every direction around the line is a tangent.
    #[error("relative velocity is parallel to the line of sight")]
    ParallelMotion,
}

/// An axis-aligned safety ellipsoid with semi-axes `d_safe` (m) and its
/// metric `D` of Eq. 25.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SafetyEllipsoid {
    semi_axes_m: Vector3<f64>,
    metric_diagonal_per_m2: Vector3<f64>,
}

impl SafetyEllipsoid {
    /// An ellipsoid with semi-axes `[d_x, d_y, d_z]` in m, each finite and > 0.
    pub fn try_new(semi_axes_m: Vector3<f64>) -> Result<Self, GeometryError> {
        for (axis, value) in ['x', 'y', 'z'].into_iter().zip(semi_axes_m.iter()) {
            if !(value.is_finite() && *value > 0.0) {
                return Err(GeometryError::InvalidSafeDistance {
                    axis,
                    value: *value,
                });
            }
        }
        let metric = semi_axes_m.map(|d| 1.0 / (d * d));
        if !all_finite(&metric) || metric.iter().any(|d| *d == 0.0) {
            return Err(GeometryError::Overflow);
        }
        Ok(Self {
            semi_axes_m,
            metric_diagonal_per_m2: metric,
        })
    }

    /// A sphere of radius `radius_m` (the collision cone's safety sphere, §3.1).
    pub fn sphere(radius_m: f64) -> Result<Self, GeometryError> {
        Self::try_new(Vector3::repeat(radius_m))
    }

    /// Semi-axes `d_safe`, m.
    pub fn semi_axes_m(&self) -> Vector3<f64> {
        self.semi_axes_m
    }

    /// Diagonal of `D` (Eq. 25): `[d_x⁻², d_y⁻², d_z⁻²]`, 1/m².
    pub fn metric_diagonal_per_m2(&self) -> Vector3<f64> {
        self.metric_diagonal_per_m2
    }

    /// `D = diag(d_x⁻², d_y⁻², d_z⁻²)` of Eq. 25, 1/m².
    pub fn metric(&self) -> Matrix3<f64> {
        Matrix3::from_diagonal(&self.metric_diagonal_per_m2)
    }

    /// The ellipsoid with every semi-axis scaled by `1 + fraction`
    /// (`fraction` in [0, 1)); §3.2 recommends 1–2 %.
    pub fn inflated(&self, fraction: f64) -> Result<Self, GeometryError> {
        if !(0.0..1.0).contains(&fraction) {
            return Err(GeometryError::InvalidInflation(fraction));
        }
        Self::try_new(self.semi_axes_m * (1.0 + fraction))
    }

    /// The sphere whose radius is the largest semi-axis: the collision-cone
    /// baseline that the ellipsoid improves on.
    pub fn bounding_sphere(&self) -> Self {
        let radius = self.semi_axes_m.max();
        Self {
            semi_axes_m: Vector3::repeat(radius),
            metric_diagonal_per_m2: Vector3::repeat(self.metric_diagonal_per_m2.min()),
        }
    }

    /// Normalized distance `√(Δᵀ D Δ)` of an offset `Δ` (m) from the centre:
    /// < 1 inside, 1 on the surface, > 1 outside.
    ///
    /// ```
    /// use nalgebra::Vector3;
    /// use wellclear_core::ellipsoid::SafetyEllipsoid;
    /// let e = SafetyEllipsoid::try_new(Vector3::new(300.0, 250.0, 250.0)).unwrap();
    /// assert!((e.normalized_distance(&Vector3::new(0.0, 500.0, 0.0)) - 2.0).abs() < 1e-12);
    /// ```
    #[inline]
    pub fn normalized_distance(&self, offset_m: &Vector3<f64>) -> f64 {
        self.normalized_distance_squared(offset_m).sqrt()
    }

    /// `Δᵀ D Δ`, the square of [`Self::normalized_distance`].
    #[inline]
    pub fn normalized_distance_squared(&self, offset_m: &Vector3<f64>) -> f64 {
        quadratic(&self.metric_diagonal_per_m2, offset_m, offset_m)
    }
}

/// `aᵀ D b` for a diagonal `D`.
#[inline]
pub(crate) fn quadratic(metric: &Vector3<f64>, a: &Vector3<f64>, b: &Vector3<f64>) -> f64 {
    metric.x * a.x * b.x + metric.y * a.y * b.y + metric.z * a.z * b.z
}

/// The matrix `C` of Eq. 26 (symmetric; `C₂₁ = C₁₂`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EncounterMatrix {
    /// `C₁₁ = p_relᵀ D p_rel`: squared normalized distance now.
    pub c11: f64,
    /// `C₁₂ = v_relᵀ D p_rel` (`v_rel` the closing velocity), 1/s: > 0 while
    /// closing in the ellipsoid metric.
    pub c12: f64,
    /// `C₂₂ = v_relᵀ D v_rel`, 1/s².
    pub c22: f64,
}

impl EncounterMatrix {
    /// `det C = C₁₁ C₂₂ − C₁₂²`.
    pub fn determinant(&self) -> f64 {
        self.c11 * self.c22 - self.c12 * self.c12
    }

    /// `K = √(det C)` of Eq. 27 (0 when rounding makes `det C` negative).
    pub fn k(&self) -> f64 {
        self.determinant().max(0.0).sqrt()
    }

    /// The normalized miss distance: the smallest normalized distance on
    /// the line of the straight relative path, `K / √C₂₂`, computed as
    /// `√(C₁₁ − C₁₂²/C₂₂)` (no product `C₁₁ C₂₂` to overflow; the distance
    /// now, `√C₁₁`, without relative motion). Below 1 the path crosses the
    /// ellipsoid.
    ///
    /// ```
    /// use wellclear_core::ellipsoid::EncounterMatrix;
    /// // 3 (normalized) ahead and 0.5 aside, closing at 1 per second.
    /// let c = EncounterMatrix { c11: 3.0 * 3.0 + 0.5 * 0.5, c12: 3.0, c22: 1.0 };
    /// assert!((c.miss_distance() - 0.5).abs() < 1e-15);
    /// let still = EncounterMatrix { c11: 4.0, c12: 0.0, c22: 0.0 };
    /// assert_eq!(still.miss_distance(), 2.0);
    /// ```
    pub fn miss_distance(&self) -> f64 {
        if self.c22 > 0.0 {
            (self.c11 - self.c12 * self.c12 / self.c22).max(0.0).sqrt()
        } else {
            self.c11.sqrt()
        }
    }

    /// Time of the closest approach of the straight relative path in the
    /// ellipsoid metric, `C₁₂ / C₂₂` in s; `None` without relative motion.
    ///
    /// This is the time to go to an obstacle used by the criticality test. For
    /// a sphere it is the classic time to the closest point of approach; for a
    /// static obstacle dead ahead it equals Eq. 23.
    pub fn time_of_closest_approach_s(&self) -> Option<f64> {
        (self.c22 > 0.0).then(|| self.c12 / self.c22)
    }

    /// Time at which the straight relative path enters the ellipsoid, the
    /// first root of `C₁₁ − 2 C₁₂ t + C₂₂ t² = 1`, in s: `None` unless the
    /// ownship is outside (`C₁₁ > 1`), closing (`C₁₂ > 0`) and inside the
    /// collision cone. Written `(C₁₁ − 1)/(C₁₂ + √(C₁₂² − C₂₂ (C₁₁ − 1)))`,
    /// which does not cancel when the path only grazes the ellipsoid.
    ///
    /// ```
    /// use wellclear_core::ellipsoid::EncounterMatrix;
    /// // 5 radii away, closing at 1 radius/s straight at the centre: enters
    /// // in 4 s, at its closest 5 s from now.
    /// let c = EncounterMatrix { c11: 25.0, c12: 5.0, c22: 1.0 };
    /// assert_eq!(c.time_of_entry_s(), Some(4.0));
    /// assert_eq!(c.time_of_closest_approach_s(), Some(5.0));
    /// // Passing 2 radii from the centre: never enters.
    /// let c = EncounterMatrix { c11: 25.0, c12: 4.58257569495584, c22: 1.0 };
    /// assert_eq!(c.time_of_entry_s(), None);
    /// ```
    pub fn time_of_entry_s(&self) -> Option<f64> {
        let discriminant = self.c12 * self.c12 - self.c22 * (self.c11 - 1.0);
        (self.c11 > 1.0 && self.c12 > 0.0 && discriminant >= 0.0)
            .then(|| (self.c11 - 1.0) / (self.c12 + discriminant.sqrt()))
    }

    /// Whether `v_rel` points inside the collision cone of the ellipsoid, i.e.
    /// whether the ray `s ↦ s·v_rel` (s > 0) meets it: `C₁₂ > 0` and
    /// `C₁₂² ≥ C₂₂ (C₁₁ − 1)` (equivalently `C₂₂ ≥ K²`). Errors when the
    /// ownship is inside (no cone exists).
    ///
    /// ```
    /// use wellclear_core::ellipsoid::EncounterMatrix;
    /// // 4 radii away, closing straight at the centre: inside the cone.
    /// let c = EncounterMatrix { c11: 16.0, c12: 4.0, c22: 1.0 };
    /// assert_eq!(c.try_velocity_inside_cone(), Ok(true));
    /// ```
    pub fn try_velocity_inside_cone(&self) -> Result<bool, GeometryError> {
        if self.c11 <= 1.0 {
            return Err(GeometryError::InsideEllipsoid {
                normalized_distance: self.c11.max(0.0).sqrt(),
            });
        }
        Ok(self.c12 > 0.0 && self.c12 * self.c12 >= self.c22 * (self.c11 - 1.0))
    }
}

/// `C` of Eq. 26 for the obstacle's position relative to the ownship
/// `p_rel` (m) and the closing velocity `v_rel = v_own − v_obs` (m/s).
pub fn compute_encounter_matrix(
    relative_position_m: &Vector3<f64>,
    closing_velocity_mps: &Vector3<f64>,
    ellipsoid: &SafetyEllipsoid,
) -> EncounterMatrix {
    encounter_matrix(
        &ellipsoid.metric_diagonal_per_m2,
        relative_position_m,
        closing_velocity_mps,
    )
}

/// [`compute_encounter_matrix`] with the metric's diagonal.
#[inline]
pub(crate) fn encounter_matrix(
    metric: &Vector3<f64>,
    relative_position_m: &Vector3<f64>,
    closing_velocity_mps: &Vector3<f64>,
) -> EncounterMatrix {
    let (p, v) = (relative_position_m, closing_velocity_mps);
    EncounterMatrix {
        c11: quadratic(metric, p, p),
        c12: quadratic(metric, v, p),
        c22: quadratic(metric, v, v),
    }
}

/// The two aiming points of Eq. 28, relative to the ownship (m).
///
/// `relative_m[0]` is `r_ap⁽¹⁾` (upper signs of Eq. 28), `relative_m[1]` is
/// `r_ap⁽²⁾`; `p_ap = p_own + r_ap` (Eq. 29).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AimingPoints {
    /// `[r_ap⁽¹⁾, r_ap⁽²⁾]`, m.
    pub relative_m: [Vector3<f64>; 2],
}

impl AimingPoints {
    /// Index of the point whose `r_ap` makes the smaller angle with the
    /// closing velocity `v_rel` (§3.2); ties go to index 0.
    pub fn select_index(&self, closing_velocity_mps: &Vector3<f64>) -> usize {
        let [a, b] = &self.relative_m;
        // cos_b > cos_a ⇔ (b·v)|a| > (a·v)|b|, compared through signed squares
        // so that no square root is needed.
        let signed = |dot: f64, other_norm_squared: f64| dot * dot.abs() * other_norm_squared;
        let lhs = signed(b.dot(closing_velocity_mps), a.norm_squared());
        let rhs = signed(a.dot(closing_velocity_mps), b.norm_squared());
        usize::from(lhs > rhs)
    }
}

/// The aiming points of Eq. 28 for the obstacle's relative position `p_rel`
/// (m) and the closing velocity `v_rel = v_own − v_obs` (m/s).
///
/// Evaluated in an equivalent, well-conditioned form. Eq. 28 writes
/// `r_ap = α p_rel + β v_rel` in the basis `(p_rel, v_rel)`. The tangent points
/// depend only on the plane, so one may replace `v_rel` by its `D`-orthogonal,
/// `D`-unit part `ŵ` (`p_relᵀ D ŵ = 0`, `ŵᵀ D ŵ = 1`); then `C₁₂ = 0`,
/// `C₂₂ = 1`, `K = √C₁₁` and Eq. 28 reduces to
/// `r_ap = (1 − 1/C₁₁) p_rel ∓ √(1 − 1/C₁₁) ŵ`. This avoids the cancellation of
/// the two large terms of Eq. 28 when `K` is small (nearly head-on).
///
/// Errors: [`GeometryError::InsideEllipsoid`] when `C₁₁ ≤ 1`,
/// [`GeometryError::ZeroRelativeVelocity`], [`GeometryError::ParallelMotion`]
/// when `v_rel ∥ p_rel` to within 1e-8 rad in the ellipsoid metric, and
/// [`GeometryError::NonFinite`] / [`GeometryError::Overflow`].
///
/// ```
/// use nalgebra::Vector3;
/// use wellclear_core::ellipsoid::{compute_aiming_points, SafetyEllipsoid};
/// // A sphere of radius 3 m, 5 m ahead: the tangent points are at distance 4 m,
/// // 3.2 m ahead and 2.4 m to either side (the 3-4-5 triangle).
/// let sphere = SafetyEllipsoid::sphere(3.0).unwrap();
/// let ap = compute_aiming_points(&Vector3::new(5.0, 0.0, 0.0), &Vector3::new(1.0, 0.1, 0.0), &sphere).unwrap();
/// let [a, b] = ap.relative_m;
/// assert!((a - Vector3::new(3.2, -2.4, 0.0)).norm() < 1e-12);
/// assert!((b - Vector3::new(3.2, 2.4, 0.0)).norm() < 1e-12);
/// ```
pub fn compute_aiming_points(
    relative_position_m: &Vector3<f64>,
    closing_velocity_mps: &Vector3<f64>,
    ellipsoid: &SafetyEllipsoid,
) -> Result<AimingPoints, GeometryError> {
    aiming_points_in_plane(
        &ellipsoid.metric_diagonal_per_m2,
        relative_position_m,
        closing_velocity_mps,
    )
}

/// The two tangent points in the plane spanned by `p_rel` and any
/// `in_plane_direction` not parallel to it (same conventions as
/// [`compute_aiming_points`]; `relative_m[1]` lies on the side of
/// `in_plane_direction`).
pub fn compute_aiming_points_in_plane(
    relative_position_m: &Vector3<f64>,
    in_plane_direction: &Vector3<f64>,
    ellipsoid: &SafetyEllipsoid,
) -> Result<AimingPoints, GeometryError> {
    aiming_points_in_plane(
        &ellipsoid.metric_diagonal_per_m2,
        relative_position_m,
        in_plane_direction,
    )
}

/// Below this squared sine (in the `D` metric) of the angle between the
/// direction and `p_rel`, the plane is treated as undefined: the plane error
/// then exceeds ~1e-8 relative.
const PARALLEL_SINE_SQUARED: f64 = 1e-16;

/// Above this squared sine (in the `D` metric) of the angle between `v_rel`
/// and `p_rel`, `det C` has no harmful cancellation and the single-pass form
/// of [`aiming_points_from_encounter`] is accurate to ~1e-12.
const WELL_CONDITIONED_SINE_SQUARED: f64 = 1e-6;

/// The aiming points of Eq. 28 from an already computed `C` (the fast path of
/// the criticality test): one Gram–Schmidt step with `|w|²_D = det C / C₁₁`,
/// falling back to the twice-orthogonalised form when nearly parallel.
pub(crate) fn aiming_points_from_encounter(
    metric: &Vector3<f64>,
    relative_position_m: &Vector3<f64>,
    closing_velocity_mps: &Vector3<f64>,
    c: &EncounterMatrix,
) -> Result<AimingPoints, GeometryError> {
    let (p, v) = (relative_position_m, closing_velocity_mps);
    let det = c.determinant();
    if c.c11 > 1.0 && det > WELL_CONDITIONED_SINE_SQUARED * c.c11 * c.c22 {
        let inverse_c11 = 1.0 / c.c11;
        let w = v - p * (c.c12 * inverse_c11);
        // (1 − 1/C₁₁) p ∓ √(1 − 1/C₁₁) ŵ with ŵ = w √(C₁₁ / det C).
        let along = p * (1.0 - inverse_c11);
        let across = w * ((c.c11 - 1.0) / det).sqrt();
        let points = [along - across, along + across];
        if points.iter().all(all_finite) {
            return Ok(AimingPoints { relative_m: points });
        }
    }
    aiming_points_in_plane(metric, p, v)
}

/// [`compute_aiming_points_in_plane`] with the metric's diagonal.
pub(crate) fn aiming_points_in_plane(
    metric: &Vector3<f64>,
    relative_position_m: &Vector3<f64>,
    direction: &Vector3<f64>,
) -> Result<AimingPoints, GeometryError> {
    let p = relative_position_m;
    if !(all_finite(p) && all_finite(direction)) {
        return Err(GeometryError::NonFinite);
    }
    let c11 = quadratic(metric, p, p);
    let dd = quadratic(metric, direction, direction);
    if !(c11.is_finite() && dd.is_finite()) {
        return Err(GeometryError::Overflow);
    }
    if c11 <= 1.0 {
        return Err(GeometryError::InsideEllipsoid {
            normalized_distance: c11.sqrt(),
        });
    }
    if dd == 0.0 {
        return Err(GeometryError::ZeroRelativeVelocity);
    }
    // Gram–Schmidt in the D metric, twice, so ŵ is D-orthogonal to p to
    // rounding even when the direction is nearly parallel to p.
    let mut w = direction - p * (quadratic(metric, p, direction) / c11);
    w -= p * (quadratic(metric, p, &w) / c11);
    let ww = quadratic(metric, &w, &w);
    if !(ww > PARALLEL_SINE_SQUARED * dd) {
        return Err(GeometryError::ParallelMotion);
    }
    let w_hat = w / ww.sqrt();
    let a = 1.0 - 1.0 / c11;
    let along = p * a;
    let across = w_hat * a.sqrt();
    let points = [along - across, along + across];
    if points.iter().all(all_finite) {
        Ok(AimingPoints { relative_m: points })
    } else {
        Err(GeometryError::Overflow)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use proptest::prelude::*;

    /// Eq. 28 exactly as printed (the reference for the stable form).
    fn eq28_literal(p: &Vector3<f64>, v: &Vector3<f64>, e: &SafetyEllipsoid) -> [Vector3<f64>; 2] {
        let c = compute_encounter_matrix(p, v, e);
        let k = c.k();
        let s = (c.c11 - 1.0).sqrt();
        let alpha = |sign: f64| (k * c.c11 - k + sign * c.c12 * s) / (k * c.c11);
        [p * alpha(1.0) - v * (s / k), p * alpha(-1.0) + v * (s / k)]
    }

    fn vec3() -> impl Strategy<Value = Vector3<f64>> {
        (-5e3f64..5e3, -5e3f64..5e3, -5e3f64..5e3).prop_map(|(x, y, z)| Vector3::new(x, y, z))
    }

    fn ellipsoid() -> impl Strategy<Value = SafetyEllipsoid> {
        (1.0f64..1000.0, 1.0f64..1000.0, 1.0f64..1000.0)
            .prop_map(|(x, y, z)| SafetyEllipsoid::try_new(Vector3::new(x, y, z)).unwrap())
    }

    /// Cases with the ownship outside the ellipsoid and a well-defined plane.
    fn outside_case() -> impl Strategy<Value = (Vector3<f64>, Vector3<f64>, SafetyEllipsoid)> {
        (vec3(), vec3(), ellipsoid()).prop_filter("outside, plane defined", |(p, v, e)| {
            let c = compute_encounter_matrix(p, v, e);
            c.c11 > 1.0 + 1e-6 && c.k() > 1e-6 * (c.c11 * c.c22).sqrt()
        })
    }

    #[test]
    fn metric_and_inflation() {
        let e = SafetyEllipsoid::try_new(Vector3::new(300.0, 250.0, 200.0)).unwrap();
        assert_relative_eq!(e.metric()[(0, 0)], 1.0 / 90_000.0);
        let inflated = e.inflated(0.01).unwrap();
        assert_relative_eq!(inflated.semi_axes_m().y, 252.5);
        assert_eq!(e.bounding_sphere().semi_axes_m(), Vector3::repeat(300.0));
        assert_relative_eq!(
            e.bounding_sphere().metric_diagonal_per_m2().z,
            1.0 / 90_000.0
        );
        assert!(e.inflated(1.0).is_err());
        assert!(e.inflated(-0.1).is_err());
        assert!(SafetyEllipsoid::try_new(Vector3::new(1.0, 0.0, 1.0)).is_err());
        assert!(SafetyEllipsoid::try_new(Vector3::new(1.0, f64::NAN, 1.0)).is_err());
        assert!(SafetyEllipsoid::try_new(Vector3::new(1.0, 1.0, -3.0)).is_err());
    }

    #[test]
    fn cone_test_matches_ray_sampling() {
        let e = SafetyEllipsoid::try_new(Vector3::new(300.0, 100.0, 50.0)).unwrap();
        let p = Vector3::new(2000.0, 0.0, 0.0);
        for lateral in [0.0, 10.0, 40.0, 49.0, 51.0, 100.0] {
            // Relative path s ↦ s·v; closest approach to the centre has |y| = lateral-ish.
            let v = Vector3::new(20.0, lateral / 100.0, 0.0);
            let c = compute_encounter_matrix(&p, &v, &e);
            let inside = c.try_velocity_inside_cone().unwrap();
            let sampled = (0..=200_000)
                .map(|i| i as f64 * 0.001)
                .any(|s| e.normalized_distance(&(v * s - p)) <= 1.0);
            assert_eq!(inside, sampled, "lateral {lateral}");
        }
        let inside = EncounterMatrix {
            c11: 0.5,
            c12: 1.0,
            c22: 1.0,
        };
        assert!(matches!(
            inside.try_velocity_inside_cone(),
            Err(GeometryError::InsideEllipsoid { .. })
        ));
    }

    #[test]
    fn degenerate_geometry_is_a_typed_error() {
        let e = SafetyEllipsoid::try_new(Vector3::new(300.0, 250.0, 250.0)).unwrap();
        let p = Vector3::new(1000.0, 0.0, 0.0);
        assert_eq!(
            compute_aiming_points(&p, &Vector3::new(30.0, 0.0, 0.0), &e),
            Err(GeometryError::ParallelMotion)
        );
        assert_eq!(
            compute_aiming_points(&p, &Vector3::zeros(), &e),
            Err(GeometryError::ZeroRelativeVelocity)
        );
        assert!(matches!(
            compute_aiming_points(&Vector3::new(100.0, 0.0, 0.0), &Vector3::x(), &e),
            Err(GeometryError::InsideEllipsoid { .. })
        ));
        assert_eq!(
            compute_aiming_points(&Vector3::new(f64::NAN, 0.0, 0.0), &Vector3::x(), &e),
            Err(GeometryError::NonFinite)
        );
        assert_eq!(
            compute_aiming_points(&Vector3::new(1e200, 1e200, 0.0), &Vector3::x(), &e),
            Err(GeometryError::Overflow)
        );
    }

    #[test]
    fn selection_prefers_the_smaller_angle_with_v_rel() {
        let e = SafetyEllipsoid::sphere(3.0).unwrap();
        let p = Vector3::new(5.0, 0.0, 0.0);
        // v_rel tilted to +y: the +y tangent point (index 1) is closer in angle.
        let v = Vector3::new(1.0, 0.1, 0.0);
        let ap = compute_aiming_points(&p, &v, &e).unwrap();
        assert_eq!(ap.select_index(&v), 1);
        let v = Vector3::new(1.0, -0.1, 0.0);
        let ap = compute_aiming_points(&p, &v, &e).unwrap();
        assert!(ap.relative_m[ap.select_index(&v)].y < 0.0);
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(4000))]

        #[test]
        fn aiming_points_lie_on_the_surface_and_are_tangent((p, v, e) in outside_case()) {
            let ap = compute_aiming_points(&p, &v, &e).unwrap();
            let d = e.metric_diagonal_per_m2();
            for r in ap.relative_m {
                let q = r - p; // from the obstacle centre to the point
                prop_assert!((quadratic(&d, &q, &q) - 1.0).abs() <= 1e-9);
                // Tangency: the surface normal D q is orthogonal to r.
                let normal = Vector3::new(d.x * q.x, d.y * q.y, d.z * q.z);
                let cos = normal.dot(&r) / (normal.norm() * r.norm());
                prop_assert!(cos.abs() <= 1e-9, "cos {cos}");
            }
        }

        #[test]
        fn aiming_points_lie_in_the_plane_of_p_and_v((p, v, e) in outside_case()) {
            let n = p.cross(&v).normalize();
            for r in compute_aiming_points(&p, &v, &e).unwrap().relative_m {
                prop_assert!((n.dot(&r) / r.norm()).abs() <= 1e-9);
            }
        }

        #[test]
        fn fast_path_equals_the_robust_form((p, v, e) in outside_case()) {
            let c = compute_encounter_matrix(&p, &v, &e);
            let d = e.metric_diagonal_per_m2();
            let fast = aiming_points_from_encounter(&d, &p, &v, &c).unwrap();
            let robust = aiming_points_in_plane(&d, &p, &v).unwrap();
            for (a, b) in fast.relative_m.iter().zip(robust.relative_m.iter()) {
                prop_assert!((a - b).norm() <= 1e-9 * p.norm().max(1.0), "{a} vs {b}");
            }
            for r in fast.relative_m {
                let q = r - p;
                prop_assert!((quadratic(&d, &q, &q) - 1.0).abs() <= 1e-9);
                let normal = Vector3::new(d.x * q.x, d.y * q.y, d.z * q.z);
                prop_assert!((normal.dot(&r) / (normal.norm() * r.norm())).abs() <= 1e-9);
            }
        }

        #[test]
        fn stable_form_equals_eq_28((p, v, e) in outside_case()) {
            let ap = compute_aiming_points(&p, &v, &e).unwrap();
            let literal = eq28_literal(&p, &v, &e);
            for (a, b) in ap.relative_m.iter().zip(literal.iter()) {
                prop_assert!((a - b).norm() <= 1e-6 * p.norm().max(1.0), "{a} vs {b}");
            }
        }

        #[test]
        fn sphere_equals_textbook_tangent_points(
            p in vec3(), v in vec3(), radius in 1.0f64..1000.0,
        ) {
            let d = p.norm();
            let across = v - p * (p.dot(&v) / (d * d));
            prop_assume!(d > radius * (1.0 + 1e-6) && across.norm() > 1e-6 * v.norm());
            let e = SafetyEllipsoid::sphere(radius).unwrap();
            let ap = compute_aiming_points(&p, &v, &e).unwrap();
            // Tangent length √(d² − R²); foot of the tangent point along p at
            // (d² − R²)/d, offset R√(d² − R²)/d across.
            let along = p * (1.0 - radius * radius / (d * d));
            let offset = across.normalize() * (radius * (d * d - radius * radius).sqrt() / d);
            let expected = [along - offset, along + offset];
            for (a, b) in ap.relative_m.iter().zip(expected.iter()) {
                prop_assert!((a - b).norm() <= 1e-9 * d, "{a} vs {b}");
                prop_assert!((a.norm() - (d * d - radius * radius).sqrt()).abs() <= 1e-9 * d);
            }
        }

        #[test]
        fn any_finite_input_gives_points_or_a_typed_error(
            p in prop::array::uniform3(prop::num::f64::NORMAL | prop::num::f64::ZERO),
            v in prop::array::uniform3(prop::num::f64::NORMAL | prop::num::f64::ZERO),
            axes in prop::array::uniform3(prop::num::f64::POSITIVE),
        ) {
            let Ok(e) = SafetyEllipsoid::try_new(Vector3::from(axes)) else { return Ok(()); };
            let (p, v) = (Vector3::from(p), Vector3::from(v));
            if let Ok(ap) = compute_aiming_points(&p, &v, &e) {
                prop_assert!(ap.relative_m.iter().all(all_finite));
            }
        }
    }
}
