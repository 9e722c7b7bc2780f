//! The Monte Carlo runner: its configuration, and one encounter flown
//! unmitigated and mitigated.

use std::ops::Range;

use nalgebra::{Point3, Vector3};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use wellclear_core::OwnshipState;
use wellclear_core::assessment::{AssessmentOptions, AvoidanceShape};
use wellclear_core::ellipsoid::SafetyEllipsoid;
use wellclear_core::guidance::{GuidanceLaw, GuidanceOptions};
use wellclear_core::planner::PlannerOptions;
use wellclear_sim::monitor::WellClearMonitor;
use wellclear_sim::scenario::{
    DestinationConfig, ObstacleConfig, PathError, SensorConfig, SimulationConfig,
};
use wellclear_sim::{Scenario, SimError, StepObserver, run};

use crate::encounter::{
    Encounter, EncounterError, GeometricIntruder, GeometryRanges, IntruderSource, Mission,
    TrackBoundsConfig, generate_encounter,
};
use crate::model::{EncounterModel, ModelError, ModelKind};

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

fn config_error(key: &str, reason: impl Into<String>) -> McError {
    McError::Config {
        key: key.to_owned(),
        reason: reason.into(),
    }
}

/// Where the intruders come from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum SourceName {
    /// Constant-velocity intruders.
    Geometric,
    /// Fixed-wing single-engine model.
    Fwse,
    /// Rotorcraft model.
    Rotorcraft,
    /// Classic 1200-code model.
    #[serde(rename = "1200code")]
    Code1200,
}

impl SourceName {
    /// The model kind, if any.
    pub fn model(self) -> Option<ModelKind> {
        match self {
            SourceName::Geometric => None,
            SourceName::Fwse => Some(ModelKind::Fwse),
            SourceName::Rotorcraft => Some(ModelKind::Rotorcraft),
            SourceName::Code1200 => Some(ModelKind::Code1200),
        }
    }

    /// Every source.
    pub const ALL: [SourceName; 4] = [
        SourceName::Geometric,
        SourceName::Fwse,
        SourceName::Rotorcraft,
        SourceName::Code1200,
    ];

    /// Name as on the command line.
    pub fn name(self) -> &'static str {
        self.model().map_or("geometric", ModelKind::name)
    }

    /// The source called `name` (as [`Self::name`] gives it).
    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|s| s.name() == name)
    }
}

/// Guidance laws of the runner.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum LawName {
    /// SPN.
    Spn,
    /// SOR.
    Sor,
}

/// Avoidance shapes of the runner.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ShapeName {
    /// Safety ellipsoid.
    Ellipsoid,
    /// Collision-cone sphere.
    Sphere,
}

