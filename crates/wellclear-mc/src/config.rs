//! The Monte Carlo configuration: everything a run depends on, its
//! validation, and its errors.

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};
use wellclear_core::assessment::AvoidanceShape;
use wellclear_core::ellipsoid::SafetyEllipsoid;
use wellclear_core::guidance::{GuidanceLaw, GuidanceOptions};
use wellclear_sim::SimError;
use wellclear_sim::scenario::{PathError, ScenarioField};

use crate::encounter::{
    Encounter, GeometricIntruder, GeometryRanges, IntruderSource, Mission, TrackBoundsConfig,
};
use crate::model::{EncounterModel, ModelError, ModelKind};
use crate::source::SourceName;

/// Errors of a Monte Carlo run.
#[derive(Debug, thiserror::Error)]
pub enum McError {
    /// The configuration is invalid: the key and the reason.
    #[error("{key}: {reason}")]
    Config {
        /// Configuration key.
        key: String,
        /// Why.
        reason: String,
    },
    /// A model file failed to parse.
    #[error(transparent)]
    Model(#[from] ModelError),
    /// An encounter's intruder path is invalid.
    #[error("encounter {index}: {source}")]
    Path {
        /// Encounter index.
        index: u64,
        /// Why.
        source: PathError,
    },
    /// A run failed.
    #[error("encounter {index}: {source}")]
    Sim {
        /// Encounter index.
        index: u64,
        /// Why.
        source: SimError,
    },
}

pub(crate) fn config_error(key: &str, reason: impl Into<String>) -> McError {
    McError::Config {
        key: key.to_owned(),
        reason: reason.into(),
    }
}

/// The configuration key that sets a field of the encounter scenarios
/// ([`McConfig::scenario`]): the one mapping from the simulator's fields to
/// this file's keys. The intruder's own values come from the encounter.
pub fn config_key(field: ScenarioField) -> &'static str {
    use ScenarioField::*;
    match field {
        GuidanceLaw => "guidance",
        MinTimeToGo => "min_time_to_go_s",
        SafeTime => "t_safe_s",
        Inflation => "inflation",
        SimulationRate => "rate_hz",
        SensorRate => "sensor.rate_hz",
        PositionSigma => "sensor.position_sigma_m",
        VelocitySigma => "sensor.velocity_sigma_mps",
        OwnshipPosition | OwnshipVelocity => "mission.speed_mps",
        MaxTime | DestinationPosition => "mission.mission_time_s",
        ObstacleSafeDistance(_) => "safe_distance_m",
        EscapeLeadTime | ArrivalTolerance | Obstacle(_) | ObstacleId(_) | ObstaclePosition(_)
        | ObstacleVelocity(_) | ObstaclePath(_) => "encounter",
    }
}

/// The sensor of the mitigated runs.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct McSensor {
    /// Measurement rate, Hz.
    pub rate_hz: f64,
    /// Position noise σ per axis, m.
    pub position_sigma_m: f64,
    /// Velocity noise σ per axis, m/s.
    pub velocity_sigma_mps: f64,
}

impl Default for McSensor {
    /// The paper's sensor: 15 Hz, σ = 5 m, exact velocities.
    fn default() -> Self {
        Self {
            rate_hz: 15.0,
            position_sigma_m: 5.0,
            velocity_sigma_mps: 0.0,
        }
    }
}

/// Everything a Monte Carlo run depends on. Thread count, sharding and the
/// output folder are not part of it: they do not change the results.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct McConfig {
    /// Number of encounters.
    pub encounters: u64,
    /// Intruder source.
    pub model: SourceName,
    /// Master seed.
    pub seed: u64,
    /// Guidance law of the mitigated runs (any law: `spn`, `sor` or
    /// `optimal(m=…, n=…)`).
    pub guidance: GuidanceLaw,
    /// Avoidance shapes, each flown as its own mitigated run of every
    /// encounter; the first is the primary result.
    pub shapes: Vec<AvoidanceShape>,
    /// Safe distances `[d_x, d_y, d_z]` of the intruder, m.
    pub safe_distance_m: [f64; 3],
    /// `t_safe`, s.
    pub t_safe_s: f64,
    /// Inflation of `d_safe`.
    pub inflation: f64,
    /// Time-to-go floor, s.
    pub min_time_to_go_s: f64,
    /// Guidance rate, Hz.
    pub rate_hz: f64,
    /// Sensor.
    pub sensor: McSensor,
    /// The ownship's mission.
    pub mission: Mission,
    /// Encounter geometry ranges.
    pub geometry: GeometryRanges,
    /// Intruders of the geometric source.
    pub geometric: GeometricIntruder,
    /// Rejection of model tracks (ignored by the geometric source).
    pub track_bounds: TrackBoundsConfig,
    /// Bootstrap resamples for the confidence intervals (≥ 1000).
    pub bootstrap_resamples: u64,
}

