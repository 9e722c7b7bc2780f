//! A simulation scenario: the ownship, its destination, the obstacles, the
//! planner, the sensor and the simulation rate (paper §4.1).

use nalgebra::{Point3, Vector3};
use wellclear_core::OwnshipState;
use wellclear_core::ellipsoid::SafetyEllipsoid;
use wellclear_core::frame::{FrameError, MissionFrame, planner_from_ned_vector};
use wellclear_core::planner::PlannerOptions;
use wellclear_core::vehicle::VehicleConfig;

pub use crate::wind::WindConfig;
use wellclear_sense::SensorKind;
use wellclear_sense::config::{PaperSensor, SensorConfig, TrackerConfig};

/// Simulation timing.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SimulationConfig {
    /// Guidance and integration rate, Hz (the paper: 75 Hz).
    pub rate_hz: f64,
    /// Stop after this time, s. `None`: twice the nominal flight time
    /// (forward distance / forward speed) plus 10 s.
    pub max_time_s: Option<f64>,
    /// Avoid obstacles (`true`), or fly straight to the destination ignoring
    /// them: the unmitigated baseline of a safety evaluation.
    pub avoidance: bool,
}

impl Default for SimulationConfig {
    fn default() -> Self {
        Self {
            rate_hz: 75.0,
            max_time_s: None,
            avoidance: true,
        }
    }
}

/// How the ownship senses the obstacles: its sensors, the seed of their
/// noise and the tracker that fuses them.
///
/// With the `paper` sensor alone (the default, and what a `[sensor]` table
/// of a scenario file means), each obstacle's measurement goes to the
/// planner directly, matched to the truth by index, as in the paper. With
/// any other sensors, measurements go through the tracker and the planner
/// sees confirmed tracks, latched by track identifier.
#[derive(Clone, Debug, PartialEq)]
pub struct SensingConfig {
    /// Seed of the noise streams: sensor `s` measures obstacle `i` with
    /// stream `(s << 32) | i` of `ChaCha8Rng::seed_from_u64(seed)`, so the
    /// paper's sensor (index 0) draws what it always drew.
    pub seed: u64,
    /// The sensors, at least one; `paper` only alone.
    pub sensors: Vec<SensorConfig>,
    /// The tracker (unused by the `paper` sensor).
    pub tracker: TrackerConfig,
}

impl Default for SensingConfig {
    /// The paper's sensor (15 Hz, σ = 5 m, exact velocities), seed 1.
    fn default() -> Self {
        Self::paper(PaperSensor::default(), 1)
    }
}

impl SensingConfig {
    /// The paper's sensor with `settings` and `seed`.
    pub fn paper(settings: PaperSensor, seed: u64) -> Self {
        Self {
            seed,
            sensors: vec![SensorConfig::Paper(settings)],
            tracker: TrackerConfig::default(),
        }
    }

    /// The paper sensor's settings when it is the only sensor.
    pub fn as_paper(&self) -> Option<&PaperSensor> {
        match self.sensors.as_slice() {
            [SensorConfig::Paper(paper)] => Some(paper),
            _ => None,
        }
    }

    /// The kinds of the sensors, in order.
    pub fn kinds(&self) -> Vec<SensorKind> {
        self.sensors.iter().map(SensorConfig::kind).collect()
    }

    /// The sensors' kinds joined by `+` (`paper`, `adsb+camera`), as
    /// `--sensor` writes them.
    pub fn label(&self) -> String {
        self.kinds()
            .iter()
            .map(ToString::to_string)
            .collect::<Vec<_>>()
            .join("+")
    }

    /// Whether any noise is applied (every sensor but an exact `paper` one
    /// is noisy).
    pub fn is_noisy(&self) -> bool {
        self.as_paper()
            .is_none_or(|p| p.position_sigma_m > 0.0 || p.velocity_sigma_mps > 0.0)
    }
}

/// The destination.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DestinationConfig {
    /// Position, NED, m. Must be ahead of the ownship in x.
    pub position_ned_m: Point3<f64>,
    /// The destination counts as reached when the ownship passes it in x
    /// within this distance, m.
    pub arrival_tolerance_m: f64,
}

