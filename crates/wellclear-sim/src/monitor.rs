//! Well-clear and NMAC monitoring of a run: at every step, the true relative
//! state of each obstacle is tested against the volume of every standard
//! (`wellclear_core::volume`: NMAC, ASTM F3442, DO-365), and the horizontal
//! and vertical miss distances are tracked.

use nalgebra::{Point3, Vector3};
use serde::{Deserialize, Serialize};
use wellclear_core::Named;
use wellclear_core::volume::{PerStandard, RelativeState, Standard, test_violation};

use crate::run::{StepObserver, StepRecord};

/// What happened between the ownship and one obstacle over a run.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct SeparationMetrics {
    /// Whether each standard's volume was entered (for NMAC: a near mid-air
    /// collision occurred; for the well-clear standards: well clear was
    /// lost).
    pub violated: PerStandard<bool>,
    /// First time each standard's volume was entered, s.
    pub first_violation_s: PerStandard<Option<f64>>,
    /// Smallest horizontal distance over the run (horizontal miss
    /// distance), m.
    pub min_horizontal_m: f64,
    /// Vertical distance at the time of the smallest horizontal distance
    /// (vertical miss distance), m.
    pub vertical_at_min_horizontal_m: f64,
}

impl Default for SeparationMetrics {
    fn default() -> Self {
        Self {
            violated: PerStandard::default(),
            first_violation_s: PerStandard::default(),
            min_horizontal_m: f64::INFINITY,
            vertical_at_min_horizontal_m: f64::INFINITY,
        }
    }
}

/// The standards, largest volume first (`Standard::ALL` reversed).
const LARGEST_FIRST: [Standard; STANDARDS] = {
    let mut order = [Standard::Nmac; STANDARDS];
    let mut i = 0;
    while i < STANDARDS {
        order[i] = <Standard as Named>::ALL[STANDARDS - 1 - i];
        i += 1;
    }
    order
};
const STANDARDS: usize = <Standard as Named>::ALL.len();
const _: () = assert!(STANDARDS <= 8, "the monitor tests 8 standards: add slots");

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
            // Largest volume first, so that a volume inside another (NMAC in
            // the F3442 cylinder) is tested after it in the same step, and
            // only while the outer one is violated. One call per slot, each
            // with a constant standard, so each test compiles to its
            // volume's constants: a `for` loop over the list was compiled
            // into generic code that evaluated every volume's test
            // speculatively, even of volumes already violated (17 % more
            // instructions per call, cachegrind). Slots past the last
            // standard compile to nothing.
            macro_rules! each_standard {
                ($($slot:literal)*) => {$(
                    if let Some(&standard) = LARGEST_FIRST.get($slot) {
                        observe_standard(m, standard, &relative, time_s);
                    }
                )*};
            }
            each_standard!(0 1 2 3 4 5 6 7);
        }
    }
}

/// Tests one standard's volume, unless it is already violated or lies
/// inside a volume not yet violated ([`Standard::inside`]).
#[inline(always)]
fn observe_standard(
    m: &mut SeparationMetrics,
    standard: Standard,
    relative: &RelativeState,
    time_s: f64,
) {
    if !m.violated[standard]
        && standard.inside().is_none_or(|outer| m.violated[outer])
        && test_violation(&standard.volume(), relative)
    {
        m.violated[standard] = true;
        m.first_violation_s[standard] = Some(time_s);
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
