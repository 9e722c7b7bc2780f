//! Whether a run's motion is physically plausible.
//!
//! The simulated ownship is the paper's double integrator: it obeys any
//! command, so a badly posed scenario (a wall a millimetre thick and 2000 km
//! wide, a destination inside an ellipsoid, a tiny time-to-go floor) can
//! send it 1000 km sideways at 25 km/s and still "reach the destination".
//! [`PlausibilityCheck`] watches a run and names what no aircraft could fly:
//! commands beyond [`MAX_PLAUSIBLE_ACCELERATION_MPS2`] and a lateral speed
//! above the forward speed. These are warnings, not limits: real limits come
//! with vehicle dynamics (a later layer), and the run itself is unchanged.
//!
//! There is no bound on how far the path strays from the straight line to
//! the destination: the path without obstacles is not that line (SPN turns
//! an initial lateral velocity towards the destination over the whole
//! flight: with S's 0.5 m/s and a destination 9900 km ahead it strays 240 km
//! on commands below 4 m/s²), so such a bound fires on sound runs, and the
//! absurd ones are caught by their commands and speeds.

use crate::run::{RunSummary, StepObserver, StepRecord};
use crate::scenario::Scenario;
use wellclear_core::frame::{MissionFrame, planner_from_ned_vector};

/// Standard gravity, m/s².
pub const STANDARD_GRAVITY_MPS2: f64 = 9.806_65;

/// Largest plausible commanded acceleration, m/s² (5 g): above the peaks of
/// the paper's scenarios under the paper's sensor noise (at most 32 m/s²,
/// 3.3 g, over SPN and SOR, noise seeds 1–20 of S, D, H and A), and beyond
/// what small UAVs fly.
pub const MAX_PLAUSIBLE_ACCELERATION_MPS2: f64 = 5.0 * STANDARD_GRAVITY_MPS2;

/// The largest value of a quantity over a run, and when.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
struct Peak {
    value: f64,
    time_s: f64,
}

impl Peak {
    fn update(&mut self, value: f64, time_s: f64) {
        if value > self.value {
            *self = Self { value, time_s };
        }
    }
}

/// A [`StepObserver`] that records the peaks of a run's command and
/// lateral speed, and turns those beyond plausible bounds into warnings.
///
/// ```
/// use wellclear_sim::plausibility::PlausibilityCheck;
/// # use nalgebra::{Point3, Vector3};
/// # use wellclear_sim::scenario::*;
/// # let scenario = wellclear_sim::Scenario {
/// #     name: "x".into(), description: String::new(), planner: Default::default(),
/// #     simulation: SimulationConfig::default(), sensing: SensingConfig::default(),
/// #     ownship: wellclear_core::OwnshipState::new(Point3::origin(), Vector3::new(32.0, 0.0, 0.0)),
/// #     vehicle: wellclear_core::vehicle::VehicleConfig::DoubleIntegrator,
/// #     wind: Default::default(),
/// #     destination: DestinationConfig::at(Point3::new(3200.0, 0.0, 0.0)), obstacles: vec![],
/// # };
/// let mut check = PlausibilityCheck::new(&scenario);
/// wellclear_sim::run(&scenario, &mut check).unwrap();
/// assert!(check.warnings().is_empty()); // a straight flight
/// ```
#[derive(Clone, Debug)]
pub struct PlausibilityCheck {
    /// The planner's frame, in which forward and lateral are read.
    mission: Option<MissionFrame>,
    forward_speed_mps: f64,
    acceleration: Peak,
    lateral_speed: Peak,
}

impl PlausibilityCheck {
    /// A check of a run of `scenario`.
    pub fn new(scenario: &Scenario) -> Self {
        Self {
            mission: scenario.mission_frame().ok().flatten(),
            forward_speed_mps: scenario
                .planner_from_ned_vector(&scenario.ownship.velocity_ned_mps)
                .x,
            acceleration: Peak::default(),
            lateral_speed: Peak::default(),
        }
    }

    /// One line per bound the run left, with the peak and its time.
    pub fn warnings(&self) -> Vec<String> {
        let mut warnings = Vec::new();
        let a = self.acceleration;
        if a.value > MAX_PLAUSIBLE_ACCELERATION_MPS2 {
            warnings.push(format!(
                "implausible motion: the command reaches {:.1} m/s² ({:.1} g) at t = {:.2} s, beyond {:.0} g (the simulated vehicle has no acceleration limit yet)",
                a.value,
                a.value / STANDARD_GRAVITY_MPS2,
                a.time_s,
                MAX_PLAUSIBLE_ACCELERATION_MPS2 / STANDARD_GRAVITY_MPS2
            ));
        }
        let v = self.lateral_speed;
        if v.value > self.forward_speed_mps {
            warnings.push(format!(
                "implausible motion: the lateral speed reaches {:.1} m/s at t = {:.2} s, above the forward speed of {:.1} m/s",
                v.value, v.time_s, self.forward_speed_mps
            ));
        }
        warnings
    }

    /// Appends [`Self::warnings`] to the summary's warnings.
    pub fn add_warnings_to(&self, summary: &mut RunSummary) {
        summary.warnings.extend(self.warnings());
    }
}

impl StepObserver for PlausibilityCheck {
    fn on_step(&mut self, record: &StepRecord<'_>) {
        let t = record.time_s;
        let own = record.ownship;
        self.acceleration
            .update(record.plan.acceleration_ned_mps2.norm(), t);
        let v = planner_from_ned_vector(self.mission.as_ref(), &own.velocity_ned_mps);
        self.lateral_speed.update(v.y.hypot(v.z), t);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::run::{NullObserver, run};
    use crate::scenario::tests::scenario;
    use nalgebra::Vector3;
    use wellclear_core::ellipsoid::SafetyEllipsoid;

    #[test]
    fn a_paper_like_run_is_plausible() {
        let s = scenario();
        let mut check = PlausibilityCheck::new(&s);
        run(&s, &mut check).unwrap();
        assert_eq!(check.warnings(), Vec::<String>::new());
    }

    /// Issue 7, finding 12: a thin wall sent the ownship 1010 km sideways at
    /// ~25 km/s (|u| 18 932 m/s²) without a word.
    #[test]
    fn a_thin_wall_is_implausible() {
        let mut s = scenario();
        s.obstacles[0].safety = SafetyEllipsoid::try_new(Vector3::new(1e-3, 1e6, 1e6)).unwrap();
        let mut check = PlausibilityCheck::new(&s);
        let mut summary = run(&s, &mut check).unwrap();
        let warnings = check.warnings();
        assert!(
            warnings
                .iter()
                .any(|w| w.contains("the command reaches") && w.contains("beyond 5 g")),
            "{warnings:?}"
        );
        assert!(
            warnings
                .iter()
                .any(|w| w.contains("above the forward speed of 32.0 m/s")),
            "{warnings:?}"
        );
        check.add_warnings_to(&mut summary);
        assert_eq!(summary.warnings, warnings);
        // The run itself is the same with or without the check.
        let plain = run(&s, &mut NullObserver).unwrap();
        assert_eq!(plain.cost, summary.cost);
    }
}
