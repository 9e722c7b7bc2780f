//! Obstacle criticality and aiming-point selection (paper §3.1–3.2).
//!
//! An obstacle is *critical* when all three conditions of §3.1 hold:
//! 1. the closing velocity `v_rel = v_own − v_obs` points inside the
//!    collision cone of its (inflated) safety ellipsoid;
//! 2. its time to go is below `t_safe`;
//! 3. its time to go is below the time to go to the destination.
//!
//! The time to go to an obstacle is the time of closest approach of the
//! straight relative path in the ellipsoid metric, `C₁₂/C₂₂` (Eq. 26), with the
//! closing velocity `v_own − v_obs`: for a head-on intruder this is the
//! closing-speed time, not the ownship-speed time of Eq. 23 (see
//! [`MovingObstacleModel`]).

use nalgebra::{Matrix6, Point3, Vector3};

use crate::ellipsoid::{
    AimingPoints, EncounterMatrix, GeometryError, SafetyEllipsoid, aiming_points_from_encounter,
    aiming_points_in_plane, encounter_matrix,
};
use crate::named::{Named, name_traits};
use crate::uncertainty::{UncertaintyMode, UncertaintyOptions};
use crate::{OwnshipState, Waypoint, all_finite};

/// Shape of the avoidance volume built from an obstacle's safe distances.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum AvoidanceShape {
    /// The safety ellipsoid of §3.2 (`d_x`, `d_y`, `d_z` as given).
    #[default]
    Ellipsoid,
    /// The collision cone's sphere of §3.1, radius = the largest safe distance.
    Sphere,
}

impl Named for AvoidanceShape {
    const KIND: &'static str = "avoidance shape";
    const ALL: &'static [Self] = &[Self::Ellipsoid, Self::Sphere];

    fn name(self) -> &'static str {
        match self {
            Self::Ellipsoid => "ellipsoid",
            Self::Sphere => "sphere",
        }
    }

    fn index(self) -> usize {
        self as usize
    }
}

name_traits!(AvoidanceShape);

/// How a moving obstacle enters the assessment.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum MovingObstacleModel {
    /// Relative motion: closing velocity `v_rel = v_own − v_obs`, time to go
    /// from the closing speed, and the aiming point moves with the obstacle.
    #[default]
    Relative,
    /// The paper's literal simplification (end of §3.2): at each step the
    /// obstacle is frozen where it is, so `v_rel = v_own`, the time to go uses
    /// the ownship's own speed and the aiming point is fixed in space.
    Frozen,
    /// The mixed reading the paper's text also allows: the relative motion
    /// in the criticality test and in Eq. 28 (as [`Self::Relative`]), but
    /// the aiming point treated as fixed by the guidance (recomputed every
    /// step from the obstacle's new position), so Eq. 23 takes the time to
    /// go from the ownship's own forward speed.
    Mixed,
}

impl Named for MovingObstacleModel {
    const KIND: &'static str = "moving-obstacle model";
    const ALL: &'static [Self] = &[Self::Relative, Self::Frozen, Self::Mixed];

    fn name(self) -> &'static str {
        match self {
            Self::Relative => "relative",
            Self::Frozen => "frozen",
            Self::Mixed => "mixed",
        }
    }

    fn index(self) -> usize {
        self as usize
    }
}

name_traits!(MovingObstacleModel);

/// Which time ranks and times an obstacle: compared with `t_safe` and the
/// destination's time to go (conditions 2 and 3 of §3.1), and the least
/// wins.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum ThreatTime {
    /// The paper's: the time of closest approach in the volume's metric,
    /// `C₁₂/C₂₂` (Eq. 26). A slowly closing intruder (one overtaking from
    /// behind at a few m/s) reaches this time only once it is deep inside
    /// the volume.
    #[default]
    ClosestApproach,
    /// The time the straight relative path enters the volume, the first
    /// root of `C₁₁ − 2 C₁₂ t + C₂₂ t² = 1`: `(C₁₂ − √(C₁₂² − C₂₂ (C₁₁ − 1)))/C₂₂`
    /// (never later than the closest approach). A slow intruder becomes
    /// critical `t_safe` before it would enter, not before it would be
    /// abeam.
    Entry,
}

impl Named for ThreatTime {
    const KIND: &'static str = "threat time";
    const ALL: &'static [Self] = &[Self::ClosestApproach, Self::Entry];

    fn name(self) -> &'static str {
        match self {
            Self::ClosestApproach => "closest-approach",
            Self::Entry => "entry",
        }
    }

    fn index(self) -> usize {
        self as usize
    }
}

name_traits!(ThreatTime);

/// How the horizon `t_safe` of condition 2 of §3.1 is set.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum SafeTime {
    /// The paper's: the constant [`AssessmentOptions::t_safe_s`] (60 s,
    /// §4.1) for every obstacle and vehicle.
    #[default]
    Constant,
    /// Derived from the maneuver the vehicle needs: an obstacle in the
    /// collision cone becomes critical once its time to go falls below
    /// `safe_time_factor · (τ + √(2 s / a))`, the time a vehicle of lateral
    /// acceleration `a` and response time `τ` ([`LateralLimits`]) needs to
    /// move its relative path by `s` sideways, with the factor to spare.
    /// `s = (1 − m) d` is the shift that takes the relative path out of the
    /// avoided volume: `m` the normalized miss distance, `d` the volume's
    /// semi-axis across the path (horizontal). Never beyond `t_safe_s`; the
    /// constant for a vehicle without limits (the double integrator), for
    /// an ownship already inside the volume, and for the hold of
    /// [`Switching::Hysteresis`](crate::planner::Switching::Hysteresis).
    /// With an uncertainty mode the volume is the enlarged one, so under
    /// `probability` a path already clear of it is due only within the
    /// factor times `τ`.
    Maneuver,
}

impl Named for SafeTime {
    const KIND: &'static str = "safe time";
    const ALL: &'static [Self] = &[Self::Constant, Self::Maneuver];

    fn name(self) -> &'static str {
        match self {
            Self::Constant => "constant",
            Self::Maneuver => "maneuver",
        }
    }

    fn index(self) -> usize {
        self as usize
    }
}

name_traits!(SafeTime);

/// What [`SafeTime::Maneuver`] knows of the vehicle: how hard and how soon
/// it can accelerate across its path.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LateralLimits {
    /// Largest horizontal acceleration across the path, m/s² (a
    /// fixed-wing's `g tan(max_bank)`), finite and > 0.
    pub max_acceleration_mps2: f64,
    /// Time constant of its response, s, finite and ≥ 0.
    pub response_time_s: f64,
}

/// Largest accepted [`AssessmentOptions::safe_time_factor`].
pub const MAX_SAFE_TIME_FACTOR: f64 = 10.0;

/// Default of [`AssessmentOptions::safe_time_factor`] (README, "Avoidance
/// under limits").
pub const DEFAULT_SAFE_TIME_FACTOR: f64 = 8.0;

