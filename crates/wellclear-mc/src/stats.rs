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
use wellclear_core::wellclear::Standard;

use crate::derive_seed;
use crate::model::TrackBounds;
use crate::runner::{EncounterOutcome, McConfig, RunOutcome};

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
    pub shape: String,
    /// Near mid-air collisions.
    pub nmac: RateSummary,
    /// Losses of ASTM F3442 well clear.
    pub lowc_f3442: RateSummary,
    /// Losses of DO-365 DWC.
    pub lowc_do365: RateSummary,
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
    /// Event counts by encounter geometry: head-on (approach angle within
    /// 45° of 180°), crossing, and same direction (within 45° of 0°).
    pub by_approach: Vec<SectorSummary>,
}

/// Event counts of one approach-angle sector.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SectorSummary {
    /// `head-on`, `crossing` or `same-direction`.
    pub sector: String,
    /// Encounters in the sector.
    pub encounters: u64,
    /// NMACs unmitigated / mitigated and their ratio.
    pub nmac: SectorCounts,
    /// F3442 losses of well clear unmitigated / mitigated and their ratio.
    pub lowc_f3442: SectorCounts,
}

/// Event counts in a sector.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct SectorCounts {
    /// Events without avoidance.
    pub unmitigated: u64,
    /// Events with avoidance.
    pub mitigated: u64,
    /// mitigated / unmitigated (null without unmitigated events).
    pub ratio: Option<f64>,
}

/// The approach-angle sectors of [`SectorSummary`].
pub const SECTORS: [&str; 3] = ["head-on", "crossing", "same-direction"];

/// The sector of an approach angle (degrees).
pub fn sector_of(approach_deg: f64) -> usize {
    let from_head_on = (approach_deg.rem_euclid(360.0) - 180.0).abs();
    if from_head_on <= 45.0 {
        0
    } else if from_head_on < 135.0 {
        1
    } else {
        2
    }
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
    pub model: String,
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
}

/// Counts of one configuration.
#[derive(Clone, Debug, Default, PartialEq)]
struct Counts {
    /// `[standard][unmitigated event][mitigated event]`.
    events: [[[u64; 2]; 2]; 3],
    clear_unmitigated: u64,
    unnecessary: u64,
    maneuvered: u64,
    reached: u64,
    cost_sum: f64,
    /// Every mitigated cost, for the median (8 bytes per encounter).
    costs: Vec<f64>,
    /// `[sector] → (encounters, [NMAC u, m], [F3442 u, m])`.
    sectors: [(u64, [u64; 2], [u64; 2]); 3],
}

/// Folds outcomes into the summary. Feed it in index order.
#[derive(Clone, Debug, PartialEq)]
pub struct Accumulator {
    encounters: u64,
    rejected_tracks: u64,
    counts: Vec<Counts>,
    worst: Option<WorstEncounter>,
}

fn event(run: &RunOutcome, standard: Standard) -> usize {
    usize::from(match standard {
        Standard::Nmac => run.nmac,
        Standard::AstmF3442 => run.lowc_f3442,
        Standard::Do365 => run.lowc_do365,
    })
}