impl DestinationConfig {
    /// Default arrival tolerance, m.
    pub const DEFAULT_ARRIVAL_TOLERANCE_M: f64 = 5.0;

    /// A destination with the default tolerance.
    pub fn at(position_ned_m: Point3<f64>) -> Self {
        Self {
            position_ned_m,
            arrival_tolerance_m: Self::DEFAULT_ARRIVAL_TOLERANCE_M,
        }
    }
}

/// Why a sampled path is rejected.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("sampled path: {0}")]
pub struct PathError(pub String);

/// An obstacle path sampled every `time_step_s` from t = 0 (positions and
/// velocities), interpolated by cubic Hermite splines, so position and
/// velocity are continuous and consistent. Outside the samples it continues
/// at constant velocity.
#[derive(Clone, Debug, PartialEq)]
pub struct SampledPath {
    time_step_s: f64,
    inverse_time_step: f64,
    positions_ned_m: Vec<Point3<f64>>,
    velocities_ned_mps: Vec<Vector3<f64>>,
    /// Per segment, the cubic of each axis, precomputed because each segment
    /// is evaluated at every guidance step it spans.
    segments: Vec<HermiteSegment>,
}

/// The cubic `c0 + c1 u + c2 u² + c3 u³`, `u ∈ [0, 1]`, of one segment, with
/// the coefficients of the derivative `c1 + 2 c2 u + 3 c3 u²`. Stored by power
/// with the three axes together, so each evaluation step is one vector
/// operation.
#[derive(Clone, Copy, Debug, PartialEq)]
struct HermiteSegment {
    c0: Vector3<f64>,
    c1: Vector3<f64>,
    c2: Vector3<f64>,
    c3: Vector3<f64>,
    /// `2 c2`.
    d2: Vector3<f64>,
    /// `3 c3`.
    d3: Vector3<f64>,
}

impl SampledPath {
    /// A path from samples at `0, dt, 2 dt, …` (at least two, equal counts,
    /// all finite, `dt` finite and > 0).
    pub fn try_new(
        time_step_s: f64,
        positions_ned_m: Vec<Point3<f64>>,
        velocities_ned_mps: Vec<Vector3<f64>>,
    ) -> Result<Self, PathError> {
        if !(time_step_s.is_finite() && time_step_s > 0.0) {
            return Err(PathError(format!(
                "time step {time_step_s} s must be finite and > 0"
            )));
        }
        if positions_ned_m.len() < 2 || positions_ned_m.len() != velocities_ned_mps.len() {
            return Err(PathError(format!(
                "needs at least 2 samples and as many velocities as positions ({} and {})",
                positions_ned_m.len(),
                velocities_ned_mps.len()
            )));
        }
        let finite = positions_ned_m
            .iter()
            .all(|p| p.iter().all(|c| c.is_finite()))
            && velocities_ned_mps
                .iter()
                .all(|v| v.iter().all(|c| c.is_finite()));
        if !finite {
            return Err(PathError("samples must be finite".to_owned()));
        }
        let h = time_step_s;
        let segments = positions_ned_m
            .windows(2)
            .zip(velocities_ned_mps.windows(2))
            .map(|(p, v)| {
                // Hermite form expanded in powers of u.
                let (p0, p1) = (p[0].coords, p[1].coords);
                let (m0, m1) = (v[0] * h, v[1] * h);
                let c2 = (p1 - p0) * 3.0 - m0 * 2.0 - m1;
                let c3 = (p0 - p1) * 2.0 + m0 + m1;
                HermiteSegment {
                    c0: p0,
                    c1: m0,
                    c2,
                    c3,
                    d2: c2 * 2.0,
                    d3: c3 * 3.0,
                }
            })
            .collect();
        Ok(Self {
            time_step_s,
            inverse_time_step: 1.0 / time_step_s,
            positions_ned_m,
            velocities_ned_mps,
            segments,
        })
    }

    /// Sample spacing, s.
    pub fn time_step_s(&self) -> f64 {
        self.time_step_s
    }

