//! Uncertainty-aware criticality (the paper's §5 future work).
//!
//! The paper's sensor gives the obstacle's state exactly (up to its noise,
//! which the test ignores). A tracker gives an estimate with a covariance
//! `P` ([`Obstacle::covariance`]) of `[position_ned_m; velocity_ned_mps]`,
//! in blocks
//!
//! ```text
//!     P = | P_pp  P_pv |   P_pp in m², P_pv in m²/s, P_vv in m²/s².
//!         | P_vp  P_vv |
//! ```
//!
//! The ownship's state is known exactly, so `P` is also the covariance of
//! the relative state: position `p = p_obs − p_own` and velocity
//! `v = v_obs − v_own = −v_rel` (`v_rel` the closing velocity). Under
//! [`MovingObstacleModel::Frozen`] the test does not use the obstacle's
//! velocity, so the velocity rows and columns of `P` are taken as zero.
//! Only the symmetric part of `P` enters (every use below is a quadratic
//! form).
//!
//! The relative position at time `t` is `p + t v`; its covariance is
//! `Σ(t) = P_pp + t (P_pv + P_vp) + t² P_vv`, and the std along axis `i` is
//! `σᵢ(t) = √(P_pp,ii + 2 t P_pv,ii + t² P_vv,ii)`.
//!
//! `D` below is the metric of the avoided volume as the paper builds it:
//! the safe distances, the sphere if [`AvoidanceShape::Sphere`], then the
//! [`AssessmentOptions::inflation`] fraction.
//!
//! # Modes ([`UncertaintyMode`])
//!
//! * **`none`**: the paper's test of [`crate::assessment`], bit for bit; the
//!   covariance is not read at all (not even validated), so a tracker's bad
//!   covariance cannot change the paper's results.
//!
//! * **`inflate`**: each safe distance `dᵢ` becomes `dᵢ + k σᵢ(t*)` with
//!   `k` = [`UncertaintyOptions::confidence_sigmas`] and `t*` the nominal
//!   time to go — `C₁₂/C₂₂` of the paper's test in `D`, clamped to
//!   `[0, t_safe]` (0 without relative motion). Evaluating `σ` at the
//!   closest approach is what lets the velocity uncertainty widen the cone:
//!   an obstacle whose velocity is poorly known grows with the time to go.
//!   Then the usual test and aiming points run on the enlarged ellipsoid
//!   (sphere shape: its bounding sphere, radius `maxᵢ(dᵢ + k σᵢ)`), with the
//!   `inflation` fraction on top. The waypoint lies on the enlarged surface,
//!   so the avoidance clears the uncertainty, and the time to go is the
//!   enlarged test's.
//!
//! * **`probability`**: the obstacle is critical when the probability that
//!   the relative motion enters the volume `D` before the horizon
//!   `H = min(t_safe, t_go,destination)` exceeds
//!   [`UncertaintyOptions::probability_threshold`], and it is closing with a
//!   time to go `C₁₂/C₂₂` below `t_safe` and below the destination's (the
//!   paper's conditions 2 and 3, in `D`). The probability is the closed form
//!   of [`probability_of_entry`]:
//!
//!   ```text
//!   f(p, v) = min_{t ∈ [0, H]} (p + t v)ᵀ D (p + t v)   squared normalized miss
//!   t*      = clamp(−pᵀDv / vᵀDv, 0, H)                  its minimiser (0 if v = 0)
//!   m       = p + t* v                                   the miss vector
//!   ∂f/∂p   = 2 D m,   ∂f/∂v = 2 t* D m                  envelope theorem
//!   σ_f²    = gᵀ P g,  g = [∂f/∂p; ∂f/∂v]                first order (delta method)
//!           = 4 (Dm)ᵀ Σ(t*) (Dm)
//!   P(enter) ≈ Φ((1 − f) / σ_f)                          Φ the standard normal CDF
//!   ```
//!
//!   and, when `σ_f = 0`, 1 if `f ≤ 1` and 0 otherwise (tangency counts as
//!   an entry, as in the paper's closed cone test; in the assessment the
//!   zero-`σ_f` decision is the paper's own cone inequality, so a zero
//!   covariance gives exactly the `none` result). The envelope theorem holds
//!   at the clamped ends too (there `t*` is constant and the formula is the
//!   plain derivative). The approximation is first order: it ignores the
//!   curvature of `f`, so it is good while `σ` is small next to the volume,
//!   and it degenerates at a dead-centre hit (`m = 0`, so `σ_f = 0` and
//!   `P = 1` whatever `P`). `Φ` uses the Numerical Recipes `erfcc`
//!   Chebyshev fit ([`erfc`], relative error < 1.2·10⁻⁷).
//!
//!   The waypoint of a critical obstacle is built on the volume enlarged as
//!   in `inflate` (same `k`, same `t*`), so the maneuver clears the
//!   uncertainty:
//!   - ownship inside `D` (probability 1) or inside the enlarged volume: the
//!     escape waypoint ([`ThreatKind::Escape`]) of the enlarged volume (for
//!     the ownship inside `D`, under the paper's escape rule: critical
//!     whether closing or not, within the horizon);
//!   - otherwise the aiming point of Eq. 28 on the enlarged volume, the
//!     tangent point closest in angle to `v_rel`. This holds when `v_rel`
//!     already misses the enlarged cone (possible when the threshold asks
//!     for more than `k` sigmas): the tangent points exist whenever the
//!     ownship is outside, and the chosen one is on the side the ownship is
//!     already passing, so the path becomes tangent to the enlarged volume —
//!     a margin of `k` sigmas, the one `inflate` flies. The threshold decides
//!     when to act, `k` how far to pass. (Choose `k ≥ Φ⁻¹(1 − threshold)`,
//!     e.g. the defaults 2 and 0.05, to make such cases rare.)
//!
//!   The reported time to go is the paper's `C₁₂/C₂₂` in `D`, so obstacles
//!   are ordered by when the nominal encounter happens.
//!
//! # Covariance checks
//!
//! In `inflate` and `probability`, a NaN or infinite entry is
//! [`AssessmentError::NonFiniteCovariance`] and a negative variance (a
//! diagonal entry below 0) is [`AssessmentError::NegativeVariance`]: either
//! is a broken tracker, not a measurement, and guessing would hide it. A
//! matrix with valid variances may still be slightly indefinite (rounding
//! in a filter's update); a full positive-semidefinite check, a 6×6
//! Cholesky per obstacle per step, is not made: the quadratic forms `σᵢ²`
//! and `σ_f²` are clamped at 0 instead, so no NaN can come out of a square
//! root.
//!
//! [`Obstacle::covariance`]: crate::assessment::Obstacle::covariance
//! [`MovingObstacleModel::Frozen`]: crate::assessment::MovingObstacleModel::Frozen
//! [`AvoidanceShape::Sphere`]: crate::assessment::AvoidanceShape::Sphere
//! [`AssessmentOptions::inflation`]: crate::assessment::AssessmentOptions::inflation
//! [`ThreatKind::Escape`]: crate::assessment::ThreatKind::Escape

