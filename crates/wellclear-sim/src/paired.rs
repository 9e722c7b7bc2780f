//! A mitigated run and its unmitigated twin, flown together: the safety
//! evaluation's pair (the Monte Carlo's every encounter with a vehicle that
//! cannot be shadowed).
//!
//! Until an obstacle is first a threat to the mitigated run's planner
//! ([`SequentialPlanner::threatened`]), its plans are bit for bit those of
//! no obstacles, so the two runs fly the same steps: the ownship, its
//! vehicle, the wind, the cost and the separations are the same. A threat
//! need not change the plan either: an aiming point the ownship cannot fly
//! to (traffic from behind, under waypoint steering) leaves it steering to
//! the destination as before. So from the first threat on, a copy of the
//! planner without obstacles plans each step beside the mitigated one, and
//! the twin is split off the mitigated run at the first step whose plan
//! differs from that copy's in any bit (or at the run's end, when none
//! does), and flown on from there without avoidance. Its results are the
//! ones of flying it alone, bit for bit (the tests fly both ways), at the
//! cost of only the steps the runs do not share, and of an obstacle-free
//! plan a step between the first threat and the split.

use crate::monitor::WellClearMonitor;
use crate::run::{RunSummary, SimError};
use crate::scenario::{Scenario, SimulationConfig};
use crate::simulation::{Simulation, StepOutcome};
use nalgebra::Vector3;
use wellclear_core::planner::{Plan, SequentialPlanner, Target};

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
    /// first whose plan differs from the plan without obstacles; without
    /// one, the mitigated run's last step (the one that arrived, or the
    /// first past the maximum time).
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
    let destination_ned_m = mitigated.destination.position_ned_m;
    // The planner without obstacles, from the first threat on.
    let mut alone: Option<SequentialPlanner> = None;
    let mut twin = None;
    loop {
        let outcome = simulation.step_then(&mut monitor, |simulation, plan, monitor| {
            if twin.is_some() {
                return;
            }
            if alone.is_none() && simulation.planner().threatened() {
                let mut planner = simulation.planner().clone();
                planner.forget_obstacles();
                alone = Some(planner);
            }
            let Some(planner) = &mut alone else {
                return;
            };
            // Without obstacles the plan always steers to the destination.
            // A failure without them splits too: the twin meets it.
            let shared = plan.target == Target::Destination
                && planner
                    .plan(simulation.ownship(), &destination_ned_m, &[])
                    .is_ok_and(|alone| same_bits(&alone, plan));
            if !shared {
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

/// Whether two plans are the same to the bit: `==` would take −0 for 0,
/// which a vehicle's step need not.
fn same_bits(a: &Plan, b: &Plan) -> bool {
    let same = |x: &Vector3<f64>, y: &Vector3<f64>| {
        x.iter()
            .zip(y.iter())
            .all(|(p, q)| p.to_bits() == q.to_bits())
    };
    a.target == b.target
        && a.time_to_go_s.to_bits() == b.time_to_go_s.to_bits()
        && same(&a.acceleration_ned_mps2, &b.acceleration_ned_mps2)
        && same(
            &a.waypoint.position_ned_m.coords,
            &b.waypoint.position_ned_m.coords,
        )
        && same(&a.waypoint.velocity_ned_mps, &b.waypoint.velocity_ned_mps)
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

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Point3;
    use wellclear_core::Waypoint;

    #[test]
    fn plans_are_the_same_only_to_the_bit() {
        let plan = Plan {
            acceleration_ned_mps2: Vector3::new(0.0, 0.5, -1.0),
            target: Target::Destination,
            waypoint: Waypoint::fixed(Point3::new(4400.0, 0.0, -60.0)),
            time_to_go_s: 200.0,
        };
        assert!(same_bits(&plan, &plan));
        let mut signed = plan;
        signed.acceleration_ned_mps2.x = -0.0;
        assert_eq!(signed, plan);
        assert!(!same_bits(&signed, &plan));
        let mut later = plan;
        later.time_to_go_s = f64::from_bits(200.0_f64.to_bits() + 1);
        assert!(!same_bits(&later, &plan));
        let mut moved = plan;
        moved.waypoint.velocity_ned_mps.z = 1e-300;
        assert!(!same_bits(&moved, &plan));
        let mut elsewhere = plan;
        elsewhere.waypoint.position_ned_m.y = -0.0;
        assert!(!same_bits(&elsewhere, &plan));
        let mut avoiding = plan;
        avoiding.target = Target::Obstacle {
            id: wellclear_core::assessment::ObstacleId(3),
            kind: wellclear_core::assessment::ThreatKind::HeadOn,
        };
        assert!(!same_bits(&avoiding, &plan));
    }
}
