//! Encounters: an intruder trajectory paired with the ownship's mission so
//! that, against the ownship's unmitigated (straight) path, the closest
//! approach happens at a sampled time with a sampled horizontal miss
//! distance, vertical miss distance and approach angle.
//!
//! The ownship starts at the origin flying north (x) at constant speed to a
//! destination `speed × mission_time` ahead. At the sampled time of closest
//! approach `t_c` the intruder is placed at the ownship's position plus the
//! horizontal miss, perpendicular to the horizontal relative velocity at
//! `t_c` (so `t_c` is a stationary point of the horizontal distance), and the
//! vertical miss (NED, positive = intruder below). Its heading at `t_c` is the
//! ownship's heading plus the approach angle (180° = head-on).
//!
//! A model track is drawn by rejection sampling (by default; see
//! [`TrackBoundsConfig`]): tracks whose airspeed or altitude leave the
//! model's bounds within the flight ([`Mission::flight_time_s`]) are redrawn
//! from the encounter's own random stream, and the number redrawn is kept in
//! the encounter.

use std::sync::Arc;

use nalgebra::{Point3, Rotation3, Vector2, Vector3};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use wellclear_sim::scenario::{ObstacleMotion, PathError, SampledPath};

use crate::model::{EncounterModel, ModelKind, ModelTrack, TrackBounds, TrackRejected};
use crate::source::SourceName;
use crate::{derive_seed, uniform};

/// Ranges of the sampled encounter geometry (uniform in each).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct GeometryRanges {
    /// Time of closest approach, s.
    #[serde(deserialize_with = "wellclear_core::exact_array::deserialize")]
    pub cpa_time_s: [f64; 2],
    /// Horizontal miss distance, m (the side, left or right, is a fair coin).
    #[serde(deserialize_with = "wellclear_core::exact_array::deserialize")]
    pub hmd_m: [f64; 2],
    /// Vertical miss distance, m (NED: positive = intruder below).
    #[serde(deserialize_with = "wellclear_core::exact_array::deserialize")]
    pub vmd_m: [f64; 2],
    /// Approach angle: intruder heading minus ownship heading at the closest
    /// approach, degrees.
    #[serde(deserialize_with = "wellclear_core::exact_array::deserialize")]
    pub approach_deg: [f64; 2],
}

impl Default for GeometryRanges {
    /// Closest approach between 70 s and 130 s of a 200 s mission (so
    /// `t_safe = 60 s` never starts before the flight), horizontal miss up
    /// to twice the ASTM F3442 radius, vertical miss up to twice its
    /// half-height, any approach angle.
    fn default() -> Self {
        Self {
            cpa_time_s: [70.0, 130.0],
            hmd_m: [0.0, 1219.2],
            vmd_m: [-152.4, 152.4],
            approach_deg: [0.0, 360.0],
        }
    }
}

/// The constant-velocity intruder of the geometric generator.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct GeometricIntruder {
    /// Horizontal speed, m/s.
    #[serde(deserialize_with = "wellclear_core::exact_array::deserialize")]
    pub speed_mps: [f64; 2],
    /// Climb rate, m/s (positive up).
    #[serde(deserialize_with = "wellclear_core::exact_array::deserialize")]
    pub vertical_rate_mps: [f64; 2],
}

impl Default for GeometricIntruder {
    /// 20–80 m/s, level.
    fn default() -> Self {
        Self {
            speed_mps: [20.0, 80.0],
            vertical_rate_mps: [0.0, 0.0],
        }
    }
}

/// The ownship's mission.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Mission {
    /// Constant forward speed, m/s.
    pub speed_mps: f64,
    /// Nominal flight time to the destination, s.
    pub mission_time_s: f64,
}

impl Default for Mission {
    /// The paper's 32 m/s, 200 s.
    fn default() -> Self {
        Self {
            speed_mps: 32.0,
            mission_time_s: 200.0,
        }
    }
}

impl Mission {
    /// The ownship's unmitigated position at `time_s`, m.
    pub fn position_at(&self, time_s: f64) -> Point3<f64> {
        Point3::new(self.speed_mps * time_s, 0.0, 0.0)
    }

    /// The destination, m.
    pub fn destination(&self) -> Point3<f64> {
        self.position_at(self.mission_time_s)
    }

