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

use std::sync::Arc;

use nalgebra::{Point3, Rotation3, Vector2, Vector3};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use wellclear_sim::scenario::{ObstacleMotion, PathError, SampledPath};

use crate::model::{EncounterModel, ModelKind};
use crate::source::SourceName;
use crate::{derive_seed, uniform};

/// Ranges of the sampled encounter geometry (uniform in each).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct GeometryRanges {
    /// Time of closest approach, s.
    pub cpa_time_s: [f64; 2],
    /// Horizontal miss distance, m (the side, left or right, is a fair coin).
    pub hmd_m: [f64; 2],
    /// Vertical miss distance, m (NED: positive = intruder below).
    pub vmd_m: [f64; 2],
    /// Approach angle: intruder heading minus ownship heading at the closest
    /// approach, degrees.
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
    pub speed_mps: [f64; 2],
    /// Climb rate, m/s (positive up).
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
}

/// The intruder's truth.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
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
    /// Sampled time of closest approach, s.
    pub cpa_time_s: f64,
    /// Sampled horizontal miss distance, m, signed: positive = the intruder
    /// passes on the left of the horizontal relative velocity.
    pub hmd_m: f64,
    /// Sampled vertical miss distance, m (positive = intruder below).
    pub vmd_m: f64,
    /// Sampled approach angle, degrees.
    pub approach_deg: f64,
    /// Intruder ground speed at the closest approach, m/s.
    pub intruder_speed_mps: f64,
    /// Seed of the sensor noise of both runs.
    pub sensor_seed: u64,
    /// The intruder's truth.
    pub intruder: Intruder,
}

/// Where intruders come from.
#[derive(Clone, Debug)]
pub enum IntruderSource {
    /// Constant-velocity intruders, needing no data.
    Geometric(GeometricIntruder),
    /// An MIT LL uncorrelated encounter model.
    Model(ModelKind, Arc<EncounterModel>),
}

impl IntruderSource {
    /// Its name, as encounter files give it.
    pub fn name(&self) -> SourceName {
        match self {
            IntruderSource::Geometric(_) => SourceName::Geometric,
            IntruderSource::Model(kind, _) => SourceName::Model(*kind),
        }
    }
}

fn sample_range(rng: &mut ChaCha8Rng, range: [f64; 2]) -> f64 {
    range[0] + (range[1] - range[0]) * uniform(rng)
}

/// Generates encounter `index` of the set seeded by `master_seed`. The
/// encounter depends only on (master seed, index), never on the order or the
/// thread that generates it. Errors only if a model produced a non-finite
/// track.
pub fn generate_encounter(
    source: &IntruderSource,
    geometry: &GeometryRanges,
    mission: &Mission,
    master_seed: u64,
    index: u64,
) -> Result<Encounter, PathError> {
    let mut rng = ChaCha8Rng::seed_from_u64(derive_seed(master_seed, index, 0));
    let cpa_time_s = sample_range(&mut rng, geometry.cpa_time_s);
    let side = if uniform(&mut rng) < 0.5 { 1.0 } else { -1.0 };
    let hmd_m = side * sample_range(&mut rng, geometry.hmd_m);
    let vmd_m = sample_range(&mut rng, geometry.vmd_m);
    let approach_deg = sample_range(&mut rng, geometry.approach_deg);
    let approach = approach_deg.to_radians();
    let own_velocity = Vector2::new(mission.speed_mps, 0.0);
    let target = |intruder_velocity: &Vector3<f64>| {
        let relative = Vector2::new(intruder_velocity.x, intruder_velocity.y) - own_velocity;
        let left = if relative.norm() > 1e-9 {
            Vector2::new(-relative.y, relative.x).normalize()
        } else {
            Vector2::new(0.0, 1.0)
        };
        let own = mission.position_at(cpa_time_s);
        Point3::new(
            own.x + hmd_m * left.x,
            own.y + hmd_m * left.y,
            own.z + vmd_m,
        )
    };
    let (intruder, velocity_at_cpa) = match source {
        IntruderSource::Geometric(g) => {
            let speed = sample_range(&mut rng, g.speed_mps);
            let climb = sample_range(&mut rng, g.vertical_rate_mps);
            let velocity = Vector3::new(speed * approach.cos(), speed * approach.sin(), -climb);
            let at_cpa = target(&velocity);
            let start = at_cpa - velocity * cpa_time_s;
            (
                Intruder::ConstantVelocity {
                    position_ned_m: start.coords.into(),
                    velocity_ned_mps: velocity.into(),
                },
                velocity,
            )
        }
        IntruderSource::Model(_, model) => {
            // Enough samples for the run and its margin.
            let duration = (mission.mission_time_s * 2.0 + 20.0).ceil() as usize;
            let track = model.sample_track(duration, &mut rng);
            let raw = SampledPath::try_new(1.0, track.positions_ned_m, track.velocities_ned_mps)?;
            let (_, raw_velocity) = raw.state_at(cpa_time_s);
            let rotation = Rotation3::from_axis_angle(
                &Vector3::z_axis(),
                approach - raw_velocity.y.atan2(raw_velocity.x),
            );
            let positions: Vec<Point3<f64>> =
                raw.positions_ned_m().iter().map(|p| rotation * p).collect();
            let velocities: Vec<Vector3<f64>> = raw
                .velocities_ned_mps()
                .iter()
                .map(|v| rotation * v)
                .collect();
            let rotated_at_cpa = rotation * raw.state_at(cpa_time_s).0;
            let velocity = rotation * raw_velocity;
            let shift = target(&velocity) - rotated_at_cpa;
            (
                Intruder::Sampled {
                    time_step_s: 1.0,
                    positions_ned_m: positions
                        .iter()
                        .map(|p| (p + shift).coords.into())
                        .collect(),
                    velocities_ned_mps: velocities.iter().map(|v| (*v).into()).collect(),
                },
                velocity,
            )
        }
    };
    Ok(Encounter {
        index,
        model: source.name(),
        mission: *mission,
        cpa_time_s,
        hmd_m,
        vmd_m,
        approach_deg,
        intruder_speed_mps: Vector2::new(velocity_at_cpa.x, velocity_at_cpa.y).norm(),
        sensor_seed: derive_seed(master_seed, index, 1),
        intruder,
    })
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

    #[test]
    fn model_encounters_meet_their_sampled_geometry() {
        let model = Arc::new(EncounterModel::embedded(ModelKind::Fwse).unwrap());
        let source = IntruderSource::Model(ModelKind::Fwse, model);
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
}
