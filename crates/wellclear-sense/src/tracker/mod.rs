//! The multi-target tracker: measurements in, tracks out.
//!
//! Each call of [`Tracker::process_scan`] takes one scan (everything one
//! sensor reported at one time) and
//!
//! 1. ignores invalid measurements ([`Measurement::is_valid`]), counted;
//! 2. predicts every track to the scan's time (the latest time in it) when
//!    that is later than the track's own (nearly-constant velocity, see
//!    [`filter`]);
//! 3. gives ADS-B reports with an ICAO address to the track holding that
//!    address if it gates; if it does not, the address moves to a new track
//!    started from the report;
//! 4. associates the other measurements by global nearest neighbour: the
//!    optimal assignment (Hungarian algorithm; an unassigned track costs
//!    the gate) of the pairs inside the χ² gate
//!    (`d² = νᵀ S⁻¹ ν ≤ χ²_dim(gate_probability)`), first among the
//!    confirmed tracks, then among the tentative ones with the
//!    measurements left (a duplicate track cannot starve the track it
//!    duplicates);
//! 5. updates each associated track (Joseph-form Kalman update, EKF for
//!    angles, retrodiction for measurements older than the track; the
//!    bias that a camera's size-based ranges share kept in the track's
//!    covariance: [`RangeScaleBias`]);
//! 6. applies M-of-N confirmation over a track's first `confirm_window`
//!    scans (its creation counts as a hit; a scan is a call in which the
//!    track already existed) and deletes the tentative tracks that can no
//!    longer confirm;
//! 7. starts a tentative track from every measurement left over.
//!
//! Confirmed tracks coast (are only predicted) while missed;
//! [`Tracker::prune`] deletes them after `delete_after_s` without an update
//! or when their position σ exceeds `max_position_sigma_m`.
//!
//! The tracker is a pure function of its inputs (no hashing, no clock),
//! keeps its tracks ordered by identifier, never panics and never stores a
//! non-finite number or a covariance that is not positive definite: an
//! update that would is skipped (and counted). Its buffers are reused, so a
//! steady state allocates nothing.

pub(crate) mod association;
pub mod chi2;
mod consider;
pub(crate) mod decoupled;
pub mod filter;
mod initiation;
mod track;

#[cfg(test)]
mod tests;

pub use consider::RangeScaleBias;
pub use track::{Track, TrackId, TrackStatus, UpdateError};

use association::{Assigner, Candidate};

use crate::config::{SensorError, TrackerConfig};
use crate::measurement::{Measurement, MeasurementValue};

/// What the tracker has skipped or discarded since it was made or reset.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct TrackerCounters {
    /// Calls of [`Tracker::process_scan`].
    pub scans: u64,
    /// Measurements ignored because [`Measurement::is_valid`] was false.
    pub invalid_measurements: u64,
    /// Associated measurements whose update failed numerically or had a
    /// degenerate geometry: the track kept its estimate.
    pub skipped_updates: u64,
    /// Unassociated measurements that could not start a track (a
    /// covariance that overflows).
    pub rejected_initiations: u64,
    /// Tracks deleted (M-of-N failure, pruning, or a prediction that
    /// overflowed).
    pub deleted_tracks: u64,
}

/// Buffers of one scan, kept to avoid allocating.
#[derive(Clone, Debug, Default)]
struct Scratch {
    /// Indices of the valid measurements of the scan.
    valid: Vec<usize>,
    /// Per measurement: consumed (associated, even if its update was then
    /// refused, or started a track).
    consumed: Vec<bool>,
    /// Per track: hit in this scan.
    hit: Vec<bool>,
    /// Gated pairs for the assignment.
    candidates: Vec<Candidate>,
    assigner: Assigner,
}

/// The multi-target tracker (see the module's documentation).
#[derive(Clone, Debug)]
pub struct Tracker {
    config: TrackerConfig,
    /// χ² gate thresholds by measurement dimension (index 0 unused).
    gates: [f64; 7],
    tracks: Vec<Track>,
    next_id: u64,
    counters: TrackerCounters,
    scratch: Scratch,
}

