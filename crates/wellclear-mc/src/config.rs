//! The Monte Carlo configuration: everything a run depends on, its
//! validation, and its errors.

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};
use wellclear_core::assessment::{
    AvoidanceShape, DEFAULT_RELEASE_MARGIN, DEFAULT_SAFE_TIME_FACTOR, SafeTime, ThreatTime,
};
use wellclear_core::ellipsoid::SafetyEllipsoid;
use wellclear_core::guidance::{GuidanceLaw, GuidanceOptions};
use wellclear_core::planner::{Arrival, Switching};
use wellclear_core::steering::{AvoidanceSpeed, Steering};
use wellclear_core::uncertainty::UncertaintyOptions;
use wellclear_core::vehicle::VehicleConfig;
use wellclear_core::volume::{Cylinder, DEFAULT_PROTECT_HORIZONTAL_SHARE, Standard};
use wellclear_sense::config::{SensorConfig, TrackerConfig};
use wellclear_sim::SimError;
use wellclear_sim::scenario::{MAX_SEED, ObstacleConfig, PathError, ScenarioField};
use wellclear_sim::wind::WindConfig;

use crate::encounter::{
    Encounter, GeometricIntruder, GeometryRanges, IntruderSource, Mission, TrackBoundsConfig,
};
use crate::heading::MissionHeading;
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
pub fn config_key(field: ScenarioField) -> String {
    use ScenarioField::*;
    let key = match field {
        GuidanceLaw => "guidance",
        MinTimeToGo => "min_time_to_go_s",
        SafeTime => "t_safe_s",
        SafeTimeFactor => "safe_time_factor",
        Inflation => "inflation",
        SimulationRate => "rate_hz",
        Sensors => "sensors",
        // The paper sensor comes from `[sensor]`, the others from `sensors`.
        Sensor { index, field } => {
            return if config_sensor_is_paper(index) {
                format!("sensor.{field}")
            } else {
                format!("sensors[{index}].{field}")
            };
        }
        Tracker(field) => return format!("tracker.{field}"),
        Uncertainty(field) => return format!("uncertainty.{field}"),
        Vehicle(field) => return format!("vehicle.{field}"),
        WindMean => "wind.velocity_mps",
        WindGustSigma => "wind.gust_sigma_mps",
        WindGustLength => "wind.gust_length_m",
        ObstacleWingspan(_) => "intruder_wingspan_m",
        // The sensor seed of an encounter is derived (63 bits), never set.
        SensorSeed => "seed",
        OwnshipPosition | OwnshipVelocity => "mission.speed_mps",
        MaxTime | DestinationPosition => "mission.mission_time_s",
        ObstacleSafeDistance(_) => "safe_distance_m",
        ReleaseMargin => "release_margin",
        EscapeLeadTime | ArrivalTolerance | Obstacle(_) | ObstacleId(_) | ObstaclePosition(_)
        | ObstacleVelocity(_) | ObstaclePath(_) => "encounter",
    };
    key.to_owned()
}

