//! The simulated scenario of one encounter run: the ownship's mission, the
//! intruder's truth and the configured guidance and sensor.

use nalgebra::{Point3, Vector3};
use wellclear_core::OwnshipState;
use wellclear_core::assessment::{AssessmentOptions, AvoidanceShape};
use wellclear_core::ellipsoid::SafetyEllipsoid;
use wellclear_core::guidance::GuidanceOptions;
use wellclear_core::planner::PlannerOptions;
use wellclear_sim::Scenario;
use wellclear_sim::scenario::{DestinationConfig, ObstacleConfig, SensorConfig, SimulationConfig};

use crate::config::{McConfig, McError, config_error};
use crate::encounter::Encounter;

impl McConfig {
    /// The simulated scenario of `encounter`: mitigated with `shape`, or
    /// unmitigated (no avoidance) with `None`.
    pub fn scenario(
        &self,
        encounter: &Encounter,
        shape: Option<AvoidanceShape>,
    ) -> Result<Scenario, McError> {
        let safety = SafetyEllipsoid::try_new(Vector3::from(self.safe_distance_m))
            .map_err(|e| config_error("safe_distance_m", e.to_string()))?;
        let motion = encounter
            .intruder
            .motion()
            .map_err(|source| McError::Path {
                index: encounter.index,
                source,
            })?;
        let mission = encounter.mission;
        Ok(Scenario {
            name: format!("encounter-{}", encounter.index),
            description: String::new(),
            planner: PlannerOptions {
                law: self.guidance,
                guidance: GuidanceOptions {
                    min_time_to_go_s: self.min_time_to_go_s,
                },
                assessment: AssessmentOptions {
                    t_safe_s: self.t_safe_s,
                    inflation: self.inflation,
                    // The unmitigated run avoids nothing; its shape is unused.
                    shape: shape.unwrap_or_default(),
                    ..AssessmentOptions::default()
                },
                ..PlannerOptions::default()
            },
            simulation: SimulationConfig {
                rate_hz: self.rate_hz,
                max_time_s: Some(mission.mission_time_s * 2.0 + 10.0),
                avoidance: shape.is_some(),
            },
            sensor: SensorConfig {
                rate_hz: self.sensor.rate_hz,
                position_sigma_m: self.sensor.position_sigma_m,
                velocity_sigma_mps: self.sensor.velocity_sigma_mps,
                seed: encounter.sensor_seed,
                extrapolate: true,
            },
            ownship: OwnshipState::new(Point3::origin(), Vector3::new(mission.speed_mps, 0.0, 0.0)),
            destination: DestinationConfig::at(mission.destination()),
            obstacles: vec![ObstacleConfig {
                id: "intruder".into(),
                motion,
                safety,
            }],
        })
    }
}