    /// Sampled positions, NED, m.
    pub fn positions_ned_m(&self) -> &[Point3<f64>] {
        &self.positions_ned_m
    }

    /// Sampled velocities, NED, m/s.
    pub fn velocities_ned_mps(&self) -> &[Vector3<f64>] {
        &self.velocities_ned_mps
    }

    /// Time of the last sample, s.
    pub fn end_time_s(&self) -> f64 {
        (self.positions_ned_m.len() - 1) as f64 * self.time_step_s
    }

    /// Position (m) and velocity (m/s) at `time_s`.
    ///
    /// ```
    /// use nalgebra::{Point3, Vector3};
    /// use wellclear_sim::scenario::SampledPath;
    /// // Constant acceleration 2 m/s² from rest: x = t², exact for a cubic spline.
    /// let path = SampledPath::try_new(1.0,
    ///     vec![Point3::origin(), Point3::new(1.0, 0.0, 0.0), Point3::new(4.0, 0.0, 0.0)],
    ///     vec![Vector3::zeros(), Vector3::new(2.0, 0.0, 0.0), Vector3::new(4.0, 0.0, 0.0)]).unwrap();
    /// let (p, v) = path.state_at(1.5);
    /// assert!((p.x - 2.25).abs() < 1e-12 && (v.x - 3.0).abs() < 1e-12);
    /// ```
    #[inline(always)]
    pub fn state_at(&self, time_s: f64) -> (Point3<f64>, Vector3<f64>) {
        let last = self.positions_ned_m.len() - 1;
        let k_real = time_s * self.inverse_time_step;
        if !(k_real > 0.0) {
            let (p, v) = (self.positions_ned_m[0], self.velocities_ned_mps[0]);
            return (p + v * time_s, v);
        }
        if k_real >= last as f64 {
            let (p, v) = (self.positions_ned_m[last], self.velocities_ned_mps[last]);
            return (p + v * (time_s - self.end_time_s()), v);
        }
        // Truncation is the floor here: k_real is finite, positive and below
        // `last` (< 2⁶³). Through i64: one instruction each way, where usize
        // takes several on x86-64.
        let k_floor = k_real as i64;
        let u = k_real - k_floor as f64;
        let k = usize::try_from(k_floor).unwrap_or(0).min(last - 1);
        let c = &self.segments[k];
        let position = c.c0 + (c.c1 + (c.c2 + c.c3 * u) * u) * u;
        let velocity = (c.c1 + (c.d2 + c.d3 * u) * u) * self.inverse_time_step;
        (Point3::from(position), velocity)
    }
}

/// How an obstacle moves (its truth).
#[derive(Clone, Debug, PartialEq)]
pub enum ObstacleMotion {
    /// Constant velocity from an initial position.
    ConstantVelocity {
        /// Position at t = 0, NED, m.
        position_ned_m: Point3<f64>,
        /// Velocity, NED, m/s.
        velocity_ned_mps: Vector3<f64>,
    },
    /// A sampled path (e.g. an intruder from an encounter model); shared, so
    /// the same truth serves several runs without copies.
    Path(std::sync::Arc<SampledPath>),
}

/// One obstacle: its id, its motion and its safe distances.
#[derive(Clone, Debug, PartialEq)]
pub struct ObstacleConfig {
    /// Identifier, unique within the scenario.
    pub id: String,
    /// Truth motion.
    pub motion: ObstacleMotion,
    /// Safe distances `d_safe` (uninflated).
    pub safety: SafetyEllipsoid,
    /// Wingspan (largest dimension), m: how far a camera sees it.
    pub wingspan_m: f64,
    /// Whether it carries ADS-B Out.
    pub adsb_equipped: bool,
    /// Known (a map) instead of sensed: the planner sees its true state
    /// whatever the sensors.
    pub known: bool,
}

impl ObstacleConfig {
    /// Default wingspan of an obstacle, m (a light aircraft: a Cessna 172
    /// spans 11 m; the camera's reference target spans 10 m).
    pub const DEFAULT_WINGSPAN_M: f64 = 10.0;

