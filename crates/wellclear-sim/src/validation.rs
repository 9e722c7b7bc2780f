//! Checking a [`Scenario`] before it runs: every value the simulation relies
//! on, with the sanity limits, naming the offending value by a typed
//! [`ScenarioField`]. File formats name their own keys for each field (the
//! scenario TOML in `wellclear-io`, the Monte Carlo configuration in
//! `wellclear-mc`).

use wellclear_core::assessment::AssessmentError;
use wellclear_core::guidance::GuidanceError;
use wellclear_core::planner::PlanError;

use crate::scenario::{ObstacleConfig, ObstacleMotion, Scenario};

/// Largest accepted position component, m (10 000 km): beyond it the
/// arithmetic loses metres and squares approach overflow.
pub const MAX_POSITION_M: f64 = 1e7;
/// Largest accepted speed component, m/s.
pub const MAX_SPEED_MPS: f64 = 1e4;
/// Largest accepted safe distance, m.
pub const MAX_SAFE_DISTANCE_M: f64 = 1e6;
/// Largest accepted simulation rate, Hz.
pub const MAX_RATE_HZ: f64 = 1e4;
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
    /// `simulation.rate_hz`.
    SimulationRate,
    /// `simulation.max_time_s`.
    MaxTime,
    /// `sensor.rate_hz`.
    SensorRate,
    /// `sensor.position_sigma_m`.
    PositionSigma,
    /// `sensor.velocity_sigma_mps`.
    VelocitySigma,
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
}

impl std::fmt::Display for ScenarioField {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::GuidanceLaw => f.write_str("planner.law"),
            Self::MinTimeToGo => f.write_str("planner.guidance.min_time_to_go_s"),
            Self::SafeTime => f.write_str("planner.assessment.t_safe_s"),
            Self::Inflation => f.write_str("planner.assessment.inflation"),
            Self::EscapeLeadTime => f.write_str("planner.assessment.escape_lead_time_s"),
            Self::SimulationRate => f.write_str("simulation.rate_hz"),
            Self::MaxTime => f.write_str("simulation.max_time_s"),
            Self::SensorRate => f.write_str("sensor.rate_hz"),
            Self::PositionSigma => f.write_str("sensor.position_sigma_m"),
            Self::VelocitySigma => f.write_str("sensor.velocity_sigma_mps"),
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

fn check_non_negative(field: ScenarioField, value: f64) -> Result<(), ScenarioError> {
    if value.is_finite() && value >= 0.0 {
        Ok(())
    } else {
        Err(ScenarioError::new(
            field,
            format!("must be finite and >= 0, got {value}"),
        ))
    }
}

impl Scenario {
    /// Checks every value the simulation relies on; returns warnings for
    /// questionable but runnable values (an obstacle that starts inside its
    /// ellipsoid). The planner's options are checked by
    /// [`PlannerOptions::validate`](wellclear_core::planner::PlannerOptions::validate),
    /// the one place of their rules.
    pub fn validate(&self) -> Result<Vec<ScenarioWarning>, ScenarioError> {
        self.planner.validate().map_err(ScenarioError::of_planner)?;
        self.validate_timing()?;
        self.validate_ownship_and_destination()?;
        let mut warnings = Vec::new();
        for (i, obstacle) in self.obstacles.iter().enumerate() {
            self.validate_obstacle(i, obstacle)?;
            warnings.extend(self.starts_inside(i, obstacle));
        }
        Ok(warnings)
    }

    /// The simulation and sensor rates, the stop time and the noise.
    fn validate_timing(&self) -> Result<(), ScenarioError> {
        use ScenarioField::*;
        check_positive(SimulationRate, self.simulation.rate_hz)?;
        if self.simulation.rate_hz > MAX_RATE_HZ {
            return Err(ScenarioError::new(
                SimulationRate,
                format!(
                    "{} Hz is above the limit of {MAX_RATE_HZ} Hz",
                    self.simulation.rate_hz
                ),
            ));
        }
        if let Some(max) = self.simulation.max_time_s {
            check_positive(MaxTime, max)?;
        }
        check_positive(SensorRate, self.sensor.rate_hz)?;
        if self.sensor.rate_hz > self.simulation.rate_hz {
            return Err(ScenarioError::new(
                SensorRate,
                format!(
                    "{} Hz is above the simulation rate {} Hz",
                    self.sensor.rate_hz, self.simulation.rate_hz
                ),
            ));
        }
        check_non_negative(PositionSigma, self.sensor.position_sigma_m)?;
        check_non_negative(VelocitySigma, self.sensor.velocity_sigma_mps)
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
        if !(own.velocity_ned_mps.x > 0.0) {
            return Err(ScenarioError::new(
                OwnshipVelocity,
                format!(
                    "forward (x) speed must be > 0, got {}",
                    own.velocity_ned_mps.x
                ),
            ));
        }
        check_bounded(
            DestinationPosition,
            destination.position_ned_m.coords.as_slice(),
            MAX_POSITION_M,
        )?;
        if !(destination.position_ned_m.x > own.position_ned_m.x) {
            return Err(ScenarioError::new(
                DestinationPosition,
                format!(
                    "must be ahead of the ownship in x ({} m is not > {} m)",
                    destination.position_ned_m.x, own.position_ned_m.x
                ),
            ));
        }
        check_positive(ArrivalTolerance, destination.arrival_tolerance_m)?;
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
        if obstacle.safety.semi_axes_m().max() > MAX_SAFE_DISTANCE_M {
            return Err(ScenarioError::new(
                ScenarioField::ObstacleSafeDistance(i),
                format!("must be at most {MAX_SAFE_DISTANCE_M:e} m"),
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
        let relative_position_m = obstacle.position_at(0.0) - self.ownship.position_ned_m;
        let normalized = obstacle.safety.normalized_distance(&relative_position_m);
        (normalized < 1.0).then(|| ScenarioWarning {
            field: ScenarioField::Obstacle(i),
            message: format!(
                "obstacle {i} (\"{}\") starts with the ownship inside its safety ellipsoid (normalized separation {normalized:.3})",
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
                ScenarioField::SensorRate,
                Box::new(|s| s.sensor.rate_hz = 100.0),
            ),
            (
                ScenarioField::SensorRate,
                Box::new(|s| s.sensor.rate_hz = f64::NAN),
            ),
            (
                ScenarioField::PositionSigma,
                Box::new(|s| s.sensor.position_sigma_m = -1.0),
            ),
            (
                ScenarioField::VelocitySigma,
                Box::new(|s| s.sensor.velocity_sigma_mps = f64::INFINITY),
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
}
