//! Checking a [`Scenario`] before it runs: every value the simulation relies
//! on, with the sanity limits, naming the offending value by a typed
//! [`ScenarioField`]. File formats name their own keys for each field (the
//! scenario TOML in `wellclear-io`, the Monte Carlo configuration in
//! `wellclear-mc`).

use wellclear_core::assessment::AssessmentError;
use wellclear_core::frame::GuidanceFrame;
use wellclear_core::guidance::GuidanceError;
use wellclear_core::planner::PlanError;
use wellclear_core::vehicle::{Vehicle, VehicleError};

use wellclear_sense::SensorKind;

use crate::scenario::{ObstacleConfig, ObstacleMotion, Scenario};

/// Largest accepted position component, m (10 000 km): beyond it the
/// arithmetic loses metres and squares approach overflow.
pub const MAX_POSITION_M: f64 = 1e7;
/// Largest accepted speed component, m/s.
pub const MAX_SPEED_MPS: f64 = 1e4;
/// Largest accepted mean wind component, m/s (a jet stream is 100).
pub const MAX_WIND_SPEED_MPS: f64 = 100.0;
/// Largest accepted gust standard deviation, m/s (MIL-F-8785C's severe
/// low-altitude turbulence is under 7).
pub const MAX_GUST_SIGMA_MPS: f64 = 30.0;
/// Largest accepted gust length scale, m.
pub const MAX_GUST_LENGTH_M: f64 = 1e5;
/// Largest accepted safe distance, m.
pub const MAX_SAFE_DISTANCE_M: f64 = 1e6;
/// Smallest accepted safe distance, m (1 mm): smaller than any object a
/// sensor resolves; at 10⁻³⁰⁰ m the ellipsoid's metric `1/d²` overflows.
pub const MIN_SAFE_DISTANCE_M: f64 = 1e-3;
/// Smallest accepted obstacle wingspan, m (a small drone's 10 cm).
pub const MIN_WINGSPAN_M: f64 = 0.1;
/// Largest accepted obstacle wingspan, m (an airliner spans 80 m).
pub const MAX_WINGSPAN_M: f64 = 1000.0;
/// Largest accepted simulation rate, Hz.
pub const MAX_RATE_HZ: f64 = 1e4;
/// Smallest accepted simulation rate, Hz: below it one step spans more than
/// a second of flight and the monitors, which sample each step, step over
/// encounters.
pub const MIN_RATE_HZ: f64 = 1.0;
/// Largest accepted number of simulation steps (max time × rate).
pub const MAX_STEPS: f64 = 1e8;
/// Largest accepted seed, `2⁶³ − 1` (`i64::MAX`): every seed — a scenario's
/// `sensor.seed`, `run --seed`, a Monte Carlo master or derived seed — is an
/// integer in `[0, MAX_SEED]`, so it is a TOML integer and round-trips
/// through `summary.json`, scenario files and `--set`.
///
/// ```
/// assert_eq!(wellclear_sim::scenario::MAX_SEED, i64::MAX as u64);
/// ```
pub const MAX_SEED: u64 = i64::MAX as u64;
/// Accepted range of the floor on the time to go in the gains, s. Below
/// 1 ms the gains (∝ 1/t_go²) exceed 10⁶ s⁻² and one noisy measurement next
/// to a waypoint commands millions of m/s² (at 10⁻³⁰⁰ s, 10¹¹ m/s² and a
/// cost of 10¹⁹); above 1000 s the gains vanish and the guidance does
/// nothing within any encounter.
pub const TIME_TO_GO_FLOOR_RANGE_S: (f64, f64) = (1e-3, 1e3);
/// Largest accepted criticality horizon `t_safe` and escape lead time, s
/// (10⁴ s, 2.8 h): longer than any encounter the simulator is meant for;
/// larger values change nothing but the range of the arithmetic.
pub const MAX_HORIZON_S: f64 = 1e4;

