//! What the planner knows of the obstacles at each step: the sensors'
//! measurements, fused by the tracker into tracks (or, with the paper's
//! sensor, handed over directly), plus the obstacles known from a map.
//!
//! - **Paper sensor alone** (the reproduction): at each due step obstacle
//!   `i` is measured on stream `i`, and the planner sees the last
//!   measurement, predicted forward at its measured velocity, as obstacle
//!   `ObstacleId(i)` — exactly the paper's §4.1 and what this crate always
//!   did, so the reproduction table does not move.
//! - **Any other sensors**: at each step every due sensor measures every
//!   sensed obstacle it can (its own misses, range and field of regard),
//!   one scan per sensor goes to the [`Tracker`], stale tracks are pruned,
//!   and the planner sees the **confirmed** tracks predicted to the step's
//!   time, each as `ObstacleId(track id)` with its covariance (predicted
//!   too when an uncertainty mode reads it; under `none`, which does not,
//!   the track's own, to spare a 6 × 6 prediction per track and step).
//!
//! A track's safe distances are those of the obstacle whose measurements
//! it follows (the simulation's stand-in for classification: an ADS-B
//! emitter category, a camera's classifier); a track of nothing (a false
//! alarm) gets the largest safe distances of the scenario.

use nalgebra::{Matrix6, Point3, Vector3, Vector6};
use wellclear_core::OwnshipState;
use wellclear_core::assessment::{Obstacle, ObstacleId};
use wellclear_core::ellipsoid::SafetyEllipsoid;
use wellclear_core::uncertainty::UncertaintyMode;
use wellclear_sense::config::{PaperSensor, SensorConfig};
use wellclear_sense::sensors::{PaperModel, SensorChannel, SensorModel};
use wellclear_sense::tracker::{Track, TrackStatus, Tracker};
use wellclear_sense::{FrameSensor, Measurement, TargetTruth};

use crate::scenario::{ObstacleConfig, Scenario};
use crate::schedule::MeasurementSchedule;

/// Planner identifiers of map-known obstacles start here (obstacle `i` is
/// `KNOWN_ID_BASE + i`), far above any track number.
pub const KNOWN_ID_BASE: u64 = 1 << 63;

/// What the ownship believes of one obstacle at one step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ObstacleView {
    /// The track that follows it (`None`: the paper's sensor or a known
    /// obstacle, which have no track).
    pub track_id: Option<u64>,
    /// Estimated position, NED, m.
    pub position_ned_m: Point3<f64>,
    /// Estimated velocity, NED, m/s.
    pub velocity_ned_mps: Vector3<f64>,
    /// `√(trace/3)` of the position covariance, m.
    pub position_sigma_m: f64,
    /// `√(trace/3)` of the velocity covariance, m/s.
    pub velocity_sigma_mps: f64,
}

/// How well one obstacle was sensed over a run.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct SensingStats {
    /// First time a sensor measured it, s.
    pub first_detection_time_s: Option<f64>,
    /// First time the planner saw it (a confirmed track, or the paper
    /// sensor's first measurement), s.
    pub first_track_time_s: Option<f64>,
    position_error_squared_sum_m2: f64,
    velocity_error_squared_sum_m2ps2: f64,
    samples: u64,
}

impl SensingStats {
    /// RMS position error of the estimate against the truth over the steps
    /// at which the planner saw the obstacle, m.
    pub fn rms_position_error_m(&self) -> Option<f64> {
        (self.samples > 0)
            .then(|| (self.position_error_squared_sum_m2 / self.samples as f64).sqrt())
    }

    /// RMS velocity error, m/s (as [`Self::rms_position_error_m`]).
    pub fn rms_velocity_error_mps(&self) -> Option<f64> {
        (self.samples > 0)
            .then(|| (self.velocity_error_squared_sum_m2ps2 / self.samples as f64).sqrt())
    }

