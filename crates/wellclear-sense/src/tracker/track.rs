//! One track: identifier, status, estimate, bookkeeping, and the
//! single-track operations the tracker composes (predict, gate, update).

use std::fmt;

use nalgebra::{Matrix6, Vector6};

use super::consider::{self, RangeScaleBias};
use super::decoupled;
use super::filter::{self, effective_model};
use crate::config::TrackerConfig;
use crate::measurement::{Angles, Measurement, MeasurementValue, Range};

/// A track's identifier: assigned in increasing order from 1 by a
/// [`super::Tracker`], never reused while it lives (until
/// [`super::Tracker::reset`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct TrackId(pub u64);

impl fmt::Display for TrackId {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.0)
    }
}

/// Whether a track has passed its M-of-N confirmation.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TrackStatus {
    /// Started, not yet confirmed: possibly a false or split track.
    Tentative,
    /// Confirmed: enough hits in its first scans.
    Confirmed,
}

/// Why a single-track update was not applied; the track is unchanged
/// (except for a forward prediction to the measurement's time).
#[derive(Clone, Copy, Debug, PartialEq, Eq, thiserror::Error)]
pub enum UpdateError {
    /// The measurement has a non-finite number or a negative σ.
    #[error("invalid measurement")]
    InvalidMeasurement,
    /// Angles of a target at the sensor or straight above or below it.
    #[error("degenerate measurement geometry")]
    Degenerate,
    /// The innovation or posterior covariance is not positive definite, or
    /// a result is not finite.
    #[error("numerically failed update")]
    Numerical,
}

/// One tracked target.
#[derive(Clone, Debug)]
pub struct Track {
    /// Its identifier.
    pub id: TrackId,
    /// Tentative or confirmed.
    pub status: TrackStatus,
    /// Time of [`Self::state`], s.
    pub time_s: f64,
    /// `[n, e, d, vn, ve, vd]`, NED, m and m/s.
    pub state: Vector6<f64>,
    /// Covariance of the state's error (symmetric positive definite), m²,
    /// m²/s, m²/s²: the whole error, the share of a range bias included.
    pub covariance: Matrix6<f64>,
    /// The bias of its size-based ranges (a camera's), considered: see
    /// [`RangeScaleBias`]. `None` until a range with a bias measures it.
    pub range_bias: Option<RangeScaleBias>,
    /// Time of the latest measurement it was updated with, s.
    pub last_update_s: f64,
    /// Time of the measurement that started it, s.
    pub first_update_s: f64,
    /// When it was confirmed, s.
    pub confirmed_at_s: Option<f64>,
    /// Simulation bookkeeping: the truth index of the last measurement it
    /// was updated with. Never used to associate.
    pub truth_index: Option<usize>,
    /// The ICAO address of the ADS-B reports it holds, if any.
    pub icao: Option<u32>,
    /// Hits of its scans, most recent in bit 0 (M-of-N).
    hits: u64,
    /// Scans it took part in, its creation included (saturating).
    scans: u32,
    /// The sensors that have measured it, bit `min(sensor, 63)`: only their
    /// scans count for its M-of-N (a 15 Hz camera that cannot see an
    /// ADS-B track's aircraft does not keep it from confirming).
    sensors: u64,
}

impl Track {
    /// A track started by `measurement` with its first estimate.
    pub(crate) fn new(
        id: TrackId,
        measurement: &Measurement,
        state: Vector6<f64>,
        covariance: Matrix6<f64>,
    ) -> Self {
        let icao = match measurement.value {
            MeasurementValue::PositionVelocity { icao, .. } => icao,
            _ => None,
        };
        Self {
            id,
            status: TrackStatus::Tentative,
            time_s: measurement.time_s,
            state,
            covariance,
            range_bias: None,
            last_update_s: measurement.time_s,
            first_update_s: measurement.time_s,
            confirmed_at_s: None,
            truth_index: measurement.truth_index,
            icao,
            hits: 1,
            scans: 1,
            sensors: sensor_bit(measurement.sensor),
        }
    }

    /// Whether sensor `sensor` has measured this track.
    pub fn is_measured_by(&self, sensor: usize) -> bool {
        self.sensors & sensor_bit(sensor) != 0
    }