    /// How long a run lasts, s: the forward speed is constant and not
    /// controlled (§2.3), so every run, mitigated or not, crosses the
    /// destination's plane at `mission_time_s` and ends there.
    pub fn flight_time_s(&self) -> f64 {
        self.mission_time_s
    }
}

/// Rejection of MIT LL model tracks: the `[track_bounds]` table of the Monte
/// Carlo configuration. A track whose airspeed or altitude leaves the bounds
/// at any 1 s sample of the flight is redrawn (MIT LL's rejection sampling).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TrackBoundsConfig {
    /// Reject and redraw tracks that leave the bounds; `false` flies every
    /// first draw.
    pub reject: bool,
    /// Airspeed `[low, high]`, m/s; absent: the model's
    /// ([`TrackBounds::mit_ll`]).
    #[serde(
        default,
        deserialize_with = "wellclear_core::exact_array::deserialize_optional"
    )]
    pub airspeed_mps: Option<[f64; 2]>,
    /// Altitude above ground `[low, high]`, m; absent: the model's
    /// ([`TrackBounds::mit_ll`]).
    #[serde(
        default,
        deserialize_with = "wellclear_core::exact_array::deserialize_optional"
    )]
    pub altitude_m: Option<[f64; 2]>,
    /// Tracks drawn at most for one encounter; beyond, the run fails.
    pub max_attempts: u32,
}

impl Default for TrackBoundsConfig {
    /// Reject, with the model's bounds, at most 1000 tracks per encounter
    /// (with the defaults at most ~30 % of the tracks are rejected, so 1000
    /// failures in a row have probability below 10⁻⁵⁰⁰).
    fn default() -> Self {
        Self {
            reject: true,
            airspeed_mps: None,
            altitude_m: None,
            max_attempts: Self::DEFAULT_MAX_ATTEMPTS,
        }
    }
}

/// A `[track_bounds]` value that cannot be used: the field and the reason.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("{field}: {reason}")]
pub struct InvalidTrackBounds {
    /// Field of [`TrackBoundsConfig`].
    pub field: &'static str,
    /// Why.
    pub reason: String,
}

impl TrackBoundsConfig {
    /// Default of `max_attempts`.
    pub const DEFAULT_MAX_ATTEMPTS: u32 = 1000;
    /// Largest `max_attempts` (a bound on the time one encounter may take).
    pub const MAX_ATTEMPTS_LIMIT: u32 = 1_000_000;

    /// Checks the values.
    pub fn validate(&self) -> Result<(), InvalidTrackBounds> {
        let check = |field: &'static str, range: Option<[f64; 2]>| match range {
            Some([low, high])
                if !(low.is_finite() && high.is_finite() && 0.0 <= low && low <= high) =>
            {
                Err(InvalidTrackBounds {
                    field,
                    reason: format!("[{low}, {high}] must be finite with 0 <= low <= high"),
                })
            }
            _ => Ok(()),
        };
        check("airspeed_mps", self.airspeed_mps)?;
        check("altitude_m", self.altitude_m)?;
        if !(1..=Self::MAX_ATTEMPTS_LIMIT).contains(&self.max_attempts) {
            return Err(InvalidTrackBounds {
                field: "max_attempts",
                reason: format!(
                    "{} must be in [1, {}]",
                    self.max_attempts,
                    Self::MAX_ATTEMPTS_LIMIT
                ),
            });
        }
        Ok(())
    }

    /// The bounds that apply to `kind`'s tracks: the configured ones, the
    /// model's where absent; `None` when tracks are not rejected.
    pub fn bounds(&self, kind: ModelKind) -> Option<TrackBounds> {
        let model = TrackBounds::mit_ll(kind);
        self.reject.then(|| TrackBounds {
            airspeed_mps: self.airspeed_mps.unwrap_or(model.airspeed_mps),
            altitude_m: self.altitude_m.unwrap_or(model.altitude_m),
        })
    }

    /// The rejection of `kind`'s tracks, resolved.
    pub fn rejection(&self, kind: ModelKind) -> Option<TrackRejection> {
        self.bounds(kind).map(|bounds| TrackRejection {
            bounds,
            max_attempts: self.max_attempts,
        })
    }
}

/// The rejection of one model's tracks, resolved from [`TrackBoundsConfig`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TrackRejection {
    /// Bounds an accepted track keeps.
    pub bounds: TrackBounds,
    /// Tracks drawn at most.
    pub max_attempts: u32,
}