/// A value of a [`Scenario`]. `Display` gives its path in the `Scenario`
/// struct; files name it by their own keys.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum ScenarioField {
    /// `planner.law`.
    GuidanceLaw,
    /// `planner.guidance.min_time_to_go_s`.
    MinTimeToGo,
    /// `planner.assessment.t_safe_s`.
    SafeTime,
    /// `planner.assessment.inflation`.
    Inflation,
    /// `planner.assessment.escape_lead_time_s`.
    EscapeLeadTime,
    /// `planner.assessment.release_margin`.
    ReleaseMargin,
    /// `planner.assessment.safe_time_factor`.
    SafeTimeFactor,
    /// `simulation.rate_hz`.
    SimulationRate,
    /// `simulation.max_time_s`.
    MaxTime,
    /// The list of sensors as a whole (empty, or `paper` combined).
    Sensors,
    /// Field `field` (as files name it: `rate_hz`, `nacp`, …) of sensor
    /// `index`.
    Sensor {
        /// The sensor's position in the list.
        index: usize,
        /// The field.
        field: &'static str,
    },
    /// `sensing.tracker.<field>`.
    Tracker(&'static str),
    /// `sensing.seed`.
    SensorSeed,
    /// `ownship.position_ned_m`.
    OwnshipPosition,
    /// `ownship.velocity_ned_mps`.
    OwnshipVelocity,
    /// `destination.position_ned_m`.
    DestinationPosition,
    /// `destination.arrival_tolerance_m`.
    ArrivalTolerance,
    /// Obstacle `i` as a whole.
    Obstacle(usize),
    /// `obstacles[i].id`.
    ObstacleId(usize),
    /// The initial position of obstacle `i` (constant velocity).
    ObstaclePosition(usize),
    /// The velocity of obstacle `i` (constant velocity).
    ObstacleVelocity(usize),
    /// The sampled path of obstacle `i`.
    ObstaclePath(usize),
    /// `obstacles[i].safety`.
    ObstacleSafeDistance(usize),
    /// `obstacles[i].wingspan_m`.
    ObstacleWingspan(usize),
    /// `planner.assessment.uncertainty.<field>`.
    Uncertainty(&'static str),
    /// `vehicle.<field>`: a setting of the ownship's vehicle.
    Vehicle(&'static str),
    /// `wind.mean_ned_mps`.
    WindMean,
    /// `wind.gust_sigma_mps`.
    WindGustSigma,
    /// `wind.gust_length_m`.
    WindGustLength,
}

impl std::fmt::Display for ScenarioField {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::GuidanceLaw => f.write_str("planner.law"),
            Self::MinTimeToGo => f.write_str("planner.guidance.min_time_to_go_s"),
            Self::SafeTime => f.write_str("planner.assessment.t_safe_s"),
            Self::Inflation => f.write_str("planner.assessment.inflation"),
            Self::EscapeLeadTime => f.write_str("planner.assessment.escape_lead_time_s"),
            Self::ReleaseMargin => f.write_str("planner.assessment.release_margin"),
            Self::SafeTimeFactor => f.write_str("planner.assessment.safe_time_factor"),
            Self::SimulationRate => f.write_str("simulation.rate_hz"),
            Self::MaxTime => f.write_str("simulation.max_time_s"),
            Self::Sensors => f.write_str("sensing.sensors"),
            Self::Sensor { index, field } => write!(f, "sensing.sensors[{index}].{field}"),
            Self::Tracker(field) => write!(f, "sensing.tracker.{field}"),
            Self::SensorSeed => f.write_str("sensing.seed"),
            Self::OwnshipPosition => f.write_str("ownship.position_ned_m"),
            Self::OwnshipVelocity => f.write_str("ownship.velocity_ned_mps"),
            Self::DestinationPosition => f.write_str("destination.position_ned_m"),
            Self::ArrivalTolerance => f.write_str("destination.arrival_tolerance_m"),
            Self::Obstacle(i) => write!(f, "obstacles[{i}]"),
            Self::ObstacleId(i) => write!(f, "obstacles[{i}].id"),
            Self::ObstaclePosition(i) => write!(f, "obstacles[{i}].motion.position_ned_m"),
            Self::ObstacleVelocity(i) => write!(f, "obstacles[{i}].motion.velocity_ned_mps"),
            Self::ObstaclePath(i) => write!(f, "obstacles[{i}].motion.path"),
            Self::ObstacleSafeDistance(i) => write!(f, "obstacles[{i}].safety"),
            Self::ObstacleWingspan(i) => write!(f, "obstacles[{i}].wingspan_m"),
            Self::Uncertainty(field) => write!(f, "planner.assessment.uncertainty.{field}"),
            Self::Vehicle(field) => write!(f, "vehicle.{field}"),
            Self::WindMean => f.write_str("wind.mean_ned_mps"),
            Self::WindGustSigma => f.write_str("wind.gust_sigma_mps"),
            Self::WindGustLength => f.write_str("wind.gust_length_m"),
        }
    }
}

/// An invalid scenario value: which one, and why.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("{field}: {reason}")]
pub struct ScenarioError {
    /// The value.
    pub field: ScenarioField,
    /// Why it is rejected.
    pub reason: String,
}

impl ScenarioError {
    /// An error for `field`.
    pub fn new(field: ScenarioField, reason: impl Into<String>) -> Self {
        Self {
            field,
            reason: reason.into(),
        }
    }