/// Errors of the assessment.
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
pub enum AssessmentError {
    /// `t_safe` must be finite and > 0.
    #[error("t_safe must be finite and > 0, got {0} s")]
    InvalidSafeTime(f64),
    /// The inflation fraction must be in [0, 1).
    #[error("inflation must be in [0, 1), got {0}")]
    InvalidInflation(f64),
    /// The escape lead time must be finite and > 0.
    #[error("escape lead time must be finite and > 0, got {0} s")]
    InvalidEscapeLeadTime(f64),
    /// The safe-time factor must be in [1, [`MAX_SAFE_TIME_FACTOR`]].
    #[error("safe_time_factor must be in [1, 10], got {0}")]
    InvalidSafeTimeFactor(f64),
    /// A lateral limit of [`SafeTime::Maneuver`] is out of its domain.
    #[error("lateral limit {name} must be finite and {domain}, got {value}")]
    InvalidLateralLimit {
        /// Which limit.
        name: &'static str,
        /// Its domain.
        domain: &'static str,
        /// The value given.
        value: f64,
    },
    /// The release margin must be in [0, [`MAX_RELEASE_MARGIN`]].
    #[error("release_margin must be in [0, 10], got {0}")]
    InvalidReleaseMargin(f64),
    /// The ownship or obstacle state holds a NaN or an infinity.
    #[error("non-finite ownship or obstacle state")]
    NonFinite,
    /// [`UncertaintyOptions::confidence_sigmas`] must be finite and in
    /// [0, 10].
    #[error("confidence_sigmas must be finite and in [0, 10], got {0}")]
    InvalidConfidenceSigmas(f64),
    /// [`UncertaintyOptions::probability_threshold`] must be in (0, 1).
    #[error("probability_threshold must be in (0, 1), got {0}")]
    InvalidProbabilityThreshold(f64),
    /// The obstacle's covariance holds a NaN or an infinity (only checked
    /// by the modes that read it).
    #[error("non-finite obstacle covariance")]
    NonFiniteCovariance,
    /// The horizon of [`crate::uncertainty::probability_of_entry`] must be
    /// ≥ 0 (it may be infinite).
    #[error("horizon must be >= 0, got {0} s")]
    InvalidHorizon(f64),
    /// A variance (diagonal entry) of the obstacle's covariance is negative
    /// (only checked by the modes that read it).
    #[error("negative variance {value} at index {index} of the obstacle covariance")]
    NegativeVariance {
        /// Index on the diagonal, 0–2 position, 3–5 velocity.
        index: usize,
        /// The variance, m² or m²/s².
        value: f64,
    },
    /// A geometric step could not be answered.
    #[error(transparent)]
    Geometry(#[from] GeometryError),
}

/// Options of the criticality test.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AssessmentOptions {
    /// `t_safe`, s: an obstacle further away in time is not critical
    /// (condition 2 of §3.1). Finite and > 0.
    pub t_safe_s: f64,
    /// Fraction by which `d_safe` is overestimated (§3.2 recommends 1–2 %),
    /// in [0, 1).
    pub inflation: f64,
    /// Ellipsoid or sphere.
    pub shape: AvoidanceShape,
    /// How moving obstacles enter the test.
    pub moving_obstacles: MovingObstacleModel,
    /// Lead time of the escape waypoint used when the ownship is already
    /// inside the inflated volume ([`ThreatKind::Escape`]), s. Finite and > 0.
    pub escape_lead_time_s: f64,
    /// Whether and how the obstacle's covariance enters the test
    /// ([`crate::uncertainty`]); off by default.
    pub uncertainty: UncertaintyOptions,
    /// Which time of the encounter is compared with `t_safe` and ranks the
    /// obstacles.
    pub threat_time: ThreatTime,
    /// Under [`Switching::Hysteresis`](crate::planner::Switching::Hysteresis),
    /// how far the relative path must clear an avoided obstacle's inflated
    /// volume before the ownship turns back: the normalized miss distance
    /// must reach `1 + release_margin`. Finite, in [0, 10]. Default 0.
    pub release_margin: f64,
    /// How `t_safe` is set: the constant `t_safe_s`, or derived from the
    /// maneuver (then `t_safe_s` caps it).
    pub safe_time: SafeTime,
    /// Under [`SafeTime::Maneuver`], how many times the least maneuver's
    /// time the ownship starts ahead. Finite, in [1, 10]. Default 8.
    pub safe_time_factor: f64,
    /// The vehicle's lateral limits for [`SafeTime::Maneuver`]; `None` for
    /// a vehicle without limits. The simulator sets them from its vehicle.
    pub lateral_limits: Option<LateralLimits>,
}

impl AssessmentOptions {
    /// Checks every field's domain.
    pub fn validate(&self) -> Result<(), AssessmentError> {
        if !(self.t_safe_s.is_finite() && self.t_safe_s > 0.0) {
            return Err(AssessmentError::InvalidSafeTime(self.t_safe_s));
        }
        if !(0.0..1.0).contains(&self.inflation) {
            return Err(AssessmentError::InvalidInflation(self.inflation));
        }
        if !(self.escape_lead_time_s.is_finite() && self.escape_lead_time_s > 0.0) {
            return Err(AssessmentError::InvalidEscapeLeadTime(
                self.escape_lead_time_s,
            ));
        }
        if !(0.0..=MAX_RELEASE_MARGIN).contains(&self.release_margin) {
            return Err(AssessmentError::InvalidReleaseMargin(self.release_margin));
        }
        if !(1.0..=MAX_SAFE_TIME_FACTOR).contains(&self.safe_time_factor) {
            return Err(AssessmentError::InvalidSafeTimeFactor(
                self.safe_time_factor,
            ));
        }
        if let Some(limits) = &self.lateral_limits {
            let a = limits.max_acceleration_mps2;
            if !(a.is_finite() && a > 0.0) {
                return Err(AssessmentError::InvalidLateralLimit {
                    name: "max_acceleration_mps2",
                    domain: "> 0",
                    value: a,
                });
            }
            let tau = limits.response_time_s;
            if !(tau.is_finite() && tau >= 0.0) {
                return Err(AssessmentError::InvalidLateralLimit {
                    name: "response_time_s",
                    domain: ">= 0",
                    value: tau,
                });
            }
        }
        self.uncertainty.validate()
    }

    /// The volume actually avoided for `safety`: the ellipsoid or its bounding
    /// sphere, inflated.
    pub fn avoidance_volume(
        &self,
        safety: &SafetyEllipsoid,
    ) -> Result<SafetyEllipsoid, GeometryError> {
        let base = match self.shape {
            AvoidanceShape::Ellipsoid => *safety,
            AvoidanceShape::Sphere => safety.bounding_sphere(),
        };
        base.inflated(self.inflation)
    }

    /// `1/(1 + inflation)²`: the factor inflation applies to `D`.
    pub(crate) fn metric_scale(&self) -> f64 {
        1.0 / ((1.0 + self.inflation) * (1.0 + self.inflation))
    }

    /// Whether an encounter `time_to_go_s` ahead is close enough to act on:
    /// before `t_safe` and before the destination is reached.
    #[inline]
    pub(crate) fn is_within_horizon(
        &self,
        time_to_go_s: f64,
        time_to_go_destination_s: f64,
    ) -> bool {
        time_to_go_s < self.t_safe_s && time_to_go_s < time_to_go_destination_s
    }

    /// The velocity of an aiming point of `obstacle`: the obstacle's, or zero
    /// for [`MovingObstacleModel::Frozen`] and [`MovingObstacleModel::Mixed`].
    pub(crate) fn waypoint_velocity(&self, obstacle: &Obstacle) -> Vector3<f64> {
        match self.moving_obstacles {
            MovingObstacleModel::Relative => obstacle.velocity_ned_mps,
            MovingObstacleModel::Frozen | MovingObstacleModel::Mixed => Vector3::zeros(),
        }
    }

