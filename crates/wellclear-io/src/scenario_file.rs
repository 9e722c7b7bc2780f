//! The scenario file format (TOML) and its translation into a
//! [`wellclear_sim::Scenario`].
//!
//! Unknown keys are errors. Units are SI, the frame NED (x forward/north,
//! y right/east, z down), vectors are 3-element arrays. See the README's
//! "Scenario format" for the full reference.

use std::path::Path;

use nalgebra::{Point3, Vector3};
use serde::Deserialize;
use wellclear_core::OwnshipState;
use wellclear_core::assessment::{AssessmentOptions, AvoidanceShape, MovingObstacleModel};
use wellclear_core::ellipsoid::SafetyEllipsoid;
use wellclear_core::guidance::{GuidanceLaw, GuidanceOptions, TerminalWeights};
use wellclear_core::planner::{PlannerOptions, Switching};
use wellclear_sim::Scenario;
use wellclear_sim::scenario::{
    DestinationConfig, ObstacleConfig, ScenarioField, ScenarioWarning, SensorConfig,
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
    /// `relative` (default) or `frozen`.
    pub moving_obstacles: Option<MovingObstacleModel>,
    /// `every-step` (default) or `latched`.
    pub switching: Option<Switching>,
    /// Lead time of escape waypoints, s (default 1).
    pub escape_lead_time_s: Option<f64>,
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

/// `[sensor]`.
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
    /// Position, NED, m; ahead of the ownship in x.
    #[serde(deserialize_with = "wellclear_core::exact_array::deserialize")]
    pub position_m: [f64; 3],
    /// Arrival tolerance, m (default 5).
    pub tolerance_m: Option<f64>,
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
    #[serde(deserialize_with = "wellclear_core::exact_array::deserialize")]
    pub safe_distance_m: [f64; 3],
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
    /// `[sensor]`.
    #[serde(default)]
    pub sensor: SensorSection,
    /// `[ownship]`.
    pub ownship: OwnshipSection,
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
        let law = match (self.guidance.law, self.guidance.m, self.guidance.n) {
            (LawKey::Law(law), None, None) => law,
            (LawKey::OptimalWithWeightKeys, Some(m), Some(n)) => GuidanceLaw::Optimal(
                TerminalWeights::try_new(m, n)
                    .map_err(|e| field_error(origin, "guidance", e.to_string()))?,
            ),
            (LawKey::OptimalWithWeightKeys, _, _) => {
                return Err(field_error(
                    origin,
                    "guidance",
                    "law = \"optimal\" needs both m and n",
                ));
            }
            (_, _, _) => {
                return Err(field_error(
                    origin,
                    "guidance.m",
                    "m and n only apply to law = \"optimal\"",
                ));
            }
        };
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
        };
        let planner = PlannerOptions {
            law,
            guidance: GuidanceOptions {
                min_time_to_go_s: self
                    .guidance
                    .min_time_to_go_s
                    .unwrap_or(GuidanceOptions::DEFAULT_MIN_TIME_TO_GO_S),
            },
            assessment,
            switching: avoidance.switching.unwrap_or_default(),
        };
        let sim_defaults = SimulationConfig::default();
        let sensor_defaults = SensorConfig::default();
        let mut obstacles = Vec::with_capacity(self.obstacles.len());
        for (i, o) in self.obstacles.into_iter().enumerate() {
            let key = || toml_key(ScenarioField::ObstacleSafeDistance(i));
            // The simulator's rule first: it says why a value is out of
            // range, where the ellipsoid would only fail to build.
            if let Some(problem) = safe_distance_problem(o.safe_distance_m) {
                return Err(field_error(origin, key(), problem));
            }
            let safety = SafetyEllipsoid::try_new(Vector3::from(o.safe_distance_m))
                .map_err(|e| field_error(origin, key(), e.to_string()))?;
            obstacles.push(ObstacleConfig::constant_velocity(
                o.id.unwrap_or_else(|| format!("obstacle-{}", i + 1)),
                Point3::from(o.position_m),
                Vector3::from(o.velocity_mps.unwrap_or([0.0; 3])),
                safety,
            ));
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
            sensor: SensorConfig {
                rate_hz: self.sensor.rate_hz.unwrap_or(sensor_defaults.rate_hz),
                position_sigma_m: self
                    .sensor
                    .position_sigma_m
                    .unwrap_or(sensor_defaults.position_sigma_m),
                velocity_sigma_mps: self
                    .sensor
                    .velocity_sigma_mps
                    .unwrap_or(sensor_defaults.velocity_sigma_mps),
                seed: self.sensor.seed.unwrap_or(sensor_defaults.seed),
                extrapolate: self
                    .sensor
                    .extrapolate
                    .unwrap_or(sensor_defaults.extrapolate),
            },
            ownship: OwnshipState::new(
                Point3::from(self.ownship.position_m),
                Vector3::from(self.ownship.velocity_mps),
            ),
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
            .map_err(|e| field_error(origin, toml_key(e.field), e.reason))?;
        Ok((scenario, warnings))
    }
}