    /// Notes that sensor `sensor` measured this track.
    pub(crate) fn add_sensor(&mut self, sensor: usize) {
        self.sensors |= sensor_bit(sensor);
    }

    /// The state and covariance predicted to `time_s` by the NCV model:
    /// `F(dt) x`, `F P Fᵀ + Q(|dt|)`. Backwards (`time_s` earlier than
    /// [`Self::time_s`]) the process noise is added too, so a retrodicted
    /// covariance is conservative. The covariance is regularised like that
    /// of [`Self::predict_to`]; a non-finite time, or a result that is not
    /// finite, returns the current estimate unchanged.
    ///
    /// ```
    /// use nalgebra::{Point3, Vector3};
    /// use wellclear_sense::config::TrackerConfig;
    /// use wellclear_sense::tracker::Tracker;
    /// use wellclear_sense::{Measurement, MeasurementValue};
    ///
    /// let config = TrackerConfig::default();
    /// let mut tracker = Tracker::try_new(config).unwrap();
    /// tracker.process_scan(&[Measurement {
    ///     time_s: 0.0,
    ///     sensor: 0,
    ///     value: MeasurementValue::Position {
    ///         position_ned_m: Point3::new(1000.0, 0.0, -300.0),
    ///         sigma_m: Vector3::repeat(5.0),
    ///     },
    ///     truth_index: None,
    /// }]);
    /// let track = &tracker.tracks()[0];
    /// // One second later: σ² = 25 + 60² + q/3 per axis, so σ ≈ 60.2 m.
    /// let (_, p) = track.predicted(1.0, &config);
    /// assert!((p[(0, 0)].sqrt() - (25.0f64 + 3600.0 + 4.0 / 3.0).sqrt()).abs() < 1e-6);
    /// ```
    pub fn predicted(&self, time_s: f64, config: &TrackerConfig) -> (Vector6<f64>, Matrix6<f64>) {
        let dt_s = time_s - self.time_s;
        if !dt_s.is_finite() || dt_s == 0.0 {
            return (self.state, self.covariance);
        }
        let (x, p) = filter::predict(
            &self.state,
            &self.covariance,
            dt_s,
            config.acceleration_psd_m2ps3,
        );
        match filter::regularised(p) {
            Some(p) if x.iter().all(|v| v.is_finite()) => (x, p),
            _ => (self.state, self.covariance),
        }
    }

    /// The state alone predicted to `time_s`, `F(dt) x` (the state of
    /// [`Self::predicted`] without its covariance: what a consumer that
    /// needs no covariance asks at every step). The current state for a
    /// non-finite time or result.
    ///
    /// ```
    /// # use nalgebra::{Vector6, Matrix6};
    /// # use wellclear_sense::config::TrackerConfig;
    /// # use wellclear_sense::tracker::Tracker;
    /// # use wellclear_sense::{Measurement, MeasurementValue};
    /// # let mut tracker = Tracker::try_new(TrackerConfig::default()).unwrap();
    /// # tracker.process_scan(&[Measurement { time_s: 0.0, sensor: 0,
    /// #     value: MeasurementValue::PositionVelocity { position_ned_m: [100.0, 0.0, 0.0].into(),
    /// #         position_sigma_m: [5.0; 3].into(), velocity_ned_mps: [-20.0, 3.0, 0.0].into(),
    /// #         velocity_sigma_mps: [1.0; 3].into(), icao: None },
    /// #     truth_index: None }]);
    /// let track = &tracker.tracks()[0]; // at 100 m north, flying at (−20, 3, 0) m/s
    /// let later = track.predicted_state(2.0);
    /// assert!((later[0] - 60.0).abs() < 1e-9 && (later[1] - 6.0).abs() < 1e-9);
    /// ```
    pub fn predicted_state(&self, time_s: f64) -> Vector6<f64> {
        let dt_s = time_s - self.time_s;
        if !dt_s.is_finite() {
            return self.state;
        }
        let x = filter::predict_state(&self.state, dt_s);
        if x.iter().all(|v| v.is_finite()) {
            x
        } else {
            self.state
        }
    }

