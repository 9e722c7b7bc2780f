//! When each sensor measures: the simulation steps at which its
//! measurements fall due.

/// Decides at which simulation steps a measurement is taken: measurement `k`
/// is due at `k / sensor_rate` and taken at the first step at or after it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MeasurementSchedule {
    simulation_rate_hz: f64,
    sensor_rate_hz: f64,
    next: u64,
}

impl MeasurementSchedule {
    /// A schedule; the first measurement is due at t = 0.
    pub fn new(simulation_rate_hz: f64, sensor_rate_hz: f64) -> Self {
        Self {
            simulation_rate_hz,
            sensor_rate_hz,
            next: 0,
        }
    }

    /// Whether a measurement is due at simulation step `step`; advances the
    /// schedule when it is.
    pub fn is_due(&mut self, step: u64) -> bool {
        // step / f_sim >= k / f_sensor, with a tolerance of 1e-9 of a step.
        let due = step as f64 * self.sensor_rate_hz + 1e-9 * self.sensor_rate_hz
            >= self.next as f64 * self.simulation_rate_hz;
        if due {
            // Skip measurements that fell entirely inside one step.
            while (self.next as f64) * self.simulation_rate_hz
                <= step as f64 * self.sensor_rate_hz + 1e-9 * self.sensor_rate_hz
            {
                self.next += 1;
            }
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

    #[test]
    fn non_integer_ratio_keeps_the_average_rate() {
        let mut schedule = MeasurementSchedule::new(75.0, 10.0);
        let count = (0..7500).filter(|s| schedule.is_due(*s)).count();
        assert_eq!(count, 1000);
    }
}
