//! Well-clear and NMAC monitoring of a run: at every step, the true relative
//! state of each obstacle is tested against the NMAC, ASTM F3442 and DO-365
//! volumes (`wellclear_core::volume`), and the horizontal and vertical
//! miss distances are tracked.

use nalgebra::{Point3, Vector3};
use serde::{Deserialize, Serialize};
use wellclear_core::volume::{RelativeState, Standard, Volume, test_violation};

use crate::run::{StepObserver, StepRecord};

/// What happened between the ownship and one obstacle over a run.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct SeparationMetrics {
    /// A near mid-air collision occurred (500 ft / 100 ft).
    pub nmac: bool,
    /// ASTM F3442 well clear was lost (2000 ft / 250 ft).
    pub lowc_f3442: bool,
    /// DO-365 DWC was lost (Phase I, modified tau).
    pub lowc_do365: bool,
    /// First time F3442 well clear was lost, s.
    pub first_lowc_f3442_s: Option<f64>,
    /// Smallest horizontal distance over the run (horizontal miss
    /// distance), m.
    pub min_horizontal_m: f64,
    /// Vertical distance at the time of the smallest horizontal distance
    /// (vertical miss distance), m.
    pub vertical_at_min_horizontal_m: f64,
}

impl SeparationMetrics {
    /// Whether the given standard's volume was violated.
    pub fn violated(&self, standard: Standard) -> bool {
        match standard {
            Standard::Nmac => self.nmac,
            Standard::AstmF3442 => self.lowc_f3442,
            Standard::Do365 => self.lowc_do365,
        }
    }
}

impl Default for SeparationMetrics {
    fn default() -> Self {
        Self {
            nmac: false,
            lowc_f3442: false,
            lowc_do365: false,
            first_lowc_f3442_s: None,
            min_horizontal_m: f64::INFINITY,
            vertical_at_min_horizontal_m: f64::INFINITY,
        }
    }
}

const NMAC: Volume = Volume::Cylinder(wellclear_core::volume::Cylinder::NMAC);
const F3442: Volume = Volume::Cylinder(wellclear_core::volume::Cylinder::ASTM_F3442);
const DO365: Volume = Volume::Do365(wellclear_core::volume::Do365Thresholds::PHASE_1);

/// A [`StepObserver`] that keeps [`SeparationMetrics`] per obstacle.
#[derive(Clone, Debug, Default)]
pub struct WellClearMonitor {
    metrics: Vec<SeparationMetrics>,
    /// Squared minimum horizontal distances: no root per step.
    min_horizontal_squared_m2: Vec<f64>,
}

impl WellClearMonitor {
    /// A monitor for a scenario with `obstacles` obstacles.
    pub fn new(obstacles: usize) -> Self {
        Self {
            metrics: vec![SeparationMetrics::default(); obstacles],
            min_horizontal_squared_m2: vec![f64::INFINITY; obstacles],
        }
    }

    /// The metrics so far, one per obstacle.
    pub fn metrics(&self) -> Vec<SeparationMetrics> {
        self.metrics
            .iter()
            .zip(&self.min_horizontal_squared_m2)
            .map(|(m, h2)| SeparationMetrics {
                min_horizontal_m: h2.sqrt(),
                ..*m
            })
            .collect()
    }
}

impl WellClearMonitor {
    /// Scores one instant: the ownship's state and each obstacle's true
    /// state (same order as the metrics).
    #[inline(always)]
    pub fn observe(
        &mut self,
        time_s: f64,
        ownship_position_ned_m: &Vector3<f64>,
        ownship_velocity_ned_mps: &Vector3<f64>,
        obstacle_positions_ned_m: &[Point3<f64>],
        obstacle_velocities_ned_mps: &[Vector3<f64>],
    ) {
        for (((m, min_h2), p), v) in self
            .metrics
            .iter_mut()
            .zip(&mut self.min_horizontal_squared_m2)
            .zip(obstacle_positions_ned_m)
            .zip(obstacle_velocities_ned_mps)
        {
            let relative = RelativeState::between(
                ownship_position_ned_m,
                ownship_velocity_ned_mps,
                &p.coords,
                v,
            );
            let s = &relative.position_ned_m;
            let horizontal_squared = s.x * s.x + s.y * s.y;
            if horizontal_squared < *min_h2 {
                *min_h2 = horizontal_squared;
                m.vertical_at_min_horizontal_m = s.z.abs();
            }
            if !m.lowc_do365 && test_violation(&DO365, &relative) {
                m.lowc_do365 = true;
            }
            if !m.lowc_f3442 && test_violation(&F3442, &relative) {
                m.lowc_f3442 = true;
                m.first_lowc_f3442_s = Some(time_s);
            }
            // An NMAC is inside the F3442 cylinder: only test it there.
            if m.lowc_f3442 && !m.nmac && test_violation(&NMAC, &relative) {
                m.nmac = true;
            }
        }
    }
}

impl StepObserver for WellClearMonitor {
    #[inline(always)]
    fn on_step(&mut self, record: &StepRecord<'_>) {
        self.observe(
            record.time_s,
            &record.ownship.position_ned_m.coords,
            &record.ownship.velocity_ned_mps,
            record.obstacle_positions_ned_m,
            record.obstacle_velocities_ned_mps,
        );
    }
}