    /// The RMS position and velocity σ per axis (`√(trace/3)` of the
    /// position and velocity blocks) of the covariance predicted to
    /// `time_s`, in closed form without the covariance: the traces of
    /// `F P Fᵀ + Q` are `tr P_pp + 2 dt tr P_pv + dt² tr P_vv + q |dt|³`
    /// and `tr P_vv + 3 q |dt|`. They agree with [`Self::predicted`]'s
    /// (up to its regularisation of a singular result, ~1e-12 relative).
    pub fn predicted_sigmas(&self, time_s: f64, config: &TrackerConfig) -> (f64, f64) {
        let dt_s = time_s - self.time_s;
        let p = &self.covariance;
        let trace_pp = p[(0, 0)] + p[(1, 1)] + p[(2, 2)];
        let trace_vv = p[(3, 3)] + p[(4, 4)] + p[(5, 5)];
        if !dt_s.is_finite() || dt_s == 0.0 {
            return ((trace_pp / 3.0).sqrt(), (trace_vv / 3.0).sqrt());
        }
        let trace_pv = p[(0, 3)] + p[(1, 4)] + p[(2, 5)];
        let q = config.acceleration_psd_m2ps3;
        let dt = dt_s.abs();
        let position = trace_pp + 2.0 * dt_s * trace_pv + dt_s * dt_s * trace_vv + q * dt * dt * dt;
        let velocity = trace_vv + 3.0 * q * dt;
        ((position / 3.0).sqrt(), (velocity / 3.0).sqrt())
    }

    /// Predicts the track forward to `time_s` (no-op unless later than
    /// [`Self::time_s`]), regularising the covariance if rounding made it
    /// singular ([`filter::regularised`]). Returns `false`, leaving it
    /// unchanged, if the prediction is not finite.
    pub fn predict_to(&mut self, time_s: f64, config: &TrackerConfig) -> bool {
        let dt_s = time_s - self.time_s;
        if !(dt_s > 0.0 && dt_s.is_finite()) {
            return true;
        }
        let psd = config.acceleration_psd_m2ps3;
        // The common case of uncorrelated axes axis by axis (the same
        // result, see `decoupled`); a prediction to regularise goes to
        // `regularise`, which tests it again.
        let decoupled = decoupled::is_decoupled(&self.covariance);
        let (x, mut p) = if decoupled {
            decoupled::predict(&self.state, &self.covariance, dt_s, psd)
        } else {
            filter::predict(&self.state, &self.covariance, dt_s, psd)
        };
        let definite = decoupled && decoupled::is_positive_definite(&p);
        if !(x.iter().all(|v| v.is_finite()) && (definite || filter::regularise(&mut p))) {
            return false;
        }
        self.state = x;
        self.covariance = p;
        self.time_s = time_s;
        if let Some(bias) = &mut self.range_bias {
            bias.predict(dt_s);
        }
        true
    }

    /// How this track takes `measurement` with a range bias, or `None`
    /// when neither has one (the ordinary update): the measurement, whether
    /// its range carries the bias (a biased range of the bias's sensor:
    /// see [`range_scale_m`]) and the bias to use — the track's, or a new one,
    /// uncorrelated with the track so far, at a first biased range. A
    /// biased range from another sensor than the track's bias (a second
    /// camera) has its bias folded into its noise: one bias is considered
    /// per track.
    fn considering(
        &self,
        measurement: &Measurement,
    ) -> Option<(Measurement, bool, RangeScaleBias)> {
        let biased = match &measurement.value {
            MeasurementValue::Angles(Angles {
                range: Some(range), ..
            }) if range.scale_sigma > 0.0 => Some(*range),
            _ => None,
        };
        match (self.range_bias, biased) {
            (None, None) => None,
            (Some(bias), None) => Some((*measurement, false, bias)),
            (None, Some(range)) => Some((
                *measurement,
                true,
                RangeScaleBias::new(measurement.sensor, range.scale_sigma.powi(2)),
            )),
            (Some(bias), Some(_)) if bias.sensor == measurement.sensor => {
                Some((*measurement, true, bias))
            }
            (Some(bias), Some(range)) => {
                let mut folded = *measurement;
                if let MeasurementValue::Angles(angles) = &mut folded.value {
                    angles.range = Some(Range::unbiased(range.range_m, range.total_sigma_m()));
                }
                Some((folded, false, bias))
            }
        }
    }