    /// The error of invalid planner options, on the field it concerns, with
    /// the core's reason.
    fn of_planner(error: PlanError) -> Self {
        match error {
            PlanError::Guidance(e @ GuidanceError::InvalidMinimumTimeToGo(_)) => {
                Self::new(ScenarioField::MinTimeToGo, e.to_string())
            }
            PlanError::Options { source } => {
                let field = match source {
                    AssessmentError::InvalidSafeTime(_) => ScenarioField::SafeTime,
                    AssessmentError::InvalidInflation(_) => ScenarioField::Inflation,
                    AssessmentError::InvalidEscapeLeadTime(_) => ScenarioField::EscapeLeadTime,
                    AssessmentError::InvalidReleaseMargin(_) => ScenarioField::ReleaseMargin,
                    AssessmentError::InvalidSafeTimeFactor(_) => ScenarioField::SafeTimeFactor,
                    AssessmentError::InvalidConfidenceSigmas(_) => {
                        ScenarioField::Uncertainty("confidence_sigmas")
                    }
                    AssessmentError::InvalidProbabilityThreshold(_) => {
                        ScenarioField::Uncertainty("probability_threshold")
                    }
                    _ => ScenarioField::GuidanceLaw,
                };
                Self::new(field, source.to_string())
            }
            other => Self::new(ScenarioField::GuidanceLaw, other.to_string()),
        }
    }
}

/// A questionable but runnable scenario value. `Display` gives the message,
/// which names the obstacle concerned.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ScenarioWarning {
    /// The value.
    pub field: ScenarioField,
    /// What is questionable.
    pub message: String,
}

impl std::fmt::Display for ScenarioWarning {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.message)
    }
}

fn check_finite(field: ScenarioField, values: &[f64]) -> Result<(), ScenarioError> {
    if values.iter().all(|v| v.is_finite()) {
        Ok(())
    } else {
        Err(ScenarioError::new(field, "must be finite (no nan or inf)"))
    }
}

fn check_bounded(field: ScenarioField, values: &[f64], limit: f64) -> Result<(), ScenarioError> {
    check_finite(field, values)?;
    if values.iter().all(|v| v.abs() <= limit) {
        Ok(())
    } else {
        Err(ScenarioError::new(
            field,
            format!("components must be within ±{limit:e}"),
        ))
    }
}

/// "`rate` Hz is `above|below` the limit of `limit` Hz`why`".
fn rate_beyond(
    field: ScenarioField,
    rate_hz: f64,
    side: &str,
    limit_hz: f64,
    why: &str,
) -> ScenarioError {
    ScenarioError::new(
        field,
        format!("{rate_hz} Hz is {side} the limit of {limit_hz} Hz{why}"),
    )
}

fn check_positive(field: ScenarioField, value: f64) -> Result<(), ScenarioError> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(ScenarioError::new(
            field,
            format!("must be finite and > 0, got {value}"),
        ))
    }
}

/// A limit as people write it: `0.001`, `1000`, `0`; `1e-300`, `1e6` beyond.
fn limit_text(value: f64) -> String {
    if value == 0.0 || (1e-3..1e5).contains(&value.abs()) {
        format!("{value}")
    } else {
        format!("{value:e}")
    }
}

/// `value` within `[lo, hi]` (in `unit`), named by `field`.
fn check_within(
    field: ScenarioField,
    value: f64,
    (lo, hi): (f64, f64),
    unit: &str,
) -> Result<(), ScenarioError> {
    if (lo..=hi).contains(&value) {
        Ok(())
    } else {
        Err(ScenarioError::new(
            field,
            format!(
                "must be within [{}, {}] {unit}, got {}",
                limit_text(lo),
                limit_text(hi),
                limit_text(value)
            ),
        ))
    }
}

/// The problem with safe distances `[d_x, d_y, d_z]`, m, if any: each must
/// be finite and within [[`MIN_SAFE_DISTANCE_M`], [`MAX_SAFE_DISTANCE_M`]].
/// The one rule of safe distances, for files that check them before they
/// build the ellipsoid.
///
/// ```
/// use wellclear_sim::validation::safe_distance_problem;
/// assert_eq!(safe_distance_problem([300.0, 250.0, 250.0]), None);
/// assert_eq!(
///     safe_distance_problem([300.0, 1e-300, 250.0]).unwrap(),
///     "y safe distance 1e-300 m is too small: must be at least 1e-3 m"
/// );
/// ```
pub fn safe_distance_problem(axes_m: [f64; 3]) -> Option<String> {
    axes_m.iter().zip(["x", "y", "z"]).find_map(|(&d, axis)| {
        if !(d.is_finite() && d > 0.0) {
            Some(format!(
                "{axis} safe distance must be finite and > 0, got {d}"
            ))
        } else if d < MIN_SAFE_DISTANCE_M {
            Some(format!(
                "{axis} safe distance {d:e} m is too small: must be at least {MIN_SAFE_DISTANCE_M:e} m"
            ))
        } else if d > MAX_SAFE_DISTANCE_M {
            Some(format!(
                "{axis} safe distance {d:e} m is too large: must be at most {MAX_SAFE_DISTANCE_M:e} m"
            ))
        } else {
            None
        }
    })
}

