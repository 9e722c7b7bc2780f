//! Reproducing the paper's costs (§4.1): many noise seeds plus a noise-free
//! run per scenario and law, run in parallel with results independent of the
//! thread count.

use rayon::prelude::*;
use serde::Serialize;
use wellclear_core::guidance::GuidanceLaw;

use crate::run::{NullObserver, RunSummary, SimError, run};
use crate::scenario::Scenario;

/// The paper's reported cost for a scenario and law (§4.1.1, §4.1.2).
///
/// ```
/// use wellclear_core::guidance::GuidanceLaw;
/// use wellclear_sim::reproduction::paper_cost;
/// assert_eq!(paper_cost("S", &GuidanceLaw::ProportionalNavigation), Some(26.211));
/// assert_eq!(paper_cost("H", &GuidanceLaw::ProportionalNavigation), None);
/// ```
pub fn paper_cost(scenario: &str, law: &GuidanceLaw) -> Option<f64> {
    use GuidanceLaw::{OptimalRendezvous as Sor, ProportionalNavigation as Spn};
    match (scenario, law) {
        ("S", Spn) => Some(26.211),
        ("S", Sor) => Some(63.384),
        ("D", Spn) => Some(30.615),
        ("D", Sor) => Some(28.443),
        _ => None,
    }
}

/// Mean and sample standard deviation (n − 1); std is 0 for one value.
pub fn mean_std(values: &[f64]) -> (f64, f64) {
    let n = values.len() as f64;
    if values.is_empty() {
        return (f64::NAN, f64::NAN);
    }
    let mean = values.iter().sum::<f64>() / n;
    if values.len() < 2 {
        return (mean, 0.0);
    }
    let var = values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1.0);
    (mean, var.sqrt())
}

/// One row of the reproduction table.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ReproductionRow {
    /// Scenario name.
    pub scenario: String,
    /// Guidance law.
    pub guidance: GuidanceLaw,
    /// Number of noise seeds.
    pub seeds: usize,
    /// Mean cost over the noise seeds.
    pub cost_mean: f64,
    /// Sample standard deviation of the cost over the noise seeds.
    pub cost_std: f64,
    /// Cost of the noise-free run.
    pub cost_noise_free: f64,
    /// The paper's cost, if it reports one.
    pub paper_cost: Option<f64>,
    /// Minimum normalized separation, noise-free run.
    pub min_normalized_separation_noise_free: Option<f64>,
    /// Smallest minimum normalized separation over the noise seeds.
    pub min_normalized_separation_noisy: Option<f64>,
    /// Largest arrival error over all runs, m.
    pub max_arrival_error_m: Option<f64>,
    /// Whether every run reached the destination.
    pub all_reached: bool,
}

/// Runs `scenario` without noise and with `seeds` noise seeds `1..=seeds`
/// (in parallel), calling `progress` after each run. Returns the row and the
/// noise-free summary.
pub fn reproduce(
    scenario: &Scenario,
    seeds: u64,
    progress: &(dyn Fn() + Sync),
) -> Result<(ReproductionRow, RunSummary), SimError> {
    let noise_free = run(&scenario.clone().without_noise(), &mut NullObserver)?;
    progress();
    // Collected whole, then checked in seed order, so a failure names the
    // lowest failing seed whatever the thread count (rayon's
    // `collect::<Result<…>>` keeps whichever error came first).
    let noisy: Vec<Result<RunSummary, SimError>> = (1..=seeds)
        .into_par_iter()
        .map(|seed| {
            let mut s = scenario.clone();
            s.sensing.seed = seed;
            let result = run(&s, &mut NullObserver);
            progress();
            result
        })
        .collect();
    let noisy = noisy.into_iter().collect::<Result<Vec<_>, _>>()?;
    let costs: Vec<f64> = noisy.iter().map(|r| r.cost).collect();
    let (cost_mean, cost_std) = mean_std(&costs);
    let min_noisy = noisy
        .iter()
        .filter_map(|r| r.min_normalized_separation)
        .reduce(f64::min);
    let max_arrival = noisy
        .iter()
        .chain(std::iter::once(&noise_free))
        .map(|r| r.arrival_error_m.unwrap_or(f64::INFINITY))
        .reduce(f64::max);
    let all_reached = noise_free.reached_destination && noisy.iter().all(|r| r.reached_destination);
    let guidance = scenario.planner.law;
    Ok((
        ReproductionRow {
            scenario: scenario.name.clone(),
            paper_cost: paper_cost(&scenario.name, &guidance),
            guidance,
            seeds: noisy.len(),
            cost_mean,
            cost_std,
            cost_noise_free: noise_free.cost,
            min_normalized_separation_noise_free: noise_free.min_normalized_separation,
            min_normalized_separation_noisy: min_noisy,
            max_arrival_error_m: max_arrival,
            all_reached,
        },
        noise_free,
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mean_and_sample_std() {
        let (m, s) = mean_std(&[1.0, 2.0, 3.0, 4.0]);
        assert_eq!(m, 2.5);
        assert!((s - 1.290_994_448_735_805_6).abs() < 1e-15);
        assert_eq!(mean_std(&[7.0]), (7.0, 0.0));
        assert!(mean_std(&[]).0.is_nan());
    }
}