    /// The squared Mahalanobis distance `νᵀ S⁻¹ ν` of `measurement` and the
    /// dimension of the measurement (for its χ² gate), with the track
    /// predicted to the measurement's time if that is later, or the
    /// retrodicted model if it is earlier. `None` for an invalid
    /// measurement or a degenerate geometry.
    pub fn distance_squared(
        &self,
        measurement: &Measurement,
        config: &TrackerConfig,
    ) -> Option<(f64, usize)> {
        if !measurement.is_valid() {
            return None;
        }
        if let Some(considered) = self.considering(measurement) {
            return self.distance_squared_considering(considered, config);
        }
        let position_only = !matches!(measurement.value, MeasurementValue::PositionVelocity { .. });
        if position_only && measurement.time_s == self.time_s {
            // The common case (the tracker predicts every track to the
            // scan's time first), without the general model.
            return filter::distance_squared_position_only(
                &measurement.value,
                &self.state,
                &self.covariance,
            );
        }
        let later = measurement.time_s > self.time_s;
        let (x, p, time_s) = if later {
            let (x, p) = self.predicted(measurement.time_s, config);
            (x, p, measurement.time_s)
        } else {
            (self.state, self.covariance, self.time_s)
        };
        let model = effective_model(&x, time_s, measurement, config.acceleration_psd_m2ps3)?;
        Some((model.distance_squared(&p)?, model.dimension()))
    }

    /// [`Self::distance_squared`] with a range bias ([`Self::considering`]).
    fn distance_squared_considering(
        &self,
        (measurement, scaled, mut bias): (Measurement, bool, RangeScaleBias),
        config: &TrackerConfig,
    ) -> Option<(f64, usize)> {
        if measurement.time_s == self.time_s
            && matches!(measurement.value, MeasurementValue::Angles(_))
        {
            // The common case (a camera's frame), without the general model.
            return filter::distance_squared_angles_considering(
                &measurement.value,
                scaled,
                &self.state,
                &self.covariance,
                &bias,
            );
        }
        let (x, p, time_s) = if measurement.time_s > self.time_s {
            let (x, p) = self.predicted(measurement.time_s, config);
            bias.predict(measurement.time_s - self.time_s);
            (x, p, measurement.time_s)
        } else {
            (self.state, self.covariance, self.time_s)
        };
        let model = effective_model(&x, time_s, &measurement, config.acceleration_psd_m2ps3)?;
        let range_scale_m = range_scale_m(&measurement, scaled, &x, time_s);
        let d2 = consider::distance_squared(&model, range_scale_m, &p, &bias)?;
        Some((d2, model.dimension()))
    }

    /// Updates the track with `measurement` (the routine
    /// [`super::Tracker::process_scan`] applies to an associated pair):
    /// predicts first if the measurement is later, uses the retrodicted
    /// model if it is earlier (out of sequence), then the Joseph-form
    /// (E)KF update. On success also records the time, truth index and
    /// ICAO address. Hits and confirmation are the tracker's business.
    pub fn update(
        &mut self,
        measurement: &Measurement,
        config: &TrackerConfig,
    ) -> Result<(), UpdateError> {
        if !measurement.is_valid() {
            return Err(UpdateError::InvalidMeasurement);
        }
        if !self.predict_to(measurement.time_s, config) {
            return Err(UpdateError::Numerical);
        }
        let applied = match self.considering(measurement) {
            Some(considered) => self.update_considering(considered, config),
            None => self.update_ordinary(measurement, config),
        };
        match applied {
            None => return Err(UpdateError::Degenerate),
            Some(false) => return Err(UpdateError::Numerical),
            Some(true) => {}
        }
        self.last_update_s = self.last_update_s.max(measurement.time_s);
        self.truth_index = measurement.truth_index;
        if let MeasurementValue::PositionVelocity {
            icao: Some(icao), ..
        } = measurement.value
        {
            self.icao = Some(icao);
        }
        Ok(())
    }

