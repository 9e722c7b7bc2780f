//! The simulated scenario of one encounter run: the ownship's mission, the
//! intruder's truth and the configured guidance and sensor.

use nalgebra::{Point3, Rotation3, Vector3};
use wellclear_core::OwnshipState;
use wellclear_core::assessment::{AssessmentOptions, AvoidanceShape};
use wellclear_core::frame::GuidanceFrame;
use wellclear_core::guidance::GuidanceOptions;
use wellclear_core::planner::PlannerOptions;
use wellclear_sense::config::{PaperSensor, SensorConfig};
use wellclear_sim::Scenario;
use wellclear_sim::scenario::{DestinationConfig, ObstacleConfig, SensingConfig, SimulationConfig};

use wellclear_sim::scenario::{MAX_SEED, ScenarioField};

use crate::config::{McConfig, McError, check_mission, config_key};
use crate::encounter::Encounter;

/// A given encounter (of a replayed set) that cannot be flown: the field of
/// the encounter, and why.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("{key}: {reason}")]
pub struct InvalidEncounter {
    /// The encounter's field, as encounter sets name it
    /// (`intruder.velocity_ned_mps`, `mission.speed_mps`, …).
    pub key: String,
    /// Why.
    pub reason: String,
}

fn invalid(key: &str, reason: impl Into<String>) -> InvalidEncounter {
    InvalidEncounter {
        key: key.to_owned(),
        reason: reason.into(),
    }
}

/// The field of an encounter set that sets a field of the encounter's
/// scenario; fields the configuration sets keep its keys ([`config_key`]).
pub fn encounter_key(field: ScenarioField) -> String {
    use ScenarioField::*;
    let key = match field {
        OwnshipPosition | OwnshipVelocity => "mission.speed_mps",
        MaxTime | DestinationPosition => "mission.mission_time_s",
        ObstaclePosition(_) => "intruder.position_ned_m",
        ObstacleVelocity(_) => "intruder.velocity_ned_mps",
        Obstacle(_) | ObstacleId(_) | ObstaclePath(_) => "intruder",
        other => return config_key(other),
    };
    key.to_owned()
}

impl McConfig {
    /// Checks a given encounter (one of a replayed set) before anything is
    /// flown: its source is the run's (`self.model`), its numbers are finite
    /// and in their domains (so its outcome can be merged), its seed is at
    /// most [`MAX_SEED`], and the scenario of its runs is valid. The
    /// configuration itself must be valid ([`McConfig::validate`]).
    pub fn check_encounter(&self, encounter: &Encounter) -> Result<(), InvalidEncounter> {
        let e = encounter;
        if e.model != self.model {
            return Err(invalid(
                "model",
                format!(
                    "{} differs from the set's first encounter ({})",
                    e.model, self.model
                ),
            ));
        }
        if e.sensor_seed > MAX_SEED {
            return Err(invalid(
                "sensor_seed",
                format!("{}: must be at most {MAX_SEED} (2^63 - 1)", e.sensor_seed),
            ));
        }
        for (key, value, non_negative) in [
            ("cpa_time_s", e.cpa_time_s, true),
            ("hmd_m", e.hmd_m, false),
            ("vmd_m", e.vmd_m, false),
            ("approach_deg", e.approach_deg, false),
            ("intruder_speed_mps", e.intruder_speed_mps, true),
            ("heading_deg", e.heading_deg, false),
        ] {
            if !value.is_finite() || (non_negative && value < 0.0) {
                let domain = if non_negative {
                    "finite and >= 0"
                } else {
                    "finite"
                };
                return Err(invalid(key, format!("{value}: must be {domain}")));
            }
        }
        crate::heading::MissionHeading::Fixed(e.heading_deg)
            .validate()
            .map_err(|reason| invalid("heading_deg", reason))?;
        check_mission(&e.mission).map_err(|error| match error {
            McError::Config { key, reason } => InvalidEncounter { key, reason },
            other => invalid("mission", other.to_string()),
        })?;
        let scenario =
            self.scenario(e, self.shapes.first().copied())
                .map_err(|error| match error {
                    McError::Path { source, .. } => invalid("intruder", source.0),
                    other => invalid("encounter", other.to_string()),
                })?;
        scenario
            .validate()
            .map_err(|error| invalid(&encounter_key(error.field), error.reason))?;
        Ok(())
    }