use nalgebra::{Matrix6, Vector3, Vector6};

use crate::assessment::{
    AssessmentError, AssessmentOptions, MovingObstacleModel, Obstacle, RelativeGeometry, Threat,
    aiming_threat, assess_in_metric, escape_at, relative_state,
};
use crate::ellipsoid::{GeometryError, SafetyEllipsoid, encounter_matrix, quadratic};
use crate::named::{Named, name_traits};
use crate::{OwnshipState, all_finite, all_finite_values};

/// How the obstacle estimate's covariance enters the criticality test (see
/// the [module documentation](self)).
///
/// ```
/// use wellclear_core::uncertainty::UncertaintyMode;
/// assert_eq!("probability".parse(), Ok(UncertaintyMode::Probability));
/// assert_eq!(UncertaintyMode::Inflate.to_string(), "inflate");
/// assert_eq!(UncertaintyMode::default(), UncertaintyMode::None);
/// let e = "gaussian".parse::<UncertaintyMode>().unwrap_err();
/// assert_eq!(
///     e.to_string(),
///     "invalid uncertainty mode \"gaussian\": expected none, inflate or probability"
/// );
/// ```
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum UncertaintyMode {
    /// The paper's test; the covariance is ignored.
    #[default]
    None,
    /// Safe distances enlarged by `k σ` at the closest approach.
    Inflate,
    /// Critical when the probability of entering the volume exceeds a
    /// threshold.
    Probability,
}

impl Named for UncertaintyMode {
    const KIND: &'static str = "uncertainty mode";
    const ALL: &'static [Self] = &[Self::None, Self::Inflate, Self::Probability];

    fn name(self) -> &'static str {
        match self {
            Self::None => "none",
            Self::Inflate => "inflate",
            Self::Probability => "probability",
        }
    }

    fn index(self) -> usize {
        self as usize
    }
}

name_traits!(UncertaintyMode);

/// Options of the uncertainty-aware test.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(
    feature = "serde",
    derive(serde::Serialize, serde::Deserialize),
    serde(deny_unknown_fields, default)
)]
pub struct UncertaintyOptions {
    /// The mode; [`UncertaintyMode::None`] by default.
    pub mode: UncertaintyMode,
    /// `k`: how many standard deviations enlarge the safe distances (the
    /// whole test in `inflate`, the waypoint in `probability`). Finite, in
    /// [0, 10].
    pub confidence_sigmas: f64,
    /// The entry probability above which an obstacle is critical in
    /// `probability` mode. In (0, 1).
    pub probability_threshold: f64,
}

impl UncertaintyOptions {
    /// Default [`Self::confidence_sigmas`]: 2σ.
    pub const DEFAULT_CONFIDENCE_SIGMAS: f64 = 2.0;
    /// Default [`Self::probability_threshold`]: 5 %.
    pub const DEFAULT_PROBABILITY_THRESHOLD: f64 = 0.05;

    /// Checks every field's domain (whatever the mode, so a configuration
    /// error shows before the mode is switched on).
    ///
    /// ```
    /// use wellclear_core::uncertainty::UncertaintyOptions;
    /// let bad = UncertaintyOptions { probability_threshold: 1.0, ..UncertaintyOptions::default() };
    /// assert_eq!(
    ///     bad.validate().unwrap_err().to_string(),
    ///     "probability_threshold must be in (0, 1), got 1"
    /// );
    /// ```
    pub fn validate(&self) -> Result<(), AssessmentError> {
        let k = self.confidence_sigmas;
        if !(k.is_finite() && (0.0..=10.0).contains(&k)) {
            return Err(AssessmentError::InvalidConfidenceSigmas(k));
        }
        let threshold = self.probability_threshold;
        if !(threshold > 0.0 && threshold < 1.0) {
            return Err(AssessmentError::InvalidProbabilityThreshold(threshold));
        }
        Ok(())
    }
}

impl Default for UncertaintyOptions {
    /// Off; 2σ and 5 % when switched on.
    fn default() -> Self {
        Self {
            mode: UncertaintyMode::None,
            confidence_sigmas: Self::DEFAULT_CONFIDENCE_SIGMAS,
            probability_threshold: Self::DEFAULT_PROBABILITY_THRESHOLD,
        }
    }
}

/// The result of [`probability_of_entry`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EntryProbability {
    /// `P(enter)`, in [0, 1].
    pub probability: f64,
    /// `f`: the squared normalized miss distance of the mean relative motion
    /// within the horizon (< 1: the mean motion enters).
    pub miss_squared: f64,
    /// `σ_f`, the first-order standard deviation of `f`.
    pub miss_squared_std: f64,
    /// `t*`, the time of the closest approach within the horizon, s.
    pub time_of_closest_approach_s: f64,
}

