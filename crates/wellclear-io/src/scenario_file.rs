//! The scenario file format (TOML) and its translation into a
//! [`wellclear_sim::Scenario`].
//!
//! Unknown keys are errors. Units are SI, the frame NED (x forward/north,
//! y right/east, z down), vectors are 3-element arrays. See the README's
//! "Scenario format" for the full reference.
//!
//! # Sensing
//!
//! - `[sensor]` (`rate_hz`, `position_sigma_m`, `velocity_sigma_mps`,
//!   `extrapolate`, `seed`) is the paper's sensor with those settings,
//!   [`SensingConfig::paper`], as it always was; a file without sensing
//!   keys flies the paper's sensor at its defaults. `sensor.seed` is the
//!   seed of every sensor.
//! - `[[sensors]]` tables replace it: each has a `kind` (`"position"`,
//!   `"adsb"`, `"camera"`, `"radar"`, or `"paper"` alone) and that kind's
//!   settings, named as the fields of [`wellclear_sense::config`]
//!   ([`PositionSensor`], [`AdsbSensor`], [`CameraSensor`],
//!   [`RadarSensor`], [`PaperSensor`]), each optional with the struct's
//!   default. A key that is not a setting of the table's kind is refused
//!   with the line and column of the key (or of its table, for a key of
//!   another kind that sorts before `kind`). With `[[sensors]]`, `[sensor]`
//!   may hold only `seed`.
//! - `[tracker]`: the [`TrackerConfig`] fields, each optional with its
//!   default (unused by the paper's sensor, which warns).
//! - `[avoidance] uncertainty` (`"none"`, `"inflate"`, `"probability"`),
//!   `confidence_sigmas` and `probability_threshold`: the core's
//!   [`UncertaintyOptions`].
//! - `[[obstacle]] wingspan_m` (default
//!   [`ObstacleConfig::DEFAULT_WINGSPAN_M`]), `adsb_equipped` (default
//!   true) and `known` (default false: a map obstacle the planner sees
//!   exactly instead of sensing it).
//!
//! ```
//! let text = r#"
//! name = "two sensors"
//! [ownship]
//! position_m = [0.0, 0.0, 0.0]
//! velocity_mps = [30.0, 0.0, 0.0]
//! [destination]
//! position_m = [3000.0, 0.0, 0.0]
//! [[sensors]]
//! kind = "adsb"
//! nacp = 10
//! [[sensors]]
//! kind = "camera"
//! [tracker]
//! confirm_hits = 2
//! "#;
//! let (s, _) = wellclear_io::parse_scenario(text, "two.toml").unwrap();
//! assert_eq!(s.sensing.label(), "adsb+camera");
//! assert_eq!(s.sensing.tracker.confirm_hits, 2);
//! ```

use std::path::Path;

use nalgebra::{Point3, Vector3};
use serde::Deserialize;
use wellclear_core::OwnshipState;
use wellclear_core::assessment::{
    AssessmentError, AssessmentOptions, AvoidanceShape, MovingObstacleModel, SafeTime, ThreatTime,
};
use wellclear_core::ellipsoid::SafetyEllipsoid;
use wellclear_core::frame::GuidanceFrame;
use wellclear_core::guidance::{GuidanceLaw, GuidanceOptions, TerminalWeights};
use wellclear_core::planner::{Arrival, PlannerOptions, Switching};
use wellclear_core::steering::{AvoidanceSpeed, Steering};
use wellclear_core::uncertainty::{UncertaintyMode, UncertaintyOptions};
use wellclear_core::vehicle::VehicleConfig;
use wellclear_core::volume::{DEFAULT_PROTECT_HORIZONTAL_SHARE, Standard};
use wellclear_sense::SensorKind;
use wellclear_sense::config::{
    AdsbSensor, CameraSensor, PaperSensor, PositionSensor, RadarSensor, SensorConfig, TrackerConfig,
};
use wellclear_sim::Scenario;
use wellclear_sim::scenario::WindConfig;
use wellclear_sim::scenario::{
    DestinationConfig, ObstacleConfig, ScenarioField, ScenarioWarning, SensingConfig,
    SimulationConfig,
};
use wellclear_sim::validation::safe_distance_problem;

/// Bad input: a file that cannot be read, parsed or accepted. Its `Display`
/// is one line naming the file, the key and the reason.
#[derive(Debug, thiserror::Error)]
pub enum InputError {
    /// The file cannot be read.
    #[error("{origin}: cannot read: {source}")]
    Read {
        /// File name.
        origin: String,
        /// Why.
        source: std::io::Error,
    },
    /// TOML syntax error.
    #[error("{origin}:{line}:{column}: TOML syntax error: {message}")]
    Syntax {
        /// File name.
        origin: String,
        /// 1-based line.
        line: usize,
        /// 1-based column.
        column: usize,
        /// What the parser says.
        message: String,
    },
    /// A key is unknown, missing, of the wrong type or out of range.
    #[error("{origin}{location}: {key}: {reason}")]
    Field {
        /// File name.
        origin: String,
        /// `:line:column` when known, else empty.
        location: String,
        /// Key path, e.g. `obstacle[1].safe_distance_m`.
        key: String,
        /// Why it is rejected.
        reason: String,
    },
}

/// The `law` key: a guidance law by its name (`spn`, `sor`,
/// `optimal(m=…, n=…)`), or the bare word `optimal`, whose weights are the
/// section's `m` and `n` keys (the documented form).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum LawKey {
    /// A complete law.
    Law(GuidanceLaw),
    /// `optimal`, weights from `m` and `n`.
    OptimalWithWeightKeys,
}

impl Default for LawKey {
    fn default() -> Self {
        Self::Law(GuidanceLaw::ProportionalNavigation)
    }
}

impl std::str::FromStr for LawKey {
    type Err = wellclear_core::ParseNameError;

    fn from_str(text: &str) -> Result<Self, Self::Err> {
        if text == "optimal" {
            Ok(Self::OptimalWithWeightKeys)
        } else {
            text.parse().map(Self::Law)
        }
    }
}

impl<'de> Deserialize<'de> for LawKey {
    fn deserialize<D: serde::Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        wellclear_core::named::deserialize_from_str(deserializer)
    }
}

/// `[guidance]`.
#[derive(Clone, Debug, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct GuidanceSection {
    /// `spn` (default), `sor` or `optimal` (with `m` and `n`).
    #[serde(default)]
    pub law: LawKey,
    /// Terminal position weight (only with `law = "optimal"`), may be `inf`.
    pub m: Option<f64>,
    /// Terminal velocity weight (only with `law = "optimal"`), may be `inf`.
    pub n: Option<f64>,
    /// Floor on the time to go in the gains, s (default 2).
    pub min_time_to_go_s: Option<f64>,
    /// `leg` (default: x along the leg, any heading) or `world` (x north,
    /// the paper's; the built-ins S and D).
    pub frame: Option<GuidanceFrame>,
    /// `constant-speed` (default, the paper's) or `paced`: slow down along
    /// the leg when the climb or descent to the destination needs it.
    pub arrival: Option<Arrival>,
}

/// `[avoidance]`.
#[derive(Clone, Debug, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct AvoidanceSection {
    /// `t_safe`, s (default 60).
    pub t_safe_s: Option<f64>,
    /// Inflation of `d_safe`, fraction in [0, 1) (default 0.01).
    pub inflation: Option<f64>,
    /// `ellipsoid` (default) or `sphere`.
    pub shape: Option<AvoidanceShape>,
    /// `relative` (default), `frozen` or `mixed`.
    pub moving_obstacles: Option<MovingObstacleModel>,
    /// `every-step` (default), `latched` or `hysteresis`.
    pub switching: Option<Switching>,
    /// How far the relative path must clear an avoided volume before
    /// `hysteresis` releases it, a fraction of the volume (default 0).
    pub release_margin: Option<f64>,
    /// Lead time of escape waypoints, s (default 1).
    pub escape_lead_time_s: Option<f64>,
    /// How the estimate's uncertainty enters the criticality test: `none`
    /// (default, the paper's), `inflate` or `probability`.
    pub uncertainty: Option<UncertaintyMode>,
    /// Confidence of `inflate`, in σ of the relative position.
    pub confidence_sigmas: Option<f64>,
    /// Probability of a violation above which `probability` acts.
    pub probability_threshold: Option<f64>,
    /// `waypoint` (default, the paper's Eq. 24) or `velocity`: how aiming
    /// points are steered to.
    pub steering: Option<Steering>,
    /// `cruise` (default: the velocity only turned) or `within-limits`
    /// (any speed within the vehicle's limits): the speed `velocity`
    /// steering avoids at.
    pub avoidance_speed: Option<AvoidanceSpeed>,
    /// `closest-approach` (default, the paper's) or `entry`: which time of
    /// an encounter is compared with `t_safe`.
    pub threat_time: Option<ThreatTime>,
    /// `constant` (default, the paper's `t_safe_s`) or `maneuver`: derived
    /// from the maneuver the vehicle needs, capped by `t_safe_s`.
    pub safe_time: Option<SafeTime>,
    /// How many times the least maneuver's time `maneuver` starts ahead, in
    /// [1, 10] (default 8).
    pub safe_time_factor: Option<f64>,
    /// A standard (`nmac`, `astm-f3442`, `do365`) whose cylinder sizes the
    /// safe distances of every obstacle that gives none.
    pub protect: Option<Standard>,
    /// Which containing ellipsoid `protect` takes, `u = r²/a²` in (0, 1)
    /// (default 0.5).
    pub protect_horizontal_share: Option<f64>,
}

/// `[simulation]`.
#[derive(Clone, Debug, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct SimulationSection {
    /// Guidance rate, Hz (default 75).
    pub rate_hz: Option<f64>,
    /// Stop time, s (default: twice the nominal flight time plus 10 s).
    pub max_time_s: Option<f64>,
    /// Avoid obstacles (default true); `false` flies the unmitigated baseline.
    pub avoidance: Option<bool>,
}

/// `[sensor]`: the paper's sensor, and the seed of every sensor. With
/// `[[sensors]]` tables, only `seed`.
#[derive(Clone, Debug, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct SensorSection {
    /// Measurement rate, Hz (default 15).
    pub rate_hz: Option<f64>,
    /// Position noise σ per axis, m (default 5).
    pub position_sigma_m: Option<f64>,
    /// Velocity noise σ per axis, m/s (default 0).
    pub velocity_sigma_mps: Option<f64>,
    /// Noise seed (default 1), in `[0, MAX_SEED]`.
    #[serde(default, deserialize_with = "seed::deserialize")]
    pub seed: Option<u64>,
    /// Predict the last measurement forward between measurements (default true).
    pub extrapolate: Option<bool>,
}

impl SensorSection {
    /// The paper sensor's settings it holds, by key, when set.
    fn paper_keys_set(&self) -> Vec<&'static str> {
        [
            ("rate_hz", self.rate_hz.is_some()),
            ("position_sigma_m", self.position_sigma_m.is_some()),
            ("velocity_sigma_mps", self.velocity_sigma_mps.is_some()),
            ("extrapolate", self.extrapolate.is_some()),
        ]
        .into_iter()
        .filter_map(|(key, set)| set.then_some(key))
        .collect()
    }

    /// The paper's sensor with these settings (defaults for the others).
    fn paper(&self) -> PaperSensor {
        let defaults = PaperSensor::default();
        PaperSensor {
            rate_hz: self.rate_hz.unwrap_or(defaults.rate_hz),
            position_sigma_m: self.position_sigma_m.unwrap_or(defaults.position_sigma_m),
            velocity_sigma_mps: self
                .velocity_sigma_mps
                .unwrap_or(defaults.velocity_sigma_mps),
            extrapolate: self.extrapolate.unwrap_or(defaults.extrapolate),
        }
    }
}

/// The keys of a `[[sensors]]` table of each kind (`kind` first), as the
/// fields of [`wellclear_sense::config`] name them.
const PAPER_KEYS: &[&str] = &[
    "kind",
    "rate_hz",
    "position_sigma_m",
    "velocity_sigma_mps",
    "extrapolate",
];
const POSITION_KEYS: &[&str] = &["kind", "rate_hz", "sigma_m"];
const ADSB_KEYS: &[&str] = &[
    "kind",
    "rate_hz",
    "nacp",
    "nacv",
    "latency_s",
    "reception_range_m",
    "max_range_m",
    "dropout_probability",
];
const CAMERA_KEYS: &[&str] = &[
    "kind",
    "rate_hz",
    "sigma_rad",
    "azimuth_field_deg",
    "elevation_field_deg",
    "half_detection_range_m",
    "max_detection_probability",
    "range_from_size",
    "size_prior_sigma",
    "size_sigma_rad",
    "images",
];
const RADAR_KEYS: &[&str] = &[
    "kind",
    "rate_hz",
    "range_sigma_m",
    "azimuth_sigma_deg",
    "elevation_sigma_deg",
    "azimuth_field_deg",
    "elevation_field_deg",
    "max_range_m",
    "detection_probability",
];
/// Every key of any kind, in the order of the kinds.
const SENSOR_KEYS: &[&str] = &[
    "kind",
    "rate_hz",
    "position_sigma_m",
    "velocity_sigma_mps",
    "extrapolate",
    "sigma_m",
    "nacp",
    "nacv",
    "latency_s",
    "reception_range_m",
    "max_range_m",
    "dropout_probability",
    "sigma_rad",
    "azimuth_field_deg",
    "elevation_field_deg",
    "half_detection_range_m",
    "max_detection_probability",
    "range_from_size",
    "size_prior_sigma",
    "size_sigma_rad",
    "images",
    "range_sigma_m",
    "azimuth_sigma_deg",
    "elevation_sigma_deg",
    "detection_probability",
];