    /// Diagonal of the metric of [`Self::avoidance_volume`], given
    /// [`Self::metric_scale`].
    ///
    /// Selected per component: a `match` between two vectors made the
    /// compiler pass the result through the stack, where reloading it
    /// stalled every guidance step. (`min(dᵢ s) = min(dᵢ) s` for `s > 0`.)
    #[inline]
    pub(crate) fn scaled_metric(&self, safety: &SafetyEllipsoid, scale: f64) -> Vector3<f64> {
        let d = safety.metric_diagonal_per_m2() * scale;
        let sphere = self.shape == AvoidanceShape::Sphere;
        let smallest = d.min();
        d.map(|c| if sphere { smallest } else { c })
    }
}

impl Default for AssessmentOptions {
    /// The paper's settings: `t_safe = 60 s` (§4.1), 1 % inflation (§3.2),
    /// ellipsoid, relative motion; escape lead 1 s; the estimate taken as
    /// exact ([`UncertaintyMode::None`]); obstacles timed by their closest
    /// approach; the constant `t_safe`.
    fn default() -> Self {
        Self {
            t_safe_s: 60.0,
            inflation: 0.01,
            shape: AvoidanceShape::Ellipsoid,
            moving_obstacles: MovingObstacleModel::Relative,
            escape_lead_time_s: 1.0,
            uncertainty: UncertaintyOptions::default(),
            threat_time: ThreatTime::ClosestApproach,
            release_margin: DEFAULT_RELEASE_MARGIN,
            safe_time: SafeTime::Constant,
            safe_time_factor: DEFAULT_SAFE_TIME_FACTOR,
            lateral_limits: None,
        }
    }
}

/// Default of [`AssessmentOptions::release_margin`]: none, the way back
/// is clear once it would not make the obstacle critical again (measured
/// against 0.1 and 0.3: README, experiment 2).
pub const DEFAULT_RELEASE_MARGIN: f64 = 0.0;

/// Largest [`AssessmentOptions::release_margin`]: eleven times the volume
/// is past any sensible hysteresis.
pub const MAX_RELEASE_MARGIN: f64 = 10.0;

/// An obstacle's identifier, chosen by the caller and stable over time (a
/// track number): the planner reports it and keys its latch by it, so an
/// obstacle keeps its identity while others appear, disappear or reorder.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct ObstacleId(pub u64);

impl std::fmt::Display for ObstacleId {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}", self.0)
    }
}

/// What the guidance knows of one obstacle: its identifier, an estimate of
/// its state and its safe distances.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Obstacle {
    /// Identifier, unique among the obstacles of a planning step.
    pub id: ObstacleId,
    /// Estimated position, NED, m.
    pub position_ned_m: Point3<f64>,
    /// Estimated velocity, NED, m/s (zero for static obstacles).
    pub velocity_ned_mps: Vector3<f64>,
    /// Safe distances `d_safe` (uninflated).
    pub safety: SafetyEllipsoid,
    /// Covariance of the estimate `[position_ned_m; velocity_ned_mps]`
    /// (blocks in m², m²/s and m²/s²); zeros for an exact estimate (static
    /// map obstacles, the paper's sensor). The ownship's state is known
    /// exactly, so this is also the covariance of the relative state. Only
    /// read by the uncertainty-aware modes of [`crate::uncertainty`].
    pub covariance: Matrix6<f64>,
}

impl Obstacle {
    /// An obstacle whose state is known exactly (zero covariance).
    pub fn exact(
        id: ObstacleId,
        position_ned_m: Point3<f64>,
        velocity_ned_mps: Vector3<f64>,
        safety: SafetyEllipsoid,
    ) -> Self {
        Self {
            id,
            position_ned_m,
            velocity_ned_mps,
            safety,
            covariance: Matrix6::zeros(),
        }
    }
}

/// How the waypoint of a critical obstacle was built.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ThreatKind {
    /// A tangent point of Eq. 28; `index` 0 or 1 as in [`AimingPoints`].
    AimingPoint {
        /// Which of the two points of Eq. 28.
        index: usize,
    },
    /// The closing velocity `v_rel` was parallel to `p_rel` (exactly
    /// head-on): the tangent plane
    /// was chosen as the one of least deflection, ties going right (+y, as
    /// the right-of-way rules ask head-on) and then up (−z).
    HeadOn,
    /// The ownship is already inside the inflated volume, where no tangent
    /// exists. The waypoint is on the volume's surface at the x-offset the
    /// relative motion reaches in [`AssessmentOptions::escape_lead_time_s`],
    /// in the direction (in y and z) of the ownship's current offset from the
    /// centre; so the guidance steers straight out. Dead centre leaves through
    /// the nearer side, up on a tie.
    Escape,
    /// No longer critical, but turning back to the destination would pass
    /// too close (within [`AssessmentOptions::release_margin`] of the
    /// volume): the velocity is held, and the waypoint moves with the
    /// ownship ([`Switching::Hysteresis`](crate::planner::Switching::Hysteresis)).
    Held,
}

/// A critical obstacle and the waypoint that avoids it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Threat {
    /// Time to go to the obstacle (closest approach in the metric), s.
    pub time_to_go_s: f64,
    /// The aiming point `p_ap` (Eq. 29) as a waypoint; it moves with the
    /// obstacle under [`MovingObstacleModel::Relative`].
    pub waypoint: Waypoint,
    /// How the waypoint was built.
    pub kind: ThreatKind,
}

/// The assessment of one obstacle: `Ok(None)` when it is not critical,
/// `Ok(Some(threat))` with its aiming point when it is, and an error when the
/// question cannot be answered (non-finite input).
///
/// `time_to_go_destination_s` is Eq. 23 for the destination (condition 3).
///
/// ```
/// use nalgebra::{Point3, Vector3};
/// use wellclear_core::{OwnshipState, assessment::*, ellipsoid::SafetyEllipsoid};
/// let own = OwnshipState::new(Point3::origin(), Vector3::new(32.0, 0.5, 0.5));
/// let obstacle = Obstacle::exact(
///     ObstacleId(1),
///     Point3::new(2500.0, 100.0, -100.0),
///     Vector3::zeros(),
///     SafetyEllipsoid::try_new(Vector3::new(300.0, 250.0, 250.0)).unwrap(),
/// );
/// let options = AssessmentOptions::default();
/// // 78 s away at the start (> t_safe = 60 s): not yet critical.
/// assert!(assess_obstacle(&own, &obstacle, 250.0, &options).unwrap().is_none());
/// // 1000 m later it is: closest approach in 1500 m / 32 m/s ≈ 46.84 s.
/// let own = OwnshipState::new(Point3::new(1000.0, 0.0, 0.0), own.velocity_ned_mps);
/// let threat = assess_obstacle(&own, &obstacle, 218.75, &options).unwrap().unwrap();
/// assert!((threat.time_to_go_s - 46.842).abs() < 1e-3);
/// ```
pub fn assess_obstacle(
    ownship: &OwnshipState,
    obstacle: &Obstacle,
    time_to_go_destination_s: f64,
    options: &AssessmentOptions,
) -> Result<Option<Threat>, AssessmentError> {
    assess_with_scale(
        ownship,
        obstacle,
        time_to_go_destination_s,
        options,
        options.metric_scale(),
    )
}

/// [`assess_obstacle`] with the inflation's metric scale precomputed (the
/// planner computes it once, not at every step).
///
/// The uncertainty mode is branched on once, here: the default
/// [`UncertaintyMode::None`] runs the paper's test inline, unchanged; the
/// other modes run out of line in [`crate::uncertainty`].
#[inline]
pub(crate) fn assess_with_scale(
    ownship: &OwnshipState,
    obstacle: &Obstacle,
    time_to_go_destination_s: f64,
    options: &AssessmentOptions,
    metric_scale: f64,
) -> Result<Option<Threat>, AssessmentError> {
    if options.uncertainty.mode != UncertaintyMode::None {
        return crate::uncertainty::assess_uncertain(
            ownship,
            obstacle,
            time_to_go_destination_s,
            options,
            metric_scale,
        );
    }
    assess_nominal(
        ownship,
        obstacle,
        time_to_go_destination_s,
        options,
        metric_scale,
    )
}

