//! The running metrics of a flight and its [`RunSummary`].

use nalgebra::{Point3, Vector3};
use wellclear_core::OwnshipState;
use wellclear_core::frame::MissionFrame;
use wellclear_core::planner::{Plan, Target};

use crate::perception::SensingStats;
use crate::run::{ObstacleSummary, RunSummary};
use crate::scenario::{ObstacleConfig, Scenario, ScenarioWarning};

#[derive(Clone, Copy, Debug)]
struct ObstacleStats {
    min_normalized_squared: f64,
    min_distance_squared_m2: f64,
    time_of_min_s: f64,
}

/// Cost, separation minima, maneuvers and arrival, accumulated step by step.
#[derive(Clone, Debug)]
pub(crate) struct RunMetrics {
    obstacles: Vec<ObstacleStats>,
    cost: f64,
    previous_u2: Option<f64>,
    maneuver_steps: u64,
    target_switches: u64,
    previous_target: Option<Option<wellclear_core::assessment::ObstacleId>>,
    first_maneuver_time_s: Option<f64>,
    max_acceleration_squared: f64,
    /// The vehicle flies its commands exactly (the double integrator): the
    /// largest command is the largest acceleration flown.
    flies_commands: bool,
    /// Time of passing the destination in x and the distance to it then.
    pub(crate) arrival: Option<(f64, f64)>,
}

impl RunMetrics {
    pub(crate) fn new(obstacle_count: usize, flies_commands: bool) -> Self {
        Self {
            obstacles: vec![
                ObstacleStats {
                    min_normalized_squared: f64::INFINITY,
                    min_distance_squared_m2: f64::INFINITY,
                    time_of_min_s: 0.0,
                };
                obstacle_count
            ],
            cost: 0.0,
            previous_u2: None,
            maneuver_steps: 0,
            target_switches: 0,
            previous_target: None,
            first_maneuver_time_s: None,
            max_acceleration_squared: 0.0,
            flies_commands,
            arrival: None,
        }
    }

    /// Separation to each obstacle on the true positions: fills
    /// `separation` with `Δᵀ D Δ` and keeps the minima.
    #[inline(always)]
    pub(crate) fn record_separation(
        &mut self,
        time_s: f64,
        mission: Option<&MissionFrame>,
        own: &OwnshipState,
        obstacles: &[ObstacleConfig],
        truth: &[Point3<f64>],
        separation: &mut [f64],
    ) {
        for (i, obstacle) in obstacles.iter().enumerate() {
            // Along the planner's axes, as the planner reads `safety`.
            let relative_position_m = truth[i] - own.position_ned_m;
            let relative_position_m = match mission {
                None => relative_position_m,
                Some(frame) => frame.mission_from_ned_vector(&relative_position_m),
            };
            // Squares here; roots once, at the end.
            let normalized_squared = obstacle
                .safety
                .normalized_distance_squared(&relative_position_m);
            separation[i] = normalized_squared;
            let s = &mut self.obstacles[i];
            s.min_distance_squared_m2 = s
                .min_distance_squared_m2
                .min(relative_position_m.norm_squared());
            if normalized_squared < s.min_normalized_squared {
                s.min_normalized_squared = normalized_squared;
                s.time_of_min_s = time_s;
            }
        }
    }

    /// The command of a step: cost (trapezoidal rule), largest command (the
    /// largest acceleration flown, for a vehicle that flies its commands),
    /// maneuver time and target switches.
    #[inline(always)]
    pub(crate) fn record_command(&mut self, time_s: f64, dt: f64, plan: &Plan) {
        let u2 = plan.acceleration_ned_mps2.norm_squared();
        if let Some(previous) = self.previous_u2 {
            self.cost += 0.5 * (previous + u2) * dt;
        }
        self.previous_u2 = Some(u2);
        if self.flies_commands {
            self.max_acceleration_squared = self.max_acceleration_squared.max(u2);
        }
        let target = match plan.target {
            Target::Destination => None,
            Target::Obstacle { id, .. } => Some(id),
        };
        if self
            .previous_target
            .is_some_and(|previous| previous != target)
        {
            self.target_switches += 1;
        }
        self.previous_target = Some(target);
        if target.is_some() {
            self.maneuver_steps += 1;
            self.first_maneuver_time_s.get_or_insert(time_s);
        }
    }

    /// The acceleration a vehicle that does not fly its commands exactly
    /// flew over a step.
    #[inline(always)]
    pub(crate) fn record_flown(&mut self, acceleration_ned_mps2: &Vector3<f64>) {
        self.max_acceleration_squared = self
            .max_acceleration_squared
            .max(acceleration_ned_mps2.norm_squared());
    }

    /// The summary after `steps` steps, at `time_s`.
    pub(crate) fn summary(
        &self,
        scenario: &Scenario,
        warnings: &[ScenarioWarning],
        steps: u64,
        time_s: f64,
        dt: f64,
        sensing: &[SensingStats],
    ) -> RunSummary {
        let obstacles: Vec<ObstacleSummary> = scenario
            .obstacles
            .iter()
            .zip(&self.obstacles)
            .zip(sensing)
            .map(|((o, s), sensed)| ObstacleSummary {
                id: o.id.clone(),
                min_normalized_separation: s.min_normalized_squared.sqrt(),
                min_distance_m: s.min_distance_squared_m2.sqrt(),
                time_of_min_s: s.time_of_min_s,
                violated: s.min_normalized_squared < 1.0,
                first_detection_time_s: sensed.first_detection_time_s,
                first_track_time_s: sensed.first_track_time_s,
                track_rms_position_error_m: sensed.rms_position_error_m(),
                track_rms_velocity_error_mps: sensed.rms_velocity_error_mps(),
            })
            .collect();
        let min_normalized_separation = obstacles
            .iter()
            .map(|o| o.min_normalized_separation)
            .reduce(f64::min);
        let avoidance = scenario.simulation.avoidance;
        let arrival_error_m = self.arrival.map(|(_, e)| e);
        RunSummary {
            scenario: scenario.name.clone(),
            vehicle: scenario.vehicle.model(),
            avoidance,
            guidance: avoidance.then_some(scenario.planner.law),
            shape: avoidance.then_some(scenario.planner.assessment.shape),
            sensors: scenario.sensing.label(),
            seed: scenario.sensing.seed,
            noise: avoidance && scenario.sensing.is_noisy(),
            steps,
            flight_time_s: self.arrival.map_or(time_s, |(t, _)| t),
            cost: self.cost,
            arrival_error_m,
            reached_destination: arrival_error_m
                .is_some_and(|e| e <= scenario.destination.arrival_tolerance_m),
            min_normalized_separation,
            obstacles,
            maneuvered: self.maneuver_steps > 0,
            first_maneuver_time_s: self.first_maneuver_time_s,
            maneuver_time_s: self.maneuver_steps as f64 * dt,
            target_switches: self.target_switches,
            max_acceleration_mps2: self.max_acceleration_squared.sqrt(),
            warnings: warnings.iter().map(ToString::to_string).collect(),
            incomplete: None,
        }
    }
}