/// The keys of a `[[sensors]]` table of `kind`.
fn sensor_keys(kind: SensorKind) -> &'static [&'static str] {
    match kind {
        SensorKind::Paper => PAPER_KEYS,
        SensorKind::Position => POSITION_KEYS,
        SensorKind::Adsb => ADSB_KEYS,
        SensorKind::Camera => CAMERA_KEYS,
        SensorKind::Radar => RADAR_KEYS,
    }
}

/// A setting's value as a `[[sensors]]` table writes it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum SensorSetting {
    /// A float (rates, σ, ranges, fields, probabilities).
    Number(f64),
    /// A small integer (`nacp`, `nacv`).
    Category(u8),
    /// A switch (`extrapolate`, `range_from_size`, `images`).
    Switch(bool),
}

/// One `[[sensors]]` table: its kind and the settings it sets (the others
/// take the defaults of the kind's struct).
#[derive(Clone, Debug, PartialEq)]
pub struct SensorTable {
    /// `kind`.
    pub kind: SensorKind,
    /// The settings the table sets, by key, in the file's order.
    pub settings: Vec<(&'static str, SensorSetting)>,
}

/// `[ownship]`.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OwnshipSection {
    /// Initial position, NED, m.
    #[serde(deserialize_with = "wellclear_core::exact_array::deserialize")]
    pub position_m: [f64; 3],
    /// Initial velocity, NED, m/s; x is the constant forward speed (> 0).
    #[serde(deserialize_with = "wellclear_core::exact_array::deserialize")]
    pub velocity_mps: [f64; 3],
}

/// `[destination]`.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DestinationSection {
    /// Position, NED, m: anywhere in the leg frame (at least 1 µm from
    /// the ownship), ahead of it in x in the world frame.
    #[serde(deserialize_with = "wellclear_core::exact_array::deserialize")]
    pub position_m: [f64; 3],
    /// Arrival tolerance, m (default 5).
    pub tolerance_m: Option<f64>,
}

impl SensorTable {
    fn number(&self, key: &str) -> Option<f64> {
        self.settings.iter().find_map(|(k, value)| match value {
            SensorSetting::Number(v) if *k == key => Some(*v),
            _ => None,
        })
    }

    fn category(&self, key: &str) -> Option<u8> {
        self.settings.iter().find_map(|(k, value)| match value {
            SensorSetting::Category(v) if *k == key => Some(*v),
            _ => None,
        })
    }

    fn switch(&self, key: &str) -> Option<bool> {
        self.settings.iter().find_map(|(k, value)| match value {
            SensorSetting::Switch(v) if *k == key => Some(*v),
            _ => None,
        })
    }

    /// The sensor it configures: its settings, the kind's defaults for the
    /// others.
    pub fn config(&self) -> SensorConfig {
        let number = |key: &str, default: f64| self.number(key).unwrap_or(default);
        let category = |key: &str, default: u8| self.category(key).unwrap_or(default);
        let switch = |key: &str, default: bool| self.switch(key).unwrap_or(default);
        match self.kind {
            SensorKind::Paper => {
                let d = PaperSensor::default();
                SensorConfig::Paper(PaperSensor {
                    rate_hz: number("rate_hz", d.rate_hz),
                    position_sigma_m: number("position_sigma_m", d.position_sigma_m),
                    velocity_sigma_mps: number("velocity_sigma_mps", d.velocity_sigma_mps),
                    extrapolate: switch("extrapolate", d.extrapolate),
                })
            }
            SensorKind::Position => {
                let d = PositionSensor::default();
                SensorConfig::Position(PositionSensor {
                    rate_hz: number("rate_hz", d.rate_hz),
                    sigma_m: number("sigma_m", d.sigma_m),
                })
            }
            SensorKind::Adsb => {
                let d = AdsbSensor::default();
                SensorConfig::Adsb(AdsbSensor {
                    rate_hz: number("rate_hz", d.rate_hz),
                    nacp: category("nacp", d.nacp),
                    nacv: category("nacv", d.nacv),
                    latency_s: number("latency_s", d.latency_s),
                    reception_range_m: number("reception_range_m", d.reception_range_m),
                    max_range_m: number("max_range_m", d.max_range_m),
                    dropout_probability: number("dropout_probability", d.dropout_probability),
                })
            }
            SensorKind::Camera => {
                let d = CameraSensor::default();
                SensorConfig::Camera(CameraSensor {
                    rate_hz: number("rate_hz", d.rate_hz),
                    sigma_rad: number("sigma_rad", d.sigma_rad),
                    azimuth_field_deg: number("azimuth_field_deg", d.azimuth_field_deg),
                    elevation_field_deg: number("elevation_field_deg", d.elevation_field_deg),
                    half_detection_range_m: number(
                        "half_detection_range_m",
                        d.half_detection_range_m,
                    ),
                    max_detection_probability: number(
                        "max_detection_probability",
                        d.max_detection_probability,
                    ),
                    range_from_size: switch("range_from_size", d.range_from_size),
                    size_prior_sigma: number("size_prior_sigma", d.size_prior_sigma),
                    size_sigma_rad: number("size_sigma_rad", d.size_sigma_rad),
                    images: switch("images", d.images),
                })
            }
            SensorKind::Radar => {
                let d = RadarSensor::default();
                SensorConfig::Radar(RadarSensor {
                    rate_hz: number("rate_hz", d.rate_hz),
                    range_sigma_m: number("range_sigma_m", d.range_sigma_m),
                    azimuth_sigma_deg: number("azimuth_sigma_deg", d.azimuth_sigma_deg),
                    elevation_sigma_deg: number("elevation_sigma_deg", d.elevation_sigma_deg),
                    azimuth_field_deg: number("azimuth_field_deg", d.azimuth_field_deg),
                    elevation_field_deg: number("elevation_field_deg", d.elevation_field_deg),
                    max_range_m: number("max_range_m", d.max_range_m),
                    detection_probability: number("detection_probability", d.detection_probability),
                })
            }
        }
    }
}

/// The settings of `sensor` by key, in the order of its kind's keys (after
/// `kind`): what a `[[sensors]]` table of it would write.
pub fn sensor_settings(sensor: &SensorConfig) -> Vec<(&'static str, SensorSetting)> {
    use SensorSetting::{Category, Number, Switch};
    match sensor {
        SensorConfig::Paper(s) => vec![
            ("rate_hz", Number(s.rate_hz)),
            ("position_sigma_m", Number(s.position_sigma_m)),
            ("velocity_sigma_mps", Number(s.velocity_sigma_mps)),
            ("extrapolate", Switch(s.extrapolate)),
        ],
        SensorConfig::Position(s) => vec![
            ("rate_hz", Number(s.rate_hz)),
            ("sigma_m", Number(s.sigma_m)),
        ],
        SensorConfig::Adsb(s) => vec![
            ("rate_hz", Number(s.rate_hz)),
            ("nacp", Category(s.nacp)),
            ("nacv", Category(s.nacv)),
            ("latency_s", Number(s.latency_s)),
            ("reception_range_m", Number(s.reception_range_m)),
            ("max_range_m", Number(s.max_range_m)),
            ("dropout_probability", Number(s.dropout_probability)),
        ],
        SensorConfig::Camera(s) => vec![
            ("rate_hz", Number(s.rate_hz)),
            ("sigma_rad", Number(s.sigma_rad)),
            ("azimuth_field_deg", Number(s.azimuth_field_deg)),
            ("elevation_field_deg", Number(s.elevation_field_deg)),
            ("half_detection_range_m", Number(s.half_detection_range_m)),
            (
                "max_detection_probability",
                Number(s.max_detection_probability),
            ),
            ("range_from_size", Switch(s.range_from_size)),
            ("size_prior_sigma", Number(s.size_prior_sigma)),
            ("size_sigma_rad", Number(s.size_sigma_rad)),
            ("images", Switch(s.images)),
        ],
        SensorConfig::Radar(s) => vec![
            ("rate_hz", Number(s.rate_hz)),
            ("range_sigma_m", Number(s.range_sigma_m)),
            ("azimuth_sigma_deg", Number(s.azimuth_sigma_deg)),
            ("elevation_sigma_deg", Number(s.elevation_sigma_deg)),
            ("azimuth_field_deg", Number(s.azimuth_field_deg)),
            ("elevation_field_deg", Number(s.elevation_field_deg)),
            ("max_range_m", Number(s.max_range_m)),
            ("detection_probability", Number(s.detection_probability)),
        ],
    }
}

impl std::fmt::Display for SensorSetting {
    /// As TOML writes it (`15.0`, `9`, `true`).
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::Number(v) => write!(f, "{}", toml_number(*v)),
            Self::Category(v) => write!(f, "{v}"),
            Self::Switch(v) => write!(f, "{v}"),
        }
    }
}

/// A float as TOML writes it: `15.0`, `0.0005`, `1e-7`, `inf`, `nan`.
fn toml_number(value: f64) -> String {
    if value.is_nan() {
        "nan".to_owned()
    } else if value.is_infinite() {
        if value > 0.0 { "inf" } else { "-inf" }.to_owned()
    } else {
        format!("{value:?}")
    }
}

/// The serde side of `[[sensors]]`: the keys are checked against the
/// table's kind as they come, so an unknown key is refused at its line and
/// column. TOML hands a table's keys over sorted: a key that sorts before
/// `kind` is checked against every kind's settings at once, then against
/// its own kind when `kind` has been read, at the table's position.
mod vehicle;
pub use vehicle::{VehicleSection, vehicle_settings};

mod sensor_table {
    use serde::de::{self, DeserializeSeed, Deserializer, MapAccess, Visitor};
    use wellclear_sense::SensorKind;

    use super::{SENSOR_KEYS, SensorSetting, SensorTable, sensor_keys};

    /// A key of the table: `kind`, or a setting.
    enum TableKey {
        Kind,
        Setting(&'static str),
    }

    /// "`key` is not a setting": of the kind if it is known.
    fn unknown(key: &str, kind: Option<SensorKind>) -> String {
        match kind {
            Some(kind) => {
                let expected = sensor_keys(kind)
                    .iter()
                    .map(|k| format!("`{k}`"))
                    .collect::<Vec<_>>()
                    .join(", ");
                format!("unknown field `{key}` for kind \"{kind}\", expected one of {expected}")
            }
            None => format!(
                "unknown field `{key}`, expected `kind` or a setting of a sensor kind (see the README's [[sensors]] keys)"
            ),
        }
    }

    /// The next key, checked against the kind read so far.
    struct KeySeed(Option<SensorKind>);

    impl<'de> DeserializeSeed<'de> for KeySeed {
        type Value = TableKey;

        fn deserialize<D: Deserializer<'de>>(self, deserializer: D) -> Result<TableKey, D::Error> {
            deserializer.deserialize_identifier(self)
        }
    }

    impl Visitor<'_> for KeySeed {
        type Value = TableKey;

        fn expecting(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
            f.write_str("a key of a [[sensors]] table")
        }

        fn visit_str<E: de::Error>(self, key: &str) -> Result<TableKey, E> {
            if key == "kind" {
                return Ok(TableKey::Kind);
            }
            let allowed = self.0.map_or(SENSOR_KEYS, sensor_keys);
            allowed
                .iter()
                .find(|k| **k == key)
                .map(|k| TableKey::Setting(k))
                .ok_or_else(|| E::custom(unknown(key, self.0)))
        }
    }

    /// `kind`, by the kind's name.
    struct Kind(SensorKind);

    impl<'de> de::Deserialize<'de> for Kind {
        fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
            wellclear_core::named::deserialize_from_str(deserializer).map(Self)
        }
    }

    struct Table;

    impl<'de> Visitor<'de> for Table {
        type Value = SensorTable;

        fn expecting(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
            f.write_str("a [[sensors]] table")
        }

        fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<SensorTable, A::Error> {
            let mut kind = None;
            let mut settings = Vec::new();
            while let Some(key) = map.next_key_seed(KeySeed(kind))? {
                match key {
                    TableKey::Kind => kind = Some(map.next_value::<Kind>()?.0),
                    TableKey::Setting(key) => {
                        let value = match key {
                            "nacp" | "nacv" => SensorSetting::Category(map.next_value()?),
                            "extrapolate" | "range_from_size" | "images" => {
                                SensorSetting::Switch(map.next_value()?)
                            }
                            _ => SensorSetting::Number(map.next_value()?),
                        };
                        settings.push((key, value));
                    }
                }
            }
            let kind = kind.ok_or_else(|| de::Error::missing_field("kind"))?;
            // Keys written before `kind`.
            if let Some((key, _)) = settings
                .iter()
                .find(|(key, _)| !sensor_keys(kind).contains(key))
            {
                return Err(de::Error::custom(unknown(key, Some(kind))));
            }
            Ok(SensorTable { kind, settings })
        }
    }

    impl<'de> de::Deserialize<'de> for SensorTable {
        fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
            deserializer.deserialize_struct("SensorTable", SENSOR_KEYS, Table)
        }
    }
}