/// The intruder's truth.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum Intruder {
    /// Constant velocity.
    ConstantVelocity {
        /// Position at t = 0, NED, m.
        position_ned_m: [f64; 3],
        /// Velocity, NED, m/s.
        velocity_ned_mps: [f64; 3],
    },
    /// Samples 1 s apart from t = 0 (an encounter-model trajectory).
    Sampled {
        /// Sample spacing, s.
        time_step_s: f64,
        /// Positions, NED, m.
        positions_ned_m: Vec<[f64; 3]>,
        /// Velocities, NED, m/s.
        velocities_ned_mps: Vec<[f64; 3]>,
    },
}

impl Intruder {
    /// This intruder turned by `rotation` about the origin.
    pub fn turned(&self, rotation: &Rotation3<f64>) -> Intruder {
        let turn = |v: &[f64; 3]| -> [f64; 3] { (rotation * Vector3::from(*v)).into() };
        match self {
            Intruder::ConstantVelocity {
                position_ned_m,
                velocity_ned_mps,
            } => Intruder::ConstantVelocity {
                position_ned_m: turn(position_ned_m),
                velocity_ned_mps: turn(velocity_ned_mps),
            },
            Intruder::Sampled {
                time_step_s,
                positions_ned_m,
                velocities_ned_mps,
            } => Intruder::Sampled {
                time_step_s: *time_step_s,
                positions_ned_m: positions_ned_m.iter().map(turn).collect(),
                velocities_ned_mps: velocities_ned_mps.iter().map(turn).collect(),
            },
        }
    }

    /// The simulator's motion for this intruder.
    pub fn motion(&self) -> Result<ObstacleMotion, PathError> {
        Ok(match self {
            Intruder::ConstantVelocity {
                position_ned_m,
                velocity_ned_mps,
            } => ObstacleMotion::ConstantVelocity {
                position_ned_m: Point3::from(*position_ned_m),
                velocity_ned_mps: Vector3::from(*velocity_ned_mps),
            },
            Intruder::Sampled {
                time_step_s,
                positions_ned_m,
                velocities_ned_mps,
            } => ObstacleMotion::Path(Arc::new(SampledPath::try_new(
                *time_step_s,
                positions_ned_m.iter().map(|p| Point3::from(*p)).collect(),
                velocities_ned_mps
                    .iter()
                    .map(|v| Vector3::from(*v))
                    .collect(),
            )?)),
        })
    }
}

/// One encounter, self-contained so a set can be written, shared and
/// replayed.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Encounter {
    /// Index within its set.
    pub index: u64,
    /// Source: `geometric`, `fwse`, `rotorcraft` or `1200code`.
    pub model: SourceName,
    /// The ownship's mission.
    pub mission: Mission,
    /// The mission's heading, degrees clockwise from north: the whole
    /// encounter (ownship, destination, intruder) is turned by it about the
    /// vertical through the ownship's start. 0 (north) in sets written
    /// before headings existed, which replay as they were.
    #[serde(default)]
    pub heading_deg: f64,
    /// Sampled time of closest approach, s.
    pub cpa_time_s: f64,
    /// Sampled horizontal miss distance, m, signed: positive = the intruder
    /// passes to the right of the horizontal relative velocity (its velocity
    /// relative to the ownship), seen from above.
    pub hmd_m: f64,
    /// Sampled vertical miss distance, m (positive = intruder below).
    pub vmd_m: f64,
    /// Sampled approach angle, degrees.
    pub approach_deg: f64,
    /// Intruder ground speed at the closest approach, m/s.
    pub intruder_speed_mps: f64,
    /// Seed of the sensor noise of both runs.
    pub sensor_seed: u64,
    /// Model tracks drawn and rejected before the intruder's (0 for the
    /// geometric source, and in sets written before rejection existed).
    #[serde(default)]
    pub rejected_tracks: u32,
    /// The intruder's truth.
    pub intruder: Intruder,
}

/// Where intruders come from.
#[derive(Clone, Debug)]
pub enum IntruderSource {
    /// Constant-velocity intruders, needing no data.
    Geometric(GeometricIntruder),
    /// An MIT LL uncorrelated encounter model, and the rejection of its
    /// tracks (`None`: every first draw is flown).
    Model(ModelKind, Arc<EncounterModel>, Option<TrackRejection>),
}

