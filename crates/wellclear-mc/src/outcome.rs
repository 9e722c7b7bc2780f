//! The score of an encounter: one outcome per run.

use serde::{Deserialize, Serialize};
use wellclear_core::assessment::AvoidanceShape;
use wellclear_core::volume::PerStandard;

/// The score of one run of an encounter.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct RunOutcome {
    /// Whether each standard's volume was entered (NMAC, loss of F3442 or
    /// DO-365 well clear).
    pub violated: PerStandard<bool>,
    /// Smallest horizontal distance, m.
    pub min_horizontal_m: f64,
    /// Vertical distance at the smallest horizontal distance, m.
    pub vertical_at_min_horizontal_m: f64,
    /// Smallest normalized separation from the safety ellipsoid.
    pub min_normalized_separation: f64,
    /// Cost `∫‖u‖² dt`, m²/s³.
    pub cost: f64,
    /// An aiming point was used.
    pub maneuvered: bool,
    /// First time an aiming point was used, s.
    pub first_maneuver_s: Option<f64>,
    /// The destination was reached.
    pub reached: bool,
}

/// One encounter's results: the sampled geometry and its runs.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct EncounterOutcome {
    /// Encounter index.
    pub index: u64,
    /// Sampled time of closest approach, s.
    pub cpa_time_s: f64,
    /// Sampled horizontal miss distance (signed), m.
    pub hmd_m: f64,
    /// Sampled vertical miss distance, m.
    pub vmd_m: f64,
    /// Sampled approach angle, degrees.
    pub approach_deg: f64,
    /// Intruder ground speed at the closest approach, m/s.
    pub intruder_speed_mps: f64,
    /// Model tracks drawn and rejected before the intruder's.
    pub rejected_tracks: u32,
    /// The unmitigated run.
    pub unmitigated: RunOutcome,
    /// One mitigated run per configured shape, in the configuration's
    /// order (the first is the primary result).
    pub mitigated: Vec<MitigatedRun>,
}

/// The mitigated run of one avoidance shape.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct MitigatedRun {
    /// The shape avoided.
    pub shape: AvoidanceShape,
    /// Its score.
    pub outcome: RunOutcome,
}