    /// An obstacle of `motion` with the default wingspan, ADS-B equipped,
    /// sensed (not known).
    pub fn new(id: impl Into<String>, motion: ObstacleMotion, safety: SafetyEllipsoid) -> Self {
        Self {
            id: id.into(),
            motion,
            safety,
            wingspan_m: Self::DEFAULT_WINGSPAN_M,
            adsb_equipped: true,
            known: false,
        }
    }

    /// A constant-velocity obstacle.
    pub fn constant_velocity(
        id: impl Into<String>,
        position_ned_m: Point3<f64>,
        velocity_ned_mps: Vector3<f64>,
        safety: SafetyEllipsoid,
    ) -> Self {
        Self::new(
            id,
            ObstacleMotion::ConstantVelocity {
                position_ned_m,
                velocity_ned_mps,
            },
            safety,
        )
    }

    /// True position (m) and velocity (m/s) at `time_s`.
    #[inline(always)]
    pub fn state_at(&self, time_s: f64) -> (Point3<f64>, Vector3<f64>) {
        match &self.motion {
            ObstacleMotion::ConstantVelocity {
                position_ned_m,
                velocity_ned_mps,
            } => (
                position_ned_m + velocity_ned_mps * time_s,
                *velocity_ned_mps,
            ),
            ObstacleMotion::Path(path) => path.state_at(time_s),
        }
    }

    /// True position at `time_s`, NED, m.
    pub fn position_at(&self, time_s: f64) -> Point3<f64> {
        self.state_at(time_s).0
    }

    /// Whether the obstacle moves.
    pub fn is_moving(&self) -> bool {
        match &self.motion {
            ObstacleMotion::ConstantVelocity {
                velocity_ned_mps, ..
            } => velocity_ned_mps.norm() > 0.0,
            ObstacleMotion::Path(_) => true,
        }
    }
}

/// A complete scenario.
#[derive(Clone, Debug, PartialEq)]
pub struct Scenario {
    /// Short name.
    pub name: String,
    /// One-line description.
    pub description: String,
    /// Guidance law, criticality test and switching.
    pub planner: PlannerOptions,
    /// Timing.
    pub simulation: SimulationConfig,
    /// Sensors and tracker.
    pub sensing: SensingConfig,
    /// Initial ownship state.
    pub ownship: OwnshipState,
    /// The ownship's flight dynamics (the paper's double integrator by
    /// default).
    pub vehicle: VehicleConfig,
    /// The wind (still air by default). The ownship's initial velocity is
    /// over ground in the mean wind.
    pub wind: WindConfig,
    /// Destination.
    pub destination: DestinationConfig,
    /// Obstacles.
    pub obstacles: Vec<ObstacleConfig>,
}

pub use crate::validation::{
    MAX_POSITION_M, MAX_RATE_HZ, MAX_SAFE_DISTANCE_M, MAX_SEED, MAX_SPEED_MPS, MAX_STEPS,
    ScenarioError, ScenarioField, ScenarioWarning,
};

impl Scenario {
    /// The planner's frame for the scenario's leg, from the ownship's
    /// initial position to the destination ([`MissionFrame::try_for`]):
    /// `None` when the planner works in NED itself.
    pub fn mission_frame(&self) -> Result<Option<MissionFrame>, FrameError> {
        MissionFrame::try_for(
            self.planner.frame,
            &self.ownship.position_ned_m,
            &self.destination.position_ned_m,
        )
    }

    /// A NED vector in the planner's frame (NED itself for a scenario that
    /// has no valid leg, which validation refuses).
    pub fn planner_from_ned_vector(&self, vector_ned: &Vector3<f64>) -> Vector3<f64> {
        planner_from_ned_vector(self.mission_frame().ok().flatten().as_ref(), vector_ned)
    }

    /// Nominal flight time to the destination at constant forward speed
    /// (along the planner's x), s.
    pub fn nominal_flight_time_s(&self) -> f64 {
        let leg_m = self.planner_from_ned_vector(
            &(self.destination.position_ned_m - self.ownship.position_ned_m),
        );
        leg_m.x
            / self
                .planner_from_ned_vector(&self.ownship.velocity_ned_mps)
                .x
    }