impl Scenario {
    /// Checks every value the simulation relies on; returns warnings for
    /// questionable but runnable values (an obstacle that starts inside its
    /// ellipsoid). The planner's options are checked by
    /// [`PlannerOptions::validate`](wellclear_core::planner::PlannerOptions::validate),
    /// the one place of their rules.
    pub fn validate(&self) -> Result<Vec<ScenarioWarning>, ScenarioError> {
        self.planner.validate().map_err(ScenarioError::of_planner)?;
        self.validate_planner_bounds()?;
        self.validate_timing()?;
        self.validate_ownship_and_destination()?;
        self.validate_wind()?;
        self.validate_vehicle()?;
        let mut warnings = Vec::new();
        for (i, obstacle) in self.obstacles.iter().enumerate() {
            self.validate_obstacle(i, obstacle)?;
            warnings.extend(self.starts_inside(i, obstacle));
            warnings.extend(self.arrives_inside(i, obstacle));
        }
        Ok(warnings)
    }

    /// The sanity limits of the planner's options, beyond the core's domain
    /// checks (which accept any positive floor or horizon).
    fn validate_planner_bounds(&self) -> Result<(), ScenarioError> {
        use ScenarioField::*;
        let assessment = &self.planner.assessment;
        check_within(
            MinTimeToGo,
            self.planner.guidance.min_time_to_go_s,
            TIME_TO_GO_FLOOR_RANGE_S,
            "s",
        )?;
        check_within(SafeTime, assessment.t_safe_s, (0.0, MAX_HORIZON_S), "s")?;
        check_within(
            EscapeLeadTime,
            assessment.escape_lead_time_s,
            (0.0, MAX_HORIZON_S),
            "s",
        )
    }

    /// The simulation and sensor rates, the stop time and the noise.
    fn validate_timing(&self) -> Result<(), ScenarioError> {
        use ScenarioField::*;
        let simulation_hz = self.simulation.rate_hz;
        check_positive(SimulationRate, simulation_hz)?;
        if simulation_hz > MAX_RATE_HZ {
            return Err(rate_beyond(
                SimulationRate,
                simulation_hz,
                "above",
                MAX_RATE_HZ,
                "",
            ));
        }
        if simulation_hz < MIN_RATE_HZ {
            return Err(rate_beyond(
                SimulationRate,
                simulation_hz,
                "below",
                MIN_RATE_HZ,
                "",
            ));
        }
        if let Some(max) = self.simulation.max_time_s {
            check_positive(MaxTime, max)?;
        }
        self.validate_sensing()
    }

    /// The wind within the sanity limits.
    fn validate_wind(&self) -> Result<(), ScenarioError> {
        use ScenarioField::*;
        let wind = &self.wind;
        if !wind
            .mean_ned_mps
            .iter()
            .all(|v| v.is_finite() && v.abs() <= MAX_WIND_SPEED_MPS)
        {
            return Err(ScenarioError::new(
                WindMean,
                format!("each component must be finite and within ±{MAX_WIND_SPEED_MPS} m/s"),
            ));
        }
        check_within(
            WindGustSigma,
            wind.gust_sigma_mps,
            (0.0, MAX_GUST_SIGMA_MPS),
            "m/s",
        )?;
        if !(wind.gust_length_m > 0.0 && wind.gust_length_m <= MAX_GUST_LENGTH_M) {
            return Err(ScenarioError::new(
                WindGustLength,
                format!(
                    "{} must be in (0, {MAX_GUST_LENGTH_M}] m",
                    wind.gust_length_m
                ),
            ));
        }
        Ok(())
    }

    /// The vehicle's settings, and the initial state inside its envelope in
    /// the mean wind.
    fn validate_vehicle(&self) -> Result<(), ScenarioError> {
        match Vehicle::try_new(&self.vehicle, &self.ownship, &self.wind.mean_ned_mps) {
            Ok(_) => Ok(()),
            Err(VehicleError::Setting { key, value, reason }) => Err(ScenarioError::new(
                ScenarioField::Vehicle(key),
                format!("{value} {reason}"),
            )),
            Err(e @ VehicleError::Envelope { .. }) => Err(ScenarioError::new(
                ScenarioField::OwnshipVelocity,
                format!("{e} of the {} vehicle", self.vehicle.model()),
            )),
        }
    }