/// The probability that the relative motion enters `volume` before
/// `horizon_s`, to first order (the closed form of the
/// [module documentation](self)).
///
/// `relative_position_m` is `p_obs − p_own`, `relative_velocity_mps` is
/// `v_obs − v_own` (not the closing velocity), `covariance` is that of
/// `[position; velocity]` (m², m²/s, m²/s²) and `horizon_s` ≥ 0 (may be
/// infinite). `volume` is used as given (inflate it first to match the
/// assessment).
///
/// ```
/// use nalgebra::{Matrix6, Vector3, Vector6};
/// use wellclear_core::{ellipsoid::SafetyEllipsoid, uncertainty::probability_of_entry};
/// let volume = SafetyEllipsoid::try_new(Vector3::new(300.0, 250.0, 250.0)).unwrap();
/// // 1500 m ahead, closing at 32 m/s, mean miss 250 m to the side: on the surface.
/// let p = Vector3::new(1500.0, 250.0, 0.0);
/// let v = Vector3::new(-32.0, 0.0, 0.0);
/// // 30 m position and 0.5 m/s velocity std on every axis.
/// let covariance = Matrix6::from_diagonal(&Vector6::new(900.0, 900.0, 900.0, 0.25, 0.25, 0.25));
/// let on_surface = probability_of_entry(&p, &v, &covariance, &volume, 60.0).unwrap();
/// assert!((on_surface.time_of_closest_approach_s - 46.875).abs() < 1e-12);
/// assert!((on_surface.miss_squared - 1.0).abs() < 1e-12);
/// assert!((on_surface.probability - 0.5).abs() < 1e-7);
/// // 350 m to the side: f = 1.96 and, with σ_y(t*) = √(900 + 46.875²·0.25) m,
/// // σ_f = 2·√1.96·σ_y/250 ≈ 0.42638, so P ≈ Φ(−0.96/0.42638) ≈ 0.01218.
/// let p = Vector3::new(1500.0, 350.0, 0.0);
/// let wide = probability_of_entry(&p, &v, &covariance, &volume, 60.0).unwrap();
/// assert!((wide.miss_squared_std - 0.426_383).abs() < 1e-6);
/// assert!((wide.probability - 0.012_177).abs() < 1e-6);
/// ```
pub fn probability_of_entry(
    relative_position_m: &Vector3<f64>,
    relative_velocity_mps: &Vector3<f64>,
    covariance: &Matrix6<f64>,
    volume: &SafetyEllipsoid,
    horizon_s: f64,
) -> Result<EntryProbability, AssessmentError> {
    if !(all_finite(relative_position_m) && all_finite(relative_velocity_mps)) {
        return Err(AssessmentError::NonFinite);
    }
    if !(horizon_s >= 0.0) {
        return Err(AssessmentError::InvalidHorizon(horizon_s));
    }
    check_covariance(covariance)?;
    Ok(entry_probability(
        &volume.metric_diagonal_per_m2(),
        relative_position_m,
        relative_velocity_mps,
        covariance,
        horizon_s,
    )?)
}

/// [`probability_of_entry`] on checked inputs, with the metric's diagonal.
fn entry_probability(
    metric: &Vector3<f64>,
    p: &Vector3<f64>,
    v: &Vector3<f64>,
    covariance: &Matrix6<f64>,
    horizon_s: f64,
) -> Result<EntryProbability, GeometryError> {
    let speed_squared = quadratic(metric, v, v);
    let t = if speed_squared > 0.0 {
        (-quadratic(metric, p, v) / speed_squared)
            .max(0.0)
            .min(horizon_s)
    } else {
        0.0
    };
    let miss_m = p + v * t;
    let gradient_position = miss_m.component_mul(metric) * 2.0;
    let gradient = Vector6::new(
        gradient_position.x,
        gradient_position.y,
        gradient_position.z,
        gradient_position.x * t,
        gradient_position.y * t,
        gradient_position.z * t,
    );
    let miss_squared = quadratic(metric, &miss_m, &miss_m);
    // Clamped: an indefinite matrix (rounding) must not give a NaN root.
    let miss_squared_std = gradient.dot(&(covariance * gradient)).max(0.0).sqrt();
    if !all_finite_values([miss_squared, miss_squared_std]) {
        return Err(GeometryError::Overflow);
    }
    let probability = if miss_squared_std > 0.0 {
        standard_normal_cdf((1.0 - miss_squared) / miss_squared_std)
    } else if miss_squared <= 1.0 {
        1.0
    } else {
        0.0
    };
    Ok(EntryProbability {
        probability,
        miss_squared,
        miss_squared_std,
        time_of_closest_approach_s: t,
    })
}

/// The complementary error function `erfc(x) = 1 − erf(x)`, by the
/// Chebyshev fit `erfcc` of Numerical Recipes (Press et al., 2nd ed.,
/// §6.2): relative error below 1.2·10⁻⁷ for every `x`, so tail
/// probabilities keep their digits. NaN gives NaN.
///
/// ```
/// use wellclear_core::uncertainty::erfc;
/// assert!((erfc(1.0) - 0.157_299_207_050_285).abs() < 2e-8);
/// assert!((erfc(0.0) - 1.0).abs() < 1.2e-7);
/// assert!((erfc(-2.0) - 1.995_322_265_018_953).abs() < 1e-7);
/// ```
pub fn erfc(x: f64) -> f64 {
    let z = x.abs();
    let t = 1.0 / (1.0 + 0.5 * z);
    let series = -1.265_512_23
        + t * (1.000_023_68
            + t * (0.374_091_96
                + t * (0.096_784_18
                    + t * (-0.186_288_06
                        + t * (0.278_868_07
                            + t * (-1.135_203_98
                                + t * (1.488_515_87 + t * (-0.822_152_23 + t * 0.170_872_77))))))));
    let tail = t * (-z * z + series).exp();
    if x >= 0.0 { tail } else { 2.0 - tail }
}

/// The standard normal CDF `Φ(x) = ½ erfc(−x/√2)` (by [`erfc`]).
///
/// ```
/// use wellclear_core::uncertainty::standard_normal_cdf;
/// assert!((standard_normal_cdf(0.0) - 0.5).abs() < 1e-7);
/// assert!((standard_normal_cdf(-1.644_853_626_951_472) - 0.05).abs() < 1e-8);
/// ```
pub fn standard_normal_cdf(x: f64) -> f64 {
    0.5 * erfc(-x * std::f64::consts::FRAC_1_SQRT_2)
}

/// Checks the covariance entries (see "Covariance checks" above).
fn check_covariance(covariance: &Matrix6<f64>) -> Result<(), AssessmentError> {
    if !covariance.iter().all(|x| x.is_finite()) {
        return Err(AssessmentError::NonFiniteCovariance);
    }
    for index in 0..6 {
        let value = covariance[(index, index)];
        if value < 0.0 {
            return Err(AssessmentError::NegativeVariance { index, value });
        }
    }
    Ok(())
}

