//! Recording a run step by step, for CSV output and plots.

use nalgebra::{Point3, Vector3};
use wellclear_core::planner::Target;

use crate::perception::ObstacleView;
use crate::run::{StepObserver, StepRecord};

/// One recorded step.
#[derive(Clone, Debug, PartialEq)]
pub struct TrajectoryRow {
    /// Time, s.
    pub time_s: f64,
    /// Ownship position, NED, m.
    pub position_ned_m: Point3<f64>,
    /// Ownship velocity, NED, m/s.
    pub velocity_ned_mps: Vector3<f64>,
    /// Commanded acceleration, NED, m/s².
    pub command_ned_mps2: Vector3<f64>,
    /// What the guidance steered to.
    pub target: Target,
    /// The scenario's index of the obstacle steered around, if any.
    pub target_obstacle: Option<usize>,
    /// The current waypoint, NED, m.
    pub waypoint_ned_m: Point3<f64>,
    /// Time to go to the waypoint, s.
    pub time_to_go_s: f64,
    /// True obstacle positions, NED, m.
    pub obstacle_positions_ned_m: Vec<Point3<f64>>,
    /// Normalized separation to each obstacle.
    pub normalized_separation: Vec<f64>,
    /// What the ownship believed of each obstacle (`None`: not tracked).
    pub views: Vec<Option<ObstacleView>>,
}

/// A [`StepObserver`] that keeps every step, or every `stride`-th.
#[derive(Clone, Debug, Default)]
pub struct TrajectoryRecorder {
    stride: u64,
    /// The recorded steps.
    pub rows: Vec<TrajectoryRow>,
}

impl TrajectoryRecorder {
    /// Records every step.
    pub fn new() -> Self {
        Self::with_stride(1)
    }

    /// Records steps `0, stride, 2·stride, …` (`stride` ≥ 1).
    pub fn with_stride(stride: u64) -> Self {
        Self {
            stride: stride.max(1),
            rows: Vec::new(),
        }
    }
}

impl StepObserver for TrajectoryRecorder {
    fn on_step(&mut self, record: &StepRecord<'_>) {
        if !record.step.is_multiple_of(self.stride) {
            return;
        }
        self.rows.push(TrajectoryRow {
            time_s: record.time_s,
            position_ned_m: record.ownship.position_ned_m,
            velocity_ned_mps: record.ownship.velocity_ned_mps,
            command_ned_mps2: record.plan.acceleration_ned_mps2,
            target: record.plan.target,
            target_obstacle: record.target_obstacle,
            waypoint_ned_m: record.plan.waypoint.position_ned_m,
            time_to_go_s: record.plan.time_to_go_s,
            obstacle_positions_ned_m: record.obstacle_positions_ned_m.to_vec(),
            normalized_separation: record
                .normalized_separation_squared
                .iter()
                .map(|q| q.sqrt())
                .collect(),
            views: record.views.to_vec(),
        });
    }
}
