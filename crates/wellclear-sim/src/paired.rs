//! A mitigated run and its unmitigated twin, flown together: the safety
//! evaluation's pair (the Monte Carlo's every encounter with a vehicle that
//! cannot be shadowed).
//!
//! Until an obstacle is first a threat to the mitigated run's planner
//! ([`SequentialPlanner::threatened`](wellclear_core::planner::SequentialPlanner::threatened)),
//! its plans are bit for bit those of no obstacles, so the two runs fly the
//! same steps: the ownship, its vehicle, the wind, the cost and the
//! separations are the same. The twin is therefore not flown from the
//! start but split off the mitigated run at the step of that first threat
//! (or at its end, when there never is one), and flown on from there
//! without avoidance. Its results are the ones of flying it alone, bit for
//! bit (the tests fly both ways), at the cost of only the steps the runs do
//! not share.

use crate::monitor::WellClearMonitor;
use crate::run::{RunSummary, SimError};
use crate::scenario::{Scenario, SimulationConfig};
use crate::simulation::{Simulation, StepOutcome};

/// One run of a pair: its summary and its well-clear monitor.
#[derive(Clone, Debug)]
pub struct MonitoredRun {
    /// What [`crate::run()`] returns.
    pub summary: RunSummary,
    /// The well-clear and NMAC monitor, fed every step.
    pub monitor: WellClearMonitor,
}

/// The two runs of [`run_paired`].
#[derive(Clone, Debug)]
pub struct PairedRuns {
    /// The run with avoidance.
    pub mitigated: MonitoredRun,
    /// The run without.
    pub unmitigated: MonitoredRun,
    /// The time of the step the unmitigated run was split off at, s: the
    /// first threat's; without one, the mitigated run's last step (the one
    /// that arrived, or the first past the maximum time).
    pub split_time_s: f64,
}

/// Flies `mitigated` and `unmitigated`, which must be the same scenario but
/// for its name and description, the avoided shape, and avoidance on in
/// one and off in the other: the results of [`crate::run()`] on each with a
/// [`WellClearMonitor`], for less work (see the module's documentation).
///
/// # Errors
/// The scenarios are not such a pair ([`SimError::NotPaired`]), either is
/// invalid, or a run fails (the mitigated run's error first).
pub fn run_paired(mitigated: &Scenario, unmitigated: &Scenario) -> Result<PairedRuns, SimError> {
    // Validated first: a NaN is the scenario's error, not a mismatch.
    let mut simulation = Simulation::try_new(mitigated)?;
    check_pair(mitigated, unmitigated)?;
    let mut monitor = WellClearMonitor::new(mitigated.obstacles.len());
    let mut twin = None;
    loop {
        let outcome = simulation.step_then(&mut monitor, |simulation, monitor| {
            if twin.is_none() && simulation.planner().threatened() {
                twin = Some(
                    simulation
                        .unmitigated_twin(unmitigated)
                        .map(|t| (t, monitor.clone())),
                );
            }
        })?;
        if outcome != StepOutcome::Continue {
            break;
        }
    }
    let (mut twin, mut twin_monitor) = match twin {
        Some(twin) => twin?,
        None => (simulation.unmitigated_twin(unmitigated)?, monitor.clone()),
    };
    let split_time_s = twin.time_s();
    while twin.step(&mut twin_monitor)? == StepOutcome::Continue {}
    Ok(PairedRuns {
        mitigated: MonitoredRun {
            summary: simulation.summary(),
            monitor,
        },
        unmitigated: MonitoredRun {
            summary: twin.summary(),
            monitor: twin_monitor,
        },
        split_time_s,
    })
}

/// Whether `unmitigated` is `mitigated` without avoidance. Every field is
/// named, so that a new one must be placed here.
fn check_pair(mitigated: &Scenario, unmitigated: &Scenario) -> Result<(), SimError> {
    let Scenario {
        name: _,
        description: _,
        planner,
        simulation:
            SimulationConfig {
                rate_hz,
                max_time_s,
                avoidance,
            },
        sensing,
        ownship,
        vehicle,
        wind,
        destination,
        obstacles,
    } = unmitigated;
    let mut planner_with_shape = *planner;
    planner_with_shape.assessment.shape = mitigated.planner.assessment.shape;
    let differing = [
        (
            !mitigated.simulation.avoidance,
            "the mitigated run does not avoid",
        ),
        (*avoidance, "the unmitigated run avoids"),
        (planner_with_shape != mitigated.planner, "planner differs"),
        (
            *rate_hz != mitigated.simulation.rate_hz,
            "simulation.rate_hz differs",
        ),
        (
            *max_time_s != mitigated.simulation.max_time_s,
            "simulation.max_time_s differs",
        ),
        (*sensing != mitigated.sensing, "sensing differs"),
        (*ownship != mitigated.ownship, "ownship differs"),
        (*vehicle != mitigated.vehicle, "vehicle differs"),
        (*wind != mitigated.wind, "wind differs"),
        (*destination != mitigated.destination, "destination differs"),
        (*obstacles != mitigated.obstacles, "obstacles differ"),
    ];
    match differing.iter().find(|(differs, _)| *differs) {
        Some((_, field)) => Err(SimError::NotPaired(field)),
        None => Ok(()),
    }
}
