//! One simulated flight (paper §4.1).
//!
//! Each step of `dt = 1/rate`:
//! 1. obstacles move to their true positions at `t`;
//! 2. when due, the sensor measures them (noisy);
//! 3. the planner turns the estimates into a command (Eq. 24);
//! 4. separation metrics are taken on the true positions;
//! 5. the ownship is integrated exactly over the step with the command held
//!    (zero-order hold on the double integrator of Eq. 22):
//!    `p ← p + v dt + ½ u dt²`, `v ← v + u dt`.
//!
//! The planner sees obstacle `i` of the scenario as [`ObstacleId`]`(i)`
//! ([`obstacle_id`]).
//!
//! The run ends when the ownship passes the destination in x (the crossing is
//! solved inside the step) or at the maximum time.

use nalgebra::{Point3, Vector3};
use serde::Serialize;
use wellclear_core::OwnshipState;
use wellclear_core::assessment::{AvoidanceShape, Obstacle, ObstacleId};
use wellclear_core::guidance::GuidanceLaw;
use wellclear_core::planner::{Plan, PlanError, SequentialPlanner, Target};

use crate::scenario::{Scenario, ScenarioError, ScenarioWarning};
use crate::sensor::{MeasurementSchedule, ObstacleTrack};

/// Errors of a run.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum SimError {
    /// The scenario is invalid.
    #[error("invalid scenario: {0}")]
    Scenario(#[from] ScenarioError),
    /// The planner failed at a step (a bug for a validated scenario).
    #[error("guidance failed at t = {time_s} s: {source}")]
    Plan {
        /// Simulation time, s.
        time_s: f64,
        /// Why.
        source: PlanError,
    },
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
    /// What the planner saw of each obstacle.
    pub estimates: &'a [Obstacle],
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
    fn on_step(&mut self, record: &StepRecord<'_>) {
        (**self).on_step(record);
    }
}

/// Two observers fed the same steps.
impl<A: StepObserver, B: StepObserver> StepObserver for (A, B) {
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
}

/// The results of one run.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct RunSummary {
    /// Scenario name.
    pub scenario: String,
    /// Whether the ownship avoided obstacles; `false`: the unmitigated
    /// baseline, which flies straight to the destination.
    pub avoidance: bool,
    /// Guidance law of the avoidance (written `spn`, `sor`,
    /// `optimal(m=…, n=…)`); `None` (null) for an unmitigated run.
    pub guidance: Option<GuidanceLaw>,
    /// Avoidance shape (written `ellipsoid` or `sphere`); `None` (null) for
    /// an unmitigated run.
    pub shape: Option<AvoidanceShape>,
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
    /// Largest commanded acceleration, m/s².
    pub max_acceleration_mps2: f64,
    /// Warnings raised by the scenario.
    pub warnings: Vec<String>,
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

struct ObstacleStats {
    min_normalized_squared: f64,
    min_distance_squared_m2: f64,
    time_of_min_s: f64,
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
///     sensor: SensorConfig::default(),
///     ownship: OwnshipState::new(Point3::origin(), Vector3::new(32.0, 0.0, 0.0)),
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
    let warnings: Vec<ScenarioWarning> = scenario.validate()?;
    let dt = 1.0 / scenario.simulation.rate_hz;
    let max_time_s = scenario.max_time_s();
    let destination = scenario.destination.position_ned_m;
    let mut planner =
        SequentialPlanner::try_new(scenario.planner).map_err(|source| SimError::Plan {
            time_s: 0.0,
            source,
        })?;
    let mut schedule =
        MeasurementSchedule::new(scenario.simulation.rate_hz, scenario.sensor.rate_hz);
    let mut tracks: Vec<ObstacleTrack> = (0..scenario.obstacles.len())
        .map(|i| ObstacleTrack::new(&scenario.sensor, i))
        .collect();
    let mut estimates: Vec<Obstacle> = scenario
        .obstacles
        .iter()
        .enumerate()
        .map(|(i, o)| {
            let (position_ned_m, velocity_ned_mps) = o.state_at(0.0);
            Obstacle {
                id: obstacle_id(i),
                position_ned_m,
                velocity_ned_mps,
                safety: o.safety,
            }
        })
        .collect();
    let mut truth: Vec<Point3<f64>> = scenario
        .obstacles
        .iter()
        .map(|o| o.position_at(0.0))
        .collect();
    let mut truth_velocity: Vec<Vector3<f64>> = vec![Vector3::zeros(); scenario.obstacles.len()];
    let avoidance = scenario.simulation.avoidance;
    let avoided: &[Obstacle] = &[];
    let mut separation = vec![f64::INFINITY; scenario.obstacles.len()];
    let mut stats: Vec<ObstacleStats> = scenario
        .obstacles
        .iter()
        .map(|_| ObstacleStats {
            min_normalized_squared: f64::INFINITY,
            min_distance_squared_m2: f64::INFINITY,
            time_of_min_s: 0.0,
        })
        .collect();

