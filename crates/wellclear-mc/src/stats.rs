//! The Monte Carlo summary: event probabilities unmitigated and mitigated,
//! risk ratios with 95 % bootstrap confidence intervals, induced events, the
//! unnecessary-maneuver rate and the mean cost.
//!
//! The summary is a function of the per-encounter outcomes taken in index
//! order only, so a run merged from shards gives exactly the same summary as
//! the unsharded run.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Binomial, Distribution};
use serde::{Deserialize, Serialize};
use wellclear_core::Named;
use wellclear_core::assessment::AvoidanceShape;
use wellclear_core::volume::{PerStandard, Standard};

use crate::config::McConfig;
use crate::derive_seed;
use crate::model::TrackBounds;
use crate::outcome::EncounterOutcome;
use crate::sector::{PerSector, Sector};
use crate::shard::Shard;
use crate::source::SourceName;

/// Probabilities of one event, unmitigated and mitigated, and their ratio.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RateSummary {
    /// P(event) without avoidance.
    pub unmitigated: f64,
    /// P(event) with avoidance.
    pub mitigated: f64,
    /// mitigated / unmitigated; `None` when no unmitigated event occurred.
    pub ratio: Option<f64>,
    /// 95 % percentile-bootstrap interval of the ratio; `None` when the
    /// ratio is undefined.
    pub ci95: Option<[f64; 2]>,
    /// Events that occur mitigated but not unmitigated.
    pub induced: u64,
    /// Events without avoidance.
    pub unmitigated_count: u64,
    /// Events with avoidance.
    pub mitigated_count: u64,
}

/// The results of one avoidance configuration.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ConfigurationSummary {
    /// Avoidance shape.
    pub shape: AvoidanceShape,
    /// Each standard's event (NMAC, loss of well clear): probabilities,
    /// ratio and interval.
    pub by_standard: PerStandard<RateSummary>,
    /// Among encounters whose unmitigated run kept F3442 well clear, the
    /// fraction in which the mitigated run maneuvered anyway; `None` if there
    /// were none.
    pub unnecessary_maneuver_rate: Option<f64>,
    /// Fraction of encounters with a maneuver.
    pub maneuver_rate: f64,
    /// Mean cost `∫‖u‖² dt` of the mitigated runs, m²/s³.
    pub mean_cost: f64,
    /// Median cost of the mitigated runs, m²/s³ (robust to the rare
    /// runaway encounters that dominate the mean).
    pub median_cost: f64,
    /// Fraction of mitigated runs that reached the destination.
    pub reached_rate: f64,
    /// Event counts by encounter geometry ([`Sector`]).
    pub by_approach: PerSector<SectorSummary>,
}

/// Event counts of one approach-angle sector.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct SectorSummary {
    /// Encounters in the sector.
    pub encounters: u64,
    /// Each standard's events unmitigated / mitigated and their ratio.
    pub by_standard: PerStandard<SectorCounts>,
}

/// Event counts in a sector.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct SectorCounts {
    /// Events without avoidance.
    pub unmitigated: u64,
    /// Events with avoidance.
    pub mitigated: u64,
    /// mitigated / unmitigated (null without unmitigated events).
    pub ratio: Option<f64>,
}

/// The encounter with the smallest mitigated normalized separation (primary
/// configuration).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct WorstEncounter {
    /// Encounter index.
    pub index: u64,
    /// Its minimum normalized separation.
    pub min_normalized_separation: f64,
}