    fn add(&mut self, time_s: f64, view: &ObstacleView, truth: (&Point3<f64>, &Vector3<f64>)) {
        self.first_track_time_s.get_or_insert(time_s);
        self.position_error_squared_sum_m2 += (view.position_ned_m - truth.0).norm_squared();
        self.velocity_error_squared_sum_m2ps2 += (view.velocity_ned_mps - truth.1).norm_squared();
        self.samples += 1;
    }
}

/// The paper's sensor: one channel and last measurement per obstacle.
#[derive(Clone, Debug)]
struct PaperPerception {
    model: PaperModel,
    settings: PaperSensor,
    schedule: MeasurementSchedule,
    channels: Vec<SensorChannel>,
    last: Vec<Option<PaperFix>>,
    covariance: Matrix6<f64>,
}

/// The paper sensor's last measurement of one obstacle: what the
/// extrapolation at every step reads (a [`Measurement`] without its
/// sensor, σ and truth fields, which the planner does not need).
#[derive(Clone, Copy, Debug)]
struct PaperFix {
    time_s: f64,
    position_ned_m: Point3<f64>,
    velocity_ned_mps: Vector3<f64>,
}

/// Sensors and a tracker.
#[derive(Debug)]
struct TrackedPerception {
    sensors: Vec<(SensorModel, MeasurementSchedule)>,
    /// Per sensor, the frame sensor that replaces its model (an
    /// image-in-the-loop camera).
    frames: Vec<Option<Box<dyn FrameSensor>>>,
    /// The truth a frame sensor observes (reused).
    targets: Vec<TargetTruth>,
    /// `channels[sensor][obstacle]`.
    channels: Vec<Vec<SensorChannel>>,
    tracker: Tracker,
    scan: Vec<Measurement>,
    /// Safe distances of a track of no obstacle.
    fallback_safety: Option<SafetyEllipsoid>,
    /// The planner reads the covariance (an uncertainty mode other than
    /// `none`): only then is each track's covariance predicted to every
    /// step, the dearest part of sensing at 75 Hz.
    predict_covariance: bool,
}

// One per run, built once and never moved in the step: boxing the larger
// variant would only add an indirection to every tracked step.
#[allow(clippy::large_enum_variant)]
#[derive(Debug)]
enum Mode {
    Paper(PaperPerception),
    Tracked(TrackedPerception),
}

/// Sensing, tracking and the planner's view of a run's obstacles.
#[derive(Debug)]
pub struct Perception {
    mode: Mode,
    /// What the planner sees this step.
    estimates: Vec<Obstacle>,
    /// The obstacle each estimate follows (parallel to `estimates`).
    estimate_truth: Vec<Option<usize>>,
    /// Per obstacle: what the ownship believes of it this step.
    views: Vec<Option<ObstacleView>>,
    stats: Vec<SensingStats>,
}

/// Why sensing cannot start (a bug for a validated scenario).
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("sensing: {0}")]
pub struct PerceptionError(pub String);