/// `[tracker]`: the tracker of the sensors but `paper`
/// ([`TrackerConfig`]; each key defaults to its field's default).
#[derive(Clone, Debug, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct TrackerSection {
    /// White-acceleration spectral density per axis, m²/s³ (default 4).
    pub acceleration_psd_m2ps3: Option<f64>,
    /// Probability inside the association gate (default 0.999).
    pub gate_probability: Option<f64>,
    /// Hits that confirm a track, M of M-of-N (default 3).
    pub confirm_hits: Option<u32>,
    /// Scans of the confirmation window, N of M-of-N (default 5).
    pub confirm_window: Option<u32>,
    /// Delete a track after this long without an update, s (default 4).
    pub delete_after_s: Option<f64>,
    /// Delete a track whose position σ exceeds this, m (default 1000).
    pub max_position_sigma_m: Option<f64>,
    /// Velocity σ per axis of a new track, m/s (default 60).
    pub initial_velocity_sigma_mps: Option<f64>,
    /// Range prior of a track started from a bearing, m (default 3000).
    pub bearing_range_prior_m: Option<f64>,
    /// Its σ, m (default 2000).
    pub bearing_range_prior_sigma_m: Option<f64>,
}

impl TrackerSection {
    /// The tracker's settings (defaults for the keys not set).
    pub fn config(&self) -> TrackerConfig {
        let d = TrackerConfig::default();
        TrackerConfig {
            acceleration_psd_m2ps3: self
                .acceleration_psd_m2ps3
                .unwrap_or(d.acceleration_psd_m2ps3),
            gate_probability: self.gate_probability.unwrap_or(d.gate_probability),
            confirm_hits: self.confirm_hits.unwrap_or(d.confirm_hits),
            confirm_window: self.confirm_window.unwrap_or(d.confirm_window),
            delete_after_s: self.delete_after_s.unwrap_or(d.delete_after_s),
            max_position_sigma_m: self.max_position_sigma_m.unwrap_or(d.max_position_sigma_m),
            initial_velocity_sigma_mps: self
                .initial_velocity_sigma_mps
                .unwrap_or(d.initial_velocity_sigma_mps),
            bearing_range_prior_m: self
                .bearing_range_prior_m
                .unwrap_or(d.bearing_range_prior_m),
            bearing_range_prior_sigma_m: self
                .bearing_range_prior_sigma_m
                .unwrap_or(d.bearing_range_prior_sigma_m),
        }
    }
}

/// The settings of `tracker` by key, as `[tracker]` writes them.
pub fn tracker_settings(tracker: &TrackerConfig) -> Vec<(&'static str, String)> {
    let n = toml_number;
    vec![
        ("acceleration_psd_m2ps3", n(tracker.acceleration_psd_m2ps3)),
        ("gate_probability", n(tracker.gate_probability)),
        ("confirm_hits", tracker.confirm_hits.to_string()),
        ("confirm_window", tracker.confirm_window.to_string()),
        ("delete_after_s", n(tracker.delete_after_s)),
        ("max_position_sigma_m", n(tracker.max_position_sigma_m)),
        (
            "initial_velocity_sigma_mps",
            n(tracker.initial_velocity_sigma_mps),
        ),
        ("bearing_range_prior_m", n(tracker.bearing_range_prior_m)),
        (
            "bearing_range_prior_sigma_m",
            n(tracker.bearing_range_prior_sigma_m),
        ),
    ]
}

/// One `[[obstacle]]`.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ObstacleSection {
    /// Identifier (default `obstacle-N`, 1-based).
    pub id: Option<String>,
    /// Position at t = 0, NED, m.
    #[serde(deserialize_with = "wellclear_core::exact_array::deserialize")]
    pub position_m: [f64; 3],
    /// Constant velocity, NED, m/s (default zero).
    #[serde(
        default,
        deserialize_with = "wellclear_core::exact_array::deserialize_optional"
    )]
    pub velocity_mps: Option<[f64; 3]>,
    /// Safe distances `[d_x, d_y, d_z]`, m, each in
    /// [`MIN_SAFE_DISTANCE_M`](wellclear_sim::validation::MIN_SAFE_DISTANCE_M),
    /// [`MAX_SAFE_DISTANCE_M`](wellclear_sim::validation::MAX_SAFE_DISTANCE_M)].
    /// Required unless `[avoidance] protect` sizes them.
    #[serde(
        default,
        deserialize_with = "wellclear_core::exact_array::deserialize_optional"
    )]
    pub safe_distance_m: Option<[f64; 3]>,
    /// Wingspan (largest dimension), m: how far a camera sees it (default
    /// [`ObstacleConfig::DEFAULT_WINGSPAN_M`]).
    pub wingspan_m: Option<f64>,
    /// Whether it carries ADS-B Out (default true).
    pub adsb_equipped: Option<bool>,
    /// A map obstacle the planner sees exactly instead of sensing it
    /// (default false).
    pub known: Option<bool>,
}

/// Seeds: integers in `[0, MAX_SEED]` (`2⁶³ − 1`), one representation that
/// TOML, JSON and `--set` all hold.
pub mod seed {
    use serde::de::{Deserializer, Error, Unexpected, Visitor};
    use wellclear_sim::scenario::MAX_SEED;

    struct Seed;

    fn above<E: Error>(value: impl std::fmt::Display) -> E {
        E::custom(format!(
            "seed {value} is above the limit of {MAX_SEED} (2^63 - 1): seeds are integers in [0, {MAX_SEED}]"
        ))
    }

    impl Visitor<'_> for Seed {
        type Value = Option<u64>;

        fn expecting(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
            write!(f, "an integer in [0, {MAX_SEED}]")
        }

        fn visit_i64<E: Error>(self, value: i64) -> Result<Option<u64>, E> {
            u64::try_from(value)
                .map(Some)
                .map_err(|_| E::invalid_value(Unexpected::Signed(value), &self))
        }

        fn visit_u64<E: Error>(self, value: u64) -> Result<Option<u64>, E> {
            if value <= MAX_SEED {
                Ok(Some(value))
            } else {
                Err(above(value))
            }
        }

        /// `--set sensor.seed=15090661603340918188`: too large for a TOML
        /// integer, so it arrives as a string of digits.
        fn visit_str<E: Error>(self, text: &str) -> Result<Option<u64>, E> {
            if !text.is_empty() && text.bytes().all(|b| b.is_ascii_digit()) {
                Err(above(text))
            } else {
                Err(E::invalid_type(Unexpected::Str(text), &self))
            }
        }
    }

    /// A seed in `[0, MAX_SEED]` (with `#[serde(default)]`).
    pub fn deserialize<'de, D: Deserializer<'de>>(
        deserializer: D,
    ) -> Result<Option<u64>, D::Error> {
        deserializer.deserialize_any(Seed)
    }
}

/// A whole scenario file.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ScenarioFile {
    /// Short name.
    pub name: String,
    /// One-line description.
    #[serde(default)]
    pub description: String,
    /// `[guidance]`.
    #[serde(default)]
    pub guidance: GuidanceSection,
    /// `[avoidance]`.
    #[serde(default)]
    pub avoidance: AvoidanceSection,
    /// `[simulation]`.
    #[serde(default)]
    pub simulation: SimulationSection,
    /// `[sensor]`: the paper's sensor and the seed.
    #[serde(default)]
    pub sensor: SensorSection,
    /// `[[sensors]]` tables, replacing the paper's sensor.
    #[serde(default)]
    pub sensors: Option<Vec<SensorTable>>,
    /// `[tracker]`.
    #[serde(default)]
    pub tracker: Option<TrackerSection>,
    /// `[ownship]`.
    pub ownship: OwnshipSection,
    /// `[vehicle]`: the ownship's flight dynamics.
    #[serde(default)]
    pub vehicle: Option<VehicleSection>,
    /// `[wind]`: the air the ownship flies through.
    #[serde(default)]
    pub wind: WindConfig,
    /// `[destination]`.
    pub destination: DestinationSection,
    /// `[[obstacle]]` tables.
    #[serde(default, rename = "obstacle")]
    pub obstacles: Vec<ObstacleSection>,
}

/// 1-based line and column of a byte offset.
fn line_column(text: &str, offset: usize) -> (usize, usize) {
    let offset = offset.min(text.len());
    let before = &text.as_bytes()[..offset];
    let line = before.iter().filter(|b| **b == b'\n').count() + 1;
    let line_start = before
        .iter()
        .rposition(|b| *b == b'\n')
        .map_or(0, |i| i + 1);
    let column = text[line_start..offset].chars().count() + 1;
    (line, column)
}

/// A TOML syntax error as one line with its line and column.
pub(crate) fn syntax_error(text: &str, origin: &str, error: &toml::de::Error) -> InputError {
    let (line, column) = error.span().map_or((1, 1), |s| line_column(text, s.start));
    InputError::Syntax {
        origin: origin.to_owned(),
        line,
        column,
        message: one_line(error.message()),
    }
}

/// Deserializes TOML `text` into `T`: syntax errors carry line and column,
/// field errors (unknown, missing, mistyped) the key path and, when known,
/// the position.
pub(crate) fn deserialize_toml<T: serde::de::DeserializeOwned>(
    text: &str,
    origin: &str,
) -> Result<T, InputError> {
    let deserializer =
        toml::de::Deserializer::parse(text).map_err(|e| syntax_error(text, origin, &e))?;
    serde_path_to_error::deserialize(deserializer).map_err(|e| {
        let path = e.path().to_string();
        let inner = e.into_inner();
        let location = inner.span().map_or_else(String::new, |s| {
            let (line, column) = line_column(text, s.start);
            format!(":{line}:{column}")
        });
        // A missing top-level key is reported at the root.
        let key = if path == "." || path.is_empty() {
            "(top level)".to_owned()
        } else {
            path
        };
        InputError::Field {
            origin: origin.to_owned(),
            location,
            key,
            reason: one_line(inner.message()),
        }
    })
}

pub(crate) fn one_line(message: &str) -> String {
    message.split_whitespace().collect::<Vec<_>>().join(" ")
}

fn field_error(origin: &str, key: impl Into<String>, reason: impl Into<String>) -> InputError {
    InputError::Field {
        origin: origin.to_owned(),
        location: String::new(),
        key: key.into(),
        reason: reason.into(),
    }
}

impl ScenarioFile {
    /// Parses TOML text; `origin` names the source in errors.
    pub fn parse(text: &str, origin: &str) -> Result<Self, InputError> {
        deserialize_toml(text, origin)
    }

    /// Builds the simulation scenario, checking every value. Returns the
    /// warnings of [`Scenario::validate`].
    pub fn into_scenario(
        self,
        origin: &str,
    ) -> Result<(Scenario, Vec<ScenarioWarning>), InputError> {
        let planner = self.planner_options(origin)?;
        let protected_m = self.protected_safe_distance_m(origin)?;
        let sim_defaults = SimulationConfig::default();
        let (tables, sensing) = self.sensing(origin)?;
        let vehicle = self.vehicle_config(origin)?;
        let mut obstacles = Vec::with_capacity(self.obstacles.len());
        for (i, o) in self.obstacles.into_iter().enumerate() {
            obstacles.push(o.into_config(i, protected_m, origin)?);
        }
        let scenario = Scenario {
            name: self.name,
            description: self.description,
            planner,
            simulation: SimulationConfig {
                rate_hz: self.simulation.rate_hz.unwrap_or(sim_defaults.rate_hz),
                max_time_s: self.simulation.max_time_s,
                avoidance: self.simulation.avoidance.unwrap_or(sim_defaults.avoidance),
            },
            sensing,
            ownship: OwnshipState::new(
                Point3::from(self.ownship.position_m),
                Vector3::from(self.ownship.velocity_mps),
            ),
            vehicle,
            wind: self.wind,
            destination: DestinationConfig {
                position_ned_m: Point3::from(self.destination.position_m),
                arrival_tolerance_m: self
                    .destination
                    .tolerance_m
                    .unwrap_or(DestinationConfig::DEFAULT_ARRIVAL_TOLERANCE_M),
            },
            obstacles,
        };
        if scenario.name.trim().is_empty() {
            return Err(field_error(origin, "name", "must not be empty"));
        }
        let warnings = scenario
            .validate()
            .map_err(|e| field_error(origin, toml_key(e.field, tables), e.reason))?;
        Ok((scenario, warnings))
    }