/// Whether sensor `index` of an encounter's scenario is the paper sensor of
/// the `[sensor]` table: the only sensor when `sensors` is empty. (A
/// `paper` entry of `sensors` is also index 0 and alone; its keys are the
/// same fields under `sensors[0]`, which this cannot tell apart, so both
/// say `sensor.`: the paper sensor's table.)
fn config_sensor_is_paper(index: usize) -> bool {
    index == 0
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
    /// Safe distances `[d_x, d_y, d_z]` of the intruder, m (unless
    /// `protect` sizes them).
    #[serde(deserialize_with = "wellclear_core::exact_array::deserialize")]
    pub safe_distance_m: [f64; 3],
    /// Size the safe distances to contain this standard's cylinder
    /// ([`Standard::cylinder`]) instead of `safe_distance_m`.
    pub protect: Option<Standard>,
    /// Which ellipsoid of those containing the cylinder `protect` takes:
    /// `u = r²/a²` in (0, 1) ([`wellclear_core::volume::Cylinder::containing_ellipsoid_semi_axes_m`]).
    pub protect_horizontal_share: f64,
    /// How aiming points are steered to.
    pub steering: Steering,
    /// The speed `velocity` steering avoids at: the cruise speed or any
    /// within the vehicle's limits.
    pub avoidance_speed: AvoidanceSpeed,
    /// Which time of an encounter is compared with `t_safe`.
    pub threat_time: ThreatTime,
    /// When the planner goes back from an aiming point to the destination.
    pub switching: Switching,
    /// Under `hysteresis`, how far the way back must clear an avoided
    /// volume (a fraction of it).
    pub release_margin: f64,
    /// How the destination is flown to (paced to the vehicle's climb and
    /// descent rates, or not).
    pub arrival: Arrival,
    /// `t_safe`, s: the constant, or the cap of `maneuver`.
    pub t_safe_s: f64,
    /// How `t_safe` is set: the constant `t_safe_s` or from the maneuver
    /// the vehicle needs.
    pub safe_time: SafeTime,
    /// How many times the least maneuver's time `maneuver` starts ahead.
    pub safe_time_factor: f64,
    /// Inflation of `d_safe`.
    pub inflation: f64,
    /// Time-to-go floor, s.
    pub min_time_to_go_s: f64,
    /// Guidance rate, Hz.
    pub rate_hz: f64,
    /// The paper sensor's settings (used when `sensors` is empty).
    pub sensor: McSensor,
    /// The sensors of the mitigated runs, each with its settings; empty:
    /// the paper sensor of `sensor`.
    pub sensors: Vec<SensorConfig>,
    /// Fraction of intruders carrying ADS-B Out, in [0, 1].
    pub equipage: f64,
    /// Wingspan of the intruders, m (what a camera sees).
    pub intruder_wingspan_m: f64,
    /// The tracker (with sensors other than the paper's).
    pub tracker: TrackerConfig,
    /// How the estimates' uncertainty enters the criticality test.
    pub uncertainty: UncertaintyOptions,
    /// The ownship's mission.
    pub mission: Mission,
    /// The missions' headings: uniform over the compass (the default) or
    /// fixed, degrees from north.
    pub heading: MissionHeading,
    /// The ownship's vehicle, in both runs of every encounter (the
    /// paper's double integrator by default).
    pub vehicle: VehicleConfig,
    /// The wind of both runs (still air by default); the gusts are drawn
    /// from each encounter's sensor seed.
    pub wind: WindConfig,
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
            safe_distance_m: DEFAULT_SAFE_DISTANCE_M,
            protect: None,
            protect_horizontal_share: DEFAULT_PROTECT_HORIZONTAL_SHARE,
            steering: Steering::Waypoint,
            avoidance_speed: AvoidanceSpeed::Cruise,
            threat_time: ThreatTime::ClosestApproach,
            switching: Switching::EveryStep,
            release_margin: DEFAULT_RELEASE_MARGIN,
            arrival: Arrival::ConstantSpeed,
            t_safe_s: 60.0,
            safe_time: SafeTime::Constant,
            safe_time_factor: DEFAULT_SAFE_TIME_FACTOR,
            inflation: 0.01,
            min_time_to_go_s: GuidanceOptions::DEFAULT_MIN_TIME_TO_GO_S,
            rate_hz: 75.0,
            sensor: McSensor::default(),
            sensors: Vec::new(),
            equipage: 1.0,
            intruder_wingspan_m: ObstacleConfig::DEFAULT_WINGSPAN_M,
            tracker: TrackerConfig::default(),
            uncertainty: UncertaintyOptions::default(),
            mission: Mission::default(),
            heading: MissionHeading::default(),
            vehicle: VehicleConfig::DoubleIntegrator,
            wind: WindConfig::default(),
            geometry: GeometryRanges::default(),
            geometric: GeometricIntruder::default(),
            track_bounds: TrackBoundsConfig::default(),
            bootstrap_resamples: 2000,
        }
    }
}

/// The default safe distances: the ASTM F3442 cylinder's radius and
/// half-height, m (609.6, 609.6, 76.2).
pub const DEFAULT_SAFE_DISTANCE_M: [f64; 3] = [
    Cylinder::ASTM_F3442.radius_m,
    Cylinder::ASTM_F3442.radius_m,
    Cylinder::ASTM_F3442.half_height_m,
];