impl ShapeName {
    /// Report name.
    pub fn name(self) -> &'static str {
        match self {
            ShapeName::Ellipsoid => "ellipsoid",
            ShapeName::Sphere => "sphere",
        }
    }

    /// The planner's avoidance shape.
    pub fn avoidance_shape(self) -> AvoidanceShape {
        match self {
            ShapeName::Ellipsoid => AvoidanceShape::Ellipsoid,
            ShapeName::Sphere => AvoidanceShape::Sphere,
        }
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
    /// Guidance law of the mitigated runs.
    pub guidance: LawName,
    /// Avoidance shapes, each flown as its own mitigated run of every
    /// encounter; the first is the primary result.
    pub shapes: Vec<ShapeName>,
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
            model: SourceName::Fwse,
            seed: 1,
            guidance: LawName::Spn,
            shapes: vec![ShapeName::Ellipsoid, ShapeName::Sphere],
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
            model: "probe".into(),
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
        scenario.validate().map_err(|e| {
            let key = match e.field.as_str() {
                "guidance.min_time_to_go_s" => "min_time_to_go_s".to_owned(),
                "avoidance.t_safe_s" => "t_safe_s".to_owned(),
                "avoidance.inflation" => "inflation".to_owned(),
                "simulation.rate_hz" => "rate_hz".to_owned(),
                other => other.to_owned(),
            };
            config_error(&key, e.reason)
        })?;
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

    /// The simulated scenario of `encounter`: mitigated with `shape`, or
    /// unmitigated (no avoidance) with `None`.
    pub fn scenario(
        &self,
        encounter: &Encounter,
        shape: Option<ShapeName>,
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
                law: match self.guidance {
                    LawName::Spn => GuidanceLaw::ProportionalNavigation,
                    LawName::Sor => GuidanceLaw::OptimalRendezvous,
                },
                guidance: GuidanceOptions {
                    min_time_to_go_s: self.min_time_to_go_s,
                },
                assessment: AssessmentOptions {
                    t_safe_s: self.t_safe_s,
                    inflation: self.inflation,
                    shape: shape.map_or(AvoidanceShape::Ellipsoid, ShapeName::avoidance_shape),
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

/// The score of one run of an encounter.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct RunOutcome {
    /// NMAC occurred.
    pub nmac: bool,
    /// ASTM F3442 well clear lost.
    pub lowc_f3442: bool,
    /// DO-365 DWC lost.
    pub lowc_do365: bool,
    /// Smallest horizontal distance, m.
    pub min_horizontal_m: f64,
    /// Vertical distance at the smallest horizontal distance, m.
    pub vertical_at_min_horizontal_m: f64,
    /// Smallest normalized separation from the safety ellipsoid.
    pub min_normalized_separation: f64,
    /// Cost `∫‖u‖² dt`, m²/s³.
    pub cost: f64,
    /// An aiming point was used.
    pub maneuvered: bool,
    /// First time an aiming point was used, s.
    pub first_maneuver_s: Option<f64>,
    /// The destination was reached.
    pub reached: bool,
}

/// One encounter's results: the sampled geometry and its runs.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct EncounterOutcome {
    /// Encounter index.
    pub index: u64,
    /// Sampled time of closest approach, s.
    pub cpa_time_s: f64,
    /// Sampled horizontal miss distance (signed), m.
    pub hmd_m: f64,
    /// Sampled vertical miss distance, m.
    pub vmd_m: f64,
    /// Sampled approach angle, degrees.
    pub approach_deg: f64,
    /// Intruder ground speed at the closest approach, m/s.
    pub intruder_speed_mps: f64,
    /// Model tracks drawn and rejected before the intruder's.
    pub rejected_tracks: u32,
    /// The unmitigated run.
    pub unmitigated: RunOutcome,
    /// One mitigated run per configured shape, in order.
    pub mitigated: Vec<RunOutcome>,
}

/// Runs one scenario with a well-clear monitor (and any extra observer).
pub fn score_run<O: StepObserver>(
    scenario: &Scenario,
    extra: &mut O,
    index: u64,
) -> Result<RunOutcome, McError> {
    let mut observers = (WellClearMonitor::new(scenario.obstacles.len()), extra);
    let summary = run(scenario, &mut observers).map_err(|source| McError::Sim { index, source })?;
    let m = observers.0.metrics().first().copied().unwrap_or_default();
    Ok(RunOutcome {
        nmac: m.nmac,
        lowc_f3442: m.lowc_f3442,
        lowc_do365: m.lowc_do365,
        min_horizontal_m: m.min_horizontal_m,
        vertical_at_min_horizontal_m: m.vertical_at_min_horizontal_m,
        min_normalized_separation: summary.min_normalized_separation.unwrap_or(f64::INFINITY),
        cost: summary.cost,
        maneuvered: summary.maneuvered,
        first_maneuver_s: summary.first_maneuver_time_s,
        reached: summary.reached_destination,
    })
}

/// Scores the unmitigated run from inside a mitigated one. Without
/// avoidance the ownship flies its mission straight: its initial velocity
/// points at the destination, so the guidance commands exactly zero. Its
/// forward motion is the mitigated run's (the forward speed is not
/// controlled, §2.3), so at every step the unmitigated ownship is at
/// `(x, 0, 0)` with the mitigated run's `x`, bit for bit, against the same
/// truth — which saves flying it (tested against a full simulation).
struct UnmitigatedShadow {
    monitor: WellClearMonitor,
    safety: SafetyEllipsoid,
    min_normalized_squared: f64,
}

impl StepObserver for UnmitigatedShadow {
    fn on_step(&mut self, record: &wellclear_sim::StepRecord<'_>) {
        let own = Vector3::new(record.ownship.position_ned_m.x, 0.0, 0.0);
        let velocity = Vector3::new(record.ownship.velocity_ned_mps.x, 0.0, 0.0);
        self.monitor.observe(
            record.time_s,
            &own,
            &velocity,
            record.obstacle_positions_ned_m,
            record.obstacle_velocities_ned_mps,
        );
        if let Some(p) = record.obstacle_positions_ned_m.first() {
            let q = self.safety.normalized_distance_squared(&(own - p.coords));
            self.min_normalized_squared = self.min_normalized_squared.min(q);
        }
    }
}

/// Flies `encounter` unmitigated and then mitigated with each shape; truth
/// and sensor noise are the same in every run.
pub fn run_encounter(
    config: &McConfig,
    encounter: &Encounter,
) -> Result<EncounterOutcome, McError> {
    let first = config.scenario(encounter, config.shapes.first().copied())?;
    let mut shadow = UnmitigatedShadow {
        monitor: WellClearMonitor::new(1),
        safety: first.obstacles[0].safety,
        min_normalized_squared: f64::INFINITY,
    };
    let mut mitigated = vec![score_run(&first, &mut shadow, encounter.index)?];
    let m = shadow.monitor.metrics()[0];
    let unmitigated = RunOutcome {
        nmac: m.nmac,
        lowc_f3442: m.lowc_f3442,
        lowc_do365: m.lowc_do365,
        min_horizontal_m: m.min_horizontal_m,
        vertical_at_min_horizontal_m: m.vertical_at_min_horizontal_m,
        min_normalized_separation: shadow.min_normalized_squared.sqrt(),
        cost: 0.0,
        maneuvered: false,
        first_maneuver_s: None,
        reached: true,
    };
    // The other shapes differ only in the avoided shape; the clone shares
    // the intruder's path instead of building it again.
    let mut other = first;
    for shape in &config.shapes[1..] {
        other.planner.assessment.shape = shape.avoidance_shape();
        mitigated.push(score_run(
            &other,
            &mut wellclear_sim::NullObserver,
            encounter.index,
        )?);
    }
    Ok(EncounterOutcome {
        index: encounter.index,
        cpa_time_s: encounter.cpa_time_s,
        hmd_m: encounter.hmd_m,
        vmd_m: encounter.vmd_m,
        approach_deg: encounter.approach_deg,
        intruder_speed_mps: encounter.intruder_speed_mps,
        rejected_tracks: encounter.rejected_tracks,
        unmitigated,
        mitigated,
    })
}

/// The encounters of a run: generated from the configuration, or given (a
/// replayed set).
#[derive(Clone, Copy, Debug)]
pub enum Encounters<'a> {
    /// Generate encounter `i` from (seed, i).
    Generated(&'a IntruderSource),
    /// Replay these, indexed by position.
    Given(&'a [Encounter]),
}

impl Encounters<'_> {
    /// Encounter `index`.
    pub fn get(&self, config: &McConfig, index: u64) -> Result<Encounter, McError> {
        match self {
            Encounters::Generated(source) => generate_encounter(
                source,
                &config.geometry,
                &config.mission,
                config.seed,
                index,
            )
            .map_err(|e| match e {
                EncounterError::Path(source) => McError::Path { index, source },
                // Unreachable bounds are the configuration's fault.
                EncounterError::Rejected(e) => config_error(
                    "track_bounds",
                    format!("encounter {index}: {e}; widen the bounds or raise max_attempts"),
                ),
            }),
            Encounters::Given(list) => usize::try_from(index)
                .ok()
                .and_then(|i| list.get(i))
                .cloned()
                .ok_or_else(|| {
                    config_error("encounters", format!("no encounter {index} in the set"))
                }),
        }
    }
}

/// Runs encounters `range` in parallel (rayon, on the current pool), in
/// chunks of `chunk` whose outcomes are handed to `sink` in index order, and
/// calls `progress` with the number finished after each encounter. Memory
/// stays bounded by one chunk of outcomes.
pub fn run_range<E>(
    config: &McConfig,
    encounters: Encounters<'_>,
    range: Range<u64>,
    chunk: u64,
    mut sink: impl FnMut(&[EncounterOutcome]) -> Result<(), E>,
    progress: &(dyn Fn() + Sync),
) -> Result<(), RunError<E>> {
    let chunk = chunk.max(1);
    let mut start = range.start;
    while start < range.end {
        let end = (start + chunk).min(range.end);
        let outcomes: Vec<EncounterOutcome> = (start..end)
            .into_par_iter()
            .map(|index| {
                let result = encounters
                    .get(config, index)
                    .and_then(|e| run_encounter(config, &e));
                progress();
                result
            })
            .collect::<Result<_, _>>()
            .map_err(RunError::Mc)?;
        sink(&outcomes).map_err(RunError::Sink)?;
        start = end;
    }
    Ok(())
}

/// An error of [`run_range`]: from the runs or from the sink.
#[derive(Debug, thiserror::Error)]
pub enum RunError<E> {
    /// A run failed.
    #[error(transparent)]
    Mc(McError),
    /// The sink failed.
    #[error("{0}")]
    Sink(E),
}

#[cfg(test)]
mod tests {
    use super::*;

    fn small() -> McConfig {
        McConfig {
            encounters: 12,
            model: SourceName::Geometric,
            ..McConfig::default()
        }
    }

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
                    shapes: vec![ShapeName::Sphere, ShapeName::Sphere],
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
        ];
        for (key, config) in cases {
            match config.validate() {
                Err(McError::Config { key: k, .. }) => assert_eq!(k, key),
                other => panic!("{key}: {other:?}"),
            }
        }
    }

    #[test]
    fn unmitigated_and_mitigated_share_truth_and_noise() {
        let config = small();
        let source = config.source().unwrap();
        let e = Encounters::Generated(&source).get(&config, 3).unwrap();
        let unmitigated = config.scenario(&e, None).unwrap();
        let mitigated = config.scenario(&e, Some(ShapeName::Ellipsoid)).unwrap();
        assert_eq!(unmitigated.obstacles, mitigated.obstacles);
        assert_eq!(unmitigated.sensor, mitigated.sensor);
        assert_eq!(unmitigated.ownship, mitigated.ownship);
        assert!(!unmitigated.simulation.avoidance && mitigated.simulation.avoidance);
        let outcome = run_encounter(&config, &e).unwrap();
        assert!(!outcome.unmitigated.maneuvered);
        assert_eq!(outcome.mitigated.len(), 2);
    }

    #[test]
    fn the_shadowed_unmitigated_run_equals_the_simulated_one() {
        for model in [SourceName::Geometric, SourceName::Fwse] {
            let config = McConfig { model, ..small() };
            let source = config.source().unwrap();
            for index in 0..25 {
                let e = Encounters::Generated(&source).get(&config, index).unwrap();
                let direct = run_encounter(&config, &e).unwrap().unmitigated;
                let simulated = score_run(
                    &config.scenario(&e, None).unwrap(),
                    &mut wellclear_sim::NullObserver,
                    index,
                )
                .unwrap();
                assert_eq!(
                    (
                        direct.nmac,
                        direct.lowc_f3442,
                        direct.lowc_do365,
                        direct.maneuvered,
                        direct.reached
                    ),
                    (
                        simulated.nmac,
                        simulated.lowc_f3442,
                        simulated.lowc_do365,
                        simulated.maneuvered,
                        simulated.reached
                    ),
                    "{model:?} {index}"
                );
                assert_eq!(direct.cost, simulated.cost);
                // Bit for bit: the same instants, positions and truth.
                assert_eq!(direct, simulated, "{model:?} {index}");
            }
        }
    }

    #[test]
    fn a_head_on_conflict_is_a_lowc_unmitigated_and_avoided_mitigated() {
        let config = McConfig {
            geometry: GeometryRanges {
                hmd_m: [0.0, 0.0],
                vmd_m: [0.0, 0.0],
                approach_deg: [180.0, 180.0],
                cpa_time_s: [100.0, 100.0],
            },
            ..small()
        };
        let source = config.source().unwrap();
        let e = Encounters::Generated(&source).get(&config, 0).unwrap();
        let o = run_encounter(&config, &e).unwrap();
        assert!(o.unmitigated.nmac && o.unmitigated.lowc_f3442 && o.unmitigated.lowc_do365);
        assert!(o.unmitigated.min_horizontal_m < 1.0);
        let ellipsoid = o.mitigated[0];
        assert!(!ellipsoid.nmac && !ellipsoid.lowc_f3442, "{ellipsoid:?}");
        assert!(ellipsoid.maneuvered && ellipsoid.reached);
        assert!(ellipsoid.min_normalized_separation >= 0.95);
    }

    #[test]
    fn chunked_parallel_runs_do_not_depend_on_threads_or_chunks() {
        let config = small();
        let source = config.source().unwrap();
        let collect = |threads: usize, chunk: u64| {
            let mut all = Vec::new();
            rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap()
                .install(|| {
                    run_range::<std::convert::Infallible>(
                        &config,
                        Encounters::Generated(&source),
                        0..config.encounters,
                        chunk,
                        |chunk| {
                            all.extend_from_slice(chunk);
                            Ok(())
                        },
                        &|| {},
                    )
                })
                .unwrap();
            all
        };
        let reference = collect(1, 100);
        assert_eq!(reference.len(), 12);
        assert!(
            reference
                .iter()
                .enumerate()
                .all(|(i, o)| o.index == i as u64)
        );
        assert_eq!(collect(2, 5), reference);
        assert_eq!(collect(2, 1), reference);
    }
}