    /// The guidance law of `[guidance]`: `law`, with `m` and `n` only for
    /// the bare `optimal`.
    fn guidance_law(&self, origin: &str) -> Result<GuidanceLaw, InputError> {
        match (self.guidance.law, self.guidance.m, self.guidance.n) {
            (LawKey::Law(law), None, None) => Ok(law),
            (LawKey::OptimalWithWeightKeys, Some(m), Some(n)) => Ok(GuidanceLaw::Optimal(
                TerminalWeights::try_new(m, n)
                    .map_err(|e| field_error(origin, "guidance", e.to_string()))?,
            )),
            (LawKey::OptimalWithWeightKeys, _, _) => Err(field_error(
                origin,
                "guidance",
                "law = \"optimal\" needs both m and n",
            )),
            (_, _, _) => Err(field_error(
                origin,
                "guidance.m",
                "m and n only apply to law = \"optimal\"",
            )),
        }
    }

    /// The assessment of `[avoidance]`, defaults for the keys not set, its
    /// uncertainty checked.
    fn assessment_options(&self, origin: &str) -> Result<AssessmentOptions, InputError> {
        let defaults = AssessmentOptions::default();
        let avoidance = &self.avoidance;
        let assessment = AssessmentOptions {
            t_safe_s: avoidance.t_safe_s.unwrap_or(defaults.t_safe_s),
            inflation: avoidance.inflation.unwrap_or(defaults.inflation),
            shape: avoidance.shape.unwrap_or(defaults.shape),
            moving_obstacles: avoidance
                .moving_obstacles
                .unwrap_or(defaults.moving_obstacles),
            escape_lead_time_s: avoidance
                .escape_lead_time_s
                .unwrap_or(defaults.escape_lead_time_s),
            uncertainty: UncertaintyOptions {
                mode: avoidance.uncertainty.unwrap_or(defaults.uncertainty.mode),
                confidence_sigmas: avoidance
                    .confidence_sigmas
                    .unwrap_or(defaults.uncertainty.confidence_sigmas),
                probability_threshold: avoidance
                    .probability_threshold
                    .unwrap_or(defaults.uncertainty.probability_threshold),
            },
            threat_time: avoidance.threat_time.unwrap_or(defaults.threat_time),
            release_margin: avoidance.release_margin.unwrap_or(defaults.release_margin),
            safe_time: avoidance.safe_time.unwrap_or(defaults.safe_time),
            safe_time_factor: avoidance
                .safe_time_factor
                .unwrap_or(defaults.safe_time_factor),
            // The simulator sets them from the vehicle.
            lateral_limits: None,
        };
        // Checked here, where the file's keys are known: the simulator's
        // fields do not name the uncertainty's.
        assessment.uncertainty.validate().map_err(|e| {
            let key = match e {
                AssessmentError::InvalidProbabilityThreshold(_) => {
                    "avoidance.probability_threshold"
                }
                _ => "avoidance.confidence_sigmas",
            };
            field_error(origin, key, e.to_string())
        })?;
        Ok(assessment)
    }

    /// The planner of `[guidance]` and `[avoidance]`; the vehicle's limits
    /// are left to the simulator.
    fn planner_options(&self, origin: &str) -> Result<PlannerOptions, InputError> {
        let law = self.guidance_law(origin)?;
        let assessment = self.assessment_options(origin)?;
        let avoidance = &self.avoidance;
        Ok(PlannerOptions {
            law,
            guidance: GuidanceOptions {
                min_time_to_go_s: self
                    .guidance
                    .min_time_to_go_s
                    .unwrap_or(GuidanceOptions::DEFAULT_MIN_TIME_TO_GO_S),
            },
            assessment,
            switching: avoidance.switching.unwrap_or_default(),
            // Files fly any heading unless they ask for the paper's frame.
            frame: self.guidance.frame.unwrap_or(GuidanceFrame::Leg),
            steering: avoidance.steering.unwrap_or_default(),
            arrival: self.guidance.arrival.unwrap_or_default(),
            // The simulator takes them from the vehicle.
            vertical_rate_limits: None,
            avoidance_speed: avoidance.avoidance_speed.unwrap_or_default(),
            speed_limits: None,
        })
    }

    /// The vehicle of `[vehicle]`; a file without one flies the double
    /// integrator.
    fn vehicle_config(&self, origin: &str) -> Result<VehicleConfig, InputError> {
        match &self.vehicle {
            None => Ok(VehicleConfig::DoubleIntegrator),
            Some(section) => section
                .config()
                .map_err(|(key, reason)| field_error(origin, format!("vehicle.{key}"), reason)),
        }
    }

    /// The safe distances of `[avoidance] protect`, when set.
    fn protected_safe_distance_m(&self, origin: &str) -> Result<Option<[f64; 3]>, InputError> {
        let avoidance = &self.avoidance;
        let share = avoidance.protect_horizontal_share;
        let Some(standard) = avoidance.protect else {
            return match share {
                None => Ok(None),
                Some(_) => Err(field_error(
                    origin,
                    "avoidance.protect_horizontal_share",
                    "only applies with avoidance.protect",
                )),
            };
        };
        let share = share.unwrap_or(DEFAULT_PROTECT_HORIZONTAL_SHARE);
        standard
            .cylinder()
            .containing_ellipsoid_semi_axes_m(share)
            .map(|axes| Some(axes.into()))
            .ok_or_else(|| {
                field_error(
                    origin,
                    "avoidance.protect_horizontal_share",
                    format!("must be in (0, 1), got {share}"),
                )
            })
    }

    /// The sensing: `[sensor]` (the paper's sensor) or `[[sensors]]` (then
    /// `[sensor]` holds only the seed), the tracker and the seed.
    fn sensing(&self, origin: &str) -> Result<(SensorTables, SensingConfig), InputError> {
        let seed = self.sensor.seed.unwrap_or(SensingConfig::default().seed);
        let Some(tables) = &self.sensors else {
            let mut sensing = SensingConfig::paper(self.sensor.paper(), seed);
            if let Some(tracker) = &self.tracker {
                sensing.tracker = tracker.config();
            }
            return Ok((SensorTables::Paper, sensing));
        };
        if let Some(key) = self.sensor.paper_keys_set().first() {
            return Err(field_error(
                origin,
                format!("sensor.{key}"),
                "configures the paper sensor, which the [[sensors]] tables replace: with [[sensors]], [sensor] holds only seed (the paper sensor is a [[sensors]] table with kind = \"paper\")",
            ));
        }
        Ok((
            SensorTables::Array,
            SensingConfig {
                seed,
                sensors: tables.iter().map(SensorTable::config).collect(),
                tracker: self
                    .tracker
                    .as_ref()
                    .map_or_else(TrackerConfig::default, TrackerSection::config),
            },
        ))
    }
}

impl ObstacleSection {
    /// The obstacle of the `index`-th (0-based) `[[obstacle]]`, its safe
    /// distances those of `[avoidance] protect` when it gives none.
    fn into_config(
        self,
        index: usize,
        protected_m: Option<[f64; 3]>,
        origin: &str,
    ) -> Result<ObstacleConfig, InputError> {
        let key = || {
            toml_key(
                ScenarioField::ObstacleSafeDistance(index),
                SensorTables::Paper,
            )
        };
        let Some(safe_distance_m) = self.safe_distance_m.or(protected_m) else {
            return Err(field_error(
                origin,
                key(),
                "missing: give the safe distances, or set avoidance.protect",
            ));
        };
        // The simulator's rule first: it says why a value is out of
        // range, where the ellipsoid would only fail to build.
        if let Some(problem) = safe_distance_problem(safe_distance_m) {
            return Err(field_error(origin, key(), problem));
        }
        let safety = SafetyEllipsoid::try_new(Vector3::from(safe_distance_m))
            .map_err(|e| field_error(origin, key(), e.to_string()))?;
        let mut obstacle = ObstacleConfig::constant_velocity(
            self.id.unwrap_or_else(|| format!("obstacle-{}", index + 1)),
            Point3::from(self.position_m),
            Vector3::from(self.velocity_mps.unwrap_or([0.0; 3])),
            safety,
        );
        obstacle.wingspan_m = self.wingspan_m.unwrap_or(obstacle.wingspan_m);
        obstacle.adsb_equipped = self.adsb_equipped.unwrap_or(obstacle.adsb_equipped);
        obstacle.known = self.known.unwrap_or(obstacle.known);
        Ok(obstacle)
    }
}

/// Where a scenario file configures its sensors, which names a sensor's
/// settings in errors.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SensorTables {
    /// The `[sensor]` table: the paper's sensor (`sensor.rate_hz`).
    Paper,
    /// `[[sensors]]` tables (`sensors[1].nacp`).
    Array,
}

/// The key of the scenario file that sets `field`: the one mapping from the
/// simulator's fields to this format's keys. A sensor's setting is
/// `sensor.<field>` in a file with the `[sensor]` table (its one, paper,
/// sensor) and `sensors[<index>].<field>` in a file with `[[sensors]]`
/// tables; the seed is `sensor.seed` in both.
///
/// ```
/// use wellclear_io::scenario_file::{SensorTables, toml_key};
/// use wellclear_sim::scenario::ScenarioField;
/// assert_eq!(toml_key(ScenarioField::SafeTime, SensorTables::Paper), "avoidance.t_safe_s");
/// assert_eq!(
///     toml_key(ScenarioField::ObstacleVelocity(2), SensorTables::Paper),
///     "obstacle[2].velocity_mps"
/// );
/// let rate = ScenarioField::Sensor { index: 0, field: "rate_hz" };
/// assert_eq!(toml_key(rate, SensorTables::Paper), "sensor.rate_hz");
/// assert_eq!(toml_key(rate, SensorTables::Array), "sensors[0].rate_hz");
/// ```
pub fn toml_key(field: ScenarioField, sensors: SensorTables) -> String {
    use ScenarioField::*;
    let obstacle = |i: usize, key: &str| format!("obstacle[{i}]{key}");
    match field {
        GuidanceLaw => "guidance.law".to_owned(),
        MinTimeToGo => "guidance.min_time_to_go_s".to_owned(),
        SafeTime => "avoidance.t_safe_s".to_owned(),
        Inflation => "avoidance.inflation".to_owned(),
        EscapeLeadTime => "avoidance.escape_lead_time_s".to_owned(),
        ReleaseMargin => "avoidance.release_margin".to_owned(),
        SafeTimeFactor => "avoidance.safe_time_factor".to_owned(),
        SimulationRate => "simulation.rate_hz".to_owned(),
        MaxTime => "simulation.max_time_s".to_owned(),
        Sensors => "sensors".to_owned(),
        Sensor { index, field } => match sensors {
            SensorTables::Paper => format!("sensor.{field}"),
            SensorTables::Array => format!("sensors[{index}].{field}"),
        },
        Tracker(field) => format!("tracker.{field}"),
        SensorSeed => "sensor.seed".to_owned(),
        OwnshipPosition => "ownship.position_m".to_owned(),
        OwnshipVelocity => "ownship.velocity_mps".to_owned(),
        DestinationPosition => "destination.position_m".to_owned(),
        ArrivalTolerance => "destination.tolerance_m".to_owned(),
        // A file's obstacles move at constant velocity: a path is the
        // obstacle as a whole.
        Obstacle(i) | ObstaclePath(i) => obstacle(i, ""),
        ObstacleId(i) => obstacle(i, ".id"),
        ObstaclePosition(i) => obstacle(i, ".position_m"),
        ObstacleVelocity(i) => obstacle(i, ".velocity_mps"),
        ObstacleSafeDistance(i) => obstacle(i, ".safe_distance_m"),
        ObstacleWingspan(i) => obstacle(i, ".wingspan_m"),
        Uncertainty(field) => format!("avoidance.{field}"),
        Vehicle(field) => format!("vehicle.{field}"),
        WindMean => "wind.velocity_mps".to_owned(),
        WindGustSigma => "wind.gust_sigma_mps".to_owned(),
        WindGustLength => "wind.gust_length_m".to_owned(),
    }
}

/// `key = value` as a TOML comment, with `note` aligned as the built-ins
/// align theirs.
fn comment_line(out: &mut String, key: &str, value: &str, note: &str) {
    let line = format!("# {key} = {value}");
    if note.is_empty() {
        out.push_str(&line);
    } else {
        out.push_str(&format!("{line:<31} # {note}"));
    }
    out.push('\n');
}

/// How `scenario` senses, flies and weighs uncertainty, as TOML comments to
/// append to its file: its sensors (kind and every setting), the tracker
/// when a sensor other than the paper's feeds it, the vehicle (model and
/// every setting), the wind, the uncertainty mode with its parameters and each
/// obstacle's wingspan, ADS-B and map flags: every key of these formats at
/// the value the simulator uses. What `wellclear
/// scenarios show` prints after a built-in, whose files predate these keys.
///
/// ```
/// let (s, _) = wellclear_io::builtin("S").unwrap().unwrap();
/// let text = wellclear_io::scenario_file::sensing_comment(&s);
/// assert!(text.contains("# kind = \"paper\""));
/// assert!(text.contains("# uncertainty = \"none\""));
/// assert!(text.lines().all(|l| l.is_empty() || l.starts_with('#')));
/// ```
pub fn sensing_comment(scenario: &Scenario) -> String {
    let mut out = String::from(
        "\n# Sensing, vehicle, wind and uncertainty as the simulator reads this\n# file, defaults included (the README's \"Scenario format\" lists every\n# key).\n",
    );
    comment_sensing(&mut out, &scenario.sensing);
    comment_vehicle(&mut out, &scenario.vehicle);
    comment_wind(&mut out, &scenario.wind);
    comment_uncertainty(&mut out, &scenario.planner.assessment.uncertainty);
    comment_obstacles(&mut out, &scenario.obstacles);
    out
}