impl Perception {
    /// The perception of `scenario` (validated) at t = 0.
    pub fn try_new(scenario: &Scenario) -> Result<Self, PerceptionError> {
        let sensing = &scenario.sensing;
        let rate_hz = scenario.simulation.rate_hz;
        let count = scenario.obstacles.len();
        let channels_of = |sensor: usize| -> Vec<SensorChannel> {
            (0..count)
                .map(|i| SensorChannel::new(sensing.seed, sensor, i))
                .collect()
        };
        let mode = if let Some(settings) = sensing.as_paper() {
            let (p, v) = (
                settings.position_sigma_m.powi(2),
                settings.velocity_sigma_mps.powi(2),
            );
            Mode::Paper(PaperPerception {
                model: PaperModel::new(settings),
                settings: *settings,
                schedule: MeasurementSchedule::new(rate_hz, settings.rate_hz),
                channels: channels_of(0),
                last: vec![None; count],
                covariance: Matrix6::from_diagonal(&Vector6::new(p, p, p, v, v, v)),
            })
        } else {
            let tracker = Tracker::try_new(sensing.tracker)
                .map_err(|e| PerceptionError(format!("tracker: {e}")))?;
            Mode::Tracked(TrackedPerception {
                sensors: sensing
                    .sensors
                    .iter()
                    .enumerate()
                    .map(|(s, config)| {
                        (
                            SensorModel::new(*config, s),
                            MeasurementSchedule::new(rate_hz, config.rate_hz()),
                        )
                    })
                    .collect(),
                channels: (0..sensing.sensors.len()).map(channels_of).collect(),
                frames: sensing.sensors.iter().map(|_| None).collect(),
                targets: Vec::with_capacity(count),
                tracker,
                scan: Vec::with_capacity(count),
                fallback_safety: largest_safety(&scenario.obstacles),
                predict_covariance: scenario.planner.assessment.uncertainty.mode
                    != UncertaintyMode::None,
            })
        };
        // Before the first measurement the paper's planner saw the truth at
        // t = 0 (never used: a measurement is due at step 0).
        let estimates = match &mode {
            Mode::Paper(_) => scenario
                .obstacles
                .iter()
                .enumerate()
                .map(|(i, o)| {
                    let (position_ned_m, velocity_ned_mps) = o.state_at(0.0);
                    Obstacle::exact(
                        crate::run::obstacle_id(i),
                        position_ned_m,
                        velocity_ned_mps,
                        o.safety,
                    )
                })
                .collect(),
            Mode::Tracked(_) => Vec::with_capacity(count + 8),
        };
        Ok(Self {
            estimate_truth: (0..count).map(Some).collect(),
            mode,
            estimates,
            views: vec![None; count],
            stats: vec![SensingStats::default(); count],
        })
    }

    /// Senses and tracks at simulation step `step` (time `time_s`), given
    /// the ownship's state and the obstacles' true states at that time.
    // Inline: at every step, and the paper sensor's work is short (the
    // call's prologue and epilogue cost about as much).
    #[inline]
    pub fn update(
        &mut self,
        step: u64,
        time_s: f64,
        ownship: &OwnshipState,
        obstacles: &[ObstacleConfig],
        truth: (&[Point3<f64>], &[Vector3<f64>]),
    ) {
        match &mut self.mode {
            Mode::Paper(paper) => paper_update(
                paper,
                step,
                time_s,
                obstacles,
                truth,
                &mut self.estimates,
                &mut self.views,
                &mut self.stats,
            ),
            Mode::Tracked(tracked) => {
                tracked_measure(tracked, step, time_s, ownship, obstacles, &mut self.stats);
                self.tracked_estimates(time_s, obstacles, truth);
            }
        }
    }

    /// Replaces the model of sensor `index` by `sensor`, which observes
    /// every obstacle at once (a camera with `images = true`).
    pub fn set_frame_sensor(
        &mut self,
        index: usize,
        sensor: Box<dyn FrameSensor>,
    ) -> Result<(), PerceptionError> {
        match &mut self.mode {
            Mode::Tracked(tracked) if index < tracked.frames.len() => {
                tracked.frames[index] = Some(sensor);
                Ok(())
            }
            _ => Err(PerceptionError(format!(
                "sensor {index}: no such sensor to observe frames with"
            ))),
        }
    }

    /// The first camera that asks for images (`images = true`) and has no
    /// frame sensor: the simulator alone cannot render them.
    pub fn missing_frame_sensor(&self) -> Option<usize> {
        let Mode::Tracked(tracked) = &self.mode else {
            return None;
        };
        tracked
            .sensors
            .iter()
            .zip(&tracked.frames)
            .position(|((model, _), frame)| {
                frame.is_none()
                    && matches!(model.config(), SensorConfig::Camera(camera) if camera.images)
            })
    }