impl Accumulator {
    /// An empty accumulator for `configurations` mitigated configurations.
    pub fn new(configurations: usize) -> Self {
        Self {
            encounters: 0,
            rejected_tracks: 0,
            counts: vec![Counts::default(); configurations],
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
        for (c, mitigated) in self.counts.iter_mut().zip(&outcome.mitigated) {
            for (k, standard) in Standard::ALL.into_iter().enumerate() {
                c.events[k][event(&outcome.unmitigated, standard)][event(mitigated, standard)] += 1;
            }
            if !outcome.unmitigated.lowc_f3442 {
                c.clear_unmitigated += 1;
                c.unnecessary += u64::from(mitigated.maneuvered);
            }
            c.maneuvered += u64::from(mitigated.maneuvered);
            c.reached += u64::from(mitigated.reached);
            c.cost_sum += mitigated.cost;
            c.costs.push(mitigated.cost);
            let sector = &mut c.sectors[sector_of(outcome.approach_deg)];
            sector.0 += 1;
            sector.1[0] += u64::from(outcome.unmitigated.nmac);
            sector.1[1] += u64::from(mitigated.nmac);
            sector.2[0] += u64::from(outcome.unmitigated.lowc_f3442);
            sector.2[1] += u64::from(mitigated.lowc_f3442);
        }
        if let Some(primary) = outcome.mitigated.first()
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
            .map(|(i, c)| {
                let rate = |k: usize| {
                    let e = &c.events[k];
                    let stream = 2 + 3 * i as u64 + k as u64;
                    rate_summary(
                        e,
                        n,
                        config.bootstrap_resamples,
                        derive_seed(config.seed, u64::MAX, stream),
                    )
                };
                ConfigurationSummary {
                    shape: config.shapes.get(i).map_or("?", |s| s.name()).to_owned(),
                    nmac: rate(0),
                    lowc_f3442: rate(1),
                    lowc_do365: rate(2),
                    unnecessary_maneuver_rate: (c.clear_unmitigated > 0)
                        .then(|| c.unnecessary as f64 / c.clear_unmitigated as f64),
                    maneuver_rate: c.maneuvered as f64 / n,
                    mean_cost: c.cost_sum / n,
                    median_cost: median(&c.costs),
                    reached_rate: c.reached as f64 / n,
                    by_approach: SECTORS
                        .iter()
                        .zip(&c.sectors)
                        .map(|(name, (encounters, nmac, lowc))| {
                            let counts = |[u, m]: [u64; 2]| SectorCounts {
                                unmitigated: u,
                                mitigated: m,
                                ratio: (u > 0).then(|| m as f64 / u as f64),
                            };
                            SectorSummary {
                                sector: (*name).to_owned(),
                                encounters: *encounters,
                                nmac: counts(*nmac),
                                lowc_f3442: counts(*lowc),
                            }
                        })
                        .collect(),
                }
            })
            .collect();
        McSummary {
            encounters: self.encounters,
            seed: config.seed,
            model: config.model.name().to_owned(),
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
        }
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

fn empty_rate() -> RateSummary {
    RateSummary {
        unmitigated: 0.0,
        mitigated: 0.0,
        ratio: None,
        ci95: None,
        induced: 0,
        unmitigated_count: 0,
        mitigated_count: 0,
    }
}

fn empty_configuration() -> ConfigurationSummary {
    ConfigurationSummary {
        shape: String::new(),
        nmac: empty_rate(),
        lowc_f3442: empty_rate(),
        lowc_do365: empty_rate(),
        unnecessary_maneuver_rate: None,
        maneuver_rate: 0.0,
        mean_cost: 0.0,
        median_cost: 0.0,
        reached_rate: 0.0,
        by_approach: Vec::new(),
    }
}

/// Probabilities, ratio and its bootstrap interval from the paired counts
/// `e[unmitigated][mitigated]`.
fn rate_summary(e: &[[u64; 2]; 2], n: f64, resamples: u64, seed: u64) -> RateSummary {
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
pub fn bootstrap_ratio_ci(e: &[[u64; 2]; 2], resamples: u64, seed: u64) -> Option<[f64; 2]> {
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
    use crate::runner::ShapeName;

    fn run(nmac: bool, lowc: bool, maneuvered: bool, cost: f64) -> RunOutcome {
        RunOutcome {
            nmac,
            lowc_f3442: lowc,
            lowc_do365: lowc,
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
            mitigated: vec![mitigated],
        }
    }

    #[test]
    fn hand_counted_summary() {
        let config = McConfig {
            shapes: vec![ShapeName::Ellipsoid],
            ..McConfig::default()
        };
        let mut acc = Accumulator::new(1);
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
        assert_eq!(s.primary.nmac.unmitigated, 0.4);
        assert_eq!(s.primary.nmac.mitigated, 0.2);
        assert_eq!(s.primary.nmac.ratio, Some(0.5));
        assert_eq!(s.primary.nmac.induced, 1);
        assert_eq!(s.primary.lowc_f3442.ratio, Some(0.75));
        // 6 unmitigated-clear encounters, 2 of which maneuvered.
        assert_eq!(s.primary.unnecessary_maneuver_rate, Some(2.0 / 6.0));
        assert_eq!(s.primary.mean_cost, 2.2);
        assert_eq!(s.primary.median_cost, 3.0);
        // All ten at approach 0°: the same-direction sector.
        assert_eq!(s.primary.by_approach[2].encounters, 10);
        assert_eq!(s.primary.by_approach[2].nmac.ratio, Some(0.5));
        assert_eq!(s.primary.by_approach[0].encounters, 0);
        assert_eq!(s.worst_encounter.unwrap().index, 2);
        let [lo, hi] = s.primary.nmac.ci95.unwrap();
        assert!(lo <= 0.5 && 0.5 <= hi);
        assert_eq!(s.primary, s.configurations[0]);
    }

    #[test]
    fn sectors_split_the_circle() {
        assert_eq!(sector_of(180.0), 0);
        assert_eq!(sector_of(-170.0), 0);
        assert_eq!(sector_of(135.0), 0);
        assert_eq!(sector_of(90.0), 1);
        assert_eq!(sector_of(270.0), 1);
        assert_eq!(sector_of(10.0), 2);
        assert_eq!(sector_of(350.0), 2);
        assert_eq!(sector_of(720.0), 2);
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