/// Most encounters in one run: a merge keeps 8 bytes per encounter and run
/// (the median cost, the separation CDFs), 4 GB at this limit with two
/// shapes; a larger evaluation is several runs with their own seeds.
pub const MAX_ENCOUNTERS: u64 = 100_000_000;
/// Fewest bootstrap resamples: the 2.5 % and 97.5 % percentiles need a few
/// hundred resamples beyond them.
pub const MIN_BOOTSTRAP_RESAMPLES: u64 = 1000;
/// Most bootstrap resamples: each costs a few binomial draws per standard
/// and shape, and 8 bytes while it is sorted (about 1 s and 8 MB at this
/// limit); more only refine the third digit of the interval.
pub const MAX_BOOTSTRAP_RESAMPLES: u64 = 1_000_000;
/// Lowest guidance (and monitor) rate, Hz: stricter than the simulator's
/// general limit, for the volumes a Monte Carlo run scores. The monitor
/// sees the relative state only at the steps, so a step must not carry it
/// across a volume:
/// with the fastest relative motion the limits below allow (ownship
/// [`MAX_MISSION_SPEED_MPS`] plus intruder [`MAX_INTRUDER_SPEED_MPS`] = 450
/// m/s horizontally; [`MAX_INTRUDER_VERTICAL_RATE_MPS`] vertically), a
/// 0.1 s step moves it 45 m and 5 m, under a third of the smallest volume's
/// extent (NMAC: 152.4 m radius, 30.48 m half-height), so the sampled
/// closest approach is within half a step (22.5 m) of the true one.
pub const MIN_RATE_HZ: f64 = 10.0;
/// Highest guidance rate, Hz (stricter than the simulator's): 13 times the
/// paper's 75 Hz, and the cost of an encounter grows with it.
pub const MAX_RATE_HZ: f64 = 1000.0;
/// Fastest ownship, m/s (about 290 kt).
pub const MAX_MISSION_SPEED_MPS: f64 = 150.0;
/// Longest mission, s (2.8 h; an encounter lasts twice as long at most).
pub const MAX_MISSION_TIME_S: f64 = 1e4;
/// Fastest geometric intruder, m/s (about 580 kt; the MIT LL models stop at
/// 300 kt, 154.3 m/s).
pub const MAX_INTRUDER_SPEED_MPS: f64 = 300.0;
/// Fastest geometric climb or descent, m/s (about 9800 ft/min; the MIT LL
/// models' vertical rates stop at 2000 ft/min, 10.2 m/s).
pub const MAX_INTRUDER_VERTICAL_RATE_MPS: f64 = 50.0;
/// Largest horizontal miss distance, m (82 times the DO-365 DWC radius).
pub const MAX_HMD_M: f64 = 1e5;
/// Largest vertical miss distance, m, either way.
pub const MAX_VMD_M: f64 = 1e4;
/// Largest approach angle, degrees, either way.
pub const MAX_APPROACH_DEG: f64 = 360.0;

/// Checks that `range` is `[low, high]` with `min <= low <= high <= max`.
fn check_range(key: &str, range: [f64; 2], [min, max]: [f64; 2]) -> Result<(), McError> {
    let [low, high] = range;
    if low.is_finite() && high.is_finite() && min <= low && low <= high && high <= max {
        Ok(())
    } else {
        Err(config_error(
            key,
            format!("[{low}, {high}] must be finite with {min} <= low <= high <= {max}"),
        ))
    }
}

/// Checks that `value` is in `[min, max]` (an integer count).
fn check_count(key: &str, value: u64, min: u64, max: u64) -> Result<(), McError> {
    if value < min {
        Err(config_error(
            key,
            format!("{value}: must be at least {min}"),
        ))
    } else if value > max {
        Err(config_error(key, format!("{value}: must be at most {max}")))
    } else {
        Ok(())
    }
}

/// Checks that `value` is finite and in `[min, max]`, or in `(0, max]`
/// without a minimum.
fn check_value(
    key: &str,
    value: f64,
    min: Option<f64>,
    max: f64,
    unit: &str,
) -> Result<(), McError> {
    let low_ok = match min {
        Some(min) => value >= min,
        None => value > 0.0,
    };
    if value.is_finite() && low_ok && value <= max {
        return Ok(());
    }
    let range = match min {
        Some(min) => format!("[{min}, {max}]"),
        None => format!("(0, {max}]"),
    };
    Err(config_error(
        key,
        format!("{value}{unit}: must be in {range}{unit}"),
    ))
}

/// Checks a mission against [`MAX_MISSION_SPEED_MPS`] and
/// [`MAX_MISSION_TIME_S`] (the configuration's, or a replayed encounter's).
pub(crate) fn check_mission(mission: &Mission) -> Result<(), McError> {
    check_value(
        "mission.speed_mps",
        mission.speed_mps,
        None,
        MAX_MISSION_SPEED_MPS,
        " m/s",
    )?;
    check_value(
        "mission.mission_time_s",
        mission.mission_time_s,
        None,
        MAX_MISSION_TIME_S,
        " s",
    )
}