impl Default for McConfig {
    /// 1000 fixed-wing encounters, SPN, ellipsoid then sphere, ASTM F3442
    /// safe distances, the paper's guidance and sensor settings.
    fn default() -> Self {
        Self {
            encounters: 1000,
            model: SourceName::Model(ModelKind::Fwse),
            seed: 1,
            guidance: GuidanceLaw::ProportionalNavigation,
            shapes: vec![AvoidanceShape::Ellipsoid, AvoidanceShape::Sphere],
            safe_distance_m: [609.6, 609.6, 76.2],
            t_safe_s: 60.0,
            inflation: 0.01,
            min_time_to_go_s: GuidanceOptions::DEFAULT_MIN_TIME_TO_GO_S,
            rate_hz: 75.0,
            sensor: McSensor::default(),
            mission: Mission::default(),
            geometry: GeometryRanges::default(),
            geometric: GeometricIntruder::default(),
            track_bounds: TrackBoundsConfig::default(),
            bootstrap_resamples: 2000,
        }
    }
}

fn check_range(key: &str, range: [f64; 2]) -> Result<(), McError> {
    if range.iter().all(|v| v.is_finite()) && range[0] <= range[1] {
        Ok(())
    } else {
        Err(config_error(
            key,
            format!(
                "[{}, {}] must be finite with low <= high",
                range[0], range[1]
            ),
        ))
    }
}

impl McConfig {
    /// Checks every value; the simulator checks the rest per scenario.
    pub fn validate(&self) -> Result<(), McError> {
        if self.encounters == 0 {
            return Err(config_error("encounters", "must be at least 1"));
        }
        if self.shapes.is_empty() {
            return Err(config_error("shapes", "needs at least one shape"));
        }
        if self
            .shapes
            .iter()
            .enumerate()
            .any(|(i, s)| self.shapes[..i].contains(s))
        {
            return Err(config_error("shapes", "each shape at most once"));
        }
        SafetyEllipsoid::try_new(Vector3::from(self.safe_distance_m))
            .map_err(|e| config_error("safe_distance_m", e.to_string()))?;
        if self.bootstrap_resamples < 1000 {
            return Err(config_error("bootstrap_resamples", "must be at least 1000"));
        }
        if !(self.mission.speed_mps.is_finite() && self.mission.speed_mps > 0.0) {
            return Err(config_error("mission.speed_mps", "must be finite and > 0"));
        }
        if !(self.mission.mission_time_s.is_finite()
            && self.mission.mission_time_s > 0.0
            && self.mission.mission_time_s <= 1e5)
        {
            return Err(config_error(
                "mission.mission_time_s",
                "must be in (0, 1e5]",
            ));
        }
        check_range("geometry.cpa_time_s", self.geometry.cpa_time_s)?;
        check_range("geometry.hmd_m", self.geometry.hmd_m)?;
        check_range("geometry.vmd_m", self.geometry.vmd_m)?;
        check_range("geometry.approach_deg", self.geometry.approach_deg)?;
        check_range("geometric.speed_mps", self.geometric.speed_mps)?;
        check_range(
            "geometric.vertical_rate_mps",
            self.geometric.vertical_rate_mps,
        )?;
        self.track_bounds
            .validate()
            .map_err(|e| config_error(&format!("track_bounds.{}", e.field), e.reason))?;
        if self.geometry.hmd_m[0] < 0.0 {
            return Err(config_error(
                "geometry.hmd_m",
                "must be >= 0 (the side is random)",
            ));
        }
        let [t0, t1] = self.geometry.cpa_time_s;
        if t0 < 0.0 || t1 > self.mission.mission_time_s {
            return Err(config_error(
                "geometry.cpa_time_s",
                format!(
                    "must lie within the mission, [0, {}] s",
                    self.mission.mission_time_s
                ),
            ));
        }
        // The remaining values are checked by building one scenario.
        let probe = Encounter {
            index: 0,
            model: SourceName::Geometric,
            mission: self.mission,
            cpa_time_s: t0,
            hmd_m: 0.0,
            vmd_m: 0.0,
            approach_deg: 0.0,
            intruder_speed_mps: 0.0,
            sensor_seed: 0,
            rejected_tracks: 0,
            intruder: crate::encounter::Intruder::ConstantVelocity {
                position_ned_m: [1e4, 1e4, 0.0],
                velocity_ned_mps: [0.0; 3],
            },
        };
        let scenario = self.scenario(&probe, Some(self.shapes[0]))?;
        scenario
            .validate()
            .map_err(|e| config_error(config_key(e.field), e.reason))?;
        Ok(())
    }