    let mut own = scenario.ownship;
    let mut cost = 0.0;
    let mut previous_u2: Option<f64> = None;
    let mut maneuver_steps: u64 = 0;
    let mut target_switches: u64 = 0;
    let mut previous_target = None;
    let mut first_maneuver_time_s = None;
    let mut max_acceleration_squared: f64 = 0.0;
    let mut arrival: Option<(f64, f64)> = None;
    let mut step: u64 = 0;
    let mut time_s = 0.0;

    while time_s <= max_time_s {
        let measure = avoidance && schedule.is_due(step);
        for (i, obstacle) in scenario.obstacles.iter().enumerate() {
            (truth[i], truth_velocity[i]) = obstacle.state_at(time_s);
            if !avoidance {
                continue;
            }
            if measure {
                tracks[i].measure(time_s, truth[i], truth_velocity[i]);
            }
            if let Some((position, velocity)) = tracks[i].estimate(time_s) {
                estimates[i].position_ned_m = position;
                estimates[i].velocity_ned_mps = velocity;
            }
        }
        let seen = if avoidance { &estimates[..] } else { avoided };
        let plan = planner
            .plan(&own, &destination, seen)
            .map_err(|source| SimError::Plan { time_s, source })?;
        for (i, obstacle) in scenario.obstacles.iter().enumerate() {
            let relative_position_m = truth[i] - own.position_ned_m;
            // Squares here; roots once, at the end.
            let normalized_squared = obstacle
                .safety
                .normalized_distance_squared(&relative_position_m);
            separation[i] = normalized_squared;
            let s = &mut stats[i];
            s.min_distance_squared_m2 = s
                .min_distance_squared_m2
                .min(relative_position_m.norm_squared());
            if normalized_squared < s.min_normalized_squared {
                s.min_normalized_squared = normalized_squared;
                s.time_of_min_s = time_s;
            }
        }
        observer.on_step(&StepRecord {
            step,
            time_s,
            ownship: &own,
            plan: &plan,
            estimates: &estimates,
            obstacle_positions_ned_m: &truth,
            obstacle_velocities_ned_mps: &truth_velocity,
            normalized_separation_squared: &separation,
        });

        let u = plan.acceleration_ned_mps2;
        let u2 = u.norm_squared();
        if let Some(previous) = previous_u2 {
            cost += 0.5 * (previous + u2) * dt;
        }
        previous_u2 = Some(u2);
        max_acceleration_squared = max_acceleration_squared.max(u2);
        let target_index = match plan.target {
            Target::Destination => None,
            Target::Obstacle { id, .. } => Some(id),
        };
        if previous_target.is_some_and(|previous| previous != target_index) {
            target_switches += 1;
        }
        previous_target = Some(target_index);
        if target_index.is_some() {
            maneuver_steps += 1;
            first_maneuver_time_s.get_or_insert(time_s);
        }

        let next = propagate(&own, &u, dt);
        step += 1;
        if next.position_ned_m.x >= destination.x {
            // Constant forward speed: the crossing time inside the step is exact.
            let tau = (destination.x - own.position_ned_m.x) / own.velocity_ned_mps.x;
            let crossing = propagate(&own, &u, tau);
            arrival = Some((time_s + tau, (crossing.position_ned_m - destination).norm()));
            break;
        }
        own = next;
        time_s = step as f64 * dt;
    }

    let obstacles: Vec<ObstacleSummary> = scenario
        .obstacles
        .iter()
        .zip(&stats)
        .map(|(o, s)| ObstacleSummary {
            id: o.id.clone(),
            min_normalized_separation: s.min_normalized_squared.sqrt(),
            min_distance_m: s.min_distance_squared_m2.sqrt(),
            time_of_min_s: s.time_of_min_s,
            violated: s.min_normalized_squared < 1.0,
        })
        .collect();
    let min_normalized_separation = obstacles
        .iter()
        .map(|o| o.min_normalized_separation)
        .reduce(f64::min);
    let arrival_error_m = arrival.map(|(_, e)| e);
    Ok(RunSummary {
        scenario: scenario.name.clone(),
        avoidance,
        guidance: avoidance.then_some(scenario.planner.law),
        shape: avoidance.then_some(scenario.planner.assessment.shape),
        seed: scenario.sensor.seed,
        noise: avoidance && scenario.sensor.is_noisy(),
        steps: step,
        flight_time_s: arrival.map_or(time_s, |(t, _)| t),
        cost,
        arrival_error_m,
        reached_destination: arrival_error_m
            .is_some_and(|e| e <= scenario.destination.arrival_tolerance_m),
        min_normalized_separation,
        obstacles,
        maneuvered: maneuver_steps > 0,
        first_maneuver_time_s,
        maneuver_time_s: maneuver_steps as f64 * dt,
        target_switches,
        max_acceleration_mps2: max_acceleration_squared.sqrt(),
        warnings: warnings.iter().map(ToString::to_string).collect(),
    })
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