impl Tracker {
    /// A tracker with `config`, refused if [`TrackerConfig::validate`]
    /// refuses it.
    ///
    /// ```
    /// use wellclear_sense::config::TrackerConfig;
    /// use wellclear_sense::tracker::Tracker;
    /// let bad = TrackerConfig { gate_probability: 1.0, ..TrackerConfig::default() };
    /// assert_eq!(Tracker::try_new(bad).unwrap_err().field, "gate_probability");
    /// ```
    pub fn try_new(config: TrackerConfig) -> Result<Self, SensorError> {
        config.validate()?;
        let mut gates = [0.0; 7];
        for (dimension, gate) in gates.iter_mut().enumerate().skip(1) {
            *gate = chi2::chi2_quantile(config.gate_probability, dimension as u32);
        }
        Ok(Self {
            config,
            gates,
            tracks: Vec::new(),
            next_id: 1,
            counters: TrackerCounters::default(),
            scratch: Scratch::default(),
        })
    }

    /// Its settings.
    pub fn config(&self) -> &TrackerConfig {
        &self.config
    }

    /// The χ² gate threshold of a measurement of `dimension` components
    /// (1 to 6), or `None` for another dimension.
    pub fn gate_threshold(&self, dimension: usize) -> Option<f64> {
        (1..=6).contains(&dimension).then(|| self.gates[dimension])
    }

    /// The tracks, ordered by identifier.
    pub fn tracks(&self) -> &[Track] {
        &self.tracks
    }

    /// What was skipped or discarded so far.
    pub fn counters(&self) -> &TrackerCounters {
        &self.counters
    }

    /// Back to the state of [`Self::try_new`]: no track, identifiers from 1
    /// again, counters cleared (the buffers are kept).
    pub fn reset(&mut self) {
        self.tracks.clear();
        self.next_id = 1;
        self.counters = TrackerCounters::default();
    }

    /// Processes one scan: every measurement one sensor made at one time
    /// (empty: a scan without detection, a miss for every track). Invalid
    /// measurements are ignored and counted; nothing here panics or stores
    /// a non-finite number.
    ///
    /// ```
    /// use nalgebra::{Point3, Vector3};
    /// use wellclear_sense::config::TrackerConfig;
    /// use wellclear_sense::tracker::{TrackStatus, Tracker};
    /// use wellclear_sense::{Measurement, MeasurementValue};
    ///
    /// let at = |time_s: f64, north_m: f64| Measurement {
    ///     time_s,
    ///     sensor: 0,
    ///     value: MeasurementValue::Position {
    ///         position_ned_m: Point3::new(north_m, 0.0, -300.0),
    ///         sigma_m: Vector3::repeat(5.0),
    ///     },
    ///     truth_index: Some(0),
    /// };
    /// let mut tracker = Tracker::try_new(TrackerConfig::default()).unwrap();
    /// tracker.process_scan(&[at(0.0, 1000.0)]);
    /// assert!((tracker.tracks()[0].position_sigma_m() - 5.0).abs() < 1e-6);
    /// // A second measurement 1/15 s later, 2 m further north. Predicted
    /// // variance per axis: 25 + 60² dt² + q dt³/3 = 41.0 m²; fused with
    /// // the 25 m² noise, P⁺ = P⁻ R / (P⁻ + R) = 15.53 m², σ = 3.94 m, and
    /// // the estimate moves by the gain 41/66 of the 2 m innovation.
    /// tracker.process_scan(&[at(1.0 / 15.0, 1002.0)]);
    /// let track = &tracker.tracks()[0];
    /// assert_eq!(track.status, TrackStatus::Tentative);
    /// assert!((track.position_sigma_m() - 3.941).abs() < 1e-3);
    /// assert!((track.state[0] - 1001.242).abs() < 1e-3);
    /// // The velocity starts to be observed: 7.3 m/s north, σ 52 m/s.
    /// assert!((track.state[3] - 7.27).abs() < 0.01);
    /// assert!((track.velocity_sigma_mps() - 52.2).abs() < 0.1);
    /// ```
    pub fn process_scan(&mut self, measurements: &[Measurement]) {
        self.process_scan_of(measurements.first().map(|m| m.sensor), measurements);
    }