impl McConfig {
    /// The intruder's safe distances: those containing the cylinder of
    /// `protect`, or `safe_distance_m`.
    pub fn intruder_safe_distance_m(&self) -> Result<[f64; 3], McError> {
        match self.protect {
            None => Ok(self.safe_distance_m),
            Some(standard) => standard
                .cylinder()
                .containing_ellipsoid_semi_axes_m(self.protect_horizontal_share)
                .map(Into::into)
                .ok_or_else(|| {
                    config_error(
                        "protect_horizontal_share",
                        format!("must be in (0, 1), got {}", self.protect_horizontal_share),
                    )
                }),
        }
    }

    /// The intruder's safety ellipsoid ([`Self::intruder_safe_distance_m`]).
    pub fn intruder_safety(&self) -> Result<SafetyEllipsoid, McError> {
        let key = if self.protect.is_some() {
            "protect"
        } else {
            "safe_distance_m"
        };
        SafetyEllipsoid::try_new(Vector3::from(self.intruder_safe_distance_m()?))
            .map_err(|e| config_error(key, e.to_string()))
    }

    /// Checks every value against its range (docs/monte-carlo.md lists
    /// them); the simulator checks the rest (`t_safe_s`, `inflation`,
    /// `min_time_to_go_s`, the sensor, the safe distances against its own
    /// limits) on one encounter's scenario, and the error names this
    /// configuration's key.
    pub fn validate(&self) -> Result<(), McError> {
        check_count("encounters", self.encounters, 1, MAX_ENCOUNTERS)?;
        check_count("seed", self.seed, 0, MAX_SEED)?;
        check_count(
            "bootstrap_resamples",
            self.bootstrap_resamples,
            MIN_BOOTSTRAP_RESAMPLES,
            MAX_BOOTSTRAP_RESAMPLES,
        )?;
        self.validate_volumes()?;
        self.validate_sensing()?;
        check_value(
            "rate_hz",
            self.rate_hz,
            Some(MIN_RATE_HZ),
            MAX_RATE_HZ,
            " Hz",
        )?;
        self.validate_encounters()?;
        self.heading
            .validate()
            .map_err(|reason| config_error("heading", reason))?;
        self.track_bounds
            .validate()
            .map_err(|e| config_error(&format!("track_bounds.{}", e.field), e.reason))?;
        self.validate_probe_scenario()
    }

    /// The shapes flown, each once, and the intruder's safe distances, set
    /// one way only.
    fn validate_volumes(&self) -> Result<(), McError> {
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
        if self.protect.is_some() && self.safe_distance_m != DEFAULT_SAFE_DISTANCE_M {
            return Err(config_error(
                "safe_distance_m",
                "set either safe_distance_m or protect, which sizes them",
            ));
        }
        self.intruder_safety()?;
        Ok(())
    }

    /// The sensors, and what they see the intruders by: the ADS-B
    /// equipage and the wingspan.
    fn validate_sensing(&self) -> Result<(), McError> {
        if let Some(index) = self
            .sensors
            .iter()
            .position(|s| matches!(s, SensorConfig::Camera(camera) if camera.images))
        {
            return Err(config_error(
                &format!("sensors[{index}].images"),
                "image-in-the-loop cameras fly single runs only (wellclear run); the Monte Carlo uses the calibrated probabilistic camera",
            ));
        }
        if !(0.0..=1.0).contains(&self.equipage) {
            return Err(config_error(
                "equipage",
                format!("{}: must be a fraction in [0, 1]", self.equipage),
            ));
        }
        check_value(
            "intruder_wingspan_m",
            self.intruder_wingspan_m,
            Some(wellclear_sim::validation::MIN_WINGSPAN_M),
            wellclear_sim::validation::MAX_WINGSPAN_M,
            " m",
        )
    }