impl IntruderSource {
    /// Its name, as encounter files give it.
    pub fn name(&self) -> SourceName {
        match self {
            IntruderSource::Geometric(_) => SourceName::Geometric,
            IntruderSource::Model(kind, _, _) => SourceName::Model(*kind),
        }
    }
}

fn sample_range(rng: &mut ChaCha8Rng, range: [f64; 2]) -> f64 {
    range[0] + (range[1] - range[0]) * uniform(rng)
}

/// Why an encounter could not be generated.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum EncounterError {
    /// A model produced a non-finite track.
    #[error(transparent)]
    Path(#[from] PathError),
    /// No model track kept the bounds within the allowed attempts.
    #[error(transparent)]
    Rejected(#[from] TrackRejected),
}

/// Generates encounter `index` of the set seeded by `master_seed`. The
/// encounter depends only on (master seed, index), never on the order or the
/// thread that generates it: rejected model tracks are redrawn from the
/// encounter's own stream. Errors if a model produced a non-finite track or
/// no track within the bounds.
pub fn generate_encounter(
    source: &IntruderSource,
    geometry: &GeometryRanges,
    mission: &Mission,
    master_seed: u64,
    index: u64,
) -> Result<Encounter, EncounterError> {
    let mut rng = ChaCha8Rng::seed_from_u64(derive_seed(master_seed, index, 0));
    let cpa = ClosestApproach::sample(&mut rng, geometry);
    let (intruder, velocity_at_cpa, rejected_tracks) = match source {
        IntruderSource::Geometric(g) => {
            let (intruder, velocity) = geometric_intruder(g, &cpa, mission, &mut rng);
            (intruder, velocity, 0)
        }
        IntruderSource::Model(_, model, rejection) => {
            model_intruder(model, rejection.as_ref(), &cpa, mission, &mut rng)?
        }
    };
    Ok(Encounter {
        index,
        model: source.name(),
        mission: *mission,
        heading_deg: 0.0,
        cpa_time_s: cpa.cpa_time_s,
        hmd_m: cpa.hmd_m,
        vmd_m: cpa.vmd_m,
        approach_deg: cpa.approach_deg,
        intruder_speed_mps: Vector2::new(velocity_at_cpa.x, velocity_at_cpa.y).norm(),
        sensor_seed: derive_seed(master_seed, index, 1),
        rejected_tracks,
        intruder,
    })
}

/// The sampled closest approach of an encounter: the first draws of its
/// stream, whatever the source.
struct ClosestApproach {
    /// Time of closest approach, s.
    cpa_time_s: f64,
    /// Horizontal miss distance, m, signed (positive = to the right of the
    /// relative velocity, as [`Encounter::hmd_m`]).
    hmd_m: f64,
    /// Vertical miss distance, m (positive = intruder below).
    vmd_m: f64,
    /// Approach angle, degrees.
    approach_deg: f64,
}

impl ClosestApproach {
    /// Draws the geometry in the order every encounter set was drawn in:
    /// time, side, horizontal miss, vertical miss, angle.
    fn sample(rng: &mut ChaCha8Rng, geometry: &GeometryRanges) -> Self {
        let cpa_time_s = sample_range(rng, geometry.cpa_time_s);
        let side = if uniform(rng) < 0.5 { 1.0 } else { -1.0 };
        let hmd_m = side * sample_range(rng, geometry.hmd_m);
        let vmd_m = sample_range(rng, geometry.vmd_m);
        let approach_deg = sample_range(rng, geometry.approach_deg);
        Self {
            cpa_time_s,
            hmd_m,
            vmd_m,
            approach_deg,
        }
    }

    /// Where an intruder with `intruder_velocity` at the closest approach
    /// must then be: the miss perpendicular to the horizontal relative
    /// velocity makes `cpa_time_s` a stationary point of the horizontal
    /// distance.
    fn intruder_position(
        &self,
        mission: &Mission,
        intruder_velocity: &Vector3<f64>,
    ) -> Point3<f64> {
        let own_velocity = Vector2::new(mission.speed_mps, 0.0);
        let relative = Vector2::new(intruder_velocity.x, intruder_velocity.y) - own_velocity;
        // Turned a quarter clockwise seen from above: to the right.
        let right = if relative.norm() > 1e-9 {
            Vector2::new(-relative.y, relative.x).normalize()
        } else {
            Vector2::new(0.0, 1.0)
        };
        let own = mission.position_at(self.cpa_time_s);
        Point3::new(
            own.x + self.hmd_m * right.x,
            own.y + self.hmd_m * right.y,
            own.z + self.vmd_m,
        )
    }
}

/// A constant-velocity intruder through the closest approach, and its
/// velocity; its speed and climb are drawn after the geometry.
fn geometric_intruder(
    g: &GeometricIntruder,
    cpa: &ClosestApproach,
    mission: &Mission,
    rng: &mut ChaCha8Rng,
) -> (Intruder, Vector3<f64>) {
    let approach = cpa.approach_deg.to_radians();
    let speed = sample_range(rng, g.speed_mps);
    let climb = sample_range(rng, g.vertical_rate_mps);
    let velocity = Vector3::new(speed * approach.cos(), speed * approach.sin(), -climb);
    let at_cpa = cpa.intruder_position(mission, &velocity);
    let start = at_cpa - velocity * cpa.cpa_time_s;
    (
        Intruder::ConstantVelocity {
            position_ned_m: start.coords.into(),
            velocity_ned_mps: velocity.into(),
        },
        velocity,
    )
}

/// A model track turned to the approach angle and shifted through the
/// closest approach, its velocity there and the tracks rejected before it.
fn model_intruder(
    model: &EncounterModel,
    rejection: Option<&TrackRejection>,
    cpa: &ClosestApproach,
    mission: &Mission,
    rng: &mut ChaCha8Rng,
) -> Result<(Intruder, Vector3<f64>, u32), EncounterError> {
    let approach = cpa.approach_deg.to_radians();
    let cpa_time_s = cpa.cpa_time_s;
    let (track, rejected_tracks) = draw_model_track(model, rejection, mission, rng)?;
    let raw = SampledPath::try_new(1.0, track.positions_ned_m, track.velocities_ned_mps)?;
    let (_, raw_velocity) = raw.state_at(cpa_time_s);
    let rotation = Rotation3::from_axis_angle(
        &Vector3::z_axis(),
        approach - raw_velocity.y.atan2(raw_velocity.x),
    );
    let positions: Vec<Point3<f64>> = raw.positions_ned_m().iter().map(|p| rotation * p).collect();
    let velocities: Vec<Vector3<f64>> = raw
        .velocities_ned_mps()
        .iter()
        .map(|v| rotation * v)
        .collect();
    let rotated_at_cpa = rotation * raw.state_at(cpa_time_s).0;
    let velocity = rotation * raw_velocity;
    let shift = cpa.intruder_position(mission, &velocity) - rotated_at_cpa;
    Ok((
        Intruder::Sampled {
            time_step_s: 1.0,
            positions_ned_m: positions
                .iter()
                .map(|p| (p + shift).coords.into())
                .collect(),
            velocities_ned_mps: velocities.iter().map(|v| (*v).into()).collect(),
        },
        velocity,
        rejected_tracks,
    ))
}

/// A model track long enough for the run and its margin, redrawn while it
/// leaves the bounds when `rejection` is set, and the number redrawn.
fn draw_model_track(
    model: &EncounterModel,
    rejection: Option<&TrackRejection>,
    mission: &Mission,
    rng: &mut ChaCha8Rng,
) -> Result<(ModelTrack, u32), TrackRejected> {
    // Enough samples for the run and its margin.
    let duration = (mission.mission_time_s * 2.0 + 20.0).ceil() as usize;
    match rejection {
        None => Ok((model.sample_track(duration, rng), 0)),
        Some(r) => {
            // Checked over the flight only: what comes after is never flown.
            let checked = mission.flight_time_s().ceil() as usize;
            let accepted =
                model.sample_bounded_track(duration, checked, &r.bounds, r.max_attempts, rng)?;
            Ok((accepted.track, accepted.rejected))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    fn check_geometry(e: &Encounter) {
        let motion = e.intruder.motion().unwrap();
        let state = |t: f64| match &motion {
            ObstacleMotion::ConstantVelocity {
                position_ned_m,
                velocity_ned_mps,
            } => (position_ned_m + velocity_ned_mps * t, *velocity_ned_mps),
            ObstacleMotion::Path(p) => p.state_at(t),
        };
        let (p, v) = state(e.cpa_time_s);
        let own = e.mission.position_at(e.cpa_time_s);
        let offset = p - own;
        assert_relative_eq!(
            Vector2::new(offset.x, offset.y).norm(),
            e.hmd_m.abs(),
            epsilon = 1e-6
        );
        assert_relative_eq!(offset.z, e.vmd_m, epsilon = 1e-6);
        // The closest approach: the offset is perpendicular to the relative velocity.
        let relative = Vector2::new(v.x - e.mission.speed_mps, v.y);
        let cos = Vector2::new(offset.x, offset.y).dot(&relative)
            / (relative.norm() * e.hmd_m.abs()).max(1e-9);
        assert!(cos.abs() < 1e-6, "cos {cos}");
        // The sign is the side: positive to the right of the relative
        // velocity seen from above (its cross product with the offset points
        // down, +z in NED).
        let cross = relative.x * offset.y - relative.y * offset.x;
        assert!(cross * e.hmd_m >= 0.0, "hmd {} with cross {cross}", e.hmd_m);
        if Vector2::new(v.x, v.y).norm() < 1e-6 {
            // A model intruder that has slowed to a stop has no heading.
            return;
        }
        let heading = v.y.atan2(v.x).to_degrees().rem_euclid(360.0);
        let expected = e.approach_deg.rem_euclid(360.0);
        let diff = (heading - expected + 540.0).rem_euclid(360.0) - 180.0;
        assert!(diff.abs() < 1e-6, "heading {heading} vs {expected}");
    }

    #[test]
    fn geometric_encounters_meet_their_sampled_geometry() {
        let source = IntruderSource::Geometric(GeometricIntruder::default());
        for index in 0..200 {
            let e = generate_encounter(
                &source,
                &GeometryRanges::default(),
                &Mission::default(),
                7,
                index,
            )
            .unwrap();
            check_geometry(&e);
            assert!((20.0..=80.0).contains(&e.intruder_speed_mps));
        }
    }

    fn model_source(kind: ModelKind, bounds: &TrackBoundsConfig) -> IntruderSource {
        let model = Arc::new(EncounterModel::embedded(kind).unwrap());
        IntruderSource::Model(kind, model, bounds.rejection(kind))
    }

    #[test]
    fn model_encounters_meet_their_sampled_geometry() {
        let source = model_source(ModelKind::Fwse, &TrackBoundsConfig::default());
        for index in 0..50 {
            let e = generate_encounter(
                &source,
                &GeometryRanges::default(),
                &Mission::default(),
                7,
                index,
            )
            .unwrap();
            check_geometry(&e);
            assert_eq!(e.model, SourceName::Model(ModelKind::Fwse));
        }
    }

    fn samples(e: &Encounter) -> &[[f64; 3]] {
        match &e.intruder {
            Intruder::Sampled {
                velocities_ned_mps, ..
            } => velocities_ned_mps,
            Intruder::ConstantVelocity { .. } => panic!("a model intruder"),
        }
    }

    #[test]
    fn model_intruders_keep_their_airspeed_bounds_during_the_flight() {
        let mission = Mission::default();
        let flight = mission.flight_time_s() as usize;
        for kind in [ModelKind::Fwse, ModelKind::Rotorcraft, ModelKind::Code1200] {
            let config = TrackBoundsConfig::default();
            let bounds = config.bounds(kind).unwrap();
            let source = model_source(kind, &config);
            let unbounded = model_source(
                kind,
                &TrackBoundsConfig {
                    reject: false,
                    ..config
                },
            );
            let mut rejected = 0;
            for index in 0..40 {
                let g = GeometryRanges::default();
                let e = generate_encounter(&source, &g, &mission, 11, index).unwrap();
                // Above 30 kt the speed is the airspeed (the climb is slower).
                for v in &samples(&e)[..=flight] {
                    let speed = Vector3::from(*v).norm();
                    assert!(
                        (bounds.airspeed_mps[0] - 1e-9..=bounds.airspeed_mps[1] + 1e-9)
                            .contains(&speed),
                        "{kind:?} {index}: {speed} m/s"
                    );
                }
                let first = generate_encounter(&unbounded, &g, &mission, 11, index).unwrap();
                assert_eq!(first.rejected_tracks, 0);
                if e.rejected_tracks == 0 {
                    // Accepted at once: the very track an unbounded run flies.
                    assert_eq!(e, first);
                } else {
                    assert_ne!(e.intruder, first.intruder);
                    assert_eq!((e.cpa_time_s, e.hmd_m), (first.cpa_time_s, first.hmd_m));
                }
                rejected += e.rejected_tracks;
            }
            assert!(rejected > 0, "{kind:?}: some tracks are redrawn");
        }
    }

    #[test]
    fn unreachable_bounds_fail_with_a_typed_error() {
        let config = TrackBoundsConfig {
            altitude_m: Some([1e6, 2e6]),
            max_attempts: 3,
            ..TrackBoundsConfig::default()
        };
        let source = model_source(ModelKind::Rotorcraft, &config);
        let e = generate_encounter(
            &source,
            &GeometryRanges::default(),
            &Mission::default(),
            1,
            0,
        )
        .unwrap_err();
        assert_eq!(e, EncounterError::Rejected(TrackRejected { attempts: 3 }));
    }

    #[test]
    fn track_bounds_are_validated_and_resolved_per_model() {
        let config = TrackBoundsConfig::default();
        assert_eq!(config.validate(), Ok(()));
        assert_eq!(
            config.bounds(ModelKind::Code1200),
            Some(TrackBounds::mit_ll(ModelKind::Code1200))
        );
        let own = TrackBoundsConfig {
            altitude_m: Some([0.0, 1e4]),
            ..config
        };
        assert_eq!(
            own.bounds(ModelKind::Fwse),
            Some(TrackBounds {
                altitude_m: [0.0, 1e4],
                ..TrackBounds::mit_ll(ModelKind::Fwse)
            })
        );
        assert_eq!(
            TrackBoundsConfig {
                reject: false,
                ..config
            }
            .bounds(ModelKind::Fwse),
            None
        );
        let cases = [
            (
                TrackBoundsConfig {
                    airspeed_mps: Some([50.0, 20.0]),
                    ..config
                },
                "airspeed_mps",
            ),
            (
                TrackBoundsConfig {
                    airspeed_mps: Some([-1.0, 20.0]),
                    ..config
                },
                "airspeed_mps",
            ),
            (
                TrackBoundsConfig {
                    altitude_m: Some([0.0, f64::INFINITY]),
                    ..config
                },
                "altitude_m",
            ),
            (
                TrackBoundsConfig {
                    max_attempts: 0,
                    ..config
                },
                "max_attempts",
            ),
            (
                TrackBoundsConfig {
                    max_attempts: 2_000_000,
                    ..config
                },
                "max_attempts",
            ),
        ];
        for (bad, field) in cases {
            assert_eq!(bad.validate().unwrap_err().field, field, "{bad:?}");
        }
    }

    #[test]
    fn encounters_depend_only_on_seed_and_index() {
        let source = IntruderSource::Geometric(GeometricIntruder::default());
        let g = GeometryRanges::default();
        let m = Mission::default();
        let a = generate_encounter(&source, &g, &m, 3, 17).unwrap();
        let b = generate_encounter(&source, &g, &m, 3, 17).unwrap();
        assert_eq!(a, b);
        assert_ne!(a, generate_encounter(&source, &g, &m, 3, 18).unwrap());
        assert_ne!(a, generate_encounter(&source, &g, &m, 4, 17).unwrap());
        // JSON round trip is exact.
        let json = serde_json::to_string(&a).unwrap();
        assert_eq!(serde_json::from_str::<Encounter>(&json).unwrap(), a);
    }

    #[test]
    fn sets_written_before_rejection_still_load() {
        let source = model_source(ModelKind::Fwse, &TrackBoundsConfig::default());
        let g = GeometryRanges::default();
        let m = Mission::default();
        let e = (0..)
            .map(|i| generate_encounter(&source, &g, &m, 5, i).unwrap())
            .find(|e| e.rejected_tracks > 0)
            .unwrap();
        let json = serde_json::to_string(&e).unwrap();
        let field = format!("\"rejected_tracks\":{},", e.rejected_tracks);
        assert!(json.contains(&field), "{json}");
        let old: Encounter = serde_json::from_str(&json.replace(&field, "")).unwrap();
        assert_eq!(old.rejected_tracks, 0);
        assert_eq!(old.intruder, e.intruder);
    }
}