    /// [`Self::process_scan`] for a scan of sensor `sensor` (`None`: of no
    /// sensor in particular). A scan counts for a track's M-of-N only if
    /// `sensor` has measured the track before or in this scan, so that a
    /// sensor which cannot see a target (out of its range or field of
    /// regard) does not keep another sensor's track from confirming; an
    /// empty scan (every measurement missed) thus still counts as a miss
    /// for the tracks of its sensor.
    pub fn process_scan_of(&mut self, sensor: Option<usize>, measurements: &[Measurement]) {
        self.counters.scans += 1;
        let scan_time_s = self.collect_valid(measurements);
        if let Some(time_s) = scan_time_s {
            self.predict_all(time_s);
        }
        let existing = self.tracks.len();
        let scratch = &mut self.scratch;
        scratch.hit.clear();
        scratch.hit.resize(existing, false);
        scratch.consumed.clear();
        scratch.consumed.resize(measurements.len(), false);
        self.associate_icao(measurements);
        self.associate_nearest(measurements);
        self.confirm_or_delete(existing, sensor);
        self.initiate(measurements);
    }

    /// Deletes the tracks not updated for more than `delete_after_s` at
    /// `time_s`, or whose position σ predicted to `time_s` exceeds
    /// `max_position_sigma_m`. Tracks are not changed otherwise (a
    /// non-finite `time_s` deletes nothing).
    ///
    /// ```
    /// # use nalgebra::{Point3, Vector3};
    /// # use wellclear_sense::config::TrackerConfig;
    /// # use wellclear_sense::tracker::Tracker;
    /// # use wellclear_sense::{Measurement, MeasurementValue};
    /// let mut tracker = Tracker::try_new(TrackerConfig::default()).unwrap();
    /// tracker.process_scan(&[Measurement {
    ///     time_s: 10.0,
    ///     sensor: 0,
    ///     value: MeasurementValue::Position {
    ///         position_ned_m: Point3::origin(),
    ///         sigma_m: Vector3::repeat(5.0),
    ///     },
    ///     truth_index: None,
    /// }]);
    /// tracker.prune(13.9);
    /// assert_eq!(tracker.tracks().len(), 1);
    /// tracker.prune(14.1); // more than 4 s without an update
    /// assert!(tracker.tracks().is_empty());
    /// ```
    pub fn prune(&mut self, time_s: f64) {
        if !time_s.is_finite() {
            return;
        }
        let config = self.config;
        let before = self.tracks.len();
        self.tracks.retain(|track| {
            let stale = time_s - track.last_update_s > config.delete_after_s;
            // Closed form: pruning runs at every step, on every track.
            let sigma_m = if time_s > track.time_s {
                track.predicted_sigmas(time_s, &config).0
            } else {
                track.position_sigma_m()
            };
            !stale && sigma_m <= config.max_position_sigma_m
        });
        self.counters.deleted_tracks += (before - self.tracks.len()) as u64;
    }

    /// Fills `scratch.valid`, counts the invalid, and returns the latest
    /// valid time.
    fn collect_valid(&mut self, measurements: &[Measurement]) -> Option<f64> {
        self.scratch.valid.clear();
        let mut latest_s: Option<f64> = None;
        for (index, measurement) in measurements.iter().enumerate() {
            if measurement.is_valid() {
                self.scratch.valid.push(index);
                latest_s = Some(latest_s.map_or(measurement.time_s, |t| t.max(measurement.time_s)));
            } else {
                self.counters.invalid_measurements += 1;
            }
        }
        latest_s
    }

    /// Predicts every track earlier than `time_s` to it; deletes a track
    /// whose prediction overflows.
    fn predict_all(&mut self, time_s: f64) {
        let config = self.config;
        let before = self.tracks.len();
        self.tracks
            .retain_mut(|track| track.predict_to(time_s, &config));
        self.counters.deleted_tracks += (before - self.tracks.len()) as u64;
    }

    /// Step 3: ADS-B reports to the track holding their ICAO address.
    fn associate_icao(&mut self, measurements: &[Measurement]) {
        let gate = self.gates[6];
        for k in 0..self.scratch.valid.len() {
            let j = self.scratch.valid[k];
            let measurement = &measurements[j];
            let MeasurementValue::PositionVelocity {
                icao: Some(icao), ..
            } = measurement.value
            else {
                continue;
            };
            let Some(i) = self.tracks.iter().position(|t| t.icao == Some(icao)) else {
                continue; // no holder: associated like any other report
            };
            let gated = self.tracks[i]
                .distance_squared(measurement, &self.config)
                .is_some_and(|(d2, _)| d2 <= gate);
            if !gated {
                // The holder lost the aircraft (or never had it): the
                // address goes to a new track started from this report.
                // Started at once, so that a second report of the address
                // in this scan finds it (a track started in the scan is no
                // candidate of the assignment and has no hit to record).
                self.tracks[i].icao = None;
                self.scratch.consumed[j] = true;
                self.start_track(measurement);
                continue;
            }
            self.scratch.consumed[j] = true;
            match self.tracks[i].update(measurement, &self.config) {
                Ok(()) => {
                    if let Some(hit) = self.scratch.hit.get_mut(i) {
                        *hit = true;
                    }
                }
                Err(_) => self.counters.skipped_updates += 1,
            }
        }
    }

