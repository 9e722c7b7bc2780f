//! Flying one scenario for `run` and `demo`, and the checks made before
//! anything is written: the output folder, the size of the trajectory.

use std::io::IsTerminal;
use std::path::Path;

use anyhow::Context;
use wellclear_io::OutputFolder;
use wellclear_io::output::{MAX_TRAJECTORY_BYTES, TrajectoryEstimate};
use wellclear_sense::SensorConfig;
use wellclear_sim::perception::PerceptionError;
use wellclear_sim::plausibility::PlausibilityCheck;
use wellclear_sim::trajectory::TrajectoryRow;
use wellclear_sim::{
    RunSummary, Scenario, SimError, Simulation, StepObserver, StepOutcome, StepRecord,
    TrajectoryRecorder,
};
use wellclear_vision::{ImageFrameSensor, KeptFrame, KeptFrames};

use crate::BadInput;
use crate::progress::Progress;

/// How much of a run's trajectory is written.
#[derive(Clone, Copy, Debug, clap::Args)]
pub struct TrajectoryArgs {
    /// Write one trajectory.csv row every N guidance steps (1: every step;
    /// the plots use the same rows). A trajectory.csv above 1 GB is refused
    /// before the run, naming the N that fits.
    #[arg(long, value_name = "N", default_value_t = 1, allow_negative_numbers = true,
          value_parser = clap::value_parser!(u64).range(1..))]
    pub trajectory_every: u64,
}

/// On a terminal, a run shows a progress bar only if it may take this many
/// obstacle-steps (steps × (1 + obstacles); ~1 s): a shorter one would only
/// flash it. Off a terminal, progress lines are rate-limited by time, so a
/// short run prints none anyway.
const PROGRESS_BAR_WORK: f64 = 1e7;

/// Steps between two progress updates: the count is shared, so it is
/// touched rarely.
const PROGRESS_BATCH_STEPS: u64 = 4096;

/// Counts the steps of a run into a [`Progress`].
struct StepProgress<'a> {
    progress: Option<&'a Progress>,
    pending: u64,
}

impl StepProgress<'_> {
    fn flush(&mut self) {
        if let Some(progress) = self.progress {
            progress.inc_by(self.pending);
        }
        self.pending = 0;
    }
}

impl StepObserver for StepProgress<'_> {
    fn on_step(&mut self, _: &StepRecord<'_>) {
        self.pending += 1;
        if self.pending == PROGRESS_BATCH_STEPS {
            self.flush();
        }
    }
}

/// A flown scenario.
pub struct Flight {
    /// The summary, with the plausibility warnings among its `warnings`.
    pub summary: RunSummary,
    /// The recorded rows (none unless recording).
    pub rows: Vec<TrajectoryRow>,
    /// The plausibility warnings of the run (also in `summary.warnings`).
    pub implausible: Vec<String>,
    /// Annotated frames of the image-in-the-loop cameras (none without).
    pub frames: Vec<KeptFrame>,
}

/// Flies `scenario`, recording one row every `record_every` steps if set,
/// with the plausibility check and, if `show_progress`, progress on long
/// runs.
pub fn fly(
    scenario: &Scenario,
    origin: &str,
    record_every: Option<u64>,
    show_progress: bool,
) -> anyhow::Result<Flight> {
    let steps = TrajectoryEstimate::of(scenario, 1).steps;
    let work = steps as f64 * (1 + scenario.obstacles.len()) as f64;
    let long = !std::io::stderr().is_terminal() || work >= PROGRESS_BAR_WORK;
    let progress = if show_progress && long {
        Some(Progress::new(steps, "steps", &format!("flying {origin}"))?)
    } else {
        None
    };
    let mut ticker = StepProgress {
        progress: progress.as_ref(),
        pending: 0,
    };
    let mut check = PlausibilityCheck::new(scenario);
    let mut recorder = record_every.map(TrajectoryRecorder::with_stride);
    let frames = KeptFrames::default();
    let result = match &mut recorder {
        Some(recorder) => fly_with_images(
            scenario,
            &frames,
            &mut (&mut check, (recorder, &mut ticker)),
        ),
        None => fly_with_images(scenario, &frames, &mut (&mut check, &mut ticker)),
    };
    ticker.flush();
    if let Some(progress) = &progress {
        progress.finish();
    }
    let mut summary = result.with_context(|| format!("running {origin}"))?;
    let implausible = check.warnings();
    check.add_warnings_to(&mut summary);
    let frames = frames.lock().map(|f| f.clone()).unwrap_or_default();
    Ok(Flight {
        summary,
        rows: recorder.map(|r| r.rows).unwrap_or_default(),
        implausible,
        frames,
    })
}