/// The whole summary (`summary.json`). The primary configuration's fields
/// are repeated at the top level.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct McSummary {
    /// Number of encounters.
    pub encounters: u64,
    /// Master seed.
    pub seed: u64,
    /// Intruder source.
    pub model: SourceName,
    /// The primary (first) configuration.
    #[serde(flatten)]
    pub primary: ConfigurationSummary,
    /// Every configuration, primary first.
    pub configurations: Vec<ConfigurationSummary>,
    /// The worst mitigated encounter.
    pub worst_encounter: Option<WorstEncounter>,
    /// Model tracks drawn and rejected (then redrawn) over all encounters:
    /// `rejected_tracks / (rejected_tracks + encounters)` is the rejection
    /// rate.
    #[serde(default)]
    pub rejected_tracks: u64,
    /// The bounds model tracks kept (`None`: geometric intruders, or no
    /// rejection).
    #[serde(default)]
    pub track_bounds: Option<TrackBounds>,
    /// The configuration the run used.
    pub config: McConfig,
    /// The encounters came from a replayed file, not from the generator.
    #[serde(default)]
    pub replayed: bool,
    /// The shard of the run these encounters are (absent for a whole or
    /// merged run), so that a merge can name missing and repeated shards.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub shard: Option<Shard>,
}

/// A 2×2 table of paired events: `[unmitigated event][mitigated event]`.
type Paired = [[u64; 2]; 2];

/// Counts of one configuration.
#[derive(Clone, Debug, Default, PartialEq)]
struct Counts {
    events: PerStandard<Paired>,
    clear_unmitigated: u64,
    unnecessary: u64,
    maneuvered: u64,
    reached: u64,
    cost_sum: f64,
    /// Every mitigated cost, for the median (8 bytes per encounter).
    costs: Vec<f64>,
    /// Per sector: encounters, and per standard the events `[u, m]`.
    sectors: PerSector<(u64, PerStandard<[u64; 2]>)>,
}

/// Folds outcomes into the summary. Feed it in index order.
#[derive(Clone, Debug, PartialEq)]
pub struct Accumulator {
    encounters: u64,
    rejected_tracks: u64,
    /// Per configuration, in the order of the runs: its shape and counts.
    counts: Vec<(AvoidanceShape, Counts)>,
    worst: Option<WorstEncounter>,
}

impl Accumulator {
    /// An empty accumulator for the mitigated runs of `shapes` (the
    /// configuration's shapes, in order).
    pub fn new(shapes: &[AvoidanceShape]) -> Self {
        Self {
            encounters: 0,
            rejected_tracks: 0,
            counts: shapes.iter().map(|&s| (s, Counts::default())).collect(),
            worst: None,
        }
    }

    /// Encounters folded so far.
    pub fn encounters(&self) -> u64 {
        self.encounters
    }

    /// Adds one encounter.
    pub fn add(&mut self, outcome: &EncounterOutcome) {
        self.encounters += 1;
        self.rejected_tracks += u64::from(outcome.rejected_tracks);
        let unmitigated = &outcome.unmitigated.violated;
        let sector = Sector::of(outcome.approach_deg);
        for ((shape, c), run) in self.counts.iter_mut().zip(&outcome.mitigated) {
            debug_assert_eq!(
                *shape, run.shape,
                "outcomes in the configuration's shape order"
            );
            let mitigated = &run.outcome;
            let (in_sector, sector_events) = &mut c.sectors[sector];
            *in_sector += 1;
            for (standard, events) in c.events.iter_mut() {
                let (u, m) = (unmitigated[standard], mitigated.violated[standard]);
                events[usize::from(u)][usize::from(m)] += 1;
                sector_events[standard][0] += u64::from(u);
                sector_events[standard][1] += u64::from(m);
            }
            if !unmitigated[Standard::AstmF3442] {
                c.clear_unmitigated += 1;
                c.unnecessary += u64::from(mitigated.maneuvered);
            }
            c.maneuvered += u64::from(mitigated.maneuvered);
            c.reached += u64::from(mitigated.reached);
            c.cost_sum += mitigated.cost;
            c.costs.push(mitigated.cost);
        }
        if let Some(primary) = outcome.mitigated.first().map(|run| &run.outcome)
            && self
                .worst
                .is_none_or(|w| primary.min_normalized_separation < w.min_normalized_separation)
        {
            self.worst = Some(WorstEncounter {
                index: outcome.index,
                min_normalized_separation: primary.min_normalized_separation,
            });
        }
    }