    /// Steps 4 and 5 for the confirmed tracks, then for the tentative ones
    /// with the measurements left: a confirmed track is never starved by
    /// a duplicate (a tentative track started from a measurement that fell
    /// just outside its gate), which then fails its M-of-N and dies.
    fn associate_nearest(&mut self, measurements: &[Measurement]) {
        self.associate_nearest_among(measurements, TrackStatus::Confirmed);
        self.associate_nearest_among(measurements, TrackStatus::Tentative);
    }

    /// Gating, optimal assignment and updates of the tracks of `status`.
    fn associate_nearest_among(&mut self, measurements: &[Measurement], status: TrackStatus) {
        let scratch = &mut self.scratch;
        scratch.candidates.clear();
        let mut largest_gate = 0.0f64;
        for &j in &scratch.valid {
            if scratch.consumed[j] {
                continue;
            }
            let measurement = &measurements[j];
            let reported_icao = match measurement.value {
                MeasurementValue::PositionVelocity { icao, .. } => icao,
                _ => None,
            };
            for (i, track) in self.tracks.iter().enumerate() {
                // A track of another aircraft's address is not a candidate.
                let excluded = track.status != status
                    || scratch.hit.get(i).copied().unwrap_or(true)
                    || (reported_icao.is_some() && track.icao.is_some());
                if excluded {
                    continue;
                }
                let Some((d2, dimension)) = track.distance_squared(measurement, &self.config)
                else {
                    continue;
                };
                let gate = self.gates[dimension];
                if d2 <= gate {
                    largest_gate = largest_gate.max(gate);
                    scratch.candidates.push(Candidate {
                        track: i,
                        measurement: j,
                        distance_squared: d2,
                    });
                }
            }
        }
        scratch.assigner.solve(&scratch.candidates, largest_gate);
        for &(i, j) in &scratch.assigner.pairs {
            scratch.consumed[j] = true;
            match self.tracks[i].update(&measurements[j], &self.config) {
                Ok(()) => scratch.hit[i] = true,
                Err(_) => self.counters.skipped_updates += 1,
            }
        }
    }

    /// Step 6: M-of-N on the tracks that existed before the scan.
    fn confirm_or_delete(&mut self, existing: usize, sensor: Option<usize>) {
        let config = self.config;
        let before = self.tracks.len();
        let hits = &self.scratch.hit;
        let mut index = 0;
        self.tracks.retain_mut(|track| {
            let i = index;
            index += 1;
            if i >= existing {
                return true;
            }
            if let Some(sensor) = sensor {
                if hits[i] {
                    track.add_sensor(sensor);
                } else if !track.is_measured_by(sensor) {
                    // Not this sensor's track: its scan says nothing of it.
                    return true;
                }
            }
            track.record_scan(hits[i]);
            track.apply_confirmation(&config)
        });
        self.counters.deleted_tracks += (before - self.tracks.len()) as u64;
    }

    /// Step 7: a tentative track from every valid measurement left over.
    fn initiate(&mut self, measurements: &[Measurement]) {
        for k in 0..self.scratch.valid.len() {
            let j = self.scratch.valid[k];
            if self.scratch.consumed[j] {
                continue;
            }
            self.start_track(&measurements[j]);
        }
    }

    /// A new tentative track (confirmed at once if M = 1) from
    /// `measurement`, with the next identifier.
    fn start_track(&mut self, measurement: &Measurement) {
        let Some((state, covariance, range_bias)) =
            initiation::initial_estimate(measurement, &self.config)
        else {
            self.counters.rejected_initiations += 1;
            return;
        };
        let mut track = Track::new(TrackId(self.next_id), measurement, state, covariance);
        track.range_bias = range_bias;
        self.next_id += 1;
        // Its creation is its first hit.
        track.apply_confirmation(&self.config);
        self.tracks.push(track);
    }
}
