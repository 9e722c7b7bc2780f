//! `wellclear mc --inspect INDEX…`: every run of a few encounters, with
//! trajectories and plots, one folder per run.

use std::path::Path;

use wellclear_io::mc::run_labels;
use wellclear_mc::McConfig;
use wellclear_mc::runner::Encounters;

use super::{bad, mc_error};
use crate::outputs::{check_trajectory_size, fly};

/// Flies each of `indices` once (a repeated index once), unmitigated and
/// with every shape, and writes each run to `dir/encounter-INDEX/<run>/`.
/// Every index, and the size of every trajectory (one row every `every`
/// steps), is checked before anything is written.
pub(super) fn inspect(
    config: &McConfig,
    encounters: Encounters<'_>,
    indices: &[u64],
    dir: &Path,
    every: u64,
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
    // Every encounter's runs are built, and their trajectories sized,
    // before anything is flown or written.
    let mut planned = Vec::with_capacity(unique.len());
    for &index in &unique {
        let encounter = encounters.get(config, index).map_err(mc_error)?;
        let shapes = std::iter::once(None).chain(config.shapes.iter().copied().map(Some));
        let mut runs = Vec::new();
        for (label, shape) in run_labels(config).into_iter().zip(shapes) {
            let scenario = config.scenario(&encounter, shape).map_err(mc_error)?;
            let origin = format!("encounter {index} {label}");
            check_trajectory_size(&scenario, &origin, every)?;
            runs.push((label, scenario, origin));
        }
        planned.push((index, runs));
    }
    let folder = crate::outputs::prepare_out_dir(dir)?;
    let mut lines = String::new();
    for (index, runs) in planned {
        // The runs of one encounter are flown, then written: memory holds
        // one encounter's trajectories.
        let mut flights = Vec::with_capacity(runs.len());
        for (label, scenario, origin) in runs {
            let flight = fly(&scenario, &origin, Some(every), false)?;
            flights.push((label, scenario, flight));
        }
        for (label, scenario, flight) in &flights {
            let out = folder.path().join(format!("encounter-{index}")).join(label);
            let run = &flight.summary;
            wellclear_io::write_run_outputs(&out, scenario, &flight.rows, run)?;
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
