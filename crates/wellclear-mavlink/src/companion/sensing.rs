//! Traffic: `ADSB_VEHICLE` reports checked ([`crate::traffic`]), made
//! plausible, and tracked by `wellclear run`'s tracker for an ADS-B sensor
//! (`TrackerConfig::default()`: 3 hits of 5 to confirm, deleted after 4 s
//! without a report); the planner sees the confirmed tracks predicted to
//! the tick, with the safe distances of the ASTM F3442 volume.
//!
//! Each report is a scan of its own, handled when it arrives. The tracker
//! counts a scan as a miss for every track of its sensor, so reports of
//! different aircraft would keep one another's tracks from confirming if
//! they shared a sensor: each address gets a sensor slot of its own (of
//! the tracker's 64), the least used one, so that up to 64 aircraft are
//! tracked exactly as separate sensors and more share slots evenly (two to
//! a slot still confirm on 3 of 5).

use mavlink::dialects::common::ADSB_VEHICLE_DATA;
use nalgebra::{Point3, Vector3};
use wellclear_core::OwnshipState;
use wellclear_core::assessment::{Obstacle, ObstacleId};
use wellclear_core::ellipsoid::SafetyEllipsoid;
use wellclear_core::volume::{Cylinder, DEFAULT_PROTECT_HORIZONTAL_SHARE};
use wellclear_sense::Measurement;
use wellclear_sense::config::TrackerConfig;
use wellclear_sense::tracker::{TrackStatus, Tracker};

use super::Companion;
use crate::traffic::plausibility::{Plausibility, PlausibilityOptions};
use crate::traffic::{AdsbOptions, measurement_of, report_from_adsb};

/// The tracker's sensor slots (its tracks remember 64 sensors).
const SLOTS: usize = 64;

/// Addresses not heard for this long are forgotten (their slot freed), s.
const FORGET_AFTER_S: f64 = 60.0;

/// One address's sensor slot.
#[derive(Clone, Copy, Debug)]
struct Slot {
    icao: u32,
    slot: usize,
    last_s: f64,
}

/// The ADS-B checks, the tracker, and what the planner sees.
#[derive(Clone, Debug)]
pub(super) struct Sensing {
    adsb: AdsbOptions,
    plausibility: Plausibility,
    tracker: Tracker,
    scan: Vec<Measurement>,
    slots: Vec<Slot>,
    load: [u32; SLOTS],
    safety: SafetyEllipsoid,
    /// The confirmed tracks predicted to the last tick.
    pub obstacles: Vec<Obstacle>,
    /// Their ICAO addresses (parallel to `obstacles`).
    pub icao: Vec<Option<u32>>,
    last_forget_s: f64,
}

impl Sensing {
    /// The tracker of `wellclear run`'s ADS-B sensor.
    pub fn try_new() -> Result<Self, String> {
        let tracker = Tracker::try_new(TrackerConfig::default()).map_err(|e| e.to_string())?;
        Ok(Self {
            adsb: AdsbOptions::default(),
            plausibility: Plausibility::new(PlausibilityOptions::default()),
            tracker,
            scan: Vec::with_capacity(1),
            slots: Vec::with_capacity(128),
            load: [0; SLOTS],
            safety: protected_safety()?,
            obstacles: Vec::with_capacity(128),
            icao: Vec::with_capacity(128),
            last_forget_s: f64::NEG_INFINITY,
        })
    }

    /// The sensor slot of `icao` heard at `time_s`.
    fn slot_of(&mut self, icao: u32, time_s: f64) -> usize {
        if let Some(entry) = self.slots.iter_mut().find(|s| s.icao == icao) {
            entry.last_s = entry.last_s.max(time_s);
            return entry.slot;
        }
        let (slot, _) = self
            .load
            .iter()
            .enumerate()
            .min_by_key(|(_, n)| **n)
            .unwrap_or((0, &0));
        self.load[slot] += 1;
        self.slots.push(Slot {
            icao,
            slot,
            last_s: time_s,
        });
        slot
    }

    /// Prunes the tracker, forgets silent addresses (once a second), and
    /// predicts the confirmed tracks to `time_s`.
    pub fn update(&mut self, time_s: f64) {
        self.tracker.prune(time_s);
        if time_s - self.last_forget_s >= 1.0 {
            self.last_forget_s = time_s;
            let cutoff_s = time_s - FORGET_AFTER_S;
            self.plausibility.forget_older_than(cutoff_s);
            let load = &mut self.load;
            self.slots.retain(|s| {
                let keep = s.last_s >= cutoff_s;
                if !keep {
                    load[s.slot] = load[s.slot].saturating_sub(1);
                }
                keep
            });
        }
        self.obstacles.clear();
        self.icao.clear();
        for track in self.tracker.tracks() {
            if track.status != TrackStatus::Confirmed {
                continue;
            }
            let state = track.predicted_state(time_s);
            let mut obstacle = Obstacle::exact(
                ObstacleId(track.id.0),
                Point3::new(state[0], state[1], state[2]),
                Vector3::new(state[3], state[4], state[5]),
                self.safety,
            );
            // The planner's uncertainty mode is `none`: it does not read
            // the covariance, which is the track's own (as `wellclear run`).
            obstacle.covariance.copy_from(&track.covariance);
            if !(obstacle.position_ned_m.coords.iter())
                .chain(obstacle.velocity_ned_mps.iter())
                .all(|x| x.is_finite())
            {
                continue;
            }
            self.obstacles.push(obstacle);
            self.icao.push(track.icao);
        }
    }
}

/// The ellipsoid containing the ASTM F3442 cylinder (`protect =
/// "astm-f3442"`, horizontal share 1/2).
fn protected_safety() -> Result<SafetyEllipsoid, String> {
    let axes = Cylinder::ASTM_F3442
        .containing_ellipsoid_semi_axes_m(DEFAULT_PROTECT_HORIZONTAL_SHARE)
        .ok_or("the F3442 ellipsoid has no semi-axes")?;
    SafetyEllipsoid::try_new(axes).map_err(|e| e.to_string())
}

impl Companion {
    /// One `ADSB_VEHICLE` received at `time_s`: checked, made plausible,
    /// tracked; counted either way.
    pub(super) fn on_adsb(&mut self, time_s: f64, data: &ADSB_VEHICLE_DATA) {
        let Some(frame) = self.home.frame else {
            self.status.adsb_before_home += 1;
            return;
        };
        let sensing = &mut self.sensing;
        let report = match report_from_adsb(data, time_s, &frame, &sensing.adsb) {
            Ok(report) => report,
            Err(reason) => {
                self.status.adsb_rejected[reason] += 1;
                return;
            }
        };
        let ownship: Option<OwnshipState> = self.ownship.state(time_s, &frame);
        if let Err(reason) = sensing.plausibility.check(&report, ownship.as_ref()) {
            self.status.adsb_rejected[reason] += 1;
            return;
        }
        let slot = sensing.slot_of(report.icao, time_s);
        sensing.scan.clear();
        sensing
            .scan
            .push(measurement_of(&report, &sensing.adsb, slot));
        sensing.tracker.process_scan_of(Some(slot), &sensing.scan);
        self.status.adsb_accepted += 1;
    }
}