    /// The sensors (each within its domain, rates at most the simulation
    /// rate, `paper` only alone), the tracker and the seed.
    fn validate_sensing(&self) -> Result<(), ScenarioError> {
        use ScenarioField::*;
        let sensing = &self.sensing;
        if sensing.sensors.is_empty() {
            return Err(ScenarioError::new(Sensors, "needs at least one sensor"));
        }
        if sensing.sensors.len() > 1
            && sensing.as_paper().is_none()
            && sensing
                .sensors
                .iter()
                .any(|s| s.kind() == SensorKind::Paper)
        {
            return Err(ScenarioError::new(
                Sensors,
                "the paper sensor hands the planner its measurements directly and cannot be combined with other sensors",
            ));
        }
        for (index, sensor) in sensing.sensors.iter().enumerate() {
            sensor.validate(self.simulation.rate_hz).map_err(|e| {
                ScenarioError::new(
                    Sensor {
                        index,
                        field: e.field,
                    },
                    e.reason,
                )
            })?;
        }
        sensing
            .tracker
            .validate()
            .map_err(|e| ScenarioError::new(Tracker(e.field), e.reason))?;
        if sensing.seed > MAX_SEED {
            return Err(ScenarioError::new(
                SensorSeed,
                format!(
                    "{} is above the limit of {MAX_SEED} (2^63 - 1)",
                    sensing.seed
                ),
            ));
        }
        Ok(())
    }

    /// The ownship's state, the destination, and the number of steps the
    /// run may take.
    fn validate_ownship_and_destination(&self) -> Result<(), ScenarioError> {
        use ScenarioField::*;
        let (own, destination) = (&self.ownship, &self.destination);
        check_bounded(
            OwnshipPosition,
            own.position_ned_m.coords.as_slice(),
            MAX_POSITION_M,
        )?;
        check_bounded(
            OwnshipVelocity,
            own.velocity_ned_mps.as_slice(),
            MAX_SPEED_MPS,
        )?;
        check_bounded(
            DestinationPosition,
            destination.position_ned_m.coords.as_slice(),
            MAX_POSITION_M,
        )?;
        match self.planner.frame {
            GuidanceFrame::World => {
                if !(own.velocity_ned_mps.x > 0.0) {
                    return Err(ScenarioError::new(
                        OwnshipVelocity,
                        format!(
                            "forward (x) speed must be > 0 in the world frame, got {}",
                            own.velocity_ned_mps.x
                        ),
                    ));
                }
                if !(destination.position_ned_m.x > own.position_ned_m.x) {
                    return Err(ScenarioError::new(
                        DestinationPosition,
                        format!(
                            "must be ahead of the ownship in x in the world frame ({} m is not > {} m; frame = \"leg\" flies any heading)",
                            destination.position_ned_m.x, own.position_ned_m.x
                        ),
                    ));
                }
            }
            GuidanceFrame::Leg => {
                self.mission_frame()
                    .map_err(|e| ScenarioError::new(DestinationPosition, e.to_string()))?;
                let forward_mps = self.planner_from_ned_vector(&own.velocity_ned_mps).x;
                if !(forward_mps > 0.0) {
                    return Err(ScenarioError::new(
                        OwnshipVelocity,
                        format!(
                            "speed along the leg to the destination must be > 0, got {forward_mps}"
                        ),
                    ));
                }
            }
        }
        check_positive(ArrivalTolerance, destination.arrival_tolerance_m)?;
        check_within(
            ArrivalTolerance,
            destination.arrival_tolerance_m,
            (0.0, MAX_POSITION_M),
            "m",
        )?;
        let steps = self.max_time_s() * self.simulation.rate_hz;
        if !(steps <= MAX_STEPS) {
            return Err(ScenarioError::new(
                MaxTime,
                format!(
                    "the run would take {steps:.3e} steps, more than {MAX_STEPS:e}; lower max_time_s or rate_hz"
                ),
            ));
        }
        Ok(())
    }