    /// The summary, with bootstrap intervals seeded from `config.seed`.
    pub fn finish(&self, config: &McConfig) -> McSummary {
        let n = self.encounters.max(1) as f64;
        let configurations: Vec<ConfigurationSummary> = self
            .counts
            .iter()
            .enumerate()
            .map(|(i, (shape, c))| summarize(c, i, *shape, n, config))
            .collect();
        McSummary {
            encounters: self.encounters,
            seed: config.seed,
            model: config.model,
            primary: configurations
                .first()
                .cloned()
                .unwrap_or_else(empty_configuration),
            configurations,
            worst_encounter: self.worst,
            rejected_tracks: self.rejected_tracks,
            track_bounds: config
                .model
                .model()
                .and_then(|kind| config.track_bounds.bounds(kind)),
            config: config.clone(),
            replayed: false,
            shard: None,
        }
    }
}

/// The summary of configuration `i` (of `shape`) from its counts over `n`
/// encounters. Each (configuration, standard) has its own bootstrap stream.
fn summarize(
    c: &Counts,
    i: usize,
    shape: AvoidanceShape,
    n: f64,
    config: &McConfig,
) -> ConfigurationSummary {
    let standards = Standard::ALL.len() as u64;
    let by_standard = c.events.map(|standard, events| {
        let stream = 2 + standards * i as u64 + standard.index() as u64;
        rate_summary(
            events,
            n,
            config.bootstrap_resamples,
            derive_seed(config.seed, u64::MAX, stream),
        )
    });
    let by_approach = c.sectors.map(|_, (encounters, events)| SectorSummary {
        encounters: *encounters,
        by_standard: events.map(|_, &[u, m]| SectorCounts {
            unmitigated: u,
            mitigated: m,
            ratio: (u > 0).then(|| m as f64 / u as f64),
        }),
    });
    ConfigurationSummary {
        shape,
        by_standard,
        unnecessary_maneuver_rate: (c.clear_unmitigated > 0)
            .then(|| c.unnecessary as f64 / c.clear_unmitigated as f64),
        maneuver_rate: c.maneuvered as f64 / n,
        mean_cost: c.cost_sum / n,
        median_cost: median(&c.costs),
        reached_rate: c.reached as f64 / n,
        by_approach,
    }
}

fn median(values: &[f64]) -> f64 {
    if values.is_empty() {
        return 0.0;
    }
    let mut sorted = values.to_vec();
    sorted.sort_by(f64::total_cmp);
    let mid = sorted.len() / 2;
    if sorted.len() % 2 == 1 {
        sorted[mid]
    } else {
        0.5 * (sorted[mid - 1] + sorted[mid])
    }
}

impl Default for RateSummary {
    /// No encounter: no probability, no ratio.
    fn default() -> Self {
        Self {
            unmitigated: 0.0,
            mitigated: 0.0,
            ratio: None,
            ci95: None,
            induced: 0,
            unmitigated_count: 0,
            mitigated_count: 0,
        }
    }
}

fn empty_configuration() -> ConfigurationSummary {
    ConfigurationSummary {
        shape: AvoidanceShape::default(),
        by_standard: PerStandard::default(),
        unnecessary_maneuver_rate: None,
        maneuver_rate: 0.0,
        mean_cost: 0.0,
        median_cost: 0.0,
        reached_rate: 0.0,
        by_approach: PerSector::default(),
    }
}

/// Probabilities, ratio and its bootstrap interval from the paired counts
/// `e[unmitigated][mitigated]`.
fn rate_summary(e: &Paired, n: f64, resamples: u64, seed: u64) -> RateSummary {
    let unmitigated_count = e[1][0] + e[1][1];
    let mitigated_count = e[0][1] + e[1][1];
    let ratio = (unmitigated_count > 0).then(|| mitigated_count as f64 / unmitigated_count as f64);
    RateSummary {
        unmitigated: unmitigated_count as f64 / n,
        mitigated: mitigated_count as f64 / n,
        ratio,
        ci95: ratio.and_then(|_| bootstrap_ratio_ci(e, resamples, seed)),
        induced: e[0][1],
        unmitigated_count,
        mitigated_count,
    }
}

