//! # wellclear-mc
//!
//! Safety evidence at scale. Encounters pair an intruder — constant-velocity
//! (geometric) or sampled from an MIT Lincoln Laboratory uncorrelated
//! encounter model — with the ownship's mission; each encounter is flown
//! twice from the same initial state and with the same sensor noise,
//! unmitigated and mitigated, and the runs are scored against NMAC and the
//! ASTM F3442 and DO-365 well-clear volumes. The summary gives the risk
//! ratios with bootstrap confidence intervals.
//!
//! Everything is a function of (master seed, encounter index): results do
//! not depend on the thread count or on sharding.

pub mod config;
pub mod encounter;
pub mod heading;
pub mod model;
pub mod outcome;
pub mod runner;
pub mod scenario;
pub mod score;
pub mod sector;
pub mod shadow;
pub mod shard;
pub mod source;
pub mod stats;

pub use config::{McConfig, McError};
pub use encounter::{
    Encounter, EncounterError, GeometricIntruder, GeometryRanges, IntruderSource, Mission,
    TrackBoundsConfig, generate_encounter,
};
pub use model::{EncounterModel, ModelError, ModelKind, TrackBounds};
pub use outcome::{EncounterOutcome, RunOutcome};
pub use runner::{Encounters, RunError, generate_range, run_range};
pub use scenario::{InvalidEncounter, encounter_key};
pub use score::{run_encounter, score_run};
pub use shard::{CoverError, Shard, ShardPart, check_cover};
pub use source::SourceName;
pub use stats::{Accumulator, ConfigurationSummary, McSummary, RateSummary};

/// A uniform draw in [0, 1).
pub(crate) fn uniform<R: rand::Rng + ?Sized>(rng: &mut R) -> f64 {
    use rand::RngExt;
    rng.random::<f64>()
}

fn splitmix64(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// A seed for `(master, index, stream)`: streams separate the uses of one
/// encounter (0: its geometry and intruder, 1: its sensor noise, 2 and up:
/// the bootstrap), so no two share random numbers.
///
/// Seeds have 63 bits (the top 63 of a split-mix hash): every seed is at
/// most [`MAX_SEED`](wellclear_sim::scenario::MAX_SEED) = 2⁶³ − 1, so an
/// encounter's sensor seed, written to `summary.json` and to encounter sets,
/// is a TOML integer that a scenario file or `--set sensor.seed=…` accepts.
///
/// ```
/// use wellclear_mc::derive_seed;
/// use wellclear_sim::scenario::MAX_SEED;
/// assert_eq!(derive_seed(1, 2, 0), derive_seed(1, 2, 0));
/// assert_ne!(derive_seed(1, 2, 0), derive_seed(1, 2, 1));
/// assert_ne!(derive_seed(1, 2, 0), derive_seed(1, 3, 0));
/// assert_eq!(derive_seed(1, 0, 1), 5_340_362_221_490_853_651);
/// assert!((0..1000).all(|i| derive_seed(u64::MAX, i, 1) <= MAX_SEED));
/// ```
pub fn derive_seed(master: u64, index: u64, stream: u64) -> u64 {
    let hash = splitmix64(
        splitmix64(splitmix64(master) ^ index) ^ stream.wrapping_mul(0xD6E8_FEB8_6659_FD93),
    );
    hash >> 1
}