    /// Obstacle `i`: its motion within the limits, its safe distances and a
    /// unique, non-empty id.
    fn validate_obstacle(&self, i: usize, obstacle: &ObstacleConfig) -> Result<(), ScenarioError> {
        if !(obstacle.wingspan_m.is_finite()
            && (MIN_WINGSPAN_M..=MAX_WINGSPAN_M).contains(&obstacle.wingspan_m))
        {
            return Err(ScenarioError::new(
                ScenarioField::ObstacleWingspan(i),
                format!(
                    "{} m: must be within [{MIN_WINGSPAN_M}, {MAX_WINGSPAN_M}] m",
                    obstacle.wingspan_m
                ),
            ));
        }
        match &obstacle.motion {
            ObstacleMotion::ConstantVelocity {
                position_ned_m,
                velocity_ned_mps,
            } => {
                check_bounded(
                    ScenarioField::ObstaclePosition(i),
                    position_ned_m.coords.as_slice(),
                    MAX_POSITION_M,
                )?;
                check_bounded(
                    ScenarioField::ObstacleVelocity(i),
                    velocity_ned_mps.as_slice(),
                    MAX_SPEED_MPS,
                )?;
            }
            ObstacleMotion::Path(path) => {
                // Samples are finite by construction; check the bounds.
                let within = |values: &[f64], limit: f64| values.iter().all(|v| v.abs() <= limit);
                let inside = path
                    .positions_ned_m()
                    .iter()
                    .all(|p| within(p.coords.as_slice(), MAX_POSITION_M))
                    && path
                        .velocities_ned_mps()
                        .iter()
                        .all(|v| within(v.as_slice(), MAX_SPEED_MPS));
                if !inside {
                    return Err(ScenarioError::new(
                        ScenarioField::ObstaclePath(i),
                        format!(
                            "positions must be within ±{MAX_POSITION_M:e} m and speeds within ±{MAX_SPEED_MPS:e} m/s"
                        ),
                    ));
                }
            }
        }
        if let Some(problem) = safe_distance_problem(obstacle.safety.semi_axes_m().into()) {
            return Err(ScenarioError::new(
                ScenarioField::ObstacleSafeDistance(i),
                problem,
            ));
        }
        if obstacle.id.trim().is_empty() {
            return Err(ScenarioError::new(
                ScenarioField::ObstacleId(i),
                "must not be empty",
            ));
        }
        if let Some(j) = self.obstacles[..i].iter().position(|o| o.id == obstacle.id) {
            return Err(ScenarioError::new(
                ScenarioField::ObstacleId(i),
                format!("\"{}\" is already used by obstacle {j}", obstacle.id),
            ));
        }
        Ok(())
    }

    /// The warning for obstacle `i` if the ownship starts inside its
    /// ellipsoid.
    fn starts_inside(&self, i: usize, obstacle: &ObstacleConfig) -> Option<ScenarioWarning> {
        let relative_position_m = self
            .planner_from_ned_vector(&(obstacle.position_at(0.0) - self.ownship.position_ned_m));
        let normalized = obstacle.safety.normalized_distance(&relative_position_m);
        (normalized < 1.0).then(|| ScenarioWarning {
            field: ScenarioField::Obstacle(i),
            message: format!(
                "obstacle {i} (\"{}\") starts with the ownship inside its safety ellipsoid (normalized separation {normalized:.3})",
                obstacle.id
            ),
        })
    }