/// [`assess_with_scale`] in [`UncertaintyMode::None`], whatever the options
/// say: the paper's test. The planner branches on the mode once per step
/// and calls this in its loop.
#[inline(always)]
pub(crate) fn assess_nominal(
    ownship: &OwnshipState,
    obstacle: &Obstacle,
    time_to_go_destination_s: f64,
    options: &AssessmentOptions,
    metric_scale: f64,
) -> Result<Option<Threat>, AssessmentError> {
    let (relative_position_m, closing_velocity_mps) = relative_state(ownship, obstacle, options);
    let metric = options.scaled_metric(&obstacle.safety, metric_scale);
    decide_in_metric(
        ownship,
        obstacle,
        time_to_go_destination_s,
        options,
        metric,
        relative_position_m,
        closing_velocity_mps,
    )
}

/// The obstacle's position relative to the ownship `p_rel` (m) and the
/// closing velocity `v_rel` as the motion model sees it (m/s).
#[inline(always)]
pub(crate) fn relative_state(
    ownship: &OwnshipState,
    obstacle: &Obstacle,
    options: &AssessmentOptions,
) -> (Vector3<f64>, Vector3<f64>) {
    let relative_position_m = obstacle.position_ned_m - ownship.position_ned_m;
    // Selected per component, as in `scaled_metric`.
    let relative = options.moving_obstacles != MovingObstacleModel::Frozen;
    let closing_velocity_mps =
        ownship
            .velocity_ned_mps
            .zip_map(&obstacle.velocity_ned_mps, |own, other| {
                if relative { own - other } else { own }
            });
    (relative_position_m, closing_velocity_mps)
}

/// The criticality test of §3.1 and the aiming point, in the avoided
/// volume's metric `metric` (the diagonal of `D`, 1/m²): the paper's test
/// when `metric` is [`AssessmentOptions::scaled_metric`] of the obstacle's
/// safe distances, the [`UncertaintyMode::Inflate`] test when it is that of
/// the enlarged ones.
#[inline(always)]
pub(crate) fn assess_in_metric(
    ownship: &OwnshipState,
    obstacle: &Obstacle,
    time_to_go_destination_s: f64,
    options: &AssessmentOptions,
    metric: Vector3<f64>,
) -> Result<Option<Threat>, AssessmentError> {
    let (relative_position_m, closing_velocity_mps) = relative_state(ownship, obstacle, options);
    decide_in_metric(
        ownship,
        obstacle,
        time_to_go_destination_s,
        options,
        metric,
        relative_position_m,
        closing_velocity_mps,
    )
}

/// [`assess_in_metric`] with the relative state already computed (the
/// paper's path computes it before the metric, as it always did).
#[inline(always)]
fn decide_in_metric(
    ownship: &OwnshipState,
    obstacle: &Obstacle,
    time_to_go_destination_s: f64,
    options: &AssessmentOptions,
    metric: Vector3<f64>,
    relative_position_m: Vector3<f64>,
    closing_velocity_mps: Vector3<f64>,
) -> Result<Option<Threat>, AssessmentError> {
    let c = encounter_matrix(&metric, &relative_position_m, &closing_velocity_mps);
    // A NaN or infinity anywhere in the relative state reaches C (D > 0), so
    // checking C checks the inputs; the finer diagnosis is only made on
    // failure.
    if !crate::all_finite_values([c.c11, c.c12, c.c22]) || time_to_go_destination_s.is_nan() {
        return Err(
            if all_finite(&relative_position_m)
                && all_finite(&closing_velocity_mps)
                && !time_to_go_destination_s.is_nan()
            {
                GeometryError::Overflow.into()
            } else {
                AssessmentError::NonFinite
            },
        );
    }
    let geometry = RelativeGeometry {
        metric,
        relative_position_m,
        closing_velocity_mps,
        c,
    };
    if c.c11 <= 1.0 {
        return Ok(escape_threat(
            ownship,
            obstacle,
            &geometry,
            time_to_go_destination_s,
            options,
        ));
    }
    // Receding (or no relative motion): not critical.
    if !(c.c12 > 0.0) {
        return Ok(None);
    }
    if options.threat_time == ThreatTime::Entry {
        return entry_threat(
            ownship,
            obstacle,
            &geometry,
            time_to_go_destination_s,
            options,
        );
    }
    let time_to_go_s = c.c12 / c.c22;
    if !options.is_within_horizon(time_to_go_s, time_to_go_destination_s) {
        return Ok(None);
    }
    if c.c12 * c.c12 < c.c22 * (c.c11 - 1.0) {
        return Ok(None);
    }
    aiming_threat(ownship, obstacle, &geometry, time_to_go_s, options)
}

/// How far beyond the avoided volume [`is_out_of_reach`] asks the relative
/// path to stay: its squared normalized distance above `1 + 1e-6 (1 + C₁₁)`
/// (`C₁₁`, the squared normalized range, bounded above), far beyond the
/// rounding of the tests it answers for, which grows with `C₁₁` (their
/// relative state is also rotated into the planner's frame, where this
/// one's is not).
const OUT_OF_REACH_MARGIN: f64 = 1e-6;

/// Whether an obstacle can be left out of a step's assessment: the
/// straight relative path `p_rel − v_rel s`, over `0 ≤ s ≤ horizon_s`,
/// stays outside the avoided volume (of diagonal metric `metric`, 1/m², on
/// the planner's axes), so no test of the nominal assessment
/// ([`assess_nominal`], uncertainty mode `none`) finds it critical with a
/// horizon up to `horizon_s`: not the paper's (its closest
/// approach lies on the path), not the entry time's, not the maneuver's
/// safe time (shorter), and the ownship is not inside. Two cheap tests,
/// each enough: the path keeps clear of the volume's height (`vertical`:
/// the planner's z of `p_rel` and of `v_rel`, m and m/s), or of its
/// bounding sphere (the lengths of `p_rel` and `v_rel`, which any frame
/// gives). A non-finite or overflowing state is never left out (the
/// assessment reports it).
///
/// ```text
/// |z(s)| ≥ |z| − s |v_z|  and  ‖p_rel − v_rel s‖ ≥ ‖p_rel‖ − s ‖v_rel‖
/// ```
#[inline(always)]
pub(crate) fn is_out_of_reach(
    metric: &Vector3<f64>,
    horizon_s: f64,
    relative_position_m: &Vector3<f64>,
    closing_velocity_mps: &Vector3<f64>,
    vertical: (f64, f64),
) -> bool {
    let p2 = relative_position_m.norm_squared();
    let v2 = closing_velocity_mps.norm_squared();
    // Bounds of the assessment's C₁₁ and C₂₂: finite, or it reports them.
    let largest = metric.max();
    let (c11, c22) = (largest * p2, largest * v2);
    if !(c11 + c22).is_finite() {
        return false;
    }
    let needed = 1.0 + OUT_OF_REACH_MARGIN * (1.0 + c11);
    let beyond =
        |clearance: f64, metric: f64| clearance > 0.0 && metric * clearance * clearance > needed;
    let (z_m, closing_z_mps) = vertical;
    beyond(z_m.abs() - horizon_s * closing_z_mps.abs(), metric.z)
        || beyond(p2.sqrt() - horizon_s * v2.sqrt(), metric.min())
}

