//! When each sensor measures: the simulation steps at which its
//! measurements fall due.

/// Decides at which simulation steps a measurement is taken: measurement `k`
/// is due at `k / sensor_rate` and taken at the first step at or after it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MeasurementSchedule {
    simulation_rate_hz: f64,
    sensor_rate_hz: f64,
    next: u64,
    /// `1e-9 · sensor_rate_hz` and `next · simulation_rate_hz`, the
    /// constant parts of the test made at every step (the same values
    /// computed once).
    tolerance: f64,
    next_threshold: f64,
}

impl MeasurementSchedule {
    /// A schedule; the first measurement is due at t = 0.
    pub fn new(simulation_rate_hz: f64, sensor_rate_hz: f64) -> Self {
        Self {
            simulation_rate_hz,
            sensor_rate_hz,
            next: 0,
            tolerance: 1e-9 * sensor_rate_hz,
            next_threshold: 0.0 * simulation_rate_hz,
        }
    }

    /// Whether a measurement is due at simulation step `step`; advances the
    /// schedule when it is.
    pub fn is_due(&mut self, step: u64) -> bool {
        // step / f_sim >= k / f_sensor, with a tolerance of 1e-9 of a step.
        let threshold = step as f64 * self.sensor_rate_hz + self.tolerance;
        let due = threshold >= self.next_threshold;
        if due {
            // Skip measurements that fell entirely inside one step.
            while (self.next as f64) * self.simulation_rate_hz <= threshold {
                self.next += 1;
            }
            self.next_threshold = self.next as f64 * self.simulation_rate_hz;
        }
        due
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paper_rates_measure_every_fifth_step() {
        let mut schedule = MeasurementSchedule::new(75.0, 15.0);
        let due: Vec<u64> = (0..21).filter(|s| schedule.is_due(*s)).collect();
        assert_eq!(due, vec![0, 5, 10, 15, 20]);
    }

    /// The schedule's condition written out, evaluated at every step.
    fn due_steps_by_condition(
        simulation_rate_hz: f64,
        sensor_rate_hz: f64,
        steps: u64,
    ) -> Vec<u64> {
        let mut next = 0u64;
        let mut due = Vec::new();
        for step in 0..steps {
            if step as f64 * sensor_rate_hz + 1e-9 * sensor_rate_hz
                >= next as f64 * simulation_rate_hz
            {
                while (next as f64) * simulation_rate_hz
                    <= step as f64 * sensor_rate_hz + 1e-9 * sensor_rate_hz
                {
                    next += 1;
                }
                due.push(step);
            }
        }
        due
    }

    proptest::proptest! {
        /// The values kept between steps give exactly the steps of the
        /// condition, sensor rates above and below the simulation's
        /// included.
        #[test]
        fn due_steps_are_those_of_the_condition(
            simulation_rate_hz in proptest::prop_oneof![
                proptest::strategy::Just(75.0),
                1.0f64..200.0
            ],
            sensor_rate_hz in proptest::prop_oneof![
                proptest::sample::select(vec![1.0, 5.0, 10.0, 15.0, 30.0, 75.0, 150.0]),
                0.01f64..300.0
            ],
        ) {
            let steps = 3000;
            let mut schedule = MeasurementSchedule::new(simulation_rate_hz, sensor_rate_hz);
            let due: Vec<u64> = (0..steps).filter(|s| schedule.is_due(*s)).collect();
            proptest::prop_assert_eq!(
                due,
                due_steps_by_condition(simulation_rate_hz, sensor_rate_hz, steps)
            );
        }
    }

    #[test]
    fn non_integer_ratio_keeps_the_average_rate() {
        let mut schedule = MeasurementSchedule::new(75.0, 10.0);
        let count = (0..7500).filter(|s| schedule.is_due(*s)).count();
        assert_eq!(count, 1000);
    }
}