/// The `[sensor]`, `[[sensors]]` and `[tracker]` part of
/// [`sensing_comment`]: the paper's sensor is shown as the `[[sensors]]`
/// table that replaces it, without a tracker it does not use.
fn comment_sensing(out: &mut String, sensing: &SensingConfig) {
    let paper = sensing.as_paper().is_some();
    if paper {
        out.push_str(
            "# The [sensor] table above is the paper's sensor; [[sensors]] tables\n# (kind \"position\", \"adsb\", \"camera\" or \"radar\") and a [tracker]\n# replace it:\n",
        );
    } else {
        out.push_str("# [sensor]\n");
        comment_line(
            out,
            "seed",
            &sensing.seed.to_string(),
            "the seed of every sensor",
        );
    }
    for sensor in &sensing.sensors {
        out.push_str("# [[sensors]]\n");
        let note = if paper {
            "the [sensor] table as a [[sensors]] table"
        } else {
            ""
        };
        comment_line(out, "kind", &format!("\"{}\"", sensor.kind()), note);
        for (key, value) in sensor_settings(sensor) {
            comment_line(out, key, &value.to_string(), "");
        }
    }
    if !paper {
        out.push_str("# [tracker]\n");
        for (key, value) in tracker_settings(&sensing.tracker) {
            comment_line(out, key, &value, "");
        }
    }
}

/// The `[vehicle]` part of [`sensing_comment`].
fn comment_vehicle(out: &mut String, vehicle: &VehicleConfig) {
    out.push_str("# [vehicle]\n");
    comment_line(
        out,
        "model",
        &format!("\"{}\"", vehicle.model()),
        "\"double-integrator\", \"multirotor\" or \"fixed-wing\"",
    );
    for (key, value) in vehicle_settings(vehicle) {
        comment_line(out, key, &value, "");
    }
}

/// The `[wind]` part of [`sensing_comment`].
fn comment_wind(out: &mut String, wind: &WindConfig) {
    out.push_str("# [wind]\n");
    let [n, e, d] = [
        wind.mean_ned_mps.x,
        wind.mean_ned_mps.y,
        wind.mean_ned_mps.z,
    ]
    .map(toml_number);
    comment_line(
        out,
        "velocity_mps",
        &format!("[{n}, {e}, {d}]"),
        "the mean wind, NED",
    );
    comment_line(
        out,
        "gust_sigma_mps",
        &toml_number(wind.gust_sigma_mps),
        "0: no gusts",
    );
    comment_line(out, "gust_length_m", &toml_number(wind.gust_length_m), "");
}

/// The `[avoidance]` uncertainty keys of [`sensing_comment`].
fn comment_uncertainty(out: &mut String, uncertainty: &UncertaintyOptions) {
    out.push_str("# [avoidance]\n");
    comment_line(
        out,
        "uncertainty",
        &format!("\"{}\"", uncertainty.mode),
        "\"none\", \"inflate\" or \"probability\"",
    );
    comment_line(
        out,
        "confidence_sigmas",
        &toml_number(uncertainty.confidence_sigmas),
        "enlarge by this many sigmas",
    );
    comment_line(
        out,
        "probability_threshold",
        &toml_number(uncertainty.probability_threshold),
        "act above this entry probability",
    );
}

/// The `[[obstacle]]` sensing keys of [`sensing_comment`], each table
/// labelled with its obstacle's id.
fn comment_obstacles(out: &mut String, obstacles: &[ObstacleConfig]) {
    for obstacle in obstacles {
        out.push_str(&format!("{:<31} # {}\n", "# [[obstacle]]", obstacle.id));
        comment_line(out, "wingspan_m", &toml_number(obstacle.wingspan_m), "");
        comment_line(
            out,
            "adsb_equipped",
            &obstacle.adsb_equipped.to_string(),
            "",
        );
        comment_line(
            out,
            "known",
            &obstacle.known.to_string(),
            "true: a map obstacle, seen exactly",
        );
    }
}

/// Parses and validates scenario text after applying `--set`-style
/// overrides `KEY=VALUE`: `KEY` is a dotted path (`sensor.seed`,
/// `obstacle[1].velocity_mps`), `VALUE` a TOML value (`2.5`, `[1.0, 0.0, 0.0]`,
/// `"sphere"`); a bare word is taken as a string. Errors after an override
/// name the key but no line (the text was rewritten).
///
/// ```
/// let text = wellclear_io::builtin_text("S").unwrap();
/// let (s, _) = wellclear_io::scenario_file::parse_scenario_with_overrides(
///     text, "S", &["sensor.seed=7".into(), "avoidance.shape=sphere".into()]).unwrap();
/// assert_eq!(s.sensing.seed, 7);
/// ```
pub fn parse_scenario_with_overrides(
    text: &str,
    origin: &str,
    overrides: &[String],
) -> Result<(Scenario, Vec<ScenarioWarning>), InputError> {
    if overrides.is_empty() {
        return parse_scenario(text, origin);
    }
    let mut table: toml::Table =
        toml::from_str(text).map_err(|e| syntax_error(text, origin, &e))?;
    for entry in overrides {
        apply_override(&mut table, entry)
            .map_err(|reason| field_error(origin, format!("--set {entry}"), reason))?;
    }
    let file: ScenarioFile =
        serde_path_to_error::deserialize(toml::Value::Table(table)).map_err(|e| {
            let key = e.path().to_string();
            field_error(origin, key, one_line(e.into_inner().message()))
        })?;
    file.into_scenario(origin)
}

fn apply_override(table: &mut toml::Table, entry: &str) -> Result<(), String> {
    let (key, raw) = entry
        .split_once('=')
        .ok_or_else(|| "expected KEY=VALUE".to_owned())?;
    let (key, raw) = (key.trim(), raw.trim());
    let value = match toml::from_str::<toml::Table>(&format!("v = {raw}")) {
        Ok(mut t) => t.remove("v").ok_or_else(|| "empty value".to_owned())?,
        Err(_) => toml::Value::String(raw.to_owned()),
    };
    let parts: Vec<&str> = key.split('.').collect();
    if parts.iter().any(|p| p.is_empty()) {
        return Err(format!("malformed key {key:?}"));
    }
    let mut current = table;
    for (i, part) in parts.iter().enumerate() {
        let (name, index) = match part.split_once('[') {
            Some((name, rest)) => {
                let index: usize = rest
                    .strip_suffix(']')
                    .and_then(|n| n.parse().ok())
                    .ok_or_else(|| format!("malformed index in {part:?}"))?;
                (name, Some(index))
            }
            None => (*part, None),
        };
        let last = i + 1 == parts.len();
        match (index, last) {
            (None, true) => {
                current.insert(name.to_owned(), value);
                return Ok(());
            }
            (None, false) => {
                current = current
                    .entry(name.to_owned())
                    .or_insert_with(|| toml::Value::Table(toml::Table::new()))
                    .as_table_mut()
                    .ok_or_else(|| format!("{name} is not a table"))?;
            }
            (Some(index), _) => {
                let array = current
                    .get_mut(name)
                    .and_then(toml::Value::as_array_mut)
                    .ok_or_else(|| format!("{name} is not an array of tables"))?;
                let len = array.len();
                let element = array
                    .get_mut(index)
                    .ok_or_else(|| format!("{name}[{index}] does not exist ({len} present)"))?;
                if last {
                    *element = value;
                    return Ok(());
                }
                current = element
                    .as_table_mut()
                    .ok_or_else(|| format!("{name}[{index}] is not a table"))?;
            }
        }
    }
    Ok(())
}

/// Parses and validates scenario text.
///
/// ```
/// let text = r#"
/// name = "one"
/// [ownship]
/// position_m = [0.0, 0.0, 0.0]
/// velocity_mps = [30.0, 0.0, 0.0]
/// [destination]
/// position_m = [3000.0, 0.0, 0.0]
/// [sensor]
/// rate_hz = 0.0
/// "#;
/// let err = wellclear_io::parse_scenario(text, "one.toml").unwrap_err();
/// let message = err.to_string();
/// assert!(message.starts_with("one.toml: sensor.rate_hz: 0"), "{message}");
/// assert!(message.contains("0.01 Hz"), "{message}");
/// ```
pub fn parse_scenario(
    text: &str,
    origin: &str,
) -> Result<(Scenario, Vec<ScenarioWarning>), InputError> {
    ScenarioFile::parse(text, origin)?.into_scenario(origin)
}

/// Reads a text input file: its name as errors give it (`origin`), and its
/// text.
pub fn read_input(path: &Path) -> Result<(String, String), InputError> {
    let origin = path.display().to_string();
    match std::fs::read_to_string(path) {
        Ok(text) => Ok((origin, text)),
        Err(source) => Err(InputError::Read { origin, source }),
    }
}

/// Reads, parses and validates a scenario file.
pub fn load_scenario(path: &Path) -> Result<(Scenario, Vec<ScenarioWarning>), InputError> {
    let (origin, text) = read_input(path)?;
    parse_scenario(&text, &origin)
}

#[cfg(test)]
mod tests {
    use super::*;
    use wellclear_core::Named;

    const VALID: &str = r#"
name = "S"
description = "two static obstacles"
[guidance]
law = "spn"
[avoidance]
t_safe_s = 60.0
inflation = 0.01
shape = "ellipsoid"
[simulation]
rate_hz = 75.0
[sensor]
rate_hz = 15.0
position_sigma_m = 5.0
velocity_sigma_mps = 0.0
seed = 1
[ownship]
position_m = [0.0, 0.0, 0.0]
velocity_mps = [32.0, 0.5, 0.5]
[destination]
position_m = [8000.0, 250.0, -10.0]
[[obstacle]]
id = "obstacle-1"
position_m = [2500.0, 100.0, -100.0]
velocity_mps = [0.0, 0.0, 0.0]
safe_distance_m = [300.0, 250.0, 250.0]
"#;

    fn error(text: &str) -> String {
        parse_scenario(text, "f.toml").unwrap_err().to_string()
    }

    #[test]
    fn valid_file_parses() {
        let (s, warnings) = parse_scenario(VALID, "f.toml").unwrap();
        assert!(warnings.is_empty());
        assert_eq!(s.obstacles.len(), 1);
        assert_eq!(
            s.obstacles[0].safety.semi_axes_m(),
            Vector3::new(300.0, 250.0, 250.0)
        );
        assert_eq!(s.planner.law, GuidanceLaw::ProportionalNavigation);
    }

    #[test]
    fn bad_inputs_name_file_key_and_reason() {
        let cases: &[(&str, &str, &str)] = &[
            (
                "seed = 1\n",
                "seed = 1\nbogus = 3\n",
                "f.toml:17:1: sensor.bogus: unknown field `bogus`",
            ),
            ("id = \"obstacle-1\"\n", "", ""),
            (
                "velocity_mps = [32.0, 0.5, 0.5]",
                "velocity_mps = [-32.0, 0.5, 0.5]",
                "f.toml: ownship.velocity_mps: speed along the leg to the destination must be > 0, got -31.9",
            ),
            ("[guidance]\n", "[guidance]\nframe = \"world\"\n", ""),
            (
                "[guidance]\n",
                "[guidance]\nframe = \"north\"\n",
                "f.toml:5:9: guidance.frame: invalid guidance frame \"north\": expected leg or world",
            ),
            (
                "safe_distance_m = [300.0, 250.0, 250.0]",
                "safe_distance_m = [300.0, -2.0, 250.0]",
                "f.toml: obstacle[0].safe_distance_m: y safe distance must be finite and > 0, got -2",
            ),
            (
                "safe_distance_m = [300.0, 250.0, 250.0]",
                "safe_distance_m = [300.0, 250.0]",
                "f.toml:26:19: obstacle[0].safe_distance_m: invalid length 2, expected 3 elements",
            ),
            (
                "position_m = [2500.0, 100.0, -100.0]",
                "position_m = [nan, 100.0, -100.0]",
                "f.toml: obstacle[0].position_m: must be finite (no nan or inf)",
            ),
            (
                "rate_hz = 15.0",
                "rate_hz = 150.0",
                "f.toml: sensor.rate_hz: 150 Hz: must be at most the simulation rate (75 Hz)",
            ),
            (
                "position_sigma_m = 5.0",
                "position_sigma_m = -5.0",
                "f.toml: sensor.position_sigma_m: -5: must be in [0, 10000]",
            ),
            (
                "inflation = 0.01",
                "inflation = 1.5",
                "f.toml: avoidance.inflation: inflation must be in [0, 1), got 1.5",
            ),
            (
                "position_m = [8000.0, 250.0, -10.0]",
                "position_m = [0.0, 0.0, 0.0]",
                "f.toml: destination.position_m: leg of 0 m has no direction",
            ),
            (
                "t_safe_s = 60.0",
                "t_safe_s = \"sixty\"",
                "avoidance.t_safe_s: invalid type: string \"sixty\", expected f64",
            ),
            (
                "shape = \"ellipsoid\"",
                "shape = \"cube\"",
                "f.toml:9:9: avoidance.shape: invalid avoidance shape \"cube\": expected ellipsoid or sphere",
            ),
            (
                "law = \"spn\"",
                "law = \"spn\"\nm = 3.0",
                "f.toml: guidance.m: m and n only apply to law = \"optimal\"",
            ),
            (
                "law = \"spn\"",
                "law = \"optimal\"\nm = 3.0",
                "f.toml: guidance: law = \"optimal\" needs both m and n",
            ),
            (
                "rate_hz = 75.0",
                "rate_hz = 0.0",
                "f.toml: simulation.rate_hz: must be finite and > 0, got 0",
            ),
            ("name = \"S\"\n", "", "missing field `name`"),
            (
                "[destination]\nposition_m = [8000.0, 250.0, -10.0]\n",
                "",
                "missing field `destination`",
            ),
            (
                "position_m = [0.0, 0.0, 0.0]\n",
                "position_m = [0.0, 0.0, 0.0\n",
                "f.toml:19:1: TOML syntax error",
            ),
        ];
        for (from, to, expected) in cases {
            let text = VALID.replacen(from, to, 1);
            if expected.is_empty() {
                assert!(parse_scenario(&text, "f.toml").is_ok());
                continue;
            }
            let message = error(&text);
            assert!(message.contains(expected), "{message:?} lacks {expected:?}");
            assert!(!message.contains('\n'), "{message:?} is not one line");
            assert!(
                message.starts_with("f.toml"),
                "{message:?} does not name the file"
            );
        }
    }