    /// The warning for obstacle `i` if the destination lies inside its
    /// ellipsoid when the ownship nominally arrives (at constant forward
    /// speed, [`Scenario::nominal_flight_time_s`]): the guidance cannot
    /// both reach the destination and stay clear.
    fn arrives_inside(&self, i: usize, obstacle: &ObstacleConfig) -> Option<ScenarioWarning> {
        let arrival_s = self.nominal_flight_time_s();
        let relative_position_m = self.planner_from_ned_vector(
            &(obstacle.position_at(arrival_s) - self.destination.position_ned_m),
        );
        let normalized = obstacle.safety.normalized_distance(&relative_position_m);
        let when = if obstacle.is_moving() {
            format!(" when the ownship nominally arrives (t = {arrival_s:.1} s)")
        } else {
            String::new()
        };
        (normalized < 1.0).then(|| ScenarioWarning {
            field: ScenarioField::Obstacle(i),
            message: format!(
                "the destination lies inside the safety ellipsoid of obstacle {i} (\"{}\"){when} (normalized separation {normalized:.3}): the ownship cannot reach it and stay clear",
                obstacle.id
            ),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scenario::tests::{scenario, set_obstacle};
    use nalgebra::{Point3, Vector3};
    use wellclear_core::ellipsoid::SafetyEllipsoid;
    use wellclear_sense::config::{PaperSensor, SensorConfig};

    /// The settings of the scenario's paper sensor.
    fn paper(s: &mut Scenario) -> &mut PaperSensor {
        match &mut s.sensing.sensors[0] {
            SensorConfig::Paper(paper) => paper,
            other => panic!("not the paper sensor: {other:?}"),
        }
    }

    #[test]
    fn a_sensor_list_is_checked_as_a_whole_and_each_sensor_by_field() {
        use wellclear_sense::SensorKind;
        let mut s = scenario();
        s.sensing.sensors.clear();
        assert_eq!(s.validate().unwrap_err().field, ScenarioField::Sensors);
        let mut s = scenario();
        s.sensing
            .sensors
            .push(SensorConfig::default_of(SensorKind::Camera));
        assert_eq!(s.validate().unwrap_err().field, ScenarioField::Sensors);
        let mut s = scenario();
        let camera = wellclear_sense::config::CameraSensor {
            azimuth_field_deg: 400.0,
            ..Default::default()
        };
        s.sensing.sensors = vec![
            SensorConfig::default_of(SensorKind::Adsb),
            SensorConfig::Camera(camera),
        ];
        let error = s.validate().unwrap_err();
        assert_eq!(
            error.field,
            ScenarioField::Sensor {
                index: 1,
                field: "azimuth_field_deg"
            }
        );
        assert_eq!(
            error.to_string(),
            "sensing.sensors[1].azimuth_field_deg: 400°: a field of regard must be in (0°, 360°]"
        );
        s.sensing.sensors.pop();
        s.sensing.tracker.confirm_hits = 0;
        assert_eq!(
            s.validate().unwrap_err().field,
            ScenarioField::Tracker("confirm_hits")
        );
    }

    #[test]
    fn valid_scenario_passes() {
        assert_eq!(scenario().validate(), Ok(vec![]));
        assert_eq!(scenario().nominal_flight_time_s(), 250.0);
        assert_eq!(scenario().max_time_s(), 510.0);
    }

    #[test]
    fn each_bad_value_names_its_field() {
        type Mutation = Box<dyn Fn(&mut Scenario)>;
        let cases: Vec<(ScenarioField, Mutation)> = vec![
            (
                ScenarioField::MinTimeToGo,
                Box::new(|s| s.planner.guidance.min_time_to_go_s = 0.0),
            ),
            (
                ScenarioField::SafeTime,
                Box::new(|s| s.planner.assessment.t_safe_s = -1.0),
            ),
            (
                ScenarioField::Inflation,
                Box::new(|s| s.planner.assessment.inflation = 1.0),
            ),
            (
                ScenarioField::EscapeLeadTime,
                Box::new(|s| s.planner.assessment.escape_lead_time_s = f64::NAN),
            ),
            (
                ScenarioField::SimulationRate,
                Box::new(|s| s.simulation.rate_hz = 0.0),
            ),
            (
                ScenarioField::SimulationRate,
                Box::new(|s| s.simulation.rate_hz = 1e6),
            ),
            (
                ScenarioField::MaxTime,
                Box::new(|s| s.simulation.max_time_s = Some(1e9)),
            ),
            (
                ScenarioField::OwnshipPosition,
                Box::new(|s| s.ownship.position_ned_m.x = 1e300),
            ),
            (
                ScenarioField::ObstacleVelocity(0),
                Box::new(|s| set_obstacle(s, [2500.0, 100.0, -100.0], [0.0, 1e5, 0.0])),
            ),
            (
                ScenarioField::MaxTime,
                Box::new(|s| s.simulation.max_time_s = Some(-1.0)),
            ),
            (
                ScenarioField::Sensor {
                    index: 0,
                    field: "rate_hz",
                },
                Box::new(|s| paper(s).rate_hz = 100.0),
            ),
            (
                ScenarioField::Sensor {
                    index: 0,
                    field: "rate_hz",
                },
                Box::new(|s| paper(s).rate_hz = f64::NAN),
            ),
            (
                ScenarioField::Sensor {
                    index: 0,
                    field: "position_sigma_m",
                },
                Box::new(|s| paper(s).position_sigma_m = -1.0),
            ),
            (
                ScenarioField::Sensor {
                    index: 0,
                    field: "velocity_sigma_mps",
                },
                Box::new(|s| paper(s).velocity_sigma_mps = f64::INFINITY),
            ),
            (
                ScenarioField::SensorSeed,
                Box::new(|s| s.sensing.seed = MAX_SEED + 1),
            ),
            (
                ScenarioField::OwnshipVelocity,
                Box::new(|s| s.ownship.velocity_ned_mps.x = 0.0),
            ),
            (
                ScenarioField::OwnshipPosition,
                Box::new(|s| s.ownship.position_ned_m.y = f64::NAN),
            ),
            (
                ScenarioField::DestinationPosition,
                Box::new(|s| s.destination.position_ned_m.x = -5.0),
            ),
            (
                ScenarioField::ArrivalTolerance,
                Box::new(|s| s.destination.arrival_tolerance_m = 0.0),
            ),
            (
                ScenarioField::ObstaclePosition(0),
                Box::new(|s| set_obstacle(s, [2500.0, 100.0, f64::NAN], [0.0; 3])),
            ),
            (
                ScenarioField::ObstacleVelocity(0),
                Box::new(|s| set_obstacle(s, [2500.0, 100.0, -100.0], [f64::INFINITY, 0.0, 0.0])),
            ),
            (
                ScenarioField::ObstacleId(1),
                Box::new(|s| s.obstacles.push(s.obstacles[0].clone())),
            ),
            // The sanity limits (issue 7, findings 7, 10 and 15).
            (
                ScenarioField::MinTimeToGo,
                Box::new(|s| s.planner.guidance.min_time_to_go_s = 1e-300),
            ),
            (
                ScenarioField::MinTimeToGo,
                Box::new(|s| s.planner.guidance.min_time_to_go_s = 1e4),
            ),
            (
                ScenarioField::SafeTime,
                Box::new(|s| s.planner.assessment.t_safe_s = 1e9),
            ),
            (
                ScenarioField::EscapeLeadTime,
                Box::new(|s| s.planner.assessment.escape_lead_time_s = 1e9),
            ),
            (
                ScenarioField::SimulationRate,
                Box::new(|s| s.simulation.rate_hz = 0.001),
            ),
            (
                ScenarioField::Sensor {
                    index: 0,
                    field: "position_sigma_m",
                },
                Box::new(|s| paper(s).position_sigma_m = 1e300),
            ),
            (
                ScenarioField::Sensor {
                    index: 0,
                    field: "velocity_sigma_mps",
                },
                Box::new(|s| paper(s).velocity_sigma_mps = 1e300),
            ),
            (
                ScenarioField::ArrivalTolerance,
                Box::new(|s| s.destination.arrival_tolerance_m = 1e300),
            ),
            (
                ScenarioField::ObstacleSafeDistance(0),
                Box::new(|s| {
                    s.obstacles[0].safety =
                        SafetyEllipsoid::try_new(Vector3::new(300.0, 1e-6, 250.0)).unwrap();
                }),
            ),
        ];
        for (field, mutate) in cases {
            let mut s = scenario();
            mutate(&mut s);
            assert_eq!(s.validate().unwrap_err().field, field);
        }
    }

    #[test]
    fn starting_inside_an_ellipsoid_is_a_warning() {
        let mut s = scenario();
        s.obstacles[0].motion = ObstacleMotion::ConstantVelocity {
            position_ned_m: Point3::new(100.0, 0.0, 0.0),
            velocity_ned_mps: Vector3::zeros(),
        };
        let warnings = s.validate().unwrap();
        assert_eq!(warnings.len(), 1);
        assert_eq!(warnings[0].field, ScenarioField::Obstacle(0));
        assert!(
            warnings[0]
                .to_string()
                .starts_with("obstacle 0 (\"a\") starts with the ownship inside")
        );
    }

    #[test]
    fn the_limits_are_inclusive_and_say_why() {
        let mut s = scenario();
        s.planner.guidance.min_time_to_go_s = 1e-3;
        paper(&mut s).position_sigma_m = wellclear_sense::config::MAX_SIGMA_M;
        s.simulation.rate_hz = MIN_RATE_HZ;
        paper(&mut s).rate_hz = MIN_RATE_HZ;
        assert_eq!(s.validate(), Ok(vec![]));
        paper(&mut s).rate_hz = wellclear_sense::config::MIN_RATE_HZ;
        assert_eq!(s.validate(), Ok(vec![]));
        s.planner.guidance.min_time_to_go_s = 1e-300;
        assert_eq!(
            s.validate().unwrap_err().reason,
            "must be within [0.001, 1000] s, got 1e-300"
        );
        // Regression (review of issue 7): a sensor at 10⁻⁹ Hz passed and the
        // run flew on its first measurement.
        let mut s = scenario();
        paper(&mut s).rate_hz = 1e-9;
        let error = s.validate().unwrap_err();
        assert_eq!(
            error.field,
            ScenarioField::Sensor {
                index: 0,
                field: "rate_hz"
            }
        );
        assert_eq!(
            error.reason,
            "1e-9 Hz is below the limit of 0.01 Hz (a measurement every 100 s)"
        );
    }

    /// Issue 7, finding 11: a destination inside an ellipsoid warned
    /// nothing, and the run missed by 147 m at 174 m/s².
    #[test]
    fn a_destination_inside_an_ellipsoid_is_a_warning() {
        let mut s = scenario();
        set_obstacle(&mut s, [7900.0, 250.0, -10.0], [0.0; 3]);
        let warnings = s.validate().unwrap();
        assert_eq!(warnings.len(), 1, "{warnings:?}");
        assert_eq!(warnings[0].field, ScenarioField::Obstacle(0));
        assert!(
            warnings[0].message.starts_with(
                "the destination lies inside the safety ellipsoid of obstacle 0 (\"a\") (normalized"
            ),
            "{}",
            warnings[0]
        );
        // A moving obstacle: where it is when the ownship nominally arrives
        // (250 s), not where it starts.
        set_obstacle(
            &mut s,
            [7900.0 - 250.0 * 10.0, 250.0, -10.0],
            [10.0, 0.0, 0.0],
        );
        let warnings = s.validate().unwrap();
        assert_eq!(warnings.len(), 1, "{warnings:?}");
        assert!(
            warnings[0]
                .message
                .contains("when the ownship nominally arrives (t = 250.0 s)"),
            "{}",
            warnings[0]
        );
        set_obstacle(&mut s, [7900.0, 250.0, -10.0], [10.0, 0.0, 0.0]);
        assert_eq!(s.validate(), Ok(vec![]), "it has left by then");
    }
}