/// The obstacle's covariance, checked, as the motion model sees it: without
/// its velocity rows and columns under [`MovingObstacleModel::Frozen`].
fn model_covariance(
    obstacle: &Obstacle,
    options: &AssessmentOptions,
) -> Result<Matrix6<f64>, AssessmentError> {
    check_covariance(&obstacle.covariance)?;
    let mut covariance = obstacle.covariance;
    if options.moving_obstacles == MovingObstacleModel::Frozen {
        covariance.fixed_view_mut::<3, 6>(3, 0).fill(0.0);
        covariance.fixed_view_mut::<6, 3>(0, 3).fill(0.0);
    }
    Ok(covariance)
}

/// `σᵢ(t)`, the std of the relative position along each axis at `t_s`, m.
fn position_std_m(covariance: &Matrix6<f64>, t_s: f64) -> Vector3<f64> {
    Vector3::from_fn(|i, _| {
        let variance = covariance[(i, i)]
            + t_s * (covariance[(i, i + 3)] + covariance[(i + 3, i)])
            + t_s * t_s * covariance[(i + 3, i + 3)];
        // Clamped: an indefinite matrix (rounding) must not give a NaN root.
        variance.max(0.0).sqrt()
    })
}

/// The [`UncertaintyMode::Inflate`] and [`UncertaintyMode::Probability`]
/// assessments (and `None`, for completeness, though
/// [`crate::assessment::assess_obstacle`] never sends it here). Out of line:
/// the `none` path of every guidance step stays as small as it was.
#[inline(never)]
pub(crate) fn assess_uncertain(
    ownship: &OwnshipState,
    obstacle: &Obstacle,
    time_to_go_destination_s: f64,
    options: &AssessmentOptions,
    metric_scale: f64,
) -> Result<Option<Threat>, AssessmentError> {
    let nominal_metric = options.scaled_metric(&obstacle.safety, metric_scale);
    if options.uncertainty.mode == UncertaintyMode::None {
        return assess_in_metric(
            ownship,
            obstacle,
            time_to_go_destination_s,
            options,
            nominal_metric,
        );
    }
    let (p, v_rel) = relative_state(ownship, obstacle, options);
    if !(all_finite(&p) && all_finite(&v_rel)) || time_to_go_destination_s.is_nan() {
        return Err(AssessmentError::NonFinite);
    }
    let covariance = model_covariance(obstacle, options)?;
    let c = encounter_matrix(&nominal_metric, &p, &v_rel);
    if !all_finite_values([c.c11, c.c12, c.c22]) {
        return Err(GeometryError::Overflow.into());
    }
    // `max`/`min`, not `clamp`: they cannot panic on unvalidated options.
    let closest_approach_s = if c.c22 > 0.0 {
        (c.c12 / c.c22).max(0.0).min(options.t_safe_s)
    } else {
        0.0
    };
    // d + k·0 = d exactly, so a zero covariance gives the nominal metric bit
    // for bit.
    let enlarged = SafetyEllipsoid::try_new(
        obstacle.safety.semi_axes_m()
            + position_std_m(&covariance, closest_approach_s)
                * options.uncertainty.confidence_sigmas,
    )?;
    let enlarged_metric = options.scaled_metric(&enlarged, metric_scale);
    if options.uncertainty.mode == UncertaintyMode::Inflate {
        return assess_in_metric(
            ownship,
            obstacle,
            time_to_go_destination_s,
            options,
            enlarged_metric,
        );
    }

    let nominal = RelativeGeometry {
        metric: nominal_metric,
        relative_position_m: p,
        closing_velocity_mps: v_rel,
        c,
    };
    assess_by_probability(
        ownship,
        obstacle,
        &nominal,
        enlarged_metric,
        &covariance,
        time_to_go_destination_s,
        options,
    )
}

