//! `wellclear mc --inspect INDEX…`: every run of a few encounters, with
//! trajectories and plots, one folder per run.

use std::path::Path;

use wellclear_io::mc::run_labels;
use wellclear_mc::McConfig;
use wellclear_mc::runner::Encounters;
use wellclear_sim::TrajectoryRecorder;

use super::{bad, mc_error};

/// Flies each of `indices` once (a repeated index once), unmitigated and
/// with every shape, and writes each run to `dir/encounter-INDEX/<run>/`.
/// Every index is checked before anything is written.
pub(super) fn inspect(
    config: &McConfig,
    encounters: Encounters<'_>,
    indices: &[u64],
    dir: &Path,
) -> anyhow::Result<()> {
    let mut unique: Vec<u64> = Vec::with_capacity(indices.len());
    for &index in indices {
        if index >= config.encounters {
            return Err(bad(format!(
                "--inspect {index}: no such encounter (valid: 0–{})",
                config.encounters - 1
            )));
        }
        if !unique.contains(&index) {
            unique.push(index);
        }
    }
    let folder = crate::outputs::prepare_out_dir(dir)?;
    let mut lines = String::new();
    for &index in &unique {
        // The runs of one encounter are flown, then written: memory holds
        // one encounter's trajectories.
        let encounter = encounters.get(config, index).map_err(mc_error)?;
        let shapes = std::iter::once(None).chain(config.shapes.iter().copied().map(Some));
        let mut runs = Vec::new();
        for (label, shape) in run_labels(config).into_iter().zip(shapes) {
            let scenario = config.scenario(&encounter, shape).map_err(mc_error)?;
            let mut recorder = TrajectoryRecorder::new();
            let run = wellclear_sim::run(&scenario, &mut recorder)?;
            runs.push((label, scenario, recorder, run));
        }
        for (label, scenario, recorder, run) in &runs {
            let out = folder.path().join(format!("encounter-{index}")).join(label);
            wellclear_io::write_run_outputs(&out, scenario, &recorder.rows, run)?;
            lines.push_str(&format!(
                "encounter {index} {label}: cost {:.3}, min normalized separation {:.4}, reached {}, written to {}\n",
                run.cost,
                run.min_normalized_separation.unwrap_or(f64::INFINITY),
                run.reached_destination,
                out.display()
            ));
        }
    }
    folder.keep();
    crate::out!("{lines}")?;
    Ok(())
}