    /// The intruder source; parses the embedded model file.
    pub fn source(&self) -> Result<IntruderSource, McError> {
        Ok(match self.model.model() {
            None => IntruderSource::Geometric(self.geometric),
            Some(kind) => IntruderSource::Model(
                kind,
                std::sync::Arc::new(EncounterModel::embedded(kind)?),
                self.track_bounds.rejection(kind),
            ),
        })
    }
}

/// A small, fast configuration for tests: 12 geometric encounters.
#[cfg(test)]
pub(crate) fn small() -> McConfig {
    McConfig {
        encounters: 12,
        model: SourceName::Geometric,
        ..McConfig::default()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_config_is_valid_and_bad_values_name_their_key() {
        assert!(McConfig::default().validate().is_ok());
        let cases: Vec<(&str, McConfig)> = vec![
            (
                "encounters",
                McConfig {
                    encounters: 0,
                    ..small()
                },
            ),
            (
                "shapes",
                McConfig {
                    shapes: vec![],
                    ..small()
                },
            ),
            (
                "shapes",
                McConfig {
                    shapes: vec![AvoidanceShape::Sphere, AvoidanceShape::Sphere],
                    ..small()
                },
            ),
            (
                "safe_distance_m",
                McConfig {
                    safe_distance_m: [1.0, -1.0, 1.0],
                    ..small()
                },
            ),
            (
                "bootstrap_resamples",
                McConfig {
                    bootstrap_resamples: 10,
                    ..small()
                },
            ),
            (
                "t_safe_s",
                McConfig {
                    t_safe_s: 0.0,
                    ..small()
                },
            ),
            (
                "inflation",
                McConfig {
                    inflation: 2.0,
                    ..small()
                },
            ),
            (
                "rate_hz",
                McConfig {
                    rate_hz: -1.0,
                    ..small()
                },
            ),
            (
                "geometry.hmd_m",
                McConfig {
                    geometry: GeometryRanges {
                        hmd_m: [5.0, 1.0],
                        ..GeometryRanges::default()
                    },
                    ..small()
                },
            ),
            (
                "geometry.cpa_time_s",
                McConfig {
                    geometry: GeometryRanges {
                        cpa_time_s: [10.0, 500.0],
                        ..GeometryRanges::default()
                    },
                    ..small()
                },
            ),
            (
                "mission.speed_mps",
                McConfig {
                    mission: Mission {
                        speed_mps: 0.0,
                        ..Mission::default()
                    },
                    ..small()
                },
            ),
            (
                "sensor.rate_hz",
                McConfig {
                    sensor: McSensor {
                        rate_hz: 100.0,
                        ..McSensor::default()
                    },
                    ..small()
                },
            ),
            (
                "sensor.position_sigma_m",
                McConfig {
                    sensor: McSensor {
                        position_sigma_m: -1.0,
                        ..McSensor::default()
                    },
                    ..small()
                },
            ),
            (
                "min_time_to_go_s",
                McConfig {
                    min_time_to_go_s: 0.0,
                    ..small()
                },
            ),
        ];
        for (key, config) in cases {
            match config.validate() {
                Err(McError::Config { key: k, .. }) => assert_eq!(k, key),
                other => panic!("{key}: {other:?}"),
            }
        }
    }
}