    #[test]
    fn syntax_errors_carry_line_and_column() {
        let message = error("name = \"x\"\n[ownship\n");
        assert!(message.starts_with("f.toml:2:"), "{message}");
        assert!(message.contains("TOML syntax error"), "{message}");
    }

    #[test]
    fn every_law_and_policy_is_read_by_its_core_name() {
        let set = |from: &str, to: &str| parse_scenario(&VALID.replacen(from, to, 1), "f.toml");
        let (s, _) = set("law = \"spn\"", "law = \"sor\"").unwrap();
        assert_eq!(s.planner.law, GuidanceLaw::OptimalRendezvous);
        let (s, _) = set("law = \"spn\"", "law = \"optimal(m=inf, n=0)\"").unwrap();
        assert_eq!(
            s.planner.law,
            GuidanceLaw::Optimal(TerminalWeights::try_new(f64::INFINITY, 0.0).unwrap())
        );
        let message = set("law = \"spn\"", "law = \"pn\"")
            .unwrap_err()
            .to_string();
        assert!(
            message.starts_with("f.toml:5:7: guidance.law: invalid guidance law \"pn\""),
            "{message}"
        );
        let (s, _) = set(
            "shape = \"ellipsoid\"",
            "shape = \"sphere\"\nmoving_obstacles = \"frozen\"\nswitching = \"latched\"",
        )
        .unwrap();
        assert_eq!(s.planner.assessment.shape, AvoidanceShape::Sphere);
        assert_eq!(
            s.planner.assessment.moving_obstacles,
            MovingObstacleModel::Frozen
        );
        assert_eq!(s.planner.switching, Switching::Latched);
        let message = set("shape = \"ellipsoid\"", "switching = \"sometimes\"")
            .unwrap_err()
            .to_string();
        assert!(
            message.contains(
                "invalid switching \"sometimes\": expected every-step, latched or hysteresis"
            ),
            "{message}"
        );
        let (s, _) = set(
            "shape = \"ellipsoid\"",
            "switching = \"hysteresis\"\nrelease_margin = 0.2\nmoving_obstacles = \"mixed\"",
        )
        .unwrap();
        assert_eq!(s.planner.switching, Switching::Hysteresis);
        assert_eq!(s.planner.assessment.release_margin, 0.2);
        assert_eq!(
            s.planner.assessment.moving_obstacles,
            MovingObstacleModel::Mixed
        );
        let (s, _) = set("law = \"spn\"", "law = \"spn\"\narrival = \"paced\"").unwrap();
        assert_eq!(s.planner.arrival, Arrival::Paced);
        let (s, _) = set(
            "shape = \"ellipsoid\"",
            "safe_time = \"maneuver\"\nsafe_time_factor = 3.0",
        )
        .unwrap();
        assert_eq!(s.planner.assessment.safe_time, SafeTime::Maneuver);
        assert_eq!(s.planner.assessment.safe_time_factor, 3.0);
        let message = set("shape = \"ellipsoid\"", "safe_time_factor = 0.5")
            .unwrap_err()
            .to_string();
        assert!(
            message.starts_with(
                "f.toml: avoidance.safe_time_factor: safe_time_factor must be in [1, 10], got 0.5"
            ),
            "{message}"
        );
        let message = set("shape = \"ellipsoid\"", "safe_time = \"soon\"")
            .unwrap_err()
            .to_string();
        assert!(
            message.contains("invalid safe time \"soon\": expected constant or maneuver"),
            "{message}"
        );
        let message = set("shape = \"ellipsoid\"", "release_margin = -1.0")
            .unwrap_err()
            .to_string();
        assert!(
            message
                .starts_with("f.toml: avoidance.release_margin: release_margin must be in [0, 10]"),
            "{message}"
        );
    }

    #[test]
    fn avoidance_under_limits_is_read() {
        let set = |from: &str, to: &str| parse_scenario(&VALID.replacen(from, to, 1), "f.toml");
        let (s, _) = set(
            "shape = \"ellipsoid\"",
            "steering = \"velocity\"\nthreat_time = \"entry\"\navoidance_speed = \"within-limits\"",
        )
        .unwrap();
        assert_eq!(s.planner.steering, Steering::Velocity);
        assert_eq!(s.planner.assessment.threat_time, ThreatTime::Entry);
        assert_eq!(s.planner.avoidance_speed, AvoidanceSpeed::WithinLimits);
        let message = set("shape = \"ellipsoid\"", "avoidance_speed = \"fast\"")
            .unwrap_err()
            .to_string();
        assert!(
            message.contains("invalid avoidance speed \"fast\": expected cruise or within-limits"),
            "{message}"
        );
        // The defaults are the paper's.
        let (s, _) = set("", "").unwrap();
        assert_eq!(s.planner.steering, Steering::Waypoint);
        assert_eq!(s.planner.avoidance_speed, AvoidanceSpeed::Cruise);
        assert_eq!(
            s.planner.assessment.threat_time,
            ThreatTime::ClosestApproach
        );
    }

    #[test]
    fn protect_sizes_the_obstacles_that_give_no_safe_distances() {
        let without =
            |text: &str| text.replacen("safe_distance_m = [300.0, 250.0, 250.0]\n", "", 1);
        let protected = without(VALID).replace(
            "shape = \"ellipsoid\"",
            "shape = \"ellipsoid\"\nprotect = \"astm-f3442\"\nprotect_horizontal_share = 0.6666666666666666",
        );
        let s = parse_scenario(&protected, "f.toml").unwrap().0;
        // a = r √(3/2), c = h √3.
        let axes = s.obstacles[0].safety.semi_axes_m();
        assert!((axes.x - 609.6 * 1.5f64.sqrt()).abs() < 1e-9, "{axes}");
        assert!((axes.z - 76.2 * 3f64.sqrt()).abs() < 1e-9, "{axes}");
        // An obstacle's own distances win over protect.
        let own = VALID.replace(
            "shape = \"ellipsoid\"",
            "shape = \"ellipsoid\"\nprotect = \"nmac\"",
        );
        let s = parse_scenario(&own, "f.toml").unwrap().0;
        assert_eq!(
            s.obstacles[0].safety.semi_axes_m(),
            Vector3::new(300.0, 250.0, 250.0)
        );
        let message = parse_scenario(&without(VALID), "f.toml")
            .unwrap_err()
            .to_string();
        assert_eq!(
            message,
            "f.toml: obstacle[0].safe_distance_m: missing: give the safe distances, or set avoidance.protect"
        );
        let share_alone = VALID.replace(
            "shape = \"ellipsoid\"",
            "shape = \"ellipsoid\"\nprotect_horizontal_share = 0.5",
        );
        let message = parse_scenario(&share_alone, "f.toml")
            .unwrap_err()
            .to_string();
        assert_eq!(
            message,
            "f.toml: avoidance.protect_horizontal_share: only applies with avoidance.protect"
        );
    }

    #[test]
    fn optimal_law_with_weights() {
        let text = VALID.replacen("law = \"spn\"", "law = \"optimal\"\nm = inf\nn = 0.0", 1);
        let (s, _) = parse_scenario(&text, "f.toml").unwrap();
        assert!(matches!(s.planner.law, GuidanceLaw::Optimal(_)));
        let text = VALID.replacen("law = \"spn\"", "law = \"optimal\"\nm = -1.0\nn = 0.0", 1);
        assert!(error(&text).contains("terminal weight m = -1"));
    }

    #[test]
    fn starting_inside_warns() {
        let text = VALID.replacen("[2500.0, 100.0, -100.0]", "[100.0, 0.0, 0.0]", 1);
        let (_, warnings) = parse_scenario(&text, "f.toml").unwrap();
        assert_eq!(warnings.len(), 1);
    }

    #[test]
    fn overrides_set_nested_keys_and_report_bad_ones() {
        let set = |entries: &[&str]| {
            let entries: Vec<String> = entries.iter().map(|e| (*e).to_owned()).collect();
            parse_scenario_with_overrides(VALID, "f.toml", &entries)
        };
        let (s, _) = set(&[
            "guidance.law=sor",
            "obstacle[0].velocity_mps=[-1.0, 0.0, 0.0]",
            "simulation.max_time_s=100",
        ])
        .unwrap();
        assert_eq!(s.planner.law, GuidanceLaw::OptimalRendezvous);
        assert_eq!(s.obstacles[0].state_at(0.0).1.x, -1.0);
        assert_eq!(s.simulation.max_time_s, Some(100.0));
        let message = set(&["sensor.bogus=1"]).unwrap_err().to_string();
        assert!(
            message.starts_with("f.toml: sensor.bogus: unknown field"),
            "{message}"
        );
        let message = set(&["obstacle[3].id=x"]).unwrap_err().to_string();
        assert!(message.contains("obstacle[3] does not exist"), "{message}");
        let message = set(&["noequals"]).unwrap_err().to_string();
        assert!(message.contains("expected KEY=VALUE"), "{message}");
        let message = set(&["sensor.rate_hz=0"]).unwrap_err().to_string();
        assert!(
            message.contains("sensor.rate_hz: 0") && message.contains("0.01 Hz"),
            "{message}"
        );
    }

    #[test]
    fn line_column_counts_from_one() {
        assert_eq!(line_column("ab\ncd", 0), (1, 1));
        assert_eq!(line_column("ab\ncd", 4), (2, 2));
        assert_eq!(line_column("ab", 99), (1, 3));
    }

    /// Issue 7, finding 3: `position_m = [0,0,0,0]`, `velocity_mps =
    /// [32,0,0,99,"abc"]` and `safe_distance_m = [50,50,50,-1]` were
    /// accepted, the extra elements dropped. Every 3-vector key, in a file
    /// (with its line and column) and through `--set`.
    #[test]
    fn every_vector_key_takes_exactly_three_elements() {
        let cases = [
            (
                "ownship.position_m",
                "position_m = [0.0, 0.0, 0.0]",
                "position_m = [0,0,0,0]",
                4,
            ),
            (
                "ownship.velocity_mps",
                "velocity_mps = [32.0, 0.5, 0.5]",
                r#"velocity_mps = [32,0,0,99,"abc"]"#,
                5,
            ),
            (
                "destination.position_m",
                "position_m = [8000.0, 250.0, -10.0]",
                "position_m = [8000.0, 250.0]",
                2,
            ),
            (
                "obstacle[0].position_m",
                "position_m = [2500.0, 100.0, -100.0]",
                "position_m = [2500.0, 100.0, -100.0, 7.0]",
                4,
            ),
            (
                "obstacle[0].velocity_mps",
                "velocity_mps = [0.0, 0.0, 0.0]",
                "velocity_mps = []",
                0,
            ),
            (
                "obstacle[0].safe_distance_m",
                "safe_distance_m = [300.0, 250.0, 250.0]",
                "safe_distance_m = [50,50,50,-1]",
                4,
            ),
        ];
        for (key, from, to, length) in cases {
            let text = VALID.replacen(from, to, 1);
            assert_ne!(text, VALID, "{key}: {from} not found");
            let message = error(&text);
            let (line, _) = line_column(&text, text.find(to).unwrap());
            let expected = format!("{key}: invalid length {length}, expected 3 elements");
            assert!(
                message.starts_with(&format!("f.toml:{line}:")) && message.ends_with(&expected),
                "{message:?} is not at line {line} or lacks {expected:?}"
            );
            let value = to.split_once(" = ").unwrap().1;
            let message =
                parse_scenario_with_overrides(VALID, "f.toml", &[format!("{key}={value}")])
                    .unwrap_err()
                    .to_string();
            assert!(message.ends_with(&expected), "--set {key}: {message:?}");
        }
    }