    /// The remaining values, checked by building one scenario: the
    /// simulator's errors then name this configuration's keys.
    fn validate_probe_scenario(&self) -> Result<(), McError> {
        let probe = Encounter {
            index: 0,
            model: SourceName::Geometric,
            mission: self.mission,
            heading_deg: 0.0,
            cpa_time_s: self.geometry.cpa_time_s[0],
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
        let shape = self.shapes.first().copied();
        let scenario = self.scenario(&probe, shape)?;
        scenario
            .validate()
            .map_err(|e| config_error(&config_key(e.field), e.reason))?;
        Ok(())
    }

    /// Whether the unmitigated run is scored from inside the mitigated one
    /// ([`crate::shadow`]): exact only for the paper's double integrator in
    /// still air, whose forward motion the guidance does not touch;
    /// otherwise it is flown.
    pub fn shadows_unmitigated(&self) -> bool {
        self.vehicle == VehicleConfig::DoubleIntegrator && self.wind.is_still()
    }

    /// The mission, the geometry ranges and the geometric intruders.
    fn validate_encounters(&self) -> Result<(), McError> {
        check_mission(&self.mission)?;
        let g = &self.geometry;
        check_range(
            "geometry.cpa_time_s",
            g.cpa_time_s,
            [0.0, self.mission.mission_time_s],
        )?;
        check_range("geometry.hmd_m", g.hmd_m, [0.0, MAX_HMD_M])?;
        check_range("geometry.vmd_m", g.vmd_m, [-MAX_VMD_M, MAX_VMD_M])?;
        check_range(
            "geometry.approach_deg",
            g.approach_deg,
            [-MAX_APPROACH_DEG, MAX_APPROACH_DEG],
        )?;
        check_range(
            "geometric.speed_mps",
            self.geometric.speed_mps,
            [0.0, MAX_INTRUDER_SPEED_MPS],
        )?;
        check_range(
            "geometric.vertical_rate_mps",
            self.geometric.vertical_rate_mps,
            [
                -MAX_INTRUDER_VERTICAL_RATE_MPS,
                MAX_INTRUDER_VERTICAL_RATE_MPS,
            ],
        )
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

    /// Derived from the cylinder, the defaults are still the literals every
    /// Monte Carlo figure of the README was measured with, bit for bit.
    #[test]
    fn default_safe_distances_are_the_f3442_literals() {
        assert_eq!(DEFAULT_SAFE_DISTANCE_M, [609.6, 609.6, 76.2]);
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
        for (key, config) in cases.into_iter().chain(beyond_the_limits()) {
            match config.validate() {
                Err(McError::Config { key: k, .. }) => assert_eq!(k, key),
                other => panic!("{key}: {other:?}"),
            }
        }
    }

    /// One configuration per limit, just beyond it.
    fn beyond_the_limits() -> Vec<(&'static str, McConfig)> {
        let with_geometry = |geometry: GeometryRanges| McConfig {
            geometry,
            ..small()
        };
        let with_intruder = |geometric: GeometricIntruder| McConfig {
            geometric,
            ..small()
        };
        let with_mission = |mission: Mission| McConfig {
            mission,
            geometry: GeometryRanges {
                cpa_time_s: [0.0, 0.0],
                ..GeometryRanges::default()
            },
            ..small()
        };
        vec![
            (
                "encounters",
                McConfig {
                    encounters: MAX_ENCOUNTERS + 1,
                    ..small()
                },
            ),
            (
                "encounters",
                McConfig {
                    encounters: u64::MAX,
                    ..small()
                },
            ),
            (
                "seed",
                McConfig {
                    seed: MAX_SEED + 1,
                    ..small()
                },
            ),
            (
                "bootstrap_resamples",
                McConfig {
                    bootstrap_resamples: MAX_BOOTSTRAP_RESAMPLES + 1,
                    ..small()
                },
            ),
            (
                "rate_hz",
                McConfig {
                    rate_hz: 0.001,
                    sensor: McSensor {
                        rate_hz: 0.001,
                        ..McSensor::default()
                    },
                    ..small()
                },
            ),
            (
                "rate_hz",
                McConfig {
                    rate_hz: MIN_RATE_HZ - 0.5,
                    sensor: McSensor {
                        rate_hz: 5.0,
                        ..McSensor::default()
                    },
                    ..small()
                },
            ),
            (
                "rate_hz",
                McConfig {
                    rate_hz: MAX_RATE_HZ * 2.0,
                    ..small()
                },
            ),
            (
                "mission.speed_mps",
                with_mission(Mission {
                    speed_mps: MAX_MISSION_SPEED_MPS + 1.0,
                    ..Mission::default()
                }),
            ),
            (
                "mission.mission_time_s",
                with_mission(Mission {
                    mission_time_s: MAX_MISSION_TIME_S + 1.0,
                    ..Mission::default()
                }),
            ),
            (
                "mission.mission_time_s",
                with_mission(Mission {
                    mission_time_s: f64::NAN,
                    ..Mission::default()
                }),
            ),
            (
                "geometry.hmd_m",
                with_geometry(GeometryRanges {
                    hmd_m: [0.0, MAX_HMD_M * 2.0],
                    ..GeometryRanges::default()
                }),
            ),
            (
                "geometry.hmd_m",
                with_geometry(GeometryRanges {
                    hmd_m: [-1.0, 5.0],
                    ..GeometryRanges::default()
                }),
            ),
            (
                "geometry.vmd_m",
                with_geometry(GeometryRanges {
                    vmd_m: [-MAX_VMD_M * 2.0, 0.0],
                    ..GeometryRanges::default()
                }),
            ),
            (
                "geometry.approach_deg",
                with_geometry(GeometryRanges {
                    approach_deg: [0.0, 720.0],
                    ..GeometryRanges::default()
                }),
            ),
            (
                "geometry.cpa_time_s",
                with_geometry(GeometryRanges {
                    cpa_time_s: [-1.0, 100.0],
                    ..GeometryRanges::default()
                }),
            ),
            (
                "geometric.speed_mps",
                with_intruder(GeometricIntruder {
                    speed_mps: [10.0, MAX_INTRUDER_SPEED_MPS + 1.0],
                    ..GeometricIntruder::default()
                }),
            ),
            (
                "geometric.vertical_rate_mps",
                with_intruder(GeometricIntruder {
                    vertical_rate_mps: [-MAX_INTRUDER_VERTICAL_RATE_MPS - 1.0, 0.0],
                    ..GeometricIntruder::default()
                }),
            ),
        ]
    }

    #[test]
    fn the_limits_themselves_are_valid() {
        let config = McConfig {
            encounters: MAX_ENCOUNTERS,
            seed: MAX_SEED,
            bootstrap_resamples: MAX_BOOTSTRAP_RESAMPLES,
            rate_hz: MIN_RATE_HZ,
            sensor: McSensor {
                rate_hz: MIN_RATE_HZ,
                ..McSensor::default()
            },
            geometry: GeometryRanges {
                hmd_m: [0.0, MAX_HMD_M],
                vmd_m: [-MAX_VMD_M, MAX_VMD_M],
                approach_deg: [-MAX_APPROACH_DEG, MAX_APPROACH_DEG],
                ..GeometryRanges::default()
            },
            geometric: GeometricIntruder {
                speed_mps: [0.0, MAX_INTRUDER_SPEED_MPS],
                vertical_rate_mps: [
                    -MAX_INTRUDER_VERTICAL_RATE_MPS,
                    MAX_INTRUDER_VERTICAL_RATE_MPS,
                ],
            },
            ..small()
        };
        assert_eq!(config.validate().map_err(|e| e.to_string()), Ok(()));
        let fast = McConfig {
            rate_hz: MAX_RATE_HZ,
            mission: Mission {
                speed_mps: MAX_MISSION_SPEED_MPS,
                mission_time_s: 100.0,
            },
            geometry: GeometryRanges {
                cpa_time_s: [50.0, 60.0],
                ..GeometryRanges::default()
            },
            ..small()
        };
        assert_eq!(fast.validate().map_err(|e| e.to_string()), Ok(()));
    }

    #[test]
    fn messages_give_the_value_and_the_range() {
        let message = |config: McConfig| config.validate().unwrap_err().to_string();
        assert_eq!(
            message(McConfig {
                encounters: u64::MAX,
                ..small()
            }),
            "encounters: 18446744073709551615: must be at most 100000000"
        );
        assert_eq!(
            message(McConfig {
                seed: u64::MAX,
                ..small()
            }),
            "seed: 18446744073709551615: must be at most 9223372036854775807"
        );
        assert_eq!(
            message(McConfig {
                rate_hz: 0.001,
                ..small()
            }),
            "rate_hz: 0.001 Hz: must be in [10, 1000] Hz"
        );
        assert_eq!(
            message(McConfig {
                geometric: GeometricIntruder {
                    speed_mps: [10.0, 1e6],
                    ..GeometricIntruder::default()
                },
                ..small()
            }),
            "geometric.speed_mps: [10, 1000000] must be finite with 0 <= low <= high <= 300"
        );
    }
}