    /// The simulated scenario of `encounter`: mitigated with `shape`, or
    /// unmitigated (no avoidance) with `None`. The encounter is turned by
    /// its heading about the vertical through the ownship's start and the
    /// planner works in the leg's frame; north (0°) is not turned at all
    /// and flies the world frame, which is then the leg's.
    pub fn scenario(
        &self,
        encounter: &Encounter,
        shape: Option<AvoidanceShape>,
    ) -> Result<Scenario, McError> {
        let safety = self.intruder_safety()?;
        let turn = encounter_turn(encounter);
        let motion = match &turn {
            None => encounter.intruder.motion(),
            Some(rotation) => encounter.intruder.turned(rotation).motion(),
        }
        .map_err(|source| McError::Path {
            index: encounter.index,
            source,
        })?;
        let mission = encounter.mission;
        let velocity_ned_mps = Vector3::new(mission.speed_mps, 0.0, 0.0);
        let (velocity_ned_mps, destination_ned_m) = match &turn {
            None => (velocity_ned_mps, mission.destination()),
            Some(rotation) => (
                rotation * velocity_ned_mps,
                rotation * mission.destination(),
            ),
        };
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
                    uncertainty: self.uncertainty,
                    threat_time: self.threat_time,
                    safe_time: self.safe_time,
                    safe_time_factor: self.safe_time_factor,
                    release_margin: self.release_margin,
                    ..AssessmentOptions::default()
                },
                // North is the world frame itself (the leg frame would be
                // the identity: the same results, for a little more work).
                frame: if turn.is_some() {
                    GuidanceFrame::Leg
                } else {
                    GuidanceFrame::World
                },
                steering: self.steering,
                avoidance_speed: self.avoidance_speed,
                switching: self.switching,
                arrival: self.arrival,
                ..PlannerOptions::default()
            },
            simulation: SimulationConfig {
                rate_hz: self.rate_hz,
                max_time_s: Some(mission.mission_time_s * 2.0 + 10.0),
                avoidance: shape.is_some(),
            },
            sensing: self.sensing(encounter.sensor_seed),
            ownship: OwnshipState::new(Point3::origin(), velocity_ned_mps),
            vehicle: self.vehicle,
            wind: self.wind,
            destination: DestinationConfig::at(destination_ned_m),
            obstacles: vec![ObstacleConfig {
                wingspan_m: self.intruder_wingspan_m,
                adsb_equipped: is_equipped(encounter.sensor_seed, self.equipage),
                ..ObstacleConfig::new("intruder", motion, safety)
            }],
        })
    }

    /// The sensors of the mitigated runs with `seed`: the paper sensor of
    /// `sensor` when `sensors` is empty.
    pub fn sensing(&self, seed: u64) -> SensingConfig {
        let sensors = if self.sensors.is_empty() {
            vec![SensorConfig::Paper(PaperSensor {
                rate_hz: self.sensor.rate_hz,
                position_sigma_m: self.sensor.position_sigma_m,
                velocity_sigma_mps: self.sensor.velocity_sigma_mps,
                extrapolate: true,
            })]
        } else {
            self.sensors.clone()
        };
        SensingConfig {
            seed,
            sensors,
            tracker: self.tracker,
        }
    }
}

/// The rotation about the vertical by the encounter's heading, or `None`
/// for north (0°), which is flown unturned.
pub fn encounter_turn(encounter: &Encounter) -> Option<Rotation3<f64>> {
    (encounter.heading_deg != 0.0)
        .then(|| Rotation3::from_axis_angle(&Vector3::z_axis(), encounter.heading_deg.to_radians()))
}

/// Whether the intruder of the encounter with `sensor_seed` carries ADS-B:
/// a uniform draw in [0, 1) from the seed, below `equipage`. A function of
/// the encounter's own seed, so a replayed set equips the same intruders.
///
/// ```
/// use wellclear_mc::scenario::is_equipped;
/// assert!(is_equipped(7, 1.0) && !is_equipped(7, 0.0));
/// let share = (0..10_000u64).filter(|s| is_equipped(*s, 0.3)).count();
/// assert!((2_800..3_200).contains(&share));
/// ```
pub fn is_equipped(sensor_seed: u64, equipage: f64) -> bool {
    // Top 53 bits of a split-mix hash of the seed, as a uniform in [0, 1).
    let hash = crate::derive_seed(sensor_seed, u64::MAX - 1, 0);
    let uniform = (hash >> 10) as f64 / (1u64 << 53) as f64;
    uniform < equipage
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::small;
    use crate::encounter::Intruder;
    use crate::runner::Encounters;
    use crate::source::SourceName;

    #[test]
    fn a_generated_encounter_passes_and_each_bad_field_is_named() {
        let config = small();
        let source = config.source().unwrap();
        let good = Encounters::Generated(&source).get(&config, 2).unwrap();
        assert_eq!(config.check_encounter(&good), Ok(()));
        type Edit = Box<dyn Fn(&mut Encounter)>;
        let cases: Vec<(&str, Edit)> = vec![
            (
                "model",
                Box::new(|e| e.model = SourceName::Model(crate::model::ModelKind::Fwse)),
            ),
            ("sensor_seed", Box::new(|e| e.sensor_seed = u64::MAX)),
            ("cpa_time_s", Box::new(|e| e.cpa_time_s = -1.0)),
            ("hmd_m", Box::new(|e| e.hmd_m = f64::INFINITY)),
            (
                "intruder_speed_mps",
                Box::new(|e| e.intruder_speed_mps = f64::NAN),
            ),
            ("mission.speed_mps", Box::new(|e| e.mission.speed_mps = 1e6)),
            (
                "intruder.velocity_ned_mps",
                Box::new(|e| {
                    e.intruder = Intruder::ConstantVelocity {
                        position_ned_m: [1e4, 0.0, 0.0],
                        velocity_ned_mps: [1e300, 0.0, 0.0],
                    }
                }),
            ),
            (
                "intruder.position_ned_m",
                Box::new(|e| {
                    e.intruder = Intruder::ConstantVelocity {
                        position_ned_m: [1e9, 0.0, 0.0],
                        velocity_ned_mps: [0.0; 3],
                    }
                }),
            ),
            (
                "intruder",
                Box::new(|e| {
                    e.intruder = Intruder::Sampled {
                        time_step_s: 1.0,
                        positions_ned_m: vec![[0.0; 3]],
                        velocities_ned_mps: vec![[0.0; 3]],
                    }
                }),
            ),
        ];
        for (key, edit) in cases {
            let mut e = good.clone();
            edit(&mut e);
            let error = config.check_encounter(&e).unwrap_err();
            assert_eq!(error.key, key, "{error}");
        }
    }
}