/// Whether `obstacle`, avoided at the previous step and no longer
/// critical, still blocks the way back under
/// [`Switching::Hysteresis`](crate::planner::Switching::Hysteresis): for
/// `ownship` (the planner passes the velocity turned at the destination) it
/// is closing, its closest approach lies within the horizon, and the
/// relative path passes within [`AssessmentOptions::release_margin`] of its
/// volume (normalized miss `√(C₁₁ − C₁₂²/C₂₂) < 1 + margin`). The volume is
/// the paper's, inflated and shaped as the options say; the uncertainty
/// mode does not enter (it has already judged the obstacle not critical),
/// and the closest approach times it whatever
/// [`AssessmentOptions::threat_time`] says. Inside the volume the usual
/// test decides alone. Out of line: off the paper's path.
#[inline(never)]
pub(crate) fn blocks_return(
    ownship: &OwnshipState,
    obstacle: &Obstacle,
    time_to_go_destination_s: f64,
    options: &AssessmentOptions,
    metric_scale: f64,
) -> Result<bool, AssessmentError> {
    let (relative_position_m, closing_velocity_mps) = relative_state(ownship, obstacle, options);
    let metric = options.scaled_metric(&obstacle.safety, metric_scale);
    let c = encounter_matrix(&metric, &relative_position_m, &closing_velocity_mps);
    if !crate::all_finite_values([c.c11, c.c12, c.c22]) {
        return Err(AssessmentError::NonFinite);
    }
    if c.c11 <= 1.0 || !(c.c12 > 0.0) {
        return Ok(false);
    }
    let release = (1.0 + options.release_margin) * (1.0 + options.release_margin);
    Ok(
        options.is_within_horizon(c.c12 / c.c22, time_to_go_destination_s)
            && c.c12 * c.c12 > c.c22 * (c.c11 - release),
    )
}

/// [`decide_in_metric`] of a closing obstacle under [`ThreatTime::Entry`]:
/// the cone test first (the entry time exists only inside the cone), then
/// the horizon on the entry time. Out of line, as [`aiming_threat`].
#[inline(never)]
fn entry_threat(
    ownship: &OwnshipState,
    obstacle: &Obstacle,
    g: &RelativeGeometry,
    time_to_go_destination_s: f64,
    options: &AssessmentOptions,
) -> Result<Option<Threat>, AssessmentError> {
    let Some(time_to_go_s) = g.c.time_of_entry_s() else {
        return Ok(None);
    };
    if !options.is_within_horizon(time_to_go_s, time_to_go_destination_s) {
        return Ok(None);
    }
    aiming_threat(ownship, obstacle, g, time_to_go_s, options)
}

/// One obstacle relative to the ownship, in the avoided volume's metric: what
/// the critical cases below are built from.
pub(crate) struct RelativeGeometry {
    /// Diagonal of the avoided volume's metric `D`, 1/m².
    pub(crate) metric: Vector3<f64>,
    /// The obstacle's position relative to the ownship, `p_rel`, m.
    pub(crate) relative_position_m: Vector3<f64>,
    /// The closing velocity `v_rel = v_own − v_obs` (as the motion model
    /// sees the obstacle), m/s.
    pub(crate) closing_velocity_mps: Vector3<f64>,
    /// `C` of Eq. 26 from the three above.
    pub(crate) c: EncounterMatrix,
}

/// The critical case of [`assess_with_scale`] outside the volume: the aiming
/// point of Eq. 28 (or the head-on fallback), or `None` while
/// [`SafeTime::Maneuver`] says the maneuver is not yet due. Kept out of
/// line so the common, non-critical path of every guidance step stays
/// small (and the paper's path pays nothing for the safe-time option).
#[inline(never)]
pub(crate) fn aiming_threat(
    ownship: &OwnshipState,
    obstacle: &Obstacle,
    g: &RelativeGeometry,
    time_to_go_s: f64,
    options: &AssessmentOptions,
) -> Result<Option<Threat>, AssessmentError> {
    if options.safe_time == SafeTime::Maneuver && !maneuver_is_due(g, time_to_go_s, options) {
        return Ok(None);
    }
    let (p, v) = (&g.relative_position_m, &g.closing_velocity_mps);
    let (relative_m, kind) = match aiming_points_from_encounter(&g.metric, p, v, &g.c) {
        Ok(points) => {
            let index = points.select_index(v);
            (points.relative_m[index], ThreatKind::AimingPoint { index })
        }
        Err(GeometryError::ParallelMotion) => {
            (head_on_aiming_point(&g.metric, p, v)?, ThreatKind::HeadOn)
        }
        Err(e) => return Err(e.into()),
    };
    Ok(Some(Threat {
        time_to_go_s,
        waypoint: Waypoint {
            position_ned_m: ownship.position_ned_m + relative_m,
            velocity_ned_mps: options.waypoint_velocity(obstacle),
        },
        kind,
    }))
}

/// Whether an obstacle in the cone of `g`, `time_to_go_s` ahead, is within
/// the horizon of [`SafeTime::Maneuver`] (which see); always with no
/// [`AssessmentOptions::lateral_limits`]. The constant `t_safe_s` has
/// already been checked.
fn maneuver_is_due(g: &RelativeGeometry, time_to_go_s: f64, options: &AssessmentOptions) -> bool {
    let Some(limits) = options.lateral_limits else {
        return true;
    };
    let shift_m = (1.0 - g.c.miss_distance()).max(0.0) / g.metric.y.sqrt();
    let least_s = limits.response_time_s + (2.0 * shift_m / limits.max_acceleration_mps2).sqrt();
    time_to_go_s < options.safe_time_factor * least_s
}

/// The case of [`assess_with_scale`] inside the inflated volume: critical
/// whether closing or not, unless the encounter lies beyond `t_safe` or
/// after the destination. Out of line, as [`aiming_threat`].
#[inline(never)]
fn escape_threat(
    ownship: &OwnshipState,
    obstacle: &Obstacle,
    g: &RelativeGeometry,
    time_to_go_destination_s: f64,
    options: &AssessmentOptions,
) -> Option<Threat> {
    let time_to_go_s = if g.c.c22 > 0.0 {
        (g.c.c12 / g.c.c22).max(0.0)
    } else {
        0.0
    };
    if !options.is_within_horizon(time_to_go_s, time_to_go_destination_s) {
        return None;
    }
    Some(escape_at(ownship, obstacle, g, time_to_go_s, options))
}

/// The [`ThreatKind::Escape`] threat of an ownship inside the volume of `g`,
/// reported `time_to_go_s` ahead.
pub(crate) fn escape_at(
    ownship: &OwnshipState,
    obstacle: &Obstacle,
    g: &RelativeGeometry,
    time_to_go_s: f64,
    options: &AssessmentOptions,
) -> Threat {
    let p = &g.relative_position_m;
    let ahead_x = g.closing_velocity_mps.x * options.escape_lead_time_s - p.x;
    Threat {
        time_to_go_s,
        waypoint: Waypoint {
            position_ned_m: ownship.position_ned_m + (p + escape_offset(&g.metric, &(-p), ahead_x)),
            velocity_ned_mps: options.waypoint_velocity(obstacle),
        },
        kind: ThreatKind::Escape,
    }
}