    /// The (E)KF update of [`Self::update`] at the track's time: `None`
    /// for a degenerate geometry, `Some(false)` when refused numerically.
    fn update_ordinary(
        &mut self,
        measurement: &Measurement,
        config: &TrackerConfig,
    ) -> Option<bool> {
        let in_sequence = measurement.time_s == self.time_s;
        match measurement.value {
            MeasurementValue::Position { .. } | MeasurementValue::Angles(_) if in_sequence => {
                filter::update_position_only(
                    &measurement.value,
                    &mut self.state,
                    &mut self.covariance,
                )
            }
            _ => effective_model(
                &self.state,
                self.time_s,
                measurement,
                config.acceleration_psd_m2ps3,
            )
            .map(|model| match model.update(&self.state, &self.covariance) {
                Some(updated) => {
                    self.state = updated.state;
                    self.covariance = updated.covariance;
                    true
                }
                None => false,
            }),
        }
    }

    /// [`Self::update_ordinary`] with a range bias: the consider update
    /// ([`Self::considering`]), which keeps the bias it used.
    fn update_considering(
        &mut self,
        (measurement, scaled, mut bias): (Measurement, bool, RangeScaleBias),
        config: &TrackerConfig,
    ) -> Option<bool> {
        // The common case (a camera's frame) without the general model.
        let in_sequence = if measurement.time_s == self.time_s {
            filter::update_angles_considering(
                &measurement.value,
                scaled,
                &mut self.state,
                &mut self.covariance,
                &mut bias,
            )
        } else {
            None
        };
        let applied = match in_sequence {
            Some(applied) => applied,
            None => {
                let model = effective_model(
                    &self.state,
                    self.time_s,
                    &measurement,
                    config.acceleration_psd_m2ps3,
                )?;
                let range_scale_m = range_scale_m(&measurement, scaled, &self.state, self.time_s);
                consider::update(
                    &model,
                    range_scale_m,
                    &mut self.state,
                    &mut self.covariance,
                    &mut bias,
                )
            }
        };
        if applied {
            self.range_bias = Some(bias);
        }
        Some(applied)
    }

    /// `√(trace(P_pp) / 3)`, m: the RMS position σ per axis.
    pub fn position_sigma_m(&self) -> f64 {
        position_sigma_m(&self.covariance)
    }

    /// `√(trace(P_vv) / 3)`, m/s: the RMS velocity σ per axis.
    pub fn velocity_sigma_mps(&self) -> f64 {
        (self.covariance.fixed_view::<3, 3>(3, 3).trace() / 3.0).sqrt()
    }

    /// Records one scan of the tracker it belongs to (hit or miss).
    pub(crate) fn record_scan(&mut self, hit: bool) {
        self.hits = (self.hits << 1) | u64::from(hit);
        self.scans = self.scans.saturating_add(1);
    }

    /// Applies M-of-N over the track's first `confirm_window` scans:
    /// confirms it when it has `confirm_hits`, and returns `false` (to be
    /// deleted) when a tentative track can no longer get them in its
    /// window.
    pub(crate) fn apply_confirmation(&mut self, config: &TrackerConfig) -> bool {
        if self.status == TrackStatus::Confirmed {
            return true;
        }
        let window = config.confirm_window.min(64);
        let mask = if window >= 64 {
            u64::MAX
        } else {
            (1u64 << window) - 1
        };
        let hits = (self.hits & mask).count_ones();
        if hits >= config.confirm_hits {
            self.status = TrackStatus::Confirmed;
            self.confirmed_at_s = Some(self.last_update_s);
            return true;
        }
        // While scans ≤ window the mask covers the whole history.
        let remaining = window.saturating_sub(self.scans);
        hits + remaining >= config.confirm_hits
    }
}

/// `∂z/∂b` of the range of `measurement` (if `scaled`) about a state
/// `state` at `state_time_s`: the predicted range `‖p − own‖` at the
/// measurement's time (`z = ‖p − own‖ (1 + b)` at `b = 0`), 0 otherwise.
/// The EKF's Jacobian, as `H` is; the measured range in its place would
/// add the range's noise to the model.
fn range_scale_m(
    measurement: &Measurement,
    scaled: bool,
    state: &Vector6<f64>,
    state_time_s: f64,
) -> f64 {
    let MeasurementValue::Angles(angles) = &measurement.value else {
        return 0.0;
    };
    if !scaled {
        return 0.0;
    }
    let back_s = state_time_s - measurement.time_s;
    let position = state.fixed_rows::<3>(0) - state.fixed_rows::<3>(3) * back_s;
    (position - angles.own_position_ned_m.coords).norm()
}

