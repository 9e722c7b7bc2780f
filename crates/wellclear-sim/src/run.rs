//! One simulated flight (paper §4.1): the records an observer sees, the
//! summary of a run, and [`run`], which flies a [`Simulation`] to its end.
//!
//! With the paper's sensor the planner sees obstacle `i` of the scenario as
//! [`ObstacleId`]`(i)` ([`obstacle_id`]); with other sensors it sees
//! tracks, by track number.

use nalgebra::{Point3, Vector3};
use serde::Serialize;
use wellclear_core::OwnshipState;
use wellclear_core::assessment::{AvoidanceShape, Obstacle, ObstacleId};
use wellclear_core::guidance::GuidanceLaw;
use wellclear_core::planner::{Plan, PlanError};
use wellclear_core::vehicle::VehicleModel;

use crate::perception::{ObstacleView, PerceptionError};
use crate::scenario::{Scenario, ScenarioError};
use crate::simulation::{Simulation, StepOutcome};

/// Errors of a run.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum SimError {
    /// The scenario is invalid.
    #[error("invalid scenario: {0}")]
    Scenario(#[from] ScenarioError),
    /// Sensing could not start (a bug for a validated scenario).
    #[error(transparent)]
    Perception(PerceptionError),
    /// The planner failed at a step (a bug for a validated scenario).
    #[error("guidance failed at t = {time_s} s: {source}")]
    Plan {
        /// Simulation time, s.
        time_s: f64,
        /// Why.
        source: PlanError,
    },
    /// Two scenarios handed to [`crate::paired::run_paired`] that are not a
    /// mitigated run and its unmitigated twin.
    #[error("not a mitigated and an unmitigated run of one scenario: {0}")]
    NotPaired(&'static str),
    /// An outside [`crate::simulation::Flight`] could not fly a step.
    #[error("flight failed at t = {time_s} s: {message}")]
    Flight {
        /// Simulation time, s.
        time_s: f64,
        /// Why, one line.
        message: String,
    },
}

/// The simulator's own vehicle never fails a step.
impl From<std::convert::Infallible> for SimError {
    fn from(never: std::convert::Infallible) -> Self {
        match never {}
    }
}

/// What an observer sees at each step, before the ownship moves.
#[derive(Clone, Copy, Debug)]
pub struct StepRecord<'a> {
    /// Step index.
    pub step: u64,
    /// Time, s.
    pub time_s: f64,
    /// Ownship state at `time_s`.
    pub ownship: &'a OwnshipState,
    /// The planner's output.
    pub plan: &'a Plan,
    /// What the planner saw: the paper sensor's estimate of each obstacle
    /// (by index), or the confirmed tracks and known obstacles.
    pub estimates: &'a [Obstacle],
    /// The scenario's index of the obstacle the planner steered around, if
    /// it steered around one that exists (not a false track).
    pub target_obstacle: Option<usize>,
    /// Per obstacle (by index), what the ownship believes of it (`None`:
    /// not tracked).
    pub views: &'a [Option<ObstacleView>],
    /// True obstacle positions, NED, m.
    pub obstacle_positions_ned_m: &'a [Point3<f64>],
    /// True obstacle velocities, NED, m/s.
    pub obstacle_velocities_ned_mps: &'a [Vector3<f64>],
    /// Squared normalized separation `Δᵀ D Δ` to each obstacle (true
    /// positions, uninflated `d_safe`); squared so that the per-step path
    /// takes no square root.
    pub normalized_separation_squared: &'a [f64],
}