/// Candidate tangent planes for an exactly head-on geometry, in order of
/// preference on ties: right (+y), up (−z), then forward (+x, only used when
/// the line of sight is along y or z).
const HEAD_ON_DIRECTIONS: [Vector3<f64>; 3] = [
    Vector3::new(0.0, 1.0, 0.0),
    Vector3::new(0.0, 0.0, -1.0),
    Vector3::new(1.0, 0.0, 0.0),
];

/// The tangent point of least deflection from the closing velocity over the
/// candidate planes.
fn head_on_aiming_point(
    metric: &Vector3<f64>,
    relative_position_m: &Vector3<f64>,
    closing_velocity_mps: &Vector3<f64>,
) -> Result<Vector3<f64>, GeometryError> {
    let (p, v) = (relative_position_m, closing_velocity_mps);
    let mut best: Option<(f64, Vector3<f64>)> = None;
    for direction in &HEAD_ON_DIRECTIONS {
        let points: AimingPoints = match aiming_points_in_plane(metric, p, direction) {
            Ok(points) => points,
            Err(GeometryError::ParallelMotion) => continue,
            Err(e) => return Err(e),
        };
        // Index 1 lies on the side of `direction`: try it first.
        for r in [points.relative_m[1], points.relative_m[0]] {
            let cos = r.dot(v) / r.norm();
            if best.is_none_or(|(best_cos, _)| cos > best_cos) {
                best = Some((cos, r));
            }
        }
    }
    best.map(|(_, r)| r).ok_or(GeometryError::ParallelMotion)
}