/// 95 % percentile-bootstrap interval of `mitigated / unmitigated` for paired
/// binary outcomes. Resampling encounters with replacement only changes the
/// four counts of the 2×2 table, whose joint law is multinomial; each
/// resample draws them directly (sequential binomials), which is the same
/// distribution as resampling indices and costs O(1). Resamples without an
/// unmitigated event are left out.
///
/// ```
/// // 100 encounters: 40 unmitigated events, 10 of them still occur
/// // mitigated, and 2 induced.
/// let ci = wellclear_mc::stats::bootstrap_ratio_ci(&[[58, 2], [30, 10]], 2000, 7).unwrap();
/// assert!(ci[0] < 0.3 && 0.3 < ci[1]);
/// assert!(ci[0] > 0.1 && ci[1] < 0.6);
/// ```
pub fn bootstrap_ratio_ci(e: &Paired, resamples: u64, seed: u64) -> Option<[f64; 2]> {
    let cells = [e[0][0], e[0][1], e[1][0], e[1][1]];
    let total: u64 = cells.iter().sum();
    if total == 0 {
        return None;
    }
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut ratios = Vec::with_capacity(resamples as usize);
    for _ in 0..resamples {
        let mut drawn = [0u64; 4];
        let mut left_n = total;
        let mut left_weight = total;
        for k in 0..3 {
            if left_n == 0 || left_weight == 0 {
                break;
            }
            let p = (cells[k] as f64 / left_weight as f64).clamp(0.0, 1.0);
            drawn[k] = Binomial::new(left_n, p).map_or(0, |b| b.sample(&mut rng));
            left_n -= drawn[k];
            left_weight -= cells[k];
        }
        drawn[3] = left_n;
        let unmitigated = drawn[2] + drawn[3];
        if unmitigated > 0 {
            ratios.push((drawn[1] + drawn[3]) as f64 / unmitigated as f64);
        }
    }
    if ratios.is_empty() {
        return None;
    }
    ratios.sort_by(f64::total_cmp);
    let at = |q: f64| {
        let position = q * (ratios.len() - 1) as f64;
        let (lo, hi) = (position.floor() as usize, position.ceil() as usize);
        ratios[lo] + (ratios[hi] - ratios[lo]) * (position - lo as f64)
    };
    Some([at(0.025), at(0.975)])
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::outcome::{MitigatedRun, RunOutcome};

    fn run(nmac: bool, lowc: bool, maneuvered: bool, cost: f64) -> RunOutcome {
        RunOutcome {
            violated: PerStandard::from_fn(|s| if s == Standard::Nmac { nmac } else { lowc }),
            min_horizontal_m: 0.0,
            vertical_at_min_horizontal_m: 0.0,
            min_normalized_separation: if lowc { 0.5 } else { 1.5 },
            cost,
            maneuvered,
            first_maneuver_s: None,
            reached: true,
        }
    }

    fn outcome(index: u64, unmitigated: RunOutcome, mitigated: RunOutcome) -> EncounterOutcome {
        EncounterOutcome {
            index,
            cpa_time_s: 0.0,
            hmd_m: 0.0,
            vmd_m: 0.0,
            approach_deg: 0.0,
            intruder_speed_mps: 0.0,
            rejected_tracks: (index % 3) as u32,
            unmitigated,
            mitigated: vec![MitigatedRun {
                shape: AvoidanceShape::Ellipsoid,
                outcome: mitigated,
            }],
        }
    }

    #[test]
    fn hand_counted_summary() {
        let config = McConfig {
            shapes: vec![AvoidanceShape::Ellipsoid],
            ..McConfig::default()
        };
        let mut acc = Accumulator::new(&config.shapes);
        // 4 unmitigated NMACs, 1 survives mitigation; 1 induced; 5 clear.
        let cases = [
            (run(true, true, false, 0.0), run(false, false, true, 4.0)),
            (run(true, true, false, 0.0), run(false, false, true, 4.0)),
            (run(true, true, false, 0.0), run(false, true, true, 4.0)),
            (run(true, true, false, 0.0), run(true, true, true, 4.0)),
            (run(false, false, false, 0.0), run(true, true, true, 4.0)),
            (run(false, false, false, 0.0), run(false, false, false, 0.0)),
            (run(false, false, false, 0.0), run(false, false, false, 0.0)),
            (run(false, false, false, 0.0), run(false, false, false, 0.0)),
            (run(false, false, false, 0.0), run(false, false, true, 2.0)),
            (run(false, false, false, 0.0), run(false, false, false, 0.0)),
        ];
        for (i, (u, m)) in cases.into_iter().enumerate() {
            acc.add(&outcome(i as u64, u, m));
        }
        let s = acc.finish(&config);
        assert_eq!(s.encounters, 10);
        // Indices 0..10 carry 0, 1, 2, 0, … rejected tracks.
        assert_eq!(s.rejected_tracks, 9);
        assert_eq!(
            s.track_bounds,
            Some(crate::TrackBounds::mit_ll(crate::ModelKind::Fwse))
        );
        let nmac = &s.primary.by_standard[Standard::Nmac];
        assert_eq!(nmac.unmitigated, 0.4);
        assert_eq!(nmac.mitigated, 0.2);
        assert_eq!(nmac.ratio, Some(0.5));
        assert_eq!(nmac.induced, 1);
        assert_eq!(s.primary.by_standard[Standard::AstmF3442].ratio, Some(0.75));
        // 6 unmitigated-clear encounters, 2 of which maneuvered.
        assert_eq!(s.primary.unnecessary_maneuver_rate, Some(2.0 / 6.0));
        assert_eq!(s.primary.mean_cost, 2.2);
        assert_eq!(s.primary.median_cost, 3.0);
        // All ten at approach 0°: the same-direction sector.
        let same = &s.primary.by_approach[Sector::SameDirection];
        assert_eq!(same.encounters, 10);
        assert_eq!(same.by_standard[Standard::Nmac].ratio, Some(0.5));
        assert_eq!(same.by_standard[Standard::Do365].ratio, Some(0.75));
        assert_eq!(s.primary.by_approach[Sector::HeadOn].encounters, 0);
        assert_eq!(s.worst_encounter.unwrap().index, 2);
        let [lo, hi] = nmac.ci95.unwrap();
        assert!(lo <= 0.5 && 0.5 <= hi);
        assert_eq!(s.primary, s.configurations[0]);
    }

    #[test]
    fn no_unmitigated_event_gives_no_ratio() {
        let summary = rate_summary(&[[10, 1], [0, 0]], 11.0, 1000, 1);
        assert_eq!(summary.ratio, None);
        assert_eq!(summary.ci95, None);
        assert_eq!(summary.induced, 1);
    }

    #[test]
    fn bootstrap_matches_index_resampling_in_distribution() {
        // Index resampling, done the slow way, against the multinomial draw.
        let e = [[50u64, 5], [30, 15]];
        let fast = bootstrap_ratio_ci(&e, 4000, 3).unwrap();
        let mut data = Vec::new();
        for (u, row) in e.iter().enumerate() {
            for (m, &count) in row.iter().enumerate() {
                data.extend(std::iter::repeat_n((u, m), count as usize));
            }
        }
        let mut rng = ChaCha8Rng::seed_from_u64(4);
        let mut ratios = Vec::new();
        for _ in 0..4000 {
            let (mut u, mut m) = (0u64, 0u64);
            for _ in 0..data.len() {
                let (a, b) = data[((crate::uniform(&mut rng)) * data.len() as f64) as usize];
                u += a as u64;
                m += b as u64;
            }
            ratios.push(m as f64 / u as f64);
        }
        ratios.sort_by(f64::total_cmp);
        let slow = [ratios[100], ratios[3899]];
        assert!(
            (fast[0] - slow[0]).abs() < 0.05 && (fast[1] - slow[1]).abs() < 0.05,
            "{fast:?} {slow:?}"
        );
        // Seeded: identical on repeat.
        assert_eq!(bootstrap_ratio_ci(&e, 4000, 3), Some(fast));
    }
}