    /// What the planner sees: confirmed tracks and known obstacles, or the
    /// paper sensor's estimates.
    pub fn estimates(&self) -> &[Obstacle] {
        &self.estimates
    }

    /// Per obstacle, what the ownship believes of it now.
    pub fn views(&self) -> &[Option<ObstacleView>] {
        &self.views
    }

    /// Per obstacle, how it was sensed so far.
    pub fn stats(&self) -> &[SensingStats] {
        &self.stats
    }

    /// The tracks, when there is a tracker.
    pub fn tracks(&self) -> &[Track] {
        match &self.mode {
            Mode::Paper(_) => &[],
            Mode::Tracked(tracked) => tracked.tracker.tracks(),
        }
    }

    /// The scenario's index of the obstacle the planner calls `id`, if it
    /// follows one.
    pub fn obstacle_of(&self, id: ObstacleId) -> Option<usize> {
        self.estimates
            .iter()
            .position(|e| e.id == id)
            .and_then(|k| self.estimate_truth[k])
    }

    fn tracked_estimates(
        &mut self,
        time_s: f64,
        obstacles: &[ObstacleConfig],
        (positions, velocities): (&[Point3<f64>], &[Vector3<f64>]),
    ) {
        let Mode::Tracked(tracked) = &self.mode else {
            return;
        };
        // Each estimate is written field by field into a slot kept from the
        // steps before (the covariance, 288 bytes, copied once, straight
        // from the track): building an `Obstacle` and pushing it copied the
        // covariance three times, 4 % of a camera encounter's instructions.
        self.estimate_truth.clear();
        self.views.iter_mut().for_each(|v| *v = None);
        let mut count = write_known_estimates(
            (
                &mut self.estimates,
                &mut self.estimate_truth,
                &mut self.views,
            ),
            obstacles,
            (positions, velocities),
        );
        let config = tracked.tracker.config();
        for track in tracked.tracker.tracks() {
            if track.status != TrackStatus::Confirmed {
                continue;
            }
            let truth = track.truth_index.filter(|i| *i < obstacles.len());
            let Some(safety) = truth
                .map(|i| obstacles[i].safety)
                .or(tracked.fallback_safety)
            else {
                continue;
            };
            let state = track.predicted_state(time_s);
            let (position_sigma_m, velocity_sigma_mps) = track.predicted_sigmas(time_s, config);
            let position_ned_m = Point3::new(state[0], state[1], state[2]);
            let velocity_ned_mps = Vector3::new(state[3], state[4], state[5]);
            let slot = estimate_slot(&mut self.estimates, count, safety);
            slot.id = ObstacleId(track.id.0);
            slot.position_ned_m = position_ned_m;
            slot.velocity_ned_mps = velocity_ned_mps;
            // Under `none` the planner does not read the covariance
            // (`wellclear_core::uncertainty`): it gets the track's own.
            if tracked.predict_covariance {
                slot.covariance = track.predicted(time_s, config).1;
            } else {
                slot.covariance.copy_from(&track.covariance);
            }
            count += 1;
            self.estimate_truth.push(truth);
            let view = ObstacleView {
                track_id: Some(track.id.0),
                position_ned_m,
                velocity_ned_mps,
                position_sigma_m,
                velocity_sigma_mps,
            };
            // Several tracks on one obstacle: the view is the most certain.
            if let Some(i) = truth
                && self.views[i].is_none_or(|v| view.position_sigma_m < v.position_sigma_m)
            {
                self.views[i] = Some(view);
            }
        }
        self.estimates.truncate(count);
        for (i, view) in self.views.iter().enumerate() {
            if let Some(view) = view
                && !obstacles[i].known
            {
                self.stats[i].add(time_s, view, (&positions[i], &velocities[i]));
            }
        }
    }
}