    /// Issue 7, finding 14: seeds are integers in [0, 2⁶³ − 1] everywhere;
    /// `--set sensor.seed=15090661603340918188` said "invalid type: string,
    /// expected u64" and a file took it.
    #[test]
    fn seeds_above_the_limit_are_refused_in_one_clear_line() {
        let limit = wellclear_sim::scenario::MAX_SEED;
        let (s, _) = parse_scenario(
            &VALID.replacen("seed = 1", &format!("seed = {limit}"), 1),
            "f.toml",
        )
        .unwrap();
        assert_eq!(s.sensing.seed, limit);
        let expected = format!(
            "sensor.seed: seed 15090661603340918188 is above the limit of {limit} (2^63 - 1): seeds are integers in [0, {limit}]"
        );
        let message = error(&VALID.replacen("seed = 1", "seed = 15090661603340918188", 1));
        assert!(message.starts_with("f.toml:16:8: "), "{message}");
        assert!(message.ends_with(&expected), "{message}");
        let message = parse_scenario_with_overrides(
            VALID,
            "f.toml",
            &["sensor.seed=15090661603340918188".into()],
        )
        .unwrap_err()
        .to_string();
        assert_eq!(message, format!("f.toml: {expected}"));
        let message = error(&VALID.replacen("seed = 1", "seed = -3", 1));
        assert!(message.ends_with("sensor.seed: invalid value: integer `-3`, expected an integer in [0, 9223372036854775807]"), "{message}");
    }

    /// Issue 7, finding 15: 1e-300 m safe distances were "numeric overflow
    /// (inputs too large)".
    #[test]
    fn tiny_safe_distances_are_too_small() {
        let message = error(&VALID.replacen("[300.0, 250.0, 250.0]", "[1e-300, 250.0, 250.0]", 1));
        assert_eq!(
            message,
            "f.toml: obstacle[0].safe_distance_m: x safe distance 1e-300 m is too small: must be at least 1e-3 m"
        );
        let message = error(&VALID.replacen("[300.0, 250.0, 250.0]", "[300.0, 250.0, 2e6]", 1));
        assert!(
            message.ends_with("z safe distance 2e6 m is too large: must be at most 1e6 m"),
            "{message}"
        );
    }

    /// A file without sensing keys: `[sensor]` tables are appended.
    const BASE: &str = r#"
name = "T"
[ownship]
position_m = [0.0, 0.0, 0.0]
velocity_mps = [32.0, 0.5, 0.5]
[destination]
position_m = [8000.0, 250.0, -10.0]
[[obstacle]]
position_m = [2500.0, 100.0, -100.0]
safe_distance_m = [300.0, 250.0, 250.0]
"#;

    /// `[sensor]` is the paper's sensor with its settings, as before issue 8.
    #[test]
    fn a_sensor_table_is_the_paper_sensor() {
        let (s, _) = parse_scenario(VALID, "f.toml").unwrap();
        let paper = PaperSensor {
            rate_hz: 15.0,
            position_sigma_m: 5.0,
            velocity_sigma_mps: 0.0,
            extrapolate: true,
        };
        assert_eq!(s.sensing, SensingConfig::paper(paper, 1));
        let text = VALID.replacen("seed = 1", "seed = 4\nextrapolate = false\n", 1);
        let text = text.replacen("velocity_sigma_mps = 0.0", "velocity_sigma_mps = 0.5", 1);
        let (s, _) = parse_scenario(&text, "f.toml").unwrap();
        let paper = PaperSensor {
            velocity_sigma_mps: 0.5,
            extrapolate: false,
            ..paper
        };
        assert_eq!(s.sensing, SensingConfig::paper(paper, 4));
        // No sensing keys at all: the paper's sensor at its defaults.
        let (s, _) = parse_scenario(BASE, "f.toml").unwrap();
        assert_eq!(s.sensing, SensingConfig::default());
        assert_eq!(
            s.planner.assessment.uncertainty,
            UncertaintyOptions::default()
        );
        assert_eq!(
            s.obstacles[0].wingspan_m,
            ObstacleConfig::DEFAULT_WINGSPAN_M
        );
        assert!(s.obstacles[0].adsb_equipped && !s.obstacles[0].known);
        // A [tracker] with the paper's sensor is kept, for `--sensor`.
        let (s, _) =
            parse_scenario(&format!("{VALID}[tracker]\nconfirm_hits = 2\n"), "f.toml").unwrap();
        assert_eq!(s.sensing.tracker.confirm_hits, 2);
        assert!(s.sensing.as_paper().is_some());
    }

    /// `[[sensors]]`, `[tracker]`, the uncertainty and the obstacle keys
    /// parse to what they say.
    #[test]
    fn sensors_tables_parse_to_what_they_say() {
        let text = format!(
            r#"{BASE}wingspan_m = 30.0
adsb_equipped = false
known = true
[[obstacle]]
id = "map"
position_m = [5500.0, -200.0, 200.0]
safe_distance_m = [250.0, 370.0, 200.0]
[avoidance]
uncertainty = "probability"
probability_threshold = 0.05
[sensor]
seed = 9
[[sensors]]
kind = "adsb"
nacp = 10
latency_s = 0.25
[[sensors]]
kind = "camera"
range_from_size = false
azimuth_field_deg = 90.0
[tracker]
confirm_hits = 2
confirm_window = 4
gate_probability = 0.99
"#
        );
        let (s, warnings) = parse_scenario(&text, "f.toml").unwrap();
        assert!(warnings.is_empty(), "{warnings:?}");
        let expected = SensingConfig {
            seed: 9,
            sensors: vec![
                SensorConfig::Adsb(AdsbSensor {
                    nacp: 10,
                    latency_s: 0.25,
                    ..AdsbSensor::default()
                }),
                SensorConfig::Camera(CameraSensor {
                    range_from_size: false,
                    azimuth_field_deg: 90.0,
                    ..CameraSensor::default()
                }),
            ],
            tracker: TrackerConfig {
                confirm_hits: 2,
                confirm_window: 4,
                gate_probability: 0.99,
                ..TrackerConfig::default()
            },
        };
        assert_eq!(s.sensing, expected);
        let uncertainty = s.planner.assessment.uncertainty;
        assert_eq!(
            uncertainty.mode,
            "probability".parse::<UncertaintyMode>().unwrap()
        );
        assert_eq!(uncertainty.probability_threshold, 0.05);
        assert_eq!(
            uncertainty.confidence_sigmas,
            UncertaintyOptions::default().confidence_sigmas
        );
        let (o, map) = (&s.obstacles[0], &s.obstacles[1]);
        assert_eq!(
            (o.wingspan_m, o.adsb_equipped, o.known),
            (30.0, false, true)
        );
        assert_eq!(map.wingspan_m, ObstacleConfig::DEFAULT_WINGSPAN_M);
        assert!(map.adsb_equipped && !map.known);
        // The paper's sensor as a [[sensors]] table.
        let text = format!("{BASE}[[sensors]]\nkind = \"paper\"\nposition_sigma_m = 2.0\n");
        let (s, _) = parse_scenario(&text, "f.toml").unwrap();
        let paper = PaperSensor {
            position_sigma_m: 2.0,
            ..PaperSensor::default()
        };
        assert_eq!(s.sensing, SensingConfig::paper(paper, 1));
    }

    /// Each key of each kind sets its own field: the key lists, the
    /// reading ([`SensorTable::config`]) and the writing
    /// ([`sensor_settings`]) agree.
    #[test]
    fn every_sensor_key_sets_its_field() {
        let mut all = vec!["kind"];
        for kind in SensorKind::ALL {
            let defaults = sensor_settings(&SensorConfig::default_of(*kind));
            let keys: Vec<&str> = defaults.iter().map(|(k, _)| *k).collect();
            assert_eq!(sensor_keys(*kind)[1..], keys, "{kind}");
            for key in &keys {
                if !all.contains(key) {
                    all.push(key);
                }
            }
            for (key, default) in &defaults {
                let value = match default {
                    SensorSetting::Number(_) => SensorSetting::Number(0.375),
                    SensorSetting::Category(_) => SensorSetting::Category(3),
                    SensorSetting::Switch(v) => SensorSetting::Switch(!v),
                };
                let text = format!("{BASE}[[sensors]]\nkind = \"{kind}\"\n{key} = {value}\n");
                let file = ScenarioFile::parse(&text, "f.toml").unwrap();
                let sensors = file.sensors.unwrap();
                let read = sensor_settings(&sensors[0].config());
                let expected: Vec<_> = defaults
                    .iter()
                    .map(|(k, d)| (*k, if k == key { value } else { *d }))
                    .collect();
                assert_eq!(read, expected, "{kind} {key}");
            }
        }
        assert_eq!(SENSOR_KEYS, all);
    }

    /// Unknown, misplaced and mistyped `[[sensors]]` keys: one line with
    /// the file, the line and column, the key and the reason.
    #[test]
    fn bad_sensors_keys_are_refused_at_their_line() {
        let at = |table: &str, expected_start: &str, expected_end: &str| {
            let text = format!("{BASE}{table}");
            let message = error(&text);
            assert!(
                message.starts_with(expected_start) && message.ends_with(expected_end),
                "{message:?} is not {expected_start:?} … {expected_end:?}"
            );
            assert!(!message.contains('\n'), "{message:?}");
        };
        // A table appended to BASE starts at line 11 (BASE opens with a
        // newline).
        at(
            "[[sensors]]\nkind = \"camera\"\nnacp = 9\n",
            "f.toml:13:1: sensors[0].nacp: unknown field `nacp` for kind \"camera\", expected one of `kind`, `rate_hz`, `sigma_rad`,",
            "`images`",
        );
        at(
            "[[sensors]]\nkind = \"adsb\"\n[[sensors]]\nkind = \"radar\"\nsigma_m = 1.0\n",
            "f.toml:15:1: sensors[1].sigma_m: unknown field `sigma_m` for kind \"radar\"",
            "`detection_probability`",
        );
        at(
            "[[sensors]]\nbogus = 1\nkind = \"adsb\"\n",
            "f.toml:12:1: sensors[0].bogus: unknown field `bogus`, expected `kind` or a setting",
            "",
        );
        // A key of another kind that the table hands over before `kind`
        // (TOML tables arrive sorted): refused at the table once the kind
        // is read.
        at(
            "[[sensors]]\nkind = \"position\"\nazimuth_field_deg = 9.0\n",
            "f.toml:11:1: sensors[0]: unknown field `azimuth_field_deg` for kind \"position\"",
            "`sigma_m`",
        );
        // Whatever the order of the file.
        at(
            "[[sensors]]\nnacp = 9\nkind = \"camera\"\n",
            "f.toml:12:1: sensors[0].nacp: unknown field `nacp` for kind \"camera\"",
            "`images`",
        );
        at(
            "[[sensors]]\nkind = \"lidar\"\n",
            "f.toml:12:8: sensors[0].kind: ",
            "invalid sensor kind \"lidar\": expected paper, position, adsb, camera or radar",
        );
        at(
            "[[sensors]]\nrate_hz = 1.0\n",
            "f.toml:",
            "sensors[0]: missing field `kind`",
        );
        at(
            "[[sensors]]\nkind = \"adsb\"\nnacp = 9.5\n",
            "f.toml:13:8: sensors[0].nacp: invalid type: floating point `9.5`, expected u8",
            "",
        );
        at(
            "[[sensors]]\nkind = \"camera\"\nimages = 1\n",
            "f.toml:13:10: sensors[0].images: invalid type: integer `1`, expected a boolean",
            "",
        );
        at(
            "[tracker]\nconfirm_after = 3\n",
            "f.toml:12:1: tracker.confirm_after: unknown field `confirm_after`",
            "",
        );
        at(
            "[avoidance]\nuncertainty = \"maybe\"\n",
            "f.toml:12:15: avoidance.uncertainty: invalid",
            "",
        );
        at(
            "[[sensors]]\nkind = \"adsb\"\n[sensor]\nrate_hz = 15.0\nseed = 2\n",
            "f.toml: sensor.rate_hz: configures the paper sensor, which the [[sensors]] tables replace",
            "",
        );
        // The seed alone is the seed of the [[sensors]].
        let text = format!("{BASE}[[sensors]]\nkind = \"adsb\"\n[sensor]\nseed = 2\n");
        assert_eq!(parse_scenario(&text, "f.toml").unwrap().0.sensing.seed, 2);
    }

