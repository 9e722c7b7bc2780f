//! Scoring the runs of one encounter: the unmitigated run (shadowed) and one
//! mitigated run per shape.

use wellclear_sim::monitor::WellClearMonitor;
use wellclear_sim::paired::run_paired;
use wellclear_sim::{RunSummary, Scenario, StepObserver, run};

use crate::config::{McConfig, McError, config_error};
use crate::encounter::Encounter;
use crate::outcome::{EncounterOutcome, MitigatedRun, RunOutcome};
use crate::shadow::UnmitigatedShadow;

/// Runs one scenario with a well-clear monitor (and any extra observer).
pub fn score_run<O: StepObserver>(
    scenario: &Scenario,
    extra: &mut O,
    index: u64,
) -> Result<RunOutcome, McError> {
    let mut observers = (WellClearMonitor::new(scenario.obstacles.len()), extra);
    let summary = run(scenario, &mut observers).map_err(|source| McError::Sim { index, source })?;
    Ok(outcome_of(&summary, &observers.0))
}

/// The outcome of a run: its summary and what its monitor saw of the
/// (first and only) intruder.
fn outcome_of(summary: &RunSummary, monitor: &WellClearMonitor) -> RunOutcome {
    let m = monitor.metrics().first().copied().unwrap_or_default();
    RunOutcome {
        violated: m.violated,
        min_horizontal_m: m.min_horizontal_m,
        vertical_at_min_horizontal_m: m.vertical_at_min_horizontal_m,
        min_normalized_separation: summary.min_normalized_separation.unwrap_or(f64::INFINITY),
        cost: summary.cost,
        maneuvered: summary.maneuvered,
        first_maneuver_s: summary.first_maneuver_time_s,
        reached: summary.reached_destination,
    }
}

/// Flies `encounter` unmitigated and then mitigated with each shape; truth
/// and sensor noise are the same in every run.
pub fn run_encounter(
    config: &McConfig,
    encounter: &Encounter,
) -> Result<EncounterOutcome, McError> {
    let Some((&primary, others)) = config.shapes.split_first() else {
        return Err(config_error("shapes", "needs at least one shape"));
    };
    let first = config.scenario(encounter, Some(primary))?;
    let (primary_outcome, unmitigated) = if config.shadows_unmitigated() {
        let mut shadow = UnmitigatedShadow::new(&first)?;
        let outcome = score_run(&first, &mut shadow, encounter.index)?;
        (outcome, shadow.outcome())
    } else {
        // A vehicle with limits, or a wind: the unmitigated run is flown,
        // from the mitigated run's first plan that obstacles changed on.
        let unmitigated = config.scenario(encounter, None)?;
        let pair = run_paired(&first, &unmitigated).map_err(|source| McError::Sim {
            index: encounter.index,
            source,
        })?;
        let (mitigated, unmitigated) = (&pair.mitigated, &pair.unmitigated);
        (
            outcome_of(&mitigated.summary, &mitigated.monitor),
            outcome_of(&unmitigated.summary, &unmitigated.monitor),
        )
    };
    let mut mitigated = vec![MitigatedRun {
        shape: primary,
        outcome: primary_outcome,
    }];
    // The other shapes differ only in the avoided shape; the clone shares
    // the intruder's path instead of building it again.
    let mut other = first;
    for &shape in others {
        other.planner.assessment.shape = shape;
        let outcome = score_run(&other, &mut wellclear_sim::NullObserver, encounter.index)?;
        mitigated.push(MitigatedRun { shape, outcome });
    }
    Ok(EncounterOutcome {
        index: encounter.index,
        cpa_time_s: encounter.cpa_time_s,
        hmd_m: encounter.hmd_m,
        vmd_m: encounter.vmd_m,
        approach_deg: encounter.approach_deg,
        intruder_speed_mps: encounter.intruder_speed_mps,
        rejected_tracks: encounter.rejected_tracks,
        unmitigated,
        mitigated,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::small;
    use crate::encounter::GeometryRanges;
    use crate::runner::Encounters;
    use wellclear_core::assessment::AvoidanceShape;
    use wellclear_core::volume::Standard;

    #[test]
    fn unmitigated_and_mitigated_share_truth_and_noise() {
        let config = small();
        let source = config.source().unwrap();
        let e = Encounters::Generated(&source).get(&config, 3).unwrap();
        let unmitigated = config.scenario(&e, None).unwrap();
        let mitigated = config
            .scenario(&e, Some(AvoidanceShape::Ellipsoid))
            .unwrap();
        assert_eq!(unmitigated.obstacles, mitigated.obstacles);
        assert_eq!(unmitigated.sensing, mitigated.sensing);
        assert_eq!(unmitigated.ownship, mitigated.ownship);
        assert!(!unmitigated.simulation.avoidance && mitigated.simulation.avoidance);
        let outcome = run_encounter(&config, &e).unwrap();
        assert!(!outcome.unmitigated.maneuvered);
        assert_eq!(outcome.mitigated.len(), 2);
    }

    #[test]
    fn a_head_on_conflict_is_a_lowc_unmitigated_and_avoided_mitigated() {
        let config = McConfig {
            geometry: GeometryRanges {
                hmd_m: [0.0, 0.0],
                vmd_m: [0.0, 0.0],
                approach_deg: [180.0, 180.0],
                cpa_time_s: [100.0, 100.0],
            },
            ..small()
        };
        let source = config.source().unwrap();
        let e = Encounters::Generated(&source).get(&config, 0).unwrap();
        let o = run_encounter(&config, &e).unwrap();
        assert!(o.unmitigated.violated.values().iter().all(|v| *v));
        assert!(o.unmitigated.min_horizontal_m < 1.0);
        let ellipsoid = o.mitigated[0].outcome;
        assert_eq!(o.mitigated[0].shape, AvoidanceShape::Ellipsoid);
        // The ellipsoid is kept and the NMAC avoided; the F3442 cylinder,
        // which the ellipsoid is inscribed in, need not be (README).
        assert!(!ellipsoid.violated[Standard::Nmac], "{ellipsoid:?}");
        assert!(ellipsoid.maneuvered && ellipsoid.reached);
        assert!(ellipsoid.min_normalized_separation >= 0.95);
        // The sphere of the largest semi-axis keeps the cylinder too.
        let sphere = o.mitigated[1].outcome;
        assert_eq!(o.mitigated[1].shape, AvoidanceShape::Sphere);
        assert!(
            !sphere.violated[Standard::Nmac] && !sphere.violated[Standard::AstmF3442],
            "{sphere:?}"
        );
    }
}