/// Writes the estimates of the obstacles the ownship is told of (`known`:
/// exact, no track) into the first slots of `estimates`, with their truth
/// indices and views, and returns how many.
#[inline(always)]
fn write_known_estimates(
    (estimates, estimate_truth, views): (
        &mut Vec<Obstacle>,
        &mut Vec<Option<usize>>,
        &mut [Option<ObstacleView>],
    ),
    obstacles: &[ObstacleConfig],
    (positions, velocities): (&[Point3<f64>], &[Vector3<f64>]),
) -> usize {
    let mut count = 0;
    for (i, o) in obstacles.iter().enumerate().filter(|(_, o)| o.known) {
        let slot = estimate_slot(estimates, count, o.safety);
        slot.id = ObstacleId(KNOWN_ID_BASE + i as u64);
        slot.position_ned_m = positions[i];
        slot.velocity_ned_mps = velocities[i];
        slot.covariance.fill(0.0);
        count += 1;
        estimate_truth.push(Some(i));
        views[i] = Some(ObstacleView {
            track_id: None,
            position_ned_m: positions[i],
            velocity_ned_mps: velocities[i],
            position_sigma_m: 0.0,
            velocity_sigma_mps: 0.0,
        });
    }
    count
}

/// The estimate at index `k` of `estimates`, which holds at least `k`, with
/// the safe distances `safety`: the one kept from an earlier step, or a new
/// one at the end. The caller writes its other fields.
fn estimate_slot(
    estimates: &mut Vec<Obstacle>,
    k: usize,
    safety: SafetyEllipsoid,
) -> &mut Obstacle {
    if k == estimates.len() {
        estimates.push(Obstacle::exact(
            ObstacleId(0),
            Point3::origin(),
            Vector3::zeros(),
            safety,
        ));
    }
    let slot = &mut estimates[k];
    slot.safety = safety;
    slot
}
/// The largest safe distance of the scenario on each axis: the volume of a
/// track that follows no obstacle (`None` without obstacles, when no
/// measurement, hence no track, can exist).
fn largest_safety(obstacles: &[ObstacleConfig]) -> Option<SafetyEllipsoid> {
    obstacles.iter().map(|o| o.safety).reduce(|a, b| {
        // Valid semi-axes stay valid under the componentwise maximum.
        SafetyEllipsoid::try_new(a.semi_axes_m().sup(&b.semi_axes_m())).unwrap_or(a)
    })
}

/// The paper's §4.1 step: measure when due, then extrapolate the last
/// measurement. The arithmetic is the one the reproduction table pins.
#[allow(clippy::too_many_arguments)]
fn paper_update(
    paper: &mut PaperPerception,
    step: u64,
    time_s: f64,
    obstacles: &[ObstacleConfig],
    (positions, velocities): (&[Point3<f64>], &[Vector3<f64>]),
    estimates: &mut [Obstacle],
    views: &mut [Option<ObstacleView>],
    stats: &mut [SensingStats],
) {
    if paper.schedule.is_due(step) {
        paper_measure(
            paper,
            time_s,
            obstacles,
            (positions, velocities),
            estimates,
            stats,
        );
    }
    // Obstacle by obstacle the same order as measuring each then
    // extrapolating it (the obstacles do not interact); apart, the common
    // step's loop makes no call and keeps its values in registers. Zipped,
    // not indexed: all have one entry per obstacle, and the loop runs at
    // every step, where bounds checks cost as much as the arithmetic.
    let truth = positions.iter().zip(velocities);
    let rows = obstacles
        .iter()
        .zip(&paper.last)
        .zip(estimates.iter_mut().zip(views.iter_mut()))
        .zip(stats.iter_mut().zip(truth));
    for (((obstacle, last), (estimate, view)), (stats, (position, velocity))) in rows {
        if obstacle.known {
            (estimate.position_ned_m, estimate.velocity_ned_mps) = (*position, *velocity);
            continue;
        }
        let Some(fix) = last else {
            continue;
        };
        estimate.position_ned_m = if paper.settings.extrapolate {
            fix.position_ned_m + fix.velocity_ned_mps * (time_s - fix.time_s)
        } else {
            fix.position_ned_m
        };
        estimate.velocity_ned_mps = fix.velocity_ned_mps;
        let seen = ObstacleView {
            track_id: None,
            position_ned_m: estimate.position_ned_m,
            velocity_ned_mps: fix.velocity_ned_mps,
            position_sigma_m: paper.settings.position_sigma_m,
            velocity_sigma_mps: paper.settings.velocity_sigma_mps,
        };
        stats.add(time_s, &seen, (position, velocity));
        *view = Some(seen);
    }
}