/// Most annotated camera frames a run writes.
const MAX_KEPT_FRAMES: usize = 8;

/// Flies `scenario` to its end; every camera with `images = true` observes
/// through the image pipeline (its frames seeded from the sensing seed and
/// its index), keeping a few annotated frames in `frames`.
fn fly_with_images<O: StepObserver>(
    scenario: &Scenario,
    frames: &KeptFrames,
    observer: &mut O,
) -> Result<RunSummary, SimError> {
    let mut simulation = Simulation::try_new(scenario)?;
    if scenario.simulation.avoidance {
        for (index, sensor) in scenario.sensing.sensors.iter().enumerate() {
            if let SensorConfig::Camera(camera) = sensor
                && camera.images
            {
                let seed =
                    wellclear_sense::sensors::stream_number(index, 0) ^ scenario.sensing.seed;
                let frame_sensor = ImageFrameSensor::for_camera(
                    *camera,
                    index,
                    seed,
                    frames.clone(),
                    MAX_KEPT_FRAMES,
                )
                .map_err(|e| {
                    SimError::Perception(PerceptionError(format!("sensor {index}: {e}")))
                })?;
                simulation.set_frame_sensor(index, Box::new(frame_sensor))?;
            }
        }
    }
    while simulation.step(observer)? == StepOutcome::Continue {}
    Ok(simulation.summary())
}

/// Refuses a trajectory above [`MAX_TRAJECTORY_BYTES`], naming the
/// `--trajectory-every` that fits.
pub fn check_trajectory_size(scenario: &Scenario, origin: &str, every: u64) -> anyhow::Result<()> {
    let estimate = TrajectoryEstimate::of(scenario, every);
    match estimate.thinning_within_limit(every) {
        None => Ok(()),
        Some(fitting) => Err(BadInput(format!(
            "{origin}: trajectory.csv would be about {:.1} GB ({} rows of {} columns), above the limit of {:.0} GB: pass --trajectory-every {fitting} (or more) to write one row every {fitting} steps",
            estimate.bytes as f64 / 1e9,
            estimate.rows,
            estimate.columns,
            MAX_TRAJECTORY_BYTES as f64 / 1e9,
        ))
        .into()),
    }
}

/// Creates the output folder `dir` (and its parents) and checks that it can
/// be written, before anything runs: a path that is a file, runs through
/// one or cannot be written is bad input. Every command's `--out` goes
/// through here; dropped without [`OutputFolder::keep`] (the command
/// failed), the folders it created are removed again.
pub fn prepare_out_dir(dir: &Path) -> anyhow::Result<OutputFolder> {
    OutputFolder::prepare(dir).map_err(|e| BadInput(format!("--out {e}")).into())
}

/// Writes `trajectory.csv`, `summary.json` and the plots of a flight into
/// `dir` (prepared by [`prepare_out_dir`]).
pub fn write_outputs(dir: &Path, scenario: &Scenario, flight: &Flight) -> anyhow::Result<()> {
    wellclear_io::write_run_outputs(dir, scenario, &flight.rows, &flight.summary)
        .with_context(|| format!("writing outputs to {}", dir.display()))?;
    for frame in &flight.frames {
        let path = dir.join(format!("camera-frame-{:07.2}s.png", frame.time_s));
        wellclear_io::output::write_png(&path, &frame.image)
            .with_context(|| format!("writing outputs to {}", dir.display()))?;
    }
    Ok(())
}