    /// The time at which the run stops if the destination is not reached, s.
    pub fn max_time_s(&self) -> f64 {
        self.simulation
            .max_time_s
            .unwrap_or(2.0 * self.nominal_flight_time_s() + 10.0)
    }

    /// The same scenario with the paper sensor's noise switched off (other
    /// sensors are left as they are: their noise is part of what they are).
    pub fn without_noise(mut self) -> Self {
        for sensor in &mut self.sensing.sensors {
            if let SensorConfig::Paper(paper) = sensor {
                paper.position_sigma_m = 0.0;
                paper.velocity_sigma_mps = 0.0;
            }
        }
        self
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use wellclear_core::OwnshipState;

    pub(crate) fn scenario() -> Scenario {
        Scenario {
            name: "t".into(),
            description: String::new(),
            planner: PlannerOptions::default(),
            simulation: SimulationConfig::default(),
            sensing: SensingConfig::default(),
            ownship: OwnshipState::new(Point3::origin(), Vector3::new(32.0, 0.5, 0.5)),
            vehicle: VehicleConfig::DoubleIntegrator,
            wind: WindConfig::default(),
            destination: DestinationConfig::at(Point3::new(8000.0, 250.0, -10.0)),
            obstacles: vec![ObstacleConfig::constant_velocity(
                "a",
                Point3::new(2500.0, 100.0, -100.0),
                Vector3::zeros(),
                SafetyEllipsoid::try_new(Vector3::new(300.0, 250.0, 250.0)).unwrap(),
            )],
        }
    }

    pub(crate) fn set_obstacle(s: &mut Scenario, position: [f64; 3], velocity: [f64; 3]) {
        s.obstacles[0].motion = ObstacleMotion::ConstantVelocity {
            position_ned_m: Point3::from(position),
            velocity_ned_mps: Vector3::from(velocity),
        };
    }

    #[test]
    fn sampled_paths_are_checked_and_interpolated() {
        assert!(
            SampledPath::try_new(0.0, vec![Point3::origin(); 2], vec![Vector3::zeros(); 2])
                .is_err()
        );
        assert!(
            SampledPath::try_new(1.0, vec![Point3::origin(); 1], vec![Vector3::zeros(); 1])
                .is_err()
        );
        assert!(
            SampledPath::try_new(1.0, vec![Point3::origin(); 2], vec![Vector3::zeros(); 3])
                .is_err()
        );
        let nan = vec![Point3::new(f64::NAN, 0.0, 0.0), Point3::origin()];
        assert!(SampledPath::try_new(1.0, nan, vec![Vector3::zeros(); 2]).is_err());
        // A turn at constant speed: the spline stays within a few cm of the arc.
        let w = 0.1f64;
        let (p, v): (Vec<_>, Vec<_>) = (0..=20)
            .map(|k| {
                let t = f64::from(k);
                (
                    Point3::new(100.0 * (w * t).sin(), 100.0 * (1.0 - (w * t).cos()), 0.0),
                    Vector3::new(10.0 * (w * t).cos(), 10.0 * (w * t).sin(), 0.0),
                )
            })
            .unzip();
        let path = SampledPath::try_new(1.0, p, v).unwrap();
        for k in 0..200 {
            let t = f64::from(k) * 0.1;
            let (position, velocity) = path.state_at(t);
            assert!((position.x - 100.0 * (w * t).sin()).abs() < 0.01, "t={t}");
            assert!((velocity.norm() - 10.0).abs() < 0.01, "t={t}");
        }
        // Constant velocity outside the samples.
        let (p, _) = path.state_at(25.0);
        let (p_end, v_end) = path.state_at(20.0);
        assert!((p - (p_end + v_end * 5.0)).norm() < 1e-9);
        let mut s = scenario();
        let bad = SampledPath::try_new(
            1.0,
            vec![Point3::new(1e9, 0.0, 0.0); 2],
            vec![Vector3::zeros(); 2],
        )
        .unwrap();
        s.obstacles[0].motion = ObstacleMotion::Path(std::sync::Arc::new(bad));
        assert_eq!(
            s.validate().unwrap_err().field,
            ScenarioField::ObstaclePath(0)
        );
    }
}