/// Receives every step of a run.
pub trait StepObserver {
    /// Called once per guidance step.
    fn on_step(&mut self, record: &StepRecord<'_>);
}

/// An observer that keeps nothing (benchmarks, Monte Carlo).
#[derive(Clone, Copy, Debug, Default)]
pub struct NullObserver;

impl StepObserver for NullObserver {
    fn on_step(&mut self, _record: &StepRecord<'_>) {}
}

/// An observer lent to a run.
impl<O: StepObserver + ?Sized> StepObserver for &mut O {
    #[inline(always)]
    fn on_step(&mut self, record: &StepRecord<'_>) {
        (**self).on_step(record);
    }
}

/// Two observers fed the same steps.
impl<A: StepObserver, B: StepObserver> StepObserver for (A, B) {
    #[inline(always)]
    fn on_step(&mut self, record: &StepRecord<'_>) {
        self.0.on_step(record);
        self.1.on_step(record);
    }
}

/// Per-obstacle results of a run.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ObstacleSummary {
    /// Obstacle id.
    pub id: String,
    /// Minimum over the run of `√(Δᵀ D Δ)` with true positions and the
    /// uninflated `d_safe`; < 1 means inside the ellipsoid.
    pub min_normalized_separation: f64,
    /// Minimum Euclidean distance, m.
    pub min_distance_m: f64,
    /// Time of the minimum normalized separation, s.
    pub time_of_min_s: f64,
    /// Whether the ellipsoid was entered (`min_normalized_separation < 1`).
    pub violated: bool,
    /// First time a sensor measured it, s (null: never).
    pub first_detection_time_s: Option<f64>,
    /// First time the planner saw it: a confirmed track, or the paper
    /// sensor's first measurement, s (null: never).
    pub first_track_time_s: Option<f64>,
    /// RMS error of the estimate's position against the truth over the steps
    /// it was seen, m (null: never seen).
    pub track_rms_position_error_m: Option<f64>,
    /// RMS error of the estimate's velocity, m/s (null: never seen).
    pub track_rms_velocity_error_mps: Option<f64>,
}

/// The results of one run.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct RunSummary {
    /// Scenario name.
    pub scenario: String,
    /// The ownship's vehicle model (written `double-integrator`,
    /// `multirotor` or `fixed-wing`).
    pub vehicle: VehicleModel,
    /// Whether the ownship avoided obstacles; `false`: the unmitigated
    /// baseline, which flies straight to the destination.
    pub avoidance: bool,
    /// Guidance law of the avoidance (written `spn`, `sor`,
    /// `optimal(m=…, n=…)`); `None` (null) for an unmitigated run.
    pub guidance: Option<GuidanceLaw>,
    /// Avoidance shape (written `ellipsoid` or `sphere`); `None` (null) for
    /// an unmitigated run.
    pub shape: Option<AvoidanceShape>,
    /// The sensors, joined by `+` (`paper`, `adsb+camera`).
    pub sensors: String,
    /// Sensor seed.
    pub seed: u64,
    /// Whether sensor noise was applied (never in an unmitigated run, which
    /// takes no measurements).
    pub noise: bool,
    /// Number of guidance steps.
    pub steps: u64,
    /// Time at which the destination was passed in x (or the run stopped), s.
    pub flight_time_s: f64,
    /// `J = ∫‖u‖² dt` by the trapezoidal rule over the guidance samples,
    /// m²/s³ (Eq. 2's integral, without its ½ and without the terminal term).
    pub cost: f64,
    /// Distance to the destination when the ownship passes it in x, m;
    /// `None` if it never did.
    pub arrival_error_m: Option<f64>,
    /// Passed the destination in x within the arrival tolerance.
    pub reached_destination: bool,
    /// Minimum normalized separation over all obstacles and time; `None`
    /// without obstacles.
    pub min_normalized_separation: Option<f64>,
    /// Per-obstacle results.
    pub obstacles: Vec<ObstacleSummary>,
    /// Whether any aiming point was used.
    pub maneuvered: bool,
    /// First time an aiming point was used, s.
    pub first_maneuver_time_s: Option<f64>,
    /// Total time spent steering to aiming points, s.
    pub maneuver_time_s: f64,
    /// Number of steps at which the steered-to target changed (destination ↔
    /// an obstacle's aiming point, or between obstacles): a measure of
    /// chattering along a cone boundary.
    pub target_switches: u64,
    /// Largest acceleration flown, m/s²: the largest command for the
    /// double integrator, which flies its commands exactly; within the
    /// vehicle's limits for the others.
    pub max_acceleration_mps2: f64,
    /// Warnings raised by the scenario.
    pub warnings: Vec<String>,
    /// Why the run stopped before its end (an outside flight's link
    /// failed): the results cover the steps flown until then. Absent
    /// from the JSON of a whole run.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub incomplete: Option<String>,
}