/// `√(trace(P_pp) / 3)` of a state covariance, m.
pub(crate) fn position_sigma_m(covariance: &Matrix6<f64>) -> f64 {
    (covariance.fixed_view::<3, 3>(0, 0).trace() / 3.0).sqrt()
}

/// The bit of `sensor` in [`Track`]'s sensor set (sensors past 63 share
/// the last bit).
fn sensor_bit(sensor: usize) -> u64 {
    1 << sensor.min(63)
}

#[cfg(test)]
mod tests {
    use super::position_sigma_m as position_sigma_m_of;
    use super::*;
    use nalgebra::{Point3, Vector3};

    fn track() -> Track {
        let m = Measurement {
            time_s: 0.0,
            sensor: 0,
            value: MeasurementValue::Position {
                position_ned_m: Point3::origin(),
                sigma_m: Vector3::repeat(5.0),
            },
            truth_index: Some(3),
        };
        Track::new(TrackId(1), &m, Vector6::zeros(), Matrix6::identity())
    }

    #[test]
    fn m_of_n_confirms_and_gives_up() {
        let config = TrackerConfig {
            confirm_hits: 3,
            confirm_window: 5,
            ..TrackerConfig::default()
        };
        // Hit, miss, hit, hit: confirmed on the fourth scan.
        let mut t = track();
        for (hit, confirmed) in [(false, false), (true, false), (true, true)] {
            t.record_scan(hit);
            assert!(t.apply_confirmation(&config));
            assert_eq!(t.status == TrackStatus::Confirmed, confirmed);
        }
        // Hit, miss, miss, miss: 1 + 1 remaining < 3, deleted.
        let mut t = track();
        t.record_scan(false);
        assert!(t.apply_confirmation(&config));
        t.record_scan(false);
        assert!(t.apply_confirmation(&config));
        t.record_scan(false);
        assert!(!t.apply_confirmation(&config));
        // One of one: the creation confirms.
        let mut t = track();
        let one = TrackerConfig {
            confirm_hits: 1,
            confirm_window: 1,
            ..config
        };
        assert!(t.apply_confirmation(&one));
        assert_eq!(t.status, TrackStatus::Confirmed);
        assert_eq!(t.confirmed_at_s, Some(0.0));
    }

    #[test]
    fn sigmas_and_display() {
        let mut t = track();
        t.covariance = Matrix6::from_diagonal(&Vector6::new(1.0, 4.0, 7.0, 3.0, 3.0, 3.0));
        assert!((t.position_sigma_m() - 2.0).abs() < 1e-12);
        assert!((t.velocity_sigma_mps() - 3f64.sqrt()).abs() < 1e-12);
        assert_eq!(TrackId(42).to_string(), "42");
        // Backwards prediction adds process noise as well.
        let config = TrackerConfig::default();
        let (_, back) = t.predicted(-1.0, &config);
        let (_, forward) = t.predicted(1.0, &config);
        assert!((back.trace() - forward.trace()).abs() < 1e-9);
        assert!(back.trace() > t.covariance.trace());
        assert_eq!(t.predicted(f64::NAN, &config).1, t.covariance);
    }

    #[test]
    fn closed_form_predictions_match_the_full_one() {
        let config = TrackerConfig::default();
        let mut t = track();
        t.state = Vector6::new(1000.0, -200.0, -300.0, -40.0, 6.0, 1.5);
        let a = Matrix6::from_fn(|i, j| ((i * 5 + j * 7) % 6) as f64 - 2.5);
        t.covariance = a * a.transpose() + Matrix6::identity() * 2.0;
        for time_s in [0.0, 0.013, 1.0, -0.5, 7.0] {
            let (x, p) = t.predicted(time_s, &config);
            approx::assert_relative_eq!(t.predicted_state(time_s), x, max_relative = 1e-14);
            let (position_sigma_m, velocity_sigma_mps) = t.predicted_sigmas(time_s, &config);
            approx::assert_relative_eq!(
                position_sigma_m,
                position_sigma_m_of(&p),
                max_relative = 1e-12
            );
            approx::assert_relative_eq!(
                velocity_sigma_mps,
                (p.fixed_view::<3, 3>(3, 3).trace() / 3.0).sqrt(),
                max_relative = 1e-12
            );
        }
        assert_eq!(t.predicted_state(f64::INFINITY), t.state);
    }
}
