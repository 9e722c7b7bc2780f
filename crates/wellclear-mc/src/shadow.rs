//! The unmitigated run, scored from inside a mitigated one.

use nalgebra::Vector3;
use wellclear_core::ellipsoid::SafetyEllipsoid;
use wellclear_sim::StepObserver;
use wellclear_sim::monitor::WellClearMonitor;

use crate::outcome::RunOutcome;

/// Scores the unmitigated run from inside a mitigated one. Without
/// avoidance the ownship flies its mission straight: its initial velocity
/// points at the destination, so the guidance commands exactly zero. Its
/// forward motion is the mitigated run's (the forward speed is not
/// controlled, §2.3), so at every step the unmitigated ownship is at
/// `(x, 0, 0)` with the mitigated run's `x`, bit for bit, against the same
/// truth — which saves flying it (tested against a full simulation).
pub(crate) struct UnmitigatedShadow {
    monitor: WellClearMonitor,
    safety: SafetyEllipsoid,
    min_normalized_squared: f64,
}

impl UnmitigatedShadow {
    /// A shadow of the run of one intruder with safe distances `safety`.
    pub(crate) fn new(safety: SafetyEllipsoid) -> Self {
        Self {
            monitor: WellClearMonitor::new(1),
            safety,
            min_normalized_squared: f64::INFINITY,
        }
    }

    /// The unmitigated run's score: no cost, no maneuver, and the
    /// destination reached (its straight path ends there).
    pub(crate) fn outcome(&self) -> RunOutcome {
        let m = self.monitor.metrics()[0];
        RunOutcome {
            violated: m.violated,
            min_horizontal_m: m.min_horizontal_m,
            vertical_at_min_horizontal_m: m.vertical_at_min_horizontal_m,
            min_normalized_separation: self.min_normalized_squared.sqrt(),
            cost: 0.0,
            maneuvered: false,
            first_maneuver_s: None,
            reached: true,
        }
    }
}

impl StepObserver for UnmitigatedShadow {
    fn on_step(&mut self, record: &wellclear_sim::StepRecord<'_>) {
        let own = Vector3::new(record.ownship.position_ned_m.x, 0.0, 0.0);
        let velocity = Vector3::new(record.ownship.velocity_ned_mps.x, 0.0, 0.0);
        self.monitor.observe(
            record.time_s,
            &own,
            &velocity,
            record.obstacle_positions_ned_m,
            record.obstacle_velocities_ned_mps,
        );
        if let Some(p) = record.obstacle_positions_ned_m.first() {
            let q = self.safety.normalized_distance_squared(&(p.coords - own));
            self.min_normalized_squared = self.min_normalized_squared.min(q);
        }
    }
}

#[cfg(test)]
mod tests {
    use crate::config::McConfig;
    use crate::config::small;
    use crate::model::ModelKind;
    use crate::runner::Encounters;
    use crate::score::{run_encounter, score_run};
    use crate::source::SourceName;

    #[test]
    fn the_shadowed_unmitigated_run_equals_the_simulated_one() {
        for model in [SourceName::Geometric, SourceName::Model(ModelKind::Fwse)] {
            let config = McConfig { model, ..small() };
            let source = config.source().unwrap();
            for index in 0..25 {
                let e = Encounters::Generated(&source).get(&config, index).unwrap();
                let direct = run_encounter(&config, &e).unwrap().unmitigated;
                let simulated = score_run(
                    &config.scenario(&e, None).unwrap(),
                    &mut wellclear_sim::NullObserver,
                    index,
                )
                .unwrap();
                assert_eq!(
                    (direct.violated, direct.maneuvered, direct.reached),
                    (simulated.violated, simulated.maneuvered, simulated.reached),
                    "{model:?} {index}"
                );
                assert_eq!(direct.cost, simulated.cost);
                // Bit for bit: the same instants, positions and truth.
                assert_eq!(direct, simulated, "{model:?} {index}");
            }
        }
    }
}