impl RunSummary {
    /// What flew, in a few words: `spn, ellipsoid, seed 1, noise on`, or
    /// `unmitigated` (no sensor, no guidance: seed and noise do not matter).
    pub fn label(&self) -> String {
        match (self.guidance, self.shape) {
            (Some(guidance), Some(shape)) => format!(
                "{guidance}, {shape}, seed {}, noise {}",
                self.seed,
                if self.noise { "on" } else { "off" }
            ),
            _ => "unmitigated".to_owned(),
        }
    }
}

/// Runs `scenario`, reporting each step to `observer`.
///
/// ```
/// use nalgebra::{Point3, Vector3};
/// use wellclear_core::OwnshipState;
/// use wellclear_sim::{run, NullObserver, Scenario, scenario::*};
/// let scenario = Scenario {
///     name: "straight".into(),
///     description: String::new(),
///     planner: Default::default(),
///     simulation: SimulationConfig::default(),
///     sensing: SensingConfig::default(),
///     ownship: OwnshipState::new(Point3::origin(), Vector3::new(32.0, 0.0, 0.0)),
///     vehicle: wellclear_core::vehicle::VehicleConfig::DoubleIntegrator,
///     wind: Default::default(),
///     destination: DestinationConfig::at(Point3::new(3200.0, 0.0, 0.0)),
///     obstacles: vec![],
/// };
/// let summary = run(&scenario, &mut NullObserver).unwrap();
/// assert_eq!(summary.cost, 0.0);
/// assert!((summary.flight_time_s - 100.0).abs() < 1e-9);
/// assert!(summary.reached_destination);
/// ```
pub fn run<O: StepObserver + ?Sized>(
    scenario: &Scenario,
    observer: &mut O,
) -> Result<RunSummary, SimError> {
    let mut simulation = Simulation::try_new(scenario)?;
    while simulation.step(observer)? == StepOutcome::Continue {}
    Ok(simulation.summary())
}

/// The planner's identifier of the scenario's obstacle `index`: its index
/// (a scenario's obstacles are fixed for the run).
pub fn obstacle_id(index: usize) -> ObstacleId {
    ObstacleId(index as u64)
}

/// The index in the scenario of the obstacle the planner calls `id`
/// (the inverse of [`obstacle_id`]).
pub fn obstacle_index(id: ObstacleId) -> Option<usize> {
    usize::try_from(id.0).ok()
}

/// Exact propagation of the double integrator (Eq. 22) over `dt` with the
/// acceleration `u` held constant.
pub fn propagate(state: &OwnshipState, u: &Vector3<f64>, dt: f64) -> OwnshipState {
    OwnshipState::new(
        state.position_ned_m + state.velocity_ned_mps * dt + u * (0.5 * dt * dt),
        state.velocity_ned_mps + u * dt,
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn propagation_is_exact_for_constant_acceleration() {
        let s = OwnshipState::new(Point3::new(1.0, 2.0, 3.0), Vector3::new(10.0, 1.0, -1.0));
        let u = Vector3::new(0.0, 2.0, -4.0);
        let a = propagate(&propagate(&s, &u, 0.3), &u, 0.7);
        let b = propagate(&s, &u, 1.0);
        assert_relative_eq!(a.position_ned_m, b.position_ned_m, epsilon = 1e-12);
        assert_relative_eq!(
            b.position_ned_m,
            Point3::new(11.0, 4.0, 0.0),
            epsilon = 1e-12
        );
    }

    /// Issue 7, finding 13 (b): an unmitigated run said "guidance spn, shape
    /// ellipsoid".
    #[test]
    fn an_unmitigated_run_says_so() {
        let mut s = crate::scenario::tests::scenario();
        let mitigated = run(&s, &mut NullObserver).unwrap();
        assert!(mitigated.avoidance);
        assert_eq!(
            mitigated.guidance,
            Some(GuidanceLaw::ProportionalNavigation)
        );
        assert_eq!(mitigated.label(), "spn, ellipsoid, seed 1, noise on");
        s.simulation.avoidance = false;
        let unmitigated = run(&s, &mut NullObserver).unwrap();
        assert!(!unmitigated.avoidance);
        assert_eq!((unmitigated.guidance, unmitigated.shape), (None, None));
        assert!(!unmitigated.noise, "no measurement is taken");
        assert_eq!(unmitigated.label(), "unmitigated");
    }
}