/// The [`UncertaintyMode::Probability`] decision of [`assess_uncertain`]:
/// `nominal` is the relative geometry in the paper's metric, `enlarged_metric`
/// the metric of the volume enlarged by the position's spread at the
/// closest approach, whose aiming point or escape is steered to. Inlined
/// into its one caller, as it was part of it.
#[inline(always)]
fn assess_by_probability(
    ownship: &OwnshipState,
    obstacle: &Obstacle,
    nominal: &RelativeGeometry,
    enlarged_metric: Vector3<f64>,
    covariance: &Matrix6<f64>,
    time_to_go_destination_s: f64,
    options: &AssessmentOptions,
) -> Result<Option<Threat>, AssessmentError> {
    let (p, v_rel, c) = (
        nominal.relative_position_m,
        nominal.closing_velocity_mps,
        nominal.c,
    );
    let nominal_metric = nominal.metric;
    let enlarged_geometry = RelativeGeometry {
        metric: enlarged_metric,
        relative_position_m: p,
        closing_velocity_mps: v_rel,
        c: encounter_matrix(&enlarged_metric, &p, &v_rel),
    };
    if c.c11 <= 1.0 {
        // Inside the volume: entered with probability 1; the paper's escape
        // rule, out of the enlarged volume.
        let time_to_go_s = if c.c22 > 0.0 {
            (c.c12 / c.c22).max(0.0)
        } else {
            0.0
        };
        return Ok(options
            .is_within_horizon(time_to_go_s, time_to_go_destination_s)
            .then(|| escape_at(ownship, obstacle, &enlarged_geometry, time_to_go_s, options)));
    }
    if !(c.c12 > 0.0) {
        return Ok(None);
    }
    let time_to_go_s = c.c12 / c.c22;
    if !options.is_within_horizon(time_to_go_s, time_to_go_destination_s) {
        return Ok(None);
    }
    let horizon_s = options.t_safe_s.min(time_to_go_destination_s);
    let entry = entry_probability(&nominal_metric, &p, &(-v_rel), covariance, horizon_s)?;
    let critical = if entry.miss_squared_std > 0.0 {
        entry.probability > options.uncertainty.probability_threshold
    } else {
        // No spread: the paper's cone inequality itself (the same decision as
        // `f ≤ 1`, without its rounding), so a zero covariance is `none`.
        c.c12 * c.c12 >= c.c22 * (c.c11 - 1.0)
    };
    if !critical {
        return Ok(None);
    }
    if enlarged_geometry.c.c11 <= 1.0 {
        return Ok(Some(escape_at(
            ownship,
            obstacle,
            &enlarged_geometry,
            time_to_go_s,
            options,
        )));
    }
    aiming_threat(ownship, obstacle, &enlarged_geometry, time_to_go_s, options)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::assessment::{AvoidanceShape, ObstacleId, ThreatKind, assess_obstacle};
    use approx::assert_relative_eq;
    use nalgebra::Point3;
    use proptest::prelude::*;

    const SAFE: [f64; 3] = [300.0, 250.0, 250.0];

    fn obstacle(position: [f64; 3], velocity: [f64; 3], covariance: Matrix6<f64>) -> Obstacle {
        Obstacle {
            covariance,
            ..Obstacle::exact(
                ObstacleId(3),
                Point3::from(position),
                Vector3::from(velocity),
                SafetyEllipsoid::try_new(Vector3::from(SAFE)).unwrap(),
            )
        }
    }

    fn own() -> OwnshipState {
        OwnshipState::new(Point3::origin(), Vector3::new(32.0, 0.0, 0.0))
    }

    /// Independent position std `position_m` and velocity std `velocity_mps`
    /// on every axis.
    fn diagonal(position_m: f64, velocity_mps: f64) -> Matrix6<f64> {
        let (a, b) = (position_m * position_m, velocity_mps * velocity_mps);
        Matrix6::from_diagonal(&Vector6::new(a, a, a, b, b, b))
    }

    fn with_mode(mode: UncertaintyMode) -> AssessmentOptions {
        AssessmentOptions {
            uncertainty: UncertaintyOptions {
                mode,
                ..UncertaintyOptions::default()
            },
            ..AssessmentOptions::default()
        }
    }

    fn volume(inflation: f64) -> SafetyEllipsoid {
        SafetyEllipsoid::try_new(Vector3::from(SAFE))
            .unwrap()
            .inflated(inflation)
            .unwrap()
    }

    #[test]
    fn modes_have_one_name_each() {
        crate::named::tests::check_names::<UncertaintyMode>();
        assert_eq!(
            AssessmentOptions::default().uncertainty.mode,
            UncertaintyMode::None
        );
    }

    #[test]
    fn erfc_and_cdf_match_reference_values() {
        // erfc to 16 digits (Abramowitz & Stegun; mpmath).
        let reference = [
            (0.0, 1.0),
            (0.1, 0.887_537_083_981_715),
            (0.5, 0.479_500_122_186_953_5),
            (1.0, 0.157_299_207_050_285_1),
            (2.0, 0.004_677_734_981_047_266),
            (3.0, 2.209_049_699_858_544e-5),
            (5.0, 1.537_459_794_428_035e-12),
            (-1.0, 1.842_700_792_949_715),
            (-3.0, 1.999_977_909_503_001),
        ];
        for (x, expected) in reference {
            assert_relative_eq!(erfc(x), expected, max_relative = 1.2e-7);
        }
        let quantiles = [
            (0.0, 0.5),
            (1.0, 0.841_344_746_068_542_9),
            (-1.0, 0.158_655_253_931_457_1),
            (1.959_963_984_540_054, 0.975),
            (-1.644_853_626_951_472, 0.05),
            (-3.090_232_306_167_813, 0.001),
            (4.0, 0.999_968_328_758_166_9),
        ];
        for (x, expected) in quantiles {
            assert_relative_eq!(standard_normal_cdf(x), expected, max_relative = 1.2e-7);
        }
        assert_eq!(standard_normal_cdf(f64::INFINITY), 1.0);
        assert_eq!(standard_normal_cdf(f64::NEG_INFINITY), 0.0);
        assert!(erfc(f64::NAN).is_nan());
    }

    #[test]
    fn validation_of_the_options() {
        let check = |confidence_sigmas, probability_threshold| {
            AssessmentOptions {
                uncertainty: UncertaintyOptions {
                    mode: UncertaintyMode::Probability,
                    confidence_sigmas,
                    probability_threshold,
                },
                ..AssessmentOptions::default()
            }
            .validate()
            .map_err(|e| e.to_string())
        };
        assert_eq!(check(2.0, 0.05), Ok(()));
        assert_eq!(check(0.0, 1e-9), Ok(()));
        assert_eq!(check(10.0, 0.999), Ok(()));
        for k in [-0.1, 10.5, f64::NAN, f64::INFINITY] {
            assert_eq!(
                check(k, 0.05),
                Err(format!(
                    "confidence_sigmas must be finite and in [0, 10], got {k}"
                ))
            );
        }
        for threshold in [0.0, 1.0, -0.5, f64::NAN] {
            assert_eq!(
                check(2.0, threshold),
                Err(format!(
                    "probability_threshold must be in (0, 1), got {threshold}"
                ))
            );
        }
        // Checked whatever the mode.
        let off = UncertaintyOptions {
            confidence_sigmas: -1.0,
            ..UncertaintyOptions::default()
        };
        assert_eq!(
            off.validate(),
            Err(AssessmentError::InvalidConfidenceSigmas(-1.0))
        );
    }

    #[test]
    fn bad_covariances_are_errors_except_in_none_mode() {
        let mut nan = diagonal(10.0, 1.0);
        nan[(2, 4)] = f64::NAN;
        let mut negative = diagonal(10.0, 1.0);
        negative[(4, 4)] = -1e-3;
        let o = |covariance| obstacle([1500.0, 100.0, 0.0], [0.0; 3], covariance);
        for mode in [UncertaintyMode::Inflate, UncertaintyMode::Probability] {
            let options = with_mode(mode);
            assert_eq!(
                assess_obstacle(&own(), &o(nan), 100.0, &options),
                Err(AssessmentError::NonFiniteCovariance)
            );
            let e = assess_obstacle(&own(), &o(negative), 100.0, &options).unwrap_err();
            assert_eq!(
                e,
                AssessmentError::NegativeVariance {
                    index: 4,
                    value: -1e-3
                }
            );
            assert_eq!(
                e.to_string(),
                "negative variance -0.001 at index 4 of the obstacle covariance"
            );
            // Non-finite states are still `NonFinite`.
            let mut bad = o(diagonal(10.0, 1.0));
            bad.position_ned_m.y = f64::INFINITY;
            assert_eq!(
                assess_obstacle(&own(), &bad, 100.0, &options),
                Err(AssessmentError::NonFinite)
            );
        }
        // `none` does not read the covariance.
        let none = AssessmentOptions::default();
        assert_eq!(
            assess_obstacle(&own(), &o(nan), 100.0, &none),
            assess_obstacle(&own(), &o(Matrix6::zeros()), 100.0, &none)
        );
        // An indefinite matrix with valid variances is clamped, not an error,
        // and nothing non-finite comes out.
        let mut indefinite = diagonal(10.0, 1.0);
        indefinite[(1, 4)] = -500.0;
        indefinite[(4, 1)] = -500.0;
        for mode in [UncertaintyMode::Inflate, UncertaintyMode::Probability] {
            let threat = assess_obstacle(&own(), &o(indefinite), 100.0, &with_mode(mode))
                .unwrap()
                .unwrap();
            assert!(crate::all_finite(&threat.waypoint.position_ned_m.coords));
        }
        assert!(matches!(
            probability_of_entry(
                &Vector3::x(),
                &Vector3::zeros(),
                &Matrix6::zeros(),
                &volume(0.0),
                -1.0
            ),
            Err(AssessmentError::InvalidHorizon(_))
        ));
    }

    #[test]
    fn inflate_makes_a_near_miss_critical_when_sigma_is_large() {
        // Nominal miss 270 m to the side of a 252.5 m (inflated) semi-axis:
        // just outside.
        let position = [1500.0, 270.0, 0.0];
        let options = with_mode(UncertaintyMode::Inflate);
        let exact = obstacle(position, [0.0; 3], Matrix6::zeros());
        assert!(
            assess_obstacle(&own(), &exact, 100.0, &options)
                .unwrap()
                .is_none()
        );
        // 5 m std: 2σ = 10 m, still outside (252.5 + 10.1 < 270).
        let small = obstacle(position, [0.0; 3], diagonal(5.0, 0.0));
        assert!(
            assess_obstacle(&own(), &small, 100.0, &options)
                .unwrap()
                .is_none()
        );
        // 20 m std: 2σ = 40 m, now inside the cone.
        let large = obstacle(position, [0.0; 3], diagonal(20.0, 0.0));
        let threat = assess_obstacle(&own(), &large, 100.0, &options)
            .unwrap()
            .unwrap();
        // The aiming point is on the enlarged (then 1 %-inflated) volume.
        let enlarged = SafetyEllipsoid::try_new(Vector3::from(SAFE) + Vector3::repeat(40.0))
            .unwrap()
            .inflated(0.01)
            .unwrap();
        let q = threat.waypoint.position_ned_m - large.position_ned_m;
        assert_relative_eq!(enlarged.normalized_distance(&q), 1.0, max_relative = 1e-9);
        assert!(matches!(threat.kind, ThreatKind::AimingPoint { .. }));
        // A larger k is a larger margin.
        let k1 = AssessmentOptions {
            uncertainty: UncertaintyOptions {
                confidence_sigmas: 0.5,
                ..options.uncertainty
            },
            ..options
        };
        assert!(
            assess_obstacle(&own(), &large, 100.0, &k1)
                .unwrap()
                .is_none()
        );
    }

    #[test]
    fn inflate_sigma_grows_with_the_time_to_go_through_the_velocity_variance() {
        let covariance = diagonal(5.0, 1.0);
        for t in [0.0, 10.0, 30.0, 60.0] {
            let sigma = position_std_m(&covariance, t);
            assert_relative_eq!(sigma.y, (25.0 + t * t).sqrt(), max_relative = 1e-15);
        }
        // Correlated position and velocity: 2 t P_pv enters.
        let mut correlated = covariance;
        correlated[(1, 4)] = 2.0;
        correlated[(4, 1)] = 2.0;
        assert_relative_eq!(
            position_std_m(&correlated, 10.0).y,
            (25.0 + 40.0 + 100.0f64).sqrt(),
            max_relative = 1e-15
        );
        // The same 1 m/s velocity std: critical when the encounter is 46.9 s
        // away (2σ ≈ 94 m), not when it is 10 s away (2σ ≈ 22 m).
        let options = with_mode(UncertaintyMode::Inflate);
        let far = obstacle([1500.0, 300.0, 0.0], [0.0; 3], covariance);
        assert!(
            assess_obstacle(&own(), &far, 100.0, &options)
                .unwrap()
                .is_some()
        );
        let near = obstacle([320.0, 300.0, 0.0], [0.0; 3], covariance);
        assert!(
            assess_obstacle(&own(), &near, 100.0, &options)
                .unwrap()
                .is_none()
        );
        assert!(
            assess_obstacle(&own(), &near, 100.0, &AssessmentOptions::default())
                .unwrap()
                .is_none()
        );
    }

    #[test]
    fn probability_on_the_boundary_centre_and_with_distance() {
        let covariance = diagonal(30.0, 0.5);
        let v = Vector3::new(-32.0, 0.0, 0.0);
        let at = |y: f64| {
            probability_of_entry(
                &Vector3::new(1500.0, y, 0.0),
                &v,
                &covariance,
                &volume(0.0),
                60.0,
            )
            .unwrap()
        };
        let boundary = at(250.0);
        assert_eq!(boundary.miss_squared, 1.0);
        assert_relative_eq!(boundary.probability, 0.5, max_relative = 1e-7);
        // Dead centre: f = 0, and to first order nothing can miss.
        let centre = at(0.0);
        assert_eq!((centre.miss_squared, centre.probability), (0.0, 1.0));
        assert!(at(10.0).probability > 0.999_999);
        // Saturated at 1 well inside, then strictly falling.
        assert!(at(50.0).probability >= at(150.0).probability);
        let mut previous = 1.0;
        for y in [150.0, 200.0, 250.0, 300.0, 400.0, 500.0] {
            let p = at(y).probability;
            assert!(p < previous, "{y}: {p} ≥ {previous}");
            previous = p;
        }
        assert!(previous < 1e-6);
        // Receding: the closest approach is now.
        let behind = probability_of_entry(
            &Vector3::new(-1500.0, 0.0, 0.0),
            &v,
            &covariance,
            &volume(0.0),
            60.0,
        )
        .unwrap();
        assert_eq!(behind.time_of_closest_approach_s, 0.0);
        assert!(behind.probability < 1e-12);
        // The horizon clamps t*: 3000 m ahead, 93.75 s away, seen at 60 s.
        let far = probability_of_entry(
            &Vector3::new(3000.0, 0.0, 0.0),
            &v,
            &covariance,
            &volume(0.0),
            60.0,
        )
        .unwrap();
        assert_eq!(far.time_of_closest_approach_s, 60.0);
        assert_relative_eq!(
            far.miss_squared,
            (1080.0f64 / 300.0).powi(2),
            max_relative = 1e-12
        );
    }

    #[test]
    fn probability_grows_with_sigma_for_a_miss_outside() {
        let p = Vector3::new(1500.0, 320.0, 40.0);
        let v = Vector3::new(-32.0, 1.0, 0.0);
        let mut previous = 0.0;
        for sigma in [10.0, 20.0, 40.0, 80.0, 160.0] {
            let entry =
                probability_of_entry(&p, &v, &diagonal(sigma, sigma / 40.0), &volume(0.01), 60.0)
                    .unwrap();
            assert!(entry.miss_squared > 1.0);
            assert!(entry.probability > previous, "{sigma}");
            previous = entry.probability;
        }
        // Inside the mean path it falls with sigma instead.
        let hit = Vector3::new(1500.0, 150.0, 0.0);
        let low =
            probability_of_entry(&hit, &v, &diagonal(10.0, 0.1), &volume(0.01), 60.0).unwrap();
        let high =
            probability_of_entry(&hit, &v, &diagonal(80.0, 1.0), &volume(0.01), 60.0).unwrap();
        assert!(low.probability > high.probability);
    }

    /// SplitMix64: a dependency-free generator for the Monte Carlo check.
    struct SplitMix(u64);

    impl SplitMix {
        fn uniform(&mut self) -> f64 {
            self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
            let mut z = self.0;
            z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
            z ^= z >> 31;
            ((z >> 11) as f64 + 0.5) / (1u64 << 53) as f64
        }

        /// Box–Muller.
        fn normal(&mut self) -> f64 {
            let (u, w) = (self.uniform(), self.uniform());
            (-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * w).cos()
        }
    }

    /// Whether `p + t v` meets `metric`'s volume for some t in [0, horizon]:
    /// a convex quadratic is least at its clamped minimiser.
    fn enters(metric: &Vector3<f64>, p: &Vector3<f64>, v: &Vector3<f64>, horizon_s: f64) -> bool {
        let vv = quadratic(metric, v, v);
        let t = if vv > 0.0 {
            (-quadratic(metric, p, v) / vv).clamp(0.0, horizon_s)
        } else {
            0.0
        };
        let m = p + v * t;
        quadratic(metric, &m, &m) <= 1.0
    }

    #[test]
    fn probability_matches_monte_carlo() {
        // Moderate uncertainty (σ at closest approach 20–45 m against a
        // 250 m volume): the first-order form ignores the curvature of f,
        // whose bias is about σ²/d² ≈ 0.01–0.03 in f; with 20 000 samples
        // the Monte Carlo std is ≤ 0.0035. Hence the 0.03 tolerance.
        let mut correlated = diagonal(20.0, 0.4);
        correlated[(1, 4)] = 3.0;
        correlated[(4, 1)] = 3.0;
        correlated[(0, 1)] = 100.0;
        correlated[(1, 0)] = 100.0;
        let cases = [
            // (position, relative velocity, covariance)
            ([1500.0, 250.0, 0.0], [-32.0, 0.0, 0.0], diagonal(25.0, 0.3)),
            (
                [1500.0, 290.0, 30.0],
                [-32.0, 0.0, 0.0],
                diagonal(20.0, 0.5),
            ),
            ([1500.0, 200.0, 0.0], [-32.0, 0.0, 0.0], diagonal(15.0, 0.5)),
            ([1200.0, 150.0, -240.0], [-40.0, 3.0, 0.0], correlated),
            (
                [2500.0, -100.0, 0.0],
                [-60.0, -4.0, 0.0],
                diagonal(20.0, 0.6),
            ),
        ];
        let safety = volume(0.01);
        let metric = safety.metric_diagonal_per_m2();
        let mut rng = SplitMix(0x5EED);
        for (position, velocity, covariance) in cases {
            let (p, v) = (Vector3::from(position), Vector3::from(velocity));
            let closed = probability_of_entry(&p, &v, &covariance, &safety, 60.0).unwrap();
            let l = covariance.cholesky().unwrap().l();
            let samples = 20_000;
            let mut hits = 0;
            for _ in 0..samples {
                let z = Vector6::from_fn(|_, _| rng.normal());
                let d = l * z;
                let ps = p + d.fixed_rows::<3>(0);
                let vs = v + d.fixed_rows::<3>(3);
                hits += usize::from(enters(&metric, &ps, &vs, 60.0));
            }
            let monte_carlo = hits as f64 / samples as f64;
            assert!(
                (closed.probability - monte_carlo).abs() < 0.03,
                "{position:?}: closed form {} vs Monte Carlo {monte_carlo}",
                closed.probability
            );
        }
    }

    #[test]
    fn probability_mode_acts_on_the_threshold_and_clears_the_enlarged_volume() {
        // Mean miss 270 m against 252.5 m; 20 m position std.
        let o = obstacle([1500.0, 270.0, 0.0], [0.0; 3], diagonal(20.0, 0.0));
        let options = with_mode(UncertaintyMode::Probability);
        let (p, v) = (
            o.position_ned_m - own().position_ned_m,
            o.velocity_ned_mps - own().velocity_ned_mps,
        );
        let entry = probability_of_entry(&p, &v, &o.covariance, &volume(0.01), 60.0).unwrap();
        assert!(
            entry.probability > 0.05 && entry.probability < 0.5,
            "{entry:?}"
        );
        let threat = assess_obstacle(&own(), &o, 100.0, &options)
            .unwrap()
            .unwrap();
        // The nominal time to go, and a waypoint on the 2σ-enlarged volume.
        assert_relative_eq!(threat.time_to_go_s, 1500.0 / 32.0, max_relative = 1e-12);
        let enlarged = SafetyEllipsoid::try_new(Vector3::from(SAFE) + Vector3::repeat(40.0))
            .unwrap()
            .inflated(0.01)
            .unwrap();
        let q = threat.waypoint.position_ned_m - o.position_ned_m;
        assert_relative_eq!(enlarged.normalized_distance(&q), 1.0, max_relative = 1e-9);
        // The path to it turns away from the obstacle (the near side is -y).
        assert!(threat.waypoint.position_ned_m.y < 0.0);
        // Above the threshold it is not critical.
        let strict = AssessmentOptions {
            uncertainty: UncertaintyOptions {
                probability_threshold: 0.5,
                ..options.uncertainty
            },
            ..options
        };
        assert!(
            assess_obstacle(&own(), &o, 100.0, &strict)
                .unwrap()
                .is_none()
        );
        // Beyond the destination it is not critical, whatever the probability.
        assert!(
            assess_obstacle(&own(), &o, 30.0, &options)
                .unwrap()
                .is_none()
        );
        // Inside the enlarged volume but outside the nominal one: escape.
        let close = obstacle([0.0, 270.0, 0.0], [0.0; 3], diagonal(20.0, 0.0));
        let escape = assess_obstacle(&own(), &close, 100.0, &options);
        assert!(
            matches!(escape, Ok(None)),
            "receding at the beam: {escape:?}"
        );
        let ahead = obstacle([100.0, 270.0, 0.0], [0.0; 3], diagonal(20.0, 0.0));
        let threat = assess_obstacle(&own(), &ahead, 100.0, &options)
            .unwrap()
            .unwrap();
        assert_eq!(threat.kind, ThreatKind::Escape);
    }

    #[test]
    fn frozen_model_ignores_the_velocity_covariance() {
        let o = obstacle([1500.0, 300.0, 0.0], [0.0; 3], diagonal(0.0, 2.0));
        for mode in [UncertaintyMode::Inflate, UncertaintyMode::Probability] {
            let relative = with_mode(mode);
            assert!(
                assess_obstacle(&own(), &o, 100.0, &relative)
                    .unwrap()
                    .is_some()
            );
            let frozen = AssessmentOptions {
                moving_obstacles: MovingObstacleModel::Frozen,
                ..relative
            };
            assert!(
                assess_obstacle(&own(), &o, 100.0, &frozen)
                    .unwrap()
                    .is_none()
            );
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(3000))]

        /// A zero covariance gives exactly the `none` result in every mode,
        /// and `none` ignores the covariance.
        #[test]
        fn zero_covariance_is_none_in_every_mode(
            own_p in prop::array::uniform3(-5e3f64..5e3),
            own_v in prop::array::uniform3(-50f64..50.0),
            obs_p in prop::array::uniform3(-5e3f64..5e3),
            obs_v in prop::array::uniform3(-50f64..50.0),
            safe in prop::array::uniform3(10f64..1000.0),
            sigmas in prop::array::uniform6(0f64..100.0),
            to_destination_s in 1f64..300.0,
            sphere in any::<bool>(),
            frozen in any::<bool>(),
            k in 0f64..10.0,
            threshold in 0.001f64..0.999,
        ) {
            let exact = Obstacle::exact(
                ObstacleId(1),
                Point3::from(obs_p),
                Vector3::from(obs_v),
                SafetyEllipsoid::try_new(Vector3::from(safe)).unwrap(),
            );
            let noisy = Obstacle {
                covariance: Matrix6::from_diagonal(&Vector6::from(sigmas).map(|s| s * s)),
                ..exact
            };
            let s = OwnshipState::new(Point3::from(own_p), Vector3::from(own_v));
            let base = AssessmentOptions {
                shape: if sphere { AvoidanceShape::Sphere } else { AvoidanceShape::Ellipsoid },
                moving_obstacles: if frozen {
                    MovingObstacleModel::Frozen
                } else {
                    MovingObstacleModel::Relative
                },
                ..AssessmentOptions::default()
            };
            let none = assess_obstacle(&s, &exact, to_destination_s, &base);
            prop_assert_eq!(assess_obstacle(&s, &noisy, to_destination_s, &base), none);
            // The out-of-line path in `none` mode agrees too.
            prop_assert_eq!(
                assess_uncertain(&s, &exact, to_destination_s, &base, base.metric_scale()),
                none
            );
            for mode in [UncertaintyMode::Inflate, UncertaintyMode::Probability] {
                let options = AssessmentOptions {
                    uncertainty: UncertaintyOptions {
                        mode,
                        confidence_sigmas: k,
                        probability_threshold: threshold,
                    },
                    ..base
                };
                prop_assert_eq!(assess_obstacle(&s, &exact, to_destination_s, &options), none);
            }
        }

        /// Whatever the (valid) covariance, the modes give finite results,
        /// and inflate's aiming points lie outside the nominal volume.
        #[test]
        fn uncertain_modes_give_finite_results(
            obs_p in prop::array::uniform3(-5e3f64..5e3),
            obs_v in prop::array::uniform3(-50f64..50.0),
            sigmas in prop::array::uniform6(0f64..300.0),
            correlation in -1f64..1.0,
            probability in any::<bool>(),
        ) {
            let mut covariance = Matrix6::from_diagonal(&Vector6::from(sigmas).map(|s| s * s));
            for i in 0..3 {
                let c = correlation * sigmas[i] * sigmas[i + 3];
                covariance[(i, i + 3)] = c;
                covariance[(i + 3, i)] = c;
            }
            let o = obstacle(obs_p, obs_v, covariance);
            let mode = if probability { UncertaintyMode::Probability } else { UncertaintyMode::Inflate };
            if let Some(t) = assess_obstacle(&own(), &o, 200.0, &with_mode(mode)).unwrap() {
                prop_assert!(t.time_to_go_s.is_finite() && t.time_to_go_s >= 0.0);
                prop_assert!(crate::all_finite(&t.waypoint.position_ned_m.coords));
                let q = t.waypoint.position_ned_m - o.position_ned_m;
                prop_assert!(volume(0.01).normalized_distance(&q) >= 1.0 - 1e-9);
            }
        }
    }
}