    /// Values out of their domain, through `Scenario::validate`: one line
    /// naming `sensors[i].<field>` (or the key of the paper's table, the
    /// tracker or the obstacle) and the reason.
    #[test]
    fn bad_sensing_values_name_their_key() {
        let cases = [
            (
                "[[sensors]]\nkind = \"position\"\nsigma_m = nan\n",
                "sensors[0].sigma_m: ",
            ),
            (
                "[[sensors]]\nkind = \"radar\"\nrange_sigma_m = -1.0\n",
                "sensors[0].range_sigma_m: -1: ",
            ),
            (
                "[[sensors]]\nkind = \"camera\"\n[[sensors]]\nkind = \"adsb\"\nnacp = 7\n",
                "sensors[1].nacp: 7: must be 8, 9, 10 or 11",
            ),
            (
                "[[sensors]]\nkind = \"radar\"\nrate_hz = 100.0\n",
                "sensors[0].rate_hz: 100 Hz: must be at most the simulation rate (75 Hz)",
            ),
            (
                "[[sensors]]\nkind = \"camera\"\nazimuth_field_deg = 0.0\n",
                "sensors[0].azimuth_field_deg: 0°: ",
            ),
            (
                "[[sensors]]\nkind = \"radar\"\nelevation_field_deg = 400.0\n",
                "sensors[0].elevation_field_deg: 400°: ",
            ),
            (
                "[[sensors]]\nkind = \"camera\"\nazimuth_field_deg = 400.0\n",
                "sensors[0].azimuth_field_deg: 400°: ",
            ),
            ("sensors = []\n", "sensors: needs at least one sensor"),
            (
                "[[sensors]]\nkind = \"paper\"\n[[sensors]]\nkind = \"adsb\"\n",
                "sensors: the paper sensor",
            ),
            (
                "[[sensors]]\nkind = \"adsb\"\n[tracker]\nconfirm_hits = 9\n",
                "tracker.confirm_hits: 9 of 5: ",
            ),
            (
                "[sensor]\nposition_sigma_m = -1.0\n",
                "sensor.position_sigma_m: -1: ",
            ),
            ("[sensor]\nrate_hz = 100.0\n", "sensor.rate_hz: 100 Hz: "),
            (
                "[avoidance]\nconfidence_sigmas = -1.0\n",
                "avoidance.confidence_sigmas: confidence_sigmas must be finite and in [0, 10], got -1",
            ),
            (
                "[avoidance]\nprobability_threshold = 1.0\n",
                "avoidance.probability_threshold: probability_threshold must be in (0, 1), got 1",
            ),
        ];
        for (table, expected) in cases {
            // `sensors = []` must precede the tables.
            let text = if table.starts_with("sensors") {
                format!("{table}{BASE}")
            } else {
                format!("{BASE}{table}")
            };
            let message = error(&text);
            assert!(
                message.starts_with(&format!("f.toml: {expected}")),
                "{message:?} does not start with f.toml: {expected:?}"
            );
            assert!(!message.contains('\n'), "{message:?}");
        }
    }

    /// `--set` reaches the keys of the sensing, and its errors name them.
    #[test]
    fn overrides_reach_the_sensing_keys() {
        let text = format!("{BASE}[[sensors]]\nkind = \"adsb\"\n[[sensors]]\nkind = \"camera\"\n");
        let set = |entries: &[&str]| {
            let entries: Vec<String> = entries.iter().map(|e| (*e).to_owned()).collect();
            parse_scenario_with_overrides(&text, "f.toml", &entries)
        };
        let (s, _) = set(&[
            "sensors[0].nacp=10",
            "sensors[1].images=true",
            "tracker.confirm_hits=2",
            "avoidance.uncertainty=inflate",
            "avoidance.confidence_sigmas=3",
            "obstacle[0].wingspan_m=30",
            "obstacle[0].known=true",
            "sensor.seed=5",
        ])
        .unwrap();
        assert!(matches!(s.sensing.sensors[0], SensorConfig::Adsb(a) if a.nacp == 10));
        assert!(matches!(s.sensing.sensors[1], SensorConfig::Camera(c) if c.images));
        assert_eq!(s.sensing.tracker.confirm_hits, 2);
        assert_eq!(s.sensing.seed, 5);
        let uncertainty = s.planner.assessment.uncertainty;
        assert_eq!(
            uncertainty.mode,
            "inflate".parse::<UncertaintyMode>().unwrap()
        );
        assert_eq!(uncertainty.confidence_sigmas, 3.0);
        assert_eq!(s.obstacles[0].wingspan_m, 30.0);
        assert!(s.obstacles[0].known);
        let cases = [
            (
                "sensors[0].nacp=7",
                "f.toml: sensors[0].nacp: 7: must be 8, 9, 10 or 11",
            ),
            (
                "sensors[1].nacp=9",
                "f.toml: sensors[1].nacp: unknown field `nacp` for kind \"camera\"",
            ),
            (
                "sensors[0].kind=lidar",
                "f.toml: sensors[0].kind: invalid sensor kind \"lidar\"",
            ),
            (
                "sensors[2].nacp=9",
                "f.toml: --set sensors[2].nacp=9: sensors[2] does not exist (2 present)",
            ),
            (
                "tracker.confirm_hits=0",
                "f.toml: tracker.confirm_hits: 0 of 5: ",
            ),
            (
                "tracker.confirm_hits=-1",
                "f.toml: tracker.confirm_hits: invalid value: integer `-1`, expected u32",
            ),
            (
                "avoidance.uncertainty=maybe",
                "f.toml: avoidance.uncertainty: invalid",
            ),
            (
                "sensor.rate_hz=15",
                "f.toml: sensor.rate_hz: configures the paper sensor",
            ),
        ];
        for (entry, expected) in cases {
            let message = set(&[entry]).unwrap_err().to_string();
            assert!(message.starts_with(expected), "--set {entry}: {message:?}");
        }
        // A [sensor] file has no [[sensors]] to index.
        let message =
            parse_scenario_with_overrides(VALID, "f.toml", &["sensors[0].nacp=10".into()])
                .unwrap_err()
                .to_string();
        assert_eq!(
            message,
            "f.toml: --set sensors[0].nacp=10: sensors is not an array of tables"
        );
        // The paper sensor's keys through --set on a [sensor] file.
        let (s, _) =
            parse_scenario_with_overrides(VALID, "f.toml", &["sensor.rate_hz=5".into()]).unwrap();
        assert_eq!(s.sensing.as_paper().unwrap().rate_hz, 5.0);
    }

    /// The keys of the format, section by section, that a scenario text
    /// sets or shows in a comment (`# key = value`).
    fn shown_keys(text: &str) -> Vec<String> {
        let mut section = String::new();
        let mut shown = Vec::new();
        for line in text.lines() {
            // A commented table header (`# [tracker]`) opens its section too.
            let line = line.trim();
            let line = if line.starts_with("# [") {
                &line[2..]
            } else {
                line
            };
            if let Some(name) = line.strip_prefix("[[").and_then(|l| l.split_once("]]")) {
                section = format!("{}.", name.0);
            } else if let Some(name) = line.strip_prefix('[').and_then(|l| l.split_once(']')) {
                section = format!("{}.", name.0);
            } else if let Some((key, _)) = line.trim_start_matches("# ").split_once(" = ") {
                shown.push(format!("{section}{}", key.trim()));
            }
        }
        shown
    }

    /// Issue 7, finding 16: `scenarios show S`, "a complete example",
    /// omitted six keys. Every key of the format (read from the format's
    /// deserializers, so a new key fails this test until it is shown) is in
    /// what `scenarios show` prints of every built-in (its file, then
    /// [`sensing_comment`]), set or as a comment giving its value. The
    /// built-ins fly the paper's sensor, so the settings of the other kinds
    /// and the tracker's are shown by
    /// `every_sensing_key_is_shown_when_used`.
    #[test]
    fn every_builtin_shows_every_key() {
        let keys = crate::keys::keys_of::<ScenarioFile>();
        let shown_elsewhere = |key: &str| {
            key.starts_with("tracker.")
                || (key.starts_with("vehicle.") && key != "vehicle.model")
                || key
                    .strip_prefix("sensors.")
                    .is_some_and(|k| !PAPER_KEYS.contains(&k))
        };
        for (name, text) in crate::BUILTINS {
            let (scenario, _) = parse_scenario(text, name).unwrap();
            let shown = shown_keys(&format!("{text}{}", sensing_comment(&scenario)));
            for key in keys.iter().filter(|k| !shown_elsewhere(k)) {
                assert!(shown.contains(key), "built-in {name} does not show {key}");
            }
        }
    }

    /// The sensing part of a [`sensing_comment`] uncommented: the
    /// `[sensor]`, `[[sensors]]` and `[tracker]` tables it shows.
    fn uncommented_sensing(comment: &str) -> String {
        let sensing = comment.split("# [avoidance]").next().unwrap_or("");
        sensing
            .lines()
            .filter_map(|l| l.strip_prefix("# "))
            .filter(|l| l.starts_with('[') || l.contains(" = "))
            .map(|l| format!("{}\n", l.split(" # ").next().unwrap_or(l).trim_end()))
            .collect()
    }

    /// With every kind of sensor, [`sensing_comment`] shows every key of
    /// `[[sensors]]` and `[tracker]`, and uncommented it is the sensing of
    /// the same scenario.
    #[test]
    fn every_sensing_key_is_shown_when_used() {
        let mut shown = Vec::new();
        for kind in ["position", "adsb", "camera", "radar"] {
            let text = format!("{BASE}[[sensors]]\nkind = \"{kind}\"\n");
            let (scenario, _) = parse_scenario(&text, "f.toml").unwrap();
            let comment = sensing_comment(&scenario);
            shown.extend(shown_keys(&comment));
            let again = format!("{BASE}{}", uncommented_sensing(&comment));
            let (again, _) =
                parse_scenario(&again, "f.toml").unwrap_or_else(|e| panic!("{kind}: {e}\n{again}"));
            assert_eq!(again.sensing, scenario.sensing, "{kind}");
        }
        // The paper's sensor: its [sensor] table as a [[sensors]] table.
        let (scenario, _) = parse_scenario(VALID, "f.toml").unwrap();
        let comment = sensing_comment(&scenario);
        shown.extend(shown_keys(&comment));
        let again = format!("{BASE}{}", uncommented_sensing(&comment));
        let (again, _) = parse_scenario(&again, "f.toml").unwrap();
        assert_eq!(again.sensing, scenario.sensing);
        let keys = crate::keys::keys_of::<ScenarioFile>();
        let sensing_keys = keys
            .iter()
            .filter(|k| k.starts_with("sensors.") || k.starts_with("tracker."));
        for key in sensing_keys {
            assert!(shown.contains(key), "no sensor shows {key}");
        }
    }

    /// Each vehicle model's settings are shown (by [`sensing_comment`]) when
    /// a scenario flies it, every vehicle key by some model, and what is
    /// shown, uncommented, reads back as the same vehicle.
    #[test]
    fn every_vehicle_key_is_shown_when_used() {
        use wellclear_core::Named;
        use wellclear_core::vehicle::VehicleModel;
        let mut shown = Vec::new();
        for model in VehicleModel::ALL {
            let mut text = VALID.replace(
                "velocity_mps = [32.0, 0.5, 0.5]",
                "velocity_mps = [11.0, 0.5, 0.5]",
            );
            text.push_str(&format!("[vehicle]\nmodel = \"{model}\"\n"));
            let (scenario, _) =
                parse_scenario(&text, "f.toml").unwrap_or_else(|e| panic!("{model}: {e}"));
            let comment = sensing_comment(&scenario);
            let vehicle: String = comment
                .lines()
                .skip_while(|l| *l != "# [vehicle]")
                .skip(1)
                .take_while(|l| !l.starts_with("# ["))
                .map(|l| format!("{}\n", l.trim_start_matches("# ")))
                .collect();
            shown.extend(shown_keys(&format!("# [vehicle]\n{vehicle}")));
            let section: VehicleSection = toml::from_str(&vehicle).unwrap();
            assert_eq!(section.config().unwrap(), scenario.vehicle, "{model}");
        }
        for key in crate::keys::keys_of::<ScenarioFile>()
            .iter()
            .filter(|k| k.starts_with("vehicle."))
        {
            assert!(shown.contains(key), "no vehicle shows {key}");
        }
    }

    /// The README's table of the format lists every key.
    #[test]
    fn the_readme_lists_every_key() {
        let readme = include_str!("../../../README.md");
        let rows: Vec<&str> = readme.lines().filter(|l| l.starts_with("| `")).collect();
        for key in crate::keys::keys_of::<ScenarioFile>() {
            let listed = match key.split_once('.') {
                None => rows.iter().any(|r| r.starts_with(&format!("| `{key}` |"))),
                Some((section, leaf)) => {
                    let table = if section == "obstacle" || section == "sensors" {
                        format!("[[{section}]]")
                    } else {
                        format!("[{section}]")
                    };
                    rows.iter().any(|r| {
                        r.starts_with(&format!("| `{table} {leaf}`"))
                            || (r.starts_with(&format!("| `{table} "))
                                && r.contains(&format!(", `{leaf}` |")))
                    })
                }
            };
            assert!(listed, "the README's scenario format does not list {key}");
        }
    }
}