/// The key of the scenario file that sets `field`: the one mapping from the
/// simulator's fields to this format's keys.
///
/// ```
/// use wellclear_io::scenario_file::toml_key;
/// use wellclear_sim::scenario::ScenarioField;
/// assert_eq!(toml_key(ScenarioField::SafeTime), "avoidance.t_safe_s");
/// assert_eq!(toml_key(ScenarioField::ObstacleVelocity(2)), "obstacle[2].velocity_mps");
/// ```
pub fn toml_key(field: ScenarioField) -> String {
    use ScenarioField::*;
    let obstacle = |i: usize, key: &str| format!("obstacle[{i}]{key}");
    match field {
        GuidanceLaw => "guidance.law".to_owned(),
        MinTimeToGo => "guidance.min_time_to_go_s".to_owned(),
        SafeTime => "avoidance.t_safe_s".to_owned(),
        Inflation => "avoidance.inflation".to_owned(),
        EscapeLeadTime => "avoidance.escape_lead_time_s".to_owned(),
        SimulationRate => "simulation.rate_hz".to_owned(),
        MaxTime => "simulation.max_time_s".to_owned(),
        SensorRate => "sensor.rate_hz".to_owned(),
        PositionSigma => "sensor.position_sigma_m".to_owned(),
        VelocitySigma => "sensor.velocity_sigma_mps".to_owned(),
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
/// assert_eq!(s.sensor.seed, 7);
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
/// assert_eq!(err.to_string(), "one.toml: sensor.rate_hz: must be finite and > 0, got 0");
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
                "velocity_mps = [0.0, 0.5, 0.5]",
                "f.toml: ownship.velocity_mps: forward (x) speed must be > 0, got 0",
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
                "f.toml: sensor.rate_hz: 150 Hz is above the simulation rate 75 Hz",
            ),
            (
                "position_sigma_m = 5.0",
                "position_sigma_m = -5.0",
                "f.toml: sensor.position_sigma_m: must be finite and >= 0, got -5",
            ),
            (
                "inflation = 0.01",
                "inflation = 1.5",
                "f.toml: avoidance.inflation: inflation must be in [0, 1), got 1.5",
            ),
            (
                "position_m = [8000.0, 250.0, -10.0]",
                "position_m = [-8000.0, 250.0, -10.0]",
                "f.toml: destination.position_m: must be ahead of the ownship in x",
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
            message.contains("invalid switching \"sometimes\": expected every-step or latched"),
            "{message}"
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
            message.contains("sensor.rate_hz: must be finite and > 0"),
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
        assert_eq!(s.sensor.seed, limit);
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

    /// The keys of the format, section by section, that a scenario text
    /// sets or shows in a comment (`# key = value`).
    fn shown_keys(text: &str) -> Vec<String> {
        let mut section = String::new();
        let mut shown = Vec::new();
        for line in text.lines() {
            let line = line.trim();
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
    /// every built-in, set or as a comment giving its default.
    #[test]
    fn every_builtin_shows_every_key() {
        let keys = crate::keys::keys_of::<ScenarioFile>();
        for (name, text) in crate::BUILTINS {
            let shown = shown_keys(text);
            for key in &keys {
                assert!(shown.contains(key), "built-in {name} does not show {key}");
            }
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
                    let table = if section == "obstacle" {
                        "[[obstacle]]".to_owned()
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