/// Offset from the obstacle centre to the escape point of
/// [`ThreatKind::Escape`]: at the x-offset the relative motion reaches in the
/// lead time (`ahead_x`), on the surface, in the direction of the ownship's
/// current lateral/vertical offset from the centre (the predicted one could
/// cross the centre line and flip the escape through the volume).
fn escape_offset(
    metric: &Vector3<f64>,
    ownship_from_centre_m: &Vector3<f64>,
    ahead_x: f64,
) -> Vector3<f64> {
    let now = ownship_from_centre_m;
    let across = 1.0 - metric.x * ahead_x * ahead_x;
    if !(across > 0.0) {
        // The relative motion leaves the volume's x-extent within the lead time.
        return Vector3::new(ahead_x, now.y, now.z);
    }
    let (y, z) = (now.y, now.z);
    let lateral = metric.y * y * y + metric.z * z * z;
    if lateral > 0.0 && lateral.is_finite() {
        let scale = (across / lateral).sqrt();
        Vector3::new(ahead_x, y * scale, z * scale)
    } else if metric.z > metric.y {
        Vector3::new(ahead_x, 0.0, -(across / metric.z).sqrt())
    } else {
        Vector3::new(ahead_x, (across / metric.y).sqrt(), 0.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use proptest::prelude::*;

    fn obstacle(position: [f64; 3], velocity: [f64; 3], safe: [f64; 3]) -> Obstacle {
        Obstacle::exact(
            ObstacleId(0),
            Point3::from(position),
            Vector3::from(velocity),
            SafetyEllipsoid::try_new(Vector3::from(safe)).unwrap(),
        )
    }

    fn own(position: [f64; 3], velocity: [f64; 3]) -> OwnshipState {
        OwnshipState::new(Point3::from(position), Vector3::from(velocity))
    }

    #[test]
    fn shapes_and_motion_models_have_one_name_each() {
        crate::named::tests::check_names::<AvoidanceShape>();
        crate::named::tests::check_names::<MovingObstacleModel>();
        assert_eq!(AvoidanceShape::Sphere.to_string(), "sphere");
        assert_eq!("frozen".parse(), Ok(MovingObstacleModel::Frozen));
        assert_eq!(MovingObstacleModel::Mixed.to_string(), "mixed");
    }

    /// `maneuver` makes a collision course critical only once its time to
    /// go is below the factor times `τ + √(2 s / a)`: s the shift out of
    /// the volume, here its whole 100 m semi-axis (dead ahead) or half of
    /// it (a miss of half the semi-axis); the constant and a vehicle
    /// without limits keep the paper's 60 s.
    #[test]
    fn maneuver_safe_time_waits_for_the_maneuver_time() {
        crate::named::tests::check_names::<SafeTime>();
        assert_eq!("maneuver".parse(), Ok(SafeTime::Maneuver));
        let options = AssessmentOptions {
            inflation: 0.0,
            safe_time: SafeTime::Maneuver,
            safe_time_factor: 2.0,
            lateral_limits: Some(LateralLimits {
                max_acceleration_mps2: 5.0,
                response_time_s: 0.5,
            }),
            ..AssessmentOptions::default()
        };
        let constant = AssessmentOptions {
            safe_time: SafeTime::Constant,
            ..options
        };
        let unlimited = AssessmentOptions {
            lateral_limits: None,
            ..options
        };
        let s = own([0.0; 3], [30.0, 0.0, 0.0]);
        // Head-on at 50 m/s closing: least time 0.5 + √40 = 6.825 s, due
        // below 13.649 s.
        let due_s = 2.0 * (0.5 + 40f64.sqrt());
        let critical = |options: &AssessmentOptions, time_to_go_s: f64, miss_m: f64| {
            let o = obstacle(
                [50.0 * time_to_go_s, miss_m, 0.0],
                [-20.0, 0.0, 0.0],
                [100.0; 3],
            );
            assess_obstacle(&s, &o, 1e3, options).unwrap().is_some()
        };
        for (time_to_go_s, due) in [(due_s + 0.01, false), (due_s - 0.01, true), (59.0, false)] {
            assert_eq!(critical(&options, time_to_go_s, 0.0), due, "{time_to_go_s}");
            assert!(critical(&constant, time_to_go_s, 0.0));
            assert!(critical(&unlimited, time_to_go_s, 0.0));
        }
        // Missing by 50 m: half the shift, due below 2 (0.5 + √20) s.
        let due_s = 2.0 * (0.5 + 20f64.sqrt());
        assert!(!critical(&options, due_s + 0.01, 50.0));
        assert!(critical(&options, due_s - 0.01, 50.0));
        // A larger factor starts earlier; never beyond t_safe.
        let patient = AssessmentOptions {
            safe_time_factor: 10.0,
            t_safe_s: 30.0,
            ..options
        };
        assert!(critical(&patient, 29.0, 0.0));
        assert!(!critical(&patient, 31.0, 0.0));
    }

    #[test]
    fn safe_time_options_are_validated() {
        for factor in [0.99, 10.01, f64::NAN, f64::INFINITY] {
            let o = AssessmentOptions {
                safe_time_factor: factor,
                ..AssessmentOptions::default()
            };
            assert!(
                matches!(o.validate(), Err(AssessmentError::InvalidSafeTimeFactor(_))),
                "{factor}"
            );
        }
        for (a, tau) in [
            (0.0, 0.5),
            (f64::NAN, 0.5),
            (5.0, -0.1),
            (5.0, f64::INFINITY),
        ] {
            let o = AssessmentOptions {
                lateral_limits: Some(LateralLimits {
                    max_acceleration_mps2: a,
                    response_time_s: tau,
                }),
                ..AssessmentOptions::default()
            };
            assert!(
                matches!(
                    o.validate(),
                    Err(AssessmentError::InvalidLateralLimit { .. })
                ),
                "{a} {tau}"
            );
        }
        let o = AssessmentOptions {
            lateral_limits: Some(LateralLimits {
                max_acceleration_mps2: 5.0,
                response_time_s: 0.0,
            }),
            ..AssessmentOptions::default()
        };
        assert_eq!(o.validate(), Ok(()));
    }

    #[test]
    fn each_condition_is_needed() {
        let options = AssessmentOptions::default();
        let o = obstacle([1000.0, 10.0, 0.0], [0.0; 3], [300.0, 250.0, 250.0]);
        let s = own([0.0; 3], [32.0, 0.0, 0.0]);
        assert!(assess_obstacle(&s, &o, 100.0, &options).unwrap().is_some());
        // 1: outside the cone.
        let wide = obstacle([1000.0, 400.0, 0.0], [0.0; 3], [300.0, 250.0, 250.0]);
        assert!(
            assess_obstacle(&s, &wide, 100.0, &options)
                .unwrap()
                .is_none()
        );
        // 2: beyond t_safe.
        let far = obstacle([3000.0, 10.0, 0.0], [0.0; 3], [300.0, 250.0, 250.0]);
        assert!(
            assess_obstacle(&s, &far, 200.0, &options)
                .unwrap()
                .is_none()
        );
        // 3: after the destination.
        assert!(assess_obstacle(&s, &o, 20.0, &options).unwrap().is_none());
        // Receding.
        let behind = obstacle([-1000.0, 10.0, 0.0], [0.0; 3], [300.0, 250.0, 250.0]);
        assert!(
            assess_obstacle(&s, &behind, 100.0, &options)
                .unwrap()
                .is_none()
        );
    }

    #[test]
    fn head_on_time_to_go_uses_the_closing_speed() {
        let o = obstacle([4000.0, 0.0, 0.0], [-41.0, 0.0, 0.0], [600.0, 600.0, 250.0]);
        let s = own([0.0; 3], [32.0, 0.5, 0.5]);
        let relative = assess_obstacle(&s, &o, 250.0, &AssessmentOptions::default())
            .unwrap()
            .unwrap();
        assert_relative_eq!(relative.time_to_go_s, 4000.0 / 73.0, max_relative = 1e-3);
        assert_eq!(
            relative.waypoint.velocity_ned_mps,
            Vector3::new(-41.0, 0.0, 0.0)
        );
        let frozen_options = AssessmentOptions {
            moving_obstacles: MovingObstacleModel::Frozen,
            ..AssessmentOptions::default()
        };
        // Frozen: 4000/32 = 125 s > t_safe, so not critical yet.
        assert!(
            assess_obstacle(&s, &o, 250.0, &frozen_options)
                .unwrap()
                .is_none()
        );
    }

    #[test]
    fn the_way_back_is_blocked_within_the_release_margin() {
        // A static 300 m sphere 1.2 km ahead, inflated 1 %: the path at
        // 17.5° passes 57.9 m outside it, 19 % of its radius of 303 m.
        let o = obstacle([1200.0, 0.0, 0.0], [0.0; 3], [300.0; 3]);
        let angle = 17.5f64.to_radians();
        let s = own([0.0; 3], [22.0 * angle.cos(), 22.0 * angle.sin(), 0.0]);
        let blocked = |margin: f64, to_destination_s: f64| {
            let options = AssessmentOptions {
                release_margin: margin,
                ..AssessmentOptions::default()
            };
            blocks_return(&s, &o, to_destination_s, &options, options.metric_scale()).unwrap()
        };
        assert!(!blocked(0.0, 300.0));
        assert!(!blocked(0.18, 300.0));
        assert!(blocked(0.2, 300.0));
        // Its closest approach (52 s) after the destination: not blocked.
        assert!(!blocked(0.2, 50.0));
        // Receding, or inside (the usual test decides): not blocked.
        let back = own([0.0; 3], [-22.0, 0.0, 0.0]);
        let options = AssessmentOptions {
            release_margin: 10.0,
            ..AssessmentOptions::default()
        };
        assert!(!blocks_return(&back, &o, 300.0, &options, 1.0).unwrap());
        let inside = own([1000.0, 0.0, 0.0], [22.0, 0.0, 0.0]);
        assert!(!blocks_return(&inside, &o, 300.0, &options, 1.0).unwrap());
        let nan = own([f64::NAN, 0.0, 0.0], [22.0, 0.0, 0.0]);
        assert_eq!(
            blocks_return(&nan, &o, 300.0, &options, 1.0),
            Err(AssessmentError::NonFinite)
        );
        let bad = AssessmentOptions {
            release_margin: -0.1,
            ..AssessmentOptions::default()
        };
        assert_eq!(
            bad.validate(),
            Err(AssessmentError::InvalidReleaseMargin(-0.1))
        );
    }

    #[test]
    fn the_mixed_reading_tests_the_relative_motion_and_fixes_the_aiming_point() {
        let o = obstacle([4000.0, 0.0, 0.0], [-41.0, 0.0, 0.0], [600.0, 600.0, 250.0]);
        let s = own([0.0; 3], [32.0, 0.5, 0.5]);
        let relative = assess_obstacle(&s, &o, 250.0, &AssessmentOptions::default())
            .unwrap()
            .unwrap();
        let mixed_options = AssessmentOptions {
            moving_obstacles: MovingObstacleModel::Mixed,
            ..AssessmentOptions::default()
        };
        // Critical by the closing speed (55 s < t_safe), where frozen is not.
        let mixed = assess_obstacle(&s, &o, 250.0, &mixed_options)
            .unwrap()
            .unwrap();
        assert_eq!(mixed.time_to_go_s, relative.time_to_go_s);
        assert_eq!(
            mixed.waypoint.position_ned_m,
            relative.waypoint.position_ned_m
        );
        // ...but the guidance flies to a point at rest.
        assert_eq!(mixed.waypoint.velocity_ned_mps, Vector3::zeros());
    }

    #[test]
    fn exact_head_on_picks_the_least_deflection_then_right_then_up() {
        let s = own([0.0; 3], [10.0, 0.0, 0.0]);
        let options = AssessmentOptions::default();
        // Thin vertically: go up.
        let thin = obstacle([300.0, 0.0, 0.0], [0.0; 3], [150.0, 150.0, 20.0]);
        let t = assess_obstacle(&s, &thin, 50.0, &options).unwrap().unwrap();
        assert_eq!(t.kind, ThreatKind::HeadOn);
        assert!(t.waypoint.position_ned_m.z < 0.0 && t.waypoint.position_ned_m.y == 0.0);
        // Sphere: a tie, go right.
        let round = obstacle([300.0, 0.0, 0.0], [0.0; 3], [100.0, 100.0, 100.0]);
        let t = assess_obstacle(&s, &round, 50.0, &options)
            .unwrap()
            .unwrap();
        assert!(t.waypoint.position_ned_m.y > 0.0 && t.waypoint.position_ned_m.z == 0.0);
        let vol = options.avoidance_volume(&round.safety).unwrap();
        let q = t.waypoint.position_ned_m - round.position_ned_m;
        assert_relative_eq!(vol.normalized_distance(&q), 1.0, max_relative = 1e-12);
    }

    #[test]
    fn inside_escapes_straight_out_one_lead_time_ahead() {
        let options = AssessmentOptions::default();
        let s = own([0.0, 30.0, 0.0], [10.0, 0.0, 0.0]);
        let o = obstacle([100.0, 0.0, 0.0], [0.0; 3], [150.0, 150.0, 20.0]);
        let t = assess_obstacle(&s, &o, 50.0, &options).unwrap().unwrap();
        assert_eq!(t.kind, ThreatKind::Escape);
        // 1 s ahead the ownship is 90 m short of the centre; the surface of the
        // inflated volume there is at y = 151.5·√(1 − (90/151.5)²).
        let wp = t.waypoint.position_ned_m;
        assert_relative_eq!(wp.x, 10.0, max_relative = 1e-12);
        assert_relative_eq!(
            wp.y,
            151.5 * (1.0 - (90.0f64 / 151.5).powi(2)).sqrt(),
            max_relative = 1e-12
        );
        assert_eq!(wp.z, 0.0);
        // Inside and receding is still an escape.
        let receding = obstacle([-20.0, 0.0, 0.0], [0.0; 3], [150.0, 150.0, 20.0]);
        let t = assess_obstacle(&s, &receding, 50.0, &options)
            .unwrap()
            .unwrap();
        assert_eq!(t.kind, ThreatKind::Escape);
        assert!(t.waypoint.position_ned_m.y > 30.0);
        // Dead centre: through the thinner side, up.
        let centre = own([0.0, 0.0, 0.0], [10.0, 0.0, 0.0]);
        let t = assess_obstacle(&centre, &o, 50.0, &options)
            .unwrap()
            .unwrap();
        assert!(t.waypoint.position_ned_m.z < 0.0 && t.waypoint.position_ned_m.y == 0.0);
    }

    #[test]
    fn scaled_metric_is_the_volume_metric_selected_per_component() {
        // The per-component form must equal the plain one bit for bit.
        for semi_axes in [[609.6, 609.6, 76.2], [300.0, 250.0, 250.0], [1.0, 2.0, 3.0]] {
            let safety = SafetyEllipsoid::try_new(Vector3::from(semi_axes)).unwrap();
            let d = safety.metric_diagonal_per_m2();
            for inflation in [0.0, 0.01, 0.3] {
                for shape in [AvoidanceShape::Ellipsoid, AvoidanceShape::Sphere] {
                    let options = AssessmentOptions {
                        inflation,
                        shape,
                        ..AssessmentOptions::default()
                    };
                    let scale = options.metric_scale();
                    let expected = match shape {
                        AvoidanceShape::Ellipsoid => d * scale,
                        AvoidanceShape::Sphere => Vector3::repeat(d.min() * scale),
                    };
                    assert_eq!(options.scaled_metric(&safety, scale), expected);
                    let volume = options.avoidance_volume(&safety).unwrap();
                    assert_relative_eq!(
                        options.scaled_metric(&safety, scale),
                        volume.metric_diagonal_per_m2(),
                        max_relative = 1e-12
                    );
                }
            }
        }
    }

    #[test]
    fn sphere_shape_uses_the_largest_safe_distance() {
        let options = AssessmentOptions {
            inflation: 0.0,
            shape: AvoidanceShape::Sphere,
            ..AssessmentOptions::default()
        };
        let safety = SafetyEllipsoid::try_new(Vector3::new(609.6, 609.6, 76.2)).unwrap();
        assert_eq!(
            options.avoidance_volume(&safety).unwrap().semi_axes_m(),
            Vector3::repeat(609.6)
        );
        // 200 m below the line of flight: clear of the ellipsoid, inside the sphere's cone.
        let s = own([0.0; 3], [32.0, 0.0, 0.0]);
        let o = obstacle([1000.0, 0.0, 200.0], [0.0; 3], [609.6, 609.6, 76.2]);
        assert!(assess_obstacle(&s, &o, 100.0, &options).unwrap().is_some());
        assert!(
            assess_obstacle(&s, &o, 100.0, &AssessmentOptions::default())
                .unwrap()
                .is_none()
        );
    }

    #[test]
    fn invalid_options_and_inputs() {
        let e = |t_safe_s, inflation, escape_lead_time_s| {
            AssessmentOptions {
                t_safe_s,
                inflation,
                escape_lead_time_s,
                ..AssessmentOptions::default()
            }
            .validate()
        };
        assert!(e(60.0, 0.01, 1.0).is_ok());
        assert!(e(0.0, 0.01, 1.0).is_err());
        assert!(e(f64::INFINITY, 0.01, 1.0).is_err());
        assert!(e(60.0, 1.0, 1.0).is_err());
        assert!(e(60.0, f64::NAN, 1.0).is_err());
        assert!(e(60.0, 0.01, 0.0).is_err());
        let o = obstacle([f64::NAN, 0.0, 0.0], [0.0; 3], [1.0; 3]);
        let s = own([0.0; 3], [1.0, 0.0, 0.0]);
        assert_eq!(
            assess_obstacle(&s, &o, 10.0, &AssessmentOptions::default()),
            Err(AssessmentError::NonFinite)
        );
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(2000))]

        #[test]
        fn assessment_is_invariant_under_a_common_translation(
            own_p in prop::array::uniform3(-5e3f64..5e3),
            own_v in prop::array::uniform3(-50f64..50.0),
            obs_p in prop::array::uniform3(-5e3f64..5e3),
            obs_v in prop::array::uniform3(-50f64..50.0),
            safe in prop::array::uniform3(10f64..1000.0),
            shift in prop::array::uniform3(-1e4f64..1e4),
        ) {
            let o = obstacle(obs_p, obs_v, safe);
            let s = own(own_p, own_v);
            let shift = Vector3::from(shift);
            let moved_o = Obstacle { position_ned_m: o.position_ned_m + shift, ..o };
            let moved_s = OwnshipState::new(s.position_ned_m + shift, s.velocity_ned_mps);
            let options = AssessmentOptions::default();
            let a = assess_obstacle(&s, &o, 1e3, &options).unwrap();
            let b = assess_obstacle(&moved_s, &moved_o, 1e3, &options).unwrap();
            // Translation changes p_rel only by rounding; allow the rare flip
            // when the geometry sits on a decision boundary.
            if let (Some(a), Some(b)) = (a, b) {
                let scale = (o.position_ned_m - s.position_ned_m).norm().max(1.0);
                let moved_back = b.waypoint.position_ned_m - shift;
                prop_assert!((a.waypoint.position_ned_m - moved_back).norm() <= 1e-6 * scale);
                prop_assert!((a.time_to_go_s - b.time_to_go_s).abs() <= 1e-9 * a.time_to_go_s.max(1.0));
            }
        }

        #[test]
        fn chosen_aiming_point_is_on_the_inflated_volume(
            own_v in prop::array::uniform3(-50f64..50.0),
            obs_p in prop::array::uniform3(-5e3f64..5e3),
            obs_v in prop::array::uniform3(-50f64..50.0),
            safe in prop::array::uniform3(10f64..1000.0),
            sphere in any::<bool>(),
        ) {
            let o = obstacle(obs_p, obs_v, safe);
            let s = own([0.0; 3], own_v);
            let shape = if sphere { AvoidanceShape::Sphere } else { AvoidanceShape::Ellipsoid };
            let options = AssessmentOptions { t_safe_s: 1e6, inflation: 0.02, shape, ..AssessmentOptions::default() };
            if let Some(t) = assess_obstacle(&s, &o, 1e6, &options).unwrap() {
                let volume = options.avoidance_volume(&o.safety).unwrap();
                let q = t.waypoint.position_ned_m - o.position_ned_m;
                prop_assert!(t.time_to_go_s.is_finite() && t.time_to_go_s >= 0.0);
                if t.kind == ThreatKind::Escape {
                    // Escape points lie on the surface or, when the relative
                    // motion leaves the x-extent within the lead time, beyond it.
                    prop_assert!(volume.normalized_distance(&q) >= 1.0 - 1e-9);
                } else {
                    prop_assert!((volume.normalized_distance(&q) - 1.0).abs() <= 1e-9);
                    prop_assert!(t.time_to_go_s > 0.0);
                }
            }
        }
    }
}