/// The paper sensor's measurement of every sensed obstacle, when one is
/// due (one step in five at the paper's rates).
#[inline(never)]
fn paper_measure(
    paper: &mut PaperPerception,
    time_s: f64,
    obstacles: &[ObstacleConfig],
    (positions, velocities): (&[Point3<f64>], &[Vector3<f64>]),
    estimates: &mut [Obstacle],
    stats: &mut [SensingStats],
) {
    for (i, obstacle) in obstacles.iter().enumerate() {
        if obstacle.known {
            continue;
        }
        let Some((position_ned_m, velocity_ned_mps)) =
            paper
                .model
                .measure_state(&mut paper.channels[i], positions[i], velocities[i])
        else {
            continue;
        };
        stats[i].first_detection_time_s.get_or_insert(time_s);
        if paper.last[i].is_none() {
            // Constant: set with the first measurement, not copied
            // (288 bytes) at every step or measurement.
            estimates[i].covariance = paper.covariance;
        }
        paper.last[i] = Some(PaperFix {
            time_s,
            position_ned_m,
            velocity_ned_mps,
        });
    }
}

/// Every due sensor measures every sensed obstacle; each sensor's scan goes
/// to the tracker, which then drops stale tracks.
fn tracked_measure(
    tracked: &mut TrackedPerception,
    step: u64,
    time_s: f64,
    ownship: &OwnshipState,
    obstacles: &[ObstacleConfig],
    stats: &mut [SensingStats],
) {
    for (s, (model, schedule)) in tracked.sensors.iter_mut().enumerate() {
        if !schedule.is_due(step) {
            continue;
        }
        tracked.scan.clear();
        if let Some(frame) = &mut tracked.frames[s] {
            tracked.targets.clear();
            tracked
                .targets
                .extend(obstacles.iter().map(|o| truth_of(o, time_s)));
            frame.observe(time_s, s, ownship, &tracked.targets, &mut tracked.scan);
            for m in &tracked.scan {
                if let Some(i) = m.truth_index.filter(|i| *i < stats.len()) {
                    stats[i].first_detection_time_s.get_or_insert(time_s);
                }
            }
            tracked.tracker.process_scan_of(Some(s), &tracked.scan);
            continue;
        }
        // ADS-B reports describe the intruder a latency ago.
        let stamp_s = model.stamp_time_s(time_s);
        for (i, obstacle) in obstacles.iter().enumerate() {
            if obstacle.known {
                continue;
            }
            let truth = truth_of(obstacle, stamp_s);
            if let Some(m) = model.measure(&mut tracked.channels[s][i], time_s, ownship, &truth, i)
            {
                stats[i].first_detection_time_s.get_or_insert(time_s);
                tracked.scan.push(m);
            }
        }
        tracked.tracker.process_scan_of(Some(s), &tracked.scan);
    }
    tracked.tracker.prune(time_s);
}

/// What a sensor model sees of `obstacle` at `time_s`.
fn truth_of(obstacle: &ObstacleConfig, time_s: f64) -> TargetTruth {
    let (position_ned_m, velocity_ned_mps) = obstacle.state_at(time_s);
    TargetTruth {
        position_ned_m,
        velocity_ned_mps,
        wingspan_m: obstacle.wingspan_m,
        adsb_equipped: obstacle.adsb_equipped,
    }
}
