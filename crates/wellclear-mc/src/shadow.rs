//! The unmitigated run, scored from inside a mitigated one.

use nalgebra::Vector3;
use wellclear_core::ellipsoid::SafetyEllipsoid;
use wellclear_core::frame::{MissionFrame, planner_from_ned_vector};
use wellclear_sim::monitor::WellClearMonitor;
use wellclear_sim::{Scenario, StepObserver};

use crate::config::{McError, config_error};
use crate::outcome::RunOutcome;

/// Scores the unmitigated run from inside a mitigated one. Without
/// avoidance the ownship flies its mission straight: its initial velocity
/// points at the destination, so the guidance commands zero. Its forward
/// motion (along the leg) is the mitigated run's (the forward speed is not
/// controlled, §2.3), so at every step the unmitigated ownship is on the
/// leg at the mitigated run's distance along it, against the same truth —
/// which saves flying it. Exact only for the paper's double integrator in
/// still air ([`crate::McConfig::shadows_unmitigated`]): on a northbound
/// leg bit for bit, on any other to rounding (tested against a full
/// simulation).
pub(crate) struct UnmitigatedShadow {
    monitor: WellClearMonitor,
    safety: SafetyEllipsoid,
    /// The leg's frame, unless it is the world's.
    mission: Option<MissionFrame>,
    min_normalized_squared: f64,
}

impl UnmitigatedShadow {
    /// A shadow of the run of `scenario`'s one intruder. The ownship starts
    /// at the origin (as every encounter's does).
    pub(crate) fn new(scenario: &Scenario) -> Result<Self, McError> {
        let mission = scenario
            .mission_frame()
            .map_err(|e| config_error("mission", e.to_string()))?;
        let safety = scenario
            .obstacles
            .first()
            .map(|o| o.safety)
            .ok_or_else(|| config_error("encounter", "has no intruder"))?;
        Ok(Self {
            monitor: WellClearMonitor::new(1),
            safety,
            mission,
            min_normalized_squared: f64::INFINITY,
        })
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

    /// `vector_ned`'s part along the leg, in NED.
    #[inline]
    fn along_leg(&self, vector_ned: &Vector3<f64>) -> Vector3<f64> {
        match &self.mission {
            None => Vector3::new(vector_ned.x, 0.0, 0.0),
            Some(frame) => frame.leg_direction_ned() * frame.along_leg(vector_ned),
        }
    }
}

impl StepObserver for UnmitigatedShadow {
    // Inlined into the run's loop, as the monitor is: out of line (as LTO
    // left it once the paired runs' loop also called the step) the double
    // integrator's encounter flown north took 6 % more instructions.
    #[inline(always)]
    fn on_step(&mut self, record: &wellclear_sim::StepRecord<'_>) {
        let own = self.along_leg(&record.ownship.position_ned_m.coords);
        let velocity = self.along_leg(&record.ownship.velocity_ned_mps);
        self.monitor.observe(
            record.time_s,
            &own,
            &velocity,
            record.obstacle_positions_ned_m,
            record.obstacle_velocities_ned_mps,
        );
        if let Some(p) = record.obstacle_positions_ned_m.first() {
            // Along the planner's axes, as the simulator measures it.
            let relative = planner_from_ned_vector(self.mission.as_ref(), &(p.coords - own));
            let q = self.safety.normalized_distance_squared(&relative);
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
        use crate::heading::MissionHeading;
        for heading in [MissionHeading::Fixed(0.0), MissionHeading::Uniform] {
            for model in [SourceName::Geometric, SourceName::Model(ModelKind::Fwse)] {
                let config = McConfig {
                    model,
                    heading,
                    ..small()
                };
                assert!(config.shadows_unmitigated());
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
                    let label = format!("{model:?} {heading} {index}");
                    assert_eq!(
                        (direct.violated, direct.maneuvered, direct.reached),
                        (simulated.violated, simulated.maneuvered, simulated.reached),
                        "{label}"
                    );
                    if heading == MissionHeading::Fixed(0.0) {
                        // Bit for bit: the same instants, positions and truth.
                        assert_eq!(direct, simulated, "{label}");
                    } else {
                        // Turned, the simulated run's guidance sees its leg
                        // to rounding (commands of 10⁻¹⁵ m/s²).
                        assert!(e.heading_deg != 0.0);
                        assert!(simulated.cost < 1e-20, "{label}: {}", simulated.cost);
                        let close = |a: f64, b: f64| (a - b).abs() <= 1e-9 * (1.0 + a.abs());
                        assert!(
                            close(direct.min_horizontal_m, simulated.min_horizontal_m),
                            "{label}"
                        );
                        assert!(
                            close(
                                direct.vertical_at_min_horizontal_m,
                                simulated.vertical_at_min_horizontal_m
                            ),
                            "{label}"
                        );
                        assert!(
                            close(
                                direct.min_normalized_separation,
                                simulated.min_normalized_separation
                            ),
                            "{label}"
                        );
                    }
                }
            }
        }
    }

    /// A vehicle with limits, or a wind, flies the unmitigated run (split
    /// off the mitigated one at its first plan that obstacles changed,
    /// `wellclear_sim::paired`):
    /// both runs are the runs flown alone.
    #[test]
    fn limited_vehicles_and_wind_fly_the_unmitigated_run() {
        use wellclear_core::vehicle::{VehicleConfig, VehicleModel};
        let fixed_wing = McConfig {
            vehicle: VehicleConfig::default_of(VehicleModel::FixedWing),
            mission: crate::encounter::Mission {
                speed_mps: 22.0,
                ..small().mission
            },
            ..small()
        };
        assert!(!fixed_wing.shadows_unmitigated());
        let mut windy = small();
        windy.wind.gust_sigma_mps = 1.0;
        assert!(!windy.shadows_unmitigated());
        let by_velocity = McConfig {
            steering: wellclear_core::steering::Steering::Velocity,
            switching: wellclear_core::planner::Switching::Hysteresis,
            arrival: wellclear_core::planner::Arrival::Paced,
            ..fixed_wing.clone()
        };
        for config in [fixed_wing, windy, by_velocity] {
            config.validate().unwrap();
            let source = config.source().unwrap();
            for index in 0..5 {
                let e = Encounters::Generated(&source).get(&config, index).unwrap();
                let outcome = run_encounter(&config, &e).unwrap();
                let alone = |shape| {
                    let scenario = config.scenario(&e, shape).unwrap();
                    score_run(&scenario, &mut wellclear_sim::NullObserver, index).unwrap()
                };
                assert_eq!(outcome.unmitigated, alone(None), "{index}");
                assert_eq!(
                    outcome.mitigated[0].outcome,
                    alone(Some(config.shapes[0])),
                    "{index}"
                );
            }
        }
    }
}
